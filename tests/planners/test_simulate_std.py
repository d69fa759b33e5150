"""``kbsdm simulate --episodes 1 --json``: the std of one return is undefined, null like
its interval (it said 0.0 while ci95 and half_width were null)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from tiger_model import tiger

from engine.cli import main
from engine.formats import save_model
from planners.policy import AlphaVectorPolicy
from planners.simulate import simulate


def test_one_episode_has_no_std() -> None:
    model = tiger()
    listen = AlphaVectorPolicy.for_model(model, [[0.0, 0.0]], [0])
    one = simulate(model, listen, episodes=1, steps=5, seed=0)
    assert math.isnan(one.std) and math.isnan(one.half_width)
    two = simulate(model, listen, episodes=2, steps=5, seed=0)
    assert two.std == 0.0  # both listen 5 steps: equal returns


def test_json_of_one_episode_says_null(tmp_path: Path, capsys) -> None:
    model_path = tmp_path / "tiger.pomdp"
    save_model(tiger(), model_path)
    policy = tmp_path / "pol.npz"
    assert main(["solve", str(model_path), "--solver", "qmdp", "-o", str(policy), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["simulate", str(model_path), str(policy), "--episodes", "1", "--steps", "5",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["std"] is None and out["half_width"] is None and out["ci95"] == [None, None]
