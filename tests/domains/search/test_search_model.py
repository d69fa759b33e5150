"""The search POMDP compiled from kb/search (model.lp, map.lp, world.lp)."""

from __future__ import annotations

import shutil
from pathlib import Path

import clingo
import numpy as np
import pytest

from engine.belief import Belief, update
from engine.compile import compile_kb
from engine.model import POMDP
from planners.solvers import solve

ROOT = Path(__file__).resolve().parents[3]
KB = ROOT / "kb" / "search"
SHARED = ROOT / "../shared"


def kb_facts(*files: str) -> dict[str, list[tuple]]:
    """Ground kb/search files with clingo alone (independent of the compiler).

    The atoms that hold without run-time parameters: the facts of the
    grounding (run-time parameters are externals, left open by a plain
    grounding), and what follows from them in the one stable model.
    """
    ctl = clingo.Control(["--warn=none"])
    for f in files:
        ctl.load(str(KB / f))
    ctl.ground([("base", [])])
    held: list[clingo.Symbol] = []
    ctl.solve(on_model=lambda m: held.extend(m.symbols(atoms=True)))
    out: dict[str, list[tuple]] = {}
    for sym in held:
        args = tuple(
            a.string
            if a.type == clingo.SymbolType.String
            else a.number
            if a.type == clingo.SymbolType.Number
            else str(a)
            for a in sym.arguments
        )
        out.setdefault(sym.name, []).append(args)
    return out


@pytest.fixture(scope="module")
def model() -> POMDP:
    return compile_kb(KB)


@pytest.fixture(scope="module")
def facts() -> dict[str, list[tuple]]:
    return kb_facts("map.lp", "world.lp")


def state(m: POMDP, target: str, robot: str) -> int:
    return m.states.index({"target": target, "robot": robot})


def test_sizes_follow_the_map(model: POMDP, facts: dict) -> None:
    locs = sorted(a[0] for a in facts["location"])
    n = len(locs)
    assert n == 5
    assert model.n_states == n * n + 1  # target x robot + term
    assert model.states.specials == ("term",)
    assert model.n_actions == 2 * n  # go(L), report(L)
    assert model.n_observations == 3 * n + 1  # obs(L, 3 outcomes) + not_applicable
    assert model.observable == ("robot",)
    assert model.discount == pytest.approx(0.99)
    assert sorted(model.states.factor("target").values) == locs


def test_rows_are_distributions(model: POMDP) -> None:
    for a in range(model.n_actions):
        np.testing.assert_allclose(model.dense_T()[a].sum(axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose(model.dense_Z()[a].sum(axis=1), 1.0, atol=1e-12)
    assert model.initial.sum() == pytest.approx(1.0)


def test_initial_belief_robot_at_start_target_uniform(
    model: POMDP, facts: dict
) -> None:
    (start,) = facts["start"][0]
    b = Belief.initial(model)
    assert b.marginal("robot")[start] == pytest.approx(1.0)
    for p in b.marginal("target").values():
        assert p == pytest.approx(1 / 5)


def test_rewards_come_from_the_kb(model: POMDP) -> None:
    numbers = kb_facts("model.lp", "map.lp")
    (move,) = numbers["move_cost"][0]
    (win,) = numbers["report_reward"][0]
    (lose,) = numbers["report_penalty"][0]
    (illegal,) = numbers["illegal_move"][0]
    # The dissertation's numbers (chapter 8): -10 per move, +100 / -100 reports.
    assert (move, win, lose) == (-10, 100, -100)
    R = np.asarray(model.R).T  # model.R is (actions, states); index it [state, action]
    go = model.actions.index
    # kitchen-hall is 1 unit, hall-bathroom 2 (map.lp): cost proportional to distance.
    assert R[state(model, "bedroom", "kitchen"), go("go(hall)")] == move * 1
    assert R[state(model, "bedroom", "hall"), go("go(bathroom)")] == move * 2
    assert R[state(model, "bedroom", "bathroom"), go("go(hall)")] == move * 2
    # go to a non-neighbour: illegal, the robot stays and pays illegal_move.
    s = state(model, "bedroom", "kitchen")
    assert R[s, go("go(bedroom)")] == illegal
    assert model.dense_T()[go("go(bedroom)"), s, s] == 1.0
    for loc in ("kitchen", "bedroom"):
        assert R[state(model, loc, "hall"), go(f"report({loc})")] == win
        assert R[state(model, "hall", "hall"), go(f"report({loc})")] == lose
    assert R[model.states.index("term")].tolist() == [0.0] * model.n_actions


def test_belief_update_hand_derived(model: POMDP, facts: dict) -> None:
    ((acc,),) = facts["detector_accuracy"]
    ((fp,),) = facts["detector_false_positive"]
    assert (acc, fp) == ("0.7", "0.1")  # the numbers the hand derivation below uses
    b0 = Belief.initial(model)  # robot at kitchen, target uniform (1/5 each)
    a = model.actions.index("go(hall)")
    # Detected at hall: Bayes with Pr(det | target at hall) = 0.7, elsewhere 0.1:
    #   Pr(target = hall) = 0.2*0.7 / (0.2*0.7 + 0.8*0.1) = 0.14 / 0.22.
    b = update(model, b0, a, model.observations.index("obs(hall,detected)"))
    assert b.marginal("robot")["hall"] == pytest.approx(1.0)
    assert b.marginal("target")["hall"] == pytest.approx(0.14 / 0.22, abs=1e-12)
    assert b.marginal("target")["bedroom"] == pytest.approx(0.02 / 0.22, abs=1e-12)
    # Not detected: 0.2*0.3 / (0.2*0.3 + 0.8*0.9) = 0.06 / 0.78;
    # each other location 0.2*0.9 / 0.78 = 0.18 / 0.78.
    b = update(model, b0, a, model.observations.index("obs(hall,not_detected)"))
    assert b.marginal("target")["hall"] == pytest.approx(0.06 / 0.78, abs=1e-12)
    assert b.marginal("target")["kitchen"] == pytest.approx(0.18 / 0.78, abs=1e-12)


def test_sarsop_solves_it(model: POMDP) -> None:
    res = solve(model, "sarsop", timeout=5, seed=0)
    # From the kitchen the only legal move is to the hall (map.lp); any other
    # go is a stay that looks at the kitchen again, for one move's cost
    # (illegal_move = move_cost, model.lp).  Reporting at once with the
    # uniform prior is worth 0.2*100 - 0.8*100 = -60, so the first action
    # is a move or a stay, and costs exactly one move (-10).
    b0 = Belief.initial(model)
    a0 = res.policy.action(b0)
    assert model.actions.label(a0).startswith("go(")
    s0 = int(np.argmax(b0.p))
    assert model.R[a0, s0] == -10
    # Certain of the target at the robot's location: report it.
    s = state(model, "hall", "hall")
    b = np.zeros(model.n_states)
    b[s] = 1.0
    assert model.actions.label(res.policy.action(b)) == "report(hall)"
    # Bounded by the best case: report at once (+100) -- nothing can pay more.
    assert res.lower <= 100


@pytest.mark.skipif(
    not (SHARED / "data" / "sarp_scene_graphs").is_dir(), reason="../shared/data absent"
)
def test_compiles_next_to_a_generated_learned_lp(tmp_path: Path, model: POMDP) -> None:
    from domains.search.potentials import build_learned

    kb = tmp_path / "search"
    shutil.copytree(KB, kb)
    # one room type, one placement per scene: quick, and enough to have a file
    build_learned(
        SHARED / "data", 0, out=kb / "learned.lp", rooms=["bathroom"], placements=1
    )
    assert model.digest() == compile_kb(kb).digest()


def test_report_stake_parameter() -> None:
    # `--set report_stake=S`: reports pay +-S; without it the KB's +-100, the
    # same model as with report_stake=100 (same digest, which names the
    # experiment's saved policies).
    from domains.search.experiment import compile_search

    base, stake = compile_search(), compile_search(report_stake=70)
    a = base.actions.labels.index("report(kitchen)")
    assert sorted(set(base.R[a][: base.n_states - 1].tolist())) == [-100.0, 100.0]
    assert sorted(set(stake.R[a][: stake.n_states - 1].tolist())) == [-70.0, 70.0]
    g = base.actions.labels.index("go(hall)")
    np.testing.assert_array_equal(base.R[g], stake.R[g])  # moves cost the same
    assert base.digest() == compile_search(report_stake=100).digest()
