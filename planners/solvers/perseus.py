"""Perseus: randomized point-based value iteration (Spaan & Vlassis 2005).

The belief set is collected once by random walks from ``b0``.  Each stage
backs up randomly chosen beliefs against the previous vectors until every
belief of the set has a value no lower than before; beliefs already improved
by an earlier backup of the stage are skipped.  Values at the set are
therefore non-decreasing from stage to stage.  Lower bound from the blind
vectors; the reported upper bound is FIB's at ``b0``.

A stage may raise no value at all (its first backup can already be the best
vector everywhere, e.g. at the blind vectors of a maze whose reward lies far
away), which does not mean the values have converged: then every belief is
backed up once against the stage's vectors, and the run ends only if none of
those backups raises a value by more than ``tol`` (the Bellman residual on the
set); otherwise the improving vectors join the set and the stages go on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from engine.model import POMDP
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
    stop_requested,
)
from planners.solvers.bounds import blind_values, fib_values
from planners.solvers.sampling import random_walk_beliefs

__all__ = ["Perseus"]


@dataclass(frozen=True)
class Perseus:
    """Perseus settings: ``n_beliefs`` random-walk beliefs, at most ``n_iterations`` stages.

    ``n_iterations`` None: no cap; the run ends at ``timeout``, at ``gap`` or
    when a full backup of the set raises no value by more than ``tol`` (times
    ``max(1, |value|)``).  ``clock`` is what a second of ``timeout`` is
    (``"wall"``, ``"cpu"`` or the deterministic ``"work"``; see
    :class:`planners.solvers.base.ProgressClock`).  ``seed`` (default 0) seeds
    the random walks and the stages' choices (None: fresh entropy, not
    reproducible).
    """

    timeout: float | None = None
    gap: float = 1e-3
    seed: int | None = 0
    progress: Callable[[Progress], None] | None = field(default=None, compare=False, repr=False)
    n_iterations: int | None = None
    n_beliefs: int = 500
    tol: float = 1e-9
    clock: str = "wall"

    def __post_init__(self) -> None:
        check_settings(self)

    @one_blas_thread_off_wall_clock
    def solve(self, model: POMDP) -> SolveResult:
        check_model(model, "perseus")
        clock = ProgressClock(self.timeout, self.progress, kind=self.clock)
        k = Kernel(model)
        charge_kernel(clock, k)
        rng = np.random.default_rng(self.seed)
        upper = float((fib_values(k, meter=clock.charge) @ k.initial).max())
        # at most a quarter of the time limit for collecting the belief set
        B = random_walk_beliefs(k, self.n_beliefs, rng, stop=lambda: stop_requested() or (
                                clock.timeout is not None
                                and clock.elapsed >= 0.25 * clock.timeout), meter=clock.charge)
        gamma = blind_values(k, meter=clock.charge)
        acts = np.arange(k.A, dtype=np.int64)
        lower = float((gamma @ k.initial).max())
        clock.report(lower, upper, len(gamma), len(B))
        archive = VectorArchive(gamma, acts, clock.charge)
        converged = False
        it = 0
        values = None  # the set's values at B, when known for the current gamma
        stopped = "iteration limit (n_iterations)"
        while self.n_iterations is None or it < self.n_iterations:
            it += 1
            if values is None:
                clock.charge(CALL * 8 + 0.5 * B.size * len(gamma) + 2 * len(B) * len(gamma))
                values = (B @ gamma.T).max(axis=1)
            old_v = values
            # (past the projections' memory budget, each belief over its support)
            fit = backup.projections_fit(k, len(gamma))
            proj = Projections(k, gamma, clock.charge) if fit else None
            new_g, new_a, new_o, new_k = [], [], [], []
            cur = np.full(len(B), -np.inf)
            done = np.zeros(len(B), dtype=bool)
            slack = 1e-12 * max(1.0, float(np.abs(old_v).max()))
            todo = np.arange(len(B))
            cut = False
            while todo.size:
                if new_g and clock.expired():
                    cut = True  # time is up inside the stage
                    break
                i = int(rng.choice(todo))
                alpha, a, v, kid = backup_rows(k, gamma, B[i : i + 1], clock.charge, proj,
                                               kids=True)
                j = -1  # a backup, or the old vector best at B[i] kept as it is
                if v[0] < old_v[i]:
                    j = int(np.argmax(gamma @ B[i]))
                    alpha, a = gamma[j : j + 1], acts[j : j + 1]
                new_g.append(alpha[0])
                new_a.append(int(a[0]))
                new_o.append(j)
                new_k.append(kid[0])
                cur = np.maximum(cur, B @ alpha[0])
                clock.charge(CALL * 14 + 2 * B.size + 8 * len(B))
                done[i] = True
                todo = np.flatnonzero((cur < old_v - slack) & ~done)
            origin = np.array(new_o, dtype=np.int64)
            kids = np.array(new_k, dtype=np.int64).reshape(len(new_k), k.O)
            if cut:  # keep the old set too: values at the beliefs never decrease
                origin = np.concatenate([np.arange(len(gamma)), origin])
                kids = np.vstack([np.zeros((len(gamma), k.O), dtype=np.int64), kids])
                gamma = np.vstack([gamma, np.array(new_g)])
                acts = np.concatenate([acts, np.array(new_a, dtype=np.int64)])
            else:
                gamma = np.array(new_g)
                acts = np.array(new_a, dtype=np.int64)
            archive.add(gamma, acts, kids, origin)
            lower = float((gamma @ k.initial).max())
            clock.report(lower, upper, len(gamma), len(B))
            clock.charge(CALL * 6 + 2 * B.size * len(gamma))
            now_v = values = (B @ gamma.T).max(axis=1)  # (the next stage's old values too)
            change = float((now_v - old_v).max())
            if upper - lower <= self.gap:
                converged = True
                stopped = "target gap reached"
                break
            if cut or clock.expired():
                stopped = "time limit"
                break
            if archive.full():
                stopped = "vector memory full (the archive's float budget)"
                break
            if change <= self.tol * max(1.0, abs(lower)):
                # no value rose in this stage: back every belief up once; the
                # run has converged on the set only if none of them rises either
                projected = (Projections(k, gamma, clock.charge)
                             if backup.projections_fit(k, len(gamma)) else None)
                alphas, a_new, v_new, kid = backup_rows(k, gamma, B, clock.charge, projected,
                                                        kids=True)
                rise = v_new - now_v
                up = rise > self.tol * np.maximum(1.0, np.abs(now_v))
                if not up.any():
                    stopped = (f"values converged on its belief set of {len(B)} beliefs, "
                               "a backup of every one raising none")
                    break
                origin = np.concatenate([np.arange(len(gamma)), np.full(int(up.sum()), -1)])
                kids = np.vstack([np.zeros((len(gamma), k.O), dtype=np.int64), kid[up]])
                gamma = np.vstack([gamma, alphas[up]])
                acts = np.concatenate([acts, a_new[up]])
                values = None
                archive.add(gamma, acts, kids, origin)
                lower = float((gamma @ k.initial).max())
                clock.report(lower, upper, len(gamma), len(B))
                if upper - lower <= self.gap:
                    converged = True
                    stopped = "target gap reached"
                    break
        # the newest set and its continuations: closed under them (see VectorArchive)
        gamma, acts = archive.vectors()
        lower = float((gamma @ k.initial).max())
        clock.report(lower, upper, len(gamma), len(B), final=True)
        policy = k.policy(gamma, acts)
        return SolveResult(policy, lower, upper, clock.elapsed, len(gamma), len(B),
                           converged, "perseus", tuple(clock.trace), clock.kind, clock.work,
                           stopped)
