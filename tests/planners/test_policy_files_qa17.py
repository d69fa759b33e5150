"""A ``.policy`` file without kbsdm's fingerprint is not certified for the model given
(QA 17 finding 1), and a problem inside a ``.policy`` file is reported at its line and
vector (finding 6).

pomdpsol's Tiger policy given with another Tiger of the same size simulated to -202
while ``kbsdm simulate`` called its start value 19.37 "a certified lower bound".
The line numbers below are known by construction: the tests write the files.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tiger_model import tiger

from engine.belief import Belief
from engine.cli import main
from engine.errors import EngineWarning
from engine.formats import save_model
from planners.policy_files import (
    FOREIGN_SARSOP,
    PolicyFileError,
    load_policy,
    read_sarsop_policy,
    save_policy,
)

# pomdpsol's Tiger output (as in test_policy_files.py), model attribute left to fill;
# vector k (1-based) is on line k + 3.  Its value at the uniform belief is 19.3711.
POLICY = """<?xml version="1.0" encoding="ISO-8859-1"?>
<Policy version="0.1" type="value" model="{model}" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="policyx.xsd">
<AlphaVector vectorLength="2" numObsValue="1" numVectors="5">
<Vector action="1" obsValue="0">-81.5975 28.4025 </Vector>
<Vector action="0" obsValue="0">3.01448 24.6954 </Vector>
<Vector action="0" obsValue="0">24.6954 3.01452 </Vector>
<Vector action="2" obsValue="0">28.4025 -81.5975 </Vector>
<Vector action="0" obsValue="0">19.3711 19.3711 </Vector>
</AlphaVector> </Policy>
"""


def _write(path: Path, model: str = "Tiger.pomdp", text: str = POLICY) -> Path:
    path.write_text(text.replace("{model}", model), encoding="latin-1")
    return path


# -- finding 1: foreign files are not certified -----------------------------------


def test_a_file_without_kbsdm_fingerprint_is_foreign_and_not_certified(tmp_path: Path) -> None:
    m = tiger()
    policy = read_sarsop_policy(_write(tmp_path / "t.policy"), m)
    assert policy.solver == FOREIGN_SARSOP and not policy.certified
    assert policy.value(Belief.initial(m)) == pytest.approx(19.3711, abs=1e-9)


def test_a_foreign_policy_stays_foreign_when_kbsdm_saves_it(tmp_path: Path) -> None:
    # (saving would stamp kbsdm's fingerprint: the solver label keeps it uncertified)
    m = tiger()
    policy = read_sarsop_policy(_write(tmp_path / "t.policy"), m)
    for suffix in (".npz", ".policy"):
        back = load_policy(save_policy(tmp_path / f"again{suffix}", policy, m), m)
        assert back.solver == FOREIGN_SARSOP and not back.certified


def test_a_kbsdm_written_policy_keeps_its_solver(tmp_path: Path) -> None:
    from planners.solvers import solve

    m = tiger()
    result = solve(m, "sarsop", timeout=0.3, clock="work")
    back = load_policy(save_policy(tmp_path / "k.policy", result.policy, m), m)
    assert back.solver == "sarsop" and back.certified


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    """tiger.pomdp, another Tiger of the same size, pomdpsol-like policies naming tiger.pomdp."""
    tiger_file = tmp_path / "tiger.pomdp"
    other_file = tmp_path / "other.pomdp"
    save_model(tiger(), tiger_file)
    save_model(tiger(discount=0.9), other_file)
    sub = tmp_path / "sol"
    sub.mkdir()
    return {
        "tiger": tiger_file,
        "other": other_file,
        "absolute": _write(sub / "abs.policy", str(tiger_file)),
        "relative": _write(sub / "rel.policy", "../tiger.pomdp"),  # (from the policy's folder)
        "missing": _write(sub / "gone.policy", str(tmp_path / "no-such.pomdp")),
    }


def _simulate(capsys, model: Path, policy: Path, *extra: str) -> tuple[str, str]:
    assert main(["simulate", str(model), str(policy), "--episodes", "20", "--seed", "0",
                 *extra]) == 0
    captured = capsys.readouterr()
    return captured.out, captured.err


@pytest.mark.parametrize("which", ["absolute", "relative"])
def test_simulate_warns_when_the_named_model_is_another(files, which: str, capsys) -> None:
    out, err = _simulate(capsys, files["other"], files[which], "--json")
    report = json.loads(out)
    assert report["policy_value"] is None  # (documented: only a certified value)
    assert report["policy_own_value"] == pytest.approx(19.3711, abs=1e-9)
    assert report["policy_solver"] == FOREIGN_SARSOP
    assert "NOT certified for this model" in report["policy_value_note"]
    assert "19.3711" in report["policy_value_note"]
    assert "warning: policy" in err and "has no kbsdm fingerprint" in err
    assert f"which is not the model given (`{files['other']}`)" in err
    assert "tiger.pomdp" in err  # (the file it names)


def test_simulate_says_not_certified_on_the_same_model_without_a_warning(files, capsys) -> None:
    out, err = _simulate(capsys, files["tiger"], files["absolute"])
    assert "policy value at the start: 19.3711, NOT certified for this model" in out
    assert "certified lower bound" not in out
    assert "warning" not in err
    # a named file that does not exist: nothing to compare, no warning
    out, err = _simulate(capsys, files["other"], files["missing"])
    assert "NOT certified for this model" in out and "warning" not in err


def test_the_same_model_read_from_another_path_gives_no_warning(files, tmp_path: Path) -> None:
    import shutil
    import warnings

    copy = tmp_path / "copy.pomdp"
    shutil.copy(files["tiger"], copy)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_sarsop_policy(files["absolute"], tiger(), model_path=copy)


def test_a_values_cost_model_named_by_the_file_is_warned_of(tmp_path: Path) -> None:
    cost = tmp_path / "cost.pomdp"
    save_model(tiger(), cost)
    text = cost.read_text().replace("values: reward", "values: cost")
    assert "values: cost" in text
    cost.write_text(text)
    with pytest.warns(EngineWarning, match=r"a `values: cost` file: pomdpsol \(APPL 0\.96\) "
                                           r"ignores `values: cost`"):
        read_sarsop_policy(_write(tmp_path / "c.policy", str(cost)), tiger(), model_path=cost)


# -- finding 6: where in the file -------------------------------------------------


def _damaged(tmp_path: Path, old: str, new: str) -> Path:
    text = POLICY.replace("{model}", "Tiger.pomdp")
    assert text.count(old) == 1
    return _write(tmp_path / "bad.policy", text=text.replace(old, new))


@pytest.mark.parametrize("old, new, line, message", [
    ("3.01448 24.6954 ", "3.01448 abc ", 5,
     "vector 2 of 5 has a non-numeric vector entry: entry 2 is `abc`"),
    ('action="2"', 'action="9"', 7, "vector 4 of 5 names action 9; the model has 3 actions"),
    ("24.6954 3.01452 ", "24.6954 ", 6, "vector 3 of 5 has 1 entry, expected 2"),
    ("19.3711 19.3711 ", "19.3711 nan ", 8,
     "vector 5 of 5 has a non-finite vector entry (nan or inf): entry 2 is `nan`"),
    ('<Vector action="1" obsValue="0">', '<Vector action="1" obsValue="1">', 4,
     "vector 1 of 5 has obsValue 1, but the model has no observable factors: it has one "
     "observed value, obsValue 0"),
    ('<Vector action="2" obsValue="0">', '<Vector obsValue="0">', 7,
     "vector 4 of 5 (<Vector>) has no `action` attribute"),
    ('numVectors="5"', 'numVectors="6"', 3, "declares 6 vectors but holds 5"),
    ('vectorLength="2"', 'vectorLength="3"', 3, "has vectors of length 3, the model has 2"),
])
def test_a_problem_is_reported_at_its_line_and_vector(tmp_path: Path, old: str, new: str,
                                                      line: int, message: str) -> None:
    path = _damaged(tmp_path, old, new)
    with pytest.raises(PolicyFileError) as info:
        read_sarsop_policy(path, tiger())
    assert message in info.value.message
    assert str(info.value.span) == f"{path}:{line}:1"


def test_a_sparse_entry_is_reported_at_its_own_line(tmp_path: Path) -> None:
    path = _damaged(tmp_path, '<Vector action="0" obsValue="0">19.3711 19.3711 </Vector>',
                    '<SparseVector action="0" obsValue="0">\n<Entry>0 19.3711</Entry>\n'
                    '  <Entry>5 19.3711</Entry>\n</SparseVector>')
    with pytest.raises(PolicyFileError) as info:
        read_sarsop_policy(path, tiger())
    assert "vector 5 of 5 has an entry index 5 out of range (0 to 1; <Entry> 2)" \
        in info.value.message
    assert str(info.value.span) == f"{path}:10:3"  # (line 8 opens the vector)


def test_the_command_line_shows_the_place(tmp_path: Path, capsys) -> None:
    model = tmp_path / "tiger.pomdp"
    save_model(tiger(), model)
    path = _damaged(tmp_path, "28.4025 -81.5975 ", "28.4025 x ")
    assert main(["simulate", str(model), str(path), "--episodes", "1"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"{path}:7:1: error: policy `{path}`: vector 4 of 5 has a "
                          "non-numeric vector entry: entry 2 is `x`")
    assert "Traceback" not in err


def test_an_obs_value_out_of_range_of_a_momdp_names_its_observed_values(tmp_path: Path) -> None:
    # two observed positions x two hidden doors (test_policy_files.momdp)
    from engine.model import explicit_pomdp
    from engine.spaces import Factor, Space

    states = Space.product([Factor("pos", ("a", "b")), Factor("door", ("l", "r"))])
    m = explicit_pomdp(states=states, actions=["stay"], observations=["a", "b"],
                       transition=lambda s, a, sp: float(s == sp),
                       observation=lambda a, sp, o: float(sp.startswith(f"pos={o}")),
                       reward=lambda s, a: 0.0,
                       discount=0.9, observable=("pos",))
    path = tmp_path / "m.policy"
    path.write_text(
        '<?xml version="1.0" encoding="ISO-8859-1"?>\n<Policy version="0.1" type="value">\n'
        '<AlphaVector vectorLength="2" numObsValue="2" numVectors="2">\n'
        '<Vector action="0" obsValue="0">1 2 </Vector>\n'
        '<Vector action="0" obsValue="2">1 2 </Vector>\n'
        "</AlphaVector> </Policy>\n", encoding="latin-1")
    with pytest.raises(PolicyFileError) as info:
        read_sarsop_policy(path, m)
    assert ("vector 2 of 2 has obsValue 2, an observed value the model lacks: its observable "
            "factors have 2 value(s) together (obsValue 0 to 1)") in info.value.message
    assert str(info.value.span) == f"{path}:5:1"


def test_a_model_name_the_file_system_refuses_is_no_error(tmp_path: Path) -> None:
    # (review 17: a 300-character model="..." made Path.is_file() raise ENAMETOOLONG,
    # and an optional check that only warns aborted the whole simulation)
    from planners.policy_files import _check_named_model

    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # (no warning either: nothing to compare with)
        _check_named_model(tmp_path / "x.policy", "a" * 300 + ".pomdp", tiger(), None)


def test_the_same_model_under_other_labels_is_not_another_model(models_dir: Path) -> None:
    # (review 17: a policy naming Hallway.pomdpx simulated on Hallway.pomdp, the same
    # T, Z, R, start and discount with states `s0` vs `0`, warned "not the model given")
    from engine.formats import load_model
    from planners.policy_files import _same_numbers

    pomdpx, pomdp = load_model(models_dir / "Hallway.pomdpx"), load_model(models_dir / "Hallway.pomdp")
    assert pomdpx.digest() != pomdp.digest()  # (labels differ)
    assert _same_numbers(pomdpx, pomdp)
    assert not _same_numbers(pomdp, load_model(models_dir / "Hallway2.pomdp"))
    tig = tiger()
    assert _same_numbers(tig, tig)
