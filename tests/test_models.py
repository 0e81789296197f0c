"""The student models: shapes, schedules, determinism, persistence, a short real training run."""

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


# a short practice for the choice among five layers (single `best`) and among three SOM maps
# (hierarchical `best`): these tests are not about it
SMALL = dict(grid_shape=(4, 6), candidate_validation_episodes=3)
SMALL_H = dict(grid_shape=(6, 6), som_grid=(4, 4), som_validation_episodes=3)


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
    assert (
        h.som_grid == (24, 24) and h.som_alpha == 0.01 and tuple(h.som_sigma) == (12.0, 0.1, 0.01)
    )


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
    monkeypatch.setattr(Mo._ref_kernels, "train_single", fake)
    Z, _ = synthetic(4)
    m.learn_block(Z, np.array([False, True, False, True]))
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
        # som_validation_ / candidate_validation_ are the choices' records (-1: no practice
        # yet), not weights
        assert k.endswith("_validation_") or np.all(getattr(a, k) >= 0)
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
    a = SingleLayerStudent(seed=1, total_steps=40, backend="reference", **SMALL).fit(
        (Z, ch), chunk=40
    )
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
        m = SingleLayerStudent(eq2_sign=sign, seed=0, total_steps=28_000).fit(
            (Z[:28_000], ch[:28_000])
        )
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


@pytest.mark.parametrize("field,value,expect", [
    ("n_steps_seen", -5, "metadata 'n_steps_seen' is -5, expected an int >= 0"),
    ("n_steps_seen", "abc", "metadata 'n_steps_seen' is 'abc', expected an int >= 0"),
    ("n_steps_seen", True, "metadata 'n_steps_seen' is True, expected an int >= 0"),
    ("params", [1, 2], "metadata 'params' is list, expected an object of hyperparameters"),
    ("training", "x", "metadata 'training' is str, expected an object"),
])
def test_edited_metadata_is_refused_in_one_line(tmp_path, field, value, expect):
    """The checksum covers the arrays; an edited metadata field is caught by its type."""
    Z, ch = synthetic(60)
    p = SingleLayerStudent(total_steps=60, **SMALL).fit((Z, ch)).save(tmp_path / "w.npz")
    bad = tmp_path / "bad.npz"
    _rewrite(p, bad, edit_meta=lambda m: m.update({field: value}))
    with pytest.raises(ValueError) as e:
        load_model(bad)
    assert str(e.value) == f"{bad}: {expect}"


def test_short_real_training_beats_chance(real_demos):
    """A short run on the real teacher loop recognises and acts clearly above chance."""
    from mirrorbot_student.evaluate import evaluate_recognition, _episode_ids
    from mirrorbot_teacher.sequencer import demonstrations
    m = SingleLayerStudent(config="best", seed=0, total_steps=30_000,
                           candidate_validation_episodes=20).fit(real_demos)   # short practice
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


def test_dot_present_winner_takes_each_row_at_unit_length_over_the_present_parts():
    """winner_rule='dot_present': a row that spends its length on the omitted motor part is
    not beaten by one that merely spends less there; with every part present it is 'dot'."""
    Z, ch = synthetic(50)
    m = SingleLayerStudent(grid_shape=(1, 2), total_steps=50).fit((Z, ch))
    v = np.zeros(180, np.float32)
    v[0] = 1.0                                  # a vision input, motor and language omitted
    a = np.zeros(180, np.float32)
    a[0], a[96] = 0.6, 0.8                      # unit 0: exactly that vision, and motor
    b = np.zeros(180, np.float32)
    b[0], b[1] = 0.7, 0.714                     # unit 1: a mix of vision units, no motor
    m.w_bu_[:] = np.stack([a, b / np.linalg.norm(b)])
    mask = np.zeros(180, np.float32)
    mask[:96] = 1.0
    assert m._winners(v[None, :], mask)[0] == 1                  # dot: 0.6 < 0.70
    m.set_params(winner_rule="dot_present")
    assert m._winners(v[None, :], mask)[0] == 0                  # present parts: 1.0 > 0.70
    full = np.ones(180, np.float32)
    zs = Z[:20] * full
    m.set_params(winner_rule="dot")
    k_dot = m._winners(zs, full)
    m.set_params(winner_rule="dot_present")
    np.testing.assert_array_equal(m._winners(zs, full), k_dot)


def test_no_turn_reversal_continues_the_previous_turn():
    m = np.array([0.1, 0.0, 0.2, 0.5], np.float32)          # strongest: turn left (3)
    assert Mo._choose(m, None, True) == 3
    assert Mo._choose(m, 2, False) == 3
    assert Mo._choose(m, 2, True) == 2  # would undo a right turn: keep turning right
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


def test_sampled_readout_draws_each_unit_in_proportion_to_its_activation():
    """``motor_readout="sample"``: a unit at twice another's activation is drawn twice as
    often, a unit at or below zero never, and the same seed draws the same."""
    v = np.zeros(96, np.float32)
    motor = np.array([0.6, -0.2, 0.3, 0.1])                 # p = 0.6, 0, 0.3, 0.1
    mem = Mo.ActionMemory(motor_readout="sample", seed=3)
    n = 20000
    counts = np.bincount([mem.choose(motor, v) for _ in range(n)], minlength=4) / n
    assert counts[1] == 0.0
    np.testing.assert_allclose(counts, [0.6, 0.0, 0.3, 0.1], atol=0.015)   # ~4 sigma
    draws = [[Mo.ActionMemory(motor_readout="sample", seed=k) for _ in range(2)]
             for k in (3, 4)]
    seqs = [[[mem.choose(motor, v) for _ in range(50)] for mem in pair] for pair in draws]
    assert seqs[0][0] == seqs[0][1] and seqs[1][0] == seqs[1][1]   # same seed, same draws
    assert seqs[0][0] != seqs[1][0]                                 # another seed, others
    # no positive activation: the strongest unit, as argmax would
    assert Mo.ActionMemory(motor_readout="sample", seed=0).choose([-0.3, -0.1, -0.2, -0.5], v) == 1
    # the default read-out is the strongest unit every time
    assert {Mo.ActionMemory().choose(motor, v) for _ in range(20)} == {0}
    m = SingleLayerStudent(config="paper", motor_readout="sample")
    assert m.new_memory(5).rng_ is not None and SingleLayerStudent().new_memory().rng_ is None
    with pytest.raises(ValueError, match="motor_readout='softmax': expected 'argmax' or"):
        m.set_params(motor_readout="softmax")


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


# --------------------------------------------------------------------------- estimator API (issue
# 11)
ALL = [
    (SingleLayerStudent, SMALL), (HierarchicalStudent, SMALL_H),
    (HMAreaStudent, dict(grid_shape=(6, 6)))
]


@pytest.mark.parametrize("cls", [SingleLayerStudent, HierarchicalStudent, HMAreaStudent])
def test_init_lists_exactly_the_config_hyperparameters(cls):
    import inspect
    sig = inspect.signature(cls)
    kw = [n for n, q in sig.parameters.items() if q.kind is q.KEYWORD_ONLY]
    assert kw == list(cls.PAPER)                     # every PAPER name, in order, nothing else
    assert all(sig.parameters[n].default is Mo.CONFIG_DEFAULT for n in kw)
    assert [r.name for r in cls.CONSTRAINTS] == [*Mo.COMMON, *cls.PAPER]
    assert set(cls.BEST) <= set(cls.PAPER)
    for name in cls.PAPER:                           # the docstring documents every one
        assert f"\n    {name} : " in cls.__doc__, name
    best = cls(config="best")
    assert best.get_params() == {**Mo.COMMON, "config": "best",
                                 "total_steps": cls.TOTAL_STEPS["best"], **cls.PAPER, **cls.BEST}
    assert cls().total_steps == cls.TOTAL_STEPS["paper"] == 500_000   # the paper's length
    assert cls(config="best", total_steps=123).total_steps == 123      # a keyword beats it
    assert cls(config="best", recovery=0.0).recovery == 0.0    # a keyword beats the config
    copy = cls(**best.get_params())
    assert copy.get_params() == best.get_params() and dict(copy.params) == dict(best.params)


def test_single_best_trains_twice_the_paper_length_by_default():
    assert SingleLayerStudent(config="best").total_steps == 1_000_000
    assert HierarchicalStudent(config="best").total_steps == 500_000
    doc = "total_steps : an int >= 1, default 500000 ('best': 1000000)"
    assert doc in SingleLayerStudent.__doc__


def test_values_checked_when_training_starts_with_one_line_errors():
    m = SingleLayerStudent(eta=-1.0, **SMALL)       # sklearn style: __init__ only stores
    Z, ch = synthetic(20)
    with pytest.raises(ValueError) as e:
        m.fit((Z, ch))
    assert str(e.value) == ("SingleLayerStudent: eta=-1.0: expected a float > 0 "
                            "(Wake (top-down) rate eta of Eq. (1).)")
    with pytest.raises(
        ValueError, match=r"HierarchicalStudent: som_grid=\(4, 0\): expected 2 ints >= 1"
    ):
        HierarchicalStudent(som_grid=(4, 0)).learn_block(Z, ch)
    with pytest.raises(ValueError, match="decay_mode='sideways'"):
        HMAreaStudent(decay_mode="sideways").partial_fit(Z[0, :96], Z[0, 96:100], Z[0, 100:])
    with pytest.raises(ValueError, match="total_steps=0"):
        SingleLayerStudent(total_steps=0).learn_block(Z, ch)
    m = SingleLayerStudent(**SMALL).fit((Z, ch))
    with pytest.raises(ValueError, match="winner_rule='max'"):
        m.set_params(winner_rule="max")
    with pytest.raises(ValueError, match="cycle_escape=1: expected a bool"):
        m.params["cycle_escape"] = 1                 # the live view validates too
    with pytest.raises(ValueError, match="config only chooses"):
        m.set_params(config="best")
    with pytest.raises(ValueError, match="unknown hyperparameter 'sigma'"):
        m.set_params(sigma=1.0)
    assert m.set_params(winner_rule="reconstruction").params["winner_rule"] == "reconstruction"


def test_learn_block_is_the_public_online_path():
    Z, ch = synthetic(60)
    a = SingleLayerStudent(seed=1, total_steps=60, backend="reference", **SMALL)
    assert a.learn_block(Z[:25], ch[:25]) is a and a.n_steps_seen_ == 25      # initialises
    a.learn_block(Z[25:], ch[25:])
    b = SingleLayerStudent(seed=1, total_steps=60, backend="reference", **SMALL)
    for z, c in zip(Z, ch):
        b.partial_fit(z[:96], z[96:100], z[100:], c)
    np.testing.assert_allclose(a.w_td_, b.w_td_, atol=1e-6)
    np.testing.assert_allclose(a.w_bu_, b.w_bu_, atol=1e-6)
    with pytest.raises(ValueError, match=r"Z must have shape \(T, 180\)"):
        a.learn_block(Z[:, :100], ch)
    with pytest.raises(ValueError, match=r"motor_changed must have shape \(60,\)"):
        a.learn_block(Z, ch[:5])
    bad = Z.copy()
    bad[3, 7] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        a.learn_block(bad, ch)
    h = HierarchicalStudent(seed=1, total_steps=40, backend="reference", **SMALL_H)
    h.learn_block(Z, ch)                              # crosses from the HM into the SOM phase
    assert h.n_steps_seen_ == 60 and h.n_training_steps == 80 and h.som_total_steps == 40


def test_hierarchical_is_composed_of_an_hm_and_a_som_area():
    Z, ch = synthetic(120)
    h = HierarchicalStudent(seed=0, total_steps=60, backend="reference", **SMALL_H).fit((Z, ch))
    assert not isinstance(h, HMAreaStudent)
    assert isinstance(h.hm_area_, Mo.HMArea) and isinstance(h.som_area_, Mo.SOMArea)
    assert h.w_bu_ is h.hm_area_.w_bu_ and h.w_som_ is h.som_area_.w_som_
    assert h.w_bu_.shape == (36, 100) and h.w_td_.shape == (100, 36) and h.hm_n_.shape == (2,)
    assert h.w_som_.shape == (16, 80 + 36)
    p = HMAreaStudent(seed=0, total_steps=60, backend="reference", grid_shape=(6, 6)).fit((Z, ch))
    assert type(p.hm_area_) is Mo.HMArea
    h.set_params(som_mask_omitted=True)               # the areas read the owner's hyperparameters
    assert h.som_area_.params["som_mask_omitted"] is True


@pytest.mark.parametrize("cls,kw,cut", [
    (SingleLayerStudent, dict(config="best", **SMALL), 3),
    (HierarchicalStudent, dict(config="best", **SMALL_H), 2),      # saved in the HM phase
    (HierarchicalStudent, dict(config="best", **SMALL_H), 5),      # saved in the SOM phase
    (HierarchicalStudent, dict(config="paper", **SMALL_H), 2),
    (HMAreaStudent, dict(config="best", grid_shape=(6, 6)), 1),    # adaptive n: not 'fresh' again
])
def test_saved_and_loaded_model_resumes_bit_identically(cls, kw, cut, tmp_path):
    Z, ch = synthetic(500, seed=4)
    blocks = [(Z[s:s + 70], ch[s:s + 70]) for s in range(0, len(Z), 70)]
    straight = cls(seed=7, total_steps=300, backend="reference", **kw)
    for b in blocks:
        straight.learn_block(*b)
    first = cls(seed=7, total_steps=300, backend="reference", **kw)
    for b in blocks[:cut]:
        first.learn_block(*b)
    resumed = load_model(first.save(tmp_path / "w.npz"))
    assert resumed.n_steps_seen_ == 70 * cut
    for b in blocks[cut:]:
        resumed.learn_block(*b)
    for k in cls.ARRAYS:
        np.testing.assert_array_equal(getattr(resumed, k), getattr(straight, k), err_msg=k)
    assert resumed.n_steps_seen_ == straight.n_steps_seen_
    assert resumed.rng_.bit_generator.state == straight.rng_.bit_generator.state
    with np.load(tmp_path / "w.npz") as f:
        assert json.loads(str(f["meta"]))["rng_state"]["bit_generator"] == "PCG64"


def test_a_save_that_fails_midway_leaves_the_previous_file(tmp_path, monkeypatch):
    import io
    Z, ch = synthetic(120)
    m = SingleLayerStudent(total_steps=200, **SMALL).fit((Z[:100], ch[:100]))
    p = m.save(tmp_path / "w.npz")
    before = open(p, "rb").read()
    m.learn_block(Z[100:], ch[100:])
    real = np.savez

    def dies_halfway(f, **arrays):
        buf = io.BytesIO()
        real(buf, **arrays)
        f.write(buf.getvalue()[: len(buf.getvalue()) // 2])
        raise OSError("No space left on device")
    monkeypatch.setattr(np, "savez", dies_halfway)
    with pytest.raises(OSError, match="No space"):
        m.save(p)
    monkeypatch.setattr(np, "savez", real)
    assert open(p, "rb").read() == before
    assert os.listdir(tmp_path) == ["w.npz"]           # no temporary file left behind
    assert load_model(p).n_steps_seen_ == 100
    synced = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: synced.append(fd) or real_fsync(fd))
    m.save(p)
    assert len(synced) >= 2                            # the file, then its directory
    assert load_model(p).n_steps_seen_ == 120


def test_load_errors_are_one_plain_line(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(np.random.default_rng(0).bytes(3000))
    with pytest.raises(ValueError) as e:
        load_model(junk)
    assert str(e.value) == f"{junk}: not a MirrorBot weight file (not an .npz archive)"
    Z, ch = synthetic(50)
    p = SingleLayerStudent(total_steps=50, **SMALL).fit((Z, ch)).save(tmp_path / "w.npz")
    cut = tmp_path / "cut.npz"
    cut.write_bytes(open(p, "rb").read()[:5000])
    with pytest.raises(
        ValueError, match=r"cut.npz: not a readable MirrorBot weight file \(truncated"
    ) as e:
        load_model(cut)
    obj = tmp_path / "obj.npz"
    np.savez(obj, meta=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ValueError) as e2:
        load_model(obj)
    assert "pickle" not in str(e2.value) and "\n" not in str(e2.value) and "\n" not in str(e.value)
    with pytest.raises(FileNotFoundError):
        load_model(tmp_path / "missing.npz")


def test_docstring_examples():
    import doctest
    res = doctest.testmod(Mo, optionflags=doctest.ELLIPSIS)
    assert res.failed == 0 and res.attempted >= 12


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
    assert HierarchicalStudent().eq2_rule == "delta"
    assert HierarchicalStudent(config="best").eq2_rule == "toward"


def test_the_weights_say_which_kernels_learned_them_and_a_missing_fast_one_is_said(
        monkeypatch):
    """The reference and fast kernels agree to float rounding, not bit for bit: the weights
    record which learned them, and 'auto' without the fast kernels warns that it falls back."""
    import sys
    Z, ch = synthetic(200)
    kw = dict(seed=0, total_steps=200, grid_shape=(4, 6))
    assert SingleLayerStudent(backend="reference", **kw).fit((Z, ch)).training_["kernels"] \
        == ["reference"]
    fast = SingleLayerStudent(backend="auto", **kw).fit((Z, ch))
    assert fast.training_["kernels"] == ["fast"]
    import mirrorbot_student
    monkeypatch.setitem(sys.modules, "mirrorbot_student.kernels_fast", None)   # import fails
    monkeypatch.delattr(mirrorbot_student, "kernels_fast", raising=False)
    with pytest.warns(RuntimeWarning, match="uses the NumPy reference kernels"):
        assert Mo.get_kernels("auto") is Mo._ref_kernels
    with pytest.raises(ValueError, match="backend='fast' requested"):
        Mo.get_kernels("fast")


def test_hm_printed_sign_keeps_the_decay_a_decay():
    """eq2_sign='printed' in an HM area trains Eq. (2) with its printed sign and its decay
    still a decay (the kernels' "printed" form), not the single layer's negated eps, which
    would turn the decay into growth; with the delta rule, which has no printed sign, it is
    a one-line error."""
    from mirrorbot_student import kernels
    Z, ch = synthetic(300)
    kw = dict(seed=3, total_steps=300, grid_shape=(6, 6), backend="reference", eq2_rule="toward",
              init_bu=0.5)
    m = HMAreaStudent(eq2_sign="printed", **kw).fit((Z, ch))
    toward = HMAreaStudent(**kw).fit((Z, ch))
    by_hand = HMAreaStudent(**kw)
    by_hand._initialise()
    area = by_hand.hm_area_
    eta = Mo.rate_schedule(0, 300, 300, area.params["eta"], area.params["anneal_fraction"])
    eta = np.where(ch, eta * area.params["motor_boost"], eta).astype(np.float32)
    eps = Mo.rate_schedule(0, 300, 300, area.params["eps"], area.params["anneal_fraction"])
    centres = by_hand.rng_.integers(0, 36, 300).astype(np.int64)
    kernels.train_hm(area.w_bu_, area.w_td_, np.ascontiguousarray(Z[:, :100]), eta,
                     eps.astype(np.float32), centres, (6, 6), area.params["beta"],
                     area.params["n"], area.params["decay"], area.params["sigma_sleep"],
                     "printed")
    np.testing.assert_array_equal(m.w_bu_, area.w_bu_)
    assert np.abs(m.w_bu_ - toward.w_bu_).max() > 1e-3
    with pytest.raises(ValueError, match="eq2_sign='printed' is a sign of the 'toward' rule"):
        HMAreaStudent(eq2_sign="printed", eq2_rule="delta", seed=0, total_steps=10).fit((Z, ch))


def test_training_data_demonstrates_recovery_runs_of_the_models_length():
    from mirrorbot_student.training import DATA_SEED_OFFSET, training_data
    from mirrorbot_teacher.sequencer import demonstrations
    runs = training_data("single", 2000, 3, recovery=0.1, recovery_run=4.0)
    expected = demonstrations(2000, seed=DATA_SEED_OFFSET + 3, perturb=0.1, perturb_run=4.0)
    single = training_data("single", 2000, 3, recovery=0.1)
    np.testing.assert_array_equal(runs["pose"], expected["pose"])
    assert not np.array_equal(runs["pose"], single["pose"])
    m = SingleLayerStudent(config="best", recovery_run=4.0)
    assert m.params["recovery_run"] == 4.0 and SingleLayerStudent().params["recovery_run"] == 1.0
