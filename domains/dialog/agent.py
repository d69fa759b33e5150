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

    ``report`` is the final ``report(T,I,R)`` label (None when the user left),
    ``learned`` the ``(sort, name)`` entities added to the KB.
    """

    report: str | None
    turns: int
    learned: list[tuple[str, str]] = field(default_factory=list)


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


def run_dialog(
    manager: DualTrackManager,
    listen: Listen,
    say: Say,
    rng: np.random.Generator,
) -> DialogOutcome:
    """Talk until the manager reports (or the user leaves).

    Never raises on what the user types: unreadable answers become random
    observations (the language model's noise), unusable names are asked again.
    """
    greeted = False
    while True:
        decision = manager.decide()
        lexicon = Lexicon(manager.settings.lexicon, manager.settings.fillers)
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
            prompt = _name_question(decision.sort)
            while True:
                text = listen(prompt)
                if text is None:
                    return DialogOutcome(None, manager.turn, list(manager.learned))
                name = lexicon.name(text, decision.sort)
                prompt = f"Sorry, what is the {decision.sort}'s name (one word)?"
                if name is None:
                    continue
                new = name not in manager.values(decision.sort)
                if new:
                    try:
                        validate_name(name)  # (the name itself: asked again, with the reason)
                    except EngineError as exc:
                        say(f"Sorry, I cannot use {name} as a name: {exc.message}.")
                        continue
                    # a new name goes into the knowledge base for good: heard right?
                    sure = _confirmed(listen, f"So the {decision.sort}'s name is {name}? (yes/no)",
                                      lexicon)
                    if sure is None:
                        return DialogOutcome(None, manager.turn, list(manager.learned))
                    if not sure:
                        continue
                # (an error writing the KB, e.g. a learned.lp kbsdm did not write,
                # ends the dialog with it: asking again could never succeed)
                added = manager.augment(decision.sort, name)
                say(f"Thanks, I will remember {name}." if added else f"I see, {name}.")
                break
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
