#!/usr/bin/env python3
"""Where a word's winning mass piles up on the single layer, and which steps pile up there.

    python scripts/probe_hotspots.py --weights W [W ...] [--episodes 100] [--seed 1]
        [--json FILE]

The word-region (hot-spot) index of ``mirrorbot analyse`` counts the one half-maximum region
of a word's smoothed wins that holds the most of them (``analysis.hot_spots``). A word whose
wins pile up in two places of its own block scores low although its units are contiguous.
For every word this prints each hot spot's share of the word's wins and of the area, and the
test steps its units win: their mean distance from the front wall x and lateral offset y
(metres, the perceptual frame), and the teacher's actions there (forward, backward, turn
right, turn left). One JSON line per weight file and word; the steps are
``evaluate.eval_stream(episodes, seed)``, the analysis stream.
"""
import argparse
import json
import sys

import numpy as np

from mirrorbot_sim.frame import world_to_perceived
from mirrorbot_student import analysis
from mirrorbot_student.codes import WORDS
from mirrorbot_student.evaluate import eval_stream
from mirrorbot_student.models import encode_demos, envelope_matrix, load_model


def spots_of_word(win, sel, shape, steps):
    """The hot spots of the steps ``sel`` won by ``win``, with the steps each one wins.

    win : int (T,) winners ; sel : bool (T,) the word's steps ; shape : (rows, cols) ;
    steps : dict of (T,) arrays ``x``, ``y``, ``action``. Returns a list of dict, most mass
    first, and the share of the word's wins outside every hot spot.
    """
    K = shape[0] * shape[1]
    mass = np.bincount(win[sel], minlength=K).astype(np.float64)
    mass /= mass.sum()
    G = envelope_matrix(shape, analysis.REGION_SIGMA, 0.0).astype(np.float64)
    labels, regions = analysis.hot_spots(mass @ G, mass, shape)
    out = []
    for rank, (m, a) in enumerate(regions, start=1):
        st = sel & (labels[win] == rank)
        out.append({"mass_share": round(m, 3), "area_share": round(a, 3),
                    "mean_x": round(float(steps["x"][st].mean()), 2),
                    "mean_y": round(float(steps["y"][st].mean()), 2),
                    "teacher_actions": np.bincount(steps["action"][st], minlength=4).tolist()})
    return out, round(1.0 - sum(m for m, _ in regions), 3)


def probe(path, Z, words, steps):
    """One JSON-ready row per word for the single-layer weights at ``path``."""
    model = load_model(path)
    if model.MODEL != "single":
        raise ValueError(f"{path}: a {model.MODEL!r} model; the probe reads the single layer")
    win, shape, _ = analysis.word_winners(model, Z)
    rows = []
    for w in WORDS:
        spots, outside = spots_of_word(win, words == w, shape, steps)
        rows.append({"weights": str(path), "config": model.config,
                     "train_seed": int(model.seed), "n_steps_trained": int(model.n_steps_seen_),
                     "word": w, "hot_spots": spots, "outside": outside})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", nargs="+", required=True)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", help="also write the rows to this file (JSON lines)")
    a = ap.parse_args(argv)
    if a.episodes < 1:
        ap.error(f"--episodes must be positive, got {a.episodes}")
    d = eval_stream(a.episodes, a.seed)
    Z, _ = encode_demos(d)
    pose = np.asarray(d["pose"], np.float64)
    x, y, _ = world_to_perceived(pose[:, 0], pose[:, 1], pose[:, 2])
    steps = {"x": np.asarray(x), "y": np.asarray(y),
             "action": np.asarray(d["action"]).astype(int)}
    words = np.asarray(d["word"]).astype(str)
    rows = []
    for path in a.weights:
        try:
            rows += probe(path, Z, words, steps)
        except (OSError, ValueError) as exc:
            sys.exit(f"probe_hotspots: {exc}")
    for r in rows:
        print(json.dumps(r))
    if a.json:
        with open(a.json, "w") as f:
            f.writelines(json.dumps(r) + "\n" for r in rows)


if __name__ == "__main__":
    main()
