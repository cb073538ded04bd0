"""The failure-mode mix of the crash kernel (docs/model.md §4.4): each run draws its descent mode
from keys of its own, a ballistic-only mix and a parachute that never deploys reproduce the
ballistic kernel bit for bit, one type's modes leave the other's runs alone, and a glide's crash
area weights its run the same way in the kernel and in the stored-run estimators."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uastpr.config import ConfigError, validate_config
from uastpr.physics.grid import Grid
from uastpr.physics.profile import build_straight_profiles
from uastpr.risk.simulate import (
    MODE_BALLISTIC,
    MODE_CHUTE_FAILED,
    MODE_CHUTE_LATE,
    MODE_GLIDE,
    MODE_PARACHUTE,
    crash_runs,
    mode_row,
    simulate_chunk,
    ua_modes,
)
from uastpr.settings import block_defaults, heights, model_params, ua_type

CFG = validate_config({})
SMALL, LARGE = CFG["ua_types"]
GRID = Grid(0.0, 0.0, 4000.0, 4000.0, 5.0)
HUB = (2000.0, 2000.0)
CHUTE = {"canopy_cd_area_m2": 2.4, "deploy_delay_s": [0.5, 2.0], "inflation_s": 1.0, "failure_probability": 0.05,
         "min_height_m": 20.0}
GLIDE = {"airspeed_ms": 16.0, "glide_ratio": 8.0, "friction_coefficient": 0.6}


def _ua(base, modes=None, **kw):
    return {**base, **({"descent_modes": modes} if modes else {}), **kw}


def _chunk(types, n=40, seed=7, pop=None):
    """simulate_chunk over ``n`` flights, half of each UA type of ``types`` (two types)."""
    types = [ua_type(u) for u in types]
    r = np.random.default_rng(seed)
    ang = r.uniform(0, 2 * np.pi, n)
    d = r.uniform(200, 1200, n)
    t = np.arange(n) % 2
    prof = build_straight_profiles(HUB, HUB[0] + d * np.cos(ang), HUB[1] + d * np.sin(ang), np.full(n, 0.5), types,
                                   heights(CFG["profile"]), t)
    frontal = np.array([u.frontal_area_m2 for u in types])[t]
    planform = np.array([u.planform_area_m2 for u in types])[t]
    pop = np.full(GRID.shape, 0.3) if pop is None else pop
    return simulate_chunk(prof, np.arange(n), np.ones(n), frontal, planform, pop, GRID, model_params(CFG),
                          seed, wind_u=np.full(n, 4.0), wind_v=np.full(n, -2.0), modes=ua_modes(types, t))


def _same(a, b):
    for f in ("cgrf", "cgrf_var", "fn", "sum_pf", "n_outside", "log1m_ir", "sum_ir", "group_ir"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)


def test_ballistic_only_mix_is_the_ballistic_kernel_bit_for_bit():
    base = _chunk([SMALL, LARGE])
    explicit = _chunk([_ua(SMALL, {"ballistic": 1.0}), _ua(LARGE, {"ballistic": 1.0, "parachute": 0.0})])
    _same(base, explicit)


def test_a_parachute_that_never_deploys_is_the_ballistic_kernel_bit_for_bit():
    never = {**CHUTE, "failure_probability": 1.0}
    _same(_chunk([SMALL, LARGE]), _chunk([_ua(SMALL, {"parachute": 1.0}, parachute=never),
                                          _ua(LARGE, {"parachute": 1.0}, parachute=never)]))


def test_one_types_modes_leave_the_other_types_flights_unchanged():
    base = _chunk([SMALL, LARGE])
    mixed = _chunk([SMALL, _ua(LARGE, {"ballistic": 0.3, "parachute": 0.7}, parachute=CHUTE)])
    small = np.arange(40) % 2 == 0
    for f in ("cgrf", "cgrf_var", "fn", "sum_pf", "n_outside"):
        np.testing.assert_array_equal(getattr(base, f)[small], getattr(mixed, f)[small], err_msg=f)
        assert not np.array_equal(getattr(base, f)[~small], getattr(mixed, f)[~small]) or f == "n_outside"


def _runs(ua, n_runs=20000, seed=3, wind=(5.0, 0.0), pop=None):
    ua = ua_type(ua)
    prof = build_straight_profiles(HUB, np.array([HUB[0] + 1500.0]), np.array([HUB[1]]), np.array([0.5]), ua,
                                   heights(CFG["profile"]))
    return crash_runs(prof, 0, 17, ua.frontal_area_m2, ua.planform_area_m2,
                      np.full(GRID.shape, 0.3) if pop is None else pop, GRID, model_params(CFG), seed,
                      wind_uv=wind, n_runs=n_runs, modes=mode_row(ua))


def test_mode_shares_follow_the_mix_and_the_deployment_failure_probability():
    runs = _runs(_ua(SMALL, {"ballistic": 0.3, "parachute": 0.7}, parachute=CHUTE))
    n = len(runs)
    mode = runs["mode"].to_numpy()
    chute = np.isin(mode, [MODE_PARACHUTE, MODE_CHUTE_FAILED, MODE_CHUTE_LATE])
    assert abs(chute.mean() - 0.7) < 4 * np.sqrt(0.21 / n)
    failed = (mode == MODE_CHUTE_FAILED).sum() / chute.sum()
    assert abs(failed - 0.05) < 4 * np.sqrt(0.05 * 0.95 / chute.sum())
    assert (mode == MODE_PARACHUTE).sum() > 0.5 * chute.sum()
    # a UA below the minimum effective height when the canopy deploys falls ballistically: one that
    # fails below it while sinking never opens (one climbing out may rise above it by then)
    low = (runs["z0_m"] < CHUTE["min_height_m"]) & (runs["vz0_ms"] <= 0)
    assert low.sum() > 0 and not np.any(mode[low] == MODE_PARACHUTE)
    assert np.any(mode[low] == MODE_CHUTE_LATE)


def test_ballistic_runs_of_a_mix_equal_the_same_runs_without_it():
    """The mode draws are their own keys: the runs that stay ballistic (drawn so, or whose
    parachute fails) are the ballistic kernel's runs, column for column."""
    base = _runs(SMALL, n_runs=4000)
    mixed = _runs(_ua(SMALL, {"ballistic": 0.5, "parachute": 0.5}, parachute=CHUTE), n_runs=4000)
    keep = np.isin(mixed["mode"].to_numpy(), [MODE_BALLISTIC, MODE_CHUTE_FAILED, MODE_CHUTE_LATE])
    cols = ["x0_m", "y0_m", "z0_m", "vx0_ms", "kdrag_per_m", "x_m", "y_m", "t_s", "vz_ms", "energy_j", "cell"]
    np.testing.assert_array_equal(base.loc[keep, cols].to_numpy(), mixed.loc[keep, cols].to_numpy())
    # the parachute runs start from the same failure states but land slower
    chute = mixed["mode"].to_numpy() == MODE_PARACHUTE
    np.testing.assert_array_equal(base.loc[chute, "z0_m"], mixed.loc[chute, "z0_m"])
    assert mixed.loc[chute, "energy_j"].mean() < 0.2 * base.loc[chute, "energy_j"].mean()
    assert mixed.loc[chute, "t_s"].mean() > 2 * base.loc[chute, "t_s"].mean()


def test_a_glides_crash_area_weights_its_run_alike_in_the_kernel_and_the_stored_runs():
    """The stored-run estimators (He paths, sweeps) with the runs' area factors reproduce the
    kernel's per-flight results for a glide mix."""
    from uastpr.risk.estimator import estimate_runs as estimate_from_runs

    wing = ua_type(_ua(SMALL, {"ballistic": 0.4, "gliding": 0.6}, glide=GLIDE))
    pop = np.random.default_rng(2).uniform(0, 0.5, GRID.shape)
    prof = build_straight_profiles(HUB, np.array([3000.0, 2500.0]), np.array([2500.0, 900.0]), np.full(2, 0.5), wing,
                                   heights(CFG["profile"]))
    params = dataclasses.replace(model_params(CFG))
    hours = np.array([[3.0, 1.0], [-2.0, 4.0]])
    modes = np.array([mode_row(wing)] * 2)
    res = simulate_chunk(prof, np.array([5, 6]), np.ones(2), np.full(2, 0.1), np.full(2, 1.1), pop, GRID, params, 4,
                         wind_hours_uv=hours, modes=modes)
    runs = [crash_runs(prof, i, 5 + i, 0.1, 1.1, pop, GRID, params, 4, wind_hours_uv=hours, modes=modes[i])
            for i in range(2)]
    cat = {k: np.concatenate([r[k].to_numpy() for r in runs]) for k in ("cell", "energy_j", "area_factor", "mode")}
    glide = cat["mode"] == MODE_GLIDE
    assert 0.5 < glide.mean() < 0.7
    assert np.all(cat["area_factor"][~glide] == 1.0) and np.all(cat["area_factor"][glide] != 1.0)
    est = estimate_from_runs(np.concatenate([np.full(len(r), i) for i, r in enumerate(runs)]), cat["cell"],
                             cat["energy_j"], 2, res.duration_s, res.n_runs, np.ones(2), np.full(2, 1.1), pop, GRID,
                             failure_rate_per_h=params.failure_rate_per_h, fatality_a_j=params.fatality_a_j,
                             fatality_b=params.fatality_b, shelter_probability=params.shelter_probability,
                             fn_max=params.fn_max, flight_id=np.array([5, 6]), seed=4,
                             run_area_factor=cat["area_factor"])
    np.testing.assert_allclose(est["cgrf"], res.cgrf, rtol=1e-12)
    np.testing.assert_allclose(est["sum_ir"], res.sum_ir, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(est["fn"], res.fn, rtol=1e-9, atol=1e-300)
    without = estimate_from_runs(np.concatenate([np.full(len(r), i) for i, r in enumerate(runs)]), cat["cell"],
                                 cat["energy_j"], 2, res.duration_s, res.n_runs, np.ones(2), np.full(2, 1.1), pop,
                                 GRID, failure_rate_per_h=params.failure_rate_per_h,
                                 fatality_a_j=params.fatality_a_j, fatality_b=params.fatality_b,
                                 shelter_probability=params.shelter_probability, fn_max=params.fn_max)
    assert not np.allclose(without["cgrf"], res.cgrf, rtol=1e-6)


@pytest.mark.parametrize("ua, message", [
    ({"descent_modes": {"ballistic": 0.5, "parachute": 0.6}, "parachute": CHUTE}, "add up to 1.1, expected 1"),
    ({"descent_modes": {"parachute": 1.0}}, "has no 'parachute' block"),
    ({"descent_modes": {"gliding": 1.0}}, "has no 'glide' block"),
    ({"descent_modes": {"parachute": 1.0}, "parachute": {**CHUTE, "deploy_delay_s": [2.0, 1.0]}}, "low above high"),
    ({"descent_modes": {"rocket": 1.0}}, "rocket"),
])
def test_bad_descent_modes_are_refused_naming_the_ua_type(ua, message):
    with pytest.raises(ConfigError) as info:
        validate_config({"ua_types": [{**SMALL, **ua}, LARGE]})
    assert message in str(info.value) and "ua_types" in str(info.value)


def test_the_kernel_takes_the_optional_mode_keys_from_the_schema():
    """A UA type's parachute and glide blocks get no defaults from the validation (array items);
    the kernel's mode table fills each omitted optional key with the schema's default, and a
    given value wins."""
    from uastpr.config import load_schema
    from uastpr.risk import simulate as sim

    item = load_schema()["properties"]["ua_types"]["items"]["properties"]
    for block in ("parachute", "glide"):
        props = item[block]["properties"]
        optional = set(props) - set(item[block]["required"])
        assert optional and set(block_defaults(block)) == optional
    chute = {"canopy_cd_area_m2": 2.4, "deploy_delay_s": 0.5}
    glide = {"airspeed_ms": 16.0, "glide_ratio": 8.0}
    ua = {**LARGE, "descent_modes": {"parachute": 0.5, "gliding": 0.5}, "parachute": chute, "glide": glide}
    row = sim.mode_row(ua_type(ua))
    pd_, gd = item["parachute"]["properties"], item["glide"]["properties"]
    assert row[sim._MODE_INFLATE] == pd_["inflation_s"]["default"]
    assert row[sim._MODE_FAIL] == pd_["failure_probability"]["default"]
    assert row[sim._MODE_MIN_H] == pd_["min_height_m"]["default"]
    assert row[sim._MODE_FRICTION] == gd["friction_coefficient"]["default"]
    given = sim.mode_row(ua_type({**ua, "parachute": {**chute, "inflation_s": 2.5},
                                  "glide": {**glide, "friction_coefficient": 0.3}}))
    assert given[sim._MODE_INFLATE] == 2.5 and given[sim._MODE_FRICTION] == 0.3


def _chute_types():
    return [_ua(SMALL, {"parachute": 1.0}, parachute=dict(CHUTE)), _ua(LARGE, {"parachute": 1.0},
                                                                       parachute={**CHUTE, "canopy_cd_area_m2": 5.8})]


def test_a_sweep_sets_a_parachute_key_of_every_type_or_of_one():
    from uastpr.studies import experiment

    cfg = validate_config({"ua_types": _chute_types(), "experiment": {
        "name": "chute", "vary": {"ua_types.*.parachute.failure_probability": [0.0, 0.2],
                                  "ua_types.large.parachute.inflation_s": [0.3]}}})
    pts = experiment.points(cfg)
    assert list(pts.columns) == ["failure_probability", "inflation_s"] and len(pts) == 2
    point = experiment.point_config(cfg, pts.iloc[1].to_dict())
    assert [u["parachute"]["failure_probability"] for u in point["ua_types"]] == [0.2, 0.2]
    assert [u["parachute"]["inflation_s"] for u in point["ua_types"]] == [1.0, 0.3]
    assert not experiment.reuses_runs(cfg)


@pytest.mark.parametrize("key, message", [
    ("ua_types.medium.parachute.failure_probability", "no UA type named 'medium'"),
    ("ua_types.*.glide.airspeed_ms", "no UA type has a glide block"),
    ("ua_types.*.parachute.colour", "cannot be varied"),
])
def test_a_bad_ua_sweep_key_is_refused(key, message):
    with pytest.raises(ConfigError) as info:
        validate_config({"ua_types": _chute_types(), "experiment": {"name": "chute", "vary": {key: [0.1, 0.2]}}})
    assert message in str(info.value) and key in str(info.value)


def test_the_mode_is_independent_of_the_failure_time():
    """The mode has a draw of its own: the parachute share is the same for failures on the
    outbound leg (with the payload) as on the return (without)."""
    runs = _runs(_ua(SMALL, {"ballistic": 0.5, "parachute": 0.5}, parachute=CHUTE), n_runs=20000)
    chute = np.isin(runs["mode"].to_numpy(), [MODE_PARACHUTE, MODE_CHUTE_FAILED, MODE_CHUTE_LATE])
    out = runs["mass_kg"].to_numpy() > SMALL["mass_kg"] + 0.25
    for leg in (out, ~out):
        assert leg.sum() > 5000 and abs(chute[leg].mean() - 0.5) < 4 * np.sqrt(0.25 / leg.sum())


def test_an_opened_parachute_lands_at_its_sink_rate():
    """In still air a canopy opened high lands at sqrt(2 m g / (ρ C_D A)), m the run's mass."""
    from uastpr.physics.descent_modes import sink_rate_ms

    runs = _runs(_ua(SMALL, {"parachute": 1.0}, parachute={**CHUTE, "failure_probability": 0.0}), n_runs=4000,
                 wind=(0.0, 0.0))
    high = (runs["mode"].to_numpy() == MODE_PARACHUTE) & (runs["z0_m"].to_numpy() > 60.0)
    assert high.sum() > 1000
    expect = sink_rate_ms(runs["mass_kg"].to_numpy()[high], CHUTE["canopy_cd_area_m2"], CFG["model"]["air_density_kgm3"],
                          CFG["model"]["gravity_ms2"])
    np.testing.assert_allclose(-runs["vz_ms"].to_numpy()[high], expect, rtol=2e-3)
    np.testing.assert_allclose(np.hypot(runs["vx_ms"], runs["vy_ms"]).to_numpy()[high], 0.0, atol=0.05)


MIX3 = {"ballistic": 0.3, "parachute": 0.4, "gliding": 0.3}
CHUTE_MIX = {**CHUTE, "failure_probability": 0.1}


def _mix3_runs(n_runs=900, seed=11, wind=(5.0, -2.0)):
    ua = _ua(SMALL, MIX3, parachute=CHUTE_MIX, glide=GLIDE)
    return ua, _runs(ua, n_runs=n_runs, seed=seed, wind=wind)


def test_each_runs_mode_is_its_own_mode_draw_run_by_run():
    """Run k's mode is what its key's DRAW_MODE and DRAW_DEPLOY uniforms give by the mix's bands
    (ballistic, then parachute, then gliding) and the failure probability."""
    from uastpr.physics import rng
    from uastpr.risk.simulate import DRAW_DEPLOY, DRAW_MODE

    _, runs = _mix3_runs()
    mode = runs["mode"].to_numpy()
    keys = [np.uint64(rng.run_key(11, 17, k)) for k in range(len(runs))]
    u = np.array([rng.uniform(key, DRAW_MODE) for key in keys])
    fail = np.array([rng.uniform(key, DRAW_DEPLOY) for key in keys]) < CHUTE_MIX["failure_probability"]
    chute = (u >= 0.3) & (u < 0.7)
    np.testing.assert_array_equal(mode == MODE_BALLISTIC, u < 0.3)
    np.testing.assert_array_equal(mode == MODE_GLIDE, u >= 0.7)
    np.testing.assert_array_equal(mode == MODE_CHUTE_FAILED, chute & fail)
    np.testing.assert_array_equal(np.isin(mode, [MODE_PARACHUTE, MODE_CHUTE_LATE]), chute & ~fail)
    assert min((mode == m).sum() for m in (MODE_BALLISTIC, MODE_GLIDE, MODE_CHUTE_FAILED, MODE_PARACHUTE)) > 10


def test_the_kernels_parachute_runs_are_parachute_impact_run_by_run():
    """Every parachute run of the kernel lands where descent_modes.parachute_impact puts its failure
    state with its own draws: the deployment delay uniform in the bounds (draw DRAW_DELAY), the canopy's
    drag factor (C_D A) rho / (2 m) of the run's mass, the inflation time and the minimum height."""
    from uastpr.physics import rng
    from uastpr.physics.descent_modes import parachute_impact
    from uastpr.risk.simulate import DRAW_DELAY

    _, runs = _mix3_runs()
    p = model_params(CFG)
    mode = runs["mode"].to_numpy()
    idx = np.flatnonzero(np.isin(mode, [MODE_PARACHUTE, MODE_CHUTE_LATE]))
    lo, hi = CHUTE["deploy_delay_s"]
    delay = np.array([lo + (hi - lo) * rng.uniform(np.uint64(rng.run_key(11, 17, k)), DRAW_DELAY) for k in idx])
    r = runs.iloc[idx]
    mass = r["mass_kg"].to_numpy()
    out = parachute_impact(r["z0_m"].to_numpy(), r[["vx0_ms", "vy0_ms", "vz0_ms"]].to_numpy(),
                           r["kdrag_per_m"].to_numpy(), CHUTE["canopy_cd_area_m2"] * p.air_density_kgm3 / (2.0 * mass),
                           delay, CHUTE["inflation_s"], CHUTE["min_height_m"], r[["wind_u_ms", "wind_v_ms"]].to_numpy(),
                           shear_exponent=p.shear_exponent, wind_ref_height_m=p.wind_ref_height_m,
                           gravity=p.gravity_ms2)
    np.testing.assert_array_equal(out["opened"], mode[idx] == MODE_PARACHUTE)
    assert out["opened"].sum() > 100 and (~out["opened"]).sum() > 5
    ok = out["opened"]
    np.testing.assert_allclose(r["x_m"].to_numpy()[ok], r["x0_m"].to_numpy()[ok] + out["offset_m"][ok, 0], atol=1e-6)
    np.testing.assert_allclose(r["y_m"].to_numpy()[ok], r["y0_m"].to_numpy()[ok] + out["offset_m"][ok, 1], atol=1e-6)
    np.testing.assert_allclose(r["t_s"].to_numpy()[ok], out["time_s"][ok], rtol=1e-12)
    np.testing.assert_allclose(r[["vx_ms", "vy_ms", "vz_ms"]].to_numpy()[ok], out["velocity_ms"][ok], rtol=1e-9,
                               atol=1e-9)


def test_the_kernels_glide_runs_and_crash_areas_are_the_python_functions_run_by_run():
    """Every glide run of the kernel lands where descent_modes.glide_impact puts its failure state
    (the UA type's airspeed and glide ratio), and its crash area (area_factor x planform) is
    descent_modes.gliding_critical_area of its span (the characteristic dimension), impact speed,
    impact angle to the ground, mass and friction, with the JARUS person and Annex F's defaults."""
    from uastpr.physics.descent_modes import glide_impact, gliding_critical_area

    ua, runs = _mix3_runs()
    p = model_params(CFG)
    r = runs[runs["mode"].to_numpy() == MODE_GLIDE]
    assert len(r) > 100
    out = glide_impact(r["z0_m"].to_numpy(), r[["vx0_ms", "vy0_ms", "vz0_ms"]].to_numpy(), GLIDE["airspeed_ms"],
                       GLIDE["glide_ratio"], r[["wind_u_ms", "wind_v_ms"]].to_numpy(),
                       shear_exponent=p.shear_exponent, wind_ref_height_m=p.wind_ref_height_m)
    np.testing.assert_allclose(r["x_m"].to_numpy(), r["x0_m"].to_numpy() + out["offset_m"][:, 0], atol=1e-6)
    np.testing.assert_allclose(r["y_m"].to_numpy(), r["y0_m"].to_numpy() + out["offset_m"][:, 1], atol=1e-6)
    np.testing.assert_allclose(r["t_s"].to_numpy(), out["time_s"], rtol=1e-12)
    v = out["velocity_ms"]
    np.testing.assert_allclose(r[["vx_ms", "vy_ms", "vz_ms"]].to_numpy(), v, rtol=1e-12, atol=1e-12)
    speed = np.sqrt((v ** 2).sum(axis=1))
    angle = np.degrees(np.arctan2(-v[:, 2], np.hypot(v[:, 0], v[:, 1])))
    area = gliding_critical_area(ua["characteristic_dimension_m"], speed, angle, r["mass_kg"].to_numpy(),
                                 person_radius_m=0.3, person_height_m=1.8,
                                 friction_coefficient=GLIDE["friction_coefficient"], gravity_ms2=p.gravity_ms2)
    np.testing.assert_allclose(r["area_factor"].to_numpy() * ua["planform_area_m2"], area, rtol=1e-12)
