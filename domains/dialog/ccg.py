"""A CCG semantic parser whose lexicon is generated from the KB (NLTK's ``nltk.ccg``).

The dissertation parsed utterances with a combinatory categorial grammar
(CCG) with lambda-calculus semantics.  Here the lexicon is built from the
KB's ``word(Word, Sort, Entity)`` facts, one category per sort:

=========  ========================================  ==============================
sort       categories                                semantics
=========  ========================================  ==============================
task       ``(S/PP)/IT``, ``(S/IT)/PE``, ``S/IT``,   ``request(T, I, R)`` with the
           ``S/PP``                                  missing parts ``nil``
item       ``IT``                                    the entity
recipient  ``PE``                                    the entity
polar      ``POL``                                   ``yes`` / ``no``
=========  ========================================  ==============================

plus a few English function words (``to``/``for`` take a person to a ``PP``;
determiners are identities on ``IT``).  ``filler/1`` words are semantically
empty and dropped.  A word the KB does not know gets the categories of an
unknown entity (``IT`` or ``PE`` with semantics ``unknown``) or of a modifier
(``IT/IT``, ``PE\\PE``: "cell phone", "shiqi zhang"), so the grammar decides
which part of the request the unknown word fills: "bring coffee to nate" is
``request(delivery, coffee, unknown)``.

An utterance that has no parse as a whole is read as the longest parsable
fragments, left to right ("no, it is for bob" -> ``POL`` + ``PP``).  Parses
are ranked by the fewest missing parts, then the fewest unknowns; a tie
between different meanings (or between fragments) leaves that part unread.

Entities enter the semantics as symbols of their own (``ent0``, ``ent1``, ...,
mapped back after the parse), never as their names: a name such as ``iota``,
``all``, ``or`` or ``nil`` is a keyword or marker of NLTK's logic, and written
raw it broke the lexicon (every later parse raised) or dropped out of the
request.  The distinct meanings of a span are computed bottom-up over the
chart, one per edge and meaning, without extracting every parse tree (a run of
unknown words has exponentially many: 12 words took 35 s, 16 exceeded NLTK's
tree budget); utterances longer than :data:`MAX_WORDS` words, and any error of
the parser, give an empty frame (the answer is noise).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = ["UNKNOWN", "CcgParser", "Frame"]

UNKNOWN = "unknown"
#: Longer utterances are not parsed (an empty frame: noise).  The corpus's
#: longest has 9 words after fillers; the chart grows with the cube of the
#: length.
MAX_WORDS = 20
# Markers of the semantics: no entity symbol (``ent<N>``) can be one.
_NIL = "nil"
_UNKNOWN_SEM = "unknown"
_PRIMITIVES = ":- S, IT, PE, PP, POL"
_TASK = (
    r"(S/PP)/IT {\i r.request(%s,i,r)}",
    r"(S/IT)/PE {\r i.request(%s,i,r)}",
    r"S/IT {\i.request(%s,i,nil)}",
    r"S/PP {\r.request(%s,nil,r)}",
)
_FUNCTION = (
    r"to => PP/PE {\x.x}",
    r"for => PP/PE {\x.x}",
    r"the => IT/IT {\x.x}",
    r"a => IT/IT {\x.x}",
    r"an => IT/IT {\x.x}",
    r"some => IT/IT {\x.x}",
    r"me => PE {unknown}",
)
_UNKNOWN_WORD = (
    r"IT {unknown}",
    r"PE {unknown}",
    r"IT/IT {\x.x}",
    r"PE\PE {\x.x}",
)
_SLOT = {"IT": "item", "PE": "recipient", "PP": "recipient", "POL": "polar"}
_WORD = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class Frame:
    """The meaning of an utterance: ``slots`` maps task/item/recipient/polar to a value.

    A value is an entity of the KB or ``unknown`` (a word the KB does not
    know fills that part); a part not said is absent.  ``parsed`` tells
    whether the whole utterance had a parse (False: fragments, or nothing).
    """

    slots: dict[str, str]
    parsed: bool


class CcgParser:
    """CCG parser over the lexicon ``(word, sort, entity)`` (see module docstring).

    Parameters
    ----------
    triples
        ``word/3`` of the KB; sorts other than task, item, recipient and
        polar are ignored.
    fillers
        Semantically empty words (``filler/1``), dropped before parsing.
    """

    def __init__(
        self, triples: Iterable[tuple[str, str, str]], fillers: Iterable[str] = ()
    ) -> None:
        lines = [_PRIMITIVES, *_FUNCTION]
        self.known: set[str] = {line.split()[0] for line in _FUNCTION}
        # entity name -> its symbol in the semantics, and back
        symbols: dict[str, str] = {}
        for word, sort, entity in sorted(set(triples)):
            if not _WORD.match(word) or sort not in ("task", "item", "recipient", "polar"):
                continue
            sym = symbols.setdefault(entity, f"ent{len(symbols)}")
            if sort == "task":
                lines += [f"{word} => {c % sym}" for c in _TASK]
            elif sort == "item":
                lines.append(f"{word} => IT {{{sym}}}")
            elif sort == "recipient":
                lines.append(f"{word} => PE {{{sym}}}")
            else:
                lines.append(f"{word} => POL {{{sym}}}")
            self.known.add(word)
        self._names = {sym: entity for entity, sym in symbols.items()}
        self._names[_UNKNOWN_SEM] = UNKNOWN
        self.fillers = frozenset(fillers) - self.known
        self._grammar = "\n".join(lines)
        self._cache: dict[tuple[str, ...], Frame] = {}

    # ------------------------------------------------------------ parsing
    def _lexicon(self, words: Sequence[str]):
        from nltk.ccg import lexicon

        extra = [
            f"{w} => {c}"
            for w in sorted(set(words) - self.known)
            for c in _UNKNOWN_WORD
        ]
        return lexicon.fromstring(
            "\n".join([self._grammar, *extra]), include_semantics=True
        )

    def _chart(self, words: tuple[str, ...]):
        """The CKY chart of ``words`` with NLTK's CCG rules (all spans)."""
        from nltk.ccg.chart import CCGChart, CCGLeafEdge, DefaultRuleSet

        lex = self._lexicon(words)
        ccg_chart = CCGChart(list(words))
        for i, word in enumerate(words):
            for token in lex.categories(word):
                ccg_chart.insert(CCGLeafEdge(i, token, word), ())
        n = len(words)
        for span in range(2, n + 1):
            for start in range(n - span + 1):
                for mid in range(start + 1, start + span):
                    for left in list(ccg_chart.select(span=(start, mid))):
                        for right in list(ccg_chart.select(span=(mid, start + span))):
                            for rule in DefaultRuleSet:
                                for _ in rule.apply(ccg_chart, lex, left, right):
                                    pass
        return ccg_chart

    @staticmethod
    def _readings(ccg_chart, start: int, end: int, memo: dict) -> list[tuple[str, str]]:
        """Distinct ``(category, semantics)`` of the complete parses of a span.

        The same set as the roots of ``ccg_chart.trees(edge)`` over the span's
        edges, computed per edge from the distinct meanings of its children
        (``memo``: edge -> {semantics: node}, shared by all spans of a chart).
        """
        readings: set[tuple[str, str]] = set()
        for edge in ccg_chart.select(span=(start, end)):
            categ = str(edge.categ())
            if categ in ("S", *_SLOT):
                readings.update((categ, sem) for sem in _meanings(ccg_chart, edge, memo))
        return sorted(readings)

    def words(self, utterance: str) -> list[str]:
        """Lower-case tokens without fillers (a run of tokens that spells a
        known ``a_b`` word, "nate smith", is that word)."""
        from domains.dialog.language import join_known, tokens

        return [w for w in join_known(tokens(utterance), self.known) if w not in self.fillers]

    def parse(self, utterance: str) -> Frame:
        """The meaning of ``utterance`` (see the module docstring)."""
        words = tuple(self.words(utterance))
        if not words:
            return Frame({}, False)
        if words in self._cache:
            return self._cache[words]
        frame = self._parse(words)
        self._cache[words] = frame
        return frame

    def _parse(self, words: tuple[str, ...]) -> Frame:
        if len(words) > MAX_WORDS:
            return Frame({}, False)
        try:
            return self._parse_chart(words)
        except (ValueError, RecursionError, ArithmeticError, LookupError, TypeError):
            # (NLTK's LogicalExpressionException is a ValueError; its tree
            # budget raises ValueError): what the user says never crashes
            return Frame({}, False)

    def _parse_chart(self, words: tuple[str, ...]) -> Frame:
        ccg_chart = self._chart(words)
        memo: dict = {}
        names = self._names
        whole = _best(self._readings(ccg_chart, 0, len(words), memo), names)
        if whole is not None:
            return Frame(whole, True)
        slots: dict[str, str] = {}
        conflicts: set[str] = set()
        i = 0
        while i < len(words):
            for j in range(len(words), i, -1):
                readings = self._readings(ccg_chart, i, j, memo)
                if readings:
                    frame = _best(readings, names)
                    for slot, value in (frame or {}).items():
                        if slots.get(slot, value) != value:
                            conflicts.add(slot)
                        slots[slot] = value
                    i = j
                    break
            else:
                i += 1
        return Frame({s: v for s, v in slots.items() if s not in conflicts}, False)


def _meanings(ccg_chart, edge, memo: dict) -> dict[str, object]:
    """The distinct semantics of ``edge``'s derivations: {str(semantics): node}.

    ``node`` is a childless tree labelled as NLTK labels a derivation's root
    (``(Token, rule)``), which is all :func:`nltk.ccg.chart.compute_semantics`
    reads of a child.  As in ``CCGChart._trees``, an edge met again while its
    own meanings are being computed contributes none.
    """
    from itertools import product

    from nltk.ccg.chart import CCGLeafEdge, compute_semantics
    from nltk.ccg.lexicon import Token
    from nltk.tree import Tree

    if edge in memo:
        return memo[edge]
    if isinstance(edge, CCGLeafEdge):
        token = edge.token()
        memo[edge] = {str(token.semantics()): Tree((token, "Leaf"), [])}
        return memo[edge]
    memo[edge] = {}
    found: dict[str, object] = {}
    for cpl in ccg_chart.child_pointer_lists(edge):
        choices = [list(_meanings(ccg_chart, cp, memo).values()) for cp in cpl]
        for children in product(*choices):
            sem = compute_semantics(list(children), edge)
            key = str(sem)
            if key not in found:
                label = (Token(None, edge.lhs(), sem), str(edge.rule()))
                found[key] = Tree(label, [])
    memo[edge] = found
    return found


def _frame(categ: str, semantics: str, names: dict[str, str]) -> dict[str, str]:
    """The slots of one reading, its symbols mapped back to entity names
    (``names``; ``unknown`` is :data:`UNKNOWN`); {} if a part is not one."""
    if categ == "S":
        match = re.fullmatch(
            r"request\((\w+),(\w+),(\w+)\)", semantics.replace(" ", "")
        )
        if match is None:
            return {}
        parts = dict(zip(("task", "item", "recipient"), match.groups(), strict=True))
        parts = {k: v for k, v in parts.items() if v != _NIL}
        if not all(v in names for v in parts.values()):
            return {}
        return {k: names[v] for k, v in parts.items()}
    if semantics not in names:
        return {}
    return {_SLOT[categ]: names[semantics]}


def _best(readings: Sequence[tuple[str, str]], names: dict[str, str]) -> dict[str, str] | None:
    """The best-ranked meaning, or None when there is none or two tie."""
    frames = [_frame(c, s, names) for c, s in readings]
    frames = [f for f in frames if f]
    if not frames:
        return None

    def rank(f: dict[str, str]) -> tuple[int, int]:
        missing = 3 - len([k for k in f if k != "polar"]) if "polar" not in f else 0
        return (missing, sum(v == UNKNOWN for v in f.values()))

    best = min(rank(f) for f in frames)
    top = {tuple(sorted(f.items())) for f in frames if rank(f) == best}
    return dict(next(iter(top))) if len(top) == 1 else None
