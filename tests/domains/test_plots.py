"""The shared figure helper of domains/plots.py and the plots built on it."""

from __future__ import annotations

import pytest

from domains.intention.plots import batch_lines, grouped_bars, strategy_bars
from domains.objects.plots import agents_figure, super_figure
from domains.plots import bar_chart, figure, pyplot

PNG = b"\x89PNG\r\n\x1a\n"


def _rec(agent, cond, **metrics):
    return {"agent": agent, "condition": cond,
            "metrics": {k: {"mean": v, "ci_low": v - 0.1, "ci_high": v + 0.1, "n": 5} for k, v in metrics.items()}}


def test_figure_writes_a_png_and_closes_it(tmp_path):
    plt = pyplot()
    before = set(plt.get_fignums())
    out = tmp_path / "sub" / "f.png"
    with figure(out, 2, 3, figsize=(6, 4), title="t") as (_, axes):
        assert axes.shape == (2, 3)
        axes[1][2].plot([0, 1], [1, 0])
    assert out.read_bytes()[:8] == PNG
    assert set(plt.get_fignums()) == before


def test_figure_closes_and_writes_nothing_when_drawing_fails(tmp_path):
    plt = pyplot()
    before = set(plt.get_fignums())
    out = tmp_path / "f.png"
    with pytest.raises(ValueError), figure(out, figsize=(3, 3)):
        raise ValueError("drawing failed")
    assert not out.exists() and set(plt.get_fignums()) == before


def test_experiment_figures_are_pngs(tmp_path):
    agents = ["a", "b"]
    recs = [_rec(a, {"batch": k, "knowledge": "high"}, f1=0.5 + 0.1 * k, cost=3.0) for a in agents for k in (1, 2)]
    objs = [_rec(a, {"properties": k, "irrelevant": i}, cost=1.0, accuracy=0.9, reward=5.0, policy_seconds=0.2)
            for a in ("momdp", "random") for k in (2, 3) for i in (0, 1)]
    paths = [
        bar_chart(tmp_path / "bars.png", agents, {"cost": [1, 2], "f1": [0.4, 0.6]}, errors={"cost": [0.1, 0.2]}),
        strategy_bars(tmp_path / "s.png", recs, agents, "strategies"),
        grouped_bars(tmp_path / "g.png", recs, agents, "batch", [1, 2], "f1", "grouped"),
        batch_lines(tmp_path / "l.png", recs, agents, [1, 2], "f1", "batches"),
        agents_figure(tmp_path / "o.png", objs, title="objects"),
        super_figure(tmp_path / "super.png", objs),
    ]
    for p in paths:
        assert p.read_bytes()[:8] == PNG
