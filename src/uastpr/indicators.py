"""Third-party-risk indicators from a reduced simulation (Blom 2021 §6, He 2022 §4).

Inputs: the annual IR grid, the per-flight table of :func:`uastpr.store.reduce_chunks`, the
population raster and the scenario.  Monte Carlo uncertainty: every per-flight estimate
``CGRf_i`` is a mean over its K_i independent runs, so its variance is estimated from the
within-flight sample variance (``cgrf_var``); flights are independent, so

* ``Var(annual CGR) = Σ_i w_i² Var(CGRf_i)`` (a path flown by w_i flights shares one estimate),
* ``Var(mean CGRfh) = Σ_i w_i² Var(CGRf_i) / T_i² / (Σ_i w_i)²``,

and the 95 % intervals are ±1.96 standard errors.  They cover the crash-run sampling given
the sampled demand (destinations, payloads, wind hours), not the demand sampling itself.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

CONTOUR_LEVELS = (1e-6, 1e-5, 1e-4)
IR_THRESHOLD = 1e-6          # per year
CGRFH_THRESHOLD = 1e-6       # fatalities per flight hour
FN_C = 1e-3
FN_ALPHA = 2.0


def cgr_threshold(c: float = FN_C, alpha: float = FN_ALPHA) -> float:
    """C·ζ(α): the annual CGR bound implied by the FN limit line C/n^α (Blom eq. 3.5)."""
    from scipy.special import zeta

    return float(c * zeta(alpha))


def fn_curve(table: pd.DataFrame) -> list[dict]:
    """R_FN(n) = 1 − Π_i (1 − P{n_F^i ≥ n})^{w_i} for the fn_ge_* columns."""
    cols = sorted((c for c in table.columns if c.startswith("fn_ge_")), key=lambda c: int(c[6:]))
    w = table["weight"].to_numpy()
    return [{"n": int(c[6:]), "r_fn": float(-np.expm1(np.sum(w * np.log1p(-table[c].to_numpy()))))} for c in cols]


def compute(ir: np.ndarray, table: pd.DataFrame, population: np.ndarray, grid, hub_xy, service_radius_m: float,
            label: str) -> dict:
    """The indicators.json content (see README, "Indicators")."""
    w = table["weight"].to_numpy(dtype=float)
    hours = table["duration_s"].to_numpy() / 3600.0
    cgrf = table["cgrf"].to_numpy()
    var = table["cgrf_var"].to_numpy()
    cgrfh = cgrf / hours
    n_flights = float(w.sum())
    annual = float(np.sum(w * cgrf))
    se = math.sqrt(float(np.sum(w * w * var)))
    mean_fh = float(np.sum(w * cgrfh) / n_flights)
    se_fh = math.sqrt(float(np.sum(w * w * var / hours ** 2))) / n_flights
    above = cgrfh > CGRFH_THRESHOLD
    thr = cgr_threshold()
    r, c = np.unravel_index(int(np.argmax(ir)), ir.shape)
    in_area = grid.distance_from(*hub_xy) <= service_radius_m
    area_cells = int(in_area.sum())
    residents_area = float(population[in_area].sum())
    contours = []
    for level in CONTOUR_LEVELS:
        m = ir > level
        contours.append({
            "level": level,
            "area_km2": float(m.sum() * grid.cell_area / 1e6),
            "area_share": float((m & in_area).sum() / area_cells),
            "residents": float(population[m].sum()),
            "residents_share": float(population[m & in_area].sum() / residents_area) if residents_area else 0.0,
        })
    fn = fn_curve(table)
    runs = int(table["n_runs"].sum())
    outside = int(table["n_outside"].sum())
    by_type = {}
    if "ua_name" in table.columns:
        for name, g in table.groupby("ua_name", observed=True):
            gw = g["weight"].to_numpy()
            gfh = g["cgrf"].to_numpy() / (g["duration_s"].to_numpy() / 3600.0)
            by_type[str(name)] = {"n_flights": float(gw.sum()), "cgrfh_mean": float(np.sum(gw * gfh) / gw.sum()),
                                  "cgrfh_max": float(gfh.max()),
                                  "cgrfh_share_above_1e-6": float(gw[gfh > CGRFH_THRESHOLD].sum() / gw.sum())}
    return {
        "label": label,
        "n_flights": n_flights,
        "n_paths": int(len(table)),
        "n_runs": runs,
        "flight_hours": float(np.sum(w * hours)),
        "annual_cgr": annual,
        "annual_cgr_se": se,
        "annual_cgr_ci95": [annual - 1.96 * se, annual + 1.96 * se],
        "annual_cgr_threshold": thr,
        "annual_cgr_ratio_to_threshold": annual / thr,
        "ir_max": float(ir[r, c]),
        "ir_max_xy": [float(grid.x_centres()[c]), float(grid.y_centres()[r])],
        "ir_max_distance_from_hub_m": float(math.hypot(grid.x_centres()[c] - hub_xy[0], grid.y_centres()[r] - hub_xy[1])),
        "cgrfh_mean": mean_fh,
        "cgrfh_mean_ci95": [mean_fh - 1.96 * se_fh, mean_fh + 1.96 * se_fh],
        "cgrfh_max": float(cgrfh.max()),
        "cgrfh_share_above_1e-6": float(w[above].sum() / n_flights),
        "cgrfh_count_above_1e-6": float(w[above].sum()),
        "cgrfh_by_ua_type": by_type,
        "service_area_km2": float(area_cells * grid.cell_area / 1e6),
        "residents_in_service_area": residents_area,
        "contours": contours,
        "fn": fn,
        "fn_sum": float(sum(p["r_fn"] for p in fn)),
        "fn_sum_linear": float(sum(np.sum(w * table[f"fn_ge_{p['n']}"].to_numpy()) for p in fn)),
        "fn_limit": [{"n": p["n"], "limit": FN_C / p["n"] ** FN_ALPHA} for p in fn],
        "runs_outside_raster_share": outside / runs if runs else 0.0,
    }


def contour_polygons(ir: np.ndarray, population: np.ndarray, grid, levels=CONTOUR_LEVELS):
    """IR > level regions as (multi)polygons, one row per level (GeoDataFrame, EPSG:28992)."""
    import geopandas as gpd
    from rasterio.features import shapes
    from shapely.geometry import shape
    from shapely.ops import unary_union

    rows = []
    for level in levels:
        m = ir > level
        geoms = [shape(g) for g, v in shapes(m.astype(np.uint8), mask=m, transform=grid.transform) if v == 1]
        rows.append({"level": level, "area_km2": float(m.sum() * grid.cell_area / 1e6),
                     "residents": float(population[m].sum()),
                     "geometry": unary_union(geoms) if geoms else None})
    return gpd.GeoDataFrame(rows, geometry="geometry", crs="EPSG:28992")
