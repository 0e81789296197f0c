# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The ``teacher`` node: performs the behaviour it is told, one step per pose.

Messages in, :class:`mirrorbot_teacher.performer.Performer` (the episode bookkeeping
and the rules for words: a different word interrupts, the same word is a duplicate,
holding while no behaviour runs), messages out:

* ``word`` (latched ``String``): the word to perform, from anyone;
* ``pose`` -> ``cmd_vel`` (``TwistStamped``) and ``behaviour`` (``Marker``, ``text`` = the
  word acted on, ``id`` = the episode, ``ns`` = demonstrated or an injected recovery
  perturbation, ``contract.MARKER_NS``), stamped with the pose's stamp;
* ``behaviour_done`` (``String``, the word) once per ended behaviour;
* ``status`` (latched ``String``, JSON): the teacher's id, episode, word and state at
  every transition (idle at start-up) -- what the instructor follows.

The names are relative to the node's namespace, ``/teacher`` unless remapped
(``--ros-args -r __ns:=/lab/teacher``): ``/teacher/word`` ... in the default graph.

A NaN or out-of-arena pose and an unknown word are dropped with a warning throttled per
cause, with a running count; so is a word that interrupts a behaviour (logged, performed).
"""
from __future__ import annotations

import json

from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.node import Node
from std_msgs.msg import String
from visualization_msgs.msg import Marker

from mirrorbot_ros import conv
from mirrorbot_ros.contract import MARKER_NS, NODE_NS
from mirrorbot_ros.health import Health
from mirrorbot_ros.rosutil import (
    CONTROL_QOS, EVENT_QOS, LATCHED_QOS, MAX_HZ, STEP_QOS, VOCABULARY_PARAM, Param, declare_params,
    param_callback, run_node, vocabulary_from_param,
)
from mirrorbot_teacher.behaviours import WORDS
from mirrorbot_teacher.performer import Performer

PROG = "mirrorbot teacher"
SUMMARY = "The teacher: performs go / pick / lift from its pose, told on /teacher/word."
PARAMS = (
    Param("rate_hz", 10.0, "the sim's step rate: sets the twist magnitudes (one step per "
          "1/rate_hz s); must match the sim", read_only=True, low=0.0, low_open=True,
          high=MAX_HZ),
    VOCABULARY_PARAM,
    Param("step_cap", 0, "episode step cap for every word; 0 = the behaviour's own STEP_CAP; "
          "a change applies at once (to the running behaviour too)", low=0),
    Param("recovery", 0.0, "recovery demonstrations: per-step probability of answering with a "
          "random action instead (marked ns=teacher_perturbation, not learned), from which the "
          "teacher then demonstrates the way back; the offline trainer's 'recovery' option "
          "(best: single 0.1, hierarchical 0.2)", read_only=True, low=0.0, high=1.0),
    Param("recovery_run", 1.0, "mean number of steps an injected action is repeated (a run "
          "ends with its episode); the trainer's 'recovery_run' (hierarchical best: 3)",
          read_only=True, low=1.0),
    Param("seed", 0, "seed of the recovery perturbations' random stream", read_only=True,
          low=0),
)


class TeacherNode(Node):
    """The teacher robot's node (see the module docstring)."""

    def __init__(self):
        super().__init__("teacher", namespace=NODE_NS["teacher"])
        p = declare_params(self, PARAMS)
        self.rate_hz = float(p["rate_hz"])
        self.performer = Performer(cap=int(p["step_cap"]) or None,
                                   vocabulary=vocabulary_from_param(p["vocabulary"]),
                                   perturb=float(p["recovery"]),
                                   perturb_run=float(p["recovery_run"]), seed=int(p["seed"]))
        self.health = Health(self)        # /diagnostics; warnings per cause with a count
        self.warnings = self.health.log
        self.marker = conv.behaviour_marker("", 0)
        self.cmd_pub = self.create_publisher(TwistStamped, "cmd_vel", STEP_QOS)
        self.marker_pub = self.create_publisher(Marker, "behaviour", STEP_QOS)
        self.done_pub = self.create_publisher(String, "behaviour_done", EVENT_QOS)
        self.status_pub = self.create_publisher(String, "status", LATCHED_QOS)
        self.create_subscription(String, "word", self.on_word, LATCHED_QOS)
        self.create_subscription(PoseStamped, "pose", self.on_pose, CONTROL_QOS)
        self.add_on_set_parameters_callback(param_callback(PARAMS, self._apply))
        self.publish_status(self.performer.status())
        vocab = self.performer.vocabulary
        words = list(WORDS) if vocab is None else list(vocab.all_words)
        rec = (f", recovery {p['recovery']} in runs of {p['recovery_run']}"
               if p["recovery"] else "")
        self.get_logger().info(f"teacher {self.performer.session} ready; words {words}{rec}, "
                               f"waiting on {self.resolve_topic_name('word')}")

    def _apply(self, name, value):
        if name == "step_cap":
            self.performer.set_cap(int(value) or None)
            self.get_logger().info(f"step_cap {int(value) or 'STEP_CAP'} from now on")

    # ------------------------------------------------------------ callbacks
    def on_word(self, msg):
        word = msg.data.strip().lower()
        try:
            reply = self.performer.on_word(word)
        except ValueError as exc:
            self.warnings.warn("unknown_word",
                               f"{self.resolve_topic_name('word')}: {exc}; ignored")
            return
        if reply.interrupted:
            old, new = reply.interrupted
            self.warnings.warn("interrupted", f"{old!r} interrupted by {new!r} (performed)",
                               level="info")
        self.react(reply)

    def on_pose(self, msg):
        try:
            pose = conv.pose_from_msg(msg)
        except ValueError as exc:
            self.warnings.warn("bad_pose", f"{self.resolve_topic_name('pose')} dropped: {exc}")
            return
        self.react(self.performer.on_pose(conv.stamp_to_ns(msg.header.stamp), pose))

    def react(self, reply):
        for status in reply.statuses:
            self.publish_status(status)
            if status["state"] == "ended":
                self.done_pub.publish(String(data=status["word"]))
                self.get_logger().debug(f"episode {status['episode']} {status['word']} ended: "
                                        f"{status['end_reason']} after {status['steps']} steps")
        if reply.answer is not None:
            self.publish(reply.answer)

    def publish_status(self, status):
        status["t"] = self.get_clock().now().nanoseconds * 1e-9  # sim time with use_sim_time
        self.status_pub.publish(String(data=json.dumps(status)))

    def publish(self, a):
        stamp = conv.ns_to_stamp(a.stamp_ns)
        self.cmd_pub.publish(conv.action_to_twist(a.action, stamp, self.rate_hz))
        m = self.marker  # one marker object, updated in place (building one costs ~60 us)
        m.header.stamp, m.text, m.id = stamp, a.word, a.episode
        m.ns = MARKER_NS["demonstrated" if a.demonstrated else "injected"]
        m.pose.position.x, m.pose.position.y = float(a.pose[0]), float(a.pose[1])
        self.marker_pub.publish(m)


def main(args=None):
    """Entry point (``mirrorbot teacher`` and ``ros2 run mirrorbot_ros teacher``)."""
    return run_node(TeacherNode, args, prog=PROG, summary=SUMMARY, params=PARAMS)


if __name__ == "__main__":
    raise SystemExit(main())
