"""The report's chart script, run in Node.js on a stubbed page: what it would hand dygraphs.

The script (``iadrc.report.interactive._SCRIPT``) inflates each chart's data
with the JavaScript engine's own ``DecompressionStream``, undoes the delta
coding and builds dygraphs' rows ``[t, [lo, mid, hi] | null, ...]``. Here a stub
``Dygraph`` records those rows, and they are compared with the envelope the
Python side binned (:func:`iadrc.report.figures.envelope`), to within half a
quantisation step: an error in the decoding (the mod 2**16, the order of the
rows, the offsets) fails. ``.ci/run`` installs Node.js when the machine has none.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from iadrc.report.figures import Trace, envelope
from iadrc.report.interactive import _SCRIPT, Chart, encode_charts

HARNESS = Path(__file__).with_name("js") / "report_charts_harness.js"
NODE = shutil.which("node") or shutil.which("nodejs")


def _run(specs, tmp_path):
    if NODE is None:
        pytest.fail("Node.js is needed for this test (.ci/run installs it): apt-get install nodejs")
    (tmp_path / "specs.json").write_text(json.dumps(specs))
    (tmp_path / "script.js").write_text(_SCRIPT)
    res = subprocess.run([NODE, str(HARNESS), str(tmp_path / "specs.json"),
                          str(tmp_path / "script.js")], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def test_the_script_draws_the_binned_series(tmp_path):
    t = np.arange(0.0, 20.0, 0.01)
    rng = np.random.default_rng(2)
    noisy = Trace("iadrc", "IADRC", t, 0.2 * rng.standard_normal(t.size) + np.sin(t))
    ramp = Trace("reference", "reference", t, 40.0 * t - 300.0)     # wraps the deltas often
    stop = t < 7.3
    crash = Trace("lpid", "LPID (tilt_limit at 7.30 s)", t[stop], np.exp(t[stop]),
                  stopped="tilt_limit at 7.30 s")
    chart = Chart("phi: <output> & reference", "roll φ (deg)", (ramp, noisy, crash), 20.0, 0.3)
    specs = encode_charts([chart], 250)
    (drawn,) = _run(specs, tmp_path)
    spec = specs[0]
    assert drawn["labels"] == ["t", "reference", "IADRC", "LPID (tilt_limit at 7.30 s)"]
    assert drawn["title"] == "phi: &lt;output&gt; &amp; reference"     # escaped for innerHTML
    assert drawn["window"] == pytest.approx([0.0, 20.0])
    rows = drawn["rows"]
    assert len(rows) == spec["n"] == 250
    np.testing.assert_allclose([r[0] for r in rows], (np.arange(250) + 0.5) * 0.08)
    for j, (tr, s) in enumerate(zip(chart.traces, spec["s"], strict=True)):
        bins, lo, mid, hi = envelope(tr.t, tr.y, 20.0, 250, chart.smooth_s)
        got = [r[1 + j] for r in rows]
        assert all(g is None for g in got[s["m"]:])             # after the stop: no line
        got = np.array([g for g in got[:s["m"]]])
        for k, want in enumerate((lo, mid, hi)):
            np.testing.assert_allclose(got[bins, k], want, atol=0.5 * s["q"] * (1 + 1e-9))
    # the stopped run's marker: at its last bin, with its status
    (note,) = drawn["notes"]
    m = spec["s"][2]["m"]
    assert m == 92                                              # 7.3 s / 0.08 s, rounded up
    assert note["series"] == "LPID (tilt_limit at 7.30 s)"
    assert note["x"] == pytest.approx((m - 0.5) * 0.08)
    assert note["text"] == "stopped: tilt_limit at 7.30 s"
