"""A classroom across emulated hosts: one teacher, two students, each on a 'machine' of its own.

Lab of 3 hosts (tests/netns.py), UDPv4 only, both discovery variants:

    host 0   sim (lock-step, robots [teacher, s1, s2]), teacher, language, and the probe
    host 1   student /s1 (recognise mode, the shipped weights)
    host 2   student /s2 (the same)

The probe is a helper process inside host 0 (this file run as a script: ``python
tests/test_netns_classroom.py probe --out FILE ...``), since the test process itself is not in
the lab. It waits on /diagnostics until every reader is matched to its writers, says MATCHED
(then the test starts the language node, so no student misses the first steps), records the
teacher's /teacher/pose, /teacher/cmd_vel, /teacher/behaviour and each student's
/sK/recognition, and writes them as JSON. For each student the test compares the live
step recognition (paired by stamp) with the offline score of the same model on the very same
steps, as tests/test_nodes.py does for one student on loopback.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import netns

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
STUDENTS = ("s1", "s2")
MIN_STEPS = 300          # recognised teacher steps per student
BUDGET = 80.0            # seconds from the first process start to the probe's JSON

# (not when run as the probe inside a lab host: that needs no namespace of its own)
_why = netns.skip_reason() if __name__ != "__main__" else None
pytestmark = [
    pytest.mark.ros, pytest.mark.slow,
    pytest.mark.skipif(_why is not None, reason=f"network namespaces unavailable: {_why}"),
]


# ---------------------------------------------------------------- the probe (inside host 0)
def _matched_wants(students):
    """What every node must report matched on /diagnostics before the teacher is told a word.

    The probe's own subscriptions count: it listens to the teacher's pose, cmd_vel and
    behaviour and to each student's recognition.
    """
    from mirrorbot_ros import contract

    ns = [f"/{s}" for s in students]
    return contract.merged(contract.watching_matched(ns, listeners=1),
                           contract.loop_matched("/teacher", "teacher"),
                           *(contract.loop_matched(s) for s in ns),
                           *({f"{s}/student": {f"subscribers{s}/recognition": 1}} for s in ns))


def probe_main(argv=None) -> int:
    """Record the classroom; write ``{"steps": [[stamp, pose, action, word]...], "recognition":
    {student: [[stamp, word]...]}, "timeout": bool, ...}`` to --out."""
    ap = argparse.ArgumentParser(prog="test_netns_classroom.py probe")
    ap.add_argument("--out", required=True)
    ap.add_argument("--students", default=",".join(STUDENTS))
    ap.add_argument("--min-steps", type=int, default=MIN_STEPS)
    ap.add_argument("--match-timeout", type=float, default=40.0)
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds after MATCHED")
    ap.add_argument("--perform", default="", help="then perform: s1=pick,s2=go (all at once)")
    a = ap.parse_args(argv)
    students = [s for s in a.students.split(",") if s]
    perform = dict(x.split("=") for x in a.perform.split(",") if x)

    from geometry_msgs.msg import PoseStamped, TwistStamped
    from visualization_msgs.msg import Marker

    from mirrorbot_ros import conv as rosconv
    from mirrorbot_ros.processes import Probe, teacher_steps

    probe = Probe(os.environ["ROS_DOMAIN_ID"], name="classroom_probe")
    result = {"timeout": False, "error": ""}
    try:
        t_poses = probe.listen(PoseStamped, "/teacher/pose")
        t_cmds = probe.listen(TwistStamped, "/teacher/cmd_vel")
        t_words = probe.listen(Marker, "/teacher/behaviour")
        recog = {s: probe.listen(Marker, f"/{s}/recognition") for s in students}
        t0 = time.monotonic()
        try:
            probe.wait_matched(_matched_wants(students), timeout=a.match_timeout)
        except AssertionError as exc:
            result["error"] = str(exc)
            print(exc, file=sys.stderr, flush=True)
            return 1
        result["match_s"] = round(time.monotonic() - t0, 2)
        probe.spin_for(0.3)
        print("MATCHED", flush=True)

        def paired():
            steps = teacher_steps(t_poses, t_cmds, t_words)
            return min(sum(rosconv.stamp_to_ns(m.header.stamp) in steps for m in recog[s])
                       for s in students)

        t1 = time.monotonic()
        ok = False
        while time.monotonic() - t1 < a.timeout:
            # cheap test first: enough recognitions at all, then the exact pairing
            if (probe.spin_until(lambda: min(len(recog[s]) for s in students) >= a.min_steps,
                                 0.5)
                    and paired() >= a.min_steps + 10):
                ok = True
                break
        result["timeout"] = not ok
        result["record_s"] = round(time.monotonic() - t1, 2)
        probe.spin_for(0.3)      # the last steps' messages still in flight
        steps = teacher_steps(t_poses, t_cmds, t_words)
        result["steps"] = [[k, list(p), a_, w] for k, (p, a_, w) in steps.items()]
        result["recognition"] = {
            s: [[rosconv.stamp_to_ns(m.header.stamp), m.text] for m in recog[s]]
            for s in students}
        result["heard"] = {"poses": len(t_poses), "cmds": len(t_cmds), "words": len(t_words)}
        if ok and perform:
            result["performed"] = _perform_all(probe, perform)
        return 0 if ok else 1
    finally:
        Path(a.out).write_text(json.dumps(result))
        probe.close()


def _perform_all(probe, perform):
    """Switch each student to perform mode, send its goal, all at once; the results."""
    from rclpy.action import ActionClient

    from mirrorbot_interfaces.action import Perform

    futures = {}
    for s, word in perform.items():
        assert probe.set_param(f"/{s}/student", "mode", "perform").successful, s
        client = ActionClient(probe.node, Perform, f"/{s}/perform")
        assert probe.spin_until(client.server_is_ready, 20), f"no /{s}/perform"
        sent = client.send_goal_async(Perform.Goal(word=word))
        assert probe.spin_until(sent.done, 10) and sent.result().accepted, s
        futures[s] = sent.result().get_result_async()
    assert probe.spin_until(lambda: all(f.done() for f in futures.values()), 30), "no results"
    return {s: {"word": perform[s], "status": f.result().status,
                "success": bool(f.result().result.success), "steps": f.result().result.steps,
                "collisions": f.result().result.collisions} for s, f in futures.items()}


# ---------------------------------------------------------------- the test
def _node(name, *ros_args):
    from mirrorbot_ros.processes import CLI

    return [*CLI, name, "--ros-args", *ros_args] if ros_args else [*CLI, name]


def _start(lab, procs, logs, host, name, argv, tmp_path):
    log = tmp_path / f"{name}.log"
    with open(log, "w") as f:
        procs[name] = lab.popen(host, argv, stdout=f, stderr=subprocess.STDOUT, cwd=ROOT, env={
            "NUMBA_CACHE_DIR": str(ROOT / ".venv" / "numba-cache")})
    logs[name] = log


def _report(procs, logs):
    return "\n".join(
        f"--- {name} (exit {procs[name].poll()}):\n"
        f"{logs[name].read_text(errors='replace')[-1500:]}" for name in procs)


def _stop_all(procs, grace=5.0):
    """SIGINT every process group at once, then SIGTERM/SIGKILL the ones still running."""
    for p in procs.values():
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except (ProcessLookupError, PermissionError):
                pass
    end = time.monotonic() + grace
    while time.monotonic() < end and any(p.poll() is None for p in procs.values()):
        time.sleep(0.05)
    for p in procs.values():
        netns._stop(p)


def _wait_for(pred, timeout, procs, logs, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        dead = [n for n, p in procs.items() if p.poll() is not None and n != "probe"]
        if dead:
            raise AssertionError(f"{dead} died while waiting for {what}\n" + _report(procs, logs))
        if procs["probe"].poll() is not None and not pred():
            break
        time.sleep(0.1)
    raise AssertionError(f"no {what} after {timeout} s\n" + _report(procs, logs))


def _classroom(discovery, tmp_path, weights, starts):
    out = tmp_path / "probe.json"
    procs, logs = {}, {}
    t0 = time.monotonic()
    with netns.Lab(3, discovery, log_dir=tmp_path / "ros_log") as lab:
        try:
            for host, s in zip((1, 2), STUDENTS):
                _start(lab, procs, logs, host, s, _node(
                    "student", "-r", f"__ns:=/{s}", "-p", "mode:=recognise",
                    "-p", f"weights:={weights}", "-p", "publish_activations:=false"), tmp_path)
            _start(lab, procs, logs, 0, "sim", _node(
                "sim", "-p", "lockstep:=true", "-p", "seed:=3",
                "-p", f"robots:=[teacher, {', '.join(STUDENTS)}]",
                *sum((["-p", f"{s}_start:={starts[s][1]}"] for s in STUDENTS), [])), tmp_path)
            _start(lab, procs, logs, 0, "teacher", _node("teacher"), tmp_path)
            left = BUDGET - (time.monotonic() - t0)
            _start(lab, procs, logs, 0, "probe", [
                sys.executable, str(Path(__file__).resolve()), "probe", "--out", out,
                "--students", ",".join(STUDENTS), "--min-steps", MIN_STEPS,
                "--perform", ",".join(f"{s}={starts[s][0]}" for s in STUDENTS),
                "--match-timeout", f"{left * 0.5:.0f}", "--timeout", f"{left * 0.5:.0f}"],
                tmp_path)
            _wait_for(lambda: "MATCHED" in logs["probe"].read_text(), left * 0.5 + 10, procs,
                      logs, "matched endpoints")
            matched_at = time.monotonic() - t0
            _start(lab, procs, logs, 0, "language", _node("language", "-p", "seed:=3"), tmp_path)
            _wait_for(lambda: procs["probe"].poll() is not None, left * 0.5 + 15, procs, logs,
                      "probe result")
            alive = {n: p.poll() is None for n, p in procs.items() if n != "probe"}
            assert out.exists(), "the probe wrote no result\n" + _report(procs, logs)
            res = json.loads(out.read_text())
            assert procs["probe"].returncode == 0 and not res["timeout"], (
                {k: v for k, v in res.items() if k not in ("steps", "recognition")},
                {s: len(r) for s, r in res.get("recognition", {}).items()},
                _report(procs, logs))
            assert all(alive.values()), (alive, _report(procs, logs))
        finally:
            _stop_all(procs)
    return res, matched_at, time.monotonic() - t0


def _check_student(s, model, steps, recognition, offline_step_accuracy):
    """(live accuracy, offline accuracy on the same steps, steps answered) of one student."""
    live = dict(recognition)
    keys = [k for k in steps if k in live]
    assert len(keys) >= MIN_STEPS, (s, len(keys), len(steps), len(live))
    # matched before the first word: the student answered the teacher's very first step
    first = min(steps)
    assert first in live, (s, first, sorted(live)[:5])
    live_acc = sum(live[k] == steps[k][2] for k in keys) / len(keys)
    same_acc, _ = offline_step_accuracy(model, [steps[k] for k in keys])
    return live_acc, same_acc, len(keys)


@pytest.mark.parametrize("discovery", ["simple", "server"])
def test_classroom_across_hosts(discovery, tmp_path, weights):
    """Students on their own hosts recognise the one teacher as their model does offline, then
    perform pick and go at once, each as the offline episode from its start."""
    from test_classroom import start_for
    from test_nodes import offline_step_accuracy

    from mirrorbot_student.models import load_model

    model = load_model(weights)
    found = {s: (w, *start_for(model, w)) for s, w in zip(STUDENTS, ("pick", "go"))}
    starts = {s: (w, str(list(st))) for s, (w, st, _) in found.items()}
    res, matched_at, wall = _classroom(discovery, tmp_path, weights, starts)
    steps = {k: (tuple(p), a, w) for k, p, a, w in res["steps"]}
    scores = {}
    for s in STUDENTS:
        scores[s] = _check_student(s, model, steps, res["recognition"][s],
                                   offline_step_accuracy)
    print(f"\n[{discovery}] matched after {matched_at:.1f} s, recorded in {res['record_s']} s, "
          f"wall {wall:.1f} s; " + ", ".join(
              f"{s}: live {lv:.3f} vs offline {off:.3f} on {n} steps"
              for s, (lv, off, n) in scores.items()))
    for s, (live_acc, same_acc, n) in scores.items():
        assert abs(live_acc - same_acc) <= 0.05, (s, live_acc, same_acc, n)
        assert live_acc > 0.5, (s, live_acc)         # far above chance (1/3)
    for s, (word, _, offline) in found.items():
        r = res["performed"][s]
        assert (r["word"], r["success"], r["steps"], r["collisions"]) == (
            word, offline.success, offline.steps, offline.collisions), (s, r, offline)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "probe":
        sys.exit(probe_main(sys.argv[2:]))
    sys.exit(f"usage: {sys.argv[0]} probe --out FILE [--students s1,s2] [--min-steps N]")
