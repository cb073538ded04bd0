"""Estimators from stored crash runs (He simulations, and Experiment III without re-simulating).

A He simulation stores every run's path index, impact cell and impact energy, and takes its
per-path estimates from them with this module.  Changing the
failure rate only rescales ``P(e|i)``; changing the fatality model (a, b) only changes
``P(F|E)`` of each stored energy; neither moves a descent.  This module applies the
estimators of :mod:`uastpr.simulate` to the stored runs with NumPy, so such a sweep needs
no crash simulation job.  With unchanged parameters it reproduces the kernel's per-path
results to rounding (tested).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import poisson

from . import simulate
from .fatality import p_fatality

#: The model keys the estimators apply to stored runs: a variant that changes only these
#: reuses the runs (they move no descent).
REUSABLE_MODEL_KEYS = ("failure_rate_per_h", "fatality_a_j", "fatality_b", "shelter_probability")


def _he_sensitivity_parameters() -> tuple[str, ...]:
    from .config import load_schema

    he = load_schema()["properties"]["demand"]["properties"]["he"]["properties"]
    return tuple(he["sensitivity"]["properties"])


#: He Experiment III's parameters (the schema's ``demand.he.sensitivity`` keys), and the two
#: groups they fall in: those that reuse the base simulation's stored runs and those that
#: re-simulate the descents (rule ``reuse_he_runs`` / ``simulate_he_sensitivity``).
HE_SENSITIVITY_PARAMETERS = _he_sensitivity_parameters()
HE_SENSITIVITY_REUSED = tuple(p for p in HE_SENSITIVITY_PARAMETERS if p in REUSABLE_MODEL_KEYS)
HE_SENSITIVITY_RESIMULATED = tuple(p for p in HE_SENSITIVITY_PARAMETERS if p not in REUSABLE_MODEL_KEYS)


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
                       shelter_probability: float, fn_max: int, flight_id=None, seed: int = 0):
    """Per-path p_crash, CGRf, its variance and FN, and the IR grids, from stored runs.

    With ``flight_id`` (per path) and ``seed``, also the replicate grids ``group_ir``
    (:func:`uastpr.simulate.run_group`; the runs of a path stored in run order, paths in order).
    """
    run_path = np.asarray(run_path, dtype=np.int64)
    run_cell = np.asarray(run_cell, dtype=np.int64)
    T = np.asarray(duration_s, dtype=float)
    K = np.asarray(n_runs, dtype=float)
    w = np.asarray(weight, dtype=float)
    A = np.asarray(planform_m2, dtype=float)
    p_crash = simulate.p_crash(failure_rate_per_h, T)
    pf = p_fatality(np.asarray(run_energy, dtype=float), fatality_a_j, fatality_b)
    inside = run_cell >= 0
    dens = np.zeros(run_cell.size)
    dens[inside] = np.asarray(population, dtype=float).ravel()[run_cell[inside]] / grid.cell_area
    x = pf * dens
    sx = np.bincount(run_path, weights=x, minlength=n_paths)
    sx2 = np.bincount(run_path, weights=x * x, minlength=n_paths)
    cgrf, cgrf_var = simulate.cgrf_estimate(p_crash, A, shelter_probability, sx, sx2, K)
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
        g = simulate.run_group(seed, np.asarray(flight_id, dtype=np.int64)[run_path], k)
        term = (w * p_crash * A / (grid.cell_area * K))[run_path] * pf
        group_ir = np.bincount(g[inside] * ncell + run_cell[inside], weights=term[inside],
                               minlength=simulate.N_GROUPS * ncell).reshape(simulate.N_GROUPS, *grid.shape)
    return {"p_crash": p_crash, "cgrf": cgrf, "cgrf_var": cgrf_var, "fn": fn, "log1m_ir": log1m, "sum_ir": lin,
            "group_ir": group_ir,
            "n_outside": np.bincount(run_path, weights=~inside, minlength=n_paths).astype(np.int64),
            "sum_pf": np.bincount(run_path, weights=pf, minlength=n_paths)}
