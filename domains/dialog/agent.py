"""One dialog of the dual-track manager with a person (or a simulated user).

:func:`run_dialog` turns the manager's decisions into questions, reads the
answers with :class:`domains.dialog.language.Lexicon` and feeds the
observations back, until a report.  Input and output go through two
callables, so the same loop serves the terminal (``kbsdm dialog``) and tests.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from domains.dialog.language import Lexicon
from engine.errors import EngineError
from engine.kb_edit import validate_name
from planners.dialog import DualTrackManager

__all__ = ["DialogOutcome", "question", "report_sentence", "run_dialog"]

#: listen(prompt) -> the user's answer, or None when the user has gone (EOF).
Listen = Callable[[str], "str | None"]
Say = Callable[[str], None]

GREETING = "How can I help you?"
REWORD = "Sorry, I am not sure I understood. Could you tell me the whole request again?"


@dataclass
class DialogOutcome:
    """How a dialog ended.

    ``report`` is the final ``report(T,I,R)`` label (None when the user left
    or no name was given), ``learned`` the ``(sort, name)`` entities added to
    the KB, ``unnamed`` the sort whose name the robot asked for
    :data:`NAME_TRIES` times without getting a usable one (it then ends the
    dialog).
    """

    report: str | None
    turns: int
    learned: list[tuple[str, str]] = field(default_factory=list)
    unnamed: str | None = None


def _args(action: str) -> list[str]:
    return action[action.index("(") + 1 : -1].split(",")


def question(action: str) -> str:
    """The sentence that asks ``ask(F)`` or ``confirm(F,V)``."""
    if action.startswith("ask("):
        (factor,) = _args(action)
        return {
            "task": "What can I do for you?",
            "item": "What should I deliver?",
            "recipient": "Who should I deliver it to?",
        }.get(factor, f"What is the {factor}?")
    factor, value = _args(action)
    if value == "unknown":  # the knowledge track's check (planners.dialog)
        return {
            "item": "Is the item something I don't know?",
            "recipient": "Is the recipient someone I don't know?",
        }.get(factor, f"Is the {factor} one I don't know?")
    return {
        "task": f"Do you want me to do a {value}?",
        "item": f"Is the item {value}?",
        "recipient": f"Is this delivery for {value}?",
    }.get(factor, f"Is the {factor} {value}?")


def report_sentence(action: str) -> str:
    """What the robot will do for ``report(T,I,R)``."""
    task, item, recipient = _args(action)
    verb = "deliver" if task == "delivery" else task
    return f"I will {verb} {item} to {recipient}."


def _name_question(sort: str) -> str:
    if sort == "recipient":
        return "I don't think I know this person. What is the recipient's name?"
    return f"I don't think I know this {sort}. What is it called?"


def _confirmed(listen: Callable[[str], str | None], prompt: str, lexicon: Lexicon,
               tries: int = 3) -> bool | None:
    """Ask a yes/no question until it is answered, read with the KB's polar words
    (``word(W, polar, yes|no)``, kb/dialog/manager.lp); no after ``tries``
    answers that are neither; None when the person left."""
    for _ in range(tries):
        text = listen(prompt)
        if text is None:
            return None
        polar = lexicon.parser.parse(text).slots.get("polar")
        if polar in ("yes", "no"):
            return polar == "yes"
        prompt = "Please answer yes or no."
    return False


#: Answers to the name question before the robot gives up learning the name
#: (as a yes/no question is asked at most three times, :func:`_confirmed`).
NAME_TRIES = 3
GIVE_UP = ("Sorry, I could not get the {sort}'s name, so I cannot do this request now; "
           "please ask me again with a name I can use.")


class _Left(Exception):
    """The person left (EOF) during the name question."""


def _ask_name(listen: Listen, say: Say, sort: str, lexicon: Lexicon,
              manager: DualTrackManager, tries: int = NAME_TRIES) -> str | None:
    """Ask for the name of the unknown ``sort``: the name (new names, and a
    known name said among other words, confirmed first), or None after ``tries`` answers without a usable one; raises
    :class:`_Left` when the person leaves.

    Each answer that gives no usable name is answered with the reason (the
    word is another entity, a polar answer or a filler; not a valid constant;
    the person said it was misheard) before the question is asked again.
    """
    prompt = _name_question(sort)
    again = f"What is the {sort}'s name (up to {lexicon.max_name_words} words)?"
    for _ in range(tries):
        text = listen(prompt)
        if text is None:
            raise _Left
        prompt = again
        name, sure = lexicon.name_answer(text, sort)
        if name is None:
            say(f"Sorry, {lexicon.not_a_name(text, sort)}.")
            continue
        if name in manager.values(sort):
            if sure:
                return name  # known already: nothing to write, nothing to confirm
            # a known name among other words ("bob smith"): the one meant?
            known = _confirmed(listen, f"So the {sort} is {name}, whom I know? (yes/no)"
                               if sort == "recipient" else
                               f"So the {sort} is {name}, which I know? (yes/no)", lexicon)
            if known is None:
                raise _Left
            if known:
                return name
            say(f"Sorry, I misheard the {sort}'s name.")
            continue
        try:
            validate_name(name)
        except EngineError as exc:
            say(f"Sorry, I cannot use {name} as a name: {exc.message}.")
            continue
        # a new name goes into the knowledge base for good: heard right?
        sure = _confirmed(listen, f"So the {sort}'s name is {name}? (yes/no)", lexicon)
        if sure is None:
            raise _Left
        if sure:
            return name
        say(f"Sorry, I misheard the {sort}'s name.")
    return None


def run_dialog(
    manager: DualTrackManager,
    listen: Listen,
    say: Say,
    rng: np.random.Generator,
) -> DialogOutcome:
    """Talk until the manager reports (or the user leaves).

    Never raises on what the user types: unreadable answers become random
    observations (the language model's noise), unusable names are asked
    again with the reason, up to :data:`NAME_TRIES` answers; then the robot
    says it cannot learn the name and the dialog ends without a report.
    """
    greeted = False
    while True:
        decision = manager.decide()
        lexicon = Lexicon.from_settings(manager.settings)
        values = {f: manager.values(f) for f in manager.model.states.factor_names}
        if decision.kind == "reword":
            text = listen(REWORD if greeted else GREETING)
            greeted = True
            if text is None:
                return DialogOutcome(None, manager.turn, list(manager.learned))
            heard, _ = lexicon.read_request(text, values, rng)
            manager.observe_request(heard)
        elif decision.kind == "augment":
            assert decision.sort is not None
            try:
                name = _ask_name(listen, say, decision.sort, lexicon, manager)
            except _Left:
                return DialogOutcome(None, manager.turn, list(manager.learned))
            if name is None:  # no usable name after NAME_TRIES answers: give up
                say(GIVE_UP.format(sort=decision.sort))
                return DialogOutcome(None, manager.turn, list(manager.learned),
                                     unnamed=decision.sort)
            # (an error writing the KB, e.g. a learned.lp kbsdm did not write,
            # ends the dialog with it: asking again could never succeed;
            # `kbsdm dialog` refuses such a KB before the first question)
            added = manager.augment(decision.sort, name)
            say(f"Thanks, I will remember {name}." if added else f"I see, {name}.")
        else:
            action = decision.action
            assert action is not None
            if action.startswith("report("):
                say(report_sentence(action))
                return DialogOutcome(action, manager.turn, list(manager.learned))
            text = listen(question(action))
            if text is None:
                return DialogOutcome(None, manager.turn, list(manager.learned))
            reading = lexicon.read_answer(text, action, values, rng)
            for act, obs in reading.observations:
                manager.observe(act, obs)
