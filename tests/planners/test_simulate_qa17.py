"""simulate() makes each episode's seed as the episode starts (QA 17 finding 2), and
solve says that the lower bound of qmdp and fib is not the saved policy's (finding 5).

``simulate --episodes 100000000`` spawned every episode's SeedSequence before the
first episode ran (about 430 bytes each: 430 MB for 10**6 episodes) and died with a
MemoryError traceback.  The seeds are now made one at a time, with the same numbers.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from tiger_model import tiger

from engine.errors import EngineError
from engine.model import explicit_pomdp
from planners.policy import AlphaVectorPolicy
from planners.simulate import simulate
from planners.solvers.pomcp import POMCP

# pomdpsol's Tiger vectors (tests/planners/test_policy_files.py, SARSOP_TIGER)
TIGER_ALPHAS = [[-81.5975, 28.4025], [3.01448, 24.6954], [24.6954, 3.01452],
                [28.4025, -81.5975], [19.3711, 19.3711]]
TIGER_ACTIONS = [1, 0, 0, 2, 0]


@pytest.mark.parametrize("seed", [0, 7, [1, 2], 2**70])
def test_children_spawned_one_at_a_time_are_those_spawned_at_once(seed) -> None:
    # numpy: spawn(n) extends the parent's spawn_key by (n_children_spawned + i,)
    # and counts the n children, so n calls of spawn(1) give the same children
    at_once = np.random.SeedSequence(seed).spawn(6)
    parent = np.random.SeedSequence(seed)
    one_by_one = [parent.spawn(1)[0] for _ in range(6)]
    assert parent.n_children_spawned == 6
    for a, b in zip(at_once, one_by_one, strict=True):
        assert a.spawn_key == b.spawn_key and a.entropy == b.entropy
        np.testing.assert_array_equal(a.generate_state(8), b.generate_state(8))


def test_the_returns_are_those_of_before() -> None:
    # Recorded with planners/simulate.py as of commit 864a362 (seeds spawned up
    # front), the same calls; a pin against that code, not an independent value.
    m = tiger()
    pol = AlphaVectorPolicy.for_model(m, TIGER_ALPHAS, TIGER_ACTIONS)
    r = simulate(m, pol, episodes=12, seed=7)
    assert r.returns.tolist() == [
        48.4677089065703, 33.21582406339245, 37.3768008254804, 39.90782908983263,
        44.66826218256349, 32.281536743440974, 26.755465066380008, 45.60521313124196,
        30.183634841019213, -15.695281012156892, 36.13203924597984, 42.820749383511995]
    assert r.lengths.tolist() == [270] * 12
    r = simulate(m, POMCP(m, n_simulations=50), episodes=3, seed=2, steps=8)
    assert r.returns.tolist() == [0.9501188828124985, -69.85057432734375, 21.23554442265625]


def test_a_seed_sequence_given_twice_goes_on_where_it_stopped() -> None:
    # (as with spawn(episodes): the second run takes the parent's next children)
    m = tiger()
    pol = AlphaVectorPolicy.for_model(m, TIGER_ALPHAS, TIGER_ACTIONS)
    ss = np.random.SeedSequence(5)
    first = simulate(m, pol, episodes=3, seed=ss, steps=5)
    second = simulate(m, pol, episodes=3, seed=ss, steps=5)
    assert ss.n_children_spawned == 6
    both = simulate(m, pol, episodes=6, seed=np.random.SeedSequence(5), steps=5)
    assert both.returns.tolist() == first.returns.tolist() + second.returns.tolist()


def _one_state():
    return explicit_pomdp(states=["s"], actions=["a"], observations=["o"],
                          transition=lambda s, a, sp: 1.0, observation=lambda a, sp, o: 1.0,
                          reward=lambda a, s: 2.0, discount=0.95)


def test_memory_does_not_grow_by_a_seed_per_episode() -> None:
    m = _one_state()
    pol = AlphaVectorPolicy.for_model(m, [[40.0]], [0])
    tracemalloc.start()
    try:
        r = simulate(m, pol, episodes=10_000, steps=1, seed=0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert r.mean == 2.0
    # the returns and lengths take 160 kB; the 10,000 seeds made up front took 4 MB
    assert peak < 1_500_000


def test_too_many_episodes_for_memory_is_a_clear_error() -> None:
    m = _one_state()
    pol = AlphaVectorPolicy.for_model(m, [[40.0]], [0])
    with pytest.raises(EngineError, match=r"not enough memory for the returns of "
                                          r"1000000000000000 episodes"):
        simulate(m, pol, episodes=10**15, steps=1, seed=0)
    # (review 17: past int64 numpy says "Maximum allowed dimension exceeded", a traceback)
    with pytest.raises(EngineError, match=r"not enough memory for the returns of 10{20} "):
        simulate(m, pol, episodes=10**20, steps=1, seed=0)


# -- QA 17 finding 5: solve's lower bound of qmdp/fib is not the saved policy's ------


@pytest.mark.parametrize("solver", ["qmdp", "fib"])
def test_solve_says_a_q_vector_lower_bound_is_a_blind_policys(solver: str, tmp_path,
                                                              capsys) -> None:
    import json

    from engine.cli import main
    from engine.formats import save_model

    model = tmp_path / "tiger.pomdp"
    save_model(tiger(), model)
    policy = tmp_path / "q.npz"
    assert main(["solve", str(model), "--solver", solver, "--quiet", "-o", str(policy)]) == 0
    # always listening earns -1 / (1 - 0.95) = -20 (by hand), the best blind policy
    assert f"{solver} lower -20 (a blind policy's value, not the saved policy's)  upper" \
        in capsys.readouterr().out
    assert main(["solve", str(model), "--solver", solver, "--quiet", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["lower"] == pytest.approx(-20.0)
    assert report["lower_note"].startswith("lower is the value at the initial belief of the "
                                           "best blind policy")
    assert f"greedy on the {solver.upper()} Q-vectors" in report["lower_note"]


def test_solve_gives_no_such_note_where_lower_is_the_policys_own(tmp_path, capsys) -> None:
    import json

    from engine.cli import main
    from engine.formats import save_model

    model = tmp_path / "tiger.pomdp"
    save_model(tiger(), model)
    args = ["solve", str(model), "--quiet", "--clock", "work", "--timeout", "0.5"]
    assert main([*args, "-o", str(tmp_path / "s.npz")]) == 0
    assert "blind" not in capsys.readouterr().out
    assert main([*args, "--json"]) == 0
    assert "lower_note" not in json.loads(capsys.readouterr().out)
