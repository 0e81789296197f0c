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

from mirrorbot_student.codes import LANGUAGE, MOTOR, VISION, WORDS
from mirrorbot_student.evaluate import network_only, student_policy
from mirrorbot_student.models import encode_demos, load_model
from mirrorbot_student.training import training_data
from probe_capacity import lookup_policy, success      # this folder (a sibling script)


def training_stream(model, steps):
    """(Z (steps, 180), motor_changed (steps,), words (steps,)) of the model's training stream."""
    d = training_data("hierarchical", steps, model.seed,
                      recovery=float(model.params.get("recovery") or 0.0),
                      recovery_run=float(model.params.get("recovery_run", 1.0)))
    Z, changed = encode_demos(d)
    return Z, changed, np.asarray(d["word"]).astype(str)


def load_hierarchical(path, prog):
    """The hierarchical model in ``path``; exits with a one-line error (``prog: ...``) if not."""
    try:
        model = load_model(path)
    except (OSError, ValueError) as exc:
        sys.exit(f"{prog}: {exc}")
    if model.MODEL != "hierarchical":
        sys.exit(f"{prog}: {path} holds a {model.MODEL!r} model, expected a hierarchical one")
    return model


def _learn_keys_after(model, Z):
    """Replace the SOM's keys by the final map's: the inputs Z each unit wins now.

    (The model learns its keys during the SOM's fine phase; a file from before has none.)
    """
    som = model.som_area_
    won = som.winner(Z[:, LANGUAGE], model.hm_activation(Z[:, VISION], Z[:, MOTOR]), "both")
    key_sum = np.zeros(som.key_sum_.shape)
    np.add.at(key_sum, won, model.hm_activation(Z[:, VISION]))
    model.som_key_sum_ = key_sum
    model.som_key_count_ = np.bincount(won, minlength=som.n_units).astype(np.float64)


def _read_out(model, som_key):
    """The model's own performance read-out, with or without the SOM keys."""
    model.params["som_key"] = som_key
    return student_policy(model)          # memoryless within network_only


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", required=True)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--table", type=int, default=20_000)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    model = load_hierarchical(a.weights, "probe_hierarchical")
    Z, _, words = training_stream(model, max(a.steps, a.table))
    _learn_keys_after(model, Z[:a.steps])
    hv = model.hm_activation(Z[:a.table, VISION])
    act = np.argmax(Z[:a.table, MOTOR], axis=1)
    w_tab = words[:a.table]
    policies = {
        "som": lambda: _read_out(model, False),
        "som_key": lambda: _read_out(model, True),
        "hm_nn": lambda: lookup_policy({w: (hv[w_tab == w], act[w_tab == w]) for w in WORDS},
                                       model.hm_activation),
        "vision_nn": lambda: lookup_policy(
            {w: (Z[:a.table][w_tab == w][:, VISION], act[w_tab == w]) for w in WORDS}),
    }
    result = {"weights": a.weights, "episodes": a.episodes, "eval_seed": a.seed,
              "som_key_steps": a.steps, "table_steps": a.table, "policies": {}}
    with network_only(model):
        for name, make in policies.items():
            result["policies"][name] = r = success(make(), a.episodes, a.seed)
            print(name, " ".join(f"{w} {r[w]['success_rate']:.2f} "
                                 f"({r[w]['collisions_per_episode']:.2f})" for w in WORDS),
                  flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
