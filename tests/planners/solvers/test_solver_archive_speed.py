"""The vector archive's bookkeeping (QA: PBVI CPU time on small models doubled at 38ba9a9).

Its per-add cost on small models was scipy's graph search on a few dozen
links and a Python loop over one stored block per set added (light_maze: 360
blocks).  Small graphs are now walked in Python and blocks past
``MAX_BLOCKS`` joined: the same masks, the same rows, so the same vectors,
bounds and work units (the work clock meters sizes, not time).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine.formats import load_model
from planners.solvers import base, solve
from planners.solvers.base import VectorArchive, _reachable

MODELS = Path(__file__).resolve().parents[3].parent / "shared" / "models"


@pytest.mark.parametrize("seed", range(20))
def test_the_python_walk_gives_the_graph_search_mask(seed: int, monkeypatch) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 60))
    ids = np.sort(rng.choice(10 * n, size=n, replace=False)).astype(np.int64)
    lens = rng.integers(0, 4, size=n)
    ptr = np.concatenate([[0], np.cumsum(lens)]).astype(np.int64)
    kids = ids[rng.integers(0, n, size=int(lens.sum()))]
    roots = ids[rng.integers(0, n, size=int(rng.integers(1, 5)))]
    small = _reachable(ids, ptr, kids, roots)
    monkeypatch.setattr(base, "SMALL_GRAPH", -1)  # scipy's breadth-first search
    np.testing.assert_array_equal(small, _reachable(ids, ptr, kids, roots))


def _chain(archive: VectorArchive, sets: int, rng: np.random.Generator) -> None:
    for _ in range(sets):
        prev = archive.newest.size
        g = rng.random((3, 4))
        archive.add(g, np.arange(3), kids=rng.integers(0, prev, size=(3, 2)))


def test_the_archive_joins_its_blocks_into_the_same_rows() -> None:
    a = VectorArchive(np.zeros((2, 4)), np.array([0, 1]))
    _chain(a, 200, np.random.default_rng(0))
    assert len(a._blocks) <= base.MAX_BLOCKS + 1
    b = VectorArchive(np.zeros((2, 4)), np.array([0, 1]))
    old, base.MAX_BLOCKS = base.MAX_BLOCKS, 10**9
    try:
        _chain(b, 200, np.random.default_rng(0))
    finally:
        base.MAX_BLOCKS = old
    for x, y in zip(a.vectors(), b.vectors(), strict=True):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(np.vstack(a._blocks), np.vstack(b._blocks))


@pytest.mark.skipif(not (MODELS / "light_maze.POMDP").is_file(), reason="needs shared/models")
def test_bookkeeping_paths_give_the_same_solve(monkeypatch) -> None:
    model = load_model(MODELS / "light_maze.POMDP")
    fast = solve(model, "pbvi", timeout=0.5, clock="work", seed=0)
    monkeypatch.setattr(base, "SMALL_GRAPH", -1)
    monkeypatch.setattr(base, "MAX_BLOCKS", 10**9)
    slow = solve(model, "pbvi", timeout=0.5, clock="work", seed=0)
    assert (fast.lower, fast.upper, fast.work, fast.n_alphas, fast.n_beliefs) == (
        slow.lower, slow.upper, slow.work, slow.n_alphas, slow.n_beliefs)
    np.testing.assert_array_equal(fast.policy.alphas, slow.policy.alphas)


def test_probe_columns_are_the_evenly_spaced_coordinates() -> None:
    # cached per size (dominators computed them on every call of every add)
    for S in (1, 2, 7, 8, 9, 257, 12800):
        want = np.unique(np.linspace(0, S - 1, min(base.PROBES, S)).astype(np.int64))
        np.testing.assert_array_equal(base._probe_columns(S, base.PROBES), want)
    assert base._probe_columns(9, base.PROBES) is base._probe_columns(9, base.PROBES)
