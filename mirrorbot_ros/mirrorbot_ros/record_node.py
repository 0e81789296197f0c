# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot record``: record topics into an MCAP rosbag2 directory (our ``ros2 bag record``).

Subscribes raw (the CDR bytes as they arrive, nothing re-serialised) to the chosen topics
(default: everything the teacher side publishes, ``bagio.TEACHER_TOPICS``; ``--all`` or
``--regex``: the graph's topics as they appear, less the hidden and ``--exclude``d ones, as
``ros2 bag record -a / -e / -x``), takes each
topic's type from the ROS graph (waiting up to ``--wait`` s for a publisher, else from the
topic contract), and records the QoS profiles its publishers offer, like rosbag2: the
subscription asks for reliable / transient-local only when every publisher offers it.
``--qos-profile-overrides-path`` sets chosen policies of chosen topics' subscriptions
instead (:mod:`mirrorbot_ros.qos_overrides`); the bag still lists the offers.

Log times are receive times on the wall clock, or with ``--use-sim-time`` on the sim's
``/clock`` (as ``ros2 bag record --use-sim-time``).

The bag is written into ``OUT.partial/`` and renamed to ``OUT`` when closed (SIGINT,
SIGTERM, ``--duration`` over): an existing OUT is never touched half-way (``--force`` replaces
it at the end). Chunks go to disk at least every ``--chunk-seconds``, so after a SIGKILL
``mirrorbot bag-repair OUT.partial`` recovers all but the last second.
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys
import time

from mirrorbot_ros import bagio


def message_class(msgtype):
    """'pkg/msg/Type' -> the rclpy message class."""
    try:
        pkg, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f"message type {msgtype!r} is not importable here "
                         "(expected 'package/msg/Type' of an installed package)") from None


def _duration_pair(d):
    ns = int(d.nanoseconds)
    if ns <= 0 or ns >= 9223372036854775807:
        return bagio.INFINITE
    return ns // 1_000_000_000, ns % 1_000_000_000


def qos_from_rclpy(profile):
    """rclpy ``QoSProfile`` (as the graph reports an offer) -> rosbags ``Qos``."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    def enum(cls, value):
        try:
            return cls(int(value))
        except ValueError:
            return cls.UNKNOWN

    return Qos(
        enum(QosHistory, profile.history), int(profile.depth),
        enum(QosReliability, profile.reliability), enum(QosDurability, profile.durability),
        QosTime(*_duration_pair(profile.deadline)), QosTime(*_duration_pair(profile.lifespan)),
        enum(QosLiveliness, profile.liveliness),
        QosTime(*_duration_pair(profile.liveliness_lease_duration)),
        bool(profile.avoid_ros_namespace_conventions)
    )


#: Queue depth of every recording subscription.
RECORD_DEPTH = 1000


def request_for_offers(offers, fallback):
    """Subscription QoS that connects to every offer (rosbag2's adapt_request_to_offers)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if not offers:
        return fallback
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    depth = max(int(o.depth) for o in offers)
    # The graph often reports depth 0 (DDS does not share it); a recorder must not drop what
    # a reliable publisher delivers while Python is busy, so its queue is deep.
    return QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST, depth=max(depth, RECORD_DEPTH))


def graph_filter(all_topics=False, regex=None, exclude=None):
    """Which topics found in the graph to record, as ``ros2 bag record -a / -e / -x`` chooses.

    Returns None when neither ``all_topics`` nor ``regex`` asks for the graph's topics (then
    only the listed topics are recorded), else ``wanted(name) -> bool``: not hidden, not
    matching ``exclude``, and matching ``regex`` unless ``all_topics`` (both ``re.fullmatch``,
    as rosbag2's ``std::regex_match``). ``re.error`` for a bad expression. Hidden is rclpy's
    test, which rosbag2 follows: a name segment that starts with ``_``.
    """
    if not all_topics and not regex:
        return None
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

    chosen = bagio.topic_chooser(all_topics, regex=regex, exclude_regex=exclude)

    def wanted(name):
        return not topic_or_service_is_hidden(name) and chosen(name, None)
    return wanted


class Recorder:
    """The recording node: raw subscriptions feeding a :class:`bagio.BagWriter`.

    ``wanted``: :func:`graph_filter`'s predicate; the graph's topics it accepts are recorded
    too, as they appear, for as long as the recording runs.  ``overrides``:
    :func:`mirrorbot_ros.qos_overrides.load`'s, set on the subscription of each topic named.
    """

    def __init__(self, node, writer, topics, wait_s, wanted=None, overrides=None):
        self.node = node
        self.overrides = overrides or {}
        # the log time of a message: the node's clock (sim time under use_sim_time, 0 until
        # the first /clock: such messages are not written, as rosbag2 does) or the wall clock
        self.sim_time = node.get_parameter("use_sim_time").value
        self.before_clock = 0
        self.writer = writer
        self.pending = list(topics)
        self.wanted = wanted
        self.skipped = set()        # graph topics of a type not importable here (warned once)
        self.subs = {}
        self.deadline = time.monotonic() + wait_s
        # on the steady clock: under use_sim_time a timer on the node's clock waits for /clock
        from mirrorbot_ros.rosutil import steady_timer
        self.timer = steady_timer(node, 0.2, self._discover)
        self._discover()

    def _from_graph(self):
        """Add the graph's wanted topics not yet recorded to the pending ones."""
        for name, _ in self.node.get_topic_names_and_types():
            if (name not in self.subs and name not in self.pending
                    and name not in self.skipped and self.wanted(name)):
                self.pending.append(name)

    def _offered(self, topic):
        infos = self.node.get_publishers_info_by_topic(topic)
        return [i.qos_profile for i in infos], sorted({i.topic_type for i in infos})

    def _discover(self):
        """Subscribe to topics as their publishers appear (contract topics at the deadline)."""
        from mirrorbot_ros import qos_overrides

        if self.wanted is not None:
            self._from_graph()
        late = time.monotonic() >= self.deadline
        for topic in list(self.pending):
            offers, types = self._offered(topic)
            if types:
                msgtype = types[0]
                if len(types) > 1:
                    self.node.get_logger().warning(f"{topic} has several types {types}; "
                                                   f"recording {msgtype}")
            elif late and topic in bagio.CONTRACT_TOPICS:
                msgtype = bagio.CONTRACT_TOPICS[topic]
            else:
                continue
            try:
                cls = message_class(msgtype)
            except ValueError as exc:
                if self.wanted is None:
                    raise
                self.node.get_logger().warning(f"not recording {topic}: {exc}")
                self.pending.remove(topic)
                self.skipped.add(topic)
                continue
            qos, override = self._subscription_qos(topic, offers)
            # Registered now, as rosbag2 does: a topic without messages is still listed.
            recorded = ([qos_from_rclpy(o) for o in offers] if offers
                        else bagio.contract_qos(topic) if topic in bagio.CONTRACT_TOPICS else [])
            self.writer.add_topic(topic, msgtype, recorded)
            self.subs[topic] = self.node.create_subscription(
                cls, topic, self._callback(topic, msgtype), qos, raw=True)
            self.pending.remove(topic)
            said = f"; QoS override: {qos_overrides.describe(override)}" if override else ""
            self.node.get_logger().info(f"recording {topic} [{msgtype}] "
                                        f"({len(offers)} publisher(s){said})")
        if not self.pending and self.wanted is None:
            self.timer.cancel()

    def _subscription_qos(self, topic, offers):
        """The recording subscription's QoS: adapted to the offers, then the override if any."""
        from rclpy.qos import QoSProfile

        from mirrorbot_ros import qos_overrides
        from mirrorbot_ros.rosutil import TOPIC_QOS, deeper

        fallback = deeper(TOPIC_QOS.get(topic) or QoSProfile(depth=10), RECORD_DEPTH)
        qos = request_for_offers(offers, fallback)
        override = self.overrides.get(topic)
        return qos_overrides.apply(qos, override), override     # apply: None keeps qos

    def _callback(self, topic, msgtype):
        if not self.sim_time:
            def cb(data):
                self.writer.write(topic, time.time_ns(), data)
            return cb
        clock = self.node.get_clock()

        def cb_sim(data):
            t_ns = clock.now().nanoseconds
            if t_ns == 0:
                self.before_clock += 1
            else:
                self.writer.write(topic, t_ns, data)
        return cb_sim


def build_parser():
    ap = argparse.ArgumentParser(prog="mirrorbot record", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="bag directory to create")
    ap.add_argument("--topics", nargs="+", default=None,
                    help=f"topics to record (default, without --all or --regex: the teacher "
                         f"side, {' '.join(bagio.TEACHER_TOPICS)})")
    ap.add_argument("--all", "-a", action="store_true",
                    help="record every topic of the graph, as it appears (hidden ones left out)")
    ap.add_argument("--regex", "-e", metavar="REGEX",
                    help="record the graph's topics whose whole name matches REGEX")
    ap.add_argument("--exclude", "-x", metavar="REGEX",
                    help="with --all or --regex: leave out the topics whose name matches REGEX")
    ap.add_argument("--duration", type=float, default=None,
                    help="stop after this many seconds (default: until SIGINT/SIGTERM)")
    ap.add_argument("--wait", type=float, default=2.0,
                    help="seconds to wait for a topic's publisher before taking its type and "
                         "QoS from the topic contract (default 2)")
    ap.add_argument("--max-bag-size", "-b", type=int, default=0, metavar="BYTES",
                    help="split the bag into files of about this size (a new file once one "
                         "holds this many bytes), as ros2 bag record -b; 0: one file")
    ap.add_argument("--max-bag-duration", "-d", type=float, default=0.0, metavar="S",
                    help="split the bag into files of this many seconds of log time each, as "
                         "ros2 bag record -d; 0: one file")
    ap.add_argument("--chunk-seconds", type=float, default=1.0,
                    help="flush a chunk to disk at least this often (default 1 s)")
    ap.add_argument("--use-sim-time", action="store_true",
                    help="log times from /clock (the sim's time) instead of the wall clock, "
                         "as ros2 bag record --use-sim-time; nothing is written before the "
                         "first /clock")
    ap.add_argument("--qos-profile-overrides-path", metavar="FILE", default=None,
                    help="YAML of QoS policies per topic for the recording subscriptions "
                         "(rosbag2's format, e.g. '/s2/pose: {reliability: best_effort}')")
    ap.add_argument("--force", action="store_true", help="replace an existing --out when done")
    ap.add_argument("--no-compression", action="store_true", help="no zstd chunk compression")
    return ap


def _checked(args):
    """The graph filter, listed topics and QoS overrides of ``args``; ValueError if bad."""
    from mirrorbot_ros import qos_overrides

    if args.duration is not None and args.duration <= 0:
        raise ValueError(f"--duration must be > 0, got {args.duration}")
    for flag, v in (("--max-bag-size", args.max_bag_size),
                    ("--max-bag-duration", args.max_bag_duration)):
        if not v >= 0:
            raise ValueError(f"{flag} must be >= 0 (0: no splitting), got {v}")
    try:
        wanted = graph_filter(args.all, args.regex, args.exclude)
    except re.error as exc:
        raise ValueError(f"--regex/--exclude is not a regular expression: {exc}") from None
    if args.exclude and wanted is None:
        raise ValueError("--exclude goes with --all or --regex")
    topics = args.topics or ([] if wanted else list(bagio.TEACHER_TOPICS))
    bad = [t for t in topics if not t.startswith("/")]
    if bad:
        raise ValueError(f"topic names must be absolute ('/name'), got {bad}")
    return wanted, topics, qos_overrides.load(args.qos_profile_overrides_path)


def _spin(rec, duration, stop):
    """Record until a stop or ``duration`` s are over."""
    from rclpy.executors import SingleThreadedExecutor

    # Not rclpy's experimental EventsExecutor: with raw subscriptions under it the
    # recorder stalled a lock-step system (measured); the classic executor keeps up.
    executor = SingleThreadedExecutor()
    executor.add_node(rec.node)
    t_end = None if duration is None else time.monotonic() + duration
    while not stop["flag"] and (t_end is None or time.monotonic() < t_end):
        executor.spin_once(timeout_sec=0.1)
    if rec.before_clock:
        print(f"mirrorbot record: {rec.before_clock} messages before the first /clock "
              "were not written (--use-sim-time)", flush=True)


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        wanted, topics, overrides = _checked(args)
    except ValueError as exc:
        print(f"mirrorbot record: {exc}", file=sys.stderr)
        return 2
    try:
        writer = bagio.BagWriter(args.out, force=args.force, chunk_seconds=args.chunk_seconds,
                                 compression="none" if args.no_compression else "zstd",
                                 keep_partial=True, max_bytes=args.max_bag_size,
                                 max_seconds=args.max_bag_duration).open()
    except (bagio.BagError, ValueError) as exc:
        print(f"mirrorbot record: {exc}", file=sys.stderr)
        return 1

    import rclpy

    from mirrorbot_ros.rosutil import init_with_stop_flag

    from rclpy.parameter import Parameter

    stop = init_with_stop_flag()
    node = rclpy.create_node("mirrorbot_recorder", parameter_overrides=[
        Parameter("use_sim_time", value=bool(args.use_sim_time))])
    print(f"mirrorbot record: writing {writer.partial} (becomes {args.out} when stopped)",
          flush=True)
    code = 0
    try:
        _spin(Recorder(node, writer, topics, args.wait, wanted, overrides), args.duration, stop)
    except Exception as exc:  # noqa: BLE001 - still close the bag with what it has
        print(f"mirrorbot record: {exc}", file=sys.stderr)
        code = 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        out = writer.close()
    total = sum(writer.counts.values())
    files = f" in {len(writer.files)} files" if len(writer.files) > 1 else ""
    print(f"mirrorbot record: saved {total} messages on {len(writer.counts)} topics to "
          f"{out}{files}", flush=True)
    for topic, n in writer.counts.items():
        print(f"  {topic}: {n}")
    return code


if __name__ == "__main__":
    sys.exit(main())
