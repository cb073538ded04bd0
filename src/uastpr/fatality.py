"""Probability of fatality of a person hit by the falling UA (RCC / Feinstein model).

``P(F | E) = Φ((ln E − ln a) / b)`` with Φ the standard normal CDF, impact kinetic energy
``E`` in joules, mid-point energy ``a`` (P = 1/2 at E = a) and log-scale spread ``b``
(Blom et al. 2021 §6.1; He et al. 2022 eq. 13).  Defaults are Feinstein's fit,
a = 101.6 J and b = 0.538; He et al. quote a = 103 J in their text, so ``a`` is a parameter.
P = 0 at E = 0 (the limit of the formula).
"""

from __future__ import annotations

import math

import numpy as np

from ._numba import njit

_INV_SQRT2 = 1.0 / math.sqrt(2.0)


@njit
def _p_fatality(e, a, b):
    """P(F|E) for energy ``e`` (J), mid-point ``a`` (J) and spread ``b``; no checks.

    ``Φ(u) = erfc(−u/√2)/2`` keeps full relative precision in the lower tail.
    """
    if e <= 0.0:
        return 0.0
    return 0.5 * math.erfc(-math.log(e / a) / b * _INV_SQRT2)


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
