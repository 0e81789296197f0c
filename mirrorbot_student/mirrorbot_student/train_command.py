"""``mirrorbot train``: train a student from the teacher loop (or a recorded bag).

    mirrorbot train --model {single,hierarchical,hm-pick} [--config {paper,best}]
                    [--steps N] [--seed S | --seeds 0-7] [--bag DIR] [--set KEY=VALUE ...]
                    --out FILE

The training stream is the teacher's loop (``sequencer.demonstrations``) with a data
seed derived from ``--seed`` (``DATA_SEED_OFFSET + seed``), so every training seed sees
its own demonstrations and no evaluation seed (small integers) ever repeats them.
Progress (steps/s, ETA) goes to stderr; the weights are written atomically.
With ``--seeds`` several students are trained in parallel processes and ``--out`` is a
pattern such as ``runs/single_{seed}.npz``; each gets its evaluation JSON beside it.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

#: Training data seed = DATA_SEED_OFFSET + training seed (evaluation uses small seeds).
DATA_SEED_OFFSET = 100_000


def parse_seeds(text):
    """'0-7' -> [0..7]; '0,2,5' -> [0, 2, 5]."""
    out = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part[1:]:
            a, b = part.split("-", 1) if not part.startswith("-") else (part, None)
            lo, hi = int(a), int(b)
            if hi < lo:
                raise ValueError(f"seed range {part!r} is empty")
            out.extend(range(lo, hi + 1))
        else:
            out.append(int(part))
    if not out:
        raise ValueError(f"no seeds in {text!r}")
    return out


def parse_overrides(items):
    """``KEY=VALUE`` strings -> dict; VALUE parsed as JSON when possible (lists -> tuples)."""
    out = {}
    for item in items or ():
        if "=" not in item:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        try:
            val = json.loads(v)
        except json.JSONDecodeError:
            val = v
        out[k.strip()] = tuple(val) if isinstance(val, list) else val
    return out


def training_data(model_name, steps, seed, bag=None, recovery=0.0, epochs=1, load_bag=None):
    """Demonstration dict for one student.

    For 'hm-pick' only the 'pick' steps are wanted, so the loop is run until ``steps``
    of them exist. A bag is passed over ``epochs`` times (the recorded steps repeated in
    order), so a short recording can still give the paper's ~500k training steps.
    ``load_bag(dir) -> demos`` reads a bag: bag I/O is on the ROS side of the boundary
    (``mirrorbot_ros.bagio.load_demonstrations``), which passes it in.
    """
    if bag is not None:
        if load_bag is None:
            raise ValueError("--bag needs the bag reader of mirrorbot_ros: run it as "
                             "'mirrorbot train --bag DIR ...'")
        demos = load_bag(bag)
        if epochs > 1:
            demos = {k: np.concatenate([np.asarray(v)] * int(epochs)) for k, v in demos.items()}
        return demos
    from mirrorbot_teacher.sequencer import demonstrations
    kwargs = {}
    if recovery:
        # recovery demonstrations: the loop injects random actions with this probability per
        # step and the teacher demonstrates the way back (the injected steps are not shown)
        kwargs["perturb"] = float(recovery)
    if model_name == "hm-pick":
        kwargs["words"] = ("pick",)        # the HM area alone self-imitates 'pick' only
    data_seed = DATA_SEED_OFFSET + int(seed)
    try:
        return demonstrations(int(steps), seed=data_seed, **kwargs)
    except TypeError as exc:
        raise ValueError(f"the teacher's sequencer does not accept {sorted(kwargs)}: {exc}") from None


def train_one(model_name, config, steps, seed, out, bag=None, overrides=None, backend="auto",
              progress=True, evaluate_episodes=0, eval_seed=None, epochs=1, load_bag=None):
    """Train one student and save it; returns a summary dict."""
    from .models import encode_demos, make_model
    overrides = dict(overrides or {})
    model = make_model(model_name, config=config, seed=seed, total_steps=int(steps),
                       backend=backend, **overrides)
    t0 = time.time()
    if bag is not None and model.params.get("recovery", 0.0):
        # a bag holds the demonstrations it recorded: no perturbed states can be added, and
        # the weight file must not claim they were
        print(f"mirrorbot train: --bag: recovery={model.params['recovery']} of the {config} config "
              f"does not apply (the bag's demonstrations are used as recorded); saved as recovery=0",
              file=sys.stderr)
        model.params["recovery"] = 0.0
    demos = training_data(model_name, steps, seed, bag, model.params.get("recovery", 0.0), epochs,
                          load_bag)
    if model_name == "hm-pick":
        w = np.asarray(demos["word"]).astype(str)
        n_total = min(int(steps), int((w == "pick").sum()))
    else:
        n_total = min(int(steps), len(demos["pose"]))
    if bag is not None and n_total < int(steps):
        # a bag holds what it holds: the schedule follows the data
        model.total_steps = n_total
    work = n_total + (min(n_total, model._som_total()) if model_name == "hierarchical" else 0)
    bar = None
    if progress:
        try:
            from tqdm import tqdm
            bar = tqdm(total=work, unit="step", unit_scale=True, file=sys.stderr,
                       desc=f"{model_name}/{config} seed {seed}", dynamic_ncols=True)
        except ImportError:
            bar = None
    t1 = time.time()
    if model_name == "hm-pick":
        model.fit(demos, n_steps=n_total, progress=bar.update if bar else None)
    else:
        Z, changed = encode_demos(demos, n_total)
        model.fit((Z, changed), progress=bar.update if bar else None)
    if bar:
        bar.close()
    t2 = time.time()
    model.save(out)
    summary = {"out": os.fspath(out), "model": model_name, "config": config, "seed": seed,
               "steps": n_total, "data_seconds": round(t1 - t0, 1), "train_seconds": round(t2 - t1, 1),
               "steps_per_s": round(work / max(t2 - t1, 1e-9))}
    if evaluate_episodes:
        from .evaluate import evaluate
        r = evaluate(model, episodes=evaluate_episodes, seed=eval_seed if eval_seed is not None else 1)
        jpath = os.path.splitext(os.fspath(out))[0] + ".json"
        with open(jpath + ".tmp", "w") as f:
            json.dump(r, f, indent=1)
        os.replace(jpath + ".tmp", jpath)
        summary["evaluation"] = jpath
    return summary


def _worker(kw):
    return train_one(**kw)


def main(argv=None, load_bag=None):
    """``mirrorbot train``; ``load_bag`` reads ``--bag`` directories (see training_data)."""
    ap = argparse.ArgumentParser(prog="mirrorbot train", description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", required=True, choices=("single", "hierarchical", "hm-pick"))
    ap.add_argument("--config", default="paper", choices=("paper", "best"))
    ap.add_argument("--steps", type=int, default=500_000, help="training steps (paper: ~500,000)")
    ap.add_argument("--seed", type=int, default=0, help="training seed (weights and data)")
    ap.add_argument("--seeds", help="several seeds, e.g. 0-7 or 0,1,2 (parallel processes); "
                                    "--out is then a pattern containing {seed}")
    ap.add_argument("--bag", help="train from a recorded rosbag2 directory instead of the loop")
    ap.add_argument("--epochs", type=int, default=1,
                    help="with --bag: passes over the recorded steps (default 1)")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="override a hyperparameter (JSON value), e.g. --set sigma_wake=1.5")
    ap.add_argument("--backend", default="auto", choices=("auto", "reference", "fast"))
    ap.add_argument("--eval-episodes", type=int, default=None,
                    help="evaluate after training (default: 100 with --seeds, else off)")
    ap.add_argument("--eval-seed", type=int, default=1, help="evaluation seed (with --eval-episodes)")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--out", required=True, help="weights file (.npz)")
    args = ap.parse_args(argv)
    if args.steps <= 0:
        ap.error(f"--steps must be positive, got {args.steps}")
    try:
        overrides = parse_overrides(args.set)
        seeds = parse_seeds(args.seeds) if args.seeds else None
    except ValueError as exc:
        ap.error(str(exc))
    if args.epochs < 1:
        ap.error(f"--epochs must be >= 1, got {args.epochs}")
    if args.epochs > 1 and args.bag is None:
        ap.error("--epochs goes with --bag (the teacher loop makes as many steps as asked)")
    common = dict(model_name=args.model, config=args.config, steps=args.steps, bag=args.bag,
                  overrides=overrides, backend=args.backend, eval_seed=args.eval_seed,
                  epochs=args.epochs, load_bag=load_bag)
    try:
        if seeds is None:
            s = train_one(seed=args.seed, out=args.out, progress=not args.no_progress,
                          evaluate_episodes=args.eval_episodes or 0, **common)
            print(json.dumps(s))
            return 0
        if "{seed}" not in args.out:
            ap.error("with --seeds, --out must contain '{seed}', e.g. runs/single_{seed}.npz")
        episodes = 100 if args.eval_episodes is None else args.eval_episodes
        jobs = [dict(common, seed=s, out=args.out.format(seed=s), progress=False,
                     evaluate_episodes=episodes) for s in seeds]
        workers = min(len(jobs), os.cpu_count() or 1)
        if workers == 1:
            results = [train_one(**j) for j in jobs]
        else:
            import multiprocessing as mp
            with mp.get_context("spawn").Pool(workers) as pool:
                results = []
                for r in pool.imap(_worker, jobs):
                    print(f"trained {r['out']} in {r['train_seconds']} s", file=sys.stderr)
                    results.append(r)
        for r in results:
            print(json.dumps(r))
        return 0
    except ValueError as exc:
        print(f"mirrorbot train: {exc}", file=sys.stderr)
        return 2
