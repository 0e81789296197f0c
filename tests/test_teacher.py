"""The teacher: behaviours on the coded state, success criteria, Q-learned pick, loop."""
import json
import math

import numpy as np
import pytest

from mirrorbot_sim.arena import Arena, Events, docked, random_pose
from mirrorbot_sim.frame import (
    BACKWARD, FORWARD, LIMIT, TURN_LEFT, TURN_RIGHT, X_CENTRES, Y_CENTRES, PHI_CENTRES,
    perceived_to_world, world_to_perceived,
)
from mirrorbot_teacher import behaviours as B
from mirrorbot_teacher import rl, teacher_eval
from mirrorbot_teacher.behaviours import (
    STEP_CAP, WORDS, EpisodeTracker, coded_state, free_distance, run_episode, teacher_action,
)
from mirrorbot_teacher.sequencer import Sequencer, demonstrations


@pytest.fixture(scope="module")
def loop_starts():
    return teacher_eval.loop_start_poses_all(100, seed=11)


def _jitter_in_bin(pose, rng):
    """Another true pose in the same coded state as ``pose``."""
    ix, iy, iphi = coded_state(pose)
    dx, dy = X_CENTRES[1] - X_CENTRES[0], Y_CENTRES[1] - Y_CENTRES[0]
    x = np.clip(X_CENTRES[ix] + rng.uniform(-0.49, 0.49) * dx, 0.1, 1.9)
    y = np.clip(Y_CENTRES[iy] + rng.uniform(-0.49, 0.49) * dy, -LIMIT, LIMIT)
    phi = PHI_CENTRES[iphi] + rng.uniform(-7.4, 7.4)
    return tuple(float(v) for v in perceived_to_world(x, y, phi))


@pytest.mark.parametrize("word", WORDS)
def test_teacher_action_is_a_function_of_the_coded_state(word):
    rng = np.random.default_rng(5)
    for _ in range(300):
        p = random_pose(rng)
        q = _jitter_in_bin(p, rng)
        assert coded_state(q) == coded_state(p)
        assert teacher_action(word, q) == teacher_action(word, p)


def test_bad_word_and_bad_pose_raise_clear_errors():
    for word in ("run", "", None, "GO"):
        with pytest.raises(ValueError, match="behaviour word"):
            teacher_action(word, (0.0, 0.0, 0.0))
        with pytest.raises(ValueError, match="behaviour word"):
            EpisodeTracker(word, (0.0, 0.0, 0.0))
    for pose in ((2.0, 0.0, 0.0), (0.0, float("nan"), 0.0), (1, 2)):
        with pytest.raises(ValueError, match="pose"):
            teacher_action("go", pose)
        with pytest.raises(ValueError, match="pose"):
            run_episode("go", pose, teacher_action)
    with pytest.raises(ValueError, match="cap"):
        EpisodeTracker("go", (0.0, 0.0, 0.0), cap=0)
    with pytest.raises(ValueError, match="action"):
        run_episode("go", (0.0, 0.0, 0.0), lambda w, p: 9)


def test_free_distance_geometry():
    assert free_distance(0.0, 0.0, 0.0) == pytest.approx(LIMIT)
    assert free_distance(0.5, 0.0, math.pi) == pytest.approx(LIMIT + 0.5)
    # 45 degrees from the centre: hits the corner of the limit box.
    assert free_distance(0.0, 0.0, math.pi / 4) == pytest.approx(LIMIT * math.sqrt(2))
    assert free_distance(LIMIT, 0.0, 0.0) == pytest.approx(0.0)


def test_go_turns_toward_the_centre_at_a_wall_and_goes_forward_in_the_open():
    # Facing the right wall, close to it, above the centre line: centre is to the right.
    assert teacher_action("go", (LIMIT - 0.1, 0.3, 0.0)) == TURN_RIGHT
    assert teacher_action("go", (LIMIT - 0.1, -0.3, 0.0)) == TURN_LEFT
    assert teacher_action("go", (0.0, 0.0, 0.3)) == FORWARD


def test_lift_backs_away_from_the_table_then_turns():
    assert teacher_action("lift", perceived_to_world(0.2, 0.0, 0.0)) == BACKWARD
    assert teacher_action("lift", perceived_to_world(0.2, 0.0, 180.0 - 15)) == FORWARD
    assert teacher_action("lift", perceived_to_world(0.7, 0.3, 0.0)) in (TURN_LEFT, TURN_RIGHT)


@pytest.mark.parametrize("word, min_success", [("go", 0.95), ("pick", 0.9), ("lift", 0.95)])
def test_teacher_succeeds_from_loop_start_states(loop_starts, word, min_success):
    results = [run_episode(word, p, teacher_action) for p in loop_starts[word]]
    success = np.mean([r.success for r in results])
    assert success >= min_success
    assert np.mean([r.collisions for r in results]) < 0.05
    for r in results:
        assert r.steps <= STEP_CAP[word]
        assert r.poses.shape == (r.steps + 1, 3) and r.actions.shape == (r.steps,)
        if r.success:
            assert r.end_reason == "goal"


def test_go_end_condition_and_collision_criterion():
    # Always forward from the middle facing a wall: collides, never turns, hits the cap.
    r = run_episode("go", (0.0, 0.0, 0.0), lambda w, p: FORWARD)
    assert r.end_reason == "cap" and not r.success and r.steps == STEP_CAP["go"]
    assert r.collisions > 0
    # each step's wall hit is recorded: the last steps press into the wall, none before it
    assert r.hits.shape == (r.steps,) and r.hits.sum() == r.collisions and r.hits[-1]
    assert not r.hits[0]
    # The teacher from the same pose: forward to the wall, turns, ends clear of it.
    r = run_episode("go", (0.0, 0.0, 0.0), teacher_action)
    assert r.success and r.collisions == 0 and not r.hits.any()
    assert FORWARD in r.actions and r.actions[-1] in (TURN_LEFT, TURN_RIGHT)
    assert free_distance(*r.poses[-1]) >= B.GO_D_CLEAR - 0.1
    # Turning in the open does not count as having turned at a wall.
    r = run_episode("go", (0.0, 0.0, 0.0), lambda w, p: TURN_LEFT, cap=30)
    assert r.end_reason == "cap"


def test_pick_and_lift_trackers():
    dock = perceived_to_world(0.15, 0.0, 0.0)
    t = EpisodeTracker("pick", dock)
    assert t.done and t.success and t.steps == 0
    t = EpisodeTracker("pick", (0.0, 0.0, math.pi / 2), cap=3)
    assert not t.update((0.0, 0.1, math.pi / 2), Events(False, False))
    assert t.update((0.0, 0.2, math.pi / 2), Events(True, True))
    assert t.success and t.collisions == 1 and t.end_reason == "goal"
    with pytest.raises(ValueError, match="already ended"):
        t.update((0.0, 0.2, math.pi / 2), Events(False, False))
    # lift: the goal needs both distance from the wall and heading to the centre.
    far_facing_centre = perceived_to_world(0.7, 0.0, 180.0)
    assert EpisodeTracker("lift", far_facing_centre).done
    assert not EpisodeTracker("lift", perceived_to_world(0.3, 0.0, 180.0)).done
    assert not EpisodeTracker("lift", perceived_to_world(0.7, 0.0, 0.0)).done


def test_pick_policy_docks_from_random_poses():
    rng = np.random.default_rng(8)
    starts = np.array([random_pose(rng) for _ in range(200)])
    ok, steps = rl.greedy_rollout(B.load_pick_policy().reshape(-1), starts)
    assert ok.mean() >= 0.9
    assert 5 < steps[ok].mean() < 50


def test_q_learning_is_reproducible_and_learns():
    tiny = dict(n_robots=64, n_steps=200, pool_size=20)
    no_eval = np.zeros((1, 3))
    a = rl.PickQLearner(seed=3, **tiny).fit(eval_starts=no_eval)
    b = rl.PickQLearner(seed=3, **tiny).fit(eval_starts=no_eval)
    np.testing.assert_array_equal(a.q_, b.q_)
    c = rl.PickQLearner(seed=4, **tiny).fit(eval_starts=no_eval)
    assert not np.array_equal(a.q_, c.q_)
    # A short run (about a tenth of the default training) already docks from most starts.
    short = rl.PickQLearner(seed=3, n_robots=1024, n_steps=3000, eps_start=0.5, pool_size=40)
    short.fit(eval_starts=no_eval)
    starts = rl.pick_start_pool(100, seed=99)
    untrained = np.zeros(rl.N_STATES, dtype=int)  # argmax of an all-zero Q: always forward
    ok0, _ = rl.greedy_rollout(untrained, starts)
    ok, _ = rl.greedy_rollout(short.q_.argmax(1), starts)
    assert ok.mean() > ok0.mean() + 0.3
    with pytest.raises(ValueError, match="gamma"):
        rl.PickQLearner(gamma=1.5).fit()


def test_train_pick_command_writes_a_loadable_policy(tmp_path, capsys):
    out = tmp_path / "q.npz"
    assert rl.main(["--seed", "1", "--out", str(out), "--steps", "50", "--robots", "64",
                    "--pool-size", "20"]) == 0
    assert "train-pick: step 50/50" in capsys.readouterr().err
    policy = B.load_pick_policy(out)
    assert policy.shape == (36, 36, 24) and policy.min() >= 0 and policy.max() <= 3
    with pytest.raises(FileNotFoundError, match="train-pick"):
        B.load_pick_policy(tmp_path / "missing.npz")


def test_sequencer_loop_order_continuity_and_reproducibility():
    seq = Sequencer(seed=2, p_restart=0.0)
    steps = list(seq.steps(600))
    eps = seq.completed_
    words = [e.word for e in eps]
    assert words[:6] == ["go", "pick", "lift", "go", "pick", "lift"]
    for prev, nxt in zip(eps, eps[1:]):
        assert nxt.start_pose == prev.end_pose  # no restarts: each starts where the last ended
        assert nxt.episode == prev.episode + 1
    assert all(s.teacher for s in steps)
    for s in steps[:100]:
        assert s.action == teacher_action(s.word, s.pose)
    again = list(Sequencer(seed=2, p_restart=0.0).steps(600))
    assert again == steps
    other = list(Sequencer(seed=3, p_restart=0.0).steps(600))
    assert other != steps


def test_sequencer_restarts_and_bad_options():
    seq = Sequencer(seed=0, p_restart=1.0)
    list(seq.steps(500))
    gos = [e for e in seq.completed_ if e.word == "go"]
    lifts = {e.episode: e for e in seq.completed_ if e.word == "lift"}
    assert any(
        g.start_pose != lifts[g.episode - 1].end_pose for g in gos if g.episode - 1 in lifts
    )
    for bad in (dict(p_restart=2.0), dict(perturb=-0.1), dict(words=("go", "jump"))):
        with pytest.raises(ValueError):
            Sequencer(seed=0, **bad)
    with pytest.raises(ValueError, match="n_steps"):
        demonstrations(-1, seed=0)


def test_demonstrations_arrays_and_motor_changed():
    d = demonstrations(800, seed=4)
    n = 800
    assert d["pose"].shape == (n, 3) and d["action"].shape == (n,)
    assert set(np.unique(d["word"])) == set(WORDS)
    assert d["motor_changed"].dtype == bool and not d["motor_changed"][0]
    np.testing.assert_array_equal(d["motor_changed"][1:], d["action"][1:] != d["action"][:-1])
    assert np.all(np.diff(d["episode"]) >= 0)
    # Same coded state within one behaviour -> same action (ambiguity 0 in the stream).
    seen = {}
    for p, a, w in zip(d["pose"], d["action"], d["word"]):
        assert seen.setdefault((w, coded_state(p)), a) == a


def test_perturbations_are_flagged_and_left_out_of_the_demonstrations():
    d = demonstrations(1500, seed=6, perturb=0.2, include_perturbations=True)
    k = ~d["teacher"]
    assert 0.1 < k.mean() < 0.3
    teacher_steps = demonstrations(1500, seed=6, perturb=0.2)
    assert teacher_steps["teacher"].all()
    # The teacher's own steps are the same stream with the random steps removed.
    m = d["teacher"].sum()
    np.testing.assert_array_equal(teacher_steps["action"][:m], d["action"][d["teacher"]])
    for p, a, w in zip(
        teacher_steps["pose"][:300], teacher_steps["action"], teacher_steps["word"]
    ):
        assert a == teacher_action(w, p)


def _runs(d):
    """(action, length, episode) of each run of consecutive injected steps."""
    runs, k = [], 0
    bad = ~d["teacher"]
    while k < len(bad):
        if bad[k]:
            j = k
            while j + 1 < len(bad) and bad[j + 1] and d["episode"][j + 1] == d["episode"][k] \
                    and d["action"][j + 1] == d["action"][k]:
                j += 1
            runs.append((int(d["action"][k]), j - k + 1, int(d["episode"][k])))
            k = j + 1
        else:
            k += 1
    return runs


def test_perturbation_runs_repeat_one_action_and_take_the_robot_to_the_walls():
    plain = demonstrations(6000, seed=6, perturb=0.1, include_perturbations=True)
    same = demonstrations(6000, seed=6, perturb=0.1, perturb_run=1.0, include_perturbations=True)
    for k in plain:                        # mean 1: the stream of before, draw for draw
        np.testing.assert_array_equal(plain[k], same[k])
    d = demonstrations(6000, seed=6, perturb=0.1, perturb_run=4.0, include_perturbations=True)
    lengths = [n for _, n, _ in _runs(d)]
    assert 2.5 < np.mean(lengths) < 5.5 and max(lengths) >= 8
    assert np.mean([n for _, n, _ in _runs(plain)]) < 1.2
    # a run of one action drives the robot up to the walls, which the teacher never touches,
    # and the teacher then demonstrates the way back from there

    def at_wall(x):
        return np.abs(x["pose"][:, :2]).max(axis=1) >= 0.999 * LIMIT
    assert not at_wall(demonstrations(6000, seed=6)).any()
    assert at_wall(d).mean() > 10 * at_wall(plain).mean() > 0
    assert (at_wall(d) & d["teacher"]).sum() > 10 * (at_wall(plain) & plain["teacher"]).sum()
    with pytest.raises(ValueError, match="perturb_run"):
        Sequencer(seed=0, perturb=0.1, perturb_run=0.5)


def test_loop_start_poses_follow_the_loop():
    starts = teacher_eval.loop_start_poses_all(20, seed=5)
    assert all(v.shape == (20, 3) for v in starts.values())
    np.testing.assert_array_equal(
        teacher_eval.loop_start_poses("pick", 20, seed=5), starts["pick"]
    )
    # Lift starts where pick ended: docked at the table (pick rarely fails).
    x, y, phi = world_to_perceived(*starts["lift"].T)
    assert docked(x, y, phi).mean() >= 0.9
    # Pick starts where go ended: clear of the wall ahead.
    assert (free_distance(*starts["pick"].T) >= B.GO_D_CLEAR - 0.15).mean() >= 0.9
    with pytest.raises(ValueError, match="behaviour word"):
        teacher_eval.loop_start_poses("jump", 5, 0)


def test_teacher_eval_json(capsys):
    assert teacher_eval.main(["--episodes", "15", "--seed", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == set(WORDS)
    for word, row in out.items():  # noqa: B007
        assert 0.0 <= row["success_rate"] <= 1.0 and row["episodes"] == 15
        assert row["steps"] > 0 and row["ambiguity"] == 0.0
        assert row["states"] > 0
    assert teacher_eval.main(["--episodes", "5"]) == 0
    assert "success_rate" in capsys.readouterr().out
    # A policy that ignores the coded state is measured as ambiguous.
    rng = np.random.default_rng(0)
    noisy = teacher_eval.evaluate(10, seed=1, policy=lambda w, p: int(rng.integers(4)))
    assert noisy["go"]["ambiguity"] > 0.0


def test_arena_used_by_run_episode_matches_a_manual_rollout():
    start = (0.3, -0.2, 2.0)
    r = run_episode("pick", start, teacher_action)
    arena = Arena()
    pose = arena.reset(pose=start)
    for a, expected in zip(r.actions, r.poses[1:]):
        assert a == teacher_action("pick", pose)
        pose, _ = arena.step(int(a))
        assert pose == pytest.approx(tuple(expected))


def test_sequencer_fast_scalar_model_matches_the_arena():
    from mirrorbot_sim.arena import step_world
    from mirrorbot_sim.arena import fast_docked, fast_step
    from mirrorbot_sim.frame import fast_coded_state

    rng = np.random.default_rng(12)
    P = np.array([random_pose(rng) for _ in range(3000)])
    P[:1000, :2] = np.clip(P[:1000, :2] * 1.2, -LIMIT, LIMIT)  # many on or near the walls
    A = rng.integers(4, size=len(P))
    nX, nY, nth, col = step_world(P[:, 0], P[:, 1], P[:, 2], A)
    for i in range(len(P)):
        fX, fY, fth, fcol = fast_step(*P[i], int(A[i]))
        assert (fX, fY, fth) == pytest.approx((nX[i], nY[i], nth[i]), abs=1e-12)
        assert fcol == col[i]
        assert fast_coded_state(*P[i]) == coded_state(P[i])
        assert fast_docked(*P[i]) == docked(*world_to_perceived(*P[i]))
    # Replaying the loop's actions in an Arena gives the loop's poses.
    steps = list(Sequencer(seed=1, p_restart=0.0).steps(300))
    arena = Arena()
    arena.reset(pose=steps[0].pose)
    for s, nxt in zip(steps, steps[1:]):
        pose, _ = arena.step(s.action)
        assert pose == pytest.approx(nxt.pose, abs=1e-12)


def test_go_never_slides_along_a_wall_it_touches():
    # Touching a wall with a heading within 10 degrees of parallel (possibly slightly into
    # it): the coded heading may read 'parallel', so go must judge the worst case in the cell.
    rng = np.random.default_rng(0)
    for side in range(4):
        for _ in range(25):
            t, d = rng.uniform(-0.9, 0.9), math.radians(rng.uniform(-10, 10))
            pose = [(LIMIT, t, math.pi / 2 + d), (-LIMIT, t, -math.pi / 2 + d),
                    (t, LIMIT, math.pi + d), (t, -LIMIT, d)][side]
            r = run_episode("go", pose, teacher_action)
            assert r.success and r.collisions == 0


def test_pick_only_loop_from_random_poses():
    seq = Sequencer(seed=0, words=("pick",), p_restart=1.0)
    steps = list(seq.steps(400))
    assert {s.word for s in steps} == {"pick"}
    picks = [e for e in seq.completed_ if e.steps > 0]
    assert len(picks) >= 10 and np.mean([e.success for e in picks]) >= 0.9
    # Even without restarts the loop does not stall at the table.
    assert len(list(Sequencer(seed=0, words=("pick",), p_restart=0.0).steps(200))) == 200
