"""``planners.solvers.solve()`` checks its settings as the command line does.

Before: ``gap=nan`` ran to the end and returned the blind bounds, ``gap=0`` let
SARSOP run for ever on Tiger (its exactly solved belief graph leaves a rounding
gap of about 1e-9), PBVI's ``sweeps=0`` raised ZeroDivisionError, ``seed=-1``
numpy's ValueError, and Perseus's ``n_beliefs=-3`` and ``timeout=-1`` were
taken.  And without a seed PBVI and Perseus drew fresh entropy, so the same
work-clock call gave another result each time.
"""

from __future__ import annotations

import math

import pytest
from tiger_model import tiger

from engine.errors import SolverError
from planners.solvers import PBVI, Perseus, make_solver, solve


@pytest.mark.parametrize(
    "solver, settings, message",
    [
        ("sarsop", {"gap": math.nan}, r"setting `gap` must be a finite number greater than 0"),
        ("sarsop", {"gap": 0.0}, r"setting `gap` must be a finite number greater than 0, got 0"),
        ("pbvi", {"gap": -1e-3}, r"`gap` must be a finite number greater than 0"),
        ("qmdp", {"gap": math.inf}, r"`gap` must be"),
        ("pbvi", {"sweeps": 0}, r"solver `pbvi`: setting `sweeps` must be a whole number of "
                                r"at least 1, got 0"),
        ("pbvi", {"seed": -1}, r"setting `seed` must be None or a whole number of at least 0"),
        ("perseus", {"seed": 1.5}, r"setting `seed` must be None or a whole number"),
        ("perseus", {"n_beliefs": -3}, r"setting `n_beliefs` must be a whole number of at "
                                       r"least 1, got -3"),
        ("perseus", {"n_beliefs": None}, r"setting `n_beliefs` must be a whole number"),
        ("pbvi", {"n_beliefs": 0}, r"`n_beliefs` must be None or a whole number of at least 1"),
        ("pbvi", {"n_iterations": 0}, r"`n_iterations` must be None or a whole number"),
        ("sarsop", {"timeout": -1}, r"setting `timeout` must be None or a finite number of "
                                    r"seconds greater than 0, got -1"),
        ("fib", {"timeout": math.nan}, r"setting `timeout` must be"),
        ("perseus", {"tol": -1.0}, r"setting `tol` must be a finite number of at least 0"),
    ],
    ids=lambda v: str(v) if not isinstance(v, str) or " " not in v else None,
)
def test_settings_out_of_range_raise_a_solver_error(solver: str, settings: dict,
                                                      message: str) -> None:
    settings = {"timeout": 0.5, "clock": "work", **settings}  # (before, gap=0 ran on for ever)
    with pytest.raises(SolverError, match=message):
        solve(tiger(), solver, **settings)


def test_the_settings_classes_check_themselves() -> None:
    with pytest.raises(SolverError, match="`sweeps` must be"):
        PBVI(sweeps=0)
    with pytest.raises(SolverError, match="`n_beliefs` must be"):
        Perseus(n_beliefs=-3)
    with pytest.raises(SolverError, match="`gap` must be"):
        make_solver("sarsop", gap=0.0)


def test_the_gap_message_names_the_smallest_useful_gap() -> None:
    with pytest.raises(SolverError) as info:
        solve(tiger(), "sarsop", gap=0.0, timeout=0.5, clock="work")
    assert "1e-9 times" in (info.value.hint or "")


def test_initial_observed_needs_observable_factors() -> None:
    # (SARSOP ignored it on a plain POMDP; simulate refuses the same)
    with pytest.raises(SolverError, match="initial_observed needs a model with observable"):
        solve(tiger(), "sarsop", timeout=1, clock="work", initial_observed=True)


@pytest.mark.parametrize("solver", ["pbvi", "perseus"])
def test_randomized_solvers_are_reproducible_by_default(solver: str) -> None:
    runs = [solve(tiger(), solver, timeout=0.05, clock="work") for _ in range(3)]
    assert len({(r.lower, r.n_alphas, r.n_beliefs) for r in runs}) == 1
    cfg = make_solver(solver)
    assert cfg.seed == 0
    assert solve(tiger(), solver, seed=0, timeout=0.05, clock="work").lower == runs[0].lower
