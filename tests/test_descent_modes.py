"""Parachute and glide descents and the JARUS gliding critical area: closed forms, the DOP853
reference, scipy quadrature and casex's figures."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from uastpr.physics.descent import ERROR_BOUNDS, _descend, _shear_table, reference_impact
from uastpr.physics.descent_modes import (
    PARACHUTE_ERROR_BOUNDS,
    _glide_descend,
    _gliding_critical_area,
    _parachute_descend,
    glide_impact,
    gliding_critical_area,
    parachute_impact,
    reference_parachute_impact,
    sink_rate_ms,
)

G = 9.81
RHO = 1.225
Z_REF = 120.0
TABLES = {a: _shear_table(a, Z_REF) for a in (0.0, 0.27)}


def chute(z, v, kua, kc, td, ti, hmin=0.0, wind=(0.0, 0.0), alpha=0.0):
    return _parachute_descend(0.0, 0.0, z, *v, kua, kc, td, ti, hmin, *wind, alpha, Z_REF, G, TABLES[alpha])


def random_parachute_case(rng, alpha):
    """Heights 20-150 m, cruise 8-16 m/s, wind 0-15 m/s, delay 0-2 s, inflation 0-1.5 s,
    sink 3-8 m/s, UA drag factor 0.005-0.05 1/m (tools/bench_descent_modes.py draws the same)."""
    z = rng.uniform(20.0, 150.0)
    speed, heading = rng.uniform(8.0, 16.0), rng.uniform(0.0, 2.0 * np.pi)
    v = np.array([speed * math.cos(heading), speed * math.sin(heading), rng.uniform(-3.0, 3.0)])
    kua = rng.uniform(0.005, 0.05)
    kc = G / rng.uniform(3.0, 8.0) ** 2
    td, ti = rng.uniform(0.0, 2.0), rng.uniform(0.0, 1.5)
    ws, wd = rng.uniform(0.0, 15.0), rng.uniform(0.0, 2.0 * np.pi)
    return z, v, kua, kc, td, ti, (ws * math.cos(wd), ws * math.sin(wd))


# ---------------------------------------------------------------------------------------- parachute


@pytest.mark.parametrize("mass,cd_area", [(3.7, 0.9), (9.0, 3.0), (2.7, 0.25)])
def test_long_drop_in_still_air_ends_at_the_sink_rate(mass, cd_area):
    # k_canopy is the drag factor of the whole system under the canopy: v_sink = √(g / k_c)
    kc = cd_area * RHO / (2.0 * mass)
    x, y, t, vx, vy, vz, opened = chute(400.0, (12.0, -4.0, 1.0), 0.02, kc, 1.0, 0.8)
    assert opened
    assert vz == pytest.approx(-sink_rate_ms(mass, cd_area, RHO, G), rel=1e-6)
    assert sink_rate_ms(mass, cd_area, RHO, G) == pytest.approx(math.sqrt(2.0 * mass * G / (RHO * cd_area)))
    assert abs(vx) < 1e-6 and abs(vy) < 1e-6


@pytest.mark.parametrize("wind", [(6.0, 0.0), (-3.0, 9.5), (0.0, 0.0)])
def test_caught_the_wind_drifts_with_it(wind):
    # uniform wind, no horizontal relative speed at the start: it never appears
    for td, ti in [(0.0, 0.0), (1.2, 0.9), (0.3, 1.5)]:
        x, y, t, vx, vy, vz, opened = chute(87.0, (wind[0], wind[1], -2.0), 0.03, 0.35, td, ti, wind=wind)
        assert opened
        assert abs(x - wind[0] * t) < 1e-6 and abs(y - wind[1] * t) < 1e-6
        assert abs(vx - wind[0]) < 1e-9 and abs(vy - wind[1]) < 1e-9


def test_after_the_transient_the_drift_is_wind_times_the_remaining_fall_time():
    # two drops differing only in height: both reach the wind frame's equilibrium long before
    # the ground, so the extra height adds wind × its extra fall time to the drift, exactly
    wind = (7.5, -4.0)
    lo = chute(150.0, (-12.0, 9.0, 2.0), 0.02, 0.4, 1.5, 1.2, wind=wind)
    hi = chute(230.0, (-12.0, 9.0, 2.0), 0.02, 0.4, 1.5, 1.2, wind=wind)
    assert lo[6] and hi[6]
    dt = hi[2] - lo[2]
    assert dt == pytest.approx(80.0 * math.sqrt(0.4 / G), rel=1e-9)
    assert abs(hi[0] - lo[0] - wind[0] * dt) < 1e-6
    assert abs(hi[1] - lo[1] - wind[1] * dt) < 1e-6


def test_deployment_after_the_impact_is_not_opened_and_ballistic():
    for alpha in (0.0, 0.27):
        v, k, w = (11.0, 3.0, -1.0), 0.02, (5.0, -2.0)
        ref = _descend(0.0, 0.0, 40.0, *v, k, *w, alpha, Z_REF, G, TABLES[alpha])
        r = chute(40.0, v, k, 0.4, ref[2] + 0.5, 1.0, wind=w, alpha=alpha)
        assert not r[6]
        np.testing.assert_allclose(r[:6], ref, rtol=1e-9, atol=1e-9)
        # deployed in time, but the ground comes before the end of the inflation
        r = chute(40.0, v, k, 0.4, ref[2] - 0.5, 1.0, wind=w, alpha=alpha)
        assert not r[6] and r[2] > ref[2]  # braked, though not fully: informational state


def test_deployment_below_the_minimum_height_is_not_opened():
    ref = _descend(0.0, 0.0, 30.0, 12.0, 0.0, 0.0, 0.02, 4.0, 0.0, 0.27, Z_REF, G, TABLES[0.27])
    r = chute(30.0, (12.0, 0.0, 0.0), 0.02, 0.4, 0.0, 0.5, hmin=40.0, wind=(4.0, 0.0), alpha=0.27)
    assert not r[6]
    np.testing.assert_allclose(r[:6], ref, rtol=1e-9, atol=1e-9)  # not deployed: the ballistic fall
    # the height that counts is the one at the deployment instant (here ~ 60 - 4.9 m after 1 s)
    assert not chute(60.0, (12.0, 0.0, 0.0), 0.02, 0.4, 1.0, 0.5, hmin=56.0)[6]
    assert chute(60.0, (12.0, 0.0, 0.0), 0.02, 0.4, 1.0, 0.5, hmin=54.0)[6]
    t, off, vel, opened = reference_parachute_impact(60.0, (12.0, 0.0, 0.0), 0.02, 0.4, 1.0, 0.5, 56.0)
    assert not opened


def test_no_canopy_equals_the_ballistic_reference():
    rng = np.random.default_rng(21)
    for i in range(40):
        z, v, kua, _, td, _, wind = random_parachute_case(rng, 0.0)
        alpha = 0.27 if i % 2 else 0.0
        r = chute(z, v, kua, kua, td, 0.0, wind=wind, alpha=alpha)
        t, off, vel = reference_impact(z, v, kua, wind, shear_exponent=alpha)
        assert r[6]
        assert abs(r[2] - t) < ERROR_BOUNDS["time_s"]
        assert math.hypot(r[0] - off[0], r[1] - off[1]) < ERROR_BOUNDS["position_m"]
        assert abs(math.sqrt(r[3] ** 2 + r[4] ** 2 + r[5] ** 2) - np.linalg.norm(vel)) < ERROR_BOUNDS["speed_ms"]


def test_agrees_with_the_solve_ivp_reference():
    rng = np.random.default_rng(7)
    for i in range(200):
        z, v, kua, kc, td, ti, wind = random_parachute_case(rng, 0.0)
        alpha = 0.27 if i % 2 else 0.0
        r = chute(z, v, kua, kc, td, ti, wind=wind, alpha=alpha)
        t, off, vel, opened = reference_parachute_impact(z, v, kua, kc, td, ti, 0.0, wind, shear_exponent=alpha)
        assert r[6] == opened
        assert abs(r[2] - t) < PARACHUTE_ERROR_BOUNDS["time_s"]
        assert math.hypot(r[0] - off[0], r[1] - off[1]) < PARACHUTE_ERROR_BOUNDS["position_m"]
        assert abs(math.sqrt(r[3] ** 2 + r[4] ** 2 + r[5] ** 2) - np.linalg.norm(vel)) < PARACHUTE_ERROR_BOUNDS["speed_ms"]


def test_parachute_impact_broadcasts_and_equals_the_kernel():
    z = np.array([0.0, 35.0, 80.0, 120.0])
    v = np.array([[3.0, 0.0, -1.0], [12.0, 1.0, 0.0], [10.0, -5.0, 2.0], [0.0, 14.0, 0.0]])
    r = parachute_impact(z, v, 0.02, 0.4, 1.0, np.array([0.5, 0.5, 1.0, 1.5]), 30.0, (4.0, 1.0),
                         shear_exponent=0.27)
    assert r["time_s"].shape == (4,) and r["offset_m"].shape == (4, 2) and r["opened"].dtype == bool
    assert r["time_s"][0] == 0.0 and not r["opened"][0]  # on the ground moving down: at once
    for i in range(4):
        k = chute(z[i], v[i], 0.02, 0.4, 1.0, [0.5, 0.5, 1.0, 1.5][i], 30.0, (4.0, 1.0), 0.27)
        assert (*r["offset_m"][i], r["time_s"][i], *r["velocity_ms"][i], r["opened"][i]) == k
    one = parachute_impact(80.0, (10.0, -5.0, 2.0), 0.02, 0.4, 1.0, 1.0, 30.0, (4.0, 1.0), shear_exponent=0.27)
    assert isinstance(one["time_s"], float) and one["opened"] is True
    with pytest.raises(ValueError, match="times must be >= 0"):
        parachute_impact(80.0, (1.0, 0.0, 0.0), 0.02, 0.4, -1.0, 1.0)


# ---------------------------------------------------------------------------------------- glide


@pytest.mark.parametrize("wind", [(0.0, 0.0), (6.0, -3.0)])
def test_glide_without_shear_is_the_closed_form(wind):
    rng = np.random.default_rng(5)
    for _ in range(50):
        z, v = rng.uniform(0.1, 300.0), rng.uniform(-20.0, 20.0, 3)
        vair, ratio = rng.uniform(10.0, 30.0), rng.uniform(0.5, 20.0)
        x, y, t, vx, vy, vz = _glide_descend(1.0, 2.0, z, *v, vair, ratio, *wind, 0.0, Z_REF, TABLES[0.0])
        gam = math.atan(1.0 / ratio)
        head = np.array([v[0] - wind[0], v[1] - wind[1]])
        head /= np.linalg.norm(head)
        ground = vair * math.cos(gam) * head + wind
        t_ref = z / (vair * math.sin(gam))
        assert t == pytest.approx(t_ref, rel=1e-12)
        assert abs(x - 1.0 - ground[0] * t_ref) < 1e-9 and abs(y - 2.0 - ground[1] * t_ref) < 1e-9
        np.testing.assert_allclose((vx, vy, vz), (*ground, -vair * math.sin(gam)), rtol=1e-12, atol=1e-12)


def test_glide_heading_without_air_relative_speed_is_east():
    x, y, t, vx, vy, vz = _glide_descend(0.0, 0.0, 50.0, 5.0, -2.0, -3.0, 15.0, 10.0, 5.0, -2.0, 0.0, Z_REF,
                                         TABLES[0.0])
    assert vx == pytest.approx(15.0 * math.cos(math.atan(0.1)) + 5.0) and vy == pytest.approx(-2.0)


def test_glide_with_shear_matches_quadrature():
    rng = np.random.default_rng(6)
    alpha = 0.27
    for z in [0.5, 2.0, 3.7, 25.0, 120.0, 333.0]:
        v, (wu, wv) = rng.uniform(-15.0, 15.0, 3), rng.uniform(-10.0, 10.0, 2)
        vair, ratio = rng.uniform(10.0, 30.0), rng.uniform(3.0, 20.0)
        x, y, t, vx, vy, vz = _glide_descend(0.0, 0.0, z, *v, vair, ratio, wu, wv, alpha, Z_REF, TABLES[alpha])
        shear = lambda s: (max(s, 2.0) / Z_REF) ** alpha
        gam = math.atan(1.0 / ratio)
        sink = vair * math.sin(gam)
        head = np.array([v[0] - wu * shear(z), v[1] - wv * shear(z)])
        head /= np.linalg.norm(head)
        drift = quad(shear, 0.0, z, points=[2.0] if z > 2.0 else None, epsabs=1e-12, epsrel=1e-12)[0] / sink
        t_ref = z / sink
        assert t == pytest.approx(t_ref, rel=1e-12)
        assert abs(x - (vair * math.cos(gam) * head[0] * t_ref + wu * drift)) < 1e-6
        assert abs(y - (vair * math.cos(gam) * head[1] * t_ref + wv * drift)) < 1e-6
        floor = shear(0.0)
        assert vx == pytest.approx(vair * math.cos(gam) * head[0] + wu * floor, rel=1e-6, abs=1e-6)
        assert vy == pytest.approx(vair * math.cos(gam) * head[1] + wv * floor, rel=1e-6, abs=1e-6)
    r = glide_impact([0.0, 25.0], (10.0, 1.0, 0.0), 18.0, 12.0, (4.0, 2.0), shear_exponent=alpha)
    assert r["time_s"][0] == 0.0 and r["time_s"][1] == pytest.approx(25.0 / (18.0 * math.sin(math.atan(1 / 12))))


# ---------------------------------------------------------------------------------------- critical area

# casex 1.2.3 (pip install casex into a scratch venv, not a dependency), CriticalAreaModels(0.3, 1.8)
# .critical_area(aircraft, speed, angle, 0.5, -1) with AircraftSpecs(GENERIC, width, mass), no fuel,
# friction and restitution set as listed (restitution None: AnnexFParms.CoR_from_impact_angle(angle));
# the first row is casex's Example 1 (rubber on concrete, μ = 0.7; documented: glide 6.2 m², slide
# 78.1 m², total 84 m²).  Columns: width, mass, speed, angle, μ, restitution, total, glide, slide.
CASEX = [
    (2.2, 5.0, 45.0, 35.0, 0.7, None, 84.22819374102033, 6.165976052698953, 78.06221768832138),
    (3.0, 9.0, 20.0, 10.0, 0.65, None, 59.293890478189724, 25.103571773962937, 34.19031870422678),
    (1.5, 6.0, 25.0, 20.0, 0.65, 0.7, 25.476869579634446, 7.2703605574979075, 18.20650902213654),
    (0.8, 3.7, 20.0, 50.0, 0.65, None, 2.8842212706962442, 2.8842212706962442, 0.0),
]


@pytest.mark.parametrize("width,mass,speed,angle,mu,cor,total,glide,slide", CASEX)
def test_critical_area_matches_casex(width, mass, speed, angle, mu, cor, total, glide, slide):
    a = gliding_critical_area(width, speed, angle, mass, friction_coefficient=mu, coefficient_of_restitution=cor)
    assert a == pytest.approx(total, rel=0.05)
    assert a == pytest.approx(total, rel=1e-9)  # the same equations
    ca, ga, sa = _gliding_critical_area(width, speed, angle, mass, 0.3, 1.8, mu, -1.0 if cor is None else cor,
                                        290.0, True, G)
    assert (ca, ga, sa) == pytest.approx((total, glide, slide), rel=1e-9)


def test_critical_area_small_ua_angle_floor_and_obstacles():
    # Annex F: a UA of width <= 1 m impacts at >= 35° and has no slide area (casex 1.2.3 documents
    # the 35° floor but computes the glide distance from the unclamped angle: 15.06 m² here)
    half = 0.3 + 0.4
    floor35 = 2.0 * half * 1.8 / math.tan(math.radians(35.0)) + 0.5 * math.pi * half**2
    assert gliding_critical_area(0.8, 20.0, 10.0, 3.7) == pytest.approx(floor35, rel=1e-12)
    assert gliding_critical_area(0.8, 20.0, 170.0, 3.7) == pytest.approx(floor35, rel=1e-12)
    plain = gliding_critical_area(2.2, 45.0, 35.0, 5.0, obstacle_reduction=False)
    assert plain == pytest.approx(gliding_critical_area(2.2, 45.0, 35.0, 5.0) / 0.6, rel=1e-12)
    arr = gliding_critical_area(np.array([2.2, 3.0]), 45.0, np.array([35.0, 10.0]), 5.0)
    assert arr.shape == (2,) and arr[0] == pytest.approx(gliding_critical_area(2.2, 45.0, 35.0, 5.0))
    # slow impacts: no lethal slide, only the glide part
    slow = gliding_critical_area(3.0, 5.0, 10.0, 9.0, obstacle_reduction=False)
    assert slow == pytest.approx(2.0 * 1.8 * 1.8 / math.tan(math.radians(10.0)) + 2.0 * 0.5 * math.pi * 1.8**2)
