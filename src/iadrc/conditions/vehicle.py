"""The real quadrotor as a data file: rigid body, rotors, motors and parasitic drag.

A vehicle is a TOML file; the packaged ones live in ``iadrc/conditions/vehicles/``
and are loaded by name (``paper``, ``crazyflie``, ``hummingbird``), any other
file by path. Schema (SI units throughout)::

    name = "paper"               # optional, default the file's stem
    description = "one line"     # optional
    source = "citation"          # required: where the numbers come from
    frame = "plus"               # optional: "plus" (default) or "x", see below

    [body]
    m = 0.964                    # mass, kg                      (required)
    Ix = 8.553e-3                # principal inertias, kg m^2    (required; each at
    Iy = 8.553e-3                #   most the sum of the other two, as in any rigid body)
    Iz = 1.476e-2
    g = 9.81                     # gravity, m/s^2 (default 9.81)

    [rotors]
    b = 7.66e-5                  # thrust per rotor = b Omega^2, N s^2    (required)
    d = 5.63e-6                  # yaw drag torque per rotor = d Omega^2, N m s^2 (required)
    l = 0.22                     # centre to rotor axis, m                (required)
    omega_min = 0.0              # lowest (idle) rotor speed, rad/s (default 0)
    omega_max = 277.78           # highest rotor speed, rad/s             (required)

    [motor]                      # optional: first-order rotor-speed lag
    tau = 0.02                   # time constant, s, both directions (default 0 = instantaneous)
    # or tau_up = 0.0125 and tau_down = 0.025: speeding up / slowing down
    noise_std = 0.0              # std of the rotor-speed noise, rad/s (default 0)

    [drag]                       # optional: parasitic drag per body axis x, y, z
    c_lin = [0.0, 0.0, 0.0]      # linear coefficients, N s/m (default 0)
    c_quad = [0.0, 0.0, 0.0]     # quadratic coefficients, N s^2/m^2 (default 0)

    [control]                    # optional: the flight firmware's loop
    period = 0.002               # s, its attitude control period (default: the
                                 # paper's 0.01 s for iadrc design and compare)

Meaning of the entries, for the simulator:

* Rotors, numbered as eq. (1) of this project (:func:`iadrc.model.mix_kernel`):
  with the body frame x forward, y right, z down and the thrust along -z,
  ``tau_x = b l (O3^2 - O1^2)``, ``tau_y = b l (O4^2 - O2^2)`` and
  ``tau_z = d (O2^2 + O4^2 - O1^2 - O3^2)`` put rotor 1 on the +y arm (right),
  rotor 2 on -x (rear), rotor 3 on -y (left) and rotor 4 on +x (front), a plus
  configuration; rotors 2 and 4 spin counter-clockwise seen from above (their
  reaction torque is +z, i.e. nose right), rotors 1 and 3 clockwise.
* ``frame = "x"``: the airframe is an X. Its body axes in the file are the
  airframe's axes turned 45 degrees about z, so that each arm lies on a body
  axis; in that frame an X with arm length ``a`` *is* a plus with ``l = a``,
  exactly, for thrust and all three torques. The inertia given is the one in
  that turned frame (for ``Ix = Iy`` it is the same; otherwise the mean is
  taken and the product of inertia ``(Ix - Iy)/2`` it would have is dropped, as
  each file says). Headings and x-y references are then 45 degrees from the
  airframe's marked nose (:attr:`Vehicle.heading_offset_deg`). Setting
  ``l = a/sqrt(2)`` instead would be wrong with this mixer: it keeps two rotors
  per axis, so it would halve the roll and pitch authority of the X.
* Motor: each rotor's speed follows ``dO/dt = (O_cmd - O)/tau``, with
  ``tau_up`` while ``O_cmd > O`` and ``tau_down`` otherwise; 0 means the speed
  is the command. ``noise_std``: zero-mean Gaussian noise added to each
  rotor's speed, drawn once per control period and held (as RotorPy's
  ``motor_noise_std``), then clipped to the limits.
* Drag: a force on the body, ``F_i = -(c_lin_i + c_quad_i |v_a|) v_a_i`` for
  each body axis ``i``, where ``v_a`` is the body-frame air-relative velocity
  (velocity minus wind) and ``|v_a|`` its norm (RotorPy's parasitic drag form,
  so RotorPy's ``c_Dx, c_Dy, c_Dz`` are ``c_quad``).

Every value is validated; an error names the file, the key path, the value and
what is allowed, e.g. ``paper.toml: body.m = -1.0 is invalid: a positive finite
number in kg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import tomli_w

from .. import defaults, validate
from ..errors import config_error, in_file
from ..io import load_named_file, packaged_files, read_toml
from ..params import QuadrotorParams, check_inertia

__all__ = ["Vehicle", "FRAMES", "load_vehicle", "list_vehicles", "vehicle_names"]

#: Packaged vehicle files live in this package.
VEHICLES_PACKAGE = f"{__package__}.vehicles"

#: Airframe layouts: ``plus`` as the mixer; ``x`` mapped by a 45-degree body frame.
FRAMES = ("plus", "x")

# field -> (key path in the file, rule, unit); rule: pos, nonneg, vec3
_NUMBERS: dict[str, tuple[str, str, str]] = {
    "m": ("body.m", "pos", "kg"),
    "Ix": ("body.Ix", "pos", "kg m^2"),
    "Iy": ("body.Iy", "pos", "kg m^2"),
    "Iz": ("body.Iz", "pos", "kg m^2"),
    "g": ("body.g", "pos", "m/s^2"),
    "b": ("rotors.b", "pos", "N s^2"),
    "d": ("rotors.d", "pos", "N m s^2"),
    "l": ("rotors.l", "pos", "m"),
    "omega_min": ("rotors.omega_min", "nonneg", "rad/s"),
    "omega_max": ("rotors.omega_max", "pos", "rad/s"),
    "tau_up": ("motor.tau_up", "nonneg", "s"),
    "tau_down": ("motor.tau_down", "nonneg", "s"),
    "motor_noise_std": ("motor.noise_std", "nonneg", "rad/s"),
    "c_lin": ("drag.c_lin", "vec3", "N s/m"),
    "c_quad": ("drag.c_quad", "vec3", "N s^2/m^2"),
}
_TOP = ("name", "description", "source", "frame", "body", "rotors", "motor", "drag", "control")
_BODY = (("m", "Ix", "Iy", "Iz", "g"), ("m", "Ix", "Iy", "Iz"))
_ROTORS = (("b", "d", "l", "omega_min", "omega_max"), ("b", "d", "l", "omega_max"))
_MOTOR_KEYS = ("tau", "tau_up", "tau_down", "noise_std")
_DRAG_KEYS = ("c_lin", "c_quad")
_ZERO3 = (0.0, 0.0, 0.0)


def _vec3(where: str, v: Any, unit: str) -> tuple[float, float, float]:
    """Three finite numbers >= 0 (one per body axis x, y, z)."""
    what = f"three finite numbers >= 0 in {unit}, one per body axis [x, y, z]"
    if isinstance(v, str) or not hasattr(v, "__len__") or len(v) != 3:
        raise config_error(where, v, what)
    out = tuple(validate.nonnegative(f"{where}[{i}]", x, what) for i, x in enumerate(v))
    return out[0], out[1], out[2]


def _text(where: str, v: Any, nonempty: bool = False) -> str:
    if not isinstance(v, str) or (nonempty and not v.strip()):
        raise config_error(where, v, "a non-empty string" if nonempty else "a string")
    return v


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """A quadrotor airframe: rigid body, rotor limits, motor lag and parasitic drag.

    All arguments are keyword-only; see the module docstring for the file schema
    and the meaning of each entry.

    Parameters
    ----------
    m : float
        Mass, kg.
    Ix, Iy, Iz : float
        Principal moments of inertia about the body axes, kg m^2.
    b : float
        Rotor thrust coefficient, N s^2: one rotor's thrust is ``b Omega^2``.
    d : float
        Rotor drag (yaw-moment) coefficient, N m s^2: ``d Omega^2``.
    l : float
        Distance from the centre to each rotor axis, m.
    omega_max : float
        Highest rotor speed, rad/s (finite; above the hover speed).
    omega_min : float
        Lowest (idle) rotor speed, rad/s, >= 0 and below the hover speed (default 0).
    g : float
        Gravitational acceleration, m/s^2 (default 9.81).
    tau_up, tau_down : float
        First-order time constants of the rotor speed when speeding up and
        slowing down, s (>= 0; 0 = instantaneous). ``tau_down`` defaults to
        ``tau_up``; both default to 0.
    motor_noise_std : float
        Standard deviation of the noise on each rotor's speed, rad/s (default 0).
    c_lin : tuple of 3 float
        Linear parasitic drag per body axis x, y, z, N s/m (default 0).
    c_quad : tuple of 3 float
        Quadratic parasitic drag per body axis x, y, z, N s^2/m^2 (default 0).
    name, description : str
        Label and one line.
    source : str
        Citation: where the numbers come from (required in files).
    frame : {"plus", "x"}
        The airframe's layout; ``"x"``: the body axes are the airframe's turned
        45 degrees (module docstring).
    control_period : float or None
        The period its flight firmware runs its attitude control at, s
        (``[control] period``; the Crazyflie's 0.002, 500 Hz). ``iadrc design``
        and ``iadrc compare`` design and fly at it by default; None (not given):
        the paper's 0.01 s. A scenario flown by ``iadrc simulate`` keeps its own T.
    path : str
        The file it was read from ("" when built in memory; not compared).

    Raises
    ------
    ConfigError
        On any invalid value, naming the key path (``body.m``, ``rotors.omega_max``,
        ...), the value and what is allowed; also when the hover speed is not
        strictly between ``omega_min`` and ``omega_max``, or when one principal
        inertia is above the sum of the other two (no rigid body has that:
        :func:`iadrc.params.check_inertia`).
    """

    m: float
    Ix: float
    Iy: float
    Iz: float
    b: float
    d: float
    l: float
    omega_max: float
    omega_min: float = 0.0
    g: float = 9.81
    tau_up: float = 0.0
    tau_down: float | None = None
    motor_noise_std: float = 0.0
    c_lin: tuple[float, float, float] = _ZERO3
    c_quad: tuple[float, float, float] = _ZERO3
    name: str = "vehicle"
    description: str = ""
    source: str = ""
    frame: str = "plus"
    control_period: float | None = None
    path: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if self.tau_down is None:
            object.__setattr__(self, "tau_down", self.tau_up)
        for name, (where, rule, unit) in _NUMBERS.items():
            v = getattr(self, name)
            if rule == "vec3":
                x: Any = _vec3(where, v, unit)
            elif rule == "pos":
                x = validate.positive(where, v, f"a positive finite number in {unit}")
            else:
                x = validate.nonnegative(where, v, f"a finite number >= 0 in {unit}")
            object.__setattr__(self, name, x)
        _text("name", self.name, nonempty=True)
        _text("description", self.description)
        _text("source", self.source)
        if self.frame not in FRAMES:
            raise config_error("frame", self.frame, f"one of {list(FRAMES)}")
        if self.control_period is not None:
            object.__setattr__(self, "control_period",
                               validate.control_period("control.period", self.control_period))
        check_inertia(self.Ix, self.Iy, self.Iz, prefix="body.")
        self._check_speeds()

    def period(self, given: float | None = None) -> float:
        """The control period to design and fly this vehicle at, s.

        ``given`` (a command's ``--T``) when set; else the vehicle's ``[control]
        period`` (the rate its firmware runs its attitude control at); else the
        paper's :data:`iadrc.defaults.T`.
        """
        if given is not None:
            return given
        return self.control_period if self.control_period is not None else defaults.T

    def _check_speeds(self) -> None:
        lo, hi, hover = self.omega_min, self.omega_max, self.hover_rotor_speed
        if not hi > lo:
            raise config_error("rotors.omega_max", hi, f"a rotor speed above omega_min = {lo:g} "
                               "rad/s")
        if not hi > hover:
            raise config_error(
                "rotors.omega_max", hi,
                f"a rotor speed above the hover speed {hover:.6g} rad/s (the thrust-to-weight "
                f"ratio would be {self.thrust_to_weight:.4g} <= 1: the vehicle could not hover)")
        if not lo < hover:
            raise config_error(
                "rotors.omega_min", lo,
                f"an idle speed below the hover speed {hover:.6g} rad/s (at idle the vehicle "
                "would still climb)")

    # -- derived quantities -------------------------------------------------
    @property
    def hover_thrust(self) -> float:
        """Thrust that balances gravity, ``m g``, in N (:attr:`QuadrotorParams.hover_thrust`)."""
        return self.to_params().hover_thrust

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed at hover, in rad/s (:attr:`QuadrotorParams.hover_rotor_speed`)."""
        return self.to_params().hover_rotor_speed

    @property
    def max_thrust(self) -> float:
        """Total thrust with every rotor at ``omega_max``, ``4 b omega_max^2``, in N."""
        return 4.0 * self.b * self.omega_max**2

    @property
    def min_thrust(self) -> float:
        """Total thrust with every rotor at ``omega_min``, ``4 b omega_min^2``, in N."""
        return 4.0 * self.b * self.omega_min**2

    @property
    def thrust_to_weight(self) -> float:
        """Thrust-to-weight ratio ``4 b omega_max^2 / (m g)`` (dimensionless)."""
        return self.max_thrust / self.hover_thrust

    @property
    def hover_speed_fraction(self) -> float:
        """Hover speed as a fraction of ``omega_max`` (``1/sqrt(thrust_to_weight)`` at idle 0)."""
        return self.hover_rotor_speed / self.omega_max

    @property
    def max_roll_torque(self) -> float:
        """Largest roll torque, ``b l (omega_max^2 - omega_min^2)`` (rotor 3 full, 1 idle), N m."""
        return self.b * self.l * (self.omega_max**2 - self.omega_min**2)

    @property
    def max_pitch_torque(self) -> float:
        """Largest pitch torque, ``b l (omega_max^2 - omega_min^2)`` (rotor 4 full, 2 idle), N m."""
        return self.max_roll_torque

    @property
    def max_yaw_torque(self) -> float:
        """Largest yaw torque, ``2 d (omega_max^2 - omega_min^2)`` (2, 4 full; 1, 3 idle), N m."""
        return 2.0 * self.d * (self.omega_max**2 - self.omega_min**2)

    def _hover_margin(self) -> float:
        """Largest change of Omega^2 about hover within the limits, rad^2/s^2."""
        s_h = self.hover_rotor_speed**2
        return min(self.omega_max**2 - s_h, s_h - self.omega_min**2)

    @property
    def max_roll_torque_at_hover(self) -> float:
        """Largest roll (or pitch) torque while holding the hover thrust, ``2 b l dS``, N m.

        ``dS = min(omega_max^2 - O_h^2, O_h^2 - omega_min^2)`` is the room about the
        hover speed ``O_h``; with no upper limit and idle 0 this is ``b l m g / (2 b)``.
        """
        return 2.0 * self.b * self.l * self._hover_margin()

    @property
    def max_yaw_torque_at_hover(self) -> float:
        """Largest yaw torque while holding the hover thrust, ``4 d dS``, N m (see roll)."""
        return 4.0 * self.d * self._hover_margin()

    @property
    def max_angular_acceleration(self) -> tuple[float, float, float]:
        """Largest roll, pitch, yaw accelerations from rest, ``tau_max / I``, rad/s^2."""
        return (self.max_roll_torque / self.Ix, self.max_pitch_torque / self.Iy,
                self.max_yaw_torque / self.Iz)

    @property
    def heading_offset_deg(self) -> float:
        """Angle from the airframe's marked nose to this body x axis, degrees (45 for an X)."""
        return 45.0 if self.frame == "x" else 0.0

    @property
    def has_drag(self) -> bool:
        """True when any parasitic drag coefficient is non-zero (else wind exerts no force)."""
        return any(self.c_lin) or any(self.c_quad)

    def derived(self) -> dict[str, tuple[float, str]]:
        """The derived quantities by name, each ``(value, unit)``, for listings and reports."""
        ax, ay, az = self.max_angular_acceleration
        return {
            "hover_thrust": (self.hover_thrust, "N"),
            "hover_rotor_speed": (self.hover_rotor_speed, "rad/s"),
            "max_thrust": (self.max_thrust, "N"),
            "thrust_to_weight": (self.thrust_to_weight, ""),
            "hover_speed_fraction": (self.hover_speed_fraction, ""),
            "max_roll_torque": (self.max_roll_torque, "N m"),
            "max_yaw_torque": (self.max_yaw_torque, "N m"),
            "max_roll_torque_at_hover": (self.max_roll_torque_at_hover, "N m"),
            "max_yaw_torque_at_hover": (self.max_yaw_torque_at_hover, "N m"),
            "max_roll_acceleration": (ax, "rad/s^2"),
            "max_pitch_acceleration": (ay, "rad/s^2"),
            "max_yaw_acceleration": (az, "rad/s^2"),
        }

    # -- conversions ----------------------------------------------------------
    def to_params(self, *, rotor_limits: bool = False) -> QuadrotorParams:
        """The rigid body and rotor coefficients the existing kernels use.

        Parameters
        ----------
        rotor_limits : bool
            False (default): no rotor-speed bounds (``omega_min = 0``,
            ``omega_max = None``), i.e. the ideal actuators of the paper; for the
            paper vehicle this equals ``QuadrotorParams()`` (Table A). True: carry
            ``omega_min`` and ``omega_max``, so the simulator clips the rotor speeds
            (the ``limited`` and ``motor`` actuator models).

        Returns
        -------
        QuadrotorParams
        """
        lim = {"omega_min": self.omega_min, "omega_max": self.omega_max} if rotor_limits else {}
        return QuadrotorParams(Ix=self.Ix, Iy=self.Iy, Iz=self.Iz, m=self.m, g=self.g,
                               b=self.b, d=self.d, l=self.l, **lim)

    def with_changes(self, **changes: Any) -> Vehicle:
        """A copy with some fields replaced (validated again).

        Changing ``tau_up`` alone also changes ``tau_down`` when the two were equal
        (a symmetric motor stays symmetric).

        Raises
        ------
        ConfigError
            For an unknown field name or an invalid value.
        """
        known = [f.name for f in fields(self)]
        for key in changes:
            if key not in known:
                raise config_error(key, changes[key], f"a Vehicle field among {known}")
        if "tau_up" in changes and "tau_down" not in changes and self.tau_down == self.tau_up:
            changes["tau_down"] = changes["tau_up"]
        return replace(self, **changes)

    def with_thrust_to_weight(self, ratio: float) -> Vehicle:
        """A copy whose ``omega_max`` gives the thrust-to-weight ratio ``ratio``.

        ``omega_max = sqrt(ratio m g / (4 b))``, so ``4 b omega_max^2 = ratio m g``.

        Parameters
        ----------
        ratio : float
            Thrust-to-weight ratio, > 1 (dimensionless).

        Returns
        -------
        Vehicle

        Raises
        ------
        ConfigError
            If ``ratio`` is not a finite number above 1, or the new ``omega_max``
            is not above ``omega_min``.
        """
        r = validate.real("thrust_to_weight", ratio,
                          "a finite thrust-to-weight ratio above 1 (the vehicle must hover)")
        if not r > 1.0:
            raise config_error("thrust_to_weight", ratio,
                               "a finite thrust-to-weight ratio above 1 (the vehicle must hover)")
        return replace(self, omega_max=math.sqrt(r * self.m * self.g / (4.0 * self.b)))

    # -- TOML -------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Nested mapping in the file schema (round-trips through :meth:`from_dict`)."""
        motor: dict[str, float] = {}
        if self.tau_up == self.tau_down:
            motor["tau"] = self.tau_up
        else:
            motor["tau_up"] = self.tau_up
            motor["tau_down"] = float(self.tau_down or 0.0)
        motor["noise_std"] = self.motor_noise_std
        # [control] only when declared, so a vehicle without it keeps its digest
        control = {} if self.control_period is None else {
            "control": {"period": self.control_period}}
        return control | {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "frame": self.frame,
            "body": {"m": self.m, "Ix": self.Ix, "Iy": self.Iy, "Iz": self.Iz, "g": self.g},
            "rotors": {"b": self.b, "d": self.d, "l": self.l, "omega_min": self.omega_min,
                       "omega_max": self.omega_max},
            "motor": motor,
            "drag": {"c_lin": list(self.c_lin), "c_quad": list(self.c_quad)},
        }

    @classmethod
    def from_dict(cls, data: Any, name: str = "vehicle", path: str = "") -> Vehicle:
        """Validate a mapping (as read from TOML) into a :class:`Vehicle`.

        Parameters
        ----------
        data : dict
            The file's content, in the schema of the module docstring.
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
    def _parse(cls, data: Any, name: str, path: str) -> Vehicle:
        if data == {}:
            raise config_error("vehicle", path or name, "a vehicle file with a source and "
                               "[body] and [rotors] tables (the file is empty)")
        validate.table("", data, _TOP, ("source", "body", "rotors"), name="vehicle")
        body = validate.table("body", data["body"], *_BODY)
        rotors = validate.table("rotors", data["rotors"], *_ROTORS)
        motor = validate.table("motor", data.get("motor", {}), _MOTOR_KEYS)
        drag = validate.table("drag", data.get("drag", {}), _DRAG_KEYS)
        control = validate.table("control", data.get("control", {}), ("period",))
        kw: dict[str, Any] = {**body, **rotors, **_motor_fields(motor)}
        kw.update({k: v for k, v in drag.items()})
        if "period" in control:
            kw["control_period"] = control["period"]
        kw["source"] = _text("source", data["source"], nonempty=True)
        for key in ("name", "description", "frame"):
            if key in data:
                kw[key] = data[key]
        kw.setdefault("name", name)
        return cls(path=path, **kw)

    def to_toml(self, path: str | Path) -> None:
        """Write the vehicle as a TOML file in the schema of the module docstring."""
        Path(path).write_text(tomli_w.dumps(self.to_dict()))

    @classmethod
    def from_toml(cls, path: str | Path) -> Vehicle:
        """Read a vehicle file (the stem is the default name)."""
        return cls.from_dict(read_toml(path, "vehicle"), name=Path(path).stem, path=str(path))


def _motor_fields(motor: dict[str, Any]) -> dict[str, Any]:
    """The ``[motor]`` table as Vehicle fields: ``tau`` or ``tau_up``/``tau_down``."""
    out: dict[str, Any] = {}
    if "tau" in motor:
        for key in ("tau_up", "tau_down"):
            if key in motor:
                raise config_error(f"motor.{key}", motor[key],
                                   "left out when motor.tau is given (tau sets both directions)")
        validate.nonnegative("motor.tau", motor["tau"], "a finite number >= 0 in s")
        out["tau_up"] = out["tau_down"] = motor["tau"]
    elif "tau_down" in motor and "tau_up" not in motor:
        raise config_error("motor.tau_up", None,
                           "a required key when motor.tau_down is given (or give motor.tau)")
    else:
        for key in ("tau_up", "tau_down"):
            if key in motor:
                out[key] = motor[key]
    if "noise_std" in motor:
        out["motor_noise_std"] = motor["noise_std"]
    return out


# ---------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------
def vehicle_names() -> list[str]:
    """Names of the packaged vehicles, sorted."""
    return sorted(packaged_files(VEHICLES_PACKAGE))


def load_vehicle(name_or_path: str | Path | Vehicle) -> Vehicle:
    """Load a packaged vehicle by name, or any vehicle file by path.

    Parameters
    ----------
    name_or_path : str, Path or Vehicle
        A packaged name (:func:`vehicle_names`, e.g. ``"paper"``) or the path of
        a ``.toml`` file (anything ending in ``.toml``, containing a ``/`` or
        naming an existing file). A :class:`Vehicle` is returned as is.

    Returns
    -------
    Vehicle

    Raises
    ------
    ConfigError
        Unknown name, missing file, not UTF-8, invalid TOML or any invalid entry
        (the message names the file and the key path).
    """
    if isinstance(name_or_path, Vehicle):
        return name_or_path
    return load_named_file(name_or_path, "vehicle", VEHICLES_PACKAGE, _build_vehicle)


def _build_vehicle(data: Any, name: str, path: str) -> Vehicle:
    return Vehicle.from_dict(data, name=name, path=path)


def list_vehicles() -> list[Vehicle]:
    """The packaged vehicles, sorted by name."""
    return [load_vehicle(n) for n in vehicle_names()]
