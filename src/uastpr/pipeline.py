"""Config-level steps of the simulation stages, called by the workflow's scripts.

Each function takes plain config dicts and paths, so it can be called from a test without
Snakemake.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time

import numpy as np
import pandas as pd

from . import indicators as ind
from . import store
from .demand import eligible_hours
from .io import atomic_path, read_raster, write_json, write_raster
from .profile import build_profiles, build_straight_profiles
from .simulate import ModelParams, crash_runs, simulate_chunk

log = logging.getLogger(__name__)


def n_chunks(n_flights: int, chunk_size: int) -> int:
    return max(1, math.ceil(n_flights / chunk_size))


def chunk_slice(chunk: int, n_flights: int, chunk_size: int) -> slice:
    return slice(chunk * chunk_size, min((chunk + 1) * chunk_size, n_flights))


def _model(cfg) -> ModelParams:
    return ModelParams.from_config(cfg, fn_max=cfg["simulation"]["fn_max"])


def _ua_arrays(ua_types, ua_index):
    frontal = np.array([u["frontal_area_m2"] for u in ua_types])[ua_index]
    planform = np.array([u["planform_area_m2"] for u in ua_types])[ua_index]
    return frontal, planform


def simulate_blom_chunk(flights_path, population_path, chunk: int, cfg: dict, out_path, threads: int = 1):
    """Simulate chunk ``chunk`` of the Blom flights (straight paths) into a Zarr store."""
    flights = pd.read_parquet(flights_path)
    sl = chunk_slice(chunk, len(flights), cfg["simulation"]["chunk_size_flights"])
    f = flights.iloc[sl]
    f = f[f["served"]]
    pop, grid, _ = read_raster(population_path)
    ua = cfg["ua_types"]
    t = f["ua_type"].to_numpy()
    prof = build_straight_profiles(cfg["scenario"]["hub_xy"], f["dest_x_m"].to_numpy(), f["dest_y_m"].to_numpy(),
                                   f["payload_kg"].to_numpy(), ua, cfg["profile"], t)
    frontal, planform = _ua_arrays(ua, t)
    log.info("chunk %d: flights %d..%d (%d served), %d threads", chunk, sl.start, sl.stop - 1, len(f), threads)
    res = simulate_chunk(prof, f["flight_id"].to_numpy(), np.ones(len(f)), frontal, planform, pop, grid, _model(cfg),
                         cfg["seed"], wind_u=f["wind_u120_ms"].to_numpy(), wind_v=f["wind_v120_ms"].to_numpy(),
                         threads=threads)
    log.info("chunk %d: %d runs in %.1f s (%.2f M runs/s)", chunk, res.runs_done, res.seconds,
             res.runs_done / max(res.seconds, 1e-9) / 1e6)
    store.write_chunk(res, out_path, grid, extra={"ua_type": t.astype(np.int8)},
                      attrs={"chunk": chunk, "threads": threads, "kind": "blom2021"})
    return res


def simulate_he_paths(paths_gpkg, od_path, population_path, wind_path, ratio: str, cfg: dict, out_path):
    """Simulate every He OD path of one ratio (runs draw their wind hour) into a Zarr store (one thread)."""
    import geopandas as gpd

    paths = gpd.read_file(paths_gpkg)
    paths = paths[paths["ratio"] == ratio].sort_values("dest_id")
    if paths.empty:
        raise ValueError(f"{paths_gpkg}: no paths for ratio {ratio}")
    od = pd.read_parquet(od_path).set_index("od_id").loc[paths["dest_id"]]
    wind = pd.read_parquet(wind_path)
    hours = wind[["u120_ms", "v120_ms"]].to_numpy()[eligible_hours(wind, None)]
    pop, grid, _ = read_raster(population_path)
    he = cfg["demand"]["he"]
    names = [u["name"] for u in cfg["ua_types"]]
    ua = cfg["ua_types"][names.index(he["ua_type"])]
    polylines = [np.asarray(g.coords)[:, :2] for g in paths.geometry]
    n = len(polylines)
    prof = build_profiles(polylines, np.full(n, he["payload_kg"]), ua, cfg["profile"])
    params = dataclasses.replace(_model(cfg), runs_per_second=cfg["simulation"]["he_runs_per_second"],
                                 runs_per_flight=None)
    ids = paths["dest_id"].to_numpy()
    start = time.perf_counter()
    # every run's impact, by the kernel's own per-flight code; the estimators then come from
    # the stored runs, so that failure-rate and fatality-model sweeps reuse the descents
    runs = [crash_runs(prof, i, fid, ua["frontal_area_m2"], ua["planform_area_m2"], pop, grid, params, cfg["seed"],
                       wind_hours_uv=hours) for i, fid in enumerate(ids)]
    per_run = {"run_path": np.concatenate([np.full(len(r), i, dtype=np.int32) for i, r in enumerate(runs)]),
               "run_cell": np.concatenate([r["cell"].to_numpy() for r in runs]),
               "run_energy_j": np.concatenate([r["energy_j"].to_numpy() for r in runs])}
    T = np.asarray(prof.duration, dtype=float)
    per_path = {"flight_id": ids, "weight": od["flights_per_year"].to_numpy(dtype=float), "duration_s": T,
                "n_runs": params.n_runs(T), "planform_m2": np.full(n, ua["planform_area_m2"]),
                "ua_type": np.full(n, names.index(he["ua_type"]), dtype=np.int8)}
    res = _chunk_from_runs(per_run, per_path, pop, grid, cfg)
    res.seconds = time.perf_counter() - start
    log.info("ratio %s: %d paths, %d runs in %.1f s", ratio, n, res.runs_done, res.seconds)
    store.write_chunk(res, out_path, grid, extra={k: per_path[k] for k in ("ua_type", "planform_m2")},
                      attrs={"ratio": ratio, "kind": "he2022"}, runs=per_run)
    return res


def _chunk_from_runs(per_run: dict, per_path: dict, population, grid, cfg: dict):
    """A :class:`ChunkResult` from stored runs (``uastpr.reuse``) with the model of ``cfg``."""
    from .reuse import REUSABLE_MODEL_KEYS, estimate_from_runs
    from .simulate import ChunkResult

    est = estimate_from_runs(per_run["run_path"], per_run["run_cell"], per_run["run_energy_j"],
                             len(per_path["flight_id"]), per_path["duration_s"], per_path["n_runs"],
                             per_path["weight"], per_path["planform_m2"], population, grid,
                             **{k: cfg["model"][k] for k in REUSABLE_MODEL_KEYS}, fn_max=cfg["simulation"]["fn_max"])
    return ChunkResult(flight_id=per_path["flight_id"], weight=per_path["weight"], duration_s=per_path["duration_s"],
                       n_runs=per_path["n_runs"], runs_done=int(np.sum(per_path["n_runs"])), seconds=0.0, **est)


def reduce_and_report(chunk_paths, population_path, cfg: dict, service_radius_m: float, out: dict) -> dict:
    """Reduce chunk stores to the IR raster/dataset and per-flight table; compute indicators and contours.

    Streams the chunks: memory holds the grids and one chunk, whatever the number of flights.

    ``out`` maps ``ir_tif``, ``ir_zarr``, ``table``, ``indicators``, ``contours`` to paths.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    pop, grid, _ = read_raster(population_path)
    names = [u["name"] for u in cfg["ua_types"]]
    label = cfg["scenario"]["label"]
    log_sum = np.zeros(grid.shape)
    sum_ir = np.zeros(grid.shape)
    sums = ind.FlightSums()
    totals = {"runs_done": 0, "kernel_seconds": 0.0}
    # chunk by chunk: grids summed, per-flight rows appended to the Parquet file (one row group
    # a chunk) and to the running sums of the indicators, so memory does not grow with N
    with atomic_path(out["table"]) as tmp:
        writer = None
        try:
            for log1m, lin, table, attrs in store.iter_chunks(chunk_paths, grid):
                log_sum += log1m
                sum_ir += lin
                table["ua_name"] = pd.Categorical.from_codes(table["ua_type"].to_numpy(), categories=names)
                table["cgrfh"] = table["cgrf"] / (table["duration_s"] / 3600.0)
                sums.add(table)
                if writer is None:
                    schema = pa.Schema.from_pandas(table, preserve_index=False)
                    writer = pq.ParquetWriter(tmp, schema)
                writer.write_table(pa.Table.from_pandas(table, schema=schema, preserve_index=False))
                totals["runs_done"] += int(attrs["runs_done"])
                totals["kernel_seconds"] += float(attrs["seconds"])
        finally:
            if writer is not None:
                writer.close()
    ir = -np.expm1(log_sum)
    meta = {"label": label, "seed": cfg["seed"], "runs": totals["runs_done"]}
    write_raster(out["ir_tif"], ir, grid, units="1/year", description="annual individual risk",
                 tags={"label": label, "seed": cfg["seed"]})
    store.write_ir_dataset(ir, sum_ir, grid, out["ir_zarr"], meta)
    result = ind.compute(ir, sums, pop, grid, cfg["scenario"]["hub_xy"], service_radius_m, label)
    log.info("%d runs in %.1f s of kernel time over all chunks", totals["runs_done"], totals["kernel_seconds"])
    share = result["runs_outside_raster_share"]
    if share > 1e-3:
        log.warning("%.3f %% of crash runs landed outside the population raster (counted as no population)",
                    100 * share)
    write_json(result, out["indicators"])
    gdf = ind.contour_polygons(ir, pop, grid)
    with atomic_path(out["contours"]) as tmp:
        gdf.to_file(tmp, layer="ir_contours", driver="GPKG", engine="pyogrio")
    log.info("annual CGR %.4g (95%% CI %.4g-%.4g), %.1fx the threshold; IR max %.3g at %s; CGRfh mean %.3g",
             result["annual_cgr"], *result["annual_cgr_ci95"], result["annual_cgr_ratio_to_threshold"],
             result["ir_max"], result["ir_max_xy"], result["cgrfh_mean"])
    return result


#: He Experiment III parameters that re-simulate descents, and those that reuse stored runs.
RESIMULATE = ("cd_mean", "frontal_area_m2", "wind_speed_factor")
REUSE = ("failure_rate_per_h", "fatality_a_j", "fatality_b")


def sensitivity_config(cfg: dict, param: str, value: float) -> dict:
    """A copy of ``cfg`` with one He Experiment III parameter changed."""
    import copy

    out = copy.deepcopy(cfg)
    if param == "frontal_area_m2":
        name = out["demand"]["he"]["ua_type"]
        for u in out["ua_types"]:
            if u["name"] == name:
                u["frontal_area_m2"] = float(value)
    elif param in RESIMULATE or param in REUSE:
        out["model"][param] = float(value)
    else:
        raise ValueError(f"unknown He Experiment III parameter '{param}'; expected one of {RESIMULATE + REUSE}")
    return out


def reuse_runs(base_store, population_path, cfg: dict, out_path, attrs: dict) -> None:
    """A chunk store for ``cfg`` from a He simulation's stored runs (``cfg`` may differ from the
    base only in failure rate, fatality model and shelter probability: nothing else is applied)."""
    root = store.open_store(base_store)
    pop, grid, _ = read_raster(population_path)
    per_run = {k: root["runs"][k][:] for k in ("run_path", "run_cell", "run_energy_j")}
    per_path = {k: root[k][:] for k in ("flight_id", "weight", "duration_s", "n_runs", "planform_m2", "ua_type")}
    res = _chunk_from_runs(per_run, per_path, pop, grid, cfg)
    store.write_chunk(res, out_path, grid, extra={k: per_path[k] for k in ("ua_type", "planform_m2")},
                      attrs={"kind": "he2022-reused", "base": str(base_store), **attrs})
    log.info("%s from %d stored runs: annual CGR %.4g", attrs, res.runs_done, float(np.sum(res.weight * res.cgrf)))


def reuse_he_runs(base_store, population_path, cfg: dict, param: str, value: float, out_path):
    """A chunk store for a failure-rate or fatality-model variant, from the base simulation's runs."""
    if param not in REUSE:
        raise ValueError(f"'{param}' cannot reuse stored runs; it must be re-simulated")
    reuse_runs(base_store, population_path, sensitivity_config(cfg, param, value), out_path, {param: value})


def experiment_point(cfg: dict, values: dict, inputs, out_path, *, reuse: bool, ratio: str) -> None:
    """One variant of a user experiment (:mod:`uastpr.experiment`): from the base He simulation's
    stored runs when ``reuse``, else by simulating the He paths of ``ratio`` with ``cfg``."""
    attrs = {k: float(v) for k, v in values.items()}
    if reuse:
        reuse_runs(inputs["base"], inputs["population"], cfg, out_path, attrs)
    else:
        simulate_he_paths(inputs["paths"], inputs["od"], inputs["population"], inputs["wind"], ratio, cfg, out_path)
