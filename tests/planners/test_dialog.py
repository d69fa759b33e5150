"""Tests for planners.dialog: thresholds, entropy fluctuation and Algorithm 1."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from engine.compile import compile_kb
from engine.errors import EngineError, KnowledgeError
from engine.kb_edit import list_entities
from planners.dialog import (
    Decision,
    DualTrackManager,
    ManagerSettings,
    belief_threshold,
    entropy_fluctuates,
    fluctuation_budget,
    kb_root_size,
    reword_threshold,
)

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture()
def kb(tmp_path: Path) -> Path:
    root = tmp_path / "dialog"
    shutil.copytree(
        REPO / "kb" / "dialog", root, ignore=shutil.ignore_patterns("learned.lp")
    )
    return root


def never(model, belief) -> int:  # scripted flows must not consult the policy
    raise AssertionError("the policy was consulted")


# ------------------------------------------------------------- thresholds
@pytest.mark.parametrize(
    ("kb_size", "k", "tau", "code", "delta"),
    [
        # Hand-computed: k = floor(sqrt(|KB|)); tau = 1/(1+e^-k) - 1/k.
        # 17 -> k=4: 0.98201379 - 0.25 = 0.73201379 (1 - tau = 0.26798621,
        # the PR 4 code's 0.2680 in original-parameters.md 1.1).
        (17, 4, 0.7320137900, 0.2679862100, 4),
        # 26 -> k=5: 0.99330715 - 0.2 = 0.79330715 (code 0.2067).
        (26, 5, 0.7933071491, 0.2066928509, 5),
        # 37 -> k=6: 0.99752738 - 1/6 = 0.83086071 (code 0.1691); e^-6 = 0.00247875.
        (37, 6, 0.8308607102, 0.1691392898, 6),
        # 101 -> k=10: 0.99995460 - 0.1.
        (101, 10, 0.8999546021, 0.1000453979, 10),
        # 1 -> k=1: 0.73105858 - 1 (a negative threshold: always exceeded).
        (1, 1, -0.2689414214, 1.2689414214, 1),
        # 21 (5 items x 4 recipients + term) -> k=4, like 17.
        (21, 4, 0.7320137900, 0.2679862100, 4),
    ],
)
def test_thresholds(kb_size: int, k: int, tau: float, code: float, delta: int) -> None:
    assert kb_root_size(kb_size) == k
    assert belief_threshold(kb_size) == pytest.approx(tau, abs=1e-9)
    assert belief_threshold(kb_size, "code") == pytest.approx(code, abs=1e-9)
    assert fluctuation_budget(kb_size) == delta


def test_threshold_edges() -> None:
    assert kb_root_size(24) == 4 and kb_root_size(25) == 5  # floor, exactly
    assert fluctuation_budget(17, offset=6) == 0  # max(0, 4 - 6)
    with pytest.raises(EngineError, match="at least 1"):
        belief_threshold(0)
    with pytest.raises(KnowledgeError, match="belief_threshold_form"):
        belief_threshold(17, "other")


@pytest.mark.parametrize(
    ("entropies", "expected"),
    [
        ((1.0, 2.0, 1.0), True),  # up, then down
        ((2.0, 1.0, 2.0), True),  # down, then up
        ((3.0, 2.0, 1.0), False),  # down, down
        ((1.0, 2.0, 3.0), False),  # up, up
        ((1.0, 1.0, 1.0), False),  # sign(0) = +1 twice
        ((1.0, 1.0, 0.5), True),  # +1 (flat) then -1
        ((2.0, 1.0, 1.0), True),  # -1 then +1 (flat)
        ((1.0, 2.0), False),  # fewer than three beliefs
        ((9.0, 1.0, 2.0, 3.0), False),  # only the last three count
    ],
)
def test_entropy_fluctuation(entropies: tuple[float, ...], expected: bool) -> None:
    assert entropy_fluctuates(entropies) is expected


def test_reword_threshold() -> None:
    coefficients = (-0.00104921, 0.0916123, 1.21017)
    # Hand-computed: x = 20: -0.00104921*400 + 0.0916123*20 + 1.21017 = 2.622732.
    assert reword_threshold(20, coefficients) == pytest.approx(2.622732, abs=1e-6)
    # original-parameters.md 1.1 (derived): n = 3 (x = 9) gives 1.950.
    assert reword_threshold(9, coefficients) == pytest.approx(1.950, abs=5e-4)
    # Past the parabola's peak x* = 0.0916123 / (2 * 0.00104921) = 43.657 the
    # threshold is held: C + B^2 / (4|A|) = 1.21017 + 1.99979 = 3.20996 (by hand);
    # the raw fit at x = 100 would be -0.1225.
    assert reword_threshold(100, coefficients) == pytest.approx(3.20996, abs=1e-5)
    assert reword_threshold(44, coefficients) == reword_threshold(100, coefficients)


def test_settings_come_from_the_kb(kb: Path) -> None:
    s = ManagerSettings.from_kb(kb)
    assert s.threshold_form == "dissertation"
    assert (s.fluctuation_offset, s.window, s.max_turns) == (0, 3, 50)
    assert s.reword == pytest.approx((-0.00104921, 0.0916123, 1.21017))
    assert ("java", "item", "coffee") in s.lexicon and (
        "nope",
        "polar",
        "no",
    ) in s.lexicon
    text = (kb / "manager.lp").read_text().replace("max_turns(50).", "")
    (kb / "manager.lp").write_text(text)
    with pytest.raises(KnowledgeError, match="max_turns"):
        ManagerSettings.from_kb(kb)


def test_a_folder_that_is_no_dialog_kb_is_named_so(tmp_path: Path) -> None:
    """QA 23: `kbsdm dialog kb/intention` said one fact was missing
    (belief_threshold_form), as if the rest were a dialog KB."""
    (tmp_path / "facts.lp").write_text("person(ann).\n")
    with pytest.raises(KnowledgeError) as err:
        ManagerSettings.from_kb(tmp_path)
    assert err.value.message.startswith(f"{tmp_path} is not a dialog knowledge base")
    assert "belief_threshold_form" not in err.value.message.split(":")[0]


# --------------------------------------------------------------- manager
def test_beliefs_start_uniform_and_first_turn_rewords(kb: Path) -> None:
    m = DualTrackManager(kb, policy=never)
    assert m.kb_size == 21  # 1 task x 5 items x 4 recipients + term
    live = ~m.model.terminal
    assert np.allclose(m.b.p[live], 1 / 20) and m.b.p[~live].sum() == 0
    assert np.allclose(m.b_plus.p[~m.plus.terminal], 1 / 30)
    # H(uniform over 20) = ln 20 = 2.996 > h(20) = 2.623: "How can I help you?"
    assert m.entropy() == pytest.approx(math.log(20))
    assert m.decide().kind == "reword"
    # Unknown marginals of a uniform b+: 1/5 (recipients), 1/6 (items).
    assert m.unknown_marginals() == pytest.approx({"recipient": 0.2, "item": 1 / 6})


def test_knowledge_track_ignores_wh_answers(kb: Path) -> None:
    m = DualTrackManager(kb, policy=never)
    before = m.b_plus.p.copy()
    m.observe("ask(recipient)", "heard(recipient,alice)")
    assert np.array_equal(m.b_plus.p, before)
    # params.lp: wh accuracy 80% for up to 3 values, 1 point less per further
    # value -> 0.79 with 4 recipients; uniform prior -> posterior 0.79.
    assert m.b.marginal("recipient")["alice"] == pytest.approx(0.79)
    m.observe("confirm(recipient,alice)", "no")
    # Hand-derived Bayes on b+: alice 0.2/5, others 0.8/5 -> alice 0.2/3.4.
    assert m.b_plus.marginal("recipient")["alice"] == pytest.approx(0.2 / 3.4)


def unknown_recipient_by_hand(denials: dict[str, int], recipients: int) -> float:
    """P(recipient = unknown) after `denials[r]` "no" answers to confirm(recipient, r).

    Independent Bayes: a "no" has likelihood 0.2 for the named value and 0.8
    for every other value (confirm_accuracy 0.8); the prior is uniform over
    the known recipients plus unknown.
    """
    total = sum(denials.values())
    weights = {
        r: 0.2 ** denials.get(r, 0) * 0.8 ** (total - denials.get(r, 0))
        for r in range(recipients)
    }
    unknown = 0.8**total
    return unknown / (unknown + sum(weights.values()))


def test_table_6_3_flow_learns_nate(kb: Path) -> None:
    """The dissertation's Table 6.3: "deliver coffee to Nate", Nate unknown.

    The flow is scripted (no policy): the request is heard with a random
    recipient (Nate is not a word of the KB), the user confirms the coffee and
    denies every known recipient; the knowledge track then asks the name,
    Nate is added, and one confirmation completes the request.
    """
    m = DualTrackManager(kb, policy=never)
    assert m.decide().kind == "reword"
    m.observe_request({"task": "delivery", "item": "coffee", "recipient": "bob"})
    m.observe("confirm(item,coffee)", "yes")
    recipients = ("alice", "bob", "carol", "erin")
    denials: dict[str, int] = {}
    fired_at = None
    for turn, r in enumerate(recipients * 3):
        if m.augmentation_due() is not None:
            fired_at = turn
            break
        assert m.delta <= m.budget
        m.observe(f"confirm(recipient,{r})", "no")
        denials[recipients.index(r)] = denials.get(recipients.index(r), 0) + 1
        assert m.unknown_marginals()["recipient"] == pytest.approx(
            unknown_recipient_by_hand(denials, 4)
        )
    # By hand: after all four denied once, 0.5; twice, 0.8 > tau_b(21) = 0.732
    # (after seven denials 0.696): the trigger fires after the 8th denial.
    assert fired_at == 8
    assert m.decide().kind == "augment" and m.decide().sort == "recipient"
    assert m.augment("recipient", "nate") is True
    assert "nate" in m.values("recipient") and m.kb_size == 26
    # b <- b+ carried over: unknown became nate (0.8 as computed by hand);
    # the confirmed coffee survives (b+ saw the confirmation).
    assert m.b.marginal("recipient")["nate"] == pytest.approx(0.8)
    assert max(m.b.marginal("item"), key=m.b.marginal("item").get) == "coffee"
    assert m.delta == 0 and m.unknown_marginals()["recipient"] == pytest.approx(1 / 6)
    m.observe("confirm(recipient,nate)", "yes")
    assert m.most_likely_report() == "report(delivery,coffee,nate)"
    # The KB file holds the new entity and the KB still compiles with it.
    assert (kb / "learned.lp").read_text().endswith("recipient(nate).\n")
    assert "nate" in list_entities(kb, "recipient")["recipient"]
    assert compile_kb(kb).n_states == 26
    assert DualTrackManager(kb, policy=never).kb_size == 26  # a later run knows nate


def test_turn_limit_reports_most_likely(kb: Path) -> None:
    (kb / "manager.lp").write_text(
        (kb / "manager.lp").read_text().replace("max_turns(50).", "max_turns(2).")
    )
    m = DualTrackManager(kb, policy=lambda model, b: model.actions.index("ask(item)"))
    m.observe_request({"item": "phone", "recipient": "erin"})
    assert m.decide() == m.decide()  # deciding does not change the state
    m.observe("ask(item)", "heard(item,phone)")
    d = m.decide()
    assert (d.kind, d.action) == ("report", "report(delivery,phone,erin)")


def test_augmenting_a_known_name_merges(kb: Path) -> None:
    m = DualTrackManager(kb, policy=never)
    assert m.augment("recipient", "alice") is False
    assert m.kb_size == 21 and not (kb / "learned.lp").exists()
    # unknown's mass (1/5) joins alice's (1/5), items uniform over 5.
    assert m.b.marginal("recipient")["alice"] == pytest.approx(0.4)
    with pytest.raises(EngineError):
        m.augment("task", "cleaning")
    with pytest.raises(EngineError, match="knowledge track"):
        m.augment("item", "unknown")


def test_policy_cache_per_kb_version(kb: Path, tmp_path: Path) -> None:
    from planners.dialog import OnlinePolicy, PolicyCache

    cache = PolicyCache("qmdp", timeout=5, folder=tmp_path / "policies")
    m = DualTrackManager(kb, policy=cache)
    assert m.decide().kind == "reword" and cache.solves == 0  # no policy needed yet
    m.observe_request({"item": "coffee", "recipient": "bob"})
    assert m.decide().kind == "act" and m.decide().kind == "act"
    assert cache.solves == 1  # the same KB version is solved once
    m.augment("recipient", "nate")  # a new KB version: solved again
    cache(m.model, m.b)
    assert cache.solves == 2 and len(list((tmp_path / "policies").glob("*.npz"))) == 2
    # Another cache on the same folder reads the policies instead of solving.
    again = PolicyCache("qmdp", timeout=5, folder=tmp_path / "policies")
    again.policy(m.model)
    assert again.solves == 0
    # ...but not one solved with other settings (before: the file was named by
    # the model only, and a folder handed its policies to any budget or solver)
    for other in (PolicyCache("qmdp", timeout=9, folder=tmp_path / "policies"),
                  PolicyCache("fib", timeout=5, folder=tmp_path / "policies")):
        other.policy(m.model)
        assert other.solves == 1
    online = OnlinePolicy(50, seed=1)
    a = online(m.model, m.b)
    assert 0 <= a < m.model.n_actions and OnlinePolicy(50, seed=1)(m.model, m.b) == a


def test_online_policy_values_reports_exactly(kb: Path) -> None:
    from engine.belief import Belief
    from planners.dialog import OnlinePolicy

    m = DualTrackManager(kb, policy=never)
    model = m.model
    online = OnlinePolicy(100, seed=0)
    # Uniform over the 20 requests: any report is worth 40/20 - 40*19/20 = -36
    # (params.lp), below a question's -1.5 + 0.999 * (-36) at worst: it asks.
    first = model.actions.label(online(model, m.b))
    assert not first.startswith("report(")
    # 0.99 on (phone, erin): reporting it is worth 0.99*40 - 0.01*40 = 39.2,
    # more than any question can earn (-1.0 + 0.999 * 40 = 38.96): it reports.
    p = np.zeros(model.n_states)

    def at(item: str, recipient: str) -> int:
        return model.states.index(
            {"task": "delivery", "item": item, "recipient": recipient}
        )

    p[at("phone", "erin")], p[at("apple", "bob")] = 0.99, 0.01
    sure = Belief(model.states, p)
    assert model.actions.label(online(model, sure)) == "report(delivery,phone,erin)"


def test_size_switch_policy(kb: Path) -> None:
    from planners.dialog import SizeSwitchPolicy

    m = DualTrackManager(kb, policy=never)  # 21 states
    calls: list[str] = []

    def offline(model, b) -> int:
        calls.append("offline")
        return 0

    def online(model, b) -> int:
        calls.append("online")
        return 1

    assert SizeSwitchPolicy(offline, online, 21)(m.model, m.b) == 0
    assert SizeSwitchPolicy(offline, online, 20)(m.model, m.b) == 1
    assert calls == ["offline", "online"]


def test_lookahead_one_question_by_hand(kb: Path) -> None:
    from planners.dialog import LookaheadPolicy

    m = DualTrackManager(kb, policy=never)  # 5 items x 4 recipients (entities.lp)
    model, b = m.model, m.b
    q = LookaheadPolicy(1).action_values(model, b)
    value = {model.actions.label(a): v for a, v in q.items()}
    # params.lp: report +-40, wh -1.5, confirm -1, yes/no 0.8, discount 0.999;
    # wh-accuracy 0.80 - 0.01 per value beyond 3: 0.78 (5 items), 0.79 (4).
    # A report from the uniform belief: 40/20 - 40*19/20 = -36.
    assert value["report(delivery,coffee,alice)"] == pytest.approx(-36.0)
    # ask(item): the heard item has posterior 0.78, so the best report is
    # right with 0.78/4 = 0.195: 80*0.195 - 40 = -24.4 whatever is heard.
    assert value["ask(item)"] == pytest.approx(-1.5 + 0.999 * -24.4)
    # ask(recipient): 0.79/5 = 0.158 -> 80*0.158 - 40 = -27.36.
    assert value["ask(recipient)"] == pytest.approx(-1.5 + 0.999 * -27.36)
    # confirm(item,coffee): "yes" (prob 0.32) puts 0.04 on each coffee request
    # (unnormalised), a report worth 0.04*40 - 0.28*40 = -9.6; "no" (0.68)
    # leaves 0.04 on each other request: 0.04*40 - 0.64*40 = -24.
    assert value["confirm(item,coffee)"] == pytest.approx(-1.0 + 0.999 * (-9.6 - 24))
    # The one-valued task is always heard right: asking it only costs.
    assert value["ask(task)"] == pytest.approx(-1.5 + 0.999 * -36.0)
    assert model.actions.label(LookaheadPolicy(1)(model, b)) == "ask(item)"


def _expectimax(model, belief, depth: int) -> float:
    """Plain recursive expectimax with normalised Bayes updates (engine.belief)."""
    from engine.belief import update

    reports = [
        a
        for a in range(model.n_actions)
        if model.actions.label(a).startswith("report(")
    ]
    best = max(float(model.R[a] @ belief.p) for a in reports)
    if depth == 0:
        return best
    for a in range(model.n_actions):
        if a in reports:
            continue
        future = 0.0
        predicted = model.T[a].T @ belief.p
        prob = np.asarray(model.Z[a].T @ predicted).ravel()
        for o in np.flatnonzero(prob > 1e-12):
            future += prob[o] * _expectimax(
                model, update(model, belief, a, o), depth - 1
            )
        best = max(best, float(model.R[a] @ belief.p) + model.discount * future)
    return best


def test_lookahead_matches_plain_expectimax(kb: Path) -> None:
    from engine.belief import update
    from planners.dialog import LookaheadPolicy

    m = DualTrackManager(kb, policy=never)
    model = m.model
    # A belief after two answers, so that no two questions tie.
    b = update(
        model,
        m.b,
        model.actions.index("ask(item)"),
        model.observations.index("heard(item,phone)"),
    )
    b = update(
        model,
        b,
        model.actions.index("confirm(recipient,erin)"),
        model.observations.index("yes"),
    )
    fast = LookaheadPolicy(2, width=None).action_values(model, b)
    for a in (
        model.actions.index(x)
        for x in (
            "ask(item)",
            "ask(recipient)",
            "confirm(item,phone)",
            "confirm(recipient,bob)",
            "report(delivery,phone,erin)",
        )
    ):
        label = model.actions.label(a)
        if label.startswith("report("):
            expected = float(model.R[a] @ b.p)
        else:
            predicted = model.T[a].T @ b.p
            prob = np.asarray(model.Z[a].T @ predicted).ravel()
            expected = float(model.R[a] @ b.p) + model.discount * sum(
                prob[o] * _expectimax(model, update(model, b, a, o), 1)
                for o in np.flatnonzero(prob > 1e-12)
            )
        assert fast[a] == pytest.approx(expected, abs=1e-9), label


def test_lookahead_reports_when_sure(kb: Path) -> None:
    from engine.belief import Belief
    from planners.dialog import LookaheadPolicy

    m = DualTrackManager(kb, policy=never)
    model = m.model
    p = np.zeros(model.n_states)
    p[
        model.states.index({"task": "delivery", "item": "phone", "recipient": "erin"})
    ] = 0.99
    p[model.states.index({"task": "delivery", "item": "apple", "recipient": "bob"})] = (
        0.01
    )
    # Reporting is worth 0.99*40 - 0.01*40 = 39.2; no question can earn more
    # than -1 + 0.999*40 = 38.96.
    policy = LookaheadPolicy(3)
    assert model.actions.label(policy(model, Belief(model.states, p))) == (
        "report(delivery,phone,erin)"
    )
    with pytest.raises(EngineError):
        LookaheadPolicy(0)
    with pytest.raises(EngineError):
        LookaheadPolicy(2, leaf="guess")


def test_lookahead_offline_leaf(kb: Path) -> None:
    from types import SimpleNamespace

    from planners.dialog import LookaheadPolicy

    m = DualTrackManager(kb, policy=never)
    model, b = m.model, m.b
    # A stub "offline solve" whose one alpha vector is worth 10 everywhere:
    # the leaf after any answer is max(best report, 10) = 10, so one question
    # is worth its cost + 0.999 * 10 (the answers' probabilities sum to 1).
    flat = SimpleNamespace(alphas=np.full((1, model.n_states), 10.0))
    stub = SimpleNamespace(policy=lambda _model: flat)
    q = LookaheadPolicy(1, leaf="offline", offline=stub).action_values(model, b)
    value = {model.actions.label(a): v for a, v in q.items()}
    assert value["ask(item)"] == pytest.approx(-1.5 + 9.99)
    assert value["confirm(item,coffee)"] == pytest.approx(-1.0 + 9.99)
    # An alpha vector below every report changes nothing (ask(item): -24.4
    # after the answer, see test_lookahead_one_question_by_hand).
    low = SimpleNamespace(alphas=np.full((1, model.n_states), -100.0))
    stub = SimpleNamespace(policy=lambda _model: low)
    q = LookaheadPolicy(1, leaf="offline", offline=stub).action_values(model, b)
    assert q[model.actions.index("ask(item)")] == pytest.approx(-1.5 + 0.999 * -24.4)
    with pytest.raises(EngineError, match="offline"):
        LookaheadPolicy(2, leaf="offline")


# ------------------------------------------- the knowledge track's checks
def fluctuating_start(kb: Path, policy=never, **changes) -> DualTrackManager:
    """A manager whose entropy trigger has fired (Delta = 0, delta = 1).

    fluctuation_offset 10 makes Delta(21) = max(0, 4 - 10) = 0.  The request
    is heard (H falls), then the heard coffee is denied (H rises): one change
    of direction.  The denial moves b+ on the item only, so the recipient's
    unknown marginal is still its uniform 1/5.
    """
    text = (kb / "manager.lp").read_text()
    (kb / "manager.lp").write_text(
        text.replace("fluctuation_offset(0).", "fluctuation_offset(10).")
    )
    settings = ManagerSettings.from_kb(kb)
    if changes:
        import dataclasses

        settings = dataclasses.replace(settings, **changes)
    m = DualTrackManager(kb, policy=policy, settings=settings)
    m.observe_request({"item": "coffee", "recipient": "bob"})
    m.observe("confirm(item,coffee)", "no")
    assert (m.budget, m.delta) == (0, 1)
    return m


def test_check_settings_come_from_the_kb(kb: Path) -> None:
    s = ManagerSettings.from_kb(kb)
    assert (s.verification, s.rejection_ratio) == ("report", pytest.approx(0.1))
    text = (kb / "manager.lp").read_text()
    (kb / "manager.lp").write_text(
        text.replace("confirmation(report).", "confirmation(maybe).")
    )
    with pytest.raises(KnowledgeError, match="knowledge_confirmation"):
        ManagerSettings.from_kb(kb)


def test_check_confirms_the_unknown_recipient(kb: Path) -> None:
    m = fluctuating_start(kb)
    # b+ after the denial of coffee (by hand): item unknown 0.8 / (0.2 + 0.8 * 5)
    # = 0.190 < recipient unknown 0.2, so the recipient is checked first.
    assert m.unknown_marginals()["item"] == pytest.approx(0.8 / 4.2)
    d = m.decide()
    assert (d.kind, d.sort) == ("act", "recipient")
    assert d.action == "confirm(recipient,unknown)"
    b = m.b.p.copy()
    m.observe("confirm(recipient,unknown)", "yes")
    # Odds 1/4 times the likelihood ratio 0.8 / 0.2 = 1 -> 0.5 (by hand); b is
    # unchanged (the answer is equally likely in every dialog-track state).
    assert m.unknown_marginals()["recipient"] == pytest.approx(0.5)
    assert np.array_equal(m.b.p, b)
    assert m.decide().action == "confirm(recipient,unknown)"
    m.observe("confirm(recipient,unknown)", "yes")
    # Odds 4 -> 0.8 > tau_b(21) = 0.732: the b+ test asks for the name.
    assert m.unknown_marginals()["recipient"] == pytest.approx(0.8)
    assert m.decide() == m.decide() and m.decide().kind == "augment"
    assert m.decide().sort == "recipient"


def test_check_clears_a_false_alarm(kb: Path) -> None:
    ask = lambda model, b: model.actions.index("ask(item)")  # noqa: E731
    m = fluctuating_start(kb, policy=ask)
    m.observe("confirm(recipient,unknown)", "no")
    # Odds 1/4 * 1/4 = 1/16 -> 1/17 = 0.059 (ratio 1/4, not below 1/10), now
    # below the item's 0.190: the check asks about the likelier unknown.
    assert m.unknown_marginals()["recipient"] == pytest.approx(1 / 17)
    assert m.decide().action == "confirm(item,unknown)"
    m.observe("confirm(item,unknown)", "no")
    # Item odds (0.8/4.2) / (3.4/4.2) / 4 = 1/17 -> 1/18 = 0.056 < 1/17.
    assert m.unknown_marginals()["item"] == pytest.approx(1 / 18)
    assert m.cleared == set() and m.decide().action == "confirm(recipient,unknown)"
    m.observe("confirm(recipient,unknown)", "no")
    # Ratio 1/16 < 1/10: the recipient is cleared, the item is checked.
    assert m.cleared == {"recipient"}
    assert m.decide().action == "confirm(item,unknown)"
    m.observe("confirm(item,unknown)", "no")
    # Both cleared: a false alarm; delta restarts and the policy goes on.
    assert m.cleared == {"recipient", "item"} and m.delta == 0
    assert m.decide() == Decision("act", "ask(item)")
    # b+ keeps the answers: the item's unknown odds 0.8/4.2 / (1 - 0.8/4.2) / 16.
    odds = (0.8 / 4.2) / (1 - 0.8 / 4.2) / 16
    assert m.unknown_marginals()["item"] == pytest.approx(odds / (1 + odds))


def test_check_before_a_report(kb: Path) -> None:
    report = lambda model, b: model.actions.index("report(delivery,coffee,bob)")  # noqa: E731
    m = DualTrackManager(kb, policy=report)
    m.observe_request({"item": "coffee", "recipient": "bob"})
    assert m.delta <= m.budget
    # The dialog track would report; the knowledge track checks first.
    assert m.decide().action == "confirm(recipient,unknown)"
    # Denials; the likelier unknown is asked each time (by hand: recipient
    # 1/5 > item 1/6; then 1/17 < 1/6; 1/17 > 1/21; both cleared at ratio 1/16).
    for sort in ("recipient", "item", "recipient", "item"):
        assert m.decide().action == f"confirm({sort},unknown)"
        m.observe(f"confirm({sort},unknown)", "no")
    assert m.decide() == Decision("act", "report(delivery,coffee,bob)")
    # The baselines and Algorithm 1 as written report at once.
    for changes in ({"trigger": "fluctuation"}, {"verification": "algorithm1"}):
        import dataclasses

        settings = dataclasses.replace(ManagerSettings.from_kb(kb), **changes)
        other = DualTrackManager(kb, policy=report, settings=settings)
        other.observe_request({"item": "coffee", "recipient": "bob"})
        assert other.decide() == Decision("act", "report(delivery,coffee,bob)")


def test_algorithm1_augments_when_delta_exceeds_delta(kb: Path) -> None:
    m = fluctuating_start(kb, verification="algorithm1")
    # delta > Delta augments at once, the sort by b+ (recipient 0.2 > item 0.19).
    assert m.decide() == Decision("augment", sort="recipient")
    b = fluctuating_start(kb, trigger="fluctuation")  # Baseline II: the same
    assert b.decide() == Decision("augment", sort="recipient")


def test_policy_cache_tells_models_apart_by_their_start(tmp_path: Path) -> None:
    # QA 21: keyed on digest(), which leaves the initial belief out, a cache
    # that had solved Tiger from the uniform belief handed that policy to a
    # Tiger starting at (0.95, 0.05)
    import dataclasses

    from tiger_model import tiger

    from planners.dialog import PolicyCache

    cache = PolicyCache("sarsop", timeout=5, folder=tmp_path / "policies", clock="work")
    uniform = tiger()
    sure = dataclasses.replace(uniform, initial=np.array([0.95, 0.05]))
    cache.policy(uniform)
    cache.policy(sure)
    cache.policy(uniform)
    assert cache.solves == 2
    assert len(list((tmp_path / "policies").glob("*.npz"))) == 2


def test_the_model_memo_is_keyed_on_every_file_the_compiler_reads(kb: Path) -> None:
    # (it keyed on the folder's .lp files only: an edited .plog file or kb/lib
    # vocabulary would have returned the model compiled before)
    from planners.dialog import _kb_key

    (kb / "prior.plog").write_text("random(x).\n")
    key = _kb_key(kb)
    names = {Path(name).name for name, _ in key}
    lib = {p.name for p in (REPO / "kb" / "lib").glob("*.lp")}
    assert lib and lib <= names and {"prior.plog", "model.lp", "entities.lp"} <= names
    (kb / "prior.plog").write_text("random(y).\n")
    assert _kb_key(kb) != key
