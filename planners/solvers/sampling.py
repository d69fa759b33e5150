"""Belief sets for PBVI and Perseus: successors and random walks from ``b0``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from engine.model import FloatArray
from planners.solvers.base import CALL, Kernel

#: ``meter(units)`` gets the work units of each step (see ProgressClock), or None.
Meter = Callable[[float], None] | None

__all__ = ["random_walk_beliefs", "successor"]


def successor(k: Kernel, b: FloatArray, a: int, rng: np.random.Generator,
              meter: Meter = None) -> FloatArray | None:
    """Sample ``o ~ p(o | b, a)`` and return ``tau(b, a, o)`` (None if ``b`` is terminal-only)."""
    if meter is not None:
        meter(CALL * 10 + 2 * k.TT[a].nnz + 4 * k.S * k.O + 2 * k.S)
    pred = np.asarray(k.TT[a] @ b)
    joint = pred[:, None] * k.Z[a]
    p = joint.sum(axis=0)
    total = p.sum()
    if total <= 0:
        return None
    o = int(rng.choice(k.O, p=p / total))
    return joint[:, o] / p[o]


def random_walk_beliefs(k: Kernel, n: int, rng: np.random.Generator, horizon: int = 50,
                        stop: Callable[[], bool] | None = None,
                        meter: Meter = None) -> FloatArray:
    """``n`` distinct beliefs met by uniformly random actions from ``b0`` (Perseus's set).

    A walk restarts from ``b0`` after ``horizon`` steps or when it reaches a
    terminal-only belief.  ``stop()`` true ends the collection early (each
    step costs O(S) on large models; a time limit must leave room to solve).
    ``meter`` is called with the work units of each step.
    """
    out = [k.initial.copy()]
    seen = {np.round(k.initial, 9).tobytes()}
    b = k.initial.copy()
    steps = 0
    tries = stale = 0
    while len(out) < n and tries < 20 * n and stale < 5000:
        if stop is not None and tries % 16 == 0 and stop():
            break
        tries += 1
        stale += 1
        nxt = successor(k, b, int(rng.integers(k.A)), rng, meter)
        if meter is not None:
            meter(CALL * 8 + 3 * k.S)  # rounding, hashing, terminal test
        steps += 1
        if nxt is None or steps >= horizon or (k.model.terminal.any() and nxt[k.model.terminal].sum() > 1 - 1e-12):
            b, steps = k.initial.copy(), 0
            if nxt is None:
                continue
        else:
            b = nxt
        key = np.round(nxt, 9).tobytes()
        if key not in seen:
            seen.add(key)
            out.append(nxt)
            stale = 0
    return np.array(out)
