"""A classroom over real DDS, separate processes: namespaced robots, several students at once.

1. A student remapped into ``/lab/s7`` (``-r __ns:=/lab/s7``, the sim's robot ``lab/s7``)
   works unchanged: every name it creates is in its namespace (or global, or the watched
   teacher's), it recognises the live teacher as offline does, and performs ``pick`` through
   ``mirrorbot say --ns /lab/s7 --action`` exactly as the offline episode.
2. Two students in ``/s1`` and ``/s2`` perform different words at the same time, each on its
   own robot, and each result equals the offline ``run_episode`` from the same start, also
   when the sim re-publishes poses all the time (every step answered twice).
3. Three students learn online from the one live teacher at once; each ends with the
   weights that offline training on a recording of the same run gives (same seed), bit for
   bit, and each recognises far above chance.
"""
import os
import signal
import subprocess
import time

import numpy as np
import pytest

from mirrorbot_ros import contract
from tests.test_nodes import offline_step_accuracy, pick_start

pytestmark = pytest.mark.ros

#: rclpy's own names, in every node
RCL = ("/rosout", "/parameter_events")


def _names_by_node(probe, name, ns):
    n = probe.node
    # the probe's graph learns of a node some time after it started (discovery)
    assert probe.spin_until(lambda: (name, ns) in n.get_node_names_and_namespaces(), 30), \
        (name, ns, n.get_node_names_and_namespaces())
    return ({t for t, _ in n.get_publisher_names_and_types_by_node(name, ns)}
            | {t for t, _ in n.get_subscriber_names_and_types_by_node(name, ns)}
            | {t for t, _ in n.get_service_names_and_types_by_node(name, ns)})


def _outside(names, allowed_prefixes, allowed):
    from mirrorbot_ros import contract

    return {t for t in names if t not in allowed and t not in contract.GLOBAL and t not in RCL
            and not any(t.startswith(p.rstrip("/") + "/") for p in allowed_prefixes)}


def start_for(model, word):
    """A start pose (perceptual) from which ``model`` performs ``word`` in >= 3 steps, offline."""
    if word == "pick":
        return pick_start(model)
    from mirrorbot_sim.frame import perceived_to_world
    from mirrorbot_student.evaluate import student_policy
    from mirrorbot_teacher.behaviours import run_episode

    for x in (0.9, 1.1, 0.75, 0.6):
        for y in (0.0, 0.2, -0.2, 0.4, -0.4):
            for phi in (0.0, 30.0, -30.0, 90.0, -90.0):
                X, Y, th = perceived_to_world(x, y, phi)
                res = run_episode(word, (float(X), float(Y), float(th)), student_policy(model))
                if res.success and res.steps >= 3:
                    return [x, y, phi], res
    pytest.fail(f"the test model performs {word!r} from none of the candidate start poses")


def _perform(probe, ns, word):
    """Send a Perform goal to the student in ``ns``; the goal handle's result future."""
    from rclpy.action import ActionClient

    from mirrorbot_interfaces.action import Perform

    client = ActionClient(probe.node, Perform, f"{ns}/perform")
    assert probe.spin_until(client.server_is_ready, 30), f"no {ns}/perform server"
    sent = client.send_goal_async(Perform.Goal(word=word))
    assert probe.spin_until(sent.done, 10)
    assert sent.result().accepted
    return sent.result().get_result_async()


def test_a_student_remapped_into_lab_s7_works_unchanged(system, probe, weights):
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from visualization_msgs.msg import Marker

    from mirrorbot_ros import conv
    from mirrorbot_ros.processes import teacher_steps
    from mirrorbot_student.models import load_model

    model = load_model(weights)
    start, offline = pick_start(model)
    t_poses = probe.listen(PoseStamped, "/teacher/pose")
    t_cmds = probe.listen(TwistStamped, "/teacher/cmd_vel")
    t_words = probe.listen(Marker, "/teacher/behaviour")
    recog = probe.listen(Marker, "/lab/s7/recognition")
    system.start("student", ns="/lab/s7", mode="recognise", weights=str(weights),
                 publish_activations=False)
    system.start("sim", lockstep=True, seed=3, robots=["teacher", "lab/s7"], lab_s7_start=start,
                 log_every=0.0)
    system.start("teacher")
    probe.wait_matched(contract.merged(                       # the probe listens to each step
        contract.watching_matched(["/lab/s7"], listeners=1), contract.loop_matched("/lab/s7"),
        {"/lab/s7/student": {"subscribers/lab/s7/recognition": 1}}))
    system.start("language", seed=3)

    # it recognises the live teacher as offline does, on the very same steps
    assert probe.spin_until(lambda: len(recog) >= 300, 120, system), system.report()
    probe.spin_for(0.5)
    steps = teacher_steps(t_poses, t_cmds, t_words)
    live = {conv.stamp_to_ns(m.header.stamp): m.text for m in recog}
    keys = [k for k in steps if k in live]
    assert len(keys) >= 250, len(keys)
    live_acc = float(np.mean([live[k] == steps[k][2] for k in keys]))
    same_acc, _ = offline_step_accuracy(model, [steps[k] for k in keys])
    assert abs(live_acc - same_acc) <= 0.05 and live_acc > 0.5, (live_acc, same_acc)

    # every name is the robot's own, a global one, or the watched teacher's (every node up:
    # the language node told the words)
    student = _names_by_node(probe, "student", "/lab/s7")
    assert {"/lab/s7/pose", "/lab/s7/cmd_vel", "/lab/s7/instruction", "/lab/s7/recognise",
            "/lab/s7/save", "/teacher/pose"} <= student, student
    watched = {f"/teacher/{t}" for t in ("pose", "cmd_vel", "behaviour", "behaviour_done")}
    assert not _outside(student, ["/lab/s7"], watched), _outside(student, ["/lab/s7"], watched)
    assert not _outside(_names_by_node(probe, "sim", "/"), ["/teacher", "/lab/s7", "/sim"], ())
    for name, ns in (("teacher", "/teacher"), ("language", "/teacher")):
        names = _names_by_node(probe, name, ns)
        assert names and not _outside(names, [ns], ()), (name, _outside(names, [ns], ()))

    # ... and performs pick on its own robot, the offline episode, through its namespace
    assert probe.set_param("/lab/s7/student", "mode", "perform").successful
    out = system.run("say", "pick", "--ns", "/lab/s7", "--action", "--quiet", "--timeout", "30",
                     timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert f"success=True steps={offline.steps} " in out.stdout, (out.stdout, offline)
    bad = system.run("say", "pick", "--ns", "lab/7s", timeout=30)
    assert bad.returncode == 2 and "not a robot namespace" in bad.stderr, bad.stderr


# 0.5 ms: the sim re-publishes poses all the time, so students answer many steps twice (CI
# once failed when one slow answer did that: the repeated answer counted for the next step)
@pytest.mark.parametrize("answer_timeout", [0.25, 0.0005], ids=["default", "re-published"])
def test_two_students_perform_different_words_at_once_each_as_offline(system, probe, weights,
                                                                      answer_timeout):
    from action_msgs.msg import GoalStatus

    from mirrorbot_student.models import load_model

    model = load_model(weights)
    (start1, off1), (start2, off2) = start_for(model, "pick"), start_for(model, "go")
    for ns in ("/s1", "/s2"):
        system.start(ns.strip("/"), node="student", ns=ns, mode="perform", weights=str(weights),
                     publish_activations=False)
    system.start("sim", lockstep=True, seed=3, robots=["teacher", "s1", "s2"], s1_start=start1,
                 s2_start=start2, log_every=0.0, answer_timeout=answer_timeout)
    # each student and the sim hear each other before the goals (an answer the sim has no
    # reader for yet is lost, and the episode would count a step the robot never took)
    probe.wait_matched(contract.merged(contract.loop_matched("/s1"), contract.loop_matched("/s2")))
    # both goals out before either ends: the two robots act in the same lock-step steps
    f1, f2 = _perform(probe, "/s1", "pick"), _perform(probe, "/s2", "go")
    assert probe.spin_until(lambda: f1.done() and f2.done(), 60, system), system.report()
    for fut, off, word in ((f1, off1, "pick"), (f2, off2, "go")):
        res = fut.result()
        assert res.status == GoalStatus.STATUS_SUCCEEDED, (word, res.result)
        r = res.result
        assert (r.success, r.steps, r.collisions) == (off.success, off.steps, off.collisions), \
            (word, r, off)
    assert system.alive("s1", "s2", "sim")


def _wait_exits(system, names, timeout):
    end = time.monotonic() + timeout
    while any(system.procs[n].poll() is None for n in names):
        assert time.monotonic() < end, system.report()
        time.sleep(0.2)
    return [system.procs[n].returncode for n in names]


def test_three_students_learn_online_from_one_teacher_each_as_offline(system, probe, tmp_path):
    from mirrorbot_ros.processes import CLI
    from mirrorbot_student.evaluate import eval_stream, evaluate_recognition
    from mirrorbot_student.models import encode_demos, load_model
    from mirrorbot_teacher.behaviours import WORDS

    total, block, bag = 3000, 500, tmp_path / "bag"     # best: the first block 2000 steps
    names = ["s1", "s2", "s3"]
    with open(tmp_path / "record.log", "w") as log:
        recorder = subprocess.Popen([*CLI, "record", "--out", str(bag), "--wait", "0"],
                                    env=system.env, cwd=tmp_path, start_new_session=True,
                                    stdout=log, stderr=subprocess.STDOUT)
    try:
        for i, ns in enumerate(names, 1):
            system.start(ns, node="student", ns=f"/{ns}", mode="train", config="best",
                         total_steps=total, seed=i, block=block, out=str(tmp_path / f"{ns}.npz"),
                         save_every=0, exit_when_trained=True, publish_activations=False,
                         candidate_validation_episodes=3, init_block=2000)
        for ns in names:
            system.wait_log(ns, "student ready", 120)
        system.start("sim", lockstep=True, seed=4, robots=["teacher", *names], log_every=0.0)
        system.start("teacher")
        system.wait_log("teacher", " ready; words", 60)
        # every student and the recorder hear every step before the first word
        probe.wait_matched(contract.watching_matched([f"/{ns}" for ns in names], listeners=1))
        system.start("language", seed=4)
        assert _wait_exits(system, names, 300) == [0, 0, 0]
    finally:
        if recorder.poll() is None:
            os.killpg(recorder.pid, signal.SIGINT)
        recorder.wait(60)
        system.stop_all()
    ev = eval_stream(30, seed=1)
    Z, _ = encode_demos(ev)
    y = np.array([WORDS.index(w) for w in ev["word"]])
    episodes = np.unique(ev["episode"], return_inverse=True)[1]
    # the three offline students of the recording in one command (--seeds: one process each)
    res = system.run("train", "--model", "single", "--config", "best", "--bag", str(bag),
                     "--steps", str(total), "--seeds", "1-3", "--block", str(block),
                     "--eval-episodes", "0", "--out", str(tmp_path / "s{seed}-offline.npz"),
                     "--set", "candidate_validation_episodes=3", "--set", "init_block=2000",
                     timeout=300)
    assert res.returncode == 0, res.stderr
    for ns in names:
        a, b = load_model(tmp_path / f"{ns}.npz"), load_model(tmp_path / f"{ns}-offline.npz")
        assert a.training_["stream_sha1"] == b.training_["stream_sha1"], ns   # the same steps
        for name in a.ARRAYS:
            assert np.array_equal(getattr(a, name), getattr(b, name)), (ns, name)
        score = evaluate_recognition(a, Z, y, episodes)["step_accuracy"]
        assert score > 0.6, (ns, score)                          # chance is 1/3
    assert len({load_model(tmp_path / f"{ns}.npz").training_["stream_sha1"]
                for ns in names}) == 1                            # one teacher, one stream


def test_run_classroom_sh_trains_every_student_and_stops(ros_env, tmp_path):
    """``scripts/run_classroom.sh --students 2 ... --exit-when-trained``: both students learn
    every step from the one teacher, save, and the classroom stops by itself."""
    from pathlib import Path

    from mirrorbot_student.models import load_model

    root = Path(__file__).resolve().parents[1]
    env = dict(ros_env, LOGDIR=str(tmp_path / "logs"))
    res = subprocess.run(
        ["bash", str(root / "scripts" / "run_classroom.sh"), "--students", "2", "--lockstep",
         "--mode", "train", "--config", "paper", "--total-steps", "1500", "--exit-when-trained",
         "--out-dir", str(tmp_path / "w"), "--student-arg", "publish_activations:=false"],
        env=env, cwd=root, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "every student trained; stopping" in res.stderr, res.stderr[-3000:]
    models = [load_model(tmp_path / "w" / f"s{i}.npz") for i in (1, 2)]
    assert [m.n_steps_seen_ for m in models] == [1500, 1500]
    assert (models[0].seed, models[1].seed) == (1, 2)                        # seed + i
    assert models[0].training_["stream_sha1"] == models[1].training_["stream_sha1"]
    bad = subprocess.run(["bash", str(root / "scripts" / "run_classroom.sh"), "--students", "0"],
                         env=env, cwd=root, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--students must be" in bad.stderr
