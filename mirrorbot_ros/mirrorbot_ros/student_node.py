# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The ``student`` node: learns from, recognises and imitates the teacher through the topics.

Messages in, calls of the ROS-free logic of :mod:`mirrorbot_student.online` out
(:class:`~mirrorbot_student.online.StampPairer`,
:class:`~mirrorbot_student.online.StreamLearner`,
:class:`~mirrorbot_student.online.EpisodeAnswers`,
:class:`~mirrorbot_student.online.PerformLoop`,
:class:`~mirrorbot_student.online.WinnerRule`), their answers back into messages.
Modes (parameter ``mode``, switchable at run time):

``train``
    Pairs each teacher step exactly by ``header.stamp`` (``/teacher/pose``,
    ``/teacher/cmd_vel``, ``/teacher/behaviour``) and learns it with the offline
    trainer's learner, in blocks of ``block`` steps: a student trained online and one
    trained by ``mirrorbot train --bag`` on a recording of the same steps end with
    identical weights.  Saves to ``out`` every ``save_every`` steps and at shutdown
    (atomically); restarted with ``weights`` = its last save it carries on.  With
    ``exit_when_trained`` the node saves and exits once every step is learned;
    otherwise it says so and keeps serving.
``recognise``
    For each observed teacher step publishes the recognised word on
    ``/student/recognised_word`` and, stamped, on ``/student/recognition``; one
    answer per teacher episode on ``/student/recognised_behaviour``.
``perform``
    Drives its own robot on ``/student/instruction`` until the behaviour's end
    condition holds; the result goes to ``/student/behaviour_done`` as JSON.
``auto``
    Learns while steps are left to learn, recognises afterwards, performs any
    instruction.

Its own names are relative to its namespace (``/student`` unless remapped: with
``--ros-args -r __ns:=/s2`` it is robot ``/s2``, ``/s2/pose``, ``/s2/instruction`` ...); the
teacher it watches is the namespace of parameter ``teacher`` (``/teacher``).

The node answers every pose of its robot (a zero twist when it is not performing),
so a lock-step sim waits for it.  A NaN / out-of-arena pose or a garbage twist is
dropped with a throttled warning and never reaches the model.
"""
from __future__ import annotations

import json
import time

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.node import Node
from sensor_msgs.msg import Image
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker

from mirrorbot_interfaces.srv import Recognise
from mirrorbot_ros import conv
from mirrorbot_ros.contract import MARKER_NS, NODE_NS
from mirrorbot_ros.health import Health
from mirrorbot_ros.perform_action import PerformAction
from mirrorbot_ros.rosutil import (
    CONTROL_QOS, EVENT_QOS, MAX_HZ, MAX_SECONDS, STEP_QOS, VIEW_QOS, VOCABULARY_PARAM, Param,
    declare_params, param_callback, request_stop, robot_ns, run_node, vocabulary_from_param,
)
from mirrorbot_sim.constraints import check_output
from mirrorbot_student.codes import (
    WORDS, decode_word, language_code, motor_code, vision_code_world,
)
from mirrorbot_student.models import (
    RULES, HierarchicalStudent, SingleLayerStudent, load_model, make_model,
)
from mirrorbot_student.online import (
    BLOCK, INJECTED, EpisodeAnswers, PerformLoop, Readout, StampPairer, StreamLearner,
    WinnerRule,
)

#: What ``_decoded`` returns for a message that does not decode (None is a valid stop).
BAD = object()
PROG = "mirrorbot student"
SUMMARY = "The student: learns from the live teacher, recognises its behaviours, performs words."
MODES = ("train", "recognise", "perform", "auto")
#: The motor_readout parameter's values: the model's own option, or one of the models' read-outs.
READOUTS = ("model", *RULES["motor_readout"].choices)


def _default(cls, name):
    """A model option's default for a description: 'paper P, best B', or P when they agree."""
    paper = cls.PAPER[name]
    best = cls.BEST.get(name, paper)
    return f"{paper}" if best == paper else f"paper {paper}, best {best}"


PARAMS = (
    Param("model", "single", "model to build when no weights are loaded",
          choices=("single", "hierarchical"), read_only=True),
    Param("config", "paper", "hyperparameter set of a new model", choices=("paper", "best"),
          read_only=True),
    Param("weights", "", "weight file (.npz) to load; its model and step count are used "
          "('' = start a new model)", read_only=True),
    Param("mode", "recognise", "what the student does; can be changed at run time",
          choices=MODES),
    Param("save_every", 10000, "save the weights to out every this many learned steps "
          "(0 = only at shutdown)", low=0),
    Param("out", "", "where the weights are saved ('' = never saved)"),
    Param("total_steps", 0, "training length of a new model (its learning-rate schedule); 0 = "
          "its config's (the paper's 500000; single 'best' 1000000)", read_only=True, low=0),
    Param("seed", 0, "seed of a new model", read_only=True, low=0),
    Param("som_steps", 0, "SOM training steps of a new hierarchical model, learned after its "
          "total_steps HM steps (0 = the model's default)", read_only=True, low=0),
    Param("som_maps", 0, "SOM maps a new hierarchical model learns side by side; with more "
          "than one it keeps the map it performs best with in its own practice when the SOM "
          "steps end (0 = the model's default: "
          f"{_default(HierarchicalStudent, 'som_maps')})", read_only=True, low=0),
    Param("som_validation_episodes", 0, "practice episodes per word in that choice (0 = the "
          f"model's default, {_default(HierarchicalStudent, 'som_validation_episodes')})",
          read_only=True, low=0),
    Param("candidates", 0, "single layers a new single-layer model learns side by side on "
          "the stream; with more than one it keeps the layer it performs best with in its own "
          "practice when its total_steps are learned (0 = the model's default: "
          f"{_default(SingleLayerStudent, 'candidates')})", read_only=True, low=0),
    Param("candidate_validation_episodes", 0, "practice episodes per word in that choice (0 = "
          f"the model's default, {_default(SingleLayerStudent, 'candidate_validation_episodes')})",
          read_only=True, low=0),
    Param("init_block", 0, "with init_from_data (single 'best'), the first block of a new "
          "single-layer model: its units are drawn from this many first live steps (0 = the "
          f"model's default, {_default(SingleLayerStudent, 'init_block')}; the offline trainer's "
          "--set init_block=N: equal values give equal weights)", read_only=True, low=0),
    Param("block", BLOCK, "steps per learned block (the offline trainer's --block: equal "
          "values give equal weights)", read_only=True, low=1),
    Param("exit_when_trained", False, "train mode: save and exit once every step is learned "
          "(else say so and keep serving)"),
    Param("publish_activations", True, "publish the activations/* live views"),
    Param("activations_hz", 5.0, "maximum rate of the activation images (wall clock)", low=0.0,
          high=MAX_HZ),
    Param("rate_hz", 10.0, "the sim's step rate: sets the twist magnitudes; must match the sim",
          read_only=True, low=0.0, low_open=True, high=MAX_HZ),
    Param("step_cap", 0, "step cap of a performed behaviour; 0 = the behaviour's STEP_CAP",
          low=0),
    Param("movement_time_allowance", 10.0, "seconds a performed behaviour waits while its "
          "robot stands still under new poses though the answers move it (the sim does not "
          "apply them: not yet matched, or out of its loop); such poses are no steps; then it "
          "ends 'no answer applied' (the Perform goal is aborted)", low=0.0, low_open=True,
          high=MAX_SECONDS),
    Param("motor_readout", "model", "which motor unit a performed step executes: the model's "
          "own option, the strongest ('argmax') or one drawn in proportion to the activations "
          "('sample'); applies from the next performed word, the saved model keeps its own",
          choices=READOUTS),
    Param("network_only", False, "perform without the controller memories (no_turn_reversal, "
          "cycle_escape) whatever the model's options, as the network-only figures; false = "
          "the model's own; applies from the next performed word, the saved model keeps its own"),
    Param("winner_rule", "model", "the single layer's test-time winner (which hidden unit "
          "answers, in recognition and performance): the model's own option, the largest "
          "W^bu z ('dot', as printed), the same with each row at unit length over the present "
          "inputs ('dot_present') or the smallest reconstruction error ('reconstruction'); "
          "inference only, so it applies at once; the saved model keeps its own; the "
          "hierarchical model has none ('model' only)", choices=WinnerRule.CHOICES),
    Param("readout", "model", "which units answer when the model holds several maps (single: "
          "its candidate layers, hierarchical: its SOM maps): the model's own option, the kept "
          "map's ('kept'), the nearest unit over every map ('union'), and for the hierarchical "
          "model also every map's winner averaged ('mean') or the best of those three in its "
          "own practice ('practised'); inference only, so it applies at once; the saved model "
          "keeps its own", choices=Readout.CHOICES),
    Param("teacher", "/teacher", "namespace of the teacher this student watches (its pose, "
          "cmd_vel, behaviour and behaviour_done topics); relative names resolve in the "
          "student's namespace", read_only=True),
    VOCABULARY_PARAM,
    Param("buffer", 1000, "maximum unmatched messages kept per topic while pairing by stamp",
          read_only=True, low=1),
)


def _readout(value):
    """The PerformLoop's read-out for a ``motor_readout`` parameter value (None: the model's)."""
    return None if value == "model" else value


#: Parameters of a new model of one kind only, each passed on when > 0 (0 = the model's default).
MODEL_ONLY = {"hierarchical": ("som_steps", "som_maps", "som_validation_episodes"),
              "single": ("candidates", "candidate_validation_episodes", "init_block")}


def unused_model_params(p):
    """``(name, why)`` for each model parameter set (> 0) that shapes no model here.

    A student loaded from weights takes its model from the file; a new model takes only
    its own kind's :data:`MODEL_ONLY` parameters (the other kind's would be silently lost).
    """
    if p["weights"]:
        names = ("total_steps", *(k for ks in MODEL_ONLY.values() for k in ks))
        return [(k, f"the model comes from weights {p['weights']}") for k in names if p[k] > 0]
    return [(k, f"it shapes {kind} models only, this student's model is {p['model']}")
            for kind, ks in MODEL_ONLY.items() if kind != p["model"] for k in ks if p[k] > 0]


def _new_model(p):
    extra = {k: int(p[k]) for k in MODEL_ONLY.get(p["model"], ()) if p[k] > 0}
    if p["total_steps"] > 0:
        extra["total_steps"] = int(p["total_steps"])
    return make_model(p["model"], config=p["config"], seed=int(p["seed"]), **extra)


class StudentNode(Node):
    """The student robot's node (see the module docstring)."""

    def __init__(self):
        super().__init__("student", namespace=NODE_NS["student"])
        p = declare_params(self, PARAMS)
        self.mode, self.out = p["mode"], p["out"]
        if self.out:                # hours of online learning must not end in a failed save
            check_output(self.out, "parameter out")     # ValueError: a one-line exit
        self.save_every, self.exit_when_trained = int(p["save_every"]), p["exit_when_trained"]
        self.publish_activations = bool(p["publish_activations"])
        self.act_period = 1.0 / p["activations_hz"] if p["activations_hz"] > 0 else float("inf")
        self.rate_hz = float(p["rate_hz"])
        robot_ns(p["teacher"])                       # ValueError: not a namespace
        self.teacher_ns = p["teacher"].strip().rstrip("/")
        self.model = self._load_or_make(p)
        for name, why in unused_model_params(p):
            self.get_logger().warn(f"parameter {name}={p[name]} has no effect: {why}")
        self.vocabulary = self._vocabulary(p["vocabulary"])
        self.words = WORDS if self.vocabulary is None else self.vocabulary.all_words
        self.learner = StreamLearner(self.model, block=int(p["block"]))
        self.saved_at = self.learner.learned
        self.complete_said = False
        self.pairer = StampPairer(int(p["buffer"]))
        self.injected = 0     # the teacher's injected perturbations since the last learned step
        self.episodes = EpisodeAnswers(int(p["buffer"]), self.words)
        self.perform = PerformLoop(self.model, cap=int(p["step_cap"]) or None,
                                   vocabulary=self.vocabulary,
                                   motor_readout=_readout(p["motor_readout"]),
                                   network_only=p["network_only"],
                                   movement_time_allowance=p["movement_time_allowance"])
        self.winner = WinnerRule(self.model)
        self.winner.set(p["winner_rule"])            # ValueError: a one-line exit
        self.readout = Readout(self.model)
        self.readout.set(p["readout"])
        self.act_at = -float("inf")
        if self.learning():
            self._say_online_limits()
            self.warm_up()
        self.health = Health(self, self._counters)
        self._make_interfaces()
        self.add_on_set_parameters_callback(param_callback(PARAMS, self._apply, self._check))
        self.get_logger().info(
            f"student ready: mode {self.mode}, {type(self.model).__name__}, "
            f"{self.learner.learned}/{self.learner.total} steps learned")

    def _load_or_make(self, p):
        if not p["weights"]:
            return _new_model(p)
        model = load_model(p["weights"])  # FileNotFoundError / ValueError: a one-line exit
        self.get_logger().info(f"loaded {p['weights']}: {type(model).__name__}, "
                               f"{model.n_steps_seen_} steps learned")
        return model

    def _vocabulary(self, text):
        """Return the vocabulary: the parameter's, else the weights', else None.

        None: each behaviour is named by itself.
        """
        vocab = vocabulary_from_param(text)
        trained = getattr(self.model, "training_", {}).get("vocabulary")
        if vocab is None and trained:
            from mirrorbot_student.vocabulary import Vocabulary

            vocab = Vocabulary.from_dict(trained)
            self.get_logger().info(f"vocabulary of the weights: {vocab.spec()}")
        if vocab is not None and self.mode in ("train", "auto"):
            # recorded in the weights, so a student loaded from them knows its words
            self.model.training_ = dict(getattr(self.model, "training_", {}),
                                        vocabulary=vocab.to_dict())
        return vocab

    def _say_online_limits(self):
        """What a config option becomes when the demonstrations are a live loop."""
        params = self.model.params
        if params.get("recovery", 0.0) and self.learner.learned == 0:
            self.get_logger().warn(
                f"recovery={params['recovery']} of the {self.model.config} config is the "
                "offline trainer's: online, the teacher's own 'recovery' parameter injects the "
                "perturbations (their steps are skipped and counted in the weights' "
                "teacher_injected_steps); saved as recovery=0")
            params["recovery"] = 0.0
            params["recovery_run"] = 1.0
        if params.get("init_from_data") and self.learner.learned == 0:
            self.get_logger().info(
                f"init_from_data: {self.model.init_source(self.learner.init_block)}, live "
                "(offline, likewise from the stream's first steps)")

    def _make_interfaces(self):
        """Create the topics, services and the action.

        Its own names are relative (``pose``, ``cmd_vel`` ...: ``-r __ns:=/s2`` moves the
        robot); the watched teacher's are under the ``teacher`` parameter.
        """
        pub, sub = self.create_publisher, self.create_subscription
        self.cmd_pub = pub(TwistStamped, "cmd_vel", STEP_QOS)
        self.word_pub = pub(String, "recognised_word", STEP_QOS)
        self.recog_pub = pub(Marker, "recognition", STEP_QOS)
        self.behaviour_pub = pub(String, "recognised_behaviour", EVENT_QOS)
        self.done_pub = pub(String, "behaviour_done", EVENT_QOS)
        self.hidden_pub = pub(Image, "activations/hidden", VIEW_QOS)
        self.som_pub = (pub(Image, "activations/som", VIEW_QOS)
                        if hasattr(self.model, "n_som") else None)
        t = self.teacher_ns
        sub(PoseStamped, f"{t}/pose", self.on_teacher_pose, STEP_QOS)
        sub(TwistStamped, f"{t}/cmd_vel", self.on_teacher_cmd, STEP_QOS)
        sub(Marker, f"{t}/behaviour", self.on_teacher_word, STEP_QOS)
        sub(String, f"{t}/behaviour_done", self.on_teacher_done, EVENT_QOS)
        sub(PoseStamped, "pose", self.on_my_pose, CONTROL_QOS)   # the loop repairs a loss
        sub(String, "instruction", self.on_instruction, EVENT_QOS)
        self.action = PerformAction(self, "perform", self.start_task, self.cancel_task)
        self.create_service(Recognise, "recognise", self.on_recognise)
        self.create_service(Trigger, "save", self.on_save)
        # resolved names, for log lines and the /diagnostics counts
        self.names = {n: self.resolve_topic_name(n) for n in (
            f"{t}/pose", f"{t}/cmd_vel", f"{t}/behaviour", "pose", "instruction")}

    def _counters(self):
        out = {"mode": self.mode, "steps_learned": self.learner.learned,
               "steps_total": self.learner.total, "pending": self.learner.pending,
               "performing": self.perform.task[0] if self.perform.task else ""}
        out.update({f"pairing/{k}": v for k, v in self.pairer.dropped.items()})
        return out

    def warm_up(self):
        """Compile / load the Numba kernels before joining the lock-step loop.

        Else the first learned block would stall the whole system while Numba compiles.
        """
        from mirrorbot_student import kernels_fast

        if getattr(self.model, "backend", "auto") != "reference" and not getattr(
                self, "_warm", False):
            self._warm = True
            self.get_logger().info(f"kernels ready in {kernels_fast.warmup():.1f} s")

    # ---------------------------------------------------------- modes
    def learning(self):
        return self.mode in ("train", "auto") and not self.learner.complete

    def recognising(self):
        return self.mode == "recognise" or (self.mode == "auto" and not self.learning())

    def fitted(self):
        return hasattr(self.model, "n_steps_seen_")

    def _apply(self, name, value):
        if name == "mode" and value != self.mode:
            self.get_logger().info(f"mode {self.mode} -> {value}")
            self.learner.flush()
            self.mode = value
            if self.learning():
                self.warm_up()
            if self.mode not in ("perform", "auto"):
                self._publish_results(self.perform.stop("mode change"))
        elif name == "publish_activations":
            self.publish_activations = bool(value)
        elif name == "activations_hz":
            self.act_period = 1.0 / value if value > 0 else float("inf")
        elif name == "save_every":
            self.save_every = int(value)
        elif name == "out":
            self.out = value
        elif name == "exit_when_trained":
            self.exit_when_trained = bool(value)
        elif name == "step_cap":
            self.perform.cap = int(value) or None
        elif name == "movement_time_allowance":
            self.perform.movement_time_allowance = float(value)
        elif name == "motor_readout":
            self.perform.motor_readout = _readout(value)
        elif name == "network_only":
            self.perform.network_only = bool(value)
        elif name == "winner_rule":
            self.winner.set(value)
        elif name == "readout":
            self.readout.set(value)

    def _check(self, name, value):
        if name == "winner_rule":
            self.winner.check(value)   # ValueError: the set is refused with its text
        elif name == "readout":
            self.readout.check(value)
        elif name == "out" and value:
            check_output(value, "parameter out")

    # ---------------------------------------------------------- teacher steps
    def _put(self, part, stamp, value):
        need_word = self.learning() or (self.recognising() and bool(self.episodes.numbered))
        step = self.pairer.put(part, stamp, value, need_word)
        if step is None or step.action is None:
            return  # incomplete, or a stop command: no demonstration
        if step.word == INJECTED:
            # the teacher's motion but not its demonstration: counted with the next learned
            # step (as a bag counts it), neither learned nor recognised
            if self.learning():
                self.injected += 1
            return
        if self.learning():
            self.learn(step)
        elif self.recognising():
            self.recognise(step)

    def _decoded(self, topic, msg, decode, cause):
        """``decode(msg)``, or ``BAD`` after counting and (throttled) warning of it."""
        self.health.took(topic)
        try:
            return decode(msg)
        except ValueError as exc:
            self.health.dropped(cause, f"{topic} dropped: {exc}")
            return BAD

    def on_teacher_pose(self, msg):
        pose = self._decoded(self.names[f"{self.teacher_ns}/pose"], msg, conv.pose_from_msg,
                             "bad teacher pose")
        if pose is not BAD:
            self._put("pose", conv.stamp_to_ns(msg.header.stamp), pose)

    def on_teacher_cmd(self, msg):
        action = self._decoded(self.names[f"{self.teacher_ns}/cmd_vel"], msg,
                               conv.twist_to_action,
                               "bad teacher twist")
        if action is not BAD:     # None (a stop) is no demonstration, but pairs its stamp
            self._put("cmd", conv.stamp_to_ns(msg.header.stamp), action)

    def on_teacher_word(self, msg):
        topic = self.names[f"{self.teacher_ns}/behaviour"]
        self.health.took(topic)
        word = conv.marker_word(msg).strip().lower()
        if word not in self.words:
            self.health.dropped("unknown teacher word", f"{topic} word "
                                f"{word[:40]!r} is not one of {list(self.words)}; step dropped")
            return
        stamp = conv.stamp_to_ns(msg.header.stamp)
        # before the pairing: completing the triple may recognise the step at once
        self.episodes.marker(stamp, int(msg.id))
        self._put("word", stamp, INJECTED if conv.marker_injected(msg) else word)

    def on_teacher_done(self, _msg):
        if self.recognising():
            self._publish_answers(self.episodes.done())

    # ---------------------------------------------------------- train
    def learn(self, step):
        injected, self.injected = self.injected, 0
        if self.learner.add(step.pose, step.action, step.word, injected_before=injected):
            self._after_block()
        if self.publish_activations:
            self.publish_views(vision_code_world(step.pose)[None], step.stamp,
                               motor=motor_code(step.action)[None],
                               language=language_code(step.word)[None])

    def _after_block(self):
        learned = self.learner.learned
        if self.save_every and learned - self.saved_at >= self.save_every:
            self.save()
        if self.learner.complete and not self.complete_said:
            self.complete_said = True
            self._say_map_choice()
            if learned != self.saved_at:
                self.save()
            if self.exit_when_trained and self.mode == "train":
                self.get_logger().info(f"training complete: {learned} steps learned; exiting "
                                       "(exit_when_trained)")
                request_stop()
                return
            self.get_logger().info(f"training complete: {learned} steps learned; the node "
                                   "keeps serving (recognise / perform on request)")

    def _say_map_choice(self):
        """Log which SOM map (``som_maps`` > 1) or single layer (``candidates`` > 1) was kept.

        And which SOM read-out the practice chose (``som_readout="practised"``).
        """
        for name, choice in self.model.choices().items():
            if name == "som_readout_choice":
                rows = ", ".join(f"{r} " + "/".join(f"{v:.2f}" for v in row)
                                 for r, row in choice["success"].items())
                self.get_logger().info(f"SOM read-out '{choice['readout']}' practised best: "
                                       f"{rows}")
                continue
            what = "SOM map" if name == "som_map_choice" else "candidate layer"
            rows = ", ".join("/".join(f"{v:.2f}" for v in row) for row in choice["success"])
            self.get_logger().info(
                f"{what} {choice['draw']} of {len(choice['success'])} kept: network-only "
                f"success {'/'.join(choice['words'])} in {choice['episodes']} practice "
                f"episodes per word (validation seed {choice['validation_seed']}): {rows}")

    def save(self):
        """Save the weights to ``out``; the reason (logged, throttled) if that failed, else None.

        A failed save (the disk full, the folder gone) keeps the node learning and serving
        and the weights in memory; the previous file stays intact and the next save retries.
        """
        if not self.out or not self.fitted():
            return None
        try:
            with self.winner.as_loaded(), self.readout.as_loaded():
                self.model.save(self.out)  # atomic: temporary file + rename
        except OSError as exc:
            failed = f"could not save {self.out}: {exc.strerror or exc}"
            self.get_logger().error(f"{failed}; the weights stay in memory, the next save "
                                    "tries again", throttle_duration_sec=30.0)
            return failed
        self.saved_at = self.learner.learned
        self.get_logger().info(f"saved {self.out} at step {self.saved_at}")
        return None

    # ---------------------------------------------------------- recognise
    def recognise(self, step):
        if not self.fitted():
            self.get_logger().warn("cannot recognise: the model is untrained (set weights "
                                   "or train first)", throttle_duration_sec=5.0)
            return
        vision, motor = vision_code_world(step.pose), motor_code(step.action)
        act = self.model.recognise(vision[None], motor[None])[0]    # language area (80,)
        word, _conf = decode_word(act, self.words)
        self.word_pub.publish(String(data=str(word)))
        marker = conv.behaviour_marker(str(word), step.stamp, step.pose)
        marker.ns = MARKER_NS["recognition"]
        self.recog_pub.publish(marker)
        self._publish_answers(self.episodes.step(step.stamp, act))
        if self.publish_activations:
            self.publish_views(vision[None], step.stamp, motor=motor[None])

    def _publish_answers(self, answers):
        for word in answers:
            self.behaviour_pub.publish(String(data=word))

    # ---------------------------------------------------------- live views
    def publish_views(self, vision, stamp_ns, motor=None, language=None):
        """The activation images of one step, stamped with that step's stamp (sim time)."""
        now = time.monotonic()
        if now - self.act_at < self.act_period or not self.fitted():
            return
        self.act_at = now
        stamp = conv.ns_to_stamp(int(stamp_ns))
        grid = tuple(int(v) for v in self.model.params["grid_shape"])
        h = self.model.hidden_activation(vision=vision, motor=motor, language=language)
        self.hidden_pub.publish(conv.activation_to_image(
            np.asarray(h[0]).reshape(grid), stamp, frame_id="student_hidden"))
        if self.som_pub is not None:
            s = self.model.hidden_activation(vision=vision, motor=motor, language=language,
                                             area="som")
            som_grid = tuple(int(v) for v in self.model.params["som_grid"])
            self.som_pub.publish(conv.activation_to_image(
                np.asarray(s[0]).reshape(som_grid), stamp, frame_id="student_som"))

    # ---------------------------------------------------------- perform
    def on_instruction(self, msg):
        self.health.took(self.names["instruction"])
        word = msg.data.strip().lower()
        try:
            self.start_task(word, None)
        except ValueError as exc:
            self.health.dropped("instruction not performed",
                                f"instruction {word[:40]!r} not performed: {exc}")

    def start_task(self, word, cap, network_only=False):
        """Perform ``word`` (a word on the topic or an action goal): ``(task id, results)``.

        ``network_only``: this task without the controller memories (an action goal's field).
        """
        if self.mode not in ("perform", "auto"):
            raise ValueError(f"mode is {self.mode!r} (set mode to perform or auto)")
        try:
            results = self.perform.instruct(word, self.words, cap, network_only)
        except ValueError:
            self._publish_results(self.perform.stop("bad instruction"))
            raise
        self._publish_results(results)
        self.get_logger().info(f"performing {word!r}")
        return self.perform.next_id - 1, results

    def cancel_task(self):
        """Stop the robot at once (a zero twist) and end the running behaviour."""
        results = self.perform.stop("canceled")
        last = self.perform.last
        if last is not None:
            self.perform.last = (last[0], last[1], None)   # a re-published pose: stay
            self.cmd_pub.publish(conv.action_to_twist(None, last[0], self.rate_hz))
        self._publish_results(results)
        return results

    def on_recognise(self, request, response):
        try:
            word, confidence, steps = self.episodes.recognise(int(request.last_n))
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            return response
        response.success, response.word = True, word
        response.confidence, response.steps = confidence, steps
        response.message = f"{word} from {steps} recognised steps"
        return response

    def on_save(self, _request, response):
        if not self.out or not self.fitted():
            response.success = False
            response.message = ("no weights to save: the model is untrained" if self.out else
                                "parameter out is empty: set out to a .npz path first")
            return response
        self.learner.flush()
        failed = self.save()
        response.success, response.message = failed is None, failed or self.out
        return response

    def _publish_results(self, results):
        self.action.finish(results)
        for result in results:
            self.get_logger().info(f"{result['word']!r} ended: {result}")
            self.done_pub.publish(String(data=json.dumps(result)))

    def on_my_pose(self, msg):
        stamp = msg.header.stamp
        pose = self._decoded(self.names["pose"], msg, conv.pose_from_msg, "bad student pose")
        if pose is BAD:
            return
        unapplied = self.perform.unapplied
        action, results = self.perform.on_pose(conv.stamp_to_ns(stamp), pose)
        self._publish_results(results)
        task = self.perform.task
        if task is not None and self.perform.unapplied > unapplied:
            self.get_logger().warning(
                f"perform {task[0]!r}: the robot stood still after its answer "
                f"({self.perform.unapplied} poses in a row, not counted as steps): waiting for "
                f"the sim to hear {self.cmd_pub.topic_name}", throttle_duration_sec=5.0)
        self.cmd_pub.publish(conv.action_to_twist(action, stamp, self.rate_hz))
        if task is not None and action is not None and not self.perform.repeated:
            self.action.feedback(task[3], task[1].steps, pose, action)
            if self.publish_activations:
                self.publish_views(vision_code_world(pose)[None], conv.stamp_to_ns(stamp),
                                   language=language_code(task[0])[None])

    def close(self):
        """Shutdown: learn what is buffered, save the weights."""
        self.learner.flush()
        if self.learner.learned != self.saved_at:
            self.save()


def main(args=None):
    """Entry point (``mirrorbot student`` and ``ros2 run mirrorbot_ros student``)."""
    return run_node(StudentNode, args, prog=PROG, summary=SUMMARY, params=PARAMS)


if __name__ == "__main__":
    raise SystemExit(main())
