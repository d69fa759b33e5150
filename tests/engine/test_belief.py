"""Belief and the Bayes filter, checked against hand-derived Tiger posteriors."""

from __future__ import annotations

import numpy as np
import pytest

from engine.belief import Belief, observation_probability, predict, update
from engine.errors import ImpossibleObservation, ModelError
from engine.model import explicit_pomdp
from engine.spaces import Factor, Space


def _tiger():
    return explicit_pomdp(
        states=["tiger-left", "tiger-right"], actions=["listen", "open-left", "open-right"],
        observations=["obs-left", "obs-right"],
        transition=np.array([np.eye(2), np.full((2, 2), 0.5), np.full((2, 2), 0.5)]),
        observation=np.array([[[0.85, 0.15], [0.15, 0.85]], np.full((2, 2), 0.5), np.full((2, 2), 0.5)]),
        reward=np.array([[-1.0, -1.0], [-100.0, 10.0], [10.0, -100.0]]), discount=0.95,
    )


def test_tiger_listen_posteriors_by_hand() -> None:
    m = _tiger()
    b = Belief.initial(m)
    # Bayes: 0.85 * 0.5 / (0.85 * 0.5 + 0.15 * 0.5) = 0.85
    b1 = update(m, b, 0, 0)
    np.testing.assert_allclose(b1.p, [0.85, 0.15])
    assert observation_probability(m, b, 0, 0) == pytest.approx(0.5)
    # twice: 0.85^2 / (0.85^2 + 0.15^2) = 0.7225 / 0.745
    b2 = update(m, b1, 0, 0)
    np.testing.assert_allclose(b2.p[0], 0.7225 / 0.745)
    # opposite observations cancel
    np.testing.assert_allclose(update(m, b1, 0, 1).p, [0.5, 0.5])
    # opening a door resets the belief to uniform
    np.testing.assert_allclose(predict(m, b2, 1), [0.5, 0.5])


def test_impossible_observation_raises() -> None:
    m = explicit_pomdp(
        states=["a", "b"], actions=["look"], observations=["x", "y"],
        transition=np.eye(2)[None], observation=np.array([[[1.0, 0.0], [0.0, 1.0]]]),
        reward=np.zeros((1, 2)), discount=0.9,
    )
    b = Belief.from_mapping(m.states, {"a": 1.0})
    assert observation_probability(m, b, 0, 1) == 0.0
    with pytest.raises(ImpossibleObservation, match="observation `y` is impossible after action `look`"):
        update(m, b, 0, 1)


def test_belief_queries() -> None:
    s = Space.product([Factor("item", ("coffee", "tea")), Factor("person", ("alice", "bob"))],
                      specials=("term",))
    b = Belief(s, [0.1, 0.2, 0.3, 0.3, 0.1])
    assert b.marginal("item") == pytest.approx({"coffee": 0.3, "tea": 0.6})  # term's 0.1 left out
    assert b.probability("item=tea, person=alice") == pytest.approx(0.3)
    assert b.top(1)[0][1] == pytest.approx(0.3)
    assert Belief.uniform(s).entropy(base=5) == pytest.approx(1.0)
    with pytest.raises(ModelError, match="not a probability distribution"):
        Belief(s, [0.5, 0.5, 0.5, 0.0, 0.0])
    with pytest.raises(ModelError, match="belief must have shape"):
        Belief(s, [1.0])


def test_a_belief_with_nan_is_refused() -> None:
    # NaN passed both the sign and the sum test; the controller then acted on it
    m = _tiger()
    with pytest.raises(ModelError, match="non-finite probability \\(nan\\) at state `tiger-left`"):
        Belief(m.states, [np.nan, np.nan])
    with pytest.raises(ModelError, match="at state `tiger-right`"):
        Belief(m.states, [0.5, np.inf])
