"""The tutorials run as printed and write what their pages say they write.

Each tutorial is a page, docs/tutorials/<name>.md, whose commands live in a script,
docs/tutorials/<name>.sh, included section by section into the page (pymdownx.snippets,
``--8<-- "docs/tutorials/<name>.sh:<section>"``). Here each script runs with bash from
the repository's root into a folder of pytest's, with this interpreter's environment
first on the PATH (its ``iadrc`` and ``python``), and its outputs are read back: the
designed preset's gains against the vehicle file, the stability verdicts, finite step
metrics, the verdict grid, the campaign's run count against the budget its file asks
for, the replay, and the exported C program's numbers against a Python
:class:`~iadrc.control.StepController` stepped here through the same inputs.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from iadrc.conditions import load_vehicle
from iadrc.control import make_controller
from iadrc.interop.c import find_compiler
from iadrc.model import wrench_to_rotor_speeds

ROOT = Path(__file__).resolve().parents[2]
TUTORIALS = ROOT / "docs" / "tutorials"
NAMES = ("first-comparison", "campaign-report", "exporting-c")
#: the kinds a designed preset has, and the tasks of iadrc compare
KINDS = ("iadrc", "lpid", "nlpid", "se3", "cascade")
TASKS = ("roll_step", "altitude_step", "position_step", "hover", "helix", "rotor_loss",
         "disturbance")

pytestmark = pytest.mark.skipif(shutil.which("bash") is None, reason="no bash on this machine")


def _run(name: str, folder: Path, **env: str) -> str:
    """Run docs/tutorials/<name>.sh into ``folder``; its stdout (exit 0 required)."""
    bin_dir = str(Path(sys.executable).parent)
    proc = subprocess.run(
        ["bash", str(TUTORIALS / f"{name}.sh"), str(folder)], cwd=ROOT, capture_output=True,
        text=True, timeout=1800,
        env={**os.environ, "PATH": bin_dir + os.pathsep + os.environ.get("PATH", ""), **env})
    assert proc.returncode == 0, (f"{name}.sh exited {proc.returncode}\n"
                                  f"{proc.stdout[-5000:]}\n{proc.stderr[-5000:]}")
    return proc.stdout


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


# ---------------------------------------------------------------------------
# the pages show their scripts
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_each_page_includes_every_step_of_its_script(name):
    """Every command of the script is in a snippet section, and the page includes every
    section, so no step the script runs is missing from the page."""
    script = (TUTORIALS / f"{name}.sh").read_text()
    page = (TUTORIALS / f"{name}.md").read_text()
    sections = re.findall(r"^# --8<-- \[start:([\w-]+)\]$", script, flags=re.M)
    assert len(sections) >= 3
    assert sections == re.findall(r"^# --8<-- \[end:([\w-]+)\]$", script, flags=re.M)
    for s in sections:
        assert page.count(f'--8<-- "docs/tutorials/{name}.sh:{s}"') == 1, s
    outside = re.sub(r"^# --8<-- \[start:([\w-]+)\]$.*?^# --8<-- \[end:\1\]$", "", script,
                     flags=re.M | re.S)
    commands = [line for line in outside.splitlines()
                if line.strip() and not line.lstrip().startswith("#")]
    assert commands == ["set -euo pipefail"]
    # the files the scripts copy in exist and are shown on their pages
    for f in re.findall(r'"\$here/([\w.-]+)"', script):
        assert (TUTORIALS / f).is_file(), f
        assert f'--8<-- "docs/tutorials/{f}"' in page, f


# ---------------------------------------------------------------------------
# 1. a first comparison on your own vehicle
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def first(tmp_path_factory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("tutorial") / "first-comparison"
    return out, _run("first-comparison", out)


def test_the_design_holds_gains_for_the_vehicle_in_the_file(first):
    out, _ = first
    vehicle = tomllib.loads((out / "my-quad.toml").read_text())
    body, rotors = vehicle["body"], vehicle["rotors"]
    preset = tomllib.loads((out / "my-quad-design.toml").read_text())
    assert preset["meta"]["vehicle"] == vehicle["name"] == "my-quad"
    units = preset["iadrc"]
    # b0 is the true input gain of each unit in the paper's units
    assert units["z"]["b0"] == pytest.approx(1.0 / body["m"], rel=1e-12)
    assert units["phi"]["b0"] == pytest.approx(rotors["b"] * rotors["l"] / body["Ix"], rel=1e-12)
    assert units["psi"]["b0"] == pytest.approx(rotors["d"] / body["Iz"], rel=1e-12)
    # omega_o = 4 omega_c, k11 = omega_c^2, k21 = 2 omega_c; omega_c as the table printed it
    table = (out / "design.txt").read_text()
    for unit in ("z", "phi", "theta", "psi"):
        g = units[unit]
        wc = g["omega_o"] / 4.0
        assert wc > 0.1
        assert g["k11"] == pytest.approx(wc**2, rel=1e-9)
        assert g["k21"] == pytest.approx(2.0 * wc, rel=1e-9)
        printed = re.search(rf"^\s+iadrc\s+{unit}\s+(\S+)", table, flags=re.M)
        assert printed is not None, unit
        assert printed.group(1) == f"{wc:.3g}", unit
    assert all(_finite(k) and k > 0 for k in preset["se3"]["kp_att"] + preset["se3"]["kd_att"])


def test_the_packaged_preset_fails_the_check_the_design_passes(first):
    out, stdout = first
    robust = (out / "robust-stability.txt").read_text()
    assert "NOT STABLE" in robust
    assert "exit 1" in stdout
    designed = (out / "stability.txt").read_text()
    assert designed.count("verdict: STABLE") == 4
    assert "NOT STABLE" not in designed
    assert "all units stable" in designed
    assert designed.count("design rule 30 deg / 6 dB: met") == 4


def test_both_kinds_fly_the_steps_with_finite_metrics(first):
    out, stdout = first
    settling = {}
    for kind in ("iadrc", "se3"):
        metrics = json.loads((out / f"sim-{kind}" / "metrics.json").read_text())
        assert metrics["meta"]["vehicle"] == "my-quad"
        assert metrics["meta"]["controller_kind"] == kind
        assert metrics["meta"]["preset"] == "designed-my-quad"
        rows = metrics["rows"]
        assert {r["case"] for r in rows} == {"roll", "climb"}
        assert all(r["status"] == "ok" and r["stop_time"] == 8.0 for r in rows)
        roll = next(r for r in rows if r["case"] == "roll" and r["channel"] == "phi")
        climb = next(r for r in rows if r["case"] == "climb" and r["channel"] == "z")
        for r, limit in ((roll, 10.0), (climb, 5.0)):     # the targets the page quotes
            assert _finite(r["overshoot_pct"])
            assert 0.0 <= r["overshoot_pct"] < limit
            assert _finite(r["settling_s"])
            assert r["settling_s"] > 0.0
        settling[kind] = roll["settling_s"]
        assert f"{kind:6s} roll step: overshoot {roll['overshoot_pct']:.2f} %" in stdout
    assert settling["se3"] < settling["iadrc"]            # "se3 settles sooner"


def test_the_verdict_grid_has_a_figure_or_a_status_per_cell(first):
    out, stdout = first
    verdict = json.loads((out / "compare" / "verdict.json").read_text())
    assert verdict["vehicle"] == "my-quad"
    assert verdict["presets"] == dict.fromkeys(KINDS, "designed-my-quad")
    assert verdict["verdict"][0] in stdout
    assert set(verdict["figures"]) == set(KINDS)
    assert set(verdict["targets_met"]) == set(TASKS)
    for kind, cells in verdict["figures"].items():
        assert set(cells) == set(TASKS), kind
        for task, cell in cells.items():
            if cell["value"] is None:
                assert cell["status"] != "ok", (kind, task)
            else:
                assert _finite(cell["value"]), (kind, task)
    # every task has a kind that flew it, and the roll step is one the IADRC flies
    assert all(any(verdict["figures"][k][t]["value"] is not None for k in KINDS) for t in TASKS)
    assert _finite(verdict["figures"]["iadrc"]["roll_step"]["value"])
    assert (out / "compare" / "verdict.html").stat().st_size > 1000


# ---------------------------------------------------------------------------
# 2. a campaign and its report
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("tutorial") / "campaign-report"
    return out, _run("campaign-report", out)


def test_the_campaign_flies_the_runs_its_file_asks_for(campaign):
    out, _ = campaign
    spec = tomllib.loads((out / "small-campaign.toml").read_text())
    asked = spec["samples"] * len(spec["controllers"]) * len(spec["presets"])
    assert 20 <= asked <= 50                     # a small budget
    summary = json.loads((out / "campaign" / "summary.json").read_text())
    assert summary["campaign"] == spec["name"]
    assert summary["runs"] == asked
    assert summary["parameters"] == list(spec["vary"])
    runs = pd.read_parquet(out / "campaign" / "runs.parquet")
    assert len(runs) == asked
    assert len(summary["controllers"]) == len(spec["controllers"])
    for label, c in summary["controllers"].items():
        kind = label.split(":")[0]
        mine = runs[runs["controller"] == kind]
        assert c["runs"] == len(mine) == spec["samples"]
        assert sum(c["statuses"].values()) == c["runs"]
        assert c["ok"] == c["statuses"].get("ok", 0) == int((mine["status"] == "ok").sum())
        lo, hi = c["wilson95"]
        assert 0.0 <= lo <= c["ok"] / c["runs"] <= hi <= 1.0
        assert c["worst"], label
    for name, d in spec["vary"].items():        # every draw inside its distribution's range
        assert runs[name].between(d["low"], d["high"]).all(), name
    report = (out / "campaign" / "report.html").read_text(encoding="utf-8")
    assert "Worst runs" in report


def test_the_worst_run_replays_bit_identically(campaign):
    out, stdout = campaign
    summary = json.loads((out / "campaign" / "summary.json").read_text())
    worst = summary["controllers"]["iadrc:robust"]["worst"][0]
    assert int((out / "worst-run.txt").read_text()) == worst["run"]
    replay = out / "campaign" / f"replay-{worst['run']}"
    assert (replay / "run.png").stat().st_size > 1000
    assert (replay / "result.csv").is_file()
    assert re.search(rf"^run {worst['run']}: iadrc:robust .* status {worst['status']}", stdout,
                     flags=re.M)
    assert "bit-identical to its row" in stdout


# ---------------------------------------------------------------------------
# 3. exporting C
# ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> tuple[Path, str]:
    cc = find_compiler()
    if cc is None:
        pytest.skip("no C compiler on this machine (cc, gcc or clang); .ci/run installs one")
    out = tmp_path_factory.mktemp("tutorial") / "exporting-c"
    return out, _run("exporting-c", out, CC=cc)


def test_the_c_program_prints_the_python_controllers_numbers(exported):
    out, stdout = exported
    header = (out / "lib" / "iadrc.h").read_text()
    assert "preset 'designed-x500'" in header
    assert "vehicle 'x500'" in header
    rows = np.loadtxt(out / "steps.txt", ndmin=2)
    assert rows.shape == (10, 10)
    # the same inputs as docs/tutorials/exporting-c-main.c, stepped here in Python
    ctl = make_controller("iadrc", "designed-x500", T=0.01, vehicle="x500")
    plant = load_vehicle("x500").to_params(rotor_limits=True)
    meas = np.zeros(12)
    meas[2] = -1.0
    ref = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    ctl.reset(meas, ref)
    ref[3] = 10.0 * (np.pi / 180.0)
    for k, row in enumerate(rows):
        wrench = ctl.step(meas, ref)
        omega, saturated = wrench_to_rotor_speeds(wrench, plant)
        assert int(row[0]) == k
        np.testing.assert_allclose(row[1:5], wrench, rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(row[5:9], omega, rtol=1e-12, atol=0.0)
        assert int(row[9]) == int(saturated.sum())
    assert rows[0, 1] == pytest.approx(2.0 * 9.81, rel=1e-12)   # hover thrust: m g
    assert np.all(np.diff(rows[:, 2]) > 0.0)       # the roll torque ramps up: the step acts
    # the script's own check ran and passed
    printed = re.search(r"^10 steps, largest relative difference C - Python: (\S+)$", stdout,
                        flags=re.M)
    assert printed is not None
    assert float(printed.group(1)) <= 1e-12
