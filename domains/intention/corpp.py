"""Does knowledge make planning cheaper and more accurate?  The CORPP comparison.

A robot meets simulated passers-by and must report whether each intends to
interact.  Six strategies of the dissertation's LCORPP chapter are compared,
all built from the shipped knowledge in ``kb/intention/``:

====================  ======================================================
``L``   learning      report the trajectory classifier's output
``R``   reasoning     report ``P(interested | time, location) >= 1/2``
``L+R``               report ``P(interested | time, location, classifier) >= 1/2``
``P``   planning      the POMDP from a uniform prior over the intention
``R+P`` CORPP         the POMDP from the reasoner's prior (time, location)
``L+R+P`` LCORPP      the POMDP from the reasoner's prior with the classifier
====================  ======================================================

The world is simulated from the same knowledge: each person's identity, time,
location, intention and classifier output are drawn from the P-log program's
joint distribution (chain rule over exact posteriors), and reactions to the
robot's actions from the POMDP's observation model.  The classifier here is
therefore a *simulated* one with the confusion rates written in the knowledge
files (``classifier.plog``, or ``learned.plog`` once cross-validation has
written it) -- not the LSTM on real trajectories.  Which of the two a run
used is in :attr:`CorppResult.classifier` (and in the command's output).

Metrics are the dissertation's: interaction cost (negated sum of the costs of
the actions before the report), accuracy, precision, recall and F1 with
``interested`` as the positive class.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from domains import SOLVE_CLOCK
from engine.belief import Belief
from engine.model import POMDP

__all__ = ["STRATEGIES", "CorppResult", "StrategyScore", "run_corpp"]

STRATEGIES: tuple[str, ...] = ("L", "R", "L+R", "P", "R+P", "L+R+P")

#: The P-log attributes and the POMDP factor this experiment relies on.  They
#: are names in kb/intention, not numbers: the experiment fails with a clear
#: error if the knowledge base does not declare them.
CONTEXT = ("time", "location")
CLASSIFIER = "classifier"
INTENTION = "intention"
POSITIVE = "interested"
CLASSIFIER_POSITIVE = "one"


@dataclass(frozen=True)
class StrategyScore:
    """Per-strategy totals over the trials."""

    strategy: str
    trials: int
    cost_mean: float
    cost_ci: float
    accuracy: float
    precision: float
    recall: float
    f1: float

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class CorppResult:
    scores: tuple[StrategyScore, ...]
    trials: int
    seed: int
    policies_solved: int
    solver_gap: float = field(default=0.0)
    #: every policy reached the gap (so the numbers do not depend on timing)
    all_converged: bool = True
    #: per strategy, the metrics of the tidy records (cost and accuracy with
    #: Student-t intervals, F1, precision and recall with bootstrap ones)
    metrics: Mapping[str, Mapping[str, Any]] = field(default_factory=dict, compare=False)
    #: the classifier rules the simulated people and the reasoner used
    #: (:func:`domains.intention.knowledge.classifier_source`: classifier.plog's
    #: hand-set rates, or a generated learned.plog in their place)
    classifier: Mapping[str, Any] = field(default_factory=dict, compare=False)

    def records(self) -> list[dict[str, Any]]:
        """Tidy records, one per strategy (``kbsdm experiment corpp --json``)."""
        from domains.records import record

        return [record("corpp", s.strategy, {}, dict(self.metrics[s.strategy]), self.seed)
                for s in self.scores]

    def score(self, strategy: str) -> StrategyScore:
        return next(s for s in self.scores if s.strategy == strategy)

    def to_dict(self) -> dict[str, Any]:
        return {
            "trials": self.trials,
            "seed": self.seed,
            "policies_solved": self.policies_solved,
            "solver_gap": self.solver_gap,
            "all_converged": self.all_converged,
            "classifier": dict(self.classifier),
            "scores": [s.to_dict() for s in self.scores],
        }


def _sample_person(compiled: Any, order: Sequence[str], rng: np.random.Generator) -> dict[str, str]:
    """One draw from the P-log joint, attribute by attribute (chain rule)."""
    person: dict[str, str] = {}
    for attr in order:
        dist = compiled.marginal(attr, evidence=dict(person))
        values = list(dist)
        p = np.array([dist[v] for v in values])
        person[attr] = values[int(rng.choice(len(values), p=p / p.sum()))]
    return person


def _prior(model: POMDP, intention: Mapping[str, float]) -> Belief:
    """The model's initial belief with the intention marginal replaced."""
    b0 = Belief.initial(model)
    n = model.states.n_assignments
    col = model.states.column(INTENTION)
    values = model.states.factor(INTENTION).values
    p = np.zeros(len(model.states))
    # keep the other factors' initial distribution, rescale the intention part
    base = b0.p[:n].copy()
    marg = np.bincount(col, weights=base, minlength=len(values))
    for j, v in enumerate(values):
        mask = col == j
        if marg[j] > 0:
            p[:n][mask] = base[mask] / marg[j] * intention.get(v, 0.0)
        elif intention.get(v, 0.0) > 0:
            # the other factors' distribution for this value is unknown: spread evenly
            p[:n][mask] = intention[v] / mask.sum()
    return Belief(model.states, p / p.sum())


def _run_episode(
    model: POMDP,
    policy: Any,
    prior: Belief,
    true_state: int,
    rng: np.random.Generator,
    max_steps: int,
) -> tuple[str, float]:
    """Run the POMDP controller against the simulated person; (report, cost)."""
    from planners.controller import Controller

    ctrl = Controller(model, policy)
    ctrl.reset(prior)
    s, cost = true_state, 0.0
    for _ in range(max_steps):
        a = ctrl.act()
        label = model.actions.label(a)
        if model.actions.label(a).startswith("report("):
            return label[len("report(") : -1], cost
        cost -= float(model.R[a, s])
        row = model.T[a][[s], :]
        row = np.asarray(row.toarray() if hasattr(row, "toarray") else row).ravel()
        s = int(rng.choice(len(row), p=row))
        zrow = model.Z[a][[s], :]
        zrow = np.asarray(zrow.toarray() if hasattr(zrow, "toarray") else zrow).ravel()
        o = int(rng.choice(len(zrow), p=zrow))
        ctrl.observe(o)
    return "", cost  # never reported: counts as wrong


def cost_bounds(model: POMDP, max_steps: int) -> tuple[float, float]:
    """The range one episode's interaction cost can take (:func:`_run_episode`).

    An episode pays ``-R[a, s]`` for each of at most ``max_steps`` actions
    before its report, so its cost lies between ``max_steps`` times the most
    negative and the most positive such cost (0 where there is none): with
    the shipped model, whose actions all cost, ``[0, max_steps * max cost]``.
    The cost intervals are clipped to it (a few trials near 0 reached below
    0).
    """
    r = np.asarray(model.R, dtype=np.float64)
    acts = [a for a, label in enumerate(model.actions.labels) if not label.startswith("report(")]
    if not acts:
        return 0.0, 0.0
    costs = -r[acts]
    return max_steps * min(0.0, float(costs.min())), max_steps * max(0.0, float(costs.max()))


def _score(strategy: str, truths: Sequence[str], reports: Sequence[str], costs: Sequence[float]) -> StrategyScore:
    from planners.simulate import confidence_interval

    t = np.array([x == POSITIVE for x in truths])
    r = np.array([x == POSITIVE for x in reports])
    correct = np.array([a == b for a, b in zip(truths, reports, strict=True)])
    tp = int((t & r).sum())
    precision = tp / int(r.sum()) if r.any() else 0.0
    recall = tp / int(t.sum()) if t.any() else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    mean, half = confidence_interval(costs)
    return StrategyScore(
        strategy=strategy,
        trials=len(truths),
        cost_mean=mean,
        cost_ci=0.0 if np.isnan(half) else half,
        accuracy=float(correct.mean()),
        precision=precision,
        recall=recall,
        f1=f1,
    )


def run_corpp(
    kb: str | Path,
    *,
    trials: int,
    seed: int,
    solver_timeout: float = 30.0,
    gap: float = 1e-3,
    max_steps: int = 50,
    progress: Callable[[int], None] | None = None,
) -> CorppResult:
    """Compare the six strategies on ``trials`` simulated people (seeded).

    One POMDP is compiled from ``kb``; a policy is solved once for each
    distinct prior the strategies meet (a handful: one per context), so the
    number of solver calls does not grow with ``trials``.  Each policy is
    solved to ``gap`` at its prior; when one stops at ``solver_timeout``
    instead, ``all_converged`` is False and the numbers may depend on timing.
    """
    from engine.compile import compile_kb
    from engine.errors import KBContractError
    from engine.knowledge import load_kb
    from engine.plog import load_plog
    from planners.solvers import solve

    from domains.intention.knowledge import classifier_source

    knowledge = load_kb(kb)
    program = load_plog(knowledge.plog_files)
    compiled = program.compile()
    for attr in (*CONTEXT, CLASSIFIER, INTENTION):
        if attr not in compiled.attributes:
            raise KBContractError(
                f"the P-log program of `{kb}` has no attribute `{attr}`",
                hint="the CORPP experiment needs time, location, classifier and intention",
            )
    model = compile_kb(knowledge)
    if INTENTION not in model.states.factor_names:
        raise KBContractError(f"the POMDP of `{kb}` has no factor `{INTENTION}`")
    intention_values = model.states.factor(INTENTION).values
    rng = np.random.default_rng(seed)
    order = [a for a in compiled.attributes if a != CLASSIFIER] + [CLASSIFIER]

    policies: dict[tuple[float, ...], Any] = {}
    converged: list[bool] = []

    def policy_for(prior: Belief) -> Any:
        key = tuple(np.round(prior.p, 12))
        if key not in policies:
            result = solve(model.replace(initial=prior.p), "sarsop", timeout=solver_timeout, gap=gap, seed=seed,
                           clock=SOLVE_CLOCK)
            policies[key] = result.policy
            converged.append(result.converged)
        return policies[key]

    uniform = {v: 1.0 / len(intention_values) for v in intention_values}
    truths: list[str] = []
    reports: dict[str, list[str]] = {s: [] for s in STRATEGIES}
    costs: dict[str, list[float]] = {s: [] for s in STRATEGIES}
    for i in range(trials):
        person = _sample_person(compiled, order, rng)
        truths.append(person[INTENTION])
        context = {a: person[a] for a in CONTEXT}
        with_classifier = {**context, CLASSIFIER: person[CLASSIFIER]}
        p_r = compiled.marginal(INTENTION, evidence=context)
        p_lr = compiled.marginal(INTENTION, evidence=with_classifier)
        negative = next(v for v in intention_values if v != POSITIVE)
        reports["L"].append(POSITIVE if person[CLASSIFIER] == CLASSIFIER_POSITIVE else negative)
        reports["R"].append(POSITIVE if p_r[POSITIVE] >= 0.5 else negative)
        reports["L+R"].append(POSITIVE if p_lr[POSITIVE] >= 0.5 else negative)
        for s in ("L", "R", "L+R"):
            costs[s].append(0.0)
        start = {f: person[INTENTION] if f == INTENTION else None for f in model.states.factor_names}
        b_true = Belief.initial(model)
        # the true state: the initial belief's other factors, the person's intention
        candidates = [
            j for j in range(model.states.n_assignments)
            if model.states.assignment(j)[INTENTION] == start[INTENTION] and b_true.p[j] > 0
        ] or [
            j for j in range(model.states.n_assignments)
            if model.states.assignment(j)[INTENTION] == start[INTENTION]
        ]
        weights = np.array([b_true.p[j] for j in candidates]) + 1e-300
        true_state = int(candidates[int(rng.choice(len(candidates), p=weights / weights.sum()))])
        for strategy, marg in (("P", uniform), ("R+P", p_r), ("L+R+P", p_lr)):
            prior = _prior(model, marg)
            episode_rng = np.random.default_rng([seed, i])  # same person, same reactions
            report, cost = _run_episode(model, policy_for(prior), prior, true_state, episode_rng, max_steps)
            reports[strategy].append(report)
            costs[strategy].append(cost)
        if progress is not None:
            progress(i + 1)
    scores = tuple(_score(s, truths, reports[s], costs[s]) for s in STRATEGIES)
    from domains.intention.lcorpp import summarize

    # (the intervals' resamples from generators of their own: the trials' draws stay put)
    boot = np.random.default_rng([seed, 0x5EED]).spawn(len(STRATEGIES))
    bounds = cost_bounds(model, max_steps)
    metrics = {s: summarize(truths, reports[s], costs[s], g, cost_bounds=bounds)
               for s, g in zip(STRATEGIES, boot, strict=True)}
    return CorppResult(scores=scores, trials=trials, seed=seed, policies_solved=len(policies), solver_gap=gap,
        all_converged=all(converged), metrics=metrics, classifier=classifier_source(program),
    )
