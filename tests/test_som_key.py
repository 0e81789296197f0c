"""The SOM keys of the hierarchical model (``som_key``, issue 16).

Each SOM unit's key is the mean motor-omitted HM code of the fine-phase inputs it won; with
``som_key`` the performance winner is matched on the keys instead of the units' HM weights.
"""
import json

import numpy as np
import pytest

from mirrorbot_student import models as Mo
from mirrorbot_student.evaluate import apply_inference_options
from mirrorbot_student.models import HierarchicalStudent, LEGACY_ARRAYS, SOMArea, load_model
from mirrorbot_teacher.sequencer import demonstrations

#: the kept map answers alone (the union of the maps: test_som_stagger.py)
SMALL = dict(config="best", total_steps=1200, grid_shape=(8, 8), som_grid=(5, 5),
             som_validation_episodes=2, som_readout="kept")


@pytest.fixture(scope="module")
def demos():
    return demonstrations(1500, seed=3)


def test_keys_are_the_mean_motor_omitted_code_of_each_units_fine_phase_wins(demos, monkeypatch):
    model = HierarchicalStudent(**{**SMALL, "som_maps": 1})   # the SOM rule's calls: one map's
    won = []
    kernels = Mo.get_kernels(model.backend)
    real = kernels.train_som

    def recording(*args):
        out = real(*args)
        won.append(out.copy())
        return out
    monkeypatch.setattr(kernels, "train_som", recording)
    model.fit(demos, chunk=500)
    won = np.concatenate(won)
    Z, _ = Mo.encode_demos(demos)
    Z = Z[:model.som_total_steps]
    fine = np.arange(len(Z)) >= model.params["som_coarse_fraction"] * model.som_total_steps
    r = model.hm_activation(Z[fine][:, Mo.V]).astype(np.float64)
    K, H = model.som_key_sum_.shape
    want_sum, want_n = np.zeros((K, H)), np.bincount(won[fine], minlength=K)
    np.add.at(want_sum, won[fine], r)
    np.testing.assert_array_equal(model.som_key_count_, want_n)
    np.testing.assert_allclose(model.som_key_sum_, want_sum, rtol=1e-4, atol=1e-5)
    assert model.som_key_count_.sum() == fine.sum() > 0


def test_keys_do_not_depend_on_how_the_som_steps_are_cut_into_blocks(demos):
    # (beyond the last bits: the HM codes of a block are one BLAS product, as for the weights)
    Z, ch = Mo.encode_demos(demos)
    models = []
    for block in (300, 400):
        m = HierarchicalStudent(**SMALL)
        m.learn_block(Z[:1200], ch[:1200])                    # the HM area, one block
        for s in range(0, 1200, block):
            m.learn_block(Z[s:s + block], ch[s:s + block])    # the SOM, in blocks
        models.append(m)
    a, b = models
    assert a.n_steps_seen_ == b.n_steps_seen_ == 2400
    np.testing.assert_array_equal(a.som_key_count_, b.som_key_count_)
    for k in ("w_som_", "som_key_sum_"):
        np.testing.assert_allclose(getattr(a, k), getattr(b, k), rtol=1e-5, atol=1e-6, err_msg=k)
    assert a.som_key_count_.sum() == 240                      # the fine phase: the last 20 %


def _two_unit_som(som_key):
    params = dict(HierarchicalStudent.BEST, som_grid=(1, 2), som_language_weight=1.0,
                  som_mask_omitted=True, som_key=som_key, som_init=0.0)
    som = SOMArea(params)
    som.init_weights(np.random.default_rng(0), 2)
    som.w_som_[:, Mo.LANGUAGE_SIZE:] = [[1.0, 0.0], [0.0, 1.0]]   # HM weights
    som.key_sum_[:] = [[0.0, 3.0], [2.0, 0.0]]                    # keys: the other way round
    som.key_count_[:] = [3.0, 2.0]
    return som


def test_a_keyed_winner_matches_the_keys_and_an_unkeyed_one_the_weights():
    som = _two_unit_som(True)
    lang, r = np.zeros((1, Mo.LANGUAGE_SIZE), np.float32), np.array([[0.9, 0.1]], np.float32)
    assert som.winner(lang, r, "both")[0] == 0                # nearest HM weights: unit 0
    assert som.winner(lang, r, "both", keyed=True)[0] == 1    # nearest key [1, 0]: unit 1
    np.testing.assert_array_equal(som.keys(), [[0.0, 1.0], [1.0, 0.0]])


def test_a_unit_that_won_nothing_is_keyed_by_its_weights():
    som = _two_unit_som(True)
    som.key_count_[1] = 0
    np.testing.assert_array_equal(som.keys(), [[0.0, 1.0], [0.0, 1.0]])


def test_som_key_changes_only_the_performance_read_out(demos):
    m = HierarchicalStudent(**SMALL).fit(demos, chunk=500)
    Z, _ = Mo.encode_demos(demos)
    v, mo, la = Z[:300, :96], Z[:300, 96:100], Z[:300, 100:]
    keyed = m.perform(v, la), m.recognise(v, mo)
    apply_inference_options(m, {"som_key": False})
    plain = m.perform(v, la), m.recognise(v, mo)
    np.testing.assert_array_equal(keyed[1], plain[1])          # recognition: motor present
    r = m.hm_activation(v)
    k = m.som_area_.winner(la, r, "both", keyed=True)
    np.testing.assert_array_equal(keyed[0], m.hm_area_.motor(m.som_area_.hm_pattern(k)))
    with pytest.raises(ValueError, match="expected true or false"):
        apply_inference_options(m, {"som_key": 1})


def test_a_file_without_keys_loads_with_the_weights_read_out(demos, tmp_path):
    m = HierarchicalStudent(**SMALL).fit(demos, chunk=500)
    with np.load(m.save(tmp_path / "new.npz")) as f:
        data = {k: f[k] for k in f.files}
    meta = json.loads(str(data.pop("meta")))
    for k in ("som_key_sum_", "som_key_count_"):
        assert k in LEGACY_ARRAYS
        del data[k]
    del meta["params"]["som_key"]
    meta["checksum"] = Mo._checksum(data)          # as the file was written then
    np.savez(tmp_path / "old.npz", meta=np.array(json.dumps(meta)), **data)
    old = load_model(tmp_path / "old.npz")
    assert old.params["som_key"] is False and old.som_key_count_.sum() == 0
    np.testing.assert_array_equal(old.w_som_, m.w_som_)


def test_the_keyed_weights_follow_learning_and_replaced_arrays(demos):
    Z, ch = Mo.encode_demos(demos)
    m = HierarchicalStudent(**SMALL)
    m.learn_block(Z[:1200], ch[:1200])
    m.learn_block(Z[:900], ch[:900])                          # the SOM, before its fine phase
    som = m.som_area_

    def fresh():
        return np.concatenate([som.w_som_[:, :Mo.LANGUAGE_SIZE], som.keys()], axis=1)
    before = som._keyed_weights()
    np.testing.assert_array_equal(before, fresh())
    assert som.key_count_.sum() == 0
    m.learn_block(Z[900:1200], ch[900:1200])                  # the fine phase: keys learned
    assert som.key_count_.sum() == 240
    after = som._keyed_weights()
    np.testing.assert_array_equal(after, fresh())
    assert not np.array_equal(after, before)
    m.som_key_count_ = np.zeros_like(m.som_key_count_)        # replaced, as loading does
    np.testing.assert_array_equal(som._keyed_weights(), fresh())
