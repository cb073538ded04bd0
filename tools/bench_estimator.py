#!/usr/bin/env python
"""The histogram and smoothed estimators (``simulation.estimator``) on the same runs; prints figures.

    .venv/bin/python tools/bench_estimator.py [--results results/delft] [--flights N] [--rate-flights N]

Inputs: the real default's Blom demand and population raster (``RESULTS/blom2021/demand/
flights.parquet``, ``RESULTS/inputs/population.tif``, from ``config/config.yaml``), read as they
are; the model is that of ``config/config.yaml``.  ``--flights`` takes the first N served
flights (all by default: the real default, ~335 M runs per estimator).

1. Cost per run: ``simulate_chunk`` on the first ``--rate-flights`` flights with each estimator,
   in the same call, median of 3 after a warm-up, with ``--threads`` threads.
2. Both estimators over the flights, chunk by chunk (the pipeline's ``chunk_size_flights``):
   ``indicators.compute`` on each (its intervals), then, per indicator, the variance of each
   estimator and their ratio at equal runs:

   - annual CGR and mean CGRfh: from the per-flight Monte Carlo variances (given the demand);
   - IR max: the delete-one-group jackknife;
   - contour area and resident shares: the spread of the statistic over independent replicates
     made of the replicate groups (docs/model.md §6.6): the 10 groups (10 replicates at 1/10
     of the runs) and the 5 pairs of groups (5 replicates at 1/5), each replicate's IR
     ``−expm1(−(G/k)·Σ S_g)``.  The groups are independent whatever the estimator, so this
     spread checks the contour intervals of §6.6 (for the smoothed estimator, those of its
     correlated cells);
   - the FN points: the same sums in both (the smoothed estimator scores FN as the histogram).

   Runs needed for the same interval width, relative to the histogram: (σ_smoothed/σ_hist)^(1/β)
   with σ ∝ runs^(−β); β = 1/2 (the variance ∝ 1/runs of a linear statistic) and β measured
   from the 1/10- and 1/5-run replicates are both printed.
3. With ``--reference`` (an indicators.json of converged shares, e.g. a histogram run at many
   more runs): each estimator's error against it, at the full run count and as the RMS error of
   the 1/10- and 1/5-run replicates; the noise bias of the area above a level shows there.
4. The per-cell variance ratio in each contour's band (cells within a factor 2 of the level).

``--runs-per-second`` runs the same flights with fewer runs (the real default is 1); ``--save``
keeps each estimator's grids so that a rerun only recomputes the statistics.  The figures of
docs/model.md §6.7 come from ``--runs-per-second 0.1`` and ``0.25 --reference`` the lead's
histogram run at 1 run/s, and ``--cost-only``.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd

from uastpr.config import load_config_file, validate_config
from uastpr.io import read_raster
from uastpr.physics.profile import build_straight_profiles
from uastpr.risk import indicators as ind
from uastpr.risk import intervals
from uastpr.risk.simulate import ESTIMATORS, N_GROUPS, simulate_chunk, ua_areas
from uastpr.settings import heights, model_params, ua_types

STATS = ("area_share", "residents_share")


def _profiles(cfg, f):
    t = f["ua_type"].to_numpy()
    prof = build_straight_profiles(cfg["scenario"]["hub_xy"], f["dest_x_m"].to_numpy(), f["dest_y_m"].to_numpy(),
                                   f["payload_kg"].to_numpy(), ua_types(cfg), heights(cfg["profile"]), t)
    return (prof, *ua_areas(ua_types(cfg), t))


def run(cfg, f, pop, grid, params, estimator, threads):
    prof, frontal, planform = _profiles(cfg, f)
    return simulate_chunk(prof, f["flight_id"].to_numpy(), np.ones(len(f)), frontal, planform, pop, grid, params,
                          cfg["seed"], wind_u=f["wind_u120_ms"].to_numpy(), wind_v=f["wind_v120_ms"].to_numpy(),
                          threads=threads, progress_batches=1, estimator=estimator)


def table(res) -> pd.DataFrame:
    cols = {k: getattr(res, k) for k in ("flight_id", "weight", "duration_s", "p_crash", "n_runs", "n_outside",
                                         "sum_pf", "cgrf", "cgrf_var")}
    for n in range(res.fn.shape[1]):
        cols[f"fn_ge_{n + 1}"] = res.fn[:, n]
    return pd.DataFrame(cols)


def cost(cfg, f, pop, grid, params, threads, repeats=3):
    times = {e: [] for e in ESTIMATORS}
    for r in range(repeats + 1):
        for e in ESTIMATORS:
            res = run(cfg, f, pop, grid, params, e, threads)
            if r:
                times[e].append(res.seconds)
    return {e: res.runs_done / statistics.median(t) / 1e6 for e, t in times.items()}, res.runs_done


_SUMS_FIELDS = ("n", "w", "cgr", "var", "fh", "fh_var", "hours", "fh_max", "w_above", "runs", "outside")


def _sums_to(sums: ind.FlightSums) -> np.ndarray:
    """The scalar running sums of ``sums`` and its spreads and FN sums, flattened (for --save)."""
    return np.array([*(getattr(sums, k) for k in _SUMS_FIELDS), *sums.spread["cgrf"], *sums.spread["cgrfh"],
                     len(sums.fn_log), *sums.fn_log, *sums.fn_lin], dtype=float)


def _sums_from(z) -> ind.FlightSums:
    t = z["table"]
    s = ind.FlightSums()
    for i, k in enumerate(_SUMS_FIELDS):
        setattr(s, k, int(t[i]) if k in ("n", "runs", "outside") else float(t[i]))
    i = len(_SUMS_FIELDS)
    s.spread["cgrf"] = (int(t[i]), t[i + 1], t[i + 2])
    s.spread["cgrfh"] = (int(t[i + 3]), t[i + 4], t[i + 5])
    m = int(t[i + 6])
    s.fn_log, s.fn_lin = t[i + 7:i + 7 + m], t[i + 7 + m:i + 7 + 2 * m]
    return s


def shares(ir, pop, in_area, residents_area):
    out = []
    for level in ind.CONTOUR_LEVELS:
        m = (ir > level) & in_area
        out.append([m.sum() / in_area.sum(), pop[m].sum() / residents_area])
    return np.array(out)  # (levels, 2)


def replicate_stats(group_ir, pop, in_area, residents_area, k):
    """Contour shares of the G/k independent replicates made of k groups each: (reps, levels, 2)."""
    G = group_ir.shape[0]
    reps = []
    for r in range(G // k):
        s = group_ir[r * k:(r + 1) * k].sum(axis=0) * (G / k)
        reps.append(shares(-np.expm1(-s), pop, in_area, residents_area))
    return np.array(reps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--results", default="results/delft")
    ap.add_argument("--config", default="config/config.yaml")
    ap.add_argument("--flights", type=int, default=None)
    ap.add_argument("--rate-flights", type=int, default=20000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs-per-second", type=float, default=None,
                    help="model.runs_per_second instead of the config's (1: the real default)")
    ap.add_argument("--skip-cost", action="store_true", help="skip the cost-per-run measurement")
    ap.add_argument("--cost-only", action="store_true", help="only the cost-per-run measurement")
    ap.add_argument("--save", default=None, help="folder for each estimator's grids (npz), reused by a rerun")
    ap.add_argument("--reference", default=None,
                    help="an indicators.json of converged contour shares: print each estimator's error against it")
    a = ap.parse_args()
    cfg = validate_config(load_config_file(a.config))
    numba.set_num_threads(a.threads)
    res_dir = Path(a.results)
    pop, grid, _ = read_raster(res_dir / "inputs/population.tif")
    flights = pd.read_parquet(res_dir / "blom2021/demand/flights.parquet")
    flights = flights[flights["served"]].reset_index(drop=True)
    if a.flights:
        flights = flights.iloc[:a.flights]
    params = model_params(cfg, fn_max=cfg["simulation"]["fn_max"])
    if a.runs_per_second is not None:
        params = dataclasses.replace(params, runs_per_second=a.runs_per_second)
    print(f"runs_per_second {params.runs_per_second:g}")
    print(f"{len(flights):,} served flights of {res_dir}, grid {grid.nrows}x{grid.ncols} cells of "
          f"{grid.cell:g} m, sigma_H {params.nav_sigma_h_m} m, {a.threads} threads")

    if not a.skip_cost:
        rates, nr = cost(cfg, flights.iloc[:a.rate_flights], pop, grid, params, a.threads)
        print(f"cost per run ({a.rate_flights:,} flights, {nr:,} runs, median of 3, same call): " + ", ".join(
            f"{e} {r:.3f} M runs/s ({1 / r:.3f} us/run)" for e, r in rates.items())
              + f"; smoothed/histogram time per run {rates['histogram'] / rates['smoothed']:.2f}", flush=True)
    if a.cost_only:
        return

    step = cfg["simulation"]["chunk_size_flights"]
    hub, radius = cfg["scenario"]["hub_xy"], cfg["scenario"]["service_radius_m"]
    in_area = grid.distance_from(*hub) <= radius
    residents_area = float(pop[in_area].sum())
    # the contour intervals of each estimator as the reduction computes them (docs/model.md §6.6)
    sigma = {"histogram": 0.0, "smoothed": cfg["model"]["nav_sigma_h_m"]}
    out = {}
    for e in ESTIMATORS:
        t0 = time.perf_counter()
        saved = Path(a.save) / f"{e}_rps{params.runs_per_second:g}_n{len(flights)}.npz" if a.save else None
        if saved is not None and saved.exists():
            z = np.load(saved)
            out[e] = {"ir": z["ir"], "var_cell": intervals.cell_variance(z["group_ir"]), "fn_sum": z["fn_sum"],
                      "result": ind.compute(z["ir"], _sums_from(z), pop, grid, hub, radius, group_ir=z["group_ir"],
                                            demand_sampled=True, smoothing_sigma_m=sigma[e]),
                      "rep1": replicate_stats(z["group_ir"], pop, in_area, residents_area, 1),
                      "rep2": replicate_stats(z["group_ir"], pop, in_area, residents_area, 2)}
            print(f"{e}: read {saved}")
            continue
        log_sum = np.zeros(grid.shape)
        group_ir = np.zeros((N_GROUPS, *grid.shape))
        sums = ind.FlightSums()
        fn_sum = None
        for lo in range(0, len(flights), step):
            r = run(cfg, flights.iloc[lo:lo + step], pop, grid, params, e, a.threads)
            log_sum += r.log1m_ir
            group_ir += r.group_ir
            sums.add(table(r))
            fn_sum = r.fn.sum(axis=0) if fn_sum is None else fn_sum + r.fn.sum(axis=0)
            print(f"  {e}: flights {lo:,}.. done, {sums.runs:,} runs, {time.perf_counter() - t0:.0f} s", flush=True)
            del r
        ir = -np.expm1(log_sum)
        if saved is not None:
            saved.parent.mkdir(parents=True, exist_ok=True)
            np.savez(saved, ir=ir, group_ir=group_ir, fn_sum=fn_sum, table=_sums_to(sums))
        result = ind.compute(ir, sums, pop, grid, hub, radius, group_ir=group_ir, demand_sampled=True,
                             smoothing_sigma_m=sigma[e])
        var_cell = intervals.cell_variance(group_ir)
        out[e] = {"result": result, "ir": ir, "var_cell": var_cell, "fn_sum": fn_sum,
                  "rep1": replicate_stats(group_ir, pop, in_area, residents_area, 1),
                  "rep2": replicate_stats(group_ir, pop, in_area, residents_area, 2)}
        del group_ir
        print(f"{e}: {sums.runs:,} runs in {time.perf_counter() - t0:.0f} s")

    h, s = out["histogram"], out["smoothed"]
    print("\nindicator                         histogram (95% CI)                    smoothed (95% CI)"
          "                     var ratio hist/smooth")
    for key, se_key in (("annual_cgr", "annual_cgr_se_given_demand"), ("cgrfh_mean", "cgrfh_mean_se_given_demand"),
                        ("ir_max", "ir_max_se")):
        vh, vs = h["result"][se_key], s["result"][se_key]
        print(f"{key:32s}  {h['result'][key]:.6g} +- {1.96 * vh:.3g}          {s['result'][key]:.6g} +- "
              f"{1.96 * vs:.3g}          {(vh / vs) ** 2 if vs > 0 else float('nan'):.3f}")
    print(f"FN sums identical in both: {bool(np.array_equal(h['fn_sum'], s['fn_sum']))} (variance ratio 1)")
    print("\ncontour shares: full-run value (the 95% CI of docs/model.md §6.6), and SD over replicates at 1/10 and "
          "1/5 of the runs; 'se/sd' is the CI's SE over the SD the 1/5-run replicates give at all runs (sd2/sqrt 5)")
    for li, level in enumerate(ind.CONTOUR_LEVELS):
        for si, stat in enumerate(STATS):
            row = []
            for o in out.values():
                d = o["result"]["contours"][li]
                sd1 = o["rep1"][:, li, si].std(ddof=1)
                sd2 = o["rep2"][:, li, si].std(ddof=1)
                beta = np.log(sd1 / sd2) / np.log(2.0) if sd1 > 1e-12 and sd2 > 1e-12 else float("nan")
                row.append((d[stat], d[f"{stat}_ci95"], sd1, sd2, o["rep1"][:, li, si].mean(), beta,
                            o["rep2"][:, li, si].mean()))
            (vh, cih, h1, h2, mh, bh, mh2), (vs, cis, s1, s2, ms, bs, ms2) = row
            r1 = (h1 / s1) ** 2 if s1 > 1e-12 else float("nan")
            r2 = (h2 / s2) ** 2 if s2 > 1e-12 else float("nan")
            beta = np.nanmean([bh, bs]) if np.isfinite([bh, bs]).any() else float("nan")
            print(f"IR>{level:g} {stat:16s} hist {vh:.5f} [{cih[0]:.5f}, {cih[1]:.5f}] sd1 {h1:.2e} "
                  f"sd2 {h2:.2e} mean1 {mh:.5f} mean2 {mh2:.5f} | smooth {vs:.5f} [{cis[0]:.5f}, {cis[1]:.5f}] "
                  f"sd1 {s1:.2e} sd2 {s2:.2e} mean1 {ms:.5f} mean2 {ms2:.5f} | var ratio 1/10: {r1:.2f}, "
                  f"1/5: {r2:.2f}; beta hist {bh:.2f} smooth {bs:.2f}; "
                  f"runs needed smooth/hist: beta=1/2 {1 / r1:.3f}, beta={beta:.2f} "
                  f"{(1 / r1) ** (0.5 / beta) if beta > 0 else float('nan'):.3f}; se/sd hist "
                  f"{(cih[1] - cih[0]) / 3.92 / (h2 / 5 ** 0.5) if h2 > 0 else float('nan'):.2f} smooth "
                  f"{(cis[1] - cis[0]) / 3.92 / (s2 / 5 ** 0.5) if s2 > 0 else float('nan'):.2f}")
    if a.reference:
        import json

        ref = json.loads(Path(a.reference).read_text())["contours"]
        print(f"\nerror against the converged shares of {a.reference}: full run, and the RMS error of the "
              "replicates at 1/10 and 1/5 of the runs")
        for li, level in enumerate(ind.CONTOUR_LEVELS):
            for si, stat in enumerate(STATS):
                r = ref[li][stat]
                parts = []
                for e, o in out.items():
                    d = o["result"]["contours"][li]
                    rms1 = np.sqrt(np.mean((o["rep1"][:, li, si] - r) ** 2))
                    rms2 = np.sqrt(np.mean((o["rep2"][:, li, si] - r) ** 2))
                    inside = d[f"{stat}_ci95"][0] <= r <= d[f"{stat}_ci95"][1]
                    parts.append(f"{e} {d[stat] - r:+.2e} (ref inside CI: {inside}) rms 1/10 {rms1:.2e} "
                                 f"1/5 {rms2:.2e}")
                print(f"IR>{level:g} {stat:16s} ref {r:.5f}: " + "; ".join(parts))
    print("\nper-cell variance ratio hist/smooth in each contour's band (IR within a factor 2 of the level):")
    for level in ind.CONTOUR_LEVELS:
        band = (h["ir"] > level / 2) & (h["ir"] < level * 2) & in_area & (s["var_cell"] > 0)
        ratio = h["var_cell"][band].sum() / s["var_cell"][band].sum()
        print(f"IR>{level:g}: {band.sum():,} cells, sum of cell variances hist/smooth {ratio:.2f}, "
              f"median cell ratio {np.median(h['var_cell'][band] / s['var_cell'][band]):.2f}")


if __name__ == "__main__":
    main()
