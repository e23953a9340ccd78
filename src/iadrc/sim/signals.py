"""Per-channel series of a simulation result: output, reference, applied effort, total disturbance.

Every consumer of a :class:`~iadrc.sim.SimResult` (the study's metric rows,
the tuner's objective, the report's figures and data files) reads a channel
through these functions, so the sign of the altitude (``z`` up is ``-z_NED``),
the angle units and the hover-thrust offset are decided once.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..model import derivatives, thrust_ned
from ..params import QuadrotorParams
from ..vocab import ANGLE_CHANNELS, CHANNELS, POSITION_CHANNELS, STATE_INDEX, WRENCH_INDEX
from .result import SimResult

__all__ = ["output", "reference", "effort", "total_disturbance", "to_display"]


def _channel(ch: str) -> str:
    if ch not in STATE_INDEX:
        raise KeyError(f"unknown channel {ch!r}; expected one of {list(CHANNELS)}")
    return ch


def output(res: SimResult, ch: str) -> np.ndarray:
    """Measured output of one channel in SI units.

    Parameters
    ----------
    res : SimResult
        A (batched) simulation result.
    ch : {"x", "y", "z", "phi", "theta", "psi"}
        Channel: ``x``, ``y`` in m (NED), ``z`` the altitude in m (positive
        up, ``-z_NED``), the Euler angles in rad.

    Returns
    -------
    numpy.ndarray, shape (n, K + 1)
        NaN after a run stopped.
    """
    y = res.states[:, :, STATE_INDEX[_channel(ch)]]
    return -y if ch == "z" else y


def reference(res: SimResult, ch: str) -> np.ndarray:
    """Reference of one channel as the controller used it, in SI units.

    Parameters
    ----------
    res : SimResult
    ch : {"x", "y", "z", "phi", "theta", "psi"}
        ``z`` is the altitude (m, positive up). With the position loop, ``phi``
        and ``theta`` are the attitude commands it derived.

    Returns
    -------
    numpy.ndarray, shape (n, K + 1)
        m or rad; NaN after a run stopped.
    """
    return res.refs[:, :, CHANNELS.index(_channel(ch))]


def effort(res: SimResult, ch: str, hover: float | None = None) -> np.ndarray:
    """Applied wrench channel of one unit: the control signal of USQR and UABS.

    Parameters
    ----------
    res : SimResult
    ch : {"z", "phi", "theta", "psi", "x", "y"}
        ``z`` gives the thrust deviation ``f_t - m g`` in N, the angles the
        torques ``tau_x``, ``tau_y``, ``tau_z`` in N m (after rotor limits);
        ``x``, ``y`` (the position loop's axes, which have no wrench channel
        of their own) the horizontal NED component of the applied thrust,
        ``R(phi, theta, psi) [0, 0, -f_t]`` (:func:`iadrc.model.thrust_ned`), N.
    hover : float, optional
        Nominal hover thrust ``m g`` subtracted for ``z``, N; pass the
        scenario's ``plant.hover_thrust`` (Table A's by default).

    Returns
    -------
    numpy.ndarray, shape (n, K + 1)
        NaN after a run stopped.

    Raises
    ------
    KeyError
        For an unknown channel.
    """
    if _channel(ch) in POSITION_CHANNELS:
        ang = res.states[:, :, STATE_INDEX["phi"]:STATE_INDEX["psi"] + 1]
        return thrust_ned(res.commands[:, :, WRENCH_INDEX["z"]], ang)[..., STATE_INDEX[ch]]
    u = res.commands[:, :, WRENCH_INDEX[ch]]
    if ch == "z":
        return u - (QuadrotorParams().hover_thrust if hover is None else float(hover))
    return u


def total_disturbance(
    res: SimResult, run: int, ch: str, b0: float, u_ff: float = 0.0
) -> np.ndarray:
    """True total disturbance of one IADRC unit, in the units of ``y''``.

    ``f(k) = (y'(k+1) - y'(k)) / T - b0 (U(k) - U_ff)`` with ``y'`` from the
    kinematic rows of eq. (2) (:func:`iadrc.model.derivatives`: position and
    Euler-angle rates, which depend on the state only) and ``U`` the unit's
    output signal ``"<ch>.U"``. This is what the LESO's ``z3`` estimates.

    Parameters
    ----------
    res : SimResult
        A result with the unit signals (any controller kind records ``"<ch>.U"``).
    run : int
        Run index.
    ch : {"z", "phi", "theta", "psi"}
        Unit; ``y`` is the altitude (m, up) for ``z``, the angle (rad) otherwise.
    b0 : float
        The unit's observer input gain (Table 1), y'' per unit of U.
    u_ff : float
        Feed-forward included in ``U`` that the observer does not see: the
        hover thrust ``m g`` (N) for ``z`` with ``hover_feedforward``, else 0.

    Returns
    -------
    numpy.ndarray, shape (n_valid,)
        m/s^2 or rad/s^2 at the valid instants of the run; the last entry is
        NaN (the period after it was not simulated).
    """
    if _channel(ch) not in WRENCH_INDEX:
        raise KeyError(f"channel {ch!r} is not an IADRC unit; use z, phi, theta or psi")
    sl = res.valid(run)
    x = res.states[run, sl]
    n = x.shape[0]
    out = np.full(n, np.nan)
    if n < 2:
        return out
    T = float(res.meta.get("T", res.t[1] - res.t[0]))
    dx = derivatives(x, np.zeros(4), QuadrotorParams())
    idx = STATE_INDEX[ch]
    yd = -dx[:, idx] if ch == "z" else dx[:, idx]
    U = res.signal(f"{ch}.U")[run, sl]
    out[:-1] = (yd[1:] - yd[:-1]) / T - float(b0) * (U[:-1] - float(u_ff))
    return out


def to_display(ch: str, values: Any) -> Any:
    """SI values of a channel in display units: degrees for the angles, unchanged otherwise.

    Parameters
    ----------
    ch : str
        Channel name.
    values : float, array_like or None
        Values in m or rad.

    Returns
    -------
    float, numpy.ndarray or None
        A float for a scalar, an array for an array, None for None.
    """
    if values is None:
        return None
    if ch not in ANGLE_CHANNELS:
        return values
    if np.ndim(values) == 0:
        return math.degrees(float(values))
    return np.degrees(values)
