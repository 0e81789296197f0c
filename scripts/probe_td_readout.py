#!/usr/bin/env python3
"""What limits the hierarchical `paper` model's W^td motor read-out? (issue 16)

    python scripts/probe_td_readout.py --weights W.npz [--steps 100000] [--episodes 100]
        [--seed 7] [--ridge 1e-6,1e-3,1e-1] [--keys] [--json FILE]

The wake phase (Eq. 1 with its printed decay) moves the motor rows D of W^td by
``eta b_t ((motor_t - D r_t) r_t^T - 0.015 D)`` on the HM code r_t = r^s(vision, motor), with
b_t = 5 where the teacher's motor unit changed (the printed boost), else 1.  Its fixed point is
a ridge regression with lambda = 0.015 sum_t b_t, and D >= 0 (every step rectifies it).  This
probe solves it, with and without the sign constraint, on ``--steps`` steps
of the model's training stream, and the same least-squares problem with a small ridge instead
of the decay (each ``--ridge`` value times the mean eigenvalue of the weighted Gram matrix),
and compares them with the learned rows on the next ``--steps`` steps:

* decoding: the share of the steps (and of each word's 'backward' steps) whose motor unit is
  the largest of the read-out, from the full code and, as in performing, from the SOM
  winner's HM pattern (vision + language, motor omitted);
* closed loop: success and wall contacts per episode with each set of rows in place of the
  learned ones (everything else the model's own), from ``evaluate``'s start states (seed
  ``--seed``), network only.

``--keys``: the SOM winner is matched on the units' keys (the mean vision-only HM code of the
inputs each unit wins, learned on the fit steps; the `best` option ``som_key``) in both the
decoding and the closed loop.

If the decay's fixed point behaves like the learned rows and the small ridge performs, the
printed decay -- a ridge far above the low-contrast code's small eigenvalues -- is what
flattens the read-out, not the learning rate or the code.  NumPy only, no ROS.
"""
import argparse
import json
import sys

import numpy as np

from mirrorbot_student.codes import LANGUAGE, MOTOR, VISION, WORDS
from mirrorbot_student.evaluate import network_only, student_policy
from probe_capacity import success      # this folder (sibling scripts)
from probe_hierarchical import _learn_keys_after, load_hierarchical, training_stream

#: the motor unit 'backward' (codes.MOTOR order: forward, backward, left, right)
BACKWARD = 1


def least_squares_rows(R, motor, weight, ridge=1e-6, decay=None, nonnegative=False,
                       iterations=5000):
    """Motor rows D (4, H) minimising sum_t weight_t ||motor_t - D r_t||^2 + lambda ||D||^2.

    lambda = ``ridge`` x the mean eigenvalue of the weighted Gram matrix, or, with ``decay``,
    ``decay`` x sum_t weight_t: the fixed point of the wake rule with its printed decay,
    ``Delta D = eta weight_t ((motor_t - D r_t) r_t^T - decay D)``.  ``nonnegative``: D >= 0,
    as the printed rectification of every learning step keeps it (projected gradient with
    Nesterov's momentum, ``iterations`` steps, from the unconstrained solution clipped at 0).
    """
    Rw = R * weight[:, None]
    A = R.T @ Rw
    lam = decay * weight.sum() if decay is not None else ridge * np.trace(A) / len(A)
    A[np.diag_indices_from(A)] += lam
    C = motor.T @ Rw                                   # (4, H)
    D = np.linalg.solve(A, C.T).T
    if not nonnegative:
        return D
    step = 1.0 / np.linalg.eigvalsh(A)[-1]
    D = Y = np.maximum(D, 0.0)
    t = 1.0
    for _ in range(iterations):
        D_next = np.maximum(Y - step * (Y @ A - C), 0.0)
        t_next = (1.0 + np.sqrt(1.0 + 4.0 * t * t)) / 2.0
        Y = D_next + ((t - 1.0) / t_next) * (D_next - D)
        D, t = D_next, t_next
    return D


def _decoding(rows, R, act, words):
    """{'all': share decoded right, 'backward <word>': the same on that word's backward steps}."""
    hit = np.argmax(R @ rows.T, axis=1) == act
    out = {"all": float(hit.mean())}
    for w in WORDS:
        sel = (words == w) & (act == BACKWARD)
        if sel.any():
            out[f"backward {w}"] = float(hit[sel].mean())
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", required=True)
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--ridge", default="1e-6,1e-3,1e-1")
    ap.add_argument("--keys", action="store_true")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    try:
        ridges = [float(x) for x in a.ridge.split(",") if x]
    except ValueError:
        sys.exit(f"probe_td_readout: --ridge must be comma-separated numbers, got {a.ridge!r}")
    model = load_hierarchical(a.weights, "probe_td_readout")
    Z, changed, words = training_stream(model, 2 * a.steps)
    fit, test = slice(0, a.steps), slice(a.steps, 2 * a.steps)
    if a.keys:
        _learn_keys_after(model, Z[fit])
    model.params["som_key"] = bool(a.keys)
    hm = model.hm_area_
    scale = hm.input_weights()[MOTOR]
    R = hm.activation(Z[:, VISION], Z[:, MOTOR]).astype(np.float64)
    act = np.argmax(Z[:, MOTOR], axis=1)
    weight = np.where(changed, float(model.params["motor_boost"]), 1.0)
    learned = (hm.w_td_[MOTOR] / scale[:, None]).astype(np.float64)
    M_fit = Z[fit, MOTOR].astype(np.float64)
    decay = float(model.params["decay"])
    candidates = [("learned", learned)]
    for nonneg in (True, False):
        tag = ", non-negative" if nonneg else ""
        candidates.append((f"fixed point with the printed decay{tag}", least_squares_rows(
            R[fit], M_fit, weight[fit], decay=decay, nonnegative=nonneg)))
        candidates += [(f"least_squares ridge {g:g}{tag}", least_squares_rows(
            R[fit], M_fit, weight[fit], g, nonnegative=nonneg)) for g in ridges]
    # performing: the HM pattern of the SOM winner for vision + language (motor omitted)
    r_v = model.hm_activation(Z[test, VISION])
    k = model._som_winner(Z[test, LANGUAGE], r_v, "both", motor_omitted=True)
    P = model.som_area_.hm_pattern(k).astype(np.float64)
    result = {"weights": a.weights, "steps": a.steps, "episodes": a.episodes,
              "eval_seed": a.seed, "som_key": bool(a.keys), "rows": {}}
    for name, rows in candidates:
        r = result["rows"][name] = {
            "row_norms": np.linalg.norm(rows, axis=1).round(4).tolist(),
            "decoding_full_code": _decoding(rows, R[test], act[test], words[test]),
            "decoding_som_pattern": _decoding(rows, P, act[test], words[test])}
        hm.w_td_[MOTOR] = (rows * scale[:, None]).astype(hm.w_td_.dtype)
        with network_only(model):
            r["closed_loop"] = success(student_policy(model), a.episodes, a.seed)
        print(name, json.dumps(r), flush=True)
    hm.w_td_[MOTOR] = (learned * scale[:, None]).astype(hm.w_td_.dtype)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
