"""Point-based Bellman backups of alpha vectors (the lower bound).

For a belief ``b`` and action ``a`` the unnormalised successor belief after
observation ``o`` is ``b @ M[a][o]`` with ``M[a][o] = T[a] diag(Z[a][:, o])``.
The backup picks, per ``(a, o)``, the alpha vector best at that successor and
returns the new vector ``R[a] + discount * T[a] @ sum_o Z[a][:, o] *
alpha_{k(a, o)}`` for the best action.  Every vector so built is the value of a
conditional plan, so the set stays a lower bound (Pineau et al. 2003; Spaan &
Vlassis 2005).

:func:`backup_batch` backs up a dense (n, S) belief set (PBVI, Perseus),
:func:`backup_sparse` each belief over its support; SARSOP backs up one
belief of its graph at a time in :mod:`planners.solvers.sarsop`, and all of
them build the new vector with :func:`build_alpha`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from engine.model import FloatArray, IntArray
from planners.solvers.base import CALL, Kernel

__all__ = ["PROJECTION_FLOATS", "Projections", "backup_batch", "backup_rows", "backup_sparse",
           "build_alpha", "projections_fit"]

#: Floats (200 MB) the projections of a vector set may hold (A * O matrices of
#: S x vectors): past this PBVI and Perseus back each belief up over its support
#: (:func:`backup_sparse`).  PBVI's set, with ``n_beliefs`` None, keeps its
#: beliefs, vectors and scores within it too.
PROJECTION_FLOATS = 25_000_000


def build_alpha(
    k: Kernel, gamma: FloatArray, a: int, best: IntArray, obs: IntArray | None = None,
    zo: tuple[FloatArray, FloatArray] | None = None,
) -> FloatArray:
    """``R[a] + discount * T[a] @ sum_o Z[a][:, o] * gamma[k_o]``.

    ``best[j]`` is the vector chosen after observation ``obs[j]`` (``obs``
    None: after every observation in order).  Observations not listed get
    vector 0: they are impossible from the belief being backed up, and any
    vector keeps the result the value of a plan.  ``zo``: ``Z[a][:, obs]``
    and ``max(1 - its row sums, 0)`` if the caller has them already.
    """
    if obs is None:
        w = (k.Z[a] * gamma[best].T).sum(axis=1)
    else:
        if zo is None:
            Zo = k.Z[a][:, obs]
            zo = (Zo, np.maximum(1.0 - Zo.sum(axis=1), 0.0))  # (np.clip at 0 is this maximum)
        Zo, rest = zo
        w = (Zo * gamma[best].T).sum(axis=1) + gamma[0] * rest
    return k.R[a] + k.discount * k.T_matvec(a, w)


class Projections:
    """``g[a][o] = M[a][o] @ gamma.T`` for a fixed vector set, reused by many backups.

    PBVI and Perseus back up a whole belief set against the same previous
    value function; projecting once per stage makes each backup a few dense
    products.  ``meter`` is called with the work units of the projection and
    of each backup (see :class:`planners.solvers.base.ProgressClock`).
    """

    def __init__(self, k: Kernel, gamma: FloatArray,
                 meter: Callable[[float], None] | None = None) -> None:
        self.k = k
        self.meter = meter
        self.K = gamma.shape[0]
        first = not k.m_formed
        gT = np.ascontiguousarray(gamma.T)  # (S, K)
        self.g = [[np.asarray(k.M(a, o) @ gT) for o in range(k.O)] for a in range(k.A)]
        if meter is not None:
            nnz = sum(k.M(a, o).nnz for a in range(k.A) for o in range(k.O))
            meter(CALL * 3 * k.A * k.O + 2 * nnz * self.K + 2 * k.A * k.O * k.S * self.K
                  + (12 * nnz + CALL * 8 * k.A * k.O if first else 0))

    def backup(self, beliefs: FloatArray, kids: bool = False) -> tuple[FloatArray, ...]:
        """Back up every row of ``beliefs`` (n, S).

        Returns the new vectors (n, S), their actions (n,) and their values at
        the beliefs (n,); with ``kids`` also the (n, O) indices into ``gamma``
        of the vectors each continues with after each observation (the
        observations impossible from the belief included: the vector holds
        their terms too).
        """
        k = self.k
        n = beliefs.shape[0]
        if self.meter is not None:
            self.meter(k.A * k.O * (CALL * 2.5 + 0.25 * n * k.S * self.K + 4 * n * k.S + n * self.K)
                       + k.A * (CALL * 8 + 8 * n * k.S))
        best_val = np.full(n, -np.inf)
        best_alpha = np.zeros((n, k.S))
        best_act = np.zeros(n, dtype=np.int64)
        best_kids = np.zeros((n, k.O), dtype=np.int64) if kids else None
        picks = np.empty((n, k.O), dtype=np.int64) if kids else None
        for a in range(k.A):
            acc = np.zeros((n, k.S))
            for o in range(k.O):
                gao = self.g[a][o]  # (S, K)
                scores = beliefs @ gao  # (n, K)
                pick = np.argmax(scores, axis=1)
                acc += gao[:, pick].T
                if picks is not None:
                    picks[:, o] = pick
            alpha = k.R[a][None, :] + k.discount * acc
            vals = np.einsum("ns,ns->n", alpha, beliefs)
            better = vals > best_val
            best_val = np.where(better, vals, best_val)
            best_alpha[better] = alpha[better]
            best_act[better] = a
            if best_kids is not None:
                best_kids[better] = picks[better]
        if best_kids is not None:
            return best_alpha, best_act, best_val, best_kids
        return best_alpha, best_act, best_val


def backup_batch(
    k: Kernel, gamma: FloatArray, beliefs: FloatArray
) -> tuple[FloatArray, IntArray, FloatArray]:
    """Back up every row of ``beliefs`` (n, S) against ``gamma`` (K, S); see :class:`Projections`."""
    return Projections(k, gamma).backup(beliefs)


def projections_fit(k: Kernel, n_vectors: int) -> bool:
    """Whether the projections of ``n_vectors`` vectors fit :data:`PROJECTION_FLOATS`."""
    return k.A * k.O * k.S * n_vectors <= PROJECTION_FLOATS


def backup_sparse(k: Kernel, gamma: FloatArray, b: FloatArray,
                  meter: Callable[[float], None] | None = None, kids: bool = False
                  ) -> tuple[FloatArray, int, float] | tuple[FloatArray, int, float, IntArray]:
    """The point-based backup of one dense belief over its support: (vector, action, value).

    The same backup as :meth:`Projections.backup` (the best vector per
    action and observation at the successor, the best action at ``b``), with
    work and memory in the belief's reachable support rather than ``A * O *
    S`` per vector.  With ``kids`` also the (O,) indices into ``gamma`` of
    the vectors it continues with.
    """
    idx = np.flatnonzero(b)
    val = b[idx]
    K = gamma.shape[0]
    best_q, best_a, best_k = -np.inf, 0, None
    rb = k.R[:, idx] @ val
    units = CALL * (6 + 8 * k.A) + 2 * k.A * idx.size
    for a in range(k.A):
        pred = k.predict(idx, val, a)
        nz = np.flatnonzero(pred)
        joint = pred[nz, None] * k.Z[a][nz]  # (n, O): the unnormalised successors
        vals = gamma[:, nz] @ joint  # (K, O)
        pick = vals.argmax(axis=0)
        q = float(rb[a]) + k.discount * float(vals[pick, np.arange(k.O)].sum())
        units += 4 * nz.size * k.O + 2 * K * nz.size * k.O + 3 * K * k.O
        if q > best_q:
            best_q, best_a, best_k = q, a, pick
    alpha = build_alpha(k, gamma, best_a, best_k)
    if meter is not None:
        meter(units + CALL * 6 + 4 * k.S * k.O + 2 * k.T[best_a].nnz + 2 * k.S)
    if kids:
        return alpha, best_a, float(alpha @ b), np.asarray(best_k, dtype=np.int64)
    return alpha, best_a, float(alpha @ b)


def backup_rows(k: Kernel, gamma: FloatArray, beliefs: FloatArray,
                meter: Callable[[float], None] | None = None,
                proj: Projections | None = None, kids: bool = False) -> tuple[FloatArray, ...]:
    """Back up every row of ``beliefs`` (n, S): with ``proj`` (the projections of
    ``gamma``) when given, else each over its support (:func:`backup_sparse`).

    Returns the new vectors (n, S), their actions (n,) and their values at the
    beliefs (n,); with ``kids`` also the (n, O) indices into ``gamma`` of the
    vectors each continues with per observation (see :class:`VectorArchive
    <planners.solvers.base.VectorArchive>`).
    """
    if proj is not None:
        return proj.backup(beliefs, kids)
    rows = [backup_sparse(k, gamma, b, meter, kids) for b in beliefs]
    out = (np.array([r[0] for r in rows]).reshape(len(rows), k.S),
           np.array([r[1] for r in rows], dtype=np.int64),
           np.array([r[2] for r in rows], dtype=np.float64))
    if kids:
        return (*out, np.array([r[3] for r in rows], dtype=np.int64).reshape(len(rows), k.O))
    return out
