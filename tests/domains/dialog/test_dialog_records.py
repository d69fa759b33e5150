"""The dialog experiment's tidy records: key order, the planner in the condition,
the batch standard deviations as metrics of their own (QA record findings)."""

from __future__ import annotations

import json

from domains.dialog.experiment import json_lines, run
from engine.cli import main
from planners.dialog import LookaheadPolicy, OnlinePolicy, PolicyCache, SizeSwitchPolicy

#: The record layout of domains/records.py, in the order every experiment prints it.
RECORD_KEYS = ["experiment", "agent", "condition", "metrics", "seed"]
METRIC_KEYS = ["mean", "ci_low", "ci_high", "n"]


def _printed(capsys, *options: str) -> list[dict]:
    argv = ["experiment", "dialog", "--trials", "2", "--kb-sizes", "5",
            "--agents", "dual_track", "--json", *options]
    assert main(argv) == 0
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


def _scripted(model, b) -> int:
    """Report the most likely request at once (a planner the records cannot name)."""
    items, recipients = b.marginal("item"), b.marginal("recipient")
    item, recipient = max(items, key=items.get), max(recipients, key=recipients.get)
    return model.actions.index(f"report(delivery,{item},{recipient})")


def test_dialog_json_prints_the_documented_key_order(capsys) -> None:
    # (before: sort_keys=True printed agent, condition, experiment, metrics, seed,
    # and ci_high, ci_low, mean, n in each metric)
    records = _printed(capsys, "--timeout", "0.5")
    assert records
    for r in records:
        assert list(r) == RECORD_KEYS
        assert list(r["condition"])[:2] == ["kb_size", "share_unknown"]
        assert all(list(m) == METRIC_KEYS for m in r["metrics"].values())
    lines = json_lines(run(2, 0, kb_sizes=(5,), agents=("fixed_n",),
                           policy=lambda _size: _scripted)).splitlines()
    assert [list(json.loads(line)) for line in lines] == [RECORD_KEYS]


def test_offline_records_name_the_planner_and_the_solver(capsys) -> None:
    # (before: {"kb_size": 5, "share_unknown": 0.5}, the same for every planner)
    for r in _printed(capsys, "--timeout", "0.5", "--solver", "pbvi"):
        assert r["condition"] == {"kb_size": 5, "share_unknown": 0.5,
                                  "planner": "offline", "solver": "pbvi", "timeout": 0.5}


def test_online_records_name_the_online_planner(capsys) -> None:
    (lookahead,) = _printed(capsys, "--planner", "online")
    assert lookahead["condition"] == {"kb_size": 5, "share_unknown": 0.5,
                                      "planner": "online", "online_planner": "lookahead",
                                      "depth": 2, "leaf": "report"}
    (pomcp,) = _printed(capsys, "--planner", "online", "--online-planner", "pomcp",
                        "--simulations", "5")
    assert pomcp["condition"]["planner"] == "online"
    assert pomcp["condition"]["online_planner"] == "pomcp" and "solver" not in pomcp["condition"]
    assert pomcp["condition"]["simulations"] == 5 and "depth" not in pomcp["condition"]
    assert lookahead["condition"] != pomcp["condition"]


def test_planner_condition_of_each_planner() -> None:
    from domains.dialog.experiment import planner_condition

    cache = PolicyCache("perseus", timeout=3.0)
    assert planner_condition(cache) == {"planner": "offline", "solver": "perseus",
                                        "timeout": 3.0}
    assert planner_condition(LookaheadPolicy()) == {"planner": "online",
                                                    "online_planner": "lookahead",
                                                    "depth": 2, "leaf": "report"}
    # the offline leaf reads the offline solve's bound: its solver and budget are recorded
    assert planner_condition(LookaheadPolicy(3, leaf="offline", width=4, offline=cache)) == {
        "planner": "online", "online_planner": "lookahead", "depth": 3, "leaf": "offline",
        "width": 4, "solver": "perseus", "timeout": 3.0}
    assert planner_condition(OnlinePolicy(5)) == {"planner": "online", "online_planner": "pomcp",
                                                  "simulations": 5}
    auto = SizeSwitchPolicy(cache, OnlinePolicy(5), 80)
    assert planner_condition(auto) == {"planner": "auto", "max_offline_states": 80,
                                       "online_planner": "pomcp", "simulations": 5,
                                       "solver": "perseus", "timeout": 3.0}
    assert planner_condition(_scripted) == {}  # a planner given as a plain function


def test_run_records_the_planner_of_each_size() -> None:
    (r,) = run(1, 0, kb_sizes=(5,), agents=("fixed_n",),
               policy=lambda _size: LookaheadPolicy(depth=1))
    assert r["condition"] == {"kb_size": 5, "share_unknown": 0.5,
                              "planner": "online", "online_planner": "lookahead",
                              "depth": 1, "leaf": "report"}
    (ablation,) = run(1, 0, kb_sizes=(5,), agents=("fixed_n",),
                      policy=lambda _size: LookaheadPolicy(depth=1),
                      overrides={"wh_accuracy_form": "code"})
    assert list(ablation["condition"]) == ["kb_size", "share_unknown", "planner",
                                           "online_planner", "depth", "leaf",
                                           "wh_accuracy_form"]


def test_batches_add_metrics_of_their_own_in_the_record_schema(capsys) -> None:
    # (before: --batches K added batch_std and batches inside every metric)
    (r,) = _printed(capsys, "--planner", "online", "--batches", "2")
    names = ["success", "qa_cost", "reward", "turns", "f1", "accuracy"]
    assert list(r["metrics"]) == [*names, *(f"{n}_batch_std" for n in names)]
    assert all(list(m) == METRIC_KEYS for m in r["metrics"].values())
    for n in names:
        sd = r["metrics"][f"{n}_batch_std"]
        assert sd["n"] == 2 and sd["mean"] >= 0 and sd["ci_low"] is None and sd["ci_high"] is None
