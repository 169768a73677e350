#!/usr/bin/env bash
# Set everything up, then lint and run the whole test suite. Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
# --durations: the slowest tests, at the end of the log, to keep the suite within CI's time.
# --dist loadgroup: the tests marked with one xdist_group run on one worker (tests/helpers.py).
# The tests that load the machine on purpose run after the others, alone: beside them, the
# other worker's tests would crawl. Extra arguments select tests from the first run only.
MPLBACKEND=Agg .venv/bin/python -m pytest -n 2 --dist loadgroup --durations=25 -m "not load" "$@"
if [ "$#" -eq 0 ]; then
    MPLBACKEND=Agg .venv/bin/python -m pytest -m load --durations=5
fi
