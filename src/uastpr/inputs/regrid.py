"""Exact area-weighted regridding of a raster in any CRS onto the analysis grid (in the
analysis CRS, ``scenario.crs``; default EPSG:28992).

Each source cell is mapped to the analysis CRS as the quadrilateral of its four corners (the corner
lattice is transformed once, so neighbouring cells share their corners and the quadrilaterals
tile the source exactly: no gap, no overlap).  A source cell's value is a total (persons, or a
weighted area) spread uniformly over its quadrilateral; each analysis cell gets the share of
the quadrilateral it covers, found by clipping the quadrilateral to the cell (Sutherland–Hodgman
against the four cell edges) and taking the shoelace area.  The sum over the cells is therefore
the quadrilateral's in-extent share, to rounding.  GDAL's ``sum`` resampling
(``rasterio.warp.reproject(..., resampling=Resampling.sum)``, GDAL 3.10 in the lock) conserves a
total to ~10⁻¹⁴ between grids of one CRS, but only to ~10⁻⁸ when it reprojects, above
``census.CONSERVATION_RTOL``; ``tests/test_population_sources.py`` shows both.

A cell's edges are straight lines between its transformed corners; in a projected source CRS
with cells of tens of metres the curvature of a projected edge is far below a millimetre.
"""

from __future__ import annotations

import numpy as np

from .._numba import njit
from ..physics.grid import DEFAULT_CRS, Grid

_MAX_VERTS = 16  # a quadrilateral clipped to a rectangle has at most 8 vertices


def cell_quads(transform, shape, crs, dst_crs=DEFAULT_CRS) -> tuple[np.ndarray, np.ndarray]:
    """Corners (x, y) in ``dst_crs`` (the analysis CRS) of every cell of a raster in ``crs``,
    each of shape (nrows, ncols, 4).

    Corner order: upper left, upper right, lower right, lower left (in the source's rows and
    columns).  ``crs`` and ``dst_crs`` are anything :class:`pyproj.CRS` accepts.
    """
    from pyproj import CRS, Transformer

    nrows, ncols = shape
    cols, rows = np.meshgrid(np.arange(ncols + 1, dtype=float), np.arange(nrows + 1, dtype=float))
    a, b, c, d, e, f = transform.a, transform.b, transform.c, transform.d, transform.e, transform.f
    xs = a * cols + b * rows + c
    ys = d * cols + e * rows + f
    src = CRS.from_user_input(crs)
    dst = CRS.from_user_input(dst_crs)
    if not src.equals(dst):
        tr = Transformer.from_crs(src, dst, always_xy=True)
        xs, ys = tr.transform(xs, ys)
        xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    qx = np.stack([xs[:-1, :-1], xs[:-1, 1:], xs[1:, 1:], xs[1:, :-1]], axis=-1)
    qy = np.stack([ys[:-1, :-1], ys[:-1, 1:], ys[1:, 1:], ys[1:, :-1]], axis=-1)
    if not (np.isfinite(qx).all() and np.isfinite(qy).all()):
        raise ValueError(f"raster corners in CRS {src.to_string()} do not all transform to {dst.to_string()}")
    return qx, qy


def quad_areas(qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    """Area (m²) of each quadrilateral (shoelace relative to its first corner, orientation ignored)."""
    x = qx - qx[..., :1]
    y = qy - qy[..., :1]
    s = np.zeros(qx.shape[:-1])
    for k in range(4):
        j = (k + 1) % 4
        s += x[..., k] * y[..., j] - x[..., j] * y[..., k]
    return np.abs(s) / 2


@njit
def _clip_edge(px, py, n, ox, oy, axis, bound, keep_greater):
    """Clip polygon (px, py)[:n] to the half plane coordinate[axis] >= bound (or <=); into (ox, oy)."""
    m = 0
    for i in range(n):
        j = (i + 1) % n
        ai = px[i] if axis == 0 else py[i]
        aj = px[j] if axis == 0 else py[j]
        in_i = ai >= bound if keep_greater else ai <= bound
        in_j = aj >= bound if keep_greater else aj <= bound
        if in_i:
            ox[m] = px[i]
            oy[m] = py[i]
            m += 1
        if in_i != in_j:
            t = (bound - ai) / (aj - ai)
            ox[m] = px[i] + t * (px[j] - px[i])
            oy[m] = py[i] + t * (py[j] - py[i])
            m += 1
    return m


@njit
def _clipped_area(qx, qy, x0, y0, side, ax, ay, bx, by):
    """Area of the quadrilateral (qx, qy) inside the square [x0, x0 + side] × [y0, y0 + side].

    Computed in coordinates relative to (x0, y0): with RD coordinates of ~10⁵ m, the shoelace
    products of absolute coordinates would lose ~10⁻⁷ of a 25 m² cell's area to rounding."""
    for k in range(4):
        ax[k] = qx[k] - x0
        ay[k] = qy[k] - y0
    n = _clip_edge(ax, ay, 4, bx, by, 0, 0.0, True)
    n = _clip_edge(bx, by, n, ax, ay, 0, side, False)
    n = _clip_edge(ax, ay, n, bx, by, 1, 0.0, True)
    n = _clip_edge(bx, by, n, ax, ay, 1, side, False)
    s = 0.0
    for i in range(n):
        j = (i + 1) % n
        s += ax[i] * ay[j] - ax[j] * ay[i]
    return abs(s) / 2


@njit
def _spread_quads(qx, qy, total, area, xmin, ymax, cell, nrows, ncols, out):
    """Add each quadrilateral's ``total`` to ``out`` in proportion to the area it covers of each cell.

    qx, qy: (n, 4) corners (m, analysis CRS); total, area: (n,) value and area (m²) of each
    quadrilateral; the grid's cell (r, c) spans x in [xmin + c·cell, xmin + (c+1)·cell] and
    y in [ymax − (r+1)·cell, ymax − r·cell].  Quadrilaterals with total 0 are skipped.
    """
    ax = np.empty(_MAX_VERTS)
    ay = np.empty(_MAX_VERTS)
    bx = np.empty(_MAX_VERTS)
    by = np.empty(_MAX_VERTS)
    for i in range(qx.shape[0]):
        if total[i] == 0.0 or area[i] <= 0.0:
            continue
        c0 = int(np.floor((qx[i].min() - xmin) / cell))
        c1 = int(np.floor((qx[i].max() - xmin) / cell))
        r0 = int(np.floor((ymax - qy[i].max()) / cell))
        r1 = int(np.floor((ymax - qy[i].min()) / cell))
        c0 = max(c0, 0)
        r0 = max(r0, 0)
        c1 = min(c1, ncols - 1)
        r1 = min(r1, nrows - 1)
        per_m2 = total[i] / area[i]
        for r in range(r0, r1 + 1):
            y1 = ymax - r * cell
            y0 = y1 - cell
            for c in range(c0, c1 + 1):
                x0 = xmin + c * cell
                a = _clipped_area(qx[i], qy[i], x0, y0, cell, ax, ay, bx, by)
                if a > 0.0:
                    out[r, c] += per_m2 * a


def spread_totals(qx: np.ndarray, qy: np.ndarray, totals: np.ndarray, grid: Grid) -> np.ndarray:
    """Totals of source quadrilaterals spread over ``grid`` by exact area weights.

    ``qx, qy``: corners (…, 4) in the analysis CRS (from :func:`cell_quads`); ``totals``: the value of
    each quadrilateral (shape ``qx.shape[:-1]``).  Returns an array of ``grid.shape`` whose sum is
    Σ totals × (share of each quadrilateral inside the extent).
    """
    qx2 = np.ascontiguousarray(qx.reshape(-1, 4), dtype=np.float64)
    qy2 = np.ascontiguousarray(qy.reshape(-1, 4), dtype=np.float64)
    t = np.ascontiguousarray(np.asarray(totals, dtype=np.float64).reshape(-1))
    if t.size != qx2.shape[0]:
        raise ValueError(f"{t.size} totals for {qx2.shape[0]} quadrilaterals")
    out = np.zeros(grid.shape)
    _spread_quads(qx2, qy2, t, quad_areas(qx2, qy2), float(grid.xmin), float(grid.ymax), float(grid.cell),
                  grid.nrows, grid.ncols, out)
    return out


def in_extent_totals(qx: np.ndarray, qy: np.ndarray, totals: np.ndarray, grid: Grid) -> float:
    """Σ totals × (area of each quadrilateral inside the extent) / (its area), by shapely: the
    independent reference the regridded sum must equal."""
    import shapely

    qx2, qy2 = qx.reshape(-1, 4), qy.reshape(-1, 4)
    t = np.asarray(totals, dtype=float).reshape(-1)
    nz = t != 0
    if not nz.any():
        return 0.0
    coords = np.stack([qx2[nz], qy2[nz]], axis=-1)
    polys = shapely.polygons(np.concatenate([coords, coords[:, :1]], axis=1))
    extent = shapely.box(*grid.bounds)
    area = shapely.area(polys)
    share = np.where(area > 0, shapely.area(shapely.intersection(polys, extent)) / np.maximum(area, 1e-300), 0.0)
    return float((t[nz] * share).sum())
