"""A preset records the vehicle its gains were made for; flown on another, it warns."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from iadrc.cli import main
from iadrc.control import build_controller, preset_with
from iadrc.errors import ConfigError, VehicleMismatchWarning
from iadrc.presets import list_presets, load_preset
from iadrc.presets.schema import Preset
from iadrc.tune import TuneConfig, prepare

SHORT = """
name = "short"
description = "a roll step"
duration = 0.2
T = 0.01
h = 0.001
[initial]
z = 1.0
[reference]
z = 1.0
[[case]]
name = "phi"
reference = { phi = { type = "steps", initial = 0.0, steps = [[0.05, 5.0]] } }
"""


def _paper_dict() -> dict:
    return load_preset("paper").to_dict()


def test_every_packaged_preset_says_it_was_made_for_the_paper_vehicle() -> None:
    for name, _ in list_presets():
        assert load_preset(name).vehicle == "paper", name


def test_the_vehicle_defaults_to_paper_round_trips_and_is_validated() -> None:
    d = _paper_dict()
    del d["meta"]["vehicle"]
    assert Preset.from_dict(d).vehicle == "paper"
    d["meta"]["vehicle"] = "hummingbird"
    pre = Preset.from_dict(d)
    assert pre.vehicle == "hummingbird"
    assert Preset.from_dict(pre.to_dict()).vehicle == "hummingbird"
    for bad in ("", "  ", "a\nb", 3, ["paper"]):
        d["meta"]["vehicle"] = bad
        with pytest.raises(ConfigError, match=r"meta\.vehicle"):
            Preset.from_dict(d)


def test_a_preset_flown_on_another_vehicle_warns_naming_both_and_the_way_out() -> None:
    with pytest.warns(VehicleMismatchWarning) as rec:
        build_controller("iadrc", "robust", vehicle="hummingbird")
    text = str(rec[0].message)
    assert "'robust'" in text
    assert "'paper'" in text
    assert "'hummingbird'" in text
    assert "iadrc tune --preset with this --vehicle" in text
    assert '[meta] vehicle = "hummingbird"' in text


def test_the_warning_quotes_names_it_takes_from_files() -> None:
    d = _paper_dict()
    d["meta"]["name"] = "x\n#error x"
    with pytest.warns(VehicleMismatchWarning) as rec:
        build_controller("iadrc", Preset.from_dict(d), vehicle="hummingbird")
    assert "\n" not in str(rec[0].message)


def test_no_warning_on_the_vehicle_it_was_made_for_or_without_a_vehicle() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", VehicleMismatchWarning)
        build_controller("iadrc", "robust", vehicle="paper")
        build_controller("lpid", "paper")                  # the scenario's plant, Table A
        d = _paper_dict()
        d["meta"]["vehicle"] = "hummingbird"
        build_controller("iadrc", Preset.from_dict(d), vehicle="hummingbird")


def test_the_command_line_prints_the_warning_as_one_line(tmp_path: Path, capsys) -> None:
    scen = tmp_path / "short.toml"
    scen.write_text(SHORT)
    code = main(["simulate", str(scen), "--preset", "robust", "--vehicle", "hummingbird",
                 "--conditions", "realistic", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if "warning" in ln]
    assert code in (0, 1)
    assert len(lines) == 1, err
    assert lines[0].startswith("iadrc simulate: warning: preset 'robust' holds gains made for "
                               "the vehicle 'paper'")


def test_a_tuned_preset_records_the_vehicle_it_was_tuned_on(tmp_path: Path) -> None:
    scen = tmp_path / "short.toml"
    scen.write_text(SHORT)
    cfg = dict(controller="lpid", scenario=scen, units=("phi",), population=4, generations=1,
               seed=3, preset="robust")
    with warnings.catch_warnings():
        # the candidates are made for the vehicle they fly: no warning while tuning
        warnings.simplefilter("error", VehicleMismatchWarning)
        setup = prepare(TuneConfig(**cfg, conditions="realistic", vehicle="hummingbird"))
        ev = setup.objective.evaluate_rows(setup.objective.base_row[None, :])
    assert ev.opi.shape == (1,)
    assert setup.start.vehicle == "hummingbird"
    tuned = preset_with(setup.start, "lpid", {"phi.kp": 1.0}, name="hb")
    assert tuned.vehicle == "hummingbird"
    assert Preset.from_dict(tuned.to_dict()).vehicle == "hummingbird"
    # the ideal world flies the scenario's plant (Table A): the paper vehicle
    assert prepare(TuneConfig(**cfg)).start.vehicle == "paper"
