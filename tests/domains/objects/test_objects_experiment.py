"""Query sampling and small runs of the object experiment (synthetic data: seconds)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from domains.objects.experiment import _describe, run_objects, world_from
from domains.objects.synthetic import make_dataset
from planners.objects import KB_DIR

VALUES = [
    ["heavy", "light", "medium"],
    ["blue", "brown", "green"],
    ["beans", "glass", "rice", "screws"],
]


def test_descriptions_match_the_object_in_about_half_the_trials():
    rng = np.random.default_rng(0)
    own = "light_blue_rice"
    hits = 0
    for _ in range(2000):
        desc = _describe(own, 2, rng, VALUES)
        assert len(desc) == 2 and len(set(desc)) == 2
        hits += set(desc) <= set(own.split("_"))
    # P(match) = 1/2 by construction; 2000 draws: sd = 0.011, so within 0.45..0.55
    assert 0.45 <= hits / 2000 <= 0.55


def test_same_seed_same_descriptions():
    a = [
        _describe("heavy_green_glass", 3, np.random.default_rng(7), VALUES)
        for _ in range(3)
    ]
    b = [
        _describe("heavy_green_glass", 3, np.random.default_rng(7), VALUES)
        for _ in range(3)
    ]
    assert a == b


# 16 synthetic objects (>= 5 positive and 5 negative per predicate, the Thomason16
# query rule), 3 trials each, 2 folds: the learning is a few small SVMs.
def _data():
    return make_dataset(
        name="thomason16",
        predicates=("blue", "heavy"),
        contexts=(("look", "color"), ("lift", "haptics")),
        n_objects=16,
        n_trials=3,
        separation=2.5,
        seed=3,
    )


def _run(tmp: Path, seed: int, **kw):
    w = world_from(_data(), tmp, np.random.default_rng([seed, 0]), n_folds=2, seed=seed)
    recs = run_objects(
        "thomason16",
        tmp,
        trials=3,
        properties=1,
        seed=seed,
        world=w,
        agents=("momdp", "predefined_plus", "random"),
        timeout=20.0,
        gap=5.0,
        **kw,
    )
    return w, recs


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return (
        _run(tmp_path_factory.mktemp("a"), 0),
        _run(tmp_path_factory.mktemp("b"), 0),
    )


def _numbers(recs):
    # policy_seconds is a wall-clock measurement: the rest must repeat exactly
    return [
        (r["agent"], {k: v for k, v in r["metrics"].items() if k != "policy_seconds"})
        for r in recs
    ]


def test_same_seed_same_numbers(runs):
    (_, a), (_, b) = runs
    assert _numbers(a) == _numbers(b)
    # every policy reached the gap well inside the limit (so none depends on speed)
    assert a[0]["metrics"]["policy_seconds"]["ci_high"] < 20.0


def test_solving_in_worker_processes_gives_the_same_numbers(runs, tmp_path):
    # the queries' models are solved by two workers (planners.solvers.parallel)
    # on the work clock: the same policies, so the same trials
    (_, a), _ = runs
    _, c = _run(tmp_path, 0, jobs=2)
    assert _numbers(c) == _numbers(a)


def test_records_are_tidy(runs):
    _, recs = runs[0]
    assert [r["agent"] for r in recs] == ["momdp", "predefined_plus", "random"]
    for r in recs:
        assert r["experiment"] == "objects" and r["seed"] == 0
        assert r["condition"] == {
            "dataset": "thomason16",
            "properties": 1,
            "irrelevant": 0,
        }
        for m in ("cost", "accuracy", "reward"):
            s = r["metrics"][m]
            assert s["n"] == 3 and s["ci_low"] <= s["mean"] <= s["ci_high"]
        assert 0.0 <= r["metrics"]["accuracy"]["mean"] <= 1.0


def test_held_out_objects_are_in_no_count(runs):
    w, _ = runs[0]
    from engine.compile.ground import ground_program  # noqa: F401  (the KB loads)

    for f, fold in w.learned.items():
        assert fold.kb[0] == KB_DIR
        text = (fold.kb[1] / "learned.lp").read_text()
        held = w.folds[f]
        assert f"% held_out: {' '.join(held)}" in text
        # every (behaviour, predicate) counts exactly the training objects' trials:
        # (16 - held) objects x 3 trials; a held-out object's trials would add 3 each
        for line in text.splitlines():
            if line.startswith("confusion("):
                n = [int(x) for x in line[:-2].split(",")[2:]]
                assert sum(n) == (16 - len(held)) * 3, line


def test_intervals_stay_in_the_range_a_trial_can_reach(sinapov14_dir):
    # QA: 4 trials gave the MOMDP's reward 30.700 [-141.965, 203.365], above the +100 a
    # Sinapov14 trial can earn at most (the report reward: every behaviour costs), and
    # cost intervals reached below 0.  They are clipped to domains.objects.baselines.
    # trial_bounds of the condition's models: cost in [0, ...], reward in [..., 100].
    data = sinapov14_dir.parent
    recs = run_objects("sinapov14", data, trials=4, properties=2, seed=5, timeout=1.0,
                       perception="shipped")
    clipped = 0
    for r in recs:
        cost, reward = r["metrics"]["cost"], r["metrics"]["reward"]
        assert 0.0 <= cost["ci_low"] <= cost["mean"] <= cost["ci_high"]
        assert -20000.0 <= reward["ci_low"] <= reward["mean"] <= reward["ci_high"] <= 100.0
        clipped += reward["ci_high"] == 100.0
    assert clipped >= 1  # (the MOMDP's, at least: 203.365 unclipped)
    momdp = next(r for r in recs if r["agent"] == "momdp")["metrics"]
    assert momdp["policy_seconds"]["ci_low"] >= 0.0


def test_a_random_baseline_draws_a_stream_of_its_own(tmp_path, monkeypatch):
    # QA round 4: the random baselines were seeded with the trial's seed, the
    # same integer as the world's generator, so Random's choices were the
    # world's uniforms.  Capture both generators as run_objects makes them and
    # compare their first draws (equal streams give equal draws).
    import copy

    import domains.objects.experiment as ex

    agent_rngs, world_rngs = [], []
    make_agent, run_trial = ex.make_agent, ex.run_trial

    def spy_agent(name, *a, **kw):
        if name == "random":
            agent_rngs.append(np.random.default_rng(kw["seed"]))
        return make_agent(name, *a, **kw)

    def spy_trial(model, agent, truth, rng):
        if type(agent).__name__ == "Random":
            world_rngs.append(copy.deepcopy(rng))
        return run_trial(model, agent, truth, rng=rng)

    monkeypatch.setattr(ex, "make_agent", spy_agent)
    monkeypatch.setattr(ex, "run_trial", spy_trial)
    _run(tmp_path, 0)
    assert len(agent_rngs) == len(world_rngs) == 3  # one random agent per trial
    for agent_rng, world_rng in zip(agent_rngs, world_rngs, strict=True):
        assert not np.array_equal(agent_rng.random(8), world_rng.random(8))


def test_more_folds_than_objects_is_an_error_not_empty_folds(tmp_path):
    """QA 23: `--folds 40` on Sinapov14's 36 objects ran with 4 empty folds."""
    from engine.errors import EngineError

    d = _data()
    n = len(d.objects)
    assert len(world_from(d, tmp_path, np.random.default_rng(0), n_folds=n).folds) == n
    with pytest.raises(EngineError, match=rf"{n + 1} folds of the {n} objects") as err:
        world_from(d, tmp_path, np.random.default_rng(0), n_folds=n + 1)
    assert err.value.hint == f"give --folds {n} or fewer"
    # (the shipped counts use one fold: --folds plays no part there)
    assert len(world_from(d, tmp_path, np.random.default_rng(0), n_folds=n + 1,
                          perception="shipped").folds) == 1
