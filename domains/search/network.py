"""Pr(Q | V) with the detector in the network: detections are evidence, not facts.

:func:`engine.markov.posterior_target_location` clamps every detected
instance ``type@location`` to its location, as if perception were perfect.
With the search domain's detector (``kb/search/world.lp``: an object present
is seen with probability ``accuracy``, an object of the room that is
elsewhere is reported with probability ``false_positive``) about a third of
the detections at a location are false, and a type is often seen at two
places.  Clamped, each false detection pulls the target with the full CALCphi
odds ratio, so the posterior is over-confident: measured on 200 kitchen
worlds after a full sweep, the locations it gave 0.9-1.0 held the target 56 %
of the time, those it gave 0.0-0.1 held it 10 % of the time
(docs/experiments/search.md, "Calibration").  With a perfect detector the
same network is close to calibrated, so the defect is the evidence model, not
the potentials.

This module builds the same Markov network of CALCphi potentials with one
hidden location variable ``X_t`` per object type ``t`` seen so far (plus the
``hidden`` types of the scaling experiment) instead of one clamped variable
per instance.  Each ``X_t`` gets the likelihood of ``t``'s detection record as
its unary table: for every location the robot has looked at, ``accuracy``
(``1 - accuracy``) when ``t`` was (was not) detected there and ``X_t`` is that
location, ``false_positive`` (``1 - false_positive``) when ``X_t`` is
another.  These are the detector rates the POMDP's own observation model
reads (``kb/search/model.lp``), i.e. what the robot knows about its
detector.  The pairwise tables are CALCphi's ratios scaled for objects
that each stand at exactly one location (:func:`pair_table`), floored, kept
only for pairs related in the data (``relation_threshold``).  The target's
own detections are left out: the POMDP's belief ``b`` already holds them,
and Algorithm 4 multiplies ``Pr(Q | V)`` into ``b``.

Every reported relation is read, as its subject's (:func:`relation_tables`):
the target's and those the other detected objects carry (or lack), since a
falsely detected partner's hallucinated relation, or its missing one, says
something about where that partner really stands.  One approximation is left
(docs/experiments/search.md, design (b), (i)): each ordered pair's relation is
scored on its own (an object's one partner per scene is no constraint of the
network).  ``partner_relations=False`` reads the target's relations alone
(approximation (ii), the network before that option).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from engine.errors import UnknownName, did_you_mean
from engine.markov import MarkovNetwork
from engine.scene_graph import GlobalSceneGraph, LocalSceneGraph, ScenePotentials

__all__ = [
    "detection_likelihood",
    "look_likelihood",
    "noisy_network",
    "noisy_posterior",
    "pair_table",
    "relation_ratio",
    "relation_tables",
]


#: The extra value of a related type that may not be in the room at all.
ABSENT = "absent"


def detection_likelihood(
    locations: Sequence[str],
    visited: Iterable[str],
    seen_at: Iterable[str],
    accuracy: float,
    false_positive: float,
) -> np.ndarray:
    """``L[x] = Pr(the detection record of one type | the type is at x)``.

    Parameters
    ----------
    locations
        The location names, in order (``x`` ranges over them).
    visited
        Locations the robot has perceived (each once; a revisit adds nothing,
        as the global scene graph's merge adds nothing twice).
    seen_at
        Visited locations where the type was detected.
    accuracy, false_positive
        The detector's rates (``detector_accuracy``,
        ``detector_false_positive`` in ``kb/search/world.lp``).

    Examples
    --------
    >>> detection_likelihood(["a", "b"], ["a", "b"], ["a"], 0.7, 0.1).round(4).tolist()
    [0.63, 0.03]
    """
    locs = tuple(locations)
    seen = set(seen_at)
    out = np.ones(len(locs))
    for v in sorted(set(visited)):
        if v not in locs:
            raise UnknownName(
                f"visited location `{v}` is not a location",
                hint=did_you_mean(v, locs),
            )
        here = np.array([x == v for x in locs])
        if v in seen:
            out *= np.where(here, accuracy, false_positive)
        else:
            out *= np.where(here, 1.0 - accuracy, 1.0 - false_positive)
    return out


def look_likelihood(
    locations: Sequence[str],
    looks: Iterable[LocalSceneGraph],
    obj: str,
    accuracy: float,
    false_positive: float,
) -> np.ndarray:
    """``L[x] = Pr(obj's detections on every look | obj is at x)``, one factor per look.

    Unlike :func:`detection_likelihood` (one look per location, the global
    scene graph's union), every look counts: the simulated detector draws
    afresh on each visit, so a location looked at twice gives two
    independent reports.  Folding them into one union treats a type seen on
    either look as one ordinary detection, which over-trusts the union (its
    false-positive rate is ``1 - (1 - false_positive)**2``, not
    ``false_positive``).

    Examples
    --------
    >>> from engine.scene_graph import LocalSceneGraph as G
    >>> looks = [G("a", ("cup",), ()), G("a", (), ())]      # seen once, missed once
    >>> look_likelihood(["a", "b"], looks, "cup", 0.7, 0.1).round(4).tolist()
    [0.21, 0.09]
    """
    locs = tuple(locations)
    out = np.ones(len(locs))
    for look in looks:
        if look.location not in locs:
            raise UnknownName(
                f"looked at location `{look.location}`, which is not a location",
                hint=did_you_mean(look.location, locs),
            )
        here = np.array([x == look.location for x in locs])
        if obj in look.objects:
            out *= np.where(here, accuracy, false_positive)
        else:
            out *= np.where(here, 1.0 - accuracy, 1.0 - false_positive)
    return out


def noisy_network(
    graph: GlobalSceneGraph,
    visited: Iterable[str],
    potentials: ScenePotentials,
    target: str,
    locations: Sequence[str],
    *,
    accuracy: float,
    false_positive: float,
    hidden: Sequence[str] = (),
    floor: float = 0.0,
    min_relation: float = 0.0,
    looks: Sequence[LocalSceneGraph] | None = None,
    presence: Mapping[str, float] | None = None,
    relation_accuracy: float | None = None,
    false_relation: float = 0.0,
    n_predicates: int = 0,
    relation_floor: float = 0.0,
    partner_relations: bool = True,
) -> MarkovNetwork:
    """The SARP network with one hidden location per seen type (module docstring).

    Variables: ``target`` (Q) and every non-target type detected somewhere
    in ``graph`` or listed in ``hidden``, all over ``locations``.  A pair of
    variables gets a table only when the two types have CALCphi potentials,
    co-occur at least once in the data and pass ``min_relation``.  A type
    detected at a location on any visit counts as detected there (the global
    scene graph's union); the likelihood uses one look per location, unless
    ``looks`` (every local scene graph perceived, revisits included) is
    given: then each look is a factor (:func:`look_likelihood`).

    With ``presence`` (``{type: Pr(the type is in a room of this kind)}``)
    and ``looks``, every type related to the target (the same filter) that
    has not been detected is added too, with one more value, ``absent``:
    its unary table is ``presence / K`` times its look likelihood (every look
    missed it) at each location and ``1 - presence`` for ``absent``, and
    ``psi(q, absent)`` is the pair table's row mean (the target's location
    does not depend on a type that is not there).  Without it, a related
    type never seen is left out, so looking at a place and finding none of
    the target's usual receptacles there counted for nothing.  The simulated
    detector reports false positives only for types of the scene, so a
    detected type is present.

    With ``relation_accuracy`` (and ``looks``), the target's own relations
    in the local scene graphs are evidence too (:func:`relation_tables`):
    a true detection's relations follow commonsense (CALCphi's relation
    ratios), a false one's are the detector's hallucinations
    (``false_relation``, ``n_predicates``; ``kb/search/world.lp``), with
    ``relation_floor`` (``relation_ratio_floor``, ``kb/search/network.lp``)
    for a relation the data set never showed.  With ``partner_relations``
    (the default) the relations every other detected type carries are read
    the same way, as their subject's (``relation_tables(subjects=...)``):
    a pairwise table on ``(X_S, X_T)`` for a relation ``S`` may hold to
    ``T``, a unary one on ``X_S`` where the data relate ``S`` to ``T`` with
    no predicate (only ``S``'s hallucination rate is left).  False: the
    target's relations alone (the network before this option).
    """
    locs = tuple(locations)
    visited = tuple(visited)
    where: dict[str, list[str]] = {}
    for _, data in graph.instances():
        if data["type"] != target:
            where.setdefault(data["type"], []).append(data["location"])
    for t in hidden:
        if t != target:
            where.setdefault(t, [])
    types = [target, *sorted(where)]
    variables: dict[str, tuple[str, ...]] = {t: locs for t in types}
    if looks is not None:
        unary = {
            t: look_likelihood(locs, looks, t, accuracy, false_positive)
            for t in types[1:]
        }
    else:
        unary = {
            t: detection_likelihood(locs, visited, where[t], accuracy, false_positive)
            for t in types[1:]
        }
    pairwise = []
    for i, a in enumerate(types):
        for b in types[i + 1 :]:
            if min_relation > 0.0 and potentials.relation_strength(a, b) < min_relation:
                continue
            table = pair_table(potentials, a, b, len(locs), floor)
            if table is not None:
                pairwise.append((a, b, table))
    if presence is not None and looks is not None:
        for t in sorted(presence):
            if t == target or t in variables or not presence[t] > 0.0:
                continue
            if potentials.relation_strength(target, t) < max(min_relation, 1e-12):
                continue
            table = pair_table(potentials, target, t, len(locs), floor)
            if table is None:
                continue
            p = min(float(presence[t]), 1.0)
            variables[t] = (*locs, ABSENT)
            lik = look_likelihood(locs, looks, t, accuracy, false_positive)
            unary[t] = np.append(p / len(locs) * lik, 1.0 - p)
            pairwise.append(
                (target, t, np.hstack([table, table.mean(axis=1, keepdims=True)]))
            )
    if relation_accuracy is not None and looks is not None:
        tables = relation_tables(
            looks,
            potentials,
            target,
            locs,
            relation_accuracy=relation_accuracy,
            false_relation=false_relation,
            n_predicates=n_predicates,
            floor=relation_floor,
            subjects=types if partner_relations else None,
        )
        for s, t, table in tables:
            if s != target and (table == table[:, :1]).all():
                # The likelihood does not depend on X_t (no relation of s to t
                # in the data): a unary factor on X_s, no new edge.
                unary[s] = unary[s] * table[:, 0]
            else:
                pairwise.append((s, t, table))
    return MarkovNetwork(variables, pairwise, unary)


def relation_ratio(potentials: ScenePotentials, a: str, p: str, b: str) -> float:
    """``Pr(rel(a, p, b) | a and b in one image)`` from CALCphi's ratios.

    CALCphi's ``together[(a, p, b)]`` and ``cooccur[(a, b)]`` share their
    denominator (images with ``a`` or ``b``), so their quotient is the share
    of the images with both that hold the relation; 0 without data.
    """
    both = potentials.cooccur.get((a, b), potentials.cooccur.get((b, a), 0.0))
    if not both:
        return 0.0
    return min(1.0, potentials.together.get((a, p, b), 0.0) / both)


def relation_tables(
    looks: Iterable[LocalSceneGraph],
    potentials: ScenePotentials,
    target: str,
    locations: Sequence[str],
    *,
    relation_accuracy: float,
    false_relation: float,
    n_predicates: int,
    floor: float = 0.0,
    subjects: Iterable[str] | None = None,
) -> list[tuple[str, str, np.ndarray]]:
    """Pairwise tables ``(S, T, f)``: the likelihood of ``S``'s reported relations.

    ``S`` ranges over ``subjects`` (default: the target alone): every look
    at a location ``L`` where ``S`` was detected with ``m >= 1`` other types
    reports ``S``'s relations ``rel(S, p, T)`` to them (each relation is read
    once, as its subject's).  Their likelihood, by the detector's generative
    model (:func:`domains.search.world.detect`):

    * ``S`` is not at ``L`` (a hallucinated instance): on each such look,
      independently, ``1 - false_relation`` for no relation and
      ``false_relation / (m * n_predicates)`` for one (one partner among
      the ``m``, one predicate, drawn uniformly); two or more are
      impossible (0).  A constant ``c`` per look, split as ``c ** (1 / m)``
      over the look's ``m`` tables of ``S``;
    * ``S`` is at ``L`` and ``T`` too: whether the relation holds is a
      fact of the world, the same on every look, with probability ``rho_p =
      Pr(rel(S, p, T) | both in one image)`` (:func:`relation_ratio`,
      CALCphi); each look with both detected then reports it with
      probability ``relation_accuracy``.  Over the looks at ``L`` with both:
      ``sum_p rho_p * prod_looks (relation_accuracy if p reported, 1 -
      relation_accuracy if nothing) + (1 - sum_p rho_p) * [nothing ever]``;
    * ``S`` at ``L``, ``T`` elsewhere (its detection false): no true
      relation can join them: 1 if none was reported, else 0 (``floor``).

    So ``f(L, x)`` is the second or third case and ``f(q, x)`` for ``q !=
    L`` the product of the looks' ``c ** (1 / m)``.  One table per
    ``(S, L, T)``; a subject's one-partner constraint across several ``T``
    at one location is not modelled (each ``(S, T)`` is scored on its own,
    approximation (i) of docs/experiments/search.md, design (b)).  The
    target's detection itself stays in ``b`` (Algorithm 4); these are the
    likelihoods of the relations given the detections, so nothing is
    counted twice.  With every detected type as a subject, the tables are
    the exact likelihood of every reported relation under that
    approximation (``tests/domains/search/test_search_partner_relations.py``
    checks it against a brute-force enumeration of the detector).
    """
    locs = tuple(locations)
    k = len(locs)
    subj = {target} if subjects is None else set(subjects)
    known: dict[tuple[str, str], set[str]] = {}  # (S, T) -> predicates with a ratio
    for s, p, o in potentials.together:
        if s in subj:
            known.setdefault((s, o), set()).add(p)
    # (S, L, T) -> the predicates reported on each look at L with both, and
    # the product of those looks' hallucination constants c ** (1 / m).
    seen: dict[tuple[str, int, str], list[frozenset[str]]] = {}
    const: dict[tuple[str, int, str], float] = {}
    for look in looks:
        if look.location not in locs:
            continue
        objs = set(look.objects)
        here = locs.index(look.location)
        for s_ in sorted(objs & subj):
            others = sorted(objs - {s_})
            if not others:
                continue
            m = len(others)
            rel_of: dict[str, set[str]] = {}
            for s, p, o in look.relations:
                if s == s_ and o in others:
                    rel_of.setdefault(o, set()).add(p)
            n_rel = sum(len(v) for v in rel_of.values())
            if n_rel == 0:
                c = 1.0 - false_relation
            elif n_rel == 1:
                c = false_relation / (m * max(n_predicates, 1))
            else:  # a hallucinated instance carries one relation at most
                c = 0.0
            for t in others:
                key = (s_, here, t)
                seen.setdefault(key, []).append(frozenset(rel_of.get(t, ())))
                const[key] = const.get(key, 1.0) * c ** (1.0 / m)
    out: list[tuple[str, str, np.ndarray]] = []
    ra = relation_accuracy
    for (s_, here, t), reports in sorted(seen.items()):
        rho = {p: relation_ratio(potentials, s_, p, t) for p in known.get((s_, t), ())}
        for p in set().union(*reports):
            rho.setdefault(p, 0.0)
        quiet = all(not r for r in reports)
        held = 0.0
        for p, r_p in rho.items():
            per_look = [
                ra if r == {p} else (1.0 - ra if not r else 0.0) for r in reports
            ]
            held += r_p * float(np.prod(per_look))
        g = np.full(k, 1.0 if quiet else floor)
        g[here] = max(held + (1.0 - min(sum(rho.values()), 1.0)) * quiet, floor)
        table = np.full((k, k), const[(s_, here, t)])
        table[here, :] = g
        out.append((s_, t, table))
    return out


def pair_table(
    potentials: ScenePotentials, a: str, b: str, k: int, floor: float = 0.0
) -> np.ndarray | None:
    """The pairwise table ``psi(X_a, X_b)`` over ``k`` locations, or None.

    CALCphi gives, over the images (local views) with ``a`` or ``b``:
    ``together`` (both), ``without(a, b)`` and ``without(b, a)``.  Read per
    image, ``together / (together + without(a, b))`` is how often ``b`` is
    at the place where ``a`` is, and ``without(a, b) / (together +
    without(a, b))`` how often it is at one of the other ``k - 1`` places.
    With each object at exactly one location the table is therefore

        psi(l, l) = together,
        psi(l, l') = sqrt(without(a, b) * without(b, a)) / (k - 1)

    (the geometric mean makes it symmetric).  The per-location odds ratio
    ``together * neither / (without * without)`` of
    :func:`engine.markov.scene_graph_network` instead multiplies the 2x2
    table over all ``k`` locations as if they were independent; for two
    objects that share a location in a fraction ``q`` of the scenes it gives
    about ``(q / (1 - q) + 0.75)`` times the odds of co-location that the
    data support (q = 0.85: 145 against 23), which made ``Pr(Q | V)``
    over-confident even with a perfect detector (docs/experiments/search.md,
    "Calibration").  None when the types never co-occur in the data (no
    evidence for co-location) or lack potentials.  Entries under ``floor``
    are raised to it.
    """
    together = potentials.cooccur.get((a, b), potentials.cooccur.get((b, a)))
    wa, wb = potentials.without.get((a, b)), potentials.without.get((b, a))
    if together is None or wa is None or wb is None or together == 0.0 or k < 2:
        return None
    off = float(np.sqrt(max(wa, floor) * max(wb, floor))) / (k - 1)
    same = np.eye(k, dtype=bool)
    return np.where(same, max(together, floor), max(off, floor))


def noisy_posterior(
    graph: GlobalSceneGraph,
    visited: Iterable[str],
    potentials: ScenePotentials,
    target: str,
    locations: Sequence[str],
    *,
    accuracy: float,
    false_positive: float,
    hidden: Sequence[str] = (),
    floor: float = 0.0,
    min_relation: float = 0.0,
    looks: Sequence[LocalSceneGraph] | None = None,
    presence: Mapping[str, float] | None = None,
    relation_accuracy: float | None = None,
    false_relation: float = 0.0,
    n_predicates: int = 0,
    relation_floor: float = 0.0,
    partner_relations: bool = True,
) -> Mapping[str, float]:
    """``Pr(Q | V)`` from :func:`noisy_network` (exact where cheap, else loopy)."""
    net = noisy_network(
        graph,
        visited,
        potentials,
        target,
        locations,
        accuracy=accuracy,
        false_positive=false_positive,
        hidden=hidden,
        floor=floor,
        min_relation=min_relation,
        looks=looks,
        presence=presence,
        relation_accuracy=relation_accuracy,
        false_relation=false_relation,
        n_predicates=n_predicates,
        relation_floor=relation_floor,
        partner_relations=partner_relations,
    )
    return net.query(target)
