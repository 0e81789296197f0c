#!/usr/bin/env python3
"""Lock-step classroom steps per second through DDS: sim <-> teacher <-> N students training.

For each selected number of students (``--students 0,1,2,3``, the default; issue 13) one
classroom is started as separate processes in a ROS domain of its own (loopback discovery
only), the students first (each waits until it logs "student ready"), then the teacher and
the language node and, once ``/diagnostics`` shows the teacher's topics matched to every
student, the lock-step sim (``robots:=[teacher, s1, ..., sN]``); ``scripts/run_classroom.sh``
starts the sim before the teacher, so there a student may miss the first demonstrations.
Student ``i`` is robot ``/s<i>`` (``-r __ns:=/s<i>``, ``mode:=train``, seed ``i``, its own
``.npz``); with 0 students the sim has the teacher only (sim <-> teacher <-> language) and
waits for nobody else.  The sim waits for every robot
from step 0 (``wait_for_<robot>:=always``, not ``auto``), so no step runs before a student's
``cmd_vel`` is discovered and the learned fractions below are of the running loop, not of its
start.  After a warm-up it measures over a window:

* ``steps_per_s``: sim steps per second, read from ``/clock`` (sim time advances
  1/rate_hz per step) at the start and the end of the window.  The bench's own ``/clock``
  reader keeps only the newest sample (best effort, depth 1) and is spun only at those
  moments, so it costs the loop next to nothing;
* where the time goes: CPU milliseconds per step of each node process (from /proc) and
  their sum (``cores x 1000 / sum`` is the ceiling on steps/s); the sim's mean wait for
  all answers of a step and its re-published poses (its progress log, weighted over the
  window's lines);
* what the students learned: each student's step counter from the ``.npz`` it saves at
  shutdown (``load_model(path).n_steps_seen_``) and its fraction of the steps the sim
  simulated in the whole run (the sim is stopped first and its last ``/clock`` read, then
  the others; a student learns what it has buffered before it saves), so the figure is of
  *training* steps, not just simulated ones;
* the 1-minute load average at the end of the window (other work on the machine slows the
  loop: compare only runs at similar load).

A step the teacher answers with a stop (idle between behaviours, e.g. while the language
node has the sim reset it) is no demonstration, so a student that missed nothing still learns
less than every simulated step: students with equal counts fell behind none of the others.
The aims (:data:`AIMS`): >= 1000 steps/s with one student and >= 300 with three, every student
training (``aims_met``: the configuration's steps/s reached the aim).

Per step with N students the classroom moves 2 + 5N messages (takes) and 2N + 4 publishes:
the sim publishes N + 1 poses and ``/clock`` and takes N + 1 ``cmd_vel``; the teacher takes its
pose and publishes ``cmd_vel`` and its behaviour marker; each student takes the teacher's pose,
``cmd_vel`` and marker and its own pose, and publishes its ``cmd_vel``.  The levers, in the
order they pay off:

* the executor: the nodes spin with ``rosutil.LeanExecutor`` (one wait set, subscriptions
  drained directly; about twice the round trips of rclpy's ``SingleThreadedExecutor``).
  ``MIRRORBOT_EXECUTOR=single`` or ``=events`` (``rclpy.experimental.EventsExecutor``, C++)
  in the environment of this script switches every node, to compare (in Jazzy the
  EventsExecutor did not deliver the lock-step traffic nor stop on SIGINT when it was tried);
* fewer messages per step: a publish costs 0.15-0.4 ms under load (DDS serialisation and
  sending, the largest item in every node's profile) and each take a Python callback, more
  than most of the nodes' own work (e.g. the teacher's marker could ride on its ``cmd_vel``;
  the students could share one pose message of all robots);
* less work per callback: the student's vision and block learning, the sim's ``Arena.step``,
  the teacher's ``EpisodeTracker.update`` (see docs/ros.md for a profile).

``run(quick)`` returns the numbers as a dict (scripts/bench.py calls it); run as a script it
prints them, and ``--json FILE`` writes them as JSON (``--json -``: JSON on stdout instead).
The classrooms run in ``--domain-id`` (or ``$MIRRORBOT_BENCH_DOMAIN_ID``), else in a random
ROS domain, one after the other.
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
#: The aims of issue 13: steps/s with one student and with three.
AIMS = {"one_student": 1000, "three_students": 300}
AIM_STUDENTS = {"one_student": 1, "three_students": 3}
SIM_LINE = re.compile(r"\[(\d+\.\d+)\] \[sim\]: step (\d+): \d+ steps/s(?: \(answers after "
                      r"([0-9.]+) ms on average, (\d+) re-published(?:, (\d+) stale)?)?")


def _env(domain_id=None):
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if domain_id is None:
        domain_id = random.Random(os.getpid() * 7 + int(time.time())).randrange(101, 200)
    env["ROS_DOMAIN_ID"] = str(domain_id)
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


def _start(name, params, env, logdir, node=None, ns=None):
    """Start ``mirrorbot <node>`` (default: ``name``) as a process group; its log is NAME.log."""
    cmd = [sys.executable, "-m", "mirrorbot_ros.cli", node or name, "--ros-args"]
    if ns:
        cmd += ["-r", f"__ns:={ns}"]
    for k, v in params.items():
        cmd += ["-p", f"{k}:={v}"]
    log = open(Path(logdir) / f"{name}.log", "w")
    return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(procs, timeout=30.0):
    """SIGINT to each process group, then wait (the students learn what is buffered and save)."""
    for p in procs.values():
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
    for p in procs.values():
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(5)


def _clock_reader(env):
    """An in-process /clock reader in the bench's domain: (context, node, executor, latest).

    Best effort with a history of one: DDS keeps only the newest stamp, and the executor is
    spun only when the bench wants a reading (:func:`_read_clock`), not at the loop's rate.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("bench_clock", context=ctx)
    latest = {"ns": 0}

    def on_clock(msg):
        latest["ns"] = msg.clock.sec * 10 ** 9 + msg.clock.nanosec

    qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.BEST_EFFORT)
    node.create_subscription(Clock, "/clock", on_clock, qos)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    return ctx, node, ex, latest


def _read_clock(ex, latest, timeout=0.5):
    """The newest /clock stamp (ns), waiting up to ``timeout`` s for a sample."""
    ex.spin_once(timeout_sec=timeout)
    return latest["ns"]


def _wait_ready(name, proc, logdir, deadline):
    log = Path(logdir) / f"{name}.log"
    while "student ready" not in log.read_text():
        if time.monotonic() > deadline or proc.poll() is not None:
            raise RuntimeError(f"{name} did not start:\n" + log.read_text()[-2000:])
        time.sleep(0.2)


def _wait_matched(node, ex, students, procs, logdir, timeout):
    """Spin until /diagnostics shows the teacher's word matched to the language node and its
    step topics to every student (``contract.watching_matched(sim=False)``, each end's own
    count), so no student misses a demonstration because discovery was still going on when
    the loop started."""
    from diagnostic_msgs.msg import DiagnosticArray

    diag = {}

    def take(msg):
        for st in msg.status:
            diag[st.name] = {kv.key: kv.value for kv in st.values}

    from mirrorbot_ros import contract

    # the sim starts last (every robot in the loop from step 0): the teacher's topics only,
    # and the language node's word reaching the teacher
    want = contract.merged(contract.watching_matched([f"/{s}" for s in students], sim=False),
                           {"teacher": {"publishers/teacher/word": 1}})

    def met():
        return all(int(diag.get(n, {}).get(k, 0)) >= v
                   for n, keys in want.items() for k, v in keys.items())

    sub = node.create_subscription(DiagnosticArray, "/diagnostics", take, 100)
    try:
        end = time.monotonic() + timeout
        while not met():
            if time.monotonic() > end:
                seen = {n: {k: diag.get(n, {}).get(k) for k in keys} for n, keys in want.items()}
                raise RuntimeError(f"endpoints not matched after {timeout:.0f} s: want {want}, "
                                   f"seen {seen}; logs in {logdir}")
            _check_alive(procs, logdir)
            ex.spin_once(timeout_sec=0.1)
    finally:
        node.destroy_subscription(sub)


def _check_alive(procs, logdir):
    dead = [n for n, p in procs.items() if p.poll() is not None]
    if dead:
        raise RuntimeError(f"{', '.join(dead)} exited during the run; logs in {logdir}")


def _sim_window(logdir, t0, t1):
    """The sim's progress lines stamped in (t0, t1] (wall clock): answer wait, re-published."""
    lines = [(float(ts), int(k), wait, rep, stale)
             for ts, k, wait, rep, stale in SIM_LINE.findall(
                 (Path(logdir) / "sim.log").read_text())]
    out = {}
    steps = wait_sum = 0.0
    republished = stale_n = 0
    prev_k = None
    for ts, k, wait, rep, stale in lines:
        if t0 < ts <= t1 and prev_k is not None and wait:
            n = k - prev_k
            steps += n
            wait_sum += n * float(wait)
            republished += int(rep)
            stale_n += int(stale or 0)
        prev_k = k
    if steps > 0:
        out["sim_answer_wait_ms"] = wait_sum / steps
        out["sim_republished"] = republished
        out["sim_stale_answers"] = stale_n
    return out


def measure(n_students=1, window=10.0, warmup=8.0, model="single", rate_hz=10.0,
            domain_id=None):
    """One classroom with ``n_students`` students (0 = teacher only); returns a dict."""
    import rclpy

    from mirrorbot_student.models import load_model

    env = _env(domain_id)
    logdir = tempfile.mkdtemp(prefix=f"mirrorbot-bench-ros-{n_students}-")
    env["ROS_LOG_DIR"] = str(Path(logdir) / "ros_log")
    names = [f"s{i}" for i in range(1, n_students + 1)]
    procs = {}
    ctx, node, ex, latest = _clock_reader(env)
    res = {"n_students": n_students, "robots": ["teacher"] + names, "logs": logdir,
           "domain_id": int(env["ROS_DOMAIN_ID"])}
    t_start = time.monotonic()
    try:
        for i, s in enumerate(names, 1):
            procs[s] = _start(s, {
                "mode": "train", "seed": i, "out": str(Path(logdir) / f"{s}.npz"),
                "save_every": 0, "publish_activations": "false", "total_steps": 10_000_000,
                "model": model, "rate_hz": rate_hz}, env, logdir, node="student", ns=f"/{s}")
        # the students load (or compile) their kernels before they join the loop
        deadline = time.monotonic() + 60 + 60 * n_students
        for s in names:
            _wait_ready(s, procs[s], logdir, deadline)
        res["students_ready_s"] = time.monotonic() - t_start
        procs["teacher"] = _start("teacher", {"rate_hz": rate_hz}, env, logdir)
        procs["language"] = _start("language", {"rate_hz": rate_hz}, env, logdir)
        _wait_matched(node, ex, names, procs, logdir, timeout=30.0 + 10.0 * n_students)
        res["matched_s"] = time.monotonic() - t_start
        # every robot in the loop from step 0 (not only once its cmd_vel is discovered)
        waits = {f"wait_for_{r}": "always" for r in res["robots"]}
        procs["sim"] = _start("sim", {
            "lockstep": "true", "log_every": max(0.5, window / 8), "rate_hz": rate_hz,
            "markers_hz": 2.0, "robots": "[" + ", ".join(res["robots"]) + "]", **waits},
            env, logdir)
        time.sleep(warmup)
        _check_alive(procs, logdir)
        k0, t0, w0 = _read_clock(ex, latest), time.monotonic(), time.time()
        cpu0 = {n: _cpu_seconds(p.pid) for n, p in procs.items()}
        time.sleep(window)
        k1, t1, w1 = _read_clock(ex, latest), time.monotonic(), time.time()
        cpu1 = {n: _cpu_seconds(p.pid) for n, p in procs.items()}
        res["load_average_1min"] = os.getloadavg()[0]
        _check_alive(procs, logdir)
        steps = (k1 - k0) * rate_hz / 1e9
        if steps <= 0:
            raise RuntimeError("the system made no steps; logs in " + logdir)
        cpu = {n: 1e3 * (cpu1[n] - cpu0[n]) / steps
               for n in ["sim", "teacher", "language"] + names}
        res.update({
            "steps_per_s": steps / (t1 - t0),
            "window_s": t1 - t0,
            "steps": int(round(steps)),
            "cpu_ms_per_step": cpu,
            "cpu_ms_per_step_total": sum(cpu.values()),
        })
        res.update(_sim_window(logdir, w0, w1))
        # stop the sim first: its last /clock is the number of simulated steps
        _stop({"sim": procs.pop("sim")})
        time.sleep(0.2)
        res["simulated_steps"] = int(round(_read_clock(ex, latest, 0.2) * rate_hz / 1e9))
    finally:
        _stop(procs)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    learned, fraction = {}, {}
    for s in names:
        try:
            learned[s] = int(load_model(Path(logdir) / f"{s}.npz").n_steps_seen_)
            fraction[s] = learned[s] / max(1, res["simulated_steps"])
        except (OSError, ValueError) as e:
            print(f"bench_ros: {s}: no saved model ({e}); logs in {logdir}", file=sys.stderr)
            learned[s] = fraction[s] = None
    if names:
        res["learned_steps"] = learned
        res["learned_fraction"] = fraction
    return res


def _aims_met(configs):
    met = {}
    for aim, n in AIM_STUDENTS.items():
        r = configs.get(str(n))
        if r is None or r.get("steps_per_s") is None:
            met[aim] = None
            continue
        met[aim] = bool(r["steps_per_s"] >= AIMS[aim])
    return met


def run(quick: bool = False, students=(0, 1, 2, 3), model: str = "single",
        domain_id=None) -> dict:
    """Lock-step classroom throughput for each number of ``students``; ``quick``: short windows."""
    window, warmup = (8.0, 6.0) if quick else (30.0, 10.0)
    if domain_id is None and os.environ.get("MIRRORBOT_BENCH_DOMAIN_ID"):
        domain_id = int(os.environ["MIRRORBOT_BENCH_DOMAIN_ID"])
    if domain_id is None:
        domain_id = random.Random(os.getpid() * 7 + int(time.time())).randrange(101, 200)
    res = {"benchmark": "lock-step classroom steps/s through DDS (sim <-> teacher <-> language "
                        "<-> N students training every step)",
           "quick": bool(quick), "window_s": window, "warmup_s": warmup, "model": model,
           "cpu_count": os.cpu_count(), "load_average_start": os.getloadavg()[0],
           "configurations": {}}
    for n in students:
        try:
            r = measure(int(n), window, warmup, model=model, domain_id=domain_id)
        except RuntimeError as e:
            print(f"bench_ros: {n} students: {e}", file=sys.stderr)
            r = {"n_students": int(n), "steps_per_s": None, "error": str(e)}
        res["configurations"][str(n)] = r
    confs = res["configurations"]
    res["teacher_only_steps_per_s"] = confs.get("0", {}).get("steps_per_s")
    res["students"] = {k: r.get("steps_per_s") for k, r in confs.items() if k != "0"}
    res["aims"] = dict(AIMS)
    res["aims_met"] = _aims_met(confs)
    # the old single figure (one student training), for scripts/bench.py's summary
    res["steps_per_s"] = res["students"].get("1")
    res["load_average_end"] = os.getloadavg()[0]
    return res


def _fmt(v, spec=".1f"):
    return "-" if v is None else format(v, spec)


def report(res):
    """Print ``run``'s result as a few lines."""
    for key, r in res["configurations"].items():
        label = "teacher only" if key == "0" else f"{key} student" + ("s" if key != "1" else "")
        if r.get("steps_per_s") is None:
            print(f"{label:>12}: failed: {r.get('error', '?')}")
            continue
        cpu = ", ".join(f"{n} {v:.2f}" for n, v in r["cpu_ms_per_step"].items())
        print(f"{label:>12}: {r['steps_per_s']:7.1f} steps/s over {r['window_s']:.0f} s "
              f"(CPU ms/step: {cpu}; total {r['cpu_ms_per_step_total']:.2f}; sim waits "
              f"{_fmt(r.get('sim_answer_wait_ms'), '.2f')} ms per step for answers, "
              f"{_fmt(r.get('sim_republished'), 'd')} re-published; "
              f"load {r['load_average_1min']:.1f})")
        for s, n in r.get("learned_steps", {}).items():
            f = r["learned_fraction"][s]
            print(f"{'':>14}{s} learned {_fmt(n, 'd')} of {r['simulated_steps']} simulated "
                  f"steps ({_fmt(None if f is None else 100 * f, '.0f')}%)")
    for aim, target in res["aims"].items():
        met = res["aims_met"][aim]
        state = "not measured" if met is None else ("met" if met else "not met")
        print(f"aim {aim}: >= {target} steps/s: {state}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short windows (8 s, warm-up 6 s)")
    ap.add_argument("--students", default="0,1,2,3",
                    help="comma-separated numbers of students, 0 = teacher only "
                         "(default 0,1,2,3)")
    ap.add_argument("--model", default="single", choices=("single", "hierarchical"),
                    help="the students' model (default single)")
    ap.add_argument("--domain-id", type=int, default=None,
                    help="ROS_DOMAIN_ID of the classrooms (default: $MIRRORBOT_BENCH_DOMAIN_ID, "
                         "else a random one in 101..199)")
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON ('-': stdout)")
    a = ap.parse_args(argv)
    try:
        counts = [int(v) for v in a.students.split(",") if v.strip()]
    except ValueError:
        ap.error(f"--students: expected numbers like 0,1,3, got {a.students!r}")
    if not counts or min(counts) < 0:
        ap.error(f"--students: expected numbers >= 0, got {a.students!r}")
    res = run(a.quick, students=counts, model=a.model, domain_id=a.domain_id)
    if a.json == "-":
        print(json.dumps(res, indent=2))
    else:
        report(res)
        if a.json:
            Path(a.json).write_text(json.dumps(res, indent=2) + "\n")
            print(f"wrote {a.json}")
    return 1 if any("error" in r for r in res["configurations"].values()) else 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
