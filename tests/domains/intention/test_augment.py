"""Active data augmentation (Algorithms 2 and 3): SSUB, the data set, the loop's records."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from domains.intention.augment import (
    _dataset_labels,
    read_settings,
    retrain,
    run_augmented,
    ssub,
)
from domains.intention.lcorpp import IntentionConfig, Planner
from engine.errors import EngineWarning, KBContractError
from engine.knowledge import shipped_kb
from planners.intention_learning import ConfusionMatrix, LSTMSettings

KB = shipped_kb("intention")


def test_ssub_by_hand() -> None:
    # rows [3/4, 1/4], [1/4, 3/4] against [1, 0], [1/2, 1/2]: |.25|+|.25|+|.25|+|.25| = 1
    a = ConfusionMatrix(np.array([[3, 1], [1, 3]]))
    b = ConfusionMatrix(np.array([[4, 0], [2, 2]]))
    assert ssub(a, b) == pytest.approx(1.0)
    assert ssub(a, a) == 0.0
    assert ssub(a, None) == float("inf")
    assert ssub(a, ConfusionMatrix(np.array([[1, 0], [0, 0]]))) == float("inf")  # empty row


def test_shipped_settings_and_a_bad_file(tmp_path: Path) -> None:
    s = read_settings(KB)
    assert (s.batches, s.interactions, s.epsilon) == (4, 30, 0.05)  # kb/intention/world/augment.lp
    (tmp_path / "world").mkdir()
    (tmp_path / "world" / "augment.lp").write_text('augment_batches(4). augment_epsilon("0.1").\n')
    with pytest.raises(KBContractError, match="augment_interactions/1 exactly once; found 0"), \
            pytest.warns(EngineWarning, match="augment_interactions"):  # clingo: atom in no rule head
        read_settings(tmp_path)


def test_majority_label_and_no_network_without_data_outside_the_fold() -> None:
    assert _dataset_labels({3: [1, 0, 1], 1: [0], 2: [1, 0]}) == ([1, 2, 3], [0, 0, 1])  # tie: the latest
    x = np.zeros((4, 3, 2))
    fold = np.array([0, 0, 1, 1])
    # D holds trajectories 0 and 1 only (fold 0): fold 0 has nothing to learn from;
    # fold 1 learns from labels {1, 1} and can only say `one`
    c = retrain(x, fold, {0: [1], 1: [1, 0, 1]}, settings=LSTMSettings(epochs=1, hidden_size=2), seed=0, round_=1)
    assert c.predicted.tolist() == [-1, -1, 1, 1]
    assert c.output(0) is None and c.output(2) == 1
    assert c.confusion is None  # no item of D has an out-of-fold output


def test_loop_records_batches_and_is_deterministic(tmp_path: Path, intention_planner: Planner) -> None:
    planner = intention_planner
    cfg = dict(trials=3, seed=5, synthetic=20, epochs=2, hidden=8, folds=2, resamples=50)
    info: dict = {}
    a = run_augmented(IntentionConfig(cache_dir=str(tmp_path / "a"), **cfg), retrain_every=6,
                      planner=planner, info=info)
    b = run_augmented(IntentionConfig(cache_dir=str(tmp_path / "b"), **cfg), retrain_every=6, planner=planner)
    # b retrains from scratch (its own cache) and reuses a's policies; (compared as JSON
    # text: an undefined bootstrap interval is NaN, which == never matches)
    assert json.dumps(a) == json.dumps(b)
    assert info["policies_solved"] == len(planner.policies)
    batches = {r["condition"]["batch"] for r in a}
    assert batches == {1, 2, 3, 4}
    # batch 1 has no training data, hence no classifier: L is not played there
    assert "L" not in {r["agent"] for r in a if r["condition"]["batch"] == 1}
    assert all(r["metrics"]["f1"]["n"] == 3 for r in a)
    rounds = info["augmentation"]
    assert 1 <= len(rounds) <= 3
    assert [h["after"] for h in rounds] == [6, 12, 18][: len(rounds)]
    # the data set holds each trajectory met once: never more than the people met
    assert all(h["data"] <= h["after"] for h in rounds)
    assert rounds[0]["ssub"] == float("inf")  # nothing to compare the first matrix with
