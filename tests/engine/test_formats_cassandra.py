"""Cassandra .pomdp reader and writer: forms of the format, errors, round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine.errors import ModelError, UnknownName
from engine.formats import load_model, save_model
from engine.formats._common import model_differences
from engine.formats.cassandra import format_pomdp, parse_pomdp, read_pomdp, write_pomdp
from engine.model import explicit_pomdp
from engine.spaces import Factor, Space

MODELS = Path(__file__).resolve().parents[2] / "../shared/models"
needs_models = pytest.mark.skipif(not MODELS.is_dir(), reason="../shared/models is absent")

TIGER = """\
discount: 0.95
values: reward
states: tiger-left tiger-right
actions: listen open-left open-right
observations: obs-left obs-right
T:listen
identity
T:open-left
uniform
T:open-right
uniform
O:listen
0.85 0.15
0.15 0.85
O:open-left
uniform
O:open-right
uniform
R:listen : * : * : * -1
R:open-left : tiger-left : * : * -100
R:open-left : tiger-right : * : * 10
R:open-right : tiger-left : * : * 10
R:open-right : tiger-right : * : * -100
"""

# Tiger reference tensors, written out by hand from Tiger.pomdp (Kaelbling,
# Littman & Cassandra 1998): listening keeps the state and hears the tiger's
# side with probability 0.85; opening a door resets the problem uniformly.
TIGER_T = np.array([
    [[1.0, 0.0], [0.0, 1.0]],
    [[0.5, 0.5], [0.5, 0.5]],
    [[0.5, 0.5], [0.5, 0.5]],
])
TIGER_Z = np.array([
    [[0.85, 0.15], [0.15, 0.85]],
    [[0.5, 0.5], [0.5, 0.5]],
    [[0.5, 0.5], [0.5, 0.5]],
])
TIGER_R = np.array([[-1.0, -1.0], [-100.0, 10.0], [10.0, -100.0]])


def test_tiger_text_gives_the_reference_tensors() -> None:
    m = parse_pomdp(TIGER)
    assert m.states.labels == ("tiger-left", "tiger-right")
    assert m.actions.labels == ("listen", "open-left", "open-right")
    assert m.observations.labels == ("obs-left", "obs-right")
    np.testing.assert_array_equal(m.dense_T(), TIGER_T)
    np.testing.assert_array_equal(m.dense_Z(), TIGER_Z)
    np.testing.assert_array_equal(m.R, TIGER_R)
    np.testing.assert_array_equal(m.initial, [0.5, 0.5])  # no start: -> uniform
    assert m.discount == 0.95
    assert not m.terminal.any()


@needs_models
def test_tiger_file_is_the_reference() -> None:
    m = read_pomdp(MODELS / "Tiger.pomdp")
    np.testing.assert_array_equal(m.dense_T(), TIGER_T)
    np.testing.assert_array_equal(m.dense_Z(), TIGER_Z)
    np.testing.assert_array_equal(m.R, TIGER_R)
    assert m.name == "Tiger"


def test_entry_row_and_matrix_forms_agree() -> None:
    pre = "discount: 0.9\nstates: 2\nactions: a b\nobservations: x y\n"
    entries = pre + (
        "T: a : 0 : 0 0.3\nT: a : 0 : 1 0.7\nT: a : 1 : 1 1\nT: b : * : 0 1.0\n"
        "O: * : 0 : x 1\nO: * : 1 : y 0.6\nO: * : 1 : x 0.4\n"
        "R: a : 0 : * : * 2\n"
    )
    rows = pre + (
        "T: a : 0 0.3 0.7\nT: a : 1\n0 1\nT: b : 0 1 0\nT: b : 1 1 0\n"
        "O: a : 0 1 0\nO: a : 1 0.4 0.6\nO: b : 0 1 0\nO: b : 1 0.4 0.6\n"
        "R: a : 0 : 0 2 2\nR: a : 0 : 1 2 2\n"
    )
    matrices = pre + (
        "T: a\n0.3 0.7\n0 1\nT: b\n1 0\n1 0\n"
        "O: *\n1 0\n0.4 0.6\n"
        "R: a : 0\n2 2\n2 2\n"
    )
    ref = parse_pomdp(entries)
    assert ref.states.labels == ("0", "1")  # numbered states are labelled "0", "1", ...
    np.testing.assert_array_equal(ref.dense_T()[0], [[0.3, 0.7], [0.0, 1.0]])
    np.testing.assert_array_equal(ref.R, [[2.0, 0.0], [0.0, 0.0]])
    for text in (rows, matrices):
        assert model_differences(parse_pomdp(text), ref) == []


def test_later_statements_override_earlier_ones() -> None:
    text = (
        "discount: 0.9\nstates: a b c\nactions: go\nobservations: o\n"
        "T: go\nidentity\nT: go : a : b 1.0\nT: go : a : a 0.0\n"
        "O: go : * : o 1\n"
    )
    m = parse_pomdp(text)
    np.testing.assert_array_equal(m.dense_T()[0], [[0, 1, 0], [0, 1, 0], [0, 0, 1]])


def test_full_wildcard_zero_clears_earlier_entries() -> None:
    # zmdp's tagAvoid starts with `T: * : * : * 0.0` and then lists entries.
    text = (
        "discount: 0.9\nstates: 2\nactions: 1\nobservations: 1\n"
        "T: 0 : 0 : 0 0.5\nT: * : * : * 0.0\nT: 0 : 0 : 1 1\nT: 0 : 1 : 1 1\nO: 0 uniform\n"
    )
    np.testing.assert_array_equal(parse_pomdp(text).dense_T()[0], [[0, 1], [0, 1]])


def test_expected_reward_over_next_states_and_observations() -> None:
    # R: a : s : s' : o -> R[a, s] = sum_{s', o} T Z r, computed by hand:
    # from s=0, T = (0.25 to 0, 0.75 to 1); in state 1 the observation is
    # `hit` w.p. 0.2: R[0] = 0.75 * 0.2 * 10 + 0.75 * 0.8 * 1 + 0.25 * 1 = 2.35.
    text = (
        "discount: 0.9\nstates: 2\nactions: a\nobservations: miss hit\n"
        "T: a : 0 0.25 0.75\nT: a : 1 0 1\n"
        "O: a : 0 1 0\nO: a : 1 0.8 0.2\n"
        "R: a : * : * : * 1\nR: a : * : 1 : hit 10\n"
    )
    m = parse_pomdp(text)
    np.testing.assert_allclose(m.R[0], [0.75 * 0.2 * 10 + 0.75 * 0.8 + 0.25, 0.2 * 10 + 0.8])


def test_costs_are_negated() -> None:
    text = "discount: 0.9\nvalues: cost\nstates: 1\nactions: 1\nobservations: 1\n" \
           "T: 0 identity\nO: 0 uniform\nR: 0 : 0 : * : * 3\n"
    assert parse_pomdp(text).R[0, 0] == -3.0


@pytest.mark.parametrize(
    ("start", "expected"),
    [
        ("start: 0.2 0.3 0.5", [0.2, 0.3, 0.5]),
        ("start: uniform", [1 / 3, 1 / 3, 1 / 3]),
        ("start: b", [0.0, 1.0, 0.0]),
        ("start include: a c", [0.5, 0.0, 0.5]),
        ("start exclude: a", [0.0, 0.5, 0.5]),
        ("start: a c", [0.5, 0.0, 0.5]),  # non-standard list form (light_maze.POMDP)
        ("start:\n0.2 0.3\n0.5", [0.2, 0.3, 0.5]),
    ],
)
def test_start_forms(start: str, expected: list[float]) -> None:
    text = f"discount: 0.9\nstates: a b c\nactions: x\nobservations: o\n{start}\n" \
           "T: x identity\nO: x uniform\n"
    np.testing.assert_allclose(parse_pomdp(text).initial, expected)


def test_rows_within_read_tolerance_are_rescaled() -> None:
    text = "discount: 0.75\nstates: 3\nactions: 1\nobservations: 1\n" \
           "T: 0\n0.333333 0.333333 0.333333\n1 0 0\n1 0 0\nO: 0 uniform\n"
    m = parse_pomdp(text)
    np.testing.assert_allclose(m.dense_T()[0, 0], [1 / 3] * 3, rtol=1e-15)


def test_terminal_states_become_absorbing_with_zero_reward() -> None:
    text = (
        "discount: 0.9\nstates: a goal\nactions: x\nobservations: o\nE: goal\n"
        "T: x : * : goal 1\nO: x uniform\nR: x : * : * : * 1\n"
    )
    m = parse_pomdp(text)
    assert m.terminal.tolist() == [False, True]
    np.testing.assert_array_equal(m.dense_T()[0], [[0, 1], [0, 1]])
    np.testing.assert_array_equal(m.R[0], [1.0, 0.0])


# -- errors ----------------------------------------------------------------------

PRE = "discount: 0.9\nstates: left right\nactions: go\nobservations: o\n"


def test_unknown_state_names_the_line_and_suggests() -> None:
    with pytest.raises(UnknownName) as err:
        parse_pomdp(PRE + "T: go : lefft : left 1\n", "m.pomdp")
    text = str(err.value)
    assert text.startswith("m.pomdp:5: error: unknown state `lefft`")
    assert "Did you mean `left`?" in text


def test_row_that_does_not_sum_to_one_names_row_and_line() -> None:
    with pytest.raises(ModelError) as err:
        parse_pomdp(PRE + "T: go : left 0.5 0.4\nT: go : right 0 1\nO: go uniform\n", "m.pomdp")
    text = str(err.value)
    assert text.startswith("m.pomdp:5: error: transition probabilities do not sum to 1")
    assert "action `go`, state `left`: sum = 0.9" in text


def test_missing_transition_rows_are_reported() -> None:
    with pytest.raises(ModelError, match=r"m.pomdp:\d+: error: no transition probabilities for "
                                         r"action `go`, state `right`"):
        parse_pomdp(PRE + "T: go : left 0.5 0.5\nO: go uniform\n", "m.pomdp")


def test_negative_probability_is_rejected_at_its_line() -> None:
    with pytest.raises(ModelError, match=r"m.pomdp:5: error: probability -0.5 is outside \[0, 1\]"):
        parse_pomdp(PRE + "T: go : left : left -0.5\n", "m.pomdp")


def test_wrong_row_length_and_missing_sections() -> None:
    with pytest.raises(ModelError, match=r"m.pomdp:5: error: a `T:` row needs 2 probabilities, found 3"):
        parse_pomdp(PRE + "T: go : left 0.5 0.25 0.25\n", "m.pomdp")
    with pytest.raises(ModelError, match=r"m.pomdp:1: error: missing `discount:` section"):
        parse_pomdp("states: 1\nactions: 1\nobservations: 1\nT: 0 identity\nO: 0 uniform\n", "m.pomdp")
    with pytest.raises(ModelError, match=r"m.pomdp:1: error: missing `actions:` before this statement"):
        parse_pomdp("T: 0 identity\n", "m.pomdp")
    with pytest.raises(ModelError, match=r"m.pomdp:2: error: expected a statement"):
        parse_pomdp("# comment\nbogus line\n", "m.pomdp")
    with pytest.raises(ModelError, match=r"m.pomdp:1: error: expected a number in discount, found `bogus`"):
        parse_pomdp("discount: 0.9\nbogus line\n", "m.pomdp")


def test_start_that_is_not_a_distribution() -> None:
    with pytest.raises(ModelError, match=r"m.pomdp:5: error: the start distribution does not sum to 1"):
        parse_pomdp(PRE + "start: 0.5 0.2\nT: go identity\nO: go uniform\n", "m.pomdp")
    # a list of numbers that is not |S| long is ambiguous (indices or probabilities?)
    with pytest.raises(ModelError) as err:
        parse_pomdp(PRE + "start: 1\nT: go identity\nO: go uniform\n", "m.pomdp")
    assert str(err.value).startswith("m.pomdp:5: error: `start:` lists 1 number(s) for 2 states")
    assert "start include: 1" in str(err.value)


# -- writer ----------------------------------------------------------------------


def _factored_model():
    states = Space.from_assignments(
        [Factor("item", ("coffee", "tea")), Factor("person", ("alice", "bob"))],
        [{"item": "coffee", "person": "alice"}, {"item": "tea", "person": "alice"},
         {"item": "tea", "person": "bob"}],
        specials=("term",),
    )
    S = len(states)
    rng = np.random.default_rng(3)
    T = rng.dirichlet(np.ones(S), size=(2, S))
    T[:, 3] = 0.0
    T[:, 3, 3] = 1.0
    Z = rng.dirichlet(np.ones(2), size=(2, S))
    R = rng.normal(size=(2, S)) / 3.0
    R[:, 3] = 0.0
    return explicit_pomdp(
        states=states, actions=["ask item", "deliver"], observations=["yes", "no"],
        transition=T, observation=Z, reward=R, discount=0.9, initial=[0.2, 0.3, 0.5, 0.0],
        terminal=["term"], name="factored",
    )


def test_factored_model_round_trips_exactly(tmp_path: Path) -> None:
    m = _factored_model()
    text = format_pomdp(m)
    assert "item-coffee_person-alice" in text  # legal names for factored labels
    assert "E:" not in text
    back = parse_pomdp(text)
    assert model_differences(back, m) == []
    assert back.states.factor_names == ("item", "person")
    write_pomdp(m, tmp_path / "f.pomdp", terminal_lines=True)
    assert "E: term" in (tmp_path / "f.pomdp").read_text()
    assert model_differences(load_model(tmp_path / "f.pomdp"), m) == []


def test_save_model_dispatches_on_suffix(tmp_path: Path) -> None:
    m = parse_pomdp(TIGER)
    save_model(m, tmp_path / "t.POMDP")
    assert model_differences(load_model(tmp_path / "t.POMDP"), m) == []
    with pytest.raises(ModelError, match="cannot tell the model format"):
        save_model(m, tmp_path / "t.txt")


@needs_models
def test_light_maze_start_list_matches_the_fixed_file() -> None:
    a = read_pomdp(MODELS / "light_maze.POMDP")
    b = read_pomdp(MODELS / "light_maze-fixed.POMDP")
    assert model_differences(a.replace(name="x"), b.replace(name="x")) == []
    assert a.initial[:2].tolist() == [0.5, 0.5]


@needs_models
@pytest.mark.parametrize("name", ["zmdp-hallway", "zmdp-hallway2", "zmdp-tagAvoid"])
def test_zmdp_terminal_lines(name: str) -> None:
    with_e = read_pomdp(MODELS / f"{name}.pomdp")
    without = read_pomdp(MODELS / f"{name}-noE.pomdp")
    assert with_e.terminal.any() and not without.terminal.any()
    # The -noE copies drop only the E: line: their terminal states are
    # already absorbing with zero reward, so the tensors are the same.
    same = model_differences(with_e.replace(name="x"), without.replace(name="x", terminal=with_e.terminal))
    assert same == []


def _tiger_with(old: str, new: str, statement: str) -> tuple[str, int]:
    """Tiger's text with one replacement, and the line of the statement holding it."""
    assert old in TIGER
    text = TIGER.replace(old, new, 1)
    return text, text[: text.index(statement)].count("\n") + 1


@pytest.mark.parametrize(("old", "new", "statement", "what"), [
    ("0.85 0.15", "nan 0.15", "O:listen", "a `O:` matrix"),    # an observation row
    ("0.15 0.85", "0.15 inf", "O:listen", "a `O:` matrix"),
    ("T:listen\nidentity", "T:listen\n1 0\nnan 1", "T:listen", "a `T:` matrix"),
    ("* : * -1", "* : * 1e400", "R:listen", "a reward"),           # overflows to inf
    ("tiger-right : * : * -100", "tiger-right : * : * -inf", "R:open-right : tiger-right", "a reward"),
])
def test_non_finite_numbers_are_rejected_at_their_statement(old: str, new: str, statement: str,
                                                             what: str) -> None:
    # nan compares false with every bound, so a range check alone lets it through
    # and the solver then reports nan bounds (QA report D7); on the statement's
    # line it is reported there, on a line continuing a matrix at that line
    text, line = _tiger_with(old, new, statement)
    bad = next(t for t in new.split() if t in ("nan", "inf", "1e400", "-inf"))
    at = next(i for i, x in enumerate(text.splitlines(), start=1) if bad in x.split())
    with pytest.raises(ModelError) as err:
        parse_pomdp(text, "t.pomdp")
    if at == line:
        assert str(err.value).startswith(f"t.pomdp:{line}: error: expected a finite number in {what}")
    else:
        assert str(err.value).startswith(
            f"t.pomdp:{at}: error: expected a finite number continuing the `{statement[0]}:` "
            f"statement of line {line}, found `{bad}`")


def test_non_finite_start_and_discount_are_rejected_at_their_line() -> None:
    text = TIGER.replace("observations: obs-left obs-right\n",
                         "observations: obs-left obs-right\nstart: nan 1\n")
    with pytest.raises(ModelError, match=r"t.pomdp:6: error: expected a finite number in `start:`, found `nan`"):
        parse_pomdp(text, "t.pomdp")
    for bad in ("1.5", "0", "-0.5"):
        text = "# a comment\n\n" + TIGER.replace("discount: 0.95", f"discount: {bad}")
        with pytest.raises(ModelError, match=rf"t.pomdp:3: error: discount must lie in \(0, 1\], actual {float(bad)!r}"):
            parse_pomdp(text, "t.pomdp")
    with pytest.raises(ModelError, match=r"t.pomdp:1: error: expected a finite number in discount, found `nan`"):
        parse_pomdp(TIGER.replace("discount: 0.95", "discount: nan"), "t.pomdp")


def test_a_binary_file_is_not_echoed_raw() -> None:
    # control characters in the message would reach the terminal (QA report D18)
    with pytest.raises(ModelError) as err:
        parse_pomdp("\x1b[2J\x07" + "z" * 100 + "\n", "b.pomdp")
    text = str(err.value)
    assert text.startswith("b.pomdp:1: error: expected a statement")
    assert "\x1b" not in text and "\x07" not in text
    assert "found `\\x1b[2J\\x07zzz" in text and text.rstrip().endswith("...`")


def test_a_count_past_what_a_flat_model_holds_is_refused_at_its_line() -> None:
    # (before: a list of 10**14 labels, then a MemoryError traceback)
    text = "discount: 0.95\nvalues: reward\nstates: 99999999999999\nactions: 2\nobservations: 2\n"
    with pytest.raises(ModelError, match=r"`states:` counts 99999999999999 values") as err:
        parse_pomdp(text)
    assert err.value.span is not None and err.value.span.line == 3


@pytest.mark.parametrize(("edit", "message"), [
    ('"terminal":[7],', r"terminal state 7 is not a state index \(the model has 2 states"),
    ('"terminal":[-1],', "terminal state -1 is not a state index"),
    ('"terminal":[0.5],', "`terminal` must be a list of state indices"),
    ('"terminal":"x",', "`terminal` must be a list of state indices"),
    ('"observable":5,', "`observable` must be a list of state factor names"),
    ('"observable":"tiger",', "`observable` must be a list of state factor names"),
    ('"observable":["tigr"],', "`tigr` in `observable` is not a state factor"),
    ('"observable":["tiger","tiger"],', "`observable` names `tiger` twice"),
])
def test_a_hand_edited_header_is_refused_at_its_line(edit: str, message: str) -> None:
    # (before: IndexError / ValueError / TypeError tracebacks, a silently wrapped
    # index for -1, and "unknown factor `t`" for a string)
    from tiger_model import tiger

    lines = format_pomdp(tiger()).splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("#kbsdm "))
    lines[at] = lines[at].replace('{"kbsdm":1,', '{"kbsdm":1,' + edit, 1)
    with pytest.raises(ModelError, match=message) as err:
        parse_pomdp("\n".join(lines) + "\n")
    assert err.value.span is not None and err.value.span.line == at + 1


def test_a_line_continuing_a_statement_is_blamed_itself() -> None:
    # (before: a mistyped keyword joined the previous statement's numbers, and
    # "`R: a : s : s' : o` takes one value, found 9" blamed line 2; a bad
    # number on a continuation line blamed the statement's first line)
    head = "discount: 0.95\nvalues: reward\nstates: 2\nactions: 1\nobservations: 1\n"
    body = "T: 0\n0.5 0.5\n0.5 0.5\nO: 0\nuniform\nR: 0 : * : * : * 1\n"
    parse_pomdp(head + body)  # the good file
    with pytest.raises(ModelError, match=r"continuing the `R:` statement of line 11, found `Rx:`") as err:
        parse_pomdp(head + body + "Rx: 0 : * : * : * 2\n")
    assert err.value.span.line == 12 and "keyword and a colon" in (err.value.hint or "")
    with pytest.raises(ModelError, match=r"continuing the `T:` statement of line 6, found `0.5x`") as err:
        parse_pomdp(head + body.replace("0.5 0.5\n0.5 0.5", "0.5 0.5\n0.5 0.5x"))
    assert err.value.span.line == 8


def test_an_action_without_observation_rows_is_blamed_at_its_declaration() -> None:
    # (before: the file's last line, a reward statement unrelated to it)
    text = ("discount: 0.95\nvalues: reward\nstates: 2\nactions: a b\nobservations: 1\n"
            "T: * \nidentity\nO: a\nuniform\nR: * : * : * : * 1\n")
    with pytest.raises(ModelError, match="no observation probabilities for action `b`") as err:
        parse_pomdp(text)
    assert err.value.span.line == 4


@pytest.mark.parametrize("bad", ["1.5.0", "-", "e", "nan"])
def test_a_malformed_number_on_a_continuation_line_is_blamed_there(bad: str) -> None:
    # (before: tokens made of digits, dots, signs and e's passed the line check
    # and were blamed on the statement's first line)
    head = "discount: 0.95\nvalues: reward\nstates: 2\nactions: 1\nobservations: 1\n"
    body = f"T: 0\n0.5 0.5\n0.5 {bad}\nO: 0\nuniform\nR: 0 : * : * : * 1\n"
    with pytest.raises(ModelError, match=f"continuing the `T:` statement of line 6, found `{bad}`") as err:
        parse_pomdp(head + body)
    assert err.value.span.line == 8


# -- counts and names of the declarations -------------------------------------------

_DECLS = "discount: 0.95\nvalues: reward\nstates: {s}\nactions: {a}\nobservations: 1\n" \
         "T: * identity\nO: * uniform\n"


@pytest.mark.parametrize(("states", "actions", "line", "message"), [
    ("1e3", "2", 3, r"`states:` count `1e3` is not a whole number written in digits"),
    ("2.0", "2", 3, r"`states:` count `2.0` is not a whole number written in digits"),
    ("0x2", "2", 3, r"`states:` count `0x2` is not a whole number written in digits"),
    ("-3", "2", 3, r"`states:` count `-3` is not a whole number written in digits"),
    ("+3", "2", 3, r"`states:` count `\+3` is not a whole number"),
    ("2", "2.5", 4, r"`actions:` count `2.5` is not a whole number written in digits"),
    ("a 2b", "2", 3, r"`states:` name `2b` is not a name of the format: a letter, then"),
    ("a b-c.d", "2", 3, r"`states:` name `b-c.d` is not a name of the format"),
    ("3 4", "2", 3, r"`states:` name `3` is not a name of the format"),
    ("²", "2", 3, r"`states:` name `\\xb2` is not a name of the format"),
    ("2", "go 1st", 4, r"`actions:` name `1st` is not a name of the format"),
])
def test_a_count_or_name_that_is_neither_is_refused_at_its_declaration(
        states: str, actions: str, line: int, message: str) -> None:
    # (before: `states: 1e3` was one state named `1e3`, and a later line was blamed;
    # `states: ²` raised int()'s ValueError)
    with pytest.raises(ModelError, match=message) as err:
        parse_pomdp(_DECLS.format(s=states, a=actions), "m.pomdp")
    assert err.value.span is not None and err.value.span.line == line


def test_counts_and_legal_names_still_read() -> None:
    m = parse_pomdp(_DECLS.format(s="3", a="go stay-put x_1"), "m.pomdp")
    assert m.states.labels == ("0", "1", "2")
    assert m.actions.labels == ("go", "stay-put", "x_1")


def test_a_bad_terminal_entry_of_the_header_is_blamed_on_the_header_line() -> None:
    # (before: `h4.pomdp:1: error: terminal state ... has a nonzero reward`, though the
    # header is line 2 of a file kbsdm wrote)
    from tiger_model import tiger

    lines = format_pomdp(tiger()).splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("#kbsdm "))
    assert at == 1
    lines[at] = lines[at].replace('{"kbsdm":1,', '{"kbsdm":1,"terminal":[0],', 1)
    with pytest.raises(ModelError, match=r"terminal state `tiger-left` has a nonzero reward"
                                         r"|terminal state `tiger-left` is not absorbing") as err:
        parse_pomdp("\n".join(lines) + "\n", "h4.pomdp")
    assert err.value.span is not None and err.value.span.line == 2
    assert str(err.value).startswith("h4.pomdp:2: error: terminal state")
    # (interop QA 23: no remedy was given; the tensors are complete without the header)
    assert "delete the header line" in (err.value.hint or "")


def test_a_byte_order_mark_is_skipped(tmp_path: Path) -> None:
    # (QA 20: a .pomdp saved "UTF-8 with BOM" was refused at a statement
    # `\ufeff`; the .pomdpx reader's XML parser skips the mark)
    path = tmp_path / "bom.pomdp"
    path.write_bytes(b"\xef\xbb\xbf" + TIGER.encode("utf-8"))
    assert model_differences(read_pomdp(path), parse_pomdp(TIGER, "bom.pomdp")) == []
