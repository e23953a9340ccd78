"""The actuator options in closed loop with the simulator: ITD start, applied observer input,
anti-windup, the priority mixer against the paper vehicle's rotor limits.
"""

from __future__ import annotations

import math

import numpy as np

from iadrc.conditions import load_vehicle
from iadrc.control import build_controller, make_controller, preset_with
from iadrc.control import layout as L
from iadrc.model import wrench_to_rotor_speeds
from iadrc.sim import simulate

T = 0.01
VEH = load_vehicle("paper")
PLANT = VEH.to_params(rotor_limits=True)


def _step(alt, dur):
    ref = np.zeros((int(round(dur / T)) + 1, 6))
    ref[:, 2] = alt
    return ref


def _run(kind, pre, ref, limited):
    ctl = build_controller(kind, pre, T=T, vehicle=VEH if limited else None)
    return simulate(ctl, duration=(ref.shape[0] - 1) * T, T=T, references=ref,
                    params=PLANT if limited else None)


def test_itd_start_output_smooths_a_step_at_t0():
    # today (itd_start = "reference") the ITD starts AT the 1 m reference: the NLPD sees
    # the whole step at once and the z command peaks at 244 N (26x the weight, 9.46 N)
    ref = _step(1.0, 2.0)
    peaks = {}
    for start in ("reference", "output"):
        res = _run("iadrc", preset_with("tuned", "iadrc", {"options.itd_start": start}),
                   ref, limited=False)
        assert res.status[0] == 0
        peaks[start] = res.commands[0, :, 0].max()
        h = -res.states[0, :, 2]
        assert abs(h[-1] - 1.0) < 0.01
    assert peaks["reference"] > 200.0
    assert peaks["output"] < 80.0  # measured 62 N


def test_priority_mixer_returns_achievable_wrenches_and_applied_input_stops_the_overshoot():
    # tuned IADRC, 1 m step, paper vehicle (thrust-to-weight 2.5): with the commanded
    # input the LESO's z3 absorbs the clipping and the altitude overshoots > 100 %
    ref = _step(1.0, 4.0)
    over = {}
    for obs in ("commanded", "applied"):
        pre = preset_with("tuned", "iadrc", {"options.mixer": "priority",
                                             "options.observer_input": obs})
        res = _run("iadrc", pre, ref, limited=True)
        assert res.status[0] == 0
        h = -res.states[0, :, 2]
        over[obs] = h.max() - 1.0
        omega, _ = wrench_to_rotor_speeds(res.commands[0], PLANT)
        assert omega.max() <= PLANT.omega_max * (1 + 1e-9)
        assert res.commands[0, :, 0].max() <= 4 * PLANT.b * PLANT.omega_max**2 * (1 + 1e-12)
    assert over["commanded"] > 1.0
    assert over["applied"] < 0.1  # measured 2.8 %


def test_applied_input_is_what_the_leso_predicts_with():
    # one step in saturation: the z unit asks more than the rotors give; the current
    # estimator's prediction zs2(k+1) = z2 + T (z3 + b0 u) must use u = f_applied - m g
    pre = preset_with("tuned", "iadrc", {"options.mixer": "priority",
                                         "options.observer_input": "applied"})
    ctl = make_controller("iadrc", pre, T=T, vehicle=VEH)
    x = np.zeros(12)
    ref = np.array([0.0, 0.0, 3.0, 0.0, 0.0, 0.0])
    ctl.reset(x, ref)  # the ITD starts at the 3 m reference: the unit asks a lot at once
    cmd = ctl.step(x, ref)
    sig = ctl.signals
    f_max = 4 * PLANT.b * PLANT.omega_max**2
    assert sig["z.U"] > f_max  # the unit asked more
    assert cmd[0] == f_max or math.isclose(cmd[0], f_max, rel_tol=1e-12)
    b0 = ctl.params[L.UNIT_OFF + L.I_B0]
    u_used = (ctl.state[L.S_Z + 1] - sig["z.z2"] - T * sig["z.z3"]) / (T * b0)
    assert math.isclose(u_used, cmd[0] - PLANT.m * PLANT.g, rel_tol=1e-9)


def test_clamp_anti_windup_stops_the_integrator_winding_in_saturation():
    # tuned LPID, 1 m altitude step, paper vehicle, priority mixer. Hand bound: the
    # climb is at most a_max = (f_max - m g)/m = 14.71 m/s^2, so the error stays above
    # 1 - a_max t^2/2 until t_min = sqrt(2/a_max) = 0.369 s and a free-running integrator
    # has collected at least (2/3) t_min = 0.246 m s by the crossing. With no steady
    # integral (the hover thrust is fed forward) that must be unwound by an equal area of
    # overshoot. A clamped integrator holds while the thrust is capped, so its crossing
    # integral and overshoot area are a fraction of that.
    f_max = 4 * PLANT.b * PLANT.omega_max**2
    a_max = (f_max - PLANT.m * PLANT.g) / PLANT.m
    t_min = math.sqrt(2.0 / a_max)
    bound = 2.0 / 3.0 * t_min
    assert math.isclose(bound, 0.246, abs_tol=1e-3)
    ref = _step(1.0, 5.0)
    out = {}
    for aw in ("none", "clamp"):
        pre = preset_with("tuned", "lpid", {"options.mixer": "priority",
                                            "options.anti_windup": aw})
        res = _run("lpid", pre, ref, limited=True)
        assert res.status[0] == 0
        h = -res.states[0, :, 2]
        kc = int(np.argmax(h >= 1.0))
        ctl = make_controller("lpid", pre, T=T, vehicle=VEH)
        ctl.reset(res.states[0, 0], ref[0])
        ints = np.empty(ref.shape[0])
        held = []
        for k in range(ref.shape[0]):
            sat, before = ctl.state[L.A_SAT], ctl.state[L.S_INT]
            ctl.step(res.states[0, k], ref[k])
            ints[k] = ctl.state[L.S_INT]
            if sat > 0 and ref[k, 2] - h[k] > 0:
                held.append(ints[k] == before)
        area = np.clip(h - 1.0, 0.0, None).sum() * T
        out[aw] = (ints[kc], area, h.max() - 1.0, held)
    i_none, area_none, os_none, _ = out["none"]
    i_clamp, area_clamp, os_clamp, held = out["clamp"]
    assert i_none >= 0.95 * bound
    assert area_none >= 0.8 * bound
    assert held
    assert all(held)
    assert i_clamp <= 0.5 * bound
    assert area_clamp <= 0.5 * bound
    assert os_none > 0.4
    assert os_clamp < 0.5 * os_none
