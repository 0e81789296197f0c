#!/usr/bin/env python3
"""The ROS 2 part of the demo: the nodes as processes; the student learns, recognises, performs.

1. weights: ``--online`` lets the student learn from the live teacher through the
   topics (sim lock-step <-> teacher <-> student ``mode:=train``) for ``--steps``
   steps; otherwise it loads ``--weights`` (default: the shipped
   ``bags/weights/single.npz``; if there is none, a small model is trained offline
   first, which is said);
2. recognition: the student (``mode:=recognise``) watches the live teacher's loop for
   ``--episodes`` behaviours; each step's answer on ``/student/recognition`` is paired
   with the teacher's word by stamp, each episode's answer on
   ``/student/recognised_behaviour`` with the word the teacher reported done;
3. performance: the student is switched to ``mode:=perform`` by a parameter set; for
   each word and each of ``--trials`` start poses (the states that behaviour meets in
   the teacher's loop) the sim puts the student's robot there, ``mirrorbot say WORD``
   instructs it and ``/student/behaviour_done`` tells whether it succeeded by the
   teacher's own criteria; the same episode run offline is shown next to it;
4. a table of what it got right, also written to ``OUT/system_results.{txt,json}``.

All nodes run in one ROS domain of their own with loopback-only discovery and are
stopped together at the end or on Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import sys
import time
from pathlib import Path

from mirrorbot_teacher.behaviours import WORDS

ROOT = Path(__file__).resolve().parents[1]


def node_env(logdir):
    """The nodes' environment: loopback discovery, one domain for this run, logs in ``logdir``."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randrange(1, 101)))
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".venv" / "numba-cache"))
    env["PYTHONUNBUFFERED"] = "1"
    env["ROS_LOG_DIR"] = str(Path(logdir) / "ros_log")
    return env


def set_param(probe, node, name, value):
    res = probe.set_param(node, name, value, timeout=15.0)
    if not res.successful:
        raise RuntimeError(f"setting {node}.{name} failed: {res.reason}")


def offline_weights(out):
    """A small single-layer model trained offline (only when no weights are shipped)."""
    from mirrorbot_student.models import make_model
    from mirrorbot_teacher.sequencer import demonstrations

    make_model("single", config="best", total_steps=60_000, seed=0).fit(
        demonstrations(60_000, seed=0)).save(out)
    return out


def train_online(nodes, steps, out, model, config):
    print(f"-- the student learns online from the live teacher through the topics ({steps} "
          f"steps, {model}/{config}; lock-step sim)", flush=True)
    t0 = time.monotonic()
    nodes.start("student", mode="train", model=model, config=config, total_steps=steps,
                out=str(out), save_every=max(1000, steps // 10), publish_activations=False)
    nodes.wait_log("student", "student ready", 180)
    nodes.start("sim", lockstep=True, seed=0, log_every=10.0)
    nodes.start("teacher")
    nodes.start("language", seed=0)
    nodes.wait_log("student", "training complete", 60 + steps / 20)
    dt = time.monotonic() - t0
    nodes.stop_all()
    print(f"   learned {steps} steps in {dt:.0f} s ({steps / dt:.0f} steps/s including start-up); "
          f"weights in {out}", flush=True)
    return out


def run(args):
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from std_msgs.msg import String
    from visualization_msgs.msg import Marker

    from mirrorbot_sim.frame import world_to_perceived
    from mirrorbot_ros import conv as rosconv
    from mirrorbot_student.evaluate import student_policy
    from mirrorbot_student.models import load_model
    from mirrorbot_teacher.behaviours import run_episode, teacher_action
    from mirrorbot_teacher.teacher_eval import loop_start_poses_all

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from mirrorbot_ros.processes import NodeProcesses, Probe, episode_answers, teacher_steps

    logdir = out / "system_logs"
    nodes = NodeProcesses(node_env(logdir), logdir)
    print(f"== nodes run as processes in ROS domain {nodes.env['ROS_DOMAIN_ID']} (loopback only); "
          f"logs in {nodes.logdir}", flush=True)
    listener = None
    try:
        if args.online:
            weights = train_online(nodes, args.steps, out / "online_student.npz", args.model,
                                   args.config)
            source = f"learned online through the topics ({args.steps} steps)"
        elif args.weights and Path(args.weights).exists():
            weights, source = Path(args.weights), f"loaded from {args.weights}"
        else:
            print("-- no shipped weights: training a small model offline first (60k steps)",
                  flush=True)
            weights = offline_weights(out / "offline_student.npz")
            source = "trained offline (no shipped weights found)"
        model = load_model(weights)

        listener = Probe(nodes.env["ROS_DOMAIN_ID"], name="demo")
        t_poses = listener.listen(PoseStamped, "/teacher/pose")
        t_cmds = listener.listen(TwistStamped, "/teacher/cmd_vel")
        t_words = listener.listen(Marker, "/teacher/behaviour")
        t_done = listener.listen(String, "/teacher/behaviour_done")
        recog = listener.listen(Marker, "/student/recognition")
        recog_ep = listener.listen(String, "/student/recognised_behaviour")
        s_done = listener.listen(String, "/student/behaviour_done")

        print(f"-- recognition: the student ({type(model).__name__}, {source}) watches the "
              f"live teacher for {args.episodes} behaviours", flush=True)
        nodes.start("student", mode="recognise", weights=str(weights))
        nodes.wait_log("student", "student ready", 120)
        nodes.start("sim", lockstep=True, seed=args.seed, log_every=0.0)
        nodes.start("teacher")
        # The teacher moves only once told a word: first make sure we hear every episode end
        # (volatile topics), so teacher and student episodes pair one to one, in order.
        subs = {t: s for t, s in ((s.topic_name, s) for s in listener.node.subscriptions)}
        if not listener.spin_until(lambda: all(
                subs[t].get_publisher_count() > 0 for t in (
                    "/teacher/behaviour_done", "/student/recognised_behaviour",
                    "/student/recognition", "/teacher/behaviour")), 60):
            raise RuntimeError("the nodes' topics did not connect")
        listener.spin_until(lambda: False, 2.0)   # and give the student's matches a moment
        nodes.start("language", seed=args.seed)
        if not listener.spin_until(
                lambda: sum(bool(m.data) for m in recog_ep) >= args.episodes, 300):
            raise RuntimeError("too few episodes recognised:\n" + nodes.log("student")[-2000:])
        listener.spin_until(lambda: False, 0.3)
        if os.environ.get("DEMO_DEBUG"):
            print("debug", len(t_poses), len(t_cmds), len(t_words), len(t_done), len(recog),
                  [m.data for m in recog_ep][:20], [m.data for m in t_done][:20])
        # steps: stamp-exact pairing of the teacher's step with the student's answer
        steps = teacher_steps(t_poses, t_cmds, t_words)
        R = {rosconv.stamp_to_ns(m.header.stamp): m.text for m in recog}
        step = {w: [0, 0] for w in WORDS}
        for k in sorted(R):
            if k in steps:
                word = steps[k][2]
                step[word][0] += R[k] == word
                step[word][1] += 1
        episode = {w: [0, 0] for w in WORDS}
        for true, said in episode_answers(t_words, recog_ep):
            episode[true][0] += said == true
            episode[true][1] += 1

        print(f"-- performance: switched to perform mode by a parameter set; {args.trials} "
              f"start poses per word (from the teacher's loop), each word said with "
              f"`mirrorbot say`", flush=True)
        set_param(listener, "student", "mode", "perform")
        starts = loop_start_poses_all(args.trials, seed=args.seed + 100)
        perf = {w: {"live": 0, "offline": 0, "teacher": 0, "n": 0, "same_steps": 0}
                for w in WORDS}
        for word in WORDS:
            for pose in starts[word]:
                x, y, phi = (float(v) for v in world_to_perceived(*pose))
                set_param(listener, "sim", "student_start", [x, y, phi])
                listener.spin_until(lambda: False, 0.3)
                n_done = len(s_done)
                res = nodes.say(word)
                if res.returncode != 0:
                    raise RuntimeError(f"mirrorbot say {word} failed: {res.stderr}")
                if not listener.spin_until(lambda: len(s_done) > n_done, 60):  # noqa: B023
                    raise RuntimeError(f"no result for {word!r}:\n" + nodes.log("student")[-2000:])
                live = json.loads(s_done[-1].data)
                off = run_episode(word, tuple(pose), student_policy(model))
                teacher = run_episode(word, tuple(pose), teacher_action)
                p = perf[word]
                p["n"] += 1
                p["live"] += bool(live["success"])
                p["offline"] += bool(off.success)
                p["teacher"] += bool(teacher.success)
                p["same_steps"] += live["steps"] == off.steps
        alive = nodes.alive(*nodes.running)
    finally:
        if listener is not None:
            listener.close()
        nodes.stop_all()

    def frac(a, b):
        return f"{a}/{b} ({a / b:.0%})" if b else "-"

    lines = [f"MirrorBot over ROS 2 (student: {type(model).__name__}, {source})", "",
             f"{'word':<6} {'recognition, steps':<22} {'recognition, episodes':<23} "
             f"{'performs (live)':<16} {'offline, same starts':<21} {'teacher':<9}"]
    for w in WORDS:
        p = perf[w]
        lines.append(f"{w:<6} {frac(*step[w]):<22} {frac(*episode[w]):<23} "
                     f"{frac(p['live'], p['n']):<16} {frac(p['offline'], p['n']):<21} "
                     f"{frac(p['teacher'], p['n']):<9}")
    tot_s = [sum(step[w][i] for w in WORDS) for i in (0, 1)]
    tot_e = [sum(episode[w][i] for w in WORDS) for i in (0, 1)]
    tot_p = [sum(perf[w][k] for w in WORDS) for k in ("live", "offline", "teacher", "n")]
    lines.append(f"{'all':<6} {frac(*tot_s):<22} {frac(*tot_e):<23} "
                 f"{frac(tot_p[0], tot_p[3]):<16} {frac(tot_p[1], tot_p[3]):<21} "
                 f"{frac(tot_p[2], tot_p[3]):<9}")
    same = sum(perf[w]["same_steps"] for w in WORDS)
    lines += ["", "recognition: per step, the student's answer on /student/recognition paired by "
              "stamp with the teacher's word; per episode, /student/recognised_behaviour.",
              f"performance: success by the teacher's own criteria (EpisodeTracker); live and "
              f"offline episodes had the same length in {same}/{tot_p[3]} trials.",
              f"all nodes alive at the end: {alive}"]
    text = "\n".join(lines)
    print("\n" + text, flush=True)
    (out / "system_results.txt").write_text(text + "\n")
    (out / "system_results.json").write_text(json.dumps(
        {"source": source, "weights": str(weights), "recognition_steps": step,
         "recognition_episodes": episode, "performance": perf, "nodes_alive": alive}, indent=2))
    return 0 if alive else 1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/demo-system", help="output folder")
    ap.add_argument("--online", action="store_true",
                    help="learn online from the live teacher instead of loading weights")
    ap.add_argument("--steps", type=int, default=30_000, help="online training steps")
    ap.add_argument("--model", default="single", choices=("single", "hierarchical"))
    ap.add_argument("--config", default="best", choices=("paper", "best"))
    ap.add_argument("--weights", default=str(ROOT / "bags" / "weights" / "single.npz"),
                    help="weights to load without --online")
    ap.add_argument("--episodes", type=int, default=30, help="behaviours to recognise")
    ap.add_argument("--trials", type=int, default=5, help="start poses per performed word")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    for name in ("steps", "episodes", "trials"):
        if getattr(a, name) < 1:
            ap.error(f"--{name} must be >= 1, got {getattr(a, name)}")
    try:
        return run(a)
    except KeyboardInterrupt:
        print("interrupted; all nodes stopped", file=sys.stderr)
        return 130
    except RuntimeError as exc:
        print(f"demo_system: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
