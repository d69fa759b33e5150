"""SARSOP at discount 0.999 on an episodic model with an action that teaches nothing.

The dialog models (``kb/dialog``) have discount 0.999, actions whose answer
carries no information (confirming the only possible task) and a terminal
state.  Such an action maps a belief to itself, so the belief graph has
self-loops; a trial that follows the upper bound around such a loop without
lowering it (the old behaviour) descended ~1/(1 - discount) steps per trial.
The model here has the same features at Tiger size.
"""

from __future__ import annotations

import numpy as np

from engine.model import POMDP, explicit_pomdp
from planners.solvers import SARSOP
from planners.solvers.base import Kernel, ProgressClock
from planners.solvers.sarsop import _Run

ACC, LISTEN, RIGHT, WRONG, DISCOUNT = 0.75, -1.0, 40.0, -40.0, 0.999


def episodic_tiger() -> POMDP:
    """Tiger that ends after an open; ``wait`` costs like ``listen`` and observes noise."""

    def transition(s: str, a: str, sp: str) -> float:
        if s == "done" or a.startswith("open"):
            return float(sp == "done")
        return float(s == sp)

    def observation(a: str, sp: str, o: str) -> float:
        if a == "listen" and sp != "done":
            return ACC if o == "hear-" + sp else 1.0 - ACC
        return 0.5

    def reward(s: str, a: str) -> float:
        if s == "done":
            return 0.0
        if a.startswith("open"):
            return RIGHT if a == "open-" + s else WRONG
        return LISTEN

    return explicit_pomdp(
        states=["left", "right", "done"], actions=["listen", "wait", "open-left", "open-right"],
        observations=["hear-left", "hear-right"], transition=transition,
        observation=observation, reward=reward, discount=DISCOUNT,
        initial={"left": 0.5, "right": 0.5}, terminal=["done"], name="episodic-tiger",
    )


def exact_value(n: int = 60) -> float:
    """V*(b0) by value iteration over the reachable beliefs, indexed by counts.

    After ``h_l`` hear-left and ``h_r`` hear-right answers the belief is
    ``b(left) = 1 / (1 + r^-d)`` with ``d = h_l - h_r`` and ``r = ACC / (1 - ACC)``
    (Bayes); ``wait`` leaves ``d`` unchanged at a cost, so it is never better
    than stopping there.  The belief MDP is a walk on ``d``; at ``|d| = n``
    opening is optimal by a wide margin (b within 1e-28 of certain).
    Independent of the solvers: no alpha vectors, no sampling.
    """
    r = ACC / (1.0 - ACC)
    d = np.arange(-n, n + 1, dtype=float)
    p_left = 1.0 / (1.0 + r ** (-d))
    stop = np.maximum(p_left * RIGHT + (1 - p_left) * WRONG, (1 - p_left) * RIGHT + p_left * WRONG)
    p_hear_left = p_left * ACC + (1 - p_left) * (1 - ACC)
    v = stop.copy()
    for _ in range(1_000_000):
        up = np.append(v[1:], v[-1])
        down = np.insert(v[:-1], 0, v[0])
        new = np.maximum(stop, LISTEN + DISCOUNT * (p_hear_left * up + (1 - p_hear_left) * down))
        if np.abs(new - v).max() < 1e-13:
            break
        v = new
    return float(v[n])


def test_closes_to_the_exact_value_at_discount_0999() -> None:
    v_star = exact_value()
    assert 30.0 < v_star < 40.0  # listening pays: opening at once is worth 0
    r = SARSOP(timeout=60, gap=1e-3).solve(episodic_tiger())
    assert r.converged
    assert r.lower <= v_star + 1e-9 and r.upper >= v_star - 1e-9
    assert r.upper - r.lower <= 1e-3


def test_a_trial_backs_up_each_belief_once() -> None:
    # the self-loop of `wait` must not be descended again and again (before the
    # fix: 140, 212 and 446 backups in the first three trials)
    k = Kernel(episodic_tiger())
    run = _Run(k, SARSOP(gap=1e-3), ProgressClock(None, None))
    run.backup(run.root)
    for _ in range(5):
        seen: list[int] = []
        backup = run.backup
        run.backup = lambda n, backup=backup: (seen.append(n), backup(n))[1]  # type: ignore[method-assign]
        lo, up = run.root_bounds()
        run.trial(max(1e-3, 0.5 * (up - lo)))
        run.backup = backup  # type: ignore[method-assign]
        assert 0 < len(seen) == len(set(seen)) <= 40
