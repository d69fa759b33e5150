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
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from multiprocessing.pool import Pool
from typing import Any, NamedTuple

from engine.errors import SolverError
from engine.model import POMDP
from planners.solvers.base import SolveResult

__all__ = ["Solved", "available_cores", "imap_solve", "resolve_jobs", "solve_many", "worker_pool"]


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
    """``jobs`` as a worker count: ``None`` or ``1`` is one, ``"auto"`` or ``0`` every core."""
    if jobs is None:
        return 1
    if isinstance(jobs, str):
        if jobs.strip().lower() == "auto":
            return available_cores()
        try:
            jobs = int(jobs)
        except ValueError:
            raise SolverError(f"jobs must be a positive integer or `auto`, actual `{jobs}`") from None
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 0:
        raise SolverError(f"jobs must be a positive integer or `auto`, actual `{jobs}`")
    return available_cores() if jobs == 0 else jobs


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


@contextmanager
def worker_pool(
    jobs: int, initializer: Callable[..., None] | None = None, initargs: tuple = ()
) -> Iterator[Pool]:
    """``jobs`` spawned worker processes, each started as every kbsdm worker is.

    Each runs BLAS on one thread and leaves Ctrl-C to the parent, then calls
    ``initializer(*initargs)`` (a module-level function: it is pickled).
    Leaving the block, normally or by an error, Ctrl-C or an abandoned
    iterator, terminates the workers.
    """
    pool = multiprocessing.get_context("spawn").Pool(
        jobs, initializer=_start_worker, initargs=(initializer, initargs)
    )
    try:
        yield pool
    finally:
        pool.terminate()
        pool.join()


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
