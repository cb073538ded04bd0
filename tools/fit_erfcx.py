#!/usr/bin/env python
"""Chebyshev coefficients of erfcx(t) = exp(t²) erfc(t) for ``uastpr.physics.fatality`` (prints them).

    pip install mpmath && python tools/fit_erfcx.py [K=4] [degree=24]

erfcx on t ≥ 0 is written as Σ_n c_n T_n(y) in y = (t − K)/(t + K) ∈ [−1, 1) (Schonfelder's
change of variable, which makes the function smooth up to t = ∞).  The coefficients are those
of the Chebyshev interpolant at 80 points, computed in 40-digit arithmetic (mpmath) and
rounded to doubles; the script also prints the largest relative error of the truncated series
(evaluated in doubles by Clenshaw's recurrence, as the kernel does) on 0 ≤ t ≤ 30.
"""

from __future__ import annotations

import sys

import numpy as np


def coefficients(K: float, degree: int, nodes: int = 80) -> list[float]:
    import mpmath as mp

    mp.mp.dps = 40
    Km = mp.mpf(K)
    ys = [mp.cos(mp.pi * (j + mp.mpf(1) / 2) / nodes) for j in range(nodes)]
    fs = [mp.exp(t * t) * mp.erfc(t) for t in (Km * (1 + y) / (1 - y) for y in ys)]
    c = [2 * sum(f * mp.cos(mp.pi * n * (j + mp.mpf(1) / 2) / nodes) for j, f in enumerate(fs)) / nodes
         for n in range(degree + 1)]
    c[0] /= 2
    return [float(x) for x in c]


def clenshaw(c, y):
    """Σ c_n T_n(y) by Clenshaw's recurrence, in the order of operations of
    ``fatality._p_fatality_many``."""
    y2 = 2.0 * y
    b1 = b2 = 0.0
    for cn in c[:0:-1]:
        b1, b2 = y2 * b1 + (cn - b2), b1
    return y * b1 + (c[0] - b2)


def main(K: float = 4.0, degree: int = 24) -> None:
    import mpmath as mp

    c = coefficients(K, degree)
    ts = np.concatenate([np.linspace(0.0, 5.0, 3001), np.linspace(5.0, 30.0, 2001)[1:]])
    err = max(abs(clenshaw(c, (t - K) / (t + K)) / float(mp.exp(mp.mpf(t) ** 2) * mp.erfc(mp.mpf(t))) - 1.0)
              for t in ts)
    print(f"K = {K}, degree {degree}: max relative error {err:.2e} on 0 <= t <= 30")
    print("_ERFCX_C = np.array([")
    for i in range(0, len(c), 3):
        print("    " + " ".join(f"{x!r}," for x in c[i:i + 3]))
    print("])")


if __name__ == "__main__":
    main(*(float(a) if i == 0 else int(a) for i, a in enumerate(sys.argv[1:3])))
