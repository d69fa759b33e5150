"""SARSOP on models whose reachable belief set is finite: the belief graph is solved exactly.

When the belief graph holds every reachable belief (``_Run.close_graph``), it is a finite
MDP; policy iteration over it gives the optimal value at the root and the gap closes to
rounding in one phase.  The references are computed here independently:

* Tiger: value iteration over the beliefs ``p = P(tiger-left)`` reached by Bayes' rule
  by hand (listening 0.85 accurate; an opening resets ``p`` to 1/2), beliefs within
  1e-12 counted as one (as the solver's graph does).
* A random POMDP whose observation names the next state: after the first action the
  state is known, so ``V*(b0) = max_a [R_a . b0 + g (b0 T_a) . V_MDP]`` with ``V_MDP``
  from value iteration of the underlying MDP.
"""

from __future__ import annotations

import numpy as np
import pytest
from tiger_model import tiger

import planners.solvers.sarsop as sarsop_mod
from engine.model import explicit_pomdp
from planners.solvers import solve


def tiger_value_by_hand(discount: float, accuracy: float = 0.85) -> float:
    """V*(p = 1/2) of Tiger by value iteration over its reachable beliefs."""
    def listen(p: float, heard_left: bool) -> tuple[float, float]:
        like_l = accuracy if heard_left else 1 - accuracy
        like_r = 1 - like_l
        prob = like_l * p + like_r * (1 - p)
        return prob, like_l * p / prob

    key = lambda p: round(p, 12)  # noqa: E731
    beliefs = {key(0.5): 0.5}
    frontier = [0.5]
    while frontier:
        p = frontier.pop()
        for heard_left in (True, False):
            _, q = listen(p, heard_left)
            if key(q) not in beliefs:
                beliefs[key(q)] = q
                frontier.append(q)
    V = dict.fromkeys(beliefs, 0.0)
    for _ in range(5000):
        new = {}
        for k_, p in beliefs.items():
            q_listen = -1.0
            for heard_left in (True, False):
                prob, q = listen(p, heard_left)
                q_listen += discount * prob * V[key(q)]
            # open-left: -100 if the tiger is left; then the problem resets to p = 1/2
            q_left = -100.0 * p + 10.0 * (1 - p) + discount * V[key(0.5)]
            q_right = 10.0 * p - 100.0 * (1 - p) + discount * V[key(0.5)]
            new[k_] = max(q_listen, q_left, q_right)
        done = max(abs(new[k_] - V[k_]) for k_ in V) < 1e-13
        V = new
        if done:
            break
    return V[key(0.5)]


def _count_exact_solves(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    calls: list[int] = []
    orig = sarsop_mod._Run.solve_graph

    def counted(self: sarsop_mod._Run) -> None:
        calls.append(len(self.nodes))
        orig(self)

    monkeypatch.setattr(sarsop_mod._Run, "solve_graph", counted)
    return calls


def test_tiger_graph_is_solved_exactly(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _count_exact_solves(monkeypatch)
    ref = tiger_value_by_hand(0.95)
    assert ref == pytest.approx(19.3713, abs=1e-3)  # the published value
    r = solve(tiger(), "sarsop", timeout=5, clock="work")
    assert calls == [35]  # Tiger's 35 reachable beliefs at 12 decimals
    assert r.converged
    assert r.lower <= ref + 1e-9 and r.upper >= ref - 1e-9
    assert r.upper - r.lower < 1e-8  # closed to rounding, not just to the 1e-3 gap


def _observed_next_state(seed: int, S: int = 5, A: int = 3, g: float = 0.9):
    rng = np.random.default_rng(seed)
    T = rng.dirichlet(np.ones(S) * 0.5, size=(A, S))
    R = rng.uniform(-1, 1, size=(A, S))
    b0 = rng.dirichlet(np.ones(S))
    model = explicit_pomdp(
        states=[f"s{i}" for i in range(S)], actions=[f"a{i}" for i in range(A)],
        observations=[f"o{i}" for i in range(S)], transition=T,
        observation=np.broadcast_to(np.eye(S), (A, S, S)).copy(), reward=R, discount=g,
        initial=b0)
    V = np.zeros(S)
    for _ in range(2000):
        V = (R + g * T @ V).max(axis=0)
    return model, float((R @ b0 + g * (b0 @ T) @ V).max())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_observed_next_state_matches_the_mdp(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _count_exact_solves(monkeypatch)
    model, ref = _observed_next_state(seed)
    r = solve(model, "sarsop", timeout=5, clock="work")
    assert len(calls) == 1
    assert r.lower <= ref + 1e-9 and r.upper >= ref - 1e-9
    assert r.upper - r.lower < 1e-8


@pytest.mark.parametrize("discount", [0.75, 0.95])
def test_failed_checks_change_nothing(discount: float, monkeypatch: pytest.MonkeyPatch) -> None:
    """A closure check that fails leaves the run as it would be without checks.

    Tiger at discount 0.75 is checked once, too early (5 beliefs, 35 reachable);
    its run must be bit for bit the run with the checks turned off.  At 0.95 the
    first check succeeds, so the two runs differ (the check is not vacuous).
    """
    checks: list[bool] = []
    orig = sarsop_mod._Run.reach_closes

    def watched(self: sarsop_mod._Run, leaves: np.ndarray, budget: int) -> bool:
        checks.append(orig(self, leaves, budget))
        return checks[-1]

    monkeypatch.setattr(sarsop_mod._Run, "reach_closes", watched)
    on = solve(tiger(discount=discount), "sarsop", timeout=2, clock="work")
    monkeypatch.setattr(sarsop_mod, "CLOSE_LEAVES", -1)
    off = solve(tiger(discount=discount), "sarsop", timeout=2, clock="work")
    same = (on.trace == off.trace and on.work == off.work
            and np.array_equal(on.policy.alphas, off.policy.alphas)
            and np.array_equal(on.policy.actions, off.policy.actions))
    if discount == 0.75:
        assert checks == [False]
        assert same
    else:
        assert checks == [True]
        assert not same
