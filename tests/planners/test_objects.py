"""The per-query MOMDP of kb/objects and the learned-knowledge writer.

Reference values are derived by hand from the KB's rules and the counts that
go in (comments say which rule or which count).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from engine.errors import EngineError, UnknownName
from planners.objects import (
    HEADER,
    KB_DIR,
    Confusion,
    build,
    parse_query,
    render_learned,
    report_values,
    write_learned,
)

STATUSES = ["start", "looked", "grasped", "lifted", "lowered", "dropped"]


def _z(model, action: str, state: dict[str, str], obs: str) -> float:
    a = model.actions.index(action)
    return float(
        model.dense_Z()[a][model.states.index(state), model.observations.index(obs)]
    )


def _t(model, action: str, s: dict[str, str], sp: dict[str, str]) -> float:
    a = model.actions.index(action)
    return float(model.dense_T()[a][model.states.index(s), model.states.index(sp)])


@pytest.fixture(scope="module")
def learned_kb(tmp_path_factory):
    """A KB folder with a generated learned.lp (hand-made counts, not data)."""
    folder = tmp_path_factory.mktemp("objects-kb")
    counts = {
        ("look", "blue"): Confusion(tp=8, fp=1, fn=2, tn=9),
        ("look", "heavy"): Confusion(tp=3, fp=4, fn=7, tn=6),
        ("lift", "heavy"): Confusion(tp=9, fp=2, fn=1, tn=8),
    }
    write_learned(folder, counts, costs={"look": 0.8, "lift": 2.5})
    return [KB_DIR, folder], counts


def test_state_counts_two_and_three_predicates():
    # 6 statuses x 2^k predicate values + term: 6*4+1 = 25, 6*8+1 = 49
    # (dissertation ch. 5; perception_pomdp constructor.py:78-107).
    assert len(build(["blue", "heavy"]).states) == 25
    m3 = build(["blue", "heavy", "rice"], dataset="sinapov14")
    assert len(m3.states) == 49
    assert m3.observable == ("status",)
    # one report per value vector: 2^3
    assert sum(1 for lab in m3.actions.labels if lab.startswith("report(")) == 8


def test_lift_before_successful_grasp_is_illegal():
    m = build(["blue", "heavy"])
    a = m.actions.index("lift")
    for status in ("start", "looked"):  # before a grasp succeeded
        s = {"status": status, "blue": "yes", "heavy": "no"}
        i = m.states.index(s)
        # illegal: the state is unchanged, reward illegal_reward = -2 * 500 (costs.lp)
        assert _t(m, "lift", s, s) == 1.0
        assert m.R[a, i] == -1000.0
    g = {"status": "grasped", "blue": "yes", "heavy": "no"}
    # legal after the grasp: 0.95 to lifted, 0.05 stays (behaviours.lp success_percent 95)
    assert _t(m, "lift", g, {**g, "status": "lifted"}) == pytest.approx(0.95)
    assert _t(m, "lift", g, g) == pytest.approx(0.05)
    # default cost of lift: -11.1 (constructor.py:448-466, costs.lp)
    assert m.R[a, m.states.index(g)] == pytest.approx(-11.1)


def test_grasp_can_fail_and_reports_terminate():
    m = build(["blue"])
    s = {"status": "looked", "blue": "no"}
    assert _t(m, "grasp", s, {"status": "grasped", "blue": "no"}) == pytest.approx(0.95)
    assert _t(m, "grasp", s, s) == pytest.approx(0.05)
    a = m.actions.index("report(t(blue,no,nil))")
    term = m.states.index("term")
    assert float(m.dense_T()[a][m.states.index(s), term]) == 1.0
    # report rewards: +500 right, -500 wrong for thomason16 (costs.lp report_reward)
    assert m.R[a, m.states.index(s)] == 500.0
    assert m.R[a, m.states.index({"status": "looked", "blue": "yes"})] == -500.0


def test_observation_rows_equal_the_confusion_matrices(learned_kb):
    kb, counts = learned_kb
    m = build(["blue", "heavy"], kb=kb)
    sp = {"status": "looked", "blue": "yes", "heavy": "no"}
    b, h = counts[("look", "blue")], counts[("look", "heavy")]
    # Pr(o | s') = Pr(o_blue | blue=yes) * Pr(o_heavy | heavy=no), each a row of its matrix:
    # blue=yes row (TP, FN)/(TP+FN) = (8, 2)/10; heavy=no row (FP, TN)/(FP+TN) = (4, 6)/10.
    expect = {
        ("yes", "yes"): Fraction(b.tp, 10) * Fraction(h.fp, 10),
        ("yes", "no"): Fraction(b.tp, 10) * Fraction(h.tn, 10),
        ("no", "yes"): Fraction(b.fn, 10) * Fraction(h.fp, 10),
        ("no", "no"): Fraction(b.fn, 10) * Fraction(h.tn, 10),
    }
    for (ob, oh), p in expect.items():
        o = f"o(looked,t(blue,{ob},t(heavy,{oh},nil)))"
        assert _z(m, "look", sp, o) == pytest.approx(float(p), abs=1e-12)
    # lift has counts for heavy only: blue is uninformative (1/2) under lift;
    # heavy=no row of lift (FP, TN)/(FP+TN) = (2, 8)/10.
    lifted = {**sp, "status": "lifted"}
    assert _z(
        m, "lift", lifted, "o(lifted,t(blue,yes,t(heavy,no,nil)))"
    ) == pytest.approx(0.5 * 0.8)
    # a behaviour that does not end in its informative status reads `na` (look failed)
    assert _z(m, "look", {**sp, "status": "start"}, "o(start,na)") == 1.0
    # learned costs replace the defaults: look costs 0.8 from the data table
    assert m.R[m.actions.index("look"), 0] == pytest.approx(-0.8)


def test_ask_is_right_with_0_7_else_uniform():
    m = build(["blue", "heavy"])
    sp = {"status": "start", "blue": "yes", "heavy": "no"}
    # ask_accuracy 0.7 (constructor.py:380-386); the 3 other vectors share 0.3
    assert _z(m, "ask", sp, "o(start,t(blue,yes,t(heavy,no,nil)))") == pytest.approx(
        0.7
    )
    assert _z(m, "ask", sp, "o(start,t(blue,no,t(heavy,no,nil)))") == pytest.approx(0.1)
    # Sinapov14 has no ask action
    assert "ask" not in build(["blue"], dataset="sinapov14").actions.labels


def test_parse_query_against_the_vocabulary():
    assert parse_query("a blue heavy object?") == ["blue", "heavy"]
    assert parse_query("Is this light and GREEN?") == ["light", "green"]
    with pytest.raises(UnknownName) as err:
        parse_query("a blu heavy bottle")
    assert "`blu`" in str(err.value) and "Did you mean `blue`?" in str(err.value)
    with pytest.raises(EngineError, match="names no predicate"):
        parse_query("a the")


def test_a_word_of_another_script_is_named_as_typed():
    # (QA 20: non-ASCII letters were dropped: "a blue ñ bottle" asked for blue,
    # "blué" was the unknown word `blu`, "é" named no predicate)
    with pytest.raises(UnknownName, match="unknown word `ñ` in the query"):
        parse_query("a blue ñ bottle")
    with pytest.raises(UnknownName) as err:
        parse_query("blué")
    assert "unknown word `blué`" in str(err.value) and "Did you mean `blue`?" in str(err.value)
    assert parse_query("a blue, heavy object?") == ["blue", "heavy"]
    # (review: a decomposed accent, `e` + U+0301, was dropped or split the word)
    with pytest.raises(UnknownName, match="unknown word `blué`"):
        parse_query("a blue\u0301 bottle")
    with pytest.raises(UnknownName, match="unknown word `b\u0300lue`"):
        parse_query("a b\u0300lue object")


def test_generated_words_and_constants(tmp_path):
    write_learned(tmp_path, {("look", "pencil-shaped"): Confusion(1, 2, 3, 4)})
    assert parse_query("a pencil-shaped object", kb=[KB_DIR, tmp_path]) == [
        "pencil_shaped"
    ]
    text = (tmp_path / "learned.lp").read_text()
    assert text.startswith(HEADER)
    assert "confusion(look, pencil_shaped, 1, 2, 3, 4)." in text


def test_a_keyword_name_is_written_as_a_constant(tmp_path):
    # (QA 20: a data set's predicate `not` was written as `predicate(not).`,
    # which clingo cannot parse; `objects learn` said it had succeeded)
    from engine.asp import AspProgram

    write_learned(tmp_path, {("not", "not"): Confusion(1, 2, 3, 4),
                             ("look", "3d"): Confusion(1, 1, 1, 1)})
    text = (tmp_path / "learned.lp").read_text()
    assert "confusion(p_not, p_not, 1, 2, 3, 4)." in text and "predicate(p_3d)." in text
    program = AspProgram([tmp_path / "learned.lp"])  # parses and grounds
    assert "predicate(p_not)" in {str(a) for a in program.cautious()}


def test_writer_refuses_a_hand_written_file(tmp_path):
    (tmp_path / "learned.lp").write_text("predicate(x).\n")
    with pytest.raises(EngineError, match="not a file kbsdm generated"):
        write_learned(tmp_path, {("look", "blue"): Confusion(1, 1, 1, 1)})
    assert (tmp_path / "learned.lp").read_text() == "predicate(x).\n"
    with pytest.raises(EngineError, match="does not exist"):
        write_learned(tmp_path / "nope", {})


def test_render_costs_become_negative_rewards():
    text = render_learned({}, costs={"grasp": 4.3, "look": "0.8"})
    assert 'data_cost(grasp, "-4.3").' in text and 'data_cost(look, "-0.8").' in text


def test_report_values_decodes_labels():
    assert report_values("report(t(blue,yes,t(heavy,no,nil)))") == {
        "blue": True,
        "heavy": False,
    }
    assert report_values("look") is None


def test_big_denominators_are_refused(tmp_path):
    # 2000^3 = 8e9 >= 2^31: clingo's 32-bit integers cannot hold the product
    big = {
        ("look", p): Confusion(1000, 1000, 1000, 1000)
        for p in ("blue", "heavy", "rice")
    }
    write_learned(tmp_path, big)
    with pytest.raises(EngineError, match="overflows"):
        build(["blue", "heavy", "rice"], kb=[KB_DIR, tmp_path])
    assert len(build(["blue", "heavy"], kb=[KB_DIR, tmp_path]).states) == 25


def test_rows_sum_to_one_with_learned_counts(learned_kb):
    kb, _ = learned_kb
    m = build(["blue", "heavy"], kb=kb)
    for z in m.dense_Z():
        assert np.allclose(z.sum(axis=1), 1.0)


def test_rescale_keeps_rates_to_the_denominator():
    from planners.objects import rescale

    # the data's look/blue counts (confusion_matrices_train5.csv line 5): 590/815, 24/1585
    c = rescale(Confusion(590, 24, 225, 1561), 100)
    assert c.tp + c.fn <= 100 and c.fp + c.tn <= 100
    assert abs(c.tp / (c.tp + c.fn) - 590 / 815) < 1e-3
    assert abs(c.fp / (c.fp + c.tn) - 24 / 1585) < 1e-3


def test_irrelevant_predicates_are_hidden_but_never_reported(learned_kb):
    kb, _ = learned_kb
    # super-MOMDP: 2 queried + 1 irrelevant hidden factor: 6 * 2^3 + 1 = 49 states,
    # but the reports name the 2 queried predicates only: 2^2 = 4 reports
    # blue is queried, so only heavy is irrelevant: 6 * 2^2 + 1 states, 2 reports
    m = build(["blue"], kb=kb, irrelevant=["heavy", "blue"])
    assert len(m.states) == 25
    assert sum(lab.startswith("report(") for lab in m.actions.labels) == 2
    m = build(["blue", "rice"], kb=kb, irrelevant=["heavy"])
    assert len(m.states) == 49
    reports = [lab for lab in m.actions.labels if lab.startswith("report(")]
    assert len(reports) == 4 and all("heavy" not in r for r in reports)
    # a report is right whatever the irrelevant value is (+500, costs.lp)
    a = m.actions.index("report(t(blue,yes,t(rice,no,nil)))")
    for h in ("yes", "no"):
        s = {"status": "looked", "blue": "yes", "heavy": h, "rice": "no"}
        assert m.R[a, m.states.index(s)] == 500.0
    # readings include the irrelevant predicate, from its own confusion row:
    # look, heavy=yes row (TP, FN) = (3, 7)/10; blue=no row (FP, TN) = (1, 9)/10;
    # rice has no counts: 1/2
    sp = {"status": "looked", "blue": "no", "heavy": "yes", "rice": "no"}
    o = "o(looked,t(blue,no,t(heavy,yes,t(rice,no,nil))))"
    assert _z(m, "look", sp, o) == pytest.approx(0.9 * 0.3 * 0.5)


def test_a_row_without_counts_is_uninformative(tmp_path):
    # heavy has no positive test trial under look (TP + FN = 0): its yes-row is 1/2;
    # its no-row is the counts (FP, TN) = (2, 8)/10
    write_learned(tmp_path, {("look", "heavy"): Confusion(tp=0, fp=2, fn=0, tn=8)})
    m = build(["heavy"], kb=[KB_DIR, tmp_path])
    yes = {"status": "looked", "heavy": "yes"}
    no = {"status": "looked", "heavy": "no"}
    assert _z(m, "look", yes, "o(looked,t(heavy,yes,nil))") == pytest.approx(0.5)
    assert _z(m, "look", no, "o(looked,t(heavy,yes,nil))") == pytest.approx(0.2)


def test_overflow_hint_names_the_command_line_option_and_a_denominator_that_fits(tmp_path):
    # The hint named write_learned(..., max_denominator=100), a Python-only parameter; it
    # now names `kbsdm objects learn --max-denominator N` with the largest N whose cube
    # (3 predicates) stays below 2^31: 1290^3 = 2.147e9 < 2^31 = 2.1475e9 <= 1291^3.
    big = {("look", p): Confusion(1000, 1000, 1000, 1000) for p in ("blue", "heavy", "rice")}
    write_learned(tmp_path, big)
    with pytest.raises(EngineError) as err:
        build(["blue", "heavy", "rice"], kb=[KB_DIR, tmp_path])
    hint = err.value.hint
    assert "kbsdm objects learn ... --max-denominator 1290" in hint
    assert 1290**3 < 2**31 <= 1291**3
    # rates written with that cap build (and the ones of the hint's Python form too)
    write_learned(tmp_path, big, max_denominator=1290)
    assert len(build(["blue", "heavy", "rice"], kb=[KB_DIR, tmp_path]).states) == 49


@pytest.mark.parametrize(("budget", "expected"), [
    ("13", 13.0), ('"13.5"', 13.5), ('"0"', 0.0),
    ('"lots"', None), ('"-2"', None), ("-2", None), ("big", None),
])
def test_the_random_plus_budget_may_be_a_quoted_decimal(tmp_path, budget, expected) -> None:
    """QA 4: `random_plus_budget(sinapov14, "13.5")` (every cost of costs.lp is a
    quoted decimal) raised clingo's bare RuntimeError 'unexpected'."""
    import shutil

    from planners.objects import settings

    kb = tmp_path / "objects"
    shutil.copytree(KB_DIR, kb)
    costs = kb / "costs.lp"
    costs.write_text(costs.read_text().replace(
        "random_plus_budget(sinapov14, 13).", f"random_plus_budget(sinapov14, {budget})."))
    if expected is None:
        with pytest.raises(EngineError, match=r"random_plus_budget\(sinapov14, .*\): the budget "
                           "must be a number >= 0"):
            settings(["blue"], kb=kb, dataset="sinapov14")
    else:
        assert settings(["blue"], kb=kb, dataset="sinapov14").budget == expected


@pytest.mark.parametrize(("fact", "message"), [
    ("confusion(lift, blue, -3, 2, 3, 8).", "the counts TP, FP, FN, TN of a confusion fact are "
     "whole numbers >= 0"),
    ('confusion(lift, blue, "3", 2, 3, 8).', "the counts TP, FP, FN, TN"),
    ("confusion(lift, blue, 3, 2, 3).", "has 5 arguments; a confusion fact has 6"),
])
def test_a_malformed_confusion_fact_is_an_error(tmp_path, fact, message) -> None:
    """QA 4: a negative count made TP + FN = 0 and the readings silently
    uninformative (the bounds moved); a confusion/5 was ignored with a
    'no counts' warning only."""
    extra = tmp_path / "extra.lp"
    extra.write_text(fact + "\n")
    with pytest.raises(EngineError, match=message) as info:
        build(["blue"], kb=[KB_DIR, extra])
    assert info.value.details == (f"at {extra}:1",)


def test_one_grounding_serves_a_query_until_a_file_changes(tmp_path, monkeypatch):
    """parse_query, conflicting_values and the model read one kept grounding;
    an edited KB file (same size, so contents, not sizes or times, must tell)
    is grounded again."""
    import engine.compile.ground as ground
    from planners.objects import conflicting_values

    calls = []
    real = ground.ground_program
    monkeypatch.setattr(ground, "ground_program",
                        lambda *a, **k: calls.append(1) or real(*a, **k))
    (tmp_path / "words.lp").write_text('word("azure", blue).\n')
    kb = [KB_DIR, tmp_path]
    assert parse_query("an azure heavy object", kb=kb) == ["blue", "heavy"]
    assert conflicting_values(["blue", "heavy"], kb=kb) == []
    assert len(calls) == 1
    (tmp_path / "words.lp").write_text('word("azure", rice).\n')
    assert parse_query("an azure heavy object", kb=kb) == ["rice", "heavy"]
    assert len(calls) == 2


def test_an_included_file_edited_between_queries_is_read_again(tmp_path):
    """(before-stop review) The kept grounding is keyed on the KB's files; a file
    they #include is not one of them, so a KB with an #include is grounded anew."""
    (tmp_path / "main.lp").write_text('#include "words.inc".\n')
    (tmp_path / "words.inc").write_text('word("azure", blue).\n')
    kb = [KB_DIR, tmp_path]
    assert parse_query("an azure object", kb=kb) == ["blue"]
    (tmp_path / "words.inc").write_text('word("azure", rice).\n')
    assert parse_query("an azure object", kb=kb) == ["rice"]
