#!/usr/bin/env bash
# Sets everything up and runs the whole test suite.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash scripts/setup.sh
# Two worker processes (pytest-xdist), a test file to each at a time (--dist loadfile: a module's
# fixtures are built once); later arguments win, e.g. `bash scripts/test.sh -n 0` for one process.
exec .venv/bin/python -m pytest -n 2 --dist loadfile "$@"
