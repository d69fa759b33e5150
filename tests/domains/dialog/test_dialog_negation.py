"""Negations, "don't know" answers and names in the user's answers (QA 16).

Before: any word outside the lexicon ("absolutely not", "I don't know", "n")
was a yes to "Is the recipient someone I don't know?"; "I'm not sure", "sure
not" and "not bob" were a yes to "Is this delivery for bob?".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from domains.dialog.language import Lexicon
from planners.dialog import ManagerSettings

REPO = Path(__file__).resolve().parents[3]
VALUES = {
    "task": ("delivery",),
    "item": ("apple", "coffee", "hamburger", "phone", "sandwich"),
    "recipient": ("alice", "bob", "carol", "erin"),
}
UNKNOWN_CHECK = "confirm(recipient,unknown)"
BOB = "confirm(recipient,bob)"


@pytest.fixture(scope="module")
def lexicon() -> Lexicon:
    s = ManagerSettings.from_kb(REPO / "kb" / "dialog")
    return Lexicon.from_settings(s)


def answer(lexicon: Lexicon, text: str, action: str) -> str:
    """The answer read: yes / no, or ``noise`` when drawn at random."""
    r = lexicon.read_answer(text, action, VALUES, np.random.default_rng(0))
    return "noise" if r.random else r.observations[0][1]


@pytest.mark.parametrize("text", ["absolutely not", "not really", "n", "I do not",
                                  "not at all"])
def test_a_bare_negation_is_no(lexicon: Lexicon, text: str) -> None:
    assert answer(lexicon, text, UNKNOWN_CHECK) == "no"
    assert answer(lexicon, text, BOB) == "no"


@pytest.mark.parametrize("text", ["I don't know", "I'm not sure", "no idea", "dunno",
                                  "maybe", "sure not"])
def test_an_uncertain_answer_is_noise(lexicon: Lexicon, text: str) -> None:
    assert answer(lexicon, text, UNKNOWN_CHECK) == "noise"
    assert answer(lexicon, text, BOB) == "noise"


def test_unknown_words_still_say_yes_to_the_unknown_check(lexicon: Lexicon) -> None:
    assert answer(lexicon, "it is for nate", UNKNOWN_CHECK) == "yes"
    assert answer(lexicon, "nate", UNKNOWN_CHECK) == "yes"
    # but not beside a known name of that sort, nor with a negation
    assert answer(lexicon, "alice or bob", UNKNOWN_CHECK) == "noise"
    assert answer(lexicon, "not nate", UNKNOWN_CHECK) == "noise"


def test_a_negated_value(lexicon: Lexicon) -> None:
    assert answer(lexicon, "not bob", BOB) == "no"
    assert answer(lexicon, "it is not for bob", BOB) == "no"
    assert answer(lexicon, "not alice", BOB) == "noise"
    assert answer(lexicon, "no, not bob", BOB) == "no"
    # a polar no is an answer, not a negation of what follows
    assert answer(lexicon, "no, it is for bob", BOB) == "no"
    assert answer(lexicon, "yes", BOB) == "yes" and answer(lexicon, "sure", BOB) == "yes"
    r = lexicon.read_answer("not bob", "ask(recipient)", VALUES, np.random.default_rng(0))
    assert r.random == ("recipient",)  # a wh-answer that only negates is noise
    r = lexicon.read_answer("no, it is for bob", "ask(recipient)", VALUES,
                            np.random.default_rng(0))
    assert r.observations == (("ask(recipient)", "heard(recipient,bob)"),)
