"""Tiny rclpy nodes that tests/test_netns.py and scripts/netns_latency.py run inside lab hosts.

    python tests/netns_nodes.py talker   [--topic T] [--side S] [--pad N]
                                                                    publish "hello <n>" at 20 Hz
    python tests/netns_nodes.py listener [--topic T] [--count K] [--timeout S] [--look-for TOPIC]
    python tests/netns_nodes.py pong                                echo /mb_ping -> /mb_pong
    python tests/netns_nodes.py ping     [--n N]                    round trips over /mb_ping,
    /mb_pong

The listener prints ``GOT <data>`` per message and, once it has K, ``TOPICS <json>``: the topic
names its graph shows (after waiting up to --graph-wait s for --look-for to appear); exit 0,
or 1 on timeout. ping prints ``RTT_US <json list of microseconds>``.
"""
import argparse
import json
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import String


def talker(a):
    node = Node("mb_talker")
    pub = node.create_publisher(String, a.topic, 10)
    side = node.create_publisher(String, a.side, 10) if a.side else None
    n = [0]

    def tick():
        n[0] += 1
        pub.publish(String(data=f"hello {n[0]}".ljust(a.pad, ".")))
        if side is not None:
            side.publish(String(data=f"side {n[0]}"))

    node.create_timer(1.0 / a.rate, tick)
    print("TALKING", flush=True)
    rclpy.spin(node)


def listener(a):
    node = Node("mb_listener")
    got = []

    def heard(msg):
        got.append(msg.data)
        print("GOT", msg.data, flush=True)

    node.create_subscription(String, a.topic, heard, 10)
    deadline = time.monotonic() + a.timeout
    while len(got) < a.count and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    if len(got) < a.count:
        print(f"TIMEOUT after {a.timeout}s with {len(got)} messages", flush=True)
        return 1
    topics = set()
    until = time.monotonic() + (a.graph_wait if a.look_for else 0)
    while True:
        topics = {name for name, _ in node.get_topic_names_and_types()}
        if not a.look_for or a.look_for in topics or time.monotonic() >= until:
            break
        rclpy.spin_once(node, timeout_sec=0.1)
    print("TOPICS", json.dumps(sorted(topics)), flush=True)
    return 0


def pong(a):
    node = Node("mb_pong")
    pub = node.create_publisher(String, "/mb_pong", 10)
    node.create_subscription(String, "/mb_ping", lambda m: pub.publish(m), 10)
    print("PONGING", flush=True)
    rclpy.spin(node)


def ping(a):
    node = Node("mb_ping")
    pub = node.create_publisher(String, "/mb_ping", 10)
    back = {}
    node.create_subscription(
        String, "/mb_pong", lambda m: back.setdefault(m.data, time.perf_counter()), 10
    )
    # Wait until the echo is matched both ways: a first message comes back.
    deadline = time.monotonic() + a.timeout
    while "warm" not in back and time.monotonic() < deadline:
        pub.publish(String(data="warm"))
        rclpy.spin_once(node, timeout_sec=0.2)
    if "warm" not in back:
        print("TIMEOUT no echo", flush=True)
        return 1
    rtts = []
    for i in range(a.n):
        key = f"p{i}"
        t0 = time.perf_counter()
        pub.publish(String(data=key))
        end = time.monotonic() + 2.0
        while key not in back and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        if key in back:
            rtts.append(round((back[key] - t0) * 1e6, 1))
    print("RTT_US", json.dumps(rtts), flush=True)
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("role", choices=["talker", "listener", "pong", "ping"])
    ap.add_argument("--topic", default="/mb_chatter")
    ap.add_argument("--side", default="", help="talker: also publish on this topic")
    ap.add_argument("--rate", type=float, default=20.0)
    ap.add_argument("--count", type=int, default=5)
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--look-for", default="")
    ap.add_argument("--pad", type=int, default=0, help="talker: pad each message to N bytes")
    ap.add_argument("--graph-wait", type=float, default=3.0)
    ap.add_argument("--n", type=int, default=200)
    a = ap.parse_args(argv)
    rclpy.init()
    try:
        return {"talker": talker, "listener": listener, "pong": pong, "ping": ping}[a.role](a) or 0
    except (KeyboardInterrupt, ExternalShutdownException):   # Ctrl-C / SIGTERM
        return 0
    finally:
        if rclpy.ok():
            rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
