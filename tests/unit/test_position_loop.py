"""The x-y loop's kernels and options, against hand computations (issue 11, items 1 and 6).

* tilt compensation: 1/(cos phi cos theta) and its bound 1/cos(tilt_max)^2,
  with the cosines of the test angles written out by hand;
* the shortest yaw error: the wrap to (-pi, pi] at hand-picked angles, a
  reference and a measurement crossing +-180 degrees through the compiled step;
* the tilt limit's saturation directions and the integrator it holds;
* the reference's velocity and acceleration from its samples (exact for a
  parabola);
* the new preset keys: defaults, validation naming the key, round trip.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc.control import layout as L
from iadrc.control import make_controller, pack_params, param_layout, preset_with, unpack_params
from iadrc.control.angle import wrap_pi
from iadrc.control.position import (
    POS_AUX_STRIDE,
    position_step,
    reference_rates,
    tilt_compensation,
    tilt_saturation,
)
from iadrc.errors import ConfigError
from iadrc.presets import Options, PositionLoop, load_preset

DEG = math.pi / 180.0
T = 0.01
G = 9.81


# --- tilt compensation ---------------------------------------------------------------


@pytest.mark.parametrize(("phi_deg", "theta_deg", "tilt_deg", "expected"), [
    (0.0, 0.0, 20.0, 1.0),                    # level: no change
    (60.0, 0.0, 70.0, 2.0),                   # cos 60 = 1/2; bound 1/cos^2 70 = 8.55
    (45.0, 45.0, 50.0, 2.0),                  # cos^2 45 = 1/2; bound 1/cos^2 50 = 2.42
    (10.0, -10.0, 20.0, 1.0 / 0.9698463104),  # cos^2 10 = 0.9698463104
    (30.0, 0.0, 20.0, 1.0 / 0.8830222216),    # 1/cos 30 = 1.1547 above the bound 1/cos^2 20
    (20.0, 20.0, 20.0, 1.0 / 0.8830222216),   # both at the limit: exactly the bound
    (180.0, 0.0, 20.0, 1.0 / 0.8830222216),   # upside down (cos product -1): the bound
    (0.0, 89.9, 30.0, 1.0 / 0.75),            # near the singularity: 1/cos^2 30 = 4/3
])
def test_tilt_compensation_by_hand(phi_deg, theta_deg, tilt_deg, expected):
    got = tilt_compensation(phi_deg * DEG, theta_deg * DEG, tilt_deg * DEG)
    assert got == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_tilt_compensation_scales_the_thrust_only(kind):
    """With the option f_t is the plain one times 1/(cos phi cos theta); torques are equal."""
    on = preset_with("paper", kind, {"position.tilt_compensation": True})
    x = np.zeros(12)
    x[2] = -1.0
    x[6], x[7] = 12.0 * DEG, -7.0 * DEG
    ref = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    cmds = []
    for pre in ("paper", on):
        ctl = make_controller(kind, pre, T=T, position_loop=True)
        ctl.reset(x, ref)
        cmds.append(ctl.step(x, ref))
    plain, comp = cmds
    # cos 12 deg = 0.9781476007, cos 7 deg = 0.9925461516 (by hand, tables)
    factor = 1.0 / (0.9781476007 * 0.9925461516)
    assert comp[0] == pytest.approx(factor * plain[0], rel=1e-9)
    assert plain[0] > 5.0                       # a real thrust, not a zero that scales trivially
    np.testing.assert_array_equal(comp[1:], plain[1:])


def test_tilt_compensation_needs_the_position_loop():
    on = preset_with("paper", "lpid", {"position.tilt_compensation": True})
    x = np.zeros(12)
    x[6] = 15.0 * DEG
    ref = np.zeros(6)
    a, b = (make_controller("lpid", p, T=T) for p in ("paper", on))
    for c in (a, b):
        c.reset(x, ref)
    np.testing.assert_array_equal(a.step(x, ref), b.step(x, ref))


# --- yaw on the circle ---------------------------------------------------------------


@pytest.mark.parametrize(("a", "expected"), [
    (0.0, 0.0),
    (math.pi, math.pi),                        # the interval is (-pi, pi]
    (-math.pi, math.pi),
    (1.5 * math.pi, -0.5 * math.pi),
    (-1.5 * math.pi, 0.5 * math.pi),
    (2.0 * math.pi + 0.1, 0.1),
    (-358.0 * DEG, 2.0 * DEG),                 # -179 deg reference, +179 deg measured
    (358.0 * DEG, -2.0 * DEG),
    (7.0 * math.pi + 0.25, -math.pi + 0.25),   # 3.5 turns
])
def test_wrap_pi_by_hand(a, expected):
    assert wrap_pi(a) == pytest.approx(expected, abs=1e-12)


def _psi_row(kind, yaw):
    return preset_with("paper", kind, {"options.yaw_error": yaw})


@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_yaw_reference_across_180_is_the_short_way(kind):
    """Measured 179 deg, reference -179 deg: the command equals the one for a +181 deg reference."""
    x = np.zeros(12)
    x[8] = 179.0 * DEG
    r_cross = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -179.0 * DEG])
    r_near = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 181.0 * DEG])
    sh = make_controller(kind, _psi_row(kind, "shortest"), T=T)
    plain = make_controller(kind, "paper", T=T)
    sh.reset(x, r_cross)
    plain.reset(x, r_near)
    tz_sh = sh.step(x, r_cross)[3]
    tz_plain = plain.step(x, r_near)[3]
    assert tz_sh == pytest.approx(tz_plain, rel=1e-9, abs=1e-15)
    assert tz_sh > 0.0                          # turns towards +181 deg, i.e. 2 deg left
    assert sh.last_reference[5] == pytest.approx(181.0 * DEG, abs=1e-12)
    # and the plain error turns the 358 degrees the other way
    naive = make_controller(kind, "paper", T=T)
    naive.reset(x, r_cross)
    assert naive.step(x, r_cross)[3] < 0.0


@pytest.mark.parametrize("kind", ["iadrc", "lpid", "nlpid"])
def test_yaw_measurement_wrapping_at_180_makes_no_jump(kind):
    """A wrapped measurement (179.8 deg, then -179.8 deg) commands as the continuous one."""
    ref = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 179.9 * DEG])
    path = [179.4, 179.8, 180.2, 180.6, 181.0]           # deg, continuous
    sh = make_controller(kind, _psi_row(kind, "shortest"), T=T)
    plain = make_controller(kind, "paper", T=T)
    x = np.zeros(12)
    x[8] = path[0] * DEG
    sh.reset(x, ref)
    plain.reset(x, ref)
    naive = make_controller(kind, "paper", T=T)
    naive.reset(x, ref)
    for psi in path:
        xc = x.copy()
        xc[8] = psi * DEG
        xw = x.copy()
        xw[8] = wrap_pi(psi * DEG)           # what a wrapping sensor reports
        c_sh = sh.step(xw, ref)
        c_plain = plain.step(xc, ref)
        c_naive = naive.step(xw, ref)
        np.testing.assert_allclose(c_sh, c_plain, rtol=1e-7, atol=1e-12)
    assert abs(c_naive[3] - c_plain[3]) > 10.0 * abs(c_plain[3]) + 1e-3   # the jump it removes


# --- anti-windup at the tilt limit ---------------------------------------------------


@pytest.mark.parametrize(("ax", "ay", "psi_deg", "expected"), [
    (1.0, -0.5, 0.0, (0.0, 0.0)),              # within the limit
    (5.0, 0.0, 0.0, (1.0, 0.0)),               # theta_d = -5/9.81 rad clipped: x reduced
    (-5.0, 0.0, 0.0, (-1.0, 0.0)),
    (0.0, 5.0, 0.0, (0.0, 1.0)),               # phi_d clipped: y reduced
    (5.0, 0.0, 90.0, (1.0, 0.0)),              # psi = 90: x is made by roll, -phi
    (0.0, -5.0, 90.0, (0.0, -1.0)),            # psi = 90: y by pitch
])
def test_tilt_saturation_directions(ax, ay, psi_deg, expected):
    got = tilt_saturation(ax, ay, psi_deg * DEG, G, 15.0 * DEG)
    assert got == pytest.approx(expected, abs=1e-12)


NO_DRAG = np.zeros(2)


def _pos_blocks(preset, kind="lpid"):
    row = pack_params(kind, preset, T=T, position_loop=True)
    px = row[L.POS_OFF:L.POS_OFF + L.UNIT_STRIDE].copy()
    py = row[L.POS_OFF + L.UNIT_STRIDE:L.POS_OFF + 2 * L.UNIT_STRIDE].copy()
    return px, py, row[L.POS_TILT]


def test_integrator_holds_while_the_tilt_limit_clips():
    """A 10 m error at 10 deg tilt and no acceleration limits: the integral stops after one step."""
    pre = preset_with("paper", "lpid", {
        "x.k31": 0.5, "y.k31": 0.5, "x.u_min": -math.inf, "x.u_max": math.inf,
        "y.u_min": -math.inf, "y.u_max": math.inf, "position.tilt_max_deg": 10.0,
        "x.int_limit": math.inf, "y.int_limit": math.inf})
    px, py, tilt = _pos_blocks(pre)
    x = np.zeros(12)
    ref = np.array([10.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    sx = np.zeros(8)
    sx[L.S_EPREV] = 10.0
    sy = np.zeros(8)
    aux = np.zeros(POS_AUX_STRIDE)
    for _ in range(50):
        position_step(x, ref, sx, sy, px, py, T, G, tilt, False, aux, 0, 0, False, np.zeros(7),
                      NO_DRAG)
    # the first step integrated T e = 0.1 m s (no saturation known yet), then held
    assert sx[L.S_INT] == pytest.approx(T * 10.0, rel=1e-12)
    assert aux[0] == 1.0
    assert aux[1] == 0.0
    assert ref[4] == pytest.approx(-10.0 * DEG)             # pitch at the limit
    # within the limit the integral grows every step
    ref[0] = 0.1
    sx[:] = 0.0
    sx[L.S_EPREV] = 0.1
    aux[:] = 0.0
    for _ in range(50):
        position_step(x, ref, sx, sy, px, py, T, G, tilt, False, aux, 0, 0, False, np.zeros(7),
                      NO_DRAG)
    assert sx[L.S_INT] == pytest.approx(50 * T * 0.1, rel=1e-12)


# --- the reference's derivatives -----------------------------------------------------


def test_reference_rates_exact_for_a_parabola():
    """r = 1 + 2 t + 3 t^2: v(kT) = 2 + 6 kT exactly, a = 6 exactly (by hand)."""
    k = 7

    def r(i):
        t = i * T
        return 1.0 + 2.0 * t + 3.0 * t * t

    v, a = reference_rates(r(k), r(k - 1), r(k - 2), 2, T)
    assert v == pytest.approx(2.0 + 6.0 * k * T, rel=1e-9)
    assert a == pytest.approx(6.0, rel=1e-6)
    # the first periods of a run: no sample, then one (first-order difference)
    assert reference_rates(r(0), 0.0, 0.0, 0, T) == (0.0, 0.0)
    v1, a1 = reference_rates(r(1), r(0), 0.0, 1, T)
    assert v1 == pytest.approx((r(1) - r(0)) / T)
    assert a1 == 0.0


def test_feedforward_on_a_tracked_parabola_is_its_acceleration():
    """Vehicle exactly on r = 0.05 t^2 with the reference's velocity: a_x = 0.1 m/s^2 by hand."""
    pre = preset_with("paper", "lpid", {"position.feedforward": True})
    px, py, tilt = _pos_blocks(pre)
    sx, sy = np.zeros(8), np.zeros(8)
    aux = np.zeros(POS_AUX_STRIDE)
    x = np.zeros(12)
    for k in range(20):
        t = k * T
        x[0] = 0.05 * t * t
        x[3] = 0.1 * t                          # body u = NED x' at zero attitude
        ref = np.array([x[0], 0.0, 0.0, 0.0, 0.0, 0.0])
        ax, ay, _, theta_d = position_step(x, ref, sx, sy, px, py, T, G, tilt, True, aux, 0, 0,
                                           False, np.zeros(7), NO_DRAG)
    assert ax == pytest.approx(0.1, rel=1e-6)
    assert ay == 0.0
    assert theta_d == pytest.approx(-0.1 / G, rel=1e-6)


@pytest.mark.parametrize(("start", "kind"), [("paper", "lpid"), ("designed-hummingbird",
                                                                   "iadrc")])
def test_the_feedforward_adds_the_drag_of_the_reference_velocity(start, kind):
    """On a straight line at 3 m/s north-east with no error, the commanded acceleration is
    the still-air drag's, (c_lin + c_quad |v|) v / m, from the vehicle's [drag] (by hand),
    through the NLPID x-y (paper) and the ADRC x-y (designed-hummingbird, over its b0)."""
    from iadrc.conditions import load_vehicle
    from iadrc.control import pack_params
    from iadrc.control.layout import X_B0
    from iadrc.control.position import DRAG_SPEED_MAX

    veh = load_vehicle("hummingbird")
    pre = preset_with(start, kind, {"position.feedforward": True, "position.flatness": False})
    row = pack_params(kind, pre, T=T, position_loop=True, vehicle=veh)
    c, q = veh.c_lin[0] / veh.m, veh.c_quad[0] / veh.m      # x and y equal on the Hummingbird
    assert (row[L.POS_DRAGL], row[L.POS_DRAGQ]) == (c, q)
    assert pack_params(kind, pre, T=T, position_loop=True)[L.POS_DRAGL] == 0.0
    px = row[L.POS_OFF:L.POS_OFF + L.UNIT_STRIDE].copy()
    py = row[L.POS_OFF + L.UNIT_STRIDE:L.POS_OFF + 2 * L.UNIT_STRIDE].copy()
    ctrl = int(row[L.POS_CTRL])
    drag = row[L.POS_DRAGL:L.POS_DRAGQ + 1]
    v = 3.0 / np.sqrt(2.0)
    sx, sy = np.zeros(8), np.zeros(8)
    aux, x = np.zeros(POS_AUX_STRIDE), np.zeros(12)
    for k in range(40):
        x[0] = x[1] = v * k * T
        x[3] = x[4] = v                          # body u, v = NED x', y' at zero attitude
        if ctrl == 1:                            # the ADRC x-y's observer on the truth
            sx[L.S_Z:L.S_Z + 3] = (x[0], v, 0.0)
            sy[L.S_Z:L.S_Z + 3] = (x[1], v, 0.0)
        ref = np.array([x[0], x[1], 0.0, 0.0, 0.0, 0.0])
        ax, ay, _, _ = position_step(x, ref, sx, sy, px, py, T, G, row[L.POS_TILT], True, aux,
                                     ctrl, 0, False, np.zeros(7), drag)
    drag_acc = (c + q * 3.0) * v
    want = drag_acc / (px[X_B0] if ctrl == 1 else 1.0)
    assert ax == pytest.approx(want, rel=1e-6)
    assert ay == pytest.approx(want, rel=1e-6)
    if ctrl == 1:
        # the observer is told of the drag the feedforward answers: on the line it predicts
        # no acceleration, as the truth (told nothing, it would predict v + T drag_acc and
        # take the drag for a disturbance)
        assert sx[L.S_Z + 1] == pytest.approx(v, abs=1e-12 * v)
        assert abs(drag_acc * T) > 1e-3 * v
    # a 1 m step is a difference of 1/T = 100 m/s: no drag is fed for it
    assert DRAG_SPEED_MAX < 1.0 / T


# --- the preset keys ---------------------------------------------------------------------


def test_new_keys_default_off_and_pack_to_zero():
    assert Options().yaw_error == "plain"
    assert Options().itd_feedforward == "none"
    pos = load_preset("paper").position
    assert pos is not None
    assert not pos.tilt_compensation
    assert not pos.feedforward
    lay = param_layout("lpid")
    row = pack_params("lpid", "paper", position_loop=True)
    keys = ("position.tilt_compensation", "position.feedforward", "options.yaw_error",
            "options.itd_feedforward", "position.controller", "position.flatness",
            "position.drag_lin", "position.drag_quad")
    for key in keys:
        assert row[lay[key]] == 0.0
    assert max(lay[k] for k in keys) == L.N_PARAMS - 1


def test_new_keys_round_trip_through_a_row():
    pre = preset_with("paper", "iadrc", {"position.tilt_compensation": True,
                                         "position.feedforward": True,
                                         "options.yaw_error": "shortest"})
    row = pack_params("iadrc", pre, position_loop=True)
    back = unpack_params("iadrc", row, base="paper")
    assert back.position.tilt_compensation
    assert back.position.feedforward
    assert back.options.yaw_error == "shortest"
    assert pack_params("iadrc", back, position_loop=True).tobytes() == row.tobytes()
    # written only when set: the paper preset's table is unchanged
    assert "feedforward" not in load_preset("paper").to_dict()["position"]
    assert pre.to_dict()["position"]["feedforward"] is True


@pytest.mark.parametrize("key", ["tilt_compensation", "feedforward"])
@pytest.mark.parametrize("bad", [1, 0.0, "yes"])
def test_position_flags_must_be_booleans_and_errors_name_the_key(key, bad):
    table = load_preset("paper").position.to_dict()
    table[key] = bad
    with pytest.raises(ConfigError, match=f"position.{key}"):
        PositionLoop.from_dict(table)


def test_unknown_position_key_and_bad_yaw_error_are_named():
    table = load_preset("paper").position.to_dict()
    table["feed_forward"] = True
    with pytest.raises(ConfigError, match="position.feed_forward"):
        PositionLoop.from_dict(table)
    with pytest.raises(ConfigError, match="options.yaw_error") as exc:
        Options.from_dict({"yaw_error": "wrapped"})
    assert "shortest" in str(exc.value)


def test_itd_feedforward_reference_leaves_the_derived_attitude_alone():
    """Position loop on, constant altitude and yaw, moving x: "reference" differences no
    reference that moves (phi_d, theta_d are derived), so it commands as "none", bit for bit;
    "all" feeds the derived attitude's rate forward and commands differently."""
    x = np.zeros(12)
    x[2] = -1.0
    cmds = {}
    for ff in ("none", "reference", "all"):
        ctl = make_controller("iadrc", preset_with("tuned", "iadrc",
                                                   {"options.itd_feedforward": ff}),
                              T=T, position_loop=True)
        ref = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
        ctl.reset(x, ref)
        out = []
        for k in range(20):
            ref[0] = 0.5 * k * T                # a ramp in x: phi_d, theta_d move
            out.append(ctl.step(x, ref.copy()))
        cmds[ff] = np.array(out)
    assert cmds["reference"].tobytes() == cmds["none"].tobytes()
    assert np.abs(cmds["all"][:, 2] - cmds["none"][:, 2]).max() > 1e-6   # pitch torque
