"""PBVI's and Perseus's vector archive holds the newest set's continuation closure, not every set.

Each backed-up vector continues, per observation, with a vector of the set it
was backed up against (its kids); the archive keeps what the newest set reaches
through kids (and drops continuations a vector of the newest set dominates).
Checked here: the stored floats stay far below the sum of all sets, every kept
vector's kids are kept, the greedy policy still earns the reported lower bound
(the backup inequality at random beliefs, and the policy's own value), and the
same seed gives the same vectors.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine.formats import load_model
from engine.model import POMDP, explicit_pomdp
from planners.solvers import base, pbvi, perseus, solve
from planners.solvers.base import VectorArchive
from tests.planners.solvers.test_solver_certified import assert_certified
from tests.planners.solvers.test_solver_certified import small_pomdps as certified_pomdps

SHARED = Path(__file__).resolve().parents[3].parent / "shared"


class Recorder(VectorArchive):
    """A :class:`VectorArchive` that checks its closure after every add and keeps itself for the test."""

    made: list[Recorder] = []

    def __init__(self, *args: object, **kw: object) -> None:
        super().__init__(*args, **kw)  # type: ignore[arg-type]
        self.sets = 1
        Recorder.made.append(self)
        assert_closed(self)

    def add(self, *args: object, **kw: object) -> None:
        super().add(*args, **kw)  # type: ignore[arg-type]
        self.sets += 1
        assert_closed(self)


def assert_closed(arch: VectorArchive) -> None:
    """Every kid id of every stored vector is stored, and so is every vector of the newest set."""
    ids, ptr, kids = arch.links()
    assert np.all(np.diff(ids) > 0)
    assert ptr[0] == 0 and ptr[-1] == kids.size and np.all(np.diff(ptr) >= 1)
    assert np.isin(kids, ids).all(), "a kept vector continues with a dropped one"
    assert np.isin(arch.newest, ids).all()


@pytest.fixture
def recorded(monkeypatch: pytest.MonkeyPatch) -> list[Recorder]:
    Recorder.made = []
    monkeypatch.setattr(pbvi, "VectorArchive", Recorder)
    monkeypatch.setattr(perseus, "VectorArchive", Recorder)
    return Recorder.made


def random_model(seed: int, S: int = 6, A: int = 3, O: int = 3, discount: float = 0.95) -> POMDP:
    rng = np.random.default_rng(seed)
    return explicit_pomdp(
        states=[f"s{i}" for i in range(S)], actions=[f"a{i}" for i in range(A)],
        observations=[f"o{i}" for i in range(O)],
        transition=rng.dirichlet(np.ones(S) * 0.3, size=(A, S)),
        observation=rng.dirichlet(np.ones(O) * 0.5, size=(A, S)),
        reward=np.round(rng.uniform(-1, 1, size=(A, S)), 3), discount=discount,
        initial=rng.dirichlet(np.ones(S)))


def _models() -> list[tuple[str, float]]:
    """(model, the largest stored share of all sets' floats allowed) for the bounded-archive runs."""
    out = [("random", 0.2)]
    if (SHARED / "models").is_dir():
        out += [("cheese.95.POMDP", 0.05), ("zmdp-mini-hall2.pomdp", 0.2)]
    return out


@pytest.mark.parametrize("solver,opts", [("pbvi", {"n_iterations": 300, "n_beliefs": 64}),
                                         ("perseus", {"n_iterations": 300, "n_beliefs": 100})])
@pytest.mark.parametrize("name,share", _models())
def test_the_archive_stays_far_below_the_sum_of_all_sets(
    recorded: list[Recorder], solver: str, opts: dict, name: str, share: float
) -> None:
    m = random_model(3) if name == "random" else load_model(SHARED / "models" / name)
    r = solve(m, solver, seed=0, gap=1e-9, **opts)
    arch = recorded[-1]
    assert arch.sets >= 250  # many sets were added (a few repeat the last one)
    S = m.n_states
    final = arch.newest.size * S
    # at least the newest set (stored once per distinct id), far below all sets' sum
    assert np.unique(arch.newest).size * S <= arch.floats <= share * arch.added
    assert arch.peak <= 4 * share * arch.added + 20 * final
    assert r.policy.alphas.shape[0] * S <= arch.floats  # the policy is (part of) what is stored


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                              HealthCheck.function_scoped_fixture])
@given(certified_pomdps(), st.sampled_from(["pbvi", "perseus"]))
def test_random_models_stay_certified_with_the_collection(recorded: list[Recorder], m: POMDP,
                                                          solver: str) -> None:
    # the backup inequality at random beliefs for the policy of a closure the
    # archive collected (and checked for closure after every add)
    n0 = len(recorded)
    assert_certified(m, timeout=1.0, n=200, solver=solver, gap=1e-6, clock="work")
    assert len(recorded) == n0 + 1 and recorded[-1].sets > 1


def policy_value_bracket(m: POMDP, policy: object, depth: int) -> tuple[float, float]:
    """Bounds on the greedy policy's value at ``b0``: its expected discounted reward over
    ``depth`` steps, plus the least and the most the rest can add (``discount**depth /
    (1 - discount)`` times ``min R`` and ``max R``)."""
    T, Z, R, g = m.dense_T(), m.dense_Z(), np.asarray(m.R), m.discount

    def run(b: np.ndarray, h: int) -> float:
        if h == 0:
            return 0.0
        a = policy.action(b)  # type: ignore[attr-defined]
        q = float(R[a] @ b)
        pred = b @ T[a]
        for o in range(Z.shape[2]):
            j = pred * Z[a][:, o]
            p = float(j.sum())
            if p > 1e-15:
                q += g * p * run(j / p, h - 1)
        return q

    head, tail = run(np.asarray(m.initial, dtype=np.float64), depth), g**depth / (1 - g)
    return head + tail * float(R.min()), head + tail * float(R.max())


@st.composite
def short_horizon_pomdps(draw: st.DrawFn) -> POMDP:
    """Discount 0.3, two observations: 14 steps pin the policy's value to ~1e-7."""
    S = draw(st.integers(2, 4))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    T = rng.dirichlet(np.ones(S) * 0.5, size=(2, S))
    Z = rng.dirichlet(np.ones(2) * 0.5, size=(2, S))
    if draw(st.booleans()):
        T[0] = np.eye(S)[rng.integers(S, size=S)]
        Z[1] = np.eye(2)[rng.integers(2, size=S)]
    return explicit_pomdp(states=[f"s{i}" for i in range(S)], actions=["a0", "a1"],
                          observations=["o0", "o1"], transition=T, observation=Z,
                          reward=np.round(rng.uniform(-1, 1, size=(2, S)), 3), discount=0.3,
                          initial=rng.dirichlet(np.ones(S)))


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(short_horizon_pomdps())
def test_the_greedy_policy_earns_the_reported_bound(m: POMDP) -> None:
    for name, opts in (("pbvi", {"n_iterations": 40, "n_beliefs": 16}),
                       ("perseus", {"n_iterations": 60, "n_beliefs": 30})):
        r = solve(m, name, seed=0, gap=1e-9, **opts)
        lo, hi = policy_value_bracket(m, r.policy, 14)
        assert hi - lo < 2e-7
        # the policy's value is at least the bound, up to what 14 steps leave open
        assert hi >= r.lower - 1e-9, (name, lo, hi, r.lower)


@pytest.mark.parametrize("solver", ["pbvi", "perseus"])
def test_same_seed_same_vectors(solver: str) -> None:
    m = random_model(7, S=8, O=4)
    a = solve(m, solver, seed=5, timeout=0.5, clock="work")
    b = solve(m, solver, seed=5, timeout=0.5, clock="work")
    assert a.lower == b.lower and a.work == b.work
    assert np.array_equal(a.policy.alphas, b.policy.alphas)
    assert np.array_equal(a.policy.actions, b.policy.actions)


def test_collection_drops_what_the_newest_set_no_longer_reaches(monkeypatch) -> None:
    monkeypatch.setattr(base, "ADD_TESTS", 0)  # reachability alone
    g0 = np.array([[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]])
    arch = VectorArchive(g0, np.array([0, 1, 2]))
    # two new vectors: the first continues with rows 0 and 1, the second with row 1 only
    g1 = np.array([[2.0, 0.0], [0.0, 2.0]])
    arch.add(g1, np.array([0, 1]), kids=np.array([[0, 1], [1, 1]]))
    ids, ptr, kids = arch.links()
    assert ids.tolist() == [0, 1, 3, 4]  # vector 2 is no one's continuation
    assert kids.tolist() == [0, 1, 0, 1, 1]
    # the next set repeats the second vector (it keeps its kids) and backs up the first
    g2 = np.array([[0.0, 2.0], [3.0, 0.0]])
    arch.add(g2, np.array([1, 0]), kids=np.array([[0, 0], [1, 1]]), origin=np.array([1, -1]))
    ids, _, kids = arch.links()
    assert ids.tolist() == [1, 4, 5] and arch.newest.tolist() == [4, 5]
    assert arch.floats == 6 and arch.ints == 3 and arch.added == 6 + 4 + 4
    assert_closed(arch)
    g, a = arch.vectors(budget=0)
    assert g.tolist() == [[1.0, 0.0], [0.0, 2.0], [3.0, 0.0]] and a.tolist() == [1, 1, 0]


def test_a_dominated_continuation_is_replaced_by_its_dominator() -> None:
    g0 = np.array([[0.0, 1.0], [1.0, 0.0]])
    arch = VectorArchive(g0, np.array([0, 1]))
    g1 = np.array([[0.0, 1.5], [1.2, 0.1]])  # each >= one old vector pointwise
    arch.add(g1, np.array([0, 1]), kids=np.array([[0, 1], [1, 0]]))
    ids, _, kids = arch.links()
    assert ids.tolist() == [2, 3]  # the old vectors are gone: the new ones continue with them
    assert sorted(set(kids.tolist())) == [2, 3]
    assert_closed(arch)
