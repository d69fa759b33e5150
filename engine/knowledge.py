"""Knowledge bases on disk: which files make up a KB, nothing grounded yet.

A *knowledge base* (KB) is a folder of ASP (``*.lp``) and P-log (``*.plog``)
files, read non-recursively in sorted order, or an explicit list of files.
Loading a KB only resolves and checks paths; :mod:`engine.asp` and
:mod:`engine.plog` parse and ground the files.  Inside a KB folder the file
``learned.lp`` is *generated* (written by :mod:`engine.kb_edit`); every other
file is hand-written and never rewritten by kbsdm.

The shipped KBs live in the package folder ``kb/`` (``kb/dialog``,
``kb/intention``, ..., and the shared vocabulary ``kb/lib``); use
:func:`shipped_kb` to find them.
"""

from __future__ import annotations

import re

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from engine.errors import (
    EngineError,
    KBSyntaxError,
    SourceSpan,
    UnknownName,
    did_you_mean,
)

if TYPE_CHECKING:
    from engine.asp import AspProgram

__all__ = [
    "GENERATED_FILE",
    "KB_ROOT",
    "Knowledge",
    "decode_text",
    "load_kb",
    "no_such_path",
    "read_text",
    "resolve_kb",
    "shipped_kb",
]

#: The package folder holding the shipped knowledge bases.
KB_ROOT: Path = Path(__file__).resolve().parent.parent / "kb"

#: Name of the generated entity file inside a KB folder.
GENERATED_FILE = "learned.lp"


@dataclass(frozen=True)
class Knowledge:
    """A loaded knowledge base: the files it consists of, nothing grounded.

    Attributes
    ----------
    root
        The KB folder, or None when the KB was given as a list of files that do
        not share one folder.
    lp_files
        ASP files in load order (``kb/lib`` files first when included).
    plog_files
        P-log files in load order.
    generated_file
        ``root / "learned.lp"`` (it need not exist yet), or None without a root.
    """

    root: Path | None
    lp_files: tuple[Path, ...]
    plog_files: tuple[Path, ...]
    generated_file: Path | None

    @property
    def files(self) -> tuple[Path, ...]:
        """All files, ASP first, then P-log."""
        return self.lp_files + self.plog_files

    def asp(self, **kwargs: Any) -> AspProgram:
        """A fresh :class:`engine.asp.AspProgram` over :attr:`lp_files`.

        Keyword arguments are passed on (``allow_scripts``, ``arguments``,
        ``program``).
        """
        from engine.asp import AspProgram

        return AspProgram(self.lp_files, **kwargs)


class _PathError(EngineError):
    """``path: error: message`` about a whole file (no line number)."""

    def __init__(self, path: str, message: str = "no such knowledge file or folder") -> None:
        self.path = path
        super().__init__(message)

    def first_line(self) -> str:
        return f"{self.path}: error: {self.message}"


def no_such_path(path: str | Path) -> EngineError:
    """The error for a knowledge path that does not exist."""
    return _PathError(str(path))


def decode_text(data: bytes, label: str) -> str:
    """``data`` decoded as UTF-8, the one encoding of knowledge and query files.

    Parameters
    ----------
    data
        The bytes of a file (or of standard input).
    label
        How diagnostics name the source (a path, ``<stdin>``).

    Raises
    ------
    KBSyntaxError
        At the line and column of the first byte that is not UTF-8, so that a
        Latin-1 file is refused where it is wrong rather than deep inside
        clingo or ProbLog.  A UTF-8 byte-order mark (which some editors
        write) is refused by name: clingo, which reads ``.lp`` files itself,
        cannot read past it.
    """
    if data.startswith(b"\xef\xbb\xbf"):
        raise KBSyntaxError(
            "the file starts with a UTF-8 byte-order mark (BOM)",
            span=SourceSpan(label, 1, 1),
            hint="save it as UTF-8 without a byte-order mark (most editors offer "
            "`UTF-8` beside `UTF-8 with BOM`)",
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        start = exc.start
        line_start = data.rfind(b"\n", 0, start) + 1
        line = data.count(b"\n", 0, start) + 1
        column = len(data[line_start:start].decode("utf-8", errors="replace")) + 1
        raise KBSyntaxError(
            f"invalid UTF-8 byte 0x{data[start]:02x}",
            span=SourceSpan(label, line, column),
            hint="knowledge and query files must be UTF-8 text; convert the file "
            "(e.g. `iconv -f latin1 -t utf-8`)",
        ) from None


def read_text(path: str | Path) -> str:
    """The text of a knowledge or query file, which must be UTF-8.

    Raises
    ------
    KBSyntaxError
        The file is not UTF-8 (located at the first bad byte).
    EngineError
        ``path: error: cannot read the file: <reason>`` when the file cannot
        be read (missing, unreadable, a folder).
    """
    try:
        data = Path(path).read_bytes()
    except FileNotFoundError:
        raise no_such_path(path) from None
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise _PathError(str(path), f"cannot read the file: {reason}") from None
    return decode_text(data, str(path))


#: A knowledge file that stands in for another one in the same folder says so
#: in a comment among its first lines: ``% kbsdm: replaces classifier.plog``.
#: Generated files use it (learned probabilities replace hand-written
#: defaults) so that a folder never loads both.
REPLACES = re.compile(r"^%\s*kbsdm:\s*replaces\s+(\S+)\s*$")
_HEADER_LINES = 20


def _replaced(path: Path) -> set[str]:
    """File names ``path`` declares it replaces (``% kbsdm: replaces NAME``)."""
    names: set[str] = set()
    try:
        with path.open(encoding="utf-8", errors="replace") as handle:
            for _, line in zip(range(_HEADER_LINES), handle, strict=False):
                match = REPLACES.match(line.strip())
                if match:
                    names.add(match.group(1))
    except OSError:
        return names
    return names


def _folder_files(folder: Path) -> tuple[list[Path], list[Path]]:
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix in {".lp", ".plog"})
    replaced = set().union(*(_replaced(p) for p in files)) if files else set()
    files = [p for p in files if p.name not in replaced]
    lp = [p for p in files if p.suffix == ".lp"]
    plog = [p for p in files if p.suffix == ".plog"]
    return lp, plog


def load_kb(
    paths: str | Path | Sequence[str | Path], *, include_lib: bool = False
) -> Knowledge:
    """Resolve a knowledge base given as a folder, a file, or a list of files.

    Parameters
    ----------
    paths
        A folder (all ``*.lp`` and ``*.plog`` files in it, sorted,
        non-recursive, less those another file of the folder replaces with a
        ``% kbsdm: replaces NAME`` comment), a single file, or a list of files
        and folders.
    include_lib
        Also load the shipped vocabulary ``kb/lib/*.lp`` (before the KB's own
        files), as the model compiler needs.

    Returns
    -------
    Knowledge
        Paths are kept as the user gave them (relative stays relative), so
        diagnostics show the path the user typed.

    Raises
    ------
    EngineError
        ``path: error: no such knowledge file or folder`` for a missing path,
        ``path: error: not a knowledge file (.lp or .plog)`` for one that is
        neither a regular file nor a folder (``/dev/null``).
    """
    items = [paths] if isinstance(paths, (str, Path)) else list(paths)
    lp: list[Path] = []
    plog: list[Path] = []
    folders: list[Path] = []
    for item in items:
        path = Path(item)
        if path.is_dir():
            folders.append(path)
            f_lp, f_plog = _folder_files(path)
            lp += f_lp
            plog += f_plog
        elif path.is_file():
            (plog if path.suffix == ".plog" else lp).append(path)
        elif path.exists():  # a device, a pipe, a socket (`/dev/null`)
            raise _PathError(str(item), "not a knowledge file (.lp or .plog)")
        else:
            raise no_such_path(item)
    root: Path | None = None
    if len(folders) == 1 and len(items) == 1:
        root = folders[0]
    elif not folders and lp + plog:
        parents = {p.parent.resolve() for p in lp + plog}
        root = (lp + plog)[0].parent if len(parents) == 1 else None
    if include_lib:
        lib_lp, _ = _folder_files(KB_ROOT / "lib")
        lp = [p for p in lib_lp if p.resolve() not in {q.resolve() for q in lp}] + lp
    return Knowledge(
        root=root,
        lp_files=tuple(lp),
        plog_files=tuple(plog),
        generated_file=None if root is None else root / GENERATED_FILE,
    )


def shipped_kb(name: str) -> Path:
    """Path of the knowledge base ``kb/<name>`` shipped with kbsdm.

    Raises
    ------
    UnknownName
        If there is no such shipped KB (with a did-you-mean suggestion).
    """
    path = KB_ROOT / name
    if path.is_dir():
        return path
    names = []
    if KB_ROOT.is_dir():
        names = sorted(p.name for p in KB_ROOT.iterdir() if p.is_dir())
    suggestion = did_you_mean(name, names)
    raise UnknownName(
        f"unknown knowledge base `{name}`",
        details=[f"shipped knowledge bases: {', '.join(names) or '(none)'}"],
        hint=suggestion,
    )


def resolve_kb(spec: str | Path) -> Path:
    """The path a user means by ``KB`` on the command line.

    An existing file or folder is taken as it is; otherwise a bare name such
    as ``dialog`` names a shipped KB (:func:`shipped_kb`).

    Raises
    ------
    EngineError
        ``spec: error: no such knowledge file or folder``, with a hint naming
        a shipped KB when the name is close to one.
    """
    path = Path(spec)
    if path.exists():
        return path
    text = str(spec)
    if "/" not in text and "\\" not in text and (KB_ROOT / text).is_dir():
        return KB_ROOT / text
    error = no_such_path(spec)
    if KB_ROOT.is_dir():
        names = sorted(p.name for p in KB_ROOT.iterdir() if p.is_dir())
        suggestion = did_you_mean(path.name, names)
        if suggestion:
            error.hint = f"{suggestion} (a knowledge base shipped with kbsdm)"
    raise error
