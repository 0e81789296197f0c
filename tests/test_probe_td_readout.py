"""scripts/probe_td_readout.py: its 'fixed point of the printed wake rule' is that rule's limit.

The probe's claim (docs/models.md, Part 1) rests on ``least_squares_rows(..., decay=0.015,
nonnegative=True)`` being where Eq. (1) with its decay and the rectification to W >= 0 ends
up; here the rule itself is run step by step on a small hand-made code until it settles.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

from probe_td_readout import least_squares_rows  # noqa: E402


def _problem(seed=0, T=400, H=12):
    """A non-negative code with a floor (like r^s >= 1/(1+n)), one-hot motor, boost weights."""
    rng = np.random.default_rng(seed)
    R = rng.random((T, H)) * (rng.random((T, H)) < 0.3) + 0.05
    motor = np.eye(4)[rng.integers(0, 4, T)]
    boost = np.where(rng.random(T) < 0.2, 5.0, 1.0)
    return R, motor, boost, rng


def _run_wake_rule(R, motor, boost, decay, rng, epochs=400, eta=0.02):
    """Eq. (1) for the motor rows, decay inside the rate, rectified; eta falls to 0 at the end."""
    D = np.zeros((motor.shape[1], R.shape[1]))
    for e in range(epochs):
        rate = eta * min(1.0, 2.0 * (1.0 - e / epochs))
        for t in rng.permutation(len(R)):
            D += rate * boost[t] * (np.outer(motor[t] - D @ R[t], R[t]) - decay * D)
            np.maximum(D, 0.0, out=D)
    return D


def test_the_printed_rule_settles_at_the_probes_fixed_point():
    R, motor, boost, rng = _problem()
    learned = _run_wake_rule(R, motor, boost, 0.015, rng)
    fixed = least_squares_rows(R, motor, boost, decay=0.015, nonnegative=True)
    free = least_squares_rows(R, motor, boost, decay=0.015)
    assert np.abs(learned - fixed).max() < 0.02 * np.abs(fixed).max()
    # the sign constraint binds here, so the check can tell the two apart
    assert (free < 0).any()
    assert np.abs(learned - free).max() > 5 * np.abs(learned - fixed).max()


def test_without_decay_and_signs_it_is_ordinary_least_squares():
    R, motor, boost, _ = _problem(seed=1)
    rows = least_squares_rows(R, motor, boost, ridge=0.0)
    w = np.sqrt(boost)[:, None]
    expected = np.linalg.lstsq(R * w, motor * w, rcond=None)[0].T
    np.testing.assert_allclose(rows, expected, rtol=1e-6, atol=1e-8)


def test_the_decay_is_a_ridge_of_decay_times_the_summed_weights():
    R, motor, boost, _ = _problem(seed=2)
    rows = least_squares_rows(R, motor, boost, decay=0.015)
    A = (R * boost[:, None]).T @ R + 0.015 * boost.sum() * np.eye(R.shape[1])
    grad = rows @ A - motor.T @ (R * boost[:, None])
    assert np.abs(grad).max() == pytest.approx(0.0, abs=1e-9)
