"""python-control interop: the plant as nlsys, the linearised units, the equivalent PID, margins.

The margins ``iadrc stability`` computes with its own code (numpy/scipy) are checked
here against python-control's ``margin()``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

ct = pytest.importorskip(
    "control", reason="python-control is not installed (the 'control' extra: "
    "pip install 'iadrc[control]')")

from iadrc.analysis import (  # noqa: E402
    check_preset,
    controller_maps,
    linear_unit,
    plant_gain,
)
from iadrc.analysis.loop import (  # noqa: E402
    equivalent_pid,
    equivalent_pid_continuous,
)
from iadrc.control.itd import run_itd  # noqa: E402
from iadrc.interop import control as ic  # noqa: E402
from iadrc.model import derivatives  # noqa: E402
from iadrc.params import QuadrotorParams  # noqa: E402
from iadrc.vocab import DISTURBANCE_NAMES, STATE_NAMES, UNIT_CHANNELS, WRENCH_NAMES  # noqa: E402

T = 0.01
PRESETS = ("paper", "tuned")
CASES = [(p, u) for p in PRESETS for u in UNIT_CHANNELS]
#: frequencies (rad/s) for transfer-function comparisons: below, around and above crossover
OMEGAS = (0.05, 0.5, 2.0, 10.0, 50.0, 150.0, 250.0, 310.0)


def _z(w: float) -> complex:
    return complex(np.exp(1j * w * T))


# -- the plant ------------------------------------------------------------------------
def test_nlsys_dynamics_is_the_projects_derivative():
    rng = np.random.default_rng(13)
    p = QuadrotorParams()
    sys = ic.plant_nlsys(p)
    assert list(sys.state_labels) == list(STATE_NAMES)
    assert list(sys.input_labels) == list(WRENCH_NAMES)
    assert list(sys.output_labels) == list(STATE_NAMES)
    for _ in range(20):
        x = rng.normal(size=12) * np.r_[np.ones(6), 0.4 * np.ones(3), np.ones(3)]
        u = np.r_[p.m * p.g, 0, 0, 0] + rng.normal(size=4) * np.r_[2.0, 0.1, 0.1, 0.05]
        np.testing.assert_array_equal(sys.dynamics(0.0, x, u), derivatives(x, u, p))
        np.testing.assert_array_equal(sys.output(0.0, x, u), x)
    # parameters are the system's params, by their PARAM_INDEX names
    x = rng.normal(size=12) * 0.3
    u = np.array([12.0, 0.01, -0.02, 0.003])
    np.testing.assert_array_equal(sys.dynamics(0.0, x, u, params={"m": 2.0, "Ix": 0.02}),
                                  derivatives(x, u, p.with_changes(m=2.0, Ix=0.02)))
    # wind inputs
    sysd = ic.plant_nlsys(p, disturbance=True)
    assert list(sysd.input_labels) == list(WRENCH_NAMES) + list(DISTURBANCE_NAMES)
    dist = rng.normal(size=6)
    np.testing.assert_array_equal(sysd.dynamics(0.0, x, np.r_[u, dist]),
                                  derivatives(x, u, p, dist))


def test_linearisation_at_hover_is_the_double_integrators_of_plant_gain():
    p = QuadrotorParams()
    sys = ic.plant_nlsys(p)
    x0, u0 = ic.hover(p)
    np.testing.assert_allclose(sys.dynamics(0.0, x0, u0), 0.0, atol=1e-12)  # an equilibrium
    lin = ct.linearize(sys, x0, u0)
    i = {n: k for k, n in enumerate(STATE_NAMES)}
    j = {n: k for k, n in enumerate(WRENCH_NAMES)}
    # unit z: y = h = -z (up), U = f_t: h'' = f_t/m - g, b = 1/m
    assert lin.A[i["z"], i["w"]] == pytest.approx(1.0)
    assert -lin.B[i["w"], j["f_t"]] == pytest.approx(plant_gain("z", p), rel=1e-6)
    # units phi, theta, psi: y'' = tau / I with tau = b l U (phi, theta), d U (psi)
    for unit, rate, tau, scale in (("phi", "p", "tau_x", p.b * p.l),
                                   ("theta", "q", "tau_y", p.b * p.l),
                                   ("psi", "r", "tau_z", p.d)):
        assert lin.A[i[unit], i[rate]] == pytest.approx(1.0)
        assert scale * lin.B[i[rate], j[tau]] == pytest.approx(plant_gain(unit, p), rel=1e-6)
        # the angle's double integrator takes no other input
        others = [k for n, k in j.items() if n != tau]
        np.testing.assert_allclose(lin.B[i[rate], others], 0.0, atol=1e-9)


def test_unit_plant_is_pythoncontrols_zoh_of_the_double_integrator():
    for unit in UNIT_CHANNELS:
        b = plant_gain(unit)
        ref = ct.c2d(ct.ss([[0.0, 1.0], [0.0, 0.0]], [[0.0], [b]], [[1.0, 0.0]], 0.0), T, "zoh")
        got = ic.unit_plant(unit, T)
        assert got.dt == T
        np.testing.assert_allclose(got.A, ref.A, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(got.B, ref.B, rtol=1e-12, atol=1e-18)


# -- the controller -------------------------------------------------------------------
@pytest.mark.parametrize(("preset", "unit"), CASES)
def test_unit_controller_is_the_kernels_linearised(preset, unit):
    lu = linear_unit(preset, unit)
    c = ic.unit_controller(preset, unit, T)
    assert c.dt == T
    assert list(c.input_labels) == [f"{unit}_r", f"{unit}_y"]
    assert list(c.output_labels) == [f"{unit}_U"]
    # the measurement path is exactly the stability check's controller_maps
    az, bz, cu, du = controller_maps(lu.omega_o, lu.b0, lu.kp, lu.kd, T, lu.law, lu.observer)
    np.testing.assert_array_equal(c.A[2:, 2:], az)
    np.testing.assert_array_equal(c.B[2:, 1], bz)
    np.testing.assert_array_equal(c.C[0, 2:], cu)
    assert c.D[0, 1] == du
    assert c.D[0, 0] == 0.0  # the ITD state at k, not r(k), drives U(k)
    # the ITD block, linearised about zero error, against the nonlinear kernel at a small step
    k = np.arange(300)
    r = 1e-6 * np.ones(k.size)
    resp = ct.forced_response(c[0, 0], T=k * T, U=r, X0=0.0, return_x=True)
    itd = run_itd(r, T, *lu.itd)
    np.testing.assert_allclose(resp.states[:2].T, itd, rtol=1e-7, atol=1e-18)


# -- the equivalent PID ---------------------------------------------------------------
@pytest.mark.parametrize(("preset", "unit"), CASES)
def test_equivalent_pid_is_the_controllers_transfer(preset, unit):
    c_y = -ic.unit_controller(preset, unit, T)[0, 1]
    pid = ic.equivalent_pid_tf(preset, unit, T)
    assert pid.tf.dt == T
    for w in OMEGAS:
        a, b = ct.evalfr(c_y, _z(w)), ct.evalfr(pid.tf, _z(w))
        assert abs(a - b) <= 1e-9 * abs(a), (w, a, b)
        assert abs(pid.gains.response(_z(w)) - a) <= 1e-9 * abs(a)


@pytest.mark.parametrize("law", ["standard", "literal"])
@pytest.mark.parametrize(("observer", "wo"), [("current", 300.0), ("current", 40.0),
                                              ("euler", 120.0)])
def test_equivalent_pid_for_every_law_and_observer(law, observer, wo):
    b0, kp, kd = 0.7, 40.0, 11.0
    az, bz, cu, du = controller_maps(wo, b0, kp, kd, T, law, observer)
    c_y = -ct.ss(az, bz[:, None], cu[None, :], [[du]], T)
    pid = equivalent_pid(wo, b0, kp, kd, T, law, observer)
    num, den = pid.coefficients()
    tf = ct.tf(num, den, T)
    for w in OMEGAS:
        a = ct.evalfr(c_y, _z(w))
        assert abs(ct.evalfr(tf, _z(w)) - a) <= 1e-9 * abs(a), (w, a)
    assert pid.lead == (1 if observer == "current" else 0)


def test_equivalent_pid_and_its_continuous_counterpart():
    wo, b0, kp, kd = 120.0, 0.7, 40.0, 11.0
    cont = equivalent_pid_continuous(wo, b0, kp, kd)
    # the continuous closed form is the continuous LESO (eq. 4) with the linear law, eq. (6)
    a = np.array([[-3 * wo, 1, 0], [-3 * wo**2, 0, 1], [-(wo**3), 0, 0]])
    k = np.array([kp, kd, 1.0])
    bu = np.array([0.0, b0, 0.0])
    beta = np.array([3 * wo, 3 * wo**2, wo**3])
    # z' = (A - beta C) z + beta y + B b0 U,  U = -(K z)/b0
    c_y = ct.ss(a - np.outer(bu, k) / b0, beta[:, None], (k / b0)[None, :], 0.0)
    for w in OMEGAS:
        s = 1j * w
        ref = ct.evalfr(c_y, s)
        assert abs(cont.response(s) - ref) <= 1e-9 * abs(ref)
    # forward Euler: exactly the continuous form at s = (z - 1)/T
    eu = equivalent_pid(wo, b0, kp, kd, T, observer="euler")
    assert (eu.p_gain, eu.i_gain, eu.d_gain) == pytest.approx(
        (cont.p_gain, cont.i_gain, cont.d_gain), rel=1e-12)
    for w in OMEGAS:
        z = _z(w)
        assert eu.response(z) == pytest.approx(cont.response((z - 1) / T), rel=1e-12)
    # the current estimator tends to it as w_o T -> 0
    cur = equivalent_pid(wo, b0, kp, kd, 1e-6, observer="current")
    assert (cur.p_gain, cur.i_gain, cur.d_gain) == pytest.approx(
        (cont.p_gain, cont.i_gain, cont.d_gain), rel=1e-3)


# -- the loop and its margins ---------------------------------------------------------
@pytest.mark.parametrize(("preset", "unit"), CASES)
def test_loop_forms_agree(preset, unit):
    ss, tf = ic.loop_ss(preset, unit, T), ic.loop_tf(preset, unit, T)
    assert ss.dt == tf.dt == T
    for w in OMEGAS:
        a = ct.evalfr(ss, _z(w))
        # polyval in z near the triple pole at z = 1 loses about eps / (w T)^3
        tol = 1e-9 if w >= 2.0 else 1e-5
        assert abs(ct.evalfr(tf, _z(w)) - a) <= tol * abs(a), (w, a)


@pytest.fixture(scope="module")
def reports():
    return {p: {r.unit: r for r in check_preset(p, T=T)} for p in PRESETS}


def _phase_crossover(loop, w: float) -> complex | None:
    """L at w if w is a phase crossover of ``loop`` (python-control's evaluation), else None."""
    v = complex(ct.evalfr(loop, _z(w)))
    return v if v.real < 0 and abs(v.imag) <= 1e-8 * abs(v) else None


def _gain_crossover(loop, w: float) -> complex | None:
    v = complex(ct.evalfr(loop, _z(w)))
    return v if abs(abs(v) - 1.0) <= 1e-8 else None


@pytest.mark.parametrize(("preset", "unit"), CASES)
def test_margins_match_pythoncontrols_margin(preset, unit, reports):
    r = reports[preset][unit]
    loop = ic.loop_ss(preset, unit, T)  # the kernels' matrices, exact evalfr
    # the project's crossovers are crossovers in python-control's own evaluation
    v = _phase_crossover(loop, r.gain_margin_omega)
    assert v is not None
    assert -20 * math.log10(abs(v)) == pytest.approx(r.gain_margin_db, rel=1e-9, abs=1e-9)
    v = _gain_crossover(loop, r.phase_margin_omega)
    assert v is not None
    assert math.degrees(np.angle(v)) % 360 - 180 == pytest.approx(r.phase_margin_deg, rel=1e-9)

    gm, pm, wg, wp = ct.margin(ic.loop_tf(preset, unit, T))
    assert wg == pytest.approx(r.gain_margin_omega, rel=1e-6)
    # python-control evaluates L at the root z of its crossing polynomial, which is off the
    # unit circle by ~1e-6; near the triple pole at z = 1 (w T < 0.05, the paper's attitude
    # units) that moves |L| by ~1e-6 relative
    tol = 1e-9 if wg * T > 0.05 else 1e-4
    assert 20 * math.log10(gm) == pytest.approx(r.gain_margin_db, rel=tol, abs=tol)
    # its |L| = 1 polynomial has that pole squared (a 6-fold root at z = 1): the crossovers
    # it finds there are off; elsewhere it agrees to rounding
    if _gain_crossover(loop, wp) is not None:
        assert pm == pytest.approx(r.phase_margin_deg, rel=1e-9, abs=1e-9)
        assert wp == pytest.approx(r.phase_margin_omega, rel=1e-9)
    else:
        assert preset == "paper"
        assert unit != "z"


@pytest.mark.parametrize(("preset", "unit"), CASES)
def test_margins_match_pythoncontrols_margin_on_its_frequency_response(preset, unit, reports):
    r = reports[preset][unit]
    omega = np.geomspace(1e-2, math.pi / T * (1 - 1e-6), 20000)
    frd = ct.frd(ic.loop_ss(preset, unit, T), omega)
    gm, pm, wg, wp = ct.margin(frd)
    assert 20 * math.log10(gm) == pytest.approx(r.gain_margin_db, rel=1e-6, abs=1e-6)
    assert pm == pytest.approx(r.phase_margin_deg, rel=1e-6, abs=1e-6)
    assert wg == pytest.approx(r.gain_margin_omega, rel=1e-6)
    assert wp == pytest.approx(r.phase_margin_omega, rel=1e-6)


def test_margin_figures_of_the_shipped_presets(reports):
    """The figures docs/guide/interop.md quotes (rounded); tuned: every unit > 2 dB and > 20 deg."""
    tuned = reports["tuned"]
    assert all(r.gain_margin_db > 2.0 and r.phase_margin_deg > 20.0 for r in tuned.values())
    paper = reports["paper"]
    assert paper["theta"].phase_margin_deg < 0.0  # the unit the stability check refuses
    assert paper["phi"].gain_margin_db < 0.0  # conditionally stable: gain reduction margin
