"""Requirements in files and their robustness on runs (iadrc.requirements), checked against
formulas written here from the recorded arrays."""

import math

import numpy as np
import pytest

from iadrc.errors import ConfigError
from iadrc.requirements import evaluate, parse_requirements, series_needed, to_unit
from iadrc.scenarios import Scenario
from iadrc.sim import SimResult


def _result(n=2, k=101, dt=0.01, stop=None):
    """A synthetic result: roll error known in closed form, altitude a ramp."""
    t = np.arange(k) * dt
    states = np.zeros((n, k, 12))
    refs = np.zeros((n, k, 6))
    states[:, :, 2] = -(1.0 + 0.5 * t)                  # NED z: altitude 1 + t/2
    states[:, :, 6] = np.radians(1.0) * np.sin(3 * t)[None, :] * (1 + np.arange(n))[:, None]
    status = np.zeros(n, dtype=np.int64)
    stop_time = np.full(n, t[-1])
    n_valid = np.full(n, k)
    if stop is not None:                                  # run 1 stops at ``stop`` s
        i = int(round(stop / dt))
        states[1, i + 1:] = np.nan
        refs[1, i + 1:] = np.nan
        status[1] = 1
        stop_time[1] = stop
        n_valid[1] = i + 1
    z = np.zeros((n, k, 4))
    return SimResult(t=t, states=states, refs=refs, commands=z, disturbances=np.zeros((n, k, 6)),
                     signals=np.zeros((n, k, 0)), signal_names=(), status=status,
                     n_valid=n_valid, n_saturated=np.zeros(n, dtype=np.int64),
                     final_state=states[:, -1], stop_time=stop_time, meta={"T": dt})


def test_list_and_table_entries():
    reqs = parse_requirements("requirements", ["always (altitude > 0.3)",
                                               "always (abs(e_phi) < 2 deg)"])
    assert [r.name for r in reqs] == ["r1", "r2"]
    reqs = parse_requirements("requirements", {"floor": "always (altitude > 0.3)"})
    assert reqs[0].name == "floor"
    assert reqs[0].unit == ""
    assert series_needed(parse_requirements("r", ["always (omega_1 < 300 and f_t > 0)"])) == \
        {"rotor_speeds", "commands"}


@pytest.mark.parametrize(("value", "words"), [
    (["always (rol < 1)"], "requirements[0] = 'always (rol < 1)' is invalid: at character 9: "
                           "unknown signal 'rol'"),
    ({"floor": "always (z > )"}, "requirements.floor = 'always (z > )' is invalid: at character "
                                 "13"),
    ({"1bad": "z > 0"}, "requirements.1bad = 'z > 0' is invalid: a name of letters"),
    ([3], "requirements[0] = 3 is invalid: a formula"),
    ("z > 0", "requirements = 'z > 0' is invalid: a list of formulas"),
])
def test_a_bad_entry_is_named(value, words):
    with pytest.raises(ConfigError) as info:
        parse_requirements("requirements", value)
    assert words in str(info.value)


def test_robustness_equals_the_closed_forms():
    res = _result()
    reqs = parse_requirements("requirements", {
        "roll": "always (abs(phi - phi_ref) < 2 deg)",
        "floor": "always (altitude > 0.3)",
        "climb": "eventually[0, 0.5] (z > 1.2)",
    })
    rho = evaluate(reqs, res)
    peak = np.max(np.abs(res.states[:, :, 6]), axis=1)
    assert np.allclose(rho["roll"], math.radians(2.0) - peak, rtol=0, atol=1e-15)
    assert np.allclose(to_unit(reqs[0], rho["roll"]), 2.0 - np.degrees(peak), atol=1e-12)
    assert np.allclose(rho["floor"], 1.0 - 0.3, atol=1e-12)       # lowest altitude 1 m
    assert np.allclose(rho["climb"], 1.25 - 1.2, atol=1e-12)      # z at 0.5 s is 1.25 m


def test_a_stopped_run_misses_what_it_did_not_fly():
    """Run 1 stops at 0.4 s: a requirement whose horizon ends before (0.3 s) is judged on what
    it flew; one that looks further (always: to the end) is missed with -inf."""
    res = _result(stop=0.4)
    reqs = parse_requirements("requirements", ["eventually[0, 0.3] (z > 1.1)",
                                               "always (altitude > 0.3)"])
    rho = evaluate(reqs, res)
    assert np.allclose(rho["r1"], 1.15 - 1.1, atol=1e-12)           # both runs
    assert rho["r2"][0] == pytest.approx(0.7)
    assert rho["r2"][1] == -math.inf


def test_a_signal_the_run_lacks_is_an_input_error():
    res = _result()
    reqs = parse_requirements("requirements", {"rotor": "always (omega_1 < 300)"})
    with pytest.raises(ConfigError, match="requirement 'rotor': signal 'omega_1' needs the "
                                          "'rotor_speeds' series"):
        evaluate(reqs, res)
    reqs = parse_requirements("requirements", {"obs": "always (phi.z3 < 1)"})
    with pytest.raises(ConfigError, match="no controller signal 'phi.z3'"):
        evaluate(reqs, res)


def test_a_scenario_file_holds_requirements():
    doc = {"description": "d", "duration": 1.0, "T": 0.01, "h": 0.001,
           "requirements": {"floor": "always (altitude > 0.3)"}, "case": [{"name": "a"}]}
    sc = Scenario.from_dict(doc, "s", "s.toml")
    assert [r.name for r in sc.requirements] == ["floor"]
    bad = {**doc, "requirements": ["always (altitude >> 0.3)"]}
    with pytest.raises(ConfigError, match=r"s.toml: requirements\[0\] = .* at character 19"):
        Scenario.from_dict(bad, "s", "s.toml")
    # the requirements are part of what the scenario's digest covers
    other = Scenario.from_dict({**doc, "requirements": ["always (altitude > 0.2)"]}, "s")
    assert other.digest() != sc.digest()
