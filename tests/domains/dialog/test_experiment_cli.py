"""`kbsdm experiment dialog` prints the tidy records the issue asks for."""

from __future__ import annotations

import json

import pytest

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


def _no_dialogs(monkeypatch) -> None:
    """Fail a test whose command would start the dialogs (a usage error must come first)."""
    def ran(*args, **kwargs):
        raise AssertionError("the dialogs ran")

    monkeypatch.setattr("domains.dialog.experiment.run", ran)
    monkeypatch.setattr("domains.dialog.experiment.model_sizes", ran)



@pytest.mark.parametrize(
    ("options", "message"),
    [
        # (before: caught after the solves and dialogs: "cannot cut 4 trials into 5 batches")
        (["--trials", "4", "--batches", "5"],
         "argument --batches: cannot cut 4 trials into 5 batches; give --batches 4 or fewer"),
        # (before: each accepted and ignored)
        (["--batches", "1"], "argument --batches: 1 batch reports no standard deviation"),
        (["--leaf", "qmdp"], "argument --leaf: configures the online planner, which "
         "--planner offline does not use; add --planner online or auto"),
        (["--width", "4"], "argument --width: configures the online planner"),
        (["--depth", "3"], "argument --depth: configures the online planner"),
        (["--simulations", "50"], "argument --simulations: configures the online planner"),
        (["--online-planner", "pomcp"], "argument --online-planner: configures the online"),
        (["--planner", "online", "--online-planner", "pomcp", "--depth", "3"],
         "argument --depth: is read by the lookahead planner only"),
        (["--planner", "auto", "--simulations", "50"],
         "argument --simulations: is read by the pomcp planner only"),
        (["--planner", "online", "--max-offline-states", "20"],
         "argument --max-offline-states: chooses between the offline and the online planner"),
        # (before: "offline policies only, not OnlinePolicy" after the sizes' setup)
        (["--planner", "online", "--online-planner", "pomcp", "--jobs", "2"],
         "argument --jobs: runs the KB sizes in parallel with the offline and lookahead "
         "planners only"),
        # (before: --models ran its model statistics and ignored each of these)
        (["--models", "--trials", "50"], "argument --models: prints each KB size's model "
         "statistics and runs no dialog, so --trials would be ignored"),
        (["--models", "--agents", "dual_track", "--plot", "P", "--jobs", "2"],
         "so --agents, --plot and --jobs would be ignored"),
        (["--models", "--batches", "3"], "so --batches would be ignored"),
        (["--models", "--share-unknown", "0.2"], "so --share-unknown would be ignored"),
    ],
)
def test_options_that_cannot_work_or_do_nothing_are_usage_errors(
        options, message, monkeypatch, capsys) -> None:
    _no_dialogs(monkeypatch)
    with pytest.raises(SystemExit) as info:
        main(["experiment", "dialog", "--kb-sizes", "5,10", *options])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "usage: kbsdm experiment dialog" in err and message in err


def test_the_shipped_dialog_commands_pass_the_option_checks() -> None:
    # every planner option where its planner reads it, as README, docs and
    # `experiment all` give them
    from domains.commands.experiment_dialog import usage_problem
    from engine.cli import build_parser

    for options in (
        "--trials 3000 --kb-sizes 17,26,37 --timeout 60 --policies D --batches 5 --json",
        "--kb-sizes 65,101 --trials 500 --planner online --batches 5 --json",
        "--kb-sizes 65 --trials 300 --planner online --width 8 --depth 3",
        "--kb-sizes 65 --trials 300 --planner online --width 8 --leaf offline --timeout 60",
        "--kb-sizes 65 --trials 100 --planner online --online-planner pomcp --simulations 300",
        "--kb-sizes 65,101 --models --planner online --online-planner pomcp --simulations 300",
        "--kb-sizes 17,101 --planner auto --leaf offline --max-offline-states 20 --jobs 2",
        "--kb-sizes 17,26 --trials 3 --batches 3",
    ):
        args = build_parser().parse_args(["experiment", "dialog", *options.split()])
        assert usage_problem(args) is None, options


def test_planner_help_names_the_default_online_planner(capsys) -> None:
    # (before: "the online POMCP planner", while --online-planner defaults to lookahead)
    with pytest.raises(SystemExit):
        main(["experiment", "dialog", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "an online planner (--online-planner: expectimax lookahead by default, or POMCP)" in text
    assert "the online POMCP planner" not in text
    # --models --json: model statistics, said so
    assert "with --models instead one model-statistics object per KB size (not a tidy record" in text


def test_models_report_what_each_size_planner_gives_under_auto(capsys) -> None:
    # (before: --planner auto printed the sizes only: no bounds, no planning time)
    argv = ["experiment", "dialog", "--kb-sizes", "5,10", "--models", "--planner", "auto",
            "--max-offline-states", "5", "--timeout", "0.2", "--json"]
    assert main(argv) == 0
    small, large = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert (small["kb_size"], small["dialog_states"], small["planner"]) == (5, 5, "offline")
    assert small["lower"] <= small["upper"] and small["solve_s"] > 0
    assert "plan_ms" not in small
    assert (large["kb_size"], large["dialog_states"], large["planner"]) == (10, 10, "online")
    assert large["plan_ms"] >= 0 and large["prepare_ms"] >= 0 and "lower" not in large


def test_repeated_kb_sizes_run_once(capsys) -> None:
    # (before: --kb-sizes 17,17 printed, recorded and plotted every 17 row twice)
    from domains.commands.experiment_dialog import kb_sizes

    assert kb_sizes("17,10,17,10") == [17, 10]
    assert main(["experiment", "dialog", "--kb-sizes", "10,10", "--models", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["kb_size"] for r in rows] == [10]
