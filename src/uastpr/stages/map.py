"""Scenario map and route risk profiles (``workflow/rules/map.smk``).

* :func:`map_scenario` — one self-contained interactive HTML map of the scenario
  (:mod:`uastpr.outputs.webmap`): Blom IR raster with its contours, population, hub, the He routes
  of every ratio coloured by CGRfh, and, when given, the SORA footprints of each ratio.
* :func:`profile_he_routes` — per He route, the share of its CGRf per 100 m of track
  (:mod:`uastpr.risk.route_profile`), from the ratio's stored runs: a CSV of all routes;
* :func:`plot_route_profiles` — their small-multiples figure (a presentation rule: the
  scenario label reaches it, not the CSV).
"""

from __future__ import annotations

import logging

import geopandas as gpd
import numpy as np
import pandas as pd

from ..io import read_raster, write_csv
from ..outputs import map_layers, webmap
from ..outputs.routes_io import route_id
from ..physics.profile import build_profiles
from ..planning.paths_io import polylines, read_paths
from ..planning.plan import ratio_from_tag
from ..risk import route_profile, store
from ..settings import estimator_model, he_ua_type, heights
from .simulate import read_population_at_risk

log = logging.getLogger(__name__)



def map_scenario(inputs, outputs, *, ratios, hub_xy, label: str, service_radius_m: float | None = None,
                 basemap_url: str | None = None, basemap_attribution: str = "") -> None:
    """The scenario's interactive map (``outputs["html"]``) from the Blom IR (``ir``,
    ``contours``), ``population``, the routes.geojson of each ratio (``routes``, in the order of
    ``ratios``) and, if the inputs have them, the SORA footprint GeoJSONs (``footprints``, same order),
    the operator's routes and footprints (``operation_routes``, ``operation_footprints``: the route
    set "operator", shown first; :func:`uastpr.outputs.map_layers.route_sets`), and the context
    (``areas``: the census file's areas, ``landcover``: water from the land cover,
    :func:`uastpr.outputs.map_layers.map_context`).  ``hub_xy``: the hub, or the list of hubs;
    ``service_radius_m``: Blom's service disc around the first; ``basemap_url``,
    ``basemap_attribution``: the optional basemap (config ``map``)."""
    ir, ir_grid, _ = read_raster(inputs["ir"])
    pop, pop_grid, _ = read_raster(inputs["population"], crs=ir_grid.crs)
    contours = gpd.read_file(inputs["contours"], engine="pyogrio")
    routes, footprints = map_layers.route_sets(ratios, inputs["routes"], inputs.get("footprints"),
                                               inputs.get("operation_routes"), inputs.get("operation_footprints"))
    context = map_layers.map_context(inputs.get("areas"), inputs.get("landcover"), ir_grid.bounds, ir_grid.crs)
    basemap = {"url": basemap_url, "attribution": basemap_attribution} if basemap_url else None
    layout = webmap.scenario_map(ir, ir_grid, contours, pop, pop_grid, routes, hub_xy, label=label,
                                 footprints=footprints, service_radius_m=service_radius_m, context=context,
                                 basemap=basemap)
    size = webmap.write_map(layout, outputs["html"], title=f"uastpr map: {label}")
    log.info("map of %s: %d route sets, %d routes, %s footprints, context %s, %.2f MB", label, len(routes),
             sum(len(fc["features"]) for fc in routes.values()), "with" if footprints else "no",
             ", ".join(f"{k} {len(v)}" for k, v in context.items()) or "none", size / 1e6)


def profile_he_routes(inputs, outputs, *, cfg: dict, ratio: str) -> None:
    """Risk profiles of the routes of one He ratio (wildcard ``ratio`` is its tag, "1-4"): the
    CSV ``outputs["table"]`` (:data:`uastpr.risk.route_profile.PROFILE_COLUMNS`) from the ratio's
    stored runs (``store``), its ``paths`` and the ``population``."""
    r = ratio_from_tag(ratio)
    paths = read_paths(inputs["paths"], r)
    root = store.open_store(inputs["store"])
    per_path = {k: root[k][:] for k in ("flight_id", "duration_s", "n_runs", "planform_m2")}
    runs = {k: root["runs"][k][:] for k in ("run_path", "run_cell", "run_energy_j", "run_area_factor")
            if k in root["runs"]}
    ids = paths["dest_id"].to_numpy()
    if not np.array_equal(ids, per_path["flight_id"]):
        raise ValueError(f"{inputs['store']}: its paths (flight_id) are not those of {inputs['paths']} for ratio {r}")
    pop, grid = read_population_at_risk(inputs["population"], inputs.get("shelter"), cfg)
    he = cfg["demand"]["he"]
    ua = he_ua_type(cfg)[1]
    prof = build_profiles(polylines(paths), np.full(len(paths), he["payload_kg"]), ua, heights(cfg["profile"]))
    rids = [route_id(r, d) for d in ids]
    table = route_profile.route_profiles(
        prof, rids, ids, r, paths["length_m"].to_numpy(), runs["run_path"], runs["run_cell"], runs["run_energy_j"],
        per_path["flight_id"], per_path["duration_s"], per_path["n_runs"], per_path["planform_m2"], pop, grid,
        seed=cfg["seed"], **estimator_model(cfg), run_area_factor=runs.get("run_area_factor"))
    write_csv(table, outputs["table"], "%.9g")
    log.info("ratio %s: profiles of %d routes (%d bins of %g m) from %d stored runs", r, len(rids), len(table),
             route_profile.BIN_M, len(runs["run_path"]))


def plot_route_profiles(inputs, outputs, *, ratio: str, label: str) -> None:
    """The small-multiples figure ``outputs["figure"]`` of one ratio's route profiles (``table``),
    the routes ordered by their share of the annual CGR (``routes``, routes.geojson)."""
    from ..outputs.figures_routes import route_profiles_figure
    table = pd.read_csv(inputs["table"])
    fc = map_layers.read_geojson(inputs["routes"])
    share = {f["properties"]["route_id"]: f["properties"]["annual_cgr_share"] for f in fc["features"]}
    missing = sorted(set(table["route_id"]) - set(share))
    if missing:
        raise ValueError(f"{inputs['routes']}: no routes {missing[:5]} of {inputs['table']}")
    shown = route_profiles_figure(table, outputs["figure"], label=label, ratio=ratio_from_tag(ratio),
                                  annual_cgr_share=share)
    log.info("ratio %s: %d of %d route profiles drawn", ratio, len(shown), len(share))
