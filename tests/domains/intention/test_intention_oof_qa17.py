"""The out-of-fold cache (domains/intention/oof.py): its key and its validity checks.

QA s17 finding 2: the module promises that any change of data, seed or network
settings misses the cache, but no test changed an input of the key; each case
below changes one input and must not be served the cached run.
QA s17 finding 8: three of the cache file's checks (outputs 0/1, folds in range,
numeric arrays) had no test; each case below stores a file that breaks one of
them and must be recomputed with a warning naming the problem.
"""

from __future__ import annotations

import dataclasses
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from domains.intention.oof import out_of_fold
from domains.intention.synthetic import synthetic_dataset
from engine.errors import EngineWarning
from planners.intention_learning import LSTMSettings

TINY = LSTMSettings(hidden_size=4, epochs=1, batch_size=8, threads=1)
D = synthetic_dataset(12, length=6, seed=2)
X, Y = D.points, D.labels
BASE = dict(points=X, labels=Y, folds=2, seed=0, settings=TINY)


@pytest.fixture(scope="module")
def filled(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    """A cache folder holding the run of BASE (and the run itself)."""
    cache = tmp_path_factory.mktemp("oof")
    first = out_of_fold(cache_dir=cache, **BASE)
    assert not first.cached
    return cache, first


def _copy(filled, tmp_path: Path) -> Path:
    cache = tmp_path / "cache"
    shutil.copytree(filled[0], cache)
    return cache


def _flipped() -> np.ndarray:
    y = Y.copy()
    y[[0, 1]] = 1 - y[[0, 1]]
    return y


VARIANTS = {
    "labels": dict(BASE, labels=_flipped()),
    "seed": dict(BASE, seed=1),
    "folds": dict(BASE, folds=3),
    "settings": dict(BASE, settings=dataclasses.replace(TINY, epochs=2)),
    "points": dict(BASE, points=X + 1e-9),
}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_a_change_of_one_input_misses_the_cache(filled, tmp_path: Path, name: str) -> None:
    cache = _copy(filled, tmp_path)
    assert out_of_fold(cache_dir=cache, **BASE).cached  # the unchanged inputs do hit it
    assert not out_of_fold(cache_dir=cache, **VARIANTS[name]).cached, f"a change of {name} reused the cache"


def _store_and_rerun(filled, tmp_path: Path, **bad: np.ndarray) -> str:
    """Replace the cached arrays named in ``bad``, rerun BASE; the one warning it gives."""
    cache = _copy(filled, tmp_path)
    first = filled[1]
    (path,) = cache.glob("oof-*.npz")
    arrays = dict(predicted=first.predicted, probability=first.probability, fold=first.fold)
    arrays.update(bad)
    with path.open("wb") as f:
        np.savez(f, **arrays)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = out_of_fold(cache_dir=cache, **BASE)
    messages = [str(w.message) for w in caught if issubclass(w.category, EngineWarning)]
    assert len(messages) == 1 and messages[0].startswith(f"cache file `{path}` ")
    assert not again.cached
    # recomputed with the same seed: the first run again
    np.testing.assert_array_equal(again.predicted, first.predicted)
    np.testing.assert_array_equal(again.fold, first.fold)
    return messages[0]


def test_cached_outputs_other_than_0_and_1_are_recomputed(filled, tmp_path: Path) -> None:
    message = _store_and_rerun(filled, tmp_path, predicted=np.full(12, 2))
    assert "holds outputs other than 0 and 1" in message


def test_cached_folds_out_of_range_are_recomputed(filled, tmp_path: Path) -> None:
    # the run has 2 folds (0 and 1); fold 5 cannot be one of them
    message = _store_and_rerun(filled, tmp_path, fold=np.full(12, 5))
    assert "holds folds outside 0..1" in message


def test_a_cached_array_of_text_is_recomputed(filled, tmp_path: Path) -> None:
    message = _store_and_rerun(filled, tmp_path, probability=np.array(["0.5"] * 12))
    assert "holds `probability` of type <U3, not numbers" in message
