"""What the .pomdp writer emits, checked as text (QA s17 formats report, findings 2 and 4).

pomdpsol (the C++ SARSOP) refused or aborted on files kbsdm wrote, although
kbsdm's own reader took them back, so a round trip alone could not catch it.
The expectations come from the format's reference parser, not from the writer:

* pomdp-solve's lexer (pomdp_spec.l, ``CheckReserved``, as built into SARSOP)
  turns 16 words into keywords wherever they appear, so they cannot be names;
  zmdp adds ``E``.  :data:`RESERVED` is copied from that lexer's table.
* pomdpsol aborts (decision-tree.c, ``dtGetInternal``) on a file with no ``R:`` line.
"""

from __future__ import annotations

import re

from engine.formats._common import model_differences
from engine.formats.cassandra import format_pomdp, parse_pomdp

#: pomdp_spec.l's reserved_str[] (pomdp-solve 5.x, as built into SARSOP), plus zmdp's E
RESERVED = ("discount", "values", "states", "actions", "observations", "T", "O", "R",
            "uniform", "identity", "reward", "cost", "start", "include", "exclude", "reset", "E")


# -- finding 2: reserved words of the Cassandra format ------------------------------------


def _declared(text: str, key: str) -> list[str]:
    return next(line.split()[1:] for line in text.splitlines() if line.startswith(key + ":"))


def test_reserved_words_are_not_written_as_names() -> None:
    states = " ".join(RESERVED)
    model = parse_pomdp(f"discount: 0.9\nstates: {states}\nactions: start reset\n"
                        "observations: uniform T\nT: * identity\nO: * uniform\n"
                        "R: start : start : * : * 1\n")
    assert model.states.labels == RESERVED  # (kbsdm reads them, pomdpsol does not)
    text = format_pomdp(model)
    names = _declared(text, "states") + _declared(text, "actions") + _declared(text, "observations")
    assert not set(names) & set(RESERVED)
    # every token after a statement's colon is a declared name, a number or `*`
    for line in text.splitlines():
        if line[:2] in ("T:", "O:", "R:"):
            for token in re.split(r"[\s:]+", line[2:].strip()):
                assert token not in RESERVED, line
    back = parse_pomdp(text)  # the #kbsdm header maps the names back
    assert back.states.labels == RESERVED
    assert back.actions.labels == ("start", "reset")
    assert back.observations.labels == ("uniform", "T")
    assert model_differences(back, model) == []


def test_a_renamed_reserved_word_does_not_take_another_label() -> None:
    model = parse_pomdp("discount: 0.9\nstates: start start_ x\nactions: a\nobservations: o\n"
                        "T: a identity\nO: a uniform\n")
    text = format_pomdp(model)
    names = _declared(text, "states")
    assert names[1:] == ["start_", "x"] and names[0] not in ("start", "start_", "x")
    assert parse_pomdp(text).states.labels == ("start", "start_", "x")


# -- finding 4: an all-zero reward -------------------------------------------------------------


def test_an_all_zero_reward_is_one_wildcard_r_line() -> None:
    model = parse_pomdp("discount: 0.9\nstates: 2\nactions: 2\nobservations: 2\n"
                        "T: * identity\nO: * uniform\nR: * : * : * : * 0\n")
    text = format_pomdp(model)
    assert [line for line in text.splitlines() if line.startswith("R:")] == ["R: * : * : * : * 0"]
    assert model_differences(parse_pomdp(text), model) == []


def test_a_nonzero_reward_writes_no_wildcard_line() -> None:
    model = parse_pomdp("discount: 0.9\nstates: 2\nactions: 2\nobservations: 2\n"
                        "T: * identity\nO: * uniform\nR: 1 : 0 : * : * 3\n")
    assert [line for line in format_pomdp(model).splitlines() if line.startswith("R:")] == [
        "R: 1 : 0 : * : * 3.0"]
