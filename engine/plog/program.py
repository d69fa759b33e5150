"""P-log programs as checked, immutable values: declarations, rules and pr-atom tables.

:func:`build_program` turns parsed statements into a :class:`PlogProgram` and
checks everything that can be blamed on the files: unknown sorts, attributes and
values, pr-atoms without a random selection rule, pr-atoms of one attribute that
sum above 1 in some context, two pr-atoms for the same ``attr=value`` whose
bodies can hold together, and dependency cycles through a random attribute.

For every random attribute the program stores a *table*: one row per joint
assignment of the attribute's parents (the attributes and atoms that occur in
its pr-atoms' bodies) with the P-log distribution in that context.  Values
without an applicable pr-atom share the unassigned mass equally (the principle
of indifference); an attribute without pr-atoms is uniform.  Probabilities are
exact :class:`fractions.Fraction` values.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from fractions import Fraction
from types import MappingProxyType
from typing import TYPE_CHECKING

from engine.errors import (
    EngineError,
    ImpossibleObservation,
    KBGroundingError,
    KBSyntaxError,
    KnowledgeError,
    Note,
    SourceSpan,
    UnknownName,
    did_you_mean,
)
from engine.plog.ground import ground_statement
from engine.plog.syntax import (
    AttrAtom,
    AttrDecl,
    Body,
    Condition,
    DomainDecl,
    Literal,
    PrAtom,
    PredAtom,
    QueryStmt,
    RandomRule,
    Rule,
    SortDecl,
    Statement,
    render_term,
    rule_text,
)

if TYPE_CHECKING:
    from engine.plog.compiled import CompiledPlog
    from engine.plog.worlds import Worlds

__all__ = [
    "AttrTable",
    "PlogProgram",
    "PlogQuery",
    "Row",
    "all_problems",
    "build_program",
    "check_reachable",
    "interventions",
    "query_from_stmt",
]

Pair = tuple[str, str]
# A parent of an attribute's table: ("attr", name) or ("pred", rendered atom).
ParentKey = tuple[str, str]


@dataclass(frozen=True)
class PlogQuery:
    """A conditional query ``P(target | observed, do)``.

    ``target`` is a conjunction of ``attr=value`` pairs; ``observed`` are the
    observations ``obs(attr=value)``; ``observed_not`` the negative ones
    ``obs(attr!=value)``, read as in P-log: ``attr`` has a value and it is not
    ``value`` (a world where ``attr`` has no value does not satisfy it); ``do``
    the interventions (see :func:`interventions`).
    """

    target: tuple[Pair, ...]
    observed: tuple[Pair, ...] = ()
    do: tuple[Pair, ...] = ()
    text: str = ""
    observed_not: tuple[Pair, ...] = ()
    span: SourceSpan | None = field(default=None, compare=False, repr=False)
    name_spans: tuple[tuple[Pair, SourceSpan, SourceSpan], ...] = field(
        default=(), compare=False, repr=False
    )

    def locate(self, pair: Pair) -> tuple[SourceSpan | None, SourceSpan | None]:
        """Spans of an ``attr=value`` pair's attribute and value, when known."""
        for p, sa, sv in self.name_spans:
            if p == pair:
                return sa, sv
        return None, None


@dataclass(frozen=True)
class Row:
    """One context of an attribute's table.

    ``context`` maps each parent to its value (None: the attribute has no value;
    "true"/"false" for atoms).  ``probs`` maps values to probabilities; values
    with probability 0 are left out.  They sum to 1: a context whose pr-atoms
    name every value and sum below 1 is refused (the program would not be
    unitary, Baral, Gelfond & Rushton 2009: renormalising over worlds would
    then shift the parents' marginals too).
    """

    context: tuple[tuple[ParentKey, str | None], ...]
    probs: tuple[tuple[str, Fraction], ...]


@dataclass(frozen=True)
class AttrTable:
    """``rows``: the contexts with their distributions.  ``unreachable``: the
    contexts whose pr-atoms overlap or do not sum to 1 but which no possible
    world has (with the random rule's body), each with the error it would be:
    their rows are uniform (the attribute keeps a value there, so constraints
    on it still apply), and an intervention that makes one possible raises
    the error (:func:`check_reachable`)."""

    attr: str
    parents: tuple[ParentKey, ...]
    rows: tuple[Row, ...]
    unreachable: tuple[tuple[tuple[tuple[ParentKey, str | None], ...], EngineError], ...] = ()


#: Random attributes with more values than this are warned about at compile time.
LARGE_ATTRIBUTE = 1000
#: ...and with more than this refused: the circuit would need about
#: ``(n / 2000)^2 * 700 MB`` (10000 values: some 17 GB; 100000 hung for good).
MAX_ATTRIBUTE = 10_000


@dataclass(frozen=True, eq=False)
class PlogProgram:
    """A checked P-log program (one or several files sharing sorts).

    Attributes
    ----------
    sorts
        Sort name -> its values, in declaration order.
    attributes
        Attribute name -> its sort.  Attributes with parameters appear once per
        ground term, e.g. ``light(r1)``.
    queries
        The queries written in the files (``?{...} | ...``).
    random_rules, pr_atoms, rules, conditions
        The ground statements (variables substituted); ``conditions`` are the
        program-level ``obs(...)`` and ``do(...)`` statements.
    tables
        Random attribute -> its pr-atom table (the distribution per context).
    paths
        The files the program was read from.
    """

    sorts: Mapping[str, tuple[str, ...]]
    attributes: Mapping[str, str]
    queries: tuple[PlogQuery, ...]
    random_rules: Mapping[str, RandomRule]
    pr_atoms: tuple[PrAtom, ...]
    rules: tuple[Rule, ...]
    conditions: tuple[Condition, ...]
    tables: Mapping[str, AttrTable]
    paths: tuple[str, ...]
    decl_spans: Mapping[str, SourceSpan] = field(default_factory=dict)

    def values(self, attr: str) -> tuple[str, ...]:
        """The possible values of ``attr`` (those of its sort)."""
        return self.sorts[self.attributes[attr]]

    def compile(self) -> CompiledPlog:
        """Compile to ProbLog and then to an arithmetic circuit (see :mod:`.compiled`).

        A random attribute of more than :data:`LARGE_ATTRIBUTE` values is
        warned about first (of more than :data:`MAX_ATTRIBUTE`, refused): the
        compiled circuit is smooth, so every choice of one value names all the
        others, and its size grows with the square of the values (2000
        values: about 15 s and 700 MB on the development machine; 100000 did
        not finish in ten minutes).
        """
        import warnings

        from engine.errors import EngineWarning, KnowledgeError
        from engine.plog.compiled import CompiledPlog

        for attr, rule in self.random_rules.items():
            n = len(self.values(attr))
            if n > MAX_ATTRIBUTE:
                raise KnowledgeError(
                    f"random attribute `{attr}` has {n} values, more than the {MAX_ATTRIBUTE} "
                    f"exact inference can take",
                    span=rule.span,
                    details=(f"the compiled circuit grows with the square of the values "
                             f"(2000 values: about 15 s and 700 MB; {n}: some "
                             f"{(n / 2000) ** 2 * 0.7:.0f} GB)",),
                    hint="give its sort fewer values, e.g. bins of a range",
                )
            if n > LARGE_ATTRIBUTE:
                warnings.warn(
                    f"{rule.span}: warning: random attribute `{attr}` has {n} values; exact "
                    f"inference grows with the square of that (2000 values: about 15 s and "
                    f"700 MB), so this may take long",
                    EngineWarning, stacklevel=2,
                )
        return CompiledPlog(self)

    def check_pair(self, pair: Pair, query: PlogQuery | None = None) -> None:
        """Raise :class:`UnknownName` (with did-you-mean) unless ``attr=value`` exists."""
        attr, value = pair
        sa, sv = query.locate(pair) if query is not None else (None, None)
        if attr not in self.attributes:
            raise UnknownName(
                _unknown("attribute", attr, self.attributes), span=sa
            )
        vals = self.values(attr)
        if value not in vals:
            raise UnknownName(_unknown_value(attr, value, vals), span=sv)


def _unknown(kind: str, name: str, candidates: Sequence[str] | Mapping[str, object]) -> str:
    msg = f"unknown {kind} `{name}`"
    hint = did_you_mean(name, list(candidates))
    if not hint and kind == "attribute":
        hint = takes_arguments(name, list(candidates))
    return f"{msg}. {hint}" if hint else msg


def takes_arguments(name: str, attributes: Sequence[str]) -> str | None:
    """The hint for an attribute written without its arguments (``leak`` of
    ``leak : room -> yesno``): its ground terms, a few of them; None if
    ``name`` is no such attribute."""
    ground = [a for a in attributes if a.startswith(f"{name}(")]
    if not ground:
        return None
    shown = ", ".join(f"`{a}`" for a in ground[:3]) + (", ..." if len(ground) > 3 else "")
    return f"`{name}` takes arguments: {shown}"


def _unknown_value(attr: str, value: str, values: Sequence[str]) -> str:
    msg = f"unknown value `{value}` of attribute `{attr}`"
    hint = did_you_mean(value, list(values))
    return f"{msg}. {hint}" if hint else msg


# ------------------------------------------------------------------ construction


def query_from_stmt(q: QueryStmt) -> PlogQuery:
    """Turn a parsed query statement into a :class:`PlogQuery`."""
    spans = [((a.attr, a.value), a.span, a.value_span) for a in q.target]
    obs: list[Pair] = []
    obs_not: list[Pair] = []
    do: list[Pair] = []
    for c in q.conditions:
        pair = (c.atom.attr, c.atom.value)
        spans.append((pair, c.atom.span, c.atom.value_span))
        if c.kind == "do":
            do.append(pair)
        elif c.atom.negated:
            obs_not.append(pair)
        else:
            obs.append(pair)
    return PlogQuery(
        tuple((a.attr, a.value) for a in q.target),
        tuple(obs),
        tuple(do),
        q.text,
        tuple(obs_not),
        q.span,
        tuple(spans),
    )


class _Problems:
    """The problems of one program, collected so that ``kbsdm check`` can list them all.

    Each independent unit (a declaration, a statement, a table row) is checked
    inside :meth:`each`; an error there is recorded and the unit skipped.  A
    stage whose problems would make later stages report follow-on errors (an
    undeclared attribute is then "unknown" everywhere) ends the checks with
    :meth:`stop`.  Repeats (one overlap found in many contexts) are kept once.
    """

    def __init__(self, paths: Sequence[str] = ()) -> None:
        self.errors: list[EngineError] = []
        self._seen: set[tuple[object, ...]] = set()
        self._paths = list(paths)

    def add(self, error: EngineError) -> None:
        key = (type(error), error.message, str(error.span), error.notes)
        if key not in self._seen:
            self._seen.add(key)
            self.errors.append(error)

    @contextmanager
    def each(self) -> Iterator[None]:
        try:
            yield
        except EngineError as exc:
            self.add(exc)

    def stop(self) -> None:
        """Raise the problems found so far, if any (see :func:`all_problems`), in
        file order (the files in the order given; errors without a place last)."""
        if self.errors:
            def where(e: EngineError) -> tuple[int, int, int]:
                s = e.span
                if s is None:
                    return (len(self._paths) + 1, 0, 0)
                f = self._paths.index(s.path) if s.path in self._paths else len(self._paths)
                return (f, s.line, s.column)

            raise first_of(sorted(self.errors, key=where))


def first_of(errors: Sequence[EngineError]) -> EngineError:
    """The first error, carrying the others: rendered after it (``also``) and listed
    in its ``all_errors`` attribute, as :func:`engine.compile.ground` does."""
    first = errors[0]
    if len(errors) > 1:
        first = type(first)(first.message, span=first.span, details=first.details,
                            notes=first.notes, hint=first.hint, also=errors[1:])
    first.all_errors = list(errors)  # type: ignore[attr-defined]
    return first


def all_problems(error: EngineError) -> list[EngineError]:
    """Every problem an error from :func:`build_program` stands for (itself when one)."""
    return list(getattr(error, "all_errors", None) or [error])


def build_program(statements: Sequence[Statement], paths: Sequence[str]) -> PlogProgram:
    """Check parsed statements and build a :class:`PlogProgram`.

    Every independent problem is found, not only the first: the error raised
    is the first one in file order, with the others rendered after it and
    listed in its ``all_errors`` attribute (:func:`all_problems`).  (Problems
    in the declarations end the checks there: an undeclared sort or attribute
    would make every use of it an error too.)

    Raises
    ------
    KnowledgeError
        (or a subclass) naming the file, line and column of the first problem.
    """
    problems = _Problems(paths)
    sorts: dict[str, tuple[str, ...]] = {}
    sort_spans: dict[str, SourceSpan] = {}
    decls: list[AttrDecl] = []
    domain_decls: list[DomainDecl] = []
    for st in statements:
        if isinstance(st, DomainDecl):
            domain_decls.append(st)
        elif isinstance(st, SortDecl):
            with problems.each():
                if st.name in sorts:
                    raise KnowledgeError(
                        f"sort `{st.name}` is declared twice",
                        span=st.span,
                        notes=[Note("first declaration", sort_spans[st.name])],
                    )
                if not st.values:  # (the parser refuses `{}` and `{3..1}`)
                    raise KnowledgeError(f"sort `{st.name}` is empty", span=st.span)
                sorts[st.name] = st.values
                sort_spans[st.name] = st.span
        elif isinstance(st, AttrDecl):
            decls.append(st)

    attributes: dict[str, str] = {}
    decl_spans: dict[str, SourceSpan] = {}
    by_name: dict[str, AttrDecl] = {}
    for d in decls:
        with problems.each():
            if d.name in by_name:
                raise KnowledgeError(
                    f"attribute `{d.name}` is declared twice",
                    span=d.span,
                    notes=[Note("first declaration", by_name[d.name].span)],
                )
            if d.name in sorts:
                raise KnowledgeError(
                    f"`{d.name}` is both a sort and an attribute", span=d.span
                )
            for s in (*d.params, d.sort):
                if s not in sorts:
                    hint = did_you_mean(s, list(sorts))
                    raise KBGroundingError(
                        f"unknown sort `{s}` in declaration of attribute `{d.name}`"
                        + (f". {hint}" if hint else ""),
                        span=d.sort_span if s == d.sort else d.span,
                    )
            by_name[d.name] = d
            for combo in itertools.product(*(sorts[p] for p in d.params)):
                name = render_term(d.name, combo)
                attributes[name] = d.sort
                decl_spans[name] = d.span

    domains: dict[str, str] = {}
    for dd in domain_decls:
        for sort, var, span in dd.pairs:
            with problems.each():
                if sort not in sorts:
                    hint = did_you_mean(sort, list(sorts))
                    raise KBGroundingError(
                        f"unknown sort `{sort}` in `#domain`" + (f". {hint}" if hint else ""),
                        span=span,
                    )
                domains[var] = sort
    problems.stop()  # (a missing declaration would make every use of it an error)

    randoms: list[RandomRule] = []
    prs: list[PrAtom] = []
    rules: list[Rule] = []
    conds: list[Condition] = []
    queries: list[QueryStmt] = []
    failed_random: set[str] = set()  # (their pr-atoms are not orphans: say nothing)
    for st0 in statements:
        if isinstance(st0, RandomRule):
            failed_random.add(st0.base)
        with problems.each():
            for st in list(ground_statement(st0, by_name, sorts, domains)):
                if isinstance(st, RandomRule):
                    randoms.append(st)
                elif isinstance(st, PrAtom):
                    prs.append(st)
                elif isinstance(st, Rule):
                    rules.append(st)
                elif isinstance(st, Condition):
                    conds.append(st)
                elif isinstance(st, QueryStmt):
                    queries.append(st)
            if isinstance(st0, RandomRule):
                failed_random.discard(st0.base)

    ctx = _Checker(sorts, attributes)
    random_rules: dict[str, RandomRule] = {}
    for r in randoms:
        with problems.each():
            ctx.attr(r.attr, r.attr_span)
            if r.attr in random_rules:
                raise KnowledgeError(
                    f"attribute `{r.attr}` has two random selection rules",
                    span=r.span,
                    notes=[Note("first rule", random_rules[r.attr].span)],
                )
            random_rules[r.attr] = r
            ctx.body(r.body)
    checked: list[PrAtom] = []  # (the tables are built from these: no follow-on errors)
    for p in prs:
        with problems.each():
            ctx.attr(p.attr, p.attr_span)
            ctx.value(p.attr, p.value, p.value_span)
            ctx.body(p.body)
            rr = random_rules.get(p.attr)
            if rr is None and p.base in failed_random:
                continue
            if rr is None:
                raise KnowledgeError(
                    f"pr-atom for `{p.attr}`, which has no random selection rule",
                    span=p.span,
                    hint=f"add `random({p.attr}).`",
                )
            if p.label is not None and rr.label is not None and p.label != rr.label:
                raise KnowledgeError(
                    f"pr-atom label `{p.label}` does not match the random selection rule"
                    f" `[{rr.label}] random({p.attr})`",
                    span=p.span,
                    notes=[Note("random selection rule", rr.span)],
                )
            checked.append(p)
    for ru in rules:
        with problems.each():
            if isinstance(ru.head, AttrAtom):
                ctx.attr(ru.head.attr, ru.head.span)
                ctx.value(ru.head.attr, ru.head.value, ru.head.value_span)
            elif isinstance(ru.head, PredAtom):
                ctx.pred(ru.head)
            ctx.body(ru.body)
    first_do: dict[str, Condition] = {}
    for c in conds:
        with problems.each():
            ctx.attr(c.atom.attr, c.atom.span)
            ctx.value(c.atom.attr, c.atom.value, c.atom.value_span)
            if c.kind == "do":
                other = first_do.setdefault(c.atom.attr, c)
                if other.atom.value != c.atom.value:
                    raise KnowledgeError(
                        f"contradictory interventions: do({other.atom}) and do({c.atom})",
                        span=c.span,
                        notes=[Note(f"do({other.atom})", other.span)],
                        hint=f"`{c.atom.attr}` can be set to one value only",
                    )

    plog_queries = []
    for q in queries:
        with problems.each():
            pq = query_from_stmt(q)
            for pair in (*pq.target, *pq.observed, *pq.observed_not, *pq.do):
                sa, sv = pq.locate(pair)
                ctx.attr(pair[0], sa, query=True)
                ctx.value(pair[0], pair[1], sv, query=True)
            interventions(pq)
            plog_queries.append(pq)

    # (a program-level do(a=v) cuts a's random rule and the rules deriving a in
    # every query: a query's do may replace it, never remove it, so no world
    # reaches a's pr-atoms, their sums and overlaps are not errors, and a cycle
    # through those rules is no cycle; QA 20 found both refused)
    cut = set(first_do)
    _check_acyclic(random_rules, checked, rules, problems)
    _check_stratified(rules, sorts, attributes, problems, cut=cut)
    total = {a for a, r in random_rules.items() if not r.body}
    tables = {}
    from engine.plog.worlds import Worlds

    worlds = Worlds(sorts, attributes, random_rules, rules, conds)  # (grounded on first use)
    for a in random_rules:
        mine = [p for p in checked if p.attr == a]
        table = _table(a, mine, sorts, attributes, total, problems, random_rules[a], worlds,
                       cut=a in cut)
        if table is not None:
            tables[a] = table
    problems.stop()
    return PlogProgram(
        sorts=MappingProxyType(dict(sorts)),
        attributes=MappingProxyType(attributes),
        queries=tuple(plog_queries),
        random_rules=MappingProxyType(random_rules),
        pr_atoms=tuple(prs),
        rules=tuple(rules),
        conditions=tuple(conds),
        tables=MappingProxyType(tables),
        paths=tuple(paths),
        decl_spans=MappingProxyType(decl_spans),
    )


def interventions(query: PlogQuery) -> dict[str, str]:
    """A query's ``do(a=v)`` as a mapping; two values for one attribute are an error.

    Raises
    ------
    ImpossibleObservation
        ``do(a=v), do(a=w)`` with ``v != w``: no world has both (before, the
        last one silently won).
    """
    out: dict[str, str] = {}
    for attr, value in query.do:
        if out.setdefault(attr, value) != value:
            sa, _ = query.locate((attr, value))
            raise ImpossibleObservation(
                f"contradictory interventions: do({attr}={out[attr]}) and do({attr}={value})",
                span=sa,
                hint=f"`{attr}` can be set to one value only",
            )
    return out


class _Checker:
    """Name checks with did-you-mean, raised at the offending token."""

    def __init__(self, sorts: Mapping[str, tuple[str, ...]], attributes: Mapping[str, str]):
        self.sorts = sorts
        self.attributes = attributes

    def attr(self, name: str, span: SourceSpan | None, query: bool = False) -> None:
        if name not in self.attributes:
            cls = UnknownName if query else KBGroundingError
            raise cls(_unknown("attribute", name, self.attributes), span=span)

    def value(self, attr: str, value: str, span: SourceSpan | None, query: bool = False) -> None:
        vals = self.sorts[self.attributes[attr]]
        if value not in vals:
            cls = UnknownName if query else KBGroundingError
            raise cls(_unknown_value(attr, value, vals), span=span)

    def pred(self, atom: PredAtom) -> None:
        is_attr = atom.name in self.attributes or any(
            a.startswith(atom.name + "(") for a in self.attributes
        )
        if is_attr:
            term = render_term(atom.name, atom.args)
            raise KBSyntaxError(
                f"attribute `{term}` used without a value; write `{term}=<value>`",
                span=atom.span,
            )

    def body(self, body: Body) -> None:
        for lit in body:
            a = lit.atom
            if isinstance(a, AttrAtom):
                self.attr(a.attr, a.span)
                self.value(a.attr, a.value, a.value_span)
            else:
                self.pred(a)


# ------------------------------------------------------------- dependency cycles

#: An edge of the dependency graph: (depender, dependee, statement, random):
#: ``random`` when the statement is a pr-atom or a random selection rule.
_Edge = tuple[ParentKey, ParentKey, PrAtom | RandomRule | Rule, bool]


def _dependency_edges(
    random_rules: Mapping[str, RandomRule], prs: Sequence[PrAtom], rules: Sequence[Rule]
) -> list[_Edge]:
    """Who depends on whom: the head of each statement on its body's atoms."""
    edges: list[_Edge] = []
    for attr, rr in random_rules.items():
        edges += [(("attr", attr), parent_of(lit), rr, True) for lit in rr.body]
    for p in prs:
        edges += [(("attr", p.attr), parent_of(lit), p, True) for lit in p.body]
    for ru in rules:
        if ru.head is None:
            continue
        head: ParentKey = (
            ("attr", ru.head.attr)
            if isinstance(ru.head, AttrAtom)
            else ("pred", str(ru.head))
        )
        edges += [(head, parent_of(lit), ru, False) for lit in ru.body]
    # In file order, so that the error names the first statement of a cycle.
    return sorted(edges, key=lambda e: (e[2].span.path, e[2].span.line, e[2].span.column))


def _components(edges: Sequence[_Edge]) -> dict[ParentKey, int]:
    """Strongly connected components (Tarjan, iterative): node -> component id."""
    succ: dict[ParentKey, list[ParentKey]] = {}
    for u, v, _, _ in edges:
        succ.setdefault(u, []).append(v)
        succ.setdefault(v, [])
    index: dict[ParentKey, int] = {}
    low: dict[ParentKey, int] = {}
    comp: dict[ParentKey, int] = {}
    stack: list[ParentKey] = []
    for root in succ:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            node, i = work.pop()
            if i == 0:
                index[node] = low[node] = len(index)
                stack.append(node)
            if i < len(succ[node]):
                work.append((node, i + 1))
                nxt = succ[node][i]
                if nxt not in index:
                    work.append((nxt, 0))
                elif nxt not in comp:
                    low[node] = min(low[node], index[nxt])
                continue
            if low[node] == index[node]:
                while True:
                    member = stack.pop()
                    comp[member] = index[node]
                    if member == node:
                        break
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
    return comp


def _path(
    edges: Sequence[_Edge], start: ParentKey, goal: ParentKey, allowed: set[ParentKey]
) -> list[_Edge]:
    """The edges of a shortest path from ``start`` to ``goal`` inside ``allowed``."""
    by_node: dict[ParentKey, list[_Edge]] = {}
    for e in edges:
        by_node.setdefault(e[0], []).append(e)
    came: dict[ParentKey, _Edge | None] = {start: None}
    queue = [start]
    for node in queue:
        if node == goal:
            break
        for e in by_node.get(node, ()):
            if e[1] in allowed and e[1] not in came:
                came[e[1]] = e
                queue.append(e[1])
    path: list[_Edge] = []
    node = goal
    while came[node] is not None:
        e = came[node]
        assert e is not None
        path.append(e)
        node = e[0]
    return path[::-1]


def _check_acyclic(
    random_rules: Mapping[str, RandomRule], prs: Sequence[PrAtom], rules: Sequence[Rule],
    problems: _Problems,
) -> None:
    """Refuse a dependency cycle through a random attribute's distribution.

    P-log gives such a program a meaning (``x`` conditioned on ``y`` and ``y``
    on ``x``: every world has a weight), but the ProbLog translation derives
    each random attribute from its parents, so a cycle leaves both without a
    value and every probability 0.  Cycles among ordinary rules alone are
    fine (ProbLog evaluates recursion).

    Each cyclic component is one problem, added to ``problems``: a
    :class:`KnowledgeError` at the first pr-atom or random selection rule on
    the cycle, with every statement on it as a note.
    """
    edges = _dependency_edges(random_rules, prs, rules)
    comp = _components(edges)
    reported: set[int] = set()
    for u, v, stmt, is_random in edges:
        if not is_random or comp[u] != comp[v] or comp[u] in reported:
            continue
        reported.add(comp[u])
        members = {n for n, c in comp.items() if c == comp[u]}
        cycle = [(u, v, stmt, is_random), *_path(edges, v, u, members)] if u != v else [
            (u, v, stmt, is_random)
        ]
        names = list(dict.fromkeys(n for n, _, _, r in cycle if n[0] == "attr" and r))
        shown = " and ".join(f"`{n[1]}`" for n in names)
        chain = " -> ".join([cycle[0][0][1], *(e[1][1] for e in cycle)])
        message = (
            f"random attribute {shown} depends on itself"
            if len(cycle) == 1
            else f"random attributes {shown} depend on each other in a cycle"
            if len(names) > 1
            else f"random attribute {shown} depends on itself through a cycle"
        )
        problems.add(KnowledgeError(
            message,
            span=stmt.span,
            details=[f"dependencies: {chain}"],
            notes=[
                Note(f"`{a[1]}` depends on `{b[1]}` here", s.span) for a, b, s, _ in cycle
            ],
            hint="kbsdm translates P-log into ProbLog, which needs the dependencies "
            "among random attributes to be acyclic; condition only one of them on the other",
        ))


def negation_cycles(
    rules: Sequence[Rule], values: Callable[[str], Sequence[str]],
    cut: Iterable[str] = (),
) -> list[list[tuple[str, str, Rule]]]:
    """The cycles of ordinary rules through ``not``, one per strongly
    connected component that has one (empty: negation is stratified).

    The graph is over ground atoms: ``p(c)``, and ``attr=value`` for an
    attribute's values; a rule's head depends on each atom of its body, the
    edge marked when the literal is under ``not``.  ``attr != v`` depends on
    the node ``attr!=``, which depends on every value of ``attr`` (as ProbLog
    grounds the translation's ``aux_ne_attr(v) :- av_attr(X), X \\= v``,
    ``v`` included; one node per attribute keeps the graph linear in the
    rules).  A marked edge inside a component is a cycle through ``not``: the
    answer sets of such rules (P-log's possible worlds) are not ProbLog's
    well-founded model, which drops odd loops (``p :- x = a, not p.`` removes
    the worlds with ``x = a``) and cannot express even ones (several stable
    models).  Rules deriving an attribute of ``cut`` (a program-level ``do``)
    are left out, as the translation leaves them out.  Each cycle is its
    edges ``(head, body atom, rule)`` from the component's first marked edge
    in file order, the ``attr!=`` steps left out.
    """
    cut = set(cut)
    edges: list[tuple[str, str, Rule | None, bool]] = []
    inequalities: set[str] = set()
    for ru in sorted(rules, key=lambda r: (r.span.path, r.span.line, r.span.column)):
        if ru.head is None or (isinstance(ru.head, AttrAtom) and ru.head.attr in cut):
            continue
        head = (f"{ru.head.attr}={ru.head.value}" if isinstance(ru.head, AttrAtom)
                else str(ru.head))
        for lit in ru.body:
            a = lit.atom
            if isinstance(a, PredAtom):
                body = str(a)
            elif a.negated:
                body = f"{a.attr}!="
                inequalities.add(a.attr)
            else:
                body = f"{a.attr}={a.value}"
            edges.append((head, body, ru, lit.naf))
    for attr in sorted(inequalities):
        edges += [(f"{attr}!=", f"{attr}={w}", None, False) for w in values(attr)]
    comp = _components(edges)  # type: ignore[arg-type]
    cycles: list[list[tuple[str, str, Rule]]] = []
    reported: set[int] = set()
    for u, v, rule, naf in edges:
        if not naf or comp[u] != comp[v] or comp[u] in reported:  # type: ignore[index]
            continue
        reported.add(comp[u])  # type: ignore[index]
        members = {n for n, c in comp.items() if c == comp[u]}  # type: ignore[index]
        back = _path(edges, v, u, members) if u != v else []  # type: ignore[arg-type]
        steps = [(u, v, rule), *((a, b, r) for a, b, r, _ in back)]
        # (an `x!=` step: the inequality's rule edge, then its value edge)
        merged: list[tuple[str, str, Rule]] = []
        for a, b, r in steps:
            if r is None and merged:
                merged[-1] = (merged[-1][0], b, merged[-1][2])
            elif r is not None:
                merged.append((a, b, r))
        cycles.append(merged)
    return cycles


def _check_stratified(
    rules: Sequence[Rule], sorts: Mapping[str, tuple[str, ...]],
    attributes: Mapping[str, str], problems: _Problems, cut: Iterable[str] = (),
) -> None:
    """Refuse every cycle of rules through ``not`` (see :func:`negation_cycles`).

    ProbLog grounds only what a query needs, so a cycle nothing depends on
    was dropped without a word, and with it the worlds it removes or
    multiplies: ``p :- x = a, not p.`` gave P(x=a) = 0.5 where P-log gives 0
    (QA 20).  kbsdm's P-log needs its negation stratified.  (An attribute
    the checks found unknown has no values here: its error stands.)
    """
    def values(attr: str) -> Sequence[str]:
        return sorts[attributes[attr]] if attr in attributes else ()

    for cycle in negation_cycles(rules, values, cut):
        problems.add(cycle_error(cycle))


def cycle_error(cycle: Sequence[tuple[str, str, Rule]],
                details: Sequence[str] = ()) -> KnowledgeError:
    """The error for one cycle of :func:`negation_cycles`, at its first rule,
    the others as notes."""
    chain = " -> ".join([cycle[0][0], *(b for _, b, _ in cycle)])
    return KnowledgeError(
        f"the rules form a cycle through `not`: {chain}",
        span=cycle[0][2].span,
        details=details,
        notes=[Note(f"`{rule_text(r)}`", r.span) for _, _, r in cycle[1:]],
        hint="P-log reads such rules as answer sets, which may remove worlds (an odd "
        "cycle, `p :- not p`) or split them (an even one, `p :- not q. q :- not p.`); "
        "kbsdm evaluates P-log through ProbLog, which needs negation without cycles: "
        "make one of the atoms a random attribute, or write the constraint `:- Body.`",
    )


# ------------------------------------------------------------------- pr tables


def holds(lit: Literal, row: Mapping[ParentKey, str | None]) -> bool:
    """Truth of a body literal in a context row (parents missing from row: no)."""
    a = lit.atom
    if isinstance(a, AttrAtom):
        v = row.get(("attr", a.attr))
        val = (v is not None and v != a.value) if a.negated else v == a.value
    else:
        val = row.get(("pred", str(a))) == "true"
    return val != lit.naf


def parent_of(lit: Literal) -> ParentKey:
    a = lit.atom
    return ("attr", a.attr) if isinstance(a, AttrAtom) else ("pred", str(a))


def _table(
    attr: str,
    prs: list[PrAtom],
    sorts: Mapping[str, tuple[str, ...]],
    attributes: Mapping[str, str],
    total: set[str],
    problems: _Problems,
    rule: RandomRule | None = None,
    worlds: Worlds | None = None,
    cut: bool = False,
) -> AttrTable | None:
    """Enumerate the contexts of ``attr``'s pr-atoms and check each one.

    Every context is checked (a sum above 1 in two rows is two problems);
    None when some context is refused.  A context is refused only if some
    possible world has it together with the random selection rule's body
    (asked of ``worlds``, only for contexts that fail the checks): P-log's
    condition, so that e.g. ``pr(busy=yes | weekend=yes)`` and
    ``pr(busy=yes | day=mon)`` may coexist when ``weekend`` is derived from
    ``day``.  ``cut``: the program intervenes on ``attr`` (``do``), so no
    world reaches any context.
    """
    values = sorts[attributes[attr]]
    parents: list[ParentKey] = []
    for p in prs:
        for lit in p.body:
            k = parent_of(lit)
            if k not in parents:
                parents.append(k)
    domains: list[list[str | None]] = []
    for k in parents:
        if k[0] == "pred":
            domains.append(["true", "false"])
        else:
            dom: list[str | None] = list(sorts[attributes[k[1]]])
            if k[1] not in total:
                dom.append(None)
            domains.append(dom)
    rows = []
    unreachable = []
    ok = True

    def refuse(errors: list[EngineError], row: dict[ParentKey, str | None]) -> None:
        nonlocal ok
        body = rule.body if rule is not None else ()
        if not cut and (worlds is None or worlds.possible(row.items(), body)):
            for e in errors:
                problems.add(e)
            ok = False
        else:
            unreachable.extend((tuple(row.items()), e) for e in errors)
            # the attribute still takes a value there (uniform: no possible world
            # has the context, so the numbers do not matter), or constraints on
            # its value could no longer remove the worlds that made the context
            # impossible (`:- p = x, a = v1.` and `:- p = x, a = v2.` above a
            # context p = x: without a value for `a` those worlds survived)
            rows.append(Row(tuple(row.items()),
                            tuple((v, Fraction(1, len(values))) for v in values)))

    for combo in itertools.product(*domains):
        row = dict(zip(parents, combo, strict=True))
        assigned: dict[str, PrAtom] = {}
        overlaps: list[EngineError] = []
        for p in prs:
            if all(holds(lit, row) for lit in p.body):
                if p.value in assigned:
                    overlaps.append(_overlap(assigned[p.value], p, row))
                assigned[p.value] = p
        if overlaps:  # (its sum would count one value twice)
            refuse(overlaps, row)
            continue
        s = sum((p.prob for p in assigned.values()), Fraction(0))
        rest = [v for v in values if v not in assigned]
        if s > 1 or (s < 1 and not rest):
            refuse([_sum_not_one(attr, list(assigned.values()), row, s)], row)
            continue
        probs = {v: assigned[v].prob for v in values if v in assigned}
        if rest:
            share = (1 - s) / len(rest)
            probs.update({v: share for v in rest})
        ordered = tuple((v, probs[v]) for v in values if probs[v] > 0)
        rows.append(Row(tuple(row.items()), ordered))
    return AttrTable(attr, tuple(parents), tuple(rows), tuple(unreachable)) if ok else None


def check_reachable(program: PlogProgram, do: Mapping[str, str]) -> None:
    """Raise the error of a context left out as unreachable (see :class:`AttrTable`)
    that the interventions ``do`` make possible: ``do(weekend=yes)`` cuts the
    rules deriving ``weekend`` from ``day``, so ``weekend=yes, day=mon`` is a
    world then, where two pr-atoms for one value apply together."""
    own = {c.atom.attr: c.atom.value for c in program.conditions if c.kind == "do"}
    pending = [(a, t) for a, t in program.tables.items() if t.unreachable and a not in do]
    if not pending or dict(do) == own:
        return
    from engine.plog.worlds import Worlds

    worlds = Worlds(program.sorts, program.attributes, program.random_rules, program.rules,
                    program.conditions, do)
    under = ", ".join(f"do({a}={v})" for a, v in do.items())
    for attr, table in pending:
        body = program.random_rules[attr].body
        for row, error in table.unreachable:
            if worlds.possible(row, body):
                raise type(error)(
                    error.message,
                    span=error.span,
                    details=[*error.details, f"no world has that context without {under},"
                             " which cuts the rules that rule it out"],
                    notes=error.notes,
                    hint=error.hint,
                )


def describe_context(row: Mapping[ParentKey, str | None], prs: Sequence[PrAtom]) -> str:
    """``identity=student, busy`` for the parents the given pr-atoms mention."""
    keys: list[ParentKey] = []
    for p in prs:
        for lit in p.body:
            k = parent_of(lit)
            if k not in keys:
                keys.append(k)
    parts = []
    for k in keys:
        v = row[k]
        if k[0] == "pred":
            parts.append(k[1] if v == "true" else f"not {k[1]}")
        else:
            parts.append(f"{k[1]}={v}" if v is not None else f"{k[1]} has no value")
    return ", ".join(parts)


def _overlap(first: PrAtom, second: PrAtom, row: Mapping[ParentKey, str | None]
             ) -> KnowledgeError:
    ctx = describe_context(row, [first, second])
    return KnowledgeError(
        f"two pr-atoms for `{second.attr}={second.value}` can apply together",
        span=second.span,
        details=[f"both apply when {ctx}" if ctx else "both apply unconditionally"],
        notes=[Note(str(first), first.span), Note(str(second), second.span)],
        hint="make the bodies exclusive, or merge the two rules",
    )


def _sum_not_one(
    attr: str, prs: list[PrAtom], row: Mapping[ParentKey, str | None], s: Fraction
) -> KnowledgeError:
    """The error for a context whose pr-atoms sum above 1, or below 1 with every value named."""
    prs = sorted(prs, key=lambda p: (p.span.path, p.span.line, p.span.column))
    ctx = describe_context(row, prs)
    where = f" when {ctx}" if ctx else ""
    above = s > 1
    return KnowledgeError(
        f"probabilities of `{attr}` sum to {s} ({'above' if above else 'below'} 1){where}"
        + ("" if above else ", and every value has a pr-atom"),
        span=prs[-1].span,
        notes=[Note(str(p), p.span) for p in prs],
        hint=None if above else "make them sum to 1, or leave one value without a "
        "pr-atom: it takes the rest (P-log's indifference)",
    )
