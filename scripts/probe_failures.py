#!/usr/bin/env python3
"""Issue 16, Part 2: how a student's network-only episodes of one word fail.

    python scripts/probe_failures.py --weights W.npz --word go [--episodes 200] [--seed 7]
        [--set KEY=VALUE ...] [--json F]

Runs ``--episodes`` episodes of ``--word`` from the start poses ``mirrorbot evaluate --seed``
uses for that word, network only (no controller memory), and sorts the failures by how they
end: a **turn cycle** (the last :data:`CYCLE` actions alternate turn right / turn left, the
two-step loop the ``no_turn_reversal`` memory stops), **stuck** (the last :data:`CYCLE`
actions each hit a wall), or **other**. Prints one JSON object: the counts, the episodes' end
reasons and, per failure, its start pose, its steps, how many of its actions the teacher would
have taken differently, its wall contacts and its last actions (F, B, R, L). The wall
contacts are also summed: over all episodes (``contacts_per_episode``, ``mirrorbot
evaluate``'s ``collisions_per_episode``), over the successful ones, and per kind of failure,
so a cell over the contacts aim shows whether its contacts come from a few episodes pushing
into a wall until the cap. A successful episode at :data:`LONG` times the teacher's steps
or more from the same start is listed too (``long``), with where it first parts from the
teacher: the step, the student's and the teacher's action there, and the coded state's
distance to the nearest wall and free distance ahead (the teacher's 'go' turns where the
wall distance is under ``GO_D_ZONE`` or the free distance short). ``--set`` takes
``mirrorbot evaluate``'s inference-time options (e.g. ``som_readout='"practised"'`` for a
file trained before it). NumPy only, no ROS.
"""
import argparse
import json
from collections import Counter

from mirrorbot_sim.constraints import seed_arg
from mirrorbot_student.evaluate import network_only, start_pose_seed, student_policy
from mirrorbot_teacher.behaviours import (
    TABLES, WORDS, coded_state, run_episode, teacher_action,
)
from mirrorbot_teacher.teacher_eval import loop_start_poses

#: Trailing actions that decide the kind of failure.
CYCLE = 8
#: A successful episode this many times the teacher's steps (same start) or more is listed.
LONG = 1.5
#: One letter per motor action (FORWARD, BACKWARD, TURN_RIGHT, TURN_LEFT).
LETTERS = "FBRL"


def kind_of_failure(actions, hits):
    """``'turn cycle'``, ``'stuck'`` or ``'other'`` from an episode's actions and wall hits."""
    tail, tail_hits = list(actions[-CYCLE:]), list(hits[-CYCLE:])
    if len(tail) == CYCLE and all(a in (2, 3) for a in tail) and all(
            x != y for x, y in zip(tail, tail[1:])):
        return "turn cycle"
    if len(tail_hits) == CYCLE and all(tail_hits):
        return "stuck"
    return "other"


def run(model, word, pose):
    """One network-only episode: its ``run_episode`` result, the actions unlike the teacher's."""
    res = run_episode(word, pose, student_policy(model))
    off = sum(int(a != teacher_action(word, q)) for q, a in zip(res.poses[:-1], res.actions))
    return res, off


def teacher_steps(word, pose):
    """The teacher's steps from ``pose``."""
    return int(run_episode(word, pose, teacher_action).steps)


def parting(word, res):
    """Where an episode first parts from the teacher: the step (None: never), the student's
    and the teacher's action, the coded state's wall and free distances (m)."""
    for k, (q, a) in enumerate(zip(res.poses, res.actions)):
        t = teacher_action(word, q)
        if a != t:
            state = coded_state(q)
            return dict(step=k, student=LETTERS[a], teacher=LETTERS[t],
                        wall_m=round(float(TABLES["dwall"][state]), 3),
                        free_m=round(float(TABLES["free"][state]), 3))
    return dict(step=None)


def failures(model, word, episodes, seed):
    """The report of :func:`main` for one word (call it inside ``network_only``)."""
    ends, kinds, kind_contacts, listed, long = Counter(), Counter(), Counter(), [], []
    contacts = success_contacts = 0
    for p in loop_start_poses(word, episodes, start_pose_seed(WORDS.index(word), seed)):
        res, off = run(model, word, p)
        hits = int(res.collisions)
        contacts += hits
        ends[f"{'success' if res.success else 'failure'}: {res.end_reason}"] += 1
        if res.success:
            success_contacts += hits
            t_steps = teacher_steps(word, p)
            if res.steps >= LONG * t_steps:
                long.append(dict(start_pose=[round(float(v), 3) for v in p],
                                 steps=int(res.steps), teacher_steps=t_steps,
                                 parts=parting(word, res)))
            continue
        kind = kind_of_failure(res.actions, res.hits)
        kinds[kind] += 1
        kind_contacts[kind] += hits
        listed.append(dict(start_pose=[round(float(v), 3) for v in p], steps=int(res.steps),
                           unlike_teacher=off, kind=kind, contacts=hits,
                           last=''.join(LETTERS[a] for a in res.actions[-2 * CYCLE:])))
    return dict(word=word, episodes=episodes, eval_seed=seed,
                success_rate=float(1.0 - sum(kinds.values()) / max(episodes, 1)),
                contacts_per_episode=contacts / max(episodes, 1),
                contacts_in_successes=success_contacts,
                ends=dict(ends), failures=dict(kinds), failure_contacts=dict(kind_contacts),
                listed=listed, long_successes=len(long), long=long)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--weights", required=True)
    ap.add_argument("--word", choices=WORDS, default="go")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=seed_arg, default=7)
    ap.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="an inference-time option of the loaded model, as in mirrorbot evaluate")
    ap.add_argument("--json", help="also write the report to this file")
    a = ap.parse_args(argv)
    if a.episodes < 1:
        raise SystemExit(f"probe_failures: --episodes must be >= 1, got {a.episodes}")
    from mirrorbot_student.cliargs import parse_overrides
    from mirrorbot_student.evaluate import apply_inference_options
    from mirrorbot_student.models import load_model
    try:
        model = load_model(a.weights)
    except (OSError, ValueError) as exc:
        raise SystemExit(f"probe_failures: {a.weights}: {exc}") from None
    try:
        apply_inference_options(model, parse_overrides(a.set))
    except ValueError as exc:
        raise SystemExit(f"probe_failures: {exc}") from None
    with network_only(model):
        report = dict(weights=a.weights, **failures(model, a.word, a.episodes, a.seed))
    text = json.dumps(report)
    print(text)
    if a.json:
        with open(a.json, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
