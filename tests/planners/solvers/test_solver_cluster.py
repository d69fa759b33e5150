"""Worker pools on a Ray cluster (planners/solvers/parallel.py, ``use_cluster``).

The reference is the same solve in this process, as for the local worker
processes: a work-clock solve depends only on the model and its settings,
so Ray's workers must return the same alpha vectors, actions and bounds, in
the order of the models.  Two clusters are used: a Ray instance started by
``use_cluster("local")``, and two nodes started apart with ``ray start``, a
head without CPUs and a worker node, joined by the head's address (the path
a real cluster takes: this checkout shipped as the workers' working
directory, the work placed on the nodes with CPUs).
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


def _ray_node(args: list[str], temp: str) -> subprocess.Popen:
    ray_cli = Path(sys.executable).with_name("ray")
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    return subprocess.Popen(
        [str(ray_cli), "start", "--block", *args, f"--temp-dir={temp}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, start_new_session=True,
    )


def _stop(node: subprocess.Popen) -> None:
    node.terminate()  # (--block: ray stops the node's processes on SIGTERM)
    try:
        node.wait(timeout=30)
    except subprocess.TimeoutExpired:
        node.kill()


@pytest.fixture
def two_nodes():
    """A Ray cluster of two nodes in their own processes, as `ray start` makes them:
    a head node with no CPUs (as Ray advises for a cluster's head) and a worker
    node of two CPUs joined to it; yields the head's address.

    (Its own short temporary folder: a user's /tmp/ray, and the pointer there to
    their last `ray start`, stay untouched; Ray's socket paths must stay short.)
    """
    import shutil
    import tempfile

    temp = tempfile.mkdtemp(prefix="kray", dir="/tmp")
    port = _free_port()
    head = _ray_node(["--head", "--num-cpus", "0", f"--port={port}", "--include-dashboard=false",
                      "--disable-usage-stats"], temp)
    worker = None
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
        worker = _ray_node([f"--address=127.0.0.1:{port}", "--num-cpus", "2"], temp)
        yield f"127.0.0.1:{port}"
    finally:
        if worker is not None:
            _stop(worker)
        _stop(head)
        shutil.rmtree(temp, ignore_errors=True)


def _node_and_folder(_: object) -> tuple[str, str]:
    import ray

    return ray.get_runtime_context().get_node_id(), os.path.realpath(".")


def test_a_two_node_cluster_runs_this_checkout_on_its_worker_node(models, two_nodes) -> None:
    import ray

    with use_cluster(two_nodes):
        deadline = time.monotonic() + 60  # (the worker node joins the head a few seconds late)
        while ray.cluster_resources().get("CPU", 0) < 2:
            assert time.monotonic() < deadline, "the worker node did not join the head"
            time.sleep(0.5)
        here = ray.get_runtime_context().get_node_id()  # (this driver's node: the head)
        assert cluster_cpus() == 2 and resolve_jobs("auto") == 2
        there = solve_many(models, "sarsop", jobs="auto", **SETTINGS)
        # (a function of this test module, which the workers cannot import: sent by value)
        ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
        try:
            with worker_pool(2) as pool:
                ran = list(pool.imap(_node_and_folder, range(6)))
        finally:
            ray.cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
        # what the workers cannot import is named, not taken for a dead worker
        with pytest.raises(SolverError, match="a task could not run on the Ray cluster: "
                           "ModuleNotFoundError"):
            with worker_pool(1) as pool:
                list(pool.imap(_node_and_folder, range(1)))
        # one worker per CPU at most (Ray itself refuses more, with a traceback)
        with pytest.raises(SolverError, match="3 workers asked for on a Ray cluster of 2 CPUs"):
            with worker_pool(3):
                pass
    _same_solves(models, there)
    # every task ran on the worker node (each worker holds one of its CPUs; the
    # head has none), in the shipped copy of this checkout (Ray's working_dir)
    nodes = {node for node, _ in ran}
    assert len(nodes) == 1 and here not in nodes
    for _, where in ran:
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


def test_a_shared_local_instance_is_joined_by_other_processes() -> None:
    # `experiment all --cluster local`: one instance for all parts, which join it by address
    from planners.solvers.parallel import shared_local_cluster

    child = (
        "import sys\n"
        "from planners.solvers.parallel import cluster_cpus, use_cluster\n"
        "with use_cluster(sys.argv[1]) as a:\n"
        "    print(a, cluster_cpus())\n"
    )
    with shared_local_cluster() as address:
        host, _, port = address.rpartition(":")
        assert host and int(port) > 0
        for _ in range(2):  # two parts, one after the other, the same instance
            done = subprocess.run([sys.executable, "-c", child, address], cwd=ROOT,
                                  capture_output=True, text=True, timeout=180, check=False)
            assert done.returncode == 0, done.stderr
            assert done.stdout.split() == [address, str(available_cores())]
