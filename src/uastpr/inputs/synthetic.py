"""The embedded default scenario: a synthetic Delft-like city and wind climate.

Both are generated deterministically from the seed and written in the real file formats
(a CBS-style 100 m "vierkant" GeoPackage and a KNMI hourly station file), so the same
ingestion code reads them as reads real data.  They are labelled "synthetic" wherever
they are shown; they are not CBS or KNMI data.

City layout (offsets from the hub, metres; the hub sits in an industrial zone):

* a dense historic core (~15,000 persons/km²) NW of the hub, ringed by a canal;
* residential districts (5,000–9,000 persons/km²) to the west, north and east;
* the low-density industrial zone around the hub;
* a university campus SE of the hub (student housing only);
* parks (Delftse Hout-like to the NE, smaller ones in the districts) and canals
  (a N–S "Schie" and the ring around the core) with no residents;
* low-density outskirts and polder fading outwards.

Calibration: the densities are scaled by two factors, one inside and one outside the
service circle, blended smoothly over 600 m across its edge and solved together so that the residents whose 5 m cell centres lie within ``service_radius_m`` of the hub and
those in the He square match the configured targets (Blom 120,838; He ~130,000), then
rounded to whole persons with the rounding residue corrected in the most populous squares.
"""

from __future__ import annotations

import datetime as dt
import math

import numpy as np

from .. import CRS

# (dx, dy, rx, ry, density per km²) relative to the hub; ellipses with soft edges.
_CORE = (-300.0, 1100.0, 650.0, 550.0, 13000.0)
_DISTRICTS = [
    (-1500.0, 500.0, 750.0, 800.0, 8500.0),     # west (Hof van Delft-like)
    (-1300.0, -800.0, 800.0, 650.0, 9000.0),    # south-west (Voorhof-like)
    (-600.0, -1700.0, 800.0, 600.0, 8500.0),    # south (Buitenhof-like)
    (-1700.0, -2300.0, 750.0, 550.0, 6500.0),   # far south-west (Tanthof-like)
    (300.0, -2300.0, 600.0, 450.0, 7000.0),     # south-east
    (-400.0, 2400.0, 900.0, 550.0, 7500.0),     # north
    (-2100.0, 1700.0, 500.0, 550.0, 6500.0),    # north-west
    (1200.0, 1500.0, 700.0, 650.0, 7000.0),     # east (Wippolder-like)
    (1900.0, 300.0, 500.0, 600.0, 6000.0),      # east edge
    (-2300.0, -300.0, 450.0, 600.0, 7000.0),    # far west
]
_INDUSTRIAL = (200.0, 0.0, 650.0, 500.0, 150.0)
_CAMPUS = (900.0, -1000.0, 750.0, 450.0, 900.0)
_PARKS = [(2300.0, 1900.0, 550.0, 450.0), (-900.0, -150.0, 160.0, 140.0), (-1900.0, -1500.0, 220.0, 200.0),
          (300.0, 2300.0, 200.0, 150.0)]
_SCHIE_DX = 300.0          # a 100 m wide N–S canal, this far east of the hub
_RING_R = (700.0, 800.0)   # canal ring around the core (inner, outer radius)
_BLEND_M = 600.0           # width of the blend between the two calibration factors


def _ellipse(dx, dy, cx, cy, rx, ry, edge=0.25):
    """1 inside the ellipse, fading smoothly to 0 over ``edge`` of its radius."""
    r = np.hypot((dx - cx) / rx, (dy - cy) / ry)
    return np.clip((1.0 + edge - r) / edge, 0.0, 1.0)


def city_density(dx: np.ndarray, dy: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Uncalibrated residential density (persons/km²) at offsets (dx, dy) from the hub."""
    cx, cy, rx, ry, d = _CORE
    dens = d * _ellipse(dx, dy, cx, cy, rx, ry)
    for cx_, cy_, rx_, ry_, d_ in _DISTRICTS:
        dens = np.maximum(dens, d_ * _ellipse(dx, dy, cx_, cy_, rx_, ry_, edge=0.4))
    # outskirts: a low density fading with distance from the core, polder beyond
    dist = np.hypot(dx - cx, dy - cy)
    outskirts = 900.0 * np.exp(-np.maximum(dist - 1500.0, 0.0) / 1200.0)
    dens = np.maximum(dens, outskirts)
    for zone in (_INDUSTRIAL, _CAMPUS):
        cx_, cy_, rx_, ry_, d_ = zone
        w = _ellipse(dx, dy, cx_, cy_, rx_, ry_, edge=0.1)
        dens = dens * (1 - w) + d_ * w
    for cx_, cy_, rx_, ry_ in _PARKS:
        dens = dens * (_ellipse(dx, dy, cx_, cy_, rx_, ry_, edge=0.05) < 0.5)
    ring = np.hypot(dx - cx, dy - cy)
    dens = np.where((ring >= _RING_R[0]) & (ring < _RING_R[1]), 0.0, dens)
    dens = np.where((dx >= _SCHIE_DX) & (dx < _SCHIE_DX + 100.0), 0.0, dens)
    # block-to-block variation, and some squares with no homes (streets, water, shops)
    dens = dens * np.clip(rng.lognormal(mean=-0.03, sigma=0.25, size=dens.shape), 0.5, 1.5)
    dens = np.where(rng.random(dens.shape) < 0.06, 0.0, dens)
    return dens


def synthetic_city(hub_xy, extent, *, seed: int, radius_m: float, residents_in_radius: float,
                   square_side_m: float, residents_in_square: float, grid_cell_m: float = 100.0,
                   analysis_cell_m: float = 5.0, crs=CRS):
    """CBS-style squares (GeoDataFrame in ``crs``, column ``aantal_inwoners``), calibrated.

    Returns only squares with residents, as CBS does.  The city is laid out by offsets from
    the hub along the grid axes, so in another projected CRS (``crs``, the analysis CRS) it
    is the same Delft-like city around that CRS's hub, its canal along grid north.
    """
    import geopandas as gpd
    from shapely import box

    xmin, ymin, xmax, ymax = extent
    g = float(grid_cell_m)
    nx, ny = int(round((xmax - xmin) / g)), int(round((ymax - ymin) / g))
    x0 = xmin + np.arange(nx) * g
    y0 = ymin + np.arange(ny) * g
    X0, Y0 = np.meshgrid(x0, y0)
    hx, hy = hub_xy
    rng = np.random.Generator(np.random.Philox(key=[int(seed), 0x5EED_C17E]))
    dens = city_density(X0 + g / 2 - hx, Y0 + g / 2 - hy, rng)
    base = dens * g * g / 1e6  # persons per square

    # share of each square's analysis cells (by centre) inside the service circle
    n_sub = int(round(g / analysis_cell_m))
    sub = (np.arange(n_sub) + 0.5) * analysis_cell_m
    f_in = np.zeros_like(base)
    for sy in sub:
        for sx in sub:
            f_in += np.hypot(X0 + sx - hx, Y0 + sy - hy) <= radius_m
    f_in /= n_sub * n_sub
    h = square_side_m / 2
    in_sq = (X0 >= hx - h) & (X0 + g <= hx + h) & (Y0 >= hy - h) & (Y0 + g <= hy + h)
    # two scale factors, blended smoothly across the circle's edge, solve both targets
    r = np.hypot(X0 + g / 2 - hx, Y0 + g / 2 - hy)
    w = np.clip((radius_m + _BLEND_M / 2 - r) / _BLEND_M, 0.0, 1.0)
    m = np.array([[(base * f_in * w).sum(), (base * f_in * (1 - w)).sum()],
                  [(base * in_sq * w).sum(), (base * in_sq * (1 - w)).sum()]])
    s_in, s_out = np.linalg.solve(m, [residents_in_radius, residents_in_square])
    if s_out < 0:  # the square target is too low for this layout: empty outskirts
        s_in, s_out = residents_in_radius / m[0, 0], 0.0
    pop = base * (s_in * w + s_out * (1 - w))
    pop = np.round(pop)
    # correct the rounding residue inside the circle, then in the rest of the square
    _fix_total(pop, f_in >= 1.0, residents_in_radius - float((pop * f_in).sum()))
    _fix_total(pop, in_sq & (f_in <= 0.0), residents_in_square - float((pop * in_sq).sum()))

    keep = pop > 0
    geoms = box(X0[keep], Y0[keep], X0[keep] + g, Y0[keep] + g)
    ids = [f"E{int(x) // 100:04d}N{int(y) // 100:04d}" for x, y in zip(X0[keep], Y0[keep])]
    return gpd.GeoDataFrame({"crs28992res100m": ids, "aantal_inwoners": pop[keep].astype(np.int64)},
                            geometry=geoms, crs=crs)


def _fix_total(pop: np.ndarray, mask: np.ndarray, residue: float) -> None:
    """Add ``round(residue)`` persons, one each, to the most populous squares under ``mask``."""
    n = int(round(residue))
    if n == 0 or not mask.any():
        return
    idx = np.flatnonzero(mask.ravel())
    order = idx[np.argsort(-pop.ravel()[idx], kind="stable")]
    flat = pop.reshape(-1)
    k = len(order)
    for i in range(abs(n)):
        flat[order[i % k]] += 1 if n > 0 else -1
    np.maximum(flat, 0, out=flat)


def write_cbs_grid(gdf, path) -> None:
    """Write squares as a CBS-style GeoPackage (layer ``vierkant_100m``)."""
    from ..io import atomic_path

    with atomic_path(path) as tmp:
        gdf.to_file(tmp, layer="vierkant_100m", driver="GPKG", engine="pyogrio")


# ---------------------------------------------------------------------------- wind

KNMI_HEADER = """\
# SYNTHETIC hourly wind record generated by uastpr (seed {seed}) in the layout of the KNMI
# "uurgegevens" station files. It is NOT KNMI data: speeds follow a Weibull law (k={k}, c={c} m/s
# at 10 m) with hour-to-hour persistence, directions the Rotterdam (344) sector shares, {calm:.1%} calm.
#
# STN         LON(east)   LAT(north)  ALT(m)      NAME
# {stn}:         4.447       51.962      -4.30       Rotterdam (synthetic)
#
# YYYYMMDD  = Datum (YYYY=jaar MM=maand DD=dag) / Date (YYYY=year MM=month DD=day)
# HH        = Tijd (HH=uur, UT.12 UT=13 MET, 14 MEZT. Uurvak 05 loopt van 04.00 UT tot 5.00 UT / Time (HH uur/hour, UT. 12 UT=13 MET, 14 MEZT. Hourly division 05 runs from 04.00 UT to 5.00 UT
# DD        = Windrichting (in graden) gemiddeld over de laatste 10 minuten van het afgelopen uur (360=noord, 90=oost, 180=zuid, 270=west, 0=windstil 990=veranderlijk) / Mean wind direction (in degrees) during the 10-minute period preceding the time of observation (360=north, 90=east, 180=south, 270=west, 0=calm 990=variable)
# FH        = Uurgemiddelde windsnelheid (in 0.1 m/s) / Hourly mean wind speed (in 0.1 m/s)
#
# STN,YYYYMMDD,   HH,   DD,   FH
#
"""


def _ar1(rng: np.random.Generator, n: int, phi: float) -> np.ndarray:
    """Stationary Gaussian AR(1) with unit variance and lag-1 correlation ``phi``."""
    from scipy.signal import lfilter  # here: ~1 s to import, which a real city's input jobs need not pay

    e = rng.standard_normal(n) * math.sqrt(1 - phi * phi)
    e[0] = rng.standard_normal()
    return lfilter([1.0], [1.0, -phi], e)


def _ranks(z: np.ndarray) -> np.ndarray:
    """Empirical probability integral transform: (rank + 0.5) / n.

    Gives exactly uniform marginals (so the record has exactly the configured calm share
    and sector shares) while keeping the persistence of the latent process.
    """
    r = np.empty(z.size)
    r[np.argsort(z, kind="stable")] = np.arange(z.size)
    return (r + 0.5) / z.size


def synthetic_wind(*, seed: int, first_year: int, last_year: int, station: int, weibull_k: float,
                   weibull_c_ms: float, sector_shares, calm_share: float, variable_share: float,
                   speed_autocorrelation: float, direction_autocorrelation: float):
    """Hourly (date, HH, DD, FH) rows: a Gaussian-copula AR(1) process for speed and direction.

    Each latent AR(1) series is mapped to uniforms by its ranks (an empirical Gaussian
    copula), so the marginals are exact.  Speed at 10 m has the Weibull marginal; the lowest ``calm_share`` quantile is calm
    (DD = 0, FH = 0).  The direction the wind comes from has the given 30° sector shares
    (uniform within a sector; reported in whole tens of degrees as KNMI does); the CDF
    starts at the rarest sector so the latent process wraps through it.  A
    ``variable_share`` of the hours below 2 m/s get DD = 990.
    """
    start = dt.datetime(first_year, 1, 1)
    n = int((dt.datetime(last_year + 1, 1, 1) - start).total_seconds() // 3600)
    rng = np.random.Generator(np.random.Philox(key=[int(seed), 0x5EED_3717]))
    u_s = _ranks(_ar1(rng, n, speed_autocorrelation))
    u_d = _ranks(_ar1(rng, n, direction_autocorrelation))
    # calm = the lowest calm_share of the latent speed; the other hours take the whole
    # Weibull law (so a Weibull fit to the non-calm hours returns k and c)
    calm = u_s < calm_share
    u_w = np.clip((u_s - calm_share) / (1.0 - calm_share), 0.5 / n, 1.0 - 0.5 / n)
    speed = weibull_c_ms * (-np.log1p(-u_w)) ** (1.0 / weibull_k)
    fh = np.maximum(np.round(speed * 10.0), 1).astype(np.int64)
    fh[calm] = 0

    shares = np.asarray(sector_shares, dtype=float)
    shares = shares / shares.sum()
    first = int(np.argmin(shares))
    order = [(first + i) % 12 for i in range(12)]
    cdf = np.concatenate([[0.0], np.cumsum(shares[order])])
    pos = np.clip(np.searchsorted(cdf, u_d, side="right") - 1, 0, 11)
    frac = (u_d - cdf[pos]) / np.maximum(cdf[pos + 1] - cdf[pos], 1e-300)
    sector = np.asarray(order)[pos]
    angle = (sector * 30.0 - 15.0 + 30.0 * frac) % 360.0
    dd = (np.round(angle / 10.0) * 10).astype(np.int64)
    dd = np.where(dd == 0, 360, dd)
    dd[calm] = 0
    slow = np.flatnonzero(~calm & (fh < 20))
    n_var = min(int(round(variable_share * n)), slow.size)
    dd[rng.choice(slow, size=n_var, replace=False)] = 990

    hours = np.arange(n)
    days = start.toordinal() + hours // 24
    date = np.array([int(dt.date.fromordinal(int(d)).strftime("%Y%m%d")) for d in np.unique(days)])
    yyyymmdd = date[(days - days[0])]
    return {"stn": station, "yyyymmdd": yyyymmdd, "hh": hours % 24 + 1, "dd": dd, "fh": fh}


def write_knmi(rows: dict, path, *, seed: int, weibull_k: float, weibull_c_ms: float, calm_share: float) -> None:
    """Write rows from :func:`synthetic_wind` in the KNMI hourly layout (header + padded CSV)."""
    from ..io import atomic_path

    head = KNMI_HEADER.format(seed=seed, k=weibull_k, c=weibull_c_ms, calm=calm_share, stn=rows["stn"])
    body = "\n".join(
        f"{rows['stn']:5d},{d:8d},{h:5d},{dd:5d},{fh:5d}"
        for d, h, dd, fh in zip(rows["yyyymmdd"], rows["hh"], rows["dd"], rows["fh"])
    )
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh_:
            fh_.write(head + body + "\n")
