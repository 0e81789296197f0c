#!/usr/bin/env python3
"""Issue 16, Part 2: do the student's own states, labelled by the teacher, cut its wall contacts?

    python scripts/probe_dagger.py --seed 0 [--at 0.5] [--share 0.05] [--only-off]
        [--episodes 200] [--set KEY=VALUE ...] [--eval-seed 7] [--eval-episodes 200] [--out W.npz]
    python scripts/probe_dagger.py --diagnose W.npz --eval-seed 1201 [--eval-episodes 200]

Single ``best`` drives into the front wall on 'pick' in states the teacher never visits
(docs/models.md, "where the collisions come from").  The standard remedy in imitation
learning is to aggregate the learner's own states labelled by the expert (DAgger, Ross et al.
2011).  Here: train single ``best`` on the teacher's stream up to each fraction ``--at`` of
its schedule, run the student network only (no controller memory) for ``--episodes`` loop
episodes per word from start poses of a training-side seed, label every visited state with
the teacher's action there (:func:`teacher_action`, a function of the coded state), and
splice those steps (``--only-off``: only where the student's action differed) into the rest
of the stream as a ``--share`` of its steps, in 50 pieces between teacher pieces, so the
schedule length stays ``--steps``.  Prints one JSON line: the rollouts, step recognition and
the network-only figures on ``--eval-seed`` (``mirrorbot evaluate``'s).

``--diagnose`` runs a weights file's 'pick' episodes network only and, at each wall contact,
asks what the teacher would have done in the state before it and whether the teacher, started
there, touches a wall; for a single layer also which units win those states and what the
teacher did in the training steps they win.  A probe, not a training option: the live
student learns online from what it watches and cannot ask the teacher about its own states.
NumPy only, no ROS.
"""
import argparse
import json
import time

import numpy as np

from mirrorbot_sim.constraints import seed_arg
from mirrorbot_student.cliargs import parse_overrides
from mirrorbot_student.codes import encode
from mirrorbot_student.evaluate import evaluate, network_only, start_pose_seed, student_policy
from mirrorbot_teacher.behaviours import WORDS, run_episode, teacher_action
from mirrorbot_teacher.teacher_eval import loop_start_poses, loop_start_poses_all

#: The network-only figures printed per word (``evaluate``'s names).
KEPT = ("success_rate", "collisions_per_episode", "steps_ratio")
#: Sequencer seeds of the rollouts' start poses: training side, far from evaluation seeds.
ROLLOUT_SEED_OFFSET = 150_000


def rollout_steps(policy_for_episode, starts, only_off=False):
    """The states a policy visits, labelled with the teacher's action there.

    Parameters
    ----------
    policy_for_episode : callable () -> policy(word, pose) -> int
        A fresh policy per episode (the student's carries a memory).
    starts : dict word -> array (n, 3) of world start poses.
    only_off : bool
        Keep only the steps where the policy's action differed from the teacher's.

    Returns
    -------
    Z : array (T, 180) float32 -- [vision, the teacher's motor, language] of each kept step.
    changed : array (T,) bool -- the teacher's label changed from the episode's step before.
    info : dict -- ``steps`` visited, ``kept``, ``collisions_per_episode``.
    """
    Zs, Cs, visited, collisions, n_ep = [], [], 0, 0, 0
    for word in WORDS:
        for p in starts[word]:
            res = run_episode(word, p, policy_for_episode())
            poses = res.poses[:-1]
            label = np.array([teacher_action(word, q) for q in poses], dtype=int)
            keep = label != res.actions if only_off else np.ones(len(poses), bool)
            Zs.append(encode(poses[keep], label[keep], [word] * int(keep.sum())))
            Cs.append(np.r_[True, label[1:] != label[:-1]][keep])
            visited, collisions, n_ep = visited + len(poses), collisions + res.collisions, n_ep + 1
    Z = np.concatenate(Zs).astype(np.float32)
    info = dict(steps=visited, kept=int(len(Z)), collisions_per_episode=collisions / max(n_ep, 1))
    return Z, np.concatenate(Cs).astype(bool), info


def splice(Zt, Ct, Zd, Cd, n, share, pieces=50):
    """``n`` steps: the teacher's first ``n - share n`` and ``share n`` aggregated, interleaved.

    The aggregated steps are repeated (in order) up to their count; both streams are cut into
    ``pieces`` runs of consecutive steps, alternately teacher and aggregated.

    Returns
    -------
    Z : array (n, 180) ; changed : array (n,) bool ; spliced : int -- aggregated steps in it.
    """
    nd = int(share * n) if len(Zd) else 0
    reps = -(-nd // max(len(Zd), 1))
    Zd = np.concatenate([Zd] * reps)[:nd] if nd else Zd[:0]
    Cd = np.concatenate([Cd] * reps)[:nd] if nd else Cd[:0]
    Zt, Ct = Zt[:n - nd], Ct[:n - nd]
    t_parts = np.array_split(np.arange(len(Zt)), pieces)
    d_parts = np.array_split(np.arange(len(Zd)), pieces)
    order = [(Zt[i], Ct[i], Zd[j], Cd[j]) for i, j in zip(t_parts, d_parts)]
    Z = np.concatenate([z for zt, _, zd, _ in order for z in (zt, zd)])
    C = np.concatenate([c for _, ct, _, cd in order for c in (ct, cd)])
    return Z, C, nd


def train(seed, steps, at, share, episodes, only_off, overrides):
    """Single ``best`` trained with the aggregated rollouts; returns ``(model, rounds)``."""
    from mirrorbot_student.models import SingleLayerStudent, encode_demos
    from mirrorbot_student.training import training_data
    model = SingleLayerStudent(config="best", seed=seed, total_steps=steps, **overrides)
    d = training_data("single", steps, seed, recovery=model.params["recovery"],
                      recovery_run=model.params["recovery_run"])
    Z, changed = encode_demos(d, steps)
    cuts = [int(f * steps) for f in at] + [steps]
    model.fit((Z[:cuts[0]], changed[:cuts[0]]))
    rounds = []
    for r, (s, e) in enumerate(zip(cuts[:-1], cuts[1:])):
        starts = loop_start_poses_all(episodes, ROLLOUT_SEED_OFFSET + 1000 * r + seed)
        with network_only(model):           # the network's own states: no controller memory
            Zd, Cd, info = rollout_steps(lambda: student_policy(model), starts, only_off)
        Zs, Cs, spliced = splice(Z[s:], changed[s:], Zd, Cd, e - s, share)
        model.fit((Zs, Cs))
        rounds.append(dict(info, at_step=s, spliced=spliced))
    return model, rounds


def diagnose(model, seed, episodes):
    """'pick' contacts of ``model`` (call it inside ``network_only``): what the teacher does."""
    out = dict(episodes=episodes, episodes_with_contact=0, contacts=0,
               contacts_in_successful_episodes=0, teacher_takes_the_same_action=0,
               teacher_touches_a_wall_from_there=0)
    poses = []
    for p in loop_start_poses("pick", episodes, start_pose_seed(1, seed)):
        res = run_episode("pick", p, student_policy(model))
        hits = [(res.poses[k], res.actions[k]) for k in np.flatnonzero(res.hits)]
        out["episodes_with_contact"] += bool(hits)
        out["contacts"] += len(hits)
        out["contacts_in_successful_episodes"] += len(hits) * int(res.success)
        for q, a in hits:
            out["teacher_takes_the_same_action"] += int(teacher_action("pick", q) == a)
            out["teacher_touches_a_wall_from_there"] += int(
                run_episode("pick", q, teacher_action).collisions > 0)
            poses.append(q)
    if poses and model.MODEL == "single":
        out["units"] = contact_units(model, np.asarray(poses))
    return out


def contact_units(model, poses, stream_steps=200_000, top=5):
    """The single layer's winning units at the contacts, and the teacher's steps they win.

    The winner with motor omitted (as the student performs), per contact pose; for each of the
    ``top`` units winning the most contacts, how many of the teacher's 'pick' steps among the
    first ``stream_steps`` of the model's training stream it wins (full input) and their
    actions (forward, backward, right, left).
    """
    from mirrorbot_student.codes import language_code, vision_code_world
    from mirrorbot_student.models import L, M, V, encode_demos
    from mirrorbot_student.training import training_data
    lang = np.tile(np.asarray(language_code("pick"), np.float32), (len(poses), 1))
    vision = np.asarray(vision_code_world(poses), np.float32).reshape(len(poses), -1)
    at_contact = model.hidden_activation(vision=vision, language=lang).argmax(axis=1)
    d = training_data("single", stream_steps, model.seed, recovery=model.params["recovery"],
                      recovery_run=model.params["recovery_run"])
    Z, _ = encode_demos(d, stream_steps)
    Z = Z[np.asarray(d["word"]).astype(str)[:len(Z)] == "pick"]
    won = model.hidden_activation(vision=Z[:, V], motor=Z[:, M], language=Z[:, L]).argmax(1)
    action = Z[:, M].argmax(axis=1)
    units, counts = np.unique(at_contact, return_counts=True)
    rows = []
    for k in np.argsort(-counts, kind="stable")[:top]:
        mine = won == units[k]
        rows.append(dict(unit=int(units[k]), contacts=int(counts[k]),
                         teacher_pick_steps_won=int(mine.sum()),
                         their_actions=np.bincount(action[mine], minlength=4).tolist()))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=seed_arg, default=0)
    ap.add_argument("--steps", type=int, default=1_000_000)
    ap.add_argument("--at", type=float, nargs="+", default=[0.5],
                    help="fractions of the schedule at which the student's states are added")
    ap.add_argument("--share", type=float, default=0.05)
    ap.add_argument("--only-off", action="store_true")
    ap.add_argument("--episodes", type=int, default=200, help="rollout episodes per word")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="a hyperparameter of single best (JSON value), as mirrorbot train's")
    ap.add_argument("--eval-seed", type=seed_arg, default=7)
    ap.add_argument("--eval-episodes", type=int, default=200)
    ap.add_argument("--out", help="also save the weights here")
    ap.add_argument("--diagnose", metavar="WEIGHTS")
    a = ap.parse_args(argv)
    if a.episodes < 1 or a.eval_episodes < 1:
        ap.error("--episodes and --eval-episodes must be positive")
    if not (0 <= a.share < 1) or not all(0 < f < 1 for f in a.at) or a.at != sorted(a.at):
        ap.error(f"--share must lie in [0, 1) and --at be increasing fractions in (0, 1), got "
                 f"{a.share} and {a.at}")
    if a.diagnose:
        from mirrorbot_student.models import load_model
        model = load_model(a.diagnose)
        with network_only(model):
            found = diagnose(model, a.eval_seed, a.eval_episodes)
        print(json.dumps(dict(weights=a.diagnose, eval_seed=a.eval_seed, **found)))
        return
    t0 = time.time()
    try:
        overrides = parse_overrides(a.set)
    except ValueError as exc:
        ap.error(str(exc))
    model, rounds = train(a.seed, a.steps, a.at, a.share, a.episodes, a.only_off, overrides)
    if a.out:
        model.save(a.out)
    res = evaluate(model, episodes=a.eval_episodes, seed=a.eval_seed, with_ceiling=False)
    perf = res["performance_network_only"]
    print(json.dumps(dict(
        seed=a.seed, steps=a.steps, at=a.at, share=a.share, only_off=a.only_off,
        episodes=a.episodes, set=a.set, rounds=rounds, eval_seed=a.eval_seed,
        step_recognition=res["recognition"]["step_accuracy"],
        network_only={w: {k: perf[w][k] for k in KEPT} for w in WORDS},
        seconds=round(time.time() - t0, 1))))


if __name__ == "__main__":
    main()
