"""``kbsdm solve`` and ``kbsdm simulate``: exit codes, --json, progress, files."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest
from tiger_model import tiger

from engine.cli import main
from engine.formats import save_model
from planners.commands.solve import ProgressLine
from planners.solvers import Progress

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def model_file(tmp_path: Path) -> Path:
    path = tmp_path / "tiger.pomdp"
    save_model(tiger(), path)
    return path


def test_solve_json_and_policy_file(model_file: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "tiger.npz"
    rc = main(["solve", str(model_file), "--solver", "sarsop", "--seed", "1",
               "-o", str(out), "--json"])
    captured = capsys.readouterr()
    assert rc == 0
    report = json.loads(captured.out)
    assert set(report) >= {"lower", "upper", "seconds", "alpha_vectors", "beliefs",
                           "converged", "solver", "policy"}
    # Tiger's optimum at discount 0.95 is 19.3713 in REFERENCE.md, cut (not
    # rounded) to 4 decimals: it lies in [19.3713, 19.3714] (certified lower
    # and upper bounds 19.37136837 / 19.371368375 at gap 1e-9); the bounds
    # here bracket that interval's ends within the default gap 1e-3.
    assert report["lower"] <= 19.3713 + 1e-4 and report["upper"] >= 19.3713
    assert report["upper"] - report["lower"] <= 1e-3 + 1e-12
    assert report["converged"] is True and report["solver"] == "sarsop"
    assert report["alpha_vectors"] >= 1 and out.exists()
    # Not a TTY: one progress line per update, no carriage returns.
    lines = [x for x in captured.err.splitlines() if x.strip()]
    assert lines and all("lower" in x and "upper" in x and "alphas" in x for x in lines)
    assert "\r" not in captured.err


def test_solve_then_simulate(model_file: Path, tmp_path: Path, capsys) -> None:
    policy = tmp_path / "tiger.policy"
    assert main(["solve", str(model_file), "--seed", "0", "-o", str(policy), "--quiet"]) == 0
    capsys.readouterr()
    args = ["simulate", str(model_file), str(policy), "--episodes", "100", "--seed", "3",
            "--json"]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(args) == 0
    second = json.loads(capsys.readouterr().out)
    assert first == second  # deterministic for a seed
    assert first["episodes"] == 100 and first["agent"] == "policy"
    low, high = first["ci95"]
    assert low < first["mean"] < high
    # (the Student-t interval widened by what the 270-step episodes leave out)
    assert high - low == pytest.approx(2 * (first["half_width"] + first["truncation"]))
    assert first["horizon"] == 270 and first["truncation"] == pytest.approx(0.95**270 * 100 / 0.05)
    assert main(["simulate", str(model_file), str(policy), "--episodes", "20", "--seed", "3"]) == 0
    text = capsys.readouterr().out
    assert "mean discounted return" in text and "95% CI" in text


def test_simulate_refuses_a_policy_of_another_model(model_file: Path, tmp_path: Path,
                                                    capsys) -> None:
    policy = tmp_path / "tiger.npz"
    assert main(["solve", str(model_file), "--solver", "qmdp", "-o", str(policy),
                 "--quiet"]) == 0
    other = tmp_path / "other.pomdp"
    save_model(tiger(listen_accuracy=0.7), other)
    capsys.readouterr()
    assert main(["simulate", str(other), str(policy), "--episodes", "5"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: policy `{policy}` was computed for a different model")


def test_user_errors_exit_1(model_file: Path, tmp_path: Path, capsys) -> None:
    assert main(["solve", str(tmp_path / "missing.pomdp")]) == 1
    assert "error: model file" in capsys.readouterr().err
    assert main(["simulate", str(model_file), str(tmp_path / "none.npz")]) == 1
    assert "does not exist" in capsys.readouterr().err


def test_usage_errors_exit_2(model_file: Path) -> None:
    with pytest.raises(SystemExit) as info:
        main(["solve", str(model_file), "--solver", "nope"])
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        main(["simulate", str(model_file)])  # POLICY missing
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:  # (a policy format problem: exit 1 before)
        main(["solve", str(model_file), "-o", str(model_file.with_suffix(".txt"))])
    assert info.value.code == 2


@pytest.mark.parametrize(
    "argv, message",
    [
        (["solve", "M", "--timeout", "0"], "argument --timeout: must be greater than 0, got 0"),
        (["solve", "M", "--timeout", "-1"], "argument --timeout: must be greater than 0"),
        (["solve", "M", "--timeout", "nan"], "argument --timeout: expected a finite number"),
        (["solve", "M", "--gap", "-1"], "argument --gap: must be greater than 0, got -1"),
        (["solve", "M", "--solver", "pbvi", "--seed", "-1"], "argument --seed: must be"),
        (["simulate", "M", "pomcp", "--episodes", "0"], "argument --episodes: must be at least 1"),
        (["simulate", "M", "pomcp", "--episodes", "-1"], "argument --episodes: must be at least 1"),
        (["simulate", "M", "pomcp", "--steps", "0"], "argument --steps: must be at least 1"),
        (["simulate", "M", "pomcp", "--simulations", "0"], "argument --simulations: must be"),
        (["simulate", "M", "pomcp", "--seed", "-1"], "argument --seed: must be a whole number"),
        (["solve", "M", "--set", "track=knowledge"], "--set applies to a knowledge base"),
        (["simulate", "M", "pomcp", "--set", "a=b"], "--set applies to a knowledge base"),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else None,
)
def test_bad_option_values_are_usage_errors(
    model_file: Path, argv: list[str], message: str, capsys
) -> None:
    """Every bad value exits 2 with the task's own usage, before any work."""
    argv = [str(model_file) if a == "M" else a for a in argv]
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"kbsdm {argv[0]}: error: {message}" in err
    assert "Traceback" not in err


def test_simulate_with_pomcp(model_file: Path, capsys) -> None:
    rc = main(["simulate", str(model_file), "pomcp", "--episodes", "2", "--steps", "3",
               "--simulations", "30", "--seed", "1", "--json"])
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report["agent"] == "pomcp" and report["episodes"] == 2
    assert report["mean_length"] == 3.0


def test_solve_a_knowledge_base(capsys) -> None:
    kb = REPO / "kb" / "tiger"
    if not kb.is_dir():
        pytest.skip("kb/tiger is absent")
    assert main(["solve", str(kb), "--solver", "qmdp", "--json", "--quiet"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["states"] >= 2 and report["lower"] <= report["upper"]


class FakeTTY(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_line_rewrites_in_place_on_a_tty() -> None:
    stream = FakeTTY()
    line = ProgressLine(stream, min_interval=0.0)
    line(Progress(0.5, 1.0, 3.0, 4, 5))
    line(Progress(1.0, 2.0, 2.5, 6, 7))
    line.close()
    text = stream.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and text.count("\n") == 1
    assert "lower 2  upper 2.5" in text and "alphas 6  beliefs 7" in text


def test_a_policy_is_not_written_over_its_own_model(tmp_path: Path, capsys) -> None:
    model = tmp_path / "tiger.npz"
    save_model(tiger(), model)
    before = model.read_bytes()
    with pytest.raises(SystemExit) as info:  # (a usage error, before any work)
        main(["solve", str(model), "--solver", "qmdp", "-o", str(tmp_path / "." / "tiger.npz")])
    assert info.value.code == 2
    assert "is the model file itself" in capsys.readouterr().err
    assert model.read_bytes() == before  # the model is still there, unchanged


def test_simulate_prints_the_intervals_half_width_with_the_cut(model_file: Path, tmp_path: Path,
                                                               capsys) -> None:
    # (QA 17: `--steps 3` printed "± 1.82" beside a 95 % interval of [-1712, 1721]:
    # the ± was the sampling half width alone, the interval also holds the cut)
    policy = tmp_path / "tiger.npz"
    assert main(["solve", str(model_file), "--seed", "0", "-o", str(policy), "--quiet"]) == 0
    capsys.readouterr()
    base = ["simulate", str(model_file), str(policy), "--episodes", "50", "--seed", "3",
            "--steps", "3"]
    assert main([*base, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    low, high = report["ci95"]
    assert main(base) == 0
    text = capsys.readouterr().out
    assert f"± {(high - low) / 2:.4f} (95% CI [{low:.4f}, {high:.4f}]" in text
    # the two parts of the ±, the cut's being what 3 steps of Tiger can leave out
    # (0.95^3 * 100 / 0.05, the largest |reward| over the rest of an episode)
    assert f"sampling ± {report['half_width']:.4f}, cut at 3 steps ± " in text
    assert report["truncation"] == pytest.approx(0.95**3 * 100 / 0.05)
    assert "certified lower bound of its whole discounted return" in text


def test_solve_and_simulate_take_the_priors_evidence(tmp_path: Path, capsys) -> None:
    # (QA 17: solve and simulate had no --evidence; a KB with `initial(plog).` could
    # be planned under evidence only through `compile --evidence -o FILE`)
    from engine.compile import compile_kb
    from planners.solvers import solve

    kb = REPO / "kb" / "intention"
    policy = tmp_path / "p.npz"
    assert main(["solve", str(kb), "--evidence", "time=morning", "--clock", "work",
                 "--timeout", "5", "-o", str(policy), "--json", "--quiet"]) == 0
    report = json.loads(capsys.readouterr().out)
    # the same solve of the model compiled with that evidence (the API's own path)
    direct = solve(compile_kb(kb, prior_evidence={"time": "morning"}), "sarsop",
                   timeout=5, clock="work")
    plain = solve(compile_kb(kb), "sarsop", timeout=5, clock="work")
    assert report["lower"] == direct.lower and report["upper"] == direct.upper
    assert abs(direct.lower - plain.lower) > 1.0  # the evidence moves the value
    assert main(["simulate", str(kb), str(policy), "--evidence", "time=morning",
                 "--episodes", "5", "--seed", "0"]) == 0
    text = capsys.readouterr().out
    # the start value is the policy's at the evidence's initial belief
    value = max(direct.policy.alphas @ compile_kb(kb, prior_evidence={"time": "morning"})
                .initial)
    assert f"policy value at the start: {value:.4f}" in text


def test_evidence_for_a_model_file_is_a_usage_error(model_file: Path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["solve", str(model_file), "--evidence", "time=morning"])
    assert exit_.value.code == 2
    assert "--evidence applies to a knowledge base" in capsys.readouterr().err
