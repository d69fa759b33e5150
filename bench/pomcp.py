"""POMCP on RockSample(7, 8) and (11, 11): mean discounted return with a 95 % CI.

The generative simulator is :mod:`domains.rocksample` (standard layouts of
SARSOP's RockSample_7_8 / RockSample_11_11 pomdpx files); the planner is
:class:`planners.solvers.pomcp.POMCP` with a particle belief.  The result is
set against

* the offline lower bound at the initial belief: C++ SARSOP's from
  ``REFERENCE.md`` (60 CPU s), and kbsdm's own solver's when a
  ``bench/solvers.py --json`` file is given with ``--solvers-json``;
* the figures Silver & Veness (2010, Table 1) publish for POMCP.

Two kinds of search (``--knowledge``, both may be given):

``plain``
    UCT over the legal actions, rollouts with ``--rollout`` (by default
    :meth:`RockSample.rollout_policy`).
``preferred``
    Silver & Veness's domain knowledge: :class:`domains.rocksample.RockSamplePrior`
    as the tree prior (a preferred action starts a new node with
    ``--prior-count`` visits of value ``--prior-value``) and as the rollout
    policy (uniform over the preferred actions).

The belief (``--belief``): ``particles`` (POMCP's particle filter; by default
as many particles as simulations per step, plus ``simulations / 16``
transformed particles after every real step: the settings of Silver &
Veness's released experiment, ``NumStartStates = 2^i``,
``NumTransforms = 2^(i-4)``) or ``exact`` (the exact factored posterior of
:class:`domains.rocksample.RockSampleBelief`: what the particle belief costs).

Usage::

    python bench/pomcp.py                                # both sizes
    python bench/pomcp.py --sizes 7x8 --episodes 50 --simulations 1024,4096 \
        --knowledge plain,preferred --json out.json
    python bench/pomcp.py --quick                        # a short smoke run
    python bench/pomcp.py --paired exact.json particles.json   # per-episode differences
    python bench/pomcp.py --adjust run.json              # mean adjusted for good rocks
    python bench/pomcp.py --join part1.json part2.json --json run.json   # a run made in parts

Times are wall-clock seconds of this machine under whatever else runs on it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

REFERENCE = REPO.parent / "shared" / "models" / "REFERENCE.md"

#: Silver & Veness (2010), Table 1: POMCP's mean discounted return (± s.e.)
#: on RockSample, with the model file that holds the same instance.  Quoted
#: from issue 4; not verified against the paper here (its table was not found).
PUBLISHED = {
    (7, 8): {"pomcp": "20.71 ± 0.21", "model": "RockSample_7_8.pomdpx"},
    (11, 11): {"pomcp": "20.01 ± 0.23", "model": "RockSample_11_11.pomdpx"},
}


def reference_lower(model_name: str) -> float | None:
    from bench.solvers import read_reference

    ref = read_reference(REFERENCE).get(model_name)
    return ref["lower"] if ref else None


def _report_rows(path: Path, where: str, script: str) -> tuple[Any, list[Any]]:
    """The JSON report at ``path`` and its ``results`` list, or one error line
    (SystemExit) that starts with ``where`` and names the ``script`` that writes one."""
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise SystemExit(f"{where}: not a JSON report ({exc})") from None
    rows = data.get("results") if isinstance(data, dict) else None
    if not isinstance(rows, list):
        raise SystemExit(f"{where}: not a {script} report (no 'results' list; "
                         f"write one with {script} --json)")
    return data, rows


def _load_solvers(path: Path) -> dict[str, Any]:
    """A ``bench/solvers.py --json`` report, or one error line (SystemExit).

    The report must be a JSON object with a ``results`` list of objects; a
    row's ``solvers`` (where given) an object, its ``sarsop`` entry an object
    whose ``final`` (where given) holds numbers ``lower``, ``upper`` and
    ``seconds``.
    """
    where = f"--solvers-json: {path}"
    data, rows = _report_rows(path, where, "bench/solvers.py")
    for i, row in enumerate(rows):
        if not isinstance(row, dict):
            raise SystemExit(f"{where}: row {i} is not an object")
        solvers = row.get("solvers", {})
        if not isinstance(solvers, dict):
            raise SystemExit(f"{where}: row {i}: 'solvers' is not an object")
        sarsop = solvers.get("sarsop", {})
        if not isinstance(sarsop, dict):
            raise SystemExit(f"{where}: row {i}: 'solvers.sarsop' is not an object")
        final = sarsop.get("final")
        if final:
            bad = ([k for k in ("lower", "upper", "seconds")
                    if not isinstance(final.get(k), (int, float)) or isinstance(final.get(k), bool)]
                   if isinstance(final, dict) else ["(not an object)"])
            if bad:
                raise SystemExit(f"{where}: row {i}: 'solvers.sarsop.final' lacks the "
                                 f"number{'s' if len(bad) > 1 else ''} {', '.join(bad)}")
    return data


def kbsdm_lower(path: Path | None, model_name: str) -> dict[str, Any] | None:
    """kbsdm SARSOP's final bounds on ``model_name`` in a ``bench/solvers.py --json``
    report (None: no file, or no such row); a malformed file is one error line."""
    if path is None or not path.exists():
        return None
    data = _load_solvers(path)
    for row in data.get("results", []):
        if row.get("model") == model_name and "solvers" in row:
            res = row["solvers"].get("sarsop", {})
            final = res.get("final")
            if final:
                return {"lower": final["lower"], "upper": final["upper"],
                        "seconds": final["seconds"], "source": str(path)}
    return None


def run(n: int, k: int, *, episodes: int, simulations: int, rollout: str, seed: int,
        n_particles: int | None = None, chunk: int = 5, on_chunk: Any = None,
        knowledge: str = "plain", prior_count: int = 10, prior_value: float = 20.0,
        belief: str = "particles", reinvigorate: str = "always",
        reinvigoration: float = 1.0 / 16.0, on_episode: Any = None) -> dict[str, Any]:
    """Episodes in chunks of ``chunk`` (chunk i uses seed ``seed + i``).

    ``knowledge``: ``"plain"`` (rollouts with ``rollout``) or ``"preferred"``
    (the preferred-action prior in the tree and in the rollouts; ``rollout``
    is then not used).

    ``n_particles`` None: as many as ``simulations``.  ``belief``:
    ``"particles"`` or ``"exact"`` (:class:`RockSampleBelief`).

    ``on_chunk(partial_row)`` is called after each chunk so that a long run
    leaves partial results behind; ``on_episode()`` after each episode (a
    progress bar; it changes nothing in the results).
    """
    import numpy as np

    from domains.rocksample import RockSample, RockSampleBelief, RockSamplePrior
    from planners.simulate import confidence_interval, simulate
    from planners.solvers.pomcp import POMCP

    rs = RockSample.standard(n, k)
    n_particles = simulations if n_particles is None else n_particles
    policy = rs.rollout_policy if rollout == "heuristic" else "random"
    returns: list[float] = []
    lengths: list[int] = []
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    row: dict[str, Any] = {}
    for i, start in enumerate(range(0, episodes, chunk)):
        m = min(chunk, episodes - start)
        if knowledge == "preferred":
            options: dict[str, Any] = {"prior": RockSamplePrior(rs), "rollout": "preferred",
                                       "prior_count": prior_count, "prior_value": prior_value}
        else:
            options = {"rollout": policy}
        if belief == "exact":
            options["belief"] = RockSampleBelief(rs)
        planner = POMCP(rs, n_simulations=simulations, exploration=rs.reward_range,
                        n_particles=n_particles, reinvigorate=reinvigorate,
                        reinvigoration=reinvigoration, seed=seed + i, **options)
        result = simulate(rs, planner, episodes=m, seed=seed + i,
                          progress=(None if on_episode is None
                                    else lambda done, total: on_episode()))
        returns.extend(float(x) for x in result.returns)
        lengths.extend(int(x) for x in result.lengths)
        mean, half = confidence_interval(returns)
        seconds = time.perf_counter() - t0
        cpu = time.process_time() - cpu0
        row = {
            "size": [n, k], "states": rs.n_states, "episodes": len(returns),
            "episodes_planned": episodes, "simulations_per_step": simulations,
            "knowledge": knowledge,
            "rollout": "preferred" if knowledge == "preferred" else rollout,
            "prior": ({"count": prior_count, "value": prior_value}
                      if knowledge == "preferred" else None),
            "belief": belief,
            "particles": n_particles if belief == "particles" else None,
            "reinvigorate": reinvigorate if belief == "particles" else None,
            "transforms_per_step": (max(1, round(reinvigoration * n_particles))
                                    if belief == "particles" else None),
            "seed": seed, "chunk": chunk,
            "mean": mean, "half_width": half, "ci95": [mean - half, mean + half],
            "std": float(np.std(returns, ddof=1)) if len(returns) > 1 else None,  # undefined for one
            "mean_length": float(np.mean(lengths)),
            "seconds": round(seconds, 1), "cpu_seconds": round(cpu, 1),
            "cpu_seconds_per_step": round(cpu / max(sum(lengths), 1), 4),
            # unrounded: --join recomputes the statistics from them (rounded
            # returns gave a joined mean off the one-go run's in the 7th digit)
            "returns": list(returns),
            "lengths": list(lengths),
        }
        if on_chunk is not None:
            on_chunk(row)
    return row


def to_records(report: dict[str, Any]) -> list[dict[str, Any]]:
    """Tidy records (:mod:`domains.records`) of a report's rows: one per configuration.

    Metrics: the discounted return and the episode length (mean, Student-t
    95 % interval, episodes).
    """
    from domains.records import mean_metric, record

    out = []
    for r in report["results"]:
        condition = {"instance": "RockSample(%d,%d)" % tuple(r["size"]),
                     "simulations_per_step": r["simulations_per_step"],
                     "belief": r.get("belief", "particles"), "particles": r["particles"],
                     "reinvigorate": r.get("reinvigorate"), "prior": r["prior"],
                     "rollout": r["rollout"]}
        metrics = {"discounted_return": mean_metric(r["returns"])}
        if "lengths" in r:
            metrics["steps"] = mean_metric(r["lengths"])
        out.append(record("pomcp_rocksample", f"pomcp-{r['knowledge']}", condition, metrics,
                          r["seed"]))
    return out


def paired_difference(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Mean of ``a``'s minus ``b``'s returns, episode by episode, with its 95 % CI.

    Two rows of the same instance, seed, chunk size and number of episodes
    play every episode in the same world (``simulate`` spawns episode i's
    world seed from the chunk's seed), so the difference per episode removes
    the variation between rock configurations: its interval is the one to
    read when two settings are compared (e.g. ``--belief exact`` against
    ``particles``).

    Raises
    ------
    ValueError
        The rows differ in instance, seed, chunk or episodes (not paired).
    """
    import numpy as np

    from planners.simulate import confidence_interval

    for key in ("size", "seed", "chunk", "episodes"):
        if a.get(key) != b.get(key):
            raise ValueError(f"rows are not paired: {key} {a.get(key)} vs {b.get(key)} "
                             "(run both with the same --sizes, --seed, --chunk, --episodes)")
    diff = np.asarray(a["returns"], dtype=np.float64) - np.asarray(b["returns"], dtype=np.float64)
    mean, half = confidence_interval(diff)
    return {"episodes": int(diff.size), "mean_difference": mean, "half_width": half,
            "ci95": [mean - half, mean + half],
            "same_return": int(np.sum(np.abs(diff) < 1e-9))}


#: Row fields two parts of one run must share (besides seeds that continue).
_SAME_SETTINGS = ("size", "simulations_per_step", "knowledge", "rollout", "prior", "belief",
                  "particles", "reinvigorate", "transforms_per_step", "chunk")


def join_rows(parts: list[dict[str, Any]]) -> dict[str, Any]:
    """One row from rows of one run made in parts: the episodes of a single longer run.

    Chunk ``i`` of a run plays with seed ``seed + i``, so a part started at
    ``--seed s + c`` (``c`` the chunks before it) plays the very episodes the
    one-go run plays from its chunk ``c`` on.  The parts must share every
    setting, and each but the last must end on a whole chunk with its next
    part's seed continuing its chunks; the returns are concatenated and the
    statistics recomputed (times summed).

    Raises
    ------
    ValueError
        The parts differ in a setting, or a seed does not continue.
    """
    import numpy as np

    from planners.simulate import confidence_interval

    if not parts:
        raise ValueError("nothing to join")
    first = parts[0]
    for prev, part in zip(parts, parts[1:]):
        for key in _SAME_SETTINGS:
            if part.get(key) != first.get(key):
                raise ValueError(f"parts of different runs: {key} {first.get(key)} vs "
                                 f"{part.get(key)}")
        chunk, done = prev["chunk"], prev["episodes"]
        if done % chunk:
            raise ValueError(f"a part of {done} episodes does not end on a whole chunk of "
                             f"{chunk}: the next part cannot continue it")
        if part["seed"] != prev["seed"] + done // chunk:
            raise ValueError(f"seed {part['seed']} does not continue a part of {done} "
                             f"episodes from seed {prev['seed']} (expected "
                             f"{prev['seed'] + done // chunk})")
    returns = [x for part in parts for x in part["returns"]]
    lengths = [x for part in parts for x in part["lengths"]]
    mean, half = confidence_interval(returns)
    cpu = sum(part["cpu_seconds"] for part in parts)
    row = {key: first[key] for key in first if key not in ("returns", "lengths")}
    row.update({
        "episodes": len(returns), "episodes_planned": len(returns),
        "mean": mean, "half_width": half, "ci95": [mean - half, mean + half],
        "std": float(np.std(returns, ddof=1)) if len(returns) > 1 else None,  # undefined for one
        "mean_length": float(np.mean(lengths)),
        "seconds": round(sum(part["seconds"] for part in parts), 1),
        "cpu_seconds": round(cpu, 1),
        "cpu_seconds_per_step": round(cpu / max(sum(lengths), 1), 4),
        "returns": returns, "lengths": lengths,
        "joined_from": [{"seed": part["seed"], "episodes": part["episodes"]} for part in parts],
    })
    return row


#: Row fields the commands reading reports (--paired, --adjust, --join) use.
_ROW_FIELDS = ("size", "seed", "chunk", "episodes", "returns", "lengths", "mean", "ci95",
               "simulations_per_step", "knowledge", "seconds", "cpu_seconds")


def _load_report(path: Path, flag: str) -> dict[str, Any]:
    """A report this script wrote with ``--json``, or one error line (SystemExit).

    The report must be a JSON object with a ``results`` list of rows, each
    an object holding the fields in ``_ROW_FIELDS``.
    """
    data, rows = _report_rows(path, f"{flag}: {path}", "bench/pomcp.py")
    for i, row in enumerate(rows):
        missing = ([k for k in _ROW_FIELDS if k not in row] if isinstance(row, dict)
                   else ["(not an object)"])
        if missing:
            raise SystemExit(f"{flag}: {path}: row {i} lacks {', '.join(missing)}")
    return data


def _join(paths: list[Path], out: Path) -> None:
    reports = [_load_report(path, "--join") for path in paths]
    n_rows = {len(r["results"]) for r in reports}
    if len(n_rows) != 1:
        raise SystemExit("--join: the reports hold different numbers of rows")
    try:
        rows = [join_rows([r["results"][i] for r in reports]) for i in range(n_rows.pop())]
    except ValueError as exc:
        raise SystemExit(f"--join: {exc}") from None
    except KeyError as exc:
        raise SystemExit(f"--join: a row lacks the field {exc}") from None
    joined = {"command": " | ".join(str(r.get("command", "?")) for r in reports),
              "machine": reports[0].get("machine"), "joined": [str(p) for p in paths],
              "results": rows}
    out.write_text(json.dumps(joined, indent=1))
    for r in rows:
        print(f"RockSample({r['size'][0]},{r['size'][1]}) {r['simulations_per_step']} "
              f"{r['knowledge']} {r.get('belief', 'particles')} seed {r['seed']}: "
              f"{r['episodes']} episodes, mean {r['mean']:.3f} "
              f"{_ci(r['ci95'])} -> {out}")


def world_good_rocks(n: int, k: int, *, seed: int, chunk: int, episodes: int) -> list[int]:
    """Number of good rocks in each episode's world, as :func:`run` plays them.

    ``simulate`` draws episode i's initial state first from its own world
    seed, whatever the agent does, so an agent that leaves at once (east
    until the exit) replays the same worlds cheaply; the first recorded
    state holds the rock values.
    """
    from domains.rocksample import EAST, RockSample
    from planners.simulate import simulate

    class _Leave:
        def reset(self, prior: Any = None, *, seed: Any = None) -> None:
            pass

        def act(self) -> int:
            return EAST

        def observe(self, o: Any) -> None:
            pass

    rs = RockSample.standard(n, k)
    out: list[int] = []
    for i, start in enumerate(range(0, episodes, chunk)):
        m = min(chunk, episodes - start)
        result = simulate(rs, _Leave(), episodes=m, seed=seed + i, record=True)
        out.extend(bin(h.steps[0].s[2]).count("1") for h in result.histories)
    return out


def good_rock_adjusted(row: dict[str, Any]) -> dict[str, Any]:
    """The row's mean return adjusted for its worlds' luck (a regression estimator).

    Each rock is good with the simulator's ``p_good`` (1/2 in the
    benchmark), so a world holds k * p_good good rocks on average; a row's worlds may hold more or fewer, and
    the return grows with them.  Regressing the returns on (good rocks -
    k/2) gives the intercept: the mean return at the average number of good
    rocks, with a Student-t 95 % interval on n - 2 degrees of freedom.  It
    estimates the same quantity as the plain mean, with the known mean of
    the covariate removing part of the worlds' variation.
    """
    import numpy as np
    from scipy import stats

    from domains.rocksample import RockSample

    n_, k = row["size"]
    expected = k * RockSample.standard(n_, k).p_good  # mean good rocks per world
    returns = np.asarray(row["returns"], dtype=np.float64)
    m = returns.size
    if m < 3:
        raise ValueError(f"the regression needs at least 3 episodes, the row has {m}")
    good = np.asarray(world_good_rocks(n_, k, seed=row["seed"], chunk=row["chunk"],
                                       episodes=len(returns)), dtype=np.float64)
    x = np.column_stack([np.ones(m), good - expected])
    coef, *_ = np.linalg.lstsq(x, returns, rcond=None)
    resid = returns - x @ coef
    var = float(resid @ resid) / (m - 2) * np.linalg.inv(x.T @ x)
    half = float(stats.t.ppf(0.975, m - 2)) * float(np.sqrt(var[0, 0]))
    return {"episodes": m, "mean_good_rocks": float(good.mean()), "expected_good_rocks": expected,
            "slope_per_good_rock": float(coef[1]), "adjusted_mean": float(coef[0]),
            "half_width": half, "ci95": [float(coef[0]) - half, float(coef[0]) + half]}


def _print_adjusted(paths: list[Path]) -> None:
    for path in paths:
        for i, r in enumerate(_load_report(path, "--adjust")["results"]):
            try:
                d = good_rock_adjusted(r)
            except ValueError as exc:
                raise SystemExit(f"--adjust: {path}: row {i}: {exc}") from None
            print(f"RockSample({r['size'][0]},{r['size'][1]}) {r['simulations_per_step']} "
                  f"{r['knowledge']} {r.get('belief', 'particles')} seed {r['seed']}: "
                  f"mean {r['mean']:.2f} [{r['ci95'][0]:.2f}, {r['ci95'][1]:.2f}]; "
                  f"good rocks {d['mean_good_rocks']:.2f} per world (expected "
                  f"{d['expected_good_rocks']:.1f}), {d['slope_per_good_rock']:+.2f} per rock; "
                  f"adjusted {d['adjusted_mean']:.2f} [{d['ci95'][0]:.2f}, {d['ci95'][1]:.2f}]")


def _print_paired(path_a: Path, path_b: Path) -> None:
    rows_a = _load_report(path_a, "--paired")["results"]
    rows_b = _load_report(path_b, "--paired")["results"]
    if len(rows_a) != len(rows_b):
        raise SystemExit(f"--paired: {path_a} has {len(rows_a)} rows, {path_b} {len(rows_b)}")
    for i, (a, b) in enumerate(zip(rows_a, rows_b, strict=True)):
        try:
            d = paired_difference(a, b)
        except ValueError as exc:
            raise SystemExit(f"--paired: row {i}: {exc}") from None
        label = (f"RockSample({a['size'][0]},{a['size'][1]}) {a['simulations_per_step']} "
                 f"{a['knowledge']} {a.get('belief', 'particles')} - "
                 f"{b['simulations_per_step']} {b['knowledge']} {b.get('belief', 'particles')}")
        print(f"{label}: {d['mean_difference']:+.3f} {_ci(d['ci95'], '+.3f')} "
              f"over {d['episodes']} paired episodes ({d['same_return']} with equal returns)")


def _finite(value: Any) -> bool:
    """Whether ``value`` is a finite number (None, NaN: a missing value)."""
    import math

    return isinstance(value, (int, float)) and math.isfinite(value)


def _num(value: Any, spec: str) -> str:
    """``value`` formatted with ``spec``, or ``-`` for a missing value (None, NaN)."""
    return format(value, spec) if _finite(value) else "-"


def _ci(interval: Any, spec: str = ".3f") -> str:
    """A 95 % interval as ``[lo, hi]``, or ``-`` where it is undefined (one episode)."""
    pair = isinstance(interval, (list, tuple)) and len(interval) == 2
    lo, hi = interval if pair else (None, None)
    if not (_finite(lo) and _finite(hi)):
        return "-"
    return f"[{format(lo, spec)}, {format(hi, spec)}]"


def _pm(half: Any, spec: str = ".2f") -> str:
    """``± half``, or ``± -`` where the interval is undefined (one episode)."""
    return f"± {_num(half, spec)}"


def table(rows: list[dict[str, Any]]) -> str:
    """The results table: one line per row; a missing value (no reference, no
    ``--solvers-json``, an interval from one episode) as ``-``, never ``nan``.

    The instance and 95 % CI columns are as wide as their widest entry, so
    the columns stay aligned for returns of any size.
    """
    names = ["RockSample(%d,%d)" % tuple(r["size"]) for r in rows]
    cis = [_ci(r["ci95"], "7.3f") for r in rows]
    w_name = max([16, *map(len, names)])
    w_ci = max([18, *map(len, cis)])
    lines = [f"{'instance':{w_name}} {'states':>8} {'knowledge':>9} {'belief':>9} {'sims':>6} "
             f"{'episodes':>8} {'mean':>8} {'95% CI':>{w_ci}} {'CPU s/step':>10} "
             f"{'SARSOP L (REF)':>14} {'kbsdm L':>8} {'published POMCP':>16}"]
    for r, name, ci in zip(rows, names, cis, strict=True):
        kb = r["offline_lower_kbsdm"]
        lines.append(
            f"{name:{w_name}} {r['states']:>8} {r['knowledge']:>9} {r['belief']:>9} "
            f"{r['simulations_per_step']:>6} {r['episodes']:>8} {_num(r['mean'], '.3f'):>8} "
            f"{ci:>{w_ci}} {_num(r['cpu_seconds_per_step'], '.3f'):>10} "
            f"{_num(r['offline_lower_reference'], '.4f'):>14} "
            f"{_num(kb['lower'] if kb else None, '.3f'):>8} {r['published_pomcp'] or '-':>16}")
    return "\n".join(lines)


def _strict_json(report: dict[str, Any]) -> str:
    """The report as strict JSON (a NaN, such as one episode's interval, as null)."""
    from engine.commands import _json

    return _json.dumps(report, indent=1)


def _known_sizes() -> str:
    """The sizes with a standard layout, as ``--sizes`` takes them (``7x8, 11x11``)."""
    from domains.rocksample import LAYOUTS

    return ", ".join(f"{n}x{k}" for n, k in LAYOUTS)


def _sizes(text: str) -> list[tuple[int, int]]:
    """An argparse type for ``--sizes``: a comma list of ``NxK`` (grid size, rocks),
    each a standard layout (:data:`domains.rocksample.LAYOUTS`)."""
    from domains.rocksample import LAYOUTS

    out = []
    for item in (x.strip() for x in text.split(",") if x.strip()):
        parts = item.lower().split("x")
        if len(parts) != 2 or not all(p.isdigit() and int(p) > 0 for p in parts):
            raise argparse.ArgumentTypeError(f"expected NxK such as 7x8, got `{item}`")
        size = (int(parts[0]), int(parts[1]))
        if size not in LAYOUTS:
            raise argparse.ArgumentTypeError(
                f"no standard layout for RockSample{size[0], size[1]} (`{item}`); "
                f"known sizes: {_known_sizes()}")
        out.append(size)
    if not out:
        raise argparse.ArgumentTypeError("names no size")
    return out


def main(argv: list[str] | None = None) -> int:
    from engine.commands._options import (
        finite_number,
        existing_file,
        int_list,
        non_negative_int,
        output_file,
        positive_int,
        seed,
    )

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=_sizes, default=None,
                    help=f"comma-separated NxK, each a standard layout: {_known_sizes()} "
                         "(default all of them)")
    ap.add_argument("--episodes", type=positive_int, default=None, help="(default 30)")
    ap.add_argument("--simulations", type=int_list(1), default=None,
                    help="POMCP simulations per step; comma-separated for several runs (default 1000)")
    ap.add_argument("--knowledge", default="plain",
                    help="comma-separated: plain, preferred (see the module docstring)")
    ap.add_argument("--prior-count", type=non_negative_int, default=10,
                    help="visits a preferred action starts with (Silver & Veness: 10)")
    ap.add_argument("--prior-value", type=finite_number, default=20.0,
                    help="value a preferred action starts with (default 20: about the optimal "
                         "value at the start, optimistic for most nodes)")
    ap.add_argument("--particles", type=positive_int, default=None,
                    help="particles in the belief (default: as many as simulations per step, "
                         "as in Silver & Veness's experiment)")
    ap.add_argument("--belief", choices=("particles", "exact"), default="particles",
                    help="particle filter, or RockSample's exact factored posterior")
    ap.add_argument("--reinvigorate", choices=("always", "top-up"), default="always",
                    help="always: particles/16 transforms after every real step (Silver & "
                         "Veness); top-up: only while fewer than --particles")
    ap.add_argument("--rollout", choices=("heuristic", "random"), default="heuristic",
                    help="rollout policy: RockSample.rollout_policy or uniform legal actions")
    ap.add_argument("--seed", type=seed, default=0)
    ap.add_argument("--chunk", type=positive_int, default=5,
                    help="episodes per chunk (chunk i: seed + i); partial results after each")
    ap.add_argument("--solvers-json", type=lambda t: Path(existing_file(t)),
                    help="a bench/solvers.py --json file")
    ap.add_argument("--json", type=lambda t: Path(output_file(t)), metavar="OUT",
                    help="the full report (every return)")
    ap.add_argument("--records", type=lambda t: Path(output_file(t)), metavar="OUT",
                    help="tidy records, one JSON object per line per configuration")
    ap.add_argument("--quick", action="store_true",
                    help="7x8, 2 episodes, 100 simulations (each where not given)")
    ap.add_argument("--paired", nargs=2, type=lambda t: Path(existing_file(t)), metavar=("A.json", "B.json"),
                    help="run nothing: print A's minus B's returns per episode (same seeds), "
                         "mean and 95%% CI, row by row")
    ap.add_argument("--adjust", nargs="+", type=lambda t: Path(existing_file(t)), metavar="RUN.json",
                    help="run nothing: each row's mean adjusted for the number of good rocks "
                         "in its worlds (regression on good rocks - k/2)")
    ap.add_argument("--join", nargs="+", type=lambda t: Path(existing_file(t)), metavar="PART.json",
                    help="run nothing: join reports of one run made in parts (each part's "
                         "--seed continuing the chunks before it) into the --json file")
    args = ap.parse_args(argv)
    if args.join:
        if args.json is None:
            ap.error("--join needs --json OUT (where the joined report goes)")
        _join(args.join, args.json)
        return 0
    if args.paired:
        _print_paired(*args.paired)
        return 0
    if args.adjust:
        _print_adjusted(args.adjust)
        return 0
    # (--quick fills in what was not given; an explicit flag wins)
    quick = {"sizes": [(7, 8)], "episodes": 2, "simulations": [100]}
    full = {"sizes": [(7, 8), (11, 11)], "episodes": 30, "simulations": [1000]}
    for name, value in (quick if args.quick else full).items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    sizes = list(args.sizes)
    budgets = list(args.simulations)
    kinds = [v.strip() for v in args.knowledge.split(",")]
    for kind in kinds:
        if kind not in ("plain", "preferred"):
            ap.error(f"--knowledge: unknown `{kind}` (use plain, preferred)")
    report: dict[str, Any] = {
        "command": " ".join([Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])]),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "load_average_at_start": list(os.getloadavg())},
        "results": [],
    }
    if args.solvers_json is not None:
        _load_solvers(args.solvers_json)  # a malformed file: one error line, before the work
    from tqdm import tqdm

    configs = [(n, k, b, kind) for n, k in sizes for b in budgets for kind in kinds]
    for c, (n, k, budget, kind) in enumerate(configs, 1):
        pub = PUBLISHED.get((n, k), {})
        model_name = pub.get("model", f"RockSample_{n}_{k}.pomdpx")
        extra = {"offline_lower_reference": reference_lower(model_name),
                 "offline_lower_kbsdm": kbsdm_lower(args.solvers_json, model_name),
                 "published_pomcp": pub.get("pomcp")}
        done = list(report["results"])

        def save(partial: dict[str, Any], done: list[Any] = done, extra: dict = extra) -> None:
            if args.json:
                report["results"] = [*done, {**partial, **extra}]
                args.json.write_text(_strict_json(report))

        # (a documented run takes hours: a bar over the episodes, on a terminal only)
        with tqdm(total=args.episodes, unit="ep", leave=False, file=sys.stderr,
                  disable=not sys.stderr.isatty(),
                  desc=f"[{c}/{len(configs)}] RockSample({n},{k}) {budget} {kind}") as bar:
            row = run(n, k, episodes=args.episodes, simulations=budget,
                      rollout=args.rollout, seed=args.seed, n_particles=args.particles,
                      chunk=args.chunk, on_chunk=save, knowledge=kind,
                      prior_count=args.prior_count, prior_value=args.prior_value,
                      belief=args.belief, reinvigorate=args.reinvigorate,
                      on_episode=lambda: bar.update(1))
        report["results"] = [*done, {**row, **extra}]
        print(f"[{time.strftime('%H:%M:%S')}] RockSample({n},{k}) {budget} {kind} {args.belief}: "
              f"{row['mean']:.2f} {_pm(row['half_width'])}", file=sys.stderr, flush=True)
        if args.json:
            args.json.write_text(_strict_json(report))
    if args.records:
        from domains.records import write_records

        with args.records.open("w") as fh:
            write_records(to_records(report), fh)
    print(table(report["results"]))
    print("\nSARSOP L (REF): C++ SARSOP's lower bound after 60 CPU s, from REFERENCE.md (not "
          "measured in this run); published POMCP: Silver & Veness 2010, Table 1.")
    return 0


if __name__ == "__main__":
    from engine.cli import script

    sys.exit(script(main))
