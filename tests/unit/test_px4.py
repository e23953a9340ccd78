"""The ``cascade`` kind (PX4-style) against a hand-written discrete PID, and in flight.

Reference: the rate loop's documented discretisation written out separately
below (backward-rectangle integral, derivative of the measured rate through a
first-order low-pass, saturation-aware hold), fed the same measured rates.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from iadrc.conditions import load_vehicle
from iadrc.control import init_state, pack_params
from iadrc.control.cascade import quad_step
from iadrc.control.layout import A_SAT, N_SIG_BASE
from iadrc.errors import ConfigError
from iadrc.presets import load_preset
from iadrc.presets.schema import CascadeGains, Preset

GAINS = {"pos_p": [1.0, 1.0, 1.5], "vel_p": [4.0, 4.0, 6.0], "vel_i": [1.0, 1.0, 2.0],
         "vel_d": [0.0, 0.0, 0.0], "att_p": [6.0, 6.0, 4.0], "rate_p": [20.0, 21.0, 12.0],
         "rate_i": [15.0, 16.0, 5.0], "rate_d": [0.3, 0.25, 0.0],
         "rate_max": [3.8, 3.8, 3.5], "d_cutoff_hz": 30.0, "rate_int_limit": 0.05,
         "vel_int_limit": 1.0}


def _preset(**kw) -> Preset:
    d = load_preset("paper").to_dict()
    d["cascade"] = {**GAINS, **kw}
    d["options"]["mixer"] = "none"          # the wrench as computed (no desaturation)
    return Preset.from_dict(d, name="with-cascade")


def _hand_rate_pid(rates: np.ndarray, T: float, kp: float, ki: float, kd: float, fc: float,
                   lim: float, holds: np.ndarray) -> np.ndarray:
    """u(k) = kp e + ki I - kd D, e = -w (a zero rate setpoint), I += T e clamped to +-lim
    unless hold * e > 0, D += a ((w - w_prev)/T - D), a = 1 - exp(-2 pi fc T), w_prev(0) = w(0)."""
    a = 1.0 - math.exp(-2.0 * math.pi * fc * T)
    integral, deriv, prev = 0.0, 0.0, rates[0]
    out = []
    for w, hold in zip(rates, holds, strict=True):
        e = -w
        if not hold * e > 0:
            integral = min(max(integral + T * e, -lim), lim)
        deriv += a * ((w - prev) / T - deriv)
        prev = w
        out.append(kp * e + ki * integral - kd * deriv)
    return np.array(out)


def test_the_rate_loop_is_a_hand_written_discrete_pid() -> None:
    T = 0.01
    v = load_vehicle("paper")
    row = pack_params("cascade", _preset(), T=T, vehicle=v)
    ref = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    x = np.zeros(12)
    x[2] = -2.0
    cstate = init_state(x[None, :], ref[None, :])[0]
    sig = np.zeros(N_SIG_BASE)
    cmd = np.zeros(4)
    rng = np.random.default_rng(3)
    rates = rng.normal(0.0, 0.5, (60, 3))
    holds = np.zeros((60, 3))
    holds[20:30, 0] = 1.0             # the mixer "reduced roll from above": the integral holds
    holds[35:45, 1] = -1.0
    torques = []
    for k in range(60):
        x[9:12] = rates[k]
        cstate[A_SAT + 1:A_SAT + 4] = holds[k]
        quad_step(k * T, x, ref, cstate, row, cmd, sig)
        torques.append(cmd[1:].copy())
    torques = np.array(torques)
    inertia = (v.Ix, v.Iy, v.Iz)
    for i in range(3):
        want = inertia[i] * _hand_rate_pid(rates[:, i], T, GAINS["rate_p"][i],
                                           GAINS["rate_i"][i], GAINS["rate_d"][i], 30.0,
                                           GAINS["rate_int_limit"], holds[:, i])
        np.testing.assert_allclose(torques[:, i], want, rtol=1e-12, atol=1e-15)


def test_the_attitude_loop_sets_the_rate_and_its_limit() -> None:
    T = 0.01
    v = load_vehicle("paper")
    row = pack_params("cascade", _preset(rate_i=[0.0] * 3, rate_d=[0.0] * 3), T=T, vehicle=v)
    x = np.zeros(12)
    x[2] = -2.0
    cmd = np.zeros(4)
    for ref_roll, want_rate in ((0.1, 6.0 * math.sin(0.1)), (1.2, 3.8)):   # the second limited
        ref = np.array([0.0, 0.0, 2.0, ref_roll, 0.0, 0.0])
        cstate = init_state(x[None, :], ref[None, :])[0]
        quad_step(0.0, x, ref, cstate, row, cmd, np.zeros(N_SIG_BASE))
        assert cmd[1] == pytest.approx(v.Ix * 20.0 * want_rate, rel=1e-12)
        assert cmd[0] == pytest.approx(v.m * v.g, rel=1e-12)       # at the altitude, level


def test_the_cascade_section_is_validated() -> None:
    assert isinstance(_preset().cascade, CascadeGains)
    assert Preset.from_dict(_preset().to_dict(), name="again").cascade == _preset().cascade
    with pytest.raises(ConfigError, match=r"cascade\.d_cutoff_hz"):
        _preset(d_cutoff_hz=0.0)
    with pytest.raises(ConfigError, match=r"cascade\.rate_p"):
        _preset(rate_p=[1.0, 2.0, -3.0])
    with pytest.raises(ConfigError, match="cascade"):
        pack_params("cascade", "paper")


def test_the_designed_cascade_flies_a_position_step(tmp_path: Path) -> None:
    from iadrc.study.run import run_study
    from iadrc.study.tasks import task_scenario

    st = run_study([task_scenario("pstep")], ["designed-x500"], ["cascade"],
                   conditions=["realistic"], vehicle="x500")
    res = st.result(next(iter(st.presets)), "pstep", "cascade")
    assert res.status[0] == 0
    late = res.t >= 5.0
    err = np.hypot(res.states[0, late, 0] - 1.0, -res.states[0, late, 2] - 3.0)
    assert err.max() < 0.1
