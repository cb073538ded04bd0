"""Counter-based random numbers keyed by (seed, flight, run, draw).

Every random number of the simulation is a pure function of its key, so results do not
depend on chunk size, job order or thread count (STYLE.md).  The generator is the
SplitMix64 output function (Steele, Lea & Flood 2014; Stafford's "Mix13" finaliser)
applied to a key built by hashing the components one after another.  SplitMix64
passes BigCrush; it is used here as a keyed hash, which is how counter-based generators
(Salmon et al. 2011) work.

Kernels call :func:`run_key` once per (seed, flight, run) and then :func:`uniform` /
:func:`normal` with draw indices 0, 1, 2, … .  The draw indices a kernel uses are part of
its documented contract; changing them changes every result.
"""

from __future__ import annotations

import math

import numpy as np

from ._numba import njit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_TWO_M53 = 1.0 / 9007199254740992.0  # 2**-53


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
def run_key(seed, flight, run):
    """Key of one crash run: hash of (seed, flight id, run index)."""
    return hash2(hash2(np.uint64(seed), np.uint64(flight)), np.uint64(run))


@njit
def uniform(key, draw):
    """Uniform on the open interval (0, 1) for draw index ``draw`` of ``key``."""
    z = mix64(np.uint64(key) + (np.uint64(draw) + np.uint64(1)) * _GOLDEN)
    return (float(z >> _S11) + 0.5) * _TWO_M53


@njit
def normal_pair(key, draw):
    """Two independent standard normals from draws ``draw`` and ``draw + 1`` (Box-Muller)."""
    u1 = uniform(key, draw)
    u2 = uniform(key, draw + 1)
    r = math.sqrt(-2.0 * math.log(u1))
    t = 2.0 * math.pi * u2
    return r * math.cos(t), r * math.sin(t)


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
