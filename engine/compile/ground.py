"""Ground a model knowledge base once, keeping the state tests as conditions.

The state atoms ``holds(F, V)`` (and ``holds(S)`` for a special state) are
declared ``#external`` by ``kb/lib/pomdp.lp``, so gringo grounds the whole KB
once and leaves every test of the state in the bodies of the ground rules as
an undecided literal.  A :class:`clingo.Observer` records those rules; the
truth of any atom in any state is then a boolean mask over the state table,
computed by :class:`Conditions` with numpy (one pass over the rules, never a
solver call per state).

Two rewrites make the ground program traceable:

* every rule whose head is a reserved model predicate gets one more body
  literal ``__kbsdm_src(ID)`` (an external that the evaluator treats as true),
  so each ground rule remembers the file and line it came from;
* every ``#external A : Body.`` of the KB becomes a *run-time parameter*: it
  is true exactly when the caller sets it (``--set Name=Value`` sets
  ``param(Name, Value)``), and false otherwise.  Parameters are facts before
  grounding, so they simplify the program like any other fact.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import clingo
import numpy as np
import numpy.typing as npt
from clingo import ast

from engine.asp import as_the_author_sees, check_file, clingo_span, parse_message
from engine.errors import (
    KBContractError,
    KBGroundingError,
    KBSyntaxError,
    KnowledgeError,
    Note,
    SourceSpan,
)
from engine.parameters import DECL, declaration_rules, parameter_facts, parameter_symbols

__all__ = ["Conditions", "GroundProgram", "GroundRule", "ground_program"]

BoolArray = npt.NDArray[np.bool_]
#: A condition: a constant (True / False) or one boolean per state.
Mask = bool | BoolArray

SRC = "__kbsdm_src"

#: Reserved predicates whose rules are tagged with their source location.
TAGGED: frozenset[tuple[str, int]] = frozenset(
    {
        ("legal", 1), ("illegal_reward", 1), ("random", 2), ("pr", 4),
        ("goto", 2), ("terminates", 1), ("observes", 2), ("pr_obs", 3),
        ("reward", 2), ("initial", 1), ("initial", 2), ("initial", 3),
        ("discount", 1),
    }
)

#: Reserved declarations; their lifted heads are remembered to cite them.
DECLARATIONS: frozenset[tuple[str, int]] = frozenset(
    {
        ("factor", 1), ("value", 2), ("factor_order", 2), ("value_order", 3), ("observable", 1),
        ("special", 1), ("terminal", 1), ("action", 1), ("observation", 1),
    }
)


@dataclass(frozen=True, slots=True)
class GroundRule:
    """One ground rule: head atoms, body literals (signed atom ids), sources."""

    head: tuple[int, ...]
    body: tuple[int, ...]
    sources: tuple[int, ...]
    choice: bool = False
    #: For weight rules: (lower bound, weights aligned with body), else None.
    weights: tuple[int, tuple[int, ...]] | None = None


@dataclass(frozen=True, slots=True)
class HoldsRef:
    """A ``holds(F, V)`` literal written in a file (checked against the factors)."""

    factor: clingo.Symbol
    value: clingo.Symbol | None
    span: SourceSpan
    #: ``holds(S)``: ``factor`` is the special state's name.
    special: bool = False


@dataclass(frozen=True, slots=True)
class LiftedHead:
    """The head of a declaration rule as written (to find where a name is declared)."""

    name: str
    arguments: tuple[ast.AST, ...]
    span: SourceSpan
    #: An element of a choice rule's head (``{ x }.``).
    choice: bool = False


@dataclass
class GroundProgram:
    """The observed ground program and what is needed to interpret it."""

    rules: list[GroundRule]
    control: clingo.Control
    externals: dict[int, bool]
    sources: dict[int, SourceSpan]
    holds_refs: list[HoldsRef]
    heads: list[LiftedHead]
    declared_params: list[clingo.Symbol]
    set_params: list[clingo.Symbol]
    #: Every rule head of the KB's files, as written (:meth:`rule_at`).
    rule_heads: list[LiftedHead] = field(default_factory=list)
    #: Predicates defined but never tested whose name is close to a reserved
    #: one of the same arity, or is a reserved name with another arity:
    #: (name, arity, where, the reserved ``name/arity`` meant, or two joined by ``or``).
    suspects: list[tuple[str, int, SourceSpan, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    #: Where each choice rule of the KB's files is written: each is an error
    #: (``check_choices``); the evaluator then leaves their heads false.
    choices: list[SourceSpan] = field(default_factory=list)
    #: ``holds/N`` literals of another arity than 1 and 2: (N, where).
    bad_holds: list[tuple[int, SourceSpan]] = field(default_factory=list)
    _by_head: dict[int, list[int]] | None = None
    _signature: dict[tuple[str, int], list[tuple[clingo.Symbol, int]]] = field(default_factory=dict)
    _symbols: dict[int, clingo.Symbol] | None = None

    def by_head(self) -> dict[int, list[int]]:
        """Rule indices per head atom."""
        if self._by_head is None:
            table: dict[int, list[int]] = {}
            for i, rule in enumerate(self.rules):
                for h in rule.head:
                    table.setdefault(h, []).append(i)
            self._by_head = table
        return self._by_head

    def atoms(self, name: str, arity: int) -> list[tuple[clingo.Symbol, int]]:
        """Ground atoms ``name/arity`` that can be true, as (symbol, atom id)."""
        key = (name, arity)
        if key not in self._signature:
            self._signature[key] = [
                (sa.symbol, sa.literal)
                for sa in self.control.symbolic_atoms.by_signature(name, arity)
            ]
        return self._signature[key]

    def literal(self, symbol: clingo.Symbol) -> int | None:
        """The atom id of ``symbol``, or None when it cannot be true."""
        sa = self.control.symbolic_atoms[symbol]
        return None if sa is None else sa.literal

    @property
    def symbols(self) -> dict[int, clingo.Symbol]:
        """Symbol of every atom id (built on first use: it is slow)."""
        if self._symbols is None:
            self._symbols = {sa.literal: sa.symbol for sa in self.control.symbolic_atoms}
        return self._symbols

    def spans_of(self, atom: int) -> tuple[SourceSpan, ...]:
        """Source spans of the tagged rules that derive ``atom``."""
        out: list[SourceSpan] = []
        for i in self.by_head().get(atom, ()):
            for src in self.rules[i].sources:
                span = self.sources[src]
                if span not in out:
                    out.append(span)
        return tuple(out)

    def declared_at(self, name: str, symbol: clingo.Symbol) -> SourceSpan | None:
        """Where the declaration ``name(symbol)`` is written, best effort."""
        fallback = None
        for head in self.heads:
            if head.name != name:
                continue
            if fallback is None:
                fallback = head.span
            if head.arguments and _matches(head.arguments[0], symbol):
                return head.span
        return fallback

    def declared_atom(self, atom: clingo.Symbol) -> SourceSpan | None:
        """Where a rule that can derive the declaration ``atom`` is written."""
        return _head_for(self.heads, atom)

    def rule_at(self, atom: int, *, choice: bool = False) -> SourceSpan | None:
        """Where a rule of a KB file that can derive the ground ``atom`` is written
        (``choice``: a choice rule)."""
        symbol = self.symbols.get(abs(atom))
        heads = [h for h in self.rule_heads if h.choice] if choice else self.rule_heads
        return None if symbol is None else _head_for(heads, symbol, fallback=False)

    def render_literal(self, lit: int) -> str:
        sym = self.symbols.get(abs(lit))
        text = str(sym) if sym is not None else f"#aux({abs(lit)})"
        return text if lit > 0 else f"not {text}"


def _head_for(
    heads: Sequence[LiftedHead], atom: clingo.Symbol, *, fallback: bool = True
) -> SourceSpan | None:
    """The first head that can produce ``atom``; else (``fallback``) the first of its name."""
    first = None
    for head in heads:
        if head.name != atom.name or len(head.arguments) != len(atom.arguments):
            continue
        if first is None:
            first = head.span
        if all(_matches(t, s) for t, s in zip(head.arguments, atom.arguments, strict=True)):
            return head.span
    return first if fallback else None


def _matches(term: ast.AST, symbol: clingo.Symbol) -> bool:
    """Whether a lifted head term can produce ``symbol`` (variables match all)."""
    kind = term.ast_type
    if kind == ast.ASTType.Variable:
        return True
    if kind == ast.ASTType.SymbolicTerm:
        return term.symbol == symbol
    if kind == ast.ASTType.Function:
        return (
            symbol.type == clingo.SymbolType.Function
            and symbol.name == term.name
            and len(symbol.arguments) == len(term.arguments)
            and all(_matches(t, s) for t, s in zip(term.arguments, symbol.arguments, strict=True))
        )
    if kind == ast.ASTType.Pool:  # `value(f, (a; b))`: one of the alternatives
        return any(_matches(t, symbol) for t in term.arguments)
    if kind == ast.ASTType.Interval and all(
        t.ast_type == ast.ASTType.SymbolicTerm and t.symbol.type == clingo.SymbolType.Number
        for t in (term.left, term.right)
    ):
        return (symbol.type == clingo.SymbolType.Number
                and term.left.symbol.number <= symbol.number <= term.right.symbol.number)
    return True  # arithmetic and the like: do not try to be clever


class _Observer:
    """Collects the ground rules gringo passes to the solver."""

    def __init__(self) -> None:
        self.rules: list[tuple[bool, tuple[int, ...], tuple[int, ...]]] = []
        self.weight_rules: list[tuple[bool, tuple[int, ...], int, tuple[tuple[int, int], ...]]] = []
        self.externals: dict[int, bool] = {}

    def rule(self, choice: bool, head: Sequence[int], body: Sequence[int]) -> None:
        self.rules.append((choice, tuple(head), tuple(body)))

    def weight_rule(
        self, choice: bool, head: Sequence[int], lower_bound: int, body: Sequence[tuple[int, int]]
    ) -> None:
        self.weight_rules.append((choice, tuple(head), lower_bound, tuple(body)))

    def external(self, atom: int, value: clingo.TruthValue) -> None:
        self.externals[atom] = value == clingo.TruthValue.True_


def _location_span(loc: ast.Location) -> SourceSpan:
    b, e = loc.begin, loc.end
    return clingo_span(b.filename, b.line, b.column, e.line, e.column)


def _walk(node: ast.AST, visit: Callable[[ast.AST], None]) -> None:
    visit(node)
    for key in node.child_keys:
        child = getattr(node, key)
        if isinstance(child, ast.AST):
            _walk(child, visit)
        elif isinstance(child, (list, tuple)) or (
            child is not None and not isinstance(child, (str, int)) and hasattr(child, "__iter__")
        ):
            for item in child:
                if isinstance(item, ast.AST):
                    _walk(item, visit)


def _head_functions(stm: ast.AST) -> list[ast.AST]:
    """The atoms a normal rule's head can derive: one, or each alternative of a
    pool (``p(1;2) :- q.`` derives ``p(1)`` and ``p(2)``)."""
    head = stm.head
    if head.ast_type != ast.ASTType.Literal or head.sign != ast.Sign.NoSign:
        return []
    atom = head.atom
    if atom.ast_type != ast.ASTType.SymbolicAtom:
        return []
    return _functions(atom.symbol)


def _functions(term: ast.AST) -> list[ast.AST]:
    if term.ast_type == ast.ASTType.Pool:
        return [f for t in term.arguments for f in _functions(t)]
    if term.ast_type == ast.ASTType.Function and not term.external:
        return [term]
    if term.ast_type == ast.ASTType.SymbolicTerm and term.symbol.type == clingo.SymbolType.Function:
        return [term]
    return []


def _lifted(term: ast.AST, span: SourceSpan, choice: bool = False) -> LiftedHead:
    name, _ = _name_arity(term)
    args = tuple(term.arguments) if term.ast_type == ast.ASTType.Function else tuple(
        ast.SymbolicTerm(term.location, a) for a in term.symbol.arguments
    )
    return LiftedHead(name, args, span, choice)


def _lifted_heads(stm: ast.AST) -> list[LiftedHead]:
    """The atoms a rule's head can derive, as written: its atom, or a choice's elements."""
    span = _location_span(stm.location)
    heads = _head_functions(stm)
    if heads:
        return [_lifted(head, span) for head in heads]
    out = []
    if stm.head.ast_type in (ast.ASTType.Aggregate, ast.ASTType.HeadAggregate):
        for element in stm.head.elements:
            literal = element.literal if stm.head.ast_type == ast.ASTType.Aggregate else (
                element.condition.literal)
            atom = literal.atom
            if atom.ast_type == ast.ASTType.SymbolicAtom:
                out += [_lifted(term, span, choice=True) for term in _functions(atom.symbol)]
    return out


def _name_arity(term: ast.AST) -> tuple[str, int]:
    if term.ast_type == ast.ASTType.Function:
        return term.name, len(term.arguments)
    return term.symbol.name, len(term.symbol.arguments)


def _literal(loc: ast.Location, name: str, args: list[ast.AST]) -> ast.AST:
    return ast.Literal(
        loc, ast.Sign.NoSign, ast.SymbolicAtom(ast.Function(loc, name, args, 0))
    )


class _Rewriter:
    """The two rewrites of the module docstring, plus bookkeeping."""

    def __init__(self, lib_files: set[str]) -> None:
        self.lib_files = lib_files
        self.sources: dict[int, SourceSpan] = {}
        self.holds_refs: list[HoldsRef] = []
        self.heads: list[LiftedHead] = []
        self.scripts: list[SourceSpan] = []
        #: Rules with a disjunctive head (``a ; b.``, ``a : b.``), refused.
        self.disjunctions: list[SourceSpan] = []
        #: Choice rules (``{ a }.``, ``1 { p(X) : q(X) } 1.``), reported.
        self.choices: list[SourceSpan] = []
        #: First head location of each predicate defined in a KB file.
        self.defined: dict[tuple[str, int], SourceSpan] = {}
        #: Every rule head of a KB file (choice elements too), to locate errors on atoms.
        self.rule_heads: list[LiftedHead] = []
        #: Predicates some rule body tests.
        self.used: set[tuple[str, int]] = set()
        #: ``holds/N`` literals with N not 1 or 2: (N, where).
        self.bad_holds: list[tuple[int, SourceSpan]] = []

    def __call__(self, stm: ast.AST) -> list[ast.AST]:
        kind = stm.ast_type
        if kind in (ast.ASTType.ShowSignature, ast.ASTType.ShowTerm, ast.ASTType.Comment):
            return []
        if kind == ast.ASTType.Script:
            self.scripts.append(_location_span(stm.location))
            return []
        in_lib = stm.location.begin.filename in self.lib_files
        if kind == ast.ASTType.External and not in_lib:
            return self._external(stm)
        if kind != ast.ASTType.Rule:
            return [stm]
        if stm.head.ast_type == ast.ASTType.Disjunction and not in_lib:
            self.disjunctions.append(_location_span(stm.location))
        if stm.head.ast_type in (ast.ASTType.Aggregate, ast.ASTType.HeadAggregate) and not in_lib:
            self.choices.append(_location_span(stm.location))
        self._collect_body(stm, in_lib)
        heads = _head_functions(stm)
        if not in_lib:
            for head in heads:
                self.defined.setdefault(_name_arity(head), _location_span(stm.location))
            self.rule_heads += _lifted_heads(stm)
        is_constraint = (
            stm.head.ast_type == ast.ASTType.Literal
            and stm.head.atom.ast_type == ast.ASTType.BooleanConstant
            and not stm.head.atom.value
        )
        for head in heads:
            if _name_arity(head) in DECLARATIONS:
                self.heads.append(_lifted(head, _location_span(stm.location)))
        if any(_name_arity(head) in TAGGED for head in heads) or (is_constraint and not in_lib):
            ident = len(self.sources) + 1
            self.sources[ident] = _location_span(stm.location)
            loc = stm.location
            tag = _literal(loc, SRC, [ast.SymbolicTerm(loc, clingo.Number(ident))])
            return [stm.update(body=[*stm.body, tag])]
        return [stm]

    def _external(self, stm: ast.AST) -> list[ast.AST]:
        self._collect_body(stm, False)
        return declaration_rules(stm)

    def _collect_body(self, stm: ast.AST, in_lib: bool) -> None:
        """Record the predicates the body tests, and its ``holds(F, V)`` literals."""

        def visit(node: ast.AST) -> None:
            if node.ast_type != ast.ASTType.SymbolicAtom:
                return
            term = node.symbol
            if term.ast_type == ast.ASTType.Function:
                self.used.add((term.name, len(term.arguments)))
            if in_lib or term.ast_type != ast.ASTType.Function or term.name != "holds":
                return
            if len(term.arguments) == 1:  # `holds(S)`: checked against the special states
                (s,) = term.arguments
                if s.ast_type == ast.ASTType.SymbolicTerm:
                    self.holds_refs.append(HoldsRef(s.symbol, None, _location_span(term.location),
                                                    special=True))
                return
            if len(term.arguments) != 2:  # never true: the state atoms are holds/1 and holds/2
                self.bad_holds.append((len(term.arguments), _location_span(term.location)))
                return
            f, v = term.arguments
            if f.ast_type != ast.ASTType.SymbolicTerm:
                return
            value = v.symbol if v.ast_type == ast.ASTType.SymbolicTerm else None
            self.holds_refs.append(HoldsRef(f.symbol, value, _location_span(term.location)))

        for lit in stm.body:
            _walk(lit, visit)


def _knowledge_error(text: str, cls: type[KnowledgeError]) -> KnowledgeError:
    span, _, message, details, notes = parse_message(text)
    span, details, notes = as_the_author_sees(span, message, details, notes)
    details = [_untagged(d) for d in details]  # (clingo's echo, where the file was unread)
    return cls(message, span=span, details=details, notes=notes,
               hint=_decimal(span, message) or _missing_period(span, message))


def _untagged(rule: str) -> str:
    """clingo's echo of a rewritten rule without the source tag (``__kbsdm_src(13);``)."""
    rule = re.sub(rf"{SRC}\(\d+\);", "", rule)
    return re.sub(rf";?{SRC}\(\d+\)", "", rule).replace(":-.", ".")


def _syntax_error_lines(span: SourceSpan | None, message: str) -> list[str] | None:
    """The lines of the file of a clingo syntax error (None: no such error or file)."""
    if span is None or not message.startswith("syntax error"):
        return None
    try:
        return Path(span.path).read_text(encoding="utf-8").split("\n")
    except (OSError, UnicodeDecodeError):
        return None


def _decimal(span: SourceSpan | None, message: str) -> str | None:
    """clingo's syntax error at the point of an unquoted decimal: write it as a string."""
    from engine.asp import decimal_hint

    lines = _syntax_error_lines(span, message)
    return None if lines is None else decimal_hint(lines, span, message)


def _missing_period(span: SourceSpan | None, message: str) -> str | None:
    """clingo reports a missing ``.`` on the next statement; say so."""
    lines = _syntax_error_lines(span, message)
    if lines is None:
        return None
    for number in range(span.line - 1, 0, -1):
        previous = lines[number - 1].split("%", 1)[0].rstrip()
        if previous:
            if previous.endswith("."):
                return None
            return f"line {number} does not end with `.`; is a period missing there?"
    return None


def ground_program(
    lp_files: Sequence[Path],
    lib_files: Iterable[Path],
    params: Mapping[str, str | Sequence[str]] | None = None,
) -> GroundProgram:
    """Parse, rewrite and ground the files; observe the ground program.

    Parameters
    ----------
    lp_files
        All ASP files in load order (the vocabulary first).
    lib_files
        Which of them are the shipped vocabulary (not rewritten).
    params
        Run-time parameters: ``{"track": "knowledge"}`` sets the external
        ``param(track, knowledge)``; a sequence sets several values.

    Raises
    ------
    KBSyntaxError, KBGroundingError
        With clingo's location; every syntax error of the files is listed
        (the first in the message, the others as ``details``).
    """
    for path in lp_files:
        check_file(path)
    messages: list[str] = []
    ctl = clingo.Control(logger=lambda _code, text: messages.append(text), message_limit=1000)
    observer = _Observer()
    ctl.register_observer(observer)
    rewriter = _Rewriter({str(p) for p in lib_files})
    statements: list[ast.AST] = []
    try:
        ast.parse_files([str(p) for p in lp_files], lambda s: statements.extend(rewriter(s)),
                        logger=lambda _c, t: messages.append(t), message_limit=1000)
    except RuntimeError:
        raise _combined(messages, KBSyntaxError) from None
    if rewriter.scripts:
        raise KnowledgeError(
            "#script blocks are not allowed in model knowledge bases",
            span=rewriter.scripts[0],
        )
    if rewriter.disjunctions:
        raise _disjunction_error(rewriter.disjunctions)
    set_params = parameter_symbols(params or {})
    try:
        with ast.ProgramBuilder(ctl) as builder:
            for stm in statements:
                builder.add(stm)
        extra = [parameter_facts(set_params)]
        if rewriter.sources:
            extra.append(f"#external {SRC}(1..{len(rewriter.sources)}).")
        ctl.add("base", [], "\n".join(extra))
        ctl.ground([("base", [])])
    except RuntimeError:
        raise _combined(messages, KBGroundingError) from None
    warnings = [m.rstrip() for m in messages if parse_message(m)[1] != "error"]

    src_atoms: dict[int, int] = {}
    declared: list[clingo.Symbol] = []
    atoms = ctl.symbolic_atoms
    for sa in atoms.by_signature(SRC, 1):
        src_atoms[sa.literal] = sa.symbol.arguments[0].number
    for sa in atoms.by_signature(DECL, 1):
        declared.append(sa.symbol.arguments[0])
    rules: list[GroundRule] = []
    for choice, head, body in observer.rules:
        sources = tuple(src_atoms[b] for b in body if b in src_atoms)
        rest = tuple(b for b in body if b not in src_atoms)
        rules.append(GroundRule(head, rest, sources, choice))
    for choice, head, lower, wbody in observer.weight_rules:
        lits = tuple(b for b, _ in wbody)
        ws = tuple(w for _, w in wbody)
        rules.append(GroundRule(head, lits, (), choice, (lower, ws)))
    externals = {a: v for a, v in observer.externals.items() if a not in src_atoms}
    return GroundProgram(
        rules=rules,
        control=ctl,
        externals=externals,
        sources=rewriter.sources,
        holds_refs=rewriter.holds_refs,
        heads=rewriter.heads,
        rule_heads=rewriter.rule_heads,
        declared_params=sorted(set(declared)),
        set_params=set_params,
        warnings=warnings,
        suspects=_suspects(rewriter),
        choices=rewriter.choices,
        bad_holds=rewriter.bad_holds,
    )


#: Every predicate of the model vocabulary.
VOCABULARY: frozenset[tuple[str, int]] = DECLARATIONS | TAGGED | {("param", 2)}


#: Predicates that read like a model predicate but are given outside the KB:
#: the evidence of ``initial(plog)`` is ``compile_kb(prior_evidence=...)`` /
#: ``kbsdm compile --evidence NAME=VALUE``, which a KB author may write as
#: ``prior_evidence(time, morning).``.  A KB that defines one (and uses it in
#: no rule) is told so.  Only the arity of that form (attribute, value):
#: nothing reads any form of evidence from a KB, and ``evidence/3`` (say
#: ``evidence(log1, growl, left).``) is a KB's own predicate.
NOT_IN_A_KB: frozenset[tuple[str, int]] = frozenset(
    {("prior_evidence", 2), ("evidence", 2)}
)


def _suspects(rewriter: _Rewriter) -> list[tuple[str, int, SourceSpan, str]]:
    """Likely misspellings of reserved predicates (``observe/2`` for ``observes/2``)."""
    import difflib

    out = []
    for (name, arity), span in rewriter.defined.items():
        if (name, arity) in VOCABULARY or (name, arity) in rewriter.used or name.startswith("_"):
            continue
        if (name, arity) in NOT_IN_A_KB:  # (`prior_evidence(time, morning).` did nothing, silently)
            out.append((name, arity, span, ""))
            continue
        other = sorted((abs(a - arity), a) for n, a in VOCABULARY if n == name)
        if other:  # a reserved name with another arity (`pr(wait, a, 2)`): it was ignored
            nearest = [a for d, a in other if d == other[0][0]]
            out.append((name, arity, span, " or ".join(f"{name}/{a}" for a in nearest)))
            continue
        candidates = [n for n, a in VOCABULARY if a == arity]
        close = difflib.get_close_matches(name, candidates, n=1, cutoff=0.75)
        if close:
            out.append((name, arity, span, f"{close[0]}/{arity}"))
    return out


#: How each reserved predicate is written, for hints.
SIGNATURES: dict[tuple[str, int], str] = {
    ("factor", 1): "factor(F)", ("value", 2): "value(F, V)",
    ("factor_order", 2): "factor_order(F, N)", ("value_order", 3): "value_order(F, V, N)",
    ("observable", 1): "observable(F)", ("special", 1): "special(S)",
    ("terminal", 1): "terminal(S)", ("action", 1): "action(A)",
    ("observation", 1): "observation(O)", ("discount", 1): "discount(P)",
    ("legal", 1): "legal(A)", ("illegal_reward", 1): "illegal_reward(R)",
    ("random", 2): "random(A, F)", ("pr", 4): "pr(A, F, V, P)", ("goto", 2): "goto(A, S)",
    ("terminates", 1): "terminates(A)", ("observes", 2): "observes(A, O)",
    ("pr_obs", 3): "pr_obs(A, O, P)", ("reward", 2): "reward(A, R)",
    ("initial", 1): "initial(uniform)", ("initial", 2): "initial(S, P)",
    ("initial", 3): "initial(F, V, P)", ("param", 2): "param(NAME, VALUE)",
}


def _disjunction_error(spans: Sequence[SourceSpan]) -> KBContractError:
    """A model KB may not have disjunctive heads: the compiler reads one
    model per state, and gringo would leave the choice to the solver."""
    return KBContractError(
        "disjunction is not supported in a model knowledge base",
        span=spans[0],
        notes=[Note("another disjunctive rule", span) for span in spans[1:]],
        hint="a model must determine every atom once the state is known; write "
        "uncertainty with `random/2` and `pr/4`, or one normal rule per case",
    )


def _combined(messages: list[str], cls: type[KnowledgeError]) -> KnowledgeError:
    errors = [m for m in messages if parse_message(m)[1] == "error"]
    if not errors:
        return cls("the knowledge base cannot be grounded")
    each = [_knowledge_error(m, cls) for m in errors]
    first = each[0]
    if len(each) > 1:
        first = cls(first.message, span=first.span, details=first.details, notes=first.notes,
                    hint=first.hint, also=each[1:])
    first.all_errors = each  # type: ignore[attr-defined]
    return first


class Conditions:
    """Truth of every ground atom as a boolean mask over a table of states.

    Parameters
    ----------
    program
        The observed ground program.
    holds
        Mask of each state atom (``holds(F, V)`` / ``holds(S)``) by atom id.
    n
        Number of states the masks run over.

    Notes
    -----
    The ground program with the state atoms fixed must be stratified: atoms
    are evaluated depth first from their rules, and a cycle through an atom
    that depends on the state raises :class:`KBContractError`.  Atoms that do
    not depend on the state are the constants True and False, so facts cost
    nothing.
    """

    def __init__(self, program: GroundProgram, holds: Mapping[int, BoolArray], n: int) -> None:
        self.program = program
        self.n = n
        self.memo: dict[int, Mask] = {}
        for atom, value in program.externals.items():
            self.memo[atom] = value
        self.memo.update(holds)

    def body_mask(self, rule: GroundRule) -> Mask:
        """Where the body of ``rule`` holds (its atoms must be evaluated)."""
        if rule.weights is not None:
            lower, weights = rule.weights
            total: npt.NDArray[np.int64] | int = 0
            for lit, w in zip(rule.body, weights, strict=True):
                m = self._literal(lit)
                if m is True:
                    total = total + w
                elif m is not False:
                    total = total + w * np.asarray(m, dtype=np.int64)
            if isinstance(total, int):
                return total >= lower
            return total >= lower
        out: Mask = True
        for lit in rule.body:
            m = self._literal(lit)
            if m is False:
                return False
            if m is True:
                continue
            out = m if out is True else (out & m)
        return out

    def _literal(self, lit: int) -> Mask:
        m = self.memo[abs(lit)]
        if lit > 0:
            return m
        if m is True or m is False:
            return not m
        return ~m

    def mask(self, atom: int) -> Mask:
        """Where ``atom`` is true."""
        if atom in self.memo:
            return self.memo[atom]
        by_head = self.program.by_head()
        rules = self.program.rules
        visiting: set[int] = set()
        stack = [atom]
        while stack:
            a = stack[-1]
            if a in self.memo:
                stack.pop()
                continue
            pending = [
                abs(lit)
                for i in by_head.get(a, ())
                for lit in rules[i].body
                if abs(lit) not in self.memo
            ]
            if pending:
                if a in visiting:
                    raise KBContractError(
                        "recursion through atoms that depend on the state is not supported",
                        span=self.program.rule_at(a),
                        details=(f"atom `{self.program.render_literal(a)}` depends on itself",),
                    )
                visiting.add(a)
                for p in pending:
                    if p in visiting:
                        raise KBContractError(
                            "recursion through atoms that depend on the state is not supported",
                            span=self.program.rule_at(a),
                            details=(f"atoms `{self.program.render_literal(a)}` and "
                                     f"`{self.program.render_literal(p)}`"
                                     if p != a else
                                     f"atom `{self.program.render_literal(a)}` depends on itself",),
                            notes=tuple(Note("a rule of the cycle", span)
                                        for span in [self.program.rule_at(p)]
                                        if span is not None and p != a),
                        )
                    stack.append(p)
                continue
            out: Mask = False
            for i in by_head.get(a, ()):
                rule = rules[i]
                if rule.choice:
                    if self.program.choices:
                        continue  # reported at its rule (check_choices): its atoms stay false
                    raise KBContractError(
                        "choice rules are not supported in a model knowledge base",
                        span=self.program.rule_at(a, choice=True),
                        details=(f"head `{self.program.render_literal(a)}`",),
                        hint="a model must determine every atom once the state is known",
                    )
                m = self.body_mask(rule)
                if m is True:
                    out = True
                    break
                if m is False:
                    continue
                out = m if out is False else (out | m)
            if isinstance(out, np.ndarray):
                if out.all():
                    out = True
                elif not out.any():
                    out = False
            self.memo[a] = out
            visiting.discard(a)
            stack.pop()
        return self.memo[atom]

    def depends(self, atom: int, state_atoms: set[int]) -> bool:
        """Whether ``atom`` depends on a state atom through the ground rules.

        Structural (it ignores what the rules compute), so it is exact for
        declarations evaluated before the state table exists.
        """
        memo = self.__dict__.setdefault("_depends", {})
        by_head = self.program.by_head()
        rules = self.program.rules
        stack = [atom]
        visiting: set[int] = set()
        while stack:
            a = stack[-1]
            if a in memo:
                stack.pop()
                continue
            if a in state_atoms:
                memo[a] = True
                stack.pop()
                continue
            children = {abs(lit) for i in by_head.get(a, ()) for lit in rules[i].body}
            pending = [c for c in children if c not in memo and c not in visiting]
            if pending and a not in visiting:
                visiting.add(a)
                stack.extend(pending)
                continue
            memo[a] = any(memo.get(c, False) for c in children)
            visiting.discard(a)
            stack.pop()
        return bool(memo[atom])

    def rules_at(self, atom: int, state: int) -> list[GroundRule]:
        """The rules for ``atom`` whose body holds in state ``state``."""
        out = []
        for i in self.program.by_head().get(atom, ()):
            rule = self.program.rules[i]
            for lit in rule.body:
                self.mask(abs(lit))
            m = self.body_mask(rule)
            if m is True or (m is not False and bool(m[state])):
                out.append(rule)
        return out


def as_array(mask: Mask, n: int) -> BoolArray:
    """A mask as an array of ``n`` booleans."""
    if mask is True:
        return np.ones(n, dtype=bool)
    if mask is False:
        return np.zeros(n, dtype=bool)
    return mask
