#!/usr/bin/env python
"""The path estimators (``simulation.path_estimator``: histogram, track) on He Experiment I; prints figures.

    .venv/bin/python tools/bench_path_estimator.py [--results results/delft] [--ratios 0:1 1:0]
        [--runs 50 200] [--seeds 20210526 1 2] [--csv out.csv]

Inputs: the real default's planned paths, OD table, wind table and population raster
(``RESULTS/he2022/plans/paths.gpkg``, ``RESULTS/he2022/demand/od_destinations.parquet``,
``RESULTS/inputs/{wind_120m.parquet,population.tif}``, made by ``snakemake he2022``), read as
they are; the model is that of ``config/config.yaml``.  For each ratio, run count
(``simulation.he_runs_per_second``) and seed, the He simulation of the pipeline
(:func:`uastpr.stages.simulate.simulate_he_paths`) into a temporary store for each estimator (the
same draws: the estimator only scores them), estimated from the stored runs
(:func:`uastpr.stages.simulate.chunk_from_runs`) and reduced by
:func:`uastpr.risk.indicators.compute` as ``reduce_he_variant`` does.  Per row: the area (km²)
and residents with IR > 1e-6, their SE and 95 % interval as indicators.json gives them,
annual CGR and its SE, and the seconds of the simulation and of each estimate.

With several seeds the spread of the estimates over the seeds (independent Monte Carlos) is
printed beside the RMS of the SEs the intervals claim (and of the delete-one-group jackknife's):
the check of the intervals (docs/model.md §6.9).
"""

from __future__ import annotations

import argparse
import copy
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from uastpr.config import load_config_file, validate_config
from uastpr.io import read_raster
from uastpr.risk import indicators as ind
from uastpr.risk import intervals, store
from uastpr.stages.simulate import chunk_from_runs, simulate_he_paths

REPO = Path(__file__).resolve().parents[1]


def estimate(store_path, population, grid, cfg, estimator: str) -> tuple[dict, float]:
    t0 = time.perf_counter()
    root = store.open_store(store_path)
    per_path = {k: root[k][:] for k in ("flight_id", "weight", "duration_s", "n_runs", "planform_m2")}
    runs = {k: root["runs"][k][:] for k in root["runs"]}
    c = copy.deepcopy(cfg)
    c["simulation"]["path_estimator"] = estimator
    res = chunk_from_runs(runs, per_path, population, grid, c)
    ir = -np.expm1(res.log1m_ir)
    table = pd.DataFrame({"weight": res.weight, "cgrf": res.cgrf, "cgrf_var": res.cgrf_var,
                          "duration_s": res.duration_s, "n_runs": res.n_runs, "n_outside": res.n_outside,
                          "cgrfh": res.cgrf / (res.duration_s / 3600.0), "ua_name": "he"})
    for n in range(res.fn.shape[1]):
        table[f"fn_ge_{n + 1}"] = res.fn[:, n]
    out = ind.compute(ir, table, population, grid, cfg["scenario"]["hub_xy"], cfg["demand"]["he"]["service_radius_m"],
                      group_ir=res.group_ir, estimator=estimator)
    t = time.perf_counter() - t0
    # the delete-one-group jackknife of the same statistics, beside the half-samples of the track interval
    G = res.group_ir.shape[0]
    one = intervals.contour_jackknife(res.group_ir, [1e-6], {"area_km2": np.full(ir.shape, grid.cell_area / 1e6),
                                                        "residents": population}, keep=G - 1)[1e-6]
    out["delete_one_se"] = one
    return out, t


def report(path, pop, grid, c, ratio, runs, seed, est, piece, t_sim) -> dict:
    out, t_est = estimate(path, pop, grid, c, est)
    d = out["contours"][0]
    rel = 100 * d["area_km2_se"] / max(d["area_km2"], 1e-12)
    name = f"{est}" + (f" {piece:g} m" if est == "track" else "")
    print(f"{ratio} {runs:g} runs/s seed {seed} {name:14s}: area {d['area_km2']:.4f} km² "
          f"(SE {d['area_km2_se']:.4f}, {rel:.2f} %), residents {d['residents']:.0f} "
          f"(SE {d['residents_se']:.0f}; delete-one {out['delete_one_se']['area_km2']:.4f}, "
          f"{out['delete_one_se']['residents']:.0f}), CGR {out['annual_cgr']:.6g} "
          f"(SE {out['annual_cgr_se']:.2g}); sim {t_sim:.1f} s, estimate {t_est:.1f} s", flush=True)
    return {"ratio": ratio, "runs_per_s": runs, "seed": seed, "estimator": name, "n_runs": out["n_runs"],
            "area_km2": d["area_km2"], "area_se": d["area_km2_se"], "area_ci95": d["area_km2_ci95"],
            "residents": d["residents"], "residents_se": d["residents_se"],
            "area_se_delete_one": out["delete_one_se"]["area_km2"],
            "residents_se_delete_one": out["delete_one_se"]["residents"], "annual_cgr": out["annual_cgr"],
            "annual_cgr_se": out["annual_cgr_se"], "sim_s": t_sim, "estimate_s": t_est}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--results", default=str(REPO / "results" / "delft"))
    ap.add_argument("--config", default=str(REPO / "config" / "config.yaml"))
    ap.add_argument("--ratios", nargs="+", default=["0:1", "1:4", "1:1", "4:1", "1:0"])
    ap.add_argument("--runs", nargs="+", type=float, default=[50.0])
    ap.add_argument("--seeds", nargs="+", type=int, default=None)
    ap.add_argument("--estimators", nargs="+", default=["track", "histogram"])
    ap.add_argument("--csv", default=None)
    ap.add_argument("--pieces", nargs="+", type=float, default=None,
                    help="track_piece_m values to estimate the track runs with (default: the config's)")
    a = ap.parse_args()
    cfg = validate_config(load_config_file(a.config), REPO)
    res = Path(a.results)
    pop, grid, _ = read_raster(res / "inputs" / "population.tif")
    seeds = a.seeds or [cfg["seed"]]
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_path_estimator.") as tmp:
        for ratio in a.ratios:
            for runs in a.runs:
                for seed in seeds:
                    for est in a.estimators:
                        c = copy.deepcopy(cfg)
                        c["seed"], c["simulation"]["he_runs_per_second"] = seed, runs
                        c["simulation"]["path_estimator"] = est
                        path = Path(tmp) / f"{ratio.replace(':', '-')}_{runs:g}_{seed}_{est}.zarr"
                        t0 = time.perf_counter()
                        simulate_he_paths(res / "he2022" / "plans" / "paths.gpkg",
                                          res / "he2022" / "demand" / "od_destinations.parquet",
                                          res / "inputs" / "population.tif", res / "inputs" / "wind_120m.parquet",
                                          ratio, c, path)
                        t_sim = time.perf_counter() - t0
                        for piece in (a.pieces or [cfg["simulation"]["track_piece_m"]]) if est == "track" else [0]:
                            c["simulation"]["track_piece_m"] = piece
                            rows.append(report(path, pop, grid, c, ratio, runs, seed, est, piece, t_sim))
                        shutil.rmtree(path)
    df = pd.DataFrame(rows)
    if a.csv:
        df.to_csv(a.csv, index=False)
    if len(seeds) > 1:
        print("\nspread over seeds against the intervals' SE (RMS over seeds):")
        for (ratio, runs, est), g in df.groupby(["ratio", "runs_per_s", "estimator"], sort=False):
            for k in ("area", "residents"):
                col = "area_km2" if k == "area" else "residents"
                sd = statistics.stdev(g[col])
                se, se1 = (float(np.sqrt(np.mean(g[c] ** 2))) for c in (f"{k}_se", f"{k}_se_delete_one"))
                print(f"  {ratio} {runs:g} runs/s {est:9s} {k:9s}: mean {g[col].mean():.5g}, SD over "
                      f"{len(g)} seeds {sd:.3g} (±{sd / np.sqrt(2 * (len(g) - 1)):.2g}), RMS SE {se:.3g} "
                      f"(SE/SD {se / sd:.2f}; delete-one {se1:.3g}, {se1 / sd:.2f})")


if __name__ == "__main__":
    main()
