"""PBVI uses its whole budget unless its belief set truly cannot grow, and says why it stopped.

An expansion whose *sampled* successors were all in the set once marked the set
"full", and the next sweep that raised nothing ended the run: Tiger with seed 19
stopped after 0.02 s at the blind bound -20 with 5 s to go (seeds 25, 32 and 33
too), parr95 with seed 7 at 6.525 (seed 6 reached 7.20018).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from tiger_model import tiger

from engine.formats import load_model
from planners.solvers import PBVI, solve

#: Tiger's optimum at discount 0.95 (../shared/models/REFERENCE.md: 19.3713, known
#: exactly; SARSOP's certified bounds at gap 1e-9 are 19.37136837 / 19.371368375).
TIGER_OPTIMUM = 19.371368


@pytest.mark.parametrize("seed", [19, 25, 32, 33, 0, 1])
def test_pbvi_reaches_the_tiger_optimum_whatever_the_seed(seed: int) -> None:
    r = solve(tiger(), "pbvi", seed=seed, timeout=2, clock="work")
    assert r.lower == pytest.approx(TIGER_OPTIMUM, abs=1e-5)
    assert r.lower <= TIGER_OPTIMUM + 1e-6  # (a lower bound)
    # Tiger's reachable beliefs are finitely many in floating point: the set holds
    # them all, and the values converged on it before the budget was spent
    assert r.stopped.startswith("values converged on a closed belief set")
    assert r.elapsed < 2 and not r.converged


def test_pbvi_goes_on_to_its_time_limit_when_the_set_can_still_grow() -> None:
    path = Path(__file__).resolve().parents[3].parent / "shared" / "models" / "parr95.95.POMDP"
    if not path.is_file():
        pytest.skip("../shared/models is absent")
    r = solve(load_model(path), "pbvi", seed=7, timeout=2, clock="work")
    # C++ SARSOP's bounds 7.20012 / 7.20104 (REFERENCE.md); seed 7 once stopped at 6.525
    assert 7.20012 - 1e-3 <= r.lower <= 7.20104 + 1e-9
    assert r.converged and r.stopped == "target gap reached"


def test_pbvi_names_the_reason_it_stopped() -> None:
    assert PBVI(seed=0, n_iterations=3).solve(tiger()).stopped == "iteration limit (n_iterations)"
    r = PBVI(seed=0, timeout=1e-4, clock="work").solve(tiger())
    assert r.stopped == "time limit"
    r = PBVI(seed=0, n_beliefs=3, timeout=2, clock="work").solve(tiger())
    assert r.n_beliefs == 3
    assert r.stopped == ("values converged on the belief set at its size cap of 3 beliefs, "
                         "n_beliefs")
