"""The estimator core of path simulations (uastpr.risk.estimator): the footprints, the exact line
traversal, the track estimator against the histogram and against a closed form (docs/model.md §6.9)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from uastpr.config import validate_config
from uastpr.physics.grid import Grid
from uastpr.physics.profile import _segment_of, build_profiles
from uastpr.risk import estimator as est
from uastpr.risk import intervals
from uastpr.settings import estimator_model, heights, model_params, ua_types
from uastpr.stages.simulate import path_runs

CFG = validate_config({})
SMALL = ua_types(CFG)[0]
GRID = Grid(0.0, 0.0, 3000.0, 2200.0, 5.0)


def _dense_cells(line, grid, n=100_000):
    """Reference: the share of the line in each cell by sampling n points at the middles of n
    equal parts (error ≤ 1/n per cell)."""
    s = (np.arange(n) + 0.5) / n
    x = line[0] + (line[2] - line[0]) * s
    y = line[1] + (line[3] - line[1]) * s
    col = np.floor((x - grid.xmin) / grid.cell).astype(int)
    row = np.floor((grid.ymax - y) / grid.cell).astype(int)
    ok = (col >= 0) & (col < grid.ncols) & (row >= 0) & (row < grid.nrows)
    return np.bincount(row[ok] * grid.ncols + col[ok], minlength=grid.nrows * grid.ncols) / n


@pytest.mark.parametrize("line", [
    (12.0, 7.0, 812.0, 1107.0),          # oblique, inside
    (500.0, 300.0, 20.0, 1600.3),        # steep, going west
    (100.0, 1000.0, 1800.0, 1000.0),     # along a row, on no edge
    (100.0, 1000.0, 1800.0, 1005.0),     # nearly along a row, from an edge
    (250.0, 250.0, 950.0, 950.0),        # through cell corners
    (-300.0, 50.0, 400.0, 2500.0),       # enters and leaves the grid
    (1000.0, 1000.0, 1000.0, 1300.0),    # along a column edge
    (-50.0, -50.0, -10.0, 3000.0),       # outside
])
def test_line_cells_are_the_exact_length_shares(line):
    cells, frac = est.line_cells(line, GRID)
    assert np.unique(cells).size == cells.size
    got = np.zeros(GRID.nrows * GRID.ncols)
    got[cells] = frac
    ref = _dense_cells(line, GRID)
    assert np.abs(got - ref).max() <= 2e-5
    assert frac.sum() == pytest.approx(ref.sum(), abs=2e-5)
    assert np.all(frac > 0)


def test_a_line_inside_the_grid_shares_all_its_length_and_a_point_is_its_cell():
    cells, frac = est.line_cells((101.0, 203.0, 2800.0, 2100.0), GRID)
    assert frac.sum() == pytest.approx(1.0, rel=1e-12)
    cells, frac = est.line_cells((101.0, 203.0, 101.0, 203.0), GRID)  # a point: its cell, whole
    r, c = GRID.rowcol(101.0, 203.0)
    assert cells.tolist() == [int(r) * GRID.ncols + int(c)] and frac.tolist() == [1.0]


def _profiles(lines):
    return build_profiles([np.asarray(pl, dtype=float) for pl in lines], np.full(len(lines), 1.0), SMALL,
                          heights(CFG["profile"]))


def test_footprints_pass_through_the_impact_along_the_level_segment():
    prof = _profiles([[(500.0, 500.0), (1500.0, 900.0), (1900.0, 1700.0)]])
    t = np.linspace(0.0, prof.duration[0], 4001)[:-1]
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 3000, t.size), rng.uniform(0, 2200, t.size)
    lines = est.track_lines(prof, 0, t, x, y)
    s0, s1 = prof.seg_start[0], prof.seg_end[0]
    level = 0
    for q in range(t.size):
        s = _segment_of(prof.t0, s0, s1, t[q])
        v = prof.v[s]
        if v[2] == 0.0 and np.hypot(v[0], v[1]) > 0:
            level += 1
            end = prof.t0[s + 1] if s + 1 < s1 else prof.duration[0]
            d = end - prof.t0[s]
            at = lines[4, q]
            # the line is the impact moved by the segment's velocity over the segment's times
            assert at == pytest.approx((t[q] - prof.t0[s]) / d, abs=1e-12)
            np.testing.assert_allclose(lines[:2, q], (x[q] - v[0] * at * d, y[q] - v[1] * at * d), rtol=0, atol=1e-9)
            np.testing.assert_allclose(lines[2:4, q] - lines[:2, q], v[:2] * d, rtol=0, atol=1e-9)
        else:
            np.testing.assert_array_equal(lines[:, q], (x[q], y[q], x[q], y[q], 0.0))
    assert 0.5 * t.size < level < t.size


def test_pieces_tile_the_footprint():
    line = (100.0, 200.0, 1300.0, 1100.0)  # 1500 m long
    ends = set()
    for at in np.linspace(0.0, 1.0, 301)[:-1]:
        a = est._piece(*line, at, 200.0)
        assert math.hypot(a[2] - a[0], a[3] - a[1]) == pytest.approx(1500.0 / 8)  # round(7.5) = 8 pieces
        # the piece holds the point at `at` of the line
        px, py = line[0] + at * (line[2] - line[0]), line[1] + at * (line[3] - line[1])
        u = ((px - a[0]) * (a[2] - a[0]) + (py - a[1]) * (a[3] - a[1])) / ((a[2] - a[0]) ** 2 + (a[3] - a[1]) ** 2)
        assert -1e-12 <= u <= 1 + 1e-12
        ends.add(round(a[0], 6))
    assert len(ends) == 8
    assert est._piece(*line, 0.3, 0.0) == line and est._piece(*line, 0.3, 5000.0) == line


def _runs(prof, ids, seed, rps, params, pop, hours, ua=SMALL, grid=GRID):
    K = np.ceil(prof.duration * rps - 1e-9).astype(np.int64)
    blocks = [path_runs(prof, i, int(ids[i]), ua, pop, grid, params, seed, hours, 0, int(K[i]))
              for i in range(prof.n_flights)]
    runs = {k: np.concatenate([b[k] for b in blocks]) for k in blocks[0]}
    runs["run_path"] = np.concatenate([np.full(K[i], i, dtype=np.int32) for i in range(prof.n_flights)])
    return runs, K


def _estimate(runs, prof, K, w, pop, params, seed, ids, estimator, piece_m=200.0, grid=GRID):
    e = est.PathEstimator(prof.n_flights, prof.duration, K, w, np.full(prof.n_flights, 1.1), pop, grid,
                          **estimator_model({"model": {"failure_rate_per_h": params.failure_rate_per_h,
                                                       "fatality_a_j": params.fatality_a_j,
                                                       "fatality_b": params.fatality_b,
                                                       "shelter": params.shelter_probability}}),
                          fn_max=3, flight_id=ids, seed=seed, estimator=estimator, piece_m=piece_m,
                          nav_sigma_h_m=params.nav_sigma_h_m)
    e.add_stored(runs)
    return e.result()


def test_track_keeps_every_runs_mass_and_the_histograms_draws():
    """Same runs: the track estimator moves each run's P(F) along its footprint but keeps its total
    (a grid holding every footprint), CGRf's expectation, and FN and the outside count exactly."""
    params = dataclasses.replace(model_params(CFG), fn_max=3)
    prof = _profiles([[(800.0, 700.0), (1900.0, 1200.0)], [(800.0, 700.0), (1200.0, 1500.0), (2000.0, 1700.0)]])
    pop = np.random.default_rng(3).uniform(0.0, 0.4, GRID.shape)
    hours = np.array([[3.0, 1.0], [-2.0, 4.0], [0.5, -5.0]])
    ids = np.array([11, 12])
    runs, K = _runs(prof, ids, 4, 20, params, pop, hours)
    h = _estimate(runs, prof, K, np.array([300.0, 700.0]), pop, params, 4, ids, "histogram")
    t = _estimate(runs, prof, K, np.array([300.0, 700.0]), pop, params, 4, ids, "track")
    assert np.all(runs["run_cell"] >= 0)
    # (the point runs' kernels lose 1.2e-12 of their mass to the truncation at 7.2 σ_H)
    assert t["sum_ir"].sum() == pytest.approx(h["sum_ir"].sum(), rel=1e-11)
    np.testing.assert_allclose(t["group_ir"].sum(axis=(1, 2)), h["group_ir"].sum(axis=(1, 2)), rtol=1e-11)
    np.testing.assert_array_equal(t["fn"], h["fn"])
    np.testing.assert_array_equal(t["n_outside"], h["n_outside"])
    np.testing.assert_array_equal(t["sum_pf"], h["sum_pf"])
    pf = est.run_p_fatality(runs["run_energy_j"], runs["run_area_factor"], params.fatality_a_j, params.fatality_b)
    np.testing.assert_allclose(h["sum_pf"], np.bincount(runs["run_path"], pf), rtol=1e-12)  # Σ_k P(F_k)
    # the track grid spreads the level runs: more cells hold the same mass
    assert (t["sum_ir"] > 0).sum() > 1.5 * (h["sum_ir"] > 0).sum()
    # CGRf: the same expectation, within the two estimates' errors
    for i in range(2):
        assert abs(t["cgrf"][i] - h["cgrf"][i]) < 4 * math.sqrt(t["cgrf_var"][i] + h["cgrf_var"][i])
    # a track store without footprints is refused, naming the remedy
    old = {k: v for k, v in runs.items() if k not in est.LINE_ARRAYS}
    with pytest.raises(ValueError, match="simulation.path_estimator: histogram"):
        _estimate(old, prof, K, np.ones(2), pop, params, 4, ids, "track")


# ----------------------------------------------------------------------------- the closed form
# Calm air, no velocity error, a fixed C_D, no vertical position error and a horizontal one of
# σ = 20 m, no payload and both legs at one cruise height: every run failing in level cruise
# lands on the track line moved along it by the same throw and across it by N(0, σ²).  Away from
# the ends of the legs the annual IR (sum form) of a cell is then
#     IR_j = w P(e) |A| P_F · 2 / (v T) · (1/|G|) ∫∫_cell φ_σ(d⊥) dA
# (two legs, failure position uniform over the path's time T, v the cruise speed), d⊥ the distance
# to the track.

SIGMA = 20.0
HUBC = np.array([400.0, 300.0])
ANGLE = math.radians(32.0)
LENGTH = 2600.0
W = 2000.0


def _closed_case():
    prof_cfg = heights({**CFG["profile"], "inbound_extra_height_m": 0.0})
    prof = build_profiles([np.array([HUBC, HUBC + LENGTH * np.array([math.cos(ANGLE), math.sin(ANGLE)])])],
                          np.zeros(1), SMALL, prof_cfg)
    params = dataclasses.replace(model_params(CFG), nav_sigma_h_m=SIGMA, nav_sigma_v_m=0.0,
                                 vel_sigma_h_ms=0.0, vel_sigma_v_ms=0.0, cd_sd=0.0, fn_max=3)
    return prof, params


def _analytic(prof, params, pf):
    """The closed form on every cell (16 × 16 Gauss–Legendre points a cell) and the window of
    cells it holds in: along the track 35–65 % of its length, across it within 5σ."""
    xg, wg = np.polynomial.legendre.leggauss(16)
    xs, ys = GRID.x_centres(), GRID.y_centres()
    X, Y = np.meshgrid(xs, ys)
    nx, ny = -math.sin(ANGLE), math.cos(ANGLE)
    cell = np.zeros(GRID.shape)
    for a, wa in zip(xg, wg):
        for b, wb in zip(xg, wg):
            d = (X + a * GRID.cell / 2 - HUBC[0]) * nx + (Y + b * GRID.cell / 2 - HUBC[1]) * ny
            cell += wa * wb / 4 * np.exp(-0.5 * (d / SIGMA) ** 2) / (SIGMA * math.sqrt(2 * math.pi))
    T = float(prof.duration[0])
    pe = est.p_crash(params.failure_rate_per_h, T)
    ir = W * pe * 1.1 * pf * 2.0 / (SMALL.cruise_speed_ms * T) * cell  # cell: mean of φ over the cell
    along = (X - HUBC[0]) * math.cos(ANGLE) + (Y - HUBC[1]) * math.sin(ANGLE)
    across = (X - HUBC[0]) * nx + (Y - HUBC[1]) * ny
    window = (along > 0.35 * LENGTH) & (along < 0.65 * LENGTH) & (np.abs(across) < 5 * SIGMA)
    return ir, window, across


def _closed_runs(seed, rps):
    prof, params = _closed_case()
    pop = np.full(GRID.shape, 0.05)
    runs, K = _runs(prof, [7], seed, rps, params, pop, np.zeros((1, 2)))
    return prof, params, pop, runs, K


def _level_pf(runs, params):
    lines = np.stack([runs[k] for k in est.LINE_ARRAYS])
    level = (lines[0] != lines[2]) | (lines[1] != lines[3])
    e = runs["run_energy_j"][level]
    assert np.ptp(e) <= 1e-9 * e.max()  # every level run falls alike
    return float(est.run_p_fatality(e[:1], None, params.fatality_a_j, params.fatality_b)[0])


def _profile_error(seed, rps):
    """Per 5 m band across the track in the window: the track estimate's mean over the band
    against the closed form's, relative; and the band's SE from the replicate groups."""
    prof, params, pop, runs, K = _closed_runs(seed, rps)
    res = _estimate(runs, prof, K, np.array([W]), pop, params, seed, np.array([7]), "track")
    truth, window, across = _analytic(prof, params, _level_pf(runs, params))
    band = np.floor(across[window] / 5.0).astype(int)
    band -= band.min()
    n = np.bincount(band)
    mean_t = np.bincount(band, truth[window]) / n
    mean_e = np.bincount(band, res["sum_ir"][window]) / n
    groups = np.array([np.bincount(band, g[window]) / n for g in res["group_ir"]])
    se = np.sqrt(intervals.cell_variance(groups[:, :, None])[:, 0])
    keep = mean_t > 0.05 * mean_t.max()
    return (mean_e[keep] - mean_t[keep]) / mean_t[keep], se[keep] / mean_t[keep]


def test_track_estimator_matches_the_closed_form_profile_across_the_track():
    rel, se = _profile_error(seed=5, rps=100)
    assert rel.size >= 16
    chi2 = float(np.sum((rel / se) ** 2))
    assert chi2 < rel.size + 4 * math.sqrt(2 * rel.size)  # within its intervals (the groups' SE)
    assert np.all(np.abs(rel) < 4 * se)
    assert np.all(np.abs(rel[se < 0.03]) < 0.06)  # the core of the profile to a few per cent


def test_track_estimators_error_shrinks_as_one_over_the_root_of_the_runs():
    """Its error is binomial in the runs (each band's share of the runs' lateral offsets): RMS
    error ∝ K^(−1/2), so four times the runs halve it (over 4 seeds each)."""
    rms = {r: np.sqrt(np.mean([np.mean(_profile_error(seed, r)[0] ** 2) for seed in (1, 2, 3, 4)]))
           for r in (10, 40)}
    assert 1.5 < rms[10] / rms[40] < 2.7


def test_track_contour_intervals_cover_the_closed_form_area():
    """The window's area above a level (0.4 × the profile's peak), its 95 % interval from the
    replicate groups (the delete-d jackknife of half-samples, t with 9 df: intervals.level_se) over
    40 seeds: the closed form's area lies inside at the nominal rate."""
    prof, params, pop, runs, K = _closed_runs(100, 8)
    truth, window, _ = _analytic(prof, params, _level_pf(runs, params))
    level = 0.4 * truth[window].max()
    km2 = np.where(window, GRID.cell_area / 1e6, 0.0)
    area_true = float(km2[truth > level].sum())
    assert area_true > 0.01
    inside, widths = 0, []
    seeds = range(100, 140)
    for seed in seeds:
        prof, params, pop, runs, K = _closed_runs(seed, 8)
        res = _estimate(runs, prof, K, np.array([W]), pop, params, seed, np.array([7]), "track")
        ir = -np.expm1(res["log1m_ir"])
        area = float(km2[ir > level].sum())
        se, t = intervals.level_se(ir, res["group_ir"], level, {"a": km2}, "track")
        inside += abs(area - area_true) <= t * se["a"]
        widths.append(t * se["a"] / area_true)
    rate = inside / len(seeds)
    assert 0.85 <= rate <= 1.0, rate
    assert 0.005 < np.median(widths) < 0.2


# ----------------------------------------------------------------------------- the navigation error of point runs


def test_nav_errors_are_the_kernels_draws():
    """The navigation error the estimator recomputes from a run's key is the one the kernel drew:
    the same runs with σ_H and with σ_H = 0 start apart by exactly it."""
    prof = _profiles([[(800.0, 700.0), (1900.0, 1200.0)]])
    base = dataclasses.replace(model_params(CFG), fn_max=3)
    pop = np.zeros(GRID.shape)
    from uastpr.risk.simulate import crash_runs

    def starts(params):
        r = crash_runs(prof, 0, 31, SMALL.frontal_area_m2, SMALL.planform_area_m2, pop, GRID, params, 9,
                       wind_uv=(2.0, 1.0), n_runs=2000, first_run=40)
        return r["x0_m"].to_numpy(), r["y0_m"].to_numpy()

    x1, y1 = starts(base)
    x0, y0 = starts(dataclasses.replace(base, nav_sigma_h_m=0.0))
    dx, dy = est.nav_errors(9, np.full(2000, 31), np.arange(40, 2040), base.nav_sigma_h_m)
    np.testing.assert_allclose(dx, x1 - x0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(dy, y1 - y0, rtol=0, atol=1e-9)
    assert 0.9 < np.std(dx) / base.nav_sigma_h_m < 1.1 and abs(np.corrcoef(dx, dy)[0, 1]) < 0.1
    only = np.arange(2000) % 3 == 0
    ox, oy = est.nav_errors(9, np.full(2000, 31), np.arange(40, 2040), base.nav_sigma_h_m, where=only)
    np.testing.assert_array_equal(ox[only], dx[only])
    assert not ox[~only].any() and not oy[~only].any()


def test_point_runs_spread_over_the_cell_integrals_of_their_navigation_error():
    """Calm air, no velocity or altitude error: a run failing in a hover (the vertical segments at
    the hub and at the destination) lands below its failure point moved by its navigation error
    δ.  The track estimator scores it by the exact cell integrals of N(failure point, σ_H² I)
    (docs/model.md §6.9), so the IR of the point runs alone is, per cell, W_j(hub) and W_j(dest)
    times each place's Σ P(F) — exactly, whatever δ was drawn — with the histogram's
    expectation; with σ_H = 0 it is the histogram, bit for bit."""
    hub, dest = np.array([1000.0, 900.0]), np.array([1800.0, 1400.0])
    prof = _profiles([[tuple(hub), tuple(dest)]])
    sigma = 6.0
    params = dataclasses.replace(model_params(CFG), nav_sigma_h_m=sigma, nav_sigma_v_m=0.0,
                                 vel_sigma_h_ms=0.0, vel_sigma_v_ms=0.0, fn_max=3)
    pop = np.full(GRID.shape, 0.05)
    ids = np.array([5])
    runs, K = _runs(prof, ids, 3, 20, params, pop, np.zeros((1, 2)))
    lines = np.stack([runs[k] for k in est.LINE_ARRAYS])
    point = (lines[0] == lines[2]) & (lines[1] == lines[3])
    dx, dy = est.nav_errors(3, np.full(K[0], 5), np.arange(K[0]), sigma)
    u = np.stack([lines[0] - dx, lines[1] - dy])
    # the hovers' runs, below themselves (the climbs and descents in cruise, also points, are thrown)
    at_hub = point & (np.hypot(*(u - hub[:, None])) < 1e-6)
    at_dest = point & (np.hypot(*(u - dest[:, None])) < 1e-6)
    assert at_hub.sum() > 100 and at_dest.sum() > 100 and not np.any(at_hub & ~point)
    hover = at_hub | at_dest
    level_off = dict(runs, run_energy_j=np.where(hover, runs["run_energy_j"], 0.0))  # P(F) = 0 but in the hovers
    res = _estimate(level_off, prof, K, np.array([W]), pop, params, 3, ids, "track")
    pf = est.run_p_fatality(runs["run_energy_j"], runs["run_area_factor"], params.fatality_a_j, params.fatality_b)
    coef = W * float(est.p_crash(params.failure_rate_per_h, prof.duration[0])) * 1.1 / (GRID.cell_area * K[0])

    def kernel(c):  # W_j(c): the normal's integral over each cell
        from scipy.stats import norm

        xe = GRID.xmin + np.arange(GRID.ncols + 1) * GRID.cell
        ye = GRID.ymax - np.arange(GRID.nrows + 1) * GRID.cell
        wx = np.diff(norm.cdf(xe, c[0], sigma))
        wy = -np.diff(norm.cdf(ye, c[1], sigma))
        return np.outer(wy, wx)

    expected = coef * (pf[at_hub].sum() * kernel(hub) + pf[at_dest].sum() * kernel(dest))
    np.testing.assert_allclose(res["sum_ir"], expected, rtol=1e-9, atol=1e-12 * expected.max())
    # the same runs by the histogram: the same mass around each place, within its sampling error
    hist = _estimate(level_off, prof, K, np.array([W]), pop, params, 3, ids, "histogram")
    X, Y = np.meshgrid(GRID.x_centres(), GRID.y_centres())
    for c in (hub, dest):
        near = np.hypot(X - c[0], Y - c[1]) < 2.0 * sigma
        a, b = res["sum_ir"][near].sum(), hist["sum_ir"][near].sum()
        assert 0.75 * a < b < 1.25 * a
    # σ_H = 0: the point runs are their drawn impacts' cells, as by the histogram
    zero = _estimate(level_off, prof, K, np.array([W]), pop, dataclasses.replace(params, nav_sigma_h_m=0.0), 3, ids,
                     "track")
    np.testing.assert_array_equal(zero["sum_ir"], hist["sum_ir"])
    with pytest.raises(ValueError, match="flight ids"):
        est.PathEstimator(1, prof.duration, K, np.ones(1), np.ones(1), pop, GRID, failure_rate_per_h=1e-4,
                          fatality_a_j=100.0, fatality_b=0.5, shelter_probability=0.0, fn_max=1, estimator="track",
                          nav_sigma_h_m=sigma)
