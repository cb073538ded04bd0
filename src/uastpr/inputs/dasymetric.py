"""Dasymetric census (census source ``dasymetric``): each census area's residents go to the
analysis cells it covers in proportion to (land-cover weight) × (area), instead of uniformly.

The land cover is a single-band raster of integer class codes in any CRS (e.g. ESA WorldCover:
10 tree cover, 30 grassland, 40 cropland, 50 built-up, 60 bare, 80 permanent water, 90
herbaceous wetland).  Each class has a weight (``census.landcover_weights``; classes not listed
weigh 0; water, class ``WATER_CLASS``, always weighs 0).  The weighted area, the covered area
and the water area of every analysis cell are found by exact area weighting of the land-cover
cells (:mod:`uastpr.inputs.regrid`).

Where the land cover says nothing (outside its extent, or nodata) the residents are spread
uniformly: an area's residents are first split by area between the part of it the land cover
covers and the part it does not; the uncovered part's share is spread uniformly over that part,
the covered part's share in proportion to weight × area; an area less than
``census.landcover_min_coverage`` (default half) covered is spread uniformly over all of it.  A
covered part without any weighted
cell falls back to a uniform spread over its non-water part (or over all of it when it is all
water).  The log names every area that is spread uniformly, wholly or in part.  Within an area
the covered share of each cell is found by supersampling (as for ``cbs_polygons``), so each
area's in-extent total is conserved.  Points keep their persons in the cell holding them.
"""

from __future__ import annotations

import logging

import numpy as np

from ..physics.grid import Grid
from .census import CensusError, census_in_extent, check_conserved, conservation_error, place_missed_areas
from .census_raster import open_single_band
from .regrid import cell_quads, quad_areas, spread_totals
from .worldcover import BUILT_UP_CLASS, WATER_CLASS

log = logging.getLogger(__name__)

#: ESA WorldCover default: built-up 1, every other class 0.
DEFAULT_WEIGHTS = {BUILT_UP_CLASS: 1.0}
#: Below this covered share of its area, an area is spread uniformly (census.landcover_min_coverage).
DEFAULT_MIN_COVERAGE = 0.5


def landcover_densities(path, grid: Grid, weights):
    """Per analysis cell: weight density, dry covered share and covered share (each per cell area).

    ``weights``: {class: weight} (:attr:`uastpr.inputs.census_sources.Census.landcover_weights`).  Returns
    ``(density, dry, covered, info)``: ``density`` = Σ_k w_k × (area of class k in the cell) /
    cell area; ``dry`` = (covered area − water area) / cell area; ``covered`` = area the land
    cover covers (not nodata) / cell area.  Raises :class:`CensusError` naming the file for a
    non-integer raster.
    """
    values, mask, transform, crs, dtype = open_single_band(path, "land-cover raster")
    if not np.issubdtype(np.dtype(dtype), np.integer):
        raise CensusError(f"{path}: land-cover band has type {dtype}; expected integer class codes "
                          "(e.g. ESA WorldCover 10…100)")
    w = {int(k): float(v) for k, v in weights.items()}
    w[WATER_CLASS] = 0.0
    codes = np.where(mask, -1, values).astype(np.int64)
    cell_w = np.zeros(codes.shape)
    for k, v in w.items():
        cell_w[codes == k] = v
    qx, qy = cell_quads(transform, codes.shape, crs, grid.crs)
    area = quad_areas(qx, qy)
    ca = grid.cell_area
    density = spread_totals(qx, qy, cell_w * area, grid) / ca
    covered = np.clip(spread_totals(qx, qy, np.where(mask, 0.0, area), grid) / ca, 0.0, 1.0)
    water = spread_totals(qx, qy, np.where(codes == WATER_CLASS, area, 0.0), grid) / ca
    covered[covered > 1 - 1e-9] = 1.0
    covered[covered < 1e-9] = 0.0
    dry = np.clip(covered - water, 0.0, 1.0)
    present = {int(k): int(n) for k, n in zip(*np.unique(codes[codes >= 0], return_counts=True))}
    info = {"landcover_path": str(path), "landcover_classes": present,
            "landcover_weights": {str(k): v for k, v in sorted(w.items())},
            "landcover_covered_share_of_extent": float(covered.mean())}
    log.info("%s: classes (cells) %s; weights %s; the land cover covers %.1f %% of the extent", path, present,
             info["landcover_weights"], 100 * info["landcover_covered_share_of_extent"])
    return density, dry, covered, info


def _upsample(a: np.ndarray, ss: int) -> np.ndarray:
    return np.repeat(np.repeat(a, ss, axis=0), ss, axis=1)


def dasymetric_population(gdf, grid: Grid, density: np.ndarray, dry: np.ndarray, covered: np.ndarray, *,
                          supersample: int = 5, min_coverage: float = DEFAULT_MIN_COVERAGE,
                          path: str = "census") -> tuple[np.ndarray, dict]:
    """Persons per cell: each area's in-extent residents in proportion to ``density`` × area
    where the land cover covers it, uniformly where it does not (arrays of
    :func:`landcover_densities`).

    An area of which the land cover covers less than ``min_coverage`` (share of its in-extent
    area) is spread uniformly over all of it: the covered part of such an area is a strip
    along the land cover's edge (e.g. a neighbouring municipality's generalised outline
    overlapping a city's land cover), too small a sample of the area's land use to put its
    share of the residents on it.  ``min_coverage=0`` weights every covered part.

    Returns the array and the FIDs of the areas spread uniformly: ``areas_spread_uniformly``
    (covered, but no weighted cell), ``areas_outside_landcover`` (not covered at all),
    ``areas_mostly_outside_landcover`` (covered below ``min_coverage``: all uniform) and
    ``areas_partly_outside_landcover`` (their uncovered part uniform).
    """
    from affine import Affine
    from rasterio.features import rasterize

    areas, pop_in, pt_rows, pt_cols, pt_pop, expected = census_in_extent(gdf, grid, path)

    ss = supersample
    n = len(areas)
    fine_t = grid.transform @ Affine.scale(1.0 / ss)
    out = np.zeros(grid.shape)
    names = {"areas_spread_uniformly": [], "areas_outside_landcover": [], "areas_mostly_outside_landcover": [],
             "areas_partly_outside_landcover": []}
    if n:
        ids = rasterize(((g, i + 1) for i, g in enumerate(areas.geometry)),
                        out_shape=(grid.nrows * ss, grid.ncols * ss), transform=fine_t,
                        fill=0, dtype="int32", all_touched=False)
        strip = max(1, 4_000_000 // (grid.ncols * ss * ss))
        fields = (density, dry, covered)

        def blocks():
            for r in range(0, grid.nrows, strip):
                sl = slice(r, r + strip)
                yield sl, ids[r * ss:(r + strip) * ss], [_upsample(a[sl], ss) for a in fields]

        sums = np.zeros((4, n + 1))  # Σ density, Σ dry, Σ covered, sub-cells
        for _, idb, (d, f, c) in blocks():
            flat = idb.ravel()
            for k, a in enumerate((d, f, c)):
                sums[k] += np.bincount(flat, weights=a.ravel(), minlength=n + 1)
            sums[3] += np.bincount(flat, minlength=n + 1)
        s_w, s_dry, s_cov, count = sums
        pop = np.concatenate([[0.0], pop_in])
        hit = count > 0
        cov_share = np.where(hit, s_cov / np.maximum(count, 1), 0.0)
        mostly_out = hit & (s_cov > 0) & (cov_share < min_coverage)
        n_cov, n_unc = pop * cov_share, pop * (1 - cov_share)
        k_w, k_dry, k_cov, k_unc, k_all = (np.zeros(n + 1) for _ in range(5))
        use_w = hit & ~mostly_out & (s_w > 0)
        use_dry = hit & ~mostly_out & ~use_w & (s_dry > 0)
        use_cov = hit & ~mostly_out & ~use_w & ~use_dry & (s_cov > 0)
        k_w[use_w] = n_cov[use_w] / s_w[use_w]
        k_dry[use_dry] = n_cov[use_dry] / s_dry[use_dry]
        k_cov[use_cov] = n_cov[use_cov] / s_cov[use_cov]
        unc = hit & ~mostly_out & (count - s_cov > 0)
        k_unc[unc] = n_unc[unc] / (count[unc] - s_cov[unc])
        k_all[mostly_out] = pop[mostly_out] / count[mostly_out]
        for sl, idb, (d, f, c) in blocks():
            v = k_w[idb] * d + k_dry[idb] * f + k_cov[idb] * c + k_unc[idb] * (1.0 - c) + k_all[idb]
            out[sl] = v.reshape(-1, ss, grid.ncols, ss).sum(axis=(1, 3))
        fids = [f.item() if hasattr(f, "item") else f for f in areas.index]
        for i in np.flatnonzero(hit[1:] & (pop_in > 0)):
            j = i + 1
            if s_cov[j] == 0:
                names["areas_outside_landcover"].append(fids[i])
                log.warning("%s: area FID %s (%.1f persons) lies outside the land cover (or on its nodata); spread "
                            "uniformly", path, fids[i], pop_in[i])
                continue
            if mostly_out[j]:
                names["areas_mostly_outside_landcover"].append(fids[i])
                log.warning("%s: area FID %s (%.1f persons): only %.1f %% of it on the land cover (below "
                            "census.landcover_min_coverage = %g); spread uniformly", path, fids[i], pop_in[i],
                            100 * cov_share[j], min_coverage)
                continue
            if unc[j]:
                names["areas_partly_outside_landcover"].append(fids[i])
                log.info("%s: area FID %s: %.1f %% of it outside the land cover, its %.1f persons there spread "
                         "uniformly", path, fids[i], 100 * (1 - cov_share[j]), n_unc[j])
            if not use_w[j]:
                names["areas_spread_uniformly"].append(fids[i])
                how = "its non-water part" if use_dry[j] else "all of it (no land-cover cell of it is dry)"
                log.warning("%s: area FID %s (%.1f persons on the land cover) has no cell of positive land-cover "
                            "weight; spread uniformly over %s", path, fids[i], n_cov[j], how)
        place_missed_areas(out, areas, np.flatnonzero((count[1:] == 0) & (pop_in > 0)), pop_in, grid)
    np.add.at(out, (pt_rows, pt_cols), pt_pop)
    got = float(out.sum())
    rel = conservation_error(got, expected)
    log.info("%s: dasymetric over %d areas (%d without a weighted cell spread uniformly, %d outside the land cover, "
             "%d mostly outside, %d partly outside) and %d points: %.1f persons on the grid, %.2e relative to the "
             "in-extent total", path, n, len(names["areas_spread_uniformly"]), len(names["areas_outside_landcover"]),
             len(names["areas_mostly_outside_landcover"]), len(names["areas_partly_outside_landcover"]),
             pt_pop.size, got, rel)
    check_conserved(path, "dasymetric mapping", expected, got)
    return out, names
