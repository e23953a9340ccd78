"""Sampled-data simulation of the quadrotor in closed loop.

:func:`simulate` runs one or many closed loops: the controller every ``T``
seconds with its output held, the plant (eq. 2) integrated with fixed-step RK4
at ``h``. Runs along the leading batch axis may differ in plant parameters,
schedules, initial states, references and controller parameters; an input
with m rows (m dividing the number of runs n) is used cyclically, run r taking
row r mod m, so "candidates x cases" batches need no copies of the cases. With a
:class:`~iadrc.sim.controller.CompiledController` the whole batch runs in the
compiled loop of :mod:`iadrc.sim.engine` on all cores; a plain Python callable
``controller(t, x, ref) -> wrench`` is accepted too (slower, one run at a time).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numba
import numpy as np

from .. import __version__, budget, defaults, validate
from ..conditions import Conditions, Vehicle, load_conditions, load_vehicle
from ..errors import config_error
from ..events import Schedule, disturbance_at_kernel, params_at_kernel
from ..params import N_PLANT, QuadrotorParams
from ..vocab import Status
from .controller import CompiledController
from .engine import (
    RECORD_SERIES,
    RECORD_SERIES_WORLD,
    apply_rotor_limits,
    check_state,
    rk4_hold,
    run_batch,
    run_batch_world,
)
from .result import SimResult
from .world import World, new_world_state, pack_world

__all__ = ["simulate", "SimBounds", "time_grid"]


@dataclass(frozen=True)
class SimBounds:
    """Limits that stop a run with an explicit status.

    Parameters
    ----------
    altitude_min, altitude_max : float
        Allowed altitude (-z, m); outside it the run stops with ``altitude_bound``.
    speed_max : float
        Largest body-frame speed |(u, v, w)|, m/s (``speed_bound``).
    tilt_max_deg : float
        |phi| or |theta| at or beyond it stops the run (``tilt_limit``), degrees,
        in (0, 90]; at 90 the Euler angles of eq. (2) become singular.
    """

    altitude_min: float = -1.0e4
    altitude_max: float = 1.0e4
    speed_max: float = 1.0e3
    tilt_max_deg: float = 90.0

    def __post_init__(self) -> None:
        for name in ("altitude_min", "altitude_max", "speed_max", "tilt_max_deg"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v):
                raise config_error(f"bounds.{name}", v, "a real number")
        if not self.altitude_min < self.altitude_max:
            allowed = f"above altitude_min = {self.altitude_min}"
            raise config_error("bounds.altitude_max", self.altitude_max, allowed)
        if not self.speed_max > 0:
            raise config_error("bounds.speed_max", self.speed_max, "a positive speed in m/s")
        if not 0 < self.tilt_max_deg <= 90:
            raise config_error("bounds.tilt_max_deg", self.tilt_max_deg, "an angle in (0, 90] deg")

    def to_array(self) -> np.ndarray:
        """``[alt_min, alt_max, speed_max, tilt_max_rad]`` for the compiled loop."""
        return np.array(
            [self.altitude_min, self.altitude_max, self.speed_max, math.radians(self.tilt_max_deg)]
        )


def time_grid(duration: float, T: float = defaults.T) -> np.ndarray:
    """Control instants ``k T``, k = 0..K, of a run of ``duration`` s; shape (K + 1,)."""
    duration = validate.positive("duration", duration, "a positive finite number of seconds")
    T = validate.positive("T", T, "a positive finite number of seconds")
    k = validate.multiple("duration", duration, T, "T")
    return np.arange(k + 1) * T


def _rows(name: str, arr: np.ndarray, width: int) -> np.ndarray:
    arr = validate.real_array(name, arr)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width or arr.shape[0] == 0:
        raise config_error(name, f"an array of shape {arr.shape}",
                           f"shape ({width},) or (n_runs, {width}) with n_runs >= 1")
    if not np.all(np.isfinite(arr)):
        raise config_error(name, "non-finite entries", "finite numbers")
    return np.ascontiguousarray(arr)


def _pad_tables(tables: list[np.ndarray], pad_row: list[float]) -> np.ndarray:
    n = max(1, max((t.shape[0] for t in tables), default=0))  # no tables: 0 rows, refused
    out = np.tile(np.array(pad_row, dtype=float), (len(tables), n, 1))
    for i, t in enumerate(tables):
        out[i, : t.shape[0]] = t
    return out


def _record_flags(record: bool | Sequence[str]) -> np.ndarray:
    """One flag per series of RECORD_SERIES_WORLD (the last three only matter in a world run)."""
    if isinstance(record, bool):
        return np.full(len(RECORD_SERIES_WORLD), record)
    chosen = set(record)
    unknown = chosen - set(RECORD_SERIES_WORLD)
    if unknown:
        allowed = f"True, False or names among {list(RECORD_SERIES_WORLD)}"
        raise config_error("record", sorted(unknown)[0], allowed)
    return np.array([name in chosen for name in RECORD_SERIES_WORLD])


def _as_list(x, kind):
    if x is None or isinstance(x, kind):
        return [x]
    return list(x)


def _check_budget(cc: CompiledController | None, n: int, n_steps: int, nsub: int,
                  n_ref_rows: int, flags: np.ndarray, widths: tuple[int, ...],
                  duration: float, n_rec: int) -> None:
    """Refuse (iadrc.budget) a batch whose work or memory is above the limits."""
    inner = 0.0
    if cc is not None and cc.work_per_period is not None:
        w = np.asarray(cc.work_per_period(cc.params), dtype=np.float64)
        inner = float(np.sum(w)) * (n / w.shape[0])       # run r uses row r mod m
    substeps = float(n_steps) * (n * nsub + inner)
    recorded = sum(w for on, w in zip(flags, widths, strict=True) if on)
    memory = 8.0 * (float(n_rec) * n * recorded + float(n_steps + 1) * (6 * n_ref_rows + 1))
    budget.check(f"a simulation of {n} run(s) of {duration:g} s", substeps=substeps,
                 memory_bytes=memory)


def _references(
    references: np.ndarray | Callable[[np.ndarray], np.ndarray] | None,
    t: np.ndarray,
    duration: float,
    T: float,
) -> np.ndarray:
    """The references as a contiguous (m, K + 1, 6) array (zero by default)."""
    n_steps = t.shape[0] - 1
    if references is None:
        return np.zeros((1, n_steps + 1, 6))
    refs = validate.real_array("references", references(t) if callable(references)
                               else references)
    if refs.ndim == 2:
        refs = refs[None]
    if refs.ndim != 3 or refs.shape[1:] != (n_steps + 1, 6) or refs.shape[0] == 0:
        raise config_error(
            "references", f"an array of shape {refs.shape}",
            f"shape ({n_steps + 1}, 6) or (n_runs, {n_steps + 1}, 6) with n_runs >= 1 for "
            f"duration {duration:g} s at T = {T:g} s")
    if not np.all(np.isfinite(refs)):
        raise config_error("references", "non-finite entries", "finite numbers (as x0)")
    return np.ascontiguousarray(refs)


def simulate(
    controller: CompiledController | Callable[[float, np.ndarray, np.ndarray], np.ndarray],
    *,
    duration: float,
    T: float = defaults.T,
    h: float = defaults.H,
    x0: np.ndarray | None = None,
    params: QuadrotorParams | Sequence[QuadrotorParams] | None = None,
    schedule: Schedule | Sequence[Schedule] | None = None,
    references: np.ndarray | Callable[[np.ndarray], np.ndarray] | None = None,
    bounds: SimBounds | None = None,
    record: bool | Sequence[str] = True,
    record_every: int = 1,
    meta: dict | None = None,
    vehicle: Vehicle | str | Sequence[Vehicle | str] | None = None,
    conditions: Conditions | str | Sequence[Conditions | str] | None = None,
    run_ids: np.ndarray | Sequence[int] | None = None,
) -> SimResult:
    """Simulate one or many sampled-data closed loops.

    Parameters
    ----------
    controller : CompiledController or callable
        A compiled controller (fast, batched, all cores), or a plain Python
        callable ``controller(t, x, ref) -> wrench`` with ``x`` (12,),
        ``ref`` (6,) and the wrench (4,) in N, N m (slower path; it is called
        once per control step of every run).
    duration : float
        Length of each run, s (an integer multiple of ``T``).
    T : float
        Control period, s (default 0.01, as in the paper).
    h : float
        RK4 sub-step, s (default 0.001); ``T`` must be an integer multiple of it.
    x0 : array_like, shape (12,) or (n, 12), optional
        Initial states; zero (hover at the origin) by default.
    params : QuadrotorParams or sequence of them, optional
        Plant per run (Table A by default).
    schedule : Schedule or sequence of them, optional
        Disturbances and parameter changes per run, validated against ``duration``.
    references : array_like, shape (K + 1, 6) or (n, K + 1, 6), or callable, optional
        References ``[x, y, z (altitude, up), phi, theta, psi]`` (m, rad) at the
        control instants ``k T``; a callable gets the instants (K + 1,) and
        returns the (K + 1, 6) array. Zero by default.
    bounds : SimBounds, optional
        Limits that stop a run with an explicit status.
    record : bool or sequence of str
        Keep the time series (default). With False only the final state and
        status are filled, which saves memory in large batches; a selection
        such as ``("states", "refs", "commands")`` (names from
        ``"states", "refs", "commands", "disturbances", "signals"``) keeps only
        those. A series not kept has length 1 along time and is NaN.
    record_every : int
        Keep every ``record_every``-th control sample (default 1: all), so a
        long run's series fit in memory: the result's time axis is
        ``t[::record_every]``. The loop itself still runs every period.
    meta : dict, optional
        Provenance copied into the result (preset, scenario, seed, ...).
    vehicle : Vehicle, str or sequence of them, optional
        The airframe per run (:func:`iadrc.conditions.load_vehicle`; default
        ``"paper"`` when ``conditions`` is given). Replaces ``params`` (give
        one or the other).
    conditions : Conditions, str or sequence of them, optional
        The world per run (:func:`iadrc.conditions.load_conditions`; default
        ``"ideal"``). Under ``ideal`` the loop is the paper's, bit for bit; any
        other conditions run the realistic pipeline of :mod:`iadrc.sim.world`
        (rotors and motors, faults, drag in wind, sensors, ground) and the
        result also holds ``commanded``, ``rotor_speeds`` and ``measurements``
        (names ``"commanded"``, ``"rotor_speeds"``, ``"measurements"`` for
        ``record``). Needs a compiled controller.
    run_ids : array_like of int, shape (n,), optional
        Identity of each run in the random streams (default ``0..n-1``): the
        same id and seed give the same noise, wherever the run sits in a batch
        (give several runs one id for common random numbers).

    Returns
    -------
    SimResult
        Series of shape ``(n, K + 1, ...)`` (``(n, 1, ...)`` with ``record=False``);
        instants after a run stopped are NaN and the run's ``status`` says why
        and ``stop_time`` when.

    Raises
    ------
    ConfigError
        For a non-positive duration, T or h, T not a multiple of h, schedule
        events outside the run, or non-finite initial states.
    """
    duration = validate.positive("duration", duration, "a positive finite number of seconds")
    T = validate.positive("T", T, "a positive finite number of seconds")
    n_steps = validate.multiple("duration", duration, T, "T")
    h = validate.positive("h", h, "a positive finite number of seconds")
    nsub = validate.multiple("T", T, h, "h")
    bounds = bounds or SimBounds()

    world, world_rows = _world(vehicle, conditions, params, duration, T)
    if world is not None:
        plant = np.array(world.plants).reshape(-1, N_PLANT)
        if world.ideal:
            world = None        # the paper's world: the paper's loop, bit for bit
    else:
        plants = [(p or QuadrotorParams()).to_array() for p in _as_list(params, QuadrotorParams)]
        plant = np.array(plants).reshape(-1, N_PLANT)
    scheds = [(s or Schedule()).validate(duration) for s in _as_list(schedule, Schedule)]
    dtabs = _pad_tables([s.disturbance_table() for s in scheds], [0, math.inf, math.inf, 0.0])
    ptabs = _pad_tables([s.param_table() for s in scheds], [math.inf, 0, 0, 1.0])
    x0a = _rows("x0", np.zeros(12) if x0 is None else x0, 12)
    n_ref_rows = 1 if references is None or callable(references) or np.ndim(references) < 3 \
        else int(np.shape(references)[0])
    cc = _compiled_or_none(controller, T, world)
    leads = [world_rows or ("params", plant.shape[0], None), ("schedule", dtabs.shape[0], None),
             ("x0", x0a.shape[0], None), ("references", n_ref_rows, None)]
    if cc is not None:
        leads.append(("controller.params", cc.params.shape[0], None))
    n = _batch_size(leads)

    flags = _record_flags(record)
    if world is None:
        flags[len(RECORD_SERIES):] = False
    every = validate.integer("record_every", record_every, 1)
    n_rec = n_steps // every + 1
    nsig = len(cc.signal_names) if cc is not None else 0
    widths = (12, 6, 4, 6, nsig, 4, 4, 12)
    _check_budget(cc, n, n_steps, nsub, n_ref_rows, flags, widths, duration, n_rec)
    t = time_grid(duration, T)
    refs = _references(references, t, duration, T)
    # np.empty, not np.full: the pages are first touched by the threads that
    # write them; only the rows after a stop are filled with NaN afterwards
    series = [
        np.empty((n, n_rec if on else 1, w)) if on else np.full((n, 1, w), np.nan)
        for on, w in zip(flags, widths, strict=True)
    ]
    states, refs_out, cmds, dists, sigs = series[:5]
    ids = _run_ids(run_ids, n)
    rows = np.arange(n)
    xs = np.ascontiguousarray(x0a[rows % x0a.shape[0]])
    status = np.zeros(n, dtype=np.int64)
    k_next = np.zeros(n, dtype=np.int64)
    n_sat = np.zeros(n, dtype=np.int64)

    if cc is not None:
        ref0 = refs[rows % refs.shape[0], 0, :]
        cstates = np.ascontiguousarray(
            np.atleast_2d(np.asarray(cc.init_state(xs.copy(), ref0), dtype=np.float64))
        )
        _run_compiled(cc, n, every, plant, refs, dtabs, ptabs, nsub, h, n_steps, bounds,
                      flags, series, xs, cstates, status, k_next, n_sat, world, ids)
        name = cc.name
        extra = dict(cc.meta)
        if world is not None:
            extra["world"] = ",".join(sorted(set(world.labels)))
    else:
        _run_python(controller, n, every, plant, refs, dtabs, ptabs, nsub, h, n_steps,
                    bounds.to_array(), flags[:5], states, refs_out, cmds, dists, sigs,
                    xs, status, k_next, n_sat)
        name = getattr(controller, "__name__", type(controller).__name__)
        extra = {}

    # recorded samples of each run: control steps 0 .. k_next - 1 that are multiples of every
    n_valid = (k_next + every - 1) // every
    for on, arr in zip(flags, series, strict=True):
        if on:
            for r in np.flatnonzero(n_valid < n_rec):
                arr[r, n_valid[r]:] = np.nan

    extra_series = {}
    if world is not None:
        extra_series = {k: a for k, a, on in zip(("commanded", "rotor_speeds", "measurements"),
                                                 series[5:], flags[5:], strict=True) if on}
    info = {"version": __version__, "controller": name, "T": T, "h": h, "duration": duration}
    if every > 1:
        info["record_every"] = every
    info.update(extra)
    info.update(meta or {})
    final = xs
    return SimResult(
        t=t[::every] if flags.any() else t[:1],
        states=states,
        refs=refs_out,
        commands=cmds,
        disturbances=dists,
        signals=sigs,
        signal_names=tuple(cc.signal_names) if cc is not None else (),
        status=status,
        n_valid=n_valid,
        n_saturated=n_sat,
        final_state=final,
        stop_time=np.where(status == 0, float(t[-1]), k_next * T),
        meta=info,
        **extra_series,
    )


#: Sub-steps of one window of the compiled loop (about 25-75 ms): between windows
#: Python runs, so Ctrl-C ends a long simulation within a fraction of a second.
WINDOW_SUBSTEPS = 1e6


def _compiled_or_none(controller, T: float, world: World | None) -> CompiledController | None:
    """The compiled controller (checked against ``T``), or None for a plain Python callable."""
    cc = controller if isinstance(controller, CompiledController) else None
    designed_T = cc.meta.get("control_period") if cc is not None else None
    if cc is not None and designed_T is not None and abs(designed_T - T) > 1e-12:
        raise config_error(
            "T", T, f"the period the controller {cc.name!r} was built for, {designed_T} s"
        )
    if world is not None and cc is None:
        raise config_error("conditions", ", ".join(world.labels),
                           "the ideal conditions for a plain Python controller (other "
                           "conditions need a compiled controller)")
    return cc


#: One batch input: its argument's name, its length and the value a message shows
#: (None: the length).
_Lead = tuple[str, int, object]
#: Batch inputs given as arrays (their length is a number of rows; the others are lists).
_ARRAYS = ("x0", "references", "controller.params")


def _batch_size(leads: list[_Lead]) -> int:
    """The number of runs: the largest length, which every other must divide."""
    n_name, n, _ = max(leads, key=lambda lead: lead[1])
    for name, m, shown in leads:
        unit = "row" if name in _ARRAYS else "entry"
        units = "rows" if name in _ARRAYS else "entries"
        value = f"{m} {units}" if shown is None else shown
        if m == 0:
            raise config_error(name, value, f"at least one {unit} (a batch of at least one run)")
        if n % m:
            n_units = "rows" if n_name in _ARRAYS else "entries"
            raise config_error(name, value, f"1 {unit} or a number of {units} that divides {n}, "
                               f"the number of runs of the batch ({n_name} has {n} {n_units}; "
                               f"run r takes {unit} r mod {m}); {m} given")
    return n


def _world(vehicle, conditions, params, duration: float, T: float
           ) -> tuple[World | None, _Lead | None]:
    """The packed world of ``vehicle`` x ``conditions`` and its batch input.

    ``(None, None)`` when neither is given. The batch input is named after the
    argument with more than one entry (``vehicle``, ``conditions`` or both).
    """
    if vehicle is None and conditions is None:
        return None, None
    if params is not None:
        raise config_error("params", "given with a vehicle or conditions",
                           "either params, or vehicle and conditions (the vehicle holds the plant)")
    vs = [load_vehicle(v) for v in _as_list("paper" if vehicle is None else vehicle,
                                            (str, Vehicle))]
    cs = [load_conditions(c) for c in _as_list("ideal" if conditions is None else conditions,
                                               (str, Conditions))]
    if len(vs) != len(cs) and 1 not in (len(vs), len(cs)):
        raise config_error("conditions", [c.name for c in cs],
                           f"1 entry or as many as the vehicles ({len(vs)}); {len(cs)} given")
    for c in {id(c): c for c in cs}.values():
        c.check_run(duration, T)
    if len(cs) > 1:
        lead: _Lead = ("vehicle and conditions" if len(vs) > 1 else "conditions", len(cs),
                       [c.name for c in cs])
    else:
        lead = ("vehicle", len(vs), [v.name for v in vs])
    return pack_world(vs, cs, T), lead


def _run_ids(run_ids, n: int) -> np.ndarray:
    if run_ids is None:
        return np.arange(n, dtype=np.int64)
    ids = np.asarray(run_ids)
    if ids.shape != (n,) or not np.issubdtype(ids.dtype, np.integer) or (ids < 0).any():
        raise config_error("run_ids", f"an array of shape {ids.shape} and type {ids.dtype}",
                           f"{n} integers >= 0, one per run")
    return np.ascontiguousarray(ids, dtype=np.int64)


def _run_compiled(cc, n, every, plant, refs, dtabs, ptabs, nsub, h, n_steps, bounds, flags,
                  series, xs, cstates, status, k_next, n_sat, world=None, ids=None) -> None:
    """The compiled loop over the whole batch, in windows of control steps."""
    inner = 0.0
    if cc.work_per_period is not None:
        inner = float(np.max(cc.work_per_period(cc.params)))
    per_step = n * (nsub + inner)
    window = max(1, int(WINDOW_SUBSTEPS // max(per_step, 1.0)))
    pv = np.empty((n, N_PLANT))
    dv = np.zeros((n, 6))
    tnv = np.full((n, 1), -np.inf)
    active = np.ones(n, dtype=np.bool_)
    params = np.ascontiguousarray(cc.params)
    b = bounds.to_array()
    states, refs_out, cmds, dists, sigs, commanded, omegas, meas = series
    chunk = numba.get_parallel_chunksize()
    numba.set_parallel_chunksize(1)
    if world is not None:
        wss = new_world_state(n, world.d_max)
    try:
        for k_end in range(window, n_steps + 1 + window, window):
            if world is None:
                run_batch(cc.step, n, min(k_end, n_steps + 1), every, plant, refs, dtabs, ptabs,
                          params, nsub, h, n_steps, b, flags[:5], states, refs_out, cmds, dists,
                          sigs, xs, cstates, pv, dv, tnv, status, k_next, n_sat, active)
            else:
                run_batch_world(
                    cc.step, n, min(k_end, n_steps + 1), every, plant, refs, dtabs, ptabs,
                    params, nsub, h, n_steps, b, flags, states, refs_out, cmds, dists, sigs,
                    commanded, omegas, meas, xs, cstates, pv, dv, tnv, status, k_next, n_sat,
                    active, world.rows, world.faults, world.gusts, world.dryden, world.sensors,
                    world.seeds, ids, wss)
            if not active.any():
                break
    finally:
        numba.set_parallel_chunksize(chunk)


def _run_python(controller, n, every, plant, refs, dtabs, ptabs, nsub, h, n_steps, bounds,
                record, states, refs_out, cmds, dists, sigs, xs, status, k_next, n_sat):
    """The slow path: a Python controller, the same compiled RK4 and checks."""
    T = nsub * h
    for r in range(n):
        x = xs[r]
        base_p = plant[r % plant.shape[0]]
        dtab, ptab = dtabs[r % dtabs.shape[0]], ptabs[r % ptabs.shape[0]]
        limit = base_p[8] > 0 or base_p[9] < math.inf
        work = [np.empty(N_PLANT), np.zeros(6)] + [np.empty(12) for _ in range(5)]
        work.append(np.full(1, -np.inf))
        prec, drec = np.empty(N_PLANT), np.zeros(6)
        omega, sat, applied = np.zeros(4), np.zeros(4, dtype=bool), np.zeros(4)
        code: int = Status.OK
        k = 0
        while k <= n_steps:
            code = int(check_state(x, bounds))
            if code:
                break
            ref = refs[r % refs.shape[0], k].copy()
            cmd = validate.real_array("controller(t, x, ref)",
                                      controller(k * T, x.copy(), ref)).reshape(4)
            if not np.all(np.isfinite(cmd)):
                code = Status.NONFINITE_COMMAND
                break
            if limit:
                params_at_kernel(base_p, ptab, k * nsub * h, prec)
                n_sat[r] += apply_rotor_limits(cmd, prec, omega, sat, applied) > 0
            else:
                applied[:] = cmd
            disturbance_at_kernel(dtab, k * nsub * h, drec)
            values = (x, ref, applied, drec)
            if k % every == 0:
                for on, arr, val in zip(record, (states, refs_out, cmds, dists), values,
                                        strict=False):
                    if on:
                        arr[r, k // every] = val
            k += 1
            if k > n_steps:
                break
            rk4_hold(x, applied, base_p, ptab, dtab, (k - 1) * nsub, nsub, h, *work)
        status[r], k_next[r] = code, k
