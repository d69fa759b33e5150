"""``kbsdm solve --initial-observed``: the flag reaches the solver, and only sarsop takes it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_solver_momdp import rock_corridor  # same folder (pytest puts it on sys.path)

from engine.cli import main
from engine.formats import save_model
from planners.solvers import SARSOP


@pytest.fixture
def spread_start(tmp_path: Path) -> tuple[Path, object]:
    """The rock corridor, robot at c0 (rock good 0.1) or at the rock's cell c2 (good 0.9).

    Seen, the start tells where to sample at once; unseen, the first action is a guess,
    so the two quantities differ (by about 0.24 here).
    """
    m = rock_corridor(("robot",))
    b0 = np.zeros(m.n_states)
    for cell, good in (("c0", 0.1), ("c2", 0.9)):
        b0[m.states.index({"robot": cell, "rock": "good"})] = 0.5 * good
        b0[m.states.index({"robot": cell, "rock": "bad"})] = 0.5 * (1.0 - good)
    m = m.replace(initial=b0)
    path = tmp_path / "corridor.npz"
    save_model(m, path)
    return path, m


def test_initial_observed_flag_gives_the_solvers_seen_start_bounds(spread_start, capsys) -> None:
    path, model = spread_start
    # reference: the solver called directly with initial_observed=True (its own test checks
    # that quantity against each conditional belief solved alone)
    want = SARSOP(timeout=20, gap=1e-5, initial_observed=True).solve(model)
    assert main(["solve", str(path), "--initial-observed", "--gap", "1e-5", "--timeout", "20",
                 "--json", "--quiet"]) == 0
    seen = json.loads(capsys.readouterr().out)
    assert seen["initial_observed"] is True and seen["converged"] is True
    assert abs(seen["lower"] - want.lower) <= 1e-5 and abs(seen["upper"] - want.upper) <= 1e-5
    assert main(["solve", str(path), "--gap", "1e-5", "--timeout", "20", "--json",
                 "--quiet"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert plain["initial_observed"] is False
    # seeing the start is worth more here: both closed to 1e-5, the intervals are disjoint
    # (so a flag that did not reach the solver would fail this)
    assert seen["lower"] > plain["upper"] + 0.1


def test_initial_observed_is_refused_for_other_solvers(spread_start, capsys) -> None:
    path, _ = spread_start
    with pytest.raises(SystemExit) as info:  # a usage error, before any work
        main(["solve", str(path), "--solver", "pbvi", "--initial-observed", "--quiet"])
    assert info.value.code == 2
    assert "--initial-observed applies to the sarsop solver" in capsys.readouterr().err


def test_an_option_of_another_solver_is_named_as_such() -> None:
    """QA 23: solve(m, "pbvi", initial_observed=True) said `PBVI.__init__() got an
    unexpected keyword argument`, Python's constructor wording."""
    from tiger_model import tiger

    from engine.errors import SolverError
    from planners.solvers import solve

    with pytest.raises(SolverError) as err:
        solve(tiger(), "pbvi", timeout=1, initial_observed=True)
    assert err.value.message == ("`initial_observed` is not an option of the pbvi solver "
                                 "(it is an option of sarsop)")
    assert "__init__" not in err.value.render()
    with pytest.raises(SolverError) as err:
        solve(tiger(), "perseus", timeout=1, n_belief=10)
    assert err.value.message == "`n_belief` is not an option of the perseus solver"
    assert err.value.hint == "Did you mean `n_beliefs`?"
