"""QA s17 finding 3: overlap and sum checks only in contexts some possible world has.

Reference probabilities are computed by hand from the possible worlds (each
test says how).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.errors import KnowledgeError
from engine.plog import check_plog, load_plog, parse_query

WEEKEND = """\
days = {mon, tue, sat, sun}.
yesno = {yes, no}.
day : days.
weekend : yesno.
busy : yesno.
[d] random(day).
weekend = yes :- day = sat.
weekend = yes :- day = sun.
weekend = no :- not weekend = yes.
[b] random(busy).
[b] pr(busy = yes | weekend = yes) = 1/5.
[b] pr(busy = yes | day = mon) = 9/10.
"""


def _write(tmp_path: Path, text: str) -> str:
    path = tmp_path / "a.plog"
    path.write_text(text)
    return str(path)


def _p(path: str, query: str) -> float:
    return load_plog([path]).compile().probability(parse_query(query))


def test_derived_attribute_and_its_source_may_both_condition(tmp_path: Path) -> None:
    # day=mon gives weekend=no, so the two pr-atoms for busy=yes never meet.
    # Worlds: day uniform; busy=yes with 9/10 (mon), 1/2 (tue: indifference),
    # 1/5 (sat, sun): P = (9/10 + 1/2 + 1/5 + 1/5) / 4 = 9/20.
    path = _write(tmp_path, WEEKEND)
    assert check_plog([path]) == []
    assert _p(path, "P(busy=yes)") == pytest.approx(0.45, abs=1e-15)
    assert _p(path, "P(busy=yes | day=mon)") == pytest.approx(0.9, abs=1e-15)
    assert _p(path, "P(busy=yes | weekend=yes)") == pytest.approx(0.2, abs=1e-15)
    # do(day=mon) keeps the rules: weekend=no, busy=yes with 9/10
    assert _p(path, "P(busy=yes | do(day=mon))") == pytest.approx(0.9, abs=1e-15)


def test_an_intervention_that_makes_the_context_possible_is_refused(tmp_path: Path) -> None:
    # do(weekend=yes) cuts the rules for weekend: day=mon, weekend=yes is then
    # a world where both pr-atoms apply, so the query is an error at them.
    path = _write(tmp_path, WEEKEND)
    prog = load_plog([path]).compile()
    with pytest.raises(KnowledgeError, match="can apply together") as info:
        prog.probability(parse_query("P(busy=yes | do(weekend=yes))"))
    text = str(info.value)
    assert f"{path}:12:" in text and f"{path}:11:" in text
    assert "do(weekend=yes)" in text and "weekend=yes, day=mon" in text


def test_context_where_the_random_rule_does_not_apply(tmp_path: Path) -> None:
    # x is random only when r=no; pr(x=a | r=yes) never applies in a world.
    # r uniform; r=no: pr(x=a) = 1/3; r=yes: x has no value.  P(x=a) = 1/6.
    path = _write(tmp_path, """\
yesno = {yes, no}.
s = {a, b, c}.
r : yesno. x : s.
[r] random(r).
[x] random(x) :- r = no.
[x] pr(x = a | r = yes) = 1/2.
[x] pr(x = a) = 1/3.
""")
    assert check_plog([path]) == []
    assert _p(path, "P(x=a)") == pytest.approx(1 / 6, abs=1e-15)


def test_sum_above_one_only_where_the_random_rule_does_not_apply(tmp_path: Path) -> None:
    # r=no: pr(x=b) = 1/2, a and c share 1/2; P(x=a) = 1/2 * 1/4 = 1/8.
    path = _write(tmp_path, """\
yesno = {yes, no}.
s = {a, b, c}.
r : yesno. x : s.
[r] random(r).
[x] random(x) :- r = no.
[x] pr(x = a | r = yes) = 7/10.
[x] pr(x = b) = 1/2.
""")
    assert check_plog([path]) == []
    assert _p(path, "P(x=a)") == pytest.approx(1 / 8, abs=1e-15)


def test_a_real_overlap_is_still_refused_at_its_line(tmp_path: Path) -> None:
    # x is random in every world, so r=yes has both pr-atoms for x=a
    path = _write(tmp_path, """\
yesno = {yes, no}.
s = {a, b, c}.
r : yesno. x : s.
[r] random(r).
[x] random(x).
[x] pr(x = a | r = yes) = 1/2.
[x] pr(x = a) = 1/3.
""")
    problems = check_plog([path])
    assert len(problems) == 1
    text = str(problems[0])
    assert f"{path}:7:" in text and "can apply together" in text and "r=yes" in text


def test_a_real_sum_above_one_is_still_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, """\
yesno = {yes, no}.
s = {a, b, c}.
r : yesno. x : s.
[r] random(r).
[x] random(x) :- r = no.
[x] pr(x = a | r = no) = 7/10.
[x] pr(x = b) = 1/2.
""")
    problems = check_plog([path])
    assert len(problems) == 1
    assert "sum to 6/5" in str(problems[0]) and f"{path}:" in str(problems[0])


def test_a_constraint_can_rule_the_context_out(tmp_path: Path) -> None:
    # `:- a = yes, b = yes.` leaves the worlds (a, b) in {yy excluded}: the
    # overlap of x's pr-atoms at a=yes, b=yes is in no world.  Worlds (a, b)
    # each 1/4 before the constraint, 1/3 after; x=v with 1/2 given a=yes
    # (b=no), 1/4 given b=yes (a=no), 1/3 (indifference) given a=no, b=no:
    # P(x=v) = (1/2 + 1/4 + 1/3) / 3 = 13/36.
    path = _write(tmp_path, """\
yesno = {yes, no}.
s = {v, w, u}.
a : yesno. b : yesno. x : s.
[a] random(a). [b] random(b). [x] random(x).
:- a = yes, b = yes.
[x] pr(x = v | a = yes) = 1/2.
[x] pr(x = v | b = yes) = 1/4.
""")
    assert check_plog([path]) == []
    assert _p(path, "P(x=v)") == pytest.approx(13 / 36, abs=1e-15)


def test_parameterised_attributes(tmp_path: Path) -> None:
    # per person P: day uniform on {mon, sat}; busy(P)=yes with 9/10 on mon,
    # 1/5 on sat (weekend): P(busy(p1)=yes) = (9/10 + 1/5) / 2 = 11/20.
    path = _write(tmp_path, """\
ps = {p1, p2}.
days = {mon, sat}.
yn = {yes, no}.
day : ps -> days.
weekend : ps -> yn.
busy : ps -> yn.
#domain ps(P).
[d] random(day(P)).
weekend(P) = yes :- day(P) = sat.
weekend(P) = no :- day(P) = mon.
[b] random(busy(P)).
[b] pr(busy(P) = yes | weekend(P) = yes) = 1/5.
[b] pr(busy(P) = yes | day(P) = mon) = 9/10.
""")
    assert check_plog([path]) == []
    assert _p(path, "P(busy(p1)=yes)") == pytest.approx(0.55, abs=1e-15)
    assert _p(path, "P(busy(p2)=yes | day(p1)=mon)") == pytest.approx(0.55, abs=1e-15)
    with pytest.raises(KnowledgeError, match=r"busy\(p2\)=yes` can apply together"):
        _p(path, "P(busy(p1)=yes | do(weekend(p2)=yes))")
