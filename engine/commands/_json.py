"""Strict JSON for every ``--json`` output of the tasks.

Python's :mod:`json` writes ``NaN`` and ``Infinity`` by default, which are
not JSON: ``jq`` and most parsers refuse the whole document.  Numbers that are
not finite (a confidence interval from one episode, an unbounded value) are
written as ``null`` instead, and the encoder runs with ``allow_nan=False`` so
that nothing non-finite can slip through.
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Iterable, Mapping
from typing import IO, Any

__all__ = ["dumps", "finite_or_none", "write_lines"]


def finite_or_none(value: Any) -> Any:
    """``value`` with every non-finite number, however deeply nested, as None.

    Mappings, lists and tuples are copied (tuples become lists, as JSON has
    them); numpy scalars and arrays become plain Python numbers and lists.
    """
    if isinstance(value, Mapping):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    if isinstance(value, (bool, numbers.Integral)) or value is None:
        return int(value) if type(value).__module__ == "numpy" else value
    if isinstance(value, numbers.Real):
        number = float(value)
        return number if math.isfinite(number) else None
    if hasattr(value, "tolist") and hasattr(value, "dtype"):  # a numpy array
        return finite_or_none(value.tolist())
    return value


def dumps(value: Any, **kwargs: Any) -> str:
    """:func:`json.dumps` of ``value`` with non-finite numbers as ``null``."""
    return json.dumps(finite_or_none(value), allow_nan=False, **kwargs)


def write_lines(
    records: Iterable[Mapping[str, Any]], out: IO[str], *, sort_keys: bool = False
) -> None:
    """Records as JSON lines (one object a line), non-finite numbers as ``null``."""
    for record in records:
        out.write(dumps(record, sort_keys=sort_keys) + "\n")
    out.flush()
