"""The SORA 2.5 intrinsic ground-risk class (iGRC) of a route or a service area.

JARUS SORA 2.5 (JAR-DEL-SRM-SORA-MB-2.5) Step #2 (§4.2) gives the iGRC from two things:

* the **UA column** of Table 2, from the UA's maximum characteristic dimension and its
  maximum speed: the left-most column whose dimension *and* speed both cover the UA, i.e.
  the worse of the column the dimension alone and the speed alone would give
  (:func:`ua_column`);
* the **population-density row**, from the highest population density in the *iGRC
  footprint* (the operational volume plus the ground-risk buffer), with the density map
  at a resolution that depends on the flight height (Table 4: 200 m cells up to 500 ft)
  (:func:`density_band`, :func:`footprint_density`).

The table (:data:`IGRC_TABLE`) keeps SORA's cells "not part of SORA" (> 50,000 persons/km²
for the 8, 20 and 40 m columns) as :data:`NOT_IN_SORA`.  The ground-risk buffer is measured
from the crash simulation itself (:func:`simulated_buffer`: the distance from the nominal
track within which a stated share of the crash impacts fall, with a distribution-free
interval for that quantile), beside SORA's 1:1 rule (:func:`one_to_one_buffer`).

``docs/model.md`` §12 cites the SORA sections and says which of them were read only
through secondary sources.  This module knows nothing of Snakemake; the rule function is
:func:`uastpr.stages.sora.assess_sora`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..physics.ua import FlightHeights, UAType

#: The columns of SORA 2.5 Table 2: (maximum characteristic dimension m, maximum speed m/s).
UA_COLUMNS: tuple[tuple[float, float], ...] = ((1.0, 25.0), (3.0, 35.0), (8.0, 75.0), (20.0, 120.0), (40.0, 200.0))
#: Column labels, as Table 2 heads them.
UA_COLUMN_LABELS = tuple(f"{d:g} m / {v:g} m/s" for d, v in UA_COLUMNS)

#: Upper limits (persons/km², exclusive: "< 5") of the population-density rows after the
#: controlled ground area; the last row is "> 50,000" (everything from 50,000 up).
DENSITY_LIMITS_PER_KM2: tuple[float, ...] = (5.0, 50.0, 500.0, 5000.0, 50000.0)
#: Row labels: the controlled ground area, then the density bands.
CONTROLLED = "controlled ground area"
DENSITY_BANDS = ("< 5", "< 50", "< 500", "< 5,000", "< 50,000", "> 50,000")

#: A cell of Table 2 outside SORA ("not part of SORA": the certified category).
NOT_IN_SORA = "not in SORA"

#: SORA 2.5 Table 2, row by row (controlled ground area first), column by column.
IGRC_TABLE: dict[str, tuple[int | str, ...]] = {
    CONTROLLED: (1, 1, 2, 3, 3),
    "< 5": (2, 3, 4, 5, 6),
    "< 50": (3, 4, 5, 6, 7),
    "< 500": (4, 5, 6, 7, 8),
    "< 5,000": (5, 6, 7, 8, 9),
    "< 50,000": (6, 7, 8, 9, 10),
    "> 50,000": (7, 8, NOT_IN_SORA, NOT_IN_SORA, NOT_IN_SORA),
}

#: SORA 2.5 Table 2 note: a UA of at most 250 g take-off mass and at most 25 m/s has iGRC 1.
SMALL_UA_MASS_KG = 0.25
SMALL_UA_SPEED_MS = 25.0

#: SORA 2.5 Table 4: the population-density grid cell (m) by the maximum height of the
#: operation above ground (upper limits in ft, inclusive).
DENSITY_CELL_BY_HEIGHT_FT: tuple[tuple[float, float], ...] = (
    (500.0, 200.0), (1000.0, 400.0), (2500.0, 1000.0), (5000.0, 2000.0), (10000.0, 4000.0),
    (20000.0, 5000.0), (math.inf, 10000.0))
FT_M = 0.3048

#: The UA-type keys the iGRC needs, with their units.
UA_KEYS = {"characteristic_dimension_m": "m", "max_speed_ms": "m/s"}

#: First flight id of the reference flights of :func:`simulated_buffer` (one per heading):
#: far above any Blom flight id or He destination id, so their random numbers are their own.
REFERENCE_FLIGHT_ID = 10**12


def ua_values(ua: UAType) -> tuple[float, float]:
    """The maximum characteristic dimension (m) and maximum speed (m/s) of UA type ``ua``;
    a missing or non-positive value is an error naming the type."""
    out = []
    for key, unit in UA_KEYS.items():
        v = getattr(ua, key)
        if v is None:
            raise ValueError(f"UA type '{ua.name}': missing key '{key}' ({unit}), needed for the SORA 2.5 iGRC "
                             f"(ua_types in the config; see config/README.md)")
        if not (v > 0 and math.isfinite(v)):
            raise ValueError(f"UA type '{ua.name}': '{key}' must be a positive number of {unit}, got {v!r}")
        out.append(float(v))
    return out[0], out[1]


def ua_column(dimension_m: float, max_speed_ms: float) -> int | None:
    """Index (0-4) of the Table 2 column of a UA, or None beyond the last column.

    The left-most column whose dimension and speed both cover the UA (column values are
    upper limits, inclusive): the worse of the dimension's and the speed's column.
    """
    if not (dimension_m > 0 and max_speed_ms > 0):
        raise ValueError(f"dimension and speed must be > 0, got {dimension_m} m and {max_speed_ms} m/s")
    by_dim = next((i for i, (d, _) in enumerate(UA_COLUMNS) if dimension_m <= d), None)
    by_speed = next((i for i, (_, v) in enumerate(UA_COLUMNS) if max_speed_ms <= v), None)
    if by_dim is None or by_speed is None:
        return None
    return max(by_dim, by_speed)


def density_band(density_per_km2: float, controlled: bool = False) -> str:
    """The Table 2 row of a population density (persons/km²): "< 5" holds densities below 5,
    so exactly 5 is in "< 50"; 50,000 and above is "> 50,000".  ``controlled``: a controlled
    ground area, whatever the density."""
    if controlled:
        return CONTROLLED
    d = float(density_per_km2)
    if not (d >= 0):
        raise ValueError(f"population density must be >= 0 persons/km², got {density_per_km2}")
    for limit, band in zip(DENSITY_LIMITS_PER_KM2, DENSITY_BANDS):
        if d < limit:
            return band
    return DENSITY_BANDS[-1]


def igrc(density_per_km2: float, column: int | None, *, controlled: bool = False,
         small_ua: bool = False) -> int | str:
    """The iGRC of Table 2 (an int 1-10, or :data:`NOT_IN_SORA`) for a footprint density
    (persons/km²) and a UA column (:func:`ua_column`; None: beyond the table).
    ``small_ua``: the 250 g / 25 m/s note applies (iGRC 1)."""
    if small_ua:
        return 1
    if column is None:
        return NOT_IN_SORA
    return IGRC_TABLE[density_band(density_per_km2, controlled)][column]


def is_small_ua(takeoff_mass_kg: float, max_speed_ms: float) -> bool:
    """Whether the Table 2 note for UAs of at most 250 g and 25 m/s applies."""
    return takeoff_mass_kg <= SMALL_UA_MASS_KG and max_speed_ms <= SMALL_UA_SPEED_MS


def density_cell_m(max_height_m: float) -> float:
    """The population-density grid cell (m) of SORA 2.5 Table 4 for an operation up to
    ``max_height_m`` above ground."""
    h_ft = float(max_height_m) / FT_M
    return next(cell for limit, cell in DENSITY_CELL_BY_HEIGHT_FT if h_ft <= limit + 1e-9)


def one_to_one_buffer(max_height_m: float, dimension_m: float = 0.0) -> float:
    """SORA's 1:1 ground-risk buffer (m): the maximum height of the operation, plus half the
    characteristic dimension (SORA 2.5 §4.2 as quoted in docs/model.md §12)."""
    return float(max_height_m) + 0.5 * float(dimension_m)


# ----------------------------------------------------------------------------- footprint


def footprint(geometry, half_width_m: float, buffer_m: float):
    """The iGRC footprint of a flight geometry (shapely, in metres): the geometry buffered by
    the operational volume's half-width plus the ground-risk buffer (round caps and joins)."""
    if half_width_m < 0 or buffer_m < 0:
        raise ValueError(f"half-width and buffer must be >= 0 m, got {half_width_m} and {buffer_m}")
    return geometry.buffer(float(half_width_m) + float(buffer_m), quad_segs=32)


def footprint_density(population: np.ndarray, grid, geom, cell_m: float) -> dict:
    """Population density over an iGRC footprint ``geom`` (a shapely polygon in the grid's
    CRS) from the population raster ``population`` (persons per cell) on ``grid``.

    SORA 2.5 §4.2: the density is the *highest* density in the footprint, with the map at
    the Table 4 resolution.  The raster is summed into square cells of ``cell_m`` (a
    multiple of the raster cell, laid out from the raster's north-west corner); every such
    cell the footprint touches counts (``rasterio.features.rasterize`` with
    ``all_touched``), and the highest cell's persons / cell area is ``max_per_km2``.
    Also returned: ``mean_per_km2`` (the persons of the raster cells whose centre lies in
    the footprint over the footprint's area), ``persons``, ``area_km2``, ``n_cells``
    (cells of ``cell_m`` that count) and ``cell_m``.  A footprint reaching outside the
    raster is an error: the density there is unknown.
    """
    from affine import Affine
    from rasterio import features

    pop = np.asarray(population, dtype=np.float64)
    if pop.shape != grid.shape:
        raise ValueError(f"population has shape {pop.shape}, the grid {grid.shape}")
    k = float(cell_m) / grid.cell
    if not (k >= 1 and abs(k - round(k)) < 1e-9):
        raise ValueError(f"density cell {cell_m} m is not a multiple of the raster cell {grid.cell} m")
    k = int(round(k))
    x0, y0, x1, y1 = geom.bounds
    tol = 1e-6
    if x0 < grid.xmin - tol or y0 < grid.ymin - tol or x1 > grid.xmax + tol or y1 > grid.ymax + tol:
        raise ValueError(f"footprint {tuple(round(b, 1) for b in geom.bounds)} reaches outside the population "
                         f"raster {grid.bounds}: its density there is unknown (widen scenario.extent)")
    # the block cells (k raster cells square) covering the footprint's bounding box
    r0 = int(math.floor((grid.ymax - y1) / grid.cell / k))
    r1 = int(math.ceil((grid.ymax - y0) / grid.cell / k))
    c0 = int(math.floor((x0 - grid.xmin) / grid.cell / k))
    c1 = int(math.ceil((x1 - grid.xmin) / grid.cell / k))
    window = np.zeros(((r1 - r0) * k, (c1 - c0) * k))
    src = pop[r0 * k:r1 * k, c0 * k:c1 * k]
    window[:src.shape[0], :src.shape[1]] = src      # past the raster's edge: no persons
    blocks = window.reshape(r1 - r0, k, c1 - c0, k).sum(axis=(1, 3))
    west, north = grid.xmin + c0 * k * grid.cell, grid.ymax - r0 * k * grid.cell
    coarse = Affine(float(cell_m), 0.0, west, 0.0, -float(cell_m), north)
    touched = features.rasterize([(geom, 1)], out_shape=blocks.shape, transform=coarse, fill=0,
                                 all_touched=True, dtype="uint8").astype(bool)
    fine = Affine(grid.cell, 0.0, west, 0.0, -grid.cell, north)
    inside = features.rasterize([(geom, 1)], out_shape=window.shape, transform=fine, fill=0,
                                all_touched=False, dtype="uint8").astype(bool)
    cell_km2 = (cell_m / 1000.0) ** 2
    area_km2 = geom.area / 1e6
    persons = float(window[inside].sum())
    return {"max_per_km2": float(blocks[touched].max() / cell_km2) if touched.any() else 0.0,
            "mean_per_km2": persons / area_km2 if area_km2 > 0 else 0.0,
            "persons": persons, "area_km2": area_km2, "n_cells": int(touched.sum()), "cell_m": float(cell_m)}


# ----------------------------------------------------------------------------- buffer


def track_distances(x, y, track_xy) -> np.ndarray:
    """Distance (m) of points (x, y) from a track (an (n, 2) polyline), by shapely."""
    import shapely

    line = shapely.LineString(np.asarray(track_xy, dtype=float))
    return shapely.distance(shapely.points(np.asarray(x, dtype=float), np.asarray(y, dtype=float)), line)


def quantile_interval(values, share: float, confidence: float = 0.95) -> dict:
    """The ``share`` quantile of iid ``values`` with a distribution-free interval.

    The estimate is the order statistic X_(⌈share·n⌉); the interval is [X_(l), X_(u)] with
    l, u the binomial(n, share) quantiles at (1 ∓ confidence)/2 (the number of values below
    the true quantile is binomial), which covers the quantile with probability of at least
    about ``confidence`` for any continuous distribution.
    """
    # scipy.stats.binom.ppf's own function (importing scipy.stats costs ~2 s a job; tests compare)
    from scipy.special._ufuncs import _binom_ppf

    v = np.sort(np.asarray(values, dtype=float))
    n = v.size
    if not 0 < share < 1:
        raise ValueError(f"share must lie in (0, 1), got {share}")
    if n < 2:
        raise ValueError(f"need at least 2 values for a quantile, got {n}")
    a = (1.0 - confidence) / 2.0
    k = min(max(int(math.ceil(share * n)) - 1, 0), n - 1)
    lo = min(max(int(_binom_ppf(a, n, share)) - 1, 0), n - 1)
    hi = min(max(int(_binom_ppf(1.0 - a, n, share)), 0), n - 1)
    return {"estimate": float(v[k]), "ci95_lo": float(v[lo]), "ci95_hi": float(v[hi]), "n": int(n)}


def reference_tracks(hub_xy, length_m: float, n_headings: int) -> np.ndarray:
    """Destinations (n_headings, 2) of straight reference flights of ``length_m`` from the hub,
    at headings evenly spaced from grid east."""
    if n_headings < 1 or length_m <= 0:
        raise ValueError(f"need >= 1 heading and a length > 0 m, got {n_headings} and {length_m}")
    a = 2.0 * np.pi * np.arange(n_headings) / n_headings
    return np.column_stack([hub_xy[0] + length_m * np.cos(a), hub_xy[1] + length_m * np.sin(a)])


def simulated_buffer(ua: UAType, heights: FlightHeights, params, seed: int, hub_xy, wind_hours_uv, grid, *,
                     payload_kg: float, share: float, n_runs: int, n_headings: int, length_m: float,
                     population: np.ndarray | None = None) -> dict:
    """The ground-risk buffer from the crash simulation: the distance from the nominal track
    within which ``share`` of the crash impacts fall, with its 95 % Monte Carlo interval.

    ``n_headings`` straight round trips of ``length_m`` from ``hub_xy`` (evenly spaced
    headings, the wind rose being uneven) with ``payload_kg``, each crashed ⌈n_runs /
    n_headings⌉ times by :func:`uastpr.risk.simulate.crash_runs` (the kernel's own code path;
    each run draws its wind from ``wind_hours_uv``, (n, 2) u, v at 120 m); the distance of
    each impact from its flight's ground track (:func:`track_distances`) goes into
    :func:`quantile_interval`.  The runs are keyed by (seed, :data:`REFERENCE_FLIGHT_ID` +
    heading, run), so they repeat exactly and draw no other flight's numbers.  Returns the
    quantile (``buffer_m``, ``ci95_lo``, ``ci95_hi``), ``n_runs`` and the largest distance.
    """
    from ..physics.profile import build_straight_profiles
    from ..risk.simulate import crash_runs, mode_row

    dest = reference_tracks(hub_xy, length_m, n_headings)
    prof = build_straight_profiles(hub_xy, dest[:, 0], dest[:, 1], np.full(n_headings, float(payload_kg)), ua,
                                   heights)
    per = int(math.ceil(n_runs / n_headings))
    pop = np.zeros(grid.shape) if population is None else population
    dist = []
    for i in range(n_headings):
        runs = crash_runs(prof, i, REFERENCE_FLIGHT_ID + i, ua.frontal_area_m2, ua.planform_area_m2, pop, grid,
                          params, seed, wind_hours_uv=np.asarray(wind_hours_uv, dtype=float), n_runs=per,
                          modes=mode_row(ua))
        dist.append(track_distances(runs["x_m"], runs["y_m"], [hub_xy, dest[i]]))
    d = np.concatenate(dist)
    q = quantile_interval(d, share)
    return {"buffer_m": q["estimate"], "ci95_lo": q["ci95_lo"], "ci95_hi": q["ci95_hi"], "n_runs": q["n"],
            "max_m": float(d.max()), "share": float(share)}


def assess_footprint(geom, population, grid, *, column: int | None, half_width_m: float, buffer_m: float,
                     cell_m: float, controlled: bool = False, small_ua: bool = False) -> dict:
    """Footprint, its density (:func:`footprint_density`) and the iGRC for one flight geometry."""
    fp = footprint(geom, half_width_m, buffer_m)
    dens = footprint_density(population, grid, fp, cell_m)
    return {"footprint": fp, **dens, "band": density_band(dens["max_per_km2"], controlled),
            "igrc": igrc(dens["max_per_km2"], column, controlled=controlled, small_ua=small_ua)}


def meets_target(lo: float, hi: float, target: float = 1e-6) -> str:
    """Whether a CGRfh interval [lo, hi] (fatalities per flight hour) meets ``target``: "yes"
    (all of it below), "no" (all of it above), or "undecided" (it straddles the target)."""
    if hi < target:
        return "yes"
    if lo > target:
        return "no"
    return "undecided"


def column_label(column: int | None) -> str:
    return NOT_IN_SORA if column is None else UA_COLUMN_LABELS[column]


def table_rows() -> Sequence[tuple[str, tuple[int | str, ...]]]:
    """Table 2 as (row label, cells) pairs, for printing."""
    return list(IGRC_TABLE.items())


# ----------------------------------------------------------------------------- volumes

#: SORA's volumes of an operation, inner to outer (SORA 2.5 §4.2.3, Figure 2 of the main body as
#: the secondary sources give it; docs/model.md §12): the flight geography, where the UA flies in
#: normal operation; the contingency volume around it, where contingency procedures bring it back
#: (the two are the operational volume); the ground-risk buffer around that, on the ground.
VOLUMES = ("flight geography", "contingency volume", "ground risk buffer")


def volumes(geometry, *, flight_geography_half_width_m: float, operational_volume_half_width_m: float,
            buffer_m: float, max_height_m: float, contingency_height_m: float) -> list[dict]:
    """The three SORA volumes of a flight geometry (shapely, in metres) as nested polygons, one
    dict per :data:`VOLUMES` entry: ``volume``, ``geometry`` (the whole area, so each contains the
    one before), ``half_width_m`` (its lateral distance from the geometry), ``floor_m`` and
    ``ceiling_m`` (above ground).  The flight geography is the geometry buffered by
    ``flight_geography_half_width_m`` from the ground to ``max_height_m``; the contingency volume
    by ``operational_volume_half_width_m`` up to ``contingency_height_m`` higher; the ground-risk
    buffer by that plus ``buffer_m``, on the ground (floor = ceiling = 0): the iGRC footprint
    (:func:`footprint`), the same polygon."""
    fg, ov = float(flight_geography_half_width_m), float(operational_volume_half_width_m)
    if not 0.0 < fg <= ov:
        raise ValueError(f"the flight geography's half-width ({fg} m) must be > 0 and at most the operational "
                         f"volume's ({ov} m): config keys sora.flight_geography_half_width_m and "
                         f"sora.operational_volume_half_width_m")
    if max_height_m <= 0 or contingency_height_m < 0:
        raise ValueError(f"heights must be > 0 m (flight geography, got {max_height_m}) and >= 0 m (contingency "
                         f"margin, got {contingency_height_m})")
    top = float(max_height_m)
    return [{"volume": VOLUMES[0], "geometry": footprint(geometry, fg, 0.0), "half_width_m": fg, "floor_m": 0.0,
             "ceiling_m": top},
            {"volume": VOLUMES[1], "geometry": footprint(geometry, ov, 0.0), "half_width_m": ov, "floor_m": 0.0,
             "ceiling_m": top + float(contingency_height_m)},
            {"volume": VOLUMES[2], "geometry": footprint(geometry, ov, buffer_m), "half_width_m": ov + float(buffer_m),
             "floor_m": 0.0, "ceiling_m": 0.0}]
