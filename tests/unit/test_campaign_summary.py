"""Quantiles with failed runs counted as infinite errors, checked by hand-made order statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc.campaign.summary import N_WORST, quantile_with_failures, summarise


def _by_hand(values, q):
    """Linear interpolation between order statistics (numpy's default), inf-aware."""
    v = sorted(values)
    pos = q * (len(v) - 1)
    lo, frac = int(math.floor(pos)), pos - math.floor(pos)
    if frac == 0:
        return v[lo]
    a, b = v[lo], v[lo + 1]
    return math.inf if math.isinf(b) else a + frac * (b - a)


@pytest.mark.parametrize(("n_ok", "n_fail", "q"), [
    (10, 0, 0.9), (10, 1, 0.9), (9, 1, 0.9), (90, 10, 0.9), (89, 11, 0.9), (5, 5, 0.5),
    (99, 1, 0.99), (0, 3, 0.5), (7, 0, 0.5),
])
def test_failures_count_as_infinite(n_ok, n_fail, q):
    rng = np.random.default_rng(n_ok * 100 + n_fail)
    good = rng.uniform(1.0, 50.0, n_ok)
    values = np.concatenate([good, rng.uniform(0.0, 1.0, n_fail)])   # a failed run's own value
    ok = np.concatenate([np.ones(n_ok, bool), np.zeros(n_fail, bool)])
    expect = _by_hand(list(good) + [math.inf] * n_fail, q)
    got = quantile_with_failures(values, ok, q)
    if math.isinf(expect):
        assert math.isinf(got)
    else:
        assert got == pytest.approx(expect, rel=1e-12)


def test_ten_finite_and_one_failed_has_a_finite_p90():
    # position 0.9 * 10 = 9 exactly: the 10th value, untouched by the failure
    vals = np.arange(1.0, 12.0)
    ok = np.arange(11) < 10
    assert quantile_with_failures(vals, ok, 0.9) == 10.0
    assert math.isinf(quantile_with_failures(vals, ok, 0.95))


def test_a_successful_run_without_the_metric_is_left_out():
    vals = np.array([1.0, np.nan, 3.0])
    ok = np.ones(3, bool)
    assert quantile_with_failures(vals, ok, 0.5) == 2.0
    assert math.isnan(quantile_with_failures(np.array([np.nan]), np.ones(1, bool), 0.5))


def test_a_mixed_campaign_scores_each_channel_over_the_scenarios_that_score_it(tmp_path):
    """A scenario that scores z only says nothing of the roll: its runs, flown or
    failed, stay out of the roll's quantiles (a failed one is not an infinite roll
    error), and the attitude's. Checked against order statistics by hand."""
    import pyarrow as pa

    from iadrc.campaign import CampaignSpec, make_plan
    from iadrc.campaign.summary import ATTITUDE, map_arrays, summarise
    from iadrc.io import packaged_files

    src = packaged_files("iadrc.scenarios")["disturbance-roll-pitch"].read_text()
    text = src.replace('name = "disturbance-roll-pitch"', 'name = "drp-z"').replace(
        "position_loop = false", 'position_loop = false\nchannels = ["z"]')
    assert 'channels = ["z"]' in text
    (tmp_path / "drp-z.toml").write_text(text)
    spec = CampaignSpec.from_dict({
        "scenarios": [str(tmp_path / "drp-z.toml"), "disturbance-roll-pitch"],
        "controllers": ["iadrc"], "samples": 4,
        "vary": {"vehicle.m": {"dist": "uniform", "low": 0.8, "high": 1.2, "relative": True}}})
    plan = make_plan(spec)
    nan = math.nan
    # four runs of each scenario, alternating; two of the z-only scenario's failed
    scen = ["drp-z", "disturbance-roll-pitch"] * 4
    status = ["ok", "ok", "tilt_limit", "ok", "ok", "ok", "tilt_limit", "ok"]
    z = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
    phi = [nan, 10.0, nan, 30.0, nan, 20.0, nan, 40.0]
    n = len(scen)
    table = pa.table({
        "run": np.arange(n), "run_id": np.arange(n), "cell": np.zeros(n, np.int64),
        "scenario": scen, "controller": ["iadrc"] * n, "preset": ["robust"] * n,
        "status": status, "stop_time": np.full(n, 50.0), "vehicle.m": np.ones(n),
        "peak_error_z": z, "peak_error_phi": phi, "max_tilt_deg": np.full(n, 12.0),
        "saturated_share": np.zeros(n)})
    q = summarise(plan, table)["controllers"]["iadrc:robust"]
    # the roll: the four runs of disturbance-roll-pitch, all flown
    assert q["quantiles"]["peak_error_phi"]["p50"] == pytest.approx(_by_hand(
        [10.0, 20.0, 30.0, 40.0], 0.5))
    assert q["quantiles"]["peak_error_phi"]["p90"] == pytest.approx(_by_hand(
        [10.0, 20.0, 30.0, 40.0], 0.9))
    assert q["quantiles"][ATTITUDE]["p90"] == pytest.approx(_by_hand(
        [10.0, 20.0, 30.0, 40.0], 0.9))
    # z: every run scores it; the failed one is an infinite error
    zs = [0.1, 0.2, math.inf, 0.4, 0.5, 0.6, math.inf, 0.8]
    assert q["quantiles"]["peak_error_z"]["p50"] == pytest.approx(_by_hand(zs, 0.5))
    assert q["quantiles"]["peak_error_z"]["p90"] is None            # infinite
    assert q["quantiles_ok"]["peak_error_z"]["p90"] == pytest.approx(_by_hand(
        [0.1, 0.2, 0.4, 0.5, 0.6, 0.8], 0.9))
    assert map_arrays(plan, table) == {}                           # no grid, no map


def _one_scenario_campaign(status, stop, tilt, itae):
    """A plan of one scenario and a hand-made run table of one controller (no flight)."""
    import pyarrow as pa

    from iadrc.campaign import CampaignSpec, make_plan

    spec = CampaignSpec.from_dict({
        "scenarios": ["disturbance-roll-pitch"], "controllers": ["iadrc"],
        "samples": len(status),
        "vary": {"vehicle.m": {"dist": "uniform", "low": 0.8, "high": 1.2, "relative": True}}})
    n = len(status)
    table = pa.table({
        "run": np.arange(n) + 100, "run_id": np.arange(n) + 200, "cell": np.zeros(n, np.int64),
        "scenario": ["disturbance-roll-pitch"] * n, "controller": ["iadrc"] * n,
        "preset": ["robust"] * n, "status": status, "stop_time": np.asarray(stop, float),
        "vehicle.m": np.linspace(0.9, 1.1, n), "max_tilt_deg": np.asarray(tilt, float),
        "itae_phi": np.asarray(itae, float), "saturated_share": np.zeros(n)})
    return make_plan(spec), table


def _numpy_quantile_failed_as_inf(values, ok, q):
    """numpy's order statistics of the values with every failed run replaced by +inf.

    ``np.quantile``'s interpolation multiplies by the infinity (giving NaN at a
    weight of 0), so the two neighbouring order statistics are taken with
    ``method="lower"``/``"higher"`` and interpolated here: any weight on an
    infinite one is infinite.
    """
    v = np.where(ok, values, np.inf)
    lo = float(np.quantile(v, q, method="lower"))
    hi = float(np.quantile(v, q, method="higher"))
    frac = q * (v.size - 1) - math.floor(q * (v.size - 1))
    if frac == 0.0:
        return lo
    return math.inf if math.isinf(hi) else lo + frac * (hi - lo)


def test_a_failed_run_whose_metric_is_nan_counts_as_an_infinite_error():
    """A stopped run has no ITAE (NaN): it must count as an infinite error, not vanish.

    Leaving the two failed runs out would move the median from between the 5th
    and 6th of ten runs to between the 4th and 5th of eight, and make p90 finite.
    """
    nan = math.nan
    itae = [0.7, 0.2, nan, 0.5, 0.9, 0.1, nan, 0.4, 0.3, 0.6]
    status = ["ok", "ok", "tilt_limit", "ok", "ok", "ok", "ground_impact", "ok", "ok", "ok"]
    ok = np.array([s == "ok" for s in status])
    stop = np.where(ok, 50.0, 7.0)
    plan, table = _one_scenario_campaign(status, stop, np.full(10, 12.0), itae)
    c = summarise(plan, table)["controllers"]["iadrc:robust"]
    v = np.asarray(itae)
    for name, q in (("p50", 0.5), ("p90", 0.9), ("p99", 0.99)):
        want = _numpy_quantile_failed_as_inf(v, ok, q)
        got = c["quantiles"]["itae_phi"][name]
        assert quantile_with_failures(v, ok, q) == pytest.approx(want, rel=1e-12), name
        if math.isinf(want):
            assert got is None, name                  # infinite: null in the JSON
        else:
            assert got == pytest.approx(want, rel=1e-12), name
        # beside them, the flown runs alone
        assert c["quantiles_ok"]["itae_phi"][name] == pytest.approx(
            float(np.quantile(v[ok], q)), rel=1e-12), name
    # the figures the test is about: p50 = 0.55 of the ten runs (0.45 without the failures),
    # p90 infinite (0.72 without them)
    assert c["quantiles"]["itae_phi"]["p50"] == pytest.approx(0.55)
    assert c["quantiles"]["itae_phi"]["p90"] is None


def test_the_worst_runs_are_listed_worst_first():
    """Failed runs first, the earliest stop first (a tie: the larger tilt first), then the
    flown runs by decreasing tilt; N_WORST of them. Checked against Python's sort."""
    status = ["ok", "tilt_limit", "ok", "ground_impact", "tilt_limit", "ok", "ok",
              "tilt_limit", "ok"]
    stop = [50.0, 3.0, 50.0, 1.5, 3.0, 50.0, 50.0, 9.0, 50.0]
    tilt = [10.0, 60.0, 40.0, 20.0, 80.0, 20.0, 30.0, 90.0, 35.0]
    plan, table = _one_scenario_campaign(status, stop, tilt, np.ones(9))
    worst = summarise(plan, table)["controllers"]["iadrc:robust"]["worst"]
    by_key = sorted(range(9), key=lambda i: (status[i] == "ok", stop[i], -tilt[i]))
    assert [w["run"] for w in worst] == [100 + i for i in by_key[:N_WORST]]
    # spelled out: ground impact at 1.5 s; the two stops at 3 s, 80 deg before 60 deg;
    # the stop at 9 s; then the flown run of the largest tilt (40 deg)
    assert [w["run"] for w in worst] == [103, 104, 101, 107, 102]
    assert [w["run_id"] for w in worst] == [203, 204, 201, 207, 202]
    assert [w["status"] for w in worst] == ["ground_impact", "tilt_limit", "tilt_limit",
                                            "tilt_limit", "ok"]


def test_roll_pitch_and_heading_are_two_figures_never_one():
    """A heading far off (a yaw torque, a heading step) must not swell the roll/pitch figure:
    the summary, its quantiles and the map keep them apart. By hand on four runs."""
    import pyarrow as pa

    from iadrc.campaign import CampaignSpec, make_plan
    from iadrc.campaign.summary import ATTITUDE, HEADING, attitude_peak, map_arrays, summarise

    spec = CampaignSpec.from_dict({
        "scenarios": ["disturbance-roll-pitch"], "controllers": ["iadrc"], "samples": 1,
        "grid": {"vehicle.m": {"values": [0.9, 1.1], "relative": True}},
        "vary": {}})
    plan = make_plan(spec)
    n = 4
    phi = [10.0, 2.0, 5.0, 1.0]
    theta = [3.0, 20.0, 4.0, 2.0]
    psi = [300.0, 400.0, 500.0, 600.0]          # hundreds of degrees of heading
    table = pa.table({
        "run": np.arange(n), "run_id": np.arange(n), "cell": np.array([0, 0, 1, 1]),
        "scenario": ["disturbance-roll-pitch"] * n, "controller": ["iadrc"] * n,
        "preset": [plan.presets[0].name] * n, "status": ["ok"] * n,
        "stop_time": np.full(n, 50.0), "vehicle.m": np.array([0.9, 0.9, 1.1, 1.1]),
        "peak_error_phi": phi, "peak_error_theta": theta, "peak_error_psi": psi,
        "max_tilt_deg": np.full(n, 12.0), "saturated_share": np.zeros(n)})
    assert list(attitude_peak(table)) == [10.0, 20.0, 5.0, 2.0]
    assert list(attitude_peak(table, HEADING)) == psi
    q = summarise(plan, table)["controllers"][f"iadrc:{plan.presets[0].name}"]["quantiles"]
    assert q[ATTITUDE]["p90"] == pytest.approx(_by_hand([10.0, 20.0, 5.0, 2.0], 0.9))
    assert q[HEADING]["p90"] == pytest.approx(_by_hand(psi, 0.9))
    m = next(iter(map_arrays(plan, table).values()))
    assert m["p90"].tolist() == pytest.approx([_by_hand([10.0, 20.0], 0.9),
                                               _by_hand([5.0, 2.0], 0.9)])
    assert m["p90_heading"].tolist() == pytest.approx([_by_hand([300.0, 400.0], 0.9),
                                                       _by_hand([500.0, 600.0], 0.9)])
