# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The teacher's loop: go -> pick -> lift -> go ... as a stream of demonstration steps.

As in the paper (section 5), the teacher performs its behaviours one after
another in a loop; each behaviour starts where the previous one ended.  A
behaviour that fails (step cap reached) does not stop the loop: the next one
simply starts from wherever the robot is.

Options
-------
``p_restart``
    At the start of every cycle (before each 'go') the robot is put at a fresh
    uniformly random pose with this probability (the very first cycle always
    starts from a random pose unless ``start_pose`` is given).  Widens the set of
    states the student sees.
``vocabulary``
    Which word names each behaviour (``mirrorbot_student.vocabulary.Vocabulary``: anything
    with ``word_for(behaviour, episode, rng)``, ``rng(seed)`` and ``max_word_length``).  The
    behaviours, their rules and their criteria stay go / pick / lift; only the word said
    (``DemoStep.word``) changes.  Its draws come from a generator of its own, so the stream
    of poses and actions is the same whatever the vocabulary.  ``None`` (the default): each
    behaviour is named by itself, as before.
``perturb``
    Probability, per step, of injecting a uniformly random action instead of
    the teacher's.  Such a step is marked ``teacher=False`` (it is not a
    demonstration and :func:`demonstrations` leaves it out by default); the
    teacher's recovery from the perturbed state is demonstrated as usual.  This
    is the classic remedy for imitation's covariate shift (the student later
    meets states the perfect teacher never visits).
``perturb_run``
    Mean length of such a perturbation: the injected action is repeated for a
    geometric number of steps with this mean (1, the default: single steps; a run
    ends with its episode). Runs push the robot far off the teacher's path, up to and
    along the walls, so the teacher also demonstrates the way back from there.

One ``np.random.Generator`` (from ``seed``) makes every draw, so a seed fixes
the whole stream.

Speed: the loop produces the student's ~500k training steps, so one step is
done in plain-float Python (:func:`mirrorbot_sim.arena.fast_step`,
:func:`mirrorbot_sim.frame.fast_coded_state`, the scalar twins of ``step_world`` and
``perceived_bins``); about 4x faster than going through ``Arena.step`` with
one-element arrays.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mirrorbot_sim.arena import (
    Events, fast_docked, fast_step, random_pose, validate_action, validate_pose,
)
from mirrorbot_sim.frame import fast_coded_state

from .behaviours import WORDS, EpisodeTracker, action_table


def check_perturbation(p, run, names=("perturb", "perturb_run")):
    """ValueError naming the parameter (``names``: how the caller calls them) if out of range.

    ``p`` is a per-step probability in [0, 1]; ``run`` a mean run length >= 1.
    """
    if not 0.0 <= float(p) <= 1.0:
        raise ValueError(f"{names[0]} must be a probability in [0, 1], got {p!r}")
    if not float(run) >= 1.0:
        raise ValueError(f"{names[1]} must be a mean run length >= 1, got {run!r}")


class Perturbation:
    """Recovery perturbations: which steps get a random action instead of the teacher's.

    The one rule of the loop (:class:`Sequencer`) and of the live teacher
    (:class:`mirrorbot_teacher.performer.Performer`), drawn from the caller's generator.

    Parameters
    ----------
    p : float
        Per-step probability of starting a perturbation, in [0, 1].
    run : float
        Mean number of steps the injected action is repeated (>= 1; 1 = single steps).
    rng : np.random.Generator
        The caller's generator (the loop's one generator keeps its stream as it was).
    """

    def __init__(self, p, run, rng):
        check_perturbation(p, run)
        self.p, self.run, self.rng_ = float(p), float(run), rng
        self._left, self._action = 0, None

    def reset(self):
        """End a running perturbation (a run ends with its episode)."""
        self._left = 0

    def draw(self):
        """The injected action of this step (0..3), or None: the teacher acts."""
        if self._left > 0:
            self._left -= 1
            return self._action
        if self.p > 0.0 and self.rng_.random() < self.p:
            action = int(self.rng_.integers(4))
            if self.run > 1.0:      # no draw at 1: the streams of before stay as they were
                self._left = int(self.rng_.geometric(1.0 / self.run)) - 1
                self._action = action
            return action
        return None


@dataclass(frozen=True)
class DemoStep:
    """One step of the loop.

    Attributes
    ----------
    pose : tuple of 3 float
        World pose ``(X, Y, theta)`` at which ``action`` was taken.
    action : int
        Motor action (``FORWARD=0, BACKWARD=1, TURN_RIGHT=2, TURN_LEFT=3``).
    word : str
        The word said for the behaviour (the behaviour itself without a vocabulary).
    episode : int
        Index of the behaviour episode in the stream (0, 1, ...).
    t : int
        Step index within the episode.
    teacher : bool
        False for an injected random (perturbation) action.
    """

    pose: tuple
    action: int
    word: str
    episode: int
    t: int
    teacher: bool = True
    behaviour: str | None = None


@dataclass(frozen=True)
class EpisodeSummary:
    """A finished behaviour episode of the loop (``Sequencer.completed_``)."""

    word: str
    episode: int
    start_pose: tuple
    end_pose: tuple
    success: bool
    steps: int
    collisions: int
    end_reason: str


class Sequencer:
    """The go -> pick -> lift loop, yielding :class:`DemoStep` s.

    Parameters
    ----------
    seed : int, optional
        Seeds the one generator (start poses, restarts, perturbations).
    p_restart : float
        Probability of a fresh random pose at the start of each cycle.
    perturb : float
        Per-step probability of a random, non-demonstration action.
    perturb_run : float
        Mean number of steps the injected action is repeated (>= 1; 1 = single steps).
    start_pose : sequence of 3 floats, optional
        World pose of the first cycle (random when omitted).
    words : sequence of str
        The loop order (default ``WORDS``, i.e. go, pick, lift); e.g. ``("pick",)``
        with ``p_restart=1.0`` gives 'pick' alone from random poses (the paper's
        HM-area experiment).  After a full round of 0-step episodes (every goal
        already met) the robot is moved to a random pose.
    vocabulary : Vocabulary, optional
        The words naming the behaviours (module docstring); ``None``: the behaviours' names.

    Attributes
    ----------
    pose_ : tuple of 3 float
        The robot's current world pose.
    completed_ : list of EpisodeSummary
        Episodes finished so far (includes 0-step episodes whose goal held at the start).
    """

    def __init__(self, seed=None, p_restart=0.1, perturb=0.0, start_pose=None, words=WORDS,
                 vocabulary=None, perturb_run=1.0):
        if not 0.0 <= float(p_restart) <= 1.0:
            raise ValueError(f"p_restart must be a probability in [0, 1], got {p_restart!r}")
        words = tuple(words)
        if not words or any(w not in WORDS for w in words):
            raise ValueError(f"words must be a non-empty sequence of {WORDS}, got {words!r}")
        if words[0] != "go" and "go" in words:
            raise ValueError(f"the loop must start with 'go', got {words!r}")
        self.seed = seed
        self.p_restart = float(p_restart)
        self.start_pose = None if start_pose is None else validate_pose(start_pose, "start_pose")
        self.words = words
        self.rng_ = np.random.default_rng(seed)
        self._perturbation = Perturbation(perturb, perturb_run, self.rng_)
        self.pose_ = self.start_pose if self.start_pose is not None else random_pose(self.rng_)
        self.completed_ = []
        self._word_index = -1
        self._episode = -1
        self._tracker = None
        self._zero_run = 0
        self._tables = {w: action_table(w) for w in set(words)}
        self.vocabulary = vocabulary
        self._said = None
        if vocabulary is not None:
            self.vocab_rng_ = vocabulary.rng(seed)
            self._said_count = {w: 0 for w in words}

    def _start_next_episode(self):
        self._perturbation.reset()          # a perturbation run ends with its episode
        self._word_index = (self._word_index + 1) % len(self.words)
        word = self.words[self._word_index]
        restart = (
            self._word_index == 0 and self._episode >= 0 and self.rng_.random() < self.p_restart
        )
        # A loop without 'go' (e.g. words=('pick',)) would otherwise repeat 0-step episodes
        # at the goal for ever: after a whole round of them, restart at a random pose.
        if restart or self._zero_run >= len(self.words):
            self.pose_ = random_pose(self.rng_)
            self._zero_run = 0
        self._episode += 1
        self._tracker = EpisodeTracker(word, self.pose_)
        if self.vocabulary is not None:
            self._said = self.vocabulary.word_for(word, self._said_count[word], self.vocab_rng_)
            self._said_count[word] += 1
        self._state = fast_coded_state(*self.pose_)
        if self._tracker.done:  # goal already met at the start (0 steps)
            self._zero_run += 1
            self._record()
        else:
            self._zero_run = 0

    def _record(self):
        tr = self._tracker
        self.completed_.append(EpisodeSummary(
            word=tr.word, episode=self._episode, start_pose=tr.start_pose,
            end_pose=self.pose_, success=tr.success, steps=tr.steps,
            collisions=tr.collisions, end_reason=tr.end_reason))

    @property
    def word(self):
        """The behaviour currently being performed (None before the first step)."""
        return None if self._tracker is None else self._tracker.word

    def step(self):
        """Perform one step of the loop and return it as a :class:`DemoStep`."""
        while self._tracker is None or self._tracker.done:
            self._start_next_episode()
        tr = self._tracker
        pose = self.pose_
        action = self._perturbation.draw()
        teacher = action is None
        if teacher:
            action = int(self._tables[tr.word][self._state])
        t = tr.steps
        X, Y, th, collided = fast_step(*pose, validate_action(action))
        self.pose_ = (X, Y, th)
        self._state = fast_coded_state(X, Y, th)
        events = Events(collision=collided, target_reached=fast_docked(X, Y, th))
        if tr.update(self.pose_, events, state=self._state):
            self._record()
        return DemoStep(pose=pose, action=action, word=self._said or tr.word,
                        episode=self._episode, t=t, teacher=teacher, behaviour=tr.word)

    def steps(self, n):
        """Yield the next ``n`` steps of the loop (perturbation steps included)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a non-negative integer number of steps, got {n!r}")
        for _ in range(int(n)):
            yield self.step()


def demonstrations(n_steps, seed=None, include_perturbations=False, **options):
    """A stream of ``n_steps`` demonstration steps as arrays (for training the student).

    Parameters
    ----------
    n_steps : int
        Number of steps returned (teacher steps only unless ``include_perturbations``).
    seed : int, optional
        Seeds the :class:`Sequencer`.
    include_perturbations : bool
        Also return the injected random steps (marked ``teacher=False``).
    **options
        Passed to :class:`Sequencer` (``p_restart``, ``perturb``, ``perturb_run``,
        ``start_pose``, ``words``, ``vocabulary``).

    Returns
    -------
    dict of ndarray
        ``pose`` (n, 3) world X, Y, theta; ``action`` (n,) int; ``word`` (n,) str;
        ``episode`` (n,) int; ``t`` (n,) int step within the episode;
        ``teacher`` (n,) bool; ``motor_changed`` (n,) bool: the teacher's action
        differs from that of its previous teacher step in the stream
        (False for the first step).  With a ``vocabulary`` also ``behaviour`` (n,) str
        (``word`` then holds the word said).
    """
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 0:
        raise ValueError(f"n_steps must be a non-negative integer, got {n_steps!r}")
    seq = Sequencer(seed, **options)
    n = int(n_steps)
    pose = np.empty((n, 3))
    action = np.empty(n, dtype=np.int64)
    episode = np.empty(n, dtype=np.int64)
    t = np.empty(n, dtype=np.int64)
    teacher = np.empty(n, dtype=bool)
    vocabulary = options.get("vocabulary")
    width = 4 if vocabulary is None else max(4, int(vocabulary.max_word_length))
    word = np.empty(n, dtype=f"<U{width}")
    behaviour = np.empty(n, dtype="<U4") if vocabulary is not None else None
    i = 0
    while i < n:
        s = seq.step()
        if not s.teacher and not include_perturbations:
            continue
        pose[i] = s.pose
        action[i], episode[i], t[i], teacher[i], word[i] = (
            s.action, s.episode, s.t, s.teacher, s.word
        )
        if behaviour is not None:
            behaviour[i] = s.behaviour
        i += 1
    motor_changed = np.zeros(n, dtype=bool)
    # Compare each teacher step with the previous teacher step (perturbations skipped).
    idx = np.flatnonzero(teacher)
    if len(idx) > 1:
        motor_changed[idx[1:]] = action[idx[1:]] != action[idx[:-1]]
    out = {"pose": pose, "action": action, "word": word, "episode": episode, "t": t,
           "teacher": teacher, "motor_changed": motor_changed}
    if behaviour is not None:
        out["behaviour"] = behaviour
    return out
