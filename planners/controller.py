"""The online controller every knowledge-guided planner builds on.

A :class:`Controller` owns the current belief over a model's states and
turns a :class:`~planners.policy.AlphaVectorPolicy` (or any object with an
``action(belief) -> int`` method) into the act / observe loop a robot runs::

    ctrl = Controller(model, policy)
    ctrl.reset(prior)            # CORPP hook: the reasoner's prior belief
    a = ctrl.act()               # action index (ctrl.act_label() for its name)
    ctrl.observe("hear_left")    # Bayes update with the observation (label or index)

The prior comes from outside (:meth:`Controller.reset`): that is where CORPP
puts the marginal the P-log reasoner computes, so the planner itself never
needs to know where its prior came from.  Integers are indices and strings
are labels; the model's spaces convert between them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np
import scipy.sparse as sp

from engine.belief import Belief, update
from engine.errors import EngineError
from engine.model import POMDP, FloatArray
from planners.policy import AlphaVectorPolicy, as_belief, as_index

__all__ = ["Agent", "Controller", "Policy", "as_belief"]


class Policy(Protocol):
    """Anything that maps a belief to an action index."""

    def action(self, b: Belief) -> int: ...


class Agent(Protocol):
    """The act / observe interface :func:`planners.simulate.simulate` drives.

    :class:`Controller` and :class:`planners.solvers.pomcp.POMCP` implement it.
    ``reset`` starts an episode (``seed`` reseeds a stochastic agent so that an
    episode is reproducible); ``act`` returns an action index; ``observe``
    takes the observation that followed the last action.
    """

    def reset(
        self, prior: Belief | FloatArray | Mapping[str, float] | None = None, *,
        seed: int | np.random.Generator | None = None,
    ) -> None: ...

    def act(self) -> int: ...

    def observe(self, o: int | str) -> None: ...


class Controller:
    """Holds the current belief; acts with a policy and filters observations.

    Parameters
    ----------
    model
        The POMDP the controller acts in.
    policy
        An :class:`~planners.policy.AlphaVectorPolicy` (checked against the
        model's digest) or any object with ``action(belief) -> int``.
    belief
        The starting belief (see :func:`as_belief`); the model's initial
        belief by default.

    Examples
    --------
    >>> from engine.model import explicit_pomdp
    >>> from planners.policy import AlphaVectorPolicy
    >>> m = explicit_pomdp(states=["l", "r"], actions=["listen", "open_l", "open_r"],
    ...     observations=["hl", "hr"],
    ...     transition=lambda s, a, sp: float(s == sp) if a == "listen" else 0.5,
    ...     observation=lambda a, sp, o: (0.85 if o == "h" + sp else 0.15)
    ...         if a == "listen" else 0.5,
    ...     reward=lambda s, a: -1.0 if a == "listen" else (-100.0 if a == "open_" + s else 10.0),
    ...     discount=0.95)
    >>> listen = AlphaVectorPolicy.for_model(m, [[0.0, 0.0]], [0])
    >>> c = Controller(m, listen)
    >>> c.act_label()
    'listen'
    >>> round(c.observe("hl").probability("l"), 4)
    0.85
    """

    def __init__(
        self,
        model: POMDP,
        policy: Policy,
        belief: Belief | FloatArray | Mapping[str, float] | None = None,
    ) -> None:
        check = getattr(policy, "check_model", None)
        if callable(check):
            check(model)
        self.model = model
        self.policy = policy
        self._set(as_belief(model, belief))
        self._last_action: int | None = None
        # Per action T[a]^T and the observation columns, for a fast filter.
        self._Tt = [t.T.tocsr() if sp.issparse(t) else np.ascontiguousarray(t.T) for t in model.T]
        self._Zc = [
            np.asarray(z.toarray()).T.copy() if sp.issparse(z) else np.ascontiguousarray(z.T)
            for z in model.Z
        ]

    def _set(self, b: Belief) -> None:
        self._p = np.array(b.p)
        self._belief: Belief | None = b

    # -- state ----------------------------------------------------------------
    @property
    def belief(self) -> Belief:
        """The current belief."""
        if self._belief is None:
            self._belief = Belief(self.model.states, self._p)
        return self._belief

    @property
    def probabilities(self) -> FloatArray:
        """The current belief as a read-only array (no Belief object built)."""
        view = self._p.view()
        view.setflags(write=False)
        return view

    @property
    def last_action(self) -> int | None:
        """The action :meth:`act` returned last (None before the first)."""
        return self._last_action

    @property
    def done(self) -> bool:
        """True when the belief lies entirely on terminal states."""
        return bool(self._p[~self.model.terminal].sum() <= 1e-12)

    # -- the loop ---------------------------------------------------------------
    def reset(
        self,
        prior: Belief | FloatArray | Mapping[str, float] | None = None,
        *,
        seed: int | np.random.Generator | None = None,
    ) -> None:
        """Start an episode from ``prior`` (the CORPP hook); None: the model's.

        ``prior`` is read by :func:`as_belief`: a Belief, one probability per
        state (``[1, 0]`` included) or ``{state label: p}``.  A state label
        alone is refused (it is not a belief); its point belief is
        ``{label: 1.0}``.  ``seed`` is accepted for the :class:`Agent` interface; the controller
        itself is deterministic.
        """
        self._set(as_belief(self.model, prior))
        self._last_action = None

    def act(self) -> int:
        """The policy's action at the current belief (remembered for observe).

        The policy is given a :class:`Belief` (the :class:`Policy` protocol);
        an :class:`AlphaVectorPolicy`, which reads arrays too, gets the
        probabilities themselves, so that :meth:`update` never builds one.
        """
        if self._belief is None and isinstance(self.policy, AlphaVectorPolicy):
            a = int(self.policy.action(self._p))
        else:
            # (a policy of one's own got the bare array after update(): QA 4)
            a = int(self.policy.action(self.belief))
        if not 0 <= a < self.model.n_actions:
            raise EngineError(
                f"policy returned action {a}; the model has {self.model.n_actions} actions"
            )
        self._last_action = a
        return a

    def act_label(self) -> str:
        """:meth:`act`, as the action's label."""
        return self.model.actions.label(self.act())

    def observe(self, o: int | str, *, action: int | str | None = None) -> Belief:
        """Bayes-update the belief with observation ``o`` after ``action``.

        Parameters
        ----------
        o
            Observation index or label.
        action
            The action taken; by default the one :meth:`act` returned last
            (give it when the robot acted on its own).

        Returns
        -------
        Belief
            The new belief.

        Raises
        ------
        EngineError
            No action to condition on.
        ImpossibleObservation
            ``o`` has probability 0 after the action under the belief.
        UnknownName
            An unknown observation or action label.
        """
        self.update(o, action=action)
        return self.belief

    def update(self, o: int | str, *, action: int | str | None = None) -> None:
        """:meth:`observe` without building the new :class:`Belief` (faster).

        b'(sp) ∝ Z[a][sp, o] · sum_s T[a][s, sp] b(s), as
        :func:`engine.belief.update` computes it.
        """
        a = self._last_action if action is None else self._index(action, "action")
        if a is None:
            raise EngineError(
                "observe() needs the action it follows",
                hint="call act() first, or pass action=...",
            )
        oi = self._index(o, "observation")
        unnorm = self._Zc[a][oi] * np.asarray(self._Tt[a] @ self._p).ravel()
        total = float(unnorm.sum())
        if not total > 0.0:
            update(self.model, self.belief, a, oi)  # raises ImpossibleObservation
            raise AssertionError("unreachable: zero-probability observation")  # pragma: no cover
        self._p = unnorm / total
        self._belief = None
        self._last_action = None

    def _index(self, x: int | str, kind: str) -> int:
        space = self.model.actions if kind == "action" else self.model.observations
        return as_index(space, x, kind)
