"""Damaged kbsdm .npz model archives give `error: model archive FILE: ...` (QA s17 formats, finding 5).

Each case changes one thing of an archive that kbsdm wrote (the QA's
npz_mk.py cases: a missing or non-numeric discount, a null atol, a header that
is a JSON list, malformed spaces, provenance or observable factors) or is not
an archive at all; before, these raised KeyError, TypeError, AttributeError or
numpy's "allow_pickle" advice.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from engine.errors import EngineError, ModelError
from engine.formats import load_model, save_model
from engine.formats._common import model_differences
from engine.formats.cassandra import parse_pomdp
from engine.formats.npz import read_npz, write_npz

HEAD = "discount: 0.95\nstates: a b\nactions: x y\nobservations: o p\n"

# -- finding 5: damaged .npz archives ---------------------------------------------------------


def _tiger() -> object:
    return parse_pomdp(HEAD + "T: * identity\nO: * uniform\nR: x : a : * : * 1\n")


def _damage(tmp_path: Path, edit: object, name: str = "m.npz") -> Path:
    src = tmp_path / "good.npz"
    write_npz(_tiger(), src)
    with np.load(src) as npz:
        data = {k: npz[k] for k in npz.files}
    header = json.loads(data["header"].tobytes())
    new = edit(header) if callable(edit) else edit
    data["header"] = np.frombuffer(json.dumps(new).encode(), dtype=np.uint8)
    out = tmp_path / name
    np.savez(out, **data)
    return out


def _drop(key: str):
    def edit(h: dict) -> dict:
        del h[key]
        return h
    return edit


def _set(key: str, value: object):
    def edit(h: dict) -> dict:
        h[key] = value
        return h
    return edit


@pytest.mark.parametrize(("edit", "message"), [
    (_drop("discount"), "lacks `discount`"),
    (_set("discount", "x"), r"`discount` must be a number, found \"x\""),
    (_set("atol", None), "`atol` must be a number, found null"),
    ([1, 2], "header is a JSON list, not an object"),
    (_set("states", [1, 2]), "`states` is a JSON list, not an object"),
    (_set("provenance", [["T", 0, 0, [[1]]]]), "`provenance` is malformed"),
    (_set("provenance", "x"), "`provenance` is malformed"),
    (_set("observable", "state"), "`observable` must be a list of factor names"),
    (_set("T", ["csr"]), "`T` lists 1 matrices for 2 actions"),
    (_set("Z", "dense"), "`Z` must list"),
])
def test_a_damaged_npz_header_names_the_archive(tmp_path: Path, edit: object, message: str) -> None:
    path = _damage(tmp_path, edit)
    with pytest.raises(ModelError, match=message) as err:
        read_npz(path)
    assert err.value.render().startswith(f"error: model archive `{path}`: ")


def test_a_file_that_is_not_a_zip_says_so(tmp_path: Path) -> None:
    path = tmp_path / "text.npz"
    path.write_text("hi\n")
    with pytest.raises(ModelError) as err:
        load_model(path)
    text = err.value.render()
    assert f"`{path}`" in text and "not a zip file" in text
    assert "pickle" not in text
    assert not zipfile.is_zipfile(path)


def test_an_intact_archive_still_reads_back_exactly(tmp_path: Path) -> None:
    model = _tiger()
    save_model(model, tmp_path / "m.npz")
    assert model_differences(load_model(tmp_path / "m.npz"), model) == []


def test_no_damaged_header_gives_a_python_error(tmp_path: Path) -> None:
    # every top-level value replaced by each JSON kind: a message, never a traceback
    write_npz(_tiger(), tmp_path / "good.npz")
    with np.load(tmp_path / "good.npz") as npz:
        keys = list(json.loads(npz["header"].tobytes()))
    for key in keys:
        for value in (None, "x", 1.5, [], {}, [[1]], True):
            path = _damage(tmp_path, _set(key, value))
            try:
                read_npz(path)
            except EngineError as exc:
                assert f"`{path}`" in exc.render(), (key, value)
