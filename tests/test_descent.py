"""Ballistic descent: closed forms, properties, the solve_ivp reference and He et al. (2022) Table 6."""

import math

import numpy as np
import pytest

from uastpr.physics.descent import (
    ERROR_BOUNDS,
    _descend,
    _descend_many,
    _shear_table,
    ballistic_impact,
    reference_impact,
)

G = 9.81
RHO = 1.225


def vacuum(h, v):
    t = (v[2] + math.sqrt(v[2] ** 2 + 2.0 * G * h)) / G
    return t, np.array([v[0] * t, v[1] * t]), np.array([v[0], v[1], v[2] - G * t])


def random_case(rng, zero_wind=False):
    z = rng.uniform(0.0, 200.0)
    v = rng.uniform(-25.0, 25.0, 3)
    cd, area, mass = rng.uniform(0.05, 1.5), rng.uniform(0.1, 0.4), rng.uniform(2.7, 9.0)
    speed, direction = (0.0 if zero_wind else rng.uniform(0.0, 15.0)), rng.uniform(0.0, 2.0 * np.pi)
    return z, v, mass, cd, area, (speed * math.cos(direction), speed * math.sin(direction))


VACUUM_STARTS = [
    (h, v)
    for h in (0.0, 0.5, 30.0, 120.0, 187.3, 3000.0)
    for v in ((0.0, 0.0, 0.0), (12.0, -3.0, 7.5), (-20.0, 5.0, -6.0), (0.0, 0.0, 25.0))
    if h > 0.0 or v[2] > 0.0  # the others impact at once (tested below)
]


@pytest.mark.parametrize("h,v", VACUUM_STARTS)
@pytest.mark.parametrize("alpha", [0.0, 0.27])
def test_no_drag_is_the_vacuum_parabola(h, v, alpha):
    r = ballistic_impact(h, v, 3.7, 0.0, 0.1, (7.9, -3.0), shear_exponent=alpha)
    t, offset, vel = vacuum(h, v)
    assert r["time_s"] == pytest.approx(t, rel=1e-9, abs=1e-9)
    np.testing.assert_allclose(r["offset_m"], offset, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(r["velocity_ms"], vel, rtol=1e-9, atol=1e-9)
    assert r["energy_j"] == pytest.approx(0.5 * 3.7 * (vel @ vel), rel=1e-9)


@pytest.mark.parametrize("cd,area,mass", [(0.7, 0.1, 3.7), (0.05, 0.1, 9.0), (1.5, 0.4, 2.7)])
def test_long_fall_reaches_terminal_speed(cd, area, mass):
    r = ballistic_impact(3000.0, (0.0, 0.0, 0.0), mass, cd, area)
    terminal = math.sqrt(2.0 * mass * G / (RHO * cd * area))
    if cd == 0.05:  # v_t = 170 m/s: 3000 m is not enough to get there, check against the reference
        t, _, vel = reference_impact(3000.0, (0.0, 0.0, 0.0), cd * area * RHO / (2.0 * mass))
        assert np.linalg.norm(r["velocity_ms"]) == pytest.approx(np.linalg.norm(vel), rel=1e-6)
        assert np.linalg.norm(vel) < terminal
    else:
        assert np.linalg.norm(r["velocity_ms"]) == pytest.approx(terminal, rel=1e-4)
        np.testing.assert_allclose(r["velocity_ms"][:2], 0.0, atol=1e-12)


def test_still_air_throw_is_along_the_initial_velocity_and_shorter_than_in_vacuum():
    rng = np.random.default_rng(3)
    for _ in range(200):
        z, v, mass, cd, area, wind = random_case(rng, zero_wind=True)
        if z == 0.0 and v[2] <= 0.0:
            continue
        r = ballistic_impact(z, v, mass, cd, area, wind, shear_exponent=0.27)
        dx, dy = r["offset_m"]
        _, vac, _ = vacuum(z, v)
        assert abs(dx * v[1] - dy * v[0]) <= 1e-9 * (1.0 + np.hypot(dx, dy) * np.hypot(v[0], v[1]))
        assert dx * v[0] + dy * v[1] > 0.0
        assert np.hypot(dx, dy) < np.hypot(*vac)


def test_still_air_energy_never_exceeds_the_vacuum_energy():
    # in still air drag only dissipates; with wind it can add energy, so no such bound there
    rng = np.random.default_rng(4)
    for _ in range(300):
        z, v, mass, cd, area, wind = random_case(rng, zero_wind=True)
        r = ballistic_impact(z, v, mass, cd, area, wind)
        assert r["energy_j"] <= 0.5 * mass * (v @ v) + mass * G * z + 1e-9


@pytest.mark.parametrize("alpha", [0.0, 0.27])
def test_calm_start_is_blown_downwind(alpha):
    for direction in np.linspace(0.0, 2.0 * np.pi, 7):
        wind = np.array([math.cos(direction), math.sin(direction)]) * 8.0
        r = ballistic_impact(80.0, (0.0, 0.0, 0.0), 3.7, 0.7, 0.1, wind, shear_exponent=alpha)
        offset = r["offset_m"]
        assert offset @ wind > 0.0
        assert abs(offset[0] * wind[1] - offset[1] * wind[0]) <= 1e-9 * np.linalg.norm(offset) * 8.0
        assert np.linalg.norm(offset) < 8.0 * r["time_s"]  # slower than the air around it


def test_start_on_the_ground_moving_down_impacts_at_once():
    for v in [(3.0, -2.0, -1.0), (12.0, 0.0, 0.0)]:
        r = ballistic_impact(0.0, v, 3.7, 0.7, 0.1, (5.0, 1.0), shear_exponent=0.27)
        assert r["time_s"] == 0.0
        np.testing.assert_array_equal(r["offset_m"], [0.0, 0.0])
        np.testing.assert_array_equal(r["velocity_ms"], v)
        assert r["energy_j"] == pytest.approx(0.5 * 3.7 * float(np.dot(v, v)))


def test_start_on_the_ground_moving_up_flies_its_arc():
    t, _, vel = reference_impact(0.0, (5.0, 0.0, 8.0), 0.7 * 0.1 * RHO / 7.4, (3.0, 0.0), shear_exponent=0.27)
    r = ballistic_impact(0.0, (5.0, 0.0, 8.0), 3.7, 0.7, 0.1, (3.0, 0.0), shear_exponent=0.27)
    assert 0.0 < r["time_s"] < 2.0 * 8.0 / G
    assert r["time_s"] == pytest.approx(t, abs=ERROR_BOUNDS["time_s"])
    assert r["velocity_ms"][2] < 0.0


@pytest.mark.parametrize("seed", [11, 12])
def test_agrees_with_the_solve_ivp_reference(seed):
    rng = np.random.default_rng(seed)
    for i in range(150):
        z, v, mass, cd, area, wind = random_case(rng)
        if i % 10 == 0:
            z = 0.0
        alpha = 0.27 if i % 2 else 0.0
        r = ballistic_impact(z, v, mass, cd, area, wind, shear_exponent=alpha)
        t, offset, vel = reference_impact(z, v, cd * area * RHO / (2.0 * mass), wind, shear_exponent=alpha)
        assert abs(r["time_s"] - t) < ERROR_BOUNDS["time_s"]
        assert np.hypot(*(r["offset_m"] - offset)) < ERROR_BOUNDS["position_m"]
        assert abs(np.linalg.norm(r["velocity_ms"]) - np.linalg.norm(vel)) < ERROR_BOUNDS["speed_ms"]


def test_many_equals_scalar_kernel_and_broadcasting_works():
    rng = np.random.default_rng(5)
    n = 100
    z = rng.uniform(0.0, 150.0, n)
    z[::7] = 0.0
    v = rng.uniform(-20.0, 20.0, (n, 3))
    k = rng.uniform(0.0, 0.05, n)
    w = rng.uniform(-10.0, 10.0, (n, 2))
    table = _shear_table(0.27, 120.0)
    out = np.empty((n, 6))
    x0 = rng.uniform(-1e3, 1e3, n)
    _descend_many(x0, -x0, z, v[:, 0], v[:, 1], v[:, 2], k, w[:, 0], w[:, 1], 0.27, 120.0, G, table, out)
    for i in range(n):
        assert tuple(out[i]) == _descend(x0[i], -x0[i], z[i], *v[i], k[i], *w[i], 0.27, 120.0, G, table)
    r = ballistic_impact(z, v, 3.7, 0.7, np.full(n, 0.1), w, shear_exponent=0.27)
    assert r["time_s"].shape == (n,) and r["offset_m"].shape == (n, 2) and r["velocity_ms"].shape == (n, 3)
    one = ballistic_impact(z[1], v[1], 3.7, 0.7, 0.1, w[1], shear_exponent=0.27)
    np.testing.assert_array_equal(r["velocity_ms"][1], one["velocity_ms"])


# He et al. (2022) Table 6: 187.3 m, v = (-1.6, -15.3, -0.8) m/s, 3.7 kg, 0.1 m², wind (7.9, 0) m/s.
TABLE6 = {  # C_D: (Vx, Vz, E) of the paper
    0.1: (1.9, -50.6, 4719.0),
    0.4: (4.9, -35.5, 2402.0),
    0.7: (5.7, -28.7, 1584.0),
    1.0: (5.7, -24.6, 1182.0),
    1.3: (5.5, -21.7, 926.0),
}
TABLE6_VY = {0.1: -9.5, 0.4: -3.5, 0.7: -1.3, 1.0: -0.5, 1.3: -0.2}


@pytest.mark.parametrize("cd", sorted(TABLE6))
def test_reproduces_he_2022_table6_with_sheared_wind(cd):
    """The paper's wind is read as 7.9 m/s at 120 m with the α = 0.27 profile: that matches its
    impact Vx (≈ 5.5 m/s at high drag, i.e. the wind near the ground) where a uniform 7.9 m/s
    wind gives ≈ 7.8 m/s.  For C_D = 0.1 the paper's energy (4719 J) is 4 % below ½ m ‖v‖² of its
    own velocity components (4914 J); we compare with the latter there."""
    vx, vz, energy = TABLE6[cd]
    r = ballistic_impact(187.3, (-1.6, -15.3, -0.8), 3.7, cd, 0.1, (7.9, 0.0), shear_exponent=0.27)
    if cd == 0.1:
        energy = 0.5 * 3.7 * (vx**2 + TABLE6_VY[cd] ** 2 + vz**2)
    assert r["velocity_ms"][2] == pytest.approx(vz, rel=0.03)
    assert r["energy_j"] == pytest.approx(energy, rel=0.06)
    if cd >= 0.4:
        assert r["velocity_ms"][0] == pytest.approx(vx, abs=0.4)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(height_m=-1.0), "height_m"),
        (dict(height_m=float("nan")), "height_m"),
        (dict(mass_kg=0.0), "mass_kg"),
        (dict(cd=-0.1), "cd"),
        (dict(frontal_area_m2=-0.1), "frontal_area_m2"),
        (dict(velocity_ms=(1.0, float("inf"), 0.0)), "velocity_ms"),
        (dict(velocity_ms=(1.0, 0.0)), "last axis of length 3"),
        (dict(wind_ms=(1.0, 0.0, 0.0)), "last axis of length 2"),
        (dict(air_density=-1.0), "air_density"),
        (dict(shear_exponent=-0.1), "shear_exponent"),
        (dict(wind_ref_height_m=0.0), "wind_ref_height_m"),
        (dict(gravity=0.0), "gravity"),
    ],
)
def test_rejects_bad_input(kwargs, match):
    args = dict(height_m=100.0, velocity_ms=(1.0, 0.0, 0.0), mass_kg=3.7, cd=0.7, frontal_area_m2=0.1)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        ballistic_impact(**args)


def _lane_inputs(n, seed):
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.0, 160.0, n)
    z[::9] = 0.0
    z[5 % n] = 950.0  # vacuum apex above the lanes' limit: the scalar kernel takes it
    v = rng.uniform(-20.0, 20.0, (n, 3))
    k = rng.uniform(0.0, 0.05, n)
    w = rng.uniform(-10.0, 10.0, (n, 2))
    x0 = rng.uniform(-1e3, 1e3, n)
    return x0, -x0, z, v[:, 0].copy(), v[:, 1].copy(), v[:, 2].copy(), k, w[:, 0].copy(), w[:, 1].copy()


@pytest.mark.parametrize("alpha", [0.0, 0.27])
def test_many_results_do_not_depend_on_the_other_runs_of_the_call(alpha):
    """Bit-identical results whether runs come in one call, split into two calls (into a
    non-contiguous ``out`` view, as the simulation passes it) or in another order."""
    n = 237
    args = _lane_inputs(n, 21)
    table = _shear_table(alpha, 120.0)
    whole = np.empty((n, 6))
    _descend_many(*args, alpha, 120.0, G, table, whole)
    buf = np.zeros((16, n))
    out = buf[10:16].T
    cut = 101
    _descend_many(*(a[:cut] for a in args), alpha, 120.0, G, table, out[:cut])
    _descend_many(*(a[cut:] for a in args), alpha, 120.0, G, table, out[cut:])
    np.testing.assert_array_equal(out, whole)
    perm = np.random.default_rng(3).permutation(n)
    shuffled = np.empty((n, 6))
    _descend_many(*(np.ascontiguousarray(a[perm]) for a in args), alpha, 120.0, G, table, shuffled)
    np.testing.assert_array_equal(shuffled, whole[perm])
    for i in (0, 5, 9, 100, 236):
        assert tuple(whole[i]) == _descend(*(a[i] for a in args), alpha, 120.0, G, table)


def test_single_run_and_empty_calls():
    table = _shear_table(0.27, 120.0)
    args = _lane_inputs(1, 4)
    out = np.empty((1, 6))
    _descend_many(*args, 0.27, 120.0, G, table, out)
    assert tuple(out[0]) == _descend(*(a[0] for a in args), 0.27, 120.0, G, table)
    _descend_many(*(a[:0] for a in args), 0.27, 120.0, G, table, np.empty((0, 6)))


@pytest.mark.parametrize("alpha", [0.0, 0.05, 0.14, 0.27, 0.5, 1.0])
def test_shear_factor_matches_the_power_law(alpha):
    from uastpr.physics.descent import _shear

    table = _shear_table(alpha, 120.0)
    cf, fo = tuple(table[:7]), tuple(table[7:])
    zs = np.concatenate([np.linspace(0.0, 1100.0, 40001), 2.0 ** np.arange(1, 11), [1023.999, 3000.0]])
    got = np.array([_shear(z, alpha, math.log(120.0), cf, fo) for z in zs])
    want = (np.maximum(zs, 2.0) / 120.0) ** alpha
    if alpha == 0.0:
        np.testing.assert_array_equal(got, 1.0)
    else:
        np.testing.assert_allclose(got, want, rtol=3e-7, atol=0.0)


def test_high_start_with_shear_agrees_with_the_reference():
    # above the lanes' apex limit and the polynomial's range: the scalar kernel with the power law
    for z, v in [(1500.0, (3.0, -2.0, 4.0)), (300.0, (0.0, 5.0, 90.0))]:
        r = ballistic_impact(z, v, 3.7, 0.7, 0.1, (6.0, -4.0), shear_exponent=0.27)
        t, offset, vel = reference_impact(z, v, 0.7 * 0.1 * RHO / 7.4, (6.0, -4.0), shear_exponent=0.27)
        assert abs(r["time_s"] - t) < ERROR_BOUNDS["time_s"]
        assert np.hypot(*(r["offset_m"] - offset)) < ERROR_BOUNDS["position_m"]
        assert abs(np.linalg.norm(r["velocity_ms"]) - np.linalg.norm(vel)) < ERROR_BOUNDS["speed_ms"]
