"""Simulated worlds and detector: seeding, placement and detector extremes."""

from __future__ import annotations

import numpy as np
import pytest

from domains.search.data import Scene, VisualGenome
from domains.search.potentials import RelationModel, RelationSpec
from domains.search.world import DetectorSpec, WorldSpec, detect, make_world
from engine.errors import EngineError, UnknownName

OBJECTS = ("cup", "cabinet", "plate", "table", "fork", "sink")
SCENE = Scene("FloorPlanX", "kitchen", OBJECTS, OBJECTS)
LOCS = ("l1", "l2", "l3", "l4")


@pytest.fixture(scope="module")
def model() -> RelationModel:
    vg = VisualGenome({}, {"on": 10, "in": 5}, {})
    return RelationModel.build(
        [SCENE], vg, RelationSpec(("on", "in"), 1.0, 0.5, 2), seed=0
    )


def test_same_seed_same_world_and_detections(model: RelationModel) -> None:
    a = make_world(SCENE, LOCS, model, WorldSpec(0.8), seed=5)
    b = make_world(SCENE, LOCS, model, WorldSpec(0.8), seed=5)
    assert a == b
    spec = DetectorSpec(0.7, 0.2, 0.5)
    assert detect(a, "l1", spec, seed=9) == detect(b, "l1", spec, seed=9)
    assert set(a.placement) == set(OBJECTS) and set(a.placement.values()) <= set(LOCS)


def test_full_colocation_keeps_every_relation(model: RelationModel) -> None:
    # colocation 1: each object goes to its partner's location, so every drawn relation holds.
    for seed in range(5):
        w = make_world(SCENE, LOCS, model, WorldSpec(1.0), seed=seed)
        assert len(w.relations) == len(
            OBJECTS
        ) - sum(  # one relation per object (rate 1) ...
            1 for s in OBJECTS if not any(r[0] == s for r in w.relations)
        )
        assert all(w.placement[s] == w.placement[o] for s, _, o in w.relations)


def test_perfect_and_blind_detectors(model: RelationModel) -> None:
    w = make_world(SCENE, LOCS, model, WorldSpec(1.0), seed=2)
    for loc in LOCS:
        assert detect(w, loc, DetectorSpec(1.0, 0.0, 1.0), seed=1) == w.local_graph(loc)
        blind = detect(w, loc, DetectorSpec(0.0, 0.0, 1.0), seed=1)
        assert blind.objects == () and blind.relations == ()
        everything = detect(w, loc, DetectorSpec(1.0, 1.0, 0.0), seed=1)
        assert (
            everything.objects == tuple(sorted(OBJECTS)) and everything.relations == ()
        )


def test_detector_rate_matches_accuracy(model: RelationModel) -> None:
    # Binomial check: 600 objects x accuracy 0.75 -> mean 450, sd ~10.6; 5 sd band.
    rng = np.random.default_rng(0)
    w = make_world(SCENE, ("l1",), model, WorldSpec(1.0), seed=0)
    hits = sum(
        len(detect(w, "l1", DetectorSpec(0.75, 0.0, 1.0), rng).objects)
        for _ in range(100)
    )
    assert abs(hits - 450) < 53


def test_relation_settings_leave_the_detections_of_a_stream_alone(model: RelationModel) -> None:
    # Agents that read no relations (the baselines) share detect() with SARP:
    # with the relations' draws on the same stream, a run with other relation
    # settings showed them other detections (QA 5).  Ten looks on one stream
    # per setting: the objects seen must be identical, the relations not.
    w = make_world(SCENE, LOCS, model, WorldSpec(0.9), seed=3)
    settings = [DetectorSpec(0.6, 0.3, r, f, ("on", "in"))
                for r, f in ((1.0, 0.0), (0.2, 0.9), (0.8, 0.4))]
    looks = []
    for spec in settings:
        rng = np.random.default_rng(11)
        looks.append([detect(w, LOCS[i % 4], spec, rng) for i in range(10)])
    objects = [[g.objects for g in run] for run in looks]
    assert objects[0] == objects[1] == objects[2]
    assert sum(len(g.objects) for g in looks[0]) > 0
    assert [[g.relations for g in run] for run in looks][0] != \
        [[g.relations for g in run] for run in looks][1]


def test_errors(model: RelationModel) -> None:
    with pytest.raises(EngineError, match="distinct"):
        make_world(SCENE, ("l1", "l1"), model, WorldSpec(1.0), seed=0)
    w = make_world(SCENE, LOCS, model, WorldSpec(1.0), seed=0)
    with pytest.raises(UnknownName, match="Did you mean `cup`"):
        w.location_of("cupp")
    with pytest.raises(EngineError, match="accuracy must be in"):
        DetectorSpec(1.5, 0.0, 0.0)


def test_kb_settings_load() -> None:
    d, s = DetectorSpec.load(), WorldSpec.load()
    assert 0.0 <= d.accuracy <= 1.0 and 0.0 <= s.colocation <= 1.0
    assert RelationSpec.load().predicates  # kb/search/relations.lp lists some


def test_kb_settings_errors_name_the_file(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from domains.search import kb_settings
    from domains.search.potentials import potential_floor
    from engine.errors import KBContractError, KnowledgeError

    assert 0.0 <= potential_floor() < 1.0
    path = tmp_path / "w.lp"
    path.write_text('colocation("0.5").\n')
    with pytest.raises(
        KBContractError, match=r"w\.lp:1: error: missing setting `detector_accuracy`"
    ):
        DetectorSpec.load(path)
    path.write_text('colocation("high").\n')
    with pytest.raises(
        KnowledgeError, match=r"w\.lp:1:1-19: error: `colocation` expects a decimal"
    ):
        kb_settings(path, ["colocation"])


def test_map_labels_kept_or_moved(model: RelationModel) -> None:
    # map_kept 1: furniture stands at its label; 0: never at its label.
    for seed in range(5):
        keep = WorldSpec(0.8, ("cabinet", "table"), 1.0)
        kept = make_world(SCENE, LOCS, model, keep, seed)
        assert set(kept.map_labels) == {"cabinet", "table"}
        assert all(kept.placement[f] == loc for f, loc in kept.map_labels.items())
        move = WorldSpec(0.8, ("cabinet", "table"), 0.0)
        moved = make_world(SCENE, LOCS, model, move, seed)
        assert all(moved.placement[f] != loc for f, loc in moved.map_labels.items())
    # furniture types absent from the scene get no label
    w = make_world(SCENE, LOCS, model, WorldSpec(0.8, ("bed",), 1.0), 0)
    assert w.map_labels == {}
    with pytest.raises(EngineError):
        WorldSpec(0.8, (), 1.5)


def test_hallucinated_relations_only_on_false_detections(model: RelationModel) -> None:
    w = make_world(SCENE, LOCS, model, WorldSpec(1.0), seed=3)
    for loc in LOCS:
        # Every detection false (nothing present is seen, every absent type
        # reported), each with one hallucinated relation: subject the false
        # instance, partner another detected object, predicate from the list.
        everything_false = DetectorSpec(0.0, 1.0, 1.0, 1.0, ("on",))
        g = detect(w, loc, everything_false, seed=2)
        absent = set(OBJECTS) - set(w.objects_at(loc))
        assert set(g.objects) == absent
        if len(absent) > 1:
            assert sorted(r[0] for r in g.relations) == sorted(absent)
            for s, p, o in g.relations:
                assert p == "on" and o in absent and o != s
        # Every detection true (perfect detector, no relation reported): the
        # hallucination rate has nothing to act on.
        assert (
            detect(w, loc, DetectorSpec(1.0, 0.0, 0.0, 1.0, ("on",)), seed=2).relations
            == ()
        )
    with pytest.raises(EngineError, match="predicates"):
        DetectorSpec(0.7, 0.1, 0.8, 0.4)


def test_a_probability_out_of_range_in_world_lp_is_an_error_at_its_fact(tmp_path) -> None:
    # (QA 5: `colocation("2")` gave "world setting colocation must be in [0, 1]",
    # naming no file or line)
    import shutil

    from domains.search import KB_DIR
    from engine.errors import KnowledgeError

    kb = tmp_path / "search"
    shutil.copytree(KB_DIR, kb)
    world = kb / "world.lp"
    lines = world.read_text(encoding="utf-8").splitlines()
    for setting, loader in (("colocation", WorldSpec.load),
                            ("detector_false_positive", DetectorSpec.load)):
        at = next(i for i, line in enumerate(lines) if line.startswith(f"{setting}("))
        bad = [*lines]
        bad[at] = f'{setting}("1.5").'
        world.write_text("\n".join(bad) + "\n", encoding="utf-8")
        with pytest.raises(KnowledgeError) as err:
            loader(world)
        assert str(err.value).startswith(f"{world}:{at + 1}:")
        assert f"`{setting}` is a probability and must be in [0, 1], got 1.5" in str(err.value)
