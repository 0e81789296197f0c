# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The teacher's episode bookkeeping, without ROS (the teacher node's logic).

:class:`Performer` turns words and poses into answers and status reports:

* **Words.**  Anyone may tell the teacher a word (the instructor or a user by hand, on
  ``/teacher/word``).  A word is performed from the teacher's current pose; a *different*
  word during a behaviour interrupts it (the interrupted episode has no end report and
  the new one starts at the next pose); the *same* word as the running (or about to
  start) behaviour is a duplicate and ignored, so a repeated, re-issued or stale copy
  never restarts a behaviour.  An unknown word raises ``ValueError``.
* **Holding.**  With no behaviour running (none told yet, or the last one ended) the
  teacher does not answer; it keeps the newest pose and answers it as soon as a word
  arrives.  So every command belongs to a behaviour.
* **Steps.**  Each pose is where the last action took the robot: the step's events are
  re-derived with the arena's motion model (``step_events``) and fed to the episode's
  :class:`~mirrorbot_teacher.behaviours.EpisodeTracker`; a pose stamp already answered
  (the sim re-published it: our answer was lost) gets the same answer again.  A pose the
  episode's first answer cannot explain (``EpisodeTracker.unexplained``: the held pose was
  delivered late, a reset's pose behind it) restarts the episode there, once, under its
  number.
* **Status.**  Every transition yields a status report (``status()``): which teacher
  (``teacher``, a random id per process, so a restarted teacher is told apart), its
  ``episode`` number (1, 2, ...), the ``word``, ``state`` (``idle`` | ``running`` |
  ``ended``) and, once ended, ``end_reason``, ``success``, ``steps``; the step ``cap``.
  The instructor follows these reports (:mod:`mirrorbot_teacher.instructor`).
* **Recovery perturbations** (``perturb`` > 0, the live counterpart of the loop's
  recovery demonstrations): a step's answer is then sometimes a random action, repeated
  for a run (:class:`~mirrorbot_teacher.sequencer.Perturbation`, the loop's rule), and
  marked ``demonstrated=False``; the teacher demonstrates the way back from where it
  leads. The student learns only the demonstrated steps.
"""
from __future__ import annotations

import uuid
from dataclasses import dataclass, field

import numpy as np

from mirrorbot_sim.arena import step_events
from mirrorbot_teacher.behaviours import STEP_CAP, EpisodeTracker, check_word, fast_teacher_action
from mirrorbot_teacher.sequencer import Perturbation


@dataclass
class Answer:
    """One command: answer the pose of ``stamp_ns`` with ``action`` for ``word``."""

    stamp_ns: int
    pose: tuple
    action: int
    word: str
    episode: int
    #: False for an injected recovery perturbation (not a demonstration)
    demonstrated: bool = True


@dataclass
class Reply:
    """What one input made the teacher do."""

    answer: Answer | None = None
    #: status reports of the transitions, in order (each to be published)
    statuses: list = field(default_factory=list)
    #: trackers of the episodes that ended (each a ``behaviour_done``)
    ended: list = field(default_factory=list)
    #: (old word, new word) when a word interrupted a running behaviour
    interrupted: tuple | None = None
    duplicate: bool = False


class Performer:
    """The teacher's episodes (see the module docstring).

    Parameters
    ----------
    cap : int or None
        Step cap of every episode; None = each behaviour's ``STEP_CAP``.
    session : str, optional
        This teacher's id in its status reports (default: random).
    vocabulary : optional
        The words naming the behaviours (``mirrorbot_student.vocabulary.Vocabulary``, or any
        object with its ``behaviour_of(word)``); None: each behaviour is named by itself.
        A told word is performed as its behaviour; the markers and reports carry the word.
    perturb : float
        Per-step probability of answering with a random action instead (a recovery
        perturbation, ``Answer.demonstrated`` False); 0 = never (no random draw at all).
    perturb_run : float
        Mean number of steps such an action is repeated (>= 1); a run ends with its episode.
    seed : int, optional
        Seeds the perturbations' generator (``np.random.default_rng``).
    """

    def __init__(self, cap=None, session=None, vocabulary=None, perturb=0.0, perturb_run=1.0,
                 seed=None):
        self.perturbation = Perturbation(perturb, perturb_run, np.random.default_rng(seed))
        self.cap = cap
        self.session = session or uuid.uuid4().hex[:8]
        self.vocabulary = vocabulary
        self.word = None            # the word of the running (or last started) episode
        self.ended_word = None      # the word of the last ended episode
        self.tracker = None         # the running episode; None = holding
        self.next_word = None       # word to start at the next pose
        self.pending = None         # (stamp ns, pose): newest pose not answered (holding)
        self.last = None            # Answer: the last command
        self.last_in_episode = False
        self.episode = 0
        self._ended = None          # the last ended tracker

    # ------------------------------------------------------------ reports
    def cap_of(self, behaviour):
        return int(self.cap) if self.cap else STEP_CAP[behaviour]

    def behaviour(self, word):
        """The behaviour a told word names; ValueError (naming the words) if none."""
        if self.vocabulary is None:
            return check_word(word)
        return self.vocabulary.behaviour_of(word)

    def status(self):
        """The current status report (a JSON-able dict)."""
        s = {"teacher": self.session, "episode": self.episode}
        if self.tracker is not None:
            t = self.tracker
            s.update(word=self.word, behaviour=t.word, state="running", steps=t.steps,
                     cap=t.cap)
        elif self._ended is not None:
            t = self._ended
            s.update(word=self.ended_word, behaviour=t.word, state="ended", steps=t.steps,
                     cap=t.cap,
                     end_reason=t.end_reason, success=bool(t.success))
        else:
            s.update(word="", state="idle")
        return s

    def set_cap(self, cap):
        """A new step cap (None = the behaviours' own), for this episode and the next ones."""
        self.cap = cap
        if self.tracker is not None:
            self.tracker.cap = self.cap_of(self.tracker.word)

    # ------------------------------------------------------------ inputs
    def on_word(self, word):
        """A told word (stripped, lower case); ValueError if it names no behaviour."""
        self.behaviour(word)
        reply = Reply()
        current = self.word if self.tracker is not None else self.next_word
        if word == current:
            reply.duplicate = True
            return reply
        if self.pending is not None:
            # Holding at a known pose: start there and answer it now.
            stamp, pose = self.pending
            self._start(word, pose, reply)
            if self.tracker is not None:
                self.pending = None
                reply.answer = self._answer(stamp, pose)
            return reply
        if self.tracker is not None:
            reply.interrupted = (self.word, word)
            self.tracker = None
        # No pose yet (or our last command is in flight): start at the next pose.
        self.next_word = word
        return reply

    def on_pose(self, stamp_ns, pose):
        """A pose of the teacher's robot; the Reply (``answer`` None = holding)."""
        reply = Reply()
        if self.last is not None and stamp_ns == self.last.stamp_ns:
            reply.answer = self.last   # the sim re-published a pose we answered: send again
            return reply
        if self.tracker is not None and self.last_in_episode:
            # This pose is where our last action took the robot: account for that step.
            prev, action = self.last.pose, self.last.action
            if self.tracker.unexplained(prev, action, pose):
                self._restart_here(pose, reply)
            elif self.tracker.update(pose, step_events(prev, action, pose)):
                self._finish(reply)
        if self.tracker is None and self.next_word is not None:
            word, self.next_word = self.next_word, None
            self._start(word, pose, reply)
        if self.tracker is None:
            self.pending = (stamp_ns, pose)   # hold: answered when the next word arrives
            return reply
        self.pending = None
        reply.answer = self._answer(stamp_ns, pose)
        return reply

    # ------------------------------------------------------------ internals
    def _start(self, word, pose, reply):
        behaviour = self.behaviour(word)
        self.tracker = EpisodeTracker(behaviour, pose, cap=self.cap_of(behaviour))
        self.word = word
        self.last_in_episode = False
        self.perturbation.reset()
        self.episode += 1
        reply.statuses.append(self.status())
        if self.tracker.done:  # goal already met at the start (a 0-step episode)
            self._finish(reply)

    def _restart_here(self, pose, reply):
        """The first answer was given to a pose the robot had left: the episode starts here.

        The pose held when the word came can be one the transport delivered late, its
        successors (a reset's pose) right behind it, so our first answer never moved the
        robot; the episode keeps its number and is judged from here, once.
        """
        self.tracker = self.tracker.restarted_at(pose)
        self.last_in_episode = False
        if self.tracker.done:  # goal already met here (a 0-step episode)
            self._finish(reply)

    def _finish(self, reply):
        self._ended, self.tracker = self.tracker, None
        self.ended_word = self.word
        reply.ended.append(self._ended)
        reply.statuses.append(self.status())

    def _answer(self, stamp_ns, pose):
        action = self.perturbation.draw()
        demonstrated = action is None
        if demonstrated:
            action = fast_teacher_action(self.tracker.word, pose)   # the behaviour's rule
        self.last = Answer(stamp_ns, pose, action, self.word, self.episode, demonstrated)
        self.last_in_episode = True
        return self.last
