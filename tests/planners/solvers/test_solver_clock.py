"""The solvers' clocks: wall, CPU and the deterministic work clock."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
from tiger_model import tiger

from engine.cli import main
from engine.errors import EngineError
from engine.formats import save_model
from engine.model import POMDP
from planners.solvers import WORK_RATE, solve
from planners.solvers.base import ProgressClock

SHARED = Path(__file__).resolve().parents[3].parent / "shared"
MODELS = SHARED / "models"


def _load(name: str) -> POMDP:
    if not MODELS.is_dir():
        pytest.skip("../shared/models is absent")
    from engine.formats import load_model

    return load_model(MODELS / name)


def _no_real_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make every real clock raise: a work-clock solve must never read one."""

    def boom() -> float:
        raise AssertionError("a work-clock solve read a real clock")

    for name in ("perf_counter", "process_time", "monotonic", "time"):
        monkeypatch.setattr(time, name, boom)


def _same(a, b) -> None:
    assert a.lower == b.lower and a.upper == b.upper
    assert a.n_alphas == b.n_alphas and a.n_beliefs == b.n_beliefs
    assert np.array_equal(a.policy.alphas, b.policy.alphas)
    assert np.array_equal(a.policy.actions, b.policy.actions)
    assert a.trace == b.trace and a.work == b.work and a.elapsed == b.elapsed


@pytest.mark.parametrize("solver", ["sarsop", "pbvi", "perseus"])
def test_two_work_clock_solves_are_identical(solver: str, monkeypatch) -> None:
    # 4x3 does not close within 0.3 work-s for any of the three, so the budget
    # (not convergence) ends each run: every scheduling decision is taken on the
    # work clock, and the two runs must agree bit for bit
    m = _load("4x3.95.POMDP")
    _no_real_clock(monkeypatch)
    runs = [solve(m, solver, timeout=0.3, seed=3, clock="work") for _ in range(2)]
    _same(*runs)
    assert runs[0].clock == "work" and not runs[0].converged


def test_a_work_budget_stops_the_run_with_consistent_bounds(monkeypatch) -> None:
    # Hallway: C++ SARSOP's certified bounds after 60 s are 0.994424 / 1.20555
    # (REFERENCE.md); no run may cross them, and 0.4 work-s is far from closing it
    m = _load("Hallway.pomdp")
    _no_real_clock(monkeypatch)
    seen = []
    r = solve(m, "sarsop", timeout=0.4, clock="work", progress=seen.append)
    assert not r.converged
    assert r.elapsed >= 0.4 and r.work == pytest.approx(r.elapsed * WORK_RATE)
    # the run stops at the first check after the budget: one trial or graph phase
    # of a 60-state model is far below 0.2 work-s
    assert r.elapsed < 0.6
    assert r.lower <= 1.20555 and r.upper >= 0.994424 and r.lower < r.upper
    assert r.policy.value(m.initial) == pytest.approx(r.lower, abs=1e-9)
    times = [p.elapsed for p in r.trace]
    assert times == sorted(times) and seen[-1] == r.trace[-1]
    assert seen[-1].lower == r.lower and seen[-1].upper == r.upper
    # a longer budget continues the same deterministic run: bounds no worse
    r2 = solve(m, "sarsop", timeout=0.8, clock="work")
    assert r2.lower >= r.trace[0].lower and r2.upper <= r.trace[0].upper


def test_work_clock_closes_tiger_to_the_known_optimum() -> None:
    # 19.3713: Tiger's optimum at discount 0.95 (REFERENCE.md)
    r = solve(tiger(), "sarsop", gap=1e-3, timeout=60, clock="work")
    assert r.converged and abs(r.lower - 19.3713) <= 1e-3 and r.upper >= 19.3713 - 1e-3


def test_cpu_clock_reads_process_time(monkeypatch) -> None:
    ticks = iter(np.arange(0.0, 100.0, 0.25))
    monkeypatch.setattr(time, "process_time", lambda: float(next(ticks)))
    c = ProgressClock(1.0, None, kind="cpu")
    assert c.elapsed == 0.25 and not c.expired()  # 2nd and 3rd reading
    assert c.elapsed == 0.75
    assert c.expired()  # 1.0 s of (fake) CPU time


def test_work_clock_counts_charges_only() -> None:
    c = ProgressClock(2.0, None, kind="work")
    c.charge(1.5 * WORK_RATE)
    assert c.elapsed == 1.5 and not c.expired()
    c.charge(0.5 * WORK_RATE)
    assert c.expired()


def test_unknown_clock_is_refused() -> None:
    with pytest.raises(EngineError, match="clock"):
        solve(tiger(), "sarsop", timeout=1, clock="cycles")
    with pytest.raises(EngineError, match="clock"):
        ProgressClock(1, None, kind="cycles")


def test_cli_solve_with_the_work_clock(tmp_path: Path, capsys) -> None:
    path = tmp_path / "tiger.pomdp"
    save_model(tiger(), path)
    reports = []
    for _ in range(2):
        assert main(["solve", str(path), "--clock", "work", "--timeout", "0.05",
                     "--json", "--quiet"]) == 0
        reports.append(json.loads(capsys.readouterr().out))
    a, b = reports
    assert a["clock"] == "work" and a["work_units"] > 0
    assert {k: a[k] for k in ("lower", "upper", "seconds", "alpha_vectors", "beliefs")} == {
        k: b[k] for k in ("lower", "upper", "seconds", "alpha_vectors", "beliefs")}
