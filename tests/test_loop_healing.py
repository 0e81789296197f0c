"""A loop that heals itself (issue 15), run-time parameters (issue 14), sim time (issue 13).

sim, teacher and language run as separate processes over real DDS (loopback, a domain per
test), the sim on a 20 Hz timer, so one step cap ('pick', 100 steps) is 5 s.  Each test
disturbs the running loop once -- a rogue word mid-behaviour, duplicated and stale words, the
language node or the teacher killed (SIGKILL) and restarted, a flood of messages -- and checks
that the loop resumes within one step cap: teacher commands flow again and behaviour_done
events keep coming (the instructor follows the teacher's /teacher/status reports).
"""
import json
import random
import signal
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
RATE = 20.0
CAP_S = 100 / RATE          # one step cap: STEP_CAP['pick'] = 100 steps at 20 Hz


class Loop:
    """What the probe hears of the loop: teacher commands, behaviour_done, status reports."""

    def __init__(self, probe, system):
        from geometry_msgs.msg import TwistStamped
        from std_msgs.msg import String

        self.probe, self.system = probe, system
        self.cmds = probe.listen(TwistStamped, "/teacher/cmd_vel")
        self.done = probe.listen(String, "/teacher/behaviour_done")
        # every report, in order: the contract's latched profile keeps only the newest (depth
        # 1), so a probe that spins late would lose the reports between two spins
        from mirrorbot_ros.rosutil import deeper, topic_qos

        self._status = probe.listen(String, "/teacher/status",
                                    deeper(topic_qos("/teacher/status"), 1000))
        self._seen = 0              # reports before this index were matched by wait_status
        self.word = probe.publisher(String, "/teacher/word")
        self.String = String

    def start(self, sim=None, teacher=None, language=None):
        s = self.system
        s.start("sim", rate_hz=RATE, seed=1, log_every=0.0, **(sim or {}))
        s.start("teacher", rate_hz=RATE, **(teacher or {}))
        s.start("language", rate_hz=RATE, seed=1, p_restart=0.3, **(language or {}))
        assert self.probe.spin_until(lambda: len(self.done) >= 2, 60, s), s.report()
        self._seen = len(self._status)

    def statuses(self):
        return [json.loads(m.data) for m in self._status]

    def wait_status(self, pred, timeout):
        """Spin until a status report satisfying ``pred`` arrives after the one the previous
        call matched (or after ``start``; reports taken in the same spin are not skipped);
        that report."""
        n = self._seen

        def seen():
            return next((i for i in range(n, len(self._status))
                         if pred(json.loads(self._status[i].data))), None)
        assert self.probe.spin_until(lambda: seen() is not None, timeout, self.system), (
            self.statuses()[n:][-8:], self.system.report())
        self._seen = seen() + 1
        return json.loads(self._status[self._seen - 1].data)

    def tell(self, word, times=1):
        for _ in range(times):
            self.word.publish(self.String(data=word))

    def resumes(self, since=None, dones=2, what=""):
        """Assert the loop resumes within one step cap (teacher commands flow again) and
        ``dones`` behaviour_done events follow within two (both from ``since``, default
        now; a restarted process must be discovered first); the seconds each took."""
        t0 = time.monotonic() if since is None else since
        n_cmd, n_done = len(self.cmds), len(self.done)
        ok = self.probe.spin_until(lambda: len(self.cmds) > n_cmd,
                                   t0 + CAP_S - time.monotonic(), self.system)
        t_cmd = time.monotonic() - t0
        assert ok, f"{what}: no teacher command within one step cap\n{self.system.report()}"
        ok = self.probe.spin_until(lambda: len(self.done) >= n_done + dones,
                                   t0 + 2 * CAP_S - time.monotonic(), self.system)
        t_done = time.monotonic() - t0
        assert ok, (f"{what}: {len(self.done) - n_done} behaviour_done within two step caps "
                    f"({2 * CAP_S} s)\n{self.system.report()}")
        print(f"{what}: commands after {t_cmd:.2f} s, {dones} behaviours ended after "
              f"{t_done:.2f} s")
        return t_cmd, t_done


def running(word):
    return lambda s: s["state"] == "running" and s["word"] == word


def test_a_rogue_word_mid_behaviour_is_an_interruption_and_the_loop_goes_on(system, probe):
    loop = Loop(probe, system)
    loop.start()
    pick = loop.wait_status(running("pick"), 20)
    t0 = time.monotonic()
    loop.tell("go")                                   # the user's report: 'go' during 'pick'
    rogue = loop.wait_status(running("go"), 5)
    assert rogue["episode"] == pick["episode"] + 1
    loop.resumes(since=t0, what="rogue word")
    # the loop went on after the rogue behaviour: go ended, then the language told pick
    after = [s for s in loop.statuses() if s["episode"] > rogue["episode"]]
    assert after and after[0]["word"] == "pick", loop.statuses()[-6:]
    assert "interrupted by 'go'" in system.log("teacher")
    assert "from elsewhere" in system.log("language")
    assert system.alive("sim", "teacher", "language")


def test_duplicated_and_stale_words_do_not_stall_the_loop(system, probe):
    loop = Loop(probe, system)
    loop.start()
    pick = loop.wait_status(running("pick"), 20)
    t0 = time.monotonic()
    loop.tell("pick", times=3)                        # duplicates of the running word: ignored
    # pick started before t0 and ends by its cap at the latest: 100 steps of a sim that may
    # step slower than 20 Hz under load
    end = loop.wait_status(lambda s: s["state"] == "ended", 2 * CAP_S)
    assert (end["episode"], end["word"]) == (pick["episode"], "pick")   # not restarted
    assert "interrupted" not in system.log("teacher")
    loop.resumes(since=t0, what="duplicated word")
    # a late joiner's latched word (here: a publisher that appears with an old word)
    from std_msgs.msg import String

    from mirrorbot_ros.rosutil import LATCHED_QOS

    stale = probe.node.create_publisher(String, "/teacher/word", LATCHED_QOS)
    stale.publish(String(data="lift"))
    loop.resumes(what="stale latched word")
    assert system.alive("sim", "teacher", "language")


def test_language_node_killed_and_restarted_the_loop_resumes(system, probe):
    loop = Loop(probe, system)
    loop.start()
    loop.wait_status(running("pick"), 20)
    assert system.stop("language", signal.SIGKILL) == -signal.SIGKILL
    probe.spin_for(1.0)                               # the teacher finishes pick and holds
    system.start("language2", node="language", rate_hz=RATE, seed=2)
    system.wait_log("language2", "instructing", 30)
    loop.resumes(what="language restarted")
    # the restarted instructor followed the teacher: the cycle order holds across it
    words = [s["word"] for s in loop.statuses() if s["state"] == "running"]
    cycle = ["go", "pick", "lift"]
    assert all(cycle[(cycle.index(a) + 1) % 3] == b for a, b in zip(words, words[1:])), (
        words, [(s["episode"], s["word"], s["state"]) for s in loop.statuses()],
        system.log("language2"))


def test_teacher_killed_mid_behaviour_and_restarted_the_loop_resumes(system, probe):
    loop = Loop(probe, system)
    loop.start()
    loop.wait_status(running("pick"), 20)
    assert system.stop("teacher", signal.SIGKILL) == -signal.SIGKILL
    probe.spin_for(1.0)
    system.start("teacher2", node="teacher", rate_hz=RATE)
    system.wait_log("teacher2", "ready", 30)
    loop.resumes(what="teacher restarted")
    ids = {s["teacher"] for s in loop.statuses()}
    assert len(ids) == 2, ids                         # two teacher processes reported
    assert "replaces" in system.log("language")


def test_a_flood_on_word_and_cmd_vel_topics_kills_nothing(system, probe):
    from geometry_msgs.msg import TwistStamped

    from mirrorbot_ros import conv

    loop = Loop(probe, system)
    loop.start()
    tw = {r: probe.publisher(TwistStamped, f"/{r}/cmd_vel") for r in ("teacher", "student")}
    probe.spin_for(1.0)
    rng = random.Random(0)
    words = ["go", "pick", "lift", "dance", "", "x" * 200]
    end, n = time.monotonic() + 5.0, 0
    while time.monotonic() < end:
        loop.tell(rng.choice(words))
        for pub in tw.values():
            msg = conv.action_to_twist(rng.randrange(4), conv.step_to_ns(rng.randrange(10 ** 4),
                                                                         RATE), RATE)
            if rng.random() < 0.5:
                msg.twist.linear.x, msg.twist.angular.z = float("nan"), 3.0    # garbage
            pub.publish(msg)
        n += 3
    print(f"flood: {n} messages in 5 s ({n / 5:.0f}/s)")
    loop.tell("go")                                   # the flood's last word, a real one
    loop.resumes(what="after the flood")
    assert system.alive("sim", "teacher", "language")
    assert "so far]" in system.log("teacher") and "so far]" in system.log("sim")


def test_parameters_read_only_refused_dynamic_applied(system, probe):
    loop = Loop(probe, system)
    loop.start()
    for node, name, value in (("teacher", "rate_hz", 5.0), ("sim", "lockstep", True),
                              ("sim", "rate_hz", 1.0), ("language", "seed", 3)):
        res = probe.set_param(node, name, value)
        assert not res.successful and "read-only" in res.reason, (node, name, res.reason)
    for node, name, value, why in (("language", "p_restart", 1.5, "<= 1.0"),
                                   ("language", "words", ["go", "dance"], "expected a list"),
                                   ("teacher", "step_cap", -1, ">= 0"),
                                   ("sim", "wait_for_teacher", "sometimes", "one of"),
                                   ("sim", "markers_hz", float("nan"), "a finite number"),
                                   ("language", "p_restart", float("nan"), "a finite number"),
                                   ("teacher", "rate_hz", float("inf"), "read-only"),
                                   ("language", "reset_timeout", 1e308, "<= 3600.0"),
                                   ("sim", "markers_hz", 1e308, "<= 1000.0")):
        res = probe.set_param(node, name, value)
        assert not res.successful and why in res.reason, (node, name, res.reason)
    # a dynamic one takes effect: the teacher's step cap (today's 'accepted and ignored')
    res = probe.set_param("teacher", "step_cap", 3)
    assert res.successful, res.reason
    n = len(loop.statuses())
    assert probe.spin_until(lambda: sum(s["state"] == "ended" for s in loop.statuses()[n:]) >= 4,
                            20, system), system.report()
    ended = [s for s in loop.statuses()[n:] if s["state"] == "ended"][1:]   # the first may
    assert all(s["steps"] <= 3 for s in ended), ended                      # predate the set
    assert any(s["end_reason"] == "cap" for s in ended), ended
    res = probe.set_param("language", "words", ["go", "lift"])
    assert res.successful, res.reason
    n = len(loop.statuses())
    assert probe.spin_until(lambda: sum(s["state"] == "running" for s in loop.statuses()[n:])
                            >= 4, 20, system)
    words = [s["word"] for s in loop.statuses()[n:] if s["state"] == "running"][1:]
    assert "pick" not in words and set(words) == {"go", "lift"}, words


def test_lockstep_a_reset_of_one_robot_does_not_cost_another_its_step(system, probe):
    """The teacher is reset while the student's answer to the step is still on its way: the
    student's answer still moves the student (it used to be stale: the sim stepped at once)."""
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from std_srvs.srv import Trigger

    from mirrorbot_ros import conv
    from mirrorbot_sim.arena import Arena
    from mirrorbot_sim.frame import FORWARD

    # answer_timeout 2 s: no re-publication inside the exchange below, however slow the machine
    # (at the default 0.25 s a slow probe could see the student's pose re-sent under k1)
    system.start("sim", rate_hz=RATE, seed=1, log_every=0.0, lockstep=True, answer_timeout=2.0,
                 wait_for_teacher="always", wait_for_student="always")
    poses = {r: probe.listen(PoseStamped, f"/{r}/pose") for r in ("teacher", "student")}
    cmd = {r: probe.publisher(TwistStamped, f"/{r}/cmd_vel") for r in ("teacher", "student")}
    assert probe.spin_until(lambda: poses["student"] and poses["teacher"], 30, system), \
        system.report()
    k = conv.stamp_to_ns(poses["student"][-1].header.stamp)
    before = conv.pose_from_msg(poses["student"][-1])
    assert probe.spin_until(lambda: all(c.get_subscription_count() for c in cmd.values()),
                            30, system), system.report()   # no answer lost to discovery
    cmd["teacher"].publish(conv.action_to_twist(FORWARD, k, RATE))
    probe.spin_for(0.2)
    probe.call(Trigger, "/teacher/reset", Trigger.Request())
    cmd["student"].publish(conv.action_to_twist(FORWARD, k, RATE))   # the old stamp's answer

    def after(robot):
        return [m for m in poses[robot] if conv.stamp_to_ns(m.header.stamp) > k]
    # the reset began a new step at once: the teacher's new pose is out; answer it too
    assert probe.spin_until(lambda: after("teacher"), 10, system), system.report()
    k1 = conv.stamp_to_ns(after("teacher")[0].header.stamp)
    cmd["teacher"].publish(conv.action_to_twist(FORWARD, k1, RATE))
    assert probe.spin_until(lambda: after("student"), 10, system), system.report()
    assert conv.stamp_to_ns(after("student")[0].header.stamp) > k1   # not re-sent at k1
    arena = Arena()
    arena.reset(pose=before)
    expected, _ = arena.step(FORWARD)
    assert conv.pose_from_msg(after("student")[0]) == pytest.approx(expected, abs=1e-9), (
        before, expected, system.log("sim")[-800:])
    assert "reset: teacher at" in system.log("sim")


def test_lockstep_capped_the_sim_time_runs_at_most_the_real_time_factor(system, probe):
    """The teacher alone answers in about a millisecond (hundreds of steps/s, 30x real time at
    20 Hz); capped at 2.5 sim seconds per wall second, the stamps it is sent advance no faster
    (a teleport steps at once, so a few steps of slack)."""
    from geometry_msgs.msg import PoseStamped

    from mirrorbot_ros import conv

    factor = 2.5
    loop = Loop(probe, system)
    loop.start(sim={"lockstep": True, "max_real_time_factor": factor})
    assert f"at most {factor * RATE:g} steps/s" in system.log("sim")
    poses = probe.listen(PoseStamped, "/teacher/pose")
    assert probe.spin_until(lambda: poses, 30, system), system.report()
    t0, k0 = time.monotonic(), conv.stamp_to_ns(poses[-1].header.stamp)
    probe.spin_for(4.0)
    wall, sim = time.monotonic() - t0, (conv.stamp_to_ns(poses[-1].header.stamp) - k0) / 1e9
    assert 0 < sim <= factor * wall * 1.1 + 10 / RATE, (sim, wall, system.log("sim")[-600:])


def test_teacher_and_language_run_on_sim_time(system, probe):
    loop = Loop(probe, system)
    loop.start(sim={"use_sim_time": True}, teacher={"use_sim_time": True},
               language={"use_sim_time": True})
    loop.resumes(what="sim time")
    last = loop.statuses()[-1]
    # the teacher's clock is the sim's /clock (k / rate_hz s), not the wall clock
    assert 0 < last["t"] < 1e6, last
    assert abs(last["t"] - time.time()) > 1e8


@pytest.mark.parametrize("name", ["sim", "sim_lockstep", "teacher", "language"])
def test_config_files_set_only_declared_parameters_with_valid_values(name):
    import importlib

    import yaml

    from mirrorbot_ros.rosutil import check_choice

    node = "sim" if name.startswith("sim") else name
    module = importlib.import_module(f"mirrorbot_ros.{node}_node")
    table = module.PARAMS
    if node == "sim":        # the default robots' own parameters (wait_for_teacher ...)
        table += sum((module.robot_params(r) for r in ("teacher", "student")), ())
    params = {p.name: p for p in table}
    doc = yaml.safe_load((ROOT / "mirrorbot_ros" / "config" / f"{name}.yaml").read_text())
    values = doc[f"/**/{node}"]["ros__parameters"]   # keyed for any namespace
    assert set(values) <= set(params), set(values) - set(params)
    for k, v in values.items():
        check_choice(params[k], v)
        assert type(v) is type(params[k].default) or params[k].dynamic, (k, v)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), [0.5, float("nan")]])
def test_a_non_finite_number_is_never_a_setting(value):
    """NaN passes every bound check (all comparisons are false) and inf turns a rate into a busy
    timer, so no parameter takes either, whatever its bounds."""
    from mirrorbot_ros.rosutil import Param, check_choice

    for p in (Param("rate", 1.0, "a rate", low=0.0, low_open=True),
              Param("share", 0.5, "a share", low=0.0, high=1.0), Param("free", 0.0, "any")):
        with pytest.raises(ValueError, match=r"is not valid: expected a finite number$"):
            check_choice(p, value)
    check_choice(Param("free", 0.0, "any"), 1e308)          # large but finite: bounds decide


def test_the_loops_own_readers_are_best_effort_the_writers_reliable(system, probe, weights):
    """The lock-step loop's control readers (``contract.CONTROL_READERS``) repair a loss by
    re-publication, so they are best effort; the writers, and every other reader (the
    student's of the teacher's stream: training data), stay reliable."""
    from geometry_msgs.msg import PoseStamped

    system.start("sim", rate_hz=RATE, seed=1, log_every=0.0, lockstep=True)
    system.start("teacher", rate_hz=RATE)
    system.start("student", mode="recognise", weights=str(weights), publish_activations=False)
    probe.listen(PoseStamped, "/student/pose")
    node = probe.node

    def reliability(endpoints):
        return {(i.node_namespace.rstrip("/") + "/" + i.node_name): i.qos_profile.reliability.name
                for i in endpoints}

    want = {("/student/pose", "sub"): {"/student/student": "BEST_EFFORT", "/probe": "RELIABLE"},
            ("/teacher/pose", "sub"): {"/teacher/teacher": "BEST_EFFORT",
                                       "/student/student": "RELIABLE"},
            ("/student/cmd_vel", "sub"): {"/sim": "BEST_EFFORT"},
            ("/teacher/cmd_vel", "sub"): {"/sim": "BEST_EFFORT", "/student/student": "RELIABLE"},
            ("/student/pose", "pub"): {"/sim": "RELIABLE"},
            ("/teacher/pose", "pub"): {"/sim": "RELIABLE"},
            ("/teacher/cmd_vel", "pub"): {"/teacher/teacher": "RELIABLE"}}
    info = {"sub": node.get_subscriptions_info_by_topic, "pub": node.get_publishers_info_by_topic}

    def seen():
        return {(topic, kind): reliability(info[kind](topic)) for topic, kind in want}

    def met():
        got = seen()
        return all(all(got[k].get(n) == r for n, r in w.items()) for k, w in want.items())
    assert probe.spin_until(met, 60, system), (seen(), system.report())
