"""POMDP validation: every consistency obligation fails with a message that names what is wrong."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from engine.errors import ModelError, UnknownName
from engine.model import POMDP, explicit_pomdp
from engine.spaces import Factor, Space

STATES = ["left", "right"]
ACTIONS = ["listen", "open"]
OBS = ["hear-left", "hear-right"]


def _arrays():
    T = np.array([np.eye(2), np.full((2, 2), 0.5)])
    Z = np.array([[[0.85, 0.15], [0.15, 0.85]], np.full((2, 2), 0.5)])
    R = np.array([[-1.0, -1.0], [10.0, -100.0]])
    return T, Z, R


def _build(T=None, Z=None, R=None, **kw) -> POMDP:
    t, z, r = _arrays()
    return explicit_pomdp(
        states=kw.pop("states", STATES), actions=ACTIONS, observations=OBS,
        transition=t if T is None else T, observation=z if Z is None else Z,
        reward=r if R is None else R, discount=kw.pop("discount", 0.95), **kw,
    )


def test_valid_model_and_sizes() -> None:
    m = _build()
    assert (m.n_states, m.n_actions, m.n_observations) == (2, 3 - 1, 2)
    assert m.sizes()["nnz_T"] == 6
    np.testing.assert_array_equal(m.initial, [0.5, 0.5])  # default: uniform
    assert m.digest() == _build().digest()
    assert m.digest() != _build(discount=0.9).digest()


def test_non_stochastic_row_names_action_and_state() -> None:
    T, _, _ = _arrays()
    T[1, 1] = [0.5, 0.4]
    with pytest.raises(ModelError) as err:
        _build(T=T)
    text = str(err.value)
    assert "transition probabilities do not sum to 1" in text
    assert "action `open`, state `right`: sum = 0.9" in text


def test_observation_row_names_next_state() -> None:
    _, Z, _ = _arrays()
    Z[0, 0] = [0.85, 0.25]
    with pytest.raises(ModelError, match=r"action `listen`, next state `left`: sum = 1.1"):
        _build(Z=Z)


def test_negative_entries() -> None:
    T, _, _ = _arrays()
    T[1, 0] = [1.5, -0.5]
    with pytest.raises(ModelError, match=r"transition probabilities are negative[\s\S]*action `open`, state `left`"):
        _build(T=T)


def test_wrong_shapes() -> None:
    T, Z, R = _arrays()
    with pytest.raises(ModelError, match=r"reward must have shape \(A, S\) = \(2, 2\), actual \(2, 3\)"):
        _build(R=np.zeros((2, 3)))
    with pytest.raises(ModelError, match=r"transition matrix of action `listen` must have shape \(2, 2\)"):
        POMDP(states=Space.flat("s", STATES), actions=Space.flat("a", ACTIONS),
              observations=Space.flat("o", OBS), T=(np.eye(3), np.eye(2)), Z=tuple(Z), R=R,
              discount=0.95, initial=[0.5, 0.5], terminal=[False, False])
    with pytest.raises(ModelError, match="one transition and one observation matrix per action"):
        POMDP(states=Space.flat("s", STATES), actions=Space.flat("a", ACTIONS),
              observations=Space.flat("o", OBS), T=(np.eye(2),), Z=tuple(Z), R=R,
              discount=0.95, initial=[0.5, 0.5], terminal=[False, False])
    with pytest.raises(ModelError, match=r"discount must lie in \(0, 1\]"):
        _build(discount=1.5)
    with pytest.raises(ModelError, match="initial belief is not a probability distribution"):
        _build(initial=[0.7, 0.7])


def test_terminal_must_be_absorbing_with_zero_reward() -> None:
    T, _, R = _arrays()
    R[:, 1] = 0.0
    with pytest.raises(ModelError, match=r"terminal state `right` is not absorbing[\s\S]*action `open`"):
        _build(R=R, terminal=["right"])
    T[1] = np.eye(2)
    with pytest.raises(ModelError, match=r"terminal state `left` has a nonzero reward"):
        _build(T=T, terminal=["left"])
    m = _build(T=T, R=R, terminal=["right"])
    assert m.terminal.tolist() == [False, True]


def _momdp(z_reveals: bool) -> POMDP:
    states = Space.product([Factor("arm", ("up", "down")), Factor("color", ("red", "blue"))])
    obs = Space.product([Factor("arm", ("up", "down")), Factor("seen", ("red", "blue"))])
    S, O = len(states), len(obs)
    Z = np.zeros((1, S, O))
    for s in range(S):
        arm, color = states.table[s]
        Z[0, s, arm * 2 + color] = 0.8
        Z[0, s, arm * 2 + (1 - color)] = 0.2
    if not z_reveals:  # state (up, red) can emit (down, red)
        Z[0, 0] = [0.5, 0.0, 0.5, 0.0]
    return explicit_pomdp(states=states, actions=["look"], observations=obs,
                          transition=np.eye(S)[None], observation=Z, reward=np.zeros((1, S)),
                          discount=0.9, observable=["arm"])


def test_observable_factor_must_be_revealed() -> None:
    assert _momdp(True).is_momdp
    np.testing.assert_array_equal(_momdp(True).observable_index(), [0, 0, 1, 1])
    with pytest.raises(ModelError, match="an observable factor is not revealed by the observation"):
        _momdp(False)
    with pytest.raises(UnknownName, match="unknown factor `colour`"):
        _build(states=Space.product([Factor("color", ("red", "blue"))]), observable=["colour"])


def test_sparse_and_dense_storage() -> None:
    S = 200
    T = np.zeros((1, S, S))
    T[0, np.arange(S), (np.arange(S) + 1) % S] = 1.0
    m = explicit_pomdp(states=[f"s{i}" for i in range(S)], actions=["go"], observations=["o"],
                       transition=T, observation=np.ones((1, S, 1)), reward=np.zeros((1, S)),
                       discount=0.9)
    assert sp.issparse(m.T[0])  # density 1/200 < 10 %
    assert not sp.issparse(m.Z[0])
    np.testing.assert_array_equal(m.dense_T(), T)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_probabilities_are_rejected(bad: float) -> None:
    # nan passes every comparison-based check (negative? sum off by more than
    # atol?) since each comparison with it is false; it must be caught by name
    T, Z, _ = _arrays()
    T[0, 1] = [bad, 1.0]
    with pytest.raises(ModelError, match=r"transition probabilities include a non-finite entry"):
        _build(T=T)
    S = 200  # stored sparse (density below 10 %), the other branch of the check
    Ts = np.zeros((1, S, S))
    Ts[0, np.arange(S), (np.arange(S) + 1) % S] = 1.0
    Ts[0, 7, 8] = bad
    with pytest.raises(ModelError, match=r"transition probabilities include a non-finite entry") as err:
        explicit_pomdp(states=[f"s{i}" for i in range(S)], actions=["go"], observations=["o"],
                       transition=Ts, observation=np.ones((1, S, 1)), reward=np.zeros((1, S)),
                       discount=0.9)
    assert "action `go`, state `s7`" in str(err.value)
    T, Z, _ = _arrays()
    Z[0, 0] = [0.85, bad]
    with pytest.raises(ModelError, match=r"observation probabilities include a non-finite entry") as err:
        _build(Z=Z)
    assert "action `listen`, next state `left`" in str(err.value)
    with pytest.raises(ModelError, match=r"initial belief has a non-finite entry"):
        _build(initial=[bad, 1.0])


def test_digest_is_of_the_values_not_their_storage() -> None:
    # a `values: cost` file negates a zero cost to -0.0; saved and reloaded it
    # reads `0` and its policies must still load (QA report: the digest hashed
    # the sign bit); a stored zero of a sparse matrix is no transition either
    m = _build()
    R = np.array(m.R, dtype=float)
    R[0, 0] = 0.0
    R_neg = R.copy()
    R_neg[0, 0] = -0.0
    zero, negzero = m.replace(R=R), m.replace(R=R_neg)
    assert np.signbit(negzero.R[0, 0]) and not np.signbit(zero.R[0, 0])
    assert zero.digest() == negzero.digest()
    T = [sp.csr_array(np.asarray(t.toarray() if sp.issparse(t) else t)) for t in m.T]
    stored = sp.csr_array((np.array([1.0, 0.0, 1.0]), np.array([0, 1, 1]), np.array([0, 2, 3])),
                          shape=(2, 2))
    assert stored.nnz == 3 and np.array_equal(stored.toarray(), np.eye(2))
    assert m.replace(T=(stored, T[1])).digest() == m.replace(T=(sp.csr_array(np.eye(2)), T[1])).digest()
    assert zero.digest() != m.replace(R=R + 1.0).digest()  # (and values still count)
