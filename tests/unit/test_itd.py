"""Tracking differentiator, eq. (3): error form tracks, literal form settles off target."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from iadrc.control.itd import itd_substeps, run_itd
from iadrc.vocab import ITD_ERROR, ITD_LITERAL

# Table 2
R, ALPHA, BETA, GAMMA = 26.50, 0.978, 2.793, 16.772
T = 0.01


def continuous_itd(r_of_t, t_end, R=R, alpha=ALPHA, beta=BETA, gamma=GAMMA, literal=False):
    """Eq. (3) integrated by scipy (independent of the project's RK4)."""

    def rhs(t, s):
        r = r_of_t(t)
        m = beta * s[0] - (1 - alpha) * r if literal else beta * (s[0] - r)
        a = m / gamma
        th = (math.exp(a) - math.exp(-a)) / (math.exp(a) + math.exp(-a))  # as printed
        return [s[1], -R**2 * th - R * s[1]]

    return rhs, t_end


def test_error_form_matches_scipy_on_a_step():
    K = 300
    r = np.ones(K)  # held reference 1 from t = 0
    out = run_itd(r, T, R, ALPHA, BETA, GAMMA, ITD_ERROR)
    rhs, _ = continuous_itd(lambda t: 1.0, K * T)
    t_eval = np.arange(K) * T
    sol = solve_ivp(rhs, (0, K * T), [0.0, 0.0], t_eval=t_eval, rtol=1e-10, atol=1e-12,
                    method="DOP853")
    # RK4 at h |lambda| <= 0.5: a few 1e-6 on r1 (unit step), 1e-4 on r2 (peak ~3.5 /s)
    np.testing.assert_allclose(out[:, 0], sol.y[0], atol=1e-5)
    np.testing.assert_allclose(out[:, 1], sol.y[1], atol=2e-4)


def test_error_form_follows_a_step_without_overshoot():
    K = 400
    out = run_itd(np.full(K, 2.0), T, R, ALPHA, BETA, GAMMA, ITD_ERROR)
    r1 = out[:, 0]
    assert abs(r1[-1] - 2.0) < 1e-3
    assert r1.max() <= 2.0 + 1e-9
    t98 = np.argmax(r1 >= 0.98 * 2.0) * T
    # docs/readings.md#itd-error-form: 98 % in about 0.76 s (linearised zeta = 1.22)
    assert 0.5 < t98 < 1.0


@pytest.mark.parametrize("v", [0.5, 2.0])
def test_error_form_follows_a_ramp_and_r2_is_its_derivative(v):
    K = 600
    t = np.arange(K) * T
    out = run_itd(v * t, T, R, ALPHA, BETA, GAMMA, ITD_ERROR)
    # steady state of eq. (3) on r = v t: r2 = v, R^2 tanh(beta e/gamma) = -R v
    # => lag r - r1 = (gamma/beta) atanh(v/R); the held (staircase) reference adds v T/2
    lag = GAMMA / BETA * math.atanh(v / R) + v * T / 2
    tail = slice(K - 100, K)
    np.testing.assert_allclose(out[tail, 1], v, rtol=2e-3)
    np.testing.assert_allclose(v * t[tail] - out[tail, 0], lag, rtol=1e-2)


def test_r2_approximates_the_derivative_of_a_smooth_reference():
    K = 1500
    t = np.arange(K) * T
    w, a = 1.0, 0.05  # small amplitude: tanh(m/gamma) ~ m/gamma, the ITD is linear
    out = run_itd(a * np.sin(w * t), T, R, ALPHA, BETA, GAMMA, ITD_ERROR)
    # linearised ITD: r1/r = wn^2/(s^2 + R s + wn^2), wn^2 = R^2 beta/gamma; r2 = s r1
    wn2 = R**2 * BETA / GAMMA
    H = wn2 / (wn2 - w**2 + 1j * R * w)
    # the held reference lags the sampled sine by T/2 on average
    expected = a * w * abs(H) * np.cos(w * (t - T / 2) + np.angle(H))
    tail = slice(500, K)
    np.testing.assert_allclose(out[tail, 1], expected[tail], atol=2e-3 * a * w)
    # and r2 is close to the true derivative a w cos(w t) up to the filter lag
    assert np.max(np.abs(out[tail, 1] - a * w * np.cos(w * t[tail]))) < 0.25 * a * w


def test_literal_form_settles_at_one_minus_alpha_over_beta():
    K = 1000
    r = 3.0
    out = run_itd(np.full(K, r), T, R, ALPHA, BETA, GAMMA, ITD_LITERAL)
    expected = (1 - ALPHA) / BETA * r  # 0.0079 r with Table 2
    assert abs(out[-1, 0] - expected) < 1e-6
    assert abs(out[-1, 1]) < 1e-6
    assert expected < 0.01 * r  # it does not follow the reference


def test_substeps_keep_a_stiff_itd_stable_and_accurate():
    Rs = 2000.0  # T |lambda| = 20 >> RK4's limit without sub-steps
    assert itd_substeps(T, Rs, BETA, GAMMA) >= 40
    K, a = 50, 0.01  # small step: tanh(m/gamma) = m/gamma to 1e-6, the ITD is linear
    out = run_itd(np.full(K, a), T, Rs, ALPHA, BETA, GAMMA, ITD_ERROR)
    A = np.array([[0.0, 1.0], [-Rs**2 * BETA / GAMMA, -Rs]])
    x0 = np.array([-a, 0.0])  # error coordinates (r1 - r, r2)
    exact = np.array([expm(A * k * T) @ x0 for k in range(K)])
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out[:, 0] - a, exact[:, 0], atol=1e-5 * a)


@pytest.mark.parametrize("v", [0.1, 0.5, 2.0])
def test_rate_feedforward_removes_the_ramp_lag(v):
    """With the reference's rate fed forward, r1 = r and r2 = v on a ramp (issue 11 item 2).

    Closed form: r1 = v t, r2 = v solves r2' = -R^2 tanh(beta (r1 - r)/gamma) - R (r2 - v)
    with r extrapolated over the period, so the steady-state lag is 0 (against the
    (gamma/beta) atanh(v/R) + v T/2 of the plain ITD above).
    """
    K = 600
    t = np.arange(K) * T
    plain = run_itd(v * t, T, R, ALPHA, BETA, GAMMA, ITD_ERROR)
    ff = run_itd(v * t, T, R, ALPHA, BETA, GAMMA, ITD_ERROR, v=np.full(K, v))
    tail = slice(K - 100, K)
    np.testing.assert_allclose(v * t[tail] - ff[tail, 0], 0.0, atol=1e-9 * max(v, 1.0))
    np.testing.assert_allclose(ff[tail, 1], v, rtol=1e-9)
    lag = GAMMA / BETA * math.atanh(v / R) + v * T / 2
    np.testing.assert_allclose(v * t[tail] - plain[tail, 0], lag, rtol=1e-2)


def test_rate_feedforward_of_zero_is_the_plain_itd_bit_for_bit():
    K = 300
    r = np.where(np.arange(K) < 50, 0.0, 1.5)
    a = run_itd(r, T, R, ALPHA, BETA, GAMMA, ITD_ERROR)
    b = run_itd(r, T, R, ALPHA, BETA, GAMMA, ITD_ERROR, v=np.zeros(K))
    assert a.tobytes() == b.tobytes()
