# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The teacher's three behaviours and their success criteria (paper section 5).

Every behaviour is a function of the **coded state** only: the nearest unit of
the x, y and phi population codes (:func:`mirrorbot_sim.frame.perceived_bins`),
i.e. exactly what the student perceives.  All geometry below (free distance
ahead, distance to the nearest wall, direction to the arena centre) is computed
from the *bin-centre* pose, so two true poses in the same coded state always get
the same teacher action and the student can in principle learn every behaviour.

Since there are only 36 x 36 x 24 = 31104 coded states, each rule is tabulated
once at import; :func:`teacher_action` is a table look-up.

Behaviours
----------
``go``
    Forward until the free distance ahead (ray from the robot centre to the
    inner limit box, see :func:`free_distance`; the worst case over the coded
    state's cell) drops below :data:`GO_D_NEAR`,
    or the robot is within :data:`GO_D_ZONE` of a wall and the free distance is
    below :data:`GO_D_CLEAR`; then turn toward the arena centre.  Turning toward
    the centre (sign of the angle between heading and the direction to the
    centre) never flips while the robot turns in place, unlike "turn away from
    the wall normal", which oscillates in corners.
    End: after a turn made near a wall (within :data:`GO_D_ZONE`), the free
    distance ahead is at least :data:`GO_D_CLEAR` ("robot far from the wall").
``pick``
    The docking policy learned by tabular Q-learning over the coded state
    (:mod:`mirrorbot_teacher.rl`, shipped in ``data/pick_q.npz``).
    End: the arena reports the target reached (:func:`mirrorbot_sim.arena.docked`).
``lift``
    While x (distance from the front wall) < :data:`LIFT_X`: move away from the
    front wall (backward if facing it, ``|phi| <= 60``; forward if facing away,
    ``|phi| >= 120``; else, side-on, turn toward the centre); then
    turn toward the arena centre.  End: x >= :data:`LIFT_X` and the heading is
    within :data:`LIFT_HEADING_TOL` degrees of the direction to the centre.

Success criteria (defined once, here; the student is held to the same)
----------------------------------------------------------------------
An episode ends when its end condition holds (``end_reason='goal'``) or after
``STEP_CAP[word]`` steps (``'cap'``).  It is a success when it ended with
``'goal'``; for ``go`` (wall avoidance) it must in addition be free of
collisions.  Collisions are counted for every behaviour.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mirrorbot_sim.arena import Arena, docked, step_explains, validate_action, validate_pose
from mirrorbot_sim.frame import (
    BACKWARD, FORWARD, LIMIT, N_PHI, N_X, N_Y, PHI_CENTRES, TURN_LEFT, TURN_RIGHT, X_CENTRES,
    Y_CENTRES, perceived_bins, perceived_to_world, world_to_perceived, wrap_deg,
    fast_coded_state,
)

#: The three behaviours, in loop order.
WORDS = ("go", "pick", "lift")
#: Step cap per behaviour: an episode not ended by then is a failure.
STEP_CAP = {"go": 60, "pick": 100, "lift": 40}

#: go: turn when the free distance ahead is below this (m) ...
GO_D_NEAR = 0.25
#: ... or when within this distance of a wall (m) ...
GO_D_ZONE = 0.3
#: ... and the free distance ahead is below this (m); also go's end condition.
GO_D_CLEAR = 0.65
#: lift: move away from the front wall until x is at least this (m) ...
LIFT_X = 0.5
#: ... then turn until the heading is within this angle of the centre (deg).
LIFT_HEADING_TOL = 15.0
#: lift near the wall: within this angle (deg) of side-on to it, turn instead of moving.
LIFT_SIDE_ON = 30.0

#: The shipped, trained docking policy.
PICK_Q_PATH = Path(__file__).resolve().parent / "data" / "pick_q.npz"


def check_word(word):
    """Return ``word`` if it is one of :data:`WORDS`, else raise a clear ``ValueError``."""
    if not isinstance(word, str) or word not in WORDS:
        raise ValueError(f"unknown behaviour word {word!r}: expected one of {WORDS}")
    return word


# --------------------------------------------------------------------------- geometry
def free_distance(X, Y, theta):
    """Free distance along the heading: how far the robot centre can move forward.

    Parameters
    ----------
    X, Y, theta : float or ndarray
        World pose(s) (m, m, rad); any common shape.

    Returns
    -------
    ndarray
        Distance (m) from the centre to the inner limit box ``|X|, |Y| <= LIMIT``
        along the heading, ``>= 0``.
    """
    X, Y, theta = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (X, Y, theta)))
    c, s = np.cos(theta), np.sin(theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(c > 1e-12, (LIMIT - X) / c, np.where(c < -1e-12, (-LIMIT - X) / c, np.inf))
        ty = np.where(s > 1e-12, (LIMIT - Y) / s, np.where(s < -1e-12, (-LIMIT - Y) / s, np.inf))
    return np.maximum(np.minimum(tx, ty), 0.0)


def wall_distance(X, Y):
    """Distance (m) of the robot centre from the nearest inner limit (0 = touching a wall)."""
    return np.minimum(LIMIT - np.abs(np.asarray(X, dtype=float)),
                      LIMIT - np.abs(np.asarray(Y, dtype=float)))


def centre_error_deg(X, Y, theta):
    """Signed angle (deg, ``[-180, 180)``) from the heading to the direction to the centre.

    Positive means the centre lies to the left: turning left reduces the error.
    """
    direction = np.degrees(np.arctan2(-np.asarray(Y, dtype=float), -np.asarray(X, dtype=float)))
    return wrap_deg(direction - np.degrees(theta))


def _coded_grid():
    """World poses of all bin centres, each of shape (36, 36, 24) indexed [ix, iy, iphi]."""
    x, y, phi = np.meshgrid(X_CENTRES, Y_CENTRES, PHI_CENTRES, indexing="ij")
    return perceived_to_world(x, y, phi)


def _toward_centre(err):
    # err >= 0: the centre is to the left (ties at exactly 0 / -180 resolved deterministically).
    return np.where(err >= 0.0, TURN_LEFT, TURN_RIGHT)


def _cell_free_distance():
    """Worst case of :func:`free_distance` over each coded state's cell, (36, 36, 24).

    The true pose lies anywhere within half a unit of the bin centre (and within
    7.5 deg of its heading); a robot touching a wall with its coded heading
    parallel to it may truly be heading slightly into it.  Taking the minimum
    over the cell's corners and mid-points keeps 'go' collision-free.
    """
    hx = (X_CENTRES[1] - X_CENTRES[0]) / 2
    hy = (Y_CENTRES[1] - Y_CENTRES[0]) / 2
    x, y, phi = np.meshgrid(X_CENTRES, Y_CENTRES, PHI_CENTRES, indexing="ij")
    worst = np.full(x.shape, np.inf)
    for ox in (-hx, 0.0, hx):
        for oy in (-hy, 0.0, hy):
            for ophi in (-7.5, 0.0, 7.5):
                X, Y, th = perceived_to_world(np.clip(x + ox, X_CENTRES[0], X_CENTRES[-1]),
                                              np.clip(y + oy, -LIMIT, LIMIT), phi + ophi)
                worst = np.minimum(worst, free_distance(X, Y, th))
    return worst


def _build_tables():
    X, Y, th = _coded_grid()
    free = _cell_free_distance()
    dwall = wall_distance(X, Y)
    err = centre_error_deg(X, Y, th)
    x = X_CENTRES[:, None, None] + np.zeros_like(X)
    phi = PHI_CENTRES[None, None, :] + np.zeros_like(X)
    go_turn = (free < GO_D_NEAR) | ((dwall < GO_D_ZONE) & (free < GO_D_CLEAR))
    go = np.where(go_turn, _toward_centre(err), FORWARD)
    # Leave the wall straight: back off when facing it, drive off when facing away, and
    # when side-on (a step would mostly run along the wall) turn toward the centre first.
    away = np.where(np.abs(phi) <= 90.0 - LIFT_SIDE_ON, BACKWARD,
                    np.where(np.abs(phi) >= 90.0 + LIFT_SIDE_ON, FORWARD, _toward_centre(err)))
    lift = np.where(x < LIFT_X, away, _toward_centre(err))
    lift_done = (x >= LIFT_X) & (np.abs(err) <= LIFT_HEADING_TOL)
    return {
        "free": free, "dwall": dwall, "err": err,
        "go": go.astype(np.int8), "lift": lift.astype(np.int8), "lift_done": lift_done,
    }


#: Per coded state [ix, iy, iphi]: 'free' (worst case over the cell), 'dwall' and 'err' (at
#: the bin centre), the go / lift actions and lift's end test.
TABLES = _build_tables()
_PICK = {}


def load_pick_policy(path=None):
    """The greedy docking policy, shape (36, 36, 24) int8 over [ix, iy, iphi] (cached).

    Raises
    ------
    FileNotFoundError
        If the policy file is missing (train it with ``mirrorbot train-pick``).
    """
    path = Path(path) if path is not None else PICK_Q_PATH
    key = str(path)
    if key not in _PICK:
        if not path.exists():
            raise FileNotFoundError(
                f"no trained pick policy at {path}: run `mirrorbot train-pick --out {path}`")
        with np.load(path) as data:
            policy = np.asarray(data["policy"]).astype(np.int8)
        if policy.shape != (N_X, N_Y, N_PHI):
            raise ValueError(f"pick policy in {path} has shape {policy.shape}, "
                             f"expected {(N_X, N_Y, N_PHI)}")
        _PICK[key] = policy
    return _PICK[key]


def set_pick_policy(policy):
    """Use ``policy`` (36, 36, 24) as the pick table for this process (tests, training)."""
    policy = np.asarray(policy)
    if policy.shape != (N_X, N_Y, N_PHI):
        raise ValueError(f"pick policy must have shape {(N_X, N_Y, N_PHI)}, got {policy.shape}")
    _PICK[str(PICK_Q_PATH)] = policy.astype(np.int8)


def action_table(word):
    """Teacher action per coded state, shape (36, 36, 24) int8 over [ix, iy, iphi]."""
    check_word(word)
    return load_pick_policy() if word == "pick" else TABLES[word]


def coded_state(pose):
    """Coded state ``(ix, iy, iphi)`` of a world pose ``(X, Y, theta)`` (validated)."""
    X, Y, theta = validate_pose(pose)
    ix, iy, iphi = perceived_bins(*world_to_perceived(X, Y, theta))
    return int(ix), int(iy), int(iphi)


def teacher_action(word, pose_world):
    """The teacher's motor action for behaviour ``word`` at a world pose.

    Parameters
    ----------
    word : {'go', 'pick', 'lift'}
    pose_world : sequence of 3 floats
        ``(X, Y, theta)`` in the world frame (m, m, rad).

    Returns
    -------
    int
        ``FORWARD=0, BACKWARD=1, TURN_RIGHT=2, TURN_LEFT=3``; a function of the
        coded state (and the word) only.
    """
    table = action_table(word)
    return int(table[coded_state(pose_world)])


# --------------------------------------------------------------------------- episodes
@dataclass
class EpisodeResult:
    """One behaviour episode.

    Attributes
    ----------
    word : str
    poses : ndarray, shape (steps + 1, 3)
        World poses, the start pose first.
    actions : ndarray of int, shape (steps,)
    success : bool
    steps, collisions : int
    end_reason : {'goal', 'cap'}
    hits : ndarray of bool, shape (steps,), optional
        Whether each step's action hit a wall (its ``Events.collision``).
    """

    word: str
    poses: np.ndarray
    actions: np.ndarray
    success: bool
    steps: int
    collisions: int
    end_reason: str
    hits: np.ndarray | None = None


@dataclass
class EpisodeTracker:
    """Tracks one behaviour episode and decides when it ends and whether it succeeded.

    Feed it every pose the arena returns, with that step's events; the
    criteria are the ones in the module docstring.

    Parameters
    ----------
    word : {'go', 'pick', 'lift'}
    start_pose : sequence of 3 floats
        World pose at the start of the episode.
    cap : int, optional
        Step cap; ``STEP_CAP[word]`` by default.
    """

    word: str
    start_pose: tuple
    cap: int | None = None
    steps: int = field(default=0, init=False)
    collisions: int = field(default=0, init=False)
    done: bool = field(default=False, init=False)
    end_reason: str | None = field(default=None, init=False)
    turned_near_wall: bool = field(default=False, init=False)
    #: started again by :meth:`restarted_at` (an episode restarts at most once)
    restarted: bool = field(default=False, init=False)
    _state: tuple = field(default=None, init=False, repr=False)

    def __post_init__(self):
        check_word(self.word)
        self.start_pose = validate_pose(self.start_pose, "start_pose")
        if self.cap is None:
            self.cap = STEP_CAP[self.word]
        if (
            isinstance(self.cap, bool)
            or not isinstance(self.cap, (int, np.integer))
            or self.cap < 1
        ):
            raise ValueError(f"cap must be a positive integer number of steps, got {self.cap!r}")
        self._state = coded_state(self.start_pose)
        # pick and lift may start with their goal already met (0-step episode).
        if self.word == "pick" and bool(docked(*world_to_perceived(*self.start_pose))):
            self._finish("goal")
        elif self.word == "lift" and TABLES["lift_done"][self._state]:
            self._finish("goal")

    def _finish(self, reason):
        self.done = True
        self.end_reason = reason

    def unexplained(self, prev_pose, action, pose):
        """Whether ``pose`` should start this episode again (:meth:`restarted_at`).

        True when no step is counted yet, it was not started again before, and its first
        answer, ``action`` given at ``prev_pose``, cannot explain ``pose``
        (:func:`~mirrorbot_sim.arena.step_explains`: the robot was moved meanwhile, or the
        pose answered was one it had left, delivered late).  Once only, so a robot that
        something else keeps moving still reaches the step cap.
        """
        return (self.steps == 0 and not self.restarted
                and not step_explains(prev_pose, action, pose))

    def restarted_at(self, pose):
        """This episode started again at ``pose`` (a fresh tracker; it restarts no more)."""
        tracker = EpisodeTracker(self.word, pose, cap=self.cap)
        tracker.restarted = True
        return tracker

    @property
    def success(self):
        """True when the episode reached its goal (and, for go, without a collision)."""
        if self.end_reason != "goal":
            return False
        return self.collisions == 0 if self.word == "go" else True

    def update(self, pose, events, state=None):
        """Account for one step; return True when the episode has ended.

        Parameters
        ----------
        pose : sequence of 3 floats
            World pose after the step.
        events : mirrorbot_sim.arena.Events
            That step's events (``collision``, ``target_reached``).
        state : tuple of 3 int, optional
            ``coded_state(pose)`` if the caller has it already (saves a look-up).
        """
        if self.done:
            raise ValueError(f"{self.word!r} episode already ended ({self.end_reason}); "
                             "start a new EpisodeTracker")
        prev, state = self._state, coded_state(pose) if state is None else tuple(state)
        self._state = state
        self.steps += 1
        self.collisions += int(bool(events.collision))
        if self.word == "go":
            if state[2] != prev[2] and TABLES["dwall"][prev] < GO_D_ZONE:
                self.turned_near_wall = True
            goal = self.turned_near_wall and TABLES["free"][state] >= GO_D_CLEAR
        elif self.word == "pick":
            goal = bool(events.target_reached)
        else:
            goal = bool(TABLES["lift_done"][state])
        if goal:
            self._finish("goal")
        elif self.steps >= self.cap:
            self._finish("cap")
        return self.done


def run_episode(word, start_pose, policy, cap=None):
    """Run one behaviour episode in a fresh arena with ``policy(word, pose) -> action``.

    Parameters
    ----------
    word : {'go', 'pick', 'lift'}
    start_pose : sequence of 3 floats
        World start pose ``(X, Y, theta)``.
    policy : callable
        ``policy(word, pose) -> int``; :func:`teacher_action` for the teacher,
        the student's ``act`` wrapped likewise for the student.
    cap : int, optional
        Step cap (default ``STEP_CAP[word]``).

    Returns
    -------
    EpisodeResult
    """
    tracker = EpisodeTracker(word, start_pose, cap=cap)
    arena = Arena()
    pose = arena.reset(pose=tracker.start_pose)
    poses, actions, hits = [pose], [], []
    while not tracker.done:
        action = validate_action(policy(word, pose))
        pose, events = arena.step(action)
        poses.append(pose)
        actions.append(action)
        hits.append(bool(events.collision))
        tracker.update(pose, events)
    return EpisodeResult(word=word, poses=np.asarray(poses, dtype=float),
                         actions=np.asarray(actions, dtype=int), success=tracker.success,
                         steps=tracker.steps, collisions=tracker.collisions,
                         end_reason=tracker.end_reason, hits=np.asarray(hits, dtype=bool))


__all__ = [
    "WORDS",
    "STEP_CAP",
    "GO_D_NEAR",
    "GO_D_ZONE",
    "GO_D_CLEAR",
    "LIFT_X",
    "LIFT_HEADING_TOL",
    "LIFT_SIDE_ON",
    "check_word",
    "free_distance",
    "wall_distance",
    "centre_error_deg",
    "teacher_action",
    "action_table",
    "coded_state",
    "load_pick_policy",
    "set_pick_policy",
    "EpisodeTracker",
    "EpisodeResult",
    "run_episode",
    "TABLES",
]


def fast_teacher_action(word, pose):
    """:func:`teacher_action` for a validated world pose, without NumPy scalar overhead.

    The same table look-up at the same coded state (``frame.fast_coded_state``).
    """
    return int(action_table(word)[fast_coded_state(*pose)])
