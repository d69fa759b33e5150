"""Model-compiler diagnostics from QA round 16 (findings F1-F11).

Each test writes a small KB into ``tmp_path``: ``BASE`` below plus the lines
under test, so the expected line numbers are counted from ``BASE`` (7 lines)
and the expected columns from the text the test appends.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.compile import check_kb, compile_kb
from engine.errors import EngineError

#: Two factors (a: 1, 2; b: x, y), one terminal state, three actions.
BASE = """\
factor(a). value(a, (1; 2)).
factor(b). value(b, (x; y)).
terminal(end).
action(push; wait; quit).
observation(hi; none).
observes(A, hi) :- action(A), not holds(end).   observes(A, none) :- action(A), holds(end).
discount("0.95").  terminates(quit).
"""
BASE_LINES = 7


def _kb(tmp_path: Path, text: str, base: str = BASE) -> Path:
    kb = tmp_path / "kb"
    kb.mkdir(exist_ok=True)
    (kb / "model.lp").write_text(base + text)
    return kb


def _where(kb: Path, line: int, columns: str) -> str:
    return f"{kb / 'model.lp'}:{line}:{columns}"


def _single(kb: Path) -> EngineError:
    """The one problem ``check_kb`` finds; ``compile_kb`` must raise the same."""
    problems = check_kb(kb)
    assert len(problems) == 1, [p.render() for p in problems]
    with pytest.raises(EngineError) as err:
        compile_kb(kb)
    assert err.value.first_line() == problems[0].first_line()
    return problems[0]


# -- F4: every state removed by the constraints ------------------------------

def test_constraints_excluding_every_assignment_are_named_with_a_special_state(
    tmp_path: Path,
) -> None:
    # before: "initial probabilities of the special states exceed 1", no location
    # (and no initial(S, P) in the KB)
    kb = _kb(tmp_path, ":- holds(a, 1). :- holds(a, 2).\n")
    e = _single(kb)
    line = BASE_LINES + 1
    # columns: `:- holds(a, 1).` is 1-16, the second constraint 17-32
    assert e.first_line() == (
        f"{_where(kb, line, '1-16')}: error: the constraints exclude every assignment "
        "of the factors (only special states are left)"
    )
    assert [str(n.span) for n in e.notes] == [_where(kb, line, "17-32")]
    assert e.hint and "at least one assignment" in e.hint


def test_constraints_excluding_every_state_are_located(tmp_path: Path) -> None:
    # before: "the constraints exclude every state" with no location
    base = BASE.replace("terminal(end).", "").replace(
        "observes(A, none) :- action(A), holds(end).", "").replace("terminates(quit).", "")
    kb = _kb(tmp_path, ":- holds(a, 1).\n:- holds(a, 2).\n", base=base)
    e = _single(kb)
    assert e.first_line() == (
        f"{_where(kb, BASE_LINES + 1, '1-16')}: error: the constraints exclude every state"
    )
    assert [str(n.span) for n in e.notes] == [_where(kb, BASE_LINES + 2, "1-16")]


def test_a_model_of_special_states_only_needs_their_initial_mass(tmp_path: Path) -> None:
    # no factor: the special states are the whole model; their initial mass (0 here,
    # nothing given) was reported as "exceed 1"
    kb = _kb(tmp_path, "", base='terminal(end). action(w). observation(o). observes(w, o).\n'
             'discount("0.9").\n')
    e = _single(kb)
    assert e.first_line() == (
        "error: initial probabilities of the special states sum to 0, not 1 "
        "(the model has no other state)"
    )


# -- F5: choice rules ---------------------------------------------------------

@pytest.mark.parametrize(
    ("rule", "columns"),
    [
        ("{ foo(a;b) }. reward(wait, 1) :- foo(a).", "1-14"),  # a pooled head had no location
        ("{ foo }.", "1-9"),  # unused: compiled silently, though the doc refuses choice rules
        ("1 { bar(X) : value(b, X) } 1. reward(wait, 1) :- bar(x).", "1-30"),
        ("1 = #sum { 1: foo }. reward(wait, 1) :- foo.", "1-21"),
    ],
    ids=["pool", "unused", "bounds", "head-aggregate"],
)
def test_a_choice_rule_is_an_error_at_its_rule(tmp_path: Path, rule: str, columns: str) -> None:
    kb = _kb(tmp_path, rule + "\n")
    e = _single(kb)  # (the bounds' constraint is not reported as well)
    # columns: the choice rule is the first statement of the appended line
    assert e.first_line() == (
        f"{_where(kb, BASE_LINES + 1, columns)}: error: "
        "choice rules are not supported in a model knowledge base"
    )


def test_check_goes_on_after_a_choice_rule(tmp_path: Path) -> None:
    # before: the choice-rule error was raised while evaluating `foo`, so
    # `kbsdm check` reported it alone and missed the unknown action `jump`
    kb = _kb(tmp_path, "reward(jump, 1).\n{ foo }. reward(quit, 1) :- foo.\n")
    firsts = sorted(p.first_line() for p in check_kb(kb))
    assert firsts == sorted([
        f"{_where(kb, BASE_LINES + 1, '1-17')}: error: unknown action `jump`",
        f"{_where(kb, BASE_LINES + 2, '1-9')}: error: "
        "choice rules are not supported in a model knowledge base",
    ])


# -- F6: recursion through a pooled head ---------------------------------------

def test_recursion_through_a_pooled_head_is_located(tmp_path: Path) -> None:
    # before: "recursion through atoms that depend on the state" with no location:
    # the pooled head `p(1;2)` was not among the rule heads searched
    kb = _kb(tmp_path, "p(1;2) :- holds(a, 1), not q.\nq :- p(1).\nreward(wait, 1) :- q.\n")
    e = _single(kb)
    assert e.span is not None and e.span.path == str(kb / "model.lp")
    lines = {e.span.line, *(n.span.line for n in e.notes)}
    assert lines == {BASE_LINES + 1, BASE_LINES + 2}  # the two rules of the cycle
    assert "recursion through atoms that depend on the state" in e.first_line()


def test_a_pooled_reserved_head_is_tagged_with_its_rule(tmp_path: Path) -> None:
    # `reward(wait, 1; push, 2)` is a pool of two reward atoms; it was not tagged
    # with its location, so an error about it had none
    kb = _kb(tmp_path, 'reward(wait, "x"; push, 2).\n')
    e = _single(kb)
    assert e.first_line() == (
        f"{_where(kb, BASE_LINES + 1, '1-28')}: error: cannot read reward `\"x\"` as a number"
    )


# -- F1: holds/1 of an unknown special state, holds/N of another arity ---------

@pytest.mark.parametrize(
    ("rule", "columns", "message", "hint"),
    [
        # `holds(edn)` starts at column 20 of `reward(wait, 1) :- holds(edn).`
        ("reward(wait, 1) :- holds(edn).", "20-30", "unknown special state `edn`",
         "Did you mean `end`?"),
        ("observes(wait, none) :- holds(edn).", "25-35", "unknown special state `edn`",
         "Did you mean `end`?"),
        ("reward(wait, 1) :- not holds(zzz).", "24-34", "unknown special state `zzz`",
         "special states: end"),
        ("reward(wait, 1) :- holds(a).", "20-28", "unknown special state `a`",
         "`a` is a factor: test its value with `holds(a, V)`"),
        ("reward(wait, 1) :- holds(a, 1, 2).", "20-34", "`holds/3` is not a state atom",
         "test a factor with `holds(F, V)` or a special state with `holds(S)`"),
    ],
    ids=["reward", "observes", "negated", "factor", "arity-3"],
)
def test_a_state_test_that_is_never_true_is_an_error(
    tmp_path: Path, rule: str, columns: str, message: str, hint: str
) -> None:
    # before: each literal was simply false in every state and the KB compiled
    kb = _kb(tmp_path, rule + "\n")
    e = _single(kb)
    assert e.first_line() == f"{_where(kb, BASE_LINES + 1, columns)}: error: {message}"
    assert e.hint == hint


def test_holds_of_a_declared_special_state_is_fine(tmp_path: Path) -> None:
    kb = _kb(tmp_path, "reward(wait, 1) :- not holds(end), holds(a, 1).\n")
    assert check_kb(kb) == []


# -- F2: a reserved name with another arity ------------------------------------

@pytest.mark.parametrize(
    ("rule", "wrong", "meant", "written"),
    [
        ("pr(wait, a, 2) :- holds(a, 1).", "pr/3", "pr/4", "pr(A, F, V, P)"),
        ("reward(wait, b, 5) :- holds(a, 1).", "reward/3", "reward/2", "reward(A, R)"),
        ('pr_obs(wait, "0.3") :- holds(a, 1).', "pr_obs/2", "pr_obs/3", "pr_obs(A, O, P)"),
        # initial/1, /2 and /3 are reserved; /3 is the nearest arity to 4
        ('initial(a, 1, 2, "0.3").', "initial/4", "initial/3", "initial(F, V, P)"),
    ],
    ids=["pr", "reward", "pr_obs", "initial"],
)
def test_a_reserved_name_with_another_arity_is_reported(
    tmp_path: Path, rule: str, wrong: str, meant: str, written: str
) -> None:
    # before: the rule was ignored silently (only same-arity misspellings were suggested)
    kb = _kb(tmp_path, rule + "\n")
    e = _single(kb)
    # the whole rule is the span: columns 1 to its length + 1
    assert e.first_line() == (
        f"{_where(kb, BASE_LINES + 1, f'1-{len(rule) + 1}')}: error: "
        f"`{wrong}` is not in the model vocabulary and no rule uses it"
    )
    # the written form is SIGNATURES' (docs/kb-language.md's tables)
    assert e.hint == f"Did you mean `{meant}`? It is written `{written}`."


def test_a_reserved_name_with_another_arity_used_as_a_helper_is_fine(tmp_path: Path) -> None:
    kb = _kb(tmp_path, "reward(wait, a, 5) :- holds(a, 1).\n"
             "reward(A, R) :- reward(A, a, R).\n")
    assert check_kb(kb) == []


# -- F7: errors the compiler can locate -----------------------------------------

def test_an_observable_factor_that_no_observation_reveals_is_located(tmp_path: Path) -> None:
    # before: "an observable factor is not revealed by the observation" with no location
    # (engine.model has no KB; the compiler now records where observable/1 is declared)
    kb = _kb(tmp_path, "observable(b).\n")
    e = _single(kb)
    assert e.first_line() == (
        f"{_where(kb, BASE_LINES + 1, '1-15')}: error: "
        "an observable factor is not revealed by the observation"
    )
    # `hi` is observed under every action (push first in term order) in every assignment;
    # the first two assignments in row-major order are a=1,b=x and a=1,b=y
    assert e.details == (
        "observable `b`: action `push`, observation `hi` occurs in states "
        "`a=1, b=x` and `a=1, b=y`",
    )
    # both observes/2 rules of BASE line 6 are noted
    assert [n.span.line for n in e.notes] == [6, 6]


def test_two_illegal_rewards_are_named(tmp_path: Path) -> None:
    # before: "... no single `illegal_reward/1`" with no location
    rule = "legal(wait) :- holds(a, 1). illegal_reward(-3). illegal_reward(-4).\n"
    kb = _kb(tmp_path, rule)
    e = _single(kb)
    line = BASE_LINES + 1
    # columns (clingo's end column is one past the last character): `legal(...).` is
    # 27 characters, 1-28; the two 19-character facts start at 29 and 49
    assert e.first_line() == (
        f"{_where(kb, line, '29-48')}: error: "
        "actions have preconditions (`legal/1`) but no single `illegal_reward/1`"
    )
    assert e.details == ("several: `illegal_reward(-3)`, `illegal_reward(-4)`",)
    assert [(n.message, str(n.span)) for n in e.notes] == [
        ("another illegal_reward", _where(kb, line, "49-68")),
        ("precondition", _where(kb, line, "1-28")),
    ]


def test_a_precondition_without_illegal_reward_is_located_at_the_legal_rule(
    tmp_path: Path,
) -> None:
    kb = _kb(tmp_path, "legal(wait) :- holds(a, 1).\n")
    e = _single(kb)
    assert e.first_line() == (
        f"{_where(kb, BASE_LINES + 1, '1-28')}: error: "
        "actions have preconditions (`legal/1`) but no single `illegal_reward/1`"
    )
    assert e.details == ("no `illegal_reward/1` is given",)


# -- F3: factor_order / value_order ---------------------------------------------

def test_an_order_that_is_not_an_integer_is_an_error(
    tmp_path: Path,
) -> None:
    # before: both were ignored silently; so was `value_order(a, 3, 1)` (no value 3)
    # until 2026-12-25 (kb/dialog now orders its twin's `unknown` under the
    # condition that adds it)
    kb = _kb(tmp_path, 'factor_order(a, "2").\nvalue_order(a, 3, 1).\nvalue_order(b, y, x).\n')
    firsts = [p.first_line() for p in sorted(check_kb(kb), key=lambda p: p.span.line)]
    line = BASE_LINES + 1
    # each rule's span runs from column 1 to one past its last character
    assert firsts == [
        f"{_where(kb, line, '1-22')}: error: the order `\"2\"` is not an integer",
        f"{_where(kb, line + 1, '1-22')}: error: unknown value `3` of factor `a`",
        f"{_where(kb, line + 2, '1-22')}: error: the order `x` is not an integer",
    ]


def test_a_misspelt_value_order_is_named_with_a_suggestion(tmp_path: Path) -> None:
    # (before 2026-12-25 the order of a value the factor lacks was ignored: a typo
    # left the values in term order without a word)
    kb = _kb(tmp_path, "value_order(b, yy, 1).\n")
    (problem,) = check_kb(kb)
    assert problem.first_line().endswith("error: unknown value `yy` of factor `b`")
    assert problem.details == ("in `value_order(b,yy,1)`",)
    assert "Did you mean `y`?" in str(problem.hint)


@pytest.mark.parametrize(("n", "expected"), [(-1, ["z", "a", "b", "y"]), (5, ["a", "b", "z", "y"])])
def test_ordered_factors_come_before_unordered_ones(
    tmp_path: Path, n: int, expected: list[str]
) -> None:
    # docs/kb-language.md: the factors with a factor_order first, by N (a, b: 1,
    # tied, by name), then the others by name; `y` has none, so it is last whatever
    # z's N is (not "default 0")
    kb = _kb(tmp_path, f"factor(y). value(y, 0). factor(z). value(z, 0). factor_order(z, {n}).\n"
             "factor_order(a, 1). factor_order(b, 1).\n")
    assert [f.name for f in compile_kb(kb).states.factors] == expected


# -- F9: the name of `kbsdm compile .` ----------------------------------------

def test_a_kb_given_as_dot_is_named_after_its_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    kb = _kb(tmp_path, "")
    monkeypatch.chdir(kb)
    assert compile_kb(".").name == "kb"  # _kb's folder; it was '' (Path('.').name)


def test_a_kb_reached_through_a_link_is_named_as_given(tmp_path: Path) -> None:
    # (review 16k, #4: resolving the path named it after the link's target)
    kb = _kb(tmp_path, "")
    (tmp_path / "mine").symlink_to(kb)
    assert compile_kb(tmp_path / "mine").name == "mine"


# -- F10: pr_obs outside the range names the observation ------------------------

def test_a_probability_outside_the_range_names_the_observation(tmp_path: Path) -> None:
    kb = _kb(tmp_path, 'pr_obs(wait, none, "1/2") :- holds(a, 1).\n')
    e = _single(kb)
    assert "a rule gives a probability outside the range" in e.first_line()
    # `none` is observed only in the terminal state (BASE line 6); the first state
    # with a=1 in row-major order is a=1, b=x
    assert e.details == (
        "action `wait`, next state `a=1, b=x`: observation `none` is not in the range there",
    )


# -- F11: goto and pr in one state ------------------------------------------------

@pytest.mark.parametrize("move", ["goto(wait, end)", "terminates(wait)"])
def test_a_move_to_a_special_state_and_a_change_in_one_state_clash(
    tmp_path: Path, move: str
) -> None:
    # before: the goto won silently
    head = f"{move} :- holds(a, 1)."
    kb = _kb(tmp_path, f"{head} pr(wait, a, 2, 1) :- holds(a, 1).\n")
    e = _single(kb)
    line = BASE_LINES + 1
    assert e.first_line() == (
        f"{_where(kb, line, f'1-{len(head) + 1}')}: error: "
        "an action goes to a special state and changes a factor at once"
    )
    assert e.details == ("action `wait`, state `a=1, b=x`: it goes to `end` and changes `a`",)
    assert [n.span.column for n in e.notes] == [len(head) + 2]  # the pr/4 rule after a space


def test_a_move_and_a_change_in_different_states_are_fine(tmp_path: Path) -> None:
    kb = _kb(tmp_path, "goto(wait, end) :- holds(a, 1). pr(wait, a, 1, 1) :- holds(a, 2).\n")
    assert check_kb(kb) == []
