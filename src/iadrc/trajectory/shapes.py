"""Closed-form trajectories: circle, helix and figure-eight.

Every shape is a sum of sinusoids (and, for the helix, a climb at constant
rate) of a *phase time* ``tau(t)``, so each derivative is written out exactly
and composed with ``tau``'s by the chain rule (Faa di Bruno's formula up to
the snap):

* before ``start``, ``tau = 0``: the shape holds its starting point at rest;
* with ``ramp_time = 0`` (the default), ``tau = t - start``: the shape starts
  at full speed (a velocity step at ``start``, as a reference of sines does);
* with ``ramp_time = R > 0`` the rate of ``tau`` rises from 0 to 1 as the
  minimum-jerk profile ``10 u^3 - 15 u^4 + 6 u^5`` of ``u = (t - start)/R``,
  then stays 1 (``tau = t - start - R/2`` after the ramp): the shape starts
  from rest with continuous velocity, acceleration and jerk (the snap jumps at
  the ends of the ramp), and is the steady shape, delayed by ``R/2``, after it.

Shapes (``centre = (cx, cy)`` in m, ``height`` the altitude in m, ``omega =
2 pi / period``):

* :class:`Circle`: ``x = cx + r cos(omega tau)``, ``y = cy + r sin(omega tau)``
  (counter-clockwise, starting at ``(cx + r, cy)``); speed ``r omega``.
* :class:`Helix`: the circle with ``z = height + climb_rate tau``; speed
  ``sqrt((r omega)^2 + climb_rate^2)``.
* :class:`FigureEight`: the lemniscate of Gerono, ``x = cx + a sin(omega tau)``,
  ``y = cy + (a/2) sin(2 omega tau)``, crossing itself at the centre (where it
  starts, heading along ``+x, +y``) and spanning ``[-a, a]`` by ``[-a/2, a/2]``;
  speed ``a omega sqrt(cos^2(omega tau) + cos^2(2 omega tau))``, peak
  ``sqrt(2) a omega`` at the crossing, where the acceleration is 0; the
  acceleration ``a omega^2 sqrt(sin^2 theta + 4 sin^2 2 theta)`` (``theta =
  omega tau``) stays below ``sqrt(5) a omega^2``.

The heading ``psi`` is a constant when given (rad), else not defined by the
shape (:attr:`~iadrc.trajectory.base.Trajectory.channels` without ``psi``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .base import MAX_ORDER, Trajectory, as_times, check_order

__all__ = ["Circle", "Helix", "FigureEight", "phase_time", "compose"]

#: one column of a shape: ``offset + rate tau + sum_i A_i sin(omega_i tau + phi_i)``
_Column = tuple[float, float, tuple[tuple[float, float, float], ...]]


def phase_time(t: np.ndarray, start: float, ramp_time: float) -> np.ndarray:
    """The phase time ``tau`` and its derivatives (module docstring), shape (n, 5).

    Parameters
    ----------
    t : numpy.ndarray, shape (n,)
        Instants, s.
    start : float
        Time the shape starts moving, s.
    ramp_time : float
        Duration of the speed ramp from rest, s (0: no ramp).

    Returns
    -------
    numpy.ndarray, shape (n, 5)
        ``tau`` (s), ``dtau/dt`` (1), ``d^2 tau/dt^2`` (1/s), ... up to the 4th.
    """
    u = np.asarray(t, dtype=float) - start
    out = np.zeros((u.shape[0], MAX_ORDER + 1))
    after = u >= ramp_time
    out[after, 0] = u[after] - 0.5 * ramp_time
    out[after, 1] = 1.0
    ramp = (u > 0.0) & ~after
    if ramp_time > 0.0 and np.any(ramp):
        R = ramp_time
        s = u[ramp] / R
        out[ramp, 0] = R * s**4 * (2.5 - 3.0 * s + s * s)
        out[ramp, 1] = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
        out[ramp, 2] = s * s * (30.0 - 60.0 * s + 30.0 * s * s) / R
        out[ramp, 3] = s * (60.0 - 180.0 * s + 120.0 * s * s) / R**2
        out[ramp, 4] = (60.0 - 360.0 * s + 360.0 * s * s) / R**3
    return out


def compose(f: list[np.ndarray], w: np.ndarray, order: int) -> np.ndarray:
    """The ``order``-th time derivative of ``f(tau(t))`` (Faa di Bruno, orders 0 to 4).

    Parameters
    ----------
    f : list of numpy.ndarray, each shape (n, ...)
        ``f[k]``: the ``k``-th derivative of ``f`` with respect to ``tau`` at
        ``tau(t)``, for ``k = 0 .. order``.
    w : numpy.ndarray, shape (n, 5)
        ``tau`` and its time derivatives (:func:`phase_time`).
    order : int
        0 to 4.

    Returns
    -------
    numpy.ndarray, shape (n, ...)
    """
    w1, w2, w3, w4 = (w[:, i, None] for i in range(1, 5))
    if order == 0:
        return f[0]
    if order == 1:
        return f[1] * w1
    if order == 2:
        return f[2] * w1**2 + f[1] * w2
    if order == 3:
        return f[3] * w1**3 + 3.0 * f[2] * w1 * w2 + f[1] * w3
    return (f[4] * w1**4 + 6.0 * f[3] * w1**2 * w2 + f[2] * (3.0 * w2**2 + 4.0 * w1 * w3)
            + f[1] * w4)


class _Shape(Trajectory):
    """A closed-form shape of the phase time (the subclasses are frozen dataclasses)."""

    period: float
    start: float
    ramp_time: float
    psi: float | None

    def _columns(self) -> tuple[_Column, _Column, _Column]:
        """The x, y and z columns as offset, rate and sinusoids of ``tau``."""
        raise NotImplementedError

    @property
    def channels(self) -> tuple[str, ...]:  # type: ignore[override]
        """``x, y, z``, and ``psi`` when the shape has a heading."""
        return ("x", "y", "z", "psi") if self.psi is not None else ("x", "y", "z")

    @property
    def omega(self) -> float:
        """``2 pi / period``, the angular rate of the steady motion, rad/s."""
        return 2.0 * math.pi / self.period

    def _check(self, size: str) -> None:
        """Validate the parameters; ``size`` names the length field (``radius``, ``size``)."""
        a = getattr(self, size)
        if not (a > 0 and self.period > 0 and math.isfinite(a) and math.isfinite(self.period)):
            raise ValueError(f"{size} and period: positive finite numbers")
        for name in ("start", "ramp_time"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} = {v!r}: a finite number >= 0")
        if self.psi is not None and not math.isfinite(self.psi):
            raise ValueError(f"psi = {self.psi!r}: finite")

    def _local(self, tau: np.ndarray, k: int) -> np.ndarray:
        """The ``k``-th derivative with respect to ``tau``, shape (n, 4)."""
        out = np.zeros((tau.shape[0], 4))
        for c, (offset, rate, sines) in enumerate(self._columns()):
            if k == 0:
                out[:, c] = offset + rate * tau
            elif k == 1:
                out[:, c] = rate
            for A, om, ph in sines:
                out[:, c] += A * om**k * np.sin(om * tau + ph + 0.5 * k * math.pi)
        if k == 0 and self.psi is not None:
            out[:, 3] = self.psi
        return out

    def evaluate(self, t: np.ndarray | float, order: int = 0) -> np.ndarray:
        """The ``order``-th derivative at ``t`` (see :meth:`Trajectory.evaluate`), shape (n, 4)."""
        k = check_order(order)
        w = phase_time(as_times(t), self.start, self.ramp_time)
        return compose([self._local(w[:, 0], j) for j in range(k + 1)], w, k)


@dataclass(frozen=True, kw_only=True)
class _Placed(_Shape):
    """The keyword-only parameters every shape shares (see :class:`Circle`)."""

    centre: tuple[float, float] = (0.0, 0.0)
    height: float = 1.0
    psi: float | None = None
    start: float = 0.0
    ramp_time: float = 0.0


@dataclass(frozen=True)
class Circle(_Placed):
    """A horizontal circle at constant altitude (module docstring).

    Parameters
    ----------
    radius : float
        m, positive.
    period : float
        One lap, s, positive.
    centre : tuple of float
        ``(cx, cy)``, m (this and the parameters below are keyword-only).
    height : float
        Altitude, m.
    psi : float or None
        Constant heading, rad; ``None``: the heading is not part of the shape.
    start : float
        Time the motion starts, s.
    ramp_time : float
        Duration of the speed ramp from rest, s (0: starts at full speed).
    """

    radius: float
    period: float

    def __post_init__(self) -> None:
        self._check("radius")

    @property
    def climb(self) -> float:
        """Climb rate, m/s (0 for the circle)."""
        return 0.0

    @property
    def peak_speed(self) -> float:
        """The (constant) speed of the steady motion, m/s."""
        return math.hypot(self.radius * self.omega, self.climb)

    @staticmethod
    def period_for(radius: float, peak_speed: float, climb_rate: float = 0.0) -> float:
        """The period (s) of a circle of ``radius`` (m) flown at ``peak_speed`` (m/s, 3-D).

        With a climb (a helix) ``peak_speed`` must exceed ``|climb_rate|`` (m/s).
        """
        horizontal = math.sqrt(peak_speed**2 - climb_rate**2)
        return 2.0 * math.pi * radius / horizontal

    def _columns(self) -> tuple[_Column, _Column, _Column]:
        cx, cy = self.centre
        r, om = self.radius, self.omega
        return ((cx, 0.0, ((r, om, 0.5 * math.pi),)), (cy, 0.0, ((r, om, 0.0),)),
                (self.height, self.climb, ()))


@dataclass(frozen=True)
class Helix(Circle):
    """The circle climbing at ``climb_rate`` (m/s, negative descends) from ``height``.

    Parameters as :class:`Circle`, plus ``climb_rate`` (m/s).
    """

    climb_rate: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not math.isfinite(self.climb_rate):
            raise ValueError("climb_rate: a finite number")

    @property
    def climb(self) -> float:
        """Climb rate, m/s."""
        return self.climb_rate


@dataclass(frozen=True)
class FigureEight(_Placed):
    """The lemniscate of Gerono in a horizontal plane (module docstring).

    Parameters
    ----------
    size : float
        Half its length ``a`` along x, m (it spans ``[-a, a]`` by ``[-a/2, a/2]``).
    period : float
        One figure (both loops), s.
    centre, height, psi, start, ramp_time
        As :class:`Circle`.
    """

    size: float
    period: float

    def __post_init__(self) -> None:
        self._check("size")

    @property
    def peak_speed(self) -> float:
        """``sqrt(2) a omega``, m/s: the speed at the crossing."""
        return math.sqrt(2.0) * self.size * self.omega

    @staticmethod
    def period_for(size: float, peak_speed: float) -> float:
        """The period (s) of a figure-eight of half-length ``size`` (m) at ``peak_speed`` (m/s)."""
        return 2.0 * math.pi * math.sqrt(2.0) * size / peak_speed

    def _columns(self) -> tuple[_Column, _Column, _Column]:
        cx, cy = self.centre
        a, om = self.size, self.omega
        return ((cx, 0.0, ((a, om, 0.0),)), (cy, 0.0, ((0.5 * a, 2.0 * om, 0.0),)),
                (self.height, 0.0, ()))
