"""Worker pools on a Ray cluster (planners/solvers/parallel.py, ``use_cluster``).

The reference is the same solve in this process, as for the local worker
processes: a work-clock solve depends only on the model and its settings,
so Ray's workers must return the same alpha vectors, actions and bounds, in
the order of the models.  Two clusters are used: a Ray instance started by
``use_cluster("local")``, and a head node started apart with ``ray start
--head`` and joined by its address (the path a real cluster takes, with this
checkout shipped as the workers' working directory).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_solver_bounds import random_model
from tiger_model import tiger

from engine.errors import SolverError
from planners.solvers import solve
from planners.solvers.parallel import (
    available_cores,
    cluster_cpus,
    resolve_jobs,
    solve_many,
    use_cluster,
    worker_pool,
)

SETTINGS = dict(timeout=0.5, clock="work", seed=0)
ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def models():
    return [tiger(), random_model(1, S=5, A=3, O=2, discount=0.9), tiger(discount=0.9),
            random_model(2, S=6, A=2, O=3, discount=0.95)]


def _same_solves(models, there) -> None:
    here = [solve(m, "sarsop", **SETTINGS) for m in models]
    assert len(there) == len(models)
    for a, b in zip(here, there, strict=True):
        assert np.array_equal(a.policy.alphas, b.result.policy.alphas)
        assert np.array_equal(a.policy.actions, b.result.policy.actions)
        assert (a.lower, a.upper, a.work) == (b.result.lower, b.result.upper, b.result.work)


def test_a_local_ray_instance_returns_the_in_process_solves(models) -> None:
    undiscounted = tiger(discount=1.0)
    with pytest.raises(SolverError) as here:
        solve(undiscounted, "sarsop", **SETTINGS)
    with use_cluster("local") as address:
        assert address == "local"
        # `auto` is the cluster's CPUs: here this machine's cores
        assert resolve_jobs("auto") == resolve_jobs(0) == cluster_cpus() == available_cores()
        there = solve_many(models, "sarsop", jobs=2, **SETTINGS)
        # a worker's error arrives as the error it raised (Ray hands it back as a value)
        with pytest.raises(SolverError) as remote:
            solve_many([models[0], undiscounted], "sarsop", jobs=2, **SETTINGS)
        with pytest.raises(SolverError, match="already running on the cluster"):
            with use_cluster("local"):
                pass
        # a worker that dies mid-task: Ray hands its task back as an error value,
        # raised here (not returned as if it were the task's result)
        with pytest.raises(SolverError, match="a worker on the Ray cluster died"):
            with worker_pool(2) as pool:
                list(pool.imap(os._exit, [3]))
    _same_solves(models, there)
    assert str(remote.value) == str(here.value) and remote.value.hint == here.value.hint
    # left: the pools are local again, and a second cluster may be opened
    assert resolve_jobs("auto") == available_cores()
    with pytest.raises(SolverError, match="no cluster"):
        cluster_cpus()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def head_node():
    """A Ray head node of two CPUs in its own processes, as `ray start --head` makes one.

    (Its own short temporary folder: a user's /tmp/ray, and the pointer there to
    their last `ray start`, stay untouched; Ray's socket paths must stay short.)
    """
    import shutil
    import tempfile

    temp = tempfile.mkdtemp(prefix="kray", dir="/tmp")
    port = _free_port()
    ray_cli = Path(sys.executable).with_name("ray")
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    head = subprocess.Popen(
        [str(ray_cli), "start", "--head", "--block", "--num-cpus", "2", f"--port={port}",
         "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={temp}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline or head.poll() is not None:
                    pytest.fail("the Ray head node did not start")
                time.sleep(0.5)
        yield f"127.0.0.1:{port}"
    finally:
        head.terminate()  # (--block: ray stops the node's processes on SIGTERM)
        try:
            head.wait(timeout=30)
        except subprocess.TimeoutExpired:
            head.kill()
        shutil.rmtree(temp, ignore_errors=True)


def test_joining_a_head_node_ships_this_checkout_and_gives_the_same_solves(models, head_node) -> None:
    with use_cluster(head_node):
        assert cluster_cpus() == 2
        there = solve_many(models, "sarsop", jobs="auto", **SETTINGS)
        with worker_pool(1) as pool:
            where = next(pool.imap(os.path.realpath, ["."]))
    _same_solves(models, there)
    # the workers ran in the shipped copy of this checkout (Ray's working_dir), not here
    assert Path(where) != ROOT and (Path(where) / "planners" / "solvers" / "parallel.py").is_file()
    assert (Path(where) / "kb").is_dir() and not (Path(where) / ".venv").exists()


def test_an_unreachable_cluster_is_refused_at_once() -> None:
    port = _free_port()  # (nothing listens there)
    start = time.monotonic()
    with pytest.raises(SolverError, match=f"cannot reach the Ray cluster at `127.0.0.1:{port}`") as err:
        with use_cluster(f"127.0.0.1:{port}"):
            pass
    assert "ray start --head" in err.value.hint
    assert time.monotonic() - start < 10  # (Ray itself would keep retrying for minutes)
    assert resolve_jobs("auto") == available_cores()


def test_without_ray_the_error_says_what_to_install(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # (import ray raises ImportError)
    with pytest.raises(SolverError, match="needs Ray") as err:
        with use_cluster("local"):
            pass
    assert "kbsdm[cluster]" in err.value.hint


def test_no_address_is_a_plain_block(models) -> None:
    with use_cluster(None) as address:
        assert address == "" and resolve_jobs("auto") == available_cores()
