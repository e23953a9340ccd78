"""The realistic world's headline figures, as the docs state them, pinned.

The sweeps' tables are in docs/guide/presets-vehicles-conditions.md.

``benchmarks/acceptance.py`` prints the whole sweeps (three kinds, seven motor
lags, seven thrust-to-weight ratios); these tests fly the points that page's
sentences rest on, with the same definitions (:mod:`iadrc.study.acceptance`):
the ``robust`` preset on the paper's vehicle under ``realistic``, the paper's
four study cases (9 runs per kind), the full run lengths (the late-RMS window
is the last 5 s of the 50 s attitude steps, and the altitude step starts at
t = 1 s). Each point is one deterministic study (fixed seeds), so the figures
are the benchmark's to the last digit on one machine; the tolerances are
physical margins, not noise allowances.
"""

from __future__ import annotations

import dataclasses

import pytest

from iadrc.study import CLAIM_LIMITS, run_study
from iadrc.study.acceptance import (
    LIMIT_CYCLE_DEG,
    TAUS_MS,
    TWRS,
    acceptance_study,
    acceptance_vehicle,
    case_summary,
    step_overshoot_pct,
)

PRESET = "robust"


def _point(kinds=("iadrc",), **vehicle):
    st, label = acceptance_study(PRESET, kinds, acceptance_vehicle(**vehicle))
    return {k: case_summary(st, label, k) for k in kinds}, (st, label)


def _tracking_attitude_flew(s) -> bool:
    """Both attitude steps of the tracking case flew to the end (so their RMS was read)."""
    return not [f for f in s["failed"] if f.startswith(("tracking/phi", "tracking/theta"))]


@pytest.fixture(scope="module")
def lag_sweep():
    """The IADRC over the whole motor-lag sweep (and the LPID at its end), by lag in ms."""
    per = {tau: _point(tau_ms=tau)[0]["iadrc"] for tau in TAUS_MS[:-1]}
    end, _ = _point(("iadrc", "lpid"), tau_ms=TAUS_MS[-1])
    per[TAUS_MS[-1]] = end["iadrc"]
    return per, end["lpid"]


def test_the_iadrc_flies_up_to_60_ms_of_motor_lag_without_a_limit_cycle(lag_sweep):
    """Docs: "The IADRC stays out of limit cycles up to 60 ms, the end of the sweep":
    9/9 up to 30 ms, 8/9 from 40 ms (the disturbance case fails), 0.46 deg at 60 ms.

    The lag costs phase, so the late RMS grows with it (0.14 deg at 5 ms to 0.455 deg
    at 60 ms, measured) and stays below the limit-cycle threshold (1.5 deg, five
    times the attitude sensor noise) at the sweep's end. A crash of an attitude step
    would leave nothing to measure: those runs must have flown. The pinned 0.455 deg
    has 0.1 deg of room (a platform's libm moves it by far less): a change that
    brings the IADRC a third of the way to a limit cycle fails here, and the docs'
    table is to be measured again.
    """
    per, _ = lag_sweep
    assert TAUS_MS[-1] == 60
    for tau, s in per.items():
        assert _tracking_attitude_flew(s), (tau, s["failed"])
        assert not s["limit_cycle"], tau
        assert 0.0 < s["late_rms_deg"] < LIMIT_CYCLE_DEG, tau
        if tau <= 30:
            assert s["ok"] == s["cases"] == 9, (tau, s["failed"])
        else:
            assert (s["ok"], s["cases"]) == (8, 9), (tau, s["failed"])
            assert [f.split(":")[0] for f in s["failed"]] == ["disturbance/torques"], tau
    rms = [per[tau]["late_rms_deg"] for tau in TAUS_MS]
    assert rms == sorted(rms), rms
    assert per[60]["late_rms_deg"] == pytest.approx(0.455, abs=0.1)
    assert per[5]["late_rms_deg"] == pytest.approx(0.141, abs=0.05)


def test_the_limit_cycle_measure_sees_the_lpid_s_at_60_ms(lag_sweep):
    """The negative control: the same measure, same runs, finds the LPID in a limit
    cycle at 60 ms (3.36 deg, measured; docs: "LC 3.4°")."""
    _, lpid = lag_sweep
    assert _tracking_attitude_flew(lpid), lpid["failed"]
    assert lpid["limit_cycle"]
    assert lpid["late_rms_deg"] == pytest.approx(3.36, abs=0.5)


def test_the_iadrc_flies_all_nine_runs_down_to_thrust_to_weight_2_2():
    """Docs: 9/9 from 4.0 down to 2.2; below (2.0-1.6), 7/9: the disturbance case
    and the mass case fail, the latter as it must.

    The mass case doubles the mass: at a thrust-to-weight of 2.0 or less that leaves
    1.0 or less, which no controller can hover, so the points below the claim are the
    check that these runs do feel the rotor limit.
    """
    for r in TWRS:
        s = _point(thrust_to_weight=r)[0]["iadrc"]
        if r >= 2.2:
            assert s["ok"] == s["cases"] == 9, (r, s["failed"])
        else:                           # docs: 7/9, the disturbance and the mass case
            assert [f.split(":")[0] for f in s["failed"]] == [
                "disturbance/torques", "mass/mass_x2"], (r, s["failed"])


def test_the_1_m_altitude_step_overshoots_1_69_percent():
    """Docs: the IADRC's 1 m step overshoots 1.7 % at the nominal point (1.69 %
    measured), all 9 runs ok; the claims' limit is 5 %.

    The run is deterministic (the conditions' seed, 1): 0.05 points (0.5 mm of the
    1 m step, the docs' rounding) is room for a platform's libm, not for a change
    of the controller. The peak is set by the sensor noise and the turbulence: 0.08 %
    in the ideal world, 1.1-1.8 % over the seeds 0-9 of the realistic one (measured),
    every one of them
    under the 5 % limit, which is what the claim rests on. (A change of the noise
    streams changes the figure within that spread: measure it again, and the docs.)
    """
    per, (st, label) = _point()
    assert per["iadrc"]["ok"] == 9, per["iadrc"]["failed"]
    assert st.conditions[label].seed == 1
    over = step_overshoot_pct(st, label, "iadrc")
    assert over == pytest.approx(1.69, abs=0.05)
    limit = CLAIM_LIMITS["tracking_overshoot_pct"]
    base = st.conditions[label]
    ideal = run_study(["tracking"], [PRESET], ["iadrc"], vehicle=acceptance_vehicle())
    calm = step_overshoot_pct(ideal, next(iter(ideal.presets)), "iadrc")
    for seed in (0, *range(2, 10)):          # seed 1: the nominal point, above
        c = dataclasses.replace(base, seed=seed)
        st = run_study(["tracking"], [PRESET], ["iadrc"], conditions=[c],
                       vehicle=acceptance_vehicle())
        over = step_overshoot_pct(st, next(iter(st.presets)), "iadrc")
        assert calm < over < limit, (seed, over)
    assert 0.0 < calm < 0.5
