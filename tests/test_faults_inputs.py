"""Fault injection into the inputs of the quick config, through the real ``snakemake``.

Each test writes an overlay config file (merged over ``config/quick.yaml``) or a bad input
file to ``tmp_path`` and runs the workflow in a fresh working directory.  A bad config must
stop the run before any job, with a message naming the key (and the file and line that
set it) or the input file; a bad input file must fail its job naming the file, leaving no
output; a good but unusual input must run and keep every person.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
from shapely.geometry import LineString, Point, box

from conftest import REPO, snakemake
from uastpr.io import read_raster

QUICK = REPO / "config" / "quick.yaml"
WIND = "results/quick/inputs/wind_120m.parquet"  # a cheap target that no refused config may build
POPULATION = "results/quick/inputs/population.tif"


def _run(tmp_path, overlay: str, *targets: str):
    cfg = tmp_path / "overlay.yaml"
    cfg.write_text(overlay)
    wd = tmp_path / "wd"
    proc = snakemake("--cores", "1", "-d", str(wd), *targets, "--configfile", str(QUICK), str(cfg), check=False)
    return proc, proc.stdout + proc.stderr, wd, cfg


def _refused_before_any_job(proc, out, wd):
    assert proc.returncode != 0, out
    assert "invalid configuration" in out
    assert "Job stats" not in out and "rule " not in out.replace("rules/", "")
    assert not (wd / "results").exists() and not (wd / "logs").exists()


def _census(path, geoms, values):
    gpd.GeoDataFrame({"AANT_INW": values}, geometry=geoms, crs="EPSG:28992").to_file(
        path, driver="GPKG", engine="pyogrio")
    return path


# ---------------------------------------------------------------- defect 3: values that crashed after jobs ran


def test_zero_blom_flights_is_refused_naming_the_key_and_line(tmp_path):
    proc, out, wd, cfg = _run(tmp_path, "demand:\n  blom:\n    n_flights: 0\n", WIND)
    _refused_before_any_job(proc, out, wd)
    assert f"config key 'demand.blom.n_flights' (at {cfg}:3): expected a value >= 1, got 0" in out


def test_an_empty_census_file_is_refused_naming_the_file(tmp_path):
    empty = _census(tmp_path / "empty.gpkg", [], [])
    proc, out, wd, _ = _run(tmp_path, f"census:\n  source: cbs_polygons\n  path: {empty}\n", WIND)
    _refused_before_any_job(proc, out, wd)
    assert f"config key 'census.path' (at {tmp_path / 'overlay.yaml'}:3): {empty} has no features" in out


# ---------------------------------------------------------------- defect 4: a grid that cannot fit in memory


def test_a_grid_too_large_for_the_memory_is_refused(tmp_path):
    proc, out, wd, cfg = _run(tmp_path, "scenario:\n  cell_size_m: 0.1\n", WIND)
    _refused_before_any_job(proc, out, wd)
    assert f"config key 'scenario.cell_size_m' (at {cfg}:2): 0.1 m cells over scenario.extent" in out
    assert "4,900,000,000 cells" in out and "GiB are available (the memory of this machine)" in out
    assert "needs 2,394.6 GiB" in out  # reduce_blom: 2000 MB + 500 MB x 4900 Mcells + 20,000 flights x 0.001 MB


# ---------------------------------------------------------------- defect 2: points, lines, conservation


def test_a_census_of_points_and_areas_keeps_every_person(tmp_path):
    # address points at whole 5 m coordinates, on grid lines (the original code dropped them: 1,000 of 1,100)
    geoms = [box(84000, 446000, 84500, 446500)] + [Point(83000.0 + 10.0 * i, 447000.0 + 5.0 * i) for i in range(10)]
    path = _census(tmp_path / "addresses.gpkg", geoms, [1000.0] + [10.0] * 10)
    proc, out, wd, _ = _run(tmp_path, f"census:\n  source: cbs_polygons\n  path: {path}\nwind:\n  source: calm\n",
                            POPULATION)
    assert proc.returncode == 0, out
    pop, grid, _ = read_raster(wd / POPULATION)
    assert pop.sum() == pytest.approx(1100.0, rel=1e-12)
    assert pop[grid.rowcol(83010.0, 447005.0)] == 10.0
    s = json.loads((wd / "results/quick/inputs/population_summary.json").read_text())
    assert s["residents_on_grid"] == pytest.approx(1100.0, rel=1e-12) and s["residents_in_file"] == 1100.0


def test_a_census_of_lines_is_refused_naming_the_file(tmp_path):
    path = _census(tmp_path / "roads.gpkg", [LineString([(84000, 446000), (84500, 446500)])], [10.0])
    proc, out, wd, _ = _run(tmp_path, f"census:\n  source: cbs_polygons\n  path: {path}\n", WIND)
    _refused_before_any_job(proc, out, wd)
    assert f"{path} holds LineString geometries" in out


# ---------------------------------------------------------------- defect 5: a label matplotlib would parse


@pytest.mark.slow  # over 10 s (a Snakemake run, or every figure drawn): not the fast tier's
def test_a_dollar_label_draws_every_input_figure(tmp_path):
    overlay = ("scenario:\n  label: 'Delft $\\alpha_$'\ncensus:\n  source: uniform\n  uniform_density_per_km2: 4000\n"
               "wind:\n  source: calm\n")
    figs = ["results/quick/figures/population_map.png", "results/quick/figures/wind_speed_120m.png",
            "results/quick/figures/wind_rose_120m.png", "results/quick/blom2021/figures/fig4_flight_profiles.png"]
    proc, out, wd, _ = _run(tmp_path, overlay, *figs)
    assert proc.returncode == 0, out
    assert all((wd / f).stat().st_size > 10_000 for f in figs)


# ---------------------------------------------------------------- defect 6: a KNMI file with a repeated hour


def test_repeated_knmi_hours_are_refused_before_any_job_naming_file_line_and_hour(tmp_path):
    knmi = tmp_path / "knmi.txt"
    knmi.write_text("STN,YYYYMMDD,HH,DD,FH\n" + "344,20130101,1,270,50\n344,20130101,2,270,50\n" * 3)
    proc, out, wd, cfg = _run(tmp_path, f"wind:\n  source: knmi\n  path: {knmi}\n", WIND)
    _refused_before_any_job(proc, out, wd)  # the whole record is parsed at the start (0.4 s for KNMI 344)
    assert (f"config key 'wind.path' (at {cfg}:3): {knmi}:4: hour YYYYMMDD=20130101 HH=1 repeats line 2 "
            "(4 repeated hours in all)") in out


# ---------------------------------------------------------------- defect 7: YAML that names file and line


def test_a_number_read_as_a_string_names_file_line_and_the_fix(tmp_path):
    proc, out, wd, cfg = _run(tmp_path, "# lambda from the FHA\nmodel:\n  cd_mean: 0.7\n  failure_rate_per_h: 1e-3\n",
                              WIND)
    _refused_before_any_job(proc, out, wd)
    assert (f"config key 'model.failure_rate_per_h' (at {cfg}:4): expected number, got '1e-3' (str). "
            "YAML 1.1 reads 1e-3 as a string") in out and "write 1.0e-3" in out


def test_a_yaml_syntax_error_in_a_configfile_names_file_and_line_through_run_sh(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  failure_rate_per_h: 1.0e-3\n   cd_mean: 2\n")
    wd = tmp_path / "wd"
    # Snakemake 9 reads --configfile before the Snakefile, and its message names neither file nor line
    plain = snakemake("-n", "-d", str(wd), "--configfile", str(bad), check=False)
    assert plain.returncode != 0 and "Config file is not valid JSON or YAML" in plain.stdout + plain.stderr
    # tools/run.sh checks the config files' YAML first
    proc = subprocess.run(["bash", str(REPO / "tools" / "run.sh"), "-n", "-d", str(wd), "--configfile", str(QUICK),
                           str(bad)], capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0
    assert f"{bad}:3:11: not valid YAML: mapping values are not allowed here" in proc.stderr
    assert not (wd / "results").exists()


def test_a_yaml_syntax_error_in_the_default_config_names_file_and_line(tmp_path):
    """The Snakefile's own config file is checked before Snakemake reads it (a copy of the workflow here)."""
    copy = tmp_path / "repo"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in ("workflow", "config", "scripts", "src"):
        shutil.copytree(REPO / name, copy / name, ignore=ignore)
    shutil.copy(REPO / "Snakefile", copy / "Snakefile")
    default = copy / "config" / "config.yaml"
    lines = default.read_text().splitlines()
    n = next(i for i, line in enumerate(lines) if line.startswith("seed"))
    lines.insert(n + 1, "scenario: [unclosed")
    default.write_text("\n".join(lines) + "\n")
    exe = Path(sys.executable).with_name("snakemake")
    proc = subprocess.run([str(exe), "-s", str(copy / "Snakefile"), "-n", "-d", str(tmp_path / "wd")],
                          capture_output=True, text=True, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    # the parser stops at the next key's ':' (two lines on); the flow sequence began at the inserted line
    assert f"{default}:{n + 4}:9: not valid YAML: expected ',' or ']', but got ':'" in out
    assert f"(while parsing a flow sequence at line {n + 2}, column 11)" in out


def test_bad_census_rows_print_plain_numbers(tmp_path):
    path = tmp_path / "grid.gpkg"
    gpd.GeoDataFrame({"aantal_inwoners": [10.0, -5.0, np.nan]},
                     geometry=[box(84000, 446000, 84100, 446100), box(84100, 446000, 84200, 446100),
                               box(84200, 446000, 84300, 446100)], crs="EPSG:28992").to_file(
        path, driver="GPKG", engine="pyogrio")
    proc, out, wd, _ = _run(tmp_path, f"census:\n  source: cbs_grid\n  path: {path}\nwind:\n  source: calm\n",
                            POPULATION)
    assert proc.returncode != 0
    log = (wd / "logs/rasterize_census/quick.log").read_text()
    assert "missing (NaN) values (features with FID [3]…)" in log and "np.int64" not in log
    assert not (wd / POPULATION).exists()
