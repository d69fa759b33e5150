"""Atomic file writes: a crash or a full disk leaves the old file intact.

Every file kbsdm writes for the user (generated knowledge, models, policies)
goes through :func:`write_atomic_bytes`: the data goes to a temporary file in
the same folder, is flushed and fsynced, and is renamed over the target
(``os.replace``, atomic on POSIX); the folder is fsynced too.  A failure on
the way removes the temporary file and re-raises the error naming the target
path (not the temporary one), so ``kbsdm`` can say which file it could not write.
A target its user may not write (``chmod a-w``) is refused as ``open()`` would
refuse it, although the rename alone would replace it.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

__all__ = ["refuse_hand_written", "write_atomic_bytes", "write_atomic_text"]


def _mode_for(path: Path) -> int:
    """The target's permissions if it exists, else what the umask gives a new file."""
    if path.exists():
        return path.stat().st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_atomic_bytes(path: str | os.PathLike[str], fill: Callable[[IO[bytes]], None]) -> None:
    """Replace ``path`` by what ``fill`` writes to the binary handle it is given.

    Raises
    ------
    OSError
        The write failed (folder missing or read-only, disk full); its
        ``filename`` is ``path``, and the old file (if any) is unchanged.
    """
    path = Path(path)
    folder = path.parent
    if path.exists() and not os.access(path, os.W_OK):
        # (the rename would replace a write-protected file that open() refuses:
        # the folder's permission decides a rename, the file's its contents)
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
    try:
        mode = _mode_for(path)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        if exc.errno is None:
            raise
        raise OSError(exc.errno, exc.strerror, str(path)) from exc
    try:
        os.chmod(tmp, mode)  # mkstemp creates 0600; keep the file readable
        with os.fdopen(fd, "wb") as handle:
            fill(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.errno is not None:
            raise OSError(exc.errno, exc.strerror, str(path)) from exc
        raise
    try:
        dir_fd = os.open(folder, os.O_RDONLY)
    except OSError:  # some platforms cannot open folders
        return
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def write_atomic_text(path: str | os.PathLike[str], text: str) -> None:
    """:func:`write_atomic_bytes` of ``text`` as UTF-8."""
    data = text.encode("utf-8")
    write_atomic_bytes(path, lambda handle: handle.write(data))


def refuse_hand_written(path: str | os.PathLike[str], header: str, hint: str = "move it away") -> None:
    """Refuse to overwrite ``path`` when it exists without the generated ``header``
    as its first line: a hand-written file is never replaced by a generated one.

    Raises
    ------
    EngineError
        Located at the file's first line; ``hint`` says what to do first.
    """
    from engine.errors import EngineError, SourceSpan

    if not os.path.exists(path):
        return
    with open(path, encoding="utf-8", errors="replace") as handle:
        first = handle.readline()
    if first != header:
        raise EngineError(
            f"`{path}` is not a file kbsdm generated; refusing to overwrite it",
            span=SourceSpan(str(path), 1),
            hint=f"{hint}; generated files start with `{header.strip()}`",
        )
