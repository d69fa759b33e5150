"""The options every experiment command shares: trials, seed, solve budget, output.

One place defines them so that their names, checks and help texts agree
across ``kbsdm experiment NAME`` (and ``kbsdm objects experiment``): in
particular ``--timeout`` is a budget on the solver's deterministic work clock
(:data:`domains.SOLVE_CLOCK`), which every experiment uses so that the same
seed gives the same numbers on any machine.
"""

from __future__ import annotations

import argparse

from engine.commands._options import output_folder, positive_float, positive_int, seed

__all__ = ["add_jobs_option", "add_run_options", "jobs_count", "positive_int"]


def jobs_count(text: str) -> int:
    """``--jobs``: a positive worker count, or ``auto`` (one per core this process may use)."""
    from planners.solvers.parallel import available_cores

    if text.strip().lower() == "auto":
        return available_cores()
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer or `auto`, actual `{text}`")
    return n


def add_jobs_option(p: argparse.ArgumentParser) -> None:
    """``--jobs N``: solve independent models in N worker processes (the numbers do not change)."""
    p.add_argument(
        "--jobs", "-j", type=jobs_count, default=1, metavar="N",
        help="solve independent models in N worker processes, or `auto` for one per core "
        "(default 1); work-clock solves give the same numbers with any N",
    )


def add_run_options(
    p: argparse.ArgumentParser,
    *,
    trials: int,
    trials_help: str,
    timeout: float | None = None,
    timeout_help: str = "per policy",
    plot: bool = True,
    json_help: str = "print tidy records, one JSON object per (agent, condition)",
) -> None:
    """Add ``--trials``, ``--seed``, ``--timeout`` (when ``timeout`` is given),
    ``--json`` and ``--plot DIR`` (when ``plot``) to an experiment's parser."""
    p.add_argument("--trials", type=positive_int, default=trials,
                   help=f"{trials_help} (default {trials})")
    p.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    if timeout is not None:
        p.add_argument(
            "--timeout", type=positive_float, default=timeout, metavar="S",
            help=f"solver budget {timeout_help}: S seconds of the deterministic work clock, "
            f"about S CPU seconds of the development machine (default {timeout:g})",
        )
    p.add_argument("--json", action="store_true", help=json_help)
    if plot:
        p.add_argument("--plot", type=output_folder, default=None, metavar="DIR", help="write PNG figures to DIR")
