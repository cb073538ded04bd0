"""Monte Carlo intervals (docs/model.md §6.6): the intervals from the run groups cover a
known truth at about their nominal rate, the two CGR intervals are what they claim, and every
indicator that should carry an interval carries one in indicators.json and comparison.csv."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest

from uastpr.physics.grid import Grid
from uastpr.risk.indicators import CONTOUR_LEVELS, CONTOUR_STATS, FlightSums, compute
from uastpr.risk.intervals import (
    array_sum,
    cell_variance,
    contour_jackknife,
    contour_keep,
    contour_se,
    jackknife,
    t95,
)

G = 10


def _replicates(rng, truth, n_runs):
    """One Monte Carlo of a known IR field ``truth`` (1-D, cells): ``n_runs`` runs, each hitting
    cell j with probability ∝ truth_j and carrying a P(F) ~ U(0, 1), so each cell's estimate
    c·Σ_hits P(F) is unbiased for truth_j (a compound Poisson, like the kernel's); the runs
    split into G groups of n_runs/G.  Returns (G, cells): each group's share of the sum form."""
    p = truth / truth.sum()
    c = 2.0 * truth.sum() / n_runs  # E[P(F)] = 1/2
    out = np.empty((G, truth.size))
    for g in range(G):
        cells = rng.choice(truth.size, size=n_runs // G, p=p)
        out[g] = c * np.bincount(cells, weights=rng.uniform(0, 1, cells.size), minlength=truth.size)
    return out


def _repeat(truth, n_runs, reps, seed):
    """``reps`` Monte Carlos of ``truth``: per repetition the area above 1e-6 (cells), its SE from
    the groups (:func:`contour_se`), the delete-one-group jackknife SE of the same area, IR max
    and its jackknife SE."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(reps):
        groups = _replicates(rng, truth, n_runs)[:, None, :]  # (G, 1 row, cells): a grid
        ir = -np.expm1(-groups.sum(axis=0))
        se = contour_se(ir, cell_variance(groups), 1e-6, G - 1, {"cells": np.ones(ir.shape)})["cells"]
        jk = jackknife(lambda x: np.array([(x > 1e-6).sum(), x.max()], dtype=float), groups)
        out.append([float((ir > 1e-6).sum()), se, jk["se"][0], float(ir.max()), jk["se"][1]])
    return np.array(out)


def test_contour_area_interval_covers_the_known_area_at_the_nominal_rate():
    """A ramp of true IR from 0 to 4e-6 over 400 cells (exactly 300 above 1e-6): over 400
    repetitions of 80,000 runs (about 100 hits a cell at the level), the 95 % interval of the
    area above 1e-6 (per-cell variances from the 10 groups) covers the truth in 90–99 % of
    them (the coverage's own SE is 1.1 %), and its SE matches the spread across repetitions to
    15 %.  The delete-one-group jackknife of the same count overstates that spread by more than
    40 % (a count of cells above a level is not smooth in the grid): why it is not used there."""
    truth = np.linspace(0.0, 4e-6, 401)[1:]
    true_area = float((-np.expm1(-truth) > 1e-6).sum())
    assert true_area == 300
    r = _repeat(truth, 80_000, 400, 2024)
    area, se, se_jk = r[:, 0], r[:, 1], r[:, 2]
    coverage = np.mean(np.abs(area - true_area) <= 1.96 * se)
    assert 0.90 <= coverage <= 0.99, coverage
    spread = area.std(ddof=1)
    assert 0.85 < np.sqrt(np.mean(se ** 2)) / spread < 1.15
    assert np.sqrt(np.mean(se_jk ** 2)) / spread > 1.4
    assert abs(area.mean() - true_area) < 0.3 * spread  # close to unbiased at 100 hits a cell


def _delete_d(groups, level=1e-6):
    return contour_jackknife(groups, [level], {"cells": np.ones(groups.shape[1:])})[level]["cells"]


def _count_spreads(make_groups, reps=300):
    """Per repetition of ``make_groups()`` (a (G, 1, cells) grid), the cells above 1e-6 and their
    SE by the delete-d (half-sample) and the delete-one-group jackknife; then the spread of the
    counts across the repetitions."""
    area, se_d, se_1 = [], [], []
    for _ in range(reps):
        groups = make_groups()
        ir = -np.expm1(-groups.sum(axis=0))
        area.append(float((ir > 1e-6).sum()))
        se_d.append(_delete_d(groups))
        se_1.append(float(jackknife(lambda x: np.array([(x > 1e-6).sum()], dtype=float), groups)["se"][0]))
    area, se_d, se_1 = np.array(area), np.array(se_d), np.array(se_1)
    return area, se_d, se_1, area.std(ddof=1)


def test_delete_d_jackknife_of_a_count_of_independent_cells_matches_the_spread():
    """The track estimator's contour interval (:func:`contour_jackknife`, the 252 half-samples of
    the 10 groups) on the ramp of the test above, where the count is a sum of independent steps:
    its SE is within 20 % of the spread across 300 repetitions (measured 0.95), its t₉ interval
    covers the truth in 92–99.5 % of them; the delete-one-group jackknife of the same
    statistic, on the same repetitions, overstates the spread by more than 1.6×."""
    truth = np.linspace(0.0, 4e-6, 401)[1:]
    rng = np.random.default_rng(77)
    area, se_d, se_1, spread = _count_spreads(lambda: _replicates(rng, truth, 80_000)[:, None, :])
    assert 0.8 < np.sqrt(np.mean(se_d ** 2)) / spread < 1.2
    assert np.sqrt(np.mean(se_1 ** 2)) / spread > 1.6
    coverage = np.mean(np.abs(area - 300) <= t95(G - 1) * se_d)
    assert 0.92 <= coverage <= 0.995, coverage


def test_delete_d_jackknife_of_a_count_moved_by_one_common_error_matches_the_spread():
    """Where one error moves the whole contour (every cell of a group scaled by the same factor,
    as a corridor of overlapping paths shares its runs), the count is smooth in the groups and
    the delete-d SE, like the delete-one-group jackknife, matches the spread across 300
    repetitions within 20 %; its t₉ interval covers the expected area in 90–99 % of them."""
    truth = np.linspace(0.0, 4e-6, 4001)[1:]
    rng = np.random.default_rng(78)
    # each group's common error, 5 % a group
    area, se_d, se_1, spread = _count_spreads(
        lambda: (truth / G)[None, None, :] * (1.0 + 0.05 * rng.standard_normal(G))[:, None, None])
    assert 0.8 < np.sqrt(np.mean(se_d ** 2)) / spread < 1.2
    assert 0.8 < np.sqrt(np.mean(se_1 ** 2)) / spread < 1.2
    coverage = np.mean(np.abs(area - 3000) <= t95(G - 1) * se_d)
    assert 0.90 <= coverage <= 0.99, coverage


def test_delete_d_jackknife_arguments():
    """Half the groups kept; keep = G − 1 is the delete-one-group jackknife; bad arguments refused."""
    assert [contour_keep(g) for g in (2, 3, 4, 9, 10, 20)] == [1, 1, 2, 4, 5, 10]
    rng = np.random.default_rng(3)
    groups = rng.uniform(0, 2e-7, (G, 5, 6))
    level = float(np.median(-np.expm1(-groups.sum(axis=0))))
    one = jackknife(lambda x: np.array([(x > level).sum()], dtype=float), groups)["se"][0]
    w = {"cells": np.ones((5, 6)), "twice": np.full((5, 6), 2.0)}
    se = contour_jackknife(groups, [level], w, keep=G - 1)[level]
    assert se["cells"] == pytest.approx(one, rel=1e-12) and se["twice"] == pytest.approx(2 * one, rel=1e-12)
    with pytest.raises(ValueError, match="keep"):
        contour_jackknife(groups, [level], w, keep=G)
    with pytest.raises(ValueError, match="keep"):
        contour_jackknife(groups[:1], [level], w)


def _contour_jackknife_numpy(group_ir, level, weights, m):
    """The slow reference of :func:`contour_jackknife` (its NumPy loop before the kernel): each
    subset's sums over the cells whose subset grids can lie on both sides of the level, added in
    group order, and θ_S summed over the cells above."""
    G = group_ir.shape[0]
    flat = group_ir.reshape(G, -1)
    level_sum = -math.log1p(-level)
    low, high = G * flat.min(axis=0) * (1.0 - 1e-9), G * flat.max(axis=0) * (1.0 + 1e-9)
    cand = np.flatnonzero((low <= level_sum) & (high > level_sum))
    v, arrays = flat[:, cand], [np.asarray(a, dtype=float).ravel()[cand] for a in weights.values()]
    theta = []
    for S in itertools.combinations(range(G), m):
        s = v[S[0]].copy()
        for g in S[1:]:
            s += v[g]
        above = np.flatnonzero((G / m) * s > level_sum)
        theta.append([float(a[above].sum()) for a in arrays])
    theta = np.array(theta)
    var = m / (G - m) * np.mean((theta - theta.mean(axis=0)) ** 2, axis=0)
    return {k: float(math.sqrt(x)) for k, x in zip(weights, var)}


def test_array_sum_is_numpys_sum_bit_for_bit():
    """The kernel's pairwise summation (``intervals._pairwise_sum``) adds in NumPy's own order:
    every length from 0 to 1,100 and longer ones, values over 16 decades of both signs."""
    rng = np.random.default_rng(5)
    for n in [*range(1100), 4096, 8191, 8192, 8193, 100_003, 1_000_000]:
        a = rng.standard_normal(n) * 10.0 ** rng.uniform(-8, 8, n)
        got, want = array_sum(a), a.sum()
        assert got == want and math.copysign(1, got) == math.copysign(1, want), n


@pytest.mark.parametrize("keep", [1, 3, 5, 9])
def test_contour_jackknife_equals_the_numpy_reference_bit_for_bit(keep):
    """The kernel's subset sums (prefixes shared, no branch, NumPy's summation order) give the
    SEs of the NumPy loop, to the last bit, for several levels and weights."""
    rng = np.random.default_rng(11 + keep)
    groups = rng.gamma(0.3, 2e-7, (G, 40, 50)) * (rng.uniform(size=(1, 40, 50)) < 0.8)
    total = -np.expm1(-groups.sum(axis=0))
    levels = [float(np.quantile(total, q)) for q in (0.2, 0.5, 0.9)] + [1.0e-3]
    w = {"area": np.full((40, 50), 25e-6), "pop": rng.exponential(3.0, (40, 50)) * (rng.uniform(size=(40, 50)) < 0.4)}
    got = contour_jackknife(groups, levels, w, keep=keep)
    for lv in levels:
        assert got[lv] == _contour_jackknife_numpy(groups, lv, w, keep), lv


def test_ir_max_jackknife_interval_covers_a_distinct_peak():
    """A sharp peak (Gaussian, 3 cells wide, 4.1e-6 on a 1e-7 floor): the jackknife 95 % interval
    (t, 9 df) of IR max covers the true maximum in 90–99 % of 300 repetitions."""
    x = np.arange(400)
    truth = 1e-6 * (0.1 + 4.0 * np.exp(-0.5 * ((x - 200) / 3.0) ** 2))
    r = _repeat(truth, 80_000, 300, 11)
    coverage = np.mean(np.abs(r[:, 3] - truth.max()) <= t95(G - 1) * r[:, 4])
    assert 0.90 <= coverage <= 0.99, coverage


def test_jackknife_of_a_linear_statistic_is_the_batch_means_standard_error():
    """For the sum (linear in the groups) the delete-one-group jackknife equals batch means:
    SE = std(G·S_g) / √G, and its bias estimate is zero."""
    rng = np.random.default_rng(1)
    groups = rng.uniform(0, 1e-7, (G, 3, 4))
    jk = jackknife(lambda x: np.array([-np.log1p(-x).sum()]), groups)  # undoes −expm1(−·): the plain sum
    batch = np.std(G * groups.sum(axis=(1, 2)), ddof=1) / math.sqrt(G)
    assert jk["se"][0] == pytest.approx(batch, rel=1e-9)
    assert abs(jk["bias"][0]) < 1e-9 * groups.sum()
    assert jk["df"] == G - 1 and jk["replicates"].shape == (G, 1)
    with pytest.raises(ValueError, match="two"):
        jackknife(lambda x: np.array([x.sum()]), groups[:1])
    # the per-cell variance of the sum is the same batch-means formula, cell by cell
    np.testing.assert_allclose(cell_variance(groups), np.var(G * groups, axis=0, ddof=1) / G, rtol=1e-12)
    # a weighted count's SE scales with the weights (Var = Σ a² p(1 − p)), cell by cell
    ir = -np.expm1(-groups.sum(axis=0))
    level = float(np.median(ir))
    one = contour_se(ir, cell_variance(groups), level, G - 1, {"a": np.ones(ir.shape), "b": np.full(ir.shape, 3.0)})
    assert one["a"] > 0 and one["b"] == pytest.approx(3.0 * one["a"], rel=1e-12)


def _flight_table(n=500, seed=7):
    r = np.random.default_rng(seed)
    T = r.uniform(300, 1500, n)
    return pd.DataFrame({"weight": np.ones(n), "duration_s": T, "cgrf": r.lognormal(-18, 1.0, n),
                         "cgrf_var": r.uniform(1e-20, 1e-18, n), "n_runs": np.ceil(T).astype(int),
                         "n_outside": np.zeros(n, dtype=int), "fn_ge_1": r.uniform(0, 1e-7, n)})


GRID = Grid(0.0, 0.0, 100.0, 60.0, 5.0)
HUB = (52.5, 32.5)


def test_cgr_intervals_given_the_demand_and_of_the_whole_monte_carlo_by_naive_formulas():
    """Given the demand: SE² = Σ_i Var(CGRf_i) (the per-flight run variances).  Whole Monte
    Carlo (flights iid draws of the demand): SE(annual CGR) = std(CGRf_i)·√N and SE(mean CGRfh)
    = std(CGRfh_i)/√N, computed naively; the chunked sums give the same to 1e-12."""
    t = _flight_table()
    n = len(t)
    fh = t["cgrf"] / (t["duration_s"] / 3600.0)
    zero = np.zeros(GRID.shape)
    res = compute(zero, t, np.ones(GRID.shape), GRID, HUB, 20.0, demand_sampled=True)
    assert res["demand_sampled"] is True
    assert res["annual_cgr_se_given_demand"] == pytest.approx(math.sqrt(t["cgrf_var"].sum()), rel=1e-12)
    assert res["annual_cgr_se_whole_mc"] == pytest.approx(t["cgrf"].std(ddof=1) * math.sqrt(n), rel=1e-10)
    assert res["cgrfh_mean_se_whole_mc"] == pytest.approx(fh.std(ddof=1) / math.sqrt(n), rel=1e-10)
    lo, hi = res["annual_cgr_ci95_whole_mc"]
    assert (hi - lo) / 2 == pytest.approx(1.96 * res["annual_cgr_se_whole_mc"], rel=1e-12)
    assert lo < res["annual_cgr"] < hi
    # the between-flight spread dwarfs the run noise here, as in the Blom scenario
    assert res["annual_cgr_se_whole_mc"] > 10 * res["annual_cgr_se_given_demand"]
    sums = FlightSums()
    for part in np.array_split(np.arange(n), 3):
        sums.add(t.iloc[part])
    chunked = compute(zero, sums, np.ones(GRID.shape), GRID, HUB, 20.0, demand_sampled=True)
    for key in ("annual_cgr_se_whole_mc", "cgrfh_mean_se_whole_mc", "annual_cgr_se_given_demand"):
        assert chunked[key] == pytest.approx(res[key], rel=1e-12), key
    # fixed demand (He's OD paths): the whole Monte Carlo is the crash runs
    fixed = compute(zero, t, np.ones(GRID.shape), GRID, HUB, 20.0)
    assert fixed["annual_cgr_se_whole_mc"] == fixed["annual_cgr_se_given_demand"] == fixed["annual_cgr_se"]
    assert fixed["cgrfh_mean_ci95_whole_mc"] == fixed["cgrfh_mean_ci95_given_demand"] == fixed["cgrfh_mean_ci95"]
    with pytest.raises(ValueError, match="weight"):
        compute(zero, t.assign(weight=2.0), np.ones(GRID.shape), GRID, HUB, 20.0, demand_sampled=True)


def test_whole_mc_interval_covers_the_true_annual_cgr():
    """Flights drawn iid from a known demand (CGRf_i lognormal, mean known): the whole-MC 95 %
    interval of the annual CGR covers N·E[CGRf] in 90–99 % of 400 repetitions."""
    rng = np.random.default_rng(3)
    n, mu, s = 400, -18.0, 0.8
    truth = n * math.exp(mu + s * s / 2)
    cover = 0
    for _ in range(400):
        cgrf = rng.lognormal(mu, s, n)
        t = pd.DataFrame({"weight": np.ones(n), "duration_s": np.full(n, 900.0), "cgrf": cgrf,
                          "cgrf_var": np.zeros(n), "n_runs": np.full(n, 900), "n_outside": np.zeros(n, dtype=int)})
        res = compute(np.zeros(GRID.shape), t, np.ones(GRID.shape), GRID, HUB, 20.0, demand_sampled=True)
        lo, hi = res["annual_cgr_ci95_whole_mc"]
        cover += lo <= truth <= hi
    assert 0.90 <= cover / 400 <= 0.99, cover


def test_every_indicator_and_comparison_row_carries_its_intervals(tmp_path):
    """A reduction of real kernel chunks (Blom kind): every contour statistic, IR max, the annual
    CGR and the mean CGRfh carry their intervals (bracketing the value), and so do the rows of
    the Blom comparison and He's Tables 2/3 and their comparison."""
    from test_simulate import _run, reduce_chunks

    from uastpr.io import read_json
    from uastpr.studies.compare import blom_comparison, he_experiment1

    out, _ = reduce_chunks(tmp_path, [_run(n=60, sl=sl) for sl in (slice(0, 30), slice(30, 60))],
                             attrs={"kind": "blom2021"})
    ind = read_json(out["indicators"])
    assert ind["demand_sampled"] is True and ind["replicates"]["groups"] == G
    assert ind["replicates"]["t95"] == pytest.approx(2.2622, abs=1e-4)
    assert len(ind["contours"]) == len(CONTOUR_LEVELS)
    for c in ind["contours"]:
        for k in CONTOUR_STATS:
            lo, hi = c[f"{k}_ci95"]
            assert lo <= c[k] <= hi and c[f"{k}_se"] >= 0, (c["level"], k)
    assert ind["contours"][0]["area_km2_se"] > 0  # a noisy quick run: the interval has width
    lo, hi = ind["ir_max_ci95"]
    assert lo <= ind["ir_max"] <= hi and ind["ir_max_se"] > 0
    for key in ("annual_cgr", "cgrfh_mean"):
        for kind in ("given_demand", "whole_mc"):
            lo, hi = ind[f"{key}_ci95_{kind}"]
            assert lo < ind[key] < hi, (key, kind)
    comp = blom_comparison(ind, "test")
    without = {"n_flights", "cgrfh_max", "cgrfh_share_above_1e-6", "cgrfh_count_above_1e-6"}
    for _, row in comp.iterrows():
        if row["quantity"] in without:
            assert pd.isna(row["ci95_low"]) and pd.isna(row["ci95_method"]), row["quantity"]
            continue
        assert row["ci95_low"] <= row["this_run"] <= row["ci95_high"], row["quantity"]
        assert isinstance(row["ci95_method"], str), row["quantity"]
        if row["ci95_method"].startswith("normal"):  # CGR rows: the whole Monte Carlo too
            assert row["ci95_whole_mc_low"] < row["this_run"] < row["ci95_whole_mc_high"], row["quantity"]
        else:  # IR-grid rows of a sampled demand: no whole-MC interval
            assert pd.isna(row["ci95_whole_mc_low"]), row["quantity"]
    he_ind = dict(ind, demand_sampled=False)
    table, he_comp = he_experiment1({"0:1": he_ind, "1:1": he_ind}, "test")
    assert (table["ir_gt_1e-6_area_km2_ci95_low"] <= table["ir_gt_1e-6_area_km2"]).all()
    assert (table["ir_gt_1e-6_area_km2"] <= table["ir_gt_1e-6_area_km2_ci95_high"]).all()
    area_rows = he_comp[he_comp["quantity"].str.startswith("ir_gt_1e-6_area_km2")]
    assert len(area_rows) == 2 and area_rows["ci95_whole_mc_low"].notna().all()  # fixed demand: the same interval


@pytest.mark.parametrize("truth, n_runs", [
    (np.linspace(0.0, 4e-6, 401)[1:], 240),  # about 0.3 hits a cell at the level: one hit may pass it
    (np.full(400, 1e-7), 20),               # far below the level: every area cell is one run's hit
], ids=["ramp-sparse", "single-hits"])
def test_contour_area_se_holds_where_single_runs_pass_the_level(truth, n_runs):
    """Few runs (He's setting: one run on a busy path pushes a cell past 1e-6): the SE from the
    groups still matches the spread of the area over 300 repetitions to 25 %."""
    r = _repeat(truth, n_runs, 300, 5)
    spread = r[:, 0].std(ddof=1)
    assert spread > 0
    assert 0.75 < np.sqrt(np.mean(r[:, 1] ** 2)) / spread < 1.25


def test_he_experiment2_area_interval_is_the_estimators_own():
    """He Experiment II rescales one simulation's groups by the volume factor; the area's interval
    is the one ``compute`` gives the store's estimator: the half-sample jackknife with t₉ for the
    track estimator (cells correlated along the footprints), the per-cell formula with 1.96 for the
    histogram, for every volume."""
    from uastpr.risk.intervals import level_se
    from uastpr.studies.compare import he_experiment2

    rng = np.random.default_rng(5)
    grid = Grid(0.0, 0.0, 100.0, 100.0, 5.0)
    truth = np.linspace(0.0, 3e-6, 400).reshape(20, 20)
    groups = _replicates(rng, truth.ravel(), 40_000).reshape(G, 20, 20)
    log1m = -groups.sum(axis=0)
    table = pd.DataFrame({"weight": np.ones(3), "cgrf": np.full(3, 1e-7), "cgrf_var": np.full(3, 1e-18)})
    km2 = {"a": np.full((20, 20), grid.cell_area / 1e6)}
    for est in ("track", "histogram"):
        sweep, _ = he_experiment2(log1m, table, grid, [1.0, 2.0], 1.0, "t", group_ir=groups, estimator=est)
        for i, f in enumerate((1.0, 2.0)):
            ir = -np.expm1(f * log1m)
            se, t = level_se(ir, f * groups, 1e-6, km2, est)
            lo, hi = sweep.loc[i, ["ir_gt_1e-6_area_km2_ci95_low", "ir_gt_1e-6_area_km2_ci95_high"]]
            area = float((ir > 1e-6).sum() * grid.cell_area / 1e6)
            assert lo == pytest.approx(max(area - t * se["a"], 0.0), rel=1e-12, abs=1e-15)
            assert hi == pytest.approx(area + t * se["a"], rel=1e-12)
            assert t == (pytest.approx(t95(G - 1)) if est == "track" else 1.96)
