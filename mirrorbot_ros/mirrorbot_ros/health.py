# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""What every node counts and reports: messages taken, dropped by cause, on ``/diagnostics``.

``Health(node)`` counts messages taken per topic, logs warnings through
:class:`~mirrorbot_ros.rosutil.CauseLog` (throttled per cause, each line with the running
count, so a flood writes a handful of lines, not one per message), and publishes a
``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics`` once a second on a steady (wall)
clock, so it keeps reporting when sim time stalls.  Values: ``taken/<topic path>``,
``dropped/<cause>`` (every CauseLog cause), ``subscribers/<topic>`` and ``publishers/<topic>``
(the DDS endpoints matched to each of the node's publishers and subscriptions: whether a
message published now reaches its readers, which the graph alone cannot tell), plus
whatever ``extra()`` returns.
"""
from __future__ import annotations

from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from mirrorbot_ros.rosutil import EVENT_QOS, CauseLog, steady_timer


#: Topics every node has (rclpy's own, and this report itself): not worth a value.
UNREPORTED = ("/rosout", "/parameter_events", "/diagnostics")


class Health:
    """Counters and throttled warnings of one node, reported on /diagnostics at 1 Hz."""

    def __init__(self, node, extra=None, period=1.0):
        self.node, self.extra = node, extra
        self.taken = Counter()
        self.log = CauseLog(node.get_logger())
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", EVENT_QOS)
        self.timer = steady_timer(node, period, self.publish)

    def took(self, topic):
        self.taken[topic] += 1

    def dropped(self, cause, text):
        """Count a dropped message of ``cause``; warn (throttled per cause) with the count."""
        return self.log.warn(cause, text)

    def matched(self):
        """``{"subscribers<topic>": n, "publishers<topic>": n}`` of the node's own endpoints."""
        values = {}
        for pub in self.node.publishers:
            if pub.topic_name not in UNREPORTED:
                values[f"subscribers{pub.topic_name}"] = pub.get_subscription_count()
        for sub in self.node.subscriptions:
            if sub.topic_name not in UNREPORTED:
                values[f"publishers{sub.topic_name}"] = sub.get_publisher_count()
        return values

    def status(self):
        values = {f"taken{t}": n for t, n in self.taken.items()}
        values.update(self.matched())
        values.update({f"dropped/{c}": n for c, n in self.log.counts.items()})
        if self.extra is not None:
            values.update(self.extra())
        dropped = sum(self.log.counts.values())
        level = DiagnosticStatus.WARN if dropped else DiagnosticStatus.OK
        return DiagnosticStatus(
            level=level, name=self.node.get_fully_qualified_name(),
            message=f"{dropped} messages dropped or refused" if dropped else "ok",
            hardware_id=self.node.get_fully_qualified_name(),
            values=[KeyValue(key=str(k), value=str(v)) for k, v in sorted(values.items())])

    def publish(self):
        arr = DiagnosticArray(status=[self.status()])
        arr.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(arr)
