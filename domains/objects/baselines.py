"""The baselines of dissertation section 5.4, and one trial of any agent.

All four act in the query's MOMDP (:func:`planners.objects.build`) and follow
the :class:`planners.controller.Agent` protocol (``reset``, ``act``,
``observe``), so the MOMDP controller and they run through the same
:func:`run_trial`:

- ``Random``: uniform over *all* actions, illegal ones and reports included;
  no belief; the first report it draws is its answer.
- ``RandomPlus``: uniform over the behaviours legal in the observed status,
  with Bayes belief updates, until the accumulated cost reaches the KB's
  ``random_plus_budget``; then it reports the most likely value vector.
- ``Predefined``: the KB's fixed sequence (Thomason16: ask, look, press, grasp,
  lift, lower, drop), with Bayes updates, then the most likely vector.  A step
  whose precondition fails (an earlier action failed) is still executed.
- ``PredefinedPlus``: the same sequence, but a failed action is repeated until
  the next one is legal.

The settings (legal behaviours per status, the sequence, the budget) come from
the KB through :func:`planners.objects.settings`; no numbers live here.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from engine.model import POMDP
from planners.controller import Controller
from planners.objects import Settings, report_values

__all__ = [
    "AGENTS",
    "Predefined",
    "PredefinedPlus",
    "Random",
    "RandomPlus",
    "Trial",
    "MAX_STEPS",
    "make_agent",
    "run_trial",
    "trial_bounds",
]

#: The most actions :func:`run_trial` lets an agent take (a trial without a
#: report by then counts as wrong).
MAX_STEPS = 100

_STATUS = re.compile(r"^o\((\w+),")


class _Hold:
    """A policy stand-in: the baselines choose actions themselves."""

    def action(self, b: Any) -> int:  # pragma: no cover - never asked
        raise NotImplementedError


class _Base:
    """Belief filter, observed status and most-likely report shared by the agents."""

    bayes = True

    def __init__(
        self, model: POMDP, settings: Settings, *, seed: int | Sequence[int] | None = None
    ) -> None:
        self.model = model
        self.settings = settings
        self.labels = model.actions.labels
        self.reports = [i for i, a in enumerate(self.labels) if a.startswith("report(")]
        # match[r, s] = 1 where report r names the hidden values of state s
        match = np.zeros((len(self.reports), len(model.states)))
        for j, r in enumerate(self.reports):
            want = {
                p: ("yes" if v else "no")
                for p, v in (report_values(self.labels[r]) or {}).items()
            }
            for s in range(len(model.states)):
                if model.states.is_special(s):
                    continue
                a = model.states.assignment(s)
                match[j, s] = float(all(a.get(p) == v for p, v in want.items()))
        self._match = match
        self._controller = Controller(model, _Hold())
        self._rng = np.random.default_rng(seed)
        self.reset()

    def reset(
        self, prior: Any = None, *, seed: int | np.random.Generator | None = None
    ) -> None:
        """Start a trial: the model's initial belief, status ``start``."""
        if seed is not None:
            self._rng = (
                seed
                if isinstance(seed, np.random.Generator)
                else np.random.default_rng(seed)
            )
        self._controller.reset(prior)
        self.status = self.model.states.assignment(int(np.argmax(self.model.initial)))[
            "status"
        ]
        self.spent = 0.0
        self.last: int | None = None
        self.step = 0

    def observe(self, o: int | str) -> None:
        """Note the status the observation reveals; Bayes update (not for Random)."""
        label = (
            self.model.observations.labels[o] if isinstance(o, (int, np.integer)) else o
        )
        m = _STATUS.match(label)
        if m:
            self.status = m.group(1)
        if self.bayes and self.last is not None:
            self._controller.update(label, action=self.last)

    def _do(self, a: int) -> int:
        b = self._controller.probabilities if self.bayes else self.model.initial
        self.spent += -float(self.model.R[a] @ b)
        self.last = a
        self.step += 1
        return a

    def _legal(self, name: str) -> bool:
        return name == "ask" or name in self.settings.legal.get(
            self.status, frozenset()
        )

    def most_likely_report(self) -> int:
        """The report whose values have the highest belief."""
        return self.reports[
            int(np.argmax(self._match @ self._controller.probabilities))
        ]


class Random(_Base):
    """Uniform over all actions (illegal ones and reports too); no belief."""

    bayes = False

    def act(self) -> int:
        return self._do(int(self._rng.integers(len(self.labels))))


class RandomPlus(_Base):
    """Random legal behaviours with Bayes updates until the budget is spent, then report."""

    def act(self) -> int:
        if self.spent >= self.settings.budget:
            return self._do(self.most_likely_report())
        legal = [
            i
            for i, a in enumerate(self.labels)
            if not a.startswith("report(") and self._legal(a)
        ]
        return self._do(int(self._rng.choice(legal)))


class Predefined(_Base):
    """The KB's fixed sequence, illegal steps included, then the most likely report."""

    def act(self) -> int:
        seq = self.settings.sequence
        if self.step >= len(seq):
            return self._do(self.most_likely_report())
        return self._do(self.labels.index(seq[self.step]))


class PredefinedPlus(_Base):
    """The fixed sequence, repeating a failed action until the next one is legal."""

    def reset(
        self, prior: Any = None, *, seed: int | np.random.Generator | None = None
    ) -> None:
        super().reset(prior, seed=seed)
        self.position = 0

    def act(self) -> int:
        seq = self.settings.sequence
        if self.position >= len(seq):
            return self._do(self.most_likely_report())
        nxt = seq[self.position]
        if self.position > 0 and not self._legal(nxt):
            return self._do(self.labels.index(seq[self.position - 1]))
        self.position += 1
        return self._do(self.labels.index(nxt))


AGENTS = {
    "random": Random,
    "random_plus": RandomPlus,
    "predefined": Predefined,
    "predefined_plus": PredefinedPlus,
}


def make_agent(
    name: str, model: POMDP, settings: Settings, *, seed: int | Sequence[int] | None = None
) -> _Base:
    """A baseline by its experiment name (``random``, ``random_plus``, ...).

    ``seed``: anything :func:`numpy.random.default_rng` takes (an integer or
    a sequence of them, e.g. ``[trial_seed, 1]``).
    """
    from engine.errors import UnknownName, did_you_mean

    if name not in AGENTS:
        raise UnknownName(f"unknown baseline `{name}`", hint=did_you_mean(name, AGENTS))
    return AGENTS[name](model, settings, seed=seed)


def _nominal_costs(model: POMDP) -> np.ndarray:
    """Each action's own cost: minus its best reward over the non-terminal states.

    A behaviour's reward is its cost wherever it is legal and the KB's
    ``illegal_reward`` elsewhere (the larger penalty), so the maximum over the
    states is the cost itself; reports get 0 (they are no behaviour).
    """
    live = [s for s in range(len(model.states)) if not model.states.is_special(s)]
    out = np.zeros(len(model.actions))
    for a, label in enumerate(model.actions.labels):
        if report_values(label) is None:
            out[a] = -float(np.max(np.asarray(model.R[a])[live]))
    return out


def trial_bounds(model: POMDP, max_steps: int = MAX_STEPS) -> dict[str, tuple[float, float]]:
    """The range each metric of one :func:`run_trial` can take in ``model``.

    A trial takes at most ``max_steps`` actions, the last of which may be a
    report (one at most: it ends the trial).  ``cost`` sums the behaviours'
    own costs (:func:`_nominal_costs`): between ``max_steps`` times the
    smallest and the largest (0 where none is negative, or positive).
    ``reward`` sums the model's rewards ``R[a, s]`` (over every state): at
    least ``max_steps - 1`` behaviours at the worst behaviour reward and one
    action at the worst reward of all, at most the same with the best ones
    (a term that would make a shorter trial fall outside is taken as 0).
    With the shipped costs (every behaviour costs) that is
    ``[(max_steps - 1) * worst behaviour + worst report, report reward]``.
    The experiment clips its Student-t intervals to these ranges
    (``accuracy`` to [0, 1]).
    """
    r = np.asarray(model.R, dtype=np.float64)
    behaviours = [a for a, label in enumerate(model.actions.labels) if report_values(label) is None]
    nominal = _nominal_costs(model)[behaviours] if behaviours else np.zeros(1)
    rb = r[behaviours] if behaviours else np.zeros((1, 1))
    n = max_steps - 1
    return {
        "cost": (max_steps * min(0.0, float(nominal.min())), max_steps * max(0.0, float(nominal.max()))),
        "reward": (n * min(0.0, float(rb.min())) + min(0.0, float(r.min())),
                   n * max(0.0, float(rb.max())) + max(0.0, float(r.max()))),
    }


@dataclass(frozen=True)
class Trial:
    """One trial: the cost of the behaviours, whether the report was right, the reward."""

    cost: float
    correct: bool
    reward: float
    steps: int


def run_trial(
    model: POMDP,
    agent: Any,
    truth: Mapping[str, bool],
    *,
    rng: np.random.Generator,
    max_steps: int = MAX_STEPS,
) -> Trial:
    """Run ``agent`` on an object whose queried predicates are ``truth``.

    ``truth`` gives every hidden predicate of the model (irrelevant ones
    too); a report is right when the values it names are.  The world starts
    in status ``start`` with the true values; transitions and observations are
    sampled from the model (as the original simulator does).
    ``cost`` sums the behaviours' own costs (an action done outside its
    precondition costs what it costs where it is legal, see
    :func:`_nominal_costs`); ``reward`` is the undiscounted total of the
    model's rewards, reports and the KB's penalty for illegal actions
    included.  A trial without a report after
    ``max_steps`` actions counts as wrong.
    """
    state = {"status": "start", **{p: ("yes" if v else "no") for p, v in truth.items()}}
    s = model.states.index(state)
    T, Z = model.dense_T(), model.dense_Z()
    nominal = _nominal_costs(model)
    agent.reset()
    cost = reward = 0.0
    for t in range(max_steps):
        a = int(agent.act())
        r = float(model.R[a, s])
        reward += r
        label = model.actions.labels[a]
        values = report_values(label)
        if values is not None:
            return Trial(
                cost, all(v == truth[p] for p, v in values.items()), reward, t + 1
            )
        cost += nominal[a]
        sp = int(rng.choice(len(model.states), p=T[a][s]))
        o = int(rng.choice(len(model.observations), p=Z[a][sp]))
        agent.observe(o)
        s = sp
    return Trial(cost, False, reward, max_steps)
