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
