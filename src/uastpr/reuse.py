"""Estimators from stored crash runs (He simulations, and Experiment III without re-simulating).

A He simulation stores every run's path index, impact cell and impact energy, and takes its
per-path estimates from them with this module.  Changing the
failure rate only rescales ``P(e|i)``; changing the fatality model (a, b) only changes
``P(F|E)`` of each stored energy; neither moves a descent.  This module applies the
estimators of :mod:`uastpr.simulate` to the stored runs with NumPy, so such a sweep needs
no crash simulation job.  With unchanged parameters it reproduces the kernel's per-path
results to rounding (tested).  The stored runs hold impact cells, not densities: the
``population`` given is read at estimation time, the exposed one for a spatial shelter
(:func:`uastpr.shelter.population_at_risk`).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import poisson

from . import simulate
from .fatality import p_fatality

#: The model keys the estimators apply to stored runs: a variant that changes only these
#: reuses the runs (they move no descent).
REUSABLE_MODEL_KEYS = ("failure_rate_per_h", "fatality_a_j", "fatality_b", "shelter")


def estimator_model(model: dict) -> dict:
    """The keywords of the estimators (:func:`estimate_from_runs`, :class:`RunEstimator`,
    :func:`uastpr.route_profile.route_profiles`) from the ``model`` config section:
    ``shelter_probability`` is :func:`uastpr.shelter.kernel_constant` of ``model.shelter`` (0 for
    a spatial shelter, whose P(S) is then in the exposed population the caller passes)."""
    from .shelter import kernel_constant

    return {"failure_rate_per_h": model["failure_rate_per_h"], "fatality_a_j": model["fatality_a_j"],
            "fatality_b": model["fatality_b"], "shelter_probability": kernel_constant(model["shelter"])}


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
    (:func:`uastpr.simulate.run_group`; the runs of a path stored in run order, paths in order).
    ``run_area_factor``: each run's crash area over its path's |A_i| (a glide's own; None: 1).
    """
    run_path = np.asarray(run_path, dtype=np.int64)
    run_cell = np.asarray(run_cell, dtype=np.int64)
    T = np.asarray(duration_s, dtype=float)
    K = np.asarray(n_runs, dtype=float)
    w = np.asarray(weight, dtype=float)
    A = np.asarray(planform_m2, dtype=float)
    p_crash = simulate.p_crash(failure_rate_per_h, T)
    pf = area_weighted(p_fatality(np.asarray(run_energy, dtype=float), fatality_a_j, fatality_b), run_area_factor)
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


class RunEstimator:
    """:func:`estimate_from_runs` over the stored runs taken block by block (He path jobs), so that
    memory does not grow with the run count: the result equals ``estimate_from_runs`` on all runs
    at once, bit for bit.

    :meth:`add` takes consecutive blocks of runs in path and run order (a path's runs may span
    blocks; any block size).  Every sum is continued in the order ``estimate_from_runs`` takes
    it (``np.add.at`` is unbuffered and adds in index order, as ``np.bincount`` does from 0):
    per path in run order; per (path, cell) ``Σ P(F)`` in run order, held in a per-cell array
    while the path is open and turned into ``log1p(−R)`` and ``R`` terms when its last run is
    added; per cell of the grids in path order (cells of a path in increasing order); per
    replicate bin in run order.  Memory: ~130 bytes per run of a block, plus 13 float64 grids.
    """

    def __init__(self, n_paths: int, duration_s, n_runs, weight, planform_m2, population, grid, *,
                 failure_rate_per_h: float, fatality_a_j: float, fatality_b: float, shelter_probability: float,
                 fn_max: int, flight_id=None, seed: int = 0):
        self.n_paths, self.grid, self.seed, self.fn_max = int(n_paths), grid, seed, int(fn_max)
        self.T = np.asarray(duration_s, dtype=float)
        self.K = np.asarray(n_runs, dtype=float)
        self.Ki = np.asarray(n_runs, dtype=np.int64)
        self.w = np.asarray(weight, dtype=float)
        self.A = np.asarray(planform_m2, dtype=float)
        self.a, self.b, self.shelter = fatality_a_j, fatality_b, shelter_probability
        self.p_crash = simulate.p_crash(failure_rate_per_h, self.T)
        self.pop = np.asarray(population, dtype=float).ravel()
        self.ncell = grid.nrows * grid.ncols
        self.flight_id = None if flight_id is None else np.asarray(flight_id, dtype=np.int64)
        n = self.n_paths
        self.sx, self.sx2, self.sum_pf = np.zeros(n), np.zeros(n), np.zeros(n)
        self.n_outside = np.zeros(n)
        self.fn = np.zeros((n, self.fn_max))
        self.log1m, self.lin = np.zeros(self.ncell), np.zeros(self.ncell)
        self.group = None if flight_id is None else np.zeros(simulate.N_GROUPS * self.ncell)
        self.path_pf = np.zeros(self.ncell)   # Σ P(F) per cell of the open path
        self.path_cells: list[np.ndarray] = []  # the cells the open path touched, block by block
        self.seen = np.zeros(n, dtype=np.int64)  # runs added per path
        self.open = 0  # the path whose runs come next

    def add(self, run_path, run_cell, run_energy, run_area_factor=None) -> None:
        """The next block of runs: path index, impact cell (−1 outside), energy (J) and crash area
        over |A_i| (None: 1) per run."""
        run_path = np.asarray(run_path, dtype=np.int64)
        run_cell = np.asarray(run_cell, dtype=np.int64)
        if run_path.size == 0:
            return
        if run_path[0] < self.open or np.any(np.diff(run_path) < 0):
            raise ValueError("stored runs must be in path order to place them in the replicate groups")
        pf = area_weighted(p_fatality(np.asarray(run_energy, dtype=float), self.a, self.b), run_area_factor)
        inside = run_cell >= 0
        dens = np.zeros(run_cell.size)
        dens[inside] = self.pop[run_cell[inside]] / self.grid.cell_area
        x = pf * dens
        np.add.at(self.sx, run_path, x)
        np.add.at(self.sx2, run_path, x * x)
        mu = dens * (1.0 - self.shelter) * self.A[run_path] * pf
        for n in range(1, self.fn_max + 1):
            np.add.at(self.fn[:, n - 1], run_path, poisson.sf(n - 1, mu=mu))
        np.add.at(self.n_outside, run_path, ~inside)
        np.add.at(self.sum_pf, run_path, pf)
        paths, starts = np.unique(run_path, return_index=True)
        if self.group is not None:
            first = np.repeat(starts - self.seen[paths], np.diff(np.append(starts, run_path.size)))
            k = np.arange(run_path.size) - first
            g = simulate.run_group(self.seed, self.flight_id[run_path], k)
            term = (self.w * self.p_crash * self.A / (self.grid.cell_area * self.K))[run_path] * pf
            np.add.at(self.group, g[inside] * self.ncell + run_cell[inside], term[inside])
        ends = np.append(starts[1:], run_path.size)
        for p, lo, hi in zip(paths, starts, ends):
            self._path_runs(int(p), run_cell[lo:hi], pf[lo:hi], inside[lo:hi])

    def _path_runs(self, p: int, cell, pf, inside) -> None:
        while self.open < p:  # paths without runs in between (K ≥ 1, so only on bad input)
            self._close()
        np.add.at(self.path_pf, cell[inside], pf[inside])
        self.path_cells.append(np.unique(cell[inside]))
        self.seen[p] += cell.size
        if self.seen[p] > self.Ki[p]:
            raise ValueError(f"path {p}: more stored runs than its n_runs ({self.Ki[p]})")
        if self.seen[p] == self.Ki[p]:
            self._close()

    def _close(self) -> None:
        p = self.open
        cells = np.unique(np.concatenate(self.path_cells)) if self.path_cells else np.zeros(0, dtype=np.int64)
        r = self.p_crash[p] * self.A[p] / (self.grid.cell_area * self.K[p]) * self.path_pf[cells]
        np.add.at(self.log1m, cells, self.w[p] * np.log1p(-r))
        np.add.at(self.lin, cells, self.w[p] * r)
        self.path_pf[cells] = 0.0
        self.path_cells = []
        self.open += 1

    def result(self) -> dict:
        """The estimates of :func:`estimate_from_runs` (every path's runs must have been added)."""
        if self.open != self.n_paths or np.any(self.seen != self.Ki):
            raise ValueError(f"runs of {self.n_paths - self.open} of {self.n_paths} paths are missing")
        cgrf, cgrf_var = simulate.cgrf_estimate(self.p_crash, self.A, self.shelter, self.sx, self.sx2, self.K)
        fn = np.empty_like(self.fn)
        for n in range(self.fn_max):  # as estimate_from_runs rounds it
            fn[:, n] = self.fn[:, n] * self.p_crash / self.K
        shape = self.grid.shape
        return {"p_crash": self.p_crash, "cgrf": cgrf, "cgrf_var": cgrf_var, "fn": fn,
                "log1m_ir": self.log1m.reshape(shape), "sum_ir": self.lin.reshape(shape),
                "group_ir": None if self.group is None else self.group.reshape(simulate.N_GROUPS, *shape),
                "n_outside": self.n_outside.astype(np.int64), "sum_pf": self.sum_pf}
