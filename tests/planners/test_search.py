"""SARP's beliefs (Algorithm 4): b from the filter, b' biased on Detected."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from engine.belief import Belief, update
from engine.compile import compile_kb
from engine.errors import EngineError, ModelError
from engine.markov import posterior_target_location
from engine.model import POMDP
from engine.scene_graph import GlobalSceneGraph, ScenePotentials
from planners.search import SarpController, bias_belief, detected_observations

ROOT = Path(__file__).resolve().parents[2]

# A hand-made potential table (the engine.markov docstring's): cup and cabinet.
POTS = ScenePotentials.from_text(
    'potential_cooccur(cup, cabinet, "0.6"). potential_neither(cup, cabinet, "2").'
    'potential_without(cup, cabinet, "0.2"). potential_without(cabinet, cup, "0.2").'
)


class Recorder:
    """A fixed-action policy that remembers the beliefs it was asked about."""

    def __init__(self, action: int) -> None:
        self.a = action
        self.seen: list[np.ndarray] = []

    def action(self, b: Belief | np.ndarray) -> int:
        self.seen.append(np.array(b.p if isinstance(b, Belief) else b))
        return self.a


@pytest.fixture(scope="module")
def model() -> POMDP:
    return compile_kb(ROOT / "kb" / "search")


def p_q_cabinet_at_hall(model: POMDP) -> dict[str, float]:
    locs = list(model.states.factor("target").values)
    g = GlobalSceneGraph.from_text("detected(cabinet, hall).")
    return posterior_target_location(g, POTS, "cup", locs)


def test_posterior_is_the_hand_derived_one(model: POMDP) -> None:
    # 5 locations, cabinet at hall:
    # Pr(cup = hall) = 0.6*2 / (0.6*2 + 4 * 0.2*0.2) = 1.2 / 1.36.
    p_q = p_q_cabinet_at_hall(model)
    assert p_q["hall"] == pytest.approx(1.2 / 1.36, abs=1e-12)
    assert p_q["bedroom"] == pytest.approx(0.04 / 1.36, abs=1e-12)


def test_detected_biases_as_bayes_says(model: POMDP) -> None:
    go_hall = model.actions.index("go(hall)")
    pol = Recorder(go_hall)
    ctrl = SarpController(model, pol)
    assert ctrl.act() == go_hall
    b_prime = ctrl.observe("obs(hall,detected)", p_q_cabinet_at_hall(model))
    # b (filter, kb numbers 0.7 / 0.1, kb/search/world.lp):
    # b(hall) = 0.2*0.7 / (0.2*0.7 + 0.8*0.1) = 0.14/0.22, each other 0.02/0.22.
    b = ctrl.belief.marginal("target")
    assert b["hall"] == pytest.approx(0.14 / 0.22, abs=1e-12)
    # b' = eta * Pr(Q|V) * b: hall 1.2*0.14 against 0.04*0.02 for each of
    # the four others (the 1/1.36 and 1/0.22 cancel in eta):
    # b'(hall) = 0.168 / (0.168 + 4 * 0.0008) = 0.168 / 0.1712.
    bp = b_prime.marginal("target")
    assert bp["hall"] == pytest.approx(0.168 / 0.1712, abs=1e-12)
    assert bp["kitchen"] == pytest.approx(0.0008 / 0.1712, abs=1e-12)
    assert ctrl.acting_belief is b_prime
    # The next action is chosen from b', not b.
    ctrl.act()
    np.testing.assert_allclose(pol.seen[-1], b_prime.p)
    assert not np.allclose(pol.seen[-1], ctrl.belief.p)


def test_not_detected_leaves_b_prime_equal_to_b(model: POMDP) -> None:
    go_hall = model.actions.index("go(hall)")
    calls: list[int] = []

    def hook() -> dict[str, float]:
        calls.append(1)
        return p_q_cabinet_at_hall(model)

    ctrl = SarpController(model, Recorder(go_hall), posterior=hook)
    ctrl.act()
    b_prime = ctrl.observe("obs(hall,not_detected)", p_q_cabinet_at_hall(model))
    np.testing.assert_array_equal(b_prime.p, ctrl.belief.p)
    # and b is exactly the plain Bayes filter
    want = update(
        model,
        Belief.initial(model),
        go_hall,
        model.observations.index("obs(hall,not_detected)"),
    )
    np.testing.assert_allclose(ctrl.belief.p, want.p, atol=1e-15)
    assert calls == []  # the posterior is not even asked


def test_b_stays_the_filter_and_hook_is_used(model: POMDP) -> None:
    go_hall = model.actions.index("go(hall)")
    ctrl = SarpController(
        model, Recorder(go_hall), posterior=lambda: p_q_cabinet_at_hall(model)
    )
    ctrl.act()
    bp = ctrl.observe("obs(hall,detected)")
    want = update(
        model,
        Belief.initial(model),
        go_hall,
        model.observations.index("obs(hall,detected)"),
    )
    np.testing.assert_allclose(
        ctrl.belief.p, want.p, atol=1e-15
    )  # b untouched by Pr(Q|V)
    # as in test_detected_biases_as_bayes_says
    assert bp.marginal("target")["hall"] == pytest.approx(0.168 / 0.1712, abs=1e-12)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.acting_belief.p, Belief.initial(model).p)


def _hall_then_kitchen(carry: bool, model: POMDP) -> SarpController:
    """Detected at hall (with the cabinet context), then NotDetected at kitchen."""
    ctrl = SarpController(model, Recorder(0), carry_context=carry)
    p_q = p_q_cabinet_at_hall(model)
    ctrl.observe("obs(hall,detected)", p_q, action="go(hall)")
    ctrl.observe("obs(kitchen,not_detected)", p_q, action="go(kitchen)")
    return ctrl


def test_carried_context_survives_not_detected(model: POMDP) -> None:
    # b' after hall/detected: hall 0.168, every other 0.0008 (unnormalised, as
    # in test_detected_biases_as_bayes_says).  NotDetected at kitchen (kb rates
    # 0.7 / 0.1): kitchen x 0.3, the others x 0.9, so b = b':
    # hall 0.1512, kitchen 0.00024, three others 0.00072: sum 0.1536.
    ctrl = _hall_then_kitchen(True, model)
    b = ctrl.belief.marginal("target")
    assert b["hall"] == pytest.approx(0.1512 / 0.1536, abs=1e-12)
    assert b["kitchen"] == pytest.approx(0.00024 / 0.1536, abs=1e-12)
    np.testing.assert_array_equal(ctrl.acting_belief.p, ctrl.belief.p)
    # beta, the filter of the observations alone, holds no context:
    # hall 0.14 * 0.9, kitchen 0.02 * 0.3, three others 0.02 * 0.9: 0.186.
    beta = ctrl.observation_belief.marginal("target")
    assert beta["hall"] == pytest.approx(0.126 / 0.186, abs=1e-12)


def test_uncarried_context_is_dropped_at_not_detected(model: POMDP) -> None:
    ctrl = _hall_then_kitchen(False, model)
    # b is beta (the numbers of the test above), and b' = b.
    assert ctrl.belief.marginal("target")["hall"] == pytest.approx(
        0.126 / 0.186, abs=1e-12
    )
    np.testing.assert_array_equal(ctrl.acting_belief.p, ctrl.belief.p)


def test_a_repeated_context_is_counted_once(model: POMDP) -> None:
    ctrl = _hall_then_kitchen(True, model)
    p_q = p_q_cabinet_at_hall(model)
    bp = ctrl.observe("obs(hall,detected)", p_q, action="go(hall)")
    # beta after detected / not detected / detected: hall 0.7*0.9*0.7 = 0.441,
    # kitchen 0.1*0.3*0.1 = 0.003, three others 0.1*0.9*0.1 = 0.009; times
    # Pr(Q|V) once (1.2 at hall, 0.04 elsewhere): 0.5292, 0.00012, 3 * 0.00036.
    got = bp.marginal("target")
    assert got["hall"] == pytest.approx(0.5292 / 0.5304, abs=1e-12)
    assert got["kitchen"] == pytest.approx(0.00012 / 0.5304, abs=1e-12)
    # The same Pr(Q | V) again brings nothing new: b' equals b (the update of
    # the previous b', which holds that Pr(Q | V) once already).
    np.testing.assert_allclose(bp.p, ctrl.belief.p, atol=1e-14)


def test_bias_belief_errors_and_detected_labels(model: POMDP) -> None:
    labels = {model.observations.label(i) for i in detected_observations(model)}
    assert labels == {
        f"obs({v},detected)" for v in model.states.factor("target").values
    }
    b = Belief.initial(model)
    with pytest.raises(EngineError, match="no probability for location"):
        bias_belief(model, b, {"hall": 1.0})
    zero = dict.fromkeys(model.states.factor("target").values, 0.0)
    with pytest.raises(ModelError, match="zero weight"):
        bias_belief(model, b, zero)


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_bias_belief_names_the_location_of_a_non_finite_weight(model: POMDP, bad: float) -> None:
    # it blamed the belief ("non-finite probability (nan) at state
    # target=bathroom", not even the location given) and numpy warned
    p_q = {"kitchen": 0.1, "hall": bad, "living_room": 0.2, "bedroom": 0.1, "bathroom": 0.1}
    b = Belief.initial(model)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on the way
        with pytest.raises(EngineError, match=rf"^error: Pr\(Q \| V\) is {bad} at location `hall`"):
            bias_belief(model, b, p_q)
    with pytest.raises(EngineError, match=r"is -0.5 at location `bedroom`; expects a weight >= 0"):
        bias_belief(model, b, {**p_q, "hall": 0.5, "bedroom": -0.5})


def test_bias_belief_refuses_a_location_the_model_does_not_have(model: POMDP) -> None:
    # `garage` was ignored without a word
    p_q = dict.fromkeys(model.states.factor("target").values, 0.2)
    with pytest.raises(EngineError, match="probability for `garage`, which is not a location"):
        bias_belief(model, Belief.initial(model), {**p_q, "garage": 0.9})
    with pytest.raises(EngineError, match="Did you mean `hall`"):
        bias_belief(model, Belief.initial(model), {**p_q, "hal": 0.9})


def test_sarp_with_sarsop_reports_after_a_strong_detection(model: POMDP) -> None:
    from planners.solvers import solve

    policy = solve(model, "sarsop", timeout=5, seed=0).policy
    ctrl = SarpController(model, policy)
    # Whatever the first step (a move to the hall or a stay that looks at the
    # kitchen), feed a Detected at the hall after go(hall).
    ctrl.act()
    ctrl.reset()
    ctrl.observe(
        "obs(hall,detected)",
        p_q_cabinet_at_hall(model),
        action=model.actions.index("go(hall)"),
    )
    assert ctrl.act_label() == "report(hall)"
