"""Routes out: each evaluated route as a GeoJSON feature (EPSG:4326) and a QGroundControl mission.

A route is one planned path (a LineString from the hub to a destination, in the CRS of the
path file) with the results of its crash simulation (one row of ``path_risk.parquet``).

* :func:`route_table` joins the two: per route its id, ratio, destination, flights per
  year, UA type, length, CGRf and CGRfh with 95 % Monte Carlo intervals and its share of
  the annual CGR.  ``cgrf`` is the mean over the route's runs of the expected fatalities of
  a flight (``cgrf_var`` the variance of that mean); ``cgrfh = cgrf / (T / 3600 s)`` with T
  the nominal round-trip duration, and its interval ``cgrfh ± 1.96 √cgrf_var / (T / 3600 s)``
  (normal approximation, not clipped at 0, as ``annual_cgr_ci95`` in ``indicators.json``).
* :func:`routes_feature_collection` writes them as an RFC 7946 FeatureCollection: WGS 84
  longitude, latitude (no ``crs`` member), one LineString feature per route.
* :func:`route_plans` builds the QGroundControl ``.plan`` missions of one delivery along the
  nominal profile of :mod:`uastpr.physics.profile`, one mission per leg (:data:`MISSION_LEGS`):
  ``MAV_CMD_NAV_TAKEOFF`` (22) to the hover height where the leg starts,
  ``MAV_CMD_NAV_WAYPOINT`` (16) at every vertex of the path and where the climb ends and the
  descent starts between vertices, at the profile's height there (with points added on the
  straight 3D line between two of them where they lie more than ``max_spacing_m`` apart),
  ``MAV_CMD_NAV_LAND`` (21) where it ends.  The outbound leg flies hub → destination, the
  return leg the reversed path at the inbound cruise height; the simulated UA lands at the
  destination between them, so a round trip is two missions (PX4 rejects a takeoff after
  a positioned item and ArduPilot stops a mission at its landing: one file cannot hold both
  legs).  Heights are relative to the take-off point (``MAV_FRAME_GLOBAL_RELATIVE_ALT``, 3;
  QGroundControl altitude mode 1, relative), i.e. the profile's heights above ground on
  flat ground; each mission's planned home is its takeoff point at AMSL altitude
  ``home_amsl_m`` (0 unless given: the pipeline has no terrain model).
* :func:`uastpr.inputs.qgc_plan.validate_plan` (the plan format's one home, which the route
  reader uses too) checks a plan against ``workflow/schemas/qgc_plan.schema.json`` (the
  documented format, checked against QGroundControl's loader), :func:`check_route_plan` the
  command sequence above, and :func:`px4_mission_errors` and
  :func:`ardupilot_copter_mission_errors` the rules the two autopilots apply to a mission
  they are sent (PX4's ``FeasibilityChecker``; ArduPilot's ``AP_Mission`` and Copter's
  auto mode), so that every plan written is one each of them flies.

This module knows nothing of Snakemake; :func:`uastpr.stages.indicators.export_he_routes`
reads the files and writes the outputs.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence

import geopandas as gpd
import numpy as np
import pandas as pd

from ..inputs.qgc_plan import (
    MAV_AUTOPILOT_PX4,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_TYPE_QUADROTOR,
    QGC_ALTITUDE_RELATIVE,
    validate_plan,
)
from ..physics.grid import lonlat_transformer
from ..physics.profile import leg_waypoints
from ..physics.ua import FlightHeights, UAType
from ..planning.plan import ratio_tag

#: The legs of a delivery, each one mission: hub to destination, destination to hub.
MISSION_LEGS = ("outbound", "return")
#: The mission legs a route's ``legs`` value (:data:`uastpr.physics.profile.LEGS`) flies.
LEGS_FLOWN = {"round_trip": MISSION_LEGS, "outbound": ("outbound",), "return": ("return",)}
#: Largest horizontal distance (m) between consecutive mission items written: PX4's
#: ``MIS_DIST_WPS`` (default 900 m) rejects a mission with two items further apart.
MAX_WAYPOINT_SPACING_M = 500.0

#: Columns of the route table, in order (the geometry follows).
ROUTE_COLUMNS = ("route_id", "ratio", "dest_id", "flights_per_year", "ua_type", "length_m", "duration_s", "n_runs",
                 "cgrf", "cgrf_ci95_lo", "cgrf_ci95_hi", "cgrfh", "cgrfh_ci95_lo", "cgrfh_ci95_hi",
                 "annual_cgr", "annual_cgr_share", "plan_outbound", "plan_return")

#: Columns :func:`route_table` needs in the risk table (others, e.g. new interval columns, are ignored).
RISK_COLUMNS = ("flight_id", "weight", "duration_s", "cgrf", "cgrf_var")


def route_id(ratio, dest_id: int) -> str:
    """The id of the route of ``ratio`` to destination ``dest_id``: ``"r1-4_d17"`` (also its plans' file stem)."""
    return f"r{ratio_tag(ratio)}_d{int(dest_id)}"


def route_table(paths: gpd.GeoDataFrame, risk: pd.DataFrame, ratio, ua_names: Sequence[str] | None = None,
                ua_type: str | None = None) -> gpd.GeoDataFrame:
    """One row per route of ``ratio`` (columns :data:`ROUTE_COLUMNS`), in the CRS of ``paths``.

    ``paths``: the planned paths (``dest_id``, ``ratio``, ``length_m``, LineStrings; other
    ratios are dropped); ``risk``: their simulation's per-path table (``flight_id`` = the
    destination's ``dest_id``, ``weight`` = flights per year, ``duration_s``, ``cgrf``,
    ``cgrf_var``; the UA type from ``ua_name`` if present, else ``ua_type`` indexing
    ``ua_names``, else the ``ua_type`` argument).  A path without a risk row, or the
    reverse, is an error naming both.
    """
    if paths.crs is None:
        raise ValueError("paths have no CRS: cannot place the routes on the globe")
    missing = [c for c in RISK_COLUMNS if c not in risk.columns]
    if missing:
        raise ValueError(f"risk table lacks columns {missing} (needs {list(RISK_COLUMNS)})")
    p = paths[paths["ratio"] == str(ratio)].sort_values("dest_id")
    if p.empty:
        raise ValueError(f"no paths for ratio {ratio}")
    r = risk.set_index("flight_id")
    ids = p["dest_id"].to_numpy()
    unknown = sorted(set(ids) - set(r.index))
    extra = sorted(set(r.index) - set(ids))
    if unknown or extra:
        raise ValueError(f"ratio {ratio}: paths without a risk row (dest_id {unknown[:5]}) or risk rows without a "
                         f"path (flight_id {extra[:5]})")
    r = r.loc[ids]
    if "ua_name" in r.columns:
        ua = r["ua_name"].astype(str).to_numpy()
    elif "ua_type" in r.columns and ua_names is not None:
        ua = np.asarray(ua_names, dtype=object)[r["ua_type"].to_numpy(dtype=int)]
    elif ua_type is not None:
        ua = np.full(len(r), ua_type, dtype=object)
    else:
        raise ValueError("risk table has no ua_name and no ua_type with ua_names, and no ua_type was given")
    rid = [route_id(ratio, d) for d in ids]
    # the tag ("1-4"), not the label ("1:4"): GIS readers take "4:1" for a time of day
    table = {"route_id": rid, "ratio": ratio_tag(ratio), "dest_id": ids.astype(int), "ua_type": ua,
             "length_m": p["length_m"].to_numpy(dtype=float), **_risk_columns(r)}
    table = {c: table[c] for c in ROUTE_COLUMNS[:-2]}
    table.update(_plan_columns(rid, ["round_trip"] * len(rid)))
    return gpd.GeoDataFrame(table, geometry=p.geometry.to_numpy(), crs=p.crs)


def _risk_columns(r: pd.DataFrame) -> dict[str, np.ndarray]:
    """The risk columns of a route table from its routes' rows of a simulation's per-path table
    (in route order): flights per year, duration, runs, CGRf and CGRfh with 95 % intervals, the
    annual CGR and its share."""
    hours = r["duration_s"].to_numpy(dtype=float) / 3600.0
    cgrf = r["cgrf"].to_numpy(dtype=float)
    se = np.sqrt(np.maximum(r["cgrf_var"].to_numpy(dtype=float), 0.0))
    w = r["weight"].to_numpy(dtype=float)
    annual = w * cgrf
    total = float(annual.sum())
    return {
        "flights_per_year": w,
        "duration_s": r["duration_s"].to_numpy(dtype=float),
        "n_runs": r["n_runs"].to_numpy(dtype=int) if "n_runs" in r.columns else np.full(len(r), -1),
        "cgrf": cgrf,
        "cgrf_ci95_lo": cgrf - 1.96 * se,
        "cgrf_ci95_hi": cgrf + 1.96 * se,
        "cgrfh": cgrf / hours,
        "cgrfh_ci95_lo": (cgrf - 1.96 * se) / hours,
        "cgrfh_ci95_hi": (cgrf + 1.96 * se) / hours,
        "annual_cgr": annual,
        "annual_cgr_share": annual / total if total > 0 else np.zeros(len(r)),
    }


#: Columns of the operator's route table (:func:`operation_route_table`), in order.
OPERATION_ROUTE_COLUMNS = ("route_id", "hub", "legs", "flights_per_year", "ua_type", "payload_kg", "cruise_height_m",
                           "length_m", "duration_s", "n_runs", "cgrf", "cgrf_ci95_lo", "cgrf_ci95_hi", "cgrfh",
                           "cgrfh_ci95_lo", "cgrfh_ci95_hi", "annual_cgr", "annual_cgr_share", "plan_outbound",
                           "plan_return")


def _plan_columns(route_ids, legs) -> dict[str, list]:
    """``plan_outbound`` and ``plan_return``: per route the path of its mission of that leg
    (``plans/<leg>/<route_id>.plan``), None where the route does not fly it."""
    return {f"plan_{leg}": [f"plans/{leg}/{rid}.plan" if leg in LEGS_FLOWN[lg] else None
                            for rid, lg in zip(route_ids, legs)] for leg in MISSION_LEGS}


def operation_route_table(routes: gpd.GeoDataFrame, risk: pd.DataFrame) -> gpd.GeoDataFrame:
    """One row per operator route (columns :data:`OPERATION_ROUTE_COLUMNS`), in the CRS of ``routes``.

    ``routes``: :func:`uastpr.inputs.routes_in.read_routes`' table; ``risk``: the simulation's per-path
    table (``flight_id`` = the route's ``flight_id``).  ``route_id`` is the route's name (and
    its plans' file stem); ``cruise_height_m`` is NaN where the route flies the profile's.
    """
    if routes.crs is None:
        raise ValueError("routes have no CRS: cannot place the routes on the globe")
    missing = [c for c in RISK_COLUMNS if c not in risk.columns]
    if missing:
        raise ValueError(f"risk table lacks columns {missing} (needs {list(RISK_COLUMNS)})")
    r = risk.set_index("flight_id")
    ids = routes["flight_id"].to_numpy()
    unknown = sorted(set(routes["route"][~np.isin(ids, r.index)]))
    if unknown or len(r) != len(routes):
        raise ValueError(f"routes without a risk row ({unknown[:5]}) or {len(r)} risk rows for {len(routes)} routes")
    cols = _risk_columns(r.loc[ids])
    if not np.allclose(cols["flights_per_year"], routes["flights_per_year"].to_numpy(dtype=float), rtol=1e-12):
        raise ValueError("the risk table's flights per year differ from the routes': a stale simulation?")
    legs = routes["legs"].astype(str).to_numpy() if "legs" in routes.columns else np.full(len(routes), "round_trip")
    table = {"route_id": routes["route"].astype(str).to_numpy(), "hub": routes["hub"].astype(str).to_numpy(),
             "legs": legs,
             "ua_type": routes["ua_type"].astype(str).to_numpy(),
             "payload_kg": routes["payload_kg"].to_numpy(dtype=float),
             "cruise_height_m": routes["cruise_height_m"].to_numpy(dtype=float),
             "length_m": routes["length_m"].to_numpy(dtype=float), **cols}
    table = {c: table[c] for c in OPERATION_ROUTE_COLUMNS[:-2]}
    table.update(_plan_columns(table["route_id"], legs))
    return gpd.GeoDataFrame(table, geometry=routes.geometry.to_numpy(), crs=routes.crs)


def write_routes(table: gpd.GeoDataFrame, plans: Mapping[str, Mapping[str, dict]], geojson_path, plans_dir) -> None:
    """Write a route table as GeoJSON (:func:`routes_feature_collection`) and its plans
    (``route_id`` → leg → plan, :func:`route_plans`) as ``plans_dir/<leg>/<route_id>.plan``,
    each validated (schema, command sequence, PX4 and ArduPilot rules), both atomically."""
    from ..io import atomic_path, write_leg_files

    def files():
        for rid in table["route_id"]:
            for leg, plan in plans[rid].items():
                name = f"{leg}/{rid}.plan"
                validate_plan(plan, name)
                check_route_plan(plan, name)
                errors = px4_mission_errors(plan) + ardupilot_copter_mission_errors(plan)
                if errors:
                    raise ValueError(f"{name}: an autopilot would refuse it: {'; '.join(errors)}")
                yield leg, rid, ".plan", dumps(plan)

    write_leg_files(plans_dir, files(), MISSION_LEGS)
    with atomic_path(geojson_path) as tmp:
        tmp.write_text(dumps(routes_feature_collection(table)))


def routes_feature_collection(routes: gpd.GeoDataFrame) -> dict:
    """The routes of :func:`route_table` as an RFC 7946 GeoJSON FeatureCollection (dict).

    Geometry in WGS 84 (EPSG:4326) as [longitude, latitude], full double precision; the
    properties are the table's columns.  No ``crs`` member (RFC 7946 §4).
    """
    if routes.crs is None:
        raise ValueError("routes have no CRS")
    tr = lonlat_transformer(routes.crs)
    features = []
    props = [c for c in routes.columns if c != routes.geometry.name]
    for row, geom in zip(routes[props].itertuples(index=False), routes.geometry):
        xy = np.asarray(geom.coords)[:, :2]
        lon, lat = tr.transform(xy[:, 0], xy[:, 1])
        features.append({
            "type": "Feature",
            "id": row.route_id,
            "properties": {k: _plain(v) for k, v in zip(props, row)},
            "geometry": {"type": "LineString", "coordinates": [[float(a), float(b)] for a, b in zip(lon, lat)]},
        })
    return {"type": "FeatureCollection", "features": features}


def _plain(v):
    """A JSON value from a table cell (numpy scalars to Python, NaN to null)."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def _item(command: int, lat: float, lon: float, alt_m: float, jump_id: int, param1: float = 0.0) -> dict:
    """A SimpleItem of a navigation command at (lat, lon) and ``alt_m`` above home."""
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": alt_m,
        "AltitudeMode": QGC_ALTITUDE_RELATIVE,
        "autoContinue": True,
        "command": command,
        "doJumpId": jump_id,
        "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
        # param4 (yaw) NaN: the autopilot keeps its own heading logic
        "params": [param1, 0.0, 0.0, None, lat, lon, alt_m],
        "type": "SimpleItem",
    }


def _densify(xy: np.ndarray, z: np.ndarray, max_spacing_m: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Points added on the straight 3D line between consecutive points more than
    ``max_spacing_m`` apart horizontally (evenly, the fewest that bring every gap under it)."""
    if max_spacing_m is None:
        return xy, z
    if not max_spacing_m > 0:
        raise ValueError(f"max_spacing_m is {max_spacing_m}; expected a positive distance in m")
    out_xy, out_z = [xy[:1]], [z[:1]]
    for k in range(1, len(xy)):
        n = max(1, int(np.ceil(np.hypot(*(xy[k] - xy[k - 1])) / max_spacing_m)))
        f = np.arange(1, n + 1)[:, None] / n
        out_xy.append(xy[k - 1] + f * (xy[k] - xy[k - 1]))
        out_z.append(z[k - 1] + f[:, 0] * (z[k] - z[k - 1]))
        out_xy[-1][-1], out_z[-1][-1] = xy[k], z[k]  # the given point exactly
    return np.concatenate(out_xy), np.concatenate(out_z)


def route_plan(line_xy: np.ndarray, crs, ua: UAType, heights: FlightHeights, *, leg: str = "outbound",
               max_spacing_m: float | None = MAX_WAYPOINT_SPACING_M,
               firmware_type: int = MAV_AUTOPILOT_PX4, vehicle_type: int = MAV_TYPE_QUADROTOR,
               home_amsl_m: float = 0.0) -> dict:
    """The QGroundControl plan (dict) of one ``leg`` (:data:`MISSION_LEGS`) of a delivery along
    ``line_xy`` (n, 2) in ``crs``, hub first.

    Items: takeoff where the leg starts to ``hover_height_m``; a waypoint at every point of
    :func:`uastpr.physics.profile.leg_waypoints` after the first, at its height (and, with
    ``max_spacing_m``, at points on the straight 3D line between two of them that lie further
    apart); land where the leg ends.  The outbound leg flies hub → destination, the return
    leg destination → hub at the inbound cruise height; the planned home is the takeoff
    point.  ``ua`` gives the speeds: ``cruise_speed_ms`` becomes ``cruiseSpeed`` and
    ``hoverSpeed``.
    """
    if leg not in MISSION_LEGS:
        raise ValueError(f"leg is {leg!r}; expected one of {list(MISSION_LEGS)}")
    tr = lonlat_transformer(crs)
    hover = float(heights.hover_height_m)
    wp = leg_waypoints(line_xy, ua, heights, inbound=leg == "return")
    xy, z = _densify(wp["xy"], wp["z_m"], max_spacing_m)
    lon, lat = tr.transform(xy[:, 0], xy[:, 1])
    items = [_item(MAV_CMD_NAV_TAKEOFF, float(lat[0]), float(lon[0]), hover, 1)]
    for k in range(1, len(lat)):
        items.append(_item(MAV_CMD_NAV_WAYPOINT, float(lat[k]), float(lon[k]), float(z[k]), len(items) + 1))
    items.append(_item(MAV_CMD_NAV_LAND, float(lat[-1]), float(lon[-1]), 0.0, len(items) + 1))
    speed = float(ua.cruise_speed_ms)
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "mission": {
            "version": 2,
            "firmwareType": int(firmware_type),
            "vehicleType": int(vehicle_type),
            "cruiseSpeed": speed,
            "hoverSpeed": speed,
            "globalPlanAltitudeMode": QGC_ALTITUDE_RELATIVE,
            "plannedHomePosition": [float(lat[0]), float(lon[0]), float(home_amsl_m)],
            "items": items,
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


def route_plans(line_xy: np.ndarray, crs, ua: UAType, heights: FlightHeights, *, legs: str = "round_trip",
                **kwargs) -> dict[str, dict]:
    """The missions of a route that flies ``legs`` (``round_trip``, ``outbound``, ``return``):
    mission leg → :func:`route_plan`; one delivery as the crash simulation flies it."""
    if legs not in LEGS_FLOWN:
        raise ValueError(f"legs is {legs!r}; expected one of {list(LEGS_FLOWN)}")
    return {leg: route_plan(line_xy, crs, ua, heights, leg=leg, **kwargs) for leg in LEGS_FLOWN[legs]}


def check_route_plan(plan: dict, name: str = "plan") -> None:
    """Raise ``ValueError`` unless the mission is one leg: takeoff, waypoints, land."""
    cmds = [it.get("command") for it in plan["mission"]["items"]]
    if not cmds or cmds[0] != MAV_CMD_NAV_TAKEOFF:
        got = cmds[0] if cmds else "nothing"
        raise ValueError(f"{name}: item 1 is command {got}, expected takeoff ({MAV_CMD_NAV_TAKEOFF})")
    k = 1
    while k < len(cmds) and cmds[k] == MAV_CMD_NAV_WAYPOINT:
        k += 1
    if k == 1 or k != len(cmds) - 1 or cmds[k] != MAV_CMD_NAV_LAND:
        got = f"command {cmds[k]}" if k < len(cmds) else "the end"
        raise ValueError(f"{name}: item {k + 1} is {got}, expected waypoints ({MAV_CMD_NAV_WAYPOINT}) then one land "
                         f"({MAV_CMD_NAV_LAND}) as the last item")


# ------------------------------------------------------------------------------ autopilot rules
#
# What the autopilots check in a mission they are sent, for a multicopter, written from their
# public source: PX4's src/modules/navigator/MissionFeasibility/FeasibilityChecker.cpp (with the
# defaults of its parameters NAV_ACC_RAD, MIS_DIST_1WP, MIS_DIST_WPS, MIS_TKO_LAND_REQ), and
# ArduPilot's libraries/AP_Mission (starts_with_takeoff_cmd, continue_after_land) as ArduCopter's
# auto mode applies it.  MAV_CMD numbers from the MAVLink common message set.

#: PX4 navigator commands a mission may hold (FeasibilityChecker::checkMissionItemValidity; the
#: camera, gimbal and ROI commands of that list are left out here, as none is written).
PX4_SUPPORTED_COMMANDS = frozenset({
    0,      # NAV_CMD_IDLE
    16,     # MAV_CMD_NAV_WAYPOINT
    17,     # MAV_CMD_NAV_LOITER_UNLIM
    19,     # MAV_CMD_NAV_LOITER_TIME
    20,     # MAV_CMD_NAV_RETURN_TO_LAUNCH
    21,     # MAV_CMD_NAV_LAND
    22,     # MAV_CMD_NAV_TAKEOFF
    31,     # MAV_CMD_NAV_LOITER_TO_ALT
    84,     # MAV_CMD_NAV_VTOL_TAKEOFF
    85,     # MAV_CMD_NAV_VTOL_LAND
    93,     # MAV_CMD_NAV_DELAY
    177,    # MAV_CMD_DO_JUMP
    178,    # MAV_CMD_DO_CHANGE_SPEED
    179,    # MAV_CMD_DO_SET_HOME
    183,    # MAV_CMD_DO_SET_SERVO
    189,    # MAV_CMD_DO_LAND_START
    211,    # MAV_CMD_DO_GRIPPER
    4501,   # MAV_CMD_CONDITION_GATE
    42600,  # MAV_CMD_DO_WINCH
})
#: Commands PX4's checkTakeoff does not count as an item with a position (of those above).
_PX4_NO_POSITION = frozenset({0, 93, 177, 178, 179, 183, 189})
#: Commands that carry a position (PX4's MissionBlock::item_contains_position, of those above).
_WITH_POSITION = frozenset({16, 17, 19, 21, 22, 31, 84, 85, 4501})
#: PX4 parameter defaults the checks read (multicopter).
PX4_DEFAULT_PARAMS = {"NAV_ACC_RAD": 10.0, "MIS_DIST_1WP": 900.0, "MIS_DIST_WPS": 900.0, "MIS_TKO_LAND_REQ": 0}
#: The sphere PX4 measures distances on (get_distance_to_next_waypoint, CONSTANTS_RADIUS_OF_EARTH).
_PX4_EARTH_RADIUS_M = 6371000.0


def _px4_distance_m(lat0, lon0, lat1, lon1) -> float:
    """PX4's get_distance_to_next_waypoint: great-circle distance (m) on its sphere."""
    la0, la1 = np.radians(lat0), np.radians(lat1)
    dlat, dlon = la1 - la0, np.radians(lon1 - lon0)
    a = np.sin(dlat / 2) ** 2 + np.sin(dlon / 2) ** 2 * np.cos(la0) * np.cos(la1)
    return float(_PX4_EARTH_RADIUS_M * 2 * np.arctan2(np.sqrt(a), np.sqrt(1 - a)))


def px4_mission_errors(plan: dict, params: Mapping | None = None) -> list[str]:
    """The reasons PX4 would reject ``plan``'s mission for a multicopter (empty: it accepts it).

    Checks, as PX4's FeasibilityChecker does with ``params`` (default
    :data:`PX4_DEFAULT_PARAMS`): every command supported; not starting with a landing; a
    takeoff at least 1 m above the acceptance radius (``NAV_ACC_RAD``; PX4 reads no radius from
    a takeoff item) and before every item with a position; the first item with a position
    within ``MIS_DIST_1WP`` of home and consecutive ones within ``MIS_DIST_WPS`` (0 or less:
    not checked); a takeoff and/or landing as ``MIS_TKO_LAND_REQ`` asks; a relative altitude
    only with a home altitude.
    """
    p = {**PX4_DEFAULT_PARAMS, **(params or {})}
    items = plan["mission"]["items"]
    home = plan["mission"].get("plannedHomePosition") or [None, None, None]
    errors = []
    seen_position = has_takeoff = has_land = False
    last = None
    for k, it in enumerate(items, start=1):
        cmd, prm = it.get("command"), it.get("params") or [None] * 7
        if cmd not in PX4_SUPPORTED_COMMANDS:
            errors.append(f"item {k}: unsupported command {cmd}")
            continue
        if k == 1 and cmd == MAV_CMD_NAV_LAND:
            errors.append("item 1: starts with landing")
        relative = it.get("frame") in (MAV_FRAME_GLOBAL_RELATIVE_ALT, 6)  # GLOBAL_RELATIVE_ALT(_INT)
        if cmd in _WITH_POSITION and relative and home[2] is None:
            errors.append(f"item {k}: relative altitude without a home altitude")
        if cmd == MAV_CMD_NAV_TAKEOFF:
            has_takeoff = True
            alt = float(prm[6]) if relative else float(prm[6]) - float(home[2] or 0.0)
            if alt - 1.0 < p["NAV_ACC_RAD"]:
                errors.append(f"item {k}: takeoff altitude {alt:g} m too low (minimum {p['NAV_ACC_RAD'] + 1:g} m)")
            if seen_position:
                errors.append(f"item {k}: takeoff not first waypoint item")
        has_land |= cmd == MAV_CMD_NAV_LAND
        seen_position |= cmd not in _PX4_NO_POSITION
        if cmd in _WITH_POSITION:
            lat, lon = float(prm[4]), float(prm[5])
            if last is None and p["MIS_DIST_1WP"] > 0 and home[0] is not None:
                d = _px4_distance_m(home[0], home[1], lat, lon)
                if d >= p["MIS_DIST_1WP"]:
                    errors.append(f"item {k}: first waypoint too far away: {d:.0f} m (maximum {p['MIS_DIST_1WP']:g} m)")
            if last is not None and p["MIS_DIST_WPS"] > 0:
                d = _px4_distance_m(*last, lat, lon)
                if d > p["MIS_DIST_WPS"]:
                    errors.append(f"item {k}: distance between waypoints too far: {d:.0f} m "
                                  f"(maximum {p['MIS_DIST_WPS']:g} m)")
            last = (lat, lon)
    need = int(p["MIS_TKO_LAND_REQ"])
    if need in (1, 3) and not has_takeoff:
        errors.append("takeoff waypoint required (MIS_TKO_LAND_REQ)")
    if need in (2, 3) and not has_land:
        errors.append("landing waypoint required (MIS_TKO_LAND_REQ)")
    if need == 4 and has_takeoff != has_land:
        errors.append("takeoff and landing: both or neither (MIS_TKO_LAND_REQ 4)")
    return errors


#: ArduCopter's mission commands (AP_Mission / Copter mode_auto), of the common set.
ARDUCOPTER_SUPPORTED_COMMANDS = frozenset({16, 17, 18, 19, 20, 21, 22, 82, 92, 93, 94, 112, 113, 114, 115, 177, 178,
                                           179, 181, 183, 211, 42600})
#: Navigation commands (ArduPilot's is_nav_cmd: the ids up to MAV_CMD_NAV_LAST, 95).
_AP_NAV_LAST = 95
#: Frames ArduPilot takes a mission item's location in: global, relative, terrain (and _INT).
ARDUPILOT_FRAMES = frozenset({0, 3, 5, 6, 10, 11})


def ardupilot_copter_mission_errors(plan: dict) -> list[str]:
    """The reasons ArduCopter would not fly ``plan``'s mission as written (empty: it does).

    Checks: every command supported by Copter and every frame one it takes a location in;
    the first navigation command (skipping ``NAV_DELAY``, as ``starts_with_takeoff_cmd``
    does) a takeoff, else auto mode refuses to start from the ground ("Missing Takeoff
    Cmd"); no navigation command after a landing, which with ``MIS_OPTIONS``' continue-after-
    land bit unset (the default) disarms the copter and stops the mission there.
    """
    items = plan["mission"]["items"]
    errors = []
    nav = [(k, it.get("command")) for k, it in enumerate(items, start=1)
           if isinstance(it.get("command"), int) and it.get("command") <= _AP_NAV_LAST]
    for k, it in enumerate(items, start=1):
        if it.get("command") not in ARDUCOPTER_SUPPORTED_COMMANDS:
            errors.append(f"item {k}: command {it.get('command')} not supported by Copter")
        if it.get("frame") not in ARDUPILOT_FRAMES:
            errors.append(f"item {k}: frame {it.get('frame')} not a location frame")
    first = next((c for _, c in nav if c != 93), None)
    if first != MAV_CMD_NAV_TAKEOFF:
        errors.append(f"the first navigation command is {first}, not a takeoff: auto mode will not start from the "
                      "ground (Missing Takeoff Cmd)")
    lands = [k for k, c in nav if c == MAV_CMD_NAV_LAND]
    if lands and any(k > lands[0] for k, _ in nav):
        errors.append(f"item {lands[0]}: a landing with navigation items after it: the copter disarms there and "
                      "never flies them (MIS_OPTIONS continue-after-land unset)")
    return errors


def dumps(obj: dict) -> str:
    """JSON text of a plan or feature collection (no NaN; full float precision)."""
    return json.dumps(obj, indent=2, allow_nan=False) + "\n"
