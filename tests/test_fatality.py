"""RCC / Feinstein fatality model: closed-form values, limits, shapes, validation."""

import math

import numpy as np
import pytest
from scipy.stats import norm

from uastpr.physics.fatality import _ERFCX_C, _ERFCX_K, _p_fatality, _p_fatality_many, p_fatality


def test_half_at_a():
    assert p_fatality(101.6) == pytest.approx(0.5, abs=1e-15)
    assert p_fatality(103.0, a_j=103.0, b=0.5) == pytest.approx(0.5, abs=1e-15)


def test_equals_normal_cdf_of_log_energy():
    e = np.geomspace(1e-3, 1e6, 500)
    for a, b in ((101.6, 0.538), (79.0, 0.491), (110.0, 0.541)):
        np.testing.assert_allclose(p_fatality(e, a, b), norm.cdf((np.log(e) - math.log(a)) / b),
                                   rtol=1e-12, atol=1e-300)


def test_monotone_and_limits():
    e = np.linspace(0.0, 5000.0, 10001)
    p = p_fatality(e)
    assert p[0] == 0.0
    assert np.all(np.diff(p) >= 0.0)
    assert p_fatality(1e-9) < 1e-100
    assert p_fatality(1e7) == 1.0
    assert 0.0 <= p.min() and p.max() <= 1.0


def test_scalar_and_array_agree():
    e = np.array([[0.0, 10.0], [101.6, 926.0]])
    p = p_fatality(e)
    assert p.shape == e.shape
    assert isinstance(p_fatality(926.0), float)
    for idx in np.ndindex(e.shape):
        assert p[idx] == p_fatality(float(e[idx])) == _p_fatality(float(e[idx]), 101.6, 0.538)


def test_he_table6_energies_are_almost_surely_fatal():
    # He et al. 2022 §4.3.3: even the smallest impact energy in Table 6 (926 J) is nearly fatal
    assert p_fatality(926.0, a_j=103.0) > 0.99


@pytest.mark.parametrize("kwargs", [dict(a_j=0.0), dict(a_j=-1.0), dict(b=0.0), dict(b=float("nan")),
                                    dict(a_j=float("inf"))])
def test_rejects_bad_parameters(kwargs):
    with pytest.raises(ValueError, match="must be a finite number > 0"):
        p_fatality(100.0, **kwargs)


@pytest.mark.parametrize("energy", [-1.0, [10.0, -0.1], float("nan")])
def test_rejects_bad_energy(energy):
    with pytest.raises(ValueError, match="impact energy must be >= 0 J"):
        p_fatality(energy)


def _many(e, a=101.6, b=0.538):
    e = np.ascontiguousarray(e, dtype=np.float64)
    out = np.empty_like(e)
    _p_fatality_many(e, a, b, out, np.empty((3, e.size)))
    return out


def test_vectorised_matches_the_libm_formula():
    """The crash kernel's P(F) (own log, erfcx, exp in SIMD loops) against the scalar libm formula:
    relative error < 1e-14 where P(F) >= 1e-6, < 1e-12 down to 1e-300 (the far tail's
    conditioning: an ulp of ln E moves P(F) by |u|² ulp), absolute < 1e-15 everywhere."""
    rng = np.random.default_rng(3)
    e = np.exp(rng.uniform(math.log(1e-3), math.log(1e6), 100_000))
    for a, b in ((101.6, 0.538), (79.0, 0.491), (110.0, 0.3)):
        got, ref = _many(e, a, b), np.array([_p_fatality(x, a, b) for x in e])
        big = ref >= 1e-6
        assert np.max(np.abs(got[big] / ref[big] - 1.0)) < 1e-14
        tail = (ref < 1e-6) & (ref > 1e-300)
        assert tail.sum() > 1000
        assert np.max(np.abs(got[tail] / ref[tail] - 1.0)) < 1e-12
        assert np.max(np.abs(got - ref)) < 1e-15


def test_vectorised_special_values():
    """Zero, subnormal, huge and infinite energies take the scalar formula's values; the
    mid-point gives 1/2 and far beyond the tails 0 and 1."""
    e = np.array([0.0, 5e-324, 1e-310, 1e-300, 101.6, 1e-100, 1e300, np.inf, 1e308])
    np.testing.assert_array_equal(_many(e), [_p_fatality(x, 101.6, 0.538) for x in e])
    assert _many(np.array([101.6]))[0] == 0.5


def test_erfcx_series_against_scipy():
    """The Chebyshev series of erfcx (tools/fit_erfcx.py) on 0 <= t <= 30 against SciPy's."""
    from scipy.special import erfcx

    t = np.linspace(0.0, 30.0, 20001)
    y = (t - _ERFCX_K) / (t + _ERFCX_K)
    got = np.polynomial.chebyshev.chebval(y, _ERFCX_C)
    np.testing.assert_allclose(got, erfcx(t), rtol=1e-14)
