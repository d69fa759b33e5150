"""``kbsdm dialog [KB]``: talk with the dual-track dialog agent in the terminal.

The robot asks "How can I help you?", then its questions, and says what it
will do at the end.  When the request names a person or an item the KB does
not know, the knowledge track notices, the robot asks for the name and adds
it to ``KB/learned.lp`` (a later run knows it).  Answers the robot cannot
read count as noise, as in the dissertation; Ctrl-D ends the dialog.

The dialog POMDP and its knowledge-track twin are compiled from ``KB``
(default: the shipped ``dialog`` KB).  ``--planner sarsop`` (the default)
solves each KB version offline once, before its first question, on the
deterministic work clock (``--timeout`` work seconds, about CPU seconds of the
development machine), so the same ``--seed`` gives the same dialog to the same
answers (``--policy-dir`` keeps those policies between runs); ``--planner
lookahead`` plans online from the current belief by expectimax over the next
questions (``--depth``; for KBs too large to solve), ``--planner pomcp`` by
Monte Carlo tree search.

A ``KB/learned.lp`` that kbsdm's entity editor did not write (a hand-written
list) is refused before the first question: the dialog could not write the
names it learns there.  A name question gets the reason for each name it
cannot use; after three answers without a usable name the robot gives up
learning and ends the dialog.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from engine.commands._options import output_folder, positive_float, positive_int, seed


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "dialog",
        help="talk with the dialog agent that learns new people and items",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "kb",
        nargs="?",
        default="dialog",
        metavar="KB",
        help="dialog knowledge base folder (default: the shipped `dialog`)",
    )
    p.add_argument(
        "--planner",
        choices=("pomcp", "sarsop", "lookahead"),
        default="sarsop",
        help="offline SARSOP per KB version (default: on the shipped KB a 10 s "
        "solve asks about 7 questions and is right 95%% of the time), online "
        "expectimax over the next questions (lookahead), or online POMCP "
        "(right as often, about twice the questions)",
    )
    p.add_argument(
        "--depth",
        type=positive_int,
        default=None,
        help="questions looked ahead by --planner lookahead (default 2)",
    )
    p.add_argument(
        "--simulations",
        type=positive_int,
        default=None,
        help="POMCP simulations per question, with --planner pomcp (default 1000)",
    )
    p.add_argument(
        "--timeout",
        type=positive_float,
        default=None,
        metavar="S",
        help="SARSOP budget per KB version: S seconds of the deterministic work "
        "clock, about S CPU seconds of the development machine (default 10; the "
        "same --seed gives the same policy, whatever the load)",
    )
    p.add_argument(
        "--seed",
        type=seed,
        default=0,
        help="seed of the solver and of the noise for unreadable answers: the same "
        "seed and the same answers give the same dialog with every planner (default 0)",
    )
    p.add_argument(
        "--max-turns",
        type=positive_int,
        default=None,
        help="report the most likely request after N turns (default: KB's max_turns)",
    )
    p.add_argument(
        "--policy-dir",
        type=output_folder,
        default=None,
        help="folder that keeps solved policies between runs (--planner sarsop)",
    )
    p.set_defaults(run=run, _parser=p)


#: The options that only one planner reads (given with another, they did nothing).
_PLANNER_OPTIONS = {"depth": "lookahead", "simulations": "pomcp", "timeout": "sarsop",
                    "policy_dir": "sarsop"}


def _check_planner_options(args: argparse.Namespace) -> None:
    for option, planner in _PLANNER_OPTIONS.items():
        if getattr(args, option) is not None and args.planner != planner:
            name = "--" + option.replace("_", "-")
            args._parser.error(f"{name} is read by --planner {planner} only "
                               f"(this dialog plans with {args.planner})")


def run(args: argparse.Namespace) -> int:
    import dataclasses

    import numpy as np

    from domains import SOLVE_CLOCK
    from domains.dialog.agent import run_dialog
    from engine.errors import EngineError
    from engine.knowledge import resolve_kb
    from planners.dialog import (
        DualTrackManager,
        LookaheadPolicy,
        ManagerSettings,
        OnlinePolicy,
        PolicyCache,
    )

    _check_planner_options(args)
    root = resolve_kb(args.kb)
    if not root.is_dir():
        raise EngineError(
            f"{root}: the dialog KB must be a folder (it learns into learned.lp)"
        )
    if not os.access(root, os.W_OK):
        # the agent writes each name it learns before it goes on (the models
        # regrow from the files), so a read-only folder ends such a dialog
        print(f"warning: {root} is read-only: a dialog that learns a new name will stop "
              "there with an error (copy the KB to a writable folder to let it learn)",
              file=sys.stderr, flush=True)
    _check_learned_file(root)
    settings = ManagerSettings.from_kb(root)
    if args.max_turns is not None:
        settings = dataclasses.replace(settings, max_turns=args.max_turns)
    if args.planner == "sarsop":
        # the work clock, as the experiments: the same seed gives the same policy
        policy: Any = PolicyCache(
            timeout=10.0 if args.timeout is None else args.timeout, seed=args.seed,
            folder=args.policy_dir, clock=SOLVE_CLOCK
        )
    elif args.planner == "lookahead":
        policy = LookaheadPolicy(args.depth or 2)
    else:
        policy = OnlinePolicy(args.simulations or 1000, seed=args.seed)
    print("(reading the knowledge base...)", flush=True)
    manager = DualTrackManager(root, policy=policy, settings=settings)
    if args.planner == "sarsop":
        policy.policy(manager.model)  # solve before the first question

    def say(text: str) -> None:
        print(f"Robot: {text}", flush=True)

    # Bytes that are not UTF-8 arrive as lone surrogates instead of raising
    # in the middle of the stream's buffer (which lost the rest of a piped input).
    reconfigure = getattr(sys.stdin, "reconfigure", None)
    if reconfigure is not None:
        reconfigure(errors="surrogateescape")

    def listen(prompt: str) -> str | None:
        say(prompt)
        try:
            line = input("> ")
        except EOFError:
            print(flush=True)
            return None
        except UnicodeDecodeError:  # (a stream that cannot be reconfigured)
            return ""
        if any("\udc80" <= c <= "\udcff" for c in line):
            return ""  # unreadable bytes: noise, like any unreadable answer
        return line

    outcome = run_dialog(manager, listen, say, np.random.default_rng(args.seed))
    if outcome.report is None:
        say("Goodbye.")
    for sort, name in outcome.learned:
        print(f"learned {sort}({name}) -> {root / 'learned.lp'}", flush=True)
    sys.stdout.flush()
    return 0


def _check_learned_file(root: Any) -> None:
    """Refuse, before the first question, a ``learned.lp`` the dialog could not
    write its names to (a file kbsdm's entity editor did not write).

    The entity editor reads the file the same way when the dialog learns a
    name; found only then, the error ended a dialog the person had answered
    to the end, without its report.
    """
    from engine.errors import EngineError
    from engine.kb_edit import _read_generated
    from engine.knowledge import GENERATED_FILE

    path = root / GENERATED_FILE
    if path.is_dir():  # (QA 20: "cannot read the file: Is a directory", no path)
        raise EngineError(
            f"{path} is a folder: the dialog writes each name it learns to a file of that name",
            hint="rename or remove the folder (the dialog then starts a learned.lp of its own)",
        )
    try:
        _read_generated(path)
    except EngineError as exc:
        raise EngineError(
            exc.message if exc.span is not None else f"{path}: {exc.message}",
            span=exc.span,
            details=[*exc.details,
                     "the dialog writes each name it learns to this file"],
            hint=f"move that file's knowledge to another .lp file of {root} (the dialog "
            "then starts a learned.lp of its own), or talk with a copy of the KB without it",
        ) from None
