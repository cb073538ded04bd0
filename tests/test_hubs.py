"""Several hubs (operation.hubs): Blom destinations and He OD pairs flown from their nearest hub,
He paths planned from each hub, indicators over the union of the service discs; one hub given as
a list reproduces the one-hub demand, plans and indicators exactly."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import shapely
import yaml

from uastpr.config import ConfigError, validate_config
from uastpr.inputs.hubs import Hub
from uastpr.inputs.routes_in import RouteError, service_area_hubs
from uastpr.io import write_raster, write_table
from uastpr.physics.grid import Grid, hubs_array, nearest_hub
from uastpr.physics.profile import build_straight_profiles
from uastpr.planning.demand import he_destinations, residents_within, sample_blom_flights
from uastpr.planning.paths_io import read_paths
from uastpr.risk import indicators as ind
from uastpr.settings import heights, hubs_xy, ua_type
from uastpr.stages.plan import plan_he_paths

UA = [dict(name="small", mass_kg=2.7, payload_max_kg=1.0, range_km=15, cruise_speed_ms=12, ascent_speed_ms=7.5,
           descent_speed_ms=6, frontal_area_m2=0.1, planform_area_m2=1.1)]
GRID = Grid(0.0, 0.0, 4000.0, 3000.0, 10.0)
HUBS = [(1000.0, 1500.0), (3000.0, 1500.0)]
RADIUS = 800.0
PROFILE = {"hover_height_m": 50, "cruise_height_m": 120, "inbound_extra_height_m": 10}
TYPED = [ua_type(u) for u in UA]
HEIGHTS = heights(PROFILE)


@pytest.fixture(scope="module")
def population():
    yy, xx = np.mgrid[0:GRID.nrows, 0:GRID.ncols]
    pop = 0.05 + 0.2 * np.exp(-((xx - 150) ** 2 + (yy - 140) ** 2) / 2e3)  # a dense centre between the hubs
    pop[:, 300:] *= 2.0  # the east twice as populated
    return pop


@pytest.fixture(scope="module")
def wind():
    return pd.DataFrame({"u120_ms": np.linspace(-5, 5, 50), "v120_ms": np.linspace(3, -3, 50),
                         "speed120_ms": np.full(50, 5.0), "above_cutoff": False})


def _flights(population, wind, hubs, n=50_000):
    return sample_blom_flights(population, GRID, hubs, RADIUS, n, (0.2, 1.0), TYPED, wind, None, seed=11)


def test_one_hub_as_a_list_is_the_one_hub_demand(population, wind):
    one = _flights(population, wind, HUBS[0], n=5000)
    listed = _flights(population, wind, [HUBS[0]], n=5000)
    pd.testing.assert_frame_equal(one, listed, check_exact=True)
    assert (one["hub"] == 0).all() and (one["hub_x_m"] == HUBS[0][0]).all()
    a = he_destinations(population, GRID, HUBS[0], RADIUS, 200.0, 0.0)
    b = he_destinations(population, GRID, [HUBS[0]], RADIUS, 200.0, 0.0)
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_blom_destinations_are_flown_from_their_nearest_hub(population, wind):
    f = _flights(population, wind, HUBS)
    h = hubs_array(HUBS)
    d = np.hypot(f["dest_x_m"].to_numpy()[:, None] - h[:, 0], f["dest_y_m"].to_numpy()[:, None] - h[:, 1])
    np.testing.assert_array_equal(f["hub"].to_numpy(), np.argmin(d, axis=1))
    np.testing.assert_array_equal(f["distance_m"].to_numpy(), d.min(axis=1))
    np.testing.assert_array_equal(f[["hub_x_m", "hub_y_m"]].to_numpy(), h[f["hub"].to_numpy()])
    # within the radius of its hub, up to half a cell diagonal
    assert f["distance_m"].max() <= RADIUS + GRID.cell / np.sqrt(2)
    # the share of each hub is the share of the residents in its disc (binomial error)
    in_disc = [GRID.distance_from(*hub) <= RADIUS for hub in HUBS]
    share = population[in_disc[1]].sum() / (population[in_disc[0]].sum() + population[in_disc[1]].sum())
    p = float((f["hub"] == 1).mean())
    assert abs(p - share) < 4 * np.sqrt(share * (1 - share) / len(f))
    assert 0.3 < share < 0.7  # both hubs take a real share


def test_he_od_cells_are_partitioned_between_the_hubs(population):
    both = he_destinations(population, GRID, HUBS, RADIUS, 200.0, 0.0)
    one = he_destinations(population, GRID, HUBS[0], RADIUS, 200.0, 0.0)
    # the OD grid is centred on the first hub: its destinations are the first hub's, unchanged
    pd.testing.assert_frame_equal(both[both["hub"] == 0].drop(columns=["od_id", "hub"]).reset_index(drop=True),
                                  one.drop(columns=["od_id", "hub"]).reset_index(drop=True), check_exact=True)
    second = both[both["hub"] == 1]
    assert len(second) == len(one)  # the second disc is the same shape on the same grid
    # no destination holds a hub; each is within the radius of its (nearest) hub
    hub_idx, dist = nearest_hub(HUBS, both["dest_x_m"], both["dest_y_m"])
    np.testing.assert_array_equal(hub_idx, both["hub"].to_numpy())
    np.testing.assert_allclose(both["distance_m"], dist, rtol=1e-12)
    assert (both["distance_m"] > 0).all() and (both["distance_m"] <= RADIUS).all()
    assert list(both["od_id"]) == list(range(len(both)))
    assert set(second["dest_x_m"]) - {3000.0} and 3000.0 not in set(zip(second["dest_x_m"], second["dest_y_m"]))


def test_residents_and_the_service_area_are_the_union_of_discs(population):
    union = (GRID.distance_from(*HUBS[0]) <= RADIUS) | (GRID.distance_from(*HUBS[1]) <= RADIUS)
    assert residents_within(population, GRID, HUBS, RADIUS) == pytest.approx(population[union].sum(), rel=1e-12)
    ir = np.zeros(GRID.shape)
    ir[140:160, 90:110] = 5e-6
    ir[140:160, 290:310] = 5e-5
    table = pd.DataFrame({"weight": [1.0], "cgrf": [1e-7], "cgrf_var": [0.0], "duration_s": [600.0], "n_runs": [600],
                          "n_outside": [0], "fn_ge_1": [1e-7]})
    res = ind.compute(ir, table, population, GRID, HUBS, RADIUS)
    assert res["service_area_km2"] == pytest.approx(union.sum() * GRID.cell_area / 1e6)
    assert res["residents_in_service_area"] == pytest.approx(population[union].sum(), rel=1e-12)
    x, y = res["ir_max_xy"]
    assert res["ir_max_distance_from_hub_m"] == pytest.approx(np.hypot(x - HUBS[1][0], y - HUBS[1][1]), rel=1e-12)
    assert res["ir_max_distance_from_hub_m"] < 200  # to the second hub, not the first (2 km away)


def test_straight_profiles_fly_from_each_flights_hub():
    dx, dy = np.array([1200.0, 3300.0, 900.0]), np.array([1800.0, 1200.0, 1000.0])
    hubs = np.array([HUBS[0], HUBS[1], HUBS[0]])
    both = build_straight_profiles(hubs, dx, dy, np.full(3, 0.5), TYPED[0], HEIGHTS)
    for k in range(3):
        one = build_straight_profiles(hubs[k], dx[k:k + 1], dy[k:k + 1], np.full(1, 0.5), TYPED[0], HEIGHTS)
        assert both.duration[k] == one.duration[0]
        for t in (0.0, 30.0, one.duration[0] / 2, one.duration[0]):
            assert both.state_at(k, t) == one.state_at(0, t)
    with pytest.raises(ValueError, match=r"one \(x, y\) per flight, shape \(3, 2\)"):
        build_straight_profiles(hubs[:2], dx, dy, np.full(3, 0.5), TYPED[0], HEIGHTS)


def test_he_paths_are_planned_from_each_hub(population, tmp_path):
    od = he_destinations(population, GRID, HUBS, RADIUS, 400.0, 0.0)
    write_raster(tmp_path / "population.tif", population, GRID, units="persons per cell", description="test")
    write_table(od, tmp_path / "od.parquet")
    plan = {"ratios": ["0:1", "1:1"], "cell_m": 50.0, "simplify_tol_cells": 0.5, "max_cost_change": 0.01}
    plan_he_paths({"population": tmp_path / "population.tif", "od": tmp_path / "od.parquet"},
                  {"paths": tmp_path / "paths.gpkg", "summary": tmp_path / "summary.csv"}, hubs_xy=HUBS, plan=plan,
                  he_radius_m=RADIUS)
    for ratio in ("0:1", "1:1"):
        paths = read_paths(tmp_path / "paths.gpkg", ratio)
        assert list(paths["dest_id"]) == list(od["od_id"])
        for row, geom in zip(od.itertuples(), paths.geometry):
            xy = np.asarray(geom.coords)
            np.testing.assert_allclose(xy[0], HUBS[row.hub], atol=1e-9)
            np.testing.assert_allclose(xy[-1], (row.dest_x_m, row.dest_y_m), atol=1e-9)


def test_hubs_from_the_config():
    base = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "config.yaml").read_text())
    cfg = validate_config(base)
    assert hubs_xy(cfg) == [[84500.0, 446500.0]]
    wide = {**base["scenario"], "extent": [80500, 441000, 89000, 451000]}
    cfg = validate_config({**base, "scenario": wide, "operation": {"hubs": [{"name": "a", "xy": [84500, 446500]},
                                                                            {"name": "b", "lonlat": [4.37691, 51.98546]}]}})
    h = hubs_xy(cfg)
    assert h[0] == [84500.0, 446500.0] and h[1] == pytest.approx([85600, 444600], abs=1.0)
    with pytest.raises(ConfigError, match=r"operation.hubs\[0\]' \('a'\): give one of xy and lonlat"):
        validate_config({**base, "operation": {"hubs": [{"name": "a"}]}})
    with pytest.raises(ConfigError, match=r"hub names must be unique, 'a' repeats"):
        validate_config({**base, "operation": {"hubs": [{"name": "a", "xy": [84500, 446500]},
                                                        {"name": "a", "xy": [84000, 446000]}]}})
    with pytest.raises(ConfigError, match=r"hub 'far' at \[90000.0, 446500.0\] lies outside scenario.extent"):
        validate_config({**base, "operation": {"hubs": [{"name": "far", "xy": [90000, 446500]}]}})


def _areas(tmp_path, polys, name="areas.geojson"):
    """A service-area GeoJSON in the grid's CRS (GRID is in EPSG:28992) from (hub, polygon) pairs."""
    import geopandas as gpd

    p = tmp_path / name
    gpd.GeoDataFrame({"hub": [h for h, _ in polys]}, geometry=[g for _, g in polys], crs=GRID.crs).to_file(
        p, driver="GeoJSON", engine="pyogrio")
    return p


WEST = shapely.box(0, 1000, 1900, 2000)
EAST = shapely.box(2000, 500, 4000, 2500)
NAMED = [Hub("west", *HUBS[0]), Hub("east", *HUBS[1])]


def test_service_areas_replace_the_discs(population, wind, tmp_path):
    sh = service_area_hubs(_areas(tmp_path, [("west", WEST), ("east", EAST)]), GRID, NAMED)
    assert sh.dtype == np.int8 and set(np.unique(sh)) == {-1, 0, 1}
    x, y = GRID.x_centres()[None, :] + 0 * GRID.y_centres()[:, None], GRID.y_centres()[:, None] + 0 * GRID.x_centres()
    np.testing.assert_array_equal(sh == 0, (x < 1900) & (y > 1000) & (y < 2000))
    np.testing.assert_array_equal(sh == 1, (x > 2000) & (y > 500) & (y < 2500))
    f = sample_blom_flights(population, GRID, HUBS, RADIUS, 200_000, (0.2, 1.0), TYPED, wind, None, seed=11,
                            service_hub=sh)
    r, c = GRID.rowcol(f["dest_x_m"], f["dest_y_m"])
    cell_hub = sh[r, c]
    # every destination in an area (the drawn cell's centre is; the point within half a cell of it)
    np.testing.assert_array_equal(f["hub"].to_numpy()[cell_hub >= 0], cell_hub[cell_hub >= 0])
    assert (cell_hub >= 0).mean() > 0.99
    np.testing.assert_allclose(f["distance_m"], np.hypot(f["dest_x_m"] - f["hub_x_m"], f["dest_y_m"] - f["hub_y_m"]))
    assert f["distance_m"].max() > RADIUS  # the areas reach beyond the discs
    share = population[sh == 1].sum() / population[sh >= 0].sum()
    assert abs((f["hub"] == 1).mean() - share) < 4 * np.sqrt(share * (1 - share) / len(f))
    assert residents_within(population, GRID, HUBS, RADIUS, sh) == pytest.approx(population[sh >= 0].sum())
    od = he_destinations(population, GRID, HUBS, RADIUS, 200.0, 0.0, service_hub=sh)
    rr, cc = GRID.rowcol(od["dest_x_m"], od["dest_y_m"])
    np.testing.assert_array_equal(od["hub"].to_numpy(), sh[rr, cc])
    assert (od["hub"] >= 0).all()


def test_bad_service_areas_are_refused_naming_the_feature(tmp_path):
    with pytest.raises(RouteError, match=r"feature 1: field 'hub' is 'north'; expected one of \['east', 'west'\]"):
        service_area_hubs(_areas(tmp_path, [("west", WEST), ("north", EAST)], "a.geojson"), GRID, NAMED)
    with pytest.raises(RouteError, match=r"feature 1: overlaps an earlier service area at the cell centred on"):
        service_area_hubs(_areas(tmp_path, [("west", WEST), ("east", shapely.box(1800, 1000, 4000, 2000))],
                                 "b.geojson"), GRID, NAMED)
    with pytest.raises(RouteError, match=r"feature 0: geometry is a LineString; expected a Polygon"):
        service_area_hubs(_areas(tmp_path, [("west", shapely.LineString([(0, 0), (10, 10)]))], "c.geojson"),
                          GRID, NAMED)
    with pytest.raises(RouteError, match=r"feature 0: the service area holds no cell centre"):
        service_area_hubs(_areas(tmp_path, [("west", shapely.box(1, 1, 3, 3))], "d.geojson"), GRID, NAMED)


def test_the_service_area_stage_writes_the_grid_and_the_reduction_uses_it(population, tmp_path):
    from uastpr.io import read_raster, read_service_areas
    from uastpr.stages.inputs import rasterize_service_areas

    write_raster(tmp_path / "population.tif", population, GRID, units="persons per cell", description="test")
    cfg = {"scenario": {"crs": GRID.crs, "hub_xy": list(HUBS[0])},
           "operation": {"hubs": [{"name": "west", "xy": list(HUBS[0])}, {"name": "east", "xy": list(HUBS[1])}],
                         "service_areas": {"path": "x", "layer": None, "hub_field": "hub"}}}
    areas = _areas(tmp_path, [("west", WEST), ("east", EAST)])
    rasterize_service_areas({"areas": areas, "population": tmp_path / "population.tif"},
                            {"raster": tmp_path / "sa.tif"}, cfg=cfg)
    sh = read_service_areas({"service_areas": tmp_path / "sa.tif"}, GRID)
    np.testing.assert_array_equal(sh, service_area_hubs(areas, GRID, NAMED))
    assert read_service_areas({}, GRID) is None
    other = Grid(0.0, 0.0, 4000.0, 3000.0, 20.0)
    with pytest.raises(ValueError, match=r"sa.tif: the service areas are on grid"):
        read_service_areas({"service_areas": tmp_path / "sa.tif"}, other)
    table = pd.DataFrame({"weight": [1.0], "cgrf": [1e-7], "cgrf_var": [0.0], "duration_s": [600.0], "n_runs": [600],
                          "n_outside": [0], "fn_ge_1": [1e-7]})
    res = ind.compute(np.zeros(GRID.shape), table, population, GRID, HUBS, RADIUS, service_area=sh >= 0)
    assert res["service_area_km2"] == pytest.approx((1.9 * 1.0) + (2.0 * 2.0), rel=1e-9)
    assert res["residents_in_service_area"] == pytest.approx(population[sh >= 0].sum(), rel=1e-12)
    assert read_raster(tmp_path / "sa.tif")[2]["hubs"] == "west,east"


def test_the_demand_stages_fly_from_several_hubs(population, wind, tmp_path):
    from uastpr.io import read_json
    from uastpr.stages.demand import build_he_destinations, sample_blom_demand

    write_raster(tmp_path / "population.tif", population, GRID, units="persons per cell", description="test")
    write_table(wind.assign(speed10_ms=3.0, dd_deg=0.0), tmp_path / "wind.parquet")
    blom = {"n_flights": None, "parcels_per_person_per_year": 10.0, "payload_min_kg": 0.2, "payload_max_kg": 1.0}
    out = {"flights": tmp_path / "flights.parquet", "summary": tmp_path / "blom.json"}
    sample_blom_demand({"population": tmp_path / "population.tif", "wind": tmp_path / "wind.parquet"}, out, seed=5,
                       hubs_xy=[list(h) for h in HUBS], service_radius_m=RADIUS, blom=blom, ua_types=UA, cutoff_ms=10.0)
    summary = read_json(out["summary"])
    union = (GRID.distance_from(*HUBS[0]) <= RADIUS) | (GRID.distance_from(*HUBS[1]) <= RADIUS)
    assert summary["residents_within_radius"] == pytest.approx(population[union].sum(), rel=1e-12)
    assert summary["n_flights"] == round(10.0 * population[union].sum())
    assert sum(summary["flights_by_hub"]) == summary["n_flights"] and min(summary["flights_by_hub"]) > 0
    he = {"service_radius_m": RADIUS, "od_cell_m": 200.0, "density_threshold_per_km2": 0.0,
          "packages_per_person_per_year": 1.0}
    out = {"od": tmp_path / "od.parquet", "summary": tmp_path / "he.json"}
    build_he_destinations({"population": tmp_path / "population.tif"}, out, hubs_xy=[list(h) for h in HUBS], he=he)
    s = read_json(out["summary"])
    assert s["destinations_by_hub"] == [int(v) for v in pd.read_parquet(out["od"])["hub"].value_counts().sort_index()]
    assert min(s["destinations_by_hub"]) > 0


def test_every_hubs_discs_must_fit_the_extent():
    base = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "config.yaml").read_text())
    with pytest.raises(ConfigError, match=r"'demand.he.service_radius_m': 3100 m around hub 'south' at \[85600.0, "
                                          r"443000.0\] reaches outside scenario.extent"):
        validate_config({**base, "operation": {"hubs": [{"name": "c", "xy": [84500, 446500]},
                                                        {"name": "south", "xy": [85600, 443000]}]}})
