#!/usr/bin/env python3
"""Mean (min) of the headline figures over several evaluation JSON files.

    python scripts/summarise_runs.py 'runs/final/single_best_*.json'
    ['runs/final/single_paper_*.json' ...]

Each pattern is one column (e.g. one model/config over its training seeds), as the README's
results tables print them. The files are what ``mirrorbot evaluate --json`` or
``mirrorbot train --seeds ...`` write.
"""
import glob
import json
import sys


def _net(r):
    """The network-only performance block (older files: the only block there is)."""
    return r.get("performance_network_only", r["performance"])


ROWS = [
    ("step recognition", lambda r: r["recognition"]["step_accuracy"]),
    ("k-NN ceiling", lambda r: r["recognition"]["ceiling_step_accuracy"]),
    ("episode recognition", lambda r: r["recognition"]["episode_accuracy"]),
    *[(f"network-only success {w}", lambda r, w=w: _net(r)[w]["success_rate"])
      for w in ("go", "pick", "lift")],
    *[(f"  without collision {w}", lambda r, w=w: _net(r)[w]["success_without_collision_rate"])
      for w in ("go", "pick", "lift")],
    *[(f"  collisions/episode {w}", lambda r, w=w: _net(r)[w]["collisions_per_episode"])
      for w in ("go", "pick", "lift")],
    *[(f"  steps / teacher's {w}", lambda r, w=w: _net(r)[w]["steps_ratio"])
      for w in ("go", "pick", "lift")],
    *[(f"success with controller memory {w}", lambda r, w=w: r["performance"][w]["success_rate"])
      for w in ("go", "pick", "lift")],
    ("action agreement", lambda r: r["performance"]["action_agreement"]),
    ("mirror overlap", lambda r: r["mirror"]["overlap"]),
    ("  (mismatched baseline)", lambda r: r["mirror"]["mismatched_baseline"]),
]


def main(patterns):
    if not patterns:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    columns = []
    for pat in patterns:
        files = sorted(glob.glob(pat))
        if not files:
            print(f"summarise_runs: no file matches {pat!r}", file=sys.stderr)
            return 2
        runs = []
        for f in files:
            try:
                with open(f) as fh:
                    run = json.load(fh)
                if not isinstance(run, dict):
                    raise ValueError(f"expected a JSON object, got {type(run).__name__}")
                runs.append(run)
            except (OSError, ValueError) as exc:
                print(
                    f"summarise_runs: {f} is not an evaluation JSON file ({exc})", file=sys.stderr
                )
                return 2
        columns.append((pat, runs))
    print("| figure | " + " | ".join(f"`{p}` (n={len(r)})" for p, r in columns) + " |")
    print("|---|" + "---|" * len(columns))
    for name, get in ROWS:
        cells = []
        for _, runs in columns:
            try:
                vals = [float(get(r)) for r in runs]
            except (AttributeError, KeyError, TypeError):
                cells.append("-")
                continue
            cells.append(f"{sum(vals) / len(vals):.3f} ({min(vals):.2f})")
        print(f"| {name} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
