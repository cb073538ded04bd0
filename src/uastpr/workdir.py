"""The working directory of a run: writable before any job starts, used by one Snakemake at a
time, and no job outliving the Snakemake that started it.

* :func:`check_output_folders` writes and removes a probe file in ``results/``, ``logs/`` and
  ``benchmarks/`` (creating them), so that a folder that cannot be written stops the run at
  its start, naming the folder, not after the first jobs with a traceback.
* :func:`hold_run_lock` takes an exclusive ``flock`` on ``.snakemake/uastpr-run.lock`` for the
  life of the Snakemake process that runs the jobs.  A second Snakemake in the same directory
  (with ``--rerun-incomplete`` or ``--unlock``, which would otherwise clear the first one's
  locks or crash on them) is refused at once, naming the first one's process id.  The kernel
  drops the lock when its process dies, however it dies (SIGKILL included), so it never
  needs unlocking.
* :func:`watch_snakemake` (called by :func:`uastpr.stages.run` in every job) stops the job
  when the Snakemake process that started it is gone (killed with SIGKILL, which it cannot
  pass on to its jobs): the job raises ``KeyboardInterrupt`` in its main thread, so its
  atomic writes leave nothing behind, and it cannot write after the user has unlocked and
  restarted.  Linux only (``/proc``); elsewhere, and for jobs on a cluster node (no Snakemake
  among their ancestors), it does nothing.
"""

from __future__ import annotations

import _thread
import errno
import logging
import os
import threading
import time
from pathlib import Path

log = logging.getLogger(__name__)

OUTPUT_FOLDERS = ("results", "logs", "benchmarks")
LOCK_FILE = Path(".snakemake") / "uastpr-run.lock"
_held: list = []  # the open lock file of this process (kept open: closing it drops the lock)


class WorkdirError(RuntimeError):
    """A working directory a run cannot use (the message names the folder or the other run)."""


def check_output_folders(workdir, folders=OUTPUT_FOLDERS, *, write: bool = True) -> None:
    """Create each of ``folders`` under ``workdir`` and write a probe file in it; raise
    :class:`WorkdirError` naming the first that cannot be written.  ``write=False`` (when the
    Snakefile is read, also for a dry run): only refuse one that exists and is not a folder."""
    for name in folders:
        folder = Path(workdir) / name
        if not write:
            if os.path.lexists(folder) and not folder.is_dir():
                raise WorkdirError(f"{folder} is not a folder: the run writes its outputs there; move it away, or "
                                   "run in another directory (snakemake -d <folder>)")
            continue
        probe = folder / f".uastpr-write-probe-{os.getpid()}"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            what = "is not a folder" if folder.exists() and not folder.is_dir() else f"cannot be written ({exc})"
            raise WorkdirError(f"{folder} {what}: the run writes its outputs there; make it a writable folder, or run "
                               "in another directory (snakemake -d <folder>)") from None


def hold_run_lock(workdir) -> None:
    """Hold an exclusive lock on the run lock of ``workdir`` until this process exits; raise
    :class:`WorkdirError` when another process holds it."""
    import fcntl

    path = Path(workdir) / LOCK_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    fh = open(path, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        if exc.errno not in (errno.EAGAIN, errno.EACCES):
            raise
        fh.seek(0)
        other = fh.read().strip() or "unknown"
        fh.close()
        raise WorkdirError(f"another snakemake (process {other}) is running in {Path(workdir).resolve()}: wait for it "
                           "to finish or stop it, then run again (its incomplete outputs: add --rerun-incomplete; "
                           "never --unlock while it runs)") from None
    fh.seek(0)
    fh.truncate()
    fh.write(f"{os.getpid()}\n")
    fh.flush()
    _held.append(fh)


def refuse_unlock_while_running(workdir) -> None:
    """Raise :class:`WorkdirError` when a snakemake holds the run lock of ``workdir`` (the
    ``--unlock`` it was asked for would remove a running workflow's locks)."""
    import fcntl

    path = Path(workdir) / LOCK_FILE
    if not path.is_file():
        return
    with open(path) as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            other = fh.read().strip() or "unknown"
            raise WorkdirError(f"snakemake --unlock refused: another snakemake (process {other}) is running in "
                               f"{Path(workdir).resolve()}; unlock only after it has stopped (a killed snakemake "
                               "holds no lock of uastpr's)") from None
        fcntl.flock(fh, fcntl.LOCK_UN)


def _proc_stat(pid: int) -> tuple[int, str] | None:
    """(parent pid, start time) of process ``pid`` from /proc, or None."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    return int(fields[1]), fields[19]


def _is_snakemake(pid: int) -> bool:
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return False
    return any(Path(a.decode(errors="replace")).name.startswith("snakemake") for a in argv[:3])


def _snakemake_ancestor() -> tuple[int, str] | None:
    """(pid, start time) of the nearest ancestor process running snakemake, or None."""
    pid = os.getppid()
    for _ in range(64):
        stat = _proc_stat(pid)
        if stat is None:
            return None
        if _is_snakemake(pid):
            return pid, stat[1]
        if pid <= 1:
            return None
        pid = stat[0]
    return None


def watch_snakemake(interval_s: float = 1.0, grace_s: float = 30.0) -> threading.Thread | None:
    """Stop this job when the Snakemake process that started it is gone (see the module
    docstring); returns the watching thread, or None where there is nothing to watch."""
    found = _snakemake_ancestor()
    if found is None:
        if os.getppid() == 1 and Path("/proc/1/stat").exists() and Path(".snakemake").is_dir():
            # started by a snakemake that was killed before this job got here: an orphan
            raise WorkdirError("this job's snakemake is gone (it was killed): the job stops before it writes "
                               "anything; run snakemake again (with --rerun-incomplete)")
        return None
    pid, start = found

    def watch():
        while True:
            time.sleep(interval_s)
            stat = _proc_stat(pid)
            if stat is None or stat[1] != start:
                break
        log.error("snakemake (process %d) is gone: this job stops, so that it writes nothing after it", pid)
        _thread.interrupt_main()
        time.sleep(grace_s)
        os._exit(1)  # the main thread is inside code that does not return to Python

    t = threading.Thread(target=watch, name="uastpr-watch-snakemake", daemon=True)
    t.start()
    return t
