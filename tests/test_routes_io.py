"""Routes out: GeoJSON (EPSG:4326) and QGroundControl plans of the evaluated routes (uastpr.outputs.routes_io).

Every plan written is validated against workflow/schemas/qgc_plan.schema.json (the documented
format, checked against QGroundControl's loader) and against the mission rules of PX4 and
ArduCopter; waypoints are checked against the route's vertices (through pyproj) and the
nominal profile's heights (profile.reference_state, an independent evaluation); corrupted
plans, and missions either autopilot refuses, must fail.
"""

from __future__ import annotations

import copy
import json

import geopandas as gpd
import jsonschema
import numpy as np
import pandas as pd
import pyogrio
import pytest
import shapely
from pyproj import Transformer

from uastpr.inputs import qgc_plan
from uastpr.outputs import routes_io
from uastpr.physics import profile
from uastpr.settings import heights, ua_type
from uastpr.stages.indicators import export_he_routes

UA = [
    {"name": "small", "mass_kg": 2.7, "payload_max_kg": 1.0, "range_km": 15, "cruise_speed_ms": 12,
     "ascent_speed_ms": 7.5, "descent_speed_ms": 6, "frontal_area_m2": 0.1, "planform_area_m2": 1.1},
    {"name": "large", "mass_kg": 6.0, "payload_max_kg": 3.0, "range_km": 25, "cruise_speed_ms": 20,
     "ascent_speed_ms": 10, "descent_speed_ms": 8, "frontal_area_m2": 0.4, "planform_area_m2": 3.9},
]
PROFILE = {"hover_height_m": 50.0, "cruise_height_m": 120.0, "inbound_extra_height_m": 10.0}
TYPED = [ua_type(u) for u in UA]
HEIGHTS = heights(PROFILE)
CFG = {"profile": PROFILE, "ua_types": UA, "demand": {"he": {"ua_type": "small"}},
       "intents": {"start_time_utc": "2027-01-04T09:00:00Z", "ground_height_wgs84_m": 43.0, "vertical_margin_m": 10.0,
                   "time_margin_s": 30.0},
       "sora": {"flight_geography_half_width_m": 7.0}}
HUB = (84500.0, 446500.0)
#: Delft, generously: every coordinate written must fall in it.
LON_RANGE, LAT_RANGE = (4.25, 4.45), (51.95, 52.07)

#: Three paths from the hub (EPSG:28992 m): a bent long one, a straight one, and one too short
#: to reach cruise height (climb and descent meet below 120 m).
LINES = [
    np.array([HUB, (85300.0, 446900.0), (86100.0, 447050.0), (86800.0, 447800.0)]),
    np.array([HUB, (83000.0, 445200.0)]),
    np.array([HUB, (84620.0, 446560.0), (84700.0, 446520.0)]),
]


def _paths(crs="EPSG:28992", lines=LINES):
    gdf = gpd.GeoDataFrame(
        {"dest_id": [3, 7, 11], "ratio": "1:4",
         "length_m": [float(np.sum(np.hypot(*np.diff(pl, axis=0).T))) for pl in LINES],
         "risk_integral": [1.0, 2.0, 3.0], "n_waypoints": [len(pl) for pl in LINES]},
        geometry=[shapely.LineString(pl) for pl in lines], crs="EPSG:28992")
    other = gdf.assign(ratio="0:1")  # another ratio in the same file, to be left out
    return gpd.GeoDataFrame(pd.concat([gdf, other], ignore_index=True), crs="EPSG:28992").to_crs(crs)


def _risk():
    prof = profile.build_profiles(LINES, np.full(3, 0.5), TYPED[0], HEIGHTS)
    rng = np.random.default_rng(1)
    cgrf = rng.uniform(1e-9, 1e-7, 3)
    t = pd.DataFrame({
        "flight_id": np.array([11, 3, 7]),  # not in path order: the join must sort
        "weight": [120.0, 40.0, 900.0],
        "duration_s": prof.duration[[2, 0, 1]],
        "p_crash": 1e-4, "n_runs": np.array([30, 80, 60]), "n_outside": 0, "sum_pf": 0.0,
        "cgrf": cgrf, "cgrf_var": (0.3 * cgrf) ** 2,
        "ua_type": np.zeros(3, dtype=np.int8),
        "cgrfh_ci95_hi_from_another_branch": 1.0,  # extra columns are ignored
    })
    t["ua_name"] = pd.Categorical.from_codes(t["ua_type"], categories=["small", "large"])
    t["cgrfh"] = t["cgrf"] / (t["duration_s"] / 3600.0)
    return t


@pytest.fixture
def exported(tmp_path):
    paths = tmp_path / "paths.gpkg"
    _paths().to_file(paths, layer="paths", driver="GPKG", engine="pyogrio")
    table = tmp_path / "path_risk.parquet"
    _risk().to_parquet(table)
    out = {"geojson": tmp_path / "risk_ratio~1-4" / "routes.geojson", "plans": tmp_path / "risk_ratio~1-4" / "plans",
           "intents": tmp_path / "risk_ratio~1-4" / "intents"}
    export_he_routes({"paths": str(paths), "table": str(table)}, {k: str(v) for k, v in out.items()}, cfg=CFG,
                     ratio="1-4")
    return out


def _plans(out):
    """leg/route_id -> plan of every file written."""
    return {f"{p.parent.name}/{p.stem}": json.loads(p.read_text()) for p in sorted(out["plans"].glob("*/*.plan"))}


def _validator():
    schema = json.loads(qgc_plan.PLAN_SCHEMA_PATH.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


# ------------------------------------------------------------------------------ profile waypoints


@pytest.mark.parametrize("inbound", [False, True])
@pytest.mark.parametrize("line", range(len(LINES)))
def test_leg_waypoints_lie_on_the_nominal_profile(line, inbound):
    pl, ua = LINES[line], TYPED[0]
    wp = profile.leg_waypoints(pl, ua, HEIGHTS, inbound=inbound)
    h, va, vd, vc = PROFILE["hover_height_m"], ua.ascent_speed_ms, ua.descent_speed_ms, ua.cruise_speed_ms
    length = float(np.sum(np.hypot(*np.diff(pl, axis=0).T)))
    t_out = h / va + length / vc + h / vd
    t0 = (t_out if inbound else 0.0) + h / va
    for xy, z, s in zip(wp["xy"], wp["z_m"], wp["arc_m"]):
        t = min(t0 + s / vc, t0 + length / vc - 1e-9)  # the end: just before the hover-descent starts
        x, y, zr, *_ = profile.reference_state(pl, 0.5, ua, HEIGHTS, t)
        assert np.hypot(x - xy[0], y - xy[1]) < 1e-6
        assert z == pytest.approx(zr, abs=1e-6)
    # every vertex in order, exactly; ends at the hover height; the profile is linear in between
    order = pl[::-1] if inbound else pl
    np.testing.assert_array_equal(wp["xy"][wp["vertex"]], order)
    assert wp["z_m"][0] == wp["z_m"][-1] == h
    mids = (wp["arc_m"][:-1] + wp["arc_m"][1:]) / 2
    for s, za, zb, sa, sb in zip(mids, wp["z_m"][:-1], wp["z_m"][1:], wp["arc_m"][:-1], wp["arc_m"][1:]):
        zr = profile.reference_state(pl, 0.5, ua, HEIGHTS, t0 + s / vc)[2]
        assert zr == pytest.approx(za + (zb - za) * (s - sa) / (sb - sa), abs=1e-6)
    top = PROFILE["cruise_height_m"] + (PROFILE["inbound_extra_height_m"] if inbound else 0.0)
    if line == 2:
        assert wp["z_m"].max() < PROFILE["cruise_height_m"]  # too short to reach cruise height
    else:
        assert wp["z_m"].max() == pytest.approx(top)


# ------------------------------------------------------------------------------ plans


def test_every_plan_validates_against_the_documented_schema(exported):
    plans = _plans(exported)
    assert sorted(plans) == [f"{leg}/r1-4_d{d}" for leg in ("outbound", "return") for d in (11, 3, 7)]
    assert sorted(p.name for p in exported["plans"].iterdir()) == ["outbound", "return"]
    validator = _validator()
    for name, plan in plans.items():
        errors = list(validator.iter_errors(plan))
        assert not errors, f"{name}: {errors[0].message}"
        routes_io.check_route_plan(plan, name)
        assert routes_io.px4_mission_errors(plan) == []
        assert routes_io.ardupilot_copter_mission_errors(plan) == []
        assert plan["fileType"] == "Plan" and plan["version"] == 1 and plan["mission"]["version"] == 2
        items = plan["mission"]["items"]
        assert [it["doJumpId"] for it in items] == list(range(1, len(items) + 1))
        assert all(it["frame"] == routes_io.MAV_FRAME_GLOBAL_RELATIVE_ALT for it in items)
        assert all(it["AltitudeMode"] == 1 and it["Altitude"] == it["params"][6] for it in items)


@pytest.mark.parametrize("crs", ["EPSG:28992", "EPSG:32631"])
def test_waypoints_are_the_route_vertices_at_the_profile_heights(tmp_path, crs):
    """Lat/lon of the route's vertices within 1e-7 deg, whatever CRS the path file has."""
    paths = _paths(crs)
    routes = routes_io.route_table(paths, _risk(), "1:4")
    to_ll = Transformer.from_crs("EPSG:28992", "EPSG:4326", always_xy=True)
    for (_, row), pl in zip(routes.iterrows(), LINES):
        plans = routes_io.route_plans(np.asarray(row.geometry.coords), routes.crs, TYPED[0], HEIGHTS,
                                      max_spacing_m=None)
        assert list(plans) == ["outbound", "return"]
        for plan in plans.values():
            routes_io.validate_plan(plan, row.route_id)
        for inbound, plan in zip((False, True), plans.values()):
            leg = plan["mission"]["items"]
            order = pl[::-1] if inbound else pl
            lon, lat = to_ll.transform(order[:, 0], order[:, 1])
            # the profile along the route as given (in its own CRS's metres, as the simulation flies it)
            wp = profile.leg_waypoints(np.asarray(row.geometry.coords), TYPED[0], HEIGHTS, inbound=inbound)
            # takeoff at the first vertex, a waypoint at every later point, land at the last vertex
            flown = leg[:-1]
            assert len(flown) == len(wp["z_m"])
            got = np.array([[it["params"][4], it["params"][5]] for it in flown])
            vert = got[wp["vertex"]]
            np.testing.assert_allclose(vert[:, 0], lat, atol=1e-7, rtol=0)
            np.testing.assert_allclose(vert[:, 1], lon, atol=1e-7, rtol=0)
            np.testing.assert_allclose([leg[-1]["params"][4], leg[-1]["params"][5]], [lat[-1], lon[-1]], atol=1e-7,
                                       rtol=0)
            alts = [it["params"][6] for it in flown]
            assert alts[0] == PROFILE["hover_height_m"]  # takeoff to the hover height
            np.testing.assert_allclose(alts, wp["z_m"], atol=1e-9)
            assert leg[-1]["params"][6] == 0.0
            home = plan["mission"]["plannedHomePosition"]  # the takeoff point
            assert home[:2] == pytest.approx([lat[0], lon[0]], abs=1e-7) and home[2] == 0.0
        hl, hb = to_ll.transform(*HUB)
        assert plans["outbound"]["mission"]["plannedHomePosition"][:2] == pytest.approx([hb, hl], abs=1e-7)


def test_waypoint_heights_are_the_profile_at_that_point(exported):
    """Each waypoint's height is the nominal profile's where the profile passes it (reference_state),
    the points added between far-apart ones included."""
    plans = _plans(exported)
    to_xy = Transformer.from_crs("EPSG:4326", "EPSG:28992", always_xy=True)
    ua, h = TYPED[0], PROFILE["hover_height_m"]
    for name, pl in zip(["r1-4_d3", "r1-4_d7", "r1-4_d11"], LINES):
        line = shapely.LineString(pl)
        length = line.length
        t_out = h / ua.ascent_speed_ms + length / ua.cruise_speed_ms + h / ua.descent_speed_ms
        t_start = {False: 0.0, True: t_out}
        for inbound, leg in ((False, "outbound"), (True, "return")):
            items = plans[f"{leg}/{name}"]["mission"]["items"]
            for it in items:
                x, y = to_xy.transform(it["params"][5], it["params"][4])
                assert line.distance(shapely.Point(x, y)) < 1e-3  # on the track (mm)
                if it["command"] == routes_io.MAV_CMD_NAV_WAYPOINT:
                    s = line.project(shapely.Point(x, y))
                    s = length - s if inbound else s
                    t = t_start[inbound] + h / ua.ascent_speed_ms + min(s / ua.cruise_speed_ms,
                                                                           length / ua.cruise_speed_ms - 1e-9)
                    zr = profile.reference_state(pl, 0.5, ua, HEIGHTS, t)[2]
                    assert it["params"][6] == pytest.approx(zr, abs=1e-3)
            alts = [it["params"][6] for it in items]
            if name != "r1-4_d11":
                assert max(alts) == pytest.approx(130.0 if inbound else 120.0)
            else:
                assert max(alts) < 120.0


def test_far_apart_points_get_waypoints_between_them():
    """No two consecutive items more than 500 m apart (PX4's MIS_DIST_WPS, 900 m by default,
    refuses more); the profile's own points are all kept, in order, and the added ones lie on
    the straight 3D line between their neighbours."""
    dense = routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[0], HEIGHTS)["mission"]["items"]
    sparse = routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[0], HEIGHTS, max_spacing_m=None)["mission"]["items"]
    to_xy = Transformer.from_crs("EPSG:4326", "EPSG:28992", always_xy=True)
    xyz = lambda items: np.array([(*to_xy.transform(it["params"][5], it["params"][4]), it["params"][6])
                                  for it in items[1:-1]])  # the waypoints
    d, s = xyz(dense), xyz(sparse)
    assert len(d) > len(s)
    gaps = np.hypot(*np.diff(d[:, :2], axis=0).T)
    assert gaps.max() <= 500.0 + 1e-6
    kept = [int(np.argmin(np.hypot(*(d[:, :2] - q[:2]).T))) for q in s]
    assert kept == sorted(kept) and len(set(kept)) == len(s)
    np.testing.assert_allclose(d[kept], s, atol=1e-3)
    for a, b in zip(kept[:-1], kept[1:]):
        for k in range(a + 1, b):  # an added point: on the segment between the kept ones, in x, y and z
            f = np.hypot(*(d[k, :2] - d[a, :2])) / np.hypot(*(d[b, :2] - d[a, :2]))
            np.testing.assert_allclose(d[k], d[a] + f * (d[b] - d[a]), atol=1e-3)
    assert routes_io.px4_mission_errors({"mission": {"items": dense, "plannedHomePosition":
                                                     [dense[0]["params"][4], dense[0]["params"][5], 0.0]}}) == []


def test_outbound_only_plan(tmp_path):
    plan = routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[1], HEIGHTS, leg="outbound")
    routes_io.validate_plan(plan)
    routes_io.check_route_plan(plan)
    cmds = [it["command"] for it in plan["mission"]["items"]]
    assert cmds[0] == 22 and cmds[-1] == 21 and cmds.count(21) == 1 and cmds.count(22) == 1
    assert max(it["params"][6] for it in plan["mission"]["items"]) == pytest.approx(120.0)
    assert plan["mission"]["cruiseSpeed"] == UA[1]["cruise_speed_ms"]
    assert list(routes_io.route_plans(LINES[0], "EPSG:28992", TYPED[1], HEIGHTS, legs="outbound")) == ["outbound"]
    with pytest.raises(ValueError, match="legs is 'both'"):
        routes_io.route_plans(LINES[0], "EPSG:28992", TYPED[1], HEIGHTS, legs="both")


def test_return_only_plan_is_homed_and_takes_off_at_the_destination():
    """A return-only mission (an operator route's legs = return) starts at the destination: its
    planned home and its takeoff are the line's last vertex, its landing the hub (the first)."""
    plan = routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[1], HEIGHTS, leg="return")
    routes_io.validate_plan(plan)
    routes_io.check_route_plan(plan)
    to_ll = Transformer.from_crs("EPSG:28992", "EPSG:4326", always_xy=True)
    (hub_lon, dest_lon), (hub_lat, dest_lat) = to_ll.transform(LINES[0][[0, -1], 0], LINES[0][[0, -1], 1])
    home = plan["mission"]["plannedHomePosition"]
    items = plan["mission"]["items"]
    assert home[:2] == pytest.approx([dest_lat, dest_lon], abs=1e-9) and home[2] == 0.0
    assert items[0]["command"] == 22 and items[0]["params"][4:6] == pytest.approx([dest_lat, dest_lon], abs=1e-9)
    assert items[-1]["command"] == 21 and items[-1]["params"][4:6] == pytest.approx([hub_lat, hub_lon], abs=1e-9)
    assert max(it["params"][6] for it in items) == pytest.approx(130.0)


# ------------------------------------------------------------------------------ autopilot rules


def _round_trip_in_one_file():
    """The old export: both legs in one mission, a second takeoff after the landing at the destination."""
    out = routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[0], HEIGHTS)
    back = routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[0], HEIGHTS, leg="return")
    plan = copy.deepcopy(out)
    plan["mission"]["items"] += copy.deepcopy(back["mission"]["items"])
    for k, it in enumerate(plan["mission"]["items"], start=1):
        it["doJumpId"] = k
    return plan


def test_px4_and_ardupilot_refuse_a_round_trip_in_one_mission():
    plan = _round_trip_in_one_file()
    routes_io.validate_plan(plan)  # QGroundControl loads it
    n_out = len(routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[0], HEIGHTS)["mission"]["items"])
    assert routes_io.px4_mission_errors(plan) == [f"item {n_out + 1}: takeoff not first waypoint item"]
    (err,) = routes_io.ardupilot_copter_mission_errors(plan)
    assert err.startswith(f"item {n_out}: a landing with navigation items after it")
    with pytest.raises(ValueError, match="expected waypoints"):
        routes_io.check_route_plan(plan)


@pytest.mark.parametrize("case, expected", [
    ("gap", "distance between waypoints too far: 17"),
    ("low takeoff", "item 1: takeoff altitude 10 m too low (minimum 11 m)"),
    ("far home", "first waypoint too far away"),
    ("unsupported", "item 2: unsupported command 94"),
    ("starts with land", "item 1: starts with landing"),
    ("no home altitude", "relative altitude without a home altitude"),
])
def test_px4_rules(case, expected):
    """Each rule of PX4's feasibility check, on a mission that breaks only it."""
    kw = {"max_spacing_m": None} if case == "gap" else {}
    prof = heights({**PROFILE, "hover_height_m": 10.0}) if case == "low takeoff" else HEIGHTS
    line = LINES[1] if case == "gap" else LINES[0]  # the straight 1,985 m one: 1.7 km of level cruise
    plan = routes_io.route_plan(line, "EPSG:28992", TYPED[0], prof, **kw)
    items = plan["mission"]["items"]
    if case == "far home":
        plan["mission"]["plannedHomePosition"][0] += 0.01  # 1.1 km north
    elif case == "unsupported":
        items[1]["command"] = 94  # NAV_PAYLOAD_PLACE: ArduCopter has it, PX4 not
    elif case == "starts with land":
        items[0]["command"] = 21
    elif case == "no home altitude":
        plan["mission"]["plannedHomePosition"][2] = None
    errors = routes_io.px4_mission_errors(plan)
    assert any(expected in e for e in errors), errors
    assert routes_io.px4_mission_errors(routes_io.route_plan(line, "EPSG:28992", TYPED[0], HEIGHTS)) == []
    if case == "gap":  # the check is off when the parameter is 0, as in PX4
        assert routes_io.px4_mission_errors(plan, {"MIS_DIST_WPS": 0}) == []


@pytest.mark.parametrize("req, drop, expected", [(1, 0, "takeoff waypoint required"), (2, -1, "landing waypoint"),
                                                 (4, -1, "both or neither"), (0, -1, None)])
def test_px4_takeoff_land_requirement(req, drop, expected):
    plan = routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[0], HEIGHTS)
    del plan["mission"]["items"][drop]
    errors = routes_io.px4_mission_errors(plan, {"MIS_TKO_LAND_REQ": req})
    assert (errors == []) if expected is None else any(expected in e for e in errors), errors


@pytest.mark.parametrize("case, expected", [
    ("no takeoff", "not a takeoff"), ("delay first", None), ("waypoint first", "not a takeoff"),
    ("frame", "frame 1 not a location frame"), ("unsupported", "command 4501 not supported by Copter"),
])
def test_ardupilot_copter_rules(case, expected):
    plan = routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[0], HEIGHTS)
    items = plan["mission"]["items"]
    if case == "no takeoff":
        del items[0]
    elif case == "delay first":  # NAV_DELAY before the takeoff is skipped, as starts_with_takeoff_cmd does
        items.insert(0, {**copy.deepcopy(items[0]), "command": 93})
    elif case == "waypoint first":
        items.insert(0, {**copy.deepcopy(items[1])})
    elif case == "frame":
        items[2]["frame"] = 1  # MAV_FRAME_LOCAL_NED
    elif case == "unsupported":
        items[2]["command"] = 4501  # CONDITION_GATE: PX4 has it, Copter not
    errors = routes_io.ardupilot_copter_mission_errors(plan)
    assert (errors == []) if expected is None else any(expected in e for e in errors), errors


def test_write_routes_refuses_a_mission_an_autopilot_would_refuse(tmp_path):
    """The export checks each plan against both autopilots' rules before anything is written."""
    routes = routes_io.route_table(_paths(), _risk(), "1:4")
    plans = {rid: routes_io.route_plans(np.asarray(g.coords), routes.crs, TYPED[0], HEIGHTS)
             for rid, g in zip(routes["route_id"], routes.geometry)}
    plans["r1-4_d7"]["outbound"] = routes_io.route_plan(LINES[1], "EPSG:28992", TYPED[0], HEIGHTS, max_spacing_m=None)
    with pytest.raises(ValueError, match=r"outbound/r1-4_d7.plan: an autopilot would refuse it: .*too far"):
        routes_io.write_routes(routes, plans, tmp_path / "routes.geojson", tmp_path / "plans")
    assert not (tmp_path / "plans").exists() and not (tmp_path / "routes.geojson").exists()


def _corrupt(plan, how):
    p = copy.deepcopy(plan)
    items = p["mission"]["items"]
    if how == "no fileType":
        del p["fileType"]
    elif how == "no geoFence":
        del p["geoFence"]
    elif how == "no firmwareType":
        del p["mission"]["firmwareType"]
    elif how == "no plannedHomePosition":
        del p["mission"]["plannedHomePosition"]
    elif how == "no items":
        p["mission"]["items"] = []
    elif how == "item without params":
        del items[1]["params"]
    elif how == "item without autoContinue":
        del items[2]["autoContinue"]
    elif how == "six params":
        items[1]["params"] = items[1]["params"][:6]
    elif how == "command as text":
        items[0]["command"] = "22"
    elif how == "command out of range":
        items[0]["command"] = 70000
    elif how == "Altitude without AltitudeMode":
        del items[1]["AltitudeMode"]
    elif how == "wrong type":
        items[1]["type"] = "MissionItem"
    elif how == "file version 2":
        p["version"] = 2
    elif how == "latitude out of range":
        p["mission"]["plannedHomePosition"][0] = 95.0
    return p


CORRUPTIONS = ["no fileType", "no geoFence", "no firmwareType", "no plannedHomePosition", "no items",
               "item without params", "item without autoContinue", "six params", "command as text",
               "command out of range", "Altitude without AltitudeMode", "wrong type", "file version 2",
               "latitude out of range"]


@pytest.mark.parametrize("how", CORRUPTIONS)
def test_a_corrupted_plan_fails_validation(how):
    plan = routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[0], HEIGHTS)
    routes_io.validate_plan(plan)
    with pytest.raises(ValueError, match="not a QGroundControl plan"):
        routes_io.validate_plan(_corrupt(plan, how), "bad.plan")
    assert list(_validator().iter_errors(_corrupt(plan, how)))


@pytest.mark.parametrize("where", [0, 1, -1])
def test_a_wrong_command_fails_the_route_check(where):
    """A valid QGC item with the wrong command (a waypoint for the takeoff, a loiter, a waypoint for the land)."""
    plan = routes_io.route_plan(LINES[0], "EPSG:28992", TYPED[0], HEIGHTS)
    bad = copy.deepcopy(plan)
    bad["mission"]["items"][where]["command"] = 16 if where != 1 else 17
    routes_io.validate_plan(bad)  # still a QGC plan
    with pytest.raises(ValueError, match="expected"):
        routes_io.check_route_plan(bad, "bad.plan")


# ------------------------------------------------------------------------------ GeoJSON


def test_geojson_is_rfc7946_lonlat_in_delft_with_intervals(exported):
    fc = json.loads(exported["geojson"].read_text())
    assert fc["type"] == "FeatureCollection" and "crs" not in fc
    assert [f["properties"]["route_id"] for f in fc["features"]] == ["r1-4_d3", "r1-4_d7", "r1-4_d11"]
    risk = _risk().set_index("flight_id")
    to_ll = Transformer.from_crs("EPSG:28992", "EPSG:4326", always_xy=True)
    for f, pl in zip(fc["features"], LINES):
        pr = f["properties"]
        coords = np.array(f["geometry"]["coordinates"])
        assert f["geometry"]["type"] == "LineString" and coords.shape == (len(pl), 2)
        assert np.all((coords[:, 0] > LON_RANGE[0]) & (coords[:, 0] < LON_RANGE[1]))  # lon first
        assert np.all((coords[:, 1] > LAT_RANGE[0]) & (coords[:, 1] < LAT_RANGE[1]))
        lon, lat = to_ll.transform(pl[:, 0], pl[:, 1])
        np.testing.assert_allclose(coords, np.column_stack([lon, lat]), atol=1e-9, rtol=0)
        r = risk.loc[pr["dest_id"]]
        hours = r["duration_s"] / 3600
        assert pr["ratio"] == "1-4" and pr["ua_type"] == "small"
        assert pr["flights_per_year"] == r["weight"] and pr["length_m"] == pytest.approx(shapely.LineString(pl).length)
        assert pr["cgrfh"] == pytest.approx(r["cgrf"] / hours, rel=1e-12)
        assert pr["cgrfh_ci95_lo"] < pr["cgrfh"] < pr["cgrfh_ci95_hi"]
        assert pr["cgrf_ci95_lo"] < pr["cgrf"] < pr["cgrf_ci95_hi"]
        half = 1.96 * np.sqrt(r["cgrf_var"]) / hours
        assert pr["cgrfh_ci95_hi"] - pr["cgrfh"] == pytest.approx(half, rel=1e-9)
        assert pr["cgrfh"] - pr["cgrfh_ci95_lo"] == pytest.approx(half, rel=1e-9)
        se = np.sqrt(r["cgrf_var"])  # the per-flight interval: cgrf ± 1.96 se, both ends
        assert pr["cgrf_ci95_lo"] == pytest.approx(r["cgrf"] - 1.96 * se, rel=1e-12)
        assert pr["cgrf_ci95_hi"] == pytest.approx(r["cgrf"] + 1.96 * se, rel=1e-12)
        assert pr["annual_cgr"] == pytest.approx(r["weight"] * r["cgrf"], rel=1e-12)
        assert pr["plan_outbound"] == f"plans/outbound/{pr['route_id']}.plan"
        assert pr["plan_return"] == f"plans/return/{pr['route_id']}.plan"
        assert (exported["geojson"].parent / pr["plan_outbound"]).is_file()
        assert (exported["geojson"].parent / pr["plan_return"]).is_file()
    assert sum(f["properties"]["annual_cgr_share"] for f in fc["features"]) == pytest.approx(1.0)
    # GDAL reads it as WGS 84 lines that project back onto the routes
    back = gpd.read_file(exported["geojson"], engine="pyogrio")
    assert back.crs.to_epsg() == 4326
    info = pyogrio.read_info(exported["geojson"])  # every text attribute a string to GDAL (no "4:1" as a time)
    types = dict(zip(info["fields"], info["ogr_types"]))
    assert {types[c] for c in ("route_id", "ratio", "ua_type", "plan_outbound", "plan_return")} == {"OFTString"}
    assert set(back["ratio"]) == {"1-4"}
    for g, pl in zip(back.to_crs("EPSG:28992").geometry, LINES):
        np.testing.assert_allclose(np.asarray(g.coords)[:, :2], pl, atol=1e-4)


def test_route_table_refuses_unmatched_rows():
    risk = _risk()
    with pytest.raises(ValueError, match="without a risk row"):
        routes_io.route_table(_paths(), risk[risk["flight_id"] != 7], "1:4")
    with pytest.raises(ValueError, match="lacks columns"):
        routes_io.route_table(_paths(), risk.drop(columns="cgrf_var"), "1:4")
    with pytest.raises(ValueError, match="no paths for ratio"):
        routes_io.route_table(_paths(), risk, "1:1")
    no_crs = _paths().set_crs(None, allow_override=True)
    with pytest.raises(ValueError, match="no CRS"):
        routes_io.route_table(no_crs, risk, "1:4")
