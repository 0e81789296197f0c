# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot train``: train a student from the teacher loop (or a recorded bag).

    mirrorbot train --model {single,hierarchical,hm-pick} [--config {paper,best}]
                    [--steps N] [--seed S | --seeds 0-7] [--bag DIR] [--set KEY=VALUE ...]
                    [--vocabulary SPEC|FILE.yaml] --out FILE

The training stream and the learner are those of :mod:`mirrorbot_student.training`.
Progress (steps/s, ETA) goes to stderr; the weights are written atomically.
With ``--seeds`` several students are trained in parallel processes and ``--out`` is a
pattern such as ``runs/single_{seed}.npz``; each gets its evaluation JSON beside it.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

from mirrorbot_sim.constraints import check_output, seed_arg

from .cliargs import parse_overrides, parse_seeds
from .models import MODELS
from .online import BLOCK
from .training import train_one


def _worker(kw):
    return train_one(**kw)


def build_parser():
    ap = argparse.ArgumentParser(prog="mirrorbot train", description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True, choices=("single", "hierarchical", "hm-pick"))
    ap.add_argument("--config", default="paper", choices=("paper", "best"))
    ap.add_argument("--steps", type=int, default=None,
                    help="training steps (default: the config's, the paper's ~500,000; single "
                         "'best' 1,000,000)")
    ap.add_argument("--seed", type=seed_arg, default=0, help="training seed (weights and data)")
    ap.add_argument("--seeds", help="several seeds, e.g. 0-7 or 0,1,2 (parallel processes); "
                                    "--out is then a pattern containing {seed}")
    ap.add_argument("--bag", help="train from a recorded rosbag2 directory instead of the loop")
    ap.add_argument("--epochs", type=int, default=1,
                    help="with --bag: passes over the recorded steps (default 1)")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override a hyperparameter (JSON value), e.g. --set sigma_wake=1.5")
    ap.add_argument("--backend", default="auto", choices=("auto", "reference", "fast"))
    ap.add_argument("--block", type=int, default=BLOCK,
                    help=f"steps per learned block (default {BLOCK}; the student node's "
                         "'block' parameter: equal values give equal weights)")
    ap.add_argument("--eval-episodes", type=int, default=None,
                    help="evaluate after training (default: 100 with --seeds, else off)")
    ap.add_argument("--eval-seed", type=seed_arg, default=1,
                    help="evaluation seed (with --eval-episodes)")
    ap.add_argument("--vocabulary", metavar="SPEC|FILE.yaml",
                    help="the words naming the behaviours, e.g. "
                         "'go=go,run;pick=pick,fetch;lift=lift,raise@random:0' or a YAML file "
                         "(docs/synonyms.md); default: go, pick, lift")
    ap.add_argument("--dask", action="store_true",
                    help="with --seeds: run the students as Dask tasks on a LocalCluster (the "
                         "engine of 'mirrorbot experiment'; needs the 'experiments' extra)")
    ap.add_argument("--scheduler", metavar="ADDRESS",
                    help="with --seeds: run them on the Dask cluster at ADDRESS instead")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--out", required=True, help="weights file (.npz)")
    return ap


def main(argv=None, load_bag=None):
    """``mirrorbot train``; ``load_bag`` reads ``--bag`` directories (see training_data)."""
    ap = build_parser()
    args = ap.parse_args(argv)
    overrides, seeds, vocabulary = _checked(ap, args)
    common = dict(model_name=args.model, config=args.config, steps=args.steps, bag=args.bag,
                  overrides=overrides, backend=args.backend, eval_seed=args.eval_seed,
                  epochs=args.epochs, load_bag=load_bag, block=args.block)
    if vocabulary is not None:
        common["vocabulary"] = vocabulary
    try:
        if seeds is None:
            s = train_one(seed=args.seed, out=args.out, progress=not args.no_progress,
                          evaluate_episodes=args.eval_episodes or 0, **common)
            print(json.dumps(s))
            return 0
        episodes = 100 if args.eval_episodes is None else args.eval_episodes
        jobs = [dict(common, seed=s, out=args.out.format(seed=s), progress=False,
                     evaluate_episodes=episodes) for s in seeds]
        for r in _train_many(jobs, args.dask, args.scheduler):
            print(json.dumps(r))
        return 0
    except ValueError as exc:
        print(f"mirrorbot train: {exc}", file=sys.stderr)
        return 2


def _checked(ap, args):
    """The arguments checked (``ap.error`` names a bad one); (overrides, seeds, vocabulary)."""
    if args.steps is None:
        args.steps = MODELS[args.model].TOTAL_STEPS[args.config]
    if args.steps <= 0:
        ap.error(f"--steps must be positive, got {args.steps}")
    if args.block <= 0:
        ap.error(f"--block must be positive, got {args.block}")
    try:
        overrides = parse_overrides(args.set)
        seeds = parse_seeds(args.seeds) if args.seeds else None
        vocabulary = None
        if args.vocabulary:
            from .vocabulary import Vocabulary
            vocabulary = Vocabulary.parse(args.vocabulary)
    except ValueError as exc:
        ap.error(str(exc))
    if args.epochs < 1:
        ap.error(f"--epochs must be >= 1, got {args.epochs}")
    if args.epochs > 1 and args.bag is None:
        ap.error("--epochs goes with --bag (the teacher loop makes as many steps as asked)")
    if seeds is not None and "{seed}" not in args.out:
        ap.error("with --seeds, --out must contain '{seed}', e.g. runs/single_{seed}.npz")
    try:    # before training: a weight file that cannot be written would lose the run
        for s in seeds or [args.seed]:
            check_output(args.out.format(seed=s) if seeds else args.out)
    except ValueError as exc:
        ap.error(str(exc))
    return overrides, seeds, vocabulary


def _train_many(jobs, dask, scheduler):
    """Train ``jobs`` (``train_one``'s keywords) in parallel; their summaries as they finish."""
    workers = min(len(jobs), os.cpu_count() or 1)
    if dask or scheduler:
        from .experiments import map_tasks
        return list(_reported(map_tasks(_worker, jobs, scheduler, workers)))
    if workers == 1:
        return [train_one(**j) for j in jobs]
    import multiprocessing as mp
    with mp.get_context("spawn").Pool(workers) as pool:
        return list(_reported(pool.imap(_worker, jobs)))


def _reported(results):
    """Pass ``results`` on, saying on stderr which weight file each one wrote."""
    for r in results:
        print(f"trained {r['out']} in {r['train_seconds']} s", file=sys.stderr)
        yield r
