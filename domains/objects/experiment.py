"""The object-property identification experiments (dissertation section 5.4).

Protocol of :func:`run_objects` (one run, seeded):

1. The data set's objects are split into ``n_folds`` folds.  For each fold the
   perception is learned (:func:`planners.objects.learn_perception`) on the
   other folds' objects only and written with the data's costs into a
   temporary KB folder: a test object is never in the training set of the
   classifiers, the weights, or the model.  (``perception="shipped"`` uses
   the confusion counts that come with the data instead, one KB for all
   objects: faster, but those counts were cross-validated over every object,
   so the objects are not held out; the demo uses it.)
2. Trial ``i``: a test object uniformly among all objects, then a query:

   - **Sinapov14**: ``properties`` (1-3) of its attributes (weight, colour,
     contents) at random; with probability 1/2 the description gives the
     object's own values, otherwise values drawn until at least one is wrong
     ("a blue heavy bottle").
   - **Thomason16**: ``properties`` predicates drawn uniformly among those the
     fold could learn (the ``ask`` action is available).

   The queried predicates' truths are the object's labels.  ``irrelevant``
   more predicates (the "super-MOMDP"), drawn among the others, are hidden
   factors of the model that no report names.
3. Each agent acts in the query's MOMDP built from the fold's knowledge
   (policies are cached per fold and predicate set; SARSOP stops at the gap
   or the time limit).  Transitions and observations are sampled from that
   model, as the original simulator does (../shared/original-parameters.md
   section 3.3).

Metrics per agent: ``cost`` (behaviour costs), ``accuracy`` (every queried
value reported right) and ``reward`` (undiscounted total, report included),
each with a Student-t 95 % interval clipped to the range the metric can take
in the condition's models (:func:`domains.objects.baselines.trial_bounds`:
cost >= 0, reward at most the report reward with the shipped costs); the
MOMDP also gets ``policy_seconds`` (the solve time of the policy each trial
used).

:func:`run_super` repeats the MOMDP run with 0, 1, 2, ... irrelevant
predicates: the question is the same, the model grows as ``6 * 2^(k+n) + 1``
states and the policy computed within the time limit gets worse -- why the
controller is built for the query alone.
"""

from __future__ import annotations

import tempfile
import zlib
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from domains import SHARED_DATA, SOLVE_CLOCK
from domains.objects.baselines import AGENTS, make_agent, run_trial, trial_bounds
from domains.objects.data import (
    SINAPOV14,
    SINAPOV_BEHAVIOURS,
    THOMASON16,
    THOMASON_BEHAVIOURS,
    Dataset,
    dataset_folder,
    load_confusion_counts,
    load_dataset,
)
from domains.records import SHARE, mean_metric, record
from planners.objects import (
    KB_DIR,
    Confusion,
    build,
    constant,
    learn_perception,
    settings,
    write_learned,
)

__all__ = [
    "AGENT_NAMES",
    "DATASETS",
    "SHIPPED_DENOMINATOR",
    "learnable_predicates",
    "demo_records",
    "open_world",
    "run_objects",
    "run_sinapov14",
    "run_super",
    "super_problem",
    "world_from",
]

AGENT_NAMES = ("momdp", *AGENTS)
DATASETS = ("sinapov14", "thomason16")
#: Thomason16 predicates with at least this many positive and negative
#: objects are queried (the original: >= 5 of each,
#: perception_pomdp@4ab4abf constructor.py:288-306).
MIN_OBJECTS = 5
#: A fold learns a predicate only with at least this many positive and
#: negative training objects (its inner cross-validation needs both).
MIN_TRAIN = 2
#: SARSOP's default target gap as a share of the report reward (a solver
#: setting, not domain knowledge).
GAP_SHARE = 0.01
#: Denominator cap of the data's own (``perception="shipped"``) rates: their
#: cross-validation totals run to thousands of trials (Sinapov14's drop: 4628899488
#: for brown, medium, rice), past clingo's 32-bit integers for three predicates;
#: 100^3 < 2^31 (the demo's cap since its first version).
SHIPPED_DENOMINATOR = 100
#: Denominator cap of the rates for the super-MOMDP (clingo's integers are
#: 32-bit and a reading multiplies one rate per hidden predicate: 20^7 < 2^31).
SUPER_DENOMINATOR = 20
#: The most predicates (queried + irrelevant) of a super-MOMDP model: a reading
#: multiplies one rate per predicate, each with a denominator <= SUPER_DENOMINATOR,
#: and the product must fit clingo's 32-bit integers (20^7 < 2^31 <= 20^8).
SUPER_PREDICATES = max(k for k in range(1, 32) if SUPER_DENOMINATOR**k < 2**31)


def super_problem(properties: int, irrelevant: int) -> str | None:
    """Why the super-MOMDP cannot add ``irrelevant`` predicates to ``properties`` queried ones, or None.

    Checked before any learning or solving: past :data:`SUPER_PREDICATES` the
    model's rates overflow clingo's integers whatever the data.
    """
    if properties + irrelevant <= SUPER_PREDICATES:
        return None
    return (f"{properties} queried + {irrelevant} irrelevant predicates make models of "
            f"{properties + irrelevant} predicates, more than the {SUPER_PREDICATES} whose rates "
            f"(denominators <= {SUPER_DENOMINATOR}, one per predicate in a reading) fit clingo's "
            "32-bit integers")


def _describe(
    name: str, k: int, rng: np.random.Generator, values: list[list[str]]
) -> list[str]:
    own = name.split("_")
    attrs = sorted(rng.choice(3, size=k, replace=False).tolist())
    if rng.random() < 0.5:
        return [own[a] for a in attrs]
    while True:
        desc = [values[a][int(rng.integers(len(values[a])))] for a in attrs]
        if any(d != own[a] for d, a in zip(desc, attrs, strict=True)):
            return desc


def _queryable(d: Dataset) -> list[str]:
    """The predicates a query may name (Thomason16: enough positives and negatives)."""
    if d.name == "sinapov14":
        return list(d.predicates)
    n = len(d.labels)
    out = []
    for p in d.predicates:
        pos = sum(d.labels[o][p] for o in d.labels)
        if min(pos, n - pos) >= MIN_OBJECTS:
            out.append(p)
    return out


def learnable_predicates(
    d: Dataset, candidates: Sequence[str], train: Sequence[str] | None = None
) -> list[str]:
    """The ``candidates`` with at least :data:`MIN_TRAIN` positive and negative
    objects among ``train`` (default: every object), in their order."""
    objects = list(d.labels) if train is None else list(train)
    return [
        p
        for p in candidates
        if min(
            sum(d.labels[o][p] for o in objects),
            sum(not d.labels[o][p] for o in objects),
        )
        >= MIN_TRAIN
    ]


@dataclass
class _Fold:
    kb: list[Path]
    predicates: list[str]  # queryable here, as KB constants
    held: list[str] = field(default_factory=list)
    counts: dict[tuple[str, str], Confusion] = field(default_factory=dict)
    settings: Any = None


@dataclass
class _World:
    """The data, the folds and their knowledge folders, built lazily.

    With ``lazy`` (Thomason16: 45 queryable predicates, a run asks about a
    few at a time) a fold learns a predicate when a query first names it,
    seeded by the fold and the predicate's name, so the counts do not depend
    on the order of the queries; otherwise it learns every predicate at once.
    """

    d: Dataset
    data: Path
    perception: str
    n_folds: int
    seed: int
    max_denominator: int | None
    tmp: Path
    lazy: bool = False
    folds: list[list[str]] = field(default_factory=list)
    fold_of: dict[str, int] = field(default_factory=dict)
    learned: dict[int, _Fold] = field(default_factory=dict)
    name_of: dict[str, str] = field(default_factory=dict)  # constant -> data name

    def fold(self, f: int, candidates: Sequence[str]) -> _Fold:
        """Fold ``f``'s knowledge folder (created, and learned unless lazy)."""
        if f in self.learned:
            return self.learned[f]
        folder = self.tmp / f"fold{f}"
        folder.mkdir()
        if self.perception == "shipped":
            counts = _shipped_counts(self.d, self.data)
            fold = _Fold([KB_DIR, folder], [], [], counts)
            fold.predicates = sorted(
                {constant(p) for _, p in counts} & {constant(p) for p in candidates}
            )
            self._write(fold)
        else:
            held = self.folds[f]
            train = [o for o in self.d.labels if o not in set(held)]
            learnable = learnable_predicates(self.d, candidates, train)
            fold = _Fold([KB_DIR, folder], sorted(constant(p) for p in learnable), held)
            if not self.lazy:
                fold.counts = learn_perception(
                    self.d.contexts,
                    self.d.labels,
                    learnable,
                    exclude=held,
                    seed=self.seed + f,
                ).confusion
                self._write(fold)
        self.learned[f] = fold
        return fold

    def ensure(self, f: int, predicates: Sequence[str]) -> None:
        """Learn the (KB-constant) ``predicates`` fold ``f`` lacks (lazy worlds)."""
        fold = self.learned[f]
        if self.perception == "shipped" or not self.lazy:
            return
        have = {constant(p) for _, p in fold.counts}
        missing = [self.name_of[p] for p in predicates if p not in have]
        for p in missing:
            fold.counts.update(
                learn_perception(
                    self.d.contexts,
                    self.d.labels,
                    [p],
                    exclude=fold.held,
                    seed=self.seed + 1000 * f + zlib.crc32(p.encode()) % 1000,
                ).confusion
            )
        if missing or not (fold.kb[1] / "learned.lp").exists():
            self._write(fold)

    def _write(self, fold: _Fold) -> None:
        write_learned(
            fold.kb[1],
            fold.counts,
            costs=self.d.costs,
            provenance={
                "dataset": self.d.name,
                "perception": self.perception,
                "held_out": " ".join(fold.held) or "none",
            },
            max_denominator=self.max_denominator,
            dataset=self.d.name,
        )


def _shipped_counts(d: Dataset, data: Path) -> dict[tuple[str, str], Confusion]:
    """The data's own counts, complete (every predicate x behaviour)."""
    if d.name == "sinapov14":
        sub = dataset_folder(data, SINAPOV14)
        return load_confusion_counts(
            sub / "confusion_matrices_train12.csv",
            SINAPOV_BEHAVIOURS,
            predicates=d.predicates,
            complete=True,
        )
    # the I Spy vocabulary (80 predicates) is not the annotations' (81)
    sub = dataset_folder(data, THOMASON16)
    return load_confusion_counts(
        sub / "ispy_game" / "xval_predicate_behavior_confusion_matrices.csv",
        {b: b for b in THOMASON_BEHAVIOURS},
        complete=True,
    )


def _world(
    dataset: str,
    data: str | Path,
    rng: np.random.Generator,
    *,
    perception: str,
    n_folds: int,
    seed: int,
    max_denominator: int | None,
    tmp: Path,
) -> _World:
    from engine.errors import EngineError

    if perception not in ("learned", "shipped"):
        raise EngineError(
            f"unknown perception `{perception}`", hint="use `learned` or `shipped`"
        )
    return world_from(
        load_dataset(dataset, data),
        tmp,
        rng,
        data=Path(data),
        perception=perception,
        n_folds=n_folds,
        seed=seed,
        max_denominator=max_denominator,
    )


def world_from(
    d: Dataset,
    tmp: Path,
    rng: np.random.Generator,
    *,
    data: Path | None = None,
    perception: str = "learned",
    n_folds: int = 4,
    seed: int = 0,
    max_denominator: int | None = None,
) -> _World:
    """The world of a loaded (or synthetic) data set: objects shuffled into folds.

    ``tmp`` holds the generated knowledge folders; ``data`` is needed for
    ``perception="shipped"`` only; its rates are capped at
    :data:`SHIPPED_DENOMINATOR` unless ``max_denominator`` says otherwise.
    """
    if perception == "shipped" and max_denominator is None:
        max_denominator = SHIPPED_DENOMINATOR
    w = _World(
        d,
        data or tmp,
        perception,
        n_folds,
        seed,
        max_denominator,
        tmp,
        lazy=d.name == "thomason16",
    )
    order = list(d.objects)
    if perception == "learned" and n_folds > len(order):
        from engine.errors import EngineError

        # (the folds past the objects were empty; the others held one object each)
        raise EngineError(
            f"{n_folds} folds of the {len(order)} objects of {d.name}: "
            f"{n_folds - len(order)} folds would hold no object",
            hint=f"give --folds {len(order)} or fewer",
        )
    rng.shuffle(order)
    k = n_folds if perception == "learned" else 1
    w.folds = [sorted(order[i::k]) for i in range(k)]
    w.fold_of = {o: i for i, f in enumerate(w.folds) for o in f}
    w.name_of = {constant(p): p for p in d.predicates}
    return w


@contextmanager
def open_world(
    dataset: str,
    data: str | Path,
    *,
    seed: int = 0,
    n_folds: int = 4,
    perception: str = "learned",
    max_denominator: int | None = None,
) -> Iterator[_World]:
    """The data, folds and (lazily) learned knowledge folders, shared by conditions.

    Pass it as ``world=`` to several :func:`run_objects` calls so that each
    fold is learned once; the folds depend on ``seed`` only, so sharing
    changes no number.
    """
    with tempfile.TemporaryDirectory(prefix="kbsdm-objects-") as tmp:
        yield _world(
            dataset,
            data,
            np.random.default_rng([seed, 0]),
            perception=perception,
            n_folds=n_folds,
            seed=seed,
            max_denominator=max_denominator,
            tmp=Path(tmp),
        )


def _bounds(models: Sequence[Any]) -> dict[str, tuple[float, float]]:
    """The range of each metric over the condition's models (:func:`trial_bounds`):
    the intervals are clipped to it (a few trials reached past it: a reward
    interval above the report reward, a cost one below 0)."""
    out: dict[str, tuple[float, float]] = {"accuracy": SHARE, "policy_seconds": (0.0, float("inf"))}
    for m in models:
        for k, (lo, hi) in trial_bounds(m).items():
            a, b = out.get(k, (lo, hi))
            out[k] = (min(a, lo), max(b, hi))
    return out


def _metrics(rows: list[tuple[float, ...]], names: Sequence[str],
             bounds: dict[str, tuple[float, float]] | None = None) -> dict[str, Any]:
    arr = np.array(rows, dtype=float)
    bounds = {"accuracy": SHARE} if bounds is None else bounds
    return {m: mean_metric(arr[:, j], bounds=bounds.get(m)) for j, m in enumerate(names)}


def agent_seed(trial_seed: int) -> list[int]:
    """The seed of a random baseline's choices in the trial seeded ``trial_seed``.

    The trial's world (transitions and readings) draws from
    ``default_rng(trial_seed)``; an agent seeded with the same integer would
    draw the identical stream (Random's second action was floor(13 x the
    world's first transition uniform) in every trial).  ``[trial_seed, 1]``
    spawns a stream of its own from the same trial seed, so a trial still
    repeats exactly and the agent's choices are independent of its world.
    """
    return [int(trial_seed), 1]


def run_objects(
    dataset: str,
    data: str | Path,
    *,
    trials: int,
    properties: int = 2,
    irrelevant: int = 0,
    seed: int = 0,
    n_folds: int = 4,
    timeout: float = 5.0,
    gap: float | None = None,
    perception: str = "learned",
    agents: Sequence[str] = AGENT_NAMES,
    max_denominator: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    world: _World | None = None,
    jobs: int | str | None = 1,
) -> list[dict[str, Any]]:
    """Run one condition; one tidy record per agent (see the module docstring).

    Parameters
    ----------
    dataset
        ``sinapov14`` or ``thomason16``.
    data
        The MPI data folder (``../shared/data/mpi``).
    trials, seed
        Trials of the condition; same seed, same numbers (as long as every
        policy reaches ``gap`` before ``timeout``: a policy cut by the time
        limit depends on the machine's speed).
    properties
        Queried predicates per trial (1-3).
    irrelevant
        Extra hidden predicates no report names (the super-MOMDP).
    n_folds
        Object folds for held-out learning.
    timeout, gap
        SARSOP's time limit (5 s, the dissertation's figure) and target gap
        (absolute, at b0); None: :data:`GAP_SHARE` of the report reward (the
        model's largest reward): 1.0 for Sinapov14, 5.0 for Thomason16.
    perception
        ``learned`` (held-out objects) or ``shipped`` (the data's own counts).
    agents
        A subset of :data:`AGENT_NAMES`.
    max_denominator
        Cap of the learned rates' denominators (see
        :func:`planners.objects.rescale`); None keeps the learned counts, and
        caps the shipped ones at :data:`SHIPPED_DENOMINATOR`.
    jobs
        Worker processes for the solves (``"auto"``: one per core; see
        :mod:`planners.solvers.parallel`).  The numbers do not depend on it;
        ``policy_seconds`` is each solve's wall time in its own process.
    """
    from engine.errors import EngineError
    from planners.controller import Controller
    from planners.solvers.parallel import imap_solve

    if dataset not in DATASETS:
        raise EngineError(
            f"unknown data set `{dataset}`", hint="sinapov14 or thomason16"
        )
    if not 1 <= properties <= 3:
        raise EngineError(f"properties must be 1, 2 or 3, actual {properties}")
    if trials < 1:
        raise EngineError(f"trials must be at least 1, actual {trials}")
    for a in agents:
        if a not in AGENT_NAMES:
            raise EngineError(f"unknown agent `{a}`", hint=", ".join(AGENT_NAMES))
    rng = np.random.default_rng(seed)  # objects, queries, trial seeds
    irr_rng = np.random.default_rng([seed, 1])  # irrelevant predicates only
    owned = ExitStack()  # a world of its own when none is shared
    if world is None:
        world = owned.enter_context(
            open_world(
                dataset,
                data,
                seed=seed,
                n_folds=n_folds,
                perception=perception,
                max_denominator=max_denominator,
            )
        )
    d = world.d
    candidates = _queryable(d)
    values = (
        [sorted({o.split("_")[a] for o in d.objects}) for a in range(3)]
        if dataset == "sinapov14"
        else []
    )
    # Three passes with the draws of one sequential loop: (1) every trial's
    # object, query and seed, learning and compiling each new query's model in
    # the order the trials first need it; (2) those models solved, in worker
    # processes with `jobs` > 1 (work-clock solves: the same policies in any
    # order); (3) the trials, each as soon as its policy is there.
    Key = tuple[int, tuple[str, ...], tuple[str, ...]]
    specs: list[tuple[Key, str, list[str], list[str], int]] = []
    built: dict[Key, tuple[Any, Any]] = {}  # key -> (model, settings), first-need order
    results: dict[str, list[tuple[float, ...]]] = {a: [] for a in agents}
    solved = None
    try:
        for _ in range(trials):
            obj = d.objects[int(rng.integers(len(d.objects)))]
            f = world.fold_of[obj]
            fold = world.fold(f, candidates)
            if dataset == "sinapov14":
                preds = sorted(_describe(obj, properties, rng, values))
            else:
                pick = rng.choice(len(fold.predicates), size=properties, replace=False)
                preds = sorted(fold.predicates[int(j)] for j in pick)
            others = [p for p in fold.predicates if p not in preds]
            pick = irr_rng.choice(
                len(others), size=min(irrelevant, len(others)), replace=False
            )
            irr = sorted(others[int(j)] for j in pick)
            key = (f, tuple(preds), tuple(irr))
            if key not in built:
                world.ensure(f, [*preds, *irr])
                if fold.settings is None:  # the same for every query of the data set
                    fold.settings = settings(preds, kb=fold.kb, dataset=dataset)
                built[key] = (build(preds, kb=fold.kb, dataset=dataset, irrelevant=irr),
                              fold.settings)
            specs.append((key, obj, preds, irr, int(rng.integers(2**31))))
        models = [m for m, _ in built.values()]
        solved = imap_solve(
            models, "sarsop", jobs=jobs, timeout=timeout, seed=seed, clock=SOLVE_CLOCK,
            each=[{"gap": GAP_SHARE * float(np.max(m.R)) if gap is None else gap}
                  for m in models],
        )
        order = list(built)
        ready: dict[Key, tuple[Any, float]] = {}
        for i, (key, obj, preds, irr, trial_seed) in enumerate(specs):
            while key not in ready:
                done = next(solved)
                ready[order[len(ready)]] = (done.result.policy, done.seconds)
            model, st = built[key]
            policy, seconds = ready[key]
            truth = {p: d.labels[obj][world.name_of[p]] for p in [*preds, *irr]}
            for a in agents:
                agent = (
                    Controller(model, policy)
                    if a == "momdp"
                    else make_agent(a, model, st, seed=agent_seed(trial_seed))
                )
                t = run_trial(
                    model, agent, truth, rng=np.random.default_rng(trial_seed)
                )
                row = (t.cost, float(t.correct), t.reward)
                results[a].append((*row, seconds) if a == "momdp" else row)
            if progress is not None:
                progress(i + 1, trials)
    finally:
        if solved is not None:
            solved.close()  # (stops the workers if a trial failed)
        owned.close()
    condition = {"dataset": dataset, "properties": properties, "irrelevant": irrelevant}
    bounds = _bounds([m for m, _ in built.values()])
    out = []
    for a in agents:
        names = ["cost", "accuracy", "reward"] + (
            ["policy_seconds"] if a == "momdp" else []
        )
        out.append(record("objects", a, condition, _metrics(results[a], names, bounds), seed))
    return out


def run_sinapov14(data: str | Path, **kwargs: Any) -> list[dict[str, Any]]:
    """:func:`run_objects` on Sinapov14 (kept for callers of the first version)."""
    return run_objects("sinapov14", data, **kwargs)


def run_super(
    dataset: str,
    data: str | Path,
    *,
    trials: int,
    levels: Sequence[int] = (0, 1, 2, 3, 4),
    properties: int = 2,
    seed: int = 0,
    n_folds: int = 4,
    timeout: float = 5.0,
    gap: float | None = None,
    perception: str = "learned",
    agents: Sequence[str] = ("momdp",),
    progress: Callable[[int, int], None] | None = None,
    jobs: int | str | None = 1,
) -> list[dict[str, Any]]:
    """The super-MOMDP experiment: ``properties`` queried, ``n`` irrelevant predicates.

    Every level runs the same trials (same seed: same objects, queries and
    draws); the learned rates are capped at denominator
    :data:`SUPER_DENOMINATOR` at every level (clingo's 32-bit integers), so
    only the model's size differs between levels.
    """
    from engine.errors import EngineError

    problem = super_problem(properties, max(levels, default=0))
    if problem is not None:  # (before the learning: it would fail at that level's model)
        raise EngineError(problem, hint=f"at most {max(SUPER_PREDICATES - properties, 0)} irrelevant "
                          f"predicates with {properties} queried")
    out: list[dict[str, Any]] = []
    done = 0
    with open_world(
        dataset,
        data,
        seed=seed,
        n_folds=n_folds,
        perception=perception,
        max_denominator=SUPER_DENOMINATOR,
    ) as world:
        for n in levels:

            def step(i: int, total: int, base: int = done) -> None:
                if progress is not None:
                    progress(base + i, trials * len(levels))

            out += run_objects(
                dataset,
                data,
                trials=trials,
                properties=properties,
                irrelevant=n,
                seed=seed,
                timeout=timeout,
                gap=gap,
                agents=agents,
                progress=step,
                world=world,
                jobs=jobs,
            )
            done += trials
    return out


def demo_records(
    data: str | Path | None = None, *, trials: int = 10, seed: int = 0, timeout: float = 5.0
) -> list[dict[str, Any]]:
    """A quick Sinapov14 run for ``kbsdm demo``: 2 properties, every agent.

    Uses the confusion counts shipped with the data (no learning, so the
    objects are not held out: say so where the numbers are shown) when
    ``data`` (default ``../shared/data/mpi``) holds them, else the synthetic
    data set of :mod:`domains.objects.synthetic` learned on the spot.
    10 trials took 16 s of CPU (46 s wall on the loaded 2-core machine).
    """
    root = Path(data) if data is not None else SHARED_DATA
    if (dataset_folder(root, SINAPOV14) / "confusion_matrices_train12.csv").is_file():
        return run_objects(
            "sinapov14",
            root,
            trials=trials,
            properties=2,
            seed=seed,
            perception="shipped",
            max_denominator=SHIPPED_DENOMINATOR,
            timeout=timeout,
        )
    return _synthetic_demo(trials=trials, seed=seed, timeout=timeout)


def _synthetic_demo(*, trials: int, seed: int, timeout: float) -> list[dict[str, Any]]:
    """The demo on synthetic data (no real data): learned counts, held-out objects."""
    from domains.objects.synthetic import make_dataset

    d = make_dataset(name="thomason16", n_objects=16, seed=seed)
    with tempfile.TemporaryDirectory(prefix="kbsdm-objects-demo-") as tmp:
        w = world_from(
            d, Path(tmp), np.random.default_rng([seed, 0]), n_folds=2, seed=seed
        )
        recs = run_objects(
            "thomason16",
            tmp,
            trials=trials,
            properties=2,
            seed=seed,
            world=w,
            timeout=timeout,
        )
    for r in recs:
        r["condition"]["dataset"] = "synthetic"
    return recs
