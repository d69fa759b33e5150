"""SARSOP on a model whose trials stall: three-door Tiger (QA 17).

Before: the solve never closed (gap 23.4 after any time; the upper bound stuck
at 61.27 from 0.5 s on).  The best upper-bound action deep in a trial, an
open, leads back to the initial belief, which the trial may not re-enter until
its threshold has doubled (``cycle_growth``); it listened instead, down a chain
whose gap is the root's own, and every trial repeated the same path.  Now,
after ``stall_trials`` such trials in a row, the trials follow HSVI's rule.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine.compile import compile_kb
from planners.solvers import solve

KB = Path(__file__).resolve().parents[2] / "kb" / "models" / "tiger3"


def lattice_value(max_count: int = 12, discount: float = 0.95) -> float:
    """V*(uniform) of three-door Tiger by value iteration on the listen counts.

    A belief reached by listening is set by two count differences (hearings of
    left and of mid, each minus those of right), so V* is a function on that
    lattice; an open resets to the uniform belief (0, 0).  Differences are
    capped at ``max_count`` (a belief within 1e-12 of a corner there): an
    independent computation, no alpha vectors, no sampling.
    """
    ratio = 0.85 / 0.075
    span = np.arange(-max_count, max_count + 1)
    a, b = np.meshgrid(span, span, indexing="ij")
    w = np.stack([ratio ** a.astype(float), ratio ** b.astype(float), np.ones(a.shape)])
    belief = w / w.sum(axis=0)                                  # (door, a, b)
    hear = np.array([[0.85, 0.075, 0.075], [0.075, 0.85, 0.075], [0.075, 0.075, 0.85]])
    p_obs = np.einsum("sab,so->oab", belief, hear)              # P(hear o | belief)
    rewards = np.array([[-100, 10, 10], [10, -100, 10], [10, 10, -100]])  # [door, tiger]
    best_open = np.einsum("ds,sab->dab", rewards, belief).max(axis=0)
    c = max_count
    shift = [  # the lattice index after each hearing (capped)
        (np.clip(a + 1, -c, c) + c, b + c),
        (a + c, np.clip(b + 1, -c, c) + c),
        (np.clip(a - 1, -c, c) + c, np.clip(b - 1, -c, c) + c),
    ]
    v = np.zeros(a.shape)
    for _ in range(5000):
        listen = -1.0 + discount * sum(p_obs[o] * v[shift[o]] for o in range(3))
        new = np.maximum(best_open + discount * v[c, c], listen)
        if np.abs(new - v).max() < 1e-12:
            break
        v = new
    return float(v[c, c])


def test_the_lattice_reference_matches_cpp_sarsop() -> None:
    # (a check of the reference itself: C++ SARSOP, pomdpsol --precision 1e-3 on
    # the compiled model, reports [37.8597, 37.8606]; the lattice gives 37.8597)
    assert lattice_value() == pytest.approx(37.8597, abs=1e-4)


def test_three_door_tiger_closes_at_its_optimum() -> None:
    model = compile_kb(KB)
    result = solve(model, "sarsop", timeout=20, clock="work")
    assert result.converged and result.stopped == "target gap reached"
    optimum = lattice_value()
    assert result.lower <= optimum + 1e-6 <= result.upper + 2e-6
    assert result.upper - result.lower <= 1e-3
    assert result.lower == pytest.approx(optimum, abs=1e-3)


def test_without_the_fallback_the_trials_stall() -> None:
    # stall_trials beyond the budget's trials: the old behaviour, gap still ~23
    model = compile_kb(KB)
    result = solve(model, "sarsop", timeout=3, clock="work", stall_trials=10**9)
    assert not result.converged
    assert result.upper - result.lower > 10


def test_a_gap_below_the_rounding_stops_once_the_graph_is_solved() -> None:
    # (QA 17: `kbsdm solve Tiger.pomdp --gap 1e-9` ran for ever: Tiger's 35-belief
    # graph is solved exactly in a few hundredths of a second, and the 1.34e-9
    # left is the bounds' rounding, which no trial removes)
    from tiger_model import tiger

    result = solve(tiger(), "sarsop", gap=1e-9, timeout=30, clock="work")
    assert not result.converged
    assert result.stopped == "belief graph solved exactly: the gap left is rounding"
    assert result.elapsed < 1.0  # of the 30 s budget: it stopped, it did not run out
    # Tiger's optimum (REFERENCE.md: 19.3713, cut to 4 decimals) is bracketed,
    # within 1e-9 of the values' size (100 / (1 - 0.95) = 2000)
    assert result.lower <= 19.37137 and result.upper >= 19.3713
    assert result.upper - result.lower <= 1e-9 * 2000
