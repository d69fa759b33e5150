"""PNG figures of the object experiments, in the style of dissertation Fig. 5.2 and 5.3.

- :func:`agents_figure` (Fig. 5.2): one panel per metric (cost, accuracy,
  reward), bars per agent grouped by the number of queried properties, with
  the 95 % intervals as error bars.
- :func:`super_figure` (Fig. 5.3): the MOMDP's reward, accuracy and policy
  time against the number of irrelevant predicates in the model.

Both read the tidy records of :mod:`domains.objects.experiment`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from domains.plots import figure, grouped_record_bars

__all__ = ["agents_figure", "super_figure"]

METRICS = ("cost", "accuracy", "reward")


def _err(m: Mapping[str, float]) -> tuple[float, float]:
    return m["mean"] - m["ci_low"], m["ci_high"] - m["mean"]


def agents_figure(
    path: str | Path, records: Sequence[Mapping[str, Any]], *, title: str = ""
) -> Path:
    """Grouped bars: agents x number of properties, one panel per metric."""
    agents = list(dict.fromkeys(r["agent"] for r in records))
    groups = sorted({r["condition"]["properties"] for r in records})
    with figure(path, 1, len(METRICS), figsize=(4.4 * len(METRICS), 3.6), title=title) as (_, axes):
        for ax, metric in zip(axes[0], METRICS, strict=True):
            grouped_record_bars(
                ax, records, metric, x_key="agent", x_values=agents, group_key="properties",
                group_values=groups,
                group_labels=[f"{k} propert{'y' if k == 1 else 'ies'}" for k in groups],
            )
            ax.tick_params(axis="x", rotation=30)
            ax.set_title(metric)
            ax.grid(axis="y", alpha=0.3)
        axes[0][0].legend(fontsize=8)
    return Path(path)


def super_figure(
    path: str | Path, records: Sequence[Mapping[str, Any]], *, title: str = ""
) -> Path:
    """MOMDP reward, accuracy and policy seconds against irrelevant predicates."""
    recs = sorted(
        (r for r in records if r["agent"] == "momdp"),
        key=lambda r: r["condition"]["irrelevant"],
    )
    names = ("reward", "accuracy", "policy_seconds")
    xs = [r["condition"]["irrelevant"] for r in recs]
    with figure(path, 1, len(names), figsize=(4.4 * len(names), 3.4), title=title) as (_, axes):
        for ax, metric in zip(axes[0], names, strict=True):
            ys = [r["metrics"][metric]["mean"] for r in recs]
            errs = [_err(r["metrics"][metric]) for r in recs]
            ax.errorbar(xs, ys, yerr=[[e[0] for e in errs], [e[1] for e in errs]], marker="o", capsize=3)
            ax.set_xticks(sorted(set(xs)))  # predicates are counted: integer ticks, one per level
            ax.set_xlabel("irrelevant predicates in the model")
            ax.set_title(metric)
            ax.grid(alpha=0.3)
    return Path(path)
