"""python-control objects of the plant and of the linearised IADRC units (``control`` extra).

* :func:`plant_nlsys`: the 6-DoF quadrotor, eqs. (1)-(2) (misprints corrected,
  docs/readings.md#plant-misprints), as a ``control.nlsys`` whose update
  function is the project's own :func:`iadrc.model.derivatives`; states,
  inputs and outputs named as :mod:`iadrc.vocab`. ``control.linearize`` at
  :func:`hover` gives the double integrators of
  :func:`iadrc.analysis.plant_gain`.
* :func:`unit_controller`: one IADRC unit linearised (the ITD, eq. 3, about
  zero tracking error; the LESO, eq. 4, and control law, eq. 6, exactly; the
  eq. (5) law at its small-signal gains) as a discrete ``control.ss`` with
  ``dt = T``, inputs (reference, measured output), output U. The matrices are
  :func:`iadrc.analysis.controller_matrices`, read off the compiled kernels.
* :func:`unit_plant`: the unit's plant at hover, ``y'' = b U`` with a
  zero-order hold at T (:func:`iadrc.analysis.plant_zoh`).
* :func:`loop_ss`: ``L = C_y P`` at hover, negative-feedback convention
  (``U = -C_y y`` + the reference path), the kernels' matrices in series;
  :func:`loop_tf`: the same loop as a transfer function from the closed form,
  for ``control.margin``.
* :func:`equivalent_pid_tf`: the closed-form filtered PID of the linear ADRC unit
  (:func:`iadrc.analysis.loop.equivalent_pid`) as a ``control.tf``.

What is linearised, and how: the NLPD of eq. (5) with ``alpha_i < 1`` has an
infinite slope at zero error, so, as in Theorem 2 and
:mod:`iadrc.analysis.stability`, the law is taken at its sector's small-signal
end, ``u0 = kp e + kd e'`` with ``kp = k11 + k12/2``, ``kd = k21 + k22/2``
(A4, ``alpha_i = 1``; docs/readings.md#paper-gains). The hover feed-forward,
output limits and the actuator and sensor options of the realistic world do
not enter (deviations about hover, unsaturated, the paper's loop).

Importing this module without python-control raises
:class:`~iadrc.errors.MissingExtraError` (``pip install 'iadrc[control]'``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .. import defaults
from ..analysis.loop import EquivalentPID, plant_transfer, w_to_z
from ..analysis.loop import equivalent_pid as _equivalent_pid
from ..analysis.stability import controller_matrices, linear_unit, plant_gain, plant_zoh
from ..errors import missing_extra
from ..model import derivatives
from ..params import PARAM_INDEX, QuadrotorParams
from ..presets import Preset
from ..vocab import DISTURBANCE_NAMES, STATE_NAMES, WRENCH_NAMES

try:
    import control as ct
except ImportError:  # pragma: no cover - exercised with the extra hidden
    raise missing_extra("iadrc.interop.control", "control", "control") from None

__all__ = [
    "PIDEquivalent",
    "equivalent_pid_tf",
    "hover",
    "loop_tf",
    "loop_ss",
    "plant_nlsys",
    "unit_controller",
    "unit_plant",
]

PresetLike = Preset | str | Path


def _plant(plant: QuadrotorParams | None) -> QuadrotorParams:
    return QuadrotorParams() if plant is None else plant


def _param_vector(params: dict[str, Any]) -> np.ndarray:
    return np.array([float(params[name]) for name in PARAM_INDEX])


def plant_nlsys(
    plant: QuadrotorParams | None = None, *, disturbance: bool = False, name: str = "quadrotor"
) -> Any:
    """The quadrotor, eqs. (1)-(2), as a continuous ``control.nlsys``.

    Parameters
    ----------
    plant : QuadrotorParams, optional
        Plant parameters (default Table A); they become the system's
        ``params`` (names of :data:`iadrc.params.PARAM_INDEX`, SI units), so
        ``sys.dynamics(t, x, u, params={"m": 2.0})`` or
        ``control.input_output_response(..., params=...)`` can change them.
    disturbance : bool
        Also take the wind ``f_wx, f_wy, f_wz`` (N) and ``tau_wx, tau_wy,
        tau_wz`` (N m, body frame) as inputs 4-9.
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        States ``x, y, z, u, v, w, phi, theta, psi, p, q, r`` (12; m, m/s, rad,
        rad/s; NED, z down), inputs ``f_t, tau_x, tau_y, tau_z`` (N, N m)
        [+ the 6 wind channels], outputs the 12 states. Its update function
        calls :func:`iadrc.model.derivatives` (the compiled eq. 2).
    """
    p = _plant(plant)
    arr = p.to_array()
    params = {n: float(arr[i]) for n, i in PARAM_INDEX.items()}
    n_w = len(WRENCH_NAMES)

    def updfcn(t: float, x: np.ndarray, u: np.ndarray, params: dict[str, Any]) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        dist = u[n_w:] if disturbance else None
        return derivatives(np.asarray(x, dtype=float), u[:n_w], _param_vector(params), dist)

    inputs = list(WRENCH_NAMES) + (list(DISTURBANCE_NAMES) if disturbance else [])
    return ct.nlsys(updfcn, None, states=list(STATE_NAMES), inputs=inputs,
                    outputs=list(STATE_NAMES), params=params, name=name)


def hover(
    plant: QuadrotorParams | None = None, *, disturbance: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """The hover equilibrium of :func:`plant_nlsys`: level, at rest, thrust ``m g``.

    Parameters
    ----------
    plant : QuadrotorParams, optional
        Default Table A.
    disturbance : bool
        As for :func:`plant_nlsys` (the input vector then has 10 entries).

    Returns
    -------
    x_eq : ndarray, shape (12,)
        Zeros.
    u_eq : ndarray, shape (4,) or (10,)
        ``[m g, 0, 0, 0]`` (+ zero wind), N and N m.
    """
    p = _plant(plant)
    u = np.zeros(len(WRENCH_NAMES) + (len(DISTURBANCE_NAMES) if disturbance else 0))
    u[0] = p.m * p.g
    return np.zeros(len(STATE_NAMES)), u


def unit_controller(preset: PresetLike, unit: str, T: float = defaults.T) -> Any:
    """One IADRC unit of a preset, linearised, as a discrete ``control.ss`` (dt = T).

    Parameters
    ----------
    preset : Preset, or str or Path
        A preset or a packaged name / path (its ``[iadrc]`` section and
        ``[options]``).
    unit : {"z", "phi", "theta", "psi"}
    T : float
        Control period, s.

    Returns
    -------
    control.StateSpace
        States ``<unit>_r1, <unit>_r2`` (ITD), ``<unit>_zs1 .. <unit>_zs3`` (stored LESO
        state, docs/readings.md#observer-discretisation); inputs ``<unit>_r``
        (reference) and ``<unit>_y`` (measured output), m or rad (for z the
        altitude, up); output ``<unit>_U`` (N for z, rad^2/s^2 of rotor speed
        squared for the angles, docs/readings.md#control-signal-units).
        Matrices of :func:`iadrc.analysis.controller_matrices`.
    """
    lu = linear_unit(preset, unit)
    a, b, c, d = controller_matrices(lu.omega_o, lu.b0, lu.kp, lu.kd, lu.itd, T, lu.law,
                                     lu.observer, lu.itd_form)
    states = [f"{unit}_{s}" for s in ("r1", "r2", "zs1", "zs2", "zs3")]
    return ct.ss(a, b, c[None, :], d[None, :], float(T), states=states,
                 inputs=[f"{unit}_r", f"{unit}_y"], outputs=[f"{unit}_U"],
                 name=f"{unit}_controller")


def unit_plant(unit: str, T: float = defaults.T, plant: QuadrotorParams | None = None) -> Any:
    """The unit's plant at hover, ``y'' = b U``, zero-order hold at T, as a ``control.ss``.

    Parameters
    ----------
    unit : {"z", "phi", "theta", "psi"}
    T : float
        Period, s.
    plant : QuadrotorParams, optional
        True plant for :func:`iadrc.analysis.plant_gain` (default Table A).

    Returns
    -------
    control.StateSpace
        States ``<unit>_y, <unit>_ydot``, input ``<unit>_U``, output ``<unit>_y``;
        matrices of :func:`iadrc.analysis.plant_zoh`.
    """
    phi, gam = plant_zoh(plant_gain(unit, plant), T)
    return ct.ss(np.array(phi), np.array(gam)[:, None], [[1.0, 0.0]], [[0.0]], float(T),
                 states=[f"{unit}_y", f"{unit}_ydot"], inputs=[f"{unit}_U"],
                 outputs=[f"{unit}_y"], name=f"{unit}_plant")


def loop_ss(
    preset: PresetLike, unit: str, T: float = defaults.T, plant: QuadrotorParams | None = None
) -> Any:
    """Loop transfer ``L = C_y P`` of one unit at hover, as a discrete ``control.ss``.

    ``C_y`` is minus the measurement-to-U channel of :func:`unit_controller`
    (negative feedback: the closed loop is ``1 + L = 0``, the loop of
    :func:`iadrc.analysis.closed_loop_matrix`), ``P`` is :func:`unit_plant`:
    the kernels' matrices in series, with an exact frequency response
    (``control.evalfr``, ``control.frequency_response``).

    Parameters
    ----------
    preset, unit, T
        As for :func:`unit_controller`.
    plant : QuadrotorParams, optional
        True plant (default Table A).

    Returns
    -------
    control.StateSpace
        Dimensionless, ``dt = T``, 7 states (controller, then plant).

    Notes
    -----
    For ``control.margin`` use :func:`loop_tf`: converting this 7-state
    system to a transfer function in z splits its triple pole at z = 1 (the
    two plant integrators and the observer's integral action) by about 5e-5,
    and python-control's polynomial margin search then finds crossovers that
    are not there.
    """
    c_y = -unit_controller(preset, unit, T)[0, 1]
    return ct.series(c_y, unit_plant(unit, T, plant), name=f"{unit}_loop")


def loop_tf(
    preset: PresetLike, unit: str, T: float = defaults.T, plant: QuadrotorParams | None = None
) -> Any:
    """Loop transfer ``L = C_y P`` at hover as a discrete ``control.tf`` with exact poles at 1.

    ``C_y`` is the closed form of :func:`equivalent_pid_tf` (equal to the
    kernels' controller, ``tests/unit/test_interop_control.py``), ``P`` the
    ZOH plant ``b T^2 (z + 1) / (2 (z - 1)^2)`` of :func:`iadrc.analysis.plant_zoh`.
    ``control.margin(loop_tf(...))`` gives the gain margins ``iadrc stability``
    reports; see docs/guide/interop.md for its phase margins on the paper's attitude units.

    Parameters
    ----------
    preset, unit, T, plant
        As for :func:`loop_ss`.

    Returns
    -------
    control.TransferFunction
        Dimensionless, ``dt = T``.
    """
    c_y = equivalent_pid_tf(preset, unit, T).tf
    num, den = plant_transfer(*plant_zoh(plant_gain(unit, plant), T))
    p = ct.tf(w_to_z(num), w_to_z(den), float(T))
    return ct.tf(c_y * p, name=f"{unit}_loop")


class PIDEquivalent(NamedTuple):
    """The equivalent PID of a unit: its gains and its transfer function.

    Attributes
    ----------
    gains : EquivalentPID
        Closed-form gains and filter (:func:`iadrc.analysis.loop.equivalent_pid`).
    tf : control.TransferFunction
        ``C_y(z)``, U per unit of y, ``dt = T``; ``U = C_r r - C_y y``.
    """

    gains: EquivalentPID
    tf: Any


def equivalent_pid_tf(preset: PresetLike, unit: str, T: float = defaults.T) -> PIDEquivalent:
    """The filtered PID equal to the feedback part of one linear ADRC unit.

    Parameters
    ----------
    preset, unit, T
        As for :func:`unit_controller`.

    Returns
    -------
    PIDEquivalent
        ``gains`` (the closed form derived for the discrete LESO the preset
        runs, see :func:`iadrc.analysis.loop.equivalent_pid`) and ``tf``, which
        equals ``-unit_controller(...)[0, 1]`` at every frequency.
    """
    lu = linear_unit(preset, unit)
    gains = _equivalent_pid(lu.omega_o, lu.b0, lu.kp, lu.kd, T, lu.law, lu.observer)
    num, den = gains.coefficients()
    return PIDEquivalent(gains, ct.tf(num, den, float(T), inputs=[f"{unit}_y"],
                                      outputs=[f"{unit}_U"], name=f"{unit}_pid"))
