"""Gridded population (census source ``raster``): a single-band GeoTIFF of persons per cell, or
of persons per km², in any CRS, cell size and origin (e.g. WorldPop), resampled onto the
analysis grid by exact area weights (:mod:`uastpr.inputs.regrid`).

Nodata cells and NaN are zero persons.  Any other negative value is an error naming the file,
the band and the first cell.  Persons per km² are turned into persons per source cell with the
cell's area in the analysis CRS.  The persons on the grid must equal the persons of the source cells'
in-extent parts (an independent shapely computation) to ``census.CONSERVATION_RTOL``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..physics.grid import Grid
from .census import CensusError, check_conserved, conservation_error
from .regrid import cell_quads, in_extent_totals, quad_areas, spread_totals

log = logging.getLogger(__name__)

UNITS = ("persons_per_cell", "persons_per_km2")


def open_single_band(path, what: str = "population raster"):
    """(values as float64, nodata mask, transform, crs, dtype) of a single-band raster file.

    Raises :class:`CensusError` naming the file for a missing or unreadable file, more than one
    band, or no CRS.
    """
    import rasterio

    path = Path(path)
    if not path.is_file():
        raise CensusError(f"{path}: {what} not found")
    try:
        ds = rasterio.open(path)
    except Exception as exc:  # rasterio raises RasterioIOError and others for non-rasters
        raise CensusError(f"{path}: cannot read as a raster ({exc}); expected a single-band GeoTIFF "
                          f"({what})") from exc
    with ds:
        if ds.count != 1:
            raise CensusError(f"{path}: {ds.count} bands; expected a single-band raster ({what})")
        if ds.crs is None:
            raise CensusError(f"{path}: the raster has no CRS; expected a CRS, e.g. EPSG:28992 (RD New)")
        band = ds.read(1, masked=True)
        values = np.asarray(band.data, dtype=np.float64)
        mask = np.ma.getmaskarray(band) | ~np.isfinite(values)
        return values, mask, ds.transform, ds.crs.to_wkt(), ds.dtypes[0]


def rasterize_population_raster(path, grid: Grid, *, units: str = "persons_per_cell") -> tuple[np.ndarray, dict]:
    """Persons per analysis cell from a population raster, and the totals (persons) read.

    Returns the array and ``{"residents_in_file", "residents_in_extent", "nodata_cells"}``.
    """
    if units not in UNITS:
        raise CensusError(f"{path}: raster units '{units}' unknown; expected one of {list(UNITS)}")
    values, mask, transform, crs, _ = open_single_band(path)
    negative = (values < 0) & ~mask
    if negative.any():
        r, c = (int(v[0]) for v in np.nonzero(negative))
        raise CensusError(f"{path}: band 1 has {int(negative.sum())} negative values that are not nodata "
                          f"(e.g. {values[r, c]:g} at row {r}, column {c}); expected {units.replace('_', ' ')} >= 0")
    values = np.where(mask, 0.0, values)
    qx, qy = cell_quads(transform, values.shape, crs, grid.crs)
    persons = values * quad_areas(qx, qy) / 1e6 if units == "persons_per_km2" else values
    total_file = float(persons.sum())
    expected = in_extent_totals(qx, qy, persons, grid)
    if total_file > 0 and expected == 0:
        raise CensusError(f"{path}: the raster does not overlap the analysis extent {list(grid.bounds)}")
    out = spread_totals(qx, qy, persons, grid)
    got = float(out.sum())
    rel = conservation_error(got, expected)
    log.info("%s: %d x %d cells, %d nodata; %.3f persons in the file, %.3f inside the extent, %.3f on the grid "
             "(%.2e relative)", path, values.shape[0], values.shape[1], int(mask.sum()), total_file, expected, got,
             rel)
    check_conserved(path, "regridding", expected, got)
    return out, {"residents_in_file": total_file, "residents_in_extent": expected, "nodata_cells": int(mask.sum())}
