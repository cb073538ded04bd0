"""Small He cases for the stage tests: the OD table, the wind table and straight paths from a hub,
written as the He rules read them (tests/test_stages.py, test_shelter.py, test_volume_aware.py)."""

from __future__ import annotations

import geopandas as gpd
import numpy as np
import pandas as pd
import shapely

from uastpr import CRS
from uastpr.io import write_table


def write_od_and_wind(d, dest, flights_per_year, population=(50.0, 80.0, 20.0)) -> None:
    """``od.parquet`` (OD ids 10, 11, … at ``dest``, n × 2 m, with their flights a year) and
    ``wind.parquet`` (40 hours, 2.0–5.9 m/s at 10 m, directions 0–351° in steps of 9°) in ``d``."""
    dest = np.asarray(dest, dtype=float)
    ids = 10 + np.arange(len(dest))
    write_table(pd.DataFrame({"od_id": ids, "dest_x_m": dest[:, 0], "dest_y_m": dest[:, 1],
                              "population": list(population), "flights_per_year": list(flights_per_year)}),
                d / "od.parquet")
    t = np.arange(40)
    write_table(pd.DataFrame({"speed10_ms": 2.0 + 0.1 * t, "dd_deg": 9.0 * t, "dd_grid_deg": 9.0 * t}),
                d / "wind.parquet")


def write_straight_paths(d, hub, dest, ratio: str = "1:1") -> None:
    """``paths.gpkg``: one straight path of ``ratio`` from ``hub`` to each of ``dest`` (ids 10, 11, …)."""
    lines = [shapely.LineString([list(hub), list(p)]) for p in np.asarray(dest, dtype=float)]
    gpd.GeoDataFrame({"dest_id": 10 + np.arange(len(lines)), "ratio": ratio, "length_m": [g.length for g in lines],
                      "risk_integral": 0.0, "n_waypoints": 2}, geometry=lines, crs=CRS).to_file(
        d / "paths.gpkg", layer="paths", driver="GPKG", engine="pyogrio")
