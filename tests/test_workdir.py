"""The run's working directory (uastpr.workdir): writable output folders, one run at a time."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from uastpr import workdir
from uastpr.workdir import WorkdirError, check_output_folders, hold_run_lock, refuse_unlock_while_running


def test_output_folders_are_created_and_probed(tmp_path):
    check_output_folders(tmp_path)
    assert all((tmp_path / f).is_dir() for f in workdir.OUTPUT_FOLDERS)
    assert [p for f in workdir.OUTPUT_FOLDERS for p in (tmp_path / f).iterdir()] == []  # no probe left


def test_a_folder_that_cannot_be_written_is_named(tmp_path, monkeypatch):
    def refuse(self, data):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "write_bytes", refuse)
    with pytest.raises(WorkdirError, match=rf"{tmp_path}/results cannot be written \(\[Errno 13\] Permission denied"):
        check_output_folders(tmp_path)


def test_a_file_where_a_folder_should_be_is_named_even_without_writing(tmp_path):
    (tmp_path / "logs").write_text("x")
    with pytest.raises(WorkdirError, match=rf"{tmp_path}/logs is not a folder"):
        check_output_folders(tmp_path, write=False)


_HOLD = """
import sys, time
from uastpr.workdir import hold_run_lock
hold_run_lock(sys.argv[1]); print("held", flush=True); time.sleep(60)
"""


def test_the_run_lock_refuses_a_second_process_and_unlock_while_it_is_held(tmp_path):
    other = subprocess.Popen([sys.executable, "-c", _HOLD, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == "held"
        with pytest.raises(WorkdirError, match=rf"another snakemake \(process {other.pid}\) is running in {tmp_path}"):
            hold_run_lock(tmp_path)
        with pytest.raises(WorkdirError, match=rf"--unlock refused: another snakemake \(process {other.pid}\)"):
            refuse_unlock_while_running(tmp_path)
    finally:
        other.kill()
        other.wait()
        other.stdout.close()
    # the kernel dropped the killed process's lock: no unlocking needed
    refuse_unlock_while_running(tmp_path)
    hold_run_lock(tmp_path)
    assert (tmp_path / workdir.LOCK_FILE).read_text().strip().isdigit()
    workdir._held.pop().close()


def test_a_job_whose_snakemake_is_gone_stops_before_it_starts(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / ".snakemake").mkdir()
    monkeypatch.setattr(workdir, "_snakemake_ancestor", lambda: None)
    monkeypatch.setattr(workdir.os, "getppid", lambda: 1)
    with pytest.raises(WorkdirError, match="this job's snakemake is gone"):
        workdir.watch_snakemake()


def test_a_job_writes_nothing_outside_its_output_folders(tmp_path):
    """In a job (uastpr.stages.run sets the roots), every write through io.atomic_path outside
    results/, logs/ and benchmarks/ is refused, a '..' escape included; a results/ that is a link
    to another disk is inside."""
    from uastpr.io import reset_write_roots, set_write_roots, write_json
    from uastpr.names import UnsafePathError

    wd, disk = tmp_path / "wd", tmp_path / "disk"
    disk.mkdir()
    wd.mkdir()
    (wd / "results").symlink_to(disk)
    token = set_write_roots([wd / "results", wd / "logs"])
    try:
        write_json({"a": 1}, wd / "results" / "quick" / "ok.json")
        assert (disk / "quick" / "ok.json").is_file()
        for bad in (wd / "ESCAPED.json", wd / "results" / ".." / ".." / "ESCAPED.json", tmp_path / "x.json"):
            with pytest.raises(UnsafePathError, match="a job writes only under"):
                write_json({"a": 1}, bad)
            assert not bad.exists()
    finally:
        reset_write_roots(token)
    write_json({"a": 1}, tmp_path / "x.json")  # outside a job: anywhere


_LEAVE = """
import atexit, logging, sys
from types import SimpleNamespace
from uastpr import stages
logging.basicConfig(filename=sys.argv[1], level=logging.INFO)
atexit.register(lambda: print("teardown", flush=True))
if sys.argv[2] == "profiled":
    sys.setprofile(lambda *a: None)
assert not stages._is_job(SimpleNamespace(input={}, output={}, params={}))  # a test's stand-in
logging.getLogger("uastpr.x").info("the job's last line")
print("written", end="")
stages.leave()
print(" and after")
"""


@pytest.mark.parametrize("mode", ["plain", "profiled"])
def test_a_job_leaves_without_the_teardown_its_log_and_output_flushed(tmp_path, mode):
    """uastpr.stages.leave, the end of every job: the log's last line and the buffered output are
    written, the status is 0 and nothing runs after it (no atexit teardown); under a profiler
    (or a coverage tool) it returns, so that the tool can write its data at exit."""
    log = tmp_path / "job.log"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # the output buffered, as in a job
    proc = subprocess.run([sys.executable, "-c", _LEAVE, str(log), mode], capture_output=True, text=True, timeout=120,
                          env=env)
    assert proc.returncode == 0, proc.stderr
    assert "the job's last line" in log.read_text()
    if mode == "plain":
        assert proc.stdout == "written"
    else:
        assert proc.stdout == "written and after\nteardown\n"
