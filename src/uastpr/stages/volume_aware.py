"""Volume-aware planning stage (``workflow/rules/volume_aware.smk``, target ``volume_aware``):
the plan from the ratio sweep's stored runs, its independent crash Monte Carlo, and the
comparison with the fixed ratios (``docs/model.md`` §9.2).

A plan is a GeoPackage in the layout of :mod:`uastpr.planning.paths_io` (``ratio`` = ``volume_aware``),
one row per (OD pair, candidate) that carries flights, with ``candidate`` (the ratio whose path
it is), ``share`` of the OD pair's flights, ``flights_per_year`` and ``flight_id``: the key of
its random draws, ``dest_id + key_offset · (1 + slot)`` with ``slot`` the candidate's ratio in
``plan.ratios``; with the default offset (1e9) its runs are fresh draws, independent of the runs
the planner was fitted to (those keyed by ``dest_id``).
"""

from __future__ import annotations

import json
import logging
import time

import geopandas as gpd
import numpy as np
import pandas as pd

from ..io import atomic_path, read_json, read_raster, write_csv
from ..physics.profile import build_profiles
from ..planning import volume_plan as vp
from ..planning.demand import he_ua_type
from ..planning.paths_io import polylines, read_paths, write_paths_gpkg
from ..risk import store
from ..risk.indicators import cell_variance, cgr_threshold, interval, level_se
from .simulate import chunk_from_runs, he_wind_hours, read_population_at_risk, simulate_paths

log = logging.getLogger(__name__)

#: The ``ratio`` value of a volume-aware plan's rows.
PLAN_RATIO = "volume_aware"
#: The two plans of the stage: at the base volume, and at the largest volume the criteria allow.
PLANS = ("base", "max_volume")


def _stores(inputs, ratios) -> dict:
    stores = inputs["stores"]
    stores = [stores] if isinstance(stores, str) else list(stores)
    if len(stores) != len(ratios):
        raise ValueError(f"{len(stores)} ratio stores for {len(ratios)} ratios")
    return dict(zip(ratios, stores))


def _ratio_lengths(paths: gpd.GeoDataFrame, stores: dict) -> dict:
    """Per ratio, its paths' lengths (m) in store order (the stores' ``flight_id`` = ``dest_id``)."""
    out = {}
    for r, s in stores.items():
        fid = store.open_store(s)["flight_id"][:]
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


def _search(cands, weight, cells, grid, population, settings, caps: dict, start: str, ratios):
    """The least-area plan under the caps: a cap-constrained search from ``start``, and from every
    ratio a price sweep (no caps), the feasible result of least area polished under the caps.
    Returns the plan and the sweep's results (the surrogate's area–CGR front)."""
    res = population.ravel()[cells]
    km2 = grid.cell_area / 1e6
    kw = {"residents": res, "steps": settings["share_steps"], "max_sweeps": settings["max_sweeps"]}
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
    for price in settings["cgr_prices"]:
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


def read_candidate_paths(paths) -> gpd.GeoDataFrame:
    """The paths of one GeoPackage, or of several (the ratio sweep's and the extra ratios') in one frame."""
    files = [paths] if isinstance(paths, (str, bytes)) or not hasattr(paths, "__iter__") else list(paths)
    frames = [read_paths(f) for f in files]
    return gpd.GeoDataFrame(pd.concat(frames, ignore_index=True), crs=frames[0].crs)


def plan_volume_aware(inputs, outputs, *, cfg: dict, ratios, hub_xy, settings: dict) -> dict:
    """The volume-aware plans from the candidates' stores (``ratios``: the ratio of each store,
    the ratio sweep's then the extra ones): at the base volume (least area above 1e-6 under the
    CGR and residents caps of ``settings``) and at the largest volume factor that meets both
    criteria (:func:`uastpr.planning.volume_plan.max_volume`); their GeoPackages and the surrogate's
    figures (JSON)."""
    t0 = time.perf_counter()
    stores = _stores(inputs, ratios)
    pop, grid, _ = read_raster(inputs["population"])
    paths = read_candidate_paths(inputs["paths"])
    cands, weight, dest, _ = vp.candidates_from_stores(stores, grid, cfg["model"], _ratio_lengths(paths, stores))
    hz = float(settings["hub_zone_m"])
    cells = area_cells(pop, grid, hub_xy, hz, settings["area_cells"])
    crit = vp.constrained_cells(pop, grid, hub_xy, hz)
    fixed = {r: surrogate_figures(cands, weight, (cands.name == r).astype(float), cells, pop, grid, crit)
             for r in ratios}
    for name in ("cgr_cap_ratio", "residents_cap_ratio", "start_ratio"):
        if settings[name] is not None and settings[name] not in ratios:
            raise ValueError(f"volume_aware.{name} {settings[name]!r} is not one of plan.ratios {list(ratios)}")
    caps = {"annual_cgr": fixed[settings["cgr_cap_ratio"]]["annual_cgr"] if settings["cgr_cap_ratio"] else
            cgr_threshold(),
            "residents": fixed[settings["residents_cap_ratio"]]["residents"] if settings["residents_cap_ratio"] else
            np.inf}
    log.info("%d candidates for %d OD pairs, %d cells scored, %d criterion cells (%.1f s)", cands.od.size,
             cands.n_od, cells.size, crit.size, time.perf_counter() - t0)
    t1 = time.perf_counter()
    if settings["method"] == "area_search":
        base, front = _search(cands, weight, cells, grid, pop, settings, caps, settings["start_ratio"], ratios)
    elif settings["method"] == "reweighted_l1":
        base, front = vp.plan_volume_aware(cands, weight, cells, cgr_cap=caps["annual_cgr"]), []
    else:
        raise ValueError(f"volume_aware.method {settings['method']!r}")
    t_base = time.perf_counter() - t1
    t1 = time.perf_counter()
    top = vp.max_volume(cands, weight, crit, cgr_limit=cgr_threshold())
    t_top = time.perf_counter() - t1
    out = {"method": settings["method"], "hub_zone_m": hz, "area_cells": settings["area_cells"],
           "caps": caps, "ratios": fixed, "front": front, "seconds": {"base": t_base, "max_volume": t_top}}
    for name, plan in (("base", base), ("max_volume", top)):
        share = _clean(plan.share, cands.od)
        fig = surrogate_figures(cands, weight, share, cells, pop, grid, crit)
        fig.update(status=plan.status, message=plan.message)
        if name == "max_volume":
            fig["planned_volume_factor"] = plan.volume
        out[name] = fig
        gdf = plan_rows(paths, cands, dest, share, weight, ratios, settings["key_offset"])
        with atomic_path(outputs[name]) as tmp:
            write_paths_gpkg(gdf, tmp)
        log.info("%s plan: %s", name, {k: v for k, v in fig.items() if k != "message"})
    with atomic_path(outputs["surrogate"]) as tmp:
        with open(tmp, "w") as fh:
            json.dump(out, fh, indent=2, default=float)
    return out


def simulate_volume_aware(inputs, outputs, *, cfg: dict, plan: str) -> None:
    """The crash Monte Carlo of a volume-aware plan (``plan``: base or max_volume): every (OD
    pair, candidate) row flown with its flights a year as weight and its ``flight_id`` as key."""
    paths = read_paths(inputs["plan"], PLAN_RATIO).sort_values("flight_id")
    hours = he_wind_hours(pd.read_parquet(inputs["wind"]), cfg["wind"])
    pop, grid = read_population_at_risk(inputs["population"], inputs.get("shelter"), cfg)
    he = cfg["demand"]["he"]
    k, ua = he_ua_type(cfg)
    n = len(paths)
    prof = build_profiles(polylines(paths), np.full(n, he["payload_kg"]), ua, cfg["profile"])
    per_path = {"flight_id": paths["flight_id"].to_numpy(dtype=np.int64),
                "weight": paths["flights_per_year"].to_numpy(dtype=float),
                "planform_m2": np.full(n, ua["planform_area_m2"]),
                "ua_type": np.full(n, k, dtype=np.int8)}
    simulate_paths([(prof, i, ua) for i in range(n)], per_path, pop, grid, hours, cfg, outputs["store"],
                   {"ratio": PLAN_RATIO, "plan": plan, "kind": "he2022"})


def store_grids(path, population, grid, cfg: dict):
    """A He store's annual IR (product form), its sum form and replicate grids: the store's own,
    or (an older store without them) re-estimated from its stored runs (``population``: the
    persons at risk, :func:`uastpr.stages.simulate.read_population_at_risk`)."""
    root = store.open_store(path)
    if "group_ir" in root:
        return -np.expm1(root["log1m_ir"][:]), root["sum_ir"][:], root["group_ir"][:]
    per_path = {k: root[k][:] for k in ("flight_id", "weight", "duration_s", "n_runs", "planform_m2")}
    runs = {k: root["runs"][k][:] for k in root["runs"]}
    attrs = dict(root.attrs)
    res = chunk_from_runs(runs, per_path, population, grid, {**cfg, "simulation": {
        **cfg["simulation"], "path_estimator": attrs.get("estimator", "histogram"),
        "track_piece_m": float(attrs.get("track_piece_m", cfg["simulation"]["track_piece_m"]))}})
    return -np.expm1(res.log1m_ir), res.sum_ir, res.group_ir


def mc_figures(path, indicators: dict, population, grid, cfg: dict, hub_xy, hub_zone_m: float,
               lengths=None, at_risk=None) -> dict:
    """A plan's Monte Carlo figures: annual CGR (95 % interval), area (km²) and residents with
    IR > 1e-6 over the whole grid (He's contour) and outside the hub zone (95 % intervals from
    the replicate groups, :func:`uastpr.risk.indicators.contour_se`), its largest volume factor (sum
    form, populated cells outside the hub zone) and the flights' mean length and flight time."""
    ir, sum_ir, groups = store_grids(path, at_risk if at_risk is not None else population, grid, cfg)
    root = store.open_store(path)
    estimator = dict(root.attrs).get("estimator", "histogram")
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
    w, T = root["weight"][:], root["duration_s"][:]
    out["n_paths"] = int(w.size)
    out["mean_duration_s"] = float(np.sum(w * T) / np.sum(w))
    if lengths is not None:
        out["mean_length_m"] = float(np.sum(w * np.asarray(lengths, dtype=float)) / np.sum(w))
    return out


def summarize_volume_aware(inputs, outputs, *, cfg: dict, ratios, hub_xy, settings: dict,
                           packages_per_person: float, label: str) -> dict:
    """The volume-aware plan against the fixed ratios by Monte Carlo: the table (CSV), the
    surrogate's error (CSV), He's Experiment II question (CSV), the figure of annual CGR
    versus area and residents with IR > 1e-6, and (output ``paths_map``) the plan's paths
    beside the ratios' (He Fig 5)."""
    pop, grid, _ = read_raster(inputs["population"])
    at_risk, _ = read_population_at_risk(inputs["population"], inputs.get("shelter"), cfg)
    hz = float(settings["hub_zone_m"])
    sur = read_json(inputs["surrogate"])
    paths = read_paths(inputs["paths"])
    stores = _stores({"stores": inputs["ratio_stores"]}, ratios)
    lengths = _ratio_lengths(paths, stores)
    inds = inputs["ratio_indicators"]
    inds = [inds] if isinstance(inds, str) else list(inds)
    rows = {}
    for r, ind in zip(ratios, inds):
        rows[r] = mc_figures(stores[r], read_json(ind), pop, grid, cfg, hub_xy, hz, lengths[r], at_risk)
    for name in PLANS:
        plan = read_paths(inputs[f"{name}_plan"], PLAN_RATIO).sort_values("flight_id")
        ind = read_json(inputs[f"{name}_indicators"])
        rows[f"volume_aware_{name}"] = mc_figures(inputs[f"{name}_store"], ind, pop, grid, cfg, hub_xy, hz,
                                                  plan["length_m"].to_numpy(), at_risk)
    table = pd.DataFrame([{"plan": k, **{c: (v if not isinstance(v, list) else None) for c, v in d.items()},
                           **{f"{c}_lo": v[0] for c, v in d.items() if isinstance(v, list)},
                           **{f"{c}_hi": v[1] for c, v in d.items() if isinstance(v, list)}}
                          for k, d in rows.items()]).dropna(axis=1, how="all")
    table.insert(1, "label", label)
    write_csv(table, outputs["table"])
    # the surrogate's error: the planner's figures (its candidates' own runs) against fresh runs
    key_area = "area_km2_outside_hub" if settings["area_cells"] == "all" else None
    err = []
    for name in PLANS:
        mc, s = rows[f"volume_aware_{name}"], sur[name]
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
    write_csv(pd.DataFrame(err), outputs["surrogate_error"])
    # He's Experiment II: the largest volume at which a fixed ratio / the volume-aware plan meets both
    best = max(ratios, key=lambda r: rows[r]["max_volume_factor"])
    vol = []
    for plan, d in ((f"fixed {best}", rows[best]), ("volume_aware_max_volume", rows["volume_aware_max_volume"])):
        vol.append({"plan": plan, "max_volume_factor": d["max_volume_factor"],
                    "packages_per_person_per_year": d["max_volume_factor"] * packages_per_person,
                    "mean_length_m": d.get("mean_length_m"), "mean_duration_s": d["mean_duration_s"],
                    "n_paths": d["n_paths"]})
    top = sur["max_volume"]
    vol.append({"plan": "volume_aware_max_volume (surrogate)", "max_volume_factor": top["max_volume_factor"],
                "packages_per_person_per_year": top["max_volume_factor"] * packages_per_person,
                "mean_length_m": top["mean_length_m"], "mean_duration_s": top["mean_duration_s"],
                "n_paths": top["n_paths"]})
    write_csv(pd.DataFrame(vol), outputs["volume"])
    tradeoff_figure(rows, ratios, outputs["figure"], label, hz)
    if "paths_map" in outputs:  # the plan's paths beside the ratios' (He Fig 5)
        from ..outputs.figures import paths_by_ratio

        lines = {r: polylines(paths[paths["ratio"] == r].sort_values("dest_id")) for r in ratios}
        lines["volume-aware plan"] = polylines(read_paths(inputs["base_plan"], PLAN_RATIO).sort_values("flight_id"))
        paths_by_ratio(pop, grid, lines, hub_xy, outputs["paths_map"], label=label)
    log.info("\n%s", table.to_string(index=False))
    return rows


def tradeoff_figure(rows: dict, ratios, path, label: str, hub_zone_m: float) -> None:
    """Annual CGR versus area and residents with IR > 1e-6 (95 % intervals on both axes): the
    fixed ratios and the volume-aware plan at the base volume, the target box dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    plans = [*ratios, "volume_aware_base"]
    for ax, key, xl in ((axes[0], "area_km2", "area with IR > 1e-6 (km²)"),
                        (axes[1], "residents", "residents with IR > 1e-6")):
        for p in plans:
            d = rows[p]
            x, (xlo, xhi) = d[key], d[f"{key}_ci95"]
            y, (ylo, yhi) = d["annual_cgr"], d["annual_cgr_ci95"]
            va = p.startswith("volume_aware")
            ax.errorbar([x], [y], xerr=[[x - xlo], [xhi - x]], yerr=[[y - ylo], [yhi - y]], fmt="*" if va else "o",
                        ms=12 if va else 6, color="C3" if va else "C0", capsize=3)
            ax.annotate("volume-aware" if va else p, (x, y), textcoords="offset points", xytext=(6, -12 if va else 4),
                        fontsize=8)
        if "0:1" in rows and "1:1" in rows:
            ax.axvline(rows["0:1"][key], ls="--", lw=0.8, color="grey")
            ax.axhline(rows["1:1"]["annual_cgr"], ls="--", lw=0.8, color="grey")
        ax.set_xlabel(xl)
        ax.set_ylabel("annual CGR (fatalities / year)")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{label}\nvolume-aware plan vs fixed ratios, Monte Carlo, IR > 1e-6 over the whole grid "
                 "(target: left of the 0:1 line, at or below the 1:1 line)", fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
