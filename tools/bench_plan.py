"""Benchmark of risk-aware path planning (uastpr.planning.plan); prints seconds, median of 3.

(a) 71 He-like destinations × the 5 He ratios at 50 m on a 7 km × 7 km synthetic city
    (5 m population, 1400 × 1400 cells), with :func:`uastpr.planning.plan.plan_sweep`;
(b) 1,582,985 destinations drawn ∝ population on the 5 m grid (uniform in the drawn cell)
    within 2.5 km of the hub, ratio 1:1, one search (:func:`uastpr.planning.plan.plan_paths`,
    aggregation included).

Usage: ``.venv/bin/python tools/bench_plan.py``
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from scipy.ndimage import gaussian_filter

from uastpr.physics.grid import Grid
from uastpr.planning.plan import aggregate_population, plan_paths, plan_sweep, reference_density

HUB = (84500.0, 446500.0)
N_BLOM = 1_582_985


def synthetic_city(seed: int = 7) -> tuple[np.ndarray, Grid]:
    """Persons per 5 m cell: a smooth lognormal field, 130,000 persons in all."""
    grid = Grid(81000, 443000, 88000, 450000, 5.0)
    field = gaussian_filter(np.random.default_rng(seed).normal(size=grid.shape), 30)
    pop = np.exp(1.3 * field / field.std())
    return pop * (130_000 / pop.sum()), grid


def he_destinations(pop: np.ndarray, grid: Grid, n: int = 71) -> np.ndarray:
    """Centres of the n densest 500 m cells within 3.1 km of the hub (He §3.1)."""
    k = 100
    sums = pop.reshape(grid.nrows // k, k, grid.ncols // k, k).sum(axis=(1, 3))
    xc = grid.xmin + (np.arange(sums.shape[1]) + 0.5) * 500
    yc = grid.ymax - (np.arange(sums.shape[0]) + 0.5) * 500
    xx, yy = np.meshgrid(xc, yc)
    sums[np.hypot(xx - HUB[0], yy - HUB[1]) > 3100] = -1
    best = np.argsort(sums, axis=None)[::-1][:n]
    return np.stack([xx.ravel()[best], yy.ravel()[best]], axis=1)


def blom_destinations(pop: np.ndarray, grid: Grid, n: int = N_BLOM, seed: int = 11) -> np.ndarray:
    """n points ∝ population within 2.5 km of the hub, uniform inside the drawn 5 m cell."""
    rng = np.random.default_rng(seed)
    w = np.where(grid.distance_from(*HUB) <= 2500, pop, 0.0).ravel()
    cells = rng.choice(w.size, size=n, p=w / w.sum())
    row, col = np.divmod(cells, grid.ncols)
    x = grid.xmin + (col + rng.random(n)) * grid.cell
    y = grid.ymax - (row + rng.random(n)) * grid.cell
    return np.stack([x, y], axis=1)


def median_seconds(fn, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    pop, grid = synthetic_city()
    he = he_destinations(pop, grid)
    blom = blom_destinations(pop, grid)

    def bench_a():
        plan_sweep(pop, grid, HUB, he, service_radius_m=3100)

    def bench_b():
        density, pgrid = aggregate_population(pop, grid, 50.0)
        rho_ref = reference_density(density, pgrid, HUB, 2500)
        return plan_paths(density, pgrid, HUB, blom, "1:1", rho_ref)

    print(f"(a) {len(he)} He-like destinations x 5 ratios, 50 m: {median_seconds(bench_a):.3f} s (median of 3)")
    print(f"(b) {len(blom):,} destinations, ratio 1:1, one search: {median_seconds(bench_b):.2f} s (median of 3)")
    ps = bench_b()
    print(f"    {len(ps.prefix_offsets) - 1:,} distinct prefixes; mean length {ps.length_m.mean():.0f} m, "
          f"mean {ps.n_waypoints.mean():.1f} waypoints")


if __name__ == "__main__":
    main()
