"""The operator's own network stage (``workflow/rules/operation.smk``): routes in, their crash
Monte Carlo, their indicators and their routes out.

The routes (:mod:`uastpr.inputs.routes_in`) are flown as He's shared paths are: each route is one
path with ``flights_per_year`` flights, ``simulation.he_runs_per_second`` runs per second of
its round trip, an hour of the wind record drawn per run (:func:`uastpr.stages.simulate.he_wind_hours`),
its runs keyed by the route's flight id (a hash of its name), so a route's runs do not change
when another route is added.  Each route flies its own UA type, payload and cruise height, and
its round trip or one of its legs (``legs``: :func:`uastpr.physics.profile.one_leg`).
"""

from __future__ import annotations

import logging

import geopandas as gpd
import numpy as np
import pandas as pd

from ..io import atomic_path
from ..physics.profile import build_profiles, one_leg
from ..planning.paths_io import polylines
from ..settings import heights, intent_settings, route_source, ua_types
from .indicators import reduce_simulation
from .simulate import he_wind_hours, read_population_at_risk, simulate_paths

log = logging.getLogger(__name__)



def _legs(row) -> str:
    """The legs a route row flies (a routes table without the column: the round trip)."""
    legs = getattr(row, "legs", None)
    return "round_trip" if legs is None or (isinstance(legs, float) and np.isnan(legs)) else str(legs)


def ingest_routes(inputs, outputs, *, cfg: dict, repo: str) -> None:
    """The operator's routes (``operation.routes``), checked, in the analysis CRS, to a GeoPackage."""
    from ..inputs.routes_in import read_operation_routes

    routes = read_operation_routes(route_source(cfg, repo))
    with atomic_path(outputs["routes"]) as tmp:
        routes.to_file(tmp, layer="routes", driver="GPKG", engine="pyogrio")
    log.info("%d routes from %d hubs, %.0f flights a year, %.1f km of routes", len(routes), routes["hub"].nunique(),
             routes["flights_per_year"].sum(), routes["length_m"].sum() / 1000)


def simulate_operation(inputs, outputs, *, cfg: dict) -> None:
    """Every run of every route (one thread), each run's impact kept, to a Zarr store."""
    routes = gpd.read_file(inputs["routes"], layer="routes", engine="pyogrio")
    hours = he_wind_hours(pd.read_parquet(inputs["wind"]), cfg["wind"])
    pop, grid = read_population_at_risk(inputs["population"], inputs.get("shelter"), cfg)
    types, base = ua_types(cfg), heights(cfg["profile"])
    names = [u.name for u in types]
    ua_by_name = {u.name: u for u in types}
    flown = []
    for row, line in zip(routes.itertuples(index=False), polylines(routes)):
        ua = ua_by_name[row.ua_type]
        prof = one_leg(build_profiles([line], np.array([row.payload_kg]), ua, base.with_cruise(row.cruise_height_m)),
                       _legs(row))
        flown.append((prof, 0, ua))
    per_path = {"flight_id": routes["flight_id"].to_numpy(dtype=np.int64),
                "weight": routes["flights_per_year"].to_numpy(dtype=float),
                "planform_m2": np.array([ua_by_name[u].planform_area_m2 for u in routes["ua_type"]], dtype=float),
                "ua_type": np.array([names.index(u) for u in routes["ua_type"]], dtype=np.int8)}
    res = simulate_paths(flown, per_path, pop, grid, hours, cfg, outputs["store"], {"kind": "operation"})
    log.info("%d routes: annual CGR %.4g", len(routes), float(np.sum(res.weight * res.cgrf)))


def reduce_operation(inputs, outputs, *, cfg: dict, service_radius_m: float) -> dict:
    """The operation's store reduced to its IR map, per-route table and indicators."""
    return reduce_simulation([inputs["store"]], inputs["population"], cfg, service_radius_m, outputs,
                             inputs.get("service_areas"))


def export_operation_routes(inputs, outputs, *, cfg: dict) -> None:
    """The operator's routes out: ``routes.geojson`` (EPSG:4326, per route its hub, flights, UA
    type, length, CGRf and CGRfh with 95 % intervals) and per route one QGroundControl ``.plan``
    mission per leg it flies, ``plans/outbound/<route>.plan`` and ``plans/return/<route>.plan``, and
    its ASTM F3548-21 operational intents in the same layout, ``intents/<leg>/<route>.json``."""
    from ..outputs import routes_io
    from ..outputs.intents import route_intents, write_intents

    routes = gpd.read_file(inputs["routes"], layer="routes", engine="pyogrio")
    risk = pd.read_parquet(inputs["table"])
    table = routes_io.operation_route_table(routes, risk)
    ua_by_name = {u.name: u for u in ua_types(cfg)}
    base = heights(cfg["profile"])
    plans = {row.route_id: routes_io.route_plans(np.asarray(geom.coords)[:, :2], table.crs, ua_by_name[row.ua_type],
                                                 base.with_cruise(row.cruise_height_m), legs=_legs(row))
             for row, geom in zip(table.itertuples(index=False), table.geometry)}
    routes_io.write_routes(table, plans, outputs["geojson"], outputs["plans"])
    write_intents(route_intents(table, intent_settings(cfg), ua_by_name,
                                lambda row: base.with_cruise(row.cruise_height_m),
                                lambda row: routes_io.LEGS_FLOWN[_legs(row)]), outputs["intents"])
    log.info("%d routes written (GeoJSON, QGroundControl plans, F3548 intents); CGRfh %.3g-%.3g per flight hour",
             len(table),
             float(table["cgrfh"].min()), float(table["cgrfh"].max()))
