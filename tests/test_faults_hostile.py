"""Hostile and careless input, through the real ``snakemake`` (config/quick.yaml plus an overlay).

The cases of wave 3's hostile-input review: a route name that would write outside the results
folder, non-finite numbers, an ERA5 file of another region, a KNMI calm code at gale force, a
GeoJSON in projected coordinates, an experiment named like a study folder or varying a NaN, and
a three-element deployment delay.  Each is refused before any job, naming the file, key or
feature, and the run writes nothing at all (so nothing outside ``results/``, ``logs/`` and
``benchmarks/``).  The report, the stores and the running workflow have their own modules
(test_browser, test_faults_store, test_faults_run).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conftest import QUICK, REPO, snakemake

WIND = "results/quick/inputs/wind_120m.parquet"  # a cheap target that no refused config may build
ROUTES = REPO / "config" / "examples" / "delft-routes.geojson"
OPERATOR = """scenario:
  extent: [80500, 441000, 89000, 451000]
operation:
  hubs:
    - {name: centrum, xy: [84500, 446500]}
    - {name: campus, lonlat: [4.37691, 51.98546]}
  routes:
    path: %s
"""


def _ua(modes: str = "{parachute: 1.0}", deploy_delay: str = "0.5") -> str:
    """An overlay of one UA type, config/examples/delft-operator.yaml's 'small', with its descent-mode
    shares and parachute deployment delay written as given (YAML text, on line 4 and 5)."""
    return ("ua_types:\n  - {name: small, mass_kg: 2.7, payload_max_kg: 1.0, range_km: 15, cruise_speed_ms: 12,\n"
            "     ascent_speed_ms: 7.5, descent_speed_ms: 6, frontal_area_m2: 0.1, planform_area_m2: 1.1,\n"
            "     characteristic_dimension_m: 1.48, max_speed_ms: 15,\n"
            f"     descent_modes: {modes},\n"
            f"     parachute: {{canopy_cd_area_m2: 2.37, deploy_delay_s: {deploy_delay}, inflation_s: 1.0,\n"
            "                 failure_probability: 0.05, min_height_m: 20}}\n")


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _refused(tmp_path: Path, overlay: str, *, target: str = WIND) -> tuple[str, Path]:
    """Run snakemake on quick + ``overlay``; assert it stops before any job and writes nothing."""
    cfg = tmp_path / "overlay.yaml"
    cfg.write_text(overlay)
    before = _tree(tmp_path)
    wd = tmp_path / "wd"
    proc = snakemake("--cores", "1", "-d", str(wd), target, "--configfile", str(QUICK), str(cfg), check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out
    assert "invalid configuration" in out, out[-3000:]
    assert "Job stats" not in out and "rule " not in out.replace("rules/", "")
    written = {p for p in _tree(tmp_path) - before if not p.startswith("wd/.snakemake") and p != "wd"}
    assert written == set(), written
    return out, cfg


def _routes_with(tmp_path: Path, change) -> Path:
    fc = json.loads(ROUTES.read_text())
    change(fc["features"])
    path = tmp_path / "routes.geojson"
    path.write_text(json.dumps(fc))  # Python's json writes NaN as NaN, which GDAL reads
    return path


# ---------------------------------------------------------------- 1. route names that are paths


@pytest.mark.parametrize("name", ["../../ESCAPED", "/tmp/ESCAPED", "north/south"])
def test_a_route_name_that_is_a_path_is_refused_before_any_job(tmp_path, name):
    def rename(features):
        features[1]["properties"]["route"] = name
    path = _routes_with(tmp_path, rename)
    out, _ = _refused(tmp_path, OPERATOR % path)
    assert (f"{path}: feature 1 ('{name}'): field 'route': {name!r} is not a "
            "safe name; expected a letter or digit") in out
    assert not Path("/tmp/ESCAPED").exists() and not (tmp_path.parent / "ESCAPED").exists()


def test_a_nan_route_vertex_is_refused_naming_the_feature(tmp_path):
    def nan(features):
        features[0]["geometry"]["coordinates"][1] = [float("nan"), 51.99]
    path = _routes_with(tmp_path, nan)
    out, _ = _refused(tmp_path, OPERATOR % path)
    assert f"{path}: feature 0 ('centrum-tanthof'): vertex 1 is (nan, 51.99); expected finite coordinates" in out


def test_a_geojson_in_rd_coordinates_without_a_crs_is_named(tmp_path):
    def to_rd(features):
        features[:] = features[:1]
        features[0]["geometry"]["coordinates"] = [[84500.0, 446500.0], [83500.0, 445500.0]]
    path = _routes_with(tmp_path, to_rd)
    out, _ = _refused(tmp_path, OPERATOR % path)
    assert (f"{path}: feature 0 ('centrum-tanthof'): vertex 0 is (84500, 446500), not a longitude/latitude; "
            "the file's CRS is EPSG:4326") in out


# ---------------------------------------------------------------- 5. non-finite numbers


@pytest.mark.parametrize("overlay, key", [
    ("model:\n  failure_rate_per_h: .nan\n", "model.failure_rate_per_h"),
    ("wind:\n  cutoff_speed_ms: .inf\n", "wind.cutoff_speed_ms"),
    ("scenario:\n  cell_size_m: .inf\n", "scenario.cell_size_m"),
])
def test_a_non_finite_number_is_refused_naming_the_key(tmp_path, overlay, key):
    out, cfg = _refused(tmp_path, overlay)
    assert f"config key '{key}' (at {cfg}:2): expected a finite number, got" in out


def test_a_nan_descent_mode_share_is_refused(tmp_path):
    out, cfg = _refused(tmp_path, _ua(modes="{ballistic: .nan}"))
    assert f"config key 'ua_types[0].descent_modes.ballistic' (at {cfg}:5): expected a finite number, got nan" in out


# ---------------------------------------------------------------- 4. wind of another place, a calm gale


def test_an_era5_file_of_another_region_is_refused_naming_point_and_distance(tmp_path):
    import xarray as xr

    times = np.array(["2017-01-01T00:00"], dtype="datetime64[ns]")
    lats, lons = np.array([36.0, 35.75]), np.array([139.5, 139.75])  # Tokyo
    shape = (1, 2, 2)
    ds = xr.Dataset({"u10": (("valid_time", "latitude", "longitude"), np.ones(shape)),
                     "v10": (("valid_time", "latitude", "longitude"), np.ones(shape))},
                    coords={"valid_time": times, "latitude": lats, "longitude": lons})
    far = tmp_path / "east-asia.nc"
    ds.to_netcdf(far, engine="scipy")
    out, cfg = _refused(tmp_path, f"wind:\n  source: era5\n  path: {far}\n")
    assert f"config key 'wind.path' (at {cfg}:3): {far}: the grid point nearest the hub" in out
    assert "is lon 139.500, lat 36.000, 9,327.5 km away; expected one within wind.era5_max_distance_km = 50 km" in out


def test_a_knmi_calm_code_at_gale_force_is_refused_naming_file_and_line(tmp_path):
    knmi = tmp_path / "knmi.txt"
    knmi.write_text("STN,YYYYMMDD,HH,DD,FH\n344,20130101,1,270,50\n344,20130101,2,0,200\n")
    out, cfg = _refused(tmp_path, f"wind:\n  source: knmi\n  path: {knmi}\n")
    assert f"{knmi}:3: DD=0 (calm) with FH=200" in out


# ---------------------------------------------------------------- weak cases of the experiments


def test_an_experiment_named_like_a_study_folder_is_refused(tmp_path):
    out, cfg = _refused(tmp_path, "experiment:\n  name: mitigations\n  vary:\n    model.cd_mean: [0.5, 0.7]\n")
    assert f"config key 'experiment.name' (at {cfg}:2): 'mitigations' is reserved (inputs, figures, blom2021" in out


def test_a_nan_in_an_experiment_vary_is_refused(tmp_path):
    out, cfg = _refused(tmp_path, "experiment:\n  name: drag\n  vary:\n    model.cd_mean: [0.5, .nan]\n")
    assert f"config key 'experiment.vary.model.cd_mean[1]' (at {cfg}:4): expected a finite number, got nan" in out
    assert "TypeError" not in out


def test_a_three_element_deploy_delay_names_its_own_forms(tmp_path):
    out, cfg = _refused(tmp_path, _ua(deploy_delay="[0.5, 1.0, 2.0]"))
    line = next(x for x in out.splitlines() if "deploy_delay_s'" in x)
    assert f"config key 'ua_types[0].parachute.deploy_delay_s' (at {cfg}:6): wrong number of items (3)" in line
    assert "a number (fixed) or [low, high] (uniform, drawn per run)" in line and "shelter" not in line
