"""Risk-aware tuning over a campaign (``iadrc tune --campaign``).

The tuner must fly exactly the runs ``iadrc campaign`` flies for the same
file (same vehicles, conditions and noise: common random numbers), score a
candidate the same whatever else is in its batch, and penalise failed draws
by their share, by a formula written out here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import iadrc.tune.objective as objective_mod
from iadrc.campaign import CampaignSpec, load_campaign, make_plan
from iadrc.campaign.run import run_campaign
from iadrc.cli import main
from iadrc.control import param_layout
from iadrc.outdir import OutputFolder
from iadrc.tune import TuneConfig
from iadrc.tune.objective import FEASIBLE_CAP
from iadrc.tune.output import read_provenance
from iadrc.tune.runner import prepare

#: 3 payload draws x 2 motor sizes; at thrust-to-weight 1.8 the robust IADRC loses a draw
SPEC = {
    "name": "tiny-tune", "seed": 4, "scenarios": ["disturbance-roll-pitch"],
    "controllers": ["iadrc"], "presets": ["robust"], "samples": 3, "sampler": "lhs",
    "vary": {"vehicle.m": {"dist": "uniform", "low": 0.7, "high": 1.3, "relative": True}},
    "grid": {"vehicle.thrust_to_weight": {"values": [1.8, 3.0]}},
}


@pytest.fixture(scope="module")
def spec_path(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("spec") / "tiny-tune.toml"
    p.write_bytes(tomli_w.dumps(SPEC).encode())
    return p


def _setup(spec_path: Path, kind: str = "iadrc", risk: str = "mean", alpha: float = 0.9):
    return prepare(TuneConfig(controller=kind, units=("phi", "theta"), preset="robust",
                              normalise=("lpid", "paper"), campaign=str(spec_path), risk=risk,
                              alpha=alpha, population=4, generations=1))


@pytest.fixture(scope="module")
def table(spec_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("camp") / "out"
    res = run_campaign(str(spec_path), OutputFolder(out).check(), progress=False)
    order = np.argsort(res.table.column("run").to_numpy())
    return {c: res.table.column(c).to_numpy(zero_copy_only=False)[order]
            for c in res.table.column_names}


@pytest.fixture(scope="module")
def setup(spec_path):
    return _setup(spec_path)


def test_the_tuner_flies_the_campaigns_own_runs(setup, table):
    obj = setup.objective
    assert obj.n_draws == 6
    assert obj.runs_per_candidate == 6
    terms, status, _, _ = obj._simulate(obj.controller, obj.base_row[None, :])
    failed = table["status"] != "ok"
    assert failed.any()
    assert not failed.all()
    np.testing.assert_array_equal(status[0, :, 0] != 0, failed)
    j = obj.units.index("phi")
    k = objective_mod.OPI_TERMS.index("itae")
    ok = ~failed
    # the same vehicle and the same noise: the same ITAE as the campaign's table
    np.testing.assert_allclose(terms[0, ok, 0, j, k], table["itae_phi"][ok],
                               rtol=1e-12, atol=0)


def _failed_score(table, failed):
    """A failed draw's score from the campaign's own table: 1e5 (2 - share flown)."""
    flown = np.clip(table["stop_time"] / 50.0, 0.0, 1.0)      # one case per draw here
    return np.where(failed, FEASIBLE_CAP * (2.0 - flown), np.nan)


def test_failed_draws_are_penalised_by_their_share(setup, table):
    obj = setup.objective
    ev = obj.evaluate_rows(obj.base_row[None, :], check_stability=False)
    failed = table["status"] != "ok"
    assert ev.fail_share[0] == pytest.approx(failed.mean())
    assert np.all(np.isinf(ev.per_draw[0, failed]))
    assert np.all(np.isfinite(ev.per_draw[0, ~failed]))
    lost = _failed_score(table, failed)[failed]
    assert np.all((lost > FEASIBLE_CAP) & (lost < 2 * FEASIBLE_CAP))
    want = (lost.sum() + ev.per_draw[0, ~failed].sum()) / failed.size
    assert ev.opi[0] == pytest.approx(want, rel=1e-12)
    assert ev.F[0] == pytest.approx(want, rel=1e-12)
    assert ev.reasons[0] == "ok"


@pytest.mark.parametrize(("risk", "alpha"), [("worst", 0.9), ("cvar", 0.5)])
def test_the_other_measures_see_the_failures(spec_path, setup, table, risk, alpha):
    base = setup.objective.evaluate_rows(setup.objective.base_row[None, :])
    obj = _setup(spec_path, risk=risk, alpha=alpha).objective
    ev = obj.evaluate_rows(obj.base_row[None, :])
    np.testing.assert_array_equal(ev.per_draw, base.per_draw)   # the same draws, same noise
    failed = table["status"] != "ok"
    vals = np.sort(np.where(failed, _failed_score(table, failed), ev.per_draw[0]))
    want = vals[-1] if risk == "worst" else vals[-3:].mean()    # worst half of 6 draws
    assert ev.opi[0] == pytest.approx(want, rel=1e-12)


def test_a_candidates_score_does_not_depend_on_its_batch(setup, monkeypatch):
    obj = setup.objective
    a = obj.base_row.copy()
    b = obj.base_row.copy()
    b[param_layout("iadrc")["phi.k11"]] *= 1.3
    both = obj.evaluate_rows(np.stack([a, b]))
    alone = obj.evaluate_rows(b[None, :])
    monkeypatch.setattr(objective_mod, "MAX_BATCH_RUNS", 6)      # one candidate per call
    split = obj.evaluate_rows(np.stack([a, b]))
    for ev in (alone, split):
        np.testing.assert_array_equal(ev.per_draw[-1], both.per_draw[1])
        assert ev.F[-1] == both.F[1]
    np.testing.assert_array_equal(split.per_draw, both.per_draw)
    assert not np.array_equal(both.per_draw[0], both.per_draw[1])  # b is another candidate


def test_tune_over_a_campaign_end_to_end(spec_path, tmp_path, capsys):
    out = tmp_path / "t.toml"
    argv = ["tune", "--controller", "lpid", "--campaign", str(spec_path), "--units", "phi",
            "--preset", "robust", "--normalise", "lpid:paper", "--population", "4",
            "--generations", "2", "--risk", "cvar", "--alpha", "0.5", "--out", str(out),
            "--quiet"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "cvar 0.5 over 6 draws of tiny-tune" in text
    assert "failed draws:" in text
    prov = read_provenance(out)["lpid"]
    assert prov["campaign"]["digest"] == make_plan(load_campaign(str(spec_path))).digest
    assert prov["campaign"]["risk"] == "cvar"
    assert prov["campaign"]["alpha"] == 0.5
    assert prov["final_opi"] <= prov["start_opi"]      # the start is in the first population
    rep = json.loads(out.with_suffix(".json").read_text())
    assert len(rep["campaign"]["start_per_draw"]) == 6
    assert rep["campaign"]["final_fail_share"] <= rep["campaign"]["start_fail_share"] + 1e-12
    # a checkpoint made with another measure (CVaR at 0.5) cannot be resumed with CVaR at 0.6
    resumed = [a if a != "0.5" else "0.6" for a in argv] + ["--resume", "--generations", "3"]
    assert main(resumed) == 2
    assert "resume.risk" in capsys.readouterr().err


def test_campaign_seed_and_presets_overrides(spec_path, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    small = tmp_path / "one.toml"
    small.write_bytes(tomli_w.dumps({**SPEC, "samples": 1, "grid": {}}).encode())
    preset = tmp_path / "mine.toml"
    robust = (Path(__file__).parents[2] / "src/iadrc/presets/robust.toml").read_text()
    preset.write_text(robust)
    # two presets both named "robust": refused (one name would label both presets' runs)
    assert main(["campaign", str(small), "--presets", "robust,mine.toml", "--quiet"]) == 2
    assert "presets[1]" in capsys.readouterr().err
    preset.write_text(robust.replace('name = "robust"', 'name = "mine"'))
    assert main(["campaign", str(small), "--seed", "5", "--presets", "robust,mine.toml",
                 "--quiet"]) == 0
    saved = (tmp_path / "results/campaign/tiny-tune-seed5-robust+mine/campaign.toml").read_text()
    assert "seed = 5" in saved
    assert str(preset.resolve()) in saved
    a = make_plan(load_campaign(str(small)))
    b = make_plan(CampaignSpec.from_dict({**load_campaign(str(small)).to_dict(), "seed": 5}))
    assert a.digest != b.digest
    assert not np.array_equal(a.draws, b.draws)


def test_robust_campaign_beats_robust_on_held_out_small_motors():
    """The held-out finding of docs/guide/tuning.md, on its hardest columns: payload-and-motors
    with seed 2 (draws and noise the tuner never met), thrust-to-weight 1.8 and 2.2, three
    motor lags, 16 payloads. Full campaign: IADRC 71 -> 79, LPID 25 -> 72, NLPID 35 -> 55 of 96
    here, the IADRC ahead in both presets."""
    d = load_campaign("payload-and-motors").to_dict()
    d.update(seed=2, presets=["robust", "robust-campaign"],
             grid={"vehicle.thrust_to_weight": {"values": [1.8, 2.2]},
                   "vehicle.tau": {"values": [0.005, 0.02, 0.04]}})
    plan = make_plan(CampaignSpec.from_dict(d))
    from iadrc.campaign.plan import run_chunk

    chunks = [run_chunk(plan, c) for c in range(plan.n_chunks)]
    col = {k: np.concatenate([c[k] for c in chunks]) for k in ("preset", "controller", "status")}
    assert col["status"].size == 6 * 96
    ok = {(p, k): int(np.sum((col["preset"] == p) & (col["controller"] == k)
                             & (col["status"] == "ok")))
          for p in ("robust", "robust-campaign") for k in ("iadrc", "lpid", "nlpid")}
    for k in ("iadrc", "lpid", "nlpid"):
        assert ok[("robust-campaign", k)] >= ok[("robust", k)] + 5, ok
    for p in ("robust", "robust-campaign"):
        assert ok[(p, "iadrc")] > max(ok[(p, "lpid")], ok[(p, "nlpid")]), ok
