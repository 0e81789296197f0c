"""The ``student`` node: learns from, recognises and imitates the teacher through the topics.

Thin ROS shell around a student model (``mirrorbot_student.models``, the API of
docs/DESIGN.md).  Modes (parameter ``mode``, switchable at run time with a
parameter set):

``train``
    Pairs each teacher step exactly by ``header.stamp``: ``/teacher/pose`` (vision),
    ``/teacher/cmd_vel`` (motor) and ``/teacher/behaviour`` (the word, in the marker's
    text), the pairing rule of the topic contract, and learns online
    (``partial_fit`` semantics; steps are learned in blocks of ``train_batch`` so
    the learning keeps pace with the lock-step sim).  Weights are saved to ``out``
    every ``save_every`` steps and at shutdown (atomically); a student restarted
    with ``weights`` = its last save carries on (the step counter and the learning
    rate schedule are in the file).
``recognise``
    For each observed teacher step (pose + cmd_vel, language omitted) publishes
    the recognised word on ``/student/recognised_word`` (``String``) and, stamped
    with the pose's stamp, on ``/student/recognition`` (``Marker``, ``text`` = word)
    so a listener can pair it with the step exactly; at each
    ``/teacher/behaviour_done`` the episode's word goes to
    ``/student/recognised_behaviour`` (decoded from the language activation averaged
    over the episode's steps).
``perform``
    Listens on ``/student/instruction`` (``String``) and drives its own robot:
    every ``/student/pose`` is answered on ``/student/cmd_vel`` with
    ``model.act(vision, word)`` until the behaviour's end condition holds
    (:class:`~mirrorbot_teacher.behaviours.EpisodeTracker`, the teacher's own
    criteria) or a new instruction arrives; then it publishes a JSON summary on
    ``/student/behaviour_done`` and stops.  An unknown or un-codable word is a
    warning and the robot stops: it never guesses.
``auto``
    All of it: learns while fewer than the model's total steps are learned,
    recognises afterwards, and performs any instruction.

The node answers every ``/student/pose`` (a zero twist when it is not
performing), so a lock-step sim waits for it and a slow learner is never
overrun.  A NaN / out-of-arena pose or a garbage twist is dropped with a warning
and never reaches the model.
"""
from __future__ import annotations

import json
import time
from collections import OrderedDict

from mirrorbot_ros.rosutil import Param

PROG = "mirrorbot student"
SUMMARY = "The student: learns from the live teacher, recognises its behaviours, performs words."
MODES = ("train", "recognise", "perform", "auto")
PARAMS = (
    Param("model", "single", "model to build when no weights are loaded",
          choices=("single", "hierarchical", "hm-pick")),
    Param("config", "paper", "hyperparameter set of a new model", choices=("paper", "best")),
    Param("weights", "", "weight file (.npz) to load; its model and step count are used "
          "('' = start a new model)"),
    Param("mode", "recognise", "what the student does; can be changed at run time",
          choices=MODES),
    Param("save_every", 10000, "save the weights to out every this many learned steps "
          "(0 = only at shutdown)"),
    Param("out", "", "where the weights are saved ('' = never saved)"),
    Param("total_steps", 500000, "training length of a new model (its learning-rate schedule)"),
    Param("seed", 0, "seed of a new model"),
    Param("som_steps", 0, "SOM training steps of a new hierarchical model, learned after its "
          "total_steps HM steps (0 = the model's default)"),
    Param("train_batch", 50, "learned steps are buffered and learned in blocks of this many "
          "(1 = strictly one partial_fit per step)"),
    Param("publish_activations", True, "publish /student/activations/* live views"),
    Param("activations_hz", 5.0, "maximum rate of the activation images (wall clock)"),
    Param("rate_hz", 10.0, "the sim's step rate: sets the twist magnitudes; must match the sim"),
    Param("step_cap", 0, "step cap of a performed behaviour; 0 = the behaviour's STEP_CAP"),
    Param("buffer", 1000, "maximum unmatched messages kept per topic while pairing by stamp"),
)


def make_node():
    """Build the student node (imports rclpy, numpy and the model only now)."""
    import numpy as np
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.node import Node
    from sensor_msgs.msg import Image
    from std_msgs.msg import String
    from visualization_msgs.msg import Marker

    from mirrorbot_ros import conv as rosconv
    from mirrorbot_student.codes import (
        INPUT_SIZE, UncodableWordError, decode_word, language_code, motor_code,
        vision_code_world,
    )
    from mirrorbot_student.models import WORDS, load_model, make_model
    from mirrorbot_ros.rosutil import (
        EVENT_QOS, STEP_QOS, VIEW_QOS, check_choice, declare_params,
    )
    from mirrorbot_teacher.behaviours import EpisodeTracker
    from mirrorbot_sim.arena import step_events

    def training_length(model):
        """Steps after which the model has learned all it will (HM + SOM for hierarchical)."""
        som = getattr(model, "_som_total", None)
        return int(model.total_steps) + (int(som()) if callable(som) else 0)

    class StudentNode(Node):
        def __init__(self):
            super().__init__("student")
            p = declare_params(self, PARAMS)
            for name in ("save_every", "total_steps", "buffer", "train_batch", "step_cap",
                         "som_steps"):
                low = 1 if name in ("total_steps", "buffer", "train_batch") else 0
                if p[name] < low:
                    raise ValueError(f"parameter {name}={p[name]!r} must be >= {low}")
            self.mode = p["mode"]
            self.out = p["out"]
            self.save_every = int(p["save_every"])
            self.train_batch = int(p["train_batch"])
            self.publish_activations = bool(p["publish_activations"])
            self.act_period = 1.0 / p["activations_hz"] if p["activations_hz"] > 0 else float("inf")
            self.rate_hz = float(p["rate_hz"])
            self.cap = int(p["step_cap"]) or None
            self.buffer = int(p["buffer"])
            if p["weights"]:
                self.model = load_model(p["weights"])  # FileNotFoundError / ValueError: exit
                self.get_logger().info(
                    f"loaded {p['weights']}: {type(self.model).__name__}, "
                    f"{self.model.n_steps_seen_} steps learned")
            else:
                extra = {"som_steps": int(p["som_steps"])} if (
                    p["som_steps"] > 0 and p["model"] == "hierarchical") else {}
                self.model = make_model(p["model"], config=p["config"], seed=int(p["seed"]),
                                        total_steps=int(p["total_steps"]), **extra)
            self.total = training_length(self.model)
            self.learned = int(getattr(self.model, "n_steps_seen_", 0))
            self.warm = False
            if self.mode in ("train", "auto") and self.learned < self.total:
                self.warm_up()
            self.saved_at = self.learned
            self.block_Z, self.block_changed = [], []
            self.prev_action = None           # teacher's previous action (5x rate on change)
            self.complete_logged = False

            # pairing buffers: stamp ns -> value, oldest first
            self.poses, self.cmds, self.words = OrderedDict(), OrderedDict(), OrderedDict()
            self.episode_act, self.episode_n = None, 0   # summed language activation
            # The teacher numbers its episodes in the marker's id (0 = unnumbered, e.g. a
            # generated bag): episode answers then follow the stamped steps exactly, however
            # far the student lags behind /teacher/behaviour_done.
            self.episode_of = OrderedDict()   # stamp ns -> teacher episode id
            self.cur_episode = None           # id of the episode being accumulated
            self.numbered = None              # markers carry episode ids? (None = no marker yet)
            self.act_at = -float("inf")
            # perform state
            self.task = None                  # (word, EpisodeTracker, ActionMemory) while performing
            self.task_word = None             # instruction waiting for the first pose
            self.my_pose = None               # newest /student/pose (stamp ns, pose)
            self.my_last = None               # (stamp ns, pose, action) of our last answer
            self.task_last = False            # self.my_last belongs to the running task

            self.cmd_pub = self.create_publisher(TwistStamped, "/student/cmd_vel", STEP_QOS)
            self.word_pub = self.create_publisher(String, "/student/recognised_word", STEP_QOS)
            self.recog_pub = self.create_publisher(Marker, "/student/recognition", STEP_QOS)
            self.behaviour_pub = self.create_publisher(
                String, "/student/recognised_behaviour", EVENT_QOS)
            self.done_pub = self.create_publisher(String, "/student/behaviour_done", EVENT_QOS)
            self.hidden_pub = self.create_publisher(Image, "/student/activations/hidden", VIEW_QOS)
            self.som_pub = (self.create_publisher(Image, "/student/activations/som", VIEW_QOS)
                            if hasattr(self.model, "n_som") else None)
            self.create_subscription(PoseStamped, "/teacher/pose", self.on_teacher_pose, STEP_QOS)
            self.create_subscription(TwistStamped, "/teacher/cmd_vel", self.on_teacher_cmd,
                                     STEP_QOS)
            self.create_subscription(Marker, "/teacher/behaviour", self.on_teacher_word, STEP_QOS)
            self.create_subscription(String, "/teacher/behaviour_done", self.on_teacher_done,
                                     EVENT_QOS)
            self.create_subscription(PoseStamped, "/student/pose", self.on_my_pose, STEP_QOS)
            self.create_subscription(String, "/student/instruction", self.on_instruction,
                                     EVENT_QOS)
            self.add_on_set_parameters_callback(self.on_params)
            self.get_logger().info(f"student ready: mode {self.mode}, {type(self.model).__name__}, "
                                   f"{self.learned}/{self.total} steps learned")

        def warm_up(self):
            """Compile / load the Numba kernels now, before joining the lock-step loop.

            Otherwise the first learned block would stall the whole system while Numba
            compiles (seconds; the kernels are disk-cached after the first time).
            """
            kernels = getattr(self.model, "_kernels", None)
            try:
                from mirrorbot_student import kernels_fast
            except ImportError:
                return
            if getattr(self.model, "backend", "auto") == "reference" or kernels is not None \
                    and kernels is not kernels_fast:
                return
            if not self.warm:
                self.warm = True
                seconds = kernels_fast.warmup()
                self.get_logger().info(f"kernels ready in {seconds:.1f} s")

        # ---------------------------------------------------------- modes
        def learning(self):
            if self.mode == "train":
                return self.learned < self.total
            return self.mode == "auto" and self.learned < self.total

        def recognising(self):
            return self.mode == "recognise" or (self.mode == "auto" and not self.learning())

        def fitted(self):
            return hasattr(self.model, "n_steps_seen_")

        def on_params(self, params):
            for prm in params:
                if prm.name == "mode":
                    try:
                        check_choice(PARAMS[3], prm.value)
                    except ValueError as exc:
                        return SetParametersResult(successful=False, reason=str(exc))
                elif prm.name in ("model", "config", "weights", "total_steps", "seed", "buffer",
                                  "som_steps"):
                    return SetParametersResult(successful=False,
                                               reason=f"{prm.name} is fixed at start-up")
            for prm in params:
                if prm.name == "mode" and prm.value != self.mode:
                    self.get_logger().info(f"mode {self.mode} -> {prm.value}")
                    self.flush()
                    self.mode = prm.value
                    if self.learning():
                        self.warm_up()
                    if self.mode not in ("perform", "auto") and self.task is not None:
                        self.end_task("mode change")
                elif prm.name == "publish_activations":
                    self.publish_activations = bool(prm.value)
                elif prm.name == "activations_hz":
                    self.act_period = 1.0 / prm.value if prm.value > 0 else float("inf")
                elif prm.name == "save_every":
                    self.save_every = max(0, int(prm.value))
                elif prm.name == "out":
                    self.out = prm.value
                elif prm.name == "train_batch":
                    self.flush()
                    self.train_batch = max(1, int(prm.value))
            return SetParametersResult(successful=True)

        # ---------------------------------------------------------- pairing by stamp
        def put(self, table, key, value):
            table[key] = value
            while len(table) > self.buffer:
                old, _ = table.popitem(last=False)
                self.get_logger().debug(f"unmatched entry for stamp {old} ns dropped")
            self.try_pair(key)

        def try_pair(self, key):
            if key not in self.poses or key not in self.cmds:
                return
            learn, recog = self.learning(), self.recognising()
            if key not in self.words and (learn or (recog and self.numbered)):
                # The word of this step is still on its way: learning needs it; recognition
                # omits it but waits for a numbered marker to count the step in its episode.
                return
            pose, action = self.poses.pop(key), self.cmds.pop(key)
            word = self.words.pop(key, None)
            # Stamps grow within a run: older unmatched entries can never pair.
            for table in (self.poses, self.cmds, self.words):
                while table and next(iter(table)) < key:
                    old, _ = table.popitem(last=False)
                    self.get_logger().debug(f"stale entry for stamp {old} ns dropped")
            if action is None:
                return  # a stop command is no demonstration
            if learn:
                self.learn(pose, action, word)
            elif recog:
                self.recognise(key, pose, action)

        def on_teacher_pose(self, msg):
            try:
                pose = rosconv.pose_from_msg(msg)
            except ValueError as exc:
                self.get_logger().warn(f"/teacher/pose dropped: {exc}", throttle_duration_sec=1.0)
                return
            self.put(self.poses, rosconv.stamp_to_ns(msg.header.stamp), pose)

        def on_teacher_cmd(self, msg):
            try:
                action = rosconv.twist_to_action(msg)
            except ValueError as exc:
                self.get_logger().warn(f"/teacher/cmd_vel dropped: {exc}",
                                       throttle_duration_sec=1.0)
                return
            self.put(self.cmds, rosconv.stamp_to_ns(msg.header.stamp), action)

        def on_teacher_word(self, msg):
            word = rosconv.marker_word(msg).strip().lower()
            if word not in WORDS:
                self.get_logger().warn(f"/teacher/behaviour word {word!r} is not one of "
                                       f"{list(WORDS)}; step dropped", throttle_duration_sec=1.0)
                return
            key = rosconv.stamp_to_ns(msg.header.stamp)
            if self.numbered is None:
                self.numbered = bool(msg.id)
            if msg.id:  # before put(): completing the triple may recognise the step at once
                self.episode_of[key] = int(msg.id)
                while len(self.episode_of) > 2 * self.buffer:
                    self.episode_of.popitem(last=False)
            self.put(self.words, key, word)

        # ---------------------------------------------------------- train
        def learn(self, pose, action, word):
            z = np.empty(INPUT_SIZE, dtype=np.float32)
            z[:96] = vision_code_world(pose)
            z[96:100] = motor_code(action)
            z[100:] = language_code(word)
            self.block_Z.append(z)
            self.block_changed.append(self.prev_action is not None and action != self.prev_action)
            self.prev_action = action
            if len(self.block_Z) >= self.train_batch or (
                    self.learned + len(self.block_Z) >= self.total):
                self.flush()
            if self.publish_activations:
                self.publish_views(z[None, :96], motor=z[None, 96:100],
                                   language=z[None, 100:])

        def flush(self):
            """Learn the buffered steps (Eqs. 1-2 per step, in order) and save when due."""
            if not self.block_Z:
                return
            Z = np.stack(self.block_Z)
            changed = np.asarray(self.block_changed, dtype=bool)
            self.block_Z, self.block_changed = [], []
            if len(Z) == 1:
                self.model.partial_fit(Z[0, :96], Z[0, 96:100], Z[0, 100:], bool(changed[0]))
            else:
                # the same per-step learning as len(Z) partial_fit calls, in one kernel call
                self.model._ensure_init()
                self.model._train_block(Z, changed)
            self.learned = int(self.model.n_steps_seen_)
            if self.save_every and self.learned - self.saved_at >= self.save_every:
                self.save()
            if self.learned >= self.total and not self.complete_logged:
                self.complete_logged = True
                self.get_logger().info(f"training complete: {self.learned} steps learned")
                if self.learned != self.saved_at:
                    self.save()

        def save(self):
            if not self.out or not self.fitted():
                return
            self.model.save(self.out)  # atomic: temporary file + rename
            self.saved_at = self.learned
            self.get_logger().info(f"saved {self.out} at step {self.learned}")

        # ---------------------------------------------------------- recognise
        def recognise(self, key, pose, action):
            if not self.fitted():
                self.get_logger().warn("cannot recognise: the model is untrained (set weights "
                                       "or train first)", throttle_duration_sec=5.0)
                return
            vision, motor = vision_code_world(pose), motor_code(action)
            act = self.model.recognise(vision[None], motor[None])[0]    # language area (80,)
            word, _conf = decode_word(act)
            self.word_pub.publish(String(data=word))
            m = rosconv.behaviour_marker(word, key, pose)
            m.ns = "student_recognition"
            self.recog_pub.publish(m)
            episode = self.episode_of.pop(key, 0)
            if episode and episode != self.cur_episode:
                if self.cur_episode is not None:
                    self.answer_episode()
                else:  # steps seen before the first numbered marker: of unknown episodes
                    self.episode_act, self.episode_n = None, 0
                # Episodes without a recognised step (0-step episodes, or those before this
                # student started) get an empty answer: one answer per teacher episode.
                for _ in range((self.cur_episode or 0) + 1, episode):
                    self.behaviour_pub.publish(String(data=""))
                self.cur_episode = episode
            self.episode_act = act if self.episode_act is None else self.episode_act + act
            self.episode_n += 1
            if self.publish_activations:
                self.publish_views(vision[None], motor=motor[None])

        def answer_episode(self):
            """Publish the episode answer: the language activation averaged over the episode's
            steps (as `mirrorbot evaluate` scores episodes), '' if none was recognised."""
            if not self.episode_n:
                self.behaviour_pub.publish(String(data=""))
                return
            word, _conf = decode_word(self.episode_act / self.episode_n)
            self.get_logger().debug(f"teacher episode {self.cur_episode}: recognised {word!r}")
            self.behaviour_pub.publish(String(data=word))
            self.episode_act, self.episode_n = None, 0

        def on_teacher_done(self, msg):
            # One answer per teacher episode, in order, so listeners can pair them. With
            # numbered episodes the answer is published when the stamped stream moves on to
            # the next episode (exact); unnumbered, when the teacher reports the end.
            if self.numbered is not False or not self.recognising():
                return
            self.answer_episode()

        # ---------------------------------------------------------- live views
        def publish_views(self, vision, motor=None, language=None):
            now = time.monotonic()
            if now - self.act_at < self.act_period or not self.fitted():
                return
            self.act_at = now
            stamp = self.get_clock().now().to_msg()
            model = self.model
            grid = tuple(int(v) for v in model.params["grid_shape"])
            h = model.hidden_activation(vision=vision, motor=motor, language=language)
            self.hidden_pub.publish(rosconv.activation_to_image(
                np.asarray(h[0]).reshape(grid), stamp, frame_id="student_hidden"))
            if self.som_pub is not None:
                s = model.hidden_activation(vision=vision, motor=motor, language=language,
                                            area="som")
                som_grid = tuple(int(v) for v in model.params["som_grid"])
                self.som_pub.publish(rosconv.activation_to_image(
                    np.asarray(s[0]).reshape(som_grid), stamp, frame_id="student_som"))

        # ---------------------------------------------------------- perform
        def on_instruction(self, msg):
            word = msg.data.strip().lower()
            if self.mode not in ("perform", "auto"):
                self.get_logger().warn(f"instruction {word!r} ignored: mode is {self.mode!r} "
                                       "(set mode to perform or auto)")
                return
            try:
                if word not in WORDS:
                    raise ValueError(f"unknown word {word!r}: this student knows {list(WORDS)}")
                language_code(word)
                if not self.fitted():
                    raise ValueError("the model is untrained (set weights or train first)")
            except (UncodableWordError, ValueError) as exc:
                self.get_logger().warn(f"instruction {word!r} not performed: {exc}; stopping")
                if self.task is not None:
                    self.end_task("bad instruction")
                self.task_word = None
                return
            if self.task is not None:
                self.end_task(f"new instruction {word!r}")
            self.get_logger().info(f"performing {word!r}")
            if self.my_pose is not None:
                self.start_task(word, self.my_pose[1])
            else:
                self.task_word = word

        def start_task(self, word, pose):
            self.task_word = None
            self.task = (word, EpisodeTracker(word, pose, cap=self.cap), self.model.new_memory())
            self.task_last = False
            if self.task[1].done:
                self.end_task("goal met at the start")

        def end_task(self, why):
            word, tracker, _ = self.task
            self.task = None
            result = {"word": word, "success": bool(tracker.success), "steps": tracker.steps,
                      "collisions": tracker.collisions,
                      "end_reason": tracker.end_reason or why}
            self.get_logger().info(f"{word!r} ended: {result}")
            self.done_pub.publish(String(data=json.dumps(result)))

        def on_my_pose(self, msg):
            stamp = msg.header.stamp
            key = rosconv.stamp_to_ns(stamp)
            try:
                pose = rosconv.pose_from_msg(msg)
            except ValueError as exc:
                self.get_logger().warn(f"/student/pose dropped: {exc}", throttle_duration_sec=1.0)
                return
            if self.my_last is not None and key == self.my_last[0]:
                # re-published pose: our answer was lost; say the same again
                self.cmd_pub.publish(rosconv.action_to_twist(self.my_last[2], stamp, self.rate_hz))
                return
            self.my_pose = (key, pose)
            if self.task is not None and self.task_last:
                prev_pose, prev_action = self.my_last[1], self.my_last[2]
                if self.task[1].update(pose, step_events(prev_pose, prev_action, pose)):
                    self.end_task("done")
            if self.task is None and self.task_word is not None:
                self.start_task(self.task_word, pose)
            action = None
            if self.task is not None:
                vision = vision_code_world(pose)
                action = int(self.model.act(vision, self.task[0], self.task[2]))
                self.task_last = True
                if self.publish_activations:
                    self.publish_views(vision[None], language=language_code(self.task[0])[None])
            self.my_last = (key, pose, action)
            self.cmd_pub.publish(rosconv.action_to_twist(action, stamp, self.rate_hz))

        def close(self):
            """Shutdown: learn what is buffered, save the weights."""
            self.flush()
            if self.learned != self.saved_at:
                self.save()

    return StudentNode()


def main(args=None):
    """Entry point (``mirrorbot student`` and ``ros2 run mirrorbot_student student``)."""
    from mirrorbot_ros.rosutil import run_node

    return run_node(make_node, args, prog=PROG, summary=SUMMARY, params=PARAMS)


if __name__ == "__main__":
    raise SystemExit(main())
