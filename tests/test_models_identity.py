"""Bit-identity of the student models across refactors.

Each scenario trains a model for a few thousand steps with a fixed seed (reference kernels,
plain NumPy) and hashes the learned arrays, ``n_steps_seen_`` and the generator state.  The
expected hashes were recorded from the code *before* the estimator refactor of issue 11
(commit ec0bf54); any change to the learning arithmetic, to the order of the random draws
or to the schedules changes them.  The hierarchical scenarios
go through BLAS matrix products, whose last bits depend on the CPU's vector unit (AVX-512 and
AVX2 machines differ): their digests are kept per arithmetic, named by the digest of the
'hier-paper-fit' scenario. A 'hier-paper-fit' digest that names no recorded arithmetic fails
them all: either the hierarchical learning changed or this is a new kind of CPU; on a new
kind, add its table (the determinism test tells the two apart on any CPU). The other
scenarios agree across the machines seen. Re-record with

    MIRRORBOT_RECORD_CHECKSUMS=1 python -m pytest tests/test_models_identity.py -s

The shipped weight files (bags/weights/*.npz) must load and give the same answers as they
did: their outputs on fixed inputs are kept in tests/data/answers_*.npz (discrete answers
exactly, continuous ones as projections within 1e-4, so any CPU can check them).
"""
import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

from mirrorbot_student import models as Mo

ROOT = Path(__file__).resolve().parents[1]
RECORD = os.environ.get("MIRRORBOT_RECORD_CHECKSUMS") == "1"


@pytest.fixture(scope="module")
def demos():
    from mirrorbot_teacher.sequencer import demonstrations
    d = demonstrations(4000, seed=11)
    Z, ch = Mo.encode_demos(d)
    return d, Z, ch


def _learn_blocks(m, Z, ch, block):
    for s in range(0, len(Z), block):
        # recorded with _ensure_init + _train_block
        m.learn_block(Z[s:s + block], ch[s:s + block])
    return m


def _partial(m, Z, ch):
    for z, c in zip(Z, ch):
        m.partial_fit(z[:96], z[96:100], z[100:], bool(c))
    return m


SMALL = dict(grid_shape=(6, 8))
#: The SOM 'best' had when the digests below were recorded (it is 32 x 32, sigma from 16, since
#: the seventh issue-16 session): kept explicit so that those digests, one table of which
#: cannot be recomputed on this kind of CPU, still name the same training.
SOM_24 = dict(som_grid=(24, 24), som_sigma=(12.0, 0.1, 0.01))
#: The Eq. (2) reading 'hm-pick' had as `paper` when its digests were recorded (the delta rule,
#: sigma 2, since the fifteenth issue-16 session; the hierarchical scenarios cover that rule).
HM_TOWARD = dict(eq2_rule="toward", sigma_sleep=1.0)
SMALL_H = dict(grid_shape=(8, 8), som_grid=(5, 5), som_sigma=SOM_24["som_sigma"])
#: One SOM map, as 'best' had when the digests were recorded (it learns three and keeps one
#: since the twenty-second issue-16 session): map 0 and the HM area are the same with three
#: maps (the others have their own generators); the choice has its own tests (test_som_maps.py).
ONE_MAP = dict(som_maps=1)
#: Likewise one single layer (single 'best' learns several and keeps one: three since the
#: twenty-third session, five since the twenty-fourth): layer 0 is the same with any number of
#: layers; the choice is tested in test_candidates.py.
ONE_LAYER = dict(candidates=1)

#: name -> (class, constructor kwargs, how to train)
SCENARIOS = {
    "single-paper-fit": (Mo.SingleLayerStudent, dict(config="paper", total_steps=3000), "fit"),
    "single-best-fit": (Mo.SingleLayerStudent, dict(config="best", total_steps=3000, **ONE_LAYER),
                        "fit"),
    "hier-paper-fit": (Mo.HierarchicalStudent, dict(config="paper", total_steps=1500), "fit"),
    "hier-best-fit": (
        Mo.HierarchicalStudent, dict(config="best", total_steps=1500, **SOM_24, **ONE_MAP), "fit"
    ),
    "hmpick-paper-fit": (Mo.HMAreaStudent, dict(config="paper", total_steps=1200, **HM_TOWARD),
                         "fit-dict"),
    "hmpick-best-fit": (Mo.HMAreaStudent, dict(config="best", total_steps=1200), "fit-dict"),
    "single-best-blocks": (
        Mo.SingleLayerStudent, dict(config="best", total_steps=3000, **ONE_LAYER), "blocks"
    ),
    "hier-best-blocks": (
        Mo.HierarchicalStudent, dict(config="best", total_steps=1500, **SOM_24, **ONE_MAP),
        "blocks"
    ),
    "hmpick-best-blocks": (Mo.HMAreaStudent, dict(config="best", total_steps=3000), "blocks"),
    "single-small-partial": (
        Mo.SingleLayerStudent, dict(config="best", total_steps=250, **SMALL, **ONE_LAYER),
        "partial"
    ),
    "hier-small-partial": (
        Mo.HierarchicalStudent, dict(config="best", total_steps=150, **SMALL_H, **ONE_MAP),
        "partial"
    ),
    "single-variants-fit": (
        Mo.SingleLayerStudent,
        dict(config="best", total_steps=2000, sigma_wake_start=2.0, eq2_sign="printed", **SMALL,
             **ONE_LAYER),
        "fit"
    ),
    "hm-outside-fit": (
        Mo.HMAreaStudent,
        dict(
            config="paper", total_steps=2000, decay_mode="outside", bu_norm=1.0, grid_shape=(8, 8),
            **HM_TOWARD
        ),
        "fit",
    ),
    "hier-short-fit": (
        Mo.HierarchicalStudent,
        dict(config="best", total_steps=3500, som_steps=None, **SMALL_H, **ONE_MAP), "fit"
    ),
}

#: Digests that depend on the BLAS arithmetic, per arithmetic (keyed by 'hier-paper-fit').
#: 'hier-paper-fit' was re-recorded on purpose (issue 16): the hierarchical paper config reads
#: Eq. (2) as the wake-sleep delta rule with a sleep blob of sigma 2 and masks the omitted
#: modality.
BY_ARITHMETIC = {
    '92df40967e84dd470f507950': {      # AVX-512 machines (recorded 13-15 Dec 2026)
        'hier-best-blocks': '0a02a00aaa7df4c5481a75b6',
        'hier-best-fit': 'c15988fa0001274bdf2bdaec',
        'hier-short-fit': '49e7b8d7712be4afac3d5800',
    },
    '81845499bfdb1e413744cab7': {      # AVX2 machines, AMD EPYC (recorded 21 Dec 2026)
        'hier-best-blocks': 'ddf384b60299b788cb2f194b',
        'hier-best-fit': '44797fa73342c5f258b614e4',
        'hier-short-fit': 'a282379befce542f441780c3',
    },
}

EXPECTED = {
    'hier-small-partial': 'c926aae5a29ae251dc73a6d6',
    'hm-outside-fit': 'eb7248c2e2d9f73cfce1fd0b',
    'hmpick-best-blocks': '8fb02df39da1788eafb5034b',
    'hmpick-best-fit': '9dc6afd647978c993a98f551',
    'hmpick-paper-fit': 'd667f402a58d3050882d81db',
    'single-best-blocks': '2b22b5eb0f314c393dcbdbc0',
    # re-recorded on purpose (issue 12): init_from_data draws the units from the first
    # learned block (fit's first chunk, the online learner's first block), no longer from
    # the whole data set, so that online and offline learning are one path; and again (issue
    # 16): 'best' picks them by the condensed nearest-neighbour rule (init_selection) and
    # lays them on the grid by their principal components (init_order); and again (twenty-third
    # issue-16 session): those components by a power iteration that no BLAS thread count
    # changes, in place of the SVD (the units' grid order differs in this scenario)
    'single-best-fit': '8167f407dfccc5f34adc965c',
    'single-paper-fit': '747bd8bac8fed43e9bb721e2',
    'single-small-partial': '70fe9d63cb6bbb81beb5b1c1',
    'single-variants-fit': '6ecd662da43b95edc87afeda',   # re-recorded: as single-best-fit
}


def _train(name, demos):
    d, Z, ch = demos
    cls, kw, how = SCENARIOS[name]
    m = cls(seed=5, backend="reference", **kw)
    if how == "fit":
        m.fit((Z[:3000], ch[:3000]), chunk=1000)
    elif how == "fit-dict":
        m.fit(d, chunk=500)
    elif how == "blocks":
        _learn_blocks(m, Z[:3000], ch[:3000], 700)
    else:
        _partial(m, Z[:300], ch[:300])
    return m


def _digest(m):
    h = hashlib.sha256()
    # the SOM keys and hm-pick's read-out of the vision-only code (added after these digests
    # were recorded) never change the weights; they have their own tests (test_som_key.py,
    # test_omitted_readout.py)
    for k in sorted(set(type(m).ARRAYS) - set(Mo.LEGACY_ARRAYS)):
        a = np.ascontiguousarray(getattr(m, k))
        h.update(k.encode() + str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    h.update(str(int(m.n_steps_seen_)).encode())
    h.update(json.dumps(m.rng_.bit_generator.state, sort_keys=True).encode())
    return h.hexdigest()[:24]


@pytest.fixture(scope="module")
def arithmetic(demos):
    """This machine's recorded digests of the BLAS-dependent scenarios (None: not recorded)."""
    return BY_ARITHMETIC.get(_digest(_train("hier-paper-fit", demos)))


UNKNOWN_ARITHMETIC = (
    "the 'hier-paper-fit' digest names no recorded arithmetic ({known}): the hierarchical "
    "learning changed, or this CPU's BLAS computes another way; on a new kind of CPU add its "
    "table to BY_ARITHMETIC (MIRRORBOT_RECORD_CHECKSUMS=1, from a known-good commit)")


def _expected(name, arithmetic):
    if name in EXPECTED:
        return EXPECTED[name]
    if arithmetic is None:
        pytest.fail(f"{name}: " + UNKNOWN_ARITHMETIC.format(known=sorted(BY_ARITHMETIC)))
    return arithmetic[name]


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_training_is_bit_identical(name, demos, arithmetic):
    got = _digest(_train(name, demos))
    if RECORD:
        print(f"    {name!r}: {got!r},")
        return
    if name == "hier-paper-fit":
        assert arithmetic is not None, f"hier-paper-fit {got}: " + UNKNOWN_ARITHMETIC.format(
            known=sorted(BY_ARITHMETIC))
        return                          # it named the arithmetic: recorded by construction
    assert got == _expected(name, arithmetic), \
        f"{name}: weights after training differ from the recorded ones"


@pytest.mark.parametrize("name", ["hier-best-blocks", "single-best-fit"])
def test_training_is_deterministic_on_this_machine(name, demos):
    """What the recorded digests also stand for, on any CPU: the same run, the same weights."""
    assert _digest(_train(name, demos)) == _digest(_train(name, demos))


#: Recorded answers of the shipped weight files (``MIRRORBOT_RECORD_CHECKSUMS=1`` rewrites them).
ANSWERS = ROOT / "tests" / "data"
#: Columns of the fixed projection that summarises each continuous answer (N, K): stored with
#: the row sums as (N, 1 + N_PROJECTIONS).
N_PROJECTIONS = 6


def _answers(m, Z):
    """Everything a loaded model answers on the inputs Z, as arrays.

    Continuous outputs as their row sums and a fixed random projection (``<name>.proj``,
    compared within a tolerance: BLAS builds differ in the last bits) and their row argmax
    (``<name>.argmax``, compared exactly), and the discrete answers of ``act`` and
    ``recognise_word``.
    """
    v, mo, la = Z[:, :96], Z[:, 96:100], Z[:, 100:]
    outs = {"perform": m.perform(v, la), "observe": m.hidden_activation(v, mo),
            "instructed": m.hidden_activation(v, None, la)}
    if m.MODEL != "hm-pick":
        outs["recognise"] = m.recognise(v, mo)
    if m.MODEL == "hierarchical":
        outs["som"] = m.hidden_activation(v, mo, area="som")
    got = {}
    for name, o in outs.items():
        o = np.asarray(o, dtype=np.float64)
        proj = np.random.default_rng(5).standard_normal((o.shape[1], N_PROJECTIONS))
        got[f"{name}.proj"] = np.c_[o.sum(axis=1), o @ proj]
        got[f"{name}.argmax"] = np.argmax(o, axis=1)
    got["act"] = np.array([m.act(v[i], "go", m.new_memory()) for i in range(20)])
    got["recognise_word"] = np.array([m.recognise_word(v[i], mo[i])[0] for i in range(20)])
    return got


@pytest.mark.parametrize("fname", ["single.npz", "hierarchical.npz"])
def test_shipped_weight_files_load_with_the_same_answers(fname, demos):
    _, Z, _ = demos
    m = Mo.load_model(ROOT / "bags" / "weights" / fname)
    got = _answers(m, Z[:400])
    recorded = ANSWERS / f"answers_{fname}"
    if RECORD:
        ANSWERS.mkdir(exist_ok=True)
        np.savez_compressed(recorded, **got)
        return
    with np.load(recorded) as f:
        want = {k: f[k] for k in f.files}
    assert sorted(got) == sorted(want)
    for k in sorted(want):
        if k.endswith(".proj"):
            np.testing.assert_allclose(got[k], want[k], rtol=1e-4, atol=1e-5, err_msg=k)
        else:
            assert got[k].tolist() == want[k].tolist(), k
