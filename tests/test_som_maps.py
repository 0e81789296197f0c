"""Several SOM maps and the student's choice among them (``som_maps``, issue 16).

With ``som_maps`` = M the hierarchical model learns M SOM maps on the same blocks (map 0 from
its own generator, map k from ``default_rng(k)``) and, when the SOM schedule ends, keeps the
map with the highest mean network-only success in its own practice (``practice_success`` on
the validation seed).  These tests check that map 0 and the HM area are what one map learns,
that map k is ``retrain_som --som-seed k``'s, that the kept map is the best one by practice
computed independently, that a restart or a save changes nothing, and that old files load as
one map.
"""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from mirrorbot_student import models as Mo
from mirrorbot_student.models import HierarchicalStudent, load_model
from mirrorbot_student.online import StreamLearner
from mirrorbot_student.practice import VALIDATION_SEED_OFFSET, practice_success
from mirrorbot_student.training import learn_stream, train_one

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "bags" / "weights" / "hierarchical.npz"
SMALL = dict(config="best", total_steps=1200, grid_shape=(8, 8), som_grid=(5, 5),
             som_validation_episodes=2)


@pytest.fixture(scope="module")
def stream():
    from mirrorbot_teacher.sequencer import demonstrations
    return Mo.encode_demos(demonstrations(2400, seed=8))


def _maps_in_draw_order(m):
    """The model's maps' weights in draw order (undoing the choice's placement)."""
    others = list(m.som_others_w_)
    choice = m.som_map_choice()
    k = 0 if choice is None else choice["draw"]
    return others[:k] + [m.w_som_] + others[k:]


def test_map_zero_and_the_hm_area_are_what_one_map_learns(stream):
    one = HierarchicalStudent(**SMALL, som_maps=1, seed=2)
    three = HierarchicalStudent(**SMALL, seed=2)
    learn_stream(one, *stream, block=400)
    learn_stream(three, *stream, block=400)
    assert three.params["som_maps"] == 3 and three.som_others_w_.shape[0] == 2
    for name in ("w_bu_", "w_td_", "hm_n_"):
        assert np.array_equal(getattr(one, name), getattr(three, name)), name
    assert one.rng_.bit_generator.state == three.rng_.bit_generator.state
    maps = _maps_in_draw_order(three)
    assert np.array_equal(maps[0], one.w_som_)
    assert not np.allclose(maps[1], maps[0], atol=1e-3)
    assert one.som_map_choice() is None and three.som_map_choice() is not None


def test_map_k_is_retrain_soms_som_seed_k(tmp_path):
    sys.path.insert(0, str(ROOT / "scripts"))
    import retrain_som
    # the maps on the same blocks (som_stagger 0; staggered maps: test_som_stagger.py)
    small = {"som_grid": (6, 6), "som_sigma": (3.0, 0.1, 0.01), "grid_shape": (8, 8),
             "som_validation_episodes": 2, "som_stagger": 0.0}
    out = tmp_path / "h3.npz"
    train_one("hierarchical", "best", 3000, 3, out, overrides=small, progress=False)
    retrain_som.main(["--weights", str(out), "--out", str(tmp_path / "s2.npz"), "--set",
                      "som_maps=1", "--som-seed", "2"])
    three, probe = load_model(out), load_model(tmp_path / "s2.npz")
    assert np.array_equal(_maps_in_draw_order(three)[2], probe.w_som_)


def _with_maps(source, maps, episodes=10):
    """A model with ``source``'s HM area and the SOM maps ``maps`` (weights, keys), unchosen."""
    m = HierarchicalStudent(**{**source.get_params(), "som_maps": len(maps),
                               "som_validation_episodes": episodes})
    m._initialise()
    for name in ("w_bu_", "w_td_", "hm_n_"):
        setattr(m, name, getattr(source, name).copy())
    m.w_som_, m.som_key_sum_, m.som_key_count_ = (a.copy() for a in maps[0])
    if len(maps) > 1:
        m.som_others_w_, m.som_others_key_sum_, m.som_others_key_count_ = (
            np.stack([mp[i] for mp in maps[1:]]) for i in range(3))
    m.n_steps_seen_ = m.n_training_steps
    return m


def test_the_kept_map_is_the_best_by_practice_computed_alone():
    good = load_model(SHIPPED)
    keyed = (good.w_som_, good.som_key_sum_, good.som_key_count_)
    # a map that has lost its words: the units' language parts shuffled among them
    rng = np.random.default_rng(0)
    bad_w = good.w_som_.copy()
    bad_w[:, :Mo.LANGUAGE_SIZE] = bad_w[rng.permutation(len(bad_w)), :Mo.LANGUAGE_SIZE]
    bad = (bad_w, good.som_key_sum_, good.som_key_count_)
    m = _with_maps(good, [bad, keyed, keyed])           # draws 0 (bad), 1 and 2 (the same)
    m._choose_som_map()
    seed = VALIDATION_SEED_OFFSET + good.seed
    alone = [practice_success(_with_maps(good, [mp]), Mo.WORDS, 10, seed)
             for mp in (bad, keyed, keyed)]
    np.testing.assert_array_equal(m.som_validation_, np.stack(alone))
    assert alone[1].mean() > alone[0].mean() + 0.3      # the shuffled map is plainly worse
    choice = m.som_map_choice()
    assert choice["draw"] == 1                          # the better; on a tie the earlier draw
    assert np.array_equal(m.w_som_, good.w_som_)
    assert np.array_equal(m.som_others_w_[0], bad_w)    # the others in draw order
    assert np.array_equal(m.som_others_w_[1], good.w_som_)
    assert choice["validation_seed"] == seed and choice["episodes"] == 10


def test_a_restart_mid_som_and_the_save_after_the_choice_change_nothing(stream, tmp_path):
    straight = HierarchicalStudent(**SMALL, seed=4)
    learn_stream(straight, *stream, block=400)
    first = HierarchicalStudent(**SMALL, seed=4)
    learner = StreamLearner(first, block=400)
    Z, ch = stream
    learner.add_encoded(Z[:2000], ch[:2000])            # 1200 HM steps, 800 of the SOM's
    assert learner.learned == 2000 and first.som_map_choice() is None
    first.save(tmp_path / "mid.npz")
    resumed = load_model(tmp_path / "mid.npz")
    learn_stream(resumed, Z[2000:], ch[2000:], block=400)
    resumed.save(tmp_path / "end.npz")
    again = load_model(tmp_path / "end.npz")
    for name in HierarchicalStudent.ARRAYS:
        assert np.array_equal(getattr(straight, name), getattr(again, name)), name
    assert again.som_map_choice() == straight.som_map_choice() is not None
    v = Z[:50, :96]
    np.testing.assert_array_equal(again.perform(v, Z[:50, 100:]),
                                  straight.perform(v, Z[:50, 100:]))


def test_a_file_from_before_the_option_loads_as_one_map():
    m = load_model(SHIPPED)                             # trained before som_maps existed
    assert m.params["som_maps"] == 1
    assert m.som_others_w_.shape == (0, *m.w_som_.shape)
    assert m.som_map_choice() is None


def test_a_bad_number_of_maps_is_refused_in_one_line(tmp_path):
    with pytest.raises(ValueError) as exc:
        HierarchicalStudent(som_maps=0)._initialise()
    assert "som_maps" in str(exc.value) and "\n" not in str(exc.value)
    shipped = load_model(SHIPPED)
    keyed = (shipped.w_som_, shipped.som_key_sum_, shipped.som_key_count_)
    path = _with_maps(shipped, [keyed, keyed]).save(tmp_path / "two.npz")
    with np.load(path) as f:
        data = {k: f[k] for k in f.files}
    meta = json.loads(str(data.pop("meta")))
    meta["params"]["som_maps"] = 3                      # the file holds one other map, not two
    np.savez(tmp_path / "edited.npz", meta=np.array(json.dumps(meta)), **data)
    with pytest.raises(ValueError) as exc:
        load_model(tmp_path / "edited.npz")
    msg = str(exc.value)
    assert "som_others_w_" in msg and "(1, " in msg and "\n" not in msg


def test_practice_runs_the_evaluations_network_only_episodes():
    from mirrorbot_student.evaluate import eval_stream, evaluate_performance_network_only
    m = load_model(SHIPPED)
    demos = eval_stream(20, 5)
    Z, _ = Mo.encode_demos(demos)
    ev = evaluate_performance_network_only(m, demos, Z, 20, 5)
    got = practice_success(m, Mo.WORDS, 20, 5)
    # the same episodes; a batched product may round a near-tie apart (at most one episode)
    for w, s in zip(Mo.WORDS, got):
        assert abs(ev[w]["success_rate"] - float(s)) <= 1 / 20 + 1e-9, w


def test_the_choice_practises_the_words_the_model_was_taught():
    from mirrorbot_student.codes import language_code
    shipped = load_model(SHIPPED)
    keyed = (shipped.w_som_, shipped.som_key_sum_, shipped.som_key_count_)
    m = _with_maps(shipped, [keyed, keyed], episodes=2)
    m.training_ = {"vocabulary": {"words": {"go": ["go", "run"], "pick": ["fetch"],
                                            "lift": ["lift"]}}}
    said, perform = set(), m.perform

    def listening(vision, language):
        said.update(bytes(np.asarray(row, np.float32).tobytes()) for row in language)
        return perform(vision, language)
    m.perform = listening
    m._choose_som_map()
    codes = {w: np.asarray(language_code(w), np.float32).tobytes()
             for w in ("go", "run", "fetch", "lift", "pick")}
    assert said == {codes[w] for w in ("go", "run", "fetch", "lift")}   # never 'pick'
