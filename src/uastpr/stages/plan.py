"""Planning stage (``workflow/rules/plan.smk``): He's risk-weighted nominal paths per ratio
(He 2022 §3.2) and their figure (He Fig 5)."""

from __future__ import annotations

import logging

import geopandas as gpd
import numpy as np
import pandas as pd

from ..io import atomic_path, read_raster, read_service_areas, write_csv
from ..physics.grid import hubs_array
from ..planning.paths_io import paths_to_geodataframe, polylines, read_paths, write_paths_gpkg
from ..planning.plan import aggregate_population, plan_sweep, ratio_label, reference_density

log = logging.getLogger(__name__)


def plan_he_paths(inputs, outputs, *, hubs_xy, plan: dict, he_radius_m: float) -> None:
    """Plan every He destination for every configured ratio from its hub (``od``'s ``hub``
    column indexes ``hubs_xy``): the paths (``outputs["paths"]``, GeoPackage) and per ratio
    their count, mean length, risk integral and waypoints (``outputs["summary"]``, CSV).

    With several hubs each hub's destinations are planned from it, with one ρ_ref: the mean
    density within ``he_radius_m`` of any hub, or of the service areas (``inputs["service_areas"]``,
    rule ``rasterize_service_areas``) when given."""
    population, grid, _ = read_raster(inputs["population"])
    od = pd.read_parquet(inputs["od"])
    hubs = hubs_array(hubs_xy)
    service_hub = read_service_areas(inputs, grid)
    kw = {"cell_m": plan["cell_m"], "service_radius_m": he_radius_m,
          "simplify_tol_cells": plan["simplify_tol_cells"], "max_cost_change": plan["max_cost_change"]}
    if len(hubs) == 1 and service_hub is None:
        sweep = plan_sweep(population, grid, hubs[0], od[["dest_x_m", "dest_y_m"]].to_numpy(), plan["ratios"], **kw)
        gdf = paths_to_geodataframe(sweep, dest_ids=od["od_id"].to_numpy(), crs=grid.crs)
    else:
        density, pgrid = aggregate_population(population, grid, plan["cell_m"])
        inside = None
        if service_hub is not None:  # the planning cells whose centre is in a service area
            r, c = grid.rowcol(pgrid.x_centres()[None, :] + 0 * pgrid.y_centres()[:, None],
                               pgrid.y_centres()[:, None] + 0 * pgrid.x_centres()[None, :])
            inside = (r >= 0) & (service_hub[np.maximum(r, 0), np.maximum(c, 0)] >= 0)
        rho_ref = reference_density(density, pgrid, hubs, he_radius_m, inside=inside)
        frames = []
        for k, hub in enumerate(hubs):
            mine = od[od["hub"] == k]
            if mine.empty:
                continue
            sweep = plan_sweep(population, grid, hub, mine[["dest_x_m", "dest_y_m"]].to_numpy(), plan["ratios"],
                               rho_ref=rho_ref, **kw)
            frames.append(paths_to_geodataframe(sweep, dest_ids=mine["od_id"].to_numpy(), crs=grid.crs))
        order = {ratio_label(r): i for i, r in enumerate(plan["ratios"])}
        gdf = pd.concat(frames, ignore_index=True)
        gdf = gdf.iloc[np.lexsort((gdf["dest_id"].to_numpy(), gdf["ratio"].map(order).to_numpy()))]
        gdf = gpd.GeoDataFrame(gdf.reset_index(drop=True), crs=grid.crs)
    with atomic_path(outputs["paths"]) as tmp:
        write_paths_gpkg(gdf, tmp)
    summary = (gdf.groupby("ratio", sort=False)
               .agg(n_paths=("dest_id", "size"), mean_length_m=("length_m", "mean"),
                    mean_risk_integral_persons_per_km=("risk_integral", "mean"),
                    mean_waypoints=("n_waypoints", "mean"))
               .reset_index())
    write_csv(summary, outputs["summary"])
    for row in summary.itertuples():
        log.info("ratio %s: %d paths, mean length %.0f m, mean risk integral %.0f persons/km", row.ratio,
                 row.n_paths, row.mean_length_m, row.mean_risk_integral_persons_per_km)


def plot_he_paths(inputs, outputs, *, hub_xy, ratios, label: str) -> None:
    """One panel per ratio: its planned paths over the population density (He Fig 5)."""
    from ..outputs.figures import paths_by_ratio
    population, grid, _ = read_raster(inputs["population"])
    paths = read_paths(inputs["paths"])
    lines = {r: polylines(paths[paths["ratio"] == r].sort_values("dest_id")) for r in ratios}
    paths_by_ratio(population, grid, lines, hub_xy, outputs["figure"], label=label)
