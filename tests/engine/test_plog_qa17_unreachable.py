"""A context left out of the checks as unreachable still gives its attribute a value (review 17).

fb805e3 let overlapping or ill-summed pr-atoms stand in a context no possible
world has, but dropped that context from the translation: the attribute then
had no value there, so constraints on its value no longer removed the worlds
that made the context impossible (P(p=x) 0.5 instead of 0).  The reference is
the repository's own brute-force enumerator of possible worlds.
"""

from __future__ import annotations

import sys
from fractions import Fraction
from pathlib import Path

import pytest

from engine.plog import parse_plog, parse_query

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_plog_bruteforce import exact_query  # noqa: E402

HEAD = """
s = {x, y}. p : s. [rp] random(p).
t = {v1, v2}. a : t. [ra] random(a).
"""
TAIL = """
:- p = x, a = v1.
:- p = x, a = v2.
"""
PROGRAMS = {
    "overlap": "[ra] pr(a = v1 | p = x) = 7/10.\n[ra] pr(a = v1 | p = x) = 6/10.\n",
    "sum": "[ra] pr(a = v1 | p = x) = 7/10.\n[ra] pr(a = v2 | p = x) = 6/10.\n",
}


@pytest.mark.parametrize("name", sorted(PROGRAMS))
@pytest.mark.parametrize(("query", "expected"), [
    ("P(p=x)", Fraction(0)), ("P(p=y)", Fraction(1)),
    ("P(a=v1)", Fraction(1, 2)), ("P(a=v1 | p=y)", Fraction(1, 2)),
])
def test_constraints_still_remove_the_context(name: str, query: str, expected: Fraction) -> None:
    program = parse_plog(HEAD + PROGRAMS[name] + TAIL)
    compiled = program.compile()
    q = parse_query(query)
    assert exact_query(program, q) == expected  # (the enumerator agrees with the hand count)
    assert compiled.probability(q) == pytest.approx(float(expected), abs=1e-12)
    marginal = compiled.marginal("a", no_value=True)
    assert sum(marginal.values()) == pytest.approx(1.0)
