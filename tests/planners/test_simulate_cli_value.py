"""``kbsdm simulate``: ``policy_value`` only where it is a certified lower bound; POMCP's
options and ``--initial-observed`` refused where they would do nothing.

``simulate --json`` gave ``policy_value`` 189 for a QMDP Tiger policy whose return is
about 18: QMDP's (and FIB's) Q-vectors lie above the optimum, they are no value of the
policy.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tiger_model import tiger

from engine.cli import main
from engine.formats import save_model


@pytest.fixture
def model_file(tmp_path: Path) -> Path:
    path = tmp_path / "tiger.pomdp"
    save_model(tiger(), path)
    return path


def _simulate(model_file: Path, policy: Path, capsys, *extra: str) -> dict:
    assert main(["simulate", str(model_file), str(policy), "--episodes", "200", "--json",
                 *extra]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("solver", ["qmdp", "fib"])
@pytest.mark.parametrize("suffix", [".npz", ".policy"])
def test_a_q_vector_policy_has_no_certified_value(model_file: Path, tmp_path: Path,
                                                  solver: str, suffix: str, capsys) -> None:
    policy = tmp_path / f"t{suffix}"
    assert main(["solve", str(model_file), "--solver", solver, "-o", str(policy),
                 "--quiet"]) == 0
    capsys.readouterr()
    report = _simulate(model_file, policy, capsys)
    assert report["mean"] < 25  # (the return is about 18; max alpha . b0 is 189 for QMDP)
    assert report["policy_value"] is None
    assert report["policy_solver"] == solver
    assert f"the vectors of a {solver} policy are no lower bound" in report["policy_value_note"]
    assert main(["simulate", str(model_file), str(policy), "--episodes", "20"]) == 0
    text = capsys.readouterr().out
    assert "policy value at the start: none:" in text and "no lower bound" in text


@pytest.mark.parametrize("solver", ["sarsop", "pbvi", "perseus"])
def test_a_point_based_policy_reports_its_certified_value(model_file: Path, tmp_path: Path,
                                                          solver: str, capsys) -> None:
    policy = tmp_path / "t.npz"
    assert main(["solve", str(model_file), "--solver", solver, "--timeout", "0.5", "--clock",
                 "work", "-o", str(policy), "--quiet", "--json"]) == 0
    lower = json.loads(capsys.readouterr().out)["lower"]
    report = _simulate(model_file, policy, capsys)
    assert report["policy_value"] == pytest.approx(lower)
    assert report["policy_solver"] == solver and "policy_value_note" not in report
    assert main(["simulate", str(model_file), str(policy), "--episodes", "20"]) == 0
    assert "(a certified lower bound of its whole discounted return" in capsys.readouterr().out


@pytest.mark.parametrize("extra", [["--simulations", "5"], ["--rollout", "qmdp"],
                                   ["--simulations", "5", "--rollout", "qmdp"]])
def test_pomcp_options_with_a_policy_file_are_usage_errors(model_file: Path, tmp_path: Path,
                                                           extra: list[str], capsys) -> None:
    policy = tmp_path / "t.npz"
    assert main(["solve", str(model_file), "--solver", "qmdp", "-o", str(policy),
                 "--quiet"]) == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:  # (silently ignored before)
        main(["simulate", str(model_file), str(policy), "--episodes", "2", *extra])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "of the online planner (POLICY pomcp)" in err and extra[0] in err
    # the online planner takes them
    assert main(["simulate", str(model_file), "pomcp", "--episodes", "1", "--steps", "2",
                 *extra]) == 0


def test_initial_observed_on_a_model_without_observable_factors_is_a_usage_error(
        model_file: Path, tmp_path: Path, capsys) -> None:
    policy = tmp_path / "t.npz"
    assert main(["solve", str(model_file), "--solver", "qmdp", "-o", str(policy),
                 "--quiet"]) == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:  # (as solve refuses it)
        main(["simulate", str(model_file), str(policy), "--initial-observed"])
    assert info.value.code == 2
    assert "--initial-observed needs a model with observable factors" in capsys.readouterr().err


def test_one_episode_says_it_has_no_interval_instead_of_nan(model_file: Path, tmp_path: Path,
                                                            capsys) -> None:
    # (QA 5: `± nan (95% CI [nan, nan]`; the JSON already gave null)
    policy = tmp_path / "tiger.npz"
    assert main(["solve", str(model_file), "--solver", "qmdp", "-o", str(policy), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["simulate", str(model_file), str(policy), "--episodes", "1"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert "nan" not in first and "no confidence interval from 1 episode" in first
    assert main(["simulate", str(model_file), str(policy), "--episodes", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ci95"] == [None, None] and report["half_width"] is None
