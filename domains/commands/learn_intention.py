"""``kbsdm learn-intention``: cross-validate the LSTM intention classifier on trajectories.

Examples::

    kbsdm learn-intention                                  # real LCORPP data, 5 folds
    kbsdm learn-intention --data ../shared/data --folds 5 --seed 0 --epochs 300
    kbsdm learn-intention --synthetic 200 --epochs 40 --json
    kbsdm learn-intention --write-kb kb/intention          # write kb/intention/learned.plog

Prints the out-of-fold confusion matrix (rows: true intention, columns:
classifier output), the accuracy and the classifier rates
``pr(classifier=one | intention=...)``; ``--write-kb KB`` writes those rates to
the generated file ``KB/learned.plog`` (which replaces ``KB/classifier.plog``);
``KB`` is the intention KB (``kb/intention`` or a copy: its P-log program must
declare the ``classifier`` and ``intention`` attributes the rates are about) or
an empty folder, and is checked before training.

Data: the original LCORPP trajectories (``--data DIR``: the shared data folder
or the folder holding ``interposx.csv``/``interposy.csv``; default
``../shared/data`` beside the repository), or ``--synthetic N`` generated
walkers (resampled to ``--length`` samples).  The classifier sees the last
``--window`` samples of each trajectory (30, as the original at run time;
0 = all), or of its first ``--partial`` fraction (partial trajectories;
``ceil(partial * length)`` samples, which must hold the window).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from engine.commands import _json
from engine.commands._options import (
    folder_problem,
    int_at_least,
    non_negative_int,
    positive_float,
    positive_int,
    probability,
    seed,
)

__all__ = ["folds_usage", "register", "run", "smallest_partial"]


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "learn-intention",
        help="cross-validate the LSTM intention classifier; write its rates to the KB",
        description=__doc__.split("\n\n")[0],
    )
    source = parser.add_mutually_exclusive_group()
    source.add_argument(
        "--data",
        metavar="DIR",
        help="shared data folder or the folder with interposx.csv/interposy.csv "
        "(default: ../shared/data beside the repository)",
    )
    source.add_argument(
        "--synthetic", type=positive_int, metavar="N", help="use N synthetic walkers instead of data"
    )
    parser.add_argument("--folds", type=int_at_least(2), default=5, metavar="K",
                        help="folds, at least 2 (default 5)")
    parser.add_argument("--seed", type=seed, default=0, metavar="S", help="seed (default 0)")
    parser.add_argument(
        "--epochs", type=positive_int, default=300, metavar="E", help="training epochs (default 300)"
    )
    parser.add_argument("--hidden", type=positive_int, default=100, metavar="H", help="LSTM units (100)")
    parser.add_argument("--batch-size", type=positive_int, default=32, metavar="B", help="batch size (32)")
    parser.add_argument(
        "--learning-rate", type=positive_float, default=1e-3, metavar="LR",
        help="Adam step, a finite number > 0 (0.001)"
    )
    parser.add_argument("--dropout", type=probability, default=0.2,
                        help="dropout, in [0, 1) (0.2)")
    parser.add_argument(
        "--threshold", type=probability, default=0.5, help="output `one` above this Pr (0.5)"
    )
    parser.add_argument(
        "--window", type=int, default=30, metavar="W",
        help="classify the last W samples (default 30; 0 = the whole trajectory)",
    )
    parser.add_argument(
        "--length", type=int, default=304, metavar="L",
        help="resample trajectories to L samples (default 304, the data set's length)",
    )
    parser.add_argument(
        "--partial", type=float, default=1.0, metavar="F",
        help="keep only the first fraction F of each trajectory (e.g. 0.25; default 1)",
    )
    parser.add_argument(
        "--threads", type=positive_int, default=1, metavar="T",
        help="torch CPU threads (default 1, for identical numbers on any machine)",
    )
    parser.add_argument(
        "--write-kb", metavar="KB",
        help="write KB/learned.plog from the confusion matrix (KB: kb/intention, a copy of it, "
        "or an empty folder; a KB without the classifier attribute is refused)"
    )
    parser.add_argument(
        "--pseudocount", type=non_negative_int, default=0, metavar="A",
        help="write (N+A)/(D+2A) instead of N/D (Laplace smoothing; default 0)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(run=run, _parser=parser)


def _usage(args: argparse.Namespace, message: str) -> None:
    args._parser.error(message)


def folds_usage(counts: dict[int, int], folds: int) -> str | None:
    """The usage error of ``--folds`` for data with these label counts, or None.

    Shared with ``kbsdm experiment intention``; checked before training
    (:func:`planners.intention_learning.folds_problem`, with the remedy).
    """
    from planners.intention_learning import folds_problem

    problem = folds_problem(counts, folds)
    if problem is None:
        return None
    smallest = min(counts.get(1, 0), counts.get(0, 0))
    remedy = (f"give --folds {smallest} or fewer" if smallest >= 2
              else "the data need at least 2 trajectories of each label")
    return f"{problem}; {remedy}"


def smallest_partial(window: int, length: int) -> str:
    """The smallest ``--partial`` of three decimals whose prefix of ``length`` samples holds ``window``.

    :func:`domains.intention.resample.prefix_length` keeps ``ceil(F * length)``
    samples, at least ``window`` exactly when ``F * length > window - 1``:
    ``d / 1000`` with ``d = floor((window - 1) * 1000 / length) + 1``.
    """
    d = (window - 1) * 1000 // length + 1
    return f"{d / 1000:g}"


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from domains.intention.data import load_lcorpp
    from domains.intention.knowledge import (
        check_overwritable,
        check_target,
        write_learned,
        written_counts,
    )
    from domains.intention.resample import classifier_inputs, prefix_length
    from domains.intention.synthetic import synthetic_dataset
    from planners.intention_learning import INTENTIONS, OUTPUTS, LSTMSettings, cross_validate

    if args.folds < 2:
        _usage(args, f"--folds needs at least 2; got {args.folds}")
    if args.window < 0 or args.length < 1:
        _usage(args, "--window is >= 0 and --length >= 1")
    if args.window > args.length:
        _usage(args, f"--window {args.window} is longer than the resampled tracks "
               f"(--length {args.length}); give at most {args.length}, or 0 for all of them")
    if not 0.0 < args.partial <= 1.0:
        _usage(args, f"--partial lies in (0, 1]; got {args.partial}")
    kept = prefix_length(args.length, args.partial)
    if args.window > kept:  # last_window would pad with copies of the first position
        _usage(args, f"--window {args.window} is longer than the {kept} samples --partial "
               f"{args.partial:g} keeps of --length {args.length}; give --window {kept} or less, "
               f"or a larger --partial ({smallest_partial(args.window, args.length)} or more)")
    if args.synthetic is not None and args.synthetic < 2 * args.folds:
        _usage(args, f"--synthetic needs at least {2 * args.folds} walkers for {args.folds} folds")
    try:
        settings = LSTMSettings(
            hidden_size=args.hidden,
            dropout=args.dropout,
            epochs=args.epochs,
            batch_size=args.batch_size,
            learning_rate=args.learning_rate,
            threshold=args.threshold,
            threads=args.threads,
        )
    except ValueError as exc:
        _usage(args, str(exc))

    problem = folder_problem(args.write_kb) if args.write_kb else None
    if problem is not None:
        from engine.errors import EngineError

        raise EngineError(  # before training, which takes minutes
            f"knowledge folder `{args.write_kb}` {problem}",
            hint="pass an existing, writable KB folder, e.g. --write-kb kb/intention",
        )
    if args.write_kb:
        check_overwritable(args.write_kb)  # a hand-written learned.plog, before training too
        check_target(args.write_kb)  # a KB without the classifier attribute (kb/dialog), too
    if args.synthetic is not None:
        dataset = synthetic_dataset(args.synthetic, length=args.length, seed=args.seed)
        source = f"synthetic walkers (N={args.synthetic}, seed {args.seed})"
    else:
        dataset = load_lcorpp(args.data)
        source = str(Path(dataset.sources[0]).parent)
    points = classifier_inputs(
        dataset.points, length=args.length, partial=args.partial, window=args.window
    )
    counts = dataset.counts()
    problem = folds_usage(counts, args.folds)
    if problem is not None:
        _usage(args, problem)

    progress = _progress(args.folds)
    try:
        result = cross_validate(
            points, dataset.labels, folds=args.folds, settings=settings, seed=args.seed,
            on_fold=progress.update_to,
        )
    finally:
        progress.close()
    confusion = result.confusion
    # What the reasoner reads: the counts with --pseudocount added (as written).
    fractions = written_counts(confusion, args.pseudocount)
    written = None
    if args.write_kb:
        import warnings

        from engine.errors import EngineWarning

        for intention, (n, d) in fractions.items():
            if n in (0, d):
                # (QA 20: a rate of 3/3 was written without a word; the reasoner
                # then refused every query observing the other output)
                other = "zero" if n == d else "one"
                warnings.warn(
                    f"pr(classifier = one | intention = {intention}) = {n}/{d} is written: "
                    f"observing classifier = {other} of a walker who is {intention} becomes "
                    f"impossible, and the reasoner refuses evidence that rules out both "
                    f"intentions (add --pseudocount 1 to smooth the rates)",
                    EngineWarning, stacklevel=1,
                )
        provenance = {
            "data": source,
            "trajectories": f"{len(dataset)} ({counts[1]} interested, {counts[0]} not)",
            "input": _input_text(args, points.shape[1]),
            "cross-validation": f"{args.folds} folds, seed {args.seed}",
            "network": f"LSTM {settings.hidden_size} units, dropout {settings.dropout}, "
            f"{settings.epochs} epochs, batch {settings.batch_size}, "
            f"lr {settings.learning_rate}, threshold {settings.threshold}",
            "accuracy": f"{result.accuracy:.4f}",
        }
        written = str(write_learned(args.write_kb, confusion, provenance, args.pseudocount))

    if args.json:
        record: dict[str, Any] = {
            "data": source,
            "trajectories": len(dataset),
            "labels": {"interested": counts[1], "not_interested": counts[0]},
            "window": args.window,
            "length": args.length,
            "partial": args.partial,
            "folds": args.folds,
            "seed": args.seed,
            "settings": {
                "hidden_size": settings.hidden_size, "dropout": settings.dropout,
                "epochs": settings.epochs, "batch_size": settings.batch_size,
                "learning_rate": settings.learning_rate, "threshold": settings.threshold,
                "threads": settings.threads,
            },
            "confusion": confusion.as_dict(),
            "accuracy": result.accuracy,
            "fold_accuracies": result.fold_accuracies(dataset.labels),
            "pseudocount": args.pseudocount,
            "rates": {
                f"pr(classifier=one | intention={i})": f"{n}/{d}"
                for i, (n, d) in fractions.items()
            },
            "written": written,
        }
        print(_json.dumps(record))
        return 0

    print(f"data: {source}: {len(dataset)} trajectories "
          f"({counts[1]} interested, {counts[0]} not interested)")
    print(f"input: {_input_text(args, points.shape[1])}; "
          f"{args.folds}-fold cross-validation, seed {args.seed}, {settings.epochs} epochs, "
          f"LSTM {settings.hidden_size} units")
    print("confusion matrix (rows: true intention, columns: classifier output)")
    width = max(len(i) for i in INTENTIONS)
    print(" " * width + "".join(f"{o:>7}" for o in OUTPUTS))
    for i in INTENTIONS:
        print(f"{i:<{width}}" + "".join(f"{confusion.count(o, i):>7}" for o in OUTPUTS))
    correct = int(np.trace(confusion.counts))
    folds_text = " ".join(f"{a:.3f}" for a in result.fold_accuracies(dataset.labels))
    print(f"accuracy {result.accuracy:.4f} ({correct}/{confusion.total}); per fold {folds_text}")
    smoothed = f" (with --pseudocount {args.pseudocount})" if args.pseudocount else ""
    for i, (n, d) in fractions.items():
        print(f"pr(classifier=one | intention={i}) = {n}/{d} = {n / d:.4f}{smoothed}")
    if written:
        print(f"wrote {written}")
    return 0


def _input_text(args: argparse.Namespace, used: int) -> str:
    part = "" if args.partial == 1.0 else f" of the first {args.partial:g} of each track"
    return f"last {args.window or used} samples{part}, tracks resampled to {args.length}"


class _progress:
    """A tqdm bar on a terminal, nothing otherwise."""

    def __init__(self, total: int) -> None:
        self.bar = None
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc="folds", file=sys.stderr, leave=False)

    def update_to(self, done: int, total: int) -> None:
        if self.bar is not None:
            self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
