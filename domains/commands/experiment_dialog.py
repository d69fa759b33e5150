"""``kbsdm experiment dialog``: the dual-track agent against its baselines.

Simulated users ask for deliveries, a configurable share of them naming a
person or item the KB does not know; agents ``dual_track``, ``baseline_1``,
``baseline_2`` and ``fixed_n`` (see :mod:`domains.dialog.experiment`) are run
at each KB size with common random numbers.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from domains import SOLVE_CLOCK
from domains.commands.options import (
    add_jobs_option,
    add_run_options,
    ignored_options,
    runs_workers,
)
from engine.commands import _json
from engine.commands._options import (
    choice_list,
    non_negative_int,
    output_folder,
    positive_int,
    probability,
)


#: The agents (``domains.dialog.experiment.AGENTS``, named here so that the
#: command line checks them without loading the dialog domain).
AGENTS = ("dual_track", "baseline_1", "baseline_2", "fixed_n")


def kb_sizes(text: str) -> list[int]:
    """An argparse type for ``--kb-sizes``: a comma list of sizes n*n + 1, n >= 2,
    in the order given, without repeats (``17,17`` is ``17``: each size's rows,
    records and figures once).

    Checked at parse time so that ``--kb-sizes 0`` is a usage error, not a
    failure after the first sizes' dialogs have run.
    """
    try:
        sizes = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be comma-separated whole numbers, got `{text}`"
        ) from None
    if not sizes:
        raise argparse.ArgumentTypeError("names no KB size")
    for size in sizes:
        n = math.isqrt(max(size - 1, 0))
        if n < 2 or n * n + 1 != size:
            raise argparse.ArgumentTypeError(
                f"KB size {size} is not n*n + 1 for n >= 2 (e.g. 10, 17, 26, 37, 101)"
            )
    return list(dict.fromkeys(sizes))


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_run_options(p, trials=200, trials_help="dialogs per agent and KB size", timeout=10.0,
                    timeout_help="per dialog model (KB version)",
                    json_help="one tidy JSON record per (agent, KB size); with --models "
                    "instead one model-statistics object per KB size (not a tidy record: "
                    "kb_size, compile_s, the dialog_* and knowledge_* model sizes and the "
                    "planner's lower/upper/solve_s or prepare_ms/plan_ms)")
    add_jobs_option(p)
    p.add_argument(
        "--kb-sizes",
        type=kb_sizes,
        default=[17, 26, 37],
        help="comma-separated |KB| values n*n+1, repeats dropped (default 17,26,37)",
    )
    p.add_argument(
        "--share-unknown",
        type=probability,
        default=0.5,
        help="share of requests that name an unknown entity (default 0.5)",
    )
    p.add_argument(
        "--solver",
        default="sarsop",
        choices=("sarsop", "pbvi", "perseus"),
        help="offline solver of the dialog policies (default sarsop)",
    )
    p.add_argument(
        "--policies",
        type=output_folder,
        default=None,
        metavar="DIR",
        help="keep the solved policies in DIR (one file per KB version) and reuse them",
    )
    p.add_argument(
        "--planner",
        default="offline",
        choices=("offline", "online", "auto"),
        help="offline policies (--solver), an online planner (--online-planner: "
        "expectimax lookahead by default, or POMCP), or auto: offline up to "
        "--max-offline-states states, online beyond (default offline)",
    )
    p.add_argument(
        "--max-offline-states",
        type=non_negative_int,
        default=None,
        help="largest dialog model solved offline under --planner auto (default 80: "
        "a 60 s SARSOP solve certifies 24.0 at 65 states, -13.9 at 101)",
    )
    p.add_argument(
        "--online-planner",
        default=None,
        choices=("lookahead", "pomcp"),
        help="the online planner of --planner online or auto: expectimax over "
        "questions with exact belief updates (lookahead, the default) or POMCP "
        "with Q_MDP leaves",
    )
    p.add_argument(
        "--depth",
        type=positive_int,
        default=None,
        help="questions looked ahead by the lookahead planner (default 2)",
    )
    p.add_argument(
        "--width",
        type=positive_int,
        default=None,
        help="questions expanded below the root by the lookahead planner (default: "
        "all; a smaller width prunes to the best after one step, which made the "
        "planner stop early)",
    )
    p.add_argument(
        "--leaf",
        default=None,
        choices=("report", "qmdp", "offline"),
        help="lookahead leaf value: the best report at the leaf belief (a lower "
        "bound, default), Q_MDP (an upper bound) or the larger of the best report "
        "and the offline solve's lower bound (--solver, --timeout, --policies)",
    )
    p.add_argument(
        "--simulations",
        type=positive_int,
        default=None,
        help="POMCP simulations per turn (--online-planner pomcp; default 1000)",
    )
    p.add_argument(
        "--wh-accuracy",
        default=None,
        choices=("dissertation", "code"),
        help="ablation: the wh-answer accuracy curve (KB default: dissertation; "
        "code = the original code's 1/n^0.3)",
    )
    p.add_argument(
        "--threshold-form",
        default=None,
        choices=("dissertation", "code"),
        help="ablation: tau_b as in the dissertation or the original code's 1 - tau_b",
    )
    p.add_argument(
        "--knowledge-confirmation",
        default=None,
        choices=("algorithm1", "trigger", "report"),
        help="ablation: when the dual track's knowledge track asks its confirming "
        "questions for the unknowns (KB default: report = when delta > Delta and "
        "before a report; trigger = when delta > Delta; algorithm1 = never, "
        "delta > Delta augments at once)",
    )
    p.add_argument(
        "--agents",
        type=choice_list(AGENTS, what="agent"),
        default=list(AGENTS),
        help=f"comma-separated agents of {', '.join(AGENTS)} (default all four)",
    )
    p.add_argument(
        "--models",
        action="store_true",
        help="instead of dialogs: each size's model sizes, compile time and "
        "the offline solve's bounds and time or the online planner's time per call",
    )
    p.add_argument(
        "--batches",
        type=non_negative_int,
        default=0,
        metavar="K",
        help="also report each metric's standard deviation over K >= 2 consecutive "
        "batches of the trials, K at most --trials (the original experiments: 5 batches)",
    )
    p.set_defaults(_parser=p)


#: The defaults of the planner options that only some planners read (None in
#: the parser, so that an option given to a planner that ignores it is refused).
PLANNER_DEFAULTS = {
    "online_planner": "lookahead",
    "depth": 2,
    "width": None,
    "leaf": "report",
    "simulations": 1000,
    "max_offline_states": 80,
}

#: Option -> the online planner that reads it.
_READ_BY = {"depth": "lookahead", "width": "lookahead", "leaf": "lookahead",
            "simulations": "pomcp"}


def _option(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def _setting(args: argparse.Namespace, dest: str) -> Any:
    value = getattr(args, dest, None)
    return PLANNER_DEFAULTS[dest] if value is None else value


#: The dialog options that ``--models`` does not read (it compiles and solves
#: each size's models once and runs no dialog).
_DIALOG_ONLY = ("trials", "agents", "batches", "plot", "share_unknown", "jobs", "cluster")


def usage_problem(args: argparse.Namespace) -> str | None:
    """What in the options cannot work or would be ignored, before any solve or
    dialog (a usage error); None when they are consistent.

    ``--batches`` must be 0 (none) or 2..--trials; the planner options must be
    read by the planner asked for (``--depth`` with ``--planner offline`` was
    accepted and did nothing); ``--jobs`` runs the KB sizes in parallel with
    the offline and lookahead planners only.
    """
    if args.models:
        unread = ignored_options(args, _DIALOG_ONLY)
        if unread:
            return (f"argument --models: prints each KB size's model statistics and runs no "
                    f"dialog, so {unread} would be ignored; leave "
                    f"{unread} out, or run the dialogs without --models")
    if args.batches == 1:
        return ("argument --batches: 1 batch reports no standard deviation; give at least 2 "
                "(or leave --batches out)")
    if not args.models and args.batches > args.trials:
        return (f"argument --batches: cannot cut {args.trials} trial"
                f"{'' if args.trials == 1 else 's'} into {args.batches} batches; give "
                f"--batches {args.trials} or fewer, or more --trials")
    online = args.planner in ("online", "auto")
    given = [d for d in ("online_planner", *_READ_BY) if getattr(args, d, None) is not None]
    if not online and given:
        return (f"argument {_option(given[0])}: configures the online planner, which "
                f"--planner {args.planner} does not use; add --planner online or auto")
    kind = _setting(args, "online_planner")
    for dest in given:
        reader = _READ_BY.get(dest)
        if reader is not None and reader != kind:
            return (f"argument {_option(dest)}: is read by the {reader} planner only; "
                    f"add --online-planner {reader}")
    if args.planner != "auto" and args.max_offline_states is not None:
        return ("argument --max-offline-states: chooses between the offline and the online "
                "planner under --planner auto only; add --planner auto")
    if (not args.models and online and kind == "pomcp" and args.jobs != 1
            and len(args.kb_sizes) > 1):
        return ("argument --jobs: runs the KB sizes in parallel with the offline and "
                "lookahead planners only; POMCP's random stream runs on from one size to "
                "the next: give --jobs 1 with --online-planner pomcp")
    return None


def make_policy(args: argparse.Namespace):  # a planners.dialog Policy
    """The dialog planner the options ask for (one object serves every KB size)."""
    from planners.dialog import (
        LookaheadPolicy,
        OnlinePolicy,
        PolicyCache,
        SizeSwitchPolicy,
    )

    offline = PolicyCache(
        solver=args.solver, timeout=args.timeout, seed=args.seed, folder=args.policies,
        clock=SOLVE_CLOCK,
    )
    online: Any
    if _setting(args, "online_planner") == "pomcp":
        online = OnlinePolicy(_setting(args, "simulations"), seed=args.seed)
    else:
        online = LookaheadPolicy(
            _setting(args, "depth"), leaf=_setting(args, "leaf"),
            width=_setting(args, "width"), offline=offline,
        )
    if args.planner == "offline":
        return offline
    if args.planner == "online":
        return online
    return SizeSwitchPolicy(offline, online, _setting(args, "max_offline_states"))


def run_experiment(args: argparse.Namespace) -> int:
    """Refuse inconsistent options as a usage error (exit status 2, before any
    solve, dialog or cluster start), then run."""
    problem = usage_problem(args)
    if problem is not None:
        parser = getattr(args, "_parser", None)
        if parser is None:
            from engine.errors import EngineError

            raise EngineError(problem)
        parser.error(problem)
    return _run(args)


@runs_workers
def _run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from domains.dialog.experiment import plot, run, table

    sizes = args.kb_sizes
    overrides = {}
    if args.wh_accuracy:
        overrides["wh_accuracy_form"] = args.wh_accuracy
    if args.threshold_form:
        overrides["belief_threshold_form"] = args.threshold_form
    if args.knowledge_confirmation:
        overrides["knowledge_confirmation"] = args.knowledge_confirmation
    planner = make_policy(args)
    if args.models:
        from domains.dialog.experiment import model_sizes

        # each size's planner: under auto the offline one up to
        # --max-offline-states states, the online one beyond (the row says which)
        limit = None
        if args.planner == "offline":
            offline, online = planner, None
        elif args.planner == "online":
            offline, online = None, planner
        else:
            offline, online, limit = planner.offline, planner.online, planner.max_offline_states
        for row in model_sizes(sizes, offline, overrides=overrides, online=online,
                               max_offline_states=limit):
            print(
                _json.dumps(row)
                if args.json
                else "  ".join(
                    f"{k}={v:.2f}" if isinstance(v, float) else f"{k}={v}"
                    for k, v in row.items()
                )
            )
        return 0
    with tqdm(
        total=None, file=sys.stderr, desc="dialogs", disable=not sys.stderr.isatty()
    ) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        records = run(
            args.trials,
            args.seed,
            sizes,
            args.agents,
            share_unknown=args.share_unknown,
            policy=lambda _size: planner,
            progress=progress,
            overrides=overrides,
            batches=args.batches,
            jobs=args.jobs,
        )
    if args.json:
        _json.write_lines(records, sys.stdout)  # (the records' own key order)
    else:
        print(table(records))
    offline = getattr(planner, "offline", planner)
    for states, lower, upper, seconds in getattr(offline, "stats", {}).values():
        print(
            f"solved: {states} states, bounds [{lower:.2f}, {upper:.2f}] "
            f"in {seconds:.1f} s ({args.solver})",
            file=sys.stderr,
        )
    if args.plot:
        for path in plot(records, Path(args.plot)):
            print(f"plot: {path}", file=sys.stderr)
    return 0
