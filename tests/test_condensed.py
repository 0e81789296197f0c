"""The condensed initialisation of the single layer (``init_selection="condensed"``)."""
import numpy as np
import pytest

from mirrorbot_student.codes import LANGUAGE, MOTOR, VISION
from mirrorbot_student.models import (SingleLayerStudent, condensed_selection, condensed_set,
                                      encode_demos, principal_axes, principal_grid_order)
from mirrorbot_teacher.sequencer import demonstrations


def _nn_labels(X, y, keep):
    d = ((X[:, None, :] - X[keep][None, :, :]) ** 2).sum(axis=2)
    return y[keep][np.argmin(d, axis=1)]


def test_two_classes_on_a_line_keep_the_boundary():
    # 0..9 labelled 0, 10..19 labelled 1: rows are kept until 1-NN over them is right
    # everywhere, which needs the two rows at the boundary, 9 and 10; nothing past it
    X = np.arange(20, dtype=float)[:, None]
    y = (X[:, 0] >= 10).astype(int)
    keep = condensed_set(X, y, 20)
    assert {9, 10} <= set(keep) and max(keep) == 10
    assert np.array_equal(_nn_labels(X, y, np.array(keep)), y)
    assert condensed_set(X, y, 5) == keep[:5]
    pick = condensed_selection(X, y, 5, np.random.default_rng(0))
    assert len(pick) == len(set(pick.tolist())) == 5
    assert set(keep) <= set(pick.tolist())


def test_kept_rows_classify_every_row_when_the_budget_allows():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(400, 2))
    y = (X[:, 0] * X[:, 1] > 0).astype(int)          # XOR quadrants: many boundary rows
    pick = condensed_selection(X, y, 400, np.random.default_rng(2))
    assert sorted(pick.tolist()) == list(range(400))       # filled up to n
    # within the budget the condensed set classifies every row right by 1-NN, with far
    # fewer rows than there are; a smaller budget stops early, keeping the first ones
    keep = condensed_set(X, y, 400)
    assert len(keep) < 200 and np.array_equal(_nn_labels(X, y, np.array(keep)), y)
    assert condensed_set(X, y, 10) == keep[:10]
    pick = condensed_selection(X, y, 200, np.random.default_rng(2))
    assert set(keep) <= set(pick.tolist())
    rand = np.random.default_rng(2).choice(400, 30, replace=False)
    cond = condensed_selection(X, y, 30, np.random.default_rng(2))
    assert (_nn_labels(X, y, cond) == y).mean() > (_nn_labels(X, y, rand) == y).mean()


def test_bad_arguments_are_refused_in_one_line():
    X = np.zeros((5, 2))
    for n, y in ((0, np.zeros(5)), (6, np.zeros(5)), (3, np.zeros(4))):
        with pytest.raises(ValueError, match="condensed_selection needs"):
            condensed_selection(X, y, n, np.random.default_rng(0))
        with pytest.raises(ValueError, match="condensed_selection needs"):
            condensed_set(X, y, n)


def test_best_single_layer_starts_as_a_condensed_set_of_its_first_block():
    demos = demonstrations(3000, seed=11)
    Z, changed = encode_demos(demos)
    kw = dict(config="best", total_steps=10_000, seed=3, grid_shape=(12, 16))
    cond = SingleLayerStudent(**kw)
    rand = SingleLayerStudent(init_selection="random", **kw)
    assert cond.get_params()["init_selection"] == "condensed"
    assert SingleLayerStudent(config="paper").get_params()["init_selection"] == "random"
    for m in (cond, rand):
        m._initialise()
        m._init_from_block(Z)
    # the performance read-out (vision + language -> motor) of the initial units, on the
    # block they came from: the condensed start acts as the teacher did far more often
    wv = cond._weights_vector()
    present = np.r_[np.arange(VISION.start, VISION.stop), np.arange(LANGUAGE.start, LANGUAGE.stop)]
    X, y = (Z * wv)[:, present], np.argmax(Z[:, MOTOR], axis=1)

    def agreement(m):
        P = m.w_td_.T                                   # (H, D) the units' inputs
        d = ((X[:, None, :] - P[None, :, present]) ** 2).sum(axis=2)
        return float((np.argmax(P[np.argmin(d, axis=1)][:, MOTOR], axis=1) == y).mean())
    assert agreement(cond) > agreement(rand) + 0.03
    # every unit is one of the block's inputs, at unit length in W^bu
    assert np.allclose(np.linalg.norm(cond.w_bu_, axis=1), 1.0, atol=1e-5)
    rows = {r.tobytes() for r in (Z * wv).astype(np.float32)}
    assert all(c.tobytes() in rows for c in cond.w_td_.T.astype(np.float32))


def test_a_file_from_before_the_option_loads_as_trained(tmp_path):
    import json
    from mirrorbot_student.models import LEGACY_DEFAULTS, load_model
    fresh = SingleLayerStudent(config="best", total_steps=100, grid_shape=(4, 4),
                               candidate_validation_episodes=2)     # a short practice
    fresh.fit(demonstrations(200, seed=1))
    new = fresh.save(tmp_path / "new.npz")
    assert load_model(new).params["init_selection"] == "condensed"
    # the same file as written before the options existed: no keys for them in its meta
    with np.load(new) as f:
        data = {k: f[k] for k in f.files}
    meta = json.loads(str(data.pop("meta")))
    for k in ("init_selection", "init_order"):
        assert k in LEGACY_DEFAULTS
        del meta["params"][k]
    old = tmp_path / "old.npz"
    np.savez(old, meta=np.array(json.dumps(meta)), **data)
    loaded = load_model(old)
    assert loaded.params["init_selection"] == "random"      # trained before it
    assert loaded.params["init_order"] == "random"
    np.testing.assert_array_equal(loaded.w_bu_, fresh.w_bu_)


def _neighbour_distance(X, order, shape):
    R, C = shape
    G = X[order].reshape(R, C, -1)
    return float(np.mean([((G[:, 1:] - G[:, :-1]) ** 2).sum(-1).mean(),
                          ((G[1:] - G[:-1]) ** 2).sum(-1).mean()]))


def test_principal_order_puts_alike_rows_side_by_side():
    rng = np.random.default_rng(4)
    # three clusters far apart along one axis (as the words are), spread along another
    X = np.concatenate([rng.normal(size=(16, 5)) * [0.1, 1, 0.1, 0.1, 0.1] + [10 * k, 0, 0, 0, 0]
                        for k in range(3)])
    order = principal_grid_order(X, (4, 12))
    assert sorted(order.tolist()) == list(range(48))
    cluster = (order // 16).reshape(4, 12)            # grid of each unit's cluster
    # each cluster fills whole columns, side by side: four columns each, in order
    assert all(len(set(cluster[:, c])) == 1 for c in range(12))
    assert sorted(set(cluster[0, :4])) == [cluster[0, 0]] and len(set(cluster[0])) == 3
    # grid neighbours start far more alike than in the drawn order
    assert _neighbour_distance(X, order, (4, 12)) < 0.3 * _neighbour_distance(
        X, rng.permutation(48), (4, 12))
    with pytest.raises(ValueError, match="needs 48 rows"):
        principal_grid_order(X[:47], (4, 12))


def test_principal_axes_are_the_svds_and_the_same_whatever_the_blas_threads():
    rng = np.random.default_rng(7)
    X = rng.normal(size=(300, 12)) * np.linspace(3, 0.2, 12)
    Xc = X - X.mean(axis=0)
    got = principal_axes(Xc, 2)
    _, _, vt = np.linalg.svd(Xc, full_matrices=False)
    for a, b in zip(got, vt[:2]):
        assert abs(abs(float(a @ b)) - 1.0) < 1e-9           # the same axis, up to its sign
    # the units a real first block starts, in processes with one and two BLAS threads: with
    # the SVD their order differed between them (training seed 41, twenty-third session)
    import subprocess
    import sys
    code = ("import hashlib; from mirrorbot_student.models import *; "
            "from mirrorbot_student.training import training_data; "
            "Z, _ = encode_demos(training_data('single', 6000, 41, None, 0.1, 1, None)); "
            "m = make_model('single', config='best', seed=41, candidates=1); m._initialise(); "
            "m._init_from_block(Z[:5000]); "
            "print(hashlib.sha1(m.w_td_.tobytes()).hexdigest())")
    orders = set()
    for threads in ("1", "2"):
        env = {**__import__("os").environ, "OMP_NUM_THREADS": threads,
               "OPENBLAS_NUM_THREADS": threads}
        orders.add(subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                  capture_output=True, text=True).stdout)
    assert len(orders) == 1


def test_best_single_layer_starts_topographic():
    demos = demonstrations(6000, seed=12)
    Z, changed = encode_demos(demos)
    kw = dict(config="best", total_steps=10_000, seed=3, grid_shape=(12, 16))
    ordered, drawn = SingleLayerStudent(**kw), SingleLayerStudent(init_order="random", **kw)
    assert ordered.get_params()["init_order"] == "principal"
    assert SingleLayerStudent(config="paper").get_params()["init_order"] == "random"
    for m in (ordered, drawn):
        m._initialise()
        m._init_from_block(Z[:5000])
    # the same inputs, laid out differently
    assert sorted(map(bytes, ordered.w_td_.T)) == sorted(map(bytes, drawn.w_td_.T))
    X = ordered.w_td_.T
    ident = np.arange(len(X))
    assert _neighbour_distance(X, ident, (12, 16)) < 0.8 * _neighbour_distance(
        drawn.w_td_.T, ident, (12, 16))


def test_groups_are_condensed_on_their_own_and_share_the_budget():
    # two groups (two words) with the same rows: each keeps its own boundary rows, although
    # the other group's rows would be as near
    X = np.tile(np.arange(20, dtype=float), 2)[:, None]
    y = (X[:, 0] >= 10).astype(int)
    groups = np.repeat([7, 3], 20)
    alone = condensed_set(X[:20], y[:20], 20)
    pick = condensed_selection(X, y, 12, np.random.default_rng(0), groups=groups)
    assert set(alone) <= set(pick.tolist()) and {20 + i for i in alone} <= set(pick.tolist())
    # a budget below both sets together: each keeps its first rows, in proportion
    small = condensed_selection(X, y, 6, np.random.default_rng(0), groups=groups)
    assert sorted(small.tolist()) == sorted(alone[:3] + [20 + i for i in alone[:3]])
    with pytest.raises(ValueError, match="one group per row"):
        condensed_selection(X, y, 6, np.random.default_rng(0), groups=groups[:-1])
