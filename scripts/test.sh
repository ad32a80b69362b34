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
# both cores (pytest-xdist); a module's tests stay on one worker, so its module fixtures are built once;
# DSH_TEST_WORKERS=0 runs them in this process
.venv/bin/python -m pytest -n "${DSH_TEST_WORKERS:-2}" --dist loadscope "$@" || status=1
exit $status
