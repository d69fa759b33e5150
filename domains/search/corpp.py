"""CORPP for target search: a prior over the target's location from P-log rules only.

The rules live in ``kb/search/corpp/commonsense.plog``: for each target type
``T`` an attribute ``near_T`` whose values are partner types (furniture or
appliances) and ``elsewhere``, e.g. ``pr(near_book = bed) = 8/10``.  CORPP's
prior (:func:`corpp_prior`) puts ``Pr(near_T = F)`` on the location where the
partner ``F`` stands -- the robot's semantic map of furniture, taken from the
simulated world -- and spreads ``elsewhere`` and the mass of partners absent
from the scene uniformly over all locations.  No scene-graph reasoning: the
prior is fixed before the search starts and the POMDP's Bayes filter does the
rest.

The same rules steer the simulated worlds (``RelationModel.commonsense`` in
:mod:`domains.search.potentials`), which is CORPP's premise that its rules are
true of the environment; they are hand-written assumptions, not data.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cache
from pathlib import Path

from domains.search import KB_DIR
from engine.errors import KnowledgeError, SourceSpan

__all__ = ["COMMONSENSE", "commonsense_rules", "corpp_prior"]

#: The shipped rule file.
COMMONSENSE: Path = KB_DIR / "corpp" / "commonsense.plog"

PREFIX = "near_"
ELSEWHERE = "elsewhere"


@cache
def _rules(path: str) -> dict[str, dict[str, float]]:
    from engine.plog import load_plog

    compiled = load_plog([path]).compile()
    out: dict[str, dict[str, float]] = {}
    for attr in compiled.attributes:
        if not attr.startswith(PREFIX):
            continue
        marginal = compiled.marginal(attr)
        out[attr[len(PREFIX) :]] = {
            f: float(p) for f, p in marginal.items() if f != ELSEWHERE and p > 0.0
        }
    if not out:
        raise KnowledgeError(
            f"no `{PREFIX}<target>` attribute in the CORPP rules",
            span=SourceSpan(path, 1),
            hint="declare e.g. `near_book : partners.` with "
            "`pr(near_book = bed) = 8/10.`",
        )
    return out


def commonsense_rules(path: str | Path | None = None) -> dict[str, dict[str, float]]:
    """``{target: {partner: Pr(near_target = partner)}}`` from the P-log rules.

    The probabilities are the P-log program's marginals (ProbLog), so rules
    written with conditions or indifference are read as the reasoner reads
    them.  ``elsewhere`` and zero entries are left out.
    """
    return {t: dict(r) for t, r in _rules(str(path or COMMONSENSE)).items()}


def corpp_prior(
    target: str,
    locations: Sequence[str],
    partner_location: Mapping[str, str],
    rules: Mapping[str, Mapping[str, float]],
) -> dict[str, float]:
    """CORPP's prior ``{location: Pr(target there)}``.

    Parameters
    ----------
    target
        The target type; without a rule the prior is uniform.
    locations
        The locations, in the POMDP's order.
    partner_location
        Where each partner type stands (the semantic map); a partner missing
        from it passes its mass to the uniform part.
    rules
        :func:`commonsense_rules`.

    Examples
    --------
    >>> p = corpp_prior("book", ["a", "b"], {"bed": "a"}, {"book": {"bed": 0.8}})
    >>> round(p["a"], 6), round(p["b"], 6)      # 0.8 + 0.2/2, 0.2/2
    (0.9, 0.1)
    """
    locs = list(locations)
    out = dict.fromkeys(locs, 0.0)
    rest = 1.0
    for partner, p in sorted(rules.get(target, {}).items()):
        where = partner_location.get(partner)
        if where in out:
            out[where] += p
            rest -= p
    for loc in locs:
        out[loc] += rest / len(locs)
    return out
