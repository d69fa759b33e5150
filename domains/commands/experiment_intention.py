"""``kbsdm experiment intention``: LCORPP's six strategies on simulated people walking real trajectories.

Examples::

    kbsdm experiment intention --trials 5000 --seed 0
    kbsdm experiment intention --trials 5000 --knowledge high medium low --plot out/intention
    kbsdm experiment intention --trials 5000 --partial 1 0.25
    kbsdm experiment intention --trials 100 --augment --json

People are drawn from the ground truth ``kb/intention/world/truth.plog``; each
walks a real trajectory of their intention (``--data``, the LCORPP data set),
classified by the LSTM out of fold (one cached cross-validation run).  The
reasoner uses the rules of ``--knowledge`` (high: ``context.plog``; medium,
low: ``knowledge/*.plog``) and the classifier rows generated from the
cross-validated confusion matrix.  ``--partial F`` classifies only the first
fraction F of each trajectory.  ``--augment`` starts from no training data and
runs Algorithms 2 and 3 (``kb/intention/world/augment.lp``: 4 batches, K
interactions between retrainings, epsilon); each batch is measured on
``--trials`` people.  See :mod:`domains.intention.lcorpp`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from domains.commands.options import add_run_options
from engine.commands._options import fraction, int_at_least, non_negative_int, output_folder, positive_int

__all__ = ["add_arguments", "run_experiment"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_run_options(p, trials=200, trials_help="simulated people (measured per batch with --augment)",
                    timeout=30.0, timeout_help="per policy (gap 1e-3)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--data", metavar="DIR", default=None,
                     help="shared data folder or the folder with interposx.csv (default ../shared/data)")
    src.add_argument("--synthetic", type=positive_int, metavar="N", default=None,
                     help="N synthetic walkers instead of the real trajectories (not a real-data result)")
    p.add_argument("--knowledge", nargs="+", default=["high"], choices=("high", "medium", "low"),
                   help="accuracy of the reasoner's knowledge; several run on the same people (default high)")
    p.add_argument("--partial", nargs="+", type=fraction, default=[1.0], metavar="F",
                   help="classify the first fraction F of each trajectory (e.g. 0.25; several allowed; default 1)")
    p.add_argument("--augment", action="store_true",
                   help="active data augmentation from no training data (Algorithms 2 and 3), per batch")
    p.add_argument("--retrain-every", type=positive_int, default=None, metavar="K",
                   help="with --augment: interactions between retrainings (default: augment_interactions in kb/intention/world/augment.lp)")
    p.add_argument("--epochs", type=positive_int, default=300,
                   help="LSTM training epochs (default 300)")
    p.add_argument("--folds", type=int_at_least(2), default=5,
                   help="cross-validation folds, at least 2 (default 5)")
    p.add_argument("--pseudocount", type=non_negative_int, default=0,
                   help="write (N+A)/(D+2A) classifier rates instead of N/D (default 0)")
    p.add_argument("--cache", type=output_folder, default=None, metavar="DIR",
                   help="cache of cross-validation outputs and generated rules "
                   "(default out/cache/intention of this checkout)")
    p.set_defaults(_intention_parser=p)


def _usage(args: argparse.Namespace, message: str) -> None:
    """argparse's usage error (exit status 2) of ``kbsdm experiment intention``."""
    parser = getattr(args, "_intention_parser", None)
    if parser is None:  # (a namespace built by hand)
        from engine.errors import EngineError

        raise EngineError(message)
    parser.error(message)


def _distinct(args: argparse.Namespace, option: str, values: list[Any]) -> list[Any]:
    """``values`` without repeats (first occurrence kept), with a note on stderr when any were dropped.

    A repeated ``--knowledge high high`` ran the same condition twice: the same rows twice in
    the table, the records and the plots.
    """
    kept: list[Any] = []
    for v in values:
        if v not in kept:
            kept.append(v)
    if len(kept) < len(values):
        shown = " ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in kept)
        print(f"kbsdm experiment intention: {option} repeats a value; running each once: {shown}",
              file=sys.stderr)
    return kept


def _fmt(m: dict[str, Any], digits: int = 3) -> str:
    from domains.records import format_interval

    return format_interval(m, digits)


def table(records: list[dict[str, Any]], info: dict[str, Any]) -> str:
    """A plain-text table, one row per (condition, agent)."""
    lines = [f"data: {info.get('source')}; {info.get('policies_solved')} policies solved "
             f"(all converged: {info.get('policies_converged')})"]
    for partial, c in (info.get("confusion") or {}).items():
        lines.append(f"classifier (partial {partial:g}), out-of-fold confusion: {c}")
    lines.append(f"{'knowledge':<9} {'partial':>7} {'batch':>5}  {'agent':<7} {'F1 [95% CI]':<22}"
                 f" {'precision':<22} {'recall':<22} {'cost [95% CI]':<24} n")
    for r in records:
        c, m = r["condition"], r["metrics"]
        batch = "-" if c["batch"] is None else str(c["batch"])
        lines.append(f"{c['knowledge']:<9} {c['partial']:>7g} {batch:>5}  {r['agent']:<7} {_fmt(m['f1']):<22}"
                     f" {_fmt(m['precision']):<22} {_fmt(m['recall']):<22} {_fmt(m['cost'], 2):<24} {m['f1']['n']}")
    for h in info.get("augmentation", []):
        lines.append(f"augmentation {h['knowledge']}/{h['partial']:g}: after {h['after']} interactions, "
                     f"{h['data']} trajectories, SSUB {h['ssub']:.3f}, converged {h['converged']}")
    return "\n".join(lines)


def plots(records: list[dict[str, Any]], args: argparse.Namespace, out: Path) -> list[Path]:
    from domains.intention.lcorpp import AGENTS
    from domains.intention.plots import batch_lines, grouped_bars, strategy_bars

    paths = []
    tag = f"{args.trials} trials, seed {args.seed}"
    if args.augment:
        batches = sorted({r["condition"]["batch"] for r in records})
        for k in args.knowledge:
            for f in args.partial:
                sel = [r for r in records if r["condition"]["knowledge"] == k and r["condition"]["partial"] == f]
                paths.append(batch_lines(out / f"intention-augment-{k}-{f:g}.png", sel, AGENTS, batches, "f1",
                                         f"augmentation ({k}, partial {f:g}): {args.trials} people/batch, seed {args.seed}"))
        return paths
    for k in args.knowledge:
        for f in args.partial:
            sel = [r for r in records if r["condition"]["knowledge"] == k and r["condition"]["partial"] == f]
            paths.append(strategy_bars(out / f"intention-{k}-{f:g}.png", sel, AGENTS,
                                       f"LCORPP strategies ({k} knowledge, partial {f:g}), {tag}"))
    if len(args.knowledge) > 1:
        for f in args.partial:
            sel = [r for r in records if r["condition"]["partial"] == f]
            paths.append(grouped_bars(out / f"intention-knowledge-{f:g}.png", sel, AGENTS, "knowledge",
                                      args.knowledge, "f1", f"F1 by knowledge accuracy (partial {f:g}), {tag}"))
    if len(args.partial) > 1:
        for k in args.knowledge:
            sel = [r for r in records if r["condition"]["knowledge"] == k]
            paths.append(grouped_bars(out / f"intention-partial-{k}.png", sel, AGENTS, "partial",
                                      args.partial, "f1", f"F1 with full and partial trajectories ({k}), {tag}"))
    return paths


def _check_window(args: argparse.Namespace) -> None:
    """A ``--partial`` whose prefix is shorter than the classifier's window is a usage error.

    The classifier reads the last ``IntentionConfig.window`` (30) of the
    ``IntentionConfig.length`` (304) samples' prefix; a shorter prefix was
    padded in front with copies of its first position, silently.
    """
    from domains.commands.learn_intention import smallest_partial
    from domains.intention.lcorpp import IntentionConfig
    from domains.intention.resample import prefix_length

    window, length = IntentionConfig.window, IntentionConfig.length
    for f in args.partial:
        kept = prefix_length(length, f)
        if kept < window:
            _usage(args, f"--partial {f:g} keeps {kept} of the {length} samples of each track, fewer "
                   f"than the classifier's window of the last {window}; give --partial "
                   f"{smallest_partial(window, length)} or more")


def run_experiment(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from domains.intention.augment import run_augmented
    from domains.intention.lcorpp import IntentionConfig, run_intention
    from engine.commands._json import write_lines

    if args.retrain_every is not None and not args.augment:
        _usage(args, "--retrain-every sets the interactions between retrainings of --augment; "
               "give --augment too, or leave --retrain-every out")
    args.knowledge = _distinct(args, "--knowledge", list(args.knowledge))
    args.partial = _distinct(args, "--partial", list(args.partial))
    _check_window(args)
    if args.synthetic is not None and args.synthetic < 2 * args.folds:
        _usage(args, f"--synthetic needs at least {2 * args.folds} walkers for {args.folds} folds")
    if args.synthetic is None:  # the real data: their label counts bound --folds (read in a moment)
        from domains.commands.learn_intention import folds_usage
        from domains.intention.data import load_lcorpp

        problem = folds_usage(load_lcorpp(args.data).counts(), args.folds)
        if problem is not None:
            _usage(args, problem)
    config = IntentionConfig(
        trials=args.trials, seed=args.seed, knowledge=tuple(args.knowledge), partial=tuple(args.partial),
        data=args.data, synthetic=args.synthetic, folds=args.folds, epochs=args.epochs,
        pseudocount=args.pseudocount, solver_timeout=args.timeout, cache_dir=args.cache,
    )
    info: dict[str, Any] = {}
    with tqdm(total=None, file=sys.stderr, desc="trials", leave=False, disable=None) as bar:
        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        def status(text: str) -> None:
            bar.set_postfix_str(text[:60])

        if args.augment:
            records = run_augmented(config, retrain_every=args.retrain_every, progress=progress,
                                    status=status, info=info)
        else:
            records = run_intention(config, progress=progress, status=status, info=info)
    if args.json:
        write_lines(records, sys.stdout)
        for line in table([], info).splitlines():  # what the records do not hold, to stderr
            if not line.startswith("knowledge "):
                print(line, file=sys.stderr)
    else:
        print(table(records, info))
    if args.plot:
        for path in plots(records, args, Path(args.plot)):
            print(f"plot: {path}", file=sys.stderr)
    return 0
