# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Message <-> array conversions shared by every node, the bag reader/writer and the tests.

One module owns the mapping between the ROS messages of the topic contract
(docs/DESIGN.md) and the core's plain values, so the nodes stay thin and a
bag replayed offline decodes exactly as the live system did.

* action <-> ``geometry_msgs/TwistStamped``: forward = +linear.x, backward =
  -linear.x, turn left = +angular.z, turn right = -angular.z; the magnitudes
  are one step per period (``STEP_LENGTH * rate_hz`` m/s, ``TURN_DEG * rate_hz``
  deg/s); an all-zero twist means "stop / no action" (``None``).
* world pose ``(X, Y, theta)`` <-> ``geometry_msgs/PoseStamped`` in frame
  ``arena`` with the yaw in the quaternion (rotation about +Z).
* stamps <-> integer nanoseconds (the exact pairing key of the topic contract).
* an activation array ``(rows, cols)`` -> ``sensor_msgs/Image`` (mono8).
* the arena, robots and target -> ``visualization_msgs/MarkerArray``.

The decoders (``*_from_msg``) only read attributes, so they work on rclpy
messages and on the objects ``rosbags`` / ``mcap-ros2`` deserialise alike.
The encoders import the ROS message classes lazily: importing this module
costs nothing on a machine used only for the core.
"""
from __future__ import annotations

import math

from mirrorbot_ros.contract import MARKER_NS
from mirrorbot_sim.arena import validate_pose
from mirrorbot_sim.frame import (
    ACTION_NAMES, BACKWARD, FORWARD, HALF, N_ACTIONS, ROBOT_RADIUS, STEP_LENGTH,
    TABLE_HALF_WIDTH, TARGET_XY, TURN_DEG, TURN_LEFT, TURN_RIGHT,
)

#: The world frame every pose is published in.
FRAME_ID = "arena"
#: Default simulation / command rate (Hz): one discrete step per period.
DEFAULT_RATE_HZ = 10.0
#: Components of a twist smaller than this are "zero" (float noise of a bag round trip).
ZERO_TOL = 1e-9

_NS = 1_000_000_000


# ---------------------------------------------------------------- stamps
def stamp_to_ns(stamp):
    """``builtin_interfaces/Time`` (anything with ``sec`` and ``nanosec``) -> int nanoseconds."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def ns_to_stamp(ns):
    """Int nanoseconds -> ``builtin_interfaces/Time``."""
    from builtin_interfaces.msg import Time

    ns = int(ns)
    if ns < 0:
        raise ValueError(f"a stamp must be >= 0 ns, got {ns}")
    return Time(sec=ns // _NS, nanosec=ns % _NS)


def step_to_ns(step, rate_hz=DEFAULT_RATE_HZ):
    """Sim time of step ``step`` in nanoseconds (step k happens at ``k / rate_hz`` s)."""
    if rate_hz <= 0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
    return int(round(int(step) * _NS / float(rate_hz)))


# ---------------------------------------------------------------- actions
def action_to_values(action, rate_hz=DEFAULT_RATE_HZ):
    """Discrete action -> ``(linear_x, angular_z)`` of the twist.

    Parameters
    ----------
    action : int or None
        0 forward, 1 backward, 2 turn right, 3 turn left; ``None`` = stop.
    rate_hz : float
        Steps per second: the velocity that covers one step per period.

    Returns
    -------
    (float, float)
        ``linear.x`` (m/s) and ``angular.z`` (rad/s).
    """
    if action is None:
        return 0.0, 0.0
    if (
        isinstance(action, bool)
        or not isinstance(action, int)
        and not hasattr(action, "__index__")
    ):
        raise ValueError(f"action must be an integer 0..3 {ACTION_NAMES} or None, got {action!r}")
    action = int(action)
    if not 0 <= action < N_ACTIONS:
        raise ValueError(f"unknown action {action!r}: expected 0..3 {ACTION_NAMES} or None")
    v = STEP_LENGTH * float(rate_hz)
    w = math.radians(TURN_DEG) * float(rate_hz)
    return {FORWARD: (v, 0.0), BACKWARD: (-v, 0.0),
            TURN_LEFT: (0.0, w), TURN_RIGHT: (0.0, -w)}[action]


def action_from_values(linear_x, angular_z):
    """``(linear_x, angular_z)`` -> discrete action, or ``None`` for an all-zero (stop) twist.

    Only the signs matter (any rate decodes), but a twist must say one thing.

    Raises
    ------
    ValueError
        If a component is not finite, or both are non-zero (an ambiguous command).
    """
    lx, az = float(linear_x), float(angular_z)
    if not (math.isfinite(lx) and math.isfinite(az)):
        raise ValueError(f"twist must be finite, got linear.x={lx}, angular.z={az}")
    moving, turning = abs(lx) > ZERO_TOL, abs(az) > ZERO_TOL
    if moving and turning:
        raise ValueError(
            f"ambiguous twist: linear.x={lx} and angular.z={az} are both non-zero; "
            "a MirrorBot command is one discrete action (move OR turn)")
    if moving:
        return FORWARD if lx > 0 else BACKWARD
    if turning:
        return TURN_LEFT if az > 0 else TURN_RIGHT
    return None


def action_to_twist(action, stamp, rate_hz=DEFAULT_RATE_HZ, frame_id=FRAME_ID):
    """Discrete action (or ``None`` = stop) -> ``geometry_msgs/TwistStamped``.

    ``stamp`` is a ``builtin_interfaces/Time`` or int nanoseconds; per the
    contract it is the stamp of the pose this command answers.
    """
    from geometry_msgs.msg import TwistStamped

    lx, az = action_to_values(action, rate_hz)
    msg = TwistStamped()
    msg.header.stamp = ns_to_stamp(stamp) if isinstance(stamp, int) else stamp
    msg.header.frame_id = frame_id
    msg.twist.linear.x = lx
    msg.twist.angular.z = az
    return msg


def twist_to_action(msg):
    """``geometry_msgs/TwistStamped`` (or bare ``Twist``) -> action int or ``None`` (stop).

    Raises
    ------
    ValueError
        Non-finite components, or components other than linear.x / angular.z set,
        or both of those non-zero.
    """
    t = getattr(msg, "twist", msg)
    others = (t.linear.y, t.linear.z, t.angular.x, t.angular.y)
    if any(not math.isfinite(float(v)) or abs(float(v)) > ZERO_TOL for v in others):
        raise ValueError(
            f"twist may only set linear.x and angular.z, got linear=({t.linear.x}, "
            f"{t.linear.y}, {t.linear.z}) angular=({t.angular.x}, {t.angular.y}, {t.angular.z})")
    return action_from_values(t.linear.x, t.angular.z)


# ---------------------------------------------------------------- poses
def yaw_to_quaternion(yaw):
    """Heading (rad about +Z) -> quaternion ``(x, y, z, w)``."""
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def quaternion_to_yaw(x, y, z, w):
    """Quaternion ``(x, y, z, w)`` -> yaw in ``[-pi, pi]`` (the rotation about +Z)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pose_to_msg(pose, stamp, frame_id=FRAME_ID):
    """World pose ``(X, Y, theta)`` -> ``geometry_msgs/PoseStamped`` (yaw in the quaternion)."""
    from geometry_msgs.msg import PoseStamped

    X, Y, theta = (float(v) for v in pose)
    msg = PoseStamped()
    msg.header.stamp = ns_to_stamp(stamp) if isinstance(stamp, int) else stamp
    msg.header.frame_id = frame_id
    msg.pose.position.x = X
    msg.pose.position.y = Y
    qx, qy, qz, qw = yaw_to_quaternion(theta)
    msg.pose.orientation.x = qx
    msg.pose.orientation.y = qy
    msg.pose.orientation.z = qz
    msg.pose.orientation.w = qw
    return msg


def pose_from_msg(msg, check_arena=True):
    """``geometry_msgs/PoseStamped`` (or bare ``Pose``) -> world pose ``(X, Y, theta)``.

    Raises
    ------
    ValueError
        A non-finite value, a zero quaternion, or (``check_arena``) a robot centre
        outside the arena: such a pose must never reach the model.
    """
    p = getattr(msg, "pose", msg)
    q = p.orientation
    vals = (p.position.x, p.position.y, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(float(v)) for v in vals):
        raise ValueError(f"pose has a non-finite value: position=({p.position.x}, "
                         f"{p.position.y}), orientation=({q.x}, {q.y}, {q.z}, {q.w})")
    if q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w < 1e-12:
        raise ValueError("pose orientation is the zero quaternion (no heading)")
    pose = (float(p.position.x), float(p.position.y),
            quaternion_to_yaw(float(q.x), float(q.y), float(q.z), float(q.w)))
    return validate_pose(pose) if check_arena else pose


# ---------------------------------------------------------------- images
def activation_to_image(activation, stamp, frame_id="student"):
    """Activation map -> ``sensor_msgs/Image`` (mono8, max-normalised: 255 = strongest unit).

    Parameters
    ----------
    activation : array_like, shape (rows, cols)
        Non-negative activations of a hidden area laid out on its grid.
    stamp : builtin_interfaces/Time or int
        Usually the stamp of the pose that caused the activation.
    """
    import numpy as np
    from sensor_msgs.msg import Image

    a = np.asarray(activation, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(f"activation must be a 2-D (rows, cols) map, got shape {a.shape}")
    a = np.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)
    a = a - min(0.0, float(a.min(initial=0.0)))
    top = float(a.max(initial=0.0))
    img = (a / top * 255.0 if top > 0 else a).round().clip(0, 255).astype(np.uint8)
    msg = Image()
    msg.header.stamp = ns_to_stamp(stamp) if isinstance(stamp, int) else stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(img.shape[0]), int(img.shape[1])
    msg.encoding = "mono8"
    msg.is_bigendian = 0
    msg.step = int(img.shape[1])
    msg.data = img.tobytes()
    return msg


def image_to_array(msg):
    """``sensor_msgs/Image`` (mono8) -> uint8 array, shape (height, width)."""
    import numpy as np

    if msg.encoding != "mono8":
        raise ValueError(f"expected a mono8 image, got encoding {msg.encoding!r}")
    buf = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    return buf.reshape(msg.height, msg.step)[:, :msg.width].copy()


# ---------------------------------------------------------------- markers
def behaviour_marker(word, stamp, pose=None, frame_id=FRAME_ID, injected=False):
    """The ``/teacher/behaviour`` marker: TEXT_VIEW_FACING with ``text = word`` above the robot.

    ``injected``: the step is an injected recovery perturbation (``ns``, ``MARKER_NS``).
    """
    from visualization_msgs.msg import Marker

    m = Marker()
    m.header.stamp = ns_to_stamp(stamp) if isinstance(stamp, int) else stamp
    m.header.frame_id = frame_id
    m.ns = MARKER_NS["injected" if injected else "demonstrated"]
    m.id = 0
    m.type = Marker.TEXT_VIEW_FACING
    m.action = Marker.ADD
    X, Y = (pose[0], pose[1]) if pose is not None else (0.0, 0.0)
    m.pose.position.x, m.pose.position.y, m.pose.position.z = float(X), float(Y), 0.3
    m.pose.orientation.w = 1.0
    m.scale.z = 0.15
    m.color.r = m.color.g = m.color.b = m.color.a = 1.0
    m.text = str(word)
    return m


def marker_injected(msg):
    """Whether a ``/teacher/behaviour`` marker marks an injected recovery perturbation.

    Such a step is the teacher's motion but not its demonstration (``MARKER_NS``), so the
    student pairs it and does not learn it.
    """
    return msg.ns == MARKER_NS["injected"]


def marker_word(msg):
    """Word carried by a ``/teacher/behaviour`` marker (its ``text``)."""
    return str(msg.text)


def _colour(m, r, g, b, a=1.0):
    m.color.r, m.color.g, m.color.b, m.color.a = float(r), float(g), float(b), float(a)


def arena_markers(teacher_pose=None, student_pose=None, stamp=0, frame_id=FRAME_ID,
                  robots=None):
    """``visualization_msgs/MarkerArray``: the walls, the table and the robots (with headings).

    Poses are world ``(X, Y, theta)``; a robot whose pose is ``None`` is left out.
    ``robots``: ``{namespace: pose}`` of any number of robots instead of the two (the first
    is drawn as the teacher, blue; the others green), marker ``ns`` = the robot's name.
    Ids are fixed per part so a viewer replaces rather than accumulates them.
    """
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray

    st = ns_to_stamp(stamp) if isinstance(stamp, int) else stamp
    out = MarkerArray()

    def new(ns, mid, mtype):
        m = Marker()
        m.header.stamp = st
        m.header.frame_id = frame_id
        m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
        m.pose.orientation.w = 1.0
        out.markers.append(m)
        return m

    walls = new("arena", 0, Marker.LINE_STRIP)
    walls.scale.x = 0.02
    _colour(walls, 0.8, 0.8, 0.8)
    for x, y in ((-HALF, -HALF), (HALF, -HALF), (HALF, HALF), (-HALF, HALF), (-HALF, -HALF)):
        walls.points.append(Point(x=x, y=y, z=0.0))

    table = new("arena", 1, Marker.CUBE)
    table.pose.position.x, table.pose.position.y = TARGET_XY[0], TARGET_XY[1] - 0.025
    table.pose.position.z = 0.05
    table.scale.x, table.scale.y, table.scale.z = 2 * TABLE_HALF_WIDTH, 0.05, 0.1
    _colour(table, 0.9, 0.6, 0.1)

    if robots is None:
        robots = {"teacher": teacher_pose, "student": student_pose}
    for i, (name, pose) in enumerate(robots.items()):
        rgb = (0.2, 0.4, 1.0) if i == 0 else (0.2, 0.8, 0.3)
        if pose is None:
            continue
        X, Y, th = (float(v) for v in pose)
        body = new(name, 10 + 2 * i, Marker.CYLINDER)
        body.pose.position.x, body.pose.position.y, body.pose.position.z = X, Y, 0.05
        body.scale.x = body.scale.y = 2 * ROBOT_RADIUS
        body.scale.z = 0.1
        _colour(body, *rgb)
        head = new(name, 11 + 2 * i, Marker.ARROW)
        head.pose.position.x, head.pose.position.y, head.pose.position.z = X, Y, 0.11
        qx, qy, qz, qw = yaw_to_quaternion(th)
        head.pose.orientation.x, head.pose.orientation.y = qx, qy
        head.pose.orientation.z, head.pose.orientation.w = qz, qw
        head.scale.x, head.scale.y, head.scale.z = 1.5 * ROBOT_RADIUS, 0.03, 0.03
        _colour(head, 1.0, 1.0, 1.0)
    return out


def target_pose():
    """World pose of the target object (the table at the middle of the front wall), facing in."""
    return TARGET_XY[0], TARGET_XY[1], -math.pi / 2
