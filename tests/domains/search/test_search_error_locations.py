"""Errors of the search setup name the file that is at fault.

* a scene list of the data set that is empty, or lacks a target type, is
  named (not only ``kb/search/experiment.lp``'s ``search_target/2`` fact),
  and no hint is left blank;
* a probability of ``kb/search/world.lp`` outside [0, 1] is an error at its
  fact, not at ``model.lp``'s rule that reads it.

The data folders here are small synthetic copies of the layout of
``sarp_scene_graphs/`` (only the scene lists: the errors come before the
other files are read), so the tests need no ``../shared/data``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from domains.search import KB_DIR
from domains.search import experiment as E
from domains.search.data import ROOM_SCENES, SUBDIR, DataError, Scene, load_scenes
from engine.errors import KBContractError, KnowledgeError

#: Every scene of the synthetic data: the shipped targets of every room type
#: (kb/search/experiment.lp) and two other types.
TYPES = ["Apple", "Mug", "RemoteControl", "Pillow", "Book", "CellPhone",
         "SoapBar", "ToiletPaper", "Fridge", "CounterTop"]


def _data(tmp_path: Path) -> Path:
    """``tmp_path/data/sarp_scene_graphs/ai2thor_scene_objects/`` with 120 scene lists."""
    folder = tmp_path / "data" / SUBDIR / "ai2thor_scene_objects"
    folder.mkdir(parents=True)
    for scenes in ROOM_SCENES.values():
        for n in scenes:
            (folder / f"FloorPlan{n}-objects.json").write_text(
                json.dumps(TYPES, indent=4), encoding="utf-8"
            )
    return tmp_path / "data"


def _scene_file(data: Path, n: int) -> Path:
    return data / SUBDIR / "ai2thor_scene_objects" / f"FloorPlan{n}-objects.json"


# ------------------------------------------------------------ the data set
def test_an_empty_scene_list_is_an_error_at_its_file(tmp_path: Path) -> None:
    # it was `kb/search/experiment.lp:9:1-30: error: `search_target(kitchen,
    # apple)`: `apple` is missing from 1 of the 30 kitchen scenes
    # (FloorPlan3)` and a blank `hint: types in every kitchen scene: `
    data = _data(tmp_path)
    path = _scene_file(data, 3)
    path.write_text("[]\n", encoding="utf-8")
    with pytest.raises(DataError) as err:
        E.build_setup(data, ["kitchen"], 0)
    text = str(err.value)
    assert text.startswith(f"{path}:1: error: the scene lists no objects; ")
    assert "kitchen scene FloorPlan3" in text
    assert "experiment.lp" not in text
    assert all(line.split(":", 1)[1].strip() for line in text.splitlines()
               if line.startswith("hint:"))
    with pytest.raises(DataError, match=rf"^{path}:1: error: the scene lists no objects"):
        load_scenes(data, ["kitchen"])


def test_a_scene_list_without_a_target_is_named_in_a_note(tmp_path: Path) -> None:
    # the list is not empty, it lacks only `Apple`: the error stays at the
    # fact (the KB or the data may be wrong) and a note names the file
    data = _data(tmp_path)
    path = _scene_file(data, 3)
    path.write_text(json.dumps([t for t in TYPES if t != "Apple"], indent=4),
                    encoding="utf-8")
    with pytest.raises(KBContractError) as err:
        E.build_setup(data, ["kitchen"], 0)
    lines = str(err.value).splitlines()
    fact = KB_DIR / "experiment.lp"
    line = next(i for i, text in enumerate(fact.read_text(encoding="utf-8").splitlines(), 1)
                if text.startswith("search_target(kitchen, apple)."))
    assert lines[0].startswith(f"{fact}:{line}:1-30: error: `search_target(kitchen, apple)`: "
                               "`apple` is missing from 1 of the 30 kitchen scenes (FloorPlan3)")
    assert lines[1] == (f"{path}:1: note: kitchen scene FloorPlan3 lists "
                        f"{len(TYPES) - 1} object types, none of them `Apple`")
    assert lines[2].startswith("hint: types in every kitchen scene: book, cell_phone, ")
    assert len(lines) == 3


def test_no_type_common_to_every_scene_is_said_not_left_blank(tmp_path: Path) -> None:
    exp = tmp_path / "experiment.lp"
    exp.write_text("search_target(kitchen, apple).\n", encoding="utf-8")
    scenes = [Scene("S0", "kitchen", ("apple", "mug"), ("Apple", "Mug"), "s0.json"),
              Scene("S1", "kitchen", ("fridge",), ("Fridge",), "s1.json")]
    with pytest.raises(KBContractError) as err:
        E.check_targets(exp, scenes)
    lines = str(err.value).splitlines()
    assert lines[0].startswith(f"{exp}:1:1-30: error: `search_target(kitchen, apple)`: "
                               "`apple` is missing from 1 of the 2 kitchen scenes (S1)")
    assert lines[1] == "s1.json:1: note: kitchen scene S1 lists 1 object type, none of them `Apple`"
    assert lines[2] == "hint: no type is in every kitchen scene"


# ----------------------------------------------------------- world.lp settings
#: Every setting of kb/search/world.lp; each is a probability.
WORLD_PROBABILITIES = ("colocation", "map_label_kept", "detector_accuracy",
                       "detector_false_positive", "detector_relation_accuracy",
                       "detector_false_relation")


def _kb_with(tmp_path: Path, setting: str, value: str) -> tuple[Path, int, int]:
    """A copy of kb/search with ``setting("value").`` in world.lp: (kb, line, end column)."""
    kb = tmp_path / "search"
    shutil.copytree(KB_DIR, kb)
    world = kb / "world.lp"
    lines = world.read_text(encoding="utf-8").splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith(f"{setting}("))
    lines[at] = f'{setting}("{value}").'
    world.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return kb, at + 1, len(lines[at])


@pytest.mark.parametrize("setting", WORLD_PROBABILITIES)
def test_a_world_probability_out_of_range_stops_the_setup_at_its_fact(
    tmp_path: Path, setting: str
) -> None:
    # `detector_accuracy("1.5")` was `model.lp:78:1-79:74: error: probability
    # "1.5" is not in [0, 1]` (the rule that reads it), after the data load
    # and CALCphi; the others were read after the data load too.  A data
    # folder that does not exist: the setting's error must come first.
    kb, line, end = _kb_with(tmp_path, setting, "1.5")
    with pytest.raises(KnowledgeError) as err:
        E.build_setup(tmp_path / "no-data", ["kitchen"], 0, kb=kb)
    assert str(err.value) == (
        f"{kb / 'world.lp'}:{line}:1-{end}: error: `{setting}` is a probability "
        "and must be in [0, 1], got 1.5"
    )


@pytest.mark.parametrize("setting", ["detector_accuracy", "detector_false_positive"])
def test_a_detector_rate_out_of_range_is_an_error_at_its_fact_at_compile(
    tmp_path: Path, setting: str
) -> None:
    # model.lp's observation rules read these two: the compile names world.lp
    kb, line, end = _kb_with(tmp_path, setting, "-0.2")
    with pytest.raises(KnowledgeError) as err:
        E.compile_search(kb)
    text = str(err.value)
    assert text.startswith(f"{kb / 'world.lp'}:{line}:1-{end}: error: `{setting}` is a "
                           "probability and must be in [0, 1], got -0.2")
    assert "model.lp" not in text
