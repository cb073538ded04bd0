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

import json
import logging
import os
from pathlib import Path

import geopandas as gpd
import numpy as np
import pandas as pd

from ..inputs.worldcover import WATER_CLASS
from ..io import read_raster, write_csv
from ..outputs import webmap
from ..outputs.routes_io import route_id
from ..physics.profile import build_profiles
from ..planning.demand import he_ua_type
from ..planning.paths_io import polylines, read_paths
from ..planning.plan import ratio_from_tag
from ..risk import route_profile, store
from ..risk.reuse import estimator_model
from .simulate import read_population_at_risk

log = logging.getLogger(__name__)

#: The config keys :func:`profile_he_routes` reads (its rule's params).
PROFILE_KEYS = ("seed", "model", "profile", "ua_types", "demand.he.ua_type", "demand.he.payload_kg")


def _files(value) -> list[str]:
    """A rule input that is one path or a list of them, as a list of paths."""
    return [str(value)] if isinstance(value, (str, os.PathLike)) else [str(v) for v in value]


def _read_geojson(path) -> dict:
    fc = json.loads(Path(path).read_text(encoding="utf-8"))
    if fc.get("type") != "FeatureCollection" or not isinstance(fc.get("features"), list):
        raise ValueError(f"{path}: expected a GeoJSON FeatureCollection")
    return fc




def map_context(areas_path, landcover_path, bounds, crs) -> dict:
    """The map's context inside ``bounds`` (x0, y0, x1, y1, m in ``crs``): ``areas``, the census
    areas' polygons (any vector file; points and other geometries left out), and ``water``,
    the polygons of the land cover's water cells (ESA WorldCover class 80), both in ``crs``;
    each only when its path is given."""
    import rasterio
    import rasterio.features
    import rasterio.windows
    import shapely
    import shapely.affinity
    from shapely.geometry import box, shape

    frame = box(*bounds)
    out = {}
    if areas_path:
        a = gpd.read_file(areas_path, engine="pyogrio")
        if a.crs is None:
            raise ValueError(f"{areas_path}: the census file has no CRS")
        a = a[a.geometry.geom_type.isin(["Polygon", "MultiPolygon"])].to_crs(crs)
        a = a[a.intersects(frame)]
        out["areas"] = gpd.GeoDataFrame(geometry=a.geometry.intersection(frame).to_numpy(), crs=crs)
    if landcover_path:
        with rasterio.open(landcover_path) as src:
            if src.crs is None:
                raise ValueError(f"{landcover_path}: the land cover has no CRS")
            lb = gpd.GeoSeries([frame], crs=crs).to_crs(src.crs).total_bounds
            win = rasterio.windows.from_bounds(*lb, transform=src.transform).round_offsets().round_lengths()
            win = win.intersection(rasterio.windows.Window(0, 0, src.width, src.height))
            band = src.read(1, window=win)
            t, c0, r0 = src.transform, float(win.col_off), float(win.row_off)
            # shapes in pixel coordinates of the window, placed by its affine here (rasterio's own
            # placement multiplies affines with an operator affine deprecates)
            place = (t.a, t.b, t.d, t.e, t.c + t.a * c0 + t.b * r0, t.f + t.d * c0 + t.e * r0)
            polys = [shapely.affinity.affine_transform(shape(g), place)
                     for g, v in rasterio.features.shapes((band == WATER_CLASS).astype(np.uint8),
                                                          mask=band == WATER_CLASS) if v == 1]
            w = gpd.GeoDataFrame(geometry=polys, crs=src.crs).to_crs(crs)
        if len(w):
            w = gpd.GeoDataFrame(geometry=[shapely.union_all(w.geometry.to_numpy()).intersection(frame)], crs=crs)
            w = w.explode(index_parts=False)
        out["water"] = w[~w.geometry.is_empty]
    return out


def map_scenario(inputs, outputs, *, ratios, hub_xy, label: str, service_radius_m: float | None = None,
                 basemap_url: str | None = None, basemap_attribution: str = "") -> None:
    """The scenario's interactive map (``outputs["html"]``) from the Blom IR (``ir``,
    ``contours``), ``population``, the routes.geojson of each ratio (``routes``, in the order of
    ``ratios``) and, if the inputs have them, the SORA footprint GeoJSONs (``footprints``, same order),
    the operator's routes and footprints (``operation_routes``, ``operation_footprints``: the route
    set "operator", shown first), and the context (``areas``: the census file's areas,
    ``landcover``: water from the land cover, :func:`map_context`).  ``hub_xy``: the hub, or the
    list of hubs; ``service_radius_m``: Blom's service disc around the first; ``basemap_url``,
    ``basemap_attribution``: the optional basemap (config ``map``)."""
    ir, ir_grid, _ = read_raster(inputs["ir"])
    pop, pop_grid, _ = read_raster(inputs["population"], crs=ir_grid.crs)
    contours = gpd.read_file(inputs["contours"], engine="pyogrio")
    routes_files = _files(inputs["routes"])
    if len(routes_files) != len(ratios):
        raise ValueError(f"{len(routes_files)} routes files for {len(ratios)} ratios {list(ratios)}")
    routes = {str(r): _read_geojson(f) for r, f in zip(ratios, routes_files)}
    for r, fc in routes.items():  # the files hold the tag ("1-4", which no GIS reader takes for a time); shown: "1:4"
        for f in fc["features"]:
            f["properties"]["ratio"] = r
    footprints = None
    if inputs.get("footprints"):
        fp_files = _files(inputs["footprints"])
        if len(fp_files) != len(ratios):
            raise ValueError(f"{len(fp_files)} footprint files for {len(ratios)} ratios {list(ratios)}")
        footprints = {str(r): _read_geojson(f) for r, f in zip(ratios, fp_files)}
    if inputs.get("operation_routes"):
        fc = _read_geojson(inputs["operation_routes"])
        for k, f in enumerate(fc["features"]):  # the He route fields an operator route has no value for
            f["properties"].setdefault("ratio", f"operator, hub {f['properties'].get('hub')}")
            f["properties"].setdefault("dest_id", k)
        routes["operator"] = fc
        if inputs.get("operation_footprints"):
            footprints = {**(footprints or {}), "operator": _read_geojson(inputs["operation_footprints"])}
    context = map_context(inputs.get("areas"), inputs.get("landcover"), ir_grid.bounds, ir_grid.crs)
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
    prof = build_profiles(polylines(paths), np.full(len(paths), he["payload_kg"]), ua, cfg["profile"])
    rids = [route_id(r, d) for d in ids]
    table = route_profile.route_profiles(
        prof, rids, ids, r, paths["length_m"].to_numpy(), runs["run_path"], runs["run_cell"], runs["run_energy_j"],
        per_path["flight_id"], per_path["duration_s"], per_path["n_runs"], per_path["planform_m2"], pop, grid,
        seed=cfg["seed"], **estimator_model(cfg["model"]), run_area_factor=runs.get("run_area_factor"))
    write_csv(table, outputs["table"], "%.9g")
    log.info("ratio %s: profiles of %d routes (%d bins of %g m) from %d stored runs", r, len(rids), len(table),
             route_profile.BIN_M, len(runs["run_path"]))


def plot_route_profiles(inputs, outputs, *, ratio: str, label: str) -> None:
    """The small-multiples figure ``outputs["figure"]`` of one ratio's route profiles (``table``),
    the routes ordered by their share of the annual CGR (``routes``, routes.geojson)."""
    from ..outputs.figures_routes import route_profiles_figure
    table = pd.read_csv(inputs["table"])
    fc = _read_geojson(inputs["routes"])
    share = {f["properties"]["route_id"]: f["properties"]["annual_cgr_share"] for f in fc["features"]}
    missing = sorted(set(table["route_id"]) - set(share))
    if missing:
        raise ValueError(f"{inputs['routes']}: no routes {missing[:5]} of {inputs['table']}")
    shown = route_profiles_figure(table, outputs["figure"], label=label, ratio=ratio_from_tag(ratio),
                                  annual_cgr_share=share)
    log.info("ratio %s: %d of %d route profiles drawn", ratio, len(shown), len(share))
