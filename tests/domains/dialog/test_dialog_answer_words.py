"""The answer words (negations, doubts, name length) come from the KB.

Before: they were Python constants of domains/dialog/language.py, so a KB in
another language, or one that learns longer names, could not say so.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from domains.dialog.language import Lexicon
from engine.errors import KnowledgeError
from planners.dialog import AnswerWords, ManagerSettings

REPO = Path(__file__).resolve().parents[3]
VALUES = {"task": ("delivery",), "item": ("coffee", "phone"), "recipient": ("alice", "bob")}


def edited_kb(tmp_path: Path, old: str, new: str) -> Path:
    root = tmp_path / "dialog"
    shutil.copytree(REPO / "kb" / "dialog", root, ignore=shutil.ignore_patterns("learned.lp"))
    manager = root / "manager.lp"
    text = manager.read_text()
    assert old in text
    manager.write_text(text.replace(old, new))
    return root


def test_the_shipped_kb_states_the_answer_words() -> None:
    words = ManagerSettings.from_kb(REPO / "kb" / "dialog").answer_words
    assert "not" in words.negations and "don" in words.negations  # `"not"` is a string
    assert words.doubts_after_negation == {"know", "remember", "sure"}
    assert words.max_name_words == 3
    assert "never" not in words.negations  # a polar no word answers, it does not negate


def test_a_negation_the_kb_adds_is_read(tmp_path: Path) -> None:
    # "nicht bob" to "Is this delivery for bob?": no once the KB says `nicht` negates
    # (before the edit `nicht` is an unknown word and the frame's bob is a yes)
    rng = np.random.default_rng(0)
    shipped = Lexicon.from_settings(ManagerSettings.from_kb(REPO / "kb" / "dialog"))
    reading = shipped.read_answer("nicht bob", "confirm(recipient,bob)", VALUES, rng)
    assert reading.observations == (("confirm(recipient,bob)", "yes"),)
    kb = edited_kb(tmp_path, 'negation("not";', 'negation(nicht; "not";')
    lexicon = Lexicon.from_settings(ManagerSettings.from_kb(kb))
    reading = lexicon.read_answer("nicht bob", "confirm(recipient,bob)", VALUES, rng)
    assert reading.observations == (("confirm(recipient,bob)", "no"),) and not reading.random


def test_max_name_words_is_the_kbs(tmp_path: Path) -> None:
    kb = edited_kb(tmp_path, "max_name_words(3).", "max_name_words(2).")
    lexicon = Lexicon.from_settings(ManagerSettings.from_kb(kb))
    assert lexicon.name("nate smith", "recipient") == "nate_smith"
    assert lexicon.name("nate j smith", "recipient") is None
    assert "more than 2 words" in lexicon.not_a_name("nate j smith", "recipient")


def test_max_name_letters_is_the_kbs(tmp_path: Path) -> None:
    kb = edited_kb(tmp_path, "max_name_letters(40).", "max_name_letters(8).")
    lexicon = Lexicon.from_settings(ManagerSettings.from_kb(kb))
    assert lexicon.name("nate smith", "recipient") is None  # nate_smith: 10 letters
    assert lexicon.name("nate", "recipient") == "nate"
    assert "more than 8 letters" in lexicon.not_a_name("nate smith", "recipient")


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("max_name_letters(40).", "max_name_letters(0).", "at least 1, actual 0"),
        ("max_name_letters(40).", "", "exactly one `max_name_letters(N)` fact"),
        ("max_name_words(3).", "max_name_words(0).", "at least 1, actual 0"),
        ("max_name_words(3).", "max_name_words(two).", "actual two"),
        ("max_name_words(3).", "", "exactly one `max_name_words(N)` fact"),
        ('never_name(sure;', 'never_name("Sure"; sure;', 'never_name("Sure")'),
        ('never_name(sure;', 'never_name("o k"; sure;', "no answer can contain"),
    ],
)
def test_bad_answer_words_are_knowledge_errors(tmp_path: Path, old: str, new: str,
                                               message: str) -> None:
    kb = edited_kb(tmp_path, old, new)
    with pytest.raises(KnowledgeError, match=message.replace("(", r"\(").replace(")", r"\)")):
        ManagerSettings.from_kb(kb)


def test_a_lexicon_without_a_kb_reads_no_negation() -> None:
    lexicon = Lexicon([("bob", "recipient", "bob"), ("yes", "polar", "yes")], ())
    assert lexicon.answer == AnswerWords()
    reading = lexicon.read_answer("not bob", "confirm(recipient,bob)", VALUES,
                                  np.random.default_rng(0))
    assert reading.observations == (("confirm(recipient,bob)", "yes"),)
