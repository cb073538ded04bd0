"""The volume-aware study (target ``volume_aware``, ``docs/model.md`` §9.2): from the ratio
sweep's candidates to the two plans, their rows, and the comparison of the plans with the fixed
ratios by Monte Carlo.

A plan is a GeoPackage in the layout of :mod:`uastpr.planning.paths_io` (``ratio`` =
``volume_aware``), one row per (OD pair, candidate) that carries flights, with ``candidate``
(the ratio whose path it is), ``share`` of the OD pair's flights, ``flights_per_year`` and
``flight_id``: the key of its random draws, ``dest_id + key_offset · (1 + slot)`` with ``slot``
the candidate's ratio in ``plan.ratios``; with the default offset (1e9) its runs are fresh
draws, independent of the runs the planner was fitted to (those keyed by ``dest_id``).

The linear programmes and the area search are :mod:`uastpr.planning.volume_plan`'s; this module
decides what is searched (the cells, the caps, the starts) and what is reported.  It reads no
file: :mod:`uastpr.stages.volume_aware` reads the stores and writes the outputs.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import geopandas as gpd
import numpy as np
import pandas as pd

from ..planning import volume_plan as vp
from ..risk.indicators import cgr_threshold
from ..risk.intervals import cell_variance, interval, level_se

log = logging.getLogger(__name__)

#: The ``ratio`` value of a volume-aware plan's rows.
PLAN_RATIO = "volume_aware"
#: The two plans of the stage: at the base volume, and at the largest volume the criteria allow.
PLANS = ("base", "max_volume")


@dataclass(frozen=True)
class Settings:
    """The ``volume_aware`` config section as the study reads it, typed: built once by
    :func:`uastpr.settings.volume_aware` from the validated section (every default filled in;
    ``extra_ratios``, which adds candidates, is the workflow's:
    ``workflow/rules/common/volume_aware.smk``). ``config/README.md`` describes each key."""

    hub_zone_m: float
    method: str
    area_cells: str
    cgr_cap_ratio: str | None
    residents_cap_ratio: str | None
    start_ratio: str | None
    cgr_prices: tuple
    share_steps: int
    max_sweeps: int
    key_offset: int

    def check_ratios(self, ratios) -> None:
        """Refuse a cap or start ratio that is not one of the candidates' ``ratios``."""
        for name in ("cgr_cap_ratio", "residents_cap_ratio", "start_ratio"):
            value = getattr(self, name)
            if value is not None and value not in ratios:
                raise ValueError(f"volume_aware.{name} {value!r} is not one of plan.ratios {list(ratios)}")


def ratio_lengths(paths: gpd.GeoDataFrame, flight_ids: dict) -> dict:
    """Per ratio, its paths' lengths (m) in store order (``flight_ids``: per ratio, its store's
    ``flight_id``, which is the ``dest_id``)."""
    out = {}
    for r, fid in flight_ids.items():
        sub = paths[paths["ratio"] == r].set_index("dest_id")
        out[r] = sub.loc[fid, "length_m"].to_numpy(dtype=float)
    return out


def area_cells(population, grid, hubs, hub_zone_m: float, which: str) -> np.ndarray:
    """Flat indices of the cells whose area a plan is scored on: every cell outside ``hub_zone_m``
    of the hubs (``which`` = "all", He's contour area less the hub zone) or the populated ones."""
    if which == "populated":
        return vp.constrained_cells(population, grid, hubs, hub_zone_m)
    if which != "all":
        raise ValueError(f"volume_aware.area_cells must be 'all' or 'populated', not {which!r}")
    return np.flatnonzero(grid.distance_from_hubs(hubs).ravel() > hub_zone_m)


def surrogate_figures(cands, weight, share, cells, population, grid, crit_cells) -> dict:
    """The surrogate's figures of a plan (sum form of the candidates' own runs): annual CGR, area
    (km²) and residents with IR > 1e-6 in ``cells``, its largest IR in the criterion cells and the
    largest volume factor at which it meets both criteria."""
    ir = vp.plan_ir(cands, weight, share)
    cgr = vp.plan_cgr(cands, weight, share)
    w = np.asarray(weight, dtype=float)[cands.od] * share
    return {"annual_cgr": cgr,
            "area_km2": vp.over_limit(ir[cells], np.full(cells.size, grid.cell_area / 1e6)),
            "residents": vp.over_limit(ir[cells], population.ravel()[cells]),
            "ir_max_criterion": float(ir[crit_cells].max()) if crit_cells.size else 0.0,
            "max_volume_factor": vp.fixed_max_volume(ir[crit_cells], cgr, cgr_limit=cgr_threshold()),
            "n_paths": int(np.sum(share > 0)),
            "mean_length_m": float(np.sum(w * cands.length_m) / np.sum(w)),
            "mean_duration_s": float(np.sum(w * cands.duration_s) / np.sum(w))}


def _search(cands, weight, cells, grid, population, settings: Settings, caps: dict, start: str, ratios):
    """The least-area plan under the caps: a cap-constrained search from ``start``, and from every
    ratio a price sweep (no caps), the feasible result of least area polished under the caps.
    Returns the plan and the sweep's results (the surrogate's area–CGR front)."""
    res = population.ravel()[cells]
    km2 = grid.cell_area / 1e6
    kw = {"residents": res, "steps": settings.share_steps, "max_sweeps": settings.max_sweeps}
    caps_kw = {"cgr_cap": caps["annual_cgr"], "residents_cap": caps["residents"]}

    def fig(p):
        ir = p.ir[cells]
        return vp.over_limit(ir, np.full(cells.size, km2)), vp.over_limit(ir, res), p.annual_cgr

    def feasible(p):
        _, r, c = fig(p)
        return c <= caps["annual_cgr"] * (1 + 1e-12) and r <= caps["residents"] * (1 + 1e-12)

    best = vp.plan_area_search(cands, weight, cells, km2, start=(cands.name == start).astype(float), **caps_kw, **kw)
    log.info("search from %s: area %.4f km², residents %.0f, CGR %.4g (%s)", start, *fig(best), best.message)
    front = []
    for price in settings.cgr_prices:
        for r in ratios:
            p = vp.plan_area_search(cands, weight, cells, km2, start=(cands.name == r).astype(float), cgr_price=price,
                                    **kw)
            front.append(dict(zip(("area_km2", "residents", "annual_cgr"), fig(p)), start=r, price=price))
            if feasible(p) and fig(p)[0] < fig(best)[0]:
                p = vp.plan_area_search(cands, weight, cells, km2, start=p.share, **caps_kw, **kw)
                log.info("price %g from %s: area %.4f km², residents %.0f, CGR %.4g", price, r, *fig(p))
                best = p
    return best, front


def plan_rows(paths: gpd.GeoDataFrame, cands, dest, share, weight, ratios, key_offset: int) -> gpd.GeoDataFrame:
    """The plan's GeoPackage rows (module docstring): one per (OD pair, candidate) with flights."""
    keep = np.flatnonzero(share > 0)
    rows = []
    by = paths.set_index(["ratio", "dest_id"])
    for c in keep:
        d = int(dest[cands.od[c]])
        r = str(cands.name[c])
        src = by.loc[(r, d)]
        rows.append({"dest_id": d, "ratio": PLAN_RATIO, "length_m": float(src["length_m"]),
                     "risk_integral": float(src["risk_integral"]), "n_waypoints": int(src["n_waypoints"]),
                     "candidate": r, "share": float(share[c]),
                     "flights_per_year": float(weight[cands.od[c]] * share[c]),
                     "duration_s": float(cands.duration_s[c]),
                     "flight_id": d + int(key_offset) * (1 + list(ratios).index(r)), "geometry": src.geometry})
    gdf = gpd.GeoDataFrame(rows, geometry="geometry", crs=paths.crs)
    if gdf["flight_id"].duplicated().any():
        raise ValueError("two rows of the plan share a flight id (key_offset 0 with an OD pair on several paths)")
    return gdf.sort_values("flight_id").reset_index(drop=True)


def _clean(share, od, floor: float = 1e-9) -> np.ndarray:
    """Shares below ``floor`` dropped, each OD pair's shares renormalised to 1."""
    x = np.where(share >= floor, share, 0.0)
    tot = np.bincount(od, weights=x)
    return x / tot[od]


def volume_aware_plans(cands, weight, dest, paths: gpd.GeoDataFrame, population, grid, hub_xy, settings: Settings,
                       ratios) -> tuple[dict, dict]:
    """The volume-aware plans of the candidates (:func:`uastpr.planning.volume_plan.candidates_from_stores`):
    at the base volume (least area above 1e-6 under the CGR and residents caps of ``settings``)
    and at the largest volume factor that meets both criteria
    (:func:`uastpr.planning.volume_plan.max_volume`).  Returns the surrogate's figures (the JSON
    the stage writes) and each plan's rows (:func:`plan_rows`)."""
    t0 = time.perf_counter()
    hz = settings.hub_zone_m
    cells = area_cells(population, grid, hub_xy, hz, settings.area_cells)
    crit = vp.constrained_cells(population, grid, hub_xy, hz)
    fixed = {r: surrogate_figures(cands, weight, (cands.name == r).astype(float), cells, population, grid, crit)
             for r in ratios}
    settings.check_ratios(ratios)
    caps = {"annual_cgr": fixed[settings.cgr_cap_ratio]["annual_cgr"] if settings.cgr_cap_ratio else cgr_threshold(),
            "residents": fixed[settings.residents_cap_ratio]["residents"] if settings.residents_cap_ratio else np.inf}
    log.info("%d candidates for %d OD pairs, %d cells scored, %d criterion cells (%.1f s)", cands.od.size,
             cands.n_od, cells.size, crit.size, time.perf_counter() - t0)
    t1 = time.perf_counter()
    if settings.method == "area_search":
        base, front = _search(cands, weight, cells, grid, population, settings, caps, settings.start_ratio, ratios)
    elif settings.method == "reweighted_l1":
        base, front = vp.plan_volume_aware(cands, weight, cells, cgr_cap=caps["annual_cgr"]), []
    else:
        raise ValueError(f"volume_aware.method {settings.method!r}")
    t_base = time.perf_counter() - t1
    t1 = time.perf_counter()
    top = vp.max_volume(cands, weight, crit, cgr_limit=cgr_threshold())
    t_top = time.perf_counter() - t1
    out = {"method": settings.method, "hub_zone_m": hz, "area_cells": settings.area_cells,
           "caps": caps, "ratios": fixed, "front": front, "seconds": {"base": t_base, "max_volume": t_top}}
    rows = {}
    for name, plan in (("base", base), ("max_volume", top)):
        share = _clean(plan.share, cands.od)
        fig = surrogate_figures(cands, weight, share, cells, population, grid, crit)
        fig.update(status=plan.status, message=plan.message)
        if name == "max_volume":
            fig["planned_volume_factor"] = plan.volume
        out[name] = fig
        rows[name] = plan_rows(paths, cands, dest, share, weight, ratios, settings.key_offset)
        log.info("%s plan: %s", name, {k: v for k, v in fig.items() if k != "message"})
    return out, rows


def mc_figures(ir, sum_ir, groups, estimator: str, weight, duration_s, indicators: dict, population, grid, hub_xy,
               hub_zone_m: float, lengths=None) -> dict:
    """A plan's Monte Carlo figures from its store's grids (annual IR ``ir``, its sum form and
    the replicate groups, by ``estimator``) and per-path ``weight`` and ``duration_s``: annual
    CGR (95 % interval), area (km²) and residents with IR > 1e-6 over the whole grid (He's
    contour) and outside the hub zone (95 % intervals from the replicate groups,
    :func:`uastpr.risk.intervals.contour_se`), its largest volume factor (sum form, populated
    cells outside the hub zone) and the flights' mean length and flight time."""
    var = None if estimator == "track" else cell_variance(groups)
    outside = grid.distance_from_hubs(hub_xy) > hub_zone_m
    km2 = grid.cell_area / 1e6
    out = {"annual_cgr": indicators["annual_cgr"], "annual_cgr_ci95": list(indicators["annual_cgr_ci95"])}
    for suffix, mask in (("", np.ones(ir.shape, bool)), ("_outside_hub", outside)):
        above = (ir > vp.IR_LIMIT) & mask
        val = {"area_km2": float(above.sum() * km2), "residents": float(population[above].sum())}
        se, t = level_se(ir, groups, vp.IR_LIMIT, {"area_km2": np.where(mask, km2, 0.0),
                                                    "residents": np.where(mask, population, 0.0)}, estimator, var)
        for k, v in val.items():
            out[f"{k}{suffix}"] = v
            out[f"{k}{suffix}_ci95"] = interval(v, se[k], t)
    crit = (population > 0) & outside
    out["max_volume_factor"] = vp.fixed_max_volume(sum_ir[crit], indicators["annual_cgr"], cgr_limit=cgr_threshold())
    w, T = np.asarray(weight), np.asarray(duration_s)
    out["n_paths"] = int(w.size)
    out["mean_duration_s"] = float(np.sum(w * T) / np.sum(w))
    if lengths is not None:
        out["mean_length_m"] = float(np.sum(w * np.asarray(lengths, dtype=float)) / np.sum(w))
    return out


def comparison_table(rows: dict, label: str) -> pd.DataFrame:
    """One row per plan (the fixed ratios, then the volume-aware plans) of :func:`mc_figures`,
    each interval as ``<figure>_lo`` and ``<figure>_hi``."""
    table = pd.DataFrame([{"plan": k, **{c: (v if not isinstance(v, list) else None) for c, v in d.items()},
                           **{f"{c}_lo": v[0] for c, v in d.items() if isinstance(v, list)},
                           **{f"{c}_hi": v[1] for c, v in d.items() if isinstance(v, list)}}
                          for k, d in rows.items()]).dropna(axis=1, how="all")
    table.insert(1, "label", label)
    return table


def surrogate_error(rows: dict, surrogate: dict, area_cells: str) -> pd.DataFrame:
    """The surrogate's error: the planner's figures (its candidates' own runs) against the fresh
    runs' Monte Carlo of each plan."""
    key_area = "area_km2_outside_hub" if area_cells == "all" else None
    err = []
    for name in PLANS:
        mc, s = rows[f"volume_aware_{name}"], surrogate[name]
        for ind, sk, mk in (("annual_cgr", "annual_cgr", "annual_cgr"),
                            ("area_km2", "area_km2", key_area),
                            ("residents", "residents", key_area and "residents_outside_hub"),
                            ("max_volume_factor", "max_volume_factor", "max_volume_factor")):
            if mk is None:
                continue
            ci = mc.get(f"{mk}_ci95", [np.nan, np.nan])
            err.append({"plan": name, "indicator": ind, "surrogate": s[sk], "monte_carlo": mc[mk],
                        "mc_ci95_lo": ci[0], "mc_ci95_hi": ci[1],
                        "relative_error": s[sk] / mc[mk] - 1 if mc[mk] else np.nan})
    return pd.DataFrame(err)


def max_volume_rows(rows: dict, surrogate: dict, ratios, packages_per_person: float) -> pd.DataFrame:
    """He's Experiment II question: the largest volume at which the best fixed ratio, the
    volume-aware plan (Monte Carlo) and the volume-aware plan (surrogate) meet both criteria."""
    best = max(ratios, key=lambda r: rows[r]["max_volume_factor"])
    top = surrogate["max_volume"]
    out = []
    for plan, d in ((f"fixed {best}", rows[best]), ("volume_aware_max_volume", rows["volume_aware_max_volume"]),
                    ("volume_aware_max_volume (surrogate)", top)):
        out.append({"plan": plan, "max_volume_factor": d["max_volume_factor"],
                    "packages_per_person_per_year": d["max_volume_factor"] * packages_per_person,
                    "mean_length_m": d.get("mean_length_m"),
                    "mean_duration_s": d["mean_duration_s"], "n_paths": d["n_paths"]})
    return pd.DataFrame(out)
