"""kbsdm's own exact binary model format: a NumPy ``.npz`` archive.

Everything is stored as plain arrays and one JSON header, never pickled
objects (the reader loads with ``allow_pickle=False``), so a file from an
untrusted source cannot run code.  Members:

``header``
    UTF-8 JSON as ``uint8``: format version, name, discount, atol, the three
    spaces (factors, specials; a pruned table is a separate member),
    observable factors, provenance, and for each T / Z matrix whether it is
    dense or CSR.
``states_table`` / ``actions_table`` / ``observations_table``
    Present only for spaces that are not the full product of their factors.
``T_<a>`` or ``T_<a>_data``, ``_indices``, ``_indptr``; the same for ``Z``
    One matrix per action, dense or CSR, exactly as the model holds it.
``R``, ``initial``, ``terminal``
    As in :class:`~engine.model.POMDP`.

Reading gives back the same numbers bit for bit, and the same storage
(dense or sparse) for every matrix.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from engine.errors import ModelError, SourceSpan
from engine.files import write_atomic_bytes
from engine.formats._common import space_from_json
from engine.model import POMDP
from engine.spaces import Factor, Space

__all__ = ["read_npz", "write_npz"]

FORMAT = "kbsdm-model"
VERSION = 1


def _space_meta(space: Space, key: str, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    meta: dict[str, Any] = {
        "factors": [[f.name, list(f.values)] for f in space.factors],
        "specials": list(space.specials),
    }
    if not np.array_equal(space.table, Space.product(space.factors).table):
        arrays[f"{key}_table"] = np.ascontiguousarray(space.table, dtype=np.int64)
        meta["table"] = True
    return meta


def _matrices(kind: str, mats: tuple[Any, ...], arrays: dict[str, np.ndarray]) -> list[str]:
    storage = []
    for a, m in enumerate(mats):
        if sp.issparse(m):
            csr = sp.csr_array(m)
            arrays[f"{kind}_{a}_data"] = csr.data
            arrays[f"{kind}_{a}_indices"] = csr.indices.astype(np.int64)
            arrays[f"{kind}_{a}_indptr"] = csr.indptr.astype(np.int64)
            storage.append("csr")
        else:
            arrays[f"{kind}_{a}"] = np.asarray(m, dtype=np.float64)
            storage.append("dense")
    return storage


def write_npz(model: POMDP, path: str | Path) -> None:
    """Write ``model`` to ``path`` (``.npz``, compressed) so that it reads back exactly."""
    arrays: dict[str, np.ndarray] = {}
    provenance = [
        [kind, a, s, [[sp_.path, sp_.line, sp_.column, sp_.end_line, sp_.end_column] for sp_ in spans]]
        for (kind, a, s), spans in model.provenance.items()
    ]
    header = {
        "format": FORMAT,
        "version": VERSION,
        "name": model.name,
        "discount": model.discount,
        "atol": model.atol,
        "states": _space_meta(model.states, "states", arrays),
        "actions": _space_meta(model.actions, "actions", arrays),
        "observations": _space_meta(model.observations, "observations", arrays),
        "observable": list(model.observable),
        "T": _matrices("T", model.T, arrays),
        "Z": _matrices("Z", model.Z, arrays),
        "provenance": provenance,
    }
    arrays["header"] = np.frombuffer(json.dumps(header).encode("utf-8"), dtype=np.uint8)
    arrays["R"] = model.R
    arrays["initial"] = model.initial
    arrays["terminal"] = model.terminal
    # (a file object: numpy must not append ".npz"; atomic: a failed write
    # leaves the old file)
    write_atomic_bytes(path, lambda fh: np.savez_compressed(fh, **arrays))


#: Members of a kbsdm policy archive (planners.policy_files.write_npz): such a
#: file given where a model goes is named as what it is.
_POLICY_MEMBERS = frozenset({"alphas", "actions", "model_digest"})


def read_npz(path: str | Path) -> POMDP:
    """Read a model written by :func:`write_npz`.

    The archive is binary: its errors name the file, not a line of it
    (``error: model archive `m.npz`: ...``); errors located in a knowledge
    file (the model's provenance) keep their location.

    Raises
    ------
    ModelError
        When the file is not a kbsdm model archive (a kbsdm policy archive
        is named as one) or its arrays are inconsistent.
    """
    path = Path(path)
    try:
        return _read_npz(path)
    except ModelError as exc:
        if exc.span is not None or f"`{path}`" in exc.message:
            raise
        raise ModelError(f"model archive `{path}`: {exc.message}", details=exc.details,
                         notes=exc.notes, hint=exc.hint) from None


def _read_npz(path: Path) -> POMDP:
    where = None  # a binary file has no lines
    try:
        is_zip = zipfile.is_zipfile(path)
    except OSError as exc:
        raise ModelError(f"cannot read the model archive `{path}`: {exc.strerror or exc}") from None
    if not is_zip:
        # (np.load would try it as a pickle: "If you trust the file ... allow_pickle=")
        raise ModelError(f"cannot read the model archive `{path}`: it is not a zip file "
                         "(an .npz archive is one)",
                         hint="kbsdm writes model archives with `kbsdm compile KB -o FILE.npz`")
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ModelError(f"cannot read the model archive `{path}`: {exc}") from None
    if "header" not in data:
        if _POLICY_MEMBERS <= data.keys():
            raise ModelError(
                f"`{path}` is a kbsdm policy file, not a model (arguments swapped?)",
                hint="give a model file (.pomdp, .pomdpx or a model .npz) where MODEL goes "
                "(kbsdm simulate takes MODEL, then POLICY)",
            )
        raise ModelError(f"`{path}` is not a kbsdm model archive (no `header` member)")
    try:
        h = json.loads(data["header"].tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelError(f"the archive's header is not valid JSON: {exc}", span=where) from None
    if not isinstance(h, dict):
        raise ModelError(f"the archive's header is a JSON {_json_kind(h)}, not an object",
                         span=where)
    if h.get("format") != FORMAT or h.get("version") != VERSION:
        raise ModelError(
            f"not a kbsdm model archive of version {VERSION} "
            f"(format {h.get('format')!r}, version {h.get('version')!r})",
            span=where,
        )

    def member(key: str) -> np.ndarray:
        if key not in data:
            raise ModelError(f"the model archive lacks the member `{key}`", span=where)
        if data[key].dtype.kind not in "biuf":  # (complex R was cast with a warning)
            raise ModelError(f"the member `{key}` holds {data[key].dtype} values, not real "
                             "numbers", span=where)
        return data[key]

    def space(key: str) -> Space:
        meta = field(key)
        if not isinstance(meta, dict):
            raise ModelError(f"the header's `{key}` is a JSON {_json_kind(meta)}, not an object "
                             "(factors, specials)", span=where)
        if meta.get("table"):
            try:
                factors = [Factor(str(n), tuple(str(x) for x in v)) for n, v in meta["factors"]]
                return Space(tuple(factors), member(f"{key}_table"), tuple(meta["specials"]))
            except ModelError as exc:
                raise ModelError(f"{key}: {exc.message}", span=where) from None
            except (KeyError, TypeError, ValueError) as exc:
                raise ModelError(f"the header's `{key}` is malformed ({exc})", span=where) from None
        try:
            return space_from_json(meta, where)
        except ModelError as exc:  # ("kbsdm header: malformed space": this is the archive's)
            raise ModelError(f"the header's `{key}`: "
                             + exc.message.removeprefix("kbsdm header: "), span=where) from None

    def field(key: str) -> Any:
        if key not in h:
            raise ModelError(f"the archive's header lacks `{key}`", span=where)
        return h[key]

    def number(key: str, default: float | None = None) -> float:
        value = h.get(key, default) if default is not None else field(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ModelError(f"the header's `{key}` must be a number, found "
                             f"{json.dumps(value)[:40]}", span=where)
        return float(value)

    discount, atol = number("discount"), number("atol", 1e-9)
    states, actions, observations = space("states"), space("actions"), space("observations")
    observable = h.get("observable", [])
    if not isinstance(observable, list) or not all(isinstance(n, str) for n in observable):
        raise ModelError("the header's `observable` must be a list of factor names, found "
                         f"{json.dumps(observable)[:40]}", span=where)
    for kind in ("T", "Z"):
        storage = field(kind)
        if not isinstance(storage, list) or not all(x in ("csr", "dense") for x in storage):
            raise ModelError(f"the header's `{kind}` must list \"csr\" or \"dense\" for each "
                             f"action, found {json.dumps(storage)[:40]}", span=where)
        if len(storage) != len(actions):
            raise ModelError(f"the header's `{kind}` lists {len(storage)} matrices for "
                             f"{len(actions)} actions", span=where)

    def matrices(kind: str) -> list[Any]:
        out = []
        cols = len(states) if kind == "T" else len(observations)
        for a, storage in enumerate(h[kind]):
            if storage == "csr":
                m = sp.csr_array(
                    (member(f"{kind}_{a}_data"), member(f"{kind}_{a}_indices"), member(f"{kind}_{a}_indptr")),
                    shape=(len(states), cols),
                )
            else:
                m = member(f"{kind}_{a}")
            out.append(m)
        return out

    provenance = _provenance(h.get("provenance", []))
    try:
        return POMDP(
            states=states, actions=actions, observations=observations,
            T=tuple(matrices("T")), Z=tuple(matrices("Z")), R=member("R"),
            discount=discount, initial=member("initial"), terminal=member("terminal"),
            observable=tuple(observable), provenance=provenance,
            name=str(h.get("name", path.stem)), atol=atol,
        )
    except ModelError as exc:
        if exc.span is None:
            raise ModelError(exc.message, span=where, details=exc.details, notes=exc.notes,
                             hint=exc.hint) from None
        raise


def _json_kind(value: Any) -> str:
    """What a JSON value is, for a message: ``list``, ``string``, ..."""
    if isinstance(value, bool):
        return "boolean"
    return {dict: "object", list: "list", str: "string", int: "number", float: "number",
            type(None): "null"}.get(type(value), type(value).__name__)


def _provenance(listed: Any) -> dict[tuple[str, int, int], tuple[SourceSpan, ...]]:
    """The header's ``provenance``: ``[[kind, a, s, [[path, line, column, end_line,
    end_column], ...]], ...]``, as :func:`write_npz` writes it."""
    def bad(what: Any) -> ModelError:
        return ModelError("the header's `provenance` is malformed: each item must be [kind, "
                          "action, state, [[path, line, column, end line, end column], ...]], "
                          f"found {json.dumps(what)[:60]}")

    def whole(x: Any, optional: bool = False) -> bool:
        return (x is None and optional) or (isinstance(x, int) and not isinstance(x, bool))

    if not isinstance(listed, list):
        raise bad(listed)
    out: dict[tuple[str, int, int], tuple[SourceSpan, ...]] = {}
    for item in listed:
        if not (isinstance(item, list) and len(item) == 4 and isinstance(item[0], str)
                and whole(item[1]) and whole(item[2]) and isinstance(item[3], list)):
            raise bad(item)
        spans = []
        for span in item[3]:
            if not (isinstance(span, list) and len(span) == 5 and isinstance(span[0], str)
                    and whole(span[1]) and whole(span[2])
                    and whole(span[3], optional=True) and whole(span[4], optional=True)):
                raise bad(item)
            spans.append(SourceSpan(*span))
        out[(item[0], item[1], item[2])] = tuple(spans)
    return out
