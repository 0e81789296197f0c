#!/usr/bin/env bash
# Scenario: the student learns online from the live teacher through the topics
# (lock-step sim <-> teacher <-> student).  Weights are saved every 10000 steps and at Ctrl-C
# to OUT (default runs/online/student.npz); running it again carries on from that file.
#   scripts/train_online.sh [--out FILE] [--steps N] [--model single|hierarchical] [--config paper|best]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=runs/online/student.npz STEPS=500000 MODEL=single CONFIG=paper
while [ $# -gt 0 ]; do
    case "$1" in
        --out) OUT="$2"; shift 2 ;;
        --steps) STEPS="$2"; shift 2 ;;
        --model) MODEL="$2"; shift 2 ;;
        --config) CONFIG="$2"; shift 2 ;;
        -h|--help) sed -n '2,6p' "$0"; exit 0 ;;
        *) echo "train_online.sh: unknown option $1" >&2; exit 2 ;;
    esac
done
mkdir -p "$(dirname "$OUT")"
W=()
[ -f "$OUT" ] && W=(--weights "$OUT") && echo "== carrying on from $OUT" >&2
exec scripts/run_system.sh --lockstep --mode train --out "$OUT" --model "$MODEL" --config "$CONFIG" \
    --total-steps "$STEPS" ${W[@]+"${W[@]}"} --student-arg save_every:=10000 \
    --student-arg publish_activations:=false
