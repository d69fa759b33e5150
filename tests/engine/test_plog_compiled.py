"""The compiled path: the vectorized circuit against ProbLog's own evaluation, batches,
marginals, interventions, and the errors of the query API."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from engine.errors import ImpossibleObservation, KnowledgeError, UnknownName
from engine.plog import load_plog, parse_plog, parse_query
from engine.plog.compiled import problog_probability, recompiled_probability

ROOT = Path(__file__).resolve().parents[2]
KB = [ROOT / "kb/intention/context.plog", ROOT / "kb/intention/classifier.plog"]


@pytest.fixture(scope="module")
def kb():
    program = load_plog(KB)
    return program, program.compile()


def _evidence_sets(program, attrs):
    out = []
    for r in range(len(attrs) + 1):
        for sub in itertools.combinations(attrs, r):
            for vals in itertools.product(*(program.values(a) for a in sub)):
                out.append(dict(zip(sub, vals)))
    return out


def test_circuit_equals_problog_evaluate_on_the_same_ddnnf(kb):
    # ProbLog's d-DNNF evaluate with evaluation-time evidence (declared `none` at
    # compile time) is the reference for the vectorized circuit.
    program, compiled = kb
    sets = _evidence_sets(program, ["time", "location", "classifier"])
    for target in [("intention", "interested"), ("identity", "visitor")]:
        got = compiled.probability_batch(dict([target]), sets)
        want = [problog_probability(compiled, target, e) for e in sets]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_circuit_equals_recompiled_problog_on_a_few_sets(kb):
    # evidence written into the ProbLog text, compiled from scratch
    program, compiled = kb
    for e in [{}, {"time": "evening"}, {"location": "classroom", "classifier": "zero"}]:
        got = compiled.probability_batch({"intention": "interested"}, [e])[0]
        want = recompiled_probability(program, ("intention", "interested"), e)
        assert got == pytest.approx(want, abs=1e-9)


def test_batch_equals_single_queries(kb):
    _, compiled = kb
    sets = [{"time": "morning"}, {"time": "morning", "location": "library"}, {}]
    batch = compiled.probability_batch({"intention": "interested"}, sets)
    for e, p in zip(sets, batch):
        cond = ", ".join(f"{a}={v}" for a, v in e.items())
        q = parse_query(f"P(intention=interested | {cond})" if cond else "P(intention=interested)")
        assert compiled.probability(q) == pytest.approx(p, abs=1e-12)


def test_marginal_sums_to_one_and_matches_probability(kb):
    _, compiled = kb
    m = compiled.marginal("time", {"identity": "student"})
    assert sum(m.values()) == pytest.approx(1.0, abs=1e-12)
    # straight from the pr-atoms (kb/intention/context.plog): 15/100, 15/100, rest 7/10
    assert m == pytest.approx({"morning": 0.15, "afternoon": 0.15, "evening": 0.7}, abs=1e-12)


def test_attributes_mapping(kb):
    _, compiled = kb
    assert compiled.attributes["intention"] == ("interested", "not_interested")
    assert set(compiled.attributes) == {"identity", "time", "location", "intention", "classifier"}


def test_one_circuit_per_do_set(kb):
    _, compiled = kb
    a = compiled.circuit({"identity": "visitor"})
    b = compiled.circuit({"identity": "visitor"})
    c = compiled.circuit({"identity": "student"})
    assert a is b and a is not c
    # hand-derived from context.plog: a visitor is interested with 8/10
    p = compiled.probability_batch({"intention": "interested"}, [{}], do={"identity": "visitor"})
    assert p[0] == pytest.approx(0.8, abs=1e-12)


def test_unknown_names_have_did_you_mean(kb):
    _, compiled = kb
    with pytest.raises(UnknownName) as info:
        compiled.probability(parse_query("P(intension=interested | time=morning)"))
    assert info.value.first_line() == (
        "<query>:1:3: error: unknown attribute `intension`. Did you mean `intention`?"
    )
    with pytest.raises(UnknownName) as info:
        compiled.probability(parse_query("P(intention=interested | time=mornin)"))
    assert info.value.first_line() == (
        "<query>:1:31: error: unknown value `mornin` of attribute `time`. Did you mean `morning`?"
    )
    with pytest.raises(UnknownName, match="Did you mean `location`"):
        compiled.marginal("locaton")
    with pytest.raises(UnknownName, match="unknown value `libary`"):
        compiled.probability_batch({"intention": "interested"}, [{"location": "libary"}])


def test_impossible_evidence_is_an_error() -> None:
    p = parse_plog("s = {a, b}. x : s. y : s. random(x). [r] random(y). [r] pr(y=a | x=a) = 1.")
    c = p.compile()
    with pytest.raises(ImpossibleObservation) as info:
        c.probability(parse_query("P(x=a | y=b, x=a)"))
    assert info.value.first_line() == "error: evidence has probability zero: y=b, x=a"
    assert "one value at a time" in (info.value.hint or "")
    with pytest.raises(ImpossibleObservation, match="probability zero: x=a, y=b"):
        c.probability_batch({"x": "a"}, [{"x": "b"}, {"x": "a", "y": "b"}])
    with pytest.raises(ImpossibleObservation, match=r"do\(x=a\)"):
        c.marginal("x", {"y": "b"}, do={"x": "a"})


def test_program_without_worlds() -> None:
    p = parse_plog("s = {a, b}. x : s. random(x). :- x = a. :- x = b.")
    with pytest.raises(KnowledgeError, match="no possible world"):
        p.compile().marginal("x")


def test_program_without_worlds_names_its_file_and_constraints(tmp_path: Path) -> None:
    """Reference (QA 16c, #7): `:- x = a.` and `:- x = b.` printed only "error:
    the program has no possible world"; the error is at the first constraint
    (line 4 of the file below), the other is a note, the file is named."""
    path = tmp_path / "p.plog"
    path.write_text("s = {a, b}.\nx : s.\n[r] random(x).\n:- x = a.\n:- x = b.\n")
    with pytest.raises(KnowledgeError) as info:
        load_plog([path]).compile().probability(parse_query("P(x=a)"))
    error = info.value
    # `:- x = a.` spans columns 1-9 of line 4, the end column is one past it
    assert error.first_line() == (
        f"{path}:4:1-10: error: the program has no possible world: "
        "its constraints rule out every world"
    )
    assert error.details == (f"constraint `:- x=a.` and 1 more, in {path}",)
    assert [(n.message, str(n.span)) for n in error.notes] == [
        ("constraint `:- x=b.`", f"{path}:5:1-10")
    ]


def test_program_without_worlds_names_an_observation_statement(tmp_path: Path) -> None:
    path = tmp_path / "p.plog"
    path.write_text("s = {a, b}.\nx : s.\n[r] random(x).\n:- x = a.\nobs(x = a).\n")
    with pytest.raises(KnowledgeError) as info:
        load_plog([path]).compile()
    assert info.value.first_line() == (
        f"{path}:4:1-10: error: the program has no possible world: "
        "its constraints and observations rule out every world"
    )
    # `obs(x = a)` is columns 1-10 of line 5 (an obs span stops before its period)
    assert [(n.message, str(n.span)) for n in info.value.notes] == [
        ("`obs(x=a)`", f"{path}:5:1-11")
    ]


def test_sum_below_one_with_all_values_assigned_is_refused_naming_the_rules() -> None:
    # (before: renormalised over worlds, 1/4 : 1/4 -> 1/2 : 1/2, silently; with a
    # parent, a deficit in one of its contexts moved the parent's own marginal:
    # P(b=t) = 0.375 for a uniform b; such a program is not unitary)
    with pytest.raises(KnowledgeError, match=r"probabilities of `x` sum to 1/2 \(below 1\)") as err:
        parse_plog("s = {a, b}. x : s. random(x).\npr(x=a) = 1/4.\npr(x=b) = 1/4.\n")
    assert err.value.span is not None and err.value.span.line == 3
    assert len(err.value.notes) == 2 and "takes the rest" in (err.value.hint or "")
    text = ("t = {y, n}. s = {a, b, c}. b : t. x : s. random(b). random(x).\n"
            "pr(x=a | b=y) = 3/10. pr(x=b | b=y) = 3/10. pr(x=c | b=y) = 3/10.\n")
    with pytest.raises(KnowledgeError, match=r"sum to 9/10 \(below 1\) when b=y"):
        parse_plog(text)
    # one value left without a pr-atom takes the rest: fine
    ok = parse_plog("s = {a, b, c}. x : s. random(x). pr(x=a) = 1/4. pr(x=b) = 1/4.")
    assert ok.compile().marginal("x") == pytest.approx({"a": 0.25, "b": 0.25, "c": 0.5}, abs=1e-12)


def test_target_conjunction_and_negative_observation() -> None:
    p = parse_plog("s = {a, b, c}. x : s. y : s. random(x). random(y).")
    c = p.compile()
    # uniform and independent: P(x=a, y=b) = 1/9; P(x=a | x != c) = 1/2
    assert c.probability(parse_query("P(x=a, y=b)")) == pytest.approx(1 / 9, abs=1e-12)
    assert c.probability(parse_query("?{x=a} | obs(x!=c).")) == pytest.approx(0.5, abs=1e-12)


def test_program_level_obs_and_do() -> None:
    # obs(y=a) in the program is a constraint; do(x=b) in the program is a default
    p = parse_plog(
        "s = {a, b}. x : s. y : s. random(x). [r] random(y).\n"
        "[r] pr(y=a | x=a) = 3/4. obs(y=a)."
    )
    # hand-derived: P(x=a | y=a) = (1/2 * 3/4) / (1/2 * 3/4 + 1/2 * 1/2) = 3/5
    assert p.compile().marginal("x")["a"] == pytest.approx(0.6, abs=1e-12)
    p2 = parse_plog("s = {a, b}. x : s. y : s. random(x). [r] random(y).\n[r] pr(y=a | x=a) = 3/4. do(x=a).")
    assert p2.compile().marginal("y")["a"] == pytest.approx(0.75, abs=1e-12)


GOLDEN = [
    "plog_constraints.plog",
    "plog_obs_do.plog",
    "plog_multi_parents.plog",
    "plog_parameters.plog",
]


@pytest.mark.parametrize("name", GOLDEN)
def test_circuit_equals_problog_evaluate_on_golden_programs(name):
    # constraints (compile-time evidence), derived attributes and multi-valued
    # parents: every single observation, one target attribute
    from problog.errors import InconsistentEvidenceError

    program = load_plog([ROOT / "tests/kb/cases" / name])
    compiled = program.compile()
    attrs = list(program.attributes)
    sets = [{}] + [{a: v} for a in attrs[1:] for v in program.values(a)]
    t = attrs[0]
    for tv in program.values(t):
        want, keep = [], []
        for e in sets:
            try:
                want.append(problog_probability(compiled, (t, tv), e))
            except InconsistentEvidenceError:
                continue
            keep.append(e)
        assert keep == sets  # every single observation is possible here
        got = compiled.probability_batch({t: tv}, keep)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_random_rule_with_a_body() -> None:
    # `a` is random only when sw=on; otherwise it has no value.  Hand-derived:
    # P(a=x) = 1/2 * 1/4 = 1/8; P(a=x | sw=on) = 1/4; P(sw=on | a=y) = 1;
    # b depends on whether a=x holds ("not a=x" includes "a has no value"):
    # P(b=x) = 1/8 * 9/10 + 7/8 * 1/2 = 44/80 = 11/20
    p = parse_plog(
        "s = {x, y}. t = {on, off}. sw : t. a : s. b : s.\n"
        "random(sw). [r] random(a) :- sw = on. [r] pr(a = x) = 1/4.\n"
        "[rb] random(b). [rb] pr(b = x | a = x) = 9/10.\n"
    )
    c = p.compile()
    assert c.marginal("a") == pytest.approx({"x": 1 / 8, "y": 3 / 8}, abs=1e-12)
    assert c.marginal("a", {"sw": "on"}) == pytest.approx({"x": 1 / 4, "y": 3 / 4}, abs=1e-12)
    assert c.marginal("sw", {"a": "y"})["on"] == pytest.approx(1.0, abs=1e-12)
    assert c.marginal("b")["x"] == pytest.approx(11 / 20, abs=1e-12)
    with pytest.raises(ImpossibleObservation):
        c.marginal("b", {"a": "x", "sw": "off"})


def test_cycle_through_negation_is_a_knowledge_error() -> None:
    # (QA 20: the error named ProbLog's exception only, with no line or rule)
    with pytest.raises(KnowledgeError) as info:
        parse_plog("s = {a, b}. x : s. random(x). p :- not q. q :- not p. :- p, x = a.",
                   "c.plog")
    assert info.value.first_line() == (
        "c.plog:1:31-42: error: the rules form a cycle through `not`: p -> q -> p")
    assert [(n.message, n.span.column) for n in info.value.notes] == [("`q :- not p.`", 43)]


def test_a_longer_cycle_through_negation_is_named_rule_by_rule() -> None:
    text = ("s = {a, b}. x : s. random(x).\n"
            "p :- x = a, not r.\n"  # p <- not r
            "q :- p.\n"            # q <- p
            "r :- q.\n"            # r <- q: r depends on itself through `not`
            "y : s. y = a :- r.\n")
    with pytest.raises(KnowledgeError) as info:
        parse_plog(text, "c.plog")
    assert info.value.first_line() == (
        "c.plog:2:1-19: error: the rules form a cycle through `not`: p -> r -> q -> p")
    assert [n.span.line for n in info.value.notes] == [4, 3]


def test_a_cycle_through_negation_nothing_depends_on_is_refused_too() -> None:
    # (QA 20, P-log semantics audit: ProbLog grounds only what a query needs,
    # so these rules were dropped, and with them the worlds they remove or
    # split.  By P-log's answer sets, from a brute-force enumeration of the
    # four candidate worlds {x=a, x=b} x {p, q}:)
    head = "s = {a, b}. x : s. [r] random(x).\n"
    cases = {
        # x=a: `p :- not p` has no stable model, so only x=b survives: P(x=a) = 0
        "p :- x = a, not p.\n": "p -> p",
        # no world at all
        "p :- not p.\n": "p -> p",
        # x=a: p :- not q, q :- p: no stable model (p gives q, q blocks p): P(x=a) = 0
        "p :- x = a, not q.\nq :- p.\n": "p -> q -> p",
        # x=a: two answer sets {p}, {q}; x=b: {q}: P(x=a) = 2/3 by P-log
        "p :- x = a, not q.\nq :- not p.\n": "p -> q -> p",
    }
    for body, chain in cases.items():
        with pytest.raises(KnowledgeError) as info:
            parse_plog(head + body, "c.plog")
        assert info.value.message == f"the rules form a cycle through `not`: {chain}", body
    # stratified negation, value by value, stays: `wet = no` needs `wet = yes`'s
    # rules only, and `x != a` stands for x's other values
    ok = parse_plog(head + "w : s. w = a :- x = a. w = b :- not w = a.\n"
                    "p :- x != a. q :- not p.\n", "c.plog").compile()
    assert ok.probability("P(w=b)") == pytest.approx(0.5, abs=1e-12)


def test_a_program_level_do_cuts_the_pr_atoms_checks(tmp_path) -> None:
    # (QA 20: these pr-atoms overlap at x=a, and sum to 5/4 there, but do(y=b)
    # cuts y's random rule in every query, so no world reaches them; P(x=a) = 1/2
    # by x's own uniform rule, P(y=b) = 1 by the intervention)
    text = ("s = {a, b}. x : s. y : s. [r] random(x). [q] random(y).\n"
            "[q] pr(y = a) = 1/2. [q] pr(y = a | x = a) = 1/3.\n")
    with pytest.raises(KnowledgeError, match="can apply together"):
        parse_plog(text)
    cut = parse_plog(text + "do(y = b).\n").compile()
    assert cut.probability("P(x=a)") == pytest.approx(0.5, abs=1e-12)
    assert cut.probability("P(y=b)") == pytest.approx(1.0, abs=1e-12)
    assert cut.probability("P(y=a | do(y=a))") == pytest.approx(1.0, abs=1e-12)
    summed = parse_plog("s = {a, b}. x : s. y : s. [r] random(x). [q] random(y).\n"
                        "[q] pr(y = a) = 3/4. [q] pr(y = b | x = a) = 1/2. do(y = b).\n")
    assert summed.compile().probability("P(x=a)") == pytest.approx(0.5, abs=1e-12)


def test_a_random_attribute_of_too_many_values_is_refused_at_its_rule(monkeypatch) -> None:
    # (QA 20: 100000 values hung for good after the warning)
    import engine.plog.program as program

    monkeypatch.setattr(program, "MAX_ATTRIBUTE", 3)
    p = parse_plog("s = {a, b, c, d}. x : s.\n[r] random(x).\n", "m.plog")
    with pytest.raises(KnowledgeError) as info:
        p.compile()
    assert info.value.first_line() == (
        "m.plog:2:1-15: error: random attribute `x` has 4 values, more than the 3 exact "
        "inference can take")


def test_a_random_attribute_of_many_values_is_warned_about(monkeypatch) -> None:
    # (the circuit grows with the square of the values: 2000 took 15 s, 100000
    # never finished, silently); the threshold lowered so the test stays small
    import engine.plog.program as program
    from engine.errors import EngineWarning

    monkeypatch.setattr(program, "LARGE_ATTRIBUTE", 3)
    p = parse_plog("s = {a, b, c, d}. x : s.\n[r] random(x).\n")
    with pytest.warns(EngineWarning, match=r":2:1-15: warning: random attribute `x` has 4 values"):
        compiled = p.compile()
    assert compiled.marginal("x") == pytest.approx(dict.fromkeys("abcd", 0.25))
    small = parse_plog("s = {a, b, c}. x : s. random(x).")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", EngineWarning)
        small.compile()  # three values: no warning


SPRINKLER = """\
b = {t, f}.  sprinkler : b.  rain : b.  wet : b.
[rr] random(rain).  [rr] pr(rain = t) = 2/10.
[rs] random(sprinkler).  [rs] pr(sprinkler = t | rain = t) = 1/100.
[rs] pr(sprinkler = t | rain = f) = 4/10.
[rw] random(wet).
[rw] pr(wet = t | sprinkler = t, rain = t) = 99/100.
[rw] pr(wet = t | sprinkler = t, rain = f) = 9/10.
[rw] pr(wet = t | sprinkler = f, rain = t) = 8/10.
[rw] pr(wet = t | sprinkler = f, rain = f) = 0.
"""


def test_contradictory_interventions_are_an_error() -> None:
    # (before: the last do won, silently: 0.16 one way round, 0.918 the other)
    c = parse_plog(SPRINKLER).compile()
    for text, first, second in [
        ("P(wet=t | do(sprinkler=t), do(sprinkler=f))", "t", "f"),
        ("?{wet=t} | do(sprinkler=f), do(sprinkler=t).", "f", "t"),
    ]:
        with pytest.raises(ImpossibleObservation) as info:
            c.probability(parse_query(text))
        assert info.value.message == (
            f"contradictory interventions: do(sprinkler={first}) and do(sprinkler={second})"
        )
        assert info.value.span is not None and info.value.span.column == text.rindex("sprinkler") + 1
        with pytest.raises(ImpossibleObservation, match="contradictory interventions"):
            c.marginal_given("wet", parse_query(text))
    # the same intervention twice is one; hand-derived: rain keeps its prior,
    # P(wet=t | do(sprinkler=t)) = 2/10 * 99/100 + 8/10 * 9/10 = 0.918
    q = parse_query("P(wet=t | do(sprinkler=t), do(sprinkler=t))")
    assert c.probability(q) == pytest.approx(0.918, abs=1e-12)


def test_observing_another_value_than_an_intervention_is_impossible_evidence() -> None:
    # P-log: do(a=v) gives `a` the value v in every world, so observing a=w (w != v),
    # or a != v, is evidence of probability zero: the error of impossible evidence,
    # saying why.  Observing a=v itself is no information: hand-derived,
    # P(wet=t | do(sprinkler=f)) = 2/10 * 8/10 = 0.16 either way.
    c = parse_plog(SPRINKLER).compile()
    for text, obs in [("P(wet=t | do(sprinkler=f), sprinkler=t)", "sprinkler=t"),
                      ("P(wet=t | sprinkler!=f, do(sprinkler=f))", "sprinkler!=f")]:
        with pytest.raises(ImpossibleObservation) as info:
            c.probability(parse_query(text))
        assert info.value.message.startswith("evidence has probability zero: ")
        assert info.value.details == (
            f"`sprinkler` is f in every world under do(sprinkler=f), so {obs} cannot be observed",
        )
    for text in ["P(wet=t | do(sprinkler=f), sprinkler=f)", "P(wet=t | do(sprinkler=f))"]:
        assert c.probability(parse_query(text)) == pytest.approx(0.16, abs=1e-12)


def test_contradictory_interventions_in_the_program_are_located() -> None:
    with pytest.raises(KnowledgeError) as info:
        parse_plog(SPRINKLER + "do(sprinkler = t).\ndo(sprinkler = f).\n", "p.plog")
    assert info.value.first_line() == (
        "p.plog:11:1-18: error: contradictory interventions: do(sprinkler=t) and do(sprinkler=f)"
    )
    assert [n.render() for n in info.value.notes] == ["p.plog:10:1-18: note: do(sprinkler=t)"]
    with pytest.raises(ImpossibleObservation) as info2:
        parse_plog(SPRINKLER + "?{wet=t} | do(sprinkler=t), do(sprinkler=f).\n", "p.plog")
    assert info2.value.first_line() == (
        "p.plog:10:32: error: contradictory interventions: do(sprinkler=t) and do(sprinkler=f)"
    )


def test_a_cycle_through_not_and_an_inequality_is_refused_where_problog_refuses_it() -> None:
    # (QA 20's generated programs: ProbLog grounds `x != v` through every value of
    # x, v's too, and raised NegativeCycle here without a location)
    for text, chain in [
        ("s = {a, b, c}. x : s. x = c :- not x != c.", "x=c -> x=c"),
        ("s = {a, b, c}. x : s. x = a :- x != b. x = b :- not x = a.", "x=b -> x=a -> x=b"),
    ]:
        with pytest.raises(KnowledgeError) as info:
            parse_plog(text, "c.plog")
        assert info.value.message == f"the rules form a cycle through `not`: {chain}"


def test_the_cycle_check_after_the_review_of_its_first_version() -> None:
    # (review of QA 20's fix) an inequality on an unknown ground attribute is its
    # located error, not a KeyError of the cycle check
    with pytest.raises(KnowledgeError) as info:
        parse_plog("room = {k, b}. v = {on, off}. light : room -> v.\n"
                   "p :- light(attic) != on.\n", "ne.plog")
    assert info.value.first_line().startswith("ne.plog:2:6: error: unknown attribute `light(attic)`")
    # rules of an attribute under a program-level do are cut, their cycle too:
    # P(y=a) = 1 by the intervention, P(x=a) = 1/2 by x's uniform rule
    cut = parse_plog("s = {a, b}. x : s. y : s. [r] random(x).\n"
                     "y = a :- not y = b.\ny = b :- not y = a.\ndo(y = a).\n").compile()
    assert cut.probability("P(y=a)") == pytest.approx(1.0, abs=1e-12)
    assert cut.probability("P(x=a)") == pytest.approx(0.5, abs=1e-12)
    # every independent cycle is a problem of its own
    from engine.plog import all_problems

    with pytest.raises(KnowledgeError) as info:
        parse_plog("s = {a, b}. x : s. [r] random(x).\n"
                   "p :- x = a, not p.\nq :- x = b, not q.\n", "two.plog")
    assert [e.first_line() for e in all_problems(info.value)] == [
        "two.plog:2:1-19: error: the rules form a cycle through `not`: p -> p",
        "two.plog:3:1-19: error: the rules form a cycle through `not`: q -> q",
    ]


def test_a_sort_listed_past_the_limit_is_refused_too(monkeypatch) -> None:
    import engine.plog.syntax as syntax

    monkeypatch.setattr(syntax, "MAX_SORT_VALUES", 4)
    with pytest.raises(KnowledgeError) as info:
        parse_plog("s = {1..4, a}.", "l.plog")
    assert info.value.first_line() == "l.plog:1:1: error: sort `s` has 5 values, more than 4"
    with pytest.raises(KnowledgeError, match="more than 4"):
        parse_plog("s = {a, b, c, d, e}.", "l.plog")
    assert len(parse_plog("s = {1..4}.", "l.plog").sorts["s"]) == 4
