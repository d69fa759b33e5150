"""Work- and CPU-clock solves run BLAS on one thread; the wall clock leaves it alone.

A multi-threaded BLAS splits a product's sums by its thread count, so the
work clock's promise (the same result on every machine) needs one thread;
and OpenBLAS's idle threads spin, spending a CPU-clock budget on no work.
"""

from __future__ import annotations

import pytest
from threadpoolctl import threadpool_info, threadpool_limits
from tiger_model import tiger

from planners.solvers import SOLVERS, make_solver


def _blas_threads() -> set[int]:
    return {d["num_threads"] for d in threadpool_info() if d["user_api"] == "blas"}


def _threads_seen(solver: str, clock: str) -> set[int]:
    """The BLAS thread counts read at every progress report of a solve."""
    seen: set[int] = set()
    cfg = make_solver(solver, timeout=0.05, clock=clock, seed=0,
                      progress=lambda p: seen.update(_blas_threads()))
    cfg.solve(tiger())
    assert seen, "the solve made no progress report"
    return seen


@pytest.mark.parametrize("clock", ["work", "cpu"])
@pytest.mark.parametrize("solver", SOLVERS)
def test_work_and_cpu_clock_solves_on_one_blas_thread_and_restores_it(
        solver: str, clock: str) -> None:
    assert _blas_threads(), "numpy/scipy loaded no BLAS that threadpoolctl sees"
    with threadpool_limits(limits=2, user_api="blas"):
        outside = _blas_threads()
        assert _threads_seen(solver, clock) == {1}
        assert _blas_threads() == outside  # restored after the solve


def test_the_wall_clock_keeps_the_callers_blas_threads() -> None:
    with threadpool_limits(limits=2, user_api="blas"):
        outside = _blas_threads()
        # (on a one-core machine OpenBLAS may hold 1 thread: then this only
        # checks that nothing changed it)
        assert _threads_seen("sarsop", "wall") == outside
