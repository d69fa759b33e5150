"""Cost at equal success (domains.search.frontier), on hand-made operating points."""

from __future__ import annotations

import numpy as np
import pytest

from domains.search.frontier import cost_at_success, frontier_rows, paired_bootstrap


def test_cost_at_success_interpolates_the_lower_hull() -> None:
    # (success, cost).  By hand: at 0.7 the mixture of the first and third
    # point (q = 0.5) costs 36, below the middle point's 40; at 0.9 the mix of
    # (0.8, 42) and (0.95, 70) with q = 2/3 costs 42 + 28 * 2/3.
    pts = [(0.6, 30.0), (0.7, 40.0), (0.8, 42.0), (0.95, 70.0)]
    assert cost_at_success(pts, 0.7) == pytest.approx(36.0)
    assert cost_at_success(pts, 0.9) == pytest.approx(42.0 + 28.0 * 2 / 3)
    assert cost_at_success(pts, 0.5) == pytest.approx(30.0)  # the cheapest point that reaches it
    assert cost_at_success(pts, 0.8) == pytest.approx(42.0)
    assert cost_at_success(pts, 0.96) is None  # no mixture succeeds that often


def _outcomes() -> dict:
    # Two stakes, one room, four trials.  SARP: stake 1 costs 10 and hits 2 of 4,
    # stake 2 costs 30 and hits 4 of 4.  CORPP at stake 1: cost 25, hits 3 of 4.
    # By hand: SARP at success 0.75 mixes the two with q = 0.5: cost 20, so it
    # saves 5 against CORPP.
    h = np.array
    return {
        ("sarp", "kitchen", 1): (h([10.0] * 4), h([1.0, 1.0, 0.0, 0.0])),
        ("sarp", "kitchen", 2): (h([30.0] * 4), h([1.0] * 4)),
        ("corpp", "kitchen", 1): (h([25.0] * 4), h([1.0, 1.0, 1.0, 0.0])),
        ("corpp", "kitchen", 2): (h([40.0] * 4), h([1.0] * 4)),
    }


def test_frontier_rows_by_hand() -> None:
    rows = frontier_rows(_outcomes(), [1, 2], ["kitchen"], baselines=("corpp",))
    first = next(r for r in rows if r["room"] == "kitchen" and r["stake"] == 1)
    assert first["success"] == pytest.approx(0.75)
    assert first["sarp_cost"] == pytest.approx(20.0)
    assert first["saving"] == pytest.approx(5.0)
    second = next(r for r in rows if r["room"] == "kitchen" and r["stake"] == 2)
    assert second["sarp_cost"] == pytest.approx(30.0) and second["saving"] == pytest.approx(10.0)
    pooled = [r for r in rows if r["room"] == "all"]
    assert [r["saving"] for r in pooled] == pytest.approx([5.0, 10.0])  # one room: the same


def test_paired_bootstrap_is_seeded_and_brackets_the_estimate() -> None:
    a = paired_bootstrap(_outcomes(), [1, 2], ["kitchen"], 200, 0, baselines=("corpp",))
    b = paired_bootstrap(_outcomes(), [1, 2], ["kitchen"], 200, 0, baselines=("corpp",))
    assert [r["saving_ci"] for r in a] == [r["saving_ci"] for r in b]
    # stake 2: CORPP always hits at 40; SARP's stake-2 policy always hits at 30,
    # and in a replicate whose draw holds only stake 1's hits its 10 suffices:
    # the saving lies between 10 and 30
    second = next(r for r in a if r["room"] == "kitchen" and r["stake"] == 2)
    lo2, hi2 = second["saving_ci"]
    assert lo2 == pytest.approx(10.0) and 10.0 <= hi2 <= 30.0
    first = next(r for r in a if r["room"] == "kitchen" and r["stake"] == 1)
    lo, hi = first["saving_ci"]
    assert lo <= first["saving"] <= hi and lo < hi


def test_cli_rejects_bad_stakes(capsys) -> None:
    from domains.search.frontier import main

    assert main(["--stakes", "seventy"]) == 1
    assert "--stakes must be integers" in capsys.readouterr().err
    assert main(["--stakes", "0,100"]) == 1
    assert "1..1000" in capsys.readouterr().err


def test_cli_runs_on_the_shared_data(tmp_path, capsys) -> None:
    import json
    from pathlib import Path

    from domains.search.data import SUBDIR
    from domains.search.frontier import main

    shared = Path(__file__).resolve().parents[3].parent / "shared" / "data"
    if not (shared / SUBDIR).is_dir():
        pytest.skip("../shared/data/sarp_scene_graphs is absent")
    out = tmp_path / "rows.jsonl"
    argv = ["--trials", "4", "--stakes", "70,100", "--timeout", "0.3", "--rooms", "kitchen",
            "--bootstrap", "5", "--data", str(shared), "--json", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "| kitchen | sarp |" in printed and "SARP cost at that success" in printed
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    # kitchen and all, two baselines, two stakes
    assert len(rows) == 8 and {r["stake"] for r in rows} == {70, 100}
    for r in rows:
        if r["sarp_cost"] is not None:
            assert r["saving"] == pytest.approx(r["cost"] - r["sarp_cost"])
