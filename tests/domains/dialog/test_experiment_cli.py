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
    import pytest

    with pytest.raises(SystemExit) as info:
        main(["experiment", "dialog", "--kb-sizes", "ten"])
    assert info.value.code == 2
    assert "argument --kb-sizes: must be comma-separated" in capsys.readouterr().err


def test_experiment_dialog_planner_options() -> None:
    import argparse

    from domains.commands.experiment_dialog import add_arguments, make_policy
    from planners.dialog import (
        LookaheadPolicy,
        OnlinePolicy,
        PolicyCache,
        SizeSwitchPolicy,
    )

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    online = make_policy(parser.parse_args(["--planner", "online", "--depth", "3"]))
    assert isinstance(online, LookaheadPolicy)
    assert (online.depth, online.leaf, online.width) == (3, "report", None)
    narrow = make_policy(parser.parse_args(["--planner", "online", "--width", "4"]))
    assert narrow.width == 4
    pomcp = ["--planner", "online", "--online-planner", "pomcp", "--simulations", "7"]
    assert make_policy(parser.parse_args(pomcp)).n_simulations == 7
    assert isinstance(make_policy(parser.parse_args(pomcp)), OnlinePolicy)
    auto = make_policy(parser.parse_args(["--planner", "auto", "--leaf", "offline"]))
    assert isinstance(auto, SizeSwitchPolicy) and auto.max_offline_states == 80
    assert isinstance(auto.offline, PolicyCache) and auto.online.offline is auto.offline
    assert isinstance(make_policy(parser.parse_args([])), PolicyCache)
