"""Pr(Q | V) of SARP against brute-force enumeration of the location network."""

from __future__ import annotations

import itertools

import pytest

from engine.markov import posterior_target_location, scene_graph_network
from engine.scene_graph import GlobalSceneGraph, ScenePotentials

POTS = ScenePotentials.from_text(
    'potential(cup, in, cabinet, "0.4").\n'
    'potential_cooccur(cabinet, cup, "0.5"). potential_neither(cabinet, cup, "1.5").\n'
    'potential_without(cup, cabinet, "0.2"). potential_without(cabinet, cup, "0.3").\n'
    'potential_cooccur(cup, plate, "0.3"). potential_neither(cup, plate, "2").\n'
    'potential_without(cup, plate, "0.4"). potential_without(plate, cup, "0.3").\n'
    'potential_cooccur(cabinet, plate, "0.1"). potential_neither(cabinet, plate, "1").\n'
    'potential_without(cabinet, plate, "0.5"). potential_without(plate, cabinet, "0.4").\n'
)
LOCS = ["l1", "l2", "l3"]


def psi(a: str, b: str, la: str, lb: str, rels: tuple = ()) -> float:
    together, apart = POTS.pair(a, b, rels)
    return together if la == lb else apart


def test_single_observation_hand_derived() -> None:
    # cabinet seen at l1, no relation shown: Pr(cup = l1) = 0.5*1.5 / (0.5*1.5 + 2 * 0.2*0.3).
    g = GlobalSceneGraph.from_text("detected(cabinet, l1).")
    post = posterior_target_location(g, POTS, "cup", LOCS)
    want = 0.75 / (0.75 + 2 * 0.06)
    assert post["l1"] == pytest.approx(want, abs=1e-12)
    assert post["l2"] == pytest.approx(post["l3"])


def test_hidden_object_against_brute_force() -> None:
    # cabinet seen at l1; plate is hidden (location unknown).  The network is the
    # triangle cup-plate-cabinet with cabinet observed; enumerate Pr(cup, plate)
    # over all 3 x 3 assignments here, independently of engine.markov.
    g = GlobalSceneGraph.from_text("detected(cabinet, l1).")
    post = posterior_target_location(
        g, POTS, "cup", LOCS, hidden=["plate"], method="exact"
    )
    loopy = posterior_target_location(
        g, POTS, "cup", LOCS, hidden=["plate"], method="loopy"
    )
    weights = dict.fromkeys(LOCS, 0.0)
    for cup, plate in itertools.product(LOCS, LOCS):
        weights[cup] += (
            psi("cup", "cabinet", cup, "l1")
            * psi("cup", "plate", cup, plate)
            * psi("plate", "cabinet", plate, "l1")
        )
    z = sum(weights.values())
    for loc in LOCS:
        assert post[loc] == pytest.approx(weights[loc] / z, abs=1e-9)
        assert loopy[loc] == pytest.approx(
            weights[loc] / z, abs=1e-9
        )  # evidence leaves a tree


def test_observed_relation_uses_its_potential() -> None:
    g = GlobalSceneGraph.from_text(
        "detected(cabinet, l2). detected(cup, l2). rel(cup, in, cabinet)."
    )
    net, evidence = scene_graph_network(g, POTS, "plate", LOCS)
    assert evidence == {"cabinet@l2": "l2", "cup@l2": "l2"}
    # The target's own detections are not evidence; plate is the target here.
    post = net.query("plate", evidence)
    w = {
        loc: psi("plate", "cabinet", loc, "l2") * psi("plate", "cup", loc, "l2")
        for loc in LOCS
    }
    z = sum(w.values())
    assert post == pytest.approx({loc: w[loc] / z for loc in LOCS}, abs=1e-12)


def test_no_evidence_is_uniform_and_floor_applies() -> None:
    post = posterior_target_location(GlobalSceneGraph(), POTS, "cup", LOCS)
    assert post == pytest.approx(dict.fromkeys(LOCS, 1 / 3))
    zero = ScenePotentials.from_text(
        'potential_cooccur(a, b, "0.5"). potential_without(a, b, "0"). potential_without(b, a, "0.5").'
    )
    g = GlobalSceneGraph.from_text("detected(b, l1).")
    assert posterior_target_location(g, zero, "a", LOCS)["l1"] == pytest.approx(1.0)
    floored = posterior_target_location(g, zero, "a", LOCS, floor=0.25)["l1"]
    assert floored == pytest.approx(0.5 / (0.5 + 2 * 0.25))


def test_loopy_close_on_a_loopy_scene_network() -> None:
    # cup (target), hidden plate and cabinet form a triangle, so loopy BP is
    # approximate; a bowl seen at l2 (related to cabinet only) breaks the
    # symmetry between locations.  Reference: enumeration of all 3^3
    # assignments here.  The couplings are strong (together/apart up to 12x),
    # so loopy BP over-counts around the loop: stated tolerance 0.05
    # (observed 0.036).  "auto" picks exact on a network this small.
    extra = ScenePotentials.from_text(
        'potential_cooccur(bowl, cabinet, "0.6"). potential_neither(bowl, cabinet, "1").'
        'potential_without(bowl, cabinet, "0.2"). potential_without(cabinet, bowl, "0.2").'
    )
    pots = ScenePotentials(
        POTS.together,
        {**POTS.cooccur, **extra.cooccur},
        {**POTS.without, **extra.without},
        {**POTS.neither, **extra.neither},
    )
    g = GlobalSceneGraph.from_text("detected(bowl, l2).")
    net, ev = scene_graph_network(g, pots, "cup", LOCS, hidden=["plate", "cabinet"])
    assert ev == {"bowl@l2": "l2"}

    def pair(a: str, b: str, la: str, lb: str) -> float:
        together, apart = pots.pair(a, b)
        return together if la == lb else apart

    weights = dict.fromkeys(LOCS, 0.0)
    for cup, plate, cab in itertools.product(LOCS, LOCS, LOCS):
        weights[cup] += (
            pair("cup", "plate", cup, plate)
            * pair("cup", "cabinet", cup, cab)
            * pair("plate", "cabinet", plate, cab)
            * pair("bowl", "cabinet", "l2", cab)
        )
    z = sum(weights.values())
    want = {loc: weights[loc] / z for loc in LOCS}
    assert max(want.values()) - min(want.values()) > 0.01  # not the uniform answer
    loopy = net.infer(ev, method="loopy")
    assert loopy.converged and loopy.treewidth == 2
    assert loopy.marginals["cup"] == pytest.approx(want, abs=0.05)
    auto = net.infer(ev, method="auto")
    assert auto.method == "exact"
    assert auto.marginals["cup"] == pytest.approx(want, abs=1e-12)


def test_merge_leaves_the_old_graph_unchanged() -> None:
    g0 = GlobalSceneGraph.from_text("detected(cabinet, l1).")
    g1 = g0.merge(GlobalSceneGraph.from_text("detected(plate, l2).").locals()[0])
    assert len(g0) == 1 and len(g1) == 2


def test_relation_threshold_drops_pairs_never_related() -> None:
    # POTS relates cup and cabinet (potential(cup, in, cabinet) = 0.4) but
    # never cup and plate: with min_relation 0.1 a plate seen at l1 says
    # nothing (uniform), a cabinet still gives the hand-derived
    # 0.5*1.5 / (0.5*1.5 + 2 * 0.2*0.3) at l1.
    assert POTS.relation_strength("cup", "cabinet") == 0.4
    assert POTS.relation_strength("cabinet", "cup") == 0.4
    assert POTS.relation_strength("cup", "plate") == 0.0
    plate = GlobalSceneGraph.from_text("detected(plate, l1).")
    p = posterior_target_location(plate, POTS, "cup", LOCS, min_relation=0.1)
    assert p == pytest.approx(dict.fromkeys(LOCS, 1 / 3), abs=1e-12)
    # without the threshold the plate pulls the cup to l1: 0.3*2 vs 0.4*0.3.
    p0 = posterior_target_location(plate, POTS, "cup", LOCS)
    assert p0["l1"] == pytest.approx(0.6 / (0.6 + 2 * 0.12), abs=1e-12)
    cab = GlobalSceneGraph.from_text("detected(cabinet, l1).")
    p = posterior_target_location(cab, POTS, "cup", LOCS, min_relation=0.1)
    assert p["l1"] == pytest.approx(0.75 / (0.75 + 2 * 0.06), abs=1e-12)
    p = posterior_target_location(cab, POTS, "cup", LOCS, min_relation=0.5)
    assert p == pytest.approx(dict.fromkeys(LOCS, 1 / 3), abs=1e-12)
