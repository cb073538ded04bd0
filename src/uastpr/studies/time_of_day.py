"""Risk by time of day (``docs/model.md`` §14): people where they are at the hour of the flight.

Both papers meet every flight with the residents where they live.  Here the day is split into
periods (``time_of_day.periods``: each clock hour 0–23 in exactly one), each period has its own
population raster on the analysis grid, and each flight's crash runs are scored against the
population of its period.  Two sources of those rasters:

* ``rasters``: one GeoTIFF per period that the user brings (a day/night population grid, a
  mobile-network density), each regridded to the analysis grid conserving its in-extent total;
* ``model``: the residents moved by the hourly location shares of a table
  (``time_of_day.population.model.location_shares``, NHAPS by default).  Each location *group*
  sums some of the table's columns and is placed on a layer: ``residents`` (where people live)
  or an activity column of a census of areas (establishments per wijk, spread over each area's
  non-residential built-up land).  At every hour the group shares sum to 1, so the model moves
  people and never creates them: its total is the residents' total at every hour
  (:func:`hourly_totals`, tested).  A period's raster is the mean of its hours' populations
  weighted by the delivery profile (the flights' share of each hour), so that a flight of the
  period meets, in expectation, the population of its hour.

Flights keep their random streams: the flight's wind hour (its clock hour) is drawn with the
hour weights of :func:`hour_weights` from the same uniform as the papers' draw
(:func:`uastpr.planning.demand.draw_wind_hours`); a flat profile gives the papers' draw exactly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from .._numba import njit
from ..physics import rng

HOURS = 24
#: Tolerance of a sum of shares that must be 1 (profile, location shares per hour).
SHARE_TOL = 1e-6
#: The layer that places a group where people live.
RESIDENTS = "residents"


def period_names(periods: Mapping[str, Sequence[int]]) -> list[str]:
    return [str(p) for p in periods]


def period_errors(periods: Mapping[str, Sequence[int]], key: str = "time_of_day.periods") -> list[str]:
    """Every clock hour 0–23 in exactly one period, no period empty."""
    errs, owner = [], {}
    for name, hours in periods.items():
        if not hours:
            errs.append(f"config key '{key}.{name}': a period needs at least one clock hour")
        for h in hours:
            if h in owner:
                errs.append(f"config key '{key}.{name}': hour {h} is already in period '{owner[h]}'")
            owner[h] = name
    missing = [h for h in range(HOURS) if h not in owner]
    if missing:
        errs.append(f"config key '{key}': hours {missing} are in no period; every clock hour 0-23 needs one")
    return errs


def period_of_hour(periods: Mapping[str, Sequence[int]]) -> np.ndarray:
    """(24,) the index (into the periods' order) of each clock hour's period."""
    errs = period_errors(periods)
    if errs:
        raise ValueError("; ".join(errs))
    out = np.empty(HOURS, dtype=np.int64)
    for j, hours in enumerate(periods.values()):
        out[list(hours)] = j
    return out


def profile_errors(profile, key: str = "demand.hourly_profile") -> list[str]:
    """24 finite shares >= 0 that sum to 1 (null: flat)."""
    if profile is None:
        return []
    p = np.asarray(profile, dtype=float)
    if p.shape != (HOURS,):
        return [f"config key '{key}': expected 24 shares (clock hours 0-23), got {p.size}"]
    if not np.all(np.isfinite(p)) or (p < 0).any():
        return [f"config key '{key}': shares must be finite and >= 0"]
    if abs(p.sum() - 1.0) > SHARE_TOL:
        return [f"config key '{key}': the 24 shares sum to {p.sum():.6g}; expected 1 (share of the day's flights "
                "per clock hour)"]
    return []


def flight_profile(profile) -> np.ndarray:
    """The delivery profile as (24,) shares; null is flat (1/24 each)."""
    return np.full(HOURS, 1.0 / HOURS) if profile is None else np.asarray(profile, dtype=float)


def clock_hours(time_utc, timezone: str) -> np.ndarray:
    """The local clock hour (0–23, in ``timezone``) of each hour of a wind record.

    ``time_utc``: the record's timestamps (UTC).  A KNMI timestamp is the end of its hour block
    (HH = 1 is 00:00–01:00 UT), so the hour is taken at the block's middle, 30 min before the
    stamp; an instantaneous stamp (ERA5, a CSV on the hour) then counts in the hour before it.
    """
    t = pd.DatetimeIndex(pd.to_datetime(time_utc))
    t = t.tz_localize("UTC") if t.tz is None else t.tz_convert("UTC")
    return (t - pd.Timedelta(minutes=30)).tz_convert(timezone).hour.to_numpy(dtype=np.int64)


def hour_weights(clock_hour: np.ndarray, profile) -> np.ndarray | None:
    """Weight of each wind-record row for the flight's wind-hour draw; None for the flat profile.

    A flight is planned at clock hour h with probability ``profile[h]`` on a day of the record;
    row r (clock hour h_r) then has weight ``profile[h_r] / n(h_r)``, n(h) the record's rows at h.
    The draw keeps the rows at or below the wind cut-off (a planned hour above it is planned
    again, as in the papers' draw), so with a complete record and the flat profile every row
    weighs the same: the papers' uniform draw (:func:`uastpr.planning.demand.draw_wind_hours`).
    """
    if profile is None:
        return None
    h = np.asarray(clock_hour, dtype=np.int64)
    count = np.bincount(h, minlength=HOURS).astype(float)
    p = flight_profile(profile)
    return p[h] / count[h]


@njit
def _run_draws(seed, fids, ks, draw, n):
    out = np.empty(fids.size, dtype=np.int64)
    for q in range(fids.size):
        out[q] = min(int(rng.uniform(rng.run_key(seed, fids[q], ks[q]), draw) * n), n - 1)
    return out


def run_wind_hours(seed: int, flight_id, run_index, n_hours: int) -> np.ndarray:
    """The wind hour (index into the ``n_hours`` hours the runs drew from) of run ``run_index`` of
    path ``flight_id`` of a path simulation: the kernel's own draw (``simulate.DRAW_WIND_HOUR``
    of the run's key), made again."""
    from ..risk.simulate import DRAW_WIND_HOUR

    f = np.ascontiguousarray(flight_id, dtype=np.int64)
    k = np.ascontiguousarray(run_index, dtype=np.int64)
    return _run_draws(np.uint64(seed), f, k, DRAW_WIND_HOUR, int(n_hours))


def run_weights(row_weights: np.ndarray | None, rows: np.ndarray) -> np.ndarray | None:
    """Importance weight of a stored run by the row of the wind record it drew (uniformly among
    ``rows``) for the delivery profile's draw (:func:`hour_weights` over ``rows``): weight ×
    n / Σ weight, mean 1 over the rows; None where every row weighs the same (the runs are then
    the profile's draw itself)."""
    if row_weights is None:
        return None
    w = np.asarray(row_weights, dtype=float)[rows]
    if np.all(w == w[0]):
        return None
    return w * (w.size / w.sum())


def hourly_totals(shares: pd.DataFrame, total: float) -> pd.DataFrame:
    """Persons per group at each clock hour, and their sum, for ``total`` residents."""
    out = shares.mul(float(total))
    out["total"] = out.sum(axis=1)
    return out


def read_location_shares(path, groups: Mapping[str, Sequence[str]]) -> pd.DataFrame:
    """(24 × groups) shares of the people in each location group per clock hour, from a table
    with an ``hour`` column (0–23, once each) and the location columns the groups sum.

    Raises ValueError naming the file and row for a missing hour or column, a negative or
    non-finite share, or an hour whose groups do not sum to 1 (people moved, not created).
    """
    path = Path(path)
    try:
        table = pd.read_csv(path)
    except Exception as exc:  # noqa: BLE001 - any unreadable table is the same error
        raise ValueError(f"{path}: cannot read the location shares as CSV ({exc})") from exc
    columns = [c for cols in groups.values() for c in cols]
    missing = [c for c in ["hour", *columns] if c not in table.columns]
    if missing:
        raise ValueError(f"{path}: columns {missing} missing (time_of_day.population.model.groups names them)")
    dup = [c for c in set(columns) if columns.count(c) > 1]
    if dup:
        raise ValueError(f"time_of_day.population.model.groups: columns {sorted(dup)} are in more than one group")
    hours = pd.to_numeric(table["hour"], errors="coerce")
    bad = [int(h) for h in range(HOURS) if int((hours == h).sum()) != 1]
    if bad or len(table) != HOURS:
        raise ValueError(f"{path}: expected one row per clock hour 0-23; hours {bad} are missing or repeated "
                         f"({len(table)} rows)")
    table = table.assign(hour=hours.astype(int)).set_index("hour").sort_index()
    values = table[columns].apply(pd.to_numeric, errors="coerce")
    for h, row in values.iterrows():
        if not np.all(np.isfinite(row.to_numpy(dtype=float))) or (row < 0).any():
            raise ValueError(f"{path}: hour {h}: every share must be a number >= 0")
    shares = pd.DataFrame({g: values[list(cols)].sum(axis=1) for g, cols in groups.items()})
    off = (shares.sum(axis=1) - 1.0).abs()
    if (off > 1e-3).any():
        h = int(off.idxmax())
        raise ValueError(f"{path}: hour {h}: the groups' shares sum to {shares.loc[h].sum():.4g}; expected 1 (every "
                         "person in one group: the model moves people, it does not create them)")
    # the table is rounded (NHAPS to 0.01): renormalised so that each hour moves exactly everyone
    return shares.div(shares.sum(axis=1), axis=0)


def activity_layer(areas, column: str, grid, density: np.ndarray, dry: np.ndarray, covered: np.ndarray,
                   path: str) -> tuple[np.ndarray, float]:
    """(weights summing to 1, the column's in-extent total): each area's ``column`` spread over
    the area in proportion to ``density`` (its non-residential built-up land,
    :func:`activity_density`) by the dasymetric method of the census (:mod:`uastpr.inputs.dasymetric`).
    CBS's code for a confidential value (negative) counts as 0."""
    from ..inputs.dasymetric import dasymetric_population

    if column not in areas.columns:
        raise ValueError(f"{path}: column '{column}' missing (time_of_day.population.model.groups)")
    values = pd.to_numeric(areas[column], errors="coerce").to_numpy(dtype=float)
    values = np.where(np.isfinite(values) & (values > 0), values, 0.0)
    counts, _ = dasymetric_population(areas.assign(population=values)[["population", "geometry"]], grid, density,
                                      dry, covered, path=path)
    total = float(counts.sum())
    if total <= 0:
        raise ValueError(f"{path}: column '{column}' has no positive value inside the analysis extent")
    return counts / total, total


def activity_density(built_up: np.ndarray, residential_share: np.ndarray) -> np.ndarray:
    """Non-residential built-up share of each cell: built-up land outside residential land use."""
    return built_up * np.clip(1.0 - residential_share, 0.0, 1.0)


def coverage_share(gdf, grid, supersample: int = 5) -> np.ndarray:
    """Share of each analysis cell covered by the polygons of ``gdf`` (in the grid's CRS)."""
    from affine import Affine
    from rasterio.features import rasterize

    if len(gdf) == 0:
        return np.zeros(grid.shape)
    ss = int(supersample)
    fine = rasterize(((g, 1) for g in gdf.geometry), out_shape=(grid.nrows * ss, grid.ncols * ss),
                     transform=grid.transform @ Affine.scale(1.0 / ss), fill=0, dtype="uint8")
    return fine.reshape(grid.nrows, ss, grid.ncols, ss).mean(axis=(1, 3))


def period_weights(periods: Mapping[str, Sequence[int]], profile) -> np.ndarray:
    """(P, 24) weight of each clock hour within its period: the delivery profile's share
    renormalised over the period (flat where the profile gives the period no flights)."""
    p = flight_profile(profile)
    out = np.zeros((len(periods), HOURS))
    for j, hours in enumerate(periods.values()):
        hs = list(hours)
        w = p[hs]
        out[j, hs] = w / w.sum() if w.sum() > 0 else 1.0 / len(hs)
    return out


def model_population(residents: np.ndarray, layers: Mapping[str, np.ndarray], shares: pd.DataFrame,
                     places: Mapping[str, str], periods: Mapping[str, Sequence[int]], profile) -> np.ndarray:
    """(P, rows, cols) persons per cell in each period: group g's share of the residents'
    total at each hour on its layer (``places[g]``: ``residents`` or a key of ``layers``, a
    weight grid summing to 1), averaged over the period's hours with :func:`period_weights`."""
    total = float(residents.sum())
    res_w = residents / total if total > 0 else np.zeros_like(residents)
    pw = period_weights(periods, profile)
    out = np.zeros((len(periods), *residents.shape))
    for g in shares.columns:
        layer = res_w if places[g] == RESIDENTS else layers[places[g]]
        s = shares[g].to_numpy(dtype=float)
        for j in range(len(periods)):
            c = float(pw[j] @ s) * total
            if c:
                out[j] += c * layer
    return out


def grid_key(path) -> tuple:
    """(CRS WKT, transform, shape) of a raster file: rasters of one grid share it."""
    import rasterio

    with rasterio.open(path) as ds:
        return (ds.crs.to_wkt() if ds.crs else None, tuple(ds.transform)[:6], (ds.height, ds.width))


def raster_population(paths: Mapping[str, str], grid) -> tuple[np.ndarray, dict]:
    """(P, rows, cols) persons per cell from one population GeoTIFF per period, each regridded
    to the analysis grid conserving its in-extent total
    (:func:`uastpr.inputs.census_raster.rasterize_population_raster`); the totals read per period."""
    from ..inputs.census_raster import rasterize_population_raster

    out, info = [], {}
    for name, p in paths.items():
        a, totals = rasterize_population_raster(Path(p), grid)
        out.append(a)
        info[name] = {"path": str(p), **totals, "on_grid": float(a.sum())}
    return np.stack(out), info


def cgr_by_period(table: pd.DataFrame, period: np.ndarray, names: Sequence[str]) -> pd.DataFrame:
    """Annual CGR, CGR per flight hour and per flight of each period's flights (Blom: one row per
    sampled flight), with 95 % intervals over the whole Monte Carlo (the flights and their runs:
    each period's sum is Σ_i 1[i ∈ p] CGRf_i over iid flights, its variance N·Var(1[i ∈ p] CGRf_i)),
    and the same for the whole day; FN sums per period."""
    cgrf = table["cgrf"].to_numpy(dtype=float)
    hours = table["duration_s"].to_numpy(dtype=float) / 3600.0
    var = table["cgrf_var"].to_numpy(dtype=float)
    n = cgrf.size
    fn_cols = sorted((c for c in table.columns if c.startswith("fn_ge_")), key=lambda c: int(c[6:]))
    rows = []
    for j, name in enumerate([*names, "whole day"]):
        sel = np.ones(n, dtype=bool) if j == len(names) else period == j
        y = np.where(sel, cgrf, 0.0)
        cgr = float(y.sum())
        se = math.sqrt(n * y.var(ddof=1)) if n > 1 else math.nan
        se_runs = math.sqrt(float(var[sel].sum()))
        fh = float(hours[sel].sum())
        nf = int(sel.sum())
        row = {"period": name, "flights": nf, "flight_share": nf / n if n else math.nan, "flight_hours": fh,
               "annual_cgr": cgr, "annual_cgr_ci95_low": cgr - 1.96 * se, "annual_cgr_ci95_high": cgr + 1.96 * se,
               "annual_cgr_se_given_flights": se_runs,
               "cgr_per_flight": cgr / nf if nf else math.nan,
               "cgr_per_flight_hour": cgr / fh if fh else math.nan,
               "cgr_per_flight_hour_ci95_low": (cgr - 1.96 * se) / fh if fh else math.nan,
               "cgr_per_flight_hour_ci95_high": (cgr + 1.96 * se) / fh if fh else math.nan}
        for c in fn_cols[:3]:
            pf = table[c].to_numpy(dtype=float)[sel]
            row[f"r_fn_ge_{int(c[6:])}"] = float(-np.expm1(np.sum(np.log1p(-pf)))) if nf else 0.0
        rows.append(row)
    return pd.DataFrame(rows)


def beside_residents_only(by_period: pd.DataFrame, residents_only: pd.DataFrame,
                          difference: pd.DataFrame | None = None) -> pd.DataFrame:
    """:func:`cgr_by_period`'s table with the residents-only run's annual CGR per period (its
    flights at their own clock hours) and the ratio; with ``difference`` (the same flights and runs
    scored both ways, :func:`cgr_by_period` of CGRf_tod − CGRf_residents) its 95 % interval."""
    out = by_period.copy()
    r = residents_only.set_index("period").loc[out["period"]]
    out["annual_cgr_residents_only"] = r["annual_cgr"].to_numpy()
    out["annual_cgr_residents_only_ci95_low"] = r["annual_cgr_ci95_low"].to_numpy()
    out["annual_cgr_residents_only_ci95_high"] = r["annual_cgr_ci95_high"].to_numpy()
    out["ratio_to_residents_only"] = out["annual_cgr"] / out["annual_cgr_residents_only"]
    if difference is not None:
        d = difference.set_index("period").loc[out["period"]]
        out["difference_ci95_low"] = d["annual_cgr_ci95_low"].to_numpy()
        out["difference_ci95_high"] = d["annual_cgr_ci95_high"].to_numpy()
    return out


def period_shares(row_period: np.ndarray, weights: np.ndarray | None, n_periods: int) -> np.ndarray:
    """Share of the flights in each period when the runs draw their wind hour uniformly from rows
    of periods ``row_period``, weighted by ``weights`` (:func:`run_weights`; None: 1)."""
    w = np.ones(row_period.size) if weights is None else np.asarray(weights, dtype=float)
    return np.bincount(np.asarray(row_period, dtype=np.int64), weights=w, minlength=n_periods) / w.sum()


def cgr_by_period_paths(table: pd.DataFrame, names: Sequence[str], shares: Sequence[float]) -> pd.DataFrame:
    """:func:`cgr_by_period` for fixed paths (He's OD paths, the operator's routes; ``table`` the
    reduction's per-path table with the ``period_<name>_cgrf`` columns of
    :func:`uastpr.stages.time_of_day.reuse_time_of_day_runs`): Σ_i w_i CGRf_i,p with the interval of
    the crash runs (the paths are not sampled), the flights and flight hours of the period (each
    path's flights times the period's share ``shares``), CGR per flight hour and R_FN(1)."""
    w = table["weight"].to_numpy(dtype=float)
    hours = table["duration_s"].to_numpy(dtype=float) / 3600.0
    rows = []
    for j, name in enumerate([*names, "whole day"]):
        whole = j == len(names)
        pre = "" if whole else f"period_{name}_"
        cgrf = table[f"{pre}cgrf"].to_numpy(dtype=float)
        var = table[f"{pre}cgrf_var"].to_numpy(dtype=float)
        share = 1.0 if whole else float(shares[j])
        cgr = float(np.sum(w * cgrf))
        se = math.sqrt(float(np.sum(w * w * var)))
        fh = float(np.sum(w * hours)) * share
        fn1 = table["fn_ge_1" if whole else f"{pre}p_fn_ge_1"].to_numpy(dtype=float)
        rows.append({"period": name, "flights": float(w.sum()) * share, "flight_share": share, "flight_hours": fh,
                     "annual_cgr": cgr, "annual_cgr_ci95_low": cgr - 1.96 * se, "annual_cgr_ci95_high": cgr + 1.96 * se,
                     "cgr_per_flight_hour": cgr / fh if fh else math.nan,
                     "r_fn_ge_1": float(-np.expm1(np.sum(w * np.log1p(-fn1))))})
    return pd.DataFrame(rows)


def residents_above(ir: np.ndarray, layers: np.ndarray, names: Sequence[str],
                    levels=(1e-6, 1e-7, 1e-8)) -> pd.DataFrame:
    """Persons inside each IR contour (cells with IR > level) in each period."""
    rows = []
    for level in levels:
        inside = ir > level
        rows.append({"level": level, **{n: float(layers[j][inside].sum()) for j, n in enumerate(names)}})
    return pd.DataFrame(rows)


def with_clock(table: pd.DataFrame, flights: pd.DataFrame, source: str) -> pd.DataFrame:
    """A per-flight table with its flights' ``wind_hour``, ``clock_hour`` and ``period`` columns
    (``source`` names the table in the error of a flight missing from ``flights``)."""
    out = table.merge(flights, on="flight_id", how="left", validate="one_to_one")
    if out["period"].isna().any():
        raise ValueError(f"{source}: flights missing from the demand table")
    return out


def at_clock_hours(flights: pd.DataFrame, clock: np.ndarray, periods: Mapping[str, Sequence[int]]) -> pd.DataFrame:
    """``flights`` (``flight_id``, ``wind_hour``) with the clock hour and period of its wind hour."""
    out = flights.copy()
    out["clock_hour"] = clock[out["wind_hour"].to_numpy()]
    out["period"] = period_of_hour(periods)[out["clock_hour"].to_numpy()]
    return out


def compare_periods(table: pd.DataFrame, residents: pd.DataFrame,
                    names: Sequence[str]) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """:func:`beside_residents_only` of the time-of-day run's per-flight ``table`` and the
    residents-only run's; where both hold the same flights with the same wind hours (a flat
    profile), the difference of the two, flight by flight, gets its own interval (returned
    second; None when the runs are not paired)."""
    def by(t):
        return cgr_by_period(t, t["period"].to_numpy(dtype=np.int64), names)

    keys = ["flight_id", "wind_hour"]
    a, b = table.sort_values("flight_id"), residents.sort_values("flight_id")
    paired = len(a) == len(b) and np.array_equal(a[keys].to_numpy(), b[keys].to_numpy())
    diff = by(a.assign(cgrf=a["cgrf"].to_numpy() - b["cgrf"].to_numpy())) if paired else None
    return beside_residents_only(by(table), by(residents), diff), diff


def comparison_summary(label: str, names: Sequence[str], tod: Mapping, residents: Mapping,
                       by_period: pd.DataFrame, diff: pd.DataFrame | None) -> dict:
    """The summary of the time-of-day run (indicators ``tod``) against the residents-only one."""
    return {"label": label, "periods": list(names),
            "annual_cgr_time_of_day": tod["annual_cgr"],
            "annual_cgr_time_of_day_ci95": tod["annual_cgr_ci95_whole_mc"],
            "annual_cgr_residents_only": residents["annual_cgr"],
            "annual_cgr_residents_only_ci95": residents["annual_cgr_ci95_whole_mc"],
            "ratio": tod["annual_cgr"] / residents["annual_cgr"],
            "same_flights_and_runs": diff is not None,
            "difference_ci95": ([float(diff["annual_cgr_ci95_low"].iloc[-1]),
                                 float(diff["annual_cgr_ci95_high"].iloc[-1])] if diff is not None else None),
            "cgrfh_mean_time_of_day": tod["cgrfh_mean"], "cgrfh_mean_residents_only": residents["cgrfh_mean"],
            "by_period": by_period.to_dict(orient="records")}


def cgr_by_clock_hour(table: pd.DataFrame, residents: pd.DataFrame, people: pd.DataFrame) -> pd.DataFrame:
    """Flights, annual CGR of both runs and persons (``people``: ``total``, optional ``home``) at
    each clock hour, the rows of the time-of-day figure."""
    hour = table["clock_hour"].to_numpy(dtype=np.int64)
    out = pd.DataFrame({"hour": range(HOURS)})
    out["flights"] = np.bincount(hour, minlength=HOURS)
    out["annual_cgr"] = np.bincount(hour, weights=table["cgrf"], minlength=HOURS)
    out["annual_cgr_residents_only"] = np.bincount(residents["clock_hour"].to_numpy(dtype=np.int64),
                                                   weights=residents["cgrf"], minlength=HOURS)
    out["persons_at_home"] = people["home"] if "home" in people.columns else np.nan
    out["persons"] = people["total"]
    return out


def add_schedule(flights: pd.DataFrame, clock: np.ndarray, periods: Mapping[str, Sequence[int]]) -> dict:
    """Give the demand table ``flights`` its flights' local ``clock_hour`` (of their wind hour) and
    the index of their ``period`` (int8 columns, in place); returns the flights per clock hour
    and per period for the demand's summary."""
    flights["clock_hour"] = clock[flights["wind_hour"].to_numpy()].astype(np.int8)
    flights["period"] = period_of_hour(periods)[flights["clock_hour"].to_numpy()].astype(np.int8)
    names = period_names(periods)
    return {"flights_by_clock_hour": np.bincount(flights["clock_hour"], minlength=HOURS).tolist(),
            "flights_by_period": dict(zip(names, np.bincount(flights["period"], minlength=len(names)).tolist()))}
