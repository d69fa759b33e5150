"""The options every experiment command shares: trials, seed, solve budget, output.

One place defines them so that their names, checks and help texts agree
across ``kbsdm experiment NAME`` (and ``kbsdm objects experiment``): in
particular ``--timeout`` is a budget on the solver's deterministic work clock
(:data:`domains.SOLVE_CLOCK`), which every experiment uses so that the same
seed gives the same numbers on any machine.
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Callable, Iterable

from engine.commands._options import output_folder, positive_float, positive_int, seed

__all__ = ["add_cluster_option", "add_jobs_option", "add_run_options", "cluster_address",
           "ignored_options", "jobs_count", "positive_int", "runs_workers"]


def jobs_count(text: str) -> int | str:
    """``--jobs``: a positive worker count, or ``auto`` (kept as ``"auto"``: one per core
    this process may use, or every CPU of the cluster with ``--cluster``)."""
    if text.strip().lower() == "auto":
        return "auto"
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer or `auto`, actual `{text}`")
    return n


def cluster_address(text: str) -> str:
    """``--cluster``: ``local``, ``auto``, ``HOST:PORT`` or ``ray://HOST:PORT``."""
    form = text.strip()
    if form in ("local", "auto") or form.startswith("ray://") or (
        ":" in form and form.rsplit(":", 1)[1].isdigit() and form.rsplit(":", 1)[0]
    ):
        return form
    raise argparse.ArgumentTypeError(
        f"must be `local`, `auto`, HOST:PORT or ray://HOST:PORT, actual `{text}`"
    )


def add_jobs_option(p: argparse.ArgumentParser) -> None:
    """``--jobs N`` and ``--cluster ADDRESS``: solve independent models in N worker
    processes, here or on a Ray cluster (the numbers do not change)."""
    p.add_argument(
        "--jobs", "-j", type=jobs_count, default=1, metavar="N",
        help="solve independent models in N worker processes, or `auto` for one per core "
        "(default 1); work-clock solves give the same numbers with any N",
    )
    add_cluster_option(p)


def add_cluster_option(p: argparse.ArgumentParser) -> None:
    """``--cluster ADDRESS``: the ``--jobs`` workers on a Ray cluster (needs Ray)."""
    p.add_argument(
        "--cluster", type=cluster_address, default=None, metavar="ADDRESS",
        help="run the --jobs workers on a Ray cluster: `local` (a Ray instance started here), "
        "`auto` (the cluster of RAY_ADDRESS or of `ray start --head`) or HOST:PORT of its head; "
        "--jobs auto is then every CPU of the cluster (needs `pip install 'kbsdm[cluster]'`)",
    )


def runs_workers(command: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """A command that runs its ``--jobs`` worker pools where ``--cluster`` says (here by default)."""

    @functools.wraps(command)
    def wrapped(args: argparse.Namespace) -> int:
        from planners.solvers.parallel import use_cluster

        with use_cluster(getattr(args, "cluster", None)):
            return command(args)

    return wrapped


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


def ignored_options(args: argparse.Namespace, dests: Iterable[str]) -> str:
    """Those of ``dests`` given a value other than the parser's default, as
    option text (``--trials, --plot and --jobs``; "" if none): the options a
    mode that does not read them (``experiment dialog --models``,
    ``experiment search --export-models``) refuses instead of ignoring.
    Without the parser (``args._parser``, an API caller) nothing is refused."""
    parser = getattr(args, "_parser", None)
    if parser is None:
        return ""
    given = ["--" + d.replace("_", "-") for d in dests
             if hasattr(args, d) and getattr(args, d) != parser.get_default(d)]
    if len(given) > 1:
        return ", ".join(given[:-1]) + " and " + given[-1]
    return given[0] if given else ""
