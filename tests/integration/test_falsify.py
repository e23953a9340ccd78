"""Falsification: a search that finds a violation, whose conditions fly again bit for bit as
a one-draw campaign; seeded, resumable, and the command's files and exit codes."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import iadrc.falsify as fz
from iadrc.campaign import load_campaign
from iadrc.campaign.run import run_campaign
from iadrc.outdir import OutputFolder

SCENARIO = {
    "description": "a roll step, judged by a settling requirement",
    "duration": 3.0, "T": 0.01, "h": 0.002, "channels": ["phi"],
    "reference": {"phi": {"type": "steps", "steps": [[0.5, 8.0]]}},
    "requirements": {"settle": "eventually[0, 2] always (abs(phi - phi_ref) < 1.5 deg)"},
    "case": [{"name": "step"}],
}
CAMPAIGN = {
    "name": "fz", "seed": 7, "scenarios": ["step.toml"], "controllers": ["iadrc", "lpid"],
    "samples": 2,
    "vary": {"vehicle.m": {"dist": "uniform", "low": 0.8, "high": 2.0, "relative": True},
             "vehicle.tau": {"dist": "uniform", "low": 0.005, "high": 0.06}},
    "requirements": {"tilt": "always (tilt < 12 deg)"},
}


@pytest.fixture
def spec_file(tmp_path: Path) -> Path:
    (tmp_path / "step.toml").write_bytes(tomli_w.dumps(SCENARIO).encode())
    p = tmp_path / "campaign.toml"
    p.write_bytes(tomli_w.dumps(CAMPAIGN).encode())
    return p


def _req(spec, name):
    return next(r for r in fz_requirements(spec) if r.name == name)


def fz_requirements(spec):
    return spec.all_requirements()


def test_the_least_robust_conditions_fly_again_as_a_one_draw_campaign(spec_file, tmp_path):
    spec = load_campaign(spec_file)
    req = _req(spec, "settle")
    s = fz.falsify(spec, req, "lpid", "robust", budget=48, method="cmaes", seed=1, worst=True)
    assert s.runs == 48 == 6 * 8
    u, rho = s.best()
    assert rho == min(np.concatenate([g.robustness for g in s.generations]))
    doc = fz.falsified_campaign(spec, s, u)
    f = tmp_path / "again.toml"
    f.write_bytes(tomli_w.dumps(doc).encode())
    res = run_campaign(f, OutputFolder(tmp_path / "again").check(), progress=False)
    again = res.table.column("robustness_settle").to_numpy()
    assert again.shape == (1,)
    assert again[0] == rho                              # bit for bit
    # its conditions are the candidate's, inside the campaign's box
    vals = s.values(u)
    assert 0.8 <= vals["vehicle.m"] <= 2.0
    assert 0.005 <= vals["vehicle.tau"] <= 0.06
    assert res.table.column("vehicle.m").to_numpy()[0] == vals["vehicle.m"]


def test_a_search_is_seeded_and_resumes_to_the_uninterrupted_result(spec_file, monkeypatch):
    spec = load_campaign(spec_file)
    req = _req(spec, "tilt")
    kw = {"budget": 40, "method": "cmaes", "seed": 3, "worst": True}
    whole = fz.falsify(spec, req, "iadrc", "robust", **kw)
    again = fz.falsify(spec, req, "iadrc", "robust", **kw)
    for a, b in zip(whole.generations, again.generations, strict=True):
        assert np.array_equal(a.u, b.u)
        assert np.array_equal(a.robustness, b.robustness)
    # Ctrl-C during the third generation: two kept, then the same call resumes from them
    real = fz._Flyer.fly
    calls = []

    def interrupted(self, u):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(self, u)

    monkeypatch.setattr(fz._Flyer, "fly", interrupted)
    cut = fz.falsify(spec, req, "iadrc", "robust", **kw)
    assert cut.interrupted
    assert len(cut.generations) == 2
    monkeypatch.setattr(fz._Flyer, "fly", real)
    flown = []
    monkeypatch.setattr(fz._Flyer, "fly", lambda self, u: flown.append(1) or real(self, u))
    resumed = fz.falsify(spec, req, "iadrc", "robust", recorded=cut.generations, **kw)
    assert len(flown) == len(whole.generations) - 2            # the recorded ones not flown
    for a, b in zip(whole.generations, resumed.generations, strict=True):
        assert np.array_equal(a.u, b.u)
        assert np.array_equal(a.robustness, b.robustness)
    # a history that the method does not give again is refused, not trusted
    bad = [fz.Generation(g.u + 0.01, g.robustness, g.runs) for g in cut.generations]
    with pytest.raises(Exception, match="does not replay"):
        fz.falsify(spec, req, "iadrc", "robust", recorded=bad, **kw)


def test_random_search_is_uniform_in_the_box_and_stops_after_the_first_violation(spec_file):
    spec = load_campaign(spec_file)
    req = _req(spec, "settle")
    s = fz.falsify(spec, req, "lpid", "robust", budget=400, method="random", seed=2)
    rho = np.concatenate([g.robustness for g in s.generations])
    assert s.first_violation is not None
    g, c = s.first_violation
    assert len(s.generations) == g + 1                          # stopped after that one
    first = int(np.flatnonzero(rho < 0)[0])
    assert s.runs_to_first_violation == first + 1               # one run per candidate
    u = np.concatenate([x.u for x in s.generations])
    assert u.min() >= 0.0
    assert u.max() <= 1.0


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "iadrc.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=900)


def test_the_command_writes_its_files_and_exits_1_on_a_violation(spec_file, tmp_path):
    out = tmp_path / "out"
    p = _cli("falsify", str(spec_file), "--requirement", "settle", "--controller", "lpid",
             "--budget", "32", "--method", "both", "--quiet", "--out", str(out), cwd=tmp_path)
    assert "Traceback" not in p.stderr
    doc = json.loads((out / "falsify.json").read_text())
    found = [r["violated"] for r in doc["searches"].values()]
    assert p.returncode == (1 if any(found) else 0), p.stderr
    assert any(found)
    assert sorted(doc["searches"]) == ["lpid:robust cmaes", "lpid:robust random"]
    for r in doc["searches"].values():
        assert (out / r["file"]).is_file()
        assert (out / r["figure"]).read_bytes()[:4] == b"\x89PNG"    # the run's figure
        assert str(tmp_path) not in (out / r["file"]).read_text()     # no machine path
        least = r["least_robustness"]
        assert least in ("inf", "-inf") or math.isfinite(least)
    assert (out / "search.png").read_bytes()[:4] == b"\x89PNG"
    html = (out / "report.html").read_text()
    assert html.index("verdict") < html.index("The search")          # the verdict first
    assert "lpid:robust cmaes" in html
    assert sorted(x.name for x in (out / "history").iterdir()) == [
        "lpid-robust-cmaes.json", "lpid-robust-random.json"]
    # the same command again: the recorded generations are replayed, nothing new is flown
    again = _cli("falsify", str(spec_file), "--requirement", "settle", "--controller", "lpid",
                 "--budget", "32", "--method", "both", "--quiet", "--out", str(out), cwd=tmp_path)
    assert again.returncode == p.returncode
    assert json.loads((out / "falsify.json").read_text())["searches"] == doc["searches"]


@pytest.mark.parametrize(("args", "words"), [
    (["--requirement", "nope"], "--requirement = 'nope' is invalid: one of ['tilt', 'settle']"),
    (["--controller", "se3"], "--controller = 'se3' is invalid: a controller of the campaign"),
    (["--budget", "3"], "--budget = 3 is invalid: at least one generation"),
    (["--budget", "0"], "a whole number >= 1"),
])
def test_bad_options_are_named(spec_file, tmp_path, args, words):
    p = _cli("falsify", str(spec_file), "--quiet", "--out", str(tmp_path / "o"), *args,
             cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert words in p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()                        # refused before --out


def test_a_campaign_without_requirements_is_refused(tmp_path):
    p = _cli("falsify", "payload-and-motors", "--quiet", "--out", str(tmp_path / "o"),
             cwd=tmp_path)
    assert p.returncode == 2
    assert "a campaign with requirements" in p.stderr
    assert not (tmp_path / "o").exists()


def test_tuning_on_a_requirement_scores_its_worst_draw(spec_file, tmp_path):
    """``tune --campaign --requirement --risk worst``: the start's score is minus the least
    robustness over the campaign's draws, as ``iadrc campaign`` measures it on the same
    runs; the GA's result is no worse (elitist, the start is seeded)."""
    from dataclasses import replace

    from iadrc.tune import TuneConfig, tune

    cfg = TuneConfig(controller="iadrc", campaign=str(spec_file), requirement="settle",
                     risk="worst", units=("phi",), population=4, generations=2,
                     preset="robust")
    res = tune(cfg, out=None, checkpoint=None, progress=False)
    spec = load_campaign(spec_file)
    camp = run_campaign(replace(spec, controllers=("iadrc",)),
                        OutputFolder(tmp_path / "c").check(), progress=False)
    rho = camp.table.column("robustness_settle").to_numpy()
    assert res.start_opi == pytest.approx(-math.degrees(rho.min()), rel=1e-12)
    assert res.best_opi <= res.start_opi


def test_a_requirement_needs_a_campaign_and_a_known_name(spec_file, tmp_path):
    p = _cli("tune", "--controller", "iadrc", "--requirement", "settle", "--out",
             str(tmp_path / "t.toml"), cwd=tmp_path)
    assert p.returncode == 2
    assert "--requirement = 'settle' is invalid: unset unless --campaign" in p.stderr
    p = _cli("tune", "--controller", "iadrc", "--campaign", str(spec_file), "--requirement",
             "nope", "--out", str(tmp_path / "t.toml"), cwd=tmp_path)
    assert p.returncode == 2
    assert "requirement = 'nope' is invalid: a requirement of the campaign" in p.stderr


def test_a_held_out_check_of_another_preset_names_it_not_its_path(spec_file, tmp_path):
    from dataclasses import replace

    from iadrc.presets import load_preset

    mine = tmp_path / "mine.toml"
    replace(load_preset("robust"), name="mine").to_toml(mine)
    out = tmp_path / "held"
    p = _cli("falsify", str(spec_file), "--presets", str(mine), "--controller", "lpid",
             "--requirement", "settle", "--budget", "16", "--quiet", "--out", str(out),
             cwd=tmp_path)
    assert p.returncode in (0, 1), p.stderr
    text = (out / "falsify.json").read_text()
    assert str(tmp_path) not in text
    doc = json.loads(text)
    assert [r["preset"] for r in doc["searches"].values()] == ["mine"]
    assert list(doc["searches"]) == ["lpid:mine cmaes"]


def test_ctrl_c_keeps_the_generations_flown_and_the_same_command_continues(spec_file, tmp_path,
                                                                          monkeypatch, capsys):
    """Ctrl-C in the second generation: exit 130, the first generation's history kept, no
    falsify.json; the same command then gives what an uninterrupted one gives."""
    from iadrc.cli import main

    args = ["falsify", str(spec_file), "--requirement", "tilt", "--controller", "iadrc",
            "--budget", "24", "--worst", "--quiet"]
    real = fz._Flyer.fly
    calls = []

    def interrupted(self, u):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(self, u)

    monkeypatch.setattr(fz._Flyer, "fly", interrupted)
    assert main([*args, "--out", str(tmp_path / "a")]) == 130
    assert "interrupted" in capsys.readouterr().err
    hist = json.loads((tmp_path / "a" / "history" / "iadrc-robust-cmaes.json").read_text())
    assert len(hist["generations"]) == 1
    assert not (tmp_path / "a" / "falsify.json").exists()
    monkeypatch.setattr(fz._Flyer, "fly", real)
    assert main([*args, "--out", str(tmp_path / "a")]) in (0, 1)
    assert main([*args, "--out", str(tmp_path / "b")]) in (0, 1)
    a = json.loads((tmp_path / "a" / "falsify.json").read_text())["searches"]
    b = json.loads((tmp_path / "b" / "falsify.json").read_text())["searches"]
    assert a == b


def test_infinities_survive_the_history_and_a_shorter_budget_replays_no_further(spec_file):
    """+inf (met on an empty window) and -inf (stopped) are stored as themselves; a resume
    with a smaller budget replays only the generations that budget allows; one candidate a
    generation is refused (CMA-ES ranks at least two)."""
    from iadrc.commands.falsify import _json_num, _num
    from iadrc.errors import ConfigError

    for v in (math.inf, -math.inf, 1.5):
        assert _num(json.loads(json.dumps(_json_num(v)))) == v
    spec = load_campaign(spec_file)
    req = _req(spec, "tilt")
    whole = fz.falsify(spec, req, "iadrc", "robust", budget=32, method="random", seed=4,
                       worst=True)
    assert len(whole.generations) == 4
    short = fz.falsify(spec, req, "iadrc", "robust", budget=16, method="random", seed=4,
                       worst=True, recorded=whole.generations)
    assert short.runs == 16
    assert len(short.generations) == 2
    with pytest.raises(ConfigError, match="--population = 1 is invalid: at least 2"):
        fz.falsify(spec, req, "iadrc", "robust", budget=32, population=1)
