"""Out-of-fold classifier outputs for every trajectory, cached on disk.

The LCORPP experiments give each simulated person a real trajectory and need
the LSTM's output on it from a network that never saw it.  One stratified
k-fold cross-validation (:func:`planners.intention_learning.cross_validate`)
provides exactly that for every trajectory at once: the out-of-fold output of
trajectory ``i`` comes from the network trained on the other folds.  The same
run gives the confusion matrix ``C`` whose rows the reasoner reads, so the
classifier the planner meets and the reliability the reasoner assumes agree.

Training takes minutes, so the result is cached: one ``.npz`` file per
(classifier inputs, labels, folds, seed, network settings) in a cache folder
outside the tracked files (default ``out/cache/intention/`` of the repository,
which git ignores).  The key is a SHA-256 of the inputs' bytes and the
settings, so any change of data, ``--partial``, window, seed or epochs misses
the cache instead of reusing a stale result.  Files are written atomically
(temporary file, then :func:`os.replace`).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners.intention_learning import (
    ConfusionMatrix,
    LSTMSettings,
    cross_validate,
    numerics,
)

__all__ = ["OutOfFold", "default_cache_dir", "out_of_fold"]


def default_cache_dir() -> Path:
    """``<repo>/out/cache/intention`` (``out/`` is git-ignored)."""
    return Path(__file__).resolve().parents[2] / "out" / "cache" / "intention"


@dataclass(frozen=True)
class OutOfFold:
    """The out-of-fold output of the classifier on each trajectory.

    Attributes
    ----------
    labels
        ``(N,)`` true labels (1 = interested).
    predicted
        ``(N,)`` out-of-fold classifier outputs (1 = ``one``).
    probability
        ``(N,)`` out-of-fold ``Pr(interested)``.
    fold
        ``(N,)`` fold of each trajectory.
    cached
        Whether the result was read from the cache.
    """

    labels: NDArray[np.int64]
    predicted: NDArray[np.int64]
    probability: NDArray[np.float64]
    fold: NDArray[np.int64]
    cached: bool = False

    @property
    def confusion(self) -> ConfusionMatrix:
        """The cross-validation confusion matrix ``C`` (rows: true intention)."""
        return ConfusionMatrix.from_labels(self.labels, self.predicted)


def _key(x: NDArray[np.float64], y: NDArray[np.int64], folds: int, seed: int, s: LSTMSettings) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(x, dtype=np.float64).tobytes())
    h.update(str(x.shape).encode())
    h.update(np.ascontiguousarray(y, dtype=np.int64).tobytes())
    h.update(json.dumps({"folds": folds, "seed": seed, **asdict(s), "numerics": numerics()},
                        sort_keys=True).encode())
    return h.hexdigest()[:20]


def out_of_fold(
    points: ArrayLike,
    labels: ArrayLike,
    *,
    folds: int = 5,
    seed: int = 0,
    settings: LSTMSettings | None = None,
    cache_dir: str | Path | None = None,
    on_fold: Callable[[int, int], None] | None = None,
) -> OutOfFold:
    """Cross-validate once (or read the cached run) and return every out-of-fold output.

    Parameters
    ----------
    points
        ``(N, L, 2)`` classifier inputs (see
        :func:`domains.intention.resample.classifier_inputs`).
    labels
        ``(N,)`` labels, 1 = interested.
    folds, seed, settings
        As :func:`planners.intention_learning.cross_validate`.
    cache_dir
        Cache folder; ``None`` means :func:`default_cache_dir`.  Pass a
        temporary folder in tests.
    on_fold
        Progress callback, called only when training actually runs.
    """
    s = settings if settings is not None else LSTMSettings(threads=1)
    x = np.asarray(points, dtype=np.float64)
    y = np.asarray(labels, dtype=np.int64)
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = folder / f"oof-{_key(x, y, folds, seed, s)}.npz"
    if path.is_file():
        with np.load(path) as data:
            return OutOfFold(
                labels=y, predicted=data["predicted"].astype(np.int64),
                probability=data["probability"].astype(np.float64),
                fold=data["fold"].astype(np.int64), cached=True,
            )
    result = cross_validate(x, y, folds=folds, settings=s, seed=seed, on_fold=on_fold)
    folder.mkdir(parents=True, exist_ok=True)
    handle, tmp = tempfile.mkstemp(dir=folder, suffix=".npz.tmp")
    try:
        with os.fdopen(handle, "wb") as f:
            np.savez(f, predicted=result.predicted, probability=result.probability, fold=result.fold)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return OutOfFold(
        labels=y, predicted=result.predicted, probability=result.probability, fold=result.fold
    )
