#!/usr/bin/env bash
# Sets everything up and runs the main job: a short simulated session (balls served at the robot),
# printing a summary and writing a self-contained Meshcat recording to out/.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
exec .venv/bin/python examples/serve_balls.py --serves 6 --out out/serve_balls.html "$@"
