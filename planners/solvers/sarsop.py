"""SARSOP: point-based value iteration over the optimally reachable belief space.

After Kurniawati, Hsu & Lee (2008), with the HSVI2 bounds of Smith & Simmons
(2005).  Two bounds on V* are kept:

* lower: a set of alpha vectors, initialised with the blind-policy vectors and
  grown by point-based backups (:mod:`planners.solvers.backup`); certified
  value at ``b0`` is ``max_k alpha_k @ b0``;
* upper: the sawtooth bound over FIB corner values and belief-value points
  (:mod:`planners.solvers.upper`).

Each trial descends from ``b0`` along the action with the largest upper-bound
Q value and the observation with the largest weighted excess uncertainty
``p(o) (U - L - eps / discount^t)``; it stops at a belief whose bounds already
meet the targets ``L_t``/``U_t`` propagated down from the root (SARSOP's
selective deep sampling, without the learned value predictor) or whose gap is
below ``eps / discount^t`` (HSVI), and backs up both bounds on the way back.
Beliefs are stored sparse and shared between paths (a belief graph keyed by
the rounded belief); all work at a belief is restricted to its support, so for
a MOMDP (``model.observable``) a belief is ``b(y | x)`` over the hidden part of
one observable value ``x`` after the first step, and alpha vectors are kept in
per-``x`` sets (see ``SARSOP.momdp``).

Python cannot match the C++ solver's backup rate, so part of the time
(``graph_share``) goes to whole-graph phases that are cheap when vectorised:
value iteration of the upper bound over the cached belief graph, and policy
iteration of the finite-state controller the graph defines, whose evaluation
yields new (valid) alpha vectors for every node at once.

Some models reach only finitely many beliefs (Tiger: 35 once beliefs within
1e-12 count as one; mini-hall2: 18).  Once a search from the few leaves of
the belief graph finds that expanding them would leave no belief outside it,
the graph is a finite MDP and is solved exactly (:meth:`_Run.close_graph`):
policy iteration over its nodes, the upper bound its value plus the Bellman
residual over ``1 - discount``, the lower bound the exact value of the
greedy controller.  The gap closes to rounding in one phase.

Pruning: actions whose upper Q is below the belief's lower bound are never
sampled (sub-optimal branches), and alpha vectors that are not maximal at any
belief reachable under not-pruned actions are dropped when the set has grown
by ``prune_growth`` since the last pruning, except that the kept set stays
closed under continuations: every vector records, per observation, the vector
whose plan it follows (``kids``), and those are kept too.  Dropping a vector
that a kept one continues with would leave a set whose vectors are still plan
values but whose greedy policy no longer runs those plans, so it could fall
far below the reported bound; with the closure every vector satisfies
``alpha <= R[a] + discount * T[a] @ sum_o Z[a][:, o] * alpha_kid(o)`` pointwise,
hence ``max_k alpha_k @ b <= H(max_k alpha_k)(b)`` at every belief, and the
greedy policy earns at least ``max_k alpha_k @ b``.  Vectors kept only as
continuations are inactive: the policy uses them, backups and pruning do not.

Numerical care: the bounds never cross because each is valid on its own —
every alpha vector is the value of a plan, every upper value a Bellman backup
of valid upper values (or FIB); nothing is extrapolated.
"""

from __future__ import annotations

import gc
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from itertools import repeat

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from engine.model import POMDP, FloatArray, IntArray
from planners.solvers.backup import build_alpha
from planners.solvers.base import (
    CALL,
    IMPROVE_TOL,
    Kernel,
    Progress,
    ProgressClock,
    SolveResult,
    charge_kernel,
    check_model,
    coo_to_csr,
    csr_entries,
    csr_kernel,
    eye_minus,
    matvec,
    one_blas_thread_off_wall_clock,
    sparse_belief,
)
from planners.solvers.blocks import BlockSets
from planners.solvers.bounds import LU_UNITS, blind_values, fib_values
from planners.solvers.upper import Sawtooth

__all__ = ["SARSOP"]

# the ufuncs' reductions themselves (what ndarray.max / .min / .sum call, without the
# method's Python wrapper; on 1-d arrays the same reduction, so the same floats)
_MAX = np.maximum.reduce
_MIN = np.minimum.reduce
_SUM = np.add.reduce
_ANY = np.logical_or.reduce
_ALL = np.logical_and.reduce
#: no columns (read-only: shared by every look-ahead that drops none)
_NONE = np.zeros(0, dtype=np.int64)
_NONE.setflags(write=False)

#: Successor beliefs less likely than this are not added to the belief graph;
#: their share of an upper-bound backup uses the (valid) FIB/corner bound.
MIN_PROB = 1e-10


@dataclass(frozen=True)
class SARSOP:
    """SARSOP solver settings.

    Parameters
    ----------
    timeout
        Time limit in seconds of ``clock`` (None: run until the gap is reached).
    gap
        Target ``upper - lower`` at the initial belief.
    seed
        Unused by the deterministic sampling; accepted for a uniform API.
    progress
        Called with a :class:`Progress` about every 0.5 s and at the end.
    trial_ratio
        A trial aims to shrink the root gap to ``trial_ratio`` of its current
        width (but never below ``gap``); a tuple is cycled through, trial by
        trial (shallow and deep trials alternate).
    max_depth
        Cap on the depth of one trial.
    mixed_trials
        Also run trials that follow the lower bound's greedy actions (the
        beliefs the policy itself meets), as often as they pay (see ``run``).
    cycle_growth
        A trial comes back to a belief it has already passed (the belief
        graph has cycles: resets, questions asked again) only once its gap
        threshold ``eps / discount^t`` has grown by this factor since; it
        never follows a self-loop.
    stall_trials
        After this many trials in a row that add no belief and leave the
        root's upper bound unchanged, the trials follow HSVI's rule for the
        rest of the solve: back into a belief already on their path at once
        (``cycle_growth`` 1).  Without it a model whose best upper-bound
        action leads back to a belief on the path (three-door Tiger: an open
        resets to the initial belief) repeats the same trial forever: the
        blocked action's successor is the only way the root's upper bound
        can fall.  The benchmark and experiment models have at most 4 such
        trials in a row; three-door Tiger has hundreds.
    prune_growth
        Prune alpha vectors when their number has grown by this factor...
    prune_share
        ...and the last pruning took at most this fraction of the time since.
    graph_iters
        Sweeps of each whole-graph phase (upper-bound value iteration and
        controller evaluation over the cached belief graph).
    graph_share
        Fraction of the time given to whole-graph phases.
    polish_share
        Once the gap is closed with ``U - L`` above a tenth of ``gap``, up to
        this fraction of the time spent so far goes to controller phases that
        may still raise the lower bound (see ``_Run.polish``); the moment
        the gap closed is reported first (a progress report, so a trace shows
        both the closing time and the polished bounds).  4x3: 0.1 stops at
        1.889867, 0.2 at 1.889879 (C++ SARSOP 1.88988), work clock.
    share_floor
        With ``adaptive_share``, the least fraction of ``graph_share`` kept.
    adaptive_share
        Lower that fraction (down to ``share_floor`` of it) while the graph
        phases shrink the root gap more slowly per second than the trials
        (in proportion to the two rates).  On TagAvoid and RockSample (7,8)
        the controller phase's cost grows with the graph while the trials
        keep lowering the upper bound.
    refresh_leaves
        Re-read the sawtooth bound at all unexpanded nodes before each
        upper-bound graph phase.
    momdp
        With observable factors (``model.observable``), keep the alpha vectors
        per observable value ``x`` and compare at a belief of block ``x`` only
        that block's vectors (and the untagged ones).  Beliefs are always
        stored over their support, which for a MOMDP is the hidden part ``y``
        of one ``x`` after the first step: ``b(y | x)``.
    adaptive_lower
        Run the controller phase only while it raises the root's lower bound
        at least as fast per second as the trials do (and every third phase).
    clock
        What a second of ``timeout`` and of the phase shares is: ``"wall"``,
        ``"cpu"`` or ``"work"`` (deterministic; see
        :class:`planners.solvers.base.ProgressClock`).
    initial_observed
        MOMDP whose initial belief spans several observable values ``x``:
        the agent sees ``x0`` before its first action, as APPL's SARSOP
        assumes for ``.pomdpx`` models (its belief forest, one root per
        ``x0``).  The bounds are then on ``sum_x b0(x) V*(b0(. | x))``, each
        root ``b0(y | x)`` solved as its own belief, and the policy is to be
        run from the initial belief conditioned on the observed ``x0``
        (``policy.value`` at each conditional).  Off (the default), the
        bounds are on ``V*(b0)``: the first action is chosen before ``x0``
        is seen, which is what kbsdm's controllers do.
    """

    timeout: float | None = None
    gap: float = 1e-3
    seed: int | None = None
    progress: Callable[[Progress], None] | None = field(default=None, compare=False, repr=False)
    trial_ratio: float | tuple[float, ...] = (0.5, 0.2)
    max_depth: int = 2000
    prune_growth: float = 1.5
    prune_share: float = 0.1
    graph_iters: int = 50
    fresh_descent: bool = False
    cycle_growth: float = 2.0
    stall_trials: int = 16
    mixed_trials: bool = True
    graph_rounds: int = 1
    graph_share: float = 0.5
    refresh_leaves: bool = True
    momdp: bool = True
    adaptive_lower: bool = True
    clock: str = "wall"
    initial_observed: bool = False
    adaptive_share: bool = True
    share_floor: float = 0.5
    polish_share: float = 0.2

    @one_blas_thread_off_wall_clock
    def solve(self, model: POMDP) -> SolveResult:
        """Run SARSOP on ``model`` until the gap or the timeout is reached."""
        check_model(model, "sarsop")
        clock = ProgressClock(self.timeout, self.progress, kind=self.clock)
        k = Kernel(model)
        charge_kernel(clock, k)
        # The cyclic garbage collector is paused for the run: a solve makes
        # hundreds of thousands of small arrays, tuples and lists but no
        # reference cycles of its own (reference counting frees them all), and
        # the collector's passes over the young ones, and now and then over
        # the whole process, cost a few per cent of a small model's solve.
        # Nothing the solve computes depends on it; a cycle made meanwhile (a
        # progress callback's, say) is collected after.
        paused = gc.isenabled()
        if paused:
            gc.disable()
        try:
            return _Run(k, self, clock).run()
        finally:
            if paused:
                gc.enable()


#: One block of a look-ahead's columns: (block, states, J part, columns, local positions)
_Part = tuple[int, IntArray, FloatArray, IntArray, "IntArray | None"]


class _Grid:
    """One belief's one-step look-ahead, shared by both bounds.

    ``support``: union of the supports of ``b @ T[a]`` over actions;
    ``J[:, c]``: the unnormalised successor ``b @ M[a][o]`` on it, one column
    per possible pair ``(a, o) = (act[c], obs[c])`` (impossible pairs are left
    out, which matters when observations copy observable factors);
    ``p``: its column sums (observation probabilities); ``kept``: the columns
    whose successor is a node of the graph, ``ids`` those nodes; ``rest[a]``:
    ``sum_o p_o U`` over dropped (tiny-probability) successors.
    """

    __slots__ = ("J", "W", "act", "best", "by_act", "hull", "id_list", "ids", "kact", "kept",
                 "kp", "obs", "p", "parts", "rb", "rest", "saw", "steps", "support", "zo",
                 "cols", "qc", "ql")

    def __init__(self, support: IntArray, J: FloatArray, p: FloatArray, kept: IntArray,
                 ids: IntArray, rest: FloatArray, rb: FloatArray, act: IntArray,
                 obs: IntArray, W: FloatArray | None = None) -> None:
        self.support, self.J, self.p, self.kept, self.ids, self.rest, self.rb = (
            support, J, p, kept, ids, rest, rb)
        self.act, self.obs = act, obs
        #: ``act[kept]`` and ``p[kept]``: the action and probability of each kept successor
        self.kact, self.kp = act[kept], p[kept]
        #: the successors as rows (``W``: ``(J[:, kept] / p[kept]).T`` if already formed)
        self.W = np.ascontiguousarray((J[:, kept] / p[kept]).T if W is None else W)
        #: MOMDP: the columns split by the observable block of their successor
        #: (see :meth:`_Run.split`); None until first needed
        self.parts: list[_Part] | None = None
        #: (corner version, W @ c, FIB bound) of the successors, see Sawtooth.hull
        self.hull: tuple[int, FloatArray, FloatArray] | None = None
        #: flat models: (pruning epoch, vector count, best, colmax) of the last
        #: :meth:`_Run.best_at`, extended by the vectors added since
        self.best: tuple[int, int, IntArray, FloatArray] | None = None
        #: the controller phase's one-step data per action (see :meth:`_Run.step_of`)
        self.steps: dict[int, tuple[IntArray, IntArray, IntArray, FloatArray, int]] | None = None
        #: ``ids.tolist()`` (formed on first use by a trial)
        self.id_list: list[int] | None = None
        #: per action, the index arrays a trial and a backup take of it (see :meth:`of_act`)
        self.by_act: dict[int, tuple[IntArray, IntArray, FloatArray, IntArray, IntArray]
                          ] | None = None
        #: per action, :func:`build_alpha`'s observation factors (see :meth:`zo_of`)
        self.zo: dict[int, tuple[FloatArray, FloatArray]] | None = None
        #: the sawtooth read's arrays of these successors (``prep`` of Sawtooth.values)
        self.saw: dict = {}
        #: ``np.arange`` of the number of columns (formed on first use)
        self.cols: IntArray | None = None
        #: ``rb + discount * rest``, the upper-bound sweep's constant (first use)
        self.qc: FloatArray | None = None
        #: (colmax, ql) of the last :meth:`_Run.evaluate`: its lower-bound Q values,
        #: kept while :meth:`_Run._best_flat` returns the same (read-only) colmax
        self.ql: tuple[FloatArray, FloatArray] | None = None

    def of_act(self, a: int) -> tuple[IntArray, IntArray, FloatArray, IntArray, IntArray]:
        """Action ``a``'s share of the look-ahead, formed once per (grid, action).

        ``(sel, cols, p[cols], acol, obs[acol])``: ``sel`` the kept successors
        of ``a`` (positions in ``kept``), ``cols`` their columns, ``acol``
        every column of ``a``: the same arrays the trial's and the backup's
        expressions formed on each use.
        """
        got = self.by_act.get(a) if self.by_act is not None else None
        if got is None:
            if self.by_act is None:
                self.by_act = {}
            sel = (self.kact == a).nonzero()[0]
            cols = self.kept[sel]
            acol = (self.act == a).nonzero()[0]
            got = self.by_act[a] = (sel, cols, self.p[cols], acol, self.obs[acol])
        return got

    def zo_of(self, a: int, Z: FloatArray, obs: IntArray) -> tuple[FloatArray, FloatArray]:
        """``Z[:, obs]`` and ``max(1 - its row sums, 0)`` (``Z``: ``Z[a]``, ``obs``:
        :meth:`of_act`'s), as :func:`build_alpha` forms them; kept while small."""
        got = self.zo.get(a) if self.zo is not None else None
        if got is None:
            Zo = Z[:, obs]
            got = (Zo, np.maximum(1.0 - Zo.sum(axis=1), 0.0))
            if Zo.size <= 4096:
                if self.zo is None:
                    self.zo = {}
                self.zo[a] = got
        return got


class _Nodes:
    """The belief graph: sparse beliefs, cached upper bounds and look-aheads."""

    def __init__(self) -> None:
        self.idx: list[IntArray] = []
        self.val: list[FloatArray] = []
        self.upper = np.zeros(1024)
        self.slot = np.full(1024, -1, dtype=np.int64)
        # sawtooth version at which each node's upper value was last read in full
        # (see planners.solvers.upper: later reads need only the points changed since)
        self.stamp = np.zeros(1024, dtype=np.int64)
        #: whether each node's look-ahead is cached (``grid[n] is not None``)
        self.has_grid = np.zeros(1024, dtype=bool)
        self.grid: list[_Grid | None] = []
        self.suboptimal: list[np.ndarray | None] = []
        self.index: dict[bytes, int] = {}
        self.cached = 0
        #: cached look-aheads (nodes with ``has_grid``), and those of them that
        #: left a successor out (below MIN_PROB)
        self.n_grid = 0
        self.dropping = 0
        # every node's belief as one CSR matrix, extended as nodes are added
        self._ptr = np.zeros(1, dtype=np.int64)
        self._ind = np.zeros(0, dtype=np.int64)
        self._dat = np.zeros(0)

    def __len__(self) -> int:
        return len(self.idx)

    def get(self, idx: IntArray, val: FloatArray, upper: float) -> int:
        """The node of belief ``b[idx] = val`` (added if new; it keeps these arrays).

        (The look-aheads' successors go through :meth:`get_all`.)
        """
        key = idx.tobytes() + np.round(val, 12).tobytes()
        n = self.index.get(key)
        if n is None:
            return self._add(key, idx, val, upper)
        self.upper[n] = min(self.upper[n], upper)
        return n

    def _add(self, key: bytes, idx: IntArray, val: FloatArray, upper: float) -> int:
        """Add the node of key ``key`` (new), belief ``b[idx] = val`` (arrays it keeps)."""
        n = len(self.idx)
        self.index[key] = n
        self.idx.append(idx)
        self.val.append(val)
        if n == self.upper.shape[0]:
            self._grow(n)
        self.upper[n] = upper
        self.grid.append(None)
        self.suboptimal.append(None)
        return n

    def _grow(self, n: int) -> None:
        """Double the per-node arrays (``n`` nodes held)."""
        self.upper = np.concatenate([self.upper, np.zeros(n)])
        self.slot = np.concatenate([self.slot, np.full(n, -1, dtype=np.int64)])
        self.stamp = np.concatenate([self.stamp, np.zeros(n, dtype=np.int64)])
        self.has_grid = np.concatenate([self.has_grid, np.zeros(n, dtype=bool)])

    def get_all(self, s_all: IntArray, w_all: FloatArray, wr_all: FloatArray,
                ends: list[int], uppers: list[float]) -> IntArray:
        """:meth:`get` of every successor of :func:`successor_entries`, in order.

        Successor ``i`` is entries ``ends[i - 1]:ends[i]`` of the arrays, with
        upper bound ``uppers[i]``.  Its key is sliced from the bytes of the
        whole arrays (the same bytes as its views' ``tobytes``); a new node
        keeps copies of its entries, as ``get(..., views=True)`` does.
        """
        index = self.index
        out = []
        # (successor_keys and _add inline: the same keys, nodes and order)
        sb, wb = s_all.tobytes(), wr_all.tobytes()
        si, wi = s_all.itemsize, wr_all.itemsize
        a0 = 0
        for b0, ui in zip(ends, uppers):
            key = sb[si * a0 : si * b0] + wb[wi * a0 : wi * b0]
            n = index.get(key)
            if n is None:
                n = len(self.idx)
                index[key] = n
                self.idx.append(s_all[a0:b0].copy())
                self.val.append(w_all[a0:b0].copy())
                if n == self.upper.shape[0]:
                    self._grow(n)
                self.upper[n] = ui
                self.grid.append(None)
                self.suboptimal.append(None)
            else:
                upper = self.upper
                upper[n] = min(upper[n], ui)
            out.append(n)
            a0 = b0
        return np.array(out, dtype=np.int64)

    def matrix(self, S: int, which: IntArray) -> sp.csr_array:
        """The beliefs of nodes ``which`` as rows of a CSR matrix (n, S)."""
        done = self._ptr.size - 1
        if done < len(self.idx):
            new = range(done, len(self.idx))
            lens = np.array([self.idx[n].size for n in new], dtype=np.int64)
            self._ptr = np.concatenate([self._ptr, self._ptr[-1] + np.cumsum(lens)])
            self._ind = np.concatenate([self._ind, *(self.idx[n] for n in new)])
            self._dat = np.concatenate([self._dat, *(self.val[n] for n in new)])
        full = sp.csr_array((self._dat, self._ind, self._ptr), shape=(len(self.idx), S))
        return full[np.asarray(which, dtype=np.int64)]


#: :meth:`_Run.close_graph` checks the graph for closure only with at most this many
#: leaves, and its search adds at most this many beliefs (and twice the graph's size)
CLOSE_LEAVES = 8
CLOSE_SEARCH = 4096

#: Look-aheads are cached per node while their total size stays below this
#: many floats (about 400 MB); beyond it they are recomputed on each visit.
CACHE_FLOATS = 50_000_000

#: The controller phase's one-step data (:meth:`_Run.step_of`) is cached while
#: its total size stays below this many array elements (about 80 MB); only
#: speed depends on it.
STEP_FLOATS = 10_000_000


def successor_entries(support: IntArray, W: FloatArray
                      ) -> tuple[IntArray, FloatArray, FloatArray, list[int]]:
    """Successor beliefs ``W`` (rows, over ``support``) as the graph's node keys read them.

    Every successor's support entries at once (row-major: successor i's
    entries are those of its row's mask, in order): their states, values
    and values rounded to 12 decimals (the node key; elementwise, so the
    same keys as one row at a time), and where each row's entries end.
    """
    Wr = W.round(12)  # (what np.round(W, 12) calls)
    r, c = (W > 0).nonzero()
    ends = np.bincount(r, minlength=W.shape[0]).cumsum().tolist()
    return support[c], W[r, c], Wr[r, c], ends


def successor_keys(s_all: IntArray, wr_all: FloatArray, ends: list[int]
                   ) -> Iterator[tuple[int, int, bytes]]:
    """Each successor of :func:`successor_entries`: (its first entry, its end, its node key).

    The key is the bytes of its states then of its rounded values (what
    :meth:`_Nodes.get` forms from them), sliced from the bytes of the whole
    arrays.
    """
    sb, wb = s_all.tobytes(), wr_all.tobytes()
    si, wi = s_all.itemsize, wr_all.itemsize
    a0 = 0
    for b0 in ends:
        yield a0, b0, sb[si * a0 : si * b0] + wb[wi * a0 : wi * b0]
        a0 = b0


class _Eval:
    """Both bounds one step ahead of a node."""

    __slots__ = ("best", "colmax", "grid", "ql", "qu", "u_child")

    def __init__(self, grid: _Grid, qu: FloatArray, ql: FloatArray, u_child: FloatArray,
                 colmax: FloatArray, best: IntArray) -> None:
        self.grid, self.qu, self.ql, self.u_child, self.colmax, self.best = (
            grid, qu, ql, u_child, colmax, best)



#: The most entries of one beliefs-by-vectors product :meth:`_Run.prune` forms
#: at once (2**25 doubles, 256 MiB); a larger one goes in blocks of rows.  (A
#: 2-state model whose gap closes slowly reached 130,233 graph beliefs and
#: 32,534 vectors: one product would take 31.6 GiB.)
PRUNE_BLOCK = 1 << 25


def _best_rows(B: np.ndarray | sp.spmatrix, G: np.ndarray) -> IntArray:
    """Per row of ``B`` (beliefs), the index of the row of ``G`` (vectors) with
    the largest value; the product formed in blocks past :data:`PRUNE_BLOCK`
    entries (below it, as one product: the same numbers as before)."""
    rows = B.shape[0]
    if rows * G.shape[0] <= PRUNE_BLOCK:
        return np.asarray(B @ G.T).argmax(axis=1)
    step = max(1, PRUNE_BLOCK // G.shape[0])
    out = np.empty(rows, dtype=np.int64)
    for start in range(0, rows, step):
        out[start : start + step] = np.asarray(B[start : start + step] @ G.T).argmax(axis=1)
    return out


class _Run:
    def __init__(self, k: Kernel, cfg: SARSOP, clock: ProgressClock) -> None:
        self.k, self.cfg, self.clock = k, cfg, clock
        self.charge = clock.charge
        fib = fib_values(k, meter=clock.charge)
        xi = k.model.observable_index() if (k.model.is_momdp and cfg.momdp) else None
        self.upper = Sawtooth(fib.max(axis=0), fib, meter=clock.charge,
                              block=None if xi is None else np.asarray(xi, dtype=np.int64))
        blind = blind_values(k, meter=clock.charge)
        self.gamma = np.array(blind)
        self.acts = np.arange(k.A, dtype=np.int64)
        self.tags = np.full(k.A, -1, dtype=np.int64)  # observable block a vector was made for
        # kids[j, o]: the vector whose plan vector j follows after observation o; every
        # vector satisfies alpha_j <= R[a_j] + discount * T[a_j] @ sum_o Z[:, o] * alpha_kid(o)
        # pointwise, and pruning keeps this set closed under kids (see prune).
        self.kids = np.repeat(np.arange(k.A, dtype=np.int64)[:, None], k.O, axis=1)  # blind: itself
        # active: maximal at a graph belief at the last pruning (or newer); the others are
        # kept only as continuations, for the policy, and stay out of the backups' max
        self.active = np.ones(k.A, dtype=bool)
        self.n_active = k.A
        self._rows: IntArray | None = None
        #: the active vectors' rows as one matrix (see :meth:`active_gamma`): a
        #: buffer whose first ``_ga_n`` rows are ``gamma[active_rows()[:_ga_n]]``
        self._ga: FloatArray | None = None
        self._ga_n = 0
        self._by_tag: dict[int, list[int]] | None = None
        self.n_alpha = k.A
        self.block: IntArray | None = None if xi is None else np.asarray(xi, dtype=np.int64)
        self.bsets = None if self.block is None else BlockSets(self.block)
        self._tag_of: dict[int, int] = {}  # node -> its block (see node_tag)
        self.last_prune = max(k.A, 16)
        self.prune_time = 0.0
        self.pruned_at = clock.now()
        self.leaf_cursor = 0
        self._step_floats = 0  # elements held by the _Grid.steps caches
        self.nodes = _Nodes()
        idx, val = sparse_belief(k.initial)
        self.root = self.nodes.get(idx, val, self.upper.value(idx, val))
        self.b0 = k.initial
        # every vector's value at the root belief, kept as vectors are added and pruned
        self.root_val = np.empty(self.gamma.shape[0])
        self.root_val[: self.n_alpha] = self.gamma[: self.n_alpha, idx] @ val
        # the roots trials start from, with their weights: the initial belief, or with
        # `initial_observed` its conditionals b0(y | x), one per observable block x
        self.roots = [self.root]
        self.root_p = np.ones(1)
        # lower_at's cache of the roots' values, valid while _lo_version is unchanged
        self._lo_cache: dict[int, tuple[int, float, float]] = {}
        #: the same for every node, in lower_at's plain case: the values read at
        #: _lo_version ``_lo_plain_at`` (only those: the dict is cleared when it changes)
        self._lo_plain: dict[int, float] = {}
        self._lo_plain_at = -1
        self._lo_version = 0
        #: counts prunings (they renumber the vectors; see best_at's cache)
        self._epoch = 0
        self._root_set: set[int] = set()
        #: whether the close of the gap has been reported (see :meth:`report_close`)
        self._closed = False
        #: whether the graph has been solved, and its size at the last check
        #: (see :meth:`close_graph`)
        self._solved_graph = False
        self._checked_at = 0
        if cfg.initial_observed and self.block is not None:
            xs = self.block[idx]
            if xs.min() != xs.max():
                roots, ps = [], []
                for x in np.unique(xs).tolist():
                    m = xs == x
                    px = float(val[m].sum())
                    if px <= 0.0:
                        continue
                    ix, vx = idx[m], val[m] / px
                    roots.append(self.nodes.get(ix, vx, self.upper.value(ix, vx)))
                    ps.append(px)
                self.roots, self.root_p = roots, np.array(ps)
                self.root = roots[int(np.argmax(self.root_p))]
                self._root_set = set(roots)
        #: lower_at's plain case: no observable blocks and one root (no cache)
        self._plain = self.bsets is None and not self._root_set

    # -- bounds -------------------------------------------------------------
    def best_vector(self, n: int) -> int:
        """MOMDP: the best vector of node ``n``'s block at its belief (-1: none)."""
        x = self.node_tag(n)
        if x < 0:
            return -1
        bs = self.bsets
        if not bs.valid:
            self.charge(CALL * 4 * len(bs.states) + 2 * bs.rebuild(self.gamma, self.by_tag()))
        mat, rows = bs.get(x)
        if rows.size == 0:
            return -1
        idx = self.nodes.idx[n]
        self.charge(CALL * 6 + 3 * rows.size * idx.size)
        return int(rows[int((mat[:, bs.local[idx]] @ self.nodes.val[n]).argmax())])

    def lower_at(self, n: int) -> float:
        """The lower bound at node ``n``: the max of the vectors compared there.

        The roots' values are cached until the vector set changes (the
        ``initial_observed`` roots are read several times per trial); a hit
        charges the work of the product it saves, so work-clock runs are the
        same with or without the cache.  Without observable blocks and with
        one root, every node's last value is kept the same way (a trial reads
        each belief of its path twice, on the way down and at its backup,
        often with no vector added in between).
        """
        if self._plain:  # one root, no observable blocks: the product below
            idx = self.nodes.idx[n]
            na = self.n_alpha
            self.charge(CALL * 4 + 2 * na * idx.size)
            got = self._lo_plain
            if self._lo_plain_at != self._lo_version:  # (older values: all stale)
                got.clear()
                self._lo_plain_at = self._lo_version
            else:
                v = got.get(n)
                if v is not None:
                    return v
            if self.n_active == na:
                v = float(_MAX(self.gamma[:na, idx] @ self.nodes.val[n]))
            else:
                v = float(_MAX(self.active_gamma().take(idx, axis=1) @ self.nodes.val[n]))
            got[n] = v
            return v
        hit = self._lo_cache.get(n)
        if hit is not None and hit[0] == self._lo_version:
            self.charge(hit[2])
            return hit[1]
        idx, val = self.nodes.idx[n], self.nodes.val[n]
        bs = self.bsets
        v = None
        if bs is not None and n != self.root:
            # MOMDP, a belief of one block: that block's vectors (as best_at compares them)
            x = self.node_tag(n)
            if x >= 0:
                if not bs.valid:
                    self.charge(CALL * 4 * len(bs.states)
                                + 2 * bs.rebuild(self.gamma, self.by_tag()))
                mat, rows = bs.get(x)
                if rows.size:
                    units = CALL * 6 + 2 * rows.size * idx.size
                    self.charge(units)
                    v = float((mat[:, bs.local[idx]] @ val).max())
        if v is None:
            units = CALL * 4 + 2 * self.n_alpha * idx.size
            self.charge(units)
            if self.n_active == self.n_alpha:
                v = float((self.gamma[: self.n_alpha, idx] @ val).max())
            else:
                v = float((self.active_gamma().take(idx, axis=1) @ val).max())
        if n in self._root_set:
            self._lo_cache[n] = (self._lo_version, v, units)
        return v

    def active_rows(self) -> IntArray:
        """Indices of the active vectors (cached until the set changes)."""
        if self._rows is None:
            self._rows = np.flatnonzero(self.active[: self.n_alpha])
        return self._rows

    def active_gamma(self) -> FloatArray:
        """``gamma[active_rows()]``, kept between prunings.

        ``active_gamma().take(cols, axis=1)`` is the C-ordered matrix
        ``gamma[:n_alpha, cols][active_rows()]`` (same values, same layout,
        so the same products) with one gather (``[:, cols]`` would give it in
        Fortran order, which changes the BLAS call).

        Vectors are only appended between prunings, each one active, so the
        active rows grow by the newest vectors at the end; the rows added
        since the last call are copied in, not the whole set gathered again.
        """
        na, n = self.n_active, self._ga_n
        ga = self._ga
        if ga is None or ga.shape[0] < na:
            grow = np.empty((max(2 * na, 64), self.k.S))
            if ga is None:
                n = 0
            else:
                grow[:n] = ga[:n]
            ga = self._ga = grow
        if n < na:
            if n == 0:
                ga[:na] = self.gamma[self.active_rows()]
            else:  # the newest vectors, all active
                ga[n:na] = self.gamma[self.n_alpha - (na - n) : self.n_alpha]
            self._ga_n = na
        return ga[:na]

    def root_bounds(self) -> tuple[float, float]:
        if len(self.roots) > 1:
            # initial_observed: the expectation over the observed x0 of each root's bounds
            lo = sum(p * self.lower_at(r) for p, r in zip(self.root_p.tolist(), self.roots))
            up = float(self.root_p @ self.nodes.upper[self.roots])
            self.charge(CALL * (3 + len(self.roots)) + 4 * len(self.roots))
            return float(lo), up
        self.charge(CALL + self.n_alpha)
        return float(_MAX(self.root_val[: self.n_alpha])), float(self.nodes.upper[self.root])

    def final_lower(self) -> float:
        """The certified lower bound as the policy computes it (a max over every vector)."""
        G = self.gamma[: self.n_alpha]
        lo = 0.0
        for p, r in zip(self.root_p.tolist(), self.roots):
            lo += p * float((G[:, self.nodes.idx[r]] @ self.nodes.val[r]).max())
            self.charge(CALL * 4 + 4 * G.shape[0] * self.nodes.idx[r].size)
        return lo

    def pick_root(self) -> int:
        """The root whose weighted gap ``p_x (U_x - L_x)`` is widest (SARSOP's choice)."""
        if len(self.roots) == 1:
            return self.root
        gaps = [p * (float(self.nodes.upper[r]) - self.lower_at(r))
                for p, r in zip(self.root_p.tolist(), self.roots)]
        self.charge(CALL * (2 + len(self.roots)))
        return self.roots[int(np.argmax(gaps))]

    # -- look-ahead ---------------------------------------------------------
    def grid(self, n: int) -> _Grid:
        g = self.nodes.grid[n]
        if g is not None:
            return g
        k = self.k
        idx, val = self.nodes.idx[n], self.nodes.val[n]
        support, pred, J, nzc, touched, p, kept, drop = self.successors(idx, val)
        act, obs = nzc // k.O, nzc % k.O
        rest = np.zeros(k.A)
        if drop.size:
            jd = J[:, drop]
            bound = np.minimum(self.upper.c[support] @ jd,
                               (self.upper.H[:, support] @ jd).max(axis=0))
            np.add.at(rest, act[drop], bound)
        first_time = self.nodes.grid[n] is None and len(self.nodes.idx) > 0
        W = (J[:, kept] / p[kept]).T
        hull = None
        if kept.size:
            hull = self.upper.hull(support, W)
            saw: dict = {}
            u0 = self.upper.values(support, W, hull=hull, prep=saw)
        else:
            u0 = np.zeros(0)
        if kept.size:
            ids = self.nodes.get_all(*successor_entries(support, W), u0.tolist())
        else:
            ids = np.empty(0, dtype=np.int64)
        self.nodes.stamp[ids] = self.upper.version  # u0: a full read
        g = _Grid(support, J, p, kept, ids, rest, k.R[:, idx] @ val, act, obs, W)
        if hull is not None:
            g.hull = (self.upper.c_version, *hull)
            g.saw = saw
        size = J.size + g.W.size
        self.charge(CALL * (30 + 4 * kept.size) + 3 * pred.size + 4 * J.size + 3 * g.W.size
                    + (CALL * 12 + 16 * touched if touched else 0)
                    + 3 * k.A * idx.size)
        if first_time and self.nodes.cached + size <= CACHE_FLOATS:
            self.nodes.grid[n] = g
            self.nodes.has_grid[n] = True
            self.nodes.n_grid += 1
            self.nodes.cached += size
            self.nodes.dropping += bool(drop.size)
        return g

    def successors(self, idx: IntArray, val: FloatArray
                   ) -> tuple[IntArray, FloatArray, FloatArray, IntArray, int,
                              FloatArray, IntArray, IntArray]:
        """The unnormalised successors of belief ``b[idx] = val`` (see :class:`_Grid`), uncharged.

        (support, pred, J, the pairs' column codes, the elements touched,
        the observation probabilities, the kept and the dropped columns.)
        """
        k = self.k
        support, pred = k.predict_support(idx, val)  # (A, len(support))
        J, nzc, touched = k.joint(support, pred)
        p = _SUM(J, axis=0)  # (J.sum(axis=0)'s reduction itself)
        kept = (p > MIN_PROB).nonzero()[0]
        # (every column kept, the usual case: no dropped column to look for)
        drop = _NONE if kept.size == p.size else (p <= MIN_PROB).nonzero()[0]
        return support, pred, J, nzc, touched, p, kept, drop

    def reach_closes(self, leaves: IntArray, budget: int) -> bool:
        """Whether expanding ``leaves`` and what they lead to closes the graph
        with at most ``budget`` new beliefs.

        A breadth-first search in the order in which :meth:`close_graph`
        would then expand them (so the same beliefs stand for the rounded
        keys), reading the graph's keys and adding and charging nothing.
        """
        nodes = self.nodes
        index = nodes.index
        seen: set[bytes] = set()
        queue = [(nodes.idx[n], nodes.val[n]) for n in leaves.tolist()]
        at = 0
        while at < len(queue):
            idx, val = queue[at]
            at += 1
            support, _, J, _, _, p, kept, drop = self.successors(idx, val)
            if drop.size:
                return False
            s_all, w_all, wr_all, ends = successor_entries(support, (J[:, kept] / p[kept]).T)
            for a0, b0, key in successor_keys(s_all, wr_all, ends):
                if key not in index and key not in seen:
                    if len(seen) >= budget:
                        return False
                    seen.add(key)
                    queue.append((s_all[a0:b0], w_all[a0:b0]))
        return True

    def evaluate(self, n: int, fresh: bool = True) -> _Eval:
        """Look one step ahead of node ``n``.

        With ``fresh`` the successors' upper bounds are re-read from the
        sawtooth set; otherwise their cached (older, still valid) values are used.
        """
        k = self.k
        nodes = self.nodes
        g = nodes.grid[n]
        if g is None:
            g = self.grid(n)
        ids = g.ids
        # upper: sawtooth at every kept successor, at once
        u = nodes.upper[ids]
        if fresh and ids.size:
            since = int(_MIN(nodes.stamp[ids]))
            up = self.upper
            h = g.hull
            if h is None or h[0] != up.c_version:
                h = g.hull = (up.c_version, *up.hull(g.support, g.W))
            u = np.minimum(u, up.values(g.support, g.W, since, hull=h[1:], prep=g.saw))
            nodes.upper[ids] = u
            nodes.stamp[ids] = up.version
        qu = g.rb + k.discount * (np.bincount(g.kact, weights=g.kp * u, minlength=k.A) + g.rest)
        # lower: best alpha vector at every successor, at once
        best, colmax = self._best_flat(g, 1.0) if self.block is None else self.best_at(g)
        got = g.ql
        if got is not None and got[0] is colmax:  # (the same read-only colmax: the same ql)
            ql = got[1]
        else:
            ql = g.rb + k.discount * np.bincount(g.act, weights=colmax, minlength=k.A)
            g.ql = (colmax, ql)
        self.charge(CALL * 12 + 2 * self.n_alpha)
        return _Eval(g, qu, ql, u, colmax, best)

    def best_at(self, g: _Grid, gather: float = 1.0) -> tuple[IntArray, FloatArray]:
        """Per column of ``g.J``: the best alpha vector at that successor and its value.

        MOMDP: a column whose successor lies in one observable block ``x``
        is compared with that block's vectors and the untagged ones only
        (SARSOP's per-``x`` sets; a max over a subset is still a lower bound),
        one small product per block instead of the union of every successor
        block's vectors against every column.  ``gather``: work units charged
        per element gathered from the vectors (the caller may charge its own).
        """
        parts = self.split(g) if self.block is not None else None
        if parts is None and self.block is None:
            return self._best_flat(g, gather)
        if parts is None:
            rows = self.rows_for(g.support)
            Gs = (self.gamma[: self.n_alpha, g.support] if rows is None
                  else self.gamma[np.ix_(rows, g.support)])
            vals = Gs @ g.J  # (K, A*O)
            best = vals.argmax(axis=0)
            colmax = vals[best, np.arange(vals.shape[1])]
            if rows is not None:
                best = rows[best]
            self.charge(CALL * 12 + 0.5 * Gs.size * vals.shape[1] + gather * Gs.size
                        + 3 * vals.size)
            return best, colmax
        C = g.J.shape[1]
        best = np.empty(C, dtype=np.int64)
        colmax = np.empty(C)
        units = CALL * 4.0
        bs = self.bsets
        if not bs.valid:
            units += CALL * 4 * len(bs.states) + 2 * bs.rebuild(self.gamma, self.by_tag())
        for x, sup, Jx, cols, loc in parts:
            if x >= 0:
                mat, rows = bs.get(x)
            if x < 0 or rows.size == 0:
                rows = self.active_rows() if x < 0 else np.arange(self.n_alpha)
                mat = self.gamma[np.ix_(rows, sup)]
                if x >= 0 and loc is None:  # Jx is over the whole block: back to sup
                    Jx = Jx[bs.local[sup]]
                units += CALL * 4 + 2 * mat.size
            elif loc is not None:
                mat = mat[:, loc]
                units += CALL + mat.size
            vals = mat @ Jx
            b = vals.argmax(axis=0)
            colmax[cols] = vals[b, np.arange(vals.shape[1])]
            best[cols] = rows[b]
            units += CALL * 6 + 0.5 * mat.size * Jx.shape[1] + 3 * vals.size
        self.charge(units)
        return best, colmax

    def _best_flat(self, g: _Grid, gather: float) -> tuple[IntArray, FloatArray]:
        """:meth:`best_at` without observable blocks, extended incrementally.

        Vectors are only appended between prunings, and every new one is
        active, so the best vector at a successor is the better of the one
        found at the last call and the best of the vectors added since (a
        tie keeps the older, lower index, as ``argmax`` over all would):
        only the new vectors are multiplied (and charged).  In a trial the
        descent reads a belief and its backup reads it again after the
        deeper backups, which added a few vectors to hundreds.
        """
        hit = g.best
        C = g.J.shape[1]
        if hit is not None and hit[0] == self._epoch and hit[1] <= self.n_alpha:
            _, n0, best, colmax = hit
            if n0 == self.n_alpha:
                self.charge(CALL * 2)
                return best, colmax
            Gs = self.gamma[n0 : self.n_alpha, g.support]
            vals = Gs @ g.J
            if vals.shape[0] == 1:  # one new vector (the usual case): no argmax needed
                v = vals[0]
                up = v > colmax
                if _ANY(up):
                    best, colmax = best.copy(), colmax.copy()
                    best[up] = n0
                    colmax[up] = v[up]
            else:
                b = vals.argmax(axis=0)
                ar = g.cols
                if ar is None:
                    ar = g.cols = np.arange(C)
                v = vals[b, ar]
                up = v > colmax
                if _ANY(up):
                    best, colmax = best.copy(), colmax.copy()
                    best[up] = n0 + b[up]
                    colmax[up] = v[up]
            self.charge(CALL * 12 + 0.5 * Gs.size * C + gather * Gs.size + 4 * vals.size)
        else:
            rows = None if self.n_active == self.n_alpha else self.active_rows()
            # (the active rows kept as one matrix, then the columns: the same
            # C-ordered matrix as gamma[np.ix_(rows, support)], so the same
            # product, gathered faster)
            Gs = (self.gamma[: self.n_alpha, g.support] if rows is None
                  else self.active_gamma().take(g.support, axis=1))
            vals = Gs @ g.J  # (K, A*O)
            best = vals.argmax(axis=0)
            ar = g.cols
            if ar is None:
                ar = g.cols = np.arange(C)
            colmax = vals[best, ar]
            if rows is not None:
                best = rows[best]
            self.charge(CALL * 12 + 0.5 * Gs.size * C + gather * Gs.size + 3 * vals.size)
        best.setflags(write=False)  # (flags.writeable = False, in fewer steps)
        colmax.setflags(write=False)
        g.best = (self._epoch, self.n_alpha, best, colmax)
        return best, colmax

    def split(self, g: _Grid) -> list[_Part] | None:
        """``g``'s columns grouped by the observable block of their successor (cached).

        Each part is ``(x, states, Jx, cols, loc)``: the support's states of
        block ``x``, the columns ``cols`` whose successor lies in that block,
        and ``J[states, cols]``, either as it is (``loc``: the states'
        positions in the block) or spread over all of the block's states
        (``loc`` None, when the support covers half of the block or more:
        then the block's vectors need no gather).  Columns spanning several
        blocks form a part with ``x = -1`` (all active vectors, over the
        whole support).  None: one such part only (use the plain product).
        """
        if g.parts is not None:
            return g.parts or None
        bs = self.bsets
        xb = self.block[g.support]
        nz = g.J > 0
        big = np.iinfo(np.int64).max
        lo = np.where(nz, xb[:, None], big).min(axis=0)
        hi = np.where(nz, xb[:, None], -1).max(axis=0)
        cb = np.where(lo == hi, lo, -1)
        parts = []
        for x in np.unique(cb).tolist():
            cols = np.flatnonzero(cb == x)
            r = np.arange(g.support.size) if x < 0 else np.flatnonzero(xb == x)
            sup = g.support[r]
            Jx = np.ascontiguousarray(g.J[np.ix_(r, cols)])
            loc = None
            if x >= 0:
                loc = bs.local[sup]
                nx = bs.states[x].size
                if 2 * sup.size >= nx:
                    full = np.zeros((nx, cols.size))
                    full[loc] = Jx
                    Jx, loc = full, None
            parts.append((int(x), sup, Jx, cols, loc))
        self.charge(CALL * (10 + 8 * len(parts)) + 8 * g.J.size)
        g.parts = parts if not (len(parts) == 1 and parts[0][0] < 0) else []
        return g.parts or None

    # -- backups ------------------------------------------------------------
    def backup(self, n: int) -> _Eval:
        e = self.evaluate(n)
        k = self.k
        u_new = float(_MAX(e.qu))
        if u_new < self.nodes.upper[n] - IMPROVE_TOL:
            self.set_upper(n, u_new)
        a = int(e.ql.argmax())
        lo = self.lower_at(n)
        if e.ql[a] > lo + IMPROVE_TOL:
            g = e.grid
            cols, obs = g.of_act(a)[3:]  # the columns of action a and their observations
            best = e.best[cols]
            alpha = build_alpha(k, self.gamma[: self.n_alpha], a, best, obs,
                                zo=g.zo_of(a, k.Z[a], obs))
            self.charge(CALL * 14 + 4 * k.S * cols.size + 2 * k.T[a].nnz + 2 * k.S)
            kids = np.zeros(k.O, dtype=np.int64)  # unlisted observations follow vector 0
            kids[obs] = best
            self.add_alpha(alpha, a, self.node_tag(n), kids)
            lo = max(lo, float(e.ql[a]))
        self.nodes.suboptimal[n] = e.qu < lo - IMPROVE_TOL
        return e

    def set_upper(self, n: int, u: float) -> None:
        """Lower node ``n``'s upper bound to ``u`` and record it in the sawtooth set."""
        nodes = self.nodes
        nodes.upper[n] = min(nodes.upper[n], u)
        slot = int(nodes.slot[n])
        if slot >= 0:
            self.upper.lower_point(slot, u)
        elif self.upper.value(nodes.idx[n], nodes.val[n]) > u + IMPROVE_TOL:
            nodes.slot[n] = self.upper.add(nodes.idx[n], nodes.val[n], u)

    # -- whole-graph sweeps --------------------------------------------------
    def expanded(self) -> IntArray:
        """The nodes with a cached look-ahead, ascending."""
        nodes = self.nodes
        return nodes.has_grid[: len(nodes)].nonzero()[0]

    def close_graph(self) -> bool:
        """Solve the belief graph exactly once it can hold every reachable belief.

        The graph is closed when every node has a cached look-ahead, none of
        which left a successor out (below :data:`MIN_PROB`): it is then a
        finite MDP whose optimal value is the POMDP's at each of its beliefs
        (Tiger, mini-hall2: 35 and 18 beliefs), and :meth:`solve_graph`
        closes the gap.  Checked when the graph has at most
        :data:`CLOSE_LEAVES` leaves and has doubled since the last check:
        a search from the leaves (:meth:`reach_closes`, at most twice as many
        new beliefs as the graph holds and :data:`CLOSE_SEARCH`; its work is
        not charged, so it is kept small) reads the graph without changing it;
        only when it finds the reachable set closed are the beliefs added,
        expanded and the graph solved.  A check that fails charges nothing
        and changes nothing, so runs on models with unbounded reachable
        belief sets are what they were without it.  Returns whether the
        graph was solved.
        """
        nodes = self.nodes
        N = len(nodes)
        if (self._solved_graph or N < 2 * self._checked_at or nodes.dropping
                or N - nodes.n_grid > CLOSE_LEAVES):
            return False
        leaves = (~nodes.has_grid[:N]).nonzero()[0]
        self._checked_at = N
        if not self.reach_closes(leaves, min(2 * N, CLOSE_SEARCH)):
            return False
        n = int(leaves[0]) if leaves.size else N
        while n < len(nodes):
            if nodes.grid[n] is None:
                self.grid(n)
                if nodes.grid[n] is None:
                    return False  # (look-ahead cache full)
            n += 1
        if nodes.dropping:
            return False
        self.solve_graph()
        return True

    def solve_graph(self) -> None:
        """Solve the closed belief graph exactly (see :meth:`close_graph`).

        Policy iteration over the graph's nodes (a finite MDP) gives the
        optimal value ``V`` at every node and a greedy action for each; the
        nodes' upper bounds become ``V`` plus the Bellman residual over
        ``1 - discount`` (the contraction bound, so they stay certified
        whatever the rounding), and the controller playing those actions is
        evaluated exactly by :meth:`graph_lower` (lower bound).  The gap at
        the root then closes in one phase instead of by sweeps and trials.
        """
        self._solved_graph = True
        k, nodes = self.k, self.nodes
        A, gd = k.A, k.discount
        N = len(nodes)
        grids = [nodes.grid[n] for n in range(N)]
        nk = np.array([g.kact.size for g in grids], dtype=np.int64)
        rows = np.repeat(np.arange(N, dtype=np.int64) * A, nk)
        rows += np.concatenate([g.kact for g in grids])
        P = coo_to_csr(rows, np.concatenate([g.ids for g in grids]),
                       np.concatenate([g.kp for g in grids]), (N * A, N))
        const = (np.stack([g.rb for g in grids]) + gd * np.stack([g.rest for g in grids])).ravel()
        Q = (const + gd * (P @ nodes.upper[:N])).reshape(N, A)
        acts = Q.argmax(axis=1)
        tol = IMPROVE_TOL * max(1.0, abs(k.v_max), abs(k.v_min))
        units = CALL * (20 + 4 * N) + 12 * P.nnz
        V = None
        for _ in range(4 * N + 10):  # (policy iteration ends far sooner)
            if self.clock.expired():
                break
            sel = np.arange(N, dtype=np.int64) * A + acts
            Ppi = P[sel]
            lhs = eye_minus(gd, *csr_entries(Ppi), N)
            V = np.asarray(spla.spsolve(lhs, const[sel]), dtype=np.float64).ravel()
            Q = (const + gd * (P @ V)).reshape(N, A)
            units += CALL * 12 + LU_UNITS * lhs.nnz + 4 * P.nnz
            better = Q.argmax(axis=1)
            gain = Q[np.arange(N), better] - Q[np.arange(N), acts]
            change = gain > tol
            if not _ANY(change) or not np.all(np.isfinite(V)):
                break
            acts = np.where(change, better, acts)
        self.charge(units)
        if V is None or not np.all(np.isfinite(V)):
            return
        # any V: ||V* - V|| <= ||T V - V|| / (1 - discount) (T a contraction)
        resid = float(_MAX(np.abs(Q.max(axis=1) - V)))
        U = V + resid / (1.0 - gd) + 1e-12 * max(1.0, abs(k.v_min), abs(k.v_max))
        for n in (U < nodes.upper[:N] - IMPROVE_TOL).nonzero()[0].tolist():
            self.set_upper(n, float(U[n]))
        self.graph_lower(0, 1, fixed_acts=acts)

    def graph_upper(self, iters: int, extra: float = 0.0) -> None:
        """Value iteration of the upper bound over the cached belief graph.

        Nodes without a cached look-ahead keep their (valid) sawtooth values;
        iterating the monotone Bellman operator down from valid upper bounds
        keeps every value an upper bound.  After ``iters`` sweeps it goes on
        (up to 20 times as many) while values still change and the phase has
        taken less than ``extra`` seconds: on a small graph sweeps are cheap
        and running them to the fixed point closes the gap in one phase.
        """
        k = self.k
        E = self.expanded()
        if E.size == 0:
            return
        # node i's entries: rows i * A + action, columns its successors, in node order
        grids = [self.nodes.grid[n] for n in E.tolist()]
        nk = np.array([g.kact.size for g in grids], dtype=np.int64)
        rows = np.repeat(np.arange(E.size, dtype=np.int64) * k.A, nk)
        rows += np.concatenate([g.kact for g in grids])
        for g in grids:
            if g.qc is None:
                g.qc = g.rb + k.discount * g.rest  # (fixed per look-ahead)
        const = np.stack([g.qc for g in grids])  # (E, A)
        N = len(self.nodes)
        # (positive entries: coo_to_csr forms what sp.csr_array((data, (rows, cols))) does)
        P = coo_to_csr(rows, np.concatenate([g.ids for g in grids]),
                       np.concatenate([g.kp for g in grids]), (E.size * k.A, N))
        if self.cfg.refresh_leaves:
            self.refresh_leaves(E)
        U = self.nodes.upper[:N].copy()
        const = const.ravel()
        tol = IMPROVE_TOL * max(1.0, abs(k.v_max), abs(k.v_min))
        self.charge(CALL * (8 + 5 * E.size) + 12 * P.nnz + 2 * N)
        clock = self.clock
        t0 = clock.now()
        units = CALL * 8 + 2 * P.nnz + 8 * E.size * k.A + 4 * E.size
        shape = (E.size, k.A)
        gd = k.discount
        UE = U[E]  # U at E, kept equal to it (the same floats, one gather fewer a sweep)
        # P @ U by the kernel scipy's ``@`` runs (see base.matvec), into one zeroed
        # buffer reused by every sweep (a new zeroed array each time before: the same floats)
        kern = csr_kernel(P, U)
        if kern is not None:
            xbuf = np.zeros(P.shape[0])
            xview = xbuf.reshape(shape)
            rows_, cols_ = P.shape
            ip, ix, dx = P.indptr, P.indices, P.data
        else:
            mv = matvec(P)
        for it in range(20 * iters):
            if it >= iters and (extra <= 0.0 or clock.now() - t0 >= extra):
                break
            clock.charge(units)
            if kern is not None:
                xbuf.fill(0.0)
                kern(rows_, cols_, ip, ix, dx, U, xbuf)
                x = xbuf
            else:
                x = mv(U)
            # const + discount * (P @ U), in place (the same floats)
            x *= gd
            x += const
            # (the ufuncs' reductions themselves: the same max and minimum, fewer calls)
            new = np.maximum.reduce(xview if kern is not None else x.reshape(shape), axis=1)
            np.minimum(new, UE, out=new)
            change = float(np.maximum.reduce(UE - new))
            U[E] = UE = new
            if change <= tol:
                break
        better = (U[E] < self.nodes.upper[E] - IMPROVE_TOL).nonzero()[0]
        self.charge(CALL * 4 * better.size)
        for n in E[better].tolist():
            self.set_upper(n, float(U[n]))

    def refresh_leaves(self, E: IntArray, chunk: int = 256, budget: int = 2048) -> None:
        """Re-read the sawtooth bound at up to ``budget`` nodes without a look-ahead.

        Batched, and round-robin over the leaves from one phase to the next.
        """
        nodes = self.nodes
        S = self.k.S
        where = None  # (positions in the support per state, formed on first use)
        mask = np.ones(len(nodes), dtype=bool)
        mask[E] = False
        leaves = np.flatnonzero(mask)
        if leaves.size > budget:
            start = self.leaf_cursor % leaves.size
            leaves = np.roll(leaves, -start)[:budget]
            self.leaf_cursor = start + budget
        for c0 in range(0, leaves.size, chunk):
            if self.clock.expired():
                return
            part = leaves[c0 : c0 + chunk].tolist()
            idxs = [nodes.idx[n] for n in part]
            sizes = [x.size for x in idxs]
            self.charge(CALL * (10 + len(part) // 4) + 8 * sum(sizes))
            flat = np.concatenate(idxs)
            if S <= 64 * flat.size + 4096:
                # (np.unique's sorted states and searchsorted's positions, by a
                # mark per state instead of a sort, as Kernel.predict_support)
                seen = np.zeros(S, dtype=bool)
                seen[flat] = True
                support = seen.nonzero()[0]
                if where is None:
                    where = np.empty(S, dtype=np.int64)
                where[support] = np.arange(support.size)
                at = where[flat]
            else:
                support = np.unique(flat)
                at = np.searchsorted(support, flat)
            W = np.zeros((len(part), support.size))
            # (every leaf's row at once: the same entries as one row at a time)
            rows = np.repeat(np.arange(len(part)), sizes)
            W[rows, at] = np.concatenate([nodes.val[n] for n in part])
            u = self.upper.values(support, W, int(nodes.stamp[part].min()))
            nodes.upper[part] = np.minimum(nodes.upper[part], u)
            nodes.stamp[part] = self.upper.version

    def graph_lower(self, iters: int, rounds: int = 1,
                    fixed_acts: IntArray | None = None) -> None:
        """Policy iteration of a finite-state controller read off the belief graph.

        Each cached node is a controller state.  Improvement: the node plays
        the action with the best lower-bound Q value, where after observation
        ``o`` control passes either to the successor node's controller state
        (if cached) or to the alpha vector best at the successor, whichever is
        worth more there.  Evaluation: ``iters`` steps of the controller,
        started from each node's best alpha vector, computed only on the
        support of each node's belief (the successor's support holds every
        state reachable from it, so nothing else is needed); it only selects
        the nodes whose value improves.  Those nodes and every controller
        state they lead to are then evaluated exactly and added together
        (:meth:`add_controller`), each with its successors as continuations.
        ``fixed_acts`` (a closed graph, see :meth:`solve_graph`): node ``E[i]``
        plays ``fixed_acts[i]`` and control always passes to the successor's
        controller state; the whole controller is evaluated exactly.
        """
        k = self.k
        O, S, gd = k.O, k.S, k.discount
        E = self.expanded()
        if E.size == 0:
            return
        G = self.gamma[: self.n_alpha]
        nodes = self.nodes
        El = E.tolist()
        pos = np.full(len(nodes), -1, dtype=np.int64)
        pos[E] = np.arange(E.size)
        sup = [nodes.idx[n] for n in El]
        lens = np.array([x.size for x in sup], dtype=np.int64)
        ptr = np.concatenate([[0], np.cumsum(lens)])
        total = int(ptr[-1])
        sflat = np.concatenate(sup)
        vflat = np.concatenate([nodes.val[n] for n in El])
        owner = np.repeat(np.arange(E.size), lens)
        keys = owner * S + sflat  # sorted: owners ascending, supports sorted
        info: list[tuple[_Grid, IntArray, FloatArray]] = []
        jv = np.empty(E.size, dtype=np.int64)  # each node's best vector at its belief
        for i, n in enumerate(El):
            if i % 64 == 0 and self.clock.expired():
                return
            g = nodes.grid[n]
            best, colmax = self.best_at(g, gather=0.0)
            info.append((g, best, colmax))
            j = self.best_vector(n) if self.bsets is not None else -1
            if j < 0:
                sc = G[:, sup[i]] @ nodes.val[n]
                j = int(sc.argmax())
                self.charge(3 * G.shape[0] * sup[i].size)
            jv[i] = j
            self.charge(CALL * 8 + (3 * G.shape[0] * g.support.size
                                    if self.block is None or not g.parts else 0))
        Vf = G[jv[owner], sflat]  # node i's best vector on its support
        base = np.bincount(owner, weights=Vf * vflat, minlength=E.size)
        lnode = base.copy()
        acts = np.zeros(E.size, dtype=np.int64)
        succs = np.full((E.size, O), -1, dtype=np.int64)
        vmin = k.v_min
        # every node's look-ahead columns, concatenated in node order (each node's
        # columns in its own order), so that the improvement below is a few array
        # operations over all nodes: per node the same products, comparisons, sums
        # (a bincount adds in input order per bin) and first maxima as one node at a time
        grids = [t[0] for t in info]
        ncols = np.array([g.J.shape[1] for g in grids], dtype=np.int64)
        coff = np.concatenate([[0], np.cumsum(ncols)])
        ncol = np.repeat(np.arange(E.size), ncols)  # the node of each column
        act_all = np.concatenate([g.act for g in grids])
        obs_all = np.concatenate([g.obs for g in grids])
        best_all = np.concatenate([t[1] for t in info])
        colmax_all = np.concatenate([t[2] for t in info])
        nkept = np.array([g.kept.size for g in grids], dtype=np.int64)
        kept_all = np.concatenate([g.kept for g in grids]) + np.repeat(coff[:-1], nkept)
        child_all = pos[np.concatenate([g.ids for g in grids])]
        has = (child_all >= 0).nonzero()[0]
        ccols, child = kept_all[has], child_all[has]  # columns leading to a cached node
        p_link = np.concatenate([g.kp for g in grids])[has]
        link_node = ncol[ccols]
        rb_all = np.stack([g.rb for g in grids])  # (E, A)
        # a successor node whose value ties the best static vector there is linked
        # to (its controller state), not to the vector: the link is what lets the
        # evaluation propagate improvements around the graph (policy iteration);
        # a static vector would only ever give a one-step backup
        tie = IMPROVE_TOL * max(1.0, abs(k.v_min), abs(k.v_max))
        P = const = None
        for _ in range(rounds):
            if self.clock.expired():
                break
            if fixed_acts is not None:
                use = np.ones(ccols.size, dtype=bool)
                acts = fixed_acts
            else:
                cv = colmax_all.copy()
                cand = p_link * lnode[child]
                use = cand >= cv[ccols] - tie
                cv[ccols[use]] = cand[use]
                q = rb_all + gd * np.bincount(ncol * k.A + act_all, weights=cv,
                                              minlength=E.size * k.A).reshape(E.size, k.A)
                acts = q.argmax(axis=1)
            # successors: static alpha k encoded as -1-k, then the links to nodes
            succs = np.full((E.size, O), -1, dtype=np.int64)
            ca = (act_all == acts[ncol]).nonzero()[0]
            succs[ncol[ca], obs_all[ca]] = -1 - best_all[ca]
            mine = (act_all[ccols] == acts[link_node]) & use
            succs[link_node[mine], obs_all[ccols[mine]]] = child[mine]
            # one step of the controller from the support of each node
            steps = []
            for i, g in enumerate(grids):
                if i % 64 == 0 and self.clock.expired():
                    return
                got = self.step_of(g, sup[i], int(acts[i]))
                steps.append(got)
                self.charge(CALL * 45 + 8 * got[4] + 4 * g.J.shape[1])
            nstep = np.array([t[0].size for t in steps], dtype=np.int64)
            sowner = np.repeat(np.arange(E.size), nstep)
            row = ptr[sowner] + np.concatenate([t[0] for t in steps])
            spe = np.concatenate([t[1] for t in steps])
            wv = np.concatenate([t[3] for t in steps])
            tgt = succs[sowner, np.concatenate([t[2] for t in steps])]
            cflat = np.zeros(total)
            nd = tgt >= 0
            kk = tgt[nd] * S + spe[nd]
            at = np.minimum(np.searchsorted(keys, kk), total - 1)
            ok = keys[at] == kk
            rows, cols, data = row[nd][ok], at[ok], wv[nd][ok]
            if not ok.all():  # unreachable in exact arithmetic; stay valid anyway
                np.add.at(cflat, row[nd][~ok], wv[nd][~ok] * vmin)
            st_ = ~nd
            if st_.any():
                np.add.at(cflat, row[st_], wv[st_] * G[-1 - tgt[st_], spe[st_]])
            rflat = k.R[acts[owner], sflat]
            # (positive entries: the arrays of sp.csr_array((data, (rows, cols))))
            P = coo_to_csr(rows, cols, data, (total, total))
            const = rflat + gd * cflat
            self.charge(CALL * 10 + 12 * P.nnz + 4 * total
                        + iters * (CALL * 3 + 2 * P.nnz + 3 * total))
            mv = matvec(P)
            for _ in range(iters):
                Vf = mv(Vf)  # const + gd * (P @ Vf), in place (the same floats)
                Vf *= gd
                Vf += const
            lnode = np.bincount(owner, weights=Vf * vflat, minlength=E.size)
        # (fixed_acts: the whole controller, evaluated exactly; a truncated
        # evaluation from the old vectors may not show its gain yet)
        improving = (np.arange(E.size) if fixed_acts is not None
                     else (lnode > base + IMPROVE_TOL).nonzero()[0])
        if improving.size == 0 or P is None:
            return
        self.add_controller(improving, succs, acts, P, const, owner, ptr, sup, El)

    def step_of(self, g: _Grid, sup: IntArray, a: int
                ) -> tuple[IntArray, IntArray, IntArray, FloatArray, int]:
        """One step of action ``a`` from the support ``sup`` of ``g``'s node (cached).

        The positive entries ``T[a][s, s'] Z[a][s', o]`` over ``s`` in ``sup``:
        (position of ``s`` in ``sup``, ``s'``, ``o``, value), row-major as
        ``np.nonzero`` of the dense product gives them, and the number of
        elements the product touches (for the work clock, charged by the
        caller on every use).  They depend on the model and the belief only,
        so the controller phase computes them once per (node, action) while
        :data:`STEP_FLOATS` allows and re-uses them in later phases.
        """
        steps = g.steps
        got = steps.get(a) if steps is not None else None
        if got is not None:
            return got
        k = self.k
        t = k.T[a]
        st, en = t.indptr[sup], t.indptr[sup + 1]
        ln = en - st
        offs = np.repeat(st - np.cumsum(ln) + ln, ln) + np.arange(int(ln.sum()))
        r_loc = np.repeat(np.arange(sup.size), ln)
        sp_ = t.indices[offs]
        if k.sparse_z:  # the nonzeros of Z[a][sp_] only (same numbers, same order)
            ee, oo, wv = k.weighted_obs(a, sp_, t.data[offs])
            wsize = 3 * ee.size + 2 * sp_.size
        else:
            w = t.data[offs, None] * k.Z[a][sp_]  # (entries, O)
            ee, oo = np.nonzero(w > 0)
            wv = w[ee, oo]
            wsize = w.size
        got = (r_loc[ee], sp_[ee], oo, wv, int(wsize))
        if self._step_floats + 4 * ee.size <= STEP_FLOATS:
            self._step_floats += 4 * ee.size
            if steps is None:
                steps = g.steps = {}
            steps[a] = got
        return got

    def add_controller(self, start: IntArray, succs: IntArray, acts: IntArray,
                       P: sp.csr_array, const: FloatArray, owner: IntArray, ptr: IntArray,
                       sup: list[IntArray], El: list[int]) -> None:
        """Add the exact values of the controller states reachable from ``start``.

        The controller is closed under its successors ``succs`` (node positions,
        or ``-1 - k`` for the static vector ``k``), so its value on the closure
        solves ``V = const + discount * P V`` exactly; each node's vector is added
        with its successors' vectors as continuations, which keeps
        ``alpha <= R + discount * T Z alpha_kids`` pointwise (outside a node's
        support the entry is ``v_min``, below any plan's value).  A truncated
        evaluation would not: its successors' values are older iterates.
        """
        k = self.k
        gd = k.discount
        inc = np.zeros(len(El), dtype=bool)
        inc[start] = True
        front = start
        while front.size:
            nxt = succs[front]
            nxt = np.unique(nxt[nxt >= 0])
            front = nxt[~inc[nxt]]
            inc[front] = True
        C = np.flatnonzero(inc)
        fi = np.flatnonzero(inc[owner])
        # (every state of the controller: P itself, canonical, which the two fancy
        # indexings would only copy entry for entry)
        Pc = P if fi.size == P.shape[0] else P[fi][:, fi]
        lhs = eye_minus(gd, *csr_entries(Pc), fi.size)  # (I - gd Pc) as scipy forms it
        self.charge(CALL * (20 + 6 * C.size) + LU_UNITS * lhs.nnz + 3 * C.size * k.S
                    + 10 * owner.size)
        V = np.asarray(spla.spsolve(lhs, const[fi]), dtype=np.float64).ravel()
        if not np.all(np.isfinite(V)):
            return
        # rounding: shift down by the residual so that V <= const + discount * Pc V holds
        short = float((V - const[fi] - gd * (Pc @ V)).max())
        V = V - max(short, 0.0) / (1.0 - gd) - 1e-12 * max(1.0, abs(k.v_min), abs(k.v_max))
        flat = np.full(owner.size, np.nan)
        flat[fi] = V
        new_index = np.full(len(El), -1, dtype=np.int64)
        new_index[C] = self.n_alpha + np.arange(C.size)
        # every new vector at once (row r: node C[r]; the same entries, kids and
        # order as one node at a time)
        Cl = C.tolist()
        alphas = np.full((C.size, k.S), k.v_min)
        lens = (ptr[1:] - ptr[:-1])[C]
        alphas[np.repeat(np.arange(C.size), lens), np.concatenate([sup[i] for i in Cl])] = (
            flat[np.concatenate([np.arange(ptr[i], ptr[i + 1]) for i in Cl])])
        succ = succs[C]
        kids = np.where(succ >= 0, new_index[np.maximum(succ, 0)], -1 - succ)
        # (node_tag charges nothing here: graph_lower's best_vector has read every
        # node's tag already, so the charges come in add_alpha's order)
        self.add_alphas(alphas, acts[C], [self.node_tag(El[i]) for i in Cl], kids)

    def node_tag(self, n: int) -> int:
        """The observable block of node ``n``'s belief, or -1 (no MOMDP, or several blocks)."""
        if self.block is None:
            return -1
        got = self._tag_of.get(n)
        if got is None:
            x = self.block[self.nodes.idx[n]]
            got = self._tag_of[n] = int(x[0]) if np.all(x == x[0]) else -1
            self.charge(CALL * 3 + 2 * x.size)
        return got

    def rows_for(self, support: IntArray) -> IntArray | None:
        """MOMDP: the alpha vectors that can be best on ``support`` (None: all).

        A vector made at a belief of observable block ``x`` is kept for beliefs
        of block ``x`` (SARSOP's per-``x`` vector sets); untagged vectors apply
        everywhere.  Restricting the max to a subset keeps it a lower bound.
        Vectors kept only as continuations (not active) are left out as well.
        """
        if self.block is None:
            return None if self.n_active == self.n_alpha else self.active_rows()
        x = self.block[support]
        if x[0] == x[-1] and np.all(x == x[0]):
            # one block (every belief after the first step): the active vectors of
            # that block and the untagged ones, kept per tag as vectors are added
            by = self.by_tag()
            mine, free = by.get(int(x[0])), by.get(-1)
            parts = [np.asarray(p, dtype=np.int64) for p in (free, mine) if p]
            if not parts:
                return None
            rows = parts[0] if len(parts) == 1 else np.sort(np.concatenate(parts))
            return rows
        tags = self.tags[: self.n_alpha]
        blocks = np.unique(x)
        rows = np.flatnonzero(((tags < 0) | np.isin(tags, blocks)) & self.active[: self.n_alpha])
        return rows if rows.size else None

    def by_tag(self) -> dict[int, list[int]]:
        """Active vector indices per tag (-1: untagged), ascending; rebuilt after pruning."""
        if self._by_tag is None:
            rows = np.flatnonzero(self.active[: self.n_alpha])
            tags = self.tags[rows]
            order = np.argsort(tags, kind="stable")
            cut = np.flatnonzero(np.diff(tags[order])) + 1
            self._by_tag = {int(tags[g[0]]): rows[g].tolist()
                            for g in np.split(order, cut) if g.size}
        return self._by_tag

    def add_alpha(self, alpha: FloatArray, a: int, tag: int, kids: IntArray) -> int:
        """Append ``alpha`` (action ``a``, continuation vectors ``kids`` per observation)."""
        if self.n_alpha == self.gamma.shape[0]:
            grow = np.empty((2 * self.n_alpha, self.k.S))
            grow[: self.n_alpha] = self.gamma[: self.n_alpha]
            self.gamma = grow
            self.acts = np.concatenate([self.acts, np.zeros(self.n_alpha, dtype=np.int64)])
            self.tags = np.concatenate([self.tags, np.full(self.n_alpha, -1, dtype=np.int64)])
            self.kids = np.concatenate([self.kids, np.zeros_like(self.kids[: self.n_alpha])])
            self.active = np.concatenate([self.active, np.zeros(self.n_alpha, dtype=bool)])
            self.root_val = np.concatenate([self.root_val, np.zeros(self.n_alpha)])
        self.gamma[self.n_alpha] = alpha
        r_idx = self.nodes.idx[self.root]
        self.root_val[self.n_alpha] = alpha[r_idx] @ self.nodes.val[self.root]
        self.charge(CALL * 2 + 2 * r_idx.size)
        self.acts[self.n_alpha] = a
        self.tags[self.n_alpha] = tag
        if self._by_tag is not None:
            self._by_tag.setdefault(tag, []).append(self.n_alpha)
        if self.bsets is not None:
            self.charge(CALL * 2 + 2 * self.bsets.append(self.n_alpha, alpha, tag))
        self.kids[self.n_alpha] = kids
        self.active[self.n_alpha] = True
        self.n_active += 1
        self._rows = None
        self.n_alpha += 1
        self._lo_version += 1
        return self.n_alpha - 1

    def add_alphas(self, alphas: FloatArray, acts: IntArray, tags: list[int],
                   kids: IntArray) -> None:
        """:meth:`add_alpha` for every row of ``alphas`` in order (the same arrays,
        values at the root and charges, with fewer calls)."""
        c = alphas.shape[0]
        n = self.n_alpha
        if n + c > self.gamma.shape[0]:
            cap = self.gamma.shape[0]
            while n + c > cap:
                cap *= 2  # (add_alpha doubles the capacity each time it is full)
            extra = cap - self.gamma.shape[0]
            grow = np.empty((cap, self.k.S))
            grow[:n] = self.gamma[:n]
            self.gamma = grow
            self.acts = np.concatenate([self.acts, np.zeros(extra, dtype=np.int64)])
            self.tags = np.concatenate([self.tags, np.full(extra, -1, dtype=np.int64)])
            self.kids = np.concatenate([self.kids, np.zeros((extra, self.kids.shape[1]),
                                                            dtype=self.kids.dtype)])
            self.active = np.concatenate([self.active, np.zeros(extra, dtype=bool)])
            self.root_val = np.concatenate([self.root_val, np.zeros(extra)])
        self.gamma[n : n + c] = alphas
        r_idx = self.nodes.idx[self.root]
        r_val = self.nodes.val[self.root]
        units = CALL * 2 + 2 * r_idx.size
        bs = self.bsets
        by = self._by_tag
        for j in range(c):
            # (one product per vector, as add_alpha: a matrix product could round differently)
            self.root_val[n + j] = alphas[j][r_idx] @ r_val
            self.charge(units)
            tag = tags[j]
            if by is not None:
                by.setdefault(tag, []).append(n + j)
            if bs is not None:
                self.charge(CALL * 2 + 2 * bs.append(n + j, alphas[j], tag))
        self.acts[n : n + c] = acts
        self.tags[n : n + c] = tags
        self.kids[n : n + c] = kids
        self.active[n : n + c] = True
        self.n_active += c
        self._rows = None
        self.n_alpha += c
        self._lo_version += c

    def maybe_prune(self) -> None:
        clock = self.clock
        if clock.timeout is not None and clock.elapsed + self.prune_time >= clock.timeout:
            return  # the last pruning took longer than the time left
        if self.n_active <= max(self.cfg.prune_growth * self.last_prune, self.last_prune + 64):
            return
        # and at most `prune_share` of the time goes to pruning
        if self.prune_time > self.cfg.prune_share * (clock.now() - self.pruned_at):
            return
        self.prune()

    def reachable(self) -> IntArray:
        """Nodes reachable from the root through actions not known to be sub-optimal (sorted)."""
        E = self.expanded()
        N = len(self.nodes)
        roots = np.asarray(self.roots, dtype=np.int64)
        if E.size == 0:
            return np.sort(roots)
        # every expanded node's successors in node order (each node's in its own
        # order), less those of actions known to be sub-optimal there; then a
        # virtual source N before every root: the edges one node at a time gave
        nodes = self.nodes
        grids = [nodes.grid[n] for n in E.tolist()]
        nk = np.array([g.ids.size for g in grids], dtype=np.int64)
        owner = np.repeat(np.arange(E.size), nk)
        ids_all = np.concatenate([g.ids for g in grids])
        kact_all = np.concatenate([g.kact for g in grids])
        subs = [nodes.suboptimal[n] for n in E.tolist()]
        sub = np.zeros((E.size, self.k.A), dtype=bool)
        have = [i for i, x in enumerate(subs) if x is not None]
        if have:
            sub[have] = np.stack([subs[i] for i in have])
        keep = ~sub[owner, kact_all]
        s_ = np.concatenate([E[owner[keep]], np.full(roots.size, N, dtype=np.int64)])
        d_ = np.concatenate([ids_all[keep], roots])
        self.charge(CALL * (4 * (E.size + 1) + 10) + 20 * s_.size + 4 * N)
        adj = coo_to_csr(s_, d_, np.ones(s_.size), (N + 1, N + 1))
        order = csgraph.breadth_first_order(adj, N, directed=True,
                                            return_predecessors=False)
        order = np.asarray(order, dtype=np.int64)
        return np.sort(order[order < N])

    def dominating(self, best: IntArray, budget: int = 50_000_000) -> IntArray:
        """``rep[j]``: a vector of ``best`` that is pointwise >= vector ``j`` (``j`` if none).

        Replacing a continuation by a pointwise larger vector keeps
        ``alpha <= R + discount * T @ sum_o Z[:, o] * alpha_kid(o)`` true (the
        right side only grows), so the final policy need not keep old vectors
        that a kept one dominates.  Skipped (identity) when the comparison
        would exceed ``budget`` element tests.
        """
        K = self.n_alpha
        rep = np.arange(K, dtype=np.int64)
        if best.size == 0 or K * best.size * self.k.S > budget:
            return rep
        self.charge(CALL * (4 + K // max(1, budget // max(1, best.size * self.k.S * 8)))
                    + 1.5 * K * best.size * self.k.S)
        G = self.gamma[:K]
        Gb = G[best]
        step = max(1, budget // max(1, best.size * self.k.S * 8))
        for c0 in range(0, K, step):
            dom = (Gb[None, :, :] >= G[c0 : c0 + step, None, :]).all(axis=2)  # (chunk, |best|)
            has = dom.any(axis=1)
            rows = np.flatnonzero(has)
            rep[c0 + rows] = best[dom[rows].argmax(axis=1)]
        return rep

    def mark_blocks(self, which: IntArray, mask: np.ndarray) -> IntArray:
        """MOMDP pruning: at the beliefs of one block, mark the best of that block's vectors.

        A belief of block ``x`` is only ever compared with the vectors of
        ``x`` and the untagged ones (:meth:`best_at`, :meth:`lower_at`), so
        those are what must stay active there; one dense product per block
        over the block's own states.  Returns the beliefs spanning several
        blocks (the root), which the caller compares with every active vector.
        """
        bs = self.bsets
        if not bs.valid:
            self.charge(CALL * 4 * len(bs.states) + 2 * bs.rebuild(self.gamma, self.by_tag()))
        tag = np.array([self.node_tag(n) for n in which.tolist()], dtype=np.int64)
        self.charge(CALL * 6 + 300 * which.size)
        order = np.argsort(tag, kind="stable")
        cut = np.flatnonzero(np.diff(tag[order])) + 1
        nodes = self.nodes
        for grp in np.split(order, cut):
            x = int(tag[grp[0]]) if grp.size else -1
            if x < 0:
                continue
            mat, ids = bs.get(x)
            if ids.size == 0:
                continue
            ns = which[grp].tolist()
            lens = np.array([nodes.idx[n].size for n in ns], dtype=np.int64)
            ptr = np.concatenate([[0], np.cumsum(lens)])
            cols = bs.local[np.concatenate([nodes.idx[n] for n in ns])]
            dat = np.concatenate([nodes.val[n] for n in ns])
            Bx = sp.csr_array((dat, cols, ptr), shape=(len(ns), mat.shape[1])).toarray()
            mask[ids[(Bx @ mat.T).argmax(axis=1)]] = True
            self.charge(CALL * (12 + len(ns) // 8) + 10 * dat.size + 2 * Bx.size
                        + 2 * Bx.size * ids.size + 2 * len(ns))
        return which[tag < 0]

    def prune(self, final: bool = False) -> None:
        """Keep only vectors maximal at some belief reachable under non-pruned actions.

        The kept set is closed under continuations (``kids``); with ``final``
        a continuation that a maximal vector dominates pointwise is replaced
        by it first (see :meth:`dominating`), which keeps the policy small.
        """
        t0 = self.clock.now()
        which = self.reachable()
        G = self.gamma[: self.n_alpha]
        mask = np.zeros(self.n_alpha, dtype=bool)
        if self.bsets is not None:
            which = self.mark_blocks(which, mask)
        if which.size:
            B = self.nodes.matrix(self.k.S, which)
            if self.k.S <= 512:
                B = B.toarray()
            # the max over the active vectors is the max over all at every graph belief
            # met at the last pruning (the root included), so only they compete
            act = self.active_rows()
            nb = B.size if isinstance(B, np.ndarray) else B.nnz
            self.charge(CALL * 12 + 0.5 * act.size * nb + 4 * B.shape[0] * act.size)
            mask[act[_best_rows(B, G[act])]] = True
        self.charge(3 * self.n_alpha * self.k.S)
        best = mask.copy()
        # close under continuations: a kept vector's plan must stay executable by the
        # greedy policy, else max_k alpha_k @ b <= H(max_k alpha_k)(b) fails and the
        # greedy policy no longer achieves the certified lower bound
        front = np.flatnonzero(mask)
        kids = self.kids[: self.n_alpha]
        if final:
            kids = kids.copy()
            kids[:] = self.dominating(front)[kids]
        while front.size:
            nxt = np.unique(kids[front])
            front = nxt[~mask[nxt]]
            mask[front] = True
        keep = np.flatnonzero(mask)
        new_index = np.cumsum(mask) - 1
        self.gamma[: keep.size] = G[keep]
        self.root_val[: keep.size] = self.root_val[keep]
        self.acts[: keep.size] = self.acts[keep]
        self.tags[: keep.size] = self.tags[keep]
        self.kids[: keep.size] = new_index[kids[keep]]
        self.active[: keep.size] = best[keep]
        self.n_active = int(best.sum())
        self._rows = None
        self._ga_n = 0
        self._by_tag = None
        if self.bsets is not None:
            self.bsets.valid = False
        self.n_alpha = int(keep.size)
        self.last_prune = max(self.n_active, 16)
        self._lo_version += 1
        self._epoch += 1
        self.pruned_at = self.clock.now()
        self.prune_time = self.pruned_at - t0

    # -- sampling -----------------------------------------------------------
    def trial(self, eps: float, by_lower: bool = False, cycles: bool = False) -> None:
        """One trial from a root down the belief graph, then its backups.

        ``cycles``: enter a belief already on the path at once (HSVI's rule)
        instead of after ``cycle_growth`` (see :attr:`SARSOP.stall_trials`).
        """
        k, gd = self.k, self.k.discount
        n = root = self.pick_root()
        lo_t = self.lower_at(n) if len(self.roots) > 1 else self.root_bounds()[0]
        up_t = lo_t + eps
        path = [n]
        last = {n: 0}  # depth at which the trial last passed each belief
        depth = 0
        cfg, clock, nodes = self.cfg, self.clock, self.nodes
        max_depth, fresh = cfg.max_depth, cfg.fresh_descent
        growth = 1.0 if cycles else cfg.cycle_growth
        while depth < max_depth and not clock.expired():
            e = self.evaluate(n, fresh=fresh)
            lo_b = max(float(_MAX(e.ql)), self.lower_at(n))
            up_b = min(float(nodes.upper[n]), float(_MAX(e.qu)))
            # a Bellman backup of valid upper values: record it now, so that a
            # belief met again on this path (a cycle of the belief graph, e.g.
            # an action that teaches nothing) is seen with its lowered bound
            nodes.upper[n] = up_b
            thresh = eps * gd ** (-depth)
            if up_b - lo_b <= thresh:
                break
            if depth > 0 and up_b <= max(up_t, lo_b + thresh) and (lo_b >= lo_t or up_b <= lo_t):
                break
            g = e.grid
            # successors this trial may enter: not the belief itself (an action
            # that teaches nothing), and a belief already passed only once the
            # threshold has grown by `cycle_growth` since (at a discount near 1
            # it hardly grows, and going round a cycle of the belief graph again
            # would only iterate the same bounds slowly)
            ok = g.ids != n
            idl = g.id_list
            if idl is None:
                idl = g.id_list = g.ids.tolist()
            back = list(map(last.get, idl, repeat(-1)))  # (last.get(c, -1) of each)
            self.charge(CALL * 30 + 150 * g.ids.size)
            if back and max(back) >= 0:  # (else every successor is new to this trial)
                back = np.array(back, dtype=np.int64)
                ok &= (back < 0) | (gd ** (depth + 1 - back) * growth <= 1.0)
            acts = g.kact
            open_q = np.where(np.bincount(acts[ok], minlength=k.A) > 0,
                              e.ql if by_lower else e.qu, -np.inf)
            a = int(open_q.argmax())
            if not math.isfinite(open_q[a]):
                break
            # (sel: the kept successors of a, cols: their columns, p: their
            # probabilities, acol: every column of a; formed once per grid and action)
            sel, cols, p, acol, _ = g.of_act(a)
            u = e.u_child[sel]
            lval = e.colmax[cols] / p
            nxt = thresh / gd
            score = np.where(ok[sel], p * (u - lval - nxt), -np.inf)
            j = int(score.argmax())
            if score[j] <= 0 and depth > 0:
                break
            # propagate the targets (SARSOP's L_{t+1}, U_{t+1})
            lo_p = max(lo_t, float(e.ql[a]))
            up_p = max(up_t, lo_b + thresh)
            # (Python floats: the same IEEE operations as numpy's scalars, with
            # overflow to inf and no warnings to silence)
            pj, rba = float(p[j]), float(g.rb[a])
            others_l = float(_SUM(e.colmax[acol])) - pj * float(lval[j])
            others_u = float(p @ u) - pj * float(u[j]) + float(g.rest[a])
            lo_t = (lo_p - rba - gd * others_l) / (gd * pj)
            up_t = (up_p - rba - gd * others_u) / (gd * pj)
            if not (math.isfinite(lo_t) and math.isfinite(up_t)):
                # a branch so unlikely that no finite target exists for it:
                # deeper samples there cannot move the bounds at the root
                break
            n = int(g.ids[sel[j]])
            path.append(n)
            depth += 1
            last[n] = depth
        for m in reversed(path):
            if m != root and self.clock.expired():
                break  # backups are valid in any order; the root's last
            self.backup(m)

    def polish(self, budget: float, phases: int = 8) -> None:
        """Controller phases after the gap has closed, while they raise the lower bound.

        The run stops when the upper bound meets the target, which on a small
        model can come while the lower bound still has a little to gain from
        policy iteration over the graph already built (4x3: stopped at
        1.88982 where C++ SARSOP reports 1.88988).  At most ``phases`` phases
        and ``budget`` seconds; each keeps the bounds certified as in the run.
        """
        t0 = self.clock.now()
        for _ in range(phases):
            if self.clock.expired() or self.clock.now() - t0 >= budget:
                return
            before = self.root_bounds()[0]
            self.graph_lower(self.cfg.graph_iters, self.cfg.graph_rounds)
            if self.root_bounds()[0] - before <= IMPROVE_TOL:
                return

    def report_close(self, bounds: tuple[float, float] | None = None) -> None:
        """Report the close of the gap at the moment a step closes it (once per solve).

        Called after each trial and each graph phase: the loop notices the close
        only at its top, after the phases and pruning still to come in that turn,
        so the report here is what the close's time is.  It charges nothing and
        changes nothing the solve computes (the bounds are read as
        :meth:`root_bounds` reads them, without its charge; ``bounds``: already
        read there); it only appends a progress report.  With several roots
        (``initial_observed``) only the loop's own reading is used.
        """
        if self._closed:
            return
        if bounds is None:
            if len(self.roots) > 1:
                return
            bounds = (float(self.root_val[: self.n_alpha].max()),
                      float(self.nodes.upper[self.root]))
        lo, up = bounds
        if up - lo <= self.cfg.gap:
            self._closed = True
            self.clock.report(lo, up, self.n_alpha, len(self.nodes), final=True)

    def run(self) -> SolveResult:
        cfg, clock = self.cfg, self.clock
        converged = rounding = False
        for r in self.roots:
            self.backup(r)
        t_trials, t_graph = 0.0, 0.0
        share = cfg.graph_share
        # root-gap shrinkage per second of the trials since the last graph phase and
        # of the last graph phases (smoothed), for `adaptive_share`
        gap_mark = None
        grate = trate = None
        n_trials = n_phase = idle_lower = 0
        stalled = 0  # trials in a row that added no belief and left the root's upper bound
        rate = [0.0, 0.0]  # root-gap shrinkage per second of each trial kind (smoothed)
        # root lower-bound gain per second of trials and of the controller phase
        lrate_trials, lrate_ctrl = 0.0, np.inf
        while True:
            lo, up = self.root_bounds()
            if up - lo <= cfg.gap:
                converged = True
                self.report_close((lo, up))
                break
            if self._solved_graph and up - lo <= 1e-9 * max(
                    1.0, abs(self.k.v_min), abs(self.k.v_max)):
                # every reachable belief is in the graph, solved exactly, and what
                # is left of the gap is of the bounds' rounding (about 1e-12 of the
                # values' size), which no trial removes (Tiger under --gap 1e-9:
                # 1.34e-9 left, it ran on for ever)
                rounding = True
                break
            if clock.expired():
                break
            if clock.due():
                clock.report(lo, up, self.n_alpha, len(self.nodes))
            ratios = cfg.trial_ratio if isinstance(cfg.trial_ratio, tuple) else (cfg.trial_ratio,)
            eps = max(cfg.gap, ratios[n_trials % len(ratios)] * (up - lo))
            n_trials += 1
            t0 = clock.now()
            # two kinds of trial: along the upper bound's actions (SARSOP/HSVI) and,
            # with `mixed_trials`, along the lower bound's (the policy's own beliefs);
            # the kind that has shrunk the root gap faster per second runs, the
            # other every fourth trial so that both rates stay measured
            kind = 0
            if cfg.mixed_trials:
                kind = int(rate[1] > rate[0])
                if n_trials % 4 == 0:
                    kind = 1 - kind
            n_nodes = len(self.nodes)
            self.trial(eps, by_lower=bool(kind), cycles=stalled >= cfg.stall_trials)
            self.report_close()
            self.maybe_prune()
            dt = clock.now() - t0
            t_trials += dt
            lo2, up2 = self.root_bounds()
            if stalled < cfg.stall_trials:  # (once reached, for the rest of the solve)
                stalled = stalled + 1 if len(self.nodes) == n_nodes and up2 == up else 0
            rate[kind] = 0.7 * rate[kind] + 0.3 * ((up - lo) - (up2 - lo2)) / max(dt, 1e-6)
            lrate_trials = 0.7 * lrate_trials + 0.3 * (lo2 - lo) / max(dt, 1e-6)
            room = clock.timeout is None or clock.elapsed + t_graph < clock.timeout
            if cfg.graph_iters and room and self.close_graph():
                self.report_close()
                continue
            if (cfg.graph_iters and t_graph * (1 - share) <= share * t_trials
                    and room):
                t0 = clock.now()
                g0 = up2 - lo2
                if gap_mark is not None:
                    r = (gap_mark - g0) / max(t_trials, 1e-9)
                    trate = r if trate is None else 0.5 * trate + 0.5 * r
                self.graph_upper(cfg.graph_iters, extra=0.5 * t_trials)
                self.report_close()
                n_phase += 1
                # the controller phase is skipped most of the time once it stops paying:
                # after four phases without gain, or (`adaptive_lower`) while it raises
                # the root's lower bound more slowly per second than the trials do;
                # it still runs every third phase so that its rate stays measured
                if cfg.adaptive_lower:
                    # (a phase that gained nothing waits for the third: when neither
                    # trials nor the controller raise the bound both rates are 0)
                    run_ctrl = ((idle_lower == 0 and lrate_ctrl >= lrate_trials)
                                or n_phase % 3 == 0)
                else:
                    run_ctrl = idle_lower < 4 or n_phase % 2 == 0
                # (also when the sweep has just closed the gap: the controller phase
                # is then a cheap last raise of the lower bound, 4x3: 1.88960 -> 1.88985)
                if run_ctrl:
                    before = self.root_bounds()[0]
                    t1 = clock.now()
                    self.graph_lower(cfg.graph_iters, cfg.graph_rounds)
                    self.report_close()
                    gain = self.root_bounds()[0] - before
                    idle_lower = 0 if gain > IMPROVE_TOL else idle_lower + 1
                    g_rate = gain / max(clock.now() - t1, 1e-6)
                    lrate_ctrl = g_rate if not np.isfinite(lrate_ctrl) else (
                        0.5 * lrate_ctrl + 0.5 * g_rate)
                self.maybe_prune()
                t_graph = clock.now() - t0
                t_trials = 0.0
                if cfg.adaptive_share:
                    lo3, up3 = self.root_bounds()
                    gap_mark = up3 - lo3
                    r = (g0 - gap_mark) / max(t_graph, 1e-9)
                    grate = r if grate is None else 0.5 * grate + 0.5 * r
                if cfg.adaptive_share and trate is not None:
                    # graph phases that shrink the root gap more slowly per second than
                    # the trials get down to half their share (their indirect gains,
                    # tighter values inside the graph, are not counted, hence the floor)
                    ratio = grate / trate if trate > 0 else 1.0
                    share = cfg.graph_share * min(1.0, max(cfg.share_floor, ratio))
        if converged and cfg.polish_share > 0 and cfg.graph_iters:
            lo, up = self.root_bounds()
            if up - lo > 0.1 * cfg.gap:  # (most small models close to U - L ~ 0)
                clock.report(lo, up, self.n_alpha, len(self.nodes), final=True)  # closed here
                self.polish(cfg.polish_share * clock.elapsed)
        # optional (only makes the policy smaller), so only within 2 % of the limit
        if clock.timeout is None or clock.elapsed + self.prune_time <= 1.02 * clock.timeout:
            self.prune(final=True)
        _, up = self.root_bounds()
        # the final lower bound as the policy computes it (one product over every vector)
        lo = self.final_lower()
        clock.report(lo, up, self.n_alpha, len(self.nodes), final=True)
        policy = self.k.policy(self.gamma[: self.n_alpha].copy(), self.acts[: self.n_alpha].copy())
        return SolveResult(
            policy=policy, lower=lo, upper=up, elapsed=clock.elapsed,
            n_alphas=self.n_alpha, n_beliefs=len(self.nodes), converged=converged,
            solver="sarsop", trace=tuple(clock.trace), clock=clock.kind, work=clock.work,
            stopped=("target gap reached" if converged else
                     "belief graph solved exactly: the gap left is rounding" if rounding
                     else "time limit"),
        )
