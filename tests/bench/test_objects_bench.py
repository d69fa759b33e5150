"""bench/objects.py: the data's behaviour costs reach the KB; CPU s leaves out the QMDP baseline."""

from __future__ import annotations

import json
import time
from types import SimpleNamespace

import pytest

import planners.objects
import planners.solvers
from bench import objects as bench_objects



def _fake_model(*args, **kwargs):
    return SimpleNamespace(states=range(13), actions=range(11), observations=range(19))


def test_learned_kb_gets_the_data_costs(sinapov14_dir, monkeypatch, capsys) -> None:
    seen: list[dict] = []
    real = planners.objects.write_learned

    def spy(folder, counts, **kw):
        seen.append(kw)
        return real(folder, counts, **kw)

    def no_build(*a, **k):
        raise RuntimeError("stop before solving")

    monkeypatch.setattr(planners.objects, "write_learned", spy)
    monkeypatch.setattr(planners.objects, "build", no_build)
    assert bench_objects.main(["--predicates", "2", "--irrelevant", "--json", "--data", str(sinapov14_dir.parent)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["meta"]["costs"] == "the data's action_costs.txt"
    assert len(seen) == 2
    for kw in seen:
        assert kw["costs"] == {
            "grasp": 4.5, "lift": 2.6, "look": 0.5, "drop": 2.6,
            "poke": 4.1, "push": 4.5, "shake": 3.8, "tap": 4.2,
        }
        assert kw["dataset"] == "sinapov14"


def test_cpu_seconds_leave_out_the_qmdp_baseline(monkeypatch, capsys) -> None:
    def fake_solve(model, solver, **kw):
        if solver == "qmdp":  # burn 0.4 s of CPU in the baseline only
            end = time.process_time() + 0.4
            while time.process_time() < end:
                pass
        return SimpleNamespace(lower=1.0, upper=1.0)

    monkeypatch.setattr(planners.objects, "build", _fake_model)
    monkeypatch.setattr(planners.solvers, "solve", fake_solve)
    args = ["--predicates", "1", "--irrelevant", "--json", "--data", "/nonexistent"]
    assert bench_objects.main(args) == 0
    (row,) = json.loads(capsys.readouterr().out)["rows"]
    assert row["cpu_s"] < 0.3
