"""The CCG parser on names that are NLTK logic keywords and on long utterances.

(QA 16: a learned recipient named ``iota`` made every later parse raise
LogicalExpressionException; ``nil`` dropped out of requests; 16 unknown words
exhausted NLTK's tree budget after about a minute.)
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest

from domains.dialog.ccg import MAX_WORDS, CcgParser
from domains.dialog.language import Lexicon
from engine.kb_edit import add_entity
from planners.dialog import ManagerSettings

REPO = Path(__file__).resolve().parents[3]
KEYWORDS = ("all", "exists", "exist", "forall", "iota", "or", "iff", "implies",
            "and", "some", "nil", "x", "e", "ent0")


@pytest.fixture(scope="module")
def settings() -> ManagerSettings:
    return ManagerSettings.from_kb(REPO / "kb" / "dialog")


@pytest.mark.parametrize("name", KEYWORDS)
def test_a_keyword_name_parses(settings: ManagerSettings, name: str) -> None:
    parser = CcgParser([*settings.lexicon, (name, "recipient", name)], settings.fillers)
    assert parser.parse(f"bring coffee to {name}").slots == {
        "task": "delivery", "item": "coffee", "recipient": name}
    assert parser.parse(name).slots == {"recipient": name}
    assert parser.parse("bring coffee to alice").slots == {
        "task": "delivery", "item": "coffee", "recipient": "alice"}


@pytest.mark.parametrize("name", ("iota", "nil", "or"))
def test_a_keyword_item_parses(settings: ManagerSettings, name: str) -> None:
    parser = CcgParser([*settings.lexicon, (name, "item", name)], settings.fillers)
    assert parser.parse(f"bring {name} to bob").slots == {
        "task": "delivery", "item": name, "recipient": "bob"}


def test_a_learned_keyword_name_keeps_the_kb_usable(tmp_path: Path) -> None:
    root = tmp_path / "dialog"
    shutil.copytree(REPO / "kb" / "dialog", root,
                    ignore=shutil.ignore_patterns("learned.lp"))
    add_entity(root, "recipient", "iota")
    s = ManagerSettings.from_kb(root)
    lexicon = Lexicon.from_settings(s)
    assert lexicon.parser.parse("bring coffee to iota").slots["recipient"] == "iota"
    assert lexicon.parser.parse("yes").slots == {"polar": "yes"}


def test_long_runs_of_unknown_words_parse_fast(settings: ManagerSettings) -> None:
    parser = CcgParser(settings.lexicon, settings.fillers)
    words = " ".join(f"w{i}x" for i in range(16))
    start = time.process_time()
    assert parser.parse(words).slots == {}
    assert parser.parse(f"bring coffee to alice {words}").slots is not None
    assert time.process_time() - start < 20  # was 56 s and a ValueError


def test_over_max_words_is_noise(settings: ManagerSettings) -> None:
    parser = CcgParser(settings.lexicon, settings.fillers)
    long = " ".join(["bring coffee to alice"] * (MAX_WORDS // 4 + 1))
    assert parser.parse(long).slots == {} and not parser.parse(long).parsed
