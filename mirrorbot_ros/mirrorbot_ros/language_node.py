"""The ``language`` node: the instructor that tells the teacher what to do.

Publishes the word of the behaviour to perform on ``/teacher/word`` (``String``,
transient-local, so a teacher that starts later still hears it) and moves on
to the next word of ``words`` (go -> pick -> lift -> go ...) each time the
teacher reports on ``/teacher/behaviour_done`` that the current one ended.

As the offline :class:`~mirrorbot_teacher.sequencer.Sequencer` does, each
behaviour starts where the previous one ended, and at the start of every cycle
(before ``words[0]``, not the very first) the teacher is put at a fresh random
pose with probability ``p_restart``: the node asks the sim
(``/sim/reset_teacher``, ``std_srvs/Trigger``) and tells the word when the sim has
answered (or after ``reset_timeout`` s without an answer).
"""
from __future__ import annotations

from mirrorbot_ros.rosutil import Param

PROG = "mirrorbot language"
SUMMARY = "The instructor: publishes /teacher/word and cycles the words as behaviours end."
PARAMS = (
    Param("words", ["go", "pick", "lift"], "the behaviours in loop order"),
    Param("p_restart", 0.1, "probability of a random restart of the teacher (via "
          "/sim/reset_teacher) at the start of each cycle, as the offline Sequencer's p_restart"),
    Param("seed", 0, "seed of the restart draws"),
    Param("reset_timeout", 1.0, "seconds to wait for /sim/reset_teacher before going on"),
    Param("episodes", 0, "stop instructing after this many behaviours (0 = forever)"),
)


def make_node():
    """Build the language node."""
    import numpy as np
    from rclpy.node import Node
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from mirrorbot_ros.rosutil import EVENT_QOS, LATCHED_QOS, declare_params
    from mirrorbot_teacher.behaviours import check_word

    class LanguageNode(Node):
        def __init__(self):
            super().__init__("language")
            p = declare_params(self, PARAMS)
            words = [str(w).strip().lower() for w in p["words"]]
            if not words:
                raise ValueError("parameter words=[] must list at least one behaviour")
            for w in words:
                check_word(w)
            if not 0.0 <= p["p_restart"] <= 1.0:
                raise ValueError(f"parameter p_restart={p['p_restart']!r} must be in [0, 1]")
            if p["episodes"] < 0:
                raise ValueError(f"parameter episodes={p['episodes']} must be >= 0")
            self.words = words
            self.p_restart = float(p["p_restart"])
            self.rng = np.random.default_rng(int(p["seed"]))
            self.reset_timeout = float(p["reset_timeout"])
            self.max_episodes = int(p["episodes"])
            self.i = 0
            self.told = 0
            self.waiting_reset = None   # (future, timer) while a reset is in flight
            self.word_pub = self.create_publisher(String, "/teacher/word", LATCHED_QOS)
            self.create_subscription(String, "/teacher/behaviour_done", self.on_done, EVENT_QOS)
            self.reset_client = self.create_client(Trigger, "/sim/reset_teacher")
            self.tell()
            self.get_logger().info(f"instructing the loop {' -> '.join(words)}")

        def tell(self):
            word = self.words[self.i]
            self.told += 1
            self.get_logger().debug(f"behaviour {self.told}: {word}")
            self.word_pub.publish(String(data=word))

        def on_done(self, msg):
            if msg.data != self.words[self.i] or self.waiting_reset is not None:
                self.get_logger().debug(f"behaviour_done {msg.data!r} ignored (told "
                                        f"{self.words[self.i]!r})")
                return
            if self.max_episodes and self.told >= self.max_episodes:
                self.get_logger().info(f"{self.told} behaviours instructed; done")
                return
            self.i = (self.i + 1) % len(self.words)
            restart = self.i == 0 and self.rng.random() < self.p_restart
            if restart and self.reset_client.service_is_ready():
                future = self.reset_client.call_async(Trigger.Request())
                timer = self.create_timer(self.reset_timeout, self.after_reset)
                self.waiting_reset = (future, timer)
                future.add_done_callback(lambda _f: self.after_reset())
            else:
                self.tell()

        def after_reset(self):
            if self.waiting_reset is None:
                return
            future, timer = self.waiting_reset
            self.waiting_reset = None
            timer.cancel()
            self.destroy_timer(timer)
            if not future.done():
                self.get_logger().warn("/sim/reset_teacher did not answer; going on without reset")
            self.tell()

    return LanguageNode()


def main(args=None):
    """Entry point (``mirrorbot language`` and ``ros2 run mirrorbot_teacher language``)."""
    from mirrorbot_ros.rosutil import run_node

    return run_node(make_node, args, prog=PROG, summary=SUMMARY, params=PARAMS)


if __name__ == "__main__":
    raise SystemExit(main())
