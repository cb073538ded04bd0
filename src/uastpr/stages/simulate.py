"""Crash Monte Carlo stage (``workflow/rules/simulate.smk``): one Zarr store per chunk of Blom
flights, per He ratio and per He Experiment III value.

He simulations keep every run's impact (path, cell, energy, footprint) in their store; the
estimators then come from the stored runs by the estimator core (:mod:`uastpr.risk.estimator`,
``simulation.path_estimator``), so failure-rate, fatality-model and shelter variants reuse the
descents of the base simulation (:func:`reuse_he_runs`).  Both take
the runs ``HE_BLOCK_RUNS`` at a time (simulated runs go to files beside the store until it is
written), so a He job's memory does not grow with ``simulation.he_runs_per_second``.
"""

from __future__ import annotations

import dataclasses
import logging
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..inputs.shelter import population_at_risk
from ..inputs.wind import direction_to_uv, to_reference_height
from ..io import parquet_rows, read_bands, read_raster, read_table_rows
from ..physics.profile import build_profiles, build_straight_profiles
from ..physics.ua import UAType
from ..planning.demand import eligible_hours
from ..planning.paths_io import polylines, read_paths
from ..planning.plan import ratio_from_tag
from ..risk import store
from ..risk.estimator import LINE_ARRAYS, RUN_ARRAYS, PathEstimator, failure_times, track_lines
from ..risk.simulate import ChunkResult, ModelParams, crash_runs, mode_row, simulate_chunk, ua_areas, ua_modes
from ..settings import (
    HE_SENSITIVITY_REUSED,
    estimator_model,
    he_ua_type,
    heights,
    model_params,
    sensitivity_config,
    shelter,
    ua_types,
)

log = logging.getLogger(__name__)

#: Runs a He path job simulates, and estimates from, at a time (a longer path takes several
#: blocks): its memory is bounded by this, not by the run count (``uastpr.resources``).
HE_BLOCK_RUNS = 1 << 19
#: The per-run arrays a He simulation stores (group ``runs``), with their dtypes.
HE_RUN_ARRAYS = RUN_ARRAYS


def _model(cfg) -> ModelParams:
    return model_params(cfg, fn_max=cfg["simulation"]["fn_max"])


def read_population_at_risk(population_path, shelter_path, cfg: dict):
    """(persons per cell the estimators take, grid): the population raster, exposed
    (× (1 − P(S)) of ``shelter_path``) when ``model.shelter`` is spatial
    (:func:`uastpr.inputs.shelter.population_at_risk`)."""
    pop, grid, _ = read_raster(population_path)
    return population_at_risk(pop, grid, shelter(cfg["model"]["shelter"]), shelter_path), grid


def chunk_slice(chunk: int, n_flights: int, chunk_size: int) -> slice:
    """The flights of chunk ``chunk``: ``[chunk·size, min((chunk+1)·size, N))``."""
    return slice(chunk * chunk_size, min((chunk + 1) * chunk_size, n_flights))


#: The blocks of flights whose grid sums a Blom chunk keeps apart (``simulate_chunk``'s
#: ``blocks``): fixed, so that a chunk's grids are the same bits whatever the threads the job gets
#: (``snakemake --cores 1``, a cluster's ``--set-threads``); a job uses at most this many threads.
#: Its two cell tables are in the memory model of the rule (:mod:`uastpr.resources`).
BLOM_CHUNK_BLOCKS = 2


def simulate_blom_chunk(inputs, outputs, *, cfg: dict, chunk, threads: int = 1) -> ChunkResult:
    """Simulate chunk ``chunk`` of the Blom flights (straight paths) into a Zarr store
    (``outputs["store"]``), its flights summed in :data:`BLOM_CHUNK_BLOCKS` blocks on up to as many
    of the job's ``threads``."""
    from .._numba import set_threads

    threads = set_threads(min(threads, BLOM_CHUNK_BLOCKS))
    chunk = int(chunk)
    sl = chunk_slice(chunk, parquet_rows(inputs["flights"]), cfg["simulation"]["chunk_size_flights"])
    f = read_table_rows(inputs["flights"], sl)
    f = f[f["served"]]
    pop, grid = read_population_at_risk(inputs["population"], inputs.get("shelter"), cfg)
    layers = layer = None
    if inputs.get("periods"):  # the time-of-day target: each flight meets its period's population
        layers, _, names = read_bands(inputs["periods"], grid.crs)
        log.info("chunk %d: the populations of the periods %s (%s persons)", chunk, names,
                 ", ".join(f"{a.sum():.0f}" for a in layers))
        for j in range(len(layers)):  # in place: one copy of the periods' grids in memory
            layers[j] = population_at_risk(layers[j], grid, shelter(cfg["model"]["shelter"]), inputs.get("shelter"))
        layer = f["period"].to_numpy(dtype=np.int64)
    ua = ua_types(cfg)
    t = f["ua_type"].to_numpy()
    # each flight from its hub (demand tables of several hubs; an older table: the scenario's hub)
    hub = f[["hub_x_m", "hub_y_m"]].to_numpy() if "hub_x_m" in f.columns else cfg["scenario"]["hub_xy"]
    prof = build_straight_profiles(hub, f["dest_x_m"].to_numpy(), f["dest_y_m"].to_numpy(),
                                   f["payload_kg"].to_numpy(), ua, heights(cfg["profile"]), t)
    frontal, planform = ua_areas(ua, t)
    log.info("chunk %d: flights %d..%d (%d served), %d blocks on %d threads, %s estimator", chunk, sl.start,
             sl.stop - 1, len(f), BLOM_CHUNK_BLOCKS, threads, cfg["simulation"]["estimator"])
    res = simulate_chunk(prof, f["flight_id"].to_numpy(), np.ones(len(f)), frontal, planform, pop, grid, _model(cfg),
                         cfg["seed"], wind_u=f["wind_u120_ms"].to_numpy(), wind_v=f["wind_v120_ms"].to_numpy(),
                         threads=threads, blocks=BLOM_CHUNK_BLOCKS, estimator=cfg["simulation"]["estimator"],
                         modes=ua_modes(ua, t), pop_layers=layers, pop_layer=layer)
    log.info("chunk %d: %d runs in %.1f s (%.2f M runs/s)", chunk, res.runs_done, res.seconds,
             res.runs_done / max(res.seconds, 1e-9) / 1e6)
    store.write_chunk(res, outputs["store"], grid, extra={"ua_type": t.astype(np.int8)},
                      attrs={"chunk": chunk, "threads": threads, "blocks": BLOM_CHUNK_BLOCKS, "kind": "blom2021",
                             "estimator": cfg["simulation"]["estimator"]})
    return res


def simulate_he_paths(paths_gpkg, od_path, population_path, wind_path, ratio: str, cfg: dict, out_path,
                      shelter_path=None) -> ChunkResult:
    """Simulate every He OD path of one ratio (each run draws its wind hour) into a Zarr store,
    keeping every run's impact (one thread); ``shelter_path``: the P(S) raster of a spatial
    ``model.shelter``."""
    paths = read_paths(paths_gpkg, ratio)
    od = pd.read_parquet(od_path).set_index("od_id").loc[paths["dest_id"]]
    hours = he_wind_hours(pd.read_parquet(wind_path), cfg["wind"])
    pop, grid = read_population_at_risk(population_path, shelter_path, cfg)
    he = cfg["demand"]["he"]
    k, ua = he_ua_type(cfg)
    lines = polylines(paths)
    n = len(lines)
    prof = build_profiles(lines, np.full(n, he["payload_kg"]), ua, heights(cfg["profile"]))
    ids = paths["dest_id"].to_numpy()
    per_path = {"flight_id": ids, "weight": od["flights_per_year"].to_numpy(dtype=float),
                "planform_m2": np.full(n, ua.planform_area_m2),
                "ua_type": np.full(n, k, dtype=np.int8)}
    return simulate_paths([(prof, i, ua) for i in range(n)], per_path, pop, grid, hours, cfg, out_path,
                          {"ratio": ratio, "kind": "he2022"})


def simulate_paths(flown, per_path: dict, pop, grid, hours, cfg: dict, out_path, attrs: dict) -> ChunkResult:
    """Simulate shared paths (each run draws its wind hour from ``hours``) into a Zarr store,
    keeping every run's impact (one thread): He's OD paths and the operator's routes.

    ``flown``: per path ``(profiles, index, ua)`` (its nominal profile is ``profiles``'
    flight ``index``; ``ua`` its UA type); ``per_path``: ``flight_id``, ``weight``,
    ``planform_m2``, ``ua_type``; ``simulation.he_runs_per_second`` runs per second of each
    path's duration; ``attrs`` go to the store.
    """
    params = dataclasses.replace(_model(cfg), runs_per_second=cfg["simulation"]["he_runs_per_second"],
                                 runs_per_flight=None)
    start = time.perf_counter()
    T = np.array([float(prof.duration[i]) for prof, i, _ in flown])
    K = params.n_runs(T)
    per_path = {**per_path, "duration_s": T, "n_runs": K}
    est = run_estimator(per_path, pop, grid, cfg)
    # every run's impact, by the kernel's own per-flight code, HE_BLOCK_RUNS runs at a time (a long
    # path in several blocks), into files beside the store and into the estimators, so that memory
    # does not grow with the run count; the estimators come from the stored runs, so that
    # failure-rate and fatality-model sweeps reuse the descents
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".{out_path.name}.runs.", dir=out_path.parent) as tmp:
        files = {name: _RunFile(Path(tmp) / name, dtype) for name, dtype in HE_RUN_ARRAYS.items()}
        for p, ((prof, i, ua), fid) in enumerate(zip(flown, per_path["flight_id"])):
            for k0 in range(0, int(K[p]), HE_BLOCK_RUNS):
                block = path_runs(prof, i, int(fid), ua, pop, grid, params, cfg["seed"], hours, k0,
                                  min(HE_BLOCK_RUNS, int(K[p]) - k0))
                block["run_path"] = np.full(block["run_cell"].size, p, dtype=np.int32)
                for name, f in files.items():
                    f.append(block[name])
                est.add_stored(block)
        res = chunk_result(est.result(), per_path)
        res.seconds = time.perf_counter() - start
        log.info("%s: %d paths, %d runs in %.1f s", attrs, len(flown), res.runs_done, res.seconds)
        store.write_chunk(res, out_path, grid, extra={k: per_path[k] for k in ("ua_type", "planform_m2")},
                          attrs={**attrs, **est.store_attrs()}, runs=files)
    return res


def path_runs(prof, index: int, flight_id: int, ua: UAType, population, grid, params: ModelParams, seed: int, hours,
              first_run: int, n_runs: int) -> dict:
    """Runs ``first_run … first_run + n_runs − 1`` of one path (flight ``index`` of ``prof``, UA
    type ``ua``, an hour of ``hours`` drawn per run) as a He store keeps them: the arrays of
    :data:`uastpr.risk.estimator.RUN_ARRAYS` but ``run_path``.  The kernel's own per-flight code
    (:func:`uastpr.risk.simulate.crash_runs`), then the footprints (:func:`uastpr.risk.estimator.track_lines`)
    from the runs' failure times."""
    r = crash_runs(prof, index, int(flight_id), ua.frontal_area_m2, ua.planform_area_m2, population, grid,
                   params, seed, wind_hours_uv=hours, n_runs=n_runs, first_run=first_run, modes=mode_row(ua))
    t = failure_times(seed, [int(flight_id)], [float(prof.duration[index])], [len(r)], [first_run])
    lines = track_lines(prof, index, t, r["x_m"].to_numpy(), r["y_m"].to_numpy())
    return {"run_cell": r["cell"].to_numpy(), "run_energy_j": r["energy_j"].to_numpy(),
            "run_area_factor": r["area_factor"].to_numpy(), **dict(zip(LINE_ARRAYS, lines))}


def he_wind_hours(wind: pd.DataFrame, wind_cfg: dict) -> np.ndarray:
    """(u, v) at 120 m (m/s, grid axes) of the hours a He run may draw (at or below the cut-off),
    from the measured speed and the grid direction (``dd_grid_deg``, :func:`uastpr.inputs.wind.rotate_to_grid`)
    of the wind table with ``wind_cfg``'s shear exponent.

    The same exponent then converts the record to 120 m and shapes the descent's wind profile,
    so a ``wind.shear_exponent`` variant changes both; with the exponent the table was built
    with, the hours equal the table's ``u120_ms``, ``v120_ms`` exactly.
    """
    return he_wind_rows(wind, wind_cfg)[1]


def he_wind_rows(wind: pd.DataFrame, wind_cfg: dict) -> tuple[np.ndarray, np.ndarray]:
    """The rows of the wind table that a He run may draw, and their (u, v) of :func:`he_wind_hours`
    (a run's draw picks its hour among these, in this order)."""
    s120 = to_reference_height(wind["speed10_ms"].to_numpy(), wind_cfg["measurement_height_m"],
                               wind_cfg["shear_exponent"])
    u, v = direction_to_uv(s120, wind["dd_grid_deg"].to_numpy())
    table = pd.DataFrame({"speed120_ms": s120, "u120_ms": u, "v120_ms": v,
                          "above_cutoff": s120 > wind_cfg["cutoff_speed_ms"]})
    rows = eligible_hours(table, None)
    return rows, table[["u120_ms", "v120_ms"]].to_numpy()[rows]


def run_estimator(per_path: dict, population, grid, cfg: dict, populations=None) -> PathEstimator:
    """The estimator core (:class:`uastpr.risk.estimator.PathEstimator`, ``simulation.path_estimator``)
    for the paths of ``per_path`` with the model of ``cfg``; runs are then added block by block.
    ``populations``: the periods' populations of the time of day (``docs/model.md`` §14)."""
    return PathEstimator(len(per_path["flight_id"]), per_path["duration_s"], per_path["n_runs"], per_path["weight"],
                         per_path["planform_m2"], population, grid,
                         **estimator_model(cfg), fn_max=cfg["simulation"]["fn_max"],
                         flight_id=per_path["flight_id"], seed=cfg["seed"],
                         estimator=cfg["simulation"]["path_estimator"], piece_m=cfg["simulation"]["track_piece_m"],
                         nav_sigma_h_m=cfg["model"]["nav_sigma_h_m"], populations=populations)


def chunk_result(result: dict, per_path: dict) -> ChunkResult:
    """The :class:`ChunkResult` of :meth:`uastpr.risk.estimator.PathEstimator.result` (every run added)
    for the paths of ``per_path``; the time of day's per-period arrays are left to the caller."""
    return ChunkResult(flight_id=per_path["flight_id"], weight=per_path["weight"], duration_s=per_path["duration_s"],
                       n_runs=per_path["n_runs"], runs_done=int(np.sum(per_path["n_runs"])), seconds=0.0,
                       **{k: v for k, v in result.items() if not k.endswith("_by_layer")})


def chunk_from_runs(per_run: dict, per_path: dict, population, grid, cfg: dict) -> ChunkResult:
    """A :class:`ChunkResult` from stored runs (:mod:`uastpr.risk.reuse`) with the model of ``cfg``."""
    est = run_estimator(per_path, population, grid, cfg)
    est.add_stored(per_run)
    return chunk_result(est.result(), per_path)


def reuse_runs(base_store, population_path, cfg: dict, out_path, attrs: dict, shelter_path=None) -> None:
    """A chunk store for ``cfg`` from a He simulation's stored runs (``cfg`` may differ from the
    base only in the keys of :data:`uastpr.risk.reuse.REUSABLE_MODEL_KEYS`: nothing else is applied),
    read ``HE_BLOCK_RUNS`` runs at a time.  The runs store impact cells: the population is
    read here, exposed with ``shelter_path`` when ``cfg``'s ``model.shelter`` is spatial (a
    constant variant of a spatial base takes its constant everywhere)."""
    root = store.open_store(base_store)
    pop, grid = read_population_at_risk(population_path, shelter_path, cfg)
    per_path = {k: root[k][:] for k in ("flight_id", "weight", "duration_s", "n_runs", "planform_m2", "ua_type")}
    est = run_estimator(per_path, pop, grid, cfg)
    runs = {k: root["runs"][k] for k in HE_RUN_ARRAYS if k in root["runs"]}  # older stores: no area factor
    total = runs["run_path"].shape[0]
    for lo in range(0, total, HE_BLOCK_RUNS):
        est.add_stored(runs, lo, lo + HE_BLOCK_RUNS)
    res = chunk_result(est.result(), per_path)
    store.write_chunk(res, out_path, grid, extra={k: per_path[k] for k in ("ua_type", "planform_m2")},
                      attrs={"kind": "he2022-reused", "base": str(base_store), **est.store_attrs(), **attrs})
    log.info("%s from %d stored runs: annual CGR %.4g", attrs, res.runs_done, float(np.sum(res.weight * res.cgrf)))


class _RunFile:
    """A per-run array kept in a raw file while a He simulation runs: appended block by block,
    read back by slices (``len``, ``dtype``, ``[lo:hi]``, what :func:`uastpr.risk.store.write_chunk`
    needs to copy it into the store a chunk at a time)."""

    def __init__(self, path: Path, dtype):
        self.path, self.dtype, self.n = Path(path), np.dtype(dtype), 0
        self.path.write_bytes(b"")

    def append(self, a: np.ndarray) -> None:
        a = np.ascontiguousarray(a, dtype=self.dtype)
        with open(self.path, "ab") as fh:
            fh.write(a.tobytes())
        self.n += a.size

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, sl: slice) -> np.ndarray:
        lo, hi, _ = sl.indices(self.n)
        return np.fromfile(self.path, dtype=self.dtype, count=max(hi - lo, 0), offset=lo * self.dtype.itemsize)


def simulate_he_ratio(inputs, outputs, *, cfg: dict, ratio: str) -> None:
    """The He simulation of one risk-weight ratio (wildcard ``ratio`` is its tag, "1-4")."""
    simulate_he_paths(inputs["paths"], inputs["od"], inputs["population"], inputs["wind"], ratio_from_tag(ratio),
                      cfg, outputs["store"], inputs.get("shelter"))


def simulate_he_sensitivity(inputs, outputs, *, cfg: dict, ratio: str, param: str, value) -> None:
    """He Experiment III: the paths of ``ratio`` re-simulated with one descent parameter changed."""
    simulate_he_paths(inputs["paths"], inputs["od"], inputs["population"], inputs["wind"], ratio,
                      sensitivity_config(cfg, param, float(value)), outputs["store"], inputs.get("shelter"))


def reuse_he_runs(inputs, outputs, *, cfg: dict, param: str, value) -> None:
    """He Experiment III: a failure-rate or fatality-model value, from the base simulation's runs."""
    if param not in HE_SENSITIVITY_REUSED:
        raise ValueError(f"'{param}' cannot reuse stored runs; it must be re-simulated")
    reuse_runs(inputs["base"], inputs["population"], sensitivity_config(cfg, param, float(value)), outputs["store"],
               {param: float(value)}, inputs.get("shelter"))
