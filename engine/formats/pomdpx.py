"""APPL ``.pomdpx`` files (SARSOP's factored XML format): reader and writer.

Reading
-------
Each ``StateVar`` becomes a :class:`~engine.spaces.Factor` of the state space
(the full product, first variable slowest).  The factor is named after the
variable: ``vnamePrev="robot_0" vnameCurr="robot_1"`` gives ``robot`` (the
common stem when the names end in ``_0`` / ``_1``, else ``vnameCurr``).
Values come from ``ValueEnum`` or ``NumValues`` (``NumValues`` *n* names
them ``s0 .. s{n-1}`` for states, ``a0 ..`` for actions, ``o0 ..`` for
observations, as APPL does); an ``Instance`` may also give a value by index.
``NumValues`` is a whole number written in digits, and a ``ValueEnum`` value
starts with a letter or ``_`` (a leading digit would read as an index, ``*``
and ``-`` are wildcards); anything else is an error at that element's line.

The tables accepted are ``Parameter type="TBL"`` (the default): ``Entry`` /
``Instance`` / ``ProbTable`` or ``ValueTable``, with ``*`` (the same number for
every value), ``-`` (the table lists one number per value, last ``-``
variable fastest), ``identity`` and ``uniform``; a later entry overrides an
earlier one.  ``T[a][s, s']`` is the product over state variables of their
``CondProb`` (parents: the action, previous-slice variables, and
current-slice variables of other state variables, taken in dependency
order); ``Z`` the same over ``ObsVar``\\ s; ``R[a, s]`` the sum of every
``Func`` (parents: the action and previous-slice variables, or also
current-slice variables, whose expectation under ``T`` is taken); the initial
belief the product of the ``InitialStateBelief`` tables.  The joint matrices
are built sparse, row by row of the factored tables, never as dense S×S.

A ``fullyObs="true"`` variable makes the model a MOMDP: the factor is listed
in ``observable``, and the observation space gets one factor per such
variable, before the ``ObsVar``\\ s (the agent sees the variable's new value
and the observation), because :class:`~engine.model.POMDP` requires each
observable factor to be revealed by the observation.  RockSample_7_8 thus has
50 × 2 observations: its ``robot`` position and ``obs_sensor``.

Writing
-------
:func:`write_pomdpx` writes a model whose state space is a full product of
factors (no special elements) *factored*: one ``StateVar`` per factor
(factor values that are not XML tokens, such as a compiled ``value(pos, (1;2))``,
under token names -- ``s1`` -- that the ``#kbsdm`` header maps back;
observable factors with ``fullyObs="true"``, when the observation space
starts with copies of them as the reader builds it), each transition table
with the parents it depends on and always the variable's own previous value
(``*`` where it does not matter: pomdpsol asserts in SparseTable.cpp without
it), one ``Func`` for ``R`` and one ``InitialStateBelief`` table per factor.
The PomdpX format and pomdpsol take one variable per ``<Var>`` (the spec's
multi-variable ``<Var>`` is only for its ``DD`` parameters, which pomdpsol
does not implement), conditioned only on fully observed variables, so the
factored form needs an initial belief that is the product of its marginals:
to within :data:`PRODUCT_RTOL` (relative), and the header's ``"initial"``
keeps the exact numbers where rounding makes them differ from the product; a
correlated initial belief gets the joint fallback below.  A MOMDP whose
observation space is not (copies of the observable factors) × (one factor),
such as a compiled model's flat observation labels, gets its whole
observation as the one ``ObsVar``, and the header's ``"augment": false``
tells the reader not to add the copies (the observation already reveals the
``fullyObs`` variables, so SARSOP reads an equivalent model).  It then reads the text
back, and keeps it only if the round trip is exact.  Otherwise -- a pruned
space, a ``term`` special, a transition that is not a product of per-factor
tables, a correlated initial belief (not a product of marginals) -- it writes
the faithful fallback, which pomdpsol reads as a flat POMDP: one
joint state variable ``state`` whose values are the state labels (made
legal identifiers), one ``ObsVar`` ``obs`` over the observations, explicit
sparse tables; the ``kbsdm`` header in ``<Description>`` (see
:mod:`engine.formats._common`) keeps the factor structure, ``observable`` and
``terminal``, so the round trip is exact either way.

Numbers are written with ``repr`` precision, without exponents.
"""

from __future__ import annotations

import json
import math
import re
import warnings
import xml.parsers.expat
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from engine.errors import EngineWarning, ModelError, SourceSpan, UnknownModelName, did_you_mean
from engine.files import write_atomic_text
from engine.formats._common import (
    READ_TOL,
    check_count,
    dump_header,
    find_header,
    header_observable,
    header_terminal,
    is_number,
    legal_names,
    model_differences,
    normalize_rows,
    num,
    row_sums,
    space_from_json,
    space_to_json,
)
from engine.model import ATOL, POMDP
from engine.spaces import Factor, Space

__all__ = ["parse_pomdpx", "read_pomdpx", "write_pomdpx"]

_NO_INT = np.zeros(0, np.int64)
_NO_FLOAT = np.zeros(0)

#: The factored writer writes an initial belief as one table per factor when it
#: is the product of its marginals to within this, relative in every entry
#: (exactly equal it rarely is: 0.1 * 0.3 + 0.1 * 0.7 is not 0.1 bit for bit);
#: the ``#kbsdm`` header then keeps the exact numbers (``"initial"``).
PRODUCT_RTOL = 1e-12
#: How far a header's ``"initial"`` may lie from the tables' product (relative)
#: before the reader refuses the header as not the file's.
HEADER_INITIAL_RTOL = 1e-9

#: Tables with more cells than this are kept sparse (only the cells entries write).
DENSE_TABLE = 20_000_000
#: Most cells one entry of a sparse table may write (its ``*`` and ``-`` items).
MAX_ENTRY_CELLS = 20_000_000


# -- a tiny XML tree with line numbers ------------------------------------------------


class _Node:
    __slots__ = ("attrs", "children", "line", "parts", "tag")

    def __init__(self, tag: str, attrs: dict[str, str], line: int) -> None:
        self.tag = tag
        self.attrs = attrs
        self.line = line
        self.children: list[_Node] = []
        self.parts: list[str] = []

    @property
    def text(self) -> str:
        return "".join(self.parts)

    def all(self, tag: str) -> list[_Node]:
        return [c for c in self.children if c.tag == tag]

    def one(self, tag: str, path: str, required: bool = True) -> _Node | None:
        found = self.all(tag)
        if not found:
            if required:
                raise ModelError(f"<{self.tag}> has no <{tag}>", span=SourceSpan(path, self.line))
            return None
        return found[0]


def _parse_xml(text: str | bytes, path: str) -> _Node:
    parser = xml.parsers.expat.ParserCreate()
    parser.buffer_text = True
    root = _Node("#document", {}, 1)
    stack = [root]
    push, pop = stack.append, stack.pop

    def start(tag: str, attrs: dict[str, str]) -> None:
        node = _Node(tag, attrs, parser.CurrentLineNumber)
        stack[-1].children.append(node)
        push(node)

    def end(tag: str) -> None:
        pop()

    def chars(data: str) -> None:
        stack[-1].parts.append(data)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = chars
    try:
        parser.Parse(text, True)
    except xml.parsers.expat.ExpatError as exc:
        raise ModelError(
            f"not well-formed XML: {xml.parsers.expat.ErrorString(exc.code)}",
            span=SourceSpan(path, exc.lineno, exc.offset + 1),
        ) from None
    if not root.children or root.children[0].tag != "pomdpx":
        raise ModelError("the root element must be <pomdpx>", span=SourceSpan(path, 1))
    return root.children[0]


# -- reading ---------------------------------------------------------------------------


@dataclass
class _Var:
    name: str           # the name used in tables
    kind: str           # "prev", "curr", "obs", "action", "reward"
    values: tuple[str, ...]
    index: int          # position among the state factors / obs vars
    ids: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.ids = {str(i): i for i in range(len(self.values))}
        self.ids.update({v: i for i, v in enumerate(self.values)})

    def value(self, token: str, span: SourceSpan) -> int:
        try:
            return self.ids[token]
        except KeyError:
            raise UnknownModelName(
                f"unknown value `{token}` of variable `{self.name}`",
                span=span,
                hint=did_you_mean(token, self.values)
                or (f"values: {', '.join(self.values)}" if len(self.values) <= 12 else None),
            ) from None


@dataclass
class _Table:
    """A table over ``parents + vars`` read from one CondProb / Func.

    Dense (``table``) when it has at most :data:`DENSE_TABLE` cells, else
    sparse: ``flat`` cell indices (row-major over ``shape``) and ``data``.
    """

    vars: list[_Var]
    parents: list[_Var]
    shape: tuple[int, ...]
    line: int
    table: np.ndarray | None = None
    flat: np.ndarray | None = None
    data: np.ndarray | None = None

    def rows(self, action: _Var | None, a: int | None) -> tuple[sp.csr_array, list[_Var]]:
        """(parent configs, values of ``vars``) as CSR for action ``a``, and the other parents."""
        parents = list(self.parents)
        n_out = int(np.prod([len(v.values) for v in self.vars], dtype=np.int64))
        k = next((i for i, p in enumerate(parents) if p is action), None)
        if self.table is not None:
            tab = self.table if k is None else np.take(self.table, a, axis=k)
            csr = sp.csr_array(tab.reshape(-1, n_out))
        else:
            assert self.flat is not None and self.data is not None
            flat, data = self.flat, self.data
            shape = self.shape
            if k is not None:
                multi = list(np.unravel_index(flat, shape))
                keep = multi[k] == a
                multi = [m[keep] for i, m in enumerate(multi) if i != k]
                shape = shape[:k] + shape[k + 1:]
                flat = np.ravel_multi_index(multi, shape) if multi else np.zeros(int(keep.sum()), np.int64)
                data = data[keep]
            n_cfg = int(np.prod(shape, dtype=np.int64)) // n_out
            csr = sp.csr_array((data, (flat // n_out, flat % n_out)), shape=(n_cfg, n_out))
        csr.eliminate_zeros()
        csr.sort_indices()
        if k is not None:
            parents.pop(k)
        return csr, parents


#: A <NumValues> count: digits only
_DIGITS = re.compile(r"[0-9]+\Z")


def _shown(token: str, limit: int = 40) -> str:
    """``token`` for a message: non-ASCII and control characters escaped, cut at ``limit``."""
    text = token.encode("ascii", "backslashreplace").decode("ascii")
    text = "".join(c if c.isprintable() else f"\\x{ord(c):02x}" for c in text)
    return text if len(text) <= limit else text[:limit] + "..."


def _values(node: _Node, prefix: str, path: str) -> tuple[str, ...]:
    enum = node.one("ValueEnum", path, required=False)
    if enum is not None:
        vals = tuple(enum.text.split())
        if not vals:
            raise ModelError("empty <ValueEnum>", span=SourceSpan(path, enum.line))
        if len(set(vals)) != len(vals):
            raise ModelError("<ValueEnum> lists a value twice", span=SourceSpan(path, enum.line))
        for v in vals:
            if not (v[0].isascii() and (v[0].isalpha() or v[0] == "_")):
                # (`<ValueEnum>2 a</ValueEnum>`: an Instance's `2` reads as an index)
                raise ModelError(
                    f"<ValueEnum> value `{_shown(v)}` does not start with a letter or `_`",
                    span=SourceSpan(path, enum.line),
                    hint="in a table a digit reads as a value's index and `*`, `-` are "
                    "wildcards; for numbered values write <NumValues>")
        return vals
    nv = node.one("NumValues", path, required=False)
    if nv is None:
        raise ModelError(f"<{node.tag}> needs <ValueEnum> or <NumValues>", span=SourceSpan(path, node.line))
    text = nv.text.strip()
    if not _DIGITS.match(text):
        # (int() took `+3`, `1_000` and other scripts' digits)
        raise ModelError(f"<NumValues> must be a whole number written in digits, found "
                         f"`{_shown(text)}`", span=SourceSpan(path, nv.line))
    n = int(text)
    if n < 1:
        raise ModelError("<NumValues> must be at least 1", span=SourceSpan(path, nv.line))
    check_count(n, "<NumValues>", SourceSpan(path, nv.line))
    return tuple(f"{prefix}{i}" for i in range(n))


def _factor_name(prev: str, curr: str) -> str:
    if prev.endswith("_0") and curr.endswith("_1") and prev[:-2] == curr[:-2] and prev[:-2]:
        return prev[:-2]
    return curr


class _Reader:
    def __init__(self, root: _Node, path: str) -> None:
        self.root = root
        self.path = path
        self.vars: dict[str, _Var] = {}
        self.factors: list[Factor] = []
        self.prev: list[_Var] = []
        self.curr: list[_Var] = []
        self.fully: list[bool] = []
        self.obs: list[_Var] = []
        self.action: _Var | None = None
        self.reward_vars: set[str] = set()
        self.header: dict[str, Any] = {}
        self.header_line = 0

    def span(self, line: int) -> SourceSpan:
        return SourceSpan(self.path, line)

    # -- declarations -------------------------------------------------------------
    def declare(self) -> None:
        for d in self.root.all("Description"):
            for k, raw in enumerate(d.text.splitlines()):
                if raw.strip().startswith("#kbsdm "):
                    found = find_header(raw.strip()[7:], self.span(d.line + k))
                    if found is not None:
                        self.header_line = d.line + k
                        self.header = found
                        break
        variable = self.root.one("Variable", self.path)
        assert variable is not None
        for node in variable.children:
            line = node.line
            if node.tag == "StateVar":
                prev, curr = node.attrs.get("vnamePrev"), node.attrs.get("vnameCurr")
                if not prev or not curr:
                    raise ModelError("<StateVar> needs vnamePrev and vnameCurr", span=self.span(line))
                values = _values(node, "s", self.path)
                i = len(self.factors)
                self.factors.append(Factor(_factor_name(prev, curr), values))
                flag = node.attrs.get("fullyObs", "false").strip().lower()
                if flag not in ("true", "false"):
                    raise ModelError(f'fullyObs must be "true" or "false", found "{flag}"',
                                     span=self.span(node.line))
                self.fully.append(flag == "true")
                self.prev.append(self.add(_Var(prev, "prev", values, i), line))
                self.curr.append(self.add(_Var(curr, "curr", values, i), line))
            elif node.tag == "ObsVar":
                values = _values(node, "o", self.path)
                self.obs.append(self.add(_Var(self.vname(node), "obs", values, len(self.obs)), line))
            elif node.tag == "ActionVar":
                if self.action is not None:
                    raise ModelError("only one <ActionVar> is supported", span=self.span(line))
                values = _values(node, "a", self.path)
                self.action = self.add(_Var(self.vname(node), "action", values, 0), line)
            elif node.tag == "RewardVar":
                self.reward_vars.add(self.vname(node))
        if not self.factors:
            raise ModelError("no <StateVar> in <Variable>", span=self.span(variable.line))
        if self.action is None:
            raise ModelError("no <ActionVar> in <Variable>", span=self.span(variable.line))
        if not self.obs:
            raise ModelError("no <ObsVar> in <Variable>", span=self.span(variable.line))
        names = [f.name for f in self.factors]
        if len(set(names)) != len(names):
            raise ModelError(f"two state variables give the factor name `{names[0]}`", span=self.span(variable.line))

    def vname(self, node: _Node) -> str:
        name = node.attrs.get("vname")
        if not name:
            raise ModelError(f"<{node.tag}> needs a vname", span=self.span(node.line))
        return name

    def add(self, var: _Var, line: int) -> _Var:
        if var.name in self.vars:
            raise ModelError(f"variable `{var.name}` is declared twice", span=self.span(line))
        self.vars[var.name] = var
        return var

    def var(self, name: str, span: SourceSpan) -> _Var:
        try:
            return self.vars[name]
        except KeyError:
            raise UnknownModelName(
                f"unknown variable `{name}`", span=span, hint=did_you_mean(name, self.vars)
            ) from None

    # -- tables -------------------------------------------------------------------
    def table(self, node: _Node, probability: bool) -> _Table:
        var_node = node.one("Var", self.path)
        par_node = node.one("Parent", self.path)
        prm = node.one("Parameter", self.path)
        assert var_node is not None and par_node is not None and prm is not None
        names = var_node.text.split()
        if not names:
            raise ModelError("empty <Var>", span=self.span(var_node.line))
        if not probability:
            if len(names) != 1 or names[0] not in self.reward_vars:
                raise ModelError(
                    f"<Func> must define a declared <RewardVar>, found `{' '.join(names)}`",
                    span=self.span(var_node.line),
                )
            out: list[_Var] = []
        else:
            out = [self.var(n, self.span(var_node.line)) for n in names]
        ptext = par_node.text.split()
        parents = [] if ptext == ["null"] else [self.var(n, self.span(par_node.line)) for n in ptext]
        kind = prm.attrs.get("type", "TBL").strip()
        if kind != "TBL":
            raise ModelError(
                f"only Parameter type=\"TBL\" is supported, found \"{kind}\"", span=self.span(prm.line)
            )
        dims_vars = parents + out
        shape = tuple(len(v.values) for v in dims_vars)
        n_out = len(out)
        cells = int(np.prod(shape, dtype=np.int64))
        if cells <= DENSE_TABLE:
            table = np.zeros(shape)
            for entry in prm.all("Entry"):
                self.entry(entry, dims_vars, n_out, table, probability)
            return _Table(out, parents, shape, node.line, table=table)
        flats: list[np.ndarray] = []
        datas: list[np.ndarray] = []
        for entry in prm.all("Entry"):
            f, d = self.entry(entry, dims_vars, n_out, None, probability)
            flats.append(f)
            datas.append(d)
        flat = np.concatenate(flats) if flats else np.zeros(0, np.int64)
        data = np.concatenate(datas) if datas else np.zeros(0)
        # a later entry overrides an earlier one: keep the last write of each cell
        _, first = np.unique(flat[::-1], return_index=True)
        keep = flat.size - 1 - first
        return _Table(out, parents, shape, node.line, flat=flat[keep], data=data[keep])

    def entry(self, entry: _Node, dims: list[_Var], n_out: int, table: np.ndarray | None,
              probability: bool) -> tuple[np.ndarray, np.ndarray]:
        inst = entry.one("Instance", self.path)
        assert inst is not None
        espan = self.span(inst.line)
        tokens = inst.text.split()
        if len(tokens) != len(dims):
            raise ModelError(
                f"<Instance> needs {len(dims)} items ({' '.join(v.name for v in dims)}), found {len(tokens)}",
                span=espan,
            )
        if "*" not in tokens and "-" not in tokens:  # one cell, fast path
            tnode = entry.one("ProbTable" if probability else "ValueTable", self.path, required=False)
            words = tnode.text.split() if tnode is not None else []
            if len(words) == 1 and is_number(words[0]):
                v = float(words[0])
                if math.isfinite(v) and (not probability or 0.0 <= v <= 1.0 + ATOL):
                    cell = [var.value(tok, espan) for tok, var in zip(tokens, dims, strict=True)]
                    if table is not None:
                        table[tuple(cell)] = v
                        return _NO_INT, _NO_FLOAT
                    flat_i = 0
                    for c, var in zip(cell, dims, strict=True):
                        flat_i = flat_i * len(var.values) + c
                    return np.array([flat_i], dtype=np.int64), np.array([v])
        idx: list[Any] = []
        slice_dims: list[tuple[int, bool]] = []  # (size, is_dash)
        for tok, v in zip(tokens, dims, strict=True):
            if tok in ("*", "-"):
                idx.append(slice(None))
                slice_dims.append((len(v.values), tok == "-"))
            else:
                idx.append(v.value(tok, espan))
        tag = "ProbTable" if probability else "ValueTable"
        tnode = entry.one(tag, self.path, required=False)
        if tnode is None:
            raise ModelError(f"<Entry> needs a <{tag}>", span=self.span(entry.line))
        tspan = self.span(tnode.line)
        words = tnode.text.split()
        dash_shape = [n if dash else 1 for n, dash in slice_dims]
        n_dash = int(np.prod([n for n, dash in slice_dims if dash], dtype=np.int64))
        if probability and words == ["identity"]:
            dashes = [n for n, dash in slice_dims if dash]
            if len(dashes) != 2 or dashes[0] != dashes[1]:
                raise ModelError("`identity` needs exactly two `-` items of the same size", span=tspan)
            vals = np.eye(dashes[0]).reshape(dash_shape)
        elif probability and words == ["uniform"]:
            size = int(np.prod([len(v.values) for v in dims[len(dims) - n_out:]], dtype=np.int64))
            vals = np.full(dash_shape, 1.0 / size)
        else:
            try:
                flat = np.array([float(w) for w in words], dtype=np.float64)
            except ValueError:
                k = next(i for i, w in enumerate(words) if not is_number(w))
                raise ModelError(f"expected a number in <{tag}>, found `{words[k]}`",
                                 span=self.span(_word_line(tnode, k))) from None
            if not np.all(np.isfinite(flat)):
                k = int(np.nonzero(~np.isfinite(flat))[0][0])
                raise ModelError(f"expected a finite number in <{tag}>, found `{words[k]}`",
                                 span=self.span(_word_line(tnode, k)))
            if flat.size == 1:
                if n_dash > 1:
                    # (kbsdm's shorthand; portable files list every number)
                    warnings.warn(
                        f"{tspan}: one number in <{tag}> for the {n_dash} values of its `-` "
                        "items, read as that number for each; APPL's pomdpsol refuses such a "
                        "table (\"does not contain the correct number of entries\")",
                        EngineWarning, stacklevel=2,
                    )
                vals = flat.reshape([1] * len(slice_dims)) if slice_dims else flat[0]
            elif flat.size == n_dash:
                vals = flat.reshape(dash_shape)
            else:
                raise ModelError(
                    f"<{tag}> needs {n_dash} numbers (one per value of the `-` items), found {flat.size}",
                    span=tspan,
                )
            if probability and flat.size and (flat.min() < 0.0 or flat.max() > 1.0 + ATOL):
                bad = float(flat[(flat < 0.0) | (flat > 1.0 + ATOL)][0])
                raise ModelError(f"probability {bad!r} is outside [0, 1]", span=tspan)
        if table is not None:
            table[tuple(idx)] = vals
            return _NO_INT, _NO_FLOAT
        ranges = [np.arange(len(v.values)) if isinstance(i, slice) else np.array([i])
                  for i, v in zip(idx, dims, strict=True)]
        full = [r.size for r in ranges]
        if int(np.prod(full, dtype=np.int64)) > MAX_ENTRY_CELLS:
            raise ModelError("this entry writes too many cells of a large table", span=espan)
        grid = np.meshgrid(*ranges, indexing="ij")
        flat = np.ravel_multi_index([g.ravel() for g in grid], tuple(len(v.values) for v in dims))
        vals_arr = np.asarray(vals, dtype=np.float64)
        if vals_arr.ndim:
            it = iter(vals_arr.shape)  # one axis per slice item, in order
            vals_arr = vals_arr.reshape([next(it) if isinstance(i, slice) else 1 for i in idx])
        vals_full = np.broadcast_to(vals_arr, tuple(full))
        return flat.astype(np.int64), np.array(vals_full, dtype=np.float64).ravel()

    # -- products of tables -----------------------------------------------------------
    def expand(self, n_rows: int, row_vals: dict[str, np.ndarray], tables: list[_Table],
               new_vars: list[_Var], a: int | None, what: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows x product of ``tables`` over ``new_vars`` -> (row, col, prob) arrays.

        ``row_vals`` gives each row's value of the variables the tables may
        condition on; ``new_vars`` are the variables the tables define, and the
        column index is their mixed-radix joint value (first slowest).
        """
        rows = np.arange(n_rows, dtype=np.int64)
        probs = np.ones(n_rows)
        chosen: dict[str, np.ndarray] = {}
        for t in self.order(tables, new_vars, what):
            csr, parents = t.rows(self.action, a)
            cfg = np.zeros(rows.size, dtype=np.int64)
            for p in parents:
                vals = chosen[p.name] if p.name in chosen else row_vals[p.name][rows]
                cfg = cfg * len(p.values) + vals
            self.check_table(t, csr, cfg, parents, a, what)
            counts = np.diff(csr.indptr)[cfg]
            if bool((counts == 1).all()):  # deterministic step: no rows to repeat
                pos = csr.indptr[cfg]
                out_idx = csr.indices[pos]
                probs = probs * csr.data[pos]
                for v in reversed(t.vars):
                    chosen[v.name] = out_idx % len(v.values)
                    out_idx = out_idx // len(v.values)
                continue
            total = int(counts.sum())
            starts = np.repeat(csr.indptr[cfg], counts)
            offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
            pos = starts + offsets
            out_idx = csr.indices[pos]
            rows = np.repeat(rows, counts)
            probs = np.repeat(probs, counts) * csr.data[pos]
            for key in list(chosen):
                chosen[key] = np.repeat(chosen[key], counts)
            for v in reversed(t.vars):
                chosen[v.name] = out_idx % len(v.values)
                out_idx = out_idx // len(v.values)
        col = np.zeros(rows.size, dtype=np.int64)
        for v in new_vars:
            col = col * len(v.values) + chosen[v.name]
        return rows, col, probs

    def check_table(self, t: _Table, csr: sp.csr_array, cfg: np.ndarray, parents: list[_Var],
                    a: int | None, what: str) -> None:
        """Each distribution the model uses must sum to 1: name the table, action and parents."""
        used = np.unique(cfg)
        sums = np.asarray(csr.sum(axis=1)).ravel()[used]
        bad = np.nonzero(np.abs(sums - 1.0) > READ_TOL)[0]
        if not bad.size:
            return
        k = int(used[bad[0]])
        values = []
        for p in reversed(parents):
            values.append(f"{p.name}={p.values[k % len(p.values)]}")
            k //= len(p.values)
        where = []
        if a is not None and any(p is self.action for p in t.parents):
            assert self.action is not None
            where.append(f"action `{self.action.values[a]}`")
        if values:
            where.append("parents " + ", ".join(reversed(values)))
        names = " ".join(v.name for v in t.vars)
        raise ModelError(
            f"{what}: the distribution of `{names}` does not sum to 1",
            span=self.span(t.line),
            details=((", ".join(where) + ": " if where else "") + f"sum = {sums[bad[0]]:.12g}"
                     + (f" ({bad.size} distributions in all)" if bad.size > 1 else ""),),
            hint="list a probability for every value (missing entries are 0)",
        )

    def order(self, tables: list[_Table], new_vars: list[_Var], what: str) -> list[_Table]:
        defined: dict[str, _Table] = {}
        for t in tables:
            for v in t.vars:
                if v.name in defined:
                    raise ModelError(
                        f"{what}: variable `{v.name}` has two tables",
                        span=self.span(t.line),
                        details=(f"first at line {defined[v.name].line}",),
                    )
                defined[v.name] = t
        missing = [v.name for v in new_vars if v.name not in defined]
        if missing:
            raise ModelError(f"{what}: no table for variable `{missing[0]}`", span=self.span(self.root.line))
        extra = [n for n in defined if n not in {v.name for v in new_vars}]
        if extra:
            raise ModelError(f"{what}: unexpected table for `{extra[0]}`", span=self.span(defined[extra[0]].line))
        out: list[_Table] = []
        done: set[str] = set()
        pending = list(dict.fromkeys(id(t) for t in tables))
        by_id = {id(t): t for t in tables}
        while pending:
            progress = False
            for tid in list(pending):
                t = by_id[tid]
                needs = [p.name for p in t.parents if p.name in defined and p.name not in done]
                if not needs:
                    out.append(t)
                    done.update(v.name for v in t.vars)
                    pending.remove(tid)
                    progress = True
            if not progress:
                t = by_id[pending[0]]
                raise ModelError(f"{what}: the tables depend on each other in a cycle", span=self.span(t.line))
        return out

    def section(self, tag: str, required: bool = True) -> list[_Node]:
        nodes = self.root.all(tag)
        if not nodes and required:
            raise ModelError(f"missing <{tag}>", span=self.span(self.root.line))
        return [c for n in nodes for c in n.children if c.tag in ("CondProb", "Func")]

    def check_parents(self, t: _Table, allowed: set[str], what: str) -> None:
        for p in t.parents:
            if p.kind not in allowed:
                raise ModelError(
                    f"{what}: parent `{p.name}` is not allowed here",
                    span=self.span(t.line),
                    hint=f"parents may be {', '.join(sorted(allowed))} variables",
                )

    # -- the model ------------------------------------------------------------------------
    def model(self, name: str) -> POMDP:
        self.declare()
        states = Space.product(self.factors)
        S = len(states)
        assert self.action is not None
        A = len(self.action.values)
        disc_node = self.root.one("Discount", self.path)
        assert disc_node is not None
        try:
            discount = float(disc_node.text.strip())
        except ValueError:
            raise ModelError("<Discount> must be a number", span=self.span(disc_node.line)) from None
        if not 0.0 < discount <= 1.0:
            raise ModelError(f"discount must lie in (0, 1], actual {discount!r}",
                             span=self.span(disc_node.line))
        prev_vals = {v.name: states.table[:, v.index] for v in self.prev}
        curr_vals = {v.name: states.table[:, v.index] for v in self.curr}

        # transitions
        ttabs = [self.table(n, True) for n in self.section("StateTransitionFunction")]
        for t in ttabs:
            self.check_parents(t, {"action", "prev", "curr"}, "StateTransitionFunction")
            if any(v.kind != "curr" for v in t.vars):
                raise ModelError("StateTransitionFunction: <Var> must be current-slice state variables",
                                 span=self.span(t.line))
        T = []
        for a in range(A):
            r, c, p = self.expand(S, prev_vals, ttabs, self.curr, a, "StateTransitionFunction")
            T.append(sp.csr_array((p, (r, c)), shape=(S, S)))
        T = self.check_rows(T, "transition", ttabs, states)

        # observations
        otabs = [self.table(n, True) for n in self.section("ObsFunction")]
        for t in otabs:
            self.check_parents(t, {"action", "curr", "obs"}, "ObsFunction")
            if any(v.kind != "obs" for v in t.vars):
                raise ModelError("ObsFunction: <Var> must be observation variables", span=self.span(t.line))
        n_obs = int(np.prod([len(v.values) for v in self.obs], dtype=np.int64))
        fully = [i for i, f in enumerate(self.fully) if f]
        augment = self.header.get("augment", True) is not False
        observable_names = tuple(self.factors[i].name for i in fully)
        if not augment:  # the writer's ObsVar already holds the whole observation
            fully = []
        seen = np.zeros(S, dtype=np.int64)
        n_seen = 1
        for i in fully:
            seen = seen * len(self.factors[i].values) + states.table[:, i]
            n_seen *= len(self.factors[i].values)
        Z = []
        for a in range(A):
            r, c, p = self.expand(S, curr_vals, otabs, self.obs, a, "ObsFunction")
            if fully:
                c = seen[r] * n_obs + c
            Z.append(sp.csr_array((p, (r, c)), shape=(S, n_seen * n_obs)))
        Z = self.check_rows(Z, "observation", otabs, states)
        obs_factors = [self.factors[i] for i in fully] + [Factor(v.name, v.values) for v in self.obs]
        if len({f.name for f in obs_factors}) != len(obs_factors):
            raise ModelError("an observation variable has the name of a fully observable state factor",
                             span=self.span(self.root.line))
        observations = Space.product(obs_factors)

        # rewards
        R = np.zeros((A, S))
        if not self.root.all("RewardFunction"):
            warnings.warn(
                f"{self.span(self.root.line)}: no <RewardFunction>: every reward is 0 "
                "(APPL's pomdpsol refuses such a file)", EngineWarning, stacklevel=2)
        for node in self.section("RewardFunction", required=False):
            t = self.table(node, False)
            self.check_parents(t, {"action", "prev", "curr"}, "RewardFunction")
            R += self.reward(t, T, prev_vals, curr_vals, S, A)

        # initial belief
        itabs = [self.table(n, True) for n in self.section("InitialStateBelief")]
        for t in itabs:
            self.check_parents(t, {"prev"}, "InitialStateBelief")
            if any(v.kind != "prev" for v in t.vars):
                raise ModelError("InitialStateBelief: <Var> must be previous-slice state variables",
                                 span=self.span(t.line))
        _, c, p = self.expand(1, {}, itabs, self.prev, None, "InitialStateBelief")
        b0 = np.zeros(S)
        np.add.at(b0, c, p)
        total = b0.sum()
        if abs(total - 1.0) > READ_TOL:
            raise ModelError("the initial belief does not sum to 1", span=self.span(itabs[0].line),
                             details=(f"sum = {total:.12g}",))
        if abs(total - 1.0) > ATOL:
            b0 = b0 / total

        # the kbsdm header, if any
        h = self.header
        hspan = self.span(self.header_line) if self.header_line else None
        spaces = {"states": states, "actions": Space.flat(self.action.name, self.action.values),
                  "observations": observations}
        for key in spaces:
            if key in h:
                space = space_from_json(h[key], hspan)
                if len(space) != len(spaces[key]):
                    raise ModelError(f"kbsdm header: {key} has {len(space)} elements, the file "
                                     f"{len(spaces[key])}", span=hspan)
                spaces[key] = space
        if "initial" in h:
            b0 = _header_initial(h["initial"], b0, hspan)
        observable = header_observable(h, spaces["states"], hspan, default=tuple(observable_names))
        terminal = header_terminal(h, S, hspan)
        try:
            return POMDP(
                states=spaces["states"], actions=spaces["actions"], observations=spaces["observations"],
                T=tuple(T), Z=tuple(Z), R=R, discount=discount, initial=b0, terminal=terminal,
                observable=observable, name=str(h.get("name", name)),
            )
        except ModelError as exc:
            if exc.span is None:
                span = self.span(self.root.line)
                # (what only the kbsdm header says: its terminal states, its observable factors)
                if hspan is not None and (
                        ("terminal" in h and exc.message.startswith("terminal state"))
                        or ("observable" in h and "observable factor" in exc.message)):
                    span = hspan
                raise ModelError(exc.message, span=span, details=exc.details,
                                 notes=exc.notes, hint=exc.hint) from None
            raise

    def reward(self, t: _Table, T: list[Any], prev_vals: dict[str, np.ndarray],
               curr_vals: dict[str, np.ndarray], S: int, A: int) -> np.ndarray:
        out = np.zeros((A, S))
        for a in range(A):
            csr, parents = t.rows(self.action, a)  # (configs, 1)
            col = np.asarray(csr.toarray()).ravel() if csr.shape[0] <= DENSE_TABLE else None
            if all(p.kind == "prev" for p in parents):
                cfg = np.zeros(S, dtype=np.int64)
                for p in parents:
                    cfg = cfg * len(p.values) + prev_vals[p.name]
                out[a] = col[cfg] if col is not None else np.asarray(csr[cfg].toarray()).ravel()
                continue
            coo = sp.coo_array(T[a])
            cfg = np.zeros(coo.nnz, dtype=np.int64)
            for p in parents:
                vals = prev_vals[p.name][coo.row] if p.kind == "prev" else curr_vals[p.name][coo.col]
                cfg = cfg * len(p.values) + vals
            vals_r = col[cfg] if col is not None else np.asarray(csr[cfg].toarray()).ravel()
            out[a] = np.bincount(coo.row, weights=coo.data * vals_r, minlength=S)
        return out

    def check_rows(self, mats: list[Any], what: str, tabs: list[_Table], states: Space) -> list[Any]:
        out = []
        assert self.action is not None
        for a, m in enumerate(mats):
            sums = row_sums(m)
            bad = np.nonzero(np.abs(sums - 1.0) > READ_TOL)[0]
            if bad.size:
                s = int(bad[0])
                where = "state" if what == "transition" else "next state"
                raise ModelError(
                    f"{what} probabilities do not sum to 1",
                    span=self.span(tabs[0].line if tabs else self.root.line),
                    details=(f"action `{self.action.values[a]}`, {where} `{states.label(s)}`: "
                             f"sum = {sums[s]:.12g}" + (f" ({bad.size} rows in all)" if bad.size > 1 else ""),),
                    hint="each table's distributions must sum to 1; a variable's missing entries are 0",
                )
            out.append(normalize_rows(m, sums))
        return out


def _header_initial(listed: Any, b0: np.ndarray, span: SourceSpan | None) -> np.ndarray:
    """The header's exact initial belief (``"initial": [p, ...]``), which must
    be the ``<InitialStateBelief>`` tables' product up to rounding."""
    ok = isinstance(listed, list) and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) for x in listed)
    if not ok or len(listed) != b0.size:
        raise ModelError(f"kbsdm header: `initial` must be a list of {b0.size} probabilities "
                         "(one per state)", span=span,
                         details=(f"found {json.dumps(listed)[:60]}",))
    exact = np.array(listed, dtype=np.float64)
    off = np.abs(exact - b0) > HEADER_INITIAL_RTOL * np.abs(b0)
    if off.any():
        i = int(np.nonzero(off)[0][0])
        raise ModelError("kbsdm header: `initial` is not the belief of <InitialStateBelief>",
                         span=span, details=(f"state {i}: {exact[i]!r} in the header, "
                                             f"{b0[i]!r} from the tables",),
                         hint="the file was edited after kbsdm wrote it: delete the "
                         "header's `initial` to use the tables")
    return exact


def parse_pomdpx(text: str | bytes, path: str = "<string>") -> POMDP:
    """Read a POMDP from the text of an APPL ``.pomdpx`` file.

    Raises
    ------
    ModelError
        With ``path:line`` of the offending element.
    """
    root = _parse_xml(text, path)
    return _Reader(root, path).model(Path(path).stem if path != "<string>" else "pomdp")


def read_pomdpx(path: str | Path) -> POMDP:
    """Read an APPL ``.pomdpx`` file (see the module docstring)."""
    path = Path(path)
    return parse_pomdpx(path.read_bytes(), str(path))


# -- writing -----------------------------------------------------------------------------


def write_pomdpx(model: POMDP, path: str | Path) -> None:
    """Write ``model`` as ``.pomdpx``, factored when that is exact (module docstring)."""
    write_atomic_text(path, format_pomdpx(model))


def format_pomdpx(model: POMDP, *, factored: bool | None = None) -> str:
    """The text :func:`write_pomdpx` writes.

    ``factored=None`` tries the factored form and keeps it when it reads back
    exactly; ``False`` forces the joint fallback; ``True`` raises
    :class:`ModelError` when the factored form is not exact.
    """
    if factored is not False and _can_factor(model):
        try:
            fac = _Factored(model)
            text = fac.text()
            diff = model_differences(parse_pomdpx(text), model) if text is not None else ["none"]
            if diff and all(d.startswith("initial ") for d in diff):
                # (the reader's product of the tables missed the belief by rounding)
                text = fac.text(exact_initial=True)
                diff = model_differences(parse_pomdpx(text), model) if text is not None else ["none"]
            exact = not diff
        except (_TooLarge, ModelError):  # e.g. a factor named like the action variable
            text, exact = None, False
        if exact:
            assert text is not None
            return text
        if factored:
            raise ModelError("the model's tensors do not factor over its state factors exactly")
    elif factored:
        raise ModelError("the factored form needs a full product state space without special elements")
    return _joint_text(model)


def writes_factored(model: POMDP) -> bool:
    """Whether :func:`write_pomdpx` writes ``model`` in the factored form.

    Only then does a reader of the file (``pomdpsol``) see its observable
    factors as ``fullyObs`` variables, i.e. solve it as a MOMDP; the joint
    form (a model with special elements such as ``term``, or tensors that do
    not factor) is a plain POMDP to it.
    """
    return _can_factor(model) and 'fullyObs="true"' in format_pomdpx(model)


def _can_factor(model: POMDP) -> bool:
    s = model.states
    if s.specials or not s.factors or not np.array_equal(s.table, Space.product(s.factors).table):
        return False
    # (values that are not tokens, `value(pos, (1;2))`, are written under token
    # names, the header keeping the labels: they made a MOMDP joint, fullyObs lost)
    return all(_is_token(f.name) for f in s.factors)


def _token_values(values: Sequence[str]) -> list[str]:
    """``values`` as ``<ValueEnum>`` tokens: kept when all are, else ``legal_names``
    (``1`` becomes ``s1``); the writer's header restores the labels."""
    if all(_is_token(v) for v in values):
        return list(values)
    return ["s_null" if v == "null" else v for v in legal_names(values, "s")]


_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_\-.]*\Z")


def _is_token(x: str) -> bool:
    return bool(_TOKEN.match(x)) and x not in ("null",)


def _xml_head(description: str, discount: float) -> list[str]:
    return [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<pomdpx version="1.0" id="kbsdm" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        'xsi:noNamespaceSchemaLocation="pomdpx.xsd">',
        f"<Description>{_esc(description)}</Description>",
        f"<Discount>{num(discount)}</Discount>",
    ]


def _esc(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _word_line(node: _Node, k: int) -> int:
    """The line of the ``k``-th word of ``node``'s text (a table may span lines)."""
    text = node.text
    for i, m in enumerate(re.finditer(r"\S+", text)):
        if i == k:
            return node.line + text.count("\n", 0, m.start())
    return node.line


def _entry(instance: str, table: str, kind: str = "ProbTable") -> str:
    return f"<Entry><Instance>{instance}</Instance><{kind}>{table}</{kind}></Entry>"


def _cond(var: str, parents: str, entries: list[str], tag: str = "CondProb") -> list[str]:
    return [f"<{tag}>", f"<Var>{var}</Var>", f"<Parent>{parents}</Parent>", '<Parameter type="TBL">',
            *entries, "</Parameter>", f"</{tag}>"]


def _header(model: POMDP, spaces: dict[str, Space], actual: dict[str, Space], observable: bool,
            form: str, extra: dict[str, Any] | None = None) -> str:
    h: dict[str, Any] = {"name": model.name, **(extra or {})}
    for key, space in spaces.items():
        if space != actual[key]:
            h[key] = space_to_json(space)
    if observable and model.observable:
        h["observable"] = list(model.observable)
    term = [int(i) for i in np.nonzero(model.terminal)[0]]
    if term:
        h["terminal"] = term
    return f"{model.name}: written by kbsdm ({form} form)\n#kbsdm {dump_header(h)}\n"


def _joint_text(model: POMDP) -> str:
    """One joint state variable, one observation variable, explicit tables."""
    st = legal_names(model.states.labels, "s")
    ac = legal_names(model.actions.labels, "a")
    ob = legal_names(model.observations.labels, "o")
    actual = {"states": Space.flat("state", st), "actions": Space.flat("action", ac),
              "observations": Space.flat("obs", ob)}
    spaces = {"states": model.states, "actions": model.actions, "observations": model.observations}
    lines = _xml_head(_header(model, spaces, actual, True, "joint"), model.discount)
    lines += [
        "<Variable>",
        '<StateVar vnamePrev="state_0" vnameCurr="state_1" fullyObs="false">',
        f"<ValueEnum>{' '.join(st)}</ValueEnum>", "</StateVar>",
        f'<ObsVar vname="obs"><ValueEnum>{" ".join(ob)}</ValueEnum></ObsVar>',
        f'<ActionVar vname="action"><ValueEnum>{" ".join(ac)}</ValueEnum></ActionVar>',
        '<RewardVar vname="reward"/>', "</Variable>",
        "<InitialStateBelief>",
        *_cond("state_0", "null", [_entry("-", " ".join(num(x) for x in model.initial.tolist()))]),
        "</InitialStateBelief>",
    ]
    for tag, var, parent, mats, cols in (
        ("StateTransitionFunction", "state_1", "action state_0", model.T, st),
        ("ObsFunction", "obs", "action state_1", model.Z, ob),
    ):
        entries = []
        for a, m in enumerate(mats):
            coo = sp.coo_array(m) if sp.issparse(m) else sp.coo_array(np.asarray(m))
            order = np.lexsort((coo.col, coo.row))
            entries.extend(
                _entry(f"{ac[a]} {st[r]} {cols[c]}", num(v))
                for r, c, v in zip(coo.row[order].tolist(), coo.col[order].tolist(),
                                   coo.data[order].tolist(), strict=True)
            )
        lines += [f"<{tag}>", *_cond(var, parent, entries), f"</{tag}>"]
    rentries = [
        _entry(f"{ac[a]} {st[s]}", num(model.R[a, s]), "ValueTable")
        for a in range(model.n_actions) for s in np.nonzero(model.R[a])[0].tolist()
    ]
    if not rentries:
        rentries = [_entry("* *", "0", "ValueTable")]
    lines += ["<RewardFunction>", *_cond("reward", "action state_0", rentries, "Func"), "</RewardFunction>",
              "</pomdpx>", ""]
    return "\n".join(lines)


class _TooLarge(Exception):
    """A factored table would be too large; the writer falls back to the joint form."""


def _exact_ones(m: sp.csr_array) -> sp.csr_array:
    """Rows with one nonzero hold a known value: make it exactly 1 (not a rounded sum)."""
    m.sum_duplicates()
    single = np.diff(m.indptr) == 1
    m.data[m.indptr[:-1][single]] = 1.0
    return m


class _Factored:
    """The factored form: one StateVar per factor, minimal parents per action."""

    def __init__(self, model: POMDP) -> None:
        self.m = model
        self.space = model.states
        self.factors = list(model.states.factors)
        #: Each factor's values as written (tokens; the header keeps the labels).
        self.values = [_token_values(f.values) for f in self.factors]
        self.written = Space.product([Factor(f.name, tuple(v))
                                      for f, v in zip(self.factors, self.values, strict=True)])
        self.sizes = [len(f.values) for f in self.factors]
        self.S = len(self.space)
        self.prev = [f"{f.name}_0" for f in self.factors]
        self.curr = [f"{f.name}_1" for f in self.factors]
        self.ac = legal_names(model.actions.labels, "a")
        self.rng = np.random.default_rng(0)  # projections for dependencies(); fixed: output is deterministic

    def dependencies(self, m: Any) -> list[int]:
        """The factors the rows of ``m`` (one per state) change with.

        Compares a random projection of each row (two of them), reshaped to
        the factor grid; equal rows always project equally, so a factor found
        irrelevant is irrelevant unless two different rows collide, which the
        writer's read-back check would catch.
        """
        csr = sp.csr_array(m)
        w = self.rng.uniform(1.0, 2.0, size=(csr.shape[1], 2))
        sig = np.asarray(csr @ w).reshape([*self.sizes, 2])
        out = []
        for j in range(len(self.factors)):
            first = np.take(sig, [0], axis=j)
            if not np.array_equal(sig, np.broadcast_to(first, sig.shape)):
                out.append(j)
        return out

    def rows_table(self, m: Any, parents: list[int]) -> np.ndarray:
        """(configs of parents, columns): the rows of ``m`` at the parents' values, others first."""
        csr = sp.csr_array(m)
        n_cfg = int(np.prod([self.sizes[j] for j in parents], dtype=np.int64))
        if n_cfg * csr.shape[1] > DENSE_TABLE:
            raise _TooLarge
        # state index of each parent config (other factors at their first value)
        idx = np.zeros(n_cfg, dtype=np.int64)
        cfg = np.arange(n_cfg)
        for j in reversed(parents):
            stride = int(np.prod(self.sizes[j + 1:], dtype=np.int64))
            idx += (cfg % self.sizes[j]) * stride
            cfg //= self.sizes[j]
        return np.asarray(csr[idx].toarray())

    def cpt(self, per_action: list[Any], var: str, slice_names: list[str], value_names: Sequence[str],
            values: bool = False, own: int | None = None) -> list[str]:
        """A CondProb (or Func) whose rows, per action and state, are given.

        Parents are the action and the union over actions of the factors the
        rows depend on, and factor ``own`` (a state variable's own previous
        value, which pomdpsol needs among the parents of its next value even
        where the table does not depend on it: without it, SparseTable.cpp
        asserts).  Within an action, entries are split on one parent at a time
        and put ``*`` for every parent the rest of the table does not depend
        on (context-specific independence, as in RockSample's files).
        """
        per_parents = [self.dependencies(m) for m in per_action]
        union = sorted({j for ps in per_parents for j in ps} | ({own} if own is not None else set()))
        entries: list[str] = []
        for a, (m, parents) in enumerate(zip(per_action, per_parents, strict=True)):
            rows = self.rows_table(m, parents)
            shape = [self.sizes[j] for j in parents]
            self._split(rows.reshape([*shape, rows.shape[1]]), parents, {}, a, union, value_names,
                        values, entries)
        if values and not entries:
            entries = [_entry(" ".join(["*"] * (1 + len(union))), "0", "ValueTable")]
        parents_text = " ".join(["action", *(slice_names[j] for j in union)])
        return _cond(var, parents_text, entries, "Func" if values else "CondProb")

    def _split(self, x: np.ndarray, axes: list[int], fixed: dict[int, int], a: int, union: list[int],
               value_names: Sequence[str], values: bool, out: list[str]) -> None:
        keep = []
        for i in range(len(axes)):
            first = np.take(x, [0], axis=i)
            if not np.array_equal(x, np.broadcast_to(first, x.shape)):
                keep.append(i)
        for i in reversed([i for i in range(len(axes)) if i not in keep]):
            x = np.take(x, 0, axis=i)
        axes = [axes[i] for i in keep]
        if axes:
            for v in range(x.shape[0]):
                self._split(x[v], axes[1:], {**fixed, axes[0]: v}, a, union, value_names, values, out)
            return
        row = x
        inst = [self.values[j][fixed[j]] if j in fixed else "*" for j in union]
        head = " ".join([self.ac[a], *inst])
        if values:
            if row[0] != 0.0:
                out.append(_entry(head, num(row[0]), "ValueTable"))
            return
        nz = np.nonzero(row)[0]
        if nz.size * 4 <= row.size:
            out.extend(_entry(f"{head} {value_names[k]}", num(row[k])) for k in nz.tolist())
        else:
            out.append(_entry(f"{head} -", " ".join(num(v) for v in row.tolist())))

    def initial_margins(self) -> tuple[list[np.ndarray], np.ndarray] | None:
        """Per-factor marginals of the initial belief and their product, or
        None when the belief is not a product of them to within
        :data:`PRODUCT_RTOL` (relative, in every entry; a zero stays zero)."""
        m, tab = self.m, self.space.table
        margs = []
        for j, f in enumerate(self.factors):
            marg = np.bincount(tab[:, j], weights=m.initial, minlength=len(f.values))
            if np.count_nonzero(marg) == 1:  # a known value: exactly 1, not a rounded sum
                marg = (marg > 0).astype(float)
            margs.append(marg)
        prod = np.ones(1)
        for marg in margs:  # (as the reader multiplies the tables: first factor first)
            prod = np.multiply.outer(prod, marg).ravel()
        if not bool(np.all(np.abs(prod - m.initial) <= PRODUCT_RTOL * np.abs(m.initial))):
            return None
        return margs, prod

    def text(self, exact_initial: bool = False) -> str | None:
        """The factored text, or None where it cannot say the model.

        ``exact_initial`` puts the initial belief in the header even where
        the tables' product seems to give it bit for bit (the caller's
        read-back found it does not).
        """
        m = self.m
        # initial belief: one table per factor (what pomdpsol reads: one
        # CondProb per state variable, <Var> naming one variable), or the
        # joint form for a belief that is not a product
        found = self.initial_margins()
        if found is None:
            return None
        margs, prod = found
        S, tab = self.S, self.space.table
        # observation split for MOMDPs: the reader puts copies of the fully
        # observable factors first, then the ObsVars.
        obs_factors = list(m.observations.factors)
        fully = [f.name for f in self.factors if f.name in m.observable]
        n = len(fully)
        rest = obs_factors[n:]
        # The reader's MOMDP observation: copies of the fully observable
        # factors first, then the ObsVar.  When the model's observation space
        # has that shape, write only the rest; otherwise write the whole
        # observation as the ObsVar and tell the reader not to add the copies.
        augment = bool(
            m.observable
            and [f.name for f in obs_factors[:n]] == fully
            and all(f == self.space.factor(f.name) for f in obs_factors[:n])
            and len(rest) == 1
            and not m.observations.specials
            and np.array_equal(m.observations.table, Space.product(obs_factors).table)
            and _is_token(rest[0].name)
            and all(_is_token(v) for v in rest[0].values)
        )
        if augment:
            obs_name, obs_values = rest[0].name, list(rest[0].values)
            n_rest = len(obs_values)
            Zr = []
            for z in m.Z:
                coo = sp.coo_array(z) if sp.issparse(z) else sp.coo_array(np.asarray(z))
                Zr.append(sp.csr_array((coo.data, (coo.row, coo.col % n_rest)), shape=(S, n_rest)))
            # the reader's copies carry the values as written
            reader_obs = m.observations if self.written == m.states else Space.product(
                [self.written.factor(f.name) for f in obs_factors[:n]] + [rest[0]])
        else:
            o = m.observations
            single = len(o.factors) == 1 and not o.specials and _is_token(o.factors[0].name)
            obs_name = o.factors[0].name if single else "obs"
            obs_values = legal_names(o.labels, "o")
            Zr = [sp.csr_array(z) for z in m.Z]
            reader_obs = Space.flat(obs_name, obs_values)
        if obs_name in self.prev or obs_name in self.curr or obs_name == "action":
            return None
        spaces = {"states": m.states, "actions": m.actions, "observations": m.observations}
        actual = {"states": self.written, "actions": Space.flat("action", self.ac),
                  "observations": reader_obs}
        extra: dict[str, Any] = {"augment": False} if m.observable and not augment else {}
        if exact_initial or not np.array_equal(prod, m.initial):
            # a product up to rounding (0.1 * 0.3 summed back is not 0.1): the
            # tables are that product, the header keeps the exact numbers
            extra["initial"] = m.initial.tolist()
        lines = _xml_head(_header(m, spaces, actual, False, "factored", extra), m.discount)
        lines.append("<Variable>")
        for f, vals, p, c in zip(self.factors, self.values, self.prev, self.curr, strict=True):
            obs_flag = "true" if f.name in m.observable else "false"
            lines += [f'<StateVar vnamePrev="{p}" vnameCurr="{c}" fullyObs="{obs_flag}">',
                      f"<ValueEnum>{' '.join(vals)}</ValueEnum>", "</StateVar>"]
        lines += [f'<ObsVar vname="{obs_name}"><ValueEnum>{" ".join(obs_values)}</ValueEnum></ObsVar>',
                  f'<ActionVar vname="action"><ValueEnum>{" ".join(self.ac)}</ValueEnum></ActionVar>',
                  '<RewardVar vname="reward"/>', "</Variable>"]
        lines.append("<InitialStateBelief>")
        for j, marg in enumerate(margs):
            lines += _cond(self.prev[j], "null", [_entry("-", " ".join(num(x) for x in marg.tolist()))])
        lines.append("</InitialStateBelief>")
        # transitions: each factor's marginal given (action, state)
        lines.append("<StateTransitionFunction>")
        for j, f in enumerate(self.factors):
            onehot = sp.csr_array((np.ones(S), (np.arange(S), tab[:, j])), shape=(S, len(f.values)))
            marg = [_exact_ones(sp.csr_array(t @ onehot)) for t in m.T]
            lines += self.cpt(marg, self.curr[j], self.prev, self.values[j], own=j)
        lines.append("</StateTransitionFunction>")
        lines.append("<ObsFunction>")
        lines += self.cpt(Zr, obs_name, self.curr, obs_values)
        lines.append("</ObsFunction>")
        lines.append("<RewardFunction>")
        rcols = [sp.csr_array(m.R[a].reshape(-1, 1)) for a in range(m.n_actions)]
        lines += self.cpt(rcols, "reward", self.prev, (), values=True)
        lines += ["</RewardFunction>", "</pomdpx>", ""]
        return "\n".join(lines)
