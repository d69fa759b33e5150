"""``kbsdm experiment intention``: bad options are usage errors (exit 2) before any training."""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.cli import main


def _tiny_data(folder: Path, interested: int, not_interested: int) -> Path:
    """A valid LCORPP-format data folder: ``id, positions..., label`` per record."""
    folder.mkdir()
    labels = [1] * interested + [0] * not_interested
    rows = "".join(f"{i},0,1,2,{label}\n" for i, label in enumerate(labels, start=1))
    (folder / "interposx.csv").write_text(rows)
    (folder / "interposy.csv").write_text(rows)
    return folder


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail if the experiment starts (the cross-validation and the trials)."""
    import domains.intention.augment as augment
    import domains.intention.lcorpp as lcorpp

    def work(*args: object, **kwargs: object) -> None:
        raise AssertionError("the experiment ran")

    monkeypatch.setattr(lcorpp, "run_intention", work)
    monkeypatch.setattr(augment, "run_augmented", work)


def _usage_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as info:
        main(["experiment", "intention", *argv])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "kbsdm experiment intention: error: " in err and "Traceback" not in err
    return err


@pytest.mark.parametrize("augment", [[], ["--augment"]], ids=["cv", "augment"])
def test_more_folds_than_trajectories_of_a_label_is_a_usage_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_work: None, augment: list[str]
) -> None:
    # QA: --folds 61 on the real data (60 not interested) ended in a ValueError traceback
    data = _tiny_data(tmp_path / "data", 4, 3)
    err = _usage_error(["--data", str(data), "--folds", "4", "--trials", "2", "--epochs", "1",
                        "--cache", str(tmp_path / "c"), *augment], capsys)
    assert ("4 folds need at least 4 trajectories of each label; the data have 4 interested "
            "and 3 not interested; give --folds 3 or fewer") in err


def test_learn_intention_says_the_same_about_folds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _tiny_data(tmp_path / "data", 4, 3)
    with pytest.raises(SystemExit) as info:
        main(["learn-intention", "--data", str(data), "--folds", "4", "--length", "3", "--window", "0"])
    assert info.value.code == 2
    assert ("4 folds need at least 4 trajectories of each label; the data have 4 interested "
            "and 3 not interested; give --folds 3 or fewer") in capsys.readouterr().err


def test_too_many_folds_in_the_library_is_a_clean_engine_error() -> None:
    import numpy as np

    from engine.errors import EngineError
    from planners.intention_learning import stratified_folds

    with pytest.raises(EngineError, match="61 folds need at least 61 trajectories of each label"):
        stratified_folds(np.array([1] * 63 + [0] * 60), 61, seed=0)


@pytest.mark.parametrize("target", ["file", "/etc/passwd"])
def test_a_file_as_cache_folder_is_refused_at_parse_time(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_work: None, target: str
) -> None:
    # QA: --cache README.md ran the cross-validation, then 'cannot create README.md: File exists'
    path = tmp_path / "README.md" if target == "file" else Path(target)
    if target == "file":
        path.write_text("not a folder\n")
    err = _usage_error(["--synthetic", "12", "--folds", "2", "--trials", "2", "--cache", str(path)], capsys)
    assert f"argument --cache: {path} is a file, not a folder" in err


def test_too_few_synthetic_walkers_is_a_usage_error(
    capsys: pytest.CaptureFixture[str], no_work: None
) -> None:
    # QA: exit 1 (an EngineError), not the usage error of every other bad option
    err = _usage_error(["--synthetic", "3", "--folds", "2", "--trials", "2"], capsys)
    assert "--synthetic needs at least 4 walkers for 2 folds" in err


@pytest.mark.parametrize("augment", [[], ["--augment"]], ids=["cv", "augment"])
def test_a_partial_prefix_shorter_than_the_window_is_a_usage_error(
    capsys: pytest.CaptureFixture[str], no_work: None, augment: list[str]
) -> None:
    # QA: --partial 0.05 keeps ceil(0.05 * 304) = ceil(15.2) = 16 samples; the window of 30
    # was filled with 14 copies of the first position, silently.
    err = _usage_error(["--synthetic", "12", "--folds", "2", "--trials", "2",
                        "--partial", "1", "0.05", *augment], capsys)
    # smallest three-decimal partial: 0.096 * 304 = 29.184 -> 30 samples (0.095: 28.88 -> 29)
    assert ("--partial 0.05 keeps 16 of the 304 samples of each track, fewer than the "
            "classifier's window of the last 30; give --partial 0.096 or more") in err
    assert "--partial 0.095 keeps 29 of the 304" in _usage_error(
        ["--synthetic", "12", "--folds", "2", "--trials", "2", "--partial", "0.095"], capsys)


@pytest.mark.parametrize("partial", ["0.096", "0.25", "1"])
def test_a_partial_prefix_that_holds_the_window_is_accepted(
    capsys: pytest.CaptureFixture[str], no_work: None, partial: str
) -> None:
    # 0.096 -> 30 samples (29.184 rounded up), the documented 0.25 -> 76, 1 -> 304: all >= 30.
    with pytest.raises(AssertionError, match="the experiment ran"):
        main(["experiment", "intention", "--synthetic", "12", "--folds", "2", "--trials", "2",
              "--partial", partial])
