"""The arena and the perceptual frame (mirrorbot_sim.arena, mirrorbot_sim.frame)."""
import math

import numpy as np
import pytest

from mirrorbot_sim import frame
from mirrorbot_sim.arena import (
    Arena, DOCK_MAX_PHI, DOCK_MAX_X, DOCK_MAX_Y, docked, random_pose, step_world,
    validate_action, validate_pose,
)
from mirrorbot_sim.frame import (
    BACKWARD, FORWARD, LIMIT, STEP_LENGTH, TURN_LEFT, TURN_RIGHT, perceived_bins,
    perceived_to_world, world_to_perceived,
)


def _trajectory(seed, n=60):
    arena = Arena()
    poses = [arena.reset(seed=seed)]
    actions = np.random.default_rng(seed + 1000).integers(4, size=n)
    for a in actions:
        poses.append(arena.step(int(a))[0])
    return np.array(poses)


def test_same_seed_same_trajectory_and_different_seed_differs():
    a, b, c = _trajectory(3), _trajectory(3), _trajectory(4)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a[0], c[0])


def test_reset_with_pose_and_seed_gives_that_pose():
    arena = Arena()
    assert arena.reset(seed=1, pose=(0.2, -0.3, 1.0)) == (0.2, -0.3, 1.0)
    assert arena.steps_ == 0 and arena.collisions_ == 0


@pytest.mark.parametrize("theta, wall_axis, sign", [
    (0.0, 0, 1), (math.pi / 2, 1, 1), (math.pi, 0, -1), (-math.pi / 2, 1, -1)])
def test_wall_stops_the_robot_and_records_a_collision(theta, wall_axis, sign):
    arena = Arena()
    start = [0.0, 0.0, theta]
    start[wall_axis] = sign * (LIMIT - 0.25)
    arena.reset(pose=start)
    events = []
    for _ in range(5):
        pose, ev = arena.step(FORWARD)
        events.append(ev.collision)
    # Two free steps (0.25 m), the third is cut short at the wall, the rest push against it.
    assert events == [False, False, True, True, True]
    assert pose[wall_axis] == pytest.approx(sign * LIMIT)
    assert abs(pose[0]) <= LIMIT and abs(pose[1]) <= LIMIT
    assert arena.collisions_ == 3 and arena.steps_ == 5


def test_motion_model_steps_and_turns():
    arena = Arena()
    arena.reset(pose=(0.0, 0.0, 0.0))
    pose, ev = arena.step(FORWARD)
    assert pose == pytest.approx((STEP_LENGTH, 0.0, 0.0)) and not ev.collision
    pose, _ = arena.step(BACKWARD)
    assert pose == pytest.approx((0.0, 0.0, 0.0))
    pose, _ = arena.step(TURN_LEFT)
    assert pose[2] == pytest.approx(math.radians(15))
    arena.step(TURN_RIGHT)
    pose, _ = arena.step(TURN_RIGHT)
    assert pose[2] == pytest.approx(-math.radians(15))
    # 24 turns of 15 degrees come back to the start heading (wrapped to [-pi, pi)).
    for _ in range(24):
        pose, _ = arena.step(TURN_LEFT)
    assert pose[2] == pytest.approx(-math.radians(15))


def test_step_world_is_the_vectorised_step():
    rng = np.random.default_rng(0)
    P = np.array([random_pose(rng) for _ in range(50)])
    A = rng.integers(4, size=50)
    nX, nY, nth, col = step_world(P[:, 0], P[:, 1], P[:, 2], A)
    arena = Arena()
    for i in range(50):
        arena.reset(pose=P[i])
        pose, ev = arena.step(int(A[i]))
        assert pose == pytest.approx((nX[i], nY[i], nth[i]))
        assert ev.collision == col[i]


def test_target_reached_at_the_table_only():
    arena = Arena()
    arena.reset(pose=perceived_to_world(DOCK_MAX_X + 0.1, 0.0, 0.0))
    _, ev = arena.step(FORWARD)  # x drops by 0.1 to just inside the dock zone
    assert ev.target_reached
    assert docked(0.2, 0.0, 0.0) and not docked(0.2, DOCK_MAX_Y + 0.01, 0.0)
    assert not docked(0.2, 0.0, DOCK_MAX_PHI + 1) and not docked(DOCK_MAX_X + 0.01, 0.0, 0.0)


@pytest.mark.parametrize("pose", [
    (LIMIT + 0.01, 0.0, 0.0), (0.0, -1.5, 0.0), (float("nan"), 0.0, 0.0),
    (0.0, 0.0, float("inf")), (0.0, 0.0), "abc", None])
def test_bad_poses_raise_clear_value_errors(pose):
    with pytest.raises(ValueError, match="pose"):
        validate_pose(pose)
    if pose is not None:  # pose=None means "random" for reset
        with pytest.raises(ValueError):
            Arena().reset(pose=pose)


@pytest.mark.parametrize("action", [4, -1, 1.0, "forward", True, None])
def test_bad_actions_raise_clear_value_errors(action):
    with pytest.raises(ValueError, match="action"):
        validate_action(action)
    arena = Arena()
    arena.reset(seed=0)
    with pytest.raises(ValueError):
        arena.step(action)


def test_perceptual_frame_round_trip_and_orientation():
    rng = np.random.default_rng(1)
    P = np.array([random_pose(rng) for _ in range(100)])
    x, y, phi = world_to_perceived(P[:, 0], P[:, 1], P[:, 2])
    back = np.column_stack(perceived_to_world(x, y, phi))
    np.testing.assert_allclose(back[:, :2], P[:, :2])
    np.testing.assert_allclose(np.cos(back[:, 2] - P[:, 2]), 1.0)
    # Facing the front (top) wall: phi = 0; touching it: first x unit; centre: last-but-middle.
    xs, ys, ph = world_to_perceived(0.0, LIMIT, math.pi / 2)
    assert (xs, ys, ph) == pytest.approx((frame.ROBOT_RADIUS, 0.0, 0.0))
    ix, iy, iphi = perceived_bins(xs, ys, ph)
    assert ix == 0 and iphi == 12 and iy in (17, 18)  # y = 0 lies between the two middle units
    assert perceived_bins(*world_to_perceived(0.0, -LIMIT, 0.0))[0] == frame.N_X - 1
    assert world_to_perceived(0.0, 0.0, math.pi)[2] == pytest.approx(90.0)  # turned left


def test_perceived_bins_are_the_nearest_units():
    rng = np.random.default_rng(2)
    x = rng.uniform(0.1, 1.9, 500)
    y = rng.uniform(-0.9, 0.9, 500)
    phi = rng.uniform(-180, 180, 500)
    ix, iy, iphi = perceived_bins(x, y, phi)
    np.testing.assert_array_equal(ix, np.abs(x[:, None] - frame.X_CENTRES).argmin(1))
    np.testing.assert_array_equal(iy, np.abs(y[:, None] - frame.Y_CENTRES).argmin(1))
    dphi = np.abs(frame.wrap_deg(phi[:, None] - frame.PHI_CENTRES))
    np.testing.assert_array_equal(iphi, dphi.argmin(1))
