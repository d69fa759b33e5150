"""``kbsdm repl``: query a knowledge base interactively (see :mod:`engine.repl`)."""

from __future__ import annotations

import argparse

from engine.commands._options import add_loading_options

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "repl",
        help="interactive queries, run-time facts and entity editing",
        description="An interactive session over a knowledge base: ?- item(X). "
        "for ASP queries, P(a=v | b=w) for probabilities, :help for commands.",
    )
    parser.add_argument(
        "kb", metavar="KB", nargs="*", help="knowledge base folders or files"
    )
    add_loading_options(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from engine.commands.compile import parse_pairs
    from engine.repl import Session, run_repl

    session = Session.open(
        args.kb or None, allow_scripts=args.allow_scripts, include_lib=args.lib,
        params=parse_pairs(args.params, "parameter"),
    )
    return run_repl(session, debug=args.debug)
