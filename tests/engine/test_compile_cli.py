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


@pytest.mark.parametrize("option", ["--set", "--evidence"])
@pytest.mark.parametrize("task", ["compile", "check"])
def test_bad_name_value_syntax_is_a_usage_error(task: str, option: str,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    # (before: exit 1 after loading the KB, 'cannot read parameter `track`')
    with pytest.raises(SystemExit) as info:
        main([task, "kb/dialog", option, "track"])
    assert info.value.code == 2
    assert f"argument {option}: cannot read `track`: write NAME=VALUE" in capsys.readouterr().err


def test_an_output_suffix_that_names_no_format_is_a_usage_error(
        capsys: pytest.CaptureFixture[str]) -> None:
    # (before: the model was compiled first, then exit 1)
    with pytest.raises(SystemExit) as info:
        main(["compile", "kb/tiger", "-o", "x.txt"])
    assert info.value.code == 2
    assert "cannot tell the model format of x.txt from its suffix" in capsys.readouterr().err


@pytest.mark.parametrize("task", ["compile", "solve"])
def test_a_plog_file_is_no_model(task: str, capsys: pytest.CaptureFixture[str]) -> None:
    # (before: 'kb/intention: no knowledge files (*.lp) to compile a model from',
    # false for a folder that holds model.lp)
    assert main([task, "kb/intention/context.plog"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: kb/intention/context.plog is a P-log file, which declares no POMDP")
    assert "give the KB folder, e.g. kb/intention" in err


def test_check_checks_a_kb_of_plog_files_only(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    # kb-language.md: `kbsdm check KB` lists every problem of a KB's P-log files;
    # for a folder of .plog files alone it said 'no knowledge files (*.lp)'
    (tmp_path / "good").mkdir()
    (tmp_path / "good" / "w.plog").write_text(
        "weather = {yes, no}.\nrain : weather.\nrandom(rain).\npr(rain = yes) = 3/10.\n")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "w.plog").write_text(  # 6/10 + 5/10 = 11/10
        "weather = {yes, no}.\nrain : weather.\nrandom(rain).\n"
        "pr(rain = yes) = 6/10.\npr(rain = no) = 5/10.\n")
    assert main(["check", str(tmp_path / "good")]) == 0
    assert "ok (P-log files only: no model to build)" in capsys.readouterr().out
    assert main(["check", str(tmp_path / "good" / "w.plog"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is True and report["model"] is False
    assert main(["check", str(tmp_path / "bad")]) == 1
    err = capsys.readouterr().err
    assert "w.plog:5:1-22: error: probabilities of `rain` sum to 11/10 (above 1)" in err


def test_a_missing_kb_path_suggests_the_shipped_kb(tmp_path: Path, monkeypatch,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    # (before: compile/check said only 'no such knowledge file or folder', solve
    # 'no model file or knowledge base', while query suggested the shipped KB)
    monkeypatch.chdir(tmp_path)
    for task in ("compile", "check", "solve"):
        assert main([task, "kb/dialog"]) == 1
        err = capsys.readouterr().err
        assert err.startswith("kb/dialog: error: no such knowledge file or folder"), task
        assert "Did you mean `dialog`? (a knowledge base shipped with kbsdm)" in err, task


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


def test_the_command_lines_model_suffixes_are_the_formats_suffixes() -> None:
    """The CLI's own copy (kept so that argument parsing imports no numpy) names
    exactly the suffixes engine.formats reads, for compile/check and solve alike."""
    from engine.commands.compile import MODEL_SUFFIXES
    from engine.formats import SUFFIXES
    from planners.commands import solve

    assert set(MODEL_SUFFIXES) == set(SUFFIXES)
    assert solve.MODEL_SUFFIXES is MODEL_SUFFIXES


@pytest.mark.parametrize("task", ["compile", "check", "solve"])
def test_a_file_that_is_no_knowledge_or_model_file_is_refused(
    task: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # (QA 4: `kbsdm solve README.md` was read as ASP, "README.md:1:9-10: error:
    # unexpected character")
    notes = tmp_path / "notes.md"
    notes.write_text("# kbsdm — notes\n")
    assert main([task, str(notes)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {notes} is neither a knowledge file (.lp, .plog) "
                          "nor a model file (.pomdp, .pomdpx, .npz)")
