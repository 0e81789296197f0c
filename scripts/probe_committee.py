#!/usr/bin/env python3
"""Single `best`: perform with a committee of the five candidate layers instead of the kept one?

    python scripts/probe_committee.py --committee {mean,vote,top3,perword}
        --weights W.npz --episodes 200 --seed E [--out F.json] [mirrorbot evaluate options]

Runs ``mirrorbot evaluate`` with the single layer's ``perform`` replaced by a committee of
the file's layers (``candidates`` > 1): ``mean``, the mean of every layer's motor read-out;
``vote``, the most layers' strongest motor unit (a tie goes to the kept layer's); ``top3``,
the mean of the three layers with the best mean practice success (``candidate_validation_``);
``perword``, each word performed by the layer that practised that word best.  Recognition
and the hidden activation stay the kept layer's.  The fifth reading, the unit nearest to the
input over all layers, is the model option ``candidate_readout="union"`` (``--set
candidate_readout='"union"'``), not this probe.  NumPy only, no ROS.
"""
import argparse
import sys

import numpy as np

from mirrorbot_student.codes import WORDS
from mirrorbot_student.evaluate import main as evaluate_main
from mirrorbot_student.models import SingleLayerStudent, decode_word

COMMITTEES = ("mean", "vote", "top3", "perword")


def committee_perform(kind, alone):
    """A ``perform(model, vision, language)`` of the committee ``kind`` (``alone``: one layer)."""
    def perform(model, vision, language):
        if not model.candidates_:
            return alone(model, vision, language)
        layers, scores = model.layers_in_draw_order(), model.candidate_validation_
        if kind == "perword":
            out = np.zeros((len(vision), 4), np.float32)
            said = np.array([WORDS.index(decode_word(row)[0]) for row in language])
            for w in np.unique(said):
                rows = said == w
                out[rows] = alone(layers[int(np.argmax(scores[:, w]))], vision[rows],
                                  language[rows])
            return out
        members = [model, *model.candidates_]
        if kind == "top3":
            members = [layers[int(d)]
                       for d in np.argsort(-scores.mean(axis=1), kind="stable")[:3]]
        outs = [alone(m, vision, language) for m in members]
        if kind != "vote":
            return np.mean(outs, axis=0)
        votes = np.zeros_like(outs[0])
        for o in outs:
            votes[np.arange(len(o)), np.argmax(o, axis=1)] += 1.0
        return votes + 1e-3 * outs[0]       # a tie goes to the kept layer's unit
    return perform


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], add_help=False)
    ap.add_argument("--committee", choices=COMMITTEES, required=True)
    args, rest = ap.parse_known_args(argv)
    SingleLayerStudent.perform = committee_perform(args.committee, SingleLayerStudent.perform)
    return evaluate_main(rest)


if __name__ == "__main__":
    sys.exit(main())
