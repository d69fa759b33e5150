"""Run-time parameters: ``#external param(Name, Value) : Body.`` set from outside.

A knowledge base declares what may be set at run time as externals
(``#external param(query, P) : predicate(P).``); the caller sets some of them
(``--set query=blue``, ``params={"query": "blue"}``) and every other one is
false.  Both the model compiler (:mod:`engine.compile.ground`) and the query
session (:class:`engine.asp.AspProgram` with ``parameters=``) read them the
same way, with the rewrite made here:

* the declaration becomes ``__kbsdm_decl(param(N, V)) :- Body.``, so the
  declared values are known after grounding (to check what was set);
* the atom becomes ``param(N, V) :- __kbsdm_decl(param(N, V)),
  __kbsdm_set(param(N, V)).``, with a ``__kbsdm_set`` fact per value set.

Parameters are therefore facts *before* grounding: rules that depend on an
unset one simplify away.  Left as free externals, they would make the
grounder build every combination the knowledge allows (the object KB's
query vectors over ten predicates took minutes and gigabytes).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import clingo
from clingo import ast

from engine.errors import EngineError, KBSyntaxError, UnknownName

__all__ = [
    "DECL",
    "SET",
    "Params",
    "declaration_rules",
    "is_parameter",
    "parameter_facts",
    "parameter_problems",
    "parameter_symbols",
]

#: The declared values: ``__kbsdm_decl(param(N, V))`` for every value the KB allows.
DECL = "__kbsdm_decl"
#: The values set by the caller: ``__kbsdm_set(param(N, V))``.
SET = "__kbsdm_set"

#: ``{"query": ["blue", "heavy"], "dataset": "sinapov14"}``.
Params = Mapping[str, str | Sequence[str]]


def is_parameter(stm: ast.AST) -> bool:
    """Whether the statement is ``#external param(N, V) [: Body].``."""
    if stm.ast_type != ast.ASTType.External:
        return False
    term = stm.atom.symbol
    return (
        term.ast_type == ast.ASTType.Function
        and term.name == "param"
        and len(term.arguments) == 2
    )


def declaration_rules(stm: ast.AST) -> list[ast.AST]:
    """The two rules that replace the ``#external`` statement ``stm`` (see above)."""
    loc = stm.location
    atom = stm.atom.symbol
    decl = ast.Rule(loc, _literal(loc, DECL, [atom]), list(stm.body))
    use = ast.Rule(
        loc,
        ast.Literal(loc, ast.Sign.NoSign, ast.SymbolicAtom(atom)),
        [_literal(loc, DECL, [atom]), _literal(loc, SET, [atom])],
    )
    return [decl, use]


def parameter_facts(set_params: Iterable[clingo.Symbol]) -> str:
    """Program text declaring the bookkeeping predicates and the values set."""
    lines = [f"#defined {DECL}/1.", f"#defined {SET}/1."]
    lines += [f"{SET}({p})." for p in set_params]
    return "\n".join(lines)


def parameter_symbols(params: Params) -> list[clingo.Symbol]:
    """``param(N, V)`` for every value set, in order.

    Raises
    ------
    EngineError
        A name or value is not a clingo term.
    """
    from engine.asp import check_text

    out: list[clingo.Symbol] = []
    for name, values in params.items():
        for value in [values] if isinstance(values, str) else values:
            text = f"param({name}, {value})"
            details: list[str] = []
            try:
                check_text(text, "<param>")
                term = clingo.parse_term(text, logger=lambda *_: None)
            except (KBSyntaxError, RuntimeError) as exc:
                if isinstance(exc, KBSyntaxError):
                    details.append(exc.message)
                raise EngineError(
                    f"cannot read `{_printable(name)}={_printable(value)}` as a parameter",
                    details=details,
                    hint="write NAME=VALUE with clingo terms, e.g. `track=knowledge`",
                ) from None
            out.append(term)
    return out


#: At most this many declared values are listed in a hint.
LISTED_VALUES = 20


def describe_values(values: Sequence[clingo.Symbol]) -> str:
    """The declared values of a parameter, short: integer runs as ``a..b``.

    ``report_stake`` declares 1..1000 (``param(report_stake, 1..1000)``); its
    hint listed all 1000 numbers on one line.  Names are listed in order, at
    most :data:`LISTED_VALUES` of them and then how many more there are.
    """
    numbers = [v for v in values if v.type == clingo.SymbolType.Number]
    parts: list[str] = []
    if numbers:
        nums = sorted({v.number for v in numbers})
        runs: list[str] = []
        start = prev = nums[0]
        for x in [*nums[1:], None]:
            if x is not None and x == prev + 1:
                prev = x
                continue
            runs.append(str(start) if start == prev else
                        f"{start}, {prev}" if prev == start + 1 else f"{start}..{prev}")
            if x is not None:
                start = prev = x
        parts = runs
    parts += [str(v) for v in values if v.type != clingo.SymbolType.Number]
    if len(parts) > LISTED_VALUES:
        return f"{', '.join(parts[:LISTED_VALUES])}, ... ({len(parts) - LISTED_VALUES} more)"
    return ", ".join(parts)


def parameter_problems(
    declared: Sequence[clingo.Symbol], set_params: Sequence[clingo.Symbol]
) -> list[UnknownName]:
    """One error per value set that the knowledge base does not declare."""
    from engine.errors import did_you_mean

    problems = []
    for sym in set_params:
        if sym in declared:
            continue
        name, value = sym.arguments
        same = [d for d in declared if d.name == "param" and d.arguments[0] == name]
        if same:
            values = [d.arguments[1] for d in same]
            # (a spelling hint for a name, against the declared names only:
            # `0` is not a misspelt `90`)
            names = [str(v) for v in values if v.type != clingo.SymbolType.Number]
            close = (None if value.type == clingo.SymbolType.Number or not names
                     else did_you_mean(str(value), names))
            problems.append(
                UnknownName(
                    f"parameter `{name}` cannot be `{value}`",
                    hint=close or f"declared values: {describe_values(values)}",
                )
            )
        else:
            names = sorted({str(d.arguments[0]) for d in declared if d.name == "param"})
            problems.append(
                UnknownName(
                    f"unknown parameter `{name}`",
                    hint=did_you_mean(str(name), names)
                    or (f"declared parameters: {', '.join(names)}" if names
                        else "the knowledge base declares no `#external param(Name, Value).`"),
                )
            )
    return problems


def _literal(loc: ast.Location, name: str, args: list[ast.AST]) -> ast.AST:
    return ast.Literal(
        loc, ast.Sign.NoSign, ast.SymbolicAtom(ast.Function(loc, name, args, 0))
    )


def _printable(text: str) -> str:
    """``text`` with undecodable bytes (surrogate escapes) shown as ``\\xNN``."""
    return "".join(
        f"\\x{ord(c) - 0xDC00:02x}" if 0xDC80 <= ord(c) <= 0xDCFF else c for c in text
    )
