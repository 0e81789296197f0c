#!/usr/bin/env bash
# A classroom: one sim, one teacher, one language node and N students, each student a robot in
# a namespace of its own (/s1, /s2, ...: its own model, seed and output file), all watching the
# one teacher on /teacher/...  Each node is its own process, in a ROS domain of its own
# (ROS_DOMAIN_ID, loopback-only discovery unless the caller set ROS_AUTOMATIC_DISCOVERY_RANGE);
# Ctrl-C stops them all.  Node logs go to $LOGDIR (default runs/classroom-<time>/).
#
#   scripts/run_classroom.sh [--students N] [--prefix s] [--lockstep] [--max-real-time-factor F]
#                            [--mode train|recognise|perform|auto] [--weights FILE]
#                            [--out-dir DIR] [--model single|hierarchical] [--config paper|best]
#                            [--total-steps N] [--seed N] [--exit-when-trained]
#                            [--student-arg NAME:=VALUE ...] [--no-teacher]
#                            [--recovery P] [--recovery-run R]
# Student i gets seed SEED+i and, with --out-dir, saves DIR/<prefix>i.npz.  Command one with
# `mirrorbot say pick --ns /s2` (or --action for the Perform action).  With --exit-when-trained
# (train mode) each student saves and exits once trained; the classroom stops when all have.
set -euo pipefail
source "$(dirname "$0")/_env.sh"
cd "$ROOT"
N=2 PREFIX=s LOCKSTEP=false RTF=0.0 MODE=recognise WEIGHTS="" OUTDIR="" MODEL=single CONFIG=paper
TOTAL=0 SEED=0 EXIT_TRAINED=false TEACHER=1 EXTRA=() REC=0.0 RUN=1.0
while [ $# -gt 0 ]; do
    case "$1" in
        --students) N="$2"; shift 2 ;;
        --prefix) PREFIX="$2"; shift 2 ;;
        --lockstep) LOCKSTEP=true; shift ;;
        --max-real-time-factor) RTF="$2"; shift 2 ;;
        --mode) MODE="$2"; shift 2 ;;
        --weights) WEIGHTS="$2"; shift 2 ;;
        --out-dir) OUTDIR="$2"; shift 2 ;;
        --model) MODEL="$2"; shift 2 ;;
        --config) CONFIG="$2"; shift 2 ;;
        --total-steps) TOTAL="$2"; shift 2 ;;
        --seed) SEED="$2"; shift 2 ;;
        --exit-when-trained) EXIT_TRAINED=true; shift ;;
        --student-arg) EXTRA+=(-p "$2"); shift 2 ;;
        --no-teacher) TEACHER=0; shift ;;
        --recovery) REC="$2"; shift 2 ;;           # the teacher's recovery demonstrations
        --recovery-run) RUN="$2"; shift 2 ;;
        -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
        *) echo "run_classroom.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
if ! [[ "$N" =~ ^[0-9]+$ ]] || [ "$N" -lt 1 ]; then
    echo "run_classroom.sh: --students must be a whole number >= 1, got '$N'" >&2; exit 2
fi
if ! [[ "$PREFIX" =~ ^[A-Za-z_][A-Za-z0-9_]*$ ]]; then
    echo "run_classroom.sh: --prefix must be a ROS name token (letters, digits, _), got '$PREFIX'" >&2
    exit 2
fi
LOGDIR="${LOGDIR:-runs/classroom-$(date +%Y%m%d-%H%M%S)}"
case "$LOGDIR" in /*) ;; *) LOGDIR="$ROOT/$LOGDIR" ;; esac   # relative: to the clone
mkdir -p "$LOGDIR"
[ -n "$OUTDIR" ] && mkdir -p "$OUTDIR"
export ROS_LOG_DIR="$LOGDIR/ros_log" PYTHONUNBUFFERED=1
source "$ROOT/scripts/_nodes.sh"
echo "== MirrorBot classroom ($N students) in ROS_DOMAIN_ID=$ROS_DOMAIN_ID; Ctrl-C stops it" >&2
ROBOTS="teacher"
STUDENTS=()
for i in $(seq "$N"); do
    ns="$PREFIX$i"
    ROBOTS="$ROBOTS, $ns"
    STUDENTS+=("$ns")
    sargs=(-r "__ns:=/$ns" -p mode:="$MODE" -p model:="$MODEL" -p config:="$CONFIG"
           -p total_steps:="$TOTAL" -p seed:="$((SEED + i))" -p exit_when_trained:="$EXIT_TRAINED")
    [ -n "$WEIGHTS" ] && sargs+=(-p weights:="$WEIGHTS")
    [ -n "$OUTDIR" ] && sargs+=(-p out:="$OUTDIR/$ns.npz")
    start "$ns" student --ros-args "${sargs[@]}" ${EXTRA[@]+"${EXTRA[@]}"}
done
# let every student load its model (and kernels) before the loop starts
for ns in "${STUDENTS[@]}"; do
    for _ in $(seq 600); do grep -q "student ready" "$LOGDIR/$ns.log" 2>/dev/null && break; sleep 0.2; done
done
start sim sim --ros-args -p lockstep:="$LOCKSTEP" -p max_real_time_factor:="$(as_float "$RTF")" \
    -p seed:="$SEED" -p "robots:=[$ROBOTS]"
if [ "$TEACHER" = 1 ]; then
    start teacher teacher --ros-args -p recovery:="$(as_float "$REC")" \
        -p recovery_run:="$(as_float "$RUN")" -p seed:="$SEED"
    # The teacher demonstrates once the language node tells it a word: first wait until every
    # student hears the teacher's topics (matched endpoints on /diagnostics), so none misses
    # the first demonstrations (a volatile reader matched late does).
    python - "${STUDENTS[@]}" <<'PY' || echo "== not every student matched the teacher in 60 s; going on" >&2
import sys
from mirrorbot_ros.processes import Probe
students = sys.argv[1:]
want = {f"/{s}/student": {f"publishers/teacher/{t}": 1 for t in ("pose", "cmd_vel", "behaviour")}
        for s in students}
want["sim"] = {"subscribers/teacher/pose": 1 + len(students)}
want["teacher"] = {"subscribers/teacher/cmd_vel": 1 + len(students),
                   "subscribers/teacher/behaviour": len(students)}
probe = Probe(__import__("os").environ["ROS_DOMAIN_ID"], name="classroom_wait")
try:
    probe.wait_matched(want, timeout=60.0)
except AssertionError as exc:
    sys.exit(str(exc))
finally:
    probe.close()
PY
    start language language --ros-args -p seed:="$SEED"
fi
TRAINED=0
while true; do
    set +e
    wait -n -p DEAD "${PIDS[@]}"
    code=$?
    set -e
    name="${NAME_OF[$DEAD]:-?}"
    if [ "$code" = 0 ] && grep -q "exiting (exit_when_trained)" "$LOGDIR/$name.log" 2>/dev/null; then
        TRAINED=$((TRAINED + 1))
        echo "== $name trained ($TRAINED of $N)" >&2
        [ "$TRAINED" -ge "$N" ] && { echo "== every student trained; stopping" >&2; break; }
        forget "$DEAD"
        continue
    fi
    echo "== $name exited ($code); stopping the others" >&2
    break
done
