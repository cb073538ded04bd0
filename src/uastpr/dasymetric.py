"""Dasymetric census (census source ``dasymetric``): each census area's residents go to the
analysis cells it covers in proportion to (land-cover weight) × (area), instead of uniformly.

The land cover is a single-band raster of integer class codes in any CRS (e.g. ESA WorldCover:
10 tree cover, 30 grassland, 40 cropland, 50 built-up, 60 bare, 80 permanent water, 90
herbaceous wetland).  Each class has a weight (``census.landcover_weights``; classes not listed
weigh 0; water, class ``WATER_CLASS``, always weighs 0).  The weighted area of every analysis
cell is found by exact area weighting of the land-cover cells (:mod:`uastpr.regrid`); the part
of a cell that the land cover does not cover (outside its extent, or nodata) weighs
``census.landcover_default_weight`` per m².

Within an area, the covered share of each cell is found by supersampling (as for
``cbs_polygons``) and the area's in-extent residents are divided over its sub-cells in
proportion to their cell's weight density, so each area's in-extent total is conserved.  An
area with no weighted sub-cell falls back to a uniform spread over its non-water part (water
area known from the land cover), or over all of it when that is empty too; the log names every
such area.  Points keep their persons in the cell holding them.
"""

from __future__ import annotations

import logging

import numpy as np

from .census import CONSERVATION_RTOL, CensusError, _points_in_grid, check_geometry_types
from .census_raster import open_single_band
from .grid import Grid
from .regrid import cell_quads, quad_areas, spread_totals

log = logging.getLogger(__name__)

WATER_CLASS = 80
#: ESA WorldCover default: built-up 1, every other class 0.
DEFAULT_WEIGHTS = {50: 1.0}


def landcover_densities(path, grid: Grid, weights: dict, *, default_weight: float = 0.0):
    """Weight density (weight per m², dimensionless) and non-water share of every analysis cell.

    ``weights``: {class: weight} or the config's list of {"class", "weight"}.

    Returns ``(density, dry_share, info)``: ``density`` = (Σ_k w_k × area of class k in the
    cell + default_weight × uncovered area) / cell area; ``dry_share`` = 1 − water area / cell
    area.  Raises :class:`CensusError` naming the file for a non-integer raster.
    """
    values, mask, transform, crs, dtype = open_single_band(path, "land-cover raster")
    if not np.issubdtype(np.dtype(dtype), np.integer):
        raise CensusError(f"{path}: land-cover band has type {dtype}; expected integer class codes "
                          "(e.g. ESA WorldCover 10…100)")
    if isinstance(weights, dict):
        w = {int(k): float(v) for k, v in weights.items()}
    else:  # the config's list of {class, weight}
        w = {int(item["class"]): float(item["weight"]) for item in weights}
    w[WATER_CLASS] = 0.0
    codes = np.where(mask, -1, values).astype(np.int64)
    cell_w = np.zeros(codes.shape)
    for k, v in w.items():
        cell_w[codes == k] = v
    qx, qy = cell_quads(transform, codes.shape, crs)
    area = quad_areas(qx, qy)
    weighted = spread_totals(qx, qy, cell_w * area, grid)
    covered = spread_totals(qx, qy, np.where(mask, 0.0, area), grid)
    water = spread_totals(qx, qy, np.where(codes == WATER_CLASS, area, 0.0), grid)
    ca = grid.cell_area
    uncovered = np.clip(ca - covered, 0.0, ca)
    uncovered[uncovered < 1e-9 * ca] = 0.0
    density = (weighted + default_weight * uncovered) / ca
    dry = np.clip(1.0 - water / ca, 0.0, 1.0)
    present = {int(k): int(n) for k, n in zip(*np.unique(codes[codes >= 0], return_counts=True))}
    info = {"landcover_path": str(path), "landcover_classes": present,
            "landcover_weights": {str(k): v for k, v in sorted(w.items())},
            "landcover_default_weight": default_weight,
            "uncovered_share_of_extent": float(uncovered.sum() / (ca * grid.nrows * grid.ncols))}
    log.info("%s: classes (cells) %s; weights %s; %.1f %% of the extent not covered (weight %g)", path, present,
             info["landcover_weights"], 100 * info["uncovered_share_of_extent"], default_weight)
    return density, dry, info


def _upsample(a: np.ndarray, ss: int) -> np.ndarray:
    return np.repeat(np.repeat(a, ss, axis=0), ss, axis=1)


def dasymetric_population(gdf, grid: Grid, density: np.ndarray, dry: np.ndarray, *, supersample: int = 5,
                          path: str = "census") -> tuple[np.ndarray, list]:
    """Persons per cell: each area's in-extent residents in proportion to ``density`` × area.

    Returns the array and the FIDs of the areas that fell back to a uniform spread.
    """
    from affine import Affine
    from rasterio.features import rasterize
    from shapely.geometry import box

    if len(gdf) == 0:
        raise CensusError(f"{path}: the census has no features")
    check_geometry_types(gdf, path)
    is_point = gdf.geom_type.isin(("Point", "MultiPoint")).to_numpy()
    areas, points = gdf[~is_point], gdf[is_point]
    extent = box(*grid.bounds)
    areas = areas[areas.geometry.intersects(extent)]
    area = areas.geometry.area.to_numpy()
    share_in = np.where(area > 0, areas.geometry.intersection(extent).area.to_numpy() / np.maximum(area, 1e-300), 1.0)
    pop_in = areas["population"].to_numpy(dtype=float) * share_in
    pt_rows, pt_cols, pt_pop = _points_in_grid(points, grid)
    if len(areas) == 0 and pt_pop.size == 0:
        raise CensusError(f"{path}: the census (bounds {[round(v) for v in gdf.total_bounds]}) does not overlap "
                          f"the analysis extent {list(grid.bounds)}")
    expected = float(pop_in.sum()) + float(pt_pop.sum())

    ss = supersample
    n = len(areas)
    fine_t = grid.transform @ Affine.scale(1.0 / ss)
    out = np.zeros(grid.shape)
    fallback: list = []
    if n:
        ids = rasterize(((g, i + 1) for i, g in enumerate(areas.geometry)),
                        out_shape=(grid.nrows * ss, grid.ncols * ss), transform=fine_t,
                        fill=0, dtype="int32", all_touched=False)
        strip = max(1, 4_000_000 // (grid.ncols * ss * ss))

        def blocks():
            for r in range(0, grid.nrows, strip):
                sl = slice(r, r + strip)
                yield sl, ids[r * ss:(r + strip) * ss], _upsample(density[sl], ss), _upsample(dry[sl], ss)

        s_w = np.zeros(n + 1)
        s_dry = np.zeros(n + 1)
        count = np.zeros(n + 1)
        for _, idb, d, f in blocks():
            s_w += np.bincount(idb.ravel(), weights=d.ravel(), minlength=n + 1)
            s_dry += np.bincount(idb.ravel(), weights=f.ravel(), minlength=n + 1)
            count += np.bincount(idb.ravel(), minlength=n + 1)
        pop = np.concatenate([[0.0], pop_in])
        k_w, k_dry, k_one = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
        use_w = s_w > 0
        use_dry = ~use_w & (s_dry > 0)
        use_one = ~use_w & ~use_dry & (count > 0)
        k_w[use_w] = pop[use_w] / s_w[use_w]
        k_dry[use_dry] = pop[use_dry] / s_dry[use_dry]
        k_one[use_one] = pop[use_one] / count[use_one]
        k_w[0] = k_dry[0] = k_one[0] = 0.0
        for sl, idb, d, f in blocks():
            v = k_w[idb] * d + k_dry[idb] * f + k_one[idb]
            out[sl] = v.reshape(-1, ss, grid.ncols, ss).sum(axis=(1, 3))
        fids = areas.index.to_numpy()
        for i in np.flatnonzero((use_dry | use_one)[1:] & (pop_in > 0)):
            how = "its non-water part" if use_dry[i + 1] else "all of it (no land-cover cell of it is dry)"
            fallback.append(fids[i].item() if hasattr(fids[i], "item") else fids[i])
            log.warning("%s: area FID %s (%.1f persons) has no cell of positive land-cover weight; spread uniformly "
                        "over %s", path, fids[i], pop_in[i], how)
        missed = np.flatnonzero((count[1:] == 0) & (pop_in > 0))
        if missed.size:
            pts = areas.geometry.iloc[missed].intersection(extent).representative_point()
            rows, cols = grid.rowcol(pts.x.to_numpy(), pts.y.to_numpy())
            ok = rows >= 0
            np.add.at(out, (rows[ok], cols[ok]), pop_in[missed][ok])
            log.warning("%d small areas caught no sub-cell; their %.1f persons were put at a point inside each",
                        missed.size, pop_in[missed].sum())
    np.add.at(out, (pt_rows, pt_cols), pt_pop)
    got = float(out.sum())
    rel = abs(got - expected) / expected if expected > 0 else abs(got)
    log.info("%s: dasymetric over %d areas (%d fell back to uniform) and %d points: %.1f persons on the grid, "
             "%.2e relative to the in-extent total", path, n, len(fallback), pt_pop.size, got, rel)
    if not rel <= CONSERVATION_RTOL:
        raise CensusError(f"{path}: dasymetric mapping lost persons: {expected:.6f} inside the extent but "
                          f"{got:.6f} on the grid (relative error {rel:.3g} > {CONSERVATION_RTOL:g})")
    return out, fallback
