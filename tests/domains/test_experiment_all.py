"""``kbsdm experiment all``: the README's headline runs, one command."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

from domains.commands import experiment_all
from domains.commands.experiment_all import PARTS, Part, commands
from engine.cli import main
from engine.errors import EngineError

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT.parent / "shared" / "data"


def _popen_of(fake_call):
    """A stand-in for subprocess.Popen whose wait() is ``fake_call(argv, **kwargs)``
    (the part's exit status; it may write to ``stdout`` or raise)."""

    class FakePopen:
        def __init__(self, argv, **kwargs):
            self.argv, self.kwargs, self.stopped = argv, kwargs, False

        def wait(self, timeout=None):
            return 0 if self.stopped else fake_call(self.argv, **self.kwargs)

        def terminate(self):
            self.stopped = True

        kill = terminate

    return FakePopen


def _readme_commands() -> list[list[str]]:
    """The ``kbsdm experiment ...`` commands quoted in the README's Results section."""
    text = (ROOT / "README.md").read_text()
    results = text.split("## Results", 1)[1].split("\n## ", 1)[0]
    quoted = re.findall(r"`(kbsdm experiment [^`]+)`", results.replace("\n", " "))
    out = []
    for q in quoted:
        q = re.sub(r"\s+", " ", q)
        if "NAME" in q or q.split()[2] == "all":  # (the general form; this command itself)
            continue
        base = re.sub(r"\[([^\]]*)\]", "", q).split()  # the optional part left out
        out.append(base)
        for opt in re.findall(r"\[([^\]]*)\]", q):
            out.append(base + opt.split())
    return out


def test_every_readme_results_command_is_a_part() -> None:
    # each command the README quotes for a table is run by `all` with the same
    # options (and only --json, --plot, --data, --policies, --cache added)
    runs = [argv for _, argv in commands(list(PARTS), seed=0, out=Path("o"), data=None, scale=1)]
    added = {"--json", "--plot", "--policies", "--data", "--cache"}

    def core(argv: list[str]) -> list[str]:
        out, skip = [], False
        for tok in argv:
            if skip:
                skip = False
                continue
            if tok in added:
                skip = tok != "--json"
                continue
            out.append(tok)
        return out

    quoted = _readme_commands()
    assert len(quoted) >= 5  # intention (x2), objects, search, dialog
    for q in quoted:
        want = q[1:]  # without "kbsdm"
        assert any(sorted(core(r)) == sorted(want) for r in runs), shlex.join(q)


def test_scale_data_and_policies() -> None:
    runs = dict((p.name, argv) for p, argv in
                commands(list(PARTS), seed=3, out=Path("res"), data=Path("D"), scale=0.01))
    s = runs["search"]
    assert s[s.index("--trials") + 1] == "15" and s[s.index("--seed") + 1] == "3"
    assert s[s.index("--data") + 1] == "D" and s[s.index("--policies") + 1] == "res/policies/search"
    o = runs["objects-thomason16"]
    assert o[o.index("--data") + 1] == str(Path("D") / "mpi") and o[o.index("--trials") + 1] == "1"
    assert "--data" not in runs["dialog"] and "--policies" in runs["dialog"]
    with pytest.raises(EngineError, match="--scale must be positive"):
        commands(list(PARTS), seed=0, out=Path("o"), data=None, scale=0)


def test_jobs_go_to_the_parts_that_solve_in_workers() -> None:
    # `all --jobs N` passes --jobs to the objects and search runs only (their
    # solves run in N workers, the same numbers); N = 1 changes no command
    plain = dict((p.name, argv) for p, argv in
                 commands(list(PARTS), seed=0, out=Path("o"), data=None, scale=1))
    assert plain == dict((p.name, argv) for p, argv in
                         commands(list(PARTS), seed=0, out=Path("o"), data=None, scale=1, jobs=1))
    runs = dict((p.name, argv) for p, argv in
                commands(list(PARTS), seed=0, out=Path("o"), data=None, scale=1, jobs=3))
    takes = {p.name for p in PARTS if p.jobs}
    assert {"objects-thomason16", "search-scaling"} <= takes
    for name, argv in runs.items():
        if name in takes:
            assert argv[-2:] == ["--jobs", "3"] and argv[:-2] == plain[name]
        else:
            assert argv == plain[name]
    parser_runs = {p.name: argv for p, argv in commands(list(PARTS), seed=0, out=Path("o"),
                                                         data=None, scale=1, jobs=3)}
    from engine.cli import build_parser

    for name in takes:  # each such command parses
        assert build_parser().parse_args(parser_runs[name]).jobs == 3
    # `auto` and --cluster go on as given (the part resolves `auto` where it runs)
    runs = dict((p.name, argv) for p, argv in
                commands(list(PARTS), seed=0, out=Path("o"), data=None, scale=1, jobs="auto",
                         cluster="head.lab:6379"))
    for name, argv in runs.items():
        if name in takes:
            assert argv[-4:] == ["--jobs", "auto", "--cluster", "head.lab:6379"]
            args = build_parser().parse_args(argv)
            assert (args.jobs, args.cluster) == ("auto", "head.lab:6379")
        else:
            assert argv == plain[name]
    args = build_parser().parse_args(["experiment", "all", "-j", "auto", "--cluster", "auto"])
    assert (args.jobs, args.cluster) == ("auto", "auto")


def test_unknown_part_is_named(capsys) -> None:
    # a usage error (status 2), with the parts and the near miss named
    with pytest.raises(SystemExit) as stop:
        main(["experiment", "all", "--only", "serch", "--dry-run"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "unknown part `serch`; choose from intention," in err and "`search`" in err


def test_a_run_writes_records_and_a_summary_and_reports_a_failure(tmp_path, monkeypatch) -> None:
    if not (DATA / "sarp_scene_graphs").is_dir():
        pytest.skip("../shared/data is absent")
    parts = (
        Part("search", "search", 2, ("--timeout", "1", "--rooms", "kitchen"), data="root",
             policies=True, metrics=("cost", "success")),
        Part("broken", "search", 2, ("--rooms", "attic"), data="root"),
    )
    monkeypatch.setattr(experiment_all, "PARTS", parts)
    out = tmp_path / "res"
    rc = main(["experiment", "all", "--out", str(out), "--data", str(DATA)])
    assert rc == 1  # the broken part failed; the good one ran
    records = [json.loads(x) for x in (out / "search.jsonl").read_text().splitlines()]
    agents = {r["agent"] for r in records}
    assert {"sarp", "corpp", "uniform", "predefined"} <= agents
    assert all(r["metrics"]["cost"]["n"] == 2 for r in records if r["condition"]["room"] == "kitchen")
    summary = (out / "summary.md").read_text()
    assert "## search" in summary and "sarp" in summary
    assert "## broken" in summary and "failed with exit status" in summary
    assert any((out / "policies" / "search").iterdir())  # the solved policy, cached


def test_cluster_local_starts_one_instance_for_all_parts(tmp_path, monkeypatch) -> None:
    # each part ran `use_cluster("local")` in its own process: one Ray instance per part
    import contextlib

    import planners.solvers.parallel as parallel

    started = []

    @contextlib.contextmanager
    def fake_cluster():
        started.append(True)
        yield "10.0.0.1:6379"

    calls = []

    def fake_call(argv, **kwargs):
        calls.append(argv)
        return 1  # (a failed part: no records to summarise)

    monkeypatch.setattr(parallel, "shared_local_cluster", fake_cluster)
    monkeypatch.setattr(experiment_all.subprocess, "Popen", _popen_of(fake_call))
    (tmp_path / "data" / "mpi").mkdir(parents=True)  # (checked before the parts run)
    argv = ["experiment", "all", "--only", "objects-thomason16,search,dialog-online",
            "--jobs", "2", "--cluster", "local", "--out", str(tmp_path), "--scale", "0.01",
            "--data", str(tmp_path / "data")]
    assert main(argv) == 1
    assert started == [True] and len(calls) == 3
    for call in calls:
        if "--jobs" in call:
            assert call[call.index("--cluster") + 1] == "10.0.0.1:6379"
        else:  # (dialog-online takes no workers)
            assert "--cluster" not in call
    # --dry-run starts nothing and shows the command as given
    started.clear()
    assert main([*argv, "--dry-run"]) == 0
    assert started == []


def test_a_small_scale_caps_the_batches_at_the_trials() -> None:
    # (before: `--scale 0.001 --only dialog-online` ran `--trials 1 ... --batches 5`,
    # which failed after its solves)
    from domains.commands.experiment_dialog import usage_problem
    from engine.cli import build_parser

    def argv(scale: float) -> list[str]:
        ((_, out),) = commands([p for p in PARTS if p.name == "dialog-online"], seed=0,
                               out=Path("o"), data=None, scale=scale)
        return out

    full = argv(1)
    assert full[full.index("--batches") + 1] == "5"
    three = argv(0.006)  # 3 trials: 3 batches
    assert three[three.index("--trials") + 1] == "3" and three[three.index("--batches") + 1] == "3"
    one = argv(0.001)  # 1 trial: one batch has no spread, --batches left out
    assert one[one.index("--trials") + 1] == "1" and "--batches" not in one
    # nothing else changes
    assert [t for t in one if t not in ("--batches", "5", "--trials", "500", "1")] == [
        t for t in full if t not in ("--batches", "5", "--trials", "500", "1")]
    for cmd in (full, three, one):
        assert usage_problem(build_parser().parse_args(cmd)) is None


def _record(cost: float) -> str:
    return json.dumps({"agent": "sarp", "condition": {"room": "kitchen"},
                       "metrics": {"cost": {"mean": cost, "ci_low": cost - 1,
                                            "ci_high": cost + 1, "n": 2}}})


def test_a_failed_or_interrupted_rerun_keeps_the_earlier_records(tmp_path, monkeypatch) -> None:
    # (before: OUT/NAME.jsonl was opened with "w" before the part ran, so a
    # failed or interrupted rerun left it empty or half written beside the
    # earlier run's figures; now the records go to NAME.jsonl.tmp, renamed
    # only when the part succeeds)
    data = tmp_path / "data"
    data.mkdir()
    behaviour = {"rc": 0, "cost": 40.0}

    def fake_call(argv, *, stdout, **kwargs):
        stdout.write(_record(behaviour["cost"]) + "\n")
        stdout.flush()
        if behaviour["rc"] == "interrupt":
            raise KeyboardInterrupt
        return behaviour["rc"]

    monkeypatch.setattr(experiment_all.subprocess, "Popen", _popen_of(fake_call))
    out = tmp_path / "res"
    argv = ["experiment", "all", "--only", "search", "--out", str(out), "--data", str(data)]
    assert main(argv) == 0
    records = out / "search.jsonl"
    first = records.read_text()
    assert json.loads(first)["metrics"]["cost"]["mean"] == 40.0
    assert "40.000" in (out / "summary.md").read_text()
    # a failing rerun: the earlier records stay, no tmp file, the summary says so
    behaviour.update(rc=3, cost=99.0)
    assert main(argv) == 1
    assert records.read_text() == first
    # (and the run's hidden lock, .experiment-all.lock)
    assert sorted(p.name for p in out.iterdir() if p.is_file()) == [
        ".experiment-all.lock", "search.jsonl", "summary.md"]
    summary = (out / "summary.md").read_text()
    assert "failed with exit status 3; no records written" in summary
    assert "is an earlier run's" in summary and "99.000" not in summary
    # an interrupted rerun (Ctrl-C): the same
    behaviour.update(rc="interrupt")
    assert main(argv) == 130
    assert records.read_text() == first
    assert not list(out.glob("search.jsonl*.tmp"))
    assert "interrupted; no records written" in (out / "summary.md").read_text()
    # a failing first run writes no records file at all
    fresh = tmp_path / "fresh"
    behaviour.update(rc=1)
    assert main([*argv[:-4], "--out", str(fresh), "--data", str(data)]) == 1
    assert not (fresh / "search.jsonl").exists()
    assert "earlier run" not in (fresh / "summary.md").read_text()


def test_a_missing_data_folder_is_a_usage_error_before_any_part(tmp_path, monkeypatch,
                                                                 capsys) -> None:
    # (before: `--data /nonexistent --dry-run` returned 0, and without --dry-run
    # the dialog parts ran for minutes before each data part failed in turn)
    calls = []
    monkeypatch.setattr(experiment_all.subprocess, "Popen",
                        _popen_of(lambda argv, **kw: calls.append(argv) or 0))
    missing = tmp_path / "nonexistent"
    for extra in ([], ["--dry-run"]):
        with pytest.raises(SystemExit) as stop:
            main(["experiment", "all", "--data", str(missing), "--out", str(tmp_path / "o"),
                  *extra])
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert "no such data folder" in err and str(missing) in err
        assert "Traceback" not in err
    assert calls == [] and not (tmp_path / "o").exists()
    # the objects parts read DIR/mpi
    data = tmp_path / "data"
    data.mkdir()
    with pytest.raises(SystemExit) as stop:
        main(["experiment", "all", "--data", str(data), "--only", "objects-thomason16",
              "--dry-run"])
    assert stop.value.code == 2
    assert "has no mpi/ folder" in capsys.readouterr().err
    # parts that read no data run with any --data
    assert main(["experiment", "all", "--data", str(missing), "--only", "dialog-online",
                 "--dry-run"]) == 0
    # and a folder that is there is taken
    assert main(["experiment", "all", "--data", str(data), "--only", "search", "--dry-run"]) == 0


def test_a_second_run_on_the_same_folder_is_refused_while_one_runs(tmp_path, capsys) -> None:
    # QA 21: two runs with other seeds on one --out wrote one another's records
    # (one reported success with the other's); the folder is now locked
    from filelock import FileLock

    out = tmp_path / "res"
    out.mkdir()
    held = FileLock(str(out / ".experiment-all.lock"))
    with held:
        rc = main(["experiment", "all", "--out", str(out), "--only", "dialog",
                   "--scale", "0.05"])
    assert rc != 0
    err = capsys.readouterr().err
    assert f"another `kbsdm experiment all` is writing to {out}" in err
    assert not (out / "dialog.jsonl").exists()


def test_records_another_process_wrote_into_are_not_saved(tmp_path, monkeypatch) -> None:
    """QA 23: a killed run's part went on writing into `NAME.jsonl.tmp`, the next
    run reused that name and saved a line of the orphan's output as its records,
    then died of a JSONDecodeError traceback in the summary."""
    data = tmp_path / "data"
    data.mkdir()

    def fake_call(argv, *, stdout, **kwargs):
        stdout.write(_record(40.0) + "\n" + '{"agent": "sarp", "metr\n')
        return 0

    monkeypatch.setattr(experiment_all.subprocess, "Popen", _popen_of(fake_call))
    out = tmp_path / "res"
    assert main(["experiment", "all", "--only", "search", "--out", str(out),
                 "--data", str(data)]) == 1
    assert not (out / "search.jsonl").exists() and not list(out.glob("*.tmp"))
    assert "wrote no valid records (" in (out / "summary.md").read_text()
    # and a folder where the records go: the part fails, the run reports it
    (out / "search.jsonl").mkdir()
    monkeypatch.setattr(experiment_all.subprocess, "Popen",
                        _popen_of(lambda argv, *, stdout, **kw: stdout.write(_record(1.0) + "\n")
                                  and 0))
    assert main(["experiment", "all", "--only", "search", "--out", str(out),
                 "--data", str(data)]) == 1
    assert "records not saved: " in (out / "summary.md").read_text()
    # a file where the part's figure folder goes: that part fails, not the whole run
    if (out / "search").is_dir():
        (out / "search").rmdir()
    (out / "search").write_text("a file")
    assert main(["experiment", "all", "--only", "search", "--out", str(out),
                 "--data", str(data)]) == 1
    assert "not run: cannot create" in (out / "summary.md").read_text()


def test_sigterm_stops_the_running_part_and_marks_it_interrupted(tmp_path) -> None:
    """QA 23: `kill PID` of the run left its part running (its parent gone) and
    released the lock; the part is now stopped and the summary says so."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "run.py"
    script.write_text(
        "import sys, time\n"
        "from domains.commands import experiment_all as ea\n"
        "class P:\n"
        "    def __init__(self, argv, **kw):\n"
        "        self.p = ea.subprocess.__dict__['_real_Popen'](\n"
        "            [sys.executable, '-c', 'import time; time.sleep(60)'], **kw)\n"
        "        open(sys.argv[2], 'w').write(str(self.p.pid))\n"
        "    def wait(self, timeout=None): return self.p.wait(timeout)\n"
        "    def terminate(self): self.p.terminate()\n"
        "    def kill(self): self.p.kill()\n"
        "ea.subprocess._real_Popen = ea.subprocess.Popen\n"
        "ea.subprocess.Popen = P\n"
        "from engine.cli import main\n"
        "sys.exit(main(['experiment', 'all', '--only', 'dialog-online', '--out', sys.argv[1]]))\n"
    )
    out, pidfile = tmp_path / "res", tmp_path / "child.pid"
    run = subprocess.Popen([sys.executable, str(script), str(out), str(pidfile)], cwd=ROOT,
                           stderr=subprocess.PIPE, text=True)
    for _ in range(600):
        if pidfile.exists() and pidfile.read_text():
            break
        time.sleep(0.05)
    child = int(pidfile.read_text())
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130, err
    assert "Traceback" not in err
    for _ in range(100):  # the part is gone too (reaped by its parent, or not a process)
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        raise AssertionError("the part outlived the run")
    assert "interrupted; no records written" in (out / "summary.md").read_text()
    assert not list(out.glob("*.tmp"))


def test_intention_parts_keep_their_cache_under_out() -> None:
    """QA 23: every run rewrote the checkout's out/cache/intention, whatever --out said."""
    for part, argv in commands(list(PARTS), seed=0, out=Path("o"), data=None, scale=1):
        if part.experiment == "intention":
            assert argv[argv.index("--cache") + 1] == str(Path("o") / "cache" / "intention")
        else:
            assert "--cache" not in argv


def test_a_scale_past_the_limit_is_a_usage_error(capsys) -> None:
    """QA 23: `--scale 1e300` was taken (a 300-digit --trials for every part)."""
    from domains.commands.experiment_all import MAX_SCALE

    with pytest.raises(SystemExit) as stop:
        main(["experiment", "all", "--scale", "1e300", "--dry-run"])
    assert stop.value.code == 2
    assert f"must be at most {MAX_SCALE:g}" in capsys.readouterr().err
    assert main(["experiment", "all", "--scale", str(MAX_SCALE), "--dry-run"]) == 0
