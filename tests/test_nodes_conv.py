"""Message conversions (rosconv) and node helpers, without DDS."""
import math

import numpy as np
import pytest

from mirrorbot_sim.frame import (
    BACKWARD, FORWARD, LIMIT, STEP_LENGTH, TURN_DEG, TURN_LEFT, TURN_RIGHT
)
from mirrorbot_ros import conv as rosconv


@pytest.mark.parametrize("action", [FORWARD, BACKWARD, TURN_RIGHT, TURN_LEFT, None])
def test_action_twist_round_trip(action):
    msg = rosconv.action_to_twist(action, 123_456_789, rate_hz=10.0)
    assert rosconv.stamp_to_ns(msg.header.stamp) == 123_456_789
    assert msg.header.frame_id == "arena"
    assert rosconv.twist_to_action(msg) == action


def test_twist_signs_and_magnitudes_follow_the_contract():
    fwd = rosconv.action_to_twist(FORWARD, 0, rate_hz=20.0).twist
    assert fwd.linear.x == pytest.approx(STEP_LENGTH * 20.0) and fwd.angular.z == 0.0
    assert rosconv.action_to_twist(BACKWARD, 0).twist.linear.x < 0
    left = rosconv.action_to_twist(TURN_LEFT, 0, rate_hz=10.0).twist
    assert left.angular.z == pytest.approx(math.radians(TURN_DEG) * 10.0)
    assert rosconv.action_to_twist(TURN_RIGHT, 0).twist.angular.z < 0
    # any rate decodes: only the signs matter
    assert rosconv.action_from_values(0.01, 0.0) == FORWARD
    assert rosconv.action_from_values(0.0, -3.0) == TURN_RIGHT


@pytest.mark.parametrize("lx, az", [(math.nan, 0.0), (0.0, math.inf), (1.0, 1.0)])
def test_garbage_twists_are_rejected(lx, az):
    with pytest.raises(ValueError):
        rosconv.action_from_values(lx, az)


def test_twist_with_other_components_is_rejected():
    msg = rosconv.action_to_twist(FORWARD, 0)
    msg.twist.linear.y = 0.5
    with pytest.raises(ValueError, match="linear.x and angular.z"):
        rosconv.twist_to_action(msg)


@pytest.mark.parametrize("action", [4, -1, 1.0, "forward", True])
def test_bad_actions_are_rejected(action):
    with pytest.raises(ValueError):
        rosconv.action_to_values(action)


def test_pose_round_trip_with_yaw_in_quaternion():
    rng = np.random.default_rng(0)
    for _ in range(50):
        pose = (
            rng.uniform(-LIMIT, LIMIT), rng.uniform(-LIMIT, LIMIT), rng.uniform(-math.pi, math.pi)
        )
        msg = rosconv.pose_to_msg(pose, rosconv.step_to_ns(7))
        assert msg.header.frame_id == "arena"
        q = msg.pose.orientation
        assert q.x == 0.0 and q.y == 0.0
        assert q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 == pytest.approx(1.0)
        X, Y, th = rosconv.pose_from_msg(msg)
        assert (X, Y) == (pose[0], pose[1])
        assert math.isclose(math.remainder(th - pose[2], 2 * math.pi), 0.0, abs_tol=1e-12)


def test_bad_poses_never_pass():
    msg = rosconv.pose_to_msg((0.0, 0.0, 0.0), 0)
    msg.pose.position.x = math.nan
    with pytest.raises(ValueError, match="non-finite"):
        rosconv.pose_from_msg(msg)
    msg = rosconv.pose_to_msg((0.0, 0.0, 0.0), 0)
    msg.pose.position.y = 5.0
    with pytest.raises(ValueError, match="outside the arena"):
        rosconv.pose_from_msg(msg)
    msg = rosconv.pose_to_msg((0.0, 0.0, 0.0), 0)
    msg.pose.orientation.w = 0.0
    with pytest.raises(ValueError, match="zero quaternion"):
        rosconv.pose_from_msg(msg)


def test_stamps_are_exact_integers():
    for k in (0, 1, 7, 123_457, 5_000_000):
        ns = rosconv.step_to_ns(k, 10.0)
        assert ns == k * 100_000_000
        assert rosconv.stamp_to_ns(rosconv.ns_to_stamp(ns)) == ns
    with pytest.raises(ValueError):
        rosconv.ns_to_stamp(-1)


def test_activation_image_is_max_normalised_mono8():
    a = np.zeros((16, 48))
    a[3, 5] = 2.0
    a[10, 40] = 1.0
    msg = rosconv.activation_to_image(a, 0)
    assert (msg.height, msg.width, msg.encoding, msg.step) == (16, 48, "mono8", 48)
    img = rosconv.image_to_array(msg)
    assert img[3, 5] == 255 and img[10, 40] == 128 and img.sum() == 255 + 128
    with pytest.raises(ValueError, match="2-D"):
        rosconv.activation_to_image(np.zeros(10), 0)


def test_markers_hold_walls_table_and_both_robots():
    arr = rosconv.arena_markers((0.1, 0.2, 0.3), (-0.5, 0.4, 1.0), 5)
    ns = [m.ns for m in arr.markers]
    assert ns.count("arena") == 2 and ns.count("teacher") == 2 and ns.count("student") == 2
    assert len({(m.ns, m.id) for m in arr.markers}) == len(arr.markers)   # unique ids
    body = next(m for m in arr.markers if m.ns == "student" and m.type == m.CYLINDER)
    assert (body.pose.position.x, body.pose.position.y) == (-0.5, 0.4)
    assert len(rosconv.arena_markers(None, None).markers) == 2
    mk = rosconv.behaviour_marker("pick", 42)
    assert rosconv.marker_word(mk) == "pick" and rosconv.stamp_to_ns(mk.header.stamp) == 42


def test_step_events_match_the_arena():
    from mirrorbot_sim.arena import Arena
    from mirrorbot_sim.arena import step_events

    arena = Arena()
    rng = np.random.default_rng(3)
    pose = arena.reset(seed=3)
    for _ in range(300):
        action = int(rng.integers(4))
        prev = pose
        pose, ev = arena.step(action)
        assert step_events(prev, action, pose) == ev


def test_step_explains_the_arenas_steps_through_a_message_and_not_a_teleport():
    """``step_explains``: every step of the arena (moves, turns, moves blocked by a wall) and
    a stay, seen through a pose message, is explained by its answer; a teleport, or the
    answer to a pose the robot had left, is not."""
    from mirrorbot_sim.arena import Arena, random_pose, step_explains

    arena, rng = Arena(), np.random.default_rng(5)
    pose, blocked = arena.reset(seed=5), 0
    for _ in range(400):
        action = int(rng.integers(4))
        prev = pose
        pose, ev = arena.step(action)
        heard = rosconv.pose_from_msg(rosconv.pose_to_msg(pose, 0))   # via a quaternion
        blocked += ev.collision
        assert step_explains(prev, action, heard)
        assert step_explains(prev, None, prev) and step_explains(prev, action, prev)
        if max(abs(a - b) for a, b in zip(prev, pose)) > 1e-3:   # it moved: no stay
            assert not step_explains(prev, None, heard)
    assert blocked > 0                                  # walls were met on the way
    elsewhere = random_pose(rng)
    assert not step_explains(pose, 0, elsewhere) and not step_explains(pose, None, elsewhere)
    turned = (pose[0], pose[1], pose[2] + 0.1)
    assert not step_explains(pose, None, turned)


def test_sim_start_pose_parsing():
    from mirrorbot_ros.sim_node import parse_start

    assert parse_start(None, "student_start") is None
    assert parse_start([], "student_start") is None
    X, Y, th = parse_start([0.3, 0.0, 0.0], "student_start")     # near the table, facing it
    assert (X, Y) == pytest.approx((0.0, 0.7)) and th == pytest.approx(math.pi / 2)
    with pytest.raises(ValueError, match="outside the arena"):
        parse_start([3.0, 0.0, 0.0], "student_start")
    with pytest.raises(ValueError, match=r"\[x, y, phi\]"):
        parse_start([1.0, 2.0], "student_start")


@pytest.mark.parametrize("module", ["mirrorbot_ros.sim_node", "mirrorbot_ros.teacher_node",
                                    "mirrorbot_ros.language_node",
                                    "mirrorbot_ros.student_node"])
def test_help_lists_every_parameter_without_starting_ros(module, capsys):
    import importlib

    mod = importlib.import_module(module)
    assert mod.main(["--help"]) == 0
    out = capsys.readouterr().out
    for p in mod.PARAMS:
        assert p.name in out and p.description.split()[0] in out
    assert mod.main(["bogus"]) == 2


class _Answer:
    def __init__(self, answered):
        self.answered = answered

    def done(self):
        return self.answered

    def result(self):
        class R:
            results = ["set"]
        return R()


def _probe_whose_service_answers(answers):
    """A Probe on a stand-in node: the parameter service is "ready" and answers the
    requests whose entry in ``answers`` is True (a lost request: False)."""
    from mirrorbot_ros.processes import Probe

    sent = []

    class Client:
        def service_is_ready(self):
            return True

        def call_async(self, request):
            sent.append(request)
            return _Answer(answers[len(sent) - 1] if len(sent) <= len(answers) else False)

    class Node:
        def create_client(self, *args):
            return Client()

    class Executor:
        def spin_once(self, timeout_sec=None):
            pass

    probe = Probe.__new__(Probe)
    probe.node, probe.ex, probe._clients = Node(), Executor(), {}
    return probe, sent


def test_set_param_sends_its_request_again_until_one_is_answered():
    # across a lossy link a service is "ready" in the graph before it matched the request
    # writer; the request sent then is lost, and waiting for its answer never ends
    probe, sent = _probe_whose_service_answers([False, False, True])
    assert probe.set_param("sim", "student_start", [0.5, 0.0, 0.0], timeout=5.0,
                           resend=0.05) == "set"
    assert len(sent) == 3
    probe, sent = _probe_whose_service_answers([])
    with pytest.raises(RuntimeError, match="set_parameters did not answer in 0.3 s"):
        probe.set_param("sim", "seed", 1, timeout=0.3, resend=0.1)
    assert 3 <= len(sent) <= 4
