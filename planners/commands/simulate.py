"""``kbsdm simulate``: the mean discounted return of a policy, with a 95 % CI.

Examples::

    kbsdm simulate ../shared/models/Tiger.pomdp tiger.npz --episodes 1000 --seed 0
    kbsdm simulate kb/tiger tiger.policy --episodes 200 --seed 1 --json
    kbsdm simulate Tiger.pomdp pomcp --episodes 20 --seed 0 --simulations 500 \
        --exploration 2000 --steps 60

POLICY is a ``.npz`` (kbsdm; refused for a different model) or ``.policy``
(SARSOP) file, or the word ``pomcp`` for the online POMCP planner
(``--simulations``, ``--rollout`` and ``--exploration`` are its options, a
usage error with a policy file).  POMCP's UCB1 constant defaults to the
model's one-step reward range, far below the range of returns Silver &
Veness set it to on long-horizon models: on Tiger (returns from about -2000
to 200) the default 110 opened a door at the uniform belief on 3 of 10 seeds
at 500 and at 2000 simulations, where ``--exploration 2000`` listened on all
10 (QA 21).  A POMCP episode costs ``--simulations`` simulations per step
(0.1-0.2 ms each on Tiger): ``--steps`` keeps it short.  The same ``--seed`` gives the same numbers.  ``--json`` output
is strict JSON: a number that is not finite (the 95 % interval of a single
episode) is ``null``.

For a policy file the output also gives ``policy_value``, the policy's value
``max_k alpha_k . b0`` at the start, where it is a certified lower bound of
the policy's return: vectors of sarsop, pbvi or perseus that kbsdm computed
for this model.  The Q-vectors of qmdp and fib lie above the optimum (189
for a Tiger policy whose return is about 18), so there ``policy_value`` is
``null`` and ``policy_value_note`` says why (likewise a policy file that does
not record its solver).  A ``.policy`` file without kbsdm's fingerprint
(``pomdpsol``'s) is not known to be of this model (Tiger's, given with a Tiger
whose penalty is -1000, has value 19.37 and returns about -202): its
``policy_value`` is ``null`` too, ``policy_own_value`` is its value at the
start, not certified, and a warning is given where the model file it names
is another model or a ``values: cost`` file (which ``pomdpsol`` maximises).

The 95 % interval is a Student-t interval, nominal for a skewed return and
few episodes: on Tiger (returns of about +-100 from the doors) it held the
policy's value for 183 of 200 seeds at 100 episodes, 117 of 120 at 400.
"""

from __future__ import annotations

import argparse
import math
import sys

from engine.commands import _json
from engine.commands._options import non_negative_float, positive_int, seed

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    from planners.commands.solve import add_model_options

    parser = subparsers.add_parser(
        "simulate",
        help="simulate a policy: mean discounted return with a 95%% confidence interval",
        description=__doc__.split("\n\n")[0].replace("``", ""),
    )
    add_model_options(parser)
    parser.add_argument("policy", metavar="POLICY",
                        help="a .npz or .policy file, or `pomcp` (online planner)")
    parser.add_argument("--episodes", type=positive_int, default=100, metavar="N",
                        help="number of episodes (default 100)")
    parser.add_argument("--seed", type=seed, default=0, metavar="S",
                        help="seed of the run (default 0)")
    parser.add_argument("--steps", type=positive_int, default=None, metavar="T",
                        help="steps per episode (default: until discount**t < 1e-6)")
    parser.add_argument("--initial-observed", action="store_true",
                        help="the agent sees the observable factors of the first state before "
                        "it acts (for a policy solved with solve --initial-observed)")
    parser.add_argument("--simulations", type=positive_int, default=None, metavar="K",
                        help="POMCP simulations per step (default 1000; POLICY pomcp only)")
    parser.add_argument("--rollout", choices=("random", "qmdp"), default=None,
                        help="POMCP rollout policy (default random; POLICY pomcp only)")
    parser.add_argument("--exploration", type=non_negative_float, default=None, metavar="C",
                        help="POMCP's UCB1 constant (default: the model's reward range, max R "
                        "- min R; set it to the range of returns, e.g. 2000 on Tiger; "
                        "POLICY pomcp only)")
    parser.add_argument("--json", action="store_true",
                        help="print the result as JSON (a non-finite number, such as the "
                        "interval of one episode, is null)")
    parser.set_defaults(run=run, _parser=parser)


#: Why a ``.policy`` file without kbsdm's fingerprint gets no certified value.
FOREIGN_NOTE = ("NOT certified for this model: the policy was read from a foreign SARSOP "
                ".policy file, which has no kbsdm fingerprint, so it is not known to be "
                "computed for this model (saved again, it keeps this mark; SARSOP's vectors bound the "
                "return only in the model SARSOP solved, max alpha.b0 is their value at the "
                "start); solve this model with kbsdm for a certified value")


def policy_value(model: object, agent: object, *, initial_observed: bool
                 ) -> tuple[float | None, str | None]:
    """A policy's value at the start where it is a certified lower bound of its
    return, else None; and, for None, why."""
    from planners.policy_files import FOREIGN_SARSOP
    from planners.simulate import start_value

    solver = getattr(agent, "solver", "")
    if getattr(agent, "certified", False):
        return start_value(model, agent, initial_observed=initial_observed), None
    if solver == FOREIGN_SARSOP:
        own = start_value(model, agent, initial_observed=initial_observed)
        return None, f"the policy's own value at the start is {own:.6g}, {FOREIGN_NOTE}"
    if solver:
        return None, (f"the vectors of a {solver} policy are no lower bound of its return "
                      f"(max alpha.b0 is {solver}'s upper-bound-like value), so no certified "
                      "value is reported")
    return None, ("the policy file does not record the solver that made it, so its vectors "
                  "are not known to be a lower bound; solve again to record it")


def run(args: argparse.Namespace) -> int:
    from planners.commands.solve import (
        load_any_model,
        refuse_initial_observed_without_observables,
        refuse_set_for_model_file,
    )
    from planners.policy_files import FOREIGN_SARSOP
    from planners.simulate import simulate

    pomcp = args.policy.lower() == "pomcp"
    if not pomcp:
        given = [flag for flag, value in (("--simulations", args.simulations),
                                          ("--rollout", args.rollout),
                                          ("--exploration", args.exploration))
                 if value is not None]
        if given:
            args._parser.error(
                f"{' and '.join(given)} {'is an option' if len(given) == 1 else 'are options'} "
                f"of the online planner (POLICY pomcp); {args.policy} is a policy file: drop "
                f"{' and '.join(given)}")
    refuse_set_for_model_file(args)
    model = load_any_model(args.model, args.params, args.evidence)
    refuse_initial_observed_without_observables(args, model)
    if pomcp:
        from planners.solvers.pomcp import POMCP

        if args.rollout == "qmdp" and float(model.discount) >= 1.0:
            args._parser.error(
                f"--rollout qmdp needs a discount below 1 (the QMDP rollout's Q-values may be "
                f"unbounded without one); {args.model} has discount {float(model.discount):g}: "
                "use --rollout random")

        agent = POMCP(model, n_simulations=args.simulations or 1000,
                      rollout=args.rollout or "random", exploration=args.exploration)
        kind = "pomcp"
    else:
        from planners.policy_files import load_policy

        agent = load_policy(args.policy, model, model_path=args.model)
        kind = "policy"
    from tqdm import tqdm

    # (POMCP spends seconds an episode, and ran minutes without a word; QA 21)
    with tqdm(total=args.episodes, desc="episodes", unit="ep", leave=False, file=sys.stderr,
              disable=not pomcp) as bar:
        result = simulate(model, agent, episodes=args.episodes, steps=args.steps,
                          seed=args.seed, initial_observed=args.initial_observed,
                          progress=lambda done, total: bar.update(1))
    if args.json:
        report = {
            "model": args.model,
            "policy": args.policy,
            "agent": kind,
            "seed": args.seed,
            "steps": args.steps,
            **result.to_dict(),
        }
        if kind == "policy":
            value, note = policy_value(model, agent, initial_observed=args.initial_observed)
            report["policy_solver"] = getattr(agent, "solver", "") or None
            report["policy_value"] = value
            if getattr(agent, "solver", "") == FOREIGN_SARSOP:
                from planners.simulate import start_value

                # (a number only for reading; policy_value stays null: not certified)
                report["policy_own_value"] = start_value(
                    model, agent, initial_observed=args.initial_observed)
            if note is not None:
                report["policy_value_note"] = note
        print(_json.dumps(report))
    else:
        # the ± is the interval's half width: sampling and, where --steps cuts the
        # episodes, what the cut can leave out (the interval is of the whole return)
        half = 0.0 if math.isnan(result.half_width) else result.half_width
        cut = result.ci_high - result.mean - half
        parts = (f"sampling ± {half:.4f}, cut at {result.horizon} steps ± {cut:.4g}, "
                 if not math.isnan(result.half_width)
                 and cut > max(half, 1e-4 * abs(result.mean)) else "")
        if math.isnan(result.ci_low) or math.isnan(result.ci_high):
            # (one episode: no spread to estimate an interval from; the JSON has null)
            interval = (f"(no confidence interval from {result.episodes} episode"
                        f"{'s' if result.episodes != 1 else ''}: give --episodes 2 or more; "
                        f"seed {args.seed})")
        else:
            interval = (f"± {(result.ci_high - result.ci_low) / 2:.4f} (95% CI "
                        f"[{result.ci_low:.4f}, {result.ci_high:.4f}], {parts}"
                        f"{result.episodes} episodes, seed {args.seed})")
        print(f"{args.model} with {args.policy}: mean discounted return {result.mean:.4f} "
              + interval)
        if kind == "policy":
            value, note = policy_value(model, agent, initial_observed=args.initial_observed)
            if value is not None:
                print(f"policy value at the start: {value:.4f} (a certified lower bound of "
                      f"its whole discounted return, {agent.solver} vectors)")
            elif getattr(agent, "solver", "") == FOREIGN_SARSOP:
                from planners.simulate import start_value

                own = start_value(model, agent, initial_observed=args.initial_observed)
                print(f"policy value at the start: {own:.4f}, {FOREIGN_NOTE}")
            else:
                print(f"policy value at the start: none: {note}")
    half = 0.0 if math.isnan(result.half_width) else result.half_width
    if result.truncation > max(half, 1e-4 * abs(result.mean)):
        print(f"note: episodes cut at {result.horizon} steps leave out up to "
              f"±{result.truncation:.4g} of the return; give more --steps", file=sys.stderr)
    from planners.commands.solve import unseen_start_values

    spread = unseen_start_values(model)
    if spread > 1 and not args.initial_observed:
        # (as `kbsdm solve` says: a pomdpsol policy's start value read here is far
        # below the one pomdpsol printed, TagAvoid -193.3 against -5.96; QA 23)
        print(f"note: the initial belief spreads over {spread} values of the observable "
              "factors, which the agent sees only after its first action; APPL's pomdpsol "
              "values the start with them seen before it (`--initial-observed`)",
              file=sys.stderr)
    return 0
