# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The student node's logic, without ROS: pairing, online learning, episode answers, performing.

The student node (:mod:`mirrorbot_ros.student_node`) only turns messages into calls
of these classes and their answers back into messages; everything that decides
something lives here and is tested without DDS.

:class:`StreamLearner` is also the offline trainer's learner (``mirrorbot train``,
from the loop or from a bag), so a student that learned online from the live loop
and one trained offline on a recording of the same steps with the same seed end
with bit-identical weights: the same steps reach ``model.learn_block`` in the same
blocks.
"""
from __future__ import annotations

import hashlib
import time
from collections import Counter, OrderedDict, deque
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from mirrorbot_sim.arena import answer_not_applied, step_events
from mirrorbot_teacher.behaviours import EpisodeTracker

from .codes import INPUT_SIZE, WORDS, decode_word, encode, language_code, vision_code_world
from .models import RULES

#: The word part of a teacher step that was an injected recovery perturbation (the live
#: teacher's ``recovery`` parameter), not a demonstration: paired like any step, so its pose
#: and command are used up, then counted and not learned (online and from a bag alike).
INJECTED = "<injected perturbation>"

#: Steps per learned block.  Block boundaries are multiples of this count of steps learned,
#: online and offline alike (a boundary decides when the rates, the sleep centres and the HM
#: area's sparseness are refreshed, so both paths must cut the stream in the same places).
BLOCK = 1000


class StreamLearner:
    """Feeds a model a stream of demonstration steps in fixed blocks (online and offline).

    Parameters
    ----------
    model : a student model (``mirrorbot_student.models``)
        New or loaded; its ``n_steps_seen_`` (if any) is where the stream resumes.
    block : int
        Steps per learned block after the first (see :data:`BLOCK`).
    init_block : int or None
        Length of the very first block; default ``model.first_block(block)``: the model's
        ``init_block`` hyperparameter (at least ``block``) with ``init_from_data``, else
        ``block``.  Without it the learner also cuts the model's further leading blocks
        (``model.leading_blocks(block)``: a staggered layer's start, ``candidate_start``).

    Attributes
    ----------
    learned : int
        Steps the model has learned (buffered steps not counted).
    total : int
        Steps after which learning ends (``model.n_training_steps``: HM + SOM steps for the
        hierarchical model).

    The injected recovery perturbations watched before the learned steps (their
    ``injected_before`` counts) are summed in ``model.training_["teacher_injected_steps"]``
    (absent while none).
    """

    def __init__(self, model, block=BLOCK, init_block=None):
        data_init = bool(model.params.get("init_from_data"))
        leading = [int(n) for n in ((init_block,) if init_block is not None
                                    else model.leading_blocks(block))]
        if int(block) < 1 or min(leading) < 1:
            raise ValueError(f"block and init_block must be >= 1, got {block}, {leading[0]}")
        self.model = model
        self.block, self.init_block = int(block), leading[0]
        #: stream steps at which the leading blocks end (then every ``block`` steps)
        self._leading_ends = tuple(int(e) for e in np.cumsum(leading))
        self.total = int(model.n_training_steps)
        self.learned = int(getattr(model, "n_steps_seen_", 0))
        size = max(self.block, *leading)
        self._Z = np.empty((size, INPUT_SIZE), np.float32)
        self._changed = np.zeros(size, bool)
        # steps taken one by one are kept raw and encoded a block at a time, by the batch
        # encoder the offline path uses (its float rounding differs from the one-pose path)
        self._raw = []
        self._n = 0
        self._injected = 0        # injected steps watched before the buffered ones
        # the previous step's action (the motor-change flag of the next step) is saved with
        # the model, so a student restarted from its save goes on exactly
        self._prev_action = getattr(model, "training_", {}).get("prev_action")
        info = dict(getattr(model, "training_", {}), block=self.block, init_block=self.init_block)
        if data_init:
            info["init_from_data"] = model.init_source(self.init_block)
        model.training_ = info

    @property
    def complete(self):
        """All :attr:`total` steps are learned."""
        return self.learned >= self.total

    @property
    def pending(self):
        """Steps buffered but not learned yet."""
        return self._n

    def _boundary(self):
        """The step count at which the current block ends."""
        last = self._leading_ends[-1]
        if self.learned < last:
            end = next(e for e in self._leading_ends if e > self.learned)
        else:
            end = (self.learned - last) // self.block * self.block + last + self.block
        return min(end, self.total)

    def add(self, pose, action, word, injected_before=0):
        """Take one demonstration step (world pose, action 0..3, word).

        Returns True if a block was learned.

        Steps past :attr:`total` are ignored.  The motor-change flag (5x wake rate) compares
        with the previous step of the stream, as ``sequencer.demonstrations`` does.
        ``injected_before``: the injected perturbation steps watched since the previous one.
        """
        if self.learned + self._n >= self.total:
            return False
        self._injected += int(injected_before)
        self._raw.append((self._n, pose, int(action), word))
        self._changed[self._n] = self._prev_action is not None and action != self._prev_action
        self._prev_action = action
        self._n += 1
        if self.learned + self._n >= self._boundary():
            self.flush()
            return True
        return False

    def add_encoded(self, Z, motor_changed, progress=None, injected_before=None):
        """Learn an encoded stream ``Z (n, 180)``, ``motor_changed (n,)`` (the offline path).

        ``injected_before (n,)``: per step, as in :meth:`add` (None: none).
        """
        Z = np.asarray(Z, np.float32)
        changed = np.asarray(motor_changed, bool)
        i = 0
        while i < len(Z) and not self.complete:
            k = min(len(Z) - i, self._boundary() - self.learned - self._n)
            if injected_before is not None:
                self._injected += int(np.sum(injected_before[i:i + k]))
            self._Z[self._n:self._n + k] = Z[i:i + k]
            self._changed[self._n:self._n + k] = changed[i:i + k]
            self._n += k
            i += k
            if self.learned + self._n >= self._boundary():
                self.flush()
                if progress is not None:
                    progress(self.learned)
        return self

    def flush(self):
        """Learn the buffered steps now (a block boundary, or shutdown / a mode change)."""
        if not self._n:
            return
        if self._raw:
            rows = [r[0] for r in self._raw]
            self._Z[rows] = encode(np.array([r[1] for r in self._raw], np.float64),
                                   np.array([r[2] for r in self._raw]),
                                   np.array([r[3] for r in self._raw]))
            self._raw = []
        n, self._n = self._n, 0
        Z, changed = self._Z[:n].copy(), self._changed[:n].copy()
        self.model.learn_block(Z, changed)
        self.learned = int(self.model.n_steps_seen_)
        info = self.model.training_
        info["prev_action"] = self._prev_action
        if self._injected:
            info["teacher_injected_steps"] = info.get("teacher_injected_steps", 0) + self._injected
            self._injected = 0
        # a digest of every learned step, so two students can tell whether they saw the same
        # stream (and a difference of weights is then one of arithmetic, not of data)
        h = hashlib.sha1(bytes.fromhex(info.get("stream_sha1", "")))
        h.update(Z.tobytes())
        h.update(changed.tobytes())
        info["stream_sha1"] = h.hexdigest()


@dataclass(frozen=True)
class PairedStep:
    """One teacher step: the pose, the command that answered it and (if known) the word."""

    stamp: int
    pose: tuple
    action: int | None
    word: str | None


class StampPairer:
    """Pairs ``/teacher/pose``, ``/teacher/cmd_vel`` and ``/teacher/behaviour`` by equal stamp.

    Parameters
    ----------
    buffer : int
        Unmatched entries kept per part; the oldest are dropped beyond it.

    Attributes
    ----------
    dropped : collections.Counter
        Entries dropped, by cause: ``overflow`` (buffer full), ``stale`` (older than a
        completed step: stamps grow within a run, so they can never pair), ``repeated``
        (a part of a step already completed: a pose the sim re-published because an answer
        was late, and the teacher's second answer to it; learning it twice would count
        the step twice, which a recording, keyed by stamp, does not).
    """

    PARTS = ("pose", "cmd", "word")

    def __init__(self, buffer=1000):
        if int(buffer) < 1:
            raise ValueError(f"buffer must be >= 1, got {buffer}")
        self.buffer = int(buffer)
        self.tables = {part: OrderedDict() for part in self.PARTS}
        self.dropped = Counter()
        self.last = None          # stamp of the newest completed step

    def put(self, part, stamp, value, need_word):
        """Add one part of the step at ``stamp``; return the completed :class:`PairedStep` or None.

        ``need_word``: wait for the word before completing (learning needs it).
        """
        if self.last is not None and stamp <= self.last:
            self.dropped["repeated" if stamp == self.last else "stale"] += 1
            return None
        table = self.tables[part]
        table[stamp] = value
        while len(table) > self.buffer:
            table.popitem(last=False)
            self.dropped["overflow"] += 1
        return self._complete(stamp, need_word)

    def _complete(self, stamp, need_word):
        t = self.tables
        if stamp not in t["pose"] or stamp not in t["cmd"]:
            return None
        if need_word and stamp not in t["word"]:
            return None
        step = PairedStep(stamp, t["pose"].pop(stamp), t["cmd"].pop(stamp),
                          t["word"].pop(stamp, None))
        self.last = stamp
        for table in t.values():
            while table and next(iter(table)) < stamp:
                table.popitem(last=False)
                self.dropped["stale"] += 1
        return step


class EpisodeAnswers:
    """One recognised word per teacher episode, from the steps' language activations.

    The teacher numbers its episodes in the marker's id (0 = unnumbered, as in a
    generated bag).  Numbered: an episode's answer is given when the stamped stream
    moves on to the next episode (exact, however far the student lags behind);
    episodes without a recognised step get an empty answer, so there is one answer per
    teacher episode, in order.  Unnumbered: the answer is given at ``behaviour_done``.
    The answer is the word nearest the language activation averaged over the episode's
    steps (as ``mirrorbot evaluate`` scores episodes).
    """

    def __init__(self, buffer=1000, words=WORDS):
        self.buffer = int(buffer)
        self.words = tuple(words)     # the candidates an answer is decoded among
        self.recent = deque(maxlen=self.buffer)   # (episode, activation) of recent steps
        self.numbered = None          # markers carry ids? (None = no marker seen yet)
        self.episode_of = OrderedDict()
        self.current = None
        self._sum, self._n = None, 0

    def marker(self, stamp, episode):
        """A teacher marker: the step at ``stamp`` belongs to ``episode`` (0 = unnumbered)."""
        if self.numbered is None:
            self.numbered = bool(episode)
        if episode:
            self.episode_of[stamp] = int(episode)
            while len(self.episode_of) > 2 * self.buffer:
                self.episode_of.popitem(last=False)

    def step(self, stamp, activation):
        """A recognised step's language activation (80,); returns the answers now due."""
        answers = []
        episode = self.episode_of.pop(stamp, 0)
        if episode and episode != self.current:
            if self.current is not None:
                answers.append(self._answer())
            else:  # steps before the first numbered marker: of unknown episodes
                self._sum, self._n = None, 0
            answers += [""] * max(0, episode - (self.current or 0) - 1)
            self.current = episode
        self._sum = activation.copy() if self._sum is None else self._sum + activation
        self._n += 1
        self.recent.append((self.current, activation))
        return answers

    def recognise(self, last_n=0):
        """The word for the last ``last_n`` recognised steps (0 = those of the newest episode).

        Returns ``(word, confidence, steps)``; ``ValueError`` if there is no such step.
        """
        if not self.recent:
            raise ValueError("no teacher step has been recognised yet (mode recognise or auto, "
                             "with the teacher running)")
        if last_n:
            acts = [a for _, a in list(self.recent)[-int(last_n):]]
        else:
            newest = self.recent[-1][0]
            acts = [a for e, a in self.recent if e == newest]
        word, confidence = decode_word(np.mean(acts, axis=0), self.words)
        return str(word), float(confidence), len(acts)

    def done(self):
        """The teacher reported an episode's end: the answers now due (unnumbered only)."""
        return [self._answer()] if self.numbered is False else []

    def _answer(self):
        if not self._n:
            return ""
        word, _conf = decode_word(self._sum / self._n, self.words)
        self._sum, self._n = None, 0
        return str(word)


#: How the end reason of a behaviour whose answers never moved the robot begins.
NOT_APPLIED = "no answer applied"


class PerformLoop:
    """Drives the student's own robot through one instructed behaviour at a time.

    Every pose of the student's robot gets an answer (an action, or None = stop), so a
    lock-step sim is never left waiting.  A behaviour ends by the teacher's own criteria
    (:class:`~mirrorbot_teacher.behaviours.EpisodeTracker`), by a new instruction, or
    by :meth:`stop`; each end gives a result dict (word, success, steps, collisions,
    end_reason, task, and how it was performed: ``network_only`` = no controller memory was
    on, ``motor_readout``).

    Parameters
    ----------
    model : a fitted student model
    cap : int or None
        Step cap of a behaviour (None = the behaviour's ``STEP_CAP``).
    vocabulary : optional
        The words naming the behaviours (:class:`~mirrorbot_student.vocabulary.Vocabulary`);
        a word is performed with its own language code and judged by its behaviour's
        criteria.  None: each behaviour is named by itself.
    motor_readout : {None, 'argmax', 'sample'}
        The read-out of the behaviours started from now on (None: the model's own option);
        the saved model keeps its own.
    network_only : bool
        Perform the behaviours started from now on without the controller memories
        (``no_turn_reversal``, ``cycle_escape``) whatever the model's options; False: the
        model's own.  The saved model keeps its own.
    movement_time_allowance : float
        Seconds (of ``clock``) the robot may stand still under new poses although its answer
        moves it (the sim does not apply the answers) before the behaviour ends, as nav2's
        progress checker allows; the sim runs with the teacher at hundreds of poses a second,
        so a count of poses would not do.
    clock : callable
        Monotonic seconds (tests pass their own).
    """

    def __init__(self, model, cap=None, vocabulary=None, motor_readout=None,
                 network_only=False, movement_time_allowance=10.0, clock=time.monotonic):
        self.model, self.cap, self.vocabulary = model, cap, vocabulary
        self.motor_readout, self.network_only = motor_readout, bool(network_only)
        self.movement_time_allowance, self.clock = float(movement_time_allowance), clock
        self.still_since = None   # clock time of the first pose in a row the answer did not move
        self.task = None          # (word, EpisodeTracker, ActionMemory, task id)
        self.waiting = None       # (word, cap, task id, network_only) waiting for a pose
        self.next_id = 1          # id of the next instructed behaviour
        self.pose = None          # newest pose of the robot
        self.last = None          # (stamp, pose, action) of the last answer
        self._acted = False       # self.last is an action of the running task
        self.repeated = False     # the last on_pose was a re-published, already answered pose
        self.unapplied = 0        # poses in a row that the last answer did not move

    def instruct(self, word, words, cap=None, network_only=False):
        """Perform ``word`` next (at most ``cap`` steps, None = the loop's cap).

        ``network_only``: this behaviour without the controller memories, whatever
        :attr:`network_only` (False: as :attr:`network_only` says when it starts).

        Returns the results of what it interrupted.  The new behaviour's id is
        ``self.next_id - 1``; every result carries the ``task`` id it ends.

        Raises ``ValueError`` (the robot is stopped first) for a word outside ``words`` or
        without a phoneme code, or if the model is untrained.
        """
        results = []
        try:
            if word not in words:
                raise ValueError(f"unknown word {word!r}: this student knows {list(words)}")
            language_code(word)
            if not hasattr(self.model, "n_steps_seen_"):
                raise ValueError("the model is untrained (set weights or train first)")
        except ValueError:
            results += self.stop("bad instruction")
            self.waiting = None
            raise
        results += self.stop(f"new instruction {word!r}")
        task = (word, cap, self.next_id, bool(network_only))
        self.next_id += 1
        if self.pose is not None:   # it starts at the next pose: this one may be out of date
            self._start(task, self.pose)
        else:
            self.waiting = task
        return results

    def stop(self, why):
        """End the running behaviour (if any); returns its result as a one-element list."""
        if self.task is None:
            return []
        word, tracker, memory, task_id = self.task
        self.task = None
        return [{"word": word, "success": bool(tracker.success), "steps": tracker.steps,
                 "collisions": tracker.collisions, "end_reason": tracker.end_reason or why,
                 "task": task_id, "network_only": not memory.controller_on,
                 "motor_readout": memory.motor_readout}]

    def _start(self, task, pose):
        word, cap, task_id, alone = task
        self.waiting = None
        cap = cap or self.cap
        behaviour = word if self.vocabulary is None else self.vocabulary.behaviour_of(word)
        memory = self.model.new_memory(motor_readout=self.motor_readout,
                                       network_only=alone or self.network_only)
        self.task = (word, EpisodeTracker(behaviour, pose, cap=cap), memory, task_id)
        self._acted = False

    def _start_here(self, pose, fresh_memory=False):
        """Start the behaviour at ``pose``, the pose of its first answer.

        As an offline episode from there; ``fresh_memory``: the controller memories forget
        what they recorded (an answer given to a pose the robot was not at).
        """
        word, tracker, memory, task_id = self.task
        if fresh_memory:
            memory = self.model.new_memory(motor_readout=memory.motor_readout,
                                           network_only=not memory.controller_on)
            tracker = tracker.restarted_at(pose)
        elif tuple(float(v) for v in pose) != tuple(tracker.start_pose):
            tracker = EpisodeTracker(tracker.word, pose, cap=tracker.cap)
        self.task = (word, tracker, memory, task_id)
        self._acted = False

    def _account(self, pose):
        """``pose`` follows the running behaviour's last answer: count that step.

        Until the first step is counted, the behaviour's start is only a pose the robot was
        said to be at.  The newest pose when the word came can be out of date (a teleport
        whose new pose is still on its way), and a pose held back by the transport can even
        come after the word (its successors arrive with it).  So a pose the first answer
        cannot explain (:meth:`EpisodeTracker.unexplained`) starts the behaviour again here,
        and a goal met at the start is judged once the robot is seen to stay there.
        """
        tracker = self.task[1]
        prev_pose, prev_action = self.last[1], self.last[2]
        if tracker.unexplained(prev_pose, prev_action, pose):
            self._start_here(pose, fresh_memory=True)
            return []
        if tracker.done:
            return self.stop("goal met at the start")
        if tracker.update(pose, step_events(prev_pose, prev_action, pose)):
            return self.stop("done")
        return []

    def _answer_lost(self, pose):
        """Whether ``pose`` shows the sim stepped without the running behaviour's last answer.

        The robot stands where it was answered although the answer moves it
        (:func:`~mirrorbot_sim.arena.answer_not_applied`): the answer never reached the sim
        (a goal sent before the sim's reader of this robot's commands matched, or the robot
        out of the sim's lock-step loop) or came after the timer's step.
        """
        return (self.task is not None and self._acted
                and answer_not_applied(self.last[1], self.last[2], pose))

    def _answer_again(self, stamp, pose):
        """No step: the last answer again, as for a re-published pose (the memories keep it).

        Counted as steps, these poses were steps the robot never took (a 'go' of 2 steps ran
        to its cap).  Once the robot has stood still so for :attr:`movement_time_allowance`
        the behaviour ends, unsuccessful, saying so.
        """
        self.pose, action, results = pose, self.last[2], []
        self.unapplied += 1
        now = self.clock()
        if self.still_since is None:
            self.still_since = now
        if now - self.still_since > self.movement_time_allowance:
            results = self.stop(f"{NOT_APPLIED}: the robot stood still for "
                                f"{now - self.still_since:.1f} s, {self.unapplied} poses (is the "
                                "sim hearing this robot's cmd_vel?)")
            action = None
        self.last = (stamp, pose, action)
        return action, results

    def on_pose(self, stamp, pose):
        """The robot's pose at ``stamp``; returns ``(action or None, results)``.

        A pose re-published with the stamp already answered (the answer was lost) gets the
        same answer again (and sets :attr:`repeated`, so a caller reports each step once).
        A behaviour whose goal is met where it starts answers None (stay) and ends, with 0
        steps, at the next pose.
        """
        self.repeated = self.last is not None and stamp == self.last[0]
        if self.repeated:
            return self.last[2], []
        if self._answer_lost(pose):
            return self._answer_again(stamp, pose)
        results, self.unapplied, self.still_since = [], 0, None
        self.pose = pose
        if self.task is not None and self._acted:
            results += self._account(pose)
        if self.task is None and self.waiting is not None:
            self._start(self.waiting, pose)
        elif self.task is not None and not self._acted:
            self._start_here(pose)
        action = None
        if self.task is not None:
            if not self.task[1].done:
                vision = np.asarray(vision_code_world(pose), np.float32)
                action = int(self.model.act(vision, self.task[0], self.task[2]))
            self._acted = True
        self.last = (stamp, pose, action)
        return action, results


class LiveOption:
    """An inference-only option of the model as a live student parameter.

    The option is read only when the model answers (training never reads it), so a value
    set while the student runs applies at once to recognition and performance; ``'model'``
    is the model's own value.  :meth:`as_loaded` puts the model's own back around a save,
    so the saved model keeps it (as ``motor_readout`` and ``network_only`` are not saved).
    Subclasses name the parameter, its values and the model option behind it.

    Parameters
    ----------
    model : a student model
    """

    PARAM = ""              # the student's parameter
    CHOICES = ("model",)    # its values: the model's own, or one the option takes

    def __init__(self, model):
        self.model = model
        self.option = self.option_of(model)
        self.own_ = None if self.option is None else model.params[self.option]

    @staticmethod
    def option_of(model):
        """The model's hyperparameter behind the parameter, or None if it has none."""
        raise NotImplementedError

    def _not_here(self):
        return "the option"

    def check(self, value):
        """Raise ``ValueError`` (one line) for a value this model cannot take."""
        if value not in self.CHOICES:
            raise ValueError(f"parameter {self.PARAM}={value!r} is not valid: expected one of "
                             f"{list(self.CHOICES)}")
        if value != "model" and self.option is None:
            raise ValueError(f"parameter {self.PARAM}={value!r} is not valid for the "
                             f"{self.model.MODEL} model ({self._not_here()}): expected "
                             "'model'")
        if value != "model" and value not in RULES[self.option].choices:
            raise ValueError(f"parameter {self.PARAM}={value!r} is not valid for the "
                             f"{self.model.MODEL} model ({self.option}): expected one of "
                             f"{['model', *RULES[self.option].choices]}")

    def set(self, value):
        """Use ``value`` from now on (after :meth:`check`)."""
        self.check(value)
        if self.option is not None:
            self.model.params[self.option] = self.own_ if value == "model" else value

    @contextmanager
    def as_loaded(self):
        """Within the block the model has its own value (for saving it)."""
        if self.option is None:
            yield self.model
            return
        now = self.model.params[self.option]
        self.model.params[self.option] = self.own_
        try:
            yield self.model
        finally:
            self.model.params[self.option] = now


class WinnerRule(LiveOption):
    """The student's ``winner_rule`` parameter: the single layer's test-time winner, live."""

    PARAM = "winner_rule"
    CHOICES = ("model", *RULES["winner_rule"].choices)

    @staticmethod
    def option_of(model):
        return "winner_rule" if "winner_rule" in model.PAPER else None

    def _not_here(self):
        return "a single-layer option"


class Readout(LiveOption):
    """The student's ``readout`` parameter: the kept map's units answer, or every map's.

    For a model that holds several maps: ``candidate_readout`` of the single layer ('kept',
    'union'), ``som_readout`` of the hierarchical model (also 'mean' and 'practised');
    'hm-pick' has neither.
    """

    PARAM = "readout"
    CHOICES = ("model", *RULES["som_readout"].choices)

    @staticmethod
    def option_of(model):
        for option in ("candidate_readout", "som_readout"):
            if option in model.PAPER:
                return option
        return None

    def _not_here(self):
        return "it answers with one map"
