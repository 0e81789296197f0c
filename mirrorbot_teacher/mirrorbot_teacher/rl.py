# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Tabular Q-learning of the 'pick' docking behaviour over the coded state.

The paper's teacher docks at the table with "a reinforcement approach" (its
ref. [38]).  Here the state is the coded state the student perceives, the
nearest unit of each population code, ``s = (ix, iy, iphi)`` in a
36 x 36 x 24 grid, and the four motor actions are the arena's.  Many robots
are simulated at once in NumPy with :func:`mirrorbot_sim.arena.step_world`;
each transition updates (one-step Q-learning, Watkins)::

    Q[s, a] += alpha * (r + gamma * (1 - docked') * max_a' Q[s', a'] - Q[s, a])

with reward ``r = +1`` when the step docks (terminal), ``-collision_penalty``
when a wall stops the move, and ``-step_cost`` every step.  Robots start from a
mix of uniformly random poses and the states a 'pick' meets in the loop (where
'go' ended), and are restarted when docked or after ``max_episode`` steps.
Exploration is epsilon-greedy with epsilon decreasing linearly.

``mirrorbot train-pick --seed S --out FILE`` trains and saves the greedy
policy (uint8) and Q (float16) in a compressed ``.npz``; the shipped
``data/pick_q.npz`` was made with the defaults.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from mirrorbot_sim.arena import docked, random_pose, step_world
from mirrorbot_sim.constraints import check_output, seed_arg
from mirrorbot_sim.frame import (
    N_ACTIONS, N_PHI, N_X, N_Y, perceived_bins, perceived_to_world, world_to_perceived,
)

from .behaviours import PICK_Q_PATH, STEP_CAP, run_episode, teacher_action

N_STATES = N_X * N_Y * N_PHI


def state_index(X, Y, theta):
    """Flat coded-state index ``(ix * 36 + iy) * 24 + iphi`` of world poses, shape like X."""
    ix, iy, iphi = perceived_bins(*world_to_perceived(X, Y, theta))
    return (ix * N_Y + iy) * N_PHI + iphi


def pick_start_pool(n, seed):
    """Approximate loop start states of 'pick': where a teacher 'go' ended.

    Half of the 'go' episodes start where 'lift' ends after a docking (lift run
    from a random docked pose), half at uniformly random poses, as in the loop.

    Returns
    -------
    ndarray, shape (n, 3)
        World poses.
    """
    rng = np.random.default_rng(seed)
    out = np.empty((n, 3))
    for i in range(n):
        if rng.random() < 0.5:
            dock = perceived_to_world(rng.uniform(0.1, 0.25), rng.uniform(-0.12, 0.12),
                                      rng.uniform(-22.5, 22.5))
            start = run_episode("lift", dock, teacher_action).poses[-1]
        else:
            start = random_pose(rng)
        out[i] = run_episode("go", start, teacher_action).poses[-1]
    return out


def greedy_rollout(policy, starts, cap=None):
    """Run a flat greedy policy table from many starts at once (for monitoring).

    Parameters
    ----------
    policy : ndarray of int, shape (31104,)
    starts : ndarray, shape (n, 3)
        World start poses.
    cap : int, optional
        Step cap, ``STEP_CAP['pick']`` by default.

    Returns
    -------
    success : ndarray of bool, shape (n,)
    steps : ndarray of int, shape (n,)
    """
    cap = STEP_CAP["pick"] if cap is None else cap
    X, Y, th = (np.array(starts[:, k], dtype=float) for k in range(3))
    done = docked(*world_to_perceived(X, Y, th))
    steps = np.zeros(len(X), dtype=int)
    for _ in range(cap):
        if done.all():
            break
        a = policy[state_index(X, Y, th)]
        nX, nY, nth, _col = step_world(X, Y, th, a)
        live = ~done
        X, Y, th = np.where(live, nX, X), np.where(live, nY, Y), np.where(live, nth, th)
        steps += live
        done |= docked(*world_to_perceived(X, Y, th))
    return done, steps


class PickQLearner:
    """Tabular Q-learning of docking over the coded state, vectorised over robots.

    Parameters
    ----------
    seed : int
        Seeds the learner's one ``np.random.Generator`` (starts, exploration).
    n_robots : int
        Robots simulated in parallel.
    n_steps : int
        Parallel steps; ``n_robots * n_steps`` transitions in all.
    alpha, gamma : float
        Learning rate and discount.
    eps_start, eps_end : float
        Epsilon-greedy exploration, decreased linearly over training.
    step_cost, collision_penalty : float
        Reward shaping (the docking reward is +1).
    p_loop_start : float
        Share of episodes started from loop 'pick' start states (else uniform).
    max_episode : int
        A robot is restarted after this many steps without docking.
    pool_size : int
        Number of loop start states pre-computed with the teacher's 'go'.

    Attributes
    ----------
    q_ : ndarray, shape (31104, 4) float32
    policy_ : ndarray, shape (36, 36, 24) uint8
    history_ : list of dict
        Progress checkpoints (step, epsilon, greedy success on held-out starts).
    """

    def __init__(self, seed=0, n_robots=1024, n_steps=30000, alpha=0.2, gamma=0.97,
                 eps_start=1.0, eps_end=0.05, step_cost=0.01, collision_penalty=0.3,
                 p_loop_start=0.5, max_episode=150, pool_size=1000):
        self.seed = seed
        self.n_robots = n_robots
        self.n_steps = n_steps
        self.alpha = alpha
        self.gamma = gamma
        self.eps_start = eps_start
        self.eps_end = eps_end
        self.step_cost = step_cost
        self.collision_penalty = collision_penalty
        self.p_loop_start = p_loop_start
        self.max_episode = max_episode
        self.pool_size = pool_size

    def _validate(self):
        for name in ("n_robots", "n_steps", "max_episode", "pool_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        for name in ("alpha", "gamma", "eps_start", "eps_end", "p_loop_start"):
            v = getattr(self, name)
            if not 0.0 <= float(v) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1], got {v!r}")

    def _starts(self, n):
        from_pool = self.rng_.random(n) < self.p_loop_start
        pool = self.pool_[self.rng_.integers(len(self.pool_), size=n)]
        uni = np.column_stack([self.rng_.uniform(-0.9, 0.9, n), self.rng_.uniform(-0.9, 0.9, n),
                               self.rng_.uniform(-np.pi, np.pi, n)])
        return np.where(from_pool[:, None], pool, uni)

    def fit(self, progress=None, eval_starts=None):
        """Train; ``progress(line)`` gets a progress line about ten times. Returns self."""
        self._validate()
        self.rng_ = np.random.default_rng(self.seed)
        pool_seed, eval_seed = self.rng_.integers(2**31, size=2)
        self.pool_ = pick_start_pool(self.pool_size, int(pool_seed))
        if eval_starts is None:
            eval_starts = pick_start_pool(200, int(eval_seed))
        q = np.zeros((N_STATES, N_ACTIONS), dtype=np.float32)
        n = self.n_robots
        P = self._starts(n)
        X, Y, th = P[:, 0].copy(), P[:, 1].copy(), P[:, 2].copy()
        age = np.zeros(n, dtype=int)
        rows = np.arange(n)
        self.history_ = []
        t0 = time.perf_counter()
        every = max(1, self.n_steps // 10)
        for t in range(self.n_steps):
            eps = self.eps_start + (self.eps_end - self.eps_start) * t / max(1, self.n_steps - 1)
            s = state_index(X, Y, th)
            a = q[s].argmax(axis=1)
            explore = self.rng_.random(n) < eps
            a = np.where(explore, self.rng_.integers(N_ACTIONS, size=n), a)
            X, Y, th, col = step_world(X, Y, th, a)
            dock = docked(*world_to_perceived(X, Y, th))
            s2 = state_index(X, Y, th)
            r = np.where(dock, 1.0, 0.0) - self.step_cost - self.collision_penalty * col
            target = r + self.gamma * np.where(dock, 0.0, q[s2].max(axis=1))
            # Duplicate (s, a) pairs in one batch: one of them wins, fine for stochastic TD.
            q[s, a] += self.alpha * (target - q[s, a]).astype(np.float32)
            age += 1
            restart = dock | (age >= self.max_episode)
            if restart.any():
                k = rows[restart]
                P = self._starts(len(k))
                X[k], Y[k], th[k] = P[:, 0], P[:, 1], P[:, 2]
                age[k] = 0
            if (t + 1) % every == 0 or t + 1 == self.n_steps:
                ok, steps = greedy_rollout(q.argmax(axis=1), eval_starts)
                rec = {"step": t + 1, "epsilon": round(eps, 3), "success": float(ok.mean()),
                       "mean_steps": float(steps[ok].mean()) if ok.any() else float("nan"),
                       "seconds": round(time.perf_counter() - t0, 1)}
                self.history_.append(rec)
                if progress is not None:
                    progress(f"train-pick: step {t + 1}/{self.n_steps} eps={eps:.3f} "
                             f"greedy success {rec['success']:.3f} "
                             f"(mean {rec['mean_steps']:.1f} steps) {rec['seconds']:.1f}s")
        self.q_ = q
        self.policy_ = q.argmax(axis=1).astype(np.uint8).reshape(N_X, N_Y, N_PHI)
        self.train_seconds_ = time.perf_counter() - t0
        return self

    def save(self, path):
        """Write ``policy`` (uint8), ``q`` (float16) and the settings to a compressed .npz."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(
            path, policy=self.policy_,
            q=self.q_.reshape(N_X, N_Y, N_PHI, N_ACTIONS).astype(np.float16), seed=self.seed,
            n_robots=self.n_robots, n_steps=self.n_steps, alpha=self.alpha, gamma=self.gamma,
            step_cost=self.step_cost, collision_penalty=self.collision_penalty,
            train_seconds=self.train_seconds_
        )
        return path


def main(argv=None):
    """Run ``mirrorbot train-pick``.

    ``mirrorbot train-pick [--seed S] [--out FILE] [--steps N] [--robots N] [--pool-size N]``
    """
    parser = argparse.ArgumentParser(prog="mirrorbot train-pick", description=(
        "Train the 'pick' docking policy by tabular Q-learning over the coded state."))
    parser.add_argument("--seed", type=seed_arg, default=0)
    parser.add_argument(
        "--out", default=str(PICK_Q_PATH), help="output .npz (default: shipped file)"
    )
    parser.add_argument("--steps", type=int, default=PickQLearner().n_steps,
                        help="parallel training steps")
    parser.add_argument("--robots", type=int, default=PickQLearner().n_robots,
                        help="robots simulated in parallel")
    parser.add_argument("--pool-size", type=int, default=PickQLearner().pool_size,
                        help="loop start states pre-computed with the teacher's go")
    args = parser.parse_args(argv)
    try:                                # before training, which it would lose
        check_output(args.out)
    except ValueError as exc:
        parser.error(str(exc))
    learner = PickQLearner(seed=args.seed, n_steps=args.steps, n_robots=args.robots,
                           pool_size=args.pool_size)
    try:
        learner.fit(progress=lambda line: print(line, file=sys.stderr, flush=True))
    except ValueError as exc:
        parser.error(str(exc))
    path = learner.save(args.out)
    last = learner.history_[-1]
    print(
        f"saved {path} ({path.stat().st_size / 1024:.0f} KiB): greedy success "
        f"{last['success']:.3f} on held-out loop starts, trained in {learner.train_seconds_:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
