#!/usr/bin/env bash
# Scenario: the student (trained weights) recognises the live teacher at 10 steps/s (timer
# mode, to watch in Foxglove/RViz: /arena/markers, /student/activations/hidden); each
# behaviour the teacher finishes is printed next to the student's answer.  Ctrl-C stops.
#   scripts/recognise_live.sh [WEIGHTS]   (default bags/weights/single.npz)
set -euo pipefail
source "$(dirname "$0")/_env.sh"
cd "$ROOT"
W="${1:-bags/weights/single.npz}"
[ -f "$W" ] || { echo "recognise_live.sh: no weights at $W (train: scripts/train_online.sh or mirrorbot train)" >&2; exit 1; }
python - <<'PY' &
import rclpy
from std_msgs.msg import String
from visualization_msgs.msg import Marker
from mirrorbot_ros.conv import stamp_to_ns
from mirrorbot_ros.processes import AnswerPairing
from mirrorbot_ros.rosutil import topic_qos
rclpy.init()
node = rclpy.create_node("recognise_monitor")
# The student answers once per teacher episode, in order: AnswerPairing places each answer by
# the teacher's episode number (on its /teacher/behaviour markers), also when this monitor
# discovers the student late and misses its first answers.  Subscribed in this order so that
# a step's markers are taken before an answer that arrives with them.
pair = AnswerPairing()
def topic(msg_type, name, callback):
    node.create_subscription(msg_type, name, callback, topic_qos(name))
topic(Marker, "/teacher/behaviour",
      lambda m: pair.teacher_marker(stamp_to_ns(m.header.stamp), m.id, m.text))
topic(Marker, "/student/recognition", lambda m: pair.recognised_step(stamp_to_ns(m.header.stamp)))
def said(m):
    placed = pair.answer(m.data)
    if placed is None or placed[1] is None:
        return          # before the student's first word, or an episode this monitor missed
    t = placed[1]
    verdict = "ok" if t == m.data else "WRONG" if m.data else "(saw none of its steps)"
    print(f"teacher did {t!r:7} student recognised {m.data!r:7} {verdict}", flush=True)
topic(String, "/student/recognised_behaviour", said)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
PY
MON=$!
trap 'kill -TERM $MON 2>/dev/null || true' EXIT
scripts/run_system.sh --mode recognise --weights "$W"
