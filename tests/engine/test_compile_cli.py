"""``kbsdm compile`` and ``kbsdm check`` through the CLI entry point."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from engine.cli import main

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _at_repo_root(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)


def test_compile_json_reports_sizes_and_time(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", "kb/tiger", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    # Tiger: 2 states, 3 actions, 2 observations; T has 2+4+4 nonzeros, Z 4+4+4.
    assert (report["states"], report["actions"], report["observations"]) == (2, 3, 2)
    assert report["nnz_T"] == 10 and report["nnz_Z"] == 12 and report["nonzeros"] == 22
    assert report["seconds"] >= 0


def test_compile_set_builds_the_twin(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", "dialog", "--json"]) == 0
    main_track = json.loads(capsys.readouterr().out)
    assert main(["compile", "dialog", "--set", "track=knowledge", "--json"]) == 0
    twin = json.loads(capsys.readouterr().out)
    assert twin["states"] > main_track["states"] and twin["actions"] > main_track["actions"]


def test_compile_writes_a_model_file_that_reads_back(tmp_path: Path) -> None:
    from engine.compile import compile_kb
    from engine.formats import load_model

    out = tmp_path / "tiger.pomdp"
    assert main(["compile", "kb/tiger", "-o", str(out)]) == 0
    back, ref = load_model(out), compile_kb("kb/tiger")
    assert back.dense_T().tolist() == ref.dense_T().tolist()
    assert back.R.tolist() == ref.R.tolist()


def test_compile_text_prints_ground_rules(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", "kb/tiger", "--text"]) == 0
    out = capsys.readouterr().out
    assert 'pr_obs(listen,hear(left),"0.85") :- holds(tiger,left).' in out


def test_compile_error_exits_1_with_location(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", "tests/kb/models/no_obs"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("tests/kb/models/no_obs/model.lp:4:1-14: error: action `wave`")


def test_check_prints_every_problem(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "tests/kb/models/many_errors"]) == 1
    err = capsys.readouterr().err
    assert err.count(": error: ") == 4
    assert err.rstrip().endswith("tests/kb/models/many_errors: 4 problems")
    assert main(["check", "kb/tiger"]) == 0
    assert capsys.readouterr().out.strip() == "kb/tiger: ok"


def test_check_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "tests/kb/models/bad_sum", "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is False
    [problem] = report["problems"]
    assert problem["location"].startswith("tests/kb/models/bad_sum/model.lp:9:1")
    assert problem["message"] == "observation probabilities do not sum to 1"


def test_bad_set_syntax_is_a_user_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", "kb/dialog", "--set", "track"]) == 1
    assert "cannot read parameter `track`" in capsys.readouterr().err


@pytest.mark.parametrize("task", ["compile", "check"])
@pytest.mark.parametrize("suffix", [".pomdp", ".pomdpx", ".npz"])
def test_a_model_file_is_not_read_as_asp(task: str, suffix: str, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    # (clingo's `lexer error, unexpected #` before: QA round 2, N5)
    from tiger_model import tiger

    from engine.formats import save_model

    path = tmp_path / f"t{suffix}"
    save_model(tiger(), path)
    assert main([task, str(path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {path} is a model file; this task reads a knowledge base")
    assert f"`kbsdm solve {path}`" in err
