"""Fault injection into a running workflow, through the real ``snakemake`` (config/quick.yaml).

* Snakemake killed with SIGKILL: its running job notices within seconds and stops without
  writing (uastpr.workdir.watch_snakemake), so nothing is written after the user unlocks and
  restarts; ``--unlock`` then ``--rerun-incomplete`` finishes the run.
* A second snakemake in the same directory while the first runs: ``--rerun-incomplete`` and
  ``--unlock`` are refused at once, naming the first one's process.
* An output folder that cannot be written stops the run at its start, naming the folder.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import QUICK, REPO, snakemake

pytestmark = pytest.mark.slow

TARGET = "results/quick/blom2021/indicators.json"
#: Ten crash runs per second of flight: each Blom chunk job of the quick config runs for seconds, not one.
SLOW = "model:\n  runs_per_second: 10\n"


def _overlay(wd: Path) -> str:
    path = wd.parent / "slow.yaml"
    path.write_text(SLOW)
    return str(path)


def _start(wd: Path, *extra: str) -> subprocess.Popen:
    exe = Path(sys.executable).with_name("snakemake")
    cmd = [str(exe), "-s", str(REPO / "Snakefile"), "--cores", "1", "--configfile", str(QUICK), _overlay(wd), "-d", str(wd),
           *extra, TARGET]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONWARNINGS": "ignore"})


def _jobs(wd: Path) -> list[int]:
    """Process ids of the job scripts running in ``wd`` (their script lies in wd/.snakemake/scripts)."""
    out = []
    for p in Path("/proc").iterdir():
        if not p.name.isdigit():
            continue
        try:
            cmd = (p / "cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        if f"{wd}/.snakemake/scripts/" in cmd:
            out.append(int(p.name))
    return out


def _wait_for_job(wd: Path, proc: subprocess.Popen, name: str = "simulate_blom_chunk", timeout: float = 600) -> None:
    """Wait until a job of rule ``name`` has run for two seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.stdout.read()
        logs = list((wd / "logs" / name).glob("*.log")) if (wd / "logs" / name).is_dir() else []
        if _jobs(wd) and logs:
            time.sleep(2.0)
            return
        time.sleep(0.2)
    raise AssertionError(f"no {name} job started within {timeout} s")


def test_a_sigkilled_snakemake_leaves_no_job_running_and_the_rerun_finishes(tmp_path):
    wd = tmp_path / "wd"
    proc = _start(wd)
    _wait_for_job(wd, proc)
    running = _jobs(wd)
    assert running
    proc.kill()  # SIGKILL: snakemake cannot pass it on to its jobs
    proc.wait()
    proc.stdout.close()
    # the job's watcher interrupts it within a second, and ends it after a 30 s grace when a Numba
    # call does not return to Python (workdir.watch_snakemake): up to ~31 s, more on a loaded machine
    # (a CI run once missed a 15 s deadline here)
    deadline = time.monotonic() + 90
    while _jobs(wd) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _jobs(wd) == [], "a job of the killed snakemake is still running"
    stores = sorted(p.name for p in (wd / "results/quick/blom2021/sim").glob("chunk_*.zarr"))
    logs = "".join(p.read_text() for p in (wd / "logs/simulate_blom_chunk").glob("*.log"))
    assert "is gone: this job stops, so that it writes nothing after it" in logs, logs[-2000:]
    time.sleep(3)  # nothing appears after the job stopped
    assert sorted(p.name for p in (wd / "results/quick/blom2021/sim").glob("chunk_*.zarr")) == stores
    snakemake("--unlock", "--configfile", str(QUICK), _overlay(wd), "-d", str(wd))
    snakemake("--cores", "2", "--configfile", str(QUICK), _overlay(wd), "-d", str(wd), "--rerun-incomplete", TARGET)
    assert (wd / TARGET).is_file()


def test_a_second_snakemake_in_the_same_directory_is_refused_naming_the_first(tmp_path):
    wd = tmp_path / "wd"
    first = _start(wd)
    try:
        _wait_for_job(wd, first)
        for extra in (("--cores", "1", "--rerun-incomplete", TARGET), ("--unlock",)):
            t0 = time.monotonic()
            proc = snakemake(*extra, "--configfile", str(QUICK), _overlay(wd), "-d", str(wd), check=False, timeout=120)
            out = proc.stdout + proc.stderr
            assert proc.returncode != 0, out
            assert time.monotonic() - t0 < 60
            assert "Traceback" not in out, out
            if extra[0] == "--unlock":
                assert f"another snakemake (process {first.pid}) is running in {wd.resolve()}" in out, out
            else:  # Snakemake's own lock, or uastpr's when Snakemake's was removed
                assert "Directory cannot be locked" in out or f"process {first.pid}" in out, out
        assert first.poll() is None  # the first run goes on
    finally:
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=120)


def test_a_results_folder_that_cannot_be_written_stops_the_run_at_its_start(tmp_path):
    wd = tmp_path / "wd"
    wd.mkdir()
    (wd / "results").write_text("a file where the results folder should be")
    proc = snakemake("--cores", "1", "--configfile", str(QUICK), "-d", str(wd), "results/quick/inputs/wind_120m.parquet",
                     check=False, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert f"{wd}/results is not a folder: the run writes its outputs there" in out, out
    assert "Traceback" not in out and not (wd / "logs" / "ingest_wind").exists()
