"""Metrics against closed forms (eq. 28 terms, step metrics) and OPI validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc.errors import ConfigError
from iadrc.metrics import (
    OPIWeights,
    itae,
    max_coupling,
    opi,
    opi_terms,
    overshoot_pct,
    peak_error_after,
    peak_error_pct,
    reference_steps,
    settling_time,
    step_times,
    uabs,
    usqr,
)

T_END = 10.0
t = np.linspace(0.0, T_END, 20001)


# -- eq. (28) integrals --------------------------------------------------------
def test_itae_constant_error_is_c_T2_over_2():
    c = -1.7
    assert itae(t, np.full_like(t, c)) == pytest.approx(abs(c) * T_END**2 / 2, rel=1e-9)


def test_itae_exponential_closed_form():
    # int_0^T t e^-t dt = 1 - (1 + T) e^-T
    exact = 1.0 - (1.0 + T_END) * math.exp(-T_END)
    assert itae(t, np.exp(-t)) == pytest.approx(exact, rel=1e-6)


def test_itae_weights_absolute_time_not_time_since_start():
    ts = np.linspace(2.0, 3.0, 1001)
    # int_2^3 t dt = 2.5
    assert itae(ts, np.ones_like(ts)) == pytest.approx(2.5, rel=1e-9)


def test_usqr_uabs_of_a_sine():
    a, w = 3.0, 2 * math.pi  # 10 full periods over [0, 10]
    u = a * np.sin(w * t)
    assert usqr(t, u) == pytest.approx(a**2 * T_END / 2, rel=1e-6)
    assert uabs(t, u) == pytest.approx(2 * a * T_END / math.pi, rel=1e-6)


def test_batch_axis_is_reduced_per_run():
    e = np.stack([np.ones_like(t), 2 * np.ones_like(t), np.exp(-t)])
    out = itae(t, e)
    assert out.shape == (3,)
    assert out[1] == pytest.approx(2 * out[0])
    assert out[2] == pytest.approx(itae(t, np.exp(-t)))
    assert isinstance(itae(t, np.ones_like(t)), float)


def test_nan_run_gives_nan_without_spoiling_the_batch():
    u = np.stack([np.sin(t), np.sin(t)])
    u[1, 5000:] = np.nan
    for f in (itae, usqr, uabs):
        out = f(t, u)
        assert np.isfinite(out[0])
        assert np.isnan(out[1])


def test_bad_time_axis_raises():
    with pytest.raises(ValueError, match="strictly increasing"):
        itae(t[::-1], np.ones_like(t))
    with pytest.raises(ValueError, match="must have shape"):
        usqr(t, np.ones(t.size - 1))


def test_opi_terms_mapping():
    d = opi_terms(t, np.ones_like(t), 2 * np.ones_like(t))
    assert d["itae"] == pytest.approx(50.0)
    assert d["usqr"] == pytest.approx(40.0)
    assert d["uabs"] == pytest.approx(20.0)


# -- OPI, eq. (28) -------------------------------------------------------------
def _terms(scale: float = 1.0):
    return {
        j: {"uabs": 2.0 * scale, "usqr": 3.0 * scale, "itae": 5.0 * scale}
        for j in ("z", "phi", "theta", "psi")
    }


def test_opi_normalised_by_itself_is_one():
    terms = _terms()
    assert opi(terms, OPIWeights(), normalisers=terms) == pytest.approx(1.0)
    assert opi(_terms(2.0), OPIWeights(), normalisers=terms) == pytest.approx(2.0)


def test_opi_hand_computed():
    w = OPIWeights(
        unit={"z": 0.5, "phi": 0.5},
        terms={
            "z": {"uabs": 1.0, "usqr": 0.0, "itae": 0.0},
            "phi": {"uabs": 0.0, "usqr": 0.5, "itae": 0.5},
        },
    )
    terms = {"z": {"uabs": 4.0}, "phi": {"usqr": 6.0, "itae": 10.0}}
    norms = {"z": {"uabs": 2.0}, "phi": {"usqr": 3.0, "itae": 5.0}}
    # 0.5 * (4/2) + 0.5 * (0.5 * 6/3 + 0.5 * 10/5)
    assert opi(terms, w, norms) == pytest.approx(2.0)


def test_opi_batch_and_diverged_run_scores_inf():
    terms = _terms()
    terms["phi"]["itae"] = np.array([5.0, np.nan, 10.0])
    out = opi(terms, OPIWeights(), normalisers=_terms())
    assert out.shape == (3,)
    assert out[0] == pytest.approx(1.0)
    assert out[1] == math.inf
    assert out[2] == pytest.approx(1.0 + 0.25 * 0.6)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"unit": {"z": 0.5, "phi": 0.4, "theta": 0.1, "psi": 0.1}}, "opi.weight"),
        ({"unit": {"z": 1.2, "phi": -0.2, "theta": 0.0, "psi": 0.0}}, "opi.phi.weight"),
        ({"unit": {"z": math.nan, "phi": 0.5, "theta": 0.25, "psi": 0.25}}, "opi.z.weight"),
        ({"unit": {"w": 1.0}}, "opi.w"),
        ({"unit": {"x": 1.0}}, "opi.terms"),    # an axis of the position loop needs terms
    ],
)
def test_opi_unit_weights_validation(kwargs, field):
    with pytest.raises(ConfigError, match=rf"^{field} "):
        OPIWeights(**kwargs)


def test_opi_weights_may_score_the_position_axes():
    w = OPIWeights(unit={"x": 0.5, "y": 0.5},
                   terms={"x": {"uabs": 0.0, "usqr": 0.0, "itae": 1.0},
                          "y": {"uabs": 0.2, "usqr": 0.2, "itae": 0.6}})
    terms = {"x": {"uabs": 1.0, "usqr": 1.0, "itae": 2.0},
             "y": {"uabs": 3.0, "usqr": 5.0, "itae": 7.0}}
    # 0.5 * 2 + 0.5 * (0.2 * 3 + 0.2 * 5 + 0.6 * 7)
    assert opi(terms, w) == pytest.approx(1.0 + 0.5 * (0.6 + 1.0 + 4.2))


def test_opi_term_weights_validation():
    terms = {j: {"uabs": 0.2, "usqr": 0.2, "itae": 0.6} for j in ("z", "phi", "theta", "psi")}
    terms["theta"] = {"uabs": 0.2, "usqr": 0.2, "itae": 0.5}
    with pytest.raises(ConfigError, match=r"^opi\.theta "):
        OPIWeights(terms=terms)
    terms["theta"] = {"uabs": 0.5, "usqr": -0.1, "itae": 0.6}
    with pytest.raises(ConfigError, match=r"^opi\.theta\.usqr "):
        OPIWeights(terms=terms)
    terms["theta"] = {"uabs": 0.4, "itae": 0.6}
    with pytest.raises(ConfigError, match=r"^opi\.theta "):
        OPIWeights(terms=terms)


def test_opi_weights_defaults_valid_and_dict_round_trip(tmp_path):
    w = OPIWeights()
    assert sum(w.unit.values()) == pytest.approx(1.0)
    assert OPIWeights.from_dict(w.to_dict()) == w
    p = tmp_path / "opi.toml"
    p.write_text(
        "[opi.z]\nweight = 0.7\nuabs = 0.1\nusqr = 0.1\nitae = 0.8\n"
        "[opi.phi]\nweight = 0.3\nuabs = 0.0\nusqr = 0.0\nitae = 1.0\n"
    )
    w2 = OPIWeights.from_toml(p)
    assert w2.unit == {"z": 0.7, "phi": 0.3}
    assert w2.terms["z"]["itae"] == 0.8


def test_opi_weights_from_dict_errors():
    with pytest.raises(ConfigError, match=r"^tune\.opi\.z\.gain "):
        OPIWeights.from_dict({"z": {"weight": 1.0, "gain": 1.0}}, where="tune.opi")
    with pytest.raises(ConfigError, match=r"^opi\.z\.weight "):
        OPIWeights.from_dict({"z": {"uabs": 0.0, "usqr": 0.0, "itae": 1.0}})
    with pytest.raises(ConfigError, match=r"^tune\.opi\.z\.itae "):
        OPIWeights.from_dict(
            {"z": {"weight": 1.0, "uabs": 0.5, "usqr": 0.5, "itae": "x"}}, where="tune.opi"
        )


def test_opi_bad_normaliser_and_missing_term():
    norms = _terms()
    norms["psi"]["usqr"] = 0.0
    with pytest.raises(ConfigError, match=r"^normalisers\.psi\.usqr "):
        opi(_terms(), OPIWeights(), norms)
    terms = _terms()
    del terms["z"]["itae"]
    with pytest.raises(ConfigError, match=r"^terms\.z\.itae "):
        opi(terms, OPIWeights(), _terms())


# -- step metrics ----------------------------------------------------------------
def _second_order_step(tt, wn, zeta, t0=0.0):
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), starting at t0."""
    tau = np.clip(tt - t0, 0.0, None)
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return 1 - np.exp(-zeta * wn * tau) * np.sin(wd * tau + phi) / math.sqrt(1 - zeta**2)


@pytest.mark.parametrize("zeta", [0.1, 0.3, 0.5, 0.7])
def test_overshoot_of_second_order_matches_formula(zeta):
    r0, r1 = 2.0, -3.0  # a downward step of size 5
    y = r0 + (r1 - r0) * _second_order_step(t, 4.0, zeta, t0=1.0)
    expected = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert overshoot_pct(t, y, None, 1.0, r0, r1) == pytest.approx(expected, rel=1e-4)


def test_overshoot_zero_for_monotone_and_window_ends_at_next_step():
    tau = 0.5
    r = np.where(t >= 1.0, 1.0, 0.0) + np.where(t >= 5.0, 1.0, 0.0)
    y = np.where(t >= 1.0, 1 - np.exp(-(t - 1.0) / tau), 0.0)
    y = np.where(t >= 5.0, y + 3.0, y)  # a big excursion after the next step
    assert overshoot_pct(t, y, r, 1.0, 0.0, 1.0) == 0.0
    assert overshoot_pct(t, y, None, 1.0, 0.0, 1.0) > 100.0


@pytest.mark.parametrize("tau", [0.2, 0.5, 1.0])
def test_settling_time_of_first_order_lag(tau):
    y = 3.0 + 2.0 * np.where(t >= 1.0, 1 - np.exp(-(t - 1.0) / tau), 0.0)
    ts = settling_time(t, y, 1.0, r_after=5.0, r_before=3.0)
    assert ts == pytest.approx(-tau * math.log(0.02), rel=1e-4)
    assert settling_time(t, y, 1.0, 5.0, 3.0, band=0.05) == pytest.approx(
        -tau * math.log(0.05), rel=1e-4
    )


def test_settling_time_never_settles_is_inf_and_nan_is_nan():
    y = np.stack([np.sin(t), np.ones_like(t), np.ones_like(t)])
    y[2, -1] = np.nan
    ts = settling_time(t, y, 0.0, 1.0, 0.0)
    assert ts[0] == math.inf
    assert ts[1] == 0.0
    assert math.isnan(ts[2])
    assert math.isnan(settling_time(t, y[1], 0.0, 1.0, 1.0))  # zero step


def test_settling_time_of_second_order_is_within_envelope_bound():
    zeta, wn = 0.5, 4.0
    y = _second_order_step(t, wn, zeta)
    ts = settling_time(t, y, 0.0, 1.0, 0.0)
    # the envelope bound -ln(0.02 sqrt(1 - zeta^2)) / (zeta wn) is an upper bound
    bound = -math.log(0.02 * math.sqrt(1 - zeta**2)) / (zeta * wn)
    assert 0.7 * bound < ts <= bound
    assert np.all(np.abs(y[t >= ts + 1e-9] - 1.0) <= 0.02 + 1e-9)
    assert np.abs(y[t <= ts - 0.01] - 1.0).max() > 0.02


def test_peak_error_after_and_pct():
    e = np.where(t >= 3.0, 0.4 * np.exp(-(t - 3.0)) * np.sin(5 * (t - 3.0)), 0.0)
    e[:100] = 9.0  # before the event: ignored
    peak = peak_error_after(t, e, 3.0)
    assert peak == pytest.approx(np.abs(e[t >= 3.0]).max())
    assert peak < 0.4
    assert peak_error_pct(t, e, 3.0, setpoint=-2.0) == pytest.approx(100 * peak / 2.0)
    assert peak_error_after(t, e, 0.0, 1.0) == 9.0
    assert math.isnan(peak_error_pct(t, e, 3.0, setpoint=0.0))


def test_max_coupling_only_inside_windows():
    y = np.full_like(t, 10.0)
    y[(t > 2.0) & (t < 2.5)] += 0.3
    y[(t > 6.0) & (t < 6.5)] -= 0.8
    y[(t > 8.0) & (t < 8.5)] += 5.0  # outside every window
    out = max_coupling(t, y, 10.0, [(2.0, 3.0), (6.0, 7.0)])
    assert out == pytest.approx(0.8)
    assert max_coupling(t, y, 10.0, [(2.0, 3.0)]) == pytest.approx(0.3)
    assert max_coupling(t, y, 10.0, [(7.9, None)]) == pytest.approx(5.0)


def test_step_times_of_case1_reference():
    tt = np.arange(0.0, 50.0, 0.01)
    steps = [(1, 1), (10, 5), (25, 10), (35, -7), (40, -8)]
    r = sum(a * (tt >= ts - 1e-9) for ts, a in steps)
    np.testing.assert_allclose(step_times(tt, r), [1, 10, 25, 35, 40], atol=1e-9)
    s = reference_steps(tt, r)
    assert [(x.before, x.after) for x in s] == [(0, 1), (1, 6), (6, 16), (16, 9), (9, 1)]


def test_non_finite_runs_give_nan_or_inf_without_warnings():
    import warnings

    y = np.stack([np.ones_like(t), np.ones_like(t), np.ones_like(t)])
    y[1, 15000:] = np.nan
    y[2, 15000:] = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        results = [
            itae(t, y),
            usqr(t, y),
            overshoot_pct(t, y, None, 5.0, 0.0, 1.0),
            settling_time(t, y, 5.0, 1.0, 0.0),
            peak_error_after(t, y, 5.0),
            max_coupling(t, y, 1.0, [(5.0, None)]),
        ]
    for out in results:
        assert np.isfinite(out[0])
        assert np.isnan(out[1])
        assert not np.isfinite(out[2])
