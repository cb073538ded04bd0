"""The contour interval of the smoothed estimator (docs/model.md §6.6, §6.7): neighbouring cells'
errors are correlated by the kernel, ρ(Δ) = c(Δr) c(Δc)/c(0)²; the bivariate normal CDF; the
groups' empirical correlation against ρ; and the correlated SE against the spread of the area
above a level over repeated smoothed Monte Carlos of a known field, where the independent-cell
SE is too narrow."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import ndtr
from scipy.stats import multivariate_normal, norm

from uastpr.physics.grid import Grid
from uastpr.risk.indicators import compute
from uastpr.risk.intervals import (
    bvn_cdf,
    cell_variance,
    contour_se,
    group_correlation,
    kernel_correlation,
)

G = 10
CELL = 5.0
SIGMA = 3.68  # model.nav_sigma_h_m
SUB = 5       # lattice points of the run centres per cell and axis


def test_bivariate_normal_cdf_matches_scipy():
    """:func:`bvn_cdf` against scipy's multivariate normal CDF on random points, for ρ in each
    branch of Genz's method (|ρ| < 0.3, < 0.75, < 0.925, ≥ 0.925, both signs): to 1e-7."""
    rng = np.random.default_rng(0)
    for rho in (-0.97, -0.8, -0.5, -0.1, 0.0, 0.2, 0.45, 0.67, 0.8, 0.93, 0.99):
        x, y = rng.normal(0, 2.0, 25), rng.normal(0, 2.0, 25)
        ref = [multivariate_normal(cov=[[1.0, rho], [rho, 1.0]]).cdf([a, b]) for a, b in zip(x, y)]
        np.testing.assert_allclose(bvn_cdf(x, y, rho), ref, rtol=0, atol=1e-7, err_msg=str(rho))
    np.testing.assert_allclose(bvn_cdf(x, y, 0.0), ndtr(x) * ndtr(y), rtol=0, atol=1e-15)


def test_kernel_correlation_is_the_overlap_of_the_cell_integrals():
    """ρ(Δ) in closed form equals c(Δr)c(Δc)/c(0)² with c(d) = ∫ w_0 w_d by quadrature; at
    σ_H = 3.68 m on 5 m cells ρ(1) = 0.672, ρ(2) = 0.203, ρ(3) = 0.027, ρ(1, 1) = 0.451; offsets
    in one half-plane only; σ_H = 0 (the histogram): no correlated pairs."""
    def w(u, d):
        return norm.cdf(((d + 1) * CELL - u) / SIGMA) - norm.cdf((d * CELL - u) / SIGMA)

    c = [quad(lambda u, d=d: w(u, 0) * w(u, d), -60, 80, limit=200)[0] for d in range(4)]
    rho = kernel_correlation(SIGMA, CELL)
    for (dr, dc), r in rho.items():
        assert dr > 0 or dc > 0
        if max(dr, abs(dc)) <= 3:
            assert r == pytest.approx(c[dr] * c[abs(dc)] / c[0] ** 2, rel=1e-9, abs=1e-15)
    assert [round(rho[(0, d)], 3) for d in (1, 2, 3)] == [0.672, 0.203, 0.027]
    assert rho[(1, 0)] == rho[(0, 1)] and rho[(1, 1)] == pytest.approx(0.451, abs=1e-3)
    assert min(rho.values()) >= 1e-4 and max(max(dr, abs(dc)) for dr, dc in rho) == 4 and len(rho) == 34
    assert kernel_correlation(0.0, CELL) == {}


def test_correlated_contour_variance_is_the_sum_over_all_pairs():
    """On a 7 × 9 grid, :func:`contour_se` with ρ is Σ_j Σ_k a_j a_k [Φ₂(z_j, z_k; ρ_jk) − p_j p_k]
    summed naively over all pairs of cells (scipy's Φ₂, ρ_jk = ρ(Δ) in either direction, 1 on the
    diagonal where the term is p_j (1 − p_j)): no pair missed or counted twice, none across the
    grid's edges."""
    from uastpr.risk.intervals import p_above

    rng = np.random.default_rng(5)
    ny, nx, level = 7, 9, 1e-6
    ir = rng.uniform(0.6e-6, 1.4e-6, (ny, nx))
    v = (rng.uniform(0.05, 0.3, (ny, nx)) * ir) ** 2
    a = rng.uniform(0, 2, (ny, nx))
    rho = kernel_correlation(SIGMA, CELL)
    p = p_above(ir, v, level, G - 1).ravel()
    z = norm.ppf(p)
    cells = [(r, c) for r in range(ny) for c in range(nx)]
    total = 0.0
    for j, (r1, c1) in enumerate(cells):
        for k, (r2, c2) in enumerate(cells):
            d = (r2 - r1, c2 - c1) if (r2 - r1, c2 - c1) in rho else (r1 - r2, c1 - c2)
            if j == k:
                total += a[r1, c1] ** 2 * p[j] * (1 - p[j])
            elif d in rho:
                phi2 = multivariate_normal(cov=[[1.0, rho[d]], [rho[d], 1.0]]).cdf([z[j], z[k]])
                total += a[r1, c1] * a[r2, c2] * (phi2 - p[j] * p[k])
    assert contour_se(ir, v, level, G - 1, {"a": a}, rho)["a"] == pytest.approx(np.sqrt(total), rel=1e-6)


def _lattice_weights(n_cells):
    """(n_cells·SUB, n_cells): the 1-D cell integrals of N(u_b, σ_H²) at the lattice's run
    centres u_b (the smoothed estimator's W, ``estimator._axis_weights``, untruncated)."""
    u = (np.arange(n_cells * SUB) + 0.5) * CELL / SUB
    F = ndtr((np.arange(n_cells + 1)[None, :] * CELL - u[:, None]) / SIGMA)
    return F[:, 1:] - F[:, :-1]


def _smoothed_monte_carlo(rng, density, n_runs, wx, wy):
    """One smoothed Monte Carlo: ``n_runs`` runs with centres u_k drawn from ``density`` (on the
    lattice, rows × columns) and P(F) ~ U(0, 1), each adding P(F_k) W_j(u_k) to every cell j of
    its group's grid (G groups of n_runs/G), scaled so that E[sum form] is :func:`_truth`'s.
    Returns (G, rows, cols)."""
    p = density.ravel() / density.sum()
    cdf = np.cumsum(p)
    out = np.empty((G, wy.shape[1], wx.shape[1]))
    m = n_runs // G
    for g in range(G):
        b = np.minimum(np.searchsorted(cdf, rng.uniform(size=m)), p.size - 1)
        s = np.bincount(b, weights=rng.uniform(size=m), minlength=p.size).reshape(density.shape)
        out[g] = wy.T @ s @ wx
    return out * (2.0 / n_runs)


def _truth(density, wx, wy):
    """E[sum form] per cell of :func:`_smoothed_monte_carlo`: Σ_b π_b W_j(u_b) (E[P] = ½, scale 2/n)."""
    return wy.T @ (density / density.sum()) @ wx


def _repeat(density, ny, nx, hits, reps, seed):
    """Per repetition of a smoothed Monte Carlo of ``density`` on ny × nx cells, the level at a
    quarter of the true maximum and the runs such that a cell at the level holds about ``hits``
    run centres (the grids scaled to put the level at IR 1e-6): the cells above the level, their
    SE with ρ (:func:`kernel_correlation`) and without (cells independent), and the groups'
    pooled correlation of the cells one column, one row and one diagonal apart near the level."""
    wx, wy = _lattice_weights(nx), _lattice_weights(ny)
    truth = _truth(density, wx, wy)
    level = 0.25 * truth.max()
    n_runs = G * int(round(hits / level / G))  # E[centres in cell j] ≈ n_runs · truth_j
    near = np.abs(truth - level) < 0.5 * level
    rho = kernel_correlation(SIGMA, CELL)
    one = {"cells": np.ones((ny, nx))}
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(reps):
        groups = _smoothed_monte_carlo(rng, density, n_runs, wx, wy) * (1e-6 / level)
        ir = -np.expm1(-groups.sum(axis=0))
        v = cell_variance(groups)
        corr = group_correlation(groups, near, ((0, 1), (1, 0), (1, 1)))
        out.append([float((ir > 1e-6).sum()), contour_se(ir, v, 1e-6, G - 1, one, rho)["cells"],
                    contour_se(ir, v, 1e-6, G - 1, one)["cells"], *corr])
    return np.array(out)


def _ramp(ny, nx):
    """A density rising linearly along the columns, the same in every row."""
    return np.broadcast_to((np.arange(nx * SUB) + 0.5)[None, :], (ny * SUB, nx * SUB)).copy()


def _disc(ny, nx):
    """A density falling as a Gaussian bump from the grid's centre (a round contour)."""
    y, x = np.mgrid[0:ny * SUB, 0:nx * SUB] + 0.5
    r2 = (x - nx * SUB / 2) ** 2 + (y - ny * SUB / 2) ** 2
    return np.exp(-r2 / (2 * (0.25 * nx * SUB) ** 2))


def test_group_correlation_of_neighbouring_cells_is_the_kernels():
    """The groups' correlation of neighbouring cells near the level, pooled over 60 smoothed
    Monte Carlos of a ramp, is the analytic ρ: 0.672 for one column or one row, 0.451 for a
    diagonal (to 0.02)."""
    r = _repeat(_ramp(24, 60), 24, 60, 30.0, 60, 3)
    rho = kernel_correlation(SIGMA, CELL)
    emp = r[:, 3:].mean(axis=0)
    np.testing.assert_allclose(emp, [rho[(0, 1)], rho[(1, 0)], rho[(1, 1)]], atol=0.02)


@pytest.mark.parametrize("shape, n_cells, hits", [
    # the two ramps are repeated Monte Carlo studies of 10-15 s each: the slow tier's
    pytest.param(_ramp, (12, 80), 100.0, marks=pytest.mark.slow),  # about 100 run centres a cell at the level
    pytest.param(_ramp, (24, 80), 10.0, marks=pytest.mark.slow),
    (_disc, (40, 40), 20.0),   # a round contour: the cells correlated along and across it
], ids=["ramp-100", "ramp-10", "disc-20"])
def test_correlated_contour_se_matches_the_spread_of_the_smoothed_area(shape, n_cells, hits):
    """A known field estimated by the smoothed estimator (σ_H = 3.68 m, 5 m cells), 200
    repetitions: the SE with the kernel's correlation matches the spread of the area above the
    level to 20 %; the independent-cell SE is below 0.7 of it (too narrow: the test can fail)."""
    r = _repeat(shape(*n_cells), *n_cells, hits, 200, 1)
    spread = r[:, 0].std(ddof=1)
    new, old = np.sqrt(np.mean(r[:, 1] ** 2)) / spread, np.sqrt(np.mean(r[:, 2] ** 2)) / spread
    assert 0.8 < new < 1.2, (new, old)
    assert old < 0.7, (new, old)


def test_sigma_zero_is_todays_independent_contour_se():
    """σ_H = 0 (and the default): :func:`contour_se` and the indicators are bit-identical to the
    independent-cell formula Var = Σ a² p (1 − p); σ_H > 0 widens the contour intervals only."""
    rng = np.random.default_rng(4)
    grid = Grid(0.0, 0.0, 100.0, 60.0, CELL)
    groups = rng.gamma(0.5, 2e-7, (G, *grid.shape))
    ir = -np.expm1(-groups.sum(axis=0))
    v = cell_variance(groups)
    level = float(np.median(ir))
    w = {"a": np.ones(ir.shape), "b": rng.uniform(0, 3, ir.shape)}
    from uastpr.risk.intervals import p_above

    p = p_above(ir, v, level, G - 1)
    by_hand = {k: float(np.sqrt(np.sum(p * (1 - p) * a ** 2))) for k, a in w.items()}
    assert contour_se(ir, v, level, G - 1, w, kernel_correlation(0.0, CELL)) == by_hand
    assert contour_se(ir, v, level, G - 1, w) == by_hand
    wider = contour_se(ir, v, level, G - 1, w, kernel_correlation(SIGMA, CELL))
    assert all(wider[k] > by_hand[k] for k in w)
    from test_uncertainty import _flight_table

    t, pop = _flight_table(), rng.uniform(0, 2, grid.shape)
    base = compute(ir, t, pop, grid, (52.5, 32.5), 20.0, group_ir=groups)
    assert compute(ir, t, pop, grid, (52.5, 32.5), 20.0, group_ir=groups, smoothing_sigma_m=0.0) == base
    assert base["replicates"]["contours"] == "per-cell t approximation from the groups, cells independent, normal sum"
    smooth = compute(ir, t, pop, grid, (52.5, 32.5), 20.0, group_ir=groups, smoothing_sigma_m=SIGMA)
    assert "correlated by the smoothing kernel" in smooth["replicates"]["contours"]
    assert "contour_correlation" not in base["replicates"]
    check = smooth["replicates"]["contour_correlation"]
    assert check["kernel"] == [kernel_correlation(SIGMA, CELL)[o] for o in ((0, 1), (1, 0), (1, 1), (0, 2))]
    assert check["cells"] > 0 and all(abs(r) < 0.5 for r in check["groups"])  # these groups: independent cells
    for lo, hi in zip(base["contours"], smooth["contours"]):
        assert hi["area_km2"] == lo["area_km2"] and hi["area_km2_se"] >= lo["area_km2_se"]
    assert smooth["contours"][0]["area_km2_se"] > 1.1 * base["contours"][0]["area_km2_se"]
    assert smooth["ir_max_ci95"] == base["ir_max_ci95"] and smooth["annual_cgr_se"] == base["annual_cgr_se"]
