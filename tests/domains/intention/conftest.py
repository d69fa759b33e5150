"""Shared fixtures of the intention tests."""

from __future__ import annotations

import pytest

from domains.intention.lcorpp import Planner
from engine.knowledge import shipped_kb


@pytest.fixture(scope="session")
def intention_planner() -> Planner:
    """The kb/intention POMDP with a policy cache shared by every test that plays trials.

    A loose gap (1e-2) keeps each of the many small test runs' policy solves quick;
    the measured experiments solve to 1e-3.
    """
    return Planner(shipped_kb("intention"), timeout=10.0, gap=1e-2, seed=0)
