"""PBVI: point-based value iteration over an expanding belief set (Pineau, Gordon & Thrun 2003).

The set starts at ``{b0}``; every ``sweeps`` backups it is expanded by, for
each belief, the sampled successor (one per action) farthest in L1 from the
set.  Each sweep backs up every belief against the previous vectors and keeps,
per belief, the better of the new vector and the old best one, so the value at
every belief of the set never decreases.  The lower bound starts from the
blind-policy vectors; the reported upper bound is FIB's at ``b0``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from engine.model import POMDP, FloatArray
from planners.solvers.backup import Projections
from planners.solvers.base import (
    CALL,
    Kernel,
    Progress,
    ProgressClock,
    SolveResult,
    VectorArchive,
    charge_kernel,
    check_discount,
)
from planners.solvers.bounds import blind_values, fib_values
from planners.solvers.sampling import successor

__all__ = ["PBVI", "improve_sweep"]


#: Beliefs backed up between two looks at the clock.
CHUNK = 32


def improve_sweep(
    k: Kernel, gamma: FloatArray, acts: np.ndarray, beliefs: FloatArray,
    clock: ProgressClock | None = None,
) -> tuple[FloatArray, np.ndarray]:
    """One backup of every belief; per belief the better of new and old best vector (deduplicated).

    With ``clock``, the beliefs are backed up in chunks of :data:`CHUNK` and
    the sweep stops when the time is up; the beliefs not reached keep their
    old best vector (so the value at every belief still never decreases).
    """
    meter = None if clock is None else clock.charge
    proj = Projections(k, gamma, meter)
    n = beliefs.shape[0]
    if meter is not None:
        meter(CALL * 12 + 0.5 * n * k.S * gamma.shape[0] + 14 * n * k.S)
    old_scores = beliefs @ gamma.T
    old_best = old_scores.argmax(axis=1)
    old_v = old_scores[np.arange(n), old_best]
    new = np.zeros((n, k.S))
    new_a = np.zeros(n, dtype=np.int64)
    new_v = np.full(n, -np.inf)
    for c0 in range(0, n, CHUNK):
        if clock is not None and c0 and clock.expired():
            break
        new[c0 : c0 + CHUNK], new_a[c0 : c0 + CHUNK], new_v[c0 : c0 + CHUNK] = proj.backup(
            beliefs[c0 : c0 + CHUNK])
    use_new = new_v > old_v
    out = np.where(use_new[:, None], new, gamma[old_best])
    out_a = np.where(use_new, new_a, acts[old_best])
    _, keep = np.unique(np.round(out, 10), axis=0, return_index=True)
    keep.sort()
    return out[keep], out_a[keep]


@dataclass(frozen=True)
class PBVI:
    """PBVI settings: ``n_iterations`` backup sweeps, set grown every ``sweeps`` up to ``n_beliefs``.

    ``clock`` is what a second of ``timeout`` is (``"wall"``, ``"cpu"`` or the
    deterministic ``"work"``; see :class:`planners.solvers.base.ProgressClock`).
    """

    timeout: float | None = None
    gap: float = 1e-3
    seed: int | None = None
    progress: Callable[[Progress], None] | None = field(default=None, compare=False, repr=False)
    n_iterations: int = 60
    n_beliefs: int = 256
    sweeps: int = 6
    clock: str = "wall"

    def solve(self, model: POMDP) -> SolveResult:
        check_discount(model, "pbvi")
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
        archive = VectorArchive(gamma, acts)
        for it in range(self.n_iterations):
            if it and it % self.sweeps == 0 and len(B) < self.n_beliefs:
                B = self._expand(k, B, rng, clock)
            gamma, acts = improve_sweep(k, gamma, acts, B, clock)
            archive.add(gamma, acts)
            lower = float((gamma @ k.initial).max())
            clock.report(lower, upper, len(gamma), len(B))
            if upper - lower <= self.gap:
                converged = True
                break
            if clock.expired():
                break
        # the union of all sets: closed under continuations (see VectorArchive)
        gamma, acts = archive.vectors()
        lower = float((gamma @ k.initial).max())
        clock.report(lower, upper, len(gamma), len(B), final=True)
        policy = k.policy(gamma, acts)
        return SolveResult(policy, lower, upper, clock.elapsed, len(gamma), len(B),
                           converged, "pbvi", tuple(clock.trace), clock.kind, clock.work)

    def _expand(self, k: Kernel, B: FloatArray, rng: np.random.Generator,
                clock: ProgressClock) -> FloatArray:
        new = []
        for b in B:
            cands = [c for a in range(k.A)
                     if (c := successor(k, b, a, rng, clock.charge)) is not None]
            if not cands:
                continue
            pool = np.vstack([B, *new]) if new else B
            clock.charge(CALL * (3 + 4 * len(cands)) + 4 * pool.size * (len(cands) + 1))
            dist = [float(np.abs(pool - c).sum(axis=1).min()) for c in cands]
            j = int(np.argmax(dist))
            if dist[j] > 1e-9:
                new.append(cands[j][None, :])
            if len(B) + len(new) >= self.n_beliefs:
                break
        return np.vstack([B, *new]) if new else B
