"""The analysis CRS (scenario.crs): refused CRSs, the hub in longitude/latitude, the derived
extent, the meridian convergence that rotates the wind into the grid (its sign checked
against pyproj), and the CRS carried by every raster, GeoPackage and Zarr output."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from pyproj import CRS as PCRS
from pyproj import Geod, Transformer

from conftest import CBS_WIJK_2017, KNMI_RAW
from uastpr.config import ConfigError, validate_config
from uastpr.inputs.census import read_census
from uastpr.inputs.wind import direction_to_uv, grid_direction, ingest_knmi, rotate_to_grid
from uastpr.io import read_json, read_raster, write_raster
from uastpr.outputs import figures
from uastpr.physics.grid import (
    Grid,
    crs_problem,
    derived_extent,
    lonlat_to_xy,
    meridian_convergence_deg,
    normalize_crs,
    snap_unit,
    xy_to_lonlat,
)
from uastpr.planning.paths_io import paths_to_geodataframe, read_paths, write_paths_gpkg
from uastpr.planning.plan import PathSet
from uastpr.risk import indicators, store
from uastpr.risk.simulate import ChunkResult
from uastpr.settings import grid as settings_grid
from uastpr.stages.inputs import ingest_wind, rasterize_census

RD_HUB = (84500.0, 446500.0)
RD_HUB_LONLAT = (4.360505175, 52.002392316)  # RD_HUB in WGS 84 (pyproj)
UTM = "EPSG:32631"


def _grid_bearing_of_true_north(crs, lon, lat, d_deg=1e-3) -> float:
    """Grid bearing (degrees clockwise from grid north) of the meridian through (lon, lat), from
    two points on it transformed by pyproj: independent of get_factors."""
    tr = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    x0, y0 = tr.transform(lon, lat - d_deg)
    x1, y1 = tr.transform(lon, lat + d_deg)
    return math.degrees(math.atan2(x1 - x0, y1 - y0))


# ---------------------------------------------------------------- which CRS may be the analysis CRS


@pytest.mark.parametrize("crs, expect", [
    ("EPSG:4326", "geographic CRS in degrees"),
    ("EPSG:4258", "geographic CRS in degrees"),
    ("EPSG:2272", "axes in US survey foot"),          # Pennsylvania South, feet
    ("EPSG:999999", "not a CRS pyproj knows"),
    ("no such crs", "not a CRS pyproj knows"),
])
def test_a_geographic_or_non_metre_crs_is_refused(crs, expect):
    assert expect in crs_problem(crs)
    with pytest.raises(ConfigError, match=rf"config key 'scenario.crs': '{crs}'.*{expect}"):
        validate_config({"scenario": {"crs": crs}})


@pytest.mark.parametrize("crs", ["EPSG:28992", "EPSG:32631", "EPSG:3035", "epsg:25831"])
def test_projected_metre_crs_are_accepted_and_normalised(crs):
    assert crs_problem(crs) is None
    assert normalize_crs(crs) == crs.upper()
    assert normalize_crs(PCRS.from_user_input(crs).to_wkt()) == crs.upper()  # WKT of an EPSG CRS → its code


def test_default_scenario_is_rd_and_unchanged():
    sc = validate_config({})["scenario"]
    assert sc["crs"] == "EPSG:28992" and sc["hub_xy"] == [84500, 446500]
    assert sc["extent"] == [81000, 443000, 88000, 450000] and sc["hub_lonlat"] is None


# ---------------------------------------------------------------- hub in lon/lat, derived extent


def test_hub_lonlat_gives_hub_xy_and_a_derived_snapped_extent():
    cfg = validate_config({"scenario": {"crs": UTM, "hub_lonlat": list(RD_HUB_LONLAT), "extent_margin_m": 1200}})
    sc = cfg["scenario"]
    x, y = sc["hub_xy"]
    # the RD hub, through WGS 84, in UTM 31N (pyproj); and back to RD within a millimetre
    ex, ey = Transformer.from_crs("EPSG:28992", UTM, always_xy=True).transform(*RD_HUB)
    assert math.hypot(x - ex, y - ey) < 1e-3
    assert math.hypot(*np.subtract(lonlat_to_xy("EPSG:28992", *xy_to_lonlat(UTM, x, y)), RD_HUB)) < 1e-3
    xmin, ymin, xmax, ymax = sc["extent"]
    reach = max(2500, cfg["demand"]["he"]["service_radius_m"], 6600 / 2) + 1200
    assert cfg["census"]["source"] == "synthetic"  # the schema default: its 100 m squares divide the extent
    unit = snap_unit(sc["cell_size_m"], cfg["plan"]["cell_m"], cfg["census"]["synthetic"]["grid_cell_m"])
    assert unit == 100
    for v in sc["extent"]:
        assert v / unit == round(v / unit)  # multiples of the cell and the planning cell
    assert xmin <= x - reach < xmin + unit and xmax - unit < x + reach <= xmax
    assert ymin <= y - reach < ymin + unit and ymax - unit < y + reach <= ymax
    # a resolved config resolves to itself (the workflow validates experiment variants again)
    assert validate_config(cfg)["scenario"] == sc


def test_snap_unit_and_derived_extent():
    assert snap_unit(5, 25) == 25 and snap_unit(5, 100, 25) == 100 and snap_unit(2.5, 10) == 10
    assert snap_unit(0.5, 0.75) == 1.5
    assert derived_extent((1003.0, 2001.0), 500.0, 25.0) == [500.0, 1500.0, 1525.0, 2525.0]


def test_synthetic_census_extent_is_snapped_to_its_squares():
    cfg = validate_config({"scenario": {"crs": UTM, "hub_lonlat": list(RD_HUB_LONLAT)},
                           "census": {"source": "synthetic"}})
    assert all(v % 100 == 0 for v in cfg["scenario"]["extent"])


def test_the_shipped_utm_overlay_resolves():
    from conftest import REPO
    from uastpr.config import load_config_file

    base = load_config_file(REPO / "config" / "config.yaml")
    over = load_config_file(REPO / "config" / "real-delft-utm.yaml")
    merged = {**base, "scenario": {**base["scenario"], **over["scenario"]}}
    sc = validate_config(merged)["scenario"]
    assert sc["crs"] == UTM and sc["extent"] == [588850.0, 5757650.0, 597900.0, 5766700.0]
    assert math.hypot(sc["hub_xy"][0] - 593392.326, sc["hub_xy"][1] - 5762178.151) < 0.01


@pytest.mark.parametrize("scenario, expect", [
    ({"crs": UTM, "hub_lonlat": list(RD_HUB_LONLAT), "hub_xy": [84500, 446500]},
     r"config keys 'scenario.hub_xy' and 'scenario.hub_lonlat': give one of them.*set scenario.hub_xy: null"),
    ({"hub_xy": None}, r"config key 'scenario.hub_xy': the hub is required"),
    ({"hub_lonlat": [4.36, 95.0]}, r"config key 'scenario.hub_lonlat': expected \[longitude, latitude\]"),
    ({"hub_lonlat": [4.36]}, r"config key 'scenario.hub_lonlat'"),
    ({"crs": UTM}, r"config key 'scenario.hub_xy': hub \[84500, 446500\] in scenario.crs EPSG:32631 lies at longitude -0.\d+, "
     r"latitude 4.\d+, outside the area of use of EPSG:32631"),
    ({"extent_margin_m": -1}, r"config key 'scenario.extent_margin_m'"),
])
def test_bad_hub_keys_are_named(scenario, expect):
    with pytest.raises(ConfigError, match=expect):
        validate_config({"scenario": scenario})


def test_a_rd_hub_given_in_lonlat_equals_the_rd_hub():
    sc = validate_config({"scenario": {"hub_lonlat": list(RD_HUB_LONLAT), "extent": [81000, 443000, 88000, 450000]}})
    assert sc["scenario"]["crs"] == "EPSG:28992"
    assert math.hypot(*np.subtract(sc["scenario"]["hub_xy"], RD_HUB)) < 1e-3


# ---------------------------------------------------------------- meridian convergence and the wind


@pytest.mark.parametrize("crs, expect_deg", [("EPSG:28992", -0.8101), (UTM, 1.0722)])
def test_meridian_convergence_at_the_hub_and_its_sign_against_pyproj(crs, expect_deg):
    x, y = lonlat_to_xy(crs, *RD_HUB_LONLAT)
    gamma = meridian_convergence_deg(crs, x, y)
    assert gamma == pytest.approx(expect_deg, abs=1e-4)
    # γ is the angle from true north to grid north, clockwise: true north has grid bearing −γ
    # (WGS 84's meridian; RD's Bessel datum is rotated against it by about 0.0005° at Delft)
    assert _grid_bearing_of_true_north(crs, *RD_HUB_LONLAT) == pytest.approx(-gamma, abs=1e-3 if "28992" in crs
                                                                                else 1e-6)
    # and the transverse-Mercator approximation (λ − λ₀) sin φ for UTM 31N (λ₀ = 3°)
    if crs == UTM:
        assert gamma == pytest.approx((RD_HUB_LONLAT[0] - 3.0) * math.sin(math.radians(RD_HUB_LONLAT[1])), abs=2e-3)


def test_grid_direction_keeps_calm_and_wraps():
    dd = np.array([0.0, 360.0, 90.0, 0.5, 359.5])
    np.testing.assert_array_equal(grid_direction(dd, 0.0), [0.0, 360.0, 90.0, 0.5, 359.5])
    np.testing.assert_allclose(grid_direction(dd, 1.0), [0.0, 359.0, 89.0, 359.5, 358.5])
    np.testing.assert_allclose(grid_direction(dd, -1.0), [0.0, 1.0, 91.0, 1.5, 0.5])


def test_zero_convergence_leaves_the_wind_bit_identical():
    table, _ = ingest_knmi(KNMI_RAW, seed=1, measurement_height_m=10.0, shear_exponent=0.27, cutoff_speed_ms=10.0)
    rot = rotate_to_grid(table, 0.0)
    for c in ("u120_ms", "v120_ms", "speed120_ms", "dd_deg"):
        np.testing.assert_array_equal(rot[c].to_numpy(), table[c].to_numpy())
    assert list(rot.columns) == [*table.columns[:3], "dd_grid_deg", *table.columns[3:]]


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # a 3-hour record's summary
@pytest.mark.parametrize("crs", ["EPSG:28992", UTM])
def test_a_wind_from_true_north_blows_along_the_meridian_in_the_grid(tmp_path, crs):
    """Through the rule function: a wind from true north (DD 360) blows towards true south,
    whose grid direction pyproj gives by transforming the hub and a point 1 km south of it on
    its meridian; the wind's (u, v) in grid axes point that way, i.e. the grid bearing
    180° − γ.  The wind rose keeps DD (true)."""
    csv = tmp_path / "w.csv"
    csv.write_text("time_utc,dd_deg,speed_ms\n2017-01-01T01:00,360,5.0\n2017-01-01T02:00,90,5.0\n"
                   "2017-01-01T03:00,0,4.0\n")
    hub = lonlat_to_xy(crs, *RD_HUB_LONLAT)
    out = {"table": tmp_path / "w.parquet", "summary": tmp_path / "w.json"}
    wind = {"source": "csv", "measurement_height_m": 10, "shear_exponent": 0.27, "cutoff_speed_ms": 10,
            "csv_columns": {}, "era5_max_distance_km": 50}
    ingest_wind({"wind": str(csv)}, out, seed=1, wind=wind, hub_xy=list(hub), crs=crs)
    t = pd.read_parquet(out["table"])
    gamma = read_json(out["summary"])["grid_convergence_deg"]
    assert gamma == pytest.approx(meridian_convergence_deg(crs, *hub)) and abs(gamma) > 0.5
    # pyproj: the hub and a point 1 km due south on its meridian, in the grid
    lon2, lat2, _ = Geod(ellps="WGS84").fwd(*RD_HUB_LONLAT, 180.0, 1000.0)
    sx, sy = np.subtract(lonlat_to_xy(crs, lon2, lat2), hub)
    south = math.degrees(math.atan2(sx, sy)) % 360
    u, v = t.loc[0, ["u120_ms", "v120_ms"]]
    assert math.degrees(math.atan2(u, v)) % 360 == pytest.approx(south, abs=1e-3)
    assert south == pytest.approx((180.0 - gamma) % 360, abs=1e-3)
    assert t.loc[0, "dd_deg"] == 360.0 and t.loc[0, "dd_grid_deg"] == pytest.approx((360.0 - gamma) % 360)
    # from the true east: blows to grid bearing 270 − γ; speed unchanged; calm stays calm
    u, v = t.loc[1, ["u120_ms", "v120_ms"]]
    assert math.degrees(math.atan2(u, v)) % 360 == pytest.approx(270.0 - gamma, abs=1e-9)
    assert math.hypot(u, v) == pytest.approx(t.loc[1, "speed120_ms"], rel=1e-14)
    assert t.loc[2, "u120_ms"] == t.loc[2, "v120_ms"] == 0.0 and t.loc[2, "dd_grid_deg"] == 0.0
    np.testing.assert_allclose(np.column_stack(direction_to_uv(t["speed120_ms"], t["dd_grid_deg"])),
                               t[["u120_ms", "v120_ms"]].to_numpy(), rtol=0, atol=0)


# ---------------------------------------------------------------- every output carries the CRS

UGRID = Grid(593000.0, 5761800.0, 593800.0, 5762600.0, 5.0, UTM)


def test_the_scenarios_grid_carries_the_crs():
    cfg = validate_config({"scenario": {"crs": UTM, "hub_lonlat": list(RD_HUB_LONLAT)}})
    g = settings_grid(cfg["scenario"])
    assert g.crs == UTM and g.with_cell(25).crs == UTM
    assert settings_grid({"extent": [0, 0, 10, 10], "cell_size_m": 5}).crs == "EPSG:28992"


def test_geotiff_carries_and_checks_the_crs(tmp_path):
    p = tmp_path / "a.tif"
    write_raster(p, np.ones(UGRID.shape), UGRID, units="persons per cell", description="t")
    arr, g, _ = read_raster(p)
    assert g == UGRID and g.crs == UTM
    assert read_raster(p, crs=UTM)[1] == UGRID
    with pytest.raises(ValueError, match=r"a.tif: expected a raster in the analysis CRS EPSG:28992, got EPSG:32631"):
        read_raster(p, crs="EPSG:28992")


def test_geotiff_in_a_geographic_crs_is_refused(tmp_path):
    import rasterio
    from affine import Affine

    p = tmp_path / "ll.tif"
    with rasterio.open(p, "w", driver="GTiff", height=2, width=2, count=1, dtype="float64", crs="EPSG:4326",
                       transform=Affine(0.01, 0, 4.3, 0, -0.01, 52.0)) as dst:
        dst.write(np.ones((1, 2, 2)))
    with pytest.raises(ValueError, match=r"ll.tif: 'EPSG:4326' .* geographic CRS"):
        read_raster(p)


def _chunk():
    n = 3
    z = np.zeros(UGRID.shape)
    return ChunkResult(flight_id=np.arange(n), weight=np.ones(n), duration_s=np.full(n, 60.0),
                       p_crash=np.full(n, 1e-5), n_runs=np.full(n, 60), n_outside=np.zeros(n, dtype=np.int64),
                       sum_pf=np.zeros(n), cgrf=np.zeros(n), cgrf_var=np.zeros(n), fn=np.zeros((n, 2)),
                       log1m_ir=z, sum_ir=z, runs_done=180, seconds=0.1)


def test_zarr_stores_carry_the_crs_and_a_store_in_another_crs_is_refused(tmp_path):
    p = tmp_path / "chunk_0.zarr"
    store.write_chunk(_chunk(), p, UGRID)
    assert len(list(store.iter_chunks([p], UGRID))) == 1
    rd = Grid(*UGRID.bounds, UGRID.cell, "EPSG:28992")
    with pytest.raises(ValueError, match=r"chunk_0.zarr: chunk CRS EPSG:32631 differs from the analysis CRS EPSG:28992"):
        list(store.iter_chunks([p], rd))
    ir = np.full(UGRID.shape, 1e-7)
    store.write_ir_dataset(ir, ir, UGRID, tmp_path / "ir.zarr", {"n_flights": 3})
    ref = dict(store.open_store(tmp_path / "ir.zarr")["spatial_ref"].attrs)
    assert PCRS.from_cf(ref).to_epsg() == 32631 and ref["crs"] == UTM


def test_geopackages_carry_the_crs(tmp_path):
    ir = np.zeros(UGRID.shape)
    ir[40:80, 40:80] = 2e-6
    gdf = indicators.contour_polygons(ir, np.ones(UGRID.shape), UGRID)
    assert gdf.crs.to_epsg() == 32631
    assert gdf.geometry.iloc[0].bounds == pytest.approx((593200.0, 5762200.0, 593400.0, 5762400.0))
    ps = PathSet(ratio="1:1", hub_xy=(593400.0, 5762200.0), dest_xy=np.array([[593500.0, 5762300.0]]),
                 path_id=np.array([0]), prefix_offsets=np.array([0, 1]), prefix_xy=np.array([[593400.0, 5762200.0]]),
                 length_m=np.array([141.4]), risk_integral=np.array([0.0]))
    paths = paths_to_geodataframe(ps, crs=UGRID.crs)
    write_paths_gpkg(paths, tmp_path / "p.gpkg")
    assert read_paths(tmp_path / "p.gpkg").crs.to_epsg() == 32631


def test_census_is_reprojected_into_the_analysis_crs_and_rasterised_there(tmp_path):
    rd = read_census(CBS_WIJK_2017, "AANT_INW")
    utm = read_census(CBS_WIJK_2017, "AANT_INW", crs=UTM)
    assert utm.crs.to_epsg() == 32631 and utm["population"].sum() == rd["population"].sum()
    # areas agree to the scale factors (k² = 0.99941 at Delft in UTM 31N, 0.99988 in RD)
    ratio = utm.geometry.area.sum() / rd.geometry.area.sum()
    assert 0.998 < ratio < 1.0
    # the rule function writes a population raster in UTM, conserving the in-extent total
    cfg = validate_config({"scenario": {"crs": UTM, "hub_lonlat": list(RD_HUB_LONLAT), "extent_margin_m": 0,
                                        "service_radius_m": 1000, "square_side_m": 2000},
                           "demand": {"he": {"service_radius_m": 1000}},
                           "census": {"source": "cbs_polygons", "path": str(CBS_WIJK_2017), "column": "AANT_INW"}})
    out = {"raster": tmp_path / "pop.tif", "summary": tmp_path / "pop.json"}
    rasterize_census({"census": str(CBS_WIJK_2017)}, out, census=cfg["census"], column="AANT_INW",
                     scenario=cfg["scenario"], he_radius_m=1000)
    pop, g, _ = read_raster(out["raster"], crs=UTM)
    assert g.crs == UTM and g.bounds == tuple(cfg["scenario"]["extent"])
    s = read_json(out["summary"])
    assert s["residents_on_grid"] == pytest.approx(pop.sum()) and s["grid"]["crs"] == UTM
    assert s["hub_xy"] == cfg["scenario"]["hub_xy"]


def test_figure_axes_name_the_crs(tmp_path, monkeypatch):
    seen = {}

    def keep(fig, path):
        seen["labels"] = [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes if ax.get_xlabel()]
        figures.plt.close(fig)

    monkeypatch.setattr(figures, "_save", keep)
    pop = np.ones(UGRID.shape)
    figures.population_map(pop, UGRID, (593400.0, 5762200.0), tmp_path / "m.png", label="t")
    assert seen["labels"] == [("x (km, EPSG:32631)", "y (km, EPSG:32631)")]


def test_synthetic_city_is_generated_around_the_hub_in_the_analysis_crs(tmp_path):
    import geopandas as gpd

    from uastpr.stages.inputs import generate_synthetic_census

    cfg = validate_config({"scenario": {"crs": UTM, "hub_lonlat": list(RD_HUB_LONLAT)}})
    sc = cfg["scenario"]
    out = {"census": tmp_path / "syn.gpkg"}
    generate_synthetic_census({}, out, seed=cfg["seed"], scenario=sc, synthetic=cfg["census"]["synthetic"])
    gdf = gpd.read_file(out["census"])
    assert gdf.crs.to_epsg() == 32631
    c = gdf.geometry.centroid
    near = np.hypot(c.x - sc["hub_xy"][0], c.y - sc["hub_xy"][1]) <= sc["service_radius_m"]
    assert gdf.loc[near, "aantal_inwoners"].sum() == pytest.approx(120838, rel=0.02)


def test_a_hub_outside_the_crs_area_of_use_names_the_zone_to_use():
    """Enschede (6.89 E) lies beyond UTM 31N's 0-6 E band: refused, pointing to the hub's own UTM
    zone; in UTM 32N (EPSG:32632) it validates."""
    sc = {"hub_xy": None, "hub_lonlat": [6.893, 52.221], "extent": None}
    with pytest.raises(ConfigError, match=r"outside the area of use of EPSG:32631.*the UTM zone of its longitude"):
        validate_config({"scenario": {**sc, "crs": UTM}})
    ok = validate_config({"scenario": {**sc, "crs": "EPSG:32632"}})["scenario"]
    assert ok["crs"] == "EPSG:32632" and 300_000 < ok["hub_xy"][0] < 400_000
