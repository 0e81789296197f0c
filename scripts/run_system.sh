#!/usr/bin/env bash
# Start the whole MirrorBot system: sim, teacher, language and student, each node its own
# process, in a ROS domain of its own (ROS_DOMAIN_ID, loopback-only discovery); Ctrl-C stops
# them all together.  Node logs go to $LOGDIR (default runs/system-<time>/).
#
#   scripts/run_system.sh [--lockstep] [--max-real-time-factor F]
#                         [--mode train|recognise|perform|auto] [--weights FILE]
#                         [--out FILE] [--model single|hierarchical] [--config paper|best]
#                         [--total-steps N] [--seed N] [--student-start "[x, y, phi]"]
#                         [--no-teacher] [--no-student] [--student-arg NAME:=VALUE ...]
#                         [--recovery P] [--recovery-run R] [--respawn]
# --recovery P: the teacher's recovery demonstrations (its 'recovery' parameter: injected random
# actions per step, in runs of mean --recovery-run R); default none, the plain loop.
# --total-steps 0 (the default): the config's training length (500000; single best 1000000).
# --respawn restarts a node that died (as launch's respawn=True does) instead of stopping
# everything; the student restarts from its last save (--out) when there is one.
# --max-real-time-factor F (lock-step): at most F sim seconds per wall second; 0 = no cap.
set -euo pipefail
source "$(dirname "$0")/_env.sh"
cd "$ROOT"
LOCKSTEP=false RTF=0.0 MODE=recognise WEIGHTS="" OUT="" MODEL=single CONFIG=paper TOTAL=0 SEED=0
START="" TEACHER=1 STUDENT=1 EXTRA=() RESPAWN=0 REC=0.0 RUN=1.0
while [ $# -gt 0 ]; do
    case "$1" in
        --lockstep) LOCKSTEP=true; shift ;;
        --max-real-time-factor) RTF="$2"; shift 2 ;;
        --mode) MODE="$2"; shift 2 ;;
        --weights) WEIGHTS="$2"; shift 2 ;;
        --out) OUT="$2"; shift 2 ;;
        --model) MODEL="$2"; shift 2 ;;
        --config) CONFIG="$2"; shift 2 ;;
        --total-steps) TOTAL="$2"; shift 2 ;;
        --seed) SEED="$2"; shift 2 ;;
        --student-start) START="$2"; shift 2 ;;
        --no-teacher) TEACHER=0; shift ;;
        --no-student) STUDENT=0; shift ;;
        --student-arg) EXTRA+=(-p "$2"); shift 2 ;;
        --recovery) REC="$2"; shift 2 ;;
        --recovery-run) RUN="$2"; shift 2 ;;
        --respawn) RESPAWN=1; shift ;;
        -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
        *) echo "run_system.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
done
LOGDIR="${LOGDIR:-runs/system-$(date +%Y%m%d-%H%M%S)}"
case "$LOGDIR" in /*) ;; *) LOGDIR="$ROOT/$LOGDIR" ;; esac   # relative: to the clone
mkdir -p "$LOGDIR"
export ROS_LOG_DIR="$LOGDIR/ros_log" PYTHONUNBUFFERED=1
source "$ROOT/scripts/_nodes.sh"
echo "== MirrorBot nodes in ROS_DOMAIN_ID=$ROS_DOMAIN_ID (loopback only); Ctrl-C stops them all" >&2
start_student() {  # after a crash (restart), from its last save
    local sargs=(-p mode:="$MODE" -p model:="$MODEL" -p config:="$CONFIG" -p total_steps:="$TOTAL"
                 -p seed:="$SEED")
    if [ -n "$OUT" ] && [ -f "$OUT" ] && [ "${1:-}" = restart ]; then
        sargs+=(-p weights:="$OUT")
    elif [ -n "$WEIGHTS" ]; then
        sargs+=(-p weights:="$WEIGHTS")
    fi
    [ -n "$OUT" ] && sargs+=(-p out:="$OUT")
    start student student --ros-args "${sargs[@]}" ${EXTRA[@]+"${EXTRA[@]}"}
}
start_sim() {
    local sim=(-p lockstep:="$LOCKSTEP" -p max_real_time_factor:="$(as_float "$RTF")"
               -p seed:="$SEED")
    [ -n "$START" ] && sim+=(-p "student_start:=$START")
    start sim sim --ros-args "${sim[@]}"
}
start_teacher() {
    start teacher teacher --ros-args -p recovery:="$(as_float "$REC")" \
        -p recovery_run:="$(as_float "$RUN")" -p seed:="$SEED"
}
start_language() { start language language --ros-args -p seed:="$SEED"; }
if [ "$STUDENT" = 1 ]; then
    start_student
    # let the student load its model (and kernels) before the loop starts
    for _ in $(seq 600); do grep -q "student ready" "$LOGDIR/student.log" 2>/dev/null && break; sleep 0.2; done
fi
start_sim
if [ "$TEACHER" = 1 ]; then
    start_teacher
    start_language
fi
while true; do
    set +e
    wait -n -p DEAD "${PIDS[@]}"
    code=$?
    set -e
    [ "$STOPPING" = 1 ] && break
    name="${NAME_OF[$DEAD]:-?}"
    if grep -q "exiting (exit_when_trained)" "$LOGDIR/student.log" 2>/dev/null; then
        echo "== training complete; stopping the other nodes" >&2
        break
    fi
    if [ "$RESPAWN" != 1 ]; then
        echo "== $name exited ($code); stopping the others" >&2
        break
    fi
    forget "$DEAD"
    echo "== $name exited ($code); respawning it (--respawn)" >&2
    sleep 1
    "start_$name" restart
done
