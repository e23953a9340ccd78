"""Build the compiled quadrotor controller from a preset; pack and unpack parameter rows.

The parameter row layout is documented in :mod:`iadrc.control.layout`;
:func:`param_layout` names every slot so a tuner can write candidate rows::

    lay = param_layout("iadrc")
    rows = np.tile(pack_params("iadrc", "paper"), (n, 1))
    rows[:, lay["phi.k11"]] = candidates[:, 0]
    ctrl = build_controller("iadrc", "paper")
    ctrl.params = rows                      # (n, N_PARAMS): one row per run
    res = simulate(ctrl, duration=50.0, T=0.01)
    best = unpack_params("iadrc", rows[i], base="paper")   # back to a Preset

Names: ``"<channel>.<field>"`` for the unit gains of the kind (channel z, phi,
theta, psi; fields as in :class:`iadrc.presets.IADRCUnit`, ``LPIDUnit`` or
``NLPIDUnit``), ``"x.<field>"``, ``"y.<field>"`` (the fields of the x-y
controller: NLPIDUnit, or PositionADRCAxis with ``param_layout(kind,
"adrc")``) and ``"position.tilt_max_rad"``, ``"position.tilt_compensation"``,
``"position.feedforward"``, ``"position.flatness"`` (0/1) and
``"position.controller"`` (code) for the position loop, ``"plant.<name>"`` for the
controller's plant model and the header entries ``"kind"``, ``"T"``,
``"position_loop"``, ``"options.<name>"`` (codes: index into
:data:`iadrc.vocab.OPTION_CHOICES`, booleans 0/1).

Initial controller state (:func:`init_state`): ITD r1 = the initial reference
and r2 = 0; LESO z1 = the initial output, z2 = z3 = 0 (with the hover
feed-forward, z3 = 0 is the hover equilibrium); PID previous measurement = the
initial output, previous error = initial error, integral 0. The block of the
actuator and sensor options (:mod:`iadrc.control.layout`, ``AUX_OFF``) starts at
zero with ``started = 0``: the first step then initialises the measurement
low-pass (and, with ``itd_start = "output"``, the ITD) from its own measurement.
"""

from __future__ import annotations

import importlib
import json
import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from .. import defaults, validate
from ..errors import VehicleMismatchWarning, config_error
from ..kinds import ControllerKind, controller_kind
from ..params import PARAM_INDEX, QuadrotorParams
from ..presets import PositionADRCAxis, Preset, as_preset
from ..presets.schema import OPTION_NUMBERS
from ..sim.controller import CompiledController
from ..vocab import (
    KIND_IADRC,
    KINDS,
    OPTION_CHOICES,
    POSITION_CONTROLLERS,
    UNIT_CHANNELS,
    option_code,
)
from . import layout as L
from .cascade import quad_reset, quad_step
from .itd import itd_substeps_float
from .leso import check_observer

__all__ = [
    "position_controller",
    "KINDS",
    "param_layout",
    "pack_params",
    "unpack_params",
    "preset_with",
    "init_state",
    "build_controller",
    "controller_plant",
    "warn_other_vehicle",
    "itd_work",
]

PresetLike = Preset | str | Path

if TYPE_CHECKING:
    from ..conditions import Vehicle


def _spec(kind: object) -> ControllerKind:
    """The registry entry of any kind (:data:`iadrc.kinds.REGISTRY`), or a ConfigError."""
    return controller_kind(kind, where="kind")


def vehicle_gains(spec: ControllerKind) -> Any:
    """The module of a whole-vehicle kind: its ``GAINS``, ``OFFSET_SLOT``, ``FIXED_SLOTS``."""
    return importlib.import_module(spec.module)


def param_layout(kind: str, position: str = "nlpid") -> dict[str, int]:
    """Index of every named slot of a parameter row for controller ``kind``.

    Parameters
    ----------
    kind : str
        A kind of :data:`iadrc.kinds.REGISTRY`.
    position : {"nlpid", "adrc"}
        The x-y controller (``[position] controller``), whose fields name the
        position blocks (``"x.k11"`` or ``"x.omega_o"``, ``"x.kp"``, ...) of the
        per-channel kinds.

    Returns
    -------
    dict
        E.g. ``{"kind": 0, "T": 1, ..., "plant.m": 8, ..., "phi.k11": 40, ...,
        "x.k11": 82, ..., "position.tilt_max_rad": 114, ...,
        "position.tilt_compensation": 121, "position.feedforward": 122,
        "options.yaw_error": 123, "options.itd_feedforward": 124,
        "position.controller": 125, "position.flatness": 126}``; rows have
        :data:`iadrc.control.layout.N_PARAMS` entries. A whole-vehicle kind
        (``se3``, ``cascade``) names its gains per axis, ``"z.kp_pos"``,
        ``"phi.kd_att"``, and its scalars ``"cascade.d_cutoff_hz"`` (its module's
        ``GAINS``), and has no x-y blocks.
    """
    spec = _spec(kind)
    if position not in POSITION_CONTROLLERS:
        raise config_error("position.controller", position, f"one of {list(POSITION_CONTROLLERS)}")
    out = {name: i for i, name in enumerate(L.HEADER_NAMES)}
    for name, i in PARAM_INDEX.items():
        out[f"plant.{name}"] = L.PLANT_OFF + i
    for i, name in enumerate(L.OPTION_SLOT_NAMES):
        out[name] = L.OPT_OFF + i
    out["options.yaw_error"] = L.O_YAWERR
    out["options.itd_feedforward"] = L.O_ITDFF
    if not spec.per_channel:
        for g in vehicle_gains(spec).GAINS:
            out.update(g.names(spec.name))
        return out
    for c, ch in enumerate(UNIT_CHANNELS):
        for j, f in enumerate(L.UNIT_FIELDS[spec.name]):
            out[f"{ch}.{f}"] = L.UNIT_OFF + c * L.UNIT_STRIDE + j
    for a, axis in enumerate(("x", "y")):
        for j, f in enumerate(L.POSITION_FIELDS[position]):
            out[f"{axis}.{f}"] = L.POS_OFF + a * L.UNIT_STRIDE + j
    out["position.tilt_max_rad"] = L.POS_TILT
    out["position.tilt_compensation"] = L.POS_TILTCOMP
    out["position.feedforward"] = L.POS_FF
    out["position.controller"] = L.POS_CTRL
    out["position.flatness"] = L.POS_FLAT
    out["position.drag_lin"] = L.POS_DRAGL
    out["position.drag_quad"] = L.POS_DRAGQ
    return out


def position_controller(preset: PresetLike) -> str:
    """The x-y controller of a preset (``"nlpid"`` when it has no ``[position]``)."""
    pos = as_preset(preset).position
    return "nlpid" if pos is None else pos.controller


def controller_plant(
    plant: QuadrotorParams | None = None, vehicle: Vehicle | str | Path | None = None
) -> QuadrotorParams:
    """The controller's plant model from ``plant`` or ``vehicle`` (at most one).

    Parameters
    ----------
    plant : QuadrotorParams, optional
        Used as is.
    vehicle : Vehicle, str or Path, optional
        A :class:`iadrc.conditions.Vehicle`, a packaged vehicle name (``"paper"``)
        or a vehicle file: its ``to_params(rotor_limits=True)``, so the
        controller knows the rotor limits (``mixer = "priority"``,
        ``observer_input = "applied"``, ``anti_windup = "clamp"`` use them).

    Returns
    -------
    QuadrotorParams
        Table A (no rotor limits) when both are None.

    Raises
    ------
    ConfigError
        Both given, a plant that is not a QuadrotorParams, or an unknown vehicle.
    """
    if vehicle is not None:
        if plant is not None:
            raise config_error("vehicle", vehicle, "either a vehicle or a plant, not both")
        from ..conditions import load_vehicle  # late: conditions is a separate layer

        return load_vehicle(vehicle).to_params(rotor_limits=True)
    plant = plant or QuadrotorParams()
    if not isinstance(plant, QuadrotorParams):
        raise config_error("plant", plant, "a QuadrotorParams or None")
    return plant


def pack_params(
    kind: str,
    preset: PresetLike = "paper",
    T: float = defaults.T,
    plant: QuadrotorParams | None = None,
    position_loop: bool = False,
    vehicle: Vehicle | str | Path | None = None,
) -> np.ndarray:
    """The parameter row of ``quad_step`` for a controller kind and preset.

    Parameters
    ----------
    kind : {"iadrc", "lpid", "nlpid", "se3", "cascade"}
        Controller kind; the preset must have that section.
    preset : Preset, str or Path
        Preset object, packaged name or file path (default ``"paper"``).
    T : float
        Control period, s (must equal the simulator's T).
    plant : QuadrotorParams, optional
        The controller's plant model (m, g for the hover feed-forward; b, l, d
        to turn the IADRC U into torques). Table A by default.
    position_loop : bool
        Run the x-y loop (the preset must have a ``[position]`` section).
    vehicle : Vehicle, str or Path, optional
        Instead of ``plant``: the vehicle whose parameters and rotor limits are
        the controller's plant model (:func:`controller_plant`).

    Returns
    -------
    numpy.ndarray, shape (N_PARAMS,)

    Raises
    ------
    ConfigError
        Unknown kind, invalid T, missing preset section, or a forward-Euler
        observer with omega_o T >= 2 (named ``iadrc.<channel>.omega_o``).
    """
    spec = _spec(kind)
    T = validate.positive("T", T, "a positive finite control period in s")
    pre = as_preset(preset)
    units = pre.require(kind)
    if position_loop and spec.per_channel:
        pre.require("position")
    if vehicle is not None and spec.per_channel:
        # (se3's and cascade's gains are normalised by the mass and inertia: they follow it)
        warn_other_vehicle(pre, load_vehicle_name(vehicle))
    plant = controller_plant(plant, vehicle)
    opts = pre.options
    row = np.zeros(L.N_PARAMS)
    row[L.H_KIND] = spec.code
    row[L.H_T] = T
    row[L.H_POS] = 1.0 if position_loop else 0.0
    row[L.H_ITD] = option_code("itd_form", opts.itd_form)
    row[L.H_LAW] = option_code("law", opts.law)
    row[L.H_OBS] = option_code("observer", opts.observer)
    row[L.H_HOVER] = 1.0 if opts.hover_feedforward else 0.0
    row[L.H_DMODE] = option_code("pid_derivative", opts.pid_derivative)
    row[L.PLANT_OFF:L.PLANT_OFF + len(PARAM_INDEX)] = plant.to_array()
    row[L.O_MIXER] = option_code("mixer", opts.mixer)
    row[L.O_OBSIN] = option_code("observer_input", opts.observer_input)
    row[L.O_ITDSTART] = option_code("itd_start", opts.itd_start)
    row[L.O_AW] = option_code("anti_windup", opts.anti_windup)
    row[L.O_LPF] = opts.measurement_lowpass
    row[L.O_MTAU] = opts.observer_motor_tau
    row[L.O_YAWERR] = option_code("yaw_error", opts.yaw_error)
    row[L.O_ITDFF] = option_code("itd_feedforward", opts.itd_feedforward)
    if not spec.per_channel:
        _pack_vehicle_kind(spec, row, units, vehicle)
        return row
    for c, ch in enumerate(UNIT_CHANNELS):
        unit = units[ch]
        if kind == "iadrc":
            check_observer(int(row[L.H_OBS]), unit.omega_o, T, f"iadrc.{ch}.omega_o")
        for j, f in enumerate(L.UNIT_FIELDS[kind]):
            row[L.UNIT_OFF + c * L.UNIT_STRIDE + j] = getattr(unit, f)
    if pre.position is not None:
        ctrl = pre.position.controller
        for a, ax in enumerate((pre.position.x, pre.position.y)):
            if isinstance(ax, PositionADRCAxis):
                check_observer(int(row[L.H_OBS]), ax.omega_o, T, f"position.{'xy'[a]}.omega_o")
            for j, f in enumerate(L.POSITION_FIELDS[ctrl]):
                row[L.POS_OFF + a * L.UNIT_STRIDE + j] = getattr(ax, f)
        row[L.POS_CTRL] = POSITION_CONTROLLERS.index(ctrl)
        row[L.POS_TILT] = math.radians(pre.position.tilt_max_deg)
        row[L.POS_TILTCOMP] = 1.0 if pre.position.tilt_compensation else 0.0
        row[L.POS_FF] = 1.0 if pre.position.feedforward else 0.0
        row[L.POS_FLAT] = 1.0 if pre.position.flatness else 0.0
        if vehicle is not None:
            row[L.POS_DRAGL], row[L.POS_DRAGQ] = xy_drag(vehicle)
    return row


def xy_drag(vehicle: Vehicle | str | Path) -> tuple[float, float]:
    """The vehicle's still-air parasitic drag per unit mass in x-y, for the feedforward.

    Returns
    -------
    (float, float)
        The mean of ``c_lin`` over the body's x and y axes over the mass (1/s) and
        the same of ``c_quad`` (1/m): the acceleration drag takes off a body moving
        horizontally at v is about ``(c_lin + c_quad |v|) v / m`` (exact when x and
        y are equal, as on every packaged vehicle).
    """
    from ..conditions import load_vehicle  # late: conditions is a separate layer

    v = load_vehicle(vehicle)
    return (0.5 * (v.c_lin[0] + v.c_lin[1]) / v.m, 0.5 * (v.c_quad[0] + v.c_quad[1]) / v.m)


def _pack_vehicle_kind(spec: ControllerKind, row: np.ndarray, gains: Any,
                       vehicle: Vehicle | str | Path | None) -> None:
    """A whole-vehicle kind's table into its slots (its module's ``GAINS``), in place."""
    mod = vehicle_gains(spec)
    for g in mod.GAINS:
        v = getattr(gains, g.field)
        if g.axes:
            row[g.slot:g.slot + len(g.axes)] = v
        else:
            row[g.slot] = (1.0 if v else 0.0) if g.flag else v
    row[mod.OFFSET_SLOT] = _heading_offset(vehicle)
    for slot, value in mod.FIXED_SLOTS:
        row[slot] = value


def _heading_offset(vehicle: Vehicle | str | Path | None) -> float:
    """The nose heading offset of the body x axis, rad (0 without a vehicle: a plus frame)."""
    if vehicle is None:
        return 0.0
    from ..conditions import load_vehicle

    v = vehicle if not isinstance(vehicle, str | Path) else load_vehicle(vehicle)
    return math.radians(v.heading_offset_deg)


def _preset_path(kind: str, name: str) -> str:
    """Preset key path of a layout name (``"phi.k11"`` -> ``"iadrc.phi.k11"``)."""
    head = name.split(".", 1)[0]
    if head in UNIT_CHANNELS:
        return f"{kind}.{name}"
    if head in ("x", "y"):
        return f"position.{name}"
    return name


def preset_with(
    preset: PresetLike, kind: str, values: Mapping[str, float | str | bool], name: str | None = None
) -> Preset:
    """A preset with some gains replaced, by layout name or full preset path.

    Parameters
    ----------
    preset : Preset, str or Path
        The base preset.
    kind : str
        Kind (:data:`iadrc.kinds.REGISTRY`) that short names such as
        ``"phi.k11"`` refer to.
    values : dict
        ``{"phi.k11": 3.0, "x.k11": 0.5, "position.tilt_max_deg": 15.0,
        "options.law": "literal", "nlpid.z.k31": 1.0, ...}``;
        ``"position.tilt_max_rad"`` is converted to degrees. For a whole-vehicle
        kind, its layout names (``"z.kp_pos"``: one element of ``[se3] kp_pos``,
        ``"cascade.d_cutoff_hz"``) or its table's paths.
    name : str, optional
        Name of the new preset.

    Returns
    -------
    Preset
        Validated again (ConfigError on an invalid value, naming its path).
    """
    spec = _spec(kind)
    pre = as_preset(preset)
    paths: dict[str, object] = {}
    vectors: dict[str, list[float]] = {}
    gains = () if spec.per_channel else vehicle_gains(spec).GAINS
    axes = {n: (g, i) for g in gains if g.axes for i, (n, _) in enumerate(g.names(kind))}
    for k, v in values.items():
        if k in axes:
            g, i = axes[k]
            vec = vectors.setdefault(g.field, list(getattr(pre.require(kind), g.field)))
            vec[i] = v  # type: ignore[assignment]  # validated by with_values
        elif k == "position.tilt_max_rad":
            paths["position.tilt_max_deg"] = math.degrees(float(v))
        elif not spec.per_channel:
            paths[k] = v
        else:
            paths[_preset_path(kind, k)] = v
    paths.update({f"{kind}.{f}": vec for f, vec in vectors.items()})
    return pre.with_values(paths, name=name)


def unpack_params(
    kind: str, row: np.ndarray, base: PresetLike = "paper", name: str | None = None
) -> Preset:
    """Turn a (tuned) parameter row back into a :class:`~iadrc.presets.Preset`.

    The unit gains of ``kind`` (a whole-vehicle kind: its table), the
    position-loop gains (when ``base`` has a ``[position]`` section and ``kind``
    is per channel) and the options are read from the row; everything
    else (the other kinds' sections, meta) comes from ``base``. The plant
    model, T and the position-loop flag are not part of a preset.

    Parameters
    ----------
    kind : str
        A kind of :data:`iadrc.kinds.REGISTRY`.
    row : array_like, shape (N_PARAMS,)
    base : Preset, str or Path
    name : str, optional
        Name of the new preset (default: the base name).
    """
    spec = _spec(kind)
    row = np.asarray(row, dtype=np.float64).reshape(-1)
    if row.shape != (L.N_PARAMS,):
        raise ValueError(f"row must have {L.N_PARAMS} entries, got {row.shape}")
    pre = as_preset(base)
    pre.require(kind)
    lay = param_layout(kind, position_controller(pre))
    vals = _row_options(row, lay)
    if not spec.per_channel:
        for g in vehicle_gains(spec).GAINS:
            for n, i in g.names(kind):
                vals[n] = bool(row[i] != 0.0) if g.flag else float(row[i])
        return preset_with(pre, kind, vals, name=name)
    for ch in UNIT_CHANNELS:
        for f in L.UNIT_FIELDS[kind]:
            vals[f"{ch}.{f}"] = float(row[lay[f"{ch}.{f}"]])
    if pre.position is not None:
        want = POSITION_CONTROLLERS.index(pre.position.controller)
        if row[L.POS_CTRL] != want:
            raise config_error("position.controller", row[L.POS_CTRL],
                               f"the code {want} of the base preset's x-y controller "
                               f"{pre.position.controller!r}")
        for axis in ("x", "y"):
            for f in L.POSITION_FIELDS[pre.position.controller]:
                vals[f"{axis}.{f}"] = float(row[lay[f"{axis}.{f}"]])
        vals["position.tilt_max_rad"] = float(row[lay["position.tilt_max_rad"]])
        for flag in ("tilt_compensation", "feedforward", "flatness"):
            vals[f"position.{flag}"] = bool(row[lay[f"position.{flag}"]] != 0.0)
    return preset_with(pre, kind, vals, name=name)


def _row_options(row: np.ndarray, lay: dict[str, int]) -> dict[str, float | str | bool]:
    """The ``[options]`` of a parameter row, as ``{"options.<name>": value}``."""
    vals: dict[str, float | str | bool] = {}
    for opt, choices in OPTION_CHOICES.items():
        code = int(row[lay[f"options.{opt}"]])
        if not 0 <= code < len(choices):
            raise config_error(f"options.{opt}", row[lay[f"options.{opt}"]],
                               f"a code in 0..{len(choices) - 1} ({list(choices)})")
        vals[f"options.{opt}"] = choices[code]
    vals["options.hover_feedforward"] = bool(row[lay["options.hover_feedforward"]] != 0.0)
    for opt in OPTION_NUMBERS:
        vals[f"options.{opt}"] = float(row[lay[f"options.{opt}"]])
    return vals


def init_state(x0: np.ndarray, ref0: np.ndarray) -> np.ndarray:
    """Initial controller states, one row per run.

    Parameters
    ----------
    x0 : array_like, shape (n, 12)
        Initial plant states.
    ref0 : array_like, shape (n, 6)
        Initial references ``[x, y, altitude, phi, theta, psi]``.

    Returns
    -------
    numpy.ndarray, shape (n, N_STATE)
        Per block (see :mod:`iadrc.control.layout`): r1 = r(0), r2 = 0,
        observer state [y(0), 0, 0], previous y = y(0), integral 0, previous
        error = r(0) - y(0). Independent of the kind and the gains. Each row is
        :func:`iadrc.control.cascade.quad_reset` (the kernel the generated C
        library's ``iadrc_reset`` is translated from).

    Raises
    ------
    ConfigError
        If ``x0`` or ``ref0`` holds anything but real numbers (complex values,
        strings: :func:`iadrc.validate.real_array`).
    """
    x0 = np.atleast_2d(validate.real_array("x0", x0))
    ref0 = np.atleast_2d(validate.real_array("ref0", ref0))
    n = max(x0.shape[0], ref0.shape[0])
    x0 = np.ascontiguousarray(np.broadcast_to(x0, (n, 12)))
    ref0 = np.ascontiguousarray(np.broadcast_to(ref0, (n, 6)))
    out = np.empty((n, L.N_STATE))
    _reset_batch(x0, ref0, out)
    return out


@njit(**L.KERNEL)
def _reset_batch(x0, ref0, out):  # pragma: no cover - compiled
    for i in range(out.shape[0]):
        quad_reset(x0[i], ref0[i], out[i])


def build_controller(
    kind: str,
    preset: PresetLike = "paper",
    T: float = defaults.T,
    plant: QuadrotorParams | None = None,
    position_loop: bool = False,
    vehicle: Vehicle | str | Path | None = None,
) -> CompiledController:
    """The compiled quadrotor controller for :func:`iadrc.sim.simulate`.

    Parameters
    ----------
    kind : {"iadrc", "lpid", "nlpid", "se3", "cascade"}
        IADRC (eqs. 3-6), linear PID (Table 4), nonlinear PID, the geometric
        controller on SE(3) (:mod:`iadrc.control.se3`; the preset's ``[se3]``) or
        the PX4-style cascade (:mod:`iadrc.control.px4`; ``[cascade]``).
    preset : Preset, str or Path
        Gains (default the ``paper`` preset: Tables 1-4).
    T : float
        Control period, s; must equal the ``T`` given to ``simulate``.
    plant : QuadrotorParams, optional
        The controller's (nominal) plant model, Table A by default. Keep it
        nominal when the simulated plant changes (the controller is not told).
    position_loop : bool
        Derive the phi, theta references from x-y setpoints (ref[0], ref[1]).
    vehicle : Vehicle, str or Path, optional
        Instead of ``plant``: a vehicle (or its name or file) whose
        ``to_params(rotor_limits=True)`` is the controller's plant model, so the
        controller knows the rotor limits (:func:`controller_plant`).

    Returns
    -------
    CompiledController
        ``step`` = :func:`iadrc.control.cascade.quad_step`, ``params`` one row
        (replace with an (n, N_PARAMS) array for a batch of candidates),
        signals :func:`iadrc.control.layout.signal_names`.
    """
    pre = as_preset(preset)
    row = pack_params(kind, pre, T, plant, position_loop, vehicle)
    meta = {"vehicle": load_vehicle_name(vehicle)} if vehicle is not None else {}
    return CompiledController(
        step=quad_step,
        params=row[None, :],
        init_state=init_state,
        signal_names=L.signal_names(position_loop),
        name=f"{kind}:{pre.name}",
        meta={
            "controller_kind": kind,
            "preset": pre.name,
            "preset_source": pre.source,
            "control_period": float(T),
            "position_loop": bool(position_loop),
            **meta,
        },
        work_per_period=itd_work,
    )


def warn_other_vehicle(preset: Preset, vehicle: str) -> None:
    """Warn (:class:`~iadrc.errors.VehicleMismatchWarning`) if ``preset`` is for another vehicle.

    Parameters
    ----------
    preset : Preset
        Its ``vehicle`` names the airframe its gains were made for.
    vehicle : str
        The name of the vehicle the controller is built for.
    """
    if vehicle == preset.vehicle:
        return
    warnings.warn(
        f"preset {preset.name!r} holds gains made for the vehicle {preset.vehicle!r}, flown "
        f"here on {vehicle!r}: they may ring or crash on it; tune them for it (iadrc tune "
        f"--preset with this --vehicle and --conditions), or, if they were made for it, say "
        f"so in the preset ([meta] vehicle = {json.dumps(vehicle)})",
        VehicleMismatchWarning, stacklevel=3)


def load_vehicle_name(vehicle: Vehicle | str | Path) -> str:
    """The name of a vehicle given as a Vehicle, name or path."""
    from ..conditions import load_vehicle

    return load_vehicle(vehicle).name


def itd_work(params: np.ndarray) -> np.ndarray:
    """ITD sub-steps per control period of each parameter row (0 for the PID kinds).

    Parameters
    ----------
    params : numpy.ndarray, shape (m, N_PARAMS)
        Parameter rows (:func:`pack_params`).

    Returns
    -------
    numpy.ndarray, shape (m,)
        Sum over the four IADRC units of the eq. (3) RK4 sub-steps per period
        (:func:`iadrc.control.itd.itd_substeps_float`), as floats.
    """
    rows = np.atleast_2d(np.asarray(params, dtype=np.float64))
    out = np.zeros(rows.shape[0])
    for i, row in enumerate(rows):
        if int(row[L.H_KIND]) != KIND_IADRC:
            continue
        for c in range(len(UNIT_CHANNELS)):
            u = L.UNIT_OFF + c * L.UNIT_STRIDE
            out[i] += itd_substeps_float(row[L.H_T], row[u + L.I_R], row[u + L.I_BETA],
                                         row[u + L.I_GAMMA])
    return out
