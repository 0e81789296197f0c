#!/usr/bin/env python3
"""Where the hierarchical model loses 'pick': its HM code against its SOM read-out (issue 16).

    python scripts/probe_hierarchical.py --weights W.npz [--episodes 100] [--seed 7]
        [--steps 100000] [--table 20000] [--json FILE]

Four memoryless policies run closed loop from the start states of ``evaluate`` (seed
``--seed``), each word on its own:

* ``som`` -- the model's own performance read-out (HM from vision alone, the SOM winner
  from language + HM, motor through W^td from the winner's HM pattern);
* ``som_key`` -- the same, but the winner is matched on each SOM unit's *key*: the mean
  vision-only HM code of the training inputs the unit wins (``--steps`` steps of the
  model's training stream), so the query and the unit are compared in the same code;
* ``hm_nn`` -- a lookup: the action of the nearest of ``--table`` training steps of the
  same word, compared on their vision-only HM codes (is the HM code fine enough?);
* ``vision_nn`` -- the same lookup on the vision code itself (the input's ceiling).

The training stream is the one ``mirrorbot train`` gives the model's seed (its recovery
demonstrations included).  NumPy only, no ROS.
"""
import argparse
import json
import sys

import numpy as np

from mirrorbot_student.codes import (LANGUAGE, LANGUAGE_SIZE, MOTOR, VISION, WORDS,
                                     language_code, vision_code_world)
from mirrorbot_student.models import encode_demos, load_model
from mirrorbot_student.training import DATA_SEED_OFFSET
from mirrorbot_teacher.behaviours import run_episode
from mirrorbot_teacher.sequencer import demonstrations
from mirrorbot_teacher.teacher_eval import loop_start_poses


def _stream(model, steps):
    """(Z (steps, 180), words (steps,)) of the model's training stream."""
    recovery = float(model.params.get("recovery") or 0.0)
    kwargs = {"perturb": recovery} if recovery else {}
    d = demonstrations(steps, seed=DATA_SEED_OFFSET + int(model.seed), **kwargs)
    Z, _ = encode_demos(d)
    return Z, np.asarray(d["word"]).astype(str)


def _som_keys(model, Z):
    """Each SOM unit's mean vision-only HM code over the inputs it wins, (K, H)."""
    som = model.som_area_
    won = som.winner(Z[:, LANGUAGE], model.hm_activation(Z[:, VISION], Z[:, MOTOR]), "both")
    hv = model.hm_activation(Z[:, VISION]).astype(np.float64)
    count = np.bincount(won, minlength=som.n_units).astype(np.float64)
    keys = np.zeros((som.n_units, hv.shape[1]))
    np.add.at(keys, won, hv)
    keys[count > 0] /= count[count > 0, None]
    never = count == 0                  # a unit that wins nothing keeps its own pattern
    keys[never] = som.hm_pattern(np.flatnonzero(never))
    return keys


def _som_policy(model, keys=None):
    som = model.som_area_
    W = som.w_som_.astype(np.float64)
    units = W if keys is None else np.c_[W[:, :LANGUAGE_SIZE], keys]
    motor = model.hm_area_.motor(som.hm_pattern(np.arange(som.n_units)).astype(np.float32))
    lw = float(model.params["som_language_weight"])

    def policy(word, pose):
        v = np.asarray(vision_code_world(pose), np.float32).reshape(1, -1)
        q = np.r_[np.ravel(language_code(word)) * lw, model.hm_activation(v)[0]]
        return int(np.argmax(motor[np.argmin(((units - q) ** 2).sum(axis=1))]))
    return policy


def _lookup_policy(table, code):
    """Nearest stored step of the word, on ``code(vision (1, 96)) -> (1, D)``."""
    def policy(word, pose):
        X, a = table[word]
        q = code(np.asarray(vision_code_world(pose), np.float32).reshape(1, -1))[0]
        return int(a[np.argmin(((X - q) ** 2).sum(axis=1))])
    return policy


def _run(policy, episodes, seed):
    out = {}
    for i, w in enumerate(WORDS):
        starts = loop_start_poses(w, episodes, seed + 17 * (i + 1))
        res = [run_episode(w, p, policy) for p in starts]
        out[w] = {"success_rate": float(np.mean([r.success for r in res])),
                  "collisions_per_episode": float(np.mean([r.collisions for r in res]))}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", required=True)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--table", type=int, default=20_000)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    try:
        model = load_model(a.weights)
    except (OSError, ValueError) as exc:
        sys.exit(f"probe_hierarchical: {exc}")
    if model.MODEL != "hierarchical":
        sys.exit(f"probe_hierarchical: {a.weights} holds a {model.MODEL!r} model, expected a "
                 "hierarchical one")
    Z, words = _stream(model, max(a.steps, a.table))
    hv = model.hm_activation(Z[:a.table, VISION])
    act = np.argmax(Z[:a.table, MOTOR], axis=1)
    w_tab = words[:a.table]
    policies = {
        "som": _som_policy(model),
        "som_key": _som_policy(model, _som_keys(model, Z[:a.steps])),
        "hm_nn": _lookup_policy({w: (hv[w_tab == w], act[w_tab == w]) for w in WORDS},
                                model.hm_activation),
        "vision_nn": _lookup_policy({w: (Z[:a.table][w_tab == w][:, VISION], act[w_tab == w])
                                     for w in WORDS}, lambda v: v),
    }
    result = {"weights": a.weights, "episodes": a.episodes, "eval_seed": a.seed,
              "som_key_steps": a.steps, "table_steps": a.table, "policies": {}}
    for name, pol in policies.items():
        result["policies"][name] = r = _run(pol, a.episodes, a.seed)
        print(name, " ".join(f"{w} {r[w]['success_rate']:.2f} "
                             f"({r[w]['collisions_per_episode']:.2f})" for w in WORDS), flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
