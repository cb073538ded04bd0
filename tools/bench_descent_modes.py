"""Benchmark and accuracy check of the parachute and glide kernels (``uastpr.physics.descent_modes``);
prints figures, asserts nothing.

    .venv/bin/python tools/bench_descent_modes.py              # µs per descent, one core
    .venv/bin/python tools/bench_descent_modes.py --accuracy   # errors against the references

Random cases (``random_parachute_case``): heights 20-150 m, cruise 8-16 m/s in any direction,
vz ±3 m/s, wind 0-15 m/s at 120 m in any direction, shear α = 0 and 0.27 alternately,
deployment delay 0-2 s, inflation 0-1.5 s, sink rate 3-8 m/s, UA drag factor 0.005-0.05 1/m,
minimum height 0 (the canopy phase is always exercised when it opens).  Speed: a Numba loop
over the kernel, median of 5 repetitions after a warm-up call, with the ballistic kernel
``descent._descend`` on the same states (UA drag only) as the baseline of the same machine.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from uastpr._numba import njit
from uastpr.physics.descent import _descend, _shear_table
from uastpr.physics.descent_modes import (
    _glide_descend,
    _parachute_descend,
    _shear_integral,
    reference_parachute_impact,
)

G = 9.81
Z_REF = 120.0


def random_parachute_case(rng, alpha):
    """(z, v, k_ua, k_c, t_deploy, t_inflate, wind) of one random parachute run."""
    z = rng.uniform(20.0, 150.0)
    speed, heading = rng.uniform(8.0, 16.0), rng.uniform(0.0, 2.0 * np.pi)
    v = np.array([speed * math.cos(heading), speed * math.sin(heading), rng.uniform(-3.0, 3.0)])
    kua = rng.uniform(0.005, 0.05)
    kc = G / rng.uniform(3.0, 8.0) ** 2
    td, ti = rng.uniform(0.0, 2.0), rng.uniform(0.0, 1.5)
    ws, wd = rng.uniform(0.0, 15.0), rng.uniform(0.0, 2.0 * np.pi)
    return z, v, kua, kc, td, ti, (ws * math.cos(wd), ws * math.sin(wd)), alpha


def cases(n, seed):
    rng = np.random.default_rng(seed)
    return [random_parachute_case(rng, 0.27 if i % 2 else 0.0) for i in range(n)]


def accuracy(n, seed):
    tables = {a: _shear_table(a, Z_REF) for a in (0.0, 0.27)}
    ep = es = et = 0.0
    mismatched = 0
    for z, v, kua, kc, td, ti, w, alpha in cases(n, seed):
        x, y, t, ux, uy, uz, opened = _parachute_descend(0.0, 0.0, z, *v, kua, kc, td, ti, 0.0, *w, alpha, Z_REF, G,
                                                         tables[alpha])
        tr, off, vel, op_r = reference_parachute_impact(z, v, kua, kc, td, ti, 0.0, w, shear_exponent=alpha)
        mismatched += opened != op_r
        ep = max(ep, math.hypot(x - off[0], y - off[1]))
        es = max(es, abs(math.sqrt(ux * ux + uy * uy + uz * uz) - np.linalg.norm(vel)))
        et = max(et, abs(t - tr))
    print(f"parachute, {n} cases, seed {seed}: max position error {ep:.2e} m, max speed error {es:.2e} m/s, "
          f"max time error {et:.2e} s, opened mismatches {mismatched}")
    # glide with shear against a quadrature of the drift
    from scipy.integrate import quad

    rng = np.random.default_rng(seed)
    table = tables[0.27]
    eg = 0.0
    for _ in range(n):
        z, v0, wu, wv = rng.uniform(0.0, 150.0), rng.uniform(-15.0, 15.0, 3), *rng.uniform(-10.0, 10.0, 2)
        vair, ratio = rng.uniform(10.0, 30.0), rng.uniform(3.0, 20.0)
        x, y, t, *_ = _glide_descend(0.0, 0.0, z, *v0, vair, ratio, wu, wv, 0.27, Z_REF, table)
        integral = quad(lambda s: (max(s, 2.0) / Z_REF) ** 0.27, 0.0, z, points=[2.0], epsabs=1e-13, epsrel=1e-13)[0]
        eg = max(eg, abs(_shear_integral(z, 0.27, Z_REF) - integral))
    print(f"glide drift integral vs scipy quad, {n} cases: max error {eg:.2e} m")


@njit
def _loop(z, v, kua, kc, td, ti, w, alpha, table, out):
    for i in range(z.size):
        r = _parachute_descend(0.0, 0.0, z[i], v[i, 0], v[i, 1], v[i, 2], kua[i], kc[i], td[i], ti[i], 0.0,
                               w[i, 0], w[i, 1], alpha[i], Z_REF, G, table)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = r[:6]


@njit
def _loop_ballistic(z, v, kua, w, alpha, table, out):
    for i in range(z.size):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = _descend(
            0.0, 0.0, z[i], v[i, 0], v[i, 1], v[i, 2], kua[i], w[i, 0], w[i, 1], alpha, Z_REF, G, table)


@njit
def _loop_glide(z, v, w, alpha, table, out):
    for i in range(z.size):
        r = _glide_descend(0.0, 0.0, z[i], v[i, 0], v[i, 1], v[i, 2], 18.0, 12.0, w[i, 0], w[i, 1], alpha, Z_REF,
                           table)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = r


def speed(n, seed):
    cs = cases(n, seed)
    z = np.array([c[0] for c in cs])
    v = np.array([c[1] for c in cs])
    kua, kc, td, ti = (np.array([c[i] for c in cs]) for i in (2, 3, 4, 5))
    w = np.array([c[6] for c in cs])
    out = np.empty((n, 6))
    for alpha in (0.0, 0.27):
        table = _shear_table(alpha, Z_REF)
        a = np.full(n, alpha)
        _loop(z[:10], v[:10], kua[:10], kc[:10], td[:10], ti[:10], w[:10], a[:10], table, out[:10])
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            _loop(z, v, kua, kc, td, ti, w, a, table, out)
            times.append(time.perf_counter() - t0)
        print(f"parachute, alpha {alpha}: {np.median(times) / n * 1e6:.3f} µs per descent (median of 5, {n} runs)")
        _loop_ballistic(z[:10], v[:10], kua[:10], w[:10], alpha, table, out[:10])
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            _loop_ballistic(z, v, kua, w, alpha, table, out)
            times.append(time.perf_counter() - t0)
        print(f"  baseline on this machine: descent._descend of the same states without canopy "
              f"{np.median(times) / n * 1e6:.3f} µs per descent")
        _loop_glide(z[:10], v[:10], w[:10], alpha, table, out[:10])
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            _loop_glide(z, v, w, alpha, table, out)
            times.append(time.perf_counter() - t0)
        print(f"glide, alpha {alpha}: {np.median(times) / n * 1e6:.3f} µs per descent (median of 5, {n} runs)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--accuracy", action="store_true")
    ap.add_argument("-n", type=int, default=None)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    if a.accuracy:
        accuracy(a.n or 1000, a.seed)
    else:
        speed(a.n or 100_000, a.seed)


if __name__ == "__main__":
    main()
