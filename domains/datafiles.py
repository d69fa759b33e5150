"""Reading the data sets' text files: UTF-8, with a located error when not.

The loaders of ``../shared/data`` (LCORPP trajectories, SARP scene graphs)
decode their files here, so that a byte that is not UTF-8 is reported at its
file, line and column in the loader's own error type instead of escaping as a
``UnicodeDecodeError`` traceback.
"""

from __future__ import annotations

from pathlib import Path

from engine.errors import EngineError, KBSyntaxError
from engine.knowledge import decode_text

__all__ = ["decode_data", "read_data_text"]


def decode_data(data: bytes, shown: str, error: type[EngineError]) -> str:
    """``data`` (the bytes of data file ``shown``) as UTF-8 text.

    Raises
    ------
    error
        At the line and column of the first byte that is not UTF-8.
    """
    try:
        return decode_text(data, shown)
    except KBSyntaxError as exc:
        raise error(f"{exc.message}: data files are UTF-8 text", span=exc.span) from None


def read_data_text(path: Path, error: type[EngineError], shown: str | None = None) -> str:
    """The UTF-8 text of data file ``path`` (``shown``: how errors name it).

    Raises
    ------
    error
        The file is missing (``missing data file ...``), unreadable, or not UTF-8.
    """
    shown = str(path) if shown is None else shown
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise error(f"missing data file `{shown}`") from None
    except OSError as exc:
        raise error(f"cannot read `{shown}`: {exc.strerror}") from None
    return decode_data(data, shown, error)
