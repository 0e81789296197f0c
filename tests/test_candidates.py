"""Several single layers and the student's choice among them (``candidates``, issue 16).

With ``candidates`` = K the single-layer model learns K layers on the same blocks (layer 0
from its own generator, layer k as a model seeded ``seed + CANDIDATE_SEED_STEP * k``) and,
once its ``total_steps`` are learned, keeps the layer with the highest mean network-only
success in its own practice (``practice_success`` on the validation seed).  These tests
check that layer 0 is what one layer learns and layer k the model of seed + 1000 k, that the
kept layer is the best one by practice computed alone, that a restart or a save changes
nothing, that old files load as one layer and that bad files are refused in one line.
"""
import json
from pathlib import Path

import numpy as np
import pytest

from mirrorbot_student import models as Mo
from mirrorbot_student.models import CANDIDATE_SEED_STEP, SingleLayerStudent, load_model
from mirrorbot_student.online import StreamLearner
from mirrorbot_student.practice import VALIDATION_SEED_OFFSET, practice_success
from mirrorbot_student.training import learn_stream

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "bags" / "weights" / "single.npz"
# three layers (best's five are the same mechanism, and two layers more would only cost time)
SMALL = dict(config="best", total_steps=3000, grid_shape=(8, 12), init_block=1000,
             candidate_validation_episodes=2, candidates=3, candidate_start="first",
             candidate_readout="kept")


@pytest.fixture(scope="module")
def stream():
    from mirrorbot_teacher.sequencer import demonstrations
    return Mo.encode_demos(demonstrations(3000, seed=8))


def _layers_in_draw_order(m, name="w_td_"):
    """The model's layers' ``name`` in draw order."""
    return [getattr(layer, name) for layer in m.layers_in_draw_order()]


def test_layer_zero_is_one_layer_and_layer_k_the_model_of_seed_plus_1000k(stream):
    three = SingleLayerStudent(**SMALL, seed=2)
    learn_stream(three, *stream, block=500)
    assert three.params["candidates"] == 3 and three.candidate_choice() is not None
    best = SingleLayerStudent(config="best").params                         # best's own
    assert (best["candidates"], best["candidate_start"], best["candidate_readout"]) == \
        (5, "staggered", "union")
    for k in range(3):
        alone = SingleLayerStudent(**{**SMALL, "candidates": 1}, seed=2 + CANDIDATE_SEED_STEP * k)
        learn_stream(alone, *stream, block=500)
        assert alone.candidate_choice() is None
        for name in ("w_bu_", "w_td_"):
            assert np.array_equal(_layers_in_draw_order(three, name)[k], getattr(alone, name))
    layers = _layers_in_draw_order(three)
    assert not np.allclose(layers[1], layers[0], atol=1e-3)


def _with_layers(source, layers, episodes=10):
    """A model with ``source``'s hyperparameters and the layers (W^bu, W^td) ``layers``."""
    m = SingleLayerStudent(**{**source.get_params(), "candidates": len(layers),
                              "candidate_validation_episodes": episodes})
    m._initialise()
    m.w_bu_, m.w_td_ = (a.copy() for a in layers[0])
    if len(layers) > 1:
        m.candidates_w_bu_ = np.stack([w_bu for w_bu, _ in layers[1:]])
        m.candidates_w_td_ = np.stack([w_td for _, w_td in layers[1:]])
    for layer in (m, *m.candidates_):
        layer.n_steps_seen_ = m.total_steps
    return m


def _shuffled(good):
    """A layer that has lost its actions: the units' motor parts shuffled among them."""
    w_td = good.w_td_.copy()
    w_td[Mo.M] = w_td[Mo.M][:, np.random.default_rng(0).permutation(w_td.shape[1])]
    return good.w_bu_, w_td


def test_the_kept_layer_is_the_best_by_practice_computed_alone():
    good = load_model(SHIPPED)
    bad, kept = _shuffled(good), (good.w_bu_, good.w_td_)
    m = _with_layers(good, [bad, kept, kept])           # draws 0 (bad), 1 and 2 (the same)
    m._choose_candidate()
    seed = VALIDATION_SEED_OFFSET + good.seed
    alone = [practice_success(_with_layers(good, [lay]), Mo.WORDS, 10, seed)
             for lay in (bad, kept, kept)]
    np.testing.assert_array_equal(m.candidate_validation_, np.stack(alone))
    assert alone[1].mean() > alone[0].mean() + 0.3      # the shuffled layer is plainly worse
    choice = m.candidate_choice()
    assert choice["draw"] == 1                          # the better; on a tie the earlier draw
    assert m.choices() == {"candidate_choice": choice}
    assert np.array_equal(m.w_td_, good.w_td_)
    assert np.array_equal(m.candidates_w_td_[0], bad[1])    # the others in draw order
    assert np.array_equal(m.candidates_w_td_[1], good.w_td_)
    assert choice["validation_seed"] == seed and choice["episodes"] == 10
    v, lang = np.zeros((1, Mo.VISION_SIZE), np.float32), np.zeros((1, 80), np.float32)
    np.testing.assert_array_equal(m.perform(v, lang), good.perform(v, lang))


def test_a_restart_mid_training_and_the_save_after_the_choice_change_nothing(stream, tmp_path):
    straight = SingleLayerStudent(**SMALL, seed=4)
    learn_stream(straight, *stream, block=500)
    first = SingleLayerStudent(**SMALL, seed=4)
    learner = StreamLearner(first, block=500)
    Z, ch = stream
    learner.add_encoded(Z[:2000], ch[:2000])
    assert learner.learned == 2000 and first.candidate_choice() is None
    first.save(tmp_path / "mid.npz")
    resumed = load_model(tmp_path / "mid.npz")
    learn_stream(resumed, Z[2000:], ch[2000:], block=500)
    resumed.save(tmp_path / "end.npz")
    again = load_model(tmp_path / "end.npz")
    for name in SingleLayerStudent.ARRAYS:
        assert np.array_equal(getattr(straight, name), getattr(again, name)), name
    assert again.candidate_choice() == straight.candidate_choice() is not None
    assert [g.bit_generator.state for g in again._other_generators()] == \
        [g.bit_generator.state for g in straight._other_generators()]


def test_a_file_from_before_the_option_loads_as_one_layer():
    m = load_model(SHIPPED)                             # trained before candidates existed
    assert m.params["candidates"] == 1
    assert m.candidates_w_bu_.shape == (0, *m.w_bu_.shape)
    assert m.candidate_choice() is None and m.choices() == {}


def _edited(path, tmp_path, edit):
    with np.load(path) as f:
        data = {k: f[k] for k in f.files}
    meta = json.loads(str(data.pop("meta")))
    edit(meta)
    np.savez(tmp_path / "edited.npz", meta=np.array(json.dumps(meta)), **data)
    with pytest.raises(ValueError) as exc:
        load_model(tmp_path / "edited.npz")
    assert "\n" not in str(exc.value)
    return str(exc.value)


def test_a_bad_number_of_layers_is_refused_in_one_line(tmp_path):
    with pytest.raises(ValueError) as exc:
        SingleLayerStudent(candidates=0)._initialise()
    assert "candidates" in str(exc.value) and "\n" not in str(exc.value)
    shipped = load_model(SHIPPED)
    kept = (shipped.w_bu_, shipped.w_td_)
    path = _with_layers(shipped, [kept, kept]).save(tmp_path / "two.npz")
    msg = _edited(path, tmp_path, lambda meta: meta["params"].update(candidates=3))
    assert "candidates_w_bu_" in msg and "(1, " in msg  # the file holds one other layer, not two
    msg = _edited(path, tmp_path, lambda meta: meta.update(other_rng_states=[]))
    assert "other_rng_states" in msg and "need 1" in msg


def test_the_choice_practises_the_words_the_model_was_taught():
    from mirrorbot_student.codes import language_code
    shipped = load_model(SHIPPED)
    kept = (shipped.w_bu_, shipped.w_td_)
    m = _with_layers(shipped, [kept, kept], episodes=2)
    m.training_ = {"vocabulary": {"words": {"go": ["go", "run"], "pick": ["fetch"],
                                            "lift": ["lift"]}}}
    said = set()

    def listening(model):
        perform = model.perform

        def heard(vision, language):
            said.update(bytes(np.asarray(row, np.float32).tobytes()) for row in language)
            return perform(vision, language)
        model.perform = heard
    for layer in (m, *m.candidates_):
        listening(layer)
    m._choose_candidate()
    codes = {w: np.asarray(language_code(w), np.float32).tobytes()
             for w in ("go", "run", "fetch", "lift", "pick")}
    assert said == {codes[w] for w in ("go", "run", "fetch", "lift")}   # never 'pick'


# candidate_start="staggered": layer k starts at stream step k * init_block (here 1000)
STAGGERED = dict(SMALL, candidate_start="staggered")


def test_staggered_layer_k_is_the_one_layer_model_of_the_stream_from_step_k_init_block(stream):
    """Layer k is what a one-layer model seeded seed + 1000 k learns on the stream from step
    1000 k, over the total_steps left: its units come from the 1000 steps there."""
    Z, ch = stream
    three = SingleLayerStudent(**STAGGERED, seed=2)
    assert three.leading_blocks(500) == (1000, 1000, 1000)   # each layer's start a block
    learn_stream(three, Z, ch, block=500)
    assert three.candidate_choice() is not None
    assert three.training_["init_from_data"].startswith("each layer's units drawn from its own")
    for k in range(3):
        alone = SingleLayerStudent(**{**SMALL, "candidates": 1, "total_steps": 3000 - 1000 * k},
                                   seed=2 + CANDIDATE_SEED_STEP * k)
        learn_stream(alone, Z[1000 * k:], ch[1000 * k:], block=500)
        for name in ("w_bu_", "w_td_"):
            assert np.array_equal(_layers_in_draw_order(three, name)[k], getattr(alone, name))
    # and not what the layers learn all from step 0
    first = SingleLayerStudent(**SMALL, seed=2)
    learn_stream(first, Z, ch, block=500)
    assert not np.array_equal(_layers_in_draw_order(three)[2], _layers_in_draw_order(first)[2])


def test_staggered_online_offline_and_a_restart_agree(stream, tmp_path):
    """The learner fed step by step, fit, and a save and load after the first block end alike."""
    Z, ch = stream
    kw = dict(STAGGERED, init_block=500)           # the leading blocks: 3 x 500 steps
    offline = SingleLayerStudent(**kw, seed=4).fit((Z, ch))
    first = SingleLayerStudent(**kw, seed=4)
    learner = StreamLearner(first, block=250)
    assert learner.init_block == 500 and learner._leading_ends == (500, 1000, 1500)
    for t in range(2000):                           # one step at a time, as a live student
        learner.add_encoded(Z[t:t + 1], ch[t:t + 1])
    assert learner.learned == 2000 and first.candidates_[1].n_steps_seen_ == 1000
    first.save(tmp_path / "mid.npz")
    resumed = load_model(tmp_path / "mid.npz")
    assert resumed.candidates_[1].n_steps_seen_ == 1000     # layer 2 from step 1000 on
    learn_stream(resumed, Z[2000:], ch[2000:], block=250)
    for name in SingleLayerStudent.ARRAYS:
        assert np.array_equal(getattr(offline, name), getattr(resumed, name)), name
    assert resumed.candidate_choice() == offline.candidate_choice() is not None


def test_staggered_layers_start_from_init_block_steps_in_fit_with_one_long_chunk(stream):
    """An explicit chunk holds several layers' starts; each layer still draws its units from
    its own init_block steps, so the weights are those of the learner's cut."""
    cut = SingleLayerStudent(**STAGGERED, seed=2).fit(stream)
    one_chunk = SingleLayerStudent(**STAGGERED, seed=2).fit(stream, chunk=3000)
    for name in SingleLayerStudent.ARRAYS:
        assert np.array_equal(getattr(cut, name), getattr(one_chunk, name)), name


def test_a_run_too_short_for_the_last_start_starts_every_layer_at_step_zero(stream):
    """Shorter starts would hold fewer steps than units: the layers share the first block."""
    Z, ch = stream
    kw = {**STAGGERED, "total_steps": 2000}          # layer 2 would start at step 2000
    short = SingleLayerStudent(**kw, seed=2)
    assert short.leading_blocks(500) == (1000,) and short.candidate_offset(2) == 0
    learn_stream(short, Z[:2000], ch[:2000], block=500)
    first = SingleLayerStudent(**{**kw, "candidate_start": "first"}, seed=2)
    learn_stream(first, Z[:2000], ch[:2000], block=500)
    for name in SingleLayerStudent.ARRAYS:
        assert np.array_equal(getattr(short, name), getattr(first, name)), name
    assert short.training_["init_from_data"] == first.training_["init_from_data"]


# candidate_readout="union": every layer's units answer, the nearest over all layers wins
def _states(n=200, seed=3):
    from mirrorbot_teacher.sequencer import demonstrations
    Z, _ = Mo.encode_demos(demonstrations(n, seed=seed))
    return Z


def _moved(good):
    """The shuffled layer with its units moved a little (so either layer is nearer somewhere)."""
    w_bu, w_td = _shuffled(good)
    noise = np.random.default_rng(1).normal(0.0, 0.05, w_td.shape).astype(np.float32)
    return w_bu, np.maximum(w_td + noise, 0.0)


def test_union_answers_with_the_nearest_unit_of_all_layers():
    good = load_model(SHIPPED)
    bad, kept = _moved(good), (good.w_bu_, good.w_td_)
    Z = _states()
    lang = Z[:, Mo.L]
    for order in ([bad, kept], [kept, bad]):
        m = _with_layers(good, order)
        m.set_params(candidate_readout="union")
        union = m.perform(Z[:, Mo.V], lang)
        # by hand: each layer alone, and its winner's distance on vision + language
        alone = [_with_layers(good, [lay]) for lay in order]
        z, mask = alone[0]._input(Z[:, Mo.V], None, lang, n=len(Z))
        d = np.stack([a._distances(z, mask).min(axis=1) for a in alone])     # (2, N)
        layer = np.argmin(d, axis=0)
        outs = np.stack([a.perform(Z[:, Mo.V], lang) for a in alone])
        np.testing.assert_array_equal(union, outs[layer, np.arange(len(Z))])
        assert 0 < layer.mean() < 1                 # both layers answer somewhere
        np.testing.assert_array_equal(m.answering_draw(Z[:, Mo.V], None, lang), layer)
        # recognition likewise, on vision + motor (language omitted)
        z, mask = alone[0]._input(Z[:, Mo.V], Z[:, Mo.M], None, n=len(Z))
        layer = np.argmin(np.stack([a._distances(z, mask).min(axis=1) for a in alone]), axis=0)
        words = np.stack([a.recognise(Z[:, Mo.V], Z[:, Mo.M]) for a in alone])
        np.testing.assert_array_equal(m.recognise(Z[:, Mo.V], Z[:, Mo.M]),
                                      words[layer, np.arange(len(Z))])
        m.set_params(candidate_readout="kept")      # the kept layer alone, as before
        np.testing.assert_array_equal(m.perform(Z[:, Mo.V], lang), outs[0])
        assert not m.answering_draw(Z[:, Mo.V], None, lang).any()


def test_union_of_a_layer_and_its_copy_is_the_layer():
    good = load_model(SHIPPED)
    kept = (good.w_bu_, good.w_td_)
    m = _with_layers(good, [kept, kept, kept])
    m.set_params(candidate_readout="union")
    Z = _states()
    np.testing.assert_array_equal(m.perform(Z[:, Mo.V], Z[:, Mo.L]),
                                  good.perform(Z[:, Mo.V], Z[:, Mo.L]))


def test_union_learns_and_chooses_as_kept_and_its_layers_practise_alone(stream):
    """The read-out changes no weight, no draw and no practice figure; only the answers."""
    kept = SingleLayerStudent(**STAGGERED, seed=5)
    union = SingleLayerStudent(**{**STAGGERED, "candidate_readout": "union"}, seed=5)
    learn_stream(kept, *stream, block=500)
    learn_stream(union, *stream, block=500)
    for name in SingleLayerStudent.ARRAYS:
        assert np.array_equal(getattr(kept, name), getattr(union, name)), name
    assert union.candidate_choice() == kept.candidate_choice() is not None
    Z = _states()
    a, b = (m.perform(Z[:, Mo.V], Z[:, Mo.L]) for m in (kept, union))
    assert not np.array_equal(a, b)
    # the hidden activation is the kept layer's map either way (the figures and analysis)
    np.testing.assert_array_equal(kept.hidden_activation(Z[:, Mo.V], Z[:, Mo.M]),
                                  union.hidden_activation(Z[:, Mo.V], Z[:, Mo.M]))


def test_union_leaves_out_a_staggered_layer_before_its_start(stream):
    Z, ch = stream
    m = SingleLayerStudent(**{**STAGGERED, "candidate_readout": "union"}, seed=6)
    learner = StreamLearner(m, block=500)
    learner.add_encoded(Z[:2000], ch[:2000])        # layer 2 starts at step 2000
    assert learner.learned == 2000 and [c.n_steps_seen_ for c in m.candidates_] == [1000, 0]
    assert m._answering_layers() == [m, m.candidates_[0]]
    alone = SingleLayerStudent(**{**SMALL, "candidates": 1, "candidate_readout": "union"})
    learn_stream(alone, Z[:1000], ch[:1000], block=500)
    assert alone._answering_layers() == [alone]     # one layer: the union is the layer


def test_candidate_readout_is_an_inference_option_and_old_files_read_the_kept_layer(tmp_path):
    from mirrorbot_student.evaluate import apply_inference_options
    shipped = load_model(SHIPPED)                   # saved before the option existed
    assert shipped.params["candidate_readout"] == "kept"
    kept = (shipped.w_bu_, shipped.w_td_)
    path = _with_layers(shipped, [kept, _shuffled(shipped)]).save(tmp_path / "two.npz")
    m = load_model(path)
    apply_inference_options(m, {"candidate_readout": "union"})
    assert m.params["candidate_readout"] == "union" and len(m._answering_layers()) == 2
    with pytest.raises(ValueError) as exc:
        apply_inference_options(m, {"candidate_readout": "all"})
    assert "candidate_readout" in str(exc.value) and "\n" not in str(exc.value)
