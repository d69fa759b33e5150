"""QA s17 findings 8 and 9: impossible evidence and programs without worlds are
traced to the statements that cause them (file and line)."""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.errors import ImpossibleObservation, KnowledgeError
from engine.plog import load_plog, parse_query

OD = """\
yesno = {yes, no}.
s = {a, b, c}.
r : yesno. x : s. y : yesno.
[r] random(r).
[r] pr(r = yes) = 1/4.
[x] random(x).
[x] pr(x = a | r = yes) = 1/2.
[y] random(y).
[y] pr(y = yes | x = a) = 9/10.
obs(y = yes).
"""


def _load(tmp_path: Path, text: str):  # type: ignore[no-untyped-def]
    path = tmp_path / "a.plog"
    path.write_text(text)
    return str(path), load_plog([path]).compile()


def test_a_program_obs_against_a_query_do_is_named_at_its_line(tmp_path: Path) -> None:
    path, prog = _load(tmp_path, OD)
    for query in ("P(r=yes | do(y=no))", "P(r=yes | r=yes, do(y=no))"):
        with pytest.raises(ImpossibleObservation) as info:
            prog.probability(parse_query(query))
        err = info.value
        assert err.span is not None and (err.span.path, err.span.line) == (path, 10)
        assert any("obs(y=yes) cannot hold" in d for d in err.details)
        assert [str(n.span).split(":")[1] for n in err.notes] == ["10"]
    # obs(y=yes) with do(y=yes) is fine: y=yes in every world
    assert prog.probability(parse_query("P(y=yes | do(y=yes))")) == 1.0


def test_constraints_that_leave_no_world_under_a_do_are_named(tmp_path: Path) -> None:
    path, prog = _load(tmp_path, """\
yn = {yes, no}.
y : yn. r : yn.
[r] random(r).
y = yes :- r = yes.
y = no :- r = no.
:- y = no, r = yes.
:- y = no, r = no.
""")
    with pytest.raises(ImpossibleObservation) as info:
        prog.probability(parse_query("P(r=yes | do(y=no))"))
    err = info.value
    assert err.span is not None and (err.span.path, err.span.line) == (path, 6)
    assert any("under do(y=no) the program itself has no possible world" in d
               for d in err.details)
    assert [n.span.line for n in err.notes if n.span] == [7]


def test_two_facts_giving_one_attribute_two_values_are_located(tmp_path: Path) -> None:
    path = tmp_path / "a.plog"
    path.write_text("s = {a, b}.\nx : s.\nx = a.\nx = b.\n")
    with pytest.raises(KnowledgeError) as info:
        load_plog([path]).compile()
    err = info.value
    assert err.first_line().startswith(f"{path}:4:")
    assert "give an attribute two values" in err.first_line()
    assert err.details[0].startswith("`x=a.` (line 3) and `x=b.` (line 4) give `x` two values")


def test_rules_that_may_give_two_values_are_listed_with_the_constraints(tmp_path: Path) -> None:
    # c=y gives x both a and b (uniqueness removes those worlds), and the
    # constraint removes c=n: no world is left; both causes are named.
    path = tmp_path / "a.plog"
    path.write_text(
        "s = {a, b}.\nyn = {y, n}.\nx : s.\nc : yn.\n[c] random(c).\n"
        "x = a :- c = y.\nx = b.\n:- c = n.\n"
    )
    with pytest.raises(KnowledgeError) as info:
        load_plog([path]).compile().probability(parse_query("P(x=a)"))
    err = info.value
    text = str(err)
    assert "its rules and constraints rule out every world" in err.first_line()
    assert "can give `x` two values" in text and "line 6" in text and "line 7" in text
    assert f"{path}:8:" in text  # the constraint, as a note
