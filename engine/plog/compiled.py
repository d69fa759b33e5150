"""Compiled P-log programs: compile once per do-set, evaluate many evidence sets.

:class:`CompiledPlog` translates the program to ProbLog
(:func:`engine.plog.translate.to_problog`), lets ProbLog compile it into a
smooth d-DNNF (``ddnnf``: the ``dsharp`` compiler that ProbLog ships), and
extracts an arithmetic circuit
(:mod:`engine.plog.circuit`).  Every attribute value is declared
``evidence(av_a(v), none)`` at compile time, so each one has an indicator
variable and observing it is a weight mask; ProbLog would otherwise silently
ignore evaluation-time evidence on undeclared atoms (problog#70).

Interventions ``do(a=v)`` change the program (the rules that give ``a`` a
value are cut), so one circuit is compiled and cached per distinct do-set.
Answers themselves are never cached.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Literal, overload

import numpy as np
from numpy.typing import NDArray

from engine.errors import (
    ImpossibleObservation,
    KnowledgeError,
    Note,
    SourceSpan,
    UnknownName,
    did_you_mean,
)
from engine.plog.circuit import Circuit, build_circuit
from engine.plog.program import PlogQuery, check_reachable, interventions, query_from_stmt
from engine.plog.translate import atom_name, has_name, partial_attributes, to_problog

from engine.plog.syntax import AttrAtom, Rule, rule_text

if TYPE_CHECKING:
    from engine.plog.program import PlogProgram

__all__ = ["CompiledPlog", "problog_probability", "recompiled_probability"]

Pair = tuple[str, str]
FloatArray = NDArray[np.float64]

# Input rows to zero when an attribute value is observed true / false; or a marker.
_NOOP = -1  # the atom is constant and the observation agrees with it
_ZERO = -2  # the atom is constant and the observation contradicts it


@dataclass(frozen=True)
class _Compiled:
    circuit: Circuit
    masks: Mapping[Pair, tuple[int, int]]  # pair -> (row if observed true, if false)
    # attribute that may have no value -> rows for "it has a value" observed true, false
    has_masks: Mapping[str, tuple[int, int]]
    problog_text: str
    kb: object  # the ProbLog DDNNF, kept for cross-checks


def _compile(program: PlogProgram, do: Mapping[str, str]) -> _Compiled:
    from problog import get_evaluatable
    from problog.evaluator import SemiringProbability
    from problog.program import PrologString

    from problog.errors import GroundingError

    check_reachable(program, do)
    text = to_problog(program, do=do)
    try:
        kb = get_evaluatable("ddnnf").create_from(PrologString(text))
    except GroundingError as exc:
        # e.g. a cycle through `not`: P-log would need several stable models
        raise _grounding_error(program, exc) from exc
    weights = {
        k: (float(wp), float(wn))
        for k, (wp, wn) in kb.extract_weights(SemiringProbability()).items()
        if k != 0
    }
    # ProbLog prints terms without spaces after commas
    names = {str(name).replace(" ", ""): key for name, key, _ in kb.labeled()}
    for name, key, _ in kb.evidence_all():
        names[str(name).replace(" ", "")] = key
    keys: dict[Pair | str, int | None] = {
        (a, v): names.get(atom_name(a, v).replace(" ", ""))
        for a in program.attributes
        for v in program.values(a)
    }
    for a in partial_attributes(program, do):
        keys[a] = names.get(has_name(a).replace(" ", ""))
    # compile-time evidence (`aux_violated` is false) is a fixed weight mask.
    # ProbLog reports its value as 1 (true), -1 (false) or 0 (switchable).
    for _, key, value in kb.evidence_all():
        if value in (0, None):
            continue
        truth = value is True or value == 1
        if key is None or key == 0:
            if (key == 0) != truth:
                raise _no_world(program, do)
            continue
        wp, wn = weights.get(abs(key), (1.0, 1.0))
        weights[abs(key)] = (wp, 0.0) if (key > 0) == truth else (0.0, wn)
    inputs = sorted({abs(k) for k in keys.values() if k})
    circuit = build_circuit(iter(kb), len(kb), weights, inputs)
    index = {a: i for i, a in enumerate(circuit.inputs)}
    masks: dict[Pair | str, tuple[int, int]] = {}
    for pair, key in keys.items():
        if key is None:  # the atom is always false
            masks[pair] = (_ZERO, _NOOP)
        elif key == 0:  # always true
            masks[pair] = (_NOOP, _ZERO)
        else:
            pos_row, neg_row = 2 * index[abs(key)], 2 * index[abs(key)] + 1
            # observing the atom true kills the literal that says it is false
            masks[pair] = (neg_row, pos_row) if key > 0 else (pos_row, neg_row)
    pairs = {k: m for k, m in masks.items() if isinstance(k, tuple)}
    has = {k: m for k, m in masks.items() if isinstance(k, str)}
    return _Compiled(circuit, MappingProxyType(pairs), MappingProxyType(has), text, kb)


_NO_WORLD_NOTES = 10  # constraints named as notes at most; the others are counted


def _grounding_error(program: PlogProgram, exc: Exception) -> KnowledgeError:
    """ProbLog's refusal to ground the program, at the rules it is about.

    ProbLog names only its exception (``NegativeCycle``); a cycle through
    ``not`` among the rules is looked for and named, statement by statement.
    """
    from engine.plog.program import cycle_error, negation_cycles

    where = ", ".join(program.paths) or "<string>"
    cycles = (negation_cycles(program.rules, program.values)
              if type(exc).__name__ == "NegativeCycle" else [])
    if not cycles:  # (the loading checks refuse every cycle: not expected)
        return KnowledgeError(
            f"the rules of {where} cannot be compiled: {type(exc).__name__}",
            hint="rules with a cycle through `not` have several stable models;"
            " ProbLog (well-founded semantics) cannot express them")
    return cycle_error(cycles[0], [f"ProbLog refuses it ({type(exc).__name__}), in {where}"])


def _no_world(program: PlogProgram, do: Mapping[str, str]) -> KnowledgeError:
    """The error for a program with no possible world, at the statements
    that remove worlds: its constraints ``:- Body.`` and its ``obs``/``do``
    statements (the first as the error's location, the others as notes),
    with the files they are in.  (Finding the smallest set that leaves no
    world would take a compilation per subset; all of them are named.)"""
    removers: list[tuple[str, SourceSpan]] = []
    # An attribute has one value per world (the uniqueness constraint of the
    # translation): two facts `x = a.` `x = b.` leave no world at all; rules
    # with bodies giving `x` two values may.
    given: dict[str, dict[str, list[Rule]]] = {}
    for rule in program.rules:
        if isinstance(rule.head, AttrAtom) and rule.head.attr not in do:
            given.setdefault(rule.head.attr, {}).setdefault(rule.head.value, []).append(rule)
    clashes: list[tuple[bool, str, SourceSpan]] = []
    for attr, by_value in given.items():
        if len(by_value) < 2:
            continue
        firsts = [rs[0] for rs in by_value.values()]
        facts = [rs[0] for rs in by_value.values() if any(not r.body for r in rs)]
        shown = facts if len(facts) >= 2 else firsts
        where = " and ".join(f"`{rule_text(r)}` (line {r.span.line})" for r in shown[:3])
        verb = "give" if len(facts) >= 2 else "can give"
        clashes.append((len(facts) >= 2,
                        f"{where} {verb} `{attr}` two values", shown[1].span))
    clashes.sort(key=lambda c: not c[0])  # (facts first: they alone leave no world)
    removers += [(t, span) for _, t, span in clashes]
    for rule in program.rules:
        if rule.head is None:
            text = f"constraint `:- {', '.join(str(b) for b in rule.body)}.`"
            if (text, rule.span) not in removers:  # (one per ground instance)
                removers.append((text, rule.span))
    for cond in program.conditions:
        removers.append((f"`{cond.kind}({cond.atom})`", cond.span))
    files = ", ".join(
        dict.fromkeys(span.path for _, span in removers) or program.paths
    ) or "<string>"
    observed = any(t.startswith("`obs") or t.startswith("`do") for t, _ in removers)
    if removers:
        first, first_span = removers[0]
        more = f" and {len(removers) - 1} more" if len(removers) > 1 else ""
        details = [f"{first}{more}, in {files}"]
    else:
        first_span = None
        details = [f"in {files}: no constraint or observation; no world satisfies the rules"]
    if do:
        details.append("under " + ", ".join(f"do({a}={v})" for a, v in do.items()))
    notes = [Note(t, span) for t, span in removers[1 : 1 + _NO_WORLD_NOTES]]
    if len(removers) > 1 + _NO_WORLD_NOTES:
        notes.append(Note(f"and {len(removers) - 1 - _NO_WORLD_NOTES} more"))
    if clashes and len(removers) == len(clashes):
        message = "the program has no possible world: its rules give an attribute two values"
    else:
        kinds = (["rules"] if clashes else []) + ["constraints"]
        kinds += ["observations"] if observed else []
        listed = ", ".join(kinds[:-1]) + " and " + kinds[-1] if len(kinds) > 1 else kinds[0]
        message = f"the program has no possible world: its {listed} rule out every world"
    if clashes:
        hint = ("an attribute has one value in each world: remove one of the rules that"
                " give it a value, or make their bodies exclusive")
        if len(removers) > len(clashes):
            hint += "; a constraint `:- Body.` removes the worlds where Body holds" + (
                ", an observation those where it fails" if observed else "")
    elif removers:
        hint = (
            "a constraint `:- Body.` removes the worlds where Body holds"
            + (", an observation those where it fails" if observed else "")
            + "; together these leave none: remove or weaken one"
        )
    else:
        hint = None
    return KnowledgeError(
        message,
        span=first_span,
        details=details,
        notes=notes,
        hint=hint,
    )


class CompiledPlog:
    """A P-log program compiled for fast conditional queries.

    Parameters
    ----------
    program
        A checked :class:`engine.plog.program.PlogProgram`.

    Attributes
    ----------
    attributes
        Attribute -> its values.

    Notes
    -----
    ``P(q | e) = AC(q, e) / AC(e)``, where AC is the arithmetic circuit of the
    program with the literals contradicting ``q`` and ``e`` weighted 0.
    """

    def __init__(self, program: PlogProgram) -> None:
        self.program = program
        self.attributes: Mapping[str, tuple[str, ...]] = MappingProxyType(
            {a: program.values(a) for a in program.attributes}
        )
        self._base_do = {c.atom.attr: c.atom.value for c in program.conditions if c.kind == "do"}
        self._cache: dict[frozenset[Pair], _Compiled] = {}
        self._compiled(None)  # compile the plain program now: errors surface early

    # -------------------------------------------------------------- internals
    def _check(self, pair: Pair, query: PlogQuery | None = None) -> None:
        self.program.check_pair(pair, query)

    def _compiled(self, do: Mapping[str, str] | None) -> _Compiled:
        merged = dict(self._base_do)
        merged.update(do or {})
        key = frozenset(merged.items())
        if key not in self._cache:
            self._cache[key] = _compile(self.program, merged)
        return self._cache[key]

    def check_worlds(self) -> None:
        """Raise the no-possible-world error unless the program (its own
        ``obs``/``do`` statements included) has a world of positive probability."""
        self._ratio((), [((), ())], None)

    def problog_program(self, do: Mapping[str, str] | None = None) -> str:
        """The generated ProbLog text (for inspection)."""
        return self._compiled(do).problog_text

    def circuit(self, do: Mapping[str, str] | None = None) -> Circuit:
        """The arithmetic circuit for the given interventions."""
        return self._compiled(do).circuit

    def _total(self, attr: str, do: Mapping[str, str]) -> bool:
        """Does ``attr`` have a value in every world (under the interventions ``do``)?

        An attribute set by ``do`` or with a random selection rule without a
        body does; one with a conditional random rule, or given values by
        ordinary rules only, may have none.
        """
        if attr in do:
            return True
        rr = self.program.random_rules.get(attr)
        return rr is not None and not rr.body

    def _evidence_rows(
        self, pos_obs: Sequence[Pair], neg_obs: Sequence[Pair], do: Mapping[str, str],
        comp: _Compiled,
    ) -> list[int]:
        """The evidence as a weight mask: the input rows to zero.

        ``a != v`` is P-log's ``obs(a != v)``: *a has a value, and it is not v*
        (the strong negation of ``a = v``, as in rule bodies).  For an attribute
        that always has a value that is the mask "``a = v`` is false"; for one
        that may have none, also "``aux_has_a`` is true" (its indicator, declared
        at compile time), so the cost stays one column per evidence set.
        """
        masks = comp.masks
        rows = [masks[p][0] for p in pos_obs]
        for a, v in neg_obs:
            rows.append(masks[(a, v)][1])
            if not self._total(a, do):
                rows.append(comp.has_masks[a][0])
        return rows

    def _ratio(
        self,
        target: Sequence[Pair],
        evidence: Sequence[tuple[Sequence[Pair], Sequence[Pair]]],
        do: Mapping[str, str] | None,
    ) -> FloatArray:
        """P(target | e) for each evidence set: one circuit pass over 2n columns.

        The WMCs are compared scaled (mantissa and exponent, see
        :meth:`Circuit.evaluate_scaled`), so that the evidence of a few hundred
        observations, far below 1e-308, neither underflows to a false zero nor
        loses digits; a zero denominator is exactly impossible evidence.
        """
        comp = self._compiled(do)
        merged = {**self._base_do, **(do or {})}
        n = len(evidence)
        evs = self._evidence_columns(comp, target, evidence, merged)
        if not n:
            return np.zeros(0)
        tgt = [comp.masks[p][0] for p in target]
        mant, exp = self._wmc(comp, [*evs, *([*ev, *tgt] for ev in evs)])
        bad = np.nonzero(mant[:n] == 0.0)[0]
        if len(bad):
            self._impossible(*evidence[int(bad[0])], do or {}, merged)
        # num <= den, so the exponent difference is <= 1 (or hugely negative for num = 0)
        ratio = np.ldexp(mant[n:] / mant[:n], exp[n:] - exp[:n])
        return np.clip(ratio, 0.0, 1.0)

    def _evidence_columns(
        self, comp: _Compiled, target: Sequence[Pair],
        evidence: Sequence[tuple[Sequence[Pair], Sequence[Pair]]], merged: Mapping[str, str],
    ) -> list[list[int]]:
        """The weight mask of each evidence set (names checked on a miss)."""
        try:
            for p in target:
                comp.masks[p]
            return [self._evidence_rows(pos, neg, merged, comp) for pos, neg in evidence]
        except KeyError:
            for pos_obs, neg_obs in evidence:
                for pair in (*target, *pos_obs, *neg_obs):
                    self._check(pair)
            raise

    @staticmethod
    def _wmc(comp: _Compiled, columns: Sequence[Sequence[int]]
             ) -> tuple[FloatArray, NDArray[np.int64]]:
        """The scaled WMC (mantissas, exponents) of each column's weight mask
        (the input rows to zero; :data:`_ZERO` makes the column 0)."""
        rows: list[int] = []
        cols: list[int] = []
        for j, col in enumerate(columns):
            rows += col
            cols += [j] * len(col)
        w = comp.circuit.input_weights(len(columns))
        r = np.asarray(rows, dtype=np.int64)
        c = np.asarray(cols, dtype=np.int64)
        live = r >= 0
        w[r[live], c[live]] = 0.0
        # (the masks only zero base weights: the circuit's plain_safe holds)
        mant, exp = comp.circuit.evaluate_scaled(w, plain=comp.circuit.plain_safe)
        mant[c[r == _ZERO]] = 0.0
        return mant, exp

    def _impossible(self, pos_obs: Sequence[Pair], neg_obs: Sequence[Pair],
                    do: Mapping[str, str], merged: Mapping[str, str]) -> None:
        """Raise the error for evidence of probability zero."""
        parts = [f"{a}={v}" for a, v in pos_obs] + [f"{a}!={v}" for a, v in neg_obs]
        parts += [f"do({a}={v})" for a, v in do.items()]
        if not parts:
            raise _no_world(self.program, merged)
        # An observation against an intervention: do(a=v) gives `a` the value v
        # in every world, so observing another value is impossible evidence.
        details = []
        for a, v in pos_obs:
            if a in merged and merged[a] != v:
                w = merged[a]
                details.append(f"`{a}` is {w} in every world under do({a}={w}),"
                               f" so {a}={v} cannot be observed")
        # the program's own obs(...) against an intervention of the query
        span: SourceSpan | None = None
        notes = []
        for c in self.program.conditions:
            if c.kind != "obs" or c.atom.attr not in merged:
                continue
            a, v, w = c.atom.attr, c.atom.value, merged[c.atom.attr]
            if (v == w) if c.atom.negated else (v != w):
                details.append(f"`{a}` is {w} in every world under do({a}={w}),"
                               f" so the program's obs({c.atom}) cannot hold")
                notes.append(Note(f"obs({c.atom})", c.span))
                span = span or c.span
        if not pos_obs and not neg_obs and not notes:
            # only interventions: the program's constraints and observations
            # leave no world under them (all of them are named)
            err = _no_world(self.program, merged)
            under = ", ".join(f"do({a}={v})" for a, v in do.items())
            details.append(f"under {under} " + err.message.replace("the program", "the program"
                                                                   " itself", 1))
            details += [d for d in err.details if not d.startswith("under ")]
            notes += list(err.notes)
            span = err.span
        partial: dict[str, list[str]] = {}
        for a, v in neg_obs:
            if merged.get(a) == v:
                details.append(f"`{a}` is {v} in every world under do({a}={v}),"
                               f" so {a}!={v} cannot be observed")
            elif not self._total(a, merged):
                partial.setdefault(a, []).append(v)
        for a, vs in partial.items():  # (the reading that changed: say it)
            said = ", ".join(f"{a}!={v}" for v in vs)
            details.append(f"{said} reads: `{a}` has a value, and it is not {' or '.join(vs)}")
        raise ImpossibleObservation(
            "evidence has probability zero: " + ", ".join(parts),
            span=span,
            details=details,
            notes=notes,
            hint="no possible world has all of it: an attribute takes one value at a "
            "time, and the program's rules and constraints may rule a combination out",
        )

    # ------------------------------------------------------------------ public
    def probability(self, query: PlogQuery | str) -> float:
        """``P(target | observed, do)`` of a query, parsed (:func:`engine.plog.parse_query`)
        or as text (``"P(rain=yes | wet=yes)"``, parsed here).

        Raises
        ------
        KBSyntaxError
            Query text that does not parse.
        KnowledgeError
            ``query`` is neither a parsed query nor text.
        UnknownName
            An attribute or value the program does not declare (with did-you-mean).
        ImpossibleObservation
            The observations have probability zero (``a != v`` reads "``a`` has
            a value, and it is not ``v``", as in P-log), or two ``do`` give one
            attribute different values.
        """
        query = _as_query(query)
        for pair in (*query.target, *query.observed, *query.observed_not, *query.do):
            self._check(pair, query)
        do = interventions(query)
        return float(
            self._ratio(query.target, [(query.observed, query.observed_not)], do)[0]
        )

    def probability_batch(
        self,
        target: Mapping[str, str],
        evidence_sets: Sequence[Mapping[str, str]],
        do: Mapping[str, str] | None = None,
    ) -> FloatArray:
        """``P(target | e)`` for every evidence set ``e``, in one circuit pass.

        Returns
        -------
        numpy.ndarray
            Shape ``(len(evidence_sets),)``.
        """
        tgt = _pairs(target, "target")
        for pair in tgt:
            self._check(pair)
        do = dict(_pairs(do, "do"))
        for pair in do.items():
            self._check(pair)
        if isinstance(evidence_sets, (str, Mapping)) or not isinstance(evidence_sets, Sequence):
            raise KnowledgeError(
                "evidence_sets must be a sequence of mappings attribute -> value,"
                f" not {type(evidence_sets).__name__}"
            )
        ev = [(_pairs(e, f"evidence set {i}"), ()) for i, e in enumerate(evidence_sets)]
        if not ev:
            return np.zeros(0)
        return self._ratio(tgt, ev, do)

    def values_of(self, attribute: str) -> tuple[str, ...]:
        """The values of ``attribute``; :class:`UnknownName` (with did-you-mean) if none."""
        attribute = _attr_name(attribute, "attribute")
        if attribute not in self.attributes:
            from engine.plog.program import takes_arguments

            hint = (did_you_mean(attribute, list(self.attributes))
                    or takes_arguments(attribute, list(self.attributes)))
            raise UnknownName(
                f"unknown attribute `{attribute}`" + (f". {hint}" if hint else "")
            )
        return tuple(self.attributes[attribute])

    @overload
    def marginal(
        self, attribute: str, evidence: Mapping[str, str] | None = None,
        do: Mapping[str, str] | None = None, *, no_value: Literal[False] = False,
    ) -> dict[str, float]: ...

    @overload
    def marginal(
        self, attribute: str, evidence: Mapping[str, str] | None = None,
        do: Mapping[str, str] | None = None, *, no_value: Literal[True],
    ) -> dict[str | None, float]: ...

    def marginal(
        self,
        attribute: str,
        evidence: Mapping[str, str] | None = None,
        do: Mapping[str, str] | None = None,
        *,
        no_value: bool = False,
    ) -> dict[str, float] | dict[str | None, float]:
        """The posterior distribution of ``attribute`` given evidence and interventions.

        Values are strings; an int is read as its decimal text (``{"noise": 3}``
        for an integer sort ``{1..3}``).  Other types raise :class:`KnowledgeError`.

        The result has one entry per value of the attribute's sort, P(a=v |
        evidence).  An attribute whose random rule has a body (``random(a) :-
        b = yes.``), or that only ordinary rules give a value, has no value in
        some worlds: the entries then sum to P(a has a value | evidence), less
        than 1.  With ``no_value=True`` the result has one more entry, under the
        key ``None``: P(a has no value | evidence), from the same circuit pass
        (``0.0`` for an attribute that has a value in every world), so that
        the entries sum to 1.
        """
        values = self.values_of(attribute)
        attribute = _attr_name(attribute, "attribute")
        items = _pairs(evidence, "evidence")
        do = dict(_pairs(do, "do"))
        for pair in (*items, *do.items()):
            self._check(pair)
        return self._distribution(attribute, values, items, (), do, no_value)

    @overload
    def marginal_given(self, attribute: str, query: PlogQuery,
                       *, no_value: Literal[False] = False) -> dict[str, float]: ...

    @overload
    def marginal_given(self, attribute: str, query: PlogQuery,
                       *, no_value: Literal[True]) -> dict[str | None, float]: ...

    def marginal_given(self, attribute: str, query: PlogQuery, *, no_value: bool = False
                       ) -> dict[str, float] | dict[str | None, float]:
        """The distribution of ``attribute`` under a parsed query's conditions
        (its observations, negative ones included, and interventions; its
        target is not used): what ``P(attribute=v | ...)`` gives for each ``v``.
        ``no_value`` as in :meth:`marginal`."""
        values = self.values_of(attribute)
        attribute = _attr_name(attribute, "attribute")
        query = _as_query(query)
        for pair in (*query.observed, *query.observed_not, *query.do):
            self._check(pair, query)
        return self._distribution(attribute, values, query.observed, query.observed_not,
                                  interventions(query), no_value)

    def _distribution(self, attribute: str, values: Sequence[str], observed: Sequence[Pair],
                      observed_not: Sequence[Pair], do: Mapping[str, str] | None,
                      no_value: bool = False) -> dict:  # type: ignore[type-arg]
        # one circuit pass: the evidence's WMC, then the evidence with each value
        # (and, asked for, with "it has no value": aux_has_a false)
        comp = self._compiled(do)
        merged = {**self._base_do, **(do or {})}
        (ev,) = self._evidence_columns(comp, [], [(observed, observed_not)], merged)
        for v in values:
            self._check((attribute, v))
        columns = [ev, *([*ev, comp.masks[(attribute, v)][0]] for v in values)]
        partial = (no_value and not self._total(attribute, merged)
                   and attribute in comp.has_masks)
        if partial:
            columns.append([*ev, comp.has_masks[attribute][1]])
        mant, exp = self._wmc(comp, columns)
        if mant[0] == 0.0:
            self._impossible(observed, observed_not, do or {}, merged)
        ratio = np.clip(np.ldexp(mant[1:] / mant[0], exp[1:] - exp[0]), 0.0, 1.0)
        out: dict[str | None, float] = {
            v: float(p) for v, p in zip(values, ratio[:len(values)], strict=True)}
        if no_value:
            out[None] = float(ratio[len(values)]) if partial else 0.0
        return out


# ------------------------------------------------------------ API arguments


def _attr_name(name: object, what: str) -> str:
    if not isinstance(name, str):
        raise KnowledgeError(
            f"{what}: an attribute name is a string such as \"rain\" or \"leak(hall)\","
            f" not {name!r} ({type(name).__name__})"
        )
    return name


def _value_name(attr: str, value: object, what: str) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        return str(int(value))  # a value of an integer sort such as {1..3} (numpy's too)
    raise KnowledgeError(
        f"{what}: the value of `{attr}` must be a string (or an int, for an integer"
        f" sort), not {value!r} ({type(value).__name__})"
    )


def _pairs(mapping: object, what: str) -> list[Pair]:
    """``attr -> value`` as checked string pairs (None: none)."""
    if mapping is None:
        return []
    if not isinstance(mapping, Mapping):
        raise KnowledgeError(
            f"{what} must be a mapping attribute -> value, not {type(mapping).__name__}"
        )
    out = []
    for a, v in mapping.items():
        attr = _attr_name(a, what)
        out.append((attr, _value_name(attr, v, what)))
    return out


def _as_query(query: object) -> PlogQuery:
    if isinstance(query, PlogQuery):
        return query
    if isinstance(query, str):
        from engine.plog.syntax import parse_query_statement

        return query_from_stmt(parse_query_statement(query))
    raise KnowledgeError(
        "a query is a parsed PlogQuery (engine.plog.parse_query) or its text,"
        f" not {type(query).__name__}"
    )


# ------------------------------------------------------------ reference paths


def problog_probability(
    compiled: CompiledPlog,
    target: Pair,
    evidence: Mapping[str, str],
    do: Mapping[str, str] | None = None,
) -> float:
    """``P(target | evidence)`` from ProbLog's own ``evaluate`` on the same d-DNNF.

    The cross-check for the vectorized circuit (ProbLog walks the d-DNNF in Python).
    """
    from problog.logic import Term

    comp = compiled._compiled(do)

    ev = {Term.from_string(atom_name(a, v)): True for a, v in evidence.items()}
    for name, _, value in comp.kb.evidence_all():  # type: ignore[attr-defined]
        if value not in (0, None):
            ev[name] = value is True or value == 1
    result = comp.kb.evaluate(evidence=ev)  # type: ignore[attr-defined]
    want = atom_name(*target).replace(" ", "")
    for t, p in result.items():
        if str(t).replace(" ", "") == want:
            return float(p)
    raise KeyError(target)


def recompiled_probability(
    program: PlogProgram,
    target: Pair,
    evidence: Mapping[str, str],
    do: Mapping[str, str] | None = None,
    backend: str = "sdd",
) -> float:
    """``P(target | evidence)`` by writing the evidence into the ProbLog text and
    compiling from scratch (the slow path the benchmark compares against)."""
    from problog import get_evaluatable
    from problog.program import PrologString

    text = to_problog(
        program,
        do=do,
        evidence={(a, v): True for a, v in evidence.items()},
        queries=[target],
        declare_evidence=False,
    )
    result = get_evaluatable(backend).create_from(PrologString(text)).evaluate()
    return float(next(iter(result.values())))
