"""Quadrotor plant parameters (the paper's Table A), validated, TOML in and out."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import tomli_w

from .errors import ConfigError, config_error
from .io import read_toml

if TYPE_CHECKING:  # numpy is imported where it is used: `import iadrc` stays light
    import numpy as np

__all__ = ["QuadrotorParams", "PARAM_INDEX", "N_PLANT", "INERTIA_TOLERANCE", "check_inertia"]

#: Position of each parameter in the flat plant vector the compiled kernels use.
PARAM_INDEX: dict[str, int] = {
    "m": 0,
    "g": 1,
    "Ix": 2,
    "Iy": 3,
    "Iz": 4,
    "b": 5,
    "d": 6,
    "l": 7,
    "omega_min": 8,
    "omega_max": 9,
}
#: Length of the flat plant vector.
N_PLANT = len(PARAM_INDEX)

_UNITS = {
    "Ix": "kg m^2",
    "Iy": "kg m^2",
    "Iz": "kg m^2",
    "m": "kg",
    "g": "m/s^2",
    "b": "N s^2",
    "d": "N m s^2",
    "l": "m",
    "omega_min": "rad/s",
    "omega_max": "rad/s",
}

#: Relative excess over the triangle inequalities of the principal inertias that is
#: accepted. A quadrotor is nearly flat (Iz close to Ix + Iy), and published figures
#: are measured and rounded: RotorPy's Crazyflie has Iz 1 % above Ix + Iy.
INERTIA_TOLERANCE = 0.02


def check_inertia(Ix: float, Iy: float, Iz: float, prefix: str = "") -> None:
    """Refuse principal inertias that no rigid body has.

    The principal moments of inertia of a rigid body satisfy the triangle
    inequalities ``Ix <= Iy + Iz``, ``Iy <= Ix + Iz`` and ``Iz <= Ix + Iy``
    (equality: a flat body); each is checked with :data:`INERTIA_TOLERANCE`.

    Parameters
    ----------
    Ix, Iy, Iz : float
        Positive principal moments of inertia, kg m^2.
    prefix : str
        Prefix of the field names in the message (``"body."`` for a vehicle file).

    Raises
    ------
    ConfigError
        Naming the inertia above the sum of the other two, that sum and the rule.
    """
    inertia = {"Ix": Ix, "Iy": Iy, "Iz": Iz}
    for name, value in inertia.items():
        a, b = (k for k in inertia if k != name)
        total = inertia[a] + inertia[b]
        if value > total * (1.0 + INERTIA_TOLERANCE):
            raise config_error(
                f"{prefix}{name}", value,
                f"at most {a} + {b} = {total:.6g} kg m^2 (+{INERTIA_TOLERANCE:.0%} for rounding): "
                "no rigid body has one principal inertia above the sum of the other two")


@dataclass(frozen=True)
class QuadrotorParams:
    """Physical parameters of the 6-DoF quadrotor, defaults from Table A.

    Parameters
    ----------
    Ix, Iy, Iz : float
        Principal moments of inertia, kg m^2 (Table A: 8.553e-3, 8.553e-3, 1.476e-2).
    m : float
        Total mass, kg (0.964).
    g : float
        Gravitational acceleration, m/s^2 (9.81).
    b : float
        Rotor thrust coefficient, N s^2 (7.66e-5): thrust of one rotor is b Omega^2.
    d : float
        Rotor drag (yaw-moment) coefficient, N m s^2 (5.63e-6).
    l : float
        Distance from the centre to each motor, m (0.22).
    omega_min : float
        Lowest rotor speed, rad/s (default 0).
    omega_max : float or None
        Highest rotor speed, rad/s; ``None`` (the default) means no upper bound.
        With ``omega_min = 0`` and ``omega_max = None`` (the defaults, the
        paper's world) the actuators are ideal: the commanded wrench is
        applied as it is, even one that needs a negative rotor speed squared
        (docs/readings.md#actuator-limits). With either bound set, rotor speeds
        are clipped to ``[omega_min, omega_max]`` (speed squared >= 0).

    Raises
    ------
    ConfigError
        If a value is not finite, or a physical value is zero or negative, the
        inertias are not those of a rigid body (:func:`check_inertia`), or
        ``omega_min >= omega_max``. The message names the field and the value.
    """

    Ix: float = 8.553e-3
    Iy: float = 8.553e-3
    Iz: float = 1.476e-2
    m: float = 0.964
    g: float = 9.81
    b: float = 7.66e-5
    d: float = 5.63e-6
    l: float = 0.22
    omega_min: float = 0.0
    omega_max: float | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "omega_max" and v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise config_error(f.name, v, f"a real number in {_UNITS[f.name]}")
            if not math.isfinite(v):
                raise config_error(f.name, v, f"a finite number in {_UNITS[f.name]}")
            if f.name == "omega_min":
                if v < 0:
                    raise config_error(f.name, v, "a rotor speed >= 0 rad/s")
            elif v <= 0:
                raise config_error(f.name, v, f"a positive number in {_UNITS[f.name]}")
        check_inertia(self.Ix, self.Iy, self.Iz)
        if self.omega_max is not None and self.omega_max <= self.omega_min:
            raise config_error(
                "omega_max", self.omega_max, f"a rotor speed above omega_min = {self.omega_min}"
            )

    # -- derived quantities -------------------------------------------------
    @property
    def hover_thrust(self) -> float:
        """Thrust that balances gravity, m g, in N."""
        return self.m * self.g

    @property
    def hover_rotor_speed(self) -> float:
        """Rotor speed at hover, sqrt(m g / 4 b), in rad/s (175.68 for Table A)."""
        return math.sqrt(self.m * self.g / (4.0 * self.b))

    @property
    def rotor_bounds_active(self) -> bool:
        """True when a rotor-speed bound is set: the engine then clips rotor speeds."""
        return self.omega_max is not None or self.omega_min > 0.0

    def with_changes(self, **changes: float) -> QuadrotorParams:
        """Return a copy with some fields replaced (validated again)."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            name = sorted(unknown)[0]
            raise config_error(name, changes[name], f"one of {sorted(PARAM_INDEX)}")
        return replace(self, **changes)

    def to_array(self) -> np.ndarray:
        """Flat vector for the compiled kernels, laid out as :data:`PARAM_INDEX`.

        Returns
        -------
        numpy.ndarray, shape (10,)
            ``[m, g, Ix, Iy, Iz, b, d, l, omega_min, omega_max]``; an absent
            ``omega_max`` is stored as ``inf``.
        """
        import numpy as np

        out = np.empty(N_PLANT)
        for name, i in PARAM_INDEX.items():
            v = getattr(self, name)
            out[i] = math.inf if v is None else float(v)
        return out

    # -- TOML ---------------------------------------------------------------
    def to_dict(self) -> dict[str, float]:
        """Plain dictionary (``omega_max`` left out when unbounded)."""
        d = asdict(self)
        if d["omega_max"] is None:
            del d["omega_max"]
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "plant") -> QuadrotorParams:
        """Build from a mapping, rejecting unknown keys.

        Parameters
        ----------
        data : dict
            Field names to values; missing fields take Table A's defaults.
        where : str
            Key path prefix used in error messages.
        """
        if not isinstance(data, dict):
            raise config_error(where, data, "a table of plant parameters")
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise config_error(f"{where}.{key}", data[key], f"a key among {sorted(known)}")
        try:
            return cls(**data)
        except ConfigError as exc:
            raise ConfigError(f"{where}.{exc}") from None

    def to_toml(self, path: str | Path) -> None:
        """Write the parameters to a TOML file (a ``[plant]`` table)."""
        Path(path).write_text(tomli_w.dumps({"plant": self.to_dict()}))

    @classmethod
    def from_toml(cls, path: str | Path) -> QuadrotorParams:
        """Read parameters from a TOML file with a ``[plant]`` table (or top-level keys)."""
        data = read_toml(path, "plant")
        return cls.from_dict(data.get("plant", data))
