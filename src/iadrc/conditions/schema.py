"""Conditions of a run as a data file: actuators, sensors, wind, rotor faults, ground, seed.

A conditions file says what the world does to a vehicle (:mod:`iadrc.conditions.vehicle`
says what the vehicle is). The packaged files live next to this module
(``ideal``: the paper's world, today's results; ``realistic``: motors, onboard
sensors, light-breeze turbulence, ground) and are loaded by name, any other file
by path. Schema (SI units; positions and winds in the NED earth frame)::

    name = "realistic"           # optional, default the file's stem
    description = "one line"     # optional
    seed = 0                     # integer >= 0 for every random stream (default 0)

    [actuators]
    model = "ideal"              # "ideal" (default) | "limited" | "motor"

    [sensors]
    profile = "ideal"            # "ideal" (default) | "mocap" | "onboard" | "custom"
    delay = 0                    # whole control periods, 0..1000, fewer than the run has
                                 # and at most 1 s (default: the profile's)
    [sensors.noise_std]          # overrides of the profile, per channel or group:
    phi = 0.0052                 #   x y z u v w phi theta psi p q r, or
    rates = 0.02                 #   position velocity attitude rates (3 channels each)
    [sensors.bias]               # same keys; constant offsets
    [sensors.walk_std]           # same keys; random-walk intensities, unit/sqrt(s)
    [sensors.quant]              # same keys; quantisation steps (0 = none)

    [wind]
    steady = [0.0, 0.0, 0.0]     # mean wind, NED m/s (the velocity of the air)
    [[wind.gust]]                # any number: 1 - cos gusts
    start = 10.0                 # s, >= 0 and within the run
    length = 2.0                 # s, > 0 (a duration)
    amplitude = [0.0, 3.0, 0.0]  # NED m/s, the peak
    [wind.dryden]                # optional: MIL-F-8785C low-altitude turbulence
    w20 = 3.0                    # wind speed at 6 m (20 ft), m/s, >= 0
    altitude = 1.0               # m, in (0, 304.8]: sets the scale lengths and intensities
    airspeed = 2.0               # optional, m/s > 0: speed the frozen field is swept past
                                 # the vehicle at; default |steady| (which must then be > 0)

    [[fault]]                    # any number, each one of:
    kind = "loss_of_effectiveness"
    rotor = 1                    # 1..4, numbered as eq. (1) (see iadrc.conditions.vehicle)
    time = 20.0                  # s, >= 0 and within the run
    remaining = 0.5              # fraction of thrust and drag torque left, in (0, 1]
    [[fault]]
    kind = "stuck_rotor"
    rotor = 3
    time = 30.0
    speed = "current"            # "current" (the speed at the fault) or rad/s >= 0

    [ground]
    enabled = false              # default false: no ground (the paper's world)
    max_impact_speed = 1.0       # m/s > 0 (default 1.0)
    altitude = 0.0               # m, up positive: the plane's altitude (default 0)

Meaning, for the simulator and the other kernels:

* ``actuators.model``: ``ideal`` applies the commanded wrench as is, even one
  that needs Omega^2 < 0 (today's behaviour; the vehicle's rotor limits, motor
  lag and motor noise are ignored); ``limited`` solves eq. (1) for the Omega^2,
  clips them to ``[omega_min^2, omega_max^2]`` (never below 0) and applies the
  remixed wrench (what the engine does today when the plant has rotor bounds,
  :meth:`Conditions.plant_for`); ``motor`` is ``limited`` plus the vehicle's
  first-order motor lag (``tau_up``, ``tau_down``) and rotor-speed noise.
  Rotor faults need ``limited`` or ``motor`` (the ideal model has no rotors).
* ``sensors``: the controller sees, at control step k, the 12-vector
  ``y_k = Q(x_{k-delay} + bias + walk_k + noise_k)`` per channel (the state
  order of :data:`iadrc.vocab.STATE_NAMES`, in its units: m, m/s, rad, rad/s;
  ``z`` is NED, down), with ``noise_k`` white Gaussian of std ``noise_std``,
  ``walk_k`` a random walk starting at 0 whose increment per period T is
  Gaussian of std ``walk_std sqrt(T)``, ``Q`` rounding to a multiple of
  ``quant`` (none where 0), and ``x_{k-delay}`` the true state ``delay``
  periods earlier (the initial state before the run has that many periods).
  :meth:`Sensors.arrays` gives the per-channel float64 arrays.
* ``wind``: the air velocity is ``steady + sum of gusts + turbulence``; a gust
  adds ``amplitude (1 - cos(2 pi (t - start)/length))/2`` for ``t`` in
  ``[start, start + length]``; the Dryden turbulence (linear velocities only)
  has the intensities and scale lengths of :meth:`Dryden.intensities` and
  :meth:`Dryden.scale_lengths`, swept at :attr:`Dryden.speed`. The wind acts
  through the vehicle's drag (zero drag: no force).
* ``fault``: from ``time`` on, a loss of effectiveness multiplies that rotor's
  thrust and drag torque (its b and d) by ``remaining``; a stuck rotor holds
  that rotor's speed at ``speed`` (or at its speed when the fault occurs),
  whatever is commanded.
* ``ground``: a plane at ``altitude`` (z = -altitude); the vehicle cannot go below it. A
  touch-down with a vertical speed above ``max_impact_speed`` ends the run
  (a crash); a slower one leaves it resting on the ground.
* ``seed``: the seed of every random stream of a run (sensors, turbulence,
  motor noise); each stream and each run of a batch get their own sub-stream.

Every value is validated; an error names the file, the key path, the value and
what is allowed, e.g. ``bad.toml: fault[0].rotor = 5 is invalid: an integer in
[1, 4]``.
Against the run they are flown in (:meth:`Conditions.check_run`, by
:func:`iadrc.sim.simulate`), a fault or gust starting after its end, a
sensor delay of as many control periods as it has, and one longer than
:data:`~iadrc.defaults.MAX_SENSOR_DELAY_S` (1 s), are refused too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar

import tomli_w

from .. import validate
from ..defaults import MAX_SENSOR_DELAY_S, TIME_TOL
from ..errors import ConfigError, config_error, in_file
from ..io import load_named_file, packaged_files, read_toml
from ..params import QuadrotorParams
from ..vocab import STATE_NAMES, STATE_UNITS
from .vehicle import Vehicle

__all__ = [
    "ACTUATOR_MODELS",
    "SENSOR_PROFILES",
    "SENSOR_QUANTITIES",
    "SENSOR_GROUPS",
    "MAX_SENSOR_DELAY",
    "FAULT_KINDS",
    "Actuators",
    "Sensors",
    "Gust",
    "Dryden",
    "Wind",
    "LossOfEffectiveness",
    "StuckRotor",
    "Ground",
    "Conditions",
    "load_conditions",
    "list_conditions",
    "conditions_names",
]

#: Actuator models, in increasing realism; the first is the default.
ACTUATOR_MODELS = ("ideal", "limited", "motor")
#: The four per-channel sensor quantities (each a 12-vector in state order).
SENSOR_QUANTITIES = ("noise_std", "bias", "walk_std", "quant")
#: Group names a sensor table may use for three channels at once.
SENSOR_GROUPS: dict[str, tuple[str, ...]] = {
    "position": ("x", "y", "z"),
    "velocity": ("u", "v", "w"),
    "attitude": ("phi", "theta", "psi"),
    "rates": ("p", "q", "r"),
}
#: Largest sensor delay, in control periods.
MAX_SENSOR_DELAY = 1000
#: The MIL-F-8785C low-altitude model is defined below 1000 ft.
_DRYDEN_MAX_ALTITUDE = 304.8
_FT = 0.3048

_UNITS = dict(zip(STATE_NAMES, STATE_UNITS, strict=True))

# The sensor profiles: per quantity, values by channel or group (SI, state units);
# absent entries are 0. Each number's reason is beside it.
_PROFILE_TABLES: dict[str, dict[str, Any]] = {
    "ideal": {"delay": 0},
    "custom": {"delay": 0},
    # Marker motion capture (Vicon / OptiTrack class) for position and attitude,
    # its filtered differences for velocity, the onboard gyro for the rates.
    "mocap": {
        "delay": 1,  # capture + radio link to the vehicle: about one 10 ms period
        "noise_std": {
            # Merriaux et al., "A Study of Vicon System Positioning Performance",
            # Sensors 17(7):1591, 2017: static error 0.15 mm, dynamic < 2 mm; 1 mm std
            "position": 1e-3,
            "velocity": 0.02,    # m/s: filtered differences of 1 mm positions (project choice)
            "attitude": math.radians(0.1),   # rad: a marker set of ~0.2 m at mm noise (choice)
            "rates": 0.005,      # rad/s: a vibration-isolated MEMS gyro (project choice)
        },
    },
    # The vehicle's own estimate: IMU, range finder and optical flow (the Crazyflie
    # Flow deck kind of set-up), as an onboard estimator delivers it.
    "onboard": {
        "delay": 1,  # estimator and bus latency: one control period
        "noise_std": {
            "x": 0.05, "y": 0.05,   # m: optical-flow position (project choice, cm level)
            "z": 0.02,              # m: range-finder height (project choice)
            "velocity": 0.05,       # m/s (project choice)
            "phi": math.radians(0.3), "theta": math.radians(0.3),  # rad: 0.3 deg tilt noise
            "psi": math.radians(0.5),   # rad: heading, magnetometer-aided, worse than tilt
            # rad/s: PX4 EKF2_GYR_NOISE defaults to 0.015 rad/s (ekf2 module.yaml);
            # 0.02 for the vibration of a small airframe
            "rates": 0.02,
        },
        "walk_std": {"psi": 1e-3},  # rad/sqrt(s): heading drift, 7 mrad in 50 s (choice)
        "quant": {
            "z": 1e-3,  # m: a ToF range finder reports whole millimetres (VL53L1x)
            # rad/s: a 16-bit gyro at +-2000 deg/s (BMI088 kind): 4000/65536 deg/s
            "rates": math.radians(4000.0 / 65536.0),
        },
    },
}
#: Names of the sensor profiles; ``custom`` starts from zeros like ``ideal``.
SENSOR_PROFILES = tuple(_PROFILE_TABLES)
#: Rotor fault kinds.
FAULT_KINDS = ("loss_of_effectiveness", "stuck_rotor")

_ZERO12 = (0.0,) * 12
_ZERO3 = (0.0, 0.0, 0.0)


def _vec3(where: str, v: Any, unit: str) -> tuple[float, float, float]:
    """Three finite real numbers (a NED vector)."""
    what = f"three finite numbers in {unit}, NED [north, east, down]"
    if isinstance(v, str) or not hasattr(v, "__len__") or len(v) != 3:
        raise config_error(where, v, what)
    a, b, c = (validate.real(f"{where}[{i}]", x, what) for i, x in enumerate(v))
    return a, b, c


def _text(where: str, v: Any, nonempty: bool = False) -> str:
    if not isinstance(v, str) or (nonempty and not v.strip()):
        raise config_error(where, v, "a non-empty string" if nonempty else "a string")
    return v


def _prefixed(where: str, build: Any, *args: Any, **kwargs: Any) -> Any:
    """``build(*args, **kwargs)``; a ConfigError from it gets the key path ``where.`` prefixed."""
    try:
        return build(*args, **kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc}") from None


# ---------------------------------------------------------------------------
# actuators
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Actuators:
    """How the commanded wrench reaches the vehicle.

    Parameters
    ----------
    model : {"ideal", "limited", "motor"}
        ``ideal``: the wrench as commanded (today's behaviour); ``limited``:
        rotor speeds clipped to the vehicle's limits; ``motor``: ``limited``
        plus the vehicle's motor lag and rotor-speed noise (module docstring).
    """

    model: str = ACTUATOR_MODELS[0]

    def __post_init__(self) -> None:
        if self.model not in ACTUATOR_MODELS:
            raise config_error("model", self.model, f"one of {list(ACTUATOR_MODELS)}")

    @property
    def uses_rotors(self) -> bool:
        """True when the wrench goes through rotor speeds (``limited`` or ``motor``)."""
        return self.model != "ideal"

    @classmethod
    def from_dict(cls, data: Any, where: str = "actuators") -> Actuators:
        """Build from the ``[actuators]`` table (key ``model``)."""
        d = validate.table(where, data, ("model",))
        return _prefixed(where, cls, **d)

    def to_dict(self) -> dict[str, Any]:
        """The ``[actuators]`` table."""
        return {"model": self.model}


# ---------------------------------------------------------------------------
# sensors
# ---------------------------------------------------------------------------
def _channel_values(where: str, table: Any, nonneg: bool, base: tuple[float, ...]
                    ) -> tuple[float, ...]:
    """``base`` with a table of channel or group values applied (groups first)."""
    keys = tuple(SENSOR_GROUPS) + STATE_NAMES
    validate.table(where, table, keys)
    out = list(base)
    ordered = [k for k in table if k in SENSOR_GROUPS] + [k for k in table if k in _UNITS]
    for key in ordered:
        chans = SENSOR_GROUPS.get(key, (key,))
        unit = _UNITS[chans[0]]
        what = (f"a finite number >= 0 in {unit}" if nonneg else f"a finite number in {unit}")
        check = validate.nonnegative if nonneg else validate.real
        v = check(f"{where}.{key}", table[key], what)
        for ch in chans:
            out[STATE_NAMES.index(ch)] = v
    return tuple(out)


def _profile_base(profile: str) -> dict[str, Any]:
    """The profile's delay and its four 12-vectors."""
    tab = _PROFILE_TABLES[profile]
    out: dict[str, Any] = {"delay": tab["delay"]}
    for q in SENSOR_QUANTITIES:
        out[q] = _channel_values(q, tab.get(q, {}), q != "bias", _ZERO12)
    return out


@dataclass(frozen=True)
class Sensors:
    """What the controller measures: per-channel noise, bias, random walk, quantisation, delay.

    Build from a file with :meth:`from_dict` (a profile plus overrides); the
    arrays here are the result. Channels in the order of
    :data:`iadrc.vocab.STATE_NAMES`, in the state's units (m, m/s, rad, rad/s).

    Parameters
    ----------
    profile : str
        The profile the values started from (:data:`SENSOR_PROFILES`).
    delay : int
        Measurement delay, whole control periods, ``0..MAX_SENSOR_DELAY``.
    noise_std : tuple of 12 float
        White-noise standard deviations (>= 0).
    bias : tuple of 12 float
        Constant offsets.
    walk_std : tuple of 12 float
        Random-walk intensities (>= 0), channel unit per sqrt(s).
    quant : tuple of 12 float
        Quantisation steps (>= 0; 0 = none).
    """

    profile: str = "ideal"
    delay: int = 0
    noise_std: tuple[float, ...] = _ZERO12
    bias: tuple[float, ...] = _ZERO12
    walk_std: tuple[float, ...] = _ZERO12
    quant: tuple[float, ...] = _ZERO12

    def __post_init__(self) -> None:
        if self.profile not in SENSOR_PROFILES:
            raise config_error("profile", self.profile, f"one of {list(SENSOR_PROFILES)}")
        object.__setattr__(self, "delay", validate.integer("delay", self.delay, 0,
                                                           MAX_SENSOR_DELAY))
        for q in SENSOR_QUANTITIES:
            v = getattr(self, q)
            if isinstance(v, str | dict) or not hasattr(v, "__len__") or len(v) != 12:
                raise config_error(q, v, f"12 numbers, one per channel {list(STATE_NAMES)}")
            table = dict(zip(STATE_NAMES, v, strict=True))
            object.__setattr__(self, q, _channel_values(q, table, q != "bias", _ZERO12))

    @property
    def is_ideal(self) -> bool:
        """True when the controller sees the true state (nothing added, no delay)."""
        return self.delay == 0 and not any(any(getattr(self, q)) for q in SENSOR_QUANTITIES)

    def arrays(self) -> dict[str, Any]:
        """The sensor model as arrays for the kernels.

        Returns
        -------
        dict
            ``noise_std``, ``bias``, ``walk_std``, ``quant``: float64 arrays of
            shape (12,) in state order and units; ``delay``: int (control periods).
        """
        import numpy as np

        out: dict[str, Any] = {q: np.array(getattr(self, q), dtype=np.float64)
                               for q in SENSOR_QUANTITIES}
        out["delay"] = self.delay
        return out

    def channel(self, name: str) -> dict[str, float]:
        """The four quantities of one channel (``"phi"``), e.g. ``{"noise_std": 0.0052, ...}``."""
        i = STATE_NAMES.index(name)
        return {q: getattr(self, q)[i] for q in SENSOR_QUANTITIES}

    @classmethod
    def from_dict(cls, data: Any, where: str = "sensors") -> Sensors:
        """Build from the ``[sensors]`` table: a profile, a delay and per-channel overrides.

        Raises
        ------
        ConfigError
            On an unknown profile, key or channel, or an invalid value, naming
            ``where.key`` (``sensors.noise_std.phi``).
        """
        d = validate.table(where, data, ("profile", "delay") + SENSOR_QUANTITIES)
        profile = d.get("profile", "ideal")
        if profile not in SENSOR_PROFILES:
            raise config_error(f"{where}.profile", profile, f"one of {list(SENSOR_PROFILES)}")
        kw = _profile_base(profile)
        if "delay" in d:
            kw["delay"] = validate.integer(f"{where}.delay", d["delay"], 0, MAX_SENSOR_DELAY)
        for q in SENSOR_QUANTITIES:
            if q in d:
                kw[q] = _channel_values(f"{where}.{q}", d[q], q != "bias", kw[q])
        return cls(profile=profile, **kw)

    def to_dict(self) -> dict[str, Any]:
        """The ``[sensors]`` table: the profile, the delay and the channels that differ from it."""
        base = _profile_base(self.profile)
        out: dict[str, Any] = {"profile": self.profile, "delay": self.delay}
        for q in SENSOR_QUANTITIES:
            diff = {ch: v for ch, v, b in zip(STATE_NAMES, getattr(self, q), base[q], strict=True)
                    if v != b}
            if diff:
                out[q] = diff
        return out


# ---------------------------------------------------------------------------
# wind
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Gust:
    """A 1 - cos gust: ``amplitude (1 - cos(2 pi (t - start)/length))/2`` during ``length``.

    Parameters
    ----------
    start : float
        Start time, s (>= 0).
    length : float
        Duration, s (> 0).
    amplitude : tuple of 3 float
        Peak air velocity added, NED m/s.
    """

    start: float
    length: float
    amplitude: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", validate.nonnegative("start", self.start,
                                                               "a time >= 0 in s"))
        object.__setattr__(self, "length", validate.positive("length", self.length,
                                                             "a positive duration in s"))
        object.__setattr__(self, "amplitude", _vec3("amplitude", self.amplitude, "m/s"))

    def velocity(self, t: float) -> tuple[float, float, float]:
        """The gust's air velocity at time ``t`` s, NED m/s (zero outside the gust)."""
        if not self.start <= t <= self.start + self.length:
            return _ZERO3
        k = 0.5 * (1.0 - math.cos(2.0 * math.pi * (t - self.start) / self.length))
        a, b, c = self.amplitude
        return a * k, b * k, c * k

    @classmethod
    def from_dict(cls, data: Any, where: str) -> Gust:
        """Build from one ``[[wind.gust]]`` table (start, length, amplitude)."""
        d = validate.table(where, data, ("start", "length", "amplitude"),
                           ("start", "length", "amplitude"))
        return _prefixed(where, cls, **d)

    def to_dict(self) -> dict[str, Any]:
        """The ``[[wind.gust]]`` table."""
        return {"start": self.start, "length": self.length, "amplitude": list(self.amplitude)}


@dataclass(frozen=True)
class Dryden:
    """Dryden turbulence of MIL-F-8785C's low-altitude model (linear velocities).

    Parameters
    ----------
    w20 : float
        Mean wind speed at 6 m (20 ft), m/s (>= 0); sets the intensities.
    altitude : float
        Altitude the scale lengths and intensities are evaluated at, m, in (0, 304.8].
    airspeed : float or None
        Speed at which the frozen turbulence field is swept past the vehicle,
        m/s (> 0); None: the magnitude of the steady wind (:class:`Wind` checks it
        is then positive).
    """

    w20: float
    altitude: float
    airspeed: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "w20", validate.nonnegative("w20", self.w20,
                                                             "a wind speed >= 0 in m/s"))
        what = f"an altitude in (0, {_DRYDEN_MAX_ALTITUDE}] m (the low-altitude model)"
        h = validate.positive("altitude", self.altitude, what)
        if h > _DRYDEN_MAX_ALTITUDE:
            raise config_error("altitude", self.altitude, what)
        object.__setattr__(self, "altitude", h)
        if self.airspeed is not None:
            object.__setattr__(self, "airspeed", validate.positive(
                "airspeed", self.airspeed, "a positive speed in m/s"))

    def _shape(self) -> float:
        """MIL-F-8785C's ``0.177 + 0.000823 h`` with h in feet."""
        return 0.177 + 0.000823 * (self.altitude / _FT)

    def intensities(self) -> tuple[float, float, float]:
        """Turbulence standard deviations ``(sigma_u, sigma_v, sigma_w)``, m/s.

        ``sigma_w = 0.1 w20``, ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``
        (h in ft; MIL-F-8785C low altitude, as the MathWorks Dryden block documents).
        """
        sw = 0.1 * self.w20
        su = sw / self._shape() ** 0.4
        return su, su, sw

    def scale_lengths(self) -> tuple[float, float, float]:
        """Turbulence scale lengths ``(L_u, L_v, L_w)``, m.

        ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2`` (h in ft; MIL-F-8785C).
        """
        lu = self.altitude / self._shape() ** 1.2
        return lu, lu, self.altitude

    @classmethod
    def from_dict(cls, data: Any, where: str = "wind.dryden") -> Dryden:
        """Build from the ``[wind.dryden]`` table (w20, altitude, optional airspeed)."""
        d = validate.table(where, data, ("w20", "altitude", "airspeed"), ("w20", "altitude"))
        return _prefixed(where, cls, **d)

    def to_dict(self) -> dict[str, Any]:
        """The ``[wind.dryden]`` table (``airspeed`` only when given)."""
        out: dict[str, Any] = {"w20": self.w20, "altitude": self.altitude}
        if self.airspeed is not None:
            out["airspeed"] = self.airspeed
        return out


@dataclass(frozen=True)
class Wind:
    """The air's velocity: steady wind, gusts and Dryden turbulence.

    Parameters
    ----------
    steady : tuple of 3 float
        Mean wind, NED m/s (the velocity of the air; default calm).
    gusts : tuple of Gust
        1 - cos gusts, in the file's order.
    dryden : Dryden or None
        Turbulence (None: none).

    Raises
    ------
    ConfigError
        Also when there is turbulence with neither an airspeed nor a steady wind.
    """

    steady: tuple[float, float, float] = _ZERO3
    gusts: tuple[Gust, ...] = ()
    dryden: Dryden | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "steady", _vec3("steady", self.steady, "m/s"))
        object.__setattr__(self, "gusts", tuple(self.gusts))
        for i, gust in enumerate(self.gusts):
            if not isinstance(gust, Gust):
                raise config_error(f"gust[{i}]", gust, "a Gust")
        if self.dryden is not None and self.dryden.airspeed is None and not any(self.steady):
            raise config_error("dryden.airspeed", None, "a positive speed in m/s: with no steady "
                               "wind the turbulence needs the speed it is swept past at")

    @property
    def calm(self) -> bool:
        """True when there is no wind at all."""
        return not any(self.steady) and not self.gusts and self.dryden is None

    @property
    def turbulence_speed(self) -> float | None:
        """The Dryden sweep speed, m/s: its airspeed, else ``|steady|`` (None: no turbulence)."""
        if self.dryden is None:
            return None
        if self.dryden.airspeed is not None:
            return self.dryden.airspeed
        return math.sqrt(sum(v * v for v in self.steady))

    def mean(self, t: float) -> tuple[float, float, float]:
        """Steady wind plus gusts at time ``t`` s (no turbulence), NED m/s."""
        out = list(self.steady)
        for gust in self.gusts:
            for i, v in enumerate(gust.velocity(t)):
                out[i] += v
        return out[0], out[1], out[2]

    @classmethod
    def from_dict(cls, data: Any, where: str = "wind") -> Wind:
        """Build from the ``[wind]`` table (steady, ``[[wind.gust]]``, ``[wind.dryden]``)."""
        d = validate.table(where, data, ("steady", "gust", "dryden"))
        raw = d.get("gust", [])
        if not isinstance(raw, list):
            raise config_error(f"{where}.gust", raw, "an array of tables [[wind.gust]]")
        gusts = tuple(Gust.from_dict(g, f"{where}.gust[{i}]") for i, g in enumerate(raw))
        dryden = Dryden.from_dict(d["dryden"], f"{where}.dryden") if "dryden" in d else None
        return _prefixed(where, cls, steady=d.get("steady", _ZERO3), gusts=gusts, dryden=dryden)

    def to_dict(self) -> dict[str, Any]:
        """The ``[wind]`` table (gusts and turbulence only when present)."""
        out: dict[str, Any] = {"steady": list(self.steady)}
        if self.gusts:
            out["gust"] = [g.to_dict() for g in self.gusts]
        if self.dryden is not None:
            out["dryden"] = self.dryden.to_dict()
        return out


# ---------------------------------------------------------------------------
# faults
# ---------------------------------------------------------------------------
def _rotor(v: Any) -> int:
    return validate.integer("rotor", v, 1, 4)


def _time(v: Any) -> float:
    return validate.nonnegative("time", v, "a time >= 0 in s")


@dataclass(frozen=True)
class LossOfEffectiveness:
    """From ``time`` on, rotor ``rotor`` gives ``remaining`` of its thrust and drag torque.

    Parameters
    ----------
    rotor : int
        1..4, numbered as eq. (1) (:mod:`iadrc.conditions.vehicle`).
    time : float
        When it happens, s (>= 0).
    remaining : float
        Fraction of b and d left, in (0, 1].
    """

    kind: ClassVar[str] = "loss_of_effectiveness"
    rotor: int
    time: float
    remaining: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotor", _rotor(self.rotor))
        object.__setattr__(self, "time", _time(self.time))
        what = "a fraction in (0, 1] of the rotor's thrust left"
        r = validate.positive("remaining", self.remaining, what)
        if r > 1.0:
            raise config_error("remaining", self.remaining, what)
        object.__setattr__(self, "remaining", r)

    def to_dict(self) -> dict[str, Any]:
        """The ``[[fault]]`` table."""
        return {"kind": self.kind, "rotor": self.rotor, "time": self.time,
                "remaining": self.remaining}


@dataclass(frozen=True)
class StuckRotor:
    """From ``time`` on, rotor ``rotor`` turns at ``speed`` whatever is commanded.

    Parameters
    ----------
    rotor : int
        1..4, numbered as eq. (1).
    time : float
        When it happens, s (>= 0).
    speed : float or "current"
        The speed it is stuck at, rad/s (>= 0), or ``"current"``: its speed when
        the fault occurs.
    """

    kind: ClassVar[str] = "stuck_rotor"
    rotor: int
    time: float
    speed: float | str = "current"

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotor", _rotor(self.rotor))
        object.__setattr__(self, "time", _time(self.time))
        if self.speed != "current":
            object.__setattr__(self, "speed", validate.nonnegative(
                "speed", self.speed, "a rotor speed >= 0 in rad/s or \"current\""))

    def to_dict(self) -> dict[str, Any]:
        """The ``[[fault]]`` table."""
        return {"kind": self.kind, "rotor": self.rotor, "time": self.time, "speed": self.speed}


Fault = LossOfEffectiveness | StuckRotor
_FAULT_CLASSES: dict[str, type[LossOfEffectiveness] | type[StuckRotor]] = {
    "loss_of_effectiveness": LossOfEffectiveness, "stuck_rotor": StuckRotor}


def _fault(data: Any, where: str) -> Fault:
    """One ``[[fault]]`` table, by its ``kind``."""
    if not isinstance(data, dict):
        raise config_error(where, data, f"a table with a kind among {list(FAULT_KINDS)}")
    kind = data.get("kind")
    if kind not in _FAULT_CLASSES:
        raise config_error(f"{where}.kind", kind, f"one of {list(FAULT_KINDS)}")
    fcls = _FAULT_CLASSES[kind]
    keys = tuple(f.name for f in fields(fcls))
    required = ("rotor", "time", "remaining") if kind == "loss_of_effectiveness" else (
        "rotor", "time")
    d = validate.table(where, {k: v for k, v in data.items() if k != "kind"}, keys, required)
    return _prefixed(where, fcls, **d)


# ---------------------------------------------------------------------------
# ground
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Ground:
    """A horizontal ground plane.

    Parameters
    ----------
    enabled : bool
        False (default): no ground, as in the paper.
    max_impact_speed : float
        Largest vertical speed at touch-down that is not a crash, m/s (> 0;
        default 1.0, above PX4's default landing speed MPC_LAND_SPEED = 0.7 m/s).
    altitude : float
        Altitude of the plane in the earth frame, m (up positive, default 0:
        the plane through the origin; -2: two metres below it, so that a
        scenario flown at altitude 0 hovers 2 m above the ground).
    """

    enabled: bool = False
    max_impact_speed: float = 1.0
    altitude: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise config_error("enabled", self.enabled, "true or false")
        object.__setattr__(self, "max_impact_speed", validate.positive(
            "max_impact_speed", self.max_impact_speed, "a positive speed in m/s"))
        object.__setattr__(self, "altitude", validate.real(
            "altitude", self.altitude, "a finite altitude in m (up positive)"))

    @classmethod
    def from_dict(cls, data: Any, where: str = "ground") -> Ground:
        """Build from the ``[ground]`` table (enabled, max_impact_speed, altitude)."""
        d = validate.table(where, data, ("enabled", "max_impact_speed", "altitude"))
        return _prefixed(where, cls, **d)

    def to_dict(self) -> dict[str, Any]:
        """The ``[ground]`` table."""
        return {"enabled": self.enabled, "max_impact_speed": self.max_impact_speed,
                "altitude": self.altitude}


# ---------------------------------------------------------------------------
# conditions
# ---------------------------------------------------------------------------
_TOP = ("name", "description", "seed", "actuators", "sensors", "wind", "fault", "ground")


@dataclass(frozen=True)
class Conditions:
    """The conditions of a run (see the module docstring for the schema and meanings).

    Parameters
    ----------
    name, description : str
        Label and one line.
    seed : int
        Seed of the random streams (>= 0).
    actuators : Actuators
    sensors : Sensors
    wind : Wind
    faults : tuple of LossOfEffectiveness or StuckRotor
    ground : Ground
    path : str
        The file it was read from ("" when built in memory; not compared).

    Raises
    ------
    ConfigError
        On an invalid value, or rotor faults with the ``ideal`` actuator model.
    """

    name: str = "conditions"
    description: str = ""
    seed: int = 0
    actuators: Actuators = field(default_factory=Actuators)
    sensors: Sensors = field(default_factory=Sensors)
    wind: Wind = field(default_factory=Wind)
    faults: tuple[Fault, ...] = ()
    ground: Ground = field(default_factory=Ground)
    path: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        _text("name", self.name, nonempty=True)
        _text("description", self.description)
        object.__setattr__(self, "seed", validate.integer("seed", self.seed, 0))
        object.__setattr__(self, "faults", tuple(self.faults))
        for i, f in enumerate(self.faults):
            if not isinstance(f, LossOfEffectiveness | StuckRotor):
                raise config_error(f"fault[{i}]", f, "a LossOfEffectiveness or StuckRotor")
        if self.faults and not self.actuators.uses_rotors:
            raise config_error("actuators.model", self.actuators.model,
                               "'limited' or 'motor' when a [[fault]] is given (the ideal model "
                               "applies the wrench without rotors)")

    @property
    def is_ideal(self) -> bool:
        """True for the paper's world: ideal actuators and sensors, no wind, faults or ground."""
        return (not self.actuators.uses_rotors and self.sensors.is_ideal and self.wind.calm
                and not self.faults and not self.ground.enabled)

    def plant_for(self, vehicle: Vehicle) -> QuadrotorParams:
        """The plant parameters of ``vehicle`` under these conditions.

        With ``ideal`` actuators: no rotor bounds (the commanded wrench is
        applied as is); with ``limited`` or ``motor``: the vehicle's
        ``omega_min``/``omega_max``, so the engine clips the rotor speeds.

        Raises
        ------
        ConfigError
            If a fault does not fit the vehicle (:meth:`check_vehicle`).
        """
        self.check_vehicle(vehicle)
        return vehicle.to_params(rotor_limits=self.actuators.uses_rotors)

    def check_vehicle(self, vehicle: Vehicle) -> None:
        """Check what depends on the vehicle: stuck-rotor speeds within its rotor limits.

        Raises
        ------
        ConfigError
            Naming ``fault[i].speed``, the value and the vehicle's range.
        """
        lo, hi = vehicle.omega_min, vehicle.omega_max
        for i, f in enumerate(self.faults):
            if isinstance(f, StuckRotor) and f.speed != "current":
                speed = float(f.speed)
                if not lo <= speed <= hi:
                    raise config_error(
                        f"fault[{i}].speed", f.speed,
                        f"a rotor speed in [{lo:g}, {hi:g}] rad/s (vehicle '{vehicle.name}')")

    def check_run(self, duration: float, T: float) -> None:
        """Check what depends on the run: every event within it, a delay shorter than it.

        A fault or gust that starts after the end never acts, and a sensor delay
        of the whole run or more leaves the controller with the initial state
        only: the run would report ``ok`` for conditions it never met, so both
        are refused, and so is a delay above
        :data:`~iadrc.defaults.MAX_SENSOR_DELAY_S` (a run that "holds" psi
        through 10 s of lag reports ``ok`` with an ITAE of 1e9).

        Parameters
        ----------
        duration : float
            The run, s.
        T : float
            Control period, s (the unit of ``sensors.delay``).

        Raises
        ------
        ConfigError
            Naming the file, ``fault[i].time``, ``wind.gust[i].start`` or
            ``sensors.delay``, the value and the run.
        """
        with in_file(self.path, self.name):
            for i, f in enumerate(self.faults):
                if f.time > duration + TIME_TOL:
                    raise config_error(f"fault[{i}].time", f.time,
                                       f"a time within the run, at most its {duration:g} s (a "
                                       "fault after the end never happens)")
            for i, g in enumerate(self.wind.gusts):
                if g.start > duration + TIME_TOL:
                    raise config_error(f"wind.gust[{i}].start", g.start,
                                       f"a time within the run, at most its {duration:g} s (a "
                                       "gust after the end never blows)")
            periods = round(duration / T)
            if self.sensors.delay >= periods:
                raise config_error("sensors.delay", self.sensors.delay,
                                   f"fewer control periods than the run's {periods} (T = {T:g} s, "
                                   f"{duration:g} s): the controller would see only the initial "
                                   "state")
            if self.sensors.delay * T > MAX_SENSOR_DELAY_S + TIME_TOL:
                most = math.floor((MAX_SENSOR_DELAY_S + TIME_TOL) / T)
                raise config_error("sensors.delay", self.sensors.delay,
                                   f"a delay of at most {MAX_SENSOR_DELAY_S:g} s, {most} control "
                                   f"periods at T = {T:g} s (this one is "
                                   f"{self.sensors.delay * T:g} s: no quadrotor's sensors lag "
                                   "that long, and no controller here is stable with it)")

    # -- TOML -------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Any, name: str = "conditions", path: str = "") -> Conditions:
        """Validate a mapping (as read from TOML) into :class:`Conditions`.

        Parameters
        ----------
        data : dict
            The file's content.
        name : str
            Default name (the file's stem).
        path : str
            The file, for error messages and :attr:`path`.

        Raises
        ------
        ConfigError
            Naming ``<file>: <key path>``, the value and what is allowed.
        """
        with in_file(path, name):
            return cls._parse(data, name, path)

    @classmethod
    def _parse(cls, data: Any, name: str, path: str) -> Conditions:
        if data == {}:
            raise config_error("conditions", path or name, "a conditions file with at least one "
                               "entry (the file is empty; [actuators] model = \"ideal\" is the "
                               "paper's world)")
        d = validate.table("", data, _TOP, name="conditions")
        raw = d.get("fault", [])
        if not isinstance(raw, list):
            raise config_error("fault", raw, "an array of tables [[fault]]")
        kw: dict[str, Any] = {
            "name": d.get("name", name),
            "description": d.get("description", ""),
            "seed": validate.integer("seed", d.get("seed", 0), 0),
            "actuators": Actuators.from_dict(d.get("actuators", {})),
            "sensors": Sensors.from_dict(d.get("sensors", {})),
            "wind": Wind.from_dict(d.get("wind", {})),
            "faults": tuple(_fault(f, f"fault[{i}]") for i, f in enumerate(raw)),
            "ground": Ground.from_dict(d.get("ground", {})),
        }
        return cls(path=path, **kw)

    def to_dict(self) -> dict[str, Any]:
        """Nested mapping in the file schema (round-trips through :meth:`from_dict`)."""
        out: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "actuators": self.actuators.to_dict(),
            "sensors": self.sensors.to_dict(),
            "wind": self.wind.to_dict(),
            "ground": self.ground.to_dict(),
        }
        if self.faults:
            out["fault"] = [f.to_dict() for f in self.faults]
        return out

    def to_toml(self, path: str | Path) -> None:
        """Write the conditions as a TOML file in the schema of the module docstring."""
        Path(path).write_text(tomli_w.dumps(self.to_dict()))

    @classmethod
    def from_toml(cls, path: str | Path) -> Conditions:
        """Read a conditions file (the stem is the default name)."""
        return cls.from_dict(read_toml(path, "conditions"), name=Path(path).stem, path=str(path))


# ---------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------
def conditions_names() -> list[str]:
    """Names of the packaged conditions files, sorted."""
    return sorted(packaged_files(__package__))


def load_conditions(name_or_path: str | Path | Conditions) -> Conditions:
    """Load packaged conditions by name, or any conditions file by path.

    Parameters
    ----------
    name_or_path : str, Path or Conditions
        A packaged name (:func:`conditions_names`: ``"ideal"``, ``"realistic"``)
        or the path of a ``.toml`` file (anything ending in ``.toml``, containing
        a ``/`` or naming an existing file). :class:`Conditions` are returned as is.

    Returns
    -------
    Conditions

    Raises
    ------
    ConfigError
        Unknown name, missing file, not UTF-8, invalid TOML or any invalid entry
        (the message names the file and the key path).
    """
    if isinstance(name_or_path, Conditions):
        return name_or_path
    return load_named_file(name_or_path, "conditions", __package__, _build_conditions)


def _build_conditions(data: Any, name: str, path: str) -> Conditions:
    return Conditions.from_dict(data, name=name, path=path)


def list_conditions() -> list[Conditions]:
    """The packaged conditions, sorted by name."""
    return [load_conditions(n) for n in conditions_names()]
