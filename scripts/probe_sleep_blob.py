#!/usr/bin/env python3
"""Part 1 of issue 16: does a stochastically sampled sleep blob make the printed HM area sparse?

    python scripts/probe_sleep_blob.py --blob {threshold,stochastic} --sigma 2.0
        [--decay-mode {inside,gated,gated-td,gated-bu}] [--wake {mean,sample}]
        [--eq2-rule {delta,toward}] [--eq2-sign {corrected,printed}]
        [--steps 100000] [--seed 0]
        [--test-steps 6000] [--test-seed 999] [--report 25000]
    python scripts/probe_sleep_blob.py --weights W.npz [W.npz ...] [--test-steps 6000]
        [--test-seed 999]

Trains the HM area of the hierarchical ``paper`` config alone (beta 2, n 64, decay 0.015,
Eq. 2 as the wake-sleep delta rule) with the sleep-phase hidden code r^r either as the
package has it (``threshold``: a unit is on where the Gaussian around the random centre is
>= 1/2) or sampled as binary stochastic units (``stochastic``: unit j on with probability
exp(-d_j^2 / 2 sigma^2), section 5.3's "binary stochastic units"), and the weight decay
either as the package's ``paper`` has it (``inside`` the rate product) or ``gated`` by the
unit's activity as well (``decay_mode="gated"``; ``gated-td`` / ``gated-bu``: in Eq. (1) or
Eq. (2) only, ``kernels.train_hm(gated="td" / "bu")``, not a model option), and the wake
phase's hidden code either r^s as printed (``mean``) or binary stochastic units drawn with
probability r^s (``sample``, the Helmholtz machine's units of [6];
``kernels.train_hm(wake_sample=...)``), and Eq. (2)
either as the delta rule of the ``paper`` config or as the sign-corrected printed form
(``--eq2-rule toward``, the reading before issue 16; with ``--eq2-sign printed`` the same rule
with Eq. (2)'s printed sign, ``eps (r~ (w - z^r) - 0.015 w)``).  Then prints,
as one JSON
line, the statistics of the HM code r^s(vision, motor) on a fresh stream: its mean and
maximum, the units above 0.5 per input, the number of distinct strongest units, and how
often W^td r^s reconstructs the teacher's motor unit (``--report N``: also every N steps, a
multiple of 5000, on the way; the statistics draw no sleep blobs, so the training is the same).
``--weights``: no training; the same statistics of trained hierarchical weights on the teacher
loop without perturbations, one JSON line per file (the whole model's HM area after
``mirrorbot train``).

A probe, not a model option: it runs the reference (NumPy) kernel with its ``blob``
replaced, so it is slow (about 1 ms per step).  NumPy only, no ROS.
"""
import argparse
import functools
import json

import numpy as np

from mirrorbot_sim.constraints import seed_arg
from mirrorbot_student import kernels
from mirrorbot_student.models import HierarchicalStudent, M, V, encode_demos, load_model
from mirrorbot_student.training import training_data


def stochastic_blob(noise):
    """A replacement for ``kernels.blob``: binary units drawn under the Gaussian envelope."""
    def blob(grid_shape, centre, sigma):
        g = np.exp(-kernels.grid_d2(grid_shape, centre) / (2.0 * float(sigma) ** 2))
        return (noise.random(g.shape) < g).astype(np.float32)
    return blob


#: ``--decay-mode`` values that gate the decay in one equation only: the kernel's ``gated``.
ONE_SIDED = {"gated-td": "td", "gated-bu": "bu"}


def gated_in_one_equation(train_hm, which):
    """``kernels.train_hm`` with its last positional argument (the model's ``gated``, False
    under ``decay_mode="inside"``) replaced by ``which`` ("td" or "bu")."""
    def train(*args, **kw):
        return train_hm(*args[:-1], gated=which, **kw)
    return train


def code_statistics(model, Z):
    """The HM code's statistics on ``Z`` (T, 180): the JSON fields but the blob size."""
    r = model.hm_activation(Z[:, V], Z[:, M])
    motor = model.hm_area_.motor(r)
    return dict(mean_rs=float(r.mean()), max_rs=float(r.max()),
                units_above_half=float((r > 0.5).sum(axis=1).mean()),
                distinct_strongest=int(len(np.unique(r.argmax(axis=1)))),
                motor_reconstructed=float(np.mean(motor.argmax(1) == Z[:, M].argmax(1))))


def weights_statistics(paths, test_steps, test_seed):
    """One JSON-ready row per trained hierarchical weight file: :func:`code_statistics`."""
    Zt = None
    rows = []
    for path in paths:
        model = load_model(path)
        if model.MODEL != "hierarchical":
            raise ValueError(f"{path}: a {model.MODEL!r} model; --weights reads the HM area "
                             "of a hierarchical one")
        if Zt is None:
            Zt, _ = encode_demos(training_data("hierarchical", test_steps, test_seed))
        rows.append(dict(weights=str(path), config=model.config, seed=int(model.seed),
                         n_steps_trained=int(model.n_steps_seen_),
                         **code_statistics(model, Zt)))
    return rows


def blob_units(model, blob, sigma):
    """The sleep blob's mean size (200 draws) around a centre away from the grid's edges."""
    shape = tuple(model.params["grid_shape"])
    centre = (shape[0] // 2) * shape[1] + shape[1] // 2
    return float(np.mean([float(blob(shape, centre, sigma).sum()) for _ in range(200)]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blob", choices=("threshold", "stochastic"))
    ap.add_argument("--weights", nargs="+", help="trained hierarchical weights: no training")
    ap.add_argument("--sigma", type=float, default=2.0)
    ap.add_argument("--decay-mode", choices=("inside", "gated", "gated-td", "gated-bu"),
                    default="inside")
    ap.add_argument("--wake", choices=("mean", "sample"), default="mean")
    ap.add_argument("--eq2-rule", choices=("delta", "toward"), default="delta")
    ap.add_argument("--eq2-sign", choices=("corrected", "printed"), default="corrected",
                    help="printed: Eq. (2)'s printed sign (with --eq2-rule toward)")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--seed", type=seed_arg, default=0)
    ap.add_argument("--test-steps", type=int, default=6000)
    ap.add_argument("--test-seed", type=seed_arg, default=999)
    ap.add_argument("--report", type=int, default=0,
                    help="also print the statistics every N steps (a multiple of 5000)")
    a = ap.parse_args(argv)
    if a.weights:
        try:
            rows = weights_statistics(a.weights, a.test_steps, a.test_seed)
        except (OSError, ValueError) as exc:
            raise SystemExit(f"probe_sleep_blob: {exc}") from None
        for r in rows:
            print(json.dumps(r))
        return
    if a.blob is None:
        ap.error("--blob is required (unless --weights)")
    if a.report < 0 or a.report % 5000:
        ap.error(f"--report must be a non-negative multiple of 5000, got {a.report}")
    if a.eq2_sign == "printed" and a.eq2_rule != "toward":
        ap.error("--eq2-sign printed is a sign of the 'toward' rule: add --eq2-rule toward")
    if a.blob == "stochastic":
        kernels.blob = stochastic_blob(np.random.default_rng(1000 + a.seed))
    if a.wake == "sample":
        kernels.train_hm = functools.partial(kernels.train_hm,
                                             wake_sample=np.random.default_rng(2000 + a.seed))
    if a.decay_mode in ONE_SIDED:
        kernels.train_hm = gated_in_one_equation(kernels.train_hm, ONE_SIDED[a.decay_mode])
    model = HierarchicalStudent(config="paper", seed=a.seed, total_steps=a.steps,
                                backend="reference", sigma_sleep=a.sigma,
                                decay_mode="inside" if a.decay_mode in ONE_SIDED else a.decay_mode,
                                eq2_rule=a.eq2_rule,
                                eq2_sign=a.eq2_sign)
    recovery = model.params["recovery"]
    Z, changed = encode_demos(training_data("hierarchical", a.steps, a.seed, recovery=recovery))
    Zt, _ = encode_demos(training_data("hierarchical", a.test_steps, a.test_seed,
                                       recovery=recovery))
    head = dict(blob=a.blob, sigma=a.sigma, decay_mode=a.decay_mode, wake=a.wake,
                eq2_rule=a.eq2_rule, eq2_sign=a.eq2_sign, steps=a.steps, seed=a.seed)
    model._initialise()
    for s in range(0, a.steps, 5000):
        model._learn_hm(Z[s:s + 5000], changed[s:s + 5000])
        done = min(a.steps, s + 5000)
        if a.report and done % a.report == 0 and done < a.steps:
            print(json.dumps(dict(head, at_step=done, **code_statistics(model, Zt))), flush=True)
    print(json.dumps(dict(head, at_step=a.steps, **code_statistics(model, Zt),
                          blob_units=blob_units(model, kernels.blob, a.sigma))))


if __name__ == "__main__":
    main()
