"""Path files: planned nominal paths as GeoPackage LineStrings (in the analysis CRS), written and read.

The planning search (:mod:`uastpr.planning.plan`) works on arrays; this module turns its
:class:`~uastpr.planning.plan.PathSet` into a GeoDataFrame, writes it, and reads the polylines of one
ratio back for the simulation and the figures.
"""

from __future__ import annotations

from collections.abc import Mapping

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely

from .. import CRS
from .plan import PathSet


def paths_to_geodataframe(paths: PathSet | Mapping[str, PathSet], dest_ids=None, crs=CRS) -> gpd.GeoDataFrame:
    """LineStrings in ``crs`` (the analysis CRS, default EPSG:28992), one row per destination and ratio.

    Columns ``dest_id`` (``dest_ids`` or 0…n−1), ``ratio`` ("1:4"), ``length_m`` (m),
    ``risk_integral`` (∫ρ ds, persons/km), ``n_waypoints``.
    """
    sets = [paths] if isinstance(paths, PathSet) else list(paths.values())
    frames = []
    for ps in sets:
        offsets, xy = ps.coords()
        lines = shapely.linestrings(xy, indices=np.repeat(np.arange(len(ps)), np.diff(offsets)))
        frames.append(
            gpd.GeoDataFrame(
                {
                    "dest_id": np.arange(len(ps)) if dest_ids is None else np.asarray(dest_ids),
                    "ratio": ps.ratio,
                    "length_m": ps.length_m,
                    "risk_integral": ps.risk_integral,
                    "n_waypoints": ps.n_waypoints,
                },
                geometry=lines,
                crs=crs,
            )
        )
    return gpd.GeoDataFrame(pd.concat(frames, ignore_index=True), crs=crs)


def write_paths_gpkg(gdf: gpd.GeoDataFrame, path, layer: str = "paths") -> None:
    """Write paths from :func:`paths_to_geodataframe` to a GeoPackage layer (pyogrio)."""
    gdf.to_file(path, layer=layer, driver="GPKG", engine="pyogrio")


def read_paths(path, ratio: str | None = None) -> gpd.GeoDataFrame:
    """The paths of a GeoPackage from :func:`write_paths_gpkg`, of one ``ratio`` if given, by
    ``dest_id``; a ratio with no paths is an error naming the file."""
    paths = gpd.read_file(path, engine="pyogrio")
    if ratio is not None:
        paths = paths[paths["ratio"] == ratio].sort_values("dest_id")
        if paths.empty:
            raise ValueError(f"{path}: no paths for ratio {ratio}")
    return paths


def polylines(paths: gpd.GeoDataFrame) -> list[np.ndarray]:
    """The (n, 2) vertex arrays (m) of the paths' LineStrings, in row order."""
    return [np.asarray(g.coords)[:, :2] for g in paths.geometry]
