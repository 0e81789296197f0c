# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot experiment synonyms``: the units winner coding needs for synonyms (issue 17).

    mirrorbot experiment synonyms --out DIR [--json] [--steps 500000] [--seeds 0-2]
        [--sizes 192,384,...] [--models single,hierarchical] [--configs auto|paper,best]
        [--episodes 100] [--eval-seed 1] [--workers 2] [--scheduler ADDRESS] [--summary-only]

Section 5.1: with winner coding "the activation of just one unit must account for all input
modalities' activations. So if [...] an action can be described by two different words, then
twice as many units are needed to represent this action. This inefficiency motivates the
hierarchical model."  The grid measures it:

* conditions: ``control`` (one word per behaviour: go, pick, lift) and ``synonyms`` (two words
  per behaviour, go/run, pick/fetch, lift/raise, drawn 50/50 per episode by the vocabulary's
  own generator, so both conditions see the very same poses and actions);
* sizes: the winner-coding layer -- single layer 192 / 384 / 768 / 1536 hidden units;
  hierarchical: the HM area fixed at 32 x 32, SOM areas of 144 / 289 / 576 / 1156 units;
* models x configs (``auto``: single paper + best, hierarchical best: paper's hierarchical
  model does not learn, README) x training seeds; evaluation on a fresh seed.

A **cell** (one condition, model, config, size, seed) is one task run by Dask's distributed
scheduler: a ``LocalCluster`` of ``--workers`` single-threaded worker processes on this
machine, or the cluster at ``--scheduler ADDRESS`` (the workers need this package; the cells'
JSON is written here by the client, the weights by the worker into ``DIR/weights`` -- use a
shared ``--out`` on a real cluster or pass ``--no-weights``).  Each finished cell is
``DIR/cells/<cell>.json`` (written atomically, ``"complete": true``); a rerun skips every cell
whose file is complete and was made with the same settings, so an interrupted grid resumes.

Per cell: behaviour recognition (the nearest word of the condition's vocabulary; right when it
names the true behaviour, so either synonym counts), closed-loop success for every word of the
vocabulary with the network alone (``no_turn_reversal`` and ``cycle_escape`` off) and with the
config's controller, the number of distinct winning units on the test stream (all three
modalities present, as in training), and synonym agreement (the same action for both words of
a pair in the same state).  The summary (``DIR/summary.json``, ``--json`` prints it) holds per
model the ratio R = units needed to reach 90 % of the asymptote with synonyms / without, its
95 % bootstrap interval over seeds, the winning-unit counts per condition and a verdict; the
figure is ``DIR/synonyms.png``.
"""
from __future__ import annotations

import argparse
import functools
import json
import math
import os
import sys
import time

import numpy as np

from mirrorbot_sim.constraints import check_output, seed_arg

#: Units of the winner-coding layer per model (single: hidden layer; hierarchical: SOM area).
SIZES = {"single": (192, 384, 768, 1536), "hierarchical": (144, 289, 576, 1156)}
#: Smaller sizes, run only when asked for (``--sizes 48,96``): a curve already at 90 % of its
#: asymptote at the grid's smallest size says nothing of R (censored) until it is extended
#: below it.
EXTRA_SIZES = {"single": (48, 96), "hierarchical": (36, 81)}
#: The grid shape of each size (single: ``grid_shape``; hierarchical: ``som_grid``).
GRIDS = {192: (8, 24), 384: (16, 24), 768: (16, 48), 1536: (32, 48),
         144: (12, 12), 289: (17, 17), 576: (24, 24), 1156: (34, 34),
         48: (4, 12), 96: (8, 12), 36: (6, 6), 81: (9, 9)}
#: The paper's sizes (section 5.2): 16 x 48 hidden units; a 24 x 24 SOM.
PAPER_SIZE = {"single": 768, "hierarchical": 576}
CONDITIONS = ("control", "synonyms")
#: The synonyms of the experiment.
SYNONYM_SPEC = "go=go,run;pick=pick,fetch;lift=lift,raise"
#: Fraction of the asymptote that defines "units needed".
LEVEL = 0.9
#: Bootstrap resamples of the seeds for R's interval.
N_BOOT = 2000
#: Bumped when a cell's content changes (older cell files are then recomputed).
CELL_VERSION = 1


def vocabulary_of(condition):
    """The vocabulary of a condition (``None`` for the control: today's words)."""
    from .vocabulary import Vocabulary
    if condition == "control":
        return None
    if condition == "synonyms":
        return Vocabulary.from_spec(SYNONYM_SPEC, rule="random", seed=0)
    raise ValueError(f"unknown condition {condition!r}: expected one of {CONDITIONS}")


def allowed_sizes(model):
    """The grid's sizes of ``model`` and the smaller ones run on request."""
    return SIZES.get(model, ()) + EXTRA_SIZES.get(model, ())


def size_overrides(model, units):
    """Model keyword arguments giving ``units`` winner-coding units."""
    if units not in GRIDS or units not in allowed_sizes(model):
        raise ValueError(f"no {model} size of {units} units: expected one of "
                         f"{allowed_sizes(model)}")
    key = "grid_shape" if model == "single" else "som_grid"
    return {key: GRIDS[units]}


# --------------------------------------------------------------------------- the grid
def make_grid(models=("single", "hierarchical"), configs="auto", sizes=None, seeds=(0, 1, 2),
              steps=500_000, episodes=100, eval_seed=1, conditions=CONDITIONS,
              controller=False):
    """The cells (dicts) of the grid, in a stable order."""
    cells = []
    for model in models:
        if model not in SIZES:
            raise ValueError(f"unknown model {model!r}: expected one of {sorted(SIZES)}")
        cfgs = configs
        if cfgs == "auto" or cfgs is None:
            cfgs = ("paper", "best") if model == "single" else ("best",)
        for config in cfgs:
            if config not in ("paper", "best"):
                raise ValueError(f"unknown config {config!r}: expected paper or best")
            us = SIZES[model] if sizes is None else [u for u in sizes
                                                     if u in allowed_sizes(model)]
            for units in us:
                for condition in conditions:
                    vocabulary_of(condition)
                    for seed in seeds:
                        cells.append({"condition": condition, "model": model, "config": config,
                                      "units": int(units), "seed": int(seed), "steps": int(steps),
                                      "episodes": int(episodes), "eval_seed": int(eval_seed),
                                      "controller": bool(controller),
                                      "version": CELL_VERSION})
    if sizes is not None:
        known = {u for m in models for u in allowed_sizes(m)}
        bad = [u for u in sizes if u not in known]
        if bad:
            raise ValueError(f"size {bad[0]} belongs to none of the models {list(models)}: "
                             f"sizes are {({m: allowed_sizes(m) for m in models})}")
    return cells


def cell_id(cell):
    return (f"{cell['condition']}_{cell['model']}_{cell['config']}_u{cell['units']}"
            f"_s{cell['seed']}_n{cell['steps']}_e{cell['episodes']}_t{cell['eval_seed']}")


def cell_path(out, cell):
    return os.path.join(out, "cells", cell_id(cell) + ".json")


def load_cell(out, cell):
    """The finished result of ``cell`` in ``out``, or None (missing, partial, other settings)."""
    try:
        with open(cell_path(out, cell)) as f:
            r = json.load(f)
    except (OSError, ValueError):
        return None
    if not r.get("complete") or r.get("cell") != cell:
        return None
    return r


def _write_json(obj, path):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


# --------------------------------------------------------------------------- one cell
def winning_units(model, Z):
    """Distinct winning units of the winner-coding layer on the stream ``Z``.

    All modalities are present, as in training; the single layer's hidden winners, the
    hierarchical model's SOM winners.
    """
    from .codes import LANGUAGE, MOTOR, VISION
    if model.MODEL == "single":
        z, mask = model._input(Z[:, VISION], Z[:, MOTOR], Z[:, LANGUAGE], n=len(Z))
        k = model._winners(z, mask)
    else:
        r = model.hm_activation(Z[:, VISION], Z[:, MOTOR])
        k = model._som_winner(Z[:, LANGUAGE], r, "both")
    return int(len(np.unique(np.asarray(k))))


def synonym_agreement(model, demos, Z, vocabulary):
    """Synonym agreement: the same action for every word of a behaviour in the same state.

    Per behaviour with two or more words, the fraction of its test states in which all its
    words make the network choose the same action; ``None`` without synonyms.
    """
    from .codes import VISION, language_code
    if vocabulary is None:
        return None
    beh = np.asarray(demos["behaviour"]).astype(str)
    out = {}
    for b, ws in vocabulary.words.items():
        idx = np.nonzero(beh == b)[0]
        if len(ws) < 2 or len(idx) == 0:
            continue
        acts = []
        for w in ws:
            lang = np.broadcast_to(np.asarray(language_code(w), np.float32), (len(idx), 80))
            acts.append(np.argmax(model.perform(Z[idx][:, VISION], np.ascontiguousarray(lang)),
                                  axis=1))
        same = np.all([a == acts[0] for a in acts[1:]], axis=0)
        out[b] = float(same.mean())
    out["mean"] = float(np.mean(list(out.values()))) if out else None
    return out


def _success(perf, words):
    return {w: perf[w]["success_rate"] for w in words}


def evaluate_cell(model, cell, vocabulary):
    """The cell's figures on the fresh evaluation seed (module docstring)."""
    from .evaluate import (_episode_ids, eval_stream, evaluate_performance,
                           evaluate_recognition)
    from .models import WORDS, encode_demos
    episodes, seed = cell["episodes"], cell["eval_seed"]
    demos = eval_stream(episodes, seed, vocabulary)
    if "behaviour" not in demos:
        demos = dict(demos, behaviour=np.asarray(demos["word"]).astype(str))
    Z, _ = encode_demos(demos)
    y = np.array([WORDS.index(str(w)) for w in demos["behaviour"]])
    rec = evaluate_recognition(model, Z, y, _episode_ids(demos), vocabulary)
    words = WORDS if vocabulary is None else vocabulary.all_words
    controller = {k: model.params.get(k, False) for k in ("no_turn_reversal", "cycle_escape")}
    model.set_params(no_turn_reversal=False, cycle_escape=False)
    net = evaluate_performance(model, demos, Z, episodes, seed, vocabulary=vocabulary)
    model.set_params(**controller)
    perf = None
    if cell.get("controller") and any(controller.values()):
        perf = evaluate_performance(model, demos, Z, episodes, seed, vocabulary=vocabulary)
    s_net = _success(net, words)
    return {
        "recognition": {k: rec[k] for k in ("step_accuracy", "episode_accuracy",
                                            "running_step_accuracy", "confusion")},
        "success_network_only": s_net,
        "success_network_only_mean": float(np.mean(list(s_net.values()))),
        "success_with_controller": None if perf is None else _success(perf, words),
        "controller": controller,
        "action_agreement_network_only": net["action_agreement"],
        "winning_units": winning_units(model, Z),
        "synonym_agreement": synonym_agreement(model, demos, Z, vocabulary),
        "n_test_steps": int(len(Z)),
    }


def run_cell(cell, out=None, save_weights=True, backend="auto"):
    """Train and evaluate one cell; returns its result dict (a Dask task: no shared state).

    The weights go to ``out/weights/<cell>.npz`` when ``out`` and ``save_weights``.
    """
    from .models import make_model
    from .training import fit_model, training_data
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                "NUMBA_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    t0 = time.time()
    vocabulary = vocabulary_of(cell["condition"])
    # one SOM map / one single layer, as when the grid was measured: the cells compare sizes,
    # not the learner's choices among draws
    one_map = {"hierarchical": {"som_maps": 1}, "single": {"candidates": 1}}.get(cell["model"], {})
    model = make_model(cell["model"], config=cell["config"], seed=cell["seed"],
                       total_steps=cell["steps"], backend=backend,
                       **size_overrides(cell["model"], cell["units"]), **one_map)
    demos = training_data(cell["model"], cell["steps"], cell["seed"], None,
                          model.params.get("recovery", 0.0), vocabulary=vocabulary,
                          recovery_run=model.params.get("recovery_run", 1.0))
    fit_model(model, demos, cell["steps"], None, progress=False)
    t1 = time.time()
    weights = None
    if out is not None and save_weights:
        weights = os.path.join(out, "weights", cell_id(cell) + ".npz")
        os.makedirs(os.path.dirname(weights), exist_ok=True)
        model.save(weights)
    res = evaluate_cell(model, cell, vocabulary)
    return {"cell": cell, "id": cell_id(cell), "complete": True,
            "vocabulary": None if vocabulary is None else vocabulary.to_dict(),
            "weights": weights, "train_seconds": round(t1 - t0, 1),
            "eval_seconds": round(time.time() - t1, 1), "host": os.uname().nodename, **res}


# --------------------------------------------------------------------------- the engine
def _client(scheduler, workers):
    from dask.distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                           dashboard_address=None, memory_limit=0)
    return Client(cluster), cluster


def map_tasks(fn, jobs, scheduler=None, workers=2):
    """Yield ``fn(job)`` for every job, as its Dask task finishes.

    The engine of the grid, also used by ``mirrorbot train --seeds --dask``: a LocalCluster
    of ``workers`` single-threaded processes unless ``scheduler`` (an address) is given.
    """
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")        # inherited by the local worker processes
    from dask.distributed import as_completed
    client, cluster = _client(scheduler, min(int(workers), max(len(jobs), 1)))
    try:
        futures = [client.submit(fn, j, pure=False) for j in jobs]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_grid(cells, out, scheduler=None, workers=2, save_weights=True, log=None):
    """Run the cells not finished in ``out`` as Dask tasks; returns (ran, skipped) counts."""
    log = sys.stderr if log is None else log
    os.makedirs(os.path.join(out, "cells"), exist_ok=True)
    todo = [c for c in cells if load_cell(out, c) is None]
    skipped = len(cells) - len(todo)
    print(f"experiment: {len(cells)} cells, {skipped} finished already, {len(todo)} to run",
          file=log, flush=True)
    if not todo:
        return 0, skipped
    task = functools.partial(run_cell, out=os.path.abspath(out), save_weights=save_weights)
    for done, r in enumerate(map_tasks(task, todo, scheduler, workers), 1):
        _write_json(r, cell_path(out, r["cell"]))
        print(f"experiment: [{done}/{len(todo)}] {r['id']}: rec "
              f"{r['recognition']['step_accuracy']:.3f}, success "
              f"{r['success_network_only_mean']:.2f}, {r['winning_units']} winners "
              f"({r['train_seconds']} + {r['eval_seconds']} s)", file=log, flush=True)
    return len(todo), skipped


# --------------------------------------------------------------------------- the summary
def score_of(r):
    """Mean of step recognition and network-only success (reported, not R's metric)."""
    return 0.5 * (r["recognition"]["step_accuracy"] + r["success_network_only_mean"])


METRICS = {
    "success": lambda r: r["success_network_only_mean"],
    "recognition": lambda r: r["recognition"]["step_accuracy"],
    "score": score_of,
}
#: The metric R (and the verdict) is computed on: network-only success, the figure in which a
#: word is an *input* the winner must account for.  Recognition (vision + motor in, word out)
#: sits at >= 0.97 from the smallest size on, so 90 % of its asymptote -- and of the blended
#: ``score`` -- is reached below the grid (censored); both are reported in ``R_by_metric``.
R_METRIC = "success"


def units_needed(units, values, level=LEVEL):
    """Units at which the curve first reaches ``level`` x its asymptote.

    The asymptote is the curve's best mean value; linear interpolation in log2(units);
    ``censored`` when the smallest size already reaches it.
    """
    units = np.asarray(units, float)
    v = np.asarray(values, float)
    thr = level * float(np.max(v))
    i = int(np.argmax(v >= thr))
    if i == 0:
        return float(units[0]), True
    x0, x1 = math.log2(units[i - 1]), math.log2(units[i])
    f = (thr - v[i - 1]) / max(v[i] - v[i - 1], 1e-12)
    return float(2 ** (x0 + f * (x1 - x0))), False


def _table(results, model, config, condition, metric):
    """sizes (sorted), and values (n_sizes, n_seeds) with NaN for missing cells."""
    rs = [r for r in results if r["cell"]["model"] == model and r["cell"]["config"] == config
          and r["cell"]["condition"] == condition]
    sizes = sorted({r["cell"]["units"] for r in rs})
    seeds = sorted({r["cell"]["seed"] for r in rs})
    v = np.full((len(sizes), len(seeds)), np.nan)
    for r in rs:
        v[sizes.index(r["cell"]["units"]), seeds.index(r["cell"]["seed"])] = metric(r)
    return sizes, seeds, v


def ratio(results, model, config, metric, rng):
    """R, its 95 % bootstrap interval over seeds, and the two units-needed figures."""
    sc, _, vc = _table(results, model, config, "control", metric)
    ss, _, vs = _table(results, model, config, "synonyms", metric)
    if sc != ss or len(sc) < 2 or np.isnan(vc).any() or np.isnan(vs).any():
        return None
    uc, cc = units_needed(sc, vc.mean(axis=1))
    us, cs = units_needed(ss, vs.mean(axis=1))
    boot = []
    for _ in range(N_BOOT):
        bc = vc[:, rng.integers(vc.shape[1], size=vc.shape[1])].mean(axis=1)
        bs = vs[:, rng.integers(vs.shape[1], size=vs.shape[1])].mean(axis=1)
        boot.append(units_needed(ss, bs)[0] / units_needed(sc, bc)[0])
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return {"R": us / uc, "R_ci": [float(lo), float(hi)],
            "units_needed": {"control": uc, "synonyms": us},
            "censored": {"control": cc, "synonyms": cs},
            "asymptote": {"control": float(vc.mean(axis=1).max()),
                          "synonyms": float(vs.mean(axis=1).max())},
            "n_seeds": {"control": int(vc.shape[1]), "synonyms": int(vs.shape[1])}}


def _curves(results, model, config):
    out = {}
    for cond in CONDITIONS:
        per = {}
        for name, fn in (*METRICS.items(), ("winning_units", lambda r: r["winning_units"]),
                         ("synonym_agreement", lambda r: (r["synonym_agreement"] or {})
                          .get("mean", np.nan))):
            sizes, seeds, v = _table(results, model, config, cond, fn)
            per[name] = {str(u): {"mean": float(np.nanmean(v[i])), "min": float(np.nanmin(v[i])),
                                  "max": float(np.nanmax(v[i]))}
                         for i, u in enumerate(sizes) if not np.isnan(v[i]).all()}
        per["success_by_word"] = {}
        for r in results:
            c = r["cell"]
            if (c["model"], c["config"], c["condition"]) == (model, config, cond):
                d = per["success_by_word"].setdefault(str(c["units"]), {})
                for w, s in r["success_network_only"].items():
                    d.setdefault(w, []).append(s)
        per["success_by_word"] = {u: {w: float(np.mean(s)) for w, s in d.items()}
                                  for u, d in per["success_by_word"].items()}
        out[cond] = per
    return out


def _about(a, b, tol):
    return abs(a - b) <= tol


def verdict(models):
    """The plain statement of issue 17's criteria over the summary's models."""
    s, h = models.get("single"), models.get("hierarchical")
    if not s or not h or s.get("R") is None or h.get("R") is None:
        return ("undetermined: R needs both models with both conditions at two or more sizes "
                "(see 'models')")
    rs, rh = s["R"], h["R"]
    cs, ch = s["R_ci"], h["R_ci"]
    wr = s.get("winning_unit_ratio")
    wr_txt = "n/a" if wr is None else f"x{wr:.2f}"
    nums = (f"R_single = {rs:.2f} [{cs[0]:.2f}, {cs[1]:.2f}], R_hierarchical = {rh:.2f} "
            f"[{ch[0]:.2f}, {ch[1]:.2f}], single-layer winning units {wr_txt} with synonyms "
            f"at the paper's size")
    unresolved = [m for m, d in (("single", s), ("hierarchical", h))
                  if d["censored"] and all(d["censored"].values())]
    if unresolved:
        return (f"undetermined: {' and '.join(unresolved)} reached 90 % of the asymptote at the "
                f"smallest size in both conditions, so the grid does not resolve R ({nums})")
    cens = [m for m, d in (("single", s), ("hierarchical", h)) if any(d["censored"].values())]
    note = ""
    if cens:
        note = (f"; caution: {' and '.join(cens)} reached 90 % of the asymptote already at the "
                "smallest size in one condition (its units-needed there is an upper bound, "
                "so R is a bound, not a measurement)")
    if _about(rs, 1.0, 0.25) or _about(rh, rs, 0.25 * rs):
        why = ("R_single is about 1" if _about(rs, 1.0, 0.25)
               else "R_hierarchical is about R_single")
        return f"refuted ({why}): {nums}{note}"
    if 1.6 <= rs <= 2.5 and (wr or 0) >= 1.6 and ch[1] < cs[0]:
        return f"holds: {nums}{note}"
    return f"inconclusive (neither criterion met cleanly): {nums}{note}"


def summarise(results, rng_seed=0):
    """The summary dict (R, R_ci, winning units, curves, code distances, verdict)."""
    from .vocabulary import Vocabulary
    rng = np.random.default_rng(rng_seed)
    models = {}
    for model in sorted({r["cell"]["model"] for r in results}, key=list(SIZES).index):
        configs = sorted({r["cell"]["config"] for r in results if r["cell"]["model"] == model},
                         key=("best", "paper").index)
        by = {}
        for config in configs:
            d = {"R_by_metric": {}}
            for name, fn in METRICS.items():
                d["R_by_metric"][name] = ratio(results, model, config, fn, rng)
            main = d["R_by_metric"][R_METRIC] or {}
            d.update({"R": main.get("R"), "R_ci": main.get("R_ci"),
                      "units_needed": main.get("units_needed"),
                      "censored": main.get("censored", {}), "asymptote": main.get("asymptote")})
            curves = _curves(results, model, config)
            d["winning_units"] = {c: {u: v["mean"] for u, v in curves[c]["winning_units"].items()}
                                  for c in CONDITIONS}
            p = str(PAPER_SIZE[model])
            wc, ws = d["winning_units"]["control"].get(p), d["winning_units"]["synonyms"].get(p)
            d["winning_unit_ratio"] = ws / wc if wc and ws else None
            d["curves"] = curves
            by[config] = d
        top = dict(by["best"] if "best" in by else by[configs[0]])
        top["config"] = "best" if "best" in by else configs[0]
        top["configs"] = by
        models[model] = top
    cells = [r["cell"] for r in results]
    return {"experiment": "synonyms", "issue": 17,
            "grid": {k: sorted({c[k] for c in cells if k in c}) for k in
                     ("condition", "model", "config", "units", "seed", "steps", "episodes",
                      "eval_seed")},
            "n_cells": len(results),
            "definition": {
                "R": "units needed to reach 90 % of the asymptote (the curve's best seed-mean "
                     "value) with synonyms / without, interpolated in log2(units); on "
                     "network-only closed-loop success, mean over the condition's words "
                     "(R_by_metric: also on step recognition and on their mean)",
                "R_ci": f"2.5-97.5 percentiles over {N_BOOT} bootstrap resamples of the seeds",
                "winning_units": "distinct winners on the test stream, all modalities present",
            },
            "code_distances": Vocabulary.from_spec(SYNONYM_SPEC).code_distances(),
            "models": models, "verdict": verdict(models)}


# --------------------------------------------------------------------------- the figure
def figure(summary, path):
    """Draw accuracy, success and winning units against log2(units).

    One curve per model x condition (seed mean; bars: min-max over seeds).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    panels = (("recognition", "behaviour recognition (step)"),
              ("success", "network-only success (mean over words)"),
              ("winning_units", "distinct winning units"))
    style = {"control": "-", "synonyms": "--"}
    colour = {"single": "tab:blue", "hierarchical": "tab:red"}
    for ax, (metric, title) in zip(axes, panels):
        for model, md in summary["models"].items():
            for cond in CONDITIONS:
                c = md["curves"][cond][metric]
                if not c:
                    continue
                u = np.array(sorted(int(k) for k in c))
                m = np.array([c[str(k)]["mean"] for k in u])
                lo = m - np.array([c[str(k)]["min"] for k in u])
                hi = np.array([c[str(k)]["max"] for k in u]) - m
                ax.errorbar(np.log2(u), m, yerr=[lo, hi], ls=style[cond], marker="o",
                            color=colour.get(model), capsize=3,
                            label=f"{model} ({md['config']}) {cond}")
        ax.set_xlabel("log2(units of the winner layer: hidden / SOM)")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    rs = [f"R_{m} = {d['R']:.2f} [{d['R_ci'][0]:.2f}, {d['R_ci'][1]:.2f}]"
          for m, d in summary["models"].items() if d.get("R") is not None]
    fig.suptitle("Synonyms (go/run, pick/fetch, lift/raise) vs one word per behaviour; "
                 + "; ".join(rs), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- command
def _ints(text, what):
    from .cliargs import parse_seeds
    try:
        return [int(v) for v in parse_seeds(text)]
    except ValueError as exc:
        raise ValueError(f"--{what}: {exc}") from None


def main(argv=None):
    ap = argparse.ArgumentParser(prog="mirrorbot experiment",
                                 description=__doc__.split("\n\n")[0].split("\n")[0])
    ap.add_argument("name", choices=("synonyms",), help="the experiment")
    ap.add_argument("--out", required=True, help="directory: cells/, weights/, summary, figure")
    ap.add_argument("--json", action="store_true", help="print the summary JSON")
    ap.add_argument("--steps", type=int, default=500_000, help="training steps (default 500000)")
    ap.add_argument("--seeds", default="0-2", help="training seeds, e.g. 0-2 or 0,1 (default 0-2)")
    ap.add_argument("--sizes", help="winner-layer sizes to run, e.g. 192,1536,144 (default all: "
                                    f"single {SIZES['single']}, hierarchical "
                                    f"{SIZES['hierarchical']})")
    ap.add_argument("--models", default="single,hierarchical")
    ap.add_argument("--configs", default="auto",
                    help="paper,best or auto (single paper+best, hierarchical best)")
    ap.add_argument("--episodes", type=int, default=100, help="test episodes per word")
    ap.add_argument("--eval-seed", type=seed_arg, default=1, help="the fresh evaluation seed")
    ap.add_argument("--workers", type=int, default=2, help="local Dask workers (1 thread each)")
    ap.add_argument("--scheduler", help="address of a running Dask scheduler (a real cluster) "
                                        "instead of a LocalCluster")
    ap.add_argument("--no-weights", action="store_true", help="do not keep the cells' weights")
    ap.add_argument("--with-controller", action="store_true",
                    help="also measure success with the config's controller options "
                         "(no_turn_reversal, cycle_escape; doubles the closed-loop tests)")
    ap.add_argument("--summary-only", action="store_true",
                    help="summarise the finished cells in --out without running any")
    args = ap.parse_args(argv)
    try:
        if args.steps <= 0 or args.episodes <= 0 or args.workers <= 0:
            raise ValueError("--steps, --episodes and --workers must be positive")
        sizes = _ints(args.sizes, "sizes") if args.sizes else None
        configs = "auto" if args.configs == "auto" else tuple(args.configs.split(","))
        cells = make_grid(tuple(m.strip() for m in args.models.split(",")), configs, sizes,
                          _ints(args.seeds, "seeds"), args.steps, args.episodes, args.eval_seed,
                          controller=args.with_controller)
        check_output(args.out, directory=True)  # before the grid: its cells are saved there
    except ValueError as exc:
        ap.error(str(exc))
    if not args.summary_only:
        run_grid(cells, args.out, args.scheduler, args.workers, not args.no_weights)
    results = [r for r in (load_cell(args.out, c) for c in cells) if r is not None]
    if not results:
        print("mirrorbot experiment: no finished cells to summarise", file=sys.stderr)
        return 1
    summary = summarise(results)
    summary["missing_cells"] = len(cells) - len(results)
    _write_json(summary, os.path.join(args.out, "summary.json"))
    figure(summary, os.path.join(args.out, "synonyms.png"))
    if args.json:
        print(json.dumps(summary, indent=1))
    print(f"experiment synonyms: {summary['verdict']}", file=sys.stderr)
    print(f"  summary {os.path.join(args.out, 'summary.json')}, figure "
          f"{os.path.join(args.out, 'synonyms.png')}", file=sys.stderr)
    return 0
