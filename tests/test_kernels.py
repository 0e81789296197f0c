"""The learning rules of section 5.3, checked on hand-set weights (reference kernels)."""
import numpy as np
import pytest

from mirrorbot_student import kernels as K


def test_grid_distance_and_envelope():
    gs = (3, 4)
    d2 = K.grid_d2(gs, 5)                      # unit 5 = row 1, col 1
    assert d2[5] == 0 and d2[6] == 1 and d2[0] == 2 and d2[11] == 1 + 4
    env = K.envelope(gs, 5, 1.0, 0.2)
    assert env[5] == pytest.approx(1.0)
    assert env[6] == pytest.approx(np.exp(-0.5))
    assert env[0] == pytest.approx(np.exp(-1.0))
    assert env[11] == 0.0                      # exp(-2.5) = 0.08 < trunc 0.2: outside the window
    assert env.dtype == np.float32


def test_blob_is_binary_half_height():
    gs = (5, 5)
    b = K.blob(gs, 12, 1.0)                    # centre; exp(-d2/2) >= 0.5 <=> d2 <= 1.386
    assert set(np.unique(b)) == {0.0, 1.0}
    assert b.sum() == 5 and b[12] == 1 and b[7] == 1 and b[6] == 0


def test_sparse_transfer():
    r = K.transfer(np.array([0.0, np.log(64) / 2, 100.0, -100.0]), 2.0, 64.0)
    assert r[0] == pytest.approx(1 / 65)
    assert r[1] == pytest.approx(0.5)
    assert r[2] == pytest.approx(1.0) and r[3] == pytest.approx(0.0, abs=1e-30)
    assert np.all(np.isfinite(r))


def test_winner_first_on_ties():
    w = np.array([[1, 0], [0, 1], [0, 1]], np.float32)
    assert K.winner(w, np.array([0, 1], np.float32)) == 1


def _single_setup():
    gs = (1, 3)
    w_bu = np.array([[1, 0], [0, 1], [0.6, 0.8]], np.float32)     # unit rows
    w_td = np.array([[0.1, 0.2, 0.3], [0.0, 0.1, 0.0]], np.float32)
    return gs, w_bu, w_td


def test_eq1_wake_update_by_hand():
    gs, w_bu, w_td = _single_setup()
    z = np.array([[1.0, 0.0]], np.float32)
    sig, trunc = 1.0, 0.01
    expected_td = w_td.copy()
    k = 0                                       # argmax(w_bu @ z) = unit 0
    r_c = np.exp(-((np.arange(3) - k) ** 2) / 2.0).astype(np.float32)
    z_rec = w_td @ r_c
    expected_td += 0.5 * np.outer(z[0] - z_rec, r_c)               # Eq. (1) with eta = 0.5
    expected_td = np.maximum(expected_td, 0)
    wk, _ = K.train_single(w_bu, w_td, z, np.array([0.5]), np.array([0.0]),
                           np.array([1]), gs, sig, 0.6, trunc)
    assert wk[0] == 0
    np.testing.assert_allclose(w_td, expected_td, rtol=1e-6)
    assert np.all(w_td >= 0)


def test_eq2_sleep_update_by_hand():
    gs, w_bu, w_td = _single_setup()
    w_td0 = w_td.copy()
    z = np.array([[0.0, 0.0]], np.float32)     # zero input: wake changes w_td only by -eta*z~*r
    eta0 = np.array([0.0])                      # no wake learning at all
    centre = 2
    r_r = np.array([0, 0, 1], np.float32)      # sigma 0.6: only the centre is >= 0.5
    z_r = w_td0 @ r_r                           # (0.3, 0.0)
    k2 = int(np.argmax(w_bu @ z_r))             # unit 0 (1*0.3)
    env = np.exp(-((np.arange(3) - k2) ** 2) / 2.0)
    expected = w_bu.astype(np.float64).copy()
    for j in range(3):
        expected[j] += 0.1 * env[j] * (z_r - expected[j])          # Eq. (2), sign z^r - w
    expected = np.maximum(expected, 0)
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    _, sk = K.train_single(w_bu, w_td, z, eta0, np.array([0.1]), np.array([centre]),
                           gs, 1.0, 0.6, 0.01)
    assert sk[0] == k2
    np.testing.assert_allclose(w_bu, expected, rtol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(w_bu, axis=1), 1.0, rtol=1e-6)


def test_sleep_moves_bu_toward_generated_input():
    # the corrected sign makes the winner's row point more toward z^r than before
    rng = np.random.default_rng(1)
    w_bu = rng.random((12, 6)).astype(np.float32)
    w_bu /= np.linalg.norm(w_bu, axis=1, keepdims=True)
    w_td = rng.random((6, 12)).astype(np.float32)
    z_r = w_td @ K.blob((3, 4), 5, 0.6)
    k = int(np.argmax(w_bu @ z_r))
    before = w_bu[k] @ z_r / np.linalg.norm(z_r)
    K.train_single(w_bu, w_td, np.zeros((1, 6), np.float32), np.zeros(1), np.array([0.2]),
                   np.array([5]), (3, 4), 1.0, 0.6, 0.01)
    assert w_bu[k] @ z_r / np.linalg.norm(z_r) > before


#: one HM step on a 1 x 2 grid; the sleep blob at centre 0 with sigma 0.5 is unit 0 alone
HM_RATES = dict(beta=2.0, n=64.0, decay=0.015, eta=0.1, eps=0.2)


def _hm_case():
    """W^bu (2, 2), W^td (2, 2) and one input z (1, 2), float32."""
    w_bu = np.array([[0.5, 0.0], [0.0, 1.0]], np.float32)
    w_td = np.array([[0.2, 0.1], [0.3, 0.4]], np.float32)
    return w_bu, w_td, np.array([[1.0, 0.0]], np.float32)


def _hm_by_hand(w_bu, w_td, z, rule="toward", gated=False, wake=None):
    """The step written out in float64: Eq. (1) + decay, then Eq. (2) + decay.

    ``wake``: the wake code Eq. (1) uses instead of r^s (the binary units of a probe).
    """
    beta, n, decay, eta, eps = (HM_RATES[k] for k in ("beta", "n", "decay", "eta", "eps"))
    bu, td = w_bu.astype(np.float64), w_td.astype(np.float64)
    r_s = np.exp(beta * (bu @ z[0])) / (np.exp(beta * (bu @ z[0])) + n)
    h = r_s if wake is None else np.asarray(wake, np.float64)
    g_td = h[None, :] if gated in (True, "td") else 1.0
    td = np.maximum(td + eta * (np.outer(z[0] - td @ h, h) - decay * g_td * td), 0)
    r_r = np.array([1.0, 0.0])
    z_r = td @ r_r
    r_t = np.exp(beta * (bu @ z_r)) / (np.exp(beta * (bu @ z_r)) + n)
    g_bu = r_t[:, None] if gated in (True, "bu") else 1.0
    if rule == "delta":
        drive = np.outer(r_r - r_t, z_r)
    else:                        # "toward", or "printed": its printed sign, (w - z^r)
        drive = r_t[:, None] * (z_r[None, :] - bu) * (-1.0 if rule == "printed" else 1.0)
    return np.maximum(bu + eps * (drive - decay * g_bu * bu), 0), td, r_s


def _hm_kernel_step(w_bu, w_td, z, **options):
    r = HM_RATES
    return K.train_hm(w_bu, w_td, z, np.array([r["eta"]]), np.array([r["eps"]]), np.array([0]),
                      (1, 2), r["beta"], r["n"], r["decay"], 0.5, **options)


def test_train_hm_by_hand():
    w_bu, w_td, z = _hm_case()
    bu, td, r_s = _hm_by_hand(w_bu, w_td, z)
    m = _hm_kernel_step(w_bu, w_td, z)
    np.testing.assert_allclose(w_td, td, rtol=1e-5)
    np.testing.assert_allclose(w_bu, bu, rtol=1e-5)
    assert m[0] == pytest.approx(r_s.mean(), rel=1e-5)


def test_train_hm_delta_rule_by_hand():
    """eq2_rule='delta': the wake-sleep delta rule, W^bu learns to reproduce the dream's code,
    Delta w^bu_ji = eps ((r^r_j - r~_j) z^r_i - decay w^bu_ji)."""
    w_bu, w_td, z = _hm_case()
    bu, td, _ = _hm_by_hand(w_bu, w_td, z, rule="delta")
    _hm_kernel_step(w_bu, w_td, z, eq2_rule="delta")
    np.testing.assert_allclose(w_td, td, rtol=1e-5)
    np.testing.assert_allclose(w_bu, bu, rtol=1e-5)
    # the blob's unit gains weight toward the dream, the other loses it
    assert w_bu[0, 1] > 0 and w_bu[1, 1] < 1.0
    with pytest.raises(ValueError, match="eq2_rule"):
        _hm_kernel_step(w_bu, w_td, z, eq2_rule="sideways")


def test_train_hm_printed_sign_by_hand():
    """eq2_rule='printed' (the HM area's eq2_sign='printed'): Eq. (2) with its printed sign,
    Delta w^bu_ji = eps (r~_j (w^bu_ji - z^r_i) - decay w^bu_ji): away from the dream, and the
    decay still a decay."""
    w_bu, w_td, z = _hm_case()
    bu, td, _ = _hm_by_hand(w_bu, w_td, z, rule="printed")
    toward = (w_bu.copy(), w_td.copy())
    _hm_kernel_step(w_bu, w_td, z, eq2_rule="printed")
    np.testing.assert_allclose(w_td, td, rtol=1e-5)
    np.testing.assert_allclose(w_bu, bu, rtol=1e-5)
    _hm_kernel_step(*toward, z)
    # unit 1's row (0, 1) against the dream z^r = W^td r^r = (0.2.., 0.3..): the printed sign
    # moves its second weight up where "toward" moves it down, and its first stays at 0
    assert w_bu[1, 1] > 1.0 > toward[0][1, 1] and w_bu[1, 0] == 0.0 < toward[0][1, 0]


def test_train_hm_wake_sample_by_hand():
    """wake_sample (a probe's reading): Eq. (1) learns from binary units drawn with
    probability r^s; a unit not drawn keeps its W^td column but for the decay."""
    w_bu, w_td, z = _hm_case()
    _, _, r_s = _hm_by_hand(w_bu, w_td, z)
    for seed in range(1000):     # a seed that draws unit 0 and not unit 1 (r^s 0.04, 0.015)
        if list(np.random.default_rng(seed).random(2) < r_s) == [True, False]:
            break
    else:
        pytest.fail("no seed draws unit 0 alone")
    bu, td, _ = _hm_by_hand(w_bu, w_td, z, rule="delta", wake=[1.0, 0.0])
    before = w_td.copy()
    _hm_kernel_step(w_bu, w_td, z, eq2_rule="delta", wake_sample=np.random.default_rng(seed))
    np.testing.assert_allclose(w_td, td, rtol=1e-5)
    np.testing.assert_allclose(w_bu, bu, rtol=1e-5)
    decayed = before[:, 1] * (1 - HM_RATES["eta"] * HM_RATES["decay"])
    np.testing.assert_allclose(w_td[:, 1], decayed, rtol=1e-5)


@pytest.mark.parametrize("rule", ["toward", "delta"])
def test_train_hm_gated_decay_by_hand(rule):
    """gated=True (decay_mode='gated'): the decay is multiplied by the unit's activity,
    eta r^s_j (... - decay w^td_ij) in Eq. (1) and eps r~_j (... - decay w^bu_ji) in Eq. (2)."""
    w_bu, w_td, z = _hm_case()
    bu, td, _ = _hm_by_hand(w_bu, w_td, z, rule=rule, gated=True)
    ungated = (w_bu.copy(), w_td.copy())
    _hm_kernel_step(w_bu, w_td, z, eq2_rule=rule, gated=True)
    np.testing.assert_allclose(w_td, td, rtol=1e-5)
    np.testing.assert_allclose(w_bu, bu, rtol=1e-5)
    _hm_kernel_step(*ungated, z, eq2_rule=rule)
    # the gated decay takes less: every weight ends at least as large
    assert (w_td >= ungated[1] - 1e-7).all() and (w_td > ungated[1] + 1e-6).any()
    assert (w_bu >= ungated[0] - 1e-7).all() and (w_bu > ungated[0] + 1e-6).any()


@pytest.mark.parametrize("which", ["td", "bu"])
def test_train_hm_decay_gated_in_one_equation_by_hand(which):
    """gated="td" / "bu" (a probe's reading): the decay is gated in Eq. (1) or Eq. (2) only.
    The gated equation's weights decay less than the ungated step's; with "bu", Eq. (1)'s
    weights are exactly the ungated step's (with "td", Eq. (2) sees the new W^td)."""
    w_bu, w_td, z = _hm_case()
    bu, td, _ = _hm_by_hand(w_bu, w_td, z, rule="delta", gated=which)
    ungated = (w_bu.copy(), w_td.copy())
    _hm_kernel_step(w_bu, w_td, z, eq2_rule="delta", gated=which)
    np.testing.assert_allclose(w_td, td, rtol=1e-5)
    np.testing.assert_allclose(w_bu, bu, rtol=1e-5)
    _hm_kernel_step(*ungated, z, eq2_rule="delta")
    gated_w, ungated_w = (w_td, ungated[1]) if which == "td" else (w_bu, ungated[0])
    # the gated decay takes less in its own equation ...
    assert (gated_w >= ungated_w - 1e-7).all() and (gated_w > ungated_w + 1e-6).any()
    if which == "bu":     # ... and Eq. (1), which comes first, is the ungated step's
        np.testing.assert_array_equal(w_td, ungated[1])


def test_train_hm_refuses_an_unknown_gate():
    w_bu, w_td, z = _hm_case()
    with pytest.raises(ValueError, match="gated must be"):
        _hm_kernel_step(w_bu, w_td, z, eq2_rule="delta", gated="both")


def test_train_som_by_hand():
    gs = (1, 3)
    w = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], np.float32)
    i = np.array([[0.9, 1.2]], np.float32)
    alpha, sigma = 0.5, 1.0
    expected = w.astype(np.float64).copy()
    k = 1
    for j in range(3):
        expected[j] += alpha * np.exp(-((j - k) ** 2) / 2) * (i[0] - expected[j])
    win = K.train_som(w, i, np.array([alpha]), np.array([sigma]), gs, 0.01)
    assert win[0] == 1
    np.testing.assert_allclose(w, expected, rtol=1e-6)


def test_shapes_are_checked():
    w_bu = np.ones((6, 4), np.float32)
    with pytest.raises(ValueError, match="w_td"):
        K.train_single(w_bu, np.ones((6, 4), np.float32), np.ones((1, 4), np.float32),
                       np.ones(1), np.ones(1), np.zeros(1, np.int64), (2, 3), 1, 1, 0.01)
    with pytest.raises(ValueError, match="grid_shape"):
        K.train_single(w_bu, np.ones((4, 6), np.float32), np.ones((1, 4), np.float32),
                       np.ones(1), np.ones(1), np.zeros(1, np.int64), (2, 2), 1, 1, 0.01)
