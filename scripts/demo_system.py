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
import contextlib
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


def perform_trials(listener, nodes, model, s_done, starts, alone):
    """Each word from each start: ``mirrorbot say`` to the live student, the same episode offline.

    ``alone``: the offline episode runs without the controller memories, as the live student
    was told by its ``network_only`` parameter.  Counts per word (live, offline, teacher
    successes; trials; trials whose live and offline episodes had the same length).
    """
    from mirrorbot_sim.frame import world_to_perceived
    from mirrorbot_student.evaluate import network_only, student_policy
    from mirrorbot_teacher.behaviours import run_episode, teacher_action

    perf = {w: {"live": 0, "offline": 0, "teacher": 0, "n": 0, "same_steps": 0, "differ": []}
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
            if live["network_only"] != alone:
                raise RuntimeError(f"the student performed {word!r} with network_only="
                                   f"{live['network_only']}, expected {alone}")
            with network_only(model) if alone else contextlib.nullcontext():
                off = run_episode(word, tuple(pose), student_policy(model))
            p = perf[word]
            p["n"] += 1
            p["live"] += bool(live["success"])
            p["offline"] += bool(off.success)
            p["teacher"] += bool(run_episode(word, tuple(pose), teacher_action).success)
            p["same_steps"] += live["steps"] == off.steps
            if live["steps"] != off.steps:
                p["differ"].append(f"{word} from ({x:.2f}, {y:.2f}, {phi:.0f} deg): live "
                                   f"{live['steps']} steps, offline {off.steps}")
    return perf


def _frac(a, b):
    return f"{a}/{b} ({a / b:.0%})" if b else "-"


def result_table(step, episode, perf):
    """The demo's table: recognition per step / episode; per way of performing (network only,
    with the controller memories) the live and offline successes; the teacher's."""
    cols = [how for how in ("network_only", "with_controller") if how in perf]
    step, episode = {**step}, {**episode}
    step["all"] = [sum(step[w][i] for w in WORDS) for i in (0, 1)]
    episode["all"] = [sum(episode[w][i] for w in WORDS) for i in (0, 1)]
    keys = ("live", "offline", "teacher", "n")
    perf = {how: {**perf[how], "all": {k: sum(perf[how][w][k] for w in WORDS) for k in keys}}
            for how in cols}
    head = f"{'word':<6} {'recognition, steps':<22} {'recognition, episodes':<23} "
    head += "".join(f"{'live, ' + how.replace('_', ' '):<27} {'offline, same starts':<21} "
                    for how in cols)
    rows = [head + "teacher"]
    for w in [*WORDS, "all"]:
        line = f"{w:<6} {_frac(*step[w]):<22} {_frac(*episode[w]):<23} "
        for how in cols:
            p = perf[how][w]
            line += f"{_frac(p['live'], p['n']):<27} {_frac(p['offline'], p['n']):<21} "
        p = perf[cols[0]][w]
        rows.append(line + _frac(p["teacher"], p["n"]))
    return rows


def student_weights(args, nodes, out):
    """The student's weight file and where it came from: learned online, shipped, or offline."""
    if args.online:
        weights = train_online(nodes, args.steps, out / "online_student.npz", args.model,
                               args.config)
        return weights, f"learned online through the topics ({args.steps} steps)"
    if args.weights and Path(args.weights).exists():
        return Path(args.weights), f"loaded from {args.weights}"
    print("-- no shipped weights: training a small model offline first (60k steps)", flush=True)
    return offline_weights(out / "offline_student.npz"), \
        "trained offline (no shipped weights found)"


def score_recognition(t_poses, t_cmds, t_words, recog, recog_ep):
    """{word: [right, of]} per step (paired by stamp with the teacher's) and per episode."""
    from mirrorbot_ros import conv as rosconv
    from mirrorbot_ros.processes import episode_answers, teacher_steps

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
    return step, episode


def write_results(out, model, source, weights, figures, alive):
    """Print the results and write system_results.txt / .json into ``out``."""
    step, episode, perf = figures
    lines = [f"MirrorBot over ROS 2 (student: {type(model).__name__}, {source})", ""]
    lines += result_table(step, episode, perf)
    same = sum(p[w]["same_steps"] for p in perf.values() for w in WORDS)
    trials = sum(p[w]["n"] for p in perf.values() for w in WORDS)
    differ = [d for p in perf.values() for w in WORDS for d in p[w]["differ"]]
    lines += ["", "recognition: per step, the student's answer on /student/recognition paired by "
              "stamp with the teacher's word; per episode, /student/recognised_behaviour.",
              "performance: success by the teacher's own criteria (EpisodeTracker); network "
              "only = the student's network_only parameter true (no controller memory)"
              + ("" if "with_controller" in perf else "; this model has none") + "; live and "
              f"offline episodes had the same length in {same}/{trials} trials"
              + (" (" + "; ".join(differ) + ")." if differ else "."),
              f"all nodes alive at the end: {alive}"]
    text = "\n".join(lines)
    print("\n" + text, flush=True)
    (out / "system_results.txt").write_text(text + "\n")
    (out / "system_results.json").write_text(json.dumps(
        {"source": source, "weights": str(weights), "recognition_steps": step,
         "recognition_episodes": episode, "performance": perf, "nodes_alive": alive}, indent=2))


def run(args):
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from std_msgs.msg import String
    from visualization_msgs.msg import Marker

    from mirrorbot_student.evaluate import memory_options_on
    from mirrorbot_student.models import load_model
    from mirrorbot_teacher.teacher_eval import loop_start_poses_all

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from mirrorbot_ros.processes import NodeProcesses, Probe

    logdir = out / "system_logs"
    nodes = NodeProcesses(node_env(logdir), logdir)
    print(f"== nodes run as processes in ROS domain {nodes.env['ROS_DOMAIN_ID']} (loopback only); "
          f"logs in {nodes.logdir}", flush=True)
    listener = None
    try:
        weights, source = student_weights(args, nodes, out)
        model = load_model(weights)
        helped = bool(memory_options_on(model))     # else 'with the controller' = 'alone'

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
        step, episode = score_recognition(t_poses, t_cmds, t_words, recog, recog_ep)

        print(f"-- performance: switched to perform mode by a parameter set; {args.trials} "
              f"start poses per word (from the teacher's loop), each word said with "
              f"`mirrorbot say`, first by the network alone (network_only:=true)"
              + (", then with the controller memories" if helped else ""), flush=True)
        set_param(listener, "student", "mode", "perform")
        starts = loop_start_poses_all(args.trials, seed=args.seed + 100)
        perf = {}
        for how in (("network_only", "with_controller") if helped else ("network_only",)):
            set_param(listener, "student", "network_only", how == "network_only")
            perf[how] = perform_trials(listener, nodes, model, s_done, starts,
                                       how == "network_only")
        alive = nodes.alive(*nodes.running)
    finally:
        if listener is not None:
            listener.close()
        nodes.stop_all()

    write_results(out, model, source, weights, (step, episode, perf), alive)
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
