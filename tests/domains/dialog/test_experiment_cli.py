"""`kbsdm experiment dialog` prints the tidy records the issue asks for."""

from __future__ import annotations

import json

from engine.cli import main


def test_experiment_dialog_json_lines(capsys) -> None:
    argv = ["experiment", "dialog", "--trials", "2", "--kb-sizes", "10"]
    status = main([*argv, "--timeout", "1", "--wh-accuracy", "code", "--json"])
    assert status == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    agents = [r["agent"] for r in records]
    assert agents == ["dual_track", "baseline_1", "baseline_2", "fixed_n"]
    for r in records:
        assert r["experiment"] == "dialog" and r["seed"] == 0
        assert r["condition"]["kb_size"] == 10
        assert r["condition"]["wh_accuracy_form"] == "code"  # the ablation is recorded
        names = {"f1", "success", "qa_cost", "reward", "accuracy", "turns"}
        assert set(r["metrics"]) == names
        for m in r["metrics"].values():
            assert m["n"] == 2 and m["ci_low"] <= m["mean"] <= m["ci_high"]


def test_experiment_dialog_rejects_bad_sizes(capsys) -> None:
    assert main(["experiment", "dialog", "--kb-sizes", "ten"]) == 1
    assert "--kb-sizes must be integers" in capsys.readouterr().err
