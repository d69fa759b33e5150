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

import contextlib
import functools
import time
from collections.abc import Callable, Iterator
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
    "check_model",
    "check_settings",
    "coo_to_csr",
    "csr_entries",
    "csr_kernel",
    "eye_minus",
    "matvec",
    "one_blas_thread_off_wall_clock",
    "stop_on_interrupt",
    "stop_requested",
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
    the work units counted (under every clock).  ``stopped`` says in words
    why the solve ended (e.g. ``"time limit"``, ``"target gap reached"``,
    ``"converged on a closed belief set"``); empty when the solver does not
    say.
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
    stopped: str = ""

    def __post_init__(self) -> None:
        # the policy records the solver that made it (what tells a policy file's
        # reader whether its value is a certified lower bound)
        if isinstance(self.policy, AlphaVectorPolicy) and not self.policy.solver and self.solver:
            object.__setattr__(self, "policy", self.policy.with_solver(self.solver))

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


#: The largest ``max|R| / (1 - discount)`` a solver takes: the bounds' rounding
#: slack is about 1e-12 of the largest value, so past 1e9 it exceeds the
#: default target gap of 1e-3 and certified bounds can cross (Tiger with
#: rewards of -2e13 gave an upper bound 0.01 below the lower, "converged";
#: with -1e25 the upper bound was meaningless).
MAX_VALUE_SCALE = 1e9


def check_model(model: POMDP, solver: str) -> None:
    """Raise :class:`SolverError` for a model no certified bounds can be computed on:
    discount 1 (:func:`check_discount`) or values too large for double precision."""
    check_discount(model, solver)
    r = float(np.abs(model.R).max()) if model.R.size else 0.0
    if not np.isfinite(r):
        raise SolverError(f"model `{model.name}` has a reward that is not finite")
    scale = r / (1.0 - model.discount)
    if scale > MAX_VALUE_SCALE:
        raise SolverError(
            f"solver `{solver}`: model `{model.name}` has rewards up to {r:.3g} in size, "
            f"values up to {scale:.3g} at discount {model.discount:g}",
            details=(f"past {MAX_VALUE_SCALE:.0e} the bounds' rounding slack (about 1e-12 of "
                     "the values) exceeds the target gap of 1e-3",),
            hint="rescale the rewards (divide them all by a power of 10: the policy "
                 "does not change, the values scale with them)",
        )


#: The kinds of clock a solve can run on (see :class:`ProgressClock`).
CLOCKS = ("wall", "cpu", "work")

#: The bounds are certified to their rounding only, about 1e-12 of the
#: values' size ``max|R| / (1 - discount)``: a target gap below that can never
#: be reached (SARSOP left 1.35e-9 on Tiger, whose values are up to 2000 in
#: size, with its belief graph solved exactly), so a gap of about 1e-9 times
#: the value scale is the smallest useful one.
GAP_FLOOR = 1e-12


def _is_int(x: Any) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))


def _is_real(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(
        x, (bool, np.bool_))


def check_settings(cfg: Any) -> None:
    """Raise :class:`SolverError` for a setting of a solver outside its range.

    ``cfg`` is a solver's settings dataclass; every field it has among
    ``timeout`` (None or a finite number > 0), ``gap`` (a finite number > 0),
    ``seed`` (None or a whole number >= 0), ``clock`` (one of
    :data:`CLOCKS`), ``n_iterations`` and ``n_beliefs`` (None or a whole
    number >= 1), ``sweeps`` (a whole number >= 1) and ``tol`` (a finite
    number >= 0) is checked, and the message names the setting and its
    allowed range (before, ``gap=nan`` ran to the end and returned blind
    bounds, ``sweeps=0`` raised ZeroDivisionError, ``seed=-1`` numpy's
    ValueError, ``n_beliefs=-3`` and ``timeout=-1`` were taken).
    """
    name = getattr(cfg, "name", None) or type(cfg).__name__.lower()
    fields = getattr(cfg, "__dataclass_fields__", {})

    def bad(setting: str, allowed: str, hint: str | None = None) -> SolverError:
        return SolverError(
            f"solver `{name}`: setting `{setting}` must be {allowed}, got "
            f"{getattr(cfg, setting)!r}", hint=hint)

    def number(setting: str, allowed: str, ok: Callable[[float], bool],
               none: bool = False, hint: str | None = None) -> None:
        if setting not in fields:
            return
        v = getattr(cfg, setting)
        if v is None and none:
            return
        if not _is_real(v) or not np.isfinite(float(v)) or not ok(float(v)):
            raise bad(setting, allowed, hint)

    def whole(setting: str, low: int, none: bool) -> None:
        if setting not in fields:
            return
        v = getattr(cfg, setting)
        if v is None and none:
            return
        if not _is_int(v) or int(v) < low:
            raise bad(setting, f"{'None or ' if none else ''}a whole number of at least {low}")

    number("timeout", "None or a finite number of seconds greater than 0",
           lambda v: v > 0, none=True)
    number("gap", "a finite number greater than 0", lambda v: v > 0,
           hint=f"the bounds are certified to their rounding, about {GAP_FLOOR:g} of the "
           "values' size max|R|/(1-discount): a gap below about 1e-9 times that is never "
           "reached")
    whole("seed", 0, none=True)
    # (None where the solver's default is None: PBVI's n_beliefs, not Perseus's)
    for setting in ("n_iterations", "n_beliefs"):
        if setting in fields:
            whole(setting, 1, none=fields[setting].default is None)
    whole("sweeps", 1, none=False)
    number("tol", "a finite number of at least 0", lambda v: v >= 0)
    if "clock" in fields and getattr(cfg, "clock") not in CLOCKS:
        raise SolverError(f"solver `{name}`: unknown clock `{getattr(cfg, 'clock')}`",
                          details=(f"known clocks: {', '.join(CLOCKS)}",))

#: Work units per second of the ``work`` clock.  One unit is meant as about a
#: nanosecond of one core of the reference machine (the 2-core container the
#: benchmarks of docs/benchmarks.md ran on), so that a work-clock budget of
#: ``t`` s does roughly what ``t`` CPU seconds do there; the rate is fixed so
#: that the same model and settings give the same result on every machine.
WORK_RATE = 1e9

_Solve = TypeVar("_Solve", bound=Callable[..., Any])

#: threadpoolctl's controller of the BLAS libraries numpy and scipy loaded,
#: made at the first work- or CPU-clock solve (when both are loaded).
_BLAS_CONTROLLER: Any = None


def one_blas_thread_off_wall_clock(solve: _Solve) -> _Solve:
    """Run a solver's ``solve(model)`` on one BLAS thread unless its clock is ``"wall"``.

    Work clock: a multi-threaded BLAS splits a matrix product's sums by its
    thread count, so with OpenBLAS's default (one thread per core) a few
    final alpha vectors differ in their last bit between machines with
    different core counts (zmdp-hallway2: 5 of 1308 by 1e-17, 2 threads
    against 1), and a tie can then go the other way.  The work clock
    promises the same result on every machine, so its solves run
    single-threaded.

    CPU clock: its budget is this process's CPU seconds, and OpenBLAS's
    extra threads spin between the solvers' small products, so they spend
    the budget without doing the solver's work.  On the 2-core development
    container (25 Dec, 3 CPU-second SARSOP solves, two each): with two
    threads the solves did 0.2-0.6x the work units of one thread and ended
    with worse bounds (TagAvoid lower -6.48 / -6.51 against -6.18 / -6.13,
    zmdp-hallway2 0.198 / 0.216 against 0.241 / 0.247), and RockSample (4,4)
    closed at 0.85 CPU s against 0.42 (the same wall time, about 0.45 s).
    (Earlier, 24 Dec: 5-work-second solves of RockSample (7,8), TagAvoid and
    zmdp-hallway2 one after another took 4.90 s wall / 3.89 s CPU with one
    thread against 4.63 / 7.65 with two.)

    The ``kbsdm`` command already starts BLAS with one thread unless
    ``OPENBLAS_NUM_THREADS`` is set; this also covers library callers and a
    user's own setting.  The wall clock leaves BLAS as the environment set
    it (more threads may pay on large models when wall time is what
    counts).  Processor-specific BLAS kernels can still round differently;
    this removes only the thread count.
    """

    @functools.wraps(solve)
    def wrapped(self: Any, *args: Any, **kwargs: Any) -> Any:
        if getattr(self, "clock", None) == "wall":
            return solve(self, *args, **kwargs)
        global _BLAS_CONTROLLER
        if _BLAS_CONTROLLER is None:
            from threadpoolctl import ThreadpoolController

            _BLAS_CONTROLLER = ThreadpoolController()
        with _BLAS_CONTROLLER.limit(limits=1, user_api="blas"):
            return solve(self, *args, **kwargs)

    return wrapped  # type: ignore[return-value]


#: Set while a stop has been asked for (:func:`stop_on_interrupt`): every
#: running solve's :meth:`ProgressClock.expired` is then true, so it ends as at
#: its time limit, with certified bounds and a policy.
_STOP = [False]


def stop_requested() -> bool:
    """Whether a stop of the running solves has been asked for (a first Ctrl-C)."""
    return _STOP[0]


@contextlib.contextmanager
def stop_on_interrupt(notice: Callable[[], None] | None = None) -> Iterator[None]:
    """While active, a first Ctrl-C (SIGINT) ends the running solves as at their time limit.

    Where SIGINT is ignored (a job started in the background) or handled
    outside Python, nothing is installed.  An anytime solver's work so far is worth keeping: the solve returns its
    bounds and policy (``stopped`` says "interrupted"), as ``pomdpsol`` does
    on SIGINT.  A second Ctrl-C raises :class:`KeyboardInterrupt` at once
    (a phase that does not check the clock, such as the initial bounds, ends
    only then).  ``notice`` is called at the first one (e.g. to print that
    the solve is stopping).  Outside the main thread, where no signal handler
    can be installed, this does nothing.  Contexts nest: a stop asked inside
    an inner one stands until the outermost ends.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    current = signal.getsignal(signal.SIGINT)
    if current is signal.SIG_IGN or current is None:
        # (a job started in the background ignores Ctrl-C on purpose, and a
        # handler not installed from Python cannot be restored: leave it)
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        if _STOP[0]:
            raise KeyboardInterrupt
        _STOP[0] = True
        if notice is not None:
            notice()

    handler._kbsdm_stop = True  # type: ignore[attr-defined]
    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        # the flag is cleared only by the outermost context, the one whose
        # previous handler is not one of these: a stop asked inside a nested
        # one still stops the outer solves (a counter could be left raised by
        # a second Ctrl-C landing inside this `finally`)
        if not getattr(previous, "_kbsdm_stop", False):
            _STOP[0] = False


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
        # (elapsed, read without the property's call; or a stop asked for)
        return _STOP[0] or (self.timeout is not None and self._read() - self.start >= self.timeout)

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
        # (the ndarray methods np.repeat / np.cumsum call; the total is the
        # cumulative sum's last entry: the same integers)
        cum = lens.cumsum()
        total = int(cum[-1]) if cum.size else 0
        offs = (starts - cum + lens).repeat(lens) + np.arange(total)
        return indices[offs], data[offs] * val.repeat(lens)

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
        if support.dtype != np.int64:
            support = support.astype(np.int64)
        return support, pred.reshape(self.A, m)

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
            # (J.sum(axis=0)'s reduction itself)
            nzc = (np.add.reduce(J, axis=0) > 0).nonzero()[0]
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


#: Floats of alpha vectors, plus their continuation ids, a :class:`VectorArchive`
#: may hold (400 MB): past it the solver stops.
ARCHIVE_FLOATS = 50_000_000

#: Element comparisons :meth:`VectorArchive.vectors` may make to drop dominated
#: vectors, and per chunk of them (a boolean array of that many elements).
PRUNE_TESTS = 300_000_000
PRUNE_CHUNK = 4_000_000

#: Element comparisons :meth:`VectorArchive.add` may make to replace the
#: continuations that left the set by vectors of the new set dominating them.
ADD_TESTS = 30_000_000

#: The most vectors (the last of the newest set) a stored vector is compared with.
DOMINATORS = 4096

#: Coordinates (evenly spaced) and the sum a pair is compared on before all of
#: them, and the full comparisons per candidate (:func:`dominators`).
PROBES = 8
ROUNDS = 3


@functools.lru_cache(maxsize=64)
def _probe_columns(S: int, probes: int) -> IntArray:
    """The :data:`PROBES` evenly spaced coordinates of :func:`dominators` (read-only)."""
    cols = np.unique(np.linspace(0, S - 1, min(probes, S)).astype(np.int64))
    cols.flags.writeable = False
    return cols


def dominators(cand: FloatArray, dom: FloatArray, budget: float
               ) -> tuple[IntArray, float, int]:
    """Per row of ``cand``, the index of a row of ``dom`` >= it everywhere, or -1.

    A pair is compared in full only when the ``dom`` row is at least as large
    on :data:`PROBES` coordinates and in its sum (which a pointwise larger
    vector's floating sum also is), and each candidate gets at most
    :data:`ROUNDS` full comparisons.  Candidates past ``budget`` element
    comparisons are not tested (-1).  Returns the indices, the comparisons
    made and the numpy calls made (for a work meter).
    """
    nc, nd = cand.shape[0], dom.shape[0]
    out = np.full(nc, -1, dtype=np.int64)
    if nc == 0 or nd == 0 or budget <= 0:
        return out, 0.0, 0
    S = cand.shape[1]
    cols = _probe_columns(S, PROBES)
    dp = np.column_stack([dom[:, cols], dom.sum(axis=1)])  # (nd, P + 1)
    cp = np.column_stack([cand[:, cols], cand.sum(axis=1)])
    per = nd * dp.shape[1] + ROUNDS * S  # comparisons per candidate at most
    n_test = min(nc, int(budget // per))
    step = max(1, int(PRUNE_CHUNK // (nd * dp.shape[1])))
    used, calls = 2.0 * (nc + nd) * S, 6
    for c0 in range(0, n_test, step):
        c1 = min(n_test, c0 + step)
        maybe = (dp[None, :, :] >= cp[c0:c1, None, :]).all(axis=2)  # (c, nd)
        used += (c1 - c0) * nd * dp.shape[1]
        calls += 2
        for _ in range(ROUNDS):
            rows = np.flatnonzero(maybe.any(axis=1) & (out[c0:c1] < 0))
            if rows.size == 0:
                break
            j = maybe[rows].argmax(axis=1)
            ok = (dom[j] >= cand[c0 + rows]).all(axis=1)
            out[c0 + rows[ok]] = j[ok]
            maybe[rows, j] = False
            used += rows.size * S
            calls += 8
    return out, used, calls


#: Kid links up to which :func:`_reachable` walks the graph in Python (a
#: scipy graph and its breadth-first search cost more below that).
SMALL_GRAPH = 2048

#: Stored blocks past which :class:`VectorArchive` joins them into one (each
#: collection and row look-up loops over the blocks).
MAX_BLOCKS = 32


def _reachable(ids: IntArray, ptr: IntArray, kids: IntArray, roots: IntArray) -> np.ndarray:
    """Mask of the rows of ``ids`` reachable from the ids ``roots`` through the kid lists.

    Row ``i``'s kids are ``kids[ptr[i]:ptr[i + 1]]`` (ids, every one stored).
    """
    n = ids.size
    if kids.size <= SMALL_GRAPH:  # the same mask, without the graph's fixed cost
        rows = np.searchsorted(ids, kids).tolist()
        bounds = ptr.tolist()
        stack = np.unique(np.searchsorted(ids, roots)).tolist()
        mark = bytearray(n)
        for i in stack:
            mark[i] = 1
        while stack:  # depth-first: the order does not change the mask
            i = stack.pop()
            for k in rows[bounds[i]:bounds[i + 1]]:
                if not mark[k]:
                    mark[k] = 1
                    stack.append(k)
        return np.frombuffer(mark, dtype=np.uint8).astype(bool)
    from scipy.sparse.csgraph import breadth_first_order

    start = np.unique(np.searchsorted(ids, roots))
    indices = np.concatenate([np.searchsorted(ids, kids), start])
    indptr = np.concatenate([ptr, [ptr[-1] + start.size]])
    graph = sp.csr_array((np.ones(indices.size), indices, indptr), shape=(n + 1, n + 1))
    order = breadth_first_order(graph, n, directed=True, return_predecessors=False)
    keep = np.zeros(n + 1, dtype=bool)
    keep[order] = True
    return keep[:n]


class VectorArchive:
    """The alpha vectors a point-based solver's policy needs: the newest set and its continuations.

    PBVI and Perseus back up the *previous* set, so a vector of the newest
    set continues, after each observation, with a vector of the set before
    (its *kids*), which may have been dropped since, and so on back.  The
    greedy policy earns the lower bound (alpha . b <= H_a(b) at every belief)
    only on a set closed under continuations, so each vector is stored with
    an id and the ids of its kids (without repeats), and after each
    :meth:`add` every stored vector the newest set does not reach through
    kids is dropped.  What is stored is that closure, not every set ever
    made: old vectors stay only as links of chains.

    A continuation may also be replaced by a stored vector that is pointwise
    at least as large (``T`` and ``Z`` are non-negative, so the vector is
    then at most its backup with the larger one in its place, and the bound
    still holds): each :meth:`add` compares the vectors that left the set,
    and are still continued with, with the new set (at most
    :data:`ADD_TESTS` element comparisons), and :meth:`vectors` compares
    every stored vector with it once more.

    A vector repeated unchanged from the previous set keeps its id and kids.
    The first set continues with itself (the blind-policy vectors: row ``a``
    is at most ``R_a + g T_a`` of itself).  ``meter`` is called with the work
    units of the collection and the comparisons (see :class:`ProgressClock`).
    """

    def __init__(self, gamma: FloatArray, actions: IntArray,
                 meter: Callable[[float], None] | None = None) -> None:
        g = np.asarray(gamma, dtype=np.float64)
        n = g.shape[0]
        self._meter = meter
        self._blocks: list[FloatArray] = [g] if n else []  # rows of the stored ids, in order
        self._ids = np.arange(n, dtype=np.int64)  # ascending
        self._acts = np.asarray(actions, dtype=np.int64).copy()
        self._ptr = np.arange(n + 1, dtype=np.int64)  # row i's kids: _kids[_ptr[i]:_ptr[i + 1]]
        self._kids = np.arange(n, dtype=np.int64)
        self._next = n
        self._cur = self._ids.copy()  # the newest set's ids, row by row
        self._cur_g, self._cur_a = g, self._acts.copy()
        #: floats of every set added (what an archive of all sets would hold)
        self.added = g.size
        #: the most floats (vectors and kid ids) left stored by an add (before
        #: its collection the new vectors are held beside the old closure)
        self.peak = self.floats + self.ints

    @property
    def floats(self) -> int:
        """Floats of the stored vectors."""
        return int(self._ids.size * (self._cur_g.shape[1] if self._cur_g.ndim == 2 else 0))

    @property
    def ints(self) -> int:
        """Kid ids stored (8 bytes each, like a float)."""
        return int(self._kids.size)

    def links(self) -> tuple[IntArray, IntArray, IntArray]:
        """(ids, ptr, kids) of the stored vectors: row ``i``'s kids are ``kids[ptr[i]:ptr[i + 1]]``."""
        return self._ids.copy(), self._ptr.copy(), self._kids.copy()

    @property
    def newest(self) -> IntArray:
        """Ids of the newest set's rows."""
        return self._cur.copy()

    def add(self, gamma: FloatArray, actions: IntArray, kids: IntArray | None = None,
            origin: IntArray | None = None) -> None:
        """Make ``gamma`` the newest set, then drop what it no longer reaches.

        ``origin[i]`` is the row of the previous set (the last added) that row
        ``i`` repeats unchanged, or -1 for a new vector; ``kids[i, o]`` is the
        row of the previous set a new vector ``i`` continues with after
        observation ``o`` (rows of repeated vectors are ignored).  ``kids``
        None: every new vector may continue with every vector of the previous
        set; ``origin`` None: every vector is new.
        """
        g, a = np.asarray(gamma, dtype=np.float64), np.asarray(actions, dtype=np.int64)
        n = g.shape[0]
        self.added += g.size
        prev = self._cur
        org = np.full(n, -1, dtype=np.int64) if origin is None else np.asarray(origin, np.int64)
        new = org < 0
        ids = np.empty(n, dtype=np.int64)
        ids[~new] = prev[org[~new]]
        m = int(new.sum())
        ids[new] = self._next + np.arange(m)
        self._next += m
        units, calls = 0.0, 12
        if m:
            if kids is None:
                kid_ids = np.tile(np.unique(prev), (m, 1))
            else:
                kid_ids = np.sort(prev[np.asarray(kids, dtype=np.int64)[new]], axis=1)
            first = np.ones(kid_ids.shape, dtype=bool)
            first[:, 1:] = kid_ids[:, 1:] != kid_ids[:, :-1]
            self._blocks.append(g[new])
            self._ids = np.concatenate([self._ids, ids[new]])
            self._acts = np.concatenate([self._acts, a[new]])
            self._ptr = np.concatenate([self._ptr, self._ptr[-1] + np.cumsum(first.sum(axis=1))])
            self._kids = np.concatenate([self._kids, kid_ids[first]])
            units += 6 * kid_ids.size + 2 * g[new].size
        self._cur, self._cur_g, self._cur_a = ids, g, a
        self._collect()
        # the vectors that left the set and are still continued with: replaced
        # by a vector of the new set that dominates them, where one does
        # (sorted, unique: np.setdiff1d then np.isin, in fewer numpy calls)
        gone = np.fromiter(sorted(set(prev.tolist()).difference(ids.tolist())), dtype=np.int64)
        rows = np.searchsorted(self._ids, gone)
        held = rows < self._ids.size
        held[held] = self._ids[rows[held]] == gone[held]
        gone, rows = gone[held], rows[held]
        if gone.size and ADD_TESTS > 0:
            dom = g[-DOMINATORS:]
            j, used, c = dominators(self._rows(rows), dom, ADD_TESTS)
            units += used
            calls += c
            if (j >= 0).any():
                self._kids = _rewire(self._kids, gone, ids[-DOMINATORS:], j)
                self._collect()
        self.peak = max(self.peak, self.floats + self.ints)
        if self._meter is not None:
            self._meter(CALL * calls + units + 8 * (self._ids.size + self._kids.size))

    def _rows(self, rows: IntArray) -> FloatArray:
        """The stored vectors at ``rows`` (ascending)."""
        sizes = np.array([b.shape[0] for b in self._blocks], dtype=np.int64)
        ends = np.cumsum(sizes)
        which = np.searchsorted(ends, rows, side="right")
        out = np.empty((rows.size, self._cur_g.shape[1]))
        for bi in np.unique(which):
            sel = which == bi
            out[sel] = self._blocks[bi][rows[sel] - (ends[bi] - sizes[bi])]
        return out

    def _collect(self) -> None:
        """Drop every stored vector the newest set does not reach."""
        keep = _reachable(self._ids, self._ptr, self._kids, self._cur)
        if keep.all():
            return
        sizes = [b.shape[0] for b in self._blocks]
        blocks, r0 = [], 0
        for b, size in zip(self._blocks, sizes):
            k = keep[r0 : r0 + size]
            r0 += size
            if k.all():
                blocks.append(b)
            elif k.any():
                blocks.append(b[k])
        if len(blocks) > MAX_BLOCKS:  # the same rows, in the same order
            blocks = [np.vstack(blocks)]
        lens = np.diff(self._ptr)
        self._kids = self._kids[np.repeat(keep, lens)]
        self._ptr = np.concatenate([[0], np.cumsum(lens[keep])]).astype(np.int64)
        self._blocks, self._ids, self._acts = blocks, self._ids[keep], self._acts[keep]

    def full(self) -> bool:
        """Whether the stored vectors and kid ids reach :data:`ARCHIVE_FLOATS` (the solver then stops).

        Only the closure of the newest set is stored, which in practice stays
        far below the sum of all sets; should the closure itself grow past the
        budget, the run ends here rather than run out of memory.
        """
        return self.floats + self.ints >= ARCHIVE_FLOATS

    def vectors(self, budget: float = PRUNE_TESTS) -> tuple[FloatArray, IntArray]:
        """(alphas, actions) of the closure, without repeats and without dominated continuations.

        The newest set is kept whole.  Every other stored vector that a
        vector of the newest set (one of its last :data:`DOMINATORS`) is
        pointwise at least as large as is replaced by it as a continuation
        (at most ``budget`` element comparisons), and what the newest set
        then still reaches is returned, oldest first: a set closed under
        (possibly replaced) continuations.  The archive is not changed.
        """
        kid_ids = self._kids
        if budget > 0:
            old = np.setdiff1d(self._ids, self._cur)
            if old.size:
                j, _, _ = dominators(self._rows(np.searchsorted(self._ids, old)),
                                     self._cur_g[-DOMINATORS:], budget)
                if (j >= 0).any():
                    kid_ids = _rewire(kid_ids, old, self._cur[-DOMINATORS:], j)
        keep = _reachable(self._ids, self._ptr, kid_ids, self._cur)
        g = (np.vstack(self._blocks) if self._blocks else np.zeros((0, self._cur_g.shape[1])))[keep]
        a = self._acts[keep]
        # exact repeats only: merging near-equal vectors could lower the bound
        # at some belief (by rounding), below a value already reported
        key = np.hstack([g, a[:, None].astype(np.float64)])
        _, first = np.unique(key, axis=0, return_index=True)
        first.sort()
        return g[first], a[first]


def _rewire(kids: IntArray, old: IntArray, dom_ids: IntArray, j: IntArray) -> IntArray:
    """``kids`` with each id ``old[i]`` for which ``j[i] >= 0`` replaced by ``dom_ids[j[i]]``
    (``old`` ascending)."""
    pos = np.minimum(np.searchsorted(old, kids), old.size - 1)
    hit = (old[pos] == kids) & (j[pos] >= 0)
    out = kids.copy()
    out[hit] = dom_ids[j[pos[hit]]]
    return out
