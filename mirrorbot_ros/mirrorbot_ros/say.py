"""``mirrorbot say WORD``: tell the student what to perform.

Publishes one ``std_msgs/String`` on ``/student/instruction``, what
``ros2 topic pub --once /student/instruction std_msgs/msg/String "data: pick"``
would do, but first waits (at most ``--timeout`` s) until a subscriber has
matched, so the message is not lost to discovery, and then until it has been
acknowledged (reliable QoS).  Exit status 0 when delivered; 1 with a clear
message when no student listens.
"""
from __future__ import annotations

import argparse
import sys
import time


def build_parser():
    ap = argparse.ArgumentParser(
        prog="mirrorbot say",
        description="Publish an instruction word to the student on /student/instruction.")
    ap.add_argument("word", help="the behaviour to perform, e.g. go, pick or lift")
    ap.add_argument("--timeout", type=float, default=5.0,
                    help="seconds to wait for a listening student (default 5)")
    ap.add_argument("--topic", default="/student/instruction", help=argparse.SUPPRESS)
    return ap


def main(argv=None):
    """Entry point; ``argv`` without the program name. ROS arguments after ``--ros-args``."""
    import rclpy
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(remove_ros_args(["say"] + argv)[1:])
    if not args.word.strip():
        print("mirrorbot say: the word is empty", file=sys.stderr)
        return 2
    if not args.timeout > 0:
        print(f"mirrorbot say: --timeout must be > 0, got {args.timeout}", file=sys.stderr)
        return 2

    from rclpy.duration import Duration
    from std_msgs.msg import String

    from mirrorbot_ros.rosutil import EVENT_QOS

    rclpy.init(args=["say"] + argv)
    node = rclpy.create_node("say")
    try:
        pub = node.create_publisher(String, args.topic, EVENT_QOS)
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
