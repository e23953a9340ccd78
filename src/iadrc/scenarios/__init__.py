"""The study cases as data files: references, initial states, schedules.

The packaged scenarios live next to this module (``tracking``,
``disturbance``, ``disturbance-roll-pitch``, ``mass``, ``decoupling``,
``trajectory``, ``figure-eight``). The schema, its validation and the loaders
are in :mod:`iadrc.scenarios.schema`; its ``[trajectory]`` table in
:mod:`iadrc.scenarios.trajectory_table`.
"""

from __future__ import annotations

from .schema import (
    Case,
    Constant,
    Ramp,
    Scenario,
    Signal,
    Sine,
    Steps,
    Sum,
    TrajectoryChannel,
    channel_unit,
    list_scenarios,
    load_scenario,
    scenario_names,
)

__all__ = [
    "Case",
    "Constant",
    "Ramp",
    "Scenario",
    "Signal",
    "Sine",
    "Steps",
    "Sum",
    "TrajectoryChannel",
    "channel_unit",
    "list_scenarios",
    "load_scenario",
    "scenario_names",
]
