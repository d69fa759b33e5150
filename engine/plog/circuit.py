"""Arithmetic circuits extracted from ProbLog's compiled d-DNNF, evaluated in batches.

ProbLog compiles a ground program to CNF (with an indicator variable for every
probabilistic choice and every derived atom) and then, with the ``dsharp``
compiler it ships, to a smooth d-DNNF.  Its weighted model count (WMC) is the
normaliser, and evidence and queries are weight changes: observing atom ``x``
true sets the weight of the literal ``-x`` to 0.  So for evidence ``e`` and
target ``q``

    P(q | e) = WMC(weights masked by q and e) / WMC(weights masked by e).

:func:`build_circuit` lays the d-DNNF out as a levelled arithmetic circuit in
numpy arrays (literal leaves carry weights, AND is a product, OR a sum).  Only
the atoms whose weights can change (the *inputs*: evidence and target atoms)
stay symbolic; every sub-circuit that does not depend on an input is folded
into a constant once, at build time.  :meth:`Circuit.evaluate` then computes
the circuit for a whole batch of input weights, one column per evidence set,
with a few vectorized gathers and in-place products or sums per level.

Values are kept *scaled*: a mantissa in [0.5, 1) (or 0) and an int64 binary
exponent per node (:meth:`Circuit.evaluate_scaled`), renormalised with
``frexp`` after every level.  A product of a few hundred probabilities such
as ``0.1**330`` is far below the smallest float64 (about 1e-308), so plain
float64 evaluation would underflow to 0 (a false "probability zero") or lose
digits in the subnormal range; with the exponent kept apart it cannot
underflow, and a zero is exactly a structural zero (a literal of weight 0).
Scaling by a power of two is exact, so wherever plain float64 does not
underflow the result is bit for bit what it would give (same products and
sums, same rounding).  That is also why a circuit that provably cannot
underflow (:attr:`Circuit.plain_safe`: even the product of the smallest
weight of every variable is a normal float) is evaluated in plain float64,
about three times faster for small batches, with the same result.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Circuit", "ZERO_EXP", "build_circuit", "unscale"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_CHUNK = 1024  # columns per pass: keeps the working set in cache

#: The exponent of a zero: far below any real one, so that aligning a sum to
#: its largest term scales a zero term by 2**(about -2**40), which is 0.
ZERO_EXP = -(1 << 40)
_RENORM = 256  # factors multiplied between renormalisations (0.5**256 is a normal float)


def _scaled(x: float) -> tuple[float, int]:
    """``x`` as (mantissa in [0.5, 1), exponent), or (0.0, ZERO_EXP) for 0."""
    m, e = math.frexp(x)
    return (0.0, ZERO_EXP) if m == 0.0 else (m, e)


def _const_mul(factors: Sequence[tuple[float, int]]) -> tuple[float, int]:
    m, e = 0.5, 1  # 1.0
    for fm, fe in factors:
        if fm == 0.0:
            return (0.0, ZERO_EXP)
        m2, de = math.frexp(m * fm)
        m, e = m2, e + fe + de
    return (m, e)


def _const_add(terms: Sequence[tuple[float, int]]) -> tuple[float, int]:
    live = [(m, e) for m, e in terms if m != 0.0]
    if not live:
        return (0.0, ZERO_EXP)
    top = max(e for _, e in live)
    total = 0.0
    for m, e in live:
        total += math.ldexp(m, e - top)
    m, de = math.frexp(total)
    return (m, top + de)


def _renormalise(m: FloatArray, e: IntArray) -> None:
    """In place: mantissas back into [0.5, 1), zeros get :data:`ZERO_EXP`."""
    fm, de = np.frexp(m)
    m[...] = fm
    e += de
    e[fm == 0.0] = ZERO_EXP


def unscale(m: FloatArray, e: IntArray) -> FloatArray:
    """``m * 2**e`` as float64 (0 for a zero; may underflow for tiny values)."""
    return np.ldexp(m, np.clip(e, -(1 << 20), 1 << 20))


@dataclass(frozen=True)
class _Level:
    """Nodes of one depth and operation, sorted by fan-in (largest first).

    ``slots[j]`` holds the j-th child row of the first ``len(slots[j])`` nodes,
    so a level costs one gather and one in-place operation per slot.
    """

    op: str  # "mul" or "add"
    out: IntArray  # rows written
    slots: tuple[IntArray, ...]


@dataclass(frozen=True)
class Circuit:
    """A levelled arithmetic circuit over the literals of its input atoms.

    Rows ``2*i`` and ``2*i + 1`` of the value matrix hold the weights of the
    literals ``x`` and ``-x`` of input atom ``inputs[i]``; then the constants;
    then the internal nodes, level by level.  ``root`` is the row of the output
    (it may be a constant row when no input matters).
    """

    inputs: tuple[int, ...]
    base: FloatArray  # (2 * len(inputs),) input literal weights before masking
    const_mant: FloatArray  # the constants, scaled (mantissa, exponent)
    const_exp: IntArray
    levels: tuple[_Level, ...]
    n_rows: int
    root: int
    # No node can underflow or overflow float64 (see build_circuit): evaluate plainly.
    plain_safe: bool = False
    constants: FloatArray | None = None  # the constants as float64 (exact when plain_safe)

    @property
    def size(self) -> int:
        """Number of internal (product and sum) nodes left after constant folding."""
        return sum(len(lv.out) for lv in self.levels)

    def input_weights(self, batch: int) -> FloatArray:
        """Base input weights repeated for ``batch`` columns, shape (2*len(inputs), batch)."""
        return np.repeat(self.base[:, None], batch, axis=1)

    def evaluate(self, weights: FloatArray) -> FloatArray:
        """WMC of the root for each column of ``weights``, as float64 (a WMC below
        about 1e-308 underflows: take ratios with :meth:`evaluate_scaled`)."""
        return unscale(*self.evaluate_scaled(weights))

    def evaluate_scaled(
        self, weights: FloatArray, plain: bool | None = None
    ) -> tuple[FloatArray, IntArray]:
        """WMC of the root for each column of ``weights`` (from :meth:`input_weights`),
        as mantissas in [0.5, 1) and int64 exponents: the WMC is ``m * 2**e``
        (``m`` is 0 exactly when the WMC is 0; then ``e`` is :data:`ZERO_EXP`).

        ``plain`` (default: :attr:`plain_safe`, when ``weights`` are the base
        weights with some set to 0, as the masks make them) computes in plain
        float64 and scales only the root: the same numbers when nothing
        underflows.
        """
        if plain is None:
            plain = self.plain_safe and bool(
                np.all((weights == 0.0) | (weights == self.base[:, None]))
            )
        if plain:
            fm, fe = np.frexp(self._evaluate_plain(weights))
            return fm, np.where(fm == 0.0, ZERO_EXP, fe).astype(np.int64)
        return self._evaluate_scaled(weights)

    def _evaluate_plain(self, weights: FloatArray) -> FloatArray:
        batch = weights.shape[1]
        n_in = len(self.base)
        n_c = len(self.const_mant)
        consts = self.constants
        if consts is None:
            consts = unscale(self.const_mant, self.const_exp)
        out = np.empty(batch)
        vals = np.empty((self.n_rows, min(batch, _CHUNK)))
        for lo in range(0, batch, _CHUNK):
            hi = min(lo + _CHUNK, batch)
            v = vals[:, : hi - lo]
            v[:n_in] = weights[:, lo:hi]
            v[n_in : n_in + n_c] = consts[:, None]
            for lv in self.levels:
                ufunc = np.multiply if lv.op == "mul" else np.add
                acc = v[lv.slots[0]]
                for slot in lv.slots[1:]:
                    part = acc[: len(slot)]
                    ufunc(part, v[slot], out=part)
                v[lv.out] = acc
            out[lo:hi] = v[self.root]
        return out

    def _evaluate_scaled(self, weights: FloatArray) -> tuple[FloatArray, IntArray]:
        batch = weights.shape[1]
        n_in = len(self.base)
        n_c = len(self.const_mant)
        out_m = np.empty(batch)
        out_e = np.empty(batch, dtype=np.int64)
        width = min(batch, _CHUNK)
        mants = np.empty((self.n_rows, width))
        exps = np.empty((self.n_rows, width), dtype=np.int64)
        for lo in range(0, batch, _CHUNK):
            hi = min(lo + _CHUNK, batch)
            m = mants[:, : hi - lo]
            e = exps[:, : hi - lo]
            fm, fe = np.frexp(weights[:, lo:hi])
            m[:n_in] = fm
            e[:n_in] = np.where(fm == 0.0, ZERO_EXP, fe)
            m[n_in : n_in + n_c] = self.const_mant[:, None]
            e[n_in : n_in + n_c] = self.const_exp[:, None]
            for lv in self.levels:
                first = lv.slots[0]
                if lv.op == "mul":
                    am = m[first]
                    ae = e[first]
                    for j, slot in enumerate(lv.slots[1:], 1):
                        k = len(slot)
                        np.multiply(am[:k], m[slot], out=am[:k])
                        np.add(ae[:k], e[slot], out=ae[:k])
                        if j % _RENORM == 0:
                            _renormalise(am[:k], ae[:k])
                else:
                    # align every term to the largest exponent (exact: powers of two)
                    ae = e[first]
                    for slot in lv.slots[1:]:
                        k = len(slot)
                        np.maximum(ae[:k], e[slot], out=ae[:k])
                    am = np.ldexp(m[first], e[first] - ae)
                    for slot in lv.slots[1:]:
                        k = len(slot)
                        am[:k] += np.ldexp(m[slot], e[slot] - ae[:k])
                _renormalise(am, ae)
                m[lv.out] = am
                e[lv.out] = ae
            out_m[lo:hi] = m[self.root]
            out_e[lo:hi] = e[self.root]
        return out_m, out_e


def build_circuit(
    formula: Iterable[tuple[int, object, str]],
    root: int,
    weights: Mapping[int, tuple[float, float]],
    inputs: Sequence[int],
) -> Circuit:
    """Lay out a d-DNNF (ProbLog ``DDNNF``: nodes ``(index, node, type)``) as a circuit.

    Parameters
    ----------
    formula
        The d-DNNF's nodes in index order; children come before parents.  Types
        are ``atom``, ``conj`` and ``disj``.
    root
        Index of the root node (ProbLog: the last node).
    weights
        Atom index -> (weight of the atom, weight of its negation), already
        masked by compile-time evidence; atoms not listed weigh (1, 1).
    inputs
        Atoms whose weights change between evaluations (evidence and targets).
        The d-DNNF is smooth, but an input it does not mention at all still
        needs the factor ``w(x) + w(-x)`` at the root.
    """
    inputs = tuple(sorted(set(inputs)))
    index = {a: i for i, a in enumerate(inputs)}
    base = np.ones(2 * len(inputs))
    for a, i in index.items():
        base[2 * i], base[2 * i + 1] = weights.get(a, (1.0, 1.0))
    n_in = len(base)

    # A value is ("c", (mantissa, exponent)): a constant, scaled as in
    # Circuit.evaluate_scaled so that folding cannot underflow either;
    # ("in", input row) or ("op", k) for the k-th internal node.  Rows are
    # assigned once all constants are known.
    Const = tuple[float, int]
    ONE: Const = (0.5, 1)
    ZERO: Const = (0.0, ZERO_EXP)
    values: dict[int, tuple[str, Const | int]] = {}
    ops: list[tuple[str, list[tuple[str, Const | int]]]] = []
    used: set[int] = set()
    atoms: set[int] = set()

    def literal(c: int | None) -> tuple[str, Const | int]:
        if c is None:
            return ("c", ZERO)
        if c == 0:
            return ("c", ONE)
        a = abs(c)
        if a in atoms:
            used.add(a)
            if a in index:
                return ("in", 2 * index[a] + (0 if c > 0 else 1))
            wp, wn = weights.get(a, (1.0, 1.0))
            return ("c", _scaled(wp if c > 0 else wn))
        if c < 0:
            raise ValueError(f"the d-DNNF negates the internal node {a}")
        return values[a]

    def combine(op: str, kids: list[tuple[str, Const | int]]) -> tuple[str, Const | int]:
        consts = [k[1] for k in kids if k[0] == "c"]
        rows = [k for k in kids if k[0] != "c"]
        c = _const_mul(consts) if op == "mul" else _const_add(consts)  # type: ignore[arg-type]
        if not rows or (op == "mul" and c == ZERO):
            return ("c", c)
        if (op == "mul" and c != ONE) or (op == "add" and c != ZERO):
            rows.append(("c", c))
        if len(rows) == 1:
            return rows[0]
        ops.append((op, rows))
        return ("op", len(ops) - 1)

    for idx, node, kind in formula:
        if kind == "atom":
            atoms.add(idx)
            continue
        kids = [literal(c) for c in node.children]  # type: ignore[attr-defined]
        values[idx] = combine("mul" if kind == "conj" else "add", kids)
    top = literal(root)
    missing = [a for a in inputs if a not in used]
    if missing:
        smooth = [combine("add", [("in", 2 * index[a]), ("in", 2 * index[a] + 1)]) for a in missing]
        top = combine("mul", [top, *smooth])

    const_values: list[Const] = sorted(
        {k[1] for _, kids in ops for k in kids if k[0] == "c"}  # type: ignore[misc]
    )
    if top[0] == "c":
        const_values = sorted({*const_values, top[1]})  # type: ignore[arg-type]
    const_row = {v: n_in + i for i, v in enumerate(const_values)}
    first_op = n_in + len(const_values)

    def row(v: tuple[str, Const | int]) -> int:
        if v[0] == "in":
            return int(v[1])  # type: ignore[arg-type]
        if v[0] == "c":
            return const_row[v[1]]  # type: ignore[index]
        return first_op + int(v[1])  # type: ignore[arg-type]

    level = np.zeros(len(ops), dtype=np.int64)
    for k, (_, kids) in enumerate(ops):
        level[k] = 1 + max((level[int(c[1])] for c in kids if c[0] == "op"), default=0)  # type: ignore[arg-type]
    levels = []
    for lvl in range(1, int(level.max(initial=0)) + 1):
        for op in ("mul", "add"):
            ks = [int(k) for k in np.nonzero(level == lvl)[0] if ops[k][0] == op]
            if not ks:
                continue
            ks.sort(key=lambda k: -len(ops[k][1]))
            width = len(ops[ks[0]][1])
            slots = tuple(
                np.asarray(
                    [row(ops[k][1][j]) for k in ks if len(ops[k][1]) > j], dtype=np.int64
                )
                for j in range(width)
            )
            levels.append(
                _Level(op, np.asarray([first_op + k for k in ks], dtype=np.int64), slots)
            )
    # Every term of a node's polynomial uses each variable at most once (the
    # d-DNNF is decomposable), so a nonzero node value is at least the product
    # over all variables of min(1, its smallest nonzero literal weight), and at
    # most the product of max(1, w(x) + w(-x)); with both well inside float64's
    # normal range (2**-1022 .. 2**1024; the margin covers rounding) plain
    # float64 cannot underflow or overflow anywhere.
    low = high = 0.0
    for a in atoms | set(inputs):
        wp, wn = weights.get(a, (1.0, 1.0)) if a not in index else (
            base[2 * index[a]], base[2 * index[a] + 1])
        nonzero = [w for w in (wp, wn) if w > 0.0]
        if nonzero:
            low += math.log2(min(1.0, *nonzero))
        high += math.log2(max(1.0, wp + wn))
    plain_safe = low > -900.0 and high < 900.0
    return Circuit(
        inputs=inputs,
        base=base,
        const_mant=np.asarray([m for m, _ in const_values], dtype=float),
        const_exp=np.asarray([e for _, e in const_values], dtype=np.int64),
        levels=tuple(levels),
        n_rows=first_op + len(ops),
        root=row(top),
        plain_safe=plain_safe,
        constants=np.asarray([math.ldexp(m, max(e, -2000)) for m, e in const_values],
                             dtype=float),
    )
