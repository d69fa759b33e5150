"""Build the POMDP tensors from an observed ground program.

Every distribution is assembled per action, vectorised over the state table:
each ground rule contributes a boolean mask (where its body holds) and a
number.  The principle of indifference fills what the rules leave open, and
every row is validated here, with the rules that produced it, before
:class:`engine.model.POMDP` validates the result once more.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import clingo
import numpy as np
import scipy.sparse as sp

from engine.compile.ground import Conditions, GroundProgram, Mask, as_array
from engine.compile.numbers import check_float, parse_number
from engine.errors import (
    EngineError,
    KBContractError,
    ModelError,
    Note,
    SourceSpan,
    UnknownName,
    did_you_mean,
)
from engine.model import ATOL, POMDP
from engine.plog.syntax import TINY_PROBABILITY_HINT, tiny_probability
from engine.spaces import Factor, Space

__all__ = ["MAX_STATES", "Problems", "build_model"]

#: The most states a compiled model may have: its transition tables, the state
#: table and every belief are explicit arrays (390,626 states, the search KB
#: with six extra objects, compile in 5 s and 0.5 GB; ten times that would not
#: fit a solver's beliefs in memory).
MAX_STATES = 1_000_000

Sym = clingo.Symbol


@dataclass
class Problems:
    """Collects errors; raises the first at once when ``strict``."""

    strict: bool = True
    errors: list[EngineError] = field(default_factory=list)

    def add(self, error: EngineError) -> None:
        if self.strict:
            raise error
        self.errors.append(error)


@dataclass
class _Atom:
    """A reserved ground atom that can be true: its symbol, id and mask."""

    symbol: Sym
    atom: int
    mask: Mask
    _args: tuple[Sym, ...] | None = None

    @property
    def args(self) -> tuple[Sym, ...]:
        """The symbol's arguments (cached: each clingo call is slow)."""
        if self._args is None:
            self._args = tuple(self.symbol.arguments)
        return self._args


class _Builder:
    def __init__(
        self,
        program: GroundProgram,
        problems: Problems,
        *,
        plog_files: Sequence[Any] = (),
        prior_evidence: Mapping[str, str] | None = None,
        name: str = "pomdp",
    ) -> None:
        self.p = program
        self.problems = problems
        self.plog_files = plog_files
        self.prior_evidence = dict(prior_evidence or {})
        self.name = name

    # -------------------------------------------------------------- helpers
    def span(self, atom: int, name: str | None = None, symbol: Sym | None = None) -> SourceSpan | None:
        spans = self.p.spans_of(atom)
        if spans:
            return spans[0]
        if name is not None and symbol is not None:
            return self.p.declared_at(name, symbol)
        return None

    def notes(self, spans: Sequence[SourceSpan], what: str) -> tuple[Note, ...]:
        return tuple(Note(what, s) for s in spans)

    def model_error(
        self,
        message: str,
        spans: Sequence[SourceSpan] = (),
        *,
        fallback: SourceSpan | None = None,
        note: str = "",
        details: Sequence[str] = (),
        hint: str | None = None,
    ) -> None:
        """Report a model error at the first rule of ``spans`` (else ``fallback``).

        The other rules become notes labelled ``note``, so a message about
        conflicting or summing rules points at every rule involved.
        """
        spans = list(spans)
        self.problems.add(
            ModelError(
                message,
                span=spans[0] if spans else fallback,
                details=tuple(details),
                notes=self.notes(spans[1:], note) if note else (),
                hint=hint,
            )
        )

    def number(self, atom: _Atom, term: Sym, what: str, *, probability: bool) -> Fraction | None:
        cache = self.__dict__.setdefault("_numbers", {})
        key = (term, probability)
        if key in cache:
            return cache[key]  # type: ignore[no-any-return]
        failed = self.__dict__.setdefault("_bad_numbers", set())
        where = (term, probability, self.span(atom.atom))
        if where in failed:  # reported once per rule, not once per ground atom
            return None
        result = self._number(atom, term, what, probability=probability)
        if result is None:
            failed.add(where)
        else:
            cache[key] = result
        return result

    def _number(self, atom: _Atom, term: Sym, what: str, *, probability: bool) -> Fraction | None:
        try:
            value = parse_number(term)
            if value is not None:
                check_float(value)
        except OverflowError:
            self.problems.add(
                KBContractError(
                    f"{what} `{term}` is out of range for a float",
                    span=self.span(atom.atom),
                    details=(f"in `{atom.symbol}`",),
                    hint="the model's tensors hold floats (at most about 1.8e308 in size)",
                )
            )
            return None
        if value is None:
            self.problems.add(
                KBContractError(
                    f"cannot read {what} `{term}` as a number",
                    span=self.span(atom.atom),
                    details=(f"in `{atom.symbol}`",),
                    hint='write an exact decimal or rational as a string ("0.85", "17/20"), '
                    "an integer, or a pair (N, D)",
                )
            )
            return None
        if probability and not Fraction(0) <= value <= Fraction(1):
            self.problems.add(
                KBContractError(
                    f"probability `{term}` is not in [0, 1]",
                    span=self.span(atom.atom),
                    details=(f"in `{atom.symbol}`",),
                )
            )
            return None
        if probability and 0 < value < sys.float_info.min:
            self.problems.add(
                KBContractError(
                    tiny_probability(str(term)),
                    span=self.span(atom.atom),
                    details=(f"in `{atom.symbol}`",),
                    hint=TINY_PROBABILITY_HINT,
                )
            )
            return None
        return value

    def atoms(self, name: str, arity: int) -> list[_Atom]:
        """Reserved atoms that are true somewhere (state-dependent allowed)."""
        out = []
        for symbol, atom in self.p.atoms(name, arity):
            mask = self.cond.mask(atom) if hasattr(self, "cond") else None
            out.append(_Atom(symbol, atom, mask))
        return out

    def constants(self, name: str, arity: int, *, pre: Conditions | None = None) -> list[Sym]:
        """Atoms of a declaration predicate; they must not depend on the state."""
        cond = pre or self.cond
        out = []
        for symbol, atom in self.p.atoms(name, arity):
            dependent = pre is not None and pre.depends(atom, self.state_atoms)
            m = False if dependent else cond.mask(atom)
            if m is False and not dependent:
                continue
            if dependent or m is not True:
                self.problems.add(
                    KBContractError(
                        f"`{symbol}` depends on the state",
                        span=self.p.declared_atom(symbol),
                        hint=f"`{name}/{arity}` declares the model; it must not test holds/2",
                    )
                )
                continue
            out.append(symbol)
        return out

    def restricted(self, mask: Mask) -> Mask:
        if mask is True or mask is False or self.keep_all:
            return mask
        return mask[self.keep]

    def state_mask(self, atom: int) -> Mask:
        m = self.cached.get(atom)
        if m is None:
            m = self.restricted(self.cond.mask(atom))
            self.cached[atom] = m
        return m

    # ------------------------------------------------------------ the model
    def build(self) -> POMDP | None:
        if not self._states():
            return None
        self._actions_and_observations()
        if not self.action_syms or not self.obs_syms:
            return None
        self._check_holds_refs()
        discount = self._discount()
        self._group()
        T: list[Any] = []
        Z: list[Any] = []
        R = np.zeros((len(self.action_syms), self.n))
        provenance: dict[tuple[str, int, int], tuple[SourceSpan, ...]] = {}
        ok = True
        for i, a in enumerate(self.action_syms):
            group = self.groups.get(a, {})
            t = self._transition(i, a, group)
            z = self._observation(i, a, group)
            r = self._reward(i, a, group, R)
            ok = ok and t is not None and z is not None and r
            T.append(t)
            Z.append(z)
            for kind, names in (
                ("transition", ("random", "pr", "goto", "terminates", "legal")),
                ("observation", ("observes", "pr_obs")),
                ("reward", ("reward",)),
            ):
                spans: list[SourceSpan] = []
                for nm in names:
                    for atom in group.get(nm, ()):
                        for s in self.p.spans_of(atom.atom):
                            if s not in spans:
                                spans.append(s)
                if spans:
                    provenance[(kind, i, -1)] = tuple(spans)
        by_name = {str(f): f for f in self.factor_syms}
        for j, f in enumerate(self.observable):
            where = self.p.declared_at("observable", by_name[f])
            if where is not None:  # (cited by POMDP when an observation does not reveal f)
                provenance[("observable", j, -1)] = (where,)
        initial = self._initial(provenance)
        if not ok or initial is None or discount is None:
            return None
        terminal = np.zeros(self.n, dtype=bool)
        for s in self.terminal:
            terminal[self.space.index(s)] = True
        try:
            return POMDP(
                states=self.space,
                actions=Space.flat("action", [str(a) for a in self.action_syms]),
                observations=Space.flat("observation", [str(o) for o in self.obs_syms]),
                T=tuple(T),
                Z=tuple(Z),
                R=R,
                discount=discount,
                initial=initial,
                terminal=terminal,
                observable=tuple(self.observable),
                provenance=provenance,
                name=self.name,
            )
        except ModelError as exc:
            self.problems.add(exc)
            return None

    # --------------------------------------------------------------- states
    def _states(self) -> bool:
        p = self.p
        pre = Conditions(p, {}, 1)
        # Declarations are evaluated before the state table exists; one that
        # depends on a state atom (found structurally) is reported.
        for atom in list(p.externals):
            pre.memo[atom] = p.externals[atom]
        self.state_atoms = {lit for _, lit in p.atoms("holds", 2) + p.atoms("holds", 1)}
        for lit in self.state_atoms:
            pre.memo[lit] = False  # only read by atoms that do not depend on it
        factors = [s.arguments[0] for s in self.constants("factor", 1, pre=pre)]
        order: dict[Sym, tuple[int, int]] = {}
        for sym in self.constants("factor_order", 2, pre=pre):
            f, n = sym.arguments
            if f not in factors:
                self._unknown_factor(f, self.p.declared_at("factor_order", f))
            elif n.type == clingo.SymbolType.Number:
                order[f] = (0, n.number)
            else:  # (it was ignored)
                self._bad_order(sym, n)
        factors.sort(key=lambda f: (order.get(f, (1, 0)), f))
        values: dict[Sym, list[Sym]] = {f: [] for f in factors}
        for sym in self.constants("value", 2, pre=pre):
            f, v = sym.arguments
            if f not in values:
                self._unknown_factor(f, self.p.declared_at("value", f))
                continue
            values[f].append(v)
        self.specials = sorted(s.arguments[0] for s in self.constants("special", 1, pre=pre))
        self.declared_specials = [str(s) for s in self.specials]
        self.terminal = [str(s.arguments[0]) for s in sorted(self.constants("terminal", 1, pre=pre))]
        for s in self.specials:
            if str(s) not in self.terminal:
                self.problems.add(
                    KBContractError(
                        f"special state `{s}` is not terminal",
                        span=self.p.declared_at("special", s),
                        hint=f"special states are absorbing; declare `terminal({s}).`",
                    )
                )
        if not factors and not self.specials:
            self.problems.add(
                KBContractError(
                    "the knowledge base declares no state factor",
                    hint="declare factors and their values: `factor(door). value(door, (left; right)).`",
                )
            )
            return False
        ok = True
        for f in factors:
            if not values[f]:
                self.problems.add(
                    KBContractError(
                        f"factor `{f}` has no values",
                        span=self.p.declared_at("factor", f),
                        hint=f"declare them with `value({f}, V).`",
                    )
                )
                ok = False
        if not ok:
            return False
        self.factor_syms = factors
        rank: dict[tuple[Sym, Sym], int] = {}
        for sym in self.constants("value_order", 3, pre=pre):
            f, v, n = sym.arguments
            if f not in values:
                self._unknown_factor(f, self.p.declared_atom(sym))
            elif v not in values[f]:
                # (a typo would silently leave the order as it was; a value only
                # some settings declare gets its order under the same condition,
                # as kb/dialog/model.lp orders its twin's `unknown`)
                names = [str(x) for x in values[f]]
                self.problems.add(
                    UnknownName(
                        f"unknown value `{v}` of factor `{f}`",
                        span=self.p.declared_atom(sym),
                        details=(f"in `{sym}`",),
                        hint=did_you_mean(str(v), names)
                        or f"values: {', '.join(names)} (order a value some settings "
                        "add under the condition that adds it)",
                    )
                )
            elif n.type == clingo.SymbolType.Number:
                rank[(f, v)] = n.number
            else:
                self._bad_order(sym, n)
        self.value_syms = {
            f: sorted(vs, key=lambda v, f=f: (rank.get((f, v), 0), v)) for f, vs in values.items()
        }
        self.value_index = {f: {v: k for k, v in enumerate(vs)} for f, vs in self.value_syms.items()}
        sizes = [len(self.value_syms[f]) for f in factors]
        n_prod = math.prod(sizes) if factors else 0
        if n_prod > MAX_STATES:  # (numpy could not even allocate the table past ~1e18)
            self.problems.add(
                ModelError(
                    f"the factors give {n_prod:,} states, more than a compiled model holds "
                    f"({MAX_STATES:,}: its tables and beliefs are explicit arrays)",
                    details=[", ".join(f"{f}: {n}" for f, n in list(zip(factors, sizes, strict=True))[:8])
                             + (f", and {len(factors) - 8} more factors" if len(factors) > 8
                                else "")],
                    span=self.p.declared_at("factor", factors[sizes.index(max(sizes))]),
                    hint="fewer factors or values; a larger domain needs a generative "
                    "simulator (POMCP) rather than a compiled model",
                )
            )
            return False
        if factors:
            table = np.indices(sizes).reshape(len(sizes), -1).T.astype(np.int64)
        else:
            table = np.zeros((0, 0), dtype=np.int64)
            n_prod = 0
        n_spec = len(self.specials)
        total = n_prod + n_spec
        holds: dict[int, Any] = {}
        for j, f in enumerate(factors):
            for k, v in enumerate(self.value_syms[f]):
                lit = p.literal(clingo.Function("holds", [f, v]))
                if lit is not None:
                    m = np.zeros(total, dtype=bool)
                    m[:n_prod] = table[:, j] == k
                    holds[lit] = m
        for k, s in enumerate(self.specials):
            lit = p.literal(clingo.Function("holds", [s]))
            if lit is not None:
                m = np.zeros(total, dtype=bool)
                m[n_prod + k] = True
                holds[lit] = m
        self.cond = Conditions(p, holds, total)
        invalid = np.zeros(total, dtype=bool)
        constraint_spans: list[SourceSpan] = []
        for rule in p.rules:
            if rule.head or rule.choice:
                continue
            if p.choices and not rule.sources:
                continue  # a choice rule's bounds (`1 { ... } 1.`): the rule is reported
            for lit in rule.body:
                self.cond.mask(abs(lit))
            m = self.cond.body_mask(rule)
            if m is True:
                self.problems.add(
                    KBContractError(
                        "the knowledge base is inconsistent: a constraint holds in every state",
                        span=p.sources.get(rule.sources[0]) if rule.sources else None,
                    )
                )
                return False
            if m is not False:
                invalid |= m
                constraint_spans += [p.sources[s] for s in rule.sources
                                     if p.sources[s] not in constraint_spans]
        keep = np.nonzero(~invalid)[0]
        constraint_spans.sort(key=lambda sp_: (sp_.path, sp_.line, sp_.column))
        if keep.size == 0 or (n_prod and not (keep < n_prod).any()):
            # (with a special state left, this read "initial probabilities of
            # the special states exceed 1", with no location)
            self.problems.add(
                KBContractError(
                    "the constraints exclude every state" if keep.size == 0 else
                    "the constraints exclude every assignment of the factors "
                    "(only special states are left)",
                    span=constraint_spans[0] if constraint_spans else None,
                    notes=self.notes(constraint_spans[1:], "another constraint excluding states"),
                    hint="a constraint `:- Body.` removes the states where Body holds; "
                    "together they must leave at least one assignment of the factors",
                )
            )
            return False
        self.keep = keep
        self.keep_all = keep.size == total
        self.cached: dict[int, Mask] = {}
        kept_assign = keep[keep < n_prod]
        kept_spec = [str(self.specials[k - n_prod]) for k in keep[keep >= n_prod]]
        self.specials = [s for s in self.specials if str(s) in kept_spec]
        self.terminal = [t for t in self.terminal if t in kept_spec]
        self.table = table[kept_assign]
        self.sizes = sizes
        self.n_assign = len(kept_assign)
        self.space = Space(
            tuple(Factor(str(f), tuple(str(v) for v in self.value_syms[f])) for f in factors),
            self.table,
            tuple(kept_spec),
        )
        self.n = len(self.space)
        radix = np.ones(len(sizes), dtype=np.int64)
        for j in range(len(sizes) - 2, -1, -1):
            radix[j] = radix[j + 1] * sizes[j + 1]
        self.radix = radix
        self.codes = self.table @ radix if factors else np.zeros(0, dtype=np.int64)
        self.observable = []
        for sym in self.constants("observable", 1):
            f = sym.arguments[0]
            if f not in self.value_syms:
                self._unknown_factor(f, self.p.declared_at("observable", f))
            else:
                self.observable.append(str(f))
        return True

    def _value_probability(
        self, x: _Atom, f: Sym, v: Sym, pterm: Sym
    ) -> tuple[int, Any] | None:
        """(value index, probability) of a rule giving factor ``f`` the value ``v``.

        None once an unknown factor or value, or an unreadable number, has
        been reported.
        """
        if f not in self.value_syms:
            self._unknown_factor(f, self.span(x.atom), x.symbol)
            return None
        if v not in self.value_index[f]:
            self._unknown_value(f, v, self.span(x.atom), x.symbol)
            return None
        p = self.number(x, pterm, "probability", probability=True)
        if p is None:
            return None
        return self.value_index[f][v], p

    def _bad_order(self, sym: Sym, n: Sym) -> None:
        self.problems.add(
            KBContractError(
                f"the order `{n}` is not an integer",
                span=self.p.declared_atom(sym),
                details=(f"in `{sym}`",),
                hint=f"write `{sym.name}/{len(sym.arguments)}` with a clingo integer as N, "
                f"e.g. `{sym.name}({', '.join(str(a) for a in sym.arguments[:-1])}, 2)`",
            )
        )

    def _unknown_factor(self, f: Sym, span: SourceSpan | None, atom: Sym | None = None) -> None:
        names = [str(x) for x in getattr(self, "factor_syms", [])] or [
            str(s.arguments[0]) for s, _ in self.p.atoms("factor", 1)
        ]
        self.problems.add(
            UnknownName(
                f"unknown factor `{f}`",
                span=span,
                details=(f"in `{atom}`",) if atom is not None else (),
                hint=did_you_mean(str(f), names) or f"factors: {', '.join(names) or '(none)'}",
            )
        )

    def _unknown_observation(self, x: _Atom, o: Sym) -> UnknownName:
        """The error for an observation ``o`` no ``observation/1`` fact declares."""
        return UnknownName(
            f"unknown observation `{o}`",
            span=self.span(x.atom),
            details=(f"in `{x.symbol}`",),
            hint=did_you_mean(str(o), [str(y) for y in self.obs_syms])
            or f"declare it with `observation({o}).`",
        )

    def _unknown_value(self, f: Sym, v: Sym, span: SourceSpan | None, atom: Sym | None = None) -> None:
        names = [str(x) for x in self.value_syms[f]]
        self.problems.add(
            UnknownName(
                f"unknown value `{v}` of factor `{f}`",
                span=span,
                details=(f"in `{atom}`",) if atom is not None else (),
                hint=did_you_mean(str(v), names) or f"values: {', '.join(names)}",
            )
        )

    def _check_holds_refs(self) -> None:
        seen: set[tuple[str, int, int]] = set()
        for arity, span in self.p.bad_holds:  # (they were never true, silently)
            self.problems.add(
                KBContractError(
                    f"`holds/{arity}` is not a state atom",
                    span=span,
                    hint="test a factor with `holds(F, V)` or a special state with `holds(S)`",
                )
            )
        for ref in self.p.holds_refs:
            key = (ref.span.path, ref.span.line, ref.span.column)
            if key in seen:
                continue
            seen.add(key)
            if ref.special:
                self._check_special_ref(ref.factor, ref.span)
            elif ref.factor not in self.value_syms:
                self._unknown_factor(ref.factor, ref.span)
            elif ref.value is not None and ref.value not in self.value_index[ref.factor]:
                self._unknown_value(ref.factor, ref.value, ref.span)

    def _check_special_ref(self, s: Sym, span: SourceSpan) -> None:
        """``holds(S)`` with ``S`` not a declared special state (it was never true, silently)."""
        if str(s) in self.declared_specials:
            return
        names = self.declared_specials
        if s in self.value_syms:
            hint = f"`{s}` is a factor: test its value with `holds({s}, V)`"
        else:
            hint = did_you_mean(str(s), names) or (
                f"special states: {', '.join(names)}" if names
                else f"declare it with `terminal({s}).`")
        self.problems.add(UnknownName(f"unknown special state `{s}`", span=span, hint=hint))

    # ------------------------------------------------- actions, observations
    def _actions_and_observations(self) -> None:
        self.action_syms = sorted(s.arguments[0] for s in self.constants("action", 1))
        self.obs_syms = sorted(s.arguments[0] for s in self.constants("observation", 1))
        if not self.action_syms:
            self.problems.add(
                KBContractError(
                    "the knowledge base declares no action",
                    hint="declare actions with `action(A).`",
                )
            )
        if not self.obs_syms:
            self.problems.add(
                KBContractError(
                    "the knowledge base declares no observation",
                    hint="declare observations with `observation(O).`",
                )
            )
        self.action_index = {a: i for i, a in enumerate(self.action_syms)}
        self.obs_index = {o: i for i, o in enumerate(self.obs_syms)}

    def _discount(self) -> float | None:
        found = [_Atom(s, a, self.cond.mask(a)) for s, a in self.p.atoms("discount", 1)]
        found = [x for x in found if x.mask is not False]
        if not found:
            self.problems.add(
                KBContractError(
                    "the knowledge base declares no discount",
                    hint='declare it with `discount("0.95").`',
                )
            )
            return None
        if len(found) > 1:
            spans = [self.span(x.atom) for x in found]
            self.problems.add(
                KBContractError(
                    "the knowledge base declares more than one discount",
                    span=spans[0],
                    details=tuple(f"`{x.symbol}`" for x in found),
                    notes=self.notes([s for s in spans[1:] if s], "another discount"),
                )
            )
            return None
        x = found[0]
        if x.mask is not True:
            self.problems.add(
                KBContractError("the discount depends on the state", span=self.span(x.atom))
            )
            return None
        exact = self.number(x, x.args[0], "discount", probability=False)
        value = None if exact is None else float(exact)
        if value is not None and not 0 < value <= 1:
            self.problems.add(
                KBContractError(
                    f"discount `{x.args[0]}` is not in (0, 1]",
                    span=self.span(x.atom),
                )
            )
            return None
        return value

    def _group(self) -> None:
        """Reserved state-dependent atoms, by action, restricted to the states."""
        self.groups: dict[Sym, dict[str, list[_Atom]]] = {a: {} for a in self.action_syms}
        for name, arity in (
            ("legal", 1), ("random", 2), ("pr", 4), ("goto", 2), ("terminates", 1),
            ("observes", 2), ("pr_obs", 3), ("reward", 2),
        ):
            for symbol, atom in self.p.atoms(name, arity):
                mask = self.state_mask(atom)
                if mask is False:
                    continue
                x = _Atom(symbol, atom, mask)
                a = x.args[0]
                group = self.groups.get(a)
                if group is None:
                    hint = did_you_mean(str(a), [str(y) for y in self.action_syms])
                    self.problems.add(
                        UnknownName(
                            f"unknown action `{a}`",
                            span=self.span(atom),
                            details=(f"in `{symbol}`",),
                            hint=hint or f"declare it with `action({a}).`",
                        )
                    )
                    continue
                group.setdefault(name, []).append(x)

    def _words(self, s: int) -> str:
        """State ``s`` in words, always ``factor=value, ...`` (or its special name)."""
        values = self.space.assignment(s)
        if not values:
            return self.space.label(s)
        return ", ".join(f"{f}={v}" for f, v in values.items())

    def _rules_at(self, atoms: Sequence[_Atom], s: int) -> list[SourceSpan]:
        """Spans of the rules that make one of ``atoms`` true in (kept) state s."""
        state = int(self.keep[s])
        spans: list[SourceSpan] = []
        for x in atoms:
            m = x.mask
            if m is False or (m is not True and not m[s]):
                continue
            for rule in self.cond.rules_at(x.atom, state):
                for src in rule.sources:
                    span = self.p.sources[src]
                    if span not in spans:
                        spans.append(span)
        return spans

    def _distribution_error(
        self, what: str, a: Sym, s: int, total: float, atoms: Sequence[_Atom], rows: int, *,
        next_state: bool, detail: str = "",
    ) -> None:
        spans = self._rules_at(atoms, s)
        where = "next state" if next_state else "state"
        details = [f"action `{a}`, {where} `{self._words(s)}`: sum = {total:.12g}" + detail]
        if rows > 1:
            details.append(f"({rows} {where}s in all)")
        self.model_error(
            f"{what} do not sum to 1",
            spans,
            note="rule contributing to this distribution",
            details=details,
            hint="the probabilities a rule gives for one action and state must sum to "
            "at most 1; the rest is spread over the values no rule names",
        )

    def _fill(
        self, a: Sym, atoms: Sequence[tuple[_Atom, int, Fraction]], width: int,
        allowed: np.ndarray | None, what: str, *, next_state: bool, rows: np.ndarray,
    ) -> np.ndarray | None:
        """Distribution (n, width) from rule masks plus indifference.

        ``atoms`` are (atom, column, probability); ``allowed`` (n, width) is
        the range (None: every column); only ``rows`` are validated.  The
        sums are exact: probabilities are scaled to integers over their
        common denominator, so each entry is the correctly rounded float of
        its exact rational value (1 - 0.85 gives 0.15, not 0.15000000000000002).
        """
        n = self.n
        denom = 1
        for _, _, p in atoms:
            denom = math.lcm(denom, p.denominator)
        exact = denom < 2**40
        scale = denom if exact else 1
        num = np.zeros((n, width), dtype=np.int64 if exact else np.float64)
        assigned = np.zeros((n, width))
        have = np.zeros((n, width), dtype=bool)
        for x, c, p in atoms:
            m = as_array(x.mask, n)
            value = int(p * scale) if exact else float(p)
            clash = m & have[:, c] & (num[:, c] != value)
            if clash.any():
                s = int(np.nonzero(clash)[0][0])
                others = [y for y, c2, _ in atoms if c2 == c]
                spans = self._rules_at(others, s)
                self.model_error(
                    f"{what}: two rules give different probabilities to one value",
                    spans,
                    fallback=self.span(x.atom),
                    note="conflicting rule",
                    details=(f"action `{a}`, state `{self._words(s)}`, `{x.symbol}`",),
                )
                return None
            num[m, c] = value
            assigned[m, c] = float(p)
            have[m, c] = True
        free = ~have if allowed is None else (allowed & ~have)
        if allowed is not None:
            outside = have & ~allowed
            bad = np.nonzero(outside[rows].any(axis=1))[0]
            if bad.size:
                s = int(rows[bad[0]])
                c = int(np.nonzero(outside[s])[0][0])
                hit = [x for x, c2, _ in atoms if c2 == c]
                spans = self._rules_at(hit, s)
                # (the observation was not named: `pr_obs(A, O, P)`'s O)
                self.model_error(
                    f"{what}: a rule gives a probability outside the range",
                    spans,
                    details=(f"action `{a}`, next state `{self._words(s)}`: observation "
                             f"`{hit[0].args[1]}` is not in the range there",),
                    hint="add the observation to the range with `observes/2`",
                )
                return None
        rest = scale - num.sum(axis=1)
        n_free = free.sum(axis=1)
        if exact:
            over = rest < 0
            short = (n_free == 0) & (rest != 0)
        else:
            over = rest < -ATOL
            short = (n_free == 0) & (np.abs(rest) > ATOL)
        bad_rows = rows[(over | short)[rows]]
        if bad_rows.size:
            s = int(bad_rows[0])
            detail = " (no value left for indifference)" if n_free[s] == 0 else ""
            hit = [x for x, _, _ in atoms]
            self._distribution_error(
                what, a, s, float(num[s].sum()) / scale, hit, bad_rows.size,
                next_state=next_state, detail=detail,
            )
            return None
        share = np.where(
            n_free > 0,
            np.clip(rest, 0, None).astype(np.float64) / (np.maximum(n_free, 1) * scale).astype(np.float64),
            0.0,
        )
        return np.where(free, share[:, None], assigned)

    # ----------------------------------------------------------- transition
    def _transition(self, i: int, a: Sym, group: Mapping[str, list[_Atom]]) -> Any:
        n, na = self.n, self.n_assign
        legal = self._legal(group)
        goto = np.full(n, -1, dtype=np.int64)
        targets: list[tuple[_Atom, int]] = []
        for x in group.get("goto", ()):
            s = x.args[1]
            if str(s) not in self.space.specials:
                self.problems.add(
                    UnknownName(
                        f"unknown special state `{s}`",
                        span=self.span(x.atom),
                        hint=did_you_mean(str(s), self.space.specials)
                        or f"declare it with `special({s}). terminal({s}).`",
                    )
                )
                return None
            targets.append((x, self.space.index(str(s))))
        if group.get("terminates"):
            if len(self.terminal) != 1:
                self.problems.add(
                    KBContractError(
                        "`terminates/1` needs exactly one terminal state, "
                        f"actual {len(self.terminal)}",
                        span=self.span(group["terminates"][0].atom),
                        hint="declare `terminal(term).` or use `goto(A, S)`",
                    )
                )
                return None
            t = self.space.index(self.terminal[0])
            targets += [(x, t) for x in group["terminates"]]
        if (
            legal is True
            and not group.get("random")
            and not group.get("pr")
            and (not targets or (len({t for _, t in targets}) == 1
                                 and any(x.mask is True for x, _ in targets)))
        ):
            # The common cases -- questions (identity) and reports (all to
            # one special state) -- share one matrix per target.
            return self._shared_transition(targets[0][1] if targets else -1)
        for x, t in targets:
            m = as_array(x.mask, n).copy()
            m[na:] = False
            clash = m & (goto >= 0) & (goto != t)
            if clash.any():
                s = int(np.nonzero(clash)[0][0])
                self.model_error(
                    "an action goes to two special states at once",
                    fallback=self.span(x.atom),
                    details=(f"action `{a}`, state `{self._words(s)}`",),
                )
                return None
            goto[m] = t
        # The rules are checked where they hold, legal or not (a sum of 1.4 in a
        # state where the action is illegal is as wrong as anywhere: it was
        # accepted while two probabilities for one value were refused there;
        # QA 21); only the tensor then leaves an illegal action's state as it is.
        ruled = goto.copy()
        if legal is not True:
            goto[~as_array(legal, n)] = -1  # an illegal action leaves the state as it is
        active = np.zeros(n, dtype=bool)
        active[:na] = True
        active &= goto < 0
        active &= as_array(legal, n)
        random: dict[Sym, Mask] = {}
        for x in group.get("random", ()):
            f = x.args[1]
            if f not in self.value_syms:
                self._unknown_factor(f, self.span(x.atom), x.symbol)
                return None
            random[f] = _or(random.get(f, False), x.mask)
        probs: dict[Sym, list[tuple[_Atom, int, float]]] = {}
        for x in group.get("pr", ()):
            _, f, v, pterm = x.args
            got = self._value_probability(x, f, v, pterm)
            if got is None:
                return None
            probs.setdefault(f, []).append((x, *got))
            random[f] = _or(random.get(f, False), x.mask)
        for f, changes in random.items():  # (goto won silently)
            both = as_array(changes, n) & (ruled >= 0)
            if both.any():
                s = int(np.nonzero(both)[0][0])
                moved = [x for x, _ in targets]
                changed = [x for x in (*group.get("random", ()), *group.get("pr", ()))
                           if x.args[1] == f]
                spans = self._rules_at(moved, s)
                spans += [sp_ for sp_ in self._rules_at(changed, s) if sp_ not in spans]
                self.model_error(
                    "an action goes to a special state and changes a factor at once",
                    spans,
                    note="conflicting rule",
                    details=(f"action `{a}`, state `{self._words(s)}`: it goes to "
                             f"`{self.space.label(int(ruled[s]))}` and changes `{f}`",),
                    hint="in a state, an action either moves to a special state or changes "
                    "factors; add the negated condition of one rule to the other",
                )
                return None
        rows_idx: list[np.ndarray] = []
        cols_idx: list[np.ndarray] = []
        data: list[np.ndarray] = []
        # Rows that stay where they are: specials, illegal rows.
        stay = np.ones(n, dtype=bool)
        stay &= ~active
        stay &= goto < 0
        s_stay = np.nonzero(stay)[0]
        rows_idx.append(s_stay)
        cols_idx.append(s_stay)
        data.append(np.ones(s_stay.size))
        s_goto = np.nonzero(goto >= 0)[0]
        rows_idx.append(s_goto)
        cols_idx.append(goto[s_goto])
        data.append(np.ones(s_goto.size))
        act = np.nonzero(active)[0]
        factor_pos = {f: j for j, f in enumerate(self.factor_syms)}
        dists: dict[Sym, np.ndarray] = {}
        ruled_rows = np.zeros(n, dtype=bool)
        ruled_rows[:na] = True
        ruled_rows &= ruled < 0
        for f in sorted(random, key=lambda f: factor_pos[f]):
            dist = self._fill(
                a, probs.get(f, []), len(self.value_syms[f]), None,
                f"transition probabilities of `{f}`",
                next_state=False, rows=np.nonzero(ruled_rows & as_array(random[f], n))[0],
            )
            if dist is None:
                return None
            dists[f] = dist
        if act.size:
            if not random:
                rows_idx.append(act)
                cols_idx.append(act)
                data.append(np.ones(act.size))
            else:
                entry_row = act
                entry_tab = self.table[act].copy()
                entry_p = np.ones(act.size)
                for f in sorted(random, key=lambda f: factor_pos[f]):
                    j = factor_pos[f]
                    dist = dists[f]
                    changes = as_array(random[f], n)[entry_row]
                    keep_r, keep_t, keep_p = entry_row[~changes], entry_tab[~changes], entry_p[~changes]
                    ch_r, ch_t, ch_p = entry_row[changes], entry_tab[changes], entry_p[changes]
                    d = dist[ch_r]
                    e, v = np.nonzero(d > 0)
                    new_t = ch_t[e].copy()
                    new_t[:, j] = v
                    entry_row = np.concatenate([keep_r, ch_r[e]])
                    entry_tab = np.concatenate([keep_t, new_t])
                    entry_p = np.concatenate([keep_p, ch_p[e] * d[e, v]])
                codes = entry_tab @ self.radix
                pos = np.searchsorted(self.codes, codes)
                pos_c = np.minimum(pos, len(self.codes) - 1)
                missing = self.codes[pos_c] != codes
                if missing.any():
                    # every offending transition of this action, not only the first
                    # (a user fixing one at a time needed several rounds)
                    bad = np.nonzero(missing)[0]
                    pairs = sorted({(int(entry_row[k]), int(codes[k])): k for k in bad}.items())
                    hit = [x for lst in probs.values() for x, _, _ in lst]
                    spans: list[SourceSpan] = []
                    lines: list[str] = []
                    for (s, _), k in pairs:
                        for sp_ in self._rules_at(hit, s):
                            if sp_ not in spans:
                                spans.append(sp_)
                        if len(lines) < _SHOWN_TRANSITIONS:
                            target = ", ".join(
                                f"{f}={self.value_syms[f][int(entry_tab[k, j])]}"
                                for j, f in enumerate(self.factor_syms)
                            )
                            lines.append(f"state `{self._words(s)}` -> `{target}`")
                    if len(pairs) > len(lines):
                        lines.append(f"(and {len(pairs) - len(lines)} more)")
                    if len(pairs) > 1:
                        n_from = len({s for (s, _), _ in pairs})
                        lines.insert(0, f"{len(pairs)} transitions from {n_from} states:")
                    spans = spans or [
                        sp_ for x in group.get("random", ()) for sp_ in self.p.spans_of(x.atom)
                    ]
                    self.model_error(
                        f"a transition of action `{a}` reaches a state the constraints exclude",
                        spans,
                        note="rule contributing to this transition",
                        details=tuple(lines),
                    )
                    return None
                rows_idx.append(entry_row)
                cols_idx.append(pos_c)
                data.append(entry_p)
        return _csr(np.concatenate(rows_idx), np.concatenate(cols_idx), np.concatenate(data), (n, n))

    def _shared_transition(self, target: int) -> Any:
        cache = self.__dict__.setdefault("_shared_T", {})
        if target not in cache:
            n, na = self.n, self.n_assign
            cols = np.arange(n, dtype=np.int64)
            if target >= 0:
                cols[:na] = target
            cache[target] = _csr(np.arange(n, dtype=np.int64), cols, np.ones(n), (n, n))
        return cache[target]

    def _legal(self, group: Mapping[str, list[_Atom]]) -> Mask:
        legal = group.get("legal")
        if not legal:
            return True
        out: Mask = False
        for x in legal:
            out = _or(out, x.mask)
        return out

    # ---------------------------------------------------------- observation
    def _observation(self, i: int, a: Sym, group: Mapping[str, list[_Atom]]) -> Any:
        n = self.n
        observes = group.get("observes", [])
        if not observes:
            self.problems.add(
                KBContractError(
                    f"action `{a}` has no observation distribution",
                    span=self.p.declared_at("action", a),
                    hint=f"give its range with `observes({a}, O)` (and `pr_obs/3` "
                    "for probabilities other than uniform)",
                )
            )
            return None
        cols: dict[Sym, int] = {}
        for x in observes:
            o = x.args[1]
            if o not in self.obs_index:
                self.problems.add(self._unknown_observation(x, o))
                return None
            cols.setdefault(o, len(cols))
        k = len(cols)
        if not group.get("pr_obs") and all(x.mask is True for x in observes):
            # Unconditional range, no probabilities: uniform, shared per range.
            key = tuple(sorted(self.obs_index[o] for o in cols))
            cache = self.__dict__.setdefault("_shared_Z", {})
            if key not in cache:
                idx = np.array(key, dtype=np.int64)
                cache[key] = _csr(
                    np.repeat(np.arange(n, dtype=np.int64), k), np.tile(idx, n),
                    np.full(n * k, 1.0 / k), (n, len(self.obs_syms)),
                )
            return cache[key]
        allowed = np.zeros((n, k), dtype=bool)
        for x in observes:
            c = cols[x.args[1]]
            allowed[:, c] |= as_array(x.mask, n)
        empty = ~allowed.any(axis=1)
        if empty.any():
            s = int(np.nonzero(empty)[0][0])
            self.problems.add(
                KBContractError(
                    f"action `{a}` has no observation distribution in some states",
                    span=self.span(observes[0].atom),
                    details=(f"next state `{self._words(s)}`: no `observes({a}, O)` holds"
                             + (f" ({int(empty.sum())} states in all)" if empty.sum() > 1 else ""),),
                )
            )
            return None
        assigned: list[tuple[_Atom, int, float]] = []
        for x in group.get("pr_obs", ()):
            _, o, pterm = x.args
            if o not in cols:
                if o not in self.obs_index:
                    # (with the declaration hint `observes/2` gets: QA 21)
                    self.problems.add(self._unknown_observation(x, o))
                else:
                    self.model_error(
                        f"observation `{o}` is not in the range of action `{a}`",
                        fallback=self.span(x.atom),
                        details=(f"in `{x.symbol}`",),
                        hint=f"add `observes({a}, {o}).`",
                    )
                return None
            p = self.number(x, pterm, "probability", probability=True)
            if p is None:
                return None
            assigned.append((x, cols[o], p))
        dist = self._fill(
            a, assigned, k, allowed, "observation probabilities",
            next_state=True, rows=np.arange(n),
        )
        if dist is None:
            return None
        order = np.array([self.obs_index[o] for o in cols], dtype=np.int64)
        r, c = np.nonzero(dist)
        return _csr(r, order[c], dist[r, c], (n, len(self.obs_syms)))

    # --------------------------------------------------------------- reward
    def _reward(self, i: int, a: Sym, group: Mapping[str, list[_Atom]], R: np.ndarray) -> bool:
        n = self.n
        row = R[i]
        rewards = group.get("reward", ())
        count = np.zeros(n, dtype=np.int8) if len(rewards) > 1 else None
        for x in rewards:
            exact = self.number(x, x.args[1], "reward", probability=False)
            if exact is None:
                return False
            value = float(exact)
            if x.mask is True:
                row[:] = value
            else:
                np.copyto(row, value, where=x.mask)
            if count is not None:
                count += x.mask
        # Two true reward atoms of one action differ in their value, so any
        # overlap is a conflict (checked only when one is possible).
        if count is not None and count.max() > 1:
            s = int(np.argmax(count > 1))
            values = {float(parse_number(x.args[1]) or 0) for x in rewards
                      if x.mask is True or x.mask[s]}
            if len(values) > 1:
                spans = self._rules_at(rewards, s)
                self.model_error(
                    "two rules give different rewards",
                    spans,
                    fallback=self.span(rewards[0].atom),
                    note="conflicting reward rule",
                    details=(f"action `{a}`, state `{self._words(s)}`",),
                    hint="write one reward rule per action and state (sum the parts in the rule)",
                )
                return False
        legal = self._legal(group)
        if legal is not True:
            illegal = ~as_array(legal, n)
            illegal[self.n_assign:] = False
            if illegal.any():
                cost = self._illegal_reward(group["legal"])
                if cost is None:
                    return False
                row[illegal] = cost
        row[self.n_assign:] = 0.0  # special states are terminal: zero reward
        return True

    def _illegal_reward(self, legal: Sequence[_Atom]) -> float | None:
        if hasattr(self, "_illegal_cache"):
            return self._illegal_cache  # type: ignore[no-any-return]
        found = [x for x in self.atoms("illegal_reward", 1) if x.mask is not False]
        value = None
        if len(found) != 1 or found[0].mask is not True:
            # located at the illegal_reward facts, or (none) at the first legal/1 rule
            spans = sorted({sp_ for x in found for sp_ in self.p.spans_of(x.atom)},
                           key=lambda sp_: (sp_.path, sp_.line, sp_.column))
            legal_spans = [sp_ for x in legal for sp_ in self.p.spans_of(x.atom)]
            found.sort(key=lambda x: next(((sp_.path, sp_.line, sp_.column)
                                           for sp_ in self.p.spans_of(x.atom)), ("", 0, 0)))
            if not found:
                detail = "no `illegal_reward/1` is given"
            elif len(found) > 1:
                detail = "several: " + ", ".join(f"`{x.symbol}`" for x in found)
            else:
                detail = f"`{found[0].symbol}` depends on the state"
            self.problems.add(
                KBContractError(
                    "actions have preconditions (`legal/1`) but no single `illegal_reward/1`",
                    span=(spans or legal_spans or [None])[0],
                    details=(detail,),
                    notes=self.notes(spans[1:], "another illegal_reward")
                    + ((Note("precondition", legal_spans[0]),) if spans and legal_spans else ()),
                    hint='say what an illegal action yields, once, e.g. `illegal_reward("-100").` '
                    "(an illegal action leaves the state unchanged)",
                )
            )
        else:
            exact = self.number(found[0], found[0].args[0], "reward", probability=False)
            value = None if exact is None else float(exact)
        self._illegal_cache = value
        return value

    # -------------------------------------------------------------- initial
    def _initial(self, provenance: dict[tuple[str, int, int], tuple[SourceSpan, ...]]) -> np.ndarray | None:
        modes = [x for x in self.atoms("initial", 1) if x.mask is not False]
        per_factor = [x for x in self.atoms("initial", 3) if x.mask is not False]
        per_special = [x for x in self.atoms("initial", 2) if x.mask is not False]
        spans = [s for x in modes + per_factor + per_special for s in self.p.spans_of(x.atom)]
        if spans:
            provenance[("initial", -1, -1)] = tuple(spans)
        for x in modes + per_factor + per_special:
            if x.mask is not True:
                self.problems.add(
                    KBContractError("the initial belief depends on the state", span=self.span(x.atom))
                )
                return None
        mode = "uniform"
        for x in modes:
            name = str(x.args[0])
            if name not in ("uniform", "plog"):
                self.problems.add(
                    KBContractError(
                        f"unknown initial belief `{name}`",
                        span=self.span(x.atom),
                        hint=did_you_mean(name, ["uniform", "plog"]) or "use `uniform` or `plog`",
                    )
                )
                return None
            if name == "plog":
                mode = "plog"
        by_mode = {str(x.args[0]): x for x in modes}
        if "plog" in by_mode and "uniform" in by_mode:
            # (P-log won, silently: neither takes precedence)
            self.problems.add(
                KBContractError(
                    "`initial(uniform)` and `initial(plog)` both hold: the initial belief "
                    "comes from one of them",
                    span=self.span(by_mode["uniform"].atom),
                    notes=self.notes(self.p.spans_of(by_mode["plog"].atom), "`initial(plog)` here"),
                    hint="drop one: `initial(plog).` gives the hidden factors that P-log "
                    "names their P-log marginal, the others stay uniform",
                )
            )
            return None
        if mode != "plog" and self.prior_evidence:  # (it was ignored: a uniform belief)
            self.problems.add(
                EngineError(
                    "prior evidence applies to a KB whose initial belief comes from P-log, "
                    f"but {self.name or 'the knowledge base'} has no `initial(plog).`",
                    hint="drop the evidence, or say `initial(plog).` in the KB's model",
                )
            )
            return None
        marginals: dict[Sym, np.ndarray] = {}
        if mode == "plog":
            got = self._plog_marginals(modes)
            if got is None:
                return None
            marginals.update(got)
        by_factor: dict[Sym, list[tuple[_Atom, int, float]]] = {}
        for x in per_factor:
            f, v, pterm = x.args
            if f in marginals:
                # (the explicit marginal won, and --evidence with it, silently)
                plog_spans = [sp_ for m in modes if str(m.args[0]) == "plog"
                              for sp_ in self.p.spans_of(m.atom)]
                self.problems.add(
                    KBContractError(
                        f"`initial({f}, {v}, {pterm})` and `initial(plog)` both give the "
                        f"initial marginal of `{f}`",
                        span=self.span(x.atom),
                        notes=self.notes(plog_spans, "`initial(plog)` here"),
                        details=(f"`{f}` is a P-log attribute"
                                 + (" fixed by the evidence" if str(f) in self.prior_evidence
                                    else ""),),
                        hint=f"drop the `initial({f}, ...)` rules to use the P-log prior of "
                        f"`{f}`, or rename the P-log attribute to keep the explicit marginal",
                    )
                )
                return None
            got = self._value_probability(x, f, v, pterm)
            if got is None:
                return None
            by_factor.setdefault(f, []).append((x, *got))
        for f, entries in by_factor.items():
            width = len(self.value_syms[f])
            exact: list[Fraction | None] = [None] * width
            first: list[_Atom | None] = [None] * width  # (the rule that set it, for the note)
            for x, c, p in entries:
                if exact[c] is not None and exact[c] != p:
                    other = first[c]
                    spans = [*self.p.spans_of(x.atom)]
                    if other is not None:
                        spans += [s for s in self.p.spans_of(other.atom) if s not in spans]
                    self.model_error(
                        f"two rules give different initial probabilities to `{f}={self.value_syms[f][c]}`",
                        spans,
                        fallback=self.span(x.atom),
                        note="conflicting rule",
                    )
                    return None
                exact[c] = p
                first[c] = first[c] or x
            total = sum((q for q in exact if q is not None), Fraction(0))
            n_free = sum(q is None for q in exact)
            if total > 1 or (n_free == 0 and total != 1):
                sp_ = [s for x, _, _ in entries for s in self.p.spans_of(x.atom)]
                self.model_error(
                    "initial probabilities do not sum to 1",
                    sp_,
                    note="rule contributing to this distribution",
                    details=(f"factor `{f}`: sum = {float(total):.12g}",),
                )
                return None
            share = (1 - total) / n_free if n_free else Fraction(0)
            marginals[f] = np.array([float(share if q is None else q) for q in exact])
        special_mass = np.zeros(len(self.space.specials))
        for x in per_special:
            s, pterm = x.args
            if str(s) not in self.space.specials:
                self.problems.add(
                    UnknownName(
                        f"unknown special state `{s}`",
                        span=self.span(x.atom),
                        hint=did_you_mean(str(s), self.space.specials),
                    )
                )
                return None
            p = self.number(x, pterm, "probability", probability=True)
            if p is None:
                return None
            special_mass[self.space.specials.index(str(s))] = float(p)
        b = np.ones(self.n_assign)
        for j, f in enumerate(self.factor_syms):
            marg = marginals.get(f)
            if marg is None:
                marg = np.full(len(self.value_syms[f]), 1.0 / len(self.value_syms[f]))
            b = b * marg[self.table[:, j]]
        total = b.sum()
        rest = 1.0 - special_mass.sum()
        if rest < -ATOL or (self.n_assign == 0 and abs(rest) > ATOL):
            self.model_error(
                "initial probabilities of the special states exceed 1" if rest < -ATOL else
                "initial probabilities of the special states sum to "
                f"{float(special_mass.sum()):.12g}, not 1 (the model has no other state)",
                fallback=self.span(per_special[0].atom) if per_special else None,
                hint=None if rest < -ATOL else "give the special states' initial "
                "probabilities with `initial(S, P).`, summing to 1",
            )
            return None
        if self.n_assign:
            if total <= 0:
                self.model_error(
                    "the initial belief gives probability 0 to every valid state",
                    spans,
                )
                return None
            b = b / total * max(rest, 0.0)
        return np.concatenate([b, special_mass])

    def _plog_marginals(self, modes: Sequence[_Atom]) -> dict[Sym, np.ndarray] | None:
        span = self.span(modes[0].atom) if modes else None
        if not self.plog_files:
            self.problems.add(
                KBContractError(
                    "`initial(plog)` needs P-log knowledge, but the knowledge base has no .plog file",
                    span=span,
                )
            )
            return None
        from engine.plog import load_plog

        compiled = load_plog(list(self.plog_files)).compile()
        attributes = set(compiled.attributes)
        out: dict[Sym, np.ndarray] = {}
        hidden = [f for f in self.factor_syms if str(f) not in self.observable]
        # an observable factor the evidence names is fixed to that value too (it
        # stayed uniform, so the belief gave mass to values the evidence rules out)
        fixed = [f for f in self.factor_syms
                 if str(f) in self.observable and str(f) in self.prior_evidence]
        for f in self.factor_syms:
            if f not in hidden and f not in fixed:
                continue
            if str(f) not in attributes:
                continue
            dist = compiled.marginal(str(f), evidence=self.prior_evidence or None)
            mass = sum(dist.values())
            if mass <= ATOL:
                # (no world left where it has a value: nothing to renormalise
                # over, and every state would get probability 0)
                self.model_error(
                    f"`initial(plog)`: the P-log attribute `{f}` has a value in no "
                    "possible world"
                    + (" given the evidence" if self.prior_evidence else "")
                    + ", so the initial belief gives probability 0 to every valid state",
                    fallback=span,
                    hint=(("its `random` rule holds in no world left"
                           if str(f) in compiled.program.random_rules
                           else "no rule gives it a value in any world left")
                          + f": give evidence under which `{f}` has a value")
                    if self.prior_evidence else None,
                )
                return None
            if mass < 1 - ATOL:
                import warnings

                from engine.errors import EngineWarning

                warnings.warn(
                    (f"{span}: " if span is not None else "")
                    + f"warning: `initial(plog)`: the P-log attribute `{f}` has no "
                    f"value with probability {1 - mass:.6g}"
                    + (" (given the evidence)" if self.prior_evidence else "")
                    + f"; the initial marginal of `{f}` is renormalised over the worlds "
                    "where it has one",
                    EngineWarning, stacklevel=2,
                )
            marg = np.zeros(len(self.value_syms[f]))
            names = [str(v) for v in self.value_syms[f]]
            for value, p in dist.items():
                if str(value) not in names:
                    self.problems.add(
                        UnknownName(
                            f"the P-log attribute `{f}` has the value `{value}`, "
                            f"which is not a value of the factor `{f}`",
                            span=span,
                            hint=did_you_mean(str(value), names),
                        )
                    )
                    return None
                marg[names.index(str(value))] = p
            out[f] = marg
        if not any(f in out for f in hidden):
            self.problems.add(
                KBContractError(
                    "`initial(plog)`: no P-log attribute is named like a hidden factor",
                    span=span,
                    details=(f"factors: {', '.join(str(f) for f in hidden)}",
                             f"P-log attributes: {', '.join(sorted(attributes))}"),
                )
            )
            return None
        return out


#: How many transitions into excluded states an error lists (the rest are counted).
_SHOWN_TRANSITIONS = 12


def _csr(rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, shape: tuple[int, int]) -> sp.csr_array:
    """A canonical CSR matrix from entries (no duplicates), built without COO."""
    if rows.size > 1 and not (np.all(rows[1:] >= rows[:-1])):
        order = np.lexsort((cols, rows))
        rows, cols, vals = rows[order], cols[order], vals[order]
    else:
        # rows sorted; columns must be sorted within each row
        same = rows[1:] == rows[:-1]
        if same.any() and np.any(cols[1:][same] < cols[:-1][same]):
            order = np.lexsort((cols, rows))
            rows, cols, vals = rows[order], cols[order], vals[order]
    indptr = np.zeros(shape[0] + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=shape[0]), out=indptr[1:])
    m = sp.csr_array((vals, cols.astype(np.int64), indptr), shape=shape)
    m.has_canonical_format = True
    return m


def _or(a: Mask, b: Mask) -> Mask:
    if a is True or b is True:
        return True
    if a is False:
        return b
    if b is False:
        return a
    return a | b


def build_model(
    program: GroundProgram,
    problems: Problems,
    *,
    plog_files: Sequence[Any] = (),
    prior_evidence: Mapping[str, str] | None = None,
    name: str = "pomdp",
) -> POMDP | None:
    """The validated POMDP of a ground program, or None after collected errors."""
    return _Builder(
        program, problems, plog_files=plog_files, prior_evidence=prior_evidence, name=name
    ).build()
