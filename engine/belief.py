"""Beliefs over a model's state space and the Bayes filter that updates them."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from engine.errors import ImpossibleObservation, ModelError
from engine.model import ATOL, POMDP, FloatArray
from engine.spaces import Space

__all__ = ["Belief", "observation_probability", "predict", "update"]


@dataclass(frozen=True)
class Belief:
    """A probability distribution over the elements of a state space.

    ``p[s] = Pr(state = s)``; ``p`` is non-negative and sums to 1 within
    :data:`engine.model.ATOL` (checked on construction).
    """

    space: Space
    p: FloatArray

    def __post_init__(self) -> None:
        p = np.array(self.p, dtype=np.float64).ravel()
        if p.shape != (len(self.space),):
            raise ModelError(f"belief must have shape ({len(self.space)},), actual {p.shape}")
        if not np.all(np.isfinite(p)):  # (NaN passes both tests below)
            bad = int(np.flatnonzero(~np.isfinite(p))[0])
            raise ModelError(
                f"belief has a non-finite probability ({p[bad]}) at state "
                f"`{self.space.labels[bad]}`"
            )
        if np.any(p < -ATOL) or abs(p.sum() - 1.0) > 1e-6:
            raise ModelError(
                f"belief is not a probability distribution (sum = {p.sum():.9g}, "
                f"min = {p.min():.3g})"
            )
        p = np.clip(p, 0.0, None)
        p /= p.sum()
        p.setflags(write=False)
        object.__setattr__(self, "p", p)

    @classmethod
    def initial(cls, model: POMDP) -> Belief:
        """The model's initial belief."""
        return cls(model.states, model.initial)

    @classmethod
    def uniform(cls, space: Space) -> Belief:
        return cls(space, np.full(len(space), 1.0 / len(space)))

    @classmethod
    def from_mapping(cls, space: Space, probs: Mapping[str, float]) -> Belief:
        """From ``{label: probability}``; unlisted elements get probability 0."""
        p = np.zeros(len(space))
        for label, v in probs.items():
            p[space.index(label)] = v
        return cls(space, p)

    def marginal(self, factor: str) -> dict[str, float]:
        """Pr(factor = v) for each value v; special elements are left out.

        The values do not sum to 1 when special elements (``term``) carry mass.
        """
        f = self.space.factor(factor)
        n = self.space.n_assignments
        sums = np.bincount(self.space.column(factor), weights=self.p[:n], minlength=len(f.values))
        return {v: float(x) for v, x in zip(f.values, sums, strict=True)}

    def probability(self, element: Mapping[str, str] | str) -> float:
        return float(self.p[self.space.index(element)])

    def entropy(self, base: float = np.e) -> float:
        """Shannon entropy H(b) = -sum b log b (nats by default)."""
        q = self.p[self.p > 0]
        return float(-(q * np.log(q)).sum() / np.log(base))

    def top(self, k: int = 3) -> list[tuple[str, float]]:
        """The ``k`` most likely elements with their probabilities."""
        order = np.argsort(-self.p, kind="stable")[:k]
        return [(self.space.label(int(i)), float(self.p[i])) for i in order]


def predict(model: POMDP, b: Belief | FloatArray, a: int) -> FloatArray:
    """Pr(sp | b, a) = sum_s T[a][s, sp] b(s)."""
    p = b.p if isinstance(b, Belief) else np.asarray(b)
    return np.asarray(model.T[a].T @ p).ravel()


def observation_probability(model: POMDP, b: Belief | FloatArray, a: int, o: int) -> float:
    """Pr(o | b, a) = sum_sp Z[a][sp, o] Pr(sp | b, a)."""
    pred = predict(model, b, a)
    return float(_z_column(model, a, o) @ pred)


def update(model: POMDP, b: Belief, a: int, o: int) -> Belief:
    """Bayes filter  b'(sp) ∝ Z[a][sp, o] · sum_s T[a][s, sp] b(s).

    Raises
    ------
    ImpossibleObservation
        If Pr(o | b, a) == 0 (the filter never returns a zero vector).
    """
    if not 0 <= a < model.n_actions:
        raise IndexError(f"action {a} out of range")
    if not 0 <= o < model.n_observations:
        raise IndexError(f"observation {o} out of range")
    unnorm = _z_column(model, a, o) * predict(model, b, a)
    total = unnorm.sum()
    if total <= 0.0:
        top = ", ".join(f"{label} ({p:.3g})" for label, p in b.top(3))
        raise ImpossibleObservation(
            f"observation `{model.observations.label(o)}` is impossible after action "
            f"`{model.actions.label(a)}`",
            details=(f"belief: {top}",),
        )
    return Belief(model.states, unnorm / total)


def _z_column(model: POMDP, a: int, o: int) -> FloatArray:
    z = model.Z[a]
    col = z[:, [o]]
    return np.asarray(col.toarray() if hasattr(col, "toarray") else col).ravel()
