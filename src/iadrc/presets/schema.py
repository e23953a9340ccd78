"""Controller presets: gains of the IADRC units and the baselines, as data files.

A preset is a TOML file. The packaged ones live next to this module
(``paper.toml`` holds the paper's Tables 1-4 verbatim, ``tuned.toml`` the
GA-tuned set, ``tuned-provisional.toml`` the hand-made start of that GA run,
``robust-provisional.toml`` a hand-made start for tuning under realistic
actuators and sensors);
any other file is loaded by path. Schema::

    [meta]                       # optional
    name = "paper"               # default: the file's stem
    description = "one line"     # default: ""
    vehicle = "paper"            # the vehicle its gains were made (designed or tuned) for;
                                 # default "paper": flown on another vehicle, the
                                 # controller builder warns (iadrc.control.builder)

    [options]                    # optional, every key has a default
    itd_form = "error"           # eq. (3): "error" m = beta (r1 - r)
                                 #          "literal" m = beta r1 - (1 - alpha) r
    law = "standard"             # eq. (6): "standard" U = (u_NLPD - z3)/b0
                                 #          "literal" U = u_NLPD - z3/b0
    observer = "current"         # eq. (4): "current" ZOH current-estimator LESO
                                 #          "euler" forward Euler
    hover_feedforward = true     # add m g to the z unit's thrust
    pid_derivative = "measurement"   # PID/NLPID derivative: "measurement" (-dy/dt)
                                     # or "error" (de/dt)
    # actuator and sensor options; each default is the behaviour above, with which
    # paper.toml and tuned.toml give bit-identical commands
    mixer = "none"               # "none": the wrench as computed; "priority": desaturated
                                 # against the rotor limits (omega_min, omega_max) of the
                                 # controller's plant model before it is returned: roll/
                                 # pitch scaled together first, then the collective thrust
                                 # clipped, then the yaw torque (iadrc.control.mixer)
    observer_input = "commanded" # IADRC: U fed to each LESO: "commanded" (the unit's own
                                 # output after its u_min/u_max) or "applied" (the wrench
                                 # the plant receives, after the mixer -- or, with mixer =
                                 # "none" and finite rotor limits, after per-rotor clipping
                                 # -- mapped back to U: U_z = f_t, U_phi = tau_x/(b l),
                                 # U_theta = tau_y/(b l), U_psi = tau_z/d; ADRC anti-windup)
    itd_start = "reference"      # IADRC: ITD at the first step: "reference" (r1 = r(0))
                                 # or "output" (r1 = y, r2 = 0: a step at t = 0 is smoothed)
    anti_windup = "none"         # LPID/NLPID integrator: "none" (conditional integration
                                 # on the unit's own u_min/u_max only) or "clamp" (also no
                                 # integration in the direction in which the last step's
                                 # mixer / rotor clipping reduced that channel)
    measurement_lowpass = 0.0    # rad/s, >= 0, 0 = off: first-order low-pass on the four
                                 # measured outputs (altitude, phi, theta, psi), exact ZOH
                                 # pole: y_f(k) = y_f(k-1) + (1 - exp(-w T)) (y(k) - y_f(k-1)),
                                 # y_f = y at the first step
    observer_motor_tau = 0.0     # s, >= 0, 0 = off: IADRC: the U fed to each LESO passes
                                 # through u_f += (1 - exp(-T/tau)) (U - u_f) (motor lag)
    yaw_error = "plain"          # psi unit: "plain" (the reference as given, error r - y) or
                                 # "shortest" (the measured psi unwrapped step to step and
                                 # the reference moved by 2 pi k to the nearest equivalent:
                                 # error wrapped to (-pi, pi], no jump at +-180 degrees)
    itd_feedforward = "none"     # IADRC: "none" (eq. 3 as is: on a ramp r1 lags r by
                                 # (gamma/beta) atanh(v/R)) or "reference" (the reference's
                                 # rate, differenced from its samples, fed into the ITD: no
                                 # ramp lag; for z and psi, and phi, theta without the
                                 # position loop; meant for smooth references: a step kicks)
                                 # or "all" (also the phi_d, theta_d the position loop derives)

    [iadrc.z]                    # and [iadrc.phi], [iadrc.theta], [iadrc.psi]
    omega_o = 300.0              # LESO bandwidth, rad/s (Table 1)
    b0 = 0.5                     # LESO input gain (Table 1), units of y'' per unit of U
    R = 26.5                     # ITD (Table 2): R, alpha, beta, gamma
    alpha = 0.978
    beta = 2.793
    gamma = 16.772
    k11 = 32.48                  # NLPD, eq. (5) (Table 3): k11, k12, k21, k22,
                                 # mu1, mu2, alpha1, alpha2
    ...
    u_min = -inf                 # optional output limits on U (default unbounded)
    u_max = inf

    [lpid.z]                     # linear PID (Table 4), output in N (z) or N m (attitude)
    kp = 67.599
    kd = 11.718
    ki = 76.339
    int_limit = inf              # optional: |integral of e| clamp, units of y times s
    u_min = -inf                 # optional output limits
    u_max = inf

    [nlpid.z]                    # nonlinear PID, eq. (5) gain law:
                                 # u = g1(e) + g2(de/dt) + g3(int e)
    k11 = ...                    # k11, k12, k21, k22, k31, k32, mu1..mu3, alpha1..alpha3
    ...                          # (+ optional int_limit, u_min, u_max as for lpid)

    [position]                   # x-y outer loop (NLPIDs without observer)
    tilt_max_deg = 20.0          # limit on the derived |phi_d|, |theta_d|, degrees, in (0, 90);
                                 # the x-y integrators hold while it clips their axis
    tilt_compensation = false    # optional: f_t / (cos phi cos theta) (measured angles),
                                 # the factor bounded by 1/cos(tilt_max)^2
    feedforward = false          # optional: the x-y references' velocity and acceleration
                                 # (second-order backward differences of the reference
                                 # samples) fed forward; the derivative term then acts on
                                 # v_ref - v, v the measured NED velocity
    flatness = false             # optional, with feedforward: differential flatness: exact
                                 # attitude inversion of the desired acceleration, thrust
                                 # for the desired tilt, attitude ITDs fed phi_d', theta_d'
                                 # from the reference's jerk
    controller = "nlpid"         # optional: the x-y controller, "nlpid" (the keys of
                                 # [nlpid.z] in [position.x]) or "adrc" (an ESO per axis:
                                 # keys omega_o, b0, kp, kd, u_min, u_max; PositionADRCAxis)
    [position.x]                 # and [position.y]: the controller's keys; output an
    k11 = ...                    # acceleration in m/s^2 (u_min/u_max limit it)

Each of ``iadrc``, ``lpid``, ``nlpid`` and ``position`` may be left out of a
file (that controller kind is then unavailable from it), but a section that is
present must give every channel and every required key. Unknown keys, missing
keys, wrong types, non-positive ``omega_o``/``b0``/ITD parameters, negative
gains and other invalid values raise :class:`~iadrc.errors.ConfigError` naming
the key path (e.g. ``iadrc.phi.omega_o``), the value and what is allowed.

Units of the per-channel gains follow the unit's signals: the error is in m
(z, altitude positive up) or rad (phi, theta, psi). The IADRC unit's U is the
total thrust in N for z and a combination of rotor speeds squared (rad^2/s^2)
for the attitude units (see :mod:`iadrc.control.iadrc`); the PID and NLPID
outputs are the thrust in N and torques in N m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import tomli_w

from ..defaults import VEHICLE as DEFAULT_VEHICLE
from ..errors import ConfigError, config_error
from ..io import packaged_files, read_toml, resolve_named_file
from ..kinds import REGISTRY
from ..vocab import OPTION_CHOICES, POSITION_CONTROLLERS, UNIT_CHANNELS

__all__ = [
    "OPTION_NUMBERS",
    "Options",
    "IADRCUnit",
    "LPIDUnit",
    "NLPIDUnit",
    "PositionADRCAxis",
    "POSITION_AXIS",
    "Channels",
    "PositionLoop",
    "SE3Gains",
    "CascadeGains",
    "Preset",
    "load_preset",
    "list_presets",
    "as_preset",
]


_INF = math.inf


def _num(rule: str, unit: str, default: float | None = None) -> Any:
    """A numeric field with a validation rule: pos, nonneg, real or limit."""
    meta = {"rule": rule, "unit": unit}
    if default is None:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


_RULE_TEXT = {
    "pos": "a positive finite number",
    "nonneg": "a finite number >= 0",
    "real": "a finite real number",
    "limit": "a real number (inf and -inf allowed)",
    "intlim": "a positive number (inf allowed)",
}


def _check_number(name: str, v: Any, rule: str, unit: str) -> float:
    what = _RULE_TEXT[rule] + (f" in {unit}" if unit else "")
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise config_error(name, v, what)
    v = float(v)
    if math.isnan(v):
        raise config_error(name, v, what)
    if rule == "limit":
        return v
    if rule == "intlim":
        if not v > 0:
            raise config_error(name, v, what)
        return v
    if not math.isfinite(v):
        raise config_error(name, v, what)
    if rule == "pos" and not v > 0:
        raise config_error(name, v, what)
    if rule == "nonneg" and v < 0:
        raise config_error(name, v, what)
    return v


class _Numeric:
    """Mixin: validate every numeric field by its metadata rule, then u_min < u_max."""

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            rule = f.metadata.get("rule")
            if rule is None:
                continue
            v = _check_number(f.name, getattr(self, f.name), rule, f.metadata["unit"])
            object.__setattr__(self, f.name, v)
        lo, hi = getattr(self, "u_min", -_INF), getattr(self, "u_max", _INF)
        if not lo < hi:
            raise config_error("u_max", hi, f"a limit above u_min = {lo}")

    @classmethod
    def from_dict(cls, data: Any, where: str) -> Any:
        """Build from a TOML table; errors carry the key path ``where.key``."""
        if not isinstance(data, dict):
            raise config_error(where, data, f"a table with keys {_names(cls)}")
        known = _names(cls)
        for key in data:
            if key not in known:
                raise config_error(f"{where}.{key}", data[key], f"a key among {known}")
        for f in fields(cls):  # type: ignore[arg-type]
            if f.metadata.get("rule") is not None and f.name not in data and _required(f):
                raise config_error(f"{where}.{f.name}", "<missing>", "a required key")
        try:
            return cls(**data)
        except ConfigError as exc:
            raise ConfigError(f"{where}.{exc}") from None

    def to_dict(self) -> dict[str, float]:
        """Plain table; optional limits left at their (infinite) default are omitted."""
        out: dict[str, float] = {}
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if not _required(f) and v == f.default:
                continue
            out[f.name] = v
        return out


def _required(f: Any) -> bool:
    from dataclasses import MISSING

    return f.default is MISSING


def _names(cls: type) -> list[str]:
    return [f.name for f in fields(cls)]


@dataclass(frozen=True)
class IADRCUnit(_Numeric):
    """Gains of one IADRC unit (ITD eq. 3, LESO eq. 4, NLPD eq. 5).

    Parameters
    ----------
    omega_o : float
        LESO bandwidth, rad/s (> 0); observer gains 3 w_o, 3 w_o^2, w_o^3 (Table 1).
    b0 : float
        LESO input gain (> 0), y'' per unit of U (Table 1).
    R, alpha, beta, gamma : float
        ITD parameters (Table 2); R, beta, gamma > 0; alpha only enters the
        literal ``itd_form``.
    k11, k12, k21, k22 : float
        NLPD gains (>= 0, Table 3): g_i slides from k_i1 + k_i2/2 at small error to k_i1.
    mu1, mu2 : float
        NLPD sector-switch rates (>= 0), 1/(units of e)^2.
    alpha1, alpha2 : float
        NLPD powers (> 0) on |e| and |de/dt|.
    u_min, u_max : float
        Limits on the unit's output U (default unbounded).
    """

    omega_o: float = _num("pos", "rad/s")
    b0: float = _num("pos", "")
    R: float = _num("pos", "1/s")
    alpha: float = _num("real", "")
    beta: float = _num("pos", "")
    gamma: float = _num("pos", "")
    k11: float = _num("nonneg", "")
    k12: float = _num("nonneg", "")
    k21: float = _num("nonneg", "")
    k22: float = _num("nonneg", "")
    mu1: float = _num("nonneg", "")
    mu2: float = _num("nonneg", "")
    alpha1: float = _num("pos", "")
    alpha2: float = _num("pos", "")
    u_min: float = _num("limit", "", -_INF)
    u_max: float = _num("limit", "", _INF)


@dataclass(frozen=True)
class LPIDUnit(_Numeric):
    """Linear PID gains of one channel (Table 4), output in N (z) or N m (attitude).

    Parameters
    ----------
    kp, kd, ki : float
        Proportional, derivative and integral gains (>= 0): N/m, N s/m, N/(m s)
        for z; N m/rad, N m s/rad, N m/(rad s) for the attitude channels.
    int_limit : float
        Clamp on |integral of e| (> 0, default inf), m s or rad s.
    u_min, u_max : float
        Output limits (default unbounded); the integrator stops while the output
        is saturated in the direction of the error (conditional integration).
    """

    kp: float = _num("nonneg", "")
    kd: float = _num("nonneg", "")
    ki: float = _num("nonneg", "")
    int_limit: float = _num("intlim", "", _INF)
    u_min: float = _num("limit", "", -_INF)
    u_max: float = _num("limit", "", _INF)


@dataclass(frozen=True)
class NLPIDUnit(_Numeric):
    """Nonlinear PID: u = g1(e) + g2(de/dt) + g3(int e), each g of the eq. (5) kind.

    Parameters
    ----------
    k11, k12, k21, k22, k31, k32 : float
        Gains (>= 0) of g1, g2, g3.
    mu1, mu2, mu3 : float
        Sector-switch rates (>= 0).
    alpha1, alpha2, alpha3 : float
        Powers (> 0).
    int_limit, u_min, u_max : float
        As for :class:`LPIDUnit`.
    """

    k11: float = _num("nonneg", "")
    k12: float = _num("nonneg", "")
    k21: float = _num("nonneg", "")
    k22: float = _num("nonneg", "")
    k31: float = _num("nonneg", "")
    k32: float = _num("nonneg", "")
    mu1: float = _num("nonneg", "")
    mu2: float = _num("nonneg", "")
    mu3: float = _num("nonneg", "")
    alpha1: float = _num("pos", "")
    alpha2: float = _num("pos", "")
    alpha3: float = _num("pos", "")
    int_limit: float = _num("intlim", "", _INF)
    u_min: float = _num("limit", "", -_INF)
    u_max: float = _num("limit", "", _INF)


@dataclass(frozen=True)
class PositionADRCAxis(_Numeric):
    """ADRC of one horizontal axis (``[position] controller = "adrc"``).

    The axis model is x'' = f + b0 a, with a the desired NED acceleration
    (m/s^2, the loop's virtual input) and f the total disturbance (wind,
    the lag of the attitude loop, the small-angle model's error); a linear ESO
    (eq. 4, all poles at -omega_o, discretised as the units' observer) estimates
    x, x' and f, and the law is
    a = (kp (x_ref - z1) + kd (v_ref - z2) + a_ref - z3) / b0, limited to
    [u_min, u_max] (v_ref, a_ref the reference's rates with ``[position]
    feedforward``, else 0; :mod:`iadrc.control.position`).

    Parameters
    ----------
    omega_o : float
        ESO bandwidth, rad/s (> 0).
    b0 : float
        Input gain (> 0), m/s^2 of x'' per m/s^2 of a (1 in the small-angle model).
    kp : float
        Position gain (>= 0), 1/s^2.
    kd : float
        Velocity gain (>= 0), 1/s.
    u_min, u_max : float
        Limits on a, m/s^2 (default unbounded).
    """

    omega_o: float = _num("pos", "rad/s")
    b0: float = _num("pos", "")
    kp: float = _num("nonneg", "1/s^2")
    kd: float = _num("nonneg", "1/s")
    u_min: float = _num("limit", "m/s^2", -_INF)
    u_max: float = _num("limit", "m/s^2", _INF)


#: The per-axis table of each x-y controller (``[position] controller``).
POSITION_AXIS: dict[str, type[NLPIDUnit] | type[PositionADRCAxis]] = {
    "nlpid": NLPIDUnit, "adrc": PositionADRCAxis}


@dataclass(frozen=True)
class Channels:
    """One unit per channel: ``z``, ``phi``, ``theta``, ``psi``."""

    z: Any
    phi: Any
    theta: Any
    psi: Any

    def __iter__(self):
        return iter((self.z, self.phi, self.theta, self.psi))

    def __getitem__(self, ch: str) -> Any:
        if ch not in UNIT_CHANNELS:
            raise KeyError(ch)
        return getattr(self, ch)

    @classmethod
    def from_dict(cls, data: Any, where: str, unit_cls: type[_Numeric]) -> Channels:
        """Build from a TOML table with exactly the sub-tables z, phi, theta, psi.

        Parameters
        ----------
        data : dict
            ``{"z": {...}, "phi": {...}, "theta": {...}, "psi": {...}}``, each
            a table of ``unit_cls``'s keys.
        where : str
            Key path of ``data`` in the file (e.g. ``"iadrc"``), for errors.
        unit_cls : type
            :class:`IADRCUnit`, :class:`LPIDUnit` or :class:`NLPIDUnit`.

        Raises
        ------
        ConfigError
            On a missing or unknown channel or an invalid gain, naming its
            path (``where.channel.key``).
        """
        if not isinstance(data, dict):
            raise config_error(where, data, f"a table with sub-tables {list(UNIT_CHANNELS)}")
        for key in data:
            if key not in UNIT_CHANNELS:
                raise config_error(f"{where}.{key}", data[key],
                                   f"a channel among {list(UNIT_CHANNELS)}")
        for ch in UNIT_CHANNELS:
            if ch not in data:
                raise config_error(f"{where}.{ch}", "<missing>", "a required table")
        return cls(*(unit_cls.from_dict(data[ch], f"{where}.{ch}") for ch in UNIT_CHANNELS))

    def to_dict(self) -> dict[str, dict[str, float]]:
        """``{channel: unit table}`` in the order z, phi, theta, psi (inverse of from_dict)."""
        return {ch: self[ch].to_dict() for ch in UNIT_CHANNELS}


@dataclass(frozen=True)
class PositionLoop:
    """The x-y outer loop: a controller per axis (output m/s^2) and a tilt limit.

    Parameters
    ----------
    x, y : NLPIDUnit or PositionADRCAxis
        Per axis, as ``controller`` says: position NLPIDs (no observer) or the
        ADRC of :class:`PositionADRCAxis`; errors in m, outputs the desired NED
        accelerations a_x, a_y in m/s^2 (``u_min``/``u_max`` limit them).
    tilt_max_deg : float
        Limit on the derived |phi_d| and |theta_d|, degrees, in (0, 90). While
        it clips an axis' acceleration, that axis' integrator holds
        (:mod:`iadrc.control.position`).
    tilt_compensation : bool
        Scale the thrust f_t by 1/(cos phi cos theta) of the measured angles,
        bounded by 1/cos(tilt_max)^2 (the factor with both angles at the tilt
        limit), so the vertical thrust stays U_z when the vehicle tilts.
        Default False.
    feedforward : bool
        Feed the x-y references' velocity and acceleration forward
        (:func:`iadrc.control.position.reference_rates`); the derivative term
        then acts on v_ref - v, v the measured NED velocity. Default False
        (derivative on the differenced error).
    controller : {"nlpid", "adrc"}
        The x-y controller (:data:`iadrc.vocab.POSITION_CONTROLLERS`); default
        ``"nlpid"``.
    flatness : bool
        The differential-flatness feedforward (needs ``feedforward``): the
        attitude references from the exact inversion of the desired
        acceleration (the altitude reference's included), the thrust scaled
        for the desired (not the measured) tilt, and the IADRC attitude ITDs
        fed the derived references' rates from the reference's jerk
        (:mod:`iadrc.control.position`). Default False.
    """

    x: NLPIDUnit | PositionADRCAxis
    y: NLPIDUnit | PositionADRCAxis
    tilt_max_deg: float
    tilt_compensation: bool = False
    feedforward: bool = False
    controller: str = "nlpid"
    flatness: bool = False

    def __post_init__(self) -> None:
        if self.controller not in POSITION_CONTROLLERS:
            raise config_error("controller", self.controller,
                               f"one of {list(POSITION_CONTROLLERS)}")
        want = POSITION_AXIS[self.controller]
        for axis in ("x", "y"):
            if not isinstance(getattr(self, axis), want):
                raise config_error(axis, getattr(self, axis),
                                   f"a {want.__name__} (controller = {self.controller!r})")
        v = self.tilt_max_deg
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < 90:
            raise config_error("tilt_max_deg", v, "an angle in (0, 90) degrees")
        object.__setattr__(self, "tilt_max_deg", float(v))
        for name in _POSITION_FLAGS:
            if not isinstance(getattr(self, name), bool):
                raise config_error(name, getattr(self, name), "true or false")
        if self.flatness and not self.feedforward:
            raise config_error("flatness", True, "true only with feedforward = true (it "
                               "inverts the reference's acceleration and jerk)")

    @classmethod
    def from_dict(cls, data: Any, where: str = "position") -> PositionLoop:
        """Build from the ``[position]`` table: ``tilt_max_deg`` and sub-tables x, y.

        Parameters
        ----------
        data : dict
            ``{"tilt_max_deg": deg, "x": {NLPIDUnit keys}, "y": {...}}``.
        where : str
            Key path of ``data`` in the file, for errors.

        Raises
        ------
        ConfigError
            On a missing or unknown key or an invalid value, naming its path.
        """
        known = ["tilt_max_deg", "controller", "x", "y", *_POSITION_FLAGS]
        if not isinstance(data, dict):
            raise config_error(where, data, f"a table with keys {known}")
        for key in data:
            if key not in known:
                raise config_error(f"{where}.{key}", data[key], f"a key among {known}")
        for key in ("x", "y", "tilt_max_deg"):
            if key not in data:
                raise config_error(f"{where}.{key}", "<missing>", "a required key")
        ctrl = data.get("controller", "nlpid")
        if not isinstance(ctrl, str) or ctrl not in POSITION_CONTROLLERS:
            raise config_error(f"{where}.controller", ctrl, f"one of {list(POSITION_CONTROLLERS)}")
        axis_cls = POSITION_AXIS[ctrl]
        x = axis_cls.from_dict(data["x"], f"{where}.x")
        y = axis_cls.from_dict(data["y"], f"{where}.y")
        flags = {k: data[k] for k in _POSITION_FLAGS if k in data}
        try:
            return cls(x, y, data["tilt_max_deg"], controller=ctrl, **flags)
        except ConfigError as exc:
            raise ConfigError(f"{where}.{exc}") from None

    def to_dict(self) -> dict[str, Any]:
        """The ``[position]`` table (inverse of :meth:`from_dict`); tilt in degrees.

        The optional flags are written only when set (a preset without them
        reads back the same).
        """
        out: dict[str, Any] = {"tilt_max_deg": self.tilt_max_deg}
        if self.controller != "nlpid":
            out["controller"] = self.controller
        out.update({k: True for k in _POSITION_FLAGS if getattr(self, k)})
        out.update({"x": self.x.to_dict(), "y": self.y.to_dict()})
        return out


#: The optional boolean keys of ``[position]`` (all default False).
_POSITION_FLAGS = ("tilt_compensation", "feedforward", "flatness")


#: The numeric options (rad/s or s, each >= 0, 0 = off) and their units.
OPTION_NUMBERS = {"measurement_lowpass": "rad/s", "observer_motor_tau": "s"}

@dataclass(frozen=True)
class Options:
    """Structural choices (see the module docstring and ``docs/readings.md``).

    Parameters
    ----------
    itd_form : {"error", "literal"}
        ITD argument m of eq. (3): ``beta (r1 - r)`` (tracks; default) or the
        printed ``beta r1 - (1 - alpha) r`` (settles at r1 = (1 - alpha)/beta r).
    law : {"standard", "literal"}
        Control law: ``U = (u_NLPD - z3)/b0`` (default) or printed eq. (6)
        ``U = u_NLPD - z3/b0``.
    observer : {"current", "euler"}
        LESO discretisation: ZOH current estimator (default, stable for any
        w_o T) or forward Euler of eq. (4) (refused when w_o T >= 2).
    hover_feedforward : bool
        Add m g to the thrust of the z unit (all kinds; default True).
    pid_derivative : {"measurement", "error"}
        Derivative term of the PID/NLPID and position loops: on -dy/dt (no
        derivative kick on reference steps; default) or on de/dt.
    mixer : {"none", "priority"}
        ``"none"`` (default): the wrench is returned as computed.
        ``"priority"``: it is first desaturated against the rotor limits of the
        controller's plant model (:func:`iadrc.control.mixer.desaturate`:
        roll/pitch, then collective, then yaw), so it is exactly achievable.
    observer_input : {"commanded", "applied"}
        U fed to each IADRC LESO: the unit's own (limited) output (default) or
        the input the plant receives, the wrench after the mixer (or, with
        ``mixer = "none"``, after the per-rotor clipping of the plant model)
        mapped back to U (anti-windup of the observer).
    itd_start : {"reference", "output"}
        Initial ITD state of each IADRC unit: r1 = the reference (default) or,
        at the first step, r1 = the measured output and r2 = 0.
    anti_windup : {"none", "clamp"}
        PID/NLPID integrators: only the conditional integration on the unit's
        own u_min/u_max (default), or in addition no integration in a direction
        in which the last step's mixer (or rotor clipping) reduced that channel.
    measurement_lowpass : float
        Bandwidth w, rad/s, of a first-order low-pass on the four measured
        outputs (0, the default, is off): y_f += (1 - exp(-w T)) (y - y_f).
    observer_motor_tau : float
        Time constant, s, of a first-order lag on the U fed to each IADRC LESO
        (0, the default, is off): u_f += (1 - exp(-T/tau)) (u - u_f).
    yaw_error : {"plain", "shortest"}
        The psi unit's error: the reference as given, e = r - y (default, the
        paper's presets), or on the circle: the measured psi unwrapped from
        step to step and the reference moved by a multiple of 2 pi to within
        pi of it, so e is wrapped to (-pi, pi] and neither a reference nor a
        measurement crossing +-180 degrees makes a jump
        (:mod:`iadrc.control.cascade`).
    itd_feedforward : {"none", "reference", "all"}
        IADRC: the ITD of eq. (3) as it is (default; it lags a ramp of slope v
        by (gamma/beta) atanh(v/R)), or with the reference's rate v fed
        forward (:mod:`iadrc.control.itd`; v from second-order backward
        differences of the reference samples, for the units whose reference
        is the scenario's: z and psi, and phi and theta without the position
        loop): no lag on a ramp; ``"all"`` also differences the phi_d,
        theta_d the position loop derives (from the measurements, so with
        their noise). For smooth references: a reference step makes a one- or
        two-period rate spike that kicks the ITD.
    """

    itd_form: str = OPTION_CHOICES["itd_form"][0]
    law: str = OPTION_CHOICES["law"][0]
    observer: str = OPTION_CHOICES["observer"][0]
    hover_feedforward: bool = True
    pid_derivative: str = OPTION_CHOICES["pid_derivative"][0]
    mixer: str = OPTION_CHOICES["mixer"][0]
    observer_input: str = OPTION_CHOICES["observer_input"][0]
    itd_start: str = OPTION_CHOICES["itd_start"][0]
    anti_windup: str = OPTION_CHOICES["anti_windup"][0]
    measurement_lowpass: float = 0.0
    observer_motor_tau: float = 0.0
    yaw_error: str = OPTION_CHOICES["yaw_error"][0]
    itd_feedforward: str = OPTION_CHOICES["itd_feedforward"][0]

    def __post_init__(self) -> None:
        for name, allowed in OPTION_CHOICES.items():
            v = getattr(self, name)
            if v not in allowed:
                raise config_error(name, v, f"one of {list(allowed)}")
        if not isinstance(self.hover_feedforward, bool):
            raise config_error("hover_feedforward", self.hover_feedforward, "true or false")
        for name, unit in OPTION_NUMBERS.items():
            v = _check_number(name, getattr(self, name), "nonneg", unit)
            object.__setattr__(self, name, v)

    @classmethod
    def from_dict(cls, data: Any, where: str = "options") -> Options:
        """Build from the ``[options]`` table; absent keys take their defaults.

        Raises
        ------
        ConfigError
            On an unknown key, a value outside its choices
            (:data:`iadrc.vocab.OPTION_CHOICES`) or a ``hover_feedforward``
            that is not a boolean, naming ``where.key``.
        """
        if not isinstance(data, dict):
            raise config_error(where, data, f"a table with keys {_names(cls)}")
        for key in data:
            if key not in _names(cls):
                raise config_error(f"{where}.{key}", data[key], f"a key among {_names(cls)}")
        try:
            return cls(**data)
        except ConfigError as exc:
            raise ConfigError(f"{where}.{exc}") from None

    def to_dict(self) -> dict[str, Any]:
        """Every option by name, defaults included (inverse of :meth:`from_dict`)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


_SECTIONS: dict[str, type[_Numeric]] = {"iadrc": IADRCUnit, "lpid": LPIDUnit, "nlpid": NLPIDUnit}
_TOP = ("meta", "options", *REGISTRY, "position")

_SE3_VECTORS = {"kp_pos": "1/s^2", "kd_pos": "1/s", "kp_att": "1/s^2", "kd_att": "1/s"}


def _gain_vectors(cls: type, data: Any, where: str, vectors: dict[str, str],
                  scalars: dict[str, tuple[str, bool]]) -> Any:
    """Validate a whole-vehicle kind's table into ``cls``.

    Named 3-vectors of gains >= 0, named scalars (``(unit, positive)``) and ``feedforward``.
    """
    if not isinstance(data, dict):
        raise config_error(where, data, "a table with keys " + ", ".join(vectors))
    allowed = (*vectors, *scalars, "feedforward")
    for key in data:
        if key not in allowed:
            raise config_error(f"{where}.{key}", data[key], f"a key among {list(allowed)}")
    out: dict[str, Any] = {}
    for key, unit in vectors.items():
        if key not in data:
            raise config_error(f"{where}.{key}", "<missing>",
                               f"three gains >= 0 in {unit} (x, y, z or roll, pitch, yaw)")
        v = data[key]
        if (not isinstance(v, list | tuple) or len(v) != 3
                or not all(_is_plain_number(e) and math.isfinite(e) and e >= 0 for e in v)):
            raise config_error(f"{where}.{key}", v, f"three finite gains >= 0 in {unit} "
                               "(x, y, z or roll, pitch, yaw)")
        out[key] = tuple(float(e) for e in v)
    for key, (unit, positive) in scalars.items():
        if key not in data:
            raise config_error(f"{where}.{key}", "<missing>", f"a number in {unit}")
        v = data[key]
        if not (_is_plain_number(v) and math.isfinite(v) and (v > 0 if positive else v >= 0)):
            raise config_error(f"{where}.{key}", v, f"a finite number {'>' if positive else '>='}"
                               f" 0 in {unit}")
        out[key] = float(v)
    ff = data.get("feedforward", False)
    if not isinstance(ff, bool):
        raise config_error(f"{where}.feedforward", ff, "true or false")
    return cls(feedforward=ff, **out)


@dataclass(frozen=True)
class SE3Gains:
    """Gains of the ``se3`` kind (:mod:`iadrc.control.se3`): normalised by mass and inertia.

    Parameters
    ----------
    kp_pos, kd_pos : tuple of 3 float
        Position and velocity gains for x, y, z (north, east, down), 1/s^2 and
        1/s (>= 0): the desired force is ``m (-kp_pos e_p - kd_pos e_v + ...)``.
    kp_att, kd_att : tuple of 3 float
        Attitude and rate gains for roll, pitch, yaw, 1/s^2 and 1/s (>= 0): the
        torque is ``J (-kp_att e_R - kd_att e_W) + W x J W``.
    feedforward : bool
        Feed the reference's velocity, acceleration and heading rate forward
        (from its last samples); default False.
    """

    kp_pos: tuple[float, float, float]
    kd_pos: tuple[float, float, float]
    kp_att: tuple[float, float, float]
    kd_att: tuple[float, float, float]
    feedforward: bool = False

    @classmethod
    def from_dict(cls, data: Any, where: str = "se3") -> SE3Gains:
        """Validate the ``[se3]`` table."""
        return _gain_vectors(cls, data, where, _SE3_VECTORS, {})

    def to_dict(self) -> dict[str, Any]:
        """The ``[se3]`` table."""
        return {"kp_pos": list(self.kp_pos), "kd_pos": list(self.kd_pos),
                "kp_att": list(self.kp_att), "kd_att": list(self.kd_att),
                "feedforward": self.feedforward}


_CASCADE_VECTORS = {"pos_p": "1/s", "vel_p": "1/s", "vel_i": "1/s^2", "vel_d": "",
                    "att_p": "1/s", "rate_p": "1/s", "rate_i": "1/s^2", "rate_d": "",
                    "rate_max": "rad/s"}
_CASCADE_SCALARS = {"d_cutoff_hz": ("Hz", True), "rate_int_limit": ("rad", True),
                    "vel_int_limit": ("m", True)}


@dataclass(frozen=True)
class CascadeGains:
    """Gains of the ``cascade`` kind (:mod:`iadrc.control.px4`): normalised by mass and inertia.

    Parameters
    ----------
    pos_p, vel_p, vel_i, vel_d : tuple of 3 float
        Position P (1/s), velocity PID (1/s, 1/s^2, -) for x, y, z (north,
        east, down): the acceleration setpoint ``vel_p e_v + vel_i int(e_v) - vel_d v'``.
    att_p : tuple of 3 float
        Attitude P, 1/s (roll, pitch, yaw): the rate setpoint ``-att_p e_R``.
    rate_p, rate_i, rate_d : tuple of 3 float
        Body-rate PID (1/s, 1/s^2, -): the torque ``J (rate_p e_w + rate_i int(e_w) - rate_d w')``.
    rate_max : tuple of 3 float
        Rate setpoint limits, rad/s.
    d_cutoff_hz : float
        Low-pass of the derivative terms, Hz (> 0).
    rate_int_limit, vel_int_limit : float
        Clamps of the rate (rad) and velocity (m) integrals (> 0).
    feedforward : bool
        Feed the reference's velocity, acceleration and heading rate forward; default False.
    """

    pos_p: tuple[float, float, float]
    vel_p: tuple[float, float, float]
    vel_i: tuple[float, float, float]
    vel_d: tuple[float, float, float]
    att_p: tuple[float, float, float]
    rate_p: tuple[float, float, float]
    rate_i: tuple[float, float, float]
    rate_d: tuple[float, float, float]
    rate_max: tuple[float, float, float]
    d_cutoff_hz: float
    rate_int_limit: float
    vel_int_limit: float
    feedforward: bool = False

    @classmethod
    def from_dict(cls, data: Any, where: str = "cascade") -> CascadeGains:
        """Validate the ``[cascade]`` table."""
        return _gain_vectors(cls, data, where, _CASCADE_VECTORS, _CASCADE_SCALARS)

    def to_dict(self) -> dict[str, Any]:
        """The ``[cascade]`` table."""
        out: dict[str, Any] = {k: list(getattr(self, k)) for k in _CASCADE_VECTORS}
        out |= {k: getattr(self, k) for k in _CASCADE_SCALARS}
        out["feedforward"] = self.feedforward
        return out


#: The table class of each whole-vehicle kind (:data:`iadrc.kinds.REGISTRY`, family
#: ``"vehicle"``); the per-channel kinds' unit classes are :data:`_SECTIONS`.
_VEHICLE_TABLES: dict[str, Any] = {"se3": SE3Gains, "cascade": CascadeGains}
if set(_SECTIONS) | set(_VEHICLE_TABLES) != set(REGISTRY) or any(
        REGISTRY[k].per_channel != (k in _SECTIONS) for k in REGISTRY):  # pragma: no cover
    raise RuntimeError("iadrc.presets.schema must parse every kind of iadrc.kinds.REGISTRY")


@dataclass(frozen=True)
class Preset:
    """A validated controller preset (see the module docstring for the schema).

    Parameters
    ----------
    name, description : str
        Label and one-line description.
    options : Options
        Structural choices.
    iadrc, lpid, nlpid : Channels or None
        Per-channel units of :class:`IADRCUnit`, :class:`LPIDUnit`,
        :class:`NLPIDUnit`; None when the file has no such section.
    se3, cascade : SE3Gains, CascadeGains or None
        The ``se3`` and ``cascade`` kinds' gains (``[se3]``, ``[cascade]``), None
        when absent.
    position : PositionLoop or None
        The x-y outer loop, None when absent.
    source : str
        Where the preset was read from ("" when built in memory).
    vehicle : str
        The vehicle (name) its gains were made for (``[meta] vehicle``,
        default ``"paper"``: the absolute gains of every preset that does not
        say otherwise are the paper airframe's).
    """

    name: str
    description: str = ""
    options: Options = field(default_factory=Options)
    iadrc: Channels | None = None
    lpid: Channels | None = None
    nlpid: Channels | None = None
    position: PositionLoop | None = None
    se3: SE3Gains | None = None
    cascade: CascadeGains | None = None
    source: str = field(default="", compare=False)
    vehicle: str = DEFAULT_VEHICLE

    @classmethod
    def from_dict(cls, data: Any, name: str = "preset", source: str = "") -> Preset:
        """Validate a nested mapping (as read from TOML) into a :class:`Preset`."""
        if not isinstance(data, dict):
            raise config_error("preset", data, "a table")
        for key in data:
            if key not in _TOP:
                raise config_error(key, data[key], f"a top-level table among {list(_TOP)}")
        meta = data.get("meta", {})
        if not isinstance(meta, dict):
            raise config_error("meta", meta, "a table with keys name, description")
        for key in meta:
            if key not in ("name", "description", "vehicle"):
                raise config_error(f"meta.{key}", meta[key],
                                   "a key among ['description', 'name', 'vehicle']")
        pname = meta.get("name", name)
        desc = meta.get("description", "")
        if not isinstance(pname, str) or not pname:
            raise config_error("meta.name", pname, "a non-empty string")
        if not isinstance(desc, str):
            raise config_error("meta.description", desc, "a string")
        made_for = meta.get("vehicle", DEFAULT_VEHICLE)
        if not isinstance(made_for, str) or not made_for.strip() or "\n" in made_for:
            raise config_error("meta.vehicle", made_for, "the name of the vehicle the gains "
                               "were made for (one line, e.g. \"paper\")")
        units: dict[str, Any] = {
            sec: Channels.from_dict(data[sec], sec, ucls) if sec in data else None
            for sec, ucls in _SECTIONS.items()
        }
        units |= {sec: tcls.from_dict(data[sec], sec) if sec in data else None
                  for sec, tcls in _VEHICLE_TABLES.items()}
        if all(u is None for u in units.values()):
            raise config_error("preset", source or name, "a preset with at least one controller "
                               f"section among {[f'[{k}]' for k in REGISTRY]} (none is given)")
        pos = PositionLoop.from_dict(data["position"]) if "position" in data else None
        return cls(
            name=pname,
            description=desc,
            options=Options.from_dict(data.get("options", {})),
            position=pos,
            source=source,
            vehicle=made_for,
            **units,
        )

    def to_dict(self) -> dict[str, Any]:
        """Nested mapping in the file schema (round-trips through :meth:`from_dict`)."""
        out: dict[str, Any] = {
            "meta": {"name": self.name, "description": self.description,
                     "vehicle": self.vehicle},
            "options": self.options.to_dict(),
        }
        for sec in REGISTRY:
            ch = getattr(self, sec)
            if ch is not None:
                out[sec] = ch.to_dict()
        if self.position is not None:
            out["position"] = self.position.to_dict()
        return out

    def to_toml(self, path: str | Path) -> None:
        """Write the preset as a TOML file in the schema above."""
        Path(path).write_text(tomli_w.dumps(self.to_dict()))

    def flat(self) -> dict[str, Any]:
        """Every value by dotted key path, e.g. ``{"iadrc.phi.k11": 5.639, ...}``."""
        out: dict[str, Any] = {}

        def walk(prefix: str, d: dict[str, Any]) -> None:
            for k, v in d.items():
                if isinstance(v, dict):
                    walk(f"{prefix}{k}.", v)
                else:
                    out[f"{prefix}{k}"] = v

        walk("", self.to_dict())
        return out

    def with_values(self, values: dict[str, Any], name: str | None = None) -> Preset:
        """A copy with some values replaced by dotted key path, validated again.

        Parameters
        ----------
        values : dict
            E.g. ``{"iadrc.phi.k11": 3.0, "options.law": "literal"}``. The
            section (``iadrc.phi``) must exist; optional keys may be added.
        name : str, optional
            New preset name (default: unchanged).
        """
        d = self.to_dict()
        for path, v in values.items():
            parts = path.split(".")
            node = d
            for p in parts[:-1]:
                if not isinstance(node, dict) or p not in node:
                    raise config_error(path, v, "a key path into an existing section of the preset")
                node = node[p]
            if not isinstance(node, dict):
                raise config_error(path, v, "a key path into an existing section of the preset")
            node[parts[-1]] = float(v) if _is_plain_number(v) else v
        if name is not None:
            d["meta"]["name"] = name
        return Preset.from_dict(d, name=d["meta"]["name"], source="")

    def require(self, section: str) -> Any:
        """The ``iadrc``/``lpid``/``nlpid``/``position`` section, or ConfigError if absent."""
        v = getattr(self, section)
        if v is None:
            raise config_error(
                f"{self.name}.{section}", "<missing>", f"a [{section}] section in the preset"
            )
        return v


def _is_plain_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _read(path: Any, name: str) -> Preset:
    return Preset.from_dict(read_toml(path, "preset"), name=name, source=str(path))


def load_preset(name_or_path: str | Path) -> Preset:
    """Load a packaged preset by name, or any preset file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A packaged name (see :func:`list_presets`, e.g. ``"paper"``) or the path
        of a ``.toml`` file (anything with a path separator or a ``.toml``
        suffix, or an existing file).

    Returns
    -------
    Preset

    Raises
    ------
    ConfigError
        Unknown name, missing file, invalid TOML, or any invalid value (the
        message names the key path).
    """
    if isinstance(name_or_path, Preset):
        return name_or_path
    return _read(*resolve_named_file(name_or_path, "preset", __package__))


def as_preset(preset: Preset | str | Path) -> Preset:
    """A :class:`Preset` as is, or :func:`load_preset` of a name or path."""
    return preset if isinstance(preset, Preset) else load_preset(preset)


def shipped_preset(vehicle: Any) -> str | None:
    """The packaged preset designed and tuned for a packaged vehicle, if there is one.

    ``robust-<name>`` (``iadrc design``'s rules, then ``iadrc tune --tasks`` for the
    IADRC and its x-y loop), for a :class:`~iadrc.conditions.Vehicle` equal to the
    packaged vehicle of its name; None for any other vehicle (a user's file, even
    one reusing a packaged name) or when none is packaged.
    """
    from ..conditions import load_vehicle, vehicle_names

    name = f"robust-{vehicle.name}"
    if vehicle.name not in vehicle_names() or name not in packaged_files(__package__):
        return None
    return name if load_vehicle(vehicle.name).to_dict() == vehicle.to_dict() else None


def list_presets() -> list[tuple[str, str]]:
    """Packaged presets as ``(name, description)``, sorted by name."""
    out = []
    for name, path in sorted(packaged_files(__package__).items()):
        out.append((name, _read(path, name).description))
    return out
