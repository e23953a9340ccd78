"""``iadrc.api``: the public names, each the very object of the module that defines it."""

import importlib

import iadrc.api as api

HOMES = {
    "simulate": "iadrc.sim.simulate", "SimResult": "iadrc.sim.result",
    "SimBounds": "iadrc.sim.simulate", "build_controller": "iadrc.control.builder",
    "make_controller": "iadrc.control.stepper", "load_preset": "iadrc.presets.schema",
    "load_scenario": "iadrc.scenarios.schema", "load_campaign": "iadrc.campaign.spec",
    "run_campaign": "iadrc.campaign.run", "make_plan": "iadrc.campaign.plan",
    "design": "iadrc.design", "falsify": "iadrc.falsify",
    "parse_requirements": "iadrc.requirements", "QuadrotorParams": "iadrc.params",
    "ConfigError": "iadrc.errors", "load_vehicle": "iadrc.conditions.vehicle",
    "load_conditions": "iadrc.conditions.schema", "StepController": "iadrc.control.stepper",
}


def test_every_public_name_is_exported_and_is_its_modules_object():
    assert sorted(api.__all__) == sorted(set(api.__all__))
    for name in api.__all__:
        assert hasattr(api, name), name
    for name, module in HOMES.items():
        obj = getattr(api, name)
        assert obj.__module__ == module, (name, obj.__module__)
        assert getattr(importlib.import_module(module), name) is obj
    assert api.evaluate_requirements is importlib.import_module("iadrc.requirements").evaluate


def test_the_package_itself_stays_light():
    """``import iadrc`` (what ``iadrc --help`` loads) does not pull the API module in."""
    import subprocess
    import sys

    code = "import sys, iadrc; print('iadrc.api' in sys.modules, 'numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "False"]
