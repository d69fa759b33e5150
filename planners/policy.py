"""Alpha-vector policies: the action and value at a belief.

A policy is a set of alpha vectors, each tagged with the action that starts
its conditional plan.  The value at belief ``b`` is ``max_k alphas[k] @ b``,
a lower bound on the optimal value when the vectors come from point-based
backups.  A policy remembers the digest of the model it was computed for so
that it is never applied to a different one (:meth:`check_model`), and the
solver that made it (:attr:`AlphaVectorPolicy.solver`), which says whether
that value is a certified lower bound of the policy's own return
(:attr:`AlphaVectorPolicy.certified`): SARSOP's, PBVI's and Perseus's vectors
are, QMDP's and FIB's Q-vectors are not (they lie above the optimum, e.g.
189 for a Tiger policy whose return is about 18).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from engine.belief import Belief
from engine.errors import SolverError
from engine.model import POMDP, FloatArray, IntArray

__all__ = ["CERTIFIED_SOLVERS", "AlphaVectorPolicy"]

#: Solvers whose vectors are conditional plans of the policy itself, so that
#: ``max_k alphas[k] @ b`` is a certified lower bound of the return the
#: greedy policy earns from ``b``.  (QMDP and FIB give Q-vectors, which are
#: upper-bound-like values, not the policy's value.)
CERTIFIED_SOLVERS = frozenset({"sarsop", "pbvi", "perseus"})


@dataclass(frozen=True)
class AlphaVectorPolicy:
    """A set of alpha vectors over the states of one model.

    Parameters
    ----------
    alphas
        Shape (K, S); row k is the value of plan k in each state.
    actions
        Shape (K,); the first action of plan k.
    action_labels
        Labels of the model's actions, for messages and files.
    model_digest
        :meth:`engine.model.POMDP.digest` of the model the policy solves.
    solver
        The solver that made the vectors (``"sarsop"``, ``"qmdp"``, ...), or
        ``""`` when not known (a policy file written before kbsdm recorded it).
    """

    alphas: FloatArray
    actions: IntArray
    action_labels: tuple[str, ...]
    model_digest: str
    solver: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        alphas = np.atleast_2d(np.asarray(self.alphas, dtype=np.float64))
        actions = np.asarray(self.actions, dtype=np.int64).ravel()
        if alphas.shape[0] != actions.shape[0]:
            raise SolverError(
                f"policy has {alphas.shape[0]} alpha vectors but {actions.shape[0]} actions"
            )
        if alphas.shape[0] == 0:
            raise SolverError("policy has no alpha vectors")
        if actions.min() < 0 or actions.max() >= len(self.action_labels):
            raise SolverError("policy names an action the model does not have")
        if not np.all(np.isfinite(alphas)):
            k = int(np.nonzero(~np.isfinite(alphas).all(axis=1))[0][0])
            raise SolverError(f"alpha vector {k} of the policy has a non-finite entry (nan or inf)")
        alphas.setflags(write=False)
        actions.setflags(write=False)
        object.__setattr__(self, "alphas", alphas)
        object.__setattr__(self, "actions", actions)
        object.__setattr__(self, "action_labels", tuple(self.action_labels))

    @classmethod
    def for_model(cls, model: POMDP, alphas: FloatArray, actions: IntArray) -> AlphaVectorPolicy:
        """A policy for ``model`` (takes its action labels and digest)."""
        return cls(alphas, actions, model.actions.labels, model.digest())

    @property
    def certified(self) -> bool:
        """Whether :meth:`value` is a certified lower bound of this policy's return
        (its vectors come from one of :data:`CERTIFIED_SOLVERS`)."""
        return self.solver in CERTIFIED_SOLVERS

    def with_solver(self, solver: str) -> AlphaVectorPolicy:
        """The same vectors, recorded as made by ``solver``."""
        if solver == self.solver:
            return self
        out = AlphaVectorPolicy.__new__(AlphaVectorPolicy)
        for name in ("alphas", "actions", "action_labels", "model_digest"):
            object.__setattr__(out, name, getattr(self, name))
        object.__setattr__(out, "solver", str(solver))
        return out

    @property
    def n_states(self) -> int:
        return int(self.alphas.shape[1])

    def __len__(self) -> int:
        return int(self.alphas.shape[0])

    def check_model(self, model: POMDP) -> None:
        """Raise :class:`SolverError` unless the policy was computed for ``model``."""
        if self.n_states != model.n_states or self.model_digest != model.digest():
            raise SolverError(
                f"policy was computed for a different model (digest "
                f"{self.model_digest[:12]}, this model {model.digest()[:12]})",
                hint="solve this model again, or load the model the policy was made for",
            )

    def _p(self, b: Belief | FloatArray) -> FloatArray:
        p = b.p if isinstance(b, Belief) else np.asarray(b, dtype=np.float64)
        if p.shape != (self.n_states,):
            raise SolverError(f"belief has shape {p.shape}, policy expects ({self.n_states},)")
        return p

    def best(self, b: Belief | FloatArray) -> int:
        """Index of the alpha vector that is maximal at ``b``."""
        return int(np.argmax(self.alphas @ self._p(b)))

    def action(self, b: Belief | FloatArray) -> int:
        """The action index the policy takes at ``b``."""
        return int(self.actions[self.best(b)])

    def value(self, b: Belief | FloatArray) -> float:
        """max_k alphas[k] @ b."""
        return float(np.max(self.alphas @ self._p(b)))

    def action_values(self, b: Belief | FloatArray) -> FloatArray:
        """Per action, the best value of a plan starting with it (-inf if none)."""
        vals = self.alphas @ self._p(b)
        out = np.full(len(self.action_labels), -np.inf)
        np.maximum.at(out, self.actions, vals)
        return out
