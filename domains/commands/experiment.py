"""``kbsdm experiment NAME ...``: run an experiment of the dissertation.

Each experiment is a module named in :data:`EXPERIMENTS` that exposes
``add_arguments(parser)`` and ``run_experiment(args) -> int``; it is imported
only when chosen.  Every experiment takes ``--trials`` and ``--seed`` (same
seed, same numbers), prints a table or ``--json``, and writes its plots as
PNG files.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path
from typing import Any

from domains.commands.options import add_run_options
from engine.commands import _json
from engine.commands._options import output_folder

#: name -> (module, one-line description)
EXPERIMENTS: dict[str, tuple[str, str]] = {
    "all": (
        "domains.commands.experiment_all",
        "every table of the README's Results section, one run after another (about 45 min on 2 cores)",
    ),
    "corpp": (
        "domains.commands.experiment",
        "CORPP/LCORPP strategies on simulated passers-by (kb/intention)",
    ),
    "dialog": (
        "domains.commands.experiment_dialog",
        "dual-track dialog agent vs baselines I, II and fixed-N (kb/dialog)",
    ),
    "intention": (
        "domains.commands.experiment_intention",
        "LCORPP: six strategies on real trajectories, knowledge levels, partial tracks, augmentation (kb/intention)",
    ),
    "objects": (
        "domains.commands.objects",
        "multi-modal object-property identification: MOMDP vs baselines (kb/objects)",
    ),
    "search": (
        "domains.commands.experiment_search",
        "SARP object search: scene-graph reasoning vs CORPP, uniform POMDP, predefined sweep (kb/search)",
    ),
}


#: what `kbsdm experiment --help` says (the module docstring is for developers: QA 4)
_USER_HELP = """\
Run an experiment of the dissertation on the shipped knowledge.

Each experiment takes --trials and --seed (same seed, same numbers, but for
wall-clock timings: the objects MOMDP's policy_seconds), prints a
table or, with --json, tidy records, and writes its plots as PNG files with
--plot DIR; `all` runs the README's tables (--seed, --scale, --out DIR).
`kbsdm experiment NAME --help` lists an experiment's options."""


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "experiment",
        help="run an experiment of the dissertation on the shipped knowledge",
        description=_USER_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    names = p.add_subparsers(dest="experiment", metavar="NAME")
    for name, (module_name, text) in EXPERIMENTS.items():
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and module_name.startswith(exc.name):
                continue  # experiment not built yet
            raise
        sub = names.add_parser(name, help=text, description=text)
        module.add_arguments(sub)
        sub.set_defaults(run=module.run_experiment)
    p.set_defaults(run=lambda args: _usage(p))


def _usage(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    return 2


# -- the CORPP experiment ------------------------------------------------------


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_run_options(p, trials=200, trials_help="simulated trials", timeout=30.0,
                    timeout_help="per policy (each is solved to gap 1e-3 first)")
    p.add_argument("--kb", default=None, help="knowledge base folder (default: the shipped one)")
    p.add_argument("--out", type=output_folder, default=None, metavar="DIR",
                   help="the same as --plot DIR (its earlier name)")
    p.set_defaults(_parser=p)


def run_experiment(args: argparse.Namespace) -> int:
    from domains.commands.demo import corpp_section

    if args.plot and args.out and Path(args.plot) != Path(args.out):
        args._parser.error(f"--out is another name of --plot; got --plot {args.plot} "
                           f"and --out {args.out}: give one folder")
    folder = args.plot or args.out
    # (--json: tidy records, one line per strategy, as every experiment prints;
    # written before the figure, so a folder that cannot be written loses none)
    result = corpp_section(
        kb=args.kb, trials=args.trials, seed=args.seed, timeout=args.timeout,
        out=Path(folder) if folder else None, quiet=args.json, number="",
        records=(lambda rs: (_json.write_lines(rs, sys.stdout), sys.stdout.flush()))
        if args.json else None,
    )
    if args.json:
        # what the records do not hold, to stderr: which classifier rules were simulated
        text = result["corpp"].get("classifier", {}).get("text")
        if text:
            print(text, file=sys.stderr)
    return 0
