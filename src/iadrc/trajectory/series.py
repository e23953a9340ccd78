"""A user's own time series from a CSV file, interpolated by a C2 cubic spline.

File format
-----------
UTF-8 text, comma-separated, one header line naming the columns ``t, x, y, z``
and optionally ``psi`` (any order, each once), then one row per sample::

    t,x,y,z,psi
    0.0,0.0,0.0,1.0,0.0
    0.5,0.1,0.0,1.0,2.0

``t`` in s (strictly increasing, at least 2 rows), ``x, y`` in m, ``z`` the
altitude in m (positive up), each within +-:data:`~iadrc.defaults.MAX_COORDINATE`
(10 km) of the origin, ``psi`` in **degrees** (the unit of every angle in a
scenario file). Blank lines and lines starting with ``#`` are skipped; a UTF-8
byte-order mark at the start is ignored. At most
:data:`~iadrc.defaults.MAX_TRAJECTORY_ROWS` lines (``--max-trajectory-rows``)
of at most :data:`MAX_LINE_CHARS` characters.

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
import io
import math
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO, TextIO

import numpy as np
from scipy.interpolate import CubicSpline

from .. import budget
from ..defaults import MAX_COORDINATE
from ..errors import ConfigError, config_error
from ..vocab import TRAJECTORY_CHANNELS
from .base import Trajectory, as_times, check_order

__all__ = ["SampledTrajectory", "read_csv", "count_lines", "CSV_COLUMNS", "MAX_LINE_CHARS",
           "BYTES_PER_ROW"]

#: The columns of a trajectory file: the time, then the channels (``psi`` optional).
CSV_COLUMNS = ("t", *TRAJECTORY_CHANNELS)
_REQUIRED = CSV_COLUMNS[:4]
#: The longest line of a trajectory file, characters (a row of 5 numbers needs ~130).
MAX_LINE_CHARS = 4096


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


#: Bytes read at a time while the lines of a trajectory file are counted.
_BLOCK = 1 << 20
#: Memory of one line of a trajectory file once parsed, bytes: the samples (5 float64
#: and the line number) and the spline's coefficients and work arrays (4 x 4 float64 and
#: about as much again while they are solved), for :func:`iadrc.budget.check`.
BYTES_PER_ROW = 320


def count_lines(f: BinaryIO, stop: float = math.inf, max_bytes: float = math.inf,
                keep: bool = False) -> tuple[int, int, bytes | None]:
    """Count the lines of a binary stream in blocks (LF, CRLF or CR ends), from where it is.

    Parameters
    ----------
    f : binary file object
        Read to its end, or until more than ``stop`` lines or ``max_bytes``
        bytes are seen (so at most one block beyond either).
    stop : float
        Stop once more than this many lines are seen.
    max_bytes : float
        Stop once more than this many bytes are read.
    keep : bool
        Return the bytes read as well (for a stream that cannot be read twice).

    Returns
    -------
    n : int
        The lines (a last line without its end counts; an empty stream has 0),
        or the count when it stopped.
    size : int
        The bytes read.
    data : bytes or None
        The bytes read (``keep``), else None.
    """
    n = size = 0
    kept: list[bytes] = []
    last = b""
    while block := f.read(_BLOCK):
        n += block.count(b"\n") + block.count(b"\r") - block.count(b"\r\n")
        if last == b"\r" and block[:1] == b"\n":
            n -= 1  # a CRLF split between two blocks
        last = block[-1:]
        size += len(block)
        if keep:
            kept.append(block)
        if n > stop or size > max_bytes:
            break
    else:
        n += last not in (b"", b"\n", b"\r")
    return n, size, b"".join(kept) if keep else None


def read_csv(path: str | Path) -> SampledTrajectory:
    """Read a trajectory CSV file (module docstring for the format).

    The file's lines are counted first, in blocks (one held at a time): a
    file of more lines than the limit
    (:attr:`iadrc.budget.Limits.max_trajectory_rows`, ``--max-trajectory-rows``)
    or whose samples would need more memory than
    :attr:`iadrc.budget.Limits.max_memory_gib` is refused before anything is
    parsed, having read at most one block past the limit; the rest is read
    line by line into an array of that size. A stream that cannot be read
    twice (a pipe) is held in memory while it is counted, up to the limit.

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    SampledTrajectory
        ``psi`` converted to radians.

    Raises
    ------
    ConfigError
        Naming the file, the row (1 is the header; the line of the file) and
        the column: more lines than the limit, a line longer than
        :data:`MAX_LINE_CHARS`, no header, an unknown or missing column, a row
        of the wrong length, a value that is not a finite number, a position
        beyond :data:`iadrc.defaults.MAX_COORDINATE`, times not strictly
        increasing, fewer than 2 rows, a line that is not UTF-8. A missing or
        unreadable file names the file.
    """
    p = Path(path)
    name = p.name
    limits = budget.current()
    lim = limits.max_trajectory_rows
    raise_it = ("use fewer samples, or raise the limit with --max-trajectory-rows N "
                "(iadrc.budget.limits(max_trajectory_rows=...) from Python)")
    try:
        with p.open("rb") as raw:
            regular = stat.S_ISREG(os.fstat(raw.fileno()).st_mode)
            # no file within the limit is larger; a pipe is also held in memory
            cap = lim * (MAX_LINE_CHARS + 2)
            if not regular:
                cap = min(cap, limits.max_memory_gib * 2**30)
            n_lines, size, data = count_lines(raw, lim, cap, keep=not regular)
            if n_lines > lim:
                raise config_error(f"{name}: rows", f"more than {lim:,.0f} lines",
                                   f"a trajectory file of at most {lim:,.0f} lines: {raise_it}")
            if size > cap:
                why = (f"{lim:,.0f} lines of at most {MAX_LINE_CHARS} characters" if regular
                       else "a stream read once is held in memory: see also --max-memory")
                raise config_error(f"{name}: size", f"more than {cap:,.0f} bytes",
                                   f"a trajectory file of at most {cap:,.0f} bytes ({why}): "
                                   f"{raise_it}")
            budget.check(f"trajectory file {name} of {n_lines:,} lines",
                         memory_bytes=n_lines * BYTES_PER_ROW, memory_hint="use fewer samples")
            if regular:
                raw.seek(0)
                src: BinaryIO = raw
            else:
                src = io.BytesIO(data or b"")
            # undecodable bytes become lone surrogates, refused with their line by _lines
            text = io.TextIOWrapper(src, encoding="utf-8-sig", errors="surrogateescape",
                                    newline="")
            try:
                return _parse(p, text, n_lines)
            finally:
                text.detach()
    except OSError as exc:
        raise config_error("file", str(p), f"a readable CSV file ({exc.strerror})") from None


def _lines(p: Path, f: TextIO, at: list[int]) -> Iterator[str]:
    """The lines of ``f``, numbered in ``at[0]``; one too long or not UTF-8 is refused."""
    for line in iter(lambda: f.readline(MAX_LINE_CHARS + 2), ""):
        at[0] += 1
        if len(line.rstrip("\r\n")) > MAX_LINE_CHARS:
            raise config_error(f"{p.name}: row {at[0]}", line[:40] + "...",
                               f"a line of at most {MAX_LINE_CHARS} characters")
        try:
            line.encode("utf-8")
        except UnicodeEncodeError:
            raise config_error("file", str(p), f"a UTF-8 text file (line {at[0]} is not "
                               "UTF-8)") from None
        yield line


def _parse(p: Path, f: TextIO, n_lines: int) -> SampledTrajectory:
    """The samples of the open file ``f`` of at most ``n_lines`` lines (:func:`read_csv`)."""
    name = p.name
    at = [0]
    rows = (r for r in csv.reader(_lines(p, f, at))
            if r and any(c.strip() for c in r) and not r[0].lstrip().startswith("#"))
    try:
        header = next(rows, None)
        if header is None:
            raise config_error(f"{name}: row 1 (the header)", "", "a header t,x,y,z[,psi]")
        cols = _header(name, header)
        bound = [c in ("x", "y", "z") for c in cols]
        data = np.empty((max(n_lines - 1, 0), len(cols)))
        lines = np.empty(data.shape[0], dtype=np.int64)
        n = 0
        for r in rows:
            if len(r) != len(cols):
                raise config_error(f"{name}: row {at[0]}", ",".join(r),
                                   f"{len(cols)} comma-separated values ({','.join(cols)})")
            if n == data.shape[0]:
                raise config_error("file", str(p), "a file that does not grow while it is read")
            for j, c in enumerate(r):
                v = _number(name, at[0], cols[j], c)
                if bound[j] and abs(v) > MAX_COORDINATE:
                    raise config_error(f"{name}: row {at[0]}, column {cols[j]}", c.strip(),
                                       f"a position within +-{MAX_COORDINATE:g} m of the origin")
                data[n, j] = v
            lines[n] = at[0]
            n += 1
    except csv.Error as exc:
        raise config_error(f"{name}: row {at[0]}", "", f"a CSV line ({exc})") from None
    data = data[:n]
    if n < 2:
        raise config_error(f"{name}: rows", n, "at least 2 samples below the header")
    t = data[:, cols.index("t")]
    bad = np.flatnonzero(~(np.diff(t) > 0))
    if bad.size:
        i = int(bad[0]) + 1
        raise config_error(f"{name}: row {lines[i]}, column t", float(t[i]),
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


def _number(name: str, line: int, col: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise config_error(f"{name}: row {line}, column {col}", text.strip(),
                           "a finite number") from None
    if not math.isfinite(v):
        raise config_error(f"{name}: row {line}, column {col}", text.strip(), "a finite number")
    return v
