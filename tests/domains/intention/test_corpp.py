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


def test_a_figure_that_cannot_be_written_loses_no_result(tmp_path, capsys, monkeypatch) -> None:
    """QA 23: `experiment corpp --plot /proc/foo` ran every trial, then printed
    only the error: no table, no records.  Now both come first."""
    import json

    import domains.intention.plots as plots
    from engine.cli import main

    def refuse(path, *a, **k):
        raise OSError(2, "No such file or directory", str(path))

    monkeypatch.setattr(plots, "strategy_bars", refuse)
    for extra in ([], ["--json"]):
        assert main(["experiment", "corpp", "--trials", "3", "--seed", "0", "--timeout", "5",
                     "--plot", str(tmp_path / "fig"), *extra]) == 1
        out, err = capsys.readouterr()
        assert "error: cannot" in err and "No such file or directory" in err
        if extra:
            assert [json.loads(line)["agent"] for line in out.splitlines()] == list(STRATEGIES)
        else:
            assert "L+R+P" in out and "F1" in out


def _kb_with_generated_rates(tmp_path):
    """A copy of kb/intention with a learned.plog of rates 63/63 and 7/60 (the seed-0 run)."""
    import shutil

    from domains.intention.knowledge import write_learned
    from planners.intention_learning import ConfusionMatrix

    kb = tmp_path / "intention"
    shutil.copytree(shipped_kb("intention"), kb)
    write_learned(kb, ConfusionMatrix(np.array([[63, 0], [7, 53]])))
    return kb


def test_corpp_names_the_classifier_rules_it_simulated(tmp_path, capsys) -> None:
    # A learned.plog in kb/intention (kbsdm learn-intention --write-kb kb/intention) replaces
    # classifier.plog's hand-set 76/100 and 29/100 and changes every CORPP number, while
    # the output said only "the confusion rates in the knowledge files".
    from engine.cli import main

    assert main(["experiment", "corpp", "--trials", "2", "--seed", "1", "--timeout", "5"]) == 0
    out = capsys.readouterr().out
    assert "classifier.plog (hand-set):" in out
    assert "pr(classifier=one | intention=interested) = 76/100" in out
    assert "pr(classifier=one | intention=not_interested) = 29/100" in out
    assert "learned.plog" not in out
    kb = _kb_with_generated_rates(tmp_path)
    assert main(["experiment", "corpp", "--trials", "2", "--seed", "1", "--timeout", "5",
                 "--kb", str(kb)]) == 0
    out = capsys.readouterr().out
    assert f"{kb / 'learned.plog'} (generated):" in out
    assert "pr(classifier=one | intention=interested) = 63/63" in out
    assert "pr(classifier=one | intention=not_interested) = 7/60" in out
    assert "It replaces classifier.plog's hand-set rates" in out and "76/100" in out
    assert "delete it to go back to them" in out
    # --json: the records on stdout, the rules on stderr; the result carries them
    assert main(["experiment", "corpp", "--trials", "2", "--seed", "1", "--timeout", "5",
                 "--kb", str(kb), "--json"]) == 0
    captured = capsys.readouterr()
    assert "learned.plog (generated by kbsdm learn-intention)" in captured.err
    assert "63/63" not in captured.out
    result = run_corpp(kb, trials=1, seed=0, solver_timeout=5)
    assert result.classifier["generated"] and result.to_dict()["classifier"]["files"] == [
        str(kb / "learned.plog")]


def test_cost_interval_is_clipped_at_zero() -> None:
    # 4 trials, seed 0: L+R+P's costs give mean - half-width < 0 (the unclipped
    # Student-t interval of the table's ±), but no trial costs below 0
    result = run_corpp(shipped_kb("intention"), trials=4, seed=0)
    for s in result.scores:
        m = result.metrics[s.strategy]["cost"]
        assert m["ci_low"] >= 0.0 and m["mean"] == pytest.approx(s.cost_mean)
    lrp = result.score("L+R+P")
    assert lrp.cost_mean - lrp.cost_ci < 0.0
    assert result.metrics["L+R+P"]["cost"]["ci_low"] == 0.0


def test_one_trial_prints_no_interval(capsys) -> None:
    # `experiment corpp --trials 1` printed `0.00 ± 0.00`, a certain-looking result
    from engine.cli import main

    assert main(["experiment", "corpp", "--trials", "1", "--seed", "0", "--timeout", "2"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.strip().startswith("L ")]
    assert rows and "(n=1)" in rows[0] and "±" not in rows[0]
