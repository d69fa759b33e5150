"""The controller: current belief, act(), observe(z), prior set from outside."""

from __future__ import annotations

import numpy as np
import pytest
from tiger_model import tiger

from engine.belief import Belief
from engine.errors import EngineError, ImpossibleObservation, SolverError, UnknownName
from engine.model import explicit_pomdp
from planners.controller import Controller
from planners.policy import AlphaVectorPolicy

# SARSOP's Tiger alpha vectors (pomdpsol output for Tiger.pomdp; see
# test_policy_files.py): 0 listen, 1 open-left, 2 open-right.
ALPHAS = [[-81.5975, 28.4025], [3.01448, 24.6954], [24.6954, 3.01452],
          [28.4025, -81.5975], [19.3711, 19.3711]]
ACTIONS = [1, 0, 0, 2, 0]


@pytest.fixture
def model():
    return tiger()


@pytest.fixture
def ctrl(model):
    return Controller(model, AlphaVectorPolicy.for_model(model, ALPHAS, ACTIONS))


def test_act_observe_follows_bayes(ctrl) -> None:
    assert ctrl.belief.p.tolist() == [0.5, 0.5]
    assert ctrl.act_label() == "listen"
    b = ctrl.observe("obs-left")
    # Hand-derived: 0.85 * 0.5 / (0.85 * 0.5 + 0.15 * 0.5) = 0.85.
    assert b.probability("tiger-left") == pytest.approx(0.85)
    assert ctrl.act() == 0
    b = ctrl.observe(0)  # the same observation by index
    # 0.85^2 / (0.85^2 + 0.15^2) = 0.7225 / 0.745
    assert b.probability("tiger-left") == pytest.approx(0.7225 / 0.745)
    # Sure enough of tiger-left: the optimal policy opens the right door.
    assert ctrl.act_label() == "open-right"
    ctrl.observe("obs-right")
    assert ctrl.belief.p == pytest.approx([0.5, 0.5])  # opening resets the tiger


def test_prior_is_set_from_outside(ctrl, model) -> None:
    ctrl.reset({"tiger-left": 0.9, "tiger-right": 0.1})  # CORPP: the reasoner's prior
    assert ctrl.belief.p == pytest.approx([0.9, 0.1])
    assert ctrl.act_label() == "listen"
    ctrl.reset(np.array([0.98, 0.02]))
    assert ctrl.act_label() == "open-right"
    ctrl.reset(Belief(model.states, [0.02, 0.98]))
    assert ctrl.act_label() == "open-left"
    ctrl.reset()
    assert ctrl.belief.p == pytest.approx(model.initial)
    start = Controller(model, ctrl.policy, belief={"tiger-right": 1.0})
    assert start.belief.p.tolist() == [0.0, 1.0]


def test_observe_needs_an_action(ctrl) -> None:
    with pytest.raises(EngineError, match=r"observe\(\) needs the action it follows"):
        ctrl.observe("obs-left")
    b = ctrl.observe("obs-left", action="listen")  # the robot acted on its own
    assert b.probability("tiger-left") == pytest.approx(0.85)


def test_labels_are_checked(ctrl) -> None:
    ctrl.act()
    with pytest.raises(UnknownName) as info:
        ctrl.observe("obs-lefft")
    assert "Did you mean `obs-left`?" in str(info.value)
    with pytest.raises(UnknownName):
        ctrl.reset({"tiger-middle": 1.0})
    with pytest.raises(EngineError, match="observation index 5 out of range"):
        ctrl.observe(5, action=0)


def test_refuses_a_policy_of_another_model(model) -> None:
    other = tiger(listen_accuracy=0.7)
    policy = AlphaVectorPolicy.for_model(other, ALPHAS, ACTIONS)
    with pytest.raises(SolverError, match="policy was computed for a different model"):
        Controller(model, policy)


def test_impossible_observation() -> None:
    # A sensor that always reports the truth: `see-b` is impossible in state a.
    m = explicit_pomdp(
        states=["a", "b"], actions=["look"], observations=["see-a", "see-b"],
        transition=lambda s, a, sp: float(s == sp),
        observation=lambda a, sp, o: float(o == "see-" + sp),
        reward=lambda s, a: 0.0, discount=0.9,
    )
    c = Controller(m, AlphaVectorPolicy.for_model(m, [[0.0, 0.0]], [0]), belief=[1.0, 0.0])
    c.act()
    with pytest.raises(ImpossibleObservation, match="observation `see-b` is impossible"):
        c.observe("see-b")


def test_done_on_terminal_belief() -> None:
    m = explicit_pomdp(
        states=["run", "end"], actions=["stop"], observations=["o"],
        transition=lambda s, a, sp: float(sp == "end"), observation=lambda a, sp, o: 1.0,
        reward=lambda s, a: 1.0 if s == "run" else 0.0, discount=0.9, terminal=["end"],
        initial={"run": 1.0},
    )
    c = Controller(m, AlphaVectorPolicy.for_model(m, [[1.0, 0.0]], [0]))
    assert not c.done
    c.act()
    c.observe("o")
    assert c.done


class _Threshold:
    """A policy of one's own, written against the Policy protocol (a Belief):
    listen until one side passes 0.9, then open the other door."""

    def action(self, b: Belief) -> int:
        left = b.probability("tiger-left")
        return 0 if 0.1 <= left <= 0.9 else (2 if left > 0.9 else 1)


def test_a_policy_of_ones_own_gets_a_belief_after_update(model) -> None:
    """QA 4: after update() (what simulate() calls) the policy was handed the
    bare probability array, and `b.probability(...)` raised AttributeError."""
    from planners.simulate import simulate

    ctrl = Controller(model, _Threshold())
    assert ctrl.act() == 0
    ctrl.update("obs-left")  # P(left) 0.85 by Bayes (0.85 * 0.5 / 0.5)
    assert ctrl.act() == 0
    ctrl.update("obs-left")  # 0.85^2 / (0.85^2 + 0.15^2) = 0.9698 > 0.9
    assert ctrl.act() == 2
    result = simulate(model, _Threshold(), episodes=20, seed=0)
    assert result.episodes == 20
