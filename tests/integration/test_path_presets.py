"""The path presets against their targets (docs/guide/scenarios.md, "Flying a path").

``tuned-path`` (ideal world): on the helix in the steady wind the tuned
IADRC's x-y RMS error is at most 5 cm and its OPI is not above the LPID's;
the 2 m/s figure-eight is flown by all three kinds with status ``ok``.
``robust-path`` (realistic world): the same helix targets, and both paths
flown by all three, ``ok``, also with noise seeds other than the study's
(run ids 1000-1003). The RMS is computed here from the recorded states and
references; ``tuned`` as shipped (no x-y options) misses the helix target.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from iadrc.control import build_controller
from iadrc.scenarios import load_scenario
from iadrc.sim import simulate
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


def test_robust_path_meets_the_helix_targets_in_the_realistic_world():
    st = run_study(["trajectory", "figure-eight"], ["robust-path"], conditions=["realistic"])
    rows = metric_rows(st)
    assert {(r["scenario"], r["controller"]) for r in rows} == {
        (sc, k) for sc in ("trajectory", "figure-eight") for k in KINDS}
    assert all(r["status"] == "ok" for r in rows), [(r["scenario"], r["controller"],
                                                    r["status"]) for r in rows]
    opi = {(r["scenario"], r["controller"]): r["opi"] for r in rows}
    assert opi[("trajectory", "iadrc")] <= opi[("trajectory", "lpid")]
    for (_, sc, kind), res in st.results.items():
        assert _rms_xy(res) <= (0.05 if sc == "trajectory" else 0.07), (sc, kind)


@pytest.mark.parametrize("kind", KINDS)
def test_robust_path_holds_the_helix_target_with_other_noise_seeds(kind):
    sc = load_scenario("trajectory")
    n = 4
    ctl = build_controller(kind, "robust-path", T=sc.T, position_loop=True, vehicle="paper")
    res = simulate(replace(ctl, params=np.repeat(ctl.params, n, axis=0)),
                   duration=sc.duration, T=sc.T, h=sc.h,
                   x0=np.repeat(sc.initial_states()[:1], n, axis=0),
                   references=np.repeat(sc.references()[:1], n, axis=0),
                   schedule=[sc.schedules()[0]] * n, vehicle="paper", conditions="realistic",
                   run_ids=np.arange(1000, 1000 + n), record=("states", "refs"))
    assert res.status.tolist() == [0] * n
    for i in range(n):
        k = res.n_valid[i]
        e = res.refs[i, :k, :2] - res.states[i, :k, :2]
        assert math.sqrt(float(np.mean((e**2).sum(axis=1)))) <= 0.05, i
    # the runs differ: the seeds are the noise's
    assert not np.array_equal(res.states[0], res.states[1])
