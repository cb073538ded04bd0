"""The operator's own network (uastpr.stages.operation): a route file simulated as He's shared
paths are, each route's runs its own, the routes out; the worked example validates; a bad route
stops the configuration, naming the file, the feature and the field."""

from __future__ import annotations

import json
from pathlib import Path

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
import shapely
import yaml

from uastpr import CRS
from uastpr.config import ConfigError, config_subset, validate_config
from uastpr.inputs.routes_in import ROUTE_TABLE_COLUMNS, read_operation_routes
from uastpr.io import write_raster, write_table
from uastpr.outputs import routes_io
from uastpr.outputs.intents import intent_errors
from uastpr.physics.grid import Grid
from uastpr.risk import store
from uastpr.schema import merge_config
from uastpr.settings import route_source
from uastpr.stages.keys import HE_SIM_KEYS, OPERATION_KEYS
from uastpr.stages.operation import export_operation_routes, simulate_operation
from uastpr.stages.simulate import simulate_he_ratio

REPO = Path(__file__).resolve().parents[1]
GRID = Grid(0.0, 0.0, 2000.0, 2000.0, 5.0)
HUB = [1000.0, 1000.0]
DEST = np.array([[1600.0, 1300.0], [700.0, 400.0], [1200.0, 1700.0]])
IDS = [10, 11, 12]
FLIGHTS = [500.0, 800.0, 200.0]


def _routes_gpkg(path, rows, legs="round_trip"):
    """A routes GeoPackage as ingest_routes writes it; rows: (index into DEST, flight id, cruise height)."""
    lines = [shapely.LineString([HUB, list(DEST[i])]) for i, _, _ in rows]
    table = pd.DataFrame({"route": [f"r{fid}" for _, fid, _ in rows], "flight_id": [fid for _, fid, _ in rows],
                          "flights_per_year": [FLIGHTS[i] for i, _, _ in rows], "ua_type": "small",
                          "cruise_height_m": [h for _, _, h in rows], "payload_kg": 1.0, "hub": "hub",
                          "legs": legs, "length_m": [g.length for g in lines], "source": "test"})
    gpd.GeoDataFrame(table[list(ROUTE_TABLE_COLUMNS)], geometry=lines, crs=CRS).to_file(
        path, layer="routes", driver="GPKG", engine="pyogrio")
    return path


@pytest.fixture(scope="module")
def city(tmp_path_factory):
    d = tmp_path_factory.mktemp("operation")
    pop = np.full(GRID.shape, 0.1)
    pop[100:200, 250:300] = 2.0
    write_raster(d / "population.tif", pop, GRID, units="persons per cell", description="test")
    t = np.arange(40)
    write_table(pd.DataFrame({"speed10_ms": 2.0 + 0.1 * t, "dd_deg": 9.0 * t, "dd_grid_deg": 9.0 * t}),
                d / "wind.parquet")
    cfg = validate_config({"simulation": {"he_runs_per_second": 2}})
    return d, cfg


def _simulate(d, cfg, name, rows, legs="round_trip"):
    inputs = {"routes": _routes_gpkg(d / f"{name}.gpkg", rows, legs), "population": d / "population.tif",
              "wind": d / "wind.parquet"}
    simulate_operation(inputs, {"store": d / f"{name}.zarr"}, cfg=config_subset(cfg, OPERATION_KEYS))
    return store.open_store(d / f"{name}.zarr")


def test_routes_equal_to_he_paths_reproduce_the_he_simulation_bit_for_bit(city):
    d, cfg = city
    lines = [shapely.LineString([HUB, list(p)]) for p in DEST]
    gpd.GeoDataFrame({"dest_id": IDS, "ratio": "1:1", "length_m": [g.length for g in lines], "risk_integral": 0.0,
                      "n_waypoints": 2}, geometry=lines, crs=CRS).to_file(d / "paths.gpkg", layer="paths",
                                                                           driver="GPKG", engine="pyogrio")
    write_table(pd.DataFrame({"od_id": IDS, "dest_x_m": DEST[:, 0], "dest_y_m": DEST[:, 1],
                              "population": 1.0, "flights_per_year": FLIGHTS}), d / "od.parquet")
    simulate_he_ratio({"paths": d / "paths.gpkg", "od": d / "od.parquet", "population": d / "population.tif",
                       "wind": d / "wind.parquet"}, {"store": d / "he.zarr"}, cfg=config_subset(cfg, HE_SIM_KEYS),
                      ratio="1-1")
    he = store.open_store(d / "he.zarr")
    op = _simulate(d, cfg, "same", [(0, 10, np.nan), (1, 11, np.nan), (2, 12, np.nan)])
    for name in ("flight_id", "weight", "duration_s", "n_runs", "cgrf", "cgrf_var", "fn", "sum_ir", "log1m_ir"):
        np.testing.assert_array_equal(op[name][:], he[name][:], err_msg=name)
    for name in ("run_cell", "run_energy_j"):
        np.testing.assert_array_equal(op["runs"][name][:], he["runs"][name][:], err_msg=name)


def test_a_uniform_shelter_raster_gives_the_constants_route_risk(city):
    """model.shelter as a raster of 0.9 everywhere: the routes' CGRf and FN of the constant 0.9
    to 1e-12 (the exposed population), their IR bit for bit (no shelter in IR)."""
    d, cfg = city
    write_raster(d / "shelter.tif", np.full(GRID.shape, 0.9), GRID, units="probability", description="P(S)")
    rows = [(0, 10, np.nan), (1, 11, np.nan)]
    const = _simulate(d, cfg, "const", rows)
    spatial = {**cfg, "model": {**cfg["model"], "shelter": {"raster": "shelter.tif"}}}
    inputs = {"routes": d / "const.gpkg", "population": d / "population.tif", "wind": d / "wind.parquet",
              "shelter": d / "shelter.tif"}
    simulate_operation(inputs, {"store": d / "sheltered.zarr"}, cfg=config_subset(spatial, OPERATION_KEYS))
    sh = store.open_store(d / "sheltered.zarr")
    assert const["cgrf"][:].min() > 0
    for name in ("cgrf", "cgrf_var", "fn"):
        np.testing.assert_allclose(sh[name][:], const[name][:], rtol=1e-12, atol=0, err_msg=name)
    for name in ("sum_ir", "log1m_ir", "group_ir"):
        np.testing.assert_array_equal(sh[name][:], const[name][:], err_msg=name)


def test_a_routes_runs_do_not_change_when_routes_are_added_or_reordered(city):
    d, cfg = city
    two = _simulate(d, cfg, "two", [(0, 10, np.nan), (1, 11, np.nan)])
    three = _simulate(d, cfg, "three", [(2, 12, np.nan), (1, 11, np.nan), (0, 10, np.nan)])
    for name in ("cgrf", "cgrf_var", "fn", "n_runs"):
        np.testing.assert_array_equal(three[name][:][[2, 1]], two[name][:], err_msg=name)


def test_a_routes_cruise_height_reaches_its_profile_and_its_plan(city, tmp_path):
    d, cfg = city
    low = _simulate(d, cfg, "low", [(0, 10, 60.0)])
    base = _simulate(d, cfg, "base", [(0, 10, np.nan)])
    # the climb flies at cruise speed, so the round trip lasts as long; the failures fall from lower
    assert low["duration_s"][0] == base["duration_s"][0]
    assert low["cgrf"][0] != base["cgrf"][0]
    assert not np.array_equal(low["runs"]["run_energy_j"][:], base["runs"]["run_energy_j"][:])
    from uastpr.stages.indicators import reduce_simulation
    from uastpr.stages.keys import REDUCE_KEYS

    out = {k: tmp_path / f for k, f in (("ir_tif", "ir.tif"), ("ir_zarr", "ir.zarr"), ("table", "t.parquet"),
                                        ("indicators", "ind.json"), ("contours", "c.gpkg"))}
    reduce_simulation([d / "low.zarr"], d / "population.tif",
                      {**config_subset(cfg, REDUCE_KEYS), "scenario": {"hub_xy": HUB}}, 900.0, out)
    export_operation_routes({"routes": d / "low.gpkg", "table": out["table"]},
                            {"geojson": tmp_path / "routes.geojson", "plans": tmp_path / "plans",
                             "intents": tmp_path / "intents"},
                            cfg=config_subset(cfg, ("ua_types", "profile", "intents", "sora")))
    fc = json.loads((tmp_path / "routes.geojson").read_text())
    props = fc["features"][0]["properties"]
    assert props["route_id"] == "r10" and props["hub"] == "hub" and props["cruise_height_m"] == 60.0
    assert props["cgrf"] == pytest.approx(float(low["cgrf"][0]), rel=1e-15)
    assert props["cgrfh"] == pytest.approx(props["cgrf"] / (props["duration_s"] / 3600), rel=1e-12)
    assert props["cgrfh_ci95_lo"] < props["cgrfh"] < props["cgrfh_ci95_hi"]
    assert props["plan_outbound"] == "plans/outbound/r10.plan" and props["plan_return"] == "plans/return/r10.plan"
    top, itop = {}, {}
    for leg in ("outbound", "return"):  # a round trip: one mission per leg, each one both autopilots fly
        plan = json.loads((tmp_path / "plans" / leg / "r10.plan").read_text())
        routes_io.validate_plan(plan)
        routes_io.check_route_plan(plan)
        assert routes_io.px4_mission_errors(plan) == routes_io.ardupilot_copter_mission_errors(plan) == []
        top[leg] = max(it["Altitude"] for it in plan["mission"]["items"]
                       if it["command"] == routes_io.MAV_CMD_NAV_WAYPOINT)
        intent = json.loads((tmp_path / "intents" / leg / "r10.json").read_text())
        assert intent_errors(intent) == []
        itop[leg] = max(v["volume"]["altitude_upper"]["value"] for v in intent["volumes"])
    assert top["outbound"] == pytest.approx(60.0)
    assert top["return"] == pytest.approx(60.0 + cfg["profile"]["inbound_extra_height_m"])  # inbound 10 m higher
    # the intents at the route's own height too, plus the margin, on the ground's WGS 84 height
    ic = cfg["intents"]
    for leg in ("outbound", "return"):
        assert itop[leg] == pytest.approx(ic["ground_height_wgs84_m"] + top[leg] + ic["vertical_margin_m"])


def _example_config(**routes):
    base = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    over = yaml.safe_load((REPO / "config" / "examples" / "delft-operator.yaml").read_text())
    over["operation"]["routes"].update(routes)
    return merge_config(base, over)


def test_the_worked_example_validates_and_reads():
    cfg = validate_config(_example_config(), repo=REPO)
    routes = read_operation_routes(route_source(cfg, REPO))
    assert len(routes) == 6
    assert routes["hub"].value_counts().to_dict() == {"centrum": 3, "campus": 3}
    assert routes["flights_per_year"].sum() == 70000
    assert routes.set_index("route").loc["centrum-hof-van-delft", "cruise_height_m"] == 110.0


def test_a_bad_route_stops_the_configuration_naming_file_feature_and_field(tmp_path):
    fc = json.loads((REPO / "config" / "examples" / "delft-routes.geojson").read_text())
    fc["features"][2]["properties"]["ua_type"] = "heavy"
    bad = tmp_path / "routes.geojson"
    bad.write_text(json.dumps(fc))
    with pytest.raises(ConfigError, match=r"operation.routes.path': .*routes.geojson: feature 2 "
                                          r"\('centrum-hof-van-delft'\): field 'ua_type' is 'heavy'"):
        validate_config(_example_config(path=str(bad)), repo=REPO)
    fc["features"][2]["properties"].update(ua_type="small", payload_kg=2.5)
    bad.write_text(json.dumps(fc))
    with pytest.raises(ConfigError, match=r"route 'centrum-hof-van-delft': field 'payload_kg' is 2.5 kg, above the "
                                          r"payload capacity of UA type 'small' \(1 kg\)"):
        validate_config(_example_config(path=str(bad)), repo=REPO)
    with pytest.raises(ConfigError, match=r"operation.routes.path': .*nowhere.geojson does not exist"):
        validate_config(_example_config(path=str(tmp_path / "nowhere.geojson")), repo=REPO)


def test_the_operators_routes_get_their_sora_igrc(city, tmp_path):
    from uastpr.outputs.kml import kml_errors
    from uastpr.stages.indicators import reduce_simulation
    from uastpr.stages.keys import REDUCE_KEYS, SORA_KEYS
    from uastpr.stages.sora import assess_operation_sora

    d, cfg = city
    _simulate(d, cfg, "sora", [(0, 10, np.nan), (1, 11, 90.0)])
    out = {k: tmp_path / f for k, f in (("ir_tif", "ir.tif"), ("ir_zarr", "ir.zarr"), ("table", "t.parquet"),
                                        ("indicators", "ind.json"), ("contours", "c.gpkg"))}
    reduce_simulation([d / "sora.zarr"], d / "population.tif",
                      {**config_subset(cfg, REDUCE_KEYS), "scenario": {"hub_xy": HUB}}, 900.0, out)
    scfg = {**config_subset(cfg, SORA_KEYS), "scenario": {"hub_xy": HUB}}
    scfg["sora"] = {**scfg["sora"], "buffer_runs": 4000}
    df = assess_operation_sora({"routes": d / "sora.gpkg", "table": out["table"], "population": d / "population.tif",
                                "wind": d / "wind.parquet"},
                               {"csv": tmp_path / "sora.csv", "footprints": tmp_path / "fp.geojson",
                                "volumes_geojson": tmp_path / "v.geojson", "volumes_kml": tmp_path / "v.kml"},
                               cfg=scfg)
    assert list(df["route_id"]) == ["r10", "r11"]
    risk = pd.read_parquet(out["table"]).set_index("flight_id")
    np.testing.assert_allclose(df["cgrfh"], risk.loc[[10, 11], "cgrfh"], rtol=1e-12)
    assert set(df["igrc"].astype(str)) <= {str(k) for k in range(1, 11)} | {"not in SORA"}
    fp = gpd.read_file(tmp_path / "fp.geojson")
    assert fp.crs.to_epsg() == 4326 and list(fp["route"]) == ["r10", "r11"]
    # each route's SORA volumes at its own height: the flight geography up to its highest point
    assert df["max_height_m"].nunique() == 2
    fg = gpd.read_file(tmp_path / "v.kml", layer="Flight Geography", driver="LIBKML", engine="pyogrio")
    assert list(fg["Name"]) == ["r10", "r11"]
    np.testing.assert_allclose(fg["ceiling_m_agl"].astype(float), df["max_height_m"])
    assert kml_errors((tmp_path / "v.kml").read_bytes()) == []


def test_one_way_routes_fly_one_leg(city, tmp_path):
    from uastpr.stages.indicators import reduce_simulation
    from uastpr.stages.keys import REDUCE_KEYS

    d, cfg = city
    both = _simulate(d, cfg, "both", [(0, 10, np.nan)])
    out = _simulate(d, cfg, "out", [(0, 10, np.nan)], legs="outbound")
    back = _simulate(d, cfg, "back", [(0, 10, np.nan)], legs="return")
    # the legs split the round trip's time; each leg's runs are its own (K from its own duration)
    assert out["duration_s"][0] + back["duration_s"][0] == pytest.approx(both["duration_s"][0], rel=1e-12)
    assert out["duration_s"][0] < both["duration_s"][0] and out["n_runs"][0] < both["n_runs"][0]
    # outbound carries the payload: heavier, so more energy on impact than the empty return
    assert np.mean(out["runs"]["run_energy_j"][:]) > np.mean(back["runs"]["run_energy_j"][:])
    res = {k: tmp_path / f for k, f in (("ir_tif", "ir.tif"), ("ir_zarr", "ir.zarr"), ("table", "t.parquet"),
                                        ("indicators", "ind.json"), ("contours", "c.gpkg"))}
    reduce_simulation([d / "back.zarr"], d / "population.tif",
                      {**config_subset(cfg, REDUCE_KEYS), "scenario": {"hub_xy": HUB}}, 900.0, res)
    export_operation_routes({"routes": d / "back.gpkg", "table": res["table"]},
                            {"geojson": tmp_path / "routes.geojson", "plans": tmp_path / "plans",
                             "intents": tmp_path / "intents"},
                            cfg=config_subset(cfg, ("ua_types", "profile", "intents", "sora")))
    assert not (tmp_path / "plans" / "outbound" / "r10.plan").exists()  # the return leg only
    assert sorted(p.relative_to(tmp_path / "intents").as_posix() for p in (tmp_path / "intents").rglob("*.json")) \
        == ["return/r10.json"]
    plan = json.loads((tmp_path / "plans" / "return" / "r10.plan").read_text())
    routes_io.check_route_plan(plan)
    cmds = [it["command"] for it in plan["mission"]["items"]]
    assert cmds.count(routes_io.MAV_CMD_NAV_TAKEOFF) == 1 and cmds.count(routes_io.MAV_CMD_NAV_LAND) == 1
    # a return-only mission starts at the destination and lands at the hub
    first, last = plan["mission"]["items"][0]["params"][4:6], plan["mission"]["items"][-1]["params"][4:6]
    home = plan["mission"]["plannedHomePosition"][:2]
    assert first == pytest.approx(home) and first != pytest.approx(last)
    assert json.loads((tmp_path / "routes.geojson").read_text())["features"][0]["properties"]["legs"] == "return"
