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

__all__ = ["agents_figure", "super_figure"]

METRICS = ("cost", "accuracy", "reward")


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _err(m: Mapping[str, float]) -> tuple[float, float]:
    return m["mean"] - m["ci_low"], m["ci_high"] - m["mean"]


def agents_figure(
    path: str | Path, records: Sequence[Mapping[str, Any]], *, title: str = ""
) -> Path:
    """Grouped bars: agents x number of properties, one panel per metric."""
    plt = _plt()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    agents = list(dict.fromkeys(r["agent"] for r in records))
    groups = sorted({r["condition"]["properties"] for r in records})
    fig, axes = plt.subplots(
        1, len(METRICS), figsize=(4.4 * len(METRICS), 3.6), squeeze=False
    )
    width = 0.8 / max(len(groups), 1)
    for ax, metric in zip(axes[0], METRICS, strict=True):
        for g, k in enumerate(groups):
            xs, ys, lo, hi = [], [], [], []
            for i, a in enumerate(agents):
                rec = [
                    r
                    for r in records
                    if r["agent"] == a and r["condition"]["properties"] == k
                ]
                if not rec:
                    continue
                m = rec[0]["metrics"][metric]
                xs.append(i + (g - (len(groups) - 1) / 2) * width)
                ys.append(m["mean"])
                e = _err(m)
                lo.append(e[0])
                hi.append(e[1])
            ax.bar(
                xs,
                ys,
                width,
                yerr=[lo, hi],
                capsize=2,
                label=f"{k} propert{'y' if k == 1 else 'ies'}",
            )
        ax.set_xticks(range(len(agents)))
        ax.set_xticklabels(agents, rotation=30)
        ax.set_title(metric)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def super_figure(
    path: str | Path, records: Sequence[Mapping[str, Any]], *, title: str = ""
) -> Path:
    """MOMDP reward, accuracy and policy seconds against irrelevant predicates."""
    plt = _plt()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    recs = sorted(
        (r for r in records if r["agent"] == "momdp"),
        key=lambda r: r["condition"]["irrelevant"],
    )
    names = ("reward", "accuracy", "policy_seconds")
    fig, axes = plt.subplots(
        1, len(names), figsize=(4.4 * len(names), 3.4), squeeze=False
    )
    xs = [r["condition"]["irrelevant"] for r in recs]
    for ax, metric in zip(axes[0], names, strict=True):
        ys = [r["metrics"][metric]["mean"] for r in recs]
        errs = [_err(r["metrics"][metric]) for r in recs]
        ax.errorbar(
            xs,
            ys,
            yerr=[[e[0] for e in errs], [e[1] for e in errs]],
            marker="o",
            capsize=3,
        )
        ax.set_xlabel("irrelevant predicates in the model")
        ax.set_title(metric)
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
