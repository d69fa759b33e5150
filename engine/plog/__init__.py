"""P-log front end: parse P-log 1.0 programs, compile them to ProbLog, answer queries.

A P-log program declares sorts (``time = {morning, afternoon}.``), attributes
(``currenttime : time.``, or with parameters ``light : room -> yesno.``),
random selection rules (``[rt] random(currenttime).``) and probability atoms
(``[rt] pr(currenttime=morning | identity=student) = 15/100.``), plus ordinary
rules, constraints (``:- a = x, b = y.``), ``#domain`` declarations, program-level
``obs``/``do`` and queries
(``?{intention=interested} | obs(currenttime=morning), do(x=y).``).

Semantics are P-log's: mass not given by pr-atoms is shared equally by the other
values (principle of indifference), an attribute without pr-atoms is uniform,
constraints renormalise over the remaining worlds, ``do(a=v)`` cuts the rules
that give ``a`` a value, and ``a != v`` (in bodies and observations alike) is
P-log's strong negation: ``a`` has a value and it is not ``v``.  Evidence of
probability zero, an observation against an intervention included, and two
``do`` of one attribute with different values are errors.  Overlapping
pr-atoms for one ``attr=value`` and pr-atoms that sum above 1, or below 1 with
a pr-atom for every value (the program would not be unitary), in a context
that some possible world has with the random rule's body (asked of clingo,
:mod:`.worlds`), are errors, and
so is a dependency cycle through a random attribute (``x`` conditioned on ``y`` and ``y`` on ``x``): the ProbLog
translation needs those dependencies acyclic.  Every independent problem is
found (:func:`check_plog` lists them; ``docs/kb-language.md``, section P-log).

Stages: :mod:`.syntax` (parser), :mod:`.ground` (parameters and variables),
:mod:`.program` (checks, pr-atom tables), :mod:`.translate` (ProbLog text),
:mod:`.circuit` and :mod:`.compiled` (ProbLog compiles a d-DNNF once; it is
evaluated as a numpy arithmetic circuit for many evidence sets at once).

Examples
--------
>>> prog = parse_plog('''
... s = {a, b}.  x : s.  [r] random(x).  [r] pr(x=a) = 1/4.
... ''')
>>> round(prog.compile().probability(parse_query("P(x=b)")), 6)
0.75
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from engine.plog.compiled import CompiledPlog
from engine.errors import EngineError
from engine.plog.program import (
    PlogProgram,
    PlogQuery,
    all_problems,
    build_program,
    query_from_stmt,
)
from engine.plog.syntax import parse_query_statement, parse_statements

__all__ = [
    "CompiledPlog",
    "PlogProgram",
    "PlogQuery",
    "all_problems",
    "check_plog",
    "load_plog",
    "parse_plog",
    "parse_query",
]


def parse_plog(text: str, path: str = "<string>") -> PlogProgram:
    """Parse and check one P-log program given as text.

    Parameters
    ----------
    text
        The program.
    path
        The name used in diagnostics (``path:line:col: error: ...``).

    Raises
    ------
    KBSyntaxError
        The text does not fit the P-log grammar.
    KnowledgeError
        A semantic problem (unknown sort, probabilities above 1, overlapping pr-atoms).
    """
    return build_program(parse_statements(text, path), [path])


def load_plog(paths: Sequence[str | Path]) -> PlogProgram:
    """Load several P-log files as one program (sorts and attributes are shared).

    Raises
    ------
    KBSyntaxError
        A file is not UTF-8 (at its first bad byte) or does not parse.
    KnowledgeError
        A semantic problem, as for :func:`parse_plog`.

    Every problem is found: the error raised is the first, with the others
    after it (see :func:`check_plog`).
    """
    from engine.knowledge import read_text
    from engine.plog.program import first_of

    statements = []
    names = []
    errors: list[EngineError] = []
    for p in paths:
        name = str(p)
        try:  # (the first syntax error of each file: they are independent)
            statements += parse_statements(read_text(p), name)
        except EngineError as exc:
            errors.append(exc)
        names.append(name)
    if errors:
        raise first_of(errors)
    return build_program(statements, names)


def check_plog(paths: Sequence[str | Path]) -> list[EngineError]:
    """Every problem of the P-log files ``paths`` (empty: they load).

    :func:`load_plog` raises the first problem, carrying the others; this lists
    them all (what ``kbsdm check`` prints): the first syntax error of each file,
    or else every independent semantic problem (sums of different contexts,
    overlaps, unknown names of different statements, ...).  A program that
    loads is compiled too, as every query compiles it: a cycle through
    ``not`` that ProbLog refuses, and a program whose constraints and
    observations leave no possible world, are problems as well (``check``
    said "ok" of programs every query refused).
    """
    try:
        program = load_plog(paths)
        program.compile().check_worlds()
    except EngineError as exc:
        return all_problems(exc)
    return []


def parse_query(text: str) -> PlogQuery:
    """Parse ``P(a=v | b=w, do(c=x))`` or ``?{a=v} | obs(b=w), do(c=x).``

    Names are checked against a program only when the query is evaluated.

    Raises
    ------
    KBSyntaxError
        The text is not a query.
    """
    return query_from_stmt(parse_query_statement(text))
