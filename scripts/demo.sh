#!/usr/bin/env bash
# The project's main job, from a fresh clone: set up .venv if missing, then
#  1. the teacher performs go -> pick -> lift (and its success figures),
#  2. the ROS 2 system: sim, teacher, language and student nodes as processes over DDS; the
#     student (shipped weights, or --online: learning from the live teacher through the topics)
#     recognises the teacher and performs each word on command; a table of what it got right,
#  3. the paper's figures regenerated from this run, written to a folder it names.
# Options: --online (train through the topics instead of loading bags/weights), --out DIR.
set -euo pipefail
source "$(dirname "$0")/_env.sh"
cd "$ROOT"
OUT="runs/demo-$(date +%Y%m%d-%H%M%S)"
ARGS=()
while [ $# -gt 0 ]; do
    case "$1" in
        --out) OUT="$2"; shift 2 ;;
        *) ARGS+=("$1"); shift ;;
    esac
done
mkdir -p "$OUT"
echo "== 1/3 the teacher's loop: go -> pick -> lift"
mirrorbot teacher-eval --episodes 100 --seed 1 | tee "$OUT/teacher_eval.txt"
if [ -f scripts/demo_system.py ]; then
    echo "== 2/3 the ROS 2 system (domain $ROS_DOMAIN_ID, loopback only)"
    python scripts/demo_system.py --out "$OUT" ${ARGS[@]+"${ARGS[@]}"}
fi
if python -c 'import mirrorbot_student.figures' 2>/dev/null && [ -f bags/weights/single.npz ]; then
    echo "== 3/3 figures"
    w=(--weights bags/weights/single.npz)
    [ -f bags/weights/hierarchical.npz ] && w+=(--weights bags/weights/hierarchical.npz)
    mirrorbot figures "${w[@]}" --out "$OUT/figures"
    echo "figures written to $OUT/figures (open $OUT/figures/index.html)"
fi
echo "== demo done; everything is in $OUT"
