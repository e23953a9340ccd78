"""Requirements in a campaign: a robustness column per requirement, the summary's shares and
least robust runs recounted from the table, exact replay, CSV tables with -inf."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from iadrc.campaign import CampaignSpec
from iadrc.campaign.replay import replay
from iadrc.campaign.run import read_table, run_campaign
from iadrc.campaign.summary import summarise
from iadrc.errors import ConfigError
from iadrc.outdir import OutputFolder

#: A 4 s roll step of 8 deg at 1 s; heavy draws make the PIDs overshoot or crash.
SCENARIO = {
    "description": "a roll step, judged by requirements",
    "duration": 4.0, "T": 0.01, "h": 0.002, "channels": ["phi"],
    "reference": {"phi": {"type": "steps", "steps": [[1.0, 8.0]]}},
    "requirements": {"settle": "eventually[0, 2.5] always (abs(phi - phi_ref) < 1 deg)",
                     "floor": "always (altitude > -0.2)"},
    "case": [{"name": "step"}],
}


def _files(tmp: Path, **campaign) -> Path:
    (tmp / "step.toml").write_bytes(tomli_w.dumps(SCENARIO).encode())
    spec = {"name": "req", "seed": 5, "scenarios": ["step.toml"], "controllers": ["iadrc", "lpid"],
            "presets": ["robust"], "samples": 4, "chunk_runs": 4,
            "vary": {"vehicle.m": {"dist": "uniform", "low": 0.8, "high": 2.2, "relative": True}},
            "requirements": {"tilt": "always (tilt < 20 deg)"}, **campaign}
    p = tmp / "campaign.toml"
    p.write_bytes(tomli_w.dumps(spec).encode())
    return p


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("req")
    spec = _files(tmp)
    res = run_campaign(spec, OutputFolder(tmp / "out").check(), progress=False)
    return tmp, res


def test_each_requirement_has_a_robustness_column_recounted_in_the_summary(flown):
    _, res = flown
    t = res.table
    cols = [c for c in t.column_names if c.startswith("robustness_")]
    assert cols == ["robustness_tilt", "robustness_settle", "robustness_floor"]
    s = summarise(res.plan, t)
    kinds = np.array(t.column("controller").to_pylist())
    for name in ("tilt", "settle", "floor"):
        rho = t.column(f"robustness_{name}").to_numpy()
        unit = 180 / math.pi if name in ("tilt", "settle") else 1.0     # shown in deg
        for k in ("iadrc", "lpid"):
            r = s["controllers"][f"{k}:robust"]["requirements"][name]
            mine = rho[kinds == k]
            assert r["runs"] == mine.size == 4
            assert r["met"] == int((mine >= 0).sum())
            least = r["least"][0]
            worst = mine.min()
            if math.isinf(worst):
                assert least["robustness"] == "-inf"
            else:
                assert least["robustness"] == pytest.approx(worst * unit, rel=1e-12)
    # the study is not trivial: some run misses the settling requirement
    assert (t.column("robustness_settle").to_numpy() < 0).any()
    assert (t.column("robustness_settle").to_numpy() >= 0).any()


def test_a_replayed_run_gives_its_robustness_and_the_formula_holds_on_its_arrays(flown):
    """The replay of every run recomputes its robustness columns bit for bit; on the full
    recording, the tilt margin is 20 deg minus the largest tilt, written here."""
    tmp, res = flown
    for run in range(res.plan.n_runs):
        rep = replay(tmp / "out", run)
        assert rep.mismatched == [], (run, rep.mismatched)
        r = rep.result
        n = r.valid(0).stop
        phi, theta = r.states[0, :n, 6], r.states[0, :n, 7]
        tilt = np.arccos(np.cos(phi) * np.cos(theta))
        if r.status[0] == 0:
            assert rep.replayed["robustness_tilt"] == pytest.approx(
                math.radians(20) - tilt.max(), abs=1e-12)
        else:
            assert rep.replayed["robustness_tilt"] == -math.inf


def test_a_csv_table_keeps_minus_infinity(flown, tmp_path):
    tmp, res = flown
    spec = tmp / "campaign.toml"
    other = run_campaign(spec, OutputFolder(tmp_path / "csv").check(), progress=False, fmt="csv")
    t = read_table(tmp_path / "csv" / "runs.csv")
    for c in ("robustness_tilt", "robustness_settle", "robustness_floor"):
        a, b = t.column(c).to_numpy(), res.table.column(c).to_numpy()
        assert np.array_equal(a, b), c
    assert other.table.num_rows == res.table.num_rows


def test_one_name_two_formulas_is_refused(tmp_path):
    import tomllib

    spec = _files(tmp_path, requirements={"floor": "always (altitude > 0.5)"})
    with pytest.raises(ConfigError, match="requirements.floor = 'always \\(altitude > -0.2\\)' "
                                          "is invalid: one formula per name"):
        CampaignSpec.from_dict(tomllib.loads(spec.read_text()), "req", str(spec))


def test_simulate_reports_a_scenarios_requirements(tmp_path):
    """``iadrc simulate`` on a scenario with requirements prints and records each one's
    robustness per case; the tilt margin is 20 deg minus the largest tilt of result.npz."""
    import json
    import subprocess
    import sys

    from iadrc.sim import SimResult

    doc = {**SCENARIO, "requirements": {"tilt": "always (tilt < 20 deg)"}}
    (tmp_path / "step.toml").write_bytes(tomli_w.dumps(doc).encode())
    p = subprocess.run([sys.executable, "-m", "iadrc.cli", "simulate", str(tmp_path / "step.toml"),
                        "--preset", "robust", "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    assert "requirement tilt (always (tilt < 20 deg)): met in 1 of 1 cases" in p.stdout
    got = json.loads((tmp_path / "out" / "metrics.json").read_text())["requirements"]
    res = SimResult.load_npz(tmp_path / "out" / "result.npz")
    phi, theta = res.states[0, :, 6], res.states[0, :, 7]
    tilt = np.degrees(np.arccos(np.cos(phi) * np.cos(theta)))
    assert got[0]["unit"] == "deg"
    assert got[0]["robustness"]["step"] == pytest.approx(20.0 - tilt.max(), abs=1e-9)


def test_a_grid_campaign_maps_each_requirement(tmp_path):
    """With a grid, the report draws per requirement the share of each cell's runs meeting it,
    and its summary counts every requirement's runs."""
    from iadrc.campaign.report import write_report

    spec = _files(tmp_path, samples=2, grid={"vehicle.tau": {"values": [0.01, 0.05]}})
    res = run_campaign(spec, OutputFolder(tmp_path / "out").check(), progress=False,
                       report=write_report)
    figs = sorted(p.name for p in (tmp_path / "out" / "figures").glob("map-requirement-*"))
    assert figs == ["map-requirement-floor.png", "map-requirement-settle.png",
                    "map-requirement-tilt.png"]
    html = (tmp_path / "out" / "report.html").read_text()
    assert "Robustness map: requirement settle" in html
    assert "id='requirements'" in html
    assert res.table.num_rows == 2 * 2 * 2


def test_the_geometric_and_px4_kinds_fly_campaigns_and_replay_exactly(tmp_path):
    """se3 and cascade (with a designed preset, which has all five kinds) fly a campaign;
    each of their runs replays bit for bit, requirements included. A preset without a
    kind's section is refused naming it."""
    spec = _files(tmp_path, controllers=["iadrc", "se3", "cascade"], presets=["designed-paper"],
                  samples=2)
    res = run_campaign(spec, OutputFolder(tmp_path / "out").check(), progress=False)
    kinds = res.table.column("controller").to_pylist()
    assert kinds == ["iadrc", "se3", "cascade"] * 2
    for run in range(res.plan.n_runs):
        rep = replay(tmp_path / "out", run)
        assert rep.mismatched == [], (kinds[run], rep.mismatched)
    import tomllib

    bad = _files(tmp_path, controllers=["se3"], presets=["robust"])
    with pytest.raises(ConfigError, match=r"presets\[0\] = 'robust' is invalid: a preset with a "
                                          "section for each controller"):
        CampaignSpec.from_dict(tomllib.loads(bad.read_text()), "req", str(bad))
