"""``kbsdm experiment search``: SARP against CORPP, the uniform POMDP, a fixed sweep.

Table 8.1 of the dissertation (cost and success per room type) and, with
``--extra-objects K``, Fig. 8.5 (cost as non-target objects are added to the
uniform POMDP's state space and to SARP's Markov network).  Worlds place the
objects of REAL AI2-THOR scene lists at the locations of ``kb/search/map.lp``;
the relations between objects are SYNTHETIC (``domains.search.potentials``).
See :mod:`domains.search.experiment`.
"""

from __future__ import annotations

import argparse
import sys

from domains.commands.options import add_jobs_option, add_run_options, runs_workers
from engine.commands._options import choice_list, output_folder

#: The room types of the data set (``domains.search.data.ROOM_SCENES``, named here
#: so that the command line checks them without loading the search domain).
ROOMS = ("kitchen", "living_room", "bedroom", "bathroom")


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_run_options(p, trials=100, trials_help="trials per room type and level", timeout=10.0,
                    timeout_help="per POMDP")
    add_jobs_option(p)
    p.add_argument(
        "--rooms",
        type=choice_list(ROOMS, what="room type"),
        default=list(ROOMS),
        help=f"comma-separated room types of {', '.join(ROOMS)} (default all four)",
    )
    p.add_argument(
        "--extra-objects",
        type=extra_object_levels,
        default=[0],
        metavar="K",
        help="scaling levels: K runs 0..K extra objects, or a comma list "
        "such as 0,2,3 (default 0)",
    )
    p.add_argument(
        "--data",
        default=None,
        metavar="DIR",
        help="folder holding sarp_scene_graphs/ (default ../shared/data)",
    )
    p.add_argument(
        "--solver",
        default="sarsop",
        choices=("sarsop", "pbvi", "perseus", "file"),
        help="offline solver (default sarsop); `file` solves nothing and reads each "
        "POMDP's SARSOP .policy from --policies DIR (see --export-models)",
    )
    p.add_argument(
        "--export-models",
        type=output_folder,
        default=None,
        metavar="DIR",
        help="write the search POMDP of each --extra-objects level to DIR as "
        "search-<digest>.pomdpx and exit (to solve them with another solver, e.g. "
        "C++ SARSOP's pomdpsol, whose search-<digest>.policy files --solver file "
        "--policies DIR then reads)",
    )
    p.add_argument(
        "--kb",
        default=None,
        metavar="DIR",
        help="knowledge folder (default kb/search); a copy with other numbers, e.g. "
        "detector rates in world.lp, runs the experiment on them",
    )
    p.add_argument(
        "--policies",
        type=output_folder,
        default=None,
        metavar="DIR",
        help="reuse solved policies from DIR (saved there on the first run), "
        "which skips the solves",
    )


def extra_object_levels(text: str) -> list[int]:
    """An argparse type for ``--extra-objects``: ``K`` is the levels 0..K, a
    comma list (``0,2,3``) those levels; sorted, without repeats."""
    try:
        parts = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number K or a comma list of them, got `{text}`"
        ) from None
    if not parts or any(k < 0 for k in parts):
        raise argparse.ArgumentTypeError(f"levels must be whole numbers of at least 0, got `{text}`")
    levels = list(range(parts[0] + 1)) if len(parts) == 1 else parts
    return sorted(set(levels))


@runs_workers
def run_experiment(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from engine.commands._json import write_lines
    from domains.search.experiment import build_setup, plot, records, run, table
    rooms, levels = args.rooms, args.extra_objects
    if args.export_models:
        from domains.search.experiment import export_models

        for path in export_models(args.export_models, levels, kb=args.kb):
            print(path)
        return 0
    step = ("reading their policies" if args.solver == "file"
            else f"solving the search POMDP{'s' if len(levels) > 1 else ''}")
    print(f"loading data, CALCphi potentials, {step} ...", file=sys.stderr)
    setup = build_setup(
        args.data,
        rooms,
        args.seed,
        solver=args.solver,
        timeout=args.timeout,
        policies=args.policies,
        kb=args.kb,
        levels=levels,
        jobs=args.jobs,
    )
    with tqdm(
        total=args.trials * len(rooms) * len(levels), file=sys.stderr, desc="trials"
    ) as bar:
        outcomes = run(
            setup, args.trials, args.seed, extra_levels=levels, progress=bar.update,
            jobs=args.jobs,
        )
    recs = records(outcomes, args.seed)
    if args.json:
        write_lines(recs, sys.stdout)
    else:
        print(table(recs))
    if args.plot:
        for path in plot(recs, args.plot):
            print(f"plot: {path}", file=sys.stderr)
    return 0
