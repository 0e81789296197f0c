#!/usr/bin/env bash
# Set up .venv if missing, then run the whole test suite (extra args go to pytest).
set -euo pipefail
source "$(dirname "$0")/_env.sh"
cd "$ROOT"
exec python -m pytest -ra "$@"
