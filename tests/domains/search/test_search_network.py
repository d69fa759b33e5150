"""Pr(Q | V) with the detector in the network (domains/search/network.py).

Reference values are hand-derived or brute-force enumerations over every
joint assignment, written here with plain numpy, independent of
engine.markov.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from domains.search.network import (
    detection_likelihood,
    noisy_network,
    noisy_posterior,
    pair_table,
)
from engine.scene_graph import GlobalSceneGraph, ScenePotentials

LOCS = ("l1", "l2", "l3")

# cup-cabinet: related (potential >= 0.1), together 0.6, without 0.2 / 0.3;
# cup-plate: related, together 0.3, without 0.4 / 0.3;
# cabinet-plate: related, together 0.5, without 0.2 / 0.3.
POTS = ScenePotentials.from_text(
    """
    potential(cup, in, cabinet, "0.5").
    potential(plate, on, cup, "0.2").
    potential(plate, in, cabinet, "0.4").
    potential_cooccur(cabinet, cup, "0.6").
    potential_without(cup, cabinet, "0.2"). potential_without(cabinet, cup, "0.3").
    potential_neither(cabinet, cup, "2").
    potential_cooccur(cup, plate, "0.3").
    potential_without(cup, plate, "0.4"). potential_without(plate, cup, "0.3").
    potential_cooccur(cabinet, plate, "0.5").
    potential_without(cabinet, plate, "0.2"). potential_without(plate, cabinet, "0.3").
    """
)


def _psi(a: str, b: str) -> np.ndarray:
    """The table of pair_table by hand: together on the diagonal, else
    sqrt(without * without) / (K - 1)."""
    t = {("cabinet", "cup"): 0.6, ("cup", "plate"): 0.3, ("cabinet", "plate"): 0.5}
    w = {
        ("cup", "cabinet"): 0.2,
        ("cabinet", "cup"): 0.3,
        ("cup", "plate"): 0.4,
        ("plate", "cup"): 0.3,
        ("cabinet", "plate"): 0.2,
        ("plate", "cabinet"): 0.3,
    }
    key = tuple(sorted((a, b)))
    off = np.sqrt(w[(a, b)] * w[(b, a)]) / (len(LOCS) - 1)
    return np.where(np.eye(len(LOCS), dtype=bool), t[key], off)


def test_pair_table_by_hand() -> None:
    got = pair_table(POTS, "cup", "cabinet", 3)
    # 0.6 on the diagonal; sqrt(0.2 * 0.3) / 2 = 0.122474 elsewhere.
    assert got is not None
    assert got[0, 0] == pytest.approx(0.6) and got[0, 1] == pytest.approx(0.1224745)
    assert pair_table(POTS, "cup", "cabinet", 3, floor=0.7)[0, 1] == pytest.approx(0.7)
    assert pair_table(POTS, "cup", "vase", 3) is None


def test_detection_likelihood_by_hand() -> None:
    # Looked at l1 and l2, seen at l2 only; accuracy 0.7, false positive 0.1.
    got = detection_likelihood(LOCS, ["l1", "l2"], ["l2"], 0.7, 0.1)
    # X = l1: missed at l1 (0.3), false positive at l2 (0.1)   -> 0.03
    # X = l2: not reported at l1 (0.9), seen at l2 (0.7)        -> 0.63
    # X = l3: not reported at l1 (0.9), false positive at l2    -> 0.09
    assert got == pytest.approx([0.03, 0.63, 0.09])
    # nothing visited: no information
    assert detection_likelihood(LOCS, [], [], 0.7, 0.1) == pytest.approx([1, 1, 1])


def _brute_force(graph_text: str, visited: list[str], acc: float, fp: float) -> dict:
    """Pr(cup | V) by summing the full joint over cup, cabinet, plate."""
    g = GlobalSceneGraph.from_text(graph_text)
    types = ["cup", "cabinet", "plate"]
    like = {
        t: detection_likelihood(LOCS, visited, g.locations_of(t), acc, fp)
        for t in types[1:]
    }
    post = np.zeros(len(LOCS))
    for x in itertools.product(range(len(LOCS)), repeat=3):
        p = like["cabinet"][x[1]] * like["plate"][x[2]]
        for i, j in ((0, 1), (0, 2), (1, 2)):
            p *= _psi(types[i], types[j])[x[i], x[j]]
        post[x[0]] += p
    post /= post.sum()
    return dict(zip(LOCS, post, strict=True))


@pytest.mark.parametrize(
    "text, visited",
    [
        ("detected(cabinet, l1). detected(plate, l2).", ["l1", "l2"]),
        # the cabinet seen twice (one a false positive), the cup itself seen too
        (
            "detected(cabinet, l1). detected(cabinet, l3). detected(plate, l1)."
            " detected(cup, l2).",
            ["l1", "l2", "l3"],
        ),
    ],
)
def test_posterior_against_brute_force(text: str, visited: list[str]) -> None:
    g = GlobalSceneGraph.from_text(text)
    got = noisy_posterior(
        g, visited, POTS, "cup", LOCS, accuracy=0.7, false_positive=0.1
    )
    want = _brute_force(text, visited, 0.7, 0.1)
    assert got == pytest.approx(want, abs=1e-9)


def test_target_detections_are_left_to_the_pomdp() -> None:
    """V excludes the target: its detection is the POMDP's observation (in b)."""
    base = "detected(cabinet, l1)."
    with_cup = base + " detected(cup, l3)."
    args = dict(accuracy=0.7, false_positive=0.1)
    a = noisy_posterior(
        GlobalSceneGraph.from_text(base), ["l1", "l3"], POTS, "cup", LOCS, **args
    )
    b = noisy_posterior(
        GlobalSceneGraph.from_text(with_cup), ["l1", "l3"], POTS, "cup", LOCS, **args
    )
    assert a == pytest.approx(b)
    net = noisy_network(
        GlobalSceneGraph.from_text(with_cup), ["l1", "l3"], POTS, "cup", LOCS, **args
    )
    assert set(net.variables) == {"cup", "cabinet"}


def test_perfect_detector_clamps_the_object() -> None:
    # accuracy 1, false positive 0, all looked at: the cabinet is at l1 for
    # sure, so Pr(cup = l) is proportional to psi(l, l1): 0.6 at l1 and
    # 0.1224745 at l2, l3 -> 0.6 / (0.6 + 2 * 0.1224745) = 0.710102.
    g = GlobalSceneGraph.from_text("detected(cabinet, l1).")
    got = noisy_posterior(g, LOCS, POTS, "cup", LOCS, accuracy=1.0, false_positive=0.0)
    assert got["l1"] == pytest.approx(0.6 / (0.6 + 2 * 0.1224745), abs=1e-6)


def test_hidden_types_and_relation_filter() -> None:
    # a hidden type never seen and nothing looked at adds nothing: uniform.
    g = GlobalSceneGraph()
    got = noisy_posterior(
        g, [], POTS, "cup", LOCS, accuracy=0.7, false_positive=0.1, hidden=["cabinet"]
    )
    assert got == pytest.approx(dict.fromkeys(LOCS, 1 / 3))
    # min_relation above every relation potential: no edges, so uniform too.
    g = GlobalSceneGraph.from_text("detected(cabinet, l1).")
    net = noisy_network(
        g, LOCS, POTS, "cup", LOCS, accuracy=0.7, false_positive=0.1, min_relation=0.9
    )
    assert net.query("cup") == pytest.approx(dict.fromkeys(LOCS, 1 / 3))


def test_unseen_related_type_with_presence_by_hand() -> None:
    # One look at l1 saw nothing.  The cabinet (related to the cup) was never
    # detected; presence 0.5 gives it the values l1, l2, l3, absent with unary
    # 0.5/3 * 0.3 at l1 (missed there), 0.5/3 * 0.9 elsewhere (no false
    # positive) and 0.5 for absent; psi(cup, absent) is the row mean
    # (0.6 + 2 * off) / 3.  The plate has presence 0: left out.  By hand:
    #   Pr(cup = l1) ~ 0.6 * u1 + off * u2 * 2 + mean * 0.5
    #   Pr(cup = l2) ~ off * u1 + 0.6 * u2 + off * u2 + mean * 0.5 (= l3)
    from engine.scene_graph import LocalSceneGraph

    off = np.sqrt(0.2 * 0.3) / 2
    mean = (0.6 + 2 * off) / 3
    u1, u2 = 0.5 / 3 * 0.3, 0.5 / 3 * 0.9
    p1 = 0.6 * u1 + 2 * off * u2 + mean * 0.5
    p2 = off * u1 + 0.6 * u2 + off * u2 + mean * 0.5
    want = np.array([p1, p2, p2]) / (p1 + 2 * p2)
    looks = [LocalSceneGraph("l1", (), ())]
    kw = dict(accuracy=0.7, false_positive=0.1, min_relation=0.1, looks=looks)
    got = noisy_posterior(
        GlobalSceneGraph(), ["l1"], POTS, "cup", LOCS,
        presence={"cabinet": 0.5, "plate": 0.0, "cup": 1.0}, **kw,
    )
    assert [got[x] for x in LOCS] == pytest.approx(want.tolist(), abs=1e-9)
    assert got["l1"] < 1 / 3  # no cabinet seen at l1: the cup is less likely there
    # Without presence the unseen cabinet is left out: nothing is known.
    flat = noisy_posterior(GlobalSceneGraph(), ["l1"], POTS, "cup", LOCS, **kw)
    assert [flat[x] for x in LOCS] == pytest.approx([1 / 3] * 3)


def test_every_look_counts_a_revisit() -> None:
    # The cabinet seen at l1 on the first look and missed there on the second.
    # By hand (accuracy 0.7, false positive 0.1), the per-look likelihood is
    #   X = l1: 0.7 * 0.3 = 0.21;  X = l2, l3: 0.1 * 0.9 = 0.09,
    # while the union (seen at l1, one look) gives 0.7 and 0.1.  Pr(cup = x)
    # is then sum_c psi(cup, cabinet)[x, c] * L(c) (the plate was not seen).
    # With one look per location the two likelihoods agree.
    from domains.search.network import look_likelihood
    from engine.scene_graph import LocalSceneGraph

    looks = [LocalSceneGraph("l1", ("cabinet",), ()), LocalSceneGraph("l1", (), ())]
    lik = look_likelihood(LOCS, looks, "cabinet", 0.7, 0.1)
    assert lik == pytest.approx([0.21, 0.09, 0.09])
    g = GlobalSceneGraph().merge(looks[0]).merge(looks[1])
    kw = dict(accuracy=0.7, false_positive=0.1)
    for given, like in ((looks, [0.21, 0.09, 0.09]), (None, [0.7, 0.1, 0.1])):
        want = _psi("cup", "cabinet") @ np.array(like)
        got = noisy_posterior(g, ["l1"], POTS, "cup", LOCS, looks=given, **kw)
        assert [got[x] for x in LOCS] == pytest.approx((want / want.sum()).tolist())
    once = noisy_posterior(g, ["l1"], POTS, "cup", LOCS, looks=looks[:1], **kw)
    assert once == pytest.approx(noisy_posterior(g, ["l1"], POTS, "cup", LOCS, **kw))


def test_target_relation_evidence_by_brute_force() -> None:
    # One look at l1: the cup (target) and the cabinet seen, with
    # rel(cup, in, cabinet).  Detector: accuracy 0.7, false positive 0.1,
    # relation accuracy 0.8; a false detection is given one relation with
    # probability 0.4 (partner among the m = 1 others, predicate among 2).
    from domains.search.network import relation_ratio
    from engine.scene_graph import LocalSceneGraph

    look = LocalSceneGraph("l1", ("cabinet", "cup"), (("cup", "in", "cabinet"),))
    graph = GlobalSceneGraph().merge(look)
    # rho(cup, in, cabinet) = together / cooccur = 0.5 / 0.6 (CALCphi ratios
    # share the denominator "images with either").
    rho = 0.5 / 0.6
    assert relation_ratio(POTS, "cup", "in", "cabinet") == pytest.approx(rho)
    floor = 0.01
    # By hand: Q = l1 (true detection): X_cab = l1 -> 0.8 * rho; X_cab != l1
    # -> no true relation can be reported -> floor.  Q != l1 (hallucinated
    # cup): 0.4 / (1 * 2) whatever X_cab.
    rel = np.full((3, 3), 0.4 / 2)
    rel[0] = [0.8 * rho, floor, floor]
    lik_cab = np.array([0.7, 0.1, 0.1])  # seen at l1 on the one look
    # The cabinet's own relations (none reported; partner_relations): at l1
    # it holds none to the cup in the data (rho = 0), so 1; elsewhere its
    # detection is false and a hallucinated instance carries no relation with
    # probability 1 - 0.4.
    own_cab = np.array([1.0, 0.6, 0.6])
    joint = _psi("cup", "cabinet") * rel * (lik_cab * own_cab)[None, :]
    want = joint.sum(axis=1) / joint.sum()
    got = noisy_posterior(
        graph, ["l1"], POTS, "cup", LOCS, accuracy=0.7, false_positive=0.1,
        floor=floor, looks=[look], relation_accuracy=0.8, false_relation=0.4,
        n_predicates=2, relation_floor=floor,
    )
    assert [got[x] for x in LOCS] == pytest.approx(want.tolist())
    # The same look without the relation: Q = l1 -> 1 - 0.8 * rho at X_cab =
    # l1 (cabinet is the cup's only related partner here), 1 elsewhere;
    # Q != l1 -> 1 - 0.4.
    bare = LocalSceneGraph("l1", ("cabinet", "cup"), ())
    rel = np.full((3, 3), 0.6)
    rel[0] = [1 - 0.8 * rho, 1.0, 1.0]
    joint = _psi("cup", "cabinet") * rel * (lik_cab * own_cab)[None, :]
    want = joint.sum(axis=1) / joint.sum()
    got = noisy_posterior(
        GlobalSceneGraph().merge(bare), ["l1"], POTS, "cup", LOCS, accuracy=0.7,
        false_positive=0.1, floor=floor, looks=[bare], relation_accuracy=0.8,
        false_relation=0.4, n_predicates=2, relation_floor=floor,
    )
    assert [got[x] for x in LOCS] == pytest.approx(want.tolist())
    # A relation the data never showed (rel(cup, on, cabinet): rho = 0):
    # Q = l1 -> relation_floor whatever X_cab; Q != l1 -> 0.4 / 2.  It
    # counts against the detection, as only a hallucination reports it.
    unfit = LocalSceneGraph("l1", ("cabinet", "cup"), (("cup", "on", "cabinet"),))
    rel = np.full((3, 3), 0.4 / 2)
    rel[0] = 1e-4
    joint = _psi("cup", "cabinet") * rel * (lik_cab * own_cab)[None, :]
    want = joint.sum(axis=1) / joint.sum()
    got = noisy_posterior(
        GlobalSceneGraph().merge(unfit), ["l1"], POTS, "cup", LOCS, accuracy=0.7,
        false_positive=0.1, floor=floor, looks=[unfit], relation_accuracy=0.8,
        false_relation=0.4, n_predicates=2, relation_floor=1e-4,
    )
    assert [got[x] for x in LOCS] == pytest.approx(want.tolist())
    assert got["l1"] < 0.01
    # partner_relations=False reads the cup's relations alone: the cabinet's
    # factor drops out (approximation (ii), the network before that option).
    alone = noisy_posterior(
        graph, ["l1"], POTS, "cup", LOCS, accuracy=0.7, false_positive=0.1,
        floor=floor, looks=[look], relation_accuracy=0.8, false_relation=0.4,
        n_predicates=2, relation_floor=floor, partner_relations=False,
    )
    rel = np.full((3, 3), 0.4 / 2)
    rel[0] = [0.8 * rho, floor, floor]
    joint = _psi("cup", "cabinet") * rel * lik_cab[None, :]
    want = joint.sum(axis=1) / joint.sum()
    assert [alone[x] for x in LOCS] == pytest.approx(want.tolist())
    # Without relation_accuracy the relations are not read (the earlier network).
    off = noisy_posterior(graph, ["l1"], POTS, "cup", LOCS, accuracy=0.7,
                          false_positive=0.1, floor=floor, looks=[look])
    plain = _psi("cup", "cabinet") * lik_cab[None, :]
    want = plain.sum(1) / plain.sum()
    assert [off[x] for x in LOCS] == pytest.approx(want.tolist())


def test_target_relation_evidence_on_a_revisit() -> None:
    # Two looks at l1, both with the cup and the cabinet; the relation
    # rel(cup, in, cabinet) reported on the first only.  Whether it holds is
    # one fact of the world: Q = l1, X_cab = l1 -> rho * 0.8 * (1 - 0.8)
    # (held, reported once, missed once; not holding would report nothing
    # twice, which was not seen); X_cab != l1 -> floor; Q != l1 -> the two
    # hallucinated looks, (0.4 / 2) * (1 - 0.4).
    from engine.scene_graph import LocalSceneGraph

    a = LocalSceneGraph("l1", ("cabinet", "cup"), (("cup", "in", "cabinet"),))
    b = LocalSceneGraph("l1", ("cabinet", "cup"), ())
    rho, floor = 0.5 / 0.6, 0.01
    rel = np.full((3, 3), 0.2 * 0.6)
    rel[0] = [rho * 0.8 * 0.2, floor, floor]
    lik_cab = np.array([0.7 * 0.7, 0.1 * 0.1, 0.1 * 0.1])  # cabinet seen on both looks
    # The cabinet's own relations: none on either look; rho(cabinet, *, cup)
    # = 0, so 1 at l1, and two hallucinated looks without one elsewhere.
    lik_cab *= np.array([1.0, 0.6 * 0.6, 0.6 * 0.6])
    joint = _psi("cup", "cabinet") * rel * lik_cab[None, :]
    want = joint.sum(axis=1) / joint.sum()
    got = noisy_posterior(
        GlobalSceneGraph().merge(a).merge(b), ["l1"], POTS, "cup", LOCS,
        accuracy=0.7, false_positive=0.1, floor=floor, looks=[a, b],
        relation_accuracy=0.8, false_relation=0.4, n_predicates=2,
        relation_floor=floor,
    )
    assert [got[x] for x in LOCS] == pytest.approx(want.tolist())


def test_relation_tables_match_the_simulated_detector() -> None:
    # The likelihoods of relation_tables against frequencies of the
    # simulator's own detect() (domains/search/world.py), an independent
    # computation: worlds built by hand for each hidden configuration, the
    # detector run many times, the reported target relations counted.
    # Detector: accuracy 1 and false positive 1, so every type of the scene
    # is seen at l1 (m = 2 others: cabinet and plate); relation accuracy 0.8,
    # false relation 0.4, predicates (in, on).
    from domains.search.network import relation_ratio, relation_tables

    from domains.search.world import DetectorSpec, World, detect
    from engine.scene_graph import LocalSceneGraph

    spec = DetectorSpec(1.0, 1.0, 0.8, 0.4, ("in", "on"))
    rho = relation_ratio(POTS, "cup", "in", "cabinet")
    rng = np.random.default_rng(11)
    n = 6000

    def freq(cup: str, cabinet: str, report: frozenset) -> float:
        """Share of looks at l1 reporting exactly ``report`` as the cup's
        relations to the cabinet (and none to the plate), the relation held
        with probability rho when both stand at l1."""
        hits = 0
        for _ in range(n):
            held = cup == cabinet == "l1" and rng.random() < rho
            w = World(
                "X", LOCS, {"cup": cup, "cabinet": cabinet, "plate": "l1"},
                frozenset({("cup", "in", "cabinet")} if held else ()),
            )
            g = detect(w, "l1", spec, seed=rng)
            cab = frozenset(p for s, p, o in g.relations if s == "cup" and o == "cabinet")
            plate = [r for r in g.relations if r[0] == "cup" and r[2] == "plate"]
            hits += cab == report and not plate
        return hits / n

    def table_value(q: int, x: int, report: frozenset) -> float:
        """Product of the look's two tables (cabinet and plate) at Q = q,
        X_cabinet = x, X_plate = l1."""
        rels = tuple(("cup", p, "cabinet") for p in report)
        look = LocalSceneGraph("l1", ("cabinet", "cup", "plate"), rels)
        tabs = dict(
            (t, f)
            for _, t, f in relation_tables(
                [look], POTS, "cup", LOCS, relation_accuracy=0.8,
                false_relation=0.4, n_predicates=2,
            )
        )
        return float(tabs["cabinet"][q, x] * tabs["plate"][q, 0])

    cases = [
        ("l1", "l1", frozenset({"in"})),  # true detection, relation held and reported
        ("l1", "l1", frozenset()),  # ... not held or not reported
        ("l1", "l2", frozenset()),  # cabinet falsely detected: no true relation
        ("l2", "l1", frozenset({"in"})),  # cup hallucinated, relation to the cabinet
        ("l2", "l1", frozenset({"on"})),
        ("l2", "l1", frozenset()),  # hallucinated, no relation to the cabinet
        ("l3", "l3", frozenset()),
    ]
    for cup, cabinet, report in cases:
        want = freq(cup, cabinet, report)
        got = table_value(LOCS.index(cup), LOCS.index(cabinet), report)
        # 6000 draws: standard error <= 0.0065, so 0.025 is about 4 sigma.
        assert got == pytest.approx(want, abs=0.025), (cup, cabinet, report)
    # By hand: a hallucinated cup names one of its m = 2 partners with one of
    # 2 predicates, 0.4 / (2 * 2); it names none with 1 - 0.4; a true
    # detection with the cabinet there reports rel(cup, in, cabinet) with
    # rho * 0.8.
    assert table_value(1, 0, frozenset({"in"})) == pytest.approx(0.1)
    assert table_value(1, 0, frozenset()) == pytest.approx(0.6)
    assert table_value(0, 0, frozenset({"in"})) == pytest.approx(0.8 * rho)


def test_shipped_ratio_floor_is_below_the_hallucination_rate() -> None:
    # kb/search/network.lp's relation_ratio_floor must stay below the rate at
    # which the shipped detector hallucinates one given relation for a false
    # detection, false_relation / (m * predicates), for as many as m = 100
    # other objects seen at one location (an AI2-THOR scene list has fewer
    # types); otherwise a relation that fits no commonsense would count FOR
    # the detection, as potential_floor (0.01) made it do.
    from domains.search.potentials import relation_ratio_floor
    from domains.search.world import DetectorSpec

    det = DetectorSpec.load()
    floor = relation_ratio_floor()
    assert det.false_relation > 0.0 and det.predicates
    assert 0.0 < floor < det.false_relation / (100 * len(det.predicates))
