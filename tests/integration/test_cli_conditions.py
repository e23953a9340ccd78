"""``--vehicle`` and ``--conditions`` on simulate, tune and reproduce, end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from iadrc.cli import main
from iadrc.sim import SimResult
from iadrc.study import column_label, run_study
from iadrc.tune import read_provenance

SHORT = """
name = "short"
description = "one short pitch step case for the CLI tests"
duration = 3.0
T = 0.01
h = 0.001
[initial]
z = 1.0
[reference]
z = 1.0
[[case]]
name = "theta"
reference = { theta = { type = "steps", initial = 0.0, steps = [[0.5, 5.0]] } }
"""


def test_simulate_on_the_realistic_vehicle_records_rotors_and_measurements(tmp_path, capsys):
    out = tmp_path / "r"
    rc = main(["simulate", "disturbance-roll-pitch", "--controller", "iadrc", "--preset",
               "robust", "--conditions", "realistic", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "vehicle paper under realistic" in text
    res = SimResult.load_npz(out / "result.npz")
    assert res.rotor_speeds is not None
    assert res.measurements is not None
    om = res.rotor_speeds[0]
    assert np.all(om >= 0.0)
    assert np.all(om <= 277.7785102978447 + 1e-9)
    noise = res.measurements[0, 1:, 9] - res.states[0, :-1, 9]   # one period late
    assert 0.01 < noise.std() < 0.04                            # onboard: 0.02 rad/s
    meta = json.loads((out / "metrics.json").read_text())["rows"][0]
    assert meta["preset"] == "robust/realistic"


def test_simulate_ideal_is_the_default_and_unchanged(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    base = ["simulate", "mass", "--controller", "lpid", "--preset", "tuned"]
    assert main([*base, "--out", str(a)]) == 0
    assert main([*base, "--conditions", "ideal", "--out", str(b)]) == 0
    ra, rb = SimResult.load_npz(a / "result.npz"), SimResult.load_npz(b / "result.npz")
    np.testing.assert_array_equal(ra.states, rb.states)
    assert ra.rotor_speeds is None


@pytest.mark.parametrize(("option", "value", "shown"), [
    ("--conditions", "stormy", "conditions"),
    ("--vehicle", "jumbo", "vehicle"),
])
def test_unknown_world_names_exit_2(tmp_path, capsys, option, value, shown):
    rc = main(["simulate", "mass", option, value, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2
    assert value in err
    assert shown in err
    assert "Traceback" not in err
    assert not (tmp_path / "o" / "result.npz").exists()


def test_tune_under_realistic_conditions_records_them(tmp_path):
    sc = tmp_path / "short.toml"
    sc.write_text(SHORT)
    out = tmp_path / "t.toml"
    rc = main(["tune", "--controller", "lpid", "--preset", "robust", "--scenario", str(sc),
               "--units", "theta", "--population", "4", "--generations", "2", "--seed", "3",
               "--conditions", "realistic", "--normalise", "lpid:paper", "--quiet",
               "--out", str(out)])
    assert rc == 0
    prov = read_provenance(out)["lpid"]
    assert prov["conditions"] == "realistic"
    assert prov["vehicle"] == "paper"
    assert prov["normalised_by"] == "lpid:paper"


def test_study_columns_are_preset_and_conditions():
    st = run_study(["mass"], ["robust"], ["iadrc"], conditions=["ideal", "realistic"])
    assert list(st.presets) == ["robust", "robust/realistic"]
    assert column_label("robust", "ideal") == "robust"
    ideal = st.result("robust", "mass", "iadrc")
    real = st.result("robust/realistic", "mass", "iadrc")
    assert ideal.rotor_speeds is None
    assert real.rotor_speeds is not None
    assert real.meta["conditions"] == "realistic"
    assert real.meta["vehicle"] == "paper"
    # the realistic run meets noise; the ideal one does not
    assert not np.array_equal(ideal.states, real.states)


def test_reproduce_flies_every_preset_ideal_and_realistic_by_default(tmp_path, capsys):
    sc = tmp_path / "short.toml"
    sc.write_text(SHORT)
    out = tmp_path / "rep"
    assert main(["reproduce", "--preset", "robust", "--scenario", str(sc), "--out", str(out),
                 "--no-data"]) == 0
    capsys.readouterr()
    meta = json.loads((out / "metrics.json").read_text())
    assert meta["provenance"]["conditions_run"] == "ideal, realistic"
    assert {r["preset"] for r in meta["rows"]} == {"robust", "robust/realistic"}
    figures = sorted(p.name for p in (out / "figures").iterdir())
    assert "robust__short__theta.png" in figures
    assert "robust_realistic__short__theta.png" in figures
    doc = (out / "report.html").read_text()
    assert "realistic" in doc


def test_vehicles_and_conditions_list_and_show(capsys):
    assert main(["vehicles"]) == 0
    listing = capsys.readouterr().out
    names = {line.split()[0] for line in listing.splitlines()}
    assert {"paper", "crazyflie", "hummingbird"} <= names
    assert "thrust-to-weight 2.50" in listing
    assert main(["vehicles", "paper"]) == 0
    shown = capsys.readouterr().out
    # sqrt(2.5) x the hover speed sqrt(m g / 4 b), written out
    assert "omega in [0, 277.779] rad/s" in shown
    assert "max_yaw_torque_at_hover: 0.6951 N m" in shown   # d f / b = 5.63e-6 x 9.457 / 7.66e-5
    assert main(["conditions"]) == 0
    names = {line.split()[0] for line in capsys.readouterr().out.splitlines()}
    assert {"ideal", "realistic"} <= names
    assert main(["conditions", "realistic"]) == 0
    shown = capsys.readouterr().out
    assert "actuators: motor" in shown
    assert "ground: at altitude -2 m" in shown
    assert "delay 1 period" in shown


@pytest.mark.parametrize("command", ["vehicles", "conditions"])
def test_showing_a_bad_world_file_exits_2_naming_the_key(tmp_path, capsys, command):
    from importlib import resources

    bad = tmp_path / "bad.toml"
    if command == "conditions":
        bad.write_text("[ground]\nenabled = 3\n")
    else:
        paper = resources.files("iadrc.conditions.vehicles").joinpath("paper.toml")
        bad.write_text(paper.read_text(encoding="utf-8").replace("m = 0.964", "m = -1.0"))
    assert main([command, str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err
    assert ("ground.enabled = 3" if command == "conditions" else "body.m = -1") in err
