"""Crash Monte Carlo: estimators against hand computations, determinism, empty areas, FN = CGR."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

from uastpr.config import validate_config
from uastpr.physics.descent import _shear_table, ballistic_impact
from uastpr.physics.fatality import p_fatality
from uastpr.physics.grid import Grid
from uastpr.physics.profile import build_straight_profiles, reference_state
from uastpr.risk.indicators import FlightSums
from uastpr.risk.simulate import _WRAPPER_FIELDS, KernelModel, ModelParams, _kernel_model, crash_runs, simulate_chunk
from uastpr.settings import heights, model_params, ua_types

CFG = validate_config({})
SMALL, LARGE = ua_types(CFG)
GRID = Grid(0.0, 0.0, 4000.0, 4000.0, 5.0)
HUB = (1000.0, 2000.0)


def _params(**kw):
    return dataclasses.replace(model_params(CFG), **kw)


def _flights(n, seed=3, radius=900.0):
    r = np.random.default_rng(seed)
    ang = r.uniform(0, 2 * np.pi, n)
    d = r.uniform(100, radius, n)
    return HUB[0] + d * np.cos(ang) + 1000.0, HUB[1] + d * np.sin(ang), r.uniform(0.1, 2.2, n)


def _run(n=60, pop=None, params=None, threads=1, ids=None, sl=slice(None), wind=(0.0, 0.0), seed=11, blocks=None):
    x, y, payload = _flights(n)
    ua_idx = (payload > 1.0).astype(np.int64)
    prof = build_straight_profiles(HUB, x[sl], y[sl], payload[sl], ua_types(CFG), heights(CFG["profile"]), ua_idx[sl])
    frontal = np.array([SMALL.frontal_area_m2, LARGE.frontal_area_m2])[ua_idx[sl]]
    planform = np.array([SMALL.planform_area_m2, LARGE.planform_area_m2])[ua_idx[sl]]
    pop = np.full(GRID.shape, 0.25) if pop is None else pop
    ids = np.arange(n)[sl] if ids is None else ids
    m = prof.n_flights
    numba.set_num_threads(threads)
    return simulate_chunk(prof, ids, np.ones(m), frontal, planform, pop, GRID, params or _params(), seed,
                          wind_u=np.full(m, wind[0]), wind_v=np.full(m, wind[1]), threads=threads, blocks=blocks)



def reduce_chunks(tmp_path, results, attrs=None):
    """Write ``results`` (kernel results on ``GRID``) as chunk stores and reduce them with the
    ``reduce_blom`` stage over 0.25 persons per cell; returns (outputs, population)."""
    from uastpr.io import write_raster
    from uastpr.risk import store
    from uastpr.stages.indicators import reduce_blom

    paths = []
    for k, res in enumerate(results):
        p = tmp_path / f"chunk_{k}.zarr"
        store.write_chunk(res, p, GRID, extra={"ua_type": np.zeros(res.flight_id.size, dtype=np.int8)}, attrs=attrs)
        paths.append(p)
    pop = np.full(GRID.shape, 0.25)
    write_raster(tmp_path / "pop.tif", pop, GRID, units="persons per cell", description="test")
    out = {k: tmp_path / name for k, name in (("ir_tif", "ir.tif"), ("ir_zarr", "ir.zarr"), ("table", "t.parquet"),
                                              ("indicators", "ind.json"), ("contours", "c.gpkg"))}
    cfg = {"seed": 1, "scenario": {"hub_xy": list(HUB)}, "ua_types": [{"name": "small"}]}
    reduce_blom({"chunks": paths, "population": tmp_path / "pop.tif"}, out, cfg=cfg, service_radius_m=900.0)
    return out, pop

def test_uniform_city_calm_no_noise_matches_hand_computation():
    """CGRf = P(crash)|A|(1−P(S)) ρ · mean P(F), with mean P(F) from an independent slow reference."""
    params = _params(nav_sigma_h_m=0.0, nav_sigma_v_m=0.0, vel_sigma_h_ms=0.0, vel_sigma_v_ms=0.0, cd_sd=0.0,
                     shear_exponent=0.0)
    rho = 0.004  # persons per m² (4000 per km²)
    pop = np.full(GRID.shape, rho * GRID.cell_area)
    dest = np.array([2600.0]), np.array([2000.0])
    prof = build_straight_profiles(HUB, *dest, np.array([1.5]), LARGE, heights(CFG["profile"]))
    res = simulate_chunk(prof, np.array([5]), np.ones(1), np.array([LARGE.frontal_area_m2]),
                         np.array([LARGE.planform_area_m2]), pop, GRID, params, 4, wind_u=np.zeros(1),
                         wind_v=np.zeros(1))
    # slow reference: the nominal state at uniform failure times, public descent and fatality APIs
    T = float(prof.duration[0])
    u = np.random.default_rng(0).uniform(0, T, 4000)
    poly = np.array([HUB, (dest[0][0], dest[1][0])])
    st = np.array([reference_state(poly, 1.5, LARGE, heights(CFG["profile"]), t) for t in u])
    imp = ballistic_impact(st[:, 2], st[:, 3:6], st[:, 6], 0.7, LARGE.frontal_area_m2)
    pf = p_fatality(imp["energy_j"])
    p_crash = -np.expm1(-3.42e-4 * T / 3600)
    expect = p_crash * LARGE.planform_area_m2 * 0.1 * rho * pf.mean()
    se = p_crash * LARGE.planform_area_m2 * 0.1 * rho * pf.std() / np.sqrt(pf.size)
    assert res.n_outside[0] == 0
    assert abs(res.cgrf[0] - expect) < 3 * np.hypot(se, np.sqrt(res.cgrf_var[0]))
    assert res.n_runs[0] == np.ceil(T)


def test_zero_noise_impacts_lie_on_the_track_plus_forward_throw():
    params = _params(nav_sigma_h_m=0.0, nav_sigma_v_m=0.0, vel_sigma_h_ms=0.0, vel_sigma_v_ms=0.0, cd_sd=0.0)
    prof = build_straight_profiles(HUB, np.array([2500.0]), np.array([2000.0]), np.array([0.5]), SMALL, heights(CFG["profile"]))
    runs = crash_runs(prof, 0, 1, SMALL.frontal_area_m2, SMALL.planform_area_m2, np.zeros(GRID.shape), GRID,
                      params, 9)
    assert np.allclose(runs["y_m"], 2000.0, atol=1e-9)              # on the ground track
    throw = runs["x_m"] - runs["x0_m"]
    vacuum = ballistic_impact(runs["z0_m"], runs[["vx0_ms", "vy0_ms", "vz0_ms"]].to_numpy(), runs["mass_kg"], 0.0, 0.1)
    moving = np.abs(runs["vx0_ms"]) > 0
    assert np.all(np.sign(throw[moving]) == np.sign(runs["vx0_ms"][moving]))     # thrown forward (or back inbound)
    assert np.all(np.abs(throw) <= np.abs(vacuum["offset_m"][:, 0]) + 1e-9)      # drag-limited
    assert np.all(runs["energy_j"] <= vacuum["energy_j"] + 1e-9)


def test_empty_area_has_zero_cgr_and_ir_only_where_it_crashes():
    res = _run(n=20, pop=np.zeros(GRID.shape))
    assert np.all(res.cgrf == 0) and np.all(res.fn == 0)
    ir = -np.expm1(res.log1m_ir)
    assert ir.max() > 0
    # IR only where runs crash: within a descent's reach (< 300 m) of some flight's ground track
    x, y, _ = _flights(20)
    cx, cy = np.meshgrid(GRID.x_centres(), GRID.y_centres())
    near = np.full(GRID.shape, np.inf)
    for xd, yd in zip(x, y):
        dx, dy = xd - HUB[0], yd - HUB[1]
        t = np.clip(((cx - HUB[0]) * dx + (cy - HUB[1]) * dy) / (dx * dx + dy * dy), 0, 1)
        near = np.minimum(near, np.hypot(cx - HUB[0] - t * dx, cy - HUB[1] - t * dy))
    assert ir[near > 300].max() == 0 and ir[near < 50].max() > 0


def test_ir_product_equals_sum_where_small_and_fn_sums_to_cgr():
    res = _run(n=80)
    ir = -np.expm1(res.log1m_ir)
    small = res.sum_ir < 1e-4
    np.testing.assert_allclose(ir[small], res.sum_ir[small], rtol=1e-4)
    assert np.all(ir <= res.sum_ir + 1e-18)
    import pandas as pd

    # Σ_n Σ_i P{n_F^i >= n} = Σ_i CGRf_i exactly (E[Poisson] = Σ_n P(N >= n)); the product form
    # R_FN differs from the sum by O(Σ_i P) relative
    assert res.fn.sum() == pytest.approx(res.cgrf.sum(), rel=1e-9, abs=0)
    table = pd.DataFrame({"weight": res.weight, "duration_s": res.duration_s, "cgrf": res.cgrf,
                          "cgrf_var": res.cgrf_var, "n_runs": res.n_runs, "n_outside": res.n_outside,
                          **{f"fn_ge_{n + 1}": res.fn[:, n] for n in range(res.fn.shape[1])}})
    sums = FlightSums()
    sums.add(table)
    assert sum(p["r_fn"] for p in sums.fn()) == pytest.approx(res.cgrf.sum(), rel=1e-5, abs=0)
    assert np.sum(sums.fn_lin) == pytest.approx(res.cgrf.sum(), rel=1e-9, abs=0)


def test_per_flight_results_do_not_depend_on_chunking():
    whole = _run(n=90, threads=1)
    a = _run(n=90, sl=slice(0, 37), threads=1)
    b = _run(n=90, sl=slice(37, 90), threads=1)
    for name in ("cgrf", "cgrf_var", "sum_pf", "n_runs", "n_outside", "p_crash"):
        np.testing.assert_array_equal(getattr(whole, name), np.concatenate([getattr(a, name), getattr(b, name)]))
    np.testing.assert_array_equal(whole.fn, np.concatenate([a.fn, b.fn]))
    ir1 = -np.expm1(whole.log1m_ir)
    ir2 = -np.expm1(a.log1m_ir + b.log1m_ir)
    np.testing.assert_allclose(ir2, ir1, rtol=1e-12, atol=0)
    # the replicate grids: the group of a run is a function of (seed, flight, run), so chunking
    # changes them only by rounding; they add up to the sum form
    np.testing.assert_allclose(a.group_ir + b.group_ir, whole.group_ir, rtol=1e-12, atol=0)
    np.testing.assert_allclose(whole.group_ir.sum(axis=0), whole.sum_ir, rtol=1e-12, atol=0)
    assert whole.group_ir.shape == (10, *GRID.shape) and (whole.group_ir > 0).sum(axis=(1, 2)).min() > 0


def test_runs_fall_in_balanced_replicate_groups_keyed_by_flight_and_run():
    from uastpr.risk.simulate import N_GROUPS, run_group

    g = run_group(3, 17, np.arange(245))
    assert set(np.bincount(g, minlength=N_GROUPS)) == {24, 25}
    np.testing.assert_array_equal(np.diff(g) % N_GROUPS, 1)  # consecutive runs, consecutive groups
    offsets = run_group(3, np.arange(2000), 0)
    assert np.bincount(offsets, minlength=N_GROUPS).min() > 150  # the offsets spread over the groups
    assert not np.array_equal(offsets, run_group(4, np.arange(2000), 0))
    np.testing.assert_array_equal(run_group(3, np.arange(2000), 5), (offsets + 5) % N_GROUPS)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 Numba threads (NUMBA_NUM_THREADS=1)")
def test_per_flight_results_do_not_depend_on_threads():
    whole = _run(n=90, threads=1)
    ir1 = -np.expm1(whole.log1m_ir)
    a = _run(n=90, sl=slice(0, 37), threads=2)
    b = _run(n=90, sl=slice(37, 90), threads=2)
    np.testing.assert_array_equal(whole.cgrf, np.concatenate([a.cgrf, b.cgrf]))
    np.testing.assert_allclose(-np.expm1(a.log1m_ir + b.log1m_ir), ir1, rtol=1e-12, atol=0)
    t2 = _run(n=90, threads=2)
    np.testing.assert_array_equal(t2.cgrf, whole.cgrf)
    np.testing.assert_allclose(-np.expm1(t2.log1m_ir), ir1, rtol=1e-12, atol=0)
    np.testing.assert_allclose(t2.group_ir, whole.group_ir, rtol=1e-12, atol=0)
    np.testing.assert_allclose(a.group_ir + b.group_ir, whole.group_ir, rtol=1e-12, atol=0)


def test_blocks_not_threads_set_the_grids_sums():
    """The blocks, not the threads, decide how a chunk's grids are summed: 2 blocks on 1 thread
    give the grids of 1 block to rounding only, not the same bits."""
    from uastpr.stages.simulate import BLOM_CHUNK_BLOCKS

    two = _run(n=90, threads=1, blocks=BLOM_CHUNK_BLOCKS)
    one = _run(n=90, threads=1)
    np.testing.assert_array_equal(two.cgrf, one.cgrf)
    np.testing.assert_allclose(two.log1m_ir, one.log1m_ir, rtol=1e-12, atol=0)
    np.testing.assert_allclose(two.group_ir, one.group_ir, rtol=1e-12, atol=0)
    assert not np.array_equal(two.log1m_ir, one.log1m_ir)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 Numba threads (NUMBA_NUM_THREADS=1)")
def test_grids_of_fixed_blocks_do_not_depend_on_threads():
    """With the blocks fixed (a Blom chunk job's BLOM_CHUNK_BLOCKS) the grids are the same bits on
    1 and 2 threads, and those of 2 threads with a block each (the default blocks = threads)."""
    from uastpr.stages.simulate import BLOM_CHUNK_BLOCKS

    one = _run(n=90, threads=1, blocks=BLOM_CHUNK_BLOCKS)
    two = _run(n=90, threads=2, blocks=BLOM_CHUNK_BLOCKS)
    per_thread = _run(n=90, threads=BLOM_CHUNK_BLOCKS)
    for name in ("log1m_ir", "sum_ir", "group_ir", "cgrf", "fn"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name))
        np.testing.assert_array_equal(getattr(one, name), getattr(per_thread, name))


def test_runs_outside_the_raster_are_counted():
    res = _run(n=30, sl=slice(None))
    assert res.n_outside.sum() == 0
    x, y, payload = np.array([3990.0]), np.array([2000.0]), np.array([0.5])
    prof = build_straight_profiles(HUB, x, y, payload, SMALL, heights(CFG["profile"]))
    r = simulate_chunk(prof, np.array([1]), np.ones(1), np.array([0.1]), np.array([1.1]), np.ones(GRID.shape), GRID,
                       _params(), 2, wind_u=np.array([9.0]), wind_v=np.zeros(1))
    assert 0 < r.n_outside[0] < r.n_runs[0]


def test_he_mode_draws_a_wind_hour_per_run():
    prof = build_straight_profiles(HUB, np.array([2500.0]), np.array([2000.0]), np.array([1.0]), SMALL, heights(CFG["profile"]))
    hours = np.array([[8.0, 0.0], [-8.0, 0.0]])
    runs = crash_runs(prof, 0, 1, 0.1, 1.1, np.zeros(GRID.shape), GRID, _params(), 5, wind_hours_uv=hours)
    share = (runs["wind_u_ms"] > 0).mean()
    assert set(np.unique(runs["wind_u_ms"])) == {-8.0, 8.0} and 0.4 < share < 0.6
    half = crash_runs(prof, 0, 1, 0.1, 1.1, np.zeros(GRID.shape), GRID, _params(wind_speed_factor=0.5), 5,
                      wind_hours_uv=hours)
    np.testing.assert_array_equal(half["wind_u_ms"], 0.5 * runs["wind_u_ms"])


def test_estimates_from_stored_runs_equal_the_kernel():
    """The estimator core applied to the runs that crash_runs returns reproduces simulate_chunk per path."""
    from uastpr.risk.estimator import estimate_runs as estimate_from_runs

    params = _params()
    x, y, payload = _flights(6)
    prof = build_straight_profiles(HUB, x, y, np.full(6, 1.0), SMALL, heights(CFG["profile"]))
    pop = np.random.default_rng(5).uniform(0, 0.5, GRID.shape)
    hours = np.array([[3.0, 1.0], [-2.0, 4.0], [0.0, 0.0]])
    w = np.arange(1.0, 7.0) * 100
    ids = np.arange(6) + 40
    res = simulate_chunk(prof, ids, w, np.full(6, 0.1), np.full(6, 1.1), pop, GRID, params, 8, wind_hours_uv=hours)
    runs = [crash_runs(prof, i, ids[i], 0.1, 1.1, pop, GRID, params, 8, wind_hours_uv=hours) for i in range(6)]
    est = estimate_from_runs(np.concatenate([np.full(len(r), i) for i, r in enumerate(runs)]),
                             np.concatenate([r["cell"] for r in runs]), np.concatenate([r["energy_j"] for r in runs]),
                             6, res.duration_s, res.n_runs, w, np.full(6, 1.1), pop, GRID,
                             failure_rate_per_h=params.failure_rate_per_h, fatality_a_j=params.fatality_a_j,
                             fatality_b=params.fatality_b, shelter_probability=params.shelter_probability,
                             fn_max=params.fn_max, flight_id=ids, seed=8)
    np.testing.assert_allclose(est["cgrf"], res.cgrf, rtol=1e-12)
    np.testing.assert_allclose(est["group_ir"], res.group_ir, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(est["group_ir"].sum(axis=0), res.sum_ir, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(est["cgrf_var"], res.cgrf_var, rtol=1e-9)
    np.testing.assert_allclose(est["fn"], res.fn, rtol=1e-9, atol=1e-300)
    np.testing.assert_allclose(est["log1m_ir"], res.log1m_ir, rtol=1e-12, atol=1e-300)
    np.testing.assert_array_equal(est["n_outside"], res.n_outside)
    np.testing.assert_allclose(est["sum_ir"], res.sum_ir, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(est["sum_pf"], res.sum_pf, rtol=1e-12)
    # a changed fatality model changes P(F) only: a larger a lowers every CGRf
    est2 = estimate_from_runs(np.concatenate([np.full(len(r), i) for i, r in enumerate(runs)]),
                              np.concatenate([r["cell"] for r in runs]),
                              np.concatenate([r["energy_j"] for r in runs]), 6, res.duration_s, res.n_runs, w,
                              np.full(6, 1.1), pop, GRID, failure_rate_per_h=params.failure_rate_per_h,
                              fatality_a_j=2000.0, fatality_b=params.fatality_b,
                              shelter_probability=params.shelter_probability, fn_max=params.fn_max)
    assert np.all(est2["cgrf"] < est["cgrf"])


def test_streamed_reduction_equals_one_table(tmp_path):
    """The production reduction (rule reduce_blom) streams three chunk stores; its indicators
    and flight table equal those of the whole table at once, and its IR map the product over
    the chunks' grids."""
    import pandas as pd

    from uastpr.io import read_json, read_raster
    from uastpr.risk import store
    from uastpr.risk.indicators import compute

    results = [_run(n=60, sl=sl) for sl in (slice(0, 20), slice(20, 45), slice(45, 60))]
    out, pop = reduce_chunks(tmp_path, results)
    b = read_json(out["indicators"])
    whole = pd.read_parquet(out["table"])
    assert whole["flight_id"].is_monotonic_increasing and len(whole) == 60
    ir = -np.expm1(sum(r.log1m_ir for r in results))
    np.testing.assert_allclose(read_raster(out["ir_tif"])[0], ir, rtol=1e-12, atol=0)
    a = compute(ir, whole, pop, GRID, HUB, 900.0)
    assert a["n_flights"] == b["n_flights"] == 60 and a["n_runs"] == b["n_runs"] > 0
    for key in ("annual_cgr", "annual_cgr_se", "cgrfh_mean", "cgrfh_max", "fn_sum", "fn_sum_linear", "ir_max"):
        assert b[key] == pytest.approx(a[key], rel=1e-12, abs=0), key
    assert b["annual_cgr"] == pytest.approx(sum(float(r.cgrf.sum()) for r in results), rel=1e-12, abs=0)
    with pytest.raises(ValueError, match="overlap"):
        list(store.iter_chunks([tmp_path / "chunk_1.zarr", tmp_path / "chunk_0.zarr"], GRID))


MODEL_FIELDS = [f.name for f in dataclasses.fields(ModelParams)]


def test_kernel_model_carries_every_model_param_by_name():
    """Each ModelParams field reaches the kernel under its own name and value, or is one of the
    few the wrappers apply before the kernel (P(e|i), K_i, the wind factor)."""
    params = _params(fn_max=7, wind_ref_height_m=100.0)
    model = _kernel_model(params)
    in_kernel = set(KernelModel._fields) - {"shear_table"}
    assert in_kernel | set(_WRAPPER_FIELDS) == set(MODEL_FIELDS) and not in_kernel & set(_WRAPPER_FIELDS)
    for name in in_kernel:
        assert getattr(model, name) == getattr(params, name), name
        assert type(getattr(model, name)) is (int if name == "fn_max" else float), name
    np.testing.assert_array_equal(model.shear_table, _shear_table(params.shear_exponent, 100.0))


#: A changed value of each ModelParams field (the base case has wind, shear and population).
CHANGED = {"failure_rate_per_h": 1e-3, "runs_per_second": 2.0, "runs_per_flight": 50, "nav_sigma_h_m": 10.0,
           "nav_sigma_v_m": 2.0, "vel_sigma_h_ms": 4.0, "vel_sigma_v_ms": 4.0, "cd_mean": 0.5, "cd_sd": 0.1,
           "cd_min": 0.6, "gravity_ms2": 9.7, "air_density_kgm3": 1.0, "fatality_a_j": 200.0, "fatality_b": 0.3,
           "shelter_probability": 0.5, "shear_exponent": 0.14, "wind_speed_factor": 1.5, "fn_max": 5,
           "wind_ref_height_m": 100.0}


@pytest.mark.parametrize("name", MODEL_FIELDS)
def test_every_model_param_changes_the_result(name):
    """No ModelParams field is lost on the way into the kernel: changing any one changes what the
    kernel itself returns (not only what the wrapper computes from it, as CGRf from Σ X)."""
    base = _run(n=8, wind=(6.0, -3.0))
    params = _params(**{name: CHANGED[name]})
    assert getattr(params, name) != getattr(_params(), name)
    res = _run(n=8, wind=(6.0, -3.0), params=params)
    from_kernel = ("n_outside", "sum_pf", "fn", "log1m_ir", "sum_ir")
    assert any(not np.array_equal(getattr(res, a), getattr(base, a)) for a in from_kernel), name
    np.testing.assert_array_equal(res.duration_s, base.duration_s)  # the profile is not a model parameter


def test_fewer_threads_than_the_default_still_compile():
    """set_threads below Numba's default (snakemake --cores 1, or 2 threads on a bigger node)
    leaves the next compilation working: it used to write NUMBA_NUM_THREADS into the
    environment, which Numba refuses once its thread pool runs."""
    code = ("import numba, numpy as np\n"
            "from uastpr._numba import set_threads\n"
            "n = set_threads(1)\n"
            "f = numba.njit(parallel=True)(lambda a: a.sum())\n"
            "print(n, numba.get_num_threads(), f(np.ones(10)))\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_NUM_THREADS"}
    env["NUMBA_NUM_THREADS"] = "2"  # a default above the 1 thread set, on any machine
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["1", "1", "10.0"]


def test_blocked_run_estimates_equal_all_runs_at_once():
    """The estimator core (uastpr.risk.estimator.PathEstimator, histogram), fed the stored runs in
    blocks of any size (a path's runs split across blocks), gives the NumPy reference estimator's
    arrays (tests/naive.py) bit for bit."""
    from naive import estimate_from_runs

    from uastpr.risk.estimator import PathEstimator

    params = _params()
    x, y, _ = _flights(6)
    prof = build_straight_profiles(HUB, x, y, np.full(6, 1.0), SMALL, heights(CFG["profile"]))
    pop = np.random.default_rng(5).uniform(0, 0.5, GRID.shape)
    hours = np.array([[3.0, 1.0], [-2.0, 4.0], [0.0, 0.0]])
    w = np.arange(1.0, 7.0) * 100
    ids = np.arange(6) + 40
    runs = [crash_runs(prof, i, ids[i], 0.1, 1.1, pop, GRID, params, 8, wind_hours_uv=hours) for i in range(6)]
    path = np.concatenate([np.full(len(r), i) for i, r in enumerate(runs)])
    cell = np.concatenate([r["cell"] for r in runs])
    energy = np.concatenate([r["energy_j"] for r in runs])
    K = np.array([len(r) for r in runs])
    T = prof.duration
    kw = dict(failure_rate_per_h=params.failure_rate_per_h, fatality_a_j=params.fatality_a_j,
              fatality_b=params.fatality_b, shelter_probability=params.shelter_probability, fn_max=params.fn_max,
              flight_id=ids, seed=8)
    ref = estimate_from_runs(path, cell, energy, 6, T, K, w, np.full(6, 1.1), pop, GRID, **kw)
    assert K.min() > 7
    for block in (7, 100, path.size):
        est = PathEstimator(6, T, K, w, np.full(6, 1.1), pop, GRID, **kw)
        for lo in range(0, path.size, block):
            est.add(path[lo:lo + block], cell[lo:lo + block], energy[lo:lo + block])
        got = est.result()
        assert set(got) == set(ref)
        for k, a in ref.items():
            assert np.asarray(got[k]).dtype == np.asarray(a).dtype and np.array_equal(got[k], a), (block, k)
            assert np.asarray(got[k]).tobytes() == np.asarray(a).tobytes(), (block, k)
    est = PathEstimator(6, T, K, w, np.full(6, 1.1), pop, GRID, **kw)
    est.add(path[:-1], cell[:-1], energy[:-1])
    with pytest.raises(ValueError, match="1 of 6 paths are missing"):
        est.result()
