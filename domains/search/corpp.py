"""CORPP for target search: a prior over the target's location from P-log rules only.

The rules live in ``kb/search/corpp/commonsense.plog``: for each target type
``T`` an attribute ``near_T`` whose values are partner types (furniture or
appliances) and ``elsewhere``, e.g. ``pr(near_book = bed) = 8/10``, and one
attribute ``map_entry`` (``current`` / ``moved``): CORPP's belief that a
piece of furniture still stands where its semantic map says.

CORPP's prior (:func:`corpp_prior`) applies the rules to the map's labels
(``World.map_labels``, drawn before the world and possibly outdated; see
:mod:`domains.search.world`): ``Pr(near_T = F)`` goes to the location the map
labels with ``F`` with probability ``Pr(map_entry = current)`` and is spread
over the other locations otherwise; ``elsewhere`` and the mass of partners
the map does not show are spread uniformly.  CORPP never sees the true
furniture placement, and no scene-graph reasoning: the prior is fixed before
the search starts and the POMDP's Bayes filter does the rest.

The rules are hand-written general knowledge; the simulated worlds do not
follow them (the relation generator of :mod:`domains.search.potentials`
knows nothing of them).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cache
from pathlib import Path
from typing import Any

from domains.search import KB_DIR
from engine.errors import KnowledgeError, SourceSpan

__all__ = ["COMMONSENSE", "commonsense_rules", "corpp_prior", "map_trust"]

#: The shipped rule file.
COMMONSENSE: Path = KB_DIR / "corpp" / "commonsense.plog"

PREFIX = "near_"
ELSEWHERE = "elsewhere"
MAP_ENTRY = "map_entry"


@cache
def _compiled(path: str) -> Any:
    from engine.plog import load_plog

    return load_plog([path]).compile()


@cache
def _rules(path: str) -> dict[str, dict[str, float]]:
    compiled = _compiled(path)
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


def map_trust(path: str | Path | None = None) -> float:
    """``Pr(map_entry = current)``: CORPP's belief that a map label is right."""
    path = str(path or COMMONSENSE)
    compiled = _compiled(path)
    if MAP_ENTRY not in compiled.attributes:
        raise KnowledgeError(
            f"no `{MAP_ENTRY}` attribute in the CORPP rules",
            span=SourceSpan(path, 1),
            hint="declare `map_entry : entry_states.` with "
            "`pr(map_entry = current) = 9/10.`",
        )
    return float(compiled.marginal(MAP_ENTRY).get("current", 0.0))


def corpp_prior(
    target: str,
    locations: Sequence[str],
    partner_location: Mapping[str, str],
    rules: Mapping[str, Mapping[str, float]],
    trust: float = 1.0,
) -> dict[str, float]:
    """CORPP's prior ``{location: Pr(target there)}``.

    Parameters
    ----------
    target
        The target type; without a rule the prior is uniform.
    locations
        The locations, in the POMDP's order.
    partner_location
        Where the semantic map says each partner type stands
        (``World.map_labels``); a partner missing from it passes its mass to
        the uniform part.
    rules
        :func:`commonsense_rules`.
    trust
        :func:`map_trust`: the share of a partner's mass on its labelled
        location; the rest goes evenly to the other locations.

    Examples
    --------
    >>> p = corpp_prior("book", ["a", "b"], {"bed": "a"}, {"book": {"bed": 0.8}})
    >>> round(p["a"], 6), round(p["b"], 6)      # 0.8 + 0.2/2, 0.2/2
    (0.9, 0.1)
    >>> p = corpp_prior("book", ["a", "b"], {"bed": "a"}, {"book": {"bed": 0.8}}, 0.9)
    >>> round(p["a"], 6), round(p["b"], 6)      # 0.8*0.9 + 0.1, 0.8*0.1 + 0.1
    (0.82, 0.18)
    """
    locs = list(locations)
    out = dict.fromkeys(locs, 0.0)
    rest = 1.0
    for partner, p in sorted(rules.get(target, {}).items()):
        where = partner_location.get(partner)
        if where in out:
            others = [x for x in locs if x != where]
            share = trust if others else 1.0
            out[where] += p * share
            for x in others:
                out[x] += p * (1.0 - share) / len(others)
            rest -= p
    for loc in locs:
        out[loc] += rest / len(locs)
    return out
