"""CALCphi on a tiny hand-written image set, against ratios computed by hand."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from domains.search.potentials import (
    Image,
    RelationModel,
    calc_phi,
    learned_facts,
    write_learned,
)
from engine.errors import EngineError
from engine.scene_graph import ScenePotentials

# Five images.  By hand, for v = cup, v' = cabinet:
#   images with cup or cabinet: 1, 2, 3, 4          -> N = 4
#   cup, cabinet and rel(cup, in, cabinet): 1        -> together(in) = 1/4
#   cup and cabinet (any relations): 1, 2            -> cooccur = 2/4
#   cup without cabinet: 3                           -> without(cup, cabinet) = 1/4
#   cabinet without cup: 4                           -> without(cabinet, cup) = 1/4
#   neither: 5                                       -> neither = 1/4
IMAGES = [
    Image(
        frozenset({"cup", "cabinet", "plate"}),
        frozenset({("cup", "in", "cabinet"), ("plate", "on", "cabinet")}),
    ),
    Image(frozenset({"cup", "cabinet"}), frozenset({("cabinet", "near", "cup")})),
    Image(frozenset({"cup", "plate"}), frozenset({("cup", "on", "plate")})),
    Image(frozenset({"cabinet"})),
    Image(frozenset({"plate"})),
]


def test_calc_phi_hand_computed() -> None:
    phi = calc_phi("cup", "cabinet", IMAGES, "in")
    assert (phi.together, phi.without_v, phi.without_w, phi.neither, phi.either) == (
        Fraction(1, 4),
        Fraction(1, 4),
        Fraction(1, 4),
        Fraction(1, 4),
        4,
    )
    assert calc_phi("cup", "cabinet", IMAGES).together == Fraction(2, 4)
    # The relation is directed: rel(cabinet, in, cup) never occurs.
    assert calc_phi("cabinet", "cup", IMAGES, "in").together == 0
    # cabinet near cup: image 2 only.
    assert calc_phi("cabinet", "cup", IMAGES, "near").together == Fraction(1, 4)
    # plate/cabinet by hand: either = images 1-5 -> N = 5; rel(plate, on, cabinet): 1 -> 1/5;
    # plate without cabinet: 3, 5 -> 2/5; cabinet without plate: 2, 4 -> 2/5.
    p = calc_phi("plate", "cabinet", IMAGES, "on")
    assert (p.together, p.without_v, p.without_w, p.either) == (
        Fraction(1, 5),
        Fraction(2, 5),
        Fraction(2, 5),
        5,
    )


def test_calc_phi_undefined_without_images() -> None:
    with pytest.raises(EngineError, match="no image contains `bed` or `lamp`"):
        calc_phi("bed", "lamp", IMAGES)


def test_learned_facts_round_trip(tmp_path: Path) -> None:
    lines = learned_facts(IMAGES)
    assert 'potential(cup, in, cabinet, "0.25").' in lines
    assert 'potential(cabinet, near, cup, "0.25").' in lines
    assert 'potential_cooccur(cabinet, cup, "0.5").' in lines
    assert 'potential_neither(cabinet, cup, "0.25").' in lines
    assert 'potential_without(cup, cabinet, "0.25").' in lines
    out = tmp_path / "learned.lp"
    write_learned(out, lines, ["GENERATED", ""])
    assert out.read_text().startswith("% GENERATED\n%\n")
    assert not list(tmp_path.glob(".learned.lp.*"))  # the temp file was renamed away
    pots = ScenePotentials.load(out)
    assert pots.together[("cup", "in", "cabinet")] == pytest.approx(0.25)
    assert pots.without[("cabinet", "cup")] == pytest.approx(0.25)


def test_relation_model_is_seeded() -> None:
    from domains.search.data import Scene, VisualGenome
    from domains.search.potentials import RelationSpec

    scenes = [
        Scene("s1", "kitchen", ("cup", "cabinet", "plate"), ("Cup", "Cabinet", "Plate"))
    ]
    vg = VisualGenome({}, {"on": 10, "in": 5}, {})
    spec = RelationSpec(("on", "in"), 1.0, 0.5, 2)
    a = RelationModel.build(scenes, vg, spec, 3)
    b = RelationModel.build(scenes, vg, spec, 3)
    assert a == b
    rels = a.relations(scenes[0].objects, np.random.default_rng(1))
    assert len(rels) == 3  # rate 1: every object gets one relation
    assert all(p in ("on", "in") and s != o for s, p, o in rels)
    assert rels == b.relations(scenes[0].objects, np.random.default_rng(1))


def test_learned_lp_is_reproducible(tmp_path: Path) -> None:
    # Same seed, same numbers: rebuilding with seed 0 gives the same file.
    # (The file is derived from the data set, which carries no redistribution
    # licence, so it is generated where it is needed and never committed.)
    from domains.search.data import SUBDIR, default_data_dir
    from domains.search.potentials import build_learned

    if not (default_data_dir() / SUBDIR).is_dir():
        pytest.skip("../shared/data/sarp_scene_graphs is absent")
    # one bathroom placement per scene keeps the test quick
    kw = dict(seed=0, rooms=["bathroom"], placements=1)
    first = build_learned(None, out=tmp_path / "a" / "learned.lp", **kw)
    second = build_learned(None, out=tmp_path / "b" / "learned.lp", **kw)
    assert first.read_text() == second.read_text()
    assert "SYNTHETIC" in first.read_text()


def test_docstring_examples_hold() -> None:
    import doctest

    import domains.search.corpp
    import domains.search.network
    import domains.search.potentials

    for module in (
        domains.search.potentials,
        domains.search.network,
        domains.search.corpp,
    ):
        result = doctest.testmod(module)
        assert result.attempted > 0 and result.failed == 0, module.__name__
