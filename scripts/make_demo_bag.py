#!/usr/bin/env python3
"""Write the shipped demonstration bag ``bags/teacher_demo/`` from the teacher's loop.

The teacher performs go -> pick -> lift -> go ... (``mirrorbot_teacher.sequencer.Sequencer``,
default options, so the bag's steps are exactly ``demonstrations(n, seed)``; with
``--recovery P`` its injected perturbations too, as the live teacher with that parameter
records them) and every message
is the one the live nodes publish for that step, built by the same ``rosconv`` helpers and
serialised by ``rclpy.serialization`` (byte-identical CDR), as a lock-step run would record:

* per step k, sim time ``t_k = k / rate_hz``: ``/clock`` (t_k), ``/teacher/pose`` (stamp
  t_k, frame ``arena``), ``/teacher/cmd_vel`` (the action, stamped with the pose's stamp) and
  the ``/teacher/behaviour`` Marker (text = the word, same stamp);
* ``/teacher/word`` whenever a behaviour starts, ``/teacher/behaviour_done`` when one ends
  (also 0-step behaviours whose goal already held);
* ``/arena/target`` once, ``/arena/markers`` (walls, table, teacher) every
  ``--markers-every`` steps.

Log times are the sim times (a few ns apart within a step, to keep the live order), so
``mirrorbot play --clock`` replays the sim clock. Deterministic from ``--seed``.

Usage: ``python scripts/make_demo_bag.py --steps 300000 --seed 0 --out bags/teacher_demo``
"""
from __future__ import annotations

import argparse
import sys
import time


def write_stream(w, seq, args):
    """Write the loop's steps to the open bag ``w`` (the topics as the live teacher's)."""
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    from mirrorbot_ros import conv as rosconv
    from mirrorbot_ros import bagio

    rate = args.rate_hz
    for topic, msgtype in bagio.TEACHER_TOPICS.items():
        w.add_topic(topic, msgtype)
    w.write(
        "/arena/target", 0, serialize_message(rosconv.pose_to_msg(rosconv.target_pose(), 0))
    )
    n_done = 0
    episode = None
    for k, step in enumerate(seq.steps(args.steps)):
        ns = rosconv.step_to_ns(k, rate)
        stamp = rosconv.ns_to_stamp(ns)
        w.write("/clock", ns, serialize_message(Clock(clock=stamp)))
        w.write("/teacher/pose", ns, serialize_message(rosconv.pose_to_msg(step.pose, stamp)))
        if k % args.markers_every == 0:
            w.write("/arena/markers", ns + 1, serialize_message(
                rosconv.arena_markers(step.pose, None, stamp)))
        # Behaviours that ended since the last step (incl. 0-step ones), then the new word.
        while n_done < len(seq.completed_) and seq.completed_[n_done].episode < step.episode:
            w.write("/teacher/behaviour_done", ns + 2,
                    serialize_message(String(data=seq.completed_[n_done].word)))
            n_done += 1
        if step.episode != episode:
            episode = step.episode
            w.write("/teacher/word", ns + 3, serialize_message(String(data=step.word)))
        w.write("/teacher/cmd_vel", ns + 4,
                serialize_message(rosconv.action_to_twist(step.action, stamp, rate)))
        w.write("/teacher/behaviour", ns + 5,
                serialize_message(rosconv.behaviour_marker(step.word, stamp, step.pose,
                                                           injected=not step.teacher)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=300_000, help="demonstration steps")
    ap.add_argument("--seed", type=int, default=0, help="seed of the teacher's loop")
    ap.add_argument("--rate-hz", type=float, default=10.0, help="sim step rate (sim time/step)")
    ap.add_argument("--markers-every", type=int, default=50,
                    help="publish /arena/markers every this many steps (default 50 = 5 s)")
    ap.add_argument("--level", type=int, default=19, help="zstd level of the MCAP chunks")
    ap.add_argument("--chunk-kib", type=int, default=8192,
                    help="MCAP chunk size (KiB, uncompressed; default 8192)")
    ap.add_argument("--out", default="bags/teacher_demo", help="bag directory")
    ap.add_argument("--force", action="store_true", help="replace an existing --out")
    ap.add_argument("--recovery", type=float, default=0.0,
                    help="the teacher's recovery perturbations, as its node's 'recovery' "
                         "parameter: per-step probability of an injected random action "
                         "(marker ns teacher_perturbation; the shipped bag has none)")
    ap.add_argument("--recovery-run", type=float, default=1.0,
                    help="mean length of each injected run (the node's 'recovery_run')")
    args = ap.parse_args(argv)
    if args.steps <= 0:
        ap.error(f"--steps must be > 0, got {args.steps}")
    if args.markers_every <= 0:
        ap.error(f"--markers-every must be > 0, got {args.markers_every}")

    from mirrorbot_ros import bagio
    from mirrorbot_teacher.sequencer import Sequencer, check_perturbation

    try:
        check_perturbation(args.recovery, args.recovery_run, ("--recovery", "--recovery-run"))
    except ValueError as exc:
        ap.error(str(exc))
    t0 = time.time()
    seq = Sequencer(args.seed, perturb=args.recovery, perturb_run=args.recovery_run)
    try:
        with bagio.BagWriter(args.out, force=args.force, level=args.level,
                             chunk_bytes=args.chunk_kib << 10) as w:
            write_stream(w, seq, args)
    except bagio.BagError as exc:
        print(f"make_demo_bag: {exc}", file=sys.stderr)
        return 1
    info = bagio.bag_info(args.out)
    print(f"wrote {args.out}: {args.steps} steps, {info.message_count} messages, "
          f"{info.size / 2**20:.2f} MiB, {time.time() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
