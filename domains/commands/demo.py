"""``kbsdm demo``: the main job, from the shipped knowledge to results.

Each of the dissertation's planners, run small, from the files in ``kb/``:

1. The reasoner: the intention prior P(interested | context) from the P-log
   rules of ``kb/intention``.
2. What knowledge buys: the CORPP comparison (learning, reasoning, planning
   and their combinations) on passers-by simulated from the same knowledge,
   with a plot.
3. LCORPP on the real LCORPP trajectories (LSTM out-of-fold outputs).
4. The dual-track dialog agent that augments ``kb/dialog``, against its
   baselines.
5. Object-property identification with a MOMDP built per query.
6. SARP: scene-graph reasoning guiding the target-search POMDP.
7. Tiger written in the knowledge vocabulary, solved to its known optimum.

Sections that need the data sets (3, 6) are skipped, with a message, when
``--data`` (default ``../shared/data``) lacks them.  ``--scale`` shrinks or
grows every trial count; ``kbsdm experiment NAME`` runs the full experiments.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from domains import SOLVE_CLOCK
from engine.commands import _json
from engine.commands._options import (
    choice_list,
    output_folder,
    positive_float,
    positive_int,
    seed,
)

#: Tiger's optimal value at discount 0.95 (../shared/models/REFERENCE.md, to its
#: 1e-3 precision; the closed bounds are 19.371368..., printed 19.3714)
TIGER_OPTIMUM = 19.3713

#: The demo's sections, in the order they run.
SECTIONS = ("reasoning", "corpp", "lcorpp", "dialog", "objects", "search", "tiger")

#: Each section's solver time limit per model, s, unless ``--timeout`` sets one for all.
SECTION_TIMEOUTS = {"corpp": 30.0, "lcorpp": 10.0, "dialog": 2.0, "objects": 5.0,
                    "search": 5.0, "tiger": 30.0}


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "demo",
        help="the main job on the shipped knowledge base",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--trials", type=positive_int, default=200, help="CORPP trials (default 200)")
    p.add_argument("--episodes", type=positive_int, default=40,
                   help="dialog trials per agent (default 40)")
    p.add_argument(
        "--sections", type=choice_list(SECTIONS, what="section"), default=list(SECTIONS),
        help=f"comma-separated sections to run (default all: {','.join(SECTIONS)})",
    )
    p.add_argument(
        "--scale", type=positive_float, default=1.0,
        help="multiply every section's trial count (default 1; e.g. 0.1 for a quick look)",
    )
    p.add_argument(
        "--epochs", type=positive_int, default=60,
        help="LSTM training epochs for the LCORPP section (default 60; the experiment uses 300)",
    )
    p.add_argument("--data", default=None, help="the dissertation's data folder (default ../shared/data)")
    p.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    p.add_argument(
        "--timeout", type=positive_float, default=None, metavar="S",
        help="solver time limit per model, s, in every section (default each section's own: "
        + ", ".join(f"{k} {v:g}" for k, v in SECTION_TIMEOUTS.items()) + ")",
    )
    p.add_argument("--out", type=output_folder, default="out",
                   help="folder for plots (default out/)")
    p.add_argument("--json", action="store_true", help="print one JSON object at the end")
    p.set_defaults(run=run)


def _say(quiet: bool, *lines: str) -> None:
    if not quiet:
        for line in lines:
            print(line, flush=True)


def _table(rows: list[list[str]], header: list[str]) -> list[str]:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    fmt = "  ".join(f"{{:<{w}}}" if i == 0 else f"{{:>{w}}}" for i, w in enumerate(widths))
    out = [fmt.format(*header), fmt.format(*("-" * w for w in widths))]
    out += [fmt.format(*r) for r in rows]
    return ["  " + line for line in out]


def reasoning_section(quiet: bool) -> dict[str, Any]:
    from engine.knowledge import load_kb, shipped_kb
    from engine.plog import load_plog

    from domains.intention.knowledge import classifier_source

    kb = load_kb(shipped_kb("intention"))
    program = load_plog(kb.plog_files)
    compiled = program.compile()
    classifier = classifier_source(program)
    times = compiled.attributes["time"]
    locations = compiled.attributes["location"]
    outputs = compiled.attributes["classifier"]
    rows, data = [], []
    for t, loc in itertools.product(times, locations):
        p = compiled.marginal("intention", {"time": t, "location": loc})["interested"]
        with_c = [
            compiled.marginal("intention", {"time": t, "location": loc, "classifier": c})["interested"]
            for c in outputs
        ]
        rows.append([t, loc, f"{p:.3f}", *(f"{x:.3f}" for x in with_c)])
        data.append({"time": t, "location": loc, "p": p, **{f"p_classifier_{c}": x for c, x in zip(outputs, with_c, strict=True)}})
    _say(
        quiet,
        "1. Reasoning: P(intention=interested | context) from kb/intention (P-log via ProbLog)",
        *_table(rows, ["time", "location", "no classifier", *(f"classifier={c}" for c in outputs)]),
        *_classifier_lines(classifier, "The classifier columns use"),
        "",
    )
    return {"prior": data, "prior_classifier": classifier}


def corpp_section(
    *, kb: str | None, trials: int, seed: int, timeout: float, out: Path | None, quiet: bool,
    number: str = "2. ", records: Callable[[list[dict[str, Any]]], None] | None = None,
) -> dict[str, Any]:
    """The CORPP comparison: a table, its figure in ``out/corpp.png`` (None: no
    figure), and the results (``corpp``, ``corpp_plot``, ``corpp_records``).
    ``number``: the demo's section number before the heading ("" alone);
    ``records``: given the tidy records after the table, before the figure."""
    from tqdm import tqdm

    from domains.intention.corpp import run_corpp
    from domains.intention.plots import strategy_bars
    from engine.knowledge import shipped_kb

    kb_path = kb or str(shipped_kb("intention"))
    _say(quiet, f"{number}CORPP: {trials} simulated passers-by (seed {seed}); kb {kb_path}")
    with tqdm(total=trials, disable=quiet, leave=False, desc="trials", file=sys.stderr) as bar:
        result = run_corpp(kb_path, trials=trials, seed=seed, solver_timeout=timeout, progress=lambda _: bar.update())
    rows = [
        [s.strategy, _cost_cell(s, result.metrics.get(s.strategy, {}).get("cost")), f"{s.accuracy:.3f}",
         f"{s.precision:.3f}", f"{s.recall:.3f}", f"{s.f1:.3f}"]
        for s in result.scores
    ]
    _say(
        quiet,
        *_table(rows, ["strategy", "cost (95% CI)", "accuracy", "precision", "recall", "F1"]),
        f"  L learning, R reasoning, P planning; {result.policies_solved} policies solved (one per prior).",
        *_classifier_lines(result.classifier),
    )
    if records is not None:  # (before the figure: a folder that cannot be written loses no result)
        records(result.records())
    # (the records' means and 95% intervals: F1 bootstrap, cost Student-t)
    plot = None if out is None else strategy_bars(
        out / "corpp.png", result.records(), [s.strategy for s in result.scores],
        title=f"CORPP strategies, {trials} trials, seed {seed} (error bars: 95% intervals)",
    )
    _say(quiet, *([f"  plot: {plot}"] if plot is not None else []), "")
    return {"corpp": result.to_dict(), "corpp_plot": None if plot is None else str(plot),
            "corpp_records": result.records()}


def _cost_cell(score: Any, metric: Any) -> str:
    """``mean ± half`` of the cost, or ``mean [low, high]`` where its interval is
    clipped (no cost is below 0: a few trials near 0 reached below it);
    ``mean (n=1)`` for a single trial, which has no interval."""
    if metric is not None and metric.get("n") == 1:
        return f"{score.cost_mean:.2f} (n=1)"
    if metric is None:
        return f"{score.cost_mean:.2f} ± {score.cost_ci:.2f}"
    low, high = metric["ci_low"], metric["ci_high"]
    if f"{score.cost_mean - low:.2f}" == f"{high - score.cost_mean:.2f}":
        return f"{score.cost_mean:.2f} ± {score.cost_ci:.2f}"
    return f"{score.cost_mean:.2f} [{low:.2f}, {high:.2f}]"


def _classifier_lines(classifier: Any, lead: str = "The classifier is simulated with") -> list[str]:
    """What a table says about its classifier: which rules, which rates
    (:func:`domains.intention.knowledge.classifier_source`)."""
    c = classifier or {}
    if not c.get("text"):
        return [f"  {lead} the confusion rates in the knowledge files."]
    if c["kind"] == "none":
        return [f"  {lead} no rates: " + c["text"]]
    lines = [f"  {lead} the rates of {', '.join(c['files'])} ({c['kind']}):",
             *(f"    {rule}" for rule in c["rules"])]
    if c["generated"]:
        was = f" ({'; '.join(c['replaced'])})" if c["replaced"] else ""
        lines.append(f"  It replaces classifier.plog's hand-set rates{was}; delete it to go back to them.")
    return lines


def _records_section(
    title: str, records: list[dict[str, Any]], metrics: list[str], notes: list[str], quiet: bool
) -> None:
    from domains.records import format_table

    heading = [title] if title else []
    _say(quiet, *heading, *("  " + line for line in format_table(records, metrics)), *("  " + n for n in notes), "")


def lcorpp_section(
    *, data: Path, trials: int, seed: int, epochs: int, cache: Path, timeout: float, quiet: bool
) -> dict[str, Any]:
    from tqdm import tqdm

    from domains.intention.lcorpp import demo_records

    _say(quiet, f"3. LCORPP on the real LCORPP trajectories: {trials} simulated passers-by (seed {seed})")
    with tqdm(total=trials, disable=quiet, leave=False, desc="trials", file=sys.stderr) as bar:
        records = demo_records(
            trials=trials, seed=seed, data=str(data), epochs=epochs, cache_dir=str(cache),
            progress=lambda i, n: bar.update(i - bar.n), solver_timeout=timeout,
        )
    _records_section(
        "", records, ["f1", "precision", "recall", "cost"],
        [
            "Each person walks a held-out real trajectory; the LSTM's out-of-fold output is the",
            "classifier evidence (cross-validation cached in " + str(cache) + ").",
        ],
        quiet,
    )
    return {"lcorpp": records}


def dialog_section(*, trials: int, seed: int, timeout: float, quiet: bool) -> dict[str, Any]:
    from domains.dialog.experiment import demo

    _say(quiet, f"4. Dual-track dialog that augments kb/dialog: {trials} simulated users per agent (seed {seed})")
    records = demo(trials=trials, seed=seed, timeout=timeout)
    _records_section(
        "", records, ["f1", "success", "qa_cost", "turns"],
        [f"A small KB (3 items x 3 recipients), {timeout:g} s SARSOP policies; the full experiment is",
         "`kbsdm experiment dialog` (docs/experiments/dialog.md)."],
        quiet,
    )
    return {"dialog": records}


def objects_section(
    *, data: Path, trials: int, seed: int, timeout: float, quiet: bool
) -> dict[str, Any]:
    from domains.objects.experiment import demo_records

    _say(quiet, f"5. Object-property identification (MOMDP per query): {trials} two-property queries per agent (seed {seed})")
    records = demo_records(data / "mpi", trials=trials, seed=seed, timeout=timeout)
    # (what ran, as its records say: a data folder without Sinapov14's
    # confusion counts also falls back to the synthetic set)
    real = all(r["condition"].get("dataset") != "synthetic" for r in records)
    _records_section(
        "", records, ["accuracy", "cost", "reward"],
        ["Sinapov14 confusion counts as shipped with the data (objects not held out here)."
         if real else f"No Sinapov14 confusion counts in {data / 'mpi'}: the synthetic "
         "data set, learned on the spot."],
        quiet,
    )
    return {"objects": records}


def search_section(
    *, data: Path, trials: int, seed: int, timeout: float, quiet: bool
) -> dict[str, Any]:
    from domains.search.experiment import demo_records

    folder = data / "sarp_scene_graphs"
    if not folder.is_dir():
        _say(quiet, f"6. SARP object search: skipped (no {folder}; it needs the AI2-THOR scene lists)", "")
        return {"search": []}
    _say(quiet, f"6. SARP object search: {trials} searches per room type (seed {seed})")
    records = demo_records(trials=trials, seed=seed, data_dir=data, timeout=timeout)
    _records_section(
        "", [r for r in records if r["condition"].get("room") == "all"], ["cost", "success"],
        ["Real AI2-THOR object lists per scene; the relations between objects are synthetic."],
        quiet,
    )
    return {"search": records}


def tiger_section(*, timeout: float, seed: int, quiet: bool) -> dict[str, Any]:
    from engine.compile import compile_kb
    from engine.knowledge import shipped_kb
    from planners.solvers import solve

    model = compile_kb(shipped_kb("tiger"))
    result = solve(model, "sarsop", timeout=timeout, gap=1e-3, seed=seed, clock=SOLVE_CLOCK)
    _say(
        quiet,
        "7. Tiger from kb/tiger: SARSOP bounds "
        f"[{result.lower:.4f}, {result.upper:.4f}] in {result.elapsed:.2f} s "
        f"(known optimum {TIGER_OPTIMUM} within 1e-3, REFERENCE.md)",
    )
    return {"tiger": {"lower": result.lower, "upper": result.upper, "seconds": result.elapsed}}


def run(args: argparse.Namespace) -> int:
    from domains.intention.data import default_data_dir

    quiet = bool(args.json)
    out = Path(args.out)
    data = Path(args.data) if args.data else default_data_dir()
    wanted = set(args.sections)
    scale = args.scale

    def n(default: int) -> int:
        return max(1, round(default * scale))

    def limit(section: str) -> float:
        return SECTION_TIMEOUTS[section] if args.timeout is None else args.timeout

    report: dict[str, Any] = {"seed": args.seed}
    if "reasoning" in wanted:
        report |= reasoning_section(quiet)
    if "corpp" in wanted:
        report |= corpp_section(kb=None, trials=n(args.trials), seed=args.seed, timeout=limit("corpp"), out=out,
                                quiet=quiet)
    if "lcorpp" in wanted:
        if (data / "lcorpp_trajectories").is_dir():
            report |= lcorpp_section(
                data=data, trials=n(100), seed=args.seed, epochs=args.epochs,
                cache=out / "cache" / "intention", timeout=limit("lcorpp"), quiet=quiet,
            )
        else:
            _say(quiet, f"3. LCORPP: skipped (no {data / 'lcorpp_trajectories'})", "")
    if "dialog" in wanted:
        report |= dialog_section(trials=n(args.episodes), seed=args.seed,
                                 timeout=limit("dialog"), quiet=quiet)
    if "objects" in wanted:
        report |= objects_section(data=data, trials=n(10), seed=args.seed,
                                  timeout=limit("objects"), quiet=quiet)
    if "search" in wanted:
        report |= search_section(data=data, trials=n(25), seed=args.seed,
                                 timeout=limit("search"), quiet=quiet)
    if "tiger" in wanted:
        report |= tiger_section(timeout=limit("tiger"), seed=args.seed, quiet=quiet)
    if quiet:
        print(_json.dumps(report, indent=2), end="")
        print()
    return 0

