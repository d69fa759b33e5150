"""Atomic writes (engine/files.py): a failed write leaves the old file as it was."""

from __future__ import annotations

import errno
from pathlib import Path

import numpy as np
import pytest
from tiger_model import tiger

from engine.files import write_atomic_bytes, write_atomic_text
from engine.formats import save_model


def _disk_full_after(n: int):
    """A ``fill`` that writes ``n`` bytes and then fails as a full disk does."""

    def fill(handle) -> None:
        handle.write(b"x" * n)
        raise OSError(errno.ENOSPC, "No space left on device")

    return fill


def test_a_failed_write_keeps_the_old_file_and_names_the_target(tmp_path: Path) -> None:
    target = tmp_path / "model.pomdp"
    write_atomic_text(target, "old contents\n")
    with pytest.raises(OSError) as err:
        write_atomic_bytes(target, _disk_full_after(4096))
    assert err.value.errno == errno.ENOSPC and err.value.filename == str(target)
    assert target.read_text() == "old contents\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.pomdp"]  # no temporary left


def test_a_new_file_is_not_left_half_written(tmp_path: Path) -> None:
    target = tmp_path / "new.npz"
    with pytest.raises(OSError):
        write_atomic_bytes(target, _disk_full_after(10))
    assert list(tmp_path.iterdir()) == []


def test_a_missing_folder_is_named_as_the_target(tmp_path: Path) -> None:
    with pytest.raises(OSError) as err:
        write_atomic_text(tmp_path / "none" / "x.pomdp", "text")
    assert err.value.errno == errno.ENOENT and err.value.filename == str(tmp_path / "none" / "x.pomdp")


def test_the_permissions_of_an_existing_file_are_kept(tmp_path: Path) -> None:
    target = tmp_path / "p.policy"
    target.write_text("old")
    target.chmod(0o640)
    write_atomic_text(target, "new")
    assert target.read_text() == "new" and target.stat().st_mode & 0o777 == 0o640


def test_a_write_protected_file_is_refused_as_open_would(tmp_path: Path, monkeypatch) -> None:
    """QA 23: the rename replaced a 0444 file that open() refused (the folder's
    write permission decides a rename).  Run as root, os.access grants every
    write, so the refusal a user without the right would meet is simulated."""
    import os

    target = tmp_path / "learned.lp"
    target.write_text("old\n")
    target.chmod(0o444)
    real = os.access
    monkeypatch.setattr(os, "access",
                        lambda p, mode, **k: False if Path(p) == target and mode == os.W_OK
                        else real(p, mode, **k))
    with pytest.raises(PermissionError) as err:
        write_atomic_text(target, "new\n")
    assert err.value.errno == errno.EACCES and err.value.filename == str(target)
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["learned.lp"]


@pytest.mark.parametrize("suffix", [".pomdp", ".pomdpx", ".npz"])
def test_model_files_are_written_atomically(tmp_path: Path, monkeypatch, suffix: str) -> None:
    # (a full disk used to leave a cut model where the old one was)
    target = tmp_path / f"m{suffix}"
    save_model(tiger(), target)
    before = target.read_bytes()
    import engine.files as files

    real = files.os.fsync

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(files.os, "fsync", full)
    with pytest.raises(OSError):
        save_model(tiger(), target)
    monkeypatch.setattr(files.os, "fsync", real)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]


@pytest.mark.parametrize("suffix", [".npz", ".policy"])
def test_policy_files_are_written_atomically(tmp_path: Path, monkeypatch, suffix: str) -> None:
    from planners.policy import AlphaVectorPolicy
    from planners.policy_files import load_policy, save_policy

    m = tiger()
    pol = AlphaVectorPolicy.for_model(m, np.zeros((1, m.n_states)), np.array([0]))
    target = tmp_path / f"p{suffix}"
    save_policy(target, pol, m)
    before = target.read_bytes()
    import engine.files as files

    monkeypatch.setattr(files.os, "fsync", lambda fd: (_ for _ in ()).throw(
        OSError(errno.ENOSPC, "No space left on device")))
    with pytest.raises(OSError):
        save_policy(target, pol, m)
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert load_policy(target, m).alphas.shape == (1, m.n_states)
