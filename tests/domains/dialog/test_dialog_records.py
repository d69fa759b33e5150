"""The dialog experiment's tidy records: key order, the planner in the condition,
the batch standard deviations as metrics of their own (QA record findings)."""

from __future__ import annotations

import json

from domains.dialog.experiment import json_lines, run
from engine.cli import main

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
