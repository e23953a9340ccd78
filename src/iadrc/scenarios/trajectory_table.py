"""The ``[trajectory]`` table of a scenario: parsed into an :mod:`iadrc.trajectory` object.

Keys per ``type`` (units: m, s, m/s, m/s^2; ``psi`` in degrees as everywhere
in a scenario file)::

    type = "waypoints"          # minimum-jerk / minimum-snap polynomials
    points = [[0, 0, 1], [2, 0, 1.5], [2, 2, 1]]   # >= 2 rows of x, y, z[, psi]
    max_speed = 2.0             # m/s, bound of the 3-D speed
    max_acceleration = 3.0      # m/s^2, bound of the 3-D acceleration
    method = "min-snap"         # or "min-jerk" (default "min-snap")
    start = 0.0                 # s, when the vehicle leaves the first point

    type = "circle"             # or "helix" (plus climb_rate, m/s)
    radius = 2.0
    period = 20.0               # s per lap; or peak_speed = 1.0 (m/s), not both
    height = 1.0                # altitude, m
    centre = [0.0, 0.0]         # optional, m
    psi = 0.0                   # optional constant heading, deg
    start = 0.0                 # optional, s
    ramp_time = 0.0             # optional, s: speed ramp from rest

    type = "figure-eight"       # lemniscate of Gerono, half-length size (m)
    size = 3.0                  # and the keys of the circle but radius

    type = "csv"
    file = "path.csv"           # columns t,x,y,z[,psi]; relative to the scenario file

The trajectory defines x, y, z, and psi when the waypoints have a 4th column,
the shape a ``psi`` key or the CSV file a ``psi`` column. Every position of
it (waypoints, a shape's extent over the run, a CSV file's samples) lies
within +-:data:`~iadrc.defaults.MAX_COORDINATE` (10 km) of the origin on
each axis.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import validate
from ..defaults import MAX_COORDINATE, TIME_TOL
from ..errors import ConfigError, config_error
from ..trajectory import (
    METHODS,
    Circle,
    FigureEight,
    Helix,
    PolynomialTrajectory,
    Trajectory,
    read_csv,
    waypoint_trajectory,
)

__all__ = ["parse_trajectory", "TRAJECTORY_TYPES", "MAX_WAYPOINTS", "MAX_COORDINATE"]

_SHAPE_OPT = ("period", "peak_speed", "centre", "psi", "start", "ramp_time")

#: required and optional keys (beside ``type``) of each trajectory type
TRAJECTORY_TYPES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "waypoints": (("points", "max_speed", "max_acceleration"), ("method", "start")),
    "circle": (("radius", "height"), _SHAPE_OPT),
    "helix": (("radius", "height", "climb_rate"), _SHAPE_OPT),
    "figure-eight": (("size", "height"), _SHAPE_OPT),
    "csv": (("file",), ()),
}

#: the most waypoints a trajectory may have (the solve takes about 1 ms per waypoint)
MAX_WAYPOINTS = 10000
#: consecutive waypoints are at least this far apart, m
MIN_SPACING = 1.0e-3
#: the longest period of a closed shape, s
MAX_PERIOD = 1.0e7


def parse_trajectory(where: str, spec: Any, duration: float, base_dir: Path) -> Trajectory:
    """Validate a ``[trajectory]`` table into a trajectory (SI units, psi in rad).

    Parameters
    ----------
    where : str
        Key path of the table (``"trajectory"``, ``"case[1].trajectory"``).
    spec : object
        The table as read from TOML.
    duration : float
        The run, s (times must lie in it).
    base_dir : Path
        Folder a relative CSV ``file`` is read from (the scenario file's).

    Returns
    -------
    Trajectory

    Raises
    ------
    ConfigError
        Naming the key path (and for a CSV file its row and column).
    """
    if not isinstance(spec, dict):
        raise config_error(where, spec, f"a table with a type among {list(TRAJECTORY_TYPES)}")
    kind = spec.get("type")
    if not isinstance(kind, str) or kind not in TRAJECTORY_TYPES:
        raise config_error(f"{where}.type", kind,
                           f"a trajectory type among {list(TRAJECTORY_TYPES)}")
    req, opt = TRAJECTORY_TYPES[kind]
    validate.table(where, spec, ("type", *req, *opt), req)
    try:
        if kind == "waypoints":
            traj = _waypoints(where, spec, duration)
            if traj.end > duration + TIME_TOL:
                raise config_error(
                    f"{where}.points", f"{len(spec['points'])} waypoints ending at "
                    f"{traj.end:.6g} s", f"a path that ends within the run ({duration:g} s): "
                    "raise max_speed or max_acceleration, space the waypoints more evenly "
                    "(the segment times are scaled together), or lengthen the run")
            return traj
        if kind == "csv":
            return _csv(where, spec["file"], base_dir)
        return _shape(where, kind, spec, duration)
    except (ValueError, OverflowError, ZeroDivisionError, np.linalg.LinAlgError) as exc:
        if isinstance(exc, ConfigError):
            raise
        # numbers that pass each key's check but not together (e.g. extreme magnitudes)
        raise config_error(where, {k: v for k, v in spec.items() if k != "points"},
                           f"values the trajectory can be built from ({exc})") from None


def _waypoints(where: str, spec: dict[str, Any], duration: float) -> PolynomialTrajectory:
    pts = spec["points"]
    if not isinstance(pts, list) or len(pts) < 2:
        raise config_error(f"{where}.points", pts,
                           "a list of at least 2 waypoints [x, y, z] or [x, y, z, psi]")
    if len(pts) > MAX_WAYPOINTS:
        raise config_error(f"{where}.points", f"{len(pts)} waypoints",
                           f"at most {MAX_WAYPOINTS} waypoints")
    width = len(pts[0]) if isinstance(pts[0], list) else 0
    rows: list[list[float]] = []
    for i, p in enumerate(pts):
        w = f"{where}.points[{i}]"
        if not isinstance(p, list) or len(p) not in (3, 4) or len(p) != (width or len(p)):
            raise config_error(w, p, f"a waypoint [x, y, z] (m) or [x, y, z, psi] (m, deg), "
                               f"with as many entries as points[0] ({width or 3})")
        row = [validate.real(f"{w}[{j}]", v) for j, v in enumerate(p)]
        if any(abs(v) > MAX_COORDINATE for v in row[:3]):
            raise config_error(w, p, f"coordinates within +-{MAX_COORDINATE:g} m")
        if rows and math.dist(row[:3], rows[-1][:3]) < MIN_SPACING:
            raise config_error(w, p, f"a position at least {MIN_SPACING:g} m from "
                               f"points[{i - 1}]'s (a waypoint may not repeat the previous one)")
        rows.append(row)
    for r in rows:
        if len(r) == 4:
            r[3] = math.radians(r[3])
    vmax = validate.positive(f"{where}.max_speed", spec["max_speed"],
                             "a positive finite speed in m/s")
    amax = validate.positive(f"{where}.max_acceleration", spec["max_acceleration"],
                             "a positive finite acceleration in m/s^2")
    method = spec.get("method", "min-snap")
    if not isinstance(method, str) or method not in METHODS:
        raise config_error(f"{where}.method", method, f"one of {list(METHODS)}")
    start = validate.time_in(f"{where}.start", spec.get("start", 0.0), duration, TIME_TOL)
    return waypoint_trajectory(rows, vmax, amax, method, start)


def _shape(where: str, kind: str, spec: dict[str, Any], duration: float) -> Trajectory:
    height = validate.real(f"{where}.height", spec["height"], "an altitude in m")
    centre = spec.get("centre", [0.0, 0.0])
    if not isinstance(centre, list) or len(centre) != 2:
        raise config_error(f"{where}.centre", centre, "a pair [x, y] in m")
    cx, cy = (validate.real(f"{where}.centre[{j}]", v) for j, v in enumerate(centre))
    psi = spec.get("psi")
    psi_rad = None if psi is None else math.radians(validate.real(f"{where}.psi", psi,
                                                                  "a heading in degrees"))
    start = validate.time_in(f"{where}.start", spec.get("start", 0.0), duration, TIME_TOL)
    ramp = validate.nonnegative(f"{where}.ramp_time", spec.get("ramp_time", 0.0),
                                "a duration >= 0 in s")
    if ramp > duration:
        raise config_error(f"{where}.ramp_time", ramp, f"at most the run ({duration:g} s)")
    size_key = "size" if kind == "figure-eight" else "radius"
    size = validate.positive(f"{where}.{size_key}", spec[size_key], "a positive length in m")
    climb = 0.0
    if kind == "helix":
        climb = validate.real(f"{where}.climb_rate", spec["climb_rate"],
                              "a climb rate in m/s (negative descends)")
    _check_extent(where, kind, spec, (cx, cy, height), size, climb, duration - start)
    period = _period(where, spec, kind, size, climb)
    if not (math.isfinite(period) and period <= MAX_PERIOD):
        key = "period" if "period" in spec else "peak_speed"
        raise config_error(f"{where}.{key}", spec[key],
                           f"a value giving a period of at most {MAX_PERIOD:g} s (got {period:g})")
    if kind == "helix":
        return Helix(size, period, climb, centre=(cx, cy), height=height, psi=psi_rad,
                     start=start, ramp_time=ramp)
    cls = FigureEight if kind == "figure-eight" else Circle
    return cls(size, period, centre=(cx, cy), height=height, psi=psi_rad, start=start,
               ramp_time=ramp)


def _check_extent(where: str, kind: str, spec: dict[str, Any],
                  centre: tuple[float, float, float], size: float, climb: float,
                  flight: float) -> None:
    """Refuse a shape that leaves +-MAX_COORDINATE on an axis during the run.

    ``centre``: ``cx, cy, height`` (m); ``size``: the radius or the half-length
    (m); ``flight``: the time it moves, s (a helix climbs all of it).
    """
    cx, cy, height = centre
    size_key = "size" if kind == "figure-eight" else "radius"
    half = (size, size / 2 if kind == "figure-eight" else size)
    allowed = f"a shape within +-{MAX_COORDINATE:g} m of the origin on each axis"
    given = spec.get("centre", [cx, cy])
    for key, raw, value in (("centre[0]", given[0], cx), ("centre[1]", given[1], cy),
                            ("height", spec["height"], height)):
        if abs(value) > MAX_COORDINATE:
            raise config_error(f"{where}.{key}", raw, allowed)
    for c, h in zip((cx, cy), half, strict=True):
        if abs(c) + h > MAX_COORDINATE:
            raise config_error(f"{where}.{size_key}", spec[size_key],
                               f"{allowed} (the centre {cx:g}, {cy:g} m plus the "
                               f"{size_key} {size:g} m)")
    top = height + climb * flight
    if abs(top) > MAX_COORDINATE:
        raise config_error(f"{where}.climb_rate", spec.get("climb_rate"),
                           f"{allowed} (height {height:g} m + climb_rate x {flight:g} s of "
                           f"the run = {top:.6g} m)")


def _period(where: str, spec: dict[str, Any], kind: str, size: float, climb: float) -> float:
    """The ``period`` given, or the one of the ``peak_speed`` given (exactly one of them)."""
    if ("period" in spec) == ("peak_speed" in spec):
        raise config_error(f"{where}.period", spec.get("period"),
                           "given, or else peak_speed (m/s), but not both")
    if "period" in spec:
        return validate.positive(f"{where}.period", spec["period"], "a positive period in s")
    v = validate.positive(f"{where}.peak_speed", spec["peak_speed"],
                          "a positive speed in m/s")
    if kind == "figure-eight":
        return FigureEight.period_for(size, v)
    if v <= abs(climb):
        raise config_error(f"{where}.peak_speed", spec["peak_speed"],
                           f"a speed above |climb_rate| = {abs(climb):g} m/s")
    return Circle.period_for(size, v, climb)


def _csv(where: str, file: Any, base_dir: Path) -> Trajectory:
    if not isinstance(file, str) or not file:
        raise config_error(f"{where}.file", file, "the path of a CSV file (a string)")
    path = Path(file)
    if not path.is_absolute():
        path = base_dir / path
    if not path.is_file():
        raise config_error(f"{where}.file", file,
                           f"an existing CSV file (relative to the scenario file; "
                           f"looked for {path})")
    try:
        return read_csv(path)
    except ConfigError as exc:
        raise ConfigError(f"{where}.file: {exc}") from None
