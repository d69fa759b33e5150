"""Matplotlib figures of experiment results, written as PNG files.

The Agg backend is selected explicitly so plotting works without a display.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = ["bar_chart", "figure", "grouped_record_bars", "pyplot"]


@contextmanager
def figure(
    path: str | Path, nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float], title: str = ""
) -> Iterator[tuple[Any, Any]]:
    """A figure of ``nrows`` x ``ncols`` panels, saved as a PNG at ``path`` on leaving.

    Yields ``(fig, axes)`` with ``axes`` always a 2-D array; the folder is
    created, the figure gets ``title`` and a tight layout, is written at 120
    dpi and closed (also when drawing fails, so no figure leaks).
    """
    plt = pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, squeeze=False)
    try:
        yield fig, axes
        if title:
            fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
    finally:
        plt.close(fig)


def bar_chart(
    path: str | Path,
    labels: Sequence[str],
    series: dict[str, Sequence[float]],
    *,
    errors: dict[str, Sequence[float]] | None = None,
    title: str = "",
) -> Path:
    """One panel per series (e.g. cost, F1), bars per label; returns the path."""
    with figure(path, 1, len(series), figsize=(4.2 * len(series), 3.4), title=title) as (_, axes):
        for ax, (name, values) in zip(axes[0], series.items(), strict=True):
            err = (errors or {}).get(name)
            ax.bar(list(labels), list(values), yerr=None if err is None else list(err), capsize=3, color="#4C72B0")
            ax.set_title(name)
            ax.tick_params(axis="x", rotation=30)
            ax.grid(axis="y", alpha=0.3)
    return Path(path)


def pyplot() -> Any:
    """``matplotlib.pyplot`` with the Agg backend (plots need no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _field(record: Mapping[str, Any], key: str) -> Any:
    return record["agent"] if key == "agent" else record["condition"].get(key)


def grouped_record_bars(
    ax: Any,
    records: Sequence[Mapping[str, Any]],
    metric: str,
    *,
    x_key: str,
    x_values: Sequence[Any],
    group_key: str,
    group_values: Sequence[Any],
    group_labels: Sequence[str] | None = None,
) -> None:
    """Bars of ``metric`` from tidy records, with their 95 % intervals as error bars.

    One cluster per value of ``x_key`` and one bar per value of ``group_key``
    in it (each key is ``"agent"`` or a condition key); the first record that
    matches a pair is drawn, and a pair with no record leaves a gap.
    """
    width = 0.8 / max(1, len(group_values))
    for j, g in enumerate(group_values):
        pos: list[float] = []
        mean: list[float] = []
        below: list[float] = []
        above: list[float] = []
        for i, v in enumerate(x_values):
            m = next(
                (
                    r["metrics"].get(metric)
                    for r in records
                    if _field(r, x_key) == v and _field(r, group_key) == g
                ),
                None,
            )
            if m is None:
                continue
            pos.append(i + (j - (len(group_values) - 1) / 2) * width)
            mean.append(m["mean"])
            below.append(max(m["mean"] - m["ci_low"], 0.0))
            above.append(max(m["ci_high"] - m["mean"], 0.0))
        label = group_labels[j] if group_labels is not None else str(g)
        ax.bar(pos, mean, width, yerr=[below, above], capsize=2, label=label)
    ax.set_xticks(range(len(x_values)), [str(v) for v in x_values])
