# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""When the sim steps: the timer and lock-step rules, without ROS (the sim node's logic).

:class:`Stepper` holds step ``k`` (whose poses are out) and the robots' answers, and
decides when to step and with which actions; the node only decodes the commands,
moves the arenas and publishes.  Times are seconds on any monotonic clock (the node
passes the steady clock, so ``use_sim_time`` never stalls the sim: its steps *make*
the sim time).

Timer mode (``lockstep=False``)
    every ``1 / rate_hz`` s each robot applies the latest command received since the
    last step (none = it stays).
Lock-step mode
    step ``k+1`` as soon as every robot *in the loop* answered stamp ``k``.  A robot is
    in the loop per ``wait_for[robot]``: ``always``, ``never``, or ``auto`` = once it
    answered the current stamp, and while something publishes its ``cmd_vel`` *or* its
    last answer is less than ``answer_timeout`` s old (the graph lags behind the data:
    across a lossy link a robot's answers arrived for a second before its publisher showed
    in the graph, and the sim went on without waiting for them).  An
    answer for another stamp is stale and ignored.  If every answer is "stay" the step
    waits until ``0.9 / rate_hz`` s after the poses went out (an idle system does not
    spin); an answer that comes meanwhile (a repeated one, or a robot joining the loop)
    joins that step, and a move makes it go at once.  No answer ever counts for the next
    step.  If an answer is missing ``answer_timeout`` s after the poses went out, they
    are re-published (a lost message, a robot not up yet or holding): nothing deadlocks.
    A teleport (a reset, a new start pose) steps at once under a fresh stamp; a robot that
    had not answered the old stamp yet keeps that answer for the new one.
    With ``max_real_time_factor`` F > 0 the loop never runs faster than F sim seconds per
    wall second: a step whose answers are all in sooner than ``1 / (F rate_hz)`` s after
    the last step is *held* until then (an answer meanwhile joins it, as in an all-"stay"
    step).  A teleport still steps at once.  The cap keeps a robot that answers in a
    millisecond (the teacher alone) from sending faster than a slow link carries.
"""
from __future__ import annotations

WAIT_CHOICES = ("auto", "always", "never")


def step_to_ns(k, rate_hz):
    """Stamp (ns) of step ``k``: sim time ``k / rate_hz`` s (as ``conv.step_to_ns``)."""
    return int(round(int(k) * 1_000_000_000 / float(rate_hz)))


class Stepper:
    """The sim's stepping rule (see the module docstring).

    Parameters
    ----------
    robots : sequence of str
    lockstep : bool
    rate_hz : float
    answer_timeout : float
        Lock-step: seconds before the poses of a step are re-published.
    wait_for : dict robot -> 'auto' | 'always' | 'never'
    max_real_time_factor : float
        Lock-step: at most this many sim seconds per wall second, i.e. at most
        ``max_real_time_factor * rate_hz`` steps per second; 0 = no cap.
    """

    def __init__(self, robots, lockstep, rate_hz, answer_timeout, wait_for,
                 max_real_time_factor=0.0):
        if not rate_hz > 0 or not answer_timeout > 0 or not max_real_time_factor >= 0:
            raise ValueError(f"rate_hz={rate_hz!r} and answer_timeout={answer_timeout!r} "
                             f"must be > 0, max_real_time_factor={max_real_time_factor!r} "
                             ">= 0")
        self.robots = tuple(robots)
        self.lockstep, self.rate_hz, self.timeout = bool(lockstep), float(rate_hz), \
            float(answer_timeout)
        self.wait_for, self.in_loop = {}, {}
        self.answered_at = {}       # lock-step: robot -> time of its last answer to a step
        for r in self.robots:
            self.set_wait(r, wait_for.get(r, "auto"))
        self.k = 0
        self.answers = {}           # lock-step: robot -> action (None = stay) for step k
        self.latest = {}            # timer mode: robot -> latest action
        self.idle = None            # lock-step: all-"stay" answers waiting for rate_hz
        # lock-step, capped: the decided actions waiting until min_gap after the last step
        self.held = None
        self.min_gap = (1.0 / (max_real_time_factor * self.rate_hz)
                        if max_real_time_factor > 0 else 0.0)
        self.advanced_at = -float("inf")
        # lock-step, after a teleport: robots whose answer to step k-1 counts for k (their
        # pose of step k is not published)
        self.carry = set()
        self._carry_next = set()
        self.sent_at = 0.0
        self.stale = 0              # answers for another stamp, ignored
        self.republished = 0
        self.answer_wait = 0.0      # lock-step: seconds from poses out to the last answer

    @property
    def stamp_ns(self):
        return step_to_ns(self.k, self.rate_hz)

    def set_wait(self, robot, mode):
        if mode not in WAIT_CHOICES:
            raise ValueError(f"wait_for_{robot}={mode!r}: expected one of {list(WAIT_CHOICES)}")
        self.wait_for[robot] = mode
        self.in_loop[robot] = mode == "always"

    def sent(self, now):
        """The poses of step ``k`` went out at ``now`` (first time or re-published)."""
        self.sent_at = now

    def advanced(self, now):
        """Step ``k+1``'s poses went out at ``now``."""
        self.k += 1
        self.answers = {}           # answers to step k never count for k+1
        self.carry, self._carry_next = self._carry_next, set()
        self.sent_at = self.advanced_at = now
        self.held = None

    def command(self, robot, stamp_ns, action, now):
        """A robot's command; the actions to step with now, or None (not yet)."""
        if not self.lockstep:
            self.latest[robot] = action
            return None
        if robot in self.carry and stamp_ns == step_to_ns(self.k - 1, self.rate_hz):
            stamp_ns = self.stamp_ns    # it stayed through the teleport step: same pose
        if stamp_ns != self.stamp_ns:
            self.stale += 1
            return None
        if self.wait_for[robot] != "never":
            self.in_loop[robot] = True
        self.answered_at[robot] = now
        self.answers[robot] = action
        return self._ready(now)

    @property
    def due(self):
        """When a held step may go (steady seconds), or None when none is held."""
        return None if self.held is None else self.advanced_at + self.min_gap

    def _pace(self, actions, now):
        """``actions`` now, or None with them held until :attr:`due` (the cap)."""
        if actions is None or now - self.advanced_at >= self.min_gap:
            return actions
        self.held = actions
        return None

    def _ready(self, now):
        if self.held is not None:   # decided: a repeated or joining answer joins this step
            self.held.update(self.answers)
            self.answers = {}
            return None
        if self.idle is not None:
            return self._pace(self._join_idle(), now)
        need = [r for r in self.robots if self.in_loop[r]]
        if not need or not all(r in self.answers for r in need):
            return None
        actions, self.answers = self.answers, {}
        self.answer_wait += now - self.sent_at
        if all(a is None for a in actions.values()):
            self.idle = actions     # nobody moves: this step waits for rate_hz (tick)
            return None
        return self._pace(actions, now)

    def _join_idle(self):
        """An answer to a step already decided "stay" joins that step, never the next one.

        It is a repeated answer (its pose was re-published) or a robot's first (it joins the
        loop); kept in :attr:`answers` it would count for step ``k+1`` before the robot saw
        that pose, and the step would go on without its real answer.  A move goes at once.
        """
        self.idle.update(self.answers)
        self.answers = {}
        if all(a is None for a in self.idle.values()):
            return None
        actions, self.idle = self.idle, None
        return actions

    def tick(self, now):
        """The ``1 / rate_hz`` timer: actions to step with now, or None."""
        if not self.lockstep:
            actions, self.latest = self.latest, {}
            return actions
        if self.held is not None and now >= self.due:
            actions, self.held = self.held, None
            return actions
        if self.idle is not None and now - self.sent_at >= 0.9 / self.rate_hz:
            actions, self.idle = self.idle, None
            return self._pace(actions, now)
        return None

    def watchdog(self, now, publishing):
        """Lock-step check every ``answer_timeout / 2`` s.

        ``publishing[robot]``: something publishes its ``cmd_vel`` (for ``auto``).
        Returns ``("step", actions)``, ``("republish", missing robots)`` or None.
        """
        for r in self.robots:
            if self.wait_for[r] == "auto":
                self.in_loop[r] = bool(publishing.get(r, False)) or \
                    now - self.answered_at.get(r, -float("inf")) < self.timeout
        if self.idle is not None or self.held is not None or now - self.sent_at < self.timeout:
            return None
        need = [r for r in self.robots if self.in_loop[r]]
        if need and all(r in self.answers for r in need):
            actions = self._ready(now)  # a robot left the loop: go on without it
            return ("step", actions) if actions is not None else None  # (or held)
        self.republished += 1
        return ("republish", [r for r in need if r not in self.answers])

    def moved(self, robot):
        """``robot`` was teleported: the actions to step with at once (None in timer mode).

        The step gets a fresh stamp, so no answer to the old pose is applied to the new one,
        and the teleported robot's new pose goes out at once.  A robot in the loop that had
        not answered yet stays through this step with its pose unchanged: its answer to the
        old stamp counts for the new one (:attr:`carry`) and its pose is not re-sent under
        the new stamp (the sim skips :attr:`carry`), so a teleport never costs another robot
        its step.
        """
        self.latest.pop(robot, None)
        if not self.lockstep:
            return None
        if self.held is not None:
            actions, self.held = self.held, None
        elif self.idle is not None:
            actions, self.idle = self.idle, None
        else:
            actions, self.answers = self.answers, {}
        self._carry_next = {r for r in self.robots
                            if r != robot and self.in_loop[r] and r not in actions}
        actions[robot] = None
        return actions
