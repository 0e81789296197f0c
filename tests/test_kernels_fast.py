"""Fast (Numba) kernels against the plain NumPy reference: same winners, same weights.

The fast kernels restrict work to the truncated envelope/neighbourhood window and
reorder sums, so agreement is to rounding (1e-5), with identical winners, over the
first 2,000 steps from the same weights, inputs and sleep centres.
"""
import subprocess
import sys

import numpy as np
import pytest

from mirrorbot_student import kernels as ref
from mirrorbot_student import kernels_fast as fast

T = 2000


def _stream(rng, n):
    """Realistic inputs z (n, 180): vision bumps of a random walk, one-hot motor, word code."""
    from mirrorbot_student import codes
    x = np.clip(1.0 + np.cumsum(rng.normal(0, 0.05, n)), 0.05, 1.95)
    y = np.clip(np.cumsum(rng.normal(0, 0.05, n)), -0.95, 0.95)
    phi = (np.cumsum(rng.normal(0, 15, n)) + 180) % 360 - 180
    vision = codes.vision_code(x, y, phi)
    motor = np.eye(4, dtype=np.float32)[rng.integers(0, 4, n)]
    words = np.array(codes.WORDS)[(np.arange(n) // 25) % 3]
    language = np.stack([codes.language_code(w) for w in words])
    return np.ascontiguousarray(np.hstack([vision, motor, language]), dtype=np.float32)


@pytest.fixture(scope="module")
def stream():
    return _stream(np.random.default_rng(42), T)


def _single_case(rng, Z, grid=(16, 48), init_td=0.01):
    H, D = grid[0] * grid[1], Z.shape[1]
    w_bu = rng.random((H, D)).astype(np.float32)
    w_bu /= np.linalg.norm(w_bu, axis=1, keepdims=True)
    w_td = (rng.random((D, H)) * init_td).astype(np.float32)
    n = len(Z)
    eta = np.full(n, 0.001, np.float32)
    eta[rng.random(n) < 0.1] *= 5                     # motor-change boost
    eps = np.full(n, 0.01, np.float32)
    centres = rng.integers(0, H, n).astype(np.int64)
    return w_bu, w_td, eta, eps, centres


@pytest.mark.parametrize("sigma_wake,trunc", [(1.0, 0.01), (2.0, 1e-3), (1.0, 1e-6), (1.0, 0.0)])
def test_single_matches_reference(stream, sigma_wake, trunc):
    rng = np.random.default_rng(1)
    w_bu, w_td, eta, eps, c = _single_case(rng, stream)
    a_bu, a_td, b_bu, b_td = w_bu.copy(), w_td.copy(), w_bu.copy(), w_td.copy()
    wr, sr = ref.train_single(a_bu, a_td, stream, eta, eps, c, (16, 48), sigma_wake, 1.0, trunc)
    wf, sf = fast.train_single(b_bu, b_td, stream, eta, eps, c, (16, 48), sigma_wake, 1.0, trunc)
    np.testing.assert_array_equal(wf, wr)
    np.testing.assert_array_equal(sf, sr)
    np.testing.assert_allclose(b_bu, a_bu, atol=1e-5, rtol=0)
    np.testing.assert_allclose(b_td, a_td, atol=1e-5, rtol=0)
    # the run really learned something (weights moved, several winners)
    assert np.abs(b_td - w_td).max() > 1e-3
    assert len(np.unique(wf)) > 10


def test_single_in_chunks_equals_one_call(stream):
    """Calling the kernel block by block (as the estimators do) is the same as one call."""
    rng = np.random.default_rng(2)
    w_bu, w_td, eta, eps, c = _single_case(rng, stream[:600])
    a = (w_bu.copy(), w_td.copy())
    b = (w_bu.copy(), w_td.copy())
    w1, _ = fast.train_single(*a, stream[:600], eta, eps, c, (16, 48), 1.0, 1.0, 0.01)
    parts = [fast.train_single(*b, stream[s:s + 200], eta[s:s + 200], eps[s:s + 200],
                               c[s:s + 200], (16, 48), 1.0, 1.0, 0.01)[0] for s in (0, 200, 400)]
    np.testing.assert_array_equal(np.concatenate(parts), w1)
    np.testing.assert_allclose(b[0], a[0], atol=1e-6)
    np.testing.assert_allclose(b[1], a[1], atol=1e-6)


def test_single_ties_pick_the_first_unit():
    """All-equal activations (wake and sleep) pick unit 0, as np.argmax does."""
    H, D = 12, 5
    w_bu = np.full((H, D), 1 / np.sqrt(D), np.float32)
    w_td = np.full((D, H), 0.2, np.float32)
    one = np.ones(1, np.float32)
    for kern in (ref, fast):
        wk, sk = kern.train_single(w_bu.copy(), w_td.copy(), np.ones((1, D), np.float32),
                                   0.1 * one, 0.2 * one, np.array([5]), (3, 4), 1.0, 1.0, 0.01)
        assert wk[0] == 0 and sk[0] == 0


def test_single_corner_blobs_and_negative_start_weights():
    """Blobs and envelopes cut at the grid corners; negative initial weights far outside
    the first window are clipped at the first step like the reference's global clip."""
    rng = np.random.default_rng(6)
    grid = (4, 6)
    H, D = 24, 7
    w_bu = rng.random((H, D)).astype(np.float32)
    w_bu /= np.linalg.norm(w_bu, axis=1, keepdims=True)
    w_td = rng.random((D, H)).astype(np.float32)
    w_td[:, -1] = -0.3
    w_bu[-1, :] = -0.1
    Z = rng.random((40, D)).astype(np.float32)
    Z[:, -1] = 0
    n = len(Z)
    eta = np.full(n, 0.05, np.float32)
    eps = np.full(n, 0.1, np.float32)
    c = np.where(np.arange(n) % 2 == 0, 0, H - 1).astype(np.int64)
    a = (w_bu.copy(), w_td.copy())
    b = (w_bu.copy(), w_td.copy())
    wr, sr = ref.train_single(*a, Z, eta, eps, c, grid, 1.0, 1.0, 0.01)
    wf, sf = fast.train_single(*b, Z, eta, eps, c, grid, 1.0, 1.0, 0.01)
    np.testing.assert_array_equal(wf, wr)
    np.testing.assert_array_equal(sf, sr)
    np.testing.assert_allclose(b[0], a[0], atol=1e-5)
    np.testing.assert_allclose(b[1], a[1], atol=1e-5)
    assert b[0].min() >= 0 and b[1].min() >= 0


def _hm_both(stream, seed, init_bu, init_td, sigma_sleep, boost=False, corners=False, **options):
    """Train a 32 x 32 HM area on the stream with both kernels and check they agree.

    Returns the starting W^bu, W^td and the fast kernel's trained pair.
    """
    rng = np.random.default_rng(seed)
    Z = np.ascontiguousarray(stream[:, :100])
    H, D = 1024, 100
    w_bu = (rng.random((H, D)) * init_bu).astype(np.float32)
    w_td = (rng.random((D, H)) * init_td).astype(np.float32)
    eta = np.full(T, 0.001, np.float32)
    if boost:
        eta[rng.random(T) < 0.1] *= 5
    eps = np.full(T, 0.01, np.float32)
    c = rng.integers(0, H, T).astype(np.int64)
    if corners:
        c[:4] = (0, H - 1, 31, H - 32)                   # corner blobs
    a = (w_bu.copy(), w_td.copy())
    b = (w_bu.copy(), w_td.copy())
    args = (Z, eta, eps, c, (32, 32), 2.0, 64.0, 0.015, sigma_sleep)
    mr = ref.train_hm(*a, *args, **options)
    mf = fast.train_hm(*b, *args, **options)
    np.testing.assert_allclose(mf, mr, atol=1e-6, rtol=0)
    np.testing.assert_allclose(b[0], a[0], atol=1e-5, rtol=0)
    np.testing.assert_allclose(b[1], a[1], atol=1e-5, rtol=0)
    return (w_bu, w_td), b


def test_hm_matches_reference(stream):
    (_, w_td), (_, td) = _hm_both(stream, 3, 0.01, 0.01, 1.0)
    assert np.abs(td - w_td).max() > 1e-4


@pytest.mark.parametrize("sigma_sleep,init", [(2.0, 0.3), (1.0, 0.01), (3.0, 0.3)])
def test_hm_delta_rule_matches_reference(stream, sigma_sleep, init):
    """eq2_rule='delta' (the wake-sleep delta rule) agrees with the reference."""
    (w_bu, _), b = _hm_both(stream, 4, init, 0.05, sigma_sleep, boost=True, corners=True,
                            eq2_rule="delta")
    assert np.abs(b[0] - w_bu).max() > 1e-3             # W^bu did learn
    with pytest.raises(ValueError, match="eq2_rule"):
        fast.train_hm(*b, stream[:2, :100], np.ones(2), np.ones(2), np.zeros(2, np.int64),
                      (32, 32), 2.0, 64.0, 0.015, 1.0, eq2_rule="sideways")


def test_hm_printed_sign_matches_reference(stream):
    """eq2_rule='printed' (Eq. (2)'s printed sign, the decay kept) agrees with the reference
    and differs from "toward"."""
    _, printed = _hm_both(stream, 6, 0.3, 0.05, 2.0, eq2_rule="printed")
    _, toward = _hm_both(stream, 6, 0.3, 0.05, 2.0, eq2_rule="toward")
    assert np.abs(printed[0] - toward[0]).max() > 1e-3


@pytest.mark.parametrize("rule", ["toward", "delta"])
def test_hm_gated_decay_matches_reference(stream, rule):
    """gated=True (decay_mode='gated') agrees with the reference, and differs from ungated."""
    _, gated = _hm_both(stream, 5, 0.3, 0.05, 2.0, eq2_rule=rule, gated=True)
    _, ungated = _hm_both(stream, 5, 0.3, 0.05, 2.0, eq2_rule=rule)
    assert np.abs(gated[0] - ungated[0]).max() > 1e-3   # the gate changes what W^bu learns


def _som_case(rng, stream, n):
    # SOM input = [language | HM activation]; an HM activation of a random HM area
    w_hm = (rng.random((1024, 100)) * 0.2).astype(np.float32)
    r = ref.transfer(stream[:n, :100] @ w_hm.T, 2.0, 64.0)
    I = np.ascontiguousarray(np.hstack([stream[:n, 100:], r]), dtype=np.float32)  # noqa: E741
    w = (rng.random((576, I.shape[1])) * 0.01).astype(np.float32)
    alpha = np.full(n, 0.01, np.float32)
    sigma = (12.0 * (0.1 / 12.0) ** np.linspace(0, 1, n)).astype(np.float32)
    return I, w, alpha, sigma


@pytest.mark.parametrize("trunc", [0.01, 0.0])
def test_som_matches_reference(stream, trunc):
    rng = np.random.default_rng(4)
    I, w, alpha, sigma = _som_case(rng, stream, T if trunc else 500)
    a, b = w.copy(), w.copy()
    kr = ref.train_som(a, I, alpha, sigma, (24, 24), trunc)
    kf = fast.train_som(b, I, alpha, sigma, (24, 24), trunc)
    np.testing.assert_array_equal(kf, kr)
    np.testing.assert_allclose(b, a, atol=1e-5, rtol=0)
    assert len(np.unique(kf)) >= 3                  # the map really moved its winners


def test_som_ties_and_corner():
    """Identical weight rows tie: the first unit wins; a corner winner's window is cut."""
    w = np.zeros((9, 4), np.float32)
    w[8] = 1.0                                   # the far corner matches the first input
    I = np.ones((2, 4), np.float32)  # noqa: E741
    a, b = w.copy(), w.copy()
    kr = ref.train_som(a, I, [0.5, 0.5], [1.0, 1.0], (3, 3), 0.05)
    kf = fast.train_som(b, I, [0.5, 0.5], [1.0, 1.0], (3, 3), 0.05)
    assert kf[0] == 8
    np.testing.assert_array_equal(kf, kr)
    np.testing.assert_allclose(b, a, atol=1e-6)
    assert np.all(b[0] == 0) and np.any(b[5] != 0)   # outside vs inside the corner window
    w = np.zeros((9, 4), np.float32)             # all rows tie at the first step
    assert fast.train_som(w, I[:1], [0.5], [1.0], (3, 3), 0.01)[0] == 0


def test_readout_matches_reference():
    """The 'hm-pick' read-out (``omitted_readout``): a sparse code, one-hot targets, boosts."""
    rng = np.random.default_rng(5)
    R = (rng.random((3000, 1024)) ** 40).astype(np.float32)         # mostly near 0, as r^s
    Y = np.eye(4, dtype=np.float32)[rng.integers(0, 4, 3000)]
    eta = np.where(rng.random(3000) < 0.1, 0.05, 0.01).astype(np.float32)
    a, b = np.zeros((4, 1024), np.float32), np.zeros((4, 1024), np.float32)
    ref.train_readout(a, R, Y, eta)
    fast.train_readout(b, R, Y, eta)
    assert np.abs(a).max() > 0.1
    np.testing.assert_allclose(b, a, rtol=1e-4, atol=1e-5)
    with pytest.raises(ValueError, match="do not fit"):
        fast.train_readout(b, R[:, :10], Y, eta)
    with pytest.raises(ValueError, match="float32"):
        fast.train_readout(b.astype(np.float64), R, Y, eta)


def test_bad_input_is_a_clear_value_error():
    w_bu = np.zeros((6, 5), np.float32)
    w_td = np.zeros((5, 6), np.float32)
    Z = np.zeros((2, 5), np.float32)
    r = np.zeros(2, np.float32)
    c = np.zeros(2, np.int64)
    with pytest.raises(ValueError, match="float32"):
        fast.train_single(w_bu.astype(np.float64), w_td, Z, r, r, c, (2, 3), 1, 1, 0.01)
    with pytest.raises(ValueError, match="w_td must have shape"):
        fast.train_single(w_bu, w_td.T.copy(), Z, r, r, c, (2, 3), 1, 1, 0.01)
    with pytest.raises(ValueError, match="grid_shape"):
        fast.train_single(w_bu, w_td, Z, r, r, c, (3, 3), 1, 1, 0.01)
    with pytest.raises(ValueError, match="trunc"):
        fast.train_single(w_bu, w_td, Z, r, r, c, (2, 3), 1, 1, 1.5)
    with pytest.raises(ValueError, match="sleep_centre"):
        fast.train_single(w_bu, w_td, Z, r, r, np.array([0, 6]), (2, 3), 1, 1, 0.01)
    with pytest.raises(ValueError, match="C-contiguous"):
        fast.train_som(np.zeros((5, 6), np.float32).T, np.zeros((2, 5), np.float32), r, r + 1,
                       (2, 3), 0.01)


def test_denormal_inputs_are_flushed_exactly_enough():
    """Denormal inputs (far tails of the vision bumps) are treated as 0: no visible change."""
    rng = np.random.default_rng(5)
    Z = _stream(rng, 50)
    Z[:, 0] = 1e-40                                   # denormal float32 (< TINY)
    w_bu, w_td, eta, eps, c = _single_case(rng, Z)
    a = (w_bu.copy(), w_td.copy())
    b = (w_bu.copy(), w_td.copy())
    wr, _ = ref.train_single(*a, Z, eta, eps, c, (16, 48), 1.0, 1.0, 0.01)
    wf, _ = fast.train_single(*b, Z, eta, eps, c, (16, 48), 1.0, 1.0, 0.01)
    np.testing.assert_array_equal(wf, wr)
    np.testing.assert_allclose(b[1], a[1], atol=1e-6)


def test_import_does_not_compile_or_import_numba():
    code = ("import sys, mirrorbot_student.kernels_fast as k; "
            "assert 'numba' not in sys.modules, 'numba imported'; "
            "assert not k.is_compiled(); print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_aligned_buffers_start_on_64_bytes():
    for shape in ((768, 192), (4, 192), (3,)):
        a = fast._aligned_zeros(shape)
        assert a.shape == shape and a.dtype == np.float32 and a.flags.c_contiguous
        assert a.ctypes.data % 64 == 0 and not a.any()


def test_wide_vectors_only_when_the_user_left_numba_alone():
    """512-bit vectors are chosen before Numba's import, on AVX-512 CPUs, unless the user set
    NUMBA_CPU_FEATURES or MIRRORBOT_VECTOR_BITS=256; the kernels agree with the reference in
    every case (the comparison tests run in this process with whatever was chosen)."""
    import os
    code = ("import os, mirrorbot_student.kernels_fast as k; k._prefer_wide_vectors(); "
            "import llvmlite.binding as l; l.initialize_native_target(); "
            "avx512 = bool(l.get_host_cpu_features().get('avx512f', False)); "
            "f = os.environ.get('NUMBA_CPU_FEATURES'); "
            "print(avx512, f is not None and f.endswith('-prefer-256-bit'))")
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CPU_FEATURES", "MIRRORBOT_VECTOR_BITS")}
    runs = {}
    for name, extra in (("default", {}), ("256", {"MIRRORBOT_VECTOR_BITS": "256"})):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             timeout=120, env={**env, **extra})
        assert out.returncode == 0, out.stderr
        runs[name] = out.stdout.split()
    avx512 = runs["default"][0] == "True"
    assert runs["default"][1] == str(avx512)         # wide vectors exactly where the CPU has them
    assert runs["256"][1] == "False"
    code_keep = "import os, mirrorbot_student.kernels_fast as k; print(k._prefer_wide_vectors())"
    out = subprocess.run([sys.executable, "-c", code_keep], capture_output=True, text=True,
                         timeout=60, env={**env, "NUMBA_CPU_FEATURES": "keep"})
    assert out.returncode == 0 and out.stdout.strip() == "None", out.stderr
