"""APPL .pomdpx reader and writer: table forms, MOMDPs, fallback, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine.errors import ModelError, UnknownName
from engine.formats import load_model, save_model
from engine.formats._common import model_differences
from engine.formats.cassandra import read_pomdp
from engine.formats.pomdpx import format_pomdpx, parse_pomdpx, read_pomdpx
from engine.model import explicit_pomdp
from engine.spaces import Factor, Space

MODELS = Path(__file__).resolve().parents[2] / "../shared/models"
needs_models = pytest.mark.skipif(not MODELS.is_dir(), reason="../shared/models is absent")

# Two state variables (pos fully observable, by NumValues; door by
# ValueEnum), an intra-slice parent (door_1 depends on pos_1), `-`, `*`,
# identity, uniform, two reward variables that are summed.
DOOR = """<?xml version="1.0"?>
<pomdpx version="1.0">
<Discount>0.9</Discount>
<Variable>
<StateVar vnamePrev="pos_0" vnameCurr="pos_1" fullyObs="true"><NumValues>2</NumValues></StateVar>
<StateVar vnamePrev="door_0" vnameCurr="door_1"><ValueEnum>shut open</ValueEnum></StateVar>
<ObsVar vname="sound"><ValueEnum>quiet loud</ValueEnum></ObsVar>
<ActionVar vname="act"><ValueEnum>stay move</ValueEnum></ActionVar>
<RewardVar vname="cost"/>
<RewardVar vname="bonus"/>
</Variable>
<InitialStateBelief>
<CondProb><Var>pos_0</Var><Parent>null</Parent><Parameter>
<Entry><Instance>s0</Instance><ProbTable>1</ProbTable></Entry></Parameter></CondProb>
<CondProb><Var>door_0</Var><Parent>null</Parent><Parameter type="TBL">
<Entry><Instance>-</Instance><ProbTable>uniform</ProbTable></Entry></Parameter></CondProb>
</InitialStateBelief>
<StateTransitionFunction>
<CondProb><Var>pos_1</Var><Parent>act pos_0</Parent><Parameter>
<Entry><Instance>stay - -</Instance><ProbTable>identity</ProbTable></Entry>
<Entry><Instance>move * -</Instance><ProbTable>0.2 0.8</ProbTable></Entry>
</Parameter></CondProb>
<CondProb><Var>door_1</Var><Parent>act door_0 pos_1</Parent><Parameter>
<Entry><Instance>* - * -</Instance><ProbTable>identity</ProbTable></Entry>
<Entry><Instance>move shut s1 open</Instance><ProbTable>0.5</ProbTable></Entry>
<Entry><Instance>move shut 1 shut</Instance><ProbTable>0.5</ProbTable></Entry>
</Parameter></CondProb>
</StateTransitionFunction>
<ObsFunction>
<CondProb><Var>sound</Var><Parent>door_1</Parent><Parameter>
<Entry><Instance>- -</Instance><ProbTable>0.9 0.1 0.3 0.7</ProbTable></Entry>
</Parameter></CondProb>
</ObsFunction>
<RewardFunction>
<Func><Var>cost</Var><Parent>act</Parent><Parameter>
<Entry><Instance>move</Instance><ValueTable>-1</ValueTable></Entry></Parameter></Func>
<Func><Var>bonus</Var><Parent>pos_0 door_0</Parent><Parameter>
<Entry><Instance>s1 -</Instance><ValueTable>0 10</ValueTable></Entry></Parameter></Func>
</RewardFunction>
</pomdpx>
"""


def test_door_model_tensors_by_hand() -> None:
    m = parse_pomdpx(DOOR)
    # states, product order: (s0,shut) (s0,open) (s1,shut) (s1,open)
    assert m.states.factor_names == ("pos", "door")
    assert m.states.factor("pos").values == ("s0", "s1")  # NumValues names
    assert m.observable == ("pos",)
    assert m.observations.factor_names == ("pos", "sound")
    T = m.dense_T()
    np.testing.assert_array_equal(T[0], np.eye(4))
    # move: pos' is s0 w.p. 0.2; a shut door opens w.p. 0.5 when pos' = s1
    row_shut = [0.2, 0.0, 0.8 * 0.5, 0.8 * 0.5]
    row_open = [0.0, 0.2, 0.0, 0.8]
    np.testing.assert_allclose(T[1], [row_shut, row_open, row_shut, row_open])
    # Z: the observation is (pos', sound), sound depends on door'
    Z = np.array([[0.9, 0.1, 0, 0], [0.3, 0.7, 0, 0], [0, 0, 0.9, 0.1], [0, 0, 0.3, 0.7]])
    np.testing.assert_allclose(m.dense_Z()[0], Z)
    np.testing.assert_allclose(m.dense_Z()[1], Z)
    # R = cost(act) + bonus(pos, door)
    np.testing.assert_array_equal(m.R, [[0, 0, 0, 10], [-1, -1, -1, 9]])
    np.testing.assert_array_equal(m.initial, [0.5, 0.5, 0, 0])


def test_correlated_transition_falls_back_to_the_joint_form_exactly() -> None:
    m = parse_pomdpx(DOOR)
    text = format_pomdpx(m)
    assert "joint form" in text  # door' depends on pos': not a product of per-factor tables
    back = parse_pomdpx(text)
    assert model_differences(back, m) == []
    assert back.observable == ("pos",) and back.states.factor_names == ("pos", "door")


def test_factored_momdp_is_written_factored_and_reads_back_exactly() -> None:
    door = DOOR.replace('<Entry><Instance>move shut s1 open</Instance><ProbTable>0.5</ProbTable></Entry>\n', "")
    door = door.replace('<Entry><Instance>move shut 1 shut</Instance><ProbTable>0.5</ProbTable></Entry>\n', "")
    m = parse_pomdpx(door)
    text = format_pomdpx(m, factored=True)
    assert "factored form" in text
    assert 'vnamePrev="pos_0" vnameCurr="pos_1" fullyObs="true"' in text
    assert 'vnamePrev="door_0" vnameCurr="door_1" fullyObs="false"' in text
    assert model_differences(parse_pomdpx(text), m) == []


def test_pruned_space_with_term_round_trips_through_the_joint_form(tmp_path: Path) -> None:
    states = Space.from_assignments(
        [Factor("item", ("coffee", "tea")), Factor("person", ("alice", "bob"))],
        [{"item": "coffee", "person": "alice"}, {"item": "tea", "person": "bob"}],
        specials=("term",),
    )
    rng = np.random.default_rng(7)
    T = rng.dirichlet(np.ones(3), size=(2, 3))
    T[:, 2] = [0.0, 0.0, 1.0]
    R = rng.normal(size=(2, 3))
    R[:, 2] = 0.0
    m = explicit_pomdp(
        states=states, actions=["ask", "deliver"], observations=["yes", "no"],
        transition=T, observation=rng.dirichlet(np.ones(2), size=(2, 3)), reward=R,
        discount=0.95, terminal=["term"], name="pruned",
    )
    with pytest.raises(ModelError, match="full product state space"):
        format_pomdpx(m, factored=True)
    save_model(m, tmp_path / "m.pomdpx")
    assert model_differences(load_model(tmp_path / "m.pomdpx"), m) == []


@needs_models
def test_tiger_pomdpx_equals_tiger_pomdp() -> None:
    a = read_pomdpx(MODELS / "Tiger.pomdpx")
    b = read_pomdp(MODELS / "Tiger.pomdp")
    assert a.states.labels == b.states.labels
    for x, y in ((a.dense_T(), b.dense_T()), (a.dense_Z(), b.dense_Z()), (a.R, b.R), (a.initial, b.initial)):
        np.testing.assert_array_equal(x, y)


@needs_models
@pytest.mark.parametrize("name", ["Hallway", "Hallway2"])
def test_hallway_pomdpx_equals_the_pomdp_file(name: str) -> None:
    # NumValues files: the same tensors as the Cassandra copy.
    a = read_pomdpx(MODELS / f"{name}.pomdpx")
    b = read_pomdp(MODELS / f"{name}.pomdp")
    for x, y in ((a.dense_T(), b.dense_T()), (a.dense_Z(), b.dense_Z()), (a.R, b.R), (a.initial, b.initial)):
        np.testing.assert_array_equal(x, y)


@needs_models
def test_rocksample_7_8_pomdpx_structure() -> None:
    m = read_pomdpx(MODELS / "RockSample_7_8.pomdpx")
    assert m.states.factor_names == ("robot", *(f"rock{i}" for i in range(8)))
    assert m.n_states == 50 * 2**8
    assert m.observable == ("robot",)
    # observation = (robot position, obs_sensor): REFERENCE.md's |Z| = 2 is obs_sensor
    assert m.observations.factor("obs_sensor").values == ("ogood", "obad")
    assert m.n_observations == 50 * 2
    # the robot starts at s03 and knows it; each rock is good w.p. 1/2
    assert m.initial.max() == 1 / 256 and np.count_nonzero(m.initial) == 256
    text = format_pomdpx(m)
    assert "factored form" in text
    assert model_differences(parse_pomdpx(text), m) == []


# -- errors --------------------------------------------------------------------------


def _line_of(text: str, needle: str) -> int:
    return text[: text.index(needle)].count("\n") + 1


def test_unknown_value_names_line_and_suggests() -> None:
    bad = DOOR.replace("move shut s1 open", "move shutt s1 open")
    with pytest.raises(UnknownName) as err:
        parse_pomdpx(bad, "d.pomdpx")
    line = _line_of(bad, "move shutt")
    assert str(err.value).startswith(f"d.pomdpx:{line}: error: unknown value `shutt` of variable `door_0`")
    assert "Did you mean `shut`?" in str(err.value)


def test_distribution_not_summing_to_one() -> None:
    bad = DOOR.replace("<Instance>move shut 1 shut</Instance><ProbTable>0.5", "<Instance>move shut 1 shut</Instance><ProbTable>0.6")
    with pytest.raises(ModelError) as err:
        parse_pomdpx(bad, "d.pomdpx")
    text = str(err.value)
    line = _line_of(bad, "<CondProb><Var>door_1")
    assert text.startswith(f"d.pomdpx:{line}: error: StateTransitionFunction: the distribution of "
                           "`door_1` does not sum to 1")
    assert "action `move`, parents door_0=shut, pos_1=s1: sum = 1.1" in text


def test_structural_errors() -> None:
    with pytest.raises(ModelError, match=r"d.pomdpx:3:\d+: error: not well-formed XML"):
        parse_pomdpx("<?xml version='1.0'?>\n<pomdpx>\n<Discount>0.9</Disc>\n</pomdpx>", "d.pomdpx")
    short = DOOR.replace("<Instance>move * -</Instance>", "<Instance>move -</Instance>")
    with pytest.raises(ModelError, match=r"d.pomdpx:\d+: error: <Instance> needs 3 items \(act pos_0 pos_1\)"):
        parse_pomdpx(short, "d.pomdpx")
    start, end = DOOR.index("<ObsFunction>"), DOOR.index("</ObsFunction>") + len("</ObsFunction>")
    with pytest.raises(ModelError, match=r"d.pomdpx:2: error: missing <ObsFunction>"):
        parse_pomdpx(DOOR[:start] + DOOR[end:], "d.pomdpx")
    wrong = DOOR.replace("<ProbTable>0.2 0.8</ProbTable>", "<ProbTable>0.2 0.3 0.5</ProbTable>")
    with pytest.raises(ModelError, match=r"needs 2 numbers \(one per value of the `-` items\), found 3"):
        parse_pomdpx(wrong, "d.pomdpx")
    neg = DOOR.replace("<ProbTable>0.2 0.8</ProbTable>", "<ProbTable>-0.2 1.2</ProbTable>")
    with pytest.raises(ModelError, match=r"probability -0.2 is outside \[0, 1\]"):
        parse_pomdpx(neg, "d.pomdpx")


def test_momdp_with_flat_observations_keeps_fully_observable_variables() -> None:
    # As engine.compile builds MOMDPs: the observation labels reveal the
    # observable factor, but the observation space is one flat factor.
    states = Space.product([Factor("arm", ("up", "down")), Factor("color", ("red", "blue"))])
    obs = ["up-red", "up-blue", "down-red", "down-blue"]
    S = len(states)
    Z = np.zeros((1, S, 4))
    for s in range(S):
        arm, color = states.table[s]
        Z[0, s, 2 * arm + color], Z[0, s, 2 * arm + 1 - color] = 0.8, 0.2
    T = np.zeros((1, S, S))
    for s in range(S):  # the arm flips, the color stays
        arm, color = states.table[s]
        T[0, s, 2 * (1 - arm) + color] = 1.0
    m = explicit_pomdp(states=states, actions=["flip"], observations=obs, transition=T, observation=Z,
                       reward=np.zeros((1, S)), discount=0.9, observable=["arm"],
                       initial=[0.5, 0.5, 0.0, 0.0])
    text = format_pomdpx(m, factored=True)
    assert 'vnamePrev="arm_0" vnameCurr="arm_1" fullyObs="true"' in text
    assert '"augment":false' in text
    back = parse_pomdpx(text)
    assert model_differences(back, m) == []


@pytest.mark.parametrize(("old", "new", "tag"), [
    ("<ProbTable>0.2 0.8</ProbTable>", "<ProbTable>nan 0.8</ProbTable>", "ProbTable"),
    ("<ProbTable>0.5</ProbTable></Entry>\n<Entry><Instance>move shut 1 shut",
     "<ProbTable>nan</ProbTable></Entry>\n<Entry><Instance>move shut 1 shut", "ProbTable"),  # one-cell fast path
    ("<ValueTable>-1</ValueTable>", "<ValueTable>-inf</ValueTable>", "ValueTable"),
    ("<ValueTable>0 10</ValueTable>", "<ValueTable>0 nan</ValueTable>", "ValueTable"),
])
def test_non_finite_numbers_are_rejected_at_their_line(old: str, new: str, tag: str) -> None:
    assert old in DOOR
    bad = DOOR.replace(old, new, 1)
    with pytest.raises(ModelError) as err:
        parse_pomdpx(bad, "d.pomdpx")
    line = _line_of(bad, new.split("\n")[0])
    assert str(err.value).startswith(f"d.pomdpx:{line}: error: expected a finite number in <{tag}>")


def test_discount_and_fully_obs_flag_are_checked_at_their_line() -> None:
    bad = DOOR.replace("<Discount>0.9</Discount>", "<Discount>1.5</Discount>")
    with pytest.raises(ModelError, match=r"d.pomdpx:3: error: discount must lie in \(0, 1\], actual 1.5"):
        parse_pomdpx(bad, "d.pomdpx")
    bad = DOOR.replace('fullyObs="true"', 'fullyObs="maybe"')
    line = _line_of(bad, 'fullyObs="maybe"')
    with pytest.raises(ModelError, match=rf'd.pomdpx:{line}: error: fullyObs must be "true" or "false", found "maybe"'):
        parse_pomdpx(bad, "d.pomdpx")


def test_a_bad_number_of_a_table_over_several_lines_is_blamed_at_its_line() -> None:
    # (before: the line of <ProbTable>, two lines above the bad word)
    text = DOOR.replace("<ProbTable>0.2 0.8</ProbTable>", "<ProbTable>0.2\n\n0.8x</ProbTable>")
    start = DOOR.splitlines().index(
        "<Entry><Instance>move * -</Instance><ProbTable>0.2 0.8</ProbTable></Entry>") + 1
    with pytest.raises(ModelError, match="expected a number in <ProbTable>, found `0.8x`") as err:
        parse_pomdpx(text)
    assert err.value.span is not None and err.value.span.line == start + 2


# -- counts and value names -----------------------------------------------------------


@pytest.mark.parametrize(("old", "new", "message"), [
    ("<NumValues>2</NumValues>", "<NumValues>+2</NumValues>",
     r"<NumValues> must be a whole number written in digits, found `\+2`"),
    ("<NumValues>2</NumValues>", "<NumValues>1_0</NumValues>",
     r"<NumValues> must be a whole number written in digits, found `1_0`"),
    ("<NumValues>2</NumValues>", "<NumValues>2.0</NumValues>", r"found `2.0`"),
    ("<NumValues>2</NumValues>", "<NumValues>\u0662</NumValues>", r"found `\\u0662`"),
    ("<ValueEnum>shut open</ValueEnum>", "<ValueEnum>shut 1</ValueEnum>",
     r"<ValueEnum> value `1` does not start with a letter"),
    ("<ValueEnum>quiet loud</ValueEnum>", "<ValueEnum>quiet *</ValueEnum>",
     r"<ValueEnum> value `\*` does not start with a letter"),
    ("<ValueEnum>stay move</ValueEnum>", "<ValueEnum>stay -move</ValueEnum>",
     r"<ValueEnum> value `-move` does not start with a letter"),
])
def test_a_count_or_value_name_that_is_neither_is_refused_at_its_element(
        old: str, new: str, message: str) -> None:
    # (before: int() took `+2`, `1_0` (10) and other scripts' digits, and a value
    # named `1` read as the index of another value)
    bad = DOOR.replace(old, new, 1)
    assert bad != DOOR
    with pytest.raises(ModelError, match=message) as err:
        parse_pomdpx(bad, "d.pomdpx")
    assert err.value.span is not None and err.value.span.line == _line_of(bad, new)


def test_a_bad_terminal_entry_of_the_header_is_blamed_on_the_header_line(tmp_path) -> None:
    from tiger_model import tiger

    m = tiger()
    text = format_pomdpx(m)
    assert '#kbsdm {"kbsdm":1,' in text
    bad = text.replace('#kbsdm {"kbsdm":1,', '#kbsdm {"kbsdm":1,"terminal":[0],', 1)
    with pytest.raises(ModelError, match="terminal state `tiger-left`") as err:
        parse_pomdpx(bad, "h.pomdpx")
    assert err.value.span is not None and err.value.span.line == _line_of(bad, "#kbsdm ")


def test_shorthands_pomdpsol_refuses_are_read_with_a_warning() -> None:
    """Interop QA 23: a one-number <ProbTable> for several `-` values and a file
    without <RewardFunction> were read silently; APPL's pomdpsol refuses both."""
    import re

    from tiger_model import tiger

    from engine.errors import EngineWarning
    from engine.formats.pomdpx import format_pomdpx, parse_pomdpx

    text = format_pomdpx(tiger())
    short = text.replace("<Instance>open-left * -</Instance><ProbTable>0.5 0.5</ProbTable>",
                         "<Instance>open-left * -</Instance><ProbTable>0.5</ProbTable>", 1)
    assert short != text
    line = short[: short.index("<ProbTable>0.5</ProbTable>")].count("\n") + 1
    with pytest.warns(EngineWarning, match=rf"s.pomdpx:{line}: one number in <ProbTable> "
                                           r"for the 2 values"):
        m = parse_pomdpx(short, "s.pomdpx")
    assert np.array_equal(m.dense_T(), tiger().dense_T())  # read as 0.5 for each
    bare = re.sub(r"<RewardFunction>.*</RewardFunction>", "", text, flags=re.S)
    with pytest.warns(EngineWarning, match=r"no <RewardFunction>: every reward is 0"):
        assert not parse_pomdpx(bare, "r.pomdpx").R.any()
