"""``kbsdm simulate``: the mean discounted return of a policy, with a 95 % CI.

Examples::

    kbsdm simulate ../shared/models/Tiger.pomdp tiger.npz --episodes 1000 --seed 0
    kbsdm simulate kb/tiger tiger.policy --episodes 200 --seed 1 --json
    kbsdm simulate Tiger.pomdp pomcp --episodes 20 --seed 0 --simulations 500

POLICY is a ``.npz`` (kbsdm; refused for a different model) or ``.policy``
(SARSOP) file, or the word ``pomcp`` for the online POMCP planner.  The same
``--seed`` gives the same numbers.  ``--json`` output is strict JSON: a number
that is not finite (the 95 % interval of a single episode) is ``null``.
"""

from __future__ import annotations

import argparse
import math

from engine.commands import _json
from engine.commands._options import positive_int, seed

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
    parser.add_argument("--simulations", type=positive_int, default=1000, metavar="K",
                        help="POMCP simulations per step (default 1000)")
    parser.add_argument("--rollout", choices=("random", "qmdp"), default="random",
                        help="POMCP rollout policy (default random)")
    parser.add_argument("--json", action="store_true",
                        help="print the result as JSON (a non-finite number, such as the "
                        "interval of one episode, is null)")
    parser.set_defaults(run=run, _parser=parser)


def run(args: argparse.Namespace) -> int:
    from planners.commands.solve import load_any_model, refuse_set_for_model_file
    from planners.simulate import simulate, start_value

    refuse_set_for_model_file(args)
    model = load_any_model(args.model, args.params)
    if args.policy.lower() == "pomcp":
        from planners.solvers.pomcp import POMCP

        agent = POMCP(model, n_simulations=args.simulations, rollout=args.rollout)
        kind = "pomcp"
    else:
        from planners.policy_files import load_policy

        agent = load_policy(args.policy, model)
        kind = "policy"
    result = simulate(model, agent, episodes=args.episodes, steps=args.steps, seed=args.seed,
                      initial_observed=args.initial_observed)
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
            report["policy_value"] = start_value(model, agent,
                                                 initial_observed=args.initial_observed)
        print(_json.dumps(report))
    else:
        print(
            f"{args.model} with {args.policy}: mean discounted return {result.mean:.4f} "
            f"± {result.half_width:.4f} (95% CI [{result.ci_low:.4f}, {result.ci_high:.4f}], "
            f"{result.episodes} episodes, seed {args.seed})"
        )
    half = 0.0 if math.isnan(result.half_width) else result.half_width
    if result.truncation > max(half, 1e-4 * abs(result.mean)):
        import sys

        print(f"note: episodes cut at {result.horizon} steps leave out up to "
              f"±{result.truncation:.4g} of the return; give more --steps", file=sys.stderr)
    return 0
