# Node processes of one run, for scripts that start several (run_system.sh, run_classroom.sh).
# Source after _env.sh with LOGDIR set: `start NAME ARGS...` runs `mirrorbot ARGS...` in the
# background, its output to $LOGDIR/NAME.log and the terminal; `forget PID` drops a process
# that ended; Ctrl-C, SIGTERM or the script's exit stops them all (TERM, then KILL after 10 s).
PIDS=()
declare -A NAME_OF=()
STOPPING=0
stop_all() {
    trap - INT TERM EXIT
    STOPPING=1
    for pid in "${PIDS[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
    for pid in "${PIDS[@]}"; do
        for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        kill -KILL "$pid" 2>/dev/null || true
    done
    echo "== all nodes stopped; logs in $LOGDIR" >&2
}
trap stop_all INT TERM EXIT
start() {
    local name="$1"; shift
    mirrorbot "$@" > >(tee -a "$LOGDIR/$name.log") 2>&1 &
    PIDS+=($!)
    NAME_OF[$!]="$name"
}
forget() {
    local alive=() pid
    for pid in "${PIDS[@]}"; do [ "$pid" != "$1" ] && alive+=("$pid"); done
    PIDS=("${alive[@]}")
}

# ROS parameters are typed: a double parameter (the teacher's recovery, recovery_run) is
# refused an integer, so 2 is passed as 2.0
as_float() { case "$1" in *.*|*[eE]*) echo "$1" ;; *) echo "$1.0" ;; esac; }
