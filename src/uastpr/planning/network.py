"""He's destinations planned from their hubs: every ratio's paths of the whole network as one
GeoDataFrame (one hub, or several sharing one ρ_ref, He 2022 §3.2), and its summary per ratio."""

from __future__ import annotations

from collections.abc import Sequence

import geopandas as gpd
import numpy as np
import pandas as pd

from ..physics.grid import Grid
from .paths_io import paths_to_geodataframe
from .plan import aggregate_population, plan_sweep, ratio_label, reference_density


def plan_network(population: np.ndarray, grid: Grid, hubs: np.ndarray, od: pd.DataFrame, ratios: Sequence, *,
                 service_hub: np.ndarray | None, he_radius_m: float, cell_m: float, simplify_tol_cells: float,
                 max_cost_change: float) -> gpd.GeoDataFrame:
    """Every destination of ``od`` (``od_id``, ``dest_x_m``, ``dest_y_m``, ``hub`` indexing
    ``hubs``) planned from its hub for each ratio.  With several hubs, or service areas
    (``service_hub``: the hub index of each population cell, −1 outside), ρ_ref is one for all:
    the mean density within ``he_radius_m`` of any hub, or of the service areas' planning cells."""
    kw = {"cell_m": cell_m, "service_radius_m": he_radius_m, "simplify_tol_cells": simplify_tol_cells,
          "max_cost_change": max_cost_change}
    if len(hubs) == 1 and service_hub is None:
        sweep = plan_sweep(population, grid, hubs[0], od[["dest_x_m", "dest_y_m"]].to_numpy(), ratios, **kw)
        return paths_to_geodataframe(sweep, dest_ids=od["od_id"].to_numpy(), crs=grid.crs)
    density, pgrid = aggregate_population(population, grid, cell_m)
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
        sweep = plan_sweep(population, grid, hub, mine[["dest_x_m", "dest_y_m"]].to_numpy(), ratios,
                           rho_ref=rho_ref, **kw)
        frames.append(paths_to_geodataframe(sweep, dest_ids=mine["od_id"].to_numpy(), crs=grid.crs))
    order = {ratio_label(r): i for i, r in enumerate(ratios)}
    gdf = pd.concat(frames, ignore_index=True)
    gdf = gdf.iloc[np.lexsort((gdf["dest_id"].to_numpy(), gdf["ratio"].map(order).to_numpy()))]
    return gpd.GeoDataFrame(gdf.reset_index(drop=True), crs=grid.crs)


def network_summary(gdf: pd.DataFrame) -> pd.DataFrame:
    """Per ratio: the paths, their mean length, risk integral and waypoints."""
    return (gdf.groupby("ratio", sort=False)
            .agg(n_paths=("dest_id", "size"), mean_length_m=("length_m", "mean"),
                 mean_risk_integral_persons_per_km=("risk_integral", "mean"),
                 mean_waypoints=("n_waypoints", "mean"))
            .reset_index())
