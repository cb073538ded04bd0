"""What the scenario map shows beside the risk grids (:func:`uastpr.stages.map.map_scenario`):
the route sets with their footprints, read from the routes.geojson files of the He ratios and
the operator's, and the context inside the extent (census areas, water from the land cover)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..inputs.worldcover import WATER_CLASS


def files(value) -> list[str]:
    """A rule input that is one path or a list of them, as a list of paths."""
    return [str(value)] if isinstance(value, (str, os.PathLike)) else [str(v) for v in value]


def read_geojson(path) -> dict:
    """A GeoJSON FeatureCollection (an error naming ``path`` for anything else)."""
    fc = json.loads(Path(path).read_text(encoding="utf-8"))
    if fc.get("type") != "FeatureCollection" or not isinstance(fc.get("features"), list):
        raise ValueError(f"{path}: expected a GeoJSON FeatureCollection")
    return fc


def route_sets(ratios, routes, footprints=None, operation_routes=None,
               operation_footprints=None) -> tuple[dict, dict | None]:
    """The map's route sets by name and their footprints (None without any): the routes.geojson
    of each ratio (``routes``, in the order of ``ratios``), the SORA footprint GeoJSONs of each
    (``footprints``, same order) and the operator's routes and footprints (the set "operator")."""
    routes_files = files(routes)
    if len(routes_files) != len(ratios):
        raise ValueError(f"{len(routes_files)} routes files for {len(ratios)} ratios {list(ratios)}")
    sets = {str(r): read_geojson(f) for r, f in zip(ratios, routes_files)}
    for r, fc in sets.items():  # the files hold the tag ("1-4", which no GIS reader takes for a time); shown: "1:4"
        for f in fc["features"]:
            f["properties"]["ratio"] = r
    prints = None
    if footprints:
        fp_files = files(footprints)
        if len(fp_files) != len(ratios):
            raise ValueError(f"{len(fp_files)} footprint files for {len(ratios)} ratios {list(ratios)}")
        prints = {str(r): read_geojson(f) for r, f in zip(ratios, fp_files)}
    if operation_routes:
        fc = read_geojson(operation_routes)
        for k, f in enumerate(fc["features"]):  # the He route fields an operator route has no value for
            f["properties"].setdefault("ratio", f"operator, hub {f['properties'].get('hub')}")
            f["properties"].setdefault("dest_id", k)
        sets["operator"] = fc
        if operation_footprints:
            prints = {**(prints or {}), "operator": read_geojson(operation_footprints)}
    return sets, prints


def map_context(areas_path, landcover_path, bounds, crs) -> dict:
    """The map's context inside ``bounds`` (x0, y0, x1, y1, m in ``crs``): ``areas``, the census
    areas' polygons (any vector file; points and other geometries left out), and ``water``,
    the polygons of the land cover's water cells (ESA WorldCover class 80), both in ``crs``;
    each only when its path is given."""
    import geopandas as gpd
    import rasterio
    import rasterio.features
    import rasterio.windows
    import shapely
    import shapely.affinity
    from shapely.geometry import box, shape

    frame = box(*bounds)
    out = {}
    if areas_path:
        a = gpd.read_file(areas_path, engine="pyogrio")
        if a.crs is None:
            raise ValueError(f"{areas_path}: the census file has no CRS")
        a = a[a.geometry.geom_type.isin(["Polygon", "MultiPolygon"])].to_crs(crs)
        a = a[a.intersects(frame)]
        out["areas"] = gpd.GeoDataFrame(geometry=a.geometry.intersection(frame).to_numpy(), crs=crs)
    if landcover_path:
        with rasterio.open(landcover_path) as src:
            if src.crs is None:
                raise ValueError(f"{landcover_path}: the land cover has no CRS")
            lb = gpd.GeoSeries([frame], crs=crs).to_crs(src.crs).total_bounds
            win = rasterio.windows.from_bounds(*lb, transform=src.transform).round_offsets().round_lengths()
            win = win.intersection(rasterio.windows.Window(0, 0, src.width, src.height))
            band = src.read(1, window=win)
            t, c0, r0 = src.transform, float(win.col_off), float(win.row_off)
            # shapes in pixel coordinates of the window, placed by its affine here (rasterio's own
            # placement multiplies affines with an operator affine deprecates)
            place = (t.a, t.b, t.d, t.e, t.c + t.a * c0 + t.b * r0, t.f + t.d * c0 + t.e * r0)
            polys = [shapely.affinity.affine_transform(shape(g), place)
                     for g, v in rasterio.features.shapes((band == WATER_CLASS).astype(np.uint8),
                                                          mask=band == WATER_CLASS) if v == 1]
            w = gpd.GeoDataFrame(geometry=polys, crs=src.crs).to_crs(crs)
        if len(w):
            w = gpd.GeoDataFrame(geometry=[shapely.union_all(w.geometry.to_numpy()).intersection(frame)], crs=crs)
            w = w.explode(index_parts=False)
        out["water"] = w[~w.geometry.is_empty]
    return out
