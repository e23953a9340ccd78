"""Quantiles with failed runs counted as infinite errors, checked by hand-made order statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc.campaign.summary import quantile_with_failures


def _by_hand(values, q):
    """Linear interpolation between order statistics (numpy's default), inf-aware."""
    v = sorted(values)
    pos = q * (len(v) - 1)
    lo, frac = int(math.floor(pos)), pos - math.floor(pos)
    if frac == 0:
        return v[lo]
    a, b = v[lo], v[lo + 1]
    return math.inf if math.isinf(b) else a + frac * (b - a)


@pytest.mark.parametrize(("n_ok", "n_fail", "q"), [
    (10, 0, 0.9), (10, 1, 0.9), (9, 1, 0.9), (90, 10, 0.9), (89, 11, 0.9), (5, 5, 0.5),
    (99, 1, 0.99), (0, 3, 0.5), (7, 0, 0.5),
])
def test_failures_count_as_infinite(n_ok, n_fail, q):
    rng = np.random.default_rng(n_ok * 100 + n_fail)
    good = rng.uniform(1.0, 50.0, n_ok)
    values = np.concatenate([good, rng.uniform(0.0, 1.0, n_fail)])   # a failed run's own value
    ok = np.concatenate([np.ones(n_ok, bool), np.zeros(n_fail, bool)])
    expect = _by_hand(list(good) + [math.inf] * n_fail, q)
    got = quantile_with_failures(values, ok, q)
    if math.isinf(expect):
        assert math.isinf(got)
    else:
        assert got == pytest.approx(expect, rel=1e-12)


def test_ten_finite_and_one_failed_has_a_finite_p90():
    # position 0.9 * 10 = 9 exactly: the 10th value, untouched by the failure
    vals = np.arange(1.0, 12.0)
    ok = np.arange(11) < 10
    assert quantile_with_failures(vals, ok, 0.9) == 10.0
    assert math.isinf(quantile_with_failures(vals, ok, 0.95))


def test_a_successful_run_without_the_metric_is_left_out():
    vals = np.array([1.0, np.nan, 3.0])
    ok = np.ones(3, bool)
    assert quantile_with_failures(vals, ok, 0.5) == 2.0
    assert math.isnan(quantile_with_failures(np.array([np.nan]), np.ones(1, bool), 0.5))
