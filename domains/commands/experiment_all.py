"""``kbsdm experiment all``: every table of the README's Results section, in one command.

The headline runs of the dissertation's experiments, at the trial counts and
budgets the README and ``docs/experiments/`` quote, one after the other:

* LCORPP on the real trajectories, full and quarter tracks (``intention``);
* object-property identification on Sinapov14 (two and three properties)
  and Thomason16 (``objects``);
* SARP object search, Table 8.1 (``search``) and Fig. 8.5's extra objects
  (``search-scaling``);
* the dual-track dialog agent, offline policies at |KB| = 17, 26, 37 and
  the online planner at 65 and 101 (``dialog``).

Each runs as its own ``kbsdm experiment ...`` process (a failing run is
reported and the others go on), with ``--json`` records written to
``OUT/NAME.jsonl`` (replaced only when the part succeeds: a failed or
interrupted part leaves an earlier run's file as it was), its figures to
``OUT/NAME/`` and its solved policies cached in ``OUT/policies/NAME/`` (a
second run reuses them; the work clock makes a fresh solve give the same
policy anyway).  The summary tables go to ``OUT/summary.md`` and to the
screen.  The full set took about 22 minutes on
the 2-core development container with ``--jobs auto`` (24 Dec 2026; about 10
CPU minutes more since the LSTM trains with oneDNN off; ``--jobs``
is passed to the parts that solve or simulate in worker processes and
changes no number); ``--scale 0.05`` runs every part small for a look,
``--only`` a few of the parts, ``--dry-run`` prints the commands.  Where a
small ``--scale`` leaves a part fewer trials than its ``--batches`` (the
online dialog run's 5), the batches are capped at the trial count (left out
below 2 trials: one batch has no standard deviation); nothing else in the
command changes.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from domains import SHARED_DATA
from domains.commands.options import add_cluster_option, jobs_count
from engine.commands._options import choice_list, output_folder, positive_float, seed

__all__ = ["PARTS", "Part", "add_arguments", "commands", "run_experiment"]


@dataclass(frozen=True)
class Part:
    """One headline run: ``kbsdm experiment`` + ``args`` at ``trials`` trials."""

    name: str
    experiment: str
    trials: int
    args: tuple[str, ...]
    #: what the run's ``--data`` is: the data root, its ``mpi`` folder, or none
    data: str | None = None
    #: whether the experiment caches solved policies (``--policies DIR``)
    policies: bool = False
    #: the metrics the summary table shows
    metrics: tuple[str, ...] = ()
    #: whether the experiment solves its models in worker processes (``--jobs N``)
    jobs: bool = False


#: The README's Results, in its order (commands as quoted there and in docs/experiments/).
PARTS: tuple[Part, ...] = (
    Part("intention", "intention", 5000, ("--knowledge", "high", "medium", "low"),
         data="root", metrics=("f1", "cost")),
    Part("intention-quarter", "intention", 5000,
         ("--knowledge", "high", "medium", "low", "--partial", "0.25"),
         data="root", metrics=("f1", "cost")),
    Part("objects-sinapov14-2", "objects", 400, ("--dataset", "sinapov14", "--properties", "2"),
         data="mpi", metrics=("accuracy", "cost", "reward"), jobs=True),
    Part("objects-sinapov14-3", "objects", 400, ("--dataset", "sinapov14", "--properties", "3"),
         data="mpi", metrics=("accuracy", "cost", "reward"), jobs=True),
    Part("objects-thomason16", "objects", 100, ("--dataset", "thomason16",),
         data="mpi", metrics=("accuracy", "cost", "reward"), jobs=True),
    Part("search", "search", 1500, ("--timeout", "30"), data="root", policies=True,
         metrics=("cost", "success"), jobs=True),
    Part("search-scaling", "search", 1500, ("--timeout", "30", "--extra-objects", "1,2,3"),
         data="root", policies=True, metrics=("cost", "success"), jobs=True),
    Part("dialog", "dialog", 3000, ("--kb-sizes", "17,26,37", "--timeout", "60"),
         policies=True, metrics=("f1", "success", "reward"), jobs=True),
    Part("dialog-online", "dialog", 500,
         ("--kb-sizes", "65,101", "--planner", "online", "--batches", "5"),
         metrics=("f1", "success", "reward")),
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=seed, default=0, help="random seed of every run (default 0)")
    p.add_argument("--out", type=output_folder, default="out/results", metavar="DIR",
                   help="folder for records, figures, policies and summary (default out/results)")
    p.add_argument("--data", default=None, metavar="DIR",
                   help="the shared data folder (default ../shared/data)")
    p.add_argument("--scale", type=_scale, default=1.0,
                   help="multiply every run's trials (default 1: the README's counts; a "
                   f"part's --batches is capped at its trials, nothing else changes; at most "
                   f"{MAX_SCALE:g})")
    p.add_argument("--only", type=choice_list([x.name for x in PARTS], what="part"),
                   default=None, metavar="NAMES",
                   help="comma-separated parts to run: " + ", ".join(x.name for x in PARTS))
    p.add_argument("--jobs", "-j", type=jobs_count, default=1, metavar="N",
                   help="worker processes for the solves of the parts that take --jobs, "
                   "or `auto` for one per core (default 1; the numbers do not change)")
    add_cluster_option(p)
    p.add_argument("--dry-run", action="store_true",
                   help="print the commands and run nothing")
    p.set_defaults(_parser=p)


def _selected(only: list[str] | None) -> list[Part]:
    """The parts ``--only`` names (checked by its type), in the README's order."""
    if not only:
        return list(PARTS)
    return [x for x in PARTS if x.name in only]


#: The largest ``--scale``: 100 times the README's trials is days of work on a
#: workstation (``--scale 1e300`` was taken, a 300-digit --trials; QA 23).
MAX_SCALE = 100.0


def _scale(text: str) -> float:
    """An argparse type for ``--scale``: greater than 0, at most :data:`MAX_SCALE`."""
    value = positive_float(text)
    if value > MAX_SCALE:
        raise argparse.ArgumentTypeError(
            f"must be at most {MAX_SCALE:g} (100 times the README's trials), got {text}")
    return value


def commands(parts: list[Part], *, seed: int, out: Path, data: Path | None,
             scale: float, jobs: int | str = 1, cluster: str | None = None
             ) -> list[tuple[Part, list[str]]]:
    """The ``kbsdm`` argument lists of ``parts`` (without the program name)."""
    if not scale > 0:
        from engine.errors import EngineError

        raise EngineError(f"--scale must be positive, actual {scale}")
    runs = []
    for part in parts:
        trials = max(1, round(part.trials * scale))
        argv = ["experiment", part.experiment, "--trials", str(trials), "--seed", str(seed),
                *_batches_at_most(part.args, trials), "--json", "--plot", str(out / part.name)]
        if part.data is not None and data is not None:
            argv += ["--data", str(data / "mpi" if part.data == "mpi" else data)]
        if part.policies:
            argv += ["--policies", str(out / "policies" / part.name)]
        if part.experiment == "intention":
            # (the LSTM folds and generated rules under --out too, not the checkout's
            # out/cache/intention, which every run rewrote whatever --out said; QA 23)
            argv += ["--cache", str(out / "cache" / "intention")]
        if part.jobs and jobs != 1:
            argv += ["--jobs", str(jobs)]
        if part.jobs and cluster:
            argv += ["--cluster", cluster]
        runs.append((part, argv))
    return runs


def _batches_at_most(args: tuple[str, ...], trials: int) -> list[str]:
    """``args`` with ``--batches K`` capped at ``trials`` (a small ``--scale``):
    the batches cannot outnumber the trials, and one batch has no standard
    deviation, so below 2 trials ``--batches`` is left out.  Nothing else
    changes."""
    out = list(args)
    if "--batches" in out:
        i = out.index("--batches")
        k = min(int(out[i + 1]), trials)
        out[i:i + 2] = ["--batches", str(k)] if k >= 2 else []
    return out


def _same_code_env() -> dict[str, str]:
    """The environment of a run: its ``engine`` is this process's (``-P`` keeps the
    working directory, perhaps another checkout, off the module path)."""
    import engine

    root = str(Path(engine.__file__).resolve().parents[1])
    old = os.environ.get("PYTHONPATH")
    return {**os.environ, "PYTHONPATH": root + (os.pathsep + old if old else "")}


def _records(path: Path) -> list[dict[str, Any]]:
    """The part's records file, one JSON object a line.

    Raises
    ------
    ValueError
        A line is not a JSON object (a file another process also wrote into;
        the run treats the part as failed instead of saving it, QA 23).
    """
    records = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}:{n}: not a JSON record ({exc.msg})") from None
        if not isinstance(record, dict) or not isinstance(record.get("metrics"), dict):
            raise ValueError(f"{path}:{n}: not a record (no metrics)")
        records.append(record)
    return records


def _summary(part: Part, records: list[dict[str, Any]]) -> list[str]:
    from domains.records import format_table

    present = [m for m in part.metrics if any(m in r["metrics"] for r in records)]
    if not present:  # (metrics named otherwise: show what there is)
        present = sorted({m for r in records for m in r["metrics"]})
    return format_table(records, present)


def data_problem(parts: list[Part], data: Path | None) -> str | None:
    """Why the data folder cannot serve ``parts`` (a usage error, found before the
    first part runs), or None: it must be a folder, with ``mpi/`` in it for the
    objects parts.  Parts that read no data (dialog) need none."""
    needs = [p for p in parts if p.data is not None]
    if not needs:
        return None
    root = data if data is not None else SHARED_DATA
    if not root.is_dir():
        what = "not a folder" if root.exists() else "no such data folder"
        default = "" if data is not None else " (the default; give --data DIR)"
        which = (f"the part {needs[0].name} reads it" if len(needs) == 1 else
                 f"the parts {', '.join(p.name for p in needs)} read it")
        return f"argument --data: {what}: {root}{default}; {which} (or leave them out with --only)"
    mpi = [p.name for p in needs if p.data == "mpi"]
    if mpi and not (root / "mpi").is_dir():
        return (f"argument --data: {root} has no mpi/ folder, which the "
                f"part{'s' if len(mpi) > 1 else ''} {', '.join(mpi)} "
                f"read{'' if len(mpi) > 1 else 's'} (or leave them out with --only)")
    return None


def run_experiment(args: argparse.Namespace) -> int:
    out = Path(args.out)
    data = Path(args.data) if args.data else None
    parts = _selected(args.only)
    problem = data_problem(parts, data)
    if problem is not None:
        parser = getattr(args, "_parser", None)
        if parser is None:  # (called without the command line)
            from engine.errors import EngineError

            raise EngineError(problem)
        parser.error(problem)
    if args.dry_run:
        for _, argv in commands(parts, seed=args.seed, out=out, data=data, scale=args.scale,
                                jobs=args.jobs, cluster=args.cluster):
            print(shlex.join(["kbsdm", *argv]))
        return 0
    with contextlib.ExitStack() as stack:
        cluster = args.cluster
        if cluster == "local" and any(p.jobs for p in parts):
            # one Ray instance for every part, joined by its address (each part
            # started and stopped one of its own)
            from planners.solvers.parallel import shared_local_cluster

            cluster = stack.enter_context(shared_local_cluster())
            print(f"a local Ray instance at {cluster} for the runs' workers", file=sys.stderr)
        runs = commands(parts, seed=args.seed, out=out, data=data, scale=args.scale,
                        jobs=args.jobs, cluster=cluster)
        return _run_all(runs, out, args)


def _run_all(runs: list[tuple[Part, list[str]]], out: Path, args: argparse.Namespace) -> int:
    """Run each part's command in a process of its own; write the summary as they end.

    A part's records go to ``OUT/NAME.jsonl.tmp``, renamed to ``OUT/NAME.jsonl``
    only when the part succeeds: a failed or interrupted part leaves the
    previous run's records (if any) as they were, and the summary says so.
    """
    out.mkdir(parents=True, exist_ok=True)
    with _only_run_in(out), _interrupt_on_sigterm():
        return _run_parts(runs, out, args)


@contextlib.contextmanager
def _only_run_in(out: Path) -> Iterator[None]:
    """Hold ``OUT/.experiment-all.lock`` for the whole run: a second ``experiment
    all`` on the same folder is an error at once.  (Two runs with other seeds
    wrote one another's records under the same names: one reported success with
    the other's dialog records, the other failed; QA 21.)"""
    from filelock import FileLock, Timeout

    from engine.errors import EngineError

    lock = FileLock(str(out / ".experiment-all.lock"))
    try:
        lock.acquire(timeout=0)
    except Timeout:
        raise EngineError(
            f"another `kbsdm experiment all` is writing to {out}",
            hint="wait for it to end, or give this run another --out",
        ) from None
    try:
        yield
    finally:
        lock.release()


def _run_parts(runs: list[tuple[Part, list[str]]], out: Path, args: argparse.Namespace) -> int:
    summary = [f"# kbsdm experiment all (seed {args.seed}, scale {args.scale:g})", ""]
    failed = []
    current: Part | None = None  # the part running now
    i = 0
    try:
        for i, (part, argv) in enumerate(runs, 1):
            current = part
            line = shlex.join(["kbsdm", *argv])
            print(f"[{i}/{len(runs)}] {line}", file=sys.stderr, flush=True)
            records = out / f"{part.name}.jsonl"
            t0 = time.perf_counter()
            try:
                (out / part.name).mkdir(parents=True, exist_ok=True)
                if part.policies:
                    (out / "policies" / part.name).mkdir(parents=True, exist_ok=True)
            except OSError as exc:  # (a file where a folder goes: this part fails, not the run)
                from engine.cli import os_error_message

                rc, got, why = 1, None, f"not run: {os_error_message(exc)}"
            else:
                rc, got, why = _run_part(argv, records)
            wall = time.perf_counter() - t0
            summary += [f"## {part.name}", "", f"`{line}` ({wall / 60:.1f} min wall)", ""]
            if rc != 0 or got is None:
                failed.append(part.name)
                why = why or f"failed with exit status {rc}"
                summary += [f"{why}; no records written" + _earlier(records), ""]
                print(f"  {part.name}: {why}", file=sys.stderr)
            else:
                table = _summary(part, got)
                summary += ["```", *table, "```", ""]
                print("\n".join(table) + "\n", flush=True)
            # after every part, so that an interrupted run keeps the tables it made
            rest = [p.name for p, _ in runs[i:]]
            _write_summary(out, summary + ([f"not run yet: {', '.join(rest)}", ""] if rest else []))
            current = None
    except KeyboardInterrupt:
        lines = list(summary)
        if current is not None:
            lines += [f"## {current.name}", "", "interrupted; no records written"
                      + _earlier(out / f"{current.name}.jsonl"), ""]
        rest = [p.name for p, _ in runs[i:]]
        _write_summary(out, lines + ([f"not run: {', '.join(rest)}", ""] if rest else []))
        raise
    print(f"records, figures and policies in {out}/; the tables in {out / 'summary.md'}",
          file=sys.stderr)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def _run_part(argv: list[str], records: Path
              ) -> tuple[int, list[dict[str, Any]] | None, str | None]:
    """Run one part with its ``--json`` records going to ``records``.

    Returns ``(exit status, records, why not)``: the file is replaced only
    when the part exits with status 0 and every line is a record (written to
    a temporary file of this process first, removed on failure or
    interruption).  An interruption of this process (Ctrl-C, or SIGTERM, see
    :func:`_interrupt_on_sigterm`) stops the part too: a part left running
    had gone on writing into the next run's file (QA 23).
    """
    tmp = records.with_name(f"{records.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("w") as fh:
            proc = subprocess.Popen([sys.executable, "-P", "-m", "engine", *argv], stdout=fh,
                                    env=_same_code_env())
            try:
                rc = proc.wait()
            except BaseException as exc:
                _stop(proc, reached=isinstance(exc, KeyboardInterrupt)
                      and not isinstance(exc, _Terminated))
                raise
        if rc != 0:
            return rc, None, None
        try:
            got = _records(tmp)
        except ValueError as exc:
            return rc, None, f"wrote no valid records ({exc})"
        try:
            os.replace(tmp, records)
        except OSError as exc:  # (a folder where the file goes: the part fails, the run goes on)
            from engine.cli import os_error_message

            return rc, None, f"records not saved: {os_error_message(exc)}"
        return rc, got, None
    finally:
        tmp.unlink(missing_ok=True)


def _stop(proc: subprocess.Popen[bytes], *, reached: bool) -> None:
    """End a part this run is leaving: ``reached`` (Ctrl-C at the terminal, which
    the part's process group got too) gives it 5 s to stop on its own, with its
    own message; then SIGTERM, then after 10 s SIGKILL."""
    for signal_it, wait in ((None, 5.0 if reached else 0.0), (proc.terminate, 10.0),
                            (proc.kill, None)):
        if signal_it is not None:
            signal_it()
        try:
            proc.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled as Ctrl-C is: the part stopped, the summary says so."""


@contextlib.contextmanager
def _interrupt_on_sigterm() -> Iterator[None]:
    """Turn SIGTERM into :class:`_Terminated` while the parts run (main thread only).

    Killed by the default action, the run left its part running, released
    its lock, and the next run on the folder wrote beside the orphan (QA 23).
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def on_term(_signum: int, _frame: Any) -> None:
        raise _Terminated()

    old = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _earlier(records: Path) -> str:
    """The summary's note on a failed part's records file: an earlier run's, if any."""
    if records.is_file():
        return f" ({records} is an earlier run's, left as it was)"
    return ""


def _write_summary(out: Path, lines: list[str]) -> None:
    """``OUT/summary.md``, replaced whole (a reader never sees half of it)."""
    path = out / "summary.md"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines))
    os.replace(tmp, path)
