"""The eq. (5) gain law g(e) and the NLPD."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc.control.nlpd import nl_gain, nlpd


def literal_eq5(e, k1, k2, mu, alpha):
    """Eq. (5) exactly as printed, valid for e != 0."""
    p = 1.0 / (1.0 + math.exp(mu * e * e))
    base = e * abs(e) ** (alpha - 1)
    return (k1 * base * (1 + math.exp(mu * e * e)) + k2 * base) * p


@pytest.mark.parametrize("e", [-3.0, -0.7, -0.01, 0.02, 0.5, 2.5])
@pytest.mark.parametrize("alpha", [0.958, 1.0, 1.2])
def test_simplified_law_equals_printed_eq5(e, alpha):
    k1, k2, mu = 32.48, 11.436, 0.281
    assert nl_gain(e, k1, k2, mu, alpha) == pytest.approx(literal_eq5(e, k1, k2, mu, alpha),
                                                          rel=1e-12)


def test_gain_stays_in_its_sector_for_alpha_one():
    k1, k2, mu = 5.639, 0.076 * 50, 0.9
    e = np.concatenate([-np.logspace(-6, 2, 200), np.logspace(-6, 2, 200)])
    ratio = np.array([nl_gain(x, k1, k2, mu, 1.0) / x for x in e])
    assert np.all(ratio >= k1 - 1e-12)
    assert np.all(ratio <= k1 + k2 / 2 + 1e-12)
    # the ends of the sector are reached: k1 + k2/2 near 0, k1 for large errors
    assert nl_gain(1e-6, k1, k2, mu, 1.0) / 1e-6 == pytest.approx(k1 + k2 / 2, rel=1e-9)
    assert nl_gain(100.0, k1, k2, mu, 1.0) / 100.0 == pytest.approx(k1, rel=1e-12)


@pytest.mark.parametrize("alpha", [0.3, 0.941, 0.999])
def test_finite_and_zero_at_zero_for_alpha_below_one(alpha):
    assert nl_gain(0.0, 1.0, 2.0, 0.5, alpha) == 0.0
    assert nl_gain(-0.0, 1.0, 2.0, 0.5, alpha) == 0.0
    for e in (1e-300, -1e-300, 5e-324):
        v = nl_gain(e, 1.0, 2.0, 0.5, alpha)
        assert math.isfinite(v)
        assert abs(v) < 1e-50
    # continuous at 0: |g(e)| <= (k1 + k2/2) |e|^alpha
    for e in (1e-8, -1e-8):
        assert abs(nl_gain(e, 1.0, 2.0, 0.5, alpha)) <= 2.0 * abs(e) ** alpha + 1e-300


def test_no_overflow_for_huge_arguments():
    with np.errstate(all="raise"):
        v = nl_gain(1e150, 2.0, 5.0, 0.5, 1.0)  # exp(mu e^2) would overflow
    assert v == pytest.approx(2.0 * 1e150)
    assert nl_gain(-40.0, 2.0, 5.0, 1.0, 1.0) == pytest.approx(-80.0)


def test_odd_symmetry_and_nlpd_sum():
    args = (3.0, 1.5, 0.4, 0.97)
    for e in (0.1, 1.3, 7.0):
        assert nl_gain(-e, *args) == -nl_gain(e, *args)
    e, ed = 0.3, -1.2
    u = nlpd(e, ed, 32.48, 11.436, 9.075, 0.141, 0.281, 0.423, 0.968, 0.958)
    ref = literal_eq5(e, 32.48, 11.436, 0.281, 0.968) + literal_eq5(ed, 9.075, 0.141, 0.423, 0.958)
    assert u == pytest.approx(ref, rel=1e-12)
