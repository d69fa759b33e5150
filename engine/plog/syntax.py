"""Tokenizer, abstract syntax and parser for P-log 1.0 programs.

The grammar is the subset of P-log 1.0 (Zhu's ``plog -t``) that existing
programs use, plus its query language::

    program    ::= statement*
    statement  ::= sort_decl | domain | attr_decl | random | pr_atom | rule
                 | obs | do | query
    sort_decl  ::= NAME "=" "{" element ("," element)* "}" "."
    element    ::= NAME | INT | INT ".." INT
    domain     ::= "#domain" NAME "(" VAR ")" ("," NAME "(" VAR ")")* "."
    attr_decl  ::= NAME ":" [NAME ("," NAME)* "->"] NAME "."
    term       ::= NAME ["(" value ("," value)* ")"]          (an attribute term)
    random     ::= ["[" NAME "]"] "random" "(" term ")" [":-" body] "."
    pr_atom    ::= ["[" NAME "]"] "pr" "(" term "=" value ["|" body] ")" "=" prob "."
    prob       ::= INT "/" INT | DECIMAL | INT
    rule       ::= head [":-" body] "." | ":-" body "."
    head       ::= term "=" value | NAME ["(" value ("," value)* ")"]
    body       ::= literal ("," literal)*
    literal    ::= ["not"] (term ("=" | "!=") value | NAME ["(" value ("," value)* ")"])
    value      ::= NAME | INT | VAR                               (VAR only in rules)
    obs / do   ::= ("obs" | "do") "(" term ("=" | "!=") value ")" "."
    query      ::= "?" "{" term "=" value ("," term "=" value)* "}"
                   ["|" (obs | do) ("," (obs | do))*] "."

Comments run from ``%`` to the end of the line.  Anything else (``#script``,
``#include``, quoted atoms, nested terms such as ``use_module(library(x))``)
is a syntax error: a P-log program can never inject Prolog directives or code
into the ProbLog program it is compiled to.
"""

from __future__ import annotations

import dataclasses
import re
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from fractions import Fraction

from engine.errors import KBSyntaxError, KnowledgeError, SourceSpan

__all__ = [
    "AttrAtom",
    "AttrDecl",
    "Body",
    "DomainDecl",
    "Condition",
    "Literal",
    "PrAtom",
    "PredAtom",
    "QueryStmt",
    "RandomRule",
    "Rule",
    "SortDecl",
    "Statement",
    "is_variable",
    "parse_statements",
    "parse_query_statement",
    "render_term",
]


# --------------------------------------------------------------------------- AST


def render_term(name: str, args: Sequence[str]) -> str:
    """``a`` or ``a(x, y)``: the one spelling of an attribute term everywhere."""
    return f"{name}({', '.join(args)})" if args else name


def is_variable(text: str) -> bool:
    """Variables start with an upper-case letter or ``_`` (values never do)."""
    return bool(text) and (text[0].isupper() or text[0] == "_")


#: What to do about a probability below :data:`sys.float_info.min`.
TINY_PROBABILITY_HINT = "write 0 for an impossible outcome, or a probability of at least 1e-300"


def tiny_probability(text: str) -> str:
    """The message for a positive probability too small for floating point.

    The evaluation (ProbLog, the model's tensors) computes in doubles, where a
    probability below about 2.2e-308 is 0 or loses its digits: exact in the
    file, it would silently become an impossible outcome.
    """
    shown = text if len(text) <= 40 else f"{text[:18]}...{text[-18:]}"
    return (f"probability {shown} is positive but below 2.2e-308, the smallest normal "
            "double: computed in floating point it would be 0 (an impossible outcome)")


@dataclass(frozen=True)
class AttrAtom:
    """``attr = value`` (or ``attr != value`` when ``negated``).

    ``attr`` is the attribute term as written, ``a`` or ``a(x)``; ``base`` and
    ``args`` are its parts.  Arguments and the value may be variables in rules.
    """

    attr: str
    value: str
    negated: bool
    span: SourceSpan = field(compare=False)
    value_span: SourceSpan = field(compare=False)
    base: str = ""
    args: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.base:
            object.__setattr__(self, "base", self.attr)

    def __str__(self) -> str:
        return f"{self.attr}{'!=' if self.negated else '='}{self.value}"


@dataclass(frozen=True)
class PredAtom:
    """A plain predicate atom ``p`` or ``p(c1, ..., cn)`` with constant arguments."""

    name: str
    args: tuple[str, ...]
    span: SourceSpan = field(compare=False)

    def __str__(self) -> str:
        return f"{self.name}({', '.join(self.args)})" if self.args else self.name


@dataclass(frozen=True)
class Literal:
    """An atom, possibly under default negation (``not``)."""

    atom: AttrAtom | PredAtom
    naf: bool = False

    def __str__(self) -> str:
        return f"not {self.atom}" if self.naf else str(self.atom)


Body = tuple[Literal, ...]


@dataclass(frozen=True)
class SortDecl:
    name: str
    values: tuple[str, ...]
    span: SourceSpan


@dataclass(frozen=True)
class DomainDecl:
    """``#domain person(P).``: the variable ``P`` ranges over ``person`` (P-log 1.0)."""

    pairs: tuple[tuple[str, str, SourceSpan], ...]  # (sort, variable, sort span)
    span: SourceSpan


@dataclass(frozen=True)
class AttrDecl:
    name: str
    params: tuple[str, ...]
    sort: str
    span: SourceSpan
    sort_span: SourceSpan


@dataclass(frozen=True)
class RandomRule:
    label: str | None
    attr: str
    body: Body
    span: SourceSpan
    attr_span: SourceSpan
    base: str = ""
    args: tuple[str, ...] = ()


@dataclass(frozen=True)
class PrAtom:
    label: str | None
    attr: str
    value: str
    body: Body
    prob: Fraction
    prob_text: str
    span: SourceSpan
    attr_span: SourceSpan
    value_span: SourceSpan
    prob_span: SourceSpan
    base: str = ""
    args: tuple[str, ...] = ()

    def __str__(self) -> str:
        cond = f" | {', '.join(str(b) for b in self.body)}" if self.body else ""
        return f"pr({self.attr}={self.value}{cond}) = {self.prob_text}"


@dataclass(frozen=True)
class Rule:
    """``head :- body.``; a constraint when ``head`` is None; a fact when body is empty."""

    head: AttrAtom | PredAtom | None
    body: Body
    span: SourceSpan


def rule_text(rule: Rule) -> str:
    """``head :- body.`` as written (``head.`` for a fact), for messages."""
    body = ", ".join(str(b) for b in rule.body)
    return f"{rule.head} :- {body}." if body else f"{rule.head}."


@dataclass(frozen=True)
class Condition:
    """``obs(a=v)``, ``obs(a!=v)`` or ``do(a=v)``, as a statement or in a query."""

    kind: str  # "obs" or "do"
    atom: AttrAtom
    span: SourceSpan


@dataclass(frozen=True)
class QueryStmt:
    target: tuple[AttrAtom, ...]
    conditions: tuple[Condition, ...]
    text: str
    span: SourceSpan


Statement = (
    SortDecl | DomainDecl | AttrDecl | RandomRule | PrAtom | Rule | Condition | QueryStmt
)


#: The most values one sort may have: sorts are enumerated value by value, and
#: exact inference over a random attribute of n values grows with n^2 (see
#: ``engine.plog.program.LARGE_ATTRIBUTE``, warned about from 1000 values).
MAX_SORT_VALUES = 100_000


# ---------------------------------------------------------------------- tokenizer

_TOKEN_RE = re.compile(
    r"""
    (?P<ws>[ \t\r\n]+)
  | (?P<comment>%[^\n]*)
  | (?P<exponent>\d+(?:\.\d+)?[eE][+-]?\d+)
  | (?P<decimal>\d+\.\d+)
  | (?P<range>\.\.)
  | (?P<int>\d+)
  | (?P<name>[a-z][A-Za-z0-9_]*)
  | (?P<var>[A-Z_][A-Za-z0-9_]*)
  | (?P<op>:-|->|!=|[=:.,|(){}\[\]?/])
  | (?P<directive>\#[A-Za-z_]*)
    """,
    re.VERBOSE,
)


@dataclass(frozen=True)
class Token:
    kind: str  # name, var, int, decimal, range, op, eof
    text: str
    line: int
    col: int
    end_line: int
    end_col: int  # 1-based column just after the token


def _tokens(text: str, path: str) -> list[Token]:
    out: list[Token] = []
    pos, line, col = 0, 1, 1
    while pos < len(text):
        m = _TOKEN_RE.match(text, pos)
        if m is None:
            ch = text[pos]
            # a control character is shown by its code, never printed raw
            shown = f"`{ch}`" if ch.isprintable() else f"U+{ord(ch):04X}"
            raise KBSyntaxError(
                f"unexpected character {shown}", span=SourceSpan(path, line, col)
            )
        kind = m.lastgroup
        tok = m.group()
        if kind == "exponent":
            raise _exponent_error(tok, SourceSpan(path, line, col, None, col + len(tok)))
        if kind == "directive" and tok == "#domain":
            kind = "domain"
        elif kind == "directive":
            raise KBSyntaxError(
                f"`{tok}` is not P-log: programs cannot load code or directives",
                span=SourceSpan(path, line, col),
            )
        nl = tok.count("\n")
        end_line = line + nl
        end_col = (len(tok) - tok.rfind("\n")) if nl else col + len(tok)
        if kind not in ("ws", "comment"):
            out.append(Token(kind or "", tok, line, col, end_line, end_col))
        pos, line, col = m.end(), end_line, end_col
    out.append(Token("eof", "", line, col, line, col))
    return out


def _exponent_error(tok: str, span: SourceSpan) -> KBSyntaxError:
    """``1e-3``: P-log numbers are decimals or fractions, with no exponent."""
    from decimal import Decimal

    number = Decimal(tok)
    hint = None
    # (spelled out only for a readable size: 1e-5000 has 5000 digits, and
    # Python refuses to print integers past 4300 of them)
    if abs(number.adjusted()) <= 20:
        value = Fraction(number)
        decimal = format(number, "f")
        fraction = f"{value.numerator}/{value.denominator}" if value.denominator != 1 else None
        hint = "write `" + decimal + "`" + (f" or `{fraction}`" if fraction else "")
    return KBSyntaxError(
        f"`{tok}`: exponents are not supported in P-log numbers",
        span=span,
        details=["probabilities are written as decimals (`0.25`) or fractions (`1/4`)"],
        hint=hint,
    )


def _describe(tok: Token) -> str:
    return "end of file" if tok.kind == "eof" else f"`{tok.text}`"


# ------------------------------------------------------------------------- parser


class _Parser:
    def __init__(self, text: str, path: str) -> None:
        self.text = text
        self.path = path
        self.toks = _tokens(text, path)
        self.i = 0
        self.stmt_start: Token = self.toks[0]
        self.allow_vars = False  # variables are allowed in rules, not in queries

    # -- helpers
    @property
    def tok(self) -> Token:
        return self.toks[self.i]

    def peek(self, k: int = 1) -> Token:
        return self.toks[min(self.i + k, len(self.toks) - 1)]

    def span(self, tok: Token) -> SourceSpan:
        return SourceSpan(self.path, tok.line, tok.col)

    def full_span(self, first: Token, last: Token) -> SourceSpan:
        return SourceSpan(self.path, first.line, first.col, last.end_line, last.end_col)

    def error(self, msg: str, tok: Token | None = None) -> KBSyntaxError:
        return KBSyntaxError(msg, span=self.span(tok or self.tok))

    def at(self, text: str) -> bool:
        return self.tok.kind in ("op", "range") and self.tok.text == text

    def advance(self) -> Token:
        t = self.tok
        self.i += 1
        return t

    def expect_op(self, text: str, what: str | None = None) -> Token:
        if not self.at(text):
            raise self.error(f"expected `{text}`{what or ''}, found {_describe(self.tok)}")
        return self.advance()

    def expect_name(self, what: str) -> Token:
        if self.tok.kind != "name":
            if self.tok.kind == "var":
                raise self.error(f"expected {what}, found variable `{self.tok.text}`")
            raise self.error(f"expected {what}, found {_describe(self.tok)}")
        return self.advance()

    def expect_value(self) -> Token:
        if self.tok.kind in ("name", "int"):
            return self.advance()
        if self.tok.kind == "var" and self.allow_vars:
            return self.advance()
        if self.tok.kind == "var":
            raise self.error(
                f"expected a value, found variable `{self.tok.text}`"
                " (variables may appear only in rules)"
            )
        raise self.error(f"expected a value, found {_describe(self.tok)}")

    def end_statement(self) -> Token:
        """Consume the closing period, or report it missing right after the statement."""
        if self.at("."):
            return self.advance()
        prev = self.toks[self.i - 1]
        if self.tok.kind == "eof" or self.tok.line > prev.end_line:
            raise KBSyntaxError(
                "missing `.` at end of statement",
                span=SourceSpan(self.path, prev.end_line, prev.end_col),
            )
        raise self.error(f"expected `.`, found {_describe(self.tok)}")

    # -- statements
    def statements(self) -> Iterator[Statement]:
        while self.tok.kind != "eof":
            self.stmt_start = self.tok
            self.allow_vars = False
            yield self.statement()

    def attr_term(self) -> tuple[Token, tuple[str, ...]]:
        """``a`` or ``a(t1, ..., tn)`` after the name: the name token and the arguments."""
        name = self.expect_name("an attribute name")
        args: list[str] = []
        if self.at("("):
            self.advance()
            args.append(self.expect_value().text)
            while self.at(","):
                self.advance()
                args.append(self.expect_value().text)
            self.expect_op(")", " or `,`")
        return name, tuple(args)

    def statement(self) -> Statement:
        t = self.tok
        if t.kind == "domain":
            return self.domain_decl()
        if self.at("["):
            return self.labelled()
        if self.at("?"):
            return self.query()
        if self.at(":-"):
            self.advance()
            self.allow_vars = True
            body = self.body()
            last = self.end_statement()
            return Rule(None, body, self.full_span(t, last))
        if t.kind == "name":
            nxt = self.peek()
            if t.text in ("random", "pr") and nxt.text == "(":
                return self.random_or_pr(None, t)
            if t.text in ("obs", "do") and nxt.text == "(":
                cond = self.condition()
                self.end_statement()
                return cond
            if nxt.kind == "op" and nxt.text == "=" and self.peek(2).text == "{":
                return self.sort_decl()
            if nxt.kind == "op" and nxt.text == ":":
                return self.attr_decl()
            self.allow_vars = True
            return self.rule()
        if t.kind == "var":
            raise self.error(f"unexpected variable `{t.text}` at start of statement")
        raise self.error(f"unexpected {_describe(t)} at start of statement")

    def domain_decl(self) -> DomainDecl:
        """``#domain s(X), t(Y).``: variable X ranges over sort s in every rule."""
        first = self.advance()
        pairs: list[tuple[str, str, SourceSpan]] = []
        while True:
            sort = self.expect_name("a sort name")
            self.expect_op("(")
            var = self.tok
            if var.kind != "var":
                raise self.error(f"expected a variable, found {_describe(var)}")
            self.advance()
            self.expect_op(")")
            pairs.append((sort.text, var.text, self.span(sort)))
            if not self.at(","):
                break
            self.advance()
        last = self.end_statement()
        return DomainDecl(tuple(pairs), self.full_span(first, last))

    def sort_decl(self) -> SortDecl:
        first = self.advance()
        self.expect_op("=")
        self.expect_op("{")
        values: list[str] = []
        while True:
            v = self.expect_value()
            if v.kind == "int" and self.at(".."):
                self.advance()
                hi = self.tok
                if hi.kind != "int":
                    raise self.error(f"expected an integer, found {_describe(hi)}")
                self.advance()
                if int(hi.text) < int(v.text):
                    # (an empty sort crashed the pr-atom checks later, unlocated)
                    raise KnowledgeError(
                        f"the range `{v.text}..{hi.text}` in sort `{first.text}` is empty",
                        span=self.full_span(v, hi),
                        hint=f"a range runs upwards: `{hi.text}..{v.text}`",
                    )
                if len(values) + int(hi.text) - int(v.text) + 1 > MAX_SORT_VALUES:
                    # (the range was listed value by value before any check: a
                    # range of 10^8 hung the parser and could exhaust memory)
                    raise KnowledgeError(
                        f"sort `{first.text}` has more than {MAX_SORT_VALUES} values "
                        f"(the range `{v.text}..{hi.text}`)",
                        span=self.full_span(v, hi),
                        details=("P-log sorts are enumerated value by value, and exact "
                                 "inference over a random attribute grows with the square "
                                 "of its values (2000 values: about 15 s)",),
                        hint="give the sort fewer values, e.g. bins of the range",
                    )
                values += [str(k) for k in range(int(v.text), int(hi.text) + 1)]
            else:
                values.append(v.text)
            if self.at(","):
                self.advance()
                continue
            break
        self.expect_op("}", " or `,`")
        last = self.end_statement()
        span = self.full_span(first, last)
        if len(values) > MAX_SORT_VALUES:  # (values listed one by one, or after a range)
            raise KnowledgeError(
                f"sort `{first.text}` has {len(values)} values, more than {MAX_SORT_VALUES}",
                span=self.span(first),
                hint="give the sort fewer values",
            )
        seen: set[str] = set()
        dup = {x for x in values if x in seen or seen.add(x)}  # (linear: count() was quadratic)
        if dup:
            raise KnowledgeError(
                f"sort `{first.text}` lists `{sorted(dup)[0]}` twice", span=self.span(first)
            )
        return SortDecl(first.text, tuple(values), span)

    def attr_decl(self) -> AttrDecl:
        first = self.advance()
        self.expect_op(":")
        names = [self.expect_name("a sort name")]
        while self.at(","):
            self.advance()
            names.append(self.expect_name("a sort name"))
        params: list[Token] = []
        if self.at("->"):
            self.advance()
            params = names
            names = [self.expect_name("a sort name")]
        elif len(names) > 1:
            raise self.error(f"expected `->`, found {_describe(self.tok)}")
        last = self.end_statement()
        return AttrDecl(
            first.text,
            tuple(p.text for p in params),
            names[0].text,
            self.full_span(first, last),
            self.span(names[0]),
        )

    def labelled(self) -> Statement:
        first = self.expect_op("[")
        label = self.expect_name("a rule label")
        self.expect_op("]")
        t = self.tok
        if t.kind == "name" and t.text in ("random", "pr") and self.peek().text == "(":
            return self.random_or_pr(label.text, first)
        raise self.error(f"expected `random(...)` or `pr(...)` after a label, found {_describe(t)}")

    def random_or_pr(self, label: str | None, first: Token) -> RandomRule | PrAtom:
        kw = self.advance()
        self.allow_vars = True
        self.expect_op("(")
        attr, args = self.attr_term()
        term = render_term(attr.text, args)
        if kw.text == "random":
            if self.at(":"):
                raise self.error("dynamic ranges `random(a : {X : p(X)})` are not supported")
            self.expect_op(")")
            body: Body = ()
            if self.at(":-"):
                self.advance()
                body = self.body()
            last = self.end_statement()
            return RandomRule(
                label, term, body, self.full_span(first, last), self.span(attr), attr.text, args
            )
        self.expect_op("=", " after the attribute")
        value = self.expect_value()
        body = ()
        if self.at("|"):
            self.advance()
            body = self.body()
        self.expect_op(")")
        self.expect_op("=")
        prob, prob_text, ptok = self.probability()
        last = self.end_statement()
        return PrAtom(
            label,
            term,
            value.text,
            body,
            prob,
            prob_text,
            self.full_span(first, last),
            self.span(attr),
            self.span(value),
            self.span(ptok),
            attr.text,
            args,
        )

    def probability(self) -> tuple[Fraction, str, Token]:
        t = self.tok
        if t.kind == "decimal":
            self.advance()
            p = Fraction(t.text)
            text = t.text
        elif t.kind == "int":
            self.advance()
            if self.at("/"):
                self.advance()
                d = self.tok
                if d.kind != "int":
                    raise self.error(f"expected an integer denominator, found {_describe(d)}")
                self.advance()
                if int(d.text) == 0:
                    raise KnowledgeError("probability has a zero denominator", span=self.span(t))
                p = Fraction(int(t.text), int(d.text))
                text = f"{t.text}/{d.text}"
            else:
                p = Fraction(int(t.text))
                text = t.text
        else:
            raise self.error(f"expected a probability (n/m or a decimal), found {_describe(t)}")
        if p > 1:
            raise KnowledgeError(f"probability {text} is above 1", span=self.span(t))
        if 0 < p < sys.float_info.min:
            raise KnowledgeError(tiny_probability(text), span=self.span(t),
                                 hint=TINY_PROBABILITY_HINT)
        return p, text, t

    def rule(self) -> Rule:
        first = self.tok
        head = self.atom()
        if isinstance(head, AttrAtom) and head.negated:
            raise self.error("a rule head cannot be `a != v`", first)
        body: Body = ()
        if self.at(":-"):
            self.advance()
            body = self.body()
        last = self.end_statement()
        return Rule(head, body, self.full_span(first, last))

    def atom(self) -> AttrAtom | PredAtom:
        if self.tok.kind != "name":
            self.expect_name("an attribute or predicate name")
        name, args = self.attr_term()
        if self.at("=") or self.at("!="):
            neg = self.advance().text == "!="
            value = self.expect_value()
            return AttrAtom(
                render_term(name.text, args), value.text, neg, self.span(name),
                self.span(value), name.text, args,
            )
        return PredAtom(name.text, args, self.span(name))

    def body(self) -> Body:
        lits = [self.literal()]
        while self.at(","):
            self.advance()
            lits.append(self.literal())
        return tuple(lits)

    def literal(self) -> Literal:
        naf = False
        if self.tok.kind == "name" and self.tok.text == "not" and self.peek().kind == "name":
            self.advance()
            naf = True
        return Literal(self.atom(), naf)

    def condition(self) -> Condition:
        kw = self.advance()
        self.expect_op("(")
        name, args = self.attr_term()
        if not (self.at("=") or self.at("!=")):
            raise self.error(f"expected `=` or `!=`, found {_describe(self.tok)}")
        neg = self.advance().text == "!="
        if neg and kw.text == "do":
            raise self.error("`do` needs `attr=value`, not `!=`")
        value = self.expect_value()
        last = self.expect_op(")")
        atom = AttrAtom(
            render_term(name.text, args), value.text, neg, self.span(name),
            self.span(value), name.text, args,
        )
        return Condition(kw.text, atom, self.full_span(kw, last))

    def query(self) -> QueryStmt:
        first = self.expect_op("?")
        self.expect_op("{")
        target = [self.query_atom()]
        while self.at(","):
            self.advance()
            target.append(self.query_atom())
        self.expect_op("}", " or `,`")
        conds: list[Condition] = []
        if self.at("|"):
            self.advance()
            conds.append(self.query_condition())
            while self.at(","):
                self.advance()
                conds.append(self.query_condition())
        last = self.end_statement()
        span = self.full_span(first, last)
        text = self._slice(first, last)
        return QueryStmt(tuple(target), tuple(conds), text, span)

    def p_query(self) -> QueryStmt:
        """``P(a=v, ... | b=w, obs(c=x), do(d=y))``: bare conditions are observations."""
        first = self.advance()
        self.expect_op("(")
        target = [self.query_atom()]
        while self.at(","):
            self.advance()
            target.append(self.query_atom())
        conds: list[Condition] = []
        if self.at("|"):
            self.advance()
            conds.append(self.p_condition())
            while self.at(","):
                self.advance()
                conds.append(self.p_condition())
        self.expect_op(")", " or `,`")
        last = self.end_statement()
        text = self._slice(first, last)
        return QueryStmt(tuple(target), tuple(conds), text, self.full_span(first, last))

    def p_condition(self) -> Condition:
        t = self.tok
        if t.kind == "name" and t.text in ("obs", "do") and self.peek().text == "(":
            return self.condition()
        name, args = self.attr_term()
        if not (self.at("=") or self.at("!=")):
            raise self.error(f"expected `=` or `!=`, found {_describe(self.tok)}")
        neg = self.advance().text == "!="
        value = self.expect_value()
        atom = AttrAtom(
            render_term(name.text, args), value.text, neg, self.span(name),
            self.span(value), name.text, args,
        )
        return Condition("obs", atom, self.full_span(name, self.toks[self.i - 1]))

    def query_atom(self) -> AttrAtom:
        name, args = self.attr_term()
        if not self.at("="):
            raise self.error(f"expected `=`, found {_describe(self.tok)}")
        self.advance()
        value = self.expect_value()
        return AttrAtom(
            render_term(name.text, args), value.text, False, self.span(name),
            self.span(value), name.text, args,
        )

    def query_condition(self) -> Condition:
        t = self.tok
        if t.kind == "name" and t.text in ("obs", "do") and self.peek().text == "(":
            return self.condition()
        raise self.error(f"expected `obs(...)` or `do(...)`, found {_describe(t)}")

    def _slice(self, first: Token, last: Token) -> str:
        lines = self.text.splitlines(keepends=True)
        start = sum(len(x) for x in lines[: first.line - 1]) + first.col - 1
        end = sum(len(x) for x in lines[: last.end_line - 1]) + last.end_col - 1
        piece = self.text[start:end]
        if "%" in piece:  # (comments inside the statement are not its text)
            piece = "".join(
                " " if m.lastgroup == "comment" else m.group() for m in _TOKEN_RE.finditer(piece)
            )
        return " ".join(piece.split())


def parse_statements(text: str, path: str = "<string>") -> list[Statement]:
    """Parse a whole P-log file into statements (no semantic checks).

    Raises
    ------
    KBSyntaxError
        At the first token that does not fit the grammar.
    """
    return list(_Parser(text, path).statements())


def parse_query_statement(text: str, path: str = "<query>") -> QueryStmt:
    """Parse one query: ``?{...} | obs(..), do(..).`` or ``P(a=v | b=w, do(c=x))``.

    The trailing period may be left out: it is then added on a line of its
    own (after a trailing ``% comment`` too), and an error at it says "the
    end of the query".  Columns count from the text as given, leading
    blanks included.
    """
    src = text.rstrip()
    words = [t for t in _tokens(src, path) if t.kind != "eof"]
    added = not words or words[-1].text != "."
    if added:
        src += "\n."
    p = _Parser(src, path)
    try:
        if p.tok.kind == "var" and p.tok.text == "P" and p.peek().text == "(":
            q = p.p_query()
        elif p.at("?"):
            q = p.query()
        else:
            raise p.error(f"expected `?{{...}}` or `P(...)`, found {_describe(p.tok)}")
        if p.tok.kind != "eof":
            raise p.error(f"unexpected {_describe(p.tok)} after the query")
    except KBSyntaxError as exc:
        last = src.count("\n") + 1
        if not added or exc.span is None or exc.span.line != last:
            raise
        # (the period added here: the user's text ended there)
        lines = src.split("\n")
        end = SourceSpan(path, last - 1, len(lines[-2]) + 1)
        raise KBSyntaxError(exc.message.replace("found `.`", "found the end of the query"),
                            span=end, details=exc.details, hint=exc.hint) from None
    if added:  # (its text is the user's, without the period added here)
        q = dataclasses.replace(q, text=q.text.removesuffix(".").rstrip())
    return q
