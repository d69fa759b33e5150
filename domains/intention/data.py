"""Load and validate the original LCORPP human trajectories.

The data set (``lcorpp_trajectories/lcorpp_own/`` of the shared data folder;
see its README, section 2a, for provenance) is two CSV files without header,
one record per trajectory, the same trajectories in the same order:

- ``interposx.csv``: ``id, x_1, ..., x_L, label``
- ``interposy.csv``: ``id, y_1, ..., y_L, label``

``id`` is an integer trajectory identifier, ``x_k`` / ``y_k`` are positions
(millimetres; ``L = 304`` in the shipped files, already resampled, see
:mod:`domains.intention.resample`) and ``label`` is ``1`` (interested in
interacting with the robot) or ``0`` (not interested).  The shipped files hold
123 trajectories, 63 labelled 1 then 60 labelled 0.  Ids are not unique there
(13 ids occur twice, with different tracks), so a trajectory is identified by
its record number, and the id is kept only as a name.

Every problem is reported as a :class:`TrajectoryDataError` that names the
file, the record (line) and the field (column), in the ``path:line:col: error:``
form, for example::

    interposx.csv:5:1290: error: record 5, field 43 (position 41): `abc` is not a number

The data are read where they lie; nothing is copied into the project.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from domains.datafiles import decode_data
from engine.errors import EngineError, Note, SourceSpan

__all__ = [
    "DATASET_SUBDIR",
    "X_FILE",
    "Y_FILE",
    "TrajectoryDataError",
    "TrajectoryDataset",
    "default_data_dir",
    "find_dataset_dir",
    "load_lcorpp",
]

#: Where the data set lies inside the shared data folder.
DATASET_SUBDIR = Path("lcorpp_trajectories") / "lcorpp_own"
X_FILE = "interposx.csv"
Y_FILE = "interposy.csv"


class TrajectoryDataError(EngineError):
    """A trajectory data file is missing or malformed (file, record, field in the span)."""


@dataclass(frozen=True)
class TrajectoryDataset:
    """Labelled trajectories of one fixed length.

    Attributes
    ----------
    ids
        Trajectory identifiers, in file order.
    points
        ``(N, L, 2)`` positions: ``points[i, k] = (x, y)`` of trajectory ``i`` at sample ``k``.
    labels
        ``(N,)`` integers, 1 = interested, 0 = not interested.
    sources
        The files the data came from (empty for generated data).
    """

    ids: tuple[str, ...]
    points: NDArray[np.float64]
    labels: NDArray[np.int64]
    sources: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.ids)
        if self.points.ndim != 3 or self.points.shape[0] != n or self.points.shape[2] != 2:
            raise ValueError(
                f"points has shape (N, L, 2) with N = {n} ids; got {self.points.shape}"
            )
        if self.labels.shape != (n,):
            raise ValueError(f"labels has shape ({n},); got {self.labels.shape}")

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def length(self) -> int:
        """Number of samples per trajectory."""
        return int(self.points.shape[1])

    def counts(self) -> dict[int, int]:
        """Number of trajectories per label."""
        return {int(v): int((self.labels == v).sum()) for v in (1, 0)}


def default_data_dir() -> Path:
    """The shared data folder beside the repository: ``<repo>/../shared/data``."""
    from domains import SHARED_DATA

    return SHARED_DATA


def find_dataset_dir(data_dir: str | Path | None = None) -> Path:
    """The folder that holds ``interposx.csv`` and ``interposy.csv``.

    Parameters
    ----------
    data_dir
        Either that folder itself or a shared data folder that contains
        ``lcorpp_trajectories/lcorpp_own/``.  ``None`` means
        :func:`default_data_dir`.

    Raises
    ------
    TrajectoryDataError
        If neither place holds the data set.
    """
    given = data_dir is not None
    root = Path(data_dir) if data_dir is not None else default_data_dir()
    for candidate in (root, root / DATASET_SUBDIR):
        if (candidate / X_FILE).is_file() or (candidate / Y_FILE).is_file():
            return candidate
    where = f"`{root}`" if given else f"the default data folder `{root}`"
    raise TrajectoryDataError(
        f"no LCORPP trajectories in {where}",
        details=[f"looked for {X_FILE} and {Y_FILE} in `{root}` and `{root / DATASET_SUBDIR}`"],
        hint="pass --data DIR (the shared data folder or the folder holding the CSV "
        "files), or use --synthetic N",
    )


@dataclass(frozen=True)
class _Record:
    line: int
    id: str
    values: NDArray[np.float64]
    label: int
    span: Callable[[int], SourceSpan]
    label_field: int

    @property
    def label_span(self) -> SourceSpan:
        return self.span(self.label_field)


def _field_spans(line_text: str) -> list[int]:
    """1-based start column of each comma-separated field (no quoting in these files)."""
    starts = [1]
    for i, ch in enumerate(line_text):
        if ch == ",":
            starts.append(i + 2)
    return starts


def _read_records(path: Path, shown: str) -> list[_Record]:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise TrajectoryDataError(
            f"missing data file `{shown}`",
            hint=f"the data set needs both {X_FILE} and {Y_FILE} in one folder",
        ) from None
    text = decode_data(data, shown, TrajectoryDataError)
    lines = text.splitlines()
    records: list[_Record] = []
    width: int | None = None
    width_line = 0
    for lineno, line_text in enumerate(lines, start=1):
        if not line_text.strip():
            continue
        fields = line_text.split(",")
        number = len(records) + 1

        def span(j: int, lineno: int = lineno, line_text: str = line_text) -> SourceSpan:
            cols = _field_spans(line_text)  # only when a diagnostic needs it
            return SourceSpan(shown, lineno, cols[j] if j < len(cols) else 1)

        if len(fields) < 3:
            raise TrajectoryDataError(
                f"record {number} has {len(fields)} field(s); expected "
                "`id, position_1, ..., position_L, label` (at least 3)",
                span=SourceSpan(shown, lineno),
            )
        if width is None:
            width, width_line = len(fields), lineno
        elif len(fields) != width:
            raise TrajectoryDataError(
                f"record {number} has {len(fields)} fields; expected {width} like the first "
                f"record (id, {width - 2} positions, label)",
                span=SourceSpan(shown, lineno),
                notes=[Note("the first record sets the width", SourceSpan(shown, width_line))],
            )
        ident = _parse_id(fields[0], number, span)
        last = len(fields) - 1
        values = None
        if "_" not in line_text and line_text.isascii():  # numpy reads `1_000` as float() does
            try:  # fast path: the whole record at once
                values = np.array(fields[1:last], dtype=np.float64)
            except ValueError:
                pass
        if values is None:  # field by field, to name the first bad one
            values = np.array(
                [_parse_position(fields[j], number, j, span(j)) for j in range(1, last)]
            )
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            j = int(bad[0]) + 1
            _parse_position(fields[j], number, j, span(j))
        label = _parse_label(fields[last], number, last, span)
        records.append(_Record(lineno, ident, values, label, span, last))
    if not records:
        raise TrajectoryDataError(f"`{shown}` holds no records", span=SourceSpan(shown, 1))
    return records


def _number(text: str) -> float | None:
    """The number a CSV field holds, or None.

    Python's ``float`` also reads digit grouping (``1_000`` is 1000) and
    non-ASCII digits (``١٢`` is 12), which no CSV writer produces: a field
    with ``_`` or a non-ASCII character is not a number here.
    """
    if "_" in text or not text.isascii():
        return None
    try:
        return float(text)
    except ValueError:
        return None


def _parse_id(text: str, number: int, span: Callable[[int], SourceSpan]) -> str:
    value = _number(text.strip())
    if value is None or not math.isfinite(value) or value != int(value):
        raise TrajectoryDataError(
            f"record {number}, field 1 (id): `{text.strip()}` is not an integer trajectory id",
            span=span(0),
        )
    return str(int(value))


def _parse_position(text: str, number: int, j: int, span: SourceSpan) -> float:
    value = _number(text.strip())
    if value is None:
        raise TrajectoryDataError(
            f"record {number}, field {j + 1} (position {j}): `{text.strip()}` is not a number",
            span=span,
        )
    if not math.isfinite(value):
        raise TrajectoryDataError(
            f"record {number}, field {j + 1} (position {j}): `{text.strip()}` is not a finite "
            "number",
            span=span,
        )
    return value


def _parse_label(
    text: str, number: int, j: int, span: Callable[[int], SourceSpan]
) -> int:
    value = _number(text.strip())
    if value is None or value not in (0.0, 1.0):
        raise TrajectoryDataError(
            f"record {number}, field {j + 1} (label): `{text.strip()}` is not a label; "
            "expected 1 (interested) or 0 (not interested)",
            span=span(j),
        )
    return int(value)


def load_lcorpp(data_dir: str | Path | None = None) -> TrajectoryDataset:
    """Load and validate ``interposx.csv`` and ``interposy.csv``.

    Parameters
    ----------
    data_dir
        The shared data folder, or the folder that holds the two CSV files; see
        :func:`find_dataset_dir`.

    Returns
    -------
    TrajectoryDataset
        One trajectory per record, ``points[i, k] = (x_k, y_k)``.

    Raises
    ------
    TrajectoryDataError
        If a file is missing, a record has the wrong number of fields, a field is
        not a number (or the id not an integer, or the label not 0/1), or the two files disagree on the records, ids, lengths or labels.
    """
    folder = find_dataset_dir(data_dir)
    x_path, y_path = folder / X_FILE, folder / Y_FILE
    xs = _read_records(x_path, str(x_path))
    ys = _read_records(y_path, str(y_path))
    if len(xs) != len(ys):
        raise TrajectoryDataError(
            f"`{x_path}` has {len(xs)} records but `{y_path}` has {len(ys)}",
            hint="both files hold the same trajectories in the same order",
        )
    for i, (rx, ry) in enumerate(zip(xs, ys, strict=True), start=1):
        if rx.id != ry.id:
            raise TrajectoryDataError(
                f"record {i} is trajectory `{ry.id}` here but `{rx.id}` in {X_FILE}",
                span=SourceSpan(str(y_path), ry.line, 1),
                notes=[Note(f"record {i} of {X_FILE}", SourceSpan(str(x_path), rx.line, 1))],
                hint="both files hold the same trajectories in the same order",
            )
        if rx.values.shape != ry.values.shape:
            raise TrajectoryDataError(
                f"record {i} (trajectory `{rx.id}`) has {ry.values.size} y positions but "
                f"{rx.values.size} x positions",
                span=SourceSpan(str(y_path), ry.line),
                notes=[Note(f"record {i} of {X_FILE}", SourceSpan(str(x_path), rx.line))],
            )
        if rx.label != ry.label:
            raise TrajectoryDataError(
                f"record {i} (trajectory `{rx.id}`) has label {ry.label} here but "
                f"{rx.label} in {X_FILE}",
                span=ry.label_span,
                notes=[Note(f"label in {X_FILE}", rx.label_span)],
            )
    points = np.stack(
        [np.stack([rx.values, ry.values], axis=1) for rx, ry in zip(xs, ys, strict=True)]
    )
    labels = np.array([r.label for r in xs], dtype=np.int64)
    return TrajectoryDataset(
        ids=tuple(r.id for r in xs),
        points=points,
        labels=labels,
        sources=(str(x_path), str(y_path)),
    )
