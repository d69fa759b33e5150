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
    if h.get("format") != FORMAT or h.get("version") != VERSION:
        raise ModelError(
            f"not a kbsdm model archive of version {VERSION} "
            f"(format {h.get('format')!r}, version {h.get('version')!r})",
            span=where,
        )

    def member(key: str) -> np.ndarray:
        if key not in data:
            raise ModelError(f"the model archive lacks the member `{key}`", span=where)
        return data[key]

    def space(key: str) -> Space:
        meta = h[key]
        if meta.get("table"):
            factors = [Factor(str(n), tuple(v)) for n, v in meta["factors"]]
            try:
                return Space(tuple(factors), member(f"{key}_table"), tuple(meta["specials"]))
            except ModelError as exc:
                raise ModelError(f"{key}: {exc.message}", span=where) from None
        return space_from_json(meta, where)

    states, actions, observations = space("states"), space("actions"), space("observations")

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

    provenance = {
        (str(kind), int(a), int(s)): tuple(SourceSpan(*span) for span in spans)
        for kind, a, s, spans in h.get("provenance", [])
    }
    try:
        return POMDP(
            states=states, actions=actions, observations=observations,
            T=tuple(matrices("T")), Z=tuple(matrices("Z")), R=member("R"),
            discount=float(h["discount"]), initial=member("initial"), terminal=member("terminal"),
            observable=tuple(h.get("observable", ())), provenance=provenance,
            name=str(h.get("name", path.stem)), atol=float(h.get("atol", 1e-9)),
        )
    except ModelError as exc:
        if exc.span is None:
            raise ModelError(exc.message, span=where, details=exc.details, notes=exc.notes,
                             hint=exc.hint) from None
        raise
