"""``kbsdm check``: validate a model knowledge base and report every problem.

Examples::

    kbsdm check kb/dialog
    kbsdm check kb/dialog --set track=knowledge
    kbsdm check my-kb/ --json

Unlike ``compile``, which stops at the first error, ``check`` goes on through
every action and distribution and prints all problems (each in the
``path:line:col: error: ...`` form), then exits 1; it exits 0 when the KB
compiles.
"""

from __future__ import annotations

import argparse
import sys

from engine.commands import _json

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    from engine.commands.compile import add_kb_options

    parser = subparsers.add_parser(
        "check",
        help="validate a model KB and report every problem found",
        description=__doc__.split("\n\n")[0].split(": ", 1)[1],
    )
    add_kb_options(parser)
    parser.add_argument("--json", action="store_true", help="print the problems as JSON")
    parser.set_defaults(run=run, _parser=parser)


def run(args: argparse.Namespace) -> int:
    from engine.commands.compile import parse_pairs, prior_evidence, resolve_kb
    from engine.compile import check_kb

    from engine.compile import has_model_files
    from engine.knowledge import load_kb

    kb = resolve_kb(args.kb, plog=True)
    params = parse_pairs(args.params, "parameter")
    knowledge = load_kb(kb)
    plog_only = bool(knowledge.plog_files) and not has_model_files(knowledge)
    if plog_only and (args.params or args.evidence):
        args._parser.error(
            f"{'--set' if args.params else '--evidence'} applies to a model, and {kb} holds "
            "P-log files only (no .lp model); drop it")
    problems = check_kb(
        knowledge, params=params, prior_evidence=prior_evidence(kb, args.evidence, params)
    )
    if args.json:
        print(_json.dumps({
            "kb": str(kb),
            "ok": not problems,
            "model": not plog_only,
            "problems": [
                {
                    "error": type(p).__name__,
                    "location": str(p.span) if p.span is not None else None,
                    "message": p.message,
                    "text": p.render(),
                }
                for p in problems
            ],
        }))
    else:
        for p in problems:
            print(p.render(), file=sys.stderr)
        if problems:
            print(f"{kb}: {len(problems)} problem{'s' if len(problems) != 1 else ''}", file=sys.stderr)
        else:
            print(f"{kb}: ok" + (" (P-log files only: no model to build)" if plog_only else ""))
    return 1 if problems else 0

