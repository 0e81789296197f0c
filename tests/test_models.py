"""The student models: shapes, schedules, determinism, persistence and a short real training run."""
import json
import os

import numpy as np
import pytest

from mirrorbot_student import models as Mo
from mirrorbot_student.models import (
    HierarchicalStudent, HMAreaStudent, SingleLayerStudent, load_model, rate_schedule,
)


def synthetic(n=400, seed=0):
    """Encoded steps from the real codes at random poses, words and actions."""
    from mirrorbot_student.codes import language_code, motor_code, vision_code
    rng = np.random.default_rng(seed)
    x, y, phi = rng.uniform(0.1, 1.9, n), rng.uniform(-0.9, 0.9, n), rng.uniform(-180, 180, n)
    Z = np.zeros((n, 180), np.float32)
    Z[:, :96] = vision_code(x, y, phi)
    a = rng.integers(0, 4, n)
    Z[:, 96:100] = motor_code(a)
    w = rng.integers(0, 3, n)
    Z[:, 100:] = np.stack([language_code(Mo.WORDS[i]) for i in w])
    return Z, np.r_[False, a[1:] != a[:-1]]


SMALL = dict(grid_shape=(4, 6))
SMALL_H = dict(grid_shape=(6, 6), som_grid=(4, 4))


def test_rate_schedule_linear_tail():
    r = rate_schedule(0, 100, 100, 0.01, 0.25)
    assert np.all(r[:75] == 0.01)
    assert r[75] == pytest.approx(0.01) and r[99] == pytest.approx(0.01 / 25)
    assert np.all(np.diff(r[75:]) < 0)


def test_paper_defaults_are_the_printed_ones():
    m = SingleLayerStudent()
    assert m.params["grid_shape"] == (16, 48) and m.eta == 0.001 and m.eps == 0.01
    assert m.motor_boost == 5.0 and m.anneal_fraction == 0.25
    h = HierarchicalStudent()
    assert h.grid_shape == (32, 32) and h.beta == 2.0 and h.n == 64.0 and h.decay == 0.015
    assert h.som_grid == (24, 24) and h.som_alpha == 0.01 and tuple(h.som_sigma) == (12.0, 0.1, 0.01)


def test_bad_hyperparameters_rejected():
    with pytest.raises(ValueError, match="config"):
        SingleLayerStudent(config="fancy")
    with pytest.raises(ValueError, match="unknown hyperparameter"):
        SingleLayerStudent(sigma=3)
    Z, ch = synthetic(10)
    with pytest.raises(ValueError, match="winner_rule"):
        SingleLayerStudent(winner_rule="max", **SMALL).fit((Z, ch))
    with pytest.raises(ValueError, match="vision"):
        SingleLayerStudent(**SMALL).partial_fit(np.zeros(95), np.zeros(4), np.zeros(80))


def test_motor_change_boosts_wake_rate_only(monkeypatch):
    seen = {}

    def fake(w_bu, w_td, Z, eta, eps, *a):
        seen["eta"], seen["eps"] = eta.copy(), eps.copy()
        return np.zeros(len(Z), np.int64), np.zeros(len(Z), np.int64)

    m = SingleLayerStudent(backend="reference", total_steps=1000, **SMALL)
    m._ensure_init()
    monkeypatch.setattr(m._kernels, "train_single", fake)
    Z, _ = synthetic(4)
    m._train_block(Z, np.array([False, True, False, True]))
    np.testing.assert_allclose(seen["eta"], [0.001, 0.005, 0.001, 0.005], rtol=1e-6)
    np.testing.assert_allclose(seen["eps"], 0.01, rtol=1e-6)


@pytest.mark.parametrize("cls,kw", [(SingleLayerStudent, SMALL), (HierarchicalStudent, SMALL_H),
                                    (HMAreaStudent, dict(grid_shape=(6, 6)))])
def test_shapes_nonnegative_and_deterministic(cls, kw):
    Z, ch = synthetic(300)
    a = cls(seed=3, total_steps=200, backend="reference", **kw).fit((Z, ch))
    b = cls(seed=3, total_steps=200, backend="reference", **kw).fit((Z, ch))
    c = cls(seed=4, total_steps=200, backend="reference", **kw).fit((Z, ch))
    for k in cls.ARRAYS:
        assert np.all(getattr(a, k) >= 0)
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert not np.array_equal(a.w_bu_, c.w_bu_)
    H = a.n_hidden
    assert a.w_bu_.shape[0] == H and a.w_td_.shape[1] == H
    if cls is SingleLayerStudent:
        np.testing.assert_allclose(np.linalg.norm(a.w_bu_, axis=1), 1.0, rtol=1e-5)
    out = a.perform(Z[:5, :96], Z[:5, 100:])
    assert out.shape == (5, 4)
    if cls is not HMAreaStudent:
        assert a.recognise(Z[:5, :96], Z[:5, 96:100]).shape == (5, 80)
    else:
        with pytest.raises(ValueError, match="language"):
            a.recognise(Z[:5, :96], Z[:5, 96:100])


def test_partial_fit_equals_fit_on_reference():
    Z, ch = synthetic(40)
    a = SingleLayerStudent(seed=1, total_steps=40, backend="reference", **SMALL).fit((Z, ch), chunk=40)
    b = SingleLayerStudent(seed=1, total_steps=40, backend="reference", **SMALL)
    for z, c in zip(Z, ch):
        b.partial_fit(z[:96], z[96:100], z[100:], c)
    # the sleep centres are drawn in one batch vs one by one: same stream of integers
    np.testing.assert_allclose(a.w_td_, b.w_td_, atol=1e-6)
    assert b.n_steps_seen_ == 40


@pytest.fixture(scope="module")
def real_demos():
    from mirrorbot_teacher.sequencer import demonstrations
    return Mo.encode_demos(demonstrations(30_000, seed=123))


def test_eq2_sign_reading_sleep_learns(real_demos):
    """Eq. (2) with (z^r - w): W^bu maps teacher inputs to units whose top-down code
    reconstructs them; as printed, (w - z^r), the reconstruction is more than twice as bad."""
    Z, ch = real_demos
    test = Z[-2000:]
    err = {}
    for sign in ("corrected", "printed"):
        m = SingleLayerStudent(eq2_sign=sign, seed=0, total_steps=28_000).fit((Z[:28_000], ch[:28_000]))
        k = np.argmax(test @ m.w_bu_.T, axis=1)
        err[sign] = float(((test - m._prototypes()[:, k].T) ** 2).sum(axis=1).mean())
    assert err["corrected"] * 1.8 < err["printed"], err


def test_save_load_identical_answers(tmp_path):
    Z, ch = synthetic(300)
    for cls, kw in ((SingleLayerStudent, dict(SMALL, winner_rule="reconstruction")),
                    (HierarchicalStudent, SMALL_H), (HMAreaStudent, dict(grid_shape=(6, 6)))):
        m = cls(config="best", seed=2, total_steps=200, **kw).fit((Z, ch))
        p = m.save(tmp_path / f"{cls.MODEL}.npz")
        m2 = load_model(p)
        assert type(m2) is cls and m2.config == "best" and m2.n_steps_seen_ == m.n_steps_seen_
        np.testing.assert_array_equal(m.perform(Z[:50, :96], Z[:50, 100:]),
                                      m2.perform(Z[:50, :96], Z[:50, 100:]))
        if cls is not HMAreaStudent:
            np.testing.assert_array_equal(m.recognise(Z[:50, :96], Z[:50, 96:100]),
                                          m2.recognise(Z[:50, :96], Z[:50, 96:100]))
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".tmp")]


def _rewrite(src, dst, edit_meta=None, edit_arrays=None):
    with np.load(src, allow_pickle=False) as f:
        data = {k: f[k] for k in f.files}
    meta = json.loads(str(data.pop("meta")))
    if edit_meta:
        edit_meta(meta)
    if edit_arrays:
        edit_arrays(data)
    np.savez(dst, meta=np.array(json.dumps(meta)), **data)


def test_bad_weight_files_rejected(tmp_path):
    Z, ch = synthetic(100)
    p = SingleLayerStudent(total_steps=100, **SMALL).fit((Z, ch)).save(tmp_path / "w.npz")
    bad = tmp_path / "bad.npz"
    (tmp_path / "junk.npz").write_bytes(b"not a zip at all")
    with pytest.raises(ValueError, match="junk.npz"):
        load_model(tmp_path / "junk.npz")
    _rewrite(p, bad, edit_meta=lambda m: m.update(code_version=99))
    with pytest.raises(ValueError, match="code version"):
        load_model(bad)
    _rewrite(p, bad, edit_meta=lambda m: m.update(model="transformer"))
    with pytest.raises(ValueError, match="unknown model"):
        load_model(bad)

    def flip(d):
        d["w_td_"] = d["w_td_"].copy()
        d["w_td_"][0, 0] += 1.0
    _rewrite(p, bad, edit_arrays=flip)
    with pytest.raises(ValueError, match="checksum"):
        load_model(bad)

    def reshape(meta):
        meta["params"]["grid_shape"] = [5, 6]
    _rewrite(p, bad, edit_meta=reshape)   # checksum fine, but the arrays hold 24 units, not 30
    with pytest.raises(ValueError, match="hidden units|shape"):
        load_model(bad)
    np.savez(bad, w_bu_=np.zeros(3))
    with pytest.raises(ValueError, match="meta"):
        load_model(bad)


def test_short_real_training_beats_chance(real_demos):
    """A short run on the real teacher loop recognises and acts clearly above chance."""
    from mirrorbot_student.evaluate import evaluate_recognition, _episode_ids
    from mirrorbot_teacher.sequencer import demonstrations
    m = SingleLayerStudent(config="best", seed=0, total_steps=30_000).fit(real_demos)
    test = demonstrations(3000, seed=7)
    Z, _ = Mo.encode_demos(test)
    y = np.array([Mo.WORDS.index(str(w)) for w in test["word"]])
    rec = evaluate_recognition(m, Z, y, _episode_ids(test))
    assert rec["step_accuracy"] > 0.6            # chance is ~0.4 (the most frequent word)
    assert rec["episode_accuracy"] > 0.7
    act = np.argmax(m.perform(Z[:, :96], Z[:, 100:]), axis=1)
    agree = (act == np.asarray(test["action"])).mean()
    base = max(np.mean(np.asarray(test["action"]) == a) for a in range(4))
    assert agree > base + 0.2


def test_no_turn_reversal_continues_the_previous_turn():
    m = np.array([0.1, 0.0, 0.2, 0.5], np.float32)          # strongest: turn left (3)
    assert Mo._choose(m, None, True) == 3
    assert Mo._choose(m, 2, False) == 3
    assert Mo._choose(m, 2, True) == 2                      # would undo a right turn: keep turning right
    assert Mo._choose(m, 0, True) == 3                      # after forward any action is free
    assert Mo._choose(np.array([0.9, 0, 0.2, 0.1]), 2, True) == 0
    mem = Mo.ActionMemory(no_turn_reversal=True)
    v = np.zeros(96, np.float32)
    assert mem.choose([0.1, 0.0, 0.5, 0.2], v) == 2
    assert mem.choose(m, v) == 2                            # the memory carries the previous turn


def test_cycle_escape_tries_a_new_action_at_a_revisited_state():
    a, b = np.zeros(96, np.float32), np.full(96, 0.5, np.float32)
    motor = np.array([0.2, 0.1, 0.9, 0.4])                  # ranking: 2, 3, 0, 1
    mem = Mo.ActionMemory(cycle_escape=True)
    assert [mem.choose(motor, a) for _ in range(4)] == [2, 3, 0, 1]   # each revisit: next untried
    assert mem.choose(motor, a) == 2                        # all tried: cycle in order of strength
    assert mem.choose(motor, b) == 2                        # another state starts fresh
    assert mem.choose(motor, a + 1e-7) == 3                 # rounding noise is the same state
    plain = Mo.ActionMemory()
    assert [plain.choose(motor, a) for _ in range(3)] == [2, 2, 2]


def test_cycle_escape_leaves_a_turn_in_place_loop():
    """A policy that always turns comes back to its start state after 360 degrees; with the
    memory it then drives forward instead of turning until the step cap."""
    from mirrorbot_student.codes import vision_code_world
    from mirrorbot_teacher.behaviours import run_episode

    class Turner(SingleLayerStudent):
        def perform(self, vision, language):
            return np.tile([0.5, 0.0, 1.0, 0.2], (len(vision), 1))   # 'turn right' everywhere

    t = Turner(config="best")
    for memory, expect_forward in ((None, False), (t.new_memory(), True)):
        res = run_episode("go", (0.0, 0.0, 0.0),
                          lambda w, pose, mem=memory: t.act(vision_code_world(pose), w, mem))
        assert (0 in res.actions) == expect_forward
    assert Mo.ActionMemory(cycle_escape=True).cycle_escape and t.new_memory().cycle_escape
    assert not SingleLayerStudent(config="paper").new_memory().cycle_escape


def test_best_hm_code_is_sparse_paper_hm_is_not(real_demos):
    """As printed the HM area stays dense and uniform; the best options make it sparse."""
    Z, ch = real_demos
    stats = {}
    for config in ("paper", "best"):
        m = HMAreaStudent(config=config, seed=0, total_steps=8000).fit((Z[:8000], ch[:8000]))
        r = m.hm_activation(Z[-1000:, :96], Z[-1000:, 96:100])
        stats[config] = (r.max(axis=1).mean(), (r > 0.5).sum(axis=1).mean())
    assert stats["paper"][0] < 0.1 and stats["paper"][1] == 0          # nothing fires
    assert stats["best"][0] > 0.5 and 0 < stats["best"][1] < 50        # a few units fire


def test_delta_rule_breaks_the_symmetric_collapse(real_demos):
    """From tiny uniform weights every HM unit starts alike; with Eq. (2) read as moving W^bu
    toward the dream they stay alike (all near the floor 1/(1+n) for every input), with the
    wake-sleep delta rule (the hierarchical paper reading) they specialise."""
    Z, ch = real_demos
    peak = {}
    n = 50_000
    Z2, ch2 = np.concatenate([Z, Z]), np.concatenate([ch, ch])
    for rule, sigma in (("toward", 1.0), ("delta", 2.0)):
        m = HMAreaStudent(seed=0, total_steps=n, eq2_rule=rule, sigma_sleep=sigma).fit(
            (Z2[:n], ch2[:n]))
        r = m.hm_activation(Z[-2000:, :96], Z[-2000:, 96:100])
        peak[rule] = float(r.max(axis=1).mean())
    # toward: every unit near 1/(1+n) for every input; delta: some units stand out
    assert peak["toward"] < 0.05 and peak["delta"] > 0.12, peak
    assert HierarchicalStudent().eq2_rule == "delta" and HierarchicalStudent(config="best").eq2_rule == "toward"


def test_hm_data_initialisation(real_demos):
    Z, ch = real_demos
    m = HMAreaStudent(seed=0, total_steps=1000, init_bu_from_data=True, init_td_from_data=True,
                      grid_shape=(8, 8))
    m._ensure_init()
    m._init_hm_from_data(Z[:5000, :100])
    np.testing.assert_allclose(np.linalg.norm(m.w_bu_, axis=1), 1.0, rtol=1e-5)
    # every W^td column is one of the inputs, its W^bu row the same at unit length
    j = 5
    col = m.w_td_[:, j]
    assert np.min(np.abs(Z[:5000, :100] - col[None]).sum(axis=1)) < 1e-5
    np.testing.assert_allclose(m.w_bu_[j], col / np.linalg.norm(col), rtol=1e-5)
