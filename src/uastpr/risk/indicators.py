"""Third-party-risk indicators from a reduced simulation (Blom 2021 §6, He 2022 §4).

Inputs: the annual IR grid, the per-flight tables of :func:`uastpr.risk.store.iter_chunks` (summed
chunk by chunk in :class:`FlightSums`), the
population raster and the scenario.  Monte Carlo uncertainty: every per-flight estimate
``CGRf_i`` is a mean over its K_i independent runs, so its variance is estimated from the
within-flight sample variance (``cgrf_var``); flights are independent, so

* ``Var(annual CGR) = Σ_i w_i² Var(CGRf_i)`` (a path flown by w_i flights shares one estimate),
* ``Var(mean CGRfh) = Σ_i w_i² Var(CGRf_i) / T_i² / (Σ_i w_i)²``,

and the 95 % intervals are ±1.96 standard errors.  They cover the crash-run sampling given
the sampled demand (destinations, payloads, wind hours), not the demand sampling itself
(keys ``*_given_demand``).  When the flights are independent draws of the demand (Blom), the
per-flight estimates ``CGRf_i`` are iid across flights, and their spread gives the standard
error of the whole Monte Carlo, demand and crash runs together (keys ``*_whole_mc``):

* ``SE(annual CGR) = (N s²_CGRf)^½``, ``SE(mean CGRfh) = (s²_CGRfh / N)^½``.

The IR-grid indicators (contour areas and resident shares, IR max) are nonlinear in the grid;
their intervals come from the replicate grids of :attr:`uastpr.risk.simulate.ChunkResult.group_ir`
(``docs/model.md`` §6.6), by the functions of :mod:`uastpr.risk.intervals`.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from ..physics.grid import hubs_array
from .intervals import (
    cell_variance,
    contour_jackknife,
    contour_se,
    group_correlation,
    interval,
    ir_max_interval,
    kernel_correlation,
    p_above,
    t95,
)

log = logging.getLogger(__name__)

CONTOUR_LEVELS = (1e-6, 1e-5, 1e-4)
#: Lower levels, for how widely a risk is spread (``contours_low`` of the indicators; no contour
#: lines): a drifting descent (a parachute) can lower the risk above 1e-6 and spread it below.
LOW_LEVELS = (1e-8, 1e-7)
#: The contour statistics that carry an interval (``<stat>_se``, ``<stat>_ci95``), and the
#: upper bound of each (the interval is clipped to it and 0).
CONTOUR_STATS = {"area_km2": math.inf, "area_share": 1.0, "residents": math.inf, "residents_share": 1.0}
#: How the contour intervals are computed (``replicates.contours`` of indicators.json, §6.6).
CONTOUR_METHOD = "per-cell t approximation from the groups"
#: How the track estimator's contour intervals are made (``contour_jackknife``).
CONTOUR_JACKKNIFE = ("delete-d jackknife of the areas and residents (the half-samples of the G groups), "
                     "t with G - 1 df (track estimator)")
CONTOUR_CORRELATED = (", neighbouring cells correlated by the smoothing kernel (N(0, {sigma:g} m^2) on the cells, "
                      "Gaussian copula of the per-cell t probabilities), normal sum")
CGRFH_THRESHOLD = 1e-6       # fatalities per flight hour
FN_C = 1e-3
FN_ALPHA = 2.0


def cgr_threshold(c: float = FN_C, alpha: float = FN_ALPHA) -> float:
    """C·ζ(α): the annual CGR bound implied by the FN limit line C/n^α (Blom eq. 3.5)."""
    from scipy.special import zeta

    return float(c * zeta(alpha))


class FlightSums:
    """Running sums over per-flight tables, chunk by chunk, for :func:`compute` (memory O(1) in N).

    ``add(table)`` takes a per-flight table (columns of :func:`uastpr.risk.store.iter_chunks`, plus
    ``ua_name`` when the UA types are to be reported apart).
    """

    def __init__(self):
        self.n = 0
        self.w = self.cgr = self.var = self.fh = self.fh_var = self.hours = 0.0
        self.fh_max = -math.inf
        self.w_above = 0.0
        self.runs = self.outside = 0
        self.fn_log = None
        self.fn_lin = None
        self.by_type = {}
        # unweighted count, mean and sum of squared deviations of CGRf_i and CGRfh_i over the rows
        # (Chan et al.'s pairwise update, chunk by chunk): the between-flight spread
        self.spread = {"cgrf": (0, 0.0, 0.0), "cgrfh": (0, 0.0, 0.0)}

    def add(self, table: pd.DataFrame) -> None:
        w = table["weight"].to_numpy(dtype=float)
        hours = table["duration_s"].to_numpy() / 3600.0
        cgrf = table["cgrf"].to_numpy()
        var = table["cgrf_var"].to_numpy()
        fh = cgrf / hours
        self.n += len(table)
        self.w += float(w.sum())
        self.cgr += float(np.sum(w * cgrf))
        self.var += float(np.sum(w * w * var))
        self.fh += float(np.sum(w * fh))
        self.fh_var += float(np.sum(w * w * var / hours ** 2))
        self.hours += float(np.sum(w * hours))
        if len(table):
            self.fh_max = max(self.fh_max, float(fh.max()))
        self.w_above += float(w[fh > CGRFH_THRESHOLD].sum())
        for name, v in (("cgrf", cgrf), ("cgrfh", fh)):
            self.spread[name] = _merge_spread(self.spread[name], v)
        self.runs += int(table["n_runs"].sum())
        self.outside += int(table["n_outside"].sum())
        _, log, lin = _fn_sums(table, w)
        self.fn_log = log if self.fn_log is None else self.fn_log + log
        self.fn_lin = lin if self.fn_lin is None else self.fn_lin + lin
        if "ua_name" in table.columns:
            for name, idx in table.groupby("ua_name", observed=True).indices.items():
                gw, gfh = w[idx], fh[idx]
                s = self.by_type.setdefault(str(name), [0.0, 0.0, -math.inf, 0.0])
                s[0] += float(gw.sum())
                s[1] += float(np.sum(gw * gfh))
                s[2] = max(s[2], float(gfh.max()))
                s[3] += float(gw[gfh > CGRFH_THRESHOLD].sum())

    def fn(self) -> list[dict]:
        """R_FN(n) = 1 − Π_i (1 − P{n_F^i ≥ n})^{w_i}."""
        return [{"n": n + 1, "r_fn": float(-np.expm1(v))} for n, v in enumerate(self.fn_log)]


def _merge_spread(acc, v: np.ndarray):
    """(count, mean, Σ (x − mean)²) of the values of ``acc`` and those of ``v`` together."""
    n_a, mean_a, m2_a = acc
    n_b = int(v.size)
    if n_b == 0:
        return acc
    mean_b = float(v.mean())
    m2_b = float(np.sum((v - mean_b) ** 2))
    n = n_a + n_b
    delta = mean_b - mean_a
    return n, mean_a + delta * n_b / n, m2_a + m2_b + delta * delta * n_a * n_b / n


def _contours(ir: np.ndarray, population: np.ndarray, in_area: np.ndarray, grid, residents_area: float,
              levels=CONTOUR_LEVELS) -> list:
    """Per level of ``levels``: the cells with IR > level, their area and residents, and the
    shares of the service disc's cells and residents (``in_area``)."""
    area_cells = int(in_area.sum())
    contours = []
    for level in levels:
        m = ir > level
        contours.append({
            "level": level,
            "area_km2": float(m.sum() * grid.cell_area / 1e6),
            "area_share": float((m & in_area).sum() / area_cells),
            "residents": float(population[m].sum()),
            "residents_share": float(population[m & in_area].sum() / residents_area) if residents_area else 0.0,
        })
    return contours


#: The offsets (Δr, Δc) whose correlation :func:`_correlation_check` reports.
CHECK_OFFSETS = ((0, 1), (1, 0), (1, 1), (0, 2))


def _correlation_check(ir, var_sum, group_ir, rho) -> dict:
    """``contour_correlation`` of indicators.json: over the cells whose probability of lying above
    a level of :data:`CONTOUR_LEVELS` is within 5–95 %, the groups' correlation of neighbouring
    cells (:func:`group_correlation`) beside the kernel's ρ that the intervals use (§6.6)."""
    G = int(group_ir.shape[0])
    near = np.zeros(ir.shape, dtype=bool)
    for level in CONTOUR_LEVELS:
        p = p_above(ir, var_sum, level, G - 1)
        near |= (p > 0.05) & (p < 0.95)
    return {"contour_correlation": {"offsets_rows_cols": [list(o) for o in CHECK_OFFSETS],
                                    "kernel": [rho.get(o, 0.0) for o in CHECK_OFFSETS],
                                    "groups": [None if math.isnan(r) else r  # no such pair: null
                                               for r in group_correlation(group_ir, near, CHECK_OFFSETS)],
                                    "cells": int(near.sum())}}


def _fn_sums(table: pd.DataFrame, w: np.ndarray):
    """n of the fn_ge_<n> columns, Σ_i w_i log1p(−P{n_F^i ≥ n}) and Σ_i w_i P{n_F^i ≥ n}, per n."""
    cols = sorted((c for c in table.columns if c.startswith("fn_ge_")), key=lambda c: int(c[6:]))
    log = np.array([np.sum(w * np.log1p(-table[c].to_numpy())) for c in cols])
    lin = np.array([np.sum(w * table[c].to_numpy()) for c in cols])
    return [int(c[6:]) for c in cols], log, lin


def compute(ir: np.ndarray, table, population: np.ndarray, grid, hub_xy, service_radius_m: float,
            group_ir: np.ndarray | None = None, demand_sampled: bool = False,
            service_area: np.ndarray | None = None, smoothing_sigma_m: float = 0.0,
            estimator: str = "histogram") -> dict:
    """The indicators.json content (see README, "Indicators").

    ``table``: the per-flight table, or a :class:`FlightSums` over it.  ``group_ir``: the
    replicate grids (G × grid), which give the IR-grid indicators their jackknife intervals;
    without them those intervals are absent.  ``demand_sampled``: the rows are independent
    draws of the demand, one flight each (Blom); then the ``*_whole_mc`` intervals come from
    the between-flight spread, else (He's fixed OD paths, whose only randomness is in the runs)
    they equal the ``*_given_demand`` ones.  ``hub_xy``: the hub, or a list of several: the
    service area is then the cells within ``service_radius_m`` of any, and the IR maximum's
    distance is to the nearest.  ``service_area`` (a boolean grid) replaces the discs.
    ``smoothing_sigma_m``: σ of the smoothed estimator's kernel (``docs/model.md`` §6.7), whose
    cells' errors are correlated (:func:`kernel_correlation`); 0, the histogram: independent cells.
    ``estimator``: ``track`` (the path estimator of ``docs/model.md`` §6.9, cells correlated along
    the legs) takes the contour intervals from :func:`contour_jackknife`, t with G − 1 df.
    """
    if isinstance(table, FlightSums):
        s = table
    else:
        s = FlightSums()
        s.add(table)
    n_flights = s.w
    annual = s.cgr
    se = math.sqrt(s.var)
    mean_fh = s.fh / n_flights
    se_fh = math.sqrt(s.fh_var) / n_flights
    thr = cgr_threshold()
    r, c = np.unravel_index(int(np.argmax(ir)), ir.shape)
    hubs = hubs_array(hub_xy)
    in_area = grid.distance_from_hubs(hubs) <= service_radius_m if service_area is None else service_area
    area_cells = int(in_area.sum())
    residents_area = float(population[in_area].sum())
    contours = _contours(ir, population, in_area, grid, residents_area)
    low = _contours(ir, population, in_area, grid, residents_area, LOW_LEVELS)
    jk = {}
    if group_ir is not None:
        G = int(group_ir.shape[0])
        var_sum = cell_variance(group_ir)
        rho = kernel_correlation(smoothing_sigma_m, grid.cell)
        km2 = grid.cell_area / 1e6
        weights = {"area_km2": np.full(ir.shape, km2), "area_share": in_area / area_cells,
                   "residents": population,
                   "residents_share": population * in_area / residents_area if residents_area else 0 * population}
        track = estimator == "track"
        jk_se = contour_jackknife(group_ir, [d["level"] for d in contours + low], weights) if track else {}
        for d in contours + low:
            se_d = jk_se[d["level"]] if track else contour_se(ir, var_sum, d["level"], G - 1, weights, rho)
            for k, hi in CONTOUR_STATS.items():
                d[f"{k}_se"] = se_d[k]
                d[f"{k}_ci95"] = interval(d[k], se_d[k], t95(G - 1) if track else 1.96, hi)
        check = _correlation_check(ir, var_sum, group_ir, rho) if rho else {}
        del var_sum
        se_max, ci_max, t = ir_max_interval(float(ir[r, c]), group_ir)
        jk = {"ir_max_se": se_max, "ir_max_ci95": ci_max,
              "replicates": {"groups": G, "t95": t, "covers": "crash-run sampling given the demand",
                             "contours": CONTOUR_JACKKNIFE if track else
                             CONTOUR_METHOD + (CONTOUR_CORRELATED.format(sigma=smoothing_sigma_m)
                                               if rho else ", cells independent, normal sum"),
                             "ir_max": "delete-one-group jackknife, t with G - 1 df", **check}}
    if demand_sampled:
        if s.w != s.n:
            raise ValueError("whole-Monte-Carlo intervals need one row per sampled flight (every weight 1)")
        n_y, _, m2_y = s.spread["cgrf"]
        n_z, _, m2_z = s.spread["cgrfh"]
        se_mc = math.sqrt(n_y * m2_y / (n_y - 1)) if n_y > 1 else math.nan
        se_fh_mc = math.sqrt(m2_z / (n_z - 1) / n_z) if n_z > 1 else math.nan
    else:
        se_mc, se_fh_mc = se, se_fh
    fn = s.fn()
    by_type = {name: {"n_flights": v[0], "cgrfh_mean": v[1] / v[0], "cgrfh_max": v[2],
                      "cgrfh_share_above_1e-6": v[3] / v[0]} for name, v in s.by_type.items()}
    return {
        "n_flights": n_flights,
        "n_paths": int(s.n),
        "n_runs": s.runs,
        "flight_hours": s.hours,
        "annual_cgr": annual,
        "annual_cgr_se": se,
        "annual_cgr_ci95": [annual - 1.96 * se, annual + 1.96 * se],
        "demand_sampled": bool(demand_sampled),
        "annual_cgr_se_given_demand": se,
        "annual_cgr_ci95_given_demand": [annual - 1.96 * se, annual + 1.96 * se],
        "annual_cgr_se_whole_mc": se_mc,
        "annual_cgr_ci95_whole_mc": [annual - 1.96 * se_mc, annual + 1.96 * se_mc],
        "annual_cgr_threshold": thr,
        "annual_cgr_ratio_to_threshold": annual / thr,
        "ir_max": float(ir[r, c]),
        "ir_max_xy": [float(grid.x_centres()[c]), float(grid.y_centres()[r])],
        "ir_max_distance_from_hub_m": float(min(math.hypot(grid.x_centres()[c] - hx, grid.y_centres()[r] - hy)
                                                for hx, hy in hubs)),
        **jk,
        "cgrfh_mean": mean_fh,
        "cgrfh_mean_ci95": [mean_fh - 1.96 * se_fh, mean_fh + 1.96 * se_fh],
        "cgrfh_mean_se_given_demand": se_fh,
        "cgrfh_mean_ci95_given_demand": [mean_fh - 1.96 * se_fh, mean_fh + 1.96 * se_fh],
        "cgrfh_mean_se_whole_mc": se_fh_mc,
        "cgrfh_mean_ci95_whole_mc": [mean_fh - 1.96 * se_fh_mc, mean_fh + 1.96 * se_fh_mc],
        "cgrfh_max": s.fh_max,
        "cgrfh_share_above_1e-6": s.w_above / n_flights,
        "cgrfh_count_above_1e-6": s.w_above,
        "cgrfh_by_ua_type": by_type,
        "service_area_km2": float(area_cells * grid.cell_area / 1e6),
        "residents_in_service_area": residents_area,
        "contours": contours,
        "contours_low": low,
        "fn": fn,
        "fn_sum": float(sum(p["r_fn"] for p in fn)),
        "fn_sum_linear": float(np.sum(s.fn_lin)),
        "fn_limit": [{"n": p["n"], "limit": FN_C / p["n"] ** FN_ALPHA} for p in fn],
        "runs_outside_raster_share": s.outside / s.runs if s.runs else 0.0,
    }


def contour_polygons(ir: np.ndarray, population: np.ndarray, grid, levels=CONTOUR_LEVELS):
    """IR > level regions as (multi)polygons, one row per level (GeoDataFrame in the grid's CRS)."""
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
    return gpd.GeoDataFrame(rows, geometry="geometry", crs=grid.crs)


def of_reduction(sums, ir: np.ndarray, population: np.ndarray, grid, hubs, service_radius_m: float,
                 service_area: np.ndarray | None, smoothing_sigma_m: float) -> dict:
    """:func:`compute` on a reduction's running sums (:class:`uastpr.risk.store.ChunkSums`) and
    their IR grid ``ir``, with
    the estimators of its chunks.  Blom flights are independent draws of the demand, one row
    each; He paths are fixed.  ``smoothing_sigma_m``: σ_H of the smoothed chunks among them (0:
    none), whose kernel correlates neighbouring cells (``docs/model.md`` §6.6); with histogram
    chunks mixed in the correlation is lower, so the smoothed kernel's is conservative."""
    result = compute(ir, sums.flights, population, grid, hubs[0] if len(hubs) == 1 else hubs, service_radius_m,
                     group_ir=sums.group_ir, service_area=service_area, demand_sampled=sums.kinds == {"blom2021"},
                     smoothing_sigma_m=smoothing_sigma_m, estimator=sums.estimator)
    log.info("%d runs in %.1f s of kernel time over all chunks", sums.runs_done, sums.kernel_seconds)
    result["estimator"] = "+".join(sorted(sums.estimators))
    check = result.get("replicates", {}).get("contour_correlation")
    if check:
        log.info("smoothed cells' correlation at offsets %s (rows, columns) near the contours: kernel %s, groups %s "
                 "(%d cells; the contour intervals use the kernel's, docs/model.md §6.6)", check["offsets_rows_cols"],
                 [round(r, 3) for r in check["kernel"]], [r if r is None else round(r, 3) for r in check["groups"]],
                 check["cells"])
    share = result["runs_outside_raster_share"]
    if share > 1e-3:
        log.warning("%.3f %% of crash runs landed outside the population raster (counted as no population)",
                    100 * share)
    return result
