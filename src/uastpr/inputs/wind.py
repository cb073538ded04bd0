"""Wind input: KNMI hourly station files → hourly wind at 120 m.

KNMI "uurgegevens" columns: DD = direction the wind comes FROM in degrees
(360 = N, 90 = E, 0 = calm, 990 = variable), FH = hourly mean speed in 0.1 m/s at 10 m,
HH = hour 1–24 UT (hour block HH runs from HH−1 to HH).

Two layouts are read: the official one (free-text header, then a column line
``# STN,YYYYMMDD,   HH,   DD,   FH, …`` and padded CSV rows) and the bare CSV
(``STN,YYYYMMDD,HH,DD,FH`` rows, with or without that header line).

Conversion: speed at 120 m by the power law w₁₂₀ = w_meas (120 / z_meas)^α; u/v are the
components of the direction the wind blows TOWARDS (x = east, y = north), so
DD = 270 (from the west) gives +u.  Calm (DD = 0) is zero wind whatever FH says; a
variable hour (DD = 990) gets a direction drawn uniformly from the seed (keyed by its
timestamp, so it does not depend on which other rows the file holds).  Rows with a blank
DD or FH are dropped and counted.  Hours above the cut-off are flagged, not deleted.  An
hour (YYYYMMDD, HH) that occurs twice is refused, naming the file, line and hour: a
repeated hour is a concatenation mistake, and would be weighted as two hours.

Directions are from true north; the grid's north differs by the meridian convergence γ of
the analysis CRS at the hub.  :func:`rotate_to_grid` is the one place where the wind is turned
into the grid: ``dd_grid_deg`` = DD − γ, and ``u120_ms``/``v120_ms`` become the components
along the grid's x and y axes (docs/model.md §0).  Every consumer of the table (demand, crash
kernel, He wind hours) reads the rotated columns.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pandas as pd

log = logging.getLogger(__name__)

REFERENCE_HEIGHT_M = 120.0
DEFAULT_COLUMNS = ["STN", "YYYYMMDD", "HH", "DD", "FH"]
_VARIABLE_STREAM = 0x57D  # rng stream of the variable-direction draws


class WindError(ValueError):
    """Bad wind input; the message names the file and line or column."""


def read_knmi(path) -> tuple[pd.DataFrame, dict]:
    """Parse a KNMI hourly file into columns STN, YYYYMMDD, HH, DD, FH (nullable ints).

    Returns the table and counts (``rows``, ``dropped_blank``). Raises :class:`WindError`
    naming the line number of a malformed row or of the first repeat of an hour.
    """
    path = Path(path)
    if not path.is_file():
        raise WindError(f"{path}: wind file not found")
    with open(path, encoding="latin-1") as fh:
        lines = fh.readlines()
    # the column line (official layout: '# STN,YYYYMMDD,   HH, …'); data follow it
    columns, start = None, 0
    for i, line in enumerate(lines):
        bare = line.strip().lstrip("#").strip().upper()
        if bare.startswith("STN,") and "YYYYMMDD" in bare:
            columns, start = [c.strip() for c in bare.split(",")], i + 1
    records = []
    blank = 0
    for i, line in enumerate(lines[start:], start=start + 1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        if not text[0].isdigit() and (columns is not None or records):
            raise WindError(f"{path}:{i}: malformed row {text[:60]!r}: expected STN,YYYYMMDD,HH,DD,FH,…")
        if text[0].isdigit():
            records.append((i, text))
    if not records:
        raise WindError(f"{path}: no data rows found (expected rows like '344,20130101,1,210,100')")
    if columns is None:
        columns = DEFAULT_COLUMNS
    for need in DEFAULT_COLUMNS:
        if need not in columns:
            raise WindError(f"{path}: column '{need}' missing from the header {columns}")
    idx = [columns.index(c) for c in DEFAULT_COLUMNS]
    ncol = len(columns)
    out = np.full((len(records), 5), -1, dtype=np.int64)
    keep = np.ones(len(records), dtype=bool)
    for r, (lineno, text) in enumerate(records):
        fields = text.split(",")
        if len(fields) < max(idx) + 1 or len(fields) > ncol:
            raise WindError(f"{path}:{lineno}: malformed row {text[:60]!r}: expected {ncol} comma-separated "
                            f"fields ({','.join(columns)}), got {len(fields)}")
        vals = [fields[j].strip() for j in idx]
        if vals[3] == "" or vals[4] == "":
            keep[r] = False
            blank += 1
            try:  # a dropped hour still counts when it repeats (its STN, date and hour are kept)
                out[r, :3] = [int(v) for v in vals[:3]]
            except ValueError:
                pass
            continue
        try:
            out[r] = [int(v) for v in vals]
        except ValueError:
            raise WindError(f"{path}:{lineno}: malformed row {text[:60]!r}: STN, YYYYMMDD, HH, DD and FH "
                            "must be integers") from None
        stn, date, hh, dd, fhv = out[r]
        if not 1 <= hh <= 24:
            raise WindError(f"{path}:{lineno}: HH={hh} outside 1..24")
        if not (0 <= dd <= 360 or dd == 990):
            raise WindError(f"{path}:{lineno}: DD={dd} is not a direction 0..360 or 990 (variable)")
        if fhv < 0:
            raise WindError(f"{path}:{lineno}: FH={fhv} is negative (expected 0.1 m/s units >= 0)")
        if dd == 0 and fhv > CALM_MAX_FH:
            raise WindError(f"{path}:{lineno}: DD=0 (calm) with FH={fhv} ({fhv / 10:g} m/s): no calm hour has that "
                            f"mean speed; expected FH <= {CALM_MAX_FH} with DD=0, or the direction the wind came from")
        y, m, d = date // 10000, date // 100 % 100, date % 100
        if not (1800 <= y <= 2200 and 1 <= m <= 12 and 1 <= d <= 31):
            raise WindError(f"{path}:{lineno}: YYYYMMDD={date} is not a date")
    dated = keep | (out[:, 1] >= 0)
    _refuse_repeated_hours(path, out[dated], np.array([n for n, _ in records], dtype=np.int64)[dated])
    table = pd.DataFrame(out[keep], columns=DEFAULT_COLUMNS)
    return table, {"rows": len(records), "dropped_blank": blank}


#: The highest FH (0.1 m/s) a KNMI hour coded calm (DD = 0) may have: DD is the direction of the
#: last 10 minutes and FH the hour's mean, so a calm code comes with a light hourly wind (KNMI 344,
#: 2013-2018: its 818 calm-coded hours have FH 0-30, 462 of them above 0); a calm hour at gale
#: force is a broken row, refused rather than taken as calm.
CALM_MAX_FH = 50


def _refuse_repeated_hours(path, rows: np.ndarray, linenos: np.ndarray) -> None:
    """Raise :class:`WindError` at the first row whose (YYYYMMDD, HH) an earlier row already has."""
    if len(rows) < 2:
        return
    key = rows[:, 1] * 100 + rows[:, 2]
    _, first, inverse, counts = np.unique(key, return_index=True, return_inverse=True, return_counts=True)
    repeats = np.flatnonzero(counts[inverse] > 1)
    repeats = repeats[repeats != first[inverse[repeats]]]
    if repeats.size == 0:
        return
    i = int(repeats[0])
    j = int(first[inverse[i]])
    date, hh = int(rows[i, 1]), int(rows[i, 2])
    stations = sorted({int(rows[i, 0]), int(rows[j, 0])})
    also = (f"; the file holds more than one station ({', '.join(map(str, stations))}): give one station's record"
            if len(stations) > 1 else "; a repeated hour is usually two records concatenated")
    raise WindError(f"{path}:{int(linenos[i])}: hour YYYYMMDD={date} HH={hh} repeats line {int(linenos[j])} "
                    f"({int(repeats.size)} repeated hour{'s' if repeats.size > 1 else ''} in all){also}")


def to_reference_height(speed_ms, measurement_height_m: float, shear_exponent: float):
    """Power-law conversion of a speed measured at ``measurement_height_m`` to 120 m."""
    return np.asarray(speed_ms, dtype=float) * (REFERENCE_HEIGHT_M / measurement_height_m) ** shear_exponent


def direction_to_uv(speed_ms, dd_from_deg):
    """(u, v) of the direction the wind blows towards, from the meteorological direction it comes from."""
    rad = np.deg2rad(np.asarray(dd_from_deg, dtype=float))
    s = np.asarray(speed_ms, dtype=float)
    return -s * np.sin(rad), -s * np.cos(rad)


def grid_direction(dd_from_deg, convergence_deg: float) -> np.ndarray:
    """The direction the wind comes from, clockwise from grid north (degrees, (0, 360]; calm 0
    stays 0): DD − γ, for ``dd_from_deg`` measured from true north and the meridian convergence
    γ (``grid.meridian_convergence_deg``; grid north γ clockwise of true north).  With γ = 0
    the directions are returned unchanged, bit for bit."""
    dd = np.asarray(dd_from_deg, dtype=float)
    g = np.mod(dd - float(convergence_deg), 360.0)
    return np.where(dd == 0.0, 0.0, np.where(g == 0.0, 360.0, g))


def rotate_to_grid(table: pd.DataFrame, convergence_deg: float) -> pd.DataFrame:
    """The wind table in grid axes: adds ``dd_grid_deg`` (:func:`grid_direction`) and sets
    ``u120_ms``, ``v120_ms`` to the components along grid x and y of the direction blown
    towards.  ``dd_deg`` (true north) is kept for the wind rose; speeds and random draws are
    unchanged.  With γ = 0 ``u120_ms``, ``v120_ms`` equal the unrotated ones bit for bit."""
    out = table.copy()
    dd_grid = grid_direction(out["dd_deg"].to_numpy(), convergence_deg)
    u, v = direction_to_uv(out["speed120_ms"].to_numpy(), dd_grid)
    cols = list(out.columns)
    out["dd_grid_deg"] = dd_grid
    out["u120_ms"] = u
    out["v120_ms"] = v
    out = out[cols[:cols.index("dd_deg") + 1] + ["dd_grid_deg"] + cols[cols.index("dd_deg") + 1:]]
    out.attrs = {**table.attrs, "grid_convergence_deg": float(convergence_deg)}
    return out


def ingest_knmi(path, *, seed: int, measurement_height_m: float = 10.0, shear_exponent: float = 0.27,
                cutoff_speed_ms: float = 10.0) -> tuple[pd.DataFrame, dict]:
    """Hourly wind table at 120 m from a KNMI file, and a summary of what was read."""
    raw, counts = read_knmi(path)
    date = pd.to_datetime(raw["YYYYMMDD"].astype(str), format="%Y%m%d", errors="coerce")
    if date.isna().any():
        bad = raw.loc[date.isna(), "YYYYMMDD"].iloc[0]
        raise WindError(f"{path}: YYYYMMDD={bad} is not a calendar date")
    time = date + pd.to_timedelta(raw["HH"], unit="h")  # end of the hour block, UT
    return wind_table(path, time, raw["DD"].to_numpy(dtype=float), raw["FH"].to_numpy(dtype=float) / 10.0,
                      stn=raw["STN"].to_numpy(), counts=counts, seed=seed,
                      measurement_height_m=measurement_height_m, shear_exponent=shear_exponent,
                      cutoff_speed_ms=cutoff_speed_ms)


def wind_table(path, time, dd_from_deg, speed_ms, *, stn, counts: dict, seed: int, measurement_height_m: float,
               shear_exponent: float, cutoff_speed_ms: float) -> tuple[pd.DataFrame, dict]:
    """The hourly wind table at 120 m (the columns of every wind source) and its summary.

    ``dd_from_deg``: direction the wind comes from (0 = calm, 990 = variable, as KNMI);
    ``speed_ms``: speed at ``measurement_height_m``; ``time``: UTC timestamps.  A calm hour is
    zero wind whatever its speed; a variable hour gets a direction drawn from ``seed``, keyed
    by its timestamp.
    """
    time = pd.DatetimeIndex(time)
    dd = np.asarray(dd_from_deg, dtype=float).copy()
    calm = dd == 0
    variable = dd == 990
    if variable.any():
        from ..physics.rng import uniforms_for  # here: the config's check of a KNMI file loads no Numba

        hours = (time[variable] - pd.Timestamp("1970-01-01")) // pd.Timedelta(hours=1)
        dd[variable] = 360.0 * uniforms_for(seed, hours.to_numpy(dtype=np.int64).astype(np.uint64), _VARIABLE_STREAM)
    fh10 = np.where(calm, 0.0, np.asarray(speed_ms, dtype=float))
    s120 = to_reference_height(fh10, measurement_height_m, shear_exponent)
    u, v = direction_to_uv(s120, dd)
    table = pd.DataFrame({
        "time_utc": time.to_numpy(),
        "stn": np.asarray(stn),
        "dd_deg": np.where(calm, 0.0, dd),
        "speed10_ms": fh10,
        "speed120_ms": s120,
        "u120_ms": u,
        "v120_ms": v,
        "calm": calm,
        "variable": variable,
        "above_cutoff": s120 > cutoff_speed_ms,
    })
    if len(table) == 0:
        raise WindError(f"{path}: no usable hour (all {counts['rows']} rows had a blank or missing direction or speed)")
    if not (~table["above_cutoff"]).any():
        raise WindError(f"{path}: no usable hour: every hour exceeds the cut-off of {cutoff_speed_ms} m/s at 120 m")
    summary = summarize(table, source=str(path), cutoff_speed_ms=cutoff_speed_ms,
                        shear_exponent=shear_exponent, measurement_height_m=measurement_height_m)
    summary.update(rows_read=counts["rows"], dropped_blank=counts["dropped_blank"])
    if counts["dropped_blank"]:
        log.warning("%s: dropped %d rows with a blank or missing direction or speed", path, counts["dropped_blank"])
    log.info("%s: %d hours, %d calm, %d variable, %d (%.2f %%) above %.1f m/s at 120 m", path, len(table),
             summary["calm_hours"], summary["variable_hours"], summary["above_cutoff_hours"],
             100 * summary["above_cutoff_share"], cutoff_speed_ms)
    return table, summary


def calm_table(cutoff_speed_ms: float = 10.0) -> tuple[pd.DataFrame, dict]:
    """The calm reference case: a single hour of no wind."""
    table = pd.DataFrame({
        "time_utc": pd.to_datetime(["1970-01-01T00:00"]), "stn": [0], "dd_deg": [0.0], "speed10_ms": [0.0],
        "speed120_ms": [0.0], "u120_ms": [0.0], "v120_ms": [0.0], "calm": [True], "variable": [False],
        "above_cutoff": [False],
    })
    summary = summarize(table, source="calm", cutoff_speed_ms=cutoff_speed_ms, shear_exponent=0.0,
                        measurement_height_m=10.0)
    summary.update(rows_read=0, dropped_blank=0)
    return table, summary


def weibull_fit(speed_ms: np.ndarray) -> tuple[float, float]:
    """Maximum-likelihood Weibull (k, c) of positive speeds (location fixed at 0)."""
    from scipy.stats import weibull_min

    x = np.asarray(speed_ms, dtype=float)
    x = x[x > 0]
    if x.size < 10:
        return float("nan"), float("nan")
    k, _, c = weibull_min.fit(x, floc=0)
    return float(k), float(c)


def sector_shares(dd_from_deg: np.ndarray, calm: np.ndarray) -> list[float]:
    """Share of non-calm hours per 30° sector the wind comes from, sector 0 centred on N."""
    d = np.asarray(dd_from_deg, dtype=float)[~np.asarray(calm)]
    if d.size == 0:
        return [0.0] * 12
    sec = (np.floor(((d + 15.0) % 360.0) / 30.0)).astype(int)
    return (np.bincount(sec, minlength=12) / d.size).tolist()


def summarize(table: pd.DataFrame, *, source: str, cutoff_speed_ms: float, shear_exponent: float,
              measurement_height_m: float) -> dict:
    n = len(table)
    s10 = table["speed10_ms"].to_numpy()
    k, c = weibull_fit(s10)
    lag1 = float(np.corrcoef(s10[:-1], s10[1:])[0, 1]) if n > 2 and s10.std() > 0 else float("nan")
    return {
        "source": source,
        "hours": n,
        "first_time_utc": str(table["time_utc"].iloc[0]),
        "last_time_utc": str(table["time_utc"].iloc[-1]),
        "calm_hours": int(table["calm"].sum()),
        "calm_share": float(table["calm"].mean()),
        "variable_hours": int(table["variable"].sum()),
        "above_cutoff_hours": int(table["above_cutoff"].sum()),
        "above_cutoff_share": float(table["above_cutoff"].mean()),
        "cutoff_speed120_ms": cutoff_speed_ms,
        "shear_exponent": shear_exponent,
        "measurement_height_m": measurement_height_m,
        "mean_speed10_ms": float(s10.mean()),
        "mean_speed120_ms": float(table["speed120_ms"].mean()),
        "weibull_k_10m": k if math.isfinite(k) else None,
        "weibull_c_10m_ms": c if math.isfinite(c) else None,
        "lag1_autocorrelation_10m": lag1 if math.isfinite(lag1) else None,
        "sector_shares_from": sector_shares(table["dd_deg"].to_numpy(), table["calm"].to_numpy()),
    }
