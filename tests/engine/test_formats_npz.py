"""kbsdm's .npz model format: exact, pickle-free, with readable errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from engine.errors import ModelError, SourceSpan
from engine.formats import load_model, save_model
from engine.formats._common import model_differences
from engine.formats.npz import read_npz, write_npz
from engine.model import explicit_pomdp
from engine.spaces import Factor, Space


def _model():
    states = Space.from_assignments(
        [Factor("x", ("a", "b", "c")), Factor("y", ("u", "v"))],
        [{"x": "a", "y": "u"}, {"x": "c", "y": "v"}, {"x": "b", "y": "v"}],
    )
    rng = np.random.default_rng(11)
    m = explicit_pomdp(
        states=states, actions=["go", "stay"], observations=["o1", "o2"],
        transition=rng.dirichlet(np.ones(3), size=(2, 3)), observation=rng.dirichlet(np.ones(2), size=(2, 3)),
        reward=rng.normal(size=(2, 3)), discount=0.97, initial=[1 / 3, 1 / 3, 1 / 3], name="tiny",
    )
    return m.replace(provenance={("transition", 0, -1): (SourceSpan("kb/m.lp", 3, 1, None, 20),)})


def test_round_trip_keeps_numbers_storage_and_provenance(tmp_path: Path) -> None:
    m = _model()
    write_npz(m, tmp_path / "m.npz")
    back = read_npz(tmp_path / "m.npz")
    assert model_differences(back, m) == []
    assert back.provenance == m.provenance
    # members are plain arrays: the file loads without pickle
    with np.load(tmp_path / "m.npz", allow_pickle=False) as z:
        assert "states_table" in z.files and z["header"].dtype == np.uint8


def test_sparse_matrices_stay_sparse(tmp_path: Path) -> None:
    S = 300
    T = np.zeros((1, S, S))
    T[0, np.arange(S), (np.arange(S) * 7) % S] = 1.0
    m = explicit_pomdp(states=[f"s{i}" for i in range(S)], actions=["go"], observations=["o"],
                       transition=T, observation=np.ones((1, S, 1)), reward=np.zeros((1, S)), discount=0.9)
    save_model(m, tmp_path / "big.npz")
    back = load_model(tmp_path / "big.npz")
    assert sp.issparse(back.T[0]) and model_differences(back, m) == []


def test_not_a_model_archive(tmp_path: Path) -> None:
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ModelError) as info:
        read_npz(tmp_path / "other.npz")
    # a binary file has no lines: the message names the file, no `:1:`
    assert info.value.render() == (
        f"error: `{tmp_path / 'other.npz'}` is not a kbsdm model archive (no `header` member)")
    (tmp_path / "junk.npz").write_bytes(b"not a zip file")
    with pytest.raises(ModelError, match="cannot read the model archive"):
        read_npz(tmp_path / "junk.npz")
    with pytest.raises(ModelError, match="does not exist"):
        load_model(tmp_path / "missing.npz")


def test_an_empty_model_archive_is_refused_cleanly(tmp_path: Path) -> None:
    (tmp_path / "empty.npz").write_bytes(b"")  # numpy raises EOFError
    with pytest.raises(ModelError, match=r"^error: cannot read the model archive `.*empty.npz`"):
        read_npz(tmp_path / "empty.npz")


def test_a_policy_archive_given_as_the_model_is_named(tmp_path: Path) -> None:
    # `kbsdm simulate POLICY.npz MODEL` (swapped) or `kbsdm solve policy.npz`: the
    # members planners.policy_files.write_npz writes
    np.savez(tmp_path / "pol.npz", alphas=np.zeros((1, 2)), actions=np.zeros(1, dtype=np.int64),
             action_labels=np.array(["go"]), model_digest=np.array("0" * 64),
             n_states=np.array(2), format_version=np.array(1))
    with pytest.raises(ModelError) as info:
        load_model(tmp_path / "pol.npz")
    first = info.value.first_line()
    assert first == (f"error: `{tmp_path / 'pol.npz'}` is a kbsdm policy file, not a model "
                     "(arguments swapped?)")


def test_errors_inside_a_model_archive_name_it_without_a_line(tmp_path: Path) -> None:
    np.savez(tmp_path / "h.npz", header=np.frombuffer(b"{bad", dtype=np.uint8))
    with pytest.raises(ModelError) as info:
        read_npz(tmp_path / "h.npz")
    assert info.value.span is None and f"`{tmp_path / 'h.npz'}`" in info.value.message
