"""Helpers shared by the model-file readers and writers.

The ``kbsdm`` header
--------------------
Cassandra ``.pomdp`` and APPL ``.pomdpx`` files have no room for what a model
compiled from a knowledge base carries beyond its tensors: named factors,
pruned spaces, special elements (``term``), observable factors, terminal
states and the model's name.  The writers store these as one JSON object --
in a ``#kbsdm {...}`` comment line of a ``.pomdp`` file, in the
``<Description>`` of a ``.pomdpx`` file -- and the readers restore them, so a
round trip is exact.  Other tools ignore comments and descriptions, and the
tensors in the file are complete without the header.

Keys (all optional): ``name``; ``states``, ``actions``, ``observations``
(a space, see :func:`space_to_json`); ``observable`` (factor names);
``terminal`` (state indices); ``augment`` (``.pomdpx`` only: ``false`` when
the ``ObsVar`` already holds the whole observation of a MOMDP); ``initial``
(``.pomdpx`` only: the exact initial belief, where the per-factor
``InitialStateBelief`` tables give it only up to rounding).

A header's labels also undo the writers' renaming: names that are not
identifiers, and Cassandra's reserved words (:data:`CASSANDRA_RESERVED`), are
written under other names (``start`` as ``start_``).  Only a comment of the
header's form is read as the header (see :func:`find_header`).
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.sparse as sp

from engine.errors import ModelError, SourceSpan
from engine.model import ATOL
from engine.spaces import Factor, Space

__all__ = [
    "HEADER_VERSION",
    "READ_TOL",
    "CASSANDRA_RESERVED",
    "find_header",
    "legal_names",
    "model_differences",
    "normalize_rows",
    "space_from_json",
    "space_to_json",
]

HEADER_VERSION = 1

#: A row (or the initial belief) whose sum is this close to 1 is rescaled to
#: sum to 1 by the readers.  Benchmark files print probabilities with six
#: digits (``0.333333`` three times; 841 times ``0.00118906``), so their rows
#: miss 1 by up to ~1e-6; pomdp-solve accepts rows within 1e-5 the same way.
READ_TOL = 1e-5

#: The most values a space of a model file may count (``states: N``,
#: ``<NumValues>``): each is a label in memory, and a flat model's arrays
#: grow with their square; a count past it is refused, not a MemoryError.
MAX_VALUES = 10_000_000


def check_count(n: int, what: str, span: SourceSpan) -> None:
    """Refuse a space of ``n`` values past :data:`MAX_VALUES` (``what``: e.g. ``states:``)."""
    if n > MAX_VALUES:
        raise ModelError(f"{what} counts {n} values, more than kbsdm's flat models hold "
                         f"({MAX_VALUES:,})", span=span,
                         hint="a model this large needs a factored or generative form "
                         "(e.g. POMCP on a simulator)")

_LEGAL = re.compile(r"[A-Za-z][A-Za-z0-9_\-]*\Z")

#: The reserved words of the Cassandra ``.pomdp`` format: the 16 that the
#: lexer of pomdp-solve / SARSOP checks every identifier against
#: (``CheckReserved`` in ``pomdp_spec.l``, case-sensitive ``strcmp``), plus
#: zmdp's ``E``.  pomdpsol refuses each as a state, action or observation
#: name (``states: start looked`` is ``line 5: Syntax error``), so the
#: ``.pomdp`` writer renames them (``start`` -> ``start_``; the ``#kbsdm``
#: header keeps the true label).
CASSANDRA_RESERVED = frozenset((
    "discount", "values", "states", "actions", "observations", "T", "O", "R",
    "uniform", "identity", "reward", "cost", "start", "include", "exclude", "reset",
    "E",
))


def space_to_json(space: Space) -> dict[str, Any]:
    """A JSON-ready description of ``space`` (exact: factors, rows, specials)."""
    out: dict[str, Any] = {
        "factors": [[f.name, list(f.values)] for f in space.factors],
        "specials": list(space.specials),
    }
    full = Space.product(space.factors) if space.factors else None
    if full is None or not np.array_equal(full.table, space.table):
        out["table"] = space.table.tolist()
    return out


def space_from_json(data: Mapping[str, Any], span: SourceSpan | None = None) -> Space:
    """Inverse of :func:`space_to_json`; raises :class:`ModelError` at ``span``."""
    try:
        factors = [Factor(str(name), tuple(str(v) for v in values)) for name, values in data["factors"]]
        specials = tuple(str(s) for s in data.get("specials", ()))
        if "table" in data:
            table = np.array(data["table"], dtype=np.int64).reshape(-1, len(factors))
            return Space(tuple(factors), table, specials)
        return Space.product(factors, specials=specials)
    except ModelError as exc:
        raise ModelError(f"kbsdm header: {exc.message}", span=span) from None
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError(f"kbsdm header: malformed space ({exc})", span=span) from None


def parse_header(text: str, span: SourceSpan) -> dict[str, Any]:
    """Parse the JSON of a ``kbsdm`` header; raises :class:`ModelError`."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelError(f"kbsdm header is not valid JSON: {exc.msg}", span=span) from None
    if not isinstance(data, dict) or data.get("kbsdm") != HEADER_VERSION:
        raise ModelError(f"kbsdm header must be an object with \"kbsdm\": {HEADER_VERSION}", span=span)
    return data


#: The start of a kbsdm header's JSON (the writers put ``"kbsdm"`` first)
_HEADER_START = re.compile(r'\s*\{\s*"kbsdm"\s*:')


def find_header(text: str, span: SourceSpan) -> dict[str, Any] | None:
    """The kbsdm header in ``text`` (a comment's text after ``#kbsdm ``), or None.

    Only a comment of the header's form is the header: a JSON object with the
    ``"kbsdm"`` key, or text that starts as one (``{"kbsdm":``, a header
    damaged by hand, whose error is reported).  Any other comment that happens
    to start with ``#kbsdm `` (``#kbsdm was here`` in a foreign file) is an
    ordinary comment, which the format says readers ignore.
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        return parse_header(text, span) if _HEADER_START.match(text) else None
    if isinstance(data, dict) and "kbsdm" in data:
        return parse_header(text, span)
    return None


def header_terminal(header: Mapping[str, Any], n_states: int, span: SourceSpan | None) -> np.ndarray:
    """The terminal states a header lists (``"terminal": [i, ...]``), as a mask."""
    mask = np.zeros(n_states, dtype=bool)
    if "terminal" not in header:
        return mask
    listed = header["terminal"]
    if not isinstance(listed, list) or not all(
            isinstance(i, int) and not isinstance(i, bool) for i in listed):
        raise ModelError("kbsdm header: `terminal` must be a list of state indices",
                         span=span, details=(f"found {json.dumps(listed)[:60]}",))
    bad = [i for i in listed if not 0 <= i < n_states]
    if bad:
        raise ModelError(f"kbsdm header: terminal state {bad[0]} is not a state index "
                         f"(the model has {n_states} states, 0..{n_states - 1})", span=span)
    mask[listed] = True
    return mask


def header_observable(header: Mapping[str, Any], states: Any, span: SourceSpan | None,
                      default: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The observable factors a header names (``"observable": ["x", ...]``)."""
    if "observable" not in header:
        return default
    names = header["observable"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ModelError("kbsdm header: `observable` must be a list of state factor names",
                         span=span, details=(f"found {json.dumps(names)[:60]}",))
    known = states.factor_names
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise ModelError(f"kbsdm header: `observable` names `{twice}` twice", span=span)
    for n in names:
        if n not in known:
            raise ModelError(f"kbsdm header: `{n}` in `observable` is not a state factor",
                             span=span, hint="the factors: " + ", ".join(known))
    return tuple(names)


def dump_header(data: Mapping[str, Any]) -> str:
    """One-line JSON of a header (``kbsdm`` version first)."""
    return json.dumps({"kbsdm": HEADER_VERSION, **data}, separators=(",", ":"))


def legal_names(labels: Sequence[str], prefix: str,
                reserved: frozenset[str] = frozenset()) -> list[str]:
    """Identifiers for ``labels`` that every Cassandra / APPL parser accepts.

    A label that is already an identifier (a letter, then letters, digits,
    ``_`` or ``-``) and not in ``reserved`` is kept; others are rewritten
    (``item=coffee, person=bob`` becomes ``item-coffee_person-bob``; ``3``
    becomes ``s3``; a reserved word gets a trailing ``_``: ``start_``) and made
    unique, also against the labels kept as they are (``start`` beside a label
    ``start_`` becomes ``start__2``).  The writers' ``#kbsdm`` header maps the
    names back to the labels.
    """
    out: list[str] = []
    kept = {label for label in labels if _LEGAL.match(label) and label not in reserved}
    seen: set[str] = set()
    for label in labels:
        name = label
        if not _LEGAL.match(name):
            name = re.sub(r"\s*,\s*", "_", name.strip())
            name = name.replace("=", "-")
            name = re.sub(r"[^A-Za-z0-9_\-]+", "_", name)
            if not name or not name[0].isalpha():
                name = prefix + name
        if name in reserved:
            name += "_"
        base, k = name, 2
        while name in seen or (name != label and name in kept):
            name = f"{base}_{k}"
            k += 1
        seen.add(name)
        out.append(name)
    return out


def num(x: float) -> str:
    """Shortest text that reads back as exactly ``x``, without an exponent.

    ``repr`` precision, written positionally (``1e-05`` becomes ``0.00001``)
    because SARSOP's parsers do not read scientific notation.
    """
    text = repr(float(x))
    if "e" in text or "n" in text:
        if not np.isfinite(x):
            raise ModelError(f"cannot write the non-finite number {x!r}")
        text = np.format_float_positional(float(x), unique=True, trim="0")
    return text


def is_legal(name: str) -> bool:
    return bool(_LEGAL.match(name))


def row_sums(m: Any) -> np.ndarray:
    return np.asarray(m.sum(axis=1)).ravel()


def normalize_rows(m: Any, sums: np.ndarray) -> Any:
    """Rescale the rows of ``m`` whose sum misses 1 by more than :data:`ATOL`.

    Rows within ``ATOL`` are left bit-for-bit alone, so reading a file that a
    writer produced from a normalized model gives back the same numbers.
    """
    scale = np.ones_like(sums)
    off = np.abs(sums - 1.0) > ATOL
    scale[off] = 1.0 / sums[off]
    if sp.issparse(m):
        return sp.csr_array(sp.diags_array(scale) @ m)
    return np.asarray(m) * scale[:, None]


def model_differences(a: Any, b: Any, *, atol: float = 0.0) -> list[str]:
    """What differs between two POMDPs (empty when equal within ``atol``).

    Compares labels and spaces, T, Z, R, initial belief, discount, terminal
    mask, observable factors and name.  ``atol=0`` asks for exact equality,
    which every writer/reader pair of :mod:`engine.formats` guarantees.
    """
    out: list[str] = []
    for key in ("states", "actions", "observations"):
        sa, sb = getattr(a, key), getattr(b, key)
        if sa != sb:
            out.append(f"{key} differ: {sa.labels[:4]}... vs {sb.labels[:4]}...")
    if out:
        return out
    for key, ma, mb in (("T", a.T, b.T), ("Z", a.Z, b.Z)):
        for i, (x, y) in enumerate(zip(ma, mb, strict=True)):
            d = sp.csr_array(x) - sp.csr_array(y)
            err = float(np.abs(d.data).max()) if d.nnz else 0.0
            if err > atol:
                out.append(f"{key}[{i}] differs by up to {err:.3g}")
    for key in ("R", "initial"):
        x, y = getattr(a, key), getattr(b, key)
        err = float(np.abs(x - y).max()) if x.size else 0.0
        if err > atol:
            out.append(f"{key} differs by up to {err:.3g}")
    if abs(a.discount - b.discount) > atol:
        out.append(f"discount {a.discount!r} vs {b.discount!r}")
    if not np.array_equal(a.terminal, b.terminal):
        out.append("terminal masks differ")
    if a.observable != b.observable:
        out.append(f"observable {a.observable} vs {b.observable}")
    if a.name != b.name:
        out.append(f"name {a.name!r} vs {b.name!r}")
    return out


def is_number(token: str) -> bool:
    """Whether ``token`` reads as a float (``float()`` accepts it: also nan, inf, 1e400)."""
    try:
        float(token)
    except ValueError:
        return False
    return True
