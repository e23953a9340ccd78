"""Conditions: the shipped files, sensor profiles, wind helpers, round trips and validation."""

import math

import numpy as np
import pytest

from iadrc import ConfigError, QuadrotorParams
from iadrc.conditions import (
    SENSOR_PROFILES,
    Actuators,
    Conditions,
    Dryden,
    Ground,
    Gust,
    LossOfEffectiveness,
    Sensors,
    StuckRotor,
    Wind,
    conditions_names,
    list_conditions,
    load_conditions,
    load_vehicle,
)
from iadrc.vocab import STATE_NAMES

FULL = """\
name = "full"
description = "every section"
seed = 7
[actuators]
model = "motor"
[sensors]
profile = "mocap"
delay = 2
[sensors.noise_std]
rates = 0.03
q = 0.04
[sensors.bias]
phi = -0.01
[wind]
steady = [1.0, -2.0, 0.5]
[[wind.gust]]
start = 5.0
length = 2.0
amplitude = [0.0, 4.0, 0.0]
[wind.dryden]
w20 = 7.7
altitude = 30.0
airspeed = 3.0
[[fault]]
kind = "loss_of_effectiveness"
rotor = 2
time = 20.0
remaining = 0.6
[[fault]]
kind = "stuck_rotor"
rotor = 4
time = 30.0
speed = 150.0
[ground]
enabled = true
max_impact_speed = 0.8
"""


def _write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _edit(text, old, new):
    assert old in text  # the edit must apply, or the test would pass vacuously
    return text.replace(old, new)


# -- shipped files ----------------------------------------------------------------
def test_shipped_conditions_load():
    names = conditions_names()
    assert {"ideal", "realistic"} <= set(names)
    assert [c.name for c in list_conditions()] == names


def test_ideal_is_the_papers_world():
    c = load_conditions("ideal")
    assert c.is_ideal
    default = Conditions()
    for f in ("actuators", "sensors", "wind", "faults", "ground"):
        assert getattr(c, f) == getattr(default, f), f
    v = load_vehicle("paper")
    assert c.plant_for(v) == QuadrotorParams()  # Table A, unbounded: today's plant
    arr = c.sensors.arrays()
    assert arr["delay"] == 0
    assert all(not arr[q].any() for q in ("noise_std", "bias"))


def test_realistic_meets_its_brief():
    c = load_conditions("realistic")
    assert not c.is_ideal
    assert c.actuators.model == "motor"
    phi, theta, psi, p, q, r = (c.sensors.channel(ch)["noise_std"]
                                for ch in ("phi", "theta", "psi", "p", "q", "r"))
    assert min(phi, theta, psi) >= math.radians(0.3) - 1e-15
    assert min(p, q, r) >= 0.02
    assert c.sensors.delay == 1
    assert c.wind.dryden is not None
    assert c.wind.dryden.w20 == 3.0
    assert 1.6 <= math.hypot(*c.wind.steady) <= 3.3  # Beaufort 2, light breeze
    assert c.wind.turbulence_speed == pytest.approx(1.89)
    assert c.ground.enabled
    assert c.ground.max_impact_speed == 1.0
    v = load_vehicle("paper")
    plant = c.plant_for(v)
    assert plant.omega_max == v.omega_max
    assert plant.rotor_bounds_active
    assert plant.with_changes(omega_max=None) == QuadrotorParams()


def test_realistic_mean_wind_is_the_shear_profile_at_one_metre():
    # MIL-F-8785C: W20 ln(h/z0)/ln(20/z0), h and z0 = 0.15 in feet
    h_ft = 1.0 / 0.3048
    expected = 3.0 * math.log(h_ft / 0.15) / math.log(20 / 0.15)
    assert load_conditions("realistic").wind.steady[0] == pytest.approx(expected, abs=0.005)


# -- sensors ----------------------------------------------------------------------
def test_profiles_are_complete_and_ideal_is_zero():
    assert set(SENSOR_PROFILES) == {"ideal", "mocap", "onboard", "custom"}
    for prof in SENSOR_PROFILES:
        s = Sensors.from_dict({"profile": prof})
        arr = s.arrays()
        for q in ("noise_std", "bias", "walk_std", "quant"):
            assert arr[q].shape == (12,)
            assert arr[q].dtype == np.float64
        assert isinstance(arr["delay"], int)
    assert Sensors.from_dict({"profile": "ideal"}).is_ideal
    assert Sensors.from_dict({"profile": "custom"}).is_ideal
    assert not Sensors.from_dict({"profile": "mocap"}).is_ideal
    assert Sensors.from_dict({}) == Sensors()


def test_onboard_profile_values():
    s = Sensors.from_dict({"profile": "onboard"})
    assert s.channel("phi")["noise_std"] == pytest.approx(math.radians(0.3))
    assert s.channel("q")["noise_std"] == 0.02
    assert s.channel("r")["quant"] == pytest.approx(math.radians(4000 / 65536))
    assert s.channel("z")["quant"] == 1e-3
    assert s.delay == 1


def test_channel_overrides_beat_groups_whatever_the_order():
    for table in ({"q": 0.04, "rates": 0.03}, {"rates": 0.03, "q": 0.04}):
        s = Sensors.from_dict({"profile": "custom", "noise_std": table})
        assert s.noise_std[STATE_NAMES.index("p")] == 0.03
        assert s.noise_std[STATE_NAMES.index("q")] == 0.04
        assert s.noise_std[STATE_NAMES.index("r")] == 0.03
        assert sum(v > 0 for v in s.noise_std) == 3


def test_overrides_keep_the_rest_of_the_profile_and_round_trip():
    s = Sensors.from_dict({"profile": "onboard", "bias": {"theta": -0.01},
                           "quant": {"z": 0.0}, "delay": 3})
    base = Sensors.from_dict({"profile": "onboard"})
    assert s.bias[STATE_NAMES.index("theta")] == -0.01
    assert s.quant[STATE_NAMES.index("z")] == 0.0
    assert s.noise_std == base.noise_std
    assert s.delay == 3
    d = s.to_dict()
    assert d["bias"] == {"theta": -0.01}
    assert d["quant"] == {"z": 0.0}
    assert "noise_std" not in d
    assert Sensors.from_dict(d) == s


# -- wind -----------------------------------------------------------------------
def test_gust_is_one_minus_cosine():
    g = Gust(start=5.0, length=2.0, amplitude=(0.0, 4.0, -2.0))
    assert g.velocity(4.99) == (0.0, 0.0, 0.0)
    assert g.velocity(5.0) == pytest.approx((0.0, 0.0, 0.0))
    assert g.velocity(6.0) == pytest.approx((0.0, 4.0, -2.0))
    assert g.velocity(5.5) == pytest.approx((0.0, 2.0, -1.0))
    assert g.velocity(7.01) == (0.0, 0.0, 0.0)
    w = Wind(steady=(1.0, 0.0, 0.0), gusts=(g,))
    assert w.mean(6.0) == pytest.approx((1.0, 4.0, -2.0))
    assert not w.calm
    assert Wind().calm


@pytest.mark.parametrize("h", [1.0, 30.0, 304.8])
def test_dryden_intensities_and_scale_lengths_by_hand(h):
    d = Dryden(w20=7.7, altitude=h)
    h_ft = h / 0.3048
    shape = 0.177 + 0.000823 * h_ft
    su, sv, sw = d.intensities()
    assert sw == pytest.approx(0.77)
    assert su == sv == pytest.approx(0.77 / shape**0.4)
    lu, lv, lw = d.scale_lengths()
    assert lw == h
    assert lu == lv == pytest.approx(h_ft / shape**1.2 * 0.3048)
    if h < 304.8:  # near the ground the horizontal gusts are the stronger ...
        assert su > sw
    else:  # ... and at 1000 ft the model meets the isotropic one
        assert su == pytest.approx(sw)
        assert lu == pytest.approx(h)


def test_dryden_sweep_speed_defaults_to_the_steady_wind():
    w = Wind(steady=(3.0, 4.0, 0.0), dryden=Dryden(w20=3.0, altitude=2.0))
    assert w.turbulence_speed == 5.0
    w = Wind(dryden=Dryden(w20=3.0, altitude=2.0, airspeed=1.5))
    assert w.turbulence_speed == 1.5
    assert Wind().turbulence_speed is None


# -- faults and vehicle checks ----------------------------------------------------
def test_faults_parse_by_kind(tmp_path):
    c = load_conditions(_write(tmp_path, FULL))
    assert c.faults == (LossOfEffectiveness(rotor=2, time=20.0, remaining=0.6),
                        StuckRotor(rotor=4, time=30.0, speed=150.0))
    assert StuckRotor(rotor=1, time=0.0).speed == "current"
    c.check_vehicle(load_vehicle("paper"))  # 150 rad/s within [0, 277.8]


def test_stuck_speed_beyond_the_vehicle_is_refused(tmp_path):
    c = load_conditions(_write(tmp_path, _edit(FULL, "speed = 150.0", "speed = 300.0")))
    with pytest.raises(ConfigError, match=r"fault\[1\]\.speed = 300\.0 is invalid: a rotor speed "
                                          r"in \[0, 277\.779\] rad/s \(vehicle 'paper'\)"):
        c.plant_for(load_vehicle("paper"))
    c.check_vehicle(load_vehicle("crazyflie"))  # up to 2500 rad/s


def test_events_within_the_run_and_a_delay_shorter_than_it_are_accepted(tmp_path):
    c = load_conditions(_write(tmp_path, FULL))  # gust at 5 s, faults at 20 and 30 s, delay 2
    c.check_run(30.0, 0.01)                       # the last fault at the very end still fits
    two = Conditions(sensors=Sensors.from_dict({"delay": 2}))
    two.check_run(1.5, 0.5)                       # 3 periods: a delay of 2 (1 s) leaves one
    Conditions(sensors=Sensors.from_dict({"delay": 1000})).check_run(1.001, 0.001)  # 1 s, 1001


@pytest.mark.parametrize(("edit", "duration", "T", "message"), [
    (None, 29.99, 0.01, "c.toml: fault[1].time = 30.0 is invalid: a time within the run, at "
                        "most its 29.99 s (a fault after the end never happens)"),
    (("time = 20.0", "time = 40.0"), 35.0, 0.01, "c.toml: fault[0].time = 40.0 is invalid"),
    (None, 4.99, 0.01, "c.toml: fault[0].time = 20.0 is invalid"),
    (("[[fault]]", "[[wind.gust]]\nstart = 50.0\nlength = 1.0\namplitude = [1.0, 0.0, 0.0]\n"
      "[[fault]]"), 40.0, 0.01,
     "c.toml: wind.gust[1].start = 50.0 is invalid: a time within the run, at most its 40 s "
     "(a gust after the end never blows)"),
    (None, 30.0, 15.0, "c.toml: sensors.delay = 2 is invalid: fewer control periods than the "
                       "run's 2 (T = 15 s, 30 s): the controller would see only the initial state"),
], ids=["fault-just-after", "fault-after", "first-fault-first", "gust-after",
        "delay-whole-run"])
def test_events_after_the_run_and_a_delay_of_the_whole_run_are_refused(
        tmp_path, edit, duration, T, message):
    c = load_conditions(_write(tmp_path, _edit(FULL, *edit) if edit else FULL))
    with pytest.raises(ConfigError) as err:
        c.check_run(duration, T)
    assert str(err.value).startswith(message), str(err.value)


def test_a_delay_of_a_thousand_periods_in_a_run_of_a_thousand_is_refused():
    c = Conditions(name="slow", sensors=Sensors.from_dict({"delay": 1000}))
    with pytest.raises(ConfigError, match=r"^slow: sensors\.delay = 1000 is invalid: fewer control "
                                          r"periods than the run's 1000 \(T = 0\.01 s, 10 s\)"):
        c.check_run(10.0, 0.01)


@pytest.mark.parametrize(("delay", "T", "duration", "ok"), [
    (100, 0.01, 20.0, True), (101, 0.01, 20.0, False), (1000, 0.01, 20.0, False),
    (1000, 0.001, 20.0, True), (3, 0.5, 20.0, False),
])
def test_a_sensor_delay_above_a_second_is_refused(delay, T, duration, ok):
    """1000 periods at T = 0.01 s in a run of 2000: the controller flies 10 s behind."""
    from iadrc.defaults import MAX_SENSOR_DELAY_S

    assert MAX_SENSOR_DELAY_S == 1.0
    c = Conditions(name="slow", sensors=Sensors.from_dict({"delay": delay}))
    if ok:
        c.check_run(duration, T)
        return
    with pytest.raises(ConfigError) as err:
        c.check_run(duration, T)
    assert str(err.value).startswith(
        f"slow: sensors.delay = {delay} is invalid: a delay of at most 1 s, "
        f"{round(1 / T)} control periods at T = {T:g} s (this one is {delay * T:g} s: no "
        "quadrotor's sensors lag that long"), str(err.value)


def test_simulate_refuses_conditions_that_do_not_fit_the_run():
    from iadrc.control import build_controller
    from iadrc.sim import simulate

    late = Conditions(name="late", actuators=Actuators("limited"),
                      faults=(LossOfEffectiveness(rotor=1, time=5.0, remaining=0.5),))
    with pytest.raises(ConfigError, match=r"^late: fault\[0\]\.time = 5\.0 is invalid: a time "
                                          r"within the run, at most its 1 s"):
        simulate(build_controller("lpid", "paper"), duration=1.0, conditions=late)


def test_faults_need_rotors():
    with pytest.raises(ConfigError, match=r"actuators\.model = 'ideal' is invalid: 'limited' or "
                                          r"'motor' when a \[\[fault\]\] is given"):
        Conditions(faults=(StuckRotor(rotor=1, time=1.0),))
    Conditions(actuators=Actuators("limited"), faults=(StuckRotor(rotor=1, time=1.0),))


# -- round trips ------------------------------------------------------------------
@pytest.mark.parametrize("name", ["ideal", "realistic"])
def test_shipped_conditions_round_trip(tmp_path, name):
    c = load_conditions(name)
    path = tmp_path / f"{name}.toml"
    c.to_toml(path)
    assert load_conditions(path) == c


def test_full_file_round_trips(tmp_path):
    c = load_conditions(_write(tmp_path, FULL))
    assert c.seed == 7
    assert c.sensors.profile == "mocap"
    assert c.sensors.delay == 2
    assert c.wind.gusts[0].amplitude == (0.0, 4.0, 0.0)
    assert c.wind.dryden.airspeed == 3.0
    out = tmp_path / "out.toml"
    c.to_toml(out)
    back = Conditions.from_toml(out)
    assert back == c
    assert back.sensors.arrays()["bias"][STATE_NAMES.index("phi")] == -0.01


def test_in_memory_conditions_round_trip(tmp_path):
    c = Conditions(name="m", seed=3, actuators=Actuators("limited"),
                   sensors=Sensors(profile="custom", delay=1, noise_std=(0.1,) * 12),
                   wind=Wind(dryden=Dryden(w20=1.0, altitude=5.0, airspeed=2.0)),
                   faults=(StuckRotor(rotor=3, time=2.0),), ground=Ground(True, 2.0))
    path = tmp_path / "m.toml"
    c.to_toml(path)
    assert Conditions.from_toml(path) == c


# -- validation -------------------------------------------------------------------
BAD = [
    # (edit of FULL, key path, value repr, what is allowed)
    (('model = "motor"', 'model = "perfect"'), "actuators.model", "'perfect'",
     "one of ['ideal', 'limited', 'motor']"),
    (("rotor = 2", "rotor = 5"), "fault[0].rotor", "5", "an integer in [1, 4]"),
    (("rotor = 2", "rotor = 0"), "fault[0].rotor", "0", "an integer in [1, 4]"),
    (("rotor = 2", 'rotor = "2"'), "fault[0].rotor", "'2'", "an integer in [1, 4]"),
    (("time = 20.0", "time = -1.0"), "fault[0].time", "-1.0", "a time >= 0 in s"),
    (("remaining = 0.6", "remaining = 0.0"), "fault[0].remaining", "0.0", "a fraction in (0, 1]"),
    (("remaining = 0.6", "remaining = 1.5"), "fault[0].remaining", "1.5", "a fraction in (0, 1]"),
    (("remaining = 0.6\n", ""), "fault[0].remaining", "None", "a required key (missing)"),
    (("remaining = 0.6", "remaining = 0.6\nspeed = 3.0"), "fault[0].speed", "3.0", "a key among"),
    (('kind = "stuck_rotor"', 'kind = "broken"'), "fault[1].kind", "'broken'",
     "one of ['loss_of_effectiveness', 'stuck_rotor']"),
    (("speed = 150.0", "speed = -3.0"), "fault[1].speed", "-3.0", "a rotor speed >= 0 in rad/s"),
    (("speed = 150.0", 'speed = "now"'), "fault[1].speed", "'now'", "or \"current\""),
    (('name = "full"', 'name = "full"\ncolour = 1'), "colour", "1", "a key among"),
    (("seed = 7", 'seed = "one"'), "seed", "'one'", "an integer >= 0"),
    (("seed = 7", "seed = -1"), "seed", "-1", "an integer >= 0"),
    (("seed = 7", "seed = true"), "seed", "True", "an integer >= 0"),
    (("seed = 7", "seed = 1.5"), "seed", "1.5", "an integer >= 0"),
    (('profile = "mocap"', 'profile = "gps"'), "sensors.profile", "'gps'",
     "one of ['ideal', 'custom', 'mocap', 'onboard']"),
    (("delay = 2", "delay = -1"), "sensors.delay", "-1", "an integer in [0, 1000]"),
    (("delay = 2", "delay = 1.5"), "sensors.delay", "1.5", "an integer in [0, 1000]"),
    (("delay = 2", "delay = 5000"), "sensors.delay", "5000", "an integer in [0, 1000]"),
    (("q = 0.04", "yaw = 0.04"), "sensors.noise_std.yaw", "0.04", "a key among"),
    (("q = 0.04", "q = -0.04"), "sensors.noise_std.q", "-0.04", "a finite number >= 0 in rad/s"),
    (("q = 0.04", "q = nan"), "sensors.noise_std.q", "nan", "a finite number >= 0 in rad/s"),
    (("phi = -0.01", "phi = inf"), "sensors.bias.phi", "inf", "a finite number in rad"),
    (("[sensors.bias]", "[sensors.drift]"), "sensors.drift", "{'phi': -0.01}", "a key among"),
    (("steady = [1.0, -2.0, 0.5]", "steady = [1.0, nan, 0.5]"), "wind.steady[1]", "nan",
     "three finite numbers in m/s"),
    (("steady = [1.0, -2.0, 0.5]", "steady = [1.0, 2.0]"), "wind.steady", "[1.0, 2.0]",
     "three finite numbers in m/s"),
    (("length = 2.0", "length = 0.0"), "wind.gust[0].length", "0.0", "a positive duration in s"),
    (("start = 5.0\n", ""), "wind.gust[0].start", "None", "a required key (missing)"),
    (("altitude = 30.0", "altitude = 400.0"), "wind.dryden.altitude", "400.0",
     "an altitude in (0, 304.8] m"),
    (("w20 = 7.7", "w20 = -1.0"), "wind.dryden.w20", "-1.0", "a wind speed >= 0 in m/s"),
    # with neither an airspeed nor a steady wind the turbulence has no sweep speed
    ((("airspeed = 3.0\n", ""), ("steady = [1.0, -2.0, 0.5]\n", "")), "wind.dryden.airspeed",
     "None", "a positive speed in m/s: with no steady wind"),
    (("enabled = true", 'enabled = "yes"'), "ground.enabled", "'yes'", "true or false"),
    (("max_impact_speed = 0.8", "max_impact_speed = 0"), "ground.max_impact_speed", "0",
     "a positive speed in m/s"),
    (('model = "motor"', 'model = "ideal"'), "actuators.model", "'ideal'",
     "'limited' or 'motor' when a [[fault]] is given"),
]

@pytest.mark.parametrize(("edit", "key", "value", "allowed"), BAD)
def test_invalid_conditions_name_file_key_value_and_what_is_allowed(
        tmp_path, edit, key, value, allowed):
    edits = edit if isinstance(edit[0], tuple) else (edit,)
    text = FULL
    for old, new in edits:
        text = _edit(text, old, new)
    with pytest.raises(ConfigError) as err:
        load_conditions(_write(tmp_path, text, "bad.toml"))
    msg = str(err.value)
    assert msg.startswith(f"bad.toml: {key} = {value} is invalid: "), msg
    assert allowed in msg, msg


def test_fault_must_be_an_array_of_tables(tmp_path):
    path = _write(tmp_path, 'fault = "none"\n', "bad.toml")
    with pytest.raises(ConfigError, match=r"bad\.toml: fault = 'none' is invalid: an array of "
                                          r"tables \[\[fault\]\]"):
        load_conditions(path)


def test_non_utf8_empty_and_malformed_files_are_refused(tmp_path):
    bad = tmp_path / "latin.toml"
    bad.write_bytes('description = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(ConfigError, match=r"conditions = .*latin\.toml' is invalid: a UTF-8"):
        load_conditions(bad)
    with pytest.raises(ConfigError, match=r"empty\.toml: conditions = .* is invalid: .*the file "
                                          r"is empty"):
        load_conditions(_write(tmp_path, "", "empty.toml"))
    with pytest.raises(ConfigError, match=r"conditions = .*broken\.toml' is invalid: a valid TOML"):
        load_conditions(_write(tmp_path, "[wind\n", "broken.toml"))


def test_names_and_paths_resolve(tmp_path):
    assert load_conditions("ideal").path.endswith("ideal.toml")
    own = _write(tmp_path, '[actuators]\nmodel = "limited"\n', "mine.toml")
    c = load_conditions(str(own))
    assert c.name == "mine"
    assert c.actuators.model == "limited"
    assert not c.is_ideal
    assert load_conditions(c) is c
    with pytest.raises(ConfigError, match=r"conditions = 'windy' is invalid: a packaged "
                                          r"conditions among \['ideal', 'realistic'"):
        load_conditions("windy")
