#!/usr/bin/env python3
"""Single `best`: re-seat idle units at the stream steps the performance read-out gets wrong?

    python scripts/probe_recruit.py --seed S --out W.npz [--per-block 3] [--idle 3.0] [--start 1.0]
        [--half-life 50000] [--steps 1000000] [--candidates 1]

Trains single ``best`` as ``mirrorbot train`` does (the online learner, 1,000-step blocks)
with one rule added after every learned block: the block's steps are performed by the
layer (vision + word, motor omitted, the reconstruction winner), and at up to
``--per-block`` of the steps whose read-out action is not the teacher's (in stream order,
Hart's rule among the block's new units: a step a new unit already answers rightly is
skipped) an *idle* unit is re-seated as that step's input (W^td column = the weighted
input, W^bu row = it at unit length), as ``init_from_data`` seats the units from the first
block.  A unit is idle when its count of performance wins, decayed with ``--half-life``
steps, is below ``--idle``; a seated unit starts at ``--start`` (the first block's too),
and among the idle units the one whose W^td column is nearest to the input is taken (its
neighbours are alike).
Why: the 'go' misses of single ``best`` are states the first block never visited, so no
unit starts there (docs/models.md "Why seed 112's 'go' fails at one corner"); this gives
the later stream a way to add them.  Prints one JSON line (the training summary and the
numbers of steps, read-out errors and re-seated units); evaluate the file with
``mirrorbot evaluate``.

A probe, not a model option: it wraps ``SingleLayerStudent._learn``, and the counts are not
saved with the weights (a restart would not continue them).  NumPy only, no ROS.
"""
import argparse
import json

import numpy as np

from mirrorbot_sim.constraints import seed_arg
from mirrorbot_student.models import L, M, V, SingleLayerStudent
from mirrorbot_student.training import train_one


def _readout_errors(model, Zw, y):
    """Performance winners (T,) and the steps (in order) whose read-out action is not ``y``."""
    mask = np.zeros(Zw.shape[1], np.float32)
    mask[V], mask[L] = 1.0, 1.0
    k = model._winners(Zw, mask)
    action = np.argmax(model._prototypes()[M][:, k], axis=0)
    return k, mask, np.flatnonzero(action != y)


def _answered(x, label, winner_d2, new):
    """Hart's rule: a unit seated in this block is nearer than the winner and right."""
    if not new:
        return False
    d2, lab = min(((((x - a) ** 2).sum(), b) for a, b in new), key=lambda t: t[0])
    return d2 < winner_d2 and lab == label


class Recruiter:
    """The rule, with each layer's decayed win counts."""

    def __init__(self, per_block, idle, start, half_life):
        self.per_block, self.idle, self.start = int(per_block), float(idle), float(start)
        self.half_life = float(half_life)
        self.stats = {"steps": 0, "errors": 0, "reseated": 0}
        self.wins = {}

    def after_block(self, model, Z):
        Zw = Z * model._weights_vector()[None, :]
        y = np.argmax(Z[:, M], axis=1)
        k, mask, errors = _readout_errors(model, Zw, y)
        wins = self.wins.setdefault(id(model), np.full(model.n_hidden, self.start))
        wins *= 0.5 ** (len(Z) / self.half_life)
        wins += np.bincount(k, minlength=model.n_hidden)
        self.stats["steps"] += len(Z)
        self.stats["errors"] += len(errors)
        P, new = model._prototypes(), []
        for i in errors:
            if len(new) >= self.per_block:
                break
            x = Zw[i] * mask
            if _answered(x, y[i], ((x - P[:, k[i]] * mask) ** 2).sum(), new):
                continue
            idle = np.flatnonzero(wins < self.idle)
            if not len(idle):
                break
            u = idle[np.argmin(((model.w_td_[:, idle] - Zw[i][:, None]) ** 2).sum(axis=0))]
            model.w_td_[:, u] = Zw[i]
            model.w_bu_[u] = Zw[i] / max(float(np.linalg.norm(Zw[i])), 1e-12)
            wins[u] = self.start
            new.append((x, y[i]))
        if new:
            model._proto = None
            self.stats["reseated"] += len(new)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=seed_arg, required=True, help="training seed")
    ap.add_argument("--out", required=True, help="the weight file to write")
    ap.add_argument("--per-block", type=int, default=3,
                    help="units re-seated per block, at most (0: the rule is off)")
    ap.add_argument("--idle", type=float, default=3.0,
                    help="decayed wins below which a unit is idle")
    ap.add_argument("--start", type=float, default=1.0,
                    help="the count a unit starts with when it is seated")
    ap.add_argument("--half-life", type=float, default=50_000.0,
                    help="of the win counts, in steps")
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--candidates", type=int, default=1, help="layers (best has 5)")
    args = ap.parse_args(argv)
    rule = Recruiter(args.per_block, args.idle, args.start, args.half_life)
    learn = SingleLayerStudent._learn

    def _learn(model, Z, changed):
        learn(model, Z, changed)
        if rule.per_block > 0:
            rule.after_block(model, Z)

    SingleLayerStudent._learn = _learn
    summary = train_one("single", "best", args.steps, args.seed, args.out, progress=False,
                        overrides={"candidates": args.candidates})
    print(json.dumps({**summary, **vars(args), **rule.stats}))


if __name__ == "__main__":
    main()
