"""Benchmark Step 0 at the Blom scale: sample 1,582,985 flights and build their profiles.

Run: ``.venv/bin/python tools/bench_demand.py [--repeat 3]``.  Builds a synthetic
1400 x 1400 raster of 5 m cells (a Delft-sized 7 km square made of lognormal-weighted
Gaussian neighbourhoods, scaled to 120,838 residents within 2.5 km of the hub) and a
synthetic Weibull wind year, then prints the median wall time of each step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from uastpr.physics.grid import Grid
from uastpr.physics.profile import build_straight_profiles
from uastpr.physics.ua import FlightHeights, UAType
from uastpr.planning.demand import residents_within, sample_blom_flights

GRID = Grid(81000.0, 443000.0, 88000.0, 450000.0, 5.0)
HUB = (84500.0, 446500.0)
RADIUS_M = 2500.0
N_FLIGHTS = 1_582_985
RESIDENTS = 120_838
UA_TYPES = [
    UAType(name="small", mass_kg=2.7, payload_max_kg=1.0, range_km=15, cruise_speed_ms=12,
           ascent_speed_ms=7.5, descent_speed_ms=6, frontal_area_m2=0.1, planform_area_m2=1.1),
    UAType(name="large", mass_kg=6.0, payload_max_kg=3.0, range_km=25, cruise_speed_ms=20,
           ascent_speed_ms=10, descent_speed_ms=8, frontal_area_m2=0.4, planform_area_m2=3.9),
]
PROFILE_CFG = FlightHeights(hover_height_m=50, cruise_height_m=120, inbound_extra_height_m=10)


def synthetic_population(seed: int = 1, n_blobs: int = 400) -> np.ndarray:
    """Persons per 5 m cell: a sum of Gaussian blobs with lognormal weights and sizes."""
    gen = np.random.default_rng(seed)
    x, y = GRID.x_centres(), GRID.y_centres()
    pop = np.zeros(GRID.shape)
    for cx, cy, w, s in zip(gen.uniform(GRID.xmin, GRID.xmax, n_blobs),
                            gen.uniform(GRID.ymin, GRID.ymax, n_blobs),
                            gen.lognormal(0.0, 1.0, n_blobs),
                            gen.lognormal(np.log(150.0), 0.5, n_blobs)):
        pop += w * np.outer(np.exp(-0.5 * ((y - cy) / s) ** 2), np.exp(-0.5 * ((x - cx) / s) ** 2))
    pop[pop < 0.05 * pop.mean()] = 0.0  # unpopulated land (fields, water, industry)
    return pop * RESIDENTS / residents_within(pop, GRID, HUB, RADIUS_M)


def synthetic_wind(seed: int = 2, hours: int = 52_584) -> pd.DataFrame:
    gen = np.random.default_rng(seed)
    speed = 4.9 * gen.weibull(1.86, hours) * (120 / 10) ** 0.27
    towards = gen.uniform(0, 2 * np.pi, hours)
    return pd.DataFrame({"u120_ms": speed * np.sin(towards), "v120_ms": speed * np.cos(towards),
                         "speed120_ms": speed, "above_cutoff": speed > 10.0})


def timed(fn, repeat: int):
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per step (median is printed)")
    repeat = parser.parse_args().repeat

    start = time.perf_counter()
    pop, wind = synthetic_population(), synthetic_wind()
    print(f"raster {GRID.shape}, {pop.sum():,.0f} persons ({RESIDENTS:,} within {RADIUS_M:.0f} m), "
          f"{(~wind['above_cutoff']).sum():,} of {len(wind):,} wind hours <= 10 m/s; "
          f"inputs built in {time.perf_counter() - start:.1f} s")

    sec, flights = timed(lambda: sample_blom_flights(
        pop, GRID, HUB, RADIUS_M, N_FLIGHTS, (0.1, 2.2), UA_TYPES, wind, None, 20210526), repeat)
    print(f"sample_blom_flights: {len(flights):,} flights in {sec:.2f} s (median of {repeat}); "
          f"small UA {np.mean(flights['ua_type'] == 0):.1%}, unserved {flights.attrs['n_unserved']}")

    def profiles():
        return build_straight_profiles(HUB, flights["dest_x_m"], flights["dest_y_m"],
                                       flights["payload_kg"], UA_TYPES, PROFILE_CFG,
                                       ua_type=flights["ua_type"])

    start = time.perf_counter()
    profiles()
    first = time.perf_counter() - start
    sec, prof = timed(profiles, repeat)
    nbytes = sum(getattr(prof, k).nbytes for k in ("t0", "p0", "v", "mass", "phase"))
    print(f"build_straight_profiles: {prof.t0.size:,} segments ({nbytes / 2**20:,.0f} MiB) in "
          f"{sec:.2f} s (median of {repeat}; first call incl. JIT/cache load {first:.2f} s); "
          f"mean T_i {prof.duration.mean():.1f} s, {prof.duration.sum() / 3600:,.0f} flight hours")


if __name__ == "__main__":
    main()
