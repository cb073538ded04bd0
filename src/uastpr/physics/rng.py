"""Counter-based random numbers keyed by (seed, flight, run, draw).

Every random number of the simulation is a pure function of its key, so results do not
depend on chunk size, job order or thread count.  The generator is the
SplitMix64 output function (Steele, Lea & Flood 2014; Stafford's "Mix13" finaliser)
applied to a key built by hashing the components one after another.  SplitMix64
passes BigCrush; it is used here as a keyed hash, which is how counter-based generators
(Salmon et al. 2011) work.

Kernels call :func:`run_key` once per (seed, flight, run) and then :func:`uniform` /
:func:`normal` (inverse-CDF normals) with draw indices 0, 1, 2, … .  The draw indices a kernel uses are part of
its documented contract; changing them changes every result.
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import njit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_TWO_M53 = 1.0 / 9007199254740992.0  # 2**-53
#: The largest double below 1: the top 53-bit value, (2^53 − 1 + ½)·2^-53, rounds to 1.0 in
#: double precision, so it is taken to this value instead (every other value is unchanged).
_BELOW_ONE = 1.0 - _TWO_M53


@njit
def mix64(z):
    """SplitMix64 finaliser: a bijective avalanche mix of a uint64."""
    z = np.uint64(z)
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit
def hash2(a, b):
    """Hash of an ordered pair of uint64 (used to chain key components)."""
    return mix64(mix64(np.uint64(a) + _GOLDEN) ^ (np.uint64(b) * _GOLDEN + _GOLDEN))


@njit
def flight_key(seed, flight):
    """The part of :func:`run_key` that is the same for every run of a flight:
    ``run_key(seed, flight, run) = hash2(flight_key(seed, flight), run)``."""
    return hash2(np.uint64(seed), np.uint64(flight))


@njit
def run_key(seed, flight, run):
    """Key of one crash run: hash of (seed, flight id, run index)."""
    return hash2(flight_key(seed, flight), np.uint64(run))


@njit
def uniform(key, draw):
    """Uniform on the open interval (0, 1) for draw index ``draw`` of ``key``: the top 53 bits
    of the mixed counter, centred in their cell, ``(⌊z/2^11⌋ + ½)·2^-53``; at most
    ``1 − 2^-53`` (the top cell would round to 1.0, an infinite normal deviate)."""
    z = mix64(np.uint64(key) + (np.uint64(draw) + np.uint64(1)) * _GOLDEN)
    return min((float(z >> _S11) + 0.5) * _TWO_M53, _BELOW_ONE)


# Acklam's rational approximation of the inverse normal CDF (relative error < 1.2e-9).
_A = (-3.969683028665376e01, 2.209460984245205e02, -2.759285104469687e02, 1.383577518672690e02,
      -3.066479806614716e01, 2.506628277459239e00)
_B = (-5.447609879822406e01, 1.615858368580409e02, -1.556989798598866e02, 6.680131188771972e01,
      -1.328068155288572e01)
_C = (-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e00, -2.549732539343734e00,
      4.374664141464968e00, 2.938163982698783e00)
_D = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)
_P_LOW = 0.02425


@njit
def ndtri(p):
    """Standard normal quantile of p in (0, 1) (Acklam 2003; |relative error| < 1.2e-9).

    The central 95 % needs no transcendental function, which makes normal draws about
    three times cheaper than Box-Muller in the crash kernel.
    """
    if is_tail(p):
        return ndtri_tail(p)
    return ndtri_central(p)


@njit
def is_tail(p):
    """Whether :func:`ndtri` takes ``p`` from its tail formula (p < 0.02425 or p > 0.97575)."""
    return p < _P_LOW or p > 1.0 - _P_LOW


@njit
def ndtri_central(p):
    """:func:`ndtri`'s central formula (a rational function of p − ½; no branch, so a loop of
    it vectorises); its value is :func:`ndtri`'s wherever :func:`is_tail` is false."""
    q = p - 0.5
    r = q * q
    return ((((((_A[0] * r + _A[1]) * r + _A[2]) * r + _A[3]) * r + _A[4]) * r + _A[5]) * q
            / (((((_B[0] * r + _B[1]) * r + _B[2]) * r + _B[3]) * r + _B[4]) * r + 1.0))


@njit
def ndtri_tail(p):
    """:func:`ndtri`'s tail formula, by symmetry ``x(1 − p) = −x(p)``; its value wherever
    :func:`is_tail` is true."""
    q = math.sqrt(-2.0 * math.log(min(p, 1.0 - p)))
    x = ((((((_C[0] * q + _C[1]) * q + _C[2]) * q + _C[3]) * q + _C[4]) * q + _C[5])
         / ((((_D[0] * q + _D[1]) * q + _D[2]) * q + _D[3]) * q + 1.0))
    return x if p < _P_LOW else -x


@njit
def ndtri_of(p, central):
    """:func:`ndtri` of ``p`` given ``central = ndtri_central(p)`` (computed in a loop that
    vectorises): the tail formula where :func:`is_tail`, else ``central``."""
    return ndtri_tail(p) if is_tail(p) else central


@njit
def normal(key, draw):
    """A standard normal for draw index ``draw`` of ``key`` (inverse CDF of :func:`uniform`)."""
    return ndtri(uniform(key, draw))


@njit
def normal_pair(key, draw):
    """Two independent standard normals from draws ``draw`` and ``draw + 1``."""
    return normal(key, draw), normal(key, draw + 1)


@njit
def _uniform_array(seed, ids, stream):
    out = np.empty(ids.size)
    for i in range(ids.size):
        out[i] = uniform(hash2(np.uint64(seed), np.uint64(ids[i])), stream)
    return out


def uniforms_for(seed: int, ids: np.ndarray, stream: int) -> np.ndarray:
    """One uniform per id for (seed, id, stream): vectorised, for demand sampling and tests."""
    ids = np.ascontiguousarray(ids, dtype=np.uint64)
    return _uniform_array(np.uint64(seed), ids, np.uint64(stream))
