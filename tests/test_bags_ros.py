"""Bags over real DDS (loopback): record, SIGKILL recovery, play, live system -> training."""
import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from mirrorbot_ros import bagio

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

PUBLISHER = textwrap.dedent("""
    import sys, time, rclpy
    from std_msgs.msg import String
    from geometry_msgs.msg import PoseStamped
    from mirrorbot_ros import conv as rosconv, rosutil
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
    from mirrorbot_ros import conv as rosconv, rosutil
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


MB = [sys.executable, "-m", "mirrorbot_ros.cli"]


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
    from mirrorbot_ros import conv as rosconv
    assert [rosconv.stamp_to_ns(m.header.stamp) for _, _, m in msgs] == \
        [rosconv.step_to_ns(k) for k in range(120)]


GRAPH_PUBLISHER = textwrap.dedent("""
    import time, rclpy
    from std_msgs.msg import String
    rclpy.init()
    node = rclpy.create_node("graph_publisher")
    pubs = [node.create_publisher(String, t, 10) for t in ("/s5/chatter", "/s5/_hidden",
                                                           "/s6/other")]
    print("up", flush=True)
    while True:
        for p in pubs:
            p.publish(String(data="hi"))
        rclpy.spin_once(node, timeout_sec=0.02)
""")


def test_record_all_finds_the_graphs_topics_as_they_appear(ros_env, tmp_path):
    """``--all --exclude`` (ros2 bag record -a -x): a topic that appears later is recorded;
    the excluded and the hidden ones are not.  ``--qos-profile-overrides-path``: the
    recorder's subscription has the file's reliability, the bag the publisher's offer."""
    from rclpy.qos import ReliabilityPolicy

    from mirrorbot_ros.processes import Probe

    script = tmp_path / "graph_pub.py"
    script.write_text(GRAPH_PUBLISHER)
    out = tmp_path / "all"
    # and a QoS override (rosbag2's file): the reliable chatter recorded best-effort
    overrides = tmp_path / "qos.yaml"
    overrides.write_text("/s5/chatter: {reliability: best_effort}\n")
    rec = spawn(MB + ["record", "--out", str(out), "--all", "--exclude", "/s6/.*",
                      "--qos-profile-overrides-path", str(overrides)], ros_env,
                tmp_path / "rec.log")
    pub, probe = None, Probe(ros_env["ROS_DOMAIN_ID"], name="record_all_probe")
    try:
        assert wait_for(tmp_path / "rec.log", "writing", 30), (tmp_path / "rec.log").read_text()
        pub = spawn([sys.executable, str(script)], ros_env, tmp_path / "pub.log")
        assert wait_for(tmp_path / "rec.log", "recording /s5/chatter", 30), \
            (tmp_path / "rec.log").read_text()

        def recorders():
            return [i.qos_profile.reliability
                    for i in probe.node.get_subscriptions_info_by_topic("/s5/chatter")
                    if i.node_name == "mirrorbot_recorder"]
        assert probe.spin_until(recorders, 30)
        assert recorders() == [ReliabilityPolicy.BEST_EFFORT]
        time.sleep(1.0)
        assert stop(rec, signal.SIGTERM) == 0, (tmp_path / "rec.log").read_text()
    finally:
        probe.close()
        if pub is not None:
            stop(pub, signal.SIGKILL)
        stop(rec, signal.SIGKILL)
    topics = {t.name: t for t in bagio.bag_info(out).topics}
    assert topics["/s5/chatter"].type == "std_msgs/msg/String"
    assert topics["/s5/chatter"].count > 10
    assert [q.reliability.name for q in topics["/s5/chatter"].qos] == ["RELIABLE"]
    assert "/s6/other" not in topics and "/s5/_hidden" not in topics
    assert "/parameter_events" in topics       # every node's: in the graph from the start


SIM_CLOCK_PUBLISHER = textwrap.dedent("""
    import rclpy
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    from mirrorbot_ros.rosutil import CLOCK_QOS
    rclpy.init()
    node = rclpy.create_node("sim_clock_publisher")
    chatter = node.create_publisher(String, "/s5/chatter", 10)
    clock = node.create_publisher(Clock, "/clock", CLOCK_QOS)
    k = 0
    while True:                       # sim time 1000 s + 0.1 s per tick, 50 ticks a second
        if clock.get_subscription_count() and chatter.get_subscription_count():
            t = 1_000_000_000_000 + k * 100_000_000
            clock.publish(Clock(clock=Time(sec=t // 10**9, nanosec=t % 10**9)))
            chatter.publish(String(data=str(k)))
            k += 1
        rclpy.spin_once(node, timeout_sec=0.02)
""")


def test_record_use_sim_time_logs_the_sim_clock(ros_env, tmp_path):
    """``--use-sim-time`` (ros2 bag record's): the log times are the sim's ``/clock``, not
    the wall clock; the recorded ``/clock`` messages carry those very times.  And
    ``--max-bag-duration``: the bag split into files of 2 s of that (sim) time each."""
    script = tmp_path / "sim_clock.py"
    script.write_text(SIM_CLOCK_PUBLISHER)
    out = tmp_path / "sim_time"
    rec = spawn(MB + ["record", "--out", str(out), "--use-sim-time", "--topics", "/s5/chatter",
                      "/clock", "--wait", "30", "--max-bag-duration", "2"], ros_env,
                tmp_path / "rec.log")
    pub = spawn([sys.executable, str(script)], ros_env, tmp_path / "pub.log")
    wall0 = time.time_ns()
    try:
        assert wait_for(tmp_path / "rec.log", "recording /clock", 30), \
            (tmp_path / "rec.log").read_text()
        assert wait_for(tmp_path / "rec.log", "recording /s5/chatter", 30), \
            (tmp_path / "rec.log").read_text()
        # until the third file is open (however fast the publisher's sim time runs), then on
        third = tmp_path / "sim_time.partial" / "sim_time_2.mcap"
        end = time.monotonic() + 60
        while not third.exists() and time.monotonic() < end:
            time.sleep(0.1)
        time.sleep(0.5)
        assert stop(rec, signal.SIGTERM) == 0, (tmp_path / "rec.log").read_text()
    finally:
        stop(pub, signal.SIGKILL)
        stop(rec, signal.SIGKILL)
    clocks = []
    for topic, msgtype, t_ns, raw in bagio.iter_raw(out, {"/clock", "/s5/chatter"}):
        assert 1_000_000_000_000 <= t_ns < 2_000_000_000_000 < wall0, (topic, t_ns)
        if topic == "/clock":
            c = bagio.deserialize(raw, msgtype).clock
            clocks.append((c.sec * 10**9 + c.nanosec, t_ns))
    counts = {t.name: t.count for t in bagio.bag_info(out).topics}
    assert counts["/s5/chatter"] > 10 and len(clocks) > 10, counts
    # a /clock message is logged near the time it sets (the recorder's clock may be a few
    # ticks behind or ahead of its recording queue: 2 s of sim time is 20 ticks)
    assert all(abs(t - c) <= 2_000_000_000 for c, t in clocks), clocks[:5]
    assert clocks[-1][1] - clocks[0][1] >= 0.5 * (clocks[-1][0] - clocks[0][0]) > 0
    files = bagio.bag_info(out).files          # 2 s of sim time is 0.4 s of wall time here
    assert len(files) >= 3 and files[0].name == "sim_time_0.mcap", files
    assert "in %d files" % len(files) in (tmp_path / "rec.log").read_text()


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
        # --delay 5: discovery takes seconds on a loaded machine (1 s, the default, lost the
        # first 190 poses once); the subscriber joins /teacher/word late on purpose, so
        # --wait-subscribers (every played topic) does not apply
        r = subprocess.run(MB + ["play", str(bag), "--rate", "10", "--clock", "20",
                                 "--ack-timeout", "8", "--delay", "5"], env=ros_env, cwd=ROOT,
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


def test_play_remaps_a_recorded_topic_onto_another_name(ros_env, tmp_path):
    """``--remap FROM:=TO`` (ros2 bag play's): the recorded poses go out on TO only, with
    the QoS override of ``--qos-profile-overrides-path`` for the recorded name."""
    import make_demo_bag
    from geometry_msgs.msg import PoseStamped

    from mirrorbot_ros import conv as rosconv
    from mirrorbot_ros.processes import Probe

    bag = tmp_path / "demo"
    make_demo_bag.main(["--steps", "60", "--out", str(bag), "--level", "3"])
    # a QoS override, keyed by the recorded name: the poses go out latched
    overrides = tmp_path / "qos.yaml"
    overrides.write_text("/teacher/pose: {durability: transient_local}\n")
    probe = Probe(ros_env["ROS_DOMAIN_ID"], name="remap_probe")
    offered = []

    def played():
        offered.extend(i.qos_profile.durability.name
                       for i in probe.node.get_publishers_info_by_topic("/s9/teacher/pose"))
        return len(moved) >= 60
    try:
        moved = probe.listen(PoseStamped, "/s9/teacher/pose")
        recorded = probe.listen(PoseStamped, "/teacher/pose")
        player = spawn(MB + ["play", str(bag), "--topics", "/teacher/pose", "--remap",
                             "/teacher/pose:=/s9/teacher/pose", "--rate", "20",
                             "--wait-subscribers", "30", "--delay", "1",
                             "--qos-profile-overrides-path", str(overrides)],
                       ros_env, tmp_path / "play.log")
        assert probe.spin_until(played, 60), (tmp_path / "play.log").read_text()
        assert player.wait(30) == 0
        probe.spin_until(lambda: False, 0.3)
    finally:
        probe.close()
        stop(player)
    assert [rosconv.stamp_to_ns(m.header.stamp) for m in moved] == \
        [k * 100_000_000 for k in range(60)]
    assert recorded == []
    assert offered and set(offered) == {"TRANSIENT_LOCAL"}, offered   # recorded: volatile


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
    # The recorder may join after the first word (it starts last); what it recorded must be the
    # loop's behaviours in the loop's order go -> pick -> lift -> go ...
    # (within stretches of consecutive stamps: a recorder that falls more than its queue behind
    # the lock-step loop on a loaded machine loses steps -- the loop does not wait for it -- and
    # a gap may swallow whole behaviours; the stretches must still follow the cycle)
    words = [str(w) for w in d["word"]]
    step_ns = int(np.min(np.diff(d["stamp_ns"])))
    new_stretch = np.r_[True, np.diff(d["stamp_ns"]) > 3 * step_ns]   # resets skip a stamp
    cycle = ["go", "pick", "lift"]
    runs, checked = [], 0
    for i, w in enumerate(words):
        if new_stretch[i]:
            runs = []
        if not runs or w != runs[-1]:
            if runs:
                assert cycle[(cycle.index(runs[-1]) + 1) % 3] == w, (i, runs[-3:], w)
                checked += 1
            runs.append(w)
    assert set(words) <= set(cycle) and checked >= 1, (checked, set(words))
    assert np.all(np.diff(d["stamp_ns"]) > 0)
    model = SingleLayerStudent(config="paper", seed=0, total_steps=n, backend="reference")
    model.fit(d)
    assert model.n_steps_seen_ == n


RECOGNITION_LISTENER = textwrap.dedent("""
    import json, sys, time, rclpy
    from visualization_msgs.msg import Marker
    from mirrorbot_ros import conv as rosconv, rosutil
    want, timeout, quiet = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
    rclpy.init()
    node = rclpy.create_node("recognition_listener")
    got = {}
    last = [time.monotonic()]
    def cb(m):
        got[rosconv.stamp_to_ns(m.header.stamp)] = m.text
        last[0] = time.monotonic()
    node.create_subscription(Marker, "/student/recognition", cb, rosutil.STEP_QOS)
    print("ready", flush=True)
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end and len(got) < want:
        rclpy.spin_once(node, timeout_sec=0.05)
        if got and time.monotonic() - last[0] > quiet:
            break
    print(json.dumps({str(k): v for k, v in got.items()}), flush=True)
""")

WEIGHTS = ROOT / "bags" / "weights" / "single.npz"
SHIPPED = ROOT / "bags" / "teacher_demo"


@pytest.mark.skipif(not (WEIGHTS.is_file() and SHIPPED.is_dir()),
                    reason="needs bags/teacher_demo and bags/weights/single.npz")
def test_replay_shipped_bag_into_recognising_student(ros_env, tmp_path):
    """Recognised words of a replayed slice match the bag's at the offline accuracy (+-0.05)."""
    from mirrorbot_student.codes import motor_code, vision_code_world
    from mirrorbot_student.models import load_model

    offset_s, duration_s, rate = 3000.0, 80.0, 20.0   # 800 steps, ~4 s of wall time
    # Offline: the same steps through the model directly.
    steps = _bag_slice(SHIPPED, offset_s, duration_s)
    model = load_model(WEIGHTS)
    offline = {}
    for stamp, pose, action, _ in steps:
        offline[stamp] = model.recognise_word(
            np.asarray(vision_code_world(pose), np.float32).reshape(-1), motor_code(action))[0]
    truth = {stamp: word for stamp, _, _, word in steps}
    acc_offline = np.mean([offline[s] == truth[s] for s in truth])

    script = tmp_path / "listen.py"
    script.write_text(RECOGNITION_LISTENER)
    student = spawn(MB + ["student", "--ros-args", "-p", f"weights:={WEIGHTS}", "-p",
                          "mode:=recognise", "-p", "publish_activations:=false"],
                    ros_env, tmp_path / "student.log")
    listener = spawn([sys.executable, str(script), str(len(steps)), "90", "5"], ros_env,
                     tmp_path / "listen.log")
    try:
        assert wait_for(tmp_path / "student.log", "student ready", 60), \
            (tmp_path / "student.log").read_text()
        assert wait_for(tmp_path / "listen.log", "ready", 30)
        # only the topics the student reads: --wait-subscribers waits for a reader on every
        # played topic, and nothing here reads /teacher/word (it waited out its 30 s)
        r = subprocess.run(MB + ["play", str(SHIPPED), "--rate", str(rate), "--start-offset",
                                 str(offset_s), "--duration", str(duration_s), "--topics",
                                 "/teacher/pose", "/teacher/cmd_vel", "/teacher/behaviour",
                                 "/teacher/behaviour_done", "--wait-subscribers", "30",
                                 "--delay", "1"],
                           env=ros_env, cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        assert "no subscriber" not in r.stderr, r.stderr     # every topic was read
        listener.wait(100)
    finally:
        stop(listener, signal.SIGKILL)
        stop(student)
    got = {int(k): v for k, v in
           json.loads((tmp_path / "listen.log").read_text().strip().splitlines()[-1]).items()}
    assert len(got) >= 0.9 * len(steps), (len(got), len(steps))
    assert set(got) <= set(truth)
    acc_online = np.mean([got[s] == truth[s] for s in got])
    print(f"replay: {len(got)}/{len(steps)} steps recognised online; accuracy online "
          f"{acc_online:.3f}, offline {acc_offline:.3f}")
    assert abs(acc_online - acc_offline) <= 0.05, (acc_online, acc_offline)
    # And the student said the same as the model offline, step for step.
    assert np.mean([got[s] == offline[s] for s in got]) >= 0.99


def _bag_slice(bag, offset_s, duration_s):
    """(stamp, pose, action, word) of the complete steps logged in the window, stamp order."""
    from mirrorbot_ros import conv as rosconv

    info = bagio.bag_info(bag)
    start = info.start_ns + int(offset_s * 1e9)
    parts = {}
    for topic, msgtype, _, raw in bagio.iter_raw(bag, set(bagio.STEP_TOPICS), start_ns=start,
                                                 stop_ns=start + int(duration_s * 1e9)):
        msg = bagio.deserialize(raw, msgtype)
        parts.setdefault(rosconv.stamp_to_ns(msg.header.stamp), {})[topic] = msg
    out = []
    for stamp in sorted(parts):
        p = parts[stamp]
        if len(p) == 3:
            out.append((stamp, rosconv.pose_from_msg(p["/teacher/pose"]),
                        rosconv.twist_to_action(p["/teacher/cmd_vel"]),
                        rosconv.marker_word(p["/teacher/behaviour"])))
    return out
