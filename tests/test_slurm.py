"""The workflow through a real single-node SLURM cluster, compared with a local run.

A module fixture installs Debian's SLURM and munge packages if they are missing
(`tools/slurm_cluster.sh install`), starts munged, slurmctld and slurmd under a temporary
directory (no accounting database: status by `squeue`, every job written to a job
completion log) and stops each daemon by process id at the end.  The test runs its targets
with `--executor slurm --workflow-profile workflow/profiles/slurm`, checks that the cluster
jobs went through SLURM (job ids in Snakemake's log, each COMPLETED in the job completion
log) while the light rules ran locally, and that every result is identical to the local
run's: the session's quick run (`tests/conftest.py`, `--cores 2` on the default target, which
makes every one of these files with the same rules and threads).  Raster pixels, table values
and GeoPackage attributes and geometries are compared, not file bytes (formats that embed
timestamps).

Skipped, with the reason, only where the packages cannot be installed (no root, no
network or no apt-get); any failure after that is a failure.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import REPO

pytestmark = pytest.mark.slow

HELPER = REPO / "tools" / "slurm_cluster.sh"
PROFILE = REPO / "workflow" / "profiles" / "slurm"
DAEMONS = ("slurmd", "slurmctld", "munged")
PARTITION = "debug"  # the test cluster's only partition, given as a user would

QUICK = REPO / "config" / "quick.yaml"
S = "results/quick"
# The quick config's inputs, demand, He plans and the whole Blom simulation: 4 chunk jobs and
# their reduction (the chunk job is the unit of distribution), plus the local plots.
TARGETS = [
    f"{S}/inputs/population.tif",
    f"{S}/inputs/wind_120m.parquet",
    f"{S}/figures/population_map.png",
    f"{S}/figures/wind_speed_120m.png",
    f"{S}/figures/wind_rose_120m.png",
    f"{S}/he2022/plans/paths.gpkg",
    f"{S}/blom2021/flight_risk.parquet",
    f"{S}/blom2021/ir.tif",
    f"{S}/blom2021/indicators.json",
]
CLUSTER_RULES = {
    "generate_synthetic_census",
    "generate_synthetic_wind",
    "rasterize_census",
    "ingest_wind",
    "sample_blom_demand",
    "build_he_destinations",
    "plan_he_paths",
    "simulate_blom_chunk",
    "reduce_blom",
}
LOCAL_RULES = {"plot_population_map", "plot_wind"}


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tail(path: Path, n: int = 30) -> str:
    try:
        return f"--- {path.name}\n" + "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return f"--- {path.name}: not readable"


def _have_slurm() -> bool:
    return all(shutil.which(b) for b in ("slurmctld", "slurmd", "sbatch", "munged"))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    # A zombie (an exited child not yet reaped) counts as stopped.
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


class Cluster:
    def __init__(self, root: Path):
        self.root = root
        self.conf = root / "slurm.conf"
        self.jobcomp = root / "log" / "jobcomp.log"
        self.started_s = 0.0
        self.install_s = 0.0

    def env(self) -> dict[str, str]:
        """The environment of a submitting user: this cluster's clients and .venv first on PATH."""
        env = {k: v for k, v in os.environ.items() if not k.startswith(("SLURM_", "SBATCH_", "SRUN_", "SALLOC_"))}
        venv_bin = str(Path(sys.executable).parent)
        env["PATH"] = os.pathsep.join([str(self.root / "bin"), venv_bin, env.get("PATH", "/usr/bin:/bin")])
        env["SLURM_CONF"] = str(self.conf)
        env["PYTHONWARNINGS"] = "ignore"
        return env

    def pids(self) -> dict[str, int]:
        out = {}
        for d in DAEMONS:
            f = self.root / f"{d}.pid"
            try:
                out[d] = int(f.read_text().strip())
            except (OSError, ValueError):
                pass
        return out

    def logs(self) -> str:
        return "\n".join(_tail(self.root / "log" / f) for f in ("slurmctld.log", "slurmd.log", "munged.log"))


@pytest.fixture(scope="module")
def slurm_cluster(request):
    t0 = time.monotonic()
    if not _have_slurm():
        if os.geteuid() != 0:
            pytest.skip("SLURM/munge are not installed and the tests do not run as root, so "
                        "`apt-get install slurmctld slurmd slurm-client munge` is impossible")
        proc = subprocess.run(["bash", str(HELPER), "install"], capture_output=True, text=True, timeout=600)
        if proc.returncode == 3:
            pytest.skip(f"cannot install the SLURM packages (slurmctld slurmd slurm-client munge): "
                        f"{proc.stderr.strip()[-600:]}")
        assert proc.returncode == 0, f"tools/slurm_cluster.sh install failed:\n{proc.stdout}\n{proc.stderr}"
    if os.geteuid() != 0:
        pytest.skip("the test cluster runs slurmd and slurmctld as root (SlurmUser=root); tests are not root")
    install_s = time.monotonic() - t0

    root = Path(tempfile.mkdtemp(prefix="uastpr-slurm-", dir="/tmp"))  # short: munge's socket path
    cluster = Cluster(root)
    cluster.install_s = install_s

    def stop():
        pids = cluster.pids()
        subprocess.run(["bash", str(HELPER), "stop", str(root)], capture_output=True, text=True, timeout=120)
        # The helper stops them by pid (TERM, then KILL); make sure, by the same pids.
        for pid in pids.values():
            for _ in range(50):
                if not _alive(pid):
                    break
                time.sleep(0.1)
            else:
                os.kill(pid, signal.SIGKILL)
        still = [f"{n} ({p})" for n, p in pids.items() if _alive(p)]
        shutil.rmtree(root, ignore_errors=True)
        assert not still, f"daemons still running after stop: {still}"

    request.addfinalizer(stop)  # before start: a half-started cluster is stopped too
    env = {**os.environ, "SLURM_CTLD_PORT": str(_free_port()), "SLURMD_PORT": str(_free_port())}
    t1 = time.monotonic()
    proc = subprocess.run(["bash", str(HELPER), "start", str(root)], capture_output=True, text=True,
                          timeout=180, env=env)
    assert proc.returncode == 0, \
        f"the SLURM test cluster did not start:\n{proc.stdout}\n{proc.stderr}\n{cluster.logs()}"
    assert set(cluster.pids()) == set(DAEMONS)
    cluster.started_s = time.monotonic() - t1
    return cluster


def _jobcomp(path: Path) -> dict[str, dict[str, str]]:
    """The job completion log (jobcomp/filetxt): one `Key=Value ...` line per finished job."""
    jobs = {}
    for line in path.read_text().splitlines():
        fields = dict(re.findall(r"(\w+)=(\S*)", line))
        if "JobId" in fields:
            jobs[fields["JobId"]] = fields
    return jobs


def _rules_by_jobid(log: str) -> dict[str, tuple[str, bool]]:
    """Snakemake jobid -> (rule, ran locally), from the job headers of the main log."""
    out, current = {}, None
    for line in log.splitlines():
        m = re.match(r"^(local)?(rule|checkpoint) (\w+):$", line)
        if m:
            current = (m.group(3), m.group(1) is not None)
            continue
        m = re.match(r"^\s+jobid: (\d+)$", line)
        if m and current is not None:
            out[m.group(1)] = current
            current = None
    return out


# ----------------------------------------------------------------------------- compare


def _compare_tif(a: Path, b: Path):
    import rasterio

    with rasterio.open(a) as ra, rasterio.open(b) as rb:
        assert (ra.count, ra.shape, ra.dtypes, ra.crs, ra.transform, ra.nodata) == (
            rb.count, rb.shape, rb.dtypes, rb.crs, rb.transform, rb.nodata)
        skip = {"TIFFTAG_DATETIME"}
        assert {k: v for k, v in ra.tags().items() if k not in skip} == {
            k: v for k, v in rb.tags().items() if k not in skip}
        xa, xb = ra.read(), rb.read()
        assert xa.dtype == xb.dtype and np.array_equal(xa, xb, equal_nan=xa.dtype.kind == "f")


def _compare_parquet(a: Path, b: Path):
    pd.testing.assert_frame_equal(pd.read_parquet(a), pd.read_parquet(b), check_exact=True)


def _compare_gpkg(a: Path, b: Path):
    import geopandas as gpd
    import pyogrio

    la, lb = pyogrio.list_layers(a), pyogrio.list_layers(b)
    assert la.tolist() == lb.tolist()
    for layer, _ in la:
        ga = gpd.read_file(a, layer=layer, engine="pyogrio")
        gb = gpd.read_file(b, layer=layer, engine="pyogrio")
        assert ga.crs == gb.crs
        pd.testing.assert_frame_equal(pd.DataFrame(ga.drop(columns="geometry")),
                                      pd.DataFrame(gb.drop(columns="geometry")), check_exact=True)
        assert ga.geometry.to_wkb().tolist() == gb.geometry.to_wkb().tolist()


def _compare_png(a: Path, b: Path):
    import matplotlib.image

    xa, xb = matplotlib.image.imread(a), matplotlib.image.imread(b)
    assert xa.shape == xb.shape and np.array_equal(xa, xb)


def _compare_json(a: Path, b: Path):
    assert json.loads(a.read_text()) == json.loads(b.read_text())


COMPARE = {".tif": _compare_tif, ".parquet": _compare_parquet, ".gpkg": _compare_gpkg,
           ".png": _compare_png, ".json": _compare_json}


def _compare_zarr(a: Path, b: Path):
    """Every array of two Zarr stores equal (attributes hold timings, so they are not compared)."""
    from uastpr.risk.store import open_store

    _compare_groups(open_store(a), open_store(b))


def _compare_groups(ga, gb):
    from uastpr.risk.store import member_names

    arrays_a, groups_a = member_names(ga)
    assert (arrays_a, groups_a) == member_names(gb)
    for name in arrays_a:
        assert np.array_equal(ga[name][...], gb[name][...]), f"array {name} differs"
    for name in groups_a:
        _compare_groups(ga[name], gb[name])


def _compare_trees(local: Path, cluster: Path) -> list[str]:
    """Every store and file of the cluster's results equal to the local run's (which made more)."""
    stores = sorted(p.relative_to(cluster) for p in cluster.rglob("*.zarr") if p.is_dir())
    missing = [rel for rel in stores if not (local / rel).is_dir()]
    assert not missing, f"stores of the SLURM run missing from the local run: {missing}"
    for rel in stores:
        try:
            _compare_zarr(local / rel, cluster / rel)
        except AssertionError as exc:
            raise AssertionError(f"{rel}: the SLURM run differs from the local run: {exc}") from None

    def files(root):
        return sorted(p.relative_to(root) for p in root.rglob("*")
                      if p.is_file() and not any(part.endswith(".zarr") for part in p.relative_to(root).parts))

    fa = files(cluster)
    missing = [rel for rel in fa if not (local / rel).is_file()]
    assert not missing, f"files of the SLURM run missing from the local run: {missing}"
    for rel in fa:
        compare = COMPARE.get(rel.suffix)
        try:
            if compare is None:
                assert (local / rel).read_bytes() == (cluster / rel).read_bytes()
            else:
                compare(local / rel, cluster / rel)
        except AssertionError as exc:
            raise AssertionError(f"{rel}: the SLURM run differs from the local run: {exc}") from None
    return [str(r) for r in fa] + [str(r) for r in stores]


# ----------------------------------------------------------------------------- the test


@pytest.fixture
def slurm_wd(request):
    wd = Path(tempfile.mkdtemp(prefix="uastpr-slurm-"))
    request.addfinalizer(lambda: shutil.rmtree(wd, ignore_errors=True))
    return wd


def test_slurm_run_equals_local_run(slurm_cluster, slurm_wd, quick_run):
    """The SLURM run of TARGETS against the session's quick run (the local run of the same rules)."""

    cmd = [
        str(Path(sys.executable).with_name("snakemake")), "-s", str(REPO / "Snakefile"),
        "--executor", "slurm", "--workflow-profile", str(PROFILE), "-d", str(slurm_wd),
        # The partition as a user gives it (--default-resources takes several values: not last).
        "--default-resources", f"slurm_partition={PARTITION}", "--jobs", "4",
        # No accounting database on the test cluster: status by squeue (MinJobAge=600 s is
        # more than 3x the first-check delay), no account.
        "--slurm-status-command", "squeue", "--slurm-init-seconds-before-status-checks", "5",
        "--slurm-no-account",
        *TARGETS,
        "--configfile", str(QUICK),
    ]
    t1 = time.monotonic()
    try:
        proc = subprocess.run(cmd, cwd=REPO, env=slurm_cluster.env(), capture_output=True, text=True, timeout=900)
    except subprocess.TimeoutExpired as exc:
        raise AssertionError(f"the SLURM run did not end in {exc.timeout} s:\n{exc.stderr}\n"
                             f"{slurm_cluster.logs()}") from None
    slurm_s = time.monotonic() - t1
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"the SLURM run failed ({proc.returncode}):\n{log}\n{slurm_cluster.logs()}"

    # Every non-local job was submitted to SLURM, and each submission completed there.
    submitted = dict(re.findall(r"Job (\d+) has been submitted with SLURM jobid (\d+)", log))
    rules = _rules_by_jobid(log)
    remote = {j: r for j, (r, local) in rules.items() if not local}
    local = {r for r, is_local in rules.values() if is_local}
    assert set(submitted) == set(remote), f"submitted {submitted}, cluster jobs {remote}"
    assert CLUSTER_RULES <= set(remote.values()), f"not run on SLURM: {CLUSTER_RULES - set(remote.values())}"
    assert LOCAL_RULES <= local, f"light rules not run locally: {LOCAL_RULES - local}"
    jobcomp = _jobcomp(slurm_cluster.jobcomp)
    ours = {i: j for i, j in jobcomp.items() if i in set(submitted.values())}
    assert set(ours) == set(submitted.values()), f"SLURM jobs missing from the job completion log: {jobcomp}"
    assert {j["JobState"] for j in ours.values()} == {"COMPLETED"}, ours
    assert len({j["Name"] for j in ours.values()}) == 1  # one workflow run (its uuid is the job name)
    assert {j["Partition"] for j in ours.values()} == {PARTITION}

    files = _compare_trees(quick_run / "results", slurm_wd / "results")
    assert {t.removeprefix("results/") for t in TARGETS} <= set(files)
    print(f"\nSLURM test: install {slurm_cluster.install_s:.0f} s, cluster start {slurm_cluster.started_s:.0f} s, "
          f"SLURM run {slurm_s:.0f} s; {len(submitted)} jobs through SLURM "
          f"({', '.join(sorted(set(remote.values())))}), local: {', '.join(sorted(local))}; "
          f"{len(files)} files identical")
