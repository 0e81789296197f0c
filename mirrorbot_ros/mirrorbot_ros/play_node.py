# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot play``: publish a recorded MCAP rosbag2 directory (our ``ros2 bag play``).

Messages go out raw (the recorded CDR bytes) on their topics, at their recorded log times
scaled by ``--rate``, with the QoS the recording's publishers offered (reliability and
durability as recorded; transient-local topics stay latched for late subscribers; a depth the
graph did not report is taken from the topic contract). ``--clock`` publishes ``/clock``
carrying the bag's time (and then the recorded ``/clock`` is not replayed). ``--remap
FROM:=TO`` publishes a recorded topic under another name (``ros2 bag play --remap``), with
the recorded topic's QoS. ``--qos-profile-overrides-path`` sets chosen policies of chosen
topics instead (:mod:`mirrorbot_ros.qos_overrides`; keyed by the recorded name).
``--topics / --regex / --exclude-topics / --exclude-regex`` choose the topics played, as
``ros2 bag play`` does.
"""
from __future__ import annotations

import argparse
import re
import sys
import time
from collections import Counter

from mirrorbot_ros import bagio


def playback_qos(topic, offers):
    """rclpy QoS for replaying ``topic`` from its recorded offers (rosbags ``Qos`` list).

    Like rosbag2's adapt_offer_to_recorded_offers: the recorded reliability/durability when
    all offers agree, else the topic contract's (or rclpy's default); keep-last with the
    recorded depth (the contract depth, or 10, when the recording did not know it).
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from mirrorbot_ros.rosutil import TOPIC_QOS

    base = TOPIC_QOS.get(topic, QoSProfile(depth=10))
    rel = {o.reliability.name for o in offers}
    dur = {o.durability.name for o in offers}
    depths = [o.depth for o in offers if o.depth > 0]
    reliability = (ReliabilityPolicy[rel.pop()] if len(rel) == 1 and
                   next(iter(rel)) in ("RELIABLE", "BEST_EFFORT") else base.reliability)
    durability = (DurabilityPolicy[dur.pop()] if len(dur) == 1 and
                  next(iter(dur)) in ("VOLATILE", "TRANSIENT_LOCAL") else base.durability)
    return QoSProfile(reliability=reliability, durability=durability,
                      history=HistoryPolicy.KEEP_LAST,
                      depth=max(depths) if depths else max(int(base.depth), 1))


def _publisher_qos(node, topic, offers, overrides):
    """:func:`playback_qos`, with the topic's QoS override set on it (logged) if it has one."""
    from mirrorbot_ros import qos_overrides

    qos = playback_qos(topic, offers)
    override = overrides.get(topic)
    if not override:
        return qos
    node.get_logger().info(f"{topic}: QoS override: {qos_overrides.describe(override)}")
    return qos_overrides.apply(qos, override)


def build_parser():
    ap = argparse.ArgumentParser(prog="mirrorbot play", description=__doc__.split("\n\n")[0])
    ap.add_argument("bag", help="rosbag2 directory (metadata.yaml + .mcap)")
    ap.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    ap.add_argument("--loop", action="store_true", help="play again from the start when done")
    ap.add_argument("--topics", nargs="+", default=None, help="play only these topics")
    ap.add_argument("--regex", "-e", metavar="REGEX",
                    help="play the topics whose whole name matches REGEX (with --topics: "
                         "those too)")
    ap.add_argument("--exclude-topics", nargs="+", default=None, metavar="T",
                    help="leave out these topics")
    ap.add_argument("--exclude-regex", "-x", metavar="REGEX",
                    help="leave out the topics whose whole name matches REGEX")
    ap.add_argument("--remap", "-m", nargs="+", default=None, metavar="FROM:=TO",
                    help="publish the recorded topic FROM on TO, e.g. /student/pose:=/s2/pose "
                         "(as ros2 bag play --remap; both absolute)")
    ap.add_argument("--qos-profile-overrides-path", metavar="FILE", default=None,
                    help="YAML of QoS policies per recorded topic for its publisher "
                         "(rosbag2's format, e.g. '/teacher/pose: {durability: "
                         "transient_local}')")
    ap.add_argument("--start-offset", type=float, default=0.0,
                    help="start this many seconds into the bag (default 0)")
    ap.add_argument("--duration", type=float, default=None,
                    help="play only this many seconds of bag time from the start offset")
    ap.add_argument("--clock", nargs="?", type=float, const=40.0, default=None, metavar="HZ",
                    help="publish /clock with the bag's time at HZ (default 40 when given)")
    ap.add_argument("--delay", type=float, default=1.0,
                    help="seconds to wait after creating the publishers, for subscribers to "
                         "discover them (default 1)")
    ap.add_argument("--wait-subscribers", type=float, default=None, metavar="S",
                    help="before playing, wait up to S seconds until every played topic has "
                         "a subscriber (then --delay more for the rest of discovery)")
    ap.add_argument("--ack-timeout", type=float, default=5.0,
                    help="at the end, wait up to this long for reliable messages to be "
                         "acknowledged (default 5 s)")
    return ap


def _check(args):
    """The QoS overrides of ``args`` once every option is checked; ValueError if one is bad."""
    from mirrorbot_ros import qos_overrides

    if not args.rate > 0:
        raise ValueError(f"--rate must be > 0, got {args.rate}")
    if args.start_offset < 0:
        raise ValueError(f"--start-offset must be >= 0 s, got {args.start_offset}")
    if args.clock is not None and not args.clock > 0:
        raise ValueError(f"--clock HZ must be > 0, got {args.clock}")
    if args.duration is not None and not args.duration > 0:
        raise ValueError(f"--duration must be > 0 s, got {args.duration}")
    if args.delay < 0:
        raise ValueError(f"--delay must be >= 0 s, got {args.delay}")
    for rule in args.remap or ():
        _remap_rule(rule)
    for flag, expr in (("--regex", args.regex), ("--exclude-regex", args.exclude_regex)):
        try:
            re.compile(expr or "")
        except re.error as exc:
            raise ValueError(f"{flag} {expr!r} is not a regular expression: {exc}") from None
    return qos_overrides.load(args.qos_profile_overrides_path)


def _remap_rule(rule):
    """``FROM:=TO`` as (FROM, TO), both valid absolute topic names; ValueError otherwise."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    old, sep, new = rule.partition(":=")
    if not sep:
        raise ValueError(f"--remap {rule!r}: expected FROM:=TO, e.g. /student/pose:=/s2/pose")
    for name in (old, new):
        try:
            validate_full_topic_name(name)
        except InvalidTopicNameException as exc:
            raise ValueError(f"--remap {rule!r}: {name!r} is not an absolute topic name "
                             f"({str(exc).splitlines()[0].rstrip(':')})") from None
    return old, new


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        overrides = _check(args)
        info = bagio.bag_info(args.bag)
    except (ValueError, bagio.BagError) as exc:
        print(f"mirrorbot play: {exc}", file=sys.stderr)
        return 2 if not isinstance(exc, bagio.BagError) else 1
    try:
        topics = _played_topics(args, info)
        names = _published_names(args, topics)
    except LookupError as exc:
        print(f"mirrorbot play: {exc.args[0]}", file=sys.stderr)
        return 1

    import rclpy

    from mirrorbot_ros.rosutil import init_with_stop_flag

    from mirrorbot_ros.record_node import message_class

    stop = init_with_stop_flag()
    node = rclpy.create_node("mirrorbot_player")
    count = 0
    try:
        # keyed by the recorded name; the QoS is the recorded topic's
        pubs = {name: node.create_publisher(message_class(t.type), names[name],
                                            _publisher_qos(node, name, t.qos, overrides))
                for name, t in topics.items()}
        clock = None if args.clock is None else _BagClock(node, args.clock, args.rate)
        _wait_before_playing(node, pubs, args, stop)
        start_ns = info.start_ns + int(round(args.start_offset * 1e9))
        stop_ns = (None if args.duration is None
                   else start_ns + int(round(args.duration * 1e9)))
        while not stop["flag"]:
            count += _play_once(info.path, pubs, (start_ns, stop_ns), clock, args.rate, stop)
            if not args.loop:
                break
        _wait_acked(pubs, args.ack_timeout, stop)
    except bagio.BagError as exc:
        print(f"mirrorbot play: {exc}", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(f"mirrorbot play: published {count} messages from {info.path}", flush=True)
    return 0


def _played_topics(args, info):
    """The recorded topics to play, ``{name: topic info}``; LookupError names a missing one.

    As ``ros2 bag play`` filters: with ``--topics`` or ``--regex``, the topics listed or
    matching; then less ``--exclude-topics`` and those ``--exclude-regex`` matches (each
    expression must match the whole name, as rosbag2's ``regex_match``).
    """
    topics = {t.name: t for t in info.topics}
    listed = [*(args.topics or ()), *(args.exclude_topics or ())]
    missing = [t for t in listed if t not in topics]
    if missing:
        raise LookupError(f"{info.path} has no topic(s) {missing}; it has {sorted(topics)}")
    wanted = args.topics or []
    played = bagio.topic_chooser(not (wanted or args.regex), wanted, args.regex,
                                 exclude_topics=args.exclude_topics,
                                 exclude_regex=args.exclude_regex)
    order = [*wanted, *(n for n in topics if n not in wanted)]     # --topics' order first
    topics = {n: topics[n] for n in order if played(n, topics[n].type)}
    if not topics:
        raise LookupError(f"no topic of {info.path} is left to play; it has "
                          f"{sorted(t.name for t in info.topics)}")
    if args.clock is not None:
        topics.pop("/clock", None)  # the generated clock replaces the recorded one
    return topics


def _published_names(args, topics):
    """``{recorded name: published name}`` after ``--remap``; LookupError names a bad rule."""
    names = {t: t for t in topics}
    for rule in args.remap or ():
        old, new = _remap_rule(rule)
        if old not in topics:
            raise LookupError(f"--remap {rule!r}: {old} is not a played topic; played: "
                              f"{sorted(topics)}")
        names[old] = new
    doubled = sorted(n for n, k in Counter(names.values()).items() if k > 1)
    if doubled:
        raise LookupError(f"--remap: two played topics would go out on {doubled}")
    return names


def _wait_before_playing(node, pubs, args, stop):
    """``--wait-subscribers`` (until every topic has one), then ``--delay`` for discovery."""
    import rclpy

    if args.wait_subscribers is not None:
        t_wait = time.monotonic() + args.wait_subscribers
        while (not stop["flag"] and time.monotonic() < t_wait
               and any(p.get_subscription_count() == 0 for p in pubs.values())):
            rclpy.spin_once(node, timeout_sec=0.05)
        lonely = sorted(p.topic_name for p in pubs.values() if p.get_subscription_count() == 0)
        if lonely:
            node.get_logger().warning(f"no subscriber after {args.wait_subscribers} s on "
                                      f"{lonely}; playing anyway")
    t_wait = time.monotonic() + args.delay
    while time.monotonic() < t_wait and not stop["flag"]:
        rclpy.spin_once(node, timeout_sec=0.05)


def _play_once(path, pubs, window, clock, rate, stop):
    """One pass over the bag's ``window`` (start, stop ns) at ``rate``; the count published."""
    count, wall0, bag0 = 0, time.monotonic(), None
    for topic, _, t_ns, raw in bagio.iter_raw(path, set(pubs), start_ns=window[0],
                                              stop_ns=window[1]):
        if bag0 is None:
            bag0 = t_ns
            if clock is not None:
                clock.start(wall0, bag0)
        _sleep_until(wall0 + (t_ns - bag0) / 1e9 / rate, clock, stop)
        if stop["flag"]:
            break
        if clock is not None:
            clock.at_message(t_ns)
        pubs[topic].publish(raw)
        count += 1
    return count


def _sleep_until(due, clock, stop):
    """Sleep until the wall time ``due``, ticking ``clock`` on the way; a stop ends it."""
    while not stop["flag"]:
        now = time.monotonic()
        if now >= due:
            return
        wake = due if clock is None else min(due, clock.tick(now))
        time.sleep(max(0.0, min(wake - now, 0.05)))


def _wait_acked(pubs, timeout, stop):
    """Reliable samples still in flight would die with the node: wait for the acks."""
    import rclpy

    deadline = time.monotonic() + timeout
    for pub in pubs.values():
        left = deadline - time.monotonic()
        if left <= 0 or stop["flag"]:
            break
        pub.wait_for_all_acked(rclpy.duration.Duration(nanoseconds=int(left * 1e9)))


class _BagClock:
    """``--clock HZ``: ``/clock`` carrying the bag's time, every ``1 / HZ`` s of wall time."""

    def __init__(self, node, hz, rate):
        from rosgraph_msgs.msg import Clock

        from mirrorbot_ros.rosutil import CLOCK_QOS

        self.pub = node.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.period, self.rate = 1.0 / hz, rate
        self.wall0 = self.bag0 = self.next = None

    def start(self, wall0, bag0):
        """A pass begins: wall time ``wall0`` plays the bag's ``bag0`` (ns)."""
        self.wall0, self.bag0, self.next = wall0, bag0, wall0

    def tick(self, now):
        """Publish the bag time of wall time ``now`` if a tick is due; the next tick's time."""
        if now >= self.next:
            _publish_clock(self.pub, self.bag0 + int((now - self.wall0) * self.rate * 1e9))
            self.next += self.period
        return self.next

    def at_message(self, t_ns):
        """A message of bag time ``t_ns`` goes out: a due tick carries exactly that time."""
        if time.monotonic() >= self.next:
            _publish_clock(self.pub, t_ns)
            self.next += self.period


def _publish_clock(pub, t_ns):
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    msg = Clock()
    msg.clock = Time(sec=int(t_ns) // 1_000_000_000, nanosec=int(t_ns) % 1_000_000_000)
    pub.publish(msg)


if __name__ == "__main__":
    sys.exit(main())
