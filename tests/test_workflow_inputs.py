"""The inputs stage end to end through Snakemake, in a temporary working directory."""

from __future__ import annotations

import json

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
from shapely.geometry import box

from conftest import REPO, snakemake
from uastpr.io import read_raster

pytestmark = pytest.mark.slow  # end-to-end runs of the workflow (minutes)

TARGETS = ["population.tif", "population_summary.json", "wind_120m.parquet", "wind_summary.json"]
FIGURES = ["population_map.png", "wind_speed_120m.png", "wind_rose_120m.png"]


S = "results/delft"
# The default (real Delft) scenario's inputs, demand and plans (its full simulation is the
# default target, minutes long; tests/test_workflow_simulation.py runs the quick config instead).
STAGE = [f"{S}/inputs/{n}" for n in TARGETS] + [f"{S}/figures/{n}" for n in FIGURES] + [
    f"{S}/blom2021/demand/flights.parquet", f"{S}/he2022/demand/od_destinations.parquet",
    f"{S}/he2022/plans/paths.gpkg", f"{S}/he2022/figures/paths_by_ratio.png"]


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    wd = tmp_path_factory.mktemp("default")
    snakemake("--cores", "2", "-d", str(wd), *STAGE)
    return wd / "results" / "delft"


def test_default_outputs(default_run):
    """The default is real Delft: the 91 CBS buurten (2017 estimates, 101,355 residents) on the
    WorldCover built-up cells, the 2017 wijken around them, the KNMI 344 record."""
    for name in TARGETS:
        assert (default_run / "inputs" / name).is_file()
    for name in FIGURES:
        assert (default_run / "figures" / name).stat().st_size > 10_000
    pop, grid, tags = read_raster(default_run / "inputs" / "population.tif")
    assert grid.shape == (1800, 1600) and grid.cell == 5.0
    assert tags["census_source"] == "dasymetric" and tags["units"] == "persons per cell"
    s = json.loads((default_run / "inputs" / "population_summary.json").read_text())
    assert s["residents_within_service_radius"] == pytest.approx(99571, rel=0.002)
    assert s["residents_on_grid"] == pytest.approx(176191, rel=0.002)
    w = pd.read_parquet(default_run / "inputs" / "wind_120m.parquet")
    assert len(w) == 52584 and {"u120_ms", "v120_ms", "speed120_ms", "above_cutoff"} <= set(w.columns)
    np.testing.assert_allclose(np.hypot(w.u120_ms, w.v120_ms), w.speed120_ms, atol=1e-9)
    ws = json.loads((default_run / "inputs" / "wind_summary.json").read_text())
    assert ws["hours"] == 52584 and ws["calm_hours"] == 818


def test_synthetic_config_inputs(tmp_path):
    """config/synthetic.yaml (wave 1's default), merged over the real default, still builds the
    calibrated synthetic city and wind."""
    snakemake("--cores", "2", "-d", str(tmp_path), "results/synthetic-delft/inputs/population_summary.json",
              "results/synthetic-delft/inputs/wind_summary.json", "--configfile", str(REPO / "config/synthetic.yaml"))
    out = tmp_path / "results/synthetic-delft/inputs"
    pop, grid, tags = read_raster(out / "population.tif")
    assert grid.shape == (1400, 1400) and tags["census_source"] == "synthetic"
    s = json.loads((out / "population_summary.json").read_text())
    assert s["residents_within_service_radius"] == pytest.approx(120838, rel=0.005)
    assert s["residents_in_square"] == pytest.approx(130000, rel=0.01)
    assert json.loads((out / "wind_summary.json").read_text())["hours"] == 52584


def test_rerun_plans_nothing(default_run):
    proc = snakemake("-n", "-d", str(default_run.parents[1]), *STAGE)
    assert "Nothing to be done" in proc.stdout + proc.stderr


def test_uniform_census_and_calm_wind(tmp_path):
    cfg = tmp_path / "ref.yaml"
    cfg.write_text("scenario:\n  name: reference\n  label: uniform 4000/km2, calm\n"
                   "census:\n  source: uniform\n  uniform_density_per_km2: 4000\nwind:\n  source: calm\n")
    snakemake("--cores", "2", "-d", str(tmp_path), "results/reference/inputs/population.tif",
              "results/reference/inputs/wind_120m.parquet", "--configfile", str(cfg))
    pop, grid, _ = read_raster(tmp_path / "results/reference/inputs/population.tif")
    np.testing.assert_allclose(pop, 4000 * 25 / 1e6)
    w = pd.read_parquet(tmp_path / "results/reference/inputs/wind_120m.parquet")
    assert len(w) == 1 and w.speed120_ms.iloc[0] == 0 and not w.above_cutoff.any()


def test_bad_census_fails_and_leaves_no_output(tmp_path):
    bad = tmp_path / "census.gpkg"
    gpd.GeoDataFrame({"inwoners": [10]}, geometry=[box(84000, 446000, 84100, 446100)],
                     crs="EPSG:28992").to_file(bad, driver="GPKG", engine="pyogrio")
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(f"scenario:\n  name: bad\ncensus:\n  source: cbs_grid\n  path: {bad}\nwind:\n  source: calm\n")
    proc = snakemake("--cores", "1", "-d", str(tmp_path), "results/bad/inputs/population.tif", "--configfile",
                     str(cfg), check=False)
    assert proc.returncode != 0
    # refused by the config check before any job, naming key, file and the columns it has
    assert (f"config key 'census.column': {bad} has no population column 'aantal_inwoners' (the file); "
            "its columns are inwoners") in proc.stdout + proc.stderr
    assert not (tmp_path / "logs/rasterize_census").exists()
    assert not (tmp_path / "results/bad/inputs/population.tif").exists()
    assert not list((tmp_path / "results/bad/inputs").glob("*.partial*"))


def test_real_delft_config_runs(tmp_path):
    snakemake("--cores", "2", "-d", str(tmp_path), "results/real-delft/inputs/population.tif",
              "results/real-delft/inputs/wind_120m.parquet", "--configfile", str(REPO / "config/real-delft.yaml"))
    s = json.loads((tmp_path / "results/real-delft/inputs/population_summary.json").read_text())
    assert s["residents_within_service_radius"] == pytest.approx(100800, rel=0.01)  # 13 Delft wijken
    assert s["residents_in_square"] == pytest.approx(136000, rel=0.01)
    w = json.loads((tmp_path / "results/real-delft/inputs/wind_summary.json").read_text())
    assert w["hours"] == 52584 and w["calm_hours"] == 818


def test_default_demand_and_plans(default_run):
    flights = pd.read_parquet(default_run / "blom2021/demand/flights.parquet")
    assert len(flights) == 1_582_985 and flights["served"].all()
    assert flights["distance_m"].max() <= 2500 + 5
    d = json.loads((default_run / "blom2021/demand/summary.json").read_text())
    assert d["flights_by_ua_type"]["small"] / d["n_flights"] == pytest.approx(0.9 / 2.1, abs=0.002)
    he = json.loads((default_run / "he2022/demand/summary.json").read_text())
    od = pd.read_parquet(default_run / "he2022/demand/od_destinations.parquet")
    assert he["n_destinations"] == len(od) > 50 and (od["density_per_km2"] > 2000).all()
    paths = gpd.read_file(default_run / "he2022/plans/paths.gpkg")
    assert paths.crs.to_epsg() == 28992 and len(paths) == 5 * len(od)
    mean_len = paths.groupby("ratio", sort=False)["length_m"].mean()
    assert list(mean_len.index) == ["0:1", "1:4", "1:1", "4:1", "1:0"]
    assert np.all(np.diff(mean_len.to_numpy()) >= 0)
    assert (default_run / "he2022/figures/paths_by_ratio.png").stat().st_size > 50_000
