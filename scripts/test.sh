#!/usr/bin/env bash
# The whole test suite: set-up, then the C++ tests (ctest) and the Python tests (pytest).
# Exits non-zero when any test fails.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh || exit 1
status=0
echo "[test] ctest"
.venv/bin/ctest --test-dir build/py --output-on-failure -j2 || status=1
echo "[test] pytest"
.venv/bin/python -m pytest "$@" || status=1
exit $status
