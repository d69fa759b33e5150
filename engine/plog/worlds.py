"""Can a context occur in some possible world?  (clingo over the P-log rules.)

The pr-atom checks of :mod:`.program` enumerate the joint values of an
attribute's parents; some of those contexts occur in no possible world, e.g.
``weekend=yes, day=mon`` when ``weekend`` is derived from ``day``, or a
context where the attribute's random selection rule does not apply.  P-log
(Baral, Gelfond & Rushton 2009) refuses overlapping pr-atoms, or pr-atoms
summing above 1, only where some possible world has them together with the
random rule's body.  :class:`Worlds` answers that question with clingo: the
possible worlds of a P-log program are the answer sets of its rules, with
each random selection rule ``[r] random(a) :- B.`` read as the choice
``1 { av(a, v) : v } 1 :- B.``, its constraints, its program-level
``obs``/``do`` and the uniqueness of attribute values.  Probabilities do not
matter for what is possible.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from engine.plog.syntax import AttrAtom, Body, Condition, Literal, PredAtom, RandomRule, Rule

__all__ = ["Worlds"]

#: A context: parent key (("attr", name) or ("pred", atom text)) -> its value
#: (None: the attribute has no value; "true"/"false" for atoms).
Context = Iterable[tuple[tuple[str, str], str | None]]


def _q(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


class Worlds:
    """The possible worlds of a P-log program (under interventions ``do``), for
    :meth:`possible` questions.  Grounded once, on the first question."""

    def __init__(
        self,
        sorts: Mapping[str, tuple[str, ...]],
        attributes: Mapping[str, str],
        random_rules: Mapping[str, RandomRule],
        rules: Sequence[Rule],
        conditions: Sequence[Condition],
        do: Mapping[str, str] | None = None,
    ) -> None:
        self._sorts = sorts
        self._attributes = attributes
        self._random_rules = random_rules
        self._rules = rules
        self._conditions = conditions
        self._do = {c.atom.attr: c.atom.value for c in conditions if c.kind == "do"}
        self._do.update(do or {})
        self._ctl: object | None = None
        self._atoms: set[object] = set()

    # ----------------------------------------------------------- the program
    def _lit(self, lit: Literal, ne: set[tuple[str, str]]) -> str:
        a = lit.atom
        if isinstance(a, AttrAtom):
            if a.negated:
                ne.add((a.attr, a.value))
                text = f"ne({_q(a.attr)},{_q(a.value)})"
            else:
                text = f"av({_q(a.attr)},{_q(a.value)})"
        else:
            text = f"up({_q(str(a))})"
        return f"not {text}" if lit.naf else text

    def _body(self, body: Body, ne: set[tuple[str, str]]) -> str:
        parts = [self._lit(b, ne) for b in body]
        return f" :- {', '.join(parts)}" if parts else ""

    def program(self) -> str:
        """The ASP text (for inspection)."""
        ne: set[tuple[str, str]] = set()
        lines: list[str] = []
        for sort, values in self._sorts.items():
            for v in values:
                lines.append(f"up({_q(str(PredAtom(sort, (v,), None)))}).")  # type: ignore[arg-type]
        for attr in self._attributes:
            if attr in self._do:
                lines.append(f"av({_q(attr)},{_q(self._do[attr])}).")
                continue
            rr = self._random_rules.get(attr)
            if rr is not None:
                choices = "; ".join(
                    f"av({_q(attr)},{_q(v)})" for v in self._sorts[self._attributes[attr]]
                )
                lines.append(f"1 {{ {choices} }} 1{self._body(rr.body, ne)}.")
        for rule in self._rules:
            body = self._body(rule.body, ne)
            if rule.head is None:
                lines.append(f":-{body[3:]}." if body else ":- #true.")
            elif isinstance(rule.head, AttrAtom):
                if rule.head.attr in self._do:
                    continue  # do(a=v) cuts the rules that give `a` a value
                lines.append(f"av({_q(rule.head.attr)},{_q(rule.head.value)}){body}.")
            else:
                lines.append(f"up({_q(str(rule.head))}){body}.")
        for c in self._conditions:
            if c.kind == "obs":
                lines.append(f":- not {self._lit(Literal(c.atom), ne)}.")
        lines.append(":- av(A,X), av(A,Y), X != Y.")
        lines.append("has(A) :- av(A,_).")
        for attr, v in sorted(ne):
            lines.append(f"ne({_q(attr)},{_q(v)}) :- av({_q(attr)},X), X != {_q(v)}.")
        return "\n".join(lines) + "\n"

    def _control(self):  # type: ignore[no-untyped-def]
        if self._ctl is None:
            import clingo

            ctl = clingo.Control(["--models=1", "--warn=none"])
            ctl.add("base", [], self.program())
            ctl.ground([("base", [])])
            self._atoms = {a.symbol for a in ctl.symbolic_atoms}
            self._ctl = ctl
        return self._ctl

    # ------------------------------------------------------------ questions
    def possible(self, context: Context, body: Body = ()) -> bool:
        """Is there a possible world where every parent has its context value
        and every literal of ``body`` holds?"""
        import clingo

        ctl = self._control()
        wanted: list[tuple[object, bool]] = []
        for (kind, name), value in context:
            if kind == "pred":
                wanted.append((clingo.Function("up", [clingo.String(name)]),
                               value == "true"))
            elif value is None:
                wanted.append((clingo.Function("has", [clingo.String(name)]), False))
            else:
                wanted.append((clingo.Function(
                    "av", [clingo.String(name), clingo.String(value)]), True))
        for lit in body:
            a = lit.atom
            if isinstance(a, AttrAtom):
                sym = clingo.Function(
                    "ne" if a.negated else "av", [clingo.String(a.attr), clingo.String(a.value)]
                )
            else:
                sym = clingo.Function("up", [clingo.String(str(a))])
            wanted.append((sym, not lit.naf))
        assumptions = []
        for sym, truth in wanted:
            if sym not in self._atoms:  # (not in the ground program: always false)
                if truth:
                    return False
                continue
            assumptions.append((sym, truth))
        result = ctl.solve(assumptions=assumptions)  # type: ignore[attr-defined]
        return bool(result.satisfiable)
