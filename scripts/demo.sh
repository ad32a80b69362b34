#!/usr/bin/env bash
# The main demo: set-up, then `dshumanoid run model` (writes its files under out/).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
.venv/bin/dshumanoid run model --out out/model "$@"
