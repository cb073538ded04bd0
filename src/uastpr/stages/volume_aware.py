"""Volume-aware planning stage (``workflow/rules/volume_aware.smk``, target ``volume_aware``):
the plan from the ratio sweep's stored runs, its independent crash Monte Carlo, and the
comparison with the fixed ratios (``docs/model.md`` §9.2).  The study is
:mod:`uastpr.studies.volume_aware`; these functions read its inputs and write its outputs.
"""

from __future__ import annotations

import json
import logging

import numpy as np
import pandas as pd

from ..io import atomic_path, read_json, read_raster, write_csv
from ..physics.profile import build_profiles
from ..planning import volume_plan as vp
from ..planning.paths_io import polylines, read_paths, write_paths_gpkg
from ..risk import store
from ..risk.estimator import store_estimator
from ..settings import estimator_model, he_ua_type, heights, volume_aware
from ..studies import volume_aware as study
from ..studies.volume_aware import PLAN_RATIO, PLANS
from .simulate import chunk_from_runs, he_wind_hours, read_population_at_risk, simulate_paths

log = logging.getLogger(__name__)


def _stores(inputs, ratios) -> dict:
    stores = inputs["stores"]
    stores = [stores] if isinstance(stores, str) else list(stores)
    if len(stores) != len(ratios):
        raise ValueError(f"{len(stores)} ratio stores for {len(ratios)} ratios")
    return dict(zip(ratios, stores))


def _ratio_lengths(paths, stores: dict) -> dict:
    return study.ratio_lengths(paths, {r: store.open_store(s)["flight_id"][:] for r, s in stores.items()})


def read_candidate_paths(paths):
    """The paths of one GeoPackage, or of several (the ratio sweep's and the extra ratios') in one frame."""
    import geopandas as gpd

    files = [paths] if isinstance(paths, (str, bytes)) or not hasattr(paths, "__iter__") else list(paths)
    frames = [read_paths(f) for f in files]
    return gpd.GeoDataFrame(pd.concat(frames, ignore_index=True), crs=frames[0].crs)


def plan_volume_aware(inputs, outputs, *, cfg: dict, ratios, hub_xy, settings: dict) -> dict:
    """The volume-aware plans from the candidates' stores (``ratios``: the ratio of each store,
    the ratio sweep's then the extra ones; :func:`uastpr.studies.volume_aware.volume_aware_plans`):
    their GeoPackages and the surrogate's figures (JSON)."""
    stores = _stores(inputs, ratios)
    pop, grid, _ = read_raster(inputs["population"])
    paths = read_candidate_paths(inputs["paths"])
    lengths = _ratio_lengths(paths, stores)
    cands, weight, dest, _ = vp.candidates_from_stores(stores, grid, estimator_model(cfg), lengths)
    out, rows = study.volume_aware_plans(cands, weight, dest, paths, pop, grid, hub_xy,
                                         volume_aware(settings), ratios)
    for name, gdf in rows.items():
        with atomic_path(outputs[name]) as tmp:
            write_paths_gpkg(gdf, tmp)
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
    prof = build_profiles(polylines(paths), np.full(n, he["payload_kg"]), ua, heights(cfg["profile"]))
    per_path = {"flight_id": paths["flight_id"].to_numpy(dtype=np.int64),
                "weight": paths["flights_per_year"].to_numpy(dtype=float),
                "planform_m2": np.full(n, ua.planform_area_m2),
                "ua_type": np.full(n, k, dtype=np.int8)}
    simulate_paths([(prof, i, ua) for i in range(n)], per_path, pop, grid, hours, cfg, outputs["store"],
                   {"ratio": PLAN_RATIO, "plan": plan, "kind": "he2022"})


def store_grids(path, population, grid, cfg: dict):
    """A He store's annual IR (product form), its sum form and replicate grids: the store's own,
    or (an older store without them) re-estimated from its stored runs (``population``: the
    persons at risk, :func:`uastpr.stages.simulate.read_population_at_risk`)."""
    return _grids(store.open_store(path), population, grid, cfg)


def _grids(root, population, grid, cfg: dict):
    """:func:`store_grids` of a store already open (and so verified) as ``root``."""
    if "group_ir" in root:
        return -np.expm1(root["log1m_ir"][:]), root["sum_ir"][:], root["group_ir"][:]
    per_path = {k: root[k][:] for k in ("flight_id", "weight", "duration_s", "n_runs", "planform_m2")}
    runs = {k: root["runs"][k][:] for k in root["runs"]}
    made = store_estimator(root.attrs, seed=cfg["seed"])
    res = chunk_from_runs(runs, per_path, population, grid, {
        **cfg, "seed": made["seed"], "model": {**cfg["model"], "nav_sigma_h_m": made["nav_sigma_h_m"]},
        "simulation": {**cfg["simulation"], "path_estimator": made["estimator"], "track_piece_m": made["piece_m"]}})
    return -np.expm1(res.log1m_ir), res.sum_ir, res.group_ir


def mc_figures(path, indicators: dict, population, grid, cfg: dict, hub_xy, hub_zone_m: float,
               lengths=None, at_risk=None) -> dict:
    """A plan's Monte Carlo figures from its store (:func:`uastpr.studies.volume_aware.mc_figures`),
    the store opened, and so verified, once."""
    root = store.open_store(path)
    ir, sum_ir, groups = _grids(root, at_risk if at_risk is not None else population, grid, cfg)
    return study.mc_figures(ir, sum_ir, groups, dict(root.attrs).get("estimator", "histogram"), root["weight"][:],
                            root["duration_s"][:], indicators, population, grid, hub_xy, hub_zone_m, lengths)


def summarize_volume_aware(inputs, outputs, *, cfg: dict, ratios, hub_xy, settings: dict,
                           packages_per_person: float, label: str) -> dict:
    """The volume-aware plan against the fixed ratios by Monte Carlo: the table (CSV), the
    surrogate's error (CSV), He's Experiment II question (CSV), the figure of annual CGR
    versus area and residents with IR > 1e-6, and (output ``paths_map``) the plan's paths
    beside the ratios' (He Fig 5)."""
    pop, grid, _ = read_raster(inputs["population"])
    at_risk, _ = read_population_at_risk(inputs["population"], inputs.get("shelter"), cfg)
    va = volume_aware(settings)
    hz = va.hub_zone_m
    sur = read_json(inputs["surrogate"])
    paths = read_paths(inputs["paths"])
    stores = _stores({"stores": inputs["ratio_stores"]}, ratios)
    lengths = _ratio_lengths(paths, stores)
    inds = inputs["ratio_indicators"]
    inds = [inds] if isinstance(inds, str) else list(inds)
    rows = {r: mc_figures(stores[r], read_json(ind), pop, grid, cfg, hub_xy, hz, lengths[r], at_risk)
            for r, ind in zip(ratios, inds)}
    for name in PLANS:
        plan = read_paths(inputs[f"{name}_plan"], PLAN_RATIO).sort_values("flight_id")
        rows[f"volume_aware_{name}"] = mc_figures(inputs[f"{name}_store"], read_json(inputs[f"{name}_indicators"]),
                                                  pop, grid, cfg, hub_xy, hz, plan["length_m"].to_numpy(), at_risk)
    table = study.comparison_table(rows, label)
    write_csv(table, outputs["table"])
    write_csv(study.surrogate_error(rows, sur, va.area_cells), outputs["surrogate_error"])
    write_csv(study.max_volume_rows(rows, sur, ratios, packages_per_person), outputs["volume"])
    from ..outputs.figures_risk import volume_aware_tradeoff

    volume_aware_tradeoff(rows, ratios, outputs["figure"], label)
    if "paths_map" in outputs:  # the plan's paths beside the ratios' (He Fig 5)
        from ..outputs.figures import paths_by_ratio

        lines = {r: polylines(paths[paths["ratio"] == r].sort_values("dest_id")) for r in ratios}
        lines["volume-aware plan"] = polylines(read_paths(inputs["base_plan"], PLAN_RATIO).sort_values("flight_id"))
        paths_by_ratio(pop, grid, lines, hub_xy, outputs["paths_map"], label=label)
    log.info("\n%s", table.to_string(index=False))
    return rows
