#!/usr/bin/env python3
"""Why the printed HM area holds no unit above 0.5: its sleep balance and its real code (issue 16)

    python scripts/probe_hm_balance.py --weights W.npz [--units 200] [--test-steps 2000]
        [--test-seed 999] [--json FILE]

Under the wake-sleep delta rule of the hierarchical `paper` reading, a unit j moves its row
w_j by ``eps ((r^r_j - r~_j) z^r - decay w_j)`` in every sleep: ``+eps (1 - r~_j) z^r`` in the
sleeps whose blob holds j (a share p of them), ``-eps r~_j z^r`` in all others, and
``r~_j >= 1 / (1 + n)`` because weights and inputs are non-negative.  Along the row the two
balance where ``p E_in[(1 - f(x)) x] = (1 - p) E_out[f(x) x]`` (x = w_j . z^r, decay left
out, which only lowers it).  The probe scans the scale of each sampled unit's row (its
direction kept) for the largest r~ on its own dreams that a balanced scale can hold, and
compares the dreams with the real inputs:

* dreams: ``z^r = W^td r^r`` for a blob at every centre; their norms and mutual cosines;
* real inputs (vision + motor of an evaluation stream): the largest r^s, the units above 0.5,
  the best-matching dream's cosine, and the share of ``W^td r^s`` that comes from units
  below 0.1 (how much of the reconstruction the floor of a dense code carries).

NumPy only, no ROS.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

from mirrorbot_sim.constraints import seed_arg
from mirrorbot_student.evaluate import eval_stream
from mirrorbot_student.kernels import blob, transfer
from mirrorbot_student.models import M, V, encode_demos, load_model


def dreams(model):
    """The dream of a blob at every centre, (H, 100) = [vision, motor], and which units each
    blob holds."""
    shape, sigma = model.params["grid_shape"], model.params["sigma_sleep"]
    H = model.w_bu_.shape[0]
    B = np.stack([blob(shape, c, sigma) for c in range(H)]).astype(np.float64)
    return B @ model.w_td_.astype(np.float64).T, B.astype(bool)


def balanced_ceiling(x_in, x_out, p, f, scales):
    """Largest mean r~ on own dreams over the row scales a where the gain covers the loss."""
    best = (np.nan, np.nan, np.nan)
    for a in scales:
        gain = p * np.mean((1.0 - f(a * x_in)) * a * x_in)
        loss = (1.0 - p) * np.mean(f(a * x_out) * a * x_out)
        own = float(np.mean(f(a * x_in)))
        if gain >= loss and (np.isnan(best[0]) or own > best[0]):
            best = (own, float(np.mean(f(a * x_out))), float(a))
    return best


def unit_balances(model, Zr, inside, n_units, seed=0):
    """Per sampled unit: ceiling on own dreams, r~ on others there, scale, x_out / x_in."""
    X = Zr @ model.w_bu_.astype(np.float64).T
    beta, n = float(model.params["beta"]), float(model.hm_n_[0])

    def f(x):
        return transfer(x, beta, n).astype(np.float64)
    scales = np.geomspace(0.05, 50.0, 400)
    units = np.random.default_rng(seed).choice(len(X), min(n_units, len(X)), replace=False)
    rows = []
    for j in units:
        x_in, x_out = X[inside[:, j], j], X[~inside[:, j], j]
        own, other, a = balanced_ceiling(x_in, x_out, inside[:, j].mean(), f, scales)
        rows.append((own, other, a, x_out.mean() / max(x_in.mean(), 1e-12),
                     float(f(x_in).mean()), float(f(x_out).mean())))
    return np.array(rows)


def real_code(model, zn, steps, seed):
    """Statistics of the real HM code against the unit-length dreams ``zn`` (H, 100)."""
    Z, _ = encode_demos(eval_stream(max(2, steps // 20), seed))
    Zv = np.c_[Z[:steps, V], Z[:steps, M]].astype(np.float64)      # the HM area's input
    rs = model.hm_activation(Z[:steps, V], Z[:steps, M]).astype(np.float64)
    rec = rs @ model.w_td_.astype(np.float64).T
    floor_part = (rs * (rs < 0.1)) @ model.w_td_.astype(np.float64).T
    unit = Zv / np.linalg.norm(Zv, axis=1, keepdims=True)
    return {"input_norm": float(np.linalg.norm(Zv, axis=1).mean()),
            "max_rs": float(rs.max(1).mean()), "units_above_half": float((rs > 0.5).sum(1).mean()),
            "sum_rs": float(rs.sum(1).mean()),
            "best_dream_cosine": float((unit @ zn.T).max(1).mean()),
            "reconstruction_norm": float(np.linalg.norm(rec, axis=1).mean()),
            "reconstruction_share_below_0.1": float(np.mean(
                np.linalg.norm(floor_part, axis=1) / np.linalg.norm(rec, axis=1)))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", required=True, help="hierarchical or hm-pick weights (.npz)")
    ap.add_argument("--units", type=int, default=200, help="units sampled for the balance")
    ap.add_argument("--test-steps", type=int, default=2000)
    ap.add_argument("--test-seed", type=seed_arg, default=999)
    ap.add_argument("--json", help="also write the figures to this file")
    a = ap.parse_args(argv)
    try:
        model = load_model(a.weights)
        if model.MODEL not in ("hierarchical", "hm-pick"):
            raise ValueError(f"{a.weights}: a {model.MODEL} model has no HM area")
    except (ValueError, FileNotFoundError) as exc:
        print(f"probe_hm_balance: {exc}", file=sys.stderr)
        return 2
    Zr, inside = dreams(model)
    zn = Zr / np.maximum(np.linalg.norm(Zr, axis=1, keepdims=True), 1e-12)
    b = unit_balances(model, Zr, inside, a.units)
    out = {"weights": a.weights,
           "dreams": {"norm": float(np.linalg.norm(Zr, axis=1).mean()),
                      "mean_cosine": float((zn @ zn.T)[np.triu_indices(len(zn), 1)].mean())},
           "units": {"n": len(b), "x_out_over_x_in": float(b[:, 3].mean()),
                     "as_trained_own_dreams": float(b[:, 4].mean()),
                     "as_trained_other_dreams": float(b[:, 5].mean()),
                     "balanced_ceiling_own_dreams_mean": float(np.nanmean(b[:, 0])),
                     "balanced_ceiling_own_dreams_max": float(np.nanmax(b[:, 0])),
                     "balanced_other_dreams": float(np.nanmean(b[:, 1])),
                     "balanced_scale": float(np.nanmean(b[:, 2]))},
           "real": real_code(model, zn, a.test_steps, a.test_seed)}
    text = json.dumps(out, indent=1)
    print(text)
    if a.json:
        Path(a.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
