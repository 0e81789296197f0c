#!/usr/bin/env python3
"""Retrain only the SOM area of a trained hierarchical model, on the HM area it has.

    python scripts/retrain_som.py --weights W.npz --out W2.npz [--set KEY=VALUE ...]
        [--som-seed S] [--block N]

Compares SOM settings on the *same* HM area (issue 16: the 24 x 24 against the 32 x 32 SOM).
A full ``mirrorbot train`` with another ``som_grid`` draws different HM sleep centres (the
SOM's initial weights come from the same generator, before them), so it changes the HM
area too; this script copies the HM arrays from ``--weights``, builds a copy of its
hyperparameters with the ``--set`` overrides, and trains only its SOM on the training
stream ``mirrorbot train`` gives that seed, in the trainer's blocks (``online.BLOCK`` steps:
each block's HM code is one matrix product whose float rounding depends on the block's size,
and the SOM's winner search can amplify that into another map) with the HM frozen
(section 5.3). With no ``--set`` it gives back the SOM of ``--weights`` exactly (a file
trained with the default ``--block``). ``--block N`` trains it in other blocks;
``--som-seed S`` draws the SOM's initial weights from ``default_rng(S)`` instead of the
model's generator: another map on the same HM area and stream, so that a SOM setting can be
judged over several maps, not one draw.  A model with ``som_maps`` > 1 learns all its maps
again and chooses among them again (``--som-seed`` replaces map 0's initial weights); ``--set
som_maps=1`` learns one map.  NumPy only, no ROS.
"""
import argparse

import numpy as np

from mirrorbot_student.cliargs import parse_overrides
from mirrorbot_student.models import HierarchicalStudent, encode_demos, load_model
from mirrorbot_student.online import BLOCK
from mirrorbot_student.training import training_data


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", required=True, help="a trained hierarchical model (.npz)")
    ap.add_argument("--out", required=True, help="where to save the model with the new SOM")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="hyperparameter override for the new SOM (repeatable)")
    ap.add_argument("--som-seed", type=int, default=None,
                    help="draw the SOM's initial weights from this seed instead of the model's "
                         "generator (another map on the same HM area and stream)")
    ap.add_argument("--block", type=int, default=BLOCK,
                    help=f"steps per learned block (default {BLOCK}, as mirrorbot train)")
    a = ap.parse_args(argv)
    if a.block <= 0:
        ap.error(f"--block must be positive, got {a.block}")
    src = load_model(a.weights)
    if src.MODEL != "hierarchical":
        ap.error(f"--weights: a hierarchical model is needed, got {src.MODEL!r}")
    try:
        model = HierarchicalStudent(**src.get_params()).set_params(**parse_overrides(a.set))
    except ValueError as exc:
        ap.error(f"--set: {exc}")
    Z, _ = encode_demos(training_data("hierarchical", model.total_steps, model.seed,
                                      recovery=model.params["recovery"],
                                      recovery_run=model.params["recovery_run"]))
    model._initialise()
    for name in ("w_bu_", "w_td_", "hm_n_"):
        getattr(model, name)[...] = getattr(src, name)
    model.n_steps_seen_ = model.total_steps
    if a.som_seed is not None:
        model.som_area_.init_weights(np.random.default_rng(a.som_seed), model.n_hidden)
    for s in range(0, min(len(Z), model.som_total_steps), a.block):
        model._learn_som(Z[s:s + a.block])
    model.save(a.out)
    print(f"saved {a.out}: SOM {tuple(model.params['som_grid'])} on the HM area of {a.weights}")


if __name__ == "__main__":
    main()
