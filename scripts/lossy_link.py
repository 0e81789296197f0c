"""The student performs across a link that loses packets: live episodes against offline ones.

    sudo .venv/bin/python scripts/lossy_link.py [--rate 2mbit] [--trials 10] [--json F]

Builds a 2-host lab (tests/netns.py), UDPv4 only: host 0 runs the sim (lock-step), the teacher,
the language node and a driver; host 1 runs the student (the shipped weights unless
``--weights``). Once the student performs and it and the sim have matched each other's
endpoints of the loop (their ``/diagnostics``), both ends of host 1's link get a
token bucket (``Lab.shape``: tc tbf, tail drop past ``--limit`` queued bytes), so packets to and
from the student are lost whenever the traffic outruns ``--rate``; then the teacher is told
its first word. The driver, for each word and each of ``--trials`` start poses of
the teacher's loop, moves the student there (the sim's ``student_start``), sends the student a
``Perform`` goal (network only) and runs the same episode offline. Prints, per word, how many
live episodes had the offline episode's length and outcome, and the packets the link dropped;
``--json`` writes every trial. A report, not a test (tests/test_netns_lossy.py is the test):
how much is lost depends on the machine's load.

``--shape-from-start`` shapes the link before any node starts and starts the language node
with the others (the teacher then runs alone, as fast as it answers, until the student
joins); ``--max-real-time-factor F`` caps the sim's lock-step loop (its parameter
``max_real_time_factor``), which keeps that start from outrunning the link.
``--discovery server`` runs Fast DDS's discovery server in a third namespace of the lab
(unshaped) and makes every node its client; ``--discover-timeout S`` is how long the driver
waits for the student's action server, and again for the loop matched both ways (the
summary's ``ready_after``: seconds from the driver's start until it said it was ready,
``None`` if it never did); ``--max-msg-size B`` caps Fast DDS's datagrams for every process
of the lab (docs/multihost.md, "Datagrams within the MTU"); ``--no-loop-wait`` starts the
trials once the student performs, without the wait for the loop (a driver written without it:
what the student's own guard against unapplied answers does, docs/multihost.md); ``--sniff``
captures host 1's link and counts its datagrams (``Lab.sniff``; "Why the discovery server
needs the cap").
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
import netns  # noqa: E402

CLI = (sys.executable, "-m", "mirrorbot_ros.cli")
READY = "DRIVER READY"     # the driver's line once the student performs
GOAL_TIMEOUT = 90.0       # s for one Perform goal's result (a cap of 100 steps takes ~2 s)


def _trial(probe, client, model, word, pose):
    """Move the student to ``pose``, perform ``word`` live and offline; one row."""
    from mirrorbot_interfaces.action import Perform
    from mirrorbot_sim.frame import world_to_perceived
    from mirrorbot_student.evaluate import network_only, student_policy
    from mirrorbot_teacher.behaviours import run_episode

    t0, started = time.monotonic(), time.time()    # wall clock: the nodes' log stamps
    start = [float(v) for v in world_to_perceived(*pose)]
    moved = probe.set_param("sim", "student_start", start, timeout=30)
    if not moved.successful:
        raise RuntimeError(f"sim refused student_start {start}: {moved.reason}")
    probe.spin_for(0.3)
    sent = client.send_goal_async(Perform.Goal(word=word, network_only=True))
    live = None
    if probe.spin_until(sent.done, 30) and sent.result().accepted:
        fut = sent.result().get_result_async()
        if probe.spin_until(fut.done, GOAL_TIMEOUT):
            live = fut.result().result
    with network_only(model):
        off = run_episode(word, tuple(pose), student_policy(model))
    return {"word": word, "pose": [float(v) for v in pose],
            "live": None if live is None else {
                "success": bool(live.success), "steps": int(live.steps),
                "collisions": int(live.collisions), "end_reason": live.end_reason},
            "offline": {"success": bool(off.success), "steps": int(off.steps),
                        "collisions": int(off.collisions)},
            "started": round(started, 3), "seconds": round(time.monotonic() - t0, 2)}


def drive(a) -> int:
    """Inside host 0: every word from every start, live and offline; rows to ``a.out``."""
    from rclpy.action import ActionClient

    from mirrorbot_interfaces.action import Perform
    from mirrorbot_ros import contract
    from mirrorbot_ros.processes import Probe
    from mirrorbot_student.models import load_model
    from mirrorbot_teacher.behaviours import WORDS
    from mirrorbot_teacher.teacher_eval import loop_start_poses_all

    model = load_model(a.weights)
    probe = Probe(os.environ["ROS_DOMAIN_ID"], name="lossy_link_driver")
    rows = []
    try:
        client = ActionClient(probe.node, Perform, "/student/perform")
        if not probe.spin_until(client.server_is_ready, a.discover_timeout):
            raise RuntimeError(f"no /student/perform action server after {a.discover_timeout} s")
        if not probe.set_param("student", "mode", "perform", timeout=30).successful:
            raise RuntimeError("the student refused mode perform")
        # The driver seeing the action server does not mean the sim hears the student: under
        # load the sim's reader of /student/cmd_vel matched 3-4 s later in 4 of 70 runs with
        # both cores busy, and the first trial ran unanswered ('go' 60 steps against 2).
        if not a.no_loop_wait:
            probe.wait_matched(contract.loop_matched(), timeout=a.discover_timeout)
        print(READY, flush=True)
        if not probe.spin_until(Path(a.go).exists, 60):
            raise RuntimeError(f"no {a.go} 60 s after {READY}")
        starts = loop_start_poses_all(a.trials, seed=a.seed + 100)
        for word in WORDS:
            for pose in starts[word]:
                rows.append(_trial(probe, client, model, word, pose))
                print(json.dumps(rows[-1]), flush=True)
    finally:
        Path(a.out).write_text(json.dumps(rows))
        probe.close()
    return 0


def same(row) -> bool:
    """Whether the live episode had the offline episode's outcome, length and collisions."""
    return row["live"] is not None and all(
        row["live"][k] == row["offline"][k] for k in ("success", "steps", "collisions"))


def run(a) -> dict:
    """Build the lab, shape host 1's link, run the nodes and the driver; the summary."""
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    env = {"NUMBA_CACHE_DIR": str(ROOT / ".venv" / "numba-cache")}
    procs = {}
    go = out / "shaped"
    go.unlink(missing_ok=True)
    ready_after = None
    # Fast DDS sends datagrams of up to 64 kB, which IP splits into frames; one frame lost
    # loses the datagram. --max-msg-size caps them (the builtin transport's max_msg_size).
    transports = {"FASTDDS_BUILTIN_TRANSPORTS": f"UDPv4?max_msg_size={a.max_msg_size}"} \
        if a.max_msg_size else {}
    with netns.Lab(2, a.discovery, log_dir=out / "ros_log", env=transports) as lab:
        if a.sniff:
            lab.sniff(1, out / "sniff.jsonl", a.timeout + 60)

        def start(host, name, argv):
            with open(out / f"{name}.log", "w") as f:
                procs[name] = lab.popen(host, argv, stdout=f, stderr=subprocess.STDOUT,
                                        cwd=ROOT, env=env)

        language = [*CLI, "language", "--ros-args", "-p", f"seed:={a.seed}"]
        if a.shape_from_start and a.rate:
            lab.shape(1, a.rate, a.burst, a.limit)
        start(1, "student", [*CLI, "student", "--ros-args", "-p", "mode:=recognise", "-p",
                             f"weights:={a.weights}", "-p", "publish_activations:=false"])
        start(0, "sim", [*CLI, "sim", "--ros-args", "-p", "lockstep:=true",
                         "-p", f"seed:={a.seed}", "-p", "log_every:=5.0",
                         "-p", f"max_real_time_factor:={a.max_real_time_factor!r}"])
        start(0, "teacher", [*CLI, "teacher"])
        if a.shape_from_start:
            start(0, "language", language)
        t0 = time.monotonic()
        start(0, "driver", [sys.executable, __file__, "drive", "--out", out / "trials.json",
                            "--weights", a.weights, "--trials", a.trials, "--seed", a.seed,
                            "--go", go, "--discover-timeout", a.discover_timeout,
                            *(["--no-loop-wait"] if a.no_loop_wait else [])])
        # By default the link turns lossy, and the teacher is told its first word, only once
        # the student performs and the loop is matched (the driver says READY), as the
        # classroom test starts the language node once every reader matched. Shaped from the
        # start, uncapped, the teacher alone before the student joined the loop flooded the
        # link in 9 of 20 runs; with Fast DDS's default datagrams discovery missed 120 s in 3
        # of 25 runs (the discovery server in 6 of 6), with --max-msg-size 1400 in none
        # (docs/multihost.md, "A cap on the loop's rate", "Datagrams within the MTU").
        while procs["driver"].poll() is None and time.monotonic() - t0 < a.timeout:
            if not go.exists() and READY in (out / "driver.log").read_text():
                ready_after = round(time.monotonic() - t0, 1)
                if not a.shape_from_start:
                    if a.rate:
                        lab.shape(1, a.rate, a.burst, a.limit)
                    start(0, "language", language)
                go.touch()
            time.sleep(0.2)
        seconds = time.monotonic() - t0
        drops = lab.link_drops(1) if a.rate else None
        # datagrams over the MTU that IP split: one frame lost loses the datagram
        frags = {h: lab.ip_counters(h)["FragCreates"]
                 for h in (0, 1, *(["ds"] if lab.server else []))}
        alive = {n: p.poll() is None for n, p in procs.items() if n != "driver"}
        datagrams = _datagrams(out / "sniff.jsonl") if a.sniff else None
        for p in procs.values():
            netns._stop(p)
    rows = json.loads((out / "trials.json").read_text()) if (out / "trials.json").exists() else []
    return {"rate": a.rate, "burst": a.burst, "limit": a.limit, "seed": a.seed,
            "shape_from_start": a.shape_from_start, "max_real_time_factor": a.max_real_time_factor,
            "discovery": a.discovery, "discover_timeout": a.discover_timeout,
            "ready_after": ready_after, "max_msg_size": a.max_msg_size, "ip_fragments": frags,
            "loop_wait": not a.no_loop_wait, "datagrams": datagrams,
            "weights": str(a.weights), "trials": rows, "link": drops, "alive": alive,
            "driver_exit": procs["driver"].returncode, "seconds": round(seconds, 1)}


def _datagrams(path) -> dict:
    """What crossed the student's link so far (``Lab.sniff``): ``netns_sniff.summarise``."""
    import netns_sniff

    return netns_sniff.summarise(netns_sniff.read(path))


def report(res) -> str:
    from mirrorbot_teacher.behaviours import WORDS

    lines = [f"{'word':<6} {'trials':>6} {'live = offline':>15} {'live successes':>15} "
             f"{'offline successes':>18}"]
    for w in WORDS:
        rows = [r for r in res["trials"] if r["word"] == w]
        lines.append(f"{w:<6} {len(rows):>6} {sum(map(same, rows)):>15} "
                     f"{sum(bool(r['live'] and r['live']['success']) for r in rows):>15} "
                     f"{sum(r['offline']['success'] for r in rows):>18}")
    link = res["link"]
    lines.append("link of the student's host: " + ("not shaped" if link is None else (
        f"sent {link['sent']['in']} / dropped {link['dropped']['in']} packets to it, "
        f"sent {link['sent']['out']} / dropped {link['dropped']['out']} from it "
        f"(tbf {res['rate']}, burst {res['burst']} B, limit {res['limit']} B)")))
    for r in res["trials"]:
        if not same(r):
            lines.append(f"  differs: {r['word']} from {[round(v, 2) for v in r['pose']]}: "
                         f"live {r['live']}, offline {r['offline']}")
    lines.append("IP fragments made, per host: " + ", ".join(
        f"{h} {n}" for h, n in res["ip_fragments"].items()))
    for way, d in (res.get("datagrams") or {}).items():
        lines.append(f"datagrams {way} 1: {d['datagrams']}, {d['split by IP']} split by IP "
                     f"(largest {d['largest']} B; split: {d['split, by writer']})")
    ready = res["ready_after"]
    lines.append(f"{res['discovery']} discovery; the driver " + (
        f"was ready after {ready} s" if ready is not None else
        f"never saw the student perform (waited {res['discover_timeout']} s)"))
    lines.append(f"nodes alive at the end: {res['alive']}; {res['seconds']} s")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd")
    d = sub.add_parser("drive", help="(inside a lab host) the driver")
    d.add_argument("--out", required=True)
    d.add_argument("--weights", required=True)
    d.add_argument("--trials", type=int, required=True)
    d.add_argument("--seed", type=int, required=True)
    d.add_argument("--go", required=True, help="start the trials once this file exists")
    d.add_argument("--discover-timeout", type=float, required=True)
    d.add_argument("--no-loop-wait", action="store_true")
    ap.add_argument("--out", default="runs/lossy-link", help="logs and trials.json go here")
    ap.add_argument("--weights", default=str(ROOT / "bags" / "weights" / "single.npz"))
    ap.add_argument("--rate", default="2mbit", help="tbf rate ('' = no shaping)")
    ap.add_argument("--burst", type=int, default=3000, help="tbf burst, bytes")
    ap.add_argument("--limit", type=int, default=4000, help="tbf queue limit, bytes")
    ap.add_argument("--trials", type=int, default=10, help="start poses per word")
    ap.add_argument("--seed", type=int, default=1, help="sim and language seed; starts: +100")
    ap.add_argument("--timeout", type=float, default=1200.0, help="s for the whole driver")
    ap.add_argument("--json", default="", help="write the summary here too")
    ap.add_argument("--shape-from-start", action="store_true",
                    help="shape the link before the nodes start; the language node starts "
                    "with them")
    ap.add_argument("--max-real-time-factor", type=float, default=0.0,
                    help="the sim's max_real_time_factor (0 = no cap)")
    ap.add_argument("--discovery", choices=("simple", "server"), default="simple",
                    help="simple discovery, or every node a client of a discovery server")
    ap.add_argument("--discover-timeout", type=float, default=60.0,
                    help="s the driver waits for the student's action server, and for the "
                    "loop matched both ways")
    ap.add_argument("--max-msg-size", type=int, default=0,
                    help="bytes: Fast DDS's largest datagram (0 = its default, 65500)")
    ap.add_argument("--sniff", action="store_true",
                    help="capture host 1's link (tests/netns_sniff.py) into OUT/sniff.jsonl; "
                    "the summary counts its datagrams, those IP split and who sent them")
    ap.add_argument("--no-loop-wait", action="store_true",
                    help="start the trials once the student performs, without waiting for "
                    "the loop matched both ways (measures the student's own guard against "
                    "answers the sim never applied)")
    a = ap.parse_args(argv)
    if a.cmd == "drive":
        try:
            return drive(a)
        except (RuntimeError, AssertionError) as exc:   # no student, or not matched in time
            print(f"lossy_link driver: {exc}", file=sys.stderr, flush=True)
            return 1
    if (why := netns.skip_reason()) is not None:
        sys.exit(f"lossy_link: {why}")
    if not Path(a.weights).exists():
        sys.exit(f"lossy_link: no weight file {a.weights}")
    if a.max_msg_size and not 576 <= a.max_msg_size <= 65500:
        sys.exit(f"lossy_link: --max-msg-size must be 0 (Fast DDS's default) or 576..65500 "
                 f"bytes, got {a.max_msg_size}")
    for name in ("trials", "burst", "limit"):
        if getattr(a, name) < 1:
            sys.exit(f"lossy_link: --{name} must be >= 1, got {getattr(a, name)}")
    if not 0 < a.discover_timeout < float("inf"):
        sys.exit(f"lossy_link: --discover-timeout must be a number of seconds > 0, "
                 f"got {a.discover_timeout}")
    if not 0 <= a.max_real_time_factor < float("inf"):
        sys.exit(f"lossy_link: --max-real-time-factor must be a number >= 0 (0 = no cap), "
                 f"got {a.max_real_time_factor}")
    try:
        res = run(a)
    except RuntimeError as exc:       # ip / tc refused (e.g. a --rate tc cannot read)
        sys.exit(f"lossy_link: {exc}")
    print(report(res), flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    ok = res["driver_exit"] == 0 and all(res["alive"].values())
    return 0 if ok and all(map(same, res["trials"])) else 1


if __name__ == "__main__":
    sys.exit(main())
