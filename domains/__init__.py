"""Worlds, data loaders, baselines and experiments built on the planners."""

#: The clock every experiment's offline solves run on.  ``"work"`` counts
#: deterministic work units (:data:`planners.solvers.WORK_RATE` to the
#: second, about a CPU second of the development machine), so a solve cut by
#: its time limit stops at the same point on every run and machine: same
#: seed, same numbers, whatever the load.  Interactive commands (``kbsdm
#: dialog``, ``kbsdm objects query``) keep the wall clock, since a person waits.
SOLVE_CLOCK = "work"
