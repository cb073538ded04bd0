"""The real Delft default in UTM 31N (config/real-delft-utm.yaml: EPSG:32631, the hub in
longitude/latitude, the extent derived) against the same scenario in RD New, end to end
through Snakemake's Blom target at a quick size (issue 11 part 3).

The two runs sample their destinations per cell of their own grid, so they are not the same
draws: the comparison is statistical.  At 100,000 flights the annual CGR's 95 % interval is
about ±0.05 % and the two CRSs' areas with IR > 1e-6 differ by about 0.1 % (20,000 flights give
an area of only 0.034 km², whose two estimates differed by 1.5 %, too close to the 2 % bound).
"""

from __future__ import annotations

import json
import math

import geopandas as gpd
import pytest
import rasterio

from conftest import REPO, snakemake
from uastpr.risk import store

pytestmark = pytest.mark.slow  # two end-to-end runs of the Blom target (about 3 min)

UTM_OVERLAY = REPO / "config" / "real-delft-utm.yaml"
QUICK = """\
demand: {blom: {n_flights: 100000}}
simulation: {chunk_size_flights: 50000}
"""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    wd = tmp_path_factory.mktemp("crs")
    quick = wd / "quick-size.yaml"
    quick.write_text(QUICK)
    out = {}
    for name, files in (("delft", [quick]), ("delft-utm", [UTM_OVERLAY, quick])):
        target = f"results/{name}/blom2021/indicators.json"
        snakemake("--cores", "2", target, "--configfile", *map(str, files), "-d", str(wd), timeout=900)
        out[name] = wd / "results" / name
    return out


def _json(run, rel):
    return json.loads((run / rel).read_text())


def test_utm_outputs_carry_their_crs_and_the_wind_is_rotated(runs):
    for name, epsg, gamma in (("delft", 28992, -0.8101), ("delft-utm", 32631, 1.0722)):
        run = runs[name]
        with rasterio.open(run / "inputs/population.tif") as src:
            assert src.crs.to_epsg() == epsg
        with rasterio.open(run / "blom2021/ir.tif") as src:
            assert src.crs.to_epsg() == epsg
        assert gpd.read_file(run / "blom2021/ir_contours.gpkg").crs.to_epsg() == epsg
        assert store.open_store(run / "blom2021/ir.zarr")["spatial_ref"].attrs["crs"] == f"EPSG:{epsg}"
        wind = _json(run, "inputs/wind_summary.json")
        assert wind["crs"] == f"EPSG:{epsg}" and wind["grid_convergence_deg"] == pytest.approx(gamma, abs=1e-4)
    utm = _json(runs["delft-utm"], "inputs/population_summary.json")
    assert utm["grid"]["extent"] == [588850.0, 5757650.0, 597900.0, 5766700.0] and utm["grid"]["crs"] == "EPSG:32631"
    rd = _json(runs["delft"], "inputs/population_summary.json")
    # the same census in both grids: residents within 2.5 km of the hub agree to 0.1 %
    assert utm["residents_within_service_radius"] == pytest.approx(rd["residents_within_service_radius"], rel=1e-3)


def test_utm_gives_the_rd_annual_cgr_and_ir_area(runs):
    rd = _json(runs["delft"], "blom2021/indicators.json")
    utm = _json(runs["delft-utm"], "blom2021/indicators.json")
    assert rd["n_flights"] == utm["n_flights"] == 100000
    # annual CGR: within the RD run's 95 % Monte Carlo interval plus 1 % (issue 11)
    half = (rd["annual_cgr_ci95"][1] - rd["annual_cgr_ci95"][0]) / 2
    diff = abs(utm["annual_cgr"] - rd["annual_cgr"])
    assert diff <= half + 0.01 * rd["annual_cgr"], (rd["annual_cgr"], utm["annual_cgr"], half)
    # and the two intervals are of the same size (the same Monte Carlo effort)
    assert utm["annual_cgr_se"] == pytest.approx(rd["annual_cgr_se"], rel=0.05)
    # area with IR > 1e-6 within 2 %
    area = {name: next(c["area_km2"] for c in d["contours"] if c["level"] == 1e-6)
            for name, d in (("rd", rd), ("utm", utm))}
    assert area["rd"] > 0.5
    assert math.isclose(area["utm"], area["rd"], rel_tol=0.02), area
