#!/usr/bin/env bash
# Set everything up, then lint and run the whole test suite. Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
# --durations: the slowest tests, at the end of the log, to keep the suite within CI's time.
# --dist loadgroup: the tests marked with one xdist_group run on one worker (tests/helpers.py).
MPLBACKEND=Agg .venv/bin/python -m pytest -n 2 --dist loadgroup --durations=25 "$@"
