"""Translate a checked P-log program into a ProbLog program.

The encoding (``docs`` of :mod:`engine.plog`):

- attribute ``a`` with value ``v`` is the ProbLog atom ``av_a(v)``; a user
  predicate ``p(c)`` is ``up_p(c)``.  The prefixes keep every generated name
  away from ProbLog builtins and directives, and nothing from the user's text is
  copied except checked names and constants.
- a random attribute becomes one annotated disjunction per context row of its
  table (:class:`engine.plog.program.AttrTable`), with the row's parent values
  as the body, so that exactly one P-log pr-atom set applies per world (ProbLog
  would otherwise combine overlapping ADs by noisy-or).
- constraints, program-level ``obs`` and attribute uniqueness become
  ``aux_violated``, which is always conditioned false; that is P-log's
  renormalisation over the consistent possible worlds.  ``a != v`` (in a body
  or in ``obs``) is ``aux_ne_a(v)``: ``a`` has a value and it is not ``v``.
- ``do(a=v)`` removes every rule that gives ``a`` a value (its random selection
  rule and any ``a = w :- ...`` rule: Pearl's surgery) and adds ``av_a(v).``
- every attribute value is ``query``'d and declared ``evidence(..., none)`` so
  that it can be observed at evaluation time; so is ``aux_has_a`` ("``a`` has
  a value") of every attribute that may have none, so that ``obs(a != v)`` is
  two weight masks (``aux_has_a`` true, ``av_a(v)`` false).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from fractions import Fraction

from engine.plog.program import PlogProgram
from engine.plog.syntax import AttrAtom, Body, Literal, PredAtom

__all__ = ["VIOLATED", "atom_name", "has_name", "partial_attributes", "to_problog"]

VIOLATED = "aux_violated"


def _call(prefix: str, attr: str, *extra: str) -> str:
    """``prefix`` + the attribute term, with ``extra`` arguments appended.

    ``_call("av_", "a", "v")`` is ``av_a(v)``; ``_call("av_", "a(x)", "v")`` is
    ``av_a(x, v)``; ``_call("aux_has_", "a")`` is ``aux_has_a``.
    """
    if "(" in attr:
        base, inner = attr[: attr.index("(")], attr[attr.index("(") + 1 : -1]
        args = [inner, *extra]
    else:
        base, args = attr, list(extra)
    return f"{prefix}{base}({', '.join(args)})" if args else f"{prefix}{base}"


def atom_name(attr: str, value: str) -> str:
    """The ProbLog atom of ``attr=value``: ``av_a(v)``, or ``av_a(x, v)`` for ``a(x)``."""
    return _call("av_", attr, value)


def has_name(attr: str) -> str:
    """The ProbLog atom "``attr`` has a value": ``aux_has_a``, or ``aux_has_a(x)``."""
    return _call("aux_has_", attr)


def partial_attributes(program: PlogProgram, do: Mapping[str, str]) -> list[str]:
    """The attributes that may have no value in a world under the interventions
    ``do``: all but those set by ``do`` and those with a random selection rule
    without a body."""
    return [
        a for a in program.attributes
        if a not in do and (a not in program.random_rules or program.random_rules[a].body)
    ]


def _pred(atom: PredAtom) -> str:
    return f"up_{atom.name}({', '.join(atom.args)})" if atom.args else f"up_{atom.name}"


def _prob(p: Fraction) -> str:
    return str(p.numerator) if p.denominator == 1 else f"{p.numerator}/{p.denominator}"


class _Emitter:
    def __init__(self) -> None:
        self.lines: list[str] = []
        self.ne: set[tuple[str, str]] = set()
        self.has: set[str] = set()
        self.heads: set[str] = set()

    def lit(self, lit: Literal) -> str:
        a = lit.atom
        if isinstance(a, AttrAtom):
            if a.negated:
                self.ne.add((a.attr, a.value))
                text = _call("aux_ne_", a.attr, a.value)
            else:
                text = atom_name(a.attr, a.value)
        else:
            text = _pred(a)
        return f"\\+{text}" if lit.naf else text

    def body(self, body: Iterable[str]) -> str:
        parts = list(body)
        return f" :- {', '.join(parts)}" if parts else ""

    def emit(self, line: str, head: str | None = None) -> None:
        self.lines.append(line)
        if head is not None:
            self.heads.add(head)


def to_problog(
    program: PlogProgram,
    do: Mapping[str, str] | None = None,
    evidence: Mapping[tuple[str, str], bool] | None = None,
    queries: Iterable[tuple[str, str]] | None = None,
    declare_evidence: bool = True,
) -> str:
    """Return the ProbLog text of ``program`` under the interventions ``do``.

    Parameters
    ----------
    program
        A checked program.
    do
        ``attr -> value`` interventions (merged over the program's own ``do``).
    evidence
        ``(attr, value) -> bool`` written into the text as ``evidence(.., true|false)``
        (the recompile-per-query path); left out, values are declared switchable.
    queries
        Pairs to query; all attribute values by default.
    declare_evidence
        Declare every attribute value ``evidence(.., none)`` (needed to observe
        them at evaluation time).
    """
    interventions = {c.atom.attr: c.atom.value for c in program.conditions if c.kind == "do"}
    interventions.update(do or {})
    em = _Emitter()
    em.emit("% generated from " + ", ".join(program.paths or ("<string>",)))
    constraints: list[str] = []

    for attr in program.attributes:
        if attr in interventions:
            a = atom_name(attr, interventions[attr])
            em.emit(f"{a}.", a)
            continue
        table = program.tables.get(attr)
        if table is None:
            continue
        rr = program.random_rules[attr]
        rbody = [em.lit(b) for b in rr.body]
        for row in table.rows:
            ctx = []
            for key, val in row.context:
                if key[0] == "pred":
                    name = "up_" + key[1]
                    ctx.append(name if val == "true" else f"\\+{name}")
                elif val is None:
                    em.has.add(key[1])
                    ctx.append("\\+" + _call("aux_has_", key[1]))
                else:
                    ctx.append(atom_name(key[1], val))
            body = em.body([*ctx, *rbody])
            if row.probs:
                heads = "; ".join(f"{_prob(p)}::{atom_name(attr, v)}" for v, p in row.probs)
                em.emit(f"{heads}{body}.")
                em.heads.update(atom_name(attr, v) for v, _ in row.probs)

    for rule in program.rules:
        body = [em.lit(b) for b in rule.body]
        if rule.head is None:
            constraints.append(f"{VIOLATED}{em.body(body)}.")
        elif isinstance(rule.head, AttrAtom):
            if rule.head.attr in interventions:
                continue  # do(a=v) cuts every rule that gives `a` a value
            h = atom_name(rule.head.attr, rule.head.value)
            em.emit(f"{h}{em.body(body)}.", h)
        else:
            h = _pred(rule.head)
            em.emit(f"{h}{em.body(body)}.", h)

    derived = {r.head.attr for r in program.rules if isinstance(r.head, AttrAtom)}
    for attr in program.attributes:
        if attr in derived:
            x, y = _call("av_", attr, "X"), _call("av_", attr, "Y")
            constraints.append(f"{VIOLATED} :- {x}, {y}, X \\= Y.")
    for c in program.conditions:
        if c.kind == "obs":
            # obs(a != v): `a` has a value other than v (P-log's strong negation,
            # as in rule bodies), so a world where `a` has no value violates it too
            lit = em.lit(Literal(c.atom))
            constraints.append(f"{VIOLATED} :- \\+{lit}.")

    # sort membership atoms such as `time(morning)` are facts, when used
    used = _referenced(program)
    used_preds = {u.split("(")[0] for u in used}
    for sort, vals in program.sorts.items():
        if f"up_{sort}" in used_preds:
            for v in vals:
                em.emit(f"up_{sort}({v}).", f"up_{sort}({v})")

    for attr, v in sorted(em.ne):
        em.emit(f"{_call('aux_ne_', attr, v)} :- {_call('av_', attr, 'X')}, X \\= {v}.")
    if declare_evidence and not evidence:
        # an observation `a != v` of an attribute that may have no value is
        # "aux_has_a is true and av_a(v) is false": two weight masks
        em.has.update(partial_attributes(program, interventions))
    for attr in sorted(em.has):
        em.emit(f"{_call('aux_has_', attr)} :- {_call('av_', attr, '_')}.")
    em.lines.extend(constraints)

    # Anything referenced but never defined is declared false (ProbLog would raise
    # an unknown-clause error); a 0-probability fact keeps the atom well-defined.
    for name in sorted(used - em.heads):
        em.emit(f"0::{name}.")
    if constraints:
        em.emit(f"evidence({VIOLATED}, false).")

    pairs = list(queries) if queries is not None else [
        (a, v) for a in program.attributes for v in program.values(a)
    ]
    for a, v in pairs:
        em.emit(f"query({atom_name(a, v)}).")
    if evidence:
        for (a, v), val in evidence.items():
            em.emit(f"evidence({atom_name(a, v)}, {'true' if val else 'false'}).")
    elif declare_evidence:
        for a in program.attributes:
            for v in program.values(a):
                em.emit(f"evidence({atom_name(a, v)}, none).")
        for a in partial_attributes(program, interventions):
            em.emit(f"evidence({has_name(a)}, none).")
    return "\n".join(em.lines) + "\n"


def _referenced(program: PlogProgram) -> set[str]:
    """Every ProbLog atom name the translation can mention."""
    out = {atom_name(a, v) for a in program.attributes for v in program.values(a)}
    bodies: list[Body] = [r.body for r in program.rules]
    bodies += [p.body for p in program.pr_atoms]
    bodies += [r.body for r in program.random_rules.values()]
    for body in bodies:
        for lit in body:
            if isinstance(lit.atom, PredAtom):
                out.add(_pred(lit.atom))
    return out

