"""The hierarchical model's SOM read-outs 'mean' and 'practised' (issue 16).

With ``som_readout="mean"`` every learned map's winner answers and their read-outs are
averaged (language patterns in recognition, HM patterns in performance, so the motor is the
mean of the maps' motors: W^td is linear).  The practice that chooses the kept map then also
practises the union and the mean (``som_readout_validation_``); 'practised' answers with the
best of kept, union and mean, the earlier on a tie.  These tests check the mean against each
map alone, the practised choice against its record and against hand-set records, that a file
from before practises on first use and gets the same record, and the refusals.
"""
import json

import numpy as np
import pytest

from mirrorbot_student import models as Mo
from mirrorbot_student import practice
from mirrorbot_student.models import HierarchicalStudent, load_model
from mirrorbot_student.training import train_one

SMALL = {"som_grid": (6, 6), "som_sigma": (3.0, 0.1, 0.01), "grid_shape": (8, 8),
         "som_validation_episodes": 3}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("readouts") / "h3.npz"
    train_one("hierarchical", "best", 3000, 5, out, overrides=SMALL, progress=False)
    return out


@pytest.fixture(scope="module")
def steps():
    from mirrorbot_teacher.sequencer import demonstrations
    Z, _ = Mo.encode_demos(demonstrations(400, seed=3))
    return Z[:, Mo.V], Z[:, Mo.M], Z[:, Mo.L]


def _with(model, readout):
    model.params["som_readout"] = readout
    return model


def test_the_mean_is_the_mean_of_each_map_alone(trained, steps):
    m = _with(load_model(trained), "mean")
    v, mo, la = steps
    alone = [m.with_map(a) for a in m.som_maps_in_draw_order()]
    assert len(m.answering_maps()) == 3
    for answer, args in (("perform", (v, la)), ("recognise", (v, mo))):
        each = np.stack([getattr(a, answer)(*args) for a in alone])
        np.testing.assert_allclose(getattr(m, answer)(*args), each.mean(axis=0), atol=1e-6)
        assert not np.allclose(each[0], each[1], atol=1e-3), answer     # the maps differ
    # the HM activation in performance is the mean pattern, which drives the motor
    hm = m.hidden_activation(v, language=la)
    np.testing.assert_allclose(m.hm_area_.motor(hm), m.perform(v, la), atol=1e-6)
    with pytest.raises(ValueError, match="every map answers every row") as exc:
        m.answering_draw(v, mo)
    assert "\n" not in str(exc.value)


def test_practised_answers_with_the_best_readout_of_its_practice(trained, steps):
    m = load_model(trained)
    assert m.params["som_readout"] == "practised" == HierarchicalStudent.BEST["som_readout"]
    assert practice.validated(m.som_readout_validation_)
    choice = m.som_readout_choice()
    kept = m.som_validation_[practice.kept_draw(m.som_validation_)]
    rows = np.vstack([kept, m.som_readout_validation_])
    assert choice["readout"] == Mo.SOM_ANSWERS[int(np.argmax(rows.mean(axis=1)))]
    assert choice["success"]["kept"] == [round(float(x), 4) for x in kept]
    assert m.choices()["som_readout_choice"] == choice
    v, _, la = steps
    ours = m.perform(v, la)
    np.testing.assert_array_equal(ours, _with(load_model(trained), choice["readout"])
                                  .perform(v, la))
    # the record decides: the union best, the mean best, a tie with the kept map
    for record, expected in (([kept + 0.01, kept], "union"),
                             ([kept, kept + 0.01], "mean"),
                             ([kept, kept], "kept")):
        m.som_readout_validation_ = np.asarray(record, np.float32)
        assert m.som_readout_in_use() == expected
        assert len(m.answering_maps()) == (1 if expected == "kept" else 3)


def test_each_readout_practises_as_the_model_answers_with_it(trained):
    m = load_model(trained)
    said = practice.taught_words(m)
    for i, readout in enumerate(Mo.SOM_ANSWERS[1:]):
        score = practice.practice_success(_with(m, readout), Mo.WORDS,
                                          m.params["som_validation_episodes"],
                                          practice.validation_seed(m.seed), said=said)
        np.testing.assert_array_equal(score, m.som_readout_validation_[i], readout)


def test_a_file_from_before_practises_on_first_use(trained, tmp_path):
    # a file of the thirtieth session: the union, no practised read-outs (checksum remade)
    with np.load(trained) as f:
        arrays = {k: f[k] for k in f.files if k not in ("meta", "som_readout_validation_")}
        meta = json.loads(str(f["meta"]))
    meta["params"]["som_readout"] = "union"
    meta["checksum"] = Mo._checksum({k: arrays[k] for k in HierarchicalStudent.ARRAYS
                                     if k in arrays})
    old = tmp_path / "before.npz"
    np.savez(old, meta=json.dumps(meta), **arrays)
    m = load_model(old)
    assert m.som_readout_in_use() == "union" and m.som_readout_choice() is None
    m.params["som_readout"] = "practised"            # as --set or the node's readout would
    assert not practice.validated(m.som_readout_validation_)
    # 'practised': practises now, once (the evaluation's JSON asks for the choice first)
    assert m.som_readout_choice() == load_model(trained).som_readout_choice() is not None
    np.testing.assert_array_equal(m.som_readout_validation_,
                                  load_model(trained).som_readout_validation_)


def test_one_map_and_an_unknown_readout():
    from mirrorbot_student.models import make_model
    with pytest.raises(ValueError) as exc:
        HierarchicalStudent(config="best", som_readout="vote")._initialise()
    assert "som_readout='vote'" in str(exc.value) and "\n" not in str(exc.value)
    one = make_model("hierarchical", config="best", som_maps=1, som_readout="mean")
    one._initialise()
    assert one.som_readout_in_use() == "kept" and one.answering_maps() == [one.som_area_]


def test_compare_readouts_gives_each_readouts_figures_and_the_practised_record(trained, tmp_path,
                                                                               capsys):
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import compare_readouts as cr

    out = tmp_path / "r.jsonl"
    assert cr.main(["--weights", str(trained), "--seeds", "11", "--episodes", "3",
                    "--validation", "--out", str(out)]) == 0
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    m = load_model(trained)
    assert [r["seed"] for r in rows] == [11, practice.validation_seed(m.seed)]
    choice = m.som_readout_choice()
    assert rows[1]["kept"] == choice["success"]["kept"]          # the record, reproduced
    assert rows[1]["union"] == choice["success"]["union"]
    assert rows[1]["mean"] == choice["success"]["mean"]
    assert {r["practised"] for r in rows} == {choice["readout"]}
    for readout in Mo.SOM_ANSWERS:                # an evaluation seed: evaluate's episodes
        score = practice.practice_success(_with(load_model(trained), readout), Mo.WORDS, 3, 11)
        assert rows[0][readout] == [round(float(v), 4) for v in score], readout
    assert cr.main(["--weights", "bags/weights/single.npz", "--seeds", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "expected a hierarchical model with som_maps > 1" in err
