# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The instructor's sequencing, without ROS (the language node's logic).

The instructor tells the teacher words (go -> pick -> lift -> go ...) and **follows what
the teacher reports**, not what it told: the teacher's status reports
(:meth:`mirrorbot_teacher.performer.Performer.status`: teacher id, episode number, word,
state ``idle`` | ``running`` | ``ended``) decide the next word.  The rules:

* ``ended`` (episode ``e`` of teacher ``T``, word ``w``), the first report of ``(T, e)``:
  tell the word after ``w`` in ``words`` (``words[0]`` if ``w`` is not in the list).
  Before ``words[0]`` the teacher is reset to a random pose with probability
  ``p_restart`` (as the offline ``Sequencer``); a repeated report of the same ``(T, e)``
  is a duplicate and ignored, so each behaviour is followed by exactly one word.
* ``running`` a word other than the one told: a word from elsewhere interrupted ours;
  warned (with a count) and accepted: when that behaviour ends, the loop goes on after
  *its* word.
* ``idle`` (a teacher just started, e.g. restarted): tell the current word again
  (``words[0]`` if nothing was told yet).
* No report at all: wait for one.  A teacher that runs has a latched report, so a
  (restarted) instructor hears its state as soon as discovery matched them -- under load
  that took up to a second here; telling ``words[0]`` before would break the cycle (a
  teacher holding after 'pick' would be told 'go').  So ``words[0]`` is told blind only
  ``start_wait`` s after start when no teacher is known (``teacher_known``: the node
  passes whether a ``/teacher/status`` publisher is in the graph; a teacher that starts
  later hears the word, latched, and reports ``idle`` anyway), and the watchdog's
  ``timeout()`` after start when one is known but its report never came (lost).
* **Timeout**: no new report for the step cap of the behaviour under way (the teacher's
  reported ``cap``, else ``STEP_CAP``) at ``rate_hz``, plus ``margin`` s, since the last
  word or report (only ``margin`` s when the teacher holds after an ended behaviour: a
  word it hears starts at once): the told word is re-issued (warned, counted).  The
  teacher ignores a copy of the word it is performing, so a re-issue never restarts a
  behaviour; it only heals a word that was lost.

Times are seconds on a monotonic clock of the caller's (the node passes the steady
clock: with ``use_sim_time`` a paused /clock must not stop the watchdog).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mirrorbot_teacher.behaviours import STEP_CAP, check_word


@dataclass(frozen=True)
class Tell:
    """Publish ``word`` on the teacher's word topic."""

    word: str
    why: str


@dataclass(frozen=True)
class Reset:
    """Ask the sim to put the teacher at a random pose, then call ``after_reset``."""


@dataclass(frozen=True)
class Note:
    """Log ``text``; ``cause`` groups warnings for throttling and counting."""

    cause: str
    text: str
    level: str = "warning"


STATES = ("idle", "running", "ended")


class Instructor:
    """The instructor (see the module docstring).

    Parameters
    ----------
    words : sequence of str
        The loop, in order (non-empty, each a behaviour).
    p_restart : float
        Probability of a teacher reset before each ``words[0]`` (not the first).
    seed : int
        Seed of the reset draws.
    episodes : int
        Stop instructing after this many ended behaviours (0 = never).
    rate_hz, margin : float
        The timeout is ``cap / rate_hz + margin`` seconds.
    start_wait : float
        Seconds to wait for a first teacher report before telling ``words[0]`` when no
        teacher is known (``tick(teacher_known=False)``).
    vocabulary : optional
        The words naming the behaviours (``mirrorbot_student.vocabulary.Vocabulary``: its
        ``behaviour_of``, ``word_for`` and ``rng``); each new behaviour is told by the word
        its rule picks (a re-issue repeats the word told), the teacher's reports are read
        by their behaviour.  None: each behaviour is told by its own name.

    ``words`` (the loop) are behaviours; :class:`Tell` carries the word said.
    """

    def __init__(self, words=("go", "pick", "lift"), p_restart=0.1, seed=0, episodes=0,
                 rate_hz=10.0, margin=2.0, start_wait=3.0, now=0.0, vocabulary=None):
        self.set_words(words)
        self.vocabulary = vocabulary
        self.vocab_rng = None if vocabulary is None else vocabulary.rng(int(seed))
        self.said = None            # the word said for the behaviour last told
        self.told_of = {}           # behaviour -> how many times a new word was drawn for it
        self.p_restart, self.episodes = float(p_restart), int(episodes)
        self.rate_hz, self.margin, self.start_wait = float(rate_hz), float(margin), \
            float(start_wait)
        self.rng = np.random.default_rng(int(seed))
        self.started_at = self.progress_at = float(now)
        self.told = None            # the behaviour last told
        self.tells = 0
        self.teacher = None         # id of the teacher whose reports we follow
        self.state = None           # its last report
        self.handled = None         # (teacher, episode) of the last ended report acted on
        self.ended = 0              # behaviours ended (and followed)
        self.waiting_reset = False
        self.stopped = False

    def set_words(self, words):
        words = [str(w) for w in words]
        if not words:
            raise ValueError("words=[] must list at least one behaviour")
        for w in words:
            check_word(w)
        self.words = words

    def successor(self, word):
        if word in self.words:
            return self.words[(self.words.index(word) + 1) % len(self.words)]
        return self.words[0]

    def timeout(self):
        """Seconds without a report after which the told word is re-issued.

        The step cap of the running behaviour at ``rate_hz`` plus ``margin``; only ``margin``
        while the teacher holds after an ended behaviour (a word it hears starts at once).
        """
        s = self.state or {}
        if s.get("state") == "ended":
            return self.margin
        running = s.get("state") == "running"
        cap = (s.get("cap") if running else None) or STEP_CAP.get(
            self.behaviour_of(s) if running else self.told, max(STEP_CAP.values()))
        return cap / self.rate_hz + self.margin

    def behaviour_of(self, status):
        """The behaviour of a report (its ``behaviour``, else the behaviour of its word)."""
        if status.get("behaviour"):
            return status["behaviour"]
        word = status.get("word")
        if self.vocabulary is None or not word:
            return word
        try:
            return self.vocabulary.behaviour_of(word)
        except ValueError:
            return word

    def word_for(self, behaviour, again):
        """Return the word to say for ``behaviour``.

        The one said before when ``again`` (a re-issue of the same behaviour), else the
        vocabulary rule's next word.
        """
        if again and self.said is not None and behaviour == self.told:
            return self.said
        if self.vocabulary is None:
            return behaviour
        n = self.told_of.get(behaviour, 0)
        self.told_of[behaviour] = n + 1
        return self.vocabulary.word_for(behaviour, n, self.vocab_rng)

    # ------------------------------------------------------------ inputs
    def _tell(self, behaviour, why, now, again=False):
        word = self.word_for(behaviour, again)
        self.told, self.said, self.progress_at = behaviour, word, now
        self.tells += 1
        return [Tell(word, why)]

    def on_status(self, s, now):
        """A teacher status report (a dict); the actions to take."""
        if not (isinstance(s, dict) and s.get("state") in STATES and "teacher" in s
                and isinstance(s.get("episode"), int)):
            return [Note("bad_status", f"teacher status {str(s)[:80]!r} is no status; ignored")]
        out = []
        if s["teacher"] != self.teacher:
            if self.teacher is not None:
                out.append(Note("teacher_restarted", f"teacher {s['teacher']} replaces "
                                f"{self.teacher} (restarted?); following it", "info"))
            self.teacher = s["teacher"]
        self.state, self.progress_at = s, now
        if self.stopped or self.waiting_reset:
            return out
        if s["state"] == "idle":
            return out + self._tell(self.told or self.words[0], "teacher idle", now,
                                    again=True)
        if s["state"] == "running":
            if self.told is None:
                # a fresh instructor meets a behaviour: adopt it (the watchdog re-issues it
                # if its end report is lost)
                self.told, self.said = self.behaviour_of(s), s["word"]
                return out
            if s["word"] != self.said:
                out.append(Note("word_from_elsewhere", f"the teacher performs {s['word']!r} "
                                f"(episode {s['episode']}), not the {self.said!r} told: a word "
                                "from elsewhere, accepted; the loop goes on after it"))
            return out
        key = (s["teacher"], s["episode"])
        if key == self.handled:
            return out   # a duplicate report: already followed
        self.handled = key
        self.ended += 1
        if self.episodes and self.ended >= self.episodes:
            self.stopped = True
            return out + [Note("done", f"{self.ended} behaviours ended; done", "info")]
        behaviour = self.successor(self.behaviour_of(s))
        if behaviour == self.words[0] and self.rng.random() < self.p_restart:
            self.waiting_reset = True
            self.told, self.said = behaviour, None
            return out + [Reset()]
        return out + self._tell(behaviour, f"after {s['word']!r}", now)

    def after_reset(self, now, ok=True):
        """The reset answered (``ok``), failed or timed out: tell the word."""
        if not self.waiting_reset:
            return []
        self.waiting_reset = False
        out = [] if ok else [Note("reset_failed", "the sim's reset did not answer; "
                                  "going on without reset")]
        return out + self._tell(self.told, "after the reset", now)

    def tick(self, now, teacher_known=False):
        """The watchdog (call it often); the actions to take.

        ``teacher_known``: a teacher's status publisher is known (its report is on the way).
        """
        if self.stopped or self.waiting_reset:
            return []
        if self.told is None:
            wait = self.timeout() if teacher_known else self.start_wait
            if now - self.started_at >= wait:
                return self._tell(self.words[0], "no teacher report yet", now)
            return []
        quiet = now - self.progress_at
        if quiet <= self.timeout():
            return []
        s = self.state or {}
        where = (f"teacher {s.get('state')} {s.get('word')!r} episode {s.get('episode')}"
                 if s else "no teacher report")
        return [Note("no_progress", f"no report from the teacher for {quiet:.1f} s ({where}); "
                     f"re-issuing {self.said!r}")] + self._tell(self.told, "timeout", now,
                                                                again=True)
