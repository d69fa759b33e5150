"""Language understanding for the dialog agent: utterances -> observations.

The lexicon is the KB's ``word(Word, Sort, Entity)`` facts (``entities.lp``
names the items, recipients and tasks and their synonyms, ``manager.lp`` the
polar answers), so an entity added at run time is understood at once.  Each
utterance is parsed by the CCG semantic parser of :mod:`domains.dialog.ccg`
into a frame (task, item, recipient, polar), then read in the context of the
question it answers (the dialog act):

* a wh-question ``ask(F)``: the value of ``F`` in the frame;
* a confirming question ``confirm(F, V)``: the polar answer, or else the
  frame's ``F`` (the same value means yes, another one -- or an unknown
  word in that place -- no);
* the whole request: one value per factor.

As in the dissertation, a part the utterance does not answer (unknown words,
an answer to another question, two different values) becomes a random
observation of that part, drawn from the caller's generator.  Words that are
neither in the lexicon nor fillers are kept as candidate names for
augmentation.

Negation and "don't know" answers are read before the frame, with the KB's
answer words (:class:`AnswerWords`: ``negation/1``, ``doubt/1``,
``doubt_after_negation/1``, ``intensifier/1``, ``never_name/1`` and
``max_name_words/1`` of ``kb/dialog/manager.lp``, English function words; the
KB's polar words are single words): an answer that only negates ("absolutely not", "not
really", "n") is no; a negated value ("not bob" to "Is this delivery for
bob?") is no; an uncertain answer ("I don't know", "not sure", "no idea") and
any other answer with a negation ("sure not", "not bob" to "Who should I
deliver it to?") is noise.  No simulated user of the experiments talks (they
answer with observations), so this changes none of their numbers.
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from planners.dialog import AnswerWords

__all__ = ["AnswerWords", "Lexicon", "Reading", "tokens"]

_TOKEN = re.compile(r"[a-z][a-z0-9_]*")

def _negation_and_doubt(words: Sequence[str], polar_words: "set[str] | frozenset[str]",
                        answer: AnswerWords) -> tuple[bool, bool]:
    """Whether an answer negates and whether it is uncertain.

    A negation right before a doubt-after-negation word (``know``,
    ``remember``, ``sure``: "I don't know", "not sure") makes the answer
    uncertain instead of negating it, and only when no polar word answers
    ("yes, you don't know her" is a yes); the other doubt words (``dunno``,
    ``maybe``, "no idea") are uncertain in any case.
    """
    negated = doubt = False
    doubted = set()
    for i, w in enumerate(words):
        if w in answer.negations:
            j = i + 2 if i + 1 < len(words) and words[i + 1] == "t" else i + 1
            if j < len(words) and words[j] in answer.doubts_after_negation:
                doubt = True
                doubted.add(j)
            else:
                negated = True
    # (the KB's polar words; "sure" of "not sure" is the doubted word, no answer)
    polar = any(w in polar_words for i, w in enumerate(words) if i not in doubted)
    strong = any(w in answer.doubts and w not in answer.doubts_after_negation for w in words)
    return negated, strong or (doubt and not polar)


def join_known(words: Sequence[str], known: "set[str] | frozenset[str] | dict") -> list[str]:
    """``words`` with each run of words whose ``_``-join is a known word
    merged into it (a name learned from "Nate Smith" is ``nate_smith``;
    "bring coffee to nate smith" then names it)."""
    longest = max((k.count("_") + 1 for k in known), default=1)
    out: list[str] = []
    i = 0
    while i < len(words):
        for n in range(min(longest, len(words) - i), 1, -1):
            joined = "_".join(words[i : i + n])
            if joined in known:
                out.append(joined)
                i += n
                break
        else:
            out.append(words[i])
            i += 1
    return out


def tokens(utterance: str) -> list[str]:
    """Lower-case word tokens (letters, digits, underscores; a leading letter).

    Accents are folded first (``José`` -> ``jose``, ``Müller`` -> ``muller``,
    as ``kbsdm kb add`` suggests): entity names are ASP constants, and
    dropping the accented letters instead gave ``jos`` and ``ller``.
    """
    folded = unicodedata.normalize("NFKD", utterance).encode("ascii", "ignore").decode("ascii")
    return _TOKEN.findall(folded.lower().replace("'", " "))


@dataclass(frozen=True)
class Reading:
    """What an utterance says in the context of one question.

    Attributes
    ----------
    observations
        ``(action, observation)`` pairs for the dialog POMDP, one per part asked.
    random
        The parts (factors, or ``polar``) whose observation was drawn at random.
    unknown_words
        Words neither in the lexicon nor fillers (candidate names).
    """

    observations: tuple[tuple[str, str], ...]
    random: tuple[str, ...]
    unknown_words: tuple[str, ...]


class Lexicon:
    """A word -> meaning map from ``word/3`` triples and ``filler/1`` words.

    Parameters
    ----------
    triples
        ``(word, sort, entity)``, as read from the KB.
    fillers
        Function words that are never a name.
    answer
        The negation, doubt and name words (:class:`AnswerWords`; the default
        reads no negation and learns one-word names).  :meth:`from_settings`
        takes all three from a KB's :class:`~planners.dialog.ManagerSettings`.
    """

    def __init__(
        self,
        triples: Iterable[tuple[str, str, str]],
        fillers: Iterable[str] = (),
        answer: AnswerWords | None = None,
    ) -> None:
        self.meanings: dict[str, set[tuple[str, str]]] = {}
        for word, sort, entity in triples:
            self.meanings.setdefault(word, set()).add((sort, entity))
        self.fillers = frozenset(fillers)
        self.answer = answer if answer is not None else AnswerWords()
        from domains.dialog.ccg import CcgParser

        self.parser = CcgParser(
            [(w, s, e) for w, meanings in self.meanings.items() for s, e in meanings],
            self.fillers,
        )

    @classmethod
    def from_settings(cls, settings: Any) -> Lexicon:
        """The lexicon of a KB's :class:`~planners.dialog.ManagerSettings`."""
        return cls(settings.lexicon, settings.fillers, settings.answer_words)

    @property
    def max_name_words(self) -> int:
        """The longest name learned from several words (the KB's ``max_name_words/1``)."""
        return self.answer.max_name_words

    @property
    def max_name_letters(self) -> int:
        """The longest name learned, in characters (the KB's ``max_name_letters/1``)."""
        return self.answer.max_name_letters

    def mentions(self, words: Sequence[str], sort: str) -> list[str]:
        """Entities of ``sort`` the words name, in order, without repeats."""
        found: list[str] = []
        for w in words:
            for s, e in sorted(self.meanings.get(w, ())):
                if s == sort and e not in found:
                    found.append(e)
        return found

    def unknown(self, words: Sequence[str]) -> list[str]:
        """Words that are neither in the lexicon nor fillers, in order."""
        return [
            w
            for w in dict.fromkeys(words)
            if w not in self.meanings and w not in self.fillers
        ]

    # ---------------------------------------------------------- readings
    def read_answer(
        self,
        utterance: str,
        action: str,
        values: dict[str, Sequence[str]],
        rng: np.random.Generator,
    ) -> Reading:
        """Read the answer to ``ask(F)`` or ``confirm(F,V)``.

        ``values`` maps each factor to the values the dialog track has now.
        """
        unknown = tuple(self.unknown(self.words(utterance)))
        slots = self.parser.parse(utterance).slots
        kind, args = _split(action)
        words = [w for w in self.words(utterance) if w not in self.fillers]
        polar_words = {w for w in words
                       if any(sort == "polar" for sort, _ in self.meanings.get(w, ()))}
        negated, unsure = _negation_and_doubt(words, polar_words, self.answer)
        if kind == "ask":
            (factor,) = args
            # a negation or a "don't know" names no value ("not bob"): noise
            value, drawn = self._value(
                {} if negated or unsure else slots, factor, values[factor], rng)
            return Reading(((action, f"heard({factor},{value})"),), drawn, unknown)
        if kind == "confirm":
            factor, asked = args
            polar = slots.get("polar")
            if unsure:
                answer = None  # "I don't know", "not sure", "no idea"
            elif negated and all(w in self.answer.negations or w in self.answer.intensifiers
                                 for w in words):
                answer = "no"  # "absolutely not", "not really", "n"
            elif polar in ("yes", "no"):
                # "sure not": a yes with a negation is unread
                answer = None if polar == "yes" and negated else polar
            elif factor in slots:
                same = slots[factor] == asked
                # "not bob" to "... for bob?" is no; "not alice" says nothing of bob
                answer = ("no" if same else None) if negated else ("yes" if same else "no")
            elif (asked == "unknown" and not negated
                  and not self.mentions(words, factor)
                  and any(w not in self.answer.intensifiers for w in unknown)):
                # "Is the recipient someone I don't know?" -- "it is for nate":
                # a name the KB lacks says yes (and no name the KB has).
                answer = "yes"
            else:
                answer = None
            if answer is None:
                answer = str(rng.choice(["yes", "no"]))
                return Reading(((action, answer),), ("polar",), unknown)
            return Reading(((action, answer),), (), unknown)
        raise ValueError(f"cannot read an answer to `{action}`")

    def read_request(
        self, utterance: str, values: dict[str, Sequence[str]], rng: np.random.Generator
    ) -> tuple[dict[str, str], Reading]:
        """Read a whole request: one heard value per factor (random where not said)."""
        words = self.words(utterance)
        slots = self.parser.parse(utterance).slots
        heard: dict[str, str] = {}
        drawn: list[str] = []
        for factor, vals in values.items():
            value, random = self._value(slots, factor, vals, rng)
            heard[factor] = value
            drawn.extend(random)
        observations = tuple((f"ask({f})", f"heard({f},{v})") for f, v in heard.items())
        return heard, Reading(observations, tuple(drawn), tuple(self.unknown(words)))

    def words(self, utterance: str) -> list[str]:
        """The utterance's tokens, runs that spell a known ``a_b`` word joined."""
        return join_known(tokens(utterance), self.meanings)

    def name(self, utterance: str, sort: str) -> str | None:
        """The name the utterance gives for an entity of ``sort`` (see :meth:`name_answer`)."""
        return self.name_answer(utterance, sort)[0]

    def name_answer(self, utterance: str, sort: str) -> tuple[str | None, bool]:
        """``(name, sure)``: the name the utterance gives for an entity of ``sort``.

        Words after a negation are not the name ("nate, not bob"), nor are
        negations and the words of a "don't know" answer.  The name is the
        known entity of ``sort`` named (the last), else the last run of
        unknown words, joined with ``_`` ("Nate Smith" -> ``nate_smith``, at
        most :attr:`max_name_words` words).  ``sure`` is False when the known
        entity comes with unknown words or another known entity ("bob smith",
        "bob or alice"): the caller confirms it before using it.  ``(None,
        True)`` when there is no name.
        """
        words = self.words(utterance)
        kept = _unnegated(words, self.fillers, self.answer.negations)
        known = self.mentions([w for w in kept if w], sort)
        runs = self._name_runs(kept)
        if known:
            return known[-1], not runs and len(known) == 1
        if (runs and len(runs[-1]) <= self.max_name_words
                and len("_".join(runs[-1])) <= self.max_name_letters):
            return "_".join(runs[-1]), True
        return None, True

    def _name_runs(self, kept: Sequence[str | None]) -> list[list[str]]:
        """Runs of consecutive candidate-name words (None and known words,
        fillers and no-name words end a run)."""
        runs: list[list[str]] = []
        run: list[str] = []
        not_names = self.answer.not_names
        for w in [*kept, None]:
            if w is not None and w not in self.meanings and w not in self.fillers \
                    and w not in not_names:
                run.append(w)
            elif run:
                runs.append(run)
                run = []
        return runs

    def not_a_name(self, utterance: str, sort: str) -> str:
        """Why :meth:`name` finds no name of ``sort`` in the utterance (it gave None).

        One reason per word, in order: the word names another entity (``coffee
        is already an item``), is a polar answer (``yes is not a name: a word
        the robot reads as the answer yes``) or a filler the robot reads past;
        or no word was heard at all.
        """
        all_words = self.words(utterance)
        words = list(dict.fromkeys(all_words))
        answer, most = self.answer, self.max_name_words
        not_names = answer.not_names
        if not words:
            return f"I heard no name (up to {most} words, each starting with a letter)"
        if any(w in answer.doubts for w in all_words) or (
                any(w in answer.doubts_after_negation for w in all_words)
                and any(w in answer.negations for w in all_words)):
            return "you said you do not know it"
        kept = _unnegated(all_words, self.fillers, answer.negations)
        negated = [w for w, k in zip(all_words, kept, strict=True)
                   if k is None and w not in answer.negations]
        runs = self._name_runs(kept)
        if runs and len(runs[-1]) > most and not self.mentions(
                [w for w in kept if w], sort):
            return (f"{' '.join(runs[-1])} is more than {most} words: "
                    "please say the name alone")
        letters = self.max_name_letters
        if runs and len("_".join(runs[-1])) > letters and not self.mentions(
                [w for w in kept if w], sort):
            return (f"{'_'.join(runs[-1])[:20]}... is more than {letters} letters: "
                    "please say a shorter name")
        reasons = []
        for w in words:
            if w in negated and w not in self.fillers and w not in not_names:
                reasons.append(f"{w} is not the name: you said not {w}")
                continue
            meanings = sorted(self.meanings.get(w, ()))
            if any(s == "polar" for s, _ in meanings):
                (answer, *_) = [e for s, e in meanings if s == "polar"]
                reasons.append(f"{w} is not a name: a word the robot reads as the answer {answer}")
            elif meanings:
                named = [(s, e) for s, e in meanings if s != "polar"]
                parts = [
                    f"{_article(s)} {s}" if e == w else f"a word for the {s} {e}"
                    for s, e in named
                ]
                verb = "already " if all(e == w for _, e in named) else ""
                reasons.append(f"{w} is {verb}{' and '.join(parts)}")
            elif w in self.fillers:
                reasons.append(f"{w} is not a name: a filler word the robot reads past")
            elif w in answer.negations:
                reasons.append(f"{w} is not a name: a negation")
            elif w in not_names:
                reasons.append(f"{w} is not a name: a word of answers like \"I don't know\"")
        if not reasons:  # (name() would have found one: not reached)
            return f"I did not hear the {sort}'s name"
        return "; ".join(reasons)

    @staticmethod
    def _value(
        slots: dict[str, str],
        factor: str,
        values: Sequence[str],
        rng: np.random.Generator,
    ) -> tuple[str, tuple[str, ...]]:
        if slots.get(factor) in values:
            return slots[factor], ()
        return str(values[int(rng.integers(len(values)))]), (factor,)


def _unnegated(words: Sequence[str], fillers: frozenset[str],
               negations: frozenset[str]) -> list[str | None]:
    """``words`` with negations and each word a negation applies to (the next
    one that is not a filler: "not bob", "not for bob") replaced by None."""
    out: list[str | None] = []
    pending = False
    for w in words:
        if w in negations:
            out.append(None)
            pending = True
        elif pending and w in fillers:
            out.append(w)
        else:
            out.append(None if pending else w)
            pending = False
    return out


def _article(noun: str) -> str:
    return "an" if noun[:1] in "aeiou" else "a"


def _split(action: str) -> tuple[str, tuple[str, ...]]:
    head, _, rest = action.partition("(")
    return head, tuple(a.strip() for a in rest.rstrip(")").split(",")) if rest else ()
