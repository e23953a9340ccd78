"""The report's interactive figures and data files, against separately written references.

The envelope against a plain loop over bins; the page's encoding decoded here
independently (zlib, a cumulative sum mod 2**16) against the envelope; the
Parquet rounding against float64; the chart budget; which channels a case
excites.
"""

from __future__ import annotations

import base64
import zlib

import numpy as np
import pytest

from iadrc.report.data import PARQUET_MANTISSA_BITS, round_float32
from iadrc.report.figures import EXCITED_MIN, Trace, envelope, excited
from iadrc.report.interactive import (
    _BYTES_PER_BIN,
    MAX_BINS,
    MIN_BINS,
    PAGE_BUDGET,
    Chart,
    chart_bins,
    encode_charts,
)


def _reference_envelope(t, y, t_end, n_bins, half):
    """Per bin with a sample: min, mean over bins b-half..b+half, max (a plain loop)."""
    width = t_end / n_bins
    idx = [min(int(ti / width), n_bins - 1) for ti in t]
    out = {}
    for b in sorted(set(idx)):
        own = [v for v, i in zip(y, idx, strict=True) if i == b]
        near = [v for v, i in zip(y, idx, strict=True) if abs(i - b) <= half]
        out[b] = (min(own), sum(near) / len(near), max(own))
    return out


@pytest.mark.parametrize(("smooth_s", "half"), [(0.0, 0), (0.35, 3), (30.0, 300)])
def test_envelope_matches_a_loop_over_bins(smooth_s, half):
    rng = np.random.default_rng(4)
    t = np.sort(rng.uniform(0.0, 5.0, 900))
    t = t[(t < 1.0) | (t > 1.6)]          # a gap: empty bins in the middle
    y = np.sin(3 * t) + 0.3 * rng.standard_normal(t.size)
    bins, lo, mid, hi = envelope(t, y, 5.0, 100, smooth_s)
    ref = _reference_envelope(t, y, 5.0, 100, half)
    assert list(bins) == sorted(ref)
    assert 1 <= 100 - len(ref) <= 13         # the gap's bins are left out
    for b, l_, m, h in zip(bins, lo, mid, hi, strict=True):
        assert (l_, h) == (ref[b][0], ref[b][2])
        assert m == pytest.approx(ref[b][1], rel=1e-12, abs=1e-12)


def test_envelope_skips_non_finite_values_and_empty_input():
    t = np.linspace(0.0, 1.0, 11)
    y = t.copy()
    y[3] = np.nan
    bins, lo, mid, hi = envelope(t, y, 1.0, 10)
    assert 3 not in bins
    assert np.isfinite(mid).all()
    b, *_ = envelope(np.zeros(0), np.zeros(0), 1.0, 10)
    assert b.size == 0


def _decode(spec):
    """The page's series back from one chart specification, without the page's script."""
    raw = zlib.decompress(base64.b64decode(spec["v"]))
    u = np.frombuffer(raw, dtype="<u2").astype(np.int64)
    pos, out = 0, []
    for s in spec["s"]:
        rows = []
        for _ in range(3):
            rows.append(s["o"] + s["q"] * (np.cumsum(u[pos:pos + s["m"]]) % 65536 - 32768))
            pos += s["m"]
        out.append(np.array(rows))
    assert pos == u.size
    return out


def test_encoded_charts_decode_to_the_envelope_within_half_a_step():
    t = np.arange(0.0, 10.0, 0.01)
    stop = t < 6.0                                      # a run that stopped at 6 s
    a = Trace("iadrc", "IADRC", t, np.exp(-t) * 3 + 0.01 * np.sin(50 * t))
    b = Trace("lpid", "LPID (tilt_limit at 6.00 s)", t[stop], 2 - t[stop] ** 2,
              stopped="tilt_limit at 6.00 s")
    (spec,) = encode_charts([Chart("x", "m", (a, b), 10.0)], 200)
    assert spec["n"] == 200
    assert spec["dx"] == pytest.approx(0.05)
    da, db = _decode(spec)
    assert spec["s"][0]["m"] == 200
    assert spec["s"][1]["m"] == 120
    assert spec["s"][1]["stop"] == "tilt_limit at 6.00 s"
    assert spec["s"][0]["stop"] is None
    for tr, d, s in ((a, da, spec["s"][0]), (b, db, spec["s"][1])):
        bins, lo, mid, hi = envelope(tr.t, tr.y, 10.0, 200)
        for row, want in zip(d, (lo, mid, hi), strict=True):
            np.testing.assert_allclose(row[bins], want, atol=s["q"] / 2 * (1 + 1e-9))
        assert s["o"] == pytest.approx((lo.min() + hi.max()) / 2)   # the range's centre
        assert s["q"] * 65534 == pytest.approx(hi.max() - lo.min())


def test_chart_bins_fit_the_budget_within_the_bounds():
    for n in (1, 10, 300, 2000, 5000, 100000):
        k = chart_bins(n)
        assert MIN_BINS <= k <= MAX_BINS
        if MIN_BINS < k < MAX_BINS:
            assert n * k * _BYTES_PER_BIN <= PAGE_BUDGET < n * (k + 1) * _BYTES_PER_BIN
    assert chart_bins(0) == MAX_BINS
    assert chart_bins(10**6) == MIN_BINS


def test_a_chart_is_no_finer_than_its_samples():
    t = np.arange(0.0, 4.005, 0.01)                      # 401 samples
    (spec,) = encode_charts([Chart("x", "m", (Trace("iadrc", "IADRC", t, t),), 4.0)], 1000)
    assert spec["n"] == 401
    assert spec["s"][0]["m"] == 401
    (lo, mid, hi), = _decode(spec)
    np.testing.assert_allclose(mid, t, atol=spec["s"][0]["q"])   # one sample a bin


def test_round_float32_keeps_the_stated_precision():
    rng = np.random.default_rng(1)
    x = rng.standard_normal(20000) * 10.0 ** rng.integers(-8, 8, 20000)
    r = round_float32(x)
    assert r.dtype == np.float32
    rel = np.abs(r.astype(np.float64) - x) / np.abs(x)
    bound = 2.0 ** -(PARQUET_MANTISSA_BITS + 1) + 2.0 ** -24
    assert rel.max() <= bound
    assert rel.max() > 2.0 ** -24          # it does round (the low bits are dropped)
    low = r.view(np.uint32) & np.uint32((1 << (23 - PARQUET_MANTISSA_BITS)) - 1)
    assert not low.any()
    assert round_float32(np.array([3.5e38]))[0] == np.inf      # beyond float32: inf
    # below the smallest normal the error is absolute: 2**4 subnormal steps at most
    assert abs(float(round_float32(np.array([1e-40]))[0]) - 1e-40) <= 2.0 ** -145
    special = round_float32(np.array([np.inf, -np.inf, np.nan, 0.0, 1.0]))
    assert np.isposinf(special[0])
    assert np.isneginf(special[1])
    assert np.isnan(special[2])
    assert list(special[3:]) == [0.0, 1.0]
    np.testing.assert_array_equal(round_float32(x, bits=23), x.astype(np.float32))


def _traces(dev: float, stopped: str | None = None):
    t = np.linspace(0.0, 5.0, 501)
    ref = Trace("reference", "reference", t, np.zeros_like(t))
    out = Trace("iadrc", "IADRC", t, dev * np.sin(t), stopped=stopped)
    return [ref, out], []


def test_a_channel_is_excited_by_a_departure_a_varying_reference_or_a_stop():
    small = 0.5 * EXCITED_MIN["phi"]
    assert not excited(_traces(small), "phi")
    assert excited(_traces(2 * EXCITED_MIN["phi"]), "phi")
    assert excited(_traces(small, stopped="tilt_limit at 2.00 s"), "phi")
    # metres: 0.05 deg would not count, 0.05 m does
    assert excited(_traces(0.05), "z")
    assert not excited(_traces(0.005), "z")
    t = np.linspace(0.0, 5.0, 501)
    step = Trace("reference", "reference", t, np.where(t > 1.0, 1.0, 0.0))
    assert excited(([step], []), "z")


def test_a_late_series_takes_its_first_values_before_it_starts_and_holds_gaps():
    t = np.arange(0.0, 10.0, 0.01)
    late = (t >= 2.0) & ((t < 5.0) | (t >= 6.0))          # starts at 2 s, a gap 5-6 s
    tr = Trace("lpid", "LPID", t[late], np.sin(t[late]) + 3.0)
    (spec,) = encode_charts([Chart("x", "m", (tr,), 10.0)], 100)
    (rows,) = _decode(spec)
    bins, lo, mid, hi = envelope(tr.t, tr.y, 10.0, 100)
    q = spec["s"][0]["q"]
    np.testing.assert_allclose(rows[:, :20], np.repeat(rows[:, 20:21], 20, axis=1), atol=0)
    np.testing.assert_allclose(rows[1, 20], mid[0], atol=q)    # the first bin with a sample
    np.testing.assert_allclose(rows[:, 50:60], np.repeat(rows[:, 49:50], 10, axis=1), atol=0)
    np.testing.assert_allclose(rows[1, 60], mid[bins == 60][0], atol=q)


def test_huge_finite_values_encode_without_overflow():
    # a range of 3e308 (beyond the float maximum) between one sample a bin
    t = np.linspace(0.0, 1.0, 101)
    y = np.where(t < 0.5, -1.5e308, 1.5e308)
    (spec,) = encode_charts([Chart("x", "m", (Trace("iadrc", "IADRC", t, y),), 1.0)], 200)
    assert spec["n"] == 101
    (rows,) = _decode(spec)
    assert np.isfinite(spec["s"][0]["q"])
    assert np.isfinite(rows).all()
    assert rows[0, 0] == pytest.approx(-1.5e308, rel=1e-4)
    assert rows[2, -1] == pytest.approx(1.5e308, rel=1e-4)
