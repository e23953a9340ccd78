"""Performance metrics on sampled time series: eq. (28) terms, the OPI, step metrics.

Conventions
-----------
* ``t`` is a 1-D array of sample times, shape ``(K,)``, in s, strictly
  increasing (it need not be uniform and need not start at 0).
* Signals have shape ``(..., K)``: the last axis is time, any leading axes are a
  batch (runs, channels). Every metric reduces the time axis and returns an
  array of shape ``(...)``, or a Python ``float`` when the signal is 1-D.
* Integrals use the trapezoid rule on the given samples, for every integral in
  this module (:func:`itae`, :func:`usqr`, :func:`uabs`). For signals that are
  piecewise constant between control samples (a zero-order hold) the
  trapezoid rule is within O(max |du| dt) of the exact integral; record the
  signals finely enough (the simulator records at the control period) for
  that to be negligible.

Non-finite data
---------------
A diverged run ends with ``NaN`` or ``inf`` samples. No function here raises or
warns because of them: a metric whose window contains a non-finite sample
returns ``NaN`` (integrals and peaks of an ``inf`` signal may return ``inf``),
so one bad run in a batch never spoils the others. :func:`opi` maps any
non-finite weighted term to ``+inf`` so a diverged run ranks last in a
minimisation. :func:`settling_time` uses ``+inf`` for "never settled within the
record" and ``NaN`` for "undefined" (non-finite data, zero step, empty window);
neither is valid JSON, so callers that serialise results must map them (e.g. to
``null``).

Malformed *inputs* (``t`` not 1-D or not increasing, shapes that do not match)
raise :class:`ValueError`; invalid OPI weights or normalisers raise
:class:`~iadrc.errors.ConfigError` naming the field.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import validate
from .defaults import OPI_TERM_WEIGHTS, OPI_UNIT_WEIGHT, SETTLING_BAND
from .errors import ConfigError, config_error
from .io import read_toml
from .vocab import SCORED_CHANNELS, UNIT_CHANNELS

__all__ = [
    "OPI_TERMS",
    "OPIWeights",
    "Step",
    "itae",
    "max_coupling",
    "opi",
    "opi_terms",
    "overshoot_pct",
    "peak_error_after",
    "peak_error_pct",
    "reference_steps",
    "settling_time",
    "step_times",
    "uabs",
    "usqr",
]

#: The three terms of eq. (28) in the order of their weights gamma_1j, gamma_2j, gamma_3j.
OPI_TERMS: tuple[str, ...] = ("uabs", "usqr", "itae")

#: Tolerance on "weights sum to 1" (eq. 28), loose enough for hand-typed TOML values.
_SUM_TOL = 1e-6

Result = float | NDArray[np.float64]


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------
def _time(t: ArrayLike) -> NDArray[np.float64]:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be a 1-D array of at least 2 sample times, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t must contain only finite sample times")
    if np.any(np.diff(t) <= 0.0):
        raise ValueError("t must be strictly increasing")
    return t


def _signal(t: NDArray[np.float64], x: ArrayLike, name: str) -> NDArray[np.float64]:
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] != t.shape[0]:
        raise ValueError(
            f"{name} must have shape (..., K) with K = len(t) = {t.shape[0]}, got {x.shape}"
        )
    return x


def _out(x: Any) -> Result:
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x


def _trapezoid(t: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    # the trapezoid rule as one weighted sum, w = (dt_left + dt_right) / 2
    # (np.trapezoid makes three temporaries of y's size); summed row by row, so
    # a run's value does not depend on the batch it was computed in
    dt = np.diff(t)
    w = np.empty_like(t)
    w[0] = 0.5 * dt[0]
    w[-1] = 0.5 * dt[-1]
    w[1:-1] = 0.5 * (dt[:-1] + dt[1:])
    with np.errstate(invalid="ignore", over="ignore"):
        return (np.asarray(y, dtype=float) * w).sum(axis=-1)


def _window(t: NDArray[np.float64], t0: float, t1: float | None) -> NDArray[np.bool_]:
    mask = t >= t0
    if t1 is not None:
        mask &= t <= t1
    return mask


def _masked_max(x: NDArray[np.float64], mask: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Max over the masked part of the last axis; NaN if the window is empty or non-finite."""
    if not np.any(mask):
        return np.full(x.shape[:-1], np.nan)
    w = x[..., mask]
    with np.errstate(invalid="ignore"):
        m = np.max(w, axis=-1)
    return np.where(np.any(np.isnan(w), axis=-1), np.nan, m)


# ---------------------------------------------------------------------------
# eq. (28) integral terms
# ---------------------------------------------------------------------------
def itae(t: ArrayLike, e: ArrayLike) -> Result:
    """Integrated time-weighted absolute error, ITAE = int t |e(t)| dt, eq. (28).

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times, s. The weight is the absolute time ``t`` (the paper's
        integral runs from 0), so a record that starts later weighs its errors
        by their time since 0, not since its first sample.
    e : array_like, shape (..., K)
        Tracking error (unit of the channel: m or rad).

    Returns
    -------
    float or ndarray, shape (...)
        ITAE in (unit) s^2, trapezoid rule; NaN if ``e`` has a NaN sample.
    """
    t = _time(t)
    e = _signal(t, e, "e")
    with np.errstate(invalid="ignore"):  # 0 * inf at t = 0 gives NaN, as documented
        weighted = t * np.abs(e)
    return _out(_trapezoid(t, weighted))


def usqr(t: ArrayLike, u: ArrayLike) -> Result:
    """Control-signal energy, USQR = int u(t)^2 dt, eq. (28).

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times, s.
    u : array_like, shape (..., K)
        Control signal. Eq. (28) uses the feedback output u_NLPD; the caller
        chooses which signal to pass.

    Returns
    -------
    float or ndarray, shape (...)
        USQR in (unit of u)^2 s, trapezoid rule; NaN if ``u`` has a NaN sample.
    """
    t = _time(t)
    u = _signal(t, u, "u")
    with np.errstate(over="ignore"):
        sq = np.square(u)
    return _out(_trapezoid(t, sq))


def uabs(t: ArrayLike, u: ArrayLike) -> Result:
    """Integrated absolute control signal, UABS = int |u(t)| dt, eq. (28).

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times, s.
    u : array_like, shape (..., K)
        Control signal (see :func:`usqr`).

    Returns
    -------
    float or ndarray, shape (...)
        UABS in (unit of u) s, trapezoid rule; NaN if ``u`` has a NaN sample.
    """
    t = _time(t)
    u = _signal(t, u, "u")
    return _out(_trapezoid(t, np.abs(u)))


def opi_terms(t: ArrayLike, e: ArrayLike, u: ArrayLike) -> dict[str, Result]:
    """The three eq. (28) terms of one unit, as the mapping :func:`opi` expects.

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times, s.
    e : array_like, shape (..., K)
        Tracking error of the unit.
    u : array_like, shape (..., K)
        Its control signal (u_NLPD in eq. 28).

    Returns
    -------
    dict
        ``{"uabs": UABS, "usqr": USQR, "itae": ITAE}``, each of shape ``(...)``.
    """
    return {"uabs": uabs(t, u), "usqr": usqr(t, u), "itae": itae(t, e)}


# ---------------------------------------------------------------------------
# OPI, eq. (28)
# ---------------------------------------------------------------------------
def _default_unit() -> dict[str, float]:
    return dict(OPI_UNIT_WEIGHT)


def _default_terms() -> dict[str, dict[str, float]]:
    return {j: dict(OPI_TERM_WEIGHTS) for j in UNIT_CHANNELS}


@dataclass(frozen=True)
class OPIWeights:
    """Weights of the output performance index, eq. (28).

    The paper requires ``gamma_1j + gamma_2j + gamma_3j = 1`` for each unit j
    and ``sum_j gamma_hat_j = 1`` but gives no values. The defaults are the
    project's choice: every unit equally important (``gamma_hat_j = 0.25``),
    and within a unit the tracking error weighs most (``gamma_3j = 0.6`` on
    ITAE) with the two control-effort terms sharing the rest equally
    (``gamma_1j = 0.2`` on UABS, ``gamma_2j = 0.2`` on USQR). The weights only
    express relative importance when each term is normalised (see :func:`opi`).

    Parameters
    ----------
    unit : dict of str to float
        ``gamma_hat_j`` for each unit j (keys among ``z, phi, theta, psi``,
        and ``x, y``, the position loop's axes, which the defaults leave out).
    terms : dict of str to dict of str to float
        For each unit, ``{"uabs": gamma_1j, "usqr": gamma_2j, "itae": gamma_3j}``.

    Raises
    ------
    ConfigError
        If a weight is negative, not finite or not a number, if a group does
        not sum to 1 (within 1e-6), if a unit or term name is unknown, or if
        ``unit`` and ``terms`` do not name the same units. The message names
        the field, e.g. ``opi.phi.itae``.
    """

    unit: dict[str, float] = field(default_factory=_default_unit)
    terms: dict[str, dict[str, float]] = field(default_factory=_default_terms)

    def __post_init__(self) -> None:
        if not isinstance(self.unit, Mapping) or not self.unit:
            raise config_error("opi.unit", self.unit, f"a table of weights for {UNIT_CHANNELS}")
        for j, w in self.unit.items():
            if j not in SCORED_CHANNELS:
                raise config_error(f"opi.{j}", w, f"a unit among {list(SCORED_CHANNELS)}")
            validate.nonnegative(f"opi.{j}.weight", w)
        total = sum(self.unit.values())
        if abs(total - 1.0) > _SUM_TOL:
            raise config_error(
                "opi.weight", dict(self.unit), f"unit weights that sum to 1 (sum is {total:g})"
            )
        if not isinstance(self.terms, Mapping) or set(self.terms) != set(self.unit):
            raise config_error(
                "opi.terms", self.terms, f"term weights for exactly the units {sorted(self.unit)}"
            )
        for j, g in self.terms.items():
            if not isinstance(g, Mapping) or set(g) != set(OPI_TERMS):
                raise config_error(f"opi.{j}", g, f"a table with exactly the keys {OPI_TERMS}")
            for k, w in g.items():
                validate.nonnegative(f"opi.{j}.{k}", w)
            s = sum(g.values())
            if abs(s - 1.0) > _SUM_TOL:
                raise config_error(
                    f"opi.{j}", dict(g), f"uabs + usqr + itae weights that sum to 1 (sum is {s:g})"
                )

    def to_dict(self) -> dict[str, dict[str, float]]:
        """Plain mapping ``{unit: {"weight": .., "uabs": .., "usqr": .., "itae": ..}}``."""
        return {j: {"weight": self.unit[j], **self.terms[j]} for j in self.unit}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "opi") -> OPIWeights:
        """Build from ``{unit: {"weight": w, "uabs": g1, "usqr": g2, "itae": g3}}``.

        Parameters
        ----------
        data : mapping
            One table per unit, as written by :meth:`to_dict` or read from the
            ``[opi.<unit>]`` tables of a TOML file.
        where : str
            Key-path prefix used in error messages.

        Raises
        ------
        ConfigError
            As for the class, with field names under ``where``.
        """
        if not isinstance(data, Mapping) or not data:
            raise config_error(where, data, f"a table per unit among {list(SCORED_CHANNELS)}")
        unit: dict[str, float] = {}
        terms: dict[str, dict[str, float]] = {}
        for j, tab in data.items():
            if not isinstance(tab, Mapping):
                raise config_error(f"{where}.{j}", tab, "a table with weight, uabs, usqr, itae")
            for key in tab:
                if key not in ("weight", *OPI_TERMS):
                    raise config_error(
                        f"{where}.{j}.{key}", tab[key], f"a key among {['weight', *OPI_TERMS]}"
                    )
            if "weight" not in tab:
                raise config_error(f"{where}.{j}.weight", None, "the unit's weight gamma_hat_j")
            unit[j] = tab["weight"]
            terms[j] = {k: tab[k] for k in OPI_TERMS if k in tab}
        try:
            return cls(unit=unit, terms=terms)
        except ConfigError as exc:
            msg = str(exc)
            if where != "opi" and msg.startswith("opi"):
                msg = where + msg[3:]
            raise ConfigError(msg) from None

    @classmethod
    def from_toml(cls, path: str | Path) -> OPIWeights:
        """Read the ``[opi.<unit>]`` tables of a TOML file (or top-level unit tables).

        Parameters
        ----------
        path : str or Path
            The TOML file; see :meth:`from_dict` for the table layout.
        """
        data = read_toml(path, "weights")
        return cls.from_dict(data.get("opi", data))


def opi(
    terms: Mapping[str, Mapping[str, ArrayLike]],
    weights: OPIWeights | None = None,
    normalisers: Mapping[str, Mapping[str, float]] | None = None,
) -> Result:
    """Output performance index, eq. (28), with normalised terms.

    ``OPI = sum_j gamma_hat_j [gamma_1j UABS_j/N1j + gamma_2j USQR_j/N2j
    + gamma_3j ITAE_j/N3j]``, where ``N`` are the normalisers (e.g. the terms
    of a reference controller on the same scenario), so that each ratio is
    dimensionless and about 1 for a controller as good as the reference.

    Parameters
    ----------
    terms : mapping
        ``{unit: {"uabs": UABS, "usqr": USQR, "itae": ITAE}}`` (see
        :func:`opi_terms`); values are floats or arrays of a common batch
        shape ``(...)``. Units and terms with zero weight may be left out.
    weights : OPIWeights, optional
        Defaults to ``OPIWeights()`` (documented there).
    normalisers : mapping, optional
        Same layout as ``terms`` with positive finite floats. ``None`` means
        no normalisation (all 1), which makes the sum mix units (m, rad, N,
        rotor speed squared) and is only meaningful for a single term.

    Returns
    -------
    float or ndarray, shape (...)
        The OPI (dimensionless when normalised). A run whose weighted terms
        include a NaN or inf scores ``+inf``.

    Raises
    ------
    ConfigError
        If a needed term or normaliser is missing (field ``terms.<unit>.<term>``
        or ``normalisers.<unit>.<term>``) or a normaliser is not a positive
        finite number.
    """
    weights = OPIWeights() if weights is None else weights
    total: Any = 0.0
    for j, gj in weights.unit.items():
        if gj == 0.0:
            continue
        for k in OPI_TERMS:
            w = gj * weights.terms[j][k]
            if w == 0.0:
                continue
            try:
                value = np.asarray(terms[j][k], dtype=float)
            except (KeyError, TypeError):
                raise config_error(f"terms.{j}.{k}", None, "the term's value") from None
            n = 1.0
            if normalisers is not None:
                try:
                    n = normalisers[j][k]
                except (KeyError, TypeError):
                    raise config_error(f"normalisers.{j}.{k}", None, "a positive number") from None
                if (
                    isinstance(n, bool)
                    or not isinstance(n, int | float | np.floating | np.integer)
                    or not math.isfinite(n)
                    or n <= 0
                ):
                    raise config_error(f"normalisers.{j}.{k}", n, "a positive finite number")
            with np.errstate(invalid="ignore", over="ignore"):
                total = total + w * (value / float(n))
    total = np.asarray(total, dtype=float)
    return _out(np.where(np.isfinite(total), total, np.inf))


# ---------------------------------------------------------------------------
# step response metrics
# ---------------------------------------------------------------------------
class Step(NamedTuple):
    """A step of a piecewise-constant reference.

    Attributes
    ----------
    time : float
        Time of the first sample at the new value, s.
    before, after : float
        Reference value just before and from ``time`` on.
    """

    time: float
    before: float
    after: float


def reference_steps(t: ArrayLike, r: ArrayLike, atol: float = 1e-12) -> list[Step]:
    """Steps of a piecewise-constant sampled reference.

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times, s.
    r : array_like, shape (K,)
        Reference samples. A step is a change of more than ``atol`` between
        consecutive samples; a ramp would be reported as one step per sample.
        Changes to or from NaN are not steps.
    atol : float
        Absolute change that counts as a step (unit of ``r``).

    Returns
    -------
    list of Step
        In time order.
    """
    t = _time(t)
    r = _signal(t, r, "r")
    if r.ndim != 1:
        raise ValueError(f"r must be 1-D, got shape {r.shape}")
    with np.errstate(invalid="ignore"):
        idx = np.flatnonzero(np.abs(np.diff(r)) > atol) + 1
    return [Step(float(t[k]), float(r[k - 1]), float(r[k])) for k in idx]


def step_times(t: ArrayLike, r: ArrayLike, atol: float = 1e-12) -> NDArray[np.float64]:
    """Times of the steps of a piecewise-constant reference (see :func:`reference_steps`).

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times, s.
    r : array_like, shape (K,)
        Reference samples.
    atol : float
        Absolute change that counts as a step (unit of ``r``).

    Returns
    -------
    ndarray, shape (n_steps,)
        Time of the first sample at each new value, s.
    """
    return np.array([s.time for s in reference_steps(t, r, atol)], dtype=float)


def _step_window_end(
    t: NDArray[np.float64], r: ArrayLike | None, t_step: float, atol: float = 1e-12
) -> float | None:
    """End of the response window: the sample before the next step of ``r`` after ``t_step``."""
    if r is None:
        return None
    later = [s.time for s in reference_steps(t, r, atol) if s.time > t_step]
    if not later:
        return None
    k = int(np.searchsorted(t, later[0])) - 1
    return float(t[k])


def overshoot_pct(
    t: ArrayLike,
    y: ArrayLike,
    r: ArrayLike | None,
    t_step: float,
    r_before: float,
    r_after: float,
) -> Result:
    """Overshoot after a reference step, in percent of the step size.

    ``100 max(0, max_w s (y - r_after)) / |r_after - r_before|`` with
    ``s = sign(r_after - r_before)``, over the window ``w`` from ``t_step`` to
    the sample before the next step of ``r`` (or the end of the record).

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times, s.
    y : array_like, shape (..., K)
        Output.
    r : array_like, shape (K,), or None
        The reference, only used to end the window at its next step; ``None``
        means the window runs to the end of the record.
    t_step : float
        Time of the step, s.
    r_before, r_after : float
        Reference before and after the step (unit of ``y``).

    Returns
    -------
    float or ndarray, shape (...)
        Overshoot, % (0 when ``y`` never passes ``r_after``). NaN for a zero
        step, an empty window, or a window containing NaN.
    """
    t = _time(t)
    y = _signal(t, y, "y")
    size = float(r_after) - float(r_before)
    if size == 0.0 or not math.isfinite(size):
        return _out(np.full(y.shape[:-1], np.nan))
    mask = _window(t, t_step, _step_window_end(t, r, t_step))
    with np.errstate(invalid="ignore"):
        dev = np.sign(size) * (y - float(r_after))
    peak = _masked_max(dev, mask)
    with np.errstate(invalid="ignore"):
        return _out(100.0 * np.maximum(peak, 0.0) / abs(size))


def settling_time(
    t: ArrayLike,
    y: ArrayLike,
    t_step: float,
    r_after: float,
    r_before: float,
    band: float = SETTLING_BAND,
    t_end: float | None = None,
) -> Result:
    """Settling time after a reference step: last entry into the band ``band |step|``.

    The response has settled at the first time after which
    ``|y - r_after| <= band |r_after - r_before|`` holds for every remaining
    sample of the window ``[t_step, t_end]``. The entry time is interpolated
    linearly between the last sample outside the band and the next one.

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times, s.
    y : array_like, shape (..., K)
        Output.
    t_step : float
        Time of the step, s.
    r_after, r_before : float
        Reference after and before the step (unit of ``y``).
    band : float
        Half-width of the band as a fraction of the step size (0.02: the 2 %
        settling time).
    t_end : float, optional
        End of the window (e.g. the time before the next step), s; default the
        end of the record.

    Returns
    -------
    float or ndarray, shape (...)
        Settling time measured from ``t_step``, s; 0 if the output is in the
        band throughout. ``+inf`` if the last sample of the window is outside
        the band (never settled within the record). ``NaN`` if the window
        contains a non-finite sample, is empty, or the step size is 0.
    """
    t = _time(t)
    y = _signal(t, y, "y")
    if not (band > 0 and math.isfinite(band)):
        raise ValueError(f"band must be a positive fraction, got {band!r}")
    size = abs(float(r_after) - float(r_before))
    batch = y.shape[:-1]
    mask = _window(t, t_step, t_end)
    if size == 0.0 or not math.isfinite(size) or not np.any(mask):
        return _out(np.full(batch, np.nan))
    tw = t[mask]
    with np.errstate(invalid="ignore"):
        excess = np.abs(y[..., mask] - float(r_after)) - band * size  # > 0: outside the band
    kw = tw.shape[0]
    outside = excess > 0.0
    any_out = np.any(outside, axis=-1)
    last_out = kw - 1 - np.argmax(outside[..., ::-1], axis=-1)  # valid where any_out
    nxt = np.minimum(last_out + 1, kw - 1)
    e0 = np.take_along_axis(excess, last_out[..., None], axis=-1)[..., 0]
    e1 = np.take_along_axis(excess, nxt[..., None], axis=-1)[..., 0]
    t0 = tw[last_out]
    t1 = tw[nxt]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(e0 - e1 > 0.0, e0 / (e0 - e1), 1.0)
    t_in = t0 + np.clip(frac, 0.0, 1.0) * (t1 - t0)
    ts = np.where(any_out, t_in - tw[0], 0.0) + (tw[0] - float(t_step))
    ts = np.where(any_out & (last_out == kw - 1), np.inf, ts)
    ts = np.where(np.any(~np.isfinite(excess), axis=-1), np.nan, ts)
    return _out(ts)


def peak_error_after(
    t: ArrayLike, e: ArrayLike, t_event: float, t_end: float | None = None
) -> Result:
    """Largest absolute error in the window ``[t_event, t_end]``.

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times, s.
    e : array_like, shape (..., K)
        Error signal.
    t_event : float
        Start of the window (e.g. the time a disturbance begins), s.
    t_end : float, optional
        End of the window, s; default the end of the record.

    Returns
    -------
    float or ndarray, shape (...)
        ``max |e|`` over the window (unit of ``e``); NaN for an empty window or
        one containing NaN.
    """
    t = _time(t)
    e = _signal(t, e, "e")
    return _out(_masked_max(np.abs(e), _window(t, t_event, t_end)))


def peak_error_pct(
    t: ArrayLike,
    e: ArrayLike,
    t_event: float,
    setpoint: float,
    t_end: float | None = None,
) -> Result:
    """Peak absolute error after an event in percent of ``|setpoint|``.

    Parameters
    ----------
    t, e, t_event, t_end
        As for :func:`peak_error_after`.
    setpoint : float
        Reference the error is relative to (unit of ``e``); 0 gives NaN.

    Returns
    -------
    float or ndarray, shape (...)
        ``100 peak_error_after(...) / |setpoint|``, %.
    """
    peak = np.asarray(peak_error_after(t, e, t_event, t_end))
    s = abs(float(setpoint))
    if s == 0.0 or not math.isfinite(s):
        return _out(np.full(peak.shape, np.nan))
    return _out(100.0 * peak / s)


def max_coupling(
    t: ArrayLike,
    y: ArrayLike,
    r_held: ArrayLike,
    windows: Sequence[tuple[float, float | None]],
) -> Result:
    """Largest deviation of a held channel from its reference inside given windows.

    Used for the decoupling case: ``windows`` are the intervals after the
    other channels' reference steps.

    Parameters
    ----------
    t : array_like, shape (K,)
        Sample times, s.
    y : array_like, shape (..., K)
        Output of the held channel.
    r_held : float or array_like broadcastable to ``y``
        Its reference (constant, or a sampled signal of shape (K,)).
    windows : sequence of (t_start, t_end)
        Intervals, s; ``t_end = None`` means to the end of the record.

    Returns
    -------
    float or ndarray, shape (...)
        ``max |y - r_held|`` over the union of the windows (unit of ``y``);
        NaN if the union is empty or contains NaN.
    """
    t = _time(t)
    y = _signal(t, y, "y")
    if len(windows) == 0:
        raise ValueError("windows must name at least one (t_start, t_end) interval")
    mask = np.zeros(t.shape, dtype=bool)
    for t0, t1 in windows:
        mask |= _window(t, t0, t1)
    with np.errstate(invalid="ignore"):
        dev = np.abs(y - np.asarray(r_held, dtype=float))
    return _out(_masked_max(dev, mask))
