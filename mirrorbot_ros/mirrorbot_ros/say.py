# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot say WORD [--ns /s2]``: tell a student what to perform.

Publishes one ``std_msgs/String`` on the student's ``instruction`` (``--ns``, default
``/student``: ``/student/instruction``), what
``ros2 topic pub --once /student/instruction std_msgs/msg/String "data: pick"``
would do, but first waits (at most ``--timeout`` s) until a subscriber has
matched, so the message is not lost to discovery, and then until it has been
acknowledged (reliable QoS).  Exit status 0 when delivered; 1 with a clear
message when no student listens.

``--action`` sends the word as a goal of the student's ``Perform`` action instead,
prints one line per feedback (step, pose, action) and the result, and exits with
0 when the behaviour succeeded, 1 when it did not (or was refused), 130 on Ctrl-C
(the goal is cancelled first).  ``--network-only`` (with ``--action``) performs that goal
without the controller memories, whatever the student's ``network_only`` parameter.
"""
from __future__ import annotations

import argparse
import sys
import time

from mirrorbot_ros.contract import NODE_NS


def build_parser():
    ap = argparse.ArgumentParser(
        prog="mirrorbot say",
        description="Publish an instruction word to a student on <ns>/instruction.")
    ap.add_argument("word", help="the behaviour to perform, e.g. go, pick or lift")
    ap.add_argument("--ns", default=NODE_NS["student"],
                    help="the student's namespace (default %(default)s; a classroom's: /s2)")
    ap.add_argument("--timeout", type=float, default=5.0,
                    help="seconds to wait for a listening student (default 5)")
    ap.add_argument("--topic", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--action", action="store_true",
                    help="send a Perform goal; print feedback and the result")
    ap.add_argument("--step-cap", type=int, default=0,
                    help="with --action: most steps (0 = the behaviour's cap)")
    ap.add_argument("--network-only", action="store_true",
                    help="with --action: perform without the controller memories")
    ap.add_argument("--quiet", action="store_true", help="with --action: no feedback lines")
    return ap


def _perform(node, args):
    """Send the goal, print feedback and the result; the exit status."""
    import rclpy
    from rclpy.action import ActionClient

    from mirrorbot_interfaces.action import Perform

    client = ActionClient(node, Perform, "perform")
    if not client.wait_for_server(timeout_sec=args.timeout):
        print(f"mirrorbot say: no student serves {node.resolve_topic_name('perform')} (waited "
              f"{args.timeout:g} s)", file=sys.stderr)
        return 1

    def on_feedback(msg):
        fb = msg.feedback
        if not args.quiet:
            print(f"step {fb.step}: x={fb.pose.position.x:+.2f} y={fb.pose.position.y:+.2f} "
                  f"action {fb.action}", flush=True)

    goal = Perform.Goal(word=args.word, step_cap=args.step_cap, network_only=args.network_only)
    sent = client.send_goal_async(goal, feedback_callback=on_feedback)
    rclpy.spin_until_future_complete(node, sent, timeout_sec=args.timeout)
    handle = sent.result()
    if handle is None or not handle.accepted:
        print(f"mirrorbot say: the student refused the goal {args.word!r}", file=sys.stderr)
        return 1
    done = handle.get_result_async()
    try:
        while not done.done():
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        rclpy.spin_until_future_complete(node, handle.cancel_goal_async(), timeout_sec=2.0)
        return 130
    r = done.result().result
    print(f"{args.word}: success={r.success} steps={r.steps} collisions={r.collisions} "
          f"end_reason={r.end_reason!r} network_only={r.network_only}")
    return 0 if r.success else 1


def main(argv=None):
    """Entry point; ``argv`` without the program name. ROS arguments after ``--ros-args``."""
    import rclpy
    from mirrorbot_ros.rosutil import user_args

    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        rest = user_args(["say"] + argv)[1:]
    except ValueError as exc:
        print(f"mirrorbot say: {exc}", file=sys.stderr)
        return 2
    args = build_parser().parse_args(rest)
    if not args.word.strip():
        print("mirrorbot say: the word is empty", file=sys.stderr)
        return 2
    if not args.timeout > 0:
        print(f"mirrorbot say: --timeout must be > 0, got {args.timeout}", file=sys.stderr)
        return 2
    if args.network_only and not args.action:
        print("mirrorbot say: --network-only needs --action (a word on the topic is performed as "
              "the student's network_only parameter says)", file=sys.stderr)
        return 2

    from rclpy.duration import Duration
    from std_msgs.msg import String

    from mirrorbot_ros.rosutil import EVENT_QOS, robot_ns

    rclpy.init(args=["say"] + argv)
    try:
        node = rclpy.create_node("say", namespace=robot_ns(args.ns))
    except ValueError as exc:
        print(f"mirrorbot say: --ns {args.ns!r}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        if args.action:
            return _perform(node, args)
        pub = node.create_publisher(String, args.topic or "instruction", EVENT_QOS)
        args.topic = pub.topic_name
        deadline = time.monotonic() + args.timeout
        while pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                print(f"mirrorbot say: no student listens on {args.topic} (waited "
                      f"{args.timeout:g} s; is `mirrorbot student` running in this "
                      f"ROS_DOMAIN_ID?)", file=sys.stderr)
                return 1
            time.sleep(0.02)
        # Discovery is two-sided: give the reader a moment to match us too.
        time.sleep(0.1)
        pub.publish(String(data=args.word))
        if not pub.wait_for_all_acked(Duration(seconds=args.timeout)):
            print(f"mirrorbot say: {args.word!r} published but not acknowledged within "
                  f"{args.timeout:g} s", file=sys.stderr)
            return 1
        node.get_logger().info(f"said {args.word!r} on {args.topic}")
        return 0
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
