"""The ROS 2 system as separate processes over real DDS (loopback only, a domain per test).

Every node is started as its own OS process (``python -m mirrorbot_ros.cli NODE
--ros-args ...``, env from the ``ros_env`` fixture); the test listens and talks
through the topics with a node of its own and always kills the process groups.
"""
import json
import math
import signal
from pathlib import Path

import numpy as np
import pytest

from mirrorbot_ros import contract
from mirrorbot_ros.processes import episode_answers, teacher_steps

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
WORDS = ("go", "pick", "lift")


# ---------------------------------------------------------------- helpers
def offline_step_accuracy(model, steps):
    """The offline recognition score of `mirrorbot evaluate` on the given teacher steps."""
    from mirrorbot_student.codes import motor_code, vision_code_world
    from mirrorbot_student.evaluate import _decode_rows

    V = np.stack([vision_code_world(p) for p, _, _ in steps])
    M = np.stack([motor_code(a) for _, a, _ in steps])
    y = np.array([WORDS.index(w) for _, _, w in steps])
    pred = _decode_rows(model.recognise(V, M))
    return float((pred == y).mean()), [WORDS[i] for i in pred]


def pick_start(model):
    """A start pose (perceptual [x, y, phi]) from which this model docks, found offline."""
    from mirrorbot_sim.frame import perceived_to_world
    from mirrorbot_student.evaluate import student_policy
    from mirrorbot_teacher.behaviours import run_episode

    for x in (0.45, 0.6, 0.75, 0.9, 1.1):
        for y in (0.0, 0.1, -0.1, 0.2, -0.2):
            for phi in (0.0, 15.0, -15.0, 30.0, -30.0):
                X, Y, th = perceived_to_world(x, y, phi)
                res = run_episode("pick", (float(X), float(Y), float(th)), student_policy(model))
                if res.success and res.steps >= 3:
                    return [x, y, phi], res
    pytest.fail("the test model docks from none of the candidate start poses")


def every(seconds, pred):
    """``pred`` evaluated at most once per ``seconds`` (False in between)."""
    import time

    last = [-math.inf]

    def throttled():
        now = time.monotonic()
        if now - last[0] < seconds:
            return False
        last[0] = now
        return pred()
    return throttled


# ---------------------------------------------------------------- tests
def test_live_recognition_bad_input_mode_switch_and_say_pick(system, probe, weights):
    """The whole system over DDS, with trained weights loaded into the student.

    1. The student's per-step recognition of the live teacher (``/student/recognition``,
       paired by stamp) scores what `mirrorbot evaluate` scores offline on the same steps
       (within 0.05), and also what it scores on a fresh offline teacher stream.
    2. Bad input on every input topic kills no node and the loop goes on.
    3. A parameter set switches the student to perform mode at run time: recognition stops.
    4. `mirrorbot say pick` drives the student's robot to the target through
       /student/cmd_vel and /student/pose, exactly as the offline episode does.
    """
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from std_msgs.msg import String
    from visualization_msgs.msg import Marker

    from mirrorbot_sim.arena import docked
    from mirrorbot_sim.frame import world_to_perceived
    from mirrorbot_ros import conv as rosconv
    from mirrorbot_student.evaluate import eval_stream, evaluate_recognition
    from mirrorbot_student.models import encode_demos, load_model

    model = load_model(weights)
    start, offline_pick = pick_start(model)

    t_poses = probe.listen(PoseStamped, "/teacher/pose")
    t_cmds = probe.listen(TwistStamped, "/teacher/cmd_vel")
    t_words = probe.listen(Marker, "/teacher/behaviour")
    recog = probe.listen(Marker, "/student/recognition")
    recog_words = probe.listen(String, "/student/recognised_word")
    s_poses = probe.listen(PoseStamped, "/student/pose")
    s_done = probe.listen(String, "/student/behaviour_done")
    t_done = probe.listen(String, "/teacher/behaviour_done")
    recog_ep = probe.listen(String, "/student/recognised_behaviour")

    system.start("student", mode="recognise", weights=str(weights), publish_activations=True,
                 total_steps=5000)
    system.start("sim", lockstep=True, seed=3, student_start=start, log_every=0.0)
    system.start("teacher")
    # The teacher moves once told a word: first make sure the probe hears every step and every
    # episode end (volatile topics), so that teacher and student episodes pair one to one.
    subs = {sub.topic_name: sub for sub in probe.node.subscriptions}
    watched = ("/teacher/pose", "/teacher/cmd_vel", "/teacher/behaviour",
               "/teacher/behaviour_done", "/student/recognition", "/student/recognised_behaviour")
    assert probe.spin_until(lambda: all(subs[t].get_publisher_count() > 0 for t in watched), 60,
                            system), system.report()
    # ... and that the student hears them too (its readers and the writers matched)
    probe.wait_matched(contract.merged(                         # the probe listens to each step
        contract.watching_matched(["/student"], listeners=1),
        {"student": {"subscribers/student/recognised_behaviour": 1}}))
    probe.spin_for(0.5)
    # a model parameter beside weights is said, not silently lost
    assert (f"parameter total_steps=5000 has no effect: the model comes from weights {weights}"
            in system.log("student"))
    system.start("language", seed=3)

    # 1. recognition of the live teacher
    def paired():
        steps = teacher_steps(t_poses, t_cmds, t_words)
        live = {rosconv.stamp_to_ns(m.header.stamp): m.text for m in recog}
        return steps, live, [k for k in steps if k in live]

    assert probe.spin_until(lambda: len(recog) >= 500, 120, system), (
        f"only {len(recog)} recognitions\n" + system.report())
    # wait for the pairs themselves, not only the answers (pairing every half second)
    assert probe.spin_until(every(0.5, lambda: len(paired()[2]) >= 400), 60, system), (
        len(t_poses), len(t_cmds), len(t_words), len(recog))
    steps, live, keys = paired()
    # the String twin of every answer (it may still be in flight when the markers are counted)
    n_recog = len(recog)
    assert probe.spin_until(lambda: len(recog_words) >= n_recog - 5, 20, system), (
        len(recog_words), n_recog)
    # one episode answer per teacher episode, paired by the markers' episode number
    truth = {m.id: m.text for m in t_words}
    answers = [r.data for r in recog_ep]
    pairs = episode_answers(t_words, recog_ep)
    assert len(pairs) >= 10, (len(truth), answers)
    ep_acc = float(np.mean([t == r for t, r in pairs]))
    assert ep_acc >= 0.9, ([truth[k] for k in sorted(truth)], answers)
    # the teacher reports the end of its episodes (the last one or two may still be running
    # when the markers are counted)
    ends = [t.data for t in t_done]
    assert set(ends) <= set(WORDS) and len(ends) >= len(truth) - 3, (ends, len(truth))
    live_acc = float(np.mean([live[k] == steps[k][2] for k in keys]))
    same_acc, offline_pred = offline_step_accuracy(model, [steps[k] for k in keys])
    assert abs(live_acc - same_acc) <= 0.05, (live_acc, same_acc)
    agree = np.mean([live[k] == w for k, w in zip(keys, offline_pred)])
    assert agree >= 0.95                                   # the same answers, step by step
    # `mirrorbot evaluate`'s number: a fresh offline stream of the same teacher loop
    ev = eval_stream(30, seed=1)
    Z, _ = encode_demos(ev)
    y = np.array([WORDS.index(w) for w in ev["word"]])
    fresh = evaluate_recognition(model, Z, y, np.unique(ev["episode"], return_inverse=True)[1])
    print(f"recognition: live {live_acc:.3f} on {len(keys)} steps, offline same steps "
          f"{same_acc:.3f}, offline fresh stream {fresh['step_accuracy']:.3f}")
    assert live_acc > 0.5                                  # far above chance (1/3)

    # 2. bad input on every topic the nodes read: nothing dies, the loop goes on
    bad_pose = rosconv.pose_to_msg((0.0, 0.0, 0.0), rosconv.step_to_ns(10 ** 9))
    bad_pose.pose.position.x = math.nan
    far_pose = rosconv.pose_to_msg((0.0, 0.0, 0.0), rosconv.step_to_ns(10 ** 9 + 1))
    far_pose.pose.position.y = 7.0
    garbage = rosconv.action_to_twist(0, rosconv.step_to_ns(10 ** 9))
    garbage.twist.linear.x, garbage.twist.angular.z = math.nan, 1.0
    pubs = {t: probe.publisher(PoseStamped, t) for t in ("/teacher/pose", "/student/pose")}
    tw = {t: probe.publisher(TwistStamped, t) for t in ("/teacher/cmd_vel", "/student/cmd_vel")}
    instr = probe.publisher(String, "/student/instruction")
    bad_word = probe.publisher(String, "/teacher/word")
    marker = probe.publisher(Marker, "/teacher/behaviour")
    done = probe.publisher(String, "/teacher/behaviour_done")
    status = probe.publisher(String, "/teacher/status")
    bad_marker = rosconv.behaviour_marker("dance", rosconv.step_to_ns(10 ** 9), (0.0, 0.0, 0.0))
    stale_marker = rosconv.behaviour_marker("go", rosconv.step_to_ns(1), (0.0, 0.0, 0.0))
    probe.spin_for(1.0)                                     # let discovery match them
    n_before = len(recog)
    for _ in range(3):
        for p in pubs.values():
            p.publish(bad_pose)
            p.publish(far_pose)
        for p in tw.values():
            p.publish(garbage)
        instr.publish(String(data="xyzzy"))                 # unknown (and not in perform mode)
        bad_word.publish(String(data="dance"))              # unknown behaviour for the teacher
        marker.publish(bad_marker)                          # unknown word, a far-future stamp
        marker.publish(stale_marker)                        # a valid word with a stale stamp
        done.publish(String(data="x" * 100_000))            # a huge, meaningless end report
        status.publish(String(data="{not json"))            # a status that does not parse
        probe.spin_for(0.1)
    assert probe.spin_until(lambda: len(recog) > n_before + 300, 60)
    assert system.alive("sim", "teacher", "language", "student")
    # after the burst, live recognition is back within 0.05 of offline on the very same steps
    probe.spin_for(0.5)

    def valid(msgs, decode):
        out = []
        for m in msgs:
            try:
                decode(m)
            except ValueError:      # the burst's own bad messages, heard by the probe too
                continue
            out.append(m)
        return out

    steps = teacher_steps(valid(t_poses, rosconv.pose_from_msg),
                          valid(t_cmds, rosconv.twist_to_action), t_words)
    after = {rosconv.stamp_to_ns(m.header.stamp): m.text for m in recog[n_before + 50:]}
    keys = [k for k in steps if k in after]
    assert len(keys) >= 200, len(keys)
    live_after = float(np.mean([after[k] == steps[k][2] for k in keys]))
    same_after, _ = offline_step_accuracy(model, [steps[k] for k in keys])
    assert abs(live_after - same_after) <= 0.05, (live_after, same_after)
    assert "dropped" in system.log("teacher") and "dropped" in system.log("student")
    assert "stays" in system.log("sim")

    # 3. run-time mode switch by a parameter set
    res = probe.set_param("student", "mode", "perform")
    assert res.successful, res.reason
    assert not probe.set_param("student", "mode", "dance").successful
    # the read-out is switchable too (the model's own again before 'say pick' below)
    for value, ok in (("sample", True), ("softmax", False), ("model", True)):
        assert probe.set_param("student", "motor_readout", value).successful == ok, value
    for value, ok in ((True, True), ("yes", False), (False, True)):
        assert probe.set_param("student", "network_only", value).successful == ok, value
    for value, ok in (("dot_present", True), ("cosine", False), ("model", True)):
        assert probe.set_param("student", "winner_rule", value).successful == ok, value
    # 'mean' is a hierarchical read-out: refused for this single layer
    for value, ok in (("kept", True), ("all", False), ("mean", False), ("model", True)):
        assert probe.set_param("student", "readout", value).successful == ok, value
    probe.spin_for(0.5)
    n_after = len(recog)
    probe.spin_for(1.0)
    assert len(recog) == n_after                            # no more recognition
    # an unknown / un-codable instruction in perform mode: a warning, the robot stays
    moved_from = len(s_poses)
    instr.publish(String(data="xyzzy"))
    instr.publish(String(data="p1ck!"))
    probe.spin_for(1.0)
    assert "not performed" in system.log("student")
    assert system.alive("student")
    still = [rosconv.pose_from_msg(m) for m in s_poses[moved_from:]]
    assert still and all(p == still[0] for p in still)

    # 4. mirrorbot say pick: the student's own robot reaches the target
    out = system.run("say", "pick", "--timeout", "10")
    assert out.returncode == 0, out.stderr
    assert probe.spin_until(lambda: s_done, 60), system.report()
    result = json.loads(s_done[-1].data)
    assert result["word"] == "pick" and result["success"], result
    assert result["steps"] == offline_pick.steps             # the very episode of the offline run
    assert result["network_only"] is False and result["motor_readout"] == "argmax"

    # the probe drains at most 50 messages per topic and spin: it reads the newest poses as it
    # catches up with the /student/pose backlog of the lock-step loop (a loaded machine: > 1 s)
    def docked_now():
        final = [rosconv.pose_from_msg(m) for m in s_poses[-5:]]
        return any(bool(docked(*world_to_perceived(*p))) for p in final)

    assert probe.spin_until(docked_now, 15), s_poses[-1]
    assert system.alive("sim", "teacher", "language", "student")

    for name in ("teacher", "language", "student", "sim"):
        assert system.stop(name, signal.SIGTERM) == 0, system.log(name)[-2000:]


def test_online_training_through_topics_beats_chance_and_resumes(system, probe, tmp_path):
    """A short online run (sim <-> teacher <-> student, lock-step) learns; a restart carries on."""
    from std_msgs.msg import String

    from mirrorbot_student.evaluate import eval_stream, evaluate_recognition
    from mirrorbot_student.models import encode_demos, load_model

    out = tmp_path / "online.npz"
    total = 4000   # best: the first block is init_block steps (its units are drawn from them)
    params = dict(mode="train", model="single", config="best", total_steps=total,
                  out=str(out), save_every=1000, publish_activations=False, init_block=2000,
                  candidate_validation_episodes=3)      # the layers' choice: a short practice
    words = probe.listen(String, "/teacher/word")
    system.start("student", **params)
    system.start("sim", lockstep=True, seed=5, log_every=0.0)
    system.start("teacher")
    system.start("language", seed=5)

    def saved_steps():
        try:
            return load_model(out).n_steps_seen_
        except (ValueError, OSError, KeyError):   # (FileNotFoundError is an OSError)
            return 0

    assert probe.spin_until(lambda: saved_steps() >= 1000, 120, system), system.report()
    assert system.stop("student", signal.SIGTERM) == 0          # saves at shutdown
    first = saved_steps()
    assert first >= 1000
    assert "saved" in system.log("student")

    # restart with weights = the last save: the step counter carries on
    system.start("student2", node="student", weights=str(out), **params)
    assert probe.spin_until(lambda: saved_steps() >= total, 150, system), system.report()
    assert f"{first} steps learned" in system.log("student2")
    assert system.stop("student2", signal.SIGTERM) == 0
    assert set(w.data for w in words) == set(WORDS)             # the whole loop was taught

    model = load_model(out)
    assert model.n_steps_seen_ == total
    ev = eval_stream(20, seed=11)
    Z, _ = encode_demos(ev)
    y = np.array([WORDS.index(w) for w in ev["word"]])
    r = evaluate_recognition(model, Z, y, np.unique(ev["episode"], return_inverse=True)[1])
    majority = np.bincount(y).max() / len(y)                    # best constant guess
    print(f"online {total} steps: step accuracy {r['step_accuracy']:.3f} "
          f"(majority class {majority:.3f}), episode accuracy {r['episode_accuracy']:.3f}")
    assert r["step_accuracy"] > max(1 / 3, majority) + 0.05


def test_say_without_a_student_fails_clearly(system):
    res = system.run("say", "go", "--timeout", "1")
    assert res.returncode == 1
    assert "no student listens" in res.stderr


def test_hierarchical_student_auto_mode_learns_then_recognises_with_live_views(system, probe):
    """auto: learn online (HM area, then SOM), then recognise; hidden and SOM images stream."""
    from sensor_msgs.msg import Image
    from visualization_msgs.msg import Marker

    from mirrorbot_ros import conv as rosconv

    hidden = probe.listen(Image, "/student/activations/hidden")
    som = probe.listen(Image, "/student/activations/som")
    recog = probe.listen(Marker, "/student/recognition")
    system.start("student", mode="auto", model="hierarchical", total_steps=400, som_steps=400,
                 activations_hz=20.0, block=20, candidates=3)
    system.start("sim", lockstep=True, seed=2, log_every=0.0)
    system.start("teacher")
    system.start("language", seed=2)
    assert probe.spin_until(lambda: len(recog) >= 20 and hidden and som, 120, system), (
        system.report())
    assert "training complete: 800 steps learned" in system.log("student")   # HM 400 + SOM 400
    # a single-layer parameter given to a hierarchical student is said, not silently lost
    assert ("parameter candidates=3 has no effect: it shapes single models only, this "
            "student's model is hierarchical") in system.log("student")
    h, s = rosconv.image_to_array(hidden[-1]), rosconv.image_to_array(som[-1])
    assert h.shape == (32, 32) and s.shape == (24, 24)
    assert h.max() == 255 and s.max() == 255 and (s > 0).sum() == 1        # one SOM winner
    # each image carries the stamp of the step it shows (sim time k / rate_hz), not wall time
    stamps = [rosconv.stamp_to_ns(m.header.stamp) for m in hidden + som]
    assert all(0 <= t < 10 ** 13 and t % 100_000_000 == 0 for t in stamps), stamps[:5]
    assert {m.text for m in recog} <= set(WORDS)
