"""Progress on stderr: a counter (tuner generations, campaign chunks), figures, time left.

On a terminal, :mod:`tqdm` redraws one line in place. Anywhere else (a log
file, CI) tqdm would still write a carriage-return-separated update at every
refresh, which ends up in the log as one long line of redraws; there the bar
is not drawn and a plain line with the same content is printed when the run
enters each new tenth of its generations and at its end.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from collections.abc import Callable
from typing import TextIO

from tqdm import tqdm

__all__ = ["ProgressBar"]

#: One line: label, bar, generation counter, best OPI and eval/s, time left.
_FORMAT = "{desc} |{bar}| {unit} {n_fmt}/{total_fmt} | {stats} | left {remaining}"
#: The same with a fixed-width ASCII bar, for plain lines in logs.
_PLAIN_FORMAT = _FORMAT.replace("{bar}", "{bar:24}")
#: Characters of the plain bar: empty, then full (no fractional digits).
_PLAIN_BAR = "-#"


def _columns(stream: TextIO) -> int:
    """Width of the terminal behind ``stream``, characters (80 when it reports none)."""
    try:
        cols = os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, OSError, ValueError):
        cols = 0
    return cols if cols > 0 else shutil.get_terminal_size().columns


class _Bar(tqdm):
    """tqdm with a ``{stats}`` field (best OPI, eval/s) in its format, and no monitor thread.

    The line fits the terminal's current width, read at every redraw. A pseudo
    terminal without a size (e.g. under ``script`` or some CI runners) reports
    0 x 0, which tqdm reads as -1 rows and then draws nothing; hence the width
    here and fixed rows (they only matter for nested bars).
    """

    monitor_interval = 0  # one update per generation: no miniters to adjust
    stats = "best OPI - | ? eval/s"  # shown until the first generation is done

    @property
    def format_dict(self):
        d = super().format_dict
        d["stats"] = self.stats
        d["ncols"] = _columns(self.fp) - 1  # the last column would wrap on some terminals
        return d


class ProgressBar:
    """Generation counter, best OPI so far, evaluations per second and time left.

    Parameters
    ----------
    total : int
        Generations of the run.
    start : int
        Generations already done (a resumed run): rates and the time left
        count only the generations of this session.
    label : str
        Prefix, e.g. ``"tune iadrc"``.
    stream : text stream, optional
        Default ``sys.stderr``. Redrawn in place (tqdm) when it is a terminal
        (``stream.isatty()``); otherwise plain lines about every 10 % of the
        run and at its end.
    enabled : bool
        False draws nothing.
    clock : callable, optional
        Seconds, monotonic (default :func:`time.perf_counter`); for the plain
        lines' rates and time left.
    unit : str
        The counted unit, shown before the counter (default ``"gen"``).
    """

    def __init__(self, total: int, start: int = 0, label: str = "tune",
                 stream: TextIO | None = None, enabled: bool = True,
                 clock: Callable[[], float] = time.perf_counter, unit: str = "gen") -> None:
        self.total = max(int(total), 1)
        self.start = int(start)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._clock = clock
        self.unit = unit
        self._t0 = clock()
        self._evals = 0
        self._last_decile = -1
        self._bar: _Bar | None = None
        if enabled and self.tty:
            self._bar = _Bar(total=self.total, initial=self.start, desc=label, file=self.stream,
                             bar_format=_FORMAT, ncols=_columns(self.stream) - 1, nrows=20,
                             mininterval=0.1, miniters=1, smoothing=0.0, leave=True, unit=unit)

    def update(self, generation: int, best: float, evals: int, name: str = "OPI") -> str:
        """Record that ``generation`` is done after ``evals`` more candidate evaluations.

        Parameters
        ----------
        generation : int
            Generations completed (counting those of a resumed checkpoint).
        best : float
            Best score so far (``inf`` or NaN: none feasible yet).
        evals : int
            Candidates evaluated in this generation.
        name : str
            What the score is (default ``"OPI"``).

        Returns
        -------
        str
            The progress line, in its plain form (drawn when enabled).
        """
        self._evals += int(evals)
        elapsed = self._clock() - self._t0
        rate = f"{self._evals / elapsed:.0f}" if elapsed > 0 else "?"
        best_s = f"{best:.4g}" if best == best else "-"
        return self._emit(generation, f"best {name} {best_s} | {rate} eval/s", elapsed)

    def advance(self, done: int, stats: str) -> str:
        """Record that ``done`` units are complete, with the figures ``stats`` beside the bar.

        Parameters
        ----------
        done : int
            Units completed (counting those of an earlier, resumed session).
        stats : str
            What to show between the counter and the time left.

        Returns
        -------
        str
            The progress line, in its plain form (drawn when enabled).
        """
        return self._emit(done, stats, self._clock() - self._t0)

    def _emit(self, done: int, stats: str, elapsed: float) -> str:
        line = tqdm.format_meter(done, self.total, elapsed, prefix=self.label,
                                 bar_format=_PLAIN_FORMAT, initial=self.start, ascii=_PLAIN_BAR,
                                 stats=stats, unit=self.unit)  # type: ignore[call-arg]
        if self._bar is not None:
            self._bar.stats = stats
            self._bar.update(done - self._bar.n)  # redraws at most every 0.1 s
        elif self.enabled:
            decile = int(min(max(done / self.total, 0.0), 1.0) * 10)
            if decile != self._last_decile or done >= self.total:
                self.stream.write(line + "\n")
                self.stream.flush()
                self._last_decile = decile
        return line

    def close(self) -> None:
        """End the redrawn line: its final state and a newline on a terminal."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
