"""The x-y loop's integral, feedforward and yaw on the circle in closed loop (issue 11, item 6).

Each steady error is compared with the closed form of the loop at rest:
with the derivative term and the acceleration at zero, the axis' output
g1(e) + g3(int e) (+ a_ref with the feedforward) must balance the
acceleration the reference or the wind asks for, g1 the eq. (5) law
[k1 + k2/(1 + exp(mu e^2))] |e|^alpha sign(e), written out below and solved
by bisection (not the package's kernel).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc import QuadrotorParams
from iadrc.control import build_controller, preset_with
from iadrc.events import Schedule
from iadrc.presets import load_preset
from iadrc.sim import simulate

T = 0.01
DEG = math.pi / 180.0
PLANT = QuadrotorParams()
#: The GA-tuned gains (the paper's IADRC gains do not hold the tilt limit in these cases).
BASE = "tuned"


def _g1_inverse(a: float, preset: str = "tuned", axis: str = "x") -> float:
    """The error e with g1(e) = a for the preset's position NLPID (bisection)."""
    u = getattr(load_preset(preset).position, axis)

    def g1(e):
        return (u.k11 + u.k12 / (1.0 + math.exp(u.mu1 * e * e))) * abs(e) ** u.alpha1 \
            * math.copysign(1.0, e)

    lo, hi = (0.0, 10.0) if a > 0 else (-10.0, 0.0)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g1(mid) < a:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _hover_refs(duration, alt=1.0):
    ref = np.zeros((int(round(duration / T)) + 1, 6))
    ref[:, 2] = alt
    return ref


#: 0.3 N and -0.2 N of wind along body x and y from 1 s
WIND = {"disturbance": [{"channel": "f_wx", "start": 1.0, "value": 0.3},
                        {"channel": "f_wy", "start": 1.0, "value": -0.2}]}


def _x0(alt=1.0):
    x0 = np.zeros(12)
    x0[2] = -alt
    return x0


@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_position_integral_removes_a_steady_winds_offset(kind):
    """0.3 N of wind along body x from 1 s: offset -F/(m kp) without integral, ~0 with it."""
    duration = 60.0
    wind = Schedule.from_dict(WIND)
    integral = preset_with(BASE, kind, {"x.k31": 0.5, "y.k31": 0.5})
    err = {}
    for label, pre in (("P", BASE), ("PI", integral)):
        res = simulate(build_controller(kind, pre, T=T, position_loop=True), duration=duration,
                       T=T, x0=_x0(), references=_hover_refs(duration), schedule=wind)
        assert res.status[0] == 0
        err[label] = -res.states[0, -1, :2]          # e = r - x with r = 0
        # steady: the last 5 s hold still to 1e-4 m
        tail = res.states[0, -500:, :2]
        assert np.ptp(tail, axis=0).max() < 1e-4
    # without the integral, g1(e) balances the wind's acceleration F/m (body ~ NED at
    # the tilt of 1.8 deg: cos = 0.9995)
    expect = [_g1_inverse(-0.3 / PLANT.m), _g1_inverse(0.2 / PLANT.m, axis="y")]
    np.testing.assert_allclose(err["P"], expect, rtol=0.01)
    assert abs(err["P"][0]) > 0.2                   # about 0.21 m
    np.testing.assert_allclose(err["PI"], 0.0, atol=1e-3)


def _moving_refs(duration):
    t = np.arange(int(round(duration / T)) + 1) * T
    ref = _hover_refs(duration)
    ref[:, 0] = 0.5 * t                    # a ramp, 0.5 m/s
    ref[:, 1] = 0.05 * t * t               # a parabola, 0.1 m/s^2 (2 m/s at 20 s)
    return ref


@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_feedforward_removes_the_ramp_and_parabola_errors(kind):
    """Ramp in x, parabola in y: steady errors 0 with the feedforward; g1(e) = a without."""
    duration = 20.0
    ff = preset_with(BASE, kind, {"position.feedforward": True})
    err = {}
    for label, pre in (("plain", BASE), ("ff", ff)):
        res = simulate(build_controller(kind, pre, T=T, position_loop=True), duration=duration,
                       T=T, x0=_x0(), references=_moving_refs(duration))
        assert res.status[0] == 0
        err[label] = res.refs[0, -1, :2] - res.states[0, -1, :2]
    # closed form of the steady state: a ramp needs no acceleration, so e = 0 (the plain
    # loop's derivative acts on de/dt, which is 0 when x follows at the ramp's speed; with
    # the feedforward v_ref - v = 0); the parabola needs a = 0.1 m/s^2: g1(e) = 0.1 without
    # the feedforward, a_ref = 0.1 supplies it with
    assert err["ff"][0] == pytest.approx(0.0, abs=1e-3)
    assert err["plain"][0] == pytest.approx(0.0, abs=1e-3)
    assert err["ff"][1] == pytest.approx(0.0, abs=2e-3)
    assert err["plain"][1] == pytest.approx(_g1_inverse(0.1, axis="y"), rel=0.03)
    assert err["plain"][1] > 0.06


@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_yaw_setpoint_across_180_turns_two_degrees(kind):
    """From 179 deg to a -179 deg setpoint: the short way (to 181 deg), not 358 deg back."""
    duration = 5.0
    ref = _hover_refs(duration)
    ref[:, 5] = -179.0 * DEG
    x0 = _x0()
    x0[8] = 179.0 * DEG
    psi = {}
    for yaw in ("plain", "shortest"):
        pre = preset_with(BASE, kind, {"options.yaw_error": yaw})
        res = simulate(build_controller(kind, pre, T=T), duration=duration, T=T, x0=x0,
                       references=ref)
        psi[yaw] = res.states[0, : res.n_valid[0], 8] / DEG
    assert psi["shortest"].min() > 178.9
    assert psi["shortest"].max() < 183.0      # the 2 deg step and its overshoot (up to 27 %)
    assert psi["shortest"][-1] == pytest.approx(181.0, abs=0.1)
    assert psi["plain"].min() < 90.0                   # the long way round


def test_itd_feedforward_removes_the_iadrcs_altitude_ramp_lag():
    """Altitude ramp 0.1 m/s (the helix's climb): the IADRC lags by the ITD's closed form
    (gamma/beta) atanh(v/R) + v T/2 without the rate feedforward, by ~0 with it."""
    duration, v = 20.0, 0.1
    t = np.arange(int(round(duration / T)) + 1) * T
    ref = _hover_refs(duration)
    ref[:, 2] = 1.0 + v * t
    z = load_preset(BASE).iadrc.z
    lag = z.gamma / z.beta * math.atanh(v / z.R) + v * T / 2
    err = {}
    for ff in ("none", "reference"):
        pre = preset_with(BASE, "iadrc", {"options.itd_feedforward": ff})
        res = simulate(build_controller("iadrc", pre, T=T), duration=duration, T=T, x0=_x0(),
                       references=ref)
        assert res.status[0] == 0
        err[ff] = ref[-200:, 2] + res.states[0, -200:, 2]       # altitude error, last 2 s
    np.testing.assert_allclose(err["none"], lag, rtol=0.03)
    assert lag > 0.02
    np.testing.assert_allclose(err["reference"], 0.0, atol=5e-4)


#: the ADRC x-y (an ESO per horizontal axis, no integrator)
ADRC_AXIS = {"omega_o": 6.0, "b0": 1.0, "kp": 2.25, "kd": 3.0, "u_min": -3.0, "u_max": 3.0}


def _adrc_xy(kind, **more):
    return preset_with(BASE, kind, {"position.controller": "adrc", "position.x": dict(ADRC_AXIS),
                                    "position.y": dict(ADRC_AXIS), **more})


@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_the_adrc_xy_rejects_a_steady_wind_without_an_integrator(kind):
    """The wind of the integral test above: no offset, and z3 is the wind's acceleration."""
    duration = 30.0
    wind = Schedule.from_dict(WIND)
    ctl = build_controller(kind, _adrc_xy(kind), T=T, position_loop=True)
    res = simulate(ctl, duration=duration, T=T, x0=_x0(), references=_hover_refs(duration),
                   schedule=wind, record=("states", "signals"))
    assert res.status[0] == 0
    np.testing.assert_allclose(res.states[0, -1, :2], 0.0, atol=1e-3)
    assert np.abs(res.states[0, :, 0]).max() > 0.01     # the wind did push it
    # the x ESO's disturbance estimate balances the wind's NED acceleration F/m (body ~ NED
    # at the 1.8 degree tilt; cos = 0.9995) and the commanded acceleration cancels it
    sig = res.signals[0, -1]
    names = ctl.signal_names
    assert sig[names.index("pos.ax")] == pytest.approx(-0.3 / PLANT.m, rel=0.01)
    assert sig[names.index("pos.ay")] == pytest.approx(0.2 / PLANT.m, rel=0.01)


@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_the_adrc_xy_with_feedforward_follows_a_ramp_and_a_parabola(kind):
    """Steady errors 0 with the reference's rates fed forward; kd v / kp on the ramp without."""
    duration = 20.0
    err = {}
    for label, more in (("plain", {}), ("ff", {"position.feedforward": True})):
        res = simulate(build_controller(kind, _adrc_xy(kind, **more), T=T, position_loop=True),
                       duration=duration, T=T, x0=_x0(), references=_moving_refs(duration))
        assert res.status[0] == 0
        err[label] = res.refs[0, -1, :2] - res.states[0, -1, :2]
    assert err["ff"][0] == pytest.approx(0.0, abs=2e-3)
    assert err["ff"][1] == pytest.approx(0.0, abs=2e-3)
    # without: the ESO's z2 follows the ramp's 0.5 m/s, so kp e = kd v at rest
    assert err["plain"][0] == pytest.approx(ADRC_AXIS["kd"] * 0.5 / ADRC_AXIS["kp"], rel=0.02)
