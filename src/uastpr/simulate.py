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
size, job order or thread count.  The chunk's grids are sums over flights done in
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
        return -np.expm1(-self.failure_rate_per_h * duration_s / 3600.0)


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
def _poisson_tails(mu, fn_acc, f, terms):
    """Add P(Poisson(mu) >= n) for n = 1..fn_max to ``fn_acc[f, n-1]``.

    n = 1 is ``−expm1(−μ)``; n ≥ 2 sums the pmf backwards from the largest term kept: terms
    beyond n = fn_max are added while they exceed 1e-17 of the fn_max term (at most 30), so the
    relative truncation error of every tail is below about 1e-16.  ``terms`` is scratch of
    length ≥ fn_max + 31.
    """
    n_max = fn_acc.shape[1]
    if mu <= 0.0:
        return
    em = math.expm1(-mu)
    fn_acc[f, 0] -= em
    if n_max == 1:
        return
    term = 1.0 + em  # exp(-mu)
    terms[0] = term
    for m in range(1, n_max + 1):
        term = term * mu * _INV[m]
        terms[m] = term
    top = n_max
    floor = terms[n_max] * 1e-17
    while top < n_max + _POISSON_TERMS and term > floor and term > 0.0:
        top += 1
        term = term * mu * _INV[top]
        terms[top] = term
    tail = 0.0
    for m in range(top, 1, -1):
        tail += terms[m]
        if m <= n_max:
            fn_acc[f, m - 1] += tail


@njit
def _flight(i, fid, seed, t0, p0, vel, mass, s0, s1, T, K, frontal, planform, wind_u, wind_v, hours_u, hours_v,
            per_run_wind, pop, nrows, ncols, xmin, ymax, cell, sig, cdp, rho_air, g, alpha, zref, table, fa, fb,
            unshelt, buf, cells, pfs, fn_acc, terms):
    """Runs of one flight: fills ``cells``/``pfs`` (impact cell, -1 outside; P(F)) and FN sums.

    Returns (n_outside, Σ P(F), Σ X, Σ X²) with X = P(F)·ρ.
    """
    sh, sv, svh, svv = sig[0], sig[1], sig[2], sig[3]
    cd_mean, cd_sd, cd_min = cdp[0], cdp[1], cdp[2]
    masses = buf[7]
    for k in range(K):
        key = rng.run_key(seed, fid, k)
        t = rng.uniform(key, DRAW_FAILURE_TIME) * T
        x, y, z, vx, vy, vz, m = _state_at(t0, p0, vel, mass, s0, s1, t)
        e1, e2 = rng.normal_pair(key, DRAW_STATE)
        e3, e4 = rng.normal_pair(key, DRAW_STATE + 2)
        e5, e6 = rng.normal_pair(key, DRAW_STATE + 4)
        buf[0, k] = x + sh * e1
        buf[1, k] = y + sh * e2
        buf[2, k] = max(z + sv * e3, 0.0)
        buf[3, k] = vx + svh * e4
        buf[4, k] = vy + svh * e5
        buf[5, k] = vz + svv * e6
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
        buf[6, k] = cd * frontal * rho_air / (2.0 * m)
        masses[k] = m
        if per_run_wind:
            h = min(int(rng.uniform(key, DRAW_WIND_HOUR) * hours_u.size), hours_u.size - 1)
            buf[8, k] = hours_u[h]
            buf[9, k] = hours_v[h]
        else:
            buf[8, k] = wind_u
            buf[9, k] = wind_v
    out = buf[10:16].T  # (K_max, 6) view: x, y, t, vx, vy, vz
    _descend_many(buf[0, :K], buf[1, :K], buf[2, :K], buf[3, :K], buf[4, :K], buf[5, :K], buf[6, :K],
                  buf[8, :K], buf[9, :K], alpha, zref, g, table, out[:K])
    n_out = 0
    s_pf = 0.0
    s_x = 0.0
    s_x2 = 0.0
    area = cell * cell
    for k in range(K):
        xi = out[k, 0]
        yi = out[k, 1]
        e = 0.5 * masses[k] * (out[k, 3] ** 2 + out[k, 4] ** 2 + out[k, 5] ** 2)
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
            _poisson_tails(dens * unshelt * planform * pf, fn_acc, i, terms)
        else:
            cells[k] = -1
            n_out += 1
    return n_out, s_pf, s_x, s_x2


@jit(parallel=True)
def _simulate(fids, weight, seed, t0, p0, vel, mass, seg_start, seg_end, T, K, p_crash, frontal, planform,
              wind_u, wind_v, hours_u, hours_v, per_run_wind, pop, nrows, ncols, xmin, ymax, cell, sig, cdp,
              rho_air, g_acc, alpha, zref, table, fa, fb, unshelt, n_blocks, fn_max,
              out_nout, out_spf, out_sx, out_sx2, fn_acc, grids):
    n = fids.size
    kmax = int(K.max()) if n > 0 else 1
    for b in numba.prange(n_blocks):
        lo = b * n // n_blocks
        hi = (b + 1) * n // n_blocks
        buf = np.empty((16, kmax))
        cells = np.empty(kmax, dtype=np.int64)
        pfs = np.empty(kmax)
        terms = np.empty(fn_max + _POISSON_TERMS + 1)
        g = grids[b]
        for i in range(lo, hi):
            Ki = K[i]
            nout, spf, sx, sx2 = _flight(i, fids[i], seed, t0, p0, vel, mass, seg_start[i], seg_end[i], T[i], Ki,
                                         frontal[i], planform[i], wind_u[i], wind_v[i], hours_u, hours_v,
                                         per_run_wind, pop, nrows, ncols, xmin, ymax, cell, sig, cdp, rho_air, g_acc,
                                         alpha, zref, table, fa, fb, unshelt, buf, cells, pfs, fn_acc, terms)
            out_nout[i] = nout
            out_spf[i] = spf
            out_sx[i] = sx
            out_sx2[i] = sx2
            # per-cell sums of P(F) for this flight (runs sorted by cell), then log1p of its IR
            # contribution; the grid holds (Σ w log1p(−R), Σ w R) side by side, one cache line a cell
            coef = p_crash[i] * planform[i] / (cell * cell * Ki)
            w = weight[i]
            order = np.argsort(cells[:Ki])
            k = 0
            while k < Ki:
                c = cells[order[k]]
                acc = 0.0
                while k < Ki and cells[order[k]] == c:
                    acc += pfs[order[k]]
                    k += 1
                if c >= 0:
                    r = coef * acc
                    g[c, 0] += w * math.log1p(-r)
                    g[c, 1] += w * r
            for n_ in range(fn_max):
                fn_acc[i, n_] *= p_crash[i] / Ki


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
    grids = np.zeros((blocks, ncell, 2))
    fn_acc = np.zeros((n, params.fn_max))
    out = [np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n), np.zeros(n)]
    sig = np.array([params.nav_sigma_h_m, params.nav_sigma_v_m, params.vel_sigma_h_ms, params.vel_sigma_v_ms])
    cdp = np.array([params.cd_mean, params.cd_sd, params.cd_min])
    table = _shear_table(params.shear_exponent, params.wind_ref_height_m)
    args_common = (np.uint64(seed), profiles.t0, profiles.p0, profiles.v, profiles.mass)
    frontal = np.ascontiguousarray(frontal_area, dtype=np.float64)
    planform = np.ascontiguousarray(planform_area, dtype=np.float64)
    weight = np.ascontiguousarray(weight, dtype=np.float64)
    popf = np.ascontiguousarray(population, dtype=np.float64).ravel()
    total = int(K.sum())
    start = time.perf_counter()
    done = 0
    step = max(1, -(-n // progress_batches))
    for lo in range(0, n, step):  # batches only for progress reports; each flight's result is unchanged
        sl = slice(lo, min(lo + step, n))
        _simulate(flight_id[sl], weight[sl], *args_common, profiles.seg_start[sl], profiles.seg_end[sl], T[sl],
                  K[sl], p_crash[sl], frontal[sl], planform[sl], wu[sl], wv[sl], np.ascontiguousarray(hours[:, 0]),
                  np.ascontiguousarray(hours[:, 1]), per_run, popf, grid.nrows, grid.ncols, grid.xmin, grid.ymax,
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
    planform = np.asarray(planform_area, dtype=np.float64)
    c = p_crash * planform * (1.0 - params.shelter_probability)
    cgrf = c * out[2] / K
    mean_x = out[2] / K
    var_x = np.where(K > 1, (out[3] - K * mean_x ** 2) / np.maximum(K - 1, 1), 0.0)
    cgrf_var = c ** 2 * np.maximum(var_x, 0.0) / K
    return ChunkResult(
        flight_id=flight_id, weight=np.asarray(weight, dtype=np.float64), duration_s=T, p_crash=p_crash,
        n_runs=K, n_outside=out[0], sum_pf=out[1], cgrf=cgrf, cgrf_var=cgrf_var, fn=fn_acc,
        log1m_ir=grids[:, :, 0].sum(axis=0).reshape(grid.shape), sum_ir=grids[:, :, 1].sum(axis=0).reshape(grid.shape),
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
    buf = np.empty((16, K))
    cells = np.empty(K, dtype=np.int64)
    pfs = np.empty(K)
    fn_acc = np.zeros((1, params.fn_max))
    terms = np.empty(params.fn_max + _POISSON_TERMS + 1)
    sig = np.array([params.nav_sigma_h_m, params.nav_sigma_v_m, params.vel_sigma_h_ms, params.vel_sigma_v_ms])
    cdp = np.array([params.cd_mean, params.cd_sd, params.cd_min])
    table = _shear_table(params.shear_exponent, params.wind_ref_height_m)
    _flight(0, np.int64(flight_id), np.uint64(seed), profiles.t0, profiles.p0, profiles.v, profiles.mass,
            profiles.seg_start[index], profiles.seg_end[index], T, K, float(frontal_area), float(planform_area),
            float(wind_uv[0]), float(wind_uv[1]), np.ascontiguousarray(hours[:, 0]), np.ascontiguousarray(hours[:, 1]),
            per_run, np.ascontiguousarray(population, dtype=np.float64).ravel(), grid.nrows, grid.ncols, grid.xmin,
            grid.ymax, grid.cell, sig, cdp, params.air_density_kgm3, params.gravity_ms2, params.shear_exponent,
            params.wind_ref_height_m, table, params.fatality_a_j, params.fatality_b,
            1.0 - params.shelter_probability, buf, cells, pfs, fn_acc, terms)
    cols = ["x0_m", "y0_m", "z0_m", "vx0_ms", "vy0_ms", "vz0_ms", "kdrag_per_m", "mass_kg", "wind_u_ms",
            "wind_v_ms", "x_m", "y_m", "t_s", "vx_ms", "vy_ms", "vz_ms"]
    df = pd.DataFrame({c: buf[i].copy() for i, c in enumerate(cols)})
    df["energy_j"] = 0.5 * df["mass_kg"] * (df["vx_ms"] ** 2 + df["vy_ms"] ** 2 + df["vz_ms"] ** 2)
    df["p_fatality"] = pfs
    df["cell"] = cells
    return df
