"""The dense sawtooth read gathered over the points' supports against the full ratio tensor.

``Sawtooth._dense_gain`` gathers each point's support (narrow supports:
RockSample) or forms the whole (states x beliefs x points) tensor (wide
ones); both must give the same floats, and both the sawtooth formula
``min(c @ b + min_i phi_i (v_i - c @ b_i), FIB)`` computed here by hand.
"""

from __future__ import annotations

import numpy as np
import pytest

import planners.solvers.upper as upper
from planners.solvers.upper import Sawtooth


def _by_hand(corners: np.ndarray, H: np.ndarray, points: list, w: np.ndarray) -> float:
    """The sawtooth bound at the dense belief ``w``, one point at a time."""
    cb = float(corners @ w)
    best = 0.0
    for idx, val, v in points:
        phi = min(float(w[s] / p) for s, p in zip(idx.tolist(), val.tolist()))
        best = min(best, phi * (v - float(corners[idx] @ val)))
    return min(cb + best, float((H @ w).max()))


def _setup(seed: int, S: int = 40) -> tuple[Sawtooth, list, np.random.Generator]:
    rng = np.random.default_rng(seed)
    corners = 10.0 + rng.random(S)
    H = 12.0 + rng.random((2, S))
    saw = Sawtooth(corners, H)
    points = []
    for _ in range(60):
        k = int(rng.integers(2, 6))
        idx = np.sort(rng.choice(S, size=k, replace=False)).astype(np.int64)
        val = rng.random(k) + 0.05
        val /= val.sum()
        v = float(corners[idx] @ val) - rng.random()
        saw.add(idx, val, v)
        points.append((idx, val, v))
    return saw, points, rng


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gather_equals_full_tensor_and_formula(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    saw, points, rng = _setup(seed)
    S = saw.S
    # beliefs over a part of the states (some points inside, some not) and over all
    # (rows: one belief, a few, 64 and 65: the read's one-belief, per-state bit-mask and
    # general gathers, whose boundary is 64 rows)
    for width, m in ((8, 7), (20, 7), (S, 7), (20, 1), (S, 1), (20, 64), (20, 65)):
        support = np.sort(rng.choice(S, size=width, replace=False)).astype(np.int64)
        W = rng.random((m, width)) + 0.01
        W[:, ::3] *= rng.random((m, W[:, ::3].shape[1])) < 0.5  # zeros inside the support
        W[:, 0] = np.maximum(W[:, 0], 0.01)  # (no row all zero)
        W /= W.sum(axis=1, keepdims=True)
        sel = np.flatnonzero(rng.random(len(saw)) < 0.5)
        monkeypatch.setattr(upper, "GATHER_FILL", 2.0)  # always gather
        gathered = saw.values(support, W)
        gathered_sel = saw._dense_gain(support, W, sel)
        monkeypatch.setattr(upper, "GATHER_FILL", 0.0)  # always the full tensor
        full = saw.values(support, W)
        full_sel = saw._dense_gain(support, W, sel)
        assert np.array_equal(gathered, full)
        assert np.array_equal(gathered_sel, full_sel)
        for j in range(W.shape[0]):
            w = np.zeros(S)
            w[support] = W[j]
            assert gathered[j] == pytest.approx(_by_hand(saw.c, saw.H, points, w), abs=1e-12)
        # the single-belief read takes the same path
        monkeypatch.setattr(upper, "GATHER_FILL", 2.0)
        nz = W[0] > 0
        assert saw.value(support[nz], W[0][nz]) == pytest.approx(gathered[0], abs=1e-12)


def test_gather_is_charged_as_the_full_tensor(monkeypatch: pytest.MonkeyPatch) -> None:
    """Work-clock runs must not depend on which form ran: the charges are equal."""
    saw, _, rng = _setup(5)
    support = np.arange(saw.S, dtype=np.int64)
    W = rng.random((300, saw.S))  # several chunks of the full tensor
    W /= W.sum(axis=1, keepdims=True)
    charged: list[float] = []
    saw.meter = charged.append
    for fill in (2.0, 0.0):
        monkeypatch.setattr(upper, "GATHER_FILL", fill)
        charged.clear()
        saw.values(support, W)
        total = sum(charged)
        if fill == 2.0:
            gathered_total = total
    assert total == gathered_total and total > 0
