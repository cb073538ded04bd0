#!/usr/bin/env bash
# Wall time of He Experiment I (five ratio simulations, their reductions, the summary) from its
# inputs, this checkout against another commit, alternating in one call:
#     bash tools/bench_he_experiment1.sh [commit=67f6606] [rounds=3] [configfile=config/config.yaml]
# Needs this checkout's results/delft/inputs, he2022/plans and he2022/demand (for example from
# `snakemake --cores 2 results/delft/he2022/plans/paths.gpkg`); they are copied to a worktree of
# the commit, so both sides simulate the same paths.  Each round deletes every ratio's outputs and
# the summary on both sides and times `snakemake --cores 2` of the summary (the rules
# simulate_he_ratio, reduce_he_variant, summarize_he_experiment1 and what they need); the other
# commit imports its own src/ (PYTHONPATH first).  Round 1 warms the Numba caches: the medians are
# over rounds 2 on.  Prints each run's seconds, the medians and their ratio.
set -euo pipefail
ref=${1:-67f6606}; rounds=${2:-3}; configfile=${3:-config/config.yaml}
here=$PWD
scenario=$(.venv/bin/python -c "import yaml,sys; print(yaml.safe_load(open('$configfile'))['scenario']['name'])")
target="results/$scenario/he2022/experiment1/tables_2_3.csv"
for d in inputs he2022/plans he2022/demand; do
    [ -e "results/$scenario/$d" ] || { echo "results/$scenario/$d is missing: build the He plans first" >&2; exit 2; }
done
tmp=$(mktemp -d); wt="$tmp/ref"
cleanup() { git worktree remove --force "$wt" >/dev/null 2>&1 || true; rm -rf "$tmp"; }
trap cleanup EXIT
git worktree add --detach -q "$wt" "$ref"
for d in inputs he2022/plans he2022/demand; do
    mkdir -p "$wt/results/$scenario/$(dirname "$d")"
    cp -a "results/$scenario/$d" "$wt/results/$scenario/$d"
done
run_side() {  # $1: directory, $2: PYTHONPATH ("" for this checkout); prints the seconds
    local dir=$1 pp=$2 t0 t1
    (cd "$dir" && rm -rf "results/$scenario"/he2022/risk_ratio~* "results/$scenario/he2022/experiment1" \
        && PYTHONPATH="$pp" "$here/.venv/bin/snakemake" \
            "results/$scenario/he2022/plans/paths.gpkg" "results/$scenario/he2022/demand/od_destinations.parquet" \
            "results/$scenario/inputs/population.tif" --cores 2 --configfile "$configfile" --touch --quiet all \
            --rerun-triggers mtime >/dev/null 2>&1)
    t0=$(date +%s.%N)
    (cd "$dir" && PYTHONPATH="$pp" "$here/.venv/bin/snakemake" "$target" --cores 2 \
        --configfile "$configfile" --quiet all --rerun-triggers mtime > "$tmp/last.log" 2>&1) || { tail -30 "$tmp/last.log" >&2; exit 1; }
    t1=$(date +%s.%N)
    echo "$t1 - $t0" | bc
}
before=(); after=()
for r in $(seq "$rounds"); do
    b=$(run_side "$wt" "$wt/src"); echo "round $r before ($ref): $b s"
    a=$(run_side "$here" ""); echo "round $r after (working tree): $a s"
    if [ "$r" -gt 1 ] || [ "$rounds" -eq 1 ]; then before+=("$b"); after+=("$a"); fi
done
.venv/bin/python - "${before[*]}" "${after[*]}" <<'EOF'
import statistics, sys
b, a = ([float(x) for x in s.split()] for s in sys.argv[1:3])
mb, ma = statistics.median(b), statistics.median(a)
print(f"median before {mb:.1f} s ({len(b)} runs), after {ma:.1f} s ({len(a)} runs), after/before {ma / mb:.3f}")
EOF
