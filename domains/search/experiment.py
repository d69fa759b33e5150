"""The SARP experiment: Table 8.1 (cost, success per room type) and Fig. 8.5 (scaling).

One trial: draw a REAL AI2-THOR scene of the room type and one of its targets
(``search_target/2`` in ``kb/search/experiment.lp``), place the scene's
objects at the locations of ``kb/search/map.lp`` (:func:`make_world`; the
relations that steer the placement are SYNTHETIC, see
:mod:`domains.search.potentials`), and let every agent search the same world:

``sarp``
    Algorithm 4: the search POMDP's policy acts on ``b'``; at each location
    :func:`~domains.search.world.detect` gives a local scene graph, merged
    into the global one; on a Detected observation ``b' = eta * Pr(Q | V) *
    beta`` (``beta`` the filter of the observations alone) with ``Pr(Q | V)``
    from the Markov network of CALCphi potentials, the detections entering
    it as noisy evidence (:func:`domains.search.network.noisy_posterior`);
    otherwise ``b' = b``, where ``b`` is the POMDP update of the previous
    ``b'`` (:attr:`Setup.carry_context`).
``corpp``
    The same POMDP and policy from CORPP's prior: the P-log rules of
    ``kb/search/corpp/commonsense.plog`` applied to the world's semantic
    map, whose labels may be outdated (:mod:`domains.search.corpp`); no
    scene-graph reasoning.
``uniform``
    The same POMDP and policy from its own uniform prior.
``predefined``
    The shortest walk that observes every location (the start included, by a
    stay), then a report of the argmax of the filtered belief.

The POMDP is compiled once from ``kb/search`` and solved once by
:func:`planners.solvers.solve`; its policy is shared by the three POMDP
agents.  Cost is the sum of the negated move rewards (the report's +-100 is
not a cost); success is a report at the target's true location.  An episode
that reaches ``episode_step_limit`` actions fails.

The scaling experiment (``extra_objects = k``) draws ``k`` non-target types of
the trial's scene: the uniform POMDP gets them as ``k`` hidden location
factors (``kb/search/scaling/extra_objects.lp``; ``|locations|**k`` times the
states, solved again with the same time limit), SARP as ``k`` hidden
variables of its Markov network.

The CALCphi data set is built in memory from the real scene lists with the
synthetic relation generator (seeded by the experiment's seed); nothing is
written to ``kb/``.  It is built per room type: an image is one local view of
a room, and counting the ``neither`` cell over views of all room types would
make every two objects of the same room type look co-located (their odds
ratio is about 5.7 for two kitchen types placed independently, only because
neither appears in the 450 views of other rooms), so SARP would send its
belief to wherever it saw the most objects.  SARP searching a kitchen uses
the kitchen potentials.  Same seed, same numbers.
"""

from __future__ import annotations

import math
import re
import tempfile
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from itertools import permutations
from pathlib import Path
from typing import Any

import networkx as nx
import numpy as np

from domains import SOLVE_CLOCK
from domains.records import NON_NEGATIVE, SHARE, format_interval, mean_metric, record
from domains.search import KB_DIR, kb_settings
from domains.search.corpp import (
    commonsense_rules,
    corpp_prior,
    data_strengths,
    map_trust,
    with_strengths,
)
from domains.search.data import ROOM_SCENES, Scene, load_scenes, load_visual_genome
from domains.search.network import noisy_posterior
from domains.search.potentials import (
    RelationModel,
    RelationSpec,
    learned_facts,
    potential_floor,
    relation_model,
    relation_ratio_floor,
    relation_threshold,
    scene_images,
)
from domains.search.world import DetectorSpec, World, WorldSpec, detect, make_world
from engine.belief import Belief, update
from engine.compile import compile_kb
from engine.errors import (
    EngineError,
    EngineWarning,
    KBContractError,
    Note,
    SourceSpan,
    UnknownName,
    did_you_mean,
)
from engine.model import POMDP
from engine.scene_graph import GlobalSceneGraph, ScenePotentials, parse_facts
from planners.search import SarpController

__all__ = [
    "AGENTS",
    "EXPERIMENT",
    "Setup",
    "build_setup",
    "demo_records",
    "presence_rates",
    "records",
    "run",
    "sweep_plan",
    "table",
]

EXPERIMENT = "search"
AGENTS = ("sarp", "corpp", "uniform", "predefined")
POMDP_AGENTS = ("sarp", "corpp", "uniform")
#: Agents whose state or network grows with extra objects (Fig. 8.5).
SCALING_AGENTS = ("sarp", "uniform")
BASE_FILES = ("map.lp", "model.lp", "world.lp")


# ------------------------------------------------------------------- settings
def _search_target_facts(path: Path) -> list[tuple[str, str, SourceSpan | None]]:
    """``(room, target, span)`` of each ``search_target/2`` fact of ``path``."""
    out = []
    for f in parse_facts(path.read_text(encoding="utf-8"), str(path)):
        if f.name == "search_target" and len(f.args) == 2:
            if f.args[0] not in ROOM_SCENES:
                raise UnknownName(
                    f"`search_target({f.args[0]}, ...)` names an unknown room type",
                    span=f.span,
                    hint=did_you_mean(f.args[0], ROOM_SCENES),
                )
            out.append((f.args[0], f.args[1], f.span))
    return out


def search_targets(path: str | Path | None = None) -> dict[str, list[str]]:
    """``{room: [target, ...]}`` from ``search_target/2`` in ``experiment.lp``."""
    path = Path(path) if path else KB_DIR / "experiment.lp"
    out: dict[str, list[str]] = {}
    for room, target, _ in _search_target_facts(path):
        out.setdefault(room, []).append(target)
    return out


def check_targets(path: str | Path, scenes: Sequence[Scene]) -> None:
    """Refuse a ``search_target(Room, T)`` whose ``T`` is not in every scene of ``Room``.

    A target is a type present in all scene lists of its room type (design,
    "Where the data comes from"); a trial draws one of the targets its scene
    has, so a misspelt type would otherwise be dropped without a word.

    Raises
    ------
    KBContractError
        At the fact, with how many scenes lack the type and, for a type the
        room's scenes never show, the nearest type they all show.  A type
        that only some scenes lack may as well be the data's fault: a
        ``note:`` names each of the first three scene files that lack it
        (their paths, :attr:`Scene.path`) and how many types they list.
    """
    path = Path(path)
    for room, target, span in _search_target_facts(path):
        rs = [s for s in scenes if s.room == room]
        if not rs:
            continue
        lacking = [s for s in rs if target not in s.objects]
        if not lacking:
            continue
        missing = [s.name for s in lacking]
        everywhere = sorted(set.intersection(*(set(s.objects) for s in rs)))
        notes: list[Note] = []
        if len(missing) == len(rs):
            what = f"no {room} scene has the type `{target}`"
            hint = did_you_mean(target, everywhere)
        else:
            what = (f"`{target}` is missing from {len(missing)} of the {len(rs)} {room} "
                    f"scenes ({', '.join(missing[:3])}{', ...' if len(missing) > 3 else ''})")
            hint = None
            # the scene lists may be at fault rather than the fact (a file cut
            # short): name them (the error named only the fact before)
            raw = next((r for s in rs for o, r in zip(s.objects, s.raw_objects, strict=True)
                        if o == target), target)  # as the files write it
            for s in lacking[:3]:
                n = len(s.objects)
                notes.append(Note(
                    f"{room} scene {s.name} lists {n} object type{'s' if n != 1 else ''}, "
                    f"none of them `{raw}`",
                    span=SourceSpan(s.path, 1) if s.path is not None else None,
                ))
        if hint is None:
            hint = (f"types in every {room} scene: {', '.join(everywhere)}" if everywhere
                    else f"no type is in every {room} scene")
        raise KBContractError(
            f"`search_target({room}, {target})`: {what}; a target must be a type "
            f"present in every scene of its room type",
            span=span,
            notes=notes,
            hint=hint,
        )


def step_limit(path: str | Path | None = None) -> int:
    """``episode_step_limit/1`` of ``kb/search/experiment.lp``."""
    got = kb_settings(
        Path(path) if path else KB_DIR / "experiment.lp", ["episode_step_limit"]
    )
    return int(got["episode_step_limit"])


#: Values of ``corpp_rule_strengths/1`` (``kb/search/experiment.lp``).
RULE_STRENGTHS = ("written", "data")


def rule_strengths(path: str | Path | None = None) -> str:
    """``corpp_rule_strengths/1``: ``written`` (the rule file's own numbers) or
    ``data`` (re-estimated from SARP's scene-graph data set,
    :func:`domains.search.corpp.data_strengths`)."""
    path = Path(path) if path else KB_DIR / "experiment.lp"
    got = kb_settings(path, [], ["corpp_rule_strengths"])["corpp_rule_strengths"]
    if len(got) != 1 or got[0] not in RULE_STRENGTHS:
        raise KBContractError(
            "`corpp_rule_strengths` must be given once, as `written` or `data`"
            + (f" (got {', '.join(got)})" if got else ""),
            span=SourceSpan(str(path), 1),
            hint="add `corpp_rule_strengths(data).` or `corpp_rule_strengths(written).`",
        )
    return got[0]


def _fact_span(path: Path, predicate: str, name: str) -> SourceSpan | None:
    """The span of the first fact of ``predicate`` in ``path`` naming ``name``."""
    from clingo import ast

    from engine.asp import clingo_span

    found: list[SourceSpan] = []
    word = re.compile(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])")

    def visit(stmt: Any) -> None:
        if found or stmt.ast_type != ast.ASTType.Rule or len(stmt.body):
            return
        head = str(stmt.head)
        if head.startswith(f"{predicate}(") and word.search(head[len(predicate):]):
            loc = stmt.location
            found.append(clingo_span(str(path), loc.begin.line, loc.begin.column,
                                     loc.end.line, loc.end.column - 1))

    try:
        ast.parse_string(path.read_text(encoding="utf-8"), visit)
    except (OSError, RuntimeError, UnicodeDecodeError):
        return None
    return found[0] if found else None


def check_map(kb: Path = KB_DIR) -> None:
    """Refuse a map (``map.lp``) with a location the robot cannot reach from its start.

    The compiler accepts such a map (every location is a value of ``robot``
    and ``target``), but the predefined sweep has no walk that looks at every
    location, and a target there can only be found by chance.

    Raises
    ------
    KBContractError
        At the ``location/1`` fact of the first unreachable location, naming
        all of them and the start.
    """
    from engine.asp import AspProgram

    path = kb / "map.lp"
    program = AspProgram([path])
    locations = [str(s.arguments[0]) for s in program.facts("location", 1)]
    starts = [str(s.arguments[0]) for s in program.facts("start", 1)]
    if len(starts) != 1 or starts[0] not in locations:
        return  # the compiler's own checks name a missing or unknown start
    g = nx.Graph()
    g.add_nodes_from(locations)
    g.add_edges_from((str(e.arguments[0]), str(e.arguments[1]))
                     for e in program.facts("edge", 3))
    reached = nx.node_connected_component(g, starts[0])
    cut_off = [x for x in locations if x not in reached]
    if cut_off:
        names = ", ".join(f"`{x}`" for x in cut_off)
        raise KBContractError(
            f"location{'s' if len(cut_off) > 1 else ''} {names} cannot be reached from "
            f"the start `{starts[0]}`: no path of `edge/3` facts leads there",
            span=_fact_span(path, "location", cut_off[0]),
            hint=f"add an `edge/3` fact that connects {names} to the other locations of {path}",
        )


def world_settings(kb: Path = KB_DIR) -> tuple[WorldSpec, DetectorSpec]:
    """The placement and detector settings of ``kb/world.lp``, checked.

    Every number there is a probability (``colocation``, ``map_label_kept``,
    ``detector_accuracy``, ``detector_false_positive``,
    ``detector_relation_accuracy``, ``detector_false_relation``); one outside
    [0, 1] is an error at its fact.  Read before the data load and the
    compile: ``model.lp`` reads the detector's two rates too, and the
    compiler would report a bad one at model.lp's rule that uses it, not at
    the fact that sets it.

    Raises
    ------
    KnowledgeError
        At the fact of a setting that is not a decimal or not in [0, 1].
    KBContractError
        A setting is missing or given twice.
    """
    world = kb / "world.lp"
    return WorldSpec.load(world), DetectorSpec.load(world)


def compile_search(
    kb: Path = KB_DIR, extra_objects: int = 0, report_stake: int | None = None
) -> POMDP:
    """The search POMDP, with ``extra_objects`` hidden object factors ``x1..xk``.

    ``report_stake``: a report's +-stake (the run-time parameter of
    ``kb/search/model.lp``; None: the KB's own, the dissertation's 100).
    The map and the settings of ``world.lp`` are checked first
    (:func:`check_map`, :func:`world_settings`).
    """
    check_map(kb)
    world_settings(kb)  # a bad detector rate at its fact, not at model.lp's rule
    files = [kb / f for f in BASE_FILES]
    params = None if report_stake is None else {"report_stake": str(int(report_stake))}
    if not extra_objects:
        return compile_kb(files, params=params)
    with tempfile.TemporaryDirectory() as tmp:
        facts = Path(tmp) / "extra_objects.lp"
        names = "; ".join(f"x{i}" for i in range(1, extra_objects + 1))
        facts.write_text(f"extra_object({names}).\n", encoding="utf-8")
        return compile_kb(
            [*files, kb / "scaling" / "extra_objects.lp", facts], params=params
        )


def scaled_state_counts(levels: Iterable[int], kb: str | Path | None = None) -> dict[int, int]:
    """The states the compiler counts (its factors' product, which
    :data:`engine.compile.build.MAX_STATES` bounds) of each level's uniform
    POMDP, without compiling it: the base factors' product times an extra
    object's values (``|locations|``) per extra object, read from the model
    with one extra object."""
    one = compile_search(Path(kb) if kb is not None else KB_DIR, extra_objects=1)
    sizes = {f.name: len(f.values) for f in one.states.factors}
    per_object = sizes.pop("x1")
    base = math.prod(sizes.values())
    return {k: base * per_object**k for k in levels}


# ---------------------------------------------------------------------- setup
@dataclass
class Setup:
    """Everything loaded once per experiment (data, potentials, models, policies)."""

    scenes: dict[str, tuple[Scene, ...]]
    targets: dict[str, list[str]]
    relations: RelationModel
    potentials: dict[str, ScenePotentials]
    floor: float
    min_relation: float
    detector: DetectorSpec
    world_spec: WorldSpec
    rules: dict[str, dict[str, float]]
    trust: float
    model: POMDP
    policy: Any
    steps: int
    n_images: int
    solve: Callable[[POMDP], Any]
    scaled: dict[int, tuple[POMDP, Any]] = field(default_factory=dict)
    kb: Path = KB_DIR
    #: the report's +-stake the models were compiled with (None: the KB's, 100)
    report_stake: int | None = None
    #: SARP's detection likelihood counts every look (revisits included,
    #: :func:`domains.search.network.look_likelihood`); False: one look per
    #: location, the global scene graph's union.
    every_look: bool = True
    #: ``{room: {type: share of the room type's real scenes containing it}}``
    #: (AI2-THOR scene lists): SARP's prior that a related type it has not
    #: seen is in the room at all (:func:`domains.search.network.noisy_network`).
    presence: dict[str, dict[str, float]] = field(default_factory=dict)
    #: SARP's network reads the target's own relations in the local scene
    #: graphs (:func:`domains.search.network.relation_tables`); False: only
    #: which types were detected where (the network before this option).
    relation_evidence: bool = True
    #: With ``relation_evidence``: the relations every other detected type
    #: carries are read too (``partner_relations`` of
    #: :func:`domains.search.network.noisy_network`); False: the target's
    #: own relations alone (approximation (ii), the network before it).
    partner_relations: bool = True
    #: ``relation_ratio_floor/1`` (``kb/search/network.lp``).
    relation_floor: float = 0.0
    #: A diagnostic, NOT Algorithm 4 (the ``sarp`` agent keeps it False):
    #: once the target has been detected on some look, ``Pr(Q | V)`` is
    #: recomputed and applied after every observation, NotDetected included,
    #: instead of ``b' = b`` there (``python -m domains.search.calibration
    #: --variants``).
    keep_context: bool = False
    #: SARP's POMDP update starts from ``b'`` (the belief it acted on), so the
    #: latest detection's context is kept until the next detection replaces
    #: it (:class:`planners.search.SarpController`, ``carry_context``).
    #: False: ``b`` is the filter of the observations alone and the context is
    #: dropped at the next NotDetected (the reading of Algorithm 4 measured
    #: before 2026-12-24; ``--variants`` runs it).
    carry_context: bool = True
    #: per-model caches: next-state tables, controllers, sweep plans.
    cache: dict[Any, Any] = field(default_factory=dict, repr=False, compare=False)

    def next_states(self, model: POMDP) -> np.ndarray:
        """``next[a, s]``: the search POMDP's transitions are deterministic."""
        key = ("next", id(model))
        if key not in self.cache:
            self.cache[key] = np.stack(
                [_dense_argmax(model.T[a]) for a in range(model.n_actions)]
            )
        return self.cache[key]

    def controller(
        self,
        model: POMDP,
        policy: Any,
        *,
        every_observation: bool = False,
        carry: bool = True,
    ) -> SarpController:
        """One controller per model and policy, reset for each episode.

        ``every_observation``: the controller biases ``b'`` after any
        observation given a ``Pr(Q | V)`` (the :attr:`keep_context`
        diagnostic), not only after Detected ones.  ``carry``: the
        controller's ``carry_context`` (:attr:`carry_context`).
        """
        key = ("ctrl", id(model), id(policy), every_observation, carry)
        if key not in self.cache:
            kw = {"detected": range(model.n_observations)} if every_observation else {}
            kw["carry_context"] = carry
            self.cache[key] = SarpController(model, policy, **kw)
        return self.cache[key]

    @property
    def locations(self) -> tuple[str, ...]:
        return tuple(self.model.states.factor("target").values)

    def uniform_model(self, k: int) -> tuple[POMDP, Any]:
        """The uniform POMDP with ``k`` extra objects and its policy (solved once)."""
        if k == 0:
            return self.model, self.policy
        if k not in self.scaled:
            m = compile_search(self.kb, extra_objects=k, report_stake=self.report_stake)
            self.scaled[k] = (m, self.solve(m))
        return self.scaled[k]


#: ``solver`` of :func:`build_setup` that solves nothing: each POMDP's policy
#: is read from a SARSOP ``.policy`` file (see :func:`external_policy`).
EXTERNAL = "file"


def model_file_stem(m: POMDP) -> str:
    """The name, without suffix, under which ``m`` and its policy are exchanged."""
    return f"search-{m.problem_digest()[:16]}"


def export_models(
    folder: str | Path, levels: Sequence[int], kb: str | Path | None = None
) -> list[Path]:
    """Write the search POMDP of each scaling level as ``.pomdpx`` into ``folder``.

    For solving them with another program (C++ SARSOP's ``pomdpsol``, say):
    a policy it writes as ``<same stem>.policy`` beside the model is what
    ``solver="file"`` reads back.  The name carries the model's digest, so a
    policy can only be matched with the model it was computed for.
    """
    from engine.formats import save_model

    kb = Path(kb) if kb is not None else KB_DIR
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for k in levels:
        m = compile_search(kb, extra_objects=k)
        path = out / f"{model_file_stem(m)}.pomdpx"
        save_model(m, path)
        paths.append(path)
    return paths


def external_policy(m: POMDP, folder: str | Path | None) -> Any:
    """The policy of ``m`` that another solver wrote as ``<stem>.policy`` in ``folder``."""
    from planners.policy_files import read_sarsop_policy

    if folder is None:
        raise EngineError(
            "--solver file reads each POMDP's policy from the --policies folder",
            hint="add --policies DIR (the folder --export-models wrote)",
        )
    path = Path(folder) / f"{model_file_stem(m)}.policy"
    if not path.exists():
        raise EngineError(
            f"no policy `{path}` for the search POMDP with {m.n_states} states",
            hint=(
                f"write the model with --export-models {folder}, solve "
                f"{path.with_suffix('.pomdpx').name} there and save the policy as {path.name} "
                f"(pomdpsol: `pomdpsol --timeout 30 {path.with_suffix('.pomdpx').name} "
                f"-o {path.name}`)"
            ),
        )
    return read_sarsop_policy(path, m)


def build_setup(
    data_dir: str | Path | None,
    rooms: Sequence[str],
    seed: int,
    *,
    solver: str = "sarsop",
    timeout: float = 10.0,
    policies: str | Path | None = None,
    kb: str | Path | None = None,
    report_stake: int | None = None,
    levels: Sequence[int] = (0,),
    jobs: int | str | None = 1,
) -> Setup:
    """Load the data, build the CALCphi potentials and solve the POMDP once.

    The data set is every scene of all four room types (as in
    ``python -m domains.search.potentials``); the trials use ``rooms``.

    The solver runs on :data:`domains.SOLVE_CLOCK` (deterministic work
    units), so the same model and ``timeout`` give the same policy whatever
    the load.  With ``policies`` (a folder), each policy is also saved there
    as ``search-<solver>-<clock>-<model digest>.npz`` and loaded on the next
    run, which skips the solve; everything else is seeded.  ``solver="file"``
    solves nothing and reads each policy from ``policies`` instead
    (:func:`external_policy`, the models written by :func:`export_models`).
    ``kb`` is the knowledge folder (default ``kb/search``): a copy with other
    numbers (detector rates in ``world.lp``, say) runs the same experiment on
    them.  ``report_stake``: compile the POMDPs with a report's +-stake other
    than the KB's (:func:`compile_search`).  ``levels``: the scaling levels
    (extra objects) whose uniform POMDPs are compiled and solved here too,
    with the base model, in ``jobs`` worker processes
    (:mod:`planners.solvers.parallel`; the policies do not depend on it).
    """
    from planners.solvers import solve
    from planners.solvers.parallel import solve_many

    kb = Path(kb) if kb is not None else KB_DIR
    check_map(kb)  # before the data load (compile_search checks it again)
    world_spec, detector = world_settings(kb)  # likewise: errors at world.lp's facts
    targets = search_targets(kb / "experiment.lp")
    for room in rooms:
        if room not in ROOM_SCENES:
            raise UnknownName(
                f"unknown room type `{room}`", hint=did_you_mean(room, ROOM_SCENES)
            )
        if not targets.get(room):
            raise EngineError(
                f"no `search_target({room}, ...)` in kb/search/experiment.lp"
            )
    all_scenes = load_scenes(data_dir)
    check_targets(kb / "experiment.lp", all_scenes)
    vg = load_visual_genome(data_dir)
    rule_file = kb / "corpp" / "commonsense.plog"
    strengths = rule_strengths(kb / "experiment.lp")
    rules = commonsense_rules(rule_file)
    trust = map_trust(rule_file)
    rng = np.random.default_rng([seed, 0])
    spec = RelationSpec.load(kb / "relations.lp")
    relations = relation_model(all_scenes, vg, spec, rng, kb)
    potentials, data_set = {}, []
    for room in ROOM_SCENES:
        scenes = [s for s in all_scenes if s.room == room]
        images = scene_images(
            scenes, relations, spec.views, world_spec, rng, spec.placements
        )
        data_set.extend(images)
        if room in rooms:
            potentials[room] = ScenePotentials.from_text(
                "\n".join(learned_facts(images)), path=f"<CALCphi {room}>"
            )
    if strengths == "data":
        # CORPP keeps its rules' form; their numbers come from SARP's data set,
        # and the P-log reasoner still computes the marginals from a rule file.
        text = with_strengths(
            rule_file.read_text(encoding="utf-8"),
            data_strengths(rules, data_set),
            str(rule_file),
        )
        with tempfile.TemporaryDirectory() as tmp:
            estimated = Path(tmp) / "commonsense-data.plog"
            estimated.write_text(text, encoding="utf-8")
            rules = commonsense_rules(estimated)

    def stored_policy(m: POMDP) -> tuple[Path | None, Any]:
        """Where ``m``'s policy is kept in ``policies`` and the policy, if it is there."""
        from planners.policy_files import cache_name, load_policy

        if solver == EXTERNAL:
            return None, external_policy(m, policies)
        if policies is None:
            return None, None
        path = Path(policies) / cache_name(m.problem_digest(), solver=solver, clock=SOLVE_CLOCK,
                                           timeout=timeout, seed=seed, prefix="search-")
        if not path.exists():
            return path, None
        try:
            return path, load_policy(path, m)
        except EngineError as exc:
            # (a file cut short by an interrupted run: solved again and replaced, as
            # dialog's PolicyCache does; it was a hard error naming the zip format)
            warnings.warn(f"the cached policy {path} cannot be read ({exc.first_line()}); "
                          "solving again", EngineWarning, stacklevel=2)
            return path, None

    def keep(path: Path | None, m: POMDP, policy: Any) -> Any:
        from planners.policy_files import save_policy

        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            save_policy(path, policy, m)
        return policy

    def solve_once(m: POMDP) -> Any:
        path, policy = stored_policy(m)
        if policy is None:
            policy = solve(m, solver, timeout=timeout, seed=seed, clock=SOLVE_CLOCK).policy
            keep(path, m, policy)
        return policy

    # every level's model, the ones without a stored policy solved together
    # (in `jobs` worker processes; work-clock solves: the same policies)
    models = {k: compile_search(kb, extra_objects=k, report_stake=report_stake)
              for k in sorted({0, *levels})}
    stored = {k: stored_policy(m) for k, m in models.items()}
    policy_of = {k: pol for k, (_, pol) in stored.items() if pol is not None}
    todo = [k for k in models if k not in policy_of]
    solved = solve_many([models[k] for k in todo], solver, jobs=jobs, timeout=timeout,
                        seed=seed, clock=SOLVE_CLOCK)
    for k, done in zip(todo, solved, strict=True):
        policy_of[k] = keep(stored[k][0], models[k], done.result.policy)
    return Setup(
        scenes={r: tuple(s for s in all_scenes if s.room == r) for r in rooms},
        targets={r: targets[r] for r in rooms},
        relations=relations,
        potentials=potentials,
        floor=potential_floor(kb / "network.lp"),
        min_relation=relation_threshold(kb / "network.lp"),
        detector=detector,
        world_spec=world_spec,
        rules=rules,
        trust=trust,
        model=models[0],
        policy=policy_of[0],
        steps=step_limit(kb / "experiment.lp"),
        n_images=len(data_set),
        solve=solve_once,
        scaled={k: (models[k], policy_of[k]) for k in models if k},
        presence={r: presence_rates([s for s in all_scenes if s.room == r]) for r in rooms},
        kb=kb,
        report_stake=report_stake,
        relation_floor=relation_ratio_floor(kb / "network.lp"),
    )


def presence_rates(scenes: Sequence[Scene]) -> dict[str, float]:
    """``{type: share of scenes containing it}`` over one room's real scene lists."""
    counts: dict[str, int] = {}
    for s in scenes:
        for t in set(s.objects):
            counts[t] = counts.get(t, 0) + 1
    return {t: c / len(scenes) for t, c in sorted(counts.items())}


# ------------------------------------------------------------------- episodes
@dataclass(frozen=True)
class Outcome:
    """One agent's episode: cost (negated move rewards), success, actions taken."""

    cost: float
    success: bool
    steps: int


def _state(
    model: POMDP, world: World, target: str, robot: str, extras: Sequence[str]
) -> int:
    assignment = {"target": world.location_of(target), "robot": robot}
    for i, obj in enumerate(extras, 1):
        assignment[f"x{i}"] = world.location_of(obj)
    return model.states.index(assignment)


def _dense_argmax(t: Any) -> np.ndarray:
    """Per row, the column of the largest entry (the next state when deterministic)."""
    if hasattr(t, "tocsr"):
        t = t.tocsr()
        out = np.empty(t.shape[0], dtype=np.int64)
        for i in range(t.shape[0]):
            lo, hi = t.indptr[i], t.indptr[i + 1]
            out[i] = t.indices[lo + int(np.argmax(t.data[lo:hi]))]
        return out
    return np.asarray(np.argmax(np.asarray(t), axis=1), dtype=np.int64)


def _step(
    model: POMDP, a: int, s: int, setup: Setup | None = None
) -> tuple[float, int]:
    """Reward and (deterministic) next state of the search POMDP."""
    if setup is not None:
        return float(model.R[a, s]), int(setup.next_states(model)[a, s])
    row = model.T[a][s]
    row = row.toarray().ravel() if hasattr(row, "toarray") else np.asarray(row).ravel()
    return float(model.R[a, s]), int(np.argmax(row))


def _observation(
    world: World, robot: str, target: str, setup: Setup, rng: np.random.Generator
):
    local = detect(world, robot, setup.detector, rng)
    outcome = "detected" if target in local.objects else "not_detected"
    return local, f"obs({robot},{outcome})"


def run_pomdp_agent(
    setup: Setup,
    world: World,
    target: str,
    rng: np.random.Generator,
    *,
    agent: str,
    room: str,
    extras: Sequence[str] = (),
    trace: list[dict[str, Any]] | None = None,
) -> Outcome:
    """One episode of ``sarp``, ``corpp`` or ``uniform`` (see the module docstring).

    With ``trace`` (a list), one record per action is appended: the action's
    label, the target marginals of ``b`` and ``b'`` it was chosen from, the
    observation that followed and the ``Pr(Q | V)`` applied to it (None when
    none was), for the report-time checks of :mod:`domains.search.calibration`.
    """
    scaled = agent == "uniform" and len(extras) > 0
    model, policy = (
        setup.uniform_model(len(extras)) if scaled else (setup.model, setup.policy)
    )
    locs = setup.locations
    keep = setup.keep_context and agent == "sarp"
    ctrl = setup.controller(
        model, policy, every_observation=keep, carry=setup.carry_context
    )
    prior = None
    if agent == "corpp":
        prior_t = corpp_prior(target, locs, world.map_labels, setup.rules, setup.trust)
        p = np.zeros(model.n_states)
        col_t = model.states.column("target")
        init = np.asarray(model.initial, dtype=float)
        n = model.states.n_assignments
        p[:n] = init[:n] * np.array([prior_t[locs[i]] for i in col_t])
        prior = p / p.sum()
    ctrl.reset(prior)
    robot_col = model.states.column("robot")
    robot_values = model.states.factor("robot").values
    robot = robot_values[
        int(robot_col[int(np.argmax(model.initial[: model.states.n_assignments]))])
    ]
    s = _state(model, world, target, robot, extras if scaled else ())
    graph = GlobalSceneGraph()
    visited: list[str] = []
    looks: list[Any] = []
    cost = 0.0
    for step in range(1, setup.steps + 1):
        a = ctrl.act()
        label = model.actions.label(a)
        if trace is not None:
            trace.append(
                {
                    "action": label,
                    "b": _target_marginal(model, ctrl.belief, len(locs)),
                    "b_acting": _target_marginal(model, ctrl.acting_belief, len(locs)),
                }
            )
        reward, s_next = _step(model, a, s, setup)
        if label.startswith("report("):
            return Outcome(cost, label == f"report({world.location_of(target)})", step)
        cost -= reward
        s = s_next
        robot = robot_values[int(robot_col[s])]
        local, o = _observation(world, robot, target, setup, rng)
        p_q = None
        if agent == "sarp":
            graph = graph.merge(local)
            looks.append(local)
            if robot not in visited:
                visited.append(robot)
            if o.endswith(",detected)") or (
                keep and any(target in x.objects for x in looks)
            ):
                p_q = noisy_posterior(
                    graph,
                    visited,
                    setup.potentials[room],
                    target,
                    locs,
                    accuracy=setup.detector.accuracy,
                    false_positive=setup.detector.false_positive,
                    hidden=extras,
                    floor=setup.floor,
                    min_relation=setup.min_relation,
                    looks=looks if setup.every_look else None,
                    presence=setup.presence.get(room) if setup.every_look else None,
                    **_relation_kw(setup),
                )
        ctrl.observe(o, p_q)
        if trace is not None:
            trace[-1]["obs"] = o
            trace[-1]["p_q"] = None if p_q is None else [p_q[x] for x in locs]
    return Outcome(cost, False, setup.steps)


def _relation_kw(setup: Setup) -> dict[str, Any]:
    """The detector's relation rates for SARP's network (none when switched off)."""
    if not (setup.relation_evidence and setup.every_look):
        return {}
    det = setup.detector
    return {
        "relation_accuracy": det.relation_accuracy,
        "false_relation": det.false_relation,
        "n_predicates": len(det.predicates),
        "relation_floor": setup.relation_floor,
        "partner_relations": setup.partner_relations,
    }


def _target_marginal(model: POMDP, b: Belief, k: int) -> list[float]:
    n = model.states.n_assignments
    col = model.states.column("target")
    return np.bincount(col, weights=b.p[:n], minlength=k).tolist()


def sweep_plan(model: POMDP, start: str) -> list[str]:
    """The predefined sweep: go actions of the cheapest walk observing every location.

    The start is observed by a stay (an illegal ``go(start)``, one move's
    cost); every location passed on the way is observed too.  Distances are
    the move costs of the model (``-R`` of each legal go).
    """
    locs = list(model.states.factor("robot").values)
    g = nx.Graph()
    robot_col = model.states.column("robot")
    n = model.states.n_assignments
    for a, label in enumerate(model.actions.labels):
        if not label.startswith("go("):
            continue
        dest = label[3:-1]
        for s in range(n):
            src = locs[int(robot_col[s])]
            _, sp = _step(model, a, s)
            if locs[int(robot_col[sp])] == dest and src != dest:
                g.add_edge(src, dest, weight=-float(model.R[a, s]))
    dist = dict(nx.all_pairs_dijkstra_path_length(g))
    paths = dict(nx.all_pairs_dijkstra_path(g))
    others = [x for x in locs if x != start]
    best: tuple[float, tuple[str, ...]] | None = None
    for order in permutations(others):
        d, here = 0.0, start
        for x in order:
            d += dist[here][x]
            here = x
        if best is None or d < best[0]:
            best = (d, order)
    assert best is not None
    plan = [f"go({start})"]
    here = start
    for x in best[1]:
        if x in [p[3:-1] for p in plan]:
            continue  # already seen on the way
        plan += [f"go({y})" for y in paths[here][x][1:]]
        here = x
    return plan


def run_predefined(
    setup: Setup, world: World, target: str, rng: np.random.Generator
) -> Outcome:
    """The sweep, then ``report`` of the filtered belief's most likely location."""
    model = setup.model
    locs = setup.locations
    robot_col = model.states.column("robot")
    robot_values = model.states.factor("robot").values
    n = model.states.n_assignments
    s = int(np.argmax(model.initial[:n]))
    start = robot_values[int(robot_col[s])]
    if ("plan", start) not in setup.cache:
        setup.cache[("plan", start)] = sweep_plan(model, start)
    plan = setup.cache[("plan", start)]
    b = Belief.initial(model)
    cost, steps = 0.0, 0
    for label in plan[: setup.steps - 1]:
        a = model.actions.index(label)
        reward, s = _step(model, a, s, setup)
        cost -= reward
        steps += 1
        robot = robot_values[int(robot_col[s])]
        _, o = _observation(world, robot, target, setup, rng)
        b = update(model, b, a, model.observations.index(o))
    col_t = model.states.column("target")
    marg = np.bincount(col_t, weights=b.p[:n], minlength=len(locs))
    guess = locs[int(np.argmax(marg))]
    return Outcome(cost, guess == world.location_of(target), steps + 1)


# --------------------------------------------------------------------- trials
def _trial_rng(seed: int, room: str, trial: int, agent: str) -> np.random.Generator:
    """The detector-noise stream of one agent in one trial."""
    codes = [sum(ord(c) for c in room), AGENTS.index(agent)]
    return np.random.default_rng([seed, 1, *codes, trial])


def run(
    setup: Setup,
    trials: int,
    seed: int,
    *,
    extra_levels: Sequence[int] = (0,),
    agents: Sequence[str] = AGENTS,
    progress: Callable[[int], None] | None = None,
    jobs: int | str | None = 1,
) -> dict[tuple[str, str, int], list[Outcome]]:
    """``{(agent, room, extra_objects): outcomes}`` over ``trials`` per room and level.

    Level 0 runs ``agents`` (Table 8.1); other levels run the agents of
    :data:`SCALING_AGENTS` among them (Fig. 8.5).  Each trial's world is drawn
    once from the seed and shared by every agent; each agent's detector noise
    has its own stream.  With ``jobs`` above one, blocks of trials run in that
    many worker processes: every trial draws from its own streams, so the
    outcomes (in the same order) do not depend on it.
    """
    blocks = [(k, room, t0, min(trials, t0 + TRIAL_BLOCK))
              for k in extra_levels for room in setup.scenes
              for t0 in range(0, trials, TRIAL_BLOCK)]
    from planners.solvers.parallel import resolve_jobs

    n_jobs = min(resolve_jobs(jobs), len(blocks))
    out: dict[tuple[str, str, int], list[Outcome]] = {}
    if n_jobs == 1:
        for block in blocks:
            for key, res in _trial_block(setup, seed, agents, block, progress):
                out.setdefault(key, []).append(res)
        return out
    from planners.solvers.parallel import worker_pool

    for k in extra_levels:  # (solved here, once, if the setup has no policy yet)
        setup.uniform_model(k)
    shipped = replace(setup, solve=None, cache={})
    with worker_pool(n_jobs, _trial_worker_start, (shipped, seed, tuple(agents))) as pool:
        for block, results in zip(blocks, pool.imap(_trial_worker, blocks), strict=True):
            for key, res in results:
                out.setdefault(key, []).append(res)
            if progress:
                progress(block[3] - block[2])
    return out


#: Trials per block of :func:`run` (a worker's unit of work with ``jobs``).
TRIAL_BLOCK = 50

_WORKER: dict[str, Any] = {}


def _trial_worker_start(setup: Setup, seed: int, agents: tuple[str, ...]) -> None:
    _WORKER.update(setup=setup, seed=seed, agents=agents)


def _trial_worker(block: tuple[int, str, int, int]) -> list[tuple[tuple[str, str, int], Outcome]]:
    w = _WORKER
    return list(_trial_block(w["setup"], w["seed"], w["agents"], block, None))


def _trial_block(
    setup: Setup,
    seed: int,
    agents: Sequence[str],
    block: tuple[int, str, int, int],
    progress: Callable[[int], None] | None,
) -> Iterator[tuple[tuple[str, str, int], Outcome]]:
    """The outcomes of trials ``t0 .. t1 - 1`` of one room and level, agent by agent."""
    k, room, t0, t1 = block
    scenes = setup.scenes[room]
    these = list(agents) if k == 0 else [a for a in agents if a in SCALING_AGENTS]
    for t in range(t0, t1):
        # The world, target and agents' noise do not depend on k (common
        # random numbers across levels); only the extra objects do.
        wrng = np.random.default_rng([seed, 2, sum(ord(c) for c in room), t])
        scene = scenes[int(wrng.integers(len(scenes)))]
        targets = [x for x in setup.targets[room] if x in scene.objects]
        if not targets:
            raise EngineError(
                f"scene {scene.name} has none of the {room} targets"
            )
        target = targets[int(wrng.integers(len(targets)))]
        world = make_world(
            scene, setup.locations, setup.relations, setup.world_spec, wrng
        )
        others = sorted(o for o in scene.objects if o != target)
        if k > len(others):
            raise EngineError(
                f"--extra-objects {k}: scene {scene.name} has "
                f"{len(others)} others"
            )
        xrng = np.random.default_rng([seed, 3, k, sum(ord(c) for c in room), t])
        extras = [
            others[i]
            for i in sorted(xrng.choice(len(others), size=k, replace=False))
        ]
        for agent in these:
            rng = _trial_rng(seed, room, t, agent)
            if agent == "predefined":
                res = run_predefined(setup, world, target, rng)
            else:
                res = run_pomdp_agent(
                    setup,
                    world,
                    target,
                    rng,
                    agent=agent,
                    room=room,
                    extras=extras,
                )
            yield (agent, room, k), res
        if progress:
            progress(1)


def records(
    outcomes: Mapping[tuple[str, str, int], list[Outcome]], seed: int
) -> list[dict[str, Any]]:
    """Tidy records per (agent, room, extra_objects), plus ``room: all`` per level."""
    grouped: dict[tuple[str, str, int], list[Outcome]] = {}
    for (agent, room, k), res in outcomes.items():
        grouped.setdefault((agent, room, k), []).extend(res)
        grouped.setdefault((agent, "all", k), []).extend(res)
    out = []
    for (agent, room, k), res in grouped.items():
        metrics = {
            "cost": mean_metric([r.cost for r in res], bounds=NON_NEGATIVE),
            "success": mean_metric([float(r.success) for r in res], bounds=SHARE),
        }
        out.append(
            record(EXPERIMENT, agent, {"room": room, "extra_objects": k}, metrics, seed)
        )
    order = {a: i for i, a in enumerate(AGENTS)}
    rooms = {r: i for i, r in enumerate([*ROOM_SCENES, "all"])}
    out.sort(
        key=lambda r: (
            r["condition"]["extra_objects"],
            rooms[r["condition"]["room"]],
            order[r["agent"]],
        )
    )
    return out


def table(recs: Iterable[Mapping[str, Any]]) -> str:
    """A plain-text table: cost and success with 95 % intervals, as
    :func:`domains.records.format_interval` writes them (``mean (n=1)`` for a
    single trial, whose record carries the point as its interval)."""
    lines = [
        f"{'extra':>5}  {'room':<12} {'agent':<11} {'cost [95% CI]':<22}  "
        f"{'success [95% CI]':<22}  {'n':>5}",
    ]
    for r in recs:
        c, s = r["metrics"]["cost"], r["metrics"]["success"]
        lines.append(
            f"{r['condition']['extra_objects']:>5}  {r['condition']['room']:<12} "
            f"{r['agent']:<11} {format_interval(c, 1):<22}  {format_interval(s, 3):<22}  "
            f"{c['n']:>5}"
        )
    return "\n".join(lines)


def plot(recs: Sequence[Mapping[str, Any]], folder: str | Path) -> list[Path]:
    """PNG plots: cost and success per room and agent; cost against extra objects."""
    from domains.plots import grouped_record_bars, pyplot

    plt = pyplot()

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    base = [r for r in recs if r["condition"]["extra_objects"] == 0]
    rooms = [
        x
        for x in [*ROOM_SCENES, "all"]
        if any(r["condition"]["room"] == x for r in base)
    ]
    agents = [a for a in AGENTS if any(r["agent"] == a for r in base)]
    if base:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
        for ax, metric in zip(axes, ("cost", "success"), strict=True):
            grouped_record_bars(
                ax, base, metric, x_key="room", x_values=rooms,
                group_key="agent", group_values=agents,
            )
            ax.tick_params(axis="x", rotation=20)
            ax.set_title(f"{metric} (Table 8.1)")
            ax.grid(axis="y", alpha=0.3)
        # one legend above both panels (inside the cost panel it covered the
        # kitchen bars; QA 5)
        handles, labels = axes[0].get_legend_handles_labels()
        if labels:
            fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=8,
                       frameon=False)
        fig.tight_layout(rect=(0, 0, 1, 0.92))
        p = folder / "search_table.png"
        fig.savefig(p, dpi=120)
        plt.close(fig)
        paths.append(p)
    levels = sorted({r["condition"]["extra_objects"] for r in recs})
    if len(levels) > 1:
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
        for ax, metric in zip(axes, ("cost", "success"), strict=True):
            for agent in SCALING_AGENTS:
                pts = sorted(
                    (
                        (r["condition"]["extra_objects"], r["metrics"][metric])
                        for r in recs
                        if r["agent"] == agent and r["condition"]["room"] == "all"
                    ),
                    key=lambda x: x[0],
                )
                if pts:
                    ax.errorbar(
                        [k for k, _ in pts],
                        [m["mean"] for _, m in pts],
                        yerr=[
                            [m["mean"] - m["ci_low"] for _, m in pts],
                            [m["ci_high"] - m["mean"] for _, m in pts],
                        ],
                        marker="o",
                        capsize=3,
                        label=agent,
                    )
            ax.set_xlabel("extra (non-target) objects")
            ax.set_ylabel(metric)
            ax.set_xticks(levels)
            ax.set_title(f"{metric} against extra objects (Fig. 8.5)")
            ax.grid(alpha=0.3)
        axes[0].legend()
        fig.tight_layout()
        p = folder / "search_scaling.png"
        fig.savefig(p, dpi=120)
        plt.close(fig)
        paths.append(p)
    return paths


def demo_records(
    trials: int = 25,
    seed: int = 0,
    *,
    data_dir: str | Path | None = None,
    rooms: Sequence[str] = tuple(ROOM_SCENES),
    timeout: float = 5.0,
    policies: str | Path | None = None,
) -> list[dict[str, Any]]:
    """A small run for ``kbsdm demo``: tidy records of all four agents, no scaling.

    ``trials`` per room type (25, the default, took 18 s of CPU and 32 s of
    wall time on the shared 2-core container with a saved policy: data
    loading and CALCphi over 3000 images per room type, the solve's
    ``timeout`` when no policy is saved, then the trials); see
    :func:`build_setup` for ``policies``.
    """
    setup = build_setup(data_dir, rooms, seed, timeout=timeout, policies=policies)
    return records(run(setup, trials, seed), seed)
