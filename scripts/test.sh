#!/usr/bin/env bash
# Set up (a virtual environment in .venv with the dev extras) and run the whole test
# suite: pytest, ruff (lint + format) and mypy. Works on a fresh machine with Python 3.11+.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e '.[dev]'
status=0
.venv/bin/python -m pytest -q "$@" || status=$?
.venv/bin/ruff check . || status=$?
.venv/bin/ruff format --check . || status=$?
.venv/bin/mypy || status=$?
exit $status
