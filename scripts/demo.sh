#!/usr/bin/env bash
# The main demo: set-up, then `dshumanoid run grasp` headless (MP4, plots and metrics under out/grasp/).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
.venv/bin/dshumanoid run grasp --out out/grasp "$@"
