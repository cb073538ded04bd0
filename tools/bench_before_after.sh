#!/usr/bin/env bash
# Kernel benchmark of this checkout against another commit, in one call, alternating:
#     bash tools/bench_before_after.sh [commit=main] [n_flights=20000] [repeats=3] [rounds=2]
# The other commit's src/ (and workflow/, config/ for the schema) is exported to a temporary
# directory and imported first on PYTHONPATH; both use this checkout's tools/bench_simulate.py.
set -euo pipefail
ref=${1:-main}; n=${2:-20000}; reps=${3:-3}; rounds=${4:-2}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
git archive "$ref" src workflow config | tar -x -C "$tmp"
ln -s "$PWD/resources" "$tmp/resources"
for r in $(seq "$rounds"); do
    echo "== before ($ref)"; PYTHONPATH="$tmp/src" .venv/bin/python tools/bench_simulate.py "$n" "$reps"
    echo "== after (working tree)"; .venv/bin/python tools/bench_simulate.py "$n" "$reps"
done
