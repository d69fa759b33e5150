"""Every reported relation in Pr(Q | V), against a brute-force enumeration.

Where the reference comes from: ``_scene_posterior`` below enumerates, with
plain Python and numpy (no engine.markov, no domains.search.network), the
joint of a tiny world (three locations; a cup as the target, a cabinet and a
plate as its partners) under this generative model:

* locations: ``Pr(x) ∝ prod over type pairs psi(x_a, x_b)``, the network's
  CALCphi prior (``pair_table``, rewritten by hand in ``_psi``);
* which relations hold: for every ordered pair ``(a, b)`` standing at one
  location, ``rel(a, p, b)`` for one predicate ``p`` with probability
  ``rho_p = together(a, p, b) / cooccur(a, b)`` (``relation_ratio``), none
  with ``1 - sum_p rho_p``; none for a pair apart.  Each ordered pair
  independently: approximation (i) of docs/experiments/search.md, design
  (b), which the network keeps (the world's generator gives each object one
  partner at most);
* each look: every random draw of :func:`domains.search.world.detect`
  enumerated: each type at the location seen with ``accuracy``, each one
  elsewhere with ``false_positive``; each held relation between two seen
  objects at the location reported with ``relation_accuracy``; each falsely
  seen object, if another object was seen, given with ``false_relation``
  one relation to one of them (uniform) with one predicate (uniform).  The
  probability of the observed local scene graph is the sum over the draws
  that produce exactly it (``_look_probability``; ``test_enumerator_matches
  _detect`` checks it against frequencies of ``detect`` itself).

The posterior of the cup given every look (its own detections included) is
then compared with the network's: ``Pr(Q | V)`` times the cup's detection
likelihood (which SARP keeps in the POMDP's belief ``b``, Algorithm 4).  The
scenes are sampled from the same model with ``detect`` itself.  The network
is exact under approximation (i), so they agree to rounding (1e-12);
``partner_relations=False`` (the target's relations alone, approximation
(ii)) does not, which the last assertion checks.
"""

from __future__ import annotations

import itertools
from collections import Counter

import numpy as np
import pytest

from domains.search.network import look_likelihood, noisy_posterior
from domains.search.world import DetectorSpec, World, detect
from engine.scene_graph import GlobalSceneGraph, LocalSceneGraph, ScenePotentials

LOCS = ("l1", "l2", "l3")
TYPES = ("cup", "cabinet", "plate")
PREDS = ("in", "on", "near")
ACC, FP, RA, FR = 0.7, 0.1, 0.8, 0.4

# Relations in both directions, two predicates for one pair, one pair
# related in neither direction's data for some predicates.
POTS = ScenePotentials.from_text(
    """
    potential(cup, in, cabinet, "0.3").
    potential(cup, on, cabinet, "0.1").
    potential(plate, on, cup, "0.15").
    potential(cup, on, plate, "0.05").
    potential(plate, in, cabinet, "0.3").
    potential(cabinet, near, plate, "0.1").
    potential_cooccur(cabinet, cup, "0.6").
    potential_without(cup, cabinet, "0.2"). potential_without(cabinet, cup, "0.3").
    potential_cooccur(cup, plate, "0.3").
    potential_without(cup, plate, "0.4"). potential_without(plate, cup, "0.3").
    potential_cooccur(cabinet, plate, "0.5").
    potential_without(cabinet, plate, "0.2"). potential_without(plate, cabinet, "0.3").
    """
)
TOGETHER = {
    ("cup", "in", "cabinet"): 0.3,
    ("cup", "on", "cabinet"): 0.1,
    ("plate", "on", "cup"): 0.15,
    ("cup", "on", "plate"): 0.05,
    ("plate", "in", "cabinet"): 0.3,
    ("cabinet", "near", "plate"): 0.1,
}
COOCCUR = {
    frozenset(("cabinet", "cup")): 0.6,
    frozenset(("cup", "plate")): 0.3,
    frozenset(("cabinet", "plate")): 0.5,
}
WITHOUT = {
    ("cup", "cabinet"): 0.2,
    ("cabinet", "cup"): 0.3,
    ("cup", "plate"): 0.4,
    ("plate", "cup"): 0.3,
    ("cabinet", "plate"): 0.2,
    ("plate", "cabinet"): 0.3,
}
SPEC = DetectorSpec(ACC, FP, RA, FR, PREDS)


def _psi(a: str, b: str, xa: int, xb: int) -> float:
    """CALCphi's pair table by hand: cooccur on the diagonal, else
    sqrt(without * without) / (K - 1)."""
    if xa == xb:
        return COOCCUR[frozenset((a, b))]
    return float(np.sqrt(WITHOUT[(a, b)] * WITHOUT[(b, a)])) / (len(LOCS) - 1)


def _holding_options(a: str, b: str, together: bool) -> list[tuple[str | None, float]]:
    """The relation ``a -> b`` that holds: (predicate or None, probability)."""
    if not together:
        return [(None, 1.0)]
    rho = {
        p: v / COOCCUR[frozenset((a, b))]
        for (s, p, o), v in TOGETHER.items()
        if (s, o) == (a, b)
    }
    return [(None, 1.0 - sum(rho.values())), *rho.items()]


def _look_probability(
    x: dict[str, str], held: frozenset, look: LocalSceneGraph
) -> float:
    """Pr(detect returns exactly ``look`` | placement ``x``, relations ``held``),
    by enumerating detect's draws (module docstring)."""
    loc = look.location
    seen = set(look.objects)
    p_seen = 1.0
    for t in TYPES:
        rate = ACC if x[t] == loc else FP
        p_seen *= rate if t in seen else 1.0 - rate
    true = sorted(r for r in held if r[0] in seen and r[2] in seen and x[r[0]] == loc)
    false_options = []
    for o in sorted(t for t in seen if x[t] != loc):
        others = sorted(seen - {o})
        opts: list[tuple[tuple | None, float]] = [(None, 1.0 - FR if others else 1.0)]
        for q in others:
            for p in PREDS:
                opts.append(((o, p, q), FR / (len(others) * len(PREDS))))
        false_options.append(opts)
    want = frozenset(look.relations)
    total = 0.0
    for mask in itertools.product((True, False), repeat=len(true)):
        p_true = float(np.prod([RA if k else 1.0 - RA for k in mask]))
        rels = {r for r, k in zip(true, mask, strict=True) if k}
        for choice in itertools.product(*false_options):
            got = rels | {r for r, _ in choice if r is not None}
            if frozenset(got) == want:
                total += p_true * float(np.prod([q for _, q in choice]))
    return p_seen * total


def _worlds():
    """Every (placement, held relations, prior probability), normalised."""
    out = []
    pairs = [(a, b) for a in TYPES for b in TYPES if a != b]
    for xs in itertools.product(LOCS, repeat=len(TYPES)):
        x = dict(zip(TYPES, xs, strict=True))
        p_x = 1.0
        for i, a in enumerate(TYPES):
            for b in TYPES[i + 1 :]:
                p_x *= _psi(a, b, LOCS.index(x[a]), LOCS.index(x[b]))
        options = [_holding_options(a, b, x[a] == x[b]) for a, b in pairs]
        for combo in itertools.product(*options):
            held = frozenset(
                (a, p, b) for (a, b), (p, _) in zip(pairs, combo, strict=True) if p
            )
            p_h = float(np.prod([q for _, q in combo]))
            if p_h > 0.0:
                out.append((x, held, p_x * p_h))
    z = sum(w for *_, w in out)
    return [(x, h, w / z) for x, h, w in out]


WORLDS = _worlds()


def _scene_posterior(looks: list[LocalSceneGraph]) -> np.ndarray:
    """Pr(cup = l | every look) by brute force."""
    post = np.zeros(len(LOCS))
    for x, held, w in WORLDS:
        p = w
        for look in looks:
            p *= _look_probability(x, held, look)
            if p == 0.0:
                break
        post[LOCS.index(x["cup"])] += p
    return post / post.sum()


def _sample_scenes(n: int, seed: int) -> list[list[LocalSceneGraph]]:
    """Scenes of 1-3 looks drawn from the model with ``detect`` itself, kept
    when the cabinet and the plate were each seen at least once (so both are
    variables of the network)."""
    rng = np.random.default_rng(seed)
    weights = np.array([w for *_, w in WORLDS])
    scenes = []
    while len(scenes) < n:
        x, held, _ = WORLDS[int(rng.choice(len(WORLDS), p=weights))]
        world = World("X", LOCS, dict(x), held)
        k = int(rng.integers(1, 4))
        looks = [detect(world, LOCS[int(rng.integers(3))], SPEC, rng) for _ in range(k)]
        seen = set().union(*(set(g.objects) for g in looks))
        if {"cabinet", "plate"} <= seen:
            scenes.append(looks)
    return scenes


def _network(looks: list[LocalSceneGraph], **kw) -> np.ndarray:
    graph = GlobalSceneGraph()
    for g in looks:
        graph = graph.merge(g)
    visited = sorted({g.location for g in looks})
    got = noisy_posterior(
        graph, visited, POTS, "cup", LOCS, accuracy=ACC, false_positive=FP,
        looks=looks, relation_accuracy=RA, false_relation=FR,
        n_predicates=len(PREDS), **kw,
    )
    q = np.array([got[x] for x in LOCS]) * look_likelihood(LOCS, looks, "cup", ACC, FP)
    return q / q.sum()


def test_enumerator_matches_detect() -> None:
    # The reference's look probability against frequencies of detect() on one
    # world: everything at l1 except the plate, the cup in the cabinet and
    # the cabinet near the plate held (the latter apart, so never reported).
    x = {"cup": "l1", "cabinet": "l1", "plate": "l2"}
    held = frozenset({("cup", "in", "cabinet"), ("cabinet", "near", "plate")})
    world = World("X", LOCS, x, held)
    rng = np.random.default_rng(3)
    n = 40000
    counts = Counter()
    for _ in range(n):
        g = detect(world, "l1", SPEC, rng)
        counts[(frozenset(g.objects), frozenset(g.relations))] += 1
    total = 0.0
    for (objs, rels), c in counts.most_common(12):
        look = LocalSceneGraph("l1", tuple(sorted(objs)), tuple(sorted(rels)))
        p = _look_probability(x, held, look)
        total += p
        # binomial standard error at most 0.0025 here; 0.012 is ~5 sigma.
        assert p == pytest.approx(c / n, abs=0.012), (objs, rels)
    assert total > 0.8  # the checked outcomes carry most of the mass


def test_partner_relations_match_the_brute_force() -> None:
    scenes = _sample_scenes(40, seed=7)
    errors, errors_alone = [], []
    for looks in scenes:
        want = _scene_posterior(looks)
        errors.append(np.abs(_network(looks) - want).max())
        errors_alone.append(
            np.abs(_network(looks, partner_relations=False) - want).max()
        )
    assert max(errors) < 1e-12
    # Reading the target's relations alone is measurably off on some scene.
    assert max(errors_alone) > 1e-3


def test_partner_relation_by_hand() -> None:
    # One look at l1: cabinet and plate seen, the cup not; reported
    # rel(plate, in, cabinet).  The cup's relations play no part; the
    # plate's one relation is a true one (plate and cabinet at l1, rho =
    # 0.3 / 0.5, reported with 0.8) or a hallucination (plate elsewhere,
    # 0.4 / (1 * 3)); plate at l1 with the cabinet elsewhere cannot report
    # it.  The cabinet reported none: 1 - rho(cabinet, near, plate) * 0.8 =
    # 1 - 0.2 * 0.8 with the plate there, 1 with the plate elsewhere (at
    # l1), 0.6 when its own detection is false.
    look = LocalSceneGraph("l1", ("cabinet", "plate"), (("plate", "in", "cabinet"),))
    want = _scene_posterior([look])
    got = _network([look])
    assert got == pytest.approx(want, abs=1e-12)
    plate = np.array([[0.8 * 0.6, 0.0, 0.0]] + [[0.4 / 3] * 3] * 2)  # [x_p, x_c]
    cab = np.array([[1 - 0.2 * 0.8, 1.0, 1.0]] + [[0.6] * 3] * 2)  # [x_c, x_p]
    det = np.array([ACC, FP, FP])
    post = np.zeros(3)
    for q, c, p in itertools.product(range(3), repeat=3):
        w = _psi("cup", "cabinet", q, c) * _psi("cup", "plate", q, p)
        w *= _psi("cabinet", "plate", c, p) * plate[p, c] * cab[c, p]
        post[q] += w * det[c] * det[p] * (1 - ACC if q == 0 else 1 - FP)
    assert got == pytest.approx(post / post.sum(), abs=1e-12)


def report(n: int = 300, seed: int = 11) -> str:
    """The measurement quoted in docs/experiments/search.md: the largest and
    the quantiles of ``max_l |error|`` of the network, with and without the
    partners' relations, against the brute force on ``n`` sampled scenes.
    From the repository root (about 15 CPU seconds for 300 scenes)::

        python -c "import sys; sys.path.insert(1, 'tests/domains/search');
        import test_search_partner_relations as t; print(t.report())"
    """
    lines = []
    scenes = _sample_scenes(n, seed)
    want = [_scene_posterior(looks) for looks in scenes]
    variants = (
        ("every relation", {}),
        ("target's alone", {"partner_relations": False}),
    )
    for name, kw in variants:
        e = np.array(
            [
                np.abs(_network(looks, **kw) - w).max()
                for looks, w in zip(scenes, want, strict=True)
            ]
        )
        q99, q90, q50 = np.percentile(e, [99, 90, 50])
        lines.append(
            f"{name}: max {e.max():.3g}, 99th {q99:.3g}, 90th {q90:.3g},"
            f" median {q50:.3g}"
        )
    return "\n".join(lines)

