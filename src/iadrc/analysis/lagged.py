"""One unit's loop on a real vehicle: motor lag, sensor delay, the noise turned into effort.

:mod:`iadrc.analysis.stability` checks a unit against the bare double
integrator ``y'' = b U`` of the paper. A vehicle adds, in the loop of every
unit (``[actuators] model = "motor"`` and ``[sensors] delay`` of the
conditions):

* the **motor lag**: each rotor speed follows its command with the first-order
  time constant ``tau`` of the vehicle's ``[motor]``. Linearised about hover
  (thrust and torques are linear in the squared speeds, and
  ``d(Omega^2) = 2 Omega_h dOmega``) every unit's applied input ``a`` then
  follows its command ``U`` with the same time constant:
  ``a' = (U - a)/tau``, ``y'' = b a``;
* the **delay**: the controller measures the output ``delay`` periods late,
  ``y_meas(k) = y(k - delay)``, a factor ``z^-delay`` in the loop.

The plant ``[y, y', a]`` is discretised with a zero-order hold at T
(``scipy.signal.cont2discrete``), and the controller is the one the simulator
runs, read off its compiled kernels: the IADRC unit by
:func:`iadrc.analysis.stability.controller_maps`, the PIDs by
:func:`pid_maps` (the same probing of :func:`iadrc.control.pid.pid_step`).
Both give the feedback path ``U = -C_y y_meas``; the loop is
``L = C_y P z^-delay`` and the closed loop ``1 + L = 0``.

What is computed (:func:`check_loop`): the closed loop's spectral radius
(the largest ``|z|`` of the roots of ``den_C den_P z^delay + num_C num_P``),
the gain and phase margins of ``L`` (:func:`iadrc.analysis.loop.stability_margins`)
and the noise gain: the RMS of U per unit RMS of white measurement noise,
``||C_y / (1 + L)||_2`` (the closed loop from the noise to the effort),
integrated over the unit circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import trapezoid
from scipy.signal import cont2discrete

from .. import validate
from ..control.layout import (
    P_ILIM,
    P_KD,
    P_KI,
    P_KP,
    P_UMAX,
    P_UMIN,
    S_EPREV,
    S_INT,
    S_YPREV,
    STATE_STRIDE,
    UNIT_STRIDE,
)
from ..control.pid import pid_step
from ..errors import config_error
from ..presets import Preset
from ..vocab import OPTION_CHOICES, UNIT_CHANNELS
from .loop import _ss_to_w, _w_of, feedback_transfer, plant_transfer, stability_margins
from .stability import controller_maps, linear_unit, plant_gain, plant_zoh

if TYPE_CHECKING:
    from ..conditions import Conditions, Vehicle

__all__ = ["LoopCheck", "check_loop", "check_preset_lagged", "iadrc_feedback", "lagged_plant",
           "lagged_rate_plant", "pid_feedback", "pid_maps", "unit_world", "NOISE_GRID"]

#: Points of the unit-circle grid of the noise gain (``w T`` from 0 to pi).
NOISE_GRID = 8192


@lru_cache(maxsize=512)
def _lag_zoh(b: float, T: float, tau: float) -> tuple[NDArray, NDArray]:
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, b], [0.0, 0.0, -1.0 / tau]])
    bb = np.array([[0.0], [0.0], [1.0 / tau]])
    c = np.array([[1.0, 0.0, 0.0]])
    phi, gam, _, _, _ = cont2discrete((a, bb, c, np.zeros((1, 1))), T, method="zoh")
    return np.asarray(phi, dtype=float), np.asarray(gam, dtype=float)[:, 0]


def lagged_plant(b: float, T: float, tau: float = 0.0, delay: int = 0) -> tuple[NDArray, NDArray]:
    """The unit's plant as the controller sees it, ``P(z) z^-delay``, in ``w = z - 1``.

    Parameters
    ----------
    b : float
        True input gain of the unit (:func:`iadrc.analysis.stability.plant_gain`
        for the IADRC's U; 1/m or 1/I for the PIDs' N and N m).
    T : float
        Control period, s (> 0).
    tau : float
        Motor time constant, s (>= 0; 0: no lag, the paper's double integrator).
    delay : int
        Measurement delay, whole periods (>= 0).

    Returns
    -------
    num, den : ndarray
        Coefficients in descending powers of ``w`` (units of y per unit of U);
        ``den`` has degree 2 + (1 if tau > 0) + delay.
    """
    T = validate.positive("T", T)
    tau = validate.real("tau", tau, "a time constant >= 0 s")
    if tau < 0.0:
        raise config_error("tau", tau, "a time constant >= 0 s")
    delay = validate.integer("delay", delay, 0, 1000)
    if tau == 0.0:
        num, den = plant_transfer(*plant_zoh(b, T))
    else:
        phi, gam = _lag_zoh(float(b), T, tau)
        num, den = _ss_to_w(phi, gam, np.array([1.0, 0.0, 0.0]), 0.0)
    for _ in range(delay):
        den = np.polymul(den, [1.0, 1.0])  # z = w + 1
    return np.asarray(num, dtype=float), np.asarray(den, dtype=float)


def lagged_rate_plant(
    b: float, T: float, tau: float = 0.0, delay: int = 0
) -> tuple[NDArray, NDArray, NDArray]:
    """:func:`lagged_plant` with both outputs a rate-feedback law measures: y and y'.

    Returns
    -------
    num_y, num_v, den : ndarray
        ``y = num_y/den U`` and ``y' = num_v/den U`` (both ``delay`` periods late)
        in powers of ``w = z - 1``, on the same denominator.
    """
    T = validate.positive("T", T)
    delay = validate.integer("delay", delay, 0, 1000)
    if tau == 0.0:
        phi, gam = plant_zoh(b, T)
        cy, cv = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    else:
        phi, gam = _lag_zoh(float(b), T, float(tau))
        cy, cv = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    ny, den = _ss_to_w(np.asarray(phi), np.asarray(gam), cy, 0.0)
    nv, _ = _ss_to_w(np.asarray(phi), np.asarray(gam), cv, 0.0)
    for _ in range(delay):
        den = np.polymul(den, [1.0, 1.0])
    return np.asarray(ny), np.asarray(nv), np.asarray(den)


def iadrc_feedback(
    omega_o: float, b0: float, kp: float, kd: float, T: float,
    law: str | int = "standard", observer: str | int = "current",
) -> tuple[NDArray, NDArray]:
    """``C_y`` of a linear IADRC unit (``U = -C_y y``) in ``w``, from the compiled kernel.

    Parameters are those of :func:`iadrc.analysis.stability.controller_maps`.
    """
    return feedback_transfer(*controller_maps(omega_o, b0, kp, kd, T, law, observer))


#: State slots of a PID channel that the linear feedback path uses.
_PID_SLOTS = (S_YPREV, S_INT, S_EPREV)


def pid_maps(
    kp: float, kd: float, ki: float, T: float, derivative: str | int = "measurement"
) -> tuple[NDArray, NDArray, NDArray, float]:
    """One period of a linear PID channel at ``r = 0``, read off :func:`iadrc.control.pid.pid_step`.

    ``s(k+1) = A s(k) + B y(k)``, ``U(k) = C s(k) + D y(k)`` with ``s`` the
    slots (previous y, integral of e, previous e); no limits, no feed-forward.

    Parameters
    ----------
    kp, kd, ki : float
        Gains in the channel's output units per unit of e, e', and e s.
    T : float
        Period, s.
    derivative : {"measurement", "error"} or int
        The preset's ``pid_derivative``.

    Returns
    -------
    A : ndarray, shape (3, 3)
    B : ndarray, shape (3,)
    C : ndarray, shape (3,)
    D : float
    """
    dmode = (OPTION_CHOICES["pid_derivative"].index(derivative) if isinstance(derivative, str)
             else int(derivative))
    p = np.zeros(UNIT_STRIDE)
    p[P_KP], p[P_KD], p[P_KI] = kp, kd, ki
    p[P_ILIM], p[P_UMIN], p[P_UMAX] = math.inf, -math.inf, math.inf
    cols = np.empty((4, 4))
    s = np.zeros(STATE_STRIDE)
    for j in range(4):
        s[:] = 0.0
        y = 0.0
        if j < 3:
            s[_PID_SLOTS[j]] = 1.0
        else:
            y = 1.0
        _, u = pid_step(False, 0.0, y, s, p, float(T), dmode, 0.0)
        cols[0, j] = u
        cols[1:, j] = [s[i] for i in _PID_SLOTS]
    return cols[1:, :3].copy(), cols[1:, 3].copy(), cols[0, :3].copy(), float(cols[0, 3])


def pid_feedback(
    kp: float, kd: float, ki: float, T: float, derivative: str | int = "measurement"
) -> tuple[NDArray, NDArray]:
    """``C_y`` of a linear PID channel (``U = -C_y y``) in ``w``, from :func:`pid_maps`."""
    a, b, c, d = pid_maps(kp, kd, ki, T, derivative)
    num, den = _ss_to_w(a, b, c, d)
    return -num, den


@dataclass(frozen=True)
class LoopCheck:
    """One unit's loop with the motor lag and the delay.

    Attributes
    ----------
    radius : float
        Spectral radius of the closed loop (stable below 1).
    gain_margin_db, phase_margin_deg : float
        Margins of ``L`` (dB, deg; :class:`iadrc.analysis.loop.Margins`: the
        crossover nearest the limit; ``inf`` when there is none).
    crossover : float
        The gain-crossover frequency, rad/s (NaN if none).
    noise_gain : float
        RMS of U per unit RMS of white noise on the measurement (units of U
        per unit of y).
    """

    radius: float
    gain_margin_db: float
    phase_margin_deg: float
    crossover: float
    noise_gain: float

    def meets(self, phase_margin_deg: float, gain_margin_db: float) -> bool:
        """Stable with at least these margins (a gain margin of either sign counts by size)."""
        return bool(self.radius < 1.0 and self.phase_margin_deg >= phase_margin_deg
                    and abs(self.gain_margin_db) >= gain_margin_db)


def check_loop(
    controller: tuple[NDArray, NDArray], plant: tuple[NDArray, NDArray], T: float
) -> LoopCheck:
    """Stability, margins and noise gain of ``L = C_y P`` (both in ``w``).

    Parameters
    ----------
    controller : (num, den)
        :func:`iadrc_feedback` or :func:`pid_feedback`.
    plant : (num, den)
        :func:`lagged_plant`.
    T : float
        Period, s.

    Returns
    -------
    LoopCheck
    """
    nc, dc = (np.asarray(v, dtype=float) for v in controller)
    npl, dpl = (np.asarray(v, dtype=float) for v in plant)
    num = np.polymul(nc, npl)
    den = np.polymul(dc, dpl)
    char = np.polyadd(den, num)
    lead = np.nonzero(np.abs(char) > 0.0)[0]
    roots = np.roots(char[lead[0]:]) if lead.size else np.array([])
    radius = float(np.max(np.abs(roots + 1.0))) if roots.size else 0.0
    mg = stability_margins(num, den, T)
    theta = np.linspace(0.0, math.pi, NOISE_GRID + 1)[1:]
    w = _w_of(theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_un = (np.polyval(nc, w) * np.polyval(dpl, w)) / np.polyval(char, w)
    mag2 = np.abs(t_un) ** 2
    mag2 = np.where(np.isfinite(mag2), mag2, 0.0)
    # (1/pi) * integral over (0, pi] of |T|^2 dtheta: the variance per unit noise variance
    noise = math.sqrt(float(trapezoid(mag2, theta)) / math.pi) if radius < 1.0 else math.inf
    return LoopCheck(radius=radius, gain_margin_db=mg.gain_margin_db,
                     phase_margin_deg=mg.phase_margin_deg, crossover=mg.phase_margin_omega,
                     noise_gain=noise)


def unit_world(vehicle: Vehicle, conditions: Conditions) -> tuple[float, int]:
    """The motor lag (s) and the measurement delay (periods) a vehicle's loops meet.

    ``tau`` is the larger of the vehicle's up and down time constants when the
    conditions fly the motors (``[actuators] model = "motor"``), else 0; the
    delay is ``[sensors] delay``.
    """
    tau = 0.0
    if conditions.actuators.model == "motor":
        tau = max(vehicle.tau_up, vehicle.tau_down if vehicle.tau_down is not None else 0.0)
    return tau, int(conditions.sensors.delay)


def check_preset_lagged(
    preset: Preset | str | Path, vehicle: Vehicle, conditions: Conditions, T: float
) -> list[LoopCheck]:
    """:func:`check_loop` for every IADRC unit of a preset on a vehicle under conditions.

    Parameters
    ----------
    preset : Preset, or str or Path
        Its ``[iadrc]`` units at their small-signal gains
        (:func:`iadrc.analysis.stability.linear_unit`) and its ``law`` and ``observer``.
    vehicle : Vehicle
        The true plant gain of each unit and the motor time constant.
    conditions : Conditions
        Whether the motors lag, and the delay (:func:`unit_world`).
    T : float
        Control period, s.

    Returns
    -------
    list of LoopCheck
        One per unit, in the order z, phi, theta, psi.
    """
    tau, delay = unit_world(vehicle, conditions)
    params = vehicle.to_params()
    out = []
    for unit in UNIT_CHANNELS:
        lu = linear_unit(preset, unit)
        ctrl = iadrc_feedback(lu.omega_o, lu.b0, lu.kp, lu.kd, T, lu.law, lu.observer)
        out.append(check_loop(ctrl, lagged_plant(plant_gain(unit, params), T, tau, delay), T))
    return out
