"""Diagnostics of the model compiler: file:line of the rule(s), the action and
state in words, did-you-mean, and ``check_kb`` listing every problem.

The fixtures are in ``tests/kb/models/<case>/model.lp``; each names its error in
its first comment.  Paths are given relative to the repository root, as a
user types them, so the messages quote them verbatim.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.compile import check_kb, compile_kb
from engine.errors import (
    EngineError,
    KBContractError,
    KBSyntaxError,
    ModelError,
    UnknownName,
)

REPO = Path(__file__).resolve().parents[2]
CASES = "tests/kb/models"


@pytest.fixture(autouse=True)
def _at_repo_root(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)


def _line_of(case: str, needle: str) -> int:
    lines = (REPO / CASES / case / "model.lp").read_text().splitlines()
    return next(i for i, ln in enumerate(lines, 1) if ln.startswith(needle))


def test_distribution_not_summing_to_one_names_rules_action_and_state() -> None:
    with pytest.raises(ModelError) as err:
        compile_kb(f"{CASES}/bad_sum")
    e = err.value
    second = _line_of("bad_sum", 'pr_obs(ask(item), heard(tea), "0.3")')
    first = _line_of("bad_sum", 'pr_obs(ask(item), heard(V), "0.9")')
    assert e.first_line().startswith(f"{CASES}/bad_sum/model.lp:{second}:1-")
    assert e.first_line().endswith(": error: observation probabilities do not sum to 1")
    assert e.details[0] == (
        "action `ask(item)`, next state `item=coffee, recipient=alice`: "
        "sum = 1.2 (no value left for indifference)"
    )
    assert [str(n.span).split(":")[:2] for n in e.notes] == [[f"{CASES}/bad_sum/model.lp", str(first)]]


def test_transition_not_summing_to_one() -> None:
    with pytest.raises(ModelError) as err:
        compile_kb(f"{CASES}/bad_transition")
    e = err.value
    assert "transition probabilities of `door` do not sum to 1" in e.first_line()
    assert e.details[0].startswith("action `push`, state `door=open, light=off`: sum = 1.1")
    lines = {e.span.line, *(n.span.line for n in e.notes)}
    assert lines == {
        _line_of("bad_transition", 'pr(push, door, closed'),
        _line_of("bad_transition", 'pr(push, door, open'),
    }


def test_action_without_observation_distribution() -> None:
    with pytest.raises(KBContractError) as err:
        compile_kb(f"{CASES}/no_obs")
    line = _line_of("no_obs", "action(wave).")
    assert err.value.first_line() == (
        f"{CASES}/no_obs/model.lp:{line}:1-14: error: action `wave` has no observation distribution"
    )


def test_unknown_factor_with_did_you_mean() -> None:
    with pytest.raises(UnknownName) as err:
        compile_kb(f"{CASES}/unknown_factor")
    line = _line_of("unknown_factor", "pr_obs(ask, heard(coffee)")
    text = (REPO / CASES / "unknown_factor" / "model.lp").read_text().splitlines()[line - 1]
    col = text.index("holds(itme") + 1
    assert err.value.first_line() == (
        f"{CASES}/unknown_factor/model.lp:{line}:{col}-{col + len('holds(itme, coffee)')}: "
        "error: unknown factor `itme`"
    )
    assert err.value.hint == "Did you mean `item`?"


def test_unparsable_number_is_located() -> None:
    with pytest.raises(KBContractError) as err:
        compile_kb(f"{CASES}/bad_number")
    line = _line_of("bad_number", "pr_obs(ask")
    assert err.value.first_line().startswith(f"{CASES}/bad_number/model.lp:{line}:1-")
    assert err.value.first_line().endswith('error: cannot read probability `"0.8x"` as a number')


def test_check_reports_every_problem() -> None:
    problems = check_kb(f"{CASES}/many_errors")
    firsts = [p.first_line() for p in problems]
    assert len(problems) == 4, firsts
    assert any("unknown value `cofee` of factor `item`" in f for f in firsts)
    assert any("observation probabilities do not sum to 1" in f for f in firsts)
    assert any('probability `"2"` is not in [0, 1]' in f for f in firsts)
    assert any("action `wave` has no observation distribution" in f for f in firsts)
    assert all(f.startswith(f"{CASES}/many_errors/model.lp:") for f in firsts)
    # compile stops at the first one
    with pytest.raises(EngineError) as err:
        compile_kb(f"{CASES}/many_errors")
    assert err.value.first_line() == firsts[0]


def test_syntax_errors_are_all_listed_with_clingo_locations() -> None:
    with pytest.raises(KBSyntaxError) as err:
        compile_kb(f"{CASES}/syntax")
    assert err.value.first_line().startswith(f"{CASES}/syntax/model.lp:3:1-")
    problems = check_kb(f"{CASES}/syntax")
    assert [p.span.line for p in problems] == [3, 4]
    # compile shows both in full, the second after the first (it was a detail line)
    rendered = err.value.render()
    assert rendered.count("error: ") == 2
    assert rendered.splitlines()[-len(problems[1].render().splitlines()):] == (
        problems[1].render().splitlines())


def test_declaration_depending_on_the_state_is_refused() -> None:
    problems = check_kb(f"{CASES}/dependent_decl")
    line = _line_of("dependent_decl", "value(cup, empty)")
    assert [p.first_line() for p in problems] == [
        f"{CASES}/dependent_decl/model.lp:{line}:1-43: error: `value(cup,empty)` depends on the state"
    ]


def test_misspelt_reserved_predicate_gets_a_suggestion() -> None:
    problems = check_kb(f"{CASES}/typo")
    line = _line_of("typo", "observe(ask")
    assert problems[0].first_line() == (
        f"{CASES}/typo/model.lp:{line}:1-42: error: "
        "`observe/2` is not in the model vocabulary and no rule uses it"
    )
    assert problems[0].hint == "Did you mean `observes/2`?"
    # ... and the consequence is reported too
    assert "action `ask` has no observation distribution" in problems[1].first_line()


def test_missing_period_gets_a_hint() -> None:
    with pytest.raises(KBSyntaxError) as err:
        compile_kb(f"{CASES}/syntax")
    assert err.value.hint == "line 2 does not end with `.`; is a period missing there?"


BASE = """factor(door). value(door, (open; closed)).
factor(light). value(light, (on; off)).
action(push). observation(nothing). observes(push, nothing).
discount("0.9").
"""


def _kb(tmp_path: Path, text: str) -> Path:
    (tmp_path / "model.lp").write_text(BASE + text)
    return tmp_path


def test_transition_into_an_excluded_state(tmp_path: Path) -> None:
    kb = _kb(tmp_path, ":- holds(door, closed), holds(light, off).\n"
                       'pr(push, door, closed, "1") :- holds(door, open).\n')
    with pytest.raises(ModelError) as err:
        compile_kb(kb)
    assert "a transition of action `push` reaches a state the constraints exclude" in err.value.first_line()
    assert err.value.details == ("state `door=open, light=off` -> `door=closed, light=off`",)
    assert err.value.span.line == 6


def test_conflicting_probabilities_for_one_value(tmp_path: Path) -> None:
    kb = _kb(tmp_path, 'pr(push, door, open, "0.5") :- holds(light, on).\n'
                       'pr(push, door, open, "0.25") :- holds(door, open).\n')
    with pytest.raises(ModelError, match="two rules give different probabilities to one value") as err:
        compile_kb(kb)
    assert "state `door=open, light=on`" in err.value.details[0]
    assert {err.value.span.line, *(n.span.line for n in err.value.notes)} == {5, 6}


def test_two_rewards_for_one_state(tmp_path: Path) -> None:
    kb = _kb(tmp_path, 'reward(push, -1).\nreward(push, 5) :- holds(door, open).\n')
    with pytest.raises(ModelError, match="two rules give different rewards") as err:
        compile_kb(kb)
    assert err.value.details == ("action `push`, state `door=open, light=off`",)


def test_missing_discount_and_unknown_action(tmp_path: Path) -> None:
    (tmp_path / "model.lp").write_text(
        BASE.replace('discount("0.9").\n', "") + "reward(pusj, -1).\n"
    )
    firsts = [p.first_line() for p in check_kb(tmp_path)]
    assert any(f.endswith("error: the knowledge base declares no discount") for f in firsts)
    assert any("unknown action `pusj`" in f for f in firsts)


def test_illegal_actions_need_an_illegal_reward(tmp_path: Path) -> None:
    kb = _kb(tmp_path, "legal(push) :- holds(light, on).\n")
    with pytest.raises(KBContractError, match="no single `illegal_reward/1`"):
        compile_kb(kb)


# Reference behaviour (D1, D9): clingo wraps 32-bit integers silently
# (`reward(push, 3000000000)` compiled to -1294967296.0) and its Python
# binding crashes on a non-ASCII name; the compiler refuses both at the
# literal, before clingo reads the file.
def test_integer_beyond_32_bits_is_refused_at_the_literal(tmp_path: Path) -> None:
    kb = _kb(tmp_path, "reward(push, 3000000000).\n")
    with pytest.raises(KBSyntaxError) as err:
        compile_kb(kb)
    assert err.value.first_line() == (
        f"{kb / 'model.lp'}:5:14-24: error: integer 3000000000 is out of range"
    )
    assert [p.first_line() for p in check_kb(kb)] == [err.value.first_line()]


def test_non_ascii_name_and_parameter_are_refused(tmp_path: Path) -> None:
    kb = _kb(tmp_path, "action(café).\n")
    with pytest.raises(KBSyntaxError) as err:
        compile_kb(kb)
    assert err.value.first_line() == (
        f"{kb / 'model.lp'}:5:11-12: error: unexpected character 'é' (U+00E9)"
    )
    with pytest.raises(EngineError) as err:
        compile_kb("kb/tiger", params={"track": "café"})
    assert err.value.first_line() == "error: cannot read `track=café` as a parameter"
    assert err.value.details == ("unexpected character 'é' (U+00E9)",)


@pytest.mark.parametrize("number", ['"1e400"', '"-1e400"', '"1e999999999"'])
def test_reward_beyond_float_range_is_located(tmp_path: Path, number: str) -> None:
    """Reference (QA D6): OverflowError in build.py (`float(Fraction)`); a huge
    exponent would also have taken minutes to compute exactly."""
    kb = _kb(tmp_path, f"reward(push, {number}).\n")
    with pytest.raises(KBContractError) as err:
        compile_kb(kb)
    assert err.value.first_line() == (
        f"{kb / 'model.lp'}:5:1-{len(number) + 16}: error: "
        f"reward `{number}` is out of range for a float"
    )
    assert [p.first_line() for p in check_kb(kb)] == [err.value.first_line()]


@pytest.mark.parametrize(
    ("rules", "columns"),
    [("x ; y.\n", "1-7"), ("a | b :- x.\nx.\n", "1-12"), ("p(D) : value(door, D).\n", "1-23")],
    ids=["fact", "rule", "conditional"],
)
def test_disjunction_is_refused_with_its_location(
    tmp_path: Path, rules: str, columns: str
) -> None:
    """Reference (QA D10): docs/kb-language.md says a model KB has no choice
    rules or disjunction; `x ; y.` used to compile, treating `x` as true."""
    kb = _kb(tmp_path, rules + "reward(push, -1) :- x.\n")
    with pytest.raises(KBContractError) as err:
        compile_kb(kb)
    assert err.value.first_line() == (
        f"{kb / 'model.lp'}:5:{columns}: error: "
        "disjunction is not supported in a model knowledge base"
    )
    assert [p.first_line() for p in check_kb(kb)] == [err.value.first_line()]


def test_a_folder_without_knowledge_files_is_named(tmp_path) -> None:
    # (before: "the knowledge base declares no state factor", naming no folder)
    from engine.compile import check_kb, compile_kb
    from engine.errors import KBContractError

    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(KBContractError, match=f"{empty}: no knowledge files"):
        compile_kb(empty)
    problems = check_kb(empty)
    assert len(problems) == 1 and f"{empty}: no knowledge files" in problems[0].first_line()


def _tiger_with(tmp_path: Path, replace: tuple[str, str] = ("", ""), extra: str = "") -> Path:
    kb = tmp_path / "kb"
    kb.mkdir(parents=True)
    text = (REPO / "kb" / "tiger" / "model.lp").read_text()
    if replace[0]:
        assert replace[0] in text
        text = text.replace(*replace)
    (kb / "model.lp").write_text(text + extra)
    return kb


def _line(kb: Path, needle: str) -> int:
    lines = (kb / "model.lp").read_text().splitlines()
    return next(i for i, ln in enumerate(lines, 1) if ln.startswith(needle))


def test_choice_rules_and_recursion_are_located(tmp_path: Path) -> None:
    # (before: `error: choice rules are not supported ...` with no file or line)
    choice = _tiger_with(tmp_path / "a", extra="{ x }.\nreward(listen, 5) :- x.\n")
    [problem] = check_kb(choice)
    assert problem.first_line() == (
        f"{choice}/model.lp:{_line(choice, '{ x }')}:1-7: error: "
        "choice rules are not supported in a model knowledge base")
    cycle = _tiger_with(tmp_path / "b", extra="x :- holds(tiger, left), not y.\n"
                        "y :- holds(tiger, left), not x.\nreward(listen, 5) :- x.\n")
    [problem] = check_kb(cycle)
    assert problem.span is not None and problem.span.path == f"{cycle}/model.lp"
    assert problem.span.line in (_line(cycle, "x :-"), _line(cycle, "y :-"))
    assert [n.span.line for n in problem.notes] == [
        ({_line(cycle, "x :-"), _line(cycle, "y :-")} - {problem.span.line}).pop()]
    self_loop = _tiger_with(tmp_path / "c", extra="x :- not x, holds(tiger, left).\n"
                            "reward(listen, 5) :- x.\n")
    [problem] = check_kb(self_loop)
    assert problem.span is not None and problem.span.line == _line(self_loop, "x :-")
    assert problem.details == ("atom `x` depends on itself",)  # (it said `x` and `x`)


def test_a_pool_declaration_is_not_blamed_for_another_rule(tmp_path: Path) -> None:
    # `value(tiger, (left; right)).` cannot make value(tiger, middle): the error is at the
    # rule that does (it pointed at the pool)
    kb = _tiger_with(tmp_path, ("value(tiger, D) :- door(D).", "value(tiger, (left; right))."),
                     "value(tiger, middle) :- holds(tiger, left).\n")
    [problem] = check_kb(kb)
    assert problem.span is not None and problem.span.line == _line(kb, "value(tiger, middle)")


def test_prior_evidence_for_a_kb_without_a_plog_prior_is_refused() -> None:
    # the CLI refused `--evidence` here; the API ignored it and built a uniform belief
    with pytest.raises(EngineError, match="prior evidence applies to a KB whose initial belief"):
        compile_kb("kb/tiger", prior_evidence={"bogus": "x"})
    [problem] = check_kb("kb/tiger", prior_evidence={"time": "morning"})
    assert "has no `initial(plog).`" in problem.first_line()


def test_a_state_space_past_the_limit_is_refused_before_its_table(tmp_path: Path) -> None:
    # 40 extra factors of 5 values (`kbsdm experiment search --extra-objects 40`) ended in
    # numpy's "array is too big" traceback; 8 of them took gigabytes before any answer
    from engine.compile.build import MAX_STATES

    names = "; ".join(f"x{i}" for i in range(1, 41))
    kb = _tiger_with(tmp_path, extra=f"factor({names}).\nvalue(({names}), (a; b; c; d; e)).\n")
    with pytest.raises(ModelError) as info:
        compile_kb(kb)
    n = 2 * 5**40  # tiger's two doors times 5**40
    assert info.value.message.startswith(f"the factors give {n:,} states, more than")
    assert f"({MAX_STATES:,}:" in info.value.message
    assert info.value.details[0].endswith(", and 33 more factors")
    assert info.value.span is not None and info.value.span.path == f"{kb}/model.lp"


def test_kb_lib_is_named_as_the_vocabulary_not_an_empty_folder() -> None:
    # (QA 5: `kbsdm solve kb/lib` said "no knowledge files (*.lp)" of a folder
    # holding pomdp.lp, the vocabulary every KB loads)
    from engine.compile import compile_kb
    from engine.errors import KBContractError
    from engine.knowledge import KB_ROOT

    with pytest.raises(KBContractError, match="is the model vocabulary every knowledge base loads"):
        compile_kb(KB_ROOT / "lib")


# QA 21: where an action is illegal its rules still have to make sense; a sum
# above 1 there was accepted while two probabilities for one value were refused.
def test_a_sum_above_one_is_refused_where_the_action_is_illegal(tmp_path: Path) -> None:
    kb = _kb(tmp_path, 'legal(push) :- holds(light, on).\nillegal_reward("-1").\n'
                       'pr(push, door, open, "0.7") :- holds(light, off).\n'
                       'pr(push, door, closed, "0.7") :- holds(light, off).\n')
    with pytest.raises(ModelError, match="transition probabilities of `door` do not sum to 1") as err:
        compile_kb(kb)
    assert "light=off" in err.value.details[0] and "sum = 1.4" in err.value.details[0]
    # the same rules where the action is legal everywhere: the same error
    legal_kb = tmp_path / "legal"
    legal_kb.mkdir()
    (legal_kb / "model.lp").write_text(
        (tmp_path / "model.lp").read_text().replace("legal(push) :- holds(light, on).\n", "")
        .replace('illegal_reward("-1").\n', ""))
    with pytest.raises(ModelError, match="do not sum to 1"):
        compile_kb(legal_kb)


def test_a_goto_and_a_change_at_once_are_refused_where_the_action_is_illegal(
        tmp_path: Path) -> None:
    kb = _kb(tmp_path, 'special(term). terminal(term).\n'
                       'legal(push) :- holds(light, on).\nillegal_reward("-1").\n'
                       'goto(push, term) :- holds(light, off).\n'
                       'pr(push, door, open, "0.5") :- holds(light, off).\n')
    with pytest.raises(ModelError, match="goes to a special state and changes a factor at once"):
        compile_kb(kb)


def test_rules_that_make_sense_where_the_action_is_illegal_leave_the_state(
        tmp_path: Path) -> None:
    # the tensor is unchanged by the check: push is illegal with the light off,
    # so there it leaves the state as it is, whatever pr says; with the light
    # on the same rule gives open 0.7 and closed (indifference) 0.3
    kb = _kb(tmp_path, 'legal(push) :- holds(light, on).\nillegal_reward("-1").\n'
                       'pr(push, door, open, "0.7").\n')
    m = compile_kb(kb)
    a = m.actions.index("push")
    T = m.dense_T()[a]
    labels = [m.states.label(s) for s in range(m.n_states)]
    for s, label in enumerate(labels):
        if "light=off" in label:
            assert T[s, s] == 1.0
        else:
            to_open = labels.index(label.replace("door=closed", "door=open"))
            to_closed = labels.index(label.replace("door=open", "door=closed"))
            assert T[s, to_open] == pytest.approx(0.7) and T[s, to_closed] == pytest.approx(0.3)


def test_a_pool_across_arguments_gets_the_pool_hint(tmp_path: Path) -> None:
    # QA 21: `value(door, left; right).` is clingo's pool value(door, left),
    # value(right); the hint only said "Did you mean `value/2`?"
    (tmp_path / "model.lp").write_text(
        "factor(door). value(door, left; right).\n"
        'action(go). observation(o). observes(go, o).\ndiscount("0.9").\n')
    hints = [p.hint or "" for p in check_kb(tmp_path)]
    assert any("a `;` between arguments pools whole argument lists" in h
               and "`value(a, (b; c))`" in h for h in hints)


def test_a_probability_below_the_smallest_double_is_a_problem(tmp_path: Path) -> None:
    """QA 23: pr_obs(..., "1/10^400") compiled silently, its entry dropped
    (0.0 as a float) from the observation matrix; `check` said ok."""
    tiny = "1/1" + "0" * 400
    (tmp_path / "model.lp").write_text(
        "factor(pos). value(pos, 1..2).\naction(stay).\n"
        "observation(see(P)) :- value(pos, P).\nobserves(stay, see(P)) :- value(pos, P).\n"
        f'pr_obs(stay, see(P), "{tiny}") :- holds(pos, P).\n'
        'discount("0.9").\nreward(stay, 1).\ninitial(pos, 1, "1").\n'
    )
    problems = check_kb(tmp_path)
    firsts = [p.first_line() for p in problems]
    assert any(f.startswith(f"{tmp_path}/model.lp:5:1-") and "below 2.2e-308" in f
               for f in firsts), firsts
