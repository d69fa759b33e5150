"""The learning component of LCORPP: an LSTM trajectory classifier and its cross-validation.

The classifier reads a fixed-length sequence of (x, y) positions and outputs
``Pr(interested | trajectory)``; the classifier output is ``one`` when that
probability exceeds ``threshold`` and ``zero`` otherwise.  k-fold
cross-validation gives the confusion matrix ``C`` (rows: the true intention,
columns: the classifier output), whose row-normalised counts are the
classifier's reliability ``pr(classifier=one | intention=interested)`` etc. that
the reasoner reads from the generated knowledge file.

Network (as the original ``iter0.h5``/``iter9.h5``): one LSTM layer over the
two coordinates, dropout on its last hidden state, one logistic output unit;
binary cross-entropy, Adam.  Inputs are standardised per coordinate with the
mean and standard deviation of the training positions only, so no test
information leaks into a fold (the original scaled the whole set at once).

Reproducibility: training draws all its randomness (initial weights, dropout,
mini-batch order) from torch generators seeded from ``seed``, inside
``torch.random.fork_rng`` so the caller's global torch state is untouched, and
runs with ``torch.use_deterministic_algorithms(True)``.  On CPU with a fixed
thread count the same seed gives the same weights and the same confusion
matrix on one machine; across machines the floats also depend on the
processor's vector instructions (ATen picks AVX2 or AVX-512 kernels, MKL its
own code path), and a small training set amplifies a last-bit difference
into a different local optimum (the 123 LCORPP trajectories: 1, 2, 4 or 7
of 60 uninterested walkers misclassified under four such settings, same
seed).  So before torch is first imported the process defaults to the
portable numerics, ``ATEN_CPU_CAPABILITY=default`` (scalar kernels) and
``MKL_CBWR=COMPATIBLE`` (MKL's conditional numerical reproducibility), and
training and prediction run with oneDNN (mkldnn) off: its JIT kernels follow
the instruction set too (on an AVX2 processor ``ONEDNN_MAX_CPU_ISA`` unset,
``SSE41`` and ``AVX`` gave three different networks, and the numbers recorded
on an AVX-512 machine did not reproduce on an AVX2 one: QA 4).  With oneDNN
off, capping MKL's instructions (``MKL_ENABLE_INSTRUCTIONS=SSE4_2``) leaves
the network bit for bit the same, while ``MKL_CBWR=AVX2`` or
``ATEN_CPU_CAPABILITY=avx2`` change it: these are the processor-dependent
paths, each pinned.  That is what MKL documents for its mode; that the
weights agree on processors of other types is inferred from it, checked on
one type only.  The cost is time: about 2.8x the training time with oneDNN
(``KBSDM_MKLDNN=on`` allows it, see :data:`MKLDNN`).  An environment that
sets either variable keeps its own value (see :data:`PORTABLE_NUMERICS`).
torch is imported inside the functions, so importing this module is cheap.

Label convention: label 1 is intention ``interested``, label 0 is
``not_interested``.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from engine.errors import EngineError

__all__ = [
    "INTENTIONS",
    "OUTPUTS",
    "CVResult",
    "ConfusionMatrix",
    "LSTMSettings",
    "TrainedClassifier",
    "FoldsError",
    "TrainingDivergedError",
    "cross_validate",
    "folds_problem",
    "stratified_folds",
    "train",
]

#: Row labels of the confusion matrix: the true intention (label 1, label 0).
INTENTIONS: tuple[str, str] = ("interested", "not_interested")
#: Column labels of the confusion matrix: the classifier output (predicted 1, predicted 0).
OUTPUTS: tuple[str, str] = ("one", "zero")


@dataclass(frozen=True)
class LSTMSettings:
    """Network and training settings (learning hyper-parameters, not domain knowledge).

    The defaults follow the original LCORPP training script (``LSTM.py``):
    100 LSTM units, dropout 0.2, Adam with learning rate 0.001, 300 epochs,
    batch size 32, decision threshold 0.5 (its batch experiments).

    Attributes
    ----------
    hidden_size
        LSTM units.
    dropout
        Dropout probability on the last hidden state during training.
    epochs
        Passes over the training set.
    batch_size
        Mini-batch size; the last batch of an epoch may be smaller.
    learning_rate
        Adam step size.
    threshold
        Output ``one`` when ``Pr(interested) > threshold``.
    threads
        torch CPU threads while training and predicting (``None``: leave torch's
        setting); fix it for bit-identical results across machines.
    """

    hidden_size: int = 100
    dropout: float = 0.2
    epochs: int = 300
    batch_size: int = 32
    learning_rate: float = 1e-3
    threshold: float = 0.5
    threads: int | None = None

    def __post_init__(self) -> None:
        if self.hidden_size < 1 or self.epochs < 0 or self.batch_size < 1:
            raise ValueError("hidden_size and batch_size are positive, epochs non-negative")
        # Written so NaN fails too (every comparison with NaN is false).
        if not (math.isfinite(self.dropout) and 0.0 <= self.dropout < 1.0):
            raise ValueError(f"dropout lies in [0, 1); got {self.dropout}")
        if not (math.isfinite(self.threshold) and 0.0 <= self.threshold <= 1.0):
            raise ValueError(f"threshold lies in [0, 1]; got {self.threshold}")
        if not (math.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError(f"learning_rate is a finite number greater than 0; got {self.learning_rate}")
        if self.threads is not None and self.threads < 1:
            raise ValueError(f"threads is positive or None; got {self.threads}")


@dataclass(frozen=True)
class ConfusionMatrix:
    """Counts of (true intention, classifier output) pairs.

    ``counts[i, j]`` is the number of trajectories with true intention
    ``INTENTIONS[i]`` on which the classifier output ``OUTPUTS[j]``:

    ================  ======================  ======================
    true \\ output     one                     zero
    ================  ======================  ======================
    interested        true positives          false negatives
    not_interested    false positives         true negatives
    ================  ======================  ======================

    Examples
    --------
    >>> c = ConfusionMatrix.from_labels([1, 1, 1, 0, 0], [1, 1, 0, 1, 0])
    >>> c.counts.tolist()
    [[2, 1], [1, 1]]
    >>> c.rate("one", "interested"), c.rate("one", "not_interested")
    (Fraction(2, 3), Fraction(1, 2))
    """

    counts: NDArray[np.int64]

    def __post_init__(self) -> None:
        counts = np.asarray(self.counts)
        if counts.shape != (2, 2) or (counts < 0).any() or not np.issubdtype(
            counts.dtype, np.integer
        ):
            raise ValueError(f"counts is a (2, 2) array of non-negative integers; got {counts!r}")

    @classmethod
    def from_labels(cls, true: ArrayLike, predicted: ArrayLike) -> ConfusionMatrix:
        """Count pairs of true labels and predicted labels (1 = interested / one)."""
        t = np.asarray(true, dtype=np.int64)
        p = np.asarray(predicted, dtype=np.int64)
        if t.shape != p.shape or t.ndim != 1:
            raise ValueError(f"true and predicted are 1-d of one length; got {t.shape}, {p.shape}")
        if not np.isin(t, (0, 1)).all() or not np.isin(p, (0, 1)).all():
            raise ValueError("labels are 0 or 1")
        counts = np.zeros((2, 2), dtype=np.int64)
        for i, true_label in enumerate((1, 0)):
            for j, pred_label in enumerate((1, 0)):
                counts[i, j] = int(((t == true_label) & (p == pred_label)).sum())
        return cls(counts)

    @property
    def total(self) -> int:
        """Number of trajectories counted."""
        return int(self.counts.sum())

    @property
    def accuracy(self) -> float:
        """Fraction of trajectories on the diagonal."""
        total = self.total
        return float(np.trace(self.counts)) / total if total else float("nan")

    def row_total(self, intention: str) -> int:
        """Number of trajectories with true intention ``intention``."""
        return int(self.counts[_index(INTENTIONS, intention, "intention")].sum())

    def count(self, output: str, intention: str) -> int:
        """Trajectories with true ``intention`` on which the classifier said ``output``."""
        return int(
            self.counts[
                _index(INTENTIONS, intention, "intention"), _index(OUTPUTS, output, "output")
            ]
        )

    def rate(self, output: str, intention: str) -> Fraction:
        """``pr(classifier=output | intention=intention)``: the row-normalised count, exactly.

        Raises
        ------
        ValueError
            If no trajectory has that intention (the rate is undefined).
        """
        total = self.row_total(intention)
        if total == 0:
            raise ValueError(f"no trajectory with intention `{intention}`: the rate is undefined")
        return Fraction(self.count(output, intention), total)

    def as_dict(self) -> dict[str, dict[str, int]]:
        """``{intention: {output: count}}``, for JSON output."""
        return {i: {o: self.count(o, i) for o in OUTPUTS} for i in INTENTIONS}


def _index(names: Sequence[str], name: str, what: str) -> int:
    try:
        return list(names).index(name)
    except ValueError:
        raise ValueError(f"unknown {what} `{name}`; expected one of {', '.join(names)}") from None


class FoldsError(EngineError, ValueError):
    """More folds than trajectories of a label: a user error, not a bug (also a ``ValueError``)."""


class TrainingDivergedError(EngineError, ValueError):
    """Training diverged: the network's outputs are not finite (also a ``ValueError``).

    A too large learning rate drives the weights to infinity, and every output
    becomes NaN; ``NaN > threshold`` is false, so without this error each
    trajectory would silently count as output ``zero``.
    """


def _diverged(settings: LSTMSettings, what: str) -> TrainingDivergedError:
    return TrainingDivergedError(
        f"training diverged: {what} (learning rate {settings.learning_rate:g}, "
        f"{settings.epochs} epochs, batch size {settings.batch_size}, "
        f"{settings.hidden_size} LSTM units)",
        hint="lower the learning rate (learning_rate, --learning-rate; default 0.001)",
    )


def folds_problem(counts: Mapping[int, int], folds: int) -> str | None:
    """Why ``folds``-fold stratified cross-validation cannot split data with these label counts, or None.

    ``counts`` maps a label (1 interested, 0 not interested) to its number of
    trajectories.  Shared by :func:`stratified_folds` and the commands, which
    check it before training (as a usage error where the counts are known).
    """
    interested, not_interested = int(counts.get(1, 0)), int(counts.get(0, 0))
    if folds < 2:
        return f"cross-validation needs at least 2 folds; got {folds}"
    if min(interested, not_interested) < folds:
        return (f"{folds} folds need at least {folds} trajectories of each label; "
                f"the data have {interested} interested and {not_interested} not interested")
    return None


def stratified_folds(labels: ArrayLike, folds: int, seed: int) -> NDArray[np.int64]:
    """Assign each sample to one of ``folds`` folds, keeping the label proportions.

    Each label's samples are shuffled (``numpy.random.default_rng(seed)``) and
    dealt round-robin, so fold sizes differ by at most one per label.

    Returns
    -------
    NDArray[np.int64]
        ``fold[i]`` in ``0 .. folds-1``.

    Raises
    ------
    FoldsError
        If :func:`folds_problem` finds the folds too many for the labels.
    """
    y = np.asarray(labels, dtype=np.int64)
    problem = folds_problem({v: int((y == v).sum()) for v in (0, 1)}, folds)
    if problem is not None:
        raise FoldsError(problem)
    rng = np.random.default_rng(seed)
    fold = np.empty(y.shape[0], dtype=np.int64)
    offset = 0
    for v in (1, 0):
        idx = rng.permutation(np.flatnonzero(y == v))
        fold[idx] = (np.arange(idx.size) + offset) % folds
        offset += idx.size  # continue the deal so small folds get the other label first
    return fold


def _torch_seed(seed: int, *stream: int) -> int:
    return int(np.random.SeedSequence([seed, *stream]).generate_state(1, dtype=np.uint64)[0] >> 1)


#: Environment defaults set before torch is first imported (see the module docstring).
PORTABLE_NUMERICS = {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"}

#: Whether training and prediction may use oneDNN (mkldnn): ``KBSDM_MKLDNN=on``
#: lets them (faster, about 2.8x on the LCORPP network, but with numbers that
#: follow the processor's instruction set); anything else, the default, keeps
#: it off.
MKLDNN = "on" if os.environ.get("KBSDM_MKLDNN", "off").strip().lower() == "on" else "off"


@contextmanager
def _onednn(torch: Any, off: bool) -> Iterator[None]:
    """oneDNN off for the block (when ``off``), its setting restored after."""
    if not off:
        yield
        return
    # (assigned, not through mkldnn.flags(), whose other settings warn about TF32
    # on Intel GPUs)
    mkldnn = torch.backends.mkldnn
    was = mkldnn.enabled
    mkldnn.enabled = False
    try:
        yield
    finally:
        mkldnn.enabled = was


def numerics() -> dict[str, str]:
    """The values of :data:`PORTABLE_NUMERICS`' variables training runs (or will run) under.

    ``"native"``: torch was imported before with the variable unset (the
    processor's own kernels); ``"mkldnn"``: whether oneDNN is allowed
    (:data:`MKLDNN`).  Part of the cache key of cross-validations, so runs
    under different numerics are not mixed.
    """
    imported = "torch" in sys.modules
    return {**{name: os.environ.get(name, "native" if imported else value)
               for name, value in PORTABLE_NUMERICS.items()},
            "mkldnn": MKLDNN}


def _import_torch() -> Any:
    """torch, with :data:`PORTABLE_NUMERICS` in the environment when this is its first import."""
    if "torch" not in sys.modules:
        for name, value in PORTABLE_NUMERICS.items():
            os.environ.setdefault(name, value)
    import torch

    return torch


@contextmanager
def _deterministic(threads: int | None) -> Iterator[Any]:
    """Deterministic algorithms, optional thread count and a private RNG, restored on exit."""
    torch = _import_torch()

    was_deterministic = torch.are_deterministic_algorithms_enabled()
    old_threads = torch.get_num_threads()
    torch.use_deterministic_algorithms(True)
    if threads is not None:
        torch.set_num_threads(threads)
    try:
        # (oneDNN's JIT kernels follow the processor's instruction set, which
        # no environment default here pins: off, the LSTM and linear layers
        # run on ATen's kernels and MKL, see PORTABLE_NUMERICS)
        with torch.random.fork_rng(devices=[]), _onednn(torch, MKLDNN != "on"):
            yield torch
    finally:
        torch.use_deterministic_algorithms(was_deterministic)
        if threads is not None:
            torch.set_num_threads(old_threads)


def _build_network(torch: Any, settings: LSTMSettings) -> Any:
    nn = torch.nn

    class TrajectoryLSTM(nn.Module):  # type: ignore[misc, name-defined]
        """LSTM over (x, y), dropout on the last hidden state, one logit out."""

        def __init__(self) -> None:
            super().__init__()
            self.lstm = nn.LSTM(2, settings.hidden_size, batch_first=True)
            self.dropout = nn.Dropout(settings.dropout)
            self.out = nn.Linear(settings.hidden_size, 1)

        def forward(self, x: Any) -> Any:
            _, (h, _) = self.lstm(x)
            return self.out(self.dropout(h[-1])).squeeze(-1)

    return TrajectoryLSTM()


def _check_points(points: ArrayLike) -> NDArray[np.float64]:
    x = np.asarray(points, dtype=np.float64)
    if x.ndim != 3 or x.shape[2] != 2 or x.shape[1] < 1:
        raise ValueError(f"points has shape (N, L, 2) with L >= 1; got {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("points are finite")
    return x


@dataclass
class TrainedClassifier:
    """A trained network with the input scaling of its training set.

    Use :meth:`predict_proba` / :meth:`predict`; build it with :func:`train`.
    """

    settings: LSTMSettings
    mean: NDArray[np.float64]
    scale: NDArray[np.float64]
    network: Any = field(repr=False)

    def predict_proba(self, points: ArrayLike) -> NDArray[np.float64]:
        """``Pr(interested)`` per trajectory; ``points`` is ``(N, L, 2)``.

        Raises
        ------
        TrainingDivergedError
            If a probability is not finite (the network's weights diverged).
        """
        x = _check_points(points)
        with _deterministic(self.settings.threads) as torch:
            self.network.eval()
            with torch.no_grad():
                inputs = torch.as_tensor((x - self.mean) / self.scale, dtype=torch.float32)
                logits = self.network(inputs)
                probability = torch.sigmoid(logits).double().numpy().copy()
        bad = int((~np.isfinite(probability)).sum())
        if bad:
            raise _diverged(self.settings, f"{bad} of the network's {probability.size} outputs "
                            "are not finite numbers (NaN)")
        return probability

    def predict(self, points: ArrayLike) -> NDArray[np.int64]:
        """Classifier output per trajectory: 1 (``one``) if ``Pr(interested) > threshold``."""
        return (self.predict_proba(points) > self.settings.threshold).astype(np.int64)


def train(
    points: ArrayLike,
    labels: ArrayLike,
    *,
    settings: LSTMSettings | None = None,
    seed: int = 0,
) -> TrainedClassifier:
    """Train the LSTM classifier on ``(N, L, 2)`` trajectories with labels 1/0.

    Parameters
    ----------
    points
        ``(N, L, 2)`` positions, one fixed-length trajectory per row.
    labels
        ``(N,)`` labels, 1 = interested, 0 = not interested.
    settings
        Network and training settings; ``None`` means the defaults.
    seed
        Seeds the weights, dropout and mini-batch order.

    Raises
    ------
    TrainingDivergedError
        If the loss stops being finite or an Adam step overflows (too large a
        learning rate).
    """
    s = settings if settings is not None else LSTMSettings()
    x = _check_points(points)
    y = np.asarray(labels, dtype=np.float64)
    if y.shape != (x.shape[0],) or not np.isin(y, (0.0, 1.0)).all():
        raise ValueError(f"labels are ({x.shape[0]},) zeros and ones")
    if x.shape[0] == 0:
        raise ValueError("training needs at least one trajectory")
    mean = x.reshape(-1, 2).mean(axis=0)
    scale = x.reshape(-1, 2).std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    with _deterministic(s.threads) as torch:
        torch.manual_seed(_torch_seed(seed, 0))
        network = _build_network(torch, s)
        optimiser = torch.optim.Adam(network.parameters(), lr=s.learning_rate)
        loss_fn = torch.nn.BCEWithLogitsLoss()
        inputs = torch.as_tensor((x - mean) / scale, dtype=torch.float32)
        targets = torch.as_tensor(y, dtype=torch.float32)
        order = torch.Generator().manual_seed(_torch_seed(seed, 1))
        network.train()
        for _ in range(s.epochs):
            perm = torch.randperm(inputs.shape[0], generator=order)
            for start in range(0, inputs.shape[0], s.batch_size):
                batch = perm[start : start + s.batch_size]
                optimiser.zero_grad()
                loss = loss_fn(network(inputs[batch]), targets[batch])
                if not bool(torch.isfinite(loss)):  # stop at once: NaN weights stay NaN
                    raise _diverged(s, f"the training loss is {float(loss)}")
                loss.backward()
                try:
                    optimiser.step()
                except RuntimeError as exc:  # a step too large for float32 weights
                    if "overflow" not in str(exc):
                        raise
                    raise _diverged(s, f"an Adam step overflows the float32 weights ({exc})") from None
        network.eval()
    return TrainedClassifier(settings=s, mean=mean, scale=scale, network=network)


@dataclass(frozen=True)
class CVResult:
    """Out-of-fold predictions of k-fold cross-validation and their confusion matrix.

    Attributes
    ----------
    confusion
        Counts over all out-of-fold predictions.
    probability
        ``(N,)`` out-of-fold ``Pr(interested)``.
    predicted
        ``(N,)`` out-of-fold classifier outputs (1 = ``one``).
    fold
        ``(N,)`` fold of each trajectory.
    folds, seed, settings
        How the result was made.
    """

    confusion: ConfusionMatrix
    probability: NDArray[np.float64]
    predicted: NDArray[np.int64]
    fold: NDArray[np.int64]
    folds: int
    seed: int
    settings: LSTMSettings

    @property
    def accuracy(self) -> float:
        """Out-of-fold accuracy."""
        return self.confusion.accuracy

    def fold_accuracies(self, labels: ArrayLike) -> list[float]:
        """Accuracy on each held-out fold."""
        y = np.asarray(labels, dtype=np.int64)
        return [
            float((self.predicted[self.fold == k] == y[self.fold == k]).mean())
            for k in range(self.folds)
        ]


def cross_validate(
    points: ArrayLike,
    labels: ArrayLike,
    *,
    folds: int = 5,
    settings: LSTMSettings | None = None,
    seed: int = 0,
    on_fold: Callable[[int, int], None] | None = None,
) -> CVResult:
    """Stratified k-fold cross-validation of the LSTM classifier.

    Each fold's network is trained on the other folds (seeded from ``seed`` and
    the fold number) and predicts the held-out fold; the confusion matrix
    counts every trajectory once, with its out-of-fold prediction.

    Parameters
    ----------
    points
        ``(N, L, 2)`` positions.
    labels
        ``(N,)`` labels, 1 = interested, 0 = not interested.
    folds
        Number of folds ``k >= 2``; each label needs at least ``k`` trajectories.
    settings
        Network and training settings.
    seed
        Seeds the fold assignment and every fold's training.
    on_fold
        Called as ``on_fold(done, folds)`` after each fold (for progress bars).

    Raises
    ------
    TrainingDivergedError
        If a fold's training diverged (its outputs are not finite), rather than
        counting NaN outputs as ``zero``.
    """
    s = settings if settings is not None else LSTMSettings()
    x = _check_points(points)
    y = np.asarray(labels, dtype=np.int64)
    if y.shape != (x.shape[0],):
        raise ValueError(f"labels has shape ({x.shape[0]},); got {y.shape}")
    fold = stratified_folds(y, folds, seed)
    probability = np.empty(x.shape[0], dtype=np.float64)
    for k in range(folds):
        test = fold == k
        model = train(x[~test], y[~test], settings=s, seed=_torch_seed(seed, 2, k))
        probability[test] = model.predict_proba(x[test])
        if on_fold is not None:
            on_fold(k + 1, folds)
    predicted = (probability > s.threshold).astype(np.int64)
    return CVResult(
        confusion=ConfusionMatrix.from_labels(y, predicted),
        probability=probability,
        predicted=predicted,
        fold=fold,
        folds=folds,
        seed=seed,
        settings=s,
    )
