"""The shared argparse value types (engine/commands/_options.py) and the
option checks of ``kbsdm compile`` / ``check`` that use them."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import pytest

from engine.cli import main
from engine.commands._options import (
    choice_list,
    non_negative_float,
    non_negative_int,
    output_file,
    output_folder,
    positive_float,
    positive_int,
    probability,
    seed,
)

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    "parse, text, expected",
    [
        (positive_int, "3", 3),
        (non_negative_int, "0", 0),
        (seed, "0", 0),
        (seed, "123456789012345678901234567890", 123456789012345678901234567890),
        (positive_float, "0.5", 0.5),
        (positive_float, "1e-3", 1e-3),
        (non_negative_float, "0", 0.0),
        (probability, "1", 1.0),
    ],
)
def test_types_accept_valid_values(parse, text, expected) -> None:
    assert parse(text) == expected


@pytest.mark.parametrize(
    "parse, text, message",
    [
        (positive_int, "0", "must be at least 1, got 0"),
        (positive_int, "1.5", "expected a whole number, got `1.5`"),
        (non_negative_int, "-1", "must be at least 0, got -1"),
        (seed, "-1", "must be a whole number of at least 0, got -1"),
        (seed, "x", "expected a whole number"),
        (positive_float, "0", "must be greater than 0, got 0"),
        (positive_float, "-3", "must be greater than 0, got -3"),
        (positive_float, "nan", "expected a finite number, got `nan`"),
        (positive_float, "inf", "expected a finite number, got `inf`"),
        (positive_float, "soon", "expected a number, got `soon`"),
        (non_negative_float, "-1", "must be at least 0, got -1"),
        (probability, "1.5", r"must lie in \[0, 1\], got 1.5"),
    ],
)
def test_types_refuse_with_the_reason(parse, text, message) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match=message):
        parse(text)


def test_choice_list() -> None:
    parse = choice_list(("a", "bb", "ccc"), what="part")
    assert parse("bb, a,bb") == ["bb", "a"]
    with pytest.raises(argparse.ArgumentTypeError, match="names no part"):
        parse(" , ")
    with pytest.raises(argparse.ArgumentTypeError, match="unknown part `cc`.*Did you mean `ccc`"):
        parse("a,cc")


def test_output_paths(tmp_path: Path) -> None:
    (tmp_path / "file.txt").write_text("x")
    assert output_file(str(tmp_path / "new.pomdp")) == str(tmp_path / "new.pomdp")
    with pytest.raises(argparse.ArgumentTypeError, match="the folder .*missing does not exist"):
        output_file(str(tmp_path / "missing" / "x.pomdp"))
    with pytest.raises(argparse.ArgumentTypeError, match="it is a folder"):
        output_file(str(tmp_path))
    with pytest.raises(argparse.ArgumentTypeError, match="file.txt is a file, not a folder"):
        output_file(str(tmp_path / "file.txt" / "x.pomdp"))
    assert output_folder(str(tmp_path / "new")) == str(tmp_path / "new")
    assert output_folder(str(tmp_path)) == str(tmp_path)
    with pytest.raises(argparse.ArgumentTypeError, match="is a file, not a folder"):
        output_folder(str(tmp_path / "file.txt"))


@pytest.mark.parametrize("task", ["compile", "check"])
def test_evidence_without_a_plog_prior_is_an_error(task: str, capsys, monkeypatch) -> None:
    """--evidence only reaches `initial(plog).`; elsewhere it is refused, not ignored."""
    monkeypatch.chdir(REPO)
    assert main([task, "kb/tiger", "--evidence", "time=morning"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(
        "error: --evidence applies to a KB whose initial belief comes from P-log, "
        "but kb/tiger has no `initial(plog).`"
    )
    assert main([task, "kb/intention", "--evidence", "time=morning"]) == 0


def test_folder_problem(tmp_path: Path) -> None:
    from engine.commands._options import folder_problem

    (tmp_path / "f").write_text("x")
    assert folder_problem(tmp_path) is None
    assert folder_problem(tmp_path / "f") == "is not a folder"
    assert folder_problem(tmp_path / "none") == "does not exist"


def test_output_folder_must_be_creatable(tmp_path, monkeypatch) -> None:
    # (found only after the run before: QA round 2, N2) root may write
    # anywhere, so the refusal comes from os.access for `ro`
    ro = tmp_path / "ro"
    ro.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if Path(p) == ro else real(p, mode, **kw))
    with pytest.raises(argparse.ArgumentTypeError, match=rf"cannot create {ro}/sub/deeper: the folder {ro} is not writable"):
        output_folder(str(ro / "sub" / "deeper"))
    with pytest.raises(argparse.ArgumentTypeError, match=rf"cannot write into {ro}: the folder {ro} is not writable"):
        output_folder(str(ro))
    (tmp_path / "file.txt").write_text("x")
    with pytest.raises(argparse.ArgumentTypeError, match="file.txt is not a folder"):
        output_folder(str(tmp_path / "file.txt" / "sub"))
    assert output_folder(str(tmp_path / "new" / "sub")) == str(tmp_path / "new" / "sub")


def test_name_value_options_are_checked_at_parse_time(capsys) -> None:
    # (before: `--set track` was read after the KB loaded: 'cannot read parameter', exit 1)
    from engine.commands._options import name_value

    assert name_value("track=knowledge") == "track=knowledge"
    for bad in ("track", "=x", "track=", " = "):
        with pytest.raises(argparse.ArgumentTypeError, match="write NAME=VALUE"):
            name_value(bad)
    for argv in (["query", "kb/dialog", "item(X)", "--set", "track"],
                 ["solve", "kb/dialog", "--set", "track"],
                 ["repl", "kb/dialog", "--set", "=x"]):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
        assert "argument --set: cannot read" in capsys.readouterr().err
