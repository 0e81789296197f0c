"""Staggered SOM maps read out as one (``som_stagger``, ``som_readout``; issue 16).

Hierarchical `best` learns three SOM maps; learned on the same blocks they often came out as
one map up to a symmetry of the grid. With ``som_stagger`` = f map k starts at SOM step k f
``som_total_steps`` and learns its own schedule over the steps left; with
``som_readout="union"`` the nearest unit over every map that has started answers. These tests
check that map k is the one ``scripts/probe_som_orders.py`` learns from its start
(``learn_map`` on the stream from there), that a map answers only once it has started and never
while the maps practise one by one, that the union read-out is the nearest unit over the maps
(each map alone; ``probe_som_union`` reads files from before so) and drives the hidden
activation's HM pattern, that a restart between two maps' starts changes nothing, that a
stagger too wide is refused in one line and that files from before load with their maps
together, read out as kept.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

from mirrorbot_student import models as Mo
from mirrorbot_student import practice
from mirrorbot_student.models import HierarchicalStudent, load_model
from mirrorbot_student.online import StreamLearner
from mirrorbot_student.training import learn_stream, train_one

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import probe_som_orders as po  # noqa: E402
import probe_som_union as pu  # noqa: E402

SHIPPED = ROOT / "bags" / "weights" / "hierarchical.npz"
SMALL = {"som_grid": (6, 6), "som_sigma": (3.0, 0.1, 0.01), "grid_shape": (8, 8),
         "som_validation_episodes": 2}
#: online: 1200 HM steps, then 1200 SOM steps; maps 1 and 2 start 240 and 480 steps in
#: (the union: 'practised', best's, answers with the kept map until the choice)
ONLINE = dict(config="best", total_steps=1200, grid_shape=(8, 8), som_grid=(5, 5),
              som_validation_episodes=2, som_readout="union")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("stagger") / "h3.npz"
    # the union itself (best practises kept, union and mean: test_som_readouts.py)
    train_one("hierarchical", "best", 3000, 3, out, overrides={**SMALL, "som_readout": "union"},
              progress=False)
    return load_model(out)


@pytest.fixture(scope="module")
def stream():
    from mirrorbot_teacher.sequencer import demonstrations
    return Mo.encode_demos(demonstrations(2400, seed=8))


def test_best_staggers_its_maps_and_reads_them_out_as_one(trained):
    assert HierarchicalStudent.BEST["som_readout"] == "practised"
    assert trained.params["som_stagger"] == 0.2 and trained.params["som_readout"] == "union"
    assert [trained.som_offset(k) for k in range(3)] == [0, 600, 1200]
    assert len(trained.answering_maps()) == 3


def test_map_k_is_the_probes_map_learned_from_its_start(trained):
    Z = po.som_stream(trained)
    drawn = trained.som_maps_in_draw_order()
    for k in (1, 2):
        alone = po.learn_map(trained, Z[trained.som_offset(k):], k)
        # the probe's blocks start at the map's start, the trainer's on the stream: the
        # arithmetic is the same up to float rounding in the keys' HM codes
        np.testing.assert_allclose(drawn[k].w_som_, alone.w_som_, atol=1e-6)
        np.testing.assert_allclose(drawn[k].key_sum_, alone.key_sum_, rtol=1e-5, atol=1e-4)
        np.testing.assert_array_equal(drawn[k].key_count_, alone.key_count_)
    # and map 0 is the map the same blocks give (the one a single map learns)
    together = po.learn_map(trained, Z, 0)
    assert not np.allclose(together.w_som_, drawn[1].w_som_, atol=1e-3)


def test_a_map_answers_once_it_has_started_and_never_in_practice(stream, monkeypatch):
    m = HierarchicalStudent(**ONLINE, seed=2)
    Z, ch = stream
    learner = StreamLearner(m, block=100)
    done = 0
    # SOM steps 0, 200, 300, 500 learned: map 1 starts at 240, map 2 at 480
    for end, expected in ((1200, 1), (1400, 1), (1500, 2), (1700, 3)):
        learner.add_encoded(Z[done:end], ch[done:end])
        done = end
        assert learner.learned == end and len(m.answering_maps()) == expected, end
    answering = []
    real = practice.practice_success

    def spy(model, *args, **kw):
        answering.append(len(model.answering_maps()))
        return real(model, *args, **kw)
    monkeypatch.setattr(Mo, "practice_success", spy)
    learn_stream(m, Z[1700:], ch[1700:], block=100)
    assert m.som_map_choice() is not None
    # each map practised alone, then the union and the mean of the three (practised)
    assert answering == [1, 1, 1, 3, 3]
    assert len(m.answering_maps()) == 3


def test_the_union_is_the_nearest_unit_over_every_map(trained):
    from mirrorbot_teacher.sequencer import demonstrations
    Z, _ = Mo.encode_demos(demonstrations(400, seed=3))
    v, mo, la = Z[:, Mo.V], Z[:, Mo.M], Z[:, Mo.L]
    # each map alone, the nearest unit's map answering (the kept map first: it wins a tie)
    others = [a for a in trained.som_maps_in_draw_order() if a is not trained.som_area_]
    alone = [trained.with_map(a) for a in (trained.som_area_, *others)]
    rows = np.arange(len(Z))
    for answer, r, lang, present, keyed in (
            ("perform", trained.hm_activation(v), la, "both", True),
            ("recognise", trained.hm_activation(v, mo), np.zeros_like(la), "hm", False)):
        d = np.stack([a.som_area_.distances(lang, r, present, keyed).min(axis=1) for a in alone])
        which = np.argmin(d, axis=0)
        assert 0 < (which > 0).mean() < 1, answer       # the other maps answer somewhere
        args = (v, la) if answer == "perform" else (v, mo)
        outs = np.stack([getattr(a, answer)(*args) for a in alone])
        np.testing.assert_array_equal(getattr(trained, answer)(*args), outs[which, rows])
    np.testing.assert_array_equal(pu.perform(trained, v, la), trained.perform(v, la))
    # the hidden activation in performance is the answering unit's HM pattern
    hm = trained.hidden_activation(v, language=la)
    np.testing.assert_array_equal(trained.hm_area_.motor(hm), trained.perform(v, la))
    kept = trained.perform(v, la)
    trained.params["som_readout"] = "kept"
    try:
        alone = trained.perform(v, la)
        assert len(trained.answering_maps()) == 1
    finally:
        trained.params["som_readout"] = "union"
    assert not np.array_equal(kept, alone)      # the other maps answer somewhere


def test_a_restart_between_two_maps_starts_changes_nothing(stream, tmp_path):
    Z, ch = stream
    straight = HierarchicalStudent(**ONLINE, seed=4)
    learn_stream(straight, Z, ch, block=400)
    first = HierarchicalStudent(**ONLINE, seed=4)
    learner = StreamLearner(first, block=400)
    learner.add_encoded(Z[:1600], ch[:1600])             # SOM step 400: map 2 not started
    assert learner.learned == 1600 and len(first.answering_maps()) == 2
    first.save(tmp_path / "mid.npz")
    resumed = load_model(tmp_path / "mid.npz")
    assert len(resumed.answering_maps()) == 2
    learn_stream(resumed, Z[1600:], ch[1600:], block=400)
    for name in HierarchicalStudent.ARRAYS:
        assert np.array_equal(getattr(straight, name), getattr(resumed, name)), name
    v = Z[:50, :96]
    np.testing.assert_array_equal(resumed.perform(v, Z[:50, 100:]),
                                  straight.perform(v, Z[:50, 100:]))


def test_a_stagger_too_wide_is_refused_in_one_line():
    for kw, expect in (({"som_maps": 3, "som_stagger": 0.5}, "(som_maps - 1) * som_stagger < 1"),
                       ({"som_stagger": 1.0}, "som_stagger=1.0"),
                       ({"som_readout": "all"}, "som_readout='all'")):
        with pytest.raises(ValueError) as exc:
            HierarchicalStudent(config="best", **kw)._initialise()
        assert expect in str(exc.value) and "\n" not in str(exc.value), str(exc.value)
    HierarchicalStudent(config="best", som_maps=2, som_stagger=0.5)._initialise()


def test_files_from_before_load_with_their_maps_together_read_out_as_kept():
    m = load_model(SHIPPED)
    assert m.params["som_stagger"] == 0.0 and m.params["som_readout"] == "kept"
    assert m.answering_maps() == [m.som_area_]
