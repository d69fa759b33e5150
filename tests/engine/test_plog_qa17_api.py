"""QA s17 finding 7: the Python API with non-string names and values.

Bayes by hand: rain has 1/4; noise (sort {1..3}) is 3 with 1/2 when it rains,
uniform otherwise.  P(rain=yes | noise=3) = (1/4 * 1/2) / (1/4 * 1/2 + 3/4 * 1/3) = 1/3.
"""

from __future__ import annotations

import pytest

from engine.errors import EngineError, KnowledgeError, UnknownName
from engine.plog import parse_plog, parse_query

PROGRAM = """
yesno = {yes, no}.
n = {1..3}.
rain : yesno.
noise : n.
[r] random(rain).
[r] pr(rain = yes) = 1/4.
[s] random(noise).
[s] pr(noise = 3 | rain = yes) = 1/2.
"""


@pytest.fixture(scope="module")
def prog():  # type: ignore[no-untyped-def]
    return parse_plog(PROGRAM).compile()


def test_an_int_names_a_value_of_an_integer_sort(prog) -> None:  # type: ignore[no-untyped-def]
    want = pytest.approx(1 / 3, abs=1e-15)
    assert prog.marginal("rain", {"noise": 3})["yes"] == want
    assert prog.marginal("rain", {"noise": "3"})["yes"] == want
    import numpy as np

    assert prog.marginal("rain", {"noise": np.int64(3)})["yes"] == want  # (review 17)
    assert prog.probability_batch({"rain": "yes"}, [{"noise": 3}])[0] == want
    assert prog.marginal("rain", do={"noise": 3})["yes"] == pytest.approx(0.25, abs=1e-15)
    with pytest.raises(UnknownName, match="unknown value `4` of attribute `noise`"):
        prog.marginal("rain", {"noise": 4})


@pytest.mark.parametrize("value", [None, 3.0, True, ["3"], __import__("numpy").bool_(True)])
def test_other_value_types_are_a_kbsdm_error(prog, value) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(KnowledgeError, match="the value of `noise` must be a string"):
        prog.marginal("rain", {"noise": value})
    with pytest.raises(KnowledgeError, match="the value of `noise` must be a string"):
        prog.probability_batch({"rain": "yes"}, [{"noise": value}])


def test_bad_names_and_containers_are_kbsdm_errors(prog) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(KnowledgeError, match="attribute name is a string"):
        prog.marginal(3)
    with pytest.raises(KnowledgeError, match="attribute name is a string"):
        prog.marginal("rain", {1: "yes"})
    with pytest.raises(KnowledgeError, match="must be a mapping"):
        prog.marginal("rain", [("noise", "3")])
    with pytest.raises(KnowledgeError, match="sequence of mappings"):
        prog.probability_batch({"rain": "yes"}, {"noise": "3"})
    with pytest.raises(KnowledgeError, match="parsed PlogQuery"):
        prog.probability(42)


def test_probability_accepts_query_text(prog) -> None:  # type: ignore[no-untyped-def]
    text = "P(rain=yes | noise=3)"
    assert prog.probability(text) == prog.probability(parse_query(text))
    assert prog.probability(text) == pytest.approx(1 / 3, abs=1e-15)
    with pytest.raises(EngineError):
        prog.probability("P(rain=yes")


def test_prior_evidence_of_compile_kb(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # compile_kb's prior_evidence reaches the same checks (the QA's `ip` model)
    from engine.compile import compile_kb

    (tmp_path / "p.plog").write_text(
        "yesno = {yes, no}.\ns = {a, b}.\nc : yesno. x : s.\n[c] random(c).\n"
        "[c] pr(c = yes) = 1/2.\n[x] random(x) :- c = yes.\n[x] pr(x = a) = 9/10.\n"
    )
    (tmp_path / "model.lp").write_text(
        "factor(x). value(x, (a; b)).\naction(wait).\nobservation(none).\n"
        "observes(wait, none).\nreward(wait, 0).\ndiscount(\"0.9\").\ninitial(plog).\n"
    )
    with pytest.raises(KnowledgeError, match="the value of `c` must be a string"):
        compile_kb(str(tmp_path), prior_evidence={"c": None})
    with pytest.raises(UnknownName, match="unknown value `1` of attribute `c`"):
        compile_kb(str(tmp_path), prior_evidence={"c": 1})
