"""Options and argparse value types several tasks share.

The value types turn a bad option value (``--seed -1``, ``--timeout nan``,
``--episodes 0``) into an argparse usage error: exit status 2 and the
message ``kbsdm TASK: error: argument --seed: must be at least 0, got -1``
under the task's own usage line, before any work starts.  Every task in
``engine``, ``planners`` and ``domains`` uses these (the dependency rule lets
``planners`` and ``domains`` import ``engine``, never the reverse).
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Sequence

__all__ = [
    "add_loading_options",
    "choice_list",
    "evidence_pair",
    "folder_problem",
    "non_negative_float",
    "non_negative_int",
    "output_file",
    "output_folder",
    "positive_float",
    "positive_int",
    "probability",
    "seed",
]


def add_loading_options(parser: argparse.ArgumentParser) -> None:
    """``--no-lib``, ``--allow-scripts`` and ``--set``: how knowledge files are loaded."""
    parser.add_argument(
        "--no-lib",
        dest="lib",
        action="store_false",
        help="do not load the shipped model vocabulary kb/lib/*.lp (loaded by default)",
    )
    parser.add_argument(
        "--allow-scripts",
        action="store_true",
        help="allow #script blocks in knowledge files (they run arbitrary code)",
    )
    parser.add_argument(
        "--set", metavar="NAME=VALUE", action="append", default=[], dest="params",
        type=name_value,
        help="make the run-time parameter param(NAME, VALUE) true, as `kbsdm compile --set` "
        "does (repeatable; the other param/2 externals are false)",
    )


def name_value(text: str) -> str:
    """An argparse type for ``NAME=VALUE`` options (``--set``, ``--evidence``):
    a missing ``=``, name or value is a usage error at parse time (it was
    found after the KB was loaded, exit status 1).  Returns the text as given;
    :func:`engine.commands.compile.parse_pairs` splits it."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise argparse.ArgumentTypeError(
            f"cannot read `{text}`: write NAME=VALUE")
    return text


def evidence_pair(text: str) -> str:
    """An argparse type for ``--evidence``: ``NAME=VALUE`` and nothing else.

    The prior's evidence is a set of observed values.  The other conditions
    of a P-log query (``a!=v``, ``do(a=v)``, ``obs(...)``) were split at the
    ``=`` and named an unknown attribute `` `user!` `` or `` `do(time` ``;
    they are refused as such.  An attribute with arguments (``color(cup)=red``)
    is fine.  Returns the text as given.
    """
    name_value(text)
    name, _, value = text.partition("=")
    name, value = name.strip(), value.strip()
    condition = None
    if name.endswith("!"):
        condition = "`!=` (a value ruled out)"
    elif name.split("(", 1)[0].strip() in ("do", "obs") and "(" in name:
        condition = f"`{name.split('(', 1)[0].strip()}(...)`"
    elif "=" in value or ("," in value and "(" not in value):
        condition = "several pairs in one option"
    elif name.count("(") != name.count(")") or value.count("(") != value.count(")"):
        condition = "a condition in brackets"
    if condition is not None:
        raise argparse.ArgumentTypeError(
            f"cannot read `{text}`: --evidence takes NAME=VALUE only, the observed value of "
            f"a P-log attribute; {condition}: not evidence for the prior (give each "
            "observed value as its own --evidence NAME=VALUE; `kbsdm query KB "
            "\"P(a=v | b!=w, do(c=u))\"` asks with the other conditions)")
    return text


def _whole_number(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a whole number, got `{text}`"
        ) from None


def finite_number(text: str) -> float:
    """An argparse type: any finite number (a value that may be negative or 0)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got `{text}`") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got `{text}`")
    return value


def _int_at_least(text: str, low: int, must: str = "must be at least") -> int:
    value = _whole_number(text)
    if value < low:
        raise argparse.ArgumentTypeError(f"{must} {low}, got {value}")
    return value


def int_at_least(low: int) -> Callable[[str], int]:
    """An argparse type: an integer of at least ``low`` (``--folds``: 2)."""

    def parse(text: str) -> int:
        return _int_at_least(text, low)

    parse.__name__ = f"integer of at least {low}"  # (argparse's name for the type)
    return parse


def int_list(low: int = 1) -> Callable[[str], list[int]]:
    """An argparse type: a comma list of integers of at least ``low`` (``1,2,4``)."""

    def parse(text: str) -> list[int]:
        items = [x.strip() for x in text.split(",") if x.strip()]
        if not items:
            raise argparse.ArgumentTypeError("names no number")
        return [_int_at_least(x, low) for x in items]

    parse.__name__ = "list of integers"
    return parse


def float_list(text: str) -> list[float]:
    """An argparse type: a comma list of numbers greater than 0 (budgets: ``1,10,60``)."""
    items = [x.strip() for x in text.split(",") if x.strip()]
    if not items:
        raise argparse.ArgumentTypeError("names no number")
    return [positive_float(x) for x in items]


def existing_folder(text: str) -> str:
    """An argparse type: a folder that exists (read from)."""
    if not os.path.isdir(text):
        raise argparse.ArgumentTypeError(
            f"{text} {'is not a folder' if os.path.exists(text) else 'does not exist'}")
    return text


def existing_file(text: str) -> str:
    """An argparse type: a file that exists (read from)."""
    if not os.path.isfile(text):
        raise argparse.ArgumentTypeError(
            f"{text} {'is not a file' if os.path.exists(text) else 'does not exist'}")
    return text


def positive_int(text: str) -> int:
    """An argparse type: an integer of at least 1 (trial counts, episodes, depths)."""
    return _int_at_least(text, 1)


def non_negative_int(text: str) -> int:
    """An argparse type: an integer of at least 0."""
    return _int_at_least(text, 0)


def seed(text: str) -> int:
    """An argparse type for ``--seed``: a non-negative integer.

    numpy's generators take only seeds >= 0; refusing a negative one here
    gives a usage error instead of a traceback deep inside a solver.
    """
    return _int_at_least(text, 0, "must be a whole number of at least")


def positive_float(text: str) -> float:
    """An argparse type: a finite number greater than 0 (time limits, scales)."""
    value = finite_number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be greater than 0, got {text}")
    return value


def non_negative_float(text: str) -> float:
    """An argparse type: a finite number of at least 0 (gaps, tolerances)."""
    value = finite_number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be at least 0, got {text}")
    return value


def fraction(text: str) -> float:
    """An argparse type: a share greater than 0 and at most 1 (a part of a track)."""
    value = finite_number(text)
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must lie in (0, 1], got {text}")
    return value


def probability(text: str) -> float:
    """An argparse type: a number in [0, 1] (shares, thresholds)."""
    value = finite_number(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must lie in [0, 1], got {text}")
    return value


def choice_list(
    choices: Sequence[str], *, what: str = "name"
) -> Callable[[str], list[str]]:
    """An argparse type: a comma-separated, non-empty list of ``choices``.

    The result keeps the order given, without repeats.  An unknown name or an
    empty list is a usage error that lists the choices (with a did-you-mean).
    """
    from engine.errors import did_you_mean

    def parse(text: str) -> list[str]:
        names = list(dict.fromkeys(s.strip() for s in text.split(",") if s.strip()))
        if not names:
            raise argparse.ArgumentTypeError(
                f"names no {what}; choose from {', '.join(choices)}"
            )
        for name in names:
            if name not in choices:
                hint = did_you_mean(name, choices)
                raise argparse.ArgumentTypeError(
                    f"unknown {what} `{name}`; choose from {', '.join(choices)}"
                    + (f". {hint}" if hint else "")
                )
        return names

    parse.__name__ = f"{what} list"  # argparse names the type in some messages
    return parse


def output_file(text: str) -> str:
    """An argparse type for a file a task writes at its end (``-o FILE``).

    Checked before the work starts, so that a long solve or compile is not
    lost to a path that cannot be written: the path must not be a folder and
    its folder must exist and be writable.  Returns the text as given.
    """
    from pathlib import Path

    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"cannot write {text}: it is a folder")
    folder = path.parent
    if not folder.is_dir():
        reason = (f"{folder} is a file, not a folder" if folder.exists()
                  else f"the folder {folder} does not exist")
        raise argparse.ArgumentTypeError(f"cannot write {text}: {reason}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(
            f"cannot write {text}: the folder {folder} is not writable"
        )
    return text


def output_folder(text: str) -> str:
    """An argparse type for a folder a task creates and writes into.

    The folder may be missing (the task creates it) but must not be an
    existing file; found before the run instead of at its end.
    """
    from pathlib import Path

    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(
            f"{text} is a file, not a folder; give a folder (it is created if missing)"
        )
    # the folder itself, or the nearest folder above it that exists, is where
    # the task will write (or create it): it must let us
    existing = path
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise argparse.ArgumentTypeError(
            f"cannot create {text}: {existing} is not a folder"
        )
    if not os.access(existing, os.W_OK | os.X_OK):
        what = "write into" if existing == path else "create"
        raise argparse.ArgumentTypeError(
            f"cannot {what} {text}: the folder {existing} is not writable"
        )
    return text


def folder_problem(path: str | os.PathLike[str]) -> str | None:
    """Why files cannot be written into the existing folder ``path``, or None.

    For options naming a knowledge folder a task writes into at its end
    (``--write-kb``): checked before the work so it is not lost.
    """
    if not os.path.lexists(path):
        return "does not exist"
    if not os.path.isdir(path):
        return "is not a folder"
    if not os.access(path, os.W_OK | os.X_OK):
        return "is not writable"
    return None
