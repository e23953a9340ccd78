"""Risk measures of per-draw OPIs, against independent references.

CVaR is checked against the Rockafellar-Uryasev minimisation solved
numerically by scipy (``min_c c + E[(X - c)+] / (1 - alpha)``) and against the
mean of the worst draws when the tail holds a whole number of them.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from iadrc.errors import ConfigError
from iadrc.tune.risk import RiskMeasure, risk_of


def _ru(x: np.ndarray, alpha: float) -> float:
    """CVaR by the Rockafellar-Uryasev program, minimised by scipy over c."""
    f = lambda c: c + np.maximum(x - c, 0.0).mean() / (1.0 - alpha)  # noqa: E731
    res = minimize_scalar(f, bounds=(x.min() - 1.0, x.max() + 1.0), method="bounded",
                          options={"xatol": 1e-12})
    # the program is piecewise linear: its minimum is also reached at a sample
    return float(min(res.fun, min(f(c) for c in x)))


@pytest.mark.parametrize("alpha", [0.5, 0.8, 0.9, 0.95, 0.37])
@pytest.mark.parametrize("d", [7, 20, 33])
def test_cvar_is_the_rockafellar_uryasev_minimum(alpha, d):
    rng = np.random.default_rng(d)
    x = rng.lognormal(0.0, 1.0, size=(3, d))
    got = risk_of(x, RiskMeasure("cvar", alpha))
    want = [_ru(row, alpha) for row in x]
    assert np.allclose(got, want, rtol=1e-9, atol=0)


@pytest.mark.parametrize(("d", "alpha", "k"), [(20, 0.9, 2), (32, 0.75, 8), (10, 0.5, 5)])
def test_cvar_of_a_whole_tail_is_the_mean_of_the_worst_draws(d, alpha, k):
    x = np.random.default_rng(1).normal(size=d)
    assert risk_of(x[None], RiskMeasure("cvar", alpha))[0] == pytest.approx(
        np.sort(x)[-k:].mean(), rel=1e-12)


def test_mean_and_worst_and_their_order():
    x = np.array([[1.0, 2.0, 9.0, 4.0], [3.0, 3.0, 3.0, 3.0]])
    assert risk_of(x, RiskMeasure("mean")).tolist() == [4.0, 3.0]
    assert risk_of(x, RiskMeasure("worst")).tolist() == [9.0, 3.0]
    c = risk_of(x, RiskMeasure("cvar", 0.5))
    assert c.tolist() == [6.5, 3.0]          # the mean of the worst two
    # mean <= CVaR <= worst for any sample
    y = np.random.default_rng(3).exponential(size=(50, 17))
    m, cv, w = (risk_of(y, RiskMeasure(k, 0.8)) for k in ("mean", "cvar", "worst"))
    assert np.all(m <= cv + 1e-12)
    assert np.all(cv <= w + 1e-12)


def test_a_failed_draw_weighs_by_its_share_in_the_mean():
    cap = 1.0e5
    ok = np.array([2.0, 4.0, 6.0, 8.0])
    for n_failed in range(5):
        x = ok.copy()
        x[:n_failed] = cap
        assert risk_of(x[None], RiskMeasure("mean"))[0] == pytest.approx(
            (n_failed * cap + ok[n_failed:].sum()) / 4)


@pytest.mark.parametrize(("kind", "alpha", "key"), [("var", 0.9, "risk"), ("cvar", 1.0, "alpha"),
                                                     ("cvar", 0.0, "alpha"),
                                                     ("cvar", True, "alpha"),
                                                     ("mean", float("nan"), "alpha")])
def test_bad_measures_are_refused_naming_the_field(kind, alpha, key):
    with pytest.raises(ConfigError, match=key):
        RiskMeasure(kind, alpha)


def test_labels():
    assert RiskMeasure("cvar", 0.9).label == "cvar0.9"
    assert RiskMeasure("worst").label == "worst"
