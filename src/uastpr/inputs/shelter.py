"""Shelter probability P(S) per analysis cell (config key ``model.shelter``, docs/model.md §5).

``model.shelter`` is one of

* a number in [0, 1]: the constant P(S) everywhere (Blom's 0.9, the default);
* ``{landcover: {path, classes, other, outside}}``: P(S) per land-cover class (integer class
  codes, e.g. ESA WorldCover; ``path`` null is ``census.landcover_path``), ``other`` for a
  class not listed, ``outside`` where the land cover says nothing (off its extent, nodata);
* ``{raster: <path>, outside}``: a single-band GeoTIFF of P(S) in any CRS and cell size.

A spatial shelter is put on the analysis grid by the exact area weighting of the dasymetric
census (:mod:`uastpr.inputs.regrid`, as :func:`uastpr.inputs.dasymetric.landcover_densities`): a cell's
P(S) is the area-weighted mean of the P(S) of the source cells it overlaps, the part of the
cell the source does not cover counting ``outside``.  Where the source cells and the grid
coincide, a cell gets its source cell's value exactly.

It enters CGRf and FN only, as the exposed population ``population × (1 − P(S))`` with the
kernel's constant set to 0 (:attr:`Shelter.kernel_constant`); a constant P(S) is passed as today
(the full population and the constant), so its results are bit-identical.  IR is Blom's risk
of an unsheltered person at the cell and does not use the population: no shelter enters it.
"""

from __future__ import annotations

import logging
import numbers
from dataclasses import dataclass

import numpy as np

from ..physics.grid import Grid

log = logging.getLogger(__name__)

#: Blom's constant shelter probability (Blom 2021 §6.1), the default of ``model.shelter``.
DEFAULT_SHELTER = 0.9

#: An example table for ESA WorldCover (config/examples/delft-landcover-shelter.yaml, docs/model.md
#: §5): P(S) per class with its reason.
ESA_WORLDCOVER_SHELTER = (
    (10, 0.5, "tree cover: partial cover by canopy"),
    (20, 0.5, "shrubland: partial cover"),
    (30, 0.0, "grassland: open ground, no cover"),
    (40, 0.0, "cropland: open ground"),
    (50, 0.9, "built-up: Blom's 0.9, people mostly indoors"),
    (60, 0.0, "bare / sparse vegetation: open ground"),
    (70, 0.0, "snow and ice: open ground"),
    (80, 1.0, "permanent water: nobody there, so nobody exposed (P(S) = 1)"),
    (90, 0.0, "herbaceous wetland: open ground"),
    (95, 0.5, "mangroves: partial cover by canopy"),
    (100, 0.0, "moss and lichen: open ground"),
)


def is_constant(shelter) -> bool:
    """Whether a ``model.shelter`` value is the constant form (a number): what the workflow
    asks when it decides whether a job needs the shelter raster."""
    return isinstance(shelter, numbers.Real) and not isinstance(shelter, bool)


@dataclass(frozen=True)
class Shelter:
    """``model.shelter``, typed (built by :func:`uastpr.settings.shelter`): ``kind`` is
    ``constant`` (P(S) ``probability`` everywhere), ``landcover`` (P(S) per land-cover class,
    ``classes`` as (class, P(S)) pairs, ``other`` for a class not listed) or ``raster`` (a P(S)
    GeoTIFF); ``path`` the land cover or raster (relative to the repository root), ``outside``
    the P(S) where it says nothing."""

    kind: str
    probability: float | None = None
    path: str | None = None
    classes: tuple[tuple[int, float], ...] = ()
    other: float = 0.0
    outside: float = 0.0

    @property
    def is_constant(self) -> bool:
        return self.kind == "constant"

    @property
    def kernel_constant(self) -> float:
        """The constant P(S) the estimators take: the number itself, or 0 for a spatial shelter
        (whose P(S) is then in the exposed population, :func:`exposed_population`)."""
        return float(self.probability) if self.is_constant else 0.0


def _area_mean(values, mask, transform, crs, grid: Grid, outside: float) -> np.ndarray:
    """The area-weighted mean per grid cell of source cells ``values`` (``mask``: no value),
    the uncovered part of a cell counting ``outside``."""
    from .regrid import cell_quads, quad_areas, spread_totals

    qx, qy = cell_quads(transform, values.shape, crs, grid.crs)
    area = quad_areas(qx, qy)
    a = np.where(mask, 0.0, area)
    covered_area = spread_totals(qx, qy, a, grid)
    weighted = spread_totals(qx, qy, np.where(mask, 0.0, values) * a, grid)
    covered = np.clip(covered_area / grid.cell_area, 0.0, 1.0)
    covered[covered > 1 - 1e-9] = 1.0
    covered[covered < 1e-9] = 0.0
    mean = np.divide(weighted, covered_area, out=np.zeros(grid.shape), where=covered > 0)
    ps = np.where(covered == 1.0, mean, covered * mean + (1.0 - covered) * outside)
    return np.clip(ps, 0.0, 1.0)


def landcover_shelter(path, grid: Grid, classes: dict, *, other: float, outside: float) -> np.ndarray:
    """P(S) per cell of ``grid`` from a land-cover raster of integer classes: ``classes``
    {class: P(S)}, ``other`` for a class not listed, ``outside`` off the raster or on its nodata."""
    from .census import CensusError
    from .census_raster import open_single_band

    values, mask, transform, crs, dtype = open_single_band(path, "land-cover raster")
    if not np.issubdtype(np.dtype(dtype), np.integer):
        raise CensusError(f"{path}: land-cover band has type {dtype}; expected integer class codes")
    codes = np.where(mask, -1, values).astype(np.int64)
    p = np.full(codes.shape, float(other))
    for k, v in classes.items():
        p[codes == int(k)] = float(v)
    present = {int(k): int(n) for k, n in zip(*np.unique(codes[codes >= 0], return_counts=True))}
    unlisted = sorted(set(present) - {int(k) for k in classes})
    log.info("%s: classes (cells) %s; P(S) %s, other %g (classes %s), outside %g", path, present, classes, other,
             unlisted, outside)
    return _area_mean(p, mask, transform, crs, grid, float(outside))


def raster_shelter(path, grid: Grid, *, outside: float) -> np.ndarray:
    """P(S) per cell of ``grid`` from a single-band raster of P(S) (``outside`` off the raster
    or on its nodata); a value outside [0, 1] is an error naming the file."""
    from .census_raster import open_single_band

    values, mask, transform, crs, _ = open_single_band(path, "shelter raster")
    bad = ~mask & ((values < 0) | (values > 1))
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(f"{path}: P(S) {values[r, c]!r} at row {r}, column {c}; expected values in [0, 1]")
    return _area_mean(values, mask, transform, crs, grid, float(outside))


def shelter_grid(shelter: Shelter, grid: Grid, path) -> np.ndarray:
    """P(S) per cell of ``grid`` for a spatial shelter, its land cover or P(S) raster read from
    ``path``."""
    if shelter.kind == "landcover":
        return landcover_shelter(path, grid, dict(shelter.classes), other=shelter.other, outside=shelter.outside)
    if shelter.kind == "raster":
        return raster_shelter(path, grid, outside=shelter.outside)
    raise ValueError("model.shelter is a constant; it has no P(S) raster")


def exposed_population(population, p_shelter) -> np.ndarray:
    """Persons exposed to a crash per cell: ``population × (1 − P(S))``."""
    pop = np.asarray(population, dtype=float)
    ps = np.asarray(p_shelter, dtype=float)
    if ps.shape != pop.shape:
        raise ValueError(f"shelter raster shape {ps.shape} does not match the population grid {pop.shape}")
    return pop * (1.0 - ps)


def population_at_risk(population, grid: Grid, shelter: Shelter, shelter_path=None) -> np.ndarray:
    """The population the estimators take for the shelter: ``population`` itself (the same
    array) for a constant, else the exposed population with the P(S) raster ``shelter_path``
    (``results/{scenario}/inputs/shelter.tif``, on ``grid``)."""
    if shelter.is_constant:
        return population
    if shelter_path is None:
        raise ValueError("model.shelter is spatial: the shelter raster (inputs/shelter.tif) is required")
    from ..io import read_raster

    ps, sgrid, _ = read_raster(shelter_path)
    if ps.shape != grid.shape or sgrid.transform != grid.transform:
        raise ValueError(f"{shelter_path}: grid {sgrid.shape} {sgrid.transform} is not the population's "
                         f"{grid.shape} {grid.transform}")
    return exposed_population(population, ps)
