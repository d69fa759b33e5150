"""What every offline solver shares: results, progress reports, the model kernel.

The kernel turns a :class:`engine.model.POMDP` into the arrays the backups
need once, so that each solver works on the same precomputed views:

* ``T[a]`` as CSR (S, S) for gathering the rows of a sparse belief's support,
* ``Z[a]`` dense (S, O) (observation spaces are small in every benchmark),
* ``R`` (A, S), the discount, ``R.min()``/``R.max()`` for trivial bounds.

All solvers require ``discount < 1``: with discount 1 the value of an infinite
horizon need not exist, and the bounds used here (``R / (1 - discount)``)
would be infinite, so :func:`check_discount` raises :class:`SolverError`.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
import scipy.sparse as sp

from engine.errors import SolverError
from engine.model import POMDP, FloatArray, IntArray
from planners.policy import AlphaVectorPolicy

__all__ = [
    "CALL",
    "CLOCKS",
    "WORK_RATE",
    "Kernel",
    "Progress",
    "ProgressClock",
    "SolveResult",
    "charge_kernel",
    "check_discount",
    "coo_to_csr",
    "csr_entries",
    "csr_kernel",
    "eye_minus",
    "matvec",
    "one_blas_thread_on_work_clock",
]

#: Numerical slack: a new alpha vector or upper-bound point is kept only if it
#: improves the bound by more than this.
IMPROVE_TOL = 1e-10


@dataclass(frozen=True)
class Progress:
    """One progress report: bounds at the initial belief after ``elapsed`` s."""

    elapsed: float
    lower: float
    upper: float
    n_alphas: int
    n_beliefs: int


@dataclass(frozen=True)
class SolveResult:
    """What :func:`planners.solvers.solve` returns.

    ``lower`` is ``policy.value(model.initial)`` (a certified lower bound on
    the optimal value at the initial belief); ``upper`` is a certified upper
    bound at the same belief.  ``converged`` says the target gap was reached.
    ``elapsed`` and the trace's times are seconds of the solve's ``clock``
    (``wall``, ``cpu`` or ``work``, see :class:`ProgressClock`); ``work`` is
    the work units counted (under every clock).
    """

    policy: AlphaVectorPolicy
    lower: float
    upper: float
    elapsed: float
    n_alphas: int
    n_beliefs: int
    converged: bool
    solver: str
    trace: tuple[Progress, ...]
    clock: str = "wall"
    work: float = 0.0

    @property
    def gap(self) -> float:
        return self.upper - self.lower


def check_discount(model: POMDP, solver: str) -> None:
    """Raise :class:`SolverError` for discount 1 (no finite bound exists in general)."""
    if model.discount >= 1.0:
        raise SolverError(
            f"solver `{solver}` needs a discount below 1, model `{model.name}` has discount "
            f"{model.discount:g}",
            details=("with discount 1 the infinite-horizon value may be unbounded, so no "
                     "certified bounds can be computed",),
            hint="set a discount below 1 in the model (e.g. 0.95), or simulate with a "
                 "finite horizon using an online planner",
        )


#: The kinds of clock a solve can run on (see :class:`ProgressClock`).
CLOCKS = ("wall", "cpu", "work")

#: Work units per second of the ``work`` clock.  One unit is meant as about a
#: nanosecond of one core of the reference machine (the 2-core container the
#: benchmarks of docs/benchmarks.md ran on), so that a work-clock budget of
#: ``t`` s does roughly what ``t`` CPU seconds do there; the rate is fixed so
#: that the same model and settings give the same result on every machine.
WORK_RATE = 1e9

_Solve = TypeVar("_Solve", bound=Callable[..., Any])

#: threadpoolctl's controller of the BLAS libraries numpy and scipy loaded,
#: made at the first work-clock solve (when both are loaded).
_BLAS_CONTROLLER: Any = None


def one_blas_thread_on_work_clock(solve: _Solve) -> _Solve:
    """Run a solver's ``solve(model)`` on one BLAS thread when its clock is ``"work"``.

    A multi-threaded BLAS splits a matrix product's sums by its thread
    count, so with OpenBLAS's default (one thread per core) a few final
    alpha vectors differ in their last bit between machines with different
    core counts (zmdp-hallway2: 5 of 1308 by 1e-17, 2 threads against 1), and
    a tie can then go the other way.  The work clock promises the same
    result on every machine, so its solves run single-threaded (on the
    2-core development container, 5-work-second SARSOP solves of
    RockSample (7,8), TagAvoid and zmdp-hallway2 one after another took
    4.90 s wall / 3.89 s CPU with one thread against 4.63 / 7.65 with two,
    24 Dec, under ``/usr/bin/time`` with ``OPENBLAS_NUM_THREADS`` set).  The ``kbsdm`` command
    already starts BLAS with one thread unless ``OPENBLAS_NUM_THREADS`` is
    set; this also covers library callers and a user's own setting.  The
    wall and CPU clocks leave BLAS as the environment set it.
    Processor-specific BLAS kernels can still round differently; this
    removes only the thread count.
    """

    @functools.wraps(solve)
    def wrapped(self: Any, *args: Any, **kwargs: Any) -> Any:
        if getattr(self, "clock", None) != "work":
            return solve(self, *args, **kwargs)
        global _BLAS_CONTROLLER
        if _BLAS_CONTROLLER is None:
            from threadpoolctl import ThreadpoolController

            _BLAS_CONTROLLER = ThreadpoolController()
        with _BLAS_CONTROLLER.limit(limits=1, user_api="blas"):
            return solve(self, *args, **kwargs)

    return wrapped  # type: ignore[return-value]


#: Work units charged per numpy call (its fixed interpreter/dispatch cost);
#: the solvers charge ``CALL * calls + elements`` for each step they take.
CALL = 4_000.0


class ProgressClock:
    """Time, deadline and the ~0.5 s progress callback of one solve.

    ``kind`` says what a second is:

    * ``"wall"`` -- wall-clock seconds (``time.perf_counter``);
    * ``"cpu"`` -- CPU seconds of this process (``time.process_time``), as
      C++ SARSOP's ``--timeout`` counts them: the same work on a loaded machine;
    * ``"work"`` -- a deterministic count of work units that the solvers
      :meth:`charge` for every step they take (array elements touched and
      numpy calls made, see :data:`CALL`), divided by :data:`WORK_RATE`.  No
      decision of a solve reads a real clock then, so the same model and
      settings give the same bounds, alpha vectors and trace on every run
      and under any load.

    The solvers take every scheduling decision (time limit, phase shares,
    whether a pruning still fits) from :attr:`elapsed` and :meth:`now` of
    this object, never from ``time`` directly.  Work is counted under every
    kind (:attr:`work`), so a wall or CPU run shows how work and time compare.
    """

    def __init__(
        self,
        timeout: float | None,
        progress: Callable[[Progress], None] | None,
        interval: float = 0.5,
        kind: str = "wall",
    ) -> None:
        if kind not in CLOCKS:
            raise SolverError(f"unknown solver clock `{kind}`",
                              details=(f"known clocks: {', '.join(CLOCKS)}",))
        self.kind = kind
        self.work = 0.0
        self._read: Callable[[], float] = {
            "wall": time.perf_counter, "cpu": time.process_time, "work": self._work_seconds,
        }[kind]
        self.start = self._read()
        self.timeout = timeout
        self.callback = progress
        self.interval = interval
        self.trace: list[Progress] = []
        self._next = self.start + interval

    def _work_seconds(self) -> float:
        return self.work / WORK_RATE

    def charge(self, units: float) -> None:
        """Count ``units`` of work done (advances the ``work`` clock)."""
        self.work += units

    def now(self) -> float:
        """The clock's current reading in seconds (differences are durations)."""
        return self._read()

    @property
    def elapsed(self) -> float:
        return self._read() - self.start

    def expired(self) -> bool:
        # (elapsed, read without the property's call)
        return self.timeout is not None and self._read() - self.start >= self.timeout

    def due(self) -> bool:
        return self._read() >= self._next

    def report(
        self, lower: float, upper: float, n_alphas: int, n_beliefs: int, final: bool = False
    ) -> None:
        """Record a report; pass it to the callback when one is due (or ``final``)."""
        p = Progress(self.elapsed, float(lower), float(upper), int(n_alphas), int(n_beliefs))
        self.trace.append(p)
        due = final or self.due()
        if self.callback is not None and due:
            self.callback(p)
        if due:
            self._next = self._read() + self.interval


def charge_kernel(clock: ProgressClock, k: Kernel) -> None:
    """Charge the work of building ``k`` (conversions of T and Z) to ``clock``."""
    nnz = sum(t.nnz for t in k.T)
    clock.charge(CALL * 8 * k.A + 20 * nnz + 3 * k.Zs.size)


def _scipy_csr_matvec() -> Callable[..., None] | None:
    """The kernel scipy's ``csr_array @ vector`` runs, or None where unusable.

    It is private to scipy (``scipy.sparse._sparsetools``), so it is taken
    only after it has reproduced ``@`` on a small matrix here; a scipy whose
    layout or signature differs falls back to ``@`` instead of failing.
    """
    try:
        from scipy.sparse._sparsetools import csr_matvec as kernel

        probe = sp.csr_array(np.array([[0.5, 0.0, 2.0], [0.0, -1.0, 0.25]]))
        x = np.array([1.0, 3.0, -2.0])
        out = np.zeros(2)
        kernel(2, 3, probe.indptr, probe.indices, probe.data, x, out)
        if np.array_equal(out, probe @ x):
            return kernel
    except Exception:  # noqa: BLE001 - any failure means: use the public ``@``
        pass
    return None  # pragma: no cover - depends on the installed scipy


_csr_matvec = _scipy_csr_matvec()


def matvec(P: sp.csr_array) -> Callable[[FloatArray], FloatArray]:
    """``x -> P @ x`` for a float64 CSR matrix, without scipy's per-call dispatch.

    The whole-graph phases multiply one small matrix by a vector hundreds of
    times; scipy's ``@`` spends most of a small product checking its
    arguments.  This calls the kernel ``@`` itself calls (same zeroed
    output, same arithmetic, so the same floats) on the arrays taken once.
    """
    if _csr_matvec is None or P.dtype != np.float64 or P.format != "csr":
        return lambda x: P @ x
    M, N = P.shape
    indptr, indices, data = P.indptr, P.indices, P.data

    def mv(x: FloatArray) -> FloatArray:
        if x.dtype != np.float64 or x.shape != (N,):
            return P @ x
        out = np.zeros(M)
        _csr_matvec(M, N, indptr, indices, data, x, out)
        return out

    return mv


def csr_kernel(P: sp.csr_array, x: FloatArray) -> Callable[..., None] | None:
    """The kernel :func:`matvec` calls, where it applies to ``P @ x`` (else None).

    ``kernel(M, N, P.indptr, P.indices, P.data, x, out)`` adds ``P @ x`` to a
    zeroed ``out`` of shape (M,): the same floats as ``@``.  For a loop that
    multiplies the same matrix many times into a buffer of its own.
    """
    if (_csr_matvec is None or P.dtype != np.float64 or P.format != "csr"
            or x.dtype != np.float64 or x.shape != (P.shape[1],)):
        return None
    return _csr_matvec


def coo_to_csr(rows: IntArray, cols: IntArray, data: FloatArray,
               shape: tuple[int, int]) -> sp.csr_array:
    """``sp.csr_array((data, (rows, cols)), shape=shape)`` for positive ``data``.

    scipy places the entries row by row in input order, sorts each row's
    columns (``std::sort``, which on at most 16 entries is an insertion sort,
    so stable) and adds repeated entries in that order.  Here: a stable sort
    on (row, column), then each run of repeats summed left to right
    (``np.add.at`` from 0.0, exact for positive values).  The same arrays,
    without the COO round trip; where a row with repeats has more than 16
    entries (scipy's order of the repeats is then its sort's), or a value is
    not positive, scipy forms it.
    """
    M = shape[0]
    order = np.lexsort((cols, rows))
    r, c, d = rows[order], cols[order], data[order]
    counts = np.bincount(r, minlength=M)
    if c.size > 1:
        dup = (c[1:] == c[:-1]) & (r[1:] == r[:-1])
        if dup.any():
            if int(counts.max()) > 16 or not bool((d > 0).all()):
                return sp.csr_array((data, (rows, cols)), shape=shape)
            first = np.concatenate([[True], ~dup])
            grp = np.cumsum(first) - 1
            summed = np.zeros(int(grp[-1]) + 1)
            np.add.at(summed, grp, d)
            r, c, d = r[first], c[first], summed
            counts = np.bincount(r, minlength=M)
    # (scipy's index type: that of the coordinates given)
    idx = np.promote_types(rows.dtype, cols.dtype)
    indptr = np.zeros(M + 1, dtype=idx)
    np.cumsum(counts, out=indptr[1:])
    return sp.csr_array((d, c.astype(idx, copy=False), indptr), shape=shape)


def _csr(m: object) -> sp.csr_array:
    if isinstance(m, np.ndarray) and m.ndim == 2 and m.dtype == np.float64:
        # what scipy's conversion of a dense array forms: the nonzeros in row-major
        # order (already canonical), without its COO round trip
        # (and its index type: int32 where the entries and columns fit)
        r, c = m.nonzero()
        idx = np.int32 if max(r.size, m.shape[1]) <= np.iinfo(np.int32).max else np.int64
        indptr = np.zeros(m.shape[0] + 1, dtype=idx)
        np.cumsum(np.bincount(r, minlength=m.shape[0]), out=indptr[1:])
        return sp.csr_array((m[r, c], c.astype(idx), indptr), shape=m.shape)
    out = sp.csr_array(m, dtype=np.float64)
    out.sum_duplicates()
    out.sort_indices()
    return out


def _dense(m: object) -> FloatArray:
    return np.asarray(m.toarray()) if sp.issparse(m) else np.asarray(m, dtype=np.float64)  # type: ignore[union-attr]


class Kernel:
    """Precomputed views of one model for backups (see module docstring).

    Parameters
    ----------
    model
        The POMDP; its discount must be below 1.
    """

    def __init__(self, model: POMDP) -> None:
        self.model = model
        self.S, self.A, self.O = model.n_states, model.n_actions, model.n_observations
        self.discount = float(model.discount)
        self.R: FloatArray = np.asarray(model.R, dtype=np.float64)
        self.T: tuple[sp.csr_array, ...] = tuple(_csr(t) for t in model.T)
        self._TT: tuple[sp.csr_array, ...] | None = None
        if self.S * self.O * self.A > 200_000_000:
            raise SolverError(
                f"model `{model.name}` is too large for the offline solvers "
                f"({self.S} states x {self.O} observations x {self.A} actions)",
                hint="use the online planner (POMCP) for models of this size",
            )
        self.Z: tuple[FloatArray, ...] = tuple(_dense(z) for z in model.Z)
        self.initial: FloatArray = np.asarray(model.initial, dtype=np.float64)
        self.r_min = float(self.R.min())
        self.r_max = float(self.R.max())
        self._M: list[list[sp.csr_array]] | None = None
        self._M_stack: sp.csr_array | None = None
        self._T_all: tuple[IntArray, IntArray, FloatArray] | None = None
        self._stacked: list | None = None
        self.Zs: FloatArray = np.stack(self.Z)  # (A, S, O)
        self._sparse_z: bool | None = None
        self._Z_rows: sp.csr_array | None = None
        self._Zc: list[sp.csr_array] | None = None
        self._T_mv: list[Callable[[FloatArray], FloatArray]] | None = None

    @property
    def TT(self) -> tuple[sp.csr_array, ...]:
        """``T[a].T`` as CSR per action (formed on first use: only PBVI's sampling reads it)."""
        if self._TT is None:
            self._TT = tuple(_csr(t.T) for t in self.T)
        return self._TT

    @property
    def v_min(self) -> float:
        """A value no plan can fall below: ``min R / (1 - discount)``."""
        return self.r_min / (1.0 - self.discount)

    @property
    def v_max(self) -> float:
        return self.r_max / (1.0 - self.discount)

    def T_matvec(self, a: int, x: FloatArray) -> FloatArray:
        """``T[a] @ x`` (the same floats, without scipy's per-call dispatch; see :func:`matvec`)."""
        if self._T_mv is None:
            self._T_mv = [matvec(t) for t in self.T]
        return self._T_mv[a](x)

    @property
    def m_formed(self) -> bool:
        """Whether the ``M[a][o]`` arrays were formed already (by :meth:`M` or :meth:`M_stack`).

        Their forming is charged to the work clock once, by whichever caller
        forms them first (see :class:`planners.solvers.backup.Projections`).
        """
        return self._M is not None or self._M_stack is not None

    def M(self, a: int, o: int) -> sp.csr_array:
        """``T[a] @ diag(Z[a][:, o])``: ``tau(b, a, o)`` is proportional to ``b @ M``."""
        if self._M is None:
            self._M = [self._M_of(a) for a in range(self.A)]
        return self._M[a][o]

    def _M_of(self, a: int) -> list[sp.csr_array]:
        """``M[a][o]`` for every ``o``: T[a]'s entries scaled by ``Z[a][s', o]``.

        Built from T[a]'s arrays directly (one product per entry, zero
        products dropped, columns in T's sorted order), which is what
        ``_csr(T[a] @ diags(Z[a][:, o]))`` gives, in a few numpy calls per
        observation instead of scipy's sparse product and conversions.
        """
        t = self.T[a]
        rows = np.repeat(np.arange(self.S), np.diff(t.indptr))
        zt = self.Z[a][t.indices]  # (nnz, O): the factor of every entry, per observation
        out = []
        for o in range(self.O):
            prod = t.data * zt[:, o]
            keep = prod != 0
            indptr = np.zeros(self.S + 1, dtype=t.indptr.dtype)
            np.cumsum(np.bincount(rows[keep], minlength=self.S), out=indptr[1:])
            out.append(sp.csr_array((prod[keep], t.indices[keep], indptr),
                                    shape=(self.S, self.S)))
        return out

    def M_stack(self) -> sp.csr_array:
        """Every ``M[a][o]`` stacked, rows ``(a * O + o) * S + s`` (cached)."""
        if self._M_stack is None:
            # the arrays of every M[a][o] (see _M_of: the same products, zero
            # products dropped, T's column order), formed per action for all
            # observations at once instead of one sparse matrix per (a, o)
            S, O = self.S, self.O
            data, indices, counts = [], [], []
            for a in range(self.A):
                t = self.T[a]
                rows = np.repeat(np.arange(S), np.diff(t.indptr))
                prod = (t.data[:, None] * self.Z[a][t.indices]).T  # (O, nnz): row o is M[a][o]'s
                keep = prod != 0
                data.append(prod[keep])
                indices.append(np.broadcast_to(t.indices, prod.shape)[keep])
                key = (np.arange(O, dtype=np.int64)[:, None] * S + rows[None, :])[keep]
                counts.append(np.bincount(key, minlength=O * S))
            indptr = np.concatenate([[0], np.cumsum(np.concatenate(counts))]).astype(np.int64)
            self._M_stack = sp.csr_array(
                (np.concatenate(data), np.concatenate(indices), indptr),
                shape=(self.A * O * S, S))
        return self._M_stack

    def predict(self, idx: IntArray, val: FloatArray, a: int) -> FloatArray:
        """Dense ``b @ T[a]`` for the sparse belief ``b[idx] = val``."""
        t = self.T[a]
        starts, ends = t.indptr[idx], t.indptr[idx + 1]
        lens = ends - starts
        total = int(lens.sum())
        if total == 0:
            return np.zeros(self.S)
        offs = np.repeat(starts - np.cumsum(lens) + lens, lens) + np.arange(total)
        w = t.data[offs] * np.repeat(val, lens)
        return np.bincount(t.indices[offs], weights=w, minlength=self.S)

    def stacked_M(self, a: int) -> tuple[sp.csr_array, IntArray, IntArray]:
        """All nonzero rows of ``M[a][o]`` over ``o`` stacked: (matrix, o of row, s of row).

        Row r holds ``M[a][o_r][s_r, :]``; rows that are zero for every
        successor are left out (with observable factors most are).
        """
        if self._stacked is None:
            self._stacked = [None] * self.A
        got = self._stacked[a]
        if got is not None:
            return got
        t = self.T[a].tocoo()
        z = sp.csr_array(self.Z[a])
        zlen = np.diff(z.indptr)[t.col]  # observations possible at each entry's successor
        rep = np.repeat(np.arange(t.nnz), zlen)
        starts = z.indptr[t.col]
        zoff = np.repeat(starts - np.cumsum(zlen) + zlen, zlen) + np.arange(int(zlen.sum()))
        o = z.indices[zoff]
        s_ = t.row[rep]
        data = t.data[rep] * z.data[zoff]
        key = o.astype(np.int64) * self.S + s_
        uniq, row = np.unique(key, return_inverse=True)
        m = sp.csr_array((data, (row.ravel(), t.col[rep])), shape=(uniq.size, self.S))
        m.sum_duplicates()
        got = (m, (uniq // self.S).astype(np.int64), (uniq % self.S).astype(np.int64))
        self._stacked[a] = got
        return got

    def _weighted_rows(self, idx: IntArray, val: FloatArray) -> tuple[IntArray, FloatArray]:
        """The nonzeros of the rows ``idx`` of [T[0] | ... | T[A-1]], weighted by ``val``.

        Columns index ``a * S + s'``; summing the weights per column gives
        ``b @ T[a]`` for every action.
        """
        if self._T_all is None:
            self._T_all = self._hstack_T()
        indptr, indices, data = self._T_all
        starts, ends = indptr[idx], indptr[idx + 1]
        lens = ends - starts
        total = int(lens.sum())
        offs = np.repeat(starts - np.cumsum(lens) + lens, lens) + np.arange(total)
        return indices[offs], data[offs] * np.repeat(val, lens)

    def _hstack_T(self) -> tuple[IntArray, IntArray, FloatArray]:
        """(indptr, indices, data) of ``_csr(sp.hstack(self.T, format="csr"))``.

        Every ``T[a]`` is canonical (sorted, no repeats), so row ``s`` of the
        stack is row ``s`` of ``T[0]``, then of ``T[1]`` (columns shifted by
        ``S``), and so on: already canonical.  Formed from T's arrays by a
        stable sort on (row, action), without scipy's stacking and checks (the
        same entries in the same order; the indices as int64).
        """
        S = self.S
        lens = [np.diff(t.indptr) for t in self.T]
        rows = np.concatenate([np.repeat(np.arange(S), ln) for ln in lens])
        acts = np.concatenate([np.full(t.nnz, a, dtype=np.int64) for a, t in enumerate(self.T)])
        order = np.argsort(rows * self.A + acts, kind="stable")
        indices = np.concatenate([t.indices.astype(np.int64) + a * S
                                  for a, t in enumerate(self.T)])[order]
        data = np.concatenate([t.data for t in self.T])[order]
        indptr = np.zeros(S + 1, dtype=np.int64)
        np.cumsum(np.bincount(rows, minlength=S), out=indptr[1:])
        return indptr, indices, data

    def predict_all(self, idx: IntArray, val: FloatArray) -> FloatArray:
        """Dense ``b @ T[a]`` for every action at once, shape (A, S)."""
        cols, w = self._weighted_rows(idx, val)
        out = np.bincount(cols, weights=w, minlength=self.A * self.S)
        return out.reshape(self.A, self.S)

    def predict_support(self, idx: IntArray, val: FloatArray) -> tuple[IntArray, FloatArray]:
        """``b @ T[a]`` for every action on its support only: (support, (A, len(support))).

        The same numbers as :meth:`predict_all` restricted to the states some
        action can reach, without building a dense (A, S) array.
        """
        cols, w = self._weighted_rows(idx, val)
        act, st = np.divmod(cols, self.S)
        if self.S <= 64 * st.size + 4096:
            # np.unique's sort, by a mark per state instead (the same sorted
            # support and positions; the sort dominates on small supports)
            seen = np.zeros(self.S, dtype=bool)
            seen[st] = True
            support = seen.nonzero()[0]
            where = np.empty(self.S, dtype=np.int64)
            where[support] = np.arange(support.size)
            inv = where[st]
        else:
            support, inv = np.unique(st, return_inverse=True)
        m = support.size
        pred = np.bincount(act * m + inv.ravel(), weights=w, minlength=self.A * m)
        return support.astype(np.int64), pred.reshape(self.A, m)

    def joint(self, support: IntArray, pred: FloatArray) -> tuple[FloatArray, IntArray, int]:
        """Unnormalised successors ``J[s', c] = pred[a, s'] * Z[a][s', o]`` of one belief.

        ``pred`` is ``b @ T[a]`` on ``support`` (see :meth:`predict_support`);
        the columns are the pairs ``c = a * O + o`` with a nonzero entry, in
        ascending order (returned as the second value); the third is the
        number of ``Z`` entries touched (for the work clock).  With sparse
        observation functions (observations that copy observable factors have
        |O| in the hundreds, a handful possible per state) only the nonzeros
        of ``Z`` on the support are touched; the numbers are those of the
        dense product.
        """
        A, O = self.A, self.O
        m = support.size
        if not self.sparse_z:
            J = (pred.T[:, :, None] * self.Zs[:, support, :].transpose(1, 0, 2)).reshape(m, A * O)
            nzc = (J.sum(axis=0) > 0).nonzero()[0]
            return np.ascontiguousarray(J[:, nzc]), nzc, 0
        z = self.Z_rows
        starts, ends = z.indptr[support], z.indptr[support + 1]
        lens = ends - starts
        total = int(lens.sum())
        offs = np.repeat(starts - np.cumsum(lens) + lens, lens) + np.arange(total)
        cols = z.indices[offs]
        row = np.repeat(np.arange(m), lens)
        w = z.data[offs] * pred[cols // O, row]
        pos = (w > 0).nonzero()[0]
        nzc, inv = np.unique(cols[pos], return_inverse=True)
        J = np.zeros((m, nzc.size))
        J[row[pos], inv.ravel()] = w[pos]
        return J, nzc.astype(np.int64), total

    def weighted_obs(self, a: int, states: IntArray, w: FloatArray
                     ) -> tuple[IntArray, IntArray, FloatArray]:
        """The positive entries of ``w[:, None] * Z[a][states]`` as (row, o, value).

        Row-major order, as ``np.nonzero`` of the dense product gives them,
        but touching only the nonzeros of ``Z[a]``.
        """
        if self._Zc is None:
            self._Zc = [_csr(z) for z in self.Z]
        z = self._Zc[a]
        starts, ends = z.indptr[states], z.indptr[states + 1]
        lens = ends - starts
        total = int(lens.sum())
        offs = np.repeat(starts - np.cumsum(lens) + lens, lens) + np.arange(total)
        row = np.repeat(np.arange(states.size), lens)
        val = w[row] * z.data[offs]
        pos = (val > 0).nonzero()[0]
        return row[pos], z.indices[offs[pos]].astype(np.int64), val[pos]

    @property
    def sparse_z(self) -> bool:
        """Whether :meth:`joint` walks the nonzeros of ``Z`` (under a quarter dense, |O| > 8)."""
        if self._sparse_z is None:
            nnz = int(np.count_nonzero(self.Zs))
            self._sparse_z = self.O > 8 and nnz < 0.25 * self.Zs.size
        return self._sparse_z

    @property
    def Z_rows(self) -> sp.csr_array:
        """``Z`` as one CSR matrix (S, A * O): row ``s'``, column ``a * O + o``."""
        if self._Z_rows is None:
            self._Z_rows = _csr(self.Zs.transpose(1, 0, 2).reshape(self.S, self.A * self.O))
        return self._Z_rows

    def policy(self, alphas: FloatArray, actions: IntArray) -> AlphaVectorPolicy:
        return AlphaVectorPolicy.for_model(self.model, alphas, actions)


def eye_minus(g: float, rows: IntArray, cols: IntArray, x: FloatArray, n: int) -> sp.csc_array:
    """``(sp.identity(n, format="csc") - g * X).tocsc()`` for the (n, n) matrix X with entries
    ``X[rows, cols] = x`` (no (row, col) repeated).

    The same CSC arrays scipy's subtraction forms: off the diagonal ``0 - g x``,
    on it ``1 - g x`` (or 1), zero results dropped, rows ascending within each
    column (so a sparse LU of it gives the same floats), without scipy's
    conversions and checks, which dominate the exact solves on small models.
    """
    v = x * g
    diag = rows == cols
    d = np.ones(n)
    d[rows[diag]] = 1.0 - v[diag]
    off = ~diag
    r_all = np.concatenate([rows[off], np.arange(n)])
    c_all = np.concatenate([cols[off], np.arange(n)])
    v_all = np.concatenate([0.0 - v[off], d])
    keep = v_all != 0
    if not keep.all():
        r_all, c_all, v_all = r_all[keep], c_all[keep], v_all[keep]
    order = np.lexsort((r_all, c_all))
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(c_all, minlength=n), out=indptr[1:])
    return sp.csc_array((v_all[order], r_all[order], indptr), shape=(n, n))


def csr_entries(m: sp.csr_array) -> tuple[IntArray, IntArray, FloatArray]:
    """(rows, cols, values) of the stored entries of a CSR matrix, in storage order."""
    return (np.repeat(np.arange(m.shape[0]), np.diff(m.indptr)), m.indices, m.data)


def sparse_belief(p: FloatArray) -> tuple[IntArray, FloatArray]:
    """(support indices, probabilities) of a dense belief."""
    idx = np.flatnonzero(p > 0)
    return idx.astype(np.int64), np.asarray(p[idx], dtype=np.float64)


#: Floats of alpha vectors a :class:`VectorArchive` may hold (400 MB).
ARCHIVE_FLOATS = 50_000_000

#: Element comparisons :meth:`VectorArchive.vectors` may make to drop dominated
#: vectors, and per chunk of them (a boolean array of that many elements).
PRUNE_TESTS = 300_000_000
PRUNE_CHUNK = 4_000_000

#: The most kept vectors (the newest) an older vector is compared with.
DOMINATORS = 4096


class VectorArchive:
    """Every alpha vector a point-based solver has produced, without repeats.

    PBVI and Perseus back up the *previous* set, so the vectors of the final
    set continue with vectors that may have been dropped since.  The union of
    all sets is closed under continuations, which is what makes the greedy
    policy earn the lower bound (alpha . b <= H_a(b) at every belief).
    Repeats are removed when the policy is built.
    """

    def __init__(self, gamma: FloatArray, actions: IntArray) -> None:
        self._g: list[FloatArray] = [np.asarray(gamma, dtype=np.float64)]
        self._a: list[IntArray] = [np.asarray(actions, dtype=np.int64)]
        self.floats = self._g[0].size

    def add(self, gamma: FloatArray, actions: IntArray) -> None:
        """Keep ``gamma`` too (nothing is stored when it repeats the last set added)."""
        g, a = np.asarray(gamma, dtype=np.float64), np.asarray(actions, dtype=np.int64)
        if np.array_equal(g, self._g[-1]) and np.array_equal(a, self._a[-1]):
            return
        self._g.append(g)
        self._a.append(a)
        self.floats += g.size

    def full(self) -> bool:
        """Whether the archive holds :data:`ARCHIVE_FLOATS` or more (the solver then stops).

        Every set must be kept for the policy to earn its bound, so a long
        run on a large model ends here rather than run out of memory.
        """
        return self.floats >= ARCHIVE_FLOATS

    def vectors(self, budget: float = PRUNE_TESTS) -> tuple[FloatArray, IntArray]:
        """(alphas, actions) of the union, without repeats and without dominated old vectors.

        The last set is kept whole.  Going back set by set, a vector that a
        vector already kept (of a later set) is pointwise at least as large
        as is dropped: a vector continuing with it is still at most its
        backup with the larger one in its place (``T`` and ``Z`` are
        non-negative), so the greedy policy still earns the bound, and the
        max at every belief is unchanged.  Each is compared with at most the
        :data:`DOMINATORS` newest kept vectors, and at most ``budget``
        element comparisons are made in all (a long run's archive is mostly
        the same values converging set after set: most of it goes).
        """
        kept_g, kept_a = [self._g[-1]], [self._a[-1]]
        dom = self._g[-1][-DOMINATORS:]
        left = float(budget)
        for g_old, a_old in zip(reversed(self._g[:-1]), reversed(self._a[:-1])):
            if g_old.shape[0] == 0:
                continue
            if dom.shape[0] and left > 0:
                per = dom.shape[0] * dom.shape[1]
                n_test = min(g_old.shape[0], int(left // per))
                left -= n_test * per
                step = max(1, int(PRUNE_CHUNK // per))
                drop = np.zeros(g_old.shape[0], dtype=bool)
                for c0 in range(0, n_test, step):
                    c1 = min(n_test, c0 + step)
                    drop[c0:c1] = (dom[None, :, :] >= g_old[c0:c1, None, :]).all(axis=2).any(axis=1)
                g_old, a_old = g_old[~drop], a_old[~drop]
            if g_old.shape[0]:
                kept_g.append(g_old)
                kept_a.append(a_old)
                dom = np.vstack([dom, g_old])[-DOMINATORS:]
        g = np.vstack(kept_g[::-1])
        a = np.concatenate(kept_a[::-1])
        # exact repeats only: merging near-equal vectors could lower the bound
        # at some belief (by rounding), below a value already reported
        key = np.hstack([g, a[:, None].astype(np.float64)])
        _, keep = np.unique(key, axis=0, return_index=True)
        keep.sort()
        return g[keep], a[keep]
