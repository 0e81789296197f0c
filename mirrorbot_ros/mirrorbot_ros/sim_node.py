"""The ``sim`` node: the arena with a teacher robot and a student robot.

Thin ROS shell around :class:`mirrorbot_sim.arena.Arena` (one per robot).

Topics (docs/DESIGN.md, "Topic contract"):

* subscribes ``/teacher/cmd_vel``, ``/student/cmd_vel`` (``TwistStamped``);
* publishes ``/teacher/pose``, ``/student/pose`` (``PoseStamped``, frame ``arena``,
  stamp = sim time of step k), ``/clock``, ``/arena/target`` (latched) and
  ``/arena/markers`` (latched, throttled to ``markers_hz``).

Two ways to advance:

* **timer mode** (``lockstep: false``): every ``1 / rate_hz`` s each robot applies
  the latest command it received since the last step (none = it stays);
* **lock-step mode** (``lockstep: true``): after publishing the poses of step k the
  sim waits until every commanded robot answered stamp k, then steps at once, so
  online training runs as fast as the middleware allows:
  the student when something publishes ``/student/cmd_vel`` (the
  student node answers every pose, with a zero twist when it is not performing)
  or as ``wait_for_student`` says.  If an answer is lost, the poses of step k are
  re-published after ``answer_timeout`` s, so nothing deadlocks.

Services: ``/sim/reset_teacher`` and ``/sim/reset_student`` (``std_srvs/Trigger``)
put a robot at a random pose; setting ``teacher_start`` / ``student_start`` at
run time moves it there.  A command that cannot be decoded (NaN, ambiguous,
...) is logged as a warning and counts as "stay": no single bad message stops
the loop or kills the node.
"""
from __future__ import annotations

import math
import time

from mirrorbot_ros.rosutil import Param

PROG = "mirrorbot sim"
SUMMARY = ("The arena simulator: teacher and student robots, their poses, /clock, the target "
           "and the markers.")
PARAMS = (
    Param("rate_hz", 10.0, "steps per second in timer mode; sim time advances 1/rate_hz per "
          "step in both modes and the twist magnitudes are one step per 1/rate_hz"),
    Param("lockstep", False, "advance as soon as every commanded robot answered the current "
          "pose stamp instead of on a timer"),
    Param("answer_timeout", 0.25, "lock-step: seconds to wait for an answer before the poses "
          "are re-published"),
    Param("wait_for_teacher", "auto", "lock-step: wait for /teacher/cmd_vel answers; auto = "
          "whenever something publishes /teacher/cmd_vel", choices=("auto", "always", "never")),
    Param("wait_for_student", "auto", "lock-step: wait for /student/cmd_vel answers; auto = "
          "whenever something publishes /student/cmd_vel", choices=("auto", "always", "never")),
    Param("seed", 0, "seed of the random start poses (and of later resets)"),
    Param("teacher_start", None, "teacher start pose [x, y, phi] in the perceptual frame (m from "
          "the front wall, m lateral + right, degrees, 0 = facing the table); unset = random "
          "from seed; setting it at run time moves the teacher there", dynamic=True),
    Param("student_start", None, "student start pose [x, y, phi] like teacher_start; unset = "
          "random from seed", dynamic=True),
    Param("markers_hz", 10.0, "maximum rate of /arena/markers (wall clock); 0 = only at start"),
    Param("log_every", 10.0, "seconds between progress log lines (steps, steps/s); 0 = never"),
)
ROBOTS = ("teacher", "student")


def parse_start(value, name):
    """``[x, y, phi]`` perceptual -> world pose ``(X, Y, theta)``; ``None``/[] -> ``None``.

    Raises
    ------
    ValueError
        Not three finite numbers, or a pose outside the arena.
    """
    from mirrorbot_sim.arena import validate_pose
    from mirrorbot_sim.frame import perceived_to_world

    if value is None or (hasattr(value, "__len__") and len(value) == 0):
        return None
    try:
        x, y, phi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be [x, y, phi] (m, m, degrees), got {value!r}") from None
    X, Y, theta = perceived_to_world(x, y, phi)
    return validate_pose((float(X), float(Y), float(theta)), name=name)


def make_node():
    """Build the sim node (imports rclpy and the messages only now)."""
    import numpy as np
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from std_srvs.srv import Trigger
    from visualization_msgs.msg import MarkerArray

    from mirrorbot_sim.arena import Arena, random_pose
    from mirrorbot_ros import conv as rosconv
    from mirrorbot_ros.rosutil import (
        CLOCK_QOS, LATCHED_QOS, STEP_QOS, check_choice, declare_params,
    )

    class SimNode(Node):
        def __init__(self):
            super().__init__("sim")
            p = declare_params(self, PARAMS)
            if not p["rate_hz"] > 0:
                raise ValueError(f"parameter rate_hz={p['rate_hz']!r} must be > 0")
            if not p["answer_timeout"] > 0:
                raise ValueError(f"parameter answer_timeout={p['answer_timeout']!r} must be > 0")
            self.rate_hz = float(p["rate_hz"])
            self.lockstep = bool(p["lockstep"])
            self.timeout = float(p["answer_timeout"])
            self.wait_for = {r: p[f"wait_for_{r}"] for r in ROBOTS}
            self.markers_period = 1.0 / p["markers_hz"] if p["markers_hz"] > 0 else math.inf
            self.log_every = float(p["log_every"])
            self.rng = np.random.default_rng(int(p["seed"]))
            self.arenas = {r: Arena() for r in ROBOTS}
            for robot in ROBOTS:
                start = parse_start(p[f"{robot}_start"], f"{robot}_start")
                self.arenas[robot].reset(pose=start if start is not None
                                         else random_pose(self.rng))

            self.k = 0                      # current step; its poses are out
            self.answers = {}               # robot -> action (None = stay) for step k
            self.latest = {}                # timer mode: robot -> latest action
            self.sent_at = 0.0
            self.in_loop = {r: self.wait_for[r] == "always" for r in ROBOTS}
            self.idle = None                # lock-step: all-"stay" answers waiting for rate_hz
            self.collisions = {r: 0 for r in ROBOTS}
            self.markers_at = -math.inf
            self.log_at = time.monotonic()
            self.log_k = 0
            self.republished = 0            # lock-step: poses sent again after a timeout
            self.answer_wait = 0.0          # lock-step: seconds from poses out to last answer

            self.pose_pub = {r: self.create_publisher(PoseStamped, f"/{r}/pose", STEP_QOS)
                             for r in ROBOTS}
            self.clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
            self.target_pub = self.create_publisher(PoseStamped, "/arena/target", LATCHED_QOS)
            self.markers_pub = self.create_publisher(MarkerArray, "/arena/markers", LATCHED_QOS)
            for r in ROBOTS:
                self.create_subscription(TwistStamped, f"/{r}/cmd_vel",
                                         lambda msg, r=r: self.on_cmd(r, msg), STEP_QOS)
            self.create_service(Trigger, "/sim/reset_teacher",
                                lambda req, res: self.on_reset("teacher", res))
            self.create_service(Trigger, "/sim/reset_student",
                                lambda req, res: self.on_reset("student", res))
            self.add_on_set_parameters_callback(self.on_params)

            self.target_pub.publish(rosconv.pose_to_msg(rosconv.target_pose(), 0))
            if self.lockstep:
                self.create_timer(self.timeout / 2, self.on_watchdog)
                self.create_timer(1.0 / self.rate_hz, self.on_idle)
            else:
                self.create_timer(1.0 / self.rate_hz, self.on_tick)
            self.publish_step()
            self.get_logger().info(
                f"arena ready: {'lock-step' if self.lockstep else f'timer {self.rate_hz:g} Hz'}, "
                f"teacher at {self.fmt(self.arenas['teacher'].pose_)}, "
                f"student at {self.fmt(self.arenas['student'].pose_)}")

        @staticmethod
        def fmt(pose):
            return f"(X={pose[0]:.2f}, Y={pose[1]:.2f}, theta={math.degrees(pose[2]):.0f} deg)"

        # -------------------------------------------------------- publishing
        def publish_step(self):
            ns = rosconv.step_to_ns(self.k, self.rate_hz)
            stamp = rosconv.ns_to_stamp(ns)
            for r in ROBOTS:
                self.pose_pub[r].publish(rosconv.pose_to_msg(self.arenas[r].pose_, stamp))
            self.clock_pub.publish(Clock(clock=stamp))
            self.sent_at = time.monotonic()
            if self.sent_at - self.markers_at >= self.markers_period or self.k == 0:
                self.markers_at = self.sent_at
                self.markers_pub.publish(rosconv.arena_markers(
                    self.arenas["teacher"].pose_, self.arenas["student"].pose_, stamp))
            if self.log_every > 0 and self.sent_at - self.log_at >= self.log_every:
                rate = (self.k - self.log_k) / (self.sent_at - self.log_at)
                wait = self.answer_wait / max(1, self.k - self.log_k) * 1e3
                self.get_logger().info(
                    f"step {self.k}: {rate:.0f} steps/s"
                    + (f" (answers after {wait:.2f} ms on average, {self.republished} "
                       f"re-published)" if self.lockstep else "")
                    + f", collisions teacher {self.collisions['teacher']} student "
                    f"{self.collisions['student']}")
                self.log_at, self.log_k = self.sent_at, self.k
                self.answer_wait, self.republished = 0.0, 0

        def advance(self, actions):
            """Apply each robot's action (None = stay), go to step k+1, publish its poses."""
            for r, a in actions.items():
                if a is not None:
                    _, ev = self.arenas[r].step(a)
                    self.collisions[r] += int(ev.collision)
            self.k += 1
            self.publish_step()

        # -------------------------------------------------------- callbacks
        def on_cmd(self, robot, msg):
            try:
                action = rosconv.twist_to_action(msg)
            except ValueError as exc:
                # Bad command: the robot stays, the loop goes on.
                self.get_logger().warn(f"/{robot}/cmd_vel: {exc}; {robot} stays",
                                       throttle_duration_sec=1.0)
                action = None
            if not self.lockstep:
                self.latest[robot] = action
                return
            key = rosconv.stamp_to_ns(msg.header.stamp)
            if key != rosconv.step_to_ns(self.k, self.rate_hz):
                self.get_logger().debug(f"/{robot}/cmd_vel for stamp {key} ns ignored "
                                        f"(current step {self.k})")
                return
            if self.wait_for[robot] != "never":
                self.in_loop[robot] = True
            self.answers[robot] = action
            self.maybe_advance()

        def needed(self):
            return [r for r in ROBOTS if self.in_loop[r]]

        def maybe_advance(self):
            """Lock-step: step once every robot in the loop answered the current stamp."""
            need = self.needed()
            if not need or not all(r in self.answers for r in need) or self.idle is not None:
                return
            actions, self.answers = self.answers, {}
            self.answer_wait += time.monotonic() - self.sent_at
            if all(a is None for a in actions.values()):
                self.idle = actions  # nobody moves: take this step at rate_hz (on_idle)
                return
            self.advance(actions)

        def on_idle(self):
            if self.idle is not None and time.monotonic() - self.sent_at >= 0.9 / self.rate_hz:
                actions, self.idle = self.idle, None
                self.advance(actions)

        def on_tick(self):
            actions, self.latest = self.latest, {}
            self.advance(actions)

        def on_watchdog(self):
            for r in ROBOTS:
                if self.wait_for[r] == "auto":
                    self.in_loop[r] = self.count_publishers(f"/{r}/cmd_vel") > 0
            if self.idle is not None or time.monotonic() - self.sent_at < self.timeout:
                return
            need = self.needed()
            if need and all(r in self.answers for r in need):
                self.maybe_advance()  # a robot left the loop: go on without it
                return
            # An answer is missing (a robot not up yet, holding, or a lost message): ask again.
            self.get_logger().debug(f"step {self.k}: waiting for "
                                    f"{[r for r in need if r not in self.answers]}; re-publishing")
            self.republished += 1
            self.publish_step()

        def on_reset(self, robot, response):
            pose = self.move(robot, random_pose(self.rng))
            response.success = True
            response.message = f"{robot} at {self.fmt(pose)}"
            self.get_logger().info(f"reset: {response.message}")
            return response

        def on_params(self, params):
            moves = {}
            for prm in params:
                try:
                    if prm.name in ("teacher_start", "student_start"):
                        pose = parse_start(prm.value, prm.name)
                        if pose is not None:
                            moves[prm.name.split("_")[0]] = pose
                    elif prm.name in ("wait_for_teacher", "wait_for_student"):
                        check_choice(next(q for q in PARAMS if q.name == prm.name), prm.value)
                    elif prm.name in ("rate_hz", "lockstep", "answer_timeout", "seed"):
                        return SetParametersResult(
                            successful=False, reason=f"{prm.name} is fixed at start-up")
                except ValueError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
            for prm in params:
                if prm.name in ("wait_for_teacher", "wait_for_student"):
                    robot = prm.name.split("_")[-1]
                    self.wait_for[robot] = prm.value
                    self.in_loop[robot] = prm.value == "always"
                elif prm.name == "markers_hz":
                    self.markers_period = 1.0 / prm.value if prm.value > 0 else math.inf
                elif prm.name == "log_every":
                    self.log_every = float(prm.value)
            for robot, pose in moves.items():
                self.move(robot, pose)
                self.get_logger().info(f"{robot} moved to {self.fmt(pose)}")
            return SetParametersResult(successful=True)

        def move(self, robot, pose):
            """Teleport ``robot``; commands for its old pose are void (a new step begins)."""
            pose = self.arenas[robot].reset(pose=pose)
            self.latest.pop(robot, None)
            if self.lockstep:
                # Poses of a fresh stamp, so no answer to the old pose is applied to the new one.
                actions, self.answers, self.idle = self.answers, {}, None
                actions[robot] = None
                self.advance(actions)
            return pose

    return SimNode()


def main(args=None):
    """Entry point (``mirrorbot sim`` and ``ros2 run mirrorbot_sim sim``)."""
    from mirrorbot_ros.rosutil import run_node

    return run_node(make_node, args, prog=PROG, summary=SUMMARY, params=PARAMS)


if __name__ == "__main__":
    raise SystemExit(main())
