"""SORA 2.5 iGRC: Table 2 cell by cell, band edges, the UA column, the footprint density on a
synthetic raster with a known answer, the simulated ground-risk buffer against a closed form,
and the bad-input errors."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import shapely
from scipy.stats import norm

from uastpr.config import ConfigError, validate_config
from uastpr.physics.grid import Grid
from uastpr.physics.ua import FlightHeights, UAType
from uastpr.risk.simulate import ModelParams
from uastpr.settings import ua_types
from uastpr.studies import sora

#: The iGRC table of the issue, transcribed separately from uastpr.studies.sora.IGRC_TABLE.
ISSUE_TABLE = """
controlled ground area | 1 | 1 | 2 | 3 | 3
< 5      | 2 | 3 | 4 | 5 | 6
< 50     | 3 | 4 | 5 | 6 | 7
< 500    | 4 | 5 | 6 | 7 | 8
< 5,000  | 5 | 6 | 7 | 8 | 9
< 50,000 | 6 | 7 | 8 | 9 | 10
> 50,000 | 7 | 8 | not in SORA | not in SORA | not in SORA
"""
#: A density inside each row's band (persons/km²), for the lookup.
ROW_DENSITY = {"< 5": 1.0, "< 50": 20.0, "< 500": 200.0, "< 5,000": 2000.0, "< 50,000": 20000.0, "> 50,000": 1e5}
#: A UA inside each column (dimension m, speed m/s).
COLUMN_UA = [(0.5, 10.0), (2.0, 30.0), (5.0, 60.0), (15.0, 100.0), (30.0, 150.0)]


def _issue_cells():
    for line in ISSUE_TABLE.strip().splitlines():
        label, *cells = (c.strip() for c in line.split("|"))
        for j, c in enumerate(cells):
            yield label, j, (int(c) if c.isdigit() else c)


@pytest.mark.parametrize(("row", "col", "expected"), list(_issue_cells()))
def test_table_matches_the_issue_cell_by_cell(row, col, expected):
    assert sora.IGRC_TABLE[row][col] == expected
    dim, speed = COLUMN_UA[col]
    column = sora.ua_column(dim, speed)
    assert column == col
    if row == sora.CONTROLLED:
        assert sora.igrc(1e6, column, controlled=True) == expected
    else:
        assert sora.igrc(ROW_DENSITY[row], column) == expected


def test_table_shape_and_not_in_sora_cells():
    assert len(sora.IGRC_TABLE) == 7 and all(len(c) == 5 for c in sora.IGRC_TABLE.values())
    outside = [(r, j) for r, cells in sora.IGRC_TABLE.items() for j, c in enumerate(cells) if c == sora.NOT_IN_SORA]
    assert outside == [("> 50,000", 2), ("> 50,000", 3), ("> 50,000", 4)]
    # every row grows by one class per column step or stays, and every column by one per band
    for cells in list(sora.IGRC_TABLE.values())[1:-1]:
        assert np.all(np.diff(cells) == 1)


@pytest.mark.parametrize(("density", "band"), [
    (0.0, "< 5"), (4.999, "< 5"), (5.0, "< 50"), (49.99, "< 50"), (50.0, "< 500"), (500.0, "< 5,000"),
    (4999.9, "< 5,000"), (5000.0, "< 50,000"), (49999.0, "< 50,000"), (50000.0, "> 50,000"), (2e5, "> 50,000")])
def test_band_edges_follow_the_strict_less_than_of_table_2(density, band):
    assert sora.density_band(density) == band


def test_band_refuses_a_negative_density_and_controlled_overrides():
    with pytest.raises(ValueError, match="population density must be >= 0"):
        sora.density_band(-1.0)
    assert sora.density_band(1e5, controlled=True) == sora.CONTROLLED


@pytest.mark.parametrize(("dim", "speed", "col"), [
    (1.0, 25.0, 0),        # both limits inclusive
    (1.01, 10.0, 1),       # the dimension decides
    (0.5, 25.1, 1),        # the speed decides
    (2.0, 100.0, 3),       # speed worse than dimension: the worse column
    (25.0, 20.0, 4),       # dimension worse than speed
    (1.48, 15.0, 1),       # the shipped 'small' type
    (40.0, 200.0, 4),
])
def test_column_is_the_worse_of_dimension_and_speed(dim, speed, col):
    assert sora.ua_column(dim, speed) == col
    assert sora.UA_COLUMN_LABELS[col] == "{:g} m / {:g} m/s".format(*sora.UA_COLUMNS[col])


def test_beyond_the_table_is_not_in_sora():
    assert sora.ua_column(41.0, 10.0) is None and sora.ua_column(1.0, 201.0) is None
    assert sora.igrc(1.0, None) == sora.NOT_IN_SORA
    assert sora.igrc(1e5, sora.ua_column(5.0, 60.0)) == sora.NOT_IN_SORA


def test_small_ua_note_and_density_cell_by_height():
    assert sora.is_small_ua(0.249, 25.0) and not sora.is_small_ua(0.26, 10.0) and not sora.is_small_ua(0.2, 26.0)
    assert sora.is_small_ua(0.25, 25.0)  # the note's limits are inclusive: at most 250 g and 25 m/s
    assert sora.igrc(1e5, 4, small_ua=True) == 1
    assert sora.density_cell_m(130.0) == 200.0          # 130 m = 427 ft
    assert sora.density_cell_m(152.4) == 200.0          # exactly 500 ft
    assert sora.density_cell_m(153.0) == 400.0
    assert sora.density_cell_m(3000.0) == 4000.0          # 9,843 ft
    assert sora.density_cell_m(5000.0) == 5000.0          # 16,404 ft
    assert sora.one_to_one_buffer(130.0, 1.48) == pytest.approx(130.74)


# ----------------------------------------------------------------------------- density

GRID = Grid(0.0, 0.0, 2000.0, 2000.0, 5.0)


def _raster():
    """0.1 persons per 5 m cell (4,000 persons/km²), and one 200 m block of 1 person per cell
    (40,000 persons/km²) at x 800-1000, y 1000-1200 (rows 160-199, columns 160-199)."""
    pop = np.full(GRID.shape, 0.1)
    pop[160:200, 160:200] = 1.0
    return pop


def test_footprint_density_takes_the_highest_touched_cell():
    pop = _raster()
    near = shapely.box(1100.0, 1050.0, 1300.0, 1150.0).buffer(0.0)   # touches no hot cell yet
    far = sora.footprint_density(pop, GRID, near, 200.0)
    assert far["max_per_km2"] == pytest.approx(4000.0)
    over = sora.footprint_density(pop, GRID, shapely.box(990.0, 1050.0, 1300.0, 1150.0), 200.0)
    assert over["max_per_km2"] == pytest.approx(40000.0)              # 1,600 persons in 0.04 km²
    # the footprint's own mean: cells whose centre lies inside, over its area
    box = shapely.box(800.0, 1000.0, 1200.0, 1200.0)                 # half hot block, half background
    d = sora.footprint_density(pop, GRID, box, 200.0)
    assert d["persons"] == pytest.approx(1600.0 + 160.0)
    assert d["mean_per_km2"] == pytest.approx((1600.0 + 160.0) / 0.08)
    assert d["area_km2"] == pytest.approx(0.08) and d["max_per_km2"] == pytest.approx(40000.0)
    # a 5 m cell grid gives the raster's own highest cell (1 person / 25 m²)
    assert sora.footprint_density(pop, GRID, box, 5.0)["max_per_km2"] == pytest.approx(40000.0)
    # coarser cells average the hot block away
    assert sora.footprint_density(pop, GRID, box, 400.0)["max_per_km2"] == pytest.approx((1600 + 4800 * 0.1) / 0.16)


def test_footprint_buffers_a_route_and_sees_the_block():
    route = shapely.LineString([(200.0, 1100.0), (700.0, 1100.0)])   # ends 100 m west of the hot block
    pop = _raster()
    small = sora.assess_footprint(route, pop, GRID, column=1, half_width_m=10.0, buffer_m=50.0, cell_m=200.0)
    assert small["footprint"].area == pytest.approx(500 * 120 + np.pi * 60 ** 2, rel=1e-3)
    assert small["max_per_km2"] == pytest.approx(4000.0) and small["band"] == "< 5,000" and small["igrc"] == 6
    wide = sora.assess_footprint(route, pop, GRID, column=1, half_width_m=10.0, buffer_m=95.0, cell_m=200.0)
    assert wide["max_per_km2"] == pytest.approx(40000.0) and wide["igrc"] == 7
    low = np.full(GRID.shape, 0.001)                                 # 40 persons/km²
    assert sora.assess_footprint(route, low, GRID, column=1, half_width_m=10.0, buffer_m=50.0,
                                 cell_m=200.0)["igrc"] == 4


def test_footprint_density_refuses_bad_cells_and_footprints_off_the_raster():
    pop = _raster()
    with pytest.raises(ValueError, match="not a multiple of the raster cell"):
        sora.footprint_density(pop, GRID, shapely.box(0, 0, 100, 100), 7.0)
    with pytest.raises(ValueError, match="reaches outside the population raster"):
        sora.footprint_density(pop, GRID, shapely.Point(1950.0, 1000.0).buffer(100.0), 200.0)


# ----------------------------------------------------------------------------- buffer


def test_quantile_interval_covers_a_known_quantile():
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(200):
        q = sora.quantile_interval(rng.exponential(size=2000), 0.99)
        hits += q["ci95_lo"] <= np.log(100.0) <= q["ci95_hi"]
        assert q["ci95_lo"] <= q["estimate"] <= q["ci95_hi"]
    assert 0.9 <= hits / 200 <= 1.0



def test_quantile_estimate_is_the_ceil_order_statistic():
    """The share quantile of n values is X_(ceil(share n)) (1-based): of 1 … 100 the 0.9 quantile
    is 90, the 0.905 quantile 91; of 1 … 10 the 0.95 quantile is the largest, 10."""
    v = np.random.default_rng(5).permutation(np.arange(1.0, 101.0))
    assert sora.quantile_interval(v, 0.9)["estimate"] == 90.0
    assert sora.quantile_interval(v, 0.905)["estimate"] == 91.0
    assert sora.quantile_interval(np.arange(1.0, 11.0), 0.95)["estimate"] == 10.0


def test_quantile_interval_ranks_are_scipy_stats_binom_ppf():
    """The interval's ranks come from scipy.special's binomial quantile (to spare a job the import
    of scipy.stats): the same numbers as scipy.stats.binom.ppf over sizes, shares and levels."""
    from scipy.special._ufuncs import _binom_ppf
    from scipy.stats import binom

    for n in (2, 3, 10, 57, 100, 1000, 12345):
        for share in (0.01, 0.05, 0.5, 0.9, 0.95, 0.99):
            for q in (0.025, 0.5, 0.975):
                assert _binom_ppf(q, n, share) == binom.ppf(q, n, share), (n, share, q)

def _params(**kw) -> ModelParams:
    p = ModelParams(failure_rate_per_h=3.42e-4, runs_per_second=1.0, runs_per_flight=None, nav_sigma_h_m=3.68,
                    nav_sigma_v_m=7.65, vel_sigma_h_ms=2.0, vel_sigma_v_ms=2.0, cd_mean=0.7, cd_sd=0.2, cd_min=0.05,
                    gravity_ms2=9.81, air_density_kgm3=1.225, fatality_a_j=101.6, fatality_b=0.538,
                    shelter_probability=0.9, shear_exponent=0.27)
    return dataclasses.replace(p, **kw)


SMALL = UAType(name="small", mass_kg=2.7, payload_max_kg=1.0, range_km=15, cruise_speed_ms=12, ascent_speed_ms=7.5,
               descent_speed_ms=6, frontal_area_m2=0.1, planform_area_m2=1.1, characteristic_dimension_m=1.48,
               max_speed_ms=15)
PROFILE = FlightHeights(hover_height_m=50.0, cruise_height_m=120.0, inbound_extra_height_m=10.0)


def test_buffer_in_calm_wind_without_velocity_error_is_the_navigation_error_quantile():
    """Calm wind, no velocity error: the throw is along the track, so an impact's distance from
    a long straight track is the cross-track navigation error |N(0, σ_H²)| (the few runs past
    the track's ends aside), whose 0.99 quantile is σ_H Φ⁻¹(0.995)."""
    grid = Grid(0.0, 0.0, 1000.0, 1000.0, 50.0)
    params = _params(vel_sigma_h_ms=0.0, vel_sigma_v_ms=0.0)
    got = sora.simulated_buffer(SMALL, PROFILE, params, 11, (500.0, 500.0), np.zeros((1, 2)), grid, payload_kg=0.5,
                                share=0.99, n_runs=20000, n_headings=4, length_m=20000.0)
    expect = 3.68 * norm.ppf(0.995)
    assert got["n_runs"] == 20000
    assert got["ci95_lo"] <= expect <= got["ci95_hi"]
    assert got["ci95_hi"] - got["ci95_lo"] < 0.1 * expect
    # doubling the navigation error doubles the buffer
    wide = sora.simulated_buffer(SMALL, PROFILE, dataclasses.replace(params, nav_sigma_h_m=7.36), 11, (500.0, 500.0),
                                 np.zeros((1, 2)), grid, payload_kg=0.5, share=0.99, n_runs=20000, n_headings=4,
                                 length_m=20000.0)
    assert wide["buffer_m"] == pytest.approx(2 * got["buffer_m"], rel=0.05)


def test_buffer_grows_with_wind_and_repeats_for_a_seed():
    grid = Grid(0.0, 0.0, 1000.0, 1000.0, 50.0)
    calm = sora.simulated_buffer(SMALL, PROFILE, _params(), 5, (500.0, 500.0), np.zeros((1, 2)), grid,
                                 payload_kg=0.5, share=0.99, n_runs=4000, n_headings=4, length_m=1500.0)
    windy = sora.simulated_buffer(SMALL, PROFILE, _params(), 5, (500.0, 500.0), np.array([[8.0, 0.0], [0.0, -8.0]]),
                                  grid, payload_kg=0.5, share=0.99, n_runs=4000, n_headings=4, length_m=1500.0)
    again = sora.simulated_buffer(SMALL, PROFILE, _params(), 5, (500.0, 500.0), np.array([[8.0, 0.0], [0.0, -8.0]]),
                                  grid, payload_kg=0.5, share=0.99, n_runs=4000, n_headings=4, length_m=1500.0)
    assert windy["ci95_lo"] > calm["ci95_hi"]
    assert windy == again


def test_meets_target_three_ways():
    assert sora.meets_target(1e-7, 9e-7) == "yes"
    assert sora.meets_target(1.1e-6, 2e-6) == "no"
    assert sora.meets_target(9e-7, 1.1e-6) == "undecided"


# ----------------------------------------------------------------------------- bad input


def test_ua_type_without_the_sora_keys_names_the_type_and_key():
    heavy = dataclasses.replace(SMALL, name="heavy", max_speed_ms=None)
    with pytest.raises(ValueError, match=r"UA type 'heavy': missing key 'max_speed_ms' \(m/s\)"):
        sora.ua_values(heavy)
    with pytest.raises(ValueError, match=r"'characteristic_dimension_m' must be a positive"):
        sora.ua_values(dataclasses.replace(SMALL, characteristic_dimension_m=0))


def test_config_refuses_a_ua_type_without_the_sora_keys():
    cfg = validate_config({})
    assert [(u.characteristic_dimension_m, u.max_speed_ms) for u in ua_types(cfg)] == [(1.48, 15), (2.79, 20)]
    extra = copy.deepcopy(cfg["ua_types"][1])
    extra.update(name="heavy", mass_kg=9.0, payload_max_kg=5.0)
    del extra["characteristic_dimension_m"]
    with pytest.raises(ConfigError, match=r"ua_types\[2\]' \(UA type 'heavy'\): missing 'characteristic_dimension_m'"):
        validate_config({"ua_types": cfg["ua_types"] + [extra]})
    with pytest.raises(ConfigError, match="sora.density_cell_m"):
        validate_config({"sora": {"density_cell_m": 202}})


# ----------------------------------------------------------------------------- the rule functions

HUB = (84500.0, 446500.0)
#: 4 km square around the hub, 5 m cells; 0.01 persons per cell (400 persons/km²) and one
#: 200 m block of 0.5 persons per cell (20,000 persons/km²) at x 85500-85700, y 446500-446700 (aligned with the 200 m cells).
STAGE_GRID = Grid(82500.0, 444500.0, 86500.0, 448500.0, 5.0, "EPSG:28992")
HOT = (85500.0, 446500.0, 85700.0, 446700.0)


def _stage_inputs(tmp_path):
    import geopandas as gpd
    import pandas as pd

    from uastpr.io import write_raster
    from uastpr.physics import profile

    pop = np.full(STAGE_GRID.shape, 0.01)
    r0, c0 = int((STAGE_GRID.ymax - HOT[3]) / 5), int((HOT[0] - STAGE_GRID.xmin) / 5)
    pop[r0:r0 + 40, c0:c0 + 40] = 0.5
    write_raster(tmp_path / "population.tif", pop, STAGE_GRID, units="persons_per_cell", description="residents")
    # an east route over the hot block, a west one away from it (the hub's cells are background)
    lines = [np.array([HUB, (86000.0, 446500.0)]), np.array([HUB, (83300.0, 447000.0)])]
    gpd.GeoDataFrame({"dest_id": [1, 2], "ratio": "1:1",
                      "length_m": [float(np.hypot(*np.diff(pl, axis=0)[0])) for pl in lines]},
                     geometry=[shapely.LineString(pl) for pl in lines], crs="EPSG:28992").to_file(
        tmp_path / "paths.gpkg", layer="paths", driver="GPKG", engine="pyogrio")
    prof = profile.build_profiles(lines, np.full(2, 1.0), SMALL, PROFILE)
    cgrf = np.array([3e-7, 2e-8])                           # per flight: CGRfh about 4e-6 and 2e-7
    pd.DataFrame({"flight_id": [1, 2], "weight": [100.0, 50.0], "duration_s": prof.duration, "n_runs": [500, 500],
                  "cgrf": cgrf, "cgrf_var": (0.01 * cgrf) ** 2, "ua_name": ["small", "small"]}).to_parquet(
        tmp_path / "path_risk.parquet")
    pd.DataFrame({"speed10_ms": [3.0, 5.0, 20.0], "dd_grid_deg": [270.0, 90.0, 0.0]}).to_parquet(tmp_path / "wind.parquet")
    return {k: str(tmp_path / f) for k, f in (("population", "population.tif"), ("paths", "paths.gpkg"),
                                              ("table", "path_risk.parquet"), ("wind", "wind.parquet"))}


def test_assess_he_sora_writes_the_table_and_the_footprints(tmp_path):
    import json

    import pandas as pd

    from uastpr.config import config_subset
    from uastpr.outputs.kml import kml_errors
    from uastpr.stages.keys import SORA_KEYS
    from uastpr.stages.sora import SORA_COLUMNS, assess_he_sora
    from uastpr.studies.sora import VOLUMES

    cfg = config_subset(validate_config({"sora": {"buffer_runs": 2000, "buffer_headings": 4}}), SORA_KEYS)
    out = {"csv": str(tmp_path / "sora.csv"), "footprints": str(tmp_path / "sora_footprints.geojson"),
           "volumes_geojson": str(tmp_path / "sora_volumes.geojson"), "volumes_kml": str(tmp_path / "sora_volumes.kml")}
    assess_he_sora(_stage_inputs(tmp_path), out, cfg=cfg, ratio="1-1")
    df = pd.read_csv(out["csv"], dtype={"igrc": str, "igrc_one_to_one": str, "igrc_buffer_sim_ci95_hi": str})
    assert tuple(df.columns) == SORA_COLUMNS
    assert list(df["route_id"]) == ["r1-1_d1", "r1-1_d2"]
    east, west = df.iloc[0], df.iloc[1]
    assert east["footprint_density_max_per_km2"] == pytest.approx(20000.0)       # 0.5 persons / 25 m²
    assert west["footprint_density_max_per_km2"] == pytest.approx(400.0)
    assert (east["density_band"], east["igrc"]) == ("< 50,000", "7")            # 3 m / 35 m/s column
    assert (west["density_band"], west["igrc"]) == ("< 500", "5")
    assert set(df["ua_column"]) == {"3 m / 35 m/s"} and set(df["density_cell_m"]) == {200.0}
    assert np.allclose(df["buffer_one_to_one_m"], 130.74)
    assert 0 < east["buffer_sim_ci95_lo_m"] <= east["buffer_used_m"] <= east["buffer_sim_ci95_hi_m"] < 130
    # the footprint's mean: the background plus the hot block's share of the route's buffered strip
    assert east["footprint_density_mean_per_km2"] > west["footprint_density_mean_per_km2"] == pytest.approx(400.0, rel=0.01)
    assert list(df["meets_1e-6_per_fh"]) == ["no", "yes"]
    assert np.allclose(df["cgrfh_ci95_hi"] / df["cgrfh"], 1 + 1.96 * 0.01, rtol=1e-5)   # the routes' own interval
    fc = json.loads((tmp_path / "sora_footprints.geojson").read_text())
    props = [f["properties"] for f in fc["features"]]
    assert [(p["route"], p["igrc"]) for p in props] == [("r1-1_d1", 7), ("r1-1_d2", 5)]
    assert props[0]["density"] == pytest.approx(20000.0)
    lon, lat = np.array(fc["features"][0]["geometry"]["coordinates"][0]).T
    assert 4.3 < lon.min() < lon.max() < 4.4 and 51.9 < lat.min() < lat.max() < 52.1
    # the SORA volumes: three per route, the ground-risk buffer the iGRC footprint itself
    vol = json.loads((tmp_path / "sora_volumes.geojson").read_text())
    vprops = [f["properties"] for f in vol["features"]]
    assert [(p["route"], p["volume"]) for p in vprops] == [(r, v) for r in ("r1-1_d1", "r1-1_d2") for v in VOLUMES]
    assert [p["half_width_m"] for p in vprops[:2]] == [7.0, 11.0]
    assert vprops[2]["half_width_m"] == pytest.approx(11.0 + east["buffer_used_m"], abs=1e-3)
    assert [(p["floor_m_agl"], p["ceiling_m_agl"]) for p in vprops[:3]] == [(0.0, 130.0), (0.0, 145.0), (0.0, 0.0)]
    assert vol["features"][2]["geometry"]["coordinates"] == fc["features"][0]["geometry"]["coordinates"]
    assert kml_errors((tmp_path / "sora_volumes.kml").read_bytes()) == []


def test_a_compared_footprint_leaving_the_raster_is_marked_not_fatal():
    import shapely

    from uastpr.physics.grid import Grid
    from uastpr.stages.sora import OUTSIDE_RASTER, _compared

    grid = Grid(0.0, 0.0, 1000.0, 1000.0, 5.0)
    pop = np.full(grid.shape, 1.0)
    line = shapely.LineString([(500, 500), (500, 900)])
    kw = {"column": 1, "half_width_m": 11.0, "cell_m": 200.0, "controlled": False, "small_ua": False}
    assert _compared(line, pop, grid, 40.0, kw)["igrc"] != OUTSIDE_RASTER
    assert _compared(line, pop, grid, 130.0, kw)["igrc"] == OUTSIDE_RASTER
