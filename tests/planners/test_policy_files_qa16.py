"""read_npz names what is wrong with a file that is no kbsdm policy (QA16b #5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from engine.model import explicit_pomdp
from planners.policy import AlphaVectorPolicy
from planners.policy_files import PolicyFileError, read_npz, write_npz


@pytest.fixture
def model():
    return explicit_pomdp(
        states=["left", "right"], actions=["listen", "open_left", "open_right"],
        observations=["hl", "hr"],
        transition=lambda s, a, sp: float(s == sp) if a == "listen" else 0.5,
        observation=lambda a, sp, o: (0.85 if o == "h" + sp[0] else 0.15)
        if a == "listen" else 0.5,
        reward=lambda s, a: -1.0 if a == "listen" else (-100.0 if a == "open_" + s else 10.0),
        discount=0.95)


def _tampered(tmp_path: Path, model, **changes) -> Path:
    good = tmp_path / "good.npz"
    pol = AlphaVectorPolicy.for_model(model, [[1.0, 2.0], [3.0, 0.0]], [0, 2])
    write_npz(good, pol, model)
    arrays = dict(np.load(good))
    arrays.update(changes)
    out = tmp_path / "bad.npz"
    np.savez(out, **arrays)
    return out


def test_a_text_file_is_not_a_zip_archive(tmp_path: Path, model) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_text("garbage\n")
    with pytest.raises(PolicyFileError, match=r"is not a kbsdm \.npz policy \(not a zip archive\)") as info:
        read_npz(bad, model)
    assert "pickle" not in str(info.value)


def test_a_npy_file_is_not_a_zip_archive(tmp_path: Path, model) -> None:
    bad = tmp_path / "bad.npz"
    with bad.open("wb") as fh:
        np.save(fh, np.zeros(3))
    with pytest.raises(PolicyFileError, match=r"not a zip archive"):
        read_npz(bad, model)


def test_pickled_arrays_are_not_loaded(tmp_path: Path, model) -> None:
    bad = _tampered(tmp_path, model, actions=np.array([0, {"x": 1}], dtype=object))
    with pytest.raises(PolicyFileError, match=r"pickled \(object\) arrays") as info:
        read_npz(bad, model)
    assert "allow_pickle" not in str(info.value)


def test_one_dimensional_alphas_must_be_two_dimensional(tmp_path: Path, model) -> None:
    bad = _tampered(tmp_path, model, alphas=np.array([1.0, 2.0]), actions=np.array([0]))
    with pytest.raises(PolicyFileError, match=r"`alphas` must be 2-D \(vectors x states\), actual shape \(2,\)"):
        read_npz(bad, model)


def test_non_integer_actions_are_refused(tmp_path: Path, model) -> None:
    bad = _tampered(tmp_path, model, actions=np.array([0.5, 2.5]))
    with pytest.raises(PolicyFileError, match=r"non-integer action \(0.5\)"):
        read_npz(bad, model)


def test_whole_float_actions_are_read(tmp_path: Path, model) -> None:
    ok = _tampered(tmp_path, model, actions=np.array([0.0, 2.0]))
    assert read_npz(ok, model).actions.tolist() == [0, 2]


def test_string_actions_are_refused(tmp_path: Path, model) -> None:
    bad = _tampered(tmp_path, model, actions=np.array(["listen", "open_right"]))
    with pytest.raises(PolicyFileError, match=r"`actions` must hold action indices"):
        read_npz(bad, model)


# -- a MOMDP .policy read back holds no duplicate or dominated planes (QA16b #6) ----------
def _momdp():
    """Three positions (observed) x two doors (hidden)."""
    from engine.spaces import Factor, Space

    states = Space.product([Factor("pos", ("a", "b", "c")), Factor("door", ("l", "r"))])
    obs = [f"{p}_{d}" for p in "abc" for d in ("hl", "hr")]

    def transition(s, a, sp):
        (ps, pd), (qs, qd) = (x.split(", ") for x in (s, sp))
        return float(pd == qd and (ps != qs if a == "move" else ps == qs)) / (2 if a == "move" else 1)

    def observation(a, sp, o):
        pos, door = (x.split("=")[1] for x in sp.split(", "))
        return 0.0 if o[0] != pos else (0.8 if o[-1] == door else 0.2)

    return explicit_pomdp(
        states=states, actions=["move", "listen", "open"], observations=obs,
        transition=transition, observation=observation,
        reward=lambda s, a: -1.0 if a == "move" else 0.0, discount=0.9,
        observable=("pos",), name="threepos",
    )


def _planes_by_hand(model, pol) -> AlphaVectorPolicy:
    """The policy as the file's planes: per vector k and observed value x, alpha_k on
    the states with that x and min R / (1 - discount) elsewhere, in the writer's order
    (grouped by x); computed here from the layout, not by the reader."""
    floor = float(np.min(model.R)) / (1.0 - model.discount)
    xs = np.asarray(model.observable_index())
    rows, acts = [], []
    for x in range(int(xs.max()) + 1):
        for k in range(len(pol)):
            rows.append(np.where(xs == x, pol.alphas[k], floor))
            acts.append(int(pol.actions[k]))
    return AlphaVectorPolicy(np.array(rows), np.array(acts), pol.action_labels, pol.model_digest)


def test_a_momdp_policy_file_drops_repeated_planes_and_keeps_every_action_and_value(
        tmp_path: Path) -> None:
    from planners.policy_files import load_policy, save_policy

    m = _momdp()
    rng = np.random.default_rng(0)
    base = rng.uniform(-5, 5, size=(4, m.n_states))
    # vectors 4-7 repeat 0-3 on pos=a (duplicate planes there), vectors 8-11 lie
    # below 0-3 on pos=b (dominated planes), with other actions: ties to break
    same_a = base + np.where(np.asarray(m.observable_index()) == 0, 0.0, 1.0)[None] * rng.uniform(0, 2, size=(4, m.n_states))
    lower_b = base - np.where(np.asarray(m.observable_index()) == 1, 0.5, -0.5)[None]
    alphas = np.vstack([base, same_a, lower_b])
    actions = np.array([0, 1, 2, 0, 2, 0, 1, 1, 1, 2, 0, 0])
    pol = AlphaVectorPolicy.for_model(m, alphas, actions)
    back = load_policy(save_policy(tmp_path / "m.policy", pol, m), m)
    full = _planes_by_hand(m, pol)
    assert len(full) == 36 and len(back) < len(full) - 4  # 4 duplicates + 4 dominated at least
    beliefs = [*rng.dirichlet(np.ones(m.n_states), size=300),
               *rng.dirichlet(np.full(m.n_states, 0.2), size=300)]
    # beliefs on one observed value (the MOMDP's own), where ties are everywhere
    for x in range(3):
        for b in rng.dirichlet(np.ones(2), size=50):
            p = np.zeros(m.n_states)
            p[np.flatnonzero(np.asarray(m.observable_index()) == x)] = b
            beliefs.append(p)
    for b in beliefs:
        assert back.action(b) == full.action(b)
        assert back.value(b) == full.value(b)


def test_tagavoid_policy_file_keeps_its_actions_and_values(tmp_path: Path, models_dir: Path) -> None:
    # TagAvoid: 473 vectors x 29 positions = 13,717 planes, of which 1,257 differ
    # (models_dir is ../shared/models beside the repository; it skips only when that
    # folder is absent, and a missing TagAvoid.pomdpx in it fails)
    models = models_dir / "TagAvoid.pomdpx"
    from engine.formats import load_model
    from planners.policy_files import load_policy, save_policy

    m = load_model(models)
    rng = np.random.default_rng(3)
    xs = np.asarray(m.observable_index())
    # as in SARSOP's vectors, on each position a vector repeats one of a few
    # restrictions (or lies below one)
    pool = rng.normal(size=(3, m.n_states))
    pick = rng.integers(3, size=(40, m.n_states))[:, xs]  # one choice per (vector, position)
    alphas = pool[pick, np.arange(m.n_states)] - 0.1 * rng.integers(2, size=(40, 1))
    pol = AlphaVectorPolicy.for_model(m, alphas, rng.integers(m.n_actions, size=40))
    back = load_policy(save_policy(tmp_path / "t.policy", pol, m), m)
    full = _planes_by_hand(m, pol)
    assert len(back) < len(full) / 4
    for b in rng.dirichlet(np.ones(m.n_states), size=100):
        assert back.action(b) == full.action(b) and back.value(b) == full.value(b)
    for x in rng.integers(int(xs.max()) + 1, size=100):
        p = np.zeros(m.n_states)
        p[xs == x] = rng.dirichlet(np.ones(int((xs == x).sum())))
        assert back.action(p) == full.action(p) and back.value(p) == full.value(p)
