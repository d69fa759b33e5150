"""SARP target search: scene-graph data, CALCphi potentials and simulated worlds.

* :mod:`domains.search.data` -- loaders for ``<data>/sarp_scene_graphs/``
  (AI2-THOR object lists of 120 scenes, VG150 vocabularies with counts);
* :mod:`domains.search.potentials` -- the synthetic relation generators
  (commonsense receptacle affinities of ``kb/search/affinities.lp``, or
  per-seed random preferences) and
  CALCphi (the dissertation's Algorithm 5), written to ``kb/search/learned.lp``;
* :mod:`domains.search.world` -- simulated environments built from real scene
  lists and a simulated detector producing local scene graphs;
* :mod:`domains.search.network` -- Pr(Q | V) with the detector's noise in
  the Markov network (detections are evidence, not facts);
* :mod:`domains.search.calibration` -- reliability of Pr(Q | V);
* :mod:`domains.search.corpp` -- CORPP's prior from the P-log rules of
  ``kb/search/corpp/commonsense.plog`` applied to a semantic map;
* :mod:`domains.search.experiment` -- the SARP loop (Algorithm 4) and its
  baselines, Table 8.1 and Fig. 8.5 (``kbsdm experiment search``).

The Markov network and its inference are in :mod:`engine.markov`;
scene-graph facts in :mod:`engine.scene_graph`.

How the pieces fit (what the SARP loop does at each step)::

    from domains.search import KB_DIR, data, network, potentials, world
    from engine.scene_graph import GlobalSceneGraph, ScenePotentials

    scenes = data.load_scenes(args.data, ["kitchen"])          # real object lists
    model = potentials.relation_model(
        data.load_scenes(args.data), data.load_visual_genome(args.data),
        potentials.RelationSpec.load(), seed)   # synthetic relations (affinities.lp)
    env = world.make_world(scenes[0], locations, model, world.WorldSpec.load(), rng)
    pots = ScenePotentials.load(KB_DIR / "learned.lp")         # CALCphi, generated
    det = world.DetectorSpec.load()
    graph, visited = GlobalSceneGraph(), [robot_at]
    looks = [world.detect(env, robot_at, det, rng)]   # every look, revisits too
    graph = graph.merge(looks[-1])
    p_q = network.noisy_posterior(graph, visited, pots, target, locations, looks=looks,
                                  accuracy=det.accuracy,
                                  false_positive=det.false_positive,
                                  floor=potentials.potential_floor(),
                                  min_relation=potentials.relation_threshold())
    # on Detected: b'(s) = eta * p_q[target location of s] * beta(s), beta the
    # filter of the observations alone; else b' = b = tau(previous b', a, o)
    # (planners.search.SarpController)

``kb/search/learned.lp`` is derived from the data set, which carries no
redistribution licence, so it is not committed: it is (re)built with
``python -m domains.search.potentials --data DIR --seed 0``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from engine.errors import KBContractError, KnowledgeError, SourceSpan
from engine.knowledge import KB_ROOT

__all__ = ["KB_DIR", "kb_settings"]

#: The shipped knowledge of the search domain.
KB_DIR: Path = KB_ROOT / "search"


def kb_settings(
    path: str | Path, numbers: Sequence[str], names: Sequence[str] = (),
    *, probabilities: Sequence[str] = (),
) -> dict[str, Any]:
    """Read one-argument setting facts from a kb file.

    Parameters
    ----------
    path
        The ``.lp`` file.
    numbers
        Predicates that must appear exactly once as ``name("decimal")``; read
        as floats.
    names
        Predicates collected as lists of constants (``relation_predicate(on).``).
    probabilities
        Numbers that must lie in [0, 1]: one outside is an error at its fact
        (``world.lp:12: error: ...``), not a message naming no file.

    Raises
    ------
    KBContractError
        A number is missing (``path: error: ...``) or given twice.
    KnowledgeError
        A number is not a decimal string, or a probability is outside [0, 1].
    """
    from engine.scene_graph import parse_facts

    text = Path(path).read_text(encoding="utf-8")
    out: dict[str, Any] = {n: [] for n in names}
    spans: dict[str, SourceSpan] = {}
    for f in parse_facts(text, str(path)):
        if f.name in numbers and len(f.args) == 1:
            if f.name in spans:
                raise KBContractError(f"`{f.name}` is given twice", span=f.span)
            try:
                out[f.name] = float(f.args[0])
            except ValueError:
                raise KnowledgeError(
                    f"`{f.name}` expects a decimal string, got `{f.args[0]}`",
                    span=f.span,
                ) from None
            if f.name in probabilities and not 0.0 <= out[f.name] <= 1.0:
                raise KnowledgeError(
                    f"`{f.name}` is a probability and must be in [0, 1], got {f.args[0]}",
                    span=f.span,
                )
            spans[f.name] = f.span
        elif f.name in names and len(f.args) == 1:
            out[f.name].append(f.args[0])
    missing = [n for n in numbers if n not in out]
    if missing:
        raise KBContractError(
            f"missing setting `{missing[0]}`",
            span=SourceSpan(str(path), 1),
            hint=f'add `{missing[0]}("...").`',
        )
    return out
