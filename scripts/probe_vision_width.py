#!/usr/bin/env python3
"""Part 1 of issue 16: does a wider vision Gaussian make the printed HM area sparse?

    python scripts/probe_vision_width.py --vision-sigma 4 [--sigma-sleep 2.5] [--seed 0]
        [--steps 500000] [--hm-stop N] [--hm-only [--report 50000]] [--episodes 100]
        [--eval-seed 7] [--motor-amplitude A] [--decay-mode {inside,gated-td,gated-bu}]

The paper prints the vision code's layout (36 + 36 + 24 units, a Gaussian of activation on
each) but not the Gaussians' width; the package's code uses one unit spacing
(``codes.VISION_SIGMA``).  The transfer ``r = e^{beta r^l} / (e^{beta r^l} + n)`` reads the
input's scale: a wider Gaussian raises ||[vision, motor]|| (2.5 at width 1, 4.7 at width 4)
and with it the linear input a matched row can reach, so beta 2, n 64 could give a sparse
code on wider codes.  This probe sets the width for the whole process (training stream,
test stream and the performing loop all code with it), trains the hierarchical ``paper``
config (Eq. 2 as the delta rule, ``--sigma-sleep`` its sleep blob) and prints JSON lines:

- ``--hm-only``: the HM area alone, the code's statistics on 6,000 steps of a fresh stream
  (seed 999) every ``--report`` steps, as ``probe_sleep_blob.py`` prints them;
- otherwise the whole model (HM, then the SOM, ``--steps`` each), the HM code's statistics
  and ``mirrorbot evaluate``'s figures on ``--eval-seed`` (network only first);
- ``--hm-stop N``: the HM area learns only the first N steps of its ``--steps`` schedule (its
  rates as at that point, no anneal), then the SOM learns its ``--steps`` on the frozen area:
  a diagnostic that takes the code where it passes through the sparse window.

``--motor-amplitude A`` codes the four motor units at A instead of 1 (the paper prints "4
motor units", not their value): the motor's share of ||[vision, motor]|| grows with it,
against the vision-driven units that outvote the motor in the printed HM code.

``--decay-mode gated-td / gated-bu`` gates the HM area's weight decay by the unit's activity in
Eq. (1) or Eq. (2) only, as ``probe_sleep_blob.py`` does (the reference kernel's ``gated="td"``
/ ``"bu"`` stands in for the fast one while the HM area learns; the SOM is unchanged).

A probe, not a model option: the width is a module constant that the nodes, bags and shipped
weights share, and weights trained here write no file (they would be read with the package's
code).  NumPy only, no ROS.
"""
import argparse
import json
import time

import numpy as np

from mirrorbot_sim.constraints import seed_arg
from mirrorbot_student import codes


def code_statistics(model, Z):
    """``probe_sleep_blob.py``'s statistics of the HM code on ``Z`` (T, 180), and one more.

    ``inputs_with_a_unit_above_half``: the share of the inputs with a unit above 0.5.
    """
    from probe_sleep_blob import code_statistics as sleep_blob_statistics
    from mirrorbot_student.models import M, V
    above = (model.hm_activation(Z[:, V], Z[:, M]) > 0.5).sum(axis=1)
    return dict(sleep_blob_statistics(model, Z),
                inputs_with_a_unit_above_half=float((above > 0).mean()))


def _gate_in_one_equation(decay_mode):
    """Both kernel modules' ``train_hm`` become the reference kernel gated in one equation."""
    from probe_sleep_blob import ONE_SIDED, gated_in_one_equation
    from mirrorbot_student import kernels, kernels_fast
    one_sided = gated_in_one_equation(kernels.train_hm, ONE_SIDED[decay_mode])
    kernels.train_hm = kernels_fast.train_hm = one_sided


def _network_only(res):
    perf = res["performance_network_only"]
    return {w: {k: perf[w][k] for k in ("success_rate", "collisions_per_episode")}
            for w in perf if isinstance(perf[w], dict) and "success_rate" in perf[w]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vision-sigma", type=float, required=True,
                    help="width of the vision Gaussians in unit spacings (the package: 1)")
    ap.add_argument("--motor-amplitude", type=float, default=1.0,
                    help="value of the active motor unit (the package: 1)")
    ap.add_argument("--sigma-sleep", type=float, default=2.0)
    ap.add_argument("--seed", type=seed_arg, default=0)
    ap.add_argument("--steps", type=int, default=500_000)
    ap.add_argument("--hm-stop", type=int, default=None, metavar="N",
                    help="stop the HM area after N steps of its schedule (a multiple of 5000)")
    ap.add_argument("--hm-only", action="store_true")
    ap.add_argument("--report", type=int, default=50_000,
                    help="--hm-only: print the statistics every N steps (a multiple of 5000)")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--eval-seed", type=seed_arg, default=7)
    ap.add_argument("--decay-mode", choices=("inside", "gated-td", "gated-bu"),
                    default="inside", help="the HM decay: as in `paper`, or gated in one "
                    "equation (probe_sleep_blob.py's reading)")
    a = ap.parse_args(argv)
    if not (np.isfinite(a.vision_sigma) and a.vision_sigma > 0):
        ap.error(f"--vision-sigma must be a positive number, got {a.vision_sigma}")
    if not (np.isfinite(a.motor_amplitude) and a.motor_amplitude > 0):
        ap.error(f"--motor-amplitude must be a positive number, got {a.motor_amplitude}")
    if a.steps <= 0 or a.steps % 5000 or a.report <= 0 or a.report % 5000:
        ap.error(f"--steps and --report must be positive multiples of 5000, "
                 f"got {a.steps} and {a.report}")
    stop = a.steps if a.hm_stop is None else a.hm_stop
    if not 0 < stop <= a.steps or stop % 5000:
        ap.error(f"--hm-stop must be a positive multiple of 5000 up to --steps, got {stop}")
    codes.VISION_SIGMA = a.vision_sigma          # before anything is coded
    if a.motor_amplitude != 1.0:
        eye = (a.motor_amplitude * np.eye(codes.MOTOR_SIZE)).astype(np.float32)
        eye.setflags(write=False)
        codes._EYE4 = eye                        # what motor_code (and so encode) returns
    from mirrorbot_student.models import M, V, HierarchicalStudent, encode_demos
    from mirrorbot_student.training import fit_model, training_data
    if a.decay_mode != "inside":
        _gate_in_one_equation(a.decay_mode)
    model = HierarchicalStudent(config="paper", seed=a.seed, total_steps=a.steps,
                                sigma_sleep=a.sigma_sleep)
    recovery = model.params["recovery"]
    Zt, _ = encode_demos(training_data("hierarchical", 6000, 999, recovery=recovery))
    norm = float(np.linalg.norm(np.c_[Zt[:, V], Zt[:, M]], axis=1).mean())
    head = dict(vision_sigma=a.vision_sigma, motor_amplitude=a.motor_amplitude,
                sigma_sleep=a.sigma_sleep, decay_mode=a.decay_mode, seed=a.seed,
                steps=a.steps, hm_stop=stop, input_norm=norm)     # ||[vision, motor]||
    t0 = time.time()
    demos = training_data("hierarchical", a.steps, a.seed, recovery=recovery)
    if a.hm_only or stop < a.steps:
        Z, changed = encode_demos(demos)
        model._initialise()
        for s in range(0, stop, 5000):
            model.learn_block(Z[s:s + 5000], changed[s:s + 5000])
            if a.hm_only and ((s + 5000) % a.report == 0 or s + 5000 == stop):
                print(json.dumps(dict(head, at_step=s + 5000, **code_statistics(model, Zt))),
                      flush=True)
        if a.hm_only:
            return
        model.n_steps_seen_ = model.total_steps    # the HM phase ends here: on to the SOM
        for s in range(0, a.steps, 5000):
            model.learn_block(Z[s:s + 5000], changed[s:s + 5000])
    else:
        fit_model(model, demos, a.steps, None, progress=False)
    from mirrorbot_student.evaluate import evaluate
    res = evaluate(model, episodes=a.episodes, seed=a.eval_seed, with_ceiling=False)
    print(json.dumps(dict(head, **code_statistics(model, Zt), eval_seed=a.eval_seed,
                          episodes=a.episodes,
                          step_recognition=res["recognition"]["step_accuracy"],
                          success_network_only=_network_only(res),
                          action_agreement=res["performance_network_only"].get(
                              "action_agreement"),
                          seconds=round(time.time() - t0, 1))))


if __name__ == "__main__":
    main()
