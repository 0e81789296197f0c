# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The ``language`` node: the instructor that tells the teacher what to do.

Messages in, :class:`mirrorbot_teacher.instructor.Instructor` (which word when: it
follows the teacher's reports on ``status``, re-issues its word after a timeout, accepts
a word from elsewhere as an interruption), messages out:

* publishes the word on ``word`` (``String``, transient-local: a teacher that starts later
  still hears it);
* subscribes ``status`` (latched ``String``, JSON, published by the teacher);
* before each new cycle, with probability ``p_restart``, asks the sim to reset the teacher's
  robot (``reset``, ``std_srvs/Trigger``, served by the sim in each robot's namespace) and
  tells the word when the sim answered (or after ``reset_timeout`` s).

It lives in its teacher's namespace (``/teacher`` unless remapped), so the names are the
teacher's: ``/teacher/word``, ``/teacher/status``, ``/teacher/reset`` by default.

Its timers run on the steady clock (``use_sim_time`` cannot stall the watchdog).
"""
from __future__ import annotations

import json
import time

from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from mirrorbot_ros.contract import NODE_NS
from mirrorbot_ros.health import Health
from mirrorbot_ros.rosutil import (
    LATCHED_QOS, MAX_HZ, MAX_SECONDS, VOCABULARY_PARAM, Param, declare_params, param_callback,
    run_node, steady_timer, vocabulary_from_param,
)
from mirrorbot_teacher.behaviours import WORDS
from mirrorbot_teacher.instructor import Instructor, Note, Reset, Tell

PROG = "mirrorbot language"
SUMMARY = ("The instructor: publishes its teacher's word (/teacher/word by default) and cycles "
           "the words as behaviours end.")
PARAMS = (
    Param("words", ["go", "pick", "lift"], "the behaviours in loop order (a change applies "
          "from the next word)", choices=WORDS, each=True),
    VOCABULARY_PARAM,
    Param("p_restart", 0.1, "probability of a random restart of the teacher (the sim's reset "
          "in the teacher's namespace) at the start of each cycle, as the offline Sequencer's "
          "p_restart",
          low=0.0, high=1.0),
    Param("seed", 0, "seed of the restart draws", read_only=True, low=0),
    Param("reset_timeout", 1.0, "seconds to wait for the sim's reset before going on",
          low=0.0, low_open=True, high=MAX_SECONDS),
    Param("episodes", 0, "stop instructing after this many behaviours (0 = forever)", low=0),
    Param("rate_hz", 10.0, "the sim's step rate: the timeout is the behaviour's step cap at "
          "this rate plus margin", read_only=True, low=0.0, low_open=True, high=MAX_HZ),
    Param("margin", 2.0, "seconds added to the step cap before the word is re-issued (alone: "
          "while the teacher holds after a behaviour)", low=0.0, high=MAX_SECONDS),
    Param("start_wait", 3.0, "seconds to wait for the teacher's status before telling the "
          "first word while no teacher is known (one that is known is waited for the "
          "re-issue timeout)", read_only=True, low=0.0, high=MAX_SECONDS),
)


class LanguageNode(Node):
    """The instructor's node (see the module docstring)."""

    def __init__(self):
        super().__init__("language", namespace=NODE_NS["language"])
        p = declare_params(self, PARAMS)
        self.instructor = None
        self.reset_timeout = float(p["reset_timeout"])
        self.reset_timer = None
        self.health = Health(self)        # /diagnostics; warnings per cause with a count
        self.warnings = self.health.log
        self.word_pub = self.create_publisher(String, "word", LATCHED_QOS)
        self.create_subscription(String, "status", self.on_status, LATCHED_QOS)
        self.reset_client = self.create_client(Trigger, "reset")
        # start_wait counts from here: the status subscription exists and can be matched
        self.instructor = Instructor(p["words"], p["p_restart"], p["seed"], p["episodes"],
                                     p["rate_hz"], p["margin"], p["start_wait"],
                                     now=time.monotonic(),
                                     vocabulary=vocabulary_from_param(p["vocabulary"]))
        self.add_on_set_parameters_callback(param_callback(PARAMS, self._apply, self._check))
        steady_timer(self, 0.1, self.on_tick)
        self.get_logger().info(f"instructing the loop {' -> '.join(self.instructor.words)}")

    @staticmethod
    def _check(name, value):
        if name == "words" and not value:
            raise ValueError("parameter words=[] must list at least one behaviour")

    def _apply(self, name, value):
        ins = self.instructor
        if name == "words":
            ins.set_words(value)
        elif name in ("p_restart", "margin"):
            setattr(ins, name, float(value))
        elif name == "episodes":
            ins.episodes = int(value)
        elif name == "reset_timeout":
            self.reset_timeout = float(value)

    def on_tick(self):
        ins = self.instructor
        # only before the first report: whether a teacher is in the graph (its latched report
        # is on the way, so no word is told blind)
        known = ins.told is None and ins.teacher is None and \
            self.count_publishers("status") > 0
        self.act(ins.tick(time.monotonic(), teacher_known=known))

    def on_status(self, msg):
        try:
            status = json.loads(msg.data)
        except ValueError:
            status = msg.data
        self.act(self.instructor.on_status(status, time.monotonic()))

    def act(self, actions):
        for a in actions:
            if isinstance(a, Tell):
                self.get_logger().debug(f"tell {a.word!r} ({a.why})")
                self.word_pub.publish(String(data=a.word))
            elif isinstance(a, Note):
                self.warnings.warn(a.cause, a.text, level=a.level)
            elif isinstance(a, Reset):
                self.reset()

    def reset(self):
        if not self.reset_client.service_is_ready():
            self.act(self.instructor.after_reset(time.monotonic(), ok=True))  # no sim: no reset
            return
        future = self.reset_client.call_async(Trigger.Request())
        self.reset_timer = steady_timer(self, self.reset_timeout, lambda: self.after_reset(False))
        future.add_done_callback(lambda _f: self.after_reset(True))

    def after_reset(self, ok):
        if self.reset_timer is not None:
            self.destroy_timer(self.reset_timer)
            self.reset_timer = None
        self.act(self.instructor.after_reset(time.monotonic(), ok=ok))


def main(args=None):
    """Entry point (``mirrorbot language`` and ``ros2 run mirrorbot_ros language``)."""
    return run_node(LanguageNode, args, prog=PROG, summary=SUMMARY, params=PARAMS)


if __name__ == "__main__":
    raise SystemExit(main())
