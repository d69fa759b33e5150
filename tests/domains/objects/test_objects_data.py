"""Loaders of the MPI data sets: real files (when ../shared is present) and malformed ones."""

from __future__ import annotations

from fractions import Fraction

import pytest

from domains.objects.data import (
    SINAPOV_BEHAVIOURS,
    SINAPOV_CONTEXTS,
    SINAPOV_TRIALS,
    THOMASON_BEHAVIOURS,
    THOMASON_CONTEXTS,
    THOMASON_TRIALS,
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


SIN_OBJECTS = ["light_blue_rice", "heavy_green_glass"]
SIN_COSTS = "".join(f"{b} 1.0\n" for b in SINAPOV_BEHAVIOURS.values())


def _sinapov(tmp_path, objects=SIN_OBJECTS):
    """A complete, tiny Sinapov14 tree: every context, 10 trials per object."""
    root = tmp_path / "sinapov14_icra2014"
    (root / "sensorimotor_features").mkdir(parents=True)
    (root / "derived_models").mkdir()
    _write(root / "objects.txt", "".join(o + "\n" for o in objects))
    _write(root / "derived_models" / "action_costs.txt", SIN_COSTS)
    rows = "".join(
        f"{o},{i}.0,{t}.5\n" for t in range(SINAPOV_TRIALS) for i, o in enumerate(objects)
    )
    for c in SINAPOV_CONTEXTS:
        _write(root / "sensorimotor_features" / f"{c}.txt", rows)
    return root


def _thomason(tmp_path, n=2):
    """A complete, tiny Thomason16 tree: objects 1..n, every context, 5 trials."""
    root = tmp_path / "thomason16_ijcai2016"
    (root / "sensorimotor_features").mkdir(parents=True)
    _write(
        root / "full_annotations_32x81.csv",
        "oidx,object_id,object_name,blue,red\n"
        + "".join(f"{i},{i + 1},obj{i + 1},{i % 2},{1 - i % 2}\n" for i in range(n)),
    )
    _write(root / "object_list.csv", "".join(f"obj{i},{i}\n" for i in range(1, n + 1)))
    _write(
        root / "action_costs.txt",
        "".join(f"{b},1.0,2.0\n" for b in THOMASON_BEHAVIOURS),
    )
    rows = "".join(
        f"{o},{t},{o}.0,{t}.5\n" for o in range(1, n + 1) for t in range(THOMASON_TRIALS)
    )
    for c in THOMASON_CONTEXTS:
        _write(root / "sensorimotor_features" / f"{c}.txt", rows)
    return root


def test_complete_synthetic_trees_load(tmp_path):
    d = load_sinapov14(_sinapov(tmp_path))
    assert len(d.contexts) == 16 and d.contexts[0].features.shape == (20, 2)
    t = load_thomason16(_thomason(tmp_path))
    assert len(t.contexts) == 18 and t.costs["grasp"] == 2.0


def test_bad_feature_value_names_file_line_field(tmp_path):
    root = _sinapov(tmp_path)
    feat = root / "sensorimotor_features" / "look-color.txt"
    lines = feat.read_text().splitlines()
    lines[1] = "heavy_green_glass,1.5,abc"
    _write(feat, "\n".join(lines) + "\n")
    with pytest.raises(MPIDataError) as err:
        load_sinapov14(tmp_path)
    text = err.value.render()
    assert (
        "look-color.txt:2:3: error:" in text
        and "field 3 (feature 2): `abc` is not a number" in text
    )


def test_unknown_object_and_ragged_rows(tmp_path):
    root = _sinapov(tmp_path)
    feat = root / "sensorimotor_features" / "look-color.txt"
    good = feat.read_text()
    _write(feat, good + "heavy_red_sand,2.0,1.0\n")
    with pytest.raises(MPIDataError, match="unknown object `heavy_red_sand`"):
        load_sinapov14(tmp_path)
    _write(feat, good.replace("heavy_green_glass,1.0,0.5", "heavy_green_glass,1.0,0.5,3.0", 1))
    with pytest.raises(MPIDataError, match="line 2 has 4 fields, line 1 has 3"):
        load_sinapov14(tmp_path)
    _write(root / "objects.txt", "blue_rice\n")
    with pytest.raises(MPIDataError, match="not <weight>_<colour>_<contents>"):
        load_sinapov14(tmp_path)


def test_an_empty_or_repeating_object_list_is_named(tmp_path):
    # (QA 20: an empty objects.txt was blamed on the first feature file's first
    # object; a repeated object was not reported at all)
    root = _sinapov(tmp_path)
    _write(root / "objects.txt", "\n\n")
    with pytest.raises(MPIDataError) as info:
        load_sinapov14(tmp_path)
    assert info.value.message == f"{root / 'objects.txt'} lists no object"
    _write(root / "objects.txt", "light_blue_rice\n\nheavy_green_glass\nlight_blue_rice\n")
    with pytest.raises(MPIDataError) as info:
        load_sinapov14(tmp_path)
    assert info.value.first_line() == (f"{root / 'objects.txt'}:4: error: line 4: object "
                                       "`light_blue_rice` is listed twice")
    assert [n.span.line for n in info.value.notes] == [1]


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
    root = _thomason(tmp_path)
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


def test_empty_feature_and_annotation_files(tmp_path):
    root = _sinapov(tmp_path)
    feat = root / "sensorimotor_features" / "poke-audio.txt"
    _write(feat, "")
    with pytest.raises(MPIDataError, match=r"poke-audio.txt` is empty; expected 20 rows"):
        load_sinapov14(tmp_path)
    troot = _thomason(tmp_path)
    _write(troot / "full_annotations_32x81.csv", "")
    with pytest.raises(MPIDataError) as err:
        load_thomason16(tmp_path)
    assert "full_annotations_32x81.csv:1: error: empty annotation file" in err.value.render()


def test_missing_truncated_and_duplicated_feature_files(tmp_path):
    root = _sinapov(tmp_path)
    feat = root / "sensorimotor_features"
    good = (feat / "poke-audio.txt").read_text()
    (feat / "poke-audio.txt").unlink()
    with pytest.raises(MPIDataError, match=r"1 of the 16 feature files are missing .*`poke-audio.txt`"):
        load_sinapov14(tmp_path)
    _write(feat / "poke-audio.txt", "".join(good.splitlines(True)[:-3]))
    with pytest.raises(MPIDataError, match=r"poke-audio.txt` has 17 rows; expected 20 \(2 objects x 10 trials\)"):
        load_sinapov14(tmp_path)
    # one object's trial replaced by another's: 11 rows of one object
    lines = good.splitlines(True)
    lines[1] = lines[0]
    _write(feat / "poke-audio.txt", "".join(lines))
    with pytest.raises(MPIDataError) as err:
        load_sinapov14(tmp_path)
    assert "poke-audio.txt:" in err.value.render()
    assert "object `light_blue_rice` has more than 10 trials" in str(err.value)
    troot = _thomason(tmp_path)
    tfeat = troot / "sensorimotor_features" / "hold_audio.txt"
    lines = tfeat.read_text().splitlines(True)
    lines[1] = lines[0]  # object 1, trial 0 twice; trial 1 lost
    _write(tfeat, "".join(lines))
    with pytest.raises(MPIDataError) as err:
        load_thomason16(tmp_path)
    text = err.value.render()
    assert "hold_audio.txt:2: error: line 2: a second row for object `1`, trial 0" in text
    assert "hold_audio.txt:1: note: the first one" in text


def test_cost_file_must_have_each_behaviour_once(tmp_path):
    root = _sinapov(tmp_path)
    costs = root / "derived_models" / "action_costs.txt"
    _write(costs, "")
    with pytest.raises(MPIDataError, match="action_costs.txt` is empty"):
        load_sinapov14(tmp_path)
    _write(costs, SIN_COSTS.replace("poke 1.0\n", ""))
    with pytest.raises(MPIDataError, match="has no row for behaviour `poke`"):
        load_sinapov14(tmp_path)
    _write(costs, SIN_COSTS + "look 9.0\n")
    with pytest.raises(MPIDataError) as err:
        load_sinapov14(tmp_path)
    assert "action_costs.txt:9: error: line 9: a second row for behaviour `look`" in (
        err.value.render()
    )
    _write(costs, SIN_COSTS + "pokee 9.0\n")
    with pytest.raises(MPIDataError, match="unknown behaviour `pokee`"):
        load_sinapov14(tmp_path)
    troot = _thomason(tmp_path)
    tcosts = troot / "action_costs.txt"
    _write(tcosts, tcosts.read_text().replace("grasp,1.0,2.0", "grasp,4.3"))
    with pytest.raises(MPIDataError) as err:
        load_thomason16(tmp_path)
    assert "action_costs.txt:2: error: line 2 has 2 fields; expected 3" in err.value.render()


def test_annotation_duplicates_are_refused(tmp_path):
    root = _thomason(tmp_path)
    ann = root / "full_annotations_32x81.csv"
    good = ann.read_text()
    _write(ann, good + "1,2,obj2b,1,1\n")
    with pytest.raises(MPIDataError) as err:
        load_thomason16(tmp_path)
    text = err.value.render()
    assert "full_annotations_32x81.csv:4:2: error: line 4, field 2: a second row for object_id `2`" in text
    assert "full_annotations_32x81.csv:3: note: the first one" in text
    _write(ann, good.replace("blue,red", "blue,blue"))
    with pytest.raises(MPIDataError, match="field 5: predicate `blue` is also field 4"):
        load_thomason16(tmp_path)


def test_confusion_file_complete_and_in_vocabulary(tmp_path):
    from domains.objects.experiment import _shipped_counts

    root = _sinapov(tmp_path)
    d = load_sinapov14(tmp_path)
    header = (
        "pred, behavior, true_positive, false_positive, false_negative, true_negative\n"
    )
    rows = [f"{p},{b},1,2,3,4\n" for b in [*SINAPOV_BEHAVIOURS, "crush"] for p in d.predicates]
    conf = root / "confusion_matrices_train12.csv"
    _write(conf, header + "".join(rows))
    assert len(_shipped_counts(d, tmp_path)) == len(d.predicates) * 8
    _write(conf, header + "".join(rows[:9]))
    with pytest.raises(MPIDataError, match=r"lacks 39 of the 48 predicate/behaviour rows"):
        _shipped_counts(d, tmp_path)
    _write(conf, header + "".join(rows) + "purple,look,1,2,3,4\n")
    with pytest.raises(MPIDataError) as err:
        _shipped_counts(d, tmp_path)
    assert f"confusion_matrices_train12.csv:{len(rows) + 2}:1: error:" in err.value.render()
    assert "predicate `purple` is not one of the data set's predicates" in str(err.value)


def test_learn_skips_predicates_that_cannot_be_learned(tmp_path, capsys):
    """`objects learn` leaves out what `experiment objects` leaves out (all-positive `object`)."""
    import numpy as np

    from engine.cli import main

    root = _thomason(tmp_path, n=6)
    ann = root / "full_annotations_32x81.csv"
    _write(
        ann,
        "oidx,object_id,object_name,blue,object\n"
        + "".join(f"{i},{i + 1},obj{i + 1},{i % 2},1\n" for i in range(6)),
    )
    rng = np.random.default_rng(0)
    for c in THOMASON_CONTEXTS:  # separable on `blue`
        _write(
            root / "sensorimotor_features" / f"{c}.txt",
            "".join(
                f"{o},{t},{(o % 2) * 3 + rng.normal():.3f},{rng.normal():.3f}\n"
                for o in range(1, 7)
                for t in range(THOMASON_TRIALS)
            ),
        )
    kb = tmp_path / "kb"
    kb.mkdir()
    argv = ["objects", "learn", "--dataset", "thomason16", "--data", str(tmp_path)]
    assert main([*argv, "--write-kb", str(kb)]) == 0
    out = capsys.readouterr()
    assert "skipped 1 of 2 predicates" in out.err and "object" in out.err
    assert "8 behaviour-predicate confusion matrices" in out.out
    assert "blue" in (kb / "learned.lp").read_text()
    # --max-denominator N writes each row's rate with a denominator <= N (the option the
    # overflow error's hint names; it was a parameter of write_learned only)
    import re

    assert main([*argv, "--write-kb", str(kb), "--max-denominator", "3"]) == 0
    text = (kb / "learned.lp").read_text()
    assert "% rescaled: rates to denominators <= 3" in text
    rows = re.findall(r"^confusion\(\w+, blue, (\d+), (\d+), (\d+), (\d+)\)\.$", text, re.M)
    assert len(rows) == 8
    for tp, fp, fn, tn in rows:
        assert 0 < int(tp) + int(fn) <= 3 and 0 < int(fp) + int(tn) <= 3


def _copy(mpi, tmp_path, name):
    """A writable copy of the shipped data set ``name`` under ``tmp_path``."""
    src = mpi / name
    for f in src.rglob("*"):
        if f.is_file():
            dest = tmp_path / name / f.relative_to(src)
            dest.parent.mkdir(parents=True, exist_ok=True)
            dest.write_bytes(f.read_bytes())
    return tmp_path / name


def _same(a, b):
    import numpy as np

    for attr in ("name", "labels", "predicates", "costs"):
        assert getattr(a, attr) == getattr(b, attr)
    assert [(c.behaviour, c.modality, c.keys) for c in a.contexts] == [
        (c.behaviour, c.modality, c.keys) for c in b.contexts
    ]
    for x, y in zip(a.contexts, b.contexts, strict=True):
        assert np.array_equal(x.features, y.features)


def _error(load, folder):
    with pytest.raises(MPIDataError) as err:
        load(folder)
    return err.value.render()


def test_thomason16_annotations_agree_with_object_ids(mpi, tmp_path):
    """Row k: oidx k, object_id k + 1, object_list.csv's name; no silent mix-up."""
    root = _copy(mpi, tmp_path, "thomason16_ijcai2016")
    ann = root / "full_annotations_32x81.csv"
    objects = root / "object_list.csv"
    good, listed = ann.read_text(), objects.read_text()
    rows = good.splitlines(True)  # rows[k] = object k (oidx k - 1), line k + 1
    assert rows[5].startswith("4,5,")

    oidx_error = (
        "full_annotations_32x81.csv:6:1: error: line 6, field 1: "
        "oidx `5` in object row 5; expected 4"
    )
    _write(ann, "".join([*rows[:5], "5" + rows[5][1:], *rows[6:]]))
    assert oidx_error in _error(load_thomason16, tmp_path)

    _write(ann, "".join([*rows[:5], "4,6" + rows[5][3:], *rows[6:]]))
    assert (
        "full_annotations_32x81.csv:6:2: error: line 6, field 2: "
        "object_id `6` does not match oidx `4`"
    ) in _error(load_thomason16, tmp_path)

    _write(ann, "".join([*rows[:5], *rows[6:]]))  # object 5's row lost
    assert oidx_error in _error(load_thomason16, tmp_path)

    # objects 1 and 2 exchange names and labels, ids kept: the labels would
    # silently go to the other object's features
    one, two = rows[1].split(",", 2), rows[2].split(",", 2)
    _write(ann, "".join([rows[0], f"0,1,{two[2]}", f"1,2,{one[2]}", *rows[3:]]))
    text = _error(load_thomason16, tmp_path)
    assert (
        "full_annotations_32x81.csv:2:3: error: line 2, field 3: object_name "
        "`small_orange_bug_repellent` is not the name of object_id `1`, "
        "`diced_tomatoes_can_full`"
    ) in text
    assert "object_list.csv:1: note: object_id `1` is named here" in text

    # an annotated object without features: named in the feature file's error
    extra = "32,33,new_object," + rows[1].split(",", 3)[3]
    _write(ann, good + extra)
    text = _error(load_thomason16, tmp_path)
    assert (
        "full_annotations_32x81.csv:34:2: error: line 34, field 2: "
        "object_id `33` is not in"
    ) in text
    _write(objects, listed + "new_object,33\n")
    text = _error(load_thomason16, tmp_path)
    assert "drop_audio.txt` has 160 rows; expected 165 (33 objects x 5 trials)" in text
    assert "full_annotations_32x81.csv:34: note: object `33` is defined here" in text

    # features of an object without annotations
    _write(ann, "".join(rows[:-1]))
    _write(objects, "".join(listed.splitlines(True)[:-1]))
    text = _error(load_thomason16, tmp_path)
    assert "drop_audio.txt:156:1: error: line 156, field 1: unknown object id `32`" in text
    assert "the objects are the 31 object_ids of" in text

    _write(objects, listed)  # listed but not annotated
    assert (
        "object_list.csv:32: error: line 32: object `butter_container_with_coffee` "
        "(object_id `32`) has no row in"
    ) in _error(load_thomason16, tmp_path)

    _write(ann, good)
    _same(load_thomason16(tmp_path), load_thomason16(mpi))


def test_unexpected_feature_files_are_named_and_not_read(mpi, tmp_path):
    """A feature-file name not of the data set is warned about and skipped; others are ignored."""
    import warnings

    from engine.errors import EngineWarning

    root = _copy(mpi, tmp_path, "thomason16_ijcai2016")
    feat = root / "sensorimotor_features"
    audio = (feat / "drop_audio.txt").read_bytes()
    effort = (feat / "drop_effort.txt").read_bytes()
    # ignored quietly: not named like feature files, hidden, README, in a
    # sub-folder, or the data set's own unread files
    (feat / "notes.md").write_text("x")
    (feat / "README_mine.txt").write_text("x")
    (feat / "look-color.txt").write_bytes(audio)
    (feat / ".drop_audio.txt").write_bytes(audio)
    (feat / "drop_audio.txt.bak").write_bytes(audio)
    (feat / "old").mkdir()
    (feat / "old" / "poke_audio.txt").write_bytes(audio)
    (feat / "drop_position.txt").write_bytes(effort)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # (no warning either)
        _same(load_thomason16(tmp_path), load_thomason16(mpi))

    (feat / "poke_audio.txt").write_bytes(audio)  # a behaviour Thomason16 does not have
    with pytest.warns(EngineWarning) as caught:
        got = load_thomason16(tmp_path)
    _same(got, load_thomason16(mpi))  # (an earlier loader read it as a 19th context)
    text = str(caught[0].message)
    assert f"1 unexpected feature file in `{feat}`, not read" in text
    assert "`poke_audio.txt`: `poke` is not a behaviour of Thomason16" in text
    (feat / "drop_audio_old.txt").write_bytes(audio)  # a modality it does not have
    with pytest.warns(EngineWarning) as caught:
        _same(load_thomason16(tmp_path), load_thomason16(mpi))
    text = str(caught[0].message)
    assert "2 unexpected feature files" in text
    assert (
        "`drop_audio_old.txt`: behaviour `drop` has no such modality; "
        "its files are `drop_audio.txt`"
    ) in text
    # a misnamed needed file: the warning names it, the missing context is an error
    (feat / "drop_audio.txt").rename(feat / "drop-audio.txt")
    (feat / "drop_audio_old.txt").rename(feat / "drop_audio2.txt")
    with pytest.warns(EngineWarning, match="drop_audio2.txt"):
        text = _error(load_thomason16, tmp_path)
    assert "drop_audio" in text

    sroot = _copy(mpi, tmp_path, "sinapov14_icra2014")
    sfeat = sroot / "sensorimotor_features"
    poke = (sfeat / "poke-audio.txt").read_bytes()
    (sfeat / "squeeze-audio.txt").write_bytes(poke)
    with pytest.warns(EngineWarning, match="`squeeze-audio.txt`: `squeeze` is not a behaviour of Sinapov14"):
        load_sinapov14(tmp_path)