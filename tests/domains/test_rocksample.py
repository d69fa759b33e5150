"""RockSample's preferred actions (Silver & Veness 2010), hand-derived on tiny layouts."""

from __future__ import annotations

import numpy as np
import pytest

from domains.rocksample import EAST, NORTH, SOUTH, WEST, RockSample, RockSamplePrior
from planners.solvers.pomcp import FastRandom

CHECK_A, CHECK_B = 4, 5  # check_0, check_1 with two rocks
SAMPLE = 6


@pytest.fixture
def two_rocks() -> tuple[RockSample, RockSamplePrior]:
    # 3 x 3 grid, rock A = 0 at (2, 1) (east of the start), rock B = 1 at
    # (0, 0) (south of it), start (0, 1).
    rs = RockSample(3, rocks=((2, 1), (0, 0)), start=(0, 1))
    return rs, RockSamplePrior(rs)


def test_summary_round_trip(two_rocks) -> None:
    _, pr = two_rocks
    h = pr.encode(1, 2, 0b01, 0b10, (-3, 4), (2, 9))
    # measured saturates at max_checks = 5 (the only value the rules compare it with)
    assert pr.decode(h) == (1, 2, 0b01, 0b10, (-3, 4), (2, 5))
    assert pr.decode(pr.start()) == (0, 1, 0, 0, (0, 0), (0, 0))


def test_preferred_at_the_start(two_rocks) -> None:
    _, pr = two_rocks
    # Both rocks possibly good (count 0).  A lies east, B south (y 0 < 1);
    # nothing north; west is off the grid.  Neither rock is decided: check both.
    assert pr.preferred(pr.start()) == (EAST, SOUTH, CHECK_A, CHECK_B)


def test_bad_readings_turn_the_rover_east(two_rocks) -> None:
    _, pr = two_rocks
    h = pr.start()
    h = pr.advance(pr.advance(h, CHECK_A, "bad"), CHECK_A, "bad")
    # A: count -2 -> neither possibly good nor checkable; B still open, south.
    assert pr.preferred(h) == (SOUTH, CHECK_B)
    h = pr.advance(pr.advance(h, CHECK_B, "bad"), CHECK_B, "bad")
    # No rock possibly good: head east (the exit), nothing else.
    assert pr.preferred(h) == (EAST,)


def test_exact_reading_sample_and_collect(two_rocks) -> None:
    _, pr = two_rocks
    h = pr.advance(pr.start(), SOUTH, "none")  # onto B at (0, 0)
    assert pr.decode(h)[:2] == (0, 0)
    # On B, count 0: not yet believed good.  A (2, 1) lies north and east.
    assert pr.preferred(h) == (NORTH, EAST, CHECK_A, CHECK_B)
    good = pr.advance(h, CHECK_B, "good")  # distance 0: exact
    assert pr.preferred(good) == (SAMPLE,)  # rule 1: believed good, on it
    collected = pr.advance(good, SAMPLE, "none")
    # B collected: only A remains (north, east, check A).
    assert pr.preferred(collected) == (NORTH, EAST, CHECK_A)
    bad = pr.advance(h, CHECK_B, "bad")
    # An exact "bad": B is not possibly good and never checked again.
    assert pr.preferred(bad) == (NORTH, EAST, CHECK_A)


def test_measurement_cap(two_rocks) -> None:
    _, pr = two_rocks
    h = pr.start()
    for o in ("good", "bad", "good", "bad", "good", "bad"):
        h = pr.advance(h, CHECK_A, o)
    # count 0 but six checks (>= 5): A no longer checked, still possibly good.
    assert pr.decode(h)[4] == (0, 0)
    assert pr.preferred(h) == (EAST, SOUTH, CHECK_B)


def test_walls_and_exit_in_the_summary(two_rocks) -> None:
    _, pr = two_rocks
    h = pr.advance(pr.start(), WEST, "none")  # x = 0: the move fails
    assert pr.decode(h)[:2] == (0, 1)
    for _ in range(3):
        h = pr.advance(h, EAST, "none")
    assert pr.decode(h)[0] == 3  # x == n: left the grid


def test_fused_rollout_matches_the_generic_one() -> None:
    # The fused loop must draw the same numbers and return the same value
    # as POMCP's generic preferred-action rollout over RockSample.step.
    from planners.solvers.pomcp import POMCP

    rs = RockSample(5, rocks=((1, 1), (3, 2), (4, 4)), start=(0, 2))
    pr = RockSamplePrior(rs)

    class Generic:  # the same knowledge without the fused rollout
        start, advance, preferred = pr.start, pr.advance, pr.preferred

    planner = POMCP(rs, prior=Generic(), rollout="preferred", seed=0)
    assert planner._fused_rollout is None
    for seed in range(30):
        s = rs.initial_state(FastRandom(np.random.default_rng(seed)))
        h = pr.start()
        planner._fast = FastRandom(np.random.default_rng(100 + seed))
        generic = planner._rollout_informed(s, h, 0)
        fused = pr.rollout(s, h, 0, planner.max_depth, rs.discount,
                           FastRandom(np.random.default_rng(100 + seed)))
        assert fused == generic, seed


def _random_history(rs: RockSample, pr: RockSamplePrior, seed: int, steps: int):
    """(state, summary, depth) after ``steps`` uniformly random legal actions.

    Random legal actions (not the preferred ones) reach summaries a rollout
    from the start rarely meets: checks of collected rocks, decided rocks,
    counts far from 0, wall bumps.
    """
    rng = FastRandom(np.random.default_rng(seed))
    s, h = rs.initial_state(rng), pr.start()
    for depth in range(steps):
        acts = rs.legal_actions(s)
        a = acts[int(rng.random() * len(acts))]
        sp, o, _, done = rs.step(s, a, rng)
        if done:
            return s, h, depth
        s, h = sp, pr.advance(h, a, o)
    return s, h, steps


@pytest.mark.parametrize("size", [(7, 8), (11, 11)])
def test_fused_rollout_matches_the_generic_one_mid_episode(size) -> None:
    # The standard layouts, from summaries deep in an episode: the fused loop
    # (which unpacks the summary) must give the same return and leave the
    # stream at the same draw as the generic rollout.
    from planners.solvers.pomcp import POMCP

    rs = RockSample.standard(*size)
    pr = RockSamplePrior(rs)

    class Generic:
        start, advance, preferred = pr.start, pr.advance, pr.preferred

    planner = POMCP(rs, prior=Generic(), rollout="preferred", seed=0)
    seen_collected = 0
    for seed in range(60):
        s, h, depth = _random_history(rs, pr, seed, steps=seed % 40)
        seen_collected += pr.decode(h)[2] != 0
        planner._fast = generic_rng = FastRandom(np.random.default_rng(500 + seed))
        generic = planner._rollout_informed(s, h, depth)
        fused_rng = FastRandom(np.random.default_rng(500 + seed))
        fused = pr.rollout(s, h, depth, planner.max_depth, rs.discount, fused_rng)
        assert fused == generic, seed
        assert fused_rng.random() == generic_rng.random(), seed  # the same draws consumed
    assert seen_collected > 0  # some histories sampled a rock


def test_fused_rollout_with_a_summary_elsewhere_runs_the_generic_rules() -> None:
    # A state whose position is not the summary's: the rules read the
    # summary's position (as preferred() does), the dynamics the state's.
    from planners.solvers.pomcp import POMCP

    rs = RockSample.standard(7, 8)
    pr = RockSamplePrior(rs)

    class Generic:
        start, advance, preferred = pr.start, pr.advance, pr.preferred

    planner = POMCP(rs, prior=Generic(), rollout="preferred", seed=0)
    for seed in range(10):
        s = (4, 4, seed * 37 % 256)
        planner._fast = FastRandom(np.random.default_rng(seed))
        generic = planner._rollout_informed(s, pr.start(), 0)
        fused = pr.rollout(s, pr.start(), 0, planner.max_depth, rs.discount,
                           FastRandom(np.random.default_rng(seed)))
        assert fused == generic, seed


def test_exact_belief_is_bayes_per_rock(two_rocks) -> None:
    from domains.rocksample import EXIT, RockSampleBelief

    rs, _ = two_rocks
    f = RockSampleBelief(rs)
    b = f.start()
    assert b == (0, 1, (0.5, 0.5))
    # Rock A at (2, 1), distance 2 from the start: the sensor reads the truth
    # with q = (1 + 2^(-2/20)) / 2; one "good" gives p = q (prior 1/2).
    q = (1 + 2 ** (-2 / 20)) / 2
    b1 = f.update(b, CHECK_A, "good")
    assert b1[2] == pytest.approx((q, 0.5))
    assert f.update(b1, CHECK_A, "bad")[2] == pytest.approx((0.5, 0.5))  # the readings cancel
    # Two cells east onto A: an exact reading, then sampling makes it bad.
    b2 = f.update(f.update(b1, EAST, "none"), EAST, "none")
    assert b2[:2] == (2, 1)
    b3 = f.update(b2, CHECK_A, "good")
    assert b3[2][0] == pytest.approx(1.0)
    assert f.update(b3, SAMPLE, "none")[2] == (0.0, 0.5)
    assert f.update(b2, EAST, "none") == EXIT  # east off the grid
    # Rock B at distance 1: q_B = (1 + 2^(-1/20)) / 2, "bad": p = 1 - q_B.
    qb = (1 + 2 ** (-1 / 20)) / 2
    assert f.update(b, CHECK_B, "bad")[2][1] == pytest.approx(1 - qb)


def test_exact_belief_refuses_observations_the_action_cannot_give(two_rocks) -> None:
    """A check reads "good" or "bad", a move or a sample gives "none"; a
    check's "none" was read as "bad", a move's "good" accepted (QA 4)."""
    from domains.rocksample import RockSampleBelief
    from engine.errors import ImpossibleObservation

    rs, _ = two_rocks
    f = RockSampleBelief(rs)
    b = f.start()
    for a, o in ((CHECK_A, "none"), (CHECK_B, "bad!"), (NORTH, "good"), (SAMPLE, "bad")):
        with pytest.raises(ImpossibleObservation, match=f"observation `{o}` cannot follow"):
            f.update(b, a, o)
    assert f.update(b, NORTH, "none")[:2] == (0, 2)


def test_exact_belief_samples_each_rock_by_its_probability(two_rocks) -> None:
    from domains.rocksample import RockSampleBelief

    rs, _ = two_rocks
    f = RockSampleBelief(rs)

    class Draws:  # a stub stream: the given uniforms in turn
        def __init__(self, *u):
            self.u = list(u)

        def random(self):
            return self.u.pop(0)

    b = (1, 2, (0.3, 0.9))
    # rock 0 good iff u < 0.3, rock 1 good iff u < 0.9
    assert f.sample(b, Draws(0.2, 0.95)) == (1, 2, 0b01)
    assert f.sample(b, Draws(0.5, 0.5)) == (1, 2, 0b10)


def test_exact_belief_refuses_an_action_that_does_not_exist(two_rocks) -> None:
    # (review of QA 4: -1 was read as the last action, 7 raised a bare IndexError)
    from domains.rocksample import RockSampleBelief
    from engine.errors import ImpossibleObservation

    rs, _ = two_rocks
    f = RockSampleBelief(rs)
    for a in (-1, SAMPLE + 1, 16):
        with pytest.raises(ImpossibleObservation, match=f"action {a} does not exist"):
            f.update(f.start(), a, "none")
