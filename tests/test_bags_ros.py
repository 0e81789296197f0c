"""Bags over real DDS (loopback): record, SIGKILL recovery, play, live system -> training."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from mirrorbot_student import bagio

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

PUBLISHER = textwrap.dedent("""
    import sys, time, rclpy
    from std_msgs.msg import String
    from geometry_msgs.msg import PoseStamped
    from mirrorbot_student import rosconv, rosutil
    n_poses, period = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("tiny_publisher")
    word = node.create_publisher(String, "/teacher/word", rosutil.LATCHED_QOS)
    pose = node.create_publisher(PoseStamped, "/teacher/pose", rosutil.STEP_QOS)
    word.publish(String(data="pick"))
    t_end = time.monotonic() + 20
    while pose.get_subscription_count() == 0 and time.monotonic() < t_end:
        rclpy.spin_once(node, timeout_sec=0.05)
    print("matched", flush=True)
    k = 0
    while k < n_poses or n_poses < 0:
        pose.publish(rosconv.pose_to_msg((0.01 * (k % 50), 0.0, 0.0), rosconv.step_to_ns(k)))
        k += 1
        time.sleep(period)
        if k % 50 == 0:
            print("published", k, flush=True)
    pose.wait_for_all_acked(rclpy.duration.Duration(seconds=5))
    print("done", k, flush=True)
    time.sleep(60)
""")

SUBSCRIBER = textwrap.dedent("""
    import json, sys, time, rclpy
    from std_msgs.msg import String
    from geometry_msgs.msg import PoseStamped
    from rosgraph_msgs.msg import Clock
    from mirrorbot_student import rosconv, rosutil
    want, timeout = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("tiny_subscriber")
    got = {"pose": [], "arrival": [], "word": [], "clock": 0, "word_durability": None}
    node.create_subscription(PoseStamped, "/teacher/pose", lambda m: (
        got["pose"].append(rosconv.stamp_to_ns(m.header.stamp)),
        got["arrival"].append(time.monotonic())), rosutil.STEP_QOS)
    node.create_subscription(Clock, "/clock", lambda m: got.__setitem__("clock", got["clock"] + 1),
                             rosutil.CLOCK_QOS)
    print("ready", flush=True)
    t_end = time.monotonic() + timeout
    late = None
    while time.monotonic() < t_end and len(got["pose"]) < want:
        rclpy.spin_once(node, timeout_sec=0.05)
    # A late joiner still gets the latched word (transient-local, as recorded).
    infos = node.get_publishers_info_by_topic("/teacher/word")
    if infos:
        got["word_durability"] = int(infos[0].qos_profile.durability)
    node.create_subscription(String, "/teacher/word", lambda m: got["word"].append(m.data),
                             rosutil.LATCHED_QOS)
    t_end = time.monotonic() + 5
    while time.monotonic() < t_end and not got["word"]:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps(got), flush=True)
""")


def spawn(args, env, log):
    return subprocess.Popen(args, env=env, stdout=open(log, "w"), stderr=subprocess.STDOUT,
                            cwd=ROOT, start_new_session=True)


def stop(proc, sig=signal.SIGINT, timeout=20):
    if proc.poll() is None:
        proc.send_signal(sig)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


def wait_for(path, text, timeout):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if text in Path(path).read_text():
            return True
        time.sleep(0.1)
    return False


MB = [sys.executable, "-m", "mirrorbot_student.cli"]


def test_record_round_trip_over_dds(ros_env, tmp_path):
    script = tmp_path / "pub.py"
    script.write_text(PUBLISHER)
    out = tmp_path / "rec"
    rec = spawn(MB + ["record", "--out", str(out), "--topics", "/teacher/word", "/teacher/pose",
                      "--wait", "10"], ros_env, tmp_path / "rec.log")
    pub = spawn([sys.executable, str(script), "120", "0.005"], ros_env, tmp_path / "pub.log")
    try:
        assert wait_for(tmp_path / "pub.log", "done", 60), (tmp_path / "pub.log").read_text()
        assert stop(rec, signal.SIGTERM) == 0, (tmp_path / "rec.log").read_text()
    finally:
        stop(pub, signal.SIGKILL)
        stop(rec, signal.SIGKILL)
    log = (tmp_path / "rec.log").read_text()
    assert "saved 121 messages" in log, log
    info = bagio.bag_info(out)
    topics = {t.name: t for t in info.topics}
    assert topics["/teacher/pose"].type == bagio.POSE_TYPE and topics["/teacher/pose"].count == 120
    assert topics["/teacher/word"].count == 1
    # The publishers' offered QoS, as the graph reported it.
    assert topics["/teacher/word"].qos[0].durability.name == "TRANSIENT_LOCAL"
    assert topics["/teacher/pose"].qos[0].reliability.name == "RELIABLE"
    msgs = bagio.read_messages(out, {"/teacher/pose"})
    from mirrorbot_student import rosconv
    assert [rosconv.stamp_to_ns(m.header.stamp) for _, _, m in msgs] == \
        [rosconv.step_to_ns(k) for k in range(120)]


def test_sigkill_mid_recording_then_repair(ros_env, tmp_path):
    script = tmp_path / "pub.py"
    script.write_text(PUBLISHER)
    out = tmp_path / "crash"
    rec = spawn(MB + ["record", "--out", str(out), "--topics", "/teacher/pose", "--wait", "10",
                      "--chunk-seconds", "0.3"], ros_env, tmp_path / "rec.log")
    pub = spawn([sys.executable, str(script), "-1", "0.002"], ros_env, tmp_path / "pub.log")
    try:
        assert wait_for(tmp_path / "pub.log", "published 500", 60)
        time.sleep(1.0)
        rec.send_signal(signal.SIGKILL)
        rec.wait(10)
    finally:
        stop(pub, signal.SIGKILL)
        stop(rec, signal.SIGKILL)
    partial = tmp_path / "crash.partial"
    assert partial.is_dir() and not out.exists()
    assert not (partial / "metadata.yaml").exists()
    with pytest.raises(bagio.BagError, match="crash: no such bag directory.*bag-repair"):
        bagio.bag_info(out)
    r = subprocess.run(MB + ["bag-repair", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    n = int(r.stdout.split("saved ")[1].split()[0])
    assert n >= 200, r.stdout
    assert bagio.bag_info(out).message_count == n
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
              for _, _, m in bagio.read_messages(out)]
    assert stamps == sorted(stamps) and len(set(stamps)) == n


def test_play_timing_qos_and_clock(ros_env, tmp_path):
    import make_demo_bag

    bag = tmp_path / "demo"
    make_demo_bag.main(["--steps", "200", "--out", str(bag), "--level", "3"])
    script = tmp_path / "sub.py"
    script.write_text(SUBSCRIBER)
    sub = spawn([sys.executable, str(script), "200", "40"], ros_env, tmp_path / "sub.log")
    try:
        assert wait_for(tmp_path / "sub.log", "ready", 30)
        t0 = time.monotonic()
        r = subprocess.run(MB + ["play", str(bag), "--rate", "10", "--clock", "20",
                                 "--ack-timeout", "8"], env=ros_env, cwd=ROOT,
                           capture_output=True, text=True, timeout=90)
        assert r.returncode == 0, r.stderr
        sub.wait(60)
    finally:
        stop(sub, signal.SIGKILL)
    elapsed = time.monotonic() - t0
    got = json.loads((tmp_path / "sub.log").read_text().strip().splitlines()[-1])
    assert got["pose"] == [k * 100_000_000 for k in range(200)]
    # 200 steps of 0.1 s sim time at rate 10: 1.99 s of wall time between first and last.
    span = got["arrival"][-1] - got["arrival"][0]
    assert 1.6 < span < 3.0, span
    assert elapsed > 1.9
    assert got["word"] == ["go"] or got["word"][-1] in ("go", "pick", "lift")
    assert got["word_durability"] == 1  # TRANSIENT_LOCAL as recorded
    assert got["clock"] >= 20  # ~20 Hz for ~2 s (best effort)


def test_live_system_recording_trains_offline(ros_env, tmp_path):
    from mirrorbot_student.models import SingleLayerStudent

    out = tmp_path / "live"
    nodes = [
        spawn(MB + ["sim", "--ros-args", "-p", "lockstep:=true", "-p", "log_every:=0.0"],
              ros_env, tmp_path / "sim.log"),
        spawn(MB + ["teacher"], ros_env, tmp_path / "teacher.log"),
        spawn(MB + ["language"], ros_env, tmp_path / "language.log"),
    ]
    rec = spawn(MB + ["record", "--out", str(out), "--wait", "5", "--duration", "12"], ros_env,
                tmp_path / "rec.log")
    try:
        rec.wait(60)
    finally:
        for p in [rec] + nodes:
            stop(p)
    assert rec.returncode == 0, (tmp_path / "rec.log").read_text()
    d = bagio.load_demonstrations(out)
    n = len(d["action"])
    assert n >= 30, ((tmp_path / "rec.log").read_text(), (tmp_path / "sim.log").read_text())
    assert set(d["word"]) <= {"go", "pick", "lift"} and d["word"][0] == "go"
    assert np.all(np.diff(d["stamp_ns"]) > 0)
    model = SingleLayerStudent(config="paper", seed=0, total_steps=n, backend="reference")
    model.fit(d)
    assert model.n_steps_seen_ == n
