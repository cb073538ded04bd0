#!/usr/bin/env bash
# Wall time of the time-varying Blom scenario against the residents-only one, alternating in one
# call (issue "risk by time of day": at most 1.5x):
#     bash tools/bench_time_of_day.sh [rounds=3] [configfile=config/config.yaml]
# Needs a finished `snakemake --cores 2 time_of_day` in this checkout.  Each round deletes and
# rebuilds, with `snakemake --cores 2`, first the residents-only scenario's chunk stores and
# reduction (rules simulate_blom_chunk, reduce_blom), then the time-of-day scenario's from its
# inputs (population_by_period, sample_time_of_day_blom_demand, simulate_time_of_day_blom_chunk,
# reduce_time_of_day_blom).  Round 1 warms the Numba caches: the medians are over rounds 2 on.
set -euo pipefail
rounds=${1:-3}; configfile=${2:-config/config.yaml}
scenario=$(.venv/bin/python -c "import yaml; print(yaml.safe_load(open('$configfile'))['scenario']['name'])")
r="results/$scenario"
[ -e "$r/time_of_day/blom2021/summary.json" ] || { echo "run snakemake --cores 2 time_of_day first" >&2; exit 2; }
side() {  # $1: residents | time_of_day; prints the seconds
    local t0 t1
    if [ "$1" = residents ]; then
        rm -rf "$r/blom2021/sim" "$r/blom2021/ir.tif" "$r/blom2021/ir.zarr" "$r/blom2021/flight_risk.parquet" \
            "$r/blom2021/indicators.json" "$r/blom2021/ir_contours.gpkg"
        target="$r/blom2021/indicators.json"
    else
        rm -rf "$r/time_of_day/population_by_period.tif" "$r/time_of_day/population_by_hour.csv" \
            "$r/time_of_day/population_summary.json" "$r/time_of_day/blom2021/demand" "$r/time_of_day/blom2021/sim" \
            "$r/time_of_day/blom2021/ir.tif" "$r/time_of_day/blom2021/ir.zarr" \
            "$r/time_of_day/blom2021/flight_risk.parquet" "$r/time_of_day/blom2021/indicators.json" \
            "$r/time_of_day/blom2021/ir_contours.gpkg"
        target="$r/time_of_day/blom2021/indicators.json"
    fi
    t0=$(date +%s.%N)
    .venv/bin/snakemake "$target" --cores 2 --configfile "$configfile" --quiet all > /tmp/bench_tod_last.log 2>&1 \
        || { tail -30 /tmp/bench_tod_last.log >&2; exit 1; }
    t1=$(date +%s.%N)
    echo "$t1 - $t0" | bc
}
res=(); tod=()
for i in $(seq 1 "$rounds"); do
    a=$(side residents); b=$(side time_of_day)
    echo "round $i: residents only ${a} s, time of day ${b} s"
    if [ "$i" -gt 1 ]; then res+=("$a"); tod+=("$b"); fi
done
median() { printf '%s\n' "$@" | sort -g | awk '{v[NR]=$1} END {print (NR % 2) ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2}'; }
m1=$(median "${res[@]}"); m2=$(median "${tod[@]}")
echo "median over rounds 2-$rounds: residents only $m1 s, time of day $m2 s, ratio $(echo "scale=3; $m2 / $m1" | bc)"
