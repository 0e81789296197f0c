# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Arena geometry and the perceptual frame the student sees (paper section 5.2).

Two frames are used:

* the **world frame** ``arena`` (what ROS publishes): origin at the arena
  centre, ``X`` to the right, ``Y`` up towards the front wall, heading
  ``theta`` in radians counter-clockwise from ``+X``;
* the **perceptual frame** of the paper's high-level vision, "relative to the
  front wall" (the wall that carries the target object):

  - ``x``   distance of the robot centre from the front wall, in metres
            (first unit at the wall);
  - ``y``   lateral offset from the target object, in metres (0 = straight in
            front of the target, centre unit; positive to the right);
  - ``phi`` heading relative to facing the front wall head-on, in degrees,
            in ``[-180, 180)`` (0 = facing the target wall, positive = turned
            left, i.e. counter-clockwise).

The grid of the population code (unit centres) is defined here as well, so
that the teacher (which must act on what the student perceives) and the
student's code agree on one definition.  The module imports no ROS.
"""
from __future__ import annotations

import math

import numpy as np

#: Side length of the square arena, metres.
ARENA_SIZE = 2.0
#: Half side length; the walls are at X, Y = +-HALF.
HALF = ARENA_SIZE / 2.0
#: Robot radius, metres: the robot centre stays ``ROBOT_RADIUS`` from a wall.
ROBOT_RADIUS = 0.1
#: Inner limit of the robot centre.
LIMIT = HALF - ROBOT_RADIUS
#: Length of one forward/backward step, metres.
STEP_LENGTH = 0.1
#: Angle of one turn step, degrees (equal to the phi-code unit spacing).
TURN_DEG = 15.0

#: Target object ('table') at the middle of the front (top) wall, world frame.
TARGET_XY = (0.0, HALF)
#: Half width of the table along the wall, metres.
TABLE_HALF_WIDTH = 0.15

#: Number of units of the x, y and phi population codes.
N_X, N_Y, N_PHI = 36, 36, 24
#: Unit centres of the x code: from the wall (robot touching it) to the back wall.
X_CENTRES = np.linspace(ROBOT_RADIUS, ARENA_SIZE - ROBOT_RADIUS, N_X)
#: Unit centres of the y code: centre unit (index 17.5 between 17 and 18) at 0.
Y_CENTRES = np.linspace(-LIMIT, LIMIT, N_Y)
#: Unit centres of the phi code, degrees; the centre unit (index 12) is 0 degrees.
PHI_CENTRES = -180.0 + TURN_DEG * np.arange(N_PHI)

#: Action indices in the order of the paper's motor units.
FORWARD, BACKWARD, TURN_RIGHT, TURN_LEFT = 0, 1, 2, 3
ACTION_NAMES = ("forward", "backward", "turn_right", "turn_left")
N_ACTIONS = 4


def wrap_deg(angle):
    """Wrap degrees into ``[-180, 180)``; works on scalars and arrays."""
    return (np.asarray(angle, dtype=float) + 180.0) % 360.0 - 180.0


def world_to_perceived(X, Y, theta):
    """World pose -> perceptual ``(x, y, phi)``.

    Parameters
    ----------
    X, Y : float or ndarray
        Robot centre in the world frame, metres.
    theta : float or ndarray
        Heading in radians, counter-clockwise from ``+X``.

    Returns
    -------
    x, y, phi : float or ndarray
        Distance from the front wall (m), lateral offset (m), heading relative
        to facing the front wall (degrees, ``[-180, 180)``).
    """
    x = HALF - np.asarray(Y, dtype=float)
    y = np.asarray(X, dtype=float)
    phi = wrap_deg(np.degrees(theta) - 90.0)
    return x, y, phi


def perceived_to_world(x, y, phi):
    """Perceptual ``(x, y, phi)`` -> world ``(X, Y, theta)``.

    The inverse of :func:`world_to_perceived`.
    """
    X = np.asarray(y, dtype=float)
    Y = HALF - np.asarray(x, dtype=float)
    theta = np.radians(np.asarray(phi, dtype=float) + 90.0)
    theta = (theta + math.pi) % (2 * math.pi) - math.pi
    return X, Y, theta


def perceived_bins(x, y, phi):
    """Index of the nearest unit of each code: the 'coded state' the student sees.

    Parameters
    ----------
    x, y, phi : float or ndarray
        Perceptual coordinates (m, m, degrees).

    Returns
    -------
    ix, iy, iphi : int or ndarray of int
        Nearest unit indices in ``[0, 36)``, ``[0, 36)``, ``[0, 24)``.
    """
    dx = X_CENTRES[1] - X_CENTRES[0]
    dy = Y_CENTRES[1] - Y_CENTRES[0]
    ix = np.clip(np.rint((np.asarray(x) - X_CENTRES[0]) / dx), 0, N_X - 1).astype(int)
    iy = np.clip(np.rint((np.asarray(y) - Y_CENTRES[0]) / dy), 0, N_Y - 1).astype(int)
    iphi = np.rint((wrap_deg(phi) + 180.0) / TURN_DEG).astype(int) % N_PHI
    return ix, iy, iphi


def bin_centres(ix, iy, iphi):
    """Perceptual coordinates of the unit centres ``(x, y, phi)`` for bin indices."""
    return X_CENTRES[ix], Y_CENTRES[iy], PHI_CENTRES[iphi]


# Scalar twins of the vectorised functions above, for the per-step loops (the teacher loop,
# the teacher node): plain-float Python, the same arithmetic in the same order (tests check
# they agree), ~10x cheaper per call than one-element NumPy arrays.
_X0, _DX = float(X_CENTRES[0]), float(X_CENTRES[1] - X_CENTRES[0])
_Y0, _DY = float(Y_CENTRES[0]), float(Y_CENTRES[1] - Y_CENTRES[0])


def _wrap(a):
    return (a + 180.0) % 360.0 - 180.0


def fast_perceived(X, Y, theta):
    """Scalar :func:`world_to_perceived`."""
    return HALF - Y, X, _wrap(math.degrees(theta) - 90.0)


def fast_coded_state(X, Y, theta):
    """Scalar ``perceived_bins(*world_to_perceived(X, Y, theta))`` (no validation)."""
    x, y, phi = fast_perceived(X, Y, theta)
    ix = min(max(round((x - _X0) / _DX), 0), N_X - 1)
    iy = min(max(round((y - _Y0) / _DY), 0), N_Y - 1)
    iphi = round((_wrap(phi) + 180.0) / TURN_DEG) % N_PHI
    return ix, iy, iphi
