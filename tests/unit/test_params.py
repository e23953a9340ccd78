"""QuadrotorParams: Table A defaults, validation, TOML round trip."""

import math
import re

import pytest

from iadrc import ConfigError, QuadrotorParams

# Table A of the paper, written out here independently of the defaults.
TABLE_A = {
    "Ix": 8.553e-3, "Iy": 8.553e-3, "Iz": 1.476e-2, "g": 9.81, "m": 0.964,
    "b": 7.66e-5, "d": 5.63e-6, "l": 0.22,
}


def test_defaults_are_table_a():
    p = QuadrotorParams()
    for name, value in TABLE_A.items():
        assert getattr(p, name) == value
    assert p.omega_max is None
    assert p.omega_min == 0.0
    assert not p.rotor_bounds_active


def test_hover_speed_matches_readings():
    # docs/readings.md#plant-misprints: sqrt(m g / 4 b) = 175.68 rad/s
    assert QuadrotorParams().hover_rotor_speed == pytest.approx(175.68, abs=0.01)


@pytest.mark.parametrize("field", ["Ix", "Iy", "Iz", "m", "g", "b", "d", "l"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_invalid_values_name_the_field(field, bad):
    with pytest.raises(ConfigError) as err:
        QuadrotorParams(**{field: bad})
    msg = str(err.value)
    assert f"{field} = {bad!r} is invalid" in msg
    assert "positive" in msg or "finite" in msg  # says what is allowed


def test_wrong_type_and_bounds_rejected():
    with pytest.raises(ConfigError, match="m = 'heavy'"):
        QuadrotorParams(m="heavy")
    with pytest.raises(ConfigError, match="omega_max"):
        QuadrotorParams(omega_min=100.0, omega_max=50.0)
    with pytest.raises(ConfigError, match="omega_min"):
        QuadrotorParams(omega_min=-1.0)


@pytest.mark.parametrize(("field", "value", "rule"), [
    ("Iz", 0.05, "at most Ix + Iy = 0.017106 kg m^2"),
    ("Ix", 0.03, "at most Iy + Iz = 0.023313 kg m^2"),
])
def test_inertias_no_rigid_body_has_are_refused(field, value, rule):
    with pytest.raises(ConfigError, match="^" + re.escape(f"{field} = {value} is invalid: {rule}")):
        QuadrotorParams(**{field: value})


def test_a_plant_file_with_impossible_inertias_names_the_key(tmp_path):
    path = tmp_path / "plant.toml"
    path.write_text("[plant]\nIz = 0.05\n")
    with pytest.raises(ConfigError, match=r"^plant\.Iz = 0\.05 is invalid: at most Ix \+ Iy"):
        QuadrotorParams.from_toml(path)


def test_toml_round_trip(tmp_path):
    p = QuadrotorParams(m=1.5, omega_max=400.0)
    path = tmp_path / "plant.toml"
    p.to_toml(path)
    assert QuadrotorParams.from_toml(path) == p
    q = QuadrotorParams()
    q.to_toml(path)
    assert QuadrotorParams.from_toml(path) == q


def test_unknown_key_rejected(tmp_path):
    path = tmp_path / "plant.toml"
    path.write_text("[plant]\nmass = 1.0\n")
    with pytest.raises(ConfigError, match=r"plant\.mass"):
        QuadrotorParams.from_toml(path)
    path.write_text("[plant]\nm = -1.0\n")
    with pytest.raises(ConfigError, match=r"plant\.m = -1.0"):
        QuadrotorParams.from_toml(path)


def test_to_array_layout():
    from iadrc.params import PARAM_INDEX

    p = QuadrotorParams(omega_max=500.0)
    a = p.to_array()
    for name, i in PARAM_INDEX.items():
        assert a[i] == getattr(p, name)
    assert math.isinf(QuadrotorParams().to_array()[PARAM_INDEX["omega_max"]])
