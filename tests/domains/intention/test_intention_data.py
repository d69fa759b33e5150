"""The LCORPP trajectory loader: the real files, and broken copies that must be rejected."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from domains.intention.data import (
    DATASET_SUBDIR,
    TrajectoryDataError,
    find_dataset_dir,
    load_lcorpp,
)

SHARED_DATA = Path(__file__).resolve().parents[3].parent / "shared" / "data"
REAL = SHARED_DATA / DATASET_SUBDIR


@pytest.fixture(scope="module")
def real():
    if not REAL.is_dir():
        pytest.skip("../shared/data/lcorpp_trajectories/lcorpp_own is absent")
    return load_lcorpp(SHARED_DATA)


def test_real_data_has_123_labelled_trajectories(real) -> None:
    # ../shared/data/README.md section 2a: 123 rows x 306 columns, first 63 labelled 1, then 60 labelled 0
    assert len(real) == 123
    assert real.length == 304
    assert real.points.shape == (123, 304, 2)
    assert real.counts() == {1: 63, 0: 60}
    assert real.labels[:63].tolist() == [1] * 63
    assert real.labels[63:].tolist() == [0] * 60


def test_real_data_values_match_the_files(real) -> None:
    # First record of interposx.csv / interposy.csv as text: "11163601,-984,-989.9407894737,..."
    assert real.ids[0] == "11163601"
    x_line = (REAL / "interposx.csv").read_text().splitlines()[0].split(",")
    y_line = (REAL / "interposy.csv").read_text().splitlines()[0].split(",")
    assert real.points[0, 0].tolist() == [-984.0, float(y_line[1])]
    assert real.points[0, 1, 0] == pytest.approx(-989.9407894737, abs=1e-9)
    np.testing.assert_array_equal(real.points[0, :, 0], np.array(x_line[1:-1], dtype=float))
    np.testing.assert_array_equal(real.points[0, :, 1], np.array(y_line[1:-1], dtype=float))


def test_data_dir_may_be_the_csv_folder_itself(real) -> None:
    assert find_dataset_dir(REAL) == REAL
    assert find_dataset_dir(SHARED_DATA) == REAL
    assert find_dataset_dir(None) == REAL  # default: ../shared/data beside the repository
    direct = load_lcorpp(REAL)
    np.testing.assert_array_equal(direct.points, real.points)


# --------------------------------------------------------------------- broken files


def _write(folder: Path, x_rows: list[str], y_rows: list[str]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "interposx.csv").write_text("".join(r + "\n" for r in x_rows))
    (folder / "interposy.csv").write_text("".join(r + "\n" for r in y_rows))
    return folder


GOOD_X = ["11,1,2,3,1", "12,4,5,6,0"]
GOOD_Y = ["11,7,8,9,1", "12,1,1,1,0"]


def test_small_good_files_load(tmp_path: Path) -> None:
    d = load_lcorpp(_write(tmp_path, GOOD_X, GOOD_Y))
    assert d.ids == ("11", "12")
    assert d.points[0].tolist() == [[1, 7], [2, 8], [3, 9]]
    assert d.labels.tolist() == [1, 0]


def _error(tmp_path: Path, x_rows: list[str], y_rows: list[str]) -> str:
    folder = _write(tmp_path, x_rows, y_rows)
    with pytest.raises(TrajectoryDataError) as info:
        load_lcorpp(folder)
    return info.value.render()


def test_non_number_names_file_record_and_field(tmp_path: Path) -> None:
    text = _error(tmp_path, ["11,1,2,3,1", "12,4,abc,6,0"], GOOD_Y)
    x = tmp_path / "interposx.csv"
    # "12,4,abc" : field 3 starts at column 6 of line 2
    assert text.splitlines()[0] == (
        f"{x}:2:6: error: record 2, field 3 (position 2): `abc` is not a number"
    )


@pytest.mark.parametrize("field", ["1_000", "1_0.5", "١٢"])
def test_digit_grouping_and_non_ascii_digits_are_not_numbers(tmp_path: Path, field: str) -> None:
    # Python's float() reads `1_000` as 1000.0 and `١٢` (Arabic-Indic digits) as 12.0: such a
    # field loaded as a coordinate.  "12,4," puts field 3 at column 6 of line 2.
    text = _error(tmp_path, ["11,1,2,3,1", f"12,4,{field},6,0"], GOOD_Y)
    assert text.splitlines()[0] == (
        f"{tmp_path / 'interposx.csv'}:2:6: error: record 2, field 3 (position 2): "
        f"`{field}` is not a number"
    )


@pytest.mark.parametrize("row, what", [("1_1,1,2,3,1", "field 1 (id): `1_1` is not an integer"),
                                       ("11,1,2,3,1_0", "field 5 (label): `1_0` is not a label")])
def test_digit_grouping_in_an_id_or_label_is_refused(tmp_path: Path, row: str, what: str) -> None:
    text = _error(tmp_path, [row, "12,4,5,6,0"], GOOD_Y)
    assert "interposx.csv:1:" in text and f"error: record 1, {what}" in text


def test_nan_position_is_rejected(tmp_path: Path) -> None:
    text = _error(tmp_path, GOOD_X, ["11,7,nan,9,1", "12,1,1,1,0"])
    assert re.match(rf"{re.escape(str(tmp_path / 'interposy.csv'))}:1:6: error: record 1, "
                    r"field 3 \(position 2\): `nan` is not a finite number", text)


def test_bad_label(tmp_path: Path) -> None:
    text = _error(tmp_path, ["11,1,2,3,2", "12,4,5,6,0"], GOOD_Y)
    first = text.splitlines()[0]
    assert first.startswith(f"{tmp_path / 'interposx.csv'}:1:10: error: record 1, field 5 (label)")
    assert "`2` is not a label; expected 1 (interested) or 0 (not interested)" in first


def test_wrong_field_count_names_the_record(tmp_path: Path) -> None:
    text = _error(tmp_path, ["11,1,2,3,1", "12,4,5,0"], GOOD_Y)
    lines = text.splitlines()
    assert lines[0] == (
        f"{tmp_path / 'interposx.csv'}:2: error: record 2 has 4 fields; expected 5 like the "
        "first record (id, 3 positions, label)"
    )
    assert lines[1] == f"{tmp_path / 'interposx.csv'}:1: note: the first record sets the width"


def test_bad_id(tmp_path: Path) -> None:
    text = _error(tmp_path, ["11.5,1,2,3,1", "12,4,5,6,0"], GOOD_Y)
    assert "interposx.csv:1:1: error: record 1, field 1 (id): `11.5` is not an integer" in text


def test_files_disagree_on_ids(tmp_path: Path) -> None:
    text = _error(tmp_path, GOOD_X, ["11,7,8,9,1", "13,1,1,1,0"])
    assert text.splitlines()[0] == (
        f"{tmp_path / 'interposy.csv'}:2:1: error: record 2 is trajectory `13` here but "
        "`12` in interposx.csv"
    )


def test_files_disagree_on_labels(tmp_path: Path) -> None:
    text = _error(tmp_path, GOOD_X, ["11,7,8,9,0", "12,1,1,1,0"])
    assert text.splitlines()[0] == (
        f"{tmp_path / 'interposy.csv'}:1:10: error: record 1 (trajectory `11`) has label 0 "
        "here but 1 in interposx.csv"
    )


def test_files_disagree_on_record_count(tmp_path: Path) -> None:
    text = _error(tmp_path, GOOD_X, GOOD_Y[:1])
    assert "has 2 records but" in text and "has 1" in text


def test_files_disagree_on_length(tmp_path: Path) -> None:
    text = _error(tmp_path, GOOD_X, ["11,7,8,1", "12,1,1,0"])
    assert "record 1 (trajectory `11`) has 2 y positions but 3 x positions" in text


def test_missing_y_file(tmp_path: Path) -> None:
    (tmp_path / "interposx.csv").write_text("11,1,2,1\n")
    with pytest.raises(TrajectoryDataError, match=r"missing data file `.*interposy\.csv`"):
        load_lcorpp(tmp_path)


def test_empty_file(tmp_path: Path) -> None:
    _write(tmp_path, GOOD_X, [])
    with pytest.raises(TrajectoryDataError, match=r"interposy\.csv:1: error: `.*` holds no records"):
        load_lcorpp(tmp_path)


def test_no_data_folder_says_how_to_fix(tmp_path: Path) -> None:
    with pytest.raises(TrajectoryDataError) as info:
        load_lcorpp(tmp_path / "nowhere")
    text = info.value.render()
    assert "error: no LCORPP trajectories in" in text
    assert "hint: pass --data DIR" in text


def test_a_byte_that_is_not_utf8_is_located(tmp_path: Path) -> None:
    # (reported at line 1 with the byte's offset before)
    folder = _write(tmp_path, ["11,1,2,3,1", "12,4,5,6,0"], GOOD_Y)
    x = folder / "interposx.csv"
    x.write_bytes(b"11,1,2,3,1\n12,4,5\xe9,6,0\n")
    with pytest.raises(TrajectoryDataError) as info:
        load_lcorpp(folder)
    assert info.value.render().startswith(f"{x}:2:7: error: invalid UTF-8 byte 0xe9: data files are UTF-8")  # after "12,4,5"
