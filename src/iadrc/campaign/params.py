"""The parameters a campaign can vary, and how a sampled value changes a vehicle or conditions.

Names are dotted paths (units SI, as in the vehicle and conditions files):

* ``vehicle.<field>`` for ``m, Ix, Iy, Iz, b, d, l, omega_min, omega_max,
  tau_up, tau_down, motor_noise_std``; ``vehicle.tau`` sets both motor time
  constants; ``vehicle.c_lin`` / ``vehicle.c_quad`` set the drag coefficient
  of all three body axes; ``vehicle.thrust_to_weight`` sizes the motors: it
  sets ``omega_max`` so that ``4 b omega_max^2 = ratio m g`` with the
  vehicle's *nominal* mass and thrust coefficient, before any other vehicle
  parameter is applied. A sampled payload (``vehicle.m``) then lowers the
  ratio of the vehicle as flown (``ratio m_nominal / m``), as a heavier load
  would on a real airframe.
* ``sensors.noise_scale`` multiplies every channel's white-noise standard
  deviation, ``sensors.walk_scale`` every random-walk intensity;
  ``sensors.noise_std.<channel>`` sets one channel's (channel names of
  :data:`iadrc.vocab.STATE_NAMES`); ``sensors.delay`` the delay in whole
  control periods (whole numbers only).
* ``wind.w20`` the Dryden intensity (wind speed at 6 m; the conditions must
  have turbulence), ``wind.steady.x|y|z`` the steady wind (NED);
  ``wind.gust.amplitude`` (peak speed along the first gust's direction, north
  if it has none), ``wind.gust.start``, ``wind.gust.length`` the first gust.
* ``fault.time``, ``fault.remaining`` (loss of effectiveness) and
  ``fault.rotor`` the first fault.

A gust or fault parameter for conditions that have none adds one, with the
defaults of :data:`NEW_GUST` and :data:`NEW_FAULT` for what is not sampled.

The controller is not told of the sampled values: it is built once for the
campaign's nominal vehicle (what its designer knows), and each run flies the
sampled vehicle in the sampled conditions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from ..conditions import Conditions, Gust, LossOfEffectiveness, StuckRotor, Vehicle
from ..errors import ConfigError, config_error
from ..vocab import STATE_NAMES

__all__ = ["PARAMETERS", "NEW_GUST", "NEW_FAULT", "DrawError", "apply_values",
           "check_parameter"]

_VEHICLE_FIELDS = ("m", "Ix", "Iy", "Iz", "b", "d", "l", "omega_min", "omega_max", "tau_up",
                   "tau_down", "motor_noise_std")

#: Every parameter name a campaign may vary, with its unit.
PARAMETERS: dict[str, str] = {
    **{f"vehicle.{f}": u for f, u in zip(
        _VEHICLE_FIELDS, ("kg", "kg m^2", "kg m^2", "kg m^2", "N s^2", "N m s^2", "m", "rad/s",
                          "rad/s", "s", "s", "rad/s"), strict=True)},
    "vehicle.tau": "s",
    "vehicle.c_lin": "N s/m",
    "vehicle.c_quad": "N s^2/m^2",
    "vehicle.thrust_to_weight": "1",
    "sensors.noise_scale": "1",
    "sensors.walk_scale": "1",
    "sensors.delay": "control periods",
    **{f"sensors.noise_std.{ch}": "state unit" for ch in STATE_NAMES},
    "wind.w20": "m/s",
    "wind.steady.x": "m/s",
    "wind.steady.y": "m/s",
    "wind.steady.z": "m/s",
    "wind.gust.amplitude": "m/s",
    "wind.gust.start": "s",
    "wind.gust.length": "s",
    "fault.time": "s",
    "fault.remaining": "1",
    "fault.rotor": "1",
}

#: A gust added by a gust parameter when the conditions have none: start s, length s, peak m/s.
NEW_GUST = {"start": 20.0, "length": 3.0, "amplitude": 3.0}
#: A loss of effectiveness added by a fault parameter when the conditions have none.
NEW_FAULT = {"rotor": 1, "time": 20.0, "remaining": 0.7}


def check_parameter(where: str, name: str, conditions: Conditions) -> None:
    """Refuse an unknown parameter name, or one the conditions cannot take.

    Raises
    ------
    ConfigError
        Naming ``where``: an unknown name (listing the known ones), ``wind.w20``
        without turbulence, a fault parameter with the ideal actuator model.
    """
    if name not in PARAMETERS:
        raise config_error(where, name, f"a parameter among {sorted(PARAMETERS)}")
    if name == "wind.w20" and conditions.wind.dryden is None:
        raise config_error(where, name, f"a parameter the conditions {conditions.name!r} have "
                           "(they have no [wind.dryden] turbulence)")
    if name.startswith("fault.") and not conditions.actuators.uses_rotors:
        raise config_error(where, name, f"a parameter the conditions {conditions.name!r} can take "
                           "(faults need actuators.model 'limited' or 'motor')")
    if name == "fault.remaining" and any(isinstance(f, StuckRotor) for f in conditions.faults[:1]):
        raise config_error(where, name, "a parameter of a loss of effectiveness (the first fault "
                           "of the conditions is a stuck rotor)")


def _vehicle(v: Vehicle, values: Mapping[str, tuple[float, bool]]) -> Vehicle:
    if "vehicle.thrust_to_weight" in values:     # the motors' size, at the nominal mass
        x, rel = values["vehicle.thrust_to_weight"]
        v = v.with_thrust_to_weight(v.thrust_to_weight * x if rel else x)
    changes: dict[str, Any] = {}
    for name, (x, rel) in values.items():
        f = name.split(".", 1)[1]
        if f == "thrust_to_weight":
            continue
        if f in ("c_lin", "c_quad"):
            base = getattr(v, f)
            changes[f] = tuple(b * x for b in base) if rel else (x, x, x)
            continue
        targets = ("tau_up", "tau_down") if f == "tau" else (f,)
        for t in targets:
            changes[t] = getattr(v, t) * x if rel else x
    return v.with_changes(**changes) if changes else v


def _scaled(base: tuple[float, ...], x: float) -> tuple[float, ...]:
    return tuple(b * x for b in base)


def _sensors(c: Conditions, values: Mapping[str, tuple[float, bool]]) -> Conditions:
    s = c.sensors
    noise = list(s.noise_std)
    changes: dict[str, Any] = {}
    for name, (x, rel) in values.items():
        key = name.split(".", 1)[1]
        if key == "noise_scale":
            noise = list(_scaled(tuple(noise), x))
        elif key == "walk_scale":
            changes["walk_std"] = _scaled(s.walk_std, x)
        elif key == "delay":
            d = s.delay * x if rel else x
            if d != math.floor(d):
                raise config_error(name, x, "a whole number of control periods")
            changes["delay"] = int(d)
        else:
            i = STATE_NAMES.index(key.split(".", 1)[1])
            noise[i] = noise[i] * x if rel else x
    return replace(c, sensors=replace(s, noise_std=tuple(noise), **changes))


def _wind(c: Conditions, values: Mapping[str, tuple[float, bool]]) -> Conditions:
    w = c.wind
    steady = list(w.steady)
    dryden = w.dryden
    gusts = list(w.gusts)
    gust = gusts[0] if gusts else None
    g = {"start": gust.start if gust else NEW_GUST["start"],
         "length": gust.length if gust else NEW_GUST["length"]}
    amp = gust.amplitude if gust else (NEW_GUST["amplitude"], 0.0, 0.0)
    speed = math.sqrt(sum(a * a for a in amp))
    unit = tuple(a / speed for a in amp) if speed > 0 else (1.0, 0.0, 0.0)
    touched_gust = False
    for name, (x, rel) in values.items():
        key = name.split(".", 1)[1]
        if key == "w20" and dryden is not None:
            dryden = replace(dryden, w20=dryden.w20 * x if rel else x)
        elif key.startswith("steady."):
            i = "xyz".index(key[-1])
            steady[i] = steady[i] * x if rel else x
        elif key.startswith("gust."):
            touched_gust = True
            f = key.split(".", 1)[1]
            if f == "amplitude":
                speed = speed * x if rel else x
            else:
                g[f] = g[f] * x if rel else x
    if touched_gust:
        new = Gust(g["start"], g["length"], tuple(u * speed for u in unit))  # type: ignore[arg-type]
        gusts = [new, *gusts[1:]]
    return replace(c, wind=replace(w, steady=tuple(steady), dryden=dryden,  # type: ignore[arg-type]
                                   gusts=tuple(gusts)))


def _faults(c: Conditions, values: Mapping[str, tuple[float, bool]]) -> Conditions:
    faults = list(c.faults)
    first = faults[0] if faults else LossOfEffectiveness(**NEW_FAULT)  # type: ignore[arg-type]
    changes: dict[str, Any] = {}
    for name, (x, rel) in values.items():
        f = name.split(".", 1)[1]
        base = getattr(first, f)
        v = base * x if rel else x
        if f == "rotor":
            if v != math.floor(v):
                raise config_error(name, x, "a rotor number 1..4")
            v = int(v)
        changes[f] = v
    faults = [replace(first, **changes), *faults[1:]]
    return replace(c, faults=tuple(faults))


class DrawError(ConfigError):
    """A sampled value that makes no valid vehicle or conditions.

    Parameters
    ----------
    message : str
        The whole message (the internal field's error, then the sample).
    parameter : str or None
        The parameter that is refused by itself (applied alone to the nominal
        vehicle and conditions), or None when only the combination is (a
        payload the motors cannot lift).
    value : float
        Its value (NaN for a combination).
    reason : str
        Why, as the vehicle or conditions put it.
    """

    def __init__(self, message: str, parameter: str | None, value: float, reason: str) -> None:
        super().__init__(message)
        self.parameter = parameter
        self.value = value
        self.reason = reason


def _apply(vehicle: Vehicle, conditions: Conditions,
           values: Mapping[str, tuple[float, bool]]) -> tuple[Vehicle, Conditions]:
    groups: dict[str, dict[str, tuple[float, bool]]] = {}
    for name, xv in values.items():
        groups.setdefault(name.split(".", 1)[0], {})[name] = xv
    v = _vehicle(vehicle, groups["vehicle"]) if "vehicle" in groups else vehicle
    c = conditions
    if "sensors" in groups:
        c = _sensors(c, groups["sensors"])
    if "wind" in groups:
        c = _wind(c, groups["wind"])
    if "fault" in groups:
        c = _faults(c, groups["fault"])
    c.check_vehicle(v)
    return v, c


def apply_values(vehicle: Vehicle, conditions: Conditions,
                 values: Mapping[str, tuple[float, bool]]) -> tuple[Vehicle, Conditions]:
    """The vehicle and conditions of one sample.

    Parameters
    ----------
    vehicle, conditions : Vehicle, Conditions
        The nominal ones.
    values : mapping of str to (float, bool)
        Parameter name (:data:`PARAMETERS`) to ``(value, relative)``: a
        relative value multiplies the nominal one.

    Returns
    -------
    tuple of Vehicle and Conditions

    Raises
    ------
    DrawError
        When a value is not allowed (a negative mass, a thrust-to-weight ratio
        at or below 1, a fractional delay, ...), naming the parameter refused
        by itself when there is one.
    """
    try:
        return _apply(vehicle, conditions, values)
    except ConfigError as exc:
        reason = str(exc)
    # which value is at fault: the first refused alone (only on this path, so the cost of
    # trying each is paid by a refused sample only)
    culprit: tuple[str | None, float] = (None, math.nan)
    for name, xv in values.items():
        try:
            _apply(vehicle, conditions, {name: xv})
        except ConfigError as exc:
            culprit, reason = (name, xv[0]), str(exc)
            break
    shown = ", ".join(f"{k} = {x:g}" for k, (x, _) in values.items())
    raise DrawError(f"{reason} (sample {shown})", culprit[0], culprit[1], reason) from None
