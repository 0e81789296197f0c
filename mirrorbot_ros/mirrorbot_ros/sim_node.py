# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The ``sim`` node: the arena with a teacher robot and any number of student robots.

Messages in, :class:`mirrorbot_sim.stepper.Stepper` (when to step: timer or lock-step,
the rule is in its docstring) and one :class:`mirrorbot_sim.arena.Arena` per robot,
messages out.  The ``robots`` parameter names one namespace per robot (default
``[teacher, student]``); for each robot ``R`` the sim

* subscribes ``R/cmd_vel`` (``TwistStamped``);
* publishes ``R/pose`` (``PoseStamped``, frame ``arena``, stamp = sim time of step k);
* serves ``R/reset`` (``std_srvs/Trigger``): the robot to a random pose;

and publishes ``/clock``, ``/arena/target`` (latched) and ``/arena/markers`` (latched, at
most ``markers_hz``).  The robots' names are relative, so remapping the sim's namespace
moves the whole arena.  Parameter ``<key>_start`` (key = ``R`` with ``/`` as ``_``) sets a
robot's start pose, and moves it there when set at run time; ``wait_for_<key>`` says whether
lock-step waits for it.

Its timers run on the steady clock, so ``use_sim_time:=true`` (the node's clock then
follows the ``/clock`` it publishes itself) never stalls it.  A command that cannot be
decoded counts as "stay" (a throttled warning with a count).
"""
from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from mirrorbot_ros import conv
from mirrorbot_ros.contract import NODE_NS
from mirrorbot_ros.health import Health
from mirrorbot_ros.rosutil import (
    CLOCK_QOS, CONTROL_QOS, LATCHED_QOS, MAX_HZ, MAX_SECONDS, STEP_QOS, Param, declare_params,
    param_callback, robot_ns, run_node, steady_timer,
)
from mirrorbot_sim.arena import Arena, random_pose, validate_pose
from mirrorbot_sim.frame import perceived_to_world
from mirrorbot_sim.stepper import WAIT_CHOICES, Stepper

PROG = "mirrorbot sim"
SUMMARY = ("The arena simulator: teacher and student robots, their poses, /clock, the target "
           "and the markers.")
PARAMS = (
    Param("rate_hz", 10.0, "steps per second in timer mode; sim time advances 1/rate_hz per "
          "step in both modes and the twist magnitudes are one step per 1/rate_hz",
          read_only=True, low=0.0, low_open=True, high=MAX_HZ),
    Param("lockstep", False, "advance as soon as every commanded robot answered the current "
          "pose stamp instead of on a timer", read_only=True),
    Param("max_real_time_factor", 0.0, "lock-step: at most this many sim seconds per wall "
          "second (at most max_real_time_factor * rate_hz steps/s); 0 = as fast as the robots "
          "answer. A cap keeps a fast loop from sending faster than a slow link carries",
          read_only=True, low=0.0, high=MAX_HZ),
    Param("answer_timeout", 0.25, "lock-step: seconds to wait for an answer before the poses "
          "are re-published", read_only=True, low=0.0, low_open=True, high=MAX_SECONDS),
    Param("robots", ["teacher", "student"], "the robots, one namespace each (teacher, s2, "
          "lab/s7: relative to the sim's namespace; /x: absolute), the teacher first; robot R "
          "gets R/pose, R/cmd_vel, R/reset and the parameters <key>_start and wait_for_<key> "
          "(key = R with / as _)", read_only=True),
    Param("seed", 0, "seed of the random start poses (and of later resets)", read_only=True,
          low=0),
    Param("markers_hz", 10.0, "maximum rate of /arena/markers (wall clock); 0 = only at start",
          low=0.0, high=MAX_HZ),
    Param("log_every", 10.0, "seconds between progress log lines (steps, steps/s); 0 = never",
          low=0.0, high=MAX_SECONDS),
)
#: The parameters every robot gets, ``<robot>`` = its key (``s2``, ``lab_s7``).
ROBOT_PARAMS = (
    Param("wait_for_<robot>", "auto", "lock-step: wait for the robot's cmd_vel answers; auto = "
          "whenever something publishes its cmd_vel or its last answer is less than "
          "answer_timeout old", choices=WAIT_CHOICES),
    Param("<robot>_start", None, "the robot's start pose [x, y, phi] in the perceptual frame "
          "(m from the front wall, m lateral + right, degrees, 0 = facing the table); unset = "
          "random from seed; setting it at run time moves the robot there", dynamic=True),
)


def robot_key(ns):
    """A robot's parameter key: its namespace with ``/`` as ``_`` (``lab/s7`` -> ``lab_s7``)."""
    return robot_ns(ns).strip("/").replace("/", "_")


def robot_params(key):
    """The :data:`ROBOT_PARAMS` of the robot with key ``key``."""
    return tuple(replace(p, name=p.name.replace("<robot>", key)) for p in ROBOT_PARAMS)


def parse_robots(value):
    """The ``robots`` parameter: ``{key: relative namespace}`` in order.

    Raises ValueError: empty, a name that is no ROS name, or two robots with one key.
    """
    if not value or not all(isinstance(v, str) for v in value):
        raise ValueError(f"parameter robots={value!r} is not valid: expected a list of robot "
                         "namespaces such as ['teacher', 'student']")
    robots = {}
    for ns in value:
        key = robot_key(ns)
        if key in robots:
            raise ValueError(f"parameter robots={list(value)!r} is not valid: {ns!r} and "
                             f"{robots[key]!r} are one robot (key {key!r})")
        # relative unless given absolute: ROS name semantics
        robots[key] = ns.strip().rstrip("/")
    return robots


def parse_start(value, name):
    """``[x, y, phi]`` perceptual -> world pose ``(X, Y, theta)``; ``None``/[] -> ``None``.

    Raises ValueError: not three finite numbers, or a pose outside the arena.
    """
    if value is None or (hasattr(value, "__len__") and len(value) == 0):
        return None
    try:
        x, y, phi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be [x, y, phi] (m, m, degrees), got {value!r}") from None
    X, Y, theta = perceived_to_world(x, y, phi)
    return validate_pose((float(X), float(Y), float(theta)), name=name)


def fmt(pose):
    return f"(X={pose[0]:.2f}, Y={pose[1]:.2f}, theta={math.degrees(pose[2]):.0f} deg)"


class SimNode(Node):
    """The arena's node (see the module docstring)."""

    def __init__(self):
        super().__init__("sim", namespace=NODE_NS["sim"])
        p = declare_params(self, PARAMS)
        self.robots = parse_robots(p["robots"])     # key -> namespace (relative)
        self.params = PARAMS + sum((robot_params(k) for k in self.robots), ())
        p.update(declare_params(self, self.params[len(PARAMS):]))
        self.rate_hz = float(p["rate_hz"])
        self.stepper = Stepper(tuple(self.robots), p["lockstep"], self.rate_hz,
                               p["answer_timeout"], {r: p[f"wait_for_{r}"] for r in self.robots},
                               p["max_real_time_factor"])
        self.markers_period = 1.0 / p["markers_hz"] if p["markers_hz"] > 0 else math.inf
        self.log_every = float(p["log_every"])
        self.rng = np.random.default_rng(int(p["seed"]))
        self.arenas = {r: Arena() for r in self.robots}
        for r in self.robots:
            start = parse_start(p[f"{r}_start"], f"{r}_start")
            self.arenas[r].reset(pose=start if start is not None else random_pose(self.rng))
        self.collisions = {r: 0 for r in self.robots}
        self.markers_at = -math.inf
        self.log_at, self.log_k = time.monotonic(), 0
        self.health = Health(self)        # /diagnostics; warnings per cause with a count
        self.warnings = self.health.log
        self._make_interfaces()
        self.add_on_set_parameters_callback(param_callback(self.params, self._apply,
                                                           self._check))
        self.target_pub.publish(conv.pose_to_msg(conv.target_pose(), 0))
        self.release_timer = None           # lock-step, capped: fires when a held step is due
        self.in_loop_logged = set()
        if self.stepper.lockstep:
            steady_timer(self, self.stepper.timeout / 2, self.on_watchdog)
            if self.stepper.min_gap > 0:
                self.release_timer = steady_timer(self, self.stepper.min_gap, self.on_release)
                self.release_timer.cancel()
        steady_timer(self, 1.0 / self.rate_hz, self.on_tick)
        self.publish_step()
        mode = "lock-step" if self.stepper.lockstep else f"timer {self.rate_hz:g} Hz"
        if self.release_timer is not None:
            mode += f" (at most {1.0 / self.stepper.min_gap:g} steps/s)"
        self.get_logger().info(f"arena ready: {mode}, " + ", ".join(
            f"{self.robots[r]} at {fmt(a.pose_)}" for r, a in self.arenas.items()))

    def _make_interfaces(self):
        """Create each robot's pose, cmd_vel and reset, and the arena's global topics.

        The robots' names are relative, so the sim's namespace moves them all.
        """
        self.pose_pub = {r: self.create_publisher(PoseStamped, f"{ns}/pose", STEP_QOS)
                         for r, ns in self.robots.items()}
        self.cmd_topic = {r: self.resolve_topic_name(f"{ns}/cmd_vel")
                          for r, ns in self.robots.items()}
        self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.target_pub = self.create_publisher(PoseStamped, "/arena/target", LATCHED_QOS)
        self.markers_pub = self.create_publisher(MarkerArray, "/arena/markers", LATCHED_QOS)
        for r, ns in self.robots.items():
            # best effort: a lost answer is repaired by the re-publication (answer_timeout)
            self.create_subscription(TwistStamped, f"{ns}/cmd_vel",
                                     lambda msg, r=r: self.on_cmd(r, msg), CONTROL_QOS)
            self.create_service(Trigger, f"{ns}/reset",
                                lambda req, res, r=r: self.on_reset(r, res))

    # ------------------------------------------------------------ publishing
    def publish_step(self, robots=None):
        """Step k's poses (to ``robots`` only, when given: a re-publication), clock, markers."""
        s = self.stepper
        stamp = conv.ns_to_stamp(s.stamp_ns)
        for r, arena in self.arenas.items():
            if robots is None or r in robots:
                self.pose_pub[r].publish(conv.pose_to_msg(arena.pose_, stamp))
        self.clock_pub.publish(Clock(clock=stamp))
        now = time.monotonic()
        s.sent(now)
        if now - self.markers_at >= self.markers_period or s.k == 0:
            self.markers_at = now
            self.markers_pub.publish(conv.arena_markers(stamp=stamp, robots={
                self.robots[r]: a.pose_ for r, a in self.arenas.items()}))
        if self.log_every > 0 and now - self.log_at >= self.log_every:
            n = max(1, s.k - self.log_k)
            self.get_logger().info(
                f"step {s.k}: {(s.k - self.log_k) / (now - self.log_at):.0f} steps/s"
                + (f" (answers after {s.answer_wait / n * 1e3:.2f} ms on average, "
                   f"{s.republished} re-published, {s.stale} stale answers ignored)"
                   if s.lockstep else "")
                + ", collisions " + " ".join(f"{self.robots[r]} {n}"
                                             for r, n in self.collisions.items()))
            self.log_at, self.log_k = now, s.k
            s.answer_wait, s.republished, s.stale = 0.0, 0, 0

    def advance(self, actions):
        """Apply each robot's action (None = stay), go to step k+1, publish its poses.

        ``None``: no step now; when the cap holds one, the release timer is set for it.
        """
        if actions is None:
            self._arm_release()
            return
        for r, a in actions.items():
            if a is not None:
                _, ev = self.arenas[r].step(a)
                self.collisions[r] += int(ev.collision)
        self.stepper.advanced(time.monotonic())
        carry = self.stepper.carry          # after a teleport: they still answer the last stamp
        self.publish_step([r for r in self.arenas if r not in carry] if carry else None)

    def _arm_release(self):
        due, timer = self.stepper.due, self.release_timer
        if due is None or timer is None or not timer.is_canceled():
            return
        # a one-shot: the period is what is left of the gap, the callback cancels it again
        timer.timer_period_ns = max(int((due - time.monotonic()) * 1e9), 100_000)
        timer.reset()

    # ------------------------------------------------------------ callbacks
    def on_release(self):
        self.release_timer.cancel()
        self.advance(self.stepper.tick(time.monotonic()))

    def on_cmd(self, robot, msg):
        try:
            action = conv.twist_to_action(msg)
        except ValueError as exc:
            self.warnings.warn(f"bad_{robot}_cmd", f"{self.cmd_topic[robot]}: {exc}; "
                               f"{self.robots[robot]} stays")
            action = None
        self.advance(self.stepper.command(robot, conv.stamp_to_ns(msg.header.stamp), action,
                                          time.monotonic()))
        # a robot joins the loop with its first answer: say so now, not at the next watchdog
        # (every answer_timeout / 2 s), so the log dates a join to the answer
        self._log_loop()

    def on_tick(self):
        self.advance(self.stepper.tick(time.monotonic()))

    def on_watchdog(self):
        publishing = {r: self.count_publishers(t) > 0 for r, t in self.cmd_topic.items()}
        decision = self.stepper.watchdog(time.monotonic(), publishing)
        self._log_loop()
        if decision is None:
            return
        if decision[0] == "step":
            self.advance(decision[1])
        else:  # an answer is missing (a robot not up yet, holding, or a lost message)
            # only to the robots missing (all when none is in the loop yet)
            self.publish_step(decision[1] or None)

    def _log_loop(self):
        """Say when a robot joins or leaves the lock-step loop (who the steps wait for)."""
        now = {r for r, on in self.stepper.in_loop.items() if on}
        if now != self.in_loop_logged:
            joined, left = now - self.in_loop_logged, self.in_loop_logged - now
            self.get_logger().info("lock-step loop: " + ", ".join(
                [f"{self.robots[r]} joined" for r in sorted(joined)]
                + [f"{self.robots[r]} left" for r in sorted(left)]))
            self.in_loop_logged = now

    def on_reset(self, robot, response):
        pose = self.move(robot, random_pose(self.rng))
        response.success, response.message = True, f"{self.robots[robot]} at {fmt(pose)}"
        self.get_logger().info(f"reset: {response.message}")
        return response

    def _apply(self, name, value):
        if name.endswith("_start") and name[:-len("_start")] in self.robots:
            pose = parse_start(value, name)  # checked by _check before
            if pose is not None:
                robot = name[:-len("_start")]
                self.move(robot, pose)
                self.get_logger().info(f"{self.robots[robot]} moved to {fmt(pose)}")
        elif name.startswith("wait_for_"):
            self.stepper.set_wait(name[len("wait_for_"):], value)
        elif name == "markers_hz":
            self.markers_period = 1.0 / value if value > 0 else math.inf
        elif name == "log_every":
            self.log_every = float(value)

    def _check(self, name, value):
        if name.endswith("_start") and name[:-len("_start")] in self.robots:
            parse_start(value, name)  # ValueError: refused, nothing applied

    def move(self, robot, pose):
        """Teleport ``robot``; a new step begins (commands for its old pose are void)."""
        pose = self.arenas[robot].reset(pose=pose)
        self.advance(self.stepper.moved(robot))
        return pose


def main(args=None):
    """Entry point (``mirrorbot sim`` and ``ros2 run mirrorbot_ros sim``)."""
    return run_node(SimNode, args, prog=PROG, summary=SUMMARY, params=PARAMS + ROBOT_PARAMS)


if __name__ == "__main__":
    raise SystemExit(main())
