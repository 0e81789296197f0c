#!/usr/bin/env bash
# Set up .venv if missing, then the style check (flake8) and the whole test suite (extra args go
# to pytest).
set -euo pipefail
source "$(dirname "$0")/_env.sh"
cd "$ROOT"
# The style check first (flake8 at 99 columns, the rules in .flake8): a style error fails the run.
echo "== flake8 (style check, .flake8)" >&2
python -m flake8 || { echo "== flake8 found style errors (above; rules in .flake8)" >&2; exit 1; }
exec python -m pytest -ra "$@"
