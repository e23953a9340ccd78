"""A preset records the vehicle its gains were made for; flown on another, it warns."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from iadrc.cli import main
from iadrc.conditions import vehicle_names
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


def test_every_packaged_preset_says_the_vehicle_it_was_made_for() -> None:
    # the designed-V presets are iadrc design's for V, the robust-V ones tuned for V on the
    # tasks of iadrc compare (V a packaged vehicle); every other one holds paper gains
    vehicles = set(vehicle_names())
    for name, _ in list_presets():
        kind, _, rest = name.partition("-")
        want = rest if kind in ("designed", "robust") and rest in vehicles else "paper"
        assert load_preset(name).vehicle == want, name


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


def _b0_rows(out: str) -> dict[str, list[str]]:
    rows = {}
    for line in out.splitlines():
        parts = line.lstrip("#").split()
        if len(parts) >= 4 and parts[0] in ("z", "phi", "theta", "psi"):
            rows[parts[0]] = parts[1:]
    return rows


#: True input gains by hand from the vehicle files (as tests/unit/test_vehicle_gains.py):
#: 1/m, b l/Ix, b l/Iy, d/Iz.
HAND = {
    "paper": {"z": 1 / 0.964, "phi": 7.66e-5 * 0.22 / 8.553e-3,
              "theta": 7.66e-5 * 0.22 / 8.553e-3, "psi": 5.63e-6 / 1.476e-2},
    "hummingbird": {"z": 1 / 0.5, "phi": 5.57e-6 * 0.17 / 3.665e-3,
                    "theta": 5.57e-6 * 0.17 / 3.665e-3, "psi": 1.36e-7 / 7.03e-3},
}


@pytest.mark.parametrize("vehicle", sorted(HAND))
def test_presets_with_a_vehicle_compares_b0_with_its_true_gains(vehicle: str, capsys) -> None:
    assert main(["presets", "robust", "--vehicle", vehicle]) == 0
    out = capsys.readouterr().out
    rows = _b0_rows(out)
    robust = load_preset("robust").iadrc
    outside = 0
    for unit, gain in HAND[vehicle].items():
        ratio = robust[unit].b0 / gain                      # by hand, from the vehicle file
        assert float(rows[unit][2]) == pytest.approx(ratio, rel=2e-3), unit
        bad = not 0.5 <= ratio <= 2.0                       # eq. (12): within +-50 %
        outside += bad
        assert ("outside" in rows[unit]) == bad, unit
    assert f"{outside} of 4 units outside the band" in out
    assert "made for paper" in out
    # the finding the table shows: 3 of 4 off on the Hummingbird (8-56x), and even on its
    # own vehicle the GA left z and psi beyond eq. (12)'s band (2.35 and 2.82)
    assert outside == {"paper": 2, "hummingbird": 3}[vehicle]
