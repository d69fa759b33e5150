"""``kbsdm experiment search``: options that cannot work are usage errors found
before the data, potentials and models are loaded (domains/commands/experiment_search.py),
and the table's intervals (domains/search/experiment.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from domains.search import experiment as E
from engine.cli import main
from engine.compile.build import MAX_STATES
from engine.errors import EngineError


@pytest.fixture()
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Loading the data or writing a model fails the test: the check came too late."""

    def work(*args: object, **kwargs: object) -> None:
        raise AssertionError("the experiment started its work")

    monkeypatch.setattr(E, "build_setup", work)
    monkeypatch.setattr(E, "export_models", work)


def _usage_error(argv: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as stop:
        main(["experiment", "search", *argv])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("error:") == 1
    return err


def test_solver_file_without_policies_is_a_usage_error(no_work, tmp_path, capsys) -> None:
    # (before: the data and potentials loaded for ~11 s, then this was exit 1)
    err = _usage_error(["--solver", "file", "--trials", "1"], capsys)
    assert "argument --solver: `file` reads each POMDP's policy from the --policies folder" in err
    assert "--export-models" in err
    err = _usage_error(["--solver", "file", "--policies", str(tmp_path / "none")], capsys)
    assert "argument --policies: no such folder" in err
    # the library keeps its own check for callers without the command line
    with pytest.raises(EngineError, match="--policies folder"):
        E.external_policy(E.compile_search(), None)


def test_a_missing_knowledge_folder_is_a_usage_error(no_work, tmp_path, capsys) -> None:
    # (before: after loading the data, 'cannot write /nonexistent/experiment.lp')
    missing = tmp_path / "nonexistent"
    err = _usage_error(["--kb", str(missing), "--trials", "1"], capsys)
    assert f"argument --kb: no such knowledge folder: {missing}" in err
    (tmp_path / "file.lp").write_text("")
    assert "argument --kb: not a folder" in _usage_error(["--kb", str(tmp_path / "file.lp")],
                                                          capsys)
    err = _usage_error(["--export-models", str(tmp_path / "m"), "--kb", str(missing)], capsys)
    assert "no such knowledge folder" in err and not (tmp_path / "m").exists()


def test_too_many_extra_objects_is_a_usage_error_with_the_compilers_words(no_work,
                                                                          capsys) -> None:
    # (before: levels 0..6 were compiled and solved, ~24 s, before level 7 failed)
    counts = E.scaled_state_counts(range(8))
    assert counts[2] == E.compile_search(extra_objects=2).n_states - 1  # (less `term`)
    assert counts[6] <= MAX_STATES < counts[7]
    with pytest.raises(EngineError) as compiled:
        E.compile_search(extra_objects=7)
    words = compiled.value.message
    assert f"{counts[7]:,} states" in words
    err = _usage_error(["--extra-objects", "9"], capsys)
    assert "argument --extra-objects: with 7 extra objects " + words in err
    assert "give levels of at most 6" in err
    assert "with 8 extra objects" in _usage_error(["--extra-objects", "0,8"], capsys)
    err = _usage_error(["--export-models", "m", "--extra-objects", "7"], capsys)
    assert "with 7 extra objects" in err


def test_export_models_refuses_the_options_it_does_not_read(no_work, tmp_path, capsys) -> None:
    # (before: --json, --trials and --plot were ignored in silence)
    out = tmp_path / "models"
    err = _usage_error(["--export-models", str(out), "--json", "--trials", "5", "--plot",
                        str(tmp_path / "p")], capsys)
    assert "argument --export-models:" in err
    assert "--trials, --json and --plot would be ignored" in err
    for flag in (["--seed", "3"], ["--timeout", "2"], ["--rooms", "kitchen"],
                 ["--data", str(tmp_path)], ["--solver", "pbvi"], ["--jobs", "2"],
                 ["--policies", str(tmp_path)]):
        err = _usage_error(["--export-models", str(out), *flag], capsys)
        assert f"so {flag[0]} would be ignored" in err
    assert not out.exists() and not (tmp_path / "p").exists()


def test_the_table_shows_a_single_trial_as_n_1() -> None:
    # (before: `40.0 [  40.0,  40.0]`, a certain-looking interval from one trial)
    outcomes = {("uniform", "kitchen", 0): [E.Outcome(40, True, 1)],
                ("sarp", "kitchen", 0): [E.Outcome(c, True, 1) for c in (3, 5, 9)]}
    text = E.table(E.records(outcomes, 0))
    uniform = [line for line in text.splitlines() if " uniform " in line][0]
    assert "40.0 (n=1)" in uniform and "1.000 (n=1)" in uniform and "[" not in uniform
    sarp = [line for line in text.splitlines() if " sarp " in line][0]
    assert "5.7 [0.0, 13.3]" in sarp


def test_export_models_with_its_own_options_still_runs(tmp_path, capsys) -> None:
    kb = Path(E.KB_DIR)
    out = tmp_path / "models"
    assert main(["experiment", "search", "--export-models", str(out), "--extra-objects", "1",
                 "--kb", str(kb)]) == 0
    assert len(capsys.readouterr().out.split()) == 2
