"""Tests for domains.dialog.language: lexicon readings of utterances."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from domains.dialog.language import Lexicon, tokens
from engine.kb_edit import add_entity
from planners.dialog import ManagerSettings

REPO = Path(__file__).resolve().parents[3]
VALUES = {
    "task": ("delivery",),
    "item": ("apple", "coffee", "hamburger", "phone", "sandwich"),
    "recipient": ("alice", "bob", "carol", "erin"),
}


@pytest.fixture(scope="module")
def lexicon() -> Lexicon:
    s = ManagerSettings.from_kb(REPO / "kb" / "dialog")
    return Lexicon.from_settings(s)


def rng() -> np.random.Generator:
    return np.random.default_rng(0)


def test_tokens() -> None:
    assert tokens("Bring JAVA to Bob's office, please!") == [
        "bring",
        "java",
        "to",
        "bob",
        "s",
        "office",
        "please",
    ]
    assert tokens("  ?? 42 ") == []


def test_request_reads_every_part(lexicon: Lexicon) -> None:
    # entities.lp: bring -> delivery, java -> coffee, robert -> bob.
    heard, reading = lexicon.read_request("bring java to Robert", VALUES, rng())
    assert heard == {"task": "delivery", "item": "coffee", "recipient": "bob"}
    assert reading.random == () and reading.unknown_words == ()
    assert reading.observations[1] == ("ask(item)", "heard(item,coffee)")


def test_unknown_words_give_random_observations(lexicon: Lexicon) -> None:
    heard, reading = lexicon.read_request("bring coffee to nate", VALUES, rng())
    assert heard["item"] == "coffee" and heard["recipient"] in VALUES["recipient"]
    assert reading.random == ("recipient",) and reading.unknown_words == ("nate",)
    # Same seed, same draw; the draw is uniform over the recipients (many seeds).
    again, _ = lexicon.read_request("bring coffee to nate", VALUES, rng())
    assert again == heard
    draws = [
        lexicon.read_request("nate", VALUES, np.random.default_rng(s))[0]["recipient"]
        for s in range(400)
    ]
    counts = [draws.count(r) for r in VALUES["recipient"]]
    assert min(counts) > 60  # expected 100 each; 60 is > 4 standard deviations below


def test_answers_in_context(lexicon: Lexicon) -> None:
    read = lexicon.read_answer
    assert read("the burger", "ask(item)", VALUES, rng()).observations == (
        ("ask(item)", "heard(item,hamburger)"),
    )
    # A wh-answer that answers another question is noise for the part asked.
    r = read("for alice", "ask(item)", VALUES, rng())
    assert r.random == ("item",) and r.observations[0][1].startswith("heard(item,")
    assert (
        read("yeah", "confirm(item,coffee)", VALUES, rng()).observations[0][1] == "yes"
    )
    assert (
        read("nope", "confirm(item,coffee)", VALUES, rng()).observations[0][1] == "no"
    )
    # A value of the factor: the same one is yes, another one no.
    assert (
        read("espresso", "confirm(item,coffee)", VALUES, rng()).observations[0][1]
        == "yes"
    )
    assert (
        read("it is for bob", "confirm(recipient,carol)", VALUES, rng()).observations[
            0
        ][1]
        == "no"
    )
    odd = read("@@@ ???", "confirm(recipient,carol)", VALUES, rng())
    assert odd.random == ("polar",) and odd.observations[0][1] in ("yes", "no")
    both = read("yes no", "confirm(recipient,carol)", VALUES, rng())
    assert both.random == ("polar",)
    # The knowledge track's check: a known name says no, an unknown one yes.
    check = "confirm(recipient,unknown)"
    assert read("it is for bob", check, VALUES, rng()).observations == ((check, "no"),)
    new = read("it is for nate", check, VALUES, rng())
    assert new.observations == ((check, "yes"),) and new.random == ()
    assert read("@@@ ???", check, VALUES, rng()).random == ("polar",)


def test_names(lexicon: Lexicon) -> None:
    assert lexicon.name("His name is Nate", "recipient") == "nate"
    assert lexicon.name("it is bobby", "recipient") == "bob"  # a known synonym
    assert lexicon.name("yes", "recipient") is None  # polar words are no names
    assert lexicon.name("", "item") is None
    # (QA 20: an answer of 200000 letters was learned as one name; the
    # shipped manager.lp says max_name_letters(40).)
    assert lexicon.max_name_letters == 40
    assert lexicon.name("x" * 40, "recipient") == "x" * 40
    assert lexicon.name("x" * 41, "recipient") is None
    assert lexicon.not_a_name("x" * 200_000, "recipient") == (
        f"{'x' * 20}... is more than 40 letters: please say a shorter name")


def test_lexicon_grows_with_the_kb(tmp_path: Path) -> None:
    root = tmp_path / "dialog"
    shutil.copytree(
        REPO / "kb" / "dialog", root, ignore=shutil.ignore_patterns("learned.lp")
    )
    add_entity(root, "recipient", "nate")
    s = ManagerSettings.from_kb(root)
    assert ("nate", "recipient", "nate") in s.lexicon
    values = {**VALUES, "recipient": (*VALUES["recipient"], "nate")}
    heard, reading = Lexicon.from_settings(s).read_request(
        "bring coffee to nate", values, rng()
    )
    assert heard["recipient"] == "nate" and reading.random == ()


def test_ccg_readings(lexicon: Lexicon) -> None:
    parse = lexicon.parser.parse
    # Ditransitive "bring R I" and the "to"/"for" dative give the same request.
    assert (
        parse("bring bobby the coffee").slots
        == parse("bring coffee for robert").slots
        == {
            "task": "delivery",
            "item": "coffee",
            "recipient": "bob",
        }
    )
    # An unknown modifier before a known noun ("cell phone") keeps the noun.
    assert parse("bring cell phone to alice").slots["item"] == "phone"
    # Fragments: a polar answer and a correction.
    frame = parse("no, it's for nate")
    assert frame.slots == {"polar": "no", "recipient": "unknown"} and not frame.parsed
    assert parse("bring to erin").slots == {"task": "delivery", "recipient": "erin"}
    # A lone unknown word could be an item or a person: no reading.
    assert parse("xyzzy").slots == {}


def test_correction_answers_a_confirmation(lexicon: Lexicon) -> None:
    # "It's for nate" (unknown) to "Is this delivery for carol?" means no.
    r = lexicon.read_answer("it's for nate", "confirm(recipient,carol)", VALUES, rng())
    assert r.observations == (("confirm(recipient,carol)", "no"),) and r.random == ()
    # A missing item in the request is noise for the item part only.
    heard, reading = lexicon.read_request("bring to erin", VALUES, rng())
    assert heard["recipient"] == "erin" and reading.random == ("item",)


def test_every_word_that_is_no_name_gets_its_reason(lexicon: Lexicon) -> None:
    # (before: only an invalid constant such as `not` got a reason; an item, a
    # filler or a polar word was asked again with "Sorry, what is ...?" alone)
    assert lexicon.name("coffee", "recipient") is None
    assert lexicon.not_a_name("coffee", "recipient") == "coffee is already an item"
    assert lexicon.not_a_name("java", "recipient") == "java is a word for the item coffee"
    assert lexicon.not_a_name("alice", "item") == "alice is already a recipient"
    assert lexicon.not_a_name("the", "recipient") == (
        "the is not a name: a filler word the robot reads past")
    assert lexicon.not_a_name("yes", "recipient") == (
        "yes is not a name: a word the robot reads as the answer yes")
    assert lexicon.not_a_name("nope", "item") == (
        "nope is not a name: a word the robot reads as the answer no")
    assert lexicon.not_a_name("the coffee", "recipient") == (
        "the is not a name: a filler word the robot reads past; coffee is already an item")
    assert lexicon.not_a_name("@@ !!", "recipient") == (
        "I heard no name (up to 3 words, each starting with a letter)")


def test_a_polar_yes_beside_know_stays_yes(lexicon: Lexicon) -> None:
    # (review 16l: after the "don't know" reading, "yes I know" and "yes, you don't
    # know her" to "Is this delivery for bob?" were noise; "I don't know" and
    # "not sure" stay noise, "not bob" stays no)
    from domains.dialog.language import _negation_and_doubt

    polar = {"yes", "no", "sure"}
    words = lexicon.answer  # the shipped KB's answer words
    assert _negation_and_doubt(["yes", "i", "know"], {"yes"}, words) == (False, False)
    assert _negation_and_doubt(["yes", "you", "don", "t", "know", "her"], {"yes"}, words) == (False, False)
    assert _negation_and_doubt(["i", "don", "t", "know"], set(), words) == (False, True)
    assert _negation_and_doubt(["not", "sure"], {"sure"} & polar, words) == (False, True)
    assert _negation_and_doubt(["not", "bob"], set(), words) == (True, False)
    assert _negation_and_doubt(["no", "idea"], {"no"}, words) == (False, True)
