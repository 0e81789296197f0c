#!/usr/bin/env python3
"""How many prototypes a memoryless 1-NN policy needs, and where they must sit (issue 16).

    python scripts/probe_capacity.py [--episodes 100] [--seed 1] [--data-seed 5]
        [--random 768,2000,5000,20000] [--condensed 3000,6000,20000] [--json FILE]

A policy here is a lookup on the vision code (within the word): the action of the nearest
stored teacher step (Euclidean), memoryless, run closed loop from the start states of
``evaluate`` (seed ``--seed``).  'random N': N teacher-loop steps (recovery 0.1) stored as
they come; 'condensed N': Hart's condensed nearest-neighbour set of N steps
(``models.condensed_set`` per word, unlimited budget), i.e. the steps a 1-NN needs to give
every one of the N its teacher action.  The single layer's performance read-out is such a
lookup over its 768 units' inputs, so this says whether 768 units can suffice.
"""
import argparse
import json
import sys

import numpy as np

from mirrorbot_student.codes import VISION, WORDS, vision_code_world
from mirrorbot_student.evaluate import start_pose_seed
from mirrorbot_student.models import condensed_set, encode_demos
from mirrorbot_teacher.behaviours import run_episode
from mirrorbot_teacher.sequencer import demonstrations
from mirrorbot_teacher.teacher_eval import loop_start_poses


def _table(n, data_seed, condensed):
    """{word: (vision codes (k, 96), actions (k,))} of n teacher-loop steps."""
    d = demonstrations(n, seed=data_seed, perturb=0.1)
    Z, _ = encode_demos(d)
    words = np.asarray(d["word"]).astype(str)
    action = np.asarray(d["action"]).astype(int)
    table = {}
    for w in WORDS:
        V, a = Z[words == w][:, VISION], action[words == w]
        if condensed:
            keep = condensed_set(V, a, len(V))
            V, a = V[keep], a[keep]
        table[w] = (V, a)
    return table


def lookup_policy(table, code=None):
    """``policy(word, pose)``: the action of the nearest stored step of the word.

    ``table``: {word: (codes (k, D), actions (k,))}; ``code(vision (1, 96)) -> (1, D)`` turns
    the perceived vision code into the stored codes' space (None: the vision code itself).
    """
    def policy(word, pose):
        X, a = table[word]
        v = np.asarray(vision_code_world(pose), np.float32).reshape(1, -1)
        q = v[0] if code is None else code(v)[0]
        return int(a[np.argmin(((X - q) ** 2).sum(axis=1))])
    return policy


def success(policy, episodes, seed):
    """{word: success rate, collisions per episode} of a memoryless ``policy``, closed loop."""
    out = {}
    for i, w in enumerate(WORDS):
        starts = loop_start_poses(w, episodes, start_pose_seed(i, seed))
        res = [run_episode(w, p, policy) for p in starts]
        out[w] = {"success_rate": float(np.mean([r.success for r in res])),
                  "collisions_per_episode": float(np.mean([r.collisions for r in res]))}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--data-seed", type=int, default=5)
    ap.add_argument("--random", default="768,2000,5000,20000")
    ap.add_argument("--condensed", default="3000,6000,20000")
    ap.add_argument("--json", help="also write the rows to this file")
    a = ap.parse_args(argv)
    rows = []
    for kind, spec in (("random", a.random), ("condensed", a.condensed)):
        for n in [int(x) for x in spec.split(",") if x]:
            table = _table(n, a.data_seed, kind == "condensed")
            r = success(lookup_policy(table), a.episodes, a.seed)
            for w in WORDS:
                r[w] = {"stored": int(len(table[w][1])), **r[w]}
            rows.append({"kind": kind, "steps": n, **r})
            print(f"{kind:9s} {n:6d} steps: stored " + " / ".join(
                str(r[w]["stored"]) for w in WORDS) + "; success " + " / ".join(
                f"{r[w]['success_rate']:.2f}" for w in WORDS), flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
