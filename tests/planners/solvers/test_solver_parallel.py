"""Solving several models in worker processes (planners/solvers/parallel.py).

The reference is the same solve in this process: on the work clock a solve
depends only on the model and its settings, so the workers must return the
same alpha vectors, actions and bounds, in the order of the models.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_solver_bounds import random_model
from tiger_model import tiger

from engine.errors import SolverError
from planners.solvers import solve
from planners.solvers.parallel import (
    available_cores,
    imap_solve,
    resolve_jobs,
    solve_many,
)

SETTINGS = dict(timeout=0.5, clock="work", seed=0)


@pytest.fixture(scope="module")
def models():
    return [tiger(), random_model(1, S=5, A=3, O=2, discount=0.9), tiger(discount=0.9),
            random_model(2, S=6, A=2, O=3, discount=0.95)]


def test_workers_return_the_in_process_solves_in_model_order(models) -> None:
    here = [solve(m, "sarsop", **SETTINGS) for m in models]
    there = solve_many(models, "sarsop", jobs=2, **SETTINGS)
    assert len(there) == len(models)
    for a, b in zip(here, there, strict=True):
        assert np.array_equal(a.policy.alphas, b.result.policy.alphas)
        assert np.array_equal(a.policy.actions, b.result.policy.actions)
        got = b.result
        assert (a.lower, a.upper, a.work) == (got.lower, got.upper, got.work)
        assert b.seconds > 0.0
    # Tiger at 0.95 (Cassandra's value 19.3713) came back as the first result
    assert there[0].result.lower == pytest.approx(19.3713, abs=1e-3)


def test_per_model_settings_apply_to_their_model(models) -> None:
    gaps = [{"gap": 1e3}, {"gap": 1e-3}]
    loose, tight = solve_many(models[:2], "sarsop", jobs=2, each=gaps, **SETTINGS)
    # Tiger's first bounds (blind policy, FIB) are already within 1000: no trial runs
    assert loose.result.converged and loose.result.gap > 1.0
    ref = solve(models[0], "sarsop", **SETTINGS)
    assert ref.gap <= 1e-3 and loose.result.work < ref.work / 2
    assert tight.result.lower == solve(models[1], "sarsop", gap=1e-3, **SETTINGS).lower
    with pytest.raises(SolverError, match="2 per-model settings for 3 models"):
        solve_many(models[:3], jobs=2, each=gaps)


def test_an_error_in_a_worker_is_raised_here_with_its_message(models) -> None:
    undiscounted = tiger(discount=1.0)
    with pytest.raises(SolverError) as here:
        solve(undiscounted, "sarsop", **SETTINGS)
    with pytest.raises(SolverError) as there:
        solve_many([models[0], undiscounted], "sarsop", jobs=2, **SETTINGS)
    assert str(there.value) == str(here.value)
    assert there.value.hint == here.value.hint


def test_one_job_solves_lazily_in_this_process(models) -> None:
    seen = []
    it = imap_solve(models, "sarsop", jobs=1, progress=seen.append, **SETTINGS)
    first = next(it)
    assert seen and first.result.lower == solve(models[0], "sarsop", **SETTINGS).lower
    n = len(seen)
    it.close()  # nothing more is solved
    assert len(seen) == n


def test_progress_callbacks_are_refused_with_workers(models) -> None:
    with pytest.raises(SolverError, match="progress"):
        solve_many(models[:2], jobs=2, progress=print, **SETTINGS)


def test_jobs_values() -> None:
    assert resolve_jobs(None) == resolve_jobs(1) == 1
    assert resolve_jobs(3) == 3
    assert resolve_jobs("auto") == resolve_jobs(0) == available_cores() >= 1
    for bad in (-1, "x", 1.5, True):
        with pytest.raises(SolverError, match="positive integer or `auto`"):
            resolve_jobs(bad)


_UNGUARDED = '''
import sys
sys.path.insert(0, {root!r})
sys.path.insert(0, {tests!r})
from tiger_model import tiger
from planners.solvers.parallel import solve_many
print("top level ran", flush=True)
out = solve_many([tiger(), tiger(discount=0.9)], "sarsop", jobs=2, timeout=0.3, clock="work", seed=0)
print("lowers", [round(s.result.lower, 6) for s in out])
'''


@pytest.mark.parametrize("how", ["file", "stdin"])
def test_a_script_without_a_main_guard_is_not_rerun_by_the_workers(tmp_path, how) -> None:
    # spawn re-imports the parent's main script in each worker: a script that
    # calls solve_many at its top level (no `if __name__ == "__main__":`) ran
    # again there, the nested pool start failed, and the parent waited forever
    # (a script read from standard input too); kbsdm's workers start without it
    import subprocess
    import sys
    from pathlib import Path

    here = Path(__file__).resolve()
    code = _UNGUARDED.format(root=str(here.parents[3]), tests=str(here.parents[2]))
    script = tmp_path / "run.py"
    script.write_text(code)
    argv = [sys.executable, str(script)] if how == "file" else [sys.executable, "-"]
    done = subprocess.run(argv, input=None if how == "file" else code, capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.count("top level ran") == 1 and "Traceback" not in done.stderr
    want = [round(solve(m, "sarsop", timeout=0.3, clock="work", seed=0).lower, 6)
            for m in (tiger(), tiger(discount=0.9))]
    assert f"lowers {want}" in done.stdout


def test_a_worker_that_dies_is_an_error_not_a_wait() -> None:
    # a worker killed mid-task (out of memory, a signal) used to leave the
    # parent waiting for ever: multiprocessing.Pool starts a new worker and
    # the lost task never comes back; now the wait notices the dead worker
    import os
    import time

    from planners.solvers.parallel import WATCH_SECONDS, worker_pool

    start = time.monotonic()
    with pytest.raises(SolverError, match=r"a worker process died \(exit status 3\)") as err:
        with worker_pool(2) as pool:
            list(pool.imap(os._exit, [3]))  # (the task ends its worker with status 3)
    assert "fewer workers than 2" in err.value.hint
    assert time.monotonic() - start < 10 * WATCH_SECONDS + 10
