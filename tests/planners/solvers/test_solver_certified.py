"""SARSOP's alpha vectors are a certified lower bound that the greedy policy achieves.

A set Gamma whose vectors are each a one-step backup of vectors in Gamma (alpha_k = R_a +
g T_a sum_o Z_a[:, o] * alpha_{k(o)}, k(o) in Gamma) satisfies, at every belief b,

    max_k alpha_k . b  <=  H_{a_k}(b) = R_{a_k} . b + g sum_o max_k' alpha_k' . (b T_{a_k} diag Z_{a_k}[:, o])

with k the maximiser at b (take k' = k(o) on the right).  By induction the greedy policy of such a
set then earns at least max_k alpha_k . b from every b.  A set that only holds plan values
(e.g. after pruning the continuation vectors away) can break both, which is how the dialog model's
SARSOP policy once asked the same question forever while reporting a lower bound of +4.  The check
here is the inequality itself at random (dense and sparse) beliefs, computed independently of the
solver from the model's dense arrays.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tiger_model import tiger

from engine.model import POMDP, explicit_pomdp
from planners.simulate import simulate
from planners.solvers import solve

ROOT = Path(__file__).resolve().parents[3]


def random_beliefs(S: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` beliefs: Dirichlet mixtures of several sparsities plus beliefs on 1-3 states."""
    out = [rng.dirichlet(np.ones(S) * c, size=n // 4) for c in (0.05, 0.3, 1.0)]
    sparse = np.zeros((n - 3 * (n // 4), S))
    for row in sparse:
        sup = rng.choice(S, size=int(rng.integers(1, min(S, 3) + 1)), replace=False)
        row[sup] = rng.dirichlet(np.ones(sup.size))
    return np.vstack([*out, sparse])


def bellman_violation(m: POMDP, alphas: np.ndarray, actions: np.ndarray, B: np.ndarray) -> float:
    """``max_b (alpha_k . b - H_{a_k}(b))`` over the rows of ``B``, ``k`` the argmax at ``b``."""
    T, Z, R, g = m.dense_T(), m.dense_Z(), np.asarray(m.R), m.discount
    V = B @ alphas.T  # (n, K)
    k = V.argmax(axis=1)
    v = V[np.arange(B.shape[0]), k]
    h = np.empty(B.shape[0])
    act = np.asarray(actions)[k]
    for a in np.unique(act):
        rows = np.flatnonzero(act == a)
        pred = B[rows] @ T[a]  # (n, S)
        U = pred[:, :, None] * Z[a][None]  # (n, S, O) unnormalised successors
        best = np.einsum("nso,ks->nko", U, alphas).max(axis=1)  # p(o) max_k alpha_k . tau
        h[rows] = B[rows] @ R[a] + g * best.sum(axis=1)
    return float((v - h).max())


def assert_certified(
    m: POMDP, timeout: float, seed: int = 0, n: int = 400, solver: str = "sarsop", **kw: object
) -> object:
    r = solve(m, solver, timeout=timeout, seed=seed, **kw)
    B = random_beliefs(m.n_states, n, np.random.default_rng(seed + 1))
    B = np.vstack([B, np.asarray(m.initial)[None]])
    scale = max(1.0, float(np.abs(m.R).max()))
    viol = bellman_violation(m, np.asarray(r.policy.alphas), np.asarray(r.policy.actions), B)
    assert viol <= 1e-6 * scale, f"alpha . b exceeds its own backup by {viol}"
    # the reported bound is the set's value at b0, and never above the certified upper bound
    assert r.lower == pytest.approx(float((np.asarray(r.policy.alphas) @ m.initial).max()), abs=1e-9)
    assert r.lower <= r.upper + 1e-9 * scale
    return r


@pytest.fixture(scope="module")
def dialog() -> POMDP:
    from engine.compile import compile_kb

    return compile_kb(str(ROOT / "kb" / "dialog"))


def test_dialog_vectors_satisfy_the_backup_inequality_and_the_policy_earns_the_bound(dialog: POMDP) -> None:
    r = assert_certified(dialog, timeout=4.0)
    # the greedy policy must earn at least the certified lower bound (up to sampling noise);
    # 300 steps: a policy that reports ends the episode long before (discount**300 ~ 0.74
    # would still matter for one that never reports, which is exactly what must fail here)
    res = simulate(dialog, r.policy, episodes=150, steps=300, seed=0)
    assert res.mean >= r.lower - res.half_width, (res.mean, res.half_width, r.lower)


def test_tiger_vectors_satisfy_the_backup_inequality() -> None:
    r = assert_certified(tiger(), timeout=3.0, gap=1e-4)
    # continuations that a kept vector dominates pointwise are replaced by it, so the
    # closed set stays small (C++ SARSOP's Tiger policy has 5 vectors, REFERENCE.md;
    # before the replacement kbsdm kept ~400-960, nearly all old continuations)
    assert r.policy.alphas.shape[0] <= 20


@st.composite
def small_pomdps(draw: st.DrawFn) -> POMDP:
    S = draw(st.integers(2, 4))
    A = draw(st.integers(2, 3))
    O = draw(st.integers(2, 3))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    T = rng.dirichlet(np.ones(S) * 0.5, size=(A, S))
    Z = rng.dirichlet(np.ones(O) * 0.5, size=(A, S))
    if draw(st.booleans()):  # deterministic rows: zero probabilities and sparse beliefs
        T[0] = np.eye(S)[rng.integers(S, size=S)]
        Z[-1] = np.eye(O)[rng.integers(O, size=S)]
    R = np.round(rng.uniform(-1, 1, size=(A, S)), 3)
    return explicit_pomdp(states=[f"s{i}" for i in range(S)], actions=[f"a{i}" for i in range(A)],
                          observations=[f"o{i}" for i in range(O)], transition=T, observation=Z,
                          reward=R, discount=draw(st.sampled_from([0.9, 0.95, 0.99])),
                          initial=rng.dirichlet(np.ones(S)))


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_pomdps())
def test_random_models_vectors_satisfy_the_backup_inequality(m: POMDP) -> None:
    assert_certified(m, timeout=1.0, n=200, gap=1e-4)


def test_momdp_vectors_satisfy_the_backup_inequality() -> None:
    # per-block vector sets (SARSOP.momdp): the restricted max must still back every vector up
    from tests.planners.solvers.test_solver_momdp import rock_corridor

    assert_certified(rock_corridor(("robot",)), timeout=2.0, gap=1e-4)


@pytest.mark.parametrize("solver", ["pbvi", "perseus"])
def test_point_based_baselines_are_certified_too(dialog: POMDP, solver: str) -> None:
    # PBVI and Perseus back up the previous set; the policy keeps the newest set and
    # what it continues with, transitively (VectorArchive), so that every vector's
    # continuations are present.
    r = assert_certified(dialog, timeout=3.0, solver=solver)
    res = simulate(dialog, r.policy, episodes=100, steps=300, seed=0)
    assert res.mean >= r.lower - res.half_width, (res.mean, res.half_width, r.lower)


@pytest.mark.parametrize("solver", ["pbvi", "perseus"])
def test_point_based_baselines_backing_up_over_supports_are_certified(
    dialog: POMDP, solver: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the per-belief backups a model too large for projections gets (backup_sparse)
    from planners.solvers import backup

    monkeypatch.setattr(backup, "PROJECTION_FLOATS", 100)
    r = assert_certified(dialog, timeout=1.5, solver=solver, clock="work")
    res = simulate(dialog, r.policy, episodes=100, steps=300, seed=0)
    assert res.mean >= r.lower - res.half_width, (res.mean, res.half_width, r.lower)
