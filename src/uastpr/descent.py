"""Ballistic descent of a failed UA to the ground (Blom et al. 2021 eq. 4.3; He et al. 2022 eqs 11-12).

Model (DESIGN.md, "The model")::

    ṡ = v,    v̇ = (0, 0, −g) − k ‖v − w(z)‖ (v − w(z)),    k = C_D A_s ρ_air / (2 m)

with a horizontal wind ``w(z) = w_ref (max(z, 2 m) / z_ref)^α`` (no vertical wind), integrated
from the failure state until ``z = 0``.  A run that starts at z = 0 moving down (or level)
impacts at once with its initial velocity; one moving up flies its ballistic arc.  Kernels
clamp a start below 0 to 0.

Integrator: classical fourth-order Runge-Kutta with an adaptive step tied to the drag time
scale, ``h = min(1 s, 0.25 / max(k ‖v − w‖, √(g k)))`` evaluated at the start of each step
(``k ‖v − w‖`` is the drag relaxation rate; ``√(g k) = g / v_t`` is its value at terminal speed,
so a run starting slowly still gets a step of 0.25 v_t / g; k = 0 gives 1 s steps, exact for the
vacuum parabola).  With shear (α ≠ 0) the wind profile has a kink at 2 m, so the step that
would cross 2 m is shortened to end there; the step that would cross the ground is shortened to
end 5 % past the predicted impact (both predictions from the parabola with the step's start
acceleration).  The ground crossing is located on the quintic Hermite interpolant of the last
step (positions, velocities and accelerations at both ends; the end acceleration is the next
step's first stage anyway) by Newton's method; the impact velocity is the cubic Hermite
interpolant of the velocity.

Accuracy, measured by ``tools/bench_descent.py --accuracy --seed S`` against
``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-12, event at z = 0) over 2,000 random
cases per seed (heights 0-200 m, one in ten on the ground, each velocity component ±25 m/s,
C_D 0.05-1.5, A 0.1-0.4 m², m 2.7-9 kg, wind 0-15 m/s at 120 m in any direction, α = 0 and
0.27 alternately), seeds 1, 2, 7, 8: max impact-position error 0.034 m, max impact-speed error
0.013 m/s (0.0098 m/s or less on three of the four seeds; the largest errors come from rare corner
cases with strong shear and ~35 m/s initial relative speed), max impact-time error 0.0012 s.
``ERROR_BOUNDS`` holds the tolerances the tests enforce.  The 2 m wind floor and the shear
table (``_shear_table``, cubic Hermite, relative error < 1e-4) contribute < 1e-4 m/s.

Cost: about 6-7 RK4 steps (26-30 acceleration evaluations) for a fall from 50-130 m;
``tools/bench_descent.py`` prints descents per second.

Kernels (Numba, plain floats / arrays, no allocation in the scalar one):

- ``_descend(x, y, z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, z_ref, g, table)`` →
  ``(x_impact, y_impact, t_impact, vx, vy, vz)`` — one run; call it from other kernels.
- ``_descend_many(x, y, z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, z_ref, g, table, out)`` —
  many runs, ``out`` of shape (n, 6) with the same columns.  Runs are advanced in interleaved
  lanes so the CPU overlaps their latency-bound arithmetic (faster than a loop over
  ``_descend`` without shear, about the same with it); results equal ``_descend``'s exactly.
- ``table = _shear_table(alpha, z_ref)`` (plain NumPy, made once per wind profile) is passed
  to both.
"""

from __future__ import annotations

import math

import numpy as np

from ._numba import njit

#: Height (m) below which the wind is that at this height (DESIGN.md: ``max(z, 2 m)``).
WIND_FLOOR_M = 2.0
#: Step as a fraction of the drag time scale (see module docstring).
STEP_FRACTION = 0.25
#: Longest step (s).
MAX_STEP_S = 1.0
#: A step ending within this height (m) above the wind floor does not aim for the floor again.
_FLOOR_TOL_M = 0.1
#: A step aimed at the wind floor from farther than this (m) aims at this fraction of the
#: predicted time, so that the parabola's error cannot carry it past the floor.
_FLOOR_NEAR_M = 3.0
_FLOOR_UNDERSHOOT = 0.9
#: A step aimed at the ground ends this factor past the predicted impact time.
_GROUND_OVERSHOOT = 1.05
#: Runs advanced together by ``_descend_many``.
_LANES = 16
#: Spacing (m) and length of the shear-factor table (2 m to 513 m).
_TABLE_DZ_M = 1.0
_TABLE_N = 512
#: Documented worst-case errors against the DOP853 reference (metres, m/s, seconds).
ERROR_BOUNDS = {"position_m": 0.05, "speed_ms": 0.015, "time_s": 0.005}


def _shear_table(alpha: float, z_ref: float) -> np.ndarray:
    """Shear factor ``(z / z_ref)^α`` and its change per table step at ``z = 2 m + i·_TABLE_DZ_M``.

    Kernels interpolate it (cubic Hermite) instead of calling exp and log per evaluation;
    the relative error is below 1e-4 at 2 m and falls as z^-4 above.  Above the table the
    kernels use the power law itself.
    """
    zt = WIND_FLOOR_M + _TABLE_DZ_M * np.arange(_TABLE_N)
    s = (zt / z_ref) ** alpha
    return np.ascontiguousarray(np.stack([s, alpha * s / zt * _TABLE_DZ_M], axis=1))


@njit
def _shear(z, alpha, log_zref, table):
    """Wind factor ``(max(z, 2 m) / z_ref)^α`` from ``table`` (see ``_shear_table``)."""
    if alpha == 0.0:
        return 1.0
    u = (z - WIND_FLOOR_M) * (1.0 / _TABLE_DZ_M)
    if u <= 0.0:
        return table[0, 0]
    i = int(u)
    if i >= table.shape[0] - 1:
        return math.exp(alpha * (math.log(z) - log_zref))
    f = u - i
    s0 = table[i, 0]
    s1 = table[i + 1, 0]
    d0 = table[i, 1]
    d1 = table[i + 1, 1]
    return s0 + f * (d0 + f * (3.0 * (s1 - s0) - 2.0 * d0 - d1 + f * (2.0 * (s0 - s1) + d0 + d1)))


@njit
def _accel(z, vx, vy, vz, kdrag, wu, wv, alpha, log_zref, table, g):
    """Acceleration (ax, ay, az) and drag rate ``k ‖v − w(z)‖`` (1/s) at height z."""
    s = _shear(z, alpha, log_zref, table)
    rx = vx - wu * s
    ry = vy - wv * s
    rate = kdrag * math.sqrt(rx * rx + ry * ry + vz * vz)
    return -rate * rx, -rate * ry, -g - rate * vz, rate


@njit
def _probe(ch, z, pz, vx, vy, vz, kx, ky, kz, kdrag, wu, wv, alpha, log_zref, table, g):
    """One Runge-Kutta stage: velocity ``v + ch·k`` at height ``z + ch·pz``, and its acceleration."""
    sx = vx + ch * kx
    sy = vy + ch * ky
    sz = vz + ch * kz
    ax, ay, az, _ = _accel(z + ch * pz, sx, sy, sz, kdrag, wu, wv, alpha, log_zref, table, g)
    return sx, sy, sz, ax, ay, az


@njit
def _time_to_level(d, vz, az):
    """Time to descend by d > 0 on the parabola with velocity vz and acceleration az (it does)."""
    return 2.0 * d / (math.sqrt(max(vz * vz - 2.0 * az * d, 0.0)) - vz)


@njit
def _step_size(z, vz, az, rate, rmin, alpha):
    """Step (s) from the drag time scale.

    A step that would cross the wind floor (with shear) is shortened to end at it (in two
    steps from afar: first 90 % of the predicted time, then the rest); one that
    would cross the ground is shortened to end just past it (5 % beyond the predicted time), so
    the crossing is found near the end of the step, where the interpolants are most accurate.
    Both predictions use the parabola with the step's start acceleration.
    """
    h = MAX_STEP_S
    if rmin > 0.0:
        h = min(MAX_STEP_S, STEP_FRACTION / max(rate, rmin))
    if alpha != 0.0 and z > WIND_FLOOR_M + _FLOOR_TOL_M:
        d = z - WIND_FLOOR_M
        if d + h * (vz + 0.5 * h * az) < 0.0:
            tau = _time_to_level(d, vz, az)
            # aim short of a far floor: the next, short step then ends within tolerance of it
            return tau if d < _FLOOR_NEAR_M else _FLOOR_UNDERSHOOT * tau
    if z > 0.0 and z + h * (vz + 0.5 * h * az) < 0.0:
        h = min(h, _GROUND_OVERSHOOT * _time_to_level(z, vz, az))
    return h


@njit
def _quintic(h, p0, v0, a0, p1, v1, a1):
    """Coefficients c0..c5 in θ = (t − t0)/h of the quintic Hermite through (p, v, a) at both ends."""
    d = p1 - p0
    e0 = h * v0
    e1 = h * v1
    f0 = h * h * a0
    f1 = h * h * a1
    c3 = 10.0 * d - 6.0 * e0 - 4.0 * e1 - 1.5 * f0 + 0.5 * f1
    c4 = -15.0 * d + 8.0 * e0 + 7.0 * e1 + 1.5 * f0 - f1
    c5 = 6.0 * d - 3.0 * e0 - 3.0 * e1 - 0.5 * f0 + 0.5 * f1
    return p0, e0, 0.5 * f0, c3, c4, c5


@njit
def _horner5(th, c0, c1, c2, c3, c4, c5):
    """Value of the quintic at θ and its derivative d/dθ."""
    value = c0 + th * (c1 + th * (c2 + th * (c3 + th * (c4 + th * c5))))
    slope = c1 + th * (2.0 * c2 + th * (3.0 * c3 + th * (4.0 * c4 + th * 5.0 * c5)))
    return value, slope


@njit
def _hermite3(th, h, v0, a0, v1, a1):
    """Cubic Hermite at fraction θ of a step of length h through (v, dv/dt) at both ends."""
    d = v1 - v0
    e0 = h * a0
    e1 = h * a1
    return v0 + th * (e0 + th * (3.0 * d - 2.0 * e0 - e1 + th * (e0 + e1 - 2.0 * d)))


@njit
def _land(h, t, x, y, z, vx, vy, vz, ax, ay, az, x1, y1, z1, ux, uy, uz, bx, by, bz):
    """Ground crossing inside a step from (state, accel) to (state 1, accel 1) with z1 ≤ 0.

    The crossing time solves z = 0 on the quintic Hermite of z by Newton's method, from the
    secant guess (for a run that started on the ground moving up, from the return time of the
    parabola with the start acceleration).  Position comes from the quintic;
    velocity from the cubic Hermite of v, which does not amplify the step's position error
    by 1/h as the quintic's derivative would.
    """
    z0, z1c, z2c, z3c, z4c, z5c = _quintic(h, z, vz, az, z1, uz, bz)
    th = z / (z - z1) if z > 0.0 else min(1.0, -2.0 * vz / (az * h))
    for _ in range(8):
        p, dp = _horner5(th, z0, z1c, z2c, z3c, z4c, z5c)
        d = p / dp
        th = min(1.0, max(0.0, th - d))
        if abs(d) < 1e-10:
            break
    x0, x1c, x2c, x3c, x4c, x5c = _quintic(h, x, vx, ax, x1, ux, bx)
    y0, y1c, y2c, y3c, y4c, y5c = _quintic(h, y, vy, ay, y1, uy, by)
    xi, _ = _horner5(th, x0, x1c, x2c, x3c, x4c, x5c)
    yi, _ = _horner5(th, y0, y1c, y2c, y3c, y4c, y5c)
    wx = _hermite3(th, h, vx, ax, ux, bx)
    wy = _hermite3(th, h, vy, ay, uy, by)
    wz = _hermite3(th, h, vz, az, uz, bz)
    return xi, yi, t + th * h, wx, wy, wz


@njit
def _descend(x, y, z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, z_ref, g, table):
    """Descend one run to the ground; returns ``(x, y, t, vx, vy, vz)`` at impact.

    Units: m, m/s, s; ``kdrag = C_D A ρ / (2 m)`` in 1/m; ``(wu_ref, wv_ref)`` the wind at
    ``z_ref``; ``alpha`` the shear exponent (0: uniform wind); ``g`` in m/s²;
    ``table = _shear_table(alpha, z_ref)``, made once by the caller.
    """
    z = max(z, 0.0)
    if z == 0.0 and vz <= 0.0:
        return x, y, 0.0, vx, vy, vz
    log_zref = math.log(z_ref)
    rmin = math.sqrt(g * kdrag)
    ax, ay, az, rate = _accel(z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, log_zref, table, g)
    t = 0.0
    while True:
        h = _step_size(z, vz, az, rate, rmin, alpha)
        hh = 0.5 * h
        v2x, v2y, v2z, k2x, k2y, k2z = _probe(
            hh, z, vz, vx, vy, vz, ax, ay, az, kdrag, wu_ref, wv_ref, alpha, log_zref, table, g
        )
        v3x, v3y, v3z, k3x, k3y, k3z = _probe(
            hh, z, v2z, vx, vy, vz, k2x, k2y, k2z, kdrag, wu_ref, wv_ref, alpha, log_zref, table, g
        )
        v4x, v4y, v4z, k4x, k4y, k4z = _probe(
            h, z, v3z, vx, vy, vz, k3x, k3y, k3z, kdrag, wu_ref, wv_ref, alpha, log_zref, table, g
        )
        h6 = h / 6.0
        x1 = x + h6 * (vx + 2.0 * (v2x + v3x) + v4x)
        y1 = y + h6 * (vy + 2.0 * (v2y + v3y) + v4y)
        z1 = z + h6 * (vz + 2.0 * (v2z + v3z) + v4z)
        ux = vx + h6 * (ax + 2.0 * (k2x + k3x) + k4x)
        uy = vy + h6 * (ay + 2.0 * (k2y + k3y) + k4y)
        uz = vz + h6 * (az + 2.0 * (k2z + k3z) + k4z)
        bx, by, bz, rate = _accel(z1, ux, uy, uz, kdrag, wu_ref, wv_ref, alpha, log_zref, table, g)
        if z1 <= 0.0:
            return _land(h, t, x, y, z, vx, vy, vz, ax, ay, az, x1, y1, z1, ux, uy, uz, bx, by, bz)
        t += h
        x, y, z, vx, vy, vz, ax, ay, az = x1, y1, z1, ux, uy, uz, bx, by, bz




@njit
def _load_lane(j, nxt, x, y, z, vx, vy, vz, kdrag, wu, wv, alpha, log_zref, table, g, st, par, run, out):
    """Put the next airborne run at or after ``nxt`` into lane j and return the new ``nxt``.

    Runs that impact at once are written to ``out`` on the way; ``run[j] = -1`` when none is left.
    """
    n = x.size
    while nxt < n:
        i = nxt
        nxt += 1
        zi = max(z[i], 0.0)
        if zi == 0.0 and vz[i] <= 0.0:
            out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = x[i], y[i], 0.0, vx[i], vy[i], vz[i]
            continue
        st[0, j], st[1, j], st[2, j], st[3, j], st[4, j], st[5, j], st[10, j] = x[i], y[i], zi, vx[i], vy[i], vz[i], 0.0
        st[6, j], st[7, j], st[8, j], st[9, j] = _accel(zi, vx[i], vy[i], vz[i], kdrag[i], wu[i], wv[i], alpha, log_zref, table, g)
        par[0, j], par[1, j], par[2, j], par[3, j] = kdrag[i], wu[i], wv[i], math.sqrt(g * kdrag[i])
        run[j] = i
        return nxt
    run[j] = -1
    return nxt


@njit
def _descend_many(x, y, z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, z_ref, g, table, out):
    """``_descend`` for every run i of the input arrays: ``out[i] = (x, y, t, vx, vy, vz)``.

    Up to ``_LANES`` runs are in flight at once and each Runge-Kutta stage is computed for all
    of them before the next, so their (latency-bound) dependency chains overlap; a lane whose
    run lands takes the next run.  Per run the arithmetic is that of ``_descend``.
    """
    n = x.size
    lanes = min(_LANES, n)
    log_zref = math.log(z_ref)
    st = np.empty((11, lanes))  # x, y, z, vx, vy, vz, ax, ay, az, drag rate, t
    nw = np.empty((10, lanes))  # the same at the end of the step (no t)
    par = np.empty((4, lanes))  # kdrag, wu, wv, sqrt(g kdrag)
    k2 = np.empty((6, lanes))  # stage velocity and acceleration
    k3 = np.empty((6, lanes))
    k4 = np.empty((6, lanes))
    h = np.zeros(lanes)
    run = np.empty(lanes, np.int64)
    nxt = 0
    active = 0
    for j in range(lanes):
        nxt = _load_lane(j, nxt, x, y, z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, log_zref, table, g, st, par, run, out)
        active += run[j] >= 0
    while active > 0:
        for j in range(lanes):
            h[j] = _step_size(st[2, j], st[5, j], st[8, j], st[9, j], par[3, j], alpha)
        for j in range(lanes):
            k2[0, j], k2[1, j], k2[2, j], k2[3, j], k2[4, j], k2[5, j] = _probe(
                0.5 * h[j], st[2, j], st[5, j], st[3, j], st[4, j], st[5, j], st[6, j], st[7, j], st[8, j],
                par[0, j], par[1, j], par[2, j], alpha, log_zref, table, g)
        for j in range(lanes):
            k3[0, j], k3[1, j], k3[2, j], k3[3, j], k3[4, j], k3[5, j] = _probe(
                0.5 * h[j], st[2, j], k2[2, j], st[3, j], st[4, j], st[5, j], k2[3, j], k2[4, j], k2[5, j],
                par[0, j], par[1, j], par[2, j], alpha, log_zref, table, g)
        for j in range(lanes):
            k4[0, j], k4[1, j], k4[2, j], k4[3, j], k4[4, j], k4[5, j] = _probe(
                h[j], st[2, j], k3[2, j], st[3, j], st[4, j], st[5, j], k3[3, j], k3[4, j], k3[5, j],
                par[0, j], par[1, j], par[2, j], alpha, log_zref, table, g)
        for j in range(lanes):
            h6 = h[j] / 6.0
            for c in range(3):
                nw[c, j] = st[c, j] + h6 * (st[3 + c, j] + 2.0 * (k2[c, j] + k3[c, j]) + k4[c, j])
                nw[3 + c, j] = st[3 + c, j] + h6 * (st[6 + c, j] + 2.0 * (k2[3 + c, j] + k3[3 + c, j]) + k4[3 + c, j])
            nw[6, j], nw[7, j], nw[8, j], nw[9, j] = _accel(
                nw[2, j], nw[3, j], nw[4, j], nw[5, j], par[0, j], par[1, j], par[2, j], alpha, log_zref, table, g)
        for j in range(lanes):
            i = run[j]
            if i < 0:
                continue
            if nw[2, j] > 0.0:
                st[10, j] += h[j]
                for c in range(10):
                    st[c, j] = nw[c, j]
                continue
            out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = _land(
                h[j], st[10, j], st[0, j], st[1, j], st[2, j], st[3, j], st[4, j], st[5, j], st[6, j], st[7, j], st[8, j],
                nw[0, j], nw[1, j], nw[2, j], nw[3, j], nw[4, j], nw[5, j], nw[6, j], nw[7, j], nw[8, j])
            nxt = _load_lane(j, nxt, x, y, z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, log_zref, table, g, st, par, run, out)
            active -= run[j] < 0


def _broadcast_inputs(height_m, velocity_ms, mass_kg, cd, frontal_area_m2, wind_ms):
    h = np.asarray(height_m, dtype=np.float64)
    v = np.asarray(velocity_ms, dtype=np.float64)
    w = np.asarray(wind_ms, dtype=np.float64)
    if v.shape[-1:] != (3,):
        raise ValueError(f"velocity_ms must have a last axis of length 3 (vx, vy, vz), got shape {v.shape}")
    if w.shape[-1:] != (2,):
        raise ValueError(f"wind_ms must have a last axis of length 2 (east, north), got shape {w.shape}")
    m, c, a = (np.asarray(q, dtype=np.float64) for q in (mass_kg, cd, frontal_area_m2))
    shape = np.broadcast_shapes(h.shape, v.shape[:-1], m.shape, c.shape, a.shape, w.shape[:-1])
    for name, q, ok, what in (
        ("height_m", h, h >= 0.0, ">= 0 m"),
        ("velocity_ms", v, np.isfinite(v), "finite"),
        ("mass_kg", m, m > 0.0, "> 0 kg"),
        ("cd", c, c >= 0.0, ">= 0"),
        ("frontal_area_m2", a, a >= 0.0, ">= 0 m²"),
        ("wind_ms", w, np.isfinite(w), "finite"),
    ):
        if not (np.all(np.isfinite(q)) and np.all(ok)):
            raise ValueError(f"{name} must be finite and {what}")
    flat = [np.ascontiguousarray(np.broadcast_to(q, shape)).ravel() for q in (h, m, c, a)]
    vf = [np.ascontiguousarray(np.broadcast_to(v[..., i], shape)).ravel() for i in range(3)]
    wf = [np.ascontiguousarray(np.broadcast_to(w[..., i], shape)).ravel() for i in range(2)]
    return shape, flat, vf, wf


def ballistic_impact(
    height_m,
    velocity_ms,
    mass_kg,
    cd,
    frontal_area_m2,
    wind_ms=(0.0, 0.0),
    *,
    air_density: float = 1.225,
    shear_exponent: float = 0.0,
    wind_ref_height_m: float = 120.0,
    gravity: float = 9.81,
) -> dict:
    """Ground impact of a ballistic descent from ``height_m`` (m above ground).

    ``velocity_ms`` is (vx, vy, vz) in m/s (z up), ``wind_ms`` the horizontal wind (east, north)
    in m/s at ``wind_ref_height_m``, scaled with height by the power law with
    ``shear_exponent`` (0: the same wind at every height) below a floor of 2 m.
    Inputs broadcast (vectors on the last axis).  Returns a dict of arrays (floats for scalar
    input): ``time_s``, ``offset_m`` (dx, dy from the start point), ``velocity_ms``
    (vx, vy, vz at impact) and ``energy_j`` (½ m ‖v‖²).
    """
    for name, q, ok in (
        ("air_density", air_density, air_density >= 0.0),
        ("shear_exponent", shear_exponent, shear_exponent >= 0.0),
        ("wind_ref_height_m", wind_ref_height_m, wind_ref_height_m > 0.0),
        ("gravity", gravity, gravity > 0.0),
    ):
        if not (np.isfinite(q) and ok):
            raise ValueError(f"{name} must be finite and {'> 0' if name in ('wind_ref_height_m', 'gravity') else '>= 0'}, got {q!r}")
    shape, (h, m, c, a), (vx, vy, vz), (wu, wv) = _broadcast_inputs(
        height_m, velocity_ms, mass_kg, cd, frontal_area_m2, wind_ms
    )
    kdrag = c * a * float(air_density) / (2.0 * m)
    alpha, z_ref = float(shear_exponent), float(wind_ref_height_m)
    out = np.empty((h.size, 6))
    zeros = np.zeros(h.size)
    _descend_many(zeros, zeros, h, vx, vy, vz, kdrag, wu, wv, alpha, z_ref, float(gravity),
                  _shear_table(alpha, z_ref), out)
    energy = 0.5 * m * np.einsum("ij,ij->i", out[:, 3:], out[:, 3:])
    result = {
        "time_s": out[:, 2].reshape(shape),
        "offset_m": out[:, 0:2].reshape(shape + (2,)),
        "velocity_ms": out[:, 3:6].reshape(shape + (3,)),
        "energy_j": energy.reshape(shape),
    }
    if shape == ():
        result["time_s"] = float(result["time_s"])
        result["energy_j"] = float(result["energy_j"])
    return result


def reference_impact(height_m, velocity_ms, kdrag, wind_ms=(0.0, 0.0), *, shear_exponent=0.0,
                     wind_ref_height_m=120.0, gravity=9.81):
    """Slow reference for one run: ``scipy.integrate.solve_ivp`` (DOP853, rtol = atol = 1e-12)
    with a terminal event at z = 0.  Returns (time_s, (dx, dy), (vx, vy, vz)) at impact."""
    from scipy.integrate import solve_ivp

    v0 = np.asarray(velocity_ms, dtype=np.float64)
    w = np.asarray(wind_ms, dtype=np.float64)
    if height_m <= 0.0 and v0[2] <= 0.0:
        return 0.0, np.zeros(2), v0.copy()

    def rhs(_t, s):
        f = (max(s[2], WIND_FLOOR_M) / wind_ref_height_m) ** shear_exponent
        r = s[3:] - np.array([w[0] * f, w[1] * f, 0.0])
        c = kdrag * np.sqrt(r @ r)
        return np.array([s[3], s[4], s[5], -c * r[0], -c * r[1], -gravity - c * r[2]])

    def ground(_t, s):
        return s[2]

    def apex(_t, s):
        return s[5]

    ground.terminal = apex.terminal = True
    ground.direction = apex.direction = -1
    t0, s0 = 0.0, np.array([0.0, 0.0, height_m, *v0])
    if v0[2] > 0.0:  # climb to the apex first, so that a start on the ground is not an event
        sol = solve_ivp(rhs, (0.0, 1e5), s0, method="DOP853", rtol=1e-12, atol=1e-12, events=apex)
        t0, s0 = float(sol.t_events[0][-1]), sol.y_events[0][-1]
    sol = solve_ivp(rhs, (t0, t0 + 1e5), s0, method="DOP853", rtol=1e-12, atol=1e-12, events=ground)
    s = sol.y_events[0][-1]
    return float(sol.t_events[0][-1]), s[:2], s[3:]
