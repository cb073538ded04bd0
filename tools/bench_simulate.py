#!/usr/bin/env python
"""Benchmark of the whole crash kernel (draws, descent, fatality, binning, FN); prints figures.

    .venv/bin/python tools/bench_simulate.py [n_flights] [repeats]

Builds the synthetic default city and a Blom demand sample in memory, then times
``simulate_chunk`` with 1 and 2 threads (median of ``repeats`` after a warm-up call); with
``NUMBA_NUM_THREADS=1`` only with 1 thread.  Besides the wall-clock rates it prints the runs per
CPU-second of the process (``time.process_time``, all its threads), which a machine shared
with other jobs disturbs less (the grid is 1,400 × 1,400 cells of 5 m, real Delft's is
1,600 × 1,800), and the load average before and after.
"""

from __future__ import annotations

import os
import statistics
import sys
import time

import numba
import numpy as np

from uastpr.config import validate_config
from uastpr.inputs.census import rasterize_population
from uastpr.inputs.synthetic import synthetic_city, synthetic_wind
from uastpr.inputs.wind import calm_table
from uastpr.physics.profile import build_straight_profiles
from uastpr.planning.demand import sample_blom_flights
from uastpr.risk.simulate import simulate_chunk, ua_areas
from uastpr.settings import grid as settings_grid
from uastpr.settings import heights, model_params, ua_types


def blom_inputs(n: int):
    """The synthetic default city (population raster), its wind record at 120 m and a Blom
    demand sample of ``n`` flights, built in memory: ``(cfg, grid, population, flights, wind)``."""
    cfg = validate_config({})
    sc = cfg["scenario"]
    gdf = synthetic_city(sc["hub_xy"], sc["extent"], seed=1, radius_m=2500, residents_in_radius=120838,
                         square_side_m=6600, residents_in_square=130000)
    gdf["population"] = gdf["aantal_inwoners"].astype(float)
    grid = settings_grid(sc)
    pop = rasterize_population(gdf, grid)
    rows = synthetic_wind(seed=1, **cfg["wind"]["synthetic"])
    speed = rows["fh"] / 10 * 12 ** 0.27
    wind, _ = calm_table()
    wind = wind.iloc[np.zeros(len(speed), dtype=int)].reset_index(drop=True)
    ang = np.deg2rad(rows["dd"].astype(float))
    wind["u120_ms"], wind["v120_ms"], wind["speed120_ms"] = -speed * np.sin(ang), -speed * np.cos(ang), speed
    wind["above_cutoff"] = speed > 10
    f = sample_blom_flights(pop, grid, sc["hub_xy"], 2500, n, (0.1, 2.2), ua_types(cfg), wind, 10, 1)
    return cfg, grid, pop, f, wind


def blom_profiles(cfg: dict, flights):
    """The straight profiles of a Blom demand sample and the frontal and planform areas of its
    flights' UA types: ``(profiles, frontal, planform)``."""
    t = flights["ua_type"].to_numpy()
    prof = build_straight_profiles(cfg["scenario"]["hub_xy"], flights["dest_x_m"].to_numpy(),
                                   flights["dest_y_m"].to_numpy(), flights["payload_kg"].to_numpy(),
                                   ua_types(cfg), heights(cfg["profile"]), t)
    return (prof, *ua_areas(ua_types(cfg), t))


def main(n: int = 20000, repeats: int = 5) -> None:
    cfg, grid, pop, f, _ = blom_inputs(n)
    prof, frontal, planform = blom_profiles(cfg, f)
    params = model_params(cfg)
    print(f"{n} Blom flights, {numba.config.NUMBA_NUM_THREADS} cores available, load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
        numba.set_num_threads(threads)
        times, cpu = [], []
        for r in range(repeats + 1):
            t0, c0 = time.perf_counter(), time.process_time()
            res = simulate_chunk(prof, f["flight_id"].to_numpy(), np.ones(n), frontal, planform, pop, grid, params,
                                 1, wind_u=f["wind_u120_ms"].to_numpy(), wind_v=f["wind_v120_ms"].to_numpy(),
                                 threads=threads, progress_batches=1)
            if r:
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
        med = statistics.median(times)
        rate = res.runs_done / med / 1e6
        print(f"threads {threads}: {res.runs_done:,} runs, median {med:.3f} s: {rate:.2f} M runs/s "
              f"= {rate / threads:.2f} M runs/s per core (runs {min(times):.3f}-{max(times):.3f} s); "
              f"{res.runs_done / statistics.median(cpu) / 1e6:.2f} M runs per CPU-second (median)")
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
