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
import time, rclpy
from std_msgs.msg import String
from mirrorbot_student.rosutil import EVENT_QOS
rclpy.init()
node = rclpy.create_node("recognise_monitor")
told = []
node.create_subscription(String, "/teacher/behaviour_done", lambda m: told.append(m.data), EVENT_QOS)
def said(m):
    if told and m.data:
        t = told.pop(0)
        print(f"teacher did {t!r:7} student recognised {m.data!r:7} {'ok' if t == m.data else 'WRONG'}", flush=True)
node.create_subscription(String, "/student/recognised_behaviour", said, EVENT_QOS)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
PY
MON=$!
trap 'kill -TERM $MON 2>/dev/null || true' EXIT
scripts/run_system.sh --mode recognise --weights "$W"
