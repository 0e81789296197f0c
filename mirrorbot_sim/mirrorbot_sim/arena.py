# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The simulated arena of the paper's Fig. 4 (ROS-free, Gymnasium-style).

A square arena of side :data:`~mirrorbot_sim.frame.ARENA_SIZE` with walls on
all four sides and the target object (the 'table') at the middle of the front
(top) wall.  A robot is a disc of radius
:data:`~mirrorbot_sim.frame.ROBOT_RADIUS` with four discrete motor actions
(forward, backward, turn right, turn left), each a fixed step.  A wall stops
the robot: the move is cut short at the wall, the pose stays inside and the
step reports a collision.

Example
-------
>>> arena = Arena()
>>> pose = arena.reset(seed=0)
>>> pose, events = arena.step(FORWARD)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .frame import (
    ACTION_NAMES, BACKWARD, FORWARD, LIMIT, N_ACTIONS, STEP_LENGTH, TABLE_HALF_WIDTH,
    TURN_DEG, TURN_LEFT, TURN_RIGHT, fast_perceived, world_to_perceived,
)

#: Docking ('target reached'): robot centre at most this far from the front wall (m) ...
DOCK_MAX_X = 0.25
#: ... at most this far sideways from the table centre (m) ...
DOCK_MAX_Y = TABLE_HALF_WIDTH - 0.03
#: ... and facing the table within this angle (degrees).
DOCK_MAX_PHI = 22.5


@dataclass(frozen=True)
class Events:
    """What happened during one :meth:`Arena.step`."""

    collision: bool
    target_reached: bool


def validate_pose(pose, name="pose"):
    """Check a world pose ``(X, Y, theta)``; return it as a float tuple.

    Raises
    ------
    ValueError
        If the pose is not three finite numbers with the robot inside the arena.
    """
    try:
        X, Y, theta = (float(v) for v in pose)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be three numbers (X, Y, theta), got {pose!r}") from None
    if not all(math.isfinite(v) for v in (X, Y, theta)):
        raise ValueError(f"{name} must be finite, got (X={X}, Y={Y}, theta={theta})")
    eps = 1e-9
    if abs(X) > LIMIT + eps or abs(Y) > LIMIT + eps:
        raise ValueError(
            f"{name} (X={X:.3f}, Y={Y:.3f}) is outside the arena: the robot centre must "
            f"lie within [-{LIMIT}, {LIMIT}] m on both axes")
    return X, Y, theta


def validate_action(action):
    """Return ``action`` as an int in ``0..3`` or raise a clear ``ValueError``."""
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        raise ValueError(
            f"action must be an integer 0..3 {tuple(enumerate(ACTION_NAMES))}, got {action!r}")
    if not 0 <= int(action) < N_ACTIONS:
        raise ValueError(
            f"unknown action {action!r}: expected 0..3 {tuple(enumerate(ACTION_NAMES))}")
    return int(action)


def step_world(X, Y, theta, action):
    """Vectorised motion model: apply ``action`` to world poses.

    Parameters
    ----------
    X, Y, theta : ndarray, shape (n,)
        World poses (m, m, rad).
    action : ndarray of int, shape (n,)
        Motor actions (0 forward, 1 backward, 2 turn right, 3 turn left).

    Returns
    -------
    X, Y, theta : ndarray, shape (n,)
        New poses; a move that would leave the arena stops at the wall.
    collided : ndarray of bool, shape (n,)
        True where a wall cut the move short.
    """
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    theta = np.asarray(theta, dtype=float)
    action = np.asarray(action)
    sign = np.where(action == FORWARD, 1.0, np.where(action == BACKWARD, -1.0, 0.0))
    nX = X + sign * STEP_LENGTH * np.cos(theta)
    nY = Y + sign * STEP_LENGTH * np.sin(theta)
    collided = (np.abs(nX) > LIMIT) | (np.abs(nY) > LIMIT)
    nX = np.clip(nX, -LIMIT, LIMIT)
    nY = np.clip(nY, -LIMIT, LIMIT)
    turn = np.where(action == TURN_LEFT, 1.0, np.where(action == TURN_RIGHT, -1.0, 0.0))
    ntheta = theta + turn * math.radians(TURN_DEG)
    ntheta = (ntheta + math.pi) % (2 * math.pi) - math.pi
    return nX, nY, ntheta, collided


def docked(x, y, phi):
    """The target-reached test in the perceptual frame (vectorised)."""
    return (
        (np.asarray(x) <= DOCK_MAX_X) & (np.abs(y) <= DOCK_MAX_Y) & (np.abs(phi) <= DOCK_MAX_PHI)
    )


def random_pose(rng, margin=0.0):
    """A uniformly random world pose inside the arena, ``margin`` m from the walls."""
    lim = LIMIT - margin
    return (float(rng.uniform(-lim, lim)), float(rng.uniform(-lim, lim)),
            float(rng.uniform(-math.pi, math.pi)))


class Arena:
    """One robot in the arena, with a Gymnasium-style ``reset`` / ``step``.

    The arena owns one ``np.random.Generator``; ``reset(seed=s)`` re-seeds it,
    so the same seed and actions give the same trajectory.
    """

    def __init__(self):
        self.rng_ = np.random.default_rng()
        self.pose_ = (0.0, 0.0, 0.0)
        self.steps_ = 0
        self.collisions_ = 0

    def reset(self, seed=None, pose=None):
        """Start an episode.

        Parameters
        ----------
        seed : int, optional
            Re-seeds the arena's generator (random start pose and any later draw).
        pose : sequence of 3 floats, optional
            World start pose ``(X, Y, theta)``; random when omitted.

        Returns
        -------
        tuple of float
            The world pose ``(X, Y, theta)``.
        """
        if seed is not None:
            self.rng_ = np.random.default_rng(seed)
        self.pose_ = validate_pose(pose) if pose is not None else random_pose(self.rng_)
        self.steps_ = 0
        self.collisions_ = 0
        return self.pose_

    def step(self, action):
        """Apply one motor action; return ``(pose, Events)``."""
        action = validate_action(action)
        X, Y, th = self.pose_
        nX, nY, nth, col = step_world(np.array([X]), np.array([Y]), np.array([th]),
                                      np.array([action]))
        self.pose_ = (float(nX[0]), float(nY[0]), float(nth[0]))
        self.steps_ += 1
        self.collisions_ += int(col[0])
        return self.pose_, Events(collision=bool(col[0]), target_reached=self.target_reached())

    def perceived(self):
        """The pose in the perceptual frame ``(x, y, phi)`` (m, m, degrees)."""
        x, y, phi = world_to_perceived(*self.pose_)
        return float(x), float(y), float(phi)

    def target_reached(self):
        """True when the robot is docked at the table (see :func:`docked`)."""
        return bool(docked(*self.perceived()))


# Scalar twins of step_world / docked for the per-step loops (see frame.fast_perceived).
_TURN = math.radians(TURN_DEG)
_TWO_PI = 2 * math.pi


def fast_step(X, Y, theta, action):
    """Scalar :func:`step_world`: ``(X, Y, theta, collided)``."""
    sign = 1.0 if action == FORWARD else (-1.0 if action == BACKWARD else 0.0)
    nX = X + sign * STEP_LENGTH * math.cos(theta)
    nY = Y + sign * STEP_LENGTH * math.sin(theta)
    collided = abs(nX) > LIMIT or abs(nY) > LIMIT
    nX = min(max(nX, -LIMIT), LIMIT)
    nY = min(max(nY, -LIMIT), LIMIT)
    turn = 1.0 if action == TURN_LEFT else (-1.0 if action == TURN_RIGHT else 0.0)
    nth = (theta + turn * _TURN + math.pi) % _TWO_PI - math.pi
    return nX, nY, nth, collided


def fast_docked(X, Y, theta):
    """Scalar :func:`docked` of a world pose."""
    x, y, phi = fast_perceived(X, Y, theta)
    return x <= DOCK_MAX_X and abs(y) <= DOCK_MAX_Y and abs(phi) <= DOCK_MAX_PHI


def step_events(prev_pose, action, pose):
    """The :class:`Events` of the observed step ``prev_pose --action--> pose``.

    For a robot driven elsewhere (the sim's, seen through its pose topic): collision
    is re-derived with the motion model (a wall cut the move short), the target test
    is the docking test; tests check the events equal ``Arena.step``'s.
    """
    collided = False
    if prev_pose is not None and action is not None:
        collided = bool(fast_step(prev_pose[0], prev_pose[1], prev_pose[2], action)[3])
    return Events(collision=collided, target_reached=bool(fast_docked(*pose)))


def step_explains(prev_pose, action, pose, tol=1e-6):
    """Whether the observed ``pose`` can follow ``prev_pose`` answered with ``action``.

    True when ``pose`` is where ``action`` takes the robot from ``prev_pose`` (the motion
    model, :func:`fast_step`) or ``prev_pose`` itself (a stay, a move blocked by a wall, or,
    on the sim's timer, an answer not applied yet).  False: something else moved the robot
    in between (a teleport), or the answer was given to a pose the robot had already left
    (its pose message came late).  ``tol`` is in metres and radians: a pose that went through
    a message differs from the sim's by about 1e-15.
    """
    if _near(pose, prev_pose, tol):
        return True
    return action is not None and _near(pose, fast_step(*prev_pose, action)[:3], tol)


def answer_not_applied(prev_pose, action, pose, tol=1e-6):
    """Whether ``pose`` shows that ``action``, answered at ``prev_pose``, never moved the robot.

    True when the robot is still at ``prev_pose`` although the motion model moves it from
    there (a move a wall does not block, or a turn): the sim stepped without that answer
    (the robot was not in its lock-step loop yet, or the answer came after the timer's
    step).  :func:`step_explains` takes such a pose as explained, since a stay is one.
    """
    return (action is not None and _near(pose, prev_pose, tol)
            and not _near(fast_step(*prev_pose, action)[:3], prev_pose, tol))


def _near(a, b, tol):
    turn = (a[2] - b[2] + math.pi) % _TWO_PI - math.pi
    return abs(a[0] - b[0]) <= tol and abs(a[1] - b[1]) <= tol and abs(turn) <= tol
