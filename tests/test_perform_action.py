"""The student's ROS-native interfaces over real DDS: the Perform action, recognise, save.

Separate processes (sim + student, lock-step), an ActionClient of the test's own.
"""
import re
import signal
from pathlib import Path

import pytest

from mirrorbot_ros import contract
from tests.test_nodes import pick_start

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]


def _send(probe, word, step_cap=0, timeout=60, network_only=False):  # noqa: F811
    """Send a Perform goal; (client, goal handle, feedback list)."""
    from rclpy.action import ActionClient

    from mirrorbot_interfaces.action import Perform

    client = ActionClient(probe.node, Perform, "/student/perform")
    assert probe.spin_until(client.server_is_ready, 30), "no /student/perform server"
    feedback = []
    goal = Perform.Goal(word=word, step_cap=step_cap, network_only=network_only)
    sent = client.send_goal_async(goal,
                                  feedback_callback=lambda m: feedback.append(m.feedback))
    assert probe.spin_until(sent.done, 10)
    handle = sent.result()
    return client, handle, feedback


def _result(probe, handle, timeout=60):  # noqa: F811
    fut = handle.get_result_async()
    assert probe.spin_until(fut.done, timeout)
    return fut.result().result, fut.result().status


def memory_start(model):
    """A 'go' start (perceptual [x, y, phi]) where the controller memories change the episode;
    the offline episodes (with them, without them)."""
    from mirrorbot_sim.frame import world_to_perceived
    from mirrorbot_student.evaluate import network_only, student_policy
    from mirrorbot_teacher.behaviours import run_episode
    from mirrorbot_teacher.teacher_eval import loop_start_poses

    for pose in loop_start_poses("go", 20, 5):
        helped = run_episode("go", tuple(pose), student_policy(model))
        with network_only(model):
            alone = run_episode("go", tuple(pose), student_policy(model))
        if (helped.success, helped.steps) != (alone.success, alone.steps):
            return [float(v) for v in world_to_perceived(*pose)], helped, alone
    pytest.fail("the controller memories change none of the test model's 'go' episodes")


def test_perform_action_pick_equals_the_offline_episode_and_cancel_stops(
        system, probe, weights):  # noqa: F811
    from action_msgs.msg import GoalStatus
    from geometry_msgs.msg import PoseStamped, TwistStamped

    from mirrorbot_ros import conv
    from mirrorbot_student.models import load_model

    model = load_model(weights)
    start, offline = pick_start(model)
    cmds = probe.listen(TwistStamped, "/student/cmd_vel")
    system.start("student", mode="perform", weights=str(weights), publish_activations=False)
    system.start("sim", lockstep=True, seed=3, student_start=start, log_every=0.0)
    # the sim and the student hear each other before the goal: an answer the sim has no
    # reader for yet is lost, and the episode would count a step the robot never took
    probe.wait_matched(contract.merged(contract.loop_matched(),
                                       {"student": {"subscribers/student/cmd_vel": 2}}))  # +probe

    # pick from the start pose: the very episode of the offline run, one feedback per step
    _, handle, feedback = _send(probe, "pick")
    assert handle.accepted
    result, status = _result(probe, handle)
    assert status == GoalStatus.STATUS_SUCCEEDED, result
    assert result.success and result.steps == offline.steps, (result, offline)
    assert result.collisions == offline.collisions
    # feedback and result travel apart: all the feedback, then none more
    assert probe.spin_until(lambda: len(feedback) >= result.steps, 10), (len(feedback), result)
    probe.spin_for(0.3)
    assert len(feedback) == result.steps
    assert [f.step for f in feedback] == list(range(result.steps))
    assert not result.network_only                    # the shipped best: with its memories

    # a network-only goal: the network-only episode of the offline run, said so in the result
    go_start, _, alone = memory_start(model)
    assert probe.set_param("sim", "student_start", go_start).successful
    probe.spin_for(0.3)
    _, handle, _ = _send(probe, "go", network_only=True)
    result, status = _result(probe, handle)
    assert (result.success, result.steps) == (alone.success, alone.steps), (result, alone)
    assert result.network_only

    # an unknown word: refused, with the reason
    _, handle, _ = _send(probe, "dance")
    result, status = _result(probe, handle, 10)
    assert status == GoalStatus.STATUS_ABORTED
    assert "unknown word 'dance'" in result.end_reason and not result.success

    # go, cancelled mid-way (the sim now stepping at 10 Hz, as a real robot would): a zero
    # twist at once, then no further commands
    system.stop("sim")
    # the new sim's loop matched before the goal, as the first one's: an answer sent before
    # its reader matched is lost (CI once saw 3 feedbacks and 1 step).  The reports of the
    # old sim are stale, so first the student's own count without it, then both ends anew.
    student, key, diag = contract.node_fqn("student"), "subscribers/student/cmd_vel", \
        probe.diagnostics()
    assert probe.spin_until(lambda: int(diag.get(student, {}).get(key, 0)) == 1, 30), diag
    diag.pop(contract.node_fqn("sim"), None)
    # sim2's poses on a reader made now: the probe may discover the new sim seconds after
    # the student does (seen under load: 2 s, the old sim's poses still last on an older reader)
    moved = probe.listen(PoseStamped, "/student/pose")
    system.start("sim2", node="sim", lockstep=False, rate_hz=10.0, seed=3, student_start=start,
                 log_every=0.0)
    probe.wait_matched(contract.merged(contract.loop_matched(), {"student": {key: 2}}))
    _, handle, feedback = _send(probe, "go", step_cap=200)
    assert probe.spin_until(lambda: len(feedback) >= 3, 30)
    cancel = handle.cancel_goal_async()
    assert probe.spin_until(cancel.done, 10)
    result, status = _result(probe, handle, 10)
    assert status == GoalStatus.STATUS_CANCELED, result
    # steps = the moves observed; the last commanded one may not have been seen yet
    assert result.end_reason == "canceled" and 2 <= result.steps < 200
    n, m = len(cmds), len(moved)
    probe.spin_for(1.5)
    # 15 poses at 10 Hz after the result: the last 5 from 1 s on (the last move applied by then)
    assert probe.spin_until(lambda: len(moved) >= m + 15, 30), (m, len(moved))
    after = [conv.twist_to_action(c) for c in cmds[n - 1:]]
    assert after and all(a is None for a in after), after       # only stops from now on
    still = [conv.pose_from_msg(p) for p in moved[-5:]]
    assert all(p == still[0] for p in still), still             # the robot stays put
    assert system.alive("sim2", "student")


def test_a_goal_whose_answers_the_sim_never_hears_counts_no_step_and_says_why(
        system, probe, weights):  # noqa: F811
    """The student's commands go where the sim does not listen (its ``cmd_vel`` remapped), as
    they do before the sim's reader has matched: the sim steps (here on its 10 Hz timer; in
    lock-step with a busy teacher alike) and the student's robot stands still under new
    stamps.  Those poses are no steps, however many (more than the step cap of 5 here): the
    goal is aborted once the robot has stood still for the movement time allowance (1.5 s),
    0 steps, the reason naming cmd_vel, and the student warns that it waits for the sim to
    hear its commands (before, each pose counted and the goal ended at its cap as a failed
    episode of the robot's own)."""
    from action_msgs.msg import GoalStatus
    from geometry_msgs.msg import PoseStamped

    from mirrorbot_ros import conv

    poses = probe.listen(PoseStamped, "/student/pose")
    system.start("student", mode="perform", weights=str(weights), publish_activations=False,
                 movement_time_allowance=1.5, remap={"cmd_vel": "cmd_vel_unheard"})
    system.start("sim", lockstep=False, rate_hz=10.0, seed=3, log_every=0.0)
    probe.wait_matched({"sim": {"subscribers/student/pose": 2},              # student, probe
                        "student": {"publishers/student/pose": 1}})
    _, handle, feedback = _send(probe, "go", step_cap=5)
    fut = handle.get_result_async()
    assert probe.spin_until(fut.done, 60, system), (len(feedback), len(poses), system.report())
    result, status = fut.result().result, fut.result().status
    assert status == GoalStatus.STATUS_ABORTED, result
    assert (result.success, result.steps) == (False, 0), result
    assert result.end_reason.startswith("no answer applied") and "cmd_vel" in result.end_reason
    assert len(feedback) >= 10 and all(f.step == 0 for f in feedback), len(feedback)
    still = re.search(r"stood still for ([0-9.]+) s", result.end_reason)
    assert still and 1.5 <= float(still.group(1)) < 5.0, result.end_reason
    # the sim went on stepping: new stamps, the robot where it was
    assert len({conv.stamp_to_ns(p.header.stamp) for p in poses}) >= 10, len(poses)
    assert len({conv.pose_from_msg(p) for p in poses}) == 1
    assert "waiting for the sim to hear /student/cmd_vel_unheard" in system.log("student")
    assert system.alive("student", "sim")


def test_recognise_and_save_services(system, probe, weights, tmp_path):  # noqa: F811
    from std_srvs.srv import Trigger

    from mirrorbot_interfaces.srv import Recognise
    from mirrorbot_student.models import load_model

    out = tmp_path / "saved.npz"
    system.start("student", mode="recognise", weights=str(weights), out=str(out),
                 publish_activations=False)
    r = probe.call(Recognise, "/student/recognise", Recognise.Request(last_n=0), 30)
    assert not r.success and "no teacher step" in r.message      # nothing watched yet
    from visualization_msgs.msg import Marker
    # listening before the teacher starts, and waiting for its words too: a reader matched
    # late missed every word once (the recognition answers had arrived, the words not)
    recog = probe.listen(Marker, "/student/recognition")
    truth = probe.listen(Marker, "/teacher/behaviour")
    system.start("sim", lockstep=True, seed=2, log_every=0.0)
    system.start("teacher")
    system.start("language", seed=2)
    assert probe.spin_until(lambda: len(recog) >= 60 and len(truth) >= 40, 90, system), (
        system.report())
    r = probe.call(Recognise, "/student/recognise", Recognise.Request(last_n=10))
    assert r.success and r.steps == 10 and r.word in ("go", "pick", "lift"), r
    assert 0.0 <= r.confidence <= 1.0
    recent = [m.text for m in truth[-40:]]
    assert r.word in recent                                        # a behaviour just watched
    s = probe.call(Trigger, "/student/save", Trigger.Request())
    assert s.success and s.message == str(out), s.message
    model = load_model(out)                                        # evaluate loads it
    assert model.n_steps_seen_ == load_model(weights).n_steps_seen_
    res = system.run("evaluate", "--weights", str(out), "--episodes", "2", "--seed", "3",
                     timeout=300)
    assert res.returncode == 0, res.stderr
    assert system.stop("student", signal.SIGTERM) == 0


def test_a_failed_save_keeps_the_student_serving_and_the_old_file(system, probe, weights,
                                                                  tmp_path):  # noqa: F811
    """The folder of ``out`` vanishes under a running student: /student/save says why, the
    node lives on, a bad new ``out`` is refused, a good one saves."""
    import shutil

    from std_srvs.srv import Trigger

    from mirrorbot_student.models import load_model

    folder = tmp_path / "weights"
    out = folder / "w.npz"
    system.start("student", mode="recognise", weights=str(weights), out=str(out),
                 publish_activations=False)
    # a fresh client: its first request (or answer) can be lost before the server matched
    # it, so it is sent again (a second save of the same weights is harmless)
    s = probe.call(Trigger, "/student/save", Trigger.Request(), 30, resend=5.0)
    assert s.success and s.message == str(out), s.message
    shutil.rmtree(folder)
    folder.write_text("a file where the folder was")
    s = probe.call(Trigger, "/student/save", Trigger.Request())
    assert not s.success and s.message.startswith(f"could not save {out}: "), s.message
    assert folder.read_text() == "a file where the folder was"
    r = probe.set_param("student", "out", str(folder / "other.npz"))
    assert not r.successful and "cannot write there" in r.reason, r.reason
    good = tmp_path / "good" / "w.npz"
    assert probe.set_param("student", "out", str(good)).successful
    s = probe.call(Trigger, "/student/save", Trigger.Request())
    assert s.success and s.message == str(good), s.message
    assert load_model(good).n_steps_seen_ == load_model(weights).n_steps_seen_
    assert system.alive("student")
    assert system.stop("student", signal.SIGTERM) == 0
