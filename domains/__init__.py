"""Worlds, data loaders, baselines and experiments built on the planners."""

from pathlib import Path

#: Where the dissertation's data sets are looked for when no ``--data DIR``
#: is given: ``<repo>/../shared/data`` (they are read in place, never copied).
SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"

#: The clock every experiment's offline solves run on.  ``"work"`` counts
#: deterministic work units (:data:`planners.solvers.WORK_RATE` to the
#: second, about a CPU second of the development machine), so a solve cut by
#: its time limit stops at the same point on every run and machine: same
#: seed, same numbers, whatever the load.  ``kbsdm dialog`` solves on it too
#: (same seed, same dialog); ``kbsdm objects query`` keeps the wall clock,
#: since a person waits for one answer.
SOLVE_CLOCK = "work"
