"""A one-line progress bar for the tuner, on stderr.

On a terminal the line is redrawn in place (``\\r``); otherwise (a log file,
CI) one line is printed every ~10 % of the run and at its end.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

__all__ = ["ProgressBar", "format_seconds"]


def format_seconds(s: float) -> str:
    """``h:mm:ss`` or ``m:ss``; ``?`` when unknown."""
    if not s == s or s < 0 or s == float("inf"):  # NaN, negative, inf
        return "?"
    s = int(round(s))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


class ProgressBar:
    """Generation counter, best OPI so far, evaluations per second and time left.

    Parameters
    ----------
    total : int
        Generations of the run.
    start : int
        Generations already done (a resumed run).
    label : str
        Prefix, e.g. ``"tune iadrc"``.
    stream : text stream, optional
        Default ``sys.stderr``.
    enabled : bool
        False draws nothing.
    width : int
        Characters of the bar itself.
    """

    def __init__(self, total: int, start: int = 0, label: str = "tune",
                 stream: TextIO | None = None, enabled: bool = True, width: int = 24) -> None:
        self.total = max(int(total), 1)
        self.start = int(start)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.width = width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._t0 = time.perf_counter()
        self._evals = 0
        self._last_decile = -1
        self._drawn = False

    def update(self, generation: int, best: float, evals: int) -> str:
        """Record that ``generation`` is done after ``evals`` more candidate evaluations.

        Returns the line (drawn when enabled).
        """
        self._evals += int(evals)
        elapsed = time.perf_counter() - self._t0
        done = generation - self.start
        rate = self._evals / elapsed if elapsed > 0 else float("nan")
        left = (self.total - generation) * elapsed / done if done > 0 else float("nan")
        frac = min(max(generation / self.total, 0.0), 1.0)
        fill = int(round(frac * self.width))
        bar = "#" * fill + "-" * (self.width - fill)
        best_s = f"{best:.4g}" if best == best else "-"
        line = (f"{self.label} [{bar}] gen {generation}/{self.total} | best OPI {best_s} | "
                f"{rate:.0f} eval/s | left {format_seconds(left)}")
        if self.enabled:
            if self.tty:
                self.stream.write("\r" + line + "\x1b[K")
                self._drawn = True
            else:
                decile = int(frac * 10)
                if decile != self._last_decile or generation >= self.total:
                    self.stream.write(line + "\n")
                    self._last_decile = decile
            self.stream.flush()
        return line

    def close(self) -> None:
        """End the redrawn line (a newline on a terminal)."""
        if self.enabled and self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
