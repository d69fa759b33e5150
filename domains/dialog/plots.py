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

from domains.plots import grouped_record_bars, pyplot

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
    plt = pyplot()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sizes = list(dict.fromkeys(r["condition"]["kb_size"] for r in records))
    agents = list(dict.fromkeys(r["agent"] for r in records))
    paths = []
    for stem, (title, metrics) in FIGURES.items():
        fig, axes = plt.subplots(
            1, len(metrics), figsize=(4.2 * len(metrics), 3.6), squeeze=False
        )
        for ax, name in zip(axes[0], metrics, strict=True):
            grouped_record_bars(
                ax,
                records,
                name,
                x_key="kb_size",
                x_values=sizes,
                group_key="agent",
                group_values=agents,
                group_labels=[AGENT_NAMES.get(a, a) for a in agents],
            )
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
