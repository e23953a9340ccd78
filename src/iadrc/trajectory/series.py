"""A user's own time series from a CSV file, interpolated by a C2 cubic spline.

File format
-----------
UTF-8 text, comma-separated, one header line naming the columns ``t, x, y, z``
and optionally ``psi`` (any order, each once), then one row per sample::

    t,x,y,z,psi
    0.0,0.0,0.0,1.0,0.0
    0.5,0.1,0.0,1.0,2.0

``t`` in s (strictly increasing, at least 2 rows), ``x, y`` in m, ``z`` the
altitude in m (positive up), ``psi`` in **degrees** (the unit of every angle
in a scenario file). Blank lines and lines starting with ``#`` are skipped.

Interpolation: :class:`scipy.interpolate.CubicSpline` with its default
``not-a-knot`` ends (the cubic closest to the data; two rows give a
straight line, three a parabola): position, velocity and acceleration are
continuous, the jerk is piecewise constant and the snap 0. Outside the
samples' span the first or last sample is held (derivatives 0), so a series
that does not start and end at rest has a velocity step there.
"""

from __future__ import annotations

import csv
import hashlib
import math
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import ConfigError, config_error
from ..vocab import TRAJECTORY_CHANNELS
from .base import Trajectory, as_times, check_order

__all__ = ["SampledTrajectory", "read_csv", "CSV_COLUMNS"]

#: The columns of a trajectory file: the time, then the channels (``psi`` optional).
CSV_COLUMNS = ("t", *TRAJECTORY_CHANNELS)
_REQUIRED = CSV_COLUMNS[:4]


class SampledTrajectory(Trajectory):
    """A trajectory through samples, by a not-a-knot cubic spline (module docstring).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times, s, strictly increasing, n >= 2.
    values : array_like, shape (n, 3) or (n, 4)
        ``x, y, z`` (m) and optionally ``psi`` (rad) at the samples.
    source : str
        Where the samples came from (a file name), for display.
    """

    def __init__(self, t: np.ndarray, values: np.ndarray, source: str = "") -> None:
        self.t = np.asarray(t, dtype=float).ravel()
        self.values = np.asarray(values, dtype=float)
        if (self.t.shape[0] < 2 or self.values.ndim != 2
                or self.values.shape != (self.t.shape[0], self.values.shape[1])
                or self.values.shape[1] not in (3, 4)):
            raise ValueError("t of shape (n,), n >= 2, and values of shape (n, 3) or (n, 4)")
        if not (np.all(np.isfinite(self.t)) and np.all(np.isfinite(self.values))
                and np.all(np.diff(self.t) > 0)):
            raise ValueError("finite samples at strictly increasing times")
        self.source = source
        self.channels = TRAJECTORY_CHANNELS[: self.values.shape[1]]
        self._spline = CubicSpline(self.t, self.values, axis=0)
        self._digest = hashlib.sha256(self.t.tobytes() + self.values.tobytes()).hexdigest()

    def __repr__(self) -> str:
        # by content, not by path: a scenario's digest is made of its repr
        return (f"SampledTrajectory({self.t.shape[0]} samples from {self.t[0]:g} s to "
                f"{self.t[-1]:g} s, sha256={self._digest[:16]})")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SampledTrajectory):
            return NotImplemented
        return self._digest == other._digest and self.values.shape == other.values.shape

    __hash__ = None  # type: ignore[assignment]

    @property
    def end(self) -> float:
        """Time of the last sample, s."""
        return float(self.t[-1])

    def evaluate(self, t: np.ndarray | float, order: int = 0) -> np.ndarray:
        """The ``order``-th derivative at ``t`` (see :meth:`Trajectory.evaluate`), shape (n, 4)."""
        k = check_order(order)
        t = as_times(t)
        D = self.values.shape[1]
        out = np.zeros((t.shape[0], 4))
        if k > 3:
            return out
        out[:, :D] = self._spline(np.clip(t, self.t[0], self.t[-1]), k)
        if k > 0:
            out[(t < self.t[0]) | (t > self.t[-1])] = 0.0
        return out


def _header(name: str, row: list[str]) -> list[str]:
    cols = [c.strip() for c in row]
    for j, c in enumerate(cols):
        if c not in CSV_COLUMNS:
            raise config_error(f"{name}: row 1 (the header), column {j + 1}", c,
                               f"a column name among {list(CSV_COLUMNS)}")
        if c in cols[:j]:
            raise config_error(f"{name}: row 1 (the header), column {j + 1}", c,
                               "a column named once")
    missing = [c for c in _REQUIRED if c not in cols]
    if missing:
        raise config_error(f"{name}: row 1 (the header)", ",".join(cols),
                           f"a header naming the columns t, x, y, z[, psi] (missing: "
                           f"{', '.join(missing)})")
    return cols


def read_csv(path: str | Path) -> SampledTrajectory:
    """Read a trajectory CSV file (module docstring for the format).

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    SampledTrajectory
        ``psi`` converted to rad.

    Raises
    ------
    ConfigError
        Naming the file, the row (1 is the header; the line of the file) and
        the column: no header, an unknown or missing column, a row of the wrong
        length, a value that is not a finite number, times not strictly
        increasing, fewer than 2 rows, bytes that are not UTF-8. A missing or
        unreadable file names the file.
    """
    p = Path(path)
    name = p.name
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise config_error("file", str(p), f"a UTF-8 text file (byte {exc.start} is not "
                           "UTF-8)") from None
    except OSError as exc:
        raise config_error("file", str(p), f"a readable CSV file ({exc.strerror})") from None
    rows = [(i + 1, r) for i, r in enumerate(csv.reader(text.splitlines()))
            if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not rows:
        raise config_error(f"{name}: row 1 (the header)", "", "a header t,x,y,z[,psi]")
    cols = _header(name, rows[0][1])
    data = np.empty((len(rows) - 1, len(cols)))
    for i, (line, r) in enumerate(rows[1:]):
        if len(r) != len(cols):
            raise config_error(f"{name}: row {line}", ",".join(r),
                               f"{len(cols)} comma-separated values ({','.join(cols)})")
        for j, c in enumerate(r):
            data[i, j] = _number(f"{name}: row {line}, column {cols[j]}", c)
    if data.shape[0] < 2:
        raise config_error(f"{name}: rows", data.shape[0], "at least 2 samples below the header")
    t = data[:, cols.index("t")]
    for i in range(1, t.shape[0]):
        if not t[i] > t[i - 1]:
            raise config_error(f"{name}: row {rows[i + 1][0]}, column t", float(t[i]),
                               f"a time after the previous row's {t[i - 1]:g} s (strictly "
                               "increasing)")
    chans = [c for c in TRAJECTORY_CHANNELS if c in cols]
    values = np.stack([data[:, cols.index(c)] for c in chans], axis=1)
    if "psi" in chans:
        values[:, 3] = np.radians(values[:, 3])
    try:
        return SampledTrajectory(t, values, source=str(p))
    except ValueError as exc:  # pragma: no cover - every case is checked above
        raise ConfigError(f"{name}: {exc}") from None


def _number(where: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise config_error(where, text.strip(), "a finite number") from None
    if not math.isfinite(v):
        raise config_error(where, text.strip(), "a finite number")
    return v
