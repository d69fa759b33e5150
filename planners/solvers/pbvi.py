"""PBVI: point-based value iteration over an expanding belief set (Pineau, Gordon & Thrun 2003).

The set starts at ``{b0}``; every ``sweeps`` backups it is expanded by, for
each belief, the sampled successor (one per action) farthest in L1 from the
set.  Each sweep backs up every belief against the previous vectors and keeps,
per belief, the better of the new vector and the old best one, so the value at
every belief of the set never decreases.  The lower bound starts from the
blind-policy vectors; the reported upper bound is FIB's at ``b0``.

PBVI is an anytime algorithm: it alternates backups and expansions until the
time limit or the target gap, or until the set can grow no more and a sweep
no longer raises the value at any of its beliefs (by more than ``tol``).  The
set can grow no more when it is at its size cap, or when it is *closed*: an
expansion whose sampled successors are all in the set (within 1e-9 in L1)
proves nothing, since other observations may lead elsewhere, so it is followed
by one over every successor (every action and every possible observation) of
every belief, and only when none of those is new is the set closed.  (Before,
one unlucky sample ended the run at the blind bound: Tiger, seed 19, stopped
after 0.02 s at -20 with 5 s to go.)  :attr:`SolveResult.stopped` says which
of these ended the run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from engine.model import POMDP, FloatArray
from planners.solvers import backup
from planners.solvers.backup import Projections, backup_rows
from planners.solvers.base import (
    CALL,
    Kernel,
    Progress,
    ProgressClock,
    SolveResult,
    VectorArchive,
    charge_kernel,
    check_model,
    check_settings,
    one_blas_thread_off_wall_clock,
)
from planners.solvers.bounds import blind_values, fib_values
from planners.solvers.sampling import successor

__all__ = ["PBVI", "improve_sweep"]


#: Beliefs backed up between two looks at the clock.
CHUNK = 32


#: The set's size without a time limit and without ``n_beliefs`` (the reachable
#: beliefs of most models are infinitely many: the set must stop somewhere).
UNTIMED_BELIEFS = 256


def improve_sweep(
    k: Kernel, gamma: FloatArray, acts: np.ndarray, beliefs: FloatArray,
    clock: ProgressClock | None = None,
) -> tuple[FloatArray, np.ndarray, float, np.ndarray, np.ndarray]:
    """One backup of every belief; per belief the better of new and old best vector (deduplicated).

    With ``clock``, the beliefs are backed up in chunks of :data:`CHUNK` and
    the sweep stops when the time is up; the beliefs not reached keep their
    old best vector (so the value at every belief still never decreases).
    Returns the new set, its actions, the largest rise of the value at a
    belief (0 when none rose), and per vector of the new set the row of
    ``gamma`` it repeats (-1 for a backup) and, for a backup, the rows of
    ``gamma`` it continues with per observation (what
    :meth:`planners.solvers.base.VectorArchive.add` takes).
    """
    meter = None if clock is None else clock.charge
    # the projections hold A * O * S floats per vector; past the budget (models
    # with many observations, e.g. a .pomdpx whose observable state is observed)
    # every belief is backed up on its own over its support instead
    proj = (Projections(k, gamma, meter)
            if backup.projections_fit(k, gamma.shape[0]) else None)
    n = beliefs.shape[0]
    if meter is not None:
        meter(CALL * 12 + 0.5 * n * k.S * gamma.shape[0] + 14 * n * k.S)
    old_scores = beliefs @ gamma.T
    old_best = old_scores.argmax(axis=1)
    old_v = old_scores[np.arange(n), old_best]
    new = np.zeros((n, k.S))
    new_a = np.zeros(n, dtype=np.int64)
    new_v = np.full(n, -np.inf)
    new_k = np.zeros((n, k.O), dtype=np.int64)
    for c0 in range(0, n, CHUNK):
        if clock is not None and c0 and clock.expired():
            break
        sl = slice(c0, c0 + CHUNK)
        new[sl], new_a[sl], new_v[sl], new_k[sl] = backup_rows(
            k, gamma, beliefs[sl], meter, proj, kids=True)
    use_new = new_v > old_v
    out = np.where(use_new[:, None], new, gamma[old_best])
    out_a = np.where(use_new, new_a, acts[old_best])
    origin = np.where(use_new, -1, old_best)
    gain = float(np.max(np.where(use_new, new_v - old_v, 0.0)))
    _, keep = np.unique(np.round(out, 10), axis=0, return_index=True)
    keep.sort()
    return out[keep], out_a[keep], gain, origin[keep], new_k[keep]


@dataclass(frozen=True)
class PBVI:
    """PBVI settings: backup sweeps, the set grown every ``sweeps`` of them.

    ``n_iterations``: at most this many sweeps (None: no cap; the run ends at
    ``timeout``, at ``gap`` or at convergence on a set that can grow no more).
    ``n_beliefs``: at most this many beliefs (None: as many as keep the set,
    its vectors and their scores within
    :data:`planners.solvers.backup.PROJECTION_FLOATS`, and without a
    ``timeout`` at most :data:`UNTIMED_BELIEFS`).  ``tol``: a sweep that
    raises no belief's value by more than ``tol`` (times ``max(1, |value|)``)
    on a set that can grow no more ends the run.  ``clock`` is what a second of ``timeout`` is
    (``"wall"``, ``"cpu"`` or the deterministic ``"work"``; see
    :class:`planners.solvers.base.ProgressClock`).  ``seed`` (default 0) seeds
    the sampled expansions (None: fresh entropy, not reproducible).
    """

    timeout: float | None = None
    gap: float = 1e-3
    seed: int | None = 0
    progress: Callable[[Progress], None] | None = field(default=None, compare=False, repr=False)
    n_iterations: int | None = None
    n_beliefs: int | None = None
    sweeps: int = 6
    tol: float = 1e-9
    clock: str = "wall"

    def __post_init__(self) -> None:
        check_settings(self)

    def belief_cap(self, k: Kernel) -> int:
        """The most beliefs the set may hold (see ``n_beliefs``)."""
        if self.n_beliefs is not None:
            return self.n_beliefs
        # the set and as many vectors (S floats each), and the sweep's scores of
        # every belief against every vector, within the budget
        budget = backup.PROJECTION_FLOATS
        cap = max(1, min(budget // (2 * k.S), math.isqrt(budget)))
        return cap if self.timeout is not None else min(cap, UNTIMED_BELIEFS)

    @one_blas_thread_off_wall_clock
    def solve(self, model: POMDP) -> SolveResult:
        check_model(model, "pbvi")
        clock = ProgressClock(self.timeout, self.progress, kind=self.clock)
        k = Kernel(model)
        charge_kernel(clock, k)
        rng = np.random.default_rng(self.seed)
        upper = float((fib_values(k, meter=clock.charge) @ k.initial).max())
        gamma = blind_values(k, meter=clock.charge)
        acts = np.arange(k.A, dtype=np.int64)
        B = k.initial[None, :].copy()
        converged = False
        lower = float((gamma @ k.initial).max())
        clock.report(lower, upper, len(gamma), len(B))
        archive = VectorArchive(gamma, acts, clock.charge)
        cap = self.belief_cap(k)
        closed = False  # every successor of every belief is in the set
        full = len(B) >= cap  # the set is closed or at its cap: it cannot grow
        it = 0
        stopped = "iteration limit (n_iterations)"
        while self.n_iterations is None or it < self.n_iterations:
            if it and it % self.sweeps == 0 and not full:
                n0 = len(B)
                B = self._expand(k, B, rng, clock, cap)
                if len(B) == n0 and len(B) < cap and not clock.expired():
                    # the sampled successors were all in the set: look at every one
                    B, closed = self._expand_all(k, B, clock, cap)
                full = closed or len(B) >= cap
            gamma, acts, gain, origin, kids = improve_sweep(k, gamma, acts, B, clock)
            archive.add(gamma, acts, kids, origin)
            lower = float((gamma @ k.initial).max())
            clock.report(lower, upper, len(gamma), len(B))
            it += 1
            if upper - lower <= self.gap:
                converged = True
                stopped = "target gap reached"
                break
            if clock.expired():
                stopped = "time limit"
                break
            if archive.full():
                stopped = "vector memory full (the archive's float budget)"
                break
            if full and gain <= self.tol * max(1.0, abs(lower)):
                # the values at a set that cannot grow have converged
                why = ("n_beliefs" if self.n_beliefs is not None else
                       "the cap without a time limit" if self.timeout is None else
                       "the memory budget")
                stopped = ("values converged on a closed belief set, which holds every "
                           "successor of its beliefs" if closed else
                           f"values converged on the belief set at its size cap of {cap} "
                           f"beliefs, {why}")
                break
        # the newest set and its continuations: closed under them (see VectorArchive)
        gamma, acts = archive.vectors()
        lower = float((gamma @ k.initial).max())
        clock.report(lower, upper, len(gamma), len(B), final=True)
        policy = k.policy(gamma, acts)
        return SolveResult(policy, lower, upper, clock.elapsed, len(gamma), len(B),
                           converged, "pbvi", tuple(clock.trace), clock.kind, clock.work,
                           stopped)

    def _expand(self, k: Kernel, B: FloatArray, rng: np.random.Generator,
                clock: ProgressClock, cap: int) -> FloatArray:
        """Pineau et al.'s SSEA: per belief, the sampled successor farthest (L1) from the set.

        The set grows by at most one belief per belief (it at most doubles)
        and stops at ``cap``; each candidate is compared with the set as it
        grows, including the beliefs added before it in this expansion.
        """
        n0 = len(B)
        pool = np.empty((min(cap, 2 * n0), k.S))
        pool[:n0] = B
        m = n0
        for i, b in enumerate(B):
            if i % 16 == 15 and clock.expired():
                break  # (the distance test below grows with the set)
            cands = [c for a in range(k.A)
                     if (c := successor(k, b, a, rng, clock.charge)) is not None]
            if not cands:
                continue
            clock.charge(CALL * (3 + 4 * len(cands)) + 4 * m * k.S * (len(cands) + 1))
            C = np.array(cands)  # (candidates, S)
            dist = np.abs(pool[:m][None, :, :] - C[:, None, :]).sum(axis=2).min(axis=1)
            j = int(np.argmax(dist))
            if dist[j] > 1e-9:
                pool[m] = C[j]
                m += 1
            if m >= cap:
                break
        return pool[:m].copy() if m > n0 else B

    def _expand_all(self, k: Kernel, B: FloatArray, clock: ProgressClock,
                    cap: int) -> tuple[FloatArray, bool]:
        """The expansion over every successor: per belief, the one farthest (L1) from the set.

        Every action and every observation of positive probability is
        looked at (no sampling), and a successor farther than 1e-9 from the
        set as it grows joins it (at most one per belief, as in
        :meth:`_expand`).  Returns the set and whether it is closed: the
        look reached every belief and found no new successor.  A time limit
        or ``cap`` reached on the way leaves ``closed`` False.
        """
        n0 = len(B)
        pool = np.empty((min(cap, 2 * n0), k.S))
        pool[:n0] = B
        m = n0
        for i, b in enumerate(B):
            if i % 16 == 15 and clock.expired():
                return (pool[:m].copy() if m > n0 else B), False
            cands = []
            for a in range(k.A):
                clock.charge(CALL * 10 + 2 * k.TT[a].nnz + 4 * k.S * k.O + 2 * k.S)
                pred = np.asarray(k.TT[a] @ b)
                joint = pred[:, None] * k.Z[a]
                p = joint.sum(axis=0)
                for o in np.flatnonzero(p > 0).tolist():
                    cands.append(joint[:, o] / p[o])
            if not cands:
                continue
            C = np.array(cands)
            # (candidates in chunks: their differences to the set fit in ~4 M floats)
            step = max(1, 4_000_000 // max(1, m * k.S))
            dist = np.empty(len(C))
            for c0 in range(0, len(C), step):
                clock.charge(CALL * 4 + 4 * m * k.S * len(C[c0:c0 + step]))
                dist[c0:c0 + step] = np.abs(
                    pool[:m][None, :, :] - C[c0:c0 + step, None, :]).sum(axis=2).min(axis=1)
            j = int(np.argmax(dist))
            if dist[j] > 1e-9:
                pool[m] = C[j]
                m += 1
                if m >= cap:
                    return pool[:m].copy(), False
        return (pool[:m].copy(), False) if m > n0 else (B, True)
