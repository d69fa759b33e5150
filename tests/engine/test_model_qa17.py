"""MOMDP observable_index (engine/model.py) with two observable factors and a special state.

QA s17 finding 4: every MOMDP fixture had one observable factor and no special
state, so an index built from the first observable factor only, or a ``term`` that
shares the last block, went unnoticed.  The expected index is read off the labels:
two states share an index exactly when their (door, room) values are equal, and
``term`` has an index of its own.
"""

from __future__ import annotations

import numpy as np
import pytest

from engine.errors import ModelError
from engine.model import explicit_pomdp
from engine.spaces import Factor, Space

S = Space.product([Factor("door", ("open", "shut")), Factor("room", ("a", "b")),
                   Factor("hidden", ("h0", "h1"))], specials=("term",))


def _model(reveal_room: bool):
    """One action that stays put; the observation names the door and (if asked) the room."""
    n = len(S)
    if reveal_room:
        obs = [f"{d}/{r}" for d in ("open", "shut") for r in ("a", "b")] + ["end"]
    else:
        obs = ["open/?", "shut/?", "end"]

    def seen(sp: int) -> str:
        if S.is_special(sp):
            return "end"
        x = S.assignment(sp)
        return f"{x['door']}/{x['room'] if reveal_room else '?'}"

    Z = np.zeros((1, n, len(obs)))
    for sp in range(n):
        Z[0, sp, obs.index(seen(sp))] = 1.0
    return explicit_pomdp(states=S, actions=["stay"], observations=obs, transition=np.eye(n)[None],
                          observation=Z, reward=np.zeros((1, n)), discount=0.9,
                          terminal=["term"], observable=("door", "room"))


def test_observable_index_of_two_factors_and_a_special_state() -> None:
    xi = _model(True).observable_index()
    assert xi is not None and xi.shape == (len(S),)
    key = [("term",) if S.is_special(i) else (S.assignment(i)["door"], S.assignment(i)["room"])
           for i in range(len(S))]
    # by hand: 2 doors x 2 rooms = 4 blocks of two states (h0, h1), plus term alone
    assert len(set(key)) == 5 and len(set(xi.tolist())) == 5
    for i in range(len(S)):
        for j in range(len(S)):
            assert (xi[i] == xi[j]) == (key[i] == key[j]), (S.label(i), S.label(j))


def test_an_observation_that_hides_the_second_observable_factor_is_refused() -> None:
    with pytest.raises(ModelError, match="an observable factor is not revealed"):
        _model(False)
