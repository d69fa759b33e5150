"""Simulated search environments and a simulated scene-graph detector.

A :class:`World` places the objects of one real AI2-THOR scene list at a
few discrete locations.  Furniture (``map_furniture/1``) is placed first
from a semantic map whose labels may be outdated (``map_label_kept/1``); the
map's labels are kept with the world for CORPP.  Placement follows the
scene's relations, drawn from the same
:class:`~domains.search.potentials.RelationModel` that filled the data set:
objects are placed in a seeded random order, and an object whose relation
partner is already placed goes to the partner's location with
probability ``colocation`` (``kb/search/world.lp``), elsewhere uniformly;
partners are placed before the objects related to them.  A
relation holds in the world when its two objects share a location.

:func:`detect` is the robot's perception at one location: each object there
is detected with probability ``accuracy``, each absent type of the scene is
reported with probability ``false_positive``, and each true relation between
two detected objects with probability ``relation_accuracy``; a falsely
detected object gets, with probability ``false_relation``, one relation to
another object detected there with a predicate drawn uniformly (real
perception gives a hallucinated instance relations too, and they need not fit
commonsense).  It returns a
:class:`~engine.scene_graph.LocalSceneGraph`.

Every function takes a seed or a numpy Generator; same seed, same world and
same detections.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from domains.search import KB_DIR, kb_settings
from domains.search.data import Scene
from domains.search.potentials import RelationModel
from engine.errors import EngineError, UnknownName, did_you_mean
from engine.scene_graph import LocalSceneGraph

__all__ = ["DetectorSpec", "World", "WorldSpec", "detect", "make_world"]


@dataclass(frozen=True)
class WorldSpec:
    """Placement settings (``kb/search/world.lp``).

    Attributes
    ----------
    colocation
        ``colocation/1``: Pr(an object goes to its placed partner's location).
    furniture
        ``map_furniture/1``: the large, rarely moved types a semantic map
        labels (fridge, bed, ...).  They are placed first, from the map.
    map_kept
        ``map_label_kept/1``: Pr(a labelled piece of furniture still stands
        where the map says); otherwise it stands at one of the other
        locations, uniformly.
    """

    colocation: float
    furniture: tuple[str, ...] = ()
    map_kept: float = 1.0

    def __post_init__(self) -> None:
        for name in ("colocation", "map_kept"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise EngineError(
                    f"world setting {name} must be in [0, 1], got {value}"
                )

    @classmethod
    def load(cls, path: str | Path | None = None) -> WorldSpec:
        got = kb_settings(
            Path(path) if path else KB_DIR / "world.lp",
            ["colocation", "map_label_kept"],
            ["map_furniture"],
            probabilities=["colocation", "map_label_kept"],
        )
        return cls(
            float(got["colocation"]),
            tuple(sorted(got["map_furniture"])),
            float(got["map_label_kept"]),
        )


@dataclass(frozen=True)
class DetectorSpec:
    """Detector accuracy (``detector_*/1`` in ``kb/search/world.lp``).

    Attributes
    ----------
    accuracy
        Pr(an object present at the location is detected).
    false_positive
        Pr(an absent object type of the scene is reported at the location).
    relation_accuracy
        Pr(a true relation between two detected objects is reported).
    false_relation
        ``detector_false_relation/1``: Pr(a falsely detected object is
        reported with one relation), to one other object detected at the
        location, drawn uniformly, with a predicate drawn uniformly from
        ``predicates``.  A hallucinated instance's relations come from the
        detector, not from where objects usually are, so they need not fit
        commonsense.  0 (the default): false detections carry no relation.
    predicates
        The relation predicates of ``kb/search/relations.lp``
        (``relation_predicate/1``), from which hallucinated ones are drawn.
    """

    accuracy: float
    false_positive: float
    relation_accuracy: float
    false_relation: float = 0.0
    predicates: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.false_relation > 0.0 and not self.predicates:
            raise EngineError(
                "detector false_relation > 0 needs relation predicates to draw from"
            )
        for name in (
            "accuracy",
            "false_positive",
            "relation_accuracy",
            "false_relation",
        ):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise EngineError(f"detector {name} must be in [0, 1], got {value}")

    @classmethod
    def load(cls, path: str | Path | None = None) -> DetectorSpec:
        """Read ``detector_*/1`` of ``world.lp`` and the predicates of the
        ``relations.lp`` beside it."""
        from domains.search.potentials import RelationSpec

        path = Path(path) if path else KB_DIR / "world.lp"
        names = [
            "detector_accuracy",
            "detector_false_positive",
            "detector_relation_accuracy",
            "detector_false_relation",
        ]
        got = kb_settings(path, names, probabilities=names)
        preds = RelationSpec.load(path.parent / "relations.lp").predicates
        return cls(*(float(got[n]) for n in names), predicates=tuple(preds))


@dataclass(frozen=True)
class World:
    """A scene's objects at discrete locations.

    Attributes
    ----------
    scene
        The AI2-THOR scene name (``FloorPlan1``).
    locations
        Location names, in order.
    placement
        ``{object type: location}``; each type of the scene once.
    relations
        ``(subject, predicate, object)`` triples that hold (co-located).
    map_labels
        ``{furniture type: location}``: what the robot's semantic map says
        (drawn before the world; each piece is still there with probability
        ``WorldSpec.map_kept``).  Only CORPP reads it; SARP perceives.
    """

    scene: str
    locations: tuple[str, ...]
    placement: dict[str, str]
    relations: frozenset[tuple[str, str, str]]
    map_labels: dict[str, str] = field(default_factory=dict)

    def location_of(self, obj: str) -> str:
        """Where ``obj`` is; raises UnknownName with a suggestion."""
        try:
            return self.placement[obj]
        except KeyError:
            raise UnknownName(
                f"object `{obj}` is not in scene `{self.scene}`",
                hint=did_you_mean(obj, self.placement),
            ) from None

    def objects_at(self, location: str) -> tuple[str, ...]:
        """The object types at one location, sorted."""
        if location not in self.locations:
            raise UnknownName(
                f"unknown location `{location}`",
                hint=did_you_mean(location, self.locations),
            )
        return tuple(sorted(o for o, loc in self.placement.items() if loc == location))

    def local_graph(self, location: str) -> LocalSceneGraph:
        """The true (perfect-perception) local scene graph at ``location``."""
        objs = self.objects_at(location)
        rels = tuple(r for r in self.relations if r[0] in objs and r[2] in objs)
        return LocalSceneGraph(location, objs, rels)


def make_world(
    scene: Scene,
    locations: Sequence[str],
    model: RelationModel,
    spec: WorldSpec,
    seed: int | np.random.Generator | None = None,
) -> World:
    """Place ``scene``'s objects at ``locations`` following its relations.

    First the map: each furniture type of the scene (``spec.furniture``) gets
    a labelled location, uniformly; the furniture stays there with
    probability ``spec.map_kept``, else it stands at another location,
    uniformly (so its location is uniform either way, and the data set's
    views, built the same way, see no label).  Then the other objects,
    partners first, as in the module docstring; furniture is not moved
    towards its own partner.

    Raises
    ------
    EngineError
        No locations, or repeated location names.
    """
    locs = tuple(locations)
    if not locs or len(set(locs)) != len(locs):
        raise EngineError(f"locations must be distinct and non-empty, got {locs}")
    rng = np.random.default_rng(seed)
    drawn = model.relations(scene.objects, rng)
    partner = {s: o for s, _, o in drawn}
    shuffled = [scene.objects[i] for i in rng.permutation(len(scene.objects))]
    order: list[
        str
    ] = []  # partners before the objects related to them (cycles cut anywhere)
    seen: set[str] = set()
    for obj in shuffled:
        chain = []
        while obj is not None and obj not in seen:
            seen.add(obj)
            chain.append(obj)
            obj = partner.get(obj)
        order += reversed(chain)
    placement: dict[str, str] = {}
    labels: dict[str, str] = {}
    for obj in sorted(set(scene.objects) & set(spec.furniture)):
        labels[obj] = locs[int(rng.integers(len(locs)))]
        if len(locs) == 1 or rng.random() < spec.map_kept:
            placement[obj] = labels[obj]
        else:
            rest = [x for x in locs if x != labels[obj]]
            placement[obj] = rest[int(rng.integers(len(rest)))]
    for obj in order:
        if obj in placement:
            continue
        p = partner.get(obj)
        if p in placement and rng.random() < spec.colocation:
            placement[obj] = placement[p]
        else:
            placement[obj] = locs[int(rng.integers(len(locs)))]
    held = frozenset(r for r in drawn if placement[r[0]] == placement[r[2]])
    return World(scene.name, locs, dict(sorted(placement.items())), held, labels)


def detect(
    world: World,
    location: str,
    spec: DetectorSpec,
    seed: int | np.random.Generator | None = None,
) -> LocalSceneGraph:
    """A noisy local scene graph perceived at ``location``.

    ``seed`` (a generator: the caller's noise stream) gives each look one
    draw for the seed of the relations' stream, then one per object for the
    detections, whatever the relation settings: how many numbers the
    relations take (which depends on ``relation_accuracy``,
    ``false_relation`` and what was seen) cannot shift the later looks'
    detections.  So two runs that differ only in the relation settings,
    which only SARP reads, show the other agents the same detections (QA 5:
    with ``detector_false_relation`` 0 the uniform POMDP's numbers moved,
    63.7 / 0.841 to 63.1 / 0.839, on the same worlds and policy).
    """
    rng = np.random.default_rng(seed)
    rel_rng = np.random.default_rng(int(rng.integers(2**63)))
    present = world.objects_at(location)
    absent = tuple(sorted(o for o in world.placement if o not in present))
    seen = [o for o in present if rng.random() < spec.accuracy]
    seen += [o for o in absent if rng.random() < spec.false_positive]
    rels = tuple(
        r
        for r in sorted(world.relations)
        if r[0] in seen
        and r[2] in seen
        and world.placement[r[0]] == location
        and rel_rng.random() < spec.relation_accuracy
    )
    if spec.false_relation > 0.0:
        # Hallucinated instances: their relations come from the detector, not
        # from the world (module docstring), drawn after the true ones.
        for o in [o for o in seen if o in absent]:
            others = [x for x in seen if x != o]
            if others and rel_rng.random() < spec.false_relation:
                partner = others[int(rel_rng.integers(len(others)))]
                pred = spec.predicates[int(rel_rng.integers(len(spec.predicates)))]
                rels += ((o, pred, partner),)
    return LocalSceneGraph(location, tuple(seen), rels)
