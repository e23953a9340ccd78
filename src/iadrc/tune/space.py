"""The tuner's search space: parameter bounds per controller kind and unit, from TOML.

A bounds file (the packaged default is ``iadrc/tune/bounds.toml``; its
comments explain every number) has one table per controller kind and unit,
``[<kind>.<unit>]``, whose keys are fields of that kind's preset table
(:class:`iadrc.presets.IADRCUnit`, ``LPIDUnit``, ``NLPIDUnit``)::

    [iadrc.phi]
    omega_o = [10.0, 300.0, "log"]          # [lower, upper, scale]
    b0 = { lower = 5.9e-4, upper = 5.9e-3, scale = "log" }
    alpha1 = [0.8, 1.2]                     # scale "lin" by default

an optional ``[position.<controller>.<axis>]`` table per x-y controller
(``nlpid``: :class:`iadrc.presets.NLPIDUnit` fields; ``adrc``:
:class:`iadrc.presets.PositionADRCAxis`) and axis (``x``, ``y``), for
``iadrc tune --units x,y``::

    [position.adrc.x]
    omega_o = [1.0, 30.0, "log"]

and an optional ``[limits]`` table of :class:`iadrc.sim.SimBounds` fields that
stop a diverging candidate's run early.

Scales
------
``"lin"``: the GA variable is the value itself. ``"log"``: the GA variable is
``log10(value)``, searched uniformly between ``log10(lower)`` and
``log10(upper)``; use it for scale parameters whose sensible values span
decades (observer bandwidths, input gains, feedback gains), so that crossover
and mutation act on ratios, not on absolute steps dominated by the upper end.

Validation (:class:`~iadrc.errors.ConfigError` naming the key, e.g.
``bounds.iadrc.phi.b0.lower``): kinds, units and fields must exist (the
output limits ``u_min``/``u_max`` cannot be tuned); ``lower < upper``, both
finite; the preset's own rule for the field holds at the lower end (``> 0``
for ``omega_o``, ``b0``, ITD ``R``/``beta``/``gamma``, the powers ``alpha_i``
and ``int_limit``; ``>= 0`` for gains and ``mu_i``); ``"log"`` needs
``lower > 0``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import validate
from ..control import param_layout
from ..control.builder import vehicle_gains
from ..errors import ConfigError, config_error
from ..io import read_toml
from ..kinds import REGISTRY
from ..params import QuadrotorParams
from ..presets import IADRCUnit, LPIDUnit, NLPIDUnit
from ..presets.schema import POSITION_AXIS
from ..sim import SimBounds
from ..vocab import POSITION_CHANNELS, SCORED_CHANNELS, UNIT_CHANNELS

if TYPE_CHECKING:
    from ..conditions import Vehicle

__all__ = ["KIND_UNITS", "ParamBound", "Bounds", "SearchSpace", "load_bounds", "default_bounds"]

#: Preset dataclass of each per-channel controller kind (the fields that may be bounded).
KIND_UNITS: dict[str, type] = {"iadrc": IADRCUnit, "lpid": LPIDUnit, "nlpid": NLPIDUnit}

_SCALES = ("lin", "log")
_NOT_TUNABLE = ("u_min", "u_max")



def _vehicle_fields(kind: str) -> dict[str, dict[str, str | None]]:
    """Per axis, the tunable fields of a whole-vehicle kind and their rule (gains: >= 0).

    Its three-element gains (its module's ``GAINS``) are bounded per axis, as
    ``[se3.z] kp_pos = [..]``; its scalars and flags are not tuned.
    """
    out: dict[str, dict[str, str | None]] = {}
    for g in vehicle_gains(REGISTRY[kind]).GAINS:
        for a in g.axes:
            out.setdefault(a, {})[g.field] = "nonneg"
    return out


@dataclass(frozen=True)
class ParamBound:
    """Box of one tuned parameter.

    Parameters
    ----------
    name : str
        Layout name ``"<unit>.<field>"``, e.g. ``"phi.b0"``
        (:func:`iadrc.control.param_layout`).
    lower, upper : float
        Bounds in the parameter's own unit (``lower < upper``).
    scale : {"lin", "log"}
        Search scale (see the module docstring).
    """

    name: str
    lower: float
    upper: float
    scale: str = "lin"

    @property
    def unit(self) -> str:
        """The unit (channel) the parameter belongs to."""
        return self.name.split(".", 1)[0]

    @property
    def field(self) -> str:
        """The preset field, e.g. ``"b0"``."""
        return self.name.split(".", 1)[1]

    def to_gene(self, value: np.ndarray | float) -> np.ndarray:
        """Parameter value(s) to GA variable(s), clipped into the box."""
        v = np.clip(np.asarray(value, dtype=float), self.lower, self.upper)
        return np.log10(v) if self.scale == "log" else v

    def from_gene(self, gene: np.ndarray | float) -> np.ndarray:
        """GA variable(s) to parameter value(s), clipped into the box."""
        g = np.asarray(gene, dtype=float)
        v = 10.0**g if self.scale == "log" else g
        return np.clip(v, self.lower, self.upper)

    @property
    def gene_bounds(self) -> tuple[float, float]:
        """``(xl, xu)`` of the GA variable."""
        if self.scale == "log":
            return math.log10(self.lower), math.log10(self.upper)
        return self.lower, self.upper

    def to_dict(self) -> dict[str, Any]:
        """``{"lower": .., "upper": .., "scale": ..}``."""
        return {"lower": self.lower, "upper": self.upper, "scale": self.scale}


@dataclass(frozen=True)
class Bounds:
    """A validated bounds file: boxes per kind and the divergence limits.

    Parameters
    ----------
    params : dict of str to tuple of ParamBound
        Per kind (``iadrc``, ``lpid``, ``nlpid``), the boxes in file order
        (units z, phi, theta, psi first to last, fields in file order); per
        x-y controller (``position.nlpid``, ``position.adrc``) the boxes of
        the axes x, y.
    limits : dict of str to float
        :class:`iadrc.sim.SimBounds` fields given in ``[limits]``.
    source : str
        File it was read from.
    """

    params: dict[str, tuple[ParamBound, ...]]
    limits: dict[str, float]
    source: str = ""

    def for_kind(self, kind: str, units: tuple[str, ...] = UNIT_CHANNELS,
                 position: str = "nlpid") -> tuple[ParamBound, ...]:
        """The boxes of one kind restricted to ``units``, in unit order z, phi, theta, psi, x, y.

        The boxes of x and y are those of the x-y controller ``position``
        (``[position.<position>]``), whatever the kind.
        """
        boxes = self.params.get(kind, ())
        out = tuple(b for u in UNIT_CHANNELS if u in units for b in boxes if b.unit == u)
        # a whole-vehicle kind's x, y gains are its own; the per-channel kinds' the x-y loop's
        xy = (self.params.get(f"position.{position}", ()) if REGISTRY[kind].per_channel
              else boxes)
        out += tuple(b for u in POSITION_CHANNELS if u in units for b in xy if b.unit == u)
        if not out:
            raise config_error(
                f"bounds.{kind}", "<missing>",
                f"at least one bounded parameter for the units {list(units)} "
                f"in {self.source or 'the bounds file'}",
            )
        for u in POSITION_CHANNELS:
            if u in units and not any(b.unit == u for b in out):
                raise config_error(
                    f"bounds.position.{position}.{u}" if REGISTRY[kind].per_channel
                    else f"bounds.{kind}.{u}", "<missing>",
                    f"at least one bounded parameter for the tuned axis {u} of the "
                    + (f"{position} x-y controller" if REGISTRY[kind].per_channel else kind)
                    + f" in {self.source or 'the bounds file'}",
                )
        return out

    def for_vehicle(self, vehicle: Vehicle) -> Bounds:
        """The boxes moved from the paper vehicle onto ``vehicle``.

        The packaged boxes are absolute numbers around the paper vehicle's
        (Table A's) gains. Each gain that carries the airframe is scaled by the
        ratio of the vehicle's to Table A's: the IADRC's ``b0`` by the true
        input gain (:func:`iadrc.analysis.stability.plant_gain`;
        docs/readings.md#control-signal-units), the LPID's and NLPID's gains
        (``kp kd ki``, ``k11`` .. ``k32``, in N or N m per unit of error) by the
        mass or the axis inertia. The rest (bandwidths, the eq. (5) gains in
        units of y'', the x-y loops' accelerations) does not depend on the
        airframe and is kept.

        Parameters
        ----------
        vehicle : Vehicle
            The airframe flown.

        Returns
        -------
        Bounds
            ``source`` names the file and the vehicle.
        """
        from ..analysis.stability import plant_gain

        paper = QuadrotorParams()
        mine = vehicle.to_params()
        inertia = {"z": ("m",), "phi": ("Ix",), "theta": ("Iy",), "psi": ("Iz",)}
        pid_fields = {"kp", "kd", "ki", "k11", "k12", "k21", "k22", "k31", "k32"}
        params: dict[str, tuple[ParamBound, ...]] = {}
        for kind, boxes in self.params.items():
            out = []
            for b in boxes:
                f = 1.0
                if b.unit in inertia:
                    if kind == "iadrc" and b.field == "b0":
                        f = plant_gain(b.unit, mine) / plant_gain(b.unit, paper)
                    elif kind in ("lpid", "nlpid") and b.field in pid_fields:
                        key = inertia[b.unit][0]
                        f = getattr(mine, key) / getattr(paper, key)
                out.append(replace(b, lower=b.lower * f, upper=b.upper * f))
            params[kind] = tuple(out)
        return Bounds(params=params, limits=dict(self.limits),
                      source=f"{self.source or 'bounds.toml'} (scaled for {vehicle.name})")

    def sim_bounds(self, scenario_bounds: SimBounds) -> SimBounds:
        """The tighter of the scenario's bounds and ``[limits]``."""
        d = {f.name: getattr(scenario_bounds, f.name) for f in fields(SimBounds)}
        for k, v in self.limits.items():
            d[k] = max(d[k], v) if k == "altitude_min" else min(d[k], v)
        return SimBounds(**d)

    def to_dict(self) -> dict[str, Any]:
        """Nested mapping in the file schema (tables of lower/upper/scale)."""
        out: dict[str, Any] = {"limits": dict(self.limits)}
        for kind, boxes in self.params.items():
            sec: dict[str, Any] = {}
            for b in boxes:
                sec.setdefault(b.unit, {})[b.field] = b.to_dict()
            head, _, ctrl = kind.partition(".")
            if ctrl:
                out.setdefault(head, {})[ctrl] = sec
            else:
                out[kind] = sec
        return out


def _box(where: str, spec: Any) -> tuple[float, float, str]:
    if isinstance(spec, list):
        if len(spec) not in (2, 3):
            raise config_error(where, spec, '[lower, upper] or [lower, upper, "lin" | "log"]')
        lo = validate.real(f"{where}.lower", spec[0], "a finite number")
        hi = validate.real(f"{where}.upper", spec[1], "a finite number")
        scale = spec[2] if len(spec) == 3 else "lin"
    elif isinstance(spec, dict):
        for k in spec:
            if k not in ("lower", "upper", "scale"):
                raise config_error(f"{where}.{k}", spec[k],
                                   "a key among ['lower', 'upper', 'scale']")
        for k in ("lower", "upper"):
            if k not in spec:
                raise config_error(f"{where}.{k}", "<missing>", "a required key")
        lo = validate.real(f"{where}.lower", spec["lower"], "a finite number")
        hi = validate.real(f"{where}.upper", spec["upper"], "a finite number")
        scale = spec.get("scale", "lin")
    else:
        raise config_error(where, spec, '[lower, upper, scale] or {lower, upper, scale}')
    if scale not in _SCALES:
        raise config_error(f"{where}.scale", scale, f"one of {list(_SCALES)}")
    if not lo < hi:
        raise config_error(f"{where}.upper", hi, f"a bound above lower = {lo:g}")
    return lo, hi, scale


_RULE_TEXT = {
    "pos": "a lower bound > 0 (the preset requires a positive value)",
    "intlim": "a lower bound > 0 (the preset requires a positive value)",
    "nonneg": "a lower bound >= 0 (the preset requires a value >= 0)",
}


def _parse(data: Any, source: str) -> Bounds:
    if not isinstance(data, dict):
        raise config_error("bounds", data, "a table")
    top = ("limits", *REGISTRY, "position")
    for key in data:
        if key not in top:
            raise config_error(f"bounds.{key}", data[key], f"a table among {list(top)}")
    limits = _limits(data.get("limits", {}))
    params = {kind: _kind_boxes(kind, _unit_rules(kind), data[kind],
                                UNIT_CHANNELS if REGISTRY[kind].per_channel else SCORED_CHANNELS)
              for kind in REGISTRY if kind in data}
    pos = data.get("position", {})
    if not isinstance(pos, dict):
        raise config_error("bounds.position", pos,
                           f"a table of x-y controllers among {list(POSITION_AXIS)}")
    for ctrl, sec in pos.items():
        if ctrl not in POSITION_AXIS:
            raise config_error(f"bounds.position.{ctrl}", sec,
                               f"an x-y controller among {list(POSITION_AXIS)}")
        params[f"position.{ctrl}"] = _kind_boxes(f"position.{ctrl}", _class_rules(
            POSITION_AXIS[ctrl]), sec, POSITION_CHANNELS)
    return Bounds(params=params, limits=limits, source=source)


def _limits(data: Any) -> dict[str, float]:
    """The ``[limits]`` table: SimBounds fields, checked together."""
    if not isinstance(data, dict):
        raise config_error("bounds.limits", data, "a table of SimBounds fields")
    allowed = [f.name for f in fields(SimBounds)]
    limits = {}
    for k, v in data.items():
        if k not in allowed:
            raise config_error(f"bounds.limits.{k}", v, f"a key among {allowed}")
        limits[k] = validate.real(f"bounds.limits.{k}", v, "a finite number")
    try:
        SimBounds(**limits)
    except ConfigError as exc:
        raise ConfigError(f"bounds.limits: {exc}") from None
    return limits


def _class_rules(cls: type) -> Callable[[str], dict[str, str | None]]:
    """Every unit's fields are those of the dataclass ``cls``, with their preset rules."""
    rules: dict[str, str | None] = {f.name: f.metadata.get("rule") for f in fields(cls)}
    return lambda _unit: rules


def _unit_rules(kind: str) -> Callable[[str], dict[str, str | None]]:
    """For a kind, the tunable fields of a unit and the preset's rule of each."""
    if REGISTRY[kind].per_channel:
        return _class_rules(KIND_UNITS[kind])
    per_axis = _vehicle_fields(kind)
    return lambda unit: per_axis.get(unit, {})


def _kind_boxes(kind: str, rules_of: Callable[[str], dict[str, str | None]], sec: Any,
                units: tuple[str, ...] = UNIT_CHANNELS) -> tuple[ParamBound, ...]:
    """The boxes of one kind's section ``{unit: {param: box}}``, in file order."""
    if not isinstance(sec, dict):
        raise config_error(f"bounds.{kind}", sec,
                           f"a table of units among {list(units)}")
    boxes = []
    for unit, table in sec.items():
        where = f"bounds.{kind}.{unit}"
        if unit not in units:
            raise config_error(where, table, f"a unit among {list(units)}")
        if not isinstance(table, dict):
            raise config_error(where, table, "a table of parameter bounds")
        meta = rules_of(unit)
        for name, spec in table.items():
            w = f"{where}.{name}"
            if name not in meta or name in _NOT_TUNABLE:
                tunable = [n for n in meta if n not in _NOT_TUNABLE]
                raise config_error(w, spec, f"a tunable {kind} parameter among {tunable}")
            lo, hi, scale = _box(w, spec)
            _check_rule(w, meta[name], lo, scale)
            boxes.append(ParamBound(f"{unit}.{name}", lo, hi, scale))
    return tuple(boxes)


def _check_rule(w: str, rule: str | None, lo: float, scale: str) -> None:
    """The lower bound ``lo`` must respect the preset's rule for the field and the scale."""
    if rule in ("pos", "intlim") and not lo > 0:
        raise config_error(f"{w}.lower", lo, _RULE_TEXT[rule])
    if rule == "nonneg" and lo < 0:
        raise config_error(f"{w}.lower", lo, _RULE_TEXT[rule])
    if scale == "log" and not lo > 0:
        raise config_error(f"{w}.lower", lo, 'a lower bound > 0 for scale "log"')


def load_bounds(path: str | Path | None = None) -> Bounds:
    """Read and validate a bounds file (the packaged default when ``path`` is None).

    Parameters
    ----------
    path : str or Path, optional
        A TOML file in the schema of the module docstring.

    Returns
    -------
    Bounds

    Raises
    ------
    ConfigError
        Missing file, invalid TOML or any invalid entry (the message names the
        key path, e.g. ``bounds.iadrc.phi.b0.lower``).
    """
    if path is None:
        res = resources.files(__package__).joinpath("bounds.toml")
        return _parse(read_toml(res, "bounds"), "bounds.toml (packaged)")
    return _parse(read_toml(Path(path), "bounds"), str(path))


def default_bounds() -> Bounds:
    """The packaged bounds (``iadrc/tune/bounds.toml``)."""
    return load_bounds(None)


@dataclass(frozen=True)
class SearchSpace:
    """The GA's variables for one controller kind: boxes and their layout slots.

    Parameters
    ----------
    kind : {"iadrc", "lpid", "nlpid"}
    params : tuple of ParamBound
        One per GA variable, in order.
    position : {"nlpid", "adrc"}
        The x-y controller, whose fields name the x, y parameters (default
        ``"nlpid"``).
    """

    kind: str
    params: tuple[ParamBound, ...]
    position: str = "nlpid"

    @property
    def n_var(self) -> int:
        """Number of GA variables."""
        return len(self.params)

    @property
    def names(self) -> tuple[str, ...]:
        """Layout names of the variables, e.g. ``("z.omega_o", ...)``."""
        return tuple(b.name for b in self.params)

    @property
    def units(self) -> tuple[str, ...]:
        """Units that have at least one tuned parameter, in order z, phi, theta, psi, x, y."""
        have = {b.unit for b in self.params}
        return tuple(u for u in SCORED_CHANNELS if u in have)

    @property
    def slots(self) -> np.ndarray:
        """Index of each variable in a parameter row (int array, shape (n_var,))."""
        lay = param_layout(self.kind, self.position)
        return np.array([lay[n] for n in self.names], dtype=np.int64)

    @property
    def xl(self) -> np.ndarray:
        """Lower GA bounds, shape (n_var,)."""
        return np.array([b.gene_bounds[0] for b in self.params])

    @property
    def xu(self) -> np.ndarray:
        """Upper GA bounds, shape (n_var,)."""
        return np.array([b.gene_bounds[1] for b in self.params])

    def decode(self, X: np.ndarray) -> np.ndarray:
        """GA variables (n, n_var) to parameter values (n, n_var) in their own units."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return np.column_stack([b.from_gene(X[:, i]) for i, b in enumerate(self.params)])

    def encode(self, values: np.ndarray) -> np.ndarray:
        """Parameter values (n, n_var) to GA variables (n, n_var), clipped into the boxes."""
        V = np.atleast_2d(np.asarray(values, dtype=float))
        return np.column_stack([b.to_gene(V[:, i]) for i, b in enumerate(self.params)])

    def rows(self, base_row: np.ndarray, X: np.ndarray) -> np.ndarray:
        """Parameter rows (n, N_PARAMS): ``base_row`` with the decoded ``X`` written in."""
        V = self.decode(X)
        out = np.repeat(np.asarray(base_row, dtype=float)[None, :], V.shape[0], axis=0)
        out[:, self.slots] = V
        return np.ascontiguousarray(out)

    def containing(self, values: np.ndarray) -> SearchSpace:
        """The boxes widened, where needed, to hold ``values`` (the starting preset's).

        Parameters
        ----------
        values : ndarray, shape (n_var,)
            A parameter value per variable, in its own unit.

        Returns
        -------
        SearchSpace
            ``self`` when every value is inside its box; otherwise a space whose
            boxes reach each value outside (a log-scaled box only for a positive
            value), so that the GA's seed individual is the start itself, not
            the start clipped, and the tuned result is never worse than the start.
        """
        v = np.asarray(values, dtype=float).ravel()
        out = []
        for b, x in zip(self.params, v, strict=True):
            if math.isfinite(x) and (b.scale == "lin" or x > 0.0) and not (
                    b.lower <= x <= b.upper):
                b = replace(b, lower=min(b.lower, float(x)), upper=max(b.upper, float(x)))
            out.append(b)
        widened = tuple(out)
        return self if widened == self.params else replace(self, params=widened)

    def values(self, x: np.ndarray) -> dict[str, float]:
        """One candidate's GA variables (n_var,) as ``{layout name: value}``."""
        v = self.decode(np.asarray(x, dtype=float)[None, :])[0]
        return {n: float(val) for n, val in zip(self.names, v, strict=True)}
