#!/usr/bin/env python3
"""Single `best`'s word topography against `paper`'s, paired by training seed (issue 16).

    python scripts/topography_pairs.py --best 'B*.analyse1.json' --paper 'P*.analyse1.json'
        [--json]

Issue 16 asks that the `best` single layer keep "the paper's word topography at least as well
as `paper` does".  Each ``mirrorbot analyse --out`` file of ``--best`` is paired with the
``--paper`` file of the same training seed (and analysis seed); for each of the six numbers
of Fig. 8's regions -- topography index, overlap and own-block share, in the weights
(``word_weights``) and on the winning mass (``word_regions``) -- the script prints the means,
the paired difference `best` - `paper` (mean and standard error over the pairs) and the
pairs in which `best` is at least as good (a higher index or own-block share, a lower
overlap).  `best` is read three ways: the kept layer (the metric itself), and, where the
file has ``word_layers`` (a union read-out), the mean and the worst of its layers.
NumPy only, no ROS.
"""
import argparse
import glob
import json
import sys

import numpy as np

#: (reading, metric, what) -> higher is better?
NUMBERS = (("weights", "word_weights", "index", True),
           ("weights", "word_weights", "overlap", False),
           ("weights", "word_weights", "own_block_share", True),
           ("wins", "word_regions", "index", True), ("wins", "word_regions", "overlap", False),
           ("wins", "word_regions", "own_block_share", True))


def _number(metric, what):
    """One number of a word_regions / word_weights result."""
    if what == "index":
        return metric["value"]
    if what == "overlap":
        return metric["details"]["overlap"]
    return metric["details"]["own_blocks"]["mass_share"]


def _best_readings(r, metric, reading, what, higher):
    """{'kept layer': x, 'layer mean': x, 'worst layer': x} of one `best` file."""
    out = {"kept layer": _number(r[metric], what)}
    layers = r.get("word_layers", {}).get("details", {}).get("layers")
    if layers:
        xs = [layer[reading][what] for layer in layers]
        out["layer mean"] = float(np.mean(xs))
        out["worst layer"] = float(min(xs) if higher else max(xs))
    return out


def _load(pattern, flag):
    paths = sorted(glob.glob(pattern))
    if not paths:
        raise ValueError(f"{flag} {pattern}: no file matches (expected 'mirrorbot analyse "
                         "--out' JSON files)")
    out = {}
    for path in paths:
        try:
            with open(path) as f:
                r = json.load(f)
            key = (int(r["train_seed"]), int(r["eval_seed"]))
            for metric in ("word_weights", "word_regions"):
                _number(r[metric], "overlap")
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{flag} {path}: not an 'analyse --out' file with word_weights "
                             f"and word_regions ({type(exc).__name__}: {exc})") from None
        out[key] = r
    return out


def pairs(best, paper):
    """Rows ``{reading, what, best_as, n, best, paper, diff, se, as_good}`` over the pairs."""
    keys = sorted(set(best) & set(paper))
    if not keys:
        raise ValueError("no training seed (and analysis seed) is in both --best and --paper")
    rows = []
    for reading, metric, what, higher in NUMBERS:
        p = np.array([_number(paper[k][metric], what) for k in keys], np.float64)
        b = [_best_readings(best[k], metric, reading, what, higher) for k in keys]
        for name in b[0]:
            if not all(name in x for x in b):
                continue
            x = np.array([v[name] for v in b], np.float64)
            d = x - p
            good = d >= 0 if higher else d <= 0
            rows.append({"reading": reading, "what": what, "best_as": name, "n": len(keys),
                         "best": float(x.mean()), "paper": float(p.mean()),
                         "diff": float(d.mean()),
                         "se": float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else None,
                         "as_good": int(good.sum()), "higher_is_better": higher})
    return rows, keys


def table(rows):
    lines = ["| reading | number | `best` as | pairs | `best` | `paper` | `best` − `paper` (± se) "
             "| pairs `best` ≥ `paper` |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        se = "" if r["se"] is None else f" ± {r['se']:.3f}"
        lines.append(f"| {r['reading']} | {r['what'].replace('_', ' ')}"
                     f"{'' if r['higher_is_better'] else ' (lower is better)'} | {r['best_as']} "
                     f"| {r['n']} | {r['best']:.3f} | {r['paper']:.3f} | {r['diff']:+.3f}{se} "
                     f"| {r['as_good']} / {r['n']} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--best", required=True, help="glob of the `best` analyse files")
    ap.add_argument("--paper", required=True, help="glob of the `paper` analyse files")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args(argv)
    try:
        rows, keys = pairs(_load(args.best, "--best"), _load(args.paper, "--paper"))
    except ValueError as exc:
        print(f"topography_pairs: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"pairs": [list(k) for k in keys], "rows": rows}, indent=1))
    else:
        print(f"{len(keys)} pairs (training seed, analysis seed): {keys}")
        print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
