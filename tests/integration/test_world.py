"""The realistic plant pipeline (iadrc.sim.world) against closed forms and hand-computed cases.

Rotors and motors, faults, drag in wind, the ground, sensors in the loop, the
paper's world reproduced bit for bit, and determinism across batch layouts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from iadrc.conditions import Conditions, load_conditions, load_vehicle
from iadrc.conditions.schema import (
    Actuators,
    Ground,
    LossOfEffectiveness,
    Sensors,
    StuckRotor,
    Wind,
)
from iadrc.control import build_controller
from iadrc.scenarios import load_scenario
from iadrc.sim import simulate
from iadrc.sim.controller import CompiledController, open_loop_rotor_controller

PAPER = load_vehicle("paper")
HOVER = PAPER.hover_rotor_speed


@njit(cache=True)
def _wrench_step(t, x, ref, cstate, cparams, cmd, sig):  # pragma: no cover - compiled
    for i in range(4):
        cmd[i] = cparams[i]


def constant_wrench(w) -> CompiledController:
    """A controller that always commands the wrench ``w`` (N, N m)."""
    return CompiledController(_wrench_step, np.asarray(w, dtype=float)[None, :],
                              lambda x0, r0: np.zeros((x0.shape[0], 1)), (), "constant")


def world(**kw) -> Conditions:
    return Conditions(name="test", **kw)


def rotors(omega_before, omega_after, t_switch, vehicle=PAPER):
    return open_loop_rotor_controller(omega_before, omega_after, t_switch,
                                      params=vehicle.to_params())


# --- motors ------------------------------------------------------------------------------


@pytest.mark.parametrize(("before", "after", "tau_name"), [(175.0, 220.0, "tau_up"),
                                                            (220.0, 150.0, "tau_down")])
def test_first_order_motor_step_response_matches_closed_form(before, after, tau_name):
    veh = PAPER.with_changes(tau_up=0.01, tau_down=0.03)
    tau = getattr(veh, tau_name)
    res = simulate(rotors([before] * 4, [after] * 4, 0.5, veh), duration=1.0, x0=_high(),
                   vehicle=veh, conditions=world(actuators=Actuators("motor")))
    t = res.t
    om = res.rotor_speeds[0, :, 0]
    expected = np.where(t <= 0.5 + 1e-12, before,
                        after + (before - after) * np.exp(-(t - 0.5) / tau))
    np.testing.assert_allclose(om, expected, rtol=1e-7)
    # the wrench the rotors apply at each instant is eq. (1) of the lagged speeds
    np.testing.assert_allclose(res.commands[0, :, 0], 4 * veh.b * om**2, rtol=1e-12)
    # the controller's command jumps at once
    np.testing.assert_allclose(res.commanded[0, -1, 0], 4 * veh.b * after**2, rtol=1e-12)


def test_motor_lag_is_exact_at_a_coarse_step_and_drives_the_climb_in_closed_form():
    """The lag is solved in closed form over each sub-step: exact even at h = T = tau / 0.5
    (RK4 on the lag would give exp(-2) ~ 1/3 there), and every RK4 stage of eq. (2) gets
    the thrust of the rotor speeds at its own time: the vertical speed follows the closed
    form w(s) = w0 + g s - 4 b / m [a^2 s + 2 a D tau (1 - e^(-s/tau)) + D^2 tau / 2
    (1 - e^(-2 s/tau))] with omega = a + D e^(-s/tau) (level, equal rotors: no torque)."""
    tau, t_s, before, after = 0.005, 0.2, 175.0, 230.0
    veh = PAPER.with_changes(tau_up=tau)
    cond = world(actuators=Actuators("motor"))
    coarse = simulate(rotors([before] * 4, [after] * 4, t_s, veh), duration=0.4, x0=_high(),
                      T=0.01, h=0.01, vehicle=veh, conditions=cond)
    t = coarse.t
    s = np.clip(t - t_s, 0.0, None)
    a, dlt = after, before - after
    omega = np.where(t <= t_s + 1e-12, before, a + dlt * np.exp(-s / tau))
    np.testing.assert_allclose(coarse.rotor_speeds[0, :, 0], omega, rtol=1e-12)
    fine = simulate(rotors([before] * 4, [after] * 4, t_s, veh), duration=0.4, x0=_high(),
                    T=0.01, h=0.0005, vehicle=veh, conditions=cond)
    k4 = 4 * veh.b / veh.m
    w0 = (veh.g - k4 * before**2) * t_s
    climb = (a * a * s + 2 * a * dlt * tau * (1 - np.exp(-s / tau))
             + dlt * dlt * tau / 2 * (1 - np.exp(-2 * s / tau)))
    w = np.where(t <= t_s + 1e-12, (veh.g - k4 * before**2) * t, w0 + veh.g * s - k4 * climb)
    transient = k4 * (2 * a * abs(dlt) * tau + dlt * dlt * tau / 2)   # m/s the lag is worth
    assert np.abs(fine.states[0, :, 5] - w).max() < 1e-6 * transient
    assert np.abs(fine.states[0, :, 6:12]).max() < 1e-12             # level, no rotation


def test_limited_rotors_clip_to_the_bounds_and_never_push_negative():
    cond = world(actuators=Actuators("limited"))
    up = simulate(constant_wrench([100.0, 0, 0, 0]), duration=0.05, x0=_high(),
                  vehicle=PAPER, conditions=cond)
    np.testing.assert_allclose(up.rotor_speeds[0, 0], [PAPER.omega_max] * 4, rtol=1e-12)
    assert up.commands[0, 0, 0] == pytest.approx(4 * PAPER.b * PAPER.omega_max**2, rel=1e-12)
    assert up.n_saturated[0] == 6
    down = simulate(constant_wrench([-5.0, 0, 0, 0]), duration=0.05, x0=_high(),
                    vehicle=PAPER, conditions=cond)
    assert np.all(down.rotor_speeds[0] == 0.0)
    assert np.all(down.commands[0, :, 0] == 0.0)
    # ideal actuators apply the negative thrust (the paper's world)
    ideal = simulate(constant_wrench([-5.0, 0, 0, 0]), duration=0.05, x0=_high(),
                     vehicle=PAPER, conditions="ideal")
    assert ideal.commands[0, 0, 0] == -5.0


def test_torque_beyond_the_rotors_is_clipped_per_rotor_by_hand():
    # hover thrust with a roll torque needing s3 - s1 = tau/(b l) beyond the range
    f = PAPER.hover_thrust
    tau = 2.0
    res = simulate(constant_wrench([f, tau, 0, 0]), duration=0.02, x0=_high(),
                   vehicle=PAPER, conditions=world(actuators=Actuators("limited")))
    s = f / (4 * PAPER.b)
    x = tau / (PAPER.b * PAPER.l)
    s1, s3 = s - x / 2, s + x / 2
    s1c, s3c = max(s1, 0.0), min(s3, PAPER.omega_max**2)
    np.testing.assert_allclose(res.rotor_speeds[0, 0], np.sqrt([s1c, s, s3c, s]), rtol=1e-12)
    expected_tau = PAPER.b * PAPER.l * (s3c - s1c)
    assert res.commands[0, 0, 1] == pytest.approx(expected_tau, rel=1e-12)
    assert expected_tau < tau


# --- faults ------------------------------------------------------------------------------


def test_loss_of_effectiveness_scales_one_rotors_thrust_and_drag_torque():
    om = np.array([170.0, 180.0, 190.0, 200.0])
    cond = world(actuators=Actuators("limited"),
                 faults=(LossOfEffectiveness(rotor=1, time=0.1, remaining=0.5),))
    res = simulate(rotors(om, om, 1e9), duration=0.2, x0=_high(), vehicle=PAPER, conditions=cond)
    s = om**2
    b, d, bl = PAPER.b, PAPER.d, PAPER.b * PAPER.l
    before = [b * s.sum(), bl * (s[2] - s[0]), bl * (s[3] - s[1]), d * (s[1] + s[3] - s[0] - s[2])]
    e = np.array([0.5, 1, 1, 1]) * s
    after = [b * e.sum(), bl * (e[2] - e[0]), bl * (e[3] - e[1]), d * (e[1] + e[3] - e[0] - e[2])]
    np.testing.assert_allclose(res.commands[0, 9], before, rtol=1e-12)
    np.testing.assert_allclose(res.commands[0, 10], after, rtol=1e-12)   # t = 0.1 s
    np.testing.assert_allclose(res.commands[0, -1], after, rtol=1e-12)


@pytest.mark.parametrize("speed", ["current", 120.0])
def test_stuck_rotor_holds_its_speed_whatever_is_commanded(speed):
    veh = PAPER.with_changes(tau_up=0.02)
    cond = world(actuators=Actuators("motor"),
                 faults=(StuckRotor(rotor=3, time=0.3, speed=speed),))
    res = simulate(rotors([175.0] * 4, [230.0] * 4, 0.2, veh), duration=1.0, x0=_high(),
                   vehicle=veh, conditions=cond)
    om = res.rotor_speeds[0]
    k = 30   # t = 0.3 s: the rotor has moved from 175 towards 230 for 0.1 s
    held = 230.0 - 55.0 * math.exp(-0.1 / 0.02) if speed == "current" else 120.0
    assert om[k, 2] == pytest.approx(held, rel=1e-6)
    end = res.valid(0).stop          # the unbalanced vehicle may tip over: its valid samples
    assert end > k + 10
    assert np.all(om[k:end, 2] == om[k, 2])
    free = 230.0 - 55.0 * np.exp(-(res.t[k:end] - 0.2) / 0.02)   # the others follow their command
    np.testing.assert_allclose(om[k:end, 0], free, rtol=1e-6)


# --- drag in wind ------------------------------------------------------------------------


def test_drag_in_a_steady_wind_by_hand():
    veh = load_vehicle("hummingbird")
    wind = (2.0, 0.0, 0.0)       # towards north: the air moves +x past a level vehicle at rest
    cond = world(wind=Wind(steady=wind), actuators=Actuators("limited"))
    res = simulate(constant_wrench([veh.hover_thrust, 0, 0, 0]), duration=0.02, x0=_high(),
                   vehicle=veh, conditions=cond)
    v_rel = -2.0                 # the vehicle relative to the air, body x
    fx = -(veh.c_lin[0] + veh.c_quad[0] * 2.0) * v_rel
    np.testing.assert_allclose(res.disturbances[0, 0, :3], [fx, 0.0, 0.0], atol=1e-15)
    # the drag accelerates the vehicle downwind: u grows like fx / m at first
    assert res.states[0, 1, 3] == pytest.approx(fx / veh.m * 0.01, rel=1e-2)


def test_zero_drag_means_no_wind_force():
    cond = world(wind=Wind(steady=(5.0, 0.0, 0.0)), actuators=Actuators("limited"))
    res = simulate(constant_wrench([PAPER.hover_thrust, 0, 0, 0]), duration=0.05, x0=_high(),
                   vehicle=PAPER, conditions=cond)
    assert np.all(res.disturbances[0, :, :3] == 0.0)
    assert np.all(res.states[0, :, 3:5] == 0.0)


# --- ground ------------------------------------------------------------------------------


def _high(alt=10.0):
    x0 = np.zeros(12)
    x0[2] = -alt
    return x0


def test_falling_fast_onto_the_ground_ends_with_ground_impact_never_underground():
    cond = world(ground=Ground(enabled=True, max_impact_speed=1.0))
    res = simulate(constant_wrench([0, 0, 0, 0]), duration=3.0, x0=_high(5.0),
                   vehicle=PAPER, conditions=cond)
    assert res.status_name(0).startswith("ground_impact")
    t_fall = math.sqrt(2 * 5.0 / PAPER.g)
    assert res.stop_time[0] == pytest.approx(math.ceil(t_fall / 0.01) * 0.01, abs=0.011)
    assert np.nanmax(res.states[0, :, 2]) <= 0.0
    assert res.final_state[0, 2] == 0.0


def test_a_slow_touch_down_rests_on_the_ground():
    cond = world(ground=Ground(enabled=True, max_impact_speed=1.0))
    drop = 0.02                  # m: touch-down at sqrt(2 g 0.02) = 0.63 m/s < 1 m/s
    res = simulate(constant_wrench([0, 0, 0, 0]), duration=1.0, x0=_high(drop),
                   vehicle=PAPER, conditions=cond)
    assert res.status_name(0) == "ok"
    assert np.all(res.states[0, :, 2] <= 0.0)
    assert res.final_state[0, 2] == 0.0
    assert np.all(res.final_state[0, 3:6] == 0.0)


def test_without_a_ground_the_paper_world_falls_through_zero():
    res = simulate(constant_wrench([0, 0, 0, 0]), duration=1.0, x0=_high(0.02),
                   vehicle=PAPER, conditions="ideal")
    assert res.final_state[0, 2] > 1.0


# --- sensors in the loop ------------------------------------------------------------------


def test_measurement_noise_statistics_in_the_loop():
    std = np.zeros(12)
    std[6] = 0.01                # phi, rad
    cond = world(sensors=Sensors(profile="custom", noise_std=tuple(std)))
    res = simulate(constant_wrench([PAPER.hover_thrust, 0, 0, 0]), duration=20.0, x0=_high(),
                   vehicle=PAPER, conditions=cond)
    e = res.measurements[0, :, 6] - res.states[0, :, 6]
    n = e.size
    assert abs(e.mean()) < 4 * 0.01 / math.sqrt(n)
    assert e.std() == pytest.approx(0.01, rel=4 / math.sqrt(2 * n))
    lag1 = np.corrcoef(e[:-1], e[1:])[0, 1]
    assert abs(lag1) < 4 / math.sqrt(n)
    # the other channels are exact and the controller saw the measurement
    np.testing.assert_array_equal(res.measurements[0, :, 7], res.states[0, :, 7])


def test_sensor_delay_and_bias_in_the_loop():
    bias = np.zeros(12)
    bias[2] = 0.1
    cond = world(sensors=Sensors(profile="custom", bias=tuple(bias), delay=3))
    res = simulate(rotors([170.0] * 4, [170.0] * 4, 1e9), duration=1.0, x0=_high(),
                   vehicle=PAPER, conditions=cond)
    z = res.states[0, :, 2]
    np.testing.assert_allclose(res.measurements[0, 3:, 2], z[:-3] + 0.1, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.measurements[0, :3, 2], z[0] + 0.1, atol=1e-15)


# --- the paper's world, and determinism ----------------------------------------------------


def _tracking():
    sc = load_scenario("tracking")
    ctrl = build_controller("lpid", "tuned", T=sc.T, plant=sc.plant)
    return sc, ctrl


def test_ideal_conditions_reproduce_the_paper_loop_bit_for_bit():
    sc, ctrl = _tracking()
    kw = dict(duration=10.0, x0=sc.initial_states(), references=sc.references()[:, :1001])
    a = simulate(ctrl, **kw)
    b = simulate(ctrl, vehicle="paper", conditions="ideal", **kw)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.commands, b.commands)
    assert b.rotor_speeds is None


def test_the_realistic_pipeline_with_identity_stages_is_the_paper_loop():
    # a ground that is never reached makes the run take the realistic loop, whose
    # stages are then identities: the numbers must be the paper loop's exactly
    sc, ctrl = _tracking()
    x0 = sc.initial_states().copy()
    x0[:, 2] = -50.0
    refs = sc.references()[:, :1001].copy()
    refs[:, :, 2] += 50.0
    kw = dict(duration=10.0, x0=x0, references=refs)
    a = simulate(ctrl, **kw)
    b = simulate(ctrl, vehicle="paper", conditions=world(ground=Ground(enabled=True)), **kw)
    assert b.rotor_speeds is not None            # it did take the realistic loop
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.commands, b.commands)
    np.testing.assert_array_equal(b.measurements, b.states)


def test_a_realistic_run_is_the_same_alone_and_in_a_batch():
    veh = load_vehicle("hummingbird").with_changes(motor_noise_std=5.0)
    cond = load_conditions("realistic")
    ctrl = constant_wrench([veh.hover_thrust, 0.001, 0, 0])
    kw = dict(duration=2.0, x0=_high(), vehicle=veh, conditions=cond)
    batch = simulate(replace_rows(ctrl, 6), run_ids=np.arange(6), **kw)
    alone = simulate(ctrl, run_ids=[4], **kw)
    np.testing.assert_array_equal(batch.states[4], alone.states[0])
    np.testing.assert_array_equal(batch.measurements[4], alone.measurements[0])
    np.testing.assert_array_equal(batch.rotor_speeds[4], alone.rotor_speeds[0])
    # different runs see different noise; the same id the same
    assert not np.array_equal(batch.measurements[3], batch.measurements[4])
    twin = simulate(replace_rows(ctrl, 2), run_ids=[4, 4], **kw)
    np.testing.assert_array_equal(twin.states[0], twin.states[1])


def replace_rows(ctrl: CompiledController, n: int) -> CompiledController:
    from dataclasses import replace
    return replace(ctrl, params=np.repeat(ctrl.params, n, axis=0))


def test_the_ground_plane_can_sit_below_the_origin():
    cond = world(ground=Ground(enabled=True, max_impact_speed=1.0, altitude=-2.0))
    res = simulate(constant_wrench([0, 0, 0, 0]), duration=2.0, x0=_high(0.0),
                   vehicle=PAPER, conditions=cond)
    # from altitude 0 it falls 2 m onto the plane at sqrt(2 g 2) = 6.3 m/s: a crash at z = 2
    assert res.status_name(0).startswith("ground_impact")
    assert res.final_state[0, 2] == 2.0
    assert np.nanmax(res.states[0, :, 2]) <= 2.0
    t_fall = math.sqrt(2 * 2.0 / PAPER.g)
    assert t_fall <= res.stop_time[0] <= t_fall + 0.011


def test_a_realistic_batch_is_the_same_on_one_thread_and_on_all():
    import numba

    veh = load_vehicle("hummingbird").with_changes(motor_noise_std=5.0)
    ctrl = replace_rows(constant_wrench([veh.hover_thrust, 0.001, 0, 0]), 5)
    kw = dict(duration=1.0, x0=_high(), vehicle=veh, conditions=load_conditions("realistic"))
    many = simulate(ctrl, **kw)
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        one = simulate(ctrl, **kw)
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(many.states, one.states)
    np.testing.assert_array_equal(many.measurements, one.measurements)


def test_a_random_walk_bias_grows_with_its_intensity_per_second():
    # a conditions file gives walk intensities in unit/sqrt(s): after t seconds the
    # walk's standard deviation is walk_std sqrt(t), whatever the control period
    walk = np.zeros(12)
    walk[8] = 0.01                                   # psi, rad/sqrt(s)
    cond = world(sensors=Sensors(profile="custom", walk_std=tuple(walk)))
    n = 400
    x0 = np.tile(_high(), (n, 1))
    res = simulate(replace_rows(constant_wrench([PAPER.hover_thrust, 0, 0, 0]), n),
                   duration=4.0, x0=x0, vehicle=PAPER, conditions=cond)
    drift = res.measurements[:, -1, 8] - res.states[:, -1, 8]
    expected = 0.01 * math.sqrt(4.0 - 0.01)          # 399 increments of sqrt(T) each
    assert drift.std() == pytest.approx(expected, rel=4 / math.sqrt(2 * n))
    assert abs(drift.mean()) < 4 * expected / math.sqrt(n)
