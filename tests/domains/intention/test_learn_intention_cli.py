"""``kbsdm learn-intention``: output, JSON, the generated KB file, user errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from engine.cli import main

QUICK = ["--synthetic", "24", "--length", "12", "--window", "0", "--folds", "3",
         "--epochs", "2", "--hidden", "4", "--seed", "3"]


def test_json_record_and_written_kb(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["learn-intention", *QUICK, "--json", "--write-kb", str(tmp_path)]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["trajectories"] == 24
    assert record["labels"] == {"interested": 12, "not_interested": 12}
    assert record["folds"] == 3 and record["seed"] == 3 and record["settings"]["epochs"] == 2
    c = record["confusion"]
    assert c["interested"]["one"] + c["interested"]["zero"] == 12
    assert c["not_interested"]["one"] + c["not_interested"]["zero"] == 12
    correct = c["interested"]["one"] + c["not_interested"]["zero"]
    assert record["accuracy"] == pytest.approx(correct / 24)
    one_i = c["interested"]["one"]
    assert record["rates"]["pr(classifier=one | intention=interested)"] == f"{one_i}/12"
    text = (tmp_path / "learned.plog").read_text()
    assert record["written"] == str(tmp_path / "learned.plog")
    assert f"[rc] pr(classifier = one | intention = interested) = {one_i}/12." in text
    assert "% cross-validation: 3 folds, seed 3" in text


def test_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["learn-intention", *QUICK]) == 0
    out = capsys.readouterr().out
    assert "confusion matrix (rows: true intention, columns: classifier output)" in out
    assert out.count("pr(classifier=one | intention=") == 2
    assert "accuracy " in out


def test_missing_data_folder_is_a_user_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["learn-intention", "--data", str(tmp_path / "none"), "--epochs", "1"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: no LCORPP trajectories in")


def test_missing_kb_folder_is_reported_before_training(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["learn-intention", *QUICK, "--write-kb", str(tmp_path / "kb")]) == 1
    assert capsys.readouterr().err.startswith(
        f"error: knowledge folder `{tmp_path / 'kb'}` does not exist"
    )


def test_a_file_as_kb_folder_is_named_so_before_training(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tmp_path / "good.lp"
    good.write_text("a.\n")
    assert main(["learn-intention", *QUICK, "--write-kb", str(good)]) == 1
    assert capsys.readouterr().err.startswith(
        f"error: knowledge folder `{good}` is not a folder"
    )


def test_malformed_data_file_is_reported_with_its_location(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "interposx.csv").write_text("1,0,0,1\n2,0,x,0\n")
    (tmp_path / "interposy.csv").write_text("1,0,0,1\n2,0,0,0\n")
    assert main(["learn-intention", "--data", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.splitlines()[0] == (
        f"{tmp_path / 'interposx.csv'}:2:5: error: record 2, field 3 (position 2): "
        "`x` is not a number"
    )


def test_partial_trajectories(capsys: pytest.CaptureFixture[str]) -> None:
    # 12 samples, first quarter = 3 samples, window of the last 2
    assert main(["learn-intention", *QUICK, "--window", "2", "--partial", "0.25", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["partial"] == 0.25 and record["window"] == 2


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["learn-intention", "--synthetic", "10", "--data", "x"])
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        main(["learn-intention", "--synthetic", "4", "--folds", "3"])
    assert info.value.code == 2
    assert "needs at least 6 walkers" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["learn-intention", *QUICK, "--partial", "0"])
    assert info.value.code == 2


def test_pseudocount_rates_printed_are_the_ones_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The JSON and the text show (N + a)/(D + 2a), the fraction in learned.plog (they showed N/D).
    assert main(["learn-intention", *QUICK, "--json", "--pseudocount", "2",
                 "--write-kb", str(tmp_path)]) == 0
    record = json.loads(capsys.readouterr().out)
    one_i = record["confusion"]["interested"]["one"]
    one_n = record["confusion"]["not_interested"]["one"]
    assert record["pseudocount"] == 2
    assert record["rates"] == {
        "pr(classifier=one | intention=interested)": f"{one_i + 2}/16",
        "pr(classifier=one | intention=not_interested)": f"{one_n + 2}/16",
    }
    text = (tmp_path / "learned.plog").read_text()
    assert f"intention = interested) = {one_i + 2}/16." in text
    assert main(["learn-intention", *QUICK, "--pseudocount", "2"]) == 0
    out = capsys.readouterr().out
    assert (f"pr(classifier=one | intention=interested) = {one_i + 2}/16 = "
            f"{(one_i + 2) / 16:.4f} (with --pseudocount 2)") in out


def test_hand_written_learned_file_is_refused_before_training(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import planners.intention_learning as learning

    def no_training(*args: object, **kwargs: object) -> None:
        raise AssertionError("trained before refusing the hand-written file")

    monkeypatch.setattr(learning, "cross_validate", no_training)
    mine = tmp_path / "learned.plog"
    mine.write_text("[rc] pr(classifier = one | intention = interested) = 3/4.\n")
    assert main(["learn-intention", *QUICK, "--write-kb", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"{mine}:1: error: `{mine}` is not a file kbsdm generated")
    assert mine.read_text().startswith("[rc] pr(classifier = one | intention = interested) = 3/4.")


def test_a_kb_without_the_classifier_attribute_is_refused_before_training(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # `--write-kb <copy of kb/dialog>` wrote learned.plog into a KB that declares no
    # `classifier` (nor `intention`): `kbsdm check` then failed on it (unknown attribute).
    import shutil

    import planners.intention_learning as learning
    from engine.knowledge import shipped_kb

    def no_training(*args: object, **kwargs: object) -> None:
        raise AssertionError("trained before refusing the KB")

    monkeypatch.setattr(learning, "cross_validate", no_training)
    dialog = tmp_path / "dialog"
    shutil.copytree(shipped_kb("dialog"), dialog)
    before = sorted(p.name for p in dialog.iterdir())
    assert main(["learn-intention", *QUICK, "--write-kb", str(dialog)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: knowledge folder `{dialog}` has no P-log program")
    assert "hint: " in err and "--write-kb kb/intention" in err
    assert sorted(p.name for p in dialog.iterdir()) == before  # nothing written
    # a P-log program without the attribute is refused too, naming what it lacks
    other = tmp_path / "other"
    other.mkdir()
    (other / "rules.plog").write_text("intentions = {interested, not_interested}.\n"
                                      "intention : intentions.\n[ri] random(intention).\n")
    assert main(["learn-intention", *QUICK, "--write-kb", str(other)]) == 1
    err = capsys.readouterr().err
    assert "has no attribute `classifier`" in err and not (other / "learned.plog").exists()


def test_the_intention_kb_and_an_empty_folder_are_accepted(tmp_path: Path) -> None:
    # (a copy of kb/intention, whose context.plog declares classifier and intention; an
    # empty folder, a place for the generated file alone, is no KB to break)
    import shutil

    from engine.knowledge import shipped_kb

    kb = tmp_path / "intention"
    shutil.copytree(shipped_kb("intention"), kb)
    assert main(["learn-intention", *QUICK, "--write-kb", str(kb)]) == 0
    assert main(["check", str(kb)]) == 0  # the KB still checks
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["learn-intention", *QUICK, "--write-kb", str(empty)]) == 0
    assert (empty / "learned.plog").is_file()


@pytest.mark.parametrize("option, value", [
    ("--learning-rate", "nan"), ("--learning-rate", "inf"), ("--learning-rate", "-1"),
    ("--dropout", "nan"), ("--dropout", "inf"), ("--threshold", "nan"), ("--threshold", "2"),
])
def test_nan_infinite_and_out_of_range_settings_are_usage_errors(
    option: str, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    # --learning-rate nan ended in torch's ValueError traceback; inf trained to NaN outputs.
    with pytest.raises(SystemExit) as info:
        main(["learn-intention", *QUICK, option, value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"error: argument {option}: " in err and "Traceback" not in err


def test_a_window_longer_than_the_partial_prefix_is_a_usage_error(
    capsys: pytest.CaptureFixture[str]
) -> None:
    # QA: --partial 0.05 of 304 samples keeps 16 (15.2 rounded up); --window 30 was padded
    # with 14 copies of the first position while the output said "last 30 samples".
    with pytest.raises(SystemExit) as info:
        main(["learn-intention", "--partial", "0.05", "--epochs", "1"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    # smallest three-decimal partial holding 30: 0.096 * 304 = 29.184 -> 30
    assert ("--window 30 is longer than the 16 samples --partial 0.05 keeps of --length 304; "
            "give --window 16 or less, or a larger --partial (0.096 or more)") in err
    # QUICK: --length 12, and 0.25 keeps 12 / 4 = 3 samples: --window 4 is refused, 3 runs
    with pytest.raises(SystemExit) as info:
        main(["learn-intention", *QUICK, "--partial", "0.25", "--window", "4"])
    assert info.value.code == 2
    assert "--window 4 is longer than the 3 samples --partial 0.25 keeps of --length 12" in (
        capsys.readouterr().err)
    assert main(["learn-intention", *QUICK, "--partial", "0.25", "--window", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["window"] == 3


def test_a_rate_of_zero_or_one_is_warned_about(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    # (QA 20: --threshold 0 calls every walker interested: 12/12 and 12/12 were
    # written without a word, and the reasoner then refused classifier = zero)
    assert main(["learn-intention", *QUICK, "--threshold", "0", "--write-kb", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert err.count("warning: pr(classifier = one | intention = ") == 2
    assert "= 12/12 is written" in err and "--pseudocount 1" in err
    # smoothed, nothing to warn about
    assert main(["learn-intention", *QUICK, "--threshold", "0", "--pseudocount", "1",
                 "--write-kb", str(tmp_path)]) == 0
    assert "warning" not in capsys.readouterr().err
