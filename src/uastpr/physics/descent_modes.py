"""Two descent modes beside the ballistic one (``descent``): parachute descent and gliding descent,
and the JARUS critical area of a gliding (sliding) impact.  The model: ``docs/model.md`` §4.4–4.6
and §5.1.

Parachute (``_parachute_descend``), with g = ``gravity_ms2`` and the wind ``w(z)`` of the ballistic
kernel (power law, exponent α, reference height z_ref, floor at 2 m: ``descent._shear``)::

    ṡ = v,    v̇ = (0, 0, −g) − k(t) ‖v − w(z)‖ (v − w(z))

    k(t) = k_ua                                     t < t_d            (free fall)
           k_ua + (k_c − k_ua) (t − t_d) / t_i      t_d ≤ t < t_d + t_i (inflation)
           k_c                                      t ≥ t_d + t_i      (canopy)

``k_ua = (C_D A)_ua ρ / (2 m)`` is the UA's own drag factor and ``k_c`` that of the whole
descending system under the open canopy, ``((C_D A)_canopy + (C_D A)_ua) ρ / (2 m)`` (the caller
may leave the UA's part out: it is a few per cent); the sink rate in still air is
``√(g / k_c)`` = ``sink_rate_ms``.  The canopy is *effective* (``opened``) when the height at the
deployment instant is at least ``min_height_m`` and the inflation ends before the ground; a
canopy deployed below ``min_height_m`` is treated as not deployed (the run goes on with k_ua, so
the returned state is then the ballistic one), a run that lands while inflating returns its
actual (partly braked) ground state.

Integrator: classical RK4 with the stage drag factors k(t), k(t + h/2), k(t + h); the step is
``descent._step_size``'s (drag time scale, wind floor and ground stops) with the drag rate of
the largest k the step can meet (during inflation, k at the step's end), times
``_CANOPY_STEP_SCALE`` once a canopy of sink rate ≤ 10 m/s is open, and cut to end exactly at
t_d and t_d + t_i (the kinks of k(t)).  The ground crossing is ``descent._land``'s quintic Hermite.
Measured by ``tools/bench_descent_modes.py --accuracy`` against ``reference_parachute_impact``
(DOP853, rtol = atol = 1e-12) over 3 × 1,000 random cases (heights 20-150 m, winds 0-15 m/s,
α = 0 / 0.27, t_d 0-2 s, t_i 0-1.5 s, sink 3-8 m/s, k_ua 0.005-0.05 1/m): max impact-position
error 0.0099 m, speed 0.0066 m/s, time 0.0011 s; ~41 RK4 steps per run (31 of them under the
open canopy, the stability bound), about 4× the ballistic kernel's time on the same states.

Glide (``_glide_descend``): constant airspeed V along the air-relative heading at failure, flight
path angle γ = atan(1 / glide ratio), sink V sin γ, plus the sheared wind; solved in closed form.
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit
from .descent import (
    WIND_FLOOR_M,
    _accel,
    _drag,
    _fmax,
    _fmin,
    _land,
    _shear,
    _shear_coefs,
    _shear_table,
    _step_size,
)

#: The canopy phase's steps are ``descent._step_size``'s times this factor: the strongly damped
#: canopy phase relaxes on v_sink / g, and its longest step, 1.5 × 0.25 × 0.01^(−1/4) / √(g k_c)
#: = 1.19 v_sink / g, stays within RK4's stability bound 1.39 v_sink / g for the vertical
#: relaxation rate 2 g / v_sink about the terminal state.
_CANOPY_STEP_SCALE = 1.5
#: It applies to a canopy phase whose drag factor is at least this (1/m): sink rate ≤ 10 m/s at
#: g = 9.81 m/s²; a weaker one (e.g. k_c = k_ua) has the ballistic kernel's steps.
_CANOPY_K_MIN = 9.81 / 10.0**2
#: Documented worst-case errors of the parachute kernel against its DOP853 reference (m, m/s, s).
PARACHUTE_ERROR_BOUNDS = {"position_m": 0.05, "speed_ms": 0.01, "time_s": 0.005}
#: JARUS Annex F defaults (casex ``AnnexFParms``): lethal kinetic energy (J), impact angle
#: floor of UA of width ≤ 1 m (deg), obstacle reduction factor (for 1 m < width < 40 m).
LETHAL_ENERGY_J = 290.0
SMALL_UA_ANGLE_DEG = 35.0
OBSTACLE_REDUCTION = 0.6


@njit
def _rk4k(h, z, vx, vy, vz, ax, ay, az, k2, k4, wu, wv, gravity_ms2, alpha, log_zref, cf, fo):
    """One RK4 step of length h from height z, velocity v, acceleration a (computed with the
    drag factor at the step start), drag factors ``k2`` at mid-step and ``k4`` at the end (1/m);
    returns (dx, dy, dz, ux, uy, uz, bx, by, bz, rate): displacement, end velocity, end
    acceleration and end drag rate ``k4 ‖u − w‖`` (1/s)."""
    hh = 0.5 * h
    v2x = vx + hh * ax
    v2y = vy + hh * ay
    v2z = vz + hh * az
    s2 = _shear(z + hh * vz, alpha, log_zref, cf, fo)
    q2x, q2y, q2z, _ = _drag(s2, v2x, v2y, v2z, k2, wu, wv, gravity_ms2)
    v3x = vx + hh * q2x
    v3y = vy + hh * q2y
    v3z = vz + hh * q2z
    s3 = _shear(z + hh * v2z, alpha, log_zref, cf, fo)
    q3x, q3y, q3z, _ = _drag(s3, v3x, v3y, v3z, k2, wu, wv, gravity_ms2)
    v4x = vx + h * q3x
    v4y = vy + h * q3y
    v4z = vz + h * q3z
    s4 = _shear(z + h * v3z, alpha, log_zref, cf, fo)
    q4x, q4y, q4z, _ = _drag(s4, v4x, v4y, v4z, k4, wu, wv, gravity_ms2)
    h6 = h * (1.0 / 6.0)
    dx = h6 * (vx + 2.0 * (v2x + v3x) + v4x)
    dy = h6 * (vy + 2.0 * (v2y + v3y) + v4y)
    dz = h6 * (vz + 2.0 * (v2z + v3z) + v4z)
    ux = vx + h6 * (ax + 2.0 * (q2x + q3x) + q4x)
    uy = vy + h6 * (ay + 2.0 * (q2y + q3y) + q4y)
    uz = vz + h6 * (az + 2.0 * (q2z + q3z) + q4z)
    bx, by, bz, rate = _accel(z + dz, ux, uy, uz, k4, wu, wv, alpha, log_zref, cf, fo, gravity_ms2)
    return dx, dy, dz, ux, uy, uz, bx, by, bz, rate


@njit
def _parachute_descend(x, y, z, vx, vy, vz, kdrag_ua, kdrag_canopy, t_deploy_s, t_inflate_s, min_height_m,
                       wu_ref, wv_ref, alpha, z_ref, gravity_ms2, table):
    """Descend one run under a parachute; returns ``(x, y, t, vx, vy, vz, opened)`` at impact.

    Units: m, m/s, s; ``kdrag_ua`` the UA's drag factor and ``kdrag_canopy`` that of the system
    under the open canopy (1/m, module docstring); ``t_deploy_s`` the delay from the failure to
    the start of inflation, ``t_inflate_s`` the inflation time (s); ``min_height_m`` the minimum
    height at the deployment instant for the canopy to be deployed; wind and ``table`` as for
    ``descent._descend``.  ``opened``: the canopy was fully inflated before the ground; when it
    is False the caller keeps the ballistic result (the values returned are then informational).
    """
    z = max(z, 0.0)
    if z == 0.0 and vz <= 0.0:
        return x, y, 0.0, vx, vy, vz, False
    log_zref = math.log(z_ref)
    shear_on = alpha != 0.0
    cf, fo = _shear_coefs(table)
    dk = kdrag_canopy - kdrag_ua
    t_open = t_deploy_s + t_inflate_s
    phase = 0  # 0: free fall, 1: inflating, 2: canopy open, 3: not deployed (free fall to the ground)
    t_end = t_deploy_s  # end of the current phase (s)
    k = kdrag_ua  # drag factor at t
    ax, ay, az, rate = _accel(z, vx, vy, vz, k, wu_ref, wv_ref, alpha, log_zref, cf, fo, gravity_ms2)
    t = 0.0
    while True:
        while (phase == 0 or phase == 1) and t >= t_end:  # phase changes (at once where a phase is empty)
            if phase == 0 and z < min_height_m:
                phase, t_end = 3, math.inf
            elif phase == 0:
                phase, t_end = 1, t_open
            else:
                phase, t_end = 2, math.inf
            k = kdrag_canopy if phase == 2 else kdrag_ua
            ax, ay, az, rate = _accel(z, vx, vy, vz, k, wu_ref, wv_ref, alpha, log_zref, cf, fo, gravity_ms2)
        rmin = math.sqrt(gravity_ms2 * k)
        if phase == 2 and k >= _CANOPY_K_MIN:  # strongly damped: longer steps, within RK4's stability bound
            h = _step_size(z, vz, ax, ay, az, rate / _CANOPY_STEP_SCALE, rmin / _CANOPY_STEP_SCALE, shear_on,
                           gravity_ms2)
        else:
            h = _step_size(z, vz, ax, ay, az, rate, rmin, shear_on, gravity_ms2)
            if phase == 1:  # the drag factor grows: the step suited to k at its end
                k_end = _fmax(kdrag_ua + dk * (_fmin(t + h, t_end) - t_deploy_s) / t_inflate_s, k)
                s0 = _shear(z, alpha, log_zref, cf, fo)
                rx = vx - wu_ref * s0
                ry = vy - wv_ref * s0
                rel = math.sqrt(rx * rx + ry * ry + vz * vz)
                h = _fmin(h, _step_size(z, vz, ax, ay, az, k_end * rel, math.sqrt(gravity_ms2 * k_end), shear_on,
                                        gravity_ms2))
        boundary = t + h >= t_end
        if boundary:
            h = t_end - t
        if phase == 1:
            k2 = kdrag_ua + dk * ((t + 0.5 * h) - t_deploy_s) / t_inflate_s
            k4 = kdrag_ua + dk * ((t + h) - t_deploy_s) / t_inflate_s
        else:
            k2 = k
            k4 = k
        dx, dy, dz, ux, uy, uz, bx, by, bz, rate = _rk4k(
            h, z, vx, vy, vz, ax, ay, az, k2, k4, wu_ref, wv_ref, gravity_ms2, alpha, log_zref, cf, fo)
        x1 = x + dx
        y1 = y + dy
        z1 = z + dz
        if z1 <= 0.0:
            xi, yi, ti, wx, wy, wz = _land(h, t, x, y, z, vx, vy, vz, ax, ay, az, x1, y1, z1, ux, uy, uz, bx, by, bz)
            return xi, yi, ti, wx, wy, wz, phase == 2
        t = t_end if boundary else t + h
        k = k4
        x, y, z, vx, vy, vz, ax, ay, az = x1, y1, z1, ux, uy, uz, bx, by, bz


@njit
def _shear_exact(z, alpha, z_ref):
    """Wind factor ``(max(z, 2 m) / z_ref)^α`` at height z (m), the exact power law."""
    if alpha == 0.0:
        return 1.0
    return math.exp(alpha * (math.log(max(z, WIND_FLOOR_M)) - math.log(z_ref)))


@njit
def _shear_integral(z, alpha, z_ref):
    """``∫₀^z (max(ζ, 2 m) / z_ref)^α dζ`` (m) for a height z ≥ 0 (m): the exact power law with
    the floor at ``WIND_FLOOR_M``."""
    if alpha == 0.0:
        return z
    f = WIND_FLOOR_M
    floor = math.exp(alpha * (math.log(f) - math.log(z_ref)))
    if z <= f:
        return z * floor
    a1 = alpha + 1.0
    return f * floor + (math.exp(a1 * math.log(z)) - math.exp(a1 * math.log(f))) / (
        a1 * math.exp(alpha * math.log(z_ref)))


@njit
def _glide_descend(x, y, z, vx, vy, vz, airspeed_ms, glide_ratio, wu_ref, wv_ref, alpha, z_ref, table):
    """Glide one run to the ground; returns ``(x, y, t, vx, vy, vz)`` at impact.

    Constant airspeed ``airspeed_ms`` (m/s) along the air-relative horizontal heading at failure
    ((vx, vy) minus the wind at z; +x if that is zero), flight-path angle γ = atan(1 / glide
    ratio): sink V sin γ, horizontal air speed V cos γ, plus the wind ``w(z)`` of the ballistic
    kernel.  Closed form: t = z / (V sin γ), displacement
    ``V cos γ ĥ t + w_ref ∫₀^z s(ζ) dζ / (V sin γ)`` (``_shear_integral``, exact power law); the
    impact velocity is the glide velocity plus the wind at the 2 m floor.  The initial vertical
    speed is ignored (instant transition to the steady glide).  The wind is the exact power law
    (``_shear_exact``; ``descent._shear``'s polynomial differs by < 3e-7 relative); ``table`` is
    taken for the kernels' common signature and not used.
    """
    z = max(z, 0.0)
    if z == 0.0:
        return x, y, 0.0, vx, vy, vz
    s0 = _shear_exact(z, alpha, z_ref)
    hx = vx - wu_ref * s0
    hy = vy - wv_ref * s0
    n = math.sqrt(hx * hx + hy * hy)
    if n > 0.0:
        hx /= n
        hy /= n
    else:
        hx, hy = 1.0, 0.0
    gam = math.atan2(1.0, glide_ratio)
    sink = airspeed_ms * math.sin(gam)
    vh = airspeed_ms * math.cos(gam)
    t = z / sink
    drift = _shear_integral(z, alpha, z_ref) / sink
    sg = _shear_exact(0.0, alpha, z_ref)
    return (x + vh * hx * t + wu_ref * drift, y + vh * hy * t + wv_ref * drift, t,
            vh * hx + wu_ref * sg, vh * hy + wv_ref * sg, -sink)


@njit
def _gliding_critical_area(wingspan_m, impact_speed_ms, impact_angle_deg, mass_kg, person_radius_m, person_height_m,
                           friction_coefficient, restitution, lethal_energy_j, obstacle_reduction, gravity_ms2):
    """JARUS critical area of an inert impact (``gliding_critical_area``); returns
    ``(critical_area, glide_area, slide_area)`` in m².  ``restitution < 0``: Annex F's
    coefficient of restitution from the impact angle; ``obstacle_reduction``: apply Annex F's
    factor 0.6 for 1 m < wingspan < 40 m."""
    angle = impact_angle_deg if impact_angle_deg <= 90.0 else 180.0 - impact_angle_deg
    angle = max(angle, 1.0)
    if wingspan_m <= 1.0:
        angle = max(angle, SMALL_UA_ANGLE_DEG)
    if restitution < 0.0:
        restitution = 0.8 - 0.2 * (angle - 10.0) / 80.0
    rad = math.radians(angle)
    half = person_radius_m + 0.5 * wingspan_m
    end = 0.5 * math.pi * half * half
    glide = 2.0 * half * person_height_m / math.tan(rad) + end
    slide = 0.0
    if wingspan_m > 1.0:
        v_h = restitution * abs(math.cos(rad)) * impact_speed_ms
        v_safe = math.sqrt(2.0 * lethal_energy_j / mass_kg)
        decel = friction_coefficient * gravity_ms2
        t_safe = max(0.0, (v_h - v_safe) / decel)
        slide = (v_h * t_safe - 0.5 * decel * t_safe * t_safe) * 2.0 * half + end
    if obstacle_reduction and 1.0 < wingspan_m < 40.0:
        glide *= OBSTACLE_REDUCTION
        slide *= OBSTACLE_REDUCTION
    return glide + slide, glide, slide


def sink_rate_ms(mass_kg, cd_area_m2, air_density_kgm3=1.225, gravity_ms2=9.81):
    """Steady sink rate (m/s) under a canopy in still air: ``√(2 m g / (ρ C_D A))`` for the mass
    ``mass_kg`` (kg) and the drag area ``cd_area_m2`` = C_D·A (m²) of the descending system."""
    return np.sqrt(2.0 * np.asarray(mass_kg, dtype=np.float64) * gravity_ms2
                   / (air_density_kgm3 * np.asarray(cd_area_m2, dtype=np.float64)))


def _states(height_m, velocity_ms, wind_ms, *params):
    """Broadcast a height, a velocity (last axis 3), a wind (last axis 2) and per-run parameters
    to flat float arrays; returns (shape, h, (vx, vy, vz), (wu, wv), params)."""
    h = np.asarray(height_m, dtype=np.float64)
    v = np.asarray(velocity_ms, dtype=np.float64)
    w = np.asarray(wind_ms, dtype=np.float64)
    if v.shape[-1:] != (3,):
        raise ValueError(f"velocity_ms must have a last axis of length 3 (vx, vy, vz), got shape {v.shape}")
    if w.shape[-1:] != (2,):
        raise ValueError(f"wind_ms must have a last axis of length 2 (east, north), got shape {w.shape}")
    ps = [np.asarray(p, dtype=np.float64) for p in params]
    shape = np.broadcast_shapes(h.shape, v.shape[:-1], w.shape[:-1], *(p.shape for p in ps))
    for name, q in (("height_m", h), ("velocity_ms", v), ("wind_ms", w), *(("parameter", p) for p in ps)):
        if not np.all(np.isfinite(q)):
            raise ValueError(f"{name} must be finite")
    if np.any(h < 0.0):
        raise ValueError("height_m must be >= 0 m")

    def flat(q):
        return np.ascontiguousarray(np.broadcast_to(q, shape)).ravel()

    return (shape, flat(h), tuple(flat(v[..., i]) for i in range(3)), tuple(flat(w[..., i]) for i in range(2)),
            [flat(p) for p in ps])


def _result(shape, out):
    result = {
        "time_s": out[:, 2].reshape(shape),
        "offset_m": out[:, 0:2].reshape(shape + (2,)),
        "velocity_ms": out[:, 3:6].reshape(shape + (3,)),
    }
    if shape == ():
        result["time_s"] = float(result["time_s"])
    return result


@njit
def _parachute_many(z, vx, vy, vz, kua, kc, td, ti, hmin, wu, wv, alpha, z_ref, gravity_ms2, table, out, opened):
    for i in range(z.size):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5], opened[i] = _parachute_descend(
            0.0, 0.0, z[i], vx[i], vy[i], vz[i], kua[i], kc[i], td[i], ti[i], hmin[i], wu[i], wv[i], alpha, z_ref,
            gravity_ms2, table)


@njit
def _glide_many(z, vx, vy, vz, airspeed, ratio, wu, wv, alpha, z_ref, table, out):
    for i in range(z.size):
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = _glide_descend(
            0.0, 0.0, z[i], vx[i], vy[i], vz[i], airspeed[i], ratio[i], wu[i], wv[i], alpha, z_ref, table)


def parachute_impact(height_m, velocity_ms, kdrag_ua, kdrag_canopy, t_deploy_s, t_inflate_s, min_height_m=0.0,
                     wind_ms=(0.0, 0.0), *, shear_exponent=0.0, wind_ref_height_m=120.0, gravity=9.81) -> dict:
    """Ground impact of a parachute descent from ``height_m`` (m above ground) (``_parachute_descend``).

    ``velocity_ms`` (vx, vy, vz) in m/s, z up; ``kdrag_ua``, ``kdrag_canopy`` drag factors (1/m);
    ``t_deploy_s``, ``t_inflate_s`` (s); ``min_height_m`` (m); ``wind_ms`` (east, north) in m/s
    at ``wind_ref_height_m``, power-law ``shear_exponent``.  Inputs broadcast.  Returns a dict of
    arrays (floats for scalar input): ``time_s``, ``offset_m`` (dx, dy), ``velocity_ms`` and
    ``opened`` (bool).
    """
    shape, h, (vx, vy, vz), (wu, wv), (kua, kc, td, ti, hmin) = _states(
        height_m, velocity_ms, wind_ms, kdrag_ua, kdrag_canopy, t_deploy_s, t_inflate_s, min_height_m)
    if np.any(kua < 0.0) or np.any(kc < 0.0) or np.any(td < 0.0) or np.any(ti < 0.0):
        raise ValueError("drag factors and times must be >= 0")
    alpha, z_ref = float(shear_exponent), float(wind_ref_height_m)
    out = np.empty((h.size, 6))
    opened = np.empty(h.size, dtype=np.bool_)
    _parachute_many(h, vx, vy, vz, kua, kc, td, ti, hmin, wu, wv, alpha, z_ref, float(gravity),
                    _shear_table(alpha, z_ref), out, opened)
    result = _result(shape, out)
    result["opened"] = bool(opened[0]) if shape == () else opened.reshape(shape)
    return result


def glide_impact(height_m, velocity_ms, airspeed_ms, glide_ratio, wind_ms=(0.0, 0.0), *, shear_exponent=0.0,
                 wind_ref_height_m=120.0) -> dict:
    """Ground impact of a steady glide from ``height_m`` (m above ground) (``_glide_descend``).

    ``velocity_ms`` (vx, vy, vz) at failure (m/s; gives the heading); ``airspeed_ms`` (m/s) and
    ``glide_ratio`` (horizontal / vertical air speed); wind as for ``parachute_impact``.  Inputs
    broadcast.  Returns a dict: ``time_s``, ``offset_m`` (dx, dy), ``velocity_ms`` (impact).
    """
    shape, h, (vx, vy, vz), (wu, wv), (airspeed, ratio) = _states(height_m, velocity_ms, wind_ms, airspeed_ms,
                                                                  glide_ratio)
    if np.any(airspeed <= 0.0) or np.any(ratio < 0.0):
        raise ValueError("airspeed_ms must be > 0 and glide_ratio >= 0")
    alpha, z_ref = float(shear_exponent), float(wind_ref_height_m)
    out = np.empty((h.size, 6))
    _glide_many(h, vx, vy, vz, airspeed, ratio, wu, wv, alpha, z_ref, _shear_table(alpha, z_ref), out)
    return _result(shape, out)


def gliding_critical_area(wingspan_m, impact_speed_ms, impact_angle_deg, mass_kg, person_radius_m=0.3,
                          person_height_m=1.8, friction_coefficient=0.65, coefficient_of_restitution=None,
                          lethal_energy_j=LETHAL_ENERGY_J, obstacle_reduction=True, gravity_ms2=9.81):
    """Critical area (m²) of an inert (no fuel) impact, JARUS SORA Annex F Appendix B as in casex
    (``CriticalAreaModels.critical_area``, https://github.com/JARUS-QM/casex).

    With wingspan w (m), person radius r_p and height H_p (m), impact speed v (m/s) at angle θ
    to the ground (deg; θ > 90° read as 180° − θ, at least 1°, at least 35° when w ≤ 1 m),
    restitution c_R (default Annex F's 0.8 at 10° to 0.6 at 90°, linear), friction μ, mass m::

        d_glide = H_p / tan θ
        v_safe  = √(2 E_lethal / m),   E_lethal = 290 J
        t_safe  = max(0, (c_R v cos θ − v_safe) / (μ g))
        d_slide = c_R v cos θ t_safe − ½ μ g t_safe²
        A_glide = 2 (r_p + w/2) d_glide + π (r_p + w/2)² / 2
        A_slide = (2 r_p + w) d_slide + π (r_p + w/2)² / 2     (0 when w ≤ 1 m)
        A_c     = f_o (A_glide + A_slide),   f_o = 0.6 for 1 m < w < 40 m, else 1

    (``obstacle_reduction=False``: f_o = 1).  Inputs broadcast; returns a float for scalars, else
    an array.  The kernels call ``_gliding_critical_area`` (which also returns both parts).
    """
    cor = -1.0 if coefficient_of_restitution is None else coefficient_of_restitution
    args = np.broadcast_arrays(*(np.asarray(q, dtype=np.float64) for q in (
        wingspan_m, impact_speed_ms, impact_angle_deg, mass_kg, person_radius_m, person_height_m,
        friction_coefficient, cor, lethal_energy_j)))
    out = np.empty(args[0].shape)
    for i in np.ndindex(out.shape):
        out[i] = _gliding_critical_area(*(float(a[i]) for a in args[:8]), float(args[8][i]), bool(obstacle_reduction),
                                        float(gravity_ms2))[0]
    return float(out) if out.shape == () else out


def reference_parachute_impact(height_m, velocity_ms, kdrag_ua, kdrag_canopy, t_deploy_s, t_inflate_s,
                               min_height_m=0.0, wind_ms=(0.0, 0.0), *, shear_exponent=0.0, wind_ref_height_m=120.0,
                               gravity=9.81):
    """Slow reference for one parachute run: ``scipy.integrate.solve_ivp`` (DOP853,
    rtol = atol = 1e-12) per phase (free fall, inflation, canopy; the phase ends are the
    kinks of k(t)), with a terminal event at z = 0.  Returns (time_s, (dx, dy), (vx, vy, vz),
    opened) at impact, with the conventions of ``_parachute_descend``."""
    from scipy.integrate import solve_ivp

    v0 = np.asarray(velocity_ms, dtype=np.float64)
    w = np.asarray(wind_ms, dtype=np.float64)
    if height_m <= 0.0 and v0[2] <= 0.0:
        return 0.0, np.zeros(2), v0.copy(), False

    def rhs_for(kfun):
        def rhs(t, s):
            f = (max(s[2], WIND_FLOOR_M) / wind_ref_height_m) ** shear_exponent
            r = s[3:] - np.array([w[0] * f, w[1] * f, 0.0])
            c = kfun(t) * np.sqrt(r @ r)
            return np.array([s[3], s[4], s[5], -c * r[0], -c * r[1], -gravity - c * r[2]])
        return rhs

    def ground(_t, s):
        return s[2]

    ground.terminal = True
    ground.direction = -1
    ramp = lambda t: kdrag_ua + (kdrag_canopy - kdrag_ua) * (t - t_deploy_s) / t_inflate_s
    phases = [(t_deploy_s, lambda _t: kdrag_ua), (t_deploy_s + t_inflate_s, ramp), (np.inf, lambda _t: kdrag_canopy)]
    t, s = 0.0, np.array([0.0, 0.0, max(height_m, 0.0), *v0])
    for i, (t_end, kfun) in enumerate(phases):
        if i == 1 and s[2] < min_height_m:  # not deployed: free fall to the ground
            t_end, kfun = np.inf, phases[0][1]
        if t_end > t:
            span = (t, t_end if np.isfinite(t_end) else t + 1e5)
            sol = solve_ivp(rhs_for(kfun), span, s, method="DOP853", rtol=1e-12, atol=1e-12, events=ground)
            if sol.status == 1:
                se = sol.y_events[0][-1]
                return float(sol.t_events[0][-1]), se[:2], se[3:], i == 2
            t, s = float(sol.t[-1]), sol.y[:, -1]
    raise AssertionError("no ground impact")
