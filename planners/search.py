"""SARP's controller: a search POMDP guided by scene-graph reasoning.

Algorithm 4 of the dissertation (chapter 8) keeps two beliefs:

* ``b``, the POMDP belief, updated by the Bayes filter with every action and
  observation (:mod:`engine.belief`);
* ``b'``, the belief the policy acts on: after a *Detected* observation
  ``b'(s) = eta * Pr(Q = loc(s) | V) * beta(s)``, where ``Pr(Q | V)`` is the
  Markov network's posterior over the target's location given the global
  scene graph (:func:`engine.markov.posterior_target_location`) and ``beta``
  the filter of the observations alone; after any other observation
  ``b' = b``.

Actions come from ``pi(b')``.  The algorithm leaves open which belief the
next POMDP update starts from.  By default (``carry_context=True``) it is
the one the robot acted on: ``b_t = tau(b'_{t-1}, a, o)``, so the context of
the latest detection stays in ``b`` (and in ``b' = b``) until the next
detection replaces it.  The scene-graph evidence is still counted once: a
Detected observation biases ``beta``, never ``b``, so a new ``Pr(Q | V)``
replaces the previous one instead of multiplying it (for a target that does
not move, ``b' = eta * Pr_t(Q | V) / Pr_{t-1}(Q | V) * b``).  With
``carry_context=False`` ``b`` is ``beta`` (the filter from the initial belief,
untouched by the context), so the first NotDetected after a detection drops
the context; docs/experiments/search.md measures what that costs.

The model is the search POMDP of ``kb/search/model.lp`` (hidden ``target``
location, observable ``robot`` location, observations ``obs(L, detected)``,
``obs(L, not_detected)``, ``obs(L, not_applicable)`` and ``not_applicable``)::

    from engine.compile import compile_kb
    from planners.solvers import solve
    model = compile_kb("kb/search")
    ctrl = SarpController(model, solve(model, "sarsop", timeout=10, seed=0).policy)
    a = ctrl.act_label()                       # e.g. 'go(hall)'
    ctrl.observe("obs(hall,detected)", p_q)    # p_q = posterior_target_location(...)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping

import numpy as np

from engine.belief import Belief
from engine.errors import EngineError, ModelError, did_you_mean
from engine.model import POMDP, FloatArray
from planners.controller import Controller, Policy

__all__ = ["SarpController", "bias_belief", "detected_observations"]

#: A posterior over the target's location: ``{location: probability}``.
Posterior = Mapping[str, float]


def detected_observations(model: POMDP, outcome: str = "detected") -> frozenset[int]:
    """Indices of the observations whose last argument is ``outcome``.

    In ``kb/search/model.lp`` these are the ``obs(L, detected)`` labels.
    """
    suffix = f",{outcome})"
    return frozenset(
        i for i, label in enumerate(model.observations.labels) if label.endswith(suffix)
    )


def bias_belief(
    model: POMDP, b: Belief | FloatArray, p_q: Posterior, factor: str = "target"
) -> Belief:
    """``b'(s) = eta * p_q[value of factor in s] * b(s)`` (Algorithm 4, Detected).

    Parameters
    ----------
    model
        The search POMDP (its state space names ``factor``).
    b
        The POMDP belief.
    p_q
        ``Pr(Q | V)`` over the values of ``factor`` (e.g. the output of
        :func:`engine.markov.posterior_target_location`); each value must be
        listed.  It need not be normalised: ``eta`` normalises the product.
    factor
        The hidden factor holding the target's location.

    Raises
    ------
    EngineError
        ``p_q`` misses a value of ``factor``, names a value it does not have,
        or has a negative, NaN or infinite entry (each named with its location).
    ModelError
        The product is zero everywhere (``p_q`` rules out every location the
        belief allows).  Special states (``term``) get weight 0: they have no
        target location.
    """
    states = model.states
    values = states.factor(factor).values
    missing = [v for v in values if v not in p_q]
    if missing:
        raise EngineError(
            f"Pr(Q | V) gives no probability for location `{missing[0]}`",
            hint=f"pass a value for each of: {', '.join(values)}",
        )
    unknown = [str(k) for k in p_q if k not in values]
    if unknown:
        raise EngineError(
            f"Pr(Q | V) gives a probability for `{unknown[0]}`, which is not a "
            f"location of `{factor}`",
            hint=did_you_mean(unknown[0], values)
            or f"the locations are: {', '.join(values)}",
        )
    w_value = np.array([float(p_q[v]) for v in values])
    for v, w in zip(values, w_value, strict=True):
        if not math.isfinite(w):
            raise EngineError(f"Pr(Q | V) is {w} at location `{v}`; expects a finite weight")
        if w < 0:
            raise EngineError(f"Pr(Q | V) is {w} at location `{v}`; expects a weight >= 0")
    p = b.p if isinstance(b, Belief) else np.asarray(b, dtype=np.float64)
    weights = np.zeros(len(states))
    weights[: states.n_assignments] = w_value[states.column(factor)]
    unnorm = weights * p
    total = unnorm.sum()
    if total <= 0.0:
        raise ModelError(
            "Pr(Q | V) gives zero weight to every state the belief allows",
            hint="floor the potentials (kb/search/network.lp, potential_floor)",
        )
    return Belief(states, unnorm / total)


class SarpController:
    """Algorithm 4: act on ``pi(b')``, filter ``b``, bias ``b'`` on Detected.

    ``b'`` equals ``b`` after every observation that is not a Detected one.

    Parameters
    ----------
    model
        The search POMDP (``kb/search/model.lp``).
    policy
        Any ``action(belief) -> int`` policy of the model (e.g. SARSOP's).
    posterior
        Optional hook called after a Detected observation with no explicit
        ``p_q``; returns ``Pr(Q | V)`` for the current global scene graph.
        With neither, ``b' = b`` (the plain POMDP agent).
    factor
        The hidden factor holding the target's location.
    detected
        Indices of the Detected observations; by default those labelled
        ``obs(L, detected)`` (:func:`detected_observations`).
    carry_context
        True (default): the POMDP update starts from ``b'``, so the latest
        detection's context is kept until the next detection replaces it.
        False: ``b`` is the filter of the observations alone, and the context
        is dropped at the next observation that is not a Detected one.
    """

    def __init__(
        self,
        model: POMDP,
        policy: Policy,
        *,
        posterior: Callable[[], Posterior] | None = None,
        factor: str = "target",
        detected: Iterable[int] | None = None,
        carry_context: bool = True,
    ) -> None:
        model.states.factor(factor)  # raises UnknownName with a suggestion
        self.model = model
        self.policy = policy
        self.posterior = posterior
        self.factor = factor
        self.detected = (
            detected_observations(model) if detected is None else frozenset(detected)
        )
        self.carry_context = carry_context
        # beta: the filter of the observations alone (what Pr(Q | V) biases)
        self._filter = Controller(model, policy)
        # b with carry_context: the POMDP update of the previous b'
        self._carried = Controller(model, policy)
        self._acting = self._filter.belief
        self._last_action: int | None = None

    # -- beliefs ------------------------------------------------------------------
    @property
    def belief(self) -> Belief:
        """``b``: the POMDP belief (the Bayes filter's update of ``b'``, or
        of ``b`` itself with ``carry_context=False``)."""
        return self._carried.belief if self.carry_context else self._filter.belief

    @property
    def observation_belief(self) -> Belief:
        """``beta``: the Bayes filter of the observations alone from the prior;
        a Detected observation biases this one (so context is never counted
        twice)."""
        return self._filter.belief

    @property
    def acting_belief(self) -> Belief:
        """``b'``: the belief the policy acts on."""
        return self._acting

    @property
    def done(self) -> bool:
        """True when ``b`` lies entirely on terminal states."""
        return self._carried.done if self.carry_context else self._filter.done

    # -- the loop -------------------------------------------------------------------
    def reset(
        self,
        prior: Belief | FloatArray | Mapping[str, float] | None = None,
        *,
        seed: int | np.random.Generator | None = None,
    ) -> None:
        """Start an episode: ``b = b' = prior`` (None: the model's initial belief)."""
        self._filter.reset(prior, seed=seed)
        self._carried.reset(prior, seed=seed)
        self._acting = self._filter.belief
        self._last_action = None

    def act(self) -> int:
        """``pi(b')``, remembered as the action the next observation follows."""
        a = int(self.policy.action(self._acting))
        if not 0 <= a < self.model.n_actions:
            raise EngineError(
                f"policy returned action {a}; the model has "
                f"{self.model.n_actions} actions"
            )
        self._last_action = a
        return a

    def act_label(self) -> str:
        """:meth:`act`, as the action's label."""
        return self.model.actions.label(self.act())

    def observe(
        self,
        o: int | str,
        p_q: Posterior | None = None,
        *,
        action: int | str | None = None,
    ) -> Belief:
        """Update ``b`` with ``o``; set ``b'`` (``eta * p_q * beta`` on Detected).

        Parameters
        ----------
        o
            The observation (index or label).
        p_q
            ``Pr(Q | V)`` after this step's detection; if None and ``o`` is a
            Detected observation, the ``posterior`` hook is asked (if any).
            Ignored when ``o`` is not a Detected observation.
        action
            The action ``o`` followed; by default the last :meth:`act`.

        Returns
        -------
        Belief
            ``b'``, the belief the next action is chosen from.

        Raises
        ------
        EngineError
            No action to condition on (as :meth:`Controller.observe
            <planners.controller.Controller.observe>`).
        ImpossibleObservation
            ``o`` has probability 0 after the action under ``b`` (or ``beta``).
        """
        a = self._last_action if action is None else action
        beta = self._filter.observe(o, action=a)
        b = beta
        if self.carry_context:
            self._carried.reset(self._acting)
            b = self._carried.observe(o, action=a)
        self._last_action = None
        oi = self.model.observations.index(o) if isinstance(o, str) else int(o)
        if oi in self.detected:
            if p_q is None and self.posterior is not None:
                p_q = self.posterior()
            if p_q is not None:
                self._acting = bias_belief(self.model, beta, p_q, self.factor)
                return self._acting
        self._acting = b
        return b
