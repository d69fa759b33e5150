"""Incremental sawtooth reads (``Sawtooth.values(..., since=t)``) against full reads."""

from __future__ import annotations

import numpy as np
import pytest

from planners.solvers.upper import Sawtooth


def _belief(rng: np.random.Generator, within: np.ndarray,
            k: int) -> tuple[np.ndarray, np.ndarray]:
    # points inside the beliefs' support, so that every point can give a gain
    idx = np.sort(rng.choice(within, size=k, replace=False)).astype(np.int64)
    val = rng.random(k) + 0.05
    return idx, val / val.sum()


@pytest.mark.parametrize("S", [12, 700])  # dense (S <= 512) and sparse evaluation
def test_since_reads_match_full_reads(S: int) -> None:
    rng = np.random.default_rng(S)
    corners = 10.0 + rng.random(S)
    saw = Sawtooth(corners, np.full((1, S), 50.0))
    support = np.arange(S, dtype=np.int64) if S <= 20 else np.sort(
        rng.choice(S, size=12, replace=False)).astype(np.int64)
    for _ in range(40):
        idx, val = _belief(rng, support, int(rng.integers(2, 8)))
        saw.add(idx, val, float(corners[idx] @ val) - rng.random())
    W = rng.random((6, support.size)) + 0.01
    W /= W.sum(axis=1, keepdims=True)
    t = saw.version
    cached = saw.values(support, W)
    # lower some points and add new ones: without a corner change, the minimum of
    # the cached read and a read of the changed points equals a full read exactly
    for slot in rng.choice(len(saw), size=5, replace=False):
        saw.lower_point(int(slot), float(saw.v.buf[slot]) - 0.5)
    for _ in range(5):
        idx, val = _belief(rng, support, int(rng.integers(2, 8)))
        saw.add(idx, val, float(saw.c[idx] @ val) - 2 * rng.random())
    part = saw.values(support, W, since=t)
    full = saw.values(support, W)
    assert np.array_equal(np.minimum(cached, part), full)
    assert saw.since(t).size <= 10  # only the changed points were read
    # a corner lowered: the incremental result stays between the full read (tightest)
    # and the cached one, and every term is a valid upper bound on its own
    t2 = saw.version
    cached2 = full
    s = int(support[0])
    saw.add(np.array([s]), np.array([1.0]), float(saw.c[s]) - 3.0)
    part2 = np.minimum(cached2, saw.values(support, W, since=t2))
    full2 = saw.values(support, W)
    assert np.all(part2 >= full2 - 1e-12) and np.all(part2 <= cached2)
    assert np.any(part2 < cached2)  # the marked points / corner term did tighten it
