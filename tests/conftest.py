"""Shared test fixtures: repository paths and the real Delft inputs shipped in resources/delft."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DELFT = REPO / "resources" / "delft"
KNMI_RAW = DELFT / "knmi" / "KNMI_344_hourly_2013-2018_DD_FH_raw.txt"
KNMI_CSV = DELFT / "knmi" / "knmi_344_hourly_2013_2018.csv"
CBS_WIJK_2017 = DELFT / "population" / "cbs_wijk_2017_attrs_on_2016_generalized_geom_delft_region.geojson"


def snakemake(*args, cwd=None, check=True, timeout=900):
    """Run the workflow's snakemake (from the test interpreter's environment)."""
    exe = Path(sys.executable).with_name("snakemake")
    cmd = [str(exe), "-s", str(REPO / "Snakefile"), *args]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(cmd, cwd=cwd or REPO, capture_output=True, text=True, timeout=timeout, env=env)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc
