#!/usr/bin/env bash
# Scenario: the student learns online from the live teacher through the topics
# (lock-step sim <-> teacher <-> student).  Weights are saved every 10000 steps and at Ctrl-C
# to OUT (default runs/online/student.npz); running it again carries on from that file.
# When every step is learned the student saves and the whole system stops (exit status 0);
# with --keep-serving the student says so and keeps serving (recognise / perform on request).
# --steps 0 (the default): the config's training length (500000; single best 1000000).
# The teacher demonstrates recoveries as the config's offline trainer does (its recovery and
# recovery_run: best 0.1 single, 0.2 hierarchical, in runs of 3; paper none); --recovery P
# [--recovery-run R] sets them instead (0: the plain loop).
#   scripts/train_online.sh [--out FILE] [--steps N] [--som-steps N] [--model single|hierarchical]
#                           [--config paper|best] [--seed N] [--recovery P] [--recovery-run R]
#                           [--keep-serving]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=runs/online/student.npz STEPS=0 SOM=0 MODEL=single CONFIG=paper SEED=0 EXIT=true
REC="" RUN=""
while [ $# -gt 0 ]; do
    case "$1" in
        --out) OUT="$2"; shift 2 ;;
        --steps) STEPS="$2"; shift 2 ;;
        --som-steps) SOM="$2"; shift 2 ;;
        --model) MODEL="$2"; shift 2 ;;
        --config) CONFIG="$2"; shift 2 ;;
        --seed) SEED="$2"; shift 2 ;;
        --recovery) REC="$2"; shift 2 ;;
        --recovery-run) RUN="$2"; shift 2 ;;
        --keep-serving) EXIT=false; shift ;;
        -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
        *) echo "train_online.sh: unknown option $1" >&2; exit 2 ;;
    esac
done
mkdir -p "$(dirname "$OUT")"
if [ -z "$REC" ] || [ -z "$RUN" ]; then      # the config's own (models.py is the one source)
    read -r CREC CRUN < <(source scripts/_env.sh >/dev/null && python -c "
from mirrorbot_student.models import make_model
p = make_model('$MODEL', config='$CONFIG').params
print(p.get('recovery', 0.0), p.get('recovery_run', 1.0))")
    REC="${REC:-$CREC}" RUN="${RUN:-$CRUN}"
fi
echo "== the teacher demonstrates recoveries: recovery $REC, runs of $RUN" >&2
W=()
[ -f "$OUT" ] && W=(--weights "$OUT") && echo "== carrying on from $OUT" >&2
[ "$EXIT" = true ] && echo "== the system stops when all steps are learned (--keep-serving: it goes on)" >&2
scripts/run_system.sh --lockstep --mode train --out "$OUT" --model "$MODEL" --config "$CONFIG" \
    --total-steps "$STEPS" --seed "$SEED" ${W[@]+"${W[@]}"} --student-arg save_every:=10000 \
    --student-arg som_steps:="$SOM" --student-arg exit_when_trained:="$EXIT" \
    --student-arg publish_activations:=false \
    --recovery "$REC" --recovery-run "$RUN"
