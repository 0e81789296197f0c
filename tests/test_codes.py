"""The student's codes (issue 2): vision, motor, language, decoding and `mirrorbot code`."""
import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mirrorbot_sim import frame
from mirrorbot_student import codes, phonemes
from mirrorbot_student.codes import UncodableWordError

REPO = Path(__file__).resolve().parents[1]
MIRRORBOT = Path(sys.executable).parent / "mirrorbot"


# ---------------------------------------------------------------- layout
def test_sizes_and_slices_partition_z():
    assert (codes.VISION_SIZE, codes.MOTOR_SIZE, codes.LANGUAGE_SIZE, codes.INPUT_SIZE) == (
        96, 4, 80, 180
    )
    idx = np.arange(codes.INPUT_SIZE)
    parts = [idx[codes.VISION], idx[codes.MOTOR], idx[codes.LANGUAGE]]
    assert [len(p) for p in parts] == [96, 4, 80]
    assert np.array_equal(np.concatenate(parts), idx)


# ---------------------------------------------------------------- vision
@pytest.mark.parametrize("ix,iy,iphi", [(0, 0, 0), (35, 35, 23), (10, 17, 12), (20, 18, 5)])
def test_vision_peak_is_one_on_the_unit_of_an_exact_centre(ix, iy, iphi):
    x, y, phi = frame.bin_centres(ix, iy, iphi)
    v = codes.vision_code(float(x), float(y), float(phi))
    assert v.shape == (96,) and v.dtype == np.float32
    for sl, i in ((codes.VISION_X, ix), (codes.VISION_Y, iy), (codes.VISION_PHI, iphi)):
        part = v[sl]
        assert np.argmax(part) == i
        assert part[i] == pytest.approx(1.0, abs=1e-6)
        # one unit spacing away the Gaussian (sigma = 1 unit) is exp(-1/2)
        if 0 < i < len(part) - 1:
            assert part[i - 1] == pytest.approx(math.exp(-0.5), rel=1e-5)
            assert part[i + 1] == pytest.approx(math.exp(-0.5), rel=1e-5)


def test_vision_paper_layout_wall_first_unit_centre_middle_unit():
    # near the front wall -> first x unit; far from it -> last; y = 0 -> between units 17, 18;
    # phi = 0 -> the centre unit 12 (paper section 5.2)
    near, far = codes.vision_code(0.1, 0.0, 0.0), codes.vision_code(1.9, 0.0, 0.0)
    assert np.argmax(near[codes.VISION_X]) == 0 and np.argmax(far[codes.VISION_X]) == 35
    yc = near[codes.VISION_Y]
    assert set(np.argsort(yc)[-2:]) == {17, 18} and yc[17] == pytest.approx(yc[18])
    assert np.argmax(near[codes.VISION_PHI]) == 12


def test_vision_values_in_unit_interval_and_peak_below_one_between_units():
    rng = np.random.default_rng(1)
    n = 2000
    v = codes.vision_code(rng.uniform(0, 2, n), rng.uniform(-1, 1, n), rng.uniform(-720, 720, n))
    assert v.shape == (n, 96) and v.dtype == np.float32
    assert v.min() >= 0.0 and v.max() <= 1.0
    # halfway between two x units the two neighbours tie below 1
    x = 0.5 * (frame.X_CENTRES[3] + frame.X_CENTRES[4])
    vx = codes.vision_code(float(x), 0.0, 0.0)[codes.VISION_X]
    assert vx[3] == pytest.approx(vx[4]) and vx.max() < 0.95


def test_vision_phi_is_circular():
    a = codes.vision_code(1.0, 0.0, -180.0)[codes.VISION_PHI]
    b = codes.vision_code(1.0, 0.0, 180.0)[codes.VISION_PHI]
    c = codes.vision_code(1.0, 0.0, 540.0)[codes.VISION_PHI]
    np.testing.assert_allclose(a, b, atol=1e-6)
    np.testing.assert_allclose(a, c, atol=1e-6)
    # -180 (unit 0) and 165 (unit 23) are neighbours: 172.5 deg excites both equally
    m = codes.vision_code(1.0, 0.0, 172.5)[codes.VISION_PHI]
    assert m[0] == pytest.approx(m[23]) and m[0] > 0.5
    assert m[11] < 1e-6


def test_vision_vectorised_matches_scalar_and_world_matches_perceived():
    rng = np.random.default_rng(2)
    n = 50
    pose = np.stack(
        [rng.uniform(-0.9, 0.9, n), rng.uniform(-0.9, 0.9, n), rng.uniform(-4, 4, n)], 1
    )
    batch = codes.vision_code_world(pose)
    assert batch.shape == (n, 96)
    x, y, phi = frame.world_to_perceived(pose[:, 0], pose[:, 1], pose[:, 2])
    np.testing.assert_allclose(batch, codes.vision_code(x, y, phi), atol=1e-6)
    for i in range(n):
        np.testing.assert_allclose(batch[i], codes.vision_code_world(pose[i]), atol=1e-5)
        np.testing.assert_allclose(
            batch[i], codes.vision_code(float(x[i]), float(y[i]), float(phi[i])), atol=1e-5
        )
    # the robot at the table, facing it: x unit 0, y centre, phi centre unit
    v = codes.vision_code_world((0.0, frame.LIMIT, math.pi / 2))
    assert np.argmax(v[codes.VISION_X]) == 0 and np.argmax(v[codes.VISION_PHI]) == 12


@pytest.mark.parametrize("args,match", [
    ((float("nan"), 0.0, 0.0), "finite"),
    ((0.5, float("inf"), 0.0), "finite"),
    ((0.5, 0.0, float("-inf")), "finite"),
    ((2.5, 0.0, 0.0), "x=2.5 is outside the arena"),
    ((-0.1, 0.0, 0.0), "x=-0.1 is outside"),
    ((0.5, 1.2, 0.0), "y=1.2 is outside"),
    ((np.array([0.5, 3.0]), np.zeros(2), np.zeros(2)), "x=3 is outside"),
    ((np.zeros(2), np.zeros(3), np.zeros(2)), "same shape"),
    (("a", 0.0, 0.0), "x must be a number"),
])
def test_vision_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        codes.vision_code(*args)


def test_vision_world_bad_pose():
    with pytest.raises(ValueError, match="pose must be"):
        codes.vision_code_world((0.0, 0.0))
    with pytest.raises(ValueError, match="finite"):
        codes.vision_code_world((0.0, float("nan"), 0.0))


# ---------------------------------------------------------------- motor
def test_motor_one_hot_in_frame_order():
    for a in (frame.FORWARD, frame.BACKWARD, frame.TURN_RIGHT, frame.TURN_LEFT):
        m = codes.motor_code(a)
        assert m.shape == (4,) and m.sum() == 1 and m[a] == 1
    batch = codes.motor_code(np.array([3, 0, 2, 1, 0]))
    assert batch.shape == (5, 4)
    assert np.array_equal(batch.argmax(1), [3, 0, 2, 1, 0]) and np.all(batch.sum(1) == 1)
    batch[0, 0] = 7  # a copy: the shared identity table is untouched
    assert codes.motor_code(0)[0] == 1


@pytest.mark.parametrize("bad", [4, -1, 1.5, "forward", None, True, np.array([0, 9])])
def test_motor_bad_action(bad):
    with pytest.raises(ValueError, match="action must be"):
        codes.motor_code(bad)


# ---------------------------------------------------------------- phoneme table
def test_phoneme_table_46_distinct_binary_patterns_of_20_features():
    symbols, features, patterns, _ = phonemes.feature_table()
    assert len(symbols) == len(set(symbols)) == 46
    assert len(features) == len(set(features)) == 20
    assert patterns.shape == (46, 20) and set(np.unique(patterns)) <= {0, 1}
    assert len({tuple(p) for p in patterns}) == 46
    # every feature is used, and none is on for every phoneme
    assert np.all(patterns.sum(0) > 0) and np.all(patterns.sum(0) < 46)


def _hamming(a, b):
    return int(np.sum(phonemes.phoneme_pattern(a) != phonemes.phoneme_pattern(b)))


def test_similar_phonemes_have_similar_patterns():
    # voicing pairs differ in one feature; a consonant and a vowel in many
    for u, v in [
        ("p", "b"), ("t", "d"), ("k", "g"), ("f", "v"), ("s", "z"), ("ʃ", "ʒ"), ("tʃ", "dʒ")
    ]:
        assert _hamming(u, v) == 1
    assert _hamming("p", "b") < _hamming("p", "iː")
    assert _hamming("iː", "ɪ") < _hamming("iː", "k")
    assert _hamming("m", "n") < _hamming("m", "s")
    # on average, consonant-consonant and vowel-vowel pairs are closer than consonant-vowel pairs
    symbols, _, patterns, _ = phonemes.feature_table()
    vowel = patterns[:, 0] == 1  # 'syl' (incl. the syllabic consonants)
    within, across = [], []
    for i, j in itertools.combinations(range(46), 2):
        d = np.sum(patterns[i] != patterns[j])
        (within if vowel[i] == vowel[j] else across).append(d)
    assert np.mean(within) < np.mean(across)


def test_shipped_table_matches_its_generator_when_panphon_is_available():
    pytest.importorskip("panphon")
    r = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "make_phoneme_table.py"), "--check"],
        capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stdout + r.stderr


# ---------------------------------------------------------------- words
def test_fig6_words():
    assert codes.phonemes("go") == ["g", "əʊ"]
    assert codes.phonemes("pick") == ["p", "ɪ", "k"]
    assert codes.phonemes("lift") == ["l", "ɪ", "f", "t"]
    for w in codes.WORDS:
        c = codes.language_code(w)
        assert c.shape == (80,) and c.dtype == np.float32 and set(np.unique(c)) <= {0.0, 1.0}
        ph = codes.phonemes(w)
        slots = c.reshape(4, 20)
        for s in range(4):
            if s < len(ph):
                assert np.array_equal(slots[s], phonemes.phoneme_pattern(ph[s]))
            else:
                assert not slots[s].any()  # 'go': trailing slots zero
    # 'pick' and 'lift' share their vowel in slot 2
    assert np.array_equal(codes.language_code("pick")[20:40], codes.language_code("lift")[20:40])
    assert len({codes.language_code(w).tobytes() for w in codes.WORDS}) == 3


def test_language_code_cached_read_only_and_case_insensitive():
    a = codes.language_code("pick")
    assert a is codes.language_code("pick")
    assert np.array_equal(a, codes.language_code("  PICK "))
    with pytest.raises(ValueError):
        a[0] = 5.0


def test_any_dictionary_word_is_codable_with_british_mapping():
    # words outside the built-in cache come from the shipped CMU dictionary
    assert codes.phonemes("hot") == ["h", "ɒ", "t"]      # AA spelled o -> lot vowel
    assert codes.phonemes("car") == ["k", "ɑː"]          # non-rhotic r
    assert codes.phonemes("near") == ["n", "ɪə"]         # centring diphthong
    assert codes.phonemes("button") == ["b", "ʌ", "t", "n̩"]  # syllabic n
    assert codes.phonemes("the") == ["ð", "ə"]
    assert codes.language_code("dog").reshape(4, 20)[3].sum() == 0


@pytest.mark.parametrize("word,reason", [
    ("", "empty"),
    ("   ", "empty"),
    ("go2", "letters a-z"),
    ("go pick", "letters a-z"),
    ("qzxvw", "not in the CMU Pronouncing Dictionary"),
    ("elephant", "phonemes .* 4 phoneme slots"),
    (42, "must be a string"),
])
def test_uncodable_words(word, reason):
    with pytest.raises(UncodableWordError, match=reason):
        codes.language_code(word)
    assert issubclass(UncodableWordError, ValueError)


def test_language_codes_vectorised_and_encode():
    words = ["lift", "go", "go", "pick"]
    batch = codes.language_codes(words)
    assert batch.shape == (4, 80)
    for row, w in zip(batch, words):
        assert np.array_equal(row, codes.language_code(w))
    pose = np.array([[0.0, 0.5, 1.0], [0.3, -0.2, -2.0]])
    z = codes.encode(pose, np.array([1, 3]), ["go", "lift"])
    assert z.shape == (2, 180)
    np.testing.assert_allclose(z[:, codes.VISION], codes.vision_code_world(pose))
    assert np.array_equal(z[:, codes.MOTOR].argmax(1), [1, 3])
    assert np.array_equal(z[1, codes.LANGUAGE], codes.language_code("lift"))
    one = codes.encode(pose[0], 2, "pick")
    assert one.shape == (180,) and np.allclose(one, np.concatenate(
        [codes.vision_code_world(pose[0]), codes.motor_code(2), codes.language_code("pick")]))


# ---------------------------------------------------------------- decoding
def test_decode_round_trip_and_confidence():
    for w in codes.WORDS:
        word, conf = codes.decode_word(codes.language_code(w))
        assert word == w and conf == pytest.approx(1.0)
    rng = np.random.default_rng(3)
    noisy = codes.language_code("lift") + rng.normal(0, 0.15, 80)
    word, conf = codes.decode_word(noisy)
    assert word == "lift" and 0.0 < conf < 1.0
    # halfway between two words: no confidence; nearer one: more confidence
    mid = 0.5 * (codes.language_code("pick") + codes.language_code("lift"))
    assert codes.decode_word(mid)[1] == pytest.approx(0.0, abs=1e-9)
    nearer = 0.7 * codes.language_code("pick") + 0.3 * codes.language_code("lift")
    w2, c2 = codes.decode_word(nearer)
    assert w2 == "pick" and 0.0 < c2 < 1.0
    assert (
        codes.decode_word(0.9 * codes.language_code("pick") + 0.1 * codes.language_code("lift"))[1]
        > c2
    )


def test_decode_batch_other_words_and_metrics():
    acts = np.stack(
        [codes.language_code("go"), codes.language_code("lift"), 0.3 * codes.language_code("pick")]
    )
    words, conf = codes.decode_word(acts)
    assert list(words) == ["go", "lift", "pick"] and conf.shape == (3,)
    assert np.all((conf >= 0) & (conf <= 1))
    # a scaled-down activation: cosine is scale-free, so it stays fully confident
    w, c = codes.decode_word(0.3 * codes.language_code("pick"), metric="cosine")
    assert w == "pick" and c == pytest.approx(1.0)
    assert codes.decode_word(codes.language_code("stop"), words=("go", "stop", "turn")) == (
        "stop", 1.0
    )
    # a single candidate competes with silence
    assert codes.decode_word(codes.language_code("go"), words=("go",)) == ("go", 1.0)
    assert codes.decode_word(np.zeros(80), words=("go",))[1] == 0.0


@pytest.mark.parametrize("act,kw,match", [
    (np.zeros(79), {}, r"shape \(80,\)"),
    (np.zeros((2, 3, 80)), {}, "shape"),
    (np.full(80, np.nan), {}, "finite"),
    (np.zeros(80), {"words": ()}, "at least one"),
    (np.zeros(80), {"metric": "manhattan"}, "metric"),
])
def test_decode_bad_input(act, kw, match):
    with pytest.raises(ValueError, match=match):
        codes.decode_word(act, **kw)


def test_decode_unknown_candidate_word():
    with pytest.raises(UncodableWordError):
        codes.decode_word(np.zeros(80), words=("go", "qzxvw"))


# ---------------------------------------------------------------- CLI
def _run(*args):
    return subprocess.run(
        [str(MIRRORBOT), "code", *args], capture_output=True, text=True, timeout=60
    )


def test_cli_word_text_and_json():
    r = _run("--word", "lift")
    assert r.returncode == 0, r.stderr
    assert "/l ɪ f t/" in r.stdout
    rows = [ln.split() for ln in r.stdout.splitlines() if ln.strip()[:1].isdigit()]
    assert len(rows) == 4
    grid = np.array([[int(v) for v in row[2:]] for row in rows])
    assert np.array_equal(grid.reshape(-1), codes.language_code("lift").astype(int))
    j = json.loads(_run("--word", "go", "--json").stdout)
    assert j["phonemes"] == ["g", "əʊ"] and len(j["features"]) == 20
    assert np.array_equal(np.array(j["code"]).reshape(-1), codes.language_code("go"))


def test_cli_pose_text_and_json():
    j = json.loads(_run("--pose", "0.5", "-0.2", "30", "--json").stdout)
    assert j["frame"] == "perceptual" and len(j["code"]) == 96
    np.testing.assert_allclose(j["code"], codes.vision_code(0.5, -0.2, 30.0), atol=1e-5)
    r = _run("--pose", "0.1", "0", "0")
    assert r.returncode == 0 and "peak unit 0" in r.stdout and "peak unit 12 at 0 deg" in r.stdout
    assert "PERCEPTUAL" in _run("--help").stdout


@pytest.mark.parametrize("args,needle", [
    (("--word", "elephant"), "phoneme slots"),
    (("--word", "x1"), "letters a-z"),
    (("--pose", "5", "0", "0"), "outside the arena"),
    (("--pose", "a", "0", "0"), "must be a number"),
    (("--pose", "nan", "0", "0"), "finite"),
    ((), "required"),
])
def test_cli_bad_input_exit_2_without_traceback(args, needle):
    r = _run(*args)
    assert r.returncode == 2
    assert needle in r.stderr and "Traceback" not in r.stderr


def test_importing_codes_does_not_load_the_dictionary():
    code = ("import mirrorbot_student.codes as c, mirrorbot_student.phonemes as p; "
            "c.language_code('pick'); c.decode_word(c.language_code('go')); "
            "print(p._cmudict.cache_info().currsize)")
    r = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=REPO
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "0"


def test_arpabet_mapping_rules():
    to = phonemes.arpabet_to_phonemes
    assert to(["HH", "ER1", "IY0"], "hurry") == ["h", "ɜː", "r", "ɪ"]  # linking r, final IY0 -> ɪ
    assert to(["B", "ER1", "D"], "bird") == ["b", "ɜː", "d"]             # no r before a consonant
    assert to(["F", "AA1", "DH", "ER0"], "father") == ["f", "ɑː", "ð", "ə"]
    assert to(["D", "AO1", "G"], "dog") == ["d", "ɒ", "g"]
    assert to(["L", "AO1"], "law") == ["l", "ɔː"]
    assert to(["K", "AH1", "P"], "cup") == ["k", "ʌ", "p"]
    assert to(["L", "EH1", "M", "AH0", "N"], "lemon")[-2:] == ["ə", "n"]  # no syllabic n after m
    assert to(["HH", "EH1", "R"], "hair") == ["h", "eə"]
    assert to(["V", "EH1", "R", "IY0"], "very") == ["v", "e", "r", "ɪ"]   # r before a vowel stays
    with pytest.raises(ValueError, match="unknown ARPAbet symbol 'QQ'"):
        to(["QQ"])
    for arpa in phonemes.BUILTIN_PRONUNCIATIONS.values():  # every output is a table phoneme
        for ph in to(arpa.split()):
            phonemes.phoneme_pattern(ph)
    with pytest.raises(ValueError, match="unknown phoneme"):
        phonemes.phoneme_pattern("x")


def test_batch_codes_write_into_out():
    z = np.full((3, codes.INPUT_SIZE), -1.0, dtype=np.float32)
    pose = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 1.0], [-0.5, -0.9, 3.0]])
    res = codes.vision_code_world(pose, out=z[:, codes.VISION])
    assert np.shares_memory(res, z)
    np.testing.assert_allclose(z[:, codes.VISION], codes.vision_code_world(pose))
    codes.language_codes(["go", "lift", "go"], out=z[:, codes.LANGUAGE])
    assert np.array_equal(z[2, codes.LANGUAGE], codes.language_code("go"))
    assert np.all(z[:, codes.MOTOR] == -1.0)  # untouched
    with pytest.raises(ValueError, match="out must"):
        codes.vision_code_world(pose, out=np.zeros((2, 96), np.float32))


def test_word_only_units_are_on_for_their_word_alone():
    on = np.stack([codes.language_code(w) > 0 for w in codes.WORDS])
    units = codes.word_only_units()
    assert len(units) == len(codes.WORDS) == 3
    for w, u in enumerate(units):
        assert len(u) > 0 and on[w, u].all() and not np.delete(on, w, axis=0)[:, u].any()
        rest = np.setdiff1d(np.arange(80), u)      # every other unit is off or shared
        assert not (on[w, rest] & ~np.delete(on, w, axis=0)[:, rest].any(axis=0)).any()
    # a word against itself has no unit of its own
    assert [len(u) for u in codes.word_only_units(["go", "go"])] == [0, 0]
