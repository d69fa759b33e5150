"""What the .pomdpx writer emits, checked as XML (QA s17 formats report, findings 1 and 3).

pomdpsol (the C++ SARSOP) refused or aborted on files kbsdm wrote, although
kbsdm's own reader took them back, so a round trip alone could not catch it.
These tests check the written XML against what the format says a reader needs;
the expected elements are written out here from the format documents, not
taken from the writer:

* APPL's PomdpxFileFormat-v1.0, sec. 2.2.5: the initial belief is a product of
  ``<CondProb>`` factors, and ``<Var>`` holds *one* identifier declared as a
  ``vnamePrev`` (parents: ``null`` or fully observed variables only);
  pomdpsol's FactoredPomdp.cpp also requires one belief function per state
  variable.  A correlated belief therefore has no factored form: the writer
  uses its joint form (one state variable).
* Transitions: pomdpsol asserts (SparseTable.cpp) unless ``X_0`` is among the
  parents of ``X_1``; the QA found that adding it (with ``*``) gives the same value.
"""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from engine.errors import ModelError
from engine.formats import load_model
from engine.formats._common import model_differences
from engine.formats.cassandra import parse_pomdp
from engine.formats.pomdpx import format_pomdpx, parse_pomdpx

MODELS = Path(__file__).resolve().parents[2] / "../shared/models"

# A hand-written factored model (the QA's product_init.pomdpx, trimmed): initial
# belief (0.1 0.2 0.7) x (0.3 0.7); `tgt` is redrawn uniformly by `grab`.
PRODUCT = """<?xml version="1.0" encoding="ISO-8859-1"?>
<pomdpx version="0.1" id="test">
<Discount>0.9</Discount>
<Variable>
<StateVar vnamePrev="pos_0" vnameCurr="pos_1" fullyObs="false"><ValueEnum>p0 p1 p2</ValueEnum></StateVar>
<StateVar vnamePrev="tgt_0" vnameCurr="tgt_1"><ValueEnum>t0 t1</ValueEnum></StateVar>
<ObsVar vname="sense"><ValueEnum>near far</ValueEnum></ObsVar>
<ActionVar vname="act"><ValueEnum>left grab</ValueEnum></ActionVar>
<RewardVar vname="rw"/>
</Variable>
<InitialStateBelief>
<CondProb><Var>pos_0</Var><Parent>null</Parent>
<Parameter><Entry><Instance>-</Instance><ProbTable>0.1 0.2 0.7</ProbTable></Entry></Parameter></CondProb>
<CondProb><Var>tgt_0</Var><Parent>null</Parent>
<Parameter><Entry><Instance>-</Instance><ProbTable>0.3 0.7</ProbTable></Entry></Parameter></CondProb>
</InitialStateBelief>
<StateTransitionFunction>
<CondProb><Var>pos_1</Var><Parent>act pos_0</Parent>
<Parameter><Entry><Instance>* - -</Instance><ProbTable>identity</ProbTable></Entry>
<Entry><Instance>left p1 -</Instance><ProbTable>0.9 0.1 0.0</ProbTable></Entry></Parameter></CondProb>
<CondProb><Var>tgt_1</Var><Parent>act tgt_0</Parent>
<Parameter><Entry><Instance>* - -</Instance><ProbTable>1 0 0 1</ProbTable></Entry>
<Entry><Instance>grab * -</Instance><ProbTable>0.5 0.5</ProbTable></Entry></Parameter></CondProb>
</StateTransitionFunction>
<ObsFunction>
<CondProb><Var>sense</Var><Parent>act pos_1 tgt_1</Parent>
<Parameter><Entry><Instance>* * * -</Instance><ProbTable>0.5 0.5</ProbTable></Entry>
<Entry><Instance>left p0 t0 -</Instance><ProbTable>0.9 0.1</ProbTable></Entry></Parameter></CondProb>
</ObsFunction>
<RewardFunction>
<Func><Var>rw</Var><Parent>act pos_0</Parent>
<Parameter><Entry><Instance>grab p2</Instance><ValueTable>5</ValueTable></Entry></Parameter></Func>
</RewardFunction>
</pomdpx>
"""


def _root(text: str) -> ET.Element:
    return ET.fromstring(text.encode("utf-8"))


def _belief_tables(text: str) -> list[tuple[str, str, list[float]]]:
    """(Var, Parent, numbers of its one entry) of each <CondProb> of <InitialStateBelief>."""
    out = []
    for cp in _root(text).find("InitialStateBelief"):
        entries = cp.find("Parameter").findall("Entry")
        assert len(entries) == 1 and entries[0].find("Instance").text.strip() == "-"
        numbers = [float(x) for x in entries[0].find("ProbTable").text.split()]
        out.append((cp.find("Var").text.strip(), cp.find("Parent").text.strip(), numbers))
    return out


def _state_vars(text: str) -> list[tuple[str, str]]:
    return [(v.get("vnamePrev"), v.get("vnameCurr")) for v in _root(text).find("Variable")
            if v.tag == "StateVar"]


# -- finding 1: one <Var> per state variable in <InitialStateBelief> --------------------


def test_a_product_belief_is_written_as_one_table_per_state_variable() -> None:
    model = parse_pomdpx(PRODUCT)
    text = format_pomdpx(model)
    assert _state_vars(text) == [("pos_0", "pos_1"), ("tgt_0", "tgt_1")]
    tables = _belief_tables(text)
    # the spec: one CondProb per state variable, <Var> one vnamePrev, parent null
    assert [(v, p) for v, p, _ in tables] == [("pos_0", "null"), ("tgt_0", "null")]
    # the marginals of the file's product (0.1 0.2 0.7) x (0.3 0.7), up to the
    # rounding of summing the product back (1e-12 relative)
    np.testing.assert_allclose(tables[0][2], [0.1, 0.2, 0.7], rtol=1e-12)
    np.testing.assert_allclose(tables[1][2], [0.3, 0.7], rtol=1e-12)
    # kbsdm reads back the same numbers, bit for bit (the header keeps them)
    assert model_differences(parse_pomdpx(text), model) == []


def test_a_correlated_belief_is_written_in_the_joint_form() -> None:
    base = parse_pomdpx(PRODUCT)
    # pos and tgt equal-ish: not a product of marginals (p(p0,t0) = 0.5, but
    # p(p0) p(t0) = 0.5 * 0.5)
    b0 = np.array([0.5, 0.0, 0.0, 0.25, 0.0, 0.25])
    model = base.replace(initial=b0)
    text = format_pomdpx(model)
    # no multi-variable <Var>: one joint state variable whose belief is b0 itself
    assert _state_vars(text) == [("state_0", "state_1")]
    assert _belief_tables(text) == [("state_0", "null", [0.5, 0.0, 0.0, 0.25, 0.0, 0.25])]
    assert model_differences(parse_pomdpx(text), model) == []


def test_a_belief_off_the_product_by_more_than_rounding_is_joint() -> None:
    base = parse_pomdpx(PRODUCT)
    b0 = base.initial.copy()
    b0[0] += 1e-9
    b0[1] -= 1e-9
    text = format_pomdpx(base.replace(initial=b0))
    assert _state_vars(text) == [("state_0", "state_1")]


def test_the_header_initial_must_be_the_tables_product() -> None:
    text = format_pomdpx(parse_pomdpx(PRODUCT))
    header = re.search(r"#kbsdm (\{.*\})", text).group(1)
    data = json.loads(header)
    assert "initial" in data  # (0.1 * 0.3 ... summed back is not 0.1: rounding)
    data["initial"] = [0.5, 0.5, 0.0, 0.0, 0.0, 0.0]
    bad = text.replace(header, json.dumps(data))
    with pytest.raises(ModelError, match=r"`initial` is not the belief of <InitialStateBelief>"):
        parse_pomdpx(bad, "bad.pomdpx")


@pytest.mark.skipif(not (MODELS / "TagAvoid.pomdpx").is_file(), reason="../shared/models is absent")
def test_tagavoid_rewritten_has_one_belief_table_per_state_variable() -> None:
    model = load_model(MODELS / "TagAvoid.pomdpx")
    text = format_pomdpx(model)
    prev = [p for p, _ in _state_vars(text)]
    tables = _belief_tables(text)
    assert [v for v, _, _ in tables] == prev and len(prev) >= 2
    assert all(p == "null" for _, p, _ in tables)
    assert model_differences(parse_pomdpx(text), model) == []


# -- finding 3: X_0 among the parents of X_1 --------------------------------------------


def _transition_parents(text: str) -> dict[str, list[str]]:
    return {cp.find("Var").text.strip(): cp.find("Parent").text.split()
            for cp in _root(text).find("StateTransitionFunction")}


def test_every_next_value_lists_its_own_previous_value_as_a_parent() -> None:
    # `T: * uniform`: the next state does not depend on the previous one
    model = parse_pomdp("discount: 0.9\nstates: left right\nactions: stay go\n"
                        "observations: dark light\nstart: 1.0 0.0\nT: * uniform\n"
                        "O: *\n0.8 0.2\n0.3 0.7\nR: stay : left : * : * 1\n")
    text = format_pomdpx(model)
    assert _transition_parents(text) == {"state_1": ["action", "state_0"]}
    cp = _root(text).find("StateTransitionFunction").find("CondProb")
    # one row per action, `*` for the previous state, the uniform row
    assert [(e.find("Instance").text, e.find("ProbTable").text)
            for e in cp.iter("Entry")] == [("stay * -", "0.5 0.5"), ("go * -", "0.5 0.5")]
    assert model_differences(parse_pomdpx(text), model) == []


def test_a_factored_model_lists_each_factors_previous_value() -> None:
    text = format_pomdpx(parse_pomdpx(PRODUCT))
    parents = _transition_parents(text)
    assert set(parents) == {"pos_1", "tgt_1"}
    for var, ps in parents.items():
        assert ps[0] == "action" and var[:-1] + "0" in ps
