"""The ``teacher`` node: performs the behaviour it is told, one step per pose.

Thin ROS shell around :func:`mirrorbot_teacher.behaviours.teacher_action` and
:class:`~mirrorbot_teacher.behaviours.EpisodeTracker`:

* ``/teacher/word`` (latched ``String``): each message starts a new behaviour
  episode from the teacher's current pose;
* ``/teacher/pose`` (``PoseStamped``) -> ``/teacher/cmd_vel`` (``TwistStamped``) and
  ``/teacher/behaviour`` (``Marker``, ``text`` = the word acted on), both stamped
  with the pose's stamp, so any listener pairs (pose, command, word) exactly;
* when the episode's end condition holds (or its step cap is reached),
  ``/teacher/behaviour_done`` (``String``, the word) is published once.

Holding: with no behaviour running (none told yet, or the last one ended) the
teacher does **not** answer; it keeps the newest pose and answers it as soon as
the next word arrives.  So every command it publishes belongs to a behaviour
(no idle steps in the training stream), and a lock-step sim simply waits (and
re-publishes on its timeout) while the instructor chooses the next word.

The step's events for the tracker are recomputed from the previous pose and
action with the arena's own motion model (:func:`mirrorbot_sim.arena.step_world`,
:func:`~mirrorbot_sim.arena.docked`), so no extra topic is needed.  A NaN or
out-of-arena pose and an unknown word are logged as warnings and dropped.
"""
from __future__ import annotations

from mirrorbot_ros.rosutil import Param

PROG = "mirrorbot teacher"
SUMMARY = "The teacher: performs go / pick / lift from its pose, told on /teacher/word."
PARAMS = (
    Param("rate_hz", 10.0, "the sim's step rate: sets the twist magnitudes (one step per "
          "1/rate_hz s); must match the sim"),
    Param("step_cap", 0, "episode step cap for every word; 0 = the behaviour's own STEP_CAP"),
)


def make_node():
    """Build the teacher node (imports rclpy, the messages and the behaviours only now)."""
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rclpy.node import Node
    from std_msgs.msg import String
    from visualization_msgs.msg import Marker

    from mirrorbot_ros import conv as rosconv
    from mirrorbot_ros.rosutil import EVENT_QOS, LATCHED_QOS, STEP_QOS, declare_params
    from mirrorbot_sim.arena import step_events
    from mirrorbot_teacher.behaviours import WORDS, EpisodeTracker, check_word, fast_teacher_action

    class TeacherNode(Node):
        def __init__(self):
            super().__init__("teacher")
            p = declare_params(self, PARAMS)
            if not p["rate_hz"] > 0:
                raise ValueError(f"parameter rate_hz={p['rate_hz']!r} must be > 0")
            if p["step_cap"] < 0:
                raise ValueError(f"parameter step_cap={p['step_cap']!r} must be >= 0")
            self.rate_hz = float(p["rate_hz"])
            self.cap = int(p["step_cap"]) or None
            self.tracker = None      # the running episode; None = holding
            self.next_word = None    # word to start at the next pose
            self.pending = None      # (stamp, pose): newest pose not answered (holding)
            self.last = None         # (stamp ns, pose, action, word) of the last answer
            self.last_in_episode = False  # the last answer belongs to self.tracker
            self.episodes = 0
            self.marker = rosconv.behaviour_marker("", 0)
            self.cmd_pub = self.create_publisher(TwistStamped, "/teacher/cmd_vel", STEP_QOS)
            self.marker_pub = self.create_publisher(Marker, "/teacher/behaviour", STEP_QOS)
            self.done_pub = self.create_publisher(String, "/teacher/behaviour_done", EVENT_QOS)
            self.create_subscription(String, "/teacher/word", self.on_word, LATCHED_QOS)
            self.create_subscription(PoseStamped, "/teacher/pose", self.on_pose, STEP_QOS)
            self.get_logger().info(f"teacher ready; words {list(WORDS)}, waiting on /teacher/word")

        # -------------------------------------------------------- episodes
        def start(self, word, pose):
            self.tracker = EpisodeTracker(word, pose, cap=self.cap)
            self.last_in_episode = False
            self.episodes += 1
            self.marker.id = self.episodes  # listeners pair episodes by stamp (docs/DESIGN.md)
            self.get_logger().debug(f"episode {self.episodes}: {word}")
            if self.tracker.done:  # goal already met at the start (a 0-step episode)
                self.finish()

        def finish(self):
            t, self.tracker = self.tracker, None
            self.get_logger().debug(f"{t.word} ended ({t.end_reason}) after {t.steps} steps, "
                                    f"success={t.success}")
            self.done_pub.publish(String(data=t.word))

        # -------------------------------------------------------- callbacks
        def on_word(self, msg):
            word = msg.data.strip().lower()
            try:
                check_word(word)
            except ValueError as exc:
                self.get_logger().warn(f"/teacher/word: {exc}; ignored")
                return
            if self.pending is not None:
                # Holding at a known pose: start there and answer it now.
                stamp, pose = self.pending
                self.start(word, pose)
                if self.tracker is not None:
                    self.pending = None
                    self.answer(stamp, pose)
                return
            if self.tracker is not None:
                self.get_logger().info(f"{self.tracker.word!r} interrupted by {word!r}")
                self.tracker = None
            # No pose yet (or our last command is in flight): start at the next pose.
            self.next_word = word

        def on_pose(self, msg):
            try:
                pose = rosconv.pose_from_msg(msg)
            except ValueError as exc:
                self.get_logger().warn(f"/teacher/pose dropped: {exc}", throttle_duration_sec=1.0)
                return
            stamp = msg.header.stamp
            key = rosconv.stamp_to_ns(stamp)
            if self.last is not None and key == self.last[0]:
                # The sim re-published a pose we answered: that answer was lost, send it again.
                self.publish(stamp, *self.last[1:])
                return
            if self.tracker is not None and self.last_in_episode:
                # This pose is where our last action took the robot: account for that step.
                prev_pose, prev_action = self.last[1], self.last[2]
                if self.tracker.update(pose, step_events(prev_pose, prev_action, pose)):
                    self.finish()
            if self.tracker is None and self.next_word is not None:
                word, self.next_word = self.next_word, None
                self.start(word, pose)
            if self.tracker is None:
                self.pending = (stamp, pose)  # hold: answered when the next word arrives
                return
            self.pending = None
            self.answer(stamp, pose)

        def answer(self, stamp, pose):
            word = self.tracker.word
            action = fast_teacher_action(word, pose)  # == teacher_action(word, pose)
            self.last = (rosconv.stamp_to_ns(stamp), pose, action, word)
            self.last_in_episode = True
            self.publish(stamp, pose, action, word)

        def publish(self, stamp, pose, action, word):
            self.cmd_pub.publish(rosconv.action_to_twist(action, stamp, self.rate_hz))
            # one marker object, updated in place (building a Marker costs ~60 us)
            m = self.marker
            m.header.stamp = stamp
            m.text = word
            m.pose.position.x, m.pose.position.y = float(pose[0]), float(pose[1])
            self.marker_pub.publish(m)

    return TeacherNode()


def main(args=None):
    """Entry point (``mirrorbot teacher`` and ``ros2 run mirrorbot_teacher teacher``)."""
    from mirrorbot_ros.rosutil import run_node

    return run_node(make_node, args, prog=PROG, summary=SUMMARY, params=PARAMS)


if __name__ == "__main__":
    raise SystemExit(main())
