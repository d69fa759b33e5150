"""The sawtooth upper bound (Hauskrecht 2000; Smith & Simmons 2005).

The bound is stored as corner values ``c[s]`` (upper bounds at the vertices
of the simplex, from FIB) and belief-value points ``(b_i, v_i)``.  By
convexity of V*, writing ``b = phi b_i + (1 - phi) r`` with ``phi = min_{s in
supp b_i} b(s) / b_i(s)`` gives

    V*(b) <= c @ b + phi (v_i - c @ b_i),

and the bound is the minimum over points (and the corner interpolation
itself).  The FIB hyperplanes ``max_a Q_fib[a] @ b`` are a second valid upper
bound; :meth:`Sawtooth.value` returns the smaller of the two.

Evaluation is vectorised over the points: only points whose two "anchor"
states (the first and the heaviest state of the support) lie in ``supp b`` can
give ``phi > 0``, so a cheap test on the anchors selects the candidates and
one gather / ``minimum.reduceat`` computes every ``phi``.

Incremental reads: point values and corners only ever decrease, so a cached
upper value ``u`` read at :attr:`Sawtooth.version` ``t`` stays valid, and
``min(u, c @ b, saw over the points changed since t)`` is a valid bound too;
``values(..., since=t)`` evaluates only those points, and the caller takes
the minimum with its cached value.  Without a corner change since ``t`` this
is exactly as tight as a full read.  A corner ``c[s]`` lowered by ``d``
lowers point ``i``'s term at ``b`` by ``d (b(s) - phi_i b_i(s))``; the points
whose support holds ``s`` are marked changed, the others' (smaller) share is
picked up at the node's next full read (new look-aheads read in full).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from engine.model import FloatArray, IntArray
from planners.solvers.base import CALL

__all__ = ["Sawtooth"]

# the ufuncs' reductions themselves (what ndarray.min / .all call, without the
# method's Python wrapper: the same reductions)
_MIN = np.minimum.reduce
_ALL = np.logical_and.reduce
_AND = np.bitwise_and.reduce
_OR = np.bitwise_or.reduce

#: ``1 << j`` for the 64 bits of a word (:meth:`Sawtooth._dense_gain`'s belief masks)
_BIT = np.left_shift(np.uint64(1), np.arange(64, dtype=np.uint64))
_NOBIT = np.uint64(0)


def _entries(ii: IntArray, ptr: IntArray, plen: IntArray
             ) -> tuple[IntArray, IntArray, IntArray]:
    """Points ``ii``'s stored entries, concatenated: (their counts, where each
    point's run starts in the concatenation, the entries' offsets in the store)."""
    lens = plen[ii]
    ends = lens.cumsum()
    first = ends - lens
    offs = (ptr[ii] - first).repeat(lens) + np.arange(int(ends[-1]))  # (the total)
    return lens, first, offs


#: Up to this many states the points are also stored densely and evaluated
#: with contiguous array operations (beliefs there usually have wide supports).
DENSE_S = 512
#: Elements per chunk of the dense (states x beliefs x points) ratio tensor.
CHUNK = 1 << 18
#: Dense form: the points' supports are gathered (:meth:`Sawtooth._dense_gain`)
#: while they fill at most this fraction of the states on average, else the
#: whole ratio tensor is formed (contiguous, faster for wide supports: Hallway's
#: points cover ~70 % of its 60 states, RockSample (4,4)'s ~4 % of 257).
GATHER_FILL = 0.5
#: The dense read keeps the arrays it forms from a caller's beliefs (``prep``,
#: see :meth:`Sawtooth._dense_gain`) while they hold at most this many elements
#: in all (about 80 MB); only speed depends on it.
PREP_FLOATS = 10_000_000


class _Grow:
    """A growable 1-d numpy buffer."""

    def __init__(self, dtype: type, cap: int = 1024) -> None:
        self.buf = np.zeros(cap, dtype=dtype)
        self.n = 0

    def extend(self, x: np.ndarray) -> None:
        m = self.n + x.shape[0]
        if m > self.buf.shape[0]:
            new = np.zeros(max(m, 2 * self.buf.shape[0]), dtype=self.buf.dtype)
            new[: self.n] = self.buf[: self.n]
            self.buf = new
        self.buf[self.n : m] = x
        self.n = m

    def push(self, x: float) -> None:
        """Append one element (what ``extend`` of a one-element array does)."""
        n = self.n
        if n == self.buf.shape[0]:
            new = np.zeros(2 * n, dtype=self.buf.dtype)
            new[:n] = self.buf[:n]
            self.buf = new
        self.buf[n] = x
        self.n = n + 1

    def view(self) -> np.ndarray:
        return self.buf[: self.n]


class Sawtooth:
    """Corner values plus belief-value points; see the module docstring.

    Parameters
    ----------
    corners
        Upper bounds at the simplex vertices, shape (S,).
    hyperplanes
        Extra upper-bound hyperplanes (the FIB Q-vectors), shape (A, S).
    meter
        Called with the work units of each evaluation (elements touched plus
        :data:`~planners.solvers.base.CALL` per numpy call; see
        :class:`planners.solvers.base.ProgressClock`).
    block
        Optional, per state, its observable block (a MOMDP's ``x``).  Points
        are then also listed by the block of their first state, and a read
        tests only the points of the blocks the belief touches (a point
        whose first state lies outside ``supp b`` has ``phi = 0``): the same
        values, without a pass over every point of every block.
    """

    def __init__(self, corners: FloatArray, hyperplanes: FloatArray,
                 meter: Callable[[float], None] | None = None,
                 block: IntArray | None = None) -> None:
        self.meter = meter
        #: counts changes (points added or lowered, corners lowered)
        self.version = 0
        #: counts corner changes only (see :meth:`hull`)
        self.c_version = 0
        self.changed = _Grow(np.int64)  # version of each point's last change
        self.c = np.array(corners, dtype=np.float64)
        self.H = np.asarray(hyperplanes, dtype=np.float64)
        self.S = self.c.shape[0]
        self._work = np.zeros(self.S)
        self._pos = np.full(self.S, -1, dtype=np.int64)
        self.ptr = _Grow(np.int64)
        self.ptr.extend(np.zeros(1, dtype=np.int64))
        #: each point's support size (``ptr[i + 1] - ptr[i]``)
        self.plen = _Grow(np.int64)
        self.idx = _Grow(np.int64, 4096)
        self.val = _Grow(np.float64, 4096)
        #: ``1 / val`` (the dense read's factors, see :meth:`_dense_gain`)
        self.inv = _Grow(np.float64, 4096)
        self.v = _Grow(np.float64)
        self.delta = _Grow(np.float64)
        self.anchor1 = _Grow(np.int64)
        self.anchor2 = _Grow(np.int64)
        self.anchor3 = _Grow(np.int64)
        #: the three anchors again as the rows of one array (one gather for all three)
        self.anchors = np.zeros((3, 1024), dtype=np.int64)
        # small state spaces: points also kept dense as 1 / b_i (inf off the support)
        self.dense = self.S <= DENSE_S
        self.Pinv = np.full((64 if self.dense else 0, self.S), np.inf)
        self._prepped = 0  # elements held in callers' ``prep`` dicts
        #: the points per block of their first state (``block`` given, sparse form)
        self.block = None if block is None or self.dense else np.asarray(block, dtype=np.int64)
        nb = int(self.block.max()) + 1 if self.block is not None and self.block.size else 0
        self._by_block = [_Grow(np.int64, 64) for _ in range(nb)]

    def _candidates(self, support: IntArray) -> IntArray | None:
        """The points whose first state lies in a block of ``support`` (None: no index)."""
        if self.block is None:
            return None
        xs = self.block[support]
        if xs[0] == xs[-1] and (xs.size <= 2 or bool((xs == xs[0]).all())):
            return self._by_block[int(xs[0])].view()
        parts = [self._by_block[x].view() for x in np.unique(xs).tolist()]
        return np.concatenate(parts) if len(parts) > 1 else parts[0]

    def __len__(self) -> int:
        return self.v.n

    def value(self, idx: IntArray, val: FloatArray) -> float:
        """Upper bound at the sparse belief ``b[idx] = val``."""
        cb = float(self.c[idx] @ val)
        hb = float(np.maximum.reduce(self.H[:, idx] @ val))
        n = self.v.n
        self._charge(6, idx.size * (self.H.shape[0] + 1))
        if n == 0:
            return min(cb, hb)
        if self.dense:
            return min(cb + float(self._dense_gain(idx, val[None, :])[0]), hb)
        w = self._work
        w[idx] = val
        try:
            pts = self._candidates(idx)
            if pts is None:
                a1, a2 = self.anchor1.view(), self.anchor2.view()
                cand = np.flatnonzero((w[a1] > 0) & (w[a2] > 0) & (w[self.anchor3.view()] > 0))
            else:  # the same points, tested only where they can be
                a1, a2, a3 = self.anchor1.buf[pts], self.anchor2.buf[pts], self.anchor3.buf[pts]
                cand = np.sort(pts[(w[a1] > 0) & (w[a2] > 0) & (w[a3] > 0)])
            self._charge(8, 6 * n)
            if cand.size == 0:
                return min(cb, hb)
            ptr = self.ptr.view()
            starts = ptr[cand]
            lens = ptr[cand + 1] - starts
            total = int(lens.sum())
            first = np.cumsum(lens) - lens
            offs = np.repeat(starts - first, lens) + np.arange(total)
            ratio = w[self.idx.buf[offs]] / self.val.buf[offs]
            phi = np.minimum.reduceat(ratio, first)
            saw = cb + min(0.0, float((phi * self.delta.buf[cand]).min()))
            self._charge(12, 6 * total + 4 * cand.size)
        finally:
            w[idx] = 0.0
        return min(saw, hb)

    def _dense_charge(self, m: int, n: int) -> None:
        """The work charge of the dense (states x beliefs x points) read of ``n`` points.

        The read itself gathers over the points' supports (:meth:`_dense_gain`)
        and touches far fewer elements, but it is charged as the dense form
        it replaced, so that work-clock runs are unchanged by it.
        """
        meter = self.meter
        if meter is None:
            return
        S = self.S
        step = max(1, CHUNK // max(1, m * S))
        if n <= step:  # (one chunk, the usual case: the same charge)
            if n > 0:
                meter(CALL * 5 + 1.5 * m * n * S)
            return
        for c0 in range(0, n, step):  # (what _charge(5, ...) charges, chunk by chunk)
            meter(CALL * 5 + 1.5 * m * (min(n, c0 + step) - c0) * S)

    def _dense_gain(self, support: IntArray, W: FloatArray,
                    sel: IntArray | None = None, prep: dict | None = None) -> FloatArray:
        """min_i phi_i delta_i per row of ``W`` (m, len(support)), points ``sel`` (None: all).

        ``phi_i = min over s in supp(b_i) of b(s) / b_i(s)``, as the product
        ``b(s) * (1 / b_i(s))`` with the reciprocals stored at :meth:`add`:
        the same products the dense ratio tensor formed (there every other
        state gave ``inf`` or ``nan``, which its ``fmin`` passed over), so the
        same values, gathered over the points' supports only (RockSample
        (4,4): ~11 of 257 states per point).  ``prep``: a dict the caller
        keeps with the same ``support`` and ``W`` (the arrays formed here from
        them only, kept there for the next read of the same beliefs).
        """
        m = W.shape[0]
        n = self.v.n if sel is None else sel.size
        if self.idx.n > GATHER_FILL * self.v.n * self.S:
            Wt = prep.get("f") if prep is not None else None
            if Wt is None:
                Wfull = np.zeros((m, self.S))
                Wfull[:, support] = W
                Wt = np.ascontiguousarray(Wfull.T)[:, :, None]  # (S, m, 1)
                if prep is not None and self._prepped + Wt.size <= PREP_FLOATS:
                    self._prepped += Wt.size
                    prep["f"] = Wt
            return self._full_gain(Wt, sel)
        self._dense_charge(m, n)
        best = np.zeros(m)
        if n == 0 or m == 0:
            return best
        ptr = self.ptr.view()
        if m == 1:
            return self._gather_one(support, W[0], n, sel, best, ptr)
        if m <= 64:
            got = prep.get("b") if prep is not None else None
            if got is None:
                # per state: its position in the support (-1 off it) and which
                # rows are positive there (bit j: row j); the rows with a zero
                # column appended (column -1 is zero)
                S = self.S
                Wz = np.concatenate([W, np.zeros((m, 1))], axis=1)
                posg = np.full(S, -1, dtype=np.int64)
                posg[support] = np.arange(support.size)
                bits = np.zeros(S, dtype=np.uint64)
                bits[support] = _OR(np.where(W > 0, _BIT[:m, None], _NOBIT), axis=0)
                got = (posg, bits, Wz)
                size = Wz.size + 2 * S
                if prep is not None and self._prepped + size <= PREP_FLOATS:
                    self._prepped += size
                    prep["b"] = got
            return self._gather_bits(*got, m, n, sel, best, ptr)
        got = prep.get("g") if prep is not None else None
        if got is None:
            # the support's positions, and the rows with a zero column appended
            # (column -1 is zero)
            Wz = np.concatenate([W, np.zeros((m, 1))], axis=1)
            got = (np.arange(support.size), Wz > 0, Wz.ravel(), Wz.shape[1])
            size = 2 * Wz.size + support.size
            if prep is not None and self._prepped + size <= PREP_FLOATS:
                self._prepped += size
                prep["g"] = got
        at, Wp, Wf, width = got
        pos = self._pos
        pos[support] = at
        try:
            return self._gather_gain(pos, Wp, Wf, width, m, n, sel, best, ptr)
        finally:
            pos[support] = -1

    def _gather_gain(self, pos: IntArray, Wp: np.ndarray, Wf: FloatArray, width: int,
                     m: int, n: int, sel: IntArray | None, best: FloatArray,
                     ptr: IntArray) -> FloatArray:
        """:meth:`_dense_gain`'s pairs: ``pos`` the support's positions (-1 off it),
        ``Wp`` / ``Wf`` / ``width`` the rows with the zero column (mask, flat, width)."""
        anchors = self.anchors
        # only (belief, point) pairs whose three anchor states are positive in
        # the belief can have phi > 0; every other pair's product phi * delta
        # is a zero, which cannot lower ``best`` below its initial 0 (the
        # points' deltas are finite), so the minima are those of every pair
        pts = np.arange(n) if sel is None else sel
        per = max(1, CHUNK // max(1, 4 * m))
        for c0 in range(0, n, per):
            part = pts[c0 : c0 + per]
            q = pos[anchors[:, part]]  # (3, points): the anchors' positions
            ok = _MIN(q, axis=0) >= 0  # all three on the support
            if not _ALL(ok):
                part, q = part[ok], q[:, ok]
            if part.size == 0:
                continue
            # all three anchors positive in the belief
            jj, li = _ALL(Wp[:, q], axis=1).nonzero()
            if jj.size == 0:
                continue
            ii = part[li]
            starts = ptr[ii]
            lens = ptr[ii + 1] - starts
            first = np.cumsum(lens) - lens
            offs = np.repeat(starts - first, lens) + np.arange(int(first[-1] + lens[-1]))
            # the same products b(s) * (1 / b_i(s)) as the full gather, pair by pair
            # (flat indices: a state off the support, position -1, gives j * width - 1,
            # the zero column of row j - 1, or for j = 0 the array's last entry, also
            # a zero column: the same zero as the 2-d gather's column -1)
            ratio = (Wf[np.repeat(jj * width, lens) + pos[self.idx.buf[offs]]]
                     * self.inv.buf[offs])
            phi = np.minimum.reduceat(ratio, first)
            np.minimum.at(best, jj, phi * self.delta.buf[ii])
        return best

    def _gather_one(self, support: IntArray, b: FloatArray, n: int, sel: IntArray | None,
                    best: FloatArray, ptr: IntArray) -> FloatArray:
        """:meth:`_gather_bits` for one belief ``b`` (over ``support``).

        The belief is spread over the states' work array (zero off its
        support), which gives the same tests of the anchors (positive there)
        and the same factors ``b(s)`` (the zero column's zeros off the
        support) without the per-state masks and positions.
        """
        w = self._work
        w[support] = b
        try:
            anchors = self.anchors
            plen = self.plen.buf
            per = max(1, CHUNK // 4)
            for c0 in range(0, n, per):
                if sel is None:
                    live = _ALL(w[anchors[:, c0 : min(n, c0 + per)]] > 0, axis=0)
                else:
                    part = sel[c0 : c0 + per] if n > per else sel
                    live = _ALL(w[anchors.take(part, axis=1)] > 0, axis=0)
                li = live.nonzero()[0]
                if li.size == 0:
                    continue
                ii = (li + c0 if c0 else li) if sel is None else part[li]
                lens, first, offs = _entries(ii, ptr, plen)
                phi = np.minimum.reduceat(w[self.idx.buf[offs]] * self.inv.buf[offs], first)
                best[0] = min(best[0], float(_MIN(phi * self.delta.buf[ii])))
        finally:
            w[support] = 0.0
        return best

    def _gather_bits(self, posg: IntArray, bits: np.ndarray, Wz: FloatArray, m: int, n: int,
                     sel: IntArray | None, best: FloatArray, ptr: IntArray) -> FloatArray:
        """:meth:`_gather_gain` for at most 64 rows, with the rows' signs as bit masks.

        ``posg``: the support's positions per state (-1 off it); ``bits``: per
        state, bit ``j`` set where row ``j`` is positive (none off the
        support); ``Wz``: the rows with the zero column.  A pair (row, point)
        is live where the point's three anchors' masks share the row's bit:
        the pairs :meth:`_gather_gain` keeps, in the same order (by row, then
        point), with the same products, minima and updates of ``best``.
        """
        anchors = self.anchors
        masks = _BIT[:m, None]
        plen = self.plen.buf
        per = max(1, CHUNK // max(1, 4 * m))
        for c0 in range(0, n, per):
            if sel is None:  # (the points c0 .. c1 - 1)
                live = _AND(bits[anchors[:, c0 : min(n, c0 + per)]], axis=0)
            else:
                part = sel[c0 : c0 + per] if n > per else sel
                # (take: the same columns as anchors[:, part], in fewer steps)
                live = _AND(bits[anchors.take(part, axis=1)], axis=0)
            if live.size > 16:  # (the masks of the points with a live pair only)
                nz = live.nonzero()[0]
                jj, li = (live[nz] & masks).nonzero()
                li = nz[li]
            else:
                jj, li = (live & masks).nonzero()
            if jj.size == 0:
                continue
            ii = (li + c0 if c0 else li) if sel is None else part[li]
            lens, first, offs = _entries(ii, ptr, plen)
            # the same products b(s) * (1 / b_i(s)) (a state off the support:
            # column -1, the zero column)
            ratio = Wz[jj.repeat(lens), posg[self.idx.buf[offs]]] * self.inv.buf[offs]
            phi = np.minimum.reduceat(ratio, first)
            np.minimum.at(best, jj, phi * self.delta.buf[ii])
        return best

    def _full_gain(self, Wt: FloatArray, sel: IntArray | None = None) -> FloatArray:
        """:meth:`_dense_gain` over the dense ratio tensor (wide point supports).

        ``Wt``: the beliefs as ``(S, m, 1)`` (rows of the dense (m, S) matrix).
        """
        m = Wt.shape[1]
        n = self.v.n if sel is None else sel.size
        best = np.zeros(m)
        step = max(1, CHUNK // max(1, m * self.S))
        delta = self.delta.buf[: self.v.n] if sel is None else self.delta.buf[sel]
        Pinv = self.Pinv[: self.v.n] if sel is None else self.Pinv[sel]
        with np.errstate(invalid="ignore"):
            for c0 in range(0, n, step):
                c1 = min(n, c0 + step)
                # (S, m, points): the minimum over the leading axis runs over
                # contiguous rows (about twice as fast as over the last axis)
                ratio = Wt * Pinv[c0:c1].T[:, None, :]  # 0 * inf -> nan, ignored
                phi = np.fmin.reduce(ratio, axis=0)
                best = np.minimum(best, (phi * delta[c0:c1]).min(axis=1))
                self._charge(5, 1.5 * m * (c1 - c0) * self.S)
        return best

    def since(self, t: int | None) -> IntArray | None:
        """The points changed after version ``t`` (None: all points)."""
        if t is None:
            return None
        return (self.changed.view() > t).nonzero()[0]

    def _charge(self, calls: int, elements: float) -> None:
        if self.meter is not None:
            self.meter(CALL * calls + elements)

    def hull(self, support: IntArray, W: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The two plane bounds at the rows of ``W``: corner interpolation and FIB.

        They change only when a corner does (:attr:`c_version`), so a caller
        that reads the same beliefs again may keep them and pass them to
        :meth:`values` (``hull=``).
        """
        return W @ self.c[support], (W @ self.H[:, support].T).max(axis=1)

    def values(self, support: IntArray, W: FloatArray, since: int | None = None,
               hull: tuple[FloatArray, FloatArray] | None = None,
               prep: dict | None = None) -> FloatArray:
        """Upper bounds at the rows of ``W`` (m, len(support)), beliefs over ``support``.

        Vectorised over beliefs and points at once (see the module docstring).
        With ``since``, only the points changed after that :attr:`version` are
        read (unless a corner changed since): the result is then an upper
        bound whose minimum with a value cached at version ``since`` is at
        least as tight as a full read.  ``hull``: :meth:`hull` of the same
        rows, computed at the current :attr:`c_version` (charged as if
        recomputed, so work-clock runs do not depend on it).  ``prep``: a dict
        kept by the caller with these beliefs (see :meth:`_dense_gain`).
        """
        m = W.shape[0]
        cb, hb = self.hull(support, W) if hull is None else hull
        pts = None if self.dense else self._candidates(support)
        if pts is None:
            # (self.since(since), inline)
            sel = None if since is None else (self.changed.buf[: self.changed.n] > since).nonzero()[0]
            n = self.v.n if sel is None else sel.size
        else:
            # (n: the count the unindexed read works on, for the same work charge)
            n = self.v.n if since is None else int(np.count_nonzero(self.changed.view() > since))
            if since is not None:
                pts = pts[self.changed.buf[pts] > since]
        if self.meter is not None:  # (self._charge(6, ...), inline)
            self.meter(CALL * 6 + W.size * (self.H.shape[0] + 1))
        if n == 0 or m == 0:
            return np.minimum(cb, hb)
        if self.dense:
            return np.minimum(cb + self._dense_gain(support, W, sel, prep), hb)
        pos = self._pos
        pos[support] = np.arange(support.size)
        try:
            Wz = np.concatenate([W, np.zeros((m, 1))], axis=1)  # column -1 is zero
            if pts is None:
                p1 = pos[self.anchor1.view()]
                p2 = pos[self.anchor2.view()]
                p3 = pos[self.anchor3.view()]
                ok = (p1 >= 0) & (p2 >= 0) & (p3 >= 0)
                if sel is not None:
                    keep = np.zeros(ok.size, dtype=bool)
                    keep[sel] = True
                    ok &= keep
                live = np.flatnonzero(ok)
                if live.size == 0:
                    return np.minimum(cb, hb)
                q1, q2, q3 = p1[live], p2[live], p3[live]
            else:  # the same live points (in another order: only minima are taken)
                q1 = pos[self.anchor1.buf[pts]]
                q2 = pos[self.anchor2.buf[pts]]
                q3 = pos[self.anchor3.buf[pts]]
                ok = (q1 >= 0) & (q2 >= 0) & (q3 >= 0)
                live = pts[ok]
                if live.size == 0:
                    return np.minimum(cb, hb)
                q1, q2, q3 = q1[ok], q2[ok], q3[ok]
            mask = (Wz[:, q1] > 0) & (Wz[:, q2] > 0) & (Wz[:, q3] > 0)
            jj, li = np.nonzero(mask)
            self._charge(12, 6 * n + 8 * m * live.size)
            if jj.size == 0:
                return np.minimum(cb, hb)
            ii = live[li]
            ptr = self.ptr.view()
            starts = ptr[ii]
            lens = ptr[ii + 1] - starts
            total = int(lens.sum())
            first = np.cumsum(lens) - lens
            offs = np.repeat(starts - first, lens) + np.arange(total)
            cols = pos[self.idx.buf[offs]]
            ratio = Wz[np.repeat(jj, lens), cols] / self.val.buf[offs]
            phi = np.minimum.reduceat(ratio, first)
            gain = phi * self.delta.buf[ii]
            best = np.zeros(m)
            np.minimum.at(best, jj, gain)
            self._charge(14, 8 * total + 10 * jj.size)
        finally:
            pos[support] = -1
        return np.minimum(cb + best, hb)

    def add(self, idx: IntArray, val: FloatArray, v: float) -> int:
        """Record ``V*(b) <= v`` at the sparse belief ``b``; returns the point's slot (-1: a corner)."""
        if idx.size == 1:
            s = int(idx[0])
            if v < self.c[s]:
                self.c[s] = v
                self.c_version += 1
                self._refresh()
                self.version += 1
                n = self.v.n
                if n:
                    hit = np.flatnonzero(self.idx.view() == s)
                    pts = np.searchsorted(self.ptr.view(), hit, side="right") - 1
                    self.changed.buf[pts] = self.version
                    self._charge(4, 2 * self.idx.n)
            return -1
        self.version += 1
        self.changed.push(self.version)
        self.idx.extend(idx)
        self.val.extend(val)
        inv = 1.0 / val if self.dense else None
        if inv is not None:
            self.inv.extend(inv)
        self.ptr.push(self.idx.n)
        self.plen.push(idx.size)
        self.v.push(v)
        self.delta.push(v - float(self.c[idx] @ val))
        a1, a2, a3 = int(idx[0]), int(idx[int(val.argmax())]), int(idx[-1])
        self.anchor1.push(a1)
        self.anchor2.push(a2)
        self.anchor3.push(a3)
        row = self.v.n - 1
        if row >= self.anchors.shape[1]:
            grow = np.zeros((3, 2 * self.anchors.shape[1]), dtype=np.int64)
            grow[:, :row] = self.anchors[:, :row]
            self.anchors = grow
        self.anchors[:, row] = (a1, a2, a3)
        if self.block is not None:
            self._by_block[int(self.block[idx[0]])].extend(np.array([self.v.n - 1]))
        if self.dense:
            row = self.v.n - 1
            if row >= self.Pinv.shape[0]:
                grow = np.full((2 * self.Pinv.shape[0], self.S), np.inf)
                grow[:row] = self.Pinv[:row]
                self.Pinv = grow
            self.Pinv[row] = np.inf
            self.Pinv[row, idx] = inv
        return self.v.n - 1

    def lower_point(self, slot: int, v: float) -> None:
        """Lower the value of point ``slot`` (its belief is unchanged) to ``v``."""
        if v < self.v.buf[slot]:
            self.delta.buf[slot] += v - self.v.buf[slot]
            self.v.buf[slot] = v
            self.version += 1
            self.changed.buf[slot] = self.version

    def set_many(self, slots: IntArray, v: FloatArray) -> None:
        """Vectorised :meth:`lower_point` for many slots at once."""
        cur = self.v.buf[slots]
        new = np.minimum(cur, v)
        self.delta.buf[slots] += new - cur
        self.v.buf[slots] = new
        self.version += 1
        self.changed.buf[slots[new < cur]] = self.version

    def _refresh(self) -> None:
        """Recompute every ``v_i - c @ b_i`` after a corner changed."""
        n = self.v.n
        if n == 0:
            return
        ptr = self.ptr.view()
        lens = np.diff(ptr)
        rows = np.repeat(np.arange(n), lens)
        cb = np.bincount(rows, weights=self.c[self.idx.view()] * self.val.view(), minlength=n)
        self.delta.buf[:n] = self.v.view() - cb
