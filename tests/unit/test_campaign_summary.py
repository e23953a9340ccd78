"""Quantiles with failed runs counted as infinite errors, checked by hand-made order statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc.campaign.summary import quantile_with_failures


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
