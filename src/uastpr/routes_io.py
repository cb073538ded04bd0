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
* :func:`route_plan` builds a QGroundControl ``.plan`` mission of one delivery round trip
  along the nominal profile of :mod:`uastpr.profile`: ``MAV_CMD_NAV_TAKEOFF`` (22) at the
  hub to the hover height, ``MAV_CMD_NAV_WAYPOINT`` (16) at every vertex of the path and
  where the climb ends and the descent starts between vertices, at the profile's height
  there, ``MAV_CMD_NAV_LAND`` (21) at the destination; then (``round_trip``, the default)
  a takeoff there, the return leg reversed at the inbound cruise height, and a landing at
  the hub.  Heights are relative to the take-off point (``MAV_FRAME_GLOBAL_RELATIVE_ALT``,
  3; QGroundControl altitude mode 1, relative), i.e. the profile's heights above ground
  on flat ground; the planned home position's AMSL altitude is ``home_amsl_m`` (0 unless
  given: the pipeline has no terrain model).
* :func:`validate_plan` checks a plan against ``workflow/schemas/qgc_plan.schema.json``
  (the documented format, checked against QGroundControl's loader) and
  :func:`check_route_plan` the command sequence above.

This module knows nothing of Snakemake; :func:`uastpr.stages.indicators.export_he_routes`
reads the files and writes the outputs.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from functools import lru_cache
from pathlib import Path

import geopandas as gpd
import jsonschema
import numpy as np
import pandas as pd

from .grid import lonlat_transformer
from .plan import ratio_tag
from .profile import leg_waypoints

#: The JSON Schema of the QGroundControl plan format.
PLAN_SCHEMA_PATH = Path(__file__).resolve().parents[2] / "workflow" / "schemas" / "qgc_plan.schema.json"

#: MAVLink commands and frame used in the missions.
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
#: QGroundControlQmlGlobal::AltitudeFrame value of heights relative to home.
QGC_ALTITUDE_RELATIVE = 1
#: MAV_AUTOPILOT_PX4 and MAV_TYPE_QUADROTOR: what the missions are written for by default.
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_QUADROTOR = 2

#: Columns of the route table, in order (the geometry follows).
ROUTE_COLUMNS = ("route_id", "ratio", "dest_id", "flights_per_year", "ua_type", "length_m", "duration_s", "n_runs",
                 "cgrf", "cgrf_ci95_lo", "cgrf_ci95_hi", "cgrfh", "cgrfh_ci95_lo", "cgrfh_ci95_hi",
                 "annual_cgr", "annual_cgr_share", "plan")

#: Columns :func:`route_table` needs in the risk table (others, e.g. new interval columns, are ignored).
RISK_COLUMNS = ("flight_id", "weight", "duration_s", "cgrf", "cgrf_var")


def route_id(ratio, dest_id: int) -> str:
    """The id of the route of ``ratio`` to destination ``dest_id``: ``"r1-4_d17"`` (also its plan's file stem)."""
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
    table = {"route_id": rid, "ratio": str(ratio), "dest_id": ids.astype(int), "ua_type": ua,
             "length_m": p["length_m"].to_numpy(dtype=float), **_risk_columns(r)}
    table = {c: table[c] for c in ROUTE_COLUMNS[:-1]}
    table["plan"] = [f"plans/{i}.plan" for i in rid]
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
                           "cgrfh_ci95_lo", "cgrfh_ci95_hi", "annual_cgr", "annual_cgr_share", "plan")


def operation_route_table(routes: gpd.GeoDataFrame, risk: pd.DataFrame) -> gpd.GeoDataFrame:
    """One row per operator route (columns :data:`OPERATION_ROUTE_COLUMNS`), in the CRS of ``routes``.

    ``routes``: :func:`uastpr.routes_in.read_routes`' table; ``risk``: the simulation's per-path
    table (``flight_id`` = the route's ``flight_id``).  ``route_id`` is the route's name (and
    its plan's file stem); ``cruise_height_m`` is NaN where the route flies the profile's.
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
    table = {c: table[c] for c in OPERATION_ROUTE_COLUMNS[:-1]}
    table["plan"] = [f"plans/{i}.plan" for i in table["route_id"]]
    return gpd.GeoDataFrame(table, geometry=routes.geometry.to_numpy(), crs=routes.crs)


def write_routes(table: gpd.GeoDataFrame, plans: Mapping[str, dict], geojson_path, plans_dir) -> None:
    """Write a route table as GeoJSON (:func:`routes_feature_collection`) and its plans
    (``route_id`` → plan) as ``plans_dir/<route_id>.plan``, each validated, both atomically."""
    import shutil

    from .io import atomic_path
    from .names import child_path

    plans_dir = Path(plans_dir)
    with atomic_path(plans_dir) as tmp:
        tmp.mkdir()
        for rid in table["route_id"]:
            path = child_path(tmp, rid, ".plan")  # refuses a route id that would leave the folder
            validate_plan(plans[rid], f"{rid}.plan")
            check_route_plan(plans[rid], f"{rid}.plan")
            path.write_text(dumps(plans[rid]))
        if plans_dir.exists():
            shutil.rmtree(plans_dir)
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


def route_plan(line_xy: np.ndarray, crs, ua: Mapping, profile_cfg: Mapping, *, round_trip: bool = True,
               legs: str | None = None,
               firmware_type: int = MAV_AUTOPILOT_PX4, vehicle_type: int = MAV_TYPE_QUADROTOR,
               home_amsl_m: float = 0.0) -> dict:
    """A QGroundControl plan (dict) of one delivery flight along ``line_xy`` (n, 2) in ``crs``.

    Items: takeoff at the hub to ``hover_height_m``; a waypoint at every point of
    :func:`uastpr.profile.leg_waypoints` after the first (the hub), at its height; land at
    the destination.  With ``round_trip`` the same follows for the return leg (takeoff at
    the destination, the reversed path at the inbound cruise height, land at the hub), so
    one plan is one delivery as the crash simulation flies it.  ``legs`` (``round_trip``,
    ``outbound``, ``return``; None: ``round_trip`` as that flag says) picks the legs of an
    operator's route; a return-only mission's home is the destination.  ``ua`` gives the speeds:
    ``cruise_speed_ms`` becomes the plan's ``cruiseSpeed`` and ``hoverSpeed``.
    """
    tr = lonlat_transformer(crs)
    hover = float(profile_cfg["hover_height_m"])
    items: list[dict] = []
    legs = legs or ("round_trip" if round_trip else "outbound")
    flown = {"round_trip": (False, True), "outbound": (False,), "return": (True,)}[legs]
    for inbound in flown:
        wp = leg_waypoints(line_xy, ua, profile_cfg, inbound=inbound)
        lon, lat = tr.transform(wp["xy"][:, 0], wp["xy"][:, 1])
        items.append(_item(MAV_CMD_NAV_TAKEOFF, float(lat[0]), float(lon[0]), hover, len(items) + 1))
        for k in range(1, len(lat)):
            items.append(_item(MAV_CMD_NAV_WAYPOINT, float(lat[k]), float(lon[k]), float(wp["z_m"][k]),
                               len(items) + 1))
        items.append(_item(MAV_CMD_NAV_LAND, float(lat[-1]), float(lon[-1]), 0.0, len(items) + 1))
    start = line_xy[-1] if flown == (True,) else line_xy[0]  # a return-only mission starts at the destination
    home_lon, home_lat = tr.transform(float(start[0]), float(start[1]))
    speed = float(ua["cruise_speed_ms"])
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
            "plannedHomePosition": [float(home_lat), float(home_lon), float(home_amsl_m)],
            "items": items,
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }


@lru_cache(maxsize=1)
def plan_schema() -> dict:
    """The JSON Schema of the QGroundControl plan format (``workflow/schemas/qgc_plan.schema.json``)."""
    return json.loads(PLAN_SCHEMA_PATH.read_text())


def validate_plan(plan: dict, name: str = "plan") -> None:
    """Raise ``ValueError`` naming ``name`` and the first offending key when ``plan`` is not a valid QGC plan."""
    validator = jsonschema.Draft202012Validator(plan_schema())
    errors = sorted(validator.iter_errors(plan), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        where = "/".join(str(p) for p in e.absolute_path) or "(top level)"
        raise ValueError(f"{name}: not a QGroundControl plan: at {where}: {e.message}")


def check_route_plan(plan: dict, name: str = "plan") -> None:
    """Raise ``ValueError`` unless the mission is takeoff, waypoints, land (once, or twice for a round trip)."""
    cmds = [it.get("command") for it in plan["mission"]["items"]]
    legs, k = 0, 0
    while k < len(cmds):
        if cmds[k] != MAV_CMD_NAV_TAKEOFF:
            raise ValueError(f"{name}: item {k + 1} is command {cmds[k]}, expected takeoff ({MAV_CMD_NAV_TAKEOFF})")
        k += 1
        n_wp = 0
        while k < len(cmds) and cmds[k] == MAV_CMD_NAV_WAYPOINT:
            k, n_wp = k + 1, n_wp + 1
        if n_wp == 0 or k == len(cmds) or cmds[k] != MAV_CMD_NAV_LAND:
            got = cmds[k] if k < len(cmds) else "the end"
            raise ValueError(f"{name}: item {k + 1} is {got}, expected waypoints ({MAV_CMD_NAV_WAYPOINT}) then land "
                             f"({MAV_CMD_NAV_LAND})")
        k, legs = k + 1, legs + 1
    if legs not in (1, 2):
        raise ValueError(f"{name}: {legs} legs, expected 1 (outbound) or 2 (round trip)")


def dumps(obj: dict) -> str:
    """JSON text of a plan or feature collection (no NaN; full float precision)."""
    return json.dumps(obj, indent=2, allow_nan=False) + "\n"
