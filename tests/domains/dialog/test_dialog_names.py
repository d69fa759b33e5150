"""Names in the answer to "What is the recipient's name?" (QA 16).

Before: a known name anywhere in the answer won with no confirmation ("nate,
not bob" -> "I see, bob."); a multi-word name kept its last word ("Nate
Smith" -> smith) and "I do not know" proposed the name ``know``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from domains.dialog.agent import run_dialog
from domains.dialog.language import Lexicon
from engine.kb_edit import add_entity
from planners.dialog import DualTrackManager, ManagerSettings

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def lexicon() -> Lexicon:
    s = ManagerSettings.from_kb(REPO / "kb" / "dialog")
    return Lexicon.from_settings(s)


@pytest.fixture()
def kb(tmp_path: Path) -> Path:
    root = tmp_path / "dialog"
    shutil.copytree(REPO / "kb" / "dialog", root, ignore=shutil.ignore_patterns("learned.lp"))
    return root


def test_a_negated_known_name_is_not_the_name(lexicon: Lexicon) -> None:
    assert lexicon.name_answer("nate, not bob", "recipient") == ("nate", True)
    assert lexicon.name_answer("it is nate not alice", "recipient") == ("nate", True)
    assert lexicon.name("not nate", "recipient") is None
    assert "you said not nate" in lexicon.not_a_name("not nate", "recipient")


def test_a_known_name_among_other_words_is_not_sure(lexicon: Lexicon) -> None:
    assert lexicon.name_answer("bob smith", "recipient") == ("bob", False)
    assert lexicon.name_answer("alice or bob", "recipient") == ("bob", False)
    assert lexicon.name_answer("it is bobby", "recipient") == ("bob", True)


def test_multi_word_names_are_joined(lexicon: Lexicon) -> None:
    assert lexicon.name("Nate Smith", "recipient") == "nate_smith"
    assert lexicon.name("my name is nate smith", "recipient") == "nate_smith"
    assert lexicon.name("a b c d e", "recipient") is None
    assert "more than 3 words" in lexicon.not_a_name("a b c d e", "recipient")


@pytest.mark.parametrize("text", ["I do not know", "I don't know", "no idea", "dunno",
                                  "not sure"])
def test_dont_know_is_no_name(lexicon: Lexicon, text: str) -> None:
    assert lexicon.name(text, "recipient") is None
    assert lexicon.not_a_name(text, "recipient") == "you said you do not know it"


def test_a_joined_name_is_understood_afterwards(kb: Path) -> None:
    add_entity(kb, "recipient", "nate_smith")
    s = ManagerSettings.from_kb(kb)
    lexicon = Lexicon.from_settings(s)
    assert lexicon.parser.parse("bring coffee to nate smith").slots == {
        "task": "delivery", "item": "coffee", "recipient": "nate_smith"}
    assert lexicon.name_answer("Nate Smith", "recipient") == ("nate_smith", True)


def policy(model, b) -> int:
    """Ask for the name at once: confirm coffee, then say the recipient is unknown."""
    items = b.marginal("item")
    top = max(items, key=items.get)
    if items[top] < 0.9:
        return model.actions.index(f"confirm(item,{top})")
    recipients = b.marginal("recipient")
    best = max(recipients, key=recipients.get)
    if recipients[best] < 0.9:
        return model.actions.index(f"confirm(recipient,{best})")
    return model.actions.index(f"report(delivery,{top},{best})")


class Person:
    """Wants coffee for Nate; answers the name question with ``names`` in turn."""

    def __init__(self, names: list[str], checks: list[str]) -> None:
        self.names, self.checks, self.heard = list(names), list(checks), []

    def __call__(self, prompt: str) -> str:
        self.heard.append(prompt)
        if prompt.startswith("So the"):
            return self.checks.pop(0)
        if "name" in prompt and self.names:
            return self.names.pop(0)
        if prompt.startswith("Is the item"):
            return "yes" if "coffee" in prompt else "no"
        if prompt.startswith("Is this delivery for"):
            return "yes" if "nate" in prompt else "no"
        return "coffee for nate"


def _dialog(kb: Path, person: Person) -> list[str]:
    said: list[str] = []
    run_dialog(DualTrackManager(kb, policy=policy), person, said.append,
               np.random.default_rng(0))
    return said


def test_nate_not_bob_learns_nate(kb: Path) -> None:
    person = Person(["nate, not bob"], ["yes"])
    said = _dialog(kb, person)
    assert "So the recipient's name is nate? (yes/no)" in person.heard
    assert "Thanks, I will remember nate." in said and "I see, bob." not in said


def test_a_known_name_among_other_words_is_confirmed(kb: Path) -> None:
    person = Person(["bob smith", "nate"], ["no", "yes"])
    said = _dialog(kb, person)
    assert "So the recipient is bob, whom I know? (yes/no)" in person.heard
    assert "I see, bob." not in said and "Thanks, I will remember nate." in said
