"""Offline POMDP solvers: SARSOP, PBVI, Perseus and the QMDP / FIB bounds.

Every solver is a frozen settings dataclass whose ``solve(model)`` returns a
:class:`SolveResult`: an :class:`planners.policy.AlphaVectorPolicy` plus a
certified lower and upper bound on the optimal value at the model's initial
belief.  :func:`solve` picks one by name.

What ``lower`` and ``upper`` mean per solver:

* ``sarsop`` — lower: ``max_k alpha_k @ b0`` of the returned policy; upper:
  the sawtooth bound at ``b0``.  ``converged`` when ``upper - lower <= gap``.
* ``pbvi``, ``perseus`` — lower as for SARSOP; upper: the FIB bound at ``b0``.
  Their policy is the union of every set they built, which is closed under
  continuations (as SARSOP's set is), so the greedy policy earns ``lower``.
* ``qmdp``, ``fib`` — upper: the QMDP (FIB) bound at ``b0``; the policy is the
  greedy policy of the Q-vectors (one alpha vector per action), whose vectors
  are *not* a lower bound, so ``lower`` is the blind-policy lower bound at
  ``b0``.

Settings are checked when a solver is made (:func:`~planners.solvers.base.check_settings`):
a value out of range (``gap`` not above 0, a negative ``seed``, ``sweeps=0``,
...) raises :class:`SolverError` naming the setting and its range.  ``seed``
(default 0) drives PBVI's and Perseus's random choices, so the same call gives
the same result (``seed=None`` draws fresh entropy: not reproducible); SARSOP,
QMDP and FIB make no random choice and ignore it.

Only :mod:`engine.model`, :mod:`engine.belief`, :mod:`engine.errors`,
:mod:`engine.spaces`, :mod:`planners.policy`, numpy and scipy are imported here
(and threadpoolctl, by work- and CPU-clock solves: see
:func:`~planners.solvers.base.one_blas_thread_off_wall_clock`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from engine.errors import SolverError, UnknownName, did_you_mean
from engine.model import POMDP
from planners.solvers.base import (
    CLOCKS,
    WORK_RATE,
    Kernel,
    Progress,
    ProgressClock,
    SolveResult,
    charge_kernel,
    check_model,
    check_settings,
    one_blas_thread_off_wall_clock,
    stop_requested,
)
from planners.solvers.bounds import blind_values, fib_values, qmdp_values
from planners.solvers.pbvi import PBVI
from planners.solvers.perseus import Perseus
from planners.solvers.sarsop import SARSOP

__all__ = [
    "CLOCKS",
    "FIB",
    "PBVI",
    "QMDP",
    "SARSOP",
    "SEEDED",
    "SOLVERS",
    "Perseus",
    "Progress",
    "WORK_RATE",
    "SolveResult",
    "blind_values",
    "fib_values",
    "make_solver",
    "qmdp_values",
    "solve",
]

SOLVERS = ("sarsop", "pbvi", "perseus", "qmdp", "fib")

#: The solvers whose result depends on ``seed`` (their random belief
#: sampling); the others ignore it.
SEEDED = frozenset({"pbvi", "perseus"})


@dataclass(frozen=True)
class _QBound:
    timeout: float | None = None
    gap: float = 1e-3
    seed: int | None = 0  # (unused: no random choice)
    progress: Callable[[Progress], None] | None = field(default=None, compare=False, repr=False)
    clock: str = "wall"
    name = "qmdp"

    def __post_init__(self) -> None:
        check_settings(self)

    def _values(self, k: Kernel, clock: ProgressClock) -> np.ndarray:
        raise NotImplementedError

    @one_blas_thread_off_wall_clock
    def solve(self, model: POMDP) -> SolveResult:
        check_model(model, self.name)
        clock = ProgressClock(self.timeout, self.progress, kind=self.clock)
        k = Kernel(model)
        charge_kernel(clock, k)
        Q = self._values(k, clock)
        upper = float((Q @ k.initial).max())
        lower = float((blind_values(k, meter=clock.charge) @ k.initial).max())
        clock.report(lower, upper, k.A, 1, final=True)
        policy = k.policy(Q, np.arange(k.A))
        converged = upper - lower <= self.gap
        stopped = ("target gap reached" if converged else
                   f"{self.name.upper()} bound computed, lower bound from the blind policy")
        return SolveResult(policy, lower, upper, clock.elapsed, k.A, 1,
                           converged, self.name, tuple(clock.trace),
                           clock.kind, clock.work, stopped)


@dataclass(frozen=True)
class QMDP(_QBound):
    """The QMDP upper bound and its greedy policy (see the module docstring)."""

    name = "qmdp"

    def _values(self, k: Kernel, clock: ProgressClock) -> np.ndarray:
        return qmdp_values(k, meter=clock.charge)


@dataclass(frozen=True)
class FIB(_QBound):
    """The fast informed bound and its greedy policy (see the module docstring)."""

    name = "fib"

    def _values(self, k: Kernel, clock: ProgressClock) -> np.ndarray:
        return fib_values(k, meter=clock.charge)


_CLASSES: dict[str, type] = {"sarsop": SARSOP, "pbvi": PBVI, "perseus": Perseus, "qmdp": QMDP, "fib": FIB}


def make_solver(solver: str = "sarsop", **settings: Any) -> Any:
    """The settings object of solver ``solver`` (raises UnknownName with a suggestion)."""
    cls = _CLASSES.get(solver.lower()) if isinstance(solver, str) else None
    if cls is None:
        hint = did_you_mean(str(solver), SOLVERS)
        raise UnknownName(
            f"unknown solver `{solver}`",
            details=(f"known solvers: {', '.join(SOLVERS)}",),
            hint=hint,
        )
    fields = list(cls.__dataclass_fields__)
    unknown = [k for k in settings if k not in fields]
    if unknown:
        # (the constructor's TypeError named `PBVI.__init__()`, not the option's solver)
        owners = [n for n, c in _CLASSES.items() if unknown[0] in c.__dataclass_fields__]
        raise SolverError(
            f"`{unknown[0]}` is not an option of the {solver.lower()} solver"
            + (f" (it is an option of {', '.join(owners)})" if owners else ""),
            details=(f"{solver.lower()} options: {', '.join(fields)}",),
            hint=did_you_mean(unknown[0], fields),
        )
    try:
        cfg = cls(**settings)
    except TypeError as e:
        raise SolverError(f"bad option for solver `{solver}`: {e}",
                          details=(f"options: {', '.join(fields)}",)) from None
    check_settings(cfg)  # (PBVI, Perseus, QMDP and FIB check when made; SARSOP here)
    return cfg


def solve(
    model: POMDP,
    solver: str = "sarsop",
    *,
    timeout: float | None = None,
    gap: float = 1e-3,
    seed: int | None = 0,
    progress: Callable[[Progress], None] | None = None,
    clock: str = "wall",
    **options: Any,
) -> SolveResult:
    """Solve ``model`` offline with the named solver.

    Parameters
    ----------
    model
        A POMDP with discount below 1 (discount 1 raises :class:`SolverError`).
    solver
        One of :data:`SOLVERS`.
    timeout
        Time limit in seconds of ``clock``; None runs to the target gap (or
        the solver's own iteration limit).  QMDP and FIB read no limit: each
        computes its bound to its tolerance in one go (well under a second
        of work on the benchmark models; RockSample (7,8): 0.65 work-s).
    gap
        Target ``upper - lower`` at the initial belief, greater than 0 (the
        bounds are certified to their rounding, about 1e-12 of
        ``max|R| / (1 - discount)``: a gap below about 1e-9 times that is
        never reached).
    seed
        Seed of the solver's random choices (PBVI, Perseus), a whole number
        >= 0; the default 0 makes every call reproducible, None draws fresh
        entropy.  SARSOP, QMDP and FIB make no random choice and ignore it.
    progress
        Called with a :class:`Progress` about every 0.5 s (of ``clock``) and
        at the end.
    clock
        ``"wall"`` (default): wall-clock seconds; ``"cpu"``: CPU seconds of
        this process (what C++ SARSOP's ``--timeout`` counts); ``"work"``: a
        deterministic count of work units, :data:`WORK_RATE` to the second,
        so the same model and settings give the same bounds and policy on
        every run (see :class:`~planners.solvers.base.ProgressClock`).
        CPU- and work-clock solves run BLAS on one thread (idle BLAS
        threads would spend a CPU budget spinning, and their split sums
        would make work-clock results depend on the core count); the wall
        clock leaves BLAS as set.
    **options
        Further fields of the solver's settings class (e.g. ``n_beliefs``).

    Raises
    ------
    SolverError
        A setting out of its range (named, with the range), or
        ``initial_observed`` for a model without observable factors.
    """
    if clock not in CLOCKS:
        raise UnknownName(f"unknown solver clock `{clock}`",
                          details=(f"known clocks: {', '.join(CLOCKS)}",),
                          hint=did_you_mean(str(clock), CLOCKS))
    cfg = make_solver(solver, timeout=timeout, gap=gap, seed=seed, progress=progress,
                      clock=clock, **options)
    if options.get("initial_observed") and not getattr(model, "is_momdp", False):
        raise SolverError(
            "initial_observed needs a model with observable factors (a MOMDP)",
            hint="drop initial_observed: without observable factors the agent sees nothing first",
        )
    result = cfg.solve(model)
    if stop_requested() and not result.converged and result.stopped == "time limit":
        # (stop_on_interrupt: a first Ctrl-C ends a solve as its time limit does)
        result = dataclasses.replace(
            result, stopped="interrupted (Ctrl-C): the bounds and policy reached so far")
    return result
