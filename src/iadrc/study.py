"""The study: every scenario with every controller and preset, its metrics and the paper's claims.

Pipeline
--------
1. :func:`run_study` simulates every (preset, scenario, controller kind) job.
   Jobs that share the compiled step (with or without the x-y position loop),
   the duration, ``T``, ``h`` and the bounds run in ONE batched
   :func:`iadrc.sim.simulate` call (the controller kind and its gains are in
   each run's parameter row): with the packaged scenarios, one call for the
   four scenarios without the position loop and one for ``trajectory``. The
   batch is split back with :meth:`iadrc.sim.SimResult.take`; every run is
   independent, so the pieces equal separate runs.
2. :func:`metric_rows` turns the results into JSON-safe rows, one per preset,
   scenario, case, controller and scored channel (see :data:`ROW_KEYS`).
3. :func:`evaluate_claims` checks the paper's claims against the rows, with
   the thresholds of :data:`CLAIM_LIMITS`.

Metric choices
--------------
* Error ``e = r - y`` in SI units (m; rad) against the reference the
  controller used (:func:`reference`: the position loop's attitude commands in
  the trajectory case); ``z`` is the altitude, positive up.
* Control signal of USQR and UABS (eq. 28): the applied wrench channel of the
  unit (:func:`effort`): ``f_t - m g`` in N with the scenario's nominal mass
  for ``z``, the torques in N m for ``phi, theta, psi``, so the three
  controller kinds are scored in the same physical units. ``x`` and ``y``
  have no wrench channel: their USQR and UABS are null.
* OPI, eq. (28), per case and controller with the default
  :class:`iadrc.metrics.OPIWeights`: each term divided by the LPID's term on
  the same case (:func:`opi_normalisers`). The value is repeated on every
  channel row of the case.
* Reference steps come from the scenario (:meth:`iadrc.scenarios.Case.steps`,
  a setpoint away from the initial value is a step at 0; none for the
  attitude references the position loop derives). The overshoot and 2 %
  settling windows of a step end at the next step (of any scored channel, so
  that the response to another channel's step counts as coupling, not as
  overshoot) or the next event of the case (disturbance start, parameter
  change), whichever comes first; the row shows the worst step.
* Peak error from the first event to the end of the run, in m or degrees, and
  in % of the reference at that event; ``events`` gives it per event (window
  up to the next event).
* Max coupling (m or degrees), for a held channel (no reference step of its
  own after t = 0; null for a stepped channel): largest ``|y - r|`` after each
  step of another scored channel (except one at the instant of the channel's
  own setpoint step at 0), up to the next event or the end of the run.
* Stopped runs: integrals, peaks, coupling and the OPI are null; the status
  says when and why (``"tilt_limit at 3.42 s"``).

Every number in a row is a Python ``float`` or ``None`` (not applicable, never
settled, or not finite), so the rows are valid JSON.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from .control import build_controller, pack_params
from .errors import config_error
from .metrics import (
    OPI_TERMS,
    OPI_UNITS,
    OPIWeights,
    Step,
    itae,
    max_coupling,
    opi,
    opi_terms,
    overshoot_pct,
    peak_error_after,
    peak_error_pct,
    settling_time,
    uabs,
    usqr,
)
from .model import derivatives
from .params import QuadrotorParams
from .presets import Preset, as_preset
from .scenarios import ANGLE_CHANNELS, Case, Scenario, channel_unit, load_scenario
from .sim import REF_NAMES, SimResult, simulate

__all__ = [
    "KINDS",
    "ROW_KEYS",
    "STEP_KEYS",
    "EVENT_KEYS",
    "CLAIM_LIMITS",
    "PAPER_SCENARIOS",
    "SETTLING_BAND",
    "Claim",
    "Study",
    "run_study",
    "metric_rows",
    "case_rows",
    "case_terms",
    "opi_normalisers",
    "evaluate_claims",
    "output",
    "reference",
    "effort",
    "total_disturbance",
    "to_display",
]

#: Controller kinds of the study, in report order.
KINDS: tuple[str, ...] = ("iadrc", "lpid", "nlpid")
#: The PID baselines (every kind but the IADRC).
_PIDS: tuple[str, ...] = ("lpid", "nlpid")
#: The paper's study cases (section 6): the scenarios the claims are checked on.
PAPER_SCENARIOS: tuple[str, ...] = ("tracking", "disturbance", "mass", "decoupling")
#: Kind whose eq. (28) terms normalise the OPI.
_OPI_REFERENCE = "lpid"
#: Half-width of the settling band as a fraction of the step (the 2 % settling time).
SETTLING_BAND = 0.02

#: Keys of every metric row, in the column order of ``metrics.csv`` (``steps`` and
#: ``events`` are nested lists, left out of the CSV).
ROW_KEYS: tuple[str, ...] = (
    "preset",          # preset name
    "scenario",        # scenario name
    "case",            # case name
    "controller",      # controller kind
    "channel",         # x, y, z, phi, theta, psi
    "unit",            # display unit of the channel: "m" or "deg"
    "status",          # "ok" or e.g. "tilt_limit at 3.42 s"
    "stop_time",       # s: when the run stopped (the duration for an ok run)
    "itae",            # int t |r - y| dt, m s^2 or rad s^2
    "usqr",            # int u^2 dt, N^2 s or (N m)^2 s; None for x, y
    "uabs",            # int |u| dt, N s or N m s; None for x, y
    "opi",             # eq. (28), LPID-normalised, of the case and controller
    "n_steps",         # number of reference steps of the channel
    "overshoot_pct",   # worst overshoot over the steps, %
    "settling_s",      # worst 2 % settling time over the steps, s (None: never settled)
    "settled",         # every step settled within its window (None without steps)
    "peak_error",      # max |e| from the first event on, m or deg
    "peak_error_pct",  # the same in % of |r| at the first event
    "max_coupling",    # held channel: max |y - r| after other channels' steps, m or deg
    "n_saturated",     # control steps with a rotor at its bound (whole run)
    "steps",           # list of dicts with STEP_KEYS
    "events",          # list of dicts with EVENT_KEYS
)
#: Keys of each entry of a row's ``steps`` (values in display units: m or deg).
STEP_KEYS: tuple[str, ...] = ("time", "before", "after", "window_end", "overshoot_pct",
                              "settling_s", "settled")
#: Keys of each entry of a row's ``events``.
EVENT_KEYS: tuple[str, ...] = ("time", "window_end", "setpoint", "peak_error", "peak_error_pct")

#: Thresholds that turn the paper's claims into checks (the project's choice).
CLAIM_LIMITS: Mapping[str, float] = MappingProxyType({
    "tracking_settling_s": 3.0,      # IADRC 2 % settling time of every eq. (29) step, s
    "tracking_overshoot_pct": 5.0,   # IADRC overshoot of every eq. (29) step, %
    "disturbance_pid_pct": 200.0,    # PID peaks under the torques exceed this, % of 10 deg
    "disturbance_iadrc_pct": 25.0,   # IADRC peaks under the torques stay below this, %
    "mass_error_pct": 2.0,           # IADRC altitude error after +100 % mass, % of setpoint
    "decoupling_deg": 1.0,           # IADRC coupling in the decoupling case, deg
})

#: Index of each channel in the state vector (NED x, y, z; Euler angles).
_STATE_INDEX = {"x": 0, "y": 1, "z": 2, "phi": 6, "theta": 7, "psi": 8}
#: Index of each unit in the applied wrench ``[f_t, tau_x, tau_y, tau_z]``.
_WRENCH_INDEX = {"z": 0, "phi": 1, "theta": 2, "psi": 3}
# reference changes smaller than this are not steps (SI units)
_STEP_ATOL = 1e-12
# same tolerance as iadrc.scenarios / iadrc.events for "at the instant k T"
_TIME_TOL = 5e-7


# ---------------------------------------------------------------------------
# signal helpers
# ---------------------------------------------------------------------------
def _channel(ch: str) -> str:
    if ch not in _STATE_INDEX:
        raise KeyError(f"unknown channel {ch!r}; expected one of {list(REF_NAMES)}")
    return ch


def output(res: SimResult, ch: str) -> np.ndarray:
    """Measured output of one channel in SI units.

    Parameters
    ----------
    res : SimResult
        A (batched) simulation result.
    ch : {"x", "y", "z", "phi", "theta", "psi"}
        Channel: ``x``, ``y`` in m (NED), ``z`` the altitude in m (positive
        up, ``-z_NED``), the Euler angles in rad.

    Returns
    -------
    numpy.ndarray, shape (n, K + 1)
        NaN after a run stopped.
    """
    y = res.states[:, :, _STATE_INDEX[_channel(ch)]]
    return -y if ch == "z" else y


def reference(res: SimResult, ch: str) -> np.ndarray:
    """Reference of one channel as the controller used it, in SI units.

    Parameters
    ----------
    res : SimResult
    ch : {"x", "y", "z", "phi", "theta", "psi"}
        ``z`` is the altitude (m, positive up). With the position loop, ``phi``
        and ``theta`` are the attitude commands it derived.

    Returns
    -------
    numpy.ndarray, shape (n, K + 1)
        m or rad; NaN after a run stopped.
    """
    return res.refs[:, :, REF_NAMES.index(_channel(ch))]


def effort(res: SimResult, ch: str, hover: float | None = None) -> np.ndarray:
    """Applied wrench channel of one unit: the control signal of USQR and UABS.

    Parameters
    ----------
    res : SimResult
    ch : {"z", "phi", "theta", "psi"}
        ``z`` gives the thrust deviation ``f_t - m g`` in N, the angles the
        torques ``tau_x``, ``tau_y``, ``tau_z`` in N m (after rotor limits).
    hover : float, optional
        Nominal hover thrust ``m g`` subtracted for ``z``, N; pass the
        scenario's ``plant.hover_thrust`` (Table A's by default).

    Returns
    -------
    numpy.ndarray, shape (n, K + 1)
        NaN after a run stopped.

    Raises
    ------
    KeyError
        For ``x`` or ``y`` (no wrench channel of their own) or an unknown channel.
    """
    if _channel(ch) not in _WRENCH_INDEX:
        raise KeyError(f"channel {ch!r} has no applied wrench channel; use z, phi, theta or psi")
    u = res.commands[:, :, _WRENCH_INDEX[ch]]
    if ch == "z":
        return u - (QuadrotorParams().hover_thrust if hover is None else float(hover))
    return u


def total_disturbance(
    res: SimResult, run: int, ch: str, b0: float, u_ff: float = 0.0
) -> np.ndarray:
    """True total disturbance of one IADRC unit, in the units of ``y''``.

    ``f(k) = (y'(k+1) - y'(k)) / T - b0 (U(k) - U_ff)`` with ``y'`` from the
    kinematic rows of eq. (2) (:func:`iadrc.model.derivatives`: position and
    Euler-angle rates, which depend on the state only) and ``U`` the unit's
    output signal ``"<ch>.U"``. This is what the LESO's ``z3`` estimates.

    Parameters
    ----------
    res : SimResult
        A result with the unit signals (any controller kind records ``"<ch>.U"``).
    run : int
        Run index.
    ch : {"z", "phi", "theta", "psi"}
        Unit; ``y`` is the altitude (m, up) for ``z``, the angle (rad) otherwise.
    b0 : float
        The unit's observer input gain (Table 1), y'' per unit of U.
    u_ff : float
        Feed-forward included in ``U`` that the observer does not see: the
        hover thrust ``m g`` (N) for ``z`` with ``hover_feedforward``, else 0.

    Returns
    -------
    numpy.ndarray, shape (n_valid,)
        m/s^2 or rad/s^2 at the valid instants of the run; the last entry is
        NaN (the period after it was not simulated).
    """
    if _channel(ch) not in _WRENCH_INDEX:
        raise KeyError(f"channel {ch!r} is not an IADRC unit; use z, phi, theta or psi")
    sl = res.valid(run)
    x = res.states[run, sl]
    n = x.shape[0]
    out = np.full(n, np.nan)
    if n < 2:
        return out
    T = float(res.meta.get("T", res.t[1] - res.t[0]))
    dx = derivatives(x, np.zeros(4), QuadrotorParams())
    idx = _STATE_INDEX[ch]
    yd = -dx[:, idx] if ch == "z" else dx[:, idx]
    U = res.signal(f"{ch}.U")[run, sl]
    out[:-1] = (yd[1:] - yd[:-1]) / T - float(b0) * (U[:-1] - float(u_ff))
    return out


def to_display(ch: str, values: Any) -> Any:
    """SI values of a channel in display units: degrees for the angles, unchanged otherwise.

    Parameters
    ----------
    ch : str
        Channel name.
    values : float, array_like or None
        Values in m or rad.

    Returns
    -------
    float, numpy.ndarray or None
        A float for a scalar, an array for an array, None for None.
    """
    if values is None:
        return None
    if ch not in ANGLE_CHANNELS:
        return values
    if np.ndim(values) == 0:
        return math.degrees(float(values))
    return np.degrees(values)


# ---------------------------------------------------------------------------
# running the study
# ---------------------------------------------------------------------------
@dataclass
class Study:
    """Results of every (preset, scenario, controller kind) job.

    Parameters
    ----------
    scenarios : dict of str to Scenario
        By name, in run order.
    presets : dict of str to Preset
        By name, in run order.
    kinds : tuple of str
        Controller kinds.
    results : dict
        ``(preset name, scenario name, kind)`` to a :class:`~iadrc.sim.SimResult`
        with one run per case of the scenario (run i = case i).
    wall_s : dict of str to float
        Wall time per simulate batch, s.
    """

    scenarios: dict[str, Scenario]
    presets: dict[str, Preset]
    kinds: tuple[str, ...]
    results: dict[tuple[str, str, str], SimResult]
    wall_s: dict[str, float] = field(default_factory=dict)

    def result(self, preset: str, scenario: str, kind: str) -> SimResult:
        """The result of one job (one run per case of the scenario).

        Raises
        ------
        KeyError
            If the job was not run (the message lists what was).
        """
        try:
            return self.results[(preset, scenario, kind)]
        except KeyError:
            raise KeyError(
                f"no result for preset {preset!r}, scenario {scenario!r}, controller {kind!r}; "
                f"run: presets {list(self.presets)}, scenarios {list(self.scenarios)}, "
                f"controllers {list(self.kinds)}"
            ) from None

    @property
    def ok(self) -> bool:
        """True when every run of every job finished with status ``ok``."""
        return all(bool(r.ok.all()) for r in self.results.values())


def _distinct(kind: str, names: list[str]) -> None:
    if len(set(names)) != len(names):
        raise config_error(kind, names, f"{kind}s with distinct names")


def run_study(
    scenarios: Iterable[str | Path | Scenario],
    presets: Iterable[str | Path | Preset],
    kinds: Sequence[str] = KINDS,
    progress: Callable[[str], None] | None = None,
) -> Study:
    """Simulate every scenario with every controller kind and preset.

    Parameters
    ----------
    scenarios : iterable
        Scenario names, ``.toml`` paths or :class:`~iadrc.scenarios.Scenario` objects.
    presets : iterable
        Preset names, ``.toml`` paths or :class:`~iadrc.presets.Preset` objects.
    kinds : sequence of str
        Controller kinds among :data:`KINDS`.
    progress : callable, optional
        Receives one line of text per simulate batch.

    Returns
    -------
    Study
        Each controller uses the scenario's nominal plant as its model (it is
        not told of scheduled changes); runs are bounded by the scenario's bounds.

    Raises
    ------
    ConfigError
        Unknown kind, scenario or preset, duplicate names, or a preset without
        the section a kind (or the position loop) needs.
    """
    say = progress or (lambda s: None)
    scs = [load_scenario(s) for s in scenarios]
    pres = [as_preset(p) for p in presets]
    kinds = tuple(kinds)
    for k in kinds:
        if k not in KINDS:
            raise config_error("controller", k, f"a controller kind among {list(KINDS)}")
    _distinct("scenario", [s.name for s in scs])
    _distinct("preset", [p.name for p in pres])
    _distinct("controller", list(kinds))

    # group the jobs that can share one simulate call
    groups: dict[tuple, list[tuple[Preset, Scenario, str]]] = {}
    for sc in scs:
        key = (sc.position_loop, sc.duration, sc.T, sc.h, sc.bounds)
        for p in pres:
            for k in kinds:
                groups.setdefault(key, []).append((p, sc, k))

    results: dict[tuple[str, str, str], SimResult] = {}
    wall: dict[str, float] = {}
    for gi, ((pos, duration, T, h, bounds), jobs) in enumerate(groups.items()):
        t0 = time.perf_counter()
        rows, x0, plants, scheds, refs, spans = [], [], [], [], [], []
        start = 0
        for p, sc, k in jobs:
            row = pack_params(k, p, T=sc.T, plant=sc.plant, position_loop=sc.position_loop)
            rows.append(np.repeat(row[None, :], sc.n_cases, axis=0))
            x0.append(sc.initial_states())
            refs.append(sc.references())
            plants += [sc.plant] * sc.n_cases
            scheds += sc.schedules()
            spans.append((start, start + sc.n_cases))
            start += sc.n_cases
        p0, _, k0 = jobs[0]
        ctrl = build_controller(k0, p0, T=T, plant=jobs[0][1].plant, position_loop=pos)
        names = sorted({sc.name for _, sc, _ in jobs})
        batch = simulate(
            replace(ctrl, params=np.concatenate(rows)),
            duration=duration, T=T, h=h,
            x0=np.concatenate(x0),
            params=plants,
            schedule=scheds,
            references=np.concatenate(refs),
            bounds=bounds,
            record=True,
            meta={"purpose": "study", "batch": gi},
        )
        for (p, sc, k), (a, b) in zip(jobs, spans, strict=True):
            results[(p.name, sc.name, k)] = batch.take(slice(a, b), meta={
                "scenario": sc.name,
                "cases": ",".join(sc.case_names),
                "preset": p.name,
                "preset_source": p.source,
                "controller_kind": k,
                "controller": f"{k}:{p.name}",
                "position_loop": bool(sc.position_loop),
            })
        dt = time.perf_counter() - t0
        label = "position loop" if pos else "attitude and altitude"
        wall[f"batch{gi}"] = dt
        stopped = int((~batch.ok).sum())
        say(f"simulate: {batch.n_runs} runs ({label}: {', '.join(names)}; "
            f"{len(pres)} presets x {len(kinds)} controllers) in one batch, {dt:.1f} s"
            + (f"; {stopped} stopped early" if stopped else ""))
    # report order: presets, scenarios, kinds as given
    ordered = {(p.name, sc.name, k): results[(p.name, sc.name, k)]
               for p in pres for sc in scs for k in kinds}
    return Study({s.name: s for s in scs}, {p.name: p for p in pres}, kinds, ordered, wall)


# ---------------------------------------------------------------------------
# metrics
# ---------------------------------------------------------------------------
def _num(v: Any) -> float | None:
    """A JSON-safe number: float, or None for None / NaN / inf."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _sample_before(t: np.ndarray, t_next: float | None) -> float | None:
    """The last sample strictly before ``t_next`` (None: the end of the record)."""
    if t_next is None:
        return None
    k = int(np.searchsorted(t, t_next - _TIME_TOL))
    return float(t[max(k - 1, 0)])


def _next_after(times: Iterable[float], t0: float) -> float | None:
    later = [x for x in times if x > t0 + _TIME_TOL]
    return min(later) if later else None


def _value_at(t: np.ndarray, r: np.ndarray, t0: float) -> float:
    """Value of the sampled signal ``r`` at the first instant at or after ``t0``."""
    k = min(int(np.searchsorted(t, t0 - _TIME_TOL)), t.shape[0] - 1)
    return float(r[k])


def _step_metrics(
    t: np.ndarray, y: np.ndarray, step: Step, t_end: float | None, ch: str
) -> dict[str, Any]:
    """Overshoot and 2 % settling of one step in the window ``[step.time, t_end]``."""
    # the record up to the end of the window (overshoot_pct then ends it there)
    keep = t.shape[0] if t_end is None else int(np.searchsorted(t, t_end + _TIME_TOL))
    os_pct = ts = None
    if keep >= 2 and t[keep - 1] >= step.time:
        tw, yw = t[:keep], y[:keep]
        os_pct = _num(overshoot_pct(tw, yw, None, step.time, step.before, step.after))
        # +inf (never settled within the window) and NaN (stopped) both become None
        ts = _num(settling_time(tw, yw, step.time, step.after, step.before, band=SETTLING_BAND))
    return {
        "time": float(step.time),
        "before": float(to_display(ch, step.before)),
        "after": float(to_display(ch, step.after)),
        "window_end": t_end,
        "overshoot_pct": os_pct,
        "settling_s": ts,
        "settled": ts is not None,
    }


def case_terms(
    scenario: Scenario, res: SimResult, run: int
) -> dict[str, dict[str, float | None]]:
    """The eq. (28) terms of every unit of one run.

    Parameters
    ----------
    scenario : Scenario
        The scenario of the run (its nominal mass gives ``f_t - m g``).
    res : SimResult
    run : int
        Run index (= case index).

    Returns
    -------
    dict
        ``{unit: {"uabs": .., "usqr": .., "itae": ..}}`` for ``z, phi, theta,
        psi`` (SI units, see :func:`effort`); None for a stopped run or a
        non-finite value.
    """
    t = res.t
    hover = scenario.plant.hover_thrust
    ok = bool(res.status[run] == 0)
    out: dict[str, dict[str, float | None]] = {}
    for u in OPI_UNITS:
        if not ok:
            out[u] = dict.fromkeys(OPI_TERMS)
            continue
        e = reference(res, u)[run] - output(res, u)[run]
        terms = opi_terms(t, e, effort(res, u, hover)[run])
        out[u] = {k: _num(terms[k]) for k in OPI_TERMS}
    return out


def opi_normalisers(
    terms: Mapping[str, Mapping[str, Mapping[str, float | None]]],
    reference_kind: str = _OPI_REFERENCE,
) -> dict[str, dict[str, float]] | None:
    """Normalisers of the eq. (28) terms of one case.

    Each term is normalised by the reference controller's (the LPID's) term
    on the same case. Where that term is zero or missing (the unit is not
    excited, or the LPID run stopped), the largest finite term of the
    controllers is used instead, or 1 if they are all zero.

    Parameters
    ----------
    terms : mapping
        ``{kind: {unit: {term: value or None}}}`` (:func:`case_terms` per kind).
    reference_kind : str
        Kind whose terms normalise (default ``"lpid"``).

    Returns
    -------
    dict or None
        ``{unit: {term: positive float}}``; None when the reference kind or a
        second controller is missing (no comparison to normalise).
    """
    if reference_kind not in terms or len(terms) < 2:
        return None
    out: dict[str, dict[str, float]] = {}
    for u in OPI_UNITS:
        out[u] = {}
        for k in OPI_TERMS:
            ref = terms[reference_kind].get(u, {}).get(k)
            if ref is not None and math.isfinite(ref) and ref > 0.0:
                out[u][k] = float(ref)
                continue
            vals = [v for kt in terms.values()
                    if (v := kt.get(u, {}).get(k)) is not None and math.isfinite(v) and v > 0.0]
            out[u][k] = max(vals) if vals else 1.0
    return out


def _case_opi(
    terms: Mapping[str, Mapping[str, Mapping[str, float | None]]]
) -> dict[str, float | None]:
    """OPI (eq. 28, default weights, LPID-normalised) of each kind on one case."""
    norm = opi_normalisers(terms)
    if norm is None:
        return dict.fromkeys(terms)
    weights = OPIWeights()
    out: dict[str, float | None] = {}
    for kind, kt in terms.items():
        if any(kt[u][k] is None for u in OPI_UNITS for k in OPI_TERMS):
            out[kind] = None
            continue
        out[kind] = _num(opi(kt, weights, norm))
    return out


def case_rows(
    scenario: Scenario,
    res: SimResult,
    run: int,
    *,
    preset: str,
    controller: str,
    opi_value: float | None = None,
) -> list[dict[str, Any]]:
    """Metric rows of one run: one per scored channel of the scenario.

    Parameters
    ----------
    scenario : Scenario
        The scenario; ``run`` is the index of the case.
    res : SimResult
        The result of one controller on the scenario (one run per case).
    run : int
        Case index.
    preset, controller : str
        Labels copied into the rows.
    opi_value : float, optional
        The case's OPI for this controller (see :func:`metric_rows`).

    Returns
    -------
    list of dict
        Rows with the keys :data:`ROW_KEYS` (see the module docstring).
    """
    case: Case = scenario.cases[run]
    t = res.t
    ok = bool(res.status[run] == 0)
    status = res.status_name(run)
    hover = scenario.plant.hover_thrust
    events = case.event_times()
    scored = scenario.channels
    derived = ("phi", "theta") if scenario.position_loop else ()
    steps = {ch: ([] if ch in derived else case.steps(ch, t)) for ch in scored}
    any_step = sorted({s.time for st in steps.values() for s in st})
    rows = []
    for ch in scored:
        y = output(res, ch)[run]
        r = reference(res, ch)[run]
        e = r - y
        row: dict[str, Any] = dict.fromkeys(ROW_KEYS)
        row.update(preset=preset, scenario=scenario.name, case=case.name, controller=controller,
                   channel=ch, unit=channel_unit(ch), status=status,
                   stop_time=float(res.stop_time[run]), opi=opi_value if ok else None,
                   n_saturated=int(res.n_saturated[run]))
        # eq. (28) integrals (null for a stopped run)
        if ok:
            row["itae"] = _num(itae(t, e))
            if ch in _WRENCH_INDEX:
                u = effort(res, ch, hover)[run]
                row["usqr"] = _num(usqr(t, u))
                row["uabs"] = _num(uabs(t, u))
        # reference steps: windows end at the next step (of any scored channel)
        # or the next event, whichever comes first
        own = [s.time for s in steps[ch]]
        step_rows = []
        for s in steps[ch]:
            nxt = [x for x in (_next_after(any_step, s.time), _next_after(events, s.time))
                   if x is not None]
            t_end = _sample_before(t, min(nxt)) if nxt else None
            step_rows.append(_step_metrics(t, y, s, t_end, ch))
        row["steps"] = step_rows
        row["n_steps"] = len(step_rows)
        if step_rows:
            os_v = [s["overshoot_pct"] for s in step_rows]
            ts_v = [s["settling_s"] for s in step_rows]
            row["overshoot_pct"] = max(os_v) if ok and None not in os_v else None
            row["settled"] = ok and None not in ts_v
            row["settling_s"] = max(ts_v) if row["settled"] else None
        # peak error after the events
        ev_rows = []
        for i, te in enumerate(events):
            t_next = events[i + 1] if i + 1 < len(events) else None
            t_end = _sample_before(t, t_next)
            sp = _value_at(t, case.reference(ch, t), te)
            pk = _num(peak_error_after(t, e, te, t_end)) if ok else None
            pct = _num(peak_error_pct(t, e, te, sp, t_end)) if ok else None
            ev_rows.append({"time": float(te), "window_end": t_end,
                            "setpoint": float(to_display(ch, sp)),
                            "peak_error": to_display(ch, pk), "peak_error_pct": pct})
        row["events"] = ev_rows
        if events and ok:
            te = events[0]
            sp = _value_at(t, case.reference(ch, t), te)
            row["peak_error"] = to_display(ch, _num(peak_error_after(t, e, te)))
            row["peak_error_pct"] = _num(peak_error_pct(t, e, te, sp))
        # coupling: a held channel (no step of its own after t = 0) after the
        # other channels' steps (not those at the instant of its own setpoint step)
        windows = []
        for other in scored:
            if other == ch or any(x > _TIME_TOL for x in own):
                continue
            for s in steps[other]:
                if any(abs(s.time - x) <= _TIME_TOL for x in own):
                    continue
                nxt = [x for x in (_next_after(own, s.time), _next_after(events, s.time))
                       if x is not None]
                windows.append((s.time, _sample_before(t, min(nxt)) if nxt else None))
        if windows and ok:
            row["max_coupling"] = to_display(ch, _num(max_coupling(t, y, r, windows)))
        rows.append(row)
    return rows


def metric_rows(study: Study) -> list[dict[str, Any]]:
    """JSON-safe metric rows of a study.

    One row per preset, scenario, case, controller and scored channel, in
    that nesting order. The OPI (eq. 28, default weights) of each case and
    controller is normalised by the LPID's terms on the same case (see
    :func:`opi_normalisers`) and repeated on every channel row; it is None
    when the study has no LPID or no other controller, or the run stopped.

    Parameters
    ----------
    study : Study

    Returns
    -------
    list of dict
        Keys :data:`ROW_KEYS`.
    """
    rows: list[dict[str, Any]] = []
    for p in study.presets:
        for sname, sc in study.scenarios.items():
            res = {k: study.results[(p, sname, k)] for k in study.kinds
                   if (p, sname, k) in study.results}
            for i in range(sc.n_cases):
                opis = _case_opi({k: case_terms(sc, r, i) for k, r in res.items()})
                for k, r in res.items():
                    rows.extend(case_rows(sc, r, i, preset=p, controller=k, opi_value=opis[k]))
    return rows


# ---------------------------------------------------------------------------
# claims
# ---------------------------------------------------------------------------
@dataclass
class Claim:
    """One of the paper's claims, checked against the measurements.

    Attributes
    ----------
    id : str
        Short identifier (``"tracking"``, ``"itae"``, ``"disturbance_pid"``,
        ``"disturbance_iadrc"``, ``"mass_error"``, ``"mass_pid"``,
        ``"decoupling"``, ``"opi"``).
    claim : str
        The claim as checked (thresholds of :data:`CLAIM_LIMITS` included).
    source : str
        Where the paper makes it.
    preset : str
        Preset of the measurements.
    measured : str
        What was measured.
    held : bool or None
        True or False, None when not checked (scenario or controllers not run).
    """

    id: str
    claim: str
    source: str
    preset: str
    measured: str
    held: bool | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe mapping of the fields."""
        return asdict(self)


def _fmt(v: float | None, unit: str = "") -> str:
    return "n/a" if v is None else f"{v:.3g}{unit}"


class _Rows:
    """Rows of one preset indexed for the claim checks."""

    def __init__(self, rows: Iterable[Mapping[str, Any]], preset: str) -> None:
        self.rows = [r for r in rows if r.get("preset") == preset]

    def of(self, scenario: str, **kw: Any) -> list[Mapping[str, Any]]:
        return [r for r in self.rows if r.get("scenario") == scenario
                and all(r.get(k) == v for k, v in kw.items())]

    def kinds(self, scenario: str) -> set[str]:
        return {r["controller"] for r in self.of(scenario)}


def _stopped(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    seen = []
    for r in rows:
        if r.get("status") not in (None, "ok"):
            s = f"{r['controller']} {r['scenario']}/{r['case']} ({r['status']})"
            if s not in seen:
                seen.append(s)
    return seen


def _verdict(rows: list[Mapping[str, Any]], held: bool | None, measured: str
             ) -> tuple[bool | None, str]:
    """Apply "a stopped run fails the claims it enters"."""
    stopped = _stopped(rows)
    if stopped:
        return False, measured + "; stopped: " + ", ".join(stopped)
    return held, measured


def _claim_tracking(ix: _Rows) -> tuple[bool | None, str]:
    rows = [r for r in ix.of("tracking", controller="iadrc") if r.get("n_steps")]
    if not rows:
        return None, "tracking scenario not run with the IADRC"
    lim_t, lim_o = CLAIM_LIMITS["tracking_settling_s"], CLAIM_LIMITS["tracking_overshoot_pct"]
    parts, held = [], True
    for r in rows:
        ts, os_ = r.get("settling_s"), r.get("overshoot_pct")
        good = bool(r.get("settled")) and ts is not None and ts <= lim_t \
            and os_ is not None and os_ <= lim_o
        held &= good
        parts.append(f"{r['channel']}: settling {_fmt(ts, ' s')}, overshoot {_fmt(os_, ' %')}")
    return _verdict(rows, held, "worst step per channel: " + "; ".join(parts))


def _claim_itae(ix: _Rows) -> tuple[bool | None, str]:
    tracked = [r for r in ix.of("tracking", controller="iadrc") if r.get("n_steps")]
    if not tracked or not set(_PIDS) <= ix.kinds("tracking"):
        return None, "tracking scenario not run with the IADRC and both PIDs"
    parts, held, entered = [], True, []
    for r in tracked:
        vals = {}
        for k in ("iadrc", *_PIDS):
            got = ix.of("tracking", case=r["case"], channel=r["channel"], controller=k)
            entered += got
            vals[k] = got[0].get("itae") if got else None
        good = all(v is not None for v in vals.values()) and all(
            vals["iadrc"] < vals[k] for k in _PIDS)
        held &= good
        parts.append(f"{r['channel']}: " + ", ".join(f"{k} {_fmt(v)}" for k, v in vals.items()))
    return _verdict(entered, held, "ITAE (m s^2, rad s^2): " + "; ".join(parts))


def _disturbance_peaks(ix: _Rows) -> tuple[dict[str, dict[str, float | None]], list]:
    rows = [r for r in ix.of("disturbance") if r["channel"] in ANGLE_CHANNELS]
    peaks: dict[str, dict[str, float | None]] = {}
    for r in rows:
        peaks.setdefault(r["controller"], {})[f"{r['case']}/{r['channel']}"] = \
            r.get("peak_error_pct")
    return peaks, rows


def _claim_disturbance_pid(ix: _Rows) -> tuple[bool | None, str]:
    peaks, rows = _disturbance_peaks(ix)
    pids = [k for k in _PIDS if k in peaks]
    if not pids:
        return None, "disturbance scenario not run with a PID"
    lim = CLAIM_LIMITS["disturbance_pid_pct"]
    vals = [v for k in pids for v in peaks[k].values()]
    held = all(v is not None and v > lim for v in vals)
    measured = "; ".join(f"{k}: " + ", ".join(f"{c} {_fmt(v, ' %')}" for c, v in peaks[k].items())
                         for k in pids)
    return _verdict([r for r in rows if r["controller"] in pids], held,
                    "peak error after the first torque: " + measured)


def _claim_disturbance_iadrc(ix: _Rows) -> tuple[bool | None, str]:
    peaks, rows = _disturbance_peaks(ix)
    if "iadrc" not in peaks or not any(k in peaks for k in _PIDS):
        return None, "disturbance scenario not run with the IADRC and a PID"
    lim = CLAIM_LIMITS["disturbance_iadrc_pct"]
    held, parts = True, []
    for c, v in peaks["iadrc"].items():
        others = [peaks[k].get(c) for k in _PIDS if k in peaks]
        good = v is not None and v < lim and all(o is not None and v < o for o in others)
        held &= good
        parts.append(f"{c} {_fmt(v, ' %')} (PIDs " + ", ".join(_fmt(o, ' %') for o in others)
                     + ")")
    return _verdict(rows, held, "IADRC peak error after the first torque: " + "; ".join(parts))


def _mass_peaks(ix: _Rows) -> tuple[dict[str, float | None], list]:
    rows = ix.of("mass", channel="z")
    return {r["controller"]: r.get("peak_error_pct") for r in rows}, rows


def _claim_mass_error(ix: _Rows) -> tuple[bool | None, str]:
    peaks, rows = _mass_peaks(ix)
    if "iadrc" not in peaks:
        return None, "mass scenario not run with the IADRC"
    p = peaks["iadrc"]
    held = p is not None and p < CLAIM_LIMITS["mass_error_pct"]
    return _verdict([r for r in rows if r["controller"] == "iadrc"], held,
                    f"IADRC altitude peak error after the mass change: {_fmt(p, ' %')}")


def _claim_mass_pid(ix: _Rows) -> tuple[bool | None, str]:
    peaks, rows = _mass_peaks(ix)
    pids = [k for k in _PIDS if k in peaks]
    if "iadrc" not in peaks or not pids:
        return None, "mass scenario not run with the IADRC and a PID"
    p = peaks["iadrc"]
    held = p is not None and all(peaks[k] is not None and peaks[k] > p for k in pids)
    return _verdict(rows, held, "altitude peak error after the mass change: "
                    + ", ".join(f"{k} {_fmt(v, ' %')}" for k, v in peaks.items()))


def _claim_decoupling(ix: _Rows) -> tuple[bool | None, str]:
    rows = [r for r in ix.of("decoupling") if r["channel"] in ANGLE_CHANNELS]
    worst: dict[str, float | None] = {}
    for k in ("iadrc", *_PIDS):
        mine = [r for r in rows if r["controller"] == k]
        if mine:
            vals = [r["max_coupling"] for r in mine if r.get("max_coupling") is not None]
            worst[k] = max(vals) if vals else None
    pids = [k for k in _PIDS if k in worst]
    if "iadrc" not in worst or not pids:
        return None, "decoupling scenario not run with the IADRC and a PID"
    w = worst["iadrc"]
    held = w is not None and w < CLAIM_LIMITS["decoupling_deg"] and all(
        worst[k] is not None and worst[k] > w for k in pids)
    return _verdict(rows, held, "largest coupling of a held attitude channel: "
                    + ", ".join(f"{k} {_fmt(v, ' deg')}" for k, v in worst.items()))


def _claim_opi(ix: _Rows) -> tuple[bool | None, str]:
    cases: dict[tuple[str, str], dict[str, float | None]] = {}
    for r in ix.rows:
        cases.setdefault((r["scenario"], r["case"]), {}).setdefault(r["controller"], r.get("opi"))
    compared = {c: v for c, v in cases.items() if "iadrc" in v and len(v) > 1
                and any(x is not None for x in v.values())}
    checked = {c: v for c, v in compared.items() if c[0] in PAPER_SCENARIOS}
    others = {c: v for c, v in compared.items() if c[0] not in PAPER_SCENARIOS}
    note = ""
    if others:
        note = " (not one of the paper's cases, not checked: " + "; ".join(
            f"{s}/{c}: " + ", ".join(f"{k} {_fmt(x)}" for k, x in v.items())
            for (s, c), v in others.items()) + ")"
    if not checked:
        return None, "no case of the paper's scenarios with the OPI of the IADRC and another " \
            "controller" + note
    held, parts = True, []
    for (s, c), v in checked.items():
        mine = v["iadrc"]
        good = mine is not None and all(x is not None and mine < x
                                        for k, x in v.items() if k != "iadrc")
        held &= good
        parts.append(f"{s}/{c}: " + ", ".join(f"{k} {_fmt(x)}" for k, x in v.items()))
    entered = [r for r in ix.rows if (r["scenario"], r["case"]) in checked]
    held, measured = _verdict(entered, held, "OPI (LPID-normalised): " + "; ".join(parts))
    return held, measured + note


_CLAIMS: tuple[tuple[str, str, str, Callable[[_Rows], tuple[bool | None, str]]], ...] = (
    ("tracking",
     "IADRC tracks eq. 29 (2 % settling ≤ {tracking_settling_s:g} s, overshoot ≤ "
     "{tracking_overshoot_pct:g} %)",
     "Sec. 6.1, Figs. 4-7", _claim_tracking),
    ("itae", "IADRC ITAE lower than both PIDs on each tracked channel",
     "Sec. 6.1, Figs. 4-7", _claim_itae),
    ("disturbance_pid", "PID peaks > {disturbance_pid_pct:g} % under the torques",
     "Sec. 6.2, Figs. 8-10", _claim_disturbance_pid),
    ("disturbance_iadrc", "IADRC peaks < {disturbance_iadrc_pct:g} % and below both PIDs",
     "Sec. 6.2, Figs. 8-10", _claim_disturbance_iadrc),
    ("mass_error", "Altitude error < {mass_error_pct:g} % after +100 % mass",
     "Sec. 6.3, Fig. 11", _claim_mass_error),
    ("mass_pid", "PIDs peak higher after the mass change", "Sec. 6.3, Fig. 11", _claim_mass_pid),
    ("decoupling", "Decoupling: IADRC < {decoupling_deg:g}°, PIDs larger",
     "Sec. 6.4, Fig. 12", _claim_decoupling),
    ("opi", "IADRC lowest OPI in every case", "Sec. 6.1-6.4, eq. (28)", _claim_opi),
)


def evaluate_claims(rows: Sequence[Mapping[str, Any]], preset: str) -> list[Claim]:
    """Check the paper's claims against the metric rows of one preset.

    Parameters
    ----------
    rows : sequence of dict
        Metric rows (:func:`metric_rows`); rows of other presets are ignored.
        The claims read the paper's scenarios by name
        (:data:`PAPER_SCENARIOS`: ``tracking``, ``disturbance``, ``mass``,
        ``decoupling``; the OPI claim every case of them, other cases are only
        listed in its ``measured`` text).
    preset : str
        Preset name.

    Returns
    -------
    list of Claim
        In the paper's order. ``held`` is None when the scenario or the
        controllers a claim compares were not run, and False when a run it
        enters stopped.
    """
    ix = _Rows(rows, preset)
    out = []
    for cid, text, source, check in _CLAIMS:
        held, measured = check(ix)
        out.append(Claim(id=cid, claim=text.format(**CLAIM_LIMITS), source=source,
                         preset=preset, measured=measured,
                         held=None if held is None else bool(held)))
    return out
