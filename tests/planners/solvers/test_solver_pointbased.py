"""PBVI and Perseus on Tiger (optimum 19.3713, /work/shared/models/REFERENCE.md) and cheese."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from tiger_model import tiger

from engine.formats import load_model
from planners.solvers import PBVI, Perseus, backup, base, solve
from planners.solvers.backup import Projections
from planners.solvers.base import Kernel, VectorArchive
from planners.solvers.bounds import blind_values
from planners.solvers.backup import PROJECTION_FLOATS, backup_sparse
from planners.solvers.pbvi import UNTIMED_BELIEFS


@pytest.mark.parametrize("cfg", [PBVI(seed=1, n_iterations=200, n_beliefs=64),
                                 Perseus(seed=1, n_iterations=400, n_beliefs=100)])
def test_point_based_solvers_approach_the_tiger_optimum(cfg: object) -> None:
    r = cfg.solve(tiger())  # type: ignore[attr-defined]
    lows = [p.lower for p in r.trace]
    assert all(b >= a - 1e-12 for a, b in zip(lows, lows[1:]))
    assert r.lower <= 19.3713 + 1e-3  # a lower bound
    assert r.lower >= 19.0  # and a good one on this small problem
    assert r.policy.value(tiger().initial) == pytest.approx(r.lower)


def test_same_seed_same_result() -> None:
    a = solve(tiger(), "perseus", seed=3, n_iterations=12, n_beliefs=50)
    b = solve(tiger(), "perseus", seed=3, n_iterations=12, n_beliefs=50)
    assert a.lower == b.lower and len(a.policy) == len(b.policy)


# -- anytime runs: the time limit, not a fixed count of sweeps, ends them -------------

SHARED = Path(__file__).resolve().parents[3].parent / "shared"


def _load(name: str):
    if not (SHARED / "models").is_dir():
        pytest.skip("../shared/models is absent")
    return load_model(SHARED / "models" / name)


@pytest.mark.parametrize("solver", ["pbvi", "perseus"])
def test_baselines_reach_the_cheese_optimum_and_stop_once_converged(solver: str) -> None:
    # cheese.95: C++ SARSOP's bounds 3.48525 / 3.48624 (REFERENCE.md, 'precision'),
    # so V*(b0) lies between them.  From the blind vectors (0.2366 at b0) the reward
    # is many steps away: Perseus's first stages raise no value (its first backup is
    # the best vector everywhere), which once ended the run at the blind bound, and
    # PBVI once stopped after 60 sweeps.
    m = _load("cheese.95.POMDP")
    r = solve(m, solver, timeout=30, seed=0, clock="work")
    assert 3.48525 - 1e-3 <= r.lower <= 3.48624 + 1e-9
    assert r.elapsed < 30  # converged on its set, not stopped by the limit
    assert not r.converged  # (the FIB upper bound, 3.79, is far from the target gap)
    assert r.policy.value(m.initial) == pytest.approx(r.lower)


def test_perseus_goes_on_after_a_stage_without_a_rise() -> None:
    # the same run capped at the stages the old rule allowed (it stopped at the
    # first stage without a rise): the blind bound; uncapped, far above it
    m = _load("cheese.95.POMDP")
    blind = float((blind_values(m) @ m.initial).max())
    short = solve(m, "perseus", seed=0, n_iterations=1, clock="work", timeout=30)
    assert short.lower == pytest.approx(blind)
    assert solve(m, "perseus", seed=0, clock="work", timeout=30).lower > blind + 3.0


def test_pbvi_belief_set_grows_with_the_time_it_is_given() -> None:
    m = tiger()
    assert PBVI().belief_cap(Kernel(m)) == UNTIMED_BELIEFS  # no limit: a finite set
    assert PBVI(timeout=1.0).belief_cap(Kernel(m)) == math.isqrt(PROJECTION_FLOATS)
    assert PBVI(n_beliefs=7, timeout=1.0).belief_cap(Kernel(m)) == 7
    r = solve(m, "pbvi", seed=1, n_beliefs=7, timeout=5, clock="work")
    assert r.n_beliefs <= 7


def test_vector_archive_keeps_a_repeated_set_once_and_stops_at_its_size(monkeypatch) -> None:
    g = np.array([[1.0, 2.0], [0.5, 3.0]])
    a = np.array([0, 1])
    arch = VectorArchive(g, a)
    arch.add(g.copy(), a.copy(), origin=np.arange(2))  # the same vectors, kept as they were
    assert arch.floats == 4 and len(arch.vectors()[0]) == 2
    # dominates neither old vector; each new one may continue with both (no kids given)
    arch.add(np.array([[2.0, 1.0], [0.4, 2.9]]), a)
    assert arch.floats == 8 and arch.ints == 2 + 4 and len(arch.vectors()[0]) == 4
    monkeypatch.setattr(base, "ARCHIVE_FLOATS", 14)  # vectors and kid ids count
    assert arch.full()
    # a solve whose archive fills stops at once, with a bound its policy still earns
    # (only the closure of the newest set is stored: on Tiger a few dozen numbers)
    m = tiger()
    monkeypatch.setattr(base, "ARCHIVE_FLOATS", 20)
    r = solve(m, "pbvi", seed=1, timeout=5, clock="work")
    assert r.elapsed < 1.0 and not r.converged
    assert r.policy.value(m.initial) == pytest.approx(r.lower)


def test_vector_archive_drops_old_vectors_the_last_set_dominates(monkeypatch) -> None:
    g = np.array([[1.0, 2.0], [0.5, 3.0], [3.0, -1.0]])
    last = np.array([[1.0, 2.1], [0.5, 3.0]])  # >= the first two old vectors pointwise
    adds = base.ADD_TESTS
    monkeypatch.setattr(base, "ADD_TESTS", 0)  # only vectors() compares
    arch = VectorArchive(g, np.array([0, 1, 2]))
    arch.add(last, np.array([0, 1]))
    assert arch.floats == 10
    kept, acts = arch.vectors()
    assert {tuple(v) for v in kept} == {(1.0, 2.1), (0.5, 3.0), (3.0, -1.0)}
    assert sorted(acts.tolist()) == [0, 1, 2]
    # with no comparisons allowed nothing is dropped (only the exact repeat goes)
    assert len(arch.vectors(budget=0)[0]) == 4
    # comparing on add (the default), the dominated continuations are not even stored
    monkeypatch.setattr(base, "ADD_TESTS", adds)
    arch = VectorArchive(g, np.array([0, 1, 2]))
    arch.add(last, np.array([0, 1]))
    assert arch.floats == 6 and len(arch.vectors(budget=0)[0]) == 3


def test_vector_archive_pruning_keeps_a_dominating_vector_for_every_vector() -> None:
    # sets that creep upwards as a converging run's do, plus noise: every vector of
    # every set must still be dominated by (or be) a kept one, and the max at any
    # belief is the max over the whole union (checked by brute force)
    rng = np.random.default_rng(5)
    full = rng.normal(size=(6, 4))
    sets = [full]
    for _ in range(12):
        full = full + rng.uniform(-0.05, 0.2, size=full.shape)
        sets.append(full[rng.permutation(6)[: int(rng.integers(3, 7))]])
    arch = VectorArchive(sets[0], np.zeros(len(sets[0]), dtype=np.int64))
    for g in sets[1:]:
        arch.add(g, np.zeros(len(g), dtype=np.int64))
    kept, _ = arch.vectors()
    union = np.vstack(sets)
    assert len(kept) < len(union)
    for v in union:
        assert (kept >= v).all(axis=1).any()
    B = rng.dirichlet(np.ones(4), size=500)
    assert np.array_equal((B @ kept.T).max(axis=1), (B @ union.T).max(axis=1))


def test_sparse_backup_is_the_projection_backup() -> None:
    # the per-belief backup over the support (models whose projections would not
    # fit) against the projected one, on 4x3 (11 states, 6 observations) and random
    # sparse and dense beliefs, with the blind vectors and a PBVI set
    m = _load("4x3.95.POMDP")
    k = Kernel(m)
    rng = np.random.default_rng(2)
    for gamma in (blind_values(k), solve(m, "pbvi", seed=0, n_iterations=8).policy.alphas):
        gamma = np.asarray(gamma)
        proj = Projections(k, gamma)
        for _ in range(40):
            b = rng.dirichlet(np.ones(k.S) * rng.choice([0.1, 1.0]))
            b[rng.random(k.S) < 0.3] = 0.0
            b /= b.sum()
            alpha, a, v = backup_sparse(k, gamma, b)
            pa, pact, pv = proj.backup(b[None, :])
            assert v == pytest.approx(float(pv[0]), abs=1e-10)
            assert alpha @ b == pytest.approx(float(pa[0] @ b), abs=1e-10)


@pytest.mark.parametrize("solver", ["pbvi", "perseus"])
def test_without_room_for_projections_the_same_bound_is_found(solver: str, monkeypatch) -> None:
    m = _load("cheese.95.POMDP")
    ref = solve(m, solver, seed=0, timeout=30, clock="work")
    monkeypatch.setattr(backup, "PROJECTION_FLOATS", 100)  # projections never fit
    r = solve(m, solver, seed=0, timeout=30, clock="work", n_beliefs=ref.n_beliefs)
    assert r.lower == pytest.approx(ref.lower, abs=1e-9)
