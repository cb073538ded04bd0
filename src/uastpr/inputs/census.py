"""Census input: read CBS population areas and rasterise them onto the analysis grid.

Sources:

* CBS 100 m / 500 m "vierkant" grid squares (GeoPackage, column ``aantal_inwoners``);
* CBS Wijk- en Buurtkaart polygons (column ``AANT_INW``);
* a uniform density (persons/km²) over the whole extent, a reference case.

A census file holds polygons, points, or both (Polygon / MultiPolygon, Point / MultiPoint);
any other geometry type (lines, collections) is refused, naming the file.  Every area's
population is spread uniformly over its area and each analysis cell gets the share of the
area it covers, so every area's total is conserved (the part of an area outside the extent
is reported, not moved inside).  Squares aligned with the grid are assigned exactly; other
polygons are supersampled (``supersample``² sub-cells per cell) to find the covered share,
and the population of each polygon is then divided over the sub-cells it covers, which
conserves its in-extent total exactly.  A point (e.g. an address count) puts its persons in
the cell holding it (:meth:`Grid.rowcol`); a MultiPoint shares its persons equally among
its points.  Persons on the grid must equal the persons of the features inside it to
``CONSERVATION_RTOL``, or rasterisation fails naming the file and both numbers.

CBS secret / no-data codes: the vierkant statistics write -99995 … -99999 for suppressed
or unknown values (-99997 = "geheim", fewer than 5 residents), the Wijk- en Buurtkaart
-99999995 … -99999999 (-99999999 = no data or confidential).  Areas with such a code get
``secret_value`` persons (default 0: treated as empty) and their number is logged.  Any
other negative value, or a missing (NaN) value, is an error naming the file, column and
rows.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .. import CRS
from ..physics.grid import Grid

log = logging.getLogger(__name__)

GRID_SECRET_CODES = frozenset(range(-99999, -99994))
AREA_TYPES = ("Polygon", "MultiPolygon")
POINT_TYPES = ("Point", "MultiPoint")
#: Largest relative difference allowed between persons in (features inside the grid) and on the grid.
CONSERVATION_RTOL = 1e-9
POLYGON_SECRET_CODES = frozenset(range(-99999999, -99999994))


class CensusError(ValueError):
    """Bad census input; the message names the file and column."""


def read_census(path, column: str, *, source: str = "cbs_polygons", layer: str | None = None,
                secret_value: float = 0.0, crs=CRS):
    """Read a CBS census file as a GeoDataFrame in ``crs`` (the analysis CRS, default
    EPSG:28992; a file in another CRS is reprojected) with a float ``population`` column.

    Raises :class:`CensusError` for a file without CRS, a missing column, NaN values or
    negative values other than the CBS codes of ``source``.
    """
    import geopandas as gpd

    path = Path(path)
    if not path.is_file():
        raise CensusError(f"{path}: census file not found")
    try:
        gdf = gpd.read_file(path, layer=layer, engine="pyogrio", fid_as_index=True)
    except Exception as exc:  # pyogrio raises several error types for unreadable files
        raise CensusError(f"{path}: cannot read as a vector file ({exc})") from exc
    if gdf.crs is None:
        raise CensusError(f"{path}: the census has no CRS; expected a CRS, e.g. EPSG:28992 (RD New)")
    if column not in gdf.columns:
        cols = [c for c in gdf.columns if c != "geometry"]
        raise CensusError(f"{path}: population column '{column}' not found; columns are {cols}")
    if not gdf.crs.equals(crs):
        kind = "geographic" if gdf.crs.is_geographic else "projected"
        log.warning("%s: census is in %s CRS %s; reprojecting to %s", path, kind, gdf.crs.to_string(), crs)
        gdf = gdf.to_crs(crs)
    empty = gdf.geometry.is_empty | gdf.geometry.isna()
    if empty.any():
        log.warning("%s: dropping %d features with empty geometry", path, int(empty.sum()))
        gdf = gdf[~empty]
    if len(gdf) == 0:
        raise CensusError(f"{path}: the census has no features with a geometry; expected areas or points "
                          "with a population column")
    check_geometry_types(gdf, path)
    import pandas as pd

    raw = pd.to_numeric(gdf[column], errors="coerce")
    bad_type = raw.isna() & gdf[column].notna()
    nan = raw.isna()
    if nan.any():
        rows = gdf.index[nan.to_numpy()][:10].tolist()
        what = "non-numeric" if bad_type.any() else "missing (NaN)"
        raise CensusError(f"{path}: column '{column}' has {int(nan.sum())} {what} values (features with FID {rows}…); "
                          "expected a count of persons >= 0 or a CBS secret code")
    codes = GRID_SECRET_CODES if source == "cbs_grid" else POLYGON_SECRET_CODES
    values = raw.to_numpy(dtype=float)
    secret = np.isin(values, list(codes))
    negative = (values < 0) & ~secret
    if negative.any():
        rows = gdf.index[negative][:10].tolist()
        raise CensusError(f"{path}: column '{column}' has {int(negative.sum())} negative values that are not "
                          f"CBS secret/no-data codes (e.g. {values[negative][:5].tolist()} at features with FID "
                          f"{rows}); "
                          f"expected persons >= 0 or one of {sorted(codes)}")
    if secret.any():
        log.warning("%s: %d areas carry a CBS secret/no-data code in '%s'; each is given %g persons",
                    path, int(secret.sum()), column, secret_value)
    values = np.where(secret, float(secret_value), values)
    out = gdf[["geometry"]].copy()
    out["population"] = values
    out.attrs["n_secret"] = int(secret.sum())
    out.attrs["source_path"] = str(path)
    return out


def add_supplement(primary, supplement, path="supplement"):
    """``primary`` with the areas of ``supplement`` that lie outside it (census.supplement_path).

    A supplement area whose representative point lies inside the union of the primary areas is
    dropped (the primary census counts those residents); every other one is clipped to the
    outside of that union, keeping its residents per m², so the residents of a clipped-off
    sliver are dropped too.  Returns the combined GeoDataFrame and what was kept and dropped.
    """
    import geopandas as gpd
    import pandas as pd

    is_area = primary.geom_type.isin(AREA_TYPES)
    union = primary.geometry[is_area].union_all()
    sup_area = supplement.geom_type.isin(AREA_TYPES)
    if not sup_area.all():
        raise CensusError(f"{path}: the supplement holds {int((~sup_area).sum())} non-area features (e.g. FID "
                          f"{supplement.index[~sup_area][:5].tolist()}); expected areas (Polygon / MultiPolygon)")
    inside = supplement.representative_point().within(union).to_numpy()
    rest = supplement[~inside]
    area = rest.geometry.area.to_numpy()
    clipped = rest.geometry.difference(union)
    share = np.where(area > 0, clipped.area.to_numpy() / np.maximum(area, 1e-300), 0.0)
    kept = rest[["geometry"]].copy()
    kept["geometry"] = clipped.to_numpy()
    kept["population"] = rest["population"].to_numpy(dtype=float) * share
    kept = kept[~kept.geometry.is_empty]
    kept.index = [f"{path}:{i}" for i in kept.index]
    info = {"supplement_path": str(path), "supplement_areas_inside_primary": int(inside.sum()),
            "supplement_residents_inside_primary": float(supplement["population"][inside].sum()),
            "supplement_areas_added": int(len(kept)),
            "supplement_residents_added": float(kept["population"].sum()),
            "supplement_residents_clipped_off": float((rest["population"].to_numpy(dtype=float) * (1 - share)).sum())}
    log.info("%s: %d areas inside the primary census dropped (%.0f residents); %d added outside it (%.1f residents, "
             "%.1f clipped off where they overlap it)", path, info["supplement_areas_inside_primary"],
             info["supplement_residents_inside_primary"], info["supplement_areas_added"],
             info["supplement_residents_added"], info["supplement_residents_clipped_off"])
    out = gpd.GeoDataFrame(pd.concat([primary[["geometry", "population"]], kept]), geometry="geometry",
                           crs=primary.crs)
    out.attrs = dict(primary.attrs)
    return out, info


def _aligned_rectangles(gdf, grid: Grid) -> bool:
    """True when every geometry is an axis-aligned rectangle with edges on grid lines."""
    b = gdf.geometry.bounds.to_numpy()
    box_area = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    if not np.allclose(gdf.geometry.area.to_numpy(), box_area, rtol=1e-9, atol=1e-6):
        return False
    off = (b - np.array([grid.xmin, grid.ymin, grid.xmin, grid.ymin])) / grid.cell
    return bool(np.allclose(off, np.round(off), atol=1e-6))


def check_geometry_types(gdf, path="census") -> None:
    """Raise :class:`CensusError` unless every geometry is a polygon or a point (single or multi)."""
    types = gdf.geom_type
    bad = ~types.isin(AREA_TYPES + POINT_TYPES)
    if bad.any():
        counts = types[bad].value_counts()
        found = ", ".join(f"{n} {t}" for t, n in counts.items())
        raise CensusError(f"{path}: the census holds {found} feature(s) (e.g. FID {gdf.index[bad][:5].tolist()}); "
                          f"expected areas ({' / '.join(AREA_TYPES)}) or points ({' / '.join(POINT_TYPES)}) "
                          "with a population each")


class InExtent(NamedTuple):
    """The part of a census inside the grid: its areas (with their in-extent persons ``pop_in``,
    spread uniformly over each area's in-extent part), its points in cells, and the persons the
    grid must end up holding (``expected``)."""

    areas: object
    pop_in: np.ndarray
    pt_rows: np.ndarray
    pt_cols: np.ndarray
    pt_pop: np.ndarray
    expected: float


def census_in_extent(gdf, grid: Grid, path="census") -> InExtent:
    """Split a census into areas and points and keep what lies inside ``grid``; raise
    :class:`CensusError` for an empty census, a geometry that is neither, or no overlap."""
    from shapely.geometry import box

    if len(gdf) == 0:
        raise CensusError(f"{path}: the census has no features")
    check_geometry_types(gdf, path)
    is_point = gdf.geom_type.isin(POINT_TYPES).to_numpy()
    areas, points = gdf[~is_point], gdf[is_point]
    extent = box(*grid.bounds)
    areas = areas[areas.geometry.intersects(extent)]
    area = areas.geometry.area.to_numpy()
    share_in = np.where(area > 0, areas.geometry.intersection(extent).area.to_numpy() / np.maximum(area, 1e-300), 1.0)
    pop_in = areas["population"].to_numpy(dtype=float) * share_in
    pt_rows, pt_cols, pt_pop = _points_in_grid(points, grid)
    if len(areas) == 0 and pt_pop.size == 0:
        tb = [round(v) for v in gdf.total_bounds]
        raise CensusError(f"{path}: the census (bounds {tb}) does not overlap the analysis extent {list(grid.bounds)}")
    return InExtent(areas, pop_in, pt_rows, pt_cols, pt_pop, float(pop_in.sum()) + float(pt_pop.sum()))


def conservation_error(got: float, expected: float) -> float:
    """|got − expected| / expected (|got| when nothing is expected): persons on the grid against
    the persons that should be there."""
    return abs(got - expected) / expected if expected > 0 else abs(got)


def check_conserved(path, what: str, expected: float, got: float, where: str = "inside the extent") -> None:
    """Raise :class:`CensusError` naming ``path`` and ``what`` (the step that lost persons) when
    ``got`` persons on the grid differ from the ``expected`` persons ``where`` by more than
    ``CONSERVATION_RTOL`` (relative)."""
    rel = conservation_error(got, expected)
    if not rel <= CONSERVATION_RTOL:
        raise CensusError(f"{path}: {what} lost persons: {expected:.6f} {where} but {got:.6f} on the grid "
                          f"(relative error {rel:.3g} > {CONSERVATION_RTOL:g})")


def place_missed_areas(out: np.ndarray, areas, missed: np.ndarray, pop_in: np.ndarray, grid: Grid) -> None:
    """Add the persons of the ``missed`` areas (indices into ``areas``: too small to catch a
    sub-cell) to ``out`` at a point inside each one's in-extent part."""
    from shapely.geometry import box

    if missed.size == 0:
        return
    pts = areas.geometry.iloc[missed].intersection(box(*grid.bounds)).representative_point()
    rows, cols = grid.rowcol(pts.x.to_numpy(), pts.y.to_numpy())
    ok = rows >= 0
    np.add.at(out, (rows[ok], cols[ok]), pop_in[missed][ok])
    log.warning("%d small areas caught no sub-cell; their %.1f persons were put at a point inside each",
                missed.size, pop_in[missed].sum())


def rasterize_population(gdf, grid: Grid, *, supersample: int = 5, path: str = "census") -> np.ndarray:
    """Persons per cell on ``grid`` from areas and points with a ``population`` column (in the grid's CRS).

    Conserves each area's in-extent population and puts each point's persons in the cell
    holding it; logs the share outside the extent.  Raises :class:`CensusError` for a
    geometry that is neither, for a census that does not overlap the grid, and when the
    persons on the grid differ from those of the features inside it by more than
    ``CONSERVATION_RTOL`` (relative).
    """
    areas, pop_in, pt_rows, pt_cols, pt_pop, expected = census_in_extent(gdf, grid, path)
    total_all = float(gdf["population"].sum())
    if total_all > 0:
        log.info("%s: %.1f of %.1f persons (%.3f %%) lie inside the extent", path, expected, total_all,
                 100 * expected / total_all)

    if len(areas) == 0:
        out = np.zeros(grid.shape)
        method = "no areas"
    elif _aligned_rectangles(areas, grid):
        out = _rasterize_aligned(areas, grid, pop_in)
        method = "aligned squares (exact)"
    else:
        out = _rasterize_supersampled(areas, grid, pop_in, supersample)
        method = f"polygons supersampled {supersample}x{supersample}"
    np.add.at(out, (pt_rows, pt_cols), pt_pop)
    got = float(out.sum())
    rel = conservation_error(got, expected)
    log.info("%s: rasterised %d areas (%s) and %d points: %.1f persons on the grid, %.2e relative to the "
             "in-extent total", path, len(areas), method, pt_pop.size, got, rel)
    check_conserved(path, "rasterisation", expected, got,
                    f"persons in the features inside the grid ({len(areas)} areas, {pt_pop.size} points)")
    return out


def _points_in_grid(points, grid: Grid):
    """Rows, columns and persons of the points inside ``grid`` (a MultiPoint's persons shared by its points)."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)
    parts = points.geometry.count_geometries().to_numpy()
    each = points.geometry.explode(index_parts=False)
    pop = np.repeat(points["population"].to_numpy(dtype=float) / np.maximum(parts, 1), parts)
    rows, cols = grid.rowcol(each.x.to_numpy(), each.y.to_numpy())
    inside = rows >= 0
    return rows[inside], cols[inside], pop[inside]


def _rasterize_aligned(gdf, grid: Grid, pop_in: np.ndarray) -> np.ndarray:
    out = np.zeros(grid.shape)
    b = gdf.geometry.bounds.to_numpy()
    c0 = np.round((b[:, 0] - grid.xmin) / grid.cell).astype(int)
    c1 = np.round((b[:, 2] - grid.xmin) / grid.cell).astype(int)
    r0 = np.round((grid.ymax - b[:, 3]) / grid.cell).astype(int)
    r1 = np.round((grid.ymax - b[:, 1]) / grid.cell).astype(int)
    for i in range(len(gdf)):
        rr0, rr1 = max(r0[i], 0), min(r1[i], grid.nrows)
        cc0, cc1 = max(c0[i], 0), min(c1[i], grid.ncols)
        n_in = (rr1 - rr0) * (cc1 - cc0)
        if n_in > 0 and pop_in[i] != 0:
            out[rr0:rr1, cc0:cc1] += pop_in[i] / n_in
    return out


def _rasterize_supersampled(gdf, grid: Grid, pop_in: np.ndarray, ss: int) -> np.ndarray:
    from affine import Affine
    from rasterio.features import rasterize

    fine_shape = (grid.nrows * ss, grid.ncols * ss)
    fine_t = grid.transform @ Affine.scale(1.0 / ss)
    ids = rasterize(((geom, i + 1) for i, geom in enumerate(gdf.geometry)), out_shape=fine_shape,
                    transform=fine_t, fill=0, dtype="int32", all_touched=False)
    counts = np.bincount(ids.ravel(), minlength=len(gdf) + 1)
    weight = np.zeros(len(gdf) + 1)
    hit = counts[1:] > 0
    weight[1:][hit] = pop_in[hit] / counts[1:][hit]
    out = np.zeros(grid.shape)
    strip = max(1, 4_000_000 // (fine_shape[1] * ss))  # coarse rows per strip, bounded memory
    for r in range(0, grid.nrows, strip):
        block = weight[ids[r * ss:(r + strip) * ss]]
        out[r:r + strip] = block.reshape(-1, ss, grid.ncols, ss).sum(axis=(1, 3))
    place_missed_areas(out, gdf, np.flatnonzero(~hit & (pop_in > 0)), pop_in, grid)
    return out


def uniform_population(grid: Grid, density_per_km2: float) -> np.ndarray:
    """A constant density (persons/km²) over the whole extent, as persons per cell."""
    if density_per_km2 < 0:
        raise CensusError(f"uniform density must be >= 0 persons/km², got {density_per_km2}")
    return np.full(grid.shape, density_per_km2 * grid.cell_area / 1e6)


def residents_within(population: np.ndarray, grid: Grid, xy, radius_m: float) -> float:
    """Persons in cells whose centre is within ``radius_m`` of ``xy``."""
    return float(population[grid.distance_from(*xy) <= radius_m].sum())


def residents_in_square(population: np.ndarray, grid: Grid, xy, side_m: float) -> float:
    """Persons in cells whose centre lies in the axis-aligned square of side ``side_m`` centred on ``xy``."""
    h = side_m / 2
    xs = np.abs(grid.x_centres() - xy[0]) < h
    ys = np.abs(grid.y_centres() - xy[1]) < h
    return float(population[np.ix_(ys, xs)].sum())
