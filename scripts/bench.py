#!/usr/bin/env python3
"""Training throughput of the student's kernels: fast (Numba) vs the plain NumPy reference.

In one run, on realistic inputs (the teacher's go/pick/lift demonstrations coded as the
student sees them):

* single layer (16x48 hidden, 180 inputs): steps/s of ``kernels_fast.train_single`` and of
  ``kernels.train_single``, their ratio, projected seconds for 500,000 steps;
* hierarchical: HM area (32x32, 100 inputs) and SOM (24x24, 1,104 inputs) steps/s; the SOM
  is timed at ten points of its 500,000-step sigma schedule (its cost depends on the
  neighbourhood width) and the projection sums them;
* MiniSom (the library a user would reach for) on the same 24x24 map and 1,104-dim input,
  per online step (``winner`` + ``update``), and our SOM's ratio to it;
* two seeds trained in parallel processes vs one: aggregate throughput ratio ``speedup_2``
  (two worker processes started, data and machine code loaded and caches warm before any
  timing; 1- and 2-process trials of 2 x ``--steps`` steps per worker alternate, best of
  ``--repeat`` each, so that other jobs on the machine affect both alike);
* peak RSS.

The reference kernels are timed on fewer steps and extrapolated (their cost per step is
constant: they touch every weight at every step).  Timings are best-of-``--repeat`` wall
clock, for the fast and the reference kernels alike (except the SOM reference and MiniSom,
timed once); the machine is shared, so CPU seconds are shown too (``ratio_cpu``).

Usage::

    scripts/bench.py [--json FILE] [--steps N] [--quick] [--ros] [--profile]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
TOTAL = 500_000


# --------------------------------------------------------------------------- inputs
def demo_stream(n, seed=0):
    """Coded demonstrations: Z (n, 180) float32 and motor_changed (n,) bool."""
    try:
        from mirrorbot_teacher.sequencer import demonstrations
        from mirrorbot_student.models import encode_demos
        Z, changed = encode_demos(demonstrations(n, seed=seed))
        return np.ascontiguousarray(Z, dtype=np.float32), np.asarray(changed, bool)
    except ImportError:
        # synthesise: vision bumps of a random walk, one-hot motor, word codes
        from mirrorbot_student import codes
        rng = np.random.default_rng(seed)
        x = np.clip(1.0 + np.cumsum(rng.normal(0, 0.05, n)), 0.05, 1.95)
        y = np.clip(np.cumsum(rng.normal(0, 0.05, n)), -0.95, 0.95)
        phi = (np.cumsum(rng.normal(0, 15, n)) + 180) % 360 - 180
        act = rng.integers(0, 4, n)
        words = np.array(codes.WORDS)[(np.arange(n) // 25) % 3]
        Z = np.hstack([codes.vision_code(x, y, phi), np.eye(4, dtype=np.float32)[act],
                       np.stack([codes.language_code(w) for w in words])])
        return np.ascontiguousarray(Z, dtype=np.float32), np.r_[False, act[1:] != act[:-1]]


def paper_params():
    """(single-layer params, HM params, SOM params) as the estimators use them."""
    single = dict(sigma_wake=1.0, sigma_sleep=1.0, trunc=0.01, eta=0.001, eps=0.01, boost=5.0)
    hm = dict(beta=2.0, n=64.0, decay=0.015, sigma_sleep=1.0)
    som = dict(alpha=0.01, sigma=(12.0, 0.1, 0.01), coarse=0.8, trunc=0.01)
    try:
        from mirrorbot_student.models import HierarchicalStudent, SingleLayerStudent
        p = SingleLayerStudent.PAPER
        single.update(sigma_wake=p["sigma_wake"], sigma_sleep=p["sigma_sleep"], trunc=p["trunc"],
                      eta=p["eta"], eps=p["eps"], boost=p["motor_boost"])
        q = HierarchicalStudent.PAPER
        hm.update(beta=q["beta"], n=q["n"], decay=q["decay"], sigma_sleep=q["sigma_sleep"])
        som.update(alpha=q["som_alpha"], sigma=tuple(q["som_sigma"]),
                   coarse=q["som_coarse_fraction"], trunc=q["som_trunc"])
    except (ImportError, AttributeError, KeyError):
        pass
    return single, hm, som


def som_sigma(t, total, sigma, coarse):
    """The SOM neighbourhood schedule (12 -> 0.1 exponentially, then 0.1 -> 0.01)."""
    s0, s1, s2 = sigma
    t = np.asarray(t, np.float64)
    nc = coarse * total
    f1 = np.clip(t / nc, 0, 1)
    f2 = np.clip((t - nc) / max(total - nc, 1.0), 0, 1)
    return np.where(t < nc, s0 * (s1 / s0) ** f1, s1 * (s2 / s1) ** f2).astype(np.float32)


# --------------------------------------------------------------------------- models
class Single:
    grid = (16, 48)

    def __init__(self, Z, changed, p, seed=0):
        rng = np.random.default_rng(seed)
        H, D = self.grid[0] * self.grid[1], Z.shape[1]
        w = rng.random((H, D)).astype(np.float32)
        self.w_bu = w / np.linalg.norm(w, axis=1, keepdims=True)
        self.w_td = (rng.random((D, H)) * 0.01).astype(np.float32)
        n = len(Z)
        self.Z, self.p = Z, p
        self.eta = np.where(changed, p["eta"] * p["boost"], p["eta"]).astype(np.float32)
        self.eps = np.full(n, p["eps"], np.float32)
        self.c = rng.integers(0, H, n).astype(np.int64)

    def run(self, kern, s, e):
        p = self.p
        kern.train_single(self.w_bu, self.w_td, self.Z[s:e], self.eta[s:e], self.eps[s:e],
                          self.c[s:e], self.grid, p["sigma_wake"], p["sigma_sleep"], p["trunc"])


class HM:
    grid = (32, 32)

    def __init__(self, Z, changed, p, seed=0):
        rng = np.random.default_rng(seed)
        H, D = 1024, 100
        self.w_bu = (rng.random((H, D)) * 0.01).astype(np.float32)
        self.w_td = (rng.random((D, H)) * 0.01).astype(np.float32)
        self.Z = np.ascontiguousarray(Z[:, :D])
        n = len(Z)
        self.eta = np.where(changed, 0.005, 0.001).astype(np.float32)
        self.eps = np.full(n, 0.01, np.float32)
        self.c = rng.integers(0, H, n).astype(np.int64)
        self.p = p

    def run(self, kern, s, e):
        p = self.p
        kern.train_hm(self.w_bu, self.w_td, self.Z[s:e], self.eta[s:e], self.eps[s:e],
                      self.c[s:e], self.grid, p["beta"], p["n"], p["decay"], p["sigma_sleep"])

    def activation(self, Z):
        from mirrorbot_student.kernels import transfer
        return transfer(Z[:, :100] @ self.w_bu.T, self.p["beta"], self.p["n"])


def best_time(fn, repeat):
    """Best-of-``repeat`` (wall, cpu) seconds of ``fn()``."""
    best = (np.inf, np.inf)
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        best = min(best, (time.perf_counter() - t0, time.process_time() - c0))
    return best


# --------------------------------------------------------------------------- parallel seeds
def _seed_worker(seed, steps, ctrl, results):
    """One single-layer student in its own process, started (data, model, machine code
    loaded) before any timing; each command from ``ctrl`` is ``(start_time, passes)``:
    wait until ``start_time`` (``time.perf_counter`` is CLOCK_MONOTONIC, shared by the
    processes), train ``passes`` x ``steps`` steps, report (t0, t1, steps, cpu seconds)."""
    from mirrorbot_student import kernels_fast
    Z, ch = demo_stream(steps, seed=seed)
    m = Single(Z, ch, paper_params()[0], seed=seed)
    m.run(kernels_fast, 0, 10)                   # load the cached machine code
    m.run(kernels_fast, 0, min(steps, 20_000))   # and warm the caches and page tables
    results.put(("ready", seed))
    while True:
        cmd = ctrl.get()
        if cmd is None:
            return
        start, passes = cmd
        while time.perf_counter() < start:
            time.sleep(min(0.01, max(start - time.perf_counter(), 0.0)))
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(passes):
            m.run(kernels_fast, 0, steps)
        results.put((t0, time.perf_counter(), passes * steps, time.process_time() - c0))


def parallel_speedup(steps, passes=2, repeat=3):
    """Aggregate single-layer steps/s of two students in parallel processes vs one.

    Both worker processes are started, have their data and the compiled kernel loaded
    before any timing; then 1-process and 2-process trials alternate ``repeat`` times
    (so that other jobs on the machine affect both alike), each worker training
    ``passes`` x ``steps`` steps from a common start time.  Returns best-of-``repeat``
    aggregate steps/s for one and for two processes (steps of all workers / (last end -
    first start)) and the CPU seconds per step in each case."""
    ctx = mp.get_context("fork")
    results = ctx.Queue()
    ctrls = [ctx.Queue() for _ in range(2)]
    procs = [ctx.Process(target=_seed_worker, args=(s, steps, ctrls[s], results), daemon=True)
             for s in range(2)]
    for p in procs:
        p.start()
    try:
        for _ in procs:
            msg = results.get(timeout=600)
            assert msg[0] == "ready", msg
        best = {1: (0.0, np.nan), 2: (0.0, np.nan)}
        for _ in range(repeat):
            for n in (1, 2):
                start = time.perf_counter() + 0.2
                for q in ctrls[:n]:
                    q.put((start, passes))
                res = [results.get(timeout=600) for _ in range(n)]
                agg = sum(r[2] for r in res) / (max(r[1] for r in res) - min(r[0] for r in res))
                cpu = sum(r[3] for r in res) / sum(r[2] for r in res)
                if agg > best[n][0]:
                    best[n] = (agg, cpu)
    finally:
        for q in ctrls:
            q.put(None)
        for p in procs:
            p.join(timeout=60)
    return best[1][0], best[1][1], best[2][0], best[2][1]


# --------------------------------------------------------------------------- truncation
def _trunc_worker(args):
    seed, steps, trunc, episodes = args
    from mirrorbot_student.evaluate import evaluate
    from mirrorbot_student.models import SingleLayerStudent
    from mirrorbot_teacher.sequencer import demonstrations
    demos = demonstrations(steps, seed=seed)
    t0 = time.perf_counter()
    m = SingleLayerStudent(config="paper", seed=seed, total_steps=steps, backend="fast",
                           trunc=trunc).fit(demos)
    train_s = time.perf_counter() - t0
    r = evaluate(m, episodes=episodes, seed=1000 + seed, with_ceiling=False)
    p = r["performance"]
    return {"seed": seed, "trunc": trunc, "train_s": train_s,
            "rec_step": r["recognition"]["step_accuracy"],
            "rec_episode": r["recognition"]["episode_accuracy"],
            "success": {w: p[w]["success_rate"] for w in ("go", "pick", "lift")},
            "agreement": p["action_agreement"], "mirror": r["mirror"]["overlap"],
            "w_td": m.w_td_, "w_bu": m.w_bu_}


def trunc_study(seeds, steps, truncs=(0.01, 0.0), episodes=30, out=None):
    """Single-layer students trained with the default envelope truncation and without it
    (trunc=0), same seeds and demonstrations; evaluation figures side by side."""
    res = [_trunc_worker((s, steps, tr, episodes)) for s in seeds for tr in truncs]
    keys = ("rec_step", "rec_episode", "agreement", "mirror")
    print(f"truncation study: single layer, {steps} steps, seeds {list(seeds)}, "
          f"{episodes} eval episodes per word")
    print(f"{'trunc':>6} {'train s':>8} " + " ".join(f"{k:>11}" for k in keys)
          + "  success go/pick/lift")
    table = []
    for tr in truncs:
        rr = [r for r in res if r["trunc"] == tr]
        for r in rr:
            print(f"{tr:>6g} {r['train_s']:>8.1f} " + " ".join(f"{r[k]:>11.3f}" for k in keys)
                  + "  " + "/".join(f"{r['success'][w]:.2f}" for w in ("go", "pick", "lift"))
                  + f"  seed {r['seed']}")
        mean = {k: float(np.mean([r[k] for r in rr])) for k in keys}
        sd = {k: float(np.std([r[k] for r in rr], ddof=1)) if len(rr) > 1 else 0.0 for k in keys}
        succ = {w: float(np.mean([r["success"][w] for r in rr])) for w in ("go", "pick", "lift")}
        print(f"{tr:>6g} {'mean':>8} " + " ".join(f"{mean[k]:>5.3f}+-{sd[k]:.3f}" for k in keys)
              + "  " + "/".join(f"{succ[w]:.2f}" for w in ("go", "pick", "lift")))
        table.append({"trunc": tr, "mean": mean, "sd": sd, "success": succ,
                      "train_s": [r["train_s"] for r in rr]})
    # how far apart the learned weights are (same seed, truncated vs not)
    for s in seeds if len(truncs) > 1 else ():
        a, b = [r for r in res if r["seed"] == s][:2]
        print(f"seed {s}: max |w_td diff| {np.abs(a['w_td'] - b['w_td']).max():.4f}, "
              f"max |w_bu diff| {np.abs(a['w_bu'] - b['w_bu']).max():.4f}")
    if out:
        rows = [{k: v for k, v in r.items() if k not in ("w_td", "w_bu")} for r in res]
        Path(out).write_text(json.dumps({"runs": rows, "summary": table}, indent=2) + "\n")
    return table


# --------------------------------------------------------------------------- main
def build_parser():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    ap.add_argument("--steps", type=int, default=None,
                    help="fast-kernel steps per model (default 50,000; --quick 5,000)")
    ap.add_argument("--ref-steps", type=int, default=None,
                    help="reference-kernel steps, extrapolated (default 1,000; --quick 200)")
    ap.add_argument("--repeat", type=int, default=None, help="best of N (default 3; --quick 1)")
    ap.add_argument("--quick", action="store_true", help="small sizes, for a smoke run")
    ap.add_argument("--ros", action="store_true", help="also run scripts/bench_ros.py")
    ap.add_argument("--no-minisom", action="store_true", help="skip the MiniSom comparison")
    ap.add_argument("--trunc-study", metavar="SEEDS", default=None,
                    help="instead: train single-layer students with trunc=0.01 and trunc=0 for "
                         "SEEDS (e.g. 0-3) and compare their evaluation figures")
    ap.add_argument("--study-truncs", default="0.01,0",
                    help="comma-separated trunc values for --trunc-study (default 0.01,0)")
    ap.add_argument("--study-steps", type=int, default=100_000,
                    help="training steps per student in --trunc-study (default 100,000)")
    return ap


def main(argv=None):
    ap = build_parser()
    args = ap.parse_args(argv)
    if args.trunc_study:
        a, _, b = args.trunc_study.partition("-")
        seeds = range(int(a), int(b or a) + 1)
        truncs = tuple(float(v) for v in args.study_truncs.split(","))
        trunc_study(seeds, args.study_steps, truncs=truncs, out=args.json)
        return 0
    N = args.steps or (5_000 if args.quick else 50_000)
    NR = args.ref_steps or (200 if args.quick else 1_000)
    rep = args.repeat or (1 if args.quick else 3)
    if N < 100 or NR < 10 or rep < 1:
        ap.error(f"need --steps >= 100, --ref-steps >= 10, --repeat >= 1, got {N}, {NR}, {rep}")

    from mirrorbot_student import kernels_fast as fast
    t0 = time.perf_counter()
    fast.warmup()
    jit_s = time.perf_counter() - t0
    ps, ph, pm = paper_params()
    Z, changed = demo_stream(N + NR, seed=0)
    rows = []
    out = {"single": bench_single(Z, changed, ps, (N, NR, rep), rows)}
    hm, out["hierarchical"] = bench_hm(Z, changed, ph, (N, NR, rep), rows)
    som_input, som = bench_som(Z, hm, pm, (N, NR, rep), rows)
    out["hierarchical"].update(som)
    h = out["hierarchical"]
    h["seconds_500k_total"] = TOTAL / h["hm_steps_per_s"] + TOTAL / h["som_steps_per_s"]
    mini_sps = float("nan") if args.no_minisom else bench_minisom(som_input, pm, args.quick,
                                                                  rows)
    out["minisom"] = {"steps_per_s": mini_sps, "ratio": som["som_steps_per_s"] / mini_sps}
    # two seeds in parallel processes vs one (workers started and warm before timing;
    # 1- and 2-process trials alternate, best of rep each)
    NP = max(N, 2_000)
    load_before = os.getloadavg()[0]
    one, cpu1, two, cpu2 = parallel_speedup(NP, passes=2, repeat=rep)
    out["multi_seed"] = {
        "speedup_2": two / one, "one_steps_per_s": one, "two_steps_per_s": two,
        "cpu_us_per_step_one": cpu1 * 1e6, "cpu_us_per_step_two": cpu2 * 1e6,
        "steps_per_trial": 2 * NP, "load_average": load_before
    }
    # peak RSS of this process (all models, their inputs and the reference runs)
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    out["load_average_end"] = os.getloadavg()[0]
    if args.ros:
        _bench_ros(out, args.quick)
    report(out, rows, jit_s, rep)
    if args.json:
        Path(args.json).write_text(json.dumps(_public(out), indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def _row(rows, name, steps_s, cpu_steps_s, note=""):
    rows.append((name, steps_s, cpu_steps_s, TOTAL / steps_s, note))


def bench_single(Z, changed, ps, sizes, rows):
    """The single layer: fast (best of rep, each from the same start) vs the reference."""
    from mirrorbot_student import kernels as ref
    from mirrorbot_student import kernels_fast as fast

    N, NR, rep = sizes
    wall, cpu = best_time(lambda: Single(Z, changed, ps).run(fast, 0, N), rep)
    fast_sps, fast_cpu = N / wall, N / cpu
    # the reference gets the same best-of-rep treatment (a fresh model each time)
    wall, cpu = best_time(lambda: Single(Z, changed, ps).run(ref, 0, NR), rep)
    ref_sps, ref_cpu = NR / wall, NR / cpu
    _row(rows, "single fast", fast_sps, fast_cpu, f"{N} steps, trunc {ps['trunc']:g}")
    if ps["trunc"] != fast.DEFAULT_TRUNC:
        p2 = dict(ps, trunc=fast.DEFAULT_TRUNC)
        wall, cpu = best_time(lambda: Single(Z, changed, p2).run(fast, 0, N), rep)
        _row(rows, "single fast", N / wall, N / cpu,
             f"{N} steps, trunc {p2['trunc']:g} (recommended)")
    _row(rows, "single reference", ref_sps, ref_cpu, f"{NR} steps, extrapolated")
    return {"fast_steps_per_s": fast_sps, "reference_steps_per_s": ref_sps,
            "ratio": fast_sps / ref_sps, "seconds_500k": TOTAL / fast_sps,
            "trunc": ps["trunc"], "fast_cpu_steps_per_s": fast_cpu,
            "reference_cpu_steps_per_s": ref_cpu, "ratio_cpu": fast_cpu / ref_cpu}


def bench_hm(Z, changed, ph, sizes, rows):
    """The HM area, fast vs reference; (a trained-ish HM area for the SOM's inputs, figures)."""
    from mirrorbot_student import kernels as ref
    from mirrorbot_student import kernels_fast as fast

    N, NR, rep = sizes
    hm = HM(Z, changed, ph)
    wall, cpu = best_time(lambda: HM(Z, changed, ph).run(fast, 0, N), rep)
    hm_sps, hm_cpu = N / wall, N / cpu
    hm.run(fast, 0, N)
    wall, cpu = best_time(lambda: HM(Z, changed, ph).run(ref, 0, NR), rep)
    _row(rows, "HM fast", hm_sps, hm_cpu, f"{N} steps")
    _row(rows, "HM reference", NR / wall, NR / cpu, f"{NR} steps, extrapolated")
    return hm, {"hm_steps_per_s": hm_sps, "_hm_ratio": hm_sps / (NR / wall)}


def bench_som(Z, hm, pm, sizes, rows):
    """The SOM on [language | HM activation], timed at ten phases of its 500k schedule.

    The inputs are built per segment so the benchmark's own data do not dominate peak RSS.
    Returns the input builder and the figures.
    """
    from mirrorbot_student import kernels as ref
    from mirrorbot_student import kernels_fast as fast

    N, NR, rep = sizes

    def som_input(s, e):
        return np.ascontiguousarray(np.hstack([Z[s:e, 100:], hm.activation(Z[s:e])]),
                                    dtype=np.float32)
    rng = np.random.default_rng(0)
    seg = max(N // 10, 10)
    best_som = None
    for _ in range(rep):
        w = (rng.random((576, 80 + 1024)) * 0.01).astype(np.float32)
        tot_w, tot_c, wk = 0.0, 0.0, []
        for k in range(10):
            t_start = int((k / 10) * TOTAL)
            sig = som_sigma(np.arange(t_start, t_start + seg), TOTAL, pm["sigma"], pm["coarse"])
            s = (k * seg) % max(len(Z) - seg, 1)
            Iseg = som_input(s, s + seg)
            alpha = np.full(seg, pm["alpha"], np.float32)
            t0, c0 = time.perf_counter(), time.process_time()
            _, nw = fast.train_som(w, Iseg, alpha, sig, (24, 24), pm["trunc"],
                                   return_work=True)
            tot_w += (time.perf_counter() - t0) / seg * (TOTAL / 10)
            tot_c += (time.process_time() - c0) / seg * (TOTAL / 10)
            wk.append(float(nw.mean()))
        if best_som is None or tot_w < best_som[0]:
            best_som = (tot_w, tot_c, wk)
    som_s, som_cpu, work = best_som
    I = som_input(0, max(NR, 200))  # noqa: E741
    w = (rng.random((576, I.shape[1])) * 0.01).astype(np.float32)
    sig = som_sigma(np.arange(NR), TOTAL, pm["sigma"], pm["coarse"])
    wall, cpu = best_time(lambda: ref.train_som(w, I[:NR], np.full(NR, pm["alpha"], np.float32),
                                                sig, (24, 24), pm["trunc"]), 1)
    _row(rows, "SOM fast", TOTAL / som_s, TOTAL / som_cpu,
         f"10 x {seg} steps over the sigma schedule")
    _row(rows, "SOM reference", NR / wall, NR / cpu, f"{NR} steps, extrapolated")
    return I, {"som_steps_per_s": TOTAL / som_s, "_som_ratio": TOTAL / som_s / (NR / wall),
               "_som_work": work}


def bench_minisom(I, pm, quick, rows):  # noqa: E741
    """MiniSom on the same map and inputs, online winner + update; its steps/s (nan: none)."""
    try:
        from minisom import MiniSom
    except ImportError:
        print("bench: MiniSom not installed (pip install -e '.[bench]'); skipped",
              file=sys.stderr)
        return float("nan")
    nm = 50 if quick else 200
    sm = MiniSom(24, 24, I.shape[1], sigma=1.0, learning_rate=pm["alpha"],
                 neighborhood_function="gaussian", random_seed=0)

    def mini():
        for t in range(nm):
            x = I[t]
            sm.update(x, sm.winner(x), t, nm)
    wall, cpu = best_time(mini, 1)
    _row(rows, "MiniSom update", nm / wall, nm / cpu, f"{nm} steps (winner + update)")
    return nm / wall


def _bench_ros(out, quick):
    path = HERE / "bench_ros.py"
    if not path.exists():
        print("bench: scripts/bench_ros.py not found; --ros skipped", file=sys.stderr)
        return
    import importlib.util
    spec = importlib.util.spec_from_file_location("bench_ros", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out["ros"] = mod.run(quick=quick)


def _public(out):
    """``out`` without the keys (``_...``) kept only for the printed report."""
    return {k: _public(v) if isinstance(v, dict) else v
            for k, v in out.items() if not k.startswith("_")}


def report(out, rows, jit_s, rep):
    """Print the figures of ``out`` and the table of ``rows``."""
    h, ms = out["hierarchical"], out["multi_seed"]
    print(f"kernels: JIT load/compile {jit_s:.2f} s (cached after the first run); "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'kernel':<18} {'steps/s':>10} {'cpu steps/s':>12} {'500k s':>9}  note")
    for name, sps, cps, s500, note in rows:
        print(f"{name:<18} {sps:>10.0f} {cps:>12.0f} {s500:>9.1f}  {note}")
    print(f"single: fast/reference = {out['single']['ratio']:.1f}x   "
          f"HM fast/reference = {h['_hm_ratio']:.1f}x   SOM fast/reference = "
          f"{h['_som_ratio']:.1f}x")
    print(f"hierarchical: HM 500k + SOM 500k = {h['seconds_500k_total']:.1f} s"
          f"   SOM rows searched per step over the schedule: "
          f"{' '.join(f'{v:.0f}' for v in h['_som_work'])} (of 576)")
    print(f"MiniSom: {out['minisom']['steps_per_s']:.0f} steps/s, ours "
          f"{out['minisom']['ratio']:.0f}x faster")
    one, two = ms["one_steps_per_s"], ms["two_steps_per_s"]
    cpu1, cpu2 = ms["cpu_us_per_step_one"], ms["cpu_us_per_step_two"]
    print(
        f"two seeds in parallel ({ms['steps_per_trial']} steps each, best of {rep}, load "
        f"average {ms['load_average']:.1f} before): {two:.0f} vs one {one:.0f} steps/s -> "
        f"speedup {ms['speedup_2']:.2f}x; CPU per step {cpu2:.1f} vs {cpu1:.1f} us (2 x "
        f"{cpu1 / cpu2:.2f} = {2 * cpu1 / cpu2:.2f}x on two free cores)"
    )
    peak_child_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    print(f"peak RSS: {out['peak_rss_mb']:.0f} MB (children {peak_child_mb:.0f} MB)")
    if "ros" in out:
        print(f"ros: {out['ros']}")


if __name__ == "__main__":
    sys.exit(main())
