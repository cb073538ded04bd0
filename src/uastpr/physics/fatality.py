"""Probability of fatality of a person hit by the falling UA (RCC / Feinstein model).

``P(F | E) = Φ((ln E − ln a) / b)`` with Φ the standard normal CDF, impact kinetic energy
``E`` in joules, mid-point energy ``a`` (P = 1/2 at E = a) and log-scale spread ``b``
(Blom et al. 2021 §6.1; He et al. 2022 eq. 13).  Defaults are Feinstein's fit,
a = 101.6 J and b = 0.538; He et al. quote a = 103 J in their text, so ``a`` is a parameter.
P = 0 at E = 0 (the limit of the formula).  ``_p_fatality`` is the scalar formula (libm ``log``
and ``erfc``); ``_p_fatality_many`` evaluates an array of energies in SIMD loops for the crash
kernel, to within 1e-14 relative of it where P ≥ 1e-6 (docs/model.md §5).
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit

_INV_SQRT2 = 1.0 / math.sqrt(2.0)


@njit
def _p_fatality(e, a, b):
    """P(F|E) for energy ``e`` (J), mid-point ``a`` (J) and spread ``b``; no checks.

    ``Φ(u) = erfc(−u/√2)/2`` keeps full relative precision in the lower tail.
    """
    if e <= 0.0:
        return 0.0
    return 0.5 * math.erfc(-math.log(e / a) / b * _INV_SQRT2)


#: erfcx(t) = exp(t²) erfc(t) = Σ_n c_n T_n(y), y = (t − K)/(t + K), for t ≥ 0 (``tools/fit_erfcx.py``:
#: K = 4, degree 24, relative error of the series below 4.5e-15).
_ERFCX_K = 4.0
_ERFCX_C = np.array([
    0.2981017936936576, -0.42908644125580536, 0.18027256568771055,
    -0.06523752449734899, 0.020367256576744864, -0.005449087066459008,
    0.0012278515372606755, -0.0002246979421877305, 3.068543113098951e-05,
    -2.3178234999468535e-06, -1.4628356484727578e-07, 6.927830518748949e-08,
    -6.8831107633628464e-09, -6.858489149445451e-10, 2.4593734989496684e-10,
    -7.814909174028096e-12, -5.889394733817263e-12, 6.869230438567993e-13,
    1.255049258010826e-13, -2.8232509502798152e-14, -2.6031646343175433e-15,
    1.0249960195009234e-15, 5.72841468125685e-17, -3.692875129327215e-17,
    -1.5725507296420274e-18,
])
_ERFCX_DEG = _ERFCX_C.size - 1
#: ln 2 split so that k·``_LN2_HI`` is exact for |k| < 2³¹ (its low 32 bits are zero), 1/ln 2, √2.
_LN2_HI, _LN2_LO = 0.6931467056274414, 4.7493250390316726e-07
_INV_LN2 = 1.4426950408889634
_SQRT2 = 1.4142135623730951
#: Above this t = |ln(E/a)| / (b√2), P(F) is taken as 0 (or 1): erfc(26.5) / 2 < 1e-307 (and 2^k of
#: exp(−t²) stays a normal number).
_T_MAX = 26.5
_MANTISSA = 0x000FFFFFFFFFFFFF
_ONE_BITS = 0x3FF0000000000000
_ROUND = 6755399441055744.0  # 1.5 · 2⁵²: (x + it) − it rounds x to an integer, |x| < 2⁵¹


@njit
def _p_fatality_many(e, a, b, out, work):
    """``out[i] = _p_fatality(e[i], a, b)`` for every i, to a relative error below 1e-12
    (the conditioning of Φ at ``ln E`` in the far tail; 1e-14 for P(F) ≥ 1e-6), in branch-free
    loops that LLVM vectorises instead of a libm ``log`` and ``erfc`` call per run.

    ``e``, ``out``: float arrays of one length n (not the same array); ``work``: float scratch
    of shape (3, ≥ n), C-contiguous.  Φ(u) = q or 1 − q with q = erfc(t)/2 = exp(−t²) erfcx(t)/2,
    t = |u|/√2: ln(E/a) from the exponent and mantissa of E/a (its bits, through an int64 view
    of ``work[0]``) and the series of 2 atanh(s), s = (m − 1)/(m + 1), m ∈ [√2/2, √2); erfcx by
    the Chebyshev series ``_ERFCX_C`` (Clenshaw); exp(−t²) with t² split exactly into
    t_hi² + (2 t_hi t_lo + t_lo²), reduced by k ln 2, a Taylor polynomial of degree 13 times 2^k
    (built in the bits).  Each step is its own loop: a short dependency chain per element lets
    the CPU overlap many elements.  E/a ≤ 0, subnormal or not finite: the scalar
    ``_p_fatality`` (E ≤ 0 gives 0).
    """
    n = e.size
    w0, w1, w2 = work[0], work[1], work[2]
    bits = w0.view(np.int64)
    for i in range(n):
        w0[i] = e[i] / a
    for i in range(n):  # exponent of E/a into w1, its mantissa (in [1, 2)) into w0
        bi = bits[i]
        w1[i] = float((bi >> 52) - 1023)
        bits[i] = (bi & _MANTISSA) | _ONE_BITS
    for i in range(n):  # u = ln(E/a) / b into out (NaN: not a positive normal number), t, y
        m = w0[i]
        k = w1[i]
        ok = (k > -1023.0) & (k < 1024.0)
        big = m > _SQRT2
        m = 0.5 * m if big else m
        k = k + 1.0 if big else k
        f = m - 1.0
        s = f / (2.0 + f)
        z = s * s
        z2 = z * z
        z4 = z2 * z2
        # 1/3 + z/5 + ... + z^10/23 by Estrin's scheme (short dependency chain)
        p01 = 1.0 / 3.0 + z * (1.0 / 5.0)
        p23 = 1.0 / 7.0 + z * (1.0 / 9.0)
        p45 = 1.0 / 11.0 + z * (1.0 / 13.0)
        p67 = 1.0 / 15.0 + z * (1.0 / 17.0)
        p89 = 1.0 / 19.0 + z * (1.0 / 21.0)
        p = (p01 + z2 * p23) + z4 * ((p45 + z2 * p67) + z4 * (p89 + z2 * (1.0 / 23.0)))
        lnm = 2.0 * s + 2.0 * s * (z * p)
        u = (k * _LN2_HI + (lnm + k * _LN2_LO)) / b
        out[i] = u if ok else np.nan
        t = min(abs(u) * _INV_SQRT2, _T_MAX)
        w1[i] = t
        w2[i] = (t - _ERFCX_K) / (t + _ERFCX_K)
    for i in range(n):  # erfcx(t), Clenshaw's recurrence in y
        y = w2[i]
        y2 = 2.0 * y
        b1 = 0.0
        b2 = 0.0
        for j in range(_ERFCX_DEG, 0, -1):
            b1, b2 = y2 * b1 + (_ERFCX_C[j] - b2), b1
        w2[i] = y * b1 + (_ERFCX_C[0] - b2)
    for i in range(n):  # exp(−t²) = 2^k e^r: e^r into w1, the bits of 2^k into w0
        t = w1[i]
        c = 134217729.0 * t  # Dekker's split: t = th + tl, th with 26 significant bits
        th = c - (c - t)
        tl = t - th
        x = -(th * th)
        dx = -(2.0 * th * tl + tl * tl)
        kf = (x * _INV_LN2 + _ROUND) - _ROUND
        r = (x - kf * _LN2_HI) - kf * _LN2_LO + dx
        r2 = r * r
        r4 = r2 * r2
        r8 = r4 * r4
        # Σ r^j / j!, j = 0..13, by Estrin's scheme
        q01 = 1.0 + r
        q23 = 0.5 + r * (1.0 / 6.0)
        q45 = 1.0 / 24.0 + r * (1.0 / 120.0)
        q67 = 1.0 / 720.0 + r * (1.0 / 5040.0)
        q89 = 1.0 / 40320.0 + r * (1.0 / 362880.0)
        qab = 1.0 / 3628800.0 + r * (1.0 / 39916800.0)
        qcd = 1.0 / 479001600.0 + r * (1.0 / 6227020800.0)
        w1[i] = ((q01 + r2 * q23) + r4 * (q45 + r2 * q67)) + r8 * ((q89 + r2 * qab) + r4 * qcd)
        bits[i] = (np.int64(kf) + 1023) << 52
    for i in range(n):  # q = erfc(t)/2; Φ(u) = q below the mid-point, 1 − q above
        u = out[i]
        q = 0.5 * w1[i] * w0[i] * w2[i]
        q = 0.0 if abs(u) * _INV_SQRT2 >= _T_MAX else q
        v = q if u < 0.0 else 1.0 - q
        out[i] = v if u == u else u
    for i in range(n):
        if out[i] != out[i]:
            out[i] = _p_fatality(e[i], a, b)


@njit
def _p_fatality_array(e, a, b, out):
    for i in range(e.size):
        out[i] = _p_fatality(e[i], a, b)


def p_fatality(energy_j, a_j: float = 101.6, b: float = 0.538):
    """Probability of fatality for impact energies ``energy_j`` (J, ≥ 0).

    A scalar gives a ``float``; an array gives an array of the same shape.
    Raises ``ValueError`` for a non-positive or non-finite ``a_j`` or ``b``, and for
    negative or NaN energies.
    """
    if not (np.isfinite(a_j) and a_j > 0.0):
        raise ValueError(f"a_j (energy at P=1/2) must be a finite number > 0 J, got {a_j!r}")
    if not (np.isfinite(b) and b > 0.0):
        raise ValueError(f"b (spread of ln E) must be a finite number > 0, got {b!r}")
    e = np.asarray(energy_j, dtype=np.float64)
    if np.isnan(e).any() or (e < 0.0).any():
        raise ValueError("impact energy must be >= 0 J (and not NaN)")
    out = np.empty(e.size)
    _p_fatality_array(np.ascontiguousarray(e).ravel(), float(a_j), float(b), out)
    if e.ndim == 0:
        return float(out[0])
    return out.reshape(e.shape)
