"""Resampling to a fixed length, checked against hand-computed values and the real data."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from domains.intention.data import DATASET_SUBDIR, load_lcorpp
from domains.intention.resample import last_window, prefix, prefix_length, resample, resample_all

SHARED_DATA = Path(__file__).resolve().parents[3].parent / "shared" / "data"


def test_upsampling_by_hand() -> None:
    # n = 3 points, L = 6 samples: t_k = k * 3 / 6 = 0, .5, 1, 1.5, 2, 2.5.
    # t = .5 is halfway (0,0)-(10,0); t = 1.5 halfway (10,0)-(10,20); t = 2.5 > n-1 holds (10,20).
    out = resample([[0, 0], [10, 0], [10, 20]], 6)
    assert out.tolist() == [[0, 0], [5, 0], [10, 0], [10, 10], [10, 20], [10, 20]]


def test_downsampling_by_hand() -> None:
    # n = 5 points x = 0, 2, 4, 6, 8 (y = -x), L = 2: t = 0 and 2.5 -> x = 0 and 5.
    pts = np.array([[0, 0], [2, -2], [4, -4], [6, -6], [8, -8]], dtype=float)
    assert resample(pts, 2).tolist() == [[0, 0], [5, -5]]


def test_same_length_is_identity_and_single_point_is_constant() -> None:
    pts = np.array([[1.0, 2.0], [3.0, 5.0], [4.0, 4.0]])
    np.testing.assert_array_equal(resample(pts, 3), pts)
    assert resample([[7, 8]], 3).tolist() == [[7, 8]] * 3


def test_resample_does_not_modify_its_input_and_validates() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 1.0]])
    resample(pts, 5)
    assert pts.tolist() == [[0, 0], [1, 1]]
    with pytest.raises(ValueError, match="shape"):
        resample([1, 2, 3], 4)
    with pytest.raises(ValueError, match="finite"):
        resample([[0, np.nan]], 4)
    with pytest.raises(ValueError, match="positive integer"):
        resample(pts, 0)
    with pytest.raises(ValueError, match="empty"):
        resample(np.zeros((0, 2)), 3)


def test_resample_all_stacks() -> None:
    out = resample_all([[[0, 0], [4, 0]], [[1, 1]]], 4)
    # first: t = 0, .5, 1, 1.5 -> x = 0, 2, 4, 4 (held); second: constant
    assert out.shape == (2, 4, 2)
    assert out[0, :, 0].tolist() == [0, 2, 4, 4]
    assert out[1].tolist() == [[1, 1]] * 4


def test_last_window_and_front_padding() -> None:
    pts = [[0, 0], [1, 0], [2, 1], [3, 3]]
    assert last_window(pts, 2).tolist() == [[2, 1], [3, 3]]
    assert last_window(pts, 4).tolist() == pts
    # shorter than the window: the first point is repeated in front
    assert last_window(pts, 6).tolist() == [[0, 0], [0, 0], [0, 0], [1, 0], [2, 1], [3, 3]]


def test_prefix() -> None:
    pts = np.arange(16, dtype=float).reshape(8, 2)
    assert prefix(pts, 0.25).tolist() == [[0, 1], [2, 3]]  # ceil(0.25 * 8) = 2
    assert prefix(pts, 0.3).shape == (3, 2)  # ceil(2.4) = 3
    assert prefix(pts[:1], 0.01).shape == (1, 2)
    with pytest.raises(ValueError):
        prefix(pts, 0.0)


@pytest.mark.parametrize("n", [7, 50, 100, 200, 303, 304, 1000])
def test_prefix_keeps_the_exact_ceiling_for_every_percentage(n: int) -> None:
    # In floats 0.07 * 100 = 7.000000000000001 and ceil kept 8 of 100 points (13 such cases
    # over n = 50/100/200/304 in QA's check).  Expected: ceil(k/100 * n) in integers,
    # -(-k * n // 100), independent of float and Fraction arithmetic.
    pts = np.zeros((n, 2))
    for k in range(1, 101):
        want = max(1, -(-k * n // 100))
        assert prefix_length(n, k / 100) == want, (n, k)
        assert prefix(pts, k / 100).shape == (want, 2), (n, k)


def test_prefix_of_the_documented_runs_is_unchanged() -> None:
    # The documented experiments: --length 304 with --partial 0.25 and 1 cut 76 (= 304 / 4)
    # and 304 samples, as before the exact arithmetic.
    assert prefix_length(304, 0.25) == 76 and prefix_length(304, 1.0) == 304
    assert prefix_length(304, 0.05) == 16  # 15.2 -> 16
    assert prefix_length(10, 0.001) == 1  # at least one point
    assert prefix_length(3, Fraction(1, 3)) == 1
    for bad in (0.0, 1.5, float("nan"), float("inf"), -0.1):
        with pytest.raises(ValueError, match="fraction lies in"):
            prefix_length(10, bad)


# Rows of interposx/interposy that come from short raw tracks, with their raw point
# count n, found by fitting: every run of samples with the same floor(k * n / 304) is
# exactly collinear in (t, x) and (t, y) for that n (residual < 1e-9), and the samples
# with t > n - 1 all equal the last position.
SHORT_ROWS = [(100, 52), (104, 44), (110, 47)]


@pytest.mark.parametrize(("row", "n"), SHORT_ROWS, ids=[f"row{r}-n{n}" for r, n in SHORT_ROWS])
def test_resample_reproduces_the_original_data_set(row: int, n: int) -> None:
    if not (SHARED_DATA / DATASET_SUBDIR).is_dir():
        pytest.skip("../shared/data/lcorpp_trajectories/lcorpp_own is absent")
    shipped = load_lcorpp(SHARED_DATA).points[row]
    length = shipped.shape[0]
    t = np.arange(length) * n / length
    segment = np.minimum(np.floor(t + 1e-9).astype(int), n - 1)
    # Reconstruct the raw points independently: a least-squares line through each
    # segment's samples, evaluated at the segment's left knot; the last knot is the
    # held final position.
    raw = np.empty((n, 2))
    for j in range(n - 1):
        idx = np.flatnonzero(segment == j)
        assert idx.size >= 2
        design = np.stack([np.ones(idx.size), t[idx] - j], axis=1)
        coef = np.linalg.lstsq(design, shipped[idx], rcond=None)[0]
        raw[j] = coef[0]
    raw[n - 1] = shipped[-1]
    np.testing.assert_allclose(resample(raw, length), shipped, rtol=0, atol=1e-6)
