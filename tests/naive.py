"""Slow, obviously correct references for the tests: the counter-based random numbers of
docs/model.md §7 in plain Python integers (SplitMix64 finaliser, pair hash, run keys, draws)."""

from __future__ import annotations

MASK = (1 << 64) - 1
PHI = 0x9E3779B97F4A7C15
#: ASCII "demand", the demand domain of docs/model.md §7.
DEMAND_DOMAIN = 0x64656D616E64


def mix64(z: int) -> int:
    """SplitMix64 finaliser (Steele, Lea & Flood 2014)."""
    z &= MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def hash2(a: int, b: int) -> int:
    """mix64(mix64(a + φ) ⊕ (b φ + φ)) modulo 2⁶⁴."""
    return mix64(mix64(a + PHI) ^ ((b * PHI + PHI) & MASK))


def run_key(seed: int, flight: int, run: int) -> int:
    """Key of crash run ``run`` of flight ``flight``: hash2(hash2(seed, flight), run)."""
    return hash2(hash2(seed, flight), run)


def uniform(key: int, draw: int) -> float:
    """Draw ``draw`` of ``key``: (⌊mix64(key + (draw + 1) φ) / 2¹¹⌋ + ½) 2⁻⁵³."""
    return ((mix64(key + (draw + 1) * PHI) >> 11) + 0.5) * 2.0 ** -53


def demand_uniform(seed: int, flight: int, stream: int) -> float:
    """Demand draw ``stream`` of flight ``flight``: uniform(hash2(hash2(seed, DOMAIN), flight), stream)."""
    return uniform(hash2(hash2(seed, DEMAND_DOMAIN), flight), stream)


def _unxorshift(z: int, s: int) -> int:
    x = z
    for _ in range(64 // s + 1):
        x = z ^ (x >> s)
    return x & MASK


def unmix64(z: int) -> int:
    """The inverse of :func:`mix64` (a bijection of 64-bit integers)."""
    z = _unxorshift(z, 31)
    z = (z * pow(0x94D049BB133111EB, -1, 1 << 64)) & MASK
    z = _unxorshift(z, 27)
    z = (z * pow(0xBF58476D1CE4E5B9, -1, 1 << 64)) & MASK
    return _unxorshift(z, 30)


# ----------------------------------------------------------------------------- path estimators
# The NumPy estimators of stored runs as they stood before the estimator core
# (uastpr.risk.estimator.PathEstimator): bincounts over all runs at once, the histogram estimator
# only.  The core's histogram must equal them bit for bit (tests/test_estimator_core.py).

import numpy as np  # noqa: E402
from scipy.stats import poisson  # noqa: E402

from uastpr.physics.fatality import p_fatality  # noqa: E402
from uastpr.risk import estimator as _core  # noqa: E402


def area_weighted(pf, run_area_factor):
    """P(F) of stored runs times their crash area over |A_i| (``run_area_factor``; None or a
    run of factor 1: P(F) unchanged, bit for bit), as the kernel weights a glide's run."""
    return pf if run_area_factor is None else pf * np.asarray(run_area_factor, dtype=float)


def path_cell_ir(run_path, run_cell, pf, p_crash, planform_m2, n_runs, grid):
    """One flight's IR contribution R_I^i(j) per (path i, cell j) it reaches, from stored runs:
    ``(path, cell, r)`` with ``r = P(e|i)·|A_i| / (|G| K_i) · Σ_k 1[s_k ∈ G_j] P(F_k)`` (Blom Eq. (4.4)),
    sorted by path then cell; runs outside the grid (cell −1) are dropped."""
    run_path = np.asarray(run_path, dtype=np.int64)
    run_cell = np.asarray(run_cell, dtype=np.int64)
    inside = run_cell >= 0
    ncell = grid.nrows * grid.ncols
    uniq, inv = np.unique(run_path[inside] * ncell + run_cell[inside], return_inverse=True)
    s = np.bincount(inv, weights=np.asarray(pf, dtype=float)[inside])
    up, uc = np.divmod(uniq, ncell)
    A = np.asarray(planform_m2, dtype=float)
    K = np.asarray(n_runs, dtype=float)
    return up, uc, np.asarray(p_crash, dtype=float)[up] * A[up] / (grid.cell_area * K[up]) * s


def estimate_from_runs(run_path, run_cell, run_energy, n_paths: int, duration_s, n_runs, weight, planform_m2,
                       population, grid, *, failure_rate_per_h: float, fatality_a_j: float, fatality_b: float,
                       shelter_probability: float, fn_max: int, flight_id=None, seed: int = 0, run_area_factor=None):
    """Per-path p_crash, CGRf, its variance and FN, and the IR grids, from stored runs.

    With ``flight_id`` (per path) and ``seed``, also the replicate grids ``group_ir``
    (:func:`uastpr._core.run_group`; the runs of a path stored in run order, paths in order).
    ``run_area_factor``: each run's crash area over its path's |A_i| (a glide's own; None: 1).
    """
    run_path = np.asarray(run_path, dtype=np.int64)
    run_cell = np.asarray(run_cell, dtype=np.int64)
    T = np.asarray(duration_s, dtype=float)
    K = np.asarray(n_runs, dtype=float)
    w = np.asarray(weight, dtype=float)
    A = np.asarray(planform_m2, dtype=float)
    p_crash = _core.p_crash(failure_rate_per_h, T)
    pf = area_weighted(p_fatality(np.asarray(run_energy, dtype=float), fatality_a_j, fatality_b), run_area_factor)
    inside = run_cell >= 0
    dens = np.zeros(run_cell.size)
    dens[inside] = np.asarray(population, dtype=float).ravel()[run_cell[inside]] / grid.cell_area
    x = pf * dens
    sx = np.bincount(run_path, weights=x, minlength=n_paths)
    sx2 = np.bincount(run_path, weights=x * x, minlength=n_paths)
    cgrf, cgrf_var = _core.cgrf_estimate(p_crash, A, shelter_probability, sx, sx2, K)
    mu = dens * (1.0 - shelter_probability) * A[run_path] * pf
    fn = np.empty((n_paths, fn_max))
    for n in range(1, fn_max + 1):
        fn[:, n - 1] = np.bincount(run_path, weights=poisson.sf(n - 1, mu), minlength=n_paths) * p_crash / K
    # IR: per (path, cell) contributions of one flight, then log1p per path and cell
    ncell = grid.nrows * grid.ncols
    up, uc, r = path_cell_ir(run_path, run_cell, pf, p_crash, A, K, grid)
    log1m = np.bincount(uc, weights=w[up] * np.log1p(-r), minlength=ncell).reshape(grid.shape)
    lin = np.bincount(uc, weights=w[up] * r, minlength=ncell).reshape(grid.shape)
    group_ir = None
    if flight_id is not None:
        if np.any(np.diff(run_path) < 0):
            raise ValueError("stored runs must be in path order to place them in the replicate groups")
        first = np.concatenate([[0], np.cumsum(np.bincount(run_path, minlength=n_paths))[:-1]])
        k = np.arange(run_path.size) - first[run_path]
        g = _core.run_group(seed, np.asarray(flight_id, dtype=np.int64)[run_path], k)
        term = (w * p_crash * A / (grid.cell_area * K))[run_path] * pf
        group_ir = np.bincount(g[inside] * ncell + run_cell[inside], weights=term[inside],
                               minlength=_core.N_GROUPS * ncell).reshape(_core.N_GROUPS, *grid.shape)
    return {"p_crash": p_crash, "cgrf": cgrf, "cgrf_var": cgrf_var, "fn": fn, "log1m_ir": log1m, "sum_ir": lin,
            "group_ir": group_ir,
            "n_outside": np.bincount(run_path, weights=~inside, minlength=n_paths).astype(np.int64),
            "sum_pf": np.bincount(run_path, weights=pf, minlength=n_paths)}




def track_density(runs: dict, density, grid, piece_m: float, nav_sigma: float = 0.0, nav_dx=None,
                  nav_dy=None) -> np.ndarray:
    """Per stored run, the density (per m², ``density`` per flat cell) the track estimator scores
    it with: the length-weighted mean over the cells of its piece of footprint; for a point
    footprint its cell (0 outside), or with ``nav_sigma`` > 0 the mean over N(impact − (``nav_dx``,
    ``nav_dy``), σ² I) by the normal's cell integrals (scipy's CDF, 8 σ each way); one run at a
    time in Python."""
    from scipy.stats import norm

    flat = np.asarray(density, dtype=float).ravel()
    dens2 = flat.reshape(grid.nrows, grid.ncols)
    out = np.zeros(runs["run_cell"].size)
    for q in range(out.size):
        x0, y0, x1, y1, at = (float(runs[k][q]) for k in _core.LINE_ARRAYS)
        if x0 == x1 and y0 == y1 and nav_sigma > 0.0:
            ux, uy, h = x0 - float(nav_dx[q]), y0 - float(nav_dy[q]), 8.0 * nav_sigma
            c0 = max(int(np.floor((ux - h - grid.xmin) / grid.cell)), 0)
            c1 = min(int(np.floor((ux + h - grid.xmin) / grid.cell)) + 1, grid.ncols)
            r0 = max(int(np.floor((grid.ymax - (uy + h)) / grid.cell)), 0)
            r1 = min(int(np.floor((grid.ymax - (uy - h)) / grid.cell)) + 1, grid.nrows)
            if c1 <= c0 or r1 <= r0:
                continue
            wx = np.diff(norm.cdf(grid.xmin + np.arange(c0, c1 + 1) * grid.cell, ux, nav_sigma))
            wy = -np.diff(norm.cdf(grid.ymax - np.arange(r0, r1 + 1) * grid.cell, uy, nav_sigma))
            out[q] = float(np.sum(np.outer(wy, wx) * dens2[r0:r1, c0:c1]))
            continue
        if x0 == x1 and y0 == y1:
            c = int(runs["run_cell"][q])
            out[q] = flat[c] if c >= 0 else 0.0
            continue
        cells, frac = _core.line_cells(_core._piece(x0, y0, x1, y1, at, piece_m), grid)
        out[q] = float(np.sum(frac * flat[cells]))
    return out
