"""``kbsdm query``: answer ASP and probabilistic queries against a knowledge base.

Examples::

    kbsdm query kb/dialog "item(X)"
    kbsdm query intention "P(intention=interested | time=afternoon, location=library)"
    kbsdm query kb/intention "?{intention=interested} | obs(time=morning)."
    kbsdm query kb/dialog --batch queries.txt --json

A batch file holds one query a line (blank lines and ``%`` comments are
skipped); every query is answered against one grounded ASP program and one
compiled P-log program.  With ``--json`` each answer is one JSON line.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from engine.commands._options import add_loading_options

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "query",
        help="answer ASP queries (item(X)) and probabilistic ones (P(a=v | b=w))",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument(
        "kb", metavar="KB", help="knowledge base folder or file (or a shipped name)"
    )
    parser.add_argument("query", metavar="QUERY", nargs="?", help="the query")
    parser.add_argument(
        "--batch",
        metavar="FILE",
        help="answer one query per line of FILE (- reads standard input)",
    )
    parser.add_argument(
        "--json", action="store_true", help="machine-readable output (JSON lines)"
    )
    parser.add_argument(
        "--mode",
        choices=("cautious", "brave"),
        default="cautious",
        help="ASP answers true in every answer set (cautious, default) "
        "or in some (brave); with #minimize or weak constraints, the optimal "
        "answer sets only; a note on stderr says when there are several",
    )
    add_loading_options(parser)
    parser.set_defaults(run=run, _parser=parser)


def run(args: argparse.Namespace) -> int:
    from engine.errors import EngineError
    from engine.repl import Session

    if (args.query is None) == (args.batch is None):
        args._parser.error("give either QUERY or --batch FILE")
    from engine.commands.compile import parse_pairs

    session = Session.open(
        args.kb, allow_scripts=args.allow_scripts, include_lib=args.lib, mode=args.mode,
        params=parse_pairs(args.params, "parameter"),
    )
    if args.query is not None:
        answer = _ask(session, args.query, None)
        print(json.dumps(answer.to_json()) if args.json else answer.render())
        _print_note(answer)
        return 0
    path = Path("<stdin>") if args.batch == "-" else Path(args.batch)
    lines = _batch_lines(args.batch)
    status = 0
    noted = False
    hinted: set[str] = set()
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith("%"):
            continue
        try:
            answer = _ask(session, line, (path, number))
        except EngineError as exc:
            status = 1
            message = _relocate(exc.first_line(), path, number)
            # the details and notes of each error (what was impossible, and why),
            # each hint once per batch (QA 4: a batch printed the first line only)
            rest = [f"  {d}" for d in exc.details]
            rest += [_relocate(n.render(), path, number) for n in exc.notes]
            if exc.hint and exc.hint not in hinted:
                hinted.add(exc.hint)
                rest.append(f"hint: {exc.hint}")
            for other in getattr(exc, "also", ()):  # (clingo's further errors of the line)
                rest += [_relocate(x, path, number) for x in other.render().splitlines()]
            print("\n".join([message, *rest]), file=sys.stderr)
            if args.json:
                print(json.dumps({"query": text, "error": message}))
            continue
        if args.json:
            print(json.dumps(answer.to_json()))
        else:
            print(
                f"?- {text}\n{answer.render()}"
                if answer.to_json()["kind"] == "asp"
                else answer.render()
            )
        if not noted:  # (once: every ASP answer of the batch reads the same way)
            noted = _print_note(answer, batch=(path, number))
    return status


def _print_note(answer, batch: tuple[Path, int] | None = None) -> bool:
    """Say on standard error how an ASP answer reads when the program has several
    answer sets (cautious ``no``: not true in every one); whether it did.  The
    same with ``--json``: its standard output is the JSON alone."""
    from engine.repl import AspAnswer

    if not isinstance(answer, AspAnswer):
        return False
    note = answer.note() if batch is None else answer.mode_note()
    if not note:
        return False
    note = f"note: {note}" if batch is None else f"{batch[0]}:{batch[1]}: note: {note}"
    print(note, file=sys.stderr, flush=True)
    return True


def _batch_lines(batch: str) -> list[str]:
    """The lines of the batch file (``-``: standard input), decoded as UTF-8.

    Raises
    ------
    EngineError
        The file cannot be read, or it is not UTF-8 (located at the first bad
        byte, so no undecodable text reaches clingo).
    """
    from engine.errors import EngineError
    from engine.knowledge import decode_text

    if batch == "-":
        stream = getattr(sys.stdin, "buffer", None)
        if stream is None:  # a text stream (tests): already decoded
            return sys.stdin.read().splitlines()
        return decode_text(stream.read(), "<stdin>").splitlines()
    path = Path(batch)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise EngineError(
            f"cannot read the batch file {path}: {exc.strerror}"
        ) from None
    return decode_text(data, str(path)).splitlines()


def _ask(session, text: str, where: tuple[Path, int] | None):
    """``session.ask(text)``, its warnings printed to standard error as they are
    raised, before the computation they may announce (located in the batch file
    at ``where``, its path and line, as its errors are)."""
    from engine.repl import printing_warnings

    def warn(message: str) -> None:
        print(message if where is None else _relocate(message, *where), file=sys.stderr,
              flush=True)

    with printing_warnings(warn):
        return session.ask(text)


def _relocate(line: str, path: Path, number: int) -> str:
    """``<query>:1:5: ...`` from a batch line becomes ``FILE:LINE:5: ...``."""
    if line.startswith("<query>:1:"):
        return f"{path}:{number}:" + line[len("<query>:1:") :]
    if line.startswith("<query>:"):
        return f"{path}:{number}:" + line[len("<query>:") :].split(":", 1)[-1]
    return f"{path}:{number}: {line}" if line.startswith("error:") else line
