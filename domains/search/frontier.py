"""Cost-success frontiers of the search agents: cost compared at equal success.

A POMDP agent's cost and success in Table 8.1 are one operating point: how
long its policy searches before it reports depends on the report's stake
(+-100 in the dissertation).  CORPP reporting earlier than SARP in a room
type is cheaper *and* less successful there, which Table 8.1's two columns
cannot rank.  This module runs the experiment at several stakes S (the
run-time parameter ``report_stake`` of ``kb/search/model.lp``; every agent's
POMDP compiled and solved at that stake, the same worlds at every stake) and
asks, for every operating point of a baseline (agent, stake): what does SARP
cost at the baseline's success?

SARP's answer is the lower boundary of the convex hull of its operating
points (:func:`cost_at_success`): an agent that, per episode, runs the
policy of stake S1 with probability q and that of S2 otherwise has exactly
the mixture of their expected cost and success, so every point of that
boundary is achievable by SARP itself.  Intervals are a paired bootstrap
over the trials (:func:`paired_bootstrap`): trial t is the same world for
every agent and stake, so one resampling of the trial indices is applied to
all of them.  Run::

    python -m domains.search.frontier --trials 1500 --seed 0 --stakes 50,70,100,150,200 \\
        --timeout 30 --policies DIR --plot DIR

The worlds are those of :mod:`domains.search.experiment` (real AI2-THOR object
lists, SYNTHETIC relations and placements).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["cost_at_success", "frontier_rows", "main", "paired_bootstrap", "run_stakes"]

#: (success, cost) of one operating point
Point = tuple[float, float]


def cost_at_success(points: Sequence[Point], success: float) -> float | None:
    """The least expected cost at which a mixture of ``points`` succeeds ``success`` often.

    ``points`` are one agent's operating points (success rate, mean cost).
    Randomising per episode between two of them gives the linear
    combination of their expected success and cost, so the answer is the
    least cost over single points succeeding at least ``success`` often and
    over pairs straddling it, interpolated at ``success``.  None when no
    point succeeds that often.
    """
    best: float | None = None
    for s_i, c_i in points:
        if s_i >= success and (best is None or c_i < best):
            best = c_i
    for s_i, c_i in points:
        for s_j, c_j in points:
            if s_i < success < s_j:
                q = (success - s_i) / (s_j - s_i)
                c = c_i + q * (c_j - c_i)
                if best is None or c < best:
                    best = c
    return best


def _means(costs: np.ndarray, hits: np.ndarray) -> Point:
    return float(hits.mean()), float(costs.mean())


def frontier_rows(
    outcomes: Mapping[tuple[str, str, int], tuple[np.ndarray, np.ndarray]],
    stakes: Sequence[int],
    rooms: Sequence[str],
    baselines: Sequence[str] = ("corpp", "uniform"),
    index: Mapping[str, np.ndarray] | None = None,
) -> list[dict[str, Any]]:
    """Per room and baseline operating point: SARP's cost at the baseline's success.

    ``outcomes[(agent, room, stake)] = (costs, hits)`` per trial; ``index``
    (room -> trial indices) resamples them (the bootstrap), None takes them
    as they are.  Rows hold the baseline's success and cost, SARP's cost at
    that success (None: SARP never succeeds that often) and the difference
    baseline minus SARP (positive: SARP cheaper).  ``room`` ``all`` pools the
    room types (each room's trials resampled within the room).
    """
    rows: list[dict[str, Any]] = []

    def pick(agent: str, room: str, stake: int) -> tuple[np.ndarray, np.ndarray]:
        if room == "all":
            parts = [pick(agent, r, stake) for r in rooms]
            return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
        costs, hits = outcomes[(agent, room, stake)]
        if index is not None:
            costs, hits = costs[index[room]], hits[index[room]]
        return costs, hits

    for room in [*rooms, "all"]:
        sarp = [_means(*pick("sarp", room, s)) for s in stakes]
        for agent in baselines:
            for stake in stakes:
                succ, cost = _means(*pick(agent, room, stake))
                c_sarp = cost_at_success(sarp, succ)
                rows.append({
                    "room": room, "agent": agent, "stake": stake, "success": succ,
                    "cost": cost, "sarp_cost": c_sarp,
                    "saving": None if c_sarp is None else cost - c_sarp,
                })
    return rows


def paired_bootstrap(
    outcomes: Mapping[tuple[str, str, int], tuple[np.ndarray, np.ndarray]],
    stakes: Sequence[int],
    rooms: Sequence[str],
    n_boot: int,
    seed: int,
    baselines: Sequence[str] = ("corpp", "uniform"),
) -> list[dict[str, Any]]:
    """:func:`frontier_rows` with 95 % percentile intervals of SARP's cost and the saving.

    Each replicate draws the trials of every room with replacement once and
    applies the draw to every agent and stake (the same worlds).  A
    replicate in which SARP never reaches the baseline's success counts as
    no saving there (``saving`` ``-inf``), so such rows get a lower limit of
    ``-inf``: the interval then says nothing.
    """
    rows = frontier_rows(outcomes, stakes, rooms, baselines)
    rng = np.random.default_rng([seed, 11])
    n = {r: outcomes[("sarp", r, stakes[0])][0].size for r in rooms}
    draws: list[list[float]] = [[] for _ in rows]
    sarp_draws: list[list[float]] = [[] for _ in rows]
    for _ in range(n_boot):
        index = {r: rng.integers(0, n[r], size=n[r]) for r in rooms}
        for i, row in enumerate(frontier_rows(outcomes, stakes, rooms, baselines, index)):
            draws[i].append(-np.inf if row["saving"] is None else row["saving"])
            sarp_draws[i].append(np.inf if row["sarp_cost"] is None else row["sarp_cost"])
    for row, d, sd in zip(rows, draws, sarp_draws):
        # (a limit interpolated next to an infinite draw is not a number; the
        # table prints it as "-")
        with np.errstate(invalid="ignore"):
            lo, hi = np.percentile(d, [2.5, 97.5]) if n_boot else (np.nan, np.nan)
            slo, shi = np.percentile(sd, [2.5, 97.5]) if n_boot else (np.nan, np.nan)
        row["saving_ci"] = [float(lo), float(hi)]
        row["sarp_cost_ci"] = [float(slo), float(shi)]
    return rows


def run_stakes(
    data_dir: str | Path | None,
    rooms: Sequence[str],
    stakes: Sequence[int],
    trials: int,
    seed: int,
    *,
    timeout: float,
    policies: str | Path | None,
    progress: Callable[[int], None] | None = None,
) -> dict[tuple[str, str, int], tuple[np.ndarray, np.ndarray]]:
    """Per-trial (costs, hits) of every agent, room type and stake.

    The data, potentials and worlds are built once (they do not depend on
    the stake); each stake gets its own compiled POMDP and policy.
    """
    from dataclasses import replace

    from domains.search.experiment import build_setup, compile_search, run

    base = build_setup(
        data_dir, rooms, seed, timeout=timeout, policies=policies, report_stake=stakes[0]
    )
    out: dict[tuple[str, str, int], tuple[np.ndarray, np.ndarray]] = {}
    for stake in stakes:
        setup = base
        if stake != base.report_stake:
            model = compile_search(base.kb, report_stake=stake)
            setup = replace(base, model=model, policy=base.solve(model), report_stake=stake,
                            scaled={}, cache={})
        res = run(setup, trials, seed, progress=progress)
        for (agent, room, _k), outs in res.items():
            out[(agent, room, stake)] = (
                np.array([o.cost for o in outs], dtype=float),
                np.array([float(o.success) for o in outs]),
            )
    return out


def _fmt(x: float | None, nd: int = 1) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.{nd}f}"


def table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The rows as a Markdown table."""
    lines = [
        "| room | baseline | stake | baseline success | baseline cost | SARP cost at that success [95 % CI] | saving [95 % CI] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ci = r.get("sarp_cost_ci", [np.nan, np.nan])
        sv = r.get("saving_ci", [np.nan, np.nan])
        lines.append(
            f"| {r['room']} | {r['agent']} | {r['stake']} | {r['success']:.3f} | {r['cost']:.1f} | "
            f"{_fmt(r['sarp_cost'])} [{_fmt(ci[0])}, {_fmt(ci[1])}] | "
            f"{_fmt(r['saving'])} [{_fmt(sv[0])}, {_fmt(sv[1])}] |"
        )
    return "\n".join(lines)


def points_table(
    outcomes: Mapping[tuple[str, str, int], tuple[np.ndarray, np.ndarray]],
    stakes: Sequence[int],
    rooms: Sequence[str],
    agents: Sequence[str] = ("sarp", "corpp", "uniform"),
) -> str:
    """Each agent's operating points (cost / success) per room type and stake."""
    head = "| room | agent | " + " | ".join(f"stake {s}" for s in stakes) + " |"
    lines = [head, "|" + "---|" * (2 + len(stakes))]
    for room in [*rooms, "all"]:
        for agent in agents:
            cells = []
            for s in stakes:
                rs = rooms if room == "all" else [room]
                c = np.concatenate([outcomes[(agent, r, s)][0] for r in rs])
                h = np.concatenate([outcomes[(agent, r, s)][1] for r in rs])
                cells.append(f"{c.mean():.1f} / {h.mean():.3f}")
            lines.append(f"| {room} | {agent} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(
    outcomes: Mapping[tuple[str, str, int], tuple[np.ndarray, np.ndarray]],
    stakes: Sequence[int],
    rooms: Sequence[str],
    folder: str | Path,
) -> Path:
    """Cost against success per room type, one line per agent over the stakes (PNG)."""
    from domains.plots import figure

    path = Path(folder) / "search_frontier.png"
    panels = [*rooms, "all"]
    ncols = min(3, len(panels))
    nrows = -(-len(panels) // ncols)
    title = "cost against success as the report's stake varies (SARP's stakes marked)"
    with figure(path, nrows, ncols, figsize=(4.0 * ncols, 3.6 * nrows), title=title) as (_, axes):
        flat = axes.ravel()
        for ax in flat[len(panels):]:
            ax.set_visible(False)
        for ax, room in zip(flat, panels):
            rs = rooms if room == "all" else [room]
            for agent, style in (("sarp", "o-"), ("corpp", "s-"), ("uniform", "^-"),
                                 ("predefined", "x")):
                if (agent, rs[0], stakes[0]) not in outcomes:
                    continue
                xs, ys = [], []
                for s in stakes:
                    c = np.concatenate([outcomes[(agent, r, s)][0] for r in rs])
                    h = np.concatenate([outcomes[(agent, r, s)][1] for r in rs])
                    xs.append(h.mean())
                    ys.append(c.mean())
                ax.plot(xs, ys, style, label=agent, markersize=4)
                if agent == "sarp":
                    for s, x, y in zip(stakes, xs, ys):
                        ax.annotate(str(s), (x, y), fontsize=6, xytext=(2, -8),
                                    textcoords="offset points")
            ax.set_title(room)
            ax.set_xlabel("success")
            ax.set_ylabel("cost")
            ax.grid(alpha=0.3)
        flat[0].legend(fontsize=7)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    from tqdm import tqdm

    from engine.commands._options import (
        output_file,
        output_folder,
        positive_float,
        positive_int,
    )
    from engine.commands._options import seed as seed_type

    ap = argparse.ArgumentParser(
        prog="python -m domains.search.frontier",
        description="cost of SARP at the success of each baseline operating point",
    )
    ap.add_argument("--trials", type=positive_int, default=200, help="trials per room type and stake")
    ap.add_argument("--seed", type=seed_type, default=0)
    ap.add_argument("--rooms", default="kitchen,living_room,bedroom,bathroom")
    ap.add_argument("--stakes", default="50,70,100,150,200",
                    help="report stakes S (+-S for a right / wrong report; 100 is the KB's)")
    ap.add_argument("--timeout", type=positive_float, default=30.0, help="work-clock seconds per solve")
    ap.add_argument("--policies", type=output_folder, default=None, metavar="DIR")
    ap.add_argument("--data", default=None, metavar="DIR")
    ap.add_argument("--bootstrap", type=positive_int, default=1000, help="paired bootstrap replicates")
    ap.add_argument("--json", type=output_file, default=None, metavar="FILE", help="write the rows as JSON lines")
    ap.add_argument("--plot", type=output_folder, default=None, metavar="DIR")
    args = ap.parse_args(argv)
    from engine.errors import EngineError

    try:
        rooms = [r.strip() for r in args.rooms.split(",") if r.strip()]
        try:
            stakes = [int(s) for s in args.stakes.split(",") if s.strip()]
        except ValueError:
            raise EngineError(f"--stakes must be integers, actual `{args.stakes}`") from None
        if not stakes or any(not 1 <= s <= 1000 for s in stakes):
            raise EngineError(f"--stakes must lie in 1..1000, actual `{args.stakes}`")
        with tqdm(total=args.trials * len(rooms) * len(stakes), file=sys.stderr,
                  desc="trials") as bar:
            outcomes = run_stakes(args.data, rooms, stakes, args.trials, args.seed,
                                  timeout=args.timeout, policies=args.policies,
                                  progress=bar.update)
    except EngineError as exc:
        print(exc, file=sys.stderr)
        return 1
    rows = paired_bootstrap(outcomes, stakes, rooms, args.bootstrap, args.seed)
    print(points_table(outcomes, stakes, rooms))
    print()
    print(table(rows))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            for r in rows:
                rec = {"experiment": "search_frontier", "seed": args.seed,
                       "trials": args.trials, **r}
                for key in ("saving_ci", "sarp_cost_ci"):  # strict JSON: no NaN / inf
                    rec[key] = [x if np.isfinite(x) else None for x in rec[key]]
                fh.write(json.dumps(rec) + "\n")
    if args.plot:
        print(f"plot: {plot(outcomes, stakes, rooms, args.plot)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
