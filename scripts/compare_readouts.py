#!/usr/bin/env python3
"""Network-only success of each SOM read-out of a hierarchical model, on the same episodes.

    python scripts/compare_readouts.py --weights W.npz --seeds E1,E2,... [--episodes 200]
        [--validation] [--out F.jsonl]

For every evaluation seed E, one JSON line ``{"training_seed", "seed", "kept", "union",
"mean", "practised"}``: the success per word (go, pick, lift) of the model answering with
its kept SOM map, the union of its maps, their mean (``som_readout`` 'kept', 'union',
'mean'), and which of the three 'practised' answers with.  The episodes are
``mirrorbot evaluate --seed E``'s network-only ones (``practice.practice_success``, the
start states ``evaluate`` uses), so each number is that figure of ``mirrorbot evaluate
--set som_readout=...`` without the rest of the evaluation.  ``--validation`` adds the
learner's own practice seed (``practice.validation_seed``, with its taught words): the
record 'practised' chooses by.  A file from before the read-outs practised practises first
(seconds).  NumPy only, no ROS.
"""
import argparse
import json
import sys

from mirrorbot_student import practice
from mirrorbot_student.models import SOM_ANSWERS, load_model


def compare(model, seed, episodes, said=None):
    """``{readout: [go, pick, lift]}`` of each of :data:`SOM_ANSWERS` on one seed's episodes."""
    scores = model.readout_success(SOM_ANSWERS, seed, episodes, said=said)
    return {r: [round(float(v), 4) for v in row] for r, row in zip(SOM_ANSWERS, scores)}


def _seeds(text):
    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected integers separated by commas")
    if not seeds:
        raise argparse.ArgumentTypeError("expected at least one evaluation seed")
    return seeds


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--weights", required=True, help="a hierarchical weight file (.npz)")
    ap.add_argument("--seeds", required=True, type=_seeds, help="evaluation seeds, E1,E2,...")
    ap.add_argument("--episodes", type=int, default=200, help="episodes per word (200)")
    ap.add_argument("--validation", action="store_true",
                    help="also the learner's own practice seed (validation seed + training seed)")
    ap.add_argument("--out", help="append the JSON lines to this file (default: print them)")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error(f"--episodes {args.episodes}: expected a positive number")
    try:
        model = load_model(args.weights)
    except (OSError, ValueError) as exc:
        print(f"compare_readouts: cannot load {args.weights}: {exc}", file=sys.stderr)
        return 2
    if model.MODEL != "hierarchical" or int(model.params["som_maps"]) < 2:
        print(f"compare_readouts: {args.weights} is a {model.MODEL} model with "
              f"{model.params.get('som_maps', 1)} SOM map(s): expected a hierarchical model "
              "with som_maps > 1", file=sys.stderr)
        return 2
    model.params["som_readout"] = "practised"
    choice = model.som_readout_choice()
    if choice is None:
        print(f"compare_readouts: {args.weights} has not chosen its SOM map yet (trained "
              f"{model.n_steps_seen_} of {model.n_training_steps} steps): expected a model "
              "trained to the end", file=sys.stderr)
        return 2
    practised = choice["readout"]
    runs = [(s, None) for s in args.seeds]
    if args.validation:
        runs.append((practice.validation_seed(model.seed), practice.taught_words(model)))
    sink = open(args.out, "a") if args.out else sys.stdout
    try:
        for seed, said in runs:
            row = {"training_seed": model.seed, "seed": seed,
                   **compare(model, seed, args.episodes, said), "practised": practised}
            print(json.dumps(row), file=sink, flush=True)
    finally:
        if args.out:
            sink.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
