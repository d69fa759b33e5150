"""Findings of QA round 17 (a researcher writing new KBs from the docs).

Each test writes a small KB into ``tmp_path``.  The reference numbers are
derived by hand from the P-log rules and the model rules written in each
test (the derivation is in the comment beside each assertion); none is read
back from kbsdm.
"""

from __future__ import annotations

import argparse
import io
import warnings
from pathlib import Path

import numpy as np
import pytest

from engine.cli import main
from engine.commands._options import evidence_pair
from engine.compile import check_kb, compile_kb
from engine.errors import EngineError, EngineWarning, KBContractError, ModelError
from engine.repl import Session, run_repl

#: Where is the mug: a hidden drawer, an observable time of day (a MOMDP).
DRAWER = """\
drawer(d1; d2).
factor(location). value(location, D) :- drawer(D).
factor(time). value(time, (morning; evening)). observable(time).
action(look).
observation(o(T)) :- value(time, T).
observes(look, o(T)) :- holds(time, T).
reward(look, -1).
discount("0.9").
"""

#: P(time) uniform; P(location=d1 | morning) = 8/10, P(location=d1 | evening) = 3/10.
DRAWER_PLOG = """\
drawers = {d1, d2}.
times = {morning, evening}.
time : times.
location : drawers.
[t] random(time).
[l] random(location).
[l] pr(location = d1 | time = morning) = 8/10.
[l] pr(location = d1 | time = evening) = 3/10.
"""


def _kb(tmp_path: Path, model: str, plog: str | None = None) -> Path:
    (tmp_path / "model.lp").write_text(model)
    if plog is not None:
        (tmp_path / "context.plog").write_text(plog)
    return tmp_path


def _line(kb: Path, text: str) -> int:
    lines = (kb / "model.lp").read_text().split("\n")
    return next(i for i, line in enumerate(lines, 1) if text in line)


# ---------------------------------------------------------------- finding 2
def test_plog_and_an_explicit_marginal_of_one_factor_is_an_error(tmp_path: Path) -> None:
    # the explicit marginal won and the P-log prior (and --evidence) were dropped silently
    kb = _kb(tmp_path, DRAWER + 'initial(plog).\ninitial(location, d1, "1/2").\n', DRAWER_PLOG)
    [problem] = check_kb(kb)
    assert isinstance(problem, KBContractError)
    assert problem.message == (
        '`initial(location, d1, "1/2")` and `initial(plog)` both give the initial '
        "marginal of `location`")
    assert problem.span is not None and problem.span.line == _line(kb, "initial(location")
    assert [n.span.line for n in problem.notes] == [_line(kb, "initial(plog)")]
    with pytest.raises(KBContractError, match="both give the initial marginal"):
        compile_kb(kb, prior_evidence={"time": "morning"})


def test_plog_and_uniform_together_is_an_error(tmp_path: Path) -> None:
    # P-log won, silently
    kb = _kb(tmp_path, DRAWER + "initial(plog).\ninitial(uniform).\n", DRAWER_PLOG)
    [problem] = check_kb(kb)
    assert problem.message.startswith("`initial(uniform)` and `initial(plog)` both hold")
    assert problem.span is not None and problem.span.line == _line(kb, "initial(uniform)")
    assert [n.span.line for n in problem.notes] == [_line(kb, "initial(plog)")]


def test_an_explicit_marginal_of_a_factor_plog_does_not_name_is_kept(tmp_path: Path) -> None:
    # no conflict: `light` is no P-log attribute.  Hand-derived: location's prior is
    # P(d1) = (8/10 + 3/10) / 2 = 0.55; time (observable, no evidence) uniform;
    # light on with 1/4.  States: location, light, time (term order), values in term order
    # (d1, d2; off, on; evening, morning).
    kb = _kb(tmp_path, DRAWER + "factor(light). value(light, (on; off)).\n"
             'initial(plog).\ninitial(light, on, "1/4").\n', DRAWER_PLOG)
    m = compile_kb(kb)
    assert m.states.factor_names == ("light", "location", "time")
    loc, light, time = [0.55, 0.45], [0.75, 0.25], [0.5, 0.5]
    expected = [li * lo * t for li in light for lo in loc for t in time]
    np.testing.assert_allclose(m.initial, expected)


# ---------------------------------------------------------------- finding 3
def test_evidence_on_an_observable_factor_fixes_its_value(tmp_path: Path) -> None:
    # time=morning left time uniform: half the mass on `evening`, which the evidence
    # rules out.  Hand-derived: P(d1 | morning) = 8/10, P(time=morning) = 1.
    # States (location slowest): d1/evening, d1/morning, d2/evening, d2/morning.
    kb = _kb(tmp_path, DRAWER + "initial(plog).\n", DRAWER_PLOG)
    m = compile_kb(kb, prior_evidence={"time": "morning"})
    assert m.states.labels[:2] == ("location=d1, time=evening", "location=d1, time=morning")
    np.testing.assert_allclose(m.initial, [0.0, 0.8, 0.0, 0.2])
    # evening: P(d1 | evening) = 3/10
    m = compile_kb(kb, prior_evidence={"time": "evening"})
    np.testing.assert_allclose(m.initial, [0.3, 0.0, 0.7, 0.0])
    # without evidence nothing changes: the observable factor uniform, location's
    # marginal 0.55 (see above), their product
    m = compile_kb(kb)
    np.testing.assert_allclose(m.initial, [0.275, 0.275, 0.225, 0.225])


def test_evidence_on_an_observable_factor_with_an_explicit_marginal_is_an_error(
    tmp_path: Path,
) -> None:
    kb = _kb(tmp_path, DRAWER + 'initial(plog).\ninitial(time, morning, "1/2").\n', DRAWER_PLOG)
    compile_kb(kb)  # no evidence: time is no P-log marginal of the belief, the rule gives it
    [problem] = check_kb(kb, prior_evidence={"time": "evening"})
    assert "both give the initial marginal of `time`" in problem.message
    assert problem.details == ("`time` is a P-log attribute fixed by the evidence",)


# ---------------------------------------------------------------- finding 4
def test_a_prior_evidence_fact_in_a_kb_is_an_error_saying_how_evidence_is_given(
    tmp_path: Path,
) -> None:
    kb = _kb(tmp_path, DRAWER + "initial(plog).\nprior_evidence(time, morning).\n", DRAWER_PLOG)
    [problem] = check_kb(kb)
    assert problem.message.startswith(
        "`prior_evidence/2` is not in the model vocabulary and no rule uses it")
    assert problem.span is not None and problem.span.line == _line(kb, "prior_evidence(")
    assert problem.hint is not None and "kbsdm compile|solve|simulate KB --evidence time=morning" in problem.hint


# ---------------------------------------------------------------- finding 8
#: location has a value only where the mug exists: P(exists=yes) = 1/2, P(d1) = 8/10 then.
EXISTS_PLOG = """\
drawers = {d1, d2}.
yesno = {yes, no}.
exists : yesno.
location : drawers.
[e] random(exists).
[l] random(location) :- exists = yes.
[l] pr(location = d1) = 8/10.
"""


def test_plog_mass_without_a_value_is_warned_about(tmp_path: Path) -> None:
    model = DRAWER.replace("observable(time).", "") + "initial(plog).\n"
    kb = _kb(tmp_path, model, EXISTS_PLOG)
    with pytest.warns(EngineWarning) as caught:
        m = compile_kb(kb)
    [w] = [w for w in caught if "no value" in str(w.message)]
    assert f"model.lp:{_line(kb, 'initial(plog)')}:" in str(w.message)
    assert "the P-log attribute `location` has no value with probability 0.5" in str(w.message)
    # renormalised over exists=yes: d1 8/10, d2 2/10; time (hidden, no P-log attribute) uniform
    np.testing.assert_allclose(m.initial, [0.4, 0.4, 0.1, 0.1])
    # evidence exists=yes leaves no mass without a value: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", EngineWarning)
        compile_kb(kb, prior_evidence={"exists": "yes"})


def test_repl_marginal_shows_the_mass_without_a_value(tmp_path: Path) -> None:
    (tmp_path / "w.plog").write_text(EXISTS_PLOG)
    out, err = io.StringIO(), io.StringIO()
    run_repl(Session.open(tmp_path), stdin=io.StringIO(":marginal location\n"),
             stdout=out, stderr=err, interactive=False)
    rows = [line.split() for line in out.getvalue().splitlines()[2:]]
    # d1: 1/2 * 8/10, d2: 1/2 * 2/10, no value: P(exists=no) = 1/2
    assert rows == [["d1", "0.400000"], ["d2", "0.100000"], ["(no", "value)", "0.500000"]]


# ---------------------------------------------------------------- finding 9
#: A corridor of 3 cells and a battery that moves drain; battery low in cell 2 excluded.
CORRIDOR = """\
cell(1..3).
factor(pos). value(pos, C) :- cell(C).
factor(battery). value(battery, (high; low)). observable(battery).
action(left; right).
pr(right, pos, Q, "0.8") :- holds(pos, P), Q = P + 1, cell(Q).
pr(left, pos, Q, "0.8") :- holds(pos, P), Q = P - 1, cell(Q).
pr(A, battery, low, "0.1") :- action(A), holds(battery, high).
pr(A, battery, low, 1) :- action(A), holds(battery, low).
observation(b(B)) :- value(battery, B).
observes(A, b(B)) :- action(A), holds(battery, B).
discount("0.9").
:- holds(pos, 2), holds(battery, low).
"""


def test_check_lists_every_transition_into_an_excluded_state(tmp_path: Path) -> None:
    # it named one transition "and 1 more like it": by hand, `left` reaches
    # (low, 2) from (high, 2) (stays with 0.2, drains with 0.1), (high, 3) and (low, 3)
    # (moves with 0.8); `right` from (high, 1), (high, 2) and (low, 1).
    kb = _kb(tmp_path, CORRIDOR)
    problems = check_kb(kb)
    assert [p.message for p in problems] == [
        f"a transition of action `{a}` reaches a state the constraints exclude"
        for a in ("left", "right")]
    assert problems[0].details == (
        "3 transitions from 3 states:",
        "state `battery=high, pos=2` -> `battery=low, pos=2`",
        "state `battery=high, pos=3` -> `battery=low, pos=2`",
        "state `battery=low, pos=3` -> `battery=low, pos=2`",
    )
    assert problems[1].details == (
        "3 transitions from 3 states:",
        "state `battery=high, pos=1` -> `battery=low, pos=2`",
        "state `battery=high, pos=2` -> `battery=low, pos=2`",
        "state `battery=low, pos=1` -> `battery=low, pos=2`",
    )
    with pytest.raises(ModelError, match="action `left` reaches a state"):
        compile_kb(kb)


# --------------------------------------------------------------- finding 10
@pytest.mark.filterwarnings("ignore:.*does not occur in any rule head")  # (the session without kb/lib)
def test_repl_refuses_to_assert_a_state_atom_the_model_lacks(tmp_path: Path) -> None:
    kb = _kb(tmp_path, DRAWER.replace("observable(time).", "") + "terminal(done).\n")
    session = Session.open(kb, include_lib=True)  # as `kbsdm repl` opens it
    with pytest.raises(EngineError, match=r"unknown value `d3` of factor `location`") as err:
        session.assert_fact("holds(location, d3).")
    assert err.value.hint is not None and "values: d1, d2" in err.value.hint
    with pytest.raises(EngineError, match="unknown factor `locaton`") as err:
        session.assert_fact("holds(locaton, d1).")
    assert err.value.hint == "Did you mean `location`?"
    with pytest.raises(EngineError, match="unknown special state `don`") as err:
        session.assert_fact("holds(don).")
    assert err.value.hint == "Did you mean `done`?"
    assert session.facts == []
    assert session.assert_fact("holds(location, d1).") == "external"
    assert session.assert_fact("holds(done).") == "external"
    # without kb/lib, holds/2 is a plain predicate: a declared value is a fact, a typo is not
    bare = Session.open(kb)
    assert bare.assert_fact("holds(location, d1).") == "fact"
    with pytest.raises(EngineError, match=r"unknown value `d3` of factor `location`"):
        bare.assert_fact("holds(location, d3).")


# --------------------------------------------------------------- finding 12
def test_an_unquoted_decimal_gets_a_hint(tmp_path: Path) -> None:
    kb = _kb(tmp_path, DRAWER.replace("reward(look, -1).", "reward(look, -1.5)."))
    [problem] = check_kb(kb)
    assert problem.message.startswith("syntax error, unexpected .")
    assert problem.span is not None and problem.span.column == len("reward(look, -1") + 1
    assert problem.hint is not None and 'write the decimal `-1.5` as a string, "-1.5"' in problem.hint


# --------------------------------------------------------------- finding 15
@pytest.mark.parametrize("text, what", [
    ("user!=alice", "`!=` (a value ruled out)"),
    ("do(time=morning)", "`do(...)`"),
    ("obs(time=morning)", "`obs(...)`"),
    ("time=morning,user=bob", "several pairs in one option"),
])
def test_evidence_takes_name_value_only(text: str, what: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError) as err:
        evidence_pair(text)
    assert str(err.value).startswith(
        f"cannot read `{text}`: --evidence takes NAME=VALUE only")
    assert f"; {what}: not evidence for the prior" in str(err.value)


def test_evidence_with_an_attribute_with_arguments_is_read(
    tmp_path: Path, capsys: pytest.CaptureFixture[str],
) -> None:
    assert evidence_pair("color(cup)=red") == "color(cup)=red"
    kb = _kb(tmp_path, DRAWER + "initial(plog).\n", DRAWER_PLOG)
    with pytest.raises(SystemExit) as info:
        main(["compile", str(kb), "--evidence", "user!=alice"])
    assert info.value.code == 2
    assert "--evidence takes NAME=VALUE only" in capsys.readouterr().err
