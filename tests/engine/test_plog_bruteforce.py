"""An independent brute-force P-log enumerator (exact fractions) and the checks that
the library's answers on the shipped intention KB equal it.

The enumerator shares only the parser with the library.  It follows the P-log
definitions directly: a possible world guesses, for every random attribute, a
value or "no value"; the rules and the guessed values give the world's atoms
(the well-founded model, computed by the alternating fixpoint: for these
stratified programs it is the unique answer set); a guess is kept only if each
random attribute has a value exactly when its random rule's body holds; worlds
that violate a constraint, an observation or the uniqueness of an attribute's
value are dropped; the measure of a world is the product, over the random
attributes that have a value, of P(W, a = W(a)): the pr-atom whose body holds
in W, or else the unassigned mass shared equally by the values without one
(Baral, Gelfond & Rushton 2009, the principle of indifference).  ``a != v``
(in bodies and observations) holds when ``a`` has a value other than ``v``
(the paper's strong negation ``¬a(v)``).  ``do(a=v)`` cuts every rule that
gives ``a`` a value and fixes ``a = v``.
"""

from __future__ import annotations

import itertools
from fractions import Fraction
from pathlib import Path

import pytest

from engine.errors import ImpossibleObservation
from engine.plog import load_plog, parse_plog, parse_query
from engine.plog.syntax import AttrAtom, PredAtom

ROOT = Path(__file__).resolve().parents[2]
KB = [ROOT / "kb/intention/context.plog", ROOT / "kb/intention/classifier.plog"]


def _atom_key(a):
    return ("attr", a.attr, a.value) if isinstance(a, AttrAtom) else ("pred", a.name, a.args)


def _true(a, atoms):
    """Truth of an atom (``a != v``: some other value of ``a``) in a set of atoms."""
    if isinstance(a, AttrAtom) and a.negated:
        return any(k[0] == "attr" and k[1] == a.attr and k[2] != a.value for k in atoms)
    return _atom_key(a) in atoms


def _least_model(rules, facts, assumed):
    """The least model of the reduct: `not L` holds when L is not in ``assumed``."""
    atoms = set(facts)
    changed = True
    while changed:
        changed = False
        for r in rules:
            if r.head is None or _atom_key(r.head) in atoms:
                continue
            if all(
                (not _true(b.atom, assumed)) if b.naf else _true(b.atom, atoms) for b in r.body
            ):
                atoms.add(_atom_key(r.head))
                changed = True
    return atoms


def _model(rules, facts):
    """The well-founded model (alternating fixpoint); it must be total."""
    true: set = set()
    while True:
        possible = _least_model(rules, facts, true)
        new_true = _least_model(rules, facts, possible)
        if new_true == true:
            break
        true = new_true
    assert possible == true, "the enumerator handles programs with a total well-founded model"
    return true


def _values(atoms):
    """attr -> its value, or None when some attribute has two values."""
    out = {}
    for k in atoms:
        if k[0] == "attr":
            if out.setdefault(k[1], k[2]) != k[2]:
                return None
    return out


def _holds(lit, attrs, preds):
    a = lit.atom
    if isinstance(a, AttrAtom):
        v = attrs.get(a.attr)
        val = (v is not None and v != a.value) if a.negated else v == a.value
    else:
        val = (a.name, a.args) in preds
    return val != lit.naf


def _satisfies(attrs, attr, value, negated):
    """``attr=value`` / ``attr!=value`` (a value other than ``value``) in a world."""
    v = attrs.get(attr)
    return (v is not None and v != value) if negated else v == value


def worlds(program, do=None):
    """Yield (attrs, preds, weight) for every consistent possible world."""
    do = dict(do or {})
    for c in program.conditions:
        if c.kind == "do":
            do.setdefault(c.atom.attr, c.atom.value)
    random_attrs = [a for a in program.random_rules if a not in do]
    domains = [
        (*program.sorts[program.attributes[a]], *((None,) if program.random_rules[a].body else ()))
        for a in random_attrs
    ]
    rules = [
        r
        for r in program.rules
        if not (isinstance(r.head, AttrAtom) and r.head.attr in do)
    ]
    for combo in itertools.product(*domains):
        guess = dict(zip(random_attrs, combo))
        facts = {("attr", a, v) for a, v in {**guess, **do}.items() if v is not None}
        atoms = _model(rules, facts)
        attrs = _values(atoms)
        if attrs is None:  # an attribute with two values
            continue
        preds = {(k[1], k[2]) for k in atoms if k[0] == "pred"}
        # a random attribute has a value exactly when its random rule's body holds
        if any(
            (guess[a] is not None)
            != all(_holds(b, attrs, preds) for b in program.random_rules[a].body)
            for a in random_attrs
        ):
            continue
        if any(r.head is None and all(_holds(b, attrs, preds) for b in r.body) for r in rules):
            continue
        if any(
            c.kind == "obs" and not _satisfies(attrs, c.atom.attr, c.atom.value, c.atom.negated)
            for c in program.conditions
        ):
            continue
        weight = Fraction(1)
        for a in random_attrs:
            if guess[a] is None:
                continue
            values = program.sorts[program.attributes[a]]
            assigned = {}
            for p in program.pr_atoms:
                if p.attr == a and all(_holds(b, attrs, preds) for b in p.body):
                    assigned[p.value] = p.prob
            if attrs[a] in assigned:
                weight *= assigned[attrs[a]]
            else:
                rest = [v for v in values if v not in assigned]
                weight *= (1 - sum(assigned.values(), Fraction(0))) / len(rest)
        if weight:
            yield attrs, preds, weight


def exact(program, target, observed=(), do=None, observed_not=()):
    """P(target | observed) under do, as a Fraction (None if P(observed) = 0).

    ``observed_not`` are the ``a != v`` observations: ``a`` has a value other than v."""
    num = den = Fraction(0)
    for attrs, _, w in worlds(program, do):
        if all(attrs.get(a) == v for a, v in observed) and all(
            _satisfies(attrs, a, v, True) for a, v in observed_not
        ):
            den += w
            if all(attrs.get(a) == v for a, v in target):
                num += w
    return None if den == 0 else num / den


def exact_query(program, query):
    return exact(program, query.target, query.observed, dict(query.do), query.observed_not)


# ------------------------------------------------------------------------ tests


@pytest.fixture(scope="module")
def kb():
    program = load_plog(KB)
    return program, program.compile()


def test_anchor_values_of_the_original_program(kb):
    # /work/shared/anchors-kb.md §3.2: brute-force enumeration of LCORPP's
    # reason0.plog (same numbers as kb/intention) gives these two posteriors.
    program, compiled = kb
    q1 = parse_query("P(intention=interested | time=afternoon, location=library, classifier=one)")
    q2 = parse_query("P(intention=interested | time=morning, location=library, classifier=zero)")
    assert compiled.probability(q1) == pytest.approx(0.875397, abs=5e-7)
    assert compiled.probability(q2) == pytest.approx(0.173045, abs=5e-7)
    assert float(exact_query(program, q1)) == pytest.approx(0.875397, abs=5e-7)


def test_every_context_evidence_set_equals_enumeration(kb):
    program, compiled = kb
    observable = ["time", "location", "classifier"]
    sets = []
    for r in range(len(observable) + 1):
        for attrs in itertools.combinations(observable, r):
            for vals in itertools.product(*(program.values(a) for a in attrs)):
                sets.append(dict(zip(attrs, vals)))
    got = compiled.probability_batch({"intention": "interested"}, sets)
    for e, p in zip(sets, got):
        want = exact(program, [("intention", "interested")], list(e.items()))
        assert p == pytest.approx(float(want), abs=1e-9), e


def test_marginals_of_identity_equal_enumeration(kb):
    program, compiled = kb
    e = {"time": "evening", "classifier": "zero"}
    got = compiled.marginal("identity", e)
    for v in program.values("identity"):
        want = exact(program, [("identity", v)], list(e.items()))
        assert got[v] == pytest.approx(float(want), abs=1e-9)
    assert sum(got.values()) == pytest.approx(1.0, abs=1e-12)


def test_do_on_the_shipped_kb_equals_enumeration(kb):
    program, compiled = kb
    q = parse_query("?{intention=interested} | obs(classifier=one), do(identity=visitor).")
    want = exact_query(program, q)
    # hand-derived: with identity fixed to visitor, P(int) = 8/10 and the
    # classifier likelihoods are 76/100 and 29/100: .8*.76 / (.8*.76 + .2*.29)
    assert want == Fraction(8 * 76, 8 * 76 + 2 * 29)
    assert compiled.probability(q) == pytest.approx(float(want), abs=1e-9)
    # do(time=...) cuts time's dependence on identity: the posterior is the prior
    q2 = parse_query("?{intention=interested} | do(time=morning).")
    assert compiled.probability(q2) == pytest.approx(float(Fraction(13, 30)), abs=1e-9)
    assert exact_query(program, q2) == Fraction(13, 30)  # (3+2+8)/30, hand-derived


# ------------------------------------------- `a != v` observations (P-log's reading)

# The QA report's program: x is random only when y = a, so it may have no value.
P10 = """\
s = {a, b}.  x : s.  y : s.  z : s.
[ry] random(y).  [ry] pr(y = a) = 1/4.
[rx] random(x) :- y = a.  [rx] pr(x = a) = 9/10.
z = a :- x != a.
z = b :- not z = a.
"""

# x is random only when y = a; w depends on x, whose value may be missing.
PARTIAL = """\
s = {a, b, c}.  t = {yes, no}.
y : s.  x : s.  u : s.  w : t.
[ry] random(y).  [ry] pr(y = a) = 1/2.
[rx] random(x) :- y = a.  [rx] pr(x = a) = 1/2.
[ru] random(u) :- y = b.
[rw] random(w).  [rw] pr(w = yes | x = b) = 9/10.
"""


def test_negative_observation_needs_a_value_as_in_rule_bodies():
    # Before: obs(x != a) only masked x = a out, so it counted the worlds where x
    # has no value (y = b): P(y=b | x!=a) = (3/4) / (3/4 + 1/4 * 1/10) = 30/31,
    # while the rule `z = a :- x != a` gave P(y=b | z=a) = 0.  Hand-derived with
    # P-log's reading (x != a: x has a value, not a): x has a value only when
    # y = a, so both are 0, and P(z=a) = 1/4 * 1/10 = 1/40.
    program = parse_plog(P10)
    compiled = program.compile()
    for text, want in [
        ("P(y=b | z=a)", Fraction(0)),
        ("P(y=b | x!=a)", Fraction(0)),
        ("?{y=b} | obs(x!=a).", Fraction(0)),
        ("P(y=a | x!=a)", Fraction(1)),
        ("P(z=a)", Fraction(1, 40)),
    ]:
        q = parse_query(text)
        assert exact_query(program, q) == want, text
        assert compiled.probability(q) == pytest.approx(float(want), abs=1e-12), text


def test_negative_observation_with_a_missing_value_equals_enumeration():
    program = parse_plog(PARTIAL)
    compiled = program.compile()
    # Hand-derived: x != a means y = a and x in {b, c}, equally likely (1/4 each);
    # P(w=yes | x=b) = 9/10, otherwise 1/2:  (9/10 + 1/2) / 2 = 7/10.  (The old
    # reading also counted y != a, x without a value: 17/30.)
    # x != a, x != b leaves x = c: 1/2.  Under do(x=b), x always has a value: 9/10.
    cases = [
        ("P(w=yes | x!=a)", Fraction(7, 10)),
        ("P(w=yes | obs(x!=a), y=a)", Fraction(7, 10)),
        ("P(y=a | x!=a)", Fraction(1)),
        ("P(w=yes | x!=a, x!=b)", Fraction(1, 2)),
        ("P(w=yes | x!=a, do(x=b))", Fraction(9, 10)),
        ("P(w=yes | x!=a, do(y=a))", Fraction(7, 10)),
        # y != c: y always has a value, so this is the plain mask: x=b needs y=a
        # (1/2 * 1/4) out of P(y != c) = 3/4
        ("P(x=b | y!=c)", Fraction(1, 6)),
    ]
    for text, want in cases:
        q = parse_query(text)
        assert exact_query(program, q) == want, text
        assert compiled.probability(q) == pytest.approx(float(want), abs=1e-12), text
    # the marginal under the same conditions (what the REPL's `:marginal` asks)
    m = compiled.marginal_given("w", parse_query("P(w=yes | x!=a)"))
    assert m == pytest.approx({"yes": 0.7, "no": 0.3}, abs=1e-12)
    # x has a value only if y = a, u only if y = b: no world has both
    with pytest.raises(ImpossibleObservation) as info:
        compiled.probability(parse_query("P(w=yes | x!=a, u!=a)"))
    assert "`x` has a value, and it is not a" in info.value.render()
    assert exact(program, [("w", "yes")], observed_not=[("x", "a"), ("u", "a")]) is None


def test_program_level_negative_observation_needs_a_value():
    # obs(x != a) as a statement: the same reading, hand-derived as above
    # (before: y = b's worlds, where x has no value, were kept)
    program = parse_plog(PARTIAL + "obs(x != a).\n")
    compiled = program.compile()
    assert compiled.marginal("w")["yes"] == pytest.approx(0.7, abs=1e-12)
    assert compiled.marginal("y")["a"] == pytest.approx(1.0, abs=1e-12)
    assert exact(program, [("w", "yes")]) == Fraction(7, 10)
