"""The generated ``learned.plog``: its rules equal the confusion matrix, it is written safely,
and the P-log engine reads it in place of ``classifier.plog``."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from domains.intention.knowledge import (
    HEADER,
    LEARNED_FILE,
    classifier_rules,
    rates,
    render_learned,
    write_learned,
)
from engine.errors import EngineError
from planners.intention_learning import ConfusionMatrix

REPO = Path(__file__).resolve().parents[3]
KB = REPO / "kb" / "intention"

# rows: true interested / not_interested; columns: output one / zero
C = ConfusionMatrix(np.array([[48, 15], [17, 43]]))


def test_rules_are_the_row_normalised_counts() -> None:
    # 48 of the 63 interested said `one`; 17 of the 60 not interested said `one`
    assert classifier_rules(C) == [
        "[rc] pr(classifier = one | intention = interested) = 48/63.",
        "[rc] pr(classifier = one | intention = not_interested) = 17/60.",
    ]
    assert rates(C) == {"interested": Fraction(48, 63), "not_interested": Fraction(17, 60)}


def test_rules_keep_zero_and_full_counts_unreduced() -> None:
    rules = classifier_rules(ConfusionMatrix(np.array([[0, 5], [4, 0]])))
    assert rules[0].endswith("= 0/5.") and rules[1].endswith("= 4/4.")


def test_pseudocount_smooths_each_row() -> None:
    # (0 + 1) / (5 + 2) and (4 + 1) / (4 + 2)
    rules = classifier_rules(ConfusionMatrix(np.array([[0, 5], [4, 0]])), pseudocount=1)
    assert rules[0].endswith("= 1/7.") and rules[1].endswith("= 5/6.")
    assert "% smoothed: 1 added" in render_learned(C, pseudocount=1)


def test_an_empty_row_is_refused() -> None:
    with pytest.raises(EngineError, match="no trajectory with intention `not_interested`"):
        classifier_rules(ConfusionMatrix(np.array([[3, 1], [0, 0]])))


def test_render_has_the_header_and_provenance() -> None:
    text = render_learned(C, {"data": "lcorpp_own", "cross-validation": "5 folds,\nseed 0"})
    assert text.startswith(HEADER)
    assert "% data: lcorpp_own\n" in text
    assert "% cross-validation: 5 folds, seed 0\n" in text  # one comment line, no raw newline
    assert text.rstrip("\n").splitlines()[-2:] == classifier_rules(C)


def test_write_is_atomic_and_leaves_other_files_alone(tmp_path: Path) -> None:
    (tmp_path / "context.plog").write_text("% hand-written\n")
    (tmp_path / "classifier.plog").write_text("% defaults\n")
    path = write_learned(tmp_path, C, {"seed": 0})
    assert path == tmp_path / LEARNED_FILE
    assert path.read_text() == render_learned(C, {"seed": 0})
    # rewriting our own file is fine
    other = ConfusionMatrix(np.array([[1, 1], [1, 1]]))
    write_learned(tmp_path, other)
    assert "= 1/2." in path.read_text()
    assert (tmp_path / "context.plog").read_text() == "% hand-written\n"
    assert (tmp_path / "classifier.plog").read_text() == "% defaults\n"
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert leftovers == []


def test_a_hand_written_learned_plog_is_never_overwritten(tmp_path: Path) -> None:
    mine = tmp_path / LEARNED_FILE
    mine.write_text("% my own rules\n")
    with pytest.raises(EngineError, match="is not a file kbsdm generated; refusing to overwrite"):
        write_learned(tmp_path, C)
    assert mine.read_text() == "% my own rules\n"


def test_missing_kb_folder(tmp_path: Path) -> None:
    with pytest.raises(EngineError, match="knowledge folder `.*nope` does not exist"):
        write_learned(tmp_path / "nope", C)


def test_generated_file_parses_with_the_plog_engine_instead_of_the_defaults(tmp_path: Path) -> None:
    # engine.plog and kb/intention/context.plog are tracked: a broken import or a
    # missing file fails here (they skipped before, QA s17 finding 11)
    from engine.plog import load_plog, parse_query

    learned = write_learned(tmp_path, C)
    program = load_plog([KB / "context.plog", learned]).compile()
    # The engine's P(classifier=one | intention=i) must be exactly the rate written.
    for intention, rate in rates(C).items():
        got = program.probability(parse_query(f"P(classifier=one | intention={intention})"))
        assert got == pytest.approx(float(rate), abs=1e-12)
    # Bayes by hand for the prior P(interested | afternoon, library) = 0.728 (original-
    # parameters.md 2.2, "no-LSTM") and the learned rates 48/63, 17/60:
    # 0.728 * 48/63 / (0.728 * 48/63 + 0.272 * 17/60), recomputed exactly from the program's
    # own no-classifier posterior so the check needs no rounded constant.
    prior = program.probability(parse_query("P(intention=interested | time=afternoon, location=library)"))
    post = program.probability(
        parse_query("P(intention=interested | time=afternoon, location=library, classifier=one)")
    )
    a, b = prior * 48 / 63, (1 - prior) * 17 / 60
    assert prior == pytest.approx(0.728, abs=5e-4)
    assert post == pytest.approx(a / (a + b), abs=1e-9)
    # Loading both the defaults and the learned file is refused: they state the same pr-atoms.
    with pytest.raises(EngineError, match="two pr-atoms for `classifier=one`"):
        load_plog([KB / "context.plog", KB / "classifier.plog", learned])
