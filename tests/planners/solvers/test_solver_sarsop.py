"""SARSOP against exact values and the C++ SARSOP reference bounds (REFERENCE.md)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from tiger_model import tiger

from engine.model import POMDP, explicit_pomdp
from planners.solvers import SARSOP, Progress, solve

SHARED = Path(__file__).resolve().parents[3].parent / "shared"
MODELS = SHARED / "models"


def test_tiger_closes_to_the_known_optimum() -> None:
    # 19.3713: REFERENCE.md ("Tiger's optimum at discount 0.95 is 19.3713 (known exactly)")
    seen: list[Progress] = []
    r = solve(tiger(), "sarsop", gap=1e-3, timeout=60, progress=seen.append)
    assert r.converged and r.upper - r.lower <= 1e-3
    assert r.lower - 1e-3 <= 19.3713 <= r.upper + 1e-3
    assert abs(r.lower - 19.3713) <= 1e-3
    assert r.policy.value(tiger().initial) == pytest.approx(r.lower, abs=1e-12)
    assert seen and seen[-1].lower == r.lower and seen[-1].upper == r.upper
    assert r.solver == "sarsop" and r.trace[-1] == seen[-1]


def test_settings_object_and_terminal_states() -> None:
    # a two-step chain ending in an absorbing zero-reward state: optimum 1 + 0.9 * 2 = 2.8
    m = explicit_pomdp(
        states=["a", "b", "end"], actions=["go"], observations=["o"],
        transition=lambda s, a, sp_: float({"a": "b", "b": "end", "end": "end"}[s] == sp_),
        observation=lambda a, sp_, o: 1.0, reward=lambda s, a: {"a": 1.0, "b": 2.0, "end": 0.0}[s],
        discount=0.9, initial={"a": 1.0}, terminal=["end"],
    )
    r = SARSOP(timeout=10, gap=1e-6).solve(m)
    assert r.converged and r.lower == pytest.approx(2.8, abs=1e-6) and r.upper == pytest.approx(2.8, abs=1e-6)


# The 'precision' rows of /work/shared/models/REFERENCE.md: C++ SARSOP closed these to 1e-3, so
# (lower, upper) there bracket the optimum within 1e-3.
PRECISION = {
    "Tiger.pomdp": (19.3711, 19.3721),
    "tiger.95.POMDP": (19.3711, 19.3721),
    "tiger.aaai.POMDP": (1.93301, 1.9339),
    "1d.POMDP": (1.26034, 1.26133),
    "parr95.95.POMDP": (7.20012, 7.20104),
    "zmdp-paint95.pomdp": (20.0, 20.001),
    "shuttle.95.POMDP": (32.889, 32.8897),
    "light_maze-fixed.POMDP": (0.857375, 0.857375),
    "4x3.95.POMDP": (1.88988, 1.89085),
    "cheese.95.POMDP": (3.48525, 3.48624),
    "zmdp-mini-hall2.pomdp": (2.71415, 2.71502),
    "RockSample_4_4.pomdp": (17.9245, 17.9245),
}

# Rows SARSOP did not close in 60 s: its certified (lower, upper).  Ours must stay consistent.
TIMEOUT = {
    "zmdp-network.pomdp": (247.11, 247.177),
    "zmdp-tiger-grid.pomdp": (2.25167, 2.5318),
    "Hallway.pomdp": (0.994424, 1.20555),
    "Hallway2.pomdp": (0.356393, 0.904658),
    "TagAvoid.pomdp": (-6.20107, -1.96443),
    "RockSample_5_5.pomdp": (19.2369, 20.4499),
    "aloha-10max.POMDP": (535.073, 544.763),
}


def _load(name: str) -> POMDP:
    if not MODELS.is_dir():
        pytest.skip("../shared/models is absent")
    from engine.formats import load_model  # (a broken import fails, it does not skip)

    return load_model(MODELS / name)


@pytest.mark.parametrize("name", sorted(PRECISION))
def test_closes_the_precision_rows(name: str) -> None:
    lo_ref, up_ref = PRECISION[name]
    r = solve(_load(name), "sarsop", gap=1e-3, timeout=40)
    assert r.converged, (r.lower, r.upper)
    assert r.upper - r.lower <= 1e-3 + 1e-12
    # both intervals contain V*(b0): they overlap, up to REFERENCE.md's printing
    # precision (6 significant digits: half a unit of the last one)
    assert r.lower <= up_ref + _printed(up_ref) and r.upper >= lo_ref - _printed(lo_ref)


def _printed(x: float) -> float:
    """Half a unit of the 6th significant digit of ``x`` (how REFERENCE.md rounds)."""
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(x))) - 5) if x else 0.0


@pytest.mark.parametrize("name", sorted(TIMEOUT))
def test_bounds_consistent_with_reference(name: str) -> None:
    lo_ref, up_ref = TIMEOUT[name]
    m = _load(name)
    r = solve(m, "sarsop", timeout=1.5)
    assert r.lower <= r.upper + 1e-9
    assert r.lower <= up_ref + 1e-6 and r.upper >= lo_ref - 1e-6
    assert r.policy.value(m.initial) == pytest.approx(r.lower, abs=1e-9)
    # the bounds improve on the initial blind / FIB bounds they start from
    first = r.trace[0]
    assert r.lower >= first.lower - 1e-12 and r.upper <= first.upper + 1e-12


def test_alpha_vectors_are_lower_bounds_at_every_state_of_tiger() -> None:
    # every vector is the value of a plan, so it never exceeds the optimal value at any belief;
    # check at the corners against the exact optimum there: V*(certain left) = 10 / (1 - .95) ... at
    # most the MDP value 200 (QMDP), and at uniform at most 19.3713 + 1e-3
    r = solve(tiger(), "sarsop", timeout=30)
    assert np.all(r.policy.alphas @ np.array([0.5, 0.5]) <= 19.3713 + 1e-3)
    assert np.all(r.policy.alphas <= 200.0 + 1e-9)


def test_rewards_too_large_for_certified_bounds_are_refused() -> None:
    # Tiger with -1e25 for the wrong door: values up to 2e26, past what double
    # precision certifies (before: an upper bound below the lower, "converged")
    from engine.errors import SolverError
    from planners.solvers import solve

    base = tiger()
    R = np.where(base.R == -100.0, -1e25, base.R)
    big = dataclasses.replace(base, R=R)
    for name in ("sarsop", "pbvi", "perseus", "qmdp", "fib"):
        with pytest.raises(SolverError, match="rewards up to 1e\\+25 in size") as err:
            solve(big, name, timeout=1, clock="work")
        assert "rescale the rewards" in (err.value.hint or "")
    # -2e13: values 4e14, past 1e9 (before, under a cap of 1e15: an upper bound
    # 0.01 below the lower, reported as converged)
    with pytest.raises(SolverError, match="rewards up to 2e\\+13"):
        solve(dataclasses.replace(base, R=np.where(base.R == -100.0, -2e13, base.R)), "sarsop",
              timeout=1, clock="work")
    fine = dataclasses.replace(base, R=np.where(base.R == -100.0, -1e7, base.R))
    result = solve(fine, "sarsop", timeout=1, clock="work")  # 2e8 still fits
    assert result.lower <= result.upper


def test_pruning_forms_its_product_in_blocks_past_the_limit(monkeypatch) -> None:
    # a 2-state model reached 130,233 beliefs x 32,534 vectors: one product asked for
    # 31.6 GiB and crashed; past PRUNE_BLOCK entries it goes in blocks of rows, with
    # the same argmax per row, so the solve is the same
    import scipy.sparse as sparse

    import planners.solvers.sarsop as sarsop_module
    from planners.solvers import solve
    from test_solver_bounds import random_model

    rng = np.random.default_rng(0)
    B, G = rng.random((1000, 7)), rng.random((300, 7))
    full = np.asarray(B @ G.T).argmax(axis=1)
    monkeypatch.setattr(sarsop_module, "PRUNE_BLOCK", 5000)
    assert np.array_equal(sarsop_module._best_rows(B, G), full)
    assert np.array_equal(sarsop_module._best_rows(sparse.csr_matrix(B), G), full)
    model = random_model(3, S=6, A=3, O=3, discount=0.95)
    monkeypatch.setattr(sarsop_module, "PRUNE_BLOCK", 1)  # (every pruning row by row)
    small = solve(model, "sarsop", timeout=1.0, clock="work", seed=0)
    monkeypatch.setattr(sarsop_module, "PRUNE_BLOCK", 1 << 25)
    whole = solve(model, "sarsop", timeout=1.0, clock="work", seed=0)
    assert (small.lower, small.upper) == (whole.lower, whole.upper)
    assert np.array_equal(small.policy.alphas, whole.policy.alphas)


def test_a_direct_solve_says_why_it_stopped() -> None:
    # SARSOP(...).solve() (not only planners.solvers.solve) fills SolveResult.stopped:
    # Tiger closes within 1e-3 in well under 60 s; a 1e-9 gap within 0.005 work-s
    # cannot (its belief graph is solved at about 0.03 work-s; after that the 1e-9
    # gap is rounding, the third reason, test_solver_stall.py)
    closed = SARSOP(timeout=60, gap=1e-3).solve(tiger())
    assert closed.converged and closed.stopped == "target gap reached"
    cut = SARSOP(timeout=0.005, gap=1e-9, clock="work").solve(tiger())
    assert not cut.converged and cut.stopped == "time limit"
