"""The LSTM intention classifier: confusion-matrix arithmetic, folds, learning, determinism."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from domains.intention.synthetic import synthetic_dataset
from planners.intention_learning import (
    PORTABLE_NUMERICS,
    ConfusionMatrix,
    LSTMSettings,
    TrainingDivergedError,
    cross_validate,
    stratified_folds,
    train,
)

# Small and quick: 16 units, no dropout, a larger step than the default.
FAST = LSTMSettings(
    hidden_size=16, dropout=0.0, epochs=20, batch_size=16, learning_rate=0.03, threads=1
)


def test_confusion_counts_and_rates_by_hand() -> None:
    # true:      1 1 1 1 0 0 0
    # predicted: 1 1 0 1 1 0 0
    # interested (true 1): one 3, zero 1; not_interested (true 0): one 1, zero 2
    c = ConfusionMatrix.from_labels([1, 1, 1, 1, 0, 0, 0], [1, 1, 0, 1, 1, 0, 0])
    assert c.counts.tolist() == [[3, 1], [1, 2]]
    assert c.rate("one", "interested") == Fraction(3, 4)
    assert c.rate("zero", "interested") == Fraction(1, 4)
    assert c.rate("one", "not_interested") == Fraction(1, 3)
    assert c.rate("zero", "not_interested") == Fraction(2, 3)
    assert c.accuracy == pytest.approx(5 / 7)
    assert c.as_dict() == {
        "interested": {"one": 3, "zero": 1},
        "not_interested": {"one": 1, "zero": 2},
    }


def test_rate_of_an_empty_row_is_an_error() -> None:
    c = ConfusionMatrix(np.array([[0, 0], [2, 3]]))
    with pytest.raises(ValueError, match="no trajectory with intention `interested`"):
        c.rate("one", "interested")
    with pytest.raises(ValueError, match="unknown intention `bored`"):
        c.rate("one", "bored")


def test_stratified_folds_keep_label_proportions() -> None:
    labels = np.array([1] * 63 + [0] * 60)
    fold = stratified_folds(labels, 5, seed=0)
    assert sorted(set(fold.tolist())) == [0, 1, 2, 3, 4]
    for k in range(5):
        ones = int(((fold == k) & (labels == 1)).sum())
        zeros = int(((fold == k) & (labels == 0)).sum())
        assert ones in (12, 13) and zeros == 12  # 63 = 3*13 + 2*12, 60 = 5*12
    np.testing.assert_array_equal(fold, stratified_folds(labels, 5, seed=0))
    with pytest.raises(ValueError, match="at least 5 trajectories of each label"):
        stratified_folds(np.array([1, 1, 1, 1, 1, 0, 0]), 5, seed=0)


@pytest.fixture(scope="module")
def easy():
    return synthetic_dataset(48, length=16, seed=1)


def test_lstm_learns_the_synthetic_task_well_above_chance(easy) -> None:
    # Chance is 0.5 (24/24).  Measured with these settings: 0.875-0.94 over data seeds 1..4.
    result = cross_validate(easy.points, easy.labels, folds=3, settings=FAST, seed=1)
    assert result.accuracy > 0.8
    assert result.confusion.total == 48
    # every trajectory predicted once, out of fold, in the fold stratified_folds assigned
    np.testing.assert_array_equal(result.fold, stratified_folds(easy.labels, 3, seed=1))
    np.testing.assert_array_equal(
        result.confusion.counts,
        ConfusionMatrix.from_labels(easy.labels, result.predicted).counts,
    )


def test_same_seed_same_confusion_matrix(easy) -> None:
    quick = LSTMSettings(hidden_size=8, epochs=4, batch_size=16, threads=1)
    a = cross_validate(easy.points[:30], easy.labels[:30], folds=3, settings=quick, seed=5)
    b = cross_validate(easy.points[:30], easy.labels[:30], folds=3, settings=quick, seed=5)
    np.testing.assert_array_equal(a.confusion.counts, b.confusion.counts)
    np.testing.assert_array_equal(a.probability, b.probability)  # bit-identical
    c = cross_validate(easy.points[:30], easy.labels[:30], folds=3, settings=quick, seed=6)
    assert not np.array_equal(a.probability, c.probability)


def test_training_leaves_the_global_torch_state_alone(easy) -> None:
    import torch

    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    deterministic = torch.are_deterministic_algorithms_enabled()
    threads = torch.get_num_threads()
    settings = LSTMSettings(hidden_size=4, epochs=1, threads=1)
    train(easy.points[:8], easy.labels[:8], settings=settings, seed=0)
    assert torch.equal(torch.rand(3), expected)  # the global generator did not move
    assert torch.are_deterministic_algorithms_enabled() == deterministic
    assert torch.get_num_threads() == threads


def test_predict_uses_the_threshold(easy) -> None:
    model = train(easy.points[:10], easy.labels[:10], settings=LSTMSettings(
        hidden_size=4, epochs=1, threshold=0.0, threads=1), seed=0)
    assert model.predict(easy.points[:10]).tolist() == [1] * 10  # every Pr > 0
    p = model.predict_proba(easy.points[:10])
    assert p.shape == (10,) and np.all((p > 0) & (p < 1))


@pytest.mark.parametrize("field, value", [
    ("learning_rate", float("nan")), ("learning_rate", float("inf")), ("learning_rate", 0.0),
    ("dropout", float("nan")), ("dropout", float("inf")), ("dropout", 1.0),
    ("threshold", float("nan")), ("threshold", float("inf")), ("threshold", -0.1),
])
def test_settings_refuse_nan_infinite_and_out_of_range_values(field: str, value: float) -> None:
    # `learning_rate <= 0` is false for NaN: NaN passed and torch's Adam raised later.
    with pytest.raises(ValueError, match=field):
        LSTMSettings(**{field: value})


def _nan_weights(model):
    import torch

    with torch.no_grad():
        for p in model.network.parameters():
            p.fill_(float("nan"))
    return model


def test_non_finite_outputs_are_a_divergence_error_not_zeros(easy) -> None:
    # NaN weights (what --learning-rate inf gave) make every output NaN; NaN > 0.5 is false,
    # so predict() returned all 0 (`zero`) and the confusion matrix counted them.
    model = _nan_weights(train(easy.points[:8], easy.labels[:8], seed=0,
                               settings=LSTMSettings(hidden_size=4, epochs=1, threads=1)))
    for method in (model.predict_proba, model.predict):
        with pytest.raises(TrainingDivergedError, match="training diverged") as info:
            method(easy.points[:8])
        assert "8 of the network's 8 outputs" in str(info.value)
        assert "--learning-rate" in info.value.render()


def test_cross_validation_of_a_diverging_network_is_an_error(easy, monkeypatch) -> None:
    import planners.intention_learning as learning

    real = learning.train
    monkeypatch.setattr(learning, "train", lambda *a, **k: _nan_weights(real(*a, **k)))
    with pytest.raises(TrainingDivergedError, match="learning rate 0.001"):
        cross_validate(easy.points[:12], easy.labels[:12], folds=2, seed=0,
                       settings=LSTMSettings(hidden_size=4, epochs=1, threads=1))


def test_a_step_beyond_float32_is_a_divergence_error(easy) -> None:
    # 1e39 is a finite float64 but over float32's maximum (3.4e38): Adam's step raised
    # torch's RuntimeError "value cannot be converted to type float without overflow".
    with pytest.raises(TrainingDivergedError, match="overflows the float32 weights"):
        train(easy.points[:8], easy.labels[:8], seed=0,
              settings=LSTMSettings(hidden_size=4, epochs=1, learning_rate=1e39, threads=1))


_PROBE = """
import json, os, sys
import numpy as np
from planners.intention_learning import LSTMSettings, numerics, train
before = numerics()
x = np.random.default_rng(0).normal(size=(6, 5, 2)); y = np.array([0, 1] * 3)
train(x, y, settings=LSTMSettings(hidden_size=4, epochs=1, threads=1), seed=0)
import torch
print(json.dumps({"before": before, "after": numerics(),
                  "capability": torch.backends.cpu.get_cpu_capability(),
                  "mkl": os.environ.get("MKL_CBWR")}))
"""


def _probe(env: dict[str, str]) -> dict:
    import json
    import os
    import subprocess
    import sys

    clean = {k: v for k, v in os.environ.items() if k not in PORTABLE_NUMERICS}
    out = subprocess.run([sys.executable, "-c", _PROBE], env={**clean, **env}, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_training_runs_on_the_portable_numerics_unless_told_otherwise() -> None:
    # a fresh process: the first torch import happens under ATen's scalar kernels and
    # MKL's compatible mode (meant to give the same floats on any x86-64 processor), and the cache
    # key's record of them (numerics()) says so before and after
    got = _probe({})
    assert got["capability"] == "DEFAULT" and got["mkl"] == "COMPATIBLE"
    assert got["before"] == got["after"] == {**PORTABLE_NUMERICS, "mkldnn": "off"}
    # an environment's own choice is kept
    own = _probe({"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AVX2"})
    assert own["capability"] == "AVX2" and own["mkl"] == "AVX2"
    assert own["after"] == {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AVX2", "mkldnn": "off"}
    assert _probe({"KBSDM_MKLDNN": "on"})["after"]["mkldnn"] == "on"


_WEIGHTS = """
import hashlib, numpy as np
from planners.intention_learning import LSTMSettings, train
rng = np.random.default_rng(0)
x = rng.normal(size=(40, 12, 2)); y = (x[:, -1, 0] > 0).astype(int)
clf = train(x, y, settings=LSTMSettings(hidden_size=16, epochs=3, threads=1), seed=0)
print(hashlib.sha256(clf.predict_proba(x).tobytes()).hexdigest())
"""


def test_the_network_does_not_follow_the_instruction_sets_the_processor_offers() -> None:
    """The processor-dependent paths are pinned: capping oneDNN's or MKL's
    instruction set (as an older processor would) leaves the outputs bit for
    bit the same.  QA 4: oneDNN was on, and its JIT kernels gave three
    different networks under ONEDNN_MAX_CPU_ISA unset, SSE41 and AVX; the
    numbers recorded on an AVX-512 machine did not reproduce on an AVX2 one."""
    import os
    import subprocess
    import sys

    clean = {k: v for k, v in os.environ.items()
             if k not in PORTABLE_NUMERICS and k != "KBSDM_MKLDNN"}

    def digest(env: dict[str, str]) -> str:
        return subprocess.run([sys.executable, "-c", _WEIGHTS], env={**clean, **env},
                              check=True, capture_output=True, text=True).stdout.strip()

    native = digest({})
    assert digest({"ONEDNN_MAX_CPU_ISA": "SSE41"}) == native
    assert digest({"ONEDNN_MAX_CPU_ISA": "AVX"}) == native
    assert digest({"MKL_ENABLE_INSTRUCTIONS": "SSE4_2"}) == native
