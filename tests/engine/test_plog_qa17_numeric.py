"""QA s17 findings 1 and 2: circuit evaluation without float underflow, and
negative observations of partial attributes at linear cost.

Reference values are derived by hand (Bayes' rule with exact fractions,
written out in each test), not by kbsdm.
"""

from __future__ import annotations

import dataclasses
import time
from fractions import Fraction

import numpy as np
import pytest

from engine.errors import ImpossibleObservation
from engine.plog import load_plog, parse_plog, parse_query

REPO_KB = "kb/intention"


def _ask(prog, text: str) -> float:
    return prog.probability(parse_query(text))


def _independent(n: int, p: str) -> str:
    return f"""
s = {{a, b}}.
n = {{1..{n}}}.
x : n -> s.
[x] random(x(N)).
[x] pr(x(N) = a) = {p}.
z : s.
[z] random(z).
[z] pr(z = a) = 1.
"""


def test_tiny_probabilities_do_not_underflow() -> None:
    # 40 independent attributes, P(x(i)=a) = 1e-11: the 30 observations weigh
    # 1e-330, below float64; independence gives P(x(1)=a | ...) = P(x(1)=a).
    prog = parse_plog(_independent(40, "1/100000000000")).compile()
    given = ", ".join(f"x({i})=a" for i in range(2, 31))
    got = _ask(prog, f"P(x(1)=a | {given})")
    assert got == pytest.approx(1e-11, rel=1e-12)


def test_hundreds_of_observations_keep_their_value() -> None:
    # 400 attributes of 1/10; 330 observations weigh 1e-330 (the QA case that
    # gave "evidence has probability zero"), 322 gave 0.0990099.
    prog = parse_plog(_independent(400, "1/10")).compile()
    for n in (300, 322, 330, 399):
        given = ", ".join(f"x({i})=a" for i in range(2, n + 1))
        assert _ask(prog, f"P(x(1)=a | {given})") == pytest.approx(0.1, rel=1e-12)


def test_a_real_zero_is_still_found_below_the_float_range() -> None:
    # pr(z = a) = 1, so z=b has probability 0 exactly, whatever else is observed
    prog = parse_plog(_independent(400, "1/10")).compile()
    given = ", ".join(f"x({i})=a" for i in range(2, 340))
    with pytest.raises(ImpossibleObservation, match="probability zero"):
        _ask(prog, f"P(x(1)=a | {given}, z=b)")
    assert _ask(prog, f"P(z=a | {given})") == 1.0


def test_posterior_of_a_hidden_cause_after_350_observations() -> None:
    # h uniform; each o(i) = a with 1/10 if h = y, 99/1000 if h = n.
    # Bayes: P(h=y | o(1..n)=a) = 1 / (1 + (99/100)**n); the evidence weighs
    # about 1e-350.
    n = 350
    prog = parse_plog(f"""
yn = {{y, n}}.
s = {{a, b}}.
k = {{1..{n}}}.
h : yn.
o : k -> s.
[h] random(h).
[o] random(o(K)).
[o] pr(o(K) = a | h = y) = 1/10.
[o] pr(o(K) = a | h = n) = 99/1000.
""").compile()
    want = 1 / (1 + Fraction(99, 100) ** n)
    given = ", ".join(f"o({i})=a" for i in range(1, n + 1))
    got = _ask(prog, f"P(h=y | {given})")
    assert got == pytest.approx(float(want), rel=1e-12)
    dist = prog.marginal("h", {f"o({i})": "a" for i in range(1, n + 1)})
    assert dist["y"] == pytest.approx(float(want), rel=1e-12)
    assert dist["n"] == pytest.approx(float(1 - want), rel=1e-12)
    batch = prog.probability_batch(
        {"h": "y"}, [{f"o({i})": "a" for i in range(1, m + 1)} for m in (1, 100, n)]
    )
    for m, b in zip((1, 100, n), batch, strict=True):
        assert b == pytest.approx(float(1 / (1 + Fraction(99, 100) ** m)), rel=1e-12)


def test_scaled_and_plain_evaluation_agree_bit_for_bit_on_the_shipped_prior() -> None:
    # On a circuit that cannot underflow, plain float64 is used; the scaled
    # evaluation must give the very same numbers there (same products and sums).
    prog = load_plog([f"{REPO_KB}/context.plog", f"{REPO_KB}/classifier.plog"]).compile()
    circuit = prog.circuit()
    assert circuit.plain_safe
    n_in = len(circuit.base)
    w = circuit.input_weights(n_in + 1)
    for i in range(n_in):  # column i: input literal row i set to 0
        w[i, i] = 0.0
    pm, pe = circuit.evaluate_scaled(w, plain=True)
    sm, se = circuit.evaluate_scaled(w, plain=False)
    assert np.array_equal(pm, sm) and np.array_equal(pe, se)
    forced = dataclasses.replace(circuit, plain_safe=False)
    assert np.array_equal(forced.evaluate(w), circuit.evaluate(w))


# ------------------------------------------------------------------ finding 2

NEG = """
yesno = {yes, no}.
v = {0..9}.
i = {1..12}.
on : yesno.
x : i -> v.
w : i -> v.
[o] random(on).
[o] pr(on = yes) = 1/3.
[x] random(x(I)) :- on = yes.
x(I) = 1 :- on = no.
[w] random(w(I)) :- on = yes.
"""


def test_negative_observations_of_partial_attributes_are_linear() -> None:
    # x(i) is uniform on 0..9 when on=yes and 1 when on=no; x(i)!=0 holds
    # with 9/10 and with 1.  Bayes: P(on=yes | x(1..k)!=0)
    #   = (1/3)(9/10)^k / ((1/3)(9/10)^k + 2/3).
    # (QA: 7 such conditions allocated 11.7 GiB; 12 took no measurable time here.)
    prog = parse_plog(NEG).compile()
    for k in (1, 7, 12):
        given = ", ".join(f"x({j})!=0" for j in range(1, k + 1))
        yes = Fraction(1, 3) * Fraction(9, 10) ** k
        want = yes / (yes + Fraction(2, 3))
        start = time.perf_counter()
        got = _ask(prog, f"P(on=yes | {given})")
        assert time.perf_counter() - start < 5.0
        assert got == pytest.approx(float(want), rel=1e-12)


def test_negative_observation_needs_a_value() -> None:
    # w(i) has no value when on=no, so w(1)!=0 (P-log: w(1) has a value, not 0)
    # rules on=no out: P(on=yes | ...) = 1; with x(1)=1 as well it stays 1.
    prog = parse_plog(NEG).compile()
    given = ", ".join(f"w({j})!=0" for j in range(1, 13))
    assert _ask(prog, f"P(on=yes | {given})") == 1.0
    assert _ask(prog, f"P(on=yes | x(1)=1, {given})") == 1.0
    # on=no and w(1)!=0 cannot hold together
    with pytest.raises(ImpossibleObservation, match=r"w\(1\)!=0"):
        _ask(prog, "P(x(1)=1 | on=no, w(1)!=0)")
    # x(1)!=0 given on=no: x(1)=1, certain
    assert _ask(prog, "P(x(1)=1 | on=no, x(1)!=0)") == 1.0
    # and given on=yes: x(1) uniform on 1..9
    assert _ask(prog, "P(x(1)=5 | on=yes, x(1)!=0)") == pytest.approx(1 / 9, rel=1e-12)
