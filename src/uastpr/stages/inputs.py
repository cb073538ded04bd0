"""Inputs stage (``workflow/rules/inputs.smk``): census → population raster, wind record →
hourly wind at 120 m, and the scenario's input figures (Blom 2021 Figs 1–3)."""

from __future__ import annotations

import logging

import pandas as pd

from .. import settings
from ..inputs.residents import residents_grid, residents_summary
from ..inputs.synthetic import synthetic_city, synthetic_wind, write_cbs_grid, write_knmi
from ..inputs.wind import calm_table, ingest_knmi, rotate_to_grid
from ..inputs.wind_sources import ingest_wind_file
from ..io import read_raster, write_json, write_raster, write_table
from ..physics.grid import DEFAULT_CRS, meridian_convergence_deg

log = logging.getLogger(__name__)


def generate_synthetic_census(inputs, outputs, *, seed: int, scenario: dict, synthetic: dict) -> None:
    """The synthetic Delft-like city as CBS-style 100 m squares (``outputs["census"]``)."""
    gdf = synthetic_city(
        scenario["hub_xy"], scenario["extent"], seed=seed, radius_m=scenario["service_radius_m"],
        residents_in_radius=synthetic["residents_in_radius"], square_side_m=scenario["square_side_m"],
        residents_in_square=synthetic["residents_in_square"], grid_cell_m=synthetic["grid_cell_m"],
        analysis_cell_m=scenario["cell_size_m"], crs=settings.grid(scenario).crs,
    )
    log.info("synthetic city: %d squares with residents, %d persons", len(gdf), gdf["aantal_inwoners"].sum())
    write_cbs_grid(gdf, outputs["census"])


def generate_synthetic_wind(inputs, outputs, *, seed: int, synthetic: dict) -> None:
    """The synthetic wind record in the KNMI hourly station layout (``outputs["wind"]``)."""
    rows = synthetic_wind(seed=seed, **synthetic)
    log.info("synthetic wind: %d hours, mean FH %.2f m/s", len(rows["fh"]), rows["fh"].mean() / 10)
    write_knmi(rows, outputs["wind"], seed=seed, weibull_k=synthetic["weibull_k"],
               weibull_c_ms=synthetic["weibull_c_ms"], calm_share=synthetic["calm_share"])


def rasterize_service_areas(inputs, outputs, *, cfg: dict) -> None:
    """The hub serving each analysis cell from the service-area polygons (``operation.service_areas``):
    a GeoTIFF of hub indices into ``operation.hubs`` (−1 outside every area) on the population's grid."""
    from ..inputs.routes_in import service_area_hubs

    _, grid, _ = read_raster(inputs["population"])
    hubs = settings.hubs(cfg)
    sa = cfg["operation"]["service_areas"]
    sh = service_area_hubs(inputs["areas"], grid, hubs, layer=sa["layer"], hub_field=sa["hub_field"])
    write_raster(outputs["raster"], sh, grid, units="hub index", description="hub serving the cell (-1: none)",
                 tags={"hubs": ",".join(h.name for h in hubs)})
    for k, h in enumerate(hubs):
        log.info("hub %s serves %.2f km²", h.name, float((sh == k).sum()) * grid.cell_area / 1e6)


def rasterize_census(inputs, outputs, *, census: dict, column: str | None, scenario: dict,
                     he_radius_m: float) -> None:
    """Residents per analysis cell (``outputs["raster"]``, every area's total conserved) and the
    residents in the service areas (``outputs["summary"]``)."""
    grid, typed = settings.grid(scenario), settings.census(census)
    res = residents_grid(typed, column, grid, inputs)
    summary = residents_summary(res, grid, typed, scenario["hub_xy"], service_radius_m=scenario["service_radius_m"],
                                square_side_m=scenario["square_side_m"], he_radius_m=he_radius_m,
                                path=inputs.get("census"))
    total_file = res.in_file
    log.info("residents: %s in the file, %.3f on the grid", "n/a" if total_file is None else f"{total_file:.3f}",
             summary["residents_on_grid"])
    log.info("residents within %.0f m of the hub: %.0f; in the %.0f m square: %.0f",
             scenario["service_radius_m"], summary["residents_within_service_radius"], scenario["square_side_m"],
             summary["residents_in_square"])
    write_raster(outputs["raster"], res.population, grid, units="persons per cell",
                 description="residents per analysis cell", tags={"census_source": census["source"]})
    write_json(summary, outputs["summary"])


def rasterize_shelter(inputs, outputs, *, shelter) -> None:
    """P(S) per cell of the population's grid (``outputs["raster"]``) for a spatial
    ``model.shelter``, from its land cover or P(S) raster (``inputs["source"]``)."""
    from ..inputs.shelter import shelter_grid

    pop, grid, _ = read_raster(inputs["population"])
    typed = settings.shelter(shelter)
    ps = shelter_grid(typed, grid, inputs["source"])
    kind = typed.kind
    write_raster(outputs["raster"], ps, grid, units="probability", description="shelter probability P(S)",
                 tags={"shelter": kind, "source": inputs["source"]})
    exposed = float((pop * (1.0 - ps)).sum())
    log.info("P(S) from %s (%s): mean %.3f over the cells, %.3f weighted by residents; %.0f of %.0f residents "
             "exposed", inputs["source"], kind, float(ps.mean()), float((ps * pop).sum() / max(pop.sum(), 1e-300)),
             exposed, float(pop.sum()))


def ingest_wind(inputs, outputs, *, seed: int, wind: dict, hub_xy, crs: str = DEFAULT_CRS) -> None:
    """Hourly wind at 120 m in grid axes (``outputs["table"]``) and what was read (``outputs["summary"]``).

    ``hub_xy`` (in the analysis CRS ``crs``) picks the grid point of an ERA5 record and is where
    the meridian convergence that rotates the wind from true into grid north is taken
    (:func:`uastpr.inputs.wind.rotate_to_grid`, the one place the wind is rotated)."""
    if wind["source"] == "calm":
        table, summary = calm_table(wind["cutoff_speed_ms"])
    elif wind["source"] in ("csv", "era5"):
        table, summary = ingest_wind_file(inputs["wind"], wind["source"], seed=seed,
                                          measurement_height_m=wind["measurement_height_m"],
                                          shear_exponent=wind["shear_exponent"],
                                          cutoff_speed_ms=wind["cutoff_speed_ms"], csv_columns=wind["csv_columns"],
                                          hub_xy=hub_xy, crs=crs,
                                          era5_max_distance_km=wind["era5_max_distance_km"])
    else:
        table, summary = ingest_knmi(inputs["wind"], seed=seed, measurement_height_m=wind["measurement_height_m"],
                                     shear_exponent=wind["shear_exponent"], cutoff_speed_ms=wind["cutoff_speed_ms"])
    summary["wind_source"] = wind["source"]
    gamma = meridian_convergence_deg(crs, hub_xy[0], hub_xy[1])
    table = rotate_to_grid(table, gamma)
    summary.update(crs=crs, grid_convergence_deg=gamma)
    log.info("wind rotated into the grid of %s: meridian convergence %.4f° at the hub %s (direction from grid "
             "north = direction from true north - convergence)", crs, gamma, list(hub_xy))
    write_table(table, outputs["table"])
    write_json(summary, outputs["summary"])


def plot_population_map(inputs, outputs, *, hub_xy, service_radius_m: float, he_radius_m: float,
                        square_side_m: float, label: str) -> None:
    """Population density with the hub, the service circles and the He square (Blom Fig 1)."""
    from ..outputs.figures import population_map
    pop, grid, _ = read_raster(inputs["raster"])
    population_map(pop, grid, hub_xy, outputs["figure"], label=label, radii_m=(service_radius_m, he_radius_m),
                   square_side_m=square_side_m)


def plot_wind(inputs, outputs, *, label: str, cutoff_ms: float) -> None:
    """Wind speed distribution at 120 m with the cut-off, and the wind rose (Blom Figs 2, 3)."""
    from ..outputs.figures import wind_rose, wind_speed_distribution
    table = pd.read_parquet(inputs["table"])
    wind_speed_distribution(table, outputs["speed"], label=label, cutoff_ms=cutoff_ms)
    wind_rose(table, outputs["rose"], label=label)
