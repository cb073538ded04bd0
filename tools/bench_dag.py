#!/usr/bin/env python
"""Where a finished Snakemake run spent its time: per rule, the critical path, the idle cores.

    .venv/bin/python tools/bench_dag.py [--log .snakemake/log/<run>.snakemake.log] [--cores 2] [DIR]

DIR is the run's working directory (default: the current one); the log is its newest Snakemake
log unless given. From the log it takes every job (rule, wildcards, inputs, outputs, benchmark
file) with its start and finish time (Snakemake prints them to the second); from each job's
``benchmark:`` file its wall and CPU seconds and peak resident memory; from each job's own log
the time of its first line, which is when the stage function started, after Python, its
imports and Numba's cache loads.

Printed: a table of the rules (jobs, wall and CPU seconds summed over the jobs, the largest
peak memory, the start-up seconds before the stage function ran), the totals, how busy the
cores were (summed job wall time over cores × the run's wall time), and the critical path:
from the job that finished last, back through the input it waited for longest (the dependency
that finished last), to the first job. The log's whole-second times make each start-up figure
uncertain by about a second; their sum over many jobs is a fair estimate.
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
from collections import defaultdict
from datetime import datetime
from pathlib import Path

STAMP = re.compile(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]$")
JOB = re.compile(r"^(?:local)?(?:rule|checkpoint) (\w+):$")
FINISHED = re.compile(r"^Finished jobid: (\d+)")
JOB_LOG_TIME = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}) ")


def parse_log(path: Path) -> dict[int, dict]:
    jobs: dict[int, dict] = {}
    stamp = None
    current = None
    for line in path.read_text().splitlines():
        if m := STAMP.match(line):
            stamp = datetime.strptime(m.group(1), "%a %b %d %H:%M:%S %Y")
            current = None
        elif m := JOB.match(line):
            current = {"rule": m.group(1), "start": stamp, "input": [], "output": [], "wildcards": "",
                       "benchmark": None, "log": None}
        elif current is not None and line.startswith("    ") and ": " in line:
            key, _, value = line.strip().partition(": ")
            if key in ("input", "output"):
                current[key] = [v.strip() for v in value.split(",")]
            elif key == "jobid":
                jobs[int(value)] = current
            elif key in ("benchmark", "log", "wildcards"):
                current[key] = value.strip()
        elif m := FINISHED.match(line):
            if int(m.group(1)) in jobs:
                jobs[int(m.group(1))]["finish"] = stamp
    return {k: j for k, j in jobs.items() if "finish" in j}


def read_benchmark(path: Path) -> dict:
    with open(path) as fh:
        row = next(csv.DictReader(fh, delimiter="\t"))
    num = {k: float(v) if v not in ("", "NA", "-") else 0.0 for k, v in row.items() if k != "h:m:s"}
    return {"wall_s": num["s"], "cpu_s": num.get("cpu_time", 0.0), "rss_mb": num.get("max_rss", 0.0)}


def first_log_time(path: Path) -> datetime | None:
    try:
        for line in path.read_text().splitlines():
            if m := JOB_LOG_TIME.match(line):
                return datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S,%f")
    except OSError:
        return None
    return None


def critical_path(jobs: dict[int, dict]) -> list[int]:
    producer = {}
    for k, j in jobs.items():
        for out in j["output"]:
            producer[out.rstrip("/")] = k

    def deps(k):
        found = set()
        for inp in jobs[k]["input"]:
            p = inp.rstrip("/")
            while p and p not in producer:  # a file inside an output directory (a Zarr store)
                p = p.rpartition("/")[0]
            if p and producer[p] != k:
                found.add(producer[p])
        return found

    chain = [max(jobs, key=lambda k: jobs[k]["finish"])]
    while d := deps(chain[-1]):
        chain.append(max(d, key=lambda k: jobs[k]["finish"]))
    return chain[::-1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dir", nargs="?", default=".", type=Path)
    ap.add_argument("--log", type=Path)
    ap.add_argument("--cores", type=int, default=2)
    a = ap.parse_args(argv)
    log = a.log or max((a.dir / ".snakemake" / "log").glob("*.snakemake.log"), default=None,
                       key=lambda p: p.stat().st_mtime)
    if log is None:
        print(f"no Snakemake log under {a.dir / '.snakemake' / 'log'}", file=sys.stderr)
        return 2
    jobs = parse_log(log)
    if not jobs:
        print(f"{log}: no finished job", file=sys.stderr)
        return 2
    per_rule = defaultdict(lambda: {"jobs": 0, "wall_s": 0.0, "cpu_s": 0.0, "rss_mb": 0.0, "startup_s": 0.0})
    for j in jobs.values():
        j["dur_s"] = (j["finish"] - j["start"]).total_seconds()
        b = read_benchmark(a.dir / j["benchmark"]) if j["benchmark"] and (a.dir / j["benchmark"]).is_file() else None
        r = per_rule[j["rule"]]
        r["jobs"] += 1
        r["wall_s"] += b["wall_s"] if b else j["dur_s"]
        r["cpu_s"] += b["cpu_s"] if b else 0.0
        r["rss_mb"] = max(r["rss_mb"], b["rss_mb"] if b else 0.0)
        first = first_log_time(a.dir / j["log"]) if j["log"] else None
        if first is not None:
            r["startup_s"] += max(0.0, (first - j["start"]).total_seconds())
    start = min(j["start"] for j in jobs.values())
    end = max(j["finish"] for j in jobs.values())
    run_s = (end - start).total_seconds()
    total = {k: sum(r[k] for r in per_rule.values()) for k in ("jobs", "wall_s", "cpu_s", "startup_s")}

    print(f"{log}: {total['jobs']} jobs, run wall time {run_s:.0f} s on {a.cores} cores")
    print()
    print("| rule | jobs | wall s | CPU s | largest RSS, MB | start-up s |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, r in sorted(per_rule.items(), key=lambda kv: -kv[1]["wall_s"]):
        print(f"| {name} | {r['jobs']} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['rss_mb']:.0f} | "
              f"{r['startup_s']:.0f} |")
    print(f"| **all** | {total['jobs']} | {total['wall_s']:.1f} | {total['cpu_s']:.1f} | "
          f"{max(r['rss_mb'] for r in per_rule.values()):.0f} | {total['startup_s']:.0f} |")
    print()
    busy = total["wall_s"] / (a.cores * run_s) if run_s > 0 else float("nan")
    print(f"cores busy {100 * busy:.0f} % of the run (summed job wall time / ({a.cores} × run wall time)); "
          f"start-up before the stage functions {total['startup_s']:.0f} s, "
          f"{100 * total['startup_s'] / total['wall_s']:.0f} % of the summed job time")
    chain = critical_path(jobs)
    on_path = sum(jobs[k]["dur_s"] for k in chain)
    print(f"critical path: {len(chain)} jobs, {on_path:.0f} s of job time, {run_s - on_path:.0f} s waiting for a core")
    for k in chain:
        j = jobs[k]
        print(f"  {j['start']:%H:%M:%S}–{j['finish']:%H:%M:%S} {j['dur_s']:5.0f} s  {j['rule']}"
              + (f" ({j['wildcards']})" if j["wildcards"] else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
