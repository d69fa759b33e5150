"""Tidy experiment records: one JSON object per (agent, condition).

Every ``kbsdm experiment NAME --json`` prints lines of the form::

    {"experiment": ..., "agent": ..., "condition": {...},
     "metrics": {NAME: {"mean": m, "ci_low": l, "ci_high": h, "n": k}}, "seed": s}

so that results of all experiments can be concatenated and analysed with the
same few lines of pandas.  The helpers here build the metric summaries with
the two intervals the experiments need: a Student-t interval for means of
per-trial values (costs, rewards, success indicators) and a percentile
bootstrap for statistics of the whole trial set (F1, precision, recall),
which have no per-trial value to average.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import IO, Any, TypeVar

import numpy as np

from engine.commands._json import dumps as strict_json
from planners.simulate import confidence_interval

__all__ = [
    "NON_NEGATIVE",
    "SHARE",
    "bootstrap_metric",
    "format_interval",
    "format_table",
    "mean_metric",
    "record",
    "write_records",
]

T = TypeVar("T")

Metric = dict[str, float | int]


#: The range of a share of trials (success, accuracy): ``mean_metric(..., bounds=SHARE)``.
SHARE = (0.0, 1.0)
#: The range of a cost or a count (action cost, turns): at least 0.
NON_NEGATIVE = (0.0, float("inf"))


def mean_metric(values: Sequence[float] | np.ndarray, level: float = 0.95,
                bounds: tuple[float, float] | None = None) -> Metric:
    """Mean of per-trial values with its Student-t confidence interval.

    ``bounds``: the range the metric cannot leave (:data:`SHARE` for a share
    of 0/1 outcomes); the interval is clipped to it, where a few trials near
    0 or 1 would reach past it (9 of 10: [0.67, 1.13] -> [0.67, 1]).  At
    the README's trial counts the intervals lie inside and are unchanged.
    """
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        raise ValueError("mean_metric: no values to summarise")
    mean, half = confidence_interval(x, level)
    if not np.isfinite(half):  # one trial: the interval is the point (tables say n=1)
        half = 0.0
    low, high = float(mean - half), float(mean + half)
    if bounds is not None:
        low, high = max(low, bounds[0]), min(high, bounds[1])
    return {"mean": float(mean), "ci_low": low, "ci_high": high, "n": int(x.size)}


def bootstrap_metric(
    statistic: Callable[[Sequence[T]], float],
    trials: Sequence[T],
    rng: np.random.Generator,
    *,
    resamples: int = 1000,
    level: float = 0.95,
    value: float | None = None,
) -> Metric:
    """A statistic of the whole trial set with its percentile-bootstrap interval.

    ``rng`` should be a generator of its own (e.g. spawned from the
    experiment's seed) so that the interval does not shift the trials' draws.
    A resample where the statistic is undefined (NaN: the F1 of a resample
    without a positive trial) is left out of the interval, not counted as a
    value: scored 0 it put [0, 1] around the F1 of an agent right on every
    trial.  ``value``: the point value, when the caller's convention for an
    undefined statistic of the whole set differs (precision 0 with no
    positive report); default ``statistic(trials)``.  With no defined
    resample the interval is NaN (``null`` in JSON; tables say so).
    """
    if not trials:
        raise ValueError("bootstrap_metric: no trials to summarise")
    n = len(trials)
    point = float(statistic(trials)) if value is None else float(value)
    boots = np.array(
        [statistic([trials[i] for i in rng.integers(n, size=n)]) for _ in range(resamples)],
        dtype=np.float64,
    )
    boots = boots[~np.isnan(boots)]
    if boots.size == 0:
        return {"mean": point, "ci_low": float("nan"), "ci_high": float("nan"), "n": n}
    tail = (1.0 - level) / 2.0 * 100.0
    lo, hi = np.percentile(boots, [tail, 100.0 - tail])
    return {"mean": point, "ci_low": float(lo), "ci_high": float(hi), "n": n}


def record(
    experiment: str,
    agent: str,
    condition: Mapping[str, Any],
    metrics: Mapping[str, Metric],
    seed: int,
) -> dict[str, Any]:
    """One tidy record (a plain dict, ready for :func:`json.dumps`)."""
    for name, m in metrics.items():
        missing = {"mean", "ci_low", "ci_high", "n"} - set(m)
        if missing:
            raise ValueError(f"metric {name!r} lacks {sorted(missing)}")
    return {
        "experiment": experiment,
        "agent": agent,
        "condition": dict(condition),
        "metrics": {k: dict(v) for k, v in metrics.items()},
        "seed": int(seed),
    }


def write_records(records: Sequence[Mapping[str, Any]], out: IO[str]) -> None:
    """Print records as JSON lines, one object per line (non-finite numbers as null)."""
    for r in records:
        out.write(strict_json(r, sort_keys=False) + "\n")
    out.flush()


def format_interval(metric: Mapping[str, Any], digits: int = 3) -> str:
    """``mean [low, high]``, or ``mean (n=1)`` for a single trial, whose
    record carries the point as its interval (no interval can be estimated
    from one value; printed as ``[m, m]`` it read as a certain result)."""
    mean = f"{metric['mean']:.{digits}f}"
    if metric.get("n") == 1:
        return f"{mean} (n=1)"
    if not (np.isfinite(metric["ci_low"]) and np.isfinite(metric["ci_high"])):
        return f"{mean} (no interval)"
    return f"{mean} [{metric['ci_low']:.{digits}f}, {metric['ci_high']:.{digits}f}]"


def format_table(
    records: Sequence[Mapping[str, Any]],
    metrics: Sequence[str],
    *,
    digits: int = 3,
) -> list[str]:
    """Lines of a plain-text table: one row per record, ``mean ± half-width`` per
    metric, or ``mean [low, high]`` where the interval is not symmetric
    (:func:`format_interval`; ``mean (n=1)`` for a single trial).

    The condition keys whose values differ between records become columns
    of their own, so one table can hold several conditions.
    """
    if not records:
        return ["(no records)"]
    keys = sorted({k for r in records for k in r["condition"]})
    varying = [k for k in keys if len({repr(r["condition"].get(k)) for r in records}) > 1]
    header = [*varying, "agent", *metrics]
    rows = []
    for r in records:
        cells = [str(r["condition"].get(k, "")) for k in varying] + [str(r["agent"])]
        for name in metrics:
            m = r["metrics"].get(name)
            if m is None:
                cells.append("-")
                continue
            below, above = m["mean"] - m["ci_low"], m["ci_high"] - m["mean"]
            if (m.get("n") != 1 and np.isfinite(below) and np.isfinite(above)
                    and f"{below:.{digits}f}" == f"{above:.{digits}f}"):
                cells.append(f"{m['mean']:.{digits}f} ± {above:.{digits}f}")
            else:  # (a bootstrap or a clipped interval: its two ends, not a misleading ±)
                cells.append(format_interval(m, digits))
        rows.append(cells)
    widths = [max(len(c) for c in col) for col in zip(header, *rows, strict=True)]
    fmt = "  ".join(f"{{:<{w}}}" if i < len(varying) + 1 else f"{{:>{w}}}" for i, w in enumerate(widths))
    return [fmt.format(*header), fmt.format(*("-" * w for w in widths)), *(fmt.format(*c) for c in rows)]
