"""Textbook bounds on the optimal value function: QMDP, FIB and the blind policy.

* QMDP (Littman, Cassandra & Kaelbling 1995): the values of the underlying MDP,
  ``Q(a, s) = R(a, s) + discount * sum_sp T(s, a, sp) max_a' Q(a', sp)``.
  An upper bound: it assumes the state becomes known after one step.
* FIB, the fast informed bound (Hauskrecht 2000): the observation is used but
  the belief forgotten, ``Q(a, s) = R(a, s) + discount * sum_o max_a'
  sum_sp T(s, a, sp) Z(a, sp, o) Q(a', sp)``.  An upper bound at least as tight
  as QMDP.
* The blind policy (Hauskrecht 1997): always play action ``a``;
  ``alpha_a = R_a + discount * T_a alpha_a``.  Each vector is the value of a
  real policy, hence a lower bound.

Every value here stays on the safe side of the true fixed point: QMDP and FIB
iterate a monotone operator downward from ``max R / (1 - discount)`` (FIB from
the QMDP values), so any iterate — also one cut short by ``max_iter`` — is an
upper bound; the blind vectors are solved exactly and then lowered by the
residual bound ``|r| / (1 - discount)``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse.linalg as spla

from engine.model import POMDP, FloatArray
from planners.solvers.base import (
    CALL,
    Kernel,
    check_model,
    coo_to_csr,
    csr_entries,
    eye_minus,
)

#: ``meter(units)`` is called with the work units of each step (see
#: :class:`planners.solvers.base.ProgressClock`); None counts nothing.
Meter = Callable[[float], None] | None

#: Work units per nonzero of a sparse LU solve (SuperLU's fill-in is not
#: known in advance; this is an estimate, fixed so that counts are deterministic).
LU_UNITS = 40.0


def _charge(meter: Meter, calls: float, elements: float) -> None:
    if meter is not None:
        meter(CALL * calls + elements)


def _t_nnz(k: Kernel) -> int:
    return int(sum(t.nnz for t in k.T))

__all__ = ["blind_values", "fib_values", "qmdp_values"]

#: Stop value iteration when no entry changes by more than this (relative to
#: the value scale).  Early stopping only loosens the bound, never breaks it.
VI_TOL = 1e-10
MAX_ITER = 100_000
#: Below this many entries A * O * S * S, FIB runs on dense tensors.
DENSE_FIB = 4_000_000


def _kernel(model: POMDP | Kernel, name: str) -> Kernel:
    if isinstance(model, Kernel):
        return model
    check_model(model, name)
    return Kernel(model)


def _scale(k: Kernel) -> float:
    return max(1.0, abs(k.v_min), abs(k.v_max))


def qmdp_values(model: POMDP | Kernel, *, max_iter: int = MAX_ITER,
                meter: Meter = None) -> FloatArray:
    """QMDP Q-values, shape (A, S); ``max_a Q[a] @ b`` bounds V*(b) from above.

    Parameters
    ----------
    model
        A POMDP with discount below 1 (or its :class:`Kernel`).
    max_iter
        Cap on value-iteration sweeps; the result is an upper bound either way.
    meter
        Called with the work units of each sweep (for a solver's work clock).
    """
    k = _kernel(model, "qmdp")
    g = k.discount
    if _use_pi(k):
        return _shift_up(k, _qmdp_pi(k, meter), _qmdp_step, meter)
    Q = np.full((k.A, k.S), k.v_max)  # >= Q* (terminal rewards are 0 <= max R)
    tol = VI_TOL * _scale(k)
    sweep = 2 * _t_nnz(k) + 8 * k.A * k.S
    for _ in range(max_iter):
        _charge(meter, 3 * k.A + 5, sweep)
        V = Q.max(axis=0)
        Qn = np.stack([k.R[a] + g * (k.T[a] @ V) for a in range(k.A)])
        Qn = np.minimum(Qn, Q)  # monotone from above; guards rounding
        delta = float(np.abs(Qn - Q).max())
        Q = Qn
        if delta <= tol:
            break
    return Q


def fib_values(model: POMDP | Kernel, *, max_iter: int = MAX_ITER,
               meter: Meter = None) -> FloatArray:
    """Fast-informed-bound Q-values, shape (A, S); an upper bound tighter than QMDP.

    ``meter`` is called with the work units of each sweep (see :func:`qmdp_values`).
    """
    k = _kernel(model, "fib")
    g = k.discount
    Q = qmdp_values(k, max_iter=max_iter, meter=meter)
    if _use_pi(k):
        return _shift_up(k, _fib_pi(k, Q, meter), _fib_step, meter)
    tol = VI_TOL * _scale(k)
    A, S, n_obs = k.A, k.S, k.O
    if A * n_obs * S * S <= DENSE_FIB:
        _charge(meter, 4 * A + 10, 3 * A * n_obs * S * S)
        sweep = 0.5 * A * n_obs * S * S * A + 3 * A * n_obs * S * A + 4 * A * S
        calls = 10.0
        T = np.stack([t.toarray() for t in k.T])  # (A, S, S)
        Z = np.stack(k.Z)  # (A, S, O)
        MZ = T[:, None, :, :] * np.transpose(Z, (0, 2, 1))[:, :, None, :]  # (A, O, S, S)
        MZ2 = np.ascontiguousarray(MZ.reshape(k.A * k.O * k.S, k.S))

        def step(Q: FloatArray) -> FloatArray:
            # (A, O, S, A') -> max over A' -> sum over O
            return k.R + g * (MZ2 @ Q.T).reshape(k.A, k.O, k.S, k.A).max(axis=3).sum(axis=1)
    else:
        stacks = [k.stacked_M(a) for a in range(k.A)]
        nnz = sum(m.nnz for m, _, _ in stacks)
        rows_ = sum(m.shape[0] for m, _, _ in stacks)
        _charge(meter, 20 * A, 12 * nnz)
        sweep = 2 * nnz * A + 3 * rows_ * A + 4 * A * S
        calls = 5.0 * A + 5

        def step(Q: FloatArray) -> FloatArray:
            QT = np.ascontiguousarray(Q.T)
            rows = [
                np.bincount(s_r, weights=np.asarray(m @ QT).max(axis=1), minlength=k.S)
                for m, _, s_r in stacks
            ]
            return k.R + g * np.stack(rows)

    for _ in range(max_iter):
        _charge(meter, calls, sweep)
        Qn = np.minimum(step(Q), Q)
        delta = float(np.abs(Qn - Q).max())
        Q = Qn
        if delta <= tol:
            break
    return Q


#: Policy iteration (exact linear solves) replaces value iteration when the
#: discount is this close to 1, where value iteration would need ~1/(1-discount)
#: sweeps, provided the linear system has at most PI_MAX_UNKNOWNS unknowns.
PI_DISCOUNT = 0.99
PI_MAX_UNKNOWNS = 200_000


#: ... and on small models at any discount: a handful of exact solves there
#: costs a few milliseconds against the hundreds of sweeps value iteration
#: needs at discount 0.95 (4x3: 21 against 67 ms), which dominated the time
#: to close the gap on the smallest models.
PI_SMALL_UNKNOWNS = 5_000
#: (FIB's policy iteration loops over the (action, observation) pairs in Python.)
PI_SMALL_PAIRS = 256


def _use_pi(k: Kernel) -> bool:
    if k.discount > PI_DISCOUNT and k.A * k.S <= PI_MAX_UNKNOWNS:
        return True
    return k.A * k.S <= PI_SMALL_UNKNOWNS and k.A * k.O <= PI_SMALL_PAIRS


def _qmdp_step(k: Kernel, Q: FloatArray) -> FloatArray:
    V = Q.max(axis=0)
    return np.stack([k.R[a] + k.discount * k.T_matvec(a, V) for a in range(k.A)])


def _fib_step(k: Kernel, Q: FloatArray) -> FloatArray:
    """One FIB backup of ``Q``: ``R + discount * sum_o max_a' M[a][o] @ Q[a']``.

    Over :meth:`Kernel.M_stack` (formed by the policy iteration already): its
    rows with a nonzero are the rows of :meth:`Kernel.stacked_M`, in the same
    order per action and with the same entries, so the same per-row products,
    maxima and per-state sums (in observation order) as one product per action.
    """
    S, O = k.S, k.O
    QT = np.ascontiguousarray(Q.T)
    big = k.M_stack()  # rows (a * O + o) * S + s
    r = (np.diff(big.indptr) > 0).nonzero()[0]
    best = np.asarray(big @ QT).max(axis=1)[r]
    bins = (r // (O * S)) * S + r % S
    return k.R + k.discount * np.bincount(bins, weights=best, minlength=k.A * S).reshape(k.A, S)


def _shift_up(k: Kernel, Q: FloatArray, step: object, meter: Meter = None) -> FloatArray:
    """``Q + max(H Q - Q)^+ / (1 - discount)``: then ``H U <= U``, so ``U`` bounds the fixed point."""
    _charge(meter, 6 * k.A, 4 * _t_nnz(k) * k.O + 4 * k.A * k.S)
    r = float((step(k, Q) - Q).max())  # type: ignore[operator]
    return Q + max(r, 0.0) / (1.0 - k.discount) + 1e-12 * _scale(k)


def _qmdp_pi(k: Kernel, meter: Meter = None) -> FloatArray:
    """Policy iteration on the underlying MDP."""
    S, g = k.S, k.discount
    # the arrays of sp.vstack(k.T, format="csr"): the matrices' rows one after another
    t_ptr = np.concatenate([[0], *(t.indptr[1:].astype(np.int64) + off for t, off in
                                   zip(k.T, np.cumsum([0] + [t.nnz for t in k.T[:-1]])))])
    t_ind = np.concatenate([t.indices for t in k.T])
    t_dat = np.concatenate([t.data for t in k.T])
    R_flat = k.R.ravel()
    pi = np.argmax(k.R, axis=0)
    Q = np.zeros((k.A, S))
    for _ in range(200):
        _charge(meter, 3 * k.A + 20, LU_UNITS * (_t_nnz(k) / k.A + S) + 2 * _t_nnz(k)
                + 8 * k.A * S)
        rows = pi * S + np.arange(S)
        # the entries of T_stack[rows] (row s: state s's row of T[pi[s]]), in its order
        starts, lens = t_ptr[rows], t_ptr[rows + 1] - t_ptr[rows]
        offs = np.repeat(starts - np.cumsum(lens) + lens, lens) + np.arange(int(lens.sum()))
        lhs = eye_minus(g, np.repeat(np.arange(S), lens), t_ind[offs], t_dat[offs], S)
        V = np.asarray(spla.spsolve(lhs, R_flat[rows])).ravel()
        Q = np.stack([k.R[a] + g * k.T_matvec(a, V) for a in range(k.A)])
        new = np.where(Q[pi, np.arange(S)] >= Q.max(axis=0) - 1e-12, pi, Q.argmax(axis=0))
        if np.array_equal(new, pi):
            break
        pi = new
    return Q


def _fib_pi(k: Kernel, Q: FloatArray, meter: Meter = None) -> FloatArray:
    """Policy iteration for FIB: fix the maximising a' per (a, s, o), solve, improve.

    All ``M[a][o]`` are stacked into one matrix (:meth:`Kernel.M_stack`), so
    the scores of every (a, o, s, a') come from one sparse product and the
    linear system from one COO: the same rows, entries and order as one
    product per (a, o), hence the same floats, in a few numpy calls.
    """
    S, A, O, g = k.S, k.A, k.O, k.discount
    big = k.M_stack()  # rows (a * O + o) * S + s
    coo = big.tocoo()
    r_a = coo.row // (O * S)
    base_rows = r_a * S + coo.row % S
    choice = None
    m_nnz = int(big.nnz)
    _charge(meter, 6 * A * O, 12 * m_nnz)
    for _ in range(200):
        _charge(meter, 12 * A * O + 20,
                LU_UNITS * (m_nnz + A * S) + 2 * m_nnz * A + 8 * A * O * S * A + 10 * m_nnz)
        QT = np.ascontiguousarray(Q.T)
        scores = np.asarray(big @ QT).reshape(A, O, S, A)  # (a, o, s, a')
        new = scores.argmax(axis=3)  # (A, O, S)
        if choice is not None:
            # keep the old choice where it is still maximal (avoids cycling on ties)
            at_old = np.take_along_axis(scores, choice[..., None], axis=3)[..., 0]
            new = np.where(at_old >= scores.max(axis=3) - 1e-12, choice, new)
            if np.array_equal(new, choice):
                break
        choice = new
        cols = choice.reshape(-1)[coo.row] * S + coo.col
        # (positive entries: the arrays of sp.csr_array((coo.data, (base_rows, cols))))
        P = coo_to_csr(base_rows, cols, coo.data, (A * S, A * S))
        lhs = eye_minus(g, *csr_entries(P), A * S)  # (I - g P) as scipy forms it
        Q = np.asarray(spla.spsolve(lhs, k.R.ravel())).ravel().reshape(A, S)
    return Q


def blind_values(model: POMDP | Kernel, *, meter: Meter = None) -> FloatArray:
    """Blind-policy vectors, shape (A, S): row a is a lower bound on the value of playing a forever.

    ``meter`` is called with the work units of each solve (see :func:`qmdp_values`).
    """
    k = _kernel(model, "blind")
    g = k.discount
    out = np.empty((k.A, k.S))
    for a in range(k.A):
        _charge(meter, 15, LU_UNITS * (k.T[a].nnz + k.S) + 8 * k.S)
        lhs = eye_minus(g, *csr_entries(k.T[a]), k.S)  # (I - g T[a]) as scipy forms it
        alpha = np.asarray(spla.spsolve(lhs, k.R[a]), dtype=np.float64).ravel()
        if not np.all(np.isfinite(alpha)):
            alpha = np.full(k.S, k.v_min)
        resid = k.R[a] + g * k.T_matvec(a, alpha) - alpha
        slack = float(np.abs(resid).max()) / (1.0 - g)
        out[a] = alpha - slack - 1e-12 * _scale(k)
    return out
