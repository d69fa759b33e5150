"""Reliability of SARP's Pr(Q | V): is the probability it gives a location right?

For ``trials`` simulated worlds per room type (the experiment's own worlds,
potentials and detector, :func:`domains.search.experiment.build_setup`), the
robot looks at every location once, merges the local scene graphs and asks
Pr(Q | V).  Every (location, probability) pair goes into a bin of width 0.2;
a calibrated posterior puts the target in a bin's locations as often as the
bin's mean probability says.  Two posteriors are compared:

``clamped``
    :func:`engine.markov.posterior_target_location`: each detection clamped
    to its location, odds-ratio tables;
``noisy``
    :func:`domains.search.network.noisy_posterior`: the detector's rates in
    the network, tables scaled for one location per object (what the
    experiment uses);

each with the shipped detector and with a perfect one.  Run::

    python -m domains.search.calibration --trials 200 --seed 0 --rooms kitchen,bedroom

It also prints how often CORPP's hand-written rules hold in the same worlds
(:func:`rule_hits`).  The worlds are synthetic (see :mod:`domains.search.potentials`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

__all__ = ["main", "reliability", "report_time", "rule_hits"]

BINS = 5


def reliability(
    setup: Any, room: str, trials: int, seed: int, *, noisy: bool, perfect: bool
) -> dict[str, Any]:
    """Argmax accuracy, mean Pr(true location) and the binned reliability table."""
    from domains.search.network import noisy_posterior
    from domains.search.world import DetectorSpec, detect, make_world
    from engine.markov import posterior_target_location
    from engine.scene_graph import GlobalSceneGraph

    det = DetectorSpec(1.0, 0.0, 1.0) if perfect else setup.detector
    locs = setup.locations
    rng = np.random.default_rng([seed, 7, sum(ord(c) for c in room)])
    probs, hits, top = [], [], []
    for _ in range(trials):
        scenes = setup.scenes[room]
        scene = scenes[int(rng.integers(len(scenes)))]
        targets = [t for t in setup.targets[room] if t in scene.objects]
        target = targets[int(rng.integers(len(targets)))]
        world = make_world(scene, locs, setup.relations, setup.world_spec, rng)
        graph = GlobalSceneGraph()
        looks = []
        for loc in locs:
            looks.append(detect(world, loc, det, rng))
            graph = graph.merge(looks[-1])
        kw = dict(floor=setup.floor, min_relation=setup.min_relation)
        pots = setup.potentials[room]
        if noisy:
            p = noisy_posterior(
                graph,
                locs,
                pots,
                target,
                locs,
                accuracy=det.accuracy,
                false_positive=det.false_positive,
                looks=looks,
                presence=setup.presence.get(room),
                **kw,
            )
        else:
            p = posterior_target_location(graph, pots, target, locs, **kw)
        true = world.location_of(target)
        probs += [p[x] for x in locs]
        hits += [x == true for x in locs]
        top.append(max(locs, key=lambda x: p[x]) == true)
    pr, hit = np.array(probs), np.array(hits, dtype=float)
    idx = np.clip((pr * BINS).astype(int), 0, BINS - 1)
    rows = [
        {
            "bin": f"{b / BINS:.1f}-{(b + 1) / BINS:.1f}",
            "n": int((idx == b).sum()),
            "mean_p": float(pr[idx == b].mean()),
            "frequency": float(hit[idx == b].mean()),
        }
        for b in range(BINS)
        if (idx == b).any()
    ]
    return {
        "argmax_accuracy": float(np.mean(top)),
        "mean_p_true": float(pr[hit == 1].mean()),
        "bins": rows,
    }


def _means_by_label(
    arr: np.ndarray, labels: list[str], keys: tuple[str, ...]
) -> dict[str, tuple[float, float, float, int]]:
    """Per label: the mean of each of ``arr``'s three columns and the count."""
    out = {}
    for key in keys:
        m = np.array([x == key for x in labels], dtype=bool)
        if m.any():
            out[key] = (float(arr[m, 0].mean()), float(arr[m, 1].mean()),
                        float(arr[m, 2].mean()), int(m.sum()))
    return out


def report_time(
    setup: Any, room: str, trials: int, seed: int, agent: str
) -> dict[str, Any]:
    """At the moment of the report: the belief in the reported location vs the hit rate.

    Runs ``agent`` (``sarp``, ``uniform`` or ``corpp``) on the experiment's
    own worlds (the same seeds as :func:`domains.search.experiment.run`) and
    reads, at each report, ``b'`` and ``b`` of the reported location.  A
    policy reports when ``b'`` crosses its threshold; if ``b'`` is noisy the
    reports select its over-estimates (the winner's curse), so ``mean b'``
    above the hit rate means over-confidence at report time.  ``context``
    counts the reports made right after a Detected whose ``Pr(Q | V)`` raised
    the reported location above uniform (``raised``) or lowered it;
    ``agreement`` splits the reports by whether the episode's latest
    ``Pr(Q | V)`` (right before the report or earlier) had its argmax at the
    reported location.
    """
    from domains.search.experiment import _trial_rng, run_pomdp_agent
    from domains.search.world import make_world

    scenes = setup.scenes[room]
    k = len(setup.locations)
    rows = []
    agree: list[str] = []
    dropped: list[tuple[float, float, bool]] = []
    for t in range(trials):
        wrng = np.random.default_rng([seed, 2, sum(ord(c) for c in room), t])
        scene = scenes[int(wrng.integers(len(scenes)))]
        targets = [x for x in setup.targets[room] if x in scene.objects]
        target = targets[int(wrng.integers(len(targets)))]
        world = make_world(
            scene, setup.locations, setup.relations, setup.world_spec, wrng
        )
        trace: list[dict[str, Any]] = []
        out = run_pomdp_agent(
            setup, world, target, _trial_rng(seed, room, t, agent),
            agent=agent, room=room, trace=trace,
        )
        last = trace[-1]
        if not last["action"].startswith("report("):
            continue
        where = setup.locations.index(last["action"][7:-1])
        before = trace[-2] if len(trace) > 1 else None
        p_q = before.get("p_q") if before else None
        context = "none" if p_q is None else (
            "raised" if p_q[where] > 1.0 / k else "lowered"
        )
        earlier = [x["p_q"] for x in trace if x.get("p_q") is not None]
        latest = earlier[-1][where] if earlier else None
        agreed = "none" if not earlier else (
            "agreed" if int(np.argmax(earlier[-1])) == where else "disagreed"
        )
        rows.append(
            (last["b_acting"][where], last["b"][where], float(out.success), context)
        )
        agree.append(agreed)
        if context == "none" and latest is not None:
            # was the robot at the reported location when it missed?
            missed_at = before["obs"][4:].split(",")[0]
            dropped.append((latest, float(out.success), missed_at == last["action"][7:-1]))
    arr = np.array([r[:3] for r in rows]) if rows else np.zeros((0, 3))
    ctx = [r[3] for r in rows]
    bins = []
    for lo, hi in ((0.0, 0.8), (0.8, 0.9), (0.9, 0.95), (0.95, 1.01)):
        m = (arr[:, 0] >= lo) & (arr[:, 0] < hi)
        if m.any():
            mean_b, hit = float(arr[m, 0].mean()), float(arr[m, 2].mean())
            bins.append((lo, hi, mean_b, hit, int(m.sum())))
    by_ctx = _means_by_label(arr, ctx, ("none", "raised", "lowered"))
    by_agree = _means_by_label(arr, agree, ("agreed", "disagreed", "none"))
    return {
        "reports": len(rows),
        "mean_b_acting": float(arr[:, 0].mean()) if rows else float("nan"),
        "mean_b": float(arr[:, 1].mean()) if rows else float("nan"),
        "hit": float(arr[:, 2].mean()) if rows else float("nan"),
        "bins": bins,
        "context": by_ctx,
        # split by the latest Pr(Q | V) of the episode (whenever applied):
        # its argmax is the reported location ("agreed") or not; "none": no
        # Pr(Q | V) in the episode.  Values (mean b', mean b, hit rate, n).
        "agreement": by_agree,
        # reports after NotDetected (b' = b) in episodes that applied Pr(Q | V)
        # before: the latest Pr(Q | V) of the reported location, and the hits
        "dropped": {
            "n": len(dropped),
            "mean_p_q": float(np.mean([d[0] for d in dropped])) if dropped else None,
            "lowered": int(sum(d[0] < 1.0 / k for d in dropped)),
            "hit_lowered": float(np.mean([d[1] for d in dropped if d[0] < 1.0 / k]))
            if any(d[0] < 1.0 / k for d in dropped) else None,
            "hit_raised": float(np.mean([d[1] for d in dropped if d[0] >= 1.0 / k]))
            if any(d[0] >= 1.0 / k for d in dropped) else None,
            # of the lowered ones: the miss came at the reported location
            "lowered_missed_there": int(sum(d[2] for d in dropped if d[0] < 1.0 / k)),
        },
    }


def rule_hits(setup: Any, room: str, trials: int, seed: int) -> dict[str, float]:
    """How often CORPP's rules hold in the simulated worlds of one room type.

    ``at_label``: the target stands at the location the map labels with its
    rule partner; ``at_partner``: it stands with the partner itself; ``map``:
    the partner stands at its label.  Compare with the rules' 0.7 / 0.8.
    """
    from domains.search.world import make_world

    rng = np.random.default_rng([seed, 8, sum(ord(c) for c in room)])
    at_label = at_partner = kept = n = 0
    for _ in range(trials):
        scenes = setup.scenes[room]
        scene = scenes[int(rng.integers(len(scenes)))]
        targets = [t for t in setup.targets[room] if t in scene.objects]
        target = targets[int(rng.integers(len(targets)))]
        world = make_world(
            scene, setup.locations, setup.relations, setup.world_spec, rng
        )
        for partner in setup.rules.get(target, {}):
            if partner not in world.map_labels:
                continue
            n += 1
            here = world.location_of(target)
            at_label += here == world.map_labels[partner]
            at_partner += here == world.location_of(partner)
            kept += world.location_of(partner) == world.map_labels[partner]
    n = max(n, 1)
    return {"at_label": at_label / n, "at_partner": at_partner / n, "map": kept / n}


def main(argv: Sequence[str] | None = None) -> int:
    """Print the reliability tables (markdown) for both posteriors and detectors."""
    from domains.search.experiment import build_setup
    from engine.errors import EngineError

    from engine.commands._options import (
        output_folder,
        positive_float,
        positive_int,
    )
    from engine.commands._options import seed as seed_type

    ap = argparse.ArgumentParser(
        prog="python -m domains.search.calibration", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--trials", type=positive_int, default=200)
    ap.add_argument("--seed", type=seed_type, default=0)
    ap.add_argument("--rooms", default="kitchen,bedroom")
    ap.add_argument("--data", default=None, metavar="DIR")
    ap.add_argument(
        "--report-time",
        action="store_true",
        help="also run the experiment's agents and compare b' at the report with "
        "the hit rate (needs a solved policy: --timeout, --policies)",
    )
    ap.add_argument(
        "--variants",
        action="store_true",
        help="also run SARP variants on the experiment's worlds: the context "
        "dropped at NotDetected, without the target's relations, and Pr(Q | V) "
        "recomputed after every look (a diagnostic, not Algorithm 4); cost / "
        "success per room with the uniform POMDP",
    )
    ap.add_argument(
        "--only-variants",
        action="store_true",
        help="with --variants: skip the reliability, rule and report-time tables "
        "(for a long variants run)",
    )
    ap.add_argument("--timeout", type=positive_float, default=30.0)
    ap.add_argument("--policies", type=output_folder, default=None, metavar="DIR")
    args = ap.parse_args(argv)
    if args.only_variants and not args.variants:
        ap.error("--only-variants needs --variants")
    rooms = [r for r in args.rooms.split(",") if r]
    try:
        setup = build_setup(
            args.data,
            rooms,
            args.seed,
            timeout=args.timeout if args.report_time or args.variants else 1.0,
            policies=args.policies if args.report_time or args.variants else None,
        )
    except EngineError as exc:
        print(exc.render(), file=sys.stderr)
        return 1
    if args.only_variants:
        print(variants_table(setup, rooms, args.trials, args.seed))
        return 0
    print(
        "| room | posterior | detector | argmax acc. | mean Pr(true) | bins: "
        "mean Pr -> frequency (n) |"
    )
    print("|---|---|---|---|---|---|")
    for room in rooms:
        for noisy in (False, True):
            for perfect in (False, True):
                r = reliability(
                    setup, room, args.trials, args.seed, noisy=noisy, perfect=perfect
                )
                cells = "; ".join(
                    f"{b['mean_p']:.2f} -> {b['frequency']:.2f} ({b['n']})"
                    for b in r["bins"]
                )
                print(
                    f"| {room} | {'noisy' if noisy else 'clamped'} | "
                    f"{'perfect' if perfect else 'shipped'} | "
                    f"{r['argmax_accuracy']:.3f} | {r['mean_p_true']:.3f} | {cells} |"
                )
    print()
    print(
        "| room | target at its rule partner's map label | target with the "
        "partner | partner at its label |"
    )
    print("|---|---|---|---|")
    for room in rooms:
        h = rule_hits(setup, room, args.trials, args.seed)
        print(
            f"| {room} | {h['at_label']:.3f} | {h['at_partner']:.3f} | {h['map']:.3f} |"
        )
    if args.report_time:
        print()
        print(
            "| room | agent | reports | mean b' | mean b | hit rate | after a raising "
            "Pr(Q \\| V): b' / hit (n) | after a lowering one | after NotDetected |"
        )
        print("|---|---|---|---|---|---|---|---|---|")
        drops: list[tuple[str, str, dict[str, Any]]] = []
        agrees: list[tuple[str, str, dict[str, Any]]] = []
        for room in rooms:
            for agent in ("sarp", "uniform", "corpp"):
                r = report_time(setup, room, args.trials, args.seed, agent)
                cells = [
                    (
                        f"{r['context'][c][0]:.3f} / {r['context'][c][2]:.3f} "
                        f"({r['context'][c][3]})"
                    )
                    if c in r["context"]
                    else "-"
                    for c in ("raised", "lowered", "none")
                ]
                print(
                    f"| {room} | {agent} | {r['reports']} | {r['mean_b_acting']:.3f} | "
                    f"{r['mean_b']:.3f} | {r['hit']:.3f} | {' | '.join(cells)} |"
                )
                drops.append((room, agent, r["dropped"]))
                agrees.append((room, agent, r["agreement"]))
        print()
        print(
            "Reports right after NotDetected (b' = b) in episodes where Pr(Q | V) "
            "was applied before: the latest Pr(Q | V) of the reported location"
        )
        print()
        print(
            "| room | agent | n | mean latest Pr(Q \\| V) | lowered (< 1/K): n, "
            "hit rate | lowered: missed at the reported location | raised: hit rate |"
        )
        print("|---|---|---|---|---|---|---|")
        for room, agent, d in drops:
            if not d["n"]:
                continue
            hl = "-" if d["hit_lowered"] is None else f"{d['hit_lowered']:.3f}"
            hr = "-" if d["hit_raised"] is None else f"{d['hit_raised']:.3f}"
            print(
                f"| {room} | {agent} | {d['n']} | {d['mean_p_q']:.3f} | "
                f"{d['lowered']}, {hl} | {d['lowered_missed_there']} | {hr} |"
            )
        print()
        print(
            "SARP's reports split by the episode's latest Pr(Q | V): its argmax at "
            "the reported location (agreed) or not; b' / b / hit (n)"
        )
        print()
        print("| room | context agreed | context disagreed | no context |")
        print("|---|---|---|---|")
        for room, agent, g in agrees:
            if agent != "sarp":
                continue
            cells = [
                f"{g[c][0]:.3f} / {g[c][1]:.3f} / {g[c][2]:.3f} ({g[c][3]})"
                if c in g else "-"
                for c in ("agreed", "disagreed", "none")
            ]
            print(f"| {room} | {' | '.join(cells)} |")
    if args.variants:
        print()
        print(variants_table(setup, rooms, args.trials, args.seed))
    return 0


def variants(
    setup: Any, rooms: Sequence[str], trials: int, seed: int
) -> dict[str, dict[str, tuple[float, float]]]:
    """``{variant: {room: (mean cost, success rate)}}`` on the experiment's worlds.

    ``sarp`` (as in the experiment), ``sarp, context dropped at NotDetected``
    (``Setup.carry_context`` False: ``b`` is the filter of the observations
    alone, so ``b' = b`` forgets the context), ``sarp, no relations`` (the
    network reads only which types were detected where), ``sarp, context
    recomputed`` (the :attr:`~domains.search.experiment.Setup.keep_context`
    diagnostic: ``Pr(Q | V)`` recomputed and applied after NotDetected too --
    not Algorithm 4) and ``uniform``.  Same seeds, worlds and noise streams
    as :func:`domains.search.experiment.run`.
    """
    from domains.search.experiment import run

    def summary(out: Any, agent: str) -> dict[str, tuple[float, float]]:
        res = {}
        for room in rooms:
            got = out[(agent, room, 0)]
            res[room] = (
                float(np.mean([o.cost for o in got])),
                float(np.mean([o.success for o in got])),
            )
        allr = [o for room in rooms for o in out[(agent, room, 0)]]
        res["all"] = (
            float(np.mean([o.cost for o in allr])),
            float(np.mean([o.success for o in allr])),
        )
        return res

    def sarp_with(**flags: bool) -> dict[str, tuple[float, float]]:
        # a copy of the setup with other flags; the caches are keyed by them
        return summary(run(replace(setup, **flags), trials, seed, agents=("sarp",)), "sarp")

    base = run(setup, trials, seed, agents=("sarp", "uniform"))
    table = {"sarp": summary(base, "sarp")}
    table["sarp, context dropped at NotDetected"] = sarp_with(carry_context=False)
    table["sarp, no relations"] = sarp_with(relation_evidence=False)
    table["sarp, the target's relations alone"] = sarp_with(partner_relations=False)
    table["sarp, context recomputed after every look (not Algorithm 4)"] = sarp_with(
        keep_context=True
    )
    table["uniform"] = summary(base, "uniform")
    return table


def variants_table(setup: Any, rooms: Sequence[str], trials: int, seed: int) -> str:
    """:func:`variants` as a markdown table of cost / success."""
    got = variants(setup, rooms, trials, seed)
    cols = [*rooms, "all"]
    lines = [
        "| variant | " + " | ".join(cols) + " |",
        "|---|" + "---|" * len(cols),
    ]
    for name, res in got.items():
        cells = [f"{res[c][0]:.1f} / {res[c][1]:.3f}" for c in cols]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
