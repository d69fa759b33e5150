"""``kbsdm solve``: solve a model offline and save the policy.

Examples::

    kbsdm solve ../shared/models/Tiger.pomdp -o tiger.npz
    kbsdm solve kb/tiger --solver pbvi --timeout 10 --seed 1 -o tiger.policy
    kbsdm solve Hallway.pomdp --timeout 60 --json
    kbsdm solve Hallway.pomdp --timeout 10 --clock work -o hallway.npz   # reproducible
    kbsdm solve TagAvoid.pomdpx --timeout 60 --initial-observed   # as APPL SARSOP

MODEL is a ``.pomdp`` (Cassandra), ``.pomdpx`` (APPL) or ``.npz`` model file,
or a knowledge-base folder (compiled first).  While the solver runs, a
progress line (time, lower and upper bound at the initial belief, alpha
vectors, beliefs) goes to stderr: rewritten in place when stderr is a
terminal, one line per update otherwise.  ``--json`` prints the final bounds,
time and sizes as one JSON object on stdout.  The policy is written with
``-o`` (``.npz``: kbsdm, with the model's fingerprint; ``.policy``: SARSOP).
``--clock`` says what a second of ``--timeout`` is: ``wall`` (default),
``cpu`` (this process's CPU seconds, as C++ SARSOP counts them) or ``work``
(a deterministic count of the solver's work: the same model and options give
the same bounds and policy on every run and machine load).
``--initial-observed`` (sarsop) bounds the value when the starting value of
the observable factors is seen before the first action, one root per value:
the number APPL's ``pomdpsol`` reports for a ``.pomdpx`` model whose initial
belief spans several observable values (e.g. TagAvoid's robot cell); such a
policy is run from the initial belief conditioned on the seen value.
Without it, such a start is noted on stderr (the two numbers differ: a
fullyObs variable of a ``.pomdpx`` is seen from the first step on in APPL's
reading, after the first action in kbsdm's default).
For sarsop, pbvi and perseus the lower bound is the saved policy's own
guarantee (its value at the start, which it earns); qmdp and fib give the
value of the best blind policy (one action for ever) instead, a lower bound
of the optimum that their greedy policy need not reach, and say so (``lower
-60 (a blind policy's value, not the saved policy's)``, ``lower_note`` in
``--json``): on kb/search the saved QMDP policy returns about -786.
PBVI and Perseus are anytime: they use the whole ``--timeout`` unless the
gap closes or their values converge on a belief set that cannot grow (PBVI's
holds every successor of its beliefs, or is at its size cap; without a time
limit PBVI's set stops at 256 beliefs); the output says why the solve
stopped (``stopped`` in ``--json``).  ``--seed`` (default 0) seeds PBVI's and
Perseus's random choices, so the same command gives the same result on the
work clock; sarsop, qmdp and fib make none and ignore it.

Option problems are usage errors (exit status 2) found before any work: a
``-o`` suffix that names no policy format, ``-o`` naming the model itself,
``--initial-observed`` with a solver other than sarsop or a model without
observable factors, ``--gap`` not above 0.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from engine.commands import _json
from engine.commands._options import (
    evidence_pair,
    name_value,
    output_file,
    positive_float,
    seed,
)
from engine.commands.compile import MODEL_SUFFIXES

__all__ = [
    "ProgressLine",
    "add_model_options",
    "is_model_file",
    "load_any_model",
    "refuse_set_for_model_file",
    "register",
    "run",
]

SOLVER_NAMES = ("sarsop", "pbvi", "perseus", "qmdp", "fib")

#: ``lower_note`` of ``solve --json`` for a policy whose vectors are no lower bound.
LOWER_NOTE = ("lower is the value at the initial belief of the best blind policy (one action "
              "for ever): a lower bound of the optimal value, not a guarantee of the returned "
              "policy (greedy on the {solver} Q-vectors), whose return may be far lower; "
              "simulate it (kbsdm simulate) for its return, or solve with sarsop, pbvi or "
              "perseus for a policy whose lower bound it earns")
CLOCK_NAMES = ("wall", "cpu", "work")
POLICY_SUFFIXES = (".npz", ".policy")


def target_gap(text: str) -> float:
    """An argparse type for ``--gap``: a finite number greater than 0.

    A gap of 0 is never reached: the bounds are certified to their rounding
    (SARSOP leaves 1.35e-9 on Tiger with its belief graph solved exactly, and
    ran on for ever under ``--gap 0``).
    """
    try:
        return positive_float(text)
    except argparse.ArgumentTypeError as exc:
        if "greater than 0" not in str(exc):
            raise
        raise argparse.ArgumentTypeError(
            f"{exc} (the bounds are certified to their rounding: a gap below about 1e-9 "
            "times the values' size max|R|/(1-discount), 2e-6 for Tiger, may never be "
            "reached)") from None


def policy_output(text: str) -> str:
    """An argparse type for ``solve -o``: a writable file whose suffix names a
    policy format (``.npz`` or ``.policy``), known before the solve starts."""
    if Path(text).suffix.lower() not in POLICY_SUFFIXES:
        raise argparse.ArgumentTypeError(
            f"cannot tell the policy format of {text} from its suffix: use .npz (kbsdm) "
            "or .policy (SARSOP XML)")
    return output_file(text)


def add_model_options(parser: argparse.ArgumentParser) -> None:
    """MODEL, ``--set`` and ``--evidence`` arguments shared by ``solve`` and ``simulate``."""
    parser.add_argument(
        "model", metavar="MODEL",
        help="a .pomdp, .pomdpx or .npz model file, or a knowledge-base folder",
    )
    parser.add_argument(
        "--set", metavar="NAME=VALUE", action="append", default=[], dest="params",
        type=name_value,
        help="for a knowledge base: make the external param(NAME, VALUE) true (repeatable)",
    )
    parser.add_argument(
        "--evidence", metavar="NAME=VALUE", action="append", default=[], type=evidence_pair,
        help="for a knowledge base with `initial(plog).`: evidence for its P-log prior, as "
        "`kbsdm compile --evidence` (repeatable)",
    )


def is_model_file(text: str) -> bool:
    """Whether MODEL names a model file (by suffix) rather than a knowledge base."""
    path = Path(text)
    return path.suffix.lower() in MODEL_SUFFIXES and not path.is_dir()


def refuse_set_for_model_file(args: argparse.Namespace) -> None:
    """A usage error when ``--set`` or ``--evidence`` is given for a model file,
    which has no parameters and a fixed initial belief: the option would
    otherwise be silently ignored."""
    if not is_model_file(args.model):
        return
    for option, given in (("--set", args.params), ("--evidence", getattr(args, "evidence", []))):
        if given:
            args._parser.error(
                f"{option} applies to a knowledge base, but {args.model} is a model file "
                f"(its numbers and initial belief are fixed); drop {option} or give the KB folder"
            )


def load_any_model(
    text: str, params: list[str] | None = None, evidence: list[str] | None = None
) -> Any:
    """A model file (by suffix) or a knowledge base (compiled), as a POMDP.

    ``params`` are ``--set`` pairs, ``evidence`` ``--evidence`` pairs for the
    KB's P-log prior (both for a knowledge base only).

    Raises
    ------
    EngineError
        Missing file, unreadable model, or a knowledge-base error (with its
        ``path:line:col``); an explanation when the KB compiler is absent.
    """
    from engine.errors import EngineError, ModelError

    path = Path(text)
    if is_model_file(text):
        for option, given in (("--set", params), ("--evidence", evidence)):
            if given:
                raise EngineError(
                    f"{option} applies to a knowledge base, but `{text}` is a model file",
                    hint=f"drop {option} or give the KB folder",
                )
        if not path.exists():
            raise ModelError(f"model file `{text}` does not exist")
        from engine.formats import load_model

        return load_model(path)
    try:
        from engine.commands.compile import parse_pairs, prior_evidence, resolve_kb
        from engine.compile import compile_kb
    except ImportError as exc:  # pragma: no cover - depends on what is installed
        raise EngineError(
            f"cannot compile knowledge base `{text}`: the KB compiler is not available ({exc})",
            hint="give a .pomdp or .pomdpx model file instead",
        ) from None
    kb = resolve_kb(text)  # (a missing path: named, with a shipped KB suggested)
    pairs = parse_pairs(params or [], "parameter")
    observed = prior_evidence(kb, evidence or [], pairs)  # (refused without initial(plog))
    return compile_kb(kb, params=pairs, prior_evidence=observed)


class ProgressLine:
    """Writes solver progress to a stream: in place on a TTY, else one line each.

    On a terminal, updates come at most every ``min_interval`` seconds and
    overwrite each other with ``\\r``; :meth:`close` ends the line.
    """

    def __init__(self, stream: TextIO | None = None, *, min_interval: float = 0.1) -> None:
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty()) if callable(isatty) else False
        self.min_interval = min_interval
        self._last = -math.inf
        self._width = 0
        self.updates = 0

    @staticmethod
    def format(p: Any) -> str:
        gap = p.upper - p.lower
        return (
            f"{p.elapsed:8.2f} s  lower {p.lower:.6g}  upper {p.upper:.6g}  "
            f"gap {gap:.3g}  alphas {p.n_alphas}  beliefs {p.n_beliefs}"
        )

    def __call__(self, p: Any) -> None:
        now = time.monotonic()
        text = self.format(p)
        self.updates += 1
        if self.tty:
            if now - self._last < self.min_interval:
                return
            pad = " " * max(0, self._width - len(text))
            self.stream.write("\r" + text + pad)
            self._width = len(text)
        else:
            self.stream.write(text + "\n")
        self._last = now
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()


def _unit(clock: str) -> str:
    return {"wall": "s", "cpu": "CPU s", "work": "work s"}.get(clock, "s")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "solve",
        help="solve a model offline (bounds, progress, policy file)",
        description=__doc__.split("\n\n")[0].replace("``", ""),
    )
    add_model_options(parser)
    parser.add_argument("--solver", choices=SOLVER_NAMES, default="sarsop",
                        help="offline solver (default: sarsop)")
    parser.add_argument("--timeout", type=positive_float, metavar="S", default=None,
                        help="time limit in seconds (default: run to the target gap; pbvi "
                             "and perseus, whose upper bound is fixed, until converged on "
                             "their belief set); the initial bounds (blind policies, "
                             "QMDP/FIB) are always computed in full first, so a large "
                             "model can overrun a short limit, as with pomdpsol")
    parser.add_argument("--clock", choices=CLOCK_NAMES, default="wall",
                        help="what a second of --timeout is: wall-clock (default), this "
                             "process's CPU seconds, or deterministic work units "
                             "(reproducible runs)")
    parser.add_argument("--gap", type=target_gap, metavar="G", default=1e-3,
                        help="target gap between upper and lower bound, greater than 0 "
                             "(default 1e-3)")
    parser.add_argument("--seed", type=seed, metavar="N", default=0,
                        help="seed of pbvi's and perseus's random choices (default 0: the "
                             "same command gives the same result); sarsop, qmdp and fib "
                             "make no random choice and ignore it")
    parser.add_argument("--initial-observed", action="store_true",
                        help="sarsop on a MOMDP whose initial belief spans several observable "
                             "values: the agent sees the starting value before it acts (one "
                             "root per value, as APPL SARSOP treats .pomdpx models); the "
                             "bounds are on the mean over that value")
    parser.add_argument("-o", "--output", metavar="POLICY", type=policy_output,
                        help="write the policy (.npz kbsdm, .policy SARSOP XML)")
    parser.add_argument("--json", action="store_true",
                        help="print final bounds, time and sizes as JSON")
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    parser.set_defaults(run=run, _parser=parser)


def refuse_initial_observed_without_observables(args: argparse.Namespace, model: Any) -> None:
    """A usage error when ``--initial-observed`` is given for a model without
    observable factors (it would change nothing); checked once the model is
    read, before any solve or simulation."""
    if args.initial_observed and not getattr(model, "is_momdp", False):
        args._parser.error(
            f"--initial-observed needs a model with observable factors (a MOMDP), and "
            f"{args.model} has none: without them the agent sees nothing first; "
            "drop --initial-observed")


def unseen_start_values(model: Any) -> int:
    """How many values of the observable factors the initial belief spreads over
    (0 for a model without them): above 1, a solve without ``--initial-observed``
    bounds another quantity than pomdpsol's for the same ``.pomdpx`` file."""
    import numpy as np

    xi = model.observable_index() if getattr(model, "is_momdp", False) else None
    if xi is None:
        return 0
    return int(np.unique(np.asarray(xi)[np.asarray(model.initial) > 0]).size)


def stop_reason(result: Any) -> str:
    """Why a solve ended, in words (the solver's own reason when it gives one)."""
    if result.converged:
        return "target gap reached"
    return result.stopped or "stopped before the target gap"


def run(args: argparse.Namespace) -> int:
    from planners.policy_files import save_policy
    from planners.solvers import solve
    from planners.solvers.base import stop_on_interrupt

    if args.output and Path(args.output).resolve() == Path(args.model).resolve():
        args._parser.error(
            f"-o {args.output} is the model file itself: the policy would replace the model; "
            "write the policy to another file, e.g. policy.npz")
    if args.initial_observed and args.solver != "sarsop":
        args._parser.error(
            f"--initial-observed applies to the sarsop solver, not `{args.solver}`: drop "
            "--initial-observed or use --solver sarsop")
    refuse_set_for_model_file(args)
    options = {"initial_observed": True} if args.initial_observed else {}
    model = load_any_model(args.model, args.params, args.evidence)
    refuse_initial_observed_without_observables(args, model)
    line = None if args.quiet else ProgressLine(sys.stderr)

    def stopping() -> None:
        # (a line of its own after the progress line; the solve ends at its next step)
        # (os.write: the handler may run while the progress line is inside a
        # buffered write to sys.stderr, which must not be re-entered)
        os.write(2, b"\ninterrupt: stopping the solve at its next step, with the bounds "
                    b"and policy so far (Ctrl-C again to abort)\n")

    try:
        with stop_on_interrupt(stopping):
            result = solve(model, args.solver, timeout=args.timeout, gap=args.gap,
                           seed=args.seed, progress=line, clock=args.clock, **options)
    finally:
        if line is not None:
            line.close()
    flat = Path(args.model).suffix.lower() == ".pomdp"
    if args.output:
        # (a .pomdp file has no observable factors for SARSOP's tools: whole vectors)
        save_policy(args.output, result.policy, model, flat=flat)
    # qmdp and fib: `lower` is the blind policy's value, not a guarantee of the policy
    # they return (kb/search: lower -60, the saved QMDP policy simulated to -786)
    blind = not getattr(result.policy, "certified", True)
    if args.json:
        report = {
            "model": args.model,
            "solver": result.solver,
            "lower": result.lower,
            "upper": result.upper,
            "gap": result.upper - result.lower,
            "seconds": round(result.elapsed, 4),
            "clock": result.clock,
            "work_units": result.work,
            "alpha_vectors": result.n_alphas,
            "beliefs": result.n_beliefs,
            "converged": bool(result.converged),
            "stopped": stop_reason(result),
            "seed": args.seed,
            "initial_observed": bool(args.initial_observed),
            # (above 1 without initial_observed: not the quantity pomdpsol reports)
            "initial_observable_values": unseen_start_values(model),
            "states": model.n_states,
            "policy": args.output,
        }
        if blind:
            report["lower_note"] = LOWER_NOTE.format(solver=result.solver.upper())
        print(_json.dumps(report))
    else:
        status = stop_reason(result)
        if not result.converged and result.stopped:
            status = f"stopped before the target gap; {status};"
        else:
            status += ","
        print(
            f"{args.model}: {result.solver} lower {result.lower:.6g}"
            + (f" (a blind policy's value, not the {'saved ' if args.output else ''}"
               "policy's)" if blind else "")
            + f"  upper {result.upper:.6g}  "
            f"({status} {result.elapsed:.2f} {_unit(result.clock)}, "
            f"{result.n_alphas} alpha vectors)"
            + (f" -> {args.output}" if args.output else "")
        )
    spread = unseen_start_values(model)
    if spread > 1 and not args.initial_observed:
        print(f"note: the initial belief spreads over {spread} values of the observable "
              "factors, which the agent sees only after its first action; APPL's pomdpsol "
              "reports the value with them seen before it (`--solver sarsop "
              "--initial-observed`)", file=sys.stderr)
    if (spread > 1 and not args.initial_observed and args.output
            and Path(args.output).suffix.lower() == ".policy" and not flat):
        from engine.formats.pomdpx import writes_factored

        if writes_factored(model):
            # (QA 23: read back, the start's value was -24.6 against the solve's 7.93)
            print(f"note: {args.output} holds one plane per observed value, which cannot "
                  "hold a vector's value across them: read back, the policy is valued at "
                  "this start below the lower bound above (.npz keeps the whole vectors)",
                  file=sys.stderr)
    if args.output and args.initial_observed:
        print(f"note: the bounds assume the observable values are seen before the first "
              f"action: simulate with `kbsdm simulate {args.model} {args.output} "
              f"--initial-observed`", file=sys.stderr)
    return 0
