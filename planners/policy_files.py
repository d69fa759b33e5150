"""Alpha-vector policies on disk: kbsdm's ``.npz`` and SARSOP's ``.policy`` XML.

Two formats, both read and written here:

``.npz`` (kbsdm's own)
    A NumPy archive holding only plain arrays (it is read with
    ``allow_pickle=False``): ``alphas`` (K, S), ``actions`` (K,),
    ``action_labels`` (A,), ``model_digest`` (the SHA-256 of
    :meth:`engine.model.POMDP.digest`), ``n_states`` and ``format_version``,
    and ``solver`` (the solver that made the vectors, when known; files
    written before kbsdm recorded it lack it).  Loading refuses a model whose
    digest differs.

``.policy`` (SARSOP / APPL 0.96)
    The XML file ``pomdpsol`` writes::

        <?xml version="1.0" encoding="ISO-8859-1"?>
        <Policy version="0.1" type="value" model="NAME" ...>
        <AlphaVector vectorLength="|Y|" numObsValue="|X|" numVectors="K">
        <Vector action="a" obsValue="x">v_0 v_1 ... </Vector>
        ...
        </AlphaVector> </Policy>

    ``vectorLength`` is the number of *hidden* state values and ``obsValue``
    the index of the *observed* state value of a MOMDP; a plain POMDP has one
    observed value (``numObsValue="1"``, every ``obsValue="0"``) and
    ``vectorLength = |S|``.  SARSOP also reads ``<SparseVector>`` elements of
    ``<Entry>index value</Entry>``; both are accepted here.  The file holds no
    fingerprint of the model, so kbsdm adds an extra ``kbsdmDigest`` attribute
    to ``<Policy>`` when it writes one (SARSOP's reader skips attributes it
    does not know); a file that has it is refused against a different model,
    one without it is checked only for its sizes and action indices, and is
    recorded as ``sarsop (foreign .policy)`` (:data:`FOREIGN_SARSOP`): SARSOP's
    vectors, not certified for the model given (a warning where its ``model``
    attribute names another model file).  kbsdm also writes ``kbsdmSolver``,
    the solver that made the vectors.  The
    text is written in the ISO-8859-1 its header declares, a character outside
    it (a model named ``tigré`` is fine, ``虎`` is not) as an XML character
    reference (``&#34382;``), which SARSOP's TinyXML reads too.

For a MOMDP (``model.observable`` non-empty) the state index of kbsdm's
model maps to (x, y) as follows: x is :meth:`engine.model.POMDP.observable_index`,
y is the rank of the state among the states with the same x, in index order.
This matches SARSOP's layout when the model's states are the full product of
the factors in the pomdpx order, as the pomdpx reader builds them.  On
reading, entries of a plane for other observed values get the worst-case
value ``min R / (1 - discount)``, which keeps the set a lower bound.

So a MOMDP's ``.policy`` round trip is exact only at beliefs on one observed
value ``x`` (every belief after the first observation, and an initial belief
with a known ``x``): each of kbsdm's vectors spans every ``x``, a SARSOP plane
only one, and at a belief spread over several ``x`` (TagAvoid.pomdpx's
initial belief, 29 robot cells) a vector read back is worth its own plane's
share plus the worst case elsewhere, a valid but much weaker lower bound
(TagAvoid, 2 work-seconds: -6.54 from the ``.npz``, -193.3 read back from
the ``.policy``).  Keep ``.npz`` for kbsdm's own use; ``.policy`` is for
SARSOP's tools, which see ``x0`` before acting (``--initial-observed``).

References
----------
H. Kurniawati, D. Hsu, W. S. Lee.  SARSOP: Efficient point-based POMDP
planning by approximating optimally reachable belief spaces.  RSS 2008.
(File layout: ``src/Bounds/AlphaPlanePoolSet.cpp`` and
``src/Bounds/AlphaVectorPolicy.cpp`` of AdaCompNUS/sarsop.)
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import IO

import numpy as np

from engine.errors import SolverError, SourceSpan
from engine.files import write_atomic_bytes
from engine.formats._common import is_number
from engine.model import POMDP, FloatArray, IntArray
from planners.policy import AlphaVectorPolicy

__all__ = [
    "FOREIGN_SARSOP",
    "PolicyFileError",
    "cache_name",
    "load_policy",
    "read_npz",
    "read_sarsop_policy",
    "save_policy",
    "write_npz",
    "write_sarsop_policy",
]

def cache_name(digest: str, *, solver: str, clock: str, timeout: float | None,
               gap: float | None = None, seed: int | None = None, prefix: str = "") -> str:
    """The file name a policy cache keeps the policy of a model under.

    ``digest``: the model's :meth:`~engine.model.POMDP.problem_digest` (its
    dynamics, initial belief and observable factors).  The solve's settings
    are part of the name (a short digest of them), so that a cache folder
    never hands back a policy solved with another budget, gap, seed or
    solver (``--timeout 1`` then ``--timeout 8`` on one folder reused the
    1 s policy), and so is the solvers' code
    (:func:`engine.versions.source_digest` of :mod:`planners.solvers`: a
    policy solved by other code is solved again, once).  The seed counts only for the solvers that draw from it
    (:data:`planners.solvers.SEEDED`): SARSOP, QMDP and FIB give the same
    policy for every seed, so experiments run with another ``--seed`` reuse
    it (a seed-1 search run re-solved seed 0's byte-identical 30 s policy).
    """
    import hashlib
    import json

    from planners.solvers import SEEDED

    solver = solver.lower()  # (solve() accepts any case)
    if solver not in SEEDED:
        seed = None

    from engine.versions import source_digest

    settings = json.dumps({"solver": solver, "clock": clock, "timeout": timeout, "gap": gap,
                           "seed": seed, "code": source_digest("planners.solvers")},
                          sort_keys=True)
    tag = hashlib.sha256(settings.encode("utf-8")).hexdigest()[:10]
    return f"{prefix}{solver}-{clock}-{tag}-{digest[:16]}.npz"


#: Version of the ``.npz`` layout written by :func:`write_npz`.
NPZ_FORMAT_VERSION = 1

_NPZ_KEYS = ("alphas", "actions", "action_labels", "model_digest", "n_states", "format_version")


class PolicyFileError(SolverError):
    """A policy file cannot be read, or belongs to a different model."""


#: The solver recorded for a ``.policy`` file without kbsdm's fingerprint
#: (``kbsdmDigest``), such as ``pomdpsol``'s: SARSOP's vectors, but of a model
#: kbsdm cannot check is the one given, so not certified for it
#: (:attr:`planners.policy.AlphaVectorPolicy.certified` is False).  Before, such
#: a file was recorded as ``sarsop`` and ``kbsdm simulate`` called Tiger's
#: policy value 19.37 a certified lower bound on a Tiger with penalty -1000,
#: where it returned -202 (QA 17 finding 1).
FOREIGN_SARSOP = "sarsop (foreign .policy)"


# -- dispatch -----------------------------------------------------------------


def save_policy(path: str | os.PathLike[str], policy: AlphaVectorPolicy, model: POMDP,
                *, flat: bool = False) -> Path:
    """Write ``policy`` to ``path``; the extension picks the format.

    Parameters
    ----------
    path
        ``*.npz`` for kbsdm's format, ``*.policy`` for SARSOP's XML.
    policy
        The policy; it must have been computed for ``model``.
    model
        The model the policy solves (its digest goes into the file).
    flat
        ``.policy`` only: whole vectors even for a MOMDP that kbsdm's
        ``.pomdpx`` writer writes factored, for use with a ``.pomdp`` file of
        the model, which SARSOP's tools read without observable factors.

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    PolicyFileError
        For an unknown extension, or a policy of a different model.
    """
    p = Path(path)
    policy.check_model(model)
    suffix = p.suffix.lower()
    if suffix == ".npz":
        write_npz(p, policy, model)
    elif suffix == ".policy":
        write_sarsop_policy(p, policy, model, flat=flat)
    else:
        raise PolicyFileError(
            f"unknown policy file extension `{p.suffix or '(none)'}` of `{p}`",
            hint="use .npz (kbsdm) or .policy (SARSOP XML)",
        )
    return p


def load_policy(path: str | os.PathLike[str], model: POMDP, *,
                model_path: str | os.PathLike[str] | None = None) -> AlphaVectorPolicy:
    """Read a policy for ``model`` from ``path`` (``.npz`` or ``.policy``).

    ``model_path``: where ``model`` was read from, for the messages and the
    check of a foreign ``.policy`` file's ``model`` attribute
    (:func:`read_sarsop_policy`).

    Raises
    ------
    PolicyFileError
        If the file is missing, malformed, or was made for a different model.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".npz":
        return read_npz(p, model)
    if suffix == ".policy":
        return read_sarsop_policy(p, model, model_path=model_path)
    raise PolicyFileError(
        f"unknown policy file extension `{p.suffix or '(none)'}` of `{p}`",
        hint="use .npz (kbsdm) or .policy (SARSOP XML)",
    )


def _different_model(path: Path, file_digest: str, model: POMDP) -> PolicyFileError:
    return PolicyFileError(
        f"policy `{path}` was computed for a different model",
        details=(
            f"policy model digest {file_digest[:16]}, "
            f"model `{model.name}` digest {model.digest()[:16]}",
        ),
        hint="solve this model again (kbsdm solve MODEL -o POLICY), "
        "or load the model the policy was made for",
    )


# -- .npz ---------------------------------------------------------------------


def write_npz(path: str | os.PathLike[str], policy: AlphaVectorPolicy, model: POMDP) -> None:
    """Write ``policy`` as a pickle-free ``.npz`` with ``model``'s digest."""
    policy.check_model(model)
    labels = np.array(policy.action_labels, dtype=np.str_)
    arrays = {
        "alphas": np.asarray(policy.alphas, dtype=np.float64),
        "actions": np.asarray(policy.actions, dtype=np.int64),
        "action_labels": labels,
        "model_digest": np.array(policy.model_digest, dtype=np.str_),
        "n_states": np.array(policy.n_states, dtype=np.int64),
        "format_version": np.array(NPZ_FORMAT_VERSION, dtype=np.int64),
    }
    if policy.solver:
        arrays["solver"] = np.array(policy.solver, dtype=np.str_)
    write_atomic_bytes(path, lambda fh: np.savez_compressed(fh, **arrays))


def read_npz(path: str | os.PathLike[str], model: POMDP) -> AlphaVectorPolicy:
    """Read a ``.npz`` policy and check that it was made for ``model``.

    Raises
    ------
    PolicyFileError
        Missing file, not a kbsdm policy archive, or a different model
        (``policy `PATH` was computed for a different model``).
    """
    p = Path(path)
    if p.is_file() and _head(p) not in (b"", b"PK\x03\x04", b"PK\x05\x06"):
        # (np.load would read it as a .npy or a pickle and talk of allow_pickle;
        # an empty or cut-short archive is reported as unreadable below)
        raise PolicyFileError(
            f"`{p}` is not a kbsdm .npz policy (not a zip archive)",
            hint="give a policy written by `kbsdm solve -o NAME.npz`, or a SARSOP .policy file",
        )
    try:
        with np.load(p, allow_pickle=False) as data:
            missing = [k for k in _NPZ_KEYS if k not in data.files]
            if missing:
                raise PolicyFileError(
                    f"`{p}` is not a kbsdm policy file (missing {', '.join(missing)})"
                )
            version = int(data["format_version"])
            if version > NPZ_FORMAT_VERSION:
                raise PolicyFileError(
                    f"policy `{p}` has format version {version}; this kbsdm reads "
                    f"up to {NPZ_FORMAT_VERSION}",
                    hint="upgrade kbsdm",
                )
            alphas = np.array(data["alphas"], dtype=np.float64)
            raw_actions = np.asarray(data["actions"])
            labels = tuple(str(x) for x in data["action_labels"])
            digest = str(data["model_digest"])
            solver = str(data["solver"]) if "solver" in data.files else ""
    except FileNotFoundError:
        raise PolicyFileError(f"policy file `{p}` does not exist") from None
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:  # cut short, object arrays
        if "pickle" in str(exc):
            raise PolicyFileError(
                f"`{p}` is not a kbsdm .npz policy: it holds pickled (object) arrays, which "
                "kbsdm never writes and does not load (unpickling can run code)",
                hint="solve the model again to write a plain-array policy",
            ) from None
        raise PolicyFileError(f"cannot read policy file `{p}`: {exc}") from None
    if digest != model.digest():
        raise _different_model(p, digest, model)
    if alphas.ndim != 2:
        raise PolicyFileError(
            f"policy `{p}`: `alphas` must be 2-D (vectors x states), actual shape "
            f"{alphas.shape}"
        )
    if alphas.shape[1] != model.n_states:
        raise PolicyFileError(
            f"policy `{p}` has vectors of length {alphas.shape[1]}, "
            f"the model has {model.n_states} states"
        )
    actions = _integer_actions(raw_actions, p)
    try:
        return AlphaVectorPolicy(alphas, actions, labels, digest, solver)
    except SolverError as exc:  # (its checks do not know the file)
        raise PolicyFileError(f"policy `{p}`: {exc.message}") from None


def _head(p: Path) -> bytes:
    """The first four bytes of ``p`` (a zip archive starts with ``PK``)."""
    try:
        with p.open("rb") as fh:
            return fh.read(4)
    except OSError:
        return b""  # (reported when np.load tries)


def _integer_actions(raw: np.ndarray, p: Path) -> IntArray:
    """The ``actions`` array as int64; whole numbers only (a float is not cut short)."""
    if raw.dtype.kind in "iu":
        return raw.astype(np.int64)
    if raw.dtype.kind == "f":
        bad = ~np.isfinite(raw) | (raw != np.round(raw))
        if not bad.any():
            return raw.astype(np.int64)
        first = raw.ravel()[int(np.flatnonzero(bad.ravel())[0])]
        raise PolicyFileError(
            f"policy `{p}` has a non-integer action ({first}); `actions` holds action indices"
        )
    raise PolicyFileError(
        f"policy `{p}`: `actions` must hold action indices (whole numbers), actual dtype "
        f"{raw.dtype}"
    )


# -- SARSOP .policy -------------------------------------------------------------


def _momdp_layout(model: POMDP) -> tuple[IntArray, IntArray, int, int]:
    """Per state its observed value x and hidden rank y; and |X|, |Y|."""
    xi = model.observable_index()
    S = model.n_states
    if xi is None:
        return np.zeros(S, dtype=np.int64), np.arange(S, dtype=np.int64), 1, S
    n_x = int(xi.max()) + 1
    y = np.empty(S, dtype=np.int64)
    counts = np.zeros(n_x, dtype=np.int64)
    for s in range(S):
        y[s] = counts[xi[s]]
        counts[xi[s]] += 1
    return xi.astype(np.int64), y, n_x, int(counts.max())


def write_sarsop_policy(
    path: str | os.PathLike[str], policy: AlphaVectorPolicy, model: POMDP, *,
    flat: bool = False,
) -> None:
    """Write ``policy`` in SARSOP's ``.policy`` XML (readable by ``pomdpsim``).

    A plain POMDP gives one plane per alpha vector (``obsValue="0"``).  A
    MOMDP whose ``.pomdpx`` kbsdm writes in the factored form (the form in
    which ``pomdpsol`` sees its observable factors) gives, for each alpha
    vector and each observed value x, the plane restricted to the states
    with that x.  Any other MOMDP (one with special elements, such as the
    KBs' ``term`` state, is written in the joint form, and a ``.pomdp`` file
    has no observable factors) gives whole vectors, as for a plain POMDP:
    SARSOP's tools read the per-x layout of such a model as the wrong size
    (``pomdpsim``: "Vector length does not match problem unobserved state
    size", QA 5).  ``flat``: whole vectors for any model (the layout SARSOP's
    tools expect with a ``.pomdp`` file of a MOMDP; QA 23).
    :func:`read_sarsop_policy` reads both layouts.

    The per-x layout cannot hold a vector's value across observed values:
    where the initial belief spreads over several of them, the policy read
    back is valued at the start from its planes alone, a weaker bound than
    an unobserved-start solve's (``kbsdm solve`` says so; ``.npz`` keeps the
    whole vectors); for an ``initial_observed`` solve the planes are exact.
    """
    from engine.formats.pomdpx import writes_factored

    policy.check_model(model)
    if flat or (model.is_momdp and not writes_factored(model)):
        S = model.n_states
        xs, ys, n_x, n_y = np.zeros(S, dtype=np.int64), np.arange(S, dtype=np.int64), 1, S
    else:
        xs, ys, n_x, n_y = _momdp_layout(model)
    root = ET.Element(
        "Policy",
        {
            "version": "0.1",
            "type": "value",
            "model": model.name,
            "kbsdmDigest": policy.model_digest,
            **({"kbsdmSolver": policy.solver} if policy.solver else {}),
            "xmlns:xsi": "http://www.w3.org/2001/XMLSchema-instance",
            "xsi:noNamespaceSchemaLocation": "policyx.xsd",
        },
    )
    planes: list[tuple[int, int, FloatArray]] = []
    for k in range(len(policy)):
        alpha = policy.alphas[k]
        for x in range(n_x):
            mask = xs == x
            vec = np.zeros(n_y)
            vec[ys[mask]] = alpha[mask]
            planes.append((int(policy.actions[k]), x, vec))
    av = ET.SubElement(
        root,
        "AlphaVector",
        {"vectorLength": str(n_y), "numObsValue": str(n_x), "numVectors": str(len(planes))},
    )
    av.text = "\n"
    # SARSOP lists the planes grouped by observed value.
    for a, x, vec in sorted(planes, key=lambda t: t[1]):
        el = ET.SubElement(av, "Vector", {"action": str(a), "obsValue": str(x)})
        el.text = " ".join(repr(float(v)) for v in vec) + " "
        el.tail = "\n"
    tree = ET.ElementTree(root)
    def fill(fh: IO[bytes]) -> None:
        # the encoding the header declares (ElementTree writes a character outside
        # it as a character reference); before, UTF-8 under this header made a model
        # named `tigré` read back as `tigrÃ©`
        fh.write(b'<?xml version="1.0" encoding="ISO-8859-1"?>\n')
        tree.write(fh, encoding="iso-8859-1", xml_declaration=False)
        fh.write(b"\n")

    write_atomic_bytes(path, fill)


def read_sarsop_policy(path: str | os.PathLike[str], model: POMDP, *,
                       model_path: str | os.PathLike[str] | None = None) -> AlphaVectorPolicy:
    """Read a SARSOP ``.policy`` file as a policy for ``model``.

    A MOMDP's policy is read in either layout SARSOP writes: one plane per
    observed value over the hidden values (a factored ``.pomdpx``), or whole
    vectors over every state (``numObsValue="1"``, a MOMDP solved as a plain
    POMDP: a ``.pomdp`` file or the joint form of a ``.pomdpx``).

    A file without kbsdm's fingerprint (``kbsdmDigest``), such as
    ``pomdpsol``'s, is recorded as :data:`FOREIGN_SARSOP`: its vectors fit the
    model's sizes, but nothing says they were computed for this model, so its
    value is not certified for it.  Where its ``model`` attribute (the model
    file ``pomdpsol`` was given) names a file that exists, relative to the
    policy's folder or the current one, that file is read and an
    :class:`~engine.errors.EngineWarning` is given when it is not this model
    (another digest), or when it is a ``values: cost`` file (``pomdpsol``
    maximises its numbers as rewards).  ``model_path``: where ``model`` was
    read from (for the warning; the same file is not read again).

    A problem inside the file is reported at the line of its element
    (``path:line:col``) with the vector's number.

    Raises
    ------
    PolicyFileError
        Missing or malformed file, sizes that do not fit ``model``, an action
        index the model lacks, or a ``kbsdmDigest`` of a different model.
    """
    p = Path(path)
    try:
        root = ET.parse(p).getroot()
    except FileNotFoundError:
        raise PolicyFileError(f"policy file `{p}` does not exist") from None
    except OSError as exc:
        raise PolicyFileError(f"cannot read policy file `{p}`: {exc.strerror or exc}") from None
    except ET.ParseError as exc:
        line, col = exc.position
        reason = str(exc).split(":", 1)[0]  # (expat's text without its own "line L, column C")
        raise PolicyFileError(f"malformed policy XML: {reason}",
                              span=SourceSpan(str(p), line, col + 1)) from None

    def bad(message: str, where: tuple[int, ...], hint: str | None = None) -> PolicyFileError:
        # (where: the element's child indices from the root, ElementTree's order)
        return PolicyFileError(message, span=_element_span(p, where), hint=hint)

    if _local(root.tag) != "Policy":
        raise PolicyFileError(f"`{p}` is not a SARSOP policy (root element `{root.tag}`)")
    if root.get("type", "value") != "value":
        raise bad(f"policy `{p}` has type `{root.get('type')}`; only `value` policies are "
                  "supported", ())
    digest = root.get("kbsdmDigest")
    if digest is not None and digest != model.digest():
        raise _different_model(p, digest, model)
    i_av = next((i for i, c in enumerate(root) if _local(c.tag) == "AlphaVector"), None)
    if i_av is None:
        raise PolicyFileError(f"policy `{p}` has no <AlphaVector> element")
    av = root[i_av]
    xs, ys, n_x, n_y = _momdp_layout(model)
    length = _int_attr(av, "vectorLength", p, (i_av,))
    plain_layout = False
    if model.is_momdp and length == model.n_states and av.get("numObsValue", "1").strip() == "1":
        # a MOMDP that was solved as a plain POMDP: the joint form of a .pomdpx
        # (what engine.formats writes for a model with special states such as
        # `term`, see engine.formats.pomdpx), or a .pomdp file of the same model
        S = model.n_states
        xs, ys, n_x, n_y = np.zeros(S, dtype=np.int64), np.arange(S, dtype=np.int64), 1, S
        plain_layout = True
    if length != n_y:
        what = "hidden state values" if model.is_momdp else "states"
        raise bad(f"policy `{p}` has vectors of length {length}, the model has {n_y} {what}",
                  (i_av,), hint="was the policy computed for this model?")
    n_vectors = sum(1 for el in av if _local(el.tag) in ("Vector", "SparseVector"))
    floor = float(np.min(model.R)) / (1.0 - model.discount) if model.discount < 1 else -1e12
    alphas: list[FloatArray] = []
    actions: list[int] = []
    blocks: list[int] = []  # each plane's observed value
    for i_el, el in enumerate(av):
        tag = _local(el.tag)
        if tag not in ("Vector", "SparseVector"):
            continue
        where = (i_av, i_el)
        which = f"vector {len(alphas) + 1} of {n_vectors}"
        a = _int_attr(el, "action", p, where, which)
        x = _int_attr(el, "obsValue", p, where, which)
        if not 0 <= a < model.n_actions:
            raise bad(f"policy `{p}`: {which} names action {a}; the model has "
                      f"{model.n_actions} actions (0 to {model.n_actions - 1})", where,
                      hint="was the policy computed for this model?")
        if not 0 <= x < n_x:
            raise bad(f"policy `{p}`: {which} has obsValue {x}, "
                      + _observed_values(model, n_x, plain_layout), where,
                      hint="was the policy computed for this model?")
        vec = np.zeros(n_y)
        if tag == "Vector":
            tokens = (el.text or "").split()
            try:
                vals = np.array(tokens, dtype=np.float64)
            except ValueError:
                first = next(((j, t) for j, t in enumerate(tokens) if not is_number(t)), None)
                said = f": entry {first[0] + 1} is `{first[1]}`" if first else ""
                raise bad(f"policy `{p}`: {which} has a non-numeric vector entry{said}",
                          where) from None
            if not np.all(np.isfinite(vals)):
                j = int(np.flatnonzero(~np.isfinite(vals))[0])
                raise bad(f"policy `{p}`: {which} has a non-finite vector entry (nan or inf): "
                          f"entry {j + 1} is `{tokens[j]}`", where)
            if vals.shape != (n_y,):
                entries = "1 entry" if vals.size == 1 else f"{vals.size} entries"
                raise bad(f"policy `{p}`: {which} has {entries}, expected {n_y} "
                          "(vectorLength)", where)
            vec = vals
        else:
            for i_entry, entry in enumerate(el):
                at = (*where, i_entry)
                parts = (entry.text or "").split()
                if len(parts) != 2:
                    raise bad(f"policy `{p}`: {which} has a malformed <Entry> (<Entry> "
                              f"{i_entry + 1}: `{(entry.text or '').strip()}`; expected "
                              "`index value`)", at)
                try:
                    i, v = int(parts[0]), float(parts[1])
                except ValueError:
                    raise bad(f"policy `{p}`: {which} has a non-numeric <Entry> (<Entry> "
                              f"{i_entry + 1}: `{' '.join(parts)}`)", at) from None
                if not math.isfinite(v):
                    raise bad(f"policy `{p}`: {which} has a non-finite vector entry (nan or "
                              f"inf): <Entry> {i_entry + 1} is `{' '.join(parts)}`", at)
                if not 0 <= i < n_y:
                    raise bad(f"policy `{p}`: {which} has an entry index {i} out of range (0 to "
                              f"{n_y - 1}; <Entry> {i_entry + 1})", at)
                vec[i] = v
        full = np.full(model.n_states, floor)
        mask = xs == x
        full[mask] = vec[ys[mask]]
        alphas.append(full)
        actions.append(a)
        blocks.append(x)
    if not alphas:
        raise bad(f"policy `{p}` holds no alpha vectors", (i_av,))
    declared = av.get("numVectors")
    if declared is not None and declared.strip().isdigit() and int(declared) != len(alphas):
        raise bad(f"policy `{p}` declares {declared} vectors but holds {len(alphas)}", (i_av,))
    # (kbsdm records the solver; a file without kbsdm's fingerprint is someone
    # else's, pomdpsol's as a rule, and not known to be of this model)
    if digest is None:
        solver = FOREIGN_SARSOP
        _check_named_model(p, root.get("model"), model, model_path)
    else:
        solver = root.get("kbsdmSolver") or ""
    stacked = np.stack(alphas)
    keep = _useful_planes(stacked, np.array(blocks, dtype=np.int64), xs, n_x)
    return AlphaVectorPolicy(
        stacked[keep], np.array(actions, dtype=np.int64)[keep], model.actions.labels,
        model.digest(), solver,
    )


def _observed_values(model: POMDP, n_x: int, plain_layout: bool) -> str:
    """What obsValue may be, for the message of one out of range."""
    if plain_layout:
        return (f"but its vectors span all {model.n_states} states (numObsValue 1), so "
                "obsValue must be 0")
    if not model.is_momdp:
        return ("but the model has no observable factors: it has one observed value, "
                "obsValue 0")
    return (f"an observed value the model lacks: its observable factors have {n_x} "
            f"value(s) together (obsValue 0 to {n_x - 1})")


class _Found(Exception):
    pass


def _element_span(path: Path, where: tuple[int, ...]) -> SourceSpan | None:
    """Where the element reached by the child indices ``where`` from the root starts
    (ElementTree keeps no positions: the file is read again with expat, which
    counts lines; only for an error).  None if it cannot be found."""
    import xml.parsers.expat as expat

    parser = expat.ParserCreate()
    path_now: list[int] = []  # child indices of the open elements, the root's first
    children: list[int] = []  # per open element, its element children so far
    found: list[tuple[int, int]] = []

    def start(name: str, attrs: object) -> None:
        if children:
            path_now.append(children[-1])
            children[-1] += 1
        else:
            path_now.append(0)
        children.append(0)
        if tuple(path_now[1:]) == where:
            found.append((parser.CurrentLineNumber, parser.CurrentColumnNumber))
            raise _Found

    def end(name: str) -> None:
        path_now.pop()
        children.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        with path.open("rb") as fh:
            parser.ParseFile(fh)
    except _Found:
        pass
    except (OSError, expat.ExpatError):
        return None
    if not found:
        return None
    line, col = found[0]
    return SourceSpan(str(path), line, col + 1)


def _check_named_model(p: Path, named: str | None, model: POMDP,
                       model_path: str | os.PathLike[str] | None) -> None:
    """Warn when a foreign policy's ``model`` attribute names a model file that is not
    ``model``, or a ``values: cost`` file (see :func:`read_sarsop_policy`)."""
    import warnings

    from engine.errors import EngineError, EngineWarning

    if not named or not named.strip():
        return
    name = Path(named.strip())
    places = [name] if name.is_absolute() else [p.parent / name, name]
    found: list[Path] = []
    try:  # (an optional check: a name the file system refuses, too long, unreadable, is no model)
        for place in places:
            if place.is_file() and all(not place.samefile(f) for f in found):
                found.append(place)
        read_from = model_path is not None and any(
            Path(model_path).exists() and place.samefile(model_path) for place in found)
    except OSError:
        return
    if not found:
        return
    given = f"`{model_path}`" if model_path is not None else f"`{model.name}`"
    for place in found:
        if _says_cost(place):
            warnings.warn(
                f"policy `{p}` has no kbsdm fingerprint and names model `{named}` "
                f"(`{place}`), a `values: cost` file: pomdpsol (APPL 0.96) ignores "
                "`values: cost` and maximises the costs as rewards, while kbsdm negates "
                "them, so if pomdpsol wrote this policy it solved another problem than "
                f"the model given ({given})", EngineWarning, stacklevel=4)
            return
    if read_from:
        return  # (the file the model was read from)
    digests: list[str] = []
    for place in found:
        from engine.formats import load_model

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                other = load_model(place)
        except (EngineError, OSError, ValueError):
            continue  # (not a model kbsdm reads: nothing to compare)
        if other.digest() == model.digest() or _same_numbers(other, model):
            return  # (the same model, perhaps under other labels: Hallway.pomdpx / .pomdp)
        digests.append(f"`{place}` has model digest {other.digest()[:16]}")
    if digests:
        warnings.warn(
            f"policy `{p}` has no kbsdm fingerprint and names model `{named}`, which is not "
            f"the model given ({given}): {', '.join(digests)}, the model given "
            f"{model.digest()[:16]}; its vectors are likely of that model, not this one",
            EngineWarning, stacklevel=4)


def _same_numbers(a: POMDP, b: POMDP) -> bool:
    """Whether two models have the same T, Z, R, initial belief and discount,
    whatever their labels (a .pomdpx and a .pomdp of one problem)."""
    if (a.n_states, a.n_actions, a.n_observations) != (b.n_states, b.n_actions,
                                                        b.n_observations):
        return False
    if a.discount != b.discount or not (np.array_equal(a.R, b.R)
                                        and np.array_equal(a.initial, b.initial)):
        return False
    import scipy.sparse as sp

    return all((sp.csr_array(x) != sp.csr_array(y)).nnz == 0
               for ma, mb in ((a.T, b.T), (a.Z, b.Z)) for x, y in zip(ma, mb, strict=True))


def _says_cost(path: Path) -> bool:
    """Whether ``path`` is a Cassandra ``.pomdp`` file that declares ``values: cost``."""
    import re

    if path.suffix.lower() != ".pomdp":
        return False
    try:
        with path.open("rb") as fh:
            head = fh.read(1 << 16).decode("latin-1")
    except OSError:
        return False
    return re.search(r"^[ \t]*values[ \t]*:[ \t]*cost\b", head, re.MULTILINE) is not None


def _useful_planes(alphas: FloatArray, blocks: IntArray, xs: IntArray, n_x: int) -> IntArray:
    """The vectors of a read ``.policy`` worth keeping, in file order.

    A MOMDP's file gives one plane per (vector, observed value); read back,
    each is a whole vector with the floor filler outside its observed value,
    and many coincide (TagAvoid: 13,717 planes, 1,257 distinct, from 473
    vectors).  Dropped: a vector equal to an earlier one, and (for planes of
    one observed value, which agree on the filler) one that an earlier plane
    of that value is at least as large as at every state.  This changes no
    value and no action at any belief: ``argmax`` takes the first of the
    maximal vectors, and a dropped vector always has an earlier kept one at
    least as large everywhere (by induction), so it is never that first one.
    """
    seen: set[bytes] = set()
    keep: list[int] = []
    for k in range(len(alphas)):
        key = alphas[k].tobytes()
        if key not in seen:
            seen.add(key)
            keep.append(k)
    if n_x <= 1:  # (a plain policy: pomdpsol's vectors are pruned already)
        return np.array(keep, dtype=np.int64)
    kept = np.array(keep, dtype=np.int64)
    out: list[int] = []
    for x in range(n_x):
        cols = np.flatnonzero(xs == x)
        mine = kept[blocks[kept] == x]
        rows = alphas[np.ix_(mine, cols)]
        chosen: list[int] = []
        for i in range(len(mine)):
            if chosen and bool(np.all(rows[chosen] >= rows[i], axis=1).any()):
                continue
            chosen.append(i)
        out.extend(int(mine[i]) for i in chosen)
    return np.array(sorted(out), dtype=np.int64)


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _int_attr(el: ET.Element, name: str, path: Path, where: tuple[int, ...],
              which: str | None = None) -> int:
    of = f"{which} (<{_local(el.tag)}>)" if which else f"<{_local(el.tag)}>"
    value = el.get(name)
    if value is None:
        raise PolicyFileError(f"policy `{path}`: {of} has no `{name}` attribute",
                              span=_element_span(path, where))
    try:
        return int(value)
    except ValueError:
        raise PolicyFileError(
            f"policy `{path}`: attribute `{name}` of {of} is not an integer: `{value}`",
            span=_element_span(path, where),
        ) from None
