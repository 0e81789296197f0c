#!/usr/bin/env python3
"""Lock-step steps per second through DDS: sim <-> teacher <-> student training online.

Starts the sim (lock-step), teacher, language and student (``mode:=train``) nodes as
separate processes in a ROS domain of their own (loopback discovery only), lets them
warm up, then measures over a window:

* ``steps_per_s``: sim steps per second, read from ``/clock`` (sim time advances
  1/rate_hz per step);
* ``learned_per_s``: steps the student actually learned (its saved step counter),
  so the number is of *training* steps, not just simulated ones;
* where the time goes: CPU seconds per step of each node process (from /proc), and
  the sim's mean wait for the answers of a step (its progress log).

``run(quick)`` returns the numbers as a dict (scripts/bench.py calls it); run as a
script it prints them (``--json`` for JSON).  A baseline without the student
(sim <-> teacher only) is measured too unless ``--no-baseline``.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLK_TCK = os.sysconf("SC_CLK_TCK")


def _env():
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env["ROS_DOMAIN_ID"] = str(
        random.Random(os.getpid() * 7 + int(time.time())).randrange(101, 200)
    )
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".venv" / "numba-cache"))
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _cpu_seconds(pid):
    """User + system CPU seconds of a process (and its waited-for children)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def _start(name, params, env, logdir):
    cmd = [sys.executable, "-m", "mirrorbot_ros.cli", name, "--ros-args"]
    for k, v in params.items():
        cmd += ["-p", f"{k}:={v}"]
    log = open(Path(logdir) / f"{name}.log", "w")
    return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(procs):
    for p in procs.values():
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    for p in procs.values():
        try:
            p.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(5)


def _clock_reader(env):
    """An in-process /clock listener in the bench's domain; returns (node, executor, stamps)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from mirrorbot_ros.rosutil import CLOCK_QOS

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("bench_clock", context=ctx)
    latest = {"ns": 0}

    def on_clock(msg):
        latest["ns"] = msg.clock.sec * 10 ** 9 + msg.clock.nanosec

    node.create_subscription(Clock, "/clock", on_clock, CLOCK_QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    return ctx, node, ex, latest


def _spin(ex, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)


def measure(with_student=True, window=10.0, warmup=8.0, model="single", rate_hz=10.0):
    """One measurement; returns a dict of numbers."""
    import rclpy

    env = _env()
    logdir = tempfile.mkdtemp(prefix="mirrorbot-bench-ros-")
    out = Path(logdir) / "student.npz"
    procs = {}
    ctx, node, ex, latest = _clock_reader(env)
    try:
        if with_student:
            procs["student"] = _start("student", {
                "mode": "train", "model": model, "total_steps": 10_000_000, "out": str(out),
                "save_every": 0, "publish_activations": "false", "rate_hz": rate_hz}, env, logdir)
            # the student compiles / loads its kernels before it joins the loop
            deadline = time.monotonic() + 120
            while "student ready" not in (Path(logdir) / "student.log").read_text():
                if time.monotonic() > deadline or procs["student"].poll() is not None:
                    raise RuntimeError("student did not start:\n"
                                       + (Path(logdir) / "student.log").read_text()[-2000:])
                time.sleep(0.2)
        procs["sim"] = _start("sim", {"lockstep": "true", "log_every": window / 2,
                                      "rate_hz": rate_hz, "markers_hz": 2.0}, env, logdir)
        procs["teacher"] = _start("teacher", {"rate_hz": rate_hz}, env, logdir)
        procs["language"] = _start("language", {}, env, logdir)
        _spin(ex, warmup)
        k0, t0 = latest["ns"], time.monotonic()
        cpu0 = {n: _cpu_seconds(p.pid) for n, p in procs.items()}
        _spin(ex, window)
        k1, t1 = latest["ns"], time.monotonic()
        cpu1 = {n: _cpu_seconds(p.pid) for n, p in procs.items()}
        steps = (k1 - k0) * rate_hz / 1e9
        if steps <= 0:
            raise RuntimeError("the system made no steps; logs in " + logdir)
        res = {
            "with_student": with_student,
            "steps_per_s": steps / (t1 - t0),
            "window_s": t1 - t0,
            "steps": int(round(steps)),
            "cpu_ms_per_step": {n: 1e3 * (cpu1[n] - cpu0[n]) / steps for n in procs},
            "load_average_1min": os.getloadavg()[0],
            "logs": logdir,
        }
        waits = re.findall(r"answers after ([0-9.]+) ms", (Path(logdir) / "sim.log").read_text())
        if waits:
            res["sim_answer_wait_ms"] = float(waits[-1])
    finally:
        _stop(procs)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    if with_student:
        from mirrorbot_student.models import load_model

        try:
            learned = int(load_model(out).n_steps_seen_)
            res["learned_steps_total"] = learned
            # learned over the whole run (warm-up + window) per second of stepping
            res["learned_fraction"] = learned / max(1, int(round(k1 * rate_hz / 1e9)))
        except (OSError, ValueError):
            res["learned_steps_total"] = None
    return res


def run(quick: bool = False, baseline: bool = True) -> dict:
    """Lock-step throughput through DDS; ``quick`` uses a short window."""
    window, warmup = (8.0, 6.0) if quick else (30.0, 10.0)
    res = {"benchmark": "lock-step steps/s through DDS (sim <-> teacher <-> student training)",
           "training": measure(True, window, warmup)}
    if baseline:
        res["no_student"] = measure(False, window, warmup)
    res["steps_per_s"] = res["training"]["steps_per_s"]
    res["target_steps_per_s"] = 500
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short measurement window")
    ap.add_argument("--no-baseline", action="store_true", help="skip the run without student")
    ap.add_argument("--json", action="store_true", help="print JSON")
    a = ap.parse_args(argv)
    res = run(a.quick, baseline=not a.no_baseline)
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    for key in ("training", "no_student"):
        if key not in res:
            continue
        r = res[key]
        cpu = ", ".join(f"{n} {v:.2f}" for n, v in r["cpu_ms_per_step"].items())
        print(f"{key:>10}: {r['steps_per_s']:7.1f} steps/s over {r['window_s']:.0f} s "
              f"(CPU ms/step: {cpu}; sim waits {r.get('sim_answer_wait_ms', float('nan')):.2f} ms "
              f"per step for answers; load {r['load_average_1min']:.1f})")
        if r.get("learned_steps_total") is not None:
            print(f"{'':>12}student learned {r['learned_steps_total']} steps "
                  f"({100 * r['learned_fraction']:.0f}% of the simulated steps)")
    print(f"target: >= {res['target_steps_per_s']} steps/s")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
