"""Piecewise polynomials through waypoints: minimum-jerk (quintic) and minimum-snap (7th order).

Construction
------------
Between waypoints ``P_0 .. P_M`` (``M`` segments of durations ``T_i``) each
column (x, y, z and optionally psi) is a polynomial of degree ``2n - 1`` per
segment, ``n = 3`` for minimum jerk and ``n = 4`` for minimum snap, solved from
the square linear system of

* interpolation: every segment starts at ``P_i`` and ends at ``P_{i+1}``;
* rest at both ends: derivatives ``1 .. n - 1`` zero at the first and the last
  waypoint (velocity, acceleration, and for the snap also the jerk);
* continuity of derivatives ``1 .. 2n - 2`` at every interior waypoint
  (velocity to snap for the minimum jerk, velocity to the 6th derivative for
  the minimum snap).

These are the optimality conditions of the classic fixed-time problem
(Mellinger and Kumar 2011; the quadratic programme of the minimum of
``integral |d^n p/dt^n|^2 dt`` with the waypoints as equality constraints and
free interior derivatives): its Euler-Lagrange equation makes every segment
a polynomial of degree ``2n - 1``, and its natural conditions at a free
interior knot are the continuity of the derivatives up to ``2n - 2``. The
system is therefore the KKT system of that QP, reduced; it is also the
interpolating B-spline of degree ``2n - 1`` with the waypoints as knots and
the rest derivatives as end conditions (``scipy.interpolate.make_interp_spline``
with ``k = 5`` or ``7``, which the tests use as an independent check). Each
segment is solved in its normalised time ``s = (t - t_i)/T_i`` in ``[0, 1]``
(rows scaled by the shorter of the two adjacent durations) and as a sparse
LU factorisation, so thousands of waypoints are cheap.

Time allocation
---------------
:func:`allocate_durations`: each segment first gets the rest-to-rest time of
a trapezoidal speed profile with the limits (``d/v + v/a`` when the distance
``d`` allows the cruise speed ``v``, ``2 sqrt(d/a)`` otherwise); then every
duration is scaled by the one factor ``lambda`` for which the peak speed and
the peak acceleration of the solved trajectory are at most ``max_speed`` and
``max_acceleration`` with equality in one of them (to a relative margin
of 1e-9, so rounding never crosses a limit). Scaling every duration by
``lambda`` leaves the polynomial in normalised time unchanged (the continuity
rows depend on the ratios of the durations only), so the speed scales exactly
by ``1/lambda`` and the acceleration by ``1/lambda^2``; the peaks are exact
maxima of the polynomial norms (roots of ``d|v|^2/dt``), not samples. The
limits bound the 3-D position only (``|v|`` of x, y, z); a heading column
follows the same segment times.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.polynomial import Polynomial
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import splu

from .base import Trajectory, as_times, check_order

__all__ = ["METHODS", "PolynomialTrajectory", "allocate_durations", "trapezoid_durations",
           "waypoint_trajectory"]

#: The methods, with the derivative order ``n`` whose squared integral each minimises.
METHODS = {"min-jerk": 3, "min-snap": 4}

#: Instants evaluated at once (bounds the temporaries to a few MB).
_CHUNK = 16384

#: Relative margin of the time scaling, so the limits hold despite rounding.
_MARGIN = 1e-9


def _falling(m: int) -> np.ndarray:
    """``F[k, j] = j! / (j - k)!`` (0 for ``j < k``): the ``k``-th derivative of ``s^j`` at 1."""
    F = np.zeros((m, m))
    for k in range(m):
        for j in range(k, m):
            F[k, j] = math.perm(j, k)
    return F


def _points(points: Any) -> np.ndarray:
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[0] < 2 or P.shape[1] not in (3, 4):
        raise ValueError(f"points of shape {P.shape}: at least 2 rows of x, y, z[, psi]")
    if not np.all(np.isfinite(P)):
        raise ValueError("points: finite numbers")
    if np.any(np.linalg.norm(np.diff(P[:, :3], axis=0), axis=1) == 0.0):
        raise ValueError("points: consecutive waypoints at distinct positions")
    return P


def solve_coefficients(points: np.ndarray, durations: np.ndarray, n: int) -> np.ndarray:
    """Coefficients of the minimum-``n``-th-derivative spline in normalised time.

    Parameters
    ----------
    points : numpy.ndarray, shape (M + 1, D)
        Waypoints (any units; one column per channel).
    durations : numpy.ndarray, shape (M,)
        Segment durations, s, positive.
    n : int
        3 (minimum jerk, quintic) or 4 (minimum snap, degree 7).

    Returns
    -------
    numpy.ndarray, shape (M, 2 n, D)
        ``c[i, j]``: segment ``i`` is ``sum_j c[i, j] s^j`` with ``s = (t - t_i)/T_i``.
    """
    P = np.asarray(points, dtype=float)
    T = np.asarray(durations, dtype=float)
    M, m = T.shape[0], 2 * n
    F = _falling(m)
    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    rhs = np.zeros((M * m, P.shape[1]))

    def add(r: int, c: int, v: float) -> None:
        rows.append(r)
        cols.append(c)
        vals.append(v)

    r = 0
    for i in range(M):                       # interpolation
        add(r, i * m, 1.0)
        rhs[r] = P[i]
        for j in range(m):
            add(r + 1, i * m + j, 1.0)
        rhs[r + 1] = P[i + 1]
        r += 2
    for k in range(1, n):                    # rest at both ends
        add(r, k, 1.0)
        for j in range(k, m):
            add(r + 1, (M - 1) * m + j, F[k, j] / math.factorial(k))
        r += 2
    for i in range(1, M):                    # continuity at the interior knots
        Ta, Tb = T[i - 1], T[i]
        Tr = min(Ta, Tb)
        for k in range(1, m - 1):
            for j in range(k, m):
                add(r, (i - 1) * m + j, F[k, j] / math.factorial(k) * (Tr / Ta) ** k)
            add(r, i * m + k, -((Tr / Tb) ** k))
            r += 1
    assert r == M * m
    A = csc_matrix((vals, (rows, cols)), shape=(M * m, M * m))
    return splu(A).solve(rhs).reshape(M, m, P.shape[1])


class PolynomialTrajectory(Trajectory):
    """The minimum-jerk or minimum-snap trajectory through waypoints with given durations.

    Before ``start`` the trajectory holds the first waypoint, after the last
    segment the last one (derivatives 0 outside: the ends are at rest, so
    the velocity and acceleration, and for the snap the jerk, are continuous
    there too; the highest derivatives jump at the ends).

    Parameters
    ----------
    points : array_like, shape (M + 1, 3) or (M + 1, 4)
        Waypoints ``x, y, z`` (m) and optionally ``psi`` (rad); consecutive
        positions distinct.
    durations : array_like, shape (M,)
        Segment durations, s, positive.
    method : {"min-snap", "min-jerk"}
        Degree 7 (continuous up to the 6th derivative) or 5 (up to the snap).
    start : float
        Time the first segment begins, s.

    Attributes
    ----------
    knots : numpy.ndarray, shape (M + 1,)
        The times of the waypoints, s.
    coefficients : numpy.ndarray, shape (M, 2 n, D)
        Per segment, the power-series coefficients in normalised time ``s``.
    """

    def __init__(self, points: Any, durations: Any, method: str = "min-snap",
                 start: float = 0.0) -> None:
        if method not in METHODS:
            raise ValueError(f"method = {method!r}: one of {list(METHODS)}")
        self.points = _points(points)
        self.durations = np.asarray(durations, dtype=float).ravel()
        if self.durations.shape != (self.points.shape[0] - 1,) or not np.all(
                np.isfinite(self.durations) & (self.durations > 0)):
            raise ValueError("durations: one positive finite duration per segment")
        self.method = method
        self.n = METHODS[method]
        self.start = float(start)
        self.knots = self.start + np.concatenate([[0.0], np.cumsum(self.durations)])
        self.coefficients = solve_coefficients(self.points, self.durations, self.n)
        self._F = _falling(2 * self.n)
        self.channels = ("x", "y", "z", "psi")[: self.points.shape[1]]

    def __repr__(self) -> str:
        return (f"PolynomialTrajectory({self.points.shape[0]} waypoints, method={self.method!r}, "
                f"start={self.start:g} s, end={self.end:g} s)")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PolynomialTrajectory):
            return NotImplemented
        return (self.method == other.method and self.start == other.start
                and np.array_equal(self.points, other.points)
                and np.array_equal(self.durations, other.durations))

    __hash__ = None  # type: ignore[assignment]

    @property
    def end(self) -> float:
        """Time the last waypoint is reached, s."""
        return float(self.knots[-1])

    def evaluate(self, t: np.ndarray | float, order: int = 0) -> np.ndarray:
        """The ``order``-th derivative at ``t`` (see :meth:`Trajectory.evaluate`), shape (n, 4)."""
        k = check_order(order)
        t = as_times(t)
        out = np.zeros((t.shape[0], 4))
        for i in range(0, t.shape[0], _CHUNK):     # bounded temporaries for long runs
            out[i:i + _CHUNK] = self._evaluate(t[i:i + _CHUNK], k)
        return out

    def _evaluate(self, t: np.ndarray, k: int) -> np.ndarray:
        M, m, D = self.coefficients.shape
        seg = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, M - 1)
        s = np.clip((t - self.knots[seg]) / self.durations[seg], 0.0, 1.0)
        c = self.coefficients[seg]                  # (n, m, D)
        val = np.zeros((t.shape[0], D))
        for j in range(m - 1, k - 1, -1):           # Horner: elementwise, so bit-reproducible
            val = val * s[:, None] + self._F[k, j] * c[:, j, :]
        val /= self.durations[seg, None] ** k
        if k > 0:
            val[(t < self.knots[0]) | (t > self.knots[-1])] = 0.0
        out = np.zeros((t.shape[0], 4))
        out[:, :D] = val
        return out

    def peak(self, order: int, columns: slice = slice(0, 3)) -> float:
        """Exact maximum over time of the norm of a derivative of some columns.

        Parameters
        ----------
        order : int
            Derivative order, 1 to :data:`~iadrc.trajectory.base.MAX_ORDER`.
        columns : slice
            The columns of the norm; default x, y, z (the 3-D speed for order 1).

        Returns
        -------
        float
            ``max_t |d^order p/dt^order|`` (m/s^order), from the roots of the
            derivative of the squared norm in every segment.
        """
        best = 0.0
        for i, Ti in enumerate(self.durations):
            q = [Polynomial(self.coefficients[i, :, d]).deriv(order)
                 for d in range(self.coefficients.shape[2])[columns]]
            sq = sum((qd * qd for qd in q), Polynomial([0.0]))
            cand = np.concatenate([[0.0, 1.0], np.clip(sq.deriv().roots().real, 0.0, 1.0)])
            best = max(best, math.sqrt(max(float(np.max(sq(cand))), 0.0)) / Ti**order)
        return best


def trapezoid_durations(points: Any, max_speed: float, max_acceleration: float) -> np.ndarray:
    """Rest-to-rest times of a trapezoidal speed profile over each segment, s, shape (M,).

    ``d/v + v/a`` for a segment of length ``d`` (m, 3-D) >= ``v^2/a``, else
    ``2 sqrt(d/a)``; ``v`` the maximum speed (m/s), ``a`` the maximum
    acceleration (m/s^2).
    """
    d = np.linalg.norm(np.diff(_points(points)[:, :3], axis=0), axis=1)
    v, a = float(max_speed), float(max_acceleration)
    return np.where(d >= v * v / a, d / v + v / a, 2.0 * np.sqrt(d / a))


def allocate_durations(points: Any, max_speed: float, max_acceleration: float,
                       method: str = "min-snap") -> np.ndarray:
    """Segment durations for which the trajectory just respects both limits.

    The trapezoidal times (:func:`trapezoid_durations`) scaled by the one
    factor that brings the exact peak speed and acceleration to at most the
    limits, one of them reached (module docstring).

    Parameters
    ----------
    points : array_like, shape (M + 1, 3) or (M + 1, 4)
        Waypoints, m (psi rad).
    max_speed : float
        Bound of the 3-D speed, m/s, positive.
    max_acceleration : float
        Bound of the 3-D acceleration, m/s^2, positive.
    method : {"min-snap", "min-jerk"}

    Returns
    -------
    numpy.ndarray, shape (M,)
        Durations, s.
    """
    if not (max_speed > 0 and max_acceleration > 0):
        raise ValueError("max_speed and max_acceleration: positive")
    T0 = trapezoid_durations(points, max_speed, max_acceleration)
    tr = PolynomialTrajectory(points, T0, method)
    scale = max(tr.peak(1) / max_speed, math.sqrt(tr.peak(2) / max_acceleration))
    return T0 * scale * (1.0 + _MARGIN)


def waypoint_trajectory(points: Any, max_speed: float, max_acceleration: float,
                        method: str = "min-snap", start: float = 0.0) -> PolynomialTrajectory:
    """The trajectory through ``points`` with durations from the limits.

    Parameters
    ----------
    points : array_like, shape (M + 1, 3) or (M + 1, 4)
        Waypoints ``x, y, z`` (m) and optionally ``psi`` (rad).
    max_speed, max_acceleration : float
        Limits of the 3-D speed (m/s) and acceleration (m/s^2), respected
        everywhere (to rounding; :func:`allocate_durations`).
    method : {"min-snap", "min-jerk"}
    start : float
        Time the vehicle leaves the first waypoint, s.

    Returns
    -------
    PolynomialTrajectory
    """
    T = allocate_durations(points, max_speed, max_acceleration, method)
    return PolynomialTrajectory(points, T, method, start)
