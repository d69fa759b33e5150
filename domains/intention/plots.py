"""PNG figures of the LCORPP experiment in the style of the dissertation's Fig. 7.3-7.6.

- :func:`strategy_bars`: F1 and interaction cost of the six strategies (Fig. 7.3);
- :func:`grouped_bars`: one metric of the strategies under several conditions,
  e.g. knowledge accuracy (Fig. 7.4) or full versus partial trajectories (Fig. 7.5);
- :func:`batch_lines`: F1 batch over batch under data augmentation (Fig. 7.6).

Each takes the tidy records of :mod:`domains.intention.lcorpp` and returns the
path it wrote.  matplotlib is imported inside, with the Agg backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from domains.plots import figure, grouped_record_bars

__all__ = ["batch_lines", "grouped_bars", "strategy_bars"]


def _metric(records: Sequence[dict[str, Any]], agent: str, name: str, **cond: Any) -> dict[str, float] | None:
    for r in records:
        if r["agent"] == agent and all(r["condition"].get(k) == v for k, v in cond.items()):
            return r["metrics"][name]
    return None


def _interval_bars(ax: Any, ms: Sequence[dict[str, float] | None]) -> None:
    """Each metric's 95 % interval as an error bar from ``ci_low`` to ``ci_high`` at
    bar ``i`` (none where the record has no metric or no interval: NaN / null).

    Drawn around the interval's middle, not the mean, so that a percentile
    bootstrap interval which does not contain the point value (the F1 of a
    small run) is drawn as recorded instead of failing as a negative error.
    """
    pts = [(i, m["ci_low"], m["ci_high"]) for i, m in enumerate(ms)
           if m is not None and m["ci_low"] is not None and m["ci_high"] is not None
           and np.isfinite(m["ci_low"]) and np.isfinite(m["ci_high"])]
    if pts:
        ax.errorbar([i for i, _, _ in pts], [(lo + hi) / 2 for _, lo, hi in pts],
                    yerr=[(hi - lo) / 2 for _, lo, hi in pts], fmt="none", ecolor="black",
                    elinewidth=1, capsize=3)


def strategy_bars(path: str | Path, records: Sequence[dict[str, Any]], agents: Sequence[str], title: str) -> Path:
    """F1 (left) and interaction cost (right) per strategy, with the records' 95 %
    intervals as error bars (bootstrap for F1, Student-t for the cost) and the
    metric on each y axis (the CORPP figure of ``kbsdm demo`` and ``kbsdm
    experiment corpp``, and LCORPP's Fig. 7.3)."""
    with figure(path, 1, 2, figsize=(9, 3.6), title=title) as (_, axes):
        for ax, name, label in ((axes[0][0], "f1", "F1 score"), (axes[0][1], "cost", "interaction cost")):
            ms = [_metric(records, a, name) for a in agents]
            ax.bar(range(len(agents)), [0.0 if m is None else m["mean"] for m in ms], color="#4C72B0")
            _interval_bars(ax, ms)
            ax.set_xticks(range(len(agents)), [str(a) for a in agents])
            ax.set_xlabel("strategy")
            ax.set_ylabel(label)
            ax.grid(axis="y", alpha=0.3)
            ax.tick_params(axis="x", rotation=30)
    return Path(path)


def grouped_bars(
    path: str | Path, records: Sequence[dict[str, Any]], agents: Sequence[str], key: str,
    groups: Sequence[Any], metric: str, title: str, labels: Sequence[str] | None = None,
) -> Path:
    """``metric`` per strategy, one bar per value of condition ``key`` (with 95 % intervals)."""
    with figure(path, figsize=(8, 3.8)) as (_, axes):
        ax = axes[0][0]
        grouped_record_bars(
            ax, records, metric, x_key="agent", x_values=list(agents), group_key=key,
            group_values=list(groups), group_labels=[str(x) for x in labels] if labels else None,
        )
        ax.set_ylabel(metric)
        ax.legend(title=key)
        ax.grid(axis="y", alpha=0.3)
        ax.set_title(title)
    return Path(path)


def batch_lines(
    path: str | Path, records: Sequence[dict[str, Any]], agents: Sequence[str], batches: Sequence[int],
    metric: str, title: str,
) -> Path:
    """``metric`` per batch for each strategy, with 95 % intervals as bands."""
    with figure(path, figsize=(6.5, 3.8)) as (_, axes):
        ax = axes[0][0]
        for a in agents:
            pts = [(b, _metric(records, a, metric, batch=b)) for b in batches]
            pts = [(b, m) for b, m in pts if m is not None]
            if not pts:
                continue
            bs = [b for b, _ in pts]
            ax.plot(bs, [m["mean"] for _, m in pts], marker="o", label=a)
            ax.fill_between(bs, [m["ci_low"] for _, m in pts], [m["ci_high"] for _, m in pts], alpha=0.15)
        ax.set_xticks(list(batches))
        ax.set_xlabel("batch")
        ax.set_ylabel(metric)
        ax.legend()
        ax.grid(alpha=0.3)
        ax.set_title(title)
    return Path(path)
