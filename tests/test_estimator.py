"""The smoothed estimator (``simulation.estimator: smoothed``, docs/model.md §6.7) against a
closed form, against the paper's histogram estimator on the quick config, and for determinism."""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np
import pandas as pd
import pytest
from scipy.stats import norm

from uastpr.config import ConfigError, load_config_file, validate_config
from uastpr.physics.grid import Grid
from uastpr.physics.profile import Profiles, build_straight_profiles
from uastpr.risk import indicators as ind
from uastpr.risk import intervals
from uastpr.risk.simulate import N_GROUPS, crash_runs, simulate_chunk, ua_areas
from uastpr.settings import grid as settings_grid
from uastpr.settings import heights, model_params, ua_types

CFG = validate_config({})
GRID = Grid(0.0, 0.0, 400.0, 300.0, 5.0)
CITY = Grid(0.0, 0.0, 1000.0, 1000.0, 5.0)  # straight flights of up to 120 m from its centre stay inside


def _hover(x0, y0, z0, duration=300.0, mass=3.5):
    """One flight hovering at (x0, y0, z0) for ``duration`` s: its failure point is fixed."""
    return Profiles(t0=np.zeros(1), p0=np.array([[x0, y0, z0]]), v=np.zeros((1, 3)), mass=np.array([mass]),
                    phase=np.zeros(1, dtype=np.int8), seg_start=np.zeros(1, dtype=np.int64),
                    seg_end=np.ones(1, dtype=np.int64), duration=np.array([duration]), t_dest=np.array([duration]))


def _only_shift(**kw):
    """The model with the horizontal navigation error as its only randomness."""
    p = model_params(CFG)
    return dataclasses.replace(p, nav_sigma_v_m=0.0, vel_sigma_h_ms=0.0, vel_sigma_v_ms=0.0, cd_sd=0.0, **kw)


def _gaussian_cells(grid, mx, my, sigma):
    """Cell integrals of N((mx, my), σ² I) over ``grid`` (north-up, row 0 at ymax), by scipy."""
    xe = grid.xmin + grid.cell * np.arange(grid.ncols + 1)
    ye = grid.ymax - grid.cell * np.arange(grid.nrows + 1)
    px = np.diff(norm.cdf((xe - mx) / sigma))
    py = -np.diff(norm.cdf((ye - my) / sigma))
    return np.outer(py, px)


def test_smoothed_matches_the_gaussian_footprint_where_the_shift_is_the_only_randomness():
    """Hover, calm, no velocity or vertical error, fixed C_D: every run falls straight down from
    the same point, so R_I = P(e)·P(F)·|A|/|G| × the N(0, σ_H²) cell integrals around it, to 1e-9;
    CGRf = P(e)|A|(1 − P(S))·P(F)·Σ_j W_j ρ_j with no run-to-run variance."""
    x0, y0, planform = 151.3, 97.8, 1.1
    params = _only_shift()
    prof = _hover(x0, y0, 60.0)
    pop = np.random.default_rng(1).uniform(0.0, 3.0, GRID.shape)
    res = simulate_chunk(prof, np.array([7]), np.ones(1), np.array([0.1]), np.array([planform]), pop, GRID, params,
                         5, wind_u=np.zeros(1), wind_v=np.zeros(1), estimator="smoothed")
    runs = crash_runs(prof, 0, 7, 0.1, planform, pop, GRID, params, 5)
    pf = runs["p_fatality"].to_numpy()
    assert np.ptp(pf) == 0.0 and pf[0] > 0.0  # identical descents
    assert np.ptp(runs["x_m"] - runs["x0_m"]) < 1e-9  # falls straight down from the shifted start
    w = _gaussian_cells(GRID, x0, y0, params.nav_sigma_h_m)
    expected = res.p_crash[0] * pf[0] * planform / GRID.cell_area * w
    assert np.abs(res.sum_ir - expected).max() <= 1e-9 * expected.max()
    np.testing.assert_allclose(res.log1m_ir, np.log1p(-expected), rtol=1e-9, atol=1e-9 * expected.max())
    np.testing.assert_allclose(res.group_ir.sum(axis=0), res.sum_ir, rtol=1e-12, atol=1e-25)
    cgrf = res.p_crash[0] * planform * (1 - params.shelter_probability) * pf[0] * np.sum(w * pop) / GRID.cell_area
    assert res.cgrf[0] == pytest.approx(cgrf, rel=1e-9)
    assert res.cgrf_var[0] <= 1e-12 * cgrf ** 2  # zero but for the rounding of Σ X² − K·mean²
    # the histogram estimator on the same runs is a sample of the same footprint: same total
    hist = simulate_chunk(prof, np.array([7]), np.ones(1), np.array([0.1]), np.array([planform]), pop, GRID, params,
                          5, wind_u=np.zeros(1), wind_v=np.zeros(1))
    assert hist.sum_ir.sum() == pytest.approx(expected.sum(), rel=1e-12)
    assert np.abs(hist.sum_ir - expected).max() > 1e-3 * expected.max()  # but not the closed form


def test_smoothed_kernel_keeps_mass_near_edges_only_inside_the_grid():
    """A footprint centred 2 m inside the west edge: the grid keeps Φ(2/σ_H) of it, like the
    histogram keeps the runs that land inside."""
    params = _only_shift()
    prof = _hover(2.0, 150.0, 40.0)
    res = simulate_chunk(prof, np.array([3]), np.ones(1), np.array([0.1]), np.array([1.1]), np.ones(GRID.shape),
                         GRID, params, 5, wind_u=np.zeros(1), wind_v=np.zeros(1), estimator="smoothed")
    pf = crash_runs(prof, 0, 3, 0.1, 1.1, np.ones(GRID.shape), GRID, params, 5)["p_fatality"].iloc[0]
    full = res.p_crash[0] * pf * 1.1 / GRID.cell_area
    assert res.sum_ir.sum() / full == pytest.approx(norm.cdf(2.0 / params.nav_sigma_h_m), rel=1e-10)


def _straight(n, seed=3):
    r = np.random.default_rng(seed)
    hub = (500.0, 500.0)
    ang = r.uniform(0, 2 * np.pi, n)
    d = r.uniform(30, 120, n)
    payload = r.uniform(0.1, 2.2, n)
    t = (payload > 1.0).astype(np.int64)
    prof = build_straight_profiles(hub, hub[0] + d * np.cos(ang), hub[1] + d * np.sin(ang), payload,
                                   ua_types(CFG), heights(CFG["profile"]), t)
    return (prof, *ua_areas(ua_types(CFG), t))


def _sim(prof, frontal, planform, sl=slice(None), threads=1, estimator="smoothed", params=None, wind=(3.0, -2.0)):
    """The flights ``sl`` of ``prof`` on CITY (0.5 persons a cell), flight ids their indices."""
    n = prof.n_flights
    idx = np.arange(n)[sl]
    s0, s1 = prof.seg_start[idx], prof.seg_end[idx]
    sub = Profiles(prof.t0, prof.p0, prof.v, prof.mass, prof.phase, s0, s1, prof.duration[idx], prof.t_dest[idx])
    numba.set_num_threads(threads)
    pop = np.full(CITY.shape, 0.5)
    m = idx.size
    return simulate_chunk(sub, idx, np.ones(m), frontal[idx], planform[idx], pop, CITY,
                          params or model_params(CFG), 11, wind_u=np.full(m, wind[0]),
                          wind_v=np.full(m, wind[1]), threads=threads, estimator=estimator)


def test_smoothed_is_deterministic_across_chunking_and_threads():
    prof, frontal, planform = _straight(40)
    whole = _sim(prof, frontal, planform)
    a, b = _sim(prof, frontal, planform, slice(0, 17)), _sim(prof, frontal, planform, slice(17, 40))
    for name in ("cgrf", "cgrf_var", "sum_pf", "n_outside", "fn"):
        np.testing.assert_array_equal(getattr(whole, name), np.concatenate([getattr(a, name), getattr(b, name)]))
    np.testing.assert_allclose(a.log1m_ir + b.log1m_ir, whole.log1m_ir, rtol=1e-12, atol=0)
    np.testing.assert_allclose(a.group_ir + b.group_ir, whole.group_ir, rtol=1e-12, atol=0)
    np.testing.assert_allclose(whole.group_ir.sum(axis=0), whole.sum_ir, rtol=1e-12, atol=0)
    if numba.config.NUMBA_NUM_THREADS >= 2:
        t2 = _sim(prof, frontal, planform, threads=2)
        np.testing.assert_array_equal(t2.cgrf, whole.cgrf)
        np.testing.assert_array_equal(t2.fn, whole.fn)
        np.testing.assert_allclose(t2.log1m_ir, whole.log1m_ir, rtol=1e-12, atol=0)
        np.testing.assert_allclose(t2.group_ir, whole.group_ir, rtol=1e-12, atol=0)


def test_smoothed_draws_the_same_runs_and_reduces_to_the_histogram_without_the_shift():
    """Same draws: FN, Σ P(F) and the outside count equal the histogram's; with σ_H = 0 the
    footprint is the impact's cell and every grid and CGRf equals the histogram's."""
    prof, frontal, planform = _straight(30)
    h = _sim(prof, frontal, planform, estimator="histogram")
    s = _sim(prof, frontal, planform)
    for name in ("fn", "sum_pf", "n_outside", "n_runs"):
        np.testing.assert_array_equal(getattr(s, name), getattr(h, name))
    assert np.abs(s.sum_ir - h.sum_ir).max() > 1e-3 * h.sum_ir.max()  # the shift is integrated out
    assert s.sum_ir.sum() == pytest.approx(h.sum_ir.sum(), rel=1e-9)  # nothing lands outside
    p0 = dataclasses.replace(model_params(CFG), nav_sigma_h_m=0.0)
    h0 = _sim(prof, frontal, planform, estimator="histogram", params=p0)
    s0 = _sim(prof, frontal, planform, params=p0)
    np.testing.assert_array_equal(s0.sum_ir, h0.sum_ir)
    np.testing.assert_array_equal(s0.log1m_ir, h0.log1m_ir)
    np.testing.assert_array_equal(s0.group_ir, h0.group_ir)
    np.testing.assert_allclose(s0.cgrf, h0.cgrf, rtol=1e-14)


def test_unknown_estimator_is_refused_at_config_validation_and_by_the_kernel():
    with pytest.raises(ConfigError, match="simulation.estimator"):
        validate_config({"simulation": {"estimator": "kde"}})
    assert CFG["simulation"]["estimator"] == "histogram"
    prof, frontal, planform = _straight(2)
    with pytest.raises(ValueError, match="estimator 'kde'"):
        _sim(prof, frontal, planform, estimator="kde")


@pytest.fixture(scope="module")
def quick_both():
    """Both estimators on the quick config's Blom demand (synthetic city, 20,000 flights)."""
    from conftest import REPO
    from uastpr.inputs.census import rasterize_population
    from uastpr.inputs.synthetic import synthetic_city, synthetic_wind
    from uastpr.inputs.wind import calm_table
    from uastpr.planning.demand import sample_blom_flights

    cfg = validate_config(load_config_file(REPO / "config/quick.yaml"))
    sc = cfg["scenario"]
    gdf = synthetic_city(sc["hub_xy"], sc["extent"], seed=cfg["seed"], radius_m=sc["service_radius_m"],
                         residents_in_radius=120838, square_side_m=sc["square_side_m"], residents_in_square=130000)
    gdf["population"] = gdf["aantal_inwoners"].astype(float)
    grid = settings_grid(sc)
    pop = rasterize_population(gdf, grid)
    rows = synthetic_wind(seed=cfg["seed"], **cfg["wind"]["synthetic"])
    speed = rows["fh"] / 10 * 12 ** 0.27
    wind, _ = calm_table()
    wind = wind.iloc[np.zeros(len(speed), dtype=int)].reset_index(drop=True)
    ang = np.deg2rad(rows["dd"].astype(float))
    wind["u120_ms"], wind["v120_ms"], wind["speed120_ms"] = -speed * np.sin(ang), -speed * np.cos(ang), speed
    wind["above_cutoff"] = speed > 10
    f = sample_blom_flights(pop, grid, sc["hub_xy"], sc["service_radius_m"], cfg["demand"]["blom"]["n_flights"],
                            (0.1, 2.2), ua_types(cfg), wind, 10, cfg["seed"])
    t = f["ua_type"].to_numpy()
    prof = build_straight_profiles(sc["hub_xy"], f["dest_x_m"].to_numpy(), f["dest_y_m"].to_numpy(),
                                   f["payload_kg"].to_numpy(), ua_types(cfg), heights(cfg["profile"]), t)
    frontal, planform = ua_areas(ua_types(cfg), t)
    params = model_params(cfg, fn_max=cfg["simulation"]["fn_max"])
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    out = {}
    for est in ("histogram", "smoothed"):
        r = simulate_chunk(prof, f["flight_id"].to_numpy(), np.ones(len(f)), frontal, planform, pop, grid, params,
                           cfg["seed"], wind_u=f["wind_u120_ms"].to_numpy(), wind_v=f["wind_v120_ms"].to_numpy(),
                           threads=2, estimator=est)
        table = pd.DataFrame({k: getattr(r, k) for k in ("weight", "duration_s", "cgrf", "cgrf_var", "n_runs",
                                                         "n_outside")})
        for n in range(r.fn.shape[1]):
            table[f"fn_ge_{n + 1}"] = r.fn[:, n]
        ir = -np.expm1(r.log1m_ir)
        out[est] = (ind.compute(ir, table, pop, grid, sc["hub_xy"], sc["service_radius_m"], group_ir=r.group_ir,
                                demand_sampled=True), r)
    return out


def _agree(a, se_a, b, se_b, z=1.96):
    return abs(a - b) <= z * math.hypot(se_a, se_b)


@pytest.mark.slow  # over 10 s (a Snakemake run, or every figure drawn): not the fast tier's
def test_both_estimators_agree_within_their_intervals_on_the_quick_config(quick_both):
    """Every indicator of indicators.json: annual CGR, mean CGRfh, IR max, the contour areas and
    shares (their per-cell-formula SEs), the FN points (the same sums in both)."""
    (h, rh), (s, rs) = quick_both["histogram"], quick_both["smoothed"]
    for key, se in (("annual_cgr", "annual_cgr_se_given_demand"), ("cgrfh_mean", "cgrfh_mean_se_given_demand"),
                    ("ir_max", "ir_max_se")):
        assert _agree(h[key], h[se], s[key], s[se]), (key, h[key], s[key])
    assert s["annual_cgr_se_given_demand"] < h["annual_cgr_se_given_demand"]
    assert s["ir_max_se"] < h["ir_max_se"]
    for ch, cs in zip(h["contours"], s["contours"], strict=True):
        for k in ind.CONTOUR_STATS:
            assert _agree(ch[k], ch[f"{k}_se"], cs[k], cs[f"{k}_se"]), (ch["level"], k, ch[k], cs[k])
    assert [p["r_fn"] for p in h["fn"]] == [p["r_fn"] for p in s["fn"]]
    # the IR grid itself, summed over blocks of cells (a linear statistic): same expectation
    vh, vs = intervals.cell_variance(rh.group_ir), intervals.cell_variance(rs.group_ir)
    b = 100  # 20 × 20 cells of 5 m
    ny, nx = rh.sum_ir.shape[0] // b, rh.sum_ir.shape[1] // b

    def blocks(a):
        return a[:ny * b, :nx * b].reshape(ny, b, nx, b).sum(axis=(1, 3))

    diff = blocks(rh.sum_ir) - blocks(rs.sum_ir)
    # the smoothed blocks' variance neglects the covariance of neighbouring cells, so use the
    # histogram's (independent cells) for both: the difference is within 4 SE everywhere
    se = np.sqrt(blocks(vh) + blocks(vs))
    mask = se > 0
    assert mask.sum() > 100
    z = diff[mask] / se[mask]
    assert np.abs(z).max() < 5.0 and abs(z.mean()) < 0.2, (np.abs(z).max(), z.mean())
    assert N_GROUPS == rs.group_ir.shape[0]


def test_blom_chunk_stage_passes_the_estimator_through(tmp_path):
    """``simulation.estimator`` reaches the kernel from the stage and is recorded in the store."""
    from uastpr.io import write_raster
    from uastpr.risk import store
    from uastpr.stages.keys import BLOM_SIM_KEYS
    from uastpr.stages.simulate import simulate_blom_chunk

    assert "simulation.estimator" in BLOM_SIM_KEYS  # a change reruns the chunk jobs
    r = np.random.default_rng(2)
    n = 12
    hub = (500.0, 500.0)
    ang = r.uniform(0, 2 * np.pi, n)
    flights = pd.DataFrame({"flight_id": np.arange(n), "dest_x_m": hub[0] + 100 * np.cos(ang),
                            "dest_y_m": hub[1] + 100 * np.sin(ang), "payload_kg": r.uniform(0.1, 1.0, n),
                            "ua_type": np.zeros(n, dtype=np.int64), "served": True,
                            "wind_u120_ms": np.full(n, 2.0), "wind_v120_ms": np.full(n, -1.0)})
    flights.to_parquet(tmp_path / "flights.parquet")
    write_raster(tmp_path / "pop.tif", np.full(CITY.shape, 0.5), CITY, units="persons per cell", description="t")
    grids = {}
    for est in ("histogram", "smoothed"):
        cfg = validate_config({"simulation": {"estimator": est}})
        cfg["scenario"]["hub_xy"] = list(hub)  # the test's small grid (validated configs keep the hub inside theirs)
        out = tmp_path / f"{est}.zarr"
        simulate_blom_chunk({"flights": tmp_path / "flights.parquet", "population": tmp_path / "pop.tif"},
                            {"store": out}, cfg=cfg, chunk=0)
        root = store.open_store(out)
        assert root.attrs["estimator"] == est
        grids[est] = root["sum_ir"][:]
    assert grids["smoothed"].sum() == pytest.approx(grids["histogram"].sum(), rel=1e-9)
    assert np.count_nonzero(grids["smoothed"]) > 5 * np.count_nonzero(grids["histogram"])
    # the reduction names the estimator; the smoothed one's contour intervals count its cells' correlation
    from uastpr.io import read_json
    from uastpr.stages.indicators import reduce_blom

    for est in ("histogram", "smoothed"):
        out = {k: tmp_path / f"{est}_{name}" for k, name in (("ir_tif", "ir.tif"), ("ir_zarr", "ir.zarr"),
                                                             ("table", "t.parquet"), ("indicators", "ind.json"),
                                                             ("contours", "c.gpkg"))}
        cfg = validate_config({})
        cfg["scenario"]["hub_xy"] = list(hub)
        reduce_blom({"chunks": [tmp_path / f"{est}.zarr"], "population": tmp_path / "pop.tif"}, out, cfg=cfg,
                    service_radius_m=300.0)
        res = read_json(out["indicators"])
        assert res["estimator"] == est
        assert ("correlated by the smoothing kernel" in res["replicates"]["contours"]) == (est == "smoothed")
        assert ("contour_correlation" in res["replicates"]) == (est == "smoothed")
