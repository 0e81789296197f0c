"""What every node counts and reports: messages taken, dropped by cause, on ``/diagnostics``.

``Health(node)`` keeps the counters, logs a warning per cause at most once per
``throttle`` seconds (with the running count, so a flood writes a handful of lines,
not one per message), and publishes a ``diagnostic_msgs/DiagnosticArray`` on
``/diagnostics`` once a second on a steady (wall) clock, so it keeps reporting when
sim time stalls.  Counters: ``taken/<topic path>``, ``dropped/<cause>``, plus whatever
``extra()`` returns (steps, mode, ...).
"""
from __future__ import annotations

import time
from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType

from mirrorbot_ros.rosutil import EVENT_QOS

#: Warnings of one cause at most this often (seconds).
THROTTLE = 2.0


class Health:
    """Counters and throttled warnings of one node, reported on /diagnostics at 1 Hz."""

    def __init__(self, node, extra=None, period=1.0, throttle=THROTTLE):
        self.node, self.extra, self.throttle = node, extra, float(throttle)
        self.counts = Counter()
        self._warned = {}
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", EVENT_QOS)
        self.timer = node.create_timer(period, self.publish,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def took(self, topic):
        self.counts[f"taken{topic}"] += 1

    def dropped(self, cause, text):
        """Count a dropped message of ``cause``; warn (throttled per cause) with the count."""
        key = f"dropped/{cause}"
        self.counts[key] += 1
        now = time.monotonic()
        if now - self._warned.get(cause, -1e9) >= self.throttle:
            self._warned[cause] = now
            self.node.get_logger().warn(f"{text} ({self.counts[key]} dropped for this cause "
                                        "so far)")

    def status(self):
        dropped = sum(v for k, v in self.counts.items() if k.startswith("dropped/"))
        values = dict(self.counts)
        if self.extra is not None:
            values.update(self.extra())
        level = DiagnosticStatus.WARN if dropped else DiagnosticStatus.OK
        msg = f"{dropped} messages dropped" if dropped else "ok"
        return DiagnosticStatus(
            level=level, name=f"mirrorbot/{self.node.get_name()}", message=msg,
            hardware_id=self.node.get_fully_qualified_name(),
            values=[KeyValue(key=str(k), value=str(v)) for k, v in sorted(values.items())])

    def publish(self):
        arr = DiagnosticArray(status=[self.status()])
        arr.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(arr)
