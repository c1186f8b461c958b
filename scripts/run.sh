#!/usr/bin/env bash
# Sets everything up and runs the main job: the adaptive player returns 20 seeded serves (2 worker
# processes); prints its figures beside the thesis's and writes the rows, summary.json, the plots and
# a self-contained Meshcat recording of the first serves into out/evaluate/.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
exec .venv/bin/tabletennis evaluate --player adaptive --balls 20 --workers 2 --seed 0 \
    --out out/evaluate --record out/evaluate/replay.html "$@"
