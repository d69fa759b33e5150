"""``kbsdm compile``: ground a knowledge base and build its POMDP / MOMDP.

Examples::

    kbsdm compile kb/tiger
    kbsdm compile dialog --set track=knowledge -o dialog-plus.pomdpx
    kbsdm compile kb/dialog --json          # sizes and time, one JSON object
    kbsdm compile kb/tiger --text           # the ground model, like gringo --text

The model vocabulary is documented in docs/kb-language.md.  ``--set`` makes a
declared ``#external param(NAME, VALUE).`` true; ``--evidence`` is passed to
the P-log reasoner when the KB says ``initial(plog).``
"""

from __future__ import annotations

import argparse
import re
import time
from pathlib import Path

from engine.commands import _json
from engine.commands._options import evidence_pair, name_value, output_file

__all__ = [
    "add_kb_options",
    "parse_pairs",
    "prior_evidence",
    "register",
    "resolve_kb",
    "run",
]


def add_kb_options(parser: argparse.ArgumentParser) -> None:
    """KB and ``--set`` arguments shared by ``compile`` and ``check``."""
    parser.add_argument("kb", metavar="KB", help="knowledge base folder or file (or a shipped name)")
    parser.add_argument(
        "--set", metavar="NAME=VALUE", action="append", default=[], dest="params",
        type=name_value, help="make the external param(NAME, VALUE) true (repeatable)",
    )
    parser.add_argument(
        "--evidence", metavar="NAME=VALUE", action="append", default=[], type=evidence_pair,
        help="evidence for the P-log prior of `initial(plog).` (repeatable)",
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "compile",
        help="ground a KB and build its POMDP (sizes, ground text, or a model file)",
        description=__doc__.split("\n\n")[0].split(": ", 1)[1],
    )
    add_kb_options(parser)
    parser.add_argument(
        "-o", "--output", metavar="FILE", type=model_output,
        help="write the model (.pomdp Cassandra, .pomdpx APPL, .npz exact)",
    )
    parser.add_argument("--json", action="store_true", help="print sizes and time as JSON")
    parser.add_argument("--text", action="store_true", help="print the ground model program")
    parser.set_defaults(run=run, _parser=parser)


def model_output(text: str) -> str:
    """An argparse type for ``compile -o``: a writable path whose suffix names a
    model format, checked before the KB is compiled (``-o x.txt`` compiled the
    model first, then failed with exit status 1)."""
    from engine.formats import SUFFIXES

    output_file(text)  # (a folder, a missing folder: said first)
    if Path(text).suffix.lower() not in SUFFIXES:
        raise argparse.ArgumentTypeError(
            f"cannot tell the model format of {text} from its suffix: use .pomdp "
            "(Cassandra), .pomdpx (APPL) or .npz (kbsdm)")
    return text


def parse_pairs(items: list[str], what: str) -> dict[str, list[str]]:
    """``["a=b", "a=c"]`` -> ``{"a": ["b", "c"]}``; raises EngineError otherwise."""
    from engine.errors import EngineError

    out: dict[str, list[str]] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise EngineError(
                f"cannot read {what} `{item}`", hint=f"write {what} as NAME=VALUE"
            )
        out.setdefault(name.strip(), []).append(value.strip())
    return out


#: Suffixes of model files, which compile and check do not read and solve and
#: simulate read as models: those of ``engine.formats.SUFFIXES`` (a test keeps
#: them equal), written out so that the command line does not import
#: engine.formats (numpy, scipy) to parse its arguments.
MODEL_SUFFIXES = (".pomdp", ".pomdpx", ".npz")


def resolve_kb(text: str, *, plog: bool = False) -> Path:
    """The knowledge base a model task means by ``KB``: a path as typed, or
    the shipped KB of that name (:func:`engine.knowledge.resolve_kb`, whose
    error names the path and suggests a shipped KB, as ``query`` does).

    A model file is refused (``solve`` reads those), and so is a ``.plog``
    file unless ``plog`` (``check`` checks one): a P-log file alone declares
    no POMDP, and the KB folder was said to hold no ``.lp`` files.

    Raises
    ------
    EngineError
        No such path, a model file, or a ``.plog`` file where a model is built.
    """
    from engine.errors import EngineError
    from engine.knowledge import resolve_kb as resolve_path

    path = Path(text)
    if path.is_file() and path.suffix.lower() in MODEL_SUFFIXES:
        raise EngineError(
            f"{text} is a model file; this task reads a knowledge base "
            "(a folder or .lp files)",
            hint=f"`kbsdm solve {text}` solves a model file",
        )
    if not plog and path.is_file() and path.suffix.lower() == ".plog":
        raise EngineError(
            f"{text} is a P-log file, which declares no POMDP: a model is built from "
            "a knowledge base's .lp files (its .plog files give the prior)",
            hint=f"give the KB folder, e.g. {path.parent}; `kbsdm query {text} "
            "\"P(a=v)\"` asks the P-log file itself",
        )
    if path.is_file() and path.suffix.lower() not in (".lp", ".plog"):
        # (README.md was read as ASP: "README.md:1:9-10: error: unexpected character": QA 4)
        raise EngineError(
            f"{text} is neither a knowledge file (.lp, .plog) nor a model file "
            f"({', '.join(MODEL_SUFFIXES)})",
            hint="give a knowledge base folder, its .lp files, or a model file",
        )
    return resolve_path(text)


def _evidence(items: list[str]) -> dict[str, str]:
    from engine.errors import EngineError

    out = {}
    for name, values in parse_pairs(items, "evidence").items():
        if len(values) > 1:
            raise EngineError(f"evidence `{name}` is given twice")
        out[name] = values[0]
    return out


#: ``initial(plog).`` as a line of :func:`engine.compile.ground_text`.
_PLOG_PRIOR = re.compile(r"^initial\(plog\)\.", re.M)


def prior_evidence(
    kb: Path, items: list[str], params: dict[str, list[str]]
) -> dict[str, str]:
    """The ``--evidence`` pairs, refused when the KB has no P-log prior.

    Evidence only reaches the P-log reasoner of ``initial(plog).``; for any
    other KB it would be silently ignored, so that is an error.  The KB is
    grounded once more for the test, only when evidence is given.

    Raises
    ------
    EngineError
        A malformed or repeated pair, or a KB without ``initial(plog).``.
    """
    from engine.errors import EngineError

    evidence = _evidence(items)
    if evidence:
        from engine.compile import ground_text

        try:
            text = ground_text(kb, params=params)
        except EngineError:
            return evidence  # compile / check report the KB's own errors
        if not _PLOG_PRIOR.search(text):
            raise EngineError(
                f"--evidence applies to a KB whose initial belief comes from P-log, "
                f"but {kb} has no `initial(plog).`",
                hint="drop --evidence, or say `initial(plog).` in the KB's model",
            )
    return evidence


def run(args: argparse.Namespace) -> int:
    from engine.compile import compile_kb, ground_text

    kb = resolve_kb(args.kb)
    params = parse_pairs(args.params, "parameter")
    if args.text:
        print(ground_text(kb, params=params), end="")
        if not (args.json or args.output):
            return 0
    start = time.perf_counter()
    evidence = prior_evidence(kb, args.evidence, params)
    model = compile_kb(kb, params=params, prior_evidence=evidence)
    seconds = time.perf_counter() - start
    if args.output:
        from engine.formats import save_model

        save_model(model, args.output)
    sizes = model.sizes()
    if args.json:
        report = {
            "kb": str(kb),
            **sizes,
            "nonzeros": sizes["nnz_T"] + sizes["nnz_Z"],
            "momdp": model.is_momdp,
            "seconds": round(seconds, 4),
        }
        if args.output:
            report["output"] = args.output
        print(_json.dumps(report))
    elif not args.text:
        print(
            f"{kb}: {sizes['states']} states, {sizes['actions']} actions, "
            f"{sizes['observations']} observations, "
            f"{sizes['nnz_T'] + sizes['nnz_Z']} nonzeros ({seconds:.2f} s)"
            + (f" -> {args.output}" if args.output else "")
        )
    return 0
