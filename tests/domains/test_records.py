"""Tidy experiment records (domains/records.py)."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from domains.records import (
    SHARE,
    bootstrap_metric,
    format_interval,
    format_table,
    mean_metric,
    record,
    write_records,
)


def test_mean_metric_matches_hand_computed_student_t() -> None:
    # values 1, 2, 3: mean 2, sd 1, se 1/sqrt(3); t_{0.975, 2} = 4.302653 (table value)
    m = mean_metric([1.0, 2.0, 3.0])
    half = 4.302653 / np.sqrt(3.0)
    assert m["mean"] == pytest.approx(2.0)
    assert m["ci_low"] == pytest.approx(2.0 - half, rel=1e-5)
    assert m["ci_high"] == pytest.approx(2.0 + half, rel=1e-5)
    assert m["n"] == 3


def test_a_share_interval_is_clipped_to_0_1() -> None:
    # 9 successes of 10: mean 0.9, sd sqrt(0.1 * 0.9 * 10 / 9) = 0.316228,
    # t_{0.975, 9} = 2.262157 (table value): 0.9 -/+ 0.226216 = [0.673784, 1.126216]
    outcomes = [1.0] * 9 + [0.0]
    plain = mean_metric(outcomes)
    assert plain["ci_high"] == pytest.approx(1.126216, rel=1e-5)
    share = mean_metric(outcomes, bounds=SHARE)
    assert share == {"mean": pytest.approx(0.9), "ci_low": pytest.approx(0.673784, rel=1e-5),
                     "ci_high": 1.0, "n": 10}
    # 1 of 10: the lower end stops at 0
    assert mean_metric([1.0] + [0.0] * 9, bounds=SHARE)["ci_low"] == 0.0


def test_mean_metric_of_one_value_is_a_point() -> None:
    assert mean_metric([5.0]) == {"mean": 5.0, "ci_low": 5.0, "ci_high": 5.0, "n": 1}


def test_one_trial_prints_as_such_not_as_a_zero_width_interval() -> None:
    # the demo at --scale 0.1 printed `1.000 ± 0.000` for a single trial
    one = record("x", "p", {}, {"cost": mean_metric([7.0])}, 0)
    assert format_table([one], ["cost"])[2].split() == ["p", "7.000", "(n=1)"]
    assert format_interval(one["metrics"]["cost"], 1) == "7.0 (n=1)"
    # two equal trials do have an interval, of zero width
    two = mean_metric([7.0, 7.0])
    assert format_interval(two, 1) == "7.0 [7.0, 7.0]"
    assert format_table([record("x", "p", {}, {"cost": two}, 0)], ["cost"])[2].split() == [
        "p", "7.000", "±", "0.000"]


def test_bootstrap_interval_contains_statistic_of_constant_set() -> None:
    rng = np.random.default_rng(0)
    m = bootstrap_metric(lambda xs: float(np.mean(xs)), [0.5] * 20, rng, resamples=50)
    assert m == {"mean": 0.5, "ci_low": 0.5, "ci_high": 0.5, "n": 20}


def test_bootstrap_interval_brackets_the_mean_of_a_spread_set() -> None:
    rng = np.random.default_rng(1)
    xs = list(range(100))
    m = bootstrap_metric(lambda v: float(np.mean(v)), xs, rng, resamples=400)
    assert m["ci_low"] < 49.5 < m["ci_high"]
    # the standard error of the mean is about 2.9; a 95 % interval is about +-5.7 wide
    assert 3.0 < m["ci_high"] - 49.5 < 9.0


def test_record_rejects_incomplete_metric_and_prints_one_line_each() -> None:
    with pytest.raises(ValueError, match="ci_low"):
        record("x", "a", {}, {"f1": {"mean": 1.0}}, 0)  # type: ignore[dict-item]
    r = record("x", "a", {"k": 1}, {"f1": mean_metric([1.0, 0.0])}, 3)
    buf = io.StringIO()
    write_records([r, r], buf)
    lines = buf.getvalue().splitlines()
    assert len(lines) == 2 and json.loads(lines[0])["seed"] == 3


def test_format_table_shows_varying_conditions_and_half_widths() -> None:
    m = {"mean": 0.5, "ci_low": 0.4, "ci_high": 0.6, "n": 10}
    rs = [record("x", a, {"size": s, "fixed": 1}, {"f1": m}, 0) for s in (17, 26) for a in ("p", "q")]
    lines = format_table(rs, ["f1", "cost"])
    assert lines[0].split() == ["size", "agent", "f1", "cost"]  # `fixed` does not vary
    assert lines[2].split() == ["17", "p", "0.500", "±", "0.100", "-"]
    assert len(lines) == 2 + 4
    # an interval that is not symmetric (clipped to [0, 1], or a bootstrap one)
    # shows its two ends: 0.750 ± 0.500 read as [0.25, 1.25] for [0.33, 1]
    clipped = record("x", "p", {}, {"success": {"mean": 0.75, "ci_low": 0.327, "ci_high": 1.0,
                                                "n": 4}}, 0)
    assert format_table([clipped], ["success"])[2].split() == ["p", "0.750", "[0.327,", "1.000]"]


def test_written_records_are_strict_json() -> None:
    # one trial gives no interval; NaN is not JSON and `jq` refuses the whole line
    r = record("e", "a", {"room": "x"}, {"cost": {"mean": 1.0, "ci_low": float("nan"),
                                                  "ci_high": float("inf"), "n": 1}}, seed=0)
    out = io.StringIO()
    write_records([r], out)
    line = out.getvalue()
    back = json.loads(line, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    assert back["metrics"]["cost"] == {"mean": 1.0, "ci_low": None, "ci_high": None, "n": 1}


def test_undefined_resamples_are_left_out_of_a_bootstrap_interval() -> None:
    # the F1 of an agent right on every trial: a resample without a positive trial has
    # no F1 (it was scored 0, which put [0, 1] around a perfect 1.0)
    from domains.intention.lcorpp import summarize

    truths = ["interested"] + ["not_interested"] * 9
    m = summarize(truths, truths, [0.0] * 10, np.random.default_rng(0), resamples=400)
    for name in ("f1", "precision", "recall"):
        assert (m[name]["mean"], m[name]["ci_low"], m[name]["ci_high"]) == (1.0, 1.0, 1.0)
    # the point values keep their convention (0 with no positive report)
    never = summarize(truths, ["not_interested"] * 10, [0.0] * 10, np.random.default_rng(0))
    assert never["precision"]["mean"] == 0.0 and never["f1"]["mean"] == 0.0
    # no defined resample at all: no interval, and the table says so
    none = bootstrap_metric(lambda xs: float("nan"), [1, 2, 3], np.random.default_rng(0),
                            resamples=20, value=0.5)
    assert none["mean"] == 0.5 and np.isnan(none["ci_low"]) and np.isnan(none["ci_high"])
    assert format_interval(none) == "0.500 (no interval)"
    assert format_table([record("x", "p", {}, {"f1": none}, 0)], ["f1"])[2].split() == [
        "p", "0.500", "(no", "interval)"]


def test_dialog_f1_leaves_out_resamples_with_nothing_to_learn() -> None:
    from domains.dialog.experiment import _f1

    assert _f1([(0, 0, 0, 1)]) == 1.0 and np.isnan(_f1([(0, 0, 0, 1)], float("nan")))
