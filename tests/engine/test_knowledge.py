"""Tests for engine.knowledge: which files make up a knowledge base."""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.errors import EngineError, UnknownName
from engine.knowledge import KB_ROOT, Knowledge, load_kb, shipped_kb


@pytest.fixture()
def kb(tmp_path: Path) -> Path:
    folder = tmp_path / "kb"
    folder.mkdir()
    for name in ("b.lp", "a.lp", "rules.plog", "notes.txt"):
        (folder / name).write_text("% x\n")
    (folder / "sub").mkdir()
    (folder / "sub" / "deep.lp").write_text("% not loaded\n")
    return folder


def test_folder_sorted_non_recursive(kb: Path) -> None:
    k = load_kb(kb)
    assert k.lp_files == (kb / "a.lp", kb / "b.lp")
    assert k.plog_files == (kb / "rules.plog",)
    assert k.root == kb
    assert k.generated_file == kb / "learned.lp"
    assert k.files == (kb / "a.lp", kb / "b.lp", kb / "rules.plog")


def test_list_of_files_keeps_order(kb: Path) -> None:
    k = load_kb([kb / "b.lp", str(kb / "a.lp"), kb / "rules.plog"])
    assert k.lp_files == (kb / "b.lp", kb / "a.lp")
    assert k.plog_files == (kb / "rules.plog",)
    assert k.root == kb  # all in one folder


def test_files_from_two_folders_have_no_root(kb: Path, tmp_path: Path) -> None:
    other = tmp_path / "other.lp"
    other.write_text("a.\n")
    k = load_kb([kb / "a.lp", other])
    assert k.root is None and k.generated_file is None


def test_include_lib_puts_lib_first(kb: Path) -> None:
    lib = tuple(sorted((KB_ROOT / "lib").glob("*.lp")))
    k = load_kb(kb, include_lib=True)
    assert k.lp_files == lib + (kb / "a.lp", kb / "b.lp")


def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(EngineError) as info:
        load_kb(tmp_path / "nope")
    assert (
        info.value.render()
        == f"{tmp_path / 'nope'}: error: no such knowledge file or folder"
    )


def test_a_path_that_is_neither_file_nor_folder(tmp_path: Path) -> None:
    """Reference (QA 16c, #8): `/dev/null` exists but was 'no such knowledge
    file or folder'; a FIFO is the same kind of path, made in tmp_path."""
    import os

    fifo = tmp_path / "pipe.lp"
    os.mkfifo(fifo)
    for path in (fifo, Path(os.devnull)):
        with pytest.raises(EngineError) as info:
            load_kb(path)
        assert info.value.render() == f"{path}: error: not a knowledge file (.lp or .plog)"


def test_relative_paths_stay_relative(
    kb: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(kb.parent)
    assert load_kb("kb").lp_files == (Path("kb/a.lp"), Path("kb/b.lp"))


def test_shipped_kb() -> None:
    assert shipped_kb("dialog") == KB_ROOT / "dialog"
    assert (shipped_kb("dialog") / "entities.lp").is_file()
    with pytest.raises(UnknownName) as info:
        shipped_kb("dialgo")
    assert info.value.first_line() == "error: unknown knowledge base `dialgo`"
    assert info.value.hint == "Did you mean `dialog`?"


def test_knowledge_is_frozen(kb: Path) -> None:
    k = load_kb(kb)
    assert isinstance(k, Knowledge)
    with pytest.raises(AttributeError):
        k.root = None  # type: ignore[misc]


def test_asp_program_from_knowledge(tmp_path: Path) -> None:
    (tmp_path / "a.lp").write_text("item(coffee).\n")
    program = load_kb(tmp_path).asp()
    assert [str(b["X"]) for b in program.query("item(X)")] == ["coffee"]


def test_a_file_that_replaces_another_is_loaded_instead_of_it(tmp_path) -> None:
    # learned knowledge (generated) stands in for the hand-written default
    (tmp_path / "context.plog").write_text("s = {a, b}.\nx : s.\n[r] random(x).\n")
    (tmp_path / "classifier.plog").write_text("% default rows\n")
    (tmp_path / "learned.plog").write_text(
        "% GENERATED\n% kbsdm: replaces classifier.plog\n"
    )
    kb = load_kb(tmp_path)
    assert [p.name for p in kb.plog_files] == ["context.plog", "learned.plog"]
    # named explicitly, a replaced file is still loaded: the user asked for it
    explicit = load_kb([tmp_path / "classifier.plog"])
    assert [p.name for p in explicit.plog_files] == ["classifier.plog"]
