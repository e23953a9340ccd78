"""Readings of docs/readings.md that no other test pins (each test names its anchor)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid

from iadrc.params import QuadrotorParams
from iadrc.presets import load_preset
from iadrc.scenarios import list_scenarios, load_scenario
from iadrc.sim import simulate
from iadrc.study import case_terms, run_study
from iadrc.vocab import UNIT_CHANNELS

# Table 4 of the paper (k_P, k_D, k_I per unit z, phi, theta, psi), typed in from the text.
TABLE4 = {"kp": (67.599, 1.090, 1.280, 1.406), "kd": (11.718, 0.068, 0.110, 0.230),
          "ki": (76.339, 0.560, 0.803, 1.424)}


def test_paper_nlpid_small_signal_gains_are_table_4():
    """docs/readings.md#baselines: k_i1 + k_i2 / 2 of each NLPID term is Table 4's gain.

    The eq. (5) law's small-error gain is k_i1 + k_i2 / 2 (with mu = alpha = 1), so the
    provisional NLPID starts as the paper's linear PID near the setpoint.
    """
    p = load_preset("paper")
    for c, ch in enumerate(UNIT_CHANNELS):
        u = p.nlpid[ch]
        for (a, b), key in (((u.k11, u.k12), "kp"), ((u.k21, u.k22), "kd"),
                            ((u.k31, u.k32), "ki")):
            assert a + b / 2 == pytest.approx(TABLE4[key][c], rel=2e-3), (ch, key)
        assert (u.mu1, u.mu2, u.mu3, u.alpha1, u.alpha2, u.alpha3) == (1.0,) * 6


@pytest.fixture(scope="module")
def disturbance_case():
    study = run_study(["disturbance"], ["tuned"], kinds=("iadrc", "lpid"))
    return study.scenarios["disturbance"], study.result("tuned", "disturbance", "iadrc")


def test_opi_effort_terms_are_the_applied_wrench(disturbance_case):
    """docs/readings.md#study-cases: USQR and UABS integrate f_t - m g (N) and the torques (N m).

    Reference: trapezoid integrals written here from the recorded wrench, not u_NLPD.
    """
    sc, res = disturbance_case
    terms = case_terms(sc, res, 0)
    t = res.t
    m_g = sc.plant.m * sc.plant.g
    for j, ch in enumerate(UNIT_CHANNELS):
        u = res.commands[0, :, j] - (m_g if ch == "z" else 0.0)
        assert terms[ch]["usqr"] == pytest.approx(trapezoid(u**2, t), rel=1e-9), ch
        assert terms[ch]["uabs"] == pytest.approx(trapezoid(np.abs(u), t), rel=1e-9), ch
        # and not the feedback output u_NLPD of the unit (a different signal and unit)
        u0 = res.signal(f"{ch}.u0")[0]
        assert abs(trapezoid(u0**2, t) - terms[ch]["usqr"]) > 1e-3 * terms[ch]["usqr"], ch


def test_unit_signals_map_to_the_wrench_as_read(disturbance_case):
    """docs/readings.md#control-signal-units: f_t = U_z, tau_x,y = b l U, tau_z = d U."""
    sc, res = disturbance_case
    p = sc.plant
    U = {ch: res.signal(f"{ch}.U")[0] for ch in UNIT_CHANNELS}
    w = res.commands[0]
    np.testing.assert_allclose(w[:, 0], U["z"], rtol=1e-12)
    np.testing.assert_allclose(w[:, 1], p.b * p.l * U["phi"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(w[:, 2], p.b * p.l * U["theta"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(w[:, 3], p.d * U["psi"], rtol=1e-9, atol=1e-12)


def test_ideal_default_applies_a_wrench_that_needs_negative_rotor_speed_squared():
    """docs/readings.md#actuator-limits: the default plant (the paper's world) is unlimited."""
    p = QuadrotorParams()
    # 1.2 N m of roll torque at hover thrust needs Omega_1^2 < 0 (tau_x = b l (O3^2 - O1^2))
    hover_sq = p.m * p.g / (4 * p.b)
    assert 1.2 / (2 * p.b * p.l) > hover_sq
    wrench = [p.m * p.g, 1.2, 0.0, 0.0]
    res = simulate(lambda t, x, ref: wrench, duration=0.02, x0=np.r_[0, 0, -1.0, np.zeros(9)])
    np.testing.assert_array_equal(res.commands[0, 0], wrench)
    assert res.n_saturated[0] == 0
    for sc in list_scenarios():
        assert sc.plant.omega_min == 0.0, sc.name
        assert sc.plant.omega_max is None, sc.name
    assert load_scenario("tracking").plant == p


def test_the_paper_disturbance_is_beyond_the_paper_vehicles_rotors():
    """docs/readings.md#realistic-world: no controller can hold 0.5 N m on all three axes."""
    from iadrc.conditions import load_vehicle
    from iadrc.control.mixer import desaturate

    veh = load_vehicle("paper")
    f, tau = veh.m * veh.g, 0.5
    # independent closed form: the rotor that must hold both opposing torques
    x = tau / (veh.b * veh.l)             # s3 - s1 (and s4 - s2)
    z = tau / veh.d                       # (s2 + s4) - (s1 + s3)
    total = f / veh.b                     # s1 + s2 + s3 + s4 at hover thrust
    s1 = (total - z) / 4.0 - x / 2.0
    assert s1 < 0.0                       # infeasible at hover thrust with Omega^2 >= 0
    needed = veh.b * (z + 2.0 * x)        # thrust at which s1 = 0 becomes possible
    assert needed == pytest.approx(11.35, abs=0.01)
    assert needed > f * 1.19
    # the priority mixer keeps roll and pitch and gives up yaw
    got, flags = desaturate(np.array([f, -tau, -tau, -tau]), veh.to_params(rotor_limits=True))
    assert list(flags) == [False, False, True]
    np.testing.assert_allclose(got[:3], [f, -tau, -tau], rtol=1e-12)
    assert abs(got[3]) < tau
    # the yaw torque it keeps: s1 = 0 with the others as the closed form gives
    assert abs(got[3]) == pytest.approx(veh.d * (total - 2.0 * x), rel=1e-9)
