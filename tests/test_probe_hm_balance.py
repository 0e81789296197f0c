"""scripts/probe_hm_balance.py: its 'balanced ceiling' is where the delta rule takes a row's scale.

The probe's claim (docs/models.md, Part 1) rests on ``balanced_ceiling`` finding the scale at
which a unit's sleep updates along its own row cancel; here the rule's update of that scale
is run sleep by sleep on hand-made dream activations until it settles.
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from probe_hm_balance import balanced_ceiling  # noqa: E402

from mirrorbot_student.kernels import transfer  # noqa: E402


def _f(x):
    return transfer(x, 2.0, 64.0).astype(np.float64)


SCALES = np.geomspace(0.05, 50.0, 400)


def test_the_ceiling_is_where_the_delta_rule_settles_the_row_scale():
    rng = np.random.default_rng(0)
    x_in = 2.0 + 0.3 * rng.random(40)            # the unit's own dreams: strong along its row
    x_out = 0.25 * rng.random(2000)              # the others: weak, never zero on average
    p = 0.02
    own, other, a_star = balanced_ceiling(x_in, x_out, p, _f, SCALES)
    # the rule: each sleep moves the scale a by eps (r^r - r~) x along the row
    a, eps = 0.2, 0.05
    for _ in range(60000):
        if rng.random() < p:
            x = x_in[rng.integers(len(x_in))]
            a += eps * (1.0 - _f(a * x)) * x
        else:
            x = x_out[rng.integers(len(x_out))]
            a -= eps * _f(a * x) * x
    assert abs(a - a_star) < 0.1 * a_star
    assert abs(float(np.mean(_f(a * x_in))) - own) < 0.05
    assert other < own
    free, _, _ = balanced_ceiling(x_in, np.zeros_like(x_out), p, _f, SCALES)
    assert own < free - 0.05                     # the others' losses cap it below the free one


def test_without_losses_the_ceiling_is_one_and_with_equal_dreams_about_p():
    x_in = np.full(10, 2.0)
    own, _, _ = balanced_ceiling(x_in, np.zeros(100), 0.02, _f, SCALES)
    assert own > 0.999
    # a unit that sees its own dreams no better than the others' holds r~ of about p at most
    own, _, _ = balanced_ceiling(x_in, np.full(100, 2.0), 0.02, _f, SCALES)
    assert own <= 0.02 + 1e-9
