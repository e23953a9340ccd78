"""Work and memory of a simulation, estimated from its inputs before it starts.

A run whose inputs pass validation can still ask for more than a machine has:
an ITD ``R`` of 1e12 makes every control period take 1e10 sub-steps, ``h = 1e-9``
a billion plant sub-steps a second, ``--duration 1e9`` hundreds of GiB of
recorded samples. :func:`check` estimates both from the sizes alone and
refuses, with the estimate and the option that raises the limit, before any
array is allocated or any kernel runs.

The limits are process-wide settings in the spirit of python-control's
``config.defaults``: :data:`LIMITS` holds them, :func:`limits` changes them for
a block (the command line's ``--max-substeps`` and ``--max-memory`` do this),
and every entry point (:func:`iadrc.sim.simulate`, :func:`iadrc.study.run_study`,
the tuner, the stability check) calls :func:`check`. A third limit bounds an
input of unbounded size: the lines of a trajectory CSV file
(``--max-trajectory-rows``), counted before the file is parsed
(:func:`iadrc.trajectory.read_csv`).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass, replace

from .defaults import MAX_MEMORY_GIB, MAX_SUBSTEPS, MAX_TRAJECTORY_ROWS, SUBSTEPS_PER_SECOND
from .errors import ConfigError

__all__ = ["Limits", "LIMITS", "limits", "check", "current"]

_GIB = 2**30


@dataclass(frozen=True)
class Limits:
    """Largest simulation a command starts without being told otherwise.

    Parameters
    ----------
    max_substeps : float
        Integration sub-steps of one call (plant RK4 sub-steps plus the
        controller's inner sub-steps, summed over runs). Default
        :data:`iadrc.defaults.MAX_SUBSTEPS`.
    max_memory_gib : float
        Memory of the arrays a call allocates (recorded series, references), GiB.
    max_trajectory_rows : float
        Lines of a trajectory CSV file, counted before it is parsed. Default
        :data:`iadrc.defaults.MAX_TRAJECTORY_ROWS`.
    """

    max_substeps: float = MAX_SUBSTEPS
    max_memory_gib: float = MAX_MEMORY_GIB
    max_trajectory_rows: float = MAX_TRAJECTORY_ROWS

    def __post_init__(self) -> None:
        for name in ("max_substeps", "max_memory_gib", "max_trajectory_rows"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0 or math.isnan(v):
                raise ConfigError(f"{name} = {v!r} is invalid: a positive number (inf allowed)")


#: The limits in force (replace them with :func:`limits`).
LIMITS: list[Limits] = [Limits()]


def current() -> Limits:
    """The limits in force."""
    return LIMITS[-1]


@contextlib.contextmanager
def limits(max_substeps: float | None = None, max_memory_gib: float | None = None,
           max_trajectory_rows: float | None = None) -> Iterator[Limits]:
    """Change the limits for the duration of a ``with`` block.

    Parameters
    ----------
    max_substeps : float, optional
        New sub-step limit (None: unchanged).
    max_memory_gib : float, optional
        New memory limit, GiB (None: unchanged).
    max_trajectory_rows : float, optional
        New limit of the lines of a trajectory CSV file (None: unchanged).

    Yields
    ------
    Limits
        The limits in force inside the block.
    """
    changes = {k: v for k, v in (("max_substeps", max_substeps),
                                 ("max_memory_gib", max_memory_gib),
                                 ("max_trajectory_rows", max_trajectory_rows))
               if v is not None}
    new = replace(current(), **changes)
    LIMITS.append(new)
    try:
        yield new
    finally:
        LIMITS.pop()


def _duration_text(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.0f} h"
    return f"{seconds / 86400:.3g} days"


def check(what: str, *, substeps: float = 0.0, memory_bytes: float = 0.0,
          memory_hint: str = "shorten it, record less (record=False or record_every=N; "
                             "--record-every N)") -> None:
    """Refuse a simulation whose estimated work or memory is above the limits.

    Parameters
    ----------
    what : str
        What is being estimated, for the message (``"simulation of 4 runs of 50 s"``).
    substeps : float
        Estimated integration sub-steps.
    memory_bytes : float
        Estimated bytes of the arrays it allocates.
    memory_hint : str
        How to make it smaller, for the message.

    Raises
    ------
    ConfigError
        Naming the estimate, the limit and the option that raises it.
    """
    lim = current()
    if not substeps <= lim.max_substeps:
        eta = _duration_text(substeps / SUBSTEPS_PER_SECOND)
        raise ConfigError(
            f"{what} needs about {substeps:.3g} integration sub-steps (roughly {eta} on a "
            f"2-core machine), above the limit of {lim.max_substeps:.3g}: check T, h, the "
            "duration and the controller's ITD R, or raise the limit with --max-substeps "
            "(iadrc.budget.limits(max_substeps=...) from Python) if you mean it"
        )
    gib = memory_bytes / _GIB
    if not gib <= lim.max_memory_gib:
        raise ConfigError(
            f"{what} needs about {gib:.3g} GiB of memory, above the limit of "
            f"{lim.max_memory_gib:g} GiB: {memory_hint}, or raise the limit with --max-memory GIB "
            "(iadrc.budget.limits(max_memory_gib=...) from Python) if you mean it"
        )
