"""A flood of bad input: warnings stay throttled per cause, counters tell the truth, memory
stays bounded, the node answers normally right after (real processes over DDS, loopback).

The 60 s variant of the issue is `MIRRORBOT_FLOOD_SECONDS=60 pytest tests/test_flood.py`.
"""
import math
import os
import time

import pytest


pytestmark = pytest.mark.ros
SECONDS = float(os.environ.get("MIRRORBOT_FLOOD_SECONDS", "5"))


def _rss_mb(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def test_flood_of_bad_messages_is_throttled_counted_and_bounded(system, probe, weights):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String

    from mirrorbot_interfaces.srv import Recognise
    from mirrorbot_ros import conv

    diags = probe.listen(DiagnosticArray, "/diagnostics")
    system.start("student", mode="recognise", weights=str(weights), publish_activations=False)
    system.wait_log("student", "student ready", 120)
    instr = probe.publisher(String, "/student/instruction")
    pose = probe.publisher(PoseStamped, "/teacher/pose")
    assert probe.spin_until(
        lambda: instr.get_subscription_count() and pose.get_subscription_count(), 30)
    probe.spin_for(1.0)
    pid = system.procs["student"].pid
    rss0 = _rss_mb(pid)
    bad = conv.pose_to_msg((0.0, 0.0, 0.0), 0)
    bad.pose.position.x = math.nan
    sent, end = 0, time.monotonic() + SECONDS
    while time.monotonic() < end:
        for _ in range(50):
            instr.publish(String(data="go"))            # not in perform mode: refused
            pose.publish(bad)                           # NaN pose: dropped
            sent += 1
        probe.spin_for(0.001)
    t_stop = time.monotonic()
    # the node answers normally within 2 s after the flood
    r = probe.call(Recognise, "/student/recognise", Recognise.Request(last_n=0), timeout=10)
    assert not r.success and "no teacher step" in r.message
    assert time.monotonic() - t_stop < 2.0 + 1.0          # (the call itself included)
    rss1 = _rss_mb(pid)
    probe.spin_for(2.5)                                  # two more diagnostics
    assert system.alive("student")
    warns = [x for x in system.log("student").splitlines() if "[WARN]" in x]
    # at most one line per cause per second (rosutil.CauseLog), with the running count; never
    # one per message (two causes here)
    assert len(warns) <= 2 * (SECONDS + 2), len(warns)
    assert any("so far]" in w for w in warns)                 # the running count
    values = {kv.key: kv.value for kv in diags[-1].status[0].values}
    # Queues are bounded (keep-last): what a flood brings in faster than the node takes it is
    # lost in DDS, not queued without end; what the node took is counted to the message.
    taken = int(values["taken/teacher/pose"])
    assert 0 < taken <= sent
    assert int(values["dropped/bad teacher pose"]) == taken
    assert int(values["dropped/instruction not performed"]) == int(
        values["taken/student/instruction"]) > 0
    assert values["mode"] == "recognise"
    # the matched endpoints: the probe's two writers, and the probe hears the reports
    assert int(values["publishers/teacher/pose"]) == 1
    assert int(values["publishers/student/instruction"]) == 1
    assert int(values["publishers/teacher/cmd_vel"]) == 0         # nobody publishes it here
    assert "subscribers/diagnostics" not in values and "subscribers/rosout" not in values
    assert rss1 - rss0 < 50, (rss0, rss1)
    print(f"flood {SECONDS:g} s: {sent} x 2 messages sent, {taken} poses taken, {len(warns)} "
          f"warning lines, RSS {rss0:.0f} -> {rss1:.0f} MB")
