"""Loaders for the SARP scene-graph statistics in ``<data>/sarp_scene_graphs/``.

The folder (described in ``../shared/data/README.md`` section 3) holds real
statistics only:

* ``ai2thor_scene_objects/FloorPlan<N>-objects.json``: the object types of 120
  iTHOR scenes (kitchens 1-30, living rooms 201-230, bedrooms 301-330,
  bathrooms 401-430), each a JSON list of type names;
* ``ai2thor_object_room_scene_counts.csv``: per type, the number of scenes of
  each room type that contain it (derived from the JSON lists; checked
  against them here);
* ``visual_genome/VG-SGG-dicts.json``: the VG150 object and predicate
  vocabularies with their counts, and ``visual_genome/vg150_relation_types.txt``
  (``predicate<TAB>type``).

None of these files has relation labels per scene; ``domains.search.potentials``
fills them with a documented synthetic generator.  Data is read where it lies
(``--data DIR``, default ``../shared/data`` beside the repository) and never
copied into the project.  Every problem is reported as ``path:line: error:``
naming the file, line and field.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from domains.datafiles import read_data_text
from engine.errors import EngineError, SourceSpan, UnknownName, did_you_mean
from engine.scene_graph import symbol_name

__all__ = [
    "ROOM_SCENES",
    "DataError",
    "Scene",
    "SceneGraphData",
    "VisualGenome",
    "default_data_dir",
    "load",
    "load_scenes",
    "load_visual_genome",
]

#: iTHOR scene numbers of each room type (the data set's layout, README section 3b).
ROOM_SCENES: dict[str, range] = {
    "kitchen": range(1, 31),
    "living_room": range(201, 231),
    "bedroom": range(301, 331),
    "bathroom": range(401, 431),
}

SUBDIR = "sarp_scene_graphs"


class DataError(EngineError):
    """A data file is missing, unreadable or malformed."""


@dataclass(frozen=True)
class Scene:
    """One iTHOR scene: its name, room type and object types.

    ``objects`` are ASP names (``counter_top``); ``raw_objects`` the names as
    written in the file (``CounterTop``), in the same order.  ``path``: the
    file the list was read from (None for a scene built in code); errors
    about the scene's types name it.
    """

    name: str
    room: str
    objects: tuple[str, ...]
    raw_objects: tuple[str, ...]
    path: str | None = field(default=None, compare=False)


@dataclass(frozen=True)
class VisualGenome:
    """VG150 vocabularies with their counts (as ASP names) and predicate types."""

    object_counts: Mapping[str, int]
    predicate_counts: Mapping[str, int]
    predicate_types: Mapping[str, str]


@dataclass(frozen=True)
class SceneGraphData:
    """Everything in ``sarp_scene_graphs/``."""

    root: Path
    scenes: tuple[Scene, ...]
    room_counts: Mapping[str, Mapping[str, int]]
    visual_genome: VisualGenome

    def rooms(self, room: str) -> tuple[Scene, ...]:
        """The scenes of one room type."""
        _check_room(room)
        return tuple(s for s in self.scenes if s.room == room)


def default_data_dir() -> Path:
    """``../shared/data`` beside the repository root (:data:`domains.SHARED_DATA`)."""
    from domains import SHARED_DATA

    return SHARED_DATA


def _folder(data_dir: str | Path | None) -> Path:
    base = Path(data_dir) if data_dir is not None else default_data_dir()
    root = base / SUBDIR if (base / SUBDIR).is_dir() or base.name != SUBDIR else base
    if not root.is_dir():
        raise DataError(
            f"no scene-graph data at `{root}`",
            hint="pass --data DIR with the folder that holds sarp_scene_graphs/",
        )
    return root


def _check_room(room: str) -> None:
    if room not in ROOM_SCENES:
        raise UnknownName(
            f"unknown room type `{room}`", hint=did_you_mean(room, ROOM_SCENES)
        )


def _read_json(path: Path) -> object:
    text = read_data_text(path, DataError)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataError(
            f"invalid JSON: {exc.msg}",
            span=SourceSpan(str(path), exc.lineno, exc.colno),
        ) from None


def _item_line(path: Path, index: int) -> int:
    """1-based line of the ``index``-th list item in a one-item-per-line JSON file."""
    lines = read_data_text(path, DataError).splitlines()
    items = [i for i, line in enumerate(lines, 1) if line.strip() not in ("[", "]", "")]
    return items[index] if index < len(items) else 1


def load_scenes(
    data_dir: str | Path | None = None, rooms: Iterable[str] | None = None
) -> tuple[Scene, ...]:
    """The iTHOR scenes of the given room types (all four by default), in scene order.

    Raises
    ------
    DataError
        A scene file is missing, not a JSON list of non-empty strings, an
        empty list, or lists a type twice.
    UnknownName
        An unknown room type.
    """
    root = _folder(data_dir)
    wanted = list(rooms) if rooms is not None else list(ROOM_SCENES)
    for room in wanted:
        _check_room(room)
    scenes = []
    for room in wanted:
        for n in ROOM_SCENES[room]:
            path = root / "ai2thor_scene_objects" / f"FloorPlan{n}-objects.json"
            data = _read_json(path)
            if not isinstance(data, list):
                raise DataError(
                    "expects a JSON list of object types", span=SourceSpan(str(path), 1)
                )
            if not data:
                # (it was blamed on kb/search/experiment.lp: "`apple` is missing
                # from 1 of the 30 kitchen scenes", with an empty list of the
                # types every scene has)
                raise DataError(
                    f"the scene lists no objects; expects the object types of "
                    f"{room} scene FloorPlan{n}",
                    span=SourceSpan(str(path), 1),
                    hint="restore the file from the original data set",
                )
            # duplicates are found on the ASP names: `CounterTop` and
            # `Counter Top` are one type, `counter_top`
            seen: dict[str, str] = {}
            for i, item in enumerate(data):
                if not isinstance(item, str) or not item.strip():
                    raise DataError(
                        f"item {i} is {item!r}; expects a non-empty object type name",
                        span=SourceSpan(str(path), _item_line(path, i)),
                    )
                name = symbol_name(item)
                if name in seen:
                    first = seen[name]
                    raise DataError(
                        f"object type `{item}` is listed twice"
                        if first == item
                        else f"object type `{item}` is listed twice: `{first}` "
                        f"is the same type (both `{name}`)",
                        span=SourceSpan(str(path), _item_line(path, i)),
                    )
                seen[name] = item
            raw = tuple(data)
            scenes.append(
                Scene(f"FloorPlan{n}", room, tuple(symbol_name(o) for o in raw), raw,
                      str(path))
            )
    return tuple(scenes)


def _load_room_counts(
    root: Path, scenes: tuple[Scene, ...]
) -> dict[str, dict[str, int]]:
    path = root / "ai2thor_object_room_scene_counts.csv"
    header = ["object_type", *ROOM_SCENES, "total"]
    handle = io.StringIO(read_data_text(path, DataError), newline="")
    expected: dict[str, dict[str, int]] = {}
    for s in scenes:
        for o in s.raw_objects:
            expected.setdefault(o, dict.fromkeys(ROOM_SCENES, 0))[s.room] += 1
    out: dict[str, dict[str, int]] = {}
    with handle:
        reader = csv.reader(handle)
        first = next(reader, None)
        if first != header:
            raise DataError(
                f"header is {first}; expects {header}", span=SourceSpan(str(path), 1)
            )
        for row in reader:
            line = reader.line_num
            if len(row) != len(header):
                raise DataError(
                    f"row has {len(row)} fields; expects {len(header)}",
                    span=SourceSpan(str(path), line),
                )
            counts: dict[str, int] = {}
            for name, cell in zip(header[1:], row[1:], strict=True):
                try:
                    counts[name] = int(cell)
                except ValueError:
                    raise DataError(
                        f"field `{name}` is `{cell}`; expects an integer",
                        span=SourceSpan(str(path), line),
                    ) from None
                if counts[name] < 0:
                    raise DataError(
                        f"field `{name}` is negative", span=SourceSpan(str(path), line)
                    )
            if sum(counts[r] for r in ROOM_SCENES) != counts["total"]:
                raise DataError(
                    "field `total` is not the sum of the room counts",
                    span=SourceSpan(str(path), line),
                )
            obj = row[0]
            want = expected.get(obj, dict.fromkeys(ROOM_SCENES, 0))
            if {r: counts[r] for r in ROOM_SCENES} != want:
                raise DataError(
                    f"counts of `{obj}` disagree with the scene lists",
                    span=SourceSpan(str(path), line),
                    details=[
                        f"file: {[counts[r] for r in ROOM_SCENES]}, scenes: {list(want.values())}"
                    ],
                )
            out[symbol_name(obj)] = {r: counts[r] for r in ROOM_SCENES}
    return out


def load_visual_genome(data_dir: str | Path | None = None) -> VisualGenome:
    """VG150 object and predicate counts and predicate types.

    Raises
    ------
    DataError
        A missing key, a count that is not a non-negative integer, or a
        vocabulary entry without a count.
    """
    root = _folder(data_dir) / "visual_genome"
    path = root / "VG-SGG-dicts.json"
    data = _read_json(path)
    if not isinstance(data, dict):
        raise DataError("expects a JSON object", span=SourceSpan(str(path), 1))
    out: dict[str, dict[str, int]] = {}
    for vocab, counts in (
        ("label_to_idx", "object_count"),
        ("predicate_to_idx", "predicate_count"),
    ):
        for key in (vocab, counts):
            if not isinstance(data.get(key), dict):
                raise DataError(
                    f"key `{key}` is missing or not an object",
                    span=SourceSpan(str(path), 1),
                )
        table: dict[str, int] = {}
        for label in data[vocab]:
            n = data[counts].get(label)
            if not isinstance(n, int) or isinstance(n, bool) or n < 0:
                raise DataError(
                    f"`{counts}` of `{label}` is {n!r}; expects a non-negative integer",
                    span=SourceSpan(str(path), 1),
                )
            table[symbol_name(label)] = n
        out[counts] = table
    types_path = root / "vg150_relation_types.txt"
    lines = read_data_text(types_path, DataError).splitlines()
    ptypes: dict[str, str] = {}
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        fields = line.split("\t")
        if len(fields) != 2 or not fields[0] or not fields[1]:
            raise DataError(
                "expects `predicate<TAB>type`", span=SourceSpan(str(types_path), i)
            )
        if fields[0] == "__background__":
            continue
        name = symbol_name(fields[0])
        if name not in out["predicate_count"]:
            raise DataError(
                f"predicate `{fields[0]}` is not in the VG150 vocabulary",
                span=SourceSpan(str(types_path), i),
            )
        ptypes[name] = fields[1]
    return VisualGenome(out["object_count"], out["predicate_count"], ptypes)


def load(data_dir: str | Path | None = None) -> SceneGraphData:
    """All 120 scenes, the room counts (checked against them) and VG150."""
    root = _folder(data_dir)
    scenes = load_scenes(root)
    return SceneGraphData(
        root, scenes, _load_room_counts(root, scenes), load_visual_genome(root)
    )
