"""Speed-only code paths of the solver kernel give the floats of the paths they replace.

``matvec`` against scipy's ``@``, ``Kernel.predict_support``'s mark-based
support against ``np.unique`` (the path it takes on large state spaces), and
the controller phase's step cache against no cache (a solve on the work
clock: every bound, vector and work unit the same), ``eye_minus`` against
scipy's ``(I - g X).tocsc()`` and the FIB backup over ``M_stack`` against the
one over ``stacked_M``.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import planners.solvers.sarsop as sarsop_mod
from engine.model import explicit_pomdp
from planners.solvers import solve
from planners.solvers.base import Kernel, matvec


def _model(seed: int, S: int = 12, A: int = 3, O: int = 4):
    rng = np.random.default_rng(seed)
    T = rng.dirichlet(np.ones(S) * 0.3, size=(A, S))
    T[T < 0.05] = 0.0
    T /= T.sum(axis=2, keepdims=True)
    Z = rng.dirichlet(np.ones(O) * 0.5, size=(A, S))
    return explicit_pomdp(states=[f"s{i}" for i in range(S)], actions=[f"a{i}" for i in range(A)],
                          observations=[f"o{i}" for i in range(O)], transition=T, observation=Z,
                          reward=rng.uniform(-1, 1, size=(A, S)), discount=0.9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matvec_is_scipys_product(seed: int) -> None:
    rng = np.random.default_rng(seed)
    P = sp.random_array((40, 30), density=0.2, format="csr", rng=rng)
    x = rng.normal(size=30)
    assert np.array_equal(matvec(P)(x), P @ x)
    # an empty row and a matrix with no entries at all
    Q = sp.csr_array((np.ones(2), ([0, 0], [1, 2])), shape=(3, 4))
    assert np.array_equal(matvec(Q)(np.arange(4.0)), np.array([3.0, 0.0, 0.0]))
    assert np.array_equal(matvec(sp.csr_array((2, 5)))(np.ones(5)), np.zeros(2))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_predict_support_matches_unique(seed: int) -> None:
    k = Kernel(_model(seed))
    rng = np.random.default_rng(seed + 10)
    idx = np.sort(rng.choice(k.S, size=4, replace=False)).astype(np.int64)
    val = rng.dirichlet(np.ones(4))
    support, pred = k.predict_support(idx, val)
    # the reference: dense b @ T[a] per action, restricted to the reachable states
    b = np.zeros(k.S)
    b[idx] = val
    dense = np.stack([b @ k.T[a].toarray() for a in range(k.A)])
    reach = np.flatnonzero((dense > 0).any(axis=0))
    assert np.array_equal(support, reach)
    assert np.allclose(pred, dense[:, reach], rtol=0, atol=1e-15)
    # and the same floats as the np.unique path
    cols, w = k._weighted_rows(idx, val)
    act, st = np.divmod(cols, k.S)
    sup2, inv = np.unique(st, return_inverse=True)
    pred2 = np.bincount(act * sup2.size + inv.ravel(), weights=w, minlength=k.A * sup2.size)
    assert np.array_equal(support, sup2)
    assert np.array_equal(pred, pred2.reshape(k.A, sup2.size))


def test_step_cache_changes_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    m = _model(3, S=10)
    got = solve(m, "sarsop", timeout=0.05, clock="work")
    monkeypatch.setattr(sarsop_mod, "STEP_FLOATS", 0)
    ref = solve(m, "sarsop", timeout=0.05, clock="work")
    assert got.trace == ref.trace
    assert got.work == ref.work
    assert np.array_equal(got.policy.alphas, ref.policy.alphas)
    assert np.array_equal(got.policy.actions, ref.policy.actions)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_m_stack_is_the_concatenation_of_every_m(seed: int) -> None:
    m = _model(seed)
    k = Kernel(m)
    stack = k.M_stack()
    # the reference: each M[a][o] (built and checked on its own in test_solver_kernel_m)
    parts = [k.M(a, o) for a in range(k.A) for o in range(k.O)]
    assert np.array_equal(stack.data, np.concatenate([p.data for p in parts]))
    assert np.array_equal(stack.indices, np.concatenate([p.indices for p in parts]))
    counts = np.concatenate([np.diff(p.indptr) for p in parts])
    assert np.array_equal(stack.indptr, np.concatenate([[0], np.cumsum(counts)]))


def test_without_scipys_private_kernel_matvec_falls_back_to_the_product(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The kernel is private to scipy; where it is missing or misbehaves,
    # base._csr_matvec is None and matvec must still give P @ x.
    import planners.solvers.base as base

    rng = np.random.default_rng(7)
    P = sp.csr_array(rng.random((6, 5)) * (rng.random((6, 5)) < 0.5))
    x = rng.random(5)
    expected = P @ x
    monkeypatch.setattr(base, "_csr_matvec", None)
    np.testing.assert_array_equal(base.matvec(P)(x), expected)
    assert base._scipy_csr_matvec() is not None  # this scipy passes the probe


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_eye_minus_is_scipys_subtraction(seed: int) -> None:
    """``eye_minus`` forms the CSC arrays of ``(I - g X).tocsc()`` (explicit zeros, a
    diagonal entry whose result is 0, empty rows), so a sparse LU gives the same floats."""
    import scipy.sparse.linalg as spla

    from planners.solvers.base import csr_entries, eye_minus

    rng = np.random.default_rng(seed)
    for n in (1, 2, 7, 30):
        X = sp.random_array((n, n), density=0.4, format="csr", rng=rng)
        X = sp.csr_array(X + sp.diags_array(rng.uniform(size=n) * (rng.uniform(size=n) < 0.5)))
        X.sum_duplicates()
        X.sort_indices()
        X.data[rng.uniform(size=X.nnz) < 0.2] = 0.0  # stored zeros
        X.data[rng.uniform(size=X.nnz) < 0.1] = 1.0 / 0.75  # 1 - g x == 0 where diagonal
        ref = (sp.identity(n, format="csc") - 0.75 * X).tocsc()
        got = eye_minus(0.75, *csr_entries(X), n)
        assert np.array_equal(got.indptr, ref.indptr)
        assert np.array_equal(got.indices, ref.indices)
        assert got.data.tobytes() == ref.data.tobytes()
        if ref.nnz and np.all(ref.diagonal() != 0):
            b = rng.normal(size=n)
            assert np.asarray(spla.spsolve(got, b)).tobytes() == np.asarray(spla.spsolve(ref, b)).tobytes()


@pytest.mark.parametrize("seed", [0, 1])
def test_fib_step_on_m_stack_is_the_per_action_step(seed: int) -> None:
    """The FIB backup over ``M_stack`` gives the floats of the one over ``stacked_M``."""
    k = Kernel(_model(seed))
    Q = np.random.default_rng(seed).normal(size=(k.A, k.S))
    QT = np.ascontiguousarray(Q.T)
    rows = []
    for a in range(k.A):
        m, _, s_r = k.stacked_M(a)
        rows.append(np.bincount(s_r, weights=np.asarray(m @ QT).max(axis=1), minlength=k.S))
    ref = k.R + k.discount * np.stack(rows)
    from planners.solvers.bounds import _fib_step

    assert _fib_step(k, Q).tobytes() == ref.tobytes()


@pytest.mark.parametrize("seed", [0, 3])
def test_kept_active_matrix_and_node_value_cache_change_nothing(
        seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """The active vectors kept as one matrix between prunings and the per-node cache of
    ``lower_at`` give the run of the plain gathers and products, bit for bit."""
    m = _model(seed)
    got = solve(m, "sarsop", timeout=0.3, clock="work")
    pruned: list[int] = []
    orig_prune = sarsop_mod._Run.prune

    def counted(self: sarsop_mod._Run, final: bool = False) -> None:
        pruned.append(int(final))
        orig_prune(self, final)

    orig_lower = sarsop_mod._Run.lower_at

    def uncached(self: sarsop_mod._Run, n: int) -> float:
        self._lo_plain.clear()
        return orig_lower(self, n)

    monkeypatch.setattr(sarsop_mod._Run, "prune", counted)
    monkeypatch.setattr(sarsop_mod._Run, "lower_at", uncached)
    monkeypatch.setattr(sarsop_mod._Run, "active_gamma",
                        lambda self: self.gamma[: self.n_alpha][self.active_rows()])
    ref = solve(m, "sarsop", timeout=0.3, clock="work")
    assert pruned.count(0) >= 1  # prunings during the run: the active set was a subset
    assert got.trace == ref.trace and got.work == ref.work
    assert np.array_equal(got.policy.alphas, ref.policy.alphas)
    assert np.array_equal(got.policy.actions, ref.policy.actions)
