"""Residents per analysis cell from any ``census.source`` (the one place that dispatches on the
source to read and rasterise it, :data:`uastpr.inputs.census_sources.SOURCES`), and the
summary of the residents around the hub that the inputs stage writes beside the raster."""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from ..physics.grid import Grid
from . import census as cen
from .census_raster import rasterize_population_raster
from .census_sources import SOURCES, SUPPLEMENT_READER, Census, supplement_column
from .dasymetric import dasymetric_population, landcover_densities


class Residents(NamedTuple):
    """Residents per cell, the file's own total (None without a file), the areas whose count was
    the census's secret value, and what the source adds to the summary."""

    population: np.ndarray
    in_file: float | None
    n_secret: int
    extra: dict


def residents_grid(census: Census, column: str | None, grid: Grid, files: Mapping) -> Residents:
    """The residents of the ``census`` on ``grid``, every area's total conserved.
    ``files`` holds the source's input files by role (``census``, ``landcover``, ``supplement``)."""
    source, path = census.source, files.get("census")
    if source == "uniform":
        return Residents(cen.uniform_population(grid, census.uniform_density_per_km2), None, 0, {})
    if source == "raster":
        pop, extra = rasterize_population_raster(path, grid, units=census.raster_units)
        total = extra.pop("residents_in_file")
        return Residents(pop, total, 0, {**extra, "raster_units": census.raster_units})
    reader = "dasymetric" if source == "dasymetric" else SOURCES[source].reader
    gdf = cen.read_census(path, column, source=reader, layer=census.layer, secret_value=census.secret_value,
                          crs=grid.crs)
    n_secret, total = gdf.attrs["n_secret"], float(gdf["population"].sum())
    if source != "dasymetric":
        gdf, extra = _supplement(gdf, files, census, grid.crs)
        return Residents(cen.rasterize_population(gdf, grid, supersample=census.supersample, path=str(path)),
                         total, n_secret, extra)
    density, dry, covered, extra = landcover_densities(files["landcover"], grid, dict(census.landcover_weights))
    gdf, sup = _supplement(gdf, files, census, grid.crs)
    pop, names = dasymetric_population(gdf, grid, density, dry, covered, supersample=census.supersample,
                                       min_coverage=census.landcover_min_coverage, path=str(path))
    return Residents(pop, total, n_secret, {**extra, **sup, **names})


def _supplement(gdf, files: Mapping, census: Census, crs):
    """``gdf`` plus the supplement census around it (census.supplement_path), if one is given."""
    if "supplement" not in files:
        return gdf, {}
    sup = cen.read_census(files["supplement"], supplement_column(census), source=SUPPLEMENT_READER,
                          secret_value=census.secret_value, crs=crs)
    return cen.add_supplement(gdf, sup, files["supplement"])


def residents_summary(res: Residents, grid: Grid, census: Census, hub_xy, *, service_radius_m: float,
                      square_side_m: float, he_radius_m: float, path=None) -> dict:
    """What the census gave: residents on the grid and in the file, and within the service
    radius, He's radius and the square around the hub ``hub_xy`` (Blom 2021 §5.1)."""
    pop, hub = res.population, hub_xy
    return {
        "census_source": census.source,
        "census_path": str(path) if path else None,
        "grid": {"crs": grid.crs, "extent": list(grid.bounds), "cell_size_m": grid.cell, "shape": list(grid.shape)},
        "hub_xy": list(hub),
        "residents_on_grid": float(pop.sum()),
        "residents_in_file": res.in_file,
        "areas_with_secret_code": res.n_secret,
        "residents_within_service_radius": cen.residents_within(pop, grid, hub, service_radius_m),
        "service_radius_m": service_radius_m,
        "residents_within_he_radius": cen.residents_within(pop, grid, hub, he_radius_m),
        "he_radius_m": he_radius_m,
        "residents_in_square": cen.residents_in_square(pop, grid, hub, square_side_m),
        "square_side_m": square_side_m,
        "max_density_per_km2": float(pop.max() / grid.cell_area * 1e6),
        **res.extra,
    }
