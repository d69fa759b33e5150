"""Atomic writes (engine/files.py): the temporary file lies in the target's own folder.

QA s17 finding 6: ``os.replace`` is atomic only within one filesystem and fails with
EXDEV ("Invalid cross-device link") across two, so a temporary file made in the
default temporary folder breaks every write to a target on another filesystem.  The
other tests' targets are under /tmp, where mkstemp's default folder is too, so they
could not see it; this one watches the rename itself.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import engine.files as files
from engine.files import write_atomic_text


def test_the_temporary_file_is_beside_the_target(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    elsewhere = tmp_path / "elsewhere"  # where a temporary file made without dir= would go
    elsewhere.mkdir()
    monkeypatch.setattr(files.tempfile, "tempdir", str(elsewhere))
    renames: list[tuple[Path, Path]] = []
    real = os.replace

    def spy(src, dst) -> None:
        renames.append((Path(src), Path(dst)))
        real(src, dst)

    monkeypatch.setattr(files.os, "replace", spy)
    target = tmp_path / "sub" / "learned.lp"
    target.parent.mkdir()
    write_atomic_text(target, "x.\n")
    assert len(renames) == 1
    src, dst = renames[0]
    assert dst == target
    assert src.parent == target.parent
    assert target.read_text() == "x.\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["learned.lp"]
    assert list(elsewhere.iterdir()) == []
