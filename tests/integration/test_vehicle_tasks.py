"""The IADRC's targets on every shipped vehicle with its ``robust-<vehicle>`` preset.

Each vehicle's tasks (:mod:`iadrc.study.tasks`, the realistic world, the vehicle's own
control period) are flown in full by the kinds its preset holds, as ``iadrc compare``
flies them. The targets that hold are asserted to hold; each that does not is asserted
not to, with its figure near the one docs/design.md reports (a change that moves it
must move the page too).
"""

from __future__ import annotations

import pytest

from iadrc.conditions import load_vehicle
from iadrc.presets import load_preset, shipped_preset
from iadrc.study.tasks import TASKS, fly_tasks, targets_met

#: Per vehicle: the targets docs/design.md reports as not met, with the IADRC's figure
#: (None: the task has no figure, its run stopped or its step was not reached in 3 s).
NOT_MET: dict[str, dict[str, float | None]] = {
    "paper": {},
    "hummingbird": {},
    "x500": {},
    "crazyflie": {"roll_step": 27.1, "altitude_step": None, "position_step": 218.0,
                  "hover": 1090.0, "helix": 392.0, "rotor_loss": None},
}


@pytest.fixture(scope="module", params=sorted(NOT_MET))
def flown(request):
    name = request.param
    veh = load_vehicle(name)
    preset = load_preset(f"robust-{name}")
    kinds = tuple(k for k in ("iadrc", "lpid", "nlpid", "se3", "cascade")
                  if getattr(preset, k) is not None)
    return name, fly_tasks(veh, preset, kinds, "realistic", T=veh.period())


def test_every_shipped_vehicle_has_its_robust_preset() -> None:
    for name in NOT_MET:
        veh = load_vehicle(name)
        assert shipped_preset(veh) == f"robust-{name}"
        assert load_preset(f"robust-{name}").vehicle == name


def test_the_iadrc_targets_hold_where_the_docs_say(flown) -> None:
    name, figures = flown
    met = targets_met(figures)
    for t in TASKS:
        r = figures["iadrc"][t.key]
        if t.key in NOT_MET[name]:
            assert met[t.key] is False, (name, t.key, r.value)
            want = NOT_MET[name][t.key]
            if want is None:
                assert not r.flew, (name, t.key, r.value)
            else:
                assert r.value == pytest.approx(want, rel=0.05), (name, t.key)
        else:
            assert r.flew, (name, t.key, r.status)
            assert met[t.key] is not False, (name, t.key, r.value)


def test_a_copy_of_a_packaged_vehicle_with_other_numbers_is_not_shipped_for(tmp_path) -> None:
    import dataclasses

    veh = load_vehicle("hummingbird")
    other = dataclasses.replace(veh, m=veh.m * 1.2)
    assert shipped_preset(other) is None


def test_the_report_shows_each_vehicles_verdict_grid(tmp_path) -> None:
    import json
    from pathlib import Path

    from iadrc.report import reproduce
    from iadrc.study.tasks import vehicle_tasks

    src = Path(load_vehicle("hummingbird").path).read_text()
    mine = tmp_path / "mine.toml"
    mine.write_text(src.replace('name = "hummingbird"', "name = \"<b>it's</b>\""))
    reproduce(tmp_path / "out", presets=["paper"], scenarios=["tracking"], conditions=["ideal"],
              figures=False, data=False, vehicles=["hummingbird", mine])
    page = (tmp_path / "out" / "report.html").read_text()
    assert page.count('<table class="tasks">') == 2
    assert page.count("IADRC target</th>") == 2
    assert "<b>it's</b>" not in page
    assert "&lt;b&gt;it&#x27;s&lt;/b&gt;" in page
    got = json.loads((tmp_path / "out" / "metrics.json").read_text())["vehicles"]
    want = vehicle_tasks(load_vehicle("hummingbird"), "realistic")
    assert got["hummingbird"]["verdict"] == want.verdict
    assert got["hummingbird"]["presets"]["iadrc"] == "robust-hummingbird"
    # a user's vehicle (not a packaged one) flies the designs, as compare does
    assert set(got["<b>it's</b>"]["presets"].values()) == {"designed-<b>it's</b>"}
    for t in TASKS:
        assert got["hummingbird"]["figures"]["iadrc"][t.key]["value"] == \
            want.figures["iadrc"][t.key].value


def test_reproduce_draws_the_vehicles_grids_for_the_default_study_only() -> None:
    import argparse

    from iadrc.commands.reproduce import _vehicles
    from iadrc.conditions import vehicle_names

    ns = argparse.Namespace(vehicles=None, scenario=None)
    assert _vehicles(ns) == tuple(vehicle_names())
    ns.scenario = ["tracking"]
    assert _vehicles(ns) == ()
    ns.vehicles = "x500, paper"
    assert _vehicles(ns) == ("x500", "paper")
    ns.vehicles = "none"
    assert _vehicles(ns) == ()
