"""The public Python API in one place: ``from iadrc.api import simulate, build_controller``.

Everything a script needs to fly, design, judge and search, re-exported from
the modules that define it (each documented there and in the API reference):

* flying: :func:`simulate` (batched, compiled), :class:`SimResult`,
  :class:`SimBounds`, :func:`build_controller` (for :func:`simulate`) and
  :func:`make_controller` (one step at a time, :class:`StepController`);
* the inputs, by packaged name or file path: :func:`load_preset`,
  :func:`load_scenario`, :func:`load_vehicle`, :func:`load_conditions`,
  :func:`load_campaign`, and the plant's :class:`QuadrotorParams`;
* designing for a vehicle: :func:`design`;
* campaigns: :func:`make_plan`, :func:`run_campaign`;
* requirements: :func:`parse_requirements`, :func:`evaluate_requirements`
  (robustness per run), and :func:`falsify`.

It is a module of its own, not ``import iadrc``: the package's ``__init__``
stays free of imports of the compiled simulator, so ``iadrc --help`` answers
at once; importing this module loads numba's kernels (cached after the
first run).
"""

from __future__ import annotations

from .campaign import load_campaign, make_plan
from .campaign.run import run_campaign
from .conditions import load_conditions, load_vehicle
from .control import StepController, build_controller, make_controller
from .design import design
from .errors import ConfigError
from .falsify import falsify
from .params import QuadrotorParams
from .presets import load_preset
from .requirements import evaluate as evaluate_requirements
from .requirements import parse_requirements
from .scenarios import load_scenario
from .sim import SimBounds, SimResult, simulate

__all__ = [
    "ConfigError",
    "QuadrotorParams",
    "SimBounds",
    "SimResult",
    "StepController",
    "build_controller",
    "design",
    "evaluate_requirements",
    "falsify",
    "load_campaign",
    "load_conditions",
    "load_preset",
    "load_scenario",
    "load_vehicle",
    "make_controller",
    "make_plan",
    "parse_requirements",
    "run_campaign",
    "simulate",
]
