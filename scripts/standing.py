#!/usr/bin/env python3
"""Every (training seed, evaluation seed) cell measured with the current students.

    python scripts/standing.py [--results DIR] [--held-out] [--json]

Pools the network-only figures that docs/results/issue16 holds for the two `best` students
as they are configured now -- single `best` with five staggered layers whose units all
answer (``candidate_start="staggered"``, ``candidate_readout="union"``, since the
twenty-eighth session) and hierarchical `best` with three staggered SOM maps and the
read-out its practice chose among the kept map, the union and the mean of the maps
(``som_stagger=0.2``, ``som_readout="practised"``, since the thirty-first) -- whichever
session measured them and in whatever file shape, for both `best` students as they were
before (single: ``candidates=5``, the kept layer answering; hierarchical: the union of the
staggered maps answering, the thirtieth session, and before it ``som_maps=3`` on the same
blocks, the kept map answering), and for the hierarchical `paper` model and
single `paper` with Part 4's readings at 1M steps (docs/models.md), and prints one row per
word: cells, mean (min) success, cells at the issue's bar (0.90 for `best`, 0.80 for
`paper`), and the wall contacts and steps ratio against the issue's aims (<= 0.2, <= 1.25).

Sources, one cell per (training seed, evaluation seed), the first source that has it:

- ``mirrorbot evaluate --json`` files ``single_best_union_S.evalE.json``,
  ``single_best_candidates5_S.evalE.json``,
  ``hierarchical_best_staggered_practised_S.evalE.json``,
  ``hierarchical_best_staggered_union_S.evalE.json`` (then
  ``hierarchical_best_som_staggered_union_S.evalE.json``, the twenty-ninth session's probe:
  the same maps learned by ``scripts/probe_som_orders.py --order staggered`` after training,
  equal to the learner's bit for bit),
  ``hierarchical_best_som3_S.evalE.json`` (then ``hierarchical_best_som3_retrained_S.evalE.json``,
  the same models retrained in the twenty-ninth session), ``hierarchical_paper_S.evalE.json`` and
  ``single_paper_dp_sample_sw4to05sl05rec1_1m_S.evalE.json`` (whole models);
- the per-layer and per-map JSONL files of the sessions that chose among layers or maps:
  the row of the layer (map) the model keeps.  Single `best` keeps the layer of
  ``single_best_candidates5.practice.jsonl``'s ``kept_of_5``; the hierarchical maps of
  ``scripts/retrain_som.py`` (map 0 = ``"trainer"``, map k = ``--som-seed k``) are chosen
  as ``som_maps=3`` chooses them: the highest mean validation success, the earlier map
  on a tie (``som_maps=3`` reproduces those maps and choices bit for bit, docs/models.md).

``--held-out`` keeps only the evaluation seeds measured after the model's options were
chosen (``CHOSEN_ON`` lists, per row, the evaluation seeds that informed a choice).
"""
import argparse
import glob
import json
import os
import re
import sys

WORDS = ("go", "pick", "lift")
HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(HERE, "..", "docs", "results", "issue16")
BEST_BAR, PAPER_BAR, CONTACT_AIM, STEPS_AIM = 0.90, 0.80, 0.2, 1.25
#: the whole-model files of the `paper` rows (stem_S.evalE.json)
PAPER_STEMS = {"hierarchical_paper": "hierarchical_paper",
               "single_paper_part4_1m": "single_paper_dp_sample_sw4to05sl05rec1_1m"}
#: evaluation seeds that informed a choice of each row's options (docs/models.md): single
#: `best`'s read-out (the union of staggered layers), its layers before (candidates 3, then
#: 5), hierarchical `best`'s maps (som_maps), their staggered union (the probe's 8191 and
#: 12391, with the maps' seeds before), the practised read-out (compared with the union and
#: the mean on 15013, 16411 and 17519, where the union lost a word), the `paper` readings
#: (seed 7)
HIERARCHICAL_MAPS_CHOSEN_ON = {1733, 2311, 2741, 3089, 3331}
CHOSEN_ON = {"single_best": {9473},
             "single_best_kept": {3089, 4127, 5237, 6007, 6521},
             "hierarchical_best": HIERARCHICAL_MAPS_CHOSEN_ON | {8191, 12391, 15013, 16411,
                                                                 17519},
             "hierarchical_best_union": HIERARCHICAL_MAPS_CHOSEN_ON | {8191, 12391},
             "hierarchical_best_kept": HIERARCHICAL_MAPS_CHOSEN_ON,
             "hierarchical_paper": {7}, "single_paper_part4_1m": {7}}


def _jsonl(path):
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def _cell(row):
    """(success, contacts, steps ratio, steps ratio of the episodes both completed or None)
    per word of one evaluation row or JSON file (the JSONL rows lack the last)."""
    block = row.get("performance_network_only", row)
    return {w: (block[w]["success_rate"], block[w]["collisions_per_episode"],
                block[w]["steps_ratio"], block[w].get("steps_ratio_successful"))
            for w in WORDS}


def _whole_models(results, stem):
    cells = {}
    for path in sorted(glob.glob(os.path.join(results, f"{stem}_*.eval*.json"))):
        m = re.fullmatch(rf"{stem}_(\d+)\.eval(\d+)\.json", os.path.basename(path))
        if m:
            with open(path) as f:
                cells[int(m[1]), int(m[2])] = _cell(json.load(f))
    return cells


def single_best_kept_cells(results):
    """{(training seed, evaluation seed): cell} of single `best` before the union (the kept layer
    of ``candidates=5``)."""
    cells = _whole_models(results, "single_best_candidates5")
    kept = {r["training_seed"]: r["kept_of_5"]
            for r in _jsonl(os.path.join(results, "single_best_candidates5.practice.jsonl"))}
    layer_files = ["single_best_candidates5.jsonl", "single_best_r3_candidates_40to42.jsonl",
                   "single_best_r3_candidates_80to82.jsonl",
                   "single_best_r3_candidates_90to92.eval6007.jsonl"]
    for name in layer_files:
        for r in _jsonl(os.path.join(results, name)):
            if kept.get(r["training_seed"]) == r["draw"]:
                cells.setdefault((r["training_seed"], r["seed"]), _cell(r))
    return cells


def _kept_map(validation):
    """The map som_maps=3 keeps: the highest mean validation success, the earlier on a tie."""
    order = ["trainer", "1", "2"]
    means = {k: sum(r[w]["success_rate"] for w in WORDS) / 3 for k, r in validation.items()}
    return max((k for k in order if k in means), key=lambda k: (means[k], -order.index(k)))


def hierarchical_best_cells(results):
    """{(training seed, evaluation seed): cell} of hierarchical `best` (staggered maps, the
    practised read-out)."""
    return _whole_models(results, "hierarchical_best_staggered_practised")


def hierarchical_best_union_cells(results):
    """{(training seed, evaluation seed): cell} of hierarchical `best` of the thirtieth
    session (staggered maps, their union answering)."""
    cells = _whole_models(results, "hierarchical_best_staggered_union")
    for key, cell in _whole_models(results, "hierarchical_best_som_staggered_union").items():
        cells.setdefault(key, cell)
    return cells


def hierarchical_best_kept_cells(results):
    """{(training seed, evaluation seed): cell} of hierarchical `best` to the twenty-ninth
    session (``som_maps=3`` on the same blocks, the kept map answering)."""
    cells = _whole_models(results, "hierarchical_best_som3")
    # retrained in the twenty-ninth session; a cell an earlier file has keeps that file's
    for key, cell in _whole_models(results, "hierarchical_best_som3_retrained").items():
        cells.setdefault(key, cell)
    for name in ("hierarchical_best_som_maps_option_fresh60to62.jsonl",
                 "hierarchical_best_som_maps_option_sixth70to72.jsonl"):
        for r in _jsonl(os.path.join(results, name)):
            if r["kept"]:
                cells.setdefault((r["training_seed"], r["seed"]), _cell(r))
    for name in ("hierarchical_best_som_maps.jsonl",
                 "hierarchical_best_som_maps_fresh50to52.jsonl"):
        rows = [r for r in _jsonl(os.path.join(results, name))
                if list(r.get("som_grid", [32, 32])) == [32, 32]]
        for s in sorted({r["training_seed"] for r in rows}):
            validation = {r["som"]: r for r in rows
                          if r["training_seed"] == s and r["role"] == "validation"}
            if set(validation) != {"trainer", "1", "2"}:
                continue
            keep = _kept_map(validation)
            for r in rows:
                if r["training_seed"] == s and r["role"] == "evaluation" and r["som"] == keep:
                    cells.setdefault((s, r["seed"]), _cell(r))
    return cells


def summary(cells, bar=BEST_BAR):
    """Per word: cells, mean/min success, cells >= the bar, contacts and steps vs the aims."""
    out = {"cells": len(cells), "bar": bar, "training_seeds": sorted({s for s, _ in cells}),
           "evaluation_seeds": sorted({e for _, e in cells})}
    if not cells:
        return out
    for w in WORDS:
        succ = [c[w][0] for c in cells.values()]
        contacts = [c[w][1] for c in cells.values()]
        steps = [c[w][2] for c in cells.values() if c[w][2] is not None]
        # failed episodes mostly run to the step cap: the ratio over the episodes both completed
        # tells the path's length from the failures
        done = [c[w][3] for c in cells.values() if c[w][3] is not None]
        out[w] = {"success_mean": round(sum(succ) / len(succ), 3), "success_min": min(succ),
                  "cells_at_bar": sum(v >= bar for v in succ),
                  "contacts_mean": round(sum(contacts) / len(contacts), 3),
                  "contacts_max": max(contacts),
                  "cells_within_contact_aim": sum(v <= CONTACT_AIM for v in contacts),
                  "steps_ratio_mean": round(sum(steps) / len(steps), 3),
                  "steps_ratio_max": max(steps),
                  "cells_within_steps_aim": sum(v <= STEPS_AIM for v in steps),
                  "cells_with_completed_ratio": len(done),
                  "completed_steps_ratio_max": max(done) if done else None}
    return out


def _number(v):
    return "-" if v is None else f"{v:.3f}"


def _table(name, s):
    n = s["cells"]
    if not n:
        return f"{name}: no cells"
    lines = [f"{name}: {n} cells, training seeds {s['training_seeds']}, "
             f"evaluation seeds {s['evaluation_seeds']}",
             f"| word | success mean (min) | cells >= {s['bar']:.2f} | contacts mean (max) "
             f"| cells <= {CONTACT_AIM} | steps ratio mean (max) | cells <= {STEPS_AIM} "
             "| completed episodes' steps ratio max (cells) |",
             "|---|---|---|---|---|---|---|---|"]
    for w in WORDS:
        r = s[w]
        lines.append(f"| {w} | {r['success_mean']:.3f} ({r['success_min']:.3f}) | "
                     f"{r['cells_at_bar']} / {n} | {r['contacts_mean']:.3f} "
                     f"({r['contacts_max']:.3f}) | {r['cells_within_contact_aim']} / {n} | "
                     f"{r['steps_ratio_mean']:.3f} ({r['steps_ratio_max']:.3f}) | "
                     f"{r['cells_within_steps_aim']} / {n} | "
                     f"{_number(r['completed_steps_ratio_max'])} "
                     f"({r['cells_with_completed_ratio']}) |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", default=RESULTS, help="the directory of the JSON files")
    ap.add_argument("--held-out", action="store_true",
                    help="only the evaluation seeds that informed no choice (CHOSEN_ON)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of tables")
    args = ap.parse_args(argv)
    try:
        cells = {"single_best": _whole_models(args.results, "single_best_union"),
                 "single_best_kept": single_best_kept_cells(args.results),
                 "hierarchical_best": hierarchical_best_cells(args.results),
                 "hierarchical_best_union": hierarchical_best_union_cells(args.results),
                 "hierarchical_best_kept": hierarchical_best_kept_cells(args.results),
                 **{name: _whole_models(args.results, stem) for name, stem in PAPER_STEMS.items()}}
        if args.held_out:
            cells = {name: {k: v for k, v in c.items() if k[1] not in CHOSEN_ON[name]}
                     for name, c in cells.items()}
        out = {name: summary(c, PAPER_BAR if name in PAPER_STEMS else BEST_BAR)
               for name, c in cells.items()}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        print(f"standing: cannot read the results in {args.results} "
              f"({type(exc).__name__}: {exc})", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        names = {"single_best": "single `best` (five staggered layers, their union answering)",
                 "single_best_kept": "single `best` to the twenty-seventh session "
                                     "(candidates=5, the kept layer answering)",
                 "hierarchical_best": "hierarchical `best` (three staggered SOM maps, the "
                                      "practised read-out answering)",
                 "hierarchical_best_union": "hierarchical `best` of the thirtieth session "
                                            "(three staggered SOM maps, their union "
                                            "answering)",
                 "hierarchical_best_kept": "hierarchical `best` to the twenty-ninth session "
                                           "(som_maps=3, the kept map answering)",
                 "hierarchical_paper": "hierarchical `paper`",
                 "single_paper_part4_1m": "single `paper`, Part 4's readings, 1M steps"}
        print("\n\n".join(_table(names[k], v) for k, v in out.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
