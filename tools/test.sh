#!/usr/bin/env bash
# Set up .venv/ (first time) and run the test suite; extra arguments go to pytest.
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$repo"
exec python -m pytest "$@"
