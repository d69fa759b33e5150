"""Solving several models at once, one worker process per core.

The experiments solve many independent models (one per query of the
object-property experiment, one per scaling level of the search
experiment, ...), and those solves are most of their time.  A solve on the
deterministic work clock (``clock="work"``) depends only on the model and
its settings, and runs BLAS on one thread, so solving in worker processes
gives the same policies, bit for bit, in any order and with any number of
workers.  Results come back in the order of the models.

Workers are started with ``spawn`` (no ``fork`` of a process that may hold
clingo, ProbLog or torch threads) and each runs BLAS on one thread, so
``jobs`` workers use ``jobs`` cores.  ``jobs=1`` solves in this process,
one model at a time as the results are asked for: the same code path as
calling :func:`planners.solvers.solve` in a loop.

Where one machine is not enough, :func:`use_cluster` runs the same worker
pools on a Ray cluster instead (Ray's ``multiprocessing.Pool``: the same
tasks, results in the same order, so the same numbers); ``jobs="auto"``
is then every CPU of the cluster.  Ray is optional (``pip install
'kbsdm[cluster]'``) and imported only there.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any, NamedTuple, Protocol

from engine.errors import SolverError
from engine.model import POMDP
from planners.solvers.base import SolveResult

__all__ = ["Solved", "WorkerPool", "available_cores", "cluster_cpus", "imap_solve", "resolve_jobs",
           "shared_local_cluster", "solve_many", "use_cluster", "worker_pool"]


class Solved(NamedTuple):
    """One model's solve: the result and the wall seconds it took in its process."""

    result: SolveResult
    seconds: float


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity, else the CPU count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # (not on Linux)
        return max(1, os.cpu_count() or 1)


def resolve_jobs(jobs: int | str | None) -> int:
    """``jobs`` as a worker count: ``None`` or ``1`` is one, ``"auto"`` or ``0`` every core
    (every CPU of the cluster inside :func:`use_cluster`)."""
    if jobs is None:
        return 1
    if isinstance(jobs, str):
        if jobs.strip().lower() == "auto":
            return cluster_cpus() if _CLUSTER else available_cores()
        try:
            jobs = int(jobs)
        except ValueError:
            raise SolverError(f"jobs must be a positive integer or `auto`, actual `{jobs}`") from None
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 0:
        raise SolverError(f"jobs must be a positive integer or `auto`, actual `{jobs}`")
    if jobs == 0:
        return cluster_cpus() if _CLUSTER else available_cores()
    return jobs


def _timed_solve(model: POMDP, solver: str, settings: dict[str, Any]) -> Solved:
    from planners.solvers import solve

    start = time.perf_counter()
    result = solve(model, solver, **settings)
    return Solved(result, time.perf_counter() - start)


def _start_worker(initializer: Callable[..., None] | None, initargs: tuple) -> None:
    # Ctrl-C reaches every process of the terminal's group: the parent stops
    # the pool, and a worker must not print its own traceback meanwhile.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    global _BLAS_LIMIT
    try:
        from threadpoolctl import threadpool_limits

        _BLAS_LIMIT = threadpool_limits(1)  # jobs workers, jobs cores
    except ImportError:  # pragma: no cover - a declared dependency
        pass
    if initializer is not None:
        initializer(*initargs)


_BLAS_LIMIT: Any = None


class WorkerPool(Protocol):
    """What :func:`worker_pool` yields: ordered ``imap`` over worker processes."""

    def imap(self, func: Callable[[Any], Any], iterable: Iterable[Any],
             chunksize: int = 1) -> Iterator[Any]: ...


@contextmanager
def worker_pool(
    jobs: int, initializer: Callable[..., None] | None = None, initargs: tuple = ()
) -> Iterator[WorkerPool]:
    """``jobs`` spawned worker processes, each started as every kbsdm worker is.

    Each runs BLAS on one thread and leaves Ctrl-C to the parent, then calls
    ``initializer(*initargs)`` (a module-level function: it is pickled).
    ``pool.imap(func, items)`` yields ``func(item)`` in the order of the
    items, raising a task's error as the task raised it, and a
    :class:`~engine.errors.SolverError` if a worker dies (killed by the
    system, out of memory) instead of waiting for it.  Leaving the block,
    normally or by an error, Ctrl-C or an abandoned iterator, terminates the
    workers.  Inside :func:`use_cluster` the workers are Ray actors on the
    cluster's nodes, started the same way.
    """
    pool: _RayPool | _ProcessPool
    if _CLUSTER:
        pool = _RayPool(jobs, initializer, initargs)
    else:
        pool = _ProcessPool(jobs, initializer, initargs)
    try:
        yield pool
    finally:
        pool.terminate()
        pool.join()


class _ProcessPool:
    """Spawned worker processes (``multiprocessing.Pool``) that notice a dead worker.

    When a worker dies (killed by the system, out of memory), the pool
    starts another and would wait for ever for the lost task; :meth:`imap`
    looks at the workers each second it waits and raises instead.  The
    workers start without the caller's ``__main__`` (:func:`_main_not_rerun`).
    """

    def __init__(self, jobs: int, initializer: Callable[..., None] | None, initargs: tuple) -> None:
        self._jobs = jobs
        with _main_not_rerun():
            self._pool = multiprocessing.get_context("spawn").Pool(
                jobs, initializer=_start_worker, initargs=(initializer, initargs)
            )
        # (the pool's own list of its processes: the only handle on them;
        # it has been Pool._pool since Python 2.6)
        self._started = list(getattr(self._pool, "_pool", []))

    def imap(self, func: Callable[[Any], Any], iterable: Iterable[Any],
             chunksize: int = 1) -> Iterator[Any]:
        results = self._pool.imap(func, iterable, chunksize=chunksize)
        while True:
            try:
                yield results.next(timeout=WATCH_SECONDS)
            except StopIteration:
                return
            except multiprocessing.TimeoutError:
                self._check_workers()

    def _check_workers(self) -> None:
        dead = [p for p in self._started if p.exitcode is not None]
        if not dead:
            return
        codes = ", ".join(str(p.exitcode) for p in dead)
        raise SolverError(
            f"a worker process died (exit status {codes}) before its task was done",
            hint="the system may have stopped it for memory (a negative status is the signal "
            f"that ended it); try fewer workers than {self._jobs}, or --jobs 1",
        )

    def terminate(self) -> None:
        self._pool.terminate()

    def join(self) -> None:
        self._pool.join()


#: How often (seconds) a waiting :meth:`_ProcessPool.imap` checks that its workers live.
WATCH_SECONDS = 1.0


@contextmanager
def _main_not_rerun() -> Iterator[None]:
    """Start spawned workers without re-running the caller's ``__main__``.

    ``spawn`` normally re-imports the parent's main script in every worker,
    so a script that calls :func:`solve_many` at its top level, without an
    ``if __name__ == "__main__":`` guard, runs again in each worker, whose
    own pool start then fails in bootstrapping; ``multiprocessing.Pool``
    replaced the dead worker, and the parent waited forever (a script read
    from standard input, ``python - < run.py``, failed the same way).
    kbsdm's workers need nothing from ``__main__``: their tasks and
    initializers are functions of kbsdm's modules, pickled by name.  So
    while the workers start (in this thread, as the first tasks are handed
    out) the main module is a bare stand-in, which gives the workers no main
    script to run.
    """
    import sys
    import types

    main = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if main is not None:
            sys.modules["__main__"] = main


#: The Ray cluster the worker pools run on (see :func:`use_cluster`), "" for none.
_CLUSTER = ""


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise SolverError(
            "running workers on a cluster needs Ray, which is not installed",
            hint="pip install 'kbsdm[cluster]' (or pip install ray), then try again",
        ) from None
    return ray


def cluster_cpus() -> int:
    """The CPUs of the Ray cluster the worker pools run on (inside :func:`use_cluster`)."""
    if not _CLUSTER:
        raise SolverError("no cluster: cluster_cpus() is for use inside use_cluster()")
    cpus = int(_import_ray().cluster_resources().get("CPU", 0))
    if cpus < 1:
        raise SolverError(
            f"the Ray cluster at `{_CLUSTER}` has no CPUs (yet)",
            hint="start a worker node with CPUs (`ray start --address HEAD`), or wait for one to join",
        )
    return cpus


def _ship_dir() -> str:
    """The checkout that holds this kbsdm (the folder of ``engine/``, ``planners/``, ``kb/``)."""
    from pathlib import Path

    return str(Path(__file__).resolve().parents[2])


@contextmanager
def use_cluster(address: str | None) -> Iterator[str]:
    """Run the worker pools opened in this block on a Ray cluster; yields its address.

    ``address``: ``"local"`` starts a Ray instance on this machine for the
    block (one CPU per core); ``"auto"`` joins the cluster Ray finds
    (``RAY_ADDRESS``, or one started with ``ray start --head`` here);
    ``HOST:PORT`` or ``ray://HOST:PORT`` joins that one.  When joining, this
    checkout (code and ``kb/``, without what ``.gitignore`` leaves out) is
    shipped as the workers' working directory, so every node runs this
    process's kbsdm; each node needs kbsdm's dependencies installed (the
    same versions as here: the work clock's numbers are the same on every
    machine only with the same numpy, scipy and BLAS).  ``None`` or ``""``:
    no cluster (a plain block).  The connection is closed on leaving.
    """
    global _CLUSTER
    if not address:
        yield ""
        return
    if _CLUSTER:
        raise SolverError(f"already running on the cluster at {_CLUSTER}")
    ray = _import_ray()
    form = address.strip()
    kwargs: dict[str, Any] = dict(include_dashboard=False, log_to_driver=False,
                                  configure_logging=False)
    if form == "local":  # (a new instance even where one is running)
        kwargs.update(address="local", num_cpus=available_cores())
    else:
        kwargs.update(address=form, runtime_env={"working_dir": _ship_dir()})
    if ray.is_initialized():
        raise SolverError("Ray is already connected in this process",
                          hint="call ray.shutdown() first, or run the pools outside use_cluster()")
    if form != "local":
        _check_reachable(_find_auto() if form == "auto" else form, form)
    import logging

    # (Ray's note that .git and .venv stay out of the shipped checkout: as meant)
    packing = logging.getLogger("ray._private.worker")
    quiet = _DropMessage("is now ignored by default when packaging the working directory")
    packing.addFilter(quiet)
    try:
        ray.init(**kwargs)
    except (ConnectionError, ValueError, RuntimeError) as err:
        raise SolverError(
            f"cannot reach the Ray cluster at `{form}`: {str(err).splitlines()[0]}",
            hint="`--cluster local` starts one on this machine; `ray start --head` starts one "
            "that `--cluster auto` joins; or give the head node as HOST:PORT",
        ) from None
    finally:
        packing.removeFilter(quiet)
    _CLUSTER = form
    try:
        yield form
    finally:
        _CLUSTER = ""
        ray.shutdown()


@contextmanager
def shared_local_cluster() -> Iterator[str]:
    """A Ray instance on this machine for other processes to join; yields its HOST:PORT.

    ``kbsdm experiment all --cluster local`` runs each part in a process of its
    own; each would start (and stop) a Ray instance of its own with
    ``use_cluster("local")``.  This one lives for the whole block instead, and
    the parts join it by its address (one CPU per core, as ``local`` gives).
    """
    ray = _import_ray()
    if ray.is_initialized():
        raise SolverError("Ray is already connected in this process",
                          hint="call ray.shutdown() first")
    ray.init(address="local", num_cpus=available_cores(), include_dashboard=False,
             log_to_driver=False, configure_logging=False)
    try:
        yield str(ray.get_runtime_context().gcs_address)
    finally:
        ray.shutdown()


class _DropMessage:
    """A logging filter that drops the records whose message holds ``text``."""

    def __init__(self, text: str) -> None:
        self.text = text

    def filter(self, record: Any) -> bool:
        return self.text not in str(record.msg)


def _find_auto() -> str:
    """The address ``auto`` stands for: ``RAY_ADDRESS``, else the last ``ray start`` here."""
    try:
        from ray._private.services import canonicalize_bootstrap_address
    except ImportError:  # pragma: no cover - (another Ray layout: leave it to ray.init)
        return ""
    try:
        found = canonicalize_bootstrap_address("auto")
    except (ConnectionError, ValueError):  # (Ray's message names its own flags)
        found = None
    if not found:
        raise SolverError(
            "no running Ray cluster found for `--cluster auto`: RAY_ADDRESS is not set "
            "and no `ray start` ran on this machine",
            hint="start one with `ray start --head` (or set RAY_ADDRESS to its head node), "
            "or use `--cluster local` to start Ray for this run only",
        )
    return str(found)


def _check_reachable(address: str, given: str, seconds: float = 5.0) -> None:
    """Refuse at once a head node that does not answer (Ray itself would wait for minutes).

    ``address``: HOST:PORT or ray://HOST:PORT ("" to skip); ``given``: as the user wrote it.
    """
    import socket

    if not address:
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=seconds):
            pass
    except (OSError, ValueError) as err:
        where = f"`{given}`" + (f" ({address})" if address != given else "")
        raise SolverError(
            f"cannot reach the Ray cluster at {where}: {err}",
            hint="start its head with `ray start --head` (it prints the address), "
            "or use `--cluster local` to start Ray on this machine",
        ) from None


class _RayPool:
    """A worker pool of Ray actors with the interface :func:`worker_pool` yields.

    Ray's ``multiprocessing.Pool`` runs the same tasks with the same
    initializer; its ``imap`` hands a task's error back as a value
    (``PoolTaskError``), which is raised here as the error the task raised,
    and a dead actor's task as Ray's error, raised here as a SolverError.
    Its actors reserve no CPU by default, so Ray may put them all on one
    node, the head's included (kept free with ``ray start --head
    --num-cpus 0``); here each reserves one, so they spread over the nodes
    that have CPUs, one worker per CPU at most (more are refused: Ray would
    refuse them too, with a traceback).
    """

    def __init__(self, jobs: int, initializer: Callable[..., None] | None, initargs: tuple) -> None:
        from ray.util.multiprocessing import Pool as RayPool

        cpus = cluster_cpus()
        if jobs > cpus:
            raise SolverError(
                f"{jobs} workers asked for on a Ray cluster of {cpus} CPUs",
                hint=f"use --jobs auto (one worker per CPU of the cluster) or at most {cpus}",
            )
        self._pool = RayPool(processes=jobs, initializer=_start_worker,
                             initargs=(initializer, initargs),
                             ray_remote_args={"num_cpus": 1})

    def imap(self, func: Callable[[Any], Any], iterable: Any, chunksize: int = 1) -> Iterator[Any]:
        from ray.exceptions import RayError, RayTaskError
        from ray.util.multiprocessing.pool import PoolTaskError

        for got in self._pool.imap(func, iterable, chunksize=chunksize):
            if isinstance(got, PoolTaskError):
                raise got.underlying
            if isinstance(got, RayTaskError):  # (Ray could not run the task: its own error)
                lines = [x.strip() for x in str(got).splitlines() if x.strip(" ^")]
                raise SolverError(
                    f"a task could not run on the Ray cluster: {lines[-1] if lines else type(got).__name__}",
                    hint="the workers run the checkout shipped from here: what they run must "
                    "be importable there (a function of a module of this checkout, or of "
                    "the script that is running)",
                )
            if isinstance(got, RayError):  # (a dead actor's task comes back as its error)
                why = str(got).strip().splitlines()
                raise SolverError(
                    f"a worker on the Ray cluster died before its task was done: "
                    f"{type(got).__name__}" + (f" ({why[0]})" if why else ""),
                    hint="the node may have stopped it for memory; try fewer workers, "
                    "or --jobs 1 (Ray's log on the node names the cause)",
                )
            yield got

    def terminate(self) -> None:
        self._pool.terminate()

    def join(self) -> None:
        self._pool.join()


def _work(task: tuple[POMDP, str, dict[str, Any]]) -> Solved:
    return _timed_solve(*task)


def imap_solve(
    models: Sequence[POMDP],
    solver: str = "sarsop",
    *,
    jobs: int | str | None = 1,
    each: Sequence[Mapping[str, Any]] | None = None,
    **settings: Any,
) -> Iterator[Solved]:
    """Solve ``models`` with ``solver`` and ``settings`` (as :func:`~planners.solvers.solve`), in order.

    With ``jobs`` above one, ``min(jobs, len(models))`` worker processes
    solve them at once, and each result is yielded as soon as it and every
    earlier one are done.  An error of any solve is raised here (the other
    workers are stopped), and so is closing the iterator early.  A
    ``progress`` callback cannot run in a worker: it is refused with
    ``jobs`` above one.  Give ``clock="work"`` for results that do not
    depend on ``jobs`` or the machine's load.  ``each``: per-model settings
    (one mapping per model) over ``settings``.
    """
    if each is not None and len(each) != len(models):
        raise SolverError(f"{len(each)} per-model settings for {len(models)} models")
    tasks = [(m, solver, {**settings, **(each[i] if each is not None else {})})
             for i, m in enumerate(models)]
    n_jobs = min(resolve_jobs(jobs), max(1, len(models)))
    if n_jobs == 1:
        for task in tasks:
            yield _work(task)
        return
    if any(t[2].get("progress") is not None for t in tasks):
        raise SolverError("a progress callback runs in this process only: use jobs=1 with it")
    with worker_pool(n_jobs) as pool:
        yield from pool.imap(_work, tasks, chunksize=1)


def solve_many(
    models: Sequence[POMDP],
    solver: str = "sarsop",
    *,
    jobs: int | str | None = 1,
    each: Sequence[Mapping[str, Any]] | None = None,
    **settings: Any,
) -> list[Solved]:
    """:func:`imap_solve` collected into a list (in the order of ``models``)."""
    return list(imap_solve(models, solver, jobs=jobs, each=each, **settings))
