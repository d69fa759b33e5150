"""The section 5.4 baselines and trials in the per-query MOMDP.

Expected action sequences follow from the KB's facts (behaviours.lp
predefined/3, legal_in via moves/loops; costs.lp random_plus_budget(thomason16, 50),
ask cost 50, ask accuracy 0.7).
"""

from __future__ import annotations

import numpy as np
import pytest

from domains.objects.baselines import (
    Predefined,
    PredefinedPlus,
    Random,
    RandomPlus,
    make_agent,
    run_trial,
)
from planners.objects import build, settings

SEQUENCE = ("ask", "look", "press", "grasp", "lift", "lower", "drop")
# the status each behaviour of SEQUENCE reaches when it succeeds
REACHED = {
    "ask": "start",
    "look": "looked",
    "press": "looked",
    "grasp": "grasped",
    "lift": "lifted",
    "lower": "lowered",
    "drop": "dropped",
}


@pytest.fixture(scope="module")
def world():
    m = build(["blue"])
    return m, settings(["blue"])


def _label(m, a):
    return m.actions.labels[a]


def test_settings_from_the_kb(world):
    _, st = world
    assert st.sequence == SEQUENCE
    assert st.budget == 50
    assert st.legal["grasped"] == {"lift"}
    assert st.legal["looked"] == {"grasp", "push", "press"}
    assert settings(["blue"], dataset="sinapov14").sequence == (
        "look",
        "poke",
        "grasp",
        "lift",
        "drop",
    )


def test_predefined_runs_the_sequence_then_reports(world):
    m, st = world
    agent = Predefined(m, st, seed=0)
    done = []
    for _ in SEQUENCE:
        a = _label(m, agent.act())
        done.append(a)
        agent.observe(
            f"o({REACHED[a]},t(blue,yes,nil))"
        )  # informative where it succeeds
    assert tuple(done) == SEQUENCE
    assert _label(m, agent.act()).startswith("report(")


def test_predefined_plus_repeats_a_failed_grasp(world):
    m, st = world
    agent = PredefinedPlus(m, st, seed=0)
    for expect, o in (
        ("ask", "o(start,t(blue,no,nil))"),
        ("look", "o(looked,t(blue,no,nil))"),
        ("press", "o(looked,t(blue,no,nil))"),
        ("grasp", "o(looked,na)"),
    ):
        assert _label(m, agent.act()) == expect
        agent.observe(o)  # the grasp fails: still `looked`, no reading
    assert (
        _label(m, agent.act()) == "grasp"
    )  # lift is illegal in `looked`: repeat grasp
    agent.observe("o(grasped,t(blue,no,nil))")
    assert _label(m, agent.act()) == "lift"
    # plain Predefined goes on to the (now illegal) lift
    plain = Predefined(m, st, seed=0)
    for o in (
        "o(start,t(blue,no,nil))",
        "o(looked,t(blue,no,nil))",
        "o(looked,t(blue,no,nil))",
        "o(looked,na)",
    ):
        plain.act()
        plain.observe(o)
    assert _label(m, plain.act()) == "lift"


def test_random_plus_stays_legal_and_reports_after_the_budget(world):
    m, st = world
    for seed in range(10):
        agent = RandomPlus(m, st, seed=seed)
        a = _label(m, agent.act())
        assert a in {"look", "ask"}  # legal at the start (look; ask anywhere)
        if a == "ask":  # ask costs 50 = the budget: the next action is a report
            agent.observe("o(start,t(blue,yes,nil))")
            # after one ask saying yes, Pr(blue = yes) = 0.7: report yes
            assert _label(m, agent.act()) == "report(t(blue,yes,nil))"


def test_random_draws_illegal_actions_and_reports(world):
    m, st = world
    agent = Random(m, st, seed=1)
    seen = {_label(m, agent.act()) for _ in range(300)}
    assert seen == set(m.actions.labels)  # 13 actions, 300 draws


def test_same_seed_same_trials(world):
    m, st = world

    def costs(seed):
        rng = np.random.default_rng(seed)
        agent = make_agent("random_plus", m, st, seed=seed)
        return [run_trial(m, agent, {"blue": True}, rng=rng) for _ in range(20)]

    assert costs(4) == costs(4)
    assert costs(4) != costs(5)


def test_predefined_plus_trial_cost_without_failures(world):
    m, st = world
    trial = run_trial(
        m, PredefinedPlus(m, st, seed=0), {"blue": False}, rng=np.random.default_rng(0)
    )
    # each behaviour once when none fails: 50 (ask) + 0.5 + 22 + 22 + 11.1 + 10.6 + 9.8
    # (costs.lp defaults); a failure repeats one, so the cost is at least that
    assert trial.cost >= 126.0 - 1e-9
    assert trial.steps >= 8


def test_momdp_controller_acts_legally_and_reports(tmp_path):
    from planners.controller import Controller
    from planners.objects import KB_DIR, Confusion, plan, write_learned

    # look reads blue right 9 times in 10 either way (hand-set counts)
    write_learned(tmp_path, {("look", "blue"): Confusion(tp=9, fp=1, fn=1, tn=9)})
    kb = [KB_DIR, tmp_path]
    m, res = plan(["blue"], kb=kb, timeout=2.0, seed=0)
    st = settings(["blue"], kb=kb)

    class Recorder(Controller):
        """Records (observed status, action) pairs."""

        def reset(self, prior=None, *, seed=None):
            super().reset(prior, seed=seed)
            self.status, self.log = "start", []

        def act(self):
            a = super().act()
            self.log.append((self.status, m.actions.labels[a]))
            return a

        def observe(self, o, *, action=None):
            self.status = m.observations.labels[o].split(",")[0][2:]
            return super().observe(o, action=action)

    agent = Recorder(m, res.policy)
    for seed in range(5):
        trial = run_trial(
            m, agent, {"blue": seed % 2 == 0}, rng=np.random.default_rng(seed)
        )
        assert agent.log[-1][1].startswith("report(")
        for status, a in agent.log[:-1]:
            assert a == "ask" or a in st.legal[status], (status, a)
        # the cheapest informative behaviour is look (0.5, costs.lp): it comes first
        assert agent.log[0][1] == "look"
        assert trial.steps == len(agent.log)


def test_random_plus_budget_per_data_set():
    # costs.lp: 50 for thomason16 (simulator_ijcai.py), 13 for sinapov14 (the same
    # 3.9 mean-cost behaviours at Sinapov14's costs)
    assert settings(["blue"], dataset="thomason16").budget == 50
    assert settings(["blue"], dataset="sinapov14").budget == 13


def test_nominal_costs_leave_out_the_illegal_penalty(world):
    from domains.objects.baselines import _nominal_costs

    m, _ = world
    c = dict(zip(m.actions.labels, _nominal_costs(m), strict=True))
    # costs.lp defaults (constructor.py:448-466) and ask cost 50; reports cost 0
    assert c["look"] == pytest.approx(0.5) and c["lift"] == pytest.approx(11.1)
    assert c["ask"] == pytest.approx(50.0) and c["reinit"] == pytest.approx(10.0)
    assert c["report(t(blue,yes,nil))"] == 0.0
    # Predefined's trial cost is the sum of its behaviours' own costs, failures and
    # illegal steps included, while its reward carries the -1000 penalty of an
    # illegal step (illegal_reward = -2 * 500)
    illegal = 0
    for seed in range(30):
        t = run_trial(
            m,
            Predefined(m, world[1], seed=0),
            {"blue": True},
            rng=np.random.default_rng(seed),
        )
        assert t.cost == pytest.approx(126.0)  # 50 + 0.5 + 22 + 22 + 11.1 + 10.6 + 9.8
        # each illegal step adds -1000 in place of its own cost (at most 22)
        extra = t.reward - (500 if t.correct else -500) + t.cost
        assert extra == pytest.approx(0.0, abs=1e-9) or extra <= -(1000 - 22) + 1e-9
        illegal += extra < -1
    assert 0 < illegal < 30  # a failed move (0.05 each) makes a later step illegal


def test_trial_bounds_of_the_shipped_sinapov14_model():
    # kb/objects/costs.lp: the dearest Sinapov14 behaviours (grasp, push) cost 22.0 (no
    # behaviour earns), the report is worth +-100 and an illegal action -2 x 100 = -200.
    # A trial takes at most 100 actions, one report at most (the last):
    # cost in [0, 100 x 22.0]; reward in [99 x -200 + -200, 100] (a report at once).
    from domains.objects.baselines import MAX_STEPS, trial_bounds
    from planners.objects import build

    model = build(["blue", "heavy"], dataset="sinapov14")
    assert MAX_STEPS == 100
    b = trial_bounds(model)
    assert b["cost"] == (0.0, pytest.approx(2200.0))
    assert b["reward"] == (pytest.approx(-20000.0), pytest.approx(100.0))
