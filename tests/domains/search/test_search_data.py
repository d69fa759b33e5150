"""Loaders of ../shared/data/sarp_scene_graphs: real files and malformed copies."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from domains.search import data
from engine.errors import UnknownName


@pytest.fixture(scope="module")
def data_dir(request: pytest.FixtureRequest) -> Path:
    shared = Path(__file__).resolve().parents[3].parent / "shared" / "data"
    if not (shared / data.SUBDIR).is_dir():
        pytest.skip("../shared/data/sarp_scene_graphs is absent")
    return shared


def test_real_data_loads_and_counts_agree(data_dir: Path) -> None:
    d = data.load(data_dir)
    assert len(d.scenes) == 120
    assert {r: len(d.rooms(r)) for r in data.ROOM_SCENES} == dict.fromkeys(
        data.ROOM_SCENES, 30
    )
    assert len(d.room_counts) == 110  # README section 3b: 110 types
    # README: AlarmClock in 30/30 bedrooms; ArmChair in 27 living rooms and 6 bedrooms.
    assert d.room_counts["alarm_clock"]["bedroom"] == 30
    assert d.room_counts["arm_chair"] == {
        "kitchen": 0,
        "living_room": 27,
        "bedroom": 6,
        "bathroom": 0,
    }
    first = d.scenes[0]
    assert (first.name, first.room, first.raw_objects[0], first.objects[3]) == (
        "FloorPlan1",
        "kitchen",
        "Shelf",
        "counter_top",
    )
    vg = d.visual_genome
    assert len(vg.object_counts) == 150 and len(vg.predicate_counts) == 50
    # README section 3a: man 54659, on 712409.
    assert vg.object_counts["man"] == 54659 and vg.predicate_counts["on"] == 712409
    assert vg.predicate_types["in_front_of"] == "geometric"


def test_unknown_room(data_dir: Path) -> None:
    with pytest.raises(UnknownName, match="Did you mean `kitchen`"):
        data.load_scenes(data_dir, ["kitchn"])


def _copy(data_dir: Path, tmp: Path) -> Path:
    shutil.copytree(data_dir / data.SUBDIR, tmp / data.SUBDIR)
    return tmp


def test_bad_scene_item_names_file_and_line(data_dir: Path, tmp_path: Path) -> None:
    root = _copy(data_dir, tmp_path)
    path = root / data.SUBDIR / "ai2thor_scene_objects" / "FloorPlan2-objects.json"
    items = json.loads(path.read_text())
    items[2] = 7
    path.write_text(json.dumps(items, indent=4))
    with pytest.raises(
        data.DataError,
        match=rf"^{path}:4: error: item 2 is 7; expects a non-empty object type name",
    ):
        data.load_scenes(root, ["kitchen"])


def test_bad_csv_field_names_line_and_field(data_dir: Path, tmp_path: Path) -> None:
    root = _copy(data_dir, tmp_path)
    path = root / data.SUBDIR / "ai2thor_object_room_scene_counts.csv"
    lines = path.read_text().splitlines()
    lines[2] = lines[2].replace(",30,", ",x,", 1)  # Apple,30,... -> Apple,x,...
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        data.DataError,
        match=rf"^{path}:3: error: field `kitchen` is `x`; expects an integer",
    ):
        data.load(root)


def test_csv_disagreeing_with_scenes(data_dir: Path, tmp_path: Path) -> None:
    root = _copy(data_dir, tmp_path)
    path = root / data.SUBDIR / "ai2thor_object_room_scene_counts.csv"
    lines = path.read_text().splitlines()
    lines[1] = "AlarmClock,0,0,29,0,29"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        data.DataError, match=rf"^{path}:2: error: counts of `AlarmClock` disagree"
    ):
        data.load(root)


def test_missing_folder(tmp_path: Path) -> None:
    with pytest.raises(data.DataError, match="no scene-graph data"):
        data.load_scenes(tmp_path)


@pytest.mark.parametrize("name", ["ai2thor_scene_objects/FloorPlan2-objects.json",
                                  "ai2thor_object_room_scene_counts.csv",
                                  "visual_genome/vg150_relation_types.txt"])
def test_a_byte_that_is_not_utf8_is_located(data_dir: Path, tmp_path: Path, name: str) -> None:
    # (a UnicodeDecodeError traceback before)
    root = _copy(data_dir, tmp_path)
    path = root / data.SUBDIR / name
    lines = path.read_bytes().split(b"\n")
    lines[1] = lines[1] + b"\xff"
    path.write_bytes(b"\n".join(lines))
    col = len(lines[1])  # the bad byte is the last of line 2
    with pytest.raises(data.DataError, match=rf"^{path}:2:{col}: error: invalid UTF-8 byte 0xff"):
        data.load(root)


@pytest.mark.parametrize("extra", ["Counter Top", "CounterTop"])
def test_a_type_listed_twice_is_found_on_its_asp_name(
    data_dir: Path, tmp_path: Path, extra: str
) -> None:
    # FloorPlan1 lists `CounterTop` (its 4th item, `counter_top` in the
    # loader test above); `Counter Top` is the same ASP name, `counter_top`
    # (symbol_name: the space becomes `_`), so it is the same type twice.
    root = _copy(data_dir, tmp_path)
    path = root / data.SUBDIR / "ai2thor_scene_objects" / "FloorPlan1-objects.json"
    items = json.loads(path.read_text())
    items.append(extra)
    path.write_text(json.dumps(items, indent=4))
    line = len(items) + 1  # json.dumps(indent=4): `[` on line 1, item i on line i + 2
    with pytest.raises(data.DataError, match=rf"^{path}:{line}: error: object type `{extra}` is listed twice"):
        data.load_scenes(root, ["kitchen"])
