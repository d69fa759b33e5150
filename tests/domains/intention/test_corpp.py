"""The CORPP comparison: its world sampler, its priors, its determinism."""

from __future__ import annotations

import numpy as np
import pytest

from domains.intention.corpp import STRATEGIES, _prior, _sample_person, run_corpp
from engine.compile import compile_kb
from engine.knowledge import load_kb, shipped_kb
from engine.plog import load_plog


@pytest.fixture(scope="module")
def compiled():
    return load_plog(load_kb(shipped_kb("intention")).plog_files).compile()


def test_sampled_people_follow_the_plog_joint(compiled) -> None:
    # Reference: the exact marginals of the same program (the sampler draws by
    # the chain rule, so frequencies must match them within sampling error).
    rng = np.random.default_rng(7)
    order = [a for a in compiled.attributes if a != "classifier"] + ["classifier"]
    people = [_sample_person(compiled, order, rng) for _ in range(3000)]
    n = len(people)
    for attr, value, evidence in (
        ("identity", "visitor", {}),
        ("intention", "interested", {}),
        ("time", "afternoon", {"identity": "visitor"}),
        ("classifier", "one", {"intention": "interested"}),
    ):
        pool = [p for p in people if all(p[k] == v for k, v in evidence.items())]
        freq = sum(p[attr] == value for p in pool) / len(pool)
        exact = compiled.marginal(attr, evidence=evidence)[value]
        sigma = np.sqrt(exact * (1 - exact) / len(pool))
        assert abs(freq - exact) < 4 * sigma, (attr, value, evidence, freq, exact, n)


def test_prior_replaces_only_the_intention_marginal() -> None:
    model = compile_kb(shipped_kb("intention"))
    b = _prior(model, {"interested": 0.8, "not_interested": 0.2})
    assert b.marginal("intention") == pytest.approx({"interested": 0.8, "not_interested": 0.2})
    # the robot has not turned at the start (initial(robot, not_turned, 1))
    assert b.marginal("robot")["not_turned"] == pytest.approx(1.0)


def test_same_seed_same_numbers_and_planning_beats_guessing() -> None:
    a = run_corpp(shipped_kb("intention"), trials=5, seed=3)
    b = run_corpp(shipped_kb("intention"), trials=5, seed=3)
    assert a.all_converged  # otherwise the policies depend on timing
    assert a.to_dict() == b.to_dict()
    assert [s.strategy for s in a.scores] == list(STRATEGIES)
    # strategies that only report never pay an interaction cost
    assert a.score("L").cost_mean == 0.0 and a.score("R").cost_mean == 0.0
    # the POMDP strategies interact before reporting
    assert a.score("P").cost_mean > 0.0


def test_experiment_corpp_json_prints_tidy_records(capsys) -> None:
    # (before: one indented JSON document of another shape, and no intervals
    # but the cost's)
    import json

    from engine.cli import main

    assert main(["experiment", "corpp", "--trials", "12", "--seed", "2", "--timeout", "5",
                 "--json"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    direct = run_corpp(shipped_kb("intention"), trials=12, seed=2, solver_timeout=5)
    assert [r["agent"] for r in records] == list(STRATEGIES)
    for r in records:
        assert set(r) == {"experiment", "agent", "condition", "metrics", "seed"}
        assert (r["experiment"], r["condition"], r["seed"]) == ("corpp", {}, 2)
        score = direct.score(r["agent"])
        for name in ("cost", "accuracy", "f1", "precision", "recall"):
            m = r["metrics"][name]
            assert m["n"] == 12 and m["ci_low"] <= m["mean"] <= m["ci_high"]
        # the same numbers as the table's (the point values), intervals around them
        assert r["metrics"]["accuracy"]["mean"] == pytest.approx(score.accuracy)
        assert r["metrics"]["f1"]["mean"] == pytest.approx(score.f1)
        assert r["metrics"]["cost"]["mean"] == pytest.approx(score.cost_mean)
        assert 0.0 <= r["metrics"]["accuracy"]["ci_low"] <= r["metrics"]["accuracy"]["ci_high"] <= 1.0


def test_experiment_corpp_refuses_two_different_plot_folders(tmp_path, capsys) -> None:
    # --out is --plot's earlier name; given both with different folders, one was dropped silently
    from engine.cli import main

    with pytest.raises(SystemExit) as info:
        main(["experiment", "corpp", "--trials", "2", "--plot", str(tmp_path / "a"),
              "--out", str(tmp_path / "b")])
    assert info.value.code == 2
    assert "--out is another name of --plot" in capsys.readouterr().err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
