"""Slow, obviously correct references for the tests: the counter-based random numbers of
docs/model.md §7 in plain Python integers (SplitMix64 finaliser, pair hash, run keys, draws)."""

from __future__ import annotations

MASK = (1 << 64) - 1
PHI = 0x9E3779B97F4A7C15
#: ASCII "demand", the demand domain of docs/model.md §7.
DEMAND_DOMAIN = 0x64656D616E64


def mix64(z: int) -> int:
    """SplitMix64 finaliser (Steele, Lea & Flood 2014)."""
    z &= MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


def hash2(a: int, b: int) -> int:
    """mix64(mix64(a + φ) ⊕ (b φ + φ)) modulo 2⁶⁴."""
    return mix64(mix64(a + PHI) ^ ((b * PHI + PHI) & MASK))


def run_key(seed: int, flight: int, run: int) -> int:
    """Key of crash run ``run`` of flight ``flight``: hash2(hash2(seed, flight), run)."""
    return hash2(hash2(seed, flight), run)


def uniform(key: int, draw: int) -> float:
    """Draw ``draw`` of ``key``: (⌊mix64(key + (draw + 1) φ) / 2¹¹⌋ + ½) 2⁻⁵³."""
    return ((mix64(key + (draw + 1) * PHI) >> 11) + 0.5) * 2.0 ** -53


def demand_uniform(seed: int, flight: int, stream: int) -> float:
    """Demand draw ``stream`` of flight ``flight``: uniform(hash2(hash2(seed, DOMAIN), flight), stream)."""
    return uniform(hash2(hash2(seed, DEMAND_DOMAIN), flight), stream)


def _unxorshift(z: int, s: int) -> int:
    x = z
    for _ in range(64 // s + 1):
        x = z ^ (x >> s)
    return x & MASK


def unmix64(z: int) -> int:
    """The inverse of :func:`mix64` (a bijection of 64-bit integers)."""
    z = _unxorshift(z, 31)
    z = (z * pow(0x94D049BB133111EB, -1, 1 << 64)) & MASK
    z = _unxorshift(z, 27)
    z = (z * pow(0xBF58476D1CE4E5B9, -1, 1 << 64)) & MASK
    return _unxorshift(z, 30)
