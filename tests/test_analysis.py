"""mirrorbot analyse: each metric on small hand-made weights/activations with a known answer."""
import json
import os

import numpy as np
import pytest

from mirrorbot_student import analysis as an
from mirrorbot_student.models import INPUT_SIZE, L, M, MOTOR_SIZE, V, VISION_SIZE, WORDS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rng(s=0):
    return np.random.default_rng(s)


# --------------------------------------------------------------------------- helpers
def test_components_8_connected():
    m = np.zeros((4, 5), bool)
    m[0, 0] = m[1, 1] = True          # diagonal neighbours: one component
    m[3, 4] = True                    # isolated
    lab, n = an.components(m, (4, 5))
    assert n == 2
    assert lab[0] == lab[1 * 5 + 1] != lab[3 * 5 + 4]
    assert an.components(np.zeros(20, bool), (4, 5))[1] == 0


def test_neighbour_mean_excludes_self():
    x = np.zeros(9)
    x[4] = 9.0                         # centre of a 3 x 3 grid
    nb = an.neighbour_mean(x, (3, 3))
    assert nb[4] == 0.0               # the unit itself is excluded
    assert nb[0] == pytest.approx(9.0 / 3)   # a corner has 3 neighbours, one of them the centre


def test_baseline_summary_p_value_and_range():
    s = np.arange(100, dtype=float)
    b = an.baseline_summary(s, 200.0, "greater")
    assert b["p"] == pytest.approx(1 / 101) and b["lo"] < b["mean"] < b["hi"]
    assert an.baseline_summary(s, -1.0, "greater")["p"] == pytest.approx(1.0)
    assert an.baseline_summary(s, -1.0, "less")["p"] == pytest.approx(1 / 101)
    assert an.beyond(200.0, b, "greater") and not an.beyond(50.0, b, "greater")


def test_active_mask_half_maximum():
    a = np.array([[1.0, 0.5, 0.49, 0.0], [0.0, 0.0, 0.0, 0.0]])
    assert an.active_mask(a).tolist() == [[True, True, False, False], [False] * 4]


# --------------------------------------------------------------------------- word regions
SHAPE = (12, 12)


def _block_mass(shape=SHAPE):
    """Three words, each winning the units of its own 4-column block uniformly."""
    rows, cols = shape
    K = rows * cols
    mass = np.zeros((3, K))
    for w in range(3):
        g = np.zeros(shape)
        g[:, 4 * w:4 * w + 4] = 1
        mass[w] = g.reshape(-1) / g.sum()
    return mass


def test_region_statistics_perfect_topography_and_its_shuffle():
    mass = _block_mass()
    cont, ov, per = an.region_statistics(mass, SHAPE)
    # all wins in one block covering a third of the area: index 1 - 1/3 (the region may
    # spill one unit past the block edge through the smoothing)
    assert all(p["mass_share"] > 0.99 for p in per)
    assert cont > 0.55 and ov < 0.35
    p = rng(1).permutation(mass.shape[1])
    c2, o2, _ = an.region_statistics(mass[:, p], SHAPE)
    assert abs(c2) < 0.1 and o2 > 0.7


def test_label_blocks_see_contiguous_units_where_the_hot_spot_index_does_not():
    mass = _block_mass()
    share, per = an.label_blocks(mass, SHAPE)
    assert share == pytest.approx(1.0) and all(p["blocks"] == 1 for p in per)
    assert all(p["area_share"] == pytest.approx(1 / 3) for p in per)
    # word 0's wins piled on two far corners of its block: still one block of its own units,
    # but the half-maximum region holds only one corner
    uneven = mass.copy()
    g = np.full(SHAPE, 1e-3)
    g[:, 4:] = 0
    g[0, 0] = g[-1, 3] = 1.0
    uneven[0] = g.reshape(-1) / g.sum()
    assert an.label_blocks(uneven, SHAPE)[0] == pytest.approx(1.0)
    _, _, hot = an.region_statistics(uneven, SHAPE)
    assert hot[0]["mass_share"] < 0.6
    p = rng(1).permutation(mass.shape[1])
    scattered, per_s = an.label_blocks(mass[:, p], SHAPE)
    assert scattered < 0.5 and all(q["blocks"] > 1 for q in per_s)


def test_region_statistics_lists_every_hot_spot_of_a_word():
    mass = _block_mass()
    _, _, per = an.region_statistics(mass, SHAPE)
    assert all(len(p["regions"]) == 1 for p in per)      # a uniform block: one hot spot
    assert per[0]["regions"][0] == [per[0]["mass_share"], per[0]["area_share"]]
    # word 0's wins piled 3 : 2 on two far corners of its block: two hot spots, the index
    # counts the larger
    g = np.zeros(SHAPE)
    g[0, 0], g[-1, 3] = 3.0, 2.0
    mass[0] = g.reshape(-1) / g.sum()
    _, _, per = an.region_statistics(mass, SHAPE)
    (m1, a1), (m2, a2) = per[0]["regions"]
    assert m1 == pytest.approx(0.6) and m2 == pytest.approx(0.4)
    assert per[0]["mass_share"] == m1 and per[0]["index"] == pytest.approx(m1 - a1)
    assert 0 < a2 < a1 < 0.1
    # the labels rank the hot spots by mass: the 2-share corner is the second (here the
    # mass itself stands in for its smoothing, so each hot spot is its one unit)
    lab, regions = an.hot_spots(mass[0], mass[0], SHAPE)
    assert lab[0] == 1 and lab[(SHAPE[0] - 1) * SHAPE[1] + 3] == 2
    assert np.count_nonzero(lab) == 2 and regions == [[0.6, 1 / 144], [0.4, 1 / 144]]


class FakeSingle:
    """A 'single-layer' model whose winner depends on the word (language unit 0..2 set)."""

    MODEL, config, seed, n_steps_seen_ = "single", "test", 0, 1

    def __init__(self, topographic=True, seed=0):
        self.params = {"grid_shape": SHAPE}
        K = SHAPE[0] * SHAPE[1]
        blocks = [np.nonzero(_block_mass()[w])[0] for w in range(3)]
        if not topographic:                         # the same blocks at shuffled positions
            p = np.random.default_rng(seed).permutation(K)
            blocks = [p[b] for b in blocks]
        self.blocks = blocks
        self.K = K

    def hidden_activation(self, vision=None, motor=None, language=None):
        w = np.argmax(language[:, :3], axis=1)
        j = np.argmax(vision, axis=1)               # the state picks the unit inside the block
        out = np.zeros((len(w), self.K), np.float32)
        for t in range(len(w)):
            b = self.blocks[w[t]]
            out[t, b[j[t] % len(b)]] = 1
        return out


def _word_stream(T=600, seed=0):
    r = rng(seed)
    wi = r.integers(0, 3, T)
    Z = np.zeros((T, INPUT_SIZE), np.float32)
    Z[np.arange(T), r.integers(0, VISION_SIZE, T)] = 1
    Z[np.arange(T), M.start + r.integers(0, MOTOR_SIZE, T)] = 1
    Z[np.arange(T), L.start + wi] = 1
    return Z, np.array(WORDS)[wi]


def test_word_regions_confirmed_for_blocks_refuted_when_scattered():
    Z, words = _word_stream()
    good = an.word_regions(FakeSingle(True), Z, words, rng(2), n_shuffles=50)
    assert good["verdict"] == an.CONFIRMED and good["value"] > good["baseline"]["hi"]
    assert good["details"]["overlap"] < good["details"]["overlap_baseline"]["lo"]
    own = good["details"]["own_blocks"]
    assert own["mass_share"] == pytest.approx(1.0) and own["mass_share"] > own["baseline"]["hi"]
    bad = an.word_regions(FakeSingle(False, seed=3), Z, words, rng(2), n_shuffles=50)
    assert bad["verdict"] == an.REFUTED
    assert bad["details"]["own_blocks"]["mass_share"] < 0.5
    b = bad["baseline"]
    assert b["lo"] <= bad["value"] <= b["hi"]        # a shuffled map scores at baseline


def test_word_regions_hm_pick_not_measurable():
    class HM:
        MODEL = "hm-pick"
    r = an.word_regions(HM(), None, None, rng())
    assert r["verdict"] == an.NOT_MEASURABLE and "language" in r["reason"]


class FakeWeights(FakeSingle):
    """FakeSingle with W^td: each word's own language units read from its block of units.

    ``stripes``: the test stream is won only in a block's first and third columns (the
    units between are won by no test step), while the weights still cover the whole block.
    """

    def __init__(self, topographic=True, seed=0, stripes=False):
        super().__init__(topographic, seed)
        from mirrorbot_student.codes import word_only_units
        self.w_td_ = np.zeros((INPUT_SIZE, self.K), np.float32)
        for b, units in zip(self.blocks, word_only_units(WORDS)):
            self.w_td_[L.start + units[:, None], b[None, :]] = 1.0
        if stripes:
            self.blocks = [b[(b % SHAPE[1]) % 2 == 0] for b in self.blocks]


def test_word_weights_confirmed_for_blocks_refuted_when_scattered():
    good = an.word_weights(FakeWeights(True), rng(2), n_shuffles=50)
    assert good["verdict"] == an.CONFIRMED and good["value"] > good["baseline"]["hi"]
    assert good["details"]["area"] == "hidden area"
    assert good["details"]["overlap"] < good["details"]["overlap_baseline"]["lo"]
    assert good["details"]["own_blocks"]["mass_share"] == pytest.approx(1.0)
    bad = an.word_weights(FakeWeights(False, seed=3), rng(2), n_shuffles=50)
    assert bad["verdict"] == an.REFUTED
    assert bad["baseline"]["lo"] <= bad["value"] <= bad["baseline"]["hi"]


def test_word_weights_count_the_units_no_test_step_wins():
    # the same blocks, won by the test stream in two columns apart: the winning-mass
    # reading breaks each word into stripes, the weights (as Fig. 8 draws them) do not
    Z, words = _word_stream()
    model = FakeWeights(True, stripes=True)
    wins = an.word_regions(model, Z, words, rng(2), n_shuffles=20)
    weights = an.word_weights(model, rng(2), n_shuffles=20)
    assert wins["details"]["own_blocks"]["mass_share"] < 0.6
    assert all(w["blocks"] == 2 for w in wins["details"]["own_blocks"]["per_word"].values())
    assert weights["details"]["own_blocks"]["mass_share"] == pytest.approx(1.0)
    assert all(w["blocks"] == 1 for w in weights["details"]["own_blocks"]["per_word"].values())
    assert weights["verdict"] == an.CONFIRMED


def test_word_weights_hierarchical_reads_the_som_weights_and_not_measurable_cases():
    class SOM:
        MODEL = "hierarchical"

        def __init__(self, w_som):
            self.w_som_ = w_som
            self.params = {"som_grid": SHAPE, "grid_shape": (2, 2)}
    w = FakeWeights(True).w_td_[L].T                     # (K, 80): unit k -> language units
    r = an.word_weights(SOM(np.c_[w, np.zeros((len(w), 4))]), rng(2), n_shuffles=20)
    assert r["verdict"] == an.CONFIRMED and r["details"]["area"] == "SOM area"
    none = an.word_weights(SOM(np.zeros((len(w), 84))), rng(2), n_shuffles=5)
    assert none["verdict"] == an.NOT_MEASURABLE and "no positive weight" in none["reason"]

    class HM:
        MODEL = "hm-pick"
    r = an.word_weights(HM(), rng())
    assert r["verdict"] == an.NOT_MEASURABLE and "language" in r["reason"]


# --------------------------------------------------------------------------- innervation
class FakeHM:
    """An HM area with linear activation r = z @ W^bu.T (hand-made weights)."""

    MODEL, config, seed, n_steps_seen_ = "hierarchical", "test", 0, 1

    def __init__(self, w_bu, shape):
        self.w_bu_ = np.asarray(w_bu, np.float32)
        self.w_td_ = self.w_bu_.T.copy()
        self.params = {"grid_shape": shape}

    def hm_activation(self, vision, motor=None):
        z = np.zeros((len(vision), VISION_SIZE + MOTOR_SIZE), np.float32)
        z[:, V] = vision
        if motor is not None:
            z[:, M] = motor
        return z @ self.w_bu_.T


def _segregated_weights(shape=(10, 10), seed=0):
    """Motor innervation on the left half, vision on the right half: they avoid each other."""
    r = rng(seed)
    rows, cols = shape
    left = (np.arange(rows * cols) % cols) < cols // 2
    w = np.zeros((rows * cols, VISION_SIZE + MOTOR_SIZE))
    w[:, V] = r.random((rows * cols, VISION_SIZE)) * np.where(left, 0.01, 0.1)[:, None]
    w[:, M] = r.random((rows * cols, MOTOR_SIZE)) * np.where(left, 1.0, 0.1)[:, None]
    return w


def test_innervation_anticorrelated_and_segregated_is_confirmed():
    shape = (10, 10)
    res = an.innervation(FakeHM(_segregated_weights(shape), shape), rng(4), n_shuffles=100)
    assert res["verdict"] == an.CONFIRMED
    assert res["value"] < -0.5 and res["value"] < res["baseline"]["lo"]
    assert res["details"]["r_unit"] < -0.5                       # anti-correlated per unit too


def test_innervation_shuffled_layout_scores_at_baseline():
    shape = (10, 10)
    w = _segregated_weights(shape)
    w = w[rng(5).permutation(len(w))]          # same units, positions scattered
    res = an.innervation(FakeHM(w, shape), rng(4), n_shuffles=100)
    assert res["verdict"] == an.REFUTED
    assert res["baseline"]["lo"] <= res["value"] <= res["baseline"]["hi"]
    assert res["details"]["r_unit"] < -0.5     # the per-unit trade-off is still there


def test_innervation_uniform_hm_not_measurable_and_single_not_measurable():
    shape = (4, 4)
    w = np.full((16, VISION_SIZE + MOTOR_SIZE), 0.01)
    assert an.innervation(FakeHM(w, shape), rng(), 10)["verdict"] == an.NOT_MEASURABLE
    m = FakeHM(_segregated_weights(shape), shape)
    m.MODEL = "single"
    assert an.innervation(m, rng(), 10)["verdict"] == an.NOT_MEASURABLE


# --------------------------------------------------------------------------- motor field
def test_field_share_even_difference_equals_area_share():
    fields = np.zeros((4, 10), bool)
    fields[:, :3] = True
    share, area = an.field_share(np.ones((5, 10)), fields, np.zeros(5, int))
    assert share == pytest.approx(0.3) and area == pytest.approx(0.3)


def test_motor_field_localisation_difference_inside_the_field():
    shape = (8, 8)
    K = 64
    r = rng(6)
    w = np.zeros((K, VISION_SIZE + MOTOR_SIZE))
    w[:, V] = r.random((K, VISION_SIZE)) * 0.1
    for a in range(MOTOR_SIZE):             # motor unit a drives rows 2a, 2a+1 only
        w[16 * a:16 * a + 16, VISION_SIZE + a] = 1.0
    m = FakeHM(w, shape)
    m.MODEL = "hm-pick"
    T = 200
    Z = np.zeros((T, INPUT_SIZE), np.float32)
    Z[:, V] = r.random((T, VISION_SIZE))
    acts = r.integers(0, MOTOR_SIZE, T)
    Z[np.arange(T), VISION_SIZE + acts] = 1
    res = an.motor_field_localisation(m, Z, None, acts, rng(7), n_shuffles=50)
    assert res["verdict"] == an.CONFIRMED
    assert res["value"] == pytest.approx(1.0)
    assert res["details"]["field_area_share"] == pytest.approx(0.25)
    assert res["baseline"]["mean"] == pytest.approx(0.25, abs=0.05)


# --------------------------------------------------------------------------- canonical
def test_canonical_fraction_counts():
    obs = np.zeros((2, 6), bool)
    perf = np.zeros((2, 6), bool)
    obs[0, :4] = True
    perf[1, 2:] = True
    frac, c = an.canonical_fraction(obs, perf)
    assert frac == pytest.approx(2 / 6)
    assert c == {"perform_only": 2, "observe_only": 2, "both": 2, "neither": 0}


def test_canonical_units_one_third_confirmed_identical_refuted():
    T, K = 300, 30
    r = rng(8)
    obs = np.zeros((T, K))
    perf = np.zeros((T, K))
    # 20 'mirror' units active in both conditions, 10 units only while performing
    obs[np.arange(T), r.integers(0, 20, T)] = 1
    perf[np.arange(T), r.integers(0, 20, T)] = 1
    perf[np.arange(T), 20 + r.integers(0, 10, T)] = 1
    m = FakeSingle()
    res = an.canonical_units(m, None, None, rng(9), n_shuffles=100, acts=(obs, perf))
    assert res["value"] == pytest.approx(1 / 3)
    assert res["verdict"] == an.CONFIRMED and res["value"] > res["baseline"]["hi"]
    same = an.canonical_units(m, None, None, rng(9), n_shuffles=100, acts=(obs, obs.copy()))
    assert same["value"] == 0.0 and same["verdict"] == an.REFUTED
    flat = np.ones((T, K))
    assert (
        an.canonical_units(m, None, None, rng(), 5, acts=(flat, flat))["verdict"]
        == an.NOT_MEASURABLE
    )


# --------------------------------------------------------------------------- distributed
def test_active_per_step_localist_vs_distributed():
    shape = (5, 5)
    one = np.zeros((3, 25))
    one[np.arange(3), [0, 12, 24]] = 1
    s = an.active_per_step(one, shape)
    assert s["active_mean"] == 1 and s["single_component_share"] == 1.0
    two = np.zeros((1, 25))
    two[0, [0, 24]] = 1.0                 # opposite corners: two patches
    s2 = an.active_per_step(two, shape)
    assert s2["active_mean"] == 2 and s2["components_mean"] == 2


def test_distributed_code_verdicts():
    one = np.eye(SHAPE[0] * SHAPE[1])[:50]
    res = an.distributed_code(FakeSingle(), None, None, acts=(one, one))
    assert res["verdict"] == an.CONFIRMED and res["value"] == 1.0
    hm = FakeHM(np.zeros((64, 100)), (8, 8))
    many = np.zeros((20, 64))
    many[:, [0, 9, 30, 63]] = 1
    assert an.distributed_code(hm, None, None, acts=(many, many))["verdict"] == an.CONFIRMED
    loc = np.eye(64)[:20]
    assert an.distributed_code(hm, None, None, acts=(loc, loc))["verdict"] == an.REFUTED
    flat = np.ones((20, 64))
    assert an.distributed_code(hm, None, None, acts=(flat, flat))["verdict"] == an.NOT_MEASURABLE


# --------------------------------------------------------------------------- mirror
class FakeMirror(FakeSingle):
    """Observation and performance both activate the unit the state (vision) picks."""

    def __init__(self, uniform=False):
        super().__init__()
        self.uniform = uniform

    def hidden_activation(self, vision=None, motor=None, language=None):
        out = np.zeros((len(vision), self.K), np.float32)
        if self.uniform:
            return out + 0.02
        out[np.arange(len(vision)), np.argmax(vision, axis=1)] = 1
        return out


def test_mirror_reuses_evaluate_and_confirms_state_driven_code():
    Z, words = _word_stream(300)
    res = an.mirror(FakeMirror(), Z, words, rng(10), n_shuffles=20)
    assert res["value"] == pytest.approx(1.0)
    assert res["verdict"] == an.CONFIRMED and res["baseline"]["n"] == 20
    assert (
        an.mirror(FakeMirror(uniform=True), Z, words, rng(10), 5)["verdict"] == an.NOT_MEASURABLE
    )


def _union_of(good, layers):
    """A union read-out of ``good``'s hyperparameters whose layers are ``layers`` (W^bu, W^td)."""
    from mirrorbot_student.models import SingleLayerStudent
    m = SingleLayerStudent(**{**good.get_params(), "candidates": len(layers),
                              "candidate_readout": "union"})
    m._initialise()
    for layer, (w_bu, w_td) in zip((m, *m.candidates_), layers):
        layer.w_bu_, layer.w_td_, layer.n_steps_seen_ = w_bu.copy(), w_td.copy(), m.total_steps
    return m


def test_word_layers_reads_every_map_of_a_union_and_finds_the_one_without_regions():
    from mirrorbot_student.models import load_model
    good = load_model(os.path.join(ROOT, "bags", "weights", "single.npz"))
    p = rng(4).permutation(good.n_hidden)               # the same units at shuffled places
    m = _union_of(good, [(good.w_bu_, good.w_td_), (good.w_bu_[p], good.w_td_[:, p])])
    Z, words, _ = an.stream_data(3, 1)
    r = an.word_layers(m, Z, words, rng(5), n_shuffles=40)
    kept, moved = r["details"]["layers"]
    assert (kept["draw"], kept["kept"], moved["draw"], moved["kept"]) == (0, True, 1, False)
    assert kept["wins"]["verdict"] == kept["weights"]["verdict"] == an.CONFIRMED
    assert moved["weights"]["verdict"] == moved["wins"]["verdict"] == an.REFUTED
    assert r["verdict"] == an.REFUTED and r["reason"].startswith("1 of 2 layers confirmed")
    # the kept layer's rows are word_regions / word_weights of the model itself
    assert kept["weights"]["index"] == pytest.approx(an.word_weights(m, rng(6), 5)["value"])
    assert kept["wins"]["index"] == pytest.approx(an.word_regions(m, Z, words, rng(6), 5)["value"])
    assert r["value"] == pytest.approx((kept["weights"]["index"] + moved["weights"]["index"]) / 2)
    shares = kept["answers_share"] + moved["answers_share"]
    assert shares == pytest.approx(1.0) and 0 < moved["answers_share"] < 1
    m.set_params(candidate_readout="kept")             # one map answers: nothing more to read
    assert an.word_layers(m, Z, words, rng(5), 5)["verdict"] == an.NOT_MEASURABLE


def _som_union_of(source, maps):
    """A hierarchical model with ``source``'s HM area and the SOM maps ``maps`` (weights,
    key sums, key counts), read out as one (``som_readout="union"``), unchosen."""
    from mirrorbot_student.models import HierarchicalStudent
    m = HierarchicalStudent(**{**source.get_params(), "som_maps": len(maps),
                               "som_readout": "union"})
    m._initialise()
    for name in ("w_bu_", "w_td_", "hm_n_"):
        setattr(m, name, getattr(source, name).copy())
    for area, (w, key_sum, key_count) in zip((m.som_area_, *m.som_others_), maps):
        area.w_som_, area.key_sum_, area.key_count_ = w.copy(), key_sum.copy(), key_count.copy()
    m.n_steps_seen_ = m.n_training_steps
    return m


def test_word_layers_reads_every_som_map_of_a_hierarchical_union():
    from mirrorbot_student.models import load_model
    good = load_model(os.path.join(ROOT, "bags", "weights", "hierarchical.npz"))
    p = rng(4).permutation(good.n_som)           # the same units at shuffled places, a little
    noise = rng(7).normal(0.0, 0.01, good.w_som_.shape).astype(np.float32)     # moved
    m = _som_union_of(good, [(good.w_som_, good.som_key_sum_, good.som_key_count_),
                             (np.maximum(good.w_som_[p] + noise, 0), good.som_key_sum_[p],
                              good.som_key_count_[p])])
    Z, words, _ = an.stream_data(3, 1)
    r = an.word_layers(m, Z, words, rng(5), n_shuffles=40)
    kept, moved = r["details"]["layers"]
    assert (kept["draw"], kept["kept"], moved["draw"], moved["kept"]) == (0, True, 1, False)
    assert kept["weights"]["verdict"] == kept["wins"]["verdict"] == an.CONFIRMED
    assert moved["weights"]["verdict"] == an.REFUTED
    assert r["verdict"] == an.REFUTED and r["reason"].startswith("1 of 2 SOM maps confirmed")
    # the kept map's rows are word_regions / word_weights of the model itself
    assert kept["weights"]["index"] == pytest.approx(an.word_weights(m, rng(6), 5)["value"])
    assert kept["wins"]["index"] == pytest.approx(an.word_regions(m, Z, words, rng(6), 5)["value"])
    # the answering map of each step, by the distances the maps rank their units with
    r_hm = m.hm_activation(Z[:, V], Z[:, M])
    d = np.stack([a.distances(Z[:, L], r_hm, "both").min(axis=1)
                  for a in (m.som_area_, *m.som_others_)])
    which = np.where(d[1] < d[0], 1, 0)
    np.testing.assert_array_equal(m.answering_draw(Z[:, V], Z[:, M], Z[:, L]), which)
    assert moved["answers_share"] == pytest.approx(which.mean()) and 0 < which.mean() < 1
    m.set_params(som_readout="kept")                   # one map answers: nothing more to read
    assert an.word_layers(m, Z, words, rng(5), 5)["verdict"] == an.NOT_MEASURABLE
    assert not m.answering_draw(Z[:, V], Z[:, M]).any()


# --------------------------------------------------------------------------- whole run
def test_analyse_shipped_weights_and_cli(tmp_path, capsys):
    from mirrorbot_ros.cli import COMMANDS
    from mirrorbot_student.models import load_model
    assert COMMANDS["analyse"][0] == "mirrorbot_student.analysis"
    outs = []
    for name in ("single", "hierarchical"):
        path = os.path.join(ROOT, "bags", "weights", f"{name}.npz")
        r = an.analyse(load_model(path), episodes=2, seed=1, n_shuffles=5)
        for k in an.METRICS:
            assert r[k]["verdict"] in (an.CONFIRMED, an.REFUTED, an.NOT_MEASURABLE)
            assert r[k]["reason"]
        assert json.loads(json.dumps(r))["model"] == name
        p = tmp_path / f"{name}.json"
        p.write_text(json.dumps(r))
        outs.append(str(p))
    # a file written before word_weights existed still summarises; its row counts the others
    older = json.loads(open(outs[0]).read())
    del older["word_weights"]
    p = tmp_path / "older.json"
    p.write_text(json.dumps(older))
    assert an.main(["--summarise"] + outs + [str(p)]) == 0
    table = capsys.readouterr().out
    assert (
        "| word_regions | single / best |" in table
        and "| distributed | hierarchical / best |" in table
    )
    rows = {line.split(" | ")[0] + " | " + line.split(" | ")[1]: line
            for line in table.splitlines()[2:]}
    assert "(2) |" in rows["| word_regions | single / best"]
    assert "(1) |" in rows["| word_weights | single / best"]


@pytest.mark.parametrize("text,expect", [
    ('{"model":', "not a readable JSON file (Expecting value"),
    ("[1, 2]", "not an 'analyse --out' file (expected an object with model, config,"),
    ('{"model": "single", "config": "best"}', "expected an object with word_regions, mirror,"),
])
def test_summarise_refuses_a_file_that_is_no_analysis_in_one_line(tmp_path, capsys, text,
                                                                  expect):
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    assert an.main(["--summarise", str(bad)]) == 2
    out, err = capsys.readouterr()
    assert not out and err.count("\n") == 1, err
    assert err.startswith(f"mirrorbot analyse: --summarise {bad}: ") and expect in err, err


def test_analyse_set_takes_inference_options_and_refuses_others_in_one_line(tmp_path, capsys):
    shipped = os.path.join(ROOT, "bags", "weights", "single.npz")
    out = tmp_path / "a.json"
    assert an.main(["--weights", shipped, "--episodes", "1", "--shuffles", "2", "--out", str(out),
                    "--set", "cycle_escape=false"]) == 0
    r = json.loads(out.read_text())
    assert r["model"] == "single" and r["set"] == {"cycle_escape": False}
    capsys.readouterr()
    assert an.main(["--weights", shipped, "--set", "sigma_wake=1"]) == 2
    _, err = capsys.readouterr()
    assert err.count("\n") == 1 and "--set sigma_wake: only inference-time options" in err, err


def test_annotate_figures_writes_numbers_beside_the_figure(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    src = tmp_path / "fig13_mirror_summed_single.png"
    plt.imsave(src, np.zeros((40, 60)), cmap="Greys")
    metric = {
        "value": 0.8,
        "baseline": {"mean": 0.1, "lo": 0.05, "hi": 0.15, "p": 0.01},
        "verdict": "confirmed",
        "reason": "x",
    }
    r = {
        "model": "single",
        "config": "paper",
        "eval_seed": 1,
        "episodes": 2,
        "n_shuffles": 5,
        "mirror": metric,
        "distributed": dict(metric, baseline=None),
        "canonical": dict(metric, value=None),
    }
    out = an.annotate_figures(r, str(tmp_path))
    assert [os.path.basename(p) for p in out] == ["fig13_mirror_summed_single_numbers.png"]
    img = plt.imread(out[0])
    assert img.shape[1] == 60 and img.shape[0] > 40        # same width, a text band below
    lines = an.annotation_lines(r, ("mirror", "distributed"))
    assert "mirror: 0.800 (shuffled 0.100 [0.050, 0.150], p 0.010) -> confirmed" == lines[0]
    assert "no shuffle" in lines[1]
