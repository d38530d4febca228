#!/usr/bin/env bash
# Set up (.venv with the package) and reproduce the paper's simulation study into
# results/paper (Figures 3-13, metrics.json, metrics.md). Extra arguments go to
# `pneumatic-suspension reproduce`.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e .
.venv/bin/pneumatic-suspension reproduce "$@"
