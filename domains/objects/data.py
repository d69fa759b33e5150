"""Load and validate the multi-modal predicate identification (MPI) data sets.

Both data sets lie in the shared data folder (``../shared/data/mpi/``, see its
README section 1 for provenance and formats) and are read where they lie
(from the shared data folder, its ``mpi`` folder or the data set's own:
:func:`dataset_folder`);
nothing derived from them is shipped with the project.

**Sinapov14** (``sinapov14_icra2014/``): 36 bottles named
``<weight>_<colour>_<contents>`` (``objects.txt``), 10 trials each;
``sensorimotor_features/<behaviour>-<modality>.txt`` rows ``object, f1..fn``
(trial = occurrence number of the object in the file);
``confusion_matrices_train{5,12}.csv`` with header
``pred, behavior, true_positive, false_positive, false_negative, true_negative``;
``derived_models/action_costs.txt`` lines ``behaviour cost``.
The file behaviours ``lift_slow`` and ``low_drop`` are the KB's ``lift`` and
``drop``; ``crush``, ``hold`` and ``high_velocity_shake`` have no cost in the
data and are not behaviours of the KB's Sinapov14 model.

**Thomason16** (``thomason16_ijcai2016/``): 32 objects, 5 trials each;
``sensorimotor_features/<behaviour>_<modality>.txt`` rows
``object_id, trial, f1..fn`` (``look_vgg`` has another layout and is not read);
``full_annotations_32x81.csv`` (``oidx, object_id, object_name, <81 predicates
0/1>``); ``object_list.csv`` (no header, ``object_name, object_id``);
``ispy_game/xval_predicate_behavior_confusion_matrices.csv`` (same
header as above); ``action_costs.txt`` lines ``behaviour, time, cost``.
Annotations are joined to feature rows by ``object_id``, so the annotation
table must agree with itself and with the object list: row k (0-based) has
``oidx`` k and ``object_id`` k + 1 (the data's convention), its
``object_name`` is that id's name in ``object_list.csv``, and every listed
object has a row.  Every feature file has 5 rows of every annotated object
and none of another.

**Other files.**  Only ``.txt`` files in ``sensorimotor_features/`` named
like feature files (``<behaviour>-<modality>.txt`` for Sinapov14,
``<behaviour>_<modality>.txt`` for Thomason16) are looked at; other files,
sub-folders, hidden files and ``README*`` are ignored.  A feature-file name
is read only if it is one of the data set's contexts (``SINAPOV_CONTEXTS``,
``THOMASON_CONTEXTS``); the data set's own files that are not read
(``SINAPOV_UNREAD``: ``crush``, ``high_velocity_shake`` and ``hold``;
``THOMASON_UNREAD``: ``look_vgg``, ``look_vgg_ids`` and the original
repository's ``<behaviour>_position`` copies of the effort files) are passed
over quietly.  Any other one, such as an unknown behaviour (``poke_audio.txt``
among Thomason16's) or modality (``drop_audio_old.txt``), is ignored with an
:class:`~engine.errors.EngineWarning` naming it and why (the command line
prints it): it may be a misnamed copy of a needed file (whose absence is then
an error of its own) or files of another data set mixed in.  (An earlier
loader read every such file as one more context.)

Every problem raises :class:`MPIDataError` naming the file, line and field::

    objects.txt:3:2: error: line 3, field 2 (feature 1): `abc` is not a number
"""

from __future__ import annotations

import csv
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from engine.errors import EngineError, EngineWarning, Note, SourceSpan
from planners.objects import Confusion, Context

__all__ = [
    "SINAPOV14",
    "SINAPOV_BEHAVIOURS",
    "THOMASON16",
    "Dataset",
    "MPIDataError",
    "dataset_folder",
    "load_confusion_counts",
    "load_costs",
    "load_dataset",
    "load_sinapov14",
    "load_thomason16",
]

SINAPOV14 = "sinapov14_icra2014"
THOMASON16 = "thomason16_ijcai2016"
#: The MPI data's folder inside the shared data folder.
MPI = "mpi"


def dataset_folder(folder: str | Path, name: str) -> Path:
    """The folder of data set ``name`` (``SINAPOV14`` or ``THOMASON16``) that ``folder`` stands for.

    ``folder`` is the shared data folder (``../shared/data``, which holds
    ``mpi/``), the ``mpi`` folder, or the data set's own folder; a folder with
    none of these inside is returned as given (its missing files are then
    named by the loader).
    """
    root = Path(folder)
    if not (root / name).is_dir() and (root / MPI / name).is_dir():
        root = root / MPI
    return root / name if (root / name).is_dir() else root
#: File behaviour names -> KB behaviour names (Sinapov14); others are not used.
SINAPOV_BEHAVIOURS = {
    "look": "look",
    "grasp": "grasp",
    "lift_slow": "lift",
    "low_drop": "drop",
    "poke": "poke",
    "push": "push",
    "shake": "shake",
    "tap": "tap",
}
#: Trials per object (README section 1a / 1b): every feature file has
#: objects x trials rows.
SINAPOV_TRIALS = 10
THOMASON_TRIALS = 5
#: The feature files every loaded data set must have (``<behaviour>-<modality>``
#: of Sinapov14's KB behaviours; Thomason16's ``<behaviour>_<modality>``
#: without ``look_vgg``).
SINAPOV_CONTEXTS = tuple(
    f"{b}-{m}"
    for b in SINAPOV_BEHAVIOURS
    for m in (("color", "patch") if b == "look" else ("audio", "proprioception"))
)
THOMASON_BEHAVIOURS = ("look", "grasp", "lift", "hold", "lower", "drop", "push", "press")
THOMASON_CONTEXTS = (
    *(f"{b}_{m}" for b in THOMASON_BEHAVIOURS if b != "look" for m in ("audio", "effort")),
    "grasp_endfingers",
    "grasp_fingers",
    "look_color",
    "look_shape",
)
#: Feature files of the data sets that are not read: Sinapov14's behaviours
#: without a KB behaviour (README 1a), Thomason16's VGG files (another layout)
#: and the original repository's ``<b>_position.txt`` (byte-identical to
#: ``<b>_effort.txt``, README 1b).  Any other feature-file name is warned about.
SINAPOV_UNREAD = tuple(
    f"{b}-{m}"
    for b in ("crush", "high_velocity_shake", "hold")
    for m in ("audio", "proprioception")
)
THOMASON_UNREAD = (
    "look_vgg",
    "look_vgg_ids",
    *(f"{b}_position" for b in THOMASON_BEHAVIOURS if b != "look"),
)
_CONFUSION_HEADER = [
    "pred",
    "behavior",
    "true_positive",
    "false_positive",
    "false_negative",
    "true_negative",
]


class MPIDataError(EngineError):
    """A malformed MPI data file (the message names file, line and field)."""


@dataclass(frozen=True)
class Dataset:
    """One loaded data set.

    Attributes
    ----------
    name
        ``sinapov14`` or ``thomason16`` (the KB's ``dataset`` parameter).
    contexts
        Feature rows per sensorimotor context.
    labels
        ``{object: {predicate: bool}}``.
    predicates
        The predicates with labels.
    costs
        ``{behaviour: cost}`` from the data's action-cost table (positive).
    """

    name: str
    contexts: tuple[Context, ...]
    labels: dict[str, dict[str, bool]]
    predicates: tuple[str, ...]
    costs: dict[str, float] = field(default_factory=dict)

    @property
    def objects(self) -> tuple[str, ...]:
        """The objects, sorted."""
        return tuple(sorted(self.labels))


def _fail(
    path: Path,
    line: int,
    message: str,
    column: int = 0,
    hint: str | None = None,
    notes: list[Note] | None = None,
) -> MPIDataError:
    return MPIDataError(
        message, span=SourceSpan(str(path), line, column), hint=hint, notes=notes or ()
    )


def _number(text: str, path: Path, line: int, fieldno: int, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise _fail(
            path,
            line,
            f"line {line}, field {fieldno} ({what}): `{text.strip()}` is not a number",
            fieldno,
        ) from None
    if not math.isfinite(value):
        raise _fail(
            path,
            line,
            f"line {line}, field {fieldno} ({what}): `{text.strip()}` is not finite",
            fieldno,
        )
    return value


def _count(text: str, path: Path, line: int, fieldno: int, what: str) -> int:
    t = text.strip()
    if not t.isdigit():
        raise _fail(
            path,
            line,
            f"line {line}, field {fieldno} ({what}): `{t}` is not a "
            "non-negative integer count",
            fieldno,
        )
    return int(t)


def _open(path: Path) -> list[str]:
    if not path.is_file():
        raise MPIDataError(
            f"no such data file `{path}`",
            hint="pass the shared data folder (../shared/data) or the mpi folder in it",
        )
    from domains.datafiles import decode_data

    return decode_data(path.read_bytes(), str(path), MPIDataError).splitlines()


def _matrix(path: Path, rows: list[list[str]], lines: list[int], start: int) -> np.ndarray:
    """The features of ``rows`` (file lines ``lines``) from field ``start`` on."""
    if not rows:
        raise MPIDataError(f"feature file `{path}` is empty")
    expect = len(rows[0])
    for n, r in zip(lines, rows, strict=True):
        if len(r) != expect:
            raise _fail(
                path, n, f"line {n} has {len(r)} fields, line {lines[0]} has {expect}"
            )
    if expect <= start:
        raise _fail(path, lines[0], f"line {lines[0]} has no feature values")
    out = np.empty((len(rows), expect - start))
    for i, (n, r) in enumerate(zip(lines, rows, strict=True)):
        for j, t in enumerate(r[start:]):
            out[i, j] = _number(t, path, n, start + j + 1, f"feature {j + 1}")
    return out


def _rows(path: Path) -> tuple[list[list[str]], list[int]]:
    """The non-blank CSV rows of ``path`` and their line numbers."""
    rows, lines = [], []
    for n, r in enumerate(csv.reader(_open(path)), start=1):
        if r and any(x.strip() for x in r):
            rows.append(r)
            lines.append(n)
    return rows, lines


def _check_trials(
    path: Path,
    keys: list[tuple[str, int]],
    lines: list[int],
    objects: list[str],
    trials: int,
    defined: dict[str, SourceSpan] | None = None,
) -> None:
    """Every object has ``trials`` rows, no (object, trial) twice.

    ``defined`` gives where each object is defined (a note for the first
    object that lacks rows).
    """
    want = len(objects) * trials
    if not keys:
        raise MPIDataError(
            f"feature file `{path}` is empty; expected {want} rows "
            f"({len(objects)} objects x {trials} trials)"
        )
    first: dict[tuple[str, int], int] = {}
    per: dict[str, int] = {}
    for k, n in zip(keys, lines, strict=True):
        if k in first:
            raise _fail(
                path,
                n,
                f"line {n}: a second row for object `{k[0]}`, trial {k[1]}",
                notes=[Note("the first one", SourceSpan(str(path), first[k], 0))],
            )
        first[k] = n
        per[k[0]] = per.get(k[0], 0) + 1
        if per[k[0]] > trials:
            raise _fail(
                path,
                n,
                f"line {n}: object `{k[0]}` has more than {trials} trials "
                f"(rows); the data set has {trials} per object",
            )
    lacking = [o for o in objects if per.get(o, 0) != trials]
    short = [f"`{o}` ({per.get(o, 0)})" for o in lacking]
    if short or len(keys) != want:
        notes = (
            [Note(f"object `{lacking[0]}` is defined here", defined[lacking[0]])]
            if defined and lacking and lacking[0] in defined
            else []
        )
        raise MPIDataError(
            f"feature file `{path}` has {len(keys)} rows; expected {want} "
            f"({len(objects)} objects x {trials} trials)",
            details=[
                "objects with fewer trials: " + ", ".join(short[:5])
                + (f" and {len(short) - 5} more" if len(short) > 5 else "")
            ]
            if short
            else [],
            notes=notes,
            hint="the file is truncated or damaged",
        )


def _feature_files(
    feat: Path, sep: str, read: tuple[str, ...], unread: tuple[str, ...], dataset: str
) -> list[Path]:
    """The files of ``feat`` to read (stem in ``read``), sorted.

    Only ``*.txt`` files whose stem holds ``sep`` (``<behaviour><sep><modality>``)
    are looked at; hidden files and ``README*`` are not.  One of those whose
    stem is neither in ``read`` nor in ``unread`` is named in an
    :class:`~engine.errors.EngineWarning` and not read.
    """
    if not feat.is_dir():
        return []
    out: list[Path] = []
    unexpected: list[str] = []
    known = (*read, *unread)
    behaviours = list(dict.fromkeys(c.split(sep, 1)[0] for c in known))
    for path in sorted(feat.iterdir()):
        name = path.name
        if (
            name.startswith((".", "README"))
            or path.suffix != ".txt"
            or sep not in path.stem
            or not path.is_file()
        ):
            continue
        if path.stem in read:
            out.append(path)
        elif path.stem not in unread:
            beh = path.stem.split(sep, 1)[0]
            if beh in behaviours:
                mine = [f"`{c}.txt`" for c in known if c.split(sep, 1)[0] == beh]
                why = f"behaviour `{beh}` has no such modality; its files are " + (
                    ", ".join(mine)
                )
            else:
                why = f"`{beh}` is not a behaviour of {dataset}: " + (
                    ", ".join(behaviours)
                )
            unexpected.append(f"`{name}`: {why}")
    if unexpected:
        warnings.warn(
            f"{len(unexpected)} unexpected feature file"
            f"{'s' if len(unexpected) > 1 else ''} in `{feat}`, not read: "
            + "; ".join(unexpected),
            EngineWarning,
            stacklevel=3,
        )
    return out


def _check_contexts(feat: Path, found: set[str], expected: tuple[str, ...], suffix: str) -> None:
    missing = [c for c in expected if c not in found]
    if missing:
        raise MPIDataError(
            f"{len(missing)} of the {len(expected)} feature files are missing in "
            f"`{feat}`: " + ", ".join(f"`{c}{suffix}`" for c in missing),
            hint="every sensorimotor context of the data set is needed",
        )


def load_confusion_counts(
    path: str | Path,
    behaviours: dict[str, str] | None = None,
    *,
    predicates: tuple[str, ...] | list[str] | None = None,
    complete: bool = False,
) -> dict[tuple[str, str], Confusion]:
    """``{(behaviour, predicate): Confusion}`` from a ``pred, behavior, TP, FP, FN, TN`` CSV.

    ``behaviours`` maps file names to KB names; rows of other behaviours are
    skipped when it is given.  With ``predicates`` a row of another
    predicate is refused; with ``complete`` every predicate (``predicates``,
    or those of the file) needs a row for every behaviour (``behaviours``,
    or those of the file).
    """
    path = Path(path)
    lines = _open(path)
    if not lines:
        raise _fail(path, 1, "empty confusion file")
    header = [h.strip() for h in lines[0].split(",")]
    if header != _CONFUSION_HEADER:
        raise _fail(
            path,
            1,
            f"header is `{lines[0]}`; expected `{', '.join(_CONFUSION_HEADER)}`",
        )
    out: dict[tuple[str, str], Confusion] = {}
    for n, text in enumerate(lines[1:], start=2):
        if not text.strip():
            continue
        f = [x.strip() for x in text.split(",")]
        if len(f) != 6:
            raise _fail(path, n, f"line {n} has {len(f)} fields; expected 6")
        pred, beh = f[0], f[1]
        if predicates is not None and pred not in predicates:
            from engine.errors import did_you_mean

            raise _fail(
                path,
                n,
                f"line {n}, field 1: predicate `{pred}` is not one of the data "
                "set's predicates",
                1,
                hint=did_you_mean(pred, list(predicates))
                or f"the predicates are {', '.join(predicates)}",
            )
        if behaviours is not None:
            if beh not in behaviours:
                continue
            beh = behaviours[beh]
        tp, fp, fn, tn = (
            _count(f[i], path, n, i + 1, _CONFUSION_HEADER[i]) for i in range(2, 6)
        )
        if (beh, pred) in out:
            raise _fail(
                path,
                n,
                f"line {n}: a second row for predicate `{pred}` and behaviour `{beh}`",
            )
        out[(beh, pred)] = Confusion(tp, fp, fn, tn)
    if complete:
        preds = list(predicates) if predicates is not None else sorted({p for _, p in out})
        behs = (
            list(dict.fromkeys(behaviours.values()))
            if behaviours is not None
            else sorted({b for b, _ in out})
        )
        missing = [(p, b) for b in behs for p in preds if (b, p) not in out]
        if missing:
            shown = ", ".join(f"`{p}`/`{b}`" for p, b in missing[:5])
            more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
            raise MPIDataError(
                f"confusion file `{path}` lacks {len(missing)} of the "
                f"{len(preds) * len(behs)} predicate/behaviour rows: {shown}{more}",
                hint="the file is truncated or damaged; every predicate needs one "
                "row per behaviour",
            )
    return out


def load_costs(
    path: str | Path,
    *,
    column: int = -1,
    behaviours: tuple[str, ...] | None = None,
    columns: int | None = None,
) -> dict[str, float]:
    """``{behaviour: cost}`` from a whitespace- or comma-separated cost table.

    With ``behaviours``, each of them needs exactly one row and no other
    behaviour may appear; with ``columns``, every row has that many fields.
    """
    path = Path(path)
    out: dict[str, float] = {}
    first: dict[str, int] = {}
    for n, text in enumerate(_open(path), start=1):
        if not text.strip():
            continue
        f = [x for x in text.replace(",", " ").split()]
        if len(f) < 2:
            raise _fail(
                path, n, f"line {n}: expected `behaviour cost`, got `{text.strip()}`"
            )
        if columns is not None and len(f) != columns:
            raise _fail(
                path,
                n,
                f"line {n} has {len(f)} fields; expected {columns} "
                f"(`{'behaviour, time, cost' if columns == 3 else 'behaviour cost'}`)",
            )
        beh = f[0]
        if behaviours is not None and beh not in behaviours:
            from engine.errors import did_you_mean

            raise _fail(
                path,
                n,
                f"line {n}, field 1: unknown behaviour `{beh}`",
                1,
                hint=did_you_mean(beh, list(behaviours))
                or f"the behaviours are {', '.join(behaviours)}",
            )
        if beh in first:
            raise _fail(
                path,
                n,
                f"line {n}: a second row for behaviour `{beh}`",
                notes=[Note("the first one", SourceSpan(str(path), first[beh], 0))],
            )
        cost = _number(
            f[column], path, n, len(f) if column == -1 else column + 1, "cost"
        )
        if cost < 0:
            raise _fail(path, n, f"line {n}: cost {cost} is negative")
        first[beh] = n
        out[beh] = cost
    if not out:
        raise MPIDataError(f"cost file `{path}` is empty")
    if behaviours is not None:
        missing = [b for b in behaviours if b not in out]
        if missing:
            raise MPIDataError(
                f"cost file `{path}` has no row for behaviour "
                + ", ".join(f"`{b}`" for b in missing),
                hint="every behaviour of the data set needs exactly one cost row",
            )
    return out


def load_sinapov14(folder: str | Path) -> Dataset:
    """Load Sinapov14 from ``folder`` (the shared data folder, its ``mpi`` folder or
    ``sinapov14_icra2014`` itself: :func:`dataset_folder`)."""
    root = dataset_folder(folder, SINAPOV14)
    objects_path = root / "objects.txt"
    numbered = [(n, o.strip()) for n, o in enumerate(_open(objects_path), start=1) if o.strip()]
    if not numbered:
        # (QA 20: the error blamed the first feature file's first object instead)
        raise MPIDataError(f"{objects_path} lists no object",
                           hint="one <weight>_<colour>_<contents> name per line")
    first_line: dict[str, int] = {}
    for n, name in numbered:
        if name in first_line:
            raise _fail(objects_path, n, f"line {n}: object `{name}` is listed twice",
                        notes=[Note("first listed here",
                                    SourceSpan(str(objects_path), first_line[name], 0))])
        first_line[name] = n
    objects = [name for _, name in numbered]
    labels: dict[str, dict[str, bool]] = {}
    attributes: list[set[str]] = [set(), set(), set()]
    for n, name in numbered:
        parts = name.split("_")
        if len(parts) != 3:
            raise _fail(
                objects_path,
                n,
                f"line {n}: object `{name}` is not <weight>_<colour>_<contents>",
            )
        for i, p in enumerate(parts):
            attributes[i].add(p)
    predicates = tuple(sorted(set().union(*attributes)))
    for name in objects:
        mine = set(name.split("_"))
        labels[name] = {p: p in mine for p in predicates}
    contexts: list[Context] = []
    feat = root / "sensorimotor_features"
    found: set[str] = set()
    files = _feature_files(feat, "-", SINAPOV_CONTEXTS, SINAPOV_UNREAD, "Sinapov14")
    for path in files:
        beh, modality = path.stem.split("-", 1)
        found.add(path.stem)
        rows, lines = _rows(path)
        seen: dict[str, int] = {}
        keys = []
        for n, r in zip(lines, rows, strict=True):
            if r[0] not in labels:
                raise _fail(
                    path,
                    n,
                    f"line {n}, field 1: unknown object `{r[0]}`",
                    1,
                    hint=f"objects are listed in {objects_path}",
                )
            seen[r[0]] = seen.get(r[0], 0) + 1
            keys.append((r[0], seen[r[0]]))
        _check_trials(path, keys, lines, objects, SINAPOV_TRIALS)
        contexts.append(
            Context(
                SINAPOV_BEHAVIOURS[beh],
                modality,
                tuple(keys),
                _matrix(path, rows, lines, 1),
            )
        )
    _check_contexts(feat, found, SINAPOV_CONTEXTS, ".txt")
    if not contexts:
        raise MPIDataError(f"no feature files <behaviour>-<modality>.txt in `{feat}`")
    costs = load_costs(
        root / "derived_models" / "action_costs.txt",
        behaviours=tuple(SINAPOV_BEHAVIOURS.values()),
        columns=2,
    )
    return Dataset("sinapov14", tuple(contexts), labels, predicates, costs)


def _check_object_list(
    path: Path, ann: Path, names: dict[str, str], row_of: dict[str, int]
) -> None:
    """Thomason16's ``object_list.csv`` (``name, id``) names the annotated objects.

    ``names`` and ``row_of``: each annotated object_id's name and line in
    ``ann``.  A row of ``ann`` whose id is not listed or whose name is not the
    listed one, or a listed object without a row, is an error.
    """
    listed: dict[str, tuple[str, int]] = {}
    first_name: dict[str, int] = {}
    for n, r in enumerate(csv.reader(_open(path)), start=1):
        if not r or not any(x.strip() for x in r):
            continue
        if len(r) != 2:
            raise _fail(
                path,
                n,
                f"line {n} has {len(r)} fields; expected `object_name, object_id`",
            )
        name = r[0].strip()
        oid = str(_count(r[1], path, n, 2, "object_id"))
        if oid in listed:
            raise _fail(
                path,
                n,
                f"line {n}, field 2: a second row for object_id `{oid}`",
                2,
                notes=[Note("the first one", SourceSpan(str(path), listed[oid][1]))],
            )
        if name in first_name:
            raise _fail(
                path,
                n,
                f"line {n}, field 1: a second row for object `{name}`",
                1,
                notes=[Note("the first one", SourceSpan(str(path), first_name[name]))],
            )
        listed[oid] = (name, n)
        first_name[name] = n
    if not listed:
        raise MPIDataError(f"object list `{path}` is empty")
    for oid, n in row_of.items():
        if oid not in listed:
            raise _fail(
                ann,
                n,
                f"line {n}, field 2: object_id `{oid}` is not in `{path}`",
                2,
                hint=f"`{path}` lists the data set's {len(listed)} objects",
            )
        want, m = listed[oid]
        if names[oid] != want:
            raise _fail(
                ann,
                n,
                f"line {n}, field 3: object_name `{names[oid]}` is not the name of "
                f"object_id `{oid}`, `{want}`",
                3,
                notes=[
                    Note(f"object_id `{oid}` is named here", SourceSpan(str(path), m))
                ],
                hint="the annotation rows do not belong to the objects of the feature "
                "files (an edited or re-sorted table?)",
            )
    for oid, (name, m) in listed.items():
        if oid not in row_of:
            raise _fail(
                path,
                m,
                f"line {m}: object `{name}` (object_id `{oid}`) has no row in `{ann}`",
            )


def load_thomason16(folder: str | Path) -> Dataset:
    """Load Thomason16 from ``folder`` (the shared data folder, its ``mpi`` folder or
    ``thomason16_ijcai2016`` itself: :func:`dataset_folder`)."""
    root = dataset_folder(folder, THOMASON16)
    ann = root / "full_annotations_32x81.csv"
    lines = _open(ann)
    if not lines or not lines[0].strip():
        raise _fail(
            ann,
            1,
            "empty annotation file; expected the header "
            "`oidx,object_id,object_name,<predicates>` and one row per object",
        )
    header = [h.strip() for h in lines[0].split(",")]
    if header[:3] != ["oidx", "object_id", "object_name"]:
        raise _fail(ann, 1, "header must start with `oidx,object_id,object_name`")
    predicates = tuple(header[3:])
    where: dict[str, int] = {}
    for j, p in enumerate(predicates, start=4):
        if p in where:
            raise _fail(
                ann,
                1,
                f"line 1, field {j}: predicate `{p}` is also field {where[p]} "
                "of the header",
                j,
            )
        where[p] = j
    labels: dict[str, dict[str, bool]] = {}
    row_of: dict[str, int] = {}
    names: dict[str, str] = {}
    for n, text in enumerate(lines[1:], start=2):
        if not text.strip():
            continue
        f = text.split(",")
        if len(f) != len(header):
            raise _fail(
                ann, n, f"line {n} has {len(f)} fields; the header has {len(header)}"
            )
        oidx = _count(f[0], ann, n, 1, "oidx")
        oid = str(_count(f[1], ann, n, 2, "object_id"))
        row = {}
        for j, (p, v) in enumerate(zip(predicates, f[3:], strict=True)):
            if v.strip() not in {"0", "1"}:
                raise _fail(
                    ann,
                    n,
                    f"line {n}, field {j + 4} ({p}): `{v.strip()}` is not 0 or 1",
                    j + 4,
                )
            row[p] = v.strip() == "1"
        if oid in row_of:
            raise _fail(
                ann,
                n,
                f"line {n}, field 2: a second row for object_id `{oid}`",
                2,
                notes=[Note("the first one", SourceSpan(str(ann), row_of[oid], 0))],
            )
        if oidx != len(labels):
            raise _fail(
                ann,
                n,
                f"line {n}, field 1: oidx `{oidx}` in object row {len(labels) + 1}; "
                f"expected {len(labels)}",
                1,
                hint="the rows are the objects in oidx order 0, 1, 2, ...: a row is "
                "missing, repeated or out of place",
            )
        if int(oid) != oidx + 1:
            raise _fail(
                ann,
                n,
                f"line {n}, field 2: object_id `{oid}` does not match oidx `{oidx}` "
                f"(object_id = oidx + 1 = {oidx + 1})",
                2,
            )
        row_of[oid] = n
        names[oid] = f[2].strip()
        labels[oid] = row
    if not labels:
        raise _fail(ann, 1, "the annotation file has a header but no object rows")
    _check_object_list(root / "object_list.csv", ann, names, row_of)
    contexts: list[Context] = []
    feat = root / "sensorimotor_features"
    found: set[str] = set()
    files = _feature_files(feat, "_", THOMASON_CONTEXTS, THOMASON_UNREAD, "Thomason16")
    for path in files:
        beh, modality = path.stem.split("_", 1)
        found.add(path.stem)
        rows, lines = _rows(path)
        keys = []
        for n, r in zip(lines, rows, strict=True):
            if len(r) < 3:
                raise _fail(
                    path, n, f"line {n}: expected `object_id, trial, features...`"
                )
            oid = str(_count(r[0], path, n, 1, "object_id"))
            if oid not in labels:
                raise _fail(
                    path,
                    n,
                    f"line {n}, field 1: unknown object id `{oid}`",
                    1,
                    hint=f"the objects are the {len(labels)} object_ids of `{ann}`",
                )
            keys.append((oid, _count(r[1], path, n, 2, "trial")))
        _check_trials(
            path,
            keys,
            lines,
            list(labels),
            THOMASON_TRIALS,
            {o: SourceSpan(str(ann), row_of[o]) for o in labels},
        )
        contexts.append(Context(beh, modality, tuple(keys), _matrix(path, rows, lines, 2)))
    _check_contexts(feat, found, THOMASON_CONTEXTS, ".txt")
    if not contexts:
        raise MPIDataError(f"no feature files <behaviour>_<modality>.txt in `{feat}`")
    costs = load_costs(
        root / "action_costs.txt", behaviours=THOMASON_BEHAVIOURS, columns=3
    )
    return Dataset("thomason16", tuple(contexts), labels, predicates, costs)


def load_dataset(name: str, folder: str | Path) -> Dataset:
    """``load_sinapov14`` or ``load_thomason16`` by the KB's dataset name."""
    if name == "sinapov14":
        return load_sinapov14(folder)
    if name == "thomason16":
        return load_thomason16(folder)
    from engine.errors import UnknownName, did_you_mean

    raise UnknownName(
        f"unknown data set `{name}`",
        hint=did_you_mean(name, ["sinapov14", "thomason16"]),
    )
