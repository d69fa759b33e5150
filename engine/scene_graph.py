"""Scene graphs as facts, their union, and CALCphi potentials read from kb files.

A *local scene graph* is what the robot perceives at one location, written as
ASP facts::

    detected(cup, l3). detected(cabinet, l3).
    rel(cup, in, cabinet).

``rel/3`` relates objects detected in the same local graph.  The *global
scene graph* is the union of the local graphs of the visited locations, a
networkx ``MultiDiGraph`` whose nodes are object *instances*: two cups are
told apart by where they were seen, so node ids are ``type@location``
(``cup@l3``).  Edges carry the predicate as their key.

Names are ASP constants: lowercase, words joined by ``_``.  :func:`symbol_name`
turns AI2-THOR types (``CounterTop``) and Visual Genome predicates
(``in front of``) into such names (``counter_top``, ``in_front_of``).

:class:`ScenePotentials` reads the generated knowledge file of CALCphi
potentials (``kb/search/learned.lp``, written by
``domains.search.potentials``)::

    potential(cup, in, cabinet, "0.42").     % v, v' and the relation v r v'
    potential_cooccur(cup, cabinet, "0.5").  % v and v' (whatever their relations)
    potential_without(cup, cabinet, "0.2").  % v without v'
    potential_neither(cup, cabinet, "3.1").  % neither v nor v'

each a ratio over the images that contain ``v`` or ``v'`` (``neither`` may
exceed 1).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import networkx as nx

from engine.errors import (
    EngineError,
    KBSyntaxError,
    KnowledgeError,
    Note,
    SourceSpan,
    did_you_mean,
)

if TYPE_CHECKING:
    import clingo

__all__ = [
    "Fact",
    "GlobalSceneGraph",
    "LocalSceneGraph",
    "ScenePotentials",
    "instance_id",
    "parse_facts",
    "symbol_name",
]

_NAME = re.compile(r"^[a-z][A-Za-z0-9_]*$")
#: Potentials whose two types can be swapped (images with both, with neither).
SYMMETRIC = frozenset({"potential_cooccur", "potential_neither"})


def symbol_name(text: str) -> str:
    """An ASP constant for an object type or predicate name.

    Examples
    --------
    >>> symbol_name("CounterTop"), symbol_name("TVStand"), symbol_name("in front of")
    ('counter_top', 'tv_stand', 'in_front_of')
    """
    s = re.sub(r"([a-z0-9])([A-Z])", r"\1_\2", text.strip())
    s = re.sub(r"([A-Z]+)([A-Z][a-z])", r"\1_\2", s)
    s = re.sub(r"[^A-Za-z0-9]+", "_", s).strip("_").lower()
    if not s or not s[0].isalpha():
        s = "o_" + s
    return s


def instance_id(obj: str, location: str) -> str:
    """Node id of an object instance in the global graph: ``type@location``."""
    return f"{obj}@{location}"


def _check_name(name: str, what: str) -> str:
    if not _NAME.match(name):
        raise EngineError(
            f"{what} `{name}` is not an ASP constant",
            hint=f"use a lowercase name such as `{symbol_name(name)}`",
        )
    return name


# ------------------------------------------------------------------ fact parsing
@dataclass(frozen=True)
class Fact:
    """One ground fact: predicate name, arguments as text, and where it was read."""

    name: str
    args: tuple[str, ...]
    span: SourceSpan


def parse_facts(text: str, path: str) -> list[Fact]:
    """Ground facts of ``text`` with their locations (clingo's parser)."""
    import clingo
    from clingo import ast

    from engine.asp import check_text

    check_text(text, path)  # before clingo: it crashes on non-ASCII names
    lines = text.split("\n")
    facts: list[Fact] = []
    errors: list[str] = []

    bad: list[
        KnowledgeError
    ] = []  # raised after parsing: clingo rebuilds callback errors without spans

    def on_statement(stmt: Any) -> None:
        if (
            stmt.ast_type
            in (ast.ASTType.Program, getattr(ast.ASTType, "Comment", None))
            or bad
        ):
            return
        loc = stmt.location
        span = SourceSpan(  # (clingo's columns count bytes; ours characters)
            path, loc.begin.line, loc.begin.column, loc.end.line, loc.end.column - 1
        ).in_characters(lines)
        sym = None
        if (
            stmt.ast_type == ast.ASTType.Rule
            and not len(stmt.body)
            and stmt.head.ast_type == ast.ASTType.Literal
        ):
            try:
                sym = clingo.parse_term(str(stmt.head))
            except (RuntimeError, ValueError):
                sym = None
        if sym is None or sym.type != clingo.SymbolType.Function or sym.negative:
            bad.append(
                KnowledgeError("expected a ground fact", span=span, details=[str(stmt)])
            )
            return
        facts.append(Fact(sym.name, tuple(_arg(a) for a in sym.arguments), span))

    def logger(_code: Any, message: str) -> None:
        errors.append(message)

    try:
        ast.parse_string(text, on_statement, logger=logger, message_limit=5)
    except RuntimeError:
        first = errors[0].strip() if errors else f"{path}: syntax error"
        m = re.match(r"<string>:(\d+):(\d+)(?:-(\d+))?:\s*error:\s*(.*)", first)
        if m:
            span = SourceSpan(path, int(m.group(1)), int(m.group(2))).in_characters(lines)
            raise KBSyntaxError(m.group(4).splitlines()[0], span=span) from None
        raise KBSyntaxError(first.splitlines()[0]) from None
    if bad:
        raise bad[0]
    return facts


def _arg(sym: clingo.Symbol) -> str:
    import clingo

    return sym.string if sym.type == clingo.SymbolType.String else str(sym)


#: The arguments of the scene-graph facts, as named in errors.
_ROLES = {
    "detected": ("object", "location"),
    "rel": ("subject", "predicate", "object", "location"),
}


def _check_fact(f: Fact, roles: Sequence[str], known: Sequence[str]) -> None:
    """Refuse a scene-graph fact whose predicate is unknown or whose names are no constants.

    ``roles`` names the arguments of ``f`` (``object``, ``location`` ...);
    ``known`` are the predicates a scene-graph text may hold.
    """
    if f.name not in known:
        raise KnowledgeError(
            f"unknown fact `{f.name}/{len(f.args)}` in a scene graph; it holds only "
            + " and ".join(f"`{k}`" for k in known)
            + " facts",
            span=f.span,
            hint=did_you_mean(f.name, known),
        )
    for role, arg in zip(roles, f.args, strict=False):
        if not _NAME.match(arg):
            raise KnowledgeError(
                f"{role} `{arg}` of `{f.name}` is not an ASP constant",
                span=f.span,
                hint=f"use a lowercase name such as `{symbol_name(arg)}`",
            )


def _read(path: str | Path) -> str:
    """The UTF-8 text of a scene-graph file (errors located, as for knowledge files)."""
    from engine.knowledge import read_text

    return read_text(path)


# ----------------------------------------------------------------- local graphs
@dataclass(frozen=True)
class LocalSceneGraph:
    """The objects and relations perceived at one location.

    Attributes
    ----------
    location
        Where the graph was perceived.
    objects
        Detected object types, sorted, each once.
    relations
        ``(subject, predicate, object)`` triples between detected types.
    """

    location: str
    objects: tuple[str, ...]
    relations: tuple[tuple[str, str, str], ...] = ()

    def __post_init__(self) -> None:
        _check_name(self.location, "location")
        objs = tuple(sorted(set(self.objects)))
        for o in objs:
            _check_name(o, "object")
        rels = tuple(sorted(set(self.relations)))
        for s, p, o in rels:
            _check_name(p, "predicate")
            for x in (s, o):
                if x not in objs:
                    raise EngineError(
                        f"relation `rel({s}, {p}, {o})` at `{self.location}` names `{x}`,"
                        " which is not detected there"
                    )
        object.__setattr__(self, "objects", objs)
        object.__setattr__(self, "relations", rels)

    def to_text(self) -> str:
        """ASP facts, one per line (parsed back by :meth:`from_text`)."""
        lines = [f"detected({o}, {self.location})." for o in self.objects]
        lines += [f"rel({s}, {p}, {o})." for s, p, o in self.relations]
        return "\n".join(lines) + "\n"

    def to_symbols(self) -> list[clingo.Symbol]:
        """The same facts as clingo symbols (for ``Control.assign_external`` etc.)."""
        import clingo

        F = clingo.Function
        out = [F("detected", [F(o), F(self.location)]) for o in self.objects]
        out += [F("rel", [F(s), F(p), F(o)]) for s, p, o in self.relations]
        return out

    @classmethod
    def from_symbols(
        cls, symbols: Iterable[clingo.Symbol], location: str | None = None
    ) -> LocalSceneGraph:
        """Build from ``detected/2`` and ``rel/3`` symbols (others are ignored)."""
        import clingo

        text = "".join(f"{s}.\n" for s in symbols
                       if s.type == clingo.SymbolType.Function and s.name in ("detected", "rel"))
        return cls.from_text(text, location=location)

    @classmethod
    def from_text(
        cls, text: str, location: str | None = None, *, path: str = "<string>"
    ) -> LocalSceneGraph:
        """Parse ``detected(O, L).`` and ``rel(O1, P, O2).`` facts of one location.

        Raises
        ------
        KnowledgeError
            ``path:line:col: error: ...`` for a fact at a second location, a
            wrong arity, a relation on an object not detected, a name that
            is not an ASP constant (``"Cup"``, ``3``, ``f(x)``), or any other
            fact (``detcted(cup, l1)``: a scene graph holds only these two).
        """
        objs: list[str] = []
        rels: list[tuple[tuple[str, str, str], SourceSpan]] = []
        loc = location
        for f in parse_facts(text, path):
            _check_fact(f, _ROLES.get(f.name, ()), ("detected", "rel"))
            if f.name == "detected":
                if len(f.args) != 2:
                    raise KnowledgeError(
                        "`detected` takes 2 arguments (object, location)", span=f.span
                    )
                if loc is None:
                    loc = f.args[1]
                elif f.args[1] != loc:
                    raise KnowledgeError(
                        f"a local scene graph has one location; `{f.args[1]}` after `{loc}`",
                        span=f.span,
                        hint="build one LocalSceneGraph per location and merge them",
                    )
                objs.append(f.args[0])
            elif f.name == "rel":
                if len(f.args) != 3:
                    raise KnowledgeError(
                        "`rel` takes 3 arguments (subject, predicate, object)",
                        span=f.span,
                    )
                rels.append(((f.args[0], f.args[1], f.args[2]), f.span))
        if loc is None:
            raise EngineError(
                "a local scene graph needs a location: no `detected/2` fact and none given"
            )
        for (s, p, o), span in rels:
            for x in (s, o):
                if x not in objs:
                    raise KnowledgeError(
                        f"`rel({s}, {p}, {o})` names `{x}`, which is not detected",
                        span=span,
                    )
        return cls(loc, tuple(objs), tuple(r for r, _ in rels))


# ---------------------------------------------------------------- global graph
@dataclass(frozen=True)
class GlobalSceneGraph:
    """The union of local scene graphs (immutable; :meth:`merge` returns a new one).

    ``graph`` is a networkx ``MultiDiGraph``: nodes ``type@location`` with
    attributes ``type`` and ``location``; edges ``(u, v, key=predicate)``.
    """

    graph: nx.MultiDiGraph = field(default_factory=nx.MultiDiGraph)

    @classmethod
    def union(cls, locals_: Iterable[LocalSceneGraph]) -> GlobalSceneGraph:
        """The global graph of several local graphs."""
        g = nx.MultiDiGraph()
        for local in locals_:
            _add(g, local)
        return cls(g)

    def merge(self, local: LocalSceneGraph) -> GlobalSceneGraph:
        """A new global graph with ``local`` added (a revisit adds nothing twice)."""
        g = self.graph.copy()
        _add(g, local)
        return GlobalSceneGraph(g)

    @classmethod
    def from_text(cls, text: str, *, path: str = "<string>") -> GlobalSceneGraph:
        """Parse facts of several locations.

        ``rel(O1, P, O2)`` applies at every location where both objects were
        detected; ``rel(O1, P, O2, L)`` names the location explicitly.  Any
        other fact, and a name that is not an ASP constant, is a
        :class:`KnowledgeError` at the fact.
        """
        by_loc: dict[str, list[str]] = {}
        rels: list[Fact] = []
        for f in parse_facts(text, path):
            _check_fact(f, _ROLES.get(f.name, ()), ("detected", "rel"))
            if f.name == "detected":
                if len(f.args) != 2:
                    raise KnowledgeError(
                        "`detected` takes 2 arguments (object, location)", span=f.span
                    )
                by_loc.setdefault(f.args[1], []).append(f.args[0])
            elif f.name == "rel":
                if len(f.args) not in (3, 4):
                    raise KnowledgeError("`rel` takes 3 or 4 arguments", span=f.span)
                rels.append(f)
        locals_rels: dict[str, list[tuple[str, str, str]]] = {loc: [] for loc in by_loc}
        for f in rels:
            s, p, o = f.args[:3]
            where = (
                [f.args[3]]
                if len(f.args) == 4
                else [loc for loc, objs in by_loc.items() if s in objs and o in objs]
            )
            if not where or any(
                w not in by_loc or s not in by_loc[w] or o not in by_loc[w]
                for w in where
            ):
                raise KnowledgeError(
                    f"`rel({s}, {p}, {o})` has no location where both objects are detected",
                    span=f.span,
                )
            for w in where:
                locals_rels[w].append((s, p, o))
        return cls.union(
            LocalSceneGraph(loc, tuple(objs), tuple(locals_rels[loc]))
            for loc, objs in by_loc.items()
        )

    def locals(self) -> list[LocalSceneGraph]:
        """The graph split back into one local graph per location."""
        by_loc: dict[str, tuple[list[str], list[tuple[str, str, str]]]] = {}
        for _, d in self.graph.nodes(data=True):
            by_loc.setdefault(d["location"], ([], []))[0].append(d["type"])
        for u, v, p in self.graph.edges(keys=True):
            loc = self.graph.nodes[u]["location"]
            by_loc[loc][1].append(
                (self.graph.nodes[u]["type"], p, self.graph.nodes[v]["type"])
            )
        return [
            LocalSceneGraph(loc, tuple(o), tuple(r))
            for loc, (o, r) in sorted(by_loc.items())
        ]

    def to_text(self) -> str:
        """Facts with ``rel/4`` (the location made explicit), sorted by location."""
        lines: list[str] = []
        for local in self.locals():
            lines += [f"detected({o}, {local.location})." for o in local.objects]
            lines += [
                f"rel({s}, {p}, {o}, {local.location})." for s, p, o in local.relations
            ]
        return "\n".join(lines) + "\n"

    def instances(self) -> Iterator[tuple[str, dict[str, str]]]:
        """``(node id, {"type": ..., "location": ...})`` for every instance."""
        yield from self.graph.nodes(data=True)

    def objects(self) -> set[str]:
        """The object types seen anywhere."""
        return {d["type"] for _, d in self.graph.nodes(data=True)}

    def locations_of(self, obj: str) -> list[str]:
        """Where instances of type ``obj`` were detected (sorted)."""
        return sorted(
            d["location"] for _, d in self.graph.nodes(data=True) if d["type"] == obj
        )

    def relations_between(self, u: str, v: str) -> tuple[tuple[str, str, str], ...]:
        """Type-level ``(subject, predicate, object)`` triples between two nodes, both ways."""
        out = []
        for a, b in ((u, v), (v, u)):
            if (
                self.graph.has_node(a)
                and self.graph.has_node(b)
                and self.graph.has_edge(a, b)
            ):
                ta, tb = self.graph.nodes[a]["type"], self.graph.nodes[b]["type"]
                out += [(ta, p, tb) for p in self.graph[a][b]]
        return tuple(sorted(out))

    def __len__(self) -> int:
        return self.graph.number_of_nodes()


def _add(g: nx.MultiDiGraph, local: LocalSceneGraph) -> None:
    for o in local.objects:
        g.add_node(instance_id(o, local.location), type=o, location=local.location)
    for s, p, o in local.relations:
        u, v = instance_id(s, local.location), instance_id(o, local.location)
        if not g.has_edge(u, v, key=p):
            g.add_edge(u, v, key=p)


# ------------------------------------------------------------------- potentials
@dataclass(frozen=True)
class ScenePotentials:
    """CALCphi potentials between object types, with where each was read.

    Attributes
    ----------
    together
        ``{(v, r, v'): phi}``: images with ``v``, ``v'`` and ``rel(v, r, v')``
        over images with ``v`` or ``v'``.
    cooccur
        ``{(v, v'): phi}``: images with ``v`` and ``v'`` (whatever their
        relations) over images with ``v`` or ``v'``.
    without
        ``{(v, v'): phi}``: images with ``v`` and not ``v'`` over images with
        ``v`` or ``v'``.
    neither
        ``{(v, v'): phi}``: images with neither over images with ``v`` or
        ``v'``; absent pairs count as 1.
    spans
        Where each entry came from, keyed like the entry with its predicate
        name first.
    """

    together: Mapping[tuple[str, str, str], float]
    cooccur: Mapping[tuple[str, str], float]
    without: Mapping[tuple[str, str], float]
    neither: Mapping[tuple[str, str], float] = field(default_factory=dict)
    spans: Mapping[tuple[str, ...], SourceSpan] = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | Path) -> ScenePotentials:
        """Read ``potential/4``, ``potential_cooccur/3``, ``potential_without/3`` facts."""
        return cls.from_text(_read(path), path=str(path))

    @classmethod
    def from_text(cls, text: str, *, path: str = "<string>") -> ScenePotentials:
        """Parse potentials from fact text.

        Raises
        ------
        KnowledgeError
            ``path:line:col: error: ...`` for a wrong arity, a value that is
            not a decimal string in [0, 1], or a fact given twice (for the
            symmetric ``potential_cooccur`` and ``potential_neither``, also
            with its two types the other way round).
        """
        arity = {
            "potential": 4,
            "potential_cooccur": 3,
            "potential_without": 3,
            "potential_neither": 3,
        }
        together: dict[tuple[str, str, str], float] = {}
        cooccur: dict[tuple[str, str], float] = {}
        without: dict[tuple[str, str], float] = {}
        neither: dict[tuple[str, str], float] = {}
        spans: dict[tuple[str, ...], SourceSpan] = {}
        for f in parse_facts(text, path):
            if f.name not in arity:
                continue
            if len(f.args) != arity[f.name]:
                raise KnowledgeError(
                    f"`{f.name}` takes {arity[f.name]} arguments", span=f.span
                )
            key = (f.name, *f.args[:-1])
            if key in spans:
                raise KnowledgeError(
                    f"`{f.name}({', '.join(f.args[:-1])}, ...)` is given twice",
                    span=f.span,
                    notes=[Note("first given here", spans[key])],
                )
            # co-occurrence and neither are symmetric (images with both /
            # with neither of the two types): the reversed pair is the same
            # entry, and pair() would read whichever order it tries first
            flipped = (f.name, f.args[1], f.args[0])
            if f.name in SYMMETRIC and flipped in spans:
                raise KnowledgeError(
                    f"`{f.name}({', '.join(f.args[:-1])}, ...)` is given twice: "
                    f"`{f.name}({f.args[1]}, {f.args[0]}, ...)` is the same pair "
                    "(the potential is symmetric)",
                    span=f.span,
                    notes=[Note("first given here", spans[flipped])],
                    hint="give each pair of types once, in either order",
                )
            value = _probability(
                f.args[-1], f.span, bounded=f.name != "potential_neither"
            )
            spans[key] = f.span
            if f.name == "potential":
                together[(f.args[0], f.args[1], f.args[2])] = value
            elif f.name == "potential_neither":
                neither[(f.args[0], f.args[1])] = value
            elif f.name == "potential_cooccur":
                cooccur[(f.args[0], f.args[1])] = value
            else:
                without[(f.args[0], f.args[1])] = value
        return cls(together, cooccur, without, neither, spans)

    def relation_strength(self, a: str, b: str) -> float:
        """The largest ``potential(a, r, b)`` or ``potential(b, r, a)`` over ``r`` (0 if none).

        How often the two types are seen *related* (not merely together) in
        the data, as a CALCphi ratio.
        """
        cache = self.__dict__.get("_strength")
        if cache is None:
            cache = {}
            for (s, _, o), v in self.together.items():
                key = (s, o) if s <= o else (o, s)
                cache[key] = max(cache.get(key, 0.0), v)
            object.__setattr__(self, "_strength", cache)
        return cache.get((a, b) if a <= b else (b, a), 0.0)

    def pair(
        self, a: str, b: str, relations: Sequence[tuple[str, str, str]] = ()
    ) -> tuple[float, float] | None:
        """``(together, apart)`` for types ``a`` and ``b``, or None without data.

        ``together`` is the largest ``potential`` of the given relations (type
        triples, either direction) that has one, else ``potential_cooccur``,
        times ``neither(a, b)``; ``apart = without(a, b) * without(b, a)``.
        Their ratio is the odds ratio of the 2x2 CALCphi table: the per-location
        table multiplied over all locations, with each object at one location.
        """
        known = [self.together[r] for r in relations if r in self.together]
        if known:
            together = max(known)
        elif (a, b) in self.cooccur:
            together = self.cooccur[(a, b)]
        elif (b, a) in self.cooccur:
            together = self.cooccur[(b, a)]
        else:
            return None
        if (a, b) not in self.without or (b, a) not in self.without:
            return None
        neither = self.neither.get((a, b), self.neither.get((b, a), 1.0))
        return together * neither, self.without[(a, b)] * self.without[(b, a)]


def _probability(text: str, span: SourceSpan, bounded: bool = True) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (
        0.0 <= value <= 1.0 or (not bounded and value > 1.0 and value != float("inf"))
    ):
        raise KnowledgeError(
            f"potential `{text}` is not a probability",
            span=span,
            hint='write a decimal string such as "0.42"',
        )
    return value
