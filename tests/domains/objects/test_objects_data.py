"""Loaders of the MPI data sets: real files (when ../shared is present) and malformed ones."""

from __future__ import annotations

from fractions import Fraction

import pytest

from domains.objects.data import (
    SINAPOV_BEHAVIOURS,
    MPIDataError,
    load_confusion_counts,
    load_costs,
    load_sinapov14,
    load_thomason16,
)
from planners.objects import KB_DIR, Confusion, build, write_learned


@pytest.fixture(scope="module")
def mpi(shared_dir):
    path = shared_dir / "data" / "mpi"
    if not path.is_dir():
        pytest.skip("../shared/data/mpi is absent")
    return path


def test_sinapov14_shape(mpi):
    d = load_sinapov14(mpi)
    # README section 1a: 36 objects = 3 weights x 3 colours x 4 contents, 10 trials each
    assert len(d.objects) == 36 and len(d.predicates) == 10
    assert {c.behaviour for c in d.contexts} == set(SINAPOV_BEHAVIOURS.values())
    assert all(c.features.shape[0] == 360 for c in d.contexts)
    assert (
        d.labels["light_brown_glass"]["brown"]
        and not d.labels["light_brown_glass"]["blue"]
    )
    assert (
        d.costs["look"] == 0.5 and d.costs["grasp"] == 4.5
    )  # derived_models/action_costs.txt


def test_thomason16_shape(mpi):
    d = load_thomason16(mpi)
    # README section 1b: 32 objects x 5 trials, 81 annotated predicates
    assert len(d.objects) == 32 and len(d.predicates) == 81
    assert all(c.features.shape[0] == 160 for c in d.contexts)
    assert d.costs["grasp"] == 22.0  # action_costs.txt, column c2


def test_data_counts_become_the_observation_row(mpi, tmp_path):
    counts = load_confusion_counts(
        mpi / "sinapov14_icra2014" / "confusion_matrices_train5.csv", SINAPOV_BEHAVIOURS
    )
    # confusion_matrices_train5.csv line 5: blue,look,590,24,225,1561
    assert counts[("look", "blue")] == Confusion(590, 24, 225, 1561)
    write_learned(tmp_path, counts)
    m = build(["blue"], kb=[KB_DIR, tmp_path], dataset="sinapov14")
    a = m.actions.index("look")
    z = m.dense_Z()[a]
    yes = m.states.index({"status": "looked", "blue": "yes"})
    no = m.states.index({"status": "looked", "blue": "no"})
    o_yes = m.observations.index("o(looked,t(blue,yes,nil))")
    # rows of the matrix: TP/(TP+FN) = 590/815, FP/(FP+TN) = 24/1585
    assert z[yes, o_yes] == pytest.approx(float(Fraction(590, 815)), abs=1e-12)
    assert z[no, o_yes] == pytest.approx(float(Fraction(24, 1585)), abs=1e-12)


def _write(path, text):
    path.write_text(text)
    return path


def test_bad_feature_value_names_file_line_field(tmp_path):
    root = tmp_path / "sinapov14_icra2014"
    (root / "sensorimotor_features").mkdir(parents=True)
    (root / "derived_models").mkdir()
    _write(root / "objects.txt", "light_blue_rice\nheavy_green_glass\n")
    _write(root / "derived_models" / "action_costs.txt", "look 0.5\n")
    _write(
        root / "sensorimotor_features" / "look-color.txt",
        "light_blue_rice,1.0,2.0\nheavy_green_glass,1.5,abc\n",
    )
    with pytest.raises(MPIDataError) as err:
        load_sinapov14(tmp_path)
    text = err.value.render()
    assert (
        "look-color.txt:2:3: error:" in text
        and "field 3 (feature 2): `abc` is not a number" in text
    )


def test_unknown_object_and_ragged_rows(tmp_path):
    root = tmp_path / "sinapov14_icra2014"
    (root / "sensorimotor_features").mkdir(parents=True)
    (root / "derived_models").mkdir()
    _write(root / "objects.txt", "light_blue_rice\n")
    _write(root / "derived_models" / "action_costs.txt", "look 0.5\n")
    feat = root / "sensorimotor_features" / "look-color.txt"
    _write(feat, "light_blue_rice,1.0\nheavy_red_sand,2.0\n")
    with pytest.raises(MPIDataError, match="unknown object `heavy_red_sand`"):
        load_sinapov14(tmp_path)
    _write(feat, "light_blue_rice,1.0\nlight_blue_rice,2.0,3.0\n")
    with pytest.raises(MPIDataError, match="line 2 has 3 fields, line 1 has 2"):
        load_sinapov14(tmp_path)
    _write(root / "objects.txt", "blue_rice\n")
    with pytest.raises(MPIDataError, match="not <weight>_<colour>_<contents>"):
        load_sinapov14(tmp_path)


def test_confusion_file_errors(tmp_path):
    header = (
        "pred, behavior, true_positive, false_positive, false_negative, true_negative\n"
    )
    with pytest.raises(MPIDataError, match="header is"):
        load_confusion_counts(
            _write(tmp_path / "a.csv", "pred,behaviour,tp,fp,fn,tn\n")
        )
    with pytest.raises(MPIDataError) as err:
        load_confusion_counts(
            _write(tmp_path / "b.csv", header + "blue,look,1,2,x,4\n")
        )
    assert "b.csv:2:5: error:" in err.value.render()
    assert "field 5 (false_negative): `x` is not a non-negative integer count" in str(
        err.value
    )
    with pytest.raises(MPIDataError, match="has 5 fields"):
        load_confusion_counts(_write(tmp_path / "c.csv", header + "blue,look,1,2,3\n"))
    with pytest.raises(MPIDataError, match="no such data file"):
        load_confusion_counts(tmp_path / "missing.csv")


def test_cost_and_annotation_errors(tmp_path):
    with pytest.raises(MPIDataError, match="is negative"):
        load_costs(_write(tmp_path / "c.txt", "look -1\n"))
    with pytest.raises(MPIDataError, match="expected `behaviour cost`"):
        load_costs(_write(tmp_path / "d.txt", "look\n"))
    root = tmp_path / "thomason16_ijcai2016"
    root.mkdir()
    _write(
        root / "full_annotations_32x81.csv",
        "oidx,object_id,object_name,blue\n0,1,can,2\n",
    )
    with pytest.raises(MPIDataError, match=r"field 4 \(blue\): `2` is not 0 or 1"):
        load_thomason16(tmp_path)


def test_duplicate_confusion_row(tmp_path):
    header = (
        "pred, behavior, true_positive, false_positive, false_negative, true_negative\n"
    )
    path = _write(tmp_path / "d.csv", header + "blue,look,1,2,3,4\nblue,look,1,2,3,4\n")
    with pytest.raises(MPIDataError, match="a second row for predicate `blue`"):
        load_confusion_counts(path)


def test_non_utf8_byte_names_file_line_and_byte(tmp_path):
    path = tmp_path / "costs.txt"
    path.write_bytes(b"look 0.5\ngr\xe4sp 4.5\n")
    with pytest.raises(MPIDataError) as err:
        load_costs(path)
    assert "costs.txt:2:3: error: invalid UTF-8 byte 0xe4" in err.value.render()
