"""Planning stage (``workflow/rules/plan.smk``): He's risk-weighted nominal paths per ratio
(He 2022 §3.2) and their figure (He Fig 5)."""

from __future__ import annotations

import logging

import pandas as pd

from ..io import atomic_path, read_raster, read_service_areas, write_csv
from ..physics.grid import hubs_array
from ..planning.network import network_summary, plan_network
from ..planning.paths_io import polylines, read_paths, write_paths_gpkg

log = logging.getLogger(__name__)


def plan_he_paths(inputs, outputs, *, hubs_xy, plan: dict, he_radius_m: float) -> None:
    """Plan every He destination for every configured ratio from its hub (``od``'s ``hub``
    column indexes ``hubs_xy``): the paths (``outputs["paths"]``, GeoPackage) and per ratio
    their count, mean length, risk integral and waypoints (``outputs["summary"]``, CSV).

    With several hubs each hub's destinations are planned from it, with one ρ_ref: the mean
    density within ``he_radius_m`` of any hub, or of the service areas (``inputs["service_areas"]``,
    rule ``rasterize_service_areas``) when given."""
    population, grid, _ = read_raster(inputs["population"])
    gdf = plan_network(population, grid, hubs_array(hubs_xy), pd.read_parquet(inputs["od"]), plan["ratios"],
                       service_hub=read_service_areas(inputs, grid), he_radius_m=he_radius_m, cell_m=plan["cell_m"],
                       simplify_tol_cells=plan["simplify_tol_cells"], max_cost_change=plan["max_cost_change"])
    with atomic_path(outputs["paths"]) as tmp:
        write_paths_gpkg(gdf, tmp)
    summary = network_summary(gdf)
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
