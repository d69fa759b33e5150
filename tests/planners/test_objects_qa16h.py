"""QA round 16h on ``planners.objects.build`` / ``parse_query`` and ``kb/objects``.

Every KB here is hand-made counts written by ``write_learned`` (no data).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from engine.errors import EngineError, EngineWarning, UnknownName
from planners.objects import (
    KB_DIR,
    Confusion,
    build,
    parse_query,
    render_learned,
    write_learned,
)

COUNTS = {
    ("look", "blue"): Confusion(tp=8, fp=1, fn=2, tn=9),
    ("look", "heavy"): Confusion(tp=3, fp=4, fn=7, tn=6),
    ("lift", "heavy"): Confusion(tp=9, fp=2, fn=1, tn=8),
}
# every behaviour of either data set (kb/objects/behaviours.lp), so no cost is missing
COSTS = {b: 1.0 for b in ("look", "grasp", "lift", "drop", "poke", "push", "shake",
                          "tap", "press", "lower", "hold")}


def _z(model, action: str, state: dict[str, str], obs: str) -> float:
    a = model.actions.index(action)
    return float(
        model.dense_Z()[a][model.states.index(state), model.observations.index(obs)]
    )


def _learned(folder, dataset: str | None = None, counts=COUNTS, **kw):
    folder.mkdir(parents=True, exist_ok=True)
    if dataset is not None:
        kw["dataset"] = dataset
    write_learned(folder, counts, costs=COSTS, **kw)
    return [KB_DIR, folder]


# ---- finding 2: the learned file's data set is a fact, the default, and checked
def test_learned_file_states_its_dataset_as_a_fact() -> None:
    text = render_learned(COUNTS, dataset="sinapov14")
    assert "learned_dataset(sinapov14).\n" in text


@pytest.mark.parametrize(
    "learned, other, has_ask, report",
    # kb/objects/costs.lp: report_reward(sinapov14, 100), (thomason16, 500);
    # only thomason16 asks (behaviours.lp asks/1)
    [("sinapov14", "thomason16", False, 100.0), ("thomason16", "sinapov14", True, 500.0)],
)
def test_query_defaults_to_the_learned_dataset_and_refuses_another(
    tmp_path, learned, other, has_ask, report
) -> None:
    kb = _learned(tmp_path / "kb", learned)
    m = build(["blue"], kb=kb)  # (no dataset: the learned file's)
    assert ("ask" in m.actions.labels) is has_ask
    assert float(np.max(m.R)) == pytest.approx(report)
    assert build(["blue"], kb=kb, dataset=learned).actions.labels == m.actions.labels
    with pytest.raises(EngineError) as err:
        build(["blue"], kb=kb, dataset=other)
    text = str(err.value)
    assert f"learned from {learned}" in text and "learned.lp:" in text


def test_two_learned_datasets_are_refused(tmp_path) -> None:
    a = _learned(tmp_path / "a", "sinapov14")
    b = _learned(tmp_path / "b", "thomason16")
    with pytest.raises(EngineError, match="2 data sets"):
        build(["blue"], kb=[*a, b[1]])


# ---- finding 3: a behaviour without a cost is warned about by name
def test_behaviour_without_action_cost_is_a_warning_naming_it() -> None:
    # kb/objects/costs.lp has no default_cost for Sinapov14's poke, shake and tap
    with pytest.warns(EngineWarning, match=r"behaviours poke, shake, tap of sinapov14 have no action_cost"):
        build(["blue"], dataset="sinapov14")


def test_no_cost_warning_when_every_behaviour_has_one(tmp_path) -> None:
    kb = _learned(tmp_path / "kb")
    with warnings.catch_warnings():
        warnings.simplefilter("error", EngineWarning)
        build(["blue", "heavy"], kb=kb, dataset="sinapov14")


# ---- finding 6: conflicting confusion facts are named with both files and lines
def test_conflicting_confusion_facts_name_both_locations(tmp_path) -> None:
    kb = _learned(tmp_path / "kb")
    (tmp_path / "kb" / "mine.lp").write_text("% mine\nconfusion(look, blue, 1, 9, 9, 1).\n")
    line = next(i for i, t in enumerate((tmp_path / "kb" / "learned.lp").read_text().splitlines(), 1)
                if t.startswith("confusion(look, blue,"))
    with pytest.raises(EngineError) as err:
        build(["blue"], kb=kb, dataset="sinapov14")
    text = str(err.value)
    assert "confusion/6 facts for behaviour `look` and predicate `blue`" in text
    assert f"learned.lp:{line}" in text and "mine.lp:2" in text
    assert "model.lp" not in text  # (it was: model.lp:114: error: observation probabilities)


def test_two_learned_folders_with_different_counts_are_named(tmp_path) -> None:
    a = _learned(tmp_path / "a")
    b = _learned(tmp_path / "b", counts={("look", "blue"): Confusion(tp=1, fp=1, fn=1, tn=1)})
    with pytest.raises(EngineError) as err:
        build(["blue"], kb=[*a, b[1]], dataset="sinapov14")
    assert str(tmp_path / "a" / "learned.lp") in str(err.value)
    assert str(tmp_path / "b" / "learned.lp") in str(err.value)


def test_the_same_counts_twice_are_no_conflict(tmp_path) -> None:
    a = _learned(tmp_path / "a")
    b = _learned(tmp_path / "b")
    assert len(build(["blue"], kb=[*a, b[1]], dataset="sinapov14").states) == 13  # 6 x 2 + 1


# ---- finding 5: no counts for a predicate; a predicate learn skipped
def test_predicate_without_counts_is_warned_about(tmp_path) -> None:
    with pytest.warns(EngineWarning, match="no behaviour of thomason16 has confusion/6 counts for blue"):
        build(["blue"])  # the shipped KB: no learned file at all
    kb = _learned(tmp_path / "kb")
    with pytest.warns(EngineWarning, match="counts for rice"):
        build(["blue", "rice"], kb=kb, dataset="sinapov14")  # COUNTS have blue and heavy only


def test_predicate_skipped_by_learn_says_so(tmp_path) -> None:
    kb = _learned(tmp_path / "kb",
                  skipped={"crayon": "was skipped by `kbsdm objects learn`: 1 positive and 31 negative objects"})
    with pytest.raises(UnknownName) as err:
        parse_query("a blue crayon", kb=kb)
    text = str(err.value)
    assert "not learned" in text and "skipped by `kbsdm objects learn`" in text
    assert "Did you mean" not in text and "unknown word" not in text


# ---- finding 7: API errors
def test_build_refuses_an_empty_predicate_list() -> None:
    with pytest.raises(EngineError, match="no predicate to query"):
        build([])


def test_build_names_an_unknown_predicate_for_the_api() -> None:
    with pytest.raises(UnknownName) as err:
        build(["Blue"])
    text = str(err.value)
    assert "`Blue` is not a predicate" in text and "lowercase: `blue`" in text
    assert "NAME=VALUE" not in text
    with pytest.raises(UnknownName, match="Did you mean `blue`"):
        build(["blu"])
    with pytest.raises(EngineError, match="list of names"):
        build("blue")  # type: ignore[arg-type]


# ---- finding 1: the overflow error carries the safe cap for the calling command
def test_overflow_carries_the_safe_denominator(tmp_path) -> None:
    from planners.objects import Overflow

    big = {("look", p): Confusion(tp=1, fp=1, fn=2000, tn=2000) for p in ("blue", "heavy", "rice")}
    kb = _learned(tmp_path / "kb", counts=big)
    with pytest.raises(Overflow) as err:
        build(["blue", "heavy", "rice"], kb=kb, dataset="sinapov14")
    # 2001^3 >= 2^31; the largest N with N^3 < 2^31 is 1290 (1290^3 = 2146689000,
    # 1291^3 = 2151685171 > 2147483648)
    assert (err.value.safe, err.value.k) == (1290, 3)


# ---- finding 4: ask answers the queried predicates only
def test_ask_accuracy_does_not_grow_with_irrelevant_predicates(tmp_path) -> None:
    kb = _learned(tmp_path / "kb")
    base = build(["blue"], kb=kb)
    s0 = {"status": "start", "blue": "yes"}
    # ask_accuracy 0.7 (costs.lp), the one other answer 0.3
    assert _z(base, "ask", s0, "o(start,t(blue,yes,nil))") == pytest.approx(0.7)
    for irr in (["heavy"], ["heavy", "rice"]):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", EngineWarning)  # (rice has no counts)
            m = build(["blue"], kb=kb, irrelevant=irr)
        s = {**s0, **{p: "no" for p in irr}}
        # still 0.7, not 0.7 + 0.3 (2^n - 1) / (2^(n+1) - 1) = 0.8, 0.8286 (hand formula, QA)
        assert _z(m, "ask", s, "o(start,t(blue,yes,nil))") == pytest.approx(0.7)
        assert _z(m, "ask", s, "o(start,t(blue,no,nil))") == pytest.approx(0.3)


def test_ask_without_irrelevant_predicates_is_unchanged(tmp_path) -> None:
    kb = _learned(tmp_path / "kb")
    m = build(["blue", "heavy"], kb=kb)
    sp = {"status": "start", "blue": "yes", "heavy": "no"}
    # 0.7 right, 0.3 / 3 for each of the 3 other vectors (as before the change)
    assert _z(m, "ask", sp, "o(start,t(blue,yes,t(heavy,no,nil)))") == pytest.approx(0.7)
    assert _z(m, "ask", sp, "o(start,t(blue,no,t(heavy,yes,nil)))") == pytest.approx(0.1)
    # 6 statuses x (4 vectors + na) + done (the same observations as before)
    assert len(m.observations) == 31


def test_an_earlier_learned_file_is_read_by_its_dataset_comment(tmp_path) -> None:
    # files written before learned_dataset/1 (QA's /tmp/qa16h/learn_s) name their
    # data set only in the provenance comment `% dataset: sinapov14`
    kb = _learned(tmp_path / "kb", provenance={"dataset": "sinapov14"})
    assert "learned_dataset" not in (tmp_path / "kb" / "learned.lp").read_text()
    m = build(["blue"], kb=kb)
    assert "ask" not in m.actions.labels  # sinapov14 (thomason16 would ask)
    assert float(np.max(m.R)) == pytest.approx(100.0)  # costs.lp report_reward(sinapov14, 100)
    with pytest.raises(EngineError, match=r"learned from sinapov14 \(.*learned\.lp:2\)"):
        build(["blue"], kb=kb, dataset="thomason16")
