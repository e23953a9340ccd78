"""The priority mixer (iadrc.control.mixer): each desaturation step against hand-worked numbers.

Most cases use a unit plant, b = d = l = 1, so that a = f_t, X = tau_x,
Y = tau_y, Z = tau_z and the rotor speeds squared are
s1 = (a - Z)/4 - X/2, s3 = (a - Z)/4 + X/2, s2 = (a + Z)/4 - Y/2,
s4 = (a + Z)/4 + Y/2; omega_max = 10 rad/s gives hi = 100, omega_min = 0 lo = 0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc import QuadrotorParams
from iadrc.conditions import load_vehicle
from iadrc.control.mixer import MIXER_FLAGS, clip_rotors, desaturate
from iadrc.model import rotor_speeds_to_wrench, wrench_to_rotor_speeds


def unit_plant(omega_min=0.0, omega_max=10.0):
    """Plant vector [m, g, Ix, Iy, Iz, b, d, l, omega_min, omega_max] with b = d = l = 1."""
    return np.array([1.0, 9.81, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, omega_min, omega_max])


def rotor_squares(w):
    """Inverse of eq. (1) for the unit plant, written out here (no clipping)."""
    a, x, y, z = w
    return np.array([(a - z) / 4 - x / 2, (a + z) / 4 - y / 2,
                     (a - z) / 4 + x / 2, (a + z) / 4 + y / 2])


def test_flag_names():
    assert MIXER_FLAGS == ("roll_pitch", "collective", "yaw")


def test_feasible_wrench_passes_unchanged_bit_for_bit():
    # s = (43, 62, 53, 42), all inside [0, 100]
    w = np.array([200.0, 10.0, -20.0, 8.0])
    out, flags = desaturate(w, unit_plant())
    np.testing.assert_array_equal(out, w)
    assert not flags.any()
    # and on a real vehicle: hover thrust with small torques (nothing to change)
    veh = load_vehicle("paper").to_params(rotor_limits=True)
    w = np.array([9.457, 0.013, -0.021, 0.0017])
    out, flags = desaturate(w, veh)
    assert out.tobytes() == w.tobytes()
    assert not flags.any()


def test_roll_pitch_scaled_together_keeps_the_direction():
    # |X| = 300 > hi - lo = 100: scale 1/3 -> X = 100, Y = -50; then a/4 must lie in
    # [0 + 50, 100 - 50] = {50}: a = 200 already; yaw range [max(200 - 400 + 200,
    # 0 + 100 - 200), min(200 - 200, 400 - 100 - 200)] = [0, 0]: Z = 0 stays.
    w = np.array([200.0, 300.0, -150.0, 0.0])
    out, flags = desaturate(w, unit_plant())
    np.testing.assert_allclose(out, [200.0, 100.0, -50.0, 0.0], rtol=0, atol=1e-12)
    assert flags.tolist() == [True, False, False]
    assert out[1] / out[2] == pytest.approx(w[1] / w[2], rel=1e-14)
    np.testing.assert_allclose(rotor_squares(out), [0.0, 75.0, 100.0, 25.0], atol=1e-12)


def test_collective_clipped_from_above_and_below():
    # above: X = 20, a/4 = 97.5 > hi - |X|/2 = 90 -> a = 360; yaw range
    # [max(360 - 400 + 40, 0 - 360), min(360 - 40, 400 - 360)] = [0, 40] holds Z = 0
    out, flags = desaturate(np.array([390.0, 20.0, 0.0, 0.0]), unit_plant())
    np.testing.assert_allclose(out, [360.0, 20.0, 0.0, 0.0], atol=1e-12)
    assert flags.tolist() == [False, True, False]
    np.testing.assert_allclose(rotor_squares(out), [80.0, 90.0, 100.0, 90.0], atol=1e-12)
    # below: negative thrust, Y = 10: a/4 = -10 < lo + |Y|/2 = 5 -> a = 20
    out, flags = desaturate(np.array([-40.0, 0.0, 10.0, 0.0]), unit_plant())
    np.testing.assert_allclose(out, [20.0, 0.0, 10.0, 0.0], atol=1e-12)
    assert flags.tolist() == [False, True, False]
    np.testing.assert_allclose(rotor_squares(out), [5.0, 0.0, 5.0, 10.0], atol=1e-12)


def test_collective_raised_to_keep_torque_without_a_ceiling():
    # omega_max = inf: only s >= 0 binds. a = 4, X = 10: s1 = 1 - 5 < 0; a/4 must be
    # >= 0 + 10/2 = 5 -> a = 20
    out, flags = desaturate(np.array([4.0, 10.0, 0.0, 0.0]), unit_plant(0.0, math.inf))
    np.testing.assert_allclose(out, [20.0, 10.0, 0.0, 0.0], atol=1e-12)
    assert flags.tolist() == [False, True, False]


def test_yaw_clipped_last_both_signs():
    # a = 200, X = 20, Y = 40 are feasible (a/4 = 50 in [20, 80]); Z range
    # [max(200 - 400 + 40, 0 + 80 - 200), min(200 - 0 - 40, 400 - 80 - 200)] = [-120, 120]
    out, flags = desaturate(np.array([200.0, 20.0, 40.0, 150.0]), unit_plant())
    np.testing.assert_allclose(out, [200.0, 20.0, 40.0, 120.0], atol=1e-12)
    assert flags.tolist() == [False, False, True]
    np.testing.assert_allclose(rotor_squares(out), [10.0, 60.0, 30.0, 100.0], atol=1e-12)
    out, flags = desaturate(np.array([200.0, 20.0, 40.0, -200.0]), unit_plant())
    np.testing.assert_allclose(out, [200.0, 20.0, 40.0, -120.0], atol=1e-12)
    assert flags.tolist() == [False, False, True]
    np.testing.assert_allclose(rotor_squares(out), [70.0, 0.0, 90.0, 40.0], atol=1e-12)


def test_a_wrench_feasible_thanks_to_its_yaw_keeps_its_thrust():
    # a = 360, X = 40, Y = 0, Z = 40: s = (60, 100, 100, 100), feasible; with Z = 0 the
    # collective would have to be a/4 <= 100 - 20 = 80 (a = 320), but it is not cut
    w = np.array([360.0, 40.0, 0.0, 40.0])
    out, flags = desaturate(w, unit_plant())
    assert out.tobytes() == w.tobytes()
    assert not flags.any()
    # a = 380 is not feasible for any Z in [0, 40]: the largest a is at
    # Z = clip(|X| - |Y|, 0, 40) = 40: min(400 - 80 + 40, 400 - 0 - 40) = 360; then the yaw
    # range at a = 360 is [max(360 - 400 + 80, 0 - 360), min(360 - 80, 400 - 360)] = {40}
    out, flags = desaturate(np.array([380.0, 40.0, 0.0, 40.0]), unit_plant())
    np.testing.assert_allclose(out, [360.0, 40.0, 0.0, 40.0], atol=1e-12)
    assert flags.tolist() == [False, True, False]


def test_all_three_steps_with_an_idle_speed():
    # omega_min = 2 -> lo = 4, hi = 100. X = 200 -> X = 96 (span), Y = 0; with Z in [0, 30]
    # a >= min over Z of max(16 + 192 + Z, 16 + 0 - Z) = 208 (at Z = 0) -> a = 208 (from
    # 100); Z range [max(208 - 400 + 192, 16 + 0 - 208), min(208 - 16 - 192,
    # 400 - 0 - 208)] = [0, 0] -> Z = 0 (from 30)
    out, flags = desaturate(np.array([100.0, 200.0, 0.0, 30.0]), unit_plant(2.0, 10.0))
    np.testing.assert_allclose(out, [208.0, 96.0, 0.0, 0.0], atol=1e-12)
    assert flags.tolist() == [True, True, True]
    np.testing.assert_allclose(rotor_squares(out), [4.0, 52.0, 100.0, 52.0], atol=1e-12)


def test_nan_passes_through():
    out, flags = desaturate(np.array([math.nan, 0.0, 0.0, 0.0]), unit_plant())
    assert math.isnan(out[0])
    assert not flags.any()


def test_random_wrenches_become_achievable_on_the_paper_vehicle():
    veh = load_vehicle("paper").to_params(rotor_limits=True)
    rng = np.random.default_rng(3)
    n = 2000
    w = np.column_stack([rng.uniform(-5, 40, n), rng.uniform(-3, 3, n),
                         rng.uniform(-3, 3, n), rng.uniform(-0.3, 0.3, n)])
    out, flags = desaturate(w, veh)
    omega, sat = wrench_to_rotor_speeds(out, veh)
    assert np.all(omega >= veh.omega_min)
    assert np.all(omega <= veh.omega_max)
    # clipping the achievable wrench changes it only by rounding
    back = rotor_speeds_to_wrench(omega, veh)
    np.testing.assert_allclose(back, out, rtol=0, atol=1e-9)
    # desaturating again changes nothing beyond rounding, and infeasible inputs were flagged
    out2, _ = desaturate(out, veh)
    np.testing.assert_allclose(out2, out, rtol=0, atol=1e-9)
    _, sat_in = wrench_to_rotor_speeds(w, veh)
    assert np.all(flags.any(axis=1) == sat_in.any(axis=1))
    # roll/pitch scaling keeps the torque direction
    rp = flags[:, 0]
    assert rp.any()
    np.testing.assert_allclose(out[rp, 1] * w[rp, 2], out[rp, 2] * w[rp, 1], atol=1e-12)


def test_clip_rotors_is_the_plants_per_rotor_clipping():
    veh = load_vehicle("paper").to_params(rotor_limits=True)
    w = np.array([[9.457, 2.0, 0.0, 0.0], [30.0, 0.0, 0.0, 0.0], [9.457, 0.01, 0.0, 0.0]])
    out, n = clip_rotors(w, veh)
    omega, sat = wrench_to_rotor_speeds(w, veh)
    np.testing.assert_allclose(out, rotor_speeds_to_wrench(omega, veh), rtol=1e-12, atol=1e-12)
    assert n.tolist() == sat.sum(axis=1).tolist()
    assert out[2].tobytes() == w[2].tobytes()  # nothing clipped: unchanged
    # the ideal plant (no bound) clips nothing, as the simulator
    out, n = clip_rotors(w, QuadrotorParams())
    np.testing.assert_array_equal(out, w)
    assert not n.any()


def test_shape_errors():
    with pytest.raises(ValueError, match="wrench"):
        desaturate(np.zeros(3), unit_plant())
    with pytest.raises(ValueError, match="params"):
        desaturate(np.zeros(4), np.zeros(9))
