"""Crash Monte Carlo (Blom et al. 2021 Steps 2–7 and 9–14) over a chunk of flights.

For flight (or shared OD path) ``i`` with nominal duration ``T_i``:

* ``P(e|i) = 1 − exp(−λ T_i)`` (Step 2) and ``K_i = ceil(T_i · runs_per_second)`` runs, or a
  fixed ``K`` (Step 3);
* run ``k`` draws, from the counter-based key ``rng.run_key(seed, flight_id, k)``:
  draw 0 the failure time ``t = u·T_i``; draws 1–6 three normal pairs for the position
  errors (σ_H, σ_H, σ_V) and velocity errors (σ_H^v, σ_H^v, σ_V^v) added to the nominal state
  (altitude clamped at 0); draws 7, 8, … normal pairs for ``C_D ~ N(mean, sd)``, redrawn
  below ``cd_min``; for shared OD paths draw 40 the wind hour.  The failure state descends
  ballistically (:mod:`uastpr.descent`) to the ground; the impact energy ``½ m ‖v‖²`` uses the
  mass at the failure time (payload outbound, none inbound) and gives ``P(F|E)``
  (:mod:`uastpr.fatality`).
* estimators (DESIGN.md), with ``ρ(s)`` persons per m² of the cell holding the impact:

  - ``R_I^i(j) = P(e|i)·|A_i| / (|G| K_i) · Σ_k 1[s_k ∈ G_j] P(F_k)``, accumulated over the
    chunk as ``Σ_i w_i log1p(−R_I^i(j))`` and ``Σ_i w_i R_I^i(j)`` (``w_i`` = flights a year
    flying path ``i``: 1 for Blom flights, the OD pair's flight count for He paths);
  - ``CGRf_i = P(e|i)|A_i|(1 − P(S))/K_i · Σ_k P(F_k) ρ(s_k)``, with the within-flight sample
    variance of ``X_k = P(F_k) ρ(s_k)`` giving its Monte Carlo variance
    ``(P(e|i)|A_i|(1 − P(S)))² · s²_X / K_i``;
  - ``P{n_F^i ≥ n} = P(e|i)/K_i · Σ_k P(Poisson(μ_k) ≥ n)``, ``μ_k = ρ(s_k)(1 − P(S))|A_i| P(F_k)``,
    for n = 1 … fn_max.

Runs landing outside the population raster meet no population and are counted.

Per-flight results depend only on (seed, flight id, inputs): the same whatever the chunk
size, job order or thread count.  The kernel draws the runs of a batch of whole flights
(about ``_BATCH_RUNS`` runs), descends them in one call of the SIMD descent kernel (its lanes
stay full across flights; each descent's result does not depend on its neighbours), then
scores each flight: impact cell, P(F), CGRf sums, the FN tails (one SIMD pass over the
flight's runs per Poisson term) and the flight's per-cell P(F) sums, kept in a per-thread
row per cell next to the population and the grid sums, so that an impact touches one
cache line.  The chunk's grids are sums over flights done in
``n_blocks`` contiguous blocks, one per thread, then added in block order; changing the
thread count changes only their rounding (about 1e-16 relative).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from . import rng
from ._numba import jit, njit
from .descent import _descend_many, _shear_table
from .fatality import _p_fatality
from .profile import _state_at

log = logging.getLogger(__name__)

#: Draw indices of a run (part of the reproducibility contract).
DRAW_FAILURE_TIME = 0
DRAW_STATE = 1          # 1..6: three normal pairs
DRAW_CD = 7             # 7, 8, then 9, 10, ... while redrawing
DRAW_WIND_HOUR = 40
_POISSON_TERMS = 30     # most terms beyond fn_max in a Poisson tail sum
_BATCH_RUNS = 4096     # runs descended per call of the descent kernel (whole flights)
_INV = 1.0 / np.maximum(np.arange(200, dtype=np.float64), 1.0)  # 1/m, so the tail loop has no division


@dataclass(frozen=True)
class ModelParams:
    """The numbers the kernel needs, from the ``model`` and ``wind`` config sections."""

    failure_rate_per_h: float
    runs_per_second: float
    runs_per_flight: int | None
    nav_sigma_h_m: float
    nav_sigma_v_m: float
    vel_sigma_h_ms: float
    vel_sigma_v_ms: float
    cd_mean: float
    cd_sd: float
    cd_min: float
    gravity_ms2: float
    air_density_kgm3: float
    fatality_a_j: float
    fatality_b: float
    shelter_probability: float
    shear_exponent: float
    wind_speed_factor: float = 1.0
    fn_max: int = 10
    wind_ref_height_m: float = 120.0

    @classmethod
    def from_config(cls, cfg: dict, fn_max: int = 10) -> "ModelParams":
        m = cfg["model"]
        keys = [f for f in cls.__dataclass_fields__ if f in m]
        return cls(**{k: m[k] for k in keys}, shear_exponent=cfg["wind"]["shear_exponent"], fn_max=fn_max)

    def n_runs(self, duration_s: np.ndarray) -> np.ndarray:
        if self.runs_per_flight is not None:
            return np.full(duration_s.shape, int(self.runs_per_flight), dtype=np.int64)
        return np.maximum(np.ceil(duration_s * self.runs_per_second - 1e-9), 1).astype(np.int64)

    def p_crash(self, duration_s: np.ndarray) -> np.ndarray:
        return p_crash(self.failure_rate_per_h, duration_s)


def p_crash(failure_rate_per_h: float, duration_s) -> np.ndarray:
    """``P(e|i) = 1 − exp(−λ T_i)`` (Blom Step 2), λ per hour, T_i in seconds."""
    return -np.expm1(-failure_rate_per_h * np.asarray(duration_s, dtype=float) / 3600.0)


def cgrf_estimate(p_crash, planform_m2, shelter_probability: float, sum_x, sum_x2, n_runs):
    """``CGRf_i`` and its Monte Carlo variance from the sums Σ_k X_k, Σ_k X_k² of X = P(F)·ρ over
    the K_i runs (module docstring): ``c·mean(X)`` and ``c²·s²_X / K_i``, c = P(e|i)|A_i|(1 − P(S))."""
    K = np.asarray(n_runs, dtype=float)
    c = p_crash * np.asarray(planform_m2, dtype=float) * (1.0 - shelter_probability)
    mean_x = sum_x / K
    var_x = np.where(K > 1, (sum_x2 - K * mean_x ** 2) / np.maximum(K - 1, 1), 0.0)
    return c * mean_x, c ** 2 * np.maximum(var_x, 0.0) / K


@dataclass
class ChunkResult:
    """Per-flight arrays and the chunk's grids (see the module docstring)."""

    flight_id: np.ndarray
    weight: np.ndarray
    duration_s: np.ndarray
    p_crash: np.ndarray
    n_runs: np.ndarray
    n_outside: np.ndarray
    sum_pf: np.ndarray
    cgrf: np.ndarray
    cgrf_var: np.ndarray
    fn: np.ndarray            # (n_flights, fn_max): P{n_F^i >= n}
    log1m_ir: np.ndarray      # grid: Σ_i w_i log1p(−R_I^i)
    sum_ir: np.ndarray        # grid: Σ_i w_i R_I^i
    runs_done: int
    seconds: float


@njit
def _poisson_tails(mu, nm, fn_acc, f, t):
    """Add ``Σ_k P(Poisson(mu[k]) >= n)`` over the first ``nm`` runs to ``fn_acc[f, n-1]``, n = 1..fn_max.

    n = 1 is ``−expm1(−μ)``; n ≥ 2 sums each run's pmf backwards from the largest term kept:
    terms beyond n = fn_max are added until, for the largest μ of the flight, they fall below
    1e-17 of the fn_max term (at most ``_POISSON_TERMS``), so the relative truncation error of
    every tail is below about 1e-16.  The pmf recursion runs over all runs at once, one term
    at a time (SIMD loops over the runs); ``t`` is scratch of shape
    (≥ fn_max + ``_POISSON_TERMS`` + 1, ≥ nm).
    """
    n_max = fn_acc.shape[1]
    if nm == 0:
        return
    s1 = 0.0
    mu_max = 0.0
    for k in range(nm):
        em = math.expm1(-mu[k])
        s1 -= em
        t[0, k] = 1.0 + em  # exp(-mu)
        mu_max = max(mu_max, mu[k])
    fn_acc[f, 0] += s1
    if n_max == 1:
        return
    top = n_max
    ratio = 1.0
    while top < n_max + _POISSON_TERMS and ratio > 1e-17:
        top += 1
        ratio *= mu_max * _INV[top]
    for m in range(1, top + 1):
        inv = _INV[m]
        for k in range(nm):
            t[m, k] = t[m - 1, k] * mu[k] * inv
    tail = t[0]
    for k in range(nm):
        tail[k] = 0.0
    for m in range(top, 1, -1):
        for k in range(nm):
            tail[k] += t[m, k]
        if m <= n_max:
            acc = 0.0
            for k in range(nm):
                acc += tail[k]
            fn_acc[f, m - 1] += acc


@njit
def _log1m(r):
    """``log1p(−r)`` for 0 ≤ r < 1; below 1e-4 its series to r⁴ (relative error < 2e-17)."""
    if r < 1e-4:
        return -r * (1.0 + r * (0.5 + r * (1.0 / 3.0 + r * 0.25)))
    return math.log1p(-r)


@njit
def _draw_runs(fid, seed, t0, p0, vel, mass, s0, s1, T, K, frontal, wind_u, wind_v, hours_u, hours_v, per_run_wind,
               sig, cdp, rho_air, buf, o):
    """Failure states of the K runs of one flight into columns ``o .. o+K-1`` of ``buf``.

    Rows: 0-5 perturbed position and velocity, 6 drag factor k = C_D A ρ / 2m, 7 mass,
    8-9 wind at the reference height.
    """
    sh, sv, svh, svv = sig[0], sig[1], sig[2], sig[3]
    cd_mean, cd_sd, cd_min = cdp[0], cdp[1], cdp[2]
    for k in range(K):
        key = rng.run_key(seed, fid, k)
        t = rng.uniform(key, DRAW_FAILURE_TIME) * T
        x, y, z, vx, vy, vz, m = _state_at(t0, p0, vel, mass, s0, s1, t)
        e1, e2 = rng.normal_pair(key, DRAW_STATE)
        e3, e4 = rng.normal_pair(key, DRAW_STATE + 2)
        e5, e6 = rng.normal_pair(key, DRAW_STATE + 4)
        c = o + k
        buf[0, c] = x + sh * e1
        buf[1, c] = y + sh * e2
        buf[2, c] = max(z + sv * e3, 0.0)
        buf[3, c] = vx + svh * e4
        buf[4, c] = vy + svh * e5
        buf[5, c] = vz + svv * e6
        d = DRAW_CD
        while True:
            c1, c2 = rng.normal_pair(key, d)
            cd = cd_mean + cd_sd * c1
            if cd >= cd_min:
                break
            cd = cd_mean + cd_sd * c2
            if cd >= cd_min:
                break
            d += 2
        buf[6, c] = cd * frontal * rho_air / (2.0 * m)
        buf[7, c] = m
        if per_run_wind:
            h = min(int(rng.uniform(key, DRAW_WIND_HOUR) * hours_u.size), hours_u.size - 1)
            buf[8, c] = hours_u[h]
            buf[9, c] = hours_v[h]
        else:
            buf[8, c] = wind_u
            buf[9, c] = wind_v


@njit
def _descend_buffer(buf, n, alpha, zref, g, table):
    """Descend the first n runs of ``buf`` (rows 0-6, 8-9) into rows 10-15 (x, y, t, vx, vy, vz)."""
    out = buf[10:16].T
    _descend_many(buf[0, :n], buf[1, :n], buf[2, :n], buf[3, :n], buf[4, :n], buf[5, :n], buf[6, :n],
                  buf[8, :n], buf[9, :n], alpha, zref, g, table, out[:n])


@njit
def _score_runs(i, K, planform, pop, nrows, ncols, xmin, ymax, cell, fa, fb, unshelt, buf, o, cells, pfs, fn_acc,
                terms):
    """Impacts of one flight's descended runs (columns ``o ..`` of ``buf``): fills ``cells[o:o+K]``
    (impact cell, -1 outside) and ``pfs[o:o+K]`` (P(F)), adds its FN sums to ``fn_acc[i]``.

    Returns (n_outside, Σ P(F), Σ X, Σ X²) with X = P(F)·ρ.
    """
    mus = buf[16, o:o + K]
    nm = 0
    n_out = 0
    s_pf = 0.0
    s_x = 0.0
    s_x2 = 0.0
    area = cell * cell
    for k in range(o, o + K):
        xi = buf[10, k]
        yi = buf[11, k]
        e = 0.5 * buf[7, k] * (buf[13, k] ** 2 + buf[14, k] ** 2 + buf[15, k] ** 2)
        pf = _p_fatality(e, fa, fb)
        pfs[k] = pf
        s_pf += pf
        col = int(math.floor((xi - xmin) / cell))
        row = int(math.floor((ymax - yi) / cell))
        if 0 <= col < ncols and 0 <= row < nrows:
            c = row * ncols + col
            cells[k] = c
            dens = pop[c] / area
            xk = pf * dens
            s_x += xk
            s_x2 += xk * xk
            mu = dens * unshelt * planform * pf
            if mu > 0.0:
                mus[nm] = mu
                nm += 1
        else:
            cells[k] = -1
            n_out += 1
    _poisson_tails(mus, nm, fn_acc, i, terms)
    return n_out, s_pf, s_x, s_x2


@jit(parallel=True)
def _simulate(fids, weight, seed, t0, p0, vel, mass, seg_start, seg_end, T, K, p_crash, frontal, planform,
              wind_u, wind_v, hours_u, hours_v, per_run_wind, nrows, ncols, xmin, ymax, cell, sig, cdp,
              rho_air, g_acc, alpha, zref, table, fa, fb, unshelt, n_blocks, fn_max,
              out_nout, out_spf, out_sx, out_sx2, fn_acc, grids):
    n = fids.size
    kmax = int(K.max()) if n > 0 else 1
    cap = max(kmax, _BATCH_RUNS)
    for b in numba.prange(n_blocks):
        lo = b * n // n_blocks
        hi = (b + 1) * n // n_blocks
        buf = np.empty((17, cap))
        cells = np.empty(cap, dtype=np.int64)
        pfs = np.empty(cap)
        offs = np.empty(cap + 1, dtype=np.int64)
        terms = np.empty((fn_max + _POISSON_TERMS + 1, kmax))
        touched = np.empty(kmax, dtype=np.int64)
        # the block's cells, one row each: population, the current flight's Σ P(F) (zero between
        # flights), Σ w log1p(−R), Σ w R; a run's impact touches one cache line
        g = grids[b]
        pop_b = g[:, 0]
        i0 = lo
        while i0 < hi:  # a batch of flights whose runs descend in one call (lanes stay full)
            i1 = i0
            tot = 0
            while i1 < hi and (i1 == i0 or tot + K[i1] <= cap):
                offs[i1 - i0] = tot
                tot += K[i1]
                i1 += 1
            for i in range(i0, i1):
                _draw_runs(fids[i], seed, t0, p0, vel, mass, seg_start[i], seg_end[i], T[i], K[i], frontal[i],
                           wind_u[i], wind_v[i], hours_u, hours_v, per_run_wind, sig, cdp, rho_air, buf, offs[i - i0])
            _descend_buffer(buf, tot, alpha, zref, g_acc, table)
            for i in range(i0, i1):
                Ki = K[i]
                o = offs[i - i0]
                nout, spf, sx, sx2 = _score_runs(i, Ki, planform[i], pop_b, nrows, ncols, xmin, ymax, cell, fa, fb,
                                                 unshelt, buf, o, cells, pfs, fn_acc, terms)
                out_nout[i] = nout
                out_spf[i] = spf
                out_sx[i] = sx
                out_sx2[i] = sx2
                # per-cell sums of P(F) for this flight, then log1p of its IR contribution per cell touched
                coef = p_crash[i] * planform[i] / (cell * cell * Ki)
                w = weight[i]
                nt = 0
                for k in range(o, o + Ki):
                    c = cells[k]
                    pf = pfs[k]
                    if c >= 0 and pf > 0.0:
                        if g[c, 1] == 0.0:
                            touched[nt] = c
                            nt += 1
                        g[c, 1] += pf
                for q in range(nt):
                    c = touched[q]
                    r = coef * g[c, 1]
                    g[c, 1] = 0.0
                    g[c, 2] += w * _log1m(r)
                    g[c, 3] += w * r
                for n_ in range(fn_max):
                    fn_acc[i, n_] *= p_crash[i] / Ki
            i0 = i1


def simulate_chunk(profiles, flight_id, weight, frontal_area, planform_area, population, grid, params: ModelParams,
                   seed: int, *, wind_u=None, wind_v=None, wind_hours_uv=None, threads: int = 1,
                   progress_batches: int = 20) -> ChunkResult:
    """Simulate every run of a chunk of flights (or OD paths) and return its per-flight arrays and grids.

    Wind: per flight (``wind_u``, ``wind_v`` at 120 m, Blom) or, with ``wind_hours_uv`` (n×2),
    an hour drawn per run (He's shared OD paths).  Progress (runs done, rate, ETA) is logged
    after each of ``progress_batches`` batches of flights.
    """
    n = profiles.n_flights
    flight_id = np.ascontiguousarray(flight_id, dtype=np.int64)
    if flight_id.shape != (n,):
        raise ValueError(f"flight_id has shape {flight_id.shape}, expected ({n},)")
    if population.shape != grid.shape:
        raise ValueError(f"population shape {population.shape} does not match the grid {grid.shape}")
    per_run = wind_hours_uv is not None
    if per_run:
        hours = np.ascontiguousarray(wind_hours_uv, dtype=np.float64) * params.wind_speed_factor
        if hours.ndim != 2 or hours.shape[1] != 2 or hours.shape[0] == 0:
            raise ValueError("wind_hours_uv must be a non-empty (n_hours, 2) array of u, v at 120 m")
        wu = np.zeros(n)
        wv = np.zeros(n)
    else:
        hours = np.zeros((1, 2))
        wu = np.ascontiguousarray(wind_u, dtype=np.float64) * params.wind_speed_factor
        wv = np.ascontiguousarray(wind_v, dtype=np.float64) * params.wind_speed_factor
    if params.cd_sd == 0 and params.cd_mean < params.cd_min:
        raise ValueError("cd_mean < cd_min with cd_sd = 0: no admissible C_D")
    T = np.ascontiguousarray(profiles.duration, dtype=np.float64)
    K = params.n_runs(T)
    p_crash = params.p_crash(T)
    blocks = max(1, int(threads))
    ncell = grid.nrows * grid.ncols
    grids = np.zeros((blocks, ncell, 4))
    grids[:, :, 0] = np.asarray(population, dtype=np.float64).ravel()
    fn_acc = np.zeros((n, params.fn_max))
    out = [np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n), np.zeros(n)]
    sig = np.array([params.nav_sigma_h_m, params.nav_sigma_v_m, params.vel_sigma_h_ms, params.vel_sigma_v_ms])
    cdp = np.array([params.cd_mean, params.cd_sd, params.cd_min])
    table = _shear_table(params.shear_exponent, params.wind_ref_height_m)
    args_common = (np.uint64(seed), profiles.t0, profiles.p0, profiles.v, profiles.mass)
    frontal = np.ascontiguousarray(frontal_area, dtype=np.float64)
    planform = np.ascontiguousarray(planform_area, dtype=np.float64)
    weight = np.ascontiguousarray(weight, dtype=np.float64)
    total = int(K.sum())
    start = time.perf_counter()
    done = 0
    step = max(1, -(-n // progress_batches))
    for lo in range(0, n, step):  # batches only for progress reports; each flight's result is unchanged
        sl = slice(lo, min(lo + step, n))
        _simulate(flight_id[sl], weight[sl], *args_common, profiles.seg_start[sl], profiles.seg_end[sl], T[sl],
                  K[sl], p_crash[sl], frontal[sl], planform[sl], wu[sl], wv[sl], np.ascontiguousarray(hours[:, 0]),
                  np.ascontiguousarray(hours[:, 1]), per_run, grid.nrows, grid.ncols, grid.xmin, grid.ymax,
                  grid.cell, sig, cdp, params.air_density_kgm3, params.gravity_ms2, params.shear_exponent,
                  params.wind_ref_height_m, table, params.fatality_a_j, params.fatality_b,
                  1.0 - params.shelter_probability, blocks, params.fn_max, out[0][sl], out[1][sl], out[2][sl],
                  out[3][sl], fn_acc[sl], grids)
        done += int(K[sl].sum())
        el = time.perf_counter() - start
        rate = done / el if el > 0 else float("nan")
        log.info("%d of %d runs (%.0f %%), %.2f M runs/s, ETA %.0f s", done, total, 100 * done / max(total, 1),
                 rate / 1e6, (total - done) / rate if rate > 0 else float("nan"))
    seconds = time.perf_counter() - start
    cgrf, cgrf_var = cgrf_estimate(p_crash, planform, params.shelter_probability, out[2], out[3], K)
    return ChunkResult(
        flight_id=flight_id, weight=np.asarray(weight, dtype=np.float64), duration_s=T, p_crash=p_crash,
        n_runs=K, n_outside=out[0], sum_pf=out[1], cgrf=cgrf, cgrf_var=cgrf_var, fn=fn_acc,
        log1m_ir=grids[:, :, 2].sum(axis=0).reshape(grid.shape), sum_ir=grids[:, :, 3].sum(axis=0).reshape(grid.shape),
        runs_done=total, seconds=seconds,
    )


def crash_runs(profiles, index: int, flight_id: int, frontal_area: float, planform_area: float, population, grid,
               params: ModelParams, seed: int, *, wind_uv=(0.0, 0.0), wind_hours_uv=None, n_runs: int | None = None):
    """Every crash run of one flight, as a table (for checks and diagnostics; the kernel's own code path).

    Columns: ``x0_m, y0_m, z0_m, vx0_ms, vy0_ms, vz0_ms`` (perturbed failure state), ``kdrag_per_m``,
    ``mass_kg``, ``wind_u_ms, wind_v_ms`` (at 120 m), ``x_m, y_m, t_s, vx_ms, vy_ms, vz_ms`` (impact),
    ``energy_j``, ``p_fatality``, ``cell`` (flat index on ``grid``, −1 outside).
    """
    import pandas as pd

    T = float(profiles.duration[index])
    K = int(n_runs if n_runs is not None else params.n_runs(np.array([T]))[0])
    per_run = wind_hours_uv is not None
    f = params.wind_speed_factor
    hours = np.ascontiguousarray(wind_hours_uv if per_run else np.zeros((1, 2)), dtype=np.float64) * f
    wind_uv = (wind_uv[0] * f, wind_uv[1] * f)
    buf = np.empty((17, K))
    cells = np.empty(K, dtype=np.int64)
    pfs = np.empty(K)
    fn_acc = np.zeros((1, params.fn_max))
    terms = np.empty((params.fn_max + _POISSON_TERMS + 1, K))
    sig = np.array([params.nav_sigma_h_m, params.nav_sigma_v_m, params.vel_sigma_h_ms, params.vel_sigma_v_ms])
    cdp = np.array([params.cd_mean, params.cd_sd, params.cd_min])
    table = _shear_table(params.shear_exponent, params.wind_ref_height_m)
    _draw_runs(np.int64(flight_id), np.uint64(seed), profiles.t0, profiles.p0, profiles.v, profiles.mass,
               profiles.seg_start[index], profiles.seg_end[index], T, K, float(frontal_area), float(wind_uv[0]),
               float(wind_uv[1]), np.ascontiguousarray(hours[:, 0]), np.ascontiguousarray(hours[:, 1]), per_run, sig,
               cdp, params.air_density_kgm3, buf, 0)
    _descend_buffer(buf, K, params.shear_exponent, params.wind_ref_height_m, params.gravity_ms2, table)
    _score_runs(0, K, float(planform_area), np.ascontiguousarray(population, dtype=np.float64).ravel(), grid.nrows,
                grid.ncols, grid.xmin, grid.ymax, grid.cell, params.fatality_a_j, params.fatality_b,
                1.0 - params.shelter_probability, buf, 0, cells, pfs, fn_acc, terms)
    cols = ["x0_m", "y0_m", "z0_m", "vx0_ms", "vy0_ms", "vz0_ms", "kdrag_per_m", "mass_kg", "wind_u_ms",
            "wind_v_ms", "x_m", "y_m", "t_s", "vx_ms", "vy_ms", "vz_ms"]
    df = pd.DataFrame({c: buf[i].copy() for i, c in enumerate(cols)})
    df["energy_j"] = 0.5 * df["mass_kg"] * (df["vx_ms"] ** 2 + df["vy_ms"] ** 2 + df["vz_ms"] ** 2)
    df["p_fatality"] = pfs
    df["cell"] = cells
    return df
