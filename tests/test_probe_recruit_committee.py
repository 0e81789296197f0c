"""scripts/probe_recruit.py and scripts/probe_committee.py, on small hand-made layers.

The recruitment rule re-seats an idle unit at a step the read-out gets wrong, skips a step a
unit it seated in the same block already answers, and leaves busy units alone; the
committees answer as their definitions say (mean, vote, best three, each word's best layer).
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from probe_committee import committee_perform  # noqa: E402
from probe_recruit import Recruiter  # noqa: E402

from mirrorbot_student import models as Mo  # noqa: E402
from mirrorbot_student.codes import language_code  # noqa: E402
from mirrorbot_student.models import SingleLayerStudent, load_model  # noqa: E402

SHIPPED = ROOT / "bags" / "weights" / "single.npz"


def _stream(n=300, seed=3):
    from mirrorbot_teacher.sequencer import demonstrations
    return Mo.encode_demos(demonstrations(n, seed=seed))[0]


def _wrong_motor(model):
    """The shipped layer with every unit's motor part turned to the next action."""
    m = load_model(SHIPPED)
    m.w_td_[Mo.M] = np.roll(model.w_td_[Mo.M], 1, axis=0)
    m._proto = None
    return m


def test_an_idle_unit_is_reseated_at_a_wrong_step_and_then_answers_it():
    Z = _stream()[:1]                              # one step: the read-out gets it wrong
    m = _wrong_motor(load_model(SHIPPED))
    y = int(np.argmax(Z[0, Mo.M]))
    assert int(np.argmax(m.perform(Z[:, Mo.V], Z[:, Mo.L])[0])) != y
    rule = Recruiter(per_block=3, idle=3.0, start=1.0, half_life=50_000)
    rule.after_block(m, Z)
    assert rule.stats == {"steps": 1, "errors": 1, "reseated": 1}
    assert int(np.argmax(m.perform(Z[:, Mo.V], Z[:, Mo.L])[0])) == y   # now answered
    # the unit is the step's weighted input, its W^bu row that at unit length
    x = Z[0] * m._weights_vector()
    u = int(np.flatnonzero((m.w_td_ == x[:, None]).all(axis=0))[0])
    np.testing.assert_allclose(m.w_bu_[u], x / np.linalg.norm(x), rtol=1e-6)


def test_a_repeated_wrong_step_is_seated_once_and_busy_units_are_left_alone():
    Z = np.repeat(_stream()[:1], 5, axis=0)         # the same wrong step five times
    m = _wrong_motor(load_model(SHIPPED))
    rule = Recruiter(per_block=3, idle=3.0, start=1.0, half_life=50_000)
    rule.after_block(m, Z)
    assert rule.stats["errors"] == 5 and rule.stats["reseated"] == 1     # Hart's rule
    busy = _wrong_motor(load_model(SHIPPED))
    before = busy.w_td_.copy()
    none_idle = Recruiter(per_block=3, idle=0.0, start=1.0, half_life=50_000)
    none_idle.after_block(busy, Z)                  # no count is below 0: nothing is idle
    assert none_idle.stats["reseated"] == 0 and np.array_equal(busy.w_td_, before)


def _two_layers():
    good = load_model(SHIPPED)
    m = SingleLayerStudent(**{**good.get_params(), "candidates": 4})
    m._initialise()
    m.w_bu_, m.w_td_ = good.w_bu_.copy(), good.w_td_.copy()
    bad = _wrong_motor(good)
    m.candidates_w_bu_ = np.stack([good.w_bu_, bad.w_bu_, bad.w_bu_])
    m.candidates_w_td_ = np.stack([good.w_td_, bad.w_td_, bad.w_td_])
    for layer in (m, *m.candidates_):
        layer.n_steps_seen_ = m.total_steps
    # draws 0 and 1 are the good layer (0 kept), 2 and 3 the wrong one; 'pick' practised best
    # by 2, and 3 practised worst
    m.candidate_validation_ = np.array([[0.9, 0.5, 0.9], [0.8, 0.4, 0.8], [0.1, 0.95, 0.1],
                                        [0.0, 0.0, 0.0]], np.float32)
    return m, good, bad


def test_the_committees_answer_as_defined():
    m, good, bad = _two_layers()
    Z = _stream()
    v, lang = Z[:, Mo.V], Z[:, Mo.L]
    alone = SingleLayerStudent.perform
    g, b = alone(good, v, lang), alone(bad, v, lang)
    np.testing.assert_allclose(committee_perform("mean", alone)(m, v, lang), (g + b) / 2,
                               rtol=1e-6)
    votes = committee_perform("vote", alone)(m, v, lang)       # 2 against 2: the kept layer
    np.testing.assert_array_equal(np.argmax(votes, axis=1), np.argmax(g, axis=1))
    np.testing.assert_allclose(committee_perform("top3", alone)(m, v, lang), (2 * g + b) / 3,
                               rtol=1e-6)                      # draws 0, 1, 2
    pick = np.tile(np.asarray(language_code("pick"), np.float32), (len(Z), 1))
    go = np.tile(np.asarray(language_code("go"), np.float32), (len(Z), 1))
    perword = committee_perform("perword", alone)
    np.testing.assert_array_equal(perword(m, v, pick), alone(bad, v, pick))   # draw 2
    np.testing.assert_array_equal(perword(m, v, go), alone(good, v, go))      # draw 0
