"""The dual-track dialog manager that augments its knowledge base (Algorithm 1).

The dissertation's chapter 6: a dialog POMDP over task x item x recipient
(+ ``term``) and its knowledge-track twin, which adds the value ``unknown``
to item and recipient, are both compiled from the same rules
(``kb/dialog``).  The manager keeps two beliefs, both uniform at the start:

* ``b`` over the dialog track, updated by every question and answer;
* ``b_plus`` over the knowledge track, updated only by confirming questions.

Each turn it checks, in this order,

1. the *augmentation trigger*: the unknown-item or unknown-recipient marginal
   of ``b_plus`` exceeds ``tau_b(|KB|)``, or the entropy-fluctuation counter
   ``delta`` exceeds ``Delta(|KB|)``; the manager then asks for the name of
   the more likely unknown, adds the entity to the KB
   (:func:`engine.kb_edit.add_entity`, which also adds it to the lexicon
   through ``word(R, recipient, R) :- recipient(R).``), regrows both models
   from the rules and replaces ``b`` by ``b_plus`` carried over to the new
   model (``unknown`` becomes the new name); ``b_plus`` and the fluctuation
   state start again;
2. *rewording*: when H(b) exceeds ``h`` it asks for the whole request again;
3. otherwise the policy's action for ``b``.

Algorithm 1 never says who asks the knowledge track's confirming questions
for the unknowns (``confirm(S,unknown)``: "is the recipient someone I don't
know?"), and under the dissertation's numbers the dialog policy asks no
confirmations at all, so b+ never moves.  With ``knowledge_confirmation``
``trigger`` or ``report`` (kb/dialog/manager.lp; the default is ``report``)
the dual track asks them: delta > Delta starts a *check* instead of
augmenting at once, and (``report``) sorts no check has cleared are checked
before the dialog track reports.  The answers move b+ (b is unchanged: the
answer is equally likely in every dialog-track state), the b+ test of step 1
augments, and a sort is cleared when the answers' likelihood ratio falls
below ``knowledge_rejection_ratio`` (a Wald sequential test); when every
open sort is cleared after delta > Delta, delta restarts.  ``algorithm1``
is Algorithm 1 as written.  The baselines never check.

|KB| is the number of states of the dialog POMDP (the original experiments'
17, 26, 37).  The thresholds' parameters and ``h`` are facts of
``kb/dialog/manager.lp``; nothing about the domain is a Python number.

The manager is a state machine driven from outside (a terminal session, a
simulated user, a test): :meth:`DualTrackManager.decide` says what to do
next, :meth:`DualTrackManager.observe` / :meth:`observe_request` /
:meth:`augment` feed the results back.
"""

from __future__ import annotations

import dataclasses
import math
import re
import warnings
import weakref
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from engine.belief import Belief, update
from engine.errors import EngineError, EngineWarning, KnowledgeError
from engine.model import POMDP

__all__ = [
    "UNKNOWN",
    "Decision",
    "DualTrackManager",
    "LookaheadPolicy",
    "ManagerSettings",
    "OnlinePolicy",
    "PolicyCache",
    "SizeSwitchPolicy",
    "belief_threshold",
    "entropy_fluctuates",
    "fluctuation_budget",
    "kb_root_size",
    "model_digest",
    "reword_threshold",
]

#: The value the knowledge track adds to item and recipient (kb/dialog/model.lp).
UNKNOWN = "unknown"
#: The sorts that can be augmented, in the order ties are broken.
AUGMENTABLE = ("recipient", "item")
#: When the dual track's knowledge track asks its confirming questions for the
#: unknowns (``knowledge_confirmation/1`` of kb/dialog/manager.lp).
VERIFICATIONS = ("algorithm1", "trigger", "report")

#: A policy: the dialog model and its belief -> an action index of the model.
Policy = Callable[[POMDP, Belief], int]


# --------------------------------------------------------------- thresholds
def kb_root_size(kb_size: int) -> int:
    """k = floor(sqrt(|KB|)), computed exactly (integer square root)."""
    if kb_size < 1:
        raise EngineError(f"the KB size must be at least 1, actual {kb_size}")
    return math.isqrt(kb_size)


def belief_threshold(kb_size: int, form: str = "dissertation") -> float:
    """tau_b(|KB|) = 1/(1+e^-k) - 1/k with k = floor(sqrt(|KB|)).

    ``form="code"`` gives the original PR 4 code's complement 1 - tau_b
    (sigma(-k) + 1/k), kept as an ablation.
    """
    k = kb_root_size(kb_size)
    tau = 1.0 / (1.0 + math.exp(-k)) - 1.0 / k
    if form == "dissertation":
        return tau
    if form == "code":
        return 1.0 - tau
    raise KnowledgeError(
        f"unknown belief_threshold_form `{form}`", hint="write `dissertation` or `code`"
    )


def fluctuation_budget(kb_size: int, offset: int = 0) -> int:
    """Delta(|KB|) = max(0, floor(sqrt(|KB|)) - offset) (offset 0: the dissertation)."""
    return max(0, kb_root_size(kb_size) - offset)


def _sign(x: float) -> int:
    # sign(0) = +1, as the original code's fluctuation test.
    return -1 if x < 0 else 1


def entropy_fluctuates(entropies: Iterable[float]) -> bool:
    """Whether the entropy changes direction over the last three beliefs.

    With the queue ``(H_{t-2}, H_{t-1}, H_t)`` the entropy fluctuates when
    sign(H_t - H_{t-1}) != sign(H_{t-1} - H_{t-2}), with sign(0) = +1.
    Fewer than three entropies never fluctuate.
    """
    h = list(entropies)[-3:]
    if len(h) < 3:
        return False
    return _sign(h[2] - h[1]) != _sign(h[1] - h[0])


def reword_threshold(x: int, coefficients: tuple[float, float, float]) -> float:
    """h(x) = A x^2 + B x + C (nats), x = items x recipients of the dialog track.

    The original code fitted the curve for 3 to 6 items and recipients
    (x = 9..36); with A < 0 it peaks at x* = -B / 2A (43.7 for the KB's
    coefficients) and falls below zero by x = 100, where every turn would
    re-ask the whole request.  A threshold on the entropy of a larger
    request space must not fall, so beyond its peak h is held at h(x*).
    """
    a, b, c = coefficients
    if a < 0:
        x = min(x, -b / (2 * a))
    return a * x * x + b * x + c


# ----------------------------------------------------------------- settings
def _kb_key(kb_root: Path) -> tuple[Any, ...]:
    """The files the model compiler reads for the KB folder, with their contents
    (a KB version): its ``.lp`` and ``.plog`` files and the ``kb/lib`` vocabulary."""
    from engine.knowledge import load_kb

    kb = load_kb(kb_root, include_lib=True)
    return tuple((str(p), p.read_bytes()) for p in (*kb.lp_files, *kb.plog_files))


def _number(symbol: Any, what: str) -> float:
    text = symbol.string if symbol.type.name == "String" else str(symbol)
    try:
        return float(Fraction(text))
    except (ValueError, ZeroDivisionError):
        raise KnowledgeError(
            f"cannot read `{text}` in `{what}` as a number",
            hint='write an exact decimal or rational as a string ("0.85", "17/20")',
        ) from None


@dataclass(frozen=True)
class AnswerWords:
    """The words that shape an answer's reading, read from the KB (``manager.lp``).

    Attributes
    ----------
    negations
        ``negation/1``: words that negate what follows ("don't" is tokenized
        ``don t``; the KB's polar no words -- "no, it is for bob" -- answer,
        they do not negate).
    doubts
        ``doubt/1``: words of an uncertain answer ("I don't know", "no idea").
    doubts_after_negation
        ``doubt_after_negation/1``: words uncertain only after a negation ("I
        don't know", but "yes I know"; "not sure", but "sure").
    intensifiers
        ``intensifier/1``: words that only strengthen a negation ("absolutely
        not", "not at all").
    never_names
        ``never_name/1``: further words never proposed as a name (the four sets
        above never are either: "I do not know" gives no name ``know``).
    max_name_words
        ``max_name_words/1``: the longest name learned from several words
        ("Nate Smith" -> ``nate_smith``).
    max_name_letters
        ``max_name_letters/1``: the longest name learned, in characters of the
        constant written (words joined with ``_``); an answer of 200000
        letters was learned as one name (QA 20).

    A KB states all seven (``max_name_words/1`` and ``max_name_letters/1``
    exactly once, the sets may be empty); the defaults, for a
    :class:`~domains.dialog.language.Lexicon` built without a KB, read no
    negation or doubt and learn one-word names of at most 40 letters.
    """

    negations: frozenset[str] = frozenset()
    doubts: frozenset[str] = frozenset()
    doubts_after_negation: frozenset[str] = frozenset()
    intensifiers: frozenset[str] = frozenset()
    never_names: frozenset[str] = frozenset()
    max_name_words: int = 1
    max_name_letters: int = 40

    @property
    def not_names(self) -> frozenset[str]:
        """Every word never proposed as a name."""
        return (self.negations | self.doubts | self.doubts_after_negation
                | self.intensifiers | self.never_names)


@dataclass(frozen=True)
class ManagerSettings:
    """The manager's parameters, read from the KB (``manager.lp``).

    Attributes
    ----------
    threshold_form
        ``dissertation`` or ``code`` (see :func:`belief_threshold`).
    fluctuation_offset
        Delta(|KB|) = max(0, k - offset).
    window
        Number of beliefs in the entropy-fluctuation queue.
    reword
        Coefficients (A, B, C) of h(x) = A x^2 + B x + C.
    max_turns
        The dialog reports its most likely request after this many turns.
    fixed_turns
        The fixed-N baseline augments after this many turns.
    lexicon
        ``(word, sort, entity)`` triples of ``word/3``.
    fillers
        Words that are never a name (``filler/1``).
    answer_words
        The negation, doubt and name words of answers
        (:class:`~domains.dialog.language.AnswerWords`: ``negation/1``,
        ``doubt/1``, ``doubt_after_negation/1``, ``intensifier/1``,
        ``never_name/1``, ``max_name_words/1``, ``max_name_letters/1``).
    trigger
        Which test starts augmentation: ``dual`` (the dissertation: b+ or EF),
        ``belief`` (Baseline I: b+ only), ``fluctuation`` (Baseline II: EF
        only) or ``fixed`` (after ``fixed_turns`` turns).  An agent's choice,
        not a KB fact.
    verification
        ``knowledge_confirmation/1`` of the KB: when the ``dual`` trigger's
        knowledge track asks its own confirming questions for the unknowns
        ("is the recipient someone I don't know?").  ``algorithm1`` never
        (Algorithm 1 as written: delta > Delta augments at once);
        ``trigger``: delta > Delta starts a check instead, and the b+ test
        decides; ``report``: also before a report, for the sorts not yet
        cleared in this dialog (see :meth:`DualTrackManager.decide`).
    rejection_ratio
        ``knowledge_rejection_ratio/1``: a check clears a sort when the
        likelihood ratio of its answers (the odds of the sort's unknown
        marginal of b+ now, over the odds when the check began) falls below
        this ratio.
    """

    threshold_form: str
    fluctuation_offset: int
    window: int
    reword: tuple[float, float, float]
    max_turns: int
    lexicon: tuple[tuple[str, str, str], ...]
    fillers: frozenset[str]
    fixed_turns: int = 8
    answer_words: AnswerWords = AnswerWords()
    trigger: str = "dual"
    verification: str = "algorithm1"
    rejection_ratio: float = 0.0

    @classmethod
    def from_kb(cls, kb_root: str | Path) -> ManagerSettings:
        """Read the settings and the lexicon from the KB folder's files.

        Memoised on the contents of the folder's ASP files.
        """
        key = _kb_key(Path(kb_root))
        if key not in _SETTINGS:
            _SETTINGS[key] = cls._read(kb_root)
        return _SETTINGS[key]

    @classmethod
    def _read(cls, kb_root: str | Path) -> ManagerSettings:
        from engine.knowledge import load_kb

        knowledge = load_kb(kb_root, include_lib=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", EngineWarning)
            program = knowledge.asp()
            program.ground()

            def one(pattern: str, names: tuple[str, ...]) -> dict[str, Any]:
                rows = program.query(pattern)
                if len(rows) != 1:
                    found = "none" if not rows else f"{len(rows)}"
                    raise KnowledgeError(
                        f"the dialog manager needs exactly one `{pattern}` fact in "
                        f"{knowledge.root}, found {found}",
                        hint="see kb/dialog/manager.lp",
                    )
                return {n: rows[0][n] for n in names}

            settings = ("belief_threshold_form(F)", "fluctuation_offset(N)", "max_turns(N)")
            if not any(program.query(p) for p in settings):
                # (one missing fact was named, as if the rest of the folder were a dialog KB)
                raise KnowledgeError(
                    f"{knowledge.root} is not a dialog knowledge base: it has none of the "
                    "dialog manager's settings (belief_threshold_form/1, fluctuation_offset/1, "
                    "max_turns/1, ... of kb/dialog/manager.lp)",
                    hint="give a copy of kb/dialog, or leave the folder out for the shipped one",
                )
            form = one("belief_threshold_form(F)", ("F",))["F"].name
            offset = one("fluctuation_offset(N)", ("N",))["N"].number
            window = one("fluctuation_window(N)", ("N",))["N"].number
            row = one("reword_entropy(A, B, C)", ("A", "B", "C"))
            reword = tuple(_number(row[n], "reword_entropy") for n in ("A", "B", "C"))
            max_turns = one("max_turns(N)", ("N",))["N"].number
            fixed_turns = one("fixed_augmentation_turns(N)", ("N",))["N"].number
            lexicon = tuple(
                (str(r["W"]), str(r["S"]), str(r["E"]))
                for r in program.query("word(W, S, E)")
            )
            fillers = frozenset(str(r["W"]) for r in program.query("filler(W)"))
            answer_words = _answer_words(program, knowledge.root, one)
            verification = one("knowledge_confirmation(F)", ("F",))["F"].name
            ratio = _number(
                one("knowledge_rejection_ratio(R)", ("R",))["R"],
                "knowledge_rejection_ratio",
            )
        if verification not in VERIFICATIONS:
            raise KnowledgeError(
                f"unknown knowledge_confirmation `{verification}`",
                hint="write one of " + ", ".join(VERIFICATIONS),
            )
        if not 0.0 < ratio < 1.0:
            raise KnowledgeError(
                f"knowledge_rejection_ratio must be in (0, 1), actual {ratio}"
            )
        if window < 3:
            raise KnowledgeError(
                f"fluctuation_window must be at least 3, actual {window}"
            )
        belief_threshold(1, form)  # validates the form
        return cls(
            form, offset, window, reword, max_turns, lexicon, fillers, fixed_turns,
            answer_words, verification=verification, rejection_ratio=ratio,
        )  # type: ignore[arg-type]


#: A word an answer can contain (what domains.dialog.language.tokens hears).
_HEARD_WORD = re.compile(r"[a-z][a-z0-9_]*")


def _answer_words(program: Any, root: Path, one: Callable[..., dict[str, Any]]) -> AnswerWords:
    """The KB's answer words (:class:`AnswerWords`), each a word the tokenizer
    can hear (a lower-case token), ``max_name_words`` and ``max_name_letters``
    whole numbers >= 1."""
    from clingo import SymbolType

    def words(predicate: str) -> frozenset[str]:
        found = set()
        for row in program.query(f"{predicate}(W)"):
            symbol = row["W"]
            word = symbol.string if symbol.type == SymbolType.String else str(symbol)
            if not _HEARD_WORD.fullmatch(word):
                raise KnowledgeError(
                    f"`{predicate}({symbol})` in {root} is a word no answer can contain: "
                    "answers are heard as lower-case words of letters, digits and _, "
                    "starting with a letter",
                    hint="write it in lower case, as it is heard (\"don't\" is heard "
                    "as the two words don and t)",
                )
            found.add(word)
        return frozenset(found)

    def at_least_one(predicate: str) -> int:
        value = one(f"{predicate}(N)", ("N",))["N"]
        if value.type != SymbolType.Number or value.number < 1:
            raise KnowledgeError(
                f"{predicate} must be a whole number of at least 1, actual {value} (in {root})"
            )
        return int(value.number)

    return AnswerWords(
        negations=words("negation"),
        doubts=words("doubt"),
        doubts_after_negation=words("doubt_after_negation"),
        intensifiers=words("intensifier"),
        never_names=words("never_name"),
        max_name_words=at_least_one("max_name_words"),
        max_name_letters=at_least_one("max_name_letters"),
    )


_SETTINGS: dict[tuple[Any, ...], ManagerSettings] = {}


# ------------------------------------------------------------------ policies
_DIGESTS: weakref.WeakKeyDictionary[POMDP, str] = weakref.WeakKeyDictionary()


def model_digest(model: POMDP) -> str:
    """:meth:`POMDP.problem_digest` (dynamics, initial belief, observable
    factors: what a solve depends on), computed once per model object.

    Models are immutable and the manager asks for a policy every turn;
    hashing every matrix each time was most of a simulated dialog's run time.
    """
    digest = _DIGESTS.get(model)
    if digest is None:
        digest = _DIGESTS[model] = model.problem_digest()
    return digest


class PolicyCache:
    """Policies per KB version, keyed by :meth:`engine.model.POMDP.problem_digest`.

    Parameters
    ----------
    solver, timeout, gap, seed, clock
        Passed to :func:`planners.solvers.solve`; ``clock="work"`` (what the
        experiments and ``kbsdm dialog`` use, :data:`domains.SOLVE_CLOCK`)
        makes a solve cut by ``timeout`` deterministic (same seed, same
        policy, same dialog); the wall clock (default) bounds the seconds
        waited instead.
    folder
        Optional folder for policy files shared between runs, named by
        :func:`planners.policy_files.cache_name` (the model's digest and the
        solve's settings: another budget or solver solves again).
    """

    def __init__(
        self,
        solver: str = "sarsop",
        *,
        timeout: float | None = 10.0,
        gap: float = 1e-2,
        seed: int | None = 0,
        folder: str | Path | None = None,
        clock: str = "wall",
    ) -> None:
        self.solver = solver
        self.clock = clock
        self.timeout = timeout
        self.gap = gap
        self.seed = seed
        self.folder = Path(folder) if folder is not None else None
        self._policies: dict[str, Any] = {}
        self.solves = 0
        #: digest -> (states, lower, upper, seconds) of each solve in this cache
        self.stats: dict[str, tuple[int, float, float, float]] = {}

    def policy(self, model: POMDP) -> Any:
        """The cached policy of ``model``, solved (or read from disk) on first use."""
        digest = model_digest(model)
        if digest in self._policies:
            return self._policies[digest]
        from planners.policy_files import cache_name, load_policy, save_policy

        name = cache_name(digest, solver=self.solver, clock=self.clock, timeout=self.timeout,
                          gap=self.gap, seed=self.seed)
        path = self.folder / name if self.folder is not None else None
        policy = None
        if path is not None and path.exists():
            try:
                policy = load_policy(path, model)
            except EngineError:
                policy = None
        if policy is None:
            policy = self.solve(model).policy
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                save_policy(path, policy, model)
        self._policies[digest] = policy
        return policy

    def solve(self, model: POMDP) -> Any:
        """Solve ``model`` with this cache's settings, without reading its folder.

        The policy is kept for :meth:`policy` and the solve's bounds and time
        in :attr:`stats` (``kbsdm experiment dialog --models`` reports them
        also where the folder holds the policy already); returns the
        :class:`~planners.solvers.base.SolveResult`.
        """
        from planners.solvers import solve

        result = solve(
            model, self.solver, timeout=self.timeout, gap=self.gap, seed=self.seed,
            clock=self.clock,
        )
        digest = model_digest(model)
        self.solves += 1
        self.stats[digest] = (
            model.n_states, float(result.lower), float(result.upper), float(result.elapsed),
        )
        self._policies[digest] = result.policy
        return result

    def __call__(self, model: POMDP, belief: Belief) -> int:
        return int(self.policy(model).action(belief.p))

    def merge(self, other: PolicyCache) -> None:
        """Take the policies and solve statistics of ``other`` (a copy that ran elsewhere).

        The experiments run a copy of one cache per worker process
        (:func:`domains.dialog.experiment.run` with ``jobs``); merging the
        copies back gives the caller every policy and every solve's bounds.
        """
        self._policies.update(other._policies)
        self.stats.update(other.stats)
        self.solves += other.solves


class OnlinePolicy:
    """POMCP from the current belief (the online planner), one planner per KB version.

    Each call searches afresh from the manager's exact belief (the manager,
    not the planner, owns the belief: it is replaced on augmentation); the
    root's particles are drawn from it.  New nodes are valued with Q_MDP,
    which keeps the search short at discount 0.999, and the UCB constant is
    small (with the reward range, 80, the question branches' means are
    dominated by exploratory wrong reports).

    Reports end the dialog, so a report's value at the belief is exactly
    ``b . R[a]``: the root compares the best report so valued with the
    search's best question.  Inside the search only the ``reports`` reports
    most likely right at the root belief are tried, the same set in every
    state: with all n x n reports (100 at 10 x 10) a search of a thousand
    simulations spends itself on wrong reports and values every question by
    their losses.
    """

    def __init__(
        self,
        n_simulations: int = 1000,
        *,
        max_depth: int = 25,
        exploration: float = 2.0,
        reports: int = 3,
        seed: int = 0,
    ) -> None:
        self.n_simulations = n_simulations
        self.max_depth = max_depth
        self.exploration = exploration
        self.reports = reports
        self.seed = seed
        self._planners: dict[str, Any] = {}
        self._calls = 0

    def _planner(self, model: POMDP) -> tuple[Any, Any]:
        from planners.solvers import qmdp_values
        from planners.solvers.base import Kernel
        from planners.solvers.pomcp import POMCP, ExplicitSimulator

        digest = model_digest(model)
        entry = self._planners.get(digest)
        if entry is None:
            ending = _ending_actions(model)
            leaf = qmdp_values(Kernel(model)).max(axis=0)

            class Pruned(ExplicitSimulator):
                allowed: tuple[int, ...] = ()

                def legal_actions(self, s: int) -> tuple[int, ...]:
                    return self.allowed

            sim = Pruned(model)
            planner = POMCP(
                sim,
                n_simulations=self.n_simulations,
                leaf=lambda s: float(leaf[s]),
                max_depth=self.max_depth,
                exploration=self.exploration,
                seed=self.seed,
            )
            entry = self._planners[digest] = (planner, sim, ending)
        return entry

    def __call__(self, model: POMDP, belief: Belief) -> int:
        planner, sim, ending = self._planner(model)
        self._calls += 1
        rng = np.random.default_rng([self.seed, self._calls])
        reports = np.flatnonzero(ending)
        exact = model.R[reports] @ belief.p
        top = reports[np.argsort(-exact, kind="stable")[: self.reports]]
        sim.allowed = tuple(int(a) for a in np.flatnonzero(~ending)) + tuple(
            int(a) for a in top
        )
        if len(sim.allowed) == len(top):  # nothing but reports
            return int(top[0])
        particles = rng.choice(model.n_states, size=planner.n_particles, p=belief.p)
        planner.reset([int(s) for s in particles], seed=self.seed + self._calls)
        planner.act()
        questions = {
            a: q
            for a, (q, n) in planner.action_values().items()
            if n > 0 and not ending[a]
        }
        best_report = int(top[0])
        if not questions:
            return best_report
        ask = max(questions, key=questions.__getitem__)
        return best_report if float(exact.max()) >= questions[ask] else ask


def _ending_actions(model: POMDP) -> np.ndarray:
    """Actions that end the episode from every live state (the reports)."""
    live = ~model.terminal
    term = model.terminal.astype(float)
    return np.array(
        [
            bool(np.allclose((model.T[a] @ term)[live], 1.0))
            for a in range(model.n_actions)
        ]
    )


def _dense(m: Any) -> np.ndarray:
    return np.asarray(m.toarray() if hasattr(m, "toarray") else m, dtype=np.float64)


class LookaheadPolicy:
    """Expectimax over questions with exact Bayes updates (the online planner).

    The dialog track's belief is small and exact, so instead of sampling
    (:class:`OnlinePolicy`) this planner enumerates: the value of a belief
    ``b`` at depth ``d`` is

        V_d(b) = max( max_r b . R[r],
                      max_q b . R[q] + discount * sum_o Pr(o | b, q) V_{d-1}(b^{q,o}) )

    over the reports ``r`` (actions that end the dialog, valued exactly) and
    the questions ``q``, with ``b^{q,o}`` the exact posterior.  The leaf
    ``V_0`` is ``leaf``:

    * ``"report"`` (default): the best report at the leaf belief, the value
      of stopping there -- a lower bound on the optimal value, so the
      planner asks only while ``depth`` more questions are expected to pay
      for themselves;
    * ``"qmdp"``: the Q_MDP upper bound (every state's value as if it were
      known), the optimistic leaf that makes :class:`OnlinePolicy` ask long;
    * ``"offline"``: the larger of the best report and an offline solve's
      lower bound (the alpha vectors of ``offline.policy(model)``, e.g. a
      :class:`PolicyCache`) -- still a lower bound, tighter where the solve
      certified more than reporting at once.

    Both terms are linear in ``b``, so the recursion runs on unnormalised
    beliefs (``V(c b) = c V(b)``) and a level of the tree is one batch of
    matrix products.  ``width`` None (the default) expands every question
    at every node; a number expands below the root only the ``width``
    questions with the best one-step value at the root (the same set at
    every inner node), which makes depth 3 cheap at 10 x 10 requests but
    prunes questions that pay only after another one: with width 8 the
    planner stopped early (docs/experiments/dialog.md, section 4.2).
    """

    def __init__(
        self,
        depth: int = 2,
        *,
        leaf: str = "report",
        width: int | None = None,
        offline: Any = None,
    ) -> None:
        if depth < 1:
            raise EngineError(f"the lookahead depth must be at least 1, actual {depth}")
        if leaf not in ("report", "qmdp", "offline"):
            raise EngineError(
                f"unknown lookahead leaf `{leaf}`", hint="use report, qmdp or offline"
            )
        if leaf == "offline" and offline is None:
            raise EngineError(
                "the offline leaf needs an offline planner (offline=PolicyCache(...))"
            )
        self.offline = offline
        if width is not None and width < 1:
            raise EngineError(f"the lookahead width must be at least 1, actual {width}")
        self.depth = depth
        self.leaf = leaf
        self.width = width
        self._models: dict[str, Any] = {}

    def _prepare(self, model: POMDP) -> dict[str, Any]:
        digest = model_digest(model)
        entry = self._models.get(digest)
        if entry is None:
            ending = _ending_actions(model)
            questions = []
            for a in np.flatnonzero(~ending):
                t = _dense(model.T[a])
                z = _dense(model.Z[a])
                cols = np.flatnonzero(z.sum(axis=0) > 0)
                identity = bool(np.array_equal(t, np.eye(model.n_states)))
                questions.append((int(a), None if identity else t, z[:, cols].T))
            entry = {
                "reports": np.flatnonzero(ending),
                "report_R": np.asarray(model.R[ending], dtype=np.float64),
                "questions": questions,
                "R": np.asarray(model.R, dtype=np.float64),
                "discount": float(model.discount),
            }
            if self.leaf == "qmdp":
                from planners.solvers import qmdp_values
                from planners.solvers.base import Kernel

                entry["Q"] = qmdp_values(Kernel(model))
            elif self.leaf == "offline":
                alphas = np.asarray(self.offline.policy(model).alphas, dtype=np.float64)
                entry["Q"] = np.vstack([entry["report_R"], alphas])
            self._models[digest] = entry
        return entry

    def _leaf(self, entry: dict[str, Any], B: np.ndarray) -> np.ndarray:
        if self.leaf != "report":
            return (B @ entry["Q"].T).max(axis=1)
        return (B @ entry["report_R"].T).max(axis=1)

    def _question_values(
        self,
        entry: dict[str, Any],
        B: np.ndarray,
        depth: int,
        questions: list[tuple[int, Any, np.ndarray]],
        inner: list[tuple[int, Any, np.ndarray]],
    ) -> np.ndarray:
        """(N, len(questions)): question values at the (unnormalised) rows of B."""
        children, sizes = [], []
        for _, t, zt in questions:
            reached = B if t is None else B @ t
            children.append(reached[:, None, :] * zt[None, :, :])
            sizes.append(zt.shape[0])
        n = B.shape[0]
        stacked = np.concatenate(children, axis=1).reshape(-1, B.shape[1])
        future = self._value(entry, stacked, depth - 1, inner).reshape(n, -1)
        bounds = np.cumsum([0, *sizes])
        sums = np.add.reduceat(future, bounds[:-1], axis=1)
        R = entry["R"][[q for q, _, _ in questions]]
        return B @ R.T + entry["discount"] * sums

    def _value(
        self,
        entry: dict[str, Any],
        B: np.ndarray,
        depth: int,
        inner: list[tuple[int, Any, np.ndarray]],
    ) -> np.ndarray:
        if depth == 0:
            return self._leaf(entry, B)
        stop = (B @ entry["report_R"].T).max(axis=1)
        if not inner:
            return stop
        q = self._question_values(entry, B, depth, inner, inner)
        return np.maximum(stop, q.max(axis=1))

    def action_values(self, model: POMDP, belief: Belief) -> dict[int, float]:
        """Action index -> lookahead value at ``belief`` (reports: exactly b . R)."""
        entry = self._prepare(model)
        b = np.asarray(belief.p, dtype=np.float64)[None, :]
        values = {
            int(r): float(v)
            for r, v in zip(entry["reports"], (b @ entry["report_R"].T)[0], strict=True)
        }
        questions = entry["questions"]
        if not questions:
            return values
        inner = questions
        if self.depth > 1 and self.width is not None and len(questions) > self.width:
            one = self._question_values(entry, b, 1, questions, [])[0]
            keep = np.argsort(-one, kind="stable")[: self.width]
            inner = [questions[i] for i in sorted(keep)]
        q = self._question_values(entry, b, self.depth, questions, inner)[0]
        values.update({a: float(v) for (a, _, _), v in zip(questions, q, strict=True)})
        return values

    def __call__(self, model: POMDP, belief: Belief) -> int:
        values = self.action_values(model, belief)
        # Highest value; ties go to the lowest action index (deterministic).
        return max(sorted(values), key=values.__getitem__)


class SizeSwitchPolicy:
    """The offline policy for small models, the online planner beyond.

    Offline solving at discount 0.999 takes minutes per KB version once the
    dialog model has a hundred states; from ``max_offline_states`` states on
    the manager plans online (:class:`OnlinePolicy`) instead.
    """

    def __init__(
        self, offline: Policy, online: Policy, max_offline_states: int
    ) -> None:
        self.offline = offline
        self.online = online
        self.max_offline_states = max_offline_states

    def __call__(self, model: POMDP, belief: Belief) -> int:
        if model.n_states <= self.max_offline_states:
            return self.offline(model, belief)
        return self.online(model, belief)


# ------------------------------------------------------------------- manager
@dataclass(frozen=True)
class Decision:
    """What the manager does next.

    ``kind`` is ``reword`` (ask for the whole request), ``augment`` (ask the
    name of the unknown ``sort``), ``act`` (the policy's ``action`` label: an
    ``ask``, ``confirm`` or ``report``; or the knowledge track's
    ``confirm(S,unknown)``, with ``sort`` S) or ``report`` at the turn limit.
    """

    kind: str
    action: str | None = None
    sort: str | None = None


def _is_unknown_check(action: str) -> str | None:
    """S for the knowledge track's ``confirm(S,unknown)``, else None."""
    for sort in AUGMENTABLE:
        if action == f"confirm({sort},{UNKNOWN})":
            return sort
    return None


_MODELS: dict[tuple[Any, ...], POMDP] = {}
_MODEL_CACHE_SIZE = 64


def _compile(kb_root: Path, track: str | None) -> POMDP:
    """Compile the KB (memoised on its files' contents: regrowing is cheap in loops)."""
    from engine.compile import compile_kb

    key = (_kb_key(kb_root), track)
    model = _MODELS.get(key)
    if model is None:
        params = {"track": track} if track else None
        model = compile_kb(kb_root, params=params)
        if len(_MODELS) >= _MODEL_CACHE_SIZE:
            _MODELS.pop(next(iter(_MODELS)))
        _MODELS[key] = model
    return model


class DualTrackManager:
    """Algorithm 1 over the dialog KB folder ``kb_root``.

    Parameters
    ----------
    kb_root
        The KB folder; augmentation writes ``kb_root/learned.lp``.
    policy
        ``policy(model, belief) -> action index``; a :class:`PolicyCache`
        (SARSOP, cached per KB version) when omitted.
    settings
        Read from the KB when omitted.
    """

    def __init__(
        self,
        kb_root: str | Path,
        policy: Policy | None = None,
        settings: ManagerSettings | None = None,
    ) -> None:
        self.kb_root = Path(kb_root)
        self.policy: Policy = policy if policy is not None else PolicyCache()
        self.settings = (
            settings if settings is not None else ManagerSettings.from_kb(self.kb_root)
        )
        self.turn = 0
        self.learned: list[tuple[str, str]] = []
        self.augmented: list[str] = []
        self.history: list[tuple[str, str]] = []
        self._grow()
        self.b = Belief.initial(self.model)
        self._restart_knowledge_track()

    # -- models -------------------------------------------------------------
    def _grow(self) -> None:
        self.model = _compile(self.kb_root, None)
        self.plus = _compile(self.kb_root, "knowledge")

    def _restart_knowledge_track(self) -> None:
        self.b_plus = Belief.initial(self.plus)
        self._restart_fluctuation()
        #: sorts the knowledge track's check cleared since b+ (re)started
        self.cleared: set[str] = set()

    def _restart_fluctuation(self) -> None:
        self.entropies: deque[float] = deque(
            [self.b.entropy()], maxlen=self.settings.window
        )
        self.delta = 0
        #: sort -> odds of its unknown marginal of b+ when the running check began
        self._check_start: dict[str, float] = {}
        #: sorts cleared in the running check (started by delta > Delta)
        self._check_cleared: set[str] = set()

    @property
    def kb_size(self) -> int:
        """|KB|: the number of states of the dialog POMDP."""
        return self.model.n_states

    @property
    def tau_b(self) -> float:
        return belief_threshold(self.kb_size, self.settings.threshold_form)

    @property
    def budget(self) -> int:
        """Delta(|KB|)."""
        return fluctuation_budget(self.kb_size, self.settings.fluctuation_offset)

    @property
    def h(self) -> float:
        """The rewording threshold h for the current dialog track."""
        space = self.model.states
        x = len(space.factor("item").values) * len(space.factor("recipient").values)
        return reword_threshold(x, self.settings.reword)

    def values(self, factor: str) -> tuple[str, ...]:
        """The values of ``factor`` in the dialog track."""
        return tuple(self.model.states.factor(factor).values)

    # -- beliefs ------------------------------------------------------------
    def unknown_marginals(self) -> dict[str, float]:
        """Pr(sort = unknown) under b+ for the augmentable sorts."""
        return {s: self.b_plus.marginal(s)[UNKNOWN] for s in AUGMENTABLE}

    def entropy(self) -> float:
        """H(b) of the dialog-track belief, in nats."""
        return self.b.entropy()

    def _update(self, action: str, observation: str) -> None:
        m = self.model
        if action in m.actions.labels:
            self.b = update(
                m, self.b, m.actions.index(action), m.observations.index(observation)
            )
        elif not _is_unknown_check(action):
            raise EngineError(
                f"`{action}` is an action of neither track",
                hint="the dialog track's actions, or confirm(item|recipient,unknown)",
            )
        # else: a knowledge-track question about an unknown.  Every state of the
        # dialog track has that sort known, so the answer has the same
        # likelihood in all of them and Bayes leaves b as it is.
        if action.startswith("confirm("):
            p = self.plus
            self.b_plus = update(
                p,
                self.b_plus,
                p.actions.index(action),
                p.observations.index(observation),
            )
        self.history.append((action, observation))

    def _end_turn(self) -> None:
        self.turn += 1
        self.entropies.append(self.b.entropy())
        if entropy_fluctuates(self.entropies):
            self.delta += 1

    def observe(self, action: str, observation: str) -> None:
        """One turn: the question ``action`` was answered with ``observation``.

        ``b`` is updated; ``b_plus`` only after a confirming question.
        """
        check = _is_unknown_check(action)
        if check is not None and check not in self._check_start:
            self._check_start[check] = self._unknown_odds(check)
        self._update(action, observation)
        self._end_turn()
        if check is not None:
            ratio = self._unknown_odds(check) / self._check_start[check]
            if ratio < self.settings.rejection_ratio:
                # The answers say the sort is known: the check clears it.
                del self._check_start[check]
                self.cleared.add(check)
                self._check_cleared.add(check)
            pending = self._pending_checks(self._check_cleared)
            if self.delta > self.budget and not pending:
                # Every open sort cleared: a false alarm of the entropy
                # trigger; the fluctuation count starts again (b+ keeps what
                # the answers said).
                self._restart_fluctuation()

    def observe_request(self, heard: Mapping[str, str]) -> None:
        """One turn: the whole request was (re)stated; ``heard`` maps factor -> value.

        Each part updates ``b`` as the answer to ``ask(factor)``; ``b_plus``
        is not updated (wh-answers never reach the knowledge track).
        """
        for factor, value in heard.items():
            self._update(f"ask({factor})", f"heard({factor},{value})")
        self._end_turn()

    # -- decisions ----------------------------------------------------------
    def augmentation_due(self) -> str | None:
        """The sort to augment now, or None.

        Fires when an unknown marginal of b+ exceeds tau_b or delta exceeds
        Delta (for the ``dual`` trigger; see :class:`ManagerSettings`); the
        sort is the one whose unknown is more likely.  Each sort is augmented
        at most once per dialog: once named, the entity is known.
        """
        open_sorts = [s for s in AUGMENTABLE if s not in self.augmented]
        if not open_sorts:
            return None
        marginals = self.unknown_marginals()
        belief = max(marginals[s] for s in open_sorts) > self.tau_b
        fluctuation = self.delta > self.budget
        trigger = self.settings.trigger
        if trigger == "dual" and self._checks:
            # delta > Delta starts the knowledge track's check (decide); only
            # the b+ test, which the check's answers move, augments.
            fired = belief
        elif trigger == "dual":
            fired = belief or fluctuation
        elif trigger == "belief":
            fired = belief
        elif trigger == "fluctuation":
            fired = fluctuation
        elif trigger == "fixed":
            fired = not self.augmented and self.turn >= self.settings.fixed_turns
        else:
            raise EngineError(
                f"unknown augmentation trigger `{trigger}`",
                hint="use dual, belief, fluctuation or fixed",
            )
        return max(open_sorts, key=lambda s: marginals[s]) if fired else None

    def decide(self) -> Decision:
        """The next step of Algorithm 1 (see the module docstring)."""
        if self.turn >= self.settings.max_turns:
            return Decision("report", self.most_likely_report())
        sort = self.augmentation_due()
        if sort is not None:
            return Decision("augment", sort=sort)
        check = self.check_due()
        if check is not None:
            return Decision("act", check, sort=_is_unknown_check(check))
        if self.entropy() > self.h:
            return Decision("reword")
        action = self.model.actions.label(self.policy(self.model, self.b))
        if action.startswith("report(") and self.settings.verification == "report":
            pending = self._pending_checks(self.cleared)
            if pending:
                check = f"confirm({pending[0]},{UNKNOWN})"
                return Decision("act", check, sort=pending[0])
        return Decision("act", action)

    # -- the knowledge track's checks ---------------------------------------
    @property
    def _checks(self) -> bool:
        """Whether the knowledge track asks its own questions (dual trigger only)."""
        s = self.settings
        return s.trigger == "dual" and s.verification != "algorithm1"

    def _unknown_odds(self, sort: str) -> float:
        p = self.b_plus.marginal(sort)[UNKNOWN]
        return p / (1.0 - p) if p < 1.0 else math.inf

    def _pending_checks(self, cleared: set[str]) -> list[str]:
        """Open sorts not in ``cleared``, likelier unknown first (ties: AUGMENTABLE)."""
        if not self._checks:
            return []
        marginals = self.unknown_marginals()
        done = cleared | set(self.augmented)
        pending = [s for s in AUGMENTABLE if s not in done]
        return sorted(pending, key=lambda s: -marginals[s])

    def check_due(self) -> str | None:
        """The knowledge track's question while a check started by delta > Delta runs.

        ``confirm(S,unknown)`` ("is the recipient someone I don't know?") for
        the open sort with the likelier unknown that the check has not yet
        cleared; None when no check runs.  The answer moves b+ (a confirming
        question, as Algorithm 1 requires): the b+ test augments when the
        marginal exceeds tau_b, the check clears the sort when the answers'
        likelihood ratio falls below ``rejection_ratio``, and when every open
        sort is cleared the fluctuation count restarts.
        """
        if not self._checks or self.delta <= self.budget:
            return None
        pending = self._pending_checks(self._check_cleared)
        return f"confirm({pending[0]},{UNKNOWN})" if pending else None

    def most_likely_report(self) -> str:
        """``report(T,I,R)`` of the most likely request under b."""
        state = self.model.states.assignment(int(np.argmax(self.b.p)))
        return f"report({state['task']},{state['item']},{state['recipient']})"

    # -- augmentation -------------------------------------------------------
    def augment(self, sort: str, name: str) -> bool:
        """Add ``sort(name)`` to the KB, regrow both models, b <- b+ carried over.

        Returns True when the entity is new (False: the KB already had it,
        and ``unknown`` is merged into it).
        """
        from engine.kb_edit import add_entity

        if sort not in AUGMENTABLE:
            raise EngineError(
                f"cannot augment sort `{sort}`; expected one of {AUGMENTABLE}"
            )
        if name == UNKNOWN:
            raise EngineError(
                f"`{UNKNOWN}` is the knowledge track's value for a missing entity",
                hint="give the entity another name",
            )
        added = add_entity(self.kb_root, sort, name)
        self.augmented.append(sort)
        if added:
            self.learned.append((sort, name))
        old_plus, b_plus = self.plus, self.b_plus
        self._grow()
        # The lexicon grows with the KB (word(R, recipient, R) :- recipient(R)).
        fresh = ManagerSettings.from_kb(self.kb_root)
        self.settings = dataclasses.replace(self.settings, lexicon=fresh.lexicon)
        self.b = self._carry_over(old_plus, b_plus, sort, name)
        self._restart_knowledge_track()
        return added

    def _carry_over(self, plus: POMDP, b_plus: Belief, sort: str, name: str) -> Belief:
        """b+ on the new dialog track: ``unknown`` of ``sort`` becomes ``name``.

        States of b+ whose other factor is ``unknown`` have no counterpart
        and are dropped; the rest is renormalised (uniform if nothing is left).
        """
        target = self.model.states
        p = np.zeros(len(target))
        old = plus.states
        for i in range(old.n_assignments):
            mass = b_plus.p[i]
            if mass <= 0:
                continue
            state = old.assignment(i)
            if state[sort] == UNKNOWN:
                state[sort] = name
            if UNKNOWN in state.values():
                continue
            p[target.index(state)] += mass
        if p.sum() <= 0:
            return Belief.initial(self.model)
        return Belief(target, p / p.sum())
