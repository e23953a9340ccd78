"""Scenario files: the packaged study cases, the signal vocabulary, validation messages."""

import copy
import math

import numpy as np
import pytest

from iadrc import ConfigError
from iadrc.scenarios import Scenario, load_scenario, scenario_names

PAPER_CASES = {
    "tracking": ["z", "phi", "theta", "psi"],
    "disturbance": ["torques"],
    "disturbance-roll-pitch": ["torques"],
    "mass": ["mass_x2"],
    "decoupling": ["phi", "theta", "psi"],
    "trajectory": ["helix"],
    "figure-eight": ["figure-eight"],
}

BASE = {
    "description": "a test scenario",
    "duration": 10.0,
    "T": 0.01,
    "h": 0.001,
    "initial": {"z": 1.0},
    "reference": {"z": 1.0, "phi": 10.0},
    "schedule": {"disturbance": [{"channel": "tau_wx", "start": 5.0, "value": 0.5}]},
    "case": [
        {"name": "a", "reference": {"theta": {"type": "steps", "steps": [[2.0, 45.0]]}}},
        {"name": "b", "initial": {"z": 0.0},
         "schedule": {"param_change": [{"time": 3.0, "param": "m", "value": 2.0}]}},
    ],
}


def make(**changes):
    d = copy.deepcopy(BASE)
    d.update(changes)
    return d


def test_packaged_scenarios_are_the_study_cases():
    assert sorted(scenario_names()) == sorted(PAPER_CASES)
    for name, cases in PAPER_CASES.items():
        sc = load_scenario(name)
        assert sc.case_names == cases
        assert (sc.duration, sc.T, sc.h) == (50.0, 0.01, 0.001)
        assert sc.description
        assert sc.references().shape == (len(cases), 5001, 6)


def test_tracking_applies_eq29_in_metres_and_degrees():
    sc = load_scenario("tracking")
    t = sc.time_grid()
    expect = np.select([t < 1, t < 10, t < 25, t < 35, t < 40], [0, 1, 6, 16, 9], 1.0)
    refs = sc.references()
    np.testing.assert_allclose(refs[0, :, 2], expect)  # z case: altitude in m
    np.testing.assert_allclose(refs[1, :, 3], np.radians(expect))  # phi case: degrees
    # held channels: altitude 1 m (starting there), angles 0
    np.testing.assert_allclose(refs[1, :, 2], 1.0)
    assert sc.initial_states()[1, 2] == -1.0
    assert sc.initial_states()[0, 2] == 0.0
    np.testing.assert_allclose(refs[3, :, [3, 4]], 0.0)
    steps = sc.cases[0].steps("z", t)
    assert [(s.time, s.before, s.after) for s in steps] == [
        (1.0, 0, 1), (10.0, 1, 6), (25.0, 6, 16), (35.0, 16, 9), (40.0, 9, 1)]


def test_disturbance_mass_decoupling_readings():
    d = load_scenario("disturbance").cases[0]
    assert [(e.channel, e.start, e.value, e.end) for e in d.schedule.disturbances] == [
        ("tau_wx", 10.0, 0.5, None), ("tau_wy", 25.0, 0.5, None), ("tau_wz", 35.0, 0.5, None)]
    assert d.event_times() == [10.0, 25.0, 35.0]
    t = load_scenario("disturbance").time_grid()
    assert math.degrees(d.reference("phi", t)[0]) == pytest.approx(10.0)
    # a 10 deg setpoint from a level start is a step at t = 0
    assert d.steps("psi", t, si=False)[0] == (0.0, 0.0, 10.0)
    m = load_scenario("mass").cases[0].schedule.param_changes
    assert [(p.time, p.param, p.value, p.mode) for p in m] == [(25.0, "m", 2.0, "scale")]
    dec = load_scenario("decoupling")
    t = dec.time_grid()
    for i, ch in enumerate(("phi", "theta", "psi")):
        r = np.degrees(dec.references()[i, :, 3:])
        k = ("phi", "theta", "psi").index(ch)
        assert r[499, k] == pytest.approx(0.0)
        assert r[500, k] == pytest.approx(45.0)
        others = [j for j in range(3) if j != k]
        np.testing.assert_allclose(r[:, others], 10.0)
        assert dec.cases[i].steps(ch, t)[0].time == 5.0


def test_trajectory_helix_and_position_loop():
    sc = load_scenario("trajectory")
    assert sc.position_loop
    assert "x" in sc.channels
    assert "y" in sc.channels
    t = sc.time_grid()
    r = sc.references()[0]
    np.testing.assert_allclose(r[:, 0], 2 * np.cos(2 * np.pi * t / 20), atol=1e-12)
    np.testing.assert_allclose(r[:, 1], 2 * np.sin(2 * np.pi * t / 20), atol=1e-12)
    np.testing.assert_allclose(r[:, 2], 1 + 0.1 * t)
    assert sc.initial_states()[0, 0] == 2.0
    assert {e.channel for e in sc.cases[0].schedule.disturbances} == {"f_wx", "f_wy"}


def test_defaults_merge_and_signal_vocabulary():
    sc = Scenario.from_dict(make(reference={
        "z": [1.0, {"type": "ramp", "slope": 0.5, "start": 2.0, "end": 4.0}],
        "psi": {"type": "sine", "amplitude": 2.0, "period": 4.0, "phase": 90.0, "start": 1.0},
    }))
    t = sc.time_grid()
    a, b = sc.cases
    z = a.reference("z", t)
    assert z[0] == 1.0
    assert z[300] == pytest.approx(1.5)
    assert z[-1] == pytest.approx(2.0)
    psi = np.degrees(a.reference("psi", t))
    assert psi[0] == pytest.approx(2.0)
    assert psi[300] == pytest.approx(-2.0)
    assert a.steps("z", t) == []
    assert a.steps("psi", t) == []
    # a case left without a channel holds its initial value; schedules add up
    assert b.initial["z"] == 0.0
    assert a.initial["z"] == 1.0
    assert len(b.schedule.disturbances) == 1
    assert len(b.schedule.param_changes) == 1
    assert np.all(b.reference("theta", t) == 0.0)
    assert a.reference("theta", t)[200] == pytest.approx(math.radians(45.0))


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"durration": 5.0}, r"^bad\.toml: durration = 5\.0 is invalid: a key among"),
        ({"case": [{"name": "a", "refrence": {}}]}, r"case\[0\]\.refrence"),
        ({"reference": {"zz": 1.0}}, r"reference\.zz = 1\.0 is invalid: a channel"),
        ({"initial": {"q": 1.0}}, r"initial\.q"),
        ({"case": [{"name": "a", "reference": {"theta": {"type": "steps",
                                                         "steps": [[2.0, 1.0], [12.0, 1.0]]}}}]},
         r"case\[0\]\.reference\.theta\.steps\[1\] = 12\.0 is invalid: a time in \[0, 10\]"),
        ({"schedule": {"disturbance": [{"channel": "tau_wx", "start": 11.0, "value": 1.0}]}},
         r"schedule\.disturbance\[0\]\.start = 11\.0"),
        ({"case": [{"name": "a", "schedule": {"param_change": [
            {"time": 30.0, "param": "m", "value": 2.0}]}}]},
         r"case\[0\]\.schedule\.param_change\[0\]\.time"),
        ({"duration": "50"}, r"duration = '50' is invalid"),
        ({"duration": 10.005}, r"duration = 10\.005 is invalid: an integer multiple of T"),
        ({"reference": {"z": {"type": "stairs"}}}, r"reference\.z\.type = 'stairs'"),
        ({"reference": {"z": {"type": "sine", "amplitude": 1.0, "period": 2.0, "freq": 1}}},
         r"reference\.z\.freq"),
        ({"reference": {"z": {"type": "steps", "steps": [[1.0]]}}}, r"reference\.z\.steps\[0\]"),
        ({"reference": {"z": "high"}}, r"reference\.z = 'high'"),
        ({"case": [{"name": "a"}, {"name": "a"}]}, r"case\[1\]\.name = 'a'"),
        ({"case": []}, r"case = \[\]"),
        ({"position_loop": True}, r"reference\.phi"),
        ({"plant": {"mass": 2.0}}, r"plant\.mass"),
        ({"bounds": {"tilt_max_deg": 120.0}}, r"bounds\.tilt_max_deg"),
    ],
)
def test_malformed_scenarios_name_the_key(changes, match):
    with pytest.raises(ConfigError, match=match):
        Scenario.from_dict(make(**changes), name="bad", source="/somewhere/bad.toml")


def test_missing_required_key_is_named():
    d = make()
    del d["duration"]
    with pytest.raises(ConfigError, match=r"duration = None is invalid: a required key"):
        Scenario.from_dict(d)


def test_user_file_by_path_and_file_name_in_errors(tmp_path):
    good = tmp_path / "my_case.toml"
    good.write_text(
        'description = "mine"\nduration = 2.0\nT = 0.01\nh = 0.001\n'
        '[[case]]\nname = "only"\nreference = { psi = { type = "steps", steps = [[1.0, 5.0]] } }\n'
    )
    sc = load_scenario(str(good))
    assert sc.name == "my_case"
    assert sc.source == str(good)
    assert load_scenario(good).case_names == ["only"]
    bad = tmp_path / "broken.toml"
    bad.write_text(good.read_text().replace("[[1.0, 5.0]]", "[[3.0, 5.0]]"))
    with pytest.raises(ConfigError, match=r"^broken\.toml: case\[0\]\.reference\.psi\.steps\[0\]"):
        load_scenario(bad)
    (tmp_path / "syntax.toml").write_text("duration = = 2\n")
    with pytest.raises(ConfigError, match="valid TOML"):
        load_scenario(tmp_path / "syntax.toml")
    with pytest.raises(ConfigError, match="packaged scenario among"):
        load_scenario("no_such_scenario")
    with pytest.raises(ConfigError, match="existing scenario file"):
        load_scenario(tmp_path / "absent.toml")
