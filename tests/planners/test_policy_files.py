"""Policies on disk: kbsdm's ``.npz`` and SARSOP's ``.policy`` XML, both directions."""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from tiger_model import tiger

from engine.belief import Belief
from engine.model import explicit_pomdp
from engine.spaces import Factor, Space
from planners.policy import AlphaVectorPolicy
from planners.policy_files import (
    PolicyFileError,
    load_policy,
    read_sarsop_policy,
    save_policy,
)

# The alpha vectors SARSOP (APPL 0.96, `pomdpsol Tiger.pomdp`) writes for
# Tiger: its .policy output verbatim.  Action 0 listen, 1 open-left,
# 2 open-right; state 0 tiger-left.  Its value at the uniform belief is
# 19.3711, SARSOP's lower bound in ../shared/models/REFERENCE.md.
SARSOP_TIGER = """<?xml version="1.0" encoding="ISO-8859-1"?>
<Policy version="0.1" type="value" model="Tiger.pomdp" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="policyx.xsd">
<AlphaVector vectorLength="2" numObsValue="1" numVectors="5">
<Vector action="1" obsValue="0">-81.5975 28.4025 </Vector>
<Vector action="0" obsValue="0">3.01448 24.6954 </Vector>
<Vector action="0" obsValue="0">24.6954 3.01452 </Vector>
<Vector action="2" obsValue="0">28.4025 -81.5975 </Vector>
<Vector action="0" obsValue="0">19.3711 19.3711 </Vector>
</AlphaVector> </Policy>
"""


@pytest.fixture
def model():
    return tiger()


@pytest.fixture
def policy(model, tmp_path):
    path = tmp_path / "sarsop.policy"
    path.write_text(SARSOP_TIGER, encoding="latin-1")
    return read_sarsop_policy(path, model)


def test_reads_sarsop_output(policy, model) -> None:
    assert len(policy) == 5
    assert list(policy.actions) == [1, 0, 0, 2, 0]
    np.testing.assert_allclose(policy.alphas[0], [-81.5975, 28.4025])
    # 19.3711: SARSOP's lower bound for Tiger (REFERENCE.md).
    assert policy.value(Belief.initial(model)) == pytest.approx(19.3711, abs=1e-9)
    assert policy.action(Belief.initial(model)) == 0  # listen at the uniform belief
    assert policy.action(np.array([0.97, 0.03])) == 2  # sure of tiger-left: open right


@pytest.mark.parametrize("suffix", [".npz", ".policy"])
def test_round_trip(policy, model, tmp_path: Path, suffix: str) -> None:
    path = save_policy(tmp_path / f"p{suffix}", policy, model)
    back = load_policy(path, model)
    np.testing.assert_array_equal(back.alphas, policy.alphas)
    np.testing.assert_array_equal(back.actions, policy.actions)
    assert back.action_labels == model.actions.labels
    assert back.model_digest == model.digest()


@pytest.mark.parametrize("suffix", [".npz", ".policy"])
def test_refuses_a_different_model(policy, model, tmp_path: Path, suffix: str) -> None:
    path = save_policy(tmp_path / f"p{suffix}", policy, model)
    other = tiger(listen_accuracy=0.8)
    with pytest.raises(PolicyFileError) as info:
        load_policy(path, other)
    first = str(info.value).splitlines()[0]
    assert first == f"error: policy `{path}` was computed for a different model"
    assert "kbsdm solve MODEL -o POLICY" in str(info.value)


def test_npz_holds_no_pickles(policy, model, tmp_path: Path) -> None:
    path = save_policy(tmp_path / "p.npz", policy, model)
    with np.load(path, allow_pickle=False) as data:
        assert set(data.files) >= {"alphas", "actions", "action_labels", "model_digest"}
        assert all(data[k].dtype != object for k in data.files)
        assert str(data["model_digest"]) == model.digest()
    with zipfile.ZipFile(path) as z:
        assert all(name.endswith(".npy") for name in z.namelist())


def test_written_xml_is_sarsop_layout(policy, model, tmp_path: Path) -> None:
    path = save_policy(tmp_path / "p.policy", policy, model)
    text = path.read_text(encoding="latin-1")
    assert text.startswith('<?xml version="1.0" encoding="ISO-8859-1"?>\n<Policy version="0.1" type="value"')
    assert '<AlphaVector vectorLength="2" numObsValue="1" numVectors="5">' in text
    assert re.search(r'<Vector action="1" obsValue="0">-81\.5975 28\.4025 </Vector>', text)


def test_sarsop_file_of_wrong_size(tmp_path: Path) -> None:
    three = explicit_pomdp(
        states=["a", "b", "c"], actions=["x", "y", "z"], observations=["o"],
        transition=lambda s, a, sp: float(s == sp), observation=lambda a, sp, o: 1.0,
        reward=lambda s, a: 0.0, discount=0.9,
    )
    path = tmp_path / "sarsop.policy"
    path.write_text(SARSOP_TIGER, encoding="latin-1")
    with pytest.raises(PolicyFileError, match=re.escape(
            f"policy `{path}` has vectors of length 2, the model has 3 states")):
        load_policy(path, three)


def test_sarsop_action_out_of_range(model, tmp_path: Path) -> None:
    path = tmp_path / "bad.policy"
    path.write_text(SARSOP_TIGER.replace('action="2"', 'action="7"'), encoding="latin-1")
    with pytest.raises(PolicyFileError, match="names action 7; the model has 3 actions"):
        load_policy(path, model)


def test_sparse_vectors_are_read(model, tmp_path: Path) -> None:
    text = SARSOP_TIGER.replace(
        '<Vector action="0" obsValue="0">19.3711 19.3711 </Vector>',
        '<SparseVector action="0" obsValue="0"><Entry>0 19.3711</Entry><Entry>1 19.3711</Entry></SparseVector>',
    )
    path = tmp_path / "sparse.policy"
    path.write_text(text, encoding="latin-1")
    p = load_policy(path, model)
    np.testing.assert_allclose(p.alphas[4], [19.3711, 19.3711])


def test_malformed_and_missing_files(model, tmp_path: Path) -> None:
    bad = tmp_path / "bad.policy"
    bad.write_text("<Policy><AlphaVector", encoding="latin-1")
    with pytest.raises(PolicyFileError, match="malformed policy XML"):
        load_policy(bad, model)
    with pytest.raises(PolicyFileError, match="does not exist"):
        load_policy(tmp_path / "none.npz", model)
    with pytest.raises(PolicyFileError, match="unknown policy file extension `.txt`"):
        load_policy(tmp_path / "p.txt", model)
    junk = tmp_path / "junk.npz"
    np.savez(junk, something=np.zeros(2))
    with pytest.raises(PolicyFileError, match="is not a kbsdm policy file"):
        load_policy(junk, model)


def momdp():
    """Two positions (observed) x two doors (hidden): a MOMDP."""
    states = Space.product([Factor("pos", ("a", "b")), Factor("door", ("l", "r"))])
    obs = ["a_hl", "a_hr", "b_hl", "b_hr"]

    def transition(s, a, sp):
        ps, pd = s.split(", ")
        qs, qd = sp.split(", ")
        if pd != qd:
            return 0.0
        if a == "move":
            return float(ps != qs)
        return float(ps == qs)

    def observation(a, sp, o):
        pos, door = (x.split("=")[1] for x in sp.split(", "))
        if o[0] != pos:
            return 0.0
        return 0.8 if o[-1] == door else 0.2

    return explicit_pomdp(
        states=states, actions=["move", "listen"], observations=obs,
        transition=transition, observation=observation,
        reward=lambda s, a: -1.0 if a == "move" else 0.0, discount=0.9,
        observable=("pos",), name="twodoor",
    )


def test_momdp_uses_obs_value(tmp_path: Path) -> None:
    m = momdp()
    rng = np.random.default_rng(0)
    pol = AlphaVectorPolicy.for_model(m, rng.normal(size=(3, 4)), np.array([0, 1, 1]))
    path = save_policy(tmp_path / "m.policy", pol, m)
    text = path.read_text(encoding="latin-1")
    # 3 vectors x 2 observed positions, each over the 2 hidden door values.
    assert '<AlphaVector vectorLength="2" numObsValue="2" numVectors="6">' in text
    assert text.count('obsValue="1"') == 3
    back = load_policy(path, m)
    for x_states in ((0, 1), (2, 3)):  # states with pos=a, with pos=b
        for w in (0.0, 0.3, 1.0):
            b = np.zeros(4)
            b[list(x_states)] = [w, 1 - w]
            assert back.value(b) == pytest.approx(pol.value(b))
            assert back.action(b) == pol.action(b)


def test_momdp_reads_a_policy_of_whole_vectors(tmp_path: Path) -> None:
    # A MOMDP solved as a plain POMDP (a .pomdp file, or the joint form of a
    # .pomdpx that engine.formats writes for models with special states):
    # SARSOP writes whole vectors over every state, numObsValue="1".
    m = momdp()
    vectors = [([1.0, 2.0, 3.0, 4.0], 0), ([4.0, 3.0, 2.0, 1.0], 1)]
    body = "".join(
        f'<Vector action="{a}" obsValue="0">{" ".join(map(str, v))} </Vector>\n'
        for v, a in vectors
    )
    path = tmp_path / "joint.policy"
    path.write_text(
        '<?xml version="1.0" encoding="ISO-8859-1"?>\n<Policy version="0.1" type="value">\n'
        f'<AlphaVector vectorLength="4" numObsValue="1" numVectors="2">\n{body}'
        "</AlphaVector> </Policy>\n",
        encoding="latin-1",
    )
    back = read_sarsop_policy(path, m)
    np.testing.assert_array_equal(back.alphas, [v for v, _ in vectors])
    b = np.array([0.1, 0.2, 0.3, 0.4])  # by hand: 3.0 against 2.0, so vector 0
    assert back.value(b) == pytest.approx(3.0)
    assert back.action(b) == 0


def test_non_finite_and_non_numeric_vector_entries_are_refused(model, tmp_path: Path) -> None:
    # a nan vector entry used to load, and simulate then ran its greedy policy
    # as if nothing were wrong (QA report D7)
    path = tmp_path / "nan.policy"
    path.write_text(SARSOP_TIGER.replace("19.3711 19.3711 ", "nan 19.3711 ", 1), encoding="latin-1")
    with pytest.raises(PolicyFileError, match=r"non-finite vector entry \(nan or inf\)"):
        load_policy(path, model)
    for entry, message in (("0 inf", "non-finite vector entry"), ("x 19.3711", "non-numeric <Entry>")):
        text = SARSOP_TIGER.replace(
            '<Vector action="0" obsValue="0">19.3711 19.3711 </Vector>',
            f'<SparseVector action="0" obsValue="0"><Entry>{entry}</Entry></SparseVector>',
        )
        path.write_text(text, encoding="latin-1")
        with pytest.raises(PolicyFileError, match=message):
            load_policy(path, model)
    with pytest.raises(Exception, match=r"alpha vector 1 of the policy has a non-finite entry"):
        AlphaVectorPolicy(np.array([[0.0, 1.0], [np.nan, 0.0]]), np.array([0, 1]), ("a", "b"), "d")


def test_malformed_xml_is_reported_at_its_line_and_column(model, tmp_path: Path) -> None:
    bad = tmp_path / "bad.policy"
    bad.write_text("<Policy>\n<AlphaVector", encoding="latin-1")
    with pytest.raises(PolicyFileError) as err:
        load_policy(bad, model)
    assert str(err.value).startswith(f"{bad}:2:")
    assert ": error: malformed policy XML: unclosed token" in str(err.value)
    folder = tmp_path / "folder.policy"
    folder.mkdir()
    with pytest.raises(PolicyFileError, match="cannot read policy file"):
        load_policy(folder, model)


def test_momdp_policy_file_is_weaker_at_beliefs_over_several_observed_values(tmp_path: Path) -> None:
    # A SARSOP plane holds one observed value; read back, the other values get
    # min R / (1 - discount).  Every real alpha vector lies above that floor, so
    # each vector read back is pointwise at most the one written: a lower bound
    # still, exact on one observed value, weaker across several (module docstring).
    m = momdp()
    floor = float(np.min(m.R)) / (1.0 - m.discount)
    rng = np.random.default_rng(1)
    pol = AlphaVectorPolicy.for_model(m, floor + rng.uniform(1, 5, size=(3, 4)), np.array([0, 1, 1]))
    back = load_policy(save_policy(tmp_path / "m.policy", pol, m), m)
    mixed = np.array([0.25, 0.25, 0.25, 0.25])  # half on pos=a, half on pos=b
    assert back.value(mixed) < pol.value(mixed) - 1.0
    for b in rng.dirichlet(np.ones(4), size=20):
        assert back.value(b) <= pol.value(b) + 1e-12


def test_broken_npz_archives_are_refused_cleanly(policy, model, tmp_path: Path) -> None:
    good = save_policy(tmp_path / "p.npz", policy, model).read_bytes()
    cases = {
        "empty.npz": b"",                      # EOFError inside numpy
        "cut.npz": good[: len(good) // 2],     # zipfile.BadZipFile
        "flipped.npz": good[:300] + bytes([good[300] ^ 0xFF]) + good[301:],  # bad CRC
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(PolicyFileError, match=r"cannot read policy file"):
            load_policy(tmp_path / name, model)


def test_npz_policy_errors_name_the_file(model, tmp_path: Path) -> None:
    path = tmp_path / "nan.npz"
    np.savez(path, alphas=np.array([[np.nan, 0.0]]), actions=np.array([0]),
             action_labels=np.array(model.actions.labels), model_digest=np.array(model.digest()),
             n_states=np.array(2), format_version=np.array(1))
    with pytest.raises(PolicyFileError, match=rf"policy `{path}`: alpha vector 0 of the policy has a non-finite entry"):
        load_policy(path, model)


# -- the encoding the header declares; the solver that made the vectors -------------


@pytest.mark.parametrize("name, raw", [("tigré", b'model="tigr\xe9"'),
                                       ("虎 tigré", b'model="&#34382; tigr\xe9"')])
def test_policy_xml_is_written_in_the_encoding_its_header_declares(
        name: str, raw: bytes, policy, tmp_path: Path) -> None:
    # (it said ISO-8859-1 and was UTF-8: a model named `tigré` read back as `tigrÃ©`)
    model = dataclasses.replace(tiger(), name=name)
    path = save_policy(tmp_path / "tigré.policy", policy, model)
    data = path.read_bytes()
    assert data.startswith(b'<?xml version="1.0" encoding="ISO-8859-1"?>\n')
    assert raw in data
    data.decode("latin-1")  # every byte is ISO-8859-1 text (the rest are references)
    root = ET.parse(path).getroot()
    assert root.get("model") == name
    back = read_sarsop_policy(path, model)
    np.testing.assert_array_equal(back.alphas, policy.alphas)


def test_policy_files_record_the_solver(model, tmp_path: Path) -> None:
    from planners.solvers import solve

    for solver, certified in (("qmdp", False), ("sarsop", True), ("pbvi", True)):
        result = solve(model, solver, timeout=0.2, clock="work")
        assert result.policy.solver == solver and result.policy.certified is certified
        for suffix in (".npz", ".policy"):
            path = save_policy(tmp_path / f"{solver}{suffix}", result.policy, model)
            back = load_policy(path, model)
            assert back.solver == solver and back.certified is certified


def test_a_policy_file_of_pomdpsol_counts_as_foreign_sarsop_and_an_old_npz_as_unknown(
        policy, model, tmp_path: Path) -> None:
    # (no kbsdm attributes: not known to be of this model, so not certified; it
    # counted as "sarsop", certified for any model of its size, QA 17 finding 1)
    assert policy.solver == "sarsop (foreign .policy)" and not policy.certified
    path = save_policy(tmp_path / "p.npz", policy, model)
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files if k != "solver"}
    old = tmp_path / "old.npz"
    np.savez_compressed(old, **arrays)  # what kbsdm wrote before it recorded the solver
    back = load_policy(old, model)
    assert back.solver == "" and not back.certified


def test_a_momdp_pomdpsol_sees_as_a_plain_pomdp_gets_whole_vectors(tmp_path: Path) -> None:
    # kb/search has a `term` state: its .pomdpx is in the joint form, which
    # pomdpsol solves as a plain POMDP, and pomdpsim refused the per-x layout
    # ("Vector length does not match problem unobserved state size", QA 5).
    # Whole vectors: SARSOP's layout for it, and the round trip is exact at
    # every belief (the per-x layout is exact on one observed value only).
    from domains.search.experiment import compile_search
    from engine.formats.pomdpx import format_pomdpx, writes_factored

    m = compile_search()
    assert m.is_momdp and not writes_factored(m)
    assert 'fullyObs="true"' not in format_pomdpx(m)
    rng = np.random.default_rng(2)
    pol = AlphaVectorPolicy.for_model(m, rng.normal(size=(4, m.n_states)), np.array([0, 3, 5, 9]))
    path = save_policy(tmp_path / "search.policy", pol, m)
    text = path.read_text(encoding="latin-1")
    assert f'<AlphaVector vectorLength="{m.n_states}" numObsValue="1" numVectors="4">' in text
    back = load_policy(path, m)
    np.testing.assert_array_equal(back.alphas, pol.alphas)
    for b in rng.dirichlet(np.ones(m.n_states), size=10):
        assert back.value(b) == pol.value(b)
    # the factored two-door MOMDP keeps SARSOP's per-x planes
    assert writes_factored(momdp())


def test_a_policy_solved_from_a_pomdp_file_has_whole_vectors(tmp_path: Path, capsys) -> None:
    """QA 23: kbsdm's .policy for a MOMDP read from a .pomdp file (kbsdm's header
    keeps the observable factors) was in the per-x layout, which pomdpsim
    refuses for that file ("Vector length does not match problem unobserved
    state size"): a .pomdp is a plain POMDP to SARSOP's tools."""
    from engine.cli import main
    from engine.formats import load_model, save_model

    m = momdp()
    save_model(m, tmp_path / "m.pomdp")
    save_model(m, tmp_path / "m.pomdpx")
    assert load_model(tmp_path / "m.pomdp").is_momdp  # (kbsdm's header keeps it)
    for suffix, layout in ((".pomdp", 'vectorLength="4" numObsValue="1"'),
                           (".pomdpx", 'vectorLength="2" numObsValue="2"')):
        out = tmp_path / f"p{suffix}.policy"
        assert main(["solve", str(tmp_path / f"m{suffix}"), "--timeout", "5", "-o", str(out)]) == 0
        assert layout in out.read_text(encoding="latin-1")
        err = capsys.readouterr().err
        # the start spreads over both positions: the per-x planes cannot value it
        # as the solve did, and the command says so (the .pomdp's whole vectors can)
        assert ("holds one plane per observed value" in err) == (suffix == ".pomdpx")
        assert "initial belief spreads over 2 values" in err
        assert main(["simulate", str(tmp_path / f"m{suffix}"), str(out), "--episodes", "20",
                     "--seed", "0"]) == 0
        assert "initial belief spreads over 2 values" in capsys.readouterr().err
