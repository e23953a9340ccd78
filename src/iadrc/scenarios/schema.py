"""Study scenarios as data files: references, initial states, schedules, run settings.

A scenario is a TOML file; the packaged ones (the paper's study cases, section
6) live next to this module and are loaded by name, any other file by path.
A scenario has one or more *cases*, run as one batch per controller.

Schema
------
Top level (units: m for ``x, y, z``, **degrees** for ``phi, theta, psi``;
``z`` is the altitude, positive up, as in :data:`iadrc.sim.REF_NAMES`)::

    name = "tracking"            # optional, default the file's stem
    description = "one line"     # required
    paper = "Sec. 6.1, Figs. 4-7"   # optional citation, free text
    duration = 50.0              # s, a multiple of T
    T = 0.01                     # control period, s, a multiple of h
    h = 0.001                    # RK4 sub-step, s
    position_loop = false        # true: x-y outer loop derives the phi, theta references
    channels = ["z", "phi"]      # optional: channels scored in the metrics; default
                                 # z, phi, theta, psi (+ x, y with the position loop)
    requirements = ["always (altitude > 0.3)"]   # optional: flight requirements in signal
                                 # temporal logic, a list or a table of named formulas
                                 # (iadrc.requirements); each run gets each one's robustness

    [initial]                    # initial state of every case, default 0 (hover at rest)
    z = 1.0                      # keys among x, y, z, phi, theta, psi

    [reference]                  # reference of every case, per channel (see signals)
    z = 1.0                      # a channel left out holds its initial value

    [trajectory]                 # optional: x, y, z (and psi) from a trajectory
    type = "waypoints"           # see iadrc.scenarios.trajectory_table
    points = [[0, 0, 1], [2, 0, 1.5]]
    max_speed = 2.0
    max_acceleration = 3.0

    [schedule]                   # events of every case, as iadrc.events.Schedule.from_dict
    disturbance = [{ channel = "tau_wx", start = 10.0, value = 0.5 }]
    param_change = [{ time = 25.0, param = "m", value = 2.0 }]

    [plant]                      # optional: plant parameters (Table A by default)
    [bounds]                     # optional: iadrc.sim.SimBounds fields

    [[case]]                     # at least one
    name = "z"                   # unique within the scenario
    description = "..."          # optional
    reference = { ... }          # per-channel overrides of the top-level [reference]
    initial = { ... }            # per-key overrides of the top-level [initial]
    schedule = { ... }           # events added to the top-level [schedule]
    trajectory = { ... }         # replaces the top-level [trajectory] for this case

Signals (the value of a channel in a ``reference`` table)
---------------------------------------------------------
* a number: a constant;
* ``{type = "constant", value = v}``;
* ``{type = "steps", initial = 0, steps = [[t1, a1], [t2, a2], ...]}``:
  ``initial + sum_i a_i u(t - t_i)``, the form of eq. (29);
* ``{type = "ramp", initial = 0, slope = s, start = 0, end = duration}``:
  ``initial + s clip(t - start, 0, end - start)`` (unit/s);
* ``{type = "sine", offset = 0, amplitude = A, period = P, phase = 0, start = 0}``:
  ``offset + A sin(2 pi (t - start)/P + phase)`` from ``start`` on (``phase`` in
  degrees), held at its ``start`` value before;
* a list of the above: their sum (e.g. a climbing helix is a sine on x and y and
  a ramp on z).

Trajectories (the ``[trajectory]`` table)
-----------------------------------------
Waypoints joined by minimum-jerk or minimum-snap polynomials, a circle, a
helix, a figure-eight or a CSV time series (keys in
:mod:`iadrc.scenarios.trajectory_table`, the curves in :mod:`iadrc.trajectory`).
It gives the references of x, y, z, and of psi when it has a heading; the
other channels keep their ``[reference]`` signals. A channel may not have
both: a ``reference`` signal for a channel the case's trajectory defines is
refused, naming the reference's key. A channel of the trajectory left out of
``[initial]`` starts at the trajectory's value at ``t = 0`` (at rest). A
relative CSV ``file`` is read from the scenario file's folder.

Derivatives
-----------
:meth:`Scenario.reference_derivatives` gives the references of x, y, z, psi
and their time derivatives up to the snap at the control instants, for
analysis (the controllers' feedforwards, ``[position] feedforward`` and
``itd_feedforward``, difference the reference samples they are given,
:mod:`iadrc.control.position`): exact for a trajectory
(:meth:`iadrc.trajectory.Trajectory.evaluate`) and for the signals (a ramp's
slope, a sine's derivatives); a step's impulses are not represented (the
derivatives of steps are 0).

A step at ``t_i`` takes effect at the first control instant ``k T >= t_i``.
Every time must lie in ``[0, duration]``. Unknown keys, unknown channels, wrong
types and times beyond the run raise :class:`~iadrc.errors.ConfigError` whose
message names the file and the key path, e.g.
``tracking.toml: case[0].reference.z.steps[2]``.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import budget, validate
from ..defaults import TIME_TOL
from ..errors import ConfigError, config_error
from ..events import Schedule
from ..io import packaged_files, read_toml, resolve_named_file
from ..metrics import Step
from ..params import QuadrotorParams
from ..requirements import Requirement, parse_requirements
from ..sim import REF_NAMES, SimBounds, time_grid
from ..trajectory import MAX_ORDER, Trajectory
from ..vocab import ANGLE_CHANNELS, POSITION_CHANNELS, TRAJECTORY_CHANNELS, UNIT_CHANNELS
from .trajectory_table import parse_trajectory

__all__ = [
    "Signal",
    "Constant",
    "Steps",
    "Ramp",
    "Sine",
    "Sum",
    "TrajectoryChannel",
    "Case",
    "Scenario",
    "load_scenario",
    "list_scenarios",
    "scenario_names",
    "channel_unit",
]

_TOP_KEYS = (
    "name", "description", "paper", "duration", "T", "h", "position_loop", "channels",
    "initial", "reference", "trajectory", "schedule", "plant", "bounds", "case",
    "requirements",
)
_CASE_KEYS = ("name", "description", "reference", "initial", "schedule", "trajectory")


def channel_unit(channel: str) -> str:
    """Display unit of a channel: ``"deg"`` for the angles, ``"m"`` for x, y, z."""
    return "deg" if channel in ANGLE_CHANNELS else "m"


def _to_si(channel: str, value: np.ndarray | float) -> np.ndarray | float:
    """File units (m, deg) to simulator units (m, rad)."""
    return np.radians(value) if channel in ANGLE_CHANNELS else value


# ---------------------------------------------------------------------------
# value checks
# ---------------------------------------------------------------------------
def _active(t: np.ndarray, t0: float) -> np.ndarray:
    return t >= t0 - TIME_TOL


# ---------------------------------------------------------------------------
# signals
# ---------------------------------------------------------------------------
class Signal:
    """A reference signal of the scenario vocabulary (file units: m or degrees).

    Subclasses implement :meth:`evaluate`, :meth:`derivative` and :meth:`jump_times`.
    """

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """Values at the instants ``t`` (s), shape like ``t``, in file units."""
        raise NotImplementedError

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        """The ``order``-th time derivative (``order >= 1``) at ``t``; file units per s^order.

        Exact where the signal is smooth; 0 for the steps (their impulses are
        not represented).
        """
        raise NotImplementedError

    def jump_times(self) -> tuple[float, ...] | None:
        """Times of the steps of a piecewise-constant signal; ``None`` if it is not one."""
        raise NotImplementedError


@dataclass(frozen=True)
class Constant(Signal):
    """A constant ``value``."""

    value: float

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """``value`` at every instant ``t`` (s); shape like ``t``, file units."""
        return np.full(np.shape(t), self.value)

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        """0 at every instant ``t`` (s)."""
        return np.zeros(np.shape(t))

    def jump_times(self) -> tuple[float, ...]:
        """No steps: ``()`` (a constant is piecewise constant with no jump)."""
        return ()


@dataclass(frozen=True)
class Steps(Signal):
    """``initial + sum_i a_i u(t - t_i)`` for ``steps = ((t_i, a_i), ...)`` (eq. 29 form)."""

    initial: float
    steps: tuple[tuple[float, float], ...]

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """The step sum at the instants ``t`` (s); shape like ``t``, file units.

        A step at ``t_i`` is already on at ``t_i`` (within the time tolerance
        :data:`iadrc.defaults.TIME_TOL`, so sampled grids hit it exactly).
        """
        out = np.full(np.shape(t), self.initial)
        for ti, ai in self.steps:
            out = out + np.where(_active(t, ti), ai, 0.0)
        return out

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        """0 at every instant ``t`` (s): the impulses at the steps are left out."""
        return np.zeros(np.shape(t))

    def jump_times(self) -> tuple[float, ...]:
        """Sorted distinct ``t_i`` (s) of the steps with a non-zero amplitude."""
        return tuple(sorted({ti for ti, ai in self.steps if ai != 0.0}))


@dataclass(frozen=True)
class Ramp(Signal):
    """``initial + slope clip(t - start, 0, end - start)``; slope in unit/s."""

    initial: float
    slope: float
    start: float
    end: float

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """The ramp at the instants ``t`` (s); shape like ``t``, file units."""
        return self.initial + self.slope * np.clip(np.asarray(t) - self.start, 0.0,
                                                   self.end - self.start)

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        """``slope`` on ``[start, end)`` for ``order = 1``, else 0; unit/s^order."""
        t = np.asarray(t)
        if order > 1:
            return np.zeros(np.shape(t))
        on = _active(t, self.start) & ~_active(t, self.end)
        return np.where(on, self.slope, 0.0)

    def jump_times(self) -> None:
        """``None``: a ramp is not piecewise constant."""
        return None


@dataclass(frozen=True)
class Sine(Signal):
    """``offset + amplitude sin(2 pi (t - start)/period + phase)``, held before ``start``."""

    offset: float
    amplitude: float
    period: float
    phase_deg: float
    start: float

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """The sine at the instants ``t`` (s); shape like ``t``, file units."""
        tau = np.maximum(np.asarray(t) - self.start, 0.0)
        arg = 2.0 * math.pi * tau / self.period + math.radians(self.phase_deg)
        return self.offset + self.amplitude * np.sin(arg)

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        """``A w^n sin(arg + n pi/2)``, ``w = 2 pi/period``, from ``start`` on, 0 before."""
        t = np.asarray(t)
        tau = np.maximum(t - self.start, 0.0)
        w = 2.0 * math.pi / self.period
        arg = w * tau + math.radians(self.phase_deg) + 0.5 * order * math.pi
        return np.where(_active(t, self.start), self.amplitude * w**order * np.sin(arg), 0.0)

    def jump_times(self) -> None:
        """``None``: a sine is not piecewise constant."""
        return None


@dataclass(frozen=True)
class Sum(Signal):
    """The sum of several signals."""

    terms: tuple[Signal, ...]

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """The sum of the terms at the instants ``t`` (s); shape like ``t``, file units."""
        out = np.zeros(np.shape(t))
        for s in self.terms:
            out = out + s.evaluate(t)
        return out

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        """The sum of the terms' derivatives at ``t`` (s); file units per s^order."""
        out = np.zeros(np.shape(t))
        for s in self.terms:
            out = out + s.derivative(t, order)
        return out

    def jump_times(self) -> tuple[float, ...] | None:
        """Sorted union of the terms' step times (s).

        ``None`` if any term is not piecewise constant (a ramp or a sine).
        """
        times: set[float] = set()
        for s in self.terms:
            j = s.jump_times()
            if j is None:
                return None
            times.update(j)
        return tuple(sorted(times))


@dataclass(frozen=True)
class TrajectoryChannel(Signal):
    """One channel of a trajectory (:mod:`iadrc.trajectory`), as a signal in file units.

    Parameters
    ----------
    trajectory : Trajectory
        The curve (SI units: m, rad).
    channel : str
        One of ``trajectory.channels``; ``psi`` is shown in degrees like every
        angle of a scenario.
    """

    trajectory: Trajectory
    channel: str

    @property
    def label(self) -> str:
        """What ``iadrc scenarios`` names the signal: ``"trajectory (Circle)"``.

        With the time its last waypoint or sample is reached, when it has one.
        """
        end = getattr(self.trajectory, "end", None)
        until = "" if end is None else f", ends at {end:.4g} s"
        return f"trajectory ({type(self.trajectory).__name__}{until})"

    def _column(self, t: np.ndarray, order: int) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        col = self.trajectory.evaluate(t.ravel(), order)[:, TRAJECTORY_CHANNELS.index(
            self.channel)]
        col = np.degrees(col) if self.channel in ANGLE_CHANNELS else col
        return col.reshape(t.shape)

    def evaluate(self, t: np.ndarray) -> np.ndarray:
        """The channel at the instants ``t`` (s); shape like ``t``, file units (m, deg)."""
        return self._column(t, 0)

    def derivative(self, t: np.ndarray, order: int) -> np.ndarray:
        """The channel's ``order``-th derivative at ``t``; m/s^order or deg/s^order."""
        return self._column(t, order)

    def jump_times(self) -> None:
        """``None``: a trajectory is not piecewise constant."""
        return None


_SIGNAL_KEYS = {
    "constant": (("value",), ()),
    "steps": (("steps",), ("initial",)),
    "ramp": (("slope",), ("initial", "start", "end")),
    "sine": (("amplitude", "period"), ("offset", "phase", "start")),
}


def _signal(where: str, spec: Any, duration: float) -> Signal:
    """Parse one channel's signal specification (see the module docstring)."""
    if isinstance(spec, list):
        if not spec:
            raise config_error(where, spec, "a non-empty list of signals (their sum)")
        return Sum(tuple(_signal(f"{where}[{i}]", s, duration) for i, s in enumerate(spec)))
    if not isinstance(spec, dict):
        validate.real(where, spec,
                      "a number (a constant), a signal table or a list of signal tables")
        return Constant(float(spec))
    kind = spec.get("type")
    if not isinstance(kind, str) or kind not in _SIGNAL_KEYS:  # a list is unhashable
        raise config_error(f"{where}.type", kind, f"a signal type among {list(_SIGNAL_KEYS)}")
    req, opt = _SIGNAL_KEYS[kind]
    validate.table(where, spec, ("type", *req, *opt), req)
    return _SIGNAL_PARSERS[kind](where, spec, duration)


def _constant_signal(where: str, spec: dict[str, Any], duration: float) -> Constant:
    return Constant(validate.real(f"{where}.value", spec["value"]))


def _steps_signal(where: str, spec: dict[str, Any], duration: float) -> Steps:
    steps = spec["steps"]
    if not isinstance(steps, list):
        raise config_error(f"{where}.steps", steps, "a list of [time, increment] pairs")
    pairs = []
    for i, p in enumerate(steps):
        w = f"{where}.steps[{i}]"
        if not isinstance(p, list) or len(p) != 2:
            raise config_error(w, p, "a [time (s), increment] pair")
        pairs.append((validate.time_in(w, p[0], duration, TIME_TOL), validate.real(w, p[1])))
    return Steps(validate.real(f"{where}.initial", spec.get("initial", 0.0)), tuple(pairs))


def _ramp_signal(where: str, spec: dict[str, Any], duration: float) -> Ramp:
    start = validate.time_in(f"{where}.start", spec.get("start", 0.0), duration, TIME_TOL)
    end = validate.time_in(f"{where}.end", spec.get("end", duration), duration, TIME_TOL)
    if end <= start:
        raise config_error(f"{where}.end", end, f"a time after start = {start:g} s")
    return Ramp(validate.real(f"{where}.initial", spec.get("initial", 0.0)),
                validate.real(f"{where}.slope", spec["slope"]), start, end)


def _sine_signal(where: str, spec: dict[str, Any], duration: float) -> Sine:
    period = validate.real(f"{where}.period", spec["period"])
    if period <= 0:
        raise config_error(f"{where}.period", period, "a positive period in seconds")
    return Sine(
        validate.real(f"{where}.offset", spec.get("offset", 0.0)),
        validate.real(f"{where}.amplitude", spec["amplitude"]),
        period,
        validate.real(f"{where}.phase", spec.get("phase", 0.0)),
        validate.time_in(f"{where}.start", spec.get("start", 0.0), duration, TIME_TOL),
    )


#: one parser per signal ``type`` (keys as in :data:`_SIGNAL_KEYS`, already checked)
_SIGNAL_PARSERS: dict[str, Callable[[str, dict[str, Any], float], Signal]] = {
    "constant": _constant_signal,
    "steps": _steps_signal,
    "ramp": _ramp_signal,
    "sine": _sine_signal,
}


def _channel_table(where: str, data: Any, parse) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise config_error(where, data, f"a table keyed by channels among {list(REF_NAMES)}")
    out = {}
    for ch, v in data.items():
        if ch not in REF_NAMES:
            raise config_error(f"{where}.{ch}", v, f"a channel among {list(REF_NAMES)}")
        out[ch] = parse(f"{where}.{ch}", v)
    return out


# ---------------------------------------------------------------------------
# cases and scenarios
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One run of a scenario (defaults already merged in).

    Parameters
    ----------
    name, description : str
        Label (unique in the scenario) and one line.
    references : dict of str to Signal
        Reference per channel in file units (m, degrees); every channel of
        :data:`iadrc.sim.REF_NAMES` is present.
    initial : dict of str to float
        Initial value per channel in file units (m, degrees), all six present;
        the vehicle starts at rest there.
    schedule : Schedule
        Disturbances and parameter changes (validated against the duration).
    """

    name: str
    description: str
    references: dict[str, Signal]
    initial: dict[str, float]
    schedule: Schedule

    def reference(self, channel: str, t: np.ndarray, si: bool = True) -> np.ndarray:
        """One channel's reference at the instants ``t`` (s); SI (m, rad) unless ``si=False``."""
        v = self.references[channel].evaluate(t)
        return np.asarray(_to_si(channel, v)) if si else v

    def references_array(self, t: np.ndarray) -> np.ndarray:
        """All references at ``t`` in simulator units, shape ``(len(t), 6)`` (m, rad)."""
        return np.stack([self.reference(ch, t) for ch in REF_NAMES], axis=-1)

    def reference_derivatives(self, t: np.ndarray, max_order: int = MAX_ORDER) -> np.ndarray:
        """References of x, y, z, psi and their derivatives at ``t``, SI units.

        Parameters
        ----------
        t : numpy.ndarray, shape (n,)
            Instants, s.
        max_order : int
            Highest derivative, at most 4 (the snap).

        Returns
        -------
        numpy.ndarray, shape (n, max_order + 1, 4)
            ``[:, k, j]``: the ``k``-th derivative of channel
            :data:`iadrc.vocab.TRAJECTORY_CHANNELS` ``[j]`` (m/s^k, rad/s^k).
        """
        if not 0 <= max_order <= MAX_ORDER:
            raise ValueError(f"max_order = {max_order!r}: an integer in [0, {MAX_ORDER}]")
        t = np.asarray(t, dtype=float)
        out = np.empty((t.shape[0], max_order + 1, len(TRAJECTORY_CHANNELS)))
        for j, ch in enumerate(TRAJECTORY_CHANNELS):
            sig = self.references[ch]
            for k in range(max_order + 1):
                v = sig.evaluate(t) if k == 0 else sig.derivative(t, k)
                out[:, k, j] = _to_si(ch, v)
        return out

    def initial_state(self) -> np.ndarray:
        """Initial plant state (12,) in NED: at rest, altitude ``z`` is ``-x[2]``."""
        x0 = np.zeros(12)
        x0[0] = self.initial["x"]
        x0[1] = self.initial["y"]
        x0[2] = -self.initial["z"]
        for i, ch in enumerate(ANGLE_CHANNELS):
            x0[6 + i] = math.radians(self.initial[ch])
        return x0

    def steps(self, channel: str, t: np.ndarray, si: bool = True) -> list[Step]:
        """The reference steps of a channel, as :class:`iadrc.metrics.Step`.

        Only piecewise-constant references (constants and ``steps``) have
        steps; a ramp or sine gives ``[]``. A reference that differs at
        ``t = 0`` from the channel's initial value counts as a step at 0 (from
        the initial value). Values in SI (m, rad) unless ``si=False``.

        Parameters
        ----------
        channel : str
            One of :data:`iadrc.sim.REF_NAMES`.
        t : numpy.ndarray, shape (K + 1,)
            The control instants of the run, s.
        """
        jumps = self.references[channel].jump_times()
        if jumps is None:
            return []
        r = self.reference(channel, t, si)
        x_init = self.initial[channel]
        init = float(_to_si(channel, x_init)) if si else x_init
        out = []
        if abs(r[0] - init) > 1e-12:
            out.append(Step(0.0, init, float(r[0])))
        for tj in jumps:
            k = int(np.searchsorted(t, tj - TIME_TOL))
            if 0 < k < t.shape[0] and abs(r[k] - r[k - 1]) > 1e-12:
                out.append(Step(float(t[k]), float(r[k - 1]), float(r[k])))
        return out

    def event_times(self) -> list[float]:
        """Sorted distinct times at which a disturbance starts or a parameter changes, s."""
        times = {e.start for e in self.schedule.disturbances}
        times.update(p.time for p in self.schedule.param_changes)
        return sorted(times)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for the file schema).

    Parameters
    ----------
    name, description, paper : str
        Label, one line, and the paper's section/figures it reproduces.
    duration, T, h : float
        Run length, control period and RK4 sub-step, s.
    position_loop : bool
        Whether the x-y outer loop derives the roll and pitch references.
    channels : tuple of str
        Channels scored by the metrics.
    cases : tuple of Case
    plant : QuadrotorParams
        Nominal plant (before scheduled changes).
    bounds : SimBounds
        Limits that stop a run with an explicit status.
    source : str
        The file it was read from.
    requirements : tuple of iadrc.requirements.Requirement
        Its flight requirements (empty: none).
    """

    name: str
    description: str
    duration: float
    T: float
    h: float
    cases: tuple[Case, ...]
    position_loop: bool = False
    channels: tuple[str, ...] = UNIT_CHANNELS
    paper: str = ""
    plant: QuadrotorParams = field(default_factory=QuadrotorParams)
    bounds: SimBounds = field(default_factory=SimBounds)
    source: str = field(default="", compare=False)
    requirements: tuple[Requirement, ...] = ()

    @property
    def n_cases(self) -> int:
        """Number of cases."""
        return len(self.cases)

    @property
    def case_names(self) -> list[str]:
        """Names of the cases, in order."""
        return [c.name for c in self.cases]

    def time_grid(self) -> np.ndarray:
        """Control instants ``k T``, shape (K + 1,), s.

        Raises
        ------
        ConfigError
            If the grid and a few signals evaluated on it would be above the
            memory limit (:mod:`iadrc.budget`).
        """
        samples = round(self.duration / self.T) + 1
        budget.check(f"the time grid of scenario {self.name!r} ({self.duration:g} s at "
                     f"T = {self.T:g} s)", memory_bytes=8.0 * samples * 4,
                     memory_hint="shorten its duration")
        return time_grid(self.duration, self.T)

    def digest(self) -> str:
        """SHA-256 of what the scenario's runs depend on, whatever path named its file.

        Its parsed form (without ``source``) and its references at the control
        instants, so a trajectory's waypoints or CSV samples count by value.
        """
        h = hashlib.sha256(repr(replace(self, source="")).encode())
        h.update(np.ascontiguousarray(self.references()).tobytes())
        return h.hexdigest()

    def references(self) -> np.ndarray:
        """References of every case, shape ``(n_cases, K + 1, 6)``, m and rad.

        Raises
        ------
        ConfigError
            If the array would be above the memory limit (:mod:`iadrc.budget`).
        """
        self._check_memory("references", 6)
        t = self.time_grid()
        return np.stack([c.references_array(t) for c in self.cases])

    def _check_memory(self, what: str, per_case: int) -> None:
        """:func:`iadrc.budget.check` of ``per_case`` floats per sample and case (+ the grid)."""
        samples = round(self.duration / self.T) + 1
        budget.check(f"the {what} of scenario {self.name!r} ({self.n_cases} cases of "
                     f"{self.duration:g} s at T = {self.T:g} s)",
                     memory_bytes=8.0 * samples * (7 + per_case * self.n_cases))

    def reference_derivatives(self, max_order: int = MAX_ORDER) -> np.ndarray:
        """x, y, z, psi references and their derivatives at the control instants.

        For analysis (the controllers difference the reference samples
        instead, :mod:`iadrc.control.position`); see
        :meth:`Case.reference_derivatives`.

        Parameters
        ----------
        max_order : int
            Highest derivative, at most 4 (the snap).

        Returns
        -------
        numpy.ndarray, shape (n_cases, K + 1, max_order + 1, 4)
            ``[i, k, n, j]``: case ``i`` at ``t = k T``, the ``n``-th time
            derivative of channel :data:`iadrc.vocab.TRAJECTORY_CHANNELS` ``[j]``
            (``x, y, z, psi``), m/s^n and rad/s^n.

        Raises
        ------
        ConfigError
            If the array would be above the memory limit (:mod:`iadrc.budget`).
        """
        self._check_memory("reference derivatives", 4 * (max_order + 2))
        t = self.time_grid()
        return np.stack([c.reference_derivatives(t, max_order) for c in self.cases])

    def initial_states(self) -> np.ndarray:
        """Initial states of every case, shape ``(n_cases, 12)``."""
        return np.stack([c.initial_state() for c in self.cases])

    def schedules(self) -> list[Schedule]:
        """Schedules of every case."""
        return [c.schedule for c in self.cases]

    def case(self, name: str) -> Case:
        """The case called ``name``."""
        for c in self.cases:
            if c.name == name:
                return c
        raise config_error(f"{self.name}.case", name, f"a case among {self.case_names}")

    # -- parsing ------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Any, name: str = "scenario", source: str = "") -> Scenario:
        """Validate a mapping (as read from TOML) into a :class:`Scenario`.

        Parameters
        ----------
        data : dict
            The file's content.
        name : str
            Default name (the file's stem).
        source : str
            Label of the file for error messages and provenance.

        Raises
        ------
        ConfigError
            Naming ``<source>: <key path>`` for any invalid entry.
        """
        label = Path(source).name if source else f"{name}"
        try:
            return cls._parse(data, name, source)
        except ConfigError as exc:
            raise ConfigError(f"{label}: {exc}") from None

    @classmethod
    def _parse(cls, data: Any, name: str, source: str) -> Scenario:
        validate.table("", data, _TOP_KEYS, ("description", "duration", "T", "h", "case"),
                       name="scenario")
        sname = data.get("name", name)
        if not isinstance(sname, str) or not sname:
            raise config_error("name", sname, "a non-empty string")
        for key in ("description", "paper"):
            if not isinstance(data.get(key, ""), str):
                raise config_error(key, data[key], "a string")
        T = validate.positive("T", data["T"], "a positive number of seconds")
        h = validate.positive("h", data["h"], "a positive number of seconds")
        duration = validate.positive("duration", data["duration"], "a positive number of seconds")
        validate.multiple("duration", duration, T, "T")
        validate.multiple("T", T, h, "h")
        pos = data.get("position_loop", False)
        if not isinstance(pos, bool):
            raise config_error("position_loop", pos, "true or false")
        channels = _channels(data.get("channels"), pos)
        plant = QuadrotorParams.from_dict(data.get("plant", {}), "plant")
        bounds = _bounds(data.get("bounds", {}))
        base = _FileDefaults(data, duration, pos, Path(source).parent if source else Path())
        cases_data = data["case"]
        if not isinstance(cases_data, list) or not cases_data:
            raise config_error("case", cases_data, "a non-empty array of [[case]] tables")
        cases: list[Case] = []
        for i, cd in enumerate(cases_data):
            cases.append(base.case(f"case[{i}]", cd, [c.name for c in cases]))
        return cls(
            name=sname,
            description=data["description"],
            duration=duration,
            T=T,
            h=h,
            cases=tuple(cases),
            position_loop=pos,
            channels=tuple(channels),
            paper=data.get("paper", ""),
            plant=plant,
            bounds=bounds,
            source=source,
            requirements=parse_requirements("requirements", data.get("requirements", [])),
        )


def _channels(channels: Any, position_loop: bool) -> list[str]:
    """The ``channels`` entry checked; by default the units' (and x, y with the loop)."""
    if channels is None:
        return list(UNIT_CHANNELS + (POSITION_CHANNELS if position_loop else ()))
    if not isinstance(channels, list) or not channels:
        raise config_error("channels", channels, f"a non-empty list among {list(REF_NAMES)}")
    for i, ch in enumerate(channels):
        if ch not in REF_NAMES:
            raise config_error(f"channels[{i}]", ch, f"a channel among {list(REF_NAMES)}")
    return channels


class _FileDefaults:
    """The file-level ``initial``, ``reference`` and ``schedule`` every case starts from."""

    def __init__(self, data: dict[str, Any], duration: float, position_loop: bool,
                 base_dir: Path) -> None:
        self.data = data
        self.duration = duration
        self.position_loop = position_loop
        self.base_dir = base_dir
        self.initial = _channel_table("initial", data.get("initial", {}), validate.real)
        self.reference = _channel_table("reference", data.get("reference", {}), self.signal)
        self.trajectory = (None if "trajectory" not in data else
                           parse_trajectory("trajectory", data["trajectory"], duration, base_dir))
        self.schedule = Schedule.from_dict(data.get("schedule"), "schedule").validate(
            duration, "schedule")

    def signal(self, where: str, v: Any) -> Signal:
        return _signal(where, v, self.duration)

    def case(self, w: str, cd: Any, taken: list[str]) -> Case:
        """Case table ``cd`` (key path ``w``) over the defaults; ``taken``: earlier names."""
        validate.table(w, cd, _CASE_KEYS, ("name",))
        cname = cd["name"]
        if not isinstance(cname, str) or not cname:
            raise config_error(f"{w}.name", cname, "a non-empty string")
        if cname in taken:
            raise config_error(f"{w}.name", cname, "a name not used by another case")
        desc = cd.get("description", "")
        if not isinstance(desc, str):
            raise config_error(f"{w}.description", desc, "a string")
        init = {ch: 0.0 for ch in REF_NAMES}
        init.update(self.initial)
        own_init = _channel_table(f"{w}.initial", cd.get("initial", {}), validate.real)
        init.update(own_init)
        refs = dict(self.reference)
        refs.update(_channel_table(f"{w}.reference", cd.get("reference", {}), self.signal))
        if self.position_loop:
            self._no_attitude_reference(w, cd, refs)
        traj, tw = self.trajectory, "trajectory"
        if "trajectory" in cd:
            tw = f"{w}.trajectory"
            traj = parse_trajectory(tw, cd["trajectory"], self.duration, self.base_dir)
        if traj is not None:
            if not self.position_loop and {"x", "y"} & set(traj.channels):
                raise config_error(tw, type(traj).__name__, "a scenario with position_loop = "
                                   "true (only the position loop flies the x and y references)")
            self._trajectory_channels(w, cd, tw, traj, refs)
            for ch in traj.channels:
                refs[ch] = TrajectoryChannel(traj, ch)
                if ch not in self.initial and ch not in own_init:
                    init[ch] = float(refs[ch].evaluate(np.zeros(1))[0])
        for ch in REF_NAMES:
            refs.setdefault(ch, Constant(init[ch]))
        extra = Schedule.from_dict(cd.get("schedule"), f"{w}.schedule").validate(
            self.duration, f"{w}.schedule")
        sched = Schedule(self.schedule.disturbances + extra.disturbances,
                         self.schedule.param_changes + extra.param_changes)
        return Case(cname, desc, refs, init, sched)

    def _trajectory_channels(self, w: str, cd: Any, tw: str, traj: Trajectory,
                             refs: dict[str, Signal]) -> None:
        """Refuse a ``reference`` signal for a channel the trajectory defines."""
        for ch in traj.channels:
            if ch in refs:
                own = cd.get("reference", {})
                where = f"{w}.reference.{ch}" if ch in own else f"reference.{ch}"
                raw = own.get(ch, self.data.get("reference", {}).get(ch))
                raise config_error(where, raw, f"left out: the trajectory ({tw}) defines "
                                   f"{', '.join(traj.channels)}")

    def _no_attitude_reference(self, w: str, cd: Any, refs: dict[str, Signal]) -> None:
        """With the position loop, phi and theta are derived: refuse a reference for them."""
        for ch in ("phi", "theta"):
            if ch in refs:
                own = cd.get("reference", {})
                where = f"{w}.reference.{ch}" if ch in own else f"reference.{ch}"
                raw = own.get(ch, self.data.get("reference", {}).get(ch))
                raise config_error(where, raw, "left out: the position loop derives phi and theta")


def _bounds(data: Any) -> SimBounds:
    keys = [f.name for f in fields(SimBounds)]
    validate.table("bounds", data, keys)
    return SimBounds(**data)


# ---------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------
def scenario_names() -> list[str]:
    """Names of the packaged scenarios, sorted."""
    return sorted(packaged_files(__package__))


def _read(path: Any, name: str) -> Scenario:
    return Scenario.from_dict(read_toml(path, "scenario"), name=name, source=str(path))


def load_scenario(name_or_path: str | Path | Scenario) -> Scenario:
    """Load a packaged scenario by name, or any scenario file by path.

    Parameters
    ----------
    name_or_path : str, Path or Scenario
        A packaged name (see :func:`scenario_names`, e.g. ``"tracking"``), or
        the path of a ``.toml`` file (anything ending in ``.toml``, containing a
        path separator, or naming an existing file). A :class:`Scenario` is
        returned as is.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        Unknown name, missing file, invalid TOML, or any invalid entry (the
        message names the file and the key path).
    """
    if isinstance(name_or_path, Scenario):
        return name_or_path
    return _read(*resolve_named_file(name_or_path, "scenario", __package__))


def list_scenarios() -> list[Scenario]:
    """The packaged scenarios, sorted by name."""
    return [load_scenario(n) for n in scenario_names()]
