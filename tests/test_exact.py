"""Exact checks of the crash kernel against independent hand computations.

Every random number of a run is rebuilt here from the documented contract (docs/model.md §7:
SplitMix64 keys of (seed, flight, run), draw indices ``simulate.DRAW_*``) in plain Python
integers, and every per-run intermediate value the kernel reports through ``crash_runs``
(failure state, drag factor, mass, wind, impact cell, P(F)) and every per-flight output of
``simulate_chunk`` (ΣP(F), CGRf and its variance, FN, the IR grids) is compared with a
computation from those numbers, the closed-form nominal profile (``profile.reference_state``)
and SciPy.  Tolerances are rounding (or the 1.2e-9 relative error of the kernel's inverse
normal CDF), never Monte Carlo.
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np
import pytest
from naive import MASK, PHI, mix64, run_key, uniform, unmix64
from scipy.special import ndtri as exact_ndtri
from scipy.stats import norm, poisson

from uastpr.config import validate_config
from uastpr.physics import rng
from uastpr.physics.grid import Grid
from uastpr.physics.profile import build_straight_profiles, reference_state
from uastpr.risk.estimator import _log1m
from uastpr.risk.simulate import crash_runs, p_crash, simulate_chunk
from uastpr.settings import heights, model_params, ua_types

CFG = validate_config({})
SMALL = ua_types(CFG)[0]
#: Not square (600 columns, 400 rows), so a row and a column cannot stand in for each other.
GRID = Grid(0.0, 0.0, 3000.0, 2000.0, 5.0)
HUB = (1000.0, 1000.0)
DEST = (2200.0, 1400.0)
PAYLOAD = 0.8
SEED = 20210526
#: Blom Table 1 and §6.1, written out here rather than read from the code.
A_FATAL, B_FATAL = 101.6, 0.538

def test_splitmix64_finaliser_matches_the_published_sequence():
    # SplitMix64 seeded with 0 (Steele, Lea & Flood 2014): the first outputs are mix64(k φ)
    assert mix64(PHI) == 0xE220A8397B1DCDAF
    assert mix64(2 * PHI & MASK) == 0x6E789E6AA1B965F4
    for z in (PHI, 2 * PHI & MASK, 0, 1, MASK, 12345678901234567):
        assert int(rng.mix64(np.uint64(z))) == mix64(z)


@pytest.mark.parametrize("seed, flight, run", [(SEED, 0, 0), (SEED, 1, 0), (SEED, 0, 1), (0, 7, 3),
                                               (2**63 + 5, 1_582_984, 2_000), (1, 2, 3)])
def test_run_key_and_draws_follow_the_documented_contract(seed, flight, run):
    key = run_key(seed, flight, run)
    assert int(rng.run_key(np.uint64(seed), np.uint64(flight), np.uint64(run))) == key
    for d in (0, 1, 6, 7, 40):
        assert rng.uniform(np.uint64(key), np.uint64(d)) == uniform(key, d)


def test_uniform_is_strictly_inside_the_unit_interval():
    """u = (⌊z / 2¹¹⌋ + ½) 2⁻⁵³: half a step off the 2⁻⁵³ lattice, so never 0."""
    keys = [run_key(SEED, f, 0) for f in range(2000)]
    got = np.array([rng.uniform(np.uint64(k), np.uint64(0)) for k in keys])
    np.testing.assert_array_equal(got, [uniform(k, 0) for k in keys])
    low = got[got < 0.5]  # where a double resolves half of 2⁻⁵³
    assert low.size > 500 and np.all(low * 2.0 ** 53 % 1.0 == 0.5)
    assert rng.uniform(np.uint64(0), np.uint64(0)) == uniform(0, 0) > 0.0


def test_unmix64_inverts_mix64():
    for z in (0, 1, PHI, MASK, 2**63, 987654321987654321):
        assert unmix64(mix64(z)) == z and mix64(unmix64(z)) == z


def test_the_largest_draw_is_below_one():
    """(2^53 − 1 + ½)·2^-53 rounds to 1.0 in double precision, whose normal deviate is not finite
    (a failure state that never lands): the top cell is the largest double below 1 instead."""
    key = (unmix64(MASK) - PHI) & MASK  # the key whose draw 0 mixes to the largest 64-bit value
    assert mix64(key + PHI) == MASK
    u = rng.uniform(np.uint64(key), np.uint64(0))
    assert u == 1.0 - 2.0**-53 and np.isfinite(rng.ndtri(u))
    # the next cell down is unchanged: (2^53 − 2 + ½)·2^-53 rounds to 1 − 2^-52
    below = (unmix64(MASK - (1 << 11)) - PHI) & MASK
    assert rng.uniform(np.uint64(below), np.uint64(0)) == 1.0 - 2.0**-52


@pytest.mark.parametrize("p", [1e-12, 1e-6, 0.001, 0.02, 0.02425, 0.03, 0.3, 0.5, 0.7, 0.97, 0.98, 0.999,
                               1 - 1e-9])
def test_inverse_normal_cdf_within_its_documented_error(p):
    assert rng.ndtri(p) == pytest.approx(float(exact_ndtri(p)), rel=1.2e-9, abs=1e-15)


def test_runs_of_different_flights_share_no_stream():
    """Each (flight, run) has its own key: no run of one flight repeats any run of another, also
    not with flight and run exchanged, and the failure times of two flights are uncorrelated."""
    keys = {run_key(SEED, f, k) for f in range(60) for k in range(60)}
    assert len(keys) == 3600
    kern = {int(rng.run_key(np.uint64(SEED), np.uint64(f), np.uint64(k))) for f in range(60) for k in range(60)}
    assert kern == keys
    prof, params = _profile(), _params(cd_sd=0.0)
    a = _runs(prof, params, flight_id=3)
    b = _runs(prof, params, flight_id=4)
    assert not set(a["x0_m"]) & set(b["x0_m"]) and not set(a["vz0_ms"]) & set(b["vz0_ms"])
    # 300 runs: |corr| of independent streams is below 0.3 at far more than 5 sigma
    assert abs(np.corrcoef(a["x0_m"], b["x0_m"])[0, 1]) < 0.3


# ---------------------------------------------------------------- one flight, run by run


def _params(**kw):
    return dataclasses.replace(model_params(CFG), **kw)


def _profile():
    return build_straight_profiles(HUB, np.array([DEST[0]]), np.array([DEST[1]]), np.array([PAYLOAD]), SMALL,
                                   heights(CFG["profile"]))


def _population():
    return np.random.default_rng(2).uniform(0.0, 0.3, GRID.shape)


def _runs(prof, params, flight_id=17, **kw):
    return crash_runs(prof, 0, flight_id, SMALL.frontal_area_m2, SMALL.planform_area_m2, _population(), GRID,
                      params, SEED, **kw)


def _hand_runs(T, params, flight_id, n_runs, hours=None, wind=(0.0, 0.0)):
    """The failure state, C_D, mass and wind of each run from the key, the nominal profile and
    the model's σ's, written from docs/model.md §3 and §7 alone."""
    poly = np.array([HUB, DEST])
    rows = []
    for k in range(n_runs):
        key = run_key(SEED, flight_id, k)
        t = uniform(key, 0) * T
        x, y, z, vx, vy, vz, m = reference_state(poly, PAYLOAD, SMALL, heights(CFG["profile"]), t)
        e = [float(exact_ndtri(uniform(key, d))) for d in range(1, 7)]
        d = 7
        while True:
            cd = params.cd_mean + params.cd_sd * float(exact_ndtri(uniform(key, d)))
            if cd >= params.cd_min:
                break
            d += 1
            if d == 39:  # candidates skip draws 39 and 40 (40 is the wind hour)
                d = 41
        if hours is None:
            wu, wv = wind
        else:
            h = min(int(uniform(key, 40) * len(hours)), len(hours) - 1)
            wu, wv = hours[h]
        rows.append({
            "x0_m": x + params.nav_sigma_h_m * e[0], "y0_m": y + params.nav_sigma_h_m * e[1],
            "z0_m": max(z + params.nav_sigma_v_m * e[2], 0.0),
            "vx0_ms": vx + params.vel_sigma_h_ms * e[3], "vy0_ms": vy + params.vel_sigma_h_ms * e[4],
            "vz0_ms": vz + params.vel_sigma_v_ms * e[5],
            "kdrag_per_m": cd * SMALL.frontal_area_m2 * params.air_density_kgm3 / (2.0 * m),
            "mass_kg": m, "wind_u_ms": wu, "wind_v_ms": wv})
    return {c: np.array([r[c] for r in rows]) for c in rows[0]}


@pytest.mark.parametrize(("per_run_wind", "cd_min"), [(False, 0.7), (True, 0.7), (True, 1.1)])
def test_failure_states_drag_mass_and_wind_equal_the_hand_computation(per_run_wind, cd_min):
    """Per run: the nominal state at t = u₀ T plus the σ-scaled normals of draws 1–6 (altitude
    clamped at 0), C_D from draws 7, 8, 9, … redrawn below cd_min, k = C_D A ρ / (2 m) with the
    mass at the failure time, the wind of the flight or of hour ⌊u₄₀ n⌋."""
    # cd_min at the mean rejects half the first candidates, so the redraw order matters; an air
    # density other than 1.225 shows that the kernel uses the parameter; a large vertical σ makes
    # the altitude clamp act; cd_min = 1.1 (2σ above the mean) makes about half the runs need more
    # than 16 candidate pairs, so their C_D comes from draws past the wind hour's
    params = _params(cd_min=cd_min, air_density_kgm3=1.1, nav_sigma_v_m=30.0, runs_per_flight=400)
    prof = _profile()
    hours = [(3.0, 1.0), (-2.0, 4.0), (0.5, -5.0)]
    kw = {"wind_hours_uv": np.array(hours)} if per_run_wind else {"wind_uv": (4.0, -2.5)}
    got = _runs(prof, params, **kw)
    want = _hand_runs(float(prof.duration[0]), params, 17, 400, hours=hours if per_run_wind else None,
                      wind=(4.0, -2.5))
    for col, expect in want.items():
        np.testing.assert_allclose(got[col].to_numpy(), expect, rtol=1e-8, atol=1e-7, err_msg=col)
    # both legs are sampled: payload on the way out, none on the way back
    assert set(np.round(got["mass_kg"], 12)) == {SMALL.mass_kg + PAYLOAD, SMALL.mass_kg}
    assert (got["z0_m"] == 0.0).any()  # some runs start on the ground (the clamp acts)
    if per_run_wind:
        assert {tuple(p) for p in got[["wind_u_ms", "wind_v_ms"]].to_numpy()} == set(hours)


def test_impact_cell_and_fatality_of_each_run():
    """The impact cell is (⌊(ymax − y)/cell⌋, ⌊(x − xmin)/cell⌋) flattened row-major on the
    (non-square) grid, −1 outside; P(F) = Φ(ln(E/a)/b) with E = ½ m ‖v_impact‖²."""
    got = _runs(_profile(), _params(runs_per_flight=600), wind_uv=(6.0, 3.0))
    col = np.floor((got["x_m"] - GRID.xmin) / GRID.cell).astype(int)
    row = np.floor((GRID.ymax - got["y_m"]) / GRID.cell).astype(int)
    inside = (0 <= col) & (col < GRID.ncols) & (0 <= row) & (row < GRID.nrows)
    assert inside.all()
    np.testing.assert_array_equal(got["cell"], row * GRID.ncols + col)
    energy = 0.5 * got["mass_kg"] * (got["vx_ms"] ** 2 + got["vy_ms"] ** 2 + got["vz_ms"] ** 2)
    np.testing.assert_allclose(got["energy_j"], energy, rtol=1e-15)
    pf = norm.cdf(np.log(energy / A_FATAL) / B_FATAL)
    np.testing.assert_allclose(got["p_fatality"], pf, rtol=1e-12, atol=1e-300)
    # the runs span P(F) from ~0 to ~1, so a factor in E (½, a dropped component) shows
    assert got["p_fatality"].min() < 0.5 < got["p_fatality"].max()


@pytest.mark.parametrize("dest, wind, band", [((1190.0, 10.0), (5.0, -5.0), None),
                                             ((600.0, 795.0), (0.0, 5.0), "north"),
                                             ((5.0, 400.0), (-5.0, 0.0), "west")])
def test_an_impact_beyond_the_grid_edge_is_outside(dest, wind, band):
    """Flights to the south-east corner and to the north and west edges: impacts beyond an edge
    are −1, also those less than a cell beyond the north or west edge (where truncation towards
    0 instead of the floor would still give row or column 0)."""
    grid = Grid(0.0, 0.0, 1200.0, 800.0, 5.0)
    prof = build_straight_profiles((600.0, 400.0), np.array([dest[0]]), np.array([dest[1]]), np.array([PAYLOAD]),
                                   SMALL, heights(CFG["profile"]))
    got = crash_runs(prof, 0, 5, 0.1, 1.1, np.ones(grid.shape), grid, _params(runs_per_flight=400), SEED,
                     wind_uv=wind)
    x, y = got["x_m"].to_numpy(), got["y_m"].to_numpy()
    col = np.floor((x - grid.xmin) / grid.cell).astype(int)
    row = np.floor((grid.ymax - y) / grid.cell).astype(int)
    inside = (0 <= col) & (col < grid.ncols) & (0 <= row) & (row < grid.nrows)
    assert 0 < inside.sum() < len(got)
    np.testing.assert_array_equal(got["cell"], np.where(inside, row * grid.ncols + col, -1))
    if band == "north":
        assert ((y > grid.ymax) & (y < grid.ymax + grid.cell) & (x > grid.xmin) & (x < grid.xmax)).any()
    if band == "west":
        assert ((x < grid.xmin) & (x > grid.xmin - grid.cell) & (y > grid.ymin) & (y < grid.ymax)).any()


def test_per_flight_outputs_equal_the_estimators_applied_to_its_runs():
    """simulate_chunk for one flight of weight 3.5: n_outside, ΣP(F), CGRf (c/K Σ X) and its
    unbiased variance, the FN tails (Poisson of μ = ρ (1 − P(S)) |A| P(F)) and both IR grids
    (w log1p(−r), w r with r = P(e) |A| / (|G| K) Σ_cell P(F)), from crash_runs and SciPy."""
    params = _params(shelter_probability=0.7)
    prof = _profile()
    pop = _population()
    w, planform = 3.5, SMALL.planform_area_m2
    numba.set_num_threads(1)
    res = simulate_chunk(prof, np.array([17]), np.array([w]), np.array([SMALL.frontal_area_m2]),
                         np.array([planform]), pop, GRID, params, SEED, wind_u=np.array([4.0]),
                         wind_v=np.array([-2.5]))
    runs = _runs(prof, params, wind_uv=(4.0, -2.5))
    T = float(prof.duration[0])
    K = math.ceil(T)
    assert res.n_runs[0] == K == len(runs)
    pe = -math.expm1(-params.failure_rate_per_h * T / 3600.0)
    assert res.p_crash[0] == pe
    pf = runs["p_fatality"].to_numpy()
    cell = runs["cell"].to_numpy()
    rho = pop.ravel()[cell] / GRID.cell_area
    x = pf * rho
    c = pe * planform * (1.0 - params.shelter_probability)
    assert res.n_outside[0] == 0
    assert res.sum_pf[0] == pytest.approx(pf.sum(), rel=1e-13, abs=0)
    assert res.cgrf[0] == pytest.approx(c * x.mean(), rel=1e-13, abs=0)
    assert res.cgrf_var[0] == pytest.approx(c * c * x.var(ddof=1) / K, rel=1e-9, abs=0)
    mu = rho * (1.0 - params.shelter_probability) * planform * pf
    fn = [pe / K * poisson.sf(n - 1, mu).sum() for n in range(1, params.fn_max + 1)]
    np.testing.assert_allclose(res.fn[0], fn, rtol=1e-10, atol=1e-300)
    per_cell = np.bincount(cell, weights=pf, minlength=GRID.nrows * GRID.ncols).reshape(GRID.shape)
    r = pe * planform / (GRID.cell_area * K) * per_cell
    np.testing.assert_allclose(res.sum_ir, w * r, rtol=1e-13, atol=0)
    np.testing.assert_allclose(res.log1m_ir, w * np.log1p(-r), rtol=1e-13, atol=0)


def test_p_crash_and_run_count_closed_forms():
    """P(e|i) = 1 − exp(−λ T / 3600 s) (λ per hour) and K = max(1, ⌈r T − 1e-9⌉)."""
    assert p_crash(1.0, 3600.0) == pytest.approx(1.0 - math.exp(-1.0), rel=1e-15, abs=0)
    assert p_crash(2.0, 1800.0) == pytest.approx(1.0 - math.exp(-1.0), rel=1e-15, abs=0)
    assert p_crash(3.42e-4, 1000.0) == pytest.approx(-math.expm1(-3.42e-4 / 3.6), rel=1e-15, abs=0)
    params = _params()
    np.testing.assert_array_equal(params.n_runs(np.array([0.2, 1.0, 100.2, 100.5, 100.7, 250.0])),
                                  [1, 1, 101, 101, 101, 250])
    np.testing.assert_array_equal(_params(runs_per_second=50.0).n_runs(np.array([100.01, 0.001])), [5001, 1])
    np.testing.assert_array_equal(_params(runs_per_flight=7).n_runs(np.array([3.0, 900.0])), [7, 7])


@pytest.mark.parametrize("r", [0.0, 1e-12, 1e-8, 1e-6, 3e-5, 9.99e-5, 1e-4, 0.01, 0.5])
def test_log1m_is_log1p_of_minus_r_to_rounding(r):
    """The series below 1e-4 is log1p(−r) to ~1e-17 relative (docs/model.md §6.1): a dropped r⁴
    term would be off by r³/4 = 2.5e-13 at 1e-4."""
    assert _log1m(r) == pytest.approx(math.log1p(-r), rel=2e-16, abs=0.0)
