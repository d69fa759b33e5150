"""simulate() names a bad seed, model or episode count (QA16b #6)."""

from __future__ import annotations

import numpy as np
import pytest
from tiger_model import tiger

from engine.errors import EngineError
from planners.policy import AlphaVectorPolicy
from planners.simulate import simulate


@pytest.fixture
def setup():
    m = tiger()
    return m, AlphaVectorPolicy.for_model(m, [[0.0, 0.0]], [0])  # always listen


@pytest.mark.parametrize("seed", [-1, 1.5, True, "0", [1, -2]])
def test_a_bad_seed_is_named(setup, seed) -> None:
    m, pol = setup
    with pytest.raises(EngineError, match=r"seed must be a whole number at least 0"):
        simulate(m, pol, episodes=1, steps=3, seed=seed)


def test_good_seeds_still_work(setup) -> None:
    m, pol = setup
    # always listening for 3 steps earns -1 - .95 - .95**2 (hand-computed)
    want = -(1 + 0.95 + 0.95**2)
    for seed in (0, np.int64(4), [1, 2], np.random.default_rng(0), None):
        assert simulate(m, pol, episodes=1, steps=3, seed=seed).mean == pytest.approx(want)


@pytest.mark.parametrize("model", ["Tiger.pomdp", 3, None])
def test_a_model_that_is_no_model_is_named(setup, model) -> None:
    _, pol = setup
    with pytest.raises(EngineError, match=r"cannot simulate in a `\w+`: expects a POMDP"):
        simulate(model, pol, episodes=1, steps=3)


def test_a_model_path_gets_a_hint(setup) -> None:
    _, pol = setup
    with pytest.raises(EngineError, match=r"load_model") as info:
        simulate("Tiger.pomdp", pol, episodes=1, steps=3)
    assert "cannot simulate in a `str`" in str(info.value)


@pytest.mark.parametrize(("kw", "message"), [
    ({"episodes": 2.5}, r"episodes must be a whole number, actual `2.5`"),
    ({"episodes": 2, "steps": 2.5}, r"steps must be a whole number, actual `2.5`"),
    ({"episodes": True}, r"episodes must be a whole number, actual `True`"),
])
def test_counts_must_be_whole_numbers(setup, kw, message) -> None:
    m, pol = setup
    kw.setdefault("steps", 3)
    with pytest.raises(EngineError, match=message):
        simulate(m, pol, **kw)
