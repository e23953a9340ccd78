"""Stability analysis: Theorems 1-2, the discrete observer and the sampled-data closed loop."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from iadrc.analysis import (
    check_preset,
    check_unit,
    closed_loop_matrix,
    observer_betas,
    observer_matrix,
    pd_ranges,
    plant_gain,
    plant_zoh,
    routh_hurwitz_3,
)
from iadrc.cli import main
from iadrc.commands.stability import JSON_KEYS, format_report
from iadrc.control.iadrc import iadrc_step
from iadrc.control.layout import (
    I_A1,
    I_A2,
    I_B0,
    I_BETA,
    I_GAMMA,
    I_K11,
    I_K21,
    I_R,
    I_UMAX,
    I_UMIN,
    I_WO,
    S_Z,
)
from iadrc.errors import ConfigError
from iadrc.params import QuadrotorParams
from iadrc.presets import load_preset

T = 0.01
B_Z = 1.0 / 0.964  # 1/m, Table A


# -- Theorem 1 -------------------------------------------------------------------
def test_routh_hurwitz_agrees_with_numpy_roots_for_random_betas():
    rng = np.random.default_rng(12345)
    n_checked = n_stable = 0
    for _ in range(2000):
        beta = rng.uniform(-1.0, 3.0, size=3) * 10.0 ** rng.uniform(-1, 3, size=3)
        roots = np.roots([1.0, *beta])
        margin = np.max(roots.real)
        if abs(margin) < 1e-6 * max(1.0, np.max(np.abs(roots))):
            continue  # too close to the boundary to call
        assert routh_hurwitz_3(*beta) == bool(margin < 0), beta
        n_checked += 1
        n_stable += margin < 0
    assert n_checked > 1900
    assert 200 < n_stable < n_checked - 200


@pytest.mark.parametrize("wo", [1.0, 300.0, 861.36])
def test_observer_betas_are_triple_root_at_minus_omega(wo):
    beta = observer_betas(wo)
    np.testing.assert_allclose([1.0, *beta], np.poly([-wo, -wo, -wo]), rtol=1e-12)
    assert routh_hurwitz_3(*beta)
    assert not routh_hurwitz_3(*observer_betas(-wo))


# -- the discrete observer -------------------------------------------------------------
def _miklosovic_current_estimator(wo, T):
    """Phi (I - L C) written from Miklosovic, Radke & Gao (2006), independently of leso.py."""
    c = math.exp(-wo * T)
    phi = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    L = np.array([1 - c**3, 1.5 * (1 - c) ** 2 * (1 + c) / T, (1 - c) ** 3 / T**2])
    C = np.array([[1.0, 0.0, 0.0]])
    return phi @ (np.eye(3) - np.outer(L, C))


@pytest.mark.parametrize("wo", [10.0, 50.0, 150.0, 300.0, 671.76, 861.36])
def test_discrete_observer_radius_is_exp_minus_omega_T(wo):
    F = observer_matrix(wo, T, "current")
    np.testing.assert_allclose(F, _miklosovic_current_estimator(wo, T), rtol=1e-12, atol=1e-9)
    r = check_unit(wo, 1.0, 1.0, 0.0, 1.0, 0.0, 1.0, T, sector=False).observer_radius
    # a triple eigenvalue: numerical splitting of order eps^(1/3) ~ 6e-6
    assert r == pytest.approx(math.exp(-wo * T), abs=2e-5, rel=1e-3)


@pytest.mark.parametrize(("wo", "stable"), [(50.0, True), (150.0, True), (250.0, False)])
def test_euler_observer_radius_is_one_minus_omega_T(wo, stable):
    res = check_unit(wo, 1.0, 1.0, 0.0, 1.0, 0.0, 1.0, T, observer="euler", sector=False)
    assert res.observer_radius == pytest.approx(abs(1 - wo * T), abs=2e-5)
    assert (res.observer_radius < 1) == stable
    assert res.routh_hurwitz_ok  # Theorem 1 holds: the continuous observer is fine
    if not stable:
        assert not res.stable


# -- Theorem 2 --------------------------------------------------------------------------
def test_pd_ranges_sector_closed_form():
    d = pd_ranges(4.0, 2.0, 1.0, 2.0)  # g1 in [4, 5], g2 in [1, 2]
    assert d["kp"] == 5.0
    assert d["kd"] == 2.0
    assert d["wn"] == pytest.approx(math.sqrt(5.0))
    assert d["zeta"] == pytest.approx(2.0 / (2 * math.sqrt(5.0)))
    assert (d["wn_min"], d["wn_max"]) == pytest.approx((2.0, math.sqrt(5.0)))
    assert d["zeta_min"] == pytest.approx(1.0 / (2 * math.sqrt(5.0)))
    assert d["zeta_max"] == pytest.approx(2.0 / 4.0)
    assert d["hurwitz"] == 1.0
    assert pd_ranges(0.0, 2.0, 1.0, 0.0)["hurwitz"] == 0.0  # g1 reaches 0 at large error
    assert pd_ranges(1.0, 0.0, -0.1, 0.0)["hurwitz"] == 0.0


# docs/readings.md#paper-gains table (small-signal kp = k11 + k12/2, kd = k21 + k22/2)
NOTES_TABLE = {"z": (6.18, 0.74), "phi": (2.38, 0.16), "theta": (2.26, 0.022), "psi": (0.90, 0.16)}


def test_paper_preset_reproduces_readings_wn_zeta_table():
    res = {r.unit: r for r in check_preset("paper", T=T)}
    assert list(res) == ["z", "phi", "theta", "psi"]
    for unit, (wn, zeta) in NOTES_TABLE.items():
        r = res[unit]
        assert float(f"{r.wn:.2g}") == pytest.approx(float(f"{wn:.2g}")), unit
        assert float(f"{r.zeta:.2g}") == pytest.approx(float(f"{zeta:.2g}")), unit
        assert r.wn_min <= r.wn <= r.wn_max
        assert r.zeta_min <= r.zeta <= r.zeta_max
        assert r.routh_hurwitz_ok
        assert r.controller_hurwitz_ok


def test_plant_gains_of_each_unit():
    p = QuadrotorParams()
    assert plant_gain("z", p) == pytest.approx(1.037, rel=1e-3)
    assert plant_gain("phi", p) == pytest.approx(1.97e-3, rel=2e-3)
    assert plant_gain("theta", p) == pytest.approx(p.b * p.l / p.Iy)
    assert plant_gain("psi", p) == pytest.approx(3.81e-4, rel=2e-3)
    with pytest.raises(ConfigError, match="^unit "):
        plant_gain("x", p)


def test_plant_zoh_is_exact_double_integrator():
    phi, gam = plant_zoh(2.0, 0.1)
    np.testing.assert_allclose(phi, [[1.0, 0.1], [0.0, 1.0]], atol=1e-14)
    np.testing.assert_allclose(gam, [2.0 * 0.005, 2.0 * 0.1], rtol=1e-12)


# -- the discrete closed loop -----------------------------------------------------------
def test_separation_when_b_equals_b0():
    """b = b0: poles are the observer's exp(-w_o T) (x3) and the ZOH PD loop's (x2)."""
    wo, b0, kp, kd = 200.0, 0.5, 38.0, 9.0
    poles = check_unit(wo, b0, kp, 0.0, kd, 0.0, b0, T, sector=False).closed_loop_poles
    phi = np.array([[1.0, T], [0.0, 1.0]])
    gam = np.array([T * T / 2, T])
    pd_poles = np.linalg.eigvals(phi - np.outer(gam, [kp, kd]))
    expected = np.sort(np.abs(np.r_[pd_poles, [math.exp(-wo * T)] * 3]))
    np.testing.assert_allclose(np.sort(np.abs(poles)), expected, atol=1e-4)


def test_literal_law_slows_the_loop_by_b0():
    """Printed eq. (6), U = u0 - z3/b0: with b = b0 the PD loop becomes s^2 + b0 kd s + b0 kp."""
    wo, b0, kp, kd = 200.0, 0.004, 5.0, 0.8
    poles = check_unit(wo, b0, kp, 0.0, kd, 0.0, b0, T, law="literal", sector=False)
    phi = np.array([[1.0, T], [0.0, 1.0]])
    gam = b0 * np.array([T * T / 2, T])
    slow = np.linalg.eigvals(phi - np.outer(gam, [kp, kd]))
    got = sorted(poles.closed_loop_poles, key=abs, reverse=True)[:2]
    np.testing.assert_allclose(np.sort_complex(np.array(got)), np.sort_complex(slow), atol=1e-7)


def _unit_block(wo, b0, kp, kd):
    p = np.zeros(16)
    p[[I_WO, I_B0, I_K11, I_K21]] = wo, b0, kp, kd
    p[[I_R, I_BETA, I_GAMMA, I_A1, I_A2]] = 1.0
    p[I_UMIN], p[I_UMAX] = -np.inf, np.inf
    return p


def _simulated_growth_rate(wo, b0, kp, kd, b, n_steps, window):
    """Per-step growth factor of the linear sampled loop, simulated with the real kernel.

    Plant: exact ZOH update of y'' = b U written by hand; controller: the compiled
    iadrc_step with the eq. (5) law made linear (k12 = 0, mu = 0, alpha = 1).
    The factor is the ratio of the state envelope over two late windows. The
    state is rescaled (the loop is linear) whenever it gets large, and the log
    of the scale is carried along, so fast divergence does not overflow.
    """
    p = _unit_block(wo, b0, kp, kd)
    s = np.zeros(8)
    y, v = 1e-3, 0.0
    log_norms = np.empty(n_steps)
    log_scale = 0.0
    for k in range(n_steps):
        u = iadrc_step(0.0, y, s, p, T, 0, 0, 0, 0.0)[6]
        y, v = y + T * v + 0.5 * T * T * b * u, v + T * b * u
        zs = s[S_Z : S_Z + 3]
        n = math.sqrt(y * y + (T * v) ** 2 + zs[0] ** 2 + (T * zs[1]) ** 2 + (T * T * zs[2]) ** 2)
        log_norms[k] = math.log(n) + log_scale
        if n > 1e6 or n < 1e-6:
            y, v = y / n, v / n
            s[S_Z : S_Z + 3] /= n
            log_scale += math.log(n)
    m1 = log_norms[n_steps - 2 * window : n_steps - window].max()
    m2 = log_norms[n_steps - window :].max()
    return math.exp((m2 - m1) / window)


def test_closed_loop_radius_matches_simulation_well_damped():
    # the paper's z unit: b/b0 = 2.07
    r = check_unit(300.0, 0.5, 32.48, 11.436, 9.075, 0.141, B_Z, T)
    assert r.closed_loop_radius < 0.97
    assert r.stable
    rate = _simulated_growth_rate(300.0, 0.5, r.kp, r.kd, B_Z, 3000, 1000)
    assert rate == pytest.approx(r.closed_loop_radius, abs=2e-4)


@pytest.mark.parametrize(
    ("wo", "b0", "kp", "kd", "b"),
    [
        (300.0, 0.05, 400.0, 40.0, B_Z),  # b0 twenty times too small, large gains
        (300.0, 0.5, -5.0, 2.0, B_Z),  # negative proportional gain
    ],
)
def test_closed_loop_radius_matches_simulation_unstable(wo, b0, kp, kd, b):
    r = check_unit(wo, b0, kp, 0.0, kd, 0.0, b, T)
    assert r.closed_loop_radius > 1.0
    assert not r.stable
    rate = _simulated_growth_rate(wo, b0, kp, kd, b, 400, 100)
    assert rate > 1.0
    assert rate == pytest.approx(r.closed_loop_radius, rel=2e-3)


def test_paper_theta_is_slowly_divergent_in_simulation_too():
    """The published theta gains: radius 1.0002 (zeta 0.022 eaten by the sampling and b/b0)."""
    res = {r.unit: r for r in check_preset("paper", T=T)}
    th = res["theta"]
    assert 1.0 < th.closed_loop_radius < 1.001
    assert not th.stable
    assert all(res[u].stable for u in ("z", "phi", "psi"))
    u = load_preset("paper").iadrc["theta"]
    b = plant_gain("theta")
    rate = _simulated_growth_rate(u.omega_o, u.b0, th.kp, th.kd, b, 12000, 3000)
    assert math.log(rate) == pytest.approx(math.log(th.closed_loop_radius), rel=0.05)


def test_closed_loop_matrix_scaling_keeps_eigenvalues():
    a = closed_loop_matrix(300.0, 0.5, 38.0, 9.0, B_Z, T)
    s = closed_loop_matrix(300.0, 0.5, 38.0, 9.0, B_Z, T, scaled=True)
    np.testing.assert_allclose(
        np.sort(np.abs(np.linalg.eigvals(a))), np.sort(np.abs(np.linalg.eigvals(s))), atol=1e-6
    )


def test_invalid_numbers_raise_config_error():
    with pytest.raises(ConfigError, match="^b0 "):
        check_unit(300.0, 0.0, 1, 1, 1, 1, 1.0)
    with pytest.raises(ConfigError, match="^T "):
        check_unit(300.0, 0.5, 1, 1, 1, 1, 1.0, T=0.0)
    with pytest.raises(ConfigError, match="^omega_o "):
        check_unit(math.nan, 0.5, 1, 1, 1, 1, 1.0)
    with pytest.raises(ConfigError, match="^options.observer "):
        check_unit(300.0, 0.5, 1, 1, 1, 1, 1.0, observer="rk4")


def test_check_unit_for_a_tuner_gives_the_full_checks_verdict_and_keeps_no_state():
    """The tuner calls check_unit(sector=False) once per candidate (its speed: benchmarks/)."""
    args = (300.0, 0.5, 32.48, 11.436, 9.075, 0.141, B_Z, T)
    fast = check_unit(*args, sector=False)
    full = check_unit(*args)
    assert math.isnan(fast.closed_loop_radius_sector)
    # the nominal gains (k11 + k12/2, k21 + k22/2) are a corner of the sector
    assert full.closed_loop_radius <= full.closed_loop_radius_sector < 1.0
    d_fast, d_full = fast.to_dict(), full.to_dict()
    assert d_fast.pop("closed_loop_radius_sector") is None
    d_full.pop("closed_loop_radius_sector")
    assert d_fast == d_full  # everything but the sector radius, the verdict included
    assert fast.stable
    assert fast.closed_loop_radius < 0.97
    # no state carried between calls: the 200th call gives the first one's result
    for _ in range(200):
        last = check_unit(*args, sector=False)
    assert last.to_dict() == fast.to_dict()


# -- JSON and the command ---------------------------------------------------------------
def test_json_keys_and_safety():
    for d in (r.to_dict() for r in check_preset("paper", T=T)):
        assert set(JSON_KEYS) <= set(d)
        assert isinstance(d["stable"], bool)
        assert isinstance(d["routh_hurwitz_ok"], bool)
        assert all(len(z) == 2 for z in d["observer_roots"])
        json.dumps(d, allow_nan=False)
    r = check_unit(300.0, 0.5, 0.0, 0.0, 1.0, 0.0, B_Z, T)  # k11 = 0: wn_min 0, zeta_max inf
    d = r.to_dict()
    assert d["wn_min"] == 0.0
    assert d["zeta_max"] is None
    json.dumps(d, allow_nan=False)


def test_command_exit_codes_and_json(capsys, tmp_path):
    assert main(["stability", "--json"]) == 1  # paper theta is not stable
    out = json.loads(capsys.readouterr().out)
    assert [o["unit"] for o in out] == ["z", "phi", "theta", "psi"]
    assert [o["stable"] for o in out] == [True, True, False, True]
    assert all(set(JSON_KEYS) <= set(o) for o in out)

    assert main(["stability"]) == 1
    text = capsys.readouterr().out
    assert "Routh-Hurwitz" in text
    assert "NOT STABLE" in text
    assert "[theta]" in text

    good = load_preset("paper").with_values(
        {"iadrc.theta.k21": 3.0, "iadrc.phi.k21": 3.0, "iadrc.psi.k21": 1.5}, name="damped"
    )
    path = tmp_path / "damped.toml"
    good.to_toml(path)
    assert main(["stability", "--preset", str(path)]) == 0
    assert "all units stable" in capsys.readouterr().out

    assert main(["stability", "--preset", "no-such-preset"]) == 2
    assert "no-such-preset" in capsys.readouterr().err
    assert main(["stability", "--T", "0"]) == 2
    assert "T = 0.0" in capsys.readouterr().err


# -- loop margins at hover (checked against python-control in test_interop_control.py) ----
def test_margins_of_an_integrator_loop_in_closed_form():
    """L = K/(z - 1): |L| = 1 at w T = 2 asin(K/2), PM = 90 - w T/2 deg, no phase crossover."""
    from iadrc.analysis.loop import stability_margins

    K = 0.5
    m = stability_margins(np.array([K]), np.array([1.0, 0.0]), T)
    theta = 2 * math.asin(K / 2)
    assert m.phase_margin_omega == pytest.approx(theta / T, rel=1e-12)
    assert m.phase_margin_deg == pytest.approx(90 - math.degrees(theta) / 2, rel=1e-12)
    assert math.isinf(m.gain_margin_db)
    assert math.isnan(m.gain_margin_omega)


def test_unit_margins_are_crossovers_of_the_kernels_loop():
    """At the reported frequencies the loop C_y P of controller_maps and plant_zoh (direct
    complex solves, no polynomials) is real and negative, resp. of modulus 1."""
    from iadrc.analysis import controller_maps

    for r in check_preset("tuned", T=T):
        az, bz, cu, du = controller_maps(r.omega_o, r.b0, r.kp, r.kd, T)
        phi, gam = plant_zoh(r.b, T)

        def loop(w, az=az, bz=bz, cu=cu, du=du, phi=phi, gam=gam):
            z = np.exp(1j * w * T)
            c_y = -(cu @ np.linalg.solve(z * np.eye(3) - az, bz) + du)
            return c_y * np.linalg.solve(z * np.eye(2) - phi, gam)[0]

        v = loop(r.gain_margin_omega)
        assert v.real < 0
        assert abs(v.imag) < 1e-9 * abs(v)
        assert -20 * math.log10(abs(v)) == pytest.approx(r.gain_margin_db, rel=1e-9)
        v = loop(r.phase_margin_omega)
        assert abs(v) == pytest.approx(1.0, rel=1e-9)
        assert math.degrees(np.angle(v)) + 180 == pytest.approx(r.phase_margin_deg, rel=1e-9)
        assert r.stable
        assert r.gain_margin_db > 2.0
        assert r.phase_margin_deg > 20.0


def test_margins_can_be_skipped_and_infinite_ones_are_null():
    r = check_unit(300.0, 0.5, 32.48, 11.436, 9.075, 0.141, B_Z, T)  # the tuner's call
    d = r.to_dict()
    assert d["gain_margin_db"] is None
    assert d["phase_margin_deg"] is None
    assert "not computed" in format_report([r])
    full = check_unit(300.0, 0.5, 32.48, 11.436, 9.075, 0.141, B_Z, T, margins=True)
    assert math.isfinite(full.gain_margin_db)
    assert math.isfinite(full.phase_margin_deg)
    assert "loop at hover: gain margin" in format_report([full])
