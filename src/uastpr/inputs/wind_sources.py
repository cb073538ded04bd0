"""Wind records other than KNMI's: a plain CSV (wind.source ``csv``) and an ERA5-style NetCDF
(``era5``), each turned into the hourly wind table of :func:`uastpr.inputs.wind.wind_table`.

CSV: a header line, then one row per hour with the UTC time (ISO 8601; naive times are UTC,
an explicit offset is converted), the direction the wind comes FROM in degrees true (360 = N,
90 = E; 0 = calm and 990 = variable, as KNMI) and the mean speed (m/s) at
wind.measurement_height_m.  A row with a blank direction or speed is dropped and counted; a
non-numeric or out-of-range value, a bad time or a repeated time is an error naming the file
and line.

ERA5: the variables ``u10`` and ``v10`` (m/s, 10 m, eastward and northward: the direction the
wind blows towards) on dims (``time`` or ``valid_time``, ``latitude``, ``longitude``), read at
the grid point nearest the hub (analysis CRS → lon/lat by pyproj).  The speed is √(u² + v²) and
the direction it comes from (270° − atan2(v, u)) mod 360 in (0, 360]; a zero vector is calm.
An hour with u10 or v10 missing (NaN) is dropped and counted; an infinite value or a repeated
time is an error naming the variable and index.  The locked environment has no netCDF4 or
h5netcdf, so files are read with xarray's scipy engine: NetCDF 3 (classic or 64-bit offset).
"""

from __future__ import annotations

import csv
import logging
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..physics.grid import DEFAULT_CRS, xy_to_lonlat
from .wind import WindError, wind_table

log = logging.getLogger(__name__)

DEFAULT_CSV_COLUMNS = {"time": "time_utc", "direction": "dd_deg", "speed": "speed_ms"}
ERA5_TIME_DIMS = ("time", "valid_time")


def _refuse_repeats(path, times: pd.DatetimeIndex, at, ref) -> None:
    """Raise :class:`WindError` at the first repeated time; ``at(i)`` / ``ref(i)`` name row ``i``
    after the path and in the text (a line number, or a time index)."""
    dup = times.duplicated(keep="first")
    if dup.any():
        i = int(np.flatnonzero(dup)[0])
        j = int(np.flatnonzero(times == times[i])[0])
        raise WindError(f"{path}:{at(i)}: time {times[i]} repeats {ref(j)} ({int(dup.sum())} repeated "
                        "hour(s) in all); a repeated hour is usually two records concatenated")


def read_wind_csv(path, columns: dict | None = None) -> tuple[pd.DataFrame, dict]:
    """Rows of a wind CSV as columns time_utc (UTC, naive), dd_deg, speed_ms, and counts.

    Raises :class:`WindError` naming the file and line of a malformed row or repeated time.
    """
    path = Path(path)
    cols = {**DEFAULT_CSV_COLUMNS, **(columns or {})}
    if not path.is_file():
        raise WindError(f"{path}: wind file not found")
    with open(path, encoding="utf-8-sig", newline="") as fh:
        reader = csv.reader(fh)
        header = [c.strip() for c in next(reader, [])]
        missing = [f"'{n}' (wind.csv_columns.{role})" for role, n in cols.items() if n not in header]
        if missing:
            raise WindError(f"{path}:1: header {header} lacks column(s) {', '.join(missing)}")
        it, idd, isp = (header.index(cols[k]) for k in ("time", "direction", "speed"))
        times, dds, sps, lines = [], [], [], []
        rows = blank = 0
        for fields in reader:
            lineno = reader.line_num
            if not fields or all(not f.strip() for f in fields):
                continue
            rows += 1
            if len(fields) != len(header):
                raise WindError(f"{path}:{lineno}: malformed row {','.join(fields)[:60]!r}: expected "
                                f"{len(header)} comma-separated fields ({','.join(header)}), got {len(fields)}")
            t, d, sp = fields[it].strip(), fields[idd].strip(), fields[isp].strip()
            if not t:
                raise WindError(f"{path}:{lineno}: blank time in column '{cols['time']}'")
            if d == "" or sp == "":
                blank += 1
                times.append(t)
                dds.append(math.nan)
                sps.append(math.nan)
                lines.append(lineno)
                continue
            try:
                dv, sv = float(d), float(sp)
            except ValueError:
                raise WindError(f"{path}:{lineno}: direction {d!r} and speed {sp!r} must be numbers "
                                f"(columns '{cols['direction']}', '{cols['speed']}')") from None
            if not (0 <= dv <= 360 or dv == 990):
                raise WindError(f"{path}:{lineno}: direction {dv:g} is not 0..360 (from, degrees true) or 990 "
                                "(variable)")
            if not (sv >= 0 and math.isfinite(sv)):
                raise WindError(f"{path}:{lineno}: speed {sv:g} m/s is not a finite value >= 0")
            times.append(t)
            dds.append(dv)
            sps.append(sv)
            lines.append(lineno)
    if not times:
        raise WindError(f"{path}: no data rows below the header")
    parsed = pd.to_datetime(pd.Series(times), utc=True, errors="coerce", format="ISO8601")
    if parsed.isna().any():
        i = int(np.flatnonzero(parsed.isna().to_numpy())[0])
        raise WindError(f"{path}:{lines[i]}: time {times[i]!r} is not an ISO 8601 date-time "
                        f"(column '{cols['time']}')")
    idx = pd.DatetimeIndex(parsed.dt.tz_convert("UTC").dt.tz_localize(None))
    _refuse_repeats(path, idx, lines.__getitem__, lambda j: f"line {lines[j]}")
    table = pd.DataFrame({"time_utc": idx, "dd_deg": dds, "speed_ms": sps})
    keep = table["dd_deg"].notna().to_numpy()
    return table[keep].reset_index(drop=True), {"rows": rows, "dropped_blank": blank}


def open_era5(path):
    """The ERA5-style dataset (xarray, scipy engine) with u10 and v10; raises :class:`WindError`."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise WindError(f"{path}: wind file not found")
    try:
        ds = xr.open_dataset(path, engine="scipy")
    except Exception as exc:  # scipy raises TypeError / ValueError for what it cannot read
        raise WindError(f"{path}: cannot read as NetCDF 3 ({exc}); expected an ERA5-style file with u10 and v10 "
                        "(write NetCDF 4 files as NetCDF 3, e.g. xarray to_netcdf(format='NETCDF3_64BIT'))") from exc
    for var in ("u10", "v10"):
        if var not in ds.variables:
            ds.close()
            raise WindError(f"{path}: variable '{var}' not found; variables are {sorted(ds.data_vars)}")
        dims = ds[var].dims
        tdim = [d for d in dims if d in ERA5_TIME_DIMS]
        other = [d for d in dims if d not in ERA5_TIME_DIMS + ("latitude", "longitude") and ds.sizes[d] != 1]
        if len(tdim) != 1 or "latitude" not in dims or "longitude" not in dims or other:
            ds.close()
            raise WindError(f"{path}: variable '{var}' has dims {dims}; expected (time or valid_time, latitude, "
                            "longitude), other dims of size 1")
    return ds


def hub_lonlat(hub_xy, crs=DEFAULT_CRS) -> tuple[float, float]:
    """(lon, lat) in degrees (WGS 84) of a point in ``crs`` (the analysis CRS)."""
    return xy_to_lonlat(crs, hub_xy[0], hub_xy[1])


def _field(ds, var):
    """``ds[var]`` on its (time, latitude, longitude) dims, the others (of size 1) dropped: a file
    of one hour keeps its time dim."""
    da = ds[var]
    return da.squeeze([d for d in da.dims if d not in ERA5_TIME_DIMS + ("latitude", "longitude")], drop=True)


def era5_grid_point(path, ds, lon: float, lat: float, *, max_distance_km: float) -> tuple[float, float, float]:
    """(longitude, latitude, distance in km) of the grid point of ``ds`` nearest (lon, lat), in
    the file's longitude convention; raises :class:`WindError` naming the file, the point and the
    distance when it lies farther than ``max_distance_km`` (geodesic, WGS 84)."""
    from pyproj import Geod

    lons = ds["longitude"].to_numpy()
    if lons.size and np.nanmax(lons) > 180:  # 0..360 longitudes
        lon = lon % 360.0
    point = _field(ds, "u10").sel({"latitude": lat, "longitude": lon}, method="nearest")
    glon, glat = float(point["longitude"]), float(point["latitude"])
    dist_km = Geod(ellps="WGS84").inv(lon, lat, glon, glat)[2] / 1000.0
    if not dist_km <= max_distance_km:
        raise WindError(f"{path}: the grid point nearest the hub (lon {lon:.4f}, lat {lat:.4f}) is lon {glon:.3f}, "
                        f"lat {glat:.3f}, {dist_km:,.1f} km away; expected one within wind.era5_max_distance_km = "
                        f"{max_distance_km:g} km (a file of another region?)")
    return glon, glat, dist_km


def read_era5(path, hub_xy, crs=DEFAULT_CRS, *, max_distance_km: float = 50.0) -> tuple[pd.DataFrame, dict]:
    """u10, v10 at the grid point nearest the hub (``hub_xy`` in ``crs``) as columns time_utc,
    dd_deg, speed_ms, and counts; refused when that point lies farther than ``max_distance_km``."""
    ds = open_era5(path)
    with ds:
        lon, lat = hub_lonlat(hub_xy, crs)
        glon, glat, dist_km = era5_grid_point(path, ds, lon, lat, max_distance_km=max_distance_km)
        if float(ds["longitude"].max()) > 180:
            lon = lon % 360.0
        u, v = _field(ds, "u10"), _field(ds, "v10")
        tdim = [d for d in u.dims if d in ERA5_TIME_DIMS][0]
        pt = {"latitude": glat, "longitude": glon}
        u = u.sel(pt)
        v = v.sel(pt)
        times = pd.DatetimeIndex(ds[tdim].to_numpy())
        uu = u.transpose(tdim).to_numpy().astype(float)
        vv = v.transpose(tdim).to_numpy().astype(float)
    for name, arr in (("u10", uu), ("v10", vv)):
        bad = np.isinf(arr)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise WindError(f"{path}: variable '{name}' is infinite at {tdim} index {i} ({times[i]}); "
                            "expected m/s or missing (NaN)")
    if times.tz is not None:
        times = times.tz_convert("UTC").tz_localize(None)
    _refuse_repeats(path, times, lambda i: f" {tdim} index {i}", lambda j: f"{tdim} index {j}")
    missing = np.isnan(uu) | np.isnan(vv)
    if missing.any():
        log.warning("%s: %d hours with u10 or v10 missing (e.g. %s index %d)", path, int(missing.sum()), tdim,
                    int(np.flatnonzero(missing)[0]))
    speed = np.hypot(uu, vv)
    dd = np.mod(270.0 - np.rad2deg(np.arctan2(vv, uu)), 360.0)
    dd = np.where(dd == 0.0, 360.0, dd)
    dd = np.where(speed == 0.0, 0.0, dd)  # calm
    log.info("%s: ERA5 grid point lon %.3f, lat %.3f nearest the hub (lon %.4f, lat %.4f), %.1f km away", path, glon,
             glat, lon, lat, dist_km)
    keep = ~missing
    table = pd.DataFrame({"time_utc": times[keep], "dd_deg": dd[keep], "speed_ms": speed[keep]})
    return table, {"rows": int(len(times)), "dropped_blank": int(missing.sum()),
                   "grid_point_lonlat": [glon, glat], "hub_lonlat": [lon, lat], "grid_point_distance_km": dist_km}


def ingest_wind_file(path, source: str, *, seed: int, measurement_height_m: float, shear_exponent: float,
                     cutoff_speed_ms: float, csv_columns: dict | None = None, hub_xy=None, crs=DEFAULT_CRS,
                     era5_max_distance_km: float = 50.0):
    """Hourly wind table at 120 m and summary from a ``csv`` or ``era5`` file."""
    if source == "csv":
        raw, counts = read_wind_csv(path, csv_columns)
    elif source == "era5":
        if hub_xy is None:
            raise WindError(f"{path}: an ERA5 record needs the hub (scenario.hub_xy) to pick its grid point")
        raw, counts = read_era5(path, hub_xy, crs, max_distance_km=era5_max_distance_km)
    else:
        raise WindError(f"{path}: wind source '{source}' is not 'csv' or 'era5'")
    table, summary = wind_table(path, raw["time_utc"], raw["dd_deg"].to_numpy(), raw["speed_ms"].to_numpy(),
                                stn=np.zeros(len(raw), dtype=np.int64), counts=counts, seed=seed,
                                measurement_height_m=measurement_height_m, shear_exponent=shear_exponent,
                                cutoff_speed_ms=cutoff_speed_ms)
    for k in ("grid_point_lonlat", "hub_lonlat", "grid_point_distance_km"):
        if k in counts:
            summary[k] = counts[k]
    return table, summary
