"""The path presets against the issue's targets (issue 11, item 5; README "Flying a path").

``tuned-path`` (ideal world): on the helix in the steady wind the tuned
IADRC's x-y RMS error is at most 5 cm and its OPI is not above the LPID's;
the 2 m/s figure-eight is flown by all three kinds with status ``ok``.
``robust-path`` (realistic world): both paths flown by all three, ``ok``,
within 10 cm RMS. The RMS is computed here from the recorded states and
references; ``tuned`` as shipped (no x-y options) misses the helix target.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from iadrc.study import metric_rows, run_study

KINDS = ("iadrc", "lpid", "nlpid")


def _rms_xy(res) -> float:
    n = res.n_valid[0]
    e = res.refs[0, :n, :2] - res.states[0, :n, :2]
    return math.sqrt(float(np.mean((e**2).sum(axis=1))))


@pytest.fixture(scope="module")
def ideal():
    return run_study(["trajectory", "figure-eight"], ["tuned-path", "tuned"])


def test_tuned_path_meets_the_helix_targets_in_the_ideal_world(ideal):
    rows = {(r["preset"], r["scenario"], r["controller"]): r for r in metric_rows(ideal)}
    for kind in KINDS:
        for sc in ("trajectory", "figure-eight"):
            assert rows[("tuned-path", sc, kind)]["status"] == "ok", (sc, kind)
    helix = {k: _rms_xy(ideal.result("tuned-path", "trajectory", k)) for k in KINDS}
    assert helix["iadrc"] <= 0.05
    assert max(helix.values()) <= 0.05
    assert rows[("tuned-path", "trajectory", "iadrc")]["opi"] <= \
        rows[("tuned-path", "trajectory", "lpid")]["opi"]
    for kind in KINDS:
        assert _rms_xy(ideal.result("tuned-path", "figure-eight", kind)) <= 0.05, kind
    # without the options the same units leave ~0.26 m on the helix
    assert _rms_xy(ideal.result("tuned", "trajectory", "iadrc")) > 0.2


def test_robust_path_flies_both_paths_in_the_realistic_world():
    st = run_study(["trajectory", "figure-eight"], ["robust-path"], conditions=["realistic"])
    rows = metric_rows(st)
    assert {(r["scenario"], r["controller"]) for r in rows} == {
        (sc, k) for sc in ("trajectory", "figure-eight") for k in KINDS}
    assert all(r["status"] == "ok" for r in rows), [(r["scenario"], r["controller"],
                                                    r["status"]) for r in rows]
    for (_, sc, kind), res in st.results.items():
        assert _rms_xy(res) <= 0.10, (sc, kind)
