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
from mirrorbot_ros.rosutil import topic_qos
rclpy.init()
node = rclpy.create_node("recognise_monitor")
# The student answers once per teacher episode, in order ('' if it saw none of its steps):
# its n-th answer is for episode n, the number the teacher stamps on its /teacher/behaviour
# markers.  Pairing by that number (not by the order of /teacher/behaviour_done, which races
# with the answer and may be missed) cannot be thrown out of step.
truth, answers = {}, []
node.create_subscription(Marker, "/teacher/behaviour", lambda m: truth.setdefault(m.id, m.text),
                         topic_qos("/teacher/behaviour"))
def said(m):
    answers.append(m.data)
    t = truth.get(len(answers))
    if t is None:
        return          # an episode before this monitor saw the teacher
    verdict = "ok" if t == m.data else "WRONG" if m.data else "(saw none of its steps)"
    print(f"teacher did {t!r:7} student recognised {m.data!r:7} {verdict}", flush=True)
node.create_subscription(String, "/student/recognised_behaviour", said,
                         topic_qos("/student/recognised_behaviour"))
try:
    rclpy.spin(node)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
PY
MON=$!
trap 'kill -TERM $MON 2>/dev/null || true' EXIT
scripts/run_system.sh --mode recognise --weights "$W"
