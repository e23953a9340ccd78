"""The ADRC x-y controller (``[position] controller = "adrc"``, issue 11 item 1).

Checked against references written here, not the package's kernels:

* the law and the current-estimator ESO step by hand (gains from the pole
  placement (z - exp(-w_o T))^3, Miklosovic, Radke and Gao 2006);
* in closed loop on an exactly discretised double integrator x'' = d + a
  (ZOH, written out below): a constant disturbance is rejected without an
  integrator and z3 converges to it; a ramp is followed with zero steady
  error with the reference's rate fed forward, and with the closed-form
  error kd v / kp without it;
* the ESO advances with the acceleration the tilt limit let through;
* the preset keys: validation naming the key, round trip, the forward-Euler
  limit, the layout names.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc.control import layout as L
from iadrc.control import make_controller, pack_params, param_layout, preset_with, unpack_params
from iadrc.control.leso import leso_advance
from iadrc.control.position import POS_AUX_STRIDE, adrc_axis, position_step
from iadrc.errors import ConfigError
from iadrc.presets import PositionADRCAxis, PositionLoop, as_preset
from iadrc.vocab import OBSERVER_CURRENT, POSCTRL_ADRC

T = 0.01
G = 9.81
DEG = math.pi / 180.0
AXIS = {"omega_o": 6.0, "b0": 1.0, "kp": 2.25, "kd": 3.0, "u_min": -3.0, "u_max": 3.0}


def adrc_preset(base="tuned", **more):
    vals = {"position.controller": "adrc", "position.x": dict(AXIS), "position.y": dict(AXIS)}
    vals.update(more)
    return preset_with(base, "lpid", vals, name="adrc-xy")


def _block(p):
    out = np.zeros(L.UNIT_STRIDE)
    for j, k in enumerate(("omega_o", "b0", "kp", "kd", "u_min", "u_max")):
        out[j] = p[k]
    return out


def _gains(wo):
    """(L1, L2, L3) of (z - c)^3, c = exp(-w_o T), for Phi = [[1,T,T^2/2],[0,1,T],[0,0,1]]."""
    c = math.exp(-wo * T)
    return 1 - c**3, 3 * (1 - c) ** 2 * (1 + c) / (2 * T), (1 - c) ** 3 / T**2


def test_the_law_and_the_estimate_by_hand():
    p = dict(AXIS, b0=0.8, u_min=-50.0, u_max=50.0)
    zs = np.array([0.3, -0.2, 0.5])
    r, y, v_ref, a_ref = 1.0, 0.35, 0.4, 0.1
    l1, l2, l3 = _gains(p["omega_o"])
    e = y - zs[0]
    z = (zs[0] + l1 * e, zs[1] + l2 * e, zs[2] + l3 * e)
    a = (p["kp"] * (r - z[0]) + p["kd"] * (v_ref - z[1]) + a_ref - z[2]) / p["b0"]
    got = adrc_axis(r, y, v_ref, a_ref, zs, _block(p), T, OBSERVER_CURRENT)
    np.testing.assert_allclose(got, (a, *z), rtol=1e-13, atol=1e-15)
    # the limits
    p2 = dict(p, u_max=a - 0.5)
    assert adrc_axis(r, y, v_ref, a_ref, zs, _block(p2), T, OBSERVER_CURRENT)[0] == a - 0.5
    p3 = dict(p, u_min=a + 1.0, u_max=a + 2.0)
    assert adrc_axis(r, y, v_ref, a_ref, zs, _block(p3), T, OBSERVER_CURRENT)[0] == a + 1.0


def _double_integrator(ref, vref, d, p, steps, ff):
    """Closed loop of the axis law on x'' = d + a, exactly discretised (ZOH over T)."""
    blk = _block(p)
    x, v = 0.0, 0.0
    zs = np.array([0.0, 0.0, 0.0])
    out = np.zeros((steps, 4))
    for k in range(steps):
        a, z1, z2, z3 = adrc_axis(ref[k], x, vref[k] if ff else 0.0, 0.0, zs, blk, T,
                                  OBSERVER_CURRENT)
        leso_advance(zs, z1, z2, z3, x, a, p["omega_o"], T, p["b0"], OBSERVER_CURRENT)
        out[k] = (x, v, z3, a)
        acc = d + a
        x, v = x + T * v + 0.5 * T * T * acc, v + T * acc
    return out


def test_a_constant_disturbance_is_rejected_without_an_integrator():
    p = dict(AXIS, u_min=-math.inf, u_max=math.inf)
    steps = 3000
    out = _double_integrator(np.ones(steps), np.zeros(steps), 0.7, p, steps, ff=False)
    assert out[-1, 0] == pytest.approx(1.0, abs=1e-9)
    assert out[-1, 2] == pytest.approx(0.7, abs=1e-9)      # z3 -> d
    assert out[-1, 3] == pytest.approx(-0.7, abs=1e-9)     # a cancels it
    # the closed loop e'' + kd e' + kp e = 0 has real poles (-1.5, double): no overshoot
    # beyond what the observer's transient adds (a few per cent)
    assert out[:, 0].max() < 1.05


def test_a_ramp_is_followed_with_its_rate_fed_forward():
    p = dict(AXIS, u_min=-math.inf, u_max=math.inf)
    steps = 3000
    t = np.arange(steps) * T
    vel = 0.5
    ff = _double_integrator(vel * t, np.full(steps, vel), 0.2, p, steps, ff=True)
    plain = _double_integrator(vel * t, np.full(steps, vel), 0.2, p, steps, ff=False)
    assert vel * t[-1] - ff[-1, 0] == pytest.approx(0.0, abs=1e-6)
    # without it the steady state has z2 = v and kp e = kd v: e = kd v / kp (closed form)
    assert vel * t[-1] - plain[-1, 0] == pytest.approx(p["kd"] * vel / p["kp"], rel=1e-6)


def test_the_observer_advances_with_the_acceleration_the_tilt_limit_let_through():
    pre = adrc_preset("paper", **{"position.tilt_max_deg": 10.0})
    row = pack_params("lpid", pre, T=T, position_loop=True)
    px = row[L.POS_OFF:L.POS_OFF + L.UNIT_STRIDE].copy()
    py = row[L.POS_OFF + L.UNIT_STRIDE:L.POS_OFF + 2 * L.UNIT_STRIDE].copy()
    assert row[L.POS_CTRL] == POSCTRL_ADRC
    x = np.zeros(12)
    ref = np.array([10.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    sx, sy = np.zeros(8), np.zeros(8)
    aux = np.zeros(POS_AUX_STRIDE)
    ax, ay, _, theta_d = position_step(x, ref, sx, sy, px, py, T, G, row[L.POS_TILT], False,
                                       aux, POSCTRL_ADRC, OBSERVER_CURRENT, False,
                                       np.zeros(7), np.zeros(2))
    assert ax == 3.0                                   # u_max
    assert theta_d == pytest.approx(-10.0 * DEG)       # the tilt limit: 3/g is 17 degrees
    # the estimate at k = 0 (y = z1 = 0: no innovation) is 0; the prediction for k + 1
    # uses a = -g theta_d = g * 10 degrees, not the 3 m/s^2 asked for
    a_through = G * 10.0 * DEG
    np.testing.assert_allclose(sx[L.S_Z:L.S_Z + 3],
                               [0.5 * T * T * a_through, T * a_through, 0.0], rtol=1e-12)
    np.testing.assert_allclose(sy[L.S_Z:L.S_Z + 3], 0.0, atol=0.0)
    assert ay == 0.0


def test_preset_keys_validation_and_round_trip():
    pre = adrc_preset()
    assert pre.position.controller == "adrc"
    assert isinstance(pre.position.x, PositionADRCAxis)
    d = pre.to_dict()["position"]
    assert d["controller"] == "adrc"
    assert as_preset("tuned").to_dict()["position"].get("controller") is None  # default unwritten
    lay = param_layout("lpid", "adrc")
    for axis in ("x", "y"):
        for j, f in enumerate(("omega_o", "b0", "kp", "kd", "u_min", "u_max")):
            assert lay[f"{axis}.{f}"] == L.POS_OFF + (axis == "y") * L.UNIT_STRIDE + j
    assert "x.k11" not in lay
    assert "x.k11" in param_layout("lpid")
    row = pack_params("iadrc", pre, position_loop=True)
    back = unpack_params("iadrc", row, base=pre)
    assert back.position == pre.position
    assert pack_params("iadrc", back, position_loop=True).tobytes() == row.tobytes()
    # a row of the other x-y controller does not unpack onto this base
    with pytest.raises(ConfigError, match="position.controller"):
        unpack_params("iadrc", pack_params("iadrc", "tuned", position_loop=True), base=pre)


@pytest.mark.parametrize(("values", "key"), [
    ({"position.controller": "pid"}, "position.controller"),
    ({"position.controller": "adrc"}, "position.x.k11"),                 # NLPID keys left
    ({"position.controller": "adrc", "position.x": {**AXIS, "omega_o": 0.0},
      "position.y": dict(AXIS)}, "position.x.omega_o"),
    ({"position.controller": "adrc", "position.x": {**AXIS, "kd": -1.0},
      "position.y": dict(AXIS)}, "position.x.kd"),
    ({"position.controller": "adrc", "position.x": dict(AXIS),
      "position.y": {k: v for k, v in AXIS.items() if k != "b0"}}, "position.y.b0"),
])
def test_bad_adrc_xy_keys_are_named(values, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        preset_with("tuned", "lpid", values)


def test_forward_euler_xy_observer_beyond_its_limit_is_refused():
    ok = adrc_preset(**{"options.observer": "euler"})
    pack_params("lpid", ok, T=T, position_loop=True)     # w_o T = 0.06
    fast = {**AXIS, "omega_o": 250.0}
    bad = adrc_preset(**{"options.observer": "euler", "position.x": fast})
    with pytest.raises(ConfigError, match=r"position\.x\.omega_o"):
        pack_params("lpid", bad, T=T, position_loop=True)
    # the same row written directly: the step's arithmetic overflows; the per-step API
    # refuses it (no command to hold before the first good step) and keeps its state
    row = pack_params("lpid", ok, T=T, position_loop=True)
    row[L.POS_OFF + L.X_WO] = 250.0
    step = make_controller("lpid", ok, T=T, position_loop=True)
    step.params[:] = row
    step.reset()
    before = step.state.copy()
    with pytest.raises(ValueError, match="non-finite step"):
        step.step(np.zeros(12), np.zeros(6))
    assert np.array_equal(step.state, before, equal_nan=True)


def test_position_loop_dataclass_refuses_a_mismatched_axis():
    x = PositionADRCAxis(**AXIS)
    with pytest.raises(ConfigError, match="x"):
        PositionLoop(as_preset("tuned").position.x, x, 20.0, controller="adrc")


# --- differential flatness ([position] flatness) -------------------------------------


@pytest.mark.parametrize(("a", "psi_deg", "expected_deg"), [
    ((0.0, 0.0, 0.0), 0.0, (0.0, 0.0)),
    ((G, 0.0, 0.0), 0.0, (0.0, -45.0)),          # nose down towards +x
    ((0.0, G, 0.0), 0.0, (45.0, 0.0)),           # roll right towards +y
    ((G, 0.0, 0.0), 90.0, (-45.0, 0.0)),         # facing east, +x (north) is to the left
    ((1.5 * G, 0.0, -0.5 * G), 0.0, (0.0, -45.0)),  # climbing at g/2: b = (-1.5, 0, 1.5) g
])
def test_flat_attitude_by_hand(a, psi_deg, expected_deg):
    from iadrc.control.position import flat_attitude

    got = flat_attitude(*a, psi_deg * DEG, G)
    np.testing.assert_allclose(np.degrees(got), expected_deg, atol=1e-12)


def test_flat_attitude_points_the_body_z_axis_along_the_needed_thrust():
    """R(phi, theta, psi) e_z (scipy's Z-Y-X rotation) is parallel to g e_z - a."""
    from scipy.spatial.transform import Rotation

    from iadrc.control.position import flat_attitude

    rng = np.random.default_rng(11)
    for _ in range(50):
        a = rng.uniform(-8.0, 8.0, 3)
        psi = rng.uniform(-math.pi, math.pi)
        phi, theta = flat_attitude(a[0], a[1], a[2], psi, G)
        col = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()[:, 2]
        b = np.array([-a[0], -a[1], G - a[2]])
        np.testing.assert_allclose(col, b / np.linalg.norm(b), atol=1e-12)


def test_reference_jerk_is_exact_for_a_cubic():
    from iadrc.control.position import reference_jerk

    c3, c2, k = 0.7, -0.3, 40
    r = [c3 * (j * T) ** 3 + c2 * (j * T) ** 2 for j in (k, k - 1, k - 2, k - 3)]
    assert reference_jerk(*r, 3, T) == pytest.approx(6.0 * c3, rel=1e-7)
    assert reference_jerk(*r, 2, T) == 0.0


@pytest.mark.parametrize("psi_deg", [0.0, 30.0])
def test_flatness_feeds_the_jerk_to_the_attitude_rates_and_scales_the_thrust(psi_deg):
    """A cubic x reference, yaw psi: phi_d' = -j sin(psi)/g, theta_d' = -j cos(psi)/g in the
    state (small-angle derivative of the inversion); f_t = U_z / (cos phi_d cos theta_d)."""
    from iadrc.control.layout import A_FLAT
    from iadrc.control.position import FLAT_RATES

    pre = adrc_preset("tuned", **{"position.feedforward": True, "position.flatness": True})
    step = make_controller("iadrc", pre, T=T, position_loop=True)
    c3 = 0.2
    psi = psi_deg * DEG
    x = np.zeros(12)
    x[2] = -1.0
    x[8] = psi
    for k in range(6):
        t = k * T
        ref = np.array([c3 * t**3, 0.0, 1.0, 0.0, 0.0, psi])
        cmd = step.step(x, ref)
    j = 6.0 * c3
    assert step.state[A_FLAT + FLAT_RATES] == pytest.approx(-j * math.sin(psi) / G, abs=1e-7)
    assert step.state[A_FLAT + FLAT_RATES + 1] == pytest.approx(-j * math.cos(psi) / G,
                                                                rel=1e-6)
    sig = step.signals
    factor = 1.0 / (math.cos(sig["pos.phi_d"]) * math.cos(sig["pos.theta_d"]))
    assert factor > 1.0
    assert cmd[0] == pytest.approx(sig["z.U"] * factor, rel=1e-12)


def test_flatness_needs_the_feedforward_and_round_trips():
    with pytest.raises(ConfigError, match=r"position\.flatness"):
        preset_with("tuned", "lpid", {"position.flatness": True})
    pre = adrc_preset("tuned", **{"position.feedforward": True, "position.flatness": True})
    row = pack_params("lpid", pre, position_loop=True)
    assert row[param_layout("lpid", "adrc")["position.flatness"]] == 1.0
    assert unpack_params("lpid", row, base=pre).position.flatness


def test_flatness_observer_input_is_what_the_exact_tilt_limit_let_through():
    """At the limit the ESO is fed -(g - a_z) tan(theta_c)... (a_z = 0, psi = 0: g tan 10 deg)."""
    from iadrc.control.position import flat_tilt

    pre = adrc_preset("paper", **{"position.tilt_max_deg": 10.0, "position.feedforward": True,
                                  "position.flatness": True})
    row = pack_params("lpid", pre, T=T, position_loop=True)
    px = row[L.POS_OFF:L.POS_OFF + L.UNIT_STRIDE].copy()
    py = row[L.POS_OFF + L.UNIT_STRIDE:L.POS_OFF + 2 * L.UNIT_STRIDE].copy()
    x = np.zeros(12)
    ref = np.array([10.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    sx, sy = np.zeros(8), np.zeros(8)
    aux, faux = np.zeros(POS_AUX_STRIDE), np.zeros(8)
    ax, _, _, theta_d = position_step(x, ref, sx, sy, px, py, T, G, row[L.POS_TILT], True,
                                      aux, POSCTRL_ADRC, OBSERVER_CURRENT, True, faux,
                                      np.zeros(2))
    assert ax == 3.0
    assert theta_d == pytest.approx(-10.0 * DEG)
    a_through = G * math.tan(10.0 * DEG)
    np.testing.assert_allclose(sx[L.S_Z:L.S_Z + 3],
                               [0.5 * T * T * a_through, T * a_through, 0.0], rtol=1e-12)
    assert aux[0] == 1.0                              # the x axis counts as clipped
    # 3.5 m/s^2 is below the exact limit of 20 degrees (g tan 20 = 3.57): nothing removed,
    # although the small-angle inversion (3.5/g = 20.4 degrees) would clip it
    phi, theta, dax, day = flat_tilt(3.5, 0.0, 0.0, 0.0, G, 20.0 * DEG)
    assert (dax, day) == (0.0, 0.0)
    assert theta == pytest.approx(-math.atan(3.5 / G))
    # descending at 3 m/s^2 (a_z = +3, NED): the same 3.2 m/s^2 needs 25 degrees; at 20 the
    # vertical balance lets (g - 3) tan 20 through
    phi, theta, dax, day = flat_tilt(3.2, 0.0, 3.0, 0.0, G, 20.0 * DEG)
    assert theta == pytest.approx(-20.0 * DEG)
    assert dax == pytest.approx(3.2 - (G - 3.0) * math.tan(20.0 * DEG), rel=1e-12)
    assert day == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize(("preset", "kind"), [("tuned-path", "iadrc"), ("tuned-path", "lpid"),
                                              ("robust-path", "iadrc"),
                                              ("robust-path", "nlpid")])
def test_flatness_survives_position_and_altitude_steps(preset, kind):
    """A reference step's differences (~1/T^2, 1/T^3) are bounded before they reach the
    attitude: a 1 m x step, a 0.5 m y step and a 1 m climb step are flown ``ok``, with
    torques no larger than without flatness (the unbounded jerk gave 1e3-1e4 N m)."""
    from iadrc.control import build_controller
    from iadrc.sim import simulate

    duration = 15.0
    n = int(round(duration / T)) + 1
    ref = np.zeros((n, 6))
    ref[:, 2] = 1.0
    ref[50:, 0] = 1.0
    ref[100:, 1] = 0.5
    ref[200:, 2] = 2.0
    x0 = np.zeros(12)
    x0[2] = -1.0
    peak = {}
    for flat in (True, False):
        pre = preset_with(preset, "lpid", {"position.flatness": flat})
        res = simulate(build_controller(kind, pre, T=T, position_loop=True), duration=duration,
                       T=T, x0=x0, references=ref)
        assert res.status[0] == 0, flat
        peak[flat] = np.abs(res.commands[0, :, 1:3]).max()
        if flat:
            assert np.abs(res.states[0, -1, :2] - [1.0, 0.5]).max() < 0.05
            assert abs(-res.states[0, -1, 2] - 2.0) < 0.05
    assert peak[True] <= 1.5 * peak[False]
