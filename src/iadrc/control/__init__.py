"""Controllers of the quadrotor: IADRC units (eqs. 3-6), linear and nonlinear PID, x-y loop.

One file per block, each a small compiled kernel:

* :mod:`~iadrc.control.itd` -- tracking differentiator, eq. (3)
* :mod:`~iadrc.control.leso` -- linear extended state observer, eq. (4), discretised
* :mod:`~iadrc.control.nlpd` -- the eq. (5) gain law and the NLPD
* :mod:`~iadrc.control.iadrc` -- one IADRC unit with the control law, eq. (6)
* :mod:`~iadrc.control.pid` -- linear PID (Table 4) and nonlinear PID
* :mod:`~iadrc.control.position` -- x-y outer loop and tilt inversion
* :mod:`~iadrc.control.mixer` -- wrench desaturation against the rotor limits
* :mod:`~iadrc.control.cascade` -- ``quad_step``, the one compiled step
* :mod:`~iadrc.control.layout` -- parameter/state/signal layouts
* :mod:`~iadrc.control.builder` -- presets to compiled controllers and rows
* :mod:`~iadrc.control.stepper` -- the per-step API
"""

from __future__ import annotations

from .builder import (
    KINDS,
    build_controller,
    init_state,
    pack_params,
    param_layout,
    preset_with,
    unpack_params,
)
from .cascade import quad_step
from .layout import N_PARAMS, N_STATE, signal_names
from .stepper import StepController, make_controller

__all__ = [
    "KINDS",
    "N_PARAMS",
    "N_STATE",
    "StepController",
    "build_controller",
    "init_state",
    "make_controller",
    "pack_params",
    "param_layout",
    "preset_with",
    "quad_step",
    "signal_names",
    "unpack_params",
]
