# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot teacher-eval``: how well the teacher performs each behaviour.

Each behaviour is run (with :func:`~mirrorbot_teacher.behaviours.run_episode`,
the same function and criteria the student is evaluated with) from N start
states it meets in the loop (:func:`loop_start_poses`), and summarised as
success rate, mean steps, mean collisions and *ambiguity*: the share of the
coded states visited in that behaviour at which the teacher was seen to take
more than one action (0 means the behaviour is a function of the coded state,
learnable by the student).  ``cross_conflict`` adds the share of a behaviour's
visited coded states at which another behaviour's teacher acts differently,
the ambiguity the word has to resolve (paper section 7).
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from mirrorbot_sim.arena import random_pose
from mirrorbot_sim.constraints import seed_arg
from mirrorbot_sim.frame import N_PHI, N_Y

from .behaviours import WORDS, check_word, coded_state, run_episode, teacher_action
from .sequencer import Sequencer


def loop_start_poses_all(n, seed):
    """The first ``n`` start poses of every behaviour in the teacher's loop.

    Parameters
    ----------
    n : int
        Start poses wanted per behaviour.
    seed : int
        Seeds the :class:`~mirrorbot_teacher.sequencer.Sequencer` (default options).

    Returns
    -------
    dict of str -> ndarray, shape (n, 3)
        World start poses: 'pick' where 'go' ended, 'lift' where 'pick' ended,
        'go' where 'lift' ended or at a fresh random pose.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer number of start poses, got {n!r}")
    seq = Sequencer(seed)
    starts = {w: [] for w in WORDS}
    seen = 0
    while min(len(v) for v in starts.values()) < n:
        seq.step()
        for ep in seq.completed_[seen:]:
            if len(starts[ep.word]) < n:
                starts[ep.word].append(ep.start_pose)
        seen = len(seq.completed_)
    return {w: np.asarray(v, dtype=float) for w, v in starts.items()}


def loop_start_poses(word, n, seed):
    """The first ``n`` start poses ``word`` meets in the loop seeded by ``seed``, shape (n, 3)."""
    check_word(word)
    return loop_start_poses_all(n, seed)[word]


def _flat(state):
    ix, iy, iphi = state
    return (ix * N_Y + iy) * N_PHI + iphi


def evaluate(episodes=500, seed=0, starts="loop", policy=teacher_action):
    """Run every behaviour from ``episodes`` start poses; return the summary dict.

    Parameters
    ----------
    episodes : int
    seed : int
    starts : {'loop', 'random'}
        Loop start states (:func:`loop_start_poses`) or uniformly random poses.
    policy : callable
        ``policy(word, pose) -> action`` (default: the teacher).

    Returns
    -------
    dict
        ``{word: {success_rate, steps, collisions, ambiguity, cross_conflict,
        states, episodes, cap_rate}}`` for go, pick and lift.
    """
    if starts == "loop":
        start_poses = loop_start_poses_all(episodes, seed)
    elif starts == "random":
        rng = np.random.default_rng(seed)
        start_poses = {w: np.array([random_pose(rng) for _ in range(episodes)]) for w in WORDS}
    else:
        raise ValueError(f"starts must be 'loop' or 'random', got {starts!r}")
    out, seen = {}, {}
    for word in WORDS:
        results = [run_episode(word, p, policy) for p in start_poses[word]]
        pairs = {}
        for r in results:
            for pose, a in zip(r.poses[:-1], r.actions):
                pairs.setdefault(_flat(coded_state(pose)), set()).add(int(a))
        seen[word] = pairs
        n_amb = sum(len(acts) > 1 for acts in pairs.values())
        out[word] = {
            "success_rate": float(np.mean([r.success for r in results])),
            "steps": float(np.mean([r.steps for r in results])),
            "collisions": float(np.mean([r.collisions for r in results])),
            "ambiguity": n_amb / max(1, len(pairs)),
            "states": len(pairs),
            "episodes": len(results),
            "cap_rate": float(np.mean([r.end_reason == "cap" for r in results])),
        }
    for word in WORDS:
        others = [seen[w] for w in WORDS if w != word]
        conflict = sum(any(s in o and o[s] != acts for o in others)
                       for s, acts in seen[word].items())
        out[word]["cross_conflict"] = conflict / max(1, len(seen[word]))
    return out


def _table(summary):
    cols = ("success_rate", "steps", "collisions", "ambiguity", "cross_conflict", "states")
    lines = [f"{'word':<6}" + "".join(f"{c:>15}" for c in cols)]
    for word, row in summary.items():
        cells = "".join(f"{row[c]:>15d}" if c == "states" else f"{row[c]:>15.3f}" for c in cols)
        lines.append(f"{word:<6}{cells}")
    return "\n".join(lines)


def main(argv=None):
    """``mirrorbot teacher-eval [--episodes N] [--seed S] [--starts loop|random] [--json]``."""
    parser = argparse.ArgumentParser(prog="mirrorbot teacher-eval", description=(
        "Evaluate the teacher's go, pick and lift from the start states they meet in the loop."))
    parser.add_argument("--episodes", type=int, default=500, help="episodes per behaviour")
    parser.add_argument("--seed", type=seed_arg, default=0)
    parser.add_argument("--starts", choices=("loop", "random"), default="loop")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be a positive integer, got {args.episodes}")
    t0 = time.perf_counter()
    summary = evaluate(args.episodes, args.seed, starts=args.starts)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"teacher-eval: {args.episodes} episodes per behaviour from {args.starts} "
              f"start states, seed {args.seed} ({time.perf_counter() - t0:.1f} s)")
        print(_table(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
