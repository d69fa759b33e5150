"""Figures of the dialog experiment in the style of the dissertation's Fig. 6.5 and 6.6.

Fig. 6.5 compares the agents over the KB sizes on the dialog's costs and
outcomes (QA cost, success rate, dialog reward); Fig. 6.6 on the detection
of the need to augment (F1 of KB updates, accuracy).  Each panel has the KB
sizes on the x axis and one group of bars per size, one bar per agent, with
the records' 95% intervals as error bars.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["FIGURES", "figures"]

#: File stem -> (title, metrics shown), one panel per metric.
FIGURES = {
    "dialog_fig6_5": (
        "Dialog cost and outcome by KB size",
        ("qa_cost", "success", "reward"),
    ),
    "dialog_fig6_6": ("Detecting the need to augment", ("f1", "accuracy")),
}
LABELS = {
    "qa_cost": "QA cost",
    "success": "success rate",
    "reward": "dialog reward",
    "f1": "F1 of KB updates",
    "accuracy": "accuracy",
    "turns": "turns",
}
AGENT_NAMES = {
    "dual_track": "dual-track (ours)",
    "baseline_1": "Baseline I (b+ only)",
    "baseline_2": "Baseline II (EF only)",
    "fixed_n": "fixed N",
}


def figures(records: Sequence[dict[str, Any]], folder: str | Path) -> list[Path]:
    """Write the two figures as PNGs into ``folder``; return their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sizes = list(dict.fromkeys(r["condition"]["kb_size"] for r in records))
    agents = list(dict.fromkeys(r["agent"] for r in records))
    by_key = {(r["agent"], r["condition"]["kb_size"]): r for r in records}
    width = 0.8 / max(1, len(agents))
    paths = []
    for stem, (title, metrics) in FIGURES.items():
        fig, axes = plt.subplots(
            1, len(metrics), figsize=(4.2 * len(metrics), 3.6), squeeze=False
        )
        for ax, name in zip(axes[0], metrics, strict=True):
            x = np.arange(len(sizes))
            for k, agent in enumerate(agents):
                rows = [by_key.get((agent, s)) for s in sizes]
                mean = [r["metrics"][name]["mean"] if r else np.nan for r in rows]
                low = [r["metrics"][name]["ci_low"] if r else np.nan for r in rows]
                high = [r["metrics"][name]["ci_high"] if r else np.nan for r in rows]
                err = np.array([np.subtract(mean, low), np.subtract(high, mean)])
                ax.bar(
                    x + (k - (len(agents) - 1) / 2) * width,
                    mean,
                    width,
                    yerr=np.clip(err, 0, None),
                    capsize=2,
                    label=AGENT_NAMES.get(agent, agent),
                )
            ax.set_xticks(x, [str(s) for s in sizes])
            ax.set_xlabel("|KB|")
            ax.set_ylabel(LABELS.get(name, name))
            ax.grid(axis="y", alpha=0.3)
        axes[0][0].legend(fontsize=7)
        fig.suptitle(title)
        fig.tight_layout()
        path = folder / f"{stem}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths
