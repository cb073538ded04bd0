"""Benchmark (and accuracy check) of the ballistic-descent kernels; prints figures, asserts nothing.

    .venv/bin/python tools/bench_descent.py            # speed, single thread
    .venv/bin/python tools/bench_descent.py --accuracy # errors against the solve_ivp reference

Speed: descents per second on one core, median of 5 repetitions after a warm-up (JIT) call,
(a) for the bare kernels over realistic random failure states (``_descend_many`` once over all
runs, and from a Numba loop in short calls of 200 runs into a non-contiguous ``out`` view, the
cost of per-flight calls that the crash simulation avoids by batching flights) and (b) for a
loop that per run
draws 1 uniform and 8 normals with ``uastpr.physics.rng``, perturbs a nominal cruise state, descends,
computes P(F) and bins P(F) into a 5 m grid, as the crash simulation does.
"""

from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np

from uastpr._numba import njit
from uastpr.physics.descent import _descend, _descend_many, _shear_table, ballistic_impact, reference_impact
from uastpr.physics.fatality import _p_fatality
from uastpr.physics.rng import normal_pair, run_key, uniform

G = 9.81
RHO = 1.225
Z_REF = 120.0
CELL = 5.0


def realistic_states(n, seed=0):
    """Failure states like the Blom scenario's: 50-130 m, cruise 12 m/s ± 2, wind at 120 m."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(50.0, 130.0, n)
    vx = rng.normal(12.0, 2.0, n)
    vy = rng.normal(0.0, 2.0, n)
    vz = rng.normal(0.0, 2.0, n)
    cd = np.maximum(rng.normal(0.7, 0.2, n), 0.05)
    mass = rng.uniform(2.7, 5.0, n)
    kdrag = cd * 0.1 * RHO / (2.0 * mass)
    speed = rng.weibull(1.86, n) * 4.9 * (Z_REF / 10.0) ** 0.27
    direction = rng.uniform(0.0, 2.0 * np.pi, n)
    return z, vx, vy, vz, kdrag, speed * np.cos(direction), speed * np.sin(direction)


@njit
def _loop_descend(z, vx, vy, vz, kdrag, wu, wv, alpha, table, out):
    for i in range(z.size):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = _descend(
            0.0, 0.0, z[i], vx[i], vy[i], vz[i], kdrag[i], wu[i], wv[i], alpha, Z_REF, G, table
        )


@njit
def _loop_simulate(seed, n, wu, wv, alpha, table, grid):
    """n crash runs of one flight: straight cruise east at 120 m, 12 m/s, 2.7 kg + 1 kg."""
    mass = 3.7
    k0 = 0.1 * RHO / (2.0 * mass)
    length = 2000.0
    nrow, ncol = grid.shape
    xmin = -100.0
    ymax = 100.0
    total = 0.0
    for r in range(n):
        key = run_key(seed, 0, r)
        s = uniform(key, 0)  # failure point along the path
        n0, n1 = normal_pair(key, 1)
        n2, n3 = normal_pair(key, 3)
        n4, n5 = normal_pair(key, 5)
        n6, n7 = normal_pair(key, 7)
        cd = 0.7 + 0.2 * n6
        if cd < 0.05:
            cd = 0.05
        gust = 1.0 + 0.1 * n7
        xi, yi, ti, ux, uy, uz = _descend(
            s * length + 3.68 * n0, 3.68 * n1, max(120.0 + 7.65 * n2, 0.0),
            12.0 + 2.0 * n3, 2.0 * n4, 2.0 * n5, cd * k0, gust * wu, gust * wv, alpha, Z_REF, G, table,
        )
        p = _p_fatality(0.5 * mass * (ux * ux + uy * uy + uz * uz), 101.6, 0.538)
        col = int(math.floor((xi - xmin) / CELL))
        row = int(math.floor((ymax - yi) / CELL))
        if 0 <= row < nrow and 0 <= col < ncol:
            grid[row, col] += p
        total += p
    return total


@njit
def _chunked_many(z, vx, vy, vz, kdrag, wu, wv, alpha, table, buf, chunk):
    """``_descend_many`` in calls of ``chunk`` runs, ``out`` a transposed view like the simulation's."""
    out = buf[10:16].T
    zeros = buf[0]
    for s in range(0, z.size, chunk):
        e = min(s + chunk, z.size)
        _descend_many(zeros[s:e], zeros[s:e], z[s:e], vx[s:e], vy[s:e], vz[s:e], kdrag[s:e], wu[s:e], wv[s:e],
                      alpha, Z_REF, G, table, out[s:e])


def _median_rate(fn, n, reps=5):
    fn()
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return n / float(np.median(times))


def speed(n):
    numba.set_num_threads(1)
    z, vx, vy, vz, kdrag, wu, wv = realistic_states(n)
    zeros = np.zeros(n)
    out = np.empty((n, 6))
    grid = np.zeros((80, 480))
    buf = np.zeros((16, n))
    print(f"{n} runs per repetition, median of 5, single thread")
    for alpha in (0.0, 0.27):
        table = _shear_table(alpha, Z_REF)
        a1 = _median_rate(lambda alpha=alpha, table=table:
                          _loop_descend(z, vx, vy, vz, kdrag, wu, wv, alpha, table, out), n)
        a2 = _median_rate(
            lambda alpha=alpha, table=table:
            _descend_many(zeros, zeros, z, vx, vy, vz, kdrag, wu, wv, alpha, Z_REF, G, table, out), n
        )
        a3 = _median_rate(lambda alpha=alpha, table=table:
                          _chunked_many(z, vx, vy, vz, kdrag, wu, wv, alpha, table, buf, 200), n)
        b = _median_rate(lambda alpha=alpha, table=table: _loop_simulate(1, n, 5.0, 3.0, alpha, table, grid), n)
        print(f"alpha={alpha:4}: (a) loop over _descend {a1 / 1e6:5.2f} M/s   _descend_many {a2 / 1e6:5.2f} M/s"
              f"   in calls of 200 {a3 / 1e6:5.2f} M/s   (b) draws+descent+P(F)+binning {b / 1e6:5.2f} M/s")


def accuracy(n, seed):
    rng = np.random.default_rng(seed)
    worst = {"position_m": 0.0, "speed_ms": 0.0, "time_s": 0.0}
    for i in range(n):
        z = rng.uniform(0.0, 200.0) if i % 10 else 0.0
        v = rng.uniform(-25.0, 25.0, 3)
        cd, area, mass = rng.uniform(0.05, 1.5), rng.uniform(0.1, 0.4), rng.uniform(2.7, 9.0)
        speed_w, direction = rng.uniform(0.0, 15.0), rng.uniform(0.0, 2.0 * np.pi)
        wind = (speed_w * np.cos(direction), speed_w * np.sin(direction))
        alpha = 0.27 if i % 2 else 0.0
        got = ballistic_impact(z, v, mass, cd, area, wind, shear_exponent=alpha)
        t, offset, vel = reference_impact(z, v, cd * area * RHO / (2.0 * mass), wind, shear_exponent=alpha)
        worst["position_m"] = max(worst["position_m"], float(np.hypot(*(got["offset_m"] - offset))))
        worst["speed_ms"] = max(worst["speed_ms"], abs(float(np.linalg.norm(got["velocity_ms"]) - np.linalg.norm(vel))))
        worst["time_s"] = max(worst["time_s"], abs(got["time_s"] - t))
    print(f"max errors over {n} random cases (seed {seed}): " + ", ".join(f"{k} {v:.2e}" for k, v in worst.items()))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--accuracy", action="store_true", help="compare with the solve_ivp reference")
    parser.add_argument("-n", type=int, default=None, help="runs (default 1,000,000; 2,000 with --accuracy)")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    if args.accuracy:
        accuracy(args.n or 2000, args.seed)
    else:
        speed(args.n or 1_000_000)


if __name__ == "__main__":
    main()
