"""The .pomdpx writer with factor values that are not XML tokens (QA16 F8).

A compiled factor with integer values (``value(pos, (1;2))``) used to push the
writer to the joint form, where ``fullyObs`` is lost; the factored form now
writes such values under token names (``s1``) and the ``#kbsdm`` header
restores the labels, so the read-back model is identical.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sp

from engine.compile import compile_kb
from engine.formats import load_model, save_model
from engine.formats._common import model_differences
from engine.formats.pomdpx import format_pomdpx, parse_pomdpx
from engine.spaces import Factor, Space

# A MOMDP: light is observable and its values are names; pos has integer values.
KB = """\
factor(pos). value(pos, (1;2)).
factor(light). value(light, (on;off)). observable(light).
action(move; toggle).
observation(o(L, N)) :- value(light, L), N = (near; far).
pr(move, pos, 2, "0.7") :- holds(pos, 1).
pr(move, pos, 1, "0.3") :- holds(pos, 2).
pr(toggle, light, off, 1) :- holds(light, on).
pr(toggle, light, on, 1) :- holds(light, off).
observes(A, o(L, N)) :- action(A), holds(light, L), N = (near; far).
pr_obs(A, o(L, near), "0.8") :- action(A), holds(light, L), holds(pos, 1).
reward(move, -1).
reward(toggle, 2) :- holds(pos, 2).
discount("0.9").
"""


def _dense(m: object) -> np.ndarray:
    return m.toarray() if sp.issparse(m) else np.asarray(m)


def _identical(a, b) -> None:
    assert model_differences(a, b) == []
    for x, y in zip((*a.T, *a.Z), (*b.T, *b.Z), strict=True):
        assert np.array_equal(_dense(x), _dense(y))
    assert np.array_equal(a.R, b.R) and np.array_equal(a.initial, b.initial)
    for key in ("states", "actions", "observations"):
        assert getattr(a, key).labels == getattr(b, key).labels


def test_a_momdp_with_integer_factor_values_is_written_factored(tmp_path: Path) -> None:
    kb = tmp_path / "kb"
    kb.mkdir()
    (kb / "model.lp").write_text(KB)
    model = compile_kb(kb)
    assert model.states.factor("pos").values == ("1", "2")  # clingo's term order
    out = tmp_path / "k.pomdpx"
    save_model(model, out)
    text = out.read_text()
    # before: one joint `state` variable with fullyObs="false"
    assert "factored form" in text
    assert 'vnamePrev="light_0" vnameCurr="light_1" fullyObs="true"' in text
    assert "<ValueEnum>s1 s2</ValueEnum>" in text  # legal_names: `1` -> `s1`
    back = load_model(out)
    _identical(back, model)
    assert back.observable == ("light",)


def test_integer_values_of_an_observable_factor_keep_the_reader_augmented_form() -> None:
    # the reader's MOMDP observation is (copy of pos) x (sound); relabel pos 0, 1
    door = Path(__file__).with_name("test_formats_pomdpx.py").read_text()
    start = door.index('DOOR = """') + len('DOOR = """')
    text = door[start:door.index('"""', start)]
    text = text.replace('<Entry><Instance>move shut s1 open</Instance><ProbTable>0.5</ProbTable></Entry>\n', "")
    text = text.replace('<Entry><Instance>move shut 1 shut</Instance><ProbTable>0.5</ProbTable></Entry>\n', "")
    m = parse_pomdpx(text)
    assert m.observable == ("pos",) and m.observations.factors[0].name == "pos"
    pos = Factor("pos", ("0", "1"))
    states = Space(tuple(pos if f.name == "pos" else f for f in m.states.factors),
                   m.states.table, m.states.specials)
    obs = Space(tuple(pos if f.name == "pos" else f for f in m.observations.factors),
                m.observations.table, m.observations.specials)
    relabelled = m.replace(states=states, observations=obs)
    written = format_pomdpx(relabelled, factored=True)  # raised: not exact / joint only
    assert 'vnamePrev="pos_0" vnameCurr="pos_1" fullyObs="true"' in written
    assert '"augment"' not in written  # the ObsVar is only `sound`
    _identical(parse_pomdpx(written), relabelled)
