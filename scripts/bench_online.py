#!/usr/bin/env python3
"""Online learning through the live topics against offline learning on a recording of it.

    python scripts/bench_online.py --model single --config best --steps 100000 \
        --eval-seed 7 --episodes 100 --json runs/online/single_best.json

Starts the recorder, a student in train mode (exit_when_trained), the lock-step sim, the
teacher and the language node as separate processes over DDS (a domain of its own,
loopback only); when the student has learned every step it saves and exits.  The teacher
demonstrates recoveries as the config's offline trainer does (``--recovery`` /
``--recovery-run`` override it; 0 = the plain loop).  Then a
second student is trained offline (`mirrorbot train --bag`) on the recording with the
same seed and block, both are evaluated on a fresh evaluation seed, and the JSON holds
both evaluations, whether the weights are identical, the online throughput and the
largest difference of any figure.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _headline(r):
    out = {"step_recognition": r["recognition"]["step_accuracy"],
           "episode_recognition": r["recognition"]["episode_accuracy"],
           "agreement": r["performance"]["action_agreement"]}
    for block in ("performance_network_only", "performance"):
        if block in r:
            for w in ("go", "pick", "lift"):
                out[f"{block}.{w}"] = r[block][w]["success_rate"]
    return out


def run_live(args, work, env):
    from mirrorbot_ros.processes import CLI, NodeProcesses

    system = NodeProcesses(env, work / "logs", cwd=work)
    bag, online = work / "bag", work / "online.npz"
    rec_log = open(work / "logs" / "record.log", "w")
    rec = subprocess.Popen([*CLI, "record", "--out", str(bag), "--wait", "0"], env=env,
                           stdout=rec_log, stderr=subprocess.STDOUT, start_new_session=True)
    extra = {"som_steps": args.som_steps} if args.model == "hierarchical" else {}
    try:
        system.start("student", mode="train", model=args.model, config=args.config,
                     total_steps=args.steps, seed=args.seed, block=args.block, out=str(online),
                     save_every=0, exit_when_trained=True, publish_activations=False, **extra)
        system.wait_log("student", "student ready", 300)
        while "recording /teacher/behaviour " not in (work / "logs" / "record.log").read_text():
            time.sleep(0.2)
        system.start("sim", lockstep=True, seed=args.seed + 1000, log_every=10.0)
        system.start("teacher", recovery=float(args.recovery),
                     recovery_run=float(args.recovery_run), seed=args.seed)
        system.wait_log("teacher", " ready; words", 120)
        time.sleep(2.0)   # every writer has matched the recorder and the student
        t0 = time.monotonic()
        system.start("language", seed=args.seed + 1000)
        while system.procs["student"].poll() is None:
            if not system.alive("sim", "teacher", "language"):
                raise RuntimeError(system.report())
            time.sleep(1.0)
        seconds = time.monotonic() - t0
        if system.procs["student"].returncode != 0:
            raise RuntimeError(system.report())
    finally:
        if rec.poll() is None:
            os.killpg(rec.pid, signal.SIGINT)
        rec.wait(120)
        system.stop_all()
    return bag, online, seconds


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default="single", choices=("single", "hierarchical"))
    ap.add_argument("--config", default="best", choices=("paper", "best"))
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--som-steps", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--block", type=int, default=1000)
    ap.add_argument("--eval-seed", type=int, default=7)
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--json", required=True)
    ap.add_argument("--keep", help="keep the bag and weights in this folder")
    ap.add_argument("--recovery", type=float,
                    help="the teacher's recovery parameter (default: the config's)")
    ap.add_argument("--recovery-run", type=float,
                    help="the teacher's recovery_run (default: the config's)")
    args = ap.parse_args(argv)
    import numpy as np

    from mirrorbot_ros.processes import CLI
    from mirrorbot_student.evaluate import evaluate
    from mirrorbot_student.models import load_model, make_model
    from mirrorbot_teacher.sequencer import check_perturbation

    own = make_model(args.model, config=args.config).params
    if args.recovery is None:
        args.recovery = own.get("recovery", 0.0)
    if args.recovery_run is None:
        args.recovery_run = own.get("recovery_run", 1.0)
    try:
        check_perturbation(args.recovery, args.recovery_run, ("--recovery", "--recovery-run"))
    except ValueError as exc:
        ap.error(str(exc))

    work = Path(args.keep or tempfile.mkdtemp(prefix="mirrorbot-online-"))
    (work / "logs").mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    env.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))
    bag, online, seconds = run_live(args, work, env)
    offline = work / "offline.npz"
    cmd = [*CLI, "train", "--model", args.model, "--config", args.config, "--bag", str(bag),
           "--steps", str(args.steps), "--seed", str(args.seed), "--block", str(args.block),
           "--no-progress", "--out", str(offline)]
    if args.model == "hierarchical":
        cmd += ["--set", f"som_steps={args.som_steps}"]
    subprocess.run(cmd, env=env, check=True)
    a, b = load_model(online), load_model(offline)
    identical = all(np.array_equal(getattr(a, k), getattr(b, k)) for k in a.ARRAYS)
    same_stream = a.training_.get("stream_sha1") == b.training_.get("stream_sha1")
    ev = {name: evaluate(m, episodes=args.episodes, seed=args.eval_seed)
          for name, m in (("online", a), ("offline", b))}
    heads = {k: _headline(v) for k, v in ev.items()}
    diff = max(abs(heads["online"][k] - heads["offline"][k]) for k in heads["online"])
    out = {"model": args.model, "config": args.config, "steps": args.steps,
           "som_steps": args.som_steps if args.model == "hierarchical" else 0,
           "seed": args.seed, "eval_seed": args.eval_seed, "episodes": args.episodes,
           "teacher_recovery": args.recovery, "teacher_recovery_run": args.recovery_run,
           "teacher_injected_steps": a.training_.get("teacher_injected_steps", 0),
           "identical_weights": identical, "same_stream": same_stream,
           "max_figure_difference": diff,
           "online_steps_per_s": round(a.n_steps_seen_ / seconds, 1),
           "headline": heads, "evaluation": ev}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=1))
    print(json.dumps({k: v for k, v in out.items() if k != "evaluation"}, indent=1))
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
