"""QA round 16h: ``kbsdm experiment objects --perception shipped`` and ``objects learn``."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from engine.cli import main


def _shipped_data(sinapov14_dir):
    """../shared/data (the fixture skips only when ../shared/data/mpi is absent)."""
    return sinapov14_dir.parents[1]


def test_shipped_experiment_runs_three_properties(sinapov14_dir, capsys) -> None:
    # QA: stopped "observation rates of behaviour `drop` for brown, medium, rice have
    # denominators whose product (4628899488) overflows clingo's integers"; the shipped
    # rates are now capped at 100 (as the demo's), 100^3 = 10^6 < 2^31
    from domains.objects.experiment import SHIPPED_DENOMINATOR

    assert SHIPPED_DENOMINATOR == 100
    argv = ["experiment", "objects", "--data", str(_shipped_data(sinapov14_dir)), "--perception",
            "shipped", "--properties", "3", "--trials", "2", "--timeout", "0.2", "--json"]
    assert main(argv) == 0
    recs = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [r["agent"] for r in recs][0] == "momdp"
    assert {r["condition"]["properties"] for r in recs} == {3}


def test_experiment_overflow_names_its_own_option_and_keeps_finished_records(
    sinapov14_dir, capsys
) -> None:
    # A cap of 5000 leaves the shipped 3-property rates as they are (their products
    # reach 4628899488 >= 2^31): the hint names the experiment's own --max-denominator,
    # 1290 (the largest N with N^3 < 2^31: 1290^3 = 2146689000, 1291^3 > 2^31), not
    # `objects learn`; the 2-property records that finished are printed.
    argv = ["experiment", "objects", "--data", str(_shipped_data(sinapov14_dir)), "--perception",
            "shipped", "--max-denominator", "5000", "--trials", "2", "--timeout", "0.2", "--json"]
    assert main(argv) == 1
    out, err = capsys.readouterr()
    recs = [json.loads(x) for x in out.splitlines()]
    assert len(recs) == 5 and {r["condition"]["properties"] for r in recs} == {2}
    assert "overflows clingo's integers" in err
    assert "hint: rerun with --max-denominator 1290" in err
    assert "objects learn" not in err and "Traceback" not in err


def test_max_denominator_is_refused_with_irrelevant(capsys) -> None:
    with pytest.raises(SystemExit) as info:
        main(["experiment", "objects", "--irrelevant", "1", "--max-denominator", "50"])
    assert info.value.code == 2
    assert "denominators <= 20 at every level" in capsys.readouterr().err


def test_learn_writes_its_dataset_and_the_skipped_predicates(tmp_path, capsys, monkeypatch) -> None:
    # learn defaults to sinapov14, query (without a learned file) to thomason16: the
    # file states its data set as a fact, which query uses as the default.
    import domains.objects.data
    from domains.objects.synthetic import make_dataset
    from planners.objects import KB_DIR, build, parse_query

    d = make_dataset(name="sinapov14", n_objects=8, seed=0,
                     costs={b: 1.0 for b in ("look", "grasp", "lift", "drop", "poke",
                                             "push", "shake", "tap")})
    first = d.objects[0]
    labels = {o: {**v, "crayon": o == first} for o, v in d.labels.items()}
    d = replace(d, labels=labels, predicates=(*d.predicates, "crayon"))
    monkeypatch.setattr(domains.objects.data, "load_dataset", lambda name, data: d)
    assert main(["objects", "learn", "--write-kb", str(tmp_path)]) == 0  # (default sinapov14)
    text = (tmp_path / "learned.lp").read_text()
    assert "learned_dataset(sinapov14).\n" in text
    # crayon: 1 positive, 7 negative objects, fewer than MIN_TRAIN = 2 positives
    assert 'not_learned("crayon", "was skipped by `kbsdm objects learn`: 1 positive and 7' in text
    capsys.readouterr()
    kb = [KB_DIR, tmp_path]
    assert "ask" not in build(["blue"], kb=kb).actions.labels  # sinapov14's behaviours
    with pytest.raises(Exception) as err:
        parse_query("crayon", kb=kb)
    assert "skipped by `kbsdm objects learn`" in str(err.value)
    assert "Did you mean" not in str(err.value)
    # the query command refuses the other data set (exit 1, no traceback)
    assert main(["objects", "query", "blue", "--kb", str(tmp_path), "--dataset", "thomason16",
                 "--timeout", "0.2"]) == 1
    err_text = capsys.readouterr().err
    assert "learned from sinapov14" in err_text and "Traceback" not in err_text
