#!/usr/bin/env bash
# Scenario: the student performs a commanded word.  Starts the sim and the student (perform
# mode, trained weights) without a teacher, puts the student's robot at START, says WORD with
# `mirrorbot say`, waits for the result on /student/behaviour_done, prints it and stops.
#   scripts/perform_word.sh [--network-only] WORD [WEIGHTS] [START]
#   e.g. perform_word.sh pick bags/weights/single.npz "[0.9, 0.2, 30.0]"
# --network-only: the student performs without the controller memories (network_only:=true).
set -euo pipefail
source "$(dirname "$0")/_env.sh"
cd "$ROOT"
ALONE=false
if [ "${1:-}" = "--network-only" ]; then ALONE=true; shift; fi
if [ -z "${1:-}" ]; then
    echo "perform_word.sh: expected a WORD (usage: perform_word.sh [--network-only] WORD [WEIGHTS] [START])" >&2
    exit 2
fi
WORD="$1"
W="${2:-bags/weights/single.npz}"
START="${3:-[1.0, 0.0, 0.0]}"
[ -f "$W" ] || { echo "perform_word.sh: no weights at $W" >&2; exit 1; }
LOGDIR="${LOGDIR:-runs/perform-$(date +%Y%m%d-%H%M%S)}"
export LOGDIR
scripts/run_system.sh --no-teacher --lockstep --mode perform --weights "$W" --student-start "$START" \
    --student-arg "network_only:=$ALONE" >/dev/null 2>&1 &
SYS=$!
trap 'kill -TERM $SYS 2>/dev/null || true; wait $SYS 2>/dev/null || true' EXIT
for _ in $(seq 300); do grep -q "student ready" "$LOGDIR/student.log" 2>/dev/null && break; sleep 0.2; done
python - "$WORD" <<'PY'
import json, subprocess, sys, time, rclpy
from std_msgs.msg import String
from mirrorbot_ros.rosutil import EVENT_QOS
rclpy.init()
node = rclpy.create_node("perform_monitor")
done = []
node.create_subscription(String, "/student/behaviour_done", lambda m: done.append(m.data), EVENT_QOS)
end = time.monotonic() + 3
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
res = subprocess.run(["mirrorbot", "say", sys.argv[1]])
if res.returncode:
    sys.exit(res.returncode)
import os
log = os.path.join(os.environ["LOGDIR"], "student.log")
end = time.monotonic() + 60
while not done and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
    refused = [l for l in open(log, errors="replace") if "not performed" in l]
    if refused:
        print(refused[-1].split("]: ", 1)[-1].strip())
        sys.exit(1)
if not done:
    print(f"no result for {sys.argv[1]!r} within 60 s (see {log})")
    sys.exit(1)
r = json.loads(done[0])
how = "network only" if r["network_only"] else "with the controller memories"
print(f"{r['word']!r}: {'success' if r['success'] else 'failure'} after {r['steps']} steps "
      f"({r['collisions']} collisions, ended by {r['end_reason']}; {how})")
PY
