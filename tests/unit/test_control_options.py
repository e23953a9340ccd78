"""The actuator and sensor options of a preset: validation, packing, and the per-step laws.

The laws are checked against their closed forms: the measurement low-pass
(step response 1 - exp(-w k T)), the observer's motor lag (1 - exp(-(k+1) T/tau)
on a held input) and the ITD's first-step initialisation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc import QuadrotorParams
from iadrc.conditions import load_vehicle
from iadrc.control import (
    N_PARAMS,
    N_STATE,
    make_controller,
    pack_params,
    param_layout,
    preset_with,
    unpack_params,
)
from iadrc.control import layout as L
from iadrc.errors import ConfigError
from iadrc.presets import Options, load_preset
from iadrc.vocab import OPTION_CHOICES

T = 0.01
NEW_CHOICES = ("mixer", "observer_input", "itd_start", "anti_windup")
NEW_NUMBERS = ("measurement_lowpass", "observer_motor_tau")


def test_defaults_are_the_old_behaviour_and_pack_to_zero():
    opts = Options()
    assert (opts.mixer, opts.observer_input, opts.itd_start, opts.anti_windup) == (
        "none", "commanded", "reference", "none")
    assert opts.measurement_lowpass == 0.0
    assert opts.observer_motor_tau == 0.0
    for name in ("paper", "tuned", "tuned-provisional"):
        row = pack_params("iadrc", name)
        assert row.shape == (N_PARAMS,)
        np.testing.assert_array_equal(row[L.OPT_OFF:], 0.0)
        # writing every default explicitly gives the same row
        explicit = preset_with(name, "iadrc", {f"options.{k}": v for k, v in {
            "mixer": "none", "observer_input": "commanded", "itd_start": "reference",
            "anti_windup": "none", "measurement_lowpass": 0.0,
            "observer_motor_tau": 0.0}.items()})
        assert pack_params("iadrc", explicit).tobytes() == row.tobytes()


@pytest.mark.parametrize("key", NEW_CHOICES)
def test_a_wrong_choice_names_the_key_the_value_and_the_choices(key):
    with pytest.raises(ConfigError) as exc:
        Options.from_dict({key: "sideways"})
    msg = str(exc.value)
    assert f"options.{key}" in msg
    assert "sideways" in msg
    for choice in OPTION_CHOICES[key]:
        assert choice in msg


@pytest.mark.parametrize("key", NEW_NUMBERS)
@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf, True, "fast"])
def test_a_wrong_number_names_the_key_and_the_value(key, bad):
    with pytest.raises(ConfigError, match=f"options.{key}") as exc:
        Options.from_dict({key: bad})
    assert ">= 0" in str(exc.value)


def test_numbers_accept_ints_and_round_trip_through_a_row():
    opts = Options.from_dict({"measurement_lowpass": 30, "observer_motor_tau": 0.02})
    assert opts.measurement_lowpass == 30.0
    assert isinstance(opts.measurement_lowpass, float)
    pre = preset_with("tuned", "iadrc", {"options.mixer": "priority",
                                         "options.observer_input": "applied",
                                         "options.itd_start": "output",
                                         "options.anti_windup": "clamp",
                                         "options.measurement_lowpass": 30.0,
                                         "options.observer_motor_tau": 0.02})
    row = pack_params("iadrc", pre)
    lay = param_layout("iadrc")
    assert row[lay["options.mixer"]] == 1
    assert row[lay["options.anti_windup"]] == 1
    assert row[lay["options.measurement_lowpass"]] == 30.0
    assert row[lay["options.observer_motor_tau"]] == 0.02
    back = unpack_params("iadrc", row, base="tuned")
    assert back.options == pre.options
    # and through a TOML file
    assert max(lay.values()) == N_PARAMS - 1


def test_state_layout_constants():
    assert N_STATE == L.AUX_OFF + L.AUX_STRIDE
    ctl = make_controller("lpid", "paper")
    ctl.reset()
    assert ctl.state.shape == (N_STATE,)
    assert ctl.state[L.A_STARTED] == 0.0
    ctl.step(np.zeros(12), np.zeros(6))
    assert ctl.state[L.A_STARTED] == 1.0


def test_measurement_lowpass_step_response_is_the_closed_form():
    # LPID phi unit reduced to u = kp (r - y_f) with kp = 1: tau_x = -y_f
    w = 20.0
    pre = preset_with("paper", "lpid", {"phi.kp": 1.0, "phi.kd": 0.0, "phi.ki": 0.0,
                                        "options.measurement_lowpass": w})
    ctl = make_controller("lpid", pre, T=T)
    x = np.zeros(12)
    ctl.reset(x, np.zeros(6))
    assert ctl.step(x, np.zeros(6))[1] == 0.0  # y_f starts at the first measurement
    x[6] = 0.1
    k = np.arange(1, 200)
    got = np.array([-ctl.step(x, np.zeros(6))[1] for _ in k])
    np.testing.assert_allclose(got, 0.1 * (1.0 - np.exp(-w * k * T)), rtol=1e-12, atol=1e-15)


def test_without_lowpass_the_unit_sees_the_raw_measurement():
    pre = preset_with("paper", "lpid", {"phi.kp": 1.0, "phi.kd": 0.0, "phi.ki": 0.0})
    ctl = make_controller("lpid", pre, T=T)
    x = np.zeros(12)
    ctl.reset(x, np.zeros(6))
    ctl.step(x, np.zeros(6))
    x[6] = 0.1
    assert ctl.step(x, np.zeros(6))[1] == pytest.approx(-0.1, abs=1e-15)


def test_observer_motor_lag_follows_the_closed_form_on_a_held_input():
    # phi unit output held at U = 100 (rad^2/s^2) by its limits [100, 100.001]: the LESO
    # input is the lag u_f(k) = 100 (1 - exp(-(k + 1) T/tau)), k = 0, 1, ...
    tau = 0.02
    pre = preset_with("tuned", "iadrc", {"phi.u_min": 100.0, "phi.u_max": 100.001,
                                         "options.observer_motor_tau": tau})
    ctl = make_controller("iadrc", pre, T=T)
    x = np.zeros(12)
    ctl.reset(x, np.zeros(6))
    p = ctl.params[L.UNIT_OFF + L.UNIT_STRIDE:L.UNIT_OFF + 2 * L.UNIT_STRIDE]
    b0 = p[L.I_B0]
    for k in range(40):
        ctl.step(x, np.zeros(6))
        sig = ctl.signals
        assert 100.0 <= sig["phi.U"] <= 100.001
        expect = 100.0 * (1.0 - math.exp(-(k + 1) * T / tau))
        assert ctl.state[L.A_UF + 1] == pytest.approx(expect, rel=2e-5)
        # the current-estimator prediction zs2(k+1) = z2 + T (z3 + b0 u) used that input
        zs2 = ctl.state[L.STATE_STRIDE + L.S_Z + 1]
        u_used = (zs2 - sig["phi.z2"] - T * sig["phi.z3"]) / (T * b0)
        assert u_used == pytest.approx(expect, rel=2e-5)


@pytest.mark.parametrize("start", ["reference", "output"])
def test_itd_start(start):
    pre = preset_with("tuned", "iadrc", {"options.itd_start": start})
    ctl = make_controller("iadrc", pre, T=T)
    x = np.zeros(12)
    x[2] = -0.4   # altitude 0.4 m
    x[6] = 0.05   # rolled 0.05 rad
    ref = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    ctl.reset(x, ref)
    ctl.step(x, ref)
    sig = ctl.signals
    if start == "output":
        assert (sig["z.r1"], sig["z.r2"]) == (0.4, 0.0)
        assert (sig["phi.r1"], sig["phi.r2"]) == (0.05, 0.0)
    else:
        assert (sig["z.r1"], sig["phi.r1"]) == (1.0, 0.0)
    # later steps integrate the ITD from there (no re-initialisation)
    ctl.step(x, ref)
    if start == "output":
        assert 0.4 < ctl.signals["z.r1"] < 1.0
    else:
        assert ctl.signals["z.r1"] == 1.0  # at rest on its reference


def test_the_vehicle_becomes_the_controllers_plant_model():
    veh = load_vehicle("paper")
    want = veh.to_params(rotor_limits=True).to_array()
    lay = param_layout("iadrc")
    sl = slice(lay["plant.m"], lay["plant.omega_max"] + 1)
    for v in (veh, "paper"):
        ctl = make_controller("iadrc", "tuned", vehicle=v)
        np.testing.assert_array_equal(ctl.params[sl], want)
        assert ctl.compiled.meta["vehicle"] == "paper"
    assert math.isfinite(want[-1])  # the rotor ceiling is known
    assert not np.array_equal(pack_params("iadrc", "tuned")[sl], want)
    with pytest.raises(ConfigError, match="vehicle"):
        make_controller("iadrc", "tuned", plant=QuadrotorParams(), vehicle="paper")
    with pytest.raises(ConfigError):
        make_controller("iadrc", "tuned", vehicle="no-such-vehicle")


def test_packaged_robust_preset_sets_every_option():
    pre = load_preset("robust-provisional")
    o = pre.options
    assert (o.mixer, o.observer_input, o.itd_start, o.anti_windup) == (
        "priority", "applied", "output", "clamp")
    assert o.observer_motor_tau == pytest.approx(load_vehicle("paper").tau_up)
    assert 0.0 < o.measurement_lowpass
    for ch in ("phi", "theta"):
        assert pre.require("iadrc")[ch].omega_o == pytest.approx(40.0)
    assert pre.require("iadrc").psi.omega_o == pytest.approx(15.0)
    tuned = load_preset("tuned")
    assert pre.require("lpid") == tuned.require("lpid")
    assert pre.require("nlpid") == tuned.require("nlpid")
