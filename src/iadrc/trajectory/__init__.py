"""Reference trajectories: waypoints joined by smooth polynomials, closed-form shapes, CSV data.

Every trajectory is a :class:`~iadrc.trajectory.base.Trajectory`: its
``evaluate(t, order)`` gives the position ``x, y, z`` (m, ``z`` the altitude)
and heading ``psi`` (rad), or one of their time derivatives up to the snap,
as an array of shape ``(len(t), 4)``.

* :mod:`~iadrc.trajectory.polynomial`: minimum-jerk and minimum-snap
  piecewise polynomials through waypoints, segment times from a maximum speed
  and acceleration;
* :mod:`~iadrc.trajectory.shapes`: circle, helix, figure-eight (Gerono);
* :mod:`~iadrc.trajectory.series`: a user's time series from a CSV file.

A scenario's ``[trajectory]`` table (:mod:`iadrc.scenarios.schema`) builds
one of these for the channels x, y, z (and psi).
"""

from __future__ import annotations

from .base import MAX_ORDER, ORDER_NAMES, Trajectory
from .polynomial import (
    METHODS,
    PolynomialTrajectory,
    allocate_durations,
    trapezoid_durations,
    waypoint_trajectory,
)
from .series import CSV_COLUMNS, SampledTrajectory, read_csv
from .shapes import Circle, FigureEight, Helix

__all__ = [
    "MAX_ORDER",
    "ORDER_NAMES",
    "Trajectory",
    "METHODS",
    "PolynomialTrajectory",
    "allocate_durations",
    "trapezoid_durations",
    "waypoint_trajectory",
    "CSV_COLUMNS",
    "SampledTrajectory",
    "read_csv",
    "Circle",
    "FigureEight",
    "Helix",
]
