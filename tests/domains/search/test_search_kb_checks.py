"""Knowledge errors of the search setup: the map's reachability, the targets' types."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from domains.search import KB_DIR
from domains.search import experiment as E
from domains.search.data import Scene
from engine.compile import check_kb
from engine.errors import KBContractError

#: kb/search/map.lp with the hall-bathroom and living_room-bedroom edges
#: replaced by bedroom-bathroom: {bedroom, bathroom} is cut off from the
#: start (kitchen - hall - living_room).
CUT_MAP = """\
location(kitchen; hall; living_room; bedroom; bathroom).
edge(kitchen, hall, 1).
edge(hall, living_room, 1).
edge(bedroom, bathroom, 1).
start(kitchen).
"""


@pytest.fixture
def cut_kb(tmp_path: Path) -> Path:
    kb = tmp_path / "search"
    shutil.copytree(KB_DIR, kb)
    (kb / "map.lp").write_text(CUT_MAP, encoding="utf-8")
    return kb


def test_an_unreachable_location_is_a_knowledge_error_at_compile(cut_kb: Path) -> None:
    # it was a KeyError 'bathroom' in sweep_plan, after the data load
    with pytest.raises(KBContractError) as err:
        E.compile_search(cut_kb)
    text = str(err.value)
    assert text.startswith(f"{cut_kb / 'map.lp'}:1:1-56: error: ")  # the location/1 fact
    assert "locations `bathroom`, `bedroom` cannot be reached from the start `kitchen`" in text


def test_an_unreachable_location_stops_the_setup_before_the_data_load(
    cut_kb: Path, tmp_path: Path
) -> None:
    # a data folder that does not exist: the map's error must come first
    with pytest.raises(KBContractError, match="cannot be reached from the start"):
        E.build_setup(tmp_path / "no-data", ["kitchen"], 0, kb=cut_kb)


def test_kbsdm_check_refuses_an_unreachable_location(cut_kb: Path) -> None:
    # kb/search/model.lp's constraint `:- location(L), not reachable(L).`
    problems = check_kb(cut_kb)
    assert problems and "model.lp" in str(problems[0])
    assert "constraint holds in every state" in str(problems[0])
    assert check_kb(KB_DIR) == []


def test_the_shipped_map_passes() -> None:
    E.check_map(KB_DIR)  # kitchen - hall - living_room - bedroom, hall - bathroom


def _scenes(room: str, lists: list[tuple[str, ...]]) -> list[Scene]:
    return [Scene(f"S{i}", room, objs, objs) for i, objs in enumerate(lists)]


def test_a_target_no_scene_has_is_an_error_with_a_suggestion(tmp_path: Path) -> None:
    # it was dropped without a word: the trials searched only for the mug
    exp = tmp_path / "experiment.lp"
    exp.write_text("search_target(kitchen, aple).  search_target(kitchen, mug).\n")
    scenes = _scenes("kitchen", [("apple", "mug", "fridge"), ("apple", "mug")])
    with pytest.raises(KBContractError) as err:
        E.check_targets(exp, scenes)
    text = str(err.value)
    assert text.startswith(f"{exp}:1:1-29: error: `search_target(kitchen, aple)`: ")
    assert "no kitchen scene has the type `aple`" in text
    assert "Did you mean `apple`?" in text


def test_a_target_missing_from_some_scenes_is_an_error(tmp_path: Path) -> None:
    exp = tmp_path / "experiment.lp"
    exp.write_text("search_target(kitchen, mug).\n")
    scenes = _scenes("kitchen", [("apple", "mug"), ("apple",), ("apple", "mug")])
    with pytest.raises(KBContractError, match=r"`mug` is missing from 1 of the 3 kitchen scenes \(S1\)"):
        E.check_targets(exp, scenes)


def test_the_shipped_targets_are_in_every_scene_of_their_room() -> None:
    from domains.search.data import SUBDIR, load_scenes

    data_dir = Path(__file__).resolve().parents[3].parent / "shared" / "data"
    if not (data_dir / SUBDIR).is_dir():
        pytest.skip("../shared/data/sarp_scene_graphs is absent")

    # apple, mug, remote_control, pillow, book, cell_phone, soap_bar and
    # toilet_paper are each in 30 of 30 scene lists (counted from the files)
    E.check_targets(KB_DIR / "experiment.lp", load_scenes(data_dir))
