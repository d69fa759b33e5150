"""The sparse (S > 512) sawtooth upper bound against the formula evaluated by hand (QA 17).

Hauskrecht 2000: V(b) <= min(c.b + min_i phi_i (v_i - c.b_i), max_a H_a.b).
Before: the only by-hand check used S = 40 (the dense path); using max for phi
(an "upper bound" below the value) or dropping the min with the FIB planes in
the sparse path passed every test.
"""

import numpy as np
import pytest

from planners.solvers.upper import DENSE_S, Sawtooth


def _parts(c, H, points, w):
    best = 0.0
    for idx, val, v in points:
        phi = min(float(w[s] / p) for s, p in zip(idx.tolist(), val.tolist()))
        best = min(best, phi * (v - float(c[idx] @ val)))
    return float(c @ w) + best, float((H @ w).max())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sparse_value_and_values_by_hand(seed):
    S = DENSE_S + 188
    rng = np.random.default_rng(seed)
    c = 10.0 + rng.random(S)
    H = (c - 0.4 * rng.random(S))[None, :]  # the FIB plane binds at some beliefs
    saw = Sawtooth(c, H)
    assert not saw.dense
    support = np.sort(rng.choice(S, size=12, replace=False)).astype(np.int64)
    pts = []
    for _ in range(60):
        k = int(rng.integers(2, 6))
        idx = np.sort(rng.choice(support, size=k, replace=False)).astype(np.int64)
        val = rng.random(k) + 0.05
        val /= val.sum()
        v = float(c[idx] @ val) - rng.random()
        saw.add(idx, val, v)
        pts.append((idx, val, v))
    W = rng.random((40, support.size)) + 0.01
    W /= W.sum(axis=1, keepdims=True)
    got = saw.values(support, W)
    by_points = by_plane = 0
    for j in range(W.shape[0]):
        w = np.zeros(S)
        w[support] = W[j]
        sawb, hb = _parts(c, H, pts, w)
        want = min(sawb, hb)
        by_points += sawb < hb
        by_plane += hb < sawb
        assert got[j] == pytest.approx(want, abs=1e-12)
        assert saw.value(support, W[j]) == pytest.approx(want, abs=1e-12)
    assert by_points and by_plane  # both terms of the minimum are exercised
