"""Ballistic descent of a failed UA to the ground (Blom et al. 2021 eq. 4.3; He et al. 2022 eqs 11-12).

One module of over 600 lines, on purpose: the integrator, its vectorised lane form and the
landing search share one state layout and one step rule, and each is only correct with the
others; split, every file would hold part of one algorithm.

Model (``docs/model.md``), with g = ``gravity_ms2``::

    ṡ = v,    v̇ = (0, 0, −g) − k ‖v − w(z)‖ (v − w(z)),    k = C_D A_s ρ_air / (2 m)

with a horizontal wind ``w(z) = w_ref (max(z, 2 m) / z_ref)^α`` (no vertical wind), integrated
from the failure state until ``z = 0``.  A run that starts at z = 0 moving down (or level)
impacts at once with its initial velocity; one moving up flies its ballistic arc.  Kernels
clamp a start below 0 to 0.

Integrator: classical fourth-order Runge-Kutta with an adaptive step tied to the drag time
scale, ``h = min(1 s, 0.25 γ / max(k ‖v − w‖, √(g k)))`` evaluated at the start of each step
(``k ‖v − w‖`` is the drag relaxation rate; ``√(g k) = g / v_t`` is its value at terminal speed,
so a run starting slowly still gets a step of 0.25 v_t / g; k = 0 gives 1 s steps, exact for the
vacuum parabola).  ``γ = max(1, (‖a‖ / g)^(−1/4))``, at most ``0.01^(−1/4) ≈ 3.2``, lengthens the
step as the run nears its equilibrium (terminal) velocity: RK4's local error scales with the
departure from equilibrium, which ``‖a‖ / g`` measures, so the near-terminal part of a fall
needs fewer steps for the same error (−15 % steps on Blom-like falls, errors unchanged).
With shear (α ≠ 0) the wind profile has a kink at 2 m, so the step that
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
0.014 m/s (the largest errors come from rare corner cases with strong shear and ~35 m/s initial
relative speed), max impact-time error 0.0012 s.  On 1,500 runs of the Blom simulation itself
(failure states, C_D draws and winds of the default scenario, α = 0.27): 0.0062 m, 0.0062 m/s,
0.0004 s; impact energy relative error mean −6.5e-5, max 3.5e-4.
``ERROR_BOUNDS`` holds the tolerances the tests enforce.  The 2 m wind floor and the shear
polynomial (``_shear_table``, relative error < 3e-7) contribute < 1e-5 m/s.  No fast-math
flags are used (contraction into FMAs would make the SIMD and the scalar code round
differently), so the figures are those of the plain IEEE arithmetic.

Cost: about 10.1 RK4 steps per run for Blom-like falls (50-130 m, C_D ~ N(0.7, 0.2), α = 0.27; the
wind floor costs ~2 short steps); ``tools/bench_descent.py`` prints descents per second.

Kernels (Numba, plain floats / arrays, no allocation in the scalar one):

- ``_descend(x, y, z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, z_ref, gravity_ms2, table)`` →
  ``(x_impact, y_impact, t_impact, vx, vy, vz)`` — one run; call it from other kernels.
- ``_descend_many(x, y, z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, z_ref, gravity_ms2, table, out)`` —
  many runs, ``out`` of shape (n, 6) with the same columns (any strides).  The hot path: runs
  are advanced ``_LANES`` at a time in a structure-of-arrays work array by branch-free loops
  that LLVM vectorises (4 doubles a register with AVX2, 8 with AVX-512), one loop per
  Runge-Kutta stage; a lane whose run lands takes the next run, and the landed runs are landed
  together (``_land_many``, vectorised too).  32 lanes are 4 independent AVX-512 chains per
  stage loop, enough to hide the latency of a stage's shear polynomial and square root.
  Results equal ``_descend``'s bit for bit and do not depend on which other runs share the
  call (tests check both).
- ``table = _shear_table(alpha, z_ref)`` (plain NumPy, made once per wind profile: the shear
  polynomial and per-octave factors) is passed to both.

Argument names shared by the kernels: ``x, y, z`` position (m; z up, above ground); ``vx, vy,
vz`` velocity and ``ax, ay, az`` acceleration (m/s, m/s²); ``kdrag`` the drag factor k (1/m);
``wu, wv`` (or ``wu_ref, wv_ref``) the horizontal wind, east and north (m/s), at ``z_ref`` (m);
``alpha`` the shear exponent α and ``log_zref = ln z_ref``; ``cf, fo`` the shear polynomial and
octave factors (``_shear_coefs(table)``); ``gravity_ms2`` the gravitational acceleration g
(m/s²); ``rate`` the drag rate ``k ‖v − w‖`` (1/s), ``rmin = √(g k)`` its floor;
``shear_on = alpha != 0``; ``h`` a step (s), ``t`` the time since the failure (s).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import jit, njit

#: Helpers of the lane loop are inlined in Numba IR, so that LLVM sees one branch-free loop body.
_inline = jit(inline="always")

#: Height (m) below which the wind is that at this height: the profile is evaluated at ``max(z, 2 m)``.
WIND_FLOOR_M = 2.0
#: Step as a fraction of the drag time scale (see module docstring).
STEP_FRACTION = 0.25
#: Smallest ‖a‖ / g used in the step growth factor γ (so γ ≤ 0.01^(−1/4)).
_Q_MIN = 0.01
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
#: Runs advanced together by ``_descend_many`` (a multiple of the SIMD width; results do not
#: depend on it).
_LANES = 32
#: The shear factor is a degree-``_SHEAR_DEG`` polynomial in the position inside the octave
#: ``[2^m, 2^(m+1))`` m, m = 1 .. ``_OCT_N`` (2 m to 1024 m), times a factor per octave.
_SHEAR_DEG = 6
_OCT_N = 9
_SHEAR_TOP_M = 2.0 ** (_OCT_N + 1)
#: Runs whose vacuum apex ``z + max(vz, 0)² / 2g`` is above this (m) are descended by the scalar
#: kernel (which has the power law itself above ``_SHEAR_TOP_M``) instead of the SIMD lanes; the
#: margin covers Runge-Kutta stage heights above the apex (≤ z + h·vz with h ≤ 1 s).
_LANE_APEX_MAX_M = 900.0
#: Documented worst-case errors against the DOP853 reference (metres, m/s, seconds).
ERROR_BOUNDS = {"position_m": 0.05, "speed_ms": 0.015, "time_s": 0.005}


def _shear_table(alpha: float, z_ref: float) -> np.ndarray:
    """Coefficients of the shear factor ``(max(z, 2 m) / z_ref)^α`` for the kernels.

    For z in the octave ``[2^m, 2^(m+1))`` (m = 1 .. ``_OCT_N``),
    ``(z / z_ref)^α = (2^m / z_ref)^α (1 + t)^α`` with ``t = z / 2^m − 1`` in [0, 1); the same
    ``(1 + t)^α`` serves every octave, so the kernels need one polynomial of degree
    ``_SHEAR_DEG`` in ``u = 2t − 1`` (a Chebyshev fit, monomial coefficients first) and one factor
    per octave: element ``[0 : DEG + 1]`` holds the polynomial, ``[DEG + 1 :]`` the factors.  The
    relative error of the fit is below 3e-7 for 0 ≤ α ≤ 1 (2e-7 at α = 0.27); with α = 0 the
    kernels get exactly 1.  No exp, log or table look-up is needed, so the lane loop of
    ``_descend_many`` vectorises.  Above 1024 m the scalar kernel uses the power law itself.
    """
    c = np.zeros(_SHEAR_DEG + 1)
    if alpha == 0.0:
        c[0] = 1.0
        f = np.ones(_OCT_N)
    else:
        from numpy.polynomial import chebyshev

        u = np.cos(np.pi * (np.arange(200) + 0.5) / 200)
        c[:] = chebyshev.cheb2poly(chebyshev.chebfit(u, (1.5 + 0.5 * u) ** alpha, _SHEAR_DEG))
        f = (2.0 ** np.arange(1, _OCT_N + 1) / z_ref) ** alpha
    return np.concatenate([c, f])


@_inline
def _shear_coefs(table):
    """``_shear_table``'s array as two tuples (polynomial, octave factors) for ``_shear_poly``
    (written out for ``_SHEAR_DEG = 6`` and ``_OCT_N = 9``)."""
    c = (table[0], table[1], table[2], table[3], table[4], table[5], table[6])
    d = _SHEAR_DEG + 1
    f = (table[d], table[d + 1], table[d + 2], table[d + 3], table[d + 4], table[d + 5], table[d + 6],
         table[d + 7], table[d + 8])
    return c, f


@_inline
def _fmin(a, b):
    """The smaller of floats a and b (one compare and one select)."""
    return a if a < b else b


@_inline
def _fmax(a, b):
    """The larger of floats a and b (one compare and one select)."""
    return a if a > b else b


@_inline
def _shear_poly(z, cf, fo):
    """Shear factor at ``max(z, 2 m)``, z (m) clamped to ``_SHEAR_TOP_M`` (branch-free: SIMD lanes);
    ``cf, fo`` from ``_shear_coefs``.

    The octave is found by a chain of compares and selects; scaling by powers of 2 is exact."""
    zc = _fmin(_fmax(z, WIND_FLOOR_M), _SHEAR_TOP_M)
    inv = 1.0
    fac = fo[0]
    ge = zc >= 4.0
    inv = 0.5 if ge else inv
    fac = fo[1] if ge else fac
    ge = zc >= 8.0
    inv = 0.25 if ge else inv
    fac = fo[2] if ge else fac
    ge = zc >= 16.0
    inv = 0.125 if ge else inv
    fac = fo[3] if ge else fac
    ge = zc >= 32.0
    inv = 0.0625 if ge else inv
    fac = fo[4] if ge else fac
    ge = zc >= 64.0
    inv = 0.03125 if ge else inv
    fac = fo[5] if ge else fac
    ge = zc >= 128.0
    inv = 0.015625 if ge else inv
    fac = fo[6] if ge else fac
    ge = zc >= 256.0
    inv = 0.0078125 if ge else inv
    fac = fo[7] if ge else fac
    ge = zc >= 512.0
    inv = 0.00390625 if ge else inv
    fac = fo[8] if ge else fac
    u = zc * inv - 3.0
    p = cf[0] + u * (cf[1] + u * (cf[2] + u * (cf[3] + u * (cf[4] + u * (cf[5] + u * cf[6])))))
    return fac * p


@njit
def _shear(z, alpha, log_zref, cf, fo):
    """Wind factor ``(max(z, 2 m) / z_ref)^α`` at height z (m) for ``alpha`` = α, ``log_zref`` =
    ln z_ref and ``cf, fo`` from ``_shear_coefs`` (see ``_shear_table``)."""
    if z > _SHEAR_TOP_M and alpha != 0.0:
        return math.exp(alpha * (math.log(z) - log_zref))
    return _shear_poly(z, cf, fo)


@_inline
def _drag(s, vx, vy, vz, kdrag, wu, wv, gravity_ms2):
    """Acceleration (ax, ay, az) and drag rate ``k ‖v − w‖`` (1/s) at velocity (vx, vy, vz) for
    drag factor ``kdrag``, reference wind (wu, wv) times the wind factor ``s``, gravity
    ``gravity_ms2``."""
    rx = vx - wu * s
    ry = vy - wv * s
    rate = kdrag * math.sqrt(rx * rx + ry * ry + vz * vz)
    return -rate * rx, -rate * ry, -gravity_ms2 - rate * vz, rate


@njit
def _accel(z, vx, vy, vz, kdrag, wu, wv, alpha, log_zref, cf, fo, gravity_ms2):
    """Acceleration (ax, ay, az) and drag rate ``k ‖v − w(z)‖`` (1/s) at height z: ``_drag`` with
    the wind factor ``_shear(z, alpha, log_zref, cf, fo)``."""
    return _drag(_shear(z, alpha, log_zref, cf, fo), vx, vy, vz, kdrag, wu, wv, gravity_ms2)


@_inline
def _step_size(z, vz, ax, ay, az, rate, rmin, shear_on, gravity_ms2):
    """Step (s) from the drag time scale (branch-free: every candidate is computed, one chosen),
    for a run at height z with vertical speed vz, acceleration (ax, ay, az), drag rate ``rate``
    and its floor ``rmin``; ``shear_on`` adds the wind-floor stop.

    A step that would cross the wind floor (with shear) is shortened to end at it (in two
    steps from afar: first 90 % of the predicted time, then the rest); one that
    would cross the ground is shortened to end just past it (5 % beyond the predicted time), so
    the crossing is found near the end of the step, where the interpolants are most accurate.
    Both predictions use the parabola with the step's start acceleration; the floor takes
    precedence (a step that would cross the ground crosses the floor first).  ``rmin = 0``
    (no drag) gives ``0.25 / 0 = inf`` and so the longest step.
    """
    q = math.sqrt(ax * ax + ay * ay + az * az) / gravity_ms2
    grow = _fmax(1.0, 1.0 / math.sqrt(math.sqrt(_fmax(q, _Q_MIN))))
    h = _fmin(MAX_STEP_S, STEP_FRACTION * grow / _fmax(rate, rmin))
    floor = shear_on & (z > WIND_FLOOR_M + _FLOOR_TOL_M)
    d = z - (WIND_FLOOR_M if floor else 0.0)
    cross = (z > 0.0) & (d + h * (vz + 0.5 * h * az) < 0.0)
    tau = 2.0 * d / (math.sqrt(_fmax(vz * vz - 2.0 * az * d, 0.0)) - vz)
    h_floor = tau if d < _FLOOR_NEAR_M else _FLOOR_UNDERSHOOT * tau
    h_ground = _fmin(h, _GROUND_OVERSHOOT * tau)
    h_cross = h_floor if floor else h_ground
    return h_cross if cross else h


@_inline
def _rk4(h, z, vx, vy, vz, ax, ay, az, kdrag, wu, wv, gravity_ms2, cf, fo, alpha, log_zref, lut):
    """One classical RK4 step of length h from height z, velocity v, acceleration a, for drag
    factor ``kdrag``, reference wind (wu, wv) and gravity ``gravity_ms2``; returns (dx, dy, dz,
    u, b, rate) with u, b the velocity and acceleration at the end.  ``lut``: evaluate the shear with
    ``_shear_poly`` (SIMD lanes; the caller keeps heights below ``_SHEAR_TOP_M``) instead of
    ``_shear`` (the two agree there)."""
    hh = 0.5 * h
    v2x = vx + hh * ax
    v2y = vy + hh * ay
    v2z = vz + hh * az
    z2 = z + hh * vz
    s2 = _shear_poly(z2, cf, fo) if lut else _shear(z2, alpha, log_zref, cf, fo)
    k2x, k2y, k2z, _ = _drag(s2, v2x, v2y, v2z, kdrag, wu, wv, gravity_ms2)
    v3x = vx + hh * k2x
    v3y = vy + hh * k2y
    v3z = vz + hh * k2z
    z3 = z + hh * v2z
    s3 = _shear_poly(z3, cf, fo) if lut else _shear(z3, alpha, log_zref, cf, fo)
    k3x, k3y, k3z, _ = _drag(s3, v3x, v3y, v3z, kdrag, wu, wv, gravity_ms2)
    v4x = vx + h * k3x
    v4y = vy + h * k3y
    v4z = vz + h * k3z
    z4 = z + h * v3z
    s4 = _shear_poly(z4, cf, fo) if lut else _shear(z4, alpha, log_zref, cf, fo)
    k4x, k4y, k4z, _ = _drag(s4, v4x, v4y, v4z, kdrag, wu, wv, gravity_ms2)
    h6 = h * (1.0 / 6.0)
    dx = h6 * (vx + 2.0 * (v2x + v3x) + v4x)
    dy = h6 * (vy + 2.0 * (v2y + v3y) + v4y)
    dz = h6 * (vz + 2.0 * (v2z + v3z) + v4z)
    ux = vx + h6 * (ax + 2.0 * (k2x + k3x) + k4x)
    uy = vy + h6 * (ay + 2.0 * (k2y + k3y) + k4y)
    uz = vz + h6 * (az + 2.0 * (k2z + k3z) + k4z)
    z1 = z + dz
    s1 = _shear_poly(z1, cf, fo) if lut else _shear(z1, alpha, log_zref, cf, fo)
    bx, by, bz, rate = _drag(s1, ux, uy, uz, kdrag, wu, wv, gravity_ms2)
    return dx, dy, dz, ux, uy, uz, bx, by, bz, rate


@_inline
def _quintic(h, p0, v0, a0, p1, v1, a1):
    """Coefficients c0..c5 in θ = (t − t0)/h of the quintic Hermite through position, velocity and
    acceleration (p0, v0, a0) at the start and (p1, v1, a1) at the end of a step of length h."""
    d = p1 - p0
    e0 = h * v0
    e1 = h * v1
    f0 = h * h * a0
    f1 = h * h * a1
    c3 = 10.0 * d - 6.0 * e0 - 4.0 * e1 - 1.5 * f0 + 0.5 * f1
    c4 = -15.0 * d + 8.0 * e0 + 7.0 * e1 + 1.5 * f0 - f1
    c5 = 6.0 * d - 3.0 * e0 - 3.0 * e1 - 0.5 * f0 + 0.5 * f1
    return p0, e0, 0.5 * f0, c3, c4, c5


@_inline
def _horner5(th, c0, c1, c2, c3, c4, c5):
    """Value at θ of the quintic with coefficients c0..c5 (``_quintic``) and its derivative d/dθ."""
    value = c0 + th * (c1 + th * (c2 + th * (c3 + th * (c4 + th * c5))))
    slope = c1 + th * (2.0 * c2 + th * (3.0 * c3 + th * (4.0 * c4 + th * 5.0 * c5)))
    return value, slope


@_inline
def _hermite3(th, h, v0, a0, v1, a1):
    """Cubic Hermite at fraction θ = ``th`` of a step of length h through (v0, a0 = dv/dt) at the
    start and (v1, a1) at the end."""
    d = v1 - v0
    e0 = h * a0
    e1 = h * a1
    return v0 + th * (e0 + th * (3.0 * d - 2.0 * e0 - e1 + th * (e0 + e1 - 2.0 * d)))


#: Newton iterations of ``_land`` at most, and the correction (in θ) below which it stops.
_NEWTON_MAX = 8
_NEWTON_TOL = 1e-10


@_inline
def _newton_start(h, z, vz, az, z1):
    """``_land``'s start guess of θ: the secant through the step's heights z > 0 and z1 ≤ 0, or,
    for a run that started on the ground moving up, the parabola's return time (capped at 1)."""
    return z / (z - z1) if z > 0.0 else min(1.0, -2.0 * vz / (az * h))


@_inline
def _newton_step(th, c0, c1, c2, c3, c4, c5):
    """One Newton step for the root of the quintic c0..c5 from θ = ``th``, kept in [0, 1]:
    returns (the new θ, the correction)."""
    p, dp = _horner5(th, c0, c1, c2, c3, c4, c5)
    d = p / dp
    return min(1.0, max(0.0, th - d)), d


@_inline
def _impact_at(th, h, t, x, y, vx, vy, vz, ax, ay, az, x1, y1, ux, uy, uz, bx, by, bz):
    """``_land``'s impact ``(x, y, t, vx, vy, vz)`` at fraction θ = ``th`` of the step: position
    from the quintic Hermites of x and y, velocity from the cubic Hermite of v."""
    x0, x1c, x2c, x3c, x4c, x5c = _quintic(h, x, vx, ax, x1, ux, bx)
    y0, y1c, y2c, y3c, y4c, y5c = _quintic(h, y, vy, ay, y1, uy, by)
    xi, _ = _horner5(th, x0, x1c, x2c, x3c, x4c, x5c)
    yi, _ = _horner5(th, y0, y1c, y2c, y3c, y4c, y5c)
    wx = _hermite3(th, h, vx, ax, ux, bx)
    wy = _hermite3(th, h, vy, ay, uy, by)
    wz = _hermite3(th, h, vz, az, uz, bz)
    return xi, yi, t + th * h, wx, wy, wz


@njit
def _land(h, t, x, y, z, vx, vy, vz, ax, ay, az, x1, y1, z1, ux, uy, uz, bx, by, bz):
    """Ground crossing inside a step of length h starting at time t, from position (x, y, z),
    velocity v, acceleration a to position (x1, y1, z1) with z1 ≤ 0, velocity u, acceleration b;
    returns ``(x, y, t, vx, vy, vz)`` at impact.

    The crossing time solves z = 0 on the quintic Hermite of z by Newton's method, from the
    secant guess (for a run that started on the ground moving up, from the return time of the
    parabola with the start acceleration).  Position comes from the quintic;
    velocity from the cubic Hermite of v, which does not amplify the step's position error
    by 1/h as the quintic's derivative would.
    """
    z0, z1c, z2c, z3c, z4c, z5c = _quintic(h, z, vz, az, z1, uz, bz)
    th = _newton_start(h, z, vz, az, z1)
    for _ in range(_NEWTON_MAX):
        th, d = _newton_step(th, z0, z1c, z2c, z3c, z4c, z5c)
        if abs(d) < _NEWTON_TOL:
            break
    return _impact_at(th, h, t, x, y, vx, vy, vz, ax, ay, az, x1, y1, ux, uy, uz, bx, by, bz)


# Rows of the landing queue of ``_descend_many``: the 20 arguments of ``_land``, one column per
# landed run (``_Q_H`` … ``_Q_BZ`` in ``_land``'s order), then the scratch of ``_land_many``.
_Q_H, _Q_T = 0, 1
_Q_X, _Q_Y, _Q_Z, _Q_VX, _Q_VY, _Q_VZ, _Q_AX, _Q_AY, _Q_AZ = range(2, 11)
_Q_X1, _Q_Y1, _Q_Z1, _Q_UX, _Q_UY, _Q_UZ, _Q_BX, _Q_BY, _Q_BZ = range(11, 20)
_Q_TH, _Q_DONE, _Q_C = 20, 21, 22  # scratch of _land_many: θ, converged (0/1), the quintic of z (6 rows)
_Q_ROWS = 28
#: Landed runs collected before ``_land_many`` lands them together (a multiple of the SIMD width).
_QUEUE = 2 * _LANES


@njit
def _land_many(q, nq, qrun, out):
    """``_land`` for the ``nq`` runs of the landing queue ``q`` (rows ``_Q_*``, column c the step
    of run ``qrun[c]``): ``out[qrun[c]] = _land(*q[:, c])``, bit for bit.

    The same arithmetic in branch-free loops over the queue, which LLVM vectorises: Newton's
    iteration runs for every column until every column has stopped (at most ``_NEWTON_MAX``
    times), a column keeping its θ once its correction has fallen below 1e-10 (where ``_land``
    leaves its loop), and the start guess is chosen by a select.
    """
    th, done, c0 = q[_Q_TH], q[_Q_DONE], q[_Q_C:_Q_C + 6]
    for c in range(nq):
        h, z, z1 = q[_Q_H, c], q[_Q_Z, c], q[_Q_Z1, c]
        vz, az = q[_Q_VZ, c], q[_Q_AZ, c]
        a0, a1, a2, a3, a4, a5 = _quintic(h, z, vz, az, z1, q[_Q_UZ, c], q[_Q_BZ, c])
        c0[0, c], c0[1, c], c0[2, c], c0[3, c], c0[4, c], c0[5, c] = a0, a1, a2, a3, a4, a5
        th[c] = _newton_start(h, z, vz, az, z1)
        done[c] = 0.0
    for _ in range(_NEWTON_MAX):
        n_done = 0
        for c in range(nq):
            tn, d = _newton_step(th[c], c0[0, c], c0[1, c], c0[2, c], c0[3, c], c0[4, c], c0[5, c])
            dn = done[c]
            th[c] = th[c] if dn != 0.0 else tn
            now = (dn != 0.0) | (abs(d) < _NEWTON_TOL)
            done[c] = 1.0 if now else 0.0
            n_done += now
        if n_done == nq:  # every column has stopped: more iterations would change nothing
            break
    for c in range(nq):
        i = qrun[c]
        out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = _impact_at(
            th[c], q[_Q_H, c], q[_Q_T, c], q[_Q_X, c], q[_Q_Y, c], q[_Q_VX, c], q[_Q_VY, c], q[_Q_VZ, c],
            q[_Q_AX, c], q[_Q_AY, c], q[_Q_AZ, c], q[_Q_X1, c], q[_Q_Y1, c], q[_Q_UX, c], q[_Q_UY, c], q[_Q_UZ, c],
            q[_Q_BX, c], q[_Q_BY, c], q[_Q_BZ, c])


@njit
def _descend(x, y, z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, z_ref, gravity_ms2, table):
    """Descend one run to the ground; returns ``(x, y, t, vx, vy, vz)`` at impact.

    Units: m, m/s, s; ``kdrag = C_D A ρ / (2 m)`` in 1/m; ``(wu_ref, wv_ref)`` the wind at
    ``z_ref``; ``alpha`` the shear exponent (0: uniform wind); ``gravity_ms2`` (g) in m/s²;
    ``table = _shear_table(alpha, z_ref)``, made once by the caller.
    """
    z = max(z, 0.0)
    if z == 0.0 and vz <= 0.0:
        return x, y, 0.0, vx, vy, vz
    log_zref = math.log(z_ref)
    rmin = math.sqrt(gravity_ms2 * kdrag)
    shear_on = alpha != 0.0
    cf, fo = _shear_coefs(table)
    ax, ay, az, rate = _accel(z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, log_zref, cf, fo, gravity_ms2)
    t = 0.0
    while True:
        h = _step_size(z, vz, ax, ay, az, rate, rmin, shear_on, gravity_ms2)
        dx, dy, dz, ux, uy, uz, bx, by, bz, rate = _rk4(
            h, z, vx, vy, vz, ax, ay, az, kdrag, wu_ref, wv_ref, gravity_ms2, cf, fo, alpha, log_zref, False)
        x1 = x + dx
        y1 = y + dy
        z1 = z + dz
        if z1 <= 0.0:
            return _land(h, t, x, y, z, vx, vy, vz, ax, ay, az, x1, y1, z1, ux, uy, uz, bx, by, bz)
        t += h
        x, y, z, vx, vy, vz, ax, ay, az = x1, y1, z1, ux, uy, uz, bx, by, bz


# Rows of the lane work array of ``_descend_many`` (row r of lane j at ``r * _LANES + j``): two
# blocks of the 11 state rows (``_X`` … ``_T``, then the same at ``_NEW``), which take turns as
# the state at the start of a step and at its end, the run's parameters, and the Runge-Kutta
# stages (probe velocities v2, v3, v4 and stage accelerations k2, k3).
_X, _Y, _Z, _VX, _VY, _VZ, _AX, _AY, _AZ, _RATE, _T = range(11)
_NEW = 11  # the second block of the 11 state rows
_H = 22  # step length
_K, _WU, _WV, _RMIN = 23, 24, 25, 26
_V2, _K2, _V3, _K3, _V4 = 27, 30, 33, 36, 39  # three rows each (x, y, z)
_ROWS = 42
#: Start height of an idle lane: no drag, far above everything, never lands.
_IDLE_Z_M = 1e12


@_inline
def _lanes_step(w, lanes, cf, fo, gravity_ms2, shear_on, S, E):
    """One RK4 step of every lane of the work array ``w`` (rows ``_X`` … ``_V4``, see above), from
    the state rows at offset ``S`` to those at offset ``E`` (0 and ``_NEW * _LANES``, one way or
    the other), with the arithmetic of ``_rk4``; ``cf, fo`` the shear coefficients,
    ``gravity_ms2`` g, ``shear_on`` the wind-floor stop.  Inlined into ``_lanes_step_ab`` and
    ``_lanes_step_ba``, where the offsets are constants (LLVM vectorises the loops only when it
    can see that the rows they write and read do not overlap), so that ``_descend_many`` swaps
    the two state blocks instead of copying one into the other after each step.

    One branch-free loop over the lanes per stage, which LLVM vectorises; short loop bodies
    let the CPU overlap the long dependency chain of one stage (shear polynomial, square root)
    across many lanes, where one loop for the whole step would be latency-bound.  ``lanes`` is
    ``_LANES``, passed at run time: LLVM unrolls a loop of constant trip count into scalar code
    instead of vectorising it.
    """
    L = _LANES
    for j in range(lanes):  # step size, stage 2 velocity
        h = _step_size(w[S + _Z * L + j], w[S + _VZ * L + j], w[S + _AX * L + j], w[S + _AY * L + j],
                       w[S + _AZ * L + j], w[S + _RATE * L + j], w[_RMIN * L + j], shear_on, gravity_ms2)
        w[_H * L + j] = h
        hh = 0.5 * h
        w[(_V2 + 0) * L + j] = w[S + _VX * L + j] + hh * w[S + _AX * L + j]
        w[(_V2 + 1) * L + j] = w[S + _VY * L + j] + hh * w[S + _AY * L + j]
        w[(_V2 + 2) * L + j] = w[S + _VZ * L + j] + hh * w[S + _AZ * L + j]
    for j in range(lanes):  # stage 2 acceleration, stage 3 velocity
        hh = 0.5 * w[_H * L + j]
        z2 = w[S + _Z * L + j] + hh * w[S + _VZ * L + j]
        kx, ky, kz, _ = _drag(_shear_poly(z2, cf, fo), w[(_V2 + 0) * L + j], w[(_V2 + 1) * L + j],
                              w[(_V2 + 2) * L + j], w[_K * L + j], w[_WU * L + j], w[_WV * L + j], gravity_ms2)
        w[(_K2 + 0) * L + j] = kx
        w[(_K2 + 1) * L + j] = ky
        w[(_K2 + 2) * L + j] = kz
        w[(_V3 + 0) * L + j] = w[S + _VX * L + j] + hh * kx
        w[(_V3 + 1) * L + j] = w[S + _VY * L + j] + hh * ky
        w[(_V3 + 2) * L + j] = w[S + _VZ * L + j] + hh * kz
    for j in range(lanes):  # stage 3 acceleration, stage 4 velocity
        h = w[_H * L + j]
        z3 = w[S + _Z * L + j] + (0.5 * h) * w[(_V2 + 2) * L + j]
        kx, ky, kz, _ = _drag(_shear_poly(z3, cf, fo), w[(_V3 + 0) * L + j], w[(_V3 + 1) * L + j],
                              w[(_V3 + 2) * L + j], w[_K * L + j], w[_WU * L + j], w[_WV * L + j], gravity_ms2)
        w[(_K3 + 0) * L + j] = kx
        w[(_K3 + 1) * L + j] = ky
        w[(_K3 + 2) * L + j] = kz
        w[(_V4 + 0) * L + j] = w[S + _VX * L + j] + h * kx
        w[(_V4 + 1) * L + j] = w[S + _VY * L + j] + h * ky
        w[(_V4 + 2) * L + j] = w[S + _VZ * L + j] + h * kz
    for j in range(lanes):  # stage 4 acceleration, the new state
        h = w[_H * L + j]
        z = w[S + _Z * L + j]
        v4x = w[(_V4 + 0) * L + j]
        v4y = w[(_V4 + 1) * L + j]
        v4z = w[(_V4 + 2) * L + j]
        k4x, k4y, k4z, _ = _drag(_shear_poly(z + h * w[(_V3 + 2) * L + j], cf, fo), v4x, v4y, v4z,
                                 w[_K * L + j], w[_WU * L + j], w[_WV * L + j], gravity_ms2)
        h6 = h * (1.0 / 6.0)
        w[E + _X * L + j] = w[S + _X * L + j] + h6 * (w[S + _VX * L + j]
                                                  + 2.0 * (w[(_V2 + 0) * L + j] + w[(_V3 + 0) * L + j]) + v4x)
        w[E + _Y * L + j] = w[S + _Y * L + j] + h6 * (w[S + _VY * L + j]
                                                  + 2.0 * (w[(_V2 + 1) * L + j] + w[(_V3 + 1) * L + j]) + v4y)
        w[E + _Z * L + j] = z + h6 * (w[S + _VZ * L + j] + 2.0 * (w[(_V2 + 2) * L + j] + w[(_V3 + 2) * L + j]) + v4z)
        w[E + _VX * L + j] = w[S + _VX * L + j] + h6 * (w[S + _AX * L + j]
                                                    + 2.0 * (w[(_K2 + 0) * L + j] + w[(_K3 + 0) * L + j]) + k4x)
        w[E + _VY * L + j] = w[S + _VY * L + j] + h6 * (w[S + _AY * L + j]
                                                    + 2.0 * (w[(_K2 + 1) * L + j] + w[(_K3 + 1) * L + j]) + k4y)
        w[E + _VZ * L + j] = w[S + _VZ * L + j] + h6 * (w[S + _AZ * L + j]
                                                    + 2.0 * (w[(_K2 + 2) * L + j] + w[(_K3 + 2) * L + j]) + k4z)
        w[E + _T * L + j] = w[S + _T * L + j] + h
    for j in range(lanes):  # acceleration at the end of the step
        bx, by, bz, rate = _drag(_shear_poly(w[E + _Z * L + j], cf, fo), w[E + _VX * L + j], w[E + _VY * L + j],
                                 w[E + _VZ * L + j], w[_K * L + j], w[_WU * L + j], w[_WV * L + j], gravity_ms2)
        w[E + _AX * L + j] = bx
        w[E + _AY * L + j] = by
        w[E + _AZ * L + j] = bz
        w[E + _RATE * L + j] = rate


@njit
def _lanes_step_ab(w, lanes, cf, fo, gravity_ms2, shear_on):
    """``_lanes_step`` from the rows at 0 to the rows at ``_NEW * _LANES``."""
    _lanes_step(w, lanes, cf, fo, gravity_ms2, shear_on, 0, _NEW * _LANES)


@njit
def _lanes_step_ba(w, lanes, cf, fo, gravity_ms2, shear_on):
    """``_lanes_step`` from the rows at ``_NEW * _LANES`` to the rows at 0."""
    _lanes_step(w, lanes, cf, fo, gravity_ms2, shear_on, _NEW * _LANES, 0)


@njit
def _descend_many(x, y, z, vx, vy, vz, kdrag, wu_ref, wv_ref, alpha, z_ref, gravity_ms2, table, out):
    """``_descend`` for every run i of the input arrays: ``out[i] = (x, y, t, vx, vy, vz)``.

    ``x .. wv_ref``: arrays (n,) of the failure states, drag factors and reference winds;
    ``alpha, z_ref, gravity_ms2, table`` as for ``_descend``; ``out``: (n, 6), any strides.

    ``_LANES`` runs are in flight at once in a structure-of-arrays work array; each step is a
    few branch-free loops over the lanes (``_lanes_step``, SIMD-vectorised by LLVM; the two
    blocks of state rows swap roles each step), then a branch-free pass lists the lanes whose
    step crossed the ground, their runs are queued, and those lanes take the next runs; the
    queue is landed by ``_land_many`` (``_land``'s arithmetic) whenever it could not take
    another step's landings, and at the end.  Every lane does the arithmetic of
    ``_descend`` (no fast-math), so each result equals ``_descend``'s bit for bit, whatever the
    other runs in the call.  Runs that impact at once are written directly, and runs whose
    vacuum apex is above ``_LANE_APEX_MAX_M`` go to ``_descend`` itself.  The start accelerations
    of all runs are computed first, in one SIMD loop (``_shear_poly`` there equals ``_accel``'s
    ``_shear``: a lane's run starts below its apex limit, under ``_SHEAR_TOP_M``), so that a lane
    refill only copies.  (The lane refill is written out here, not in a helper: passing the input
    arrays to a function costs an atomic reference-count update per array and call, which was most
    of the time per run.)
    """
    n = x.size
    L = _LANES
    N = _NEW * L
    shear_on = alpha != 0.0
    cf, fo = _shear_coefs(table)
    w = np.zeros(_ROWS * L)
    run = np.full(L, -1, np.int64)  # run in lane j; -1: idle (none left)
    free = np.arange(L)  # free[:nfree]: the lanes that want a run, in lane order
    nfree = L
    lanes = run.size
    nxt = 0
    # every run's start acceleration, drag rate, rate floor and whether its apex lets it take a
    # lane, in one SIMD loop
    pre = np.empty((6, n))
    for i in range(n):
        zi = max(z[i], 0.0)
        k = kdrag[i]
        ax, ay, az, rate = _drag(_shear_poly(zi, cf, fo), vx[i], vy[i], vz[i], k, wu_ref[i], wv_ref[i], gravity_ms2)
        pre[0, i] = ax
        pre[1, i] = ay
        pre[2, i] = az
        pre[3, i] = rate
        pre[4, i] = math.sqrt(gravity_ms2 * k)
        up = max(vz[i], 0.0)
        pre[5, i] = 1.0 if zi + up * up / (2.0 * gravity_ms2) <= _LANE_APEX_MAX_M else 0.0
    q = np.empty((_Q_ROWS, _QUEUE))  # landed runs not yet landed (``_land_many``)
    qrun = np.empty(_QUEUE, np.int64)
    nq = 0
    active = 0  # lanes with a run
    S, E = N, 0  # offsets of the start and the end rows of a step (they swap before each)
    while True:
        for f in range(nfree):
            j = free[f]
            run[j] = -1
            while nxt < n:
                i = nxt
                nxt += 1
                zi = max(z[i], 0.0)
                if zi == 0.0 and vz[i] <= 0.0:
                    out[i, 0], out[i, 1], out[i, 2] = x[i], y[i], 0.0
                    out[i, 3], out[i, 4], out[i, 5] = vx[i], vy[i], vz[i]
                    continue
                if pre[5, i] == 0.0:
                    out[i, 0], out[i, 1], out[i, 2], out[i, 3], out[i, 4], out[i, 5] = _descend(
                        x[i], y[i], zi, vx[i], vy[i], vz[i], kdrag[i], wu_ref[i], wv_ref[i], alpha, z_ref,
                        gravity_ms2, table)
                    continue
                k, wu, wv = kdrag[i], wu_ref[i], wv_ref[i]
                w[E + _X * L + j], w[E + _Y * L + j], w[E + _Z * L + j] = x[i], y[i], zi
                w[E + _VX * L + j], w[E + _VY * L + j], w[E + _VZ * L + j] = vx[i], vy[i], vz[i]
                w[E + _AX * L + j], w[E + _AY * L + j], w[E + _AZ * L + j] = pre[0, i], pre[1, i], pre[2, i]
                w[E + _RATE * L + j], w[E + _T * L + j] = pre[3, i], 0.0
                w[_K * L + j], w[_WU * L + j], w[_WV * L + j] = k, wu, wv
                w[_RMIN * L + j] = pre[4, i]
                run[j] = i
                break
            if run[j] == -1:  # idle: no drag, far above everything, never lands
                for r in range(_T + 1):
                    w[E + r * L + j] = 0.0
                w[E + _Z * L + j] = _IDLE_Z_M
                w[E + _AZ * L + j] = -gravity_ms2
                w[_K * L + j], w[_WU * L + j], w[_WV * L + j], w[_RMIN * L + j] = 0.0, 0.0, 0.0, 0.0
            else:
                active += 1
        if active == 0:
            _land_many(q, nq, qrun, out)
            return
        S, E = E, S  # the last step's end rows are this step's start rows
        if S == 0:
            _lanes_step_ab(w, lanes, cf, fo, gravity_ms2, shear_on)
        else:
            _lanes_step_ba(w, lanes, cf, fo, gravity_ms2, shear_on)
        nfree = 0
        for j in range(L):  # the lanes whose run crossed the ground, listed without a branch
            free[nfree] = j
            nfree += (run[j] >= 0) & (not w[E + _Z * L + j] > 0.0)
        for f in range(nfree):
            j = free[f]
            for r in range(_Q_X, _Q_AZ + 1):  # the step's start state, then its end state
                q[r, nq] = w[S + (r - _Q_X) * L + j]
                q[r + _Q_X1 - _Q_X, nq] = w[E + (r - _Q_X) * L + j]
            q[_Q_H, nq], q[_Q_T, nq] = w[_H * L + j], w[S + _T * L + j]
            qrun[nq] = run[j]
            nq += 1
            active -= 1
        if nq > _QUEUE - L:
            _land_many(q, nq, qrun, out)
            nq = 0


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
            bound = "> 0" if name in ("wind_ref_height_m", "gravity") else ">= 0"
            raise ValueError(f"{name} must be finite and {bound}, got {q!r}")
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
