"""Every ``--json`` output is strict JSON (engine/commands/_json.py, QA D15)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from tiger_model import tiger

from engine.cli import main
from engine.commands._json import dumps, finite_or_none, write_lines
from engine.formats import save_model


def strict_loads(text: str):
    """json.loads that refuses NaN / Infinity, as strict parsers (jq) do."""

    def refuse(constant: str):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def test_non_finite_numbers_become_null() -> None:
    value = {
        "a": math.nan,
        "b": [np.float64(np.inf), np.float32(1.5), np.int64(3), True, None],
        "c": (1, -math.inf),
        "d": np.array([1.0, np.nan]),
    }
    assert finite_or_none(value) == {
        "a": None, "b": [None, 1.5, 3, True, None], "c": [1, None], "d": [1.0, None]
    }
    assert strict_loads(dumps(value))["c"] == [1, None]


def test_write_lines_is_strict(tmp_path: Path) -> None:
    out = tmp_path / "r.jsonl"
    with out.open("w") as fh:
        write_lines([{"mean": 1.0, "ci": [math.nan, math.nan]}], fh)
    assert [strict_loads(line) for line in out.read_text().splitlines()] == [
        {"mean": 1.0, "ci": [None, None]}
    ]


def test_simulate_one_episode_json_is_valid(tmp_path: Path, capsys) -> None:
    """One episode has no confidence interval: null, not NaN."""
    model = tmp_path / "tiger.pomdp"
    save_model(tiger(), model)
    policy = tmp_path / "tiger.npz"
    assert main(["solve", str(model), "--quiet", "-o", str(policy)]) == 0
    capsys.readouterr()
    assert main(["simulate", str(model), str(policy), "--episodes", "1", "--json"]) == 0
    report = strict_loads(capsys.readouterr().out)
    assert report["episodes"] == 1 and report["ci95"] == [None, None]
    assert report["half_width"] is None and math.isfinite(report["mean"])
