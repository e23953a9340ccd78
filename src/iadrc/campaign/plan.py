"""A campaign laid out as runs and chunks, and one chunk flown.

Run order (the row order of the run table): draw ``g`` (grid cell
``g // samples``, draw ``g % samples`` within it), then scenario, preset,
controller and case, so a run's index is
``g * runs_per_draw + offset``. A chunk is a range of whole draws; it is
simulated by :func:`run_chunk`, a pure function of the plan and the chunk
number, so a chunk gives the same rows alone, after a resume, or on a Dask
worker (:mod:`iadrc.executor`).

Metrics of a run (one row; angles in degrees, lengths in m):

* ``status`` and ``stop_time`` (s), as :class:`iadrc.sim.SimResult`;
* ``peak_error_<ch>``: the largest ``|r - y|`` of each scored channel from
  the case's first event (disturbance start or parameter change; 0 without
  one) until the run ended (for a stopped run: until it stopped);
* ``itae_<ch>``: eq. (28)'s ITAE of each channel (SI units), NaN for a stopped run;
* ``max_tilt_deg``: the largest tilt ``acos(cos phi cos theta)`` reached;
* ``saturated_share``: the share of control periods with a saturated rotor.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..conditions import Conditions, Vehicle
from ..control import build_controller, pack_params
from ..errors import ConfigError, config_error
from ..metrics import itae, peak_error_after
from ..presets import Preset
from ..progress import ProgressBar
from ..requirements import Requirement, evaluate, requirement_column, series_needed
from ..scenarios import Scenario
from ..sim import simulate
from ..sim.rng import derive_seed
from ..sim.signals import output, reference, to_display
from ..vocab import STATE_INDEX, STATUS_NAMES
from .params import DrawError, apply_values
from .sampling import draw_unit
from .spec import CampaignSpec

__all__ = ["Plan", "make_plan", "run_chunk", "metric_names", "run_columns", "ID_COLUMNS",
           "PLAN_PROGRESS_DRAWS"]

#: The first columns of the run table: which run it is, and who flew it where.
ID_COLUMNS = ("run", "cell", "draw", "scenario", "case", "preset", "controller", "run_id")
#: A plan of this many draws or more shows a progress bar while its draws are checked.
PLAN_PROGRESS_DRAWS = 10_000


@dataclass(frozen=True)
class Plan:
    """A campaign's runs, resolved: everything a worker needs to fly a chunk.

    Parameters
    ----------
    spec : CampaignSpec
    vehicle, conditions : Vehicle, Conditions
        The nominal ones (the controller's vehicle).
    scenarios, presets : tuple
        Resolved scenario and preset objects.
    names : tuple of str
        Varied parameters: the ``[vary]`` ones, then the grid's.
    relative : tuple of bool
        Per name: the value multiplies the nominal one.
    draws : ndarray, shape (samples, n_vary)
        The ``[vary]`` values of each draw (the same in every cell).
    cells : ndarray, shape (n_cells, n_grid)
        The grid values of each cell (row-major over the grid axes).
    digest : str
        :meth:`CampaignSpec.digest`.
    """

    spec: CampaignSpec
    vehicle: Vehicle
    conditions: Conditions
    scenarios: tuple[Scenario, ...]
    presets: tuple[Preset, ...]
    names: tuple[str, ...]
    relative: tuple[bool, ...]
    draws: np.ndarray
    cells: np.ndarray
    digest: str

    @property
    def runs_per_draw(self) -> int:
        """Runs of one draw."""
        return self.spec.runs_per_draw(list(self.scenarios))

    @property
    def n_draws(self) -> int:
        """Draws in all (cells x samples)."""
        return self.cells.shape[0] * self.spec.samples

    @property
    def n_runs(self) -> int:
        """Runs in all."""
        return self.n_draws * self.runs_per_draw

    @property
    def draws_per_chunk(self) -> int:
        """Whole draws per chunk (at least one)."""
        return max(1, self.spec.chunk_runs // self.runs_per_draw)

    @property
    def n_chunks(self) -> int:
        """Chunks in all."""
        return -(-self.n_draws // self.draws_per_chunk)

    def chunk_draws(self, chunk: int) -> range:
        """The global draw indices of a chunk."""
        a = chunk * self.draws_per_chunk
        return range(a, min(a + self.draws_per_chunk, self.n_draws))

    def values(self, g: int) -> dict[str, tuple[float, bool]]:
        """The varied parameters of global draw ``g``: name to (value, relative)."""
        cell, j = divmod(g, self.spec.samples)
        row = np.concatenate([self.draws[j], self.cells[cell]])
        return {n: (float(x), r) for n, x, r in zip(self.names, row, self.relative, strict=True)}

    def world(self, g: int) -> tuple[Vehicle, Conditions]:
        """The vehicle and conditions flown in draw ``g``."""
        return apply_values(self.vehicle, self.conditions, self.values(g))

    def jobs(self) -> Iterator[tuple[int, Scenario, Preset, str, int]]:
        """``(offset, scenario, preset, kind, case index)`` of the runs of one draw, in order."""
        off = 0
        for sc in self.scenarios:
            for p in self.presets:
                for k in self.spec.controllers:
                    for i in range(sc.n_cases):
                        yield off, sc, p, k, i
                        off += 1

    @property
    def requirements(self) -> tuple[Requirement, ...]:
        """Every requirement of the campaign (its own, then its scenarios'), in order."""
        return self.spec.all_requirements(self.scenarios)

    @property
    def metric_names(self) -> list[str]:
        """The metric and robustness columns of its run table (:func:`metric_names`)."""
        return metric_names(self.scenarios, self.spec.requirement_names(self.scenarios))

    def run_id(self, g: int, scenario: str, case: str) -> int:
        """The run's identity in the random streams: its draw within the cell, and its case.

        Every controller and preset of a draw, and every grid cell, meet the
        same noise on the same case (common random numbers).
        """
        return derive_seed(self.spec.seed, "campaign-run", g % self.spec.samples, scenario, case)


def make_plan(spec: CampaignSpec, progress: bool = False, check: bool = True) -> Plan:
    """Resolve a campaign and draw its samples (all of them, from its seed).

    Parameters
    ----------
    spec : CampaignSpec
    progress : bool
        A progress bar on stderr while the draws are checked, for a campaign
        of :data:`PLAN_PROGRESS_DRAWS` draws or more (about 0.15 ms a draw).
    check : bool
        Check that every draw makes a valid vehicle and conditions (False: a
        campaign that already ran, as a replay's).

    Raises
    ------
    ConfigError
        When a drawn value is not allowed (checked for every draw, before any
        run), naming the campaign file, the ``[vary]`` or ``[grid]`` key, the
        draw and its runs; also when a draw's conditions do not fit a
        scenario's run (:meth:`Conditions.check_run`: a fault or gust after its
        end, a sensor delay too long), naming the scenario and the sample.
    """
    random = [(n, d) for n, d in spec.vary.items() if d.random]
    fixed = [(n, d) for n, d in spec.vary.items() if not d.random]
    unit = draw_unit(spec.sampler, spec.samples, len(random), derive_seed(spec.seed, "draws"))
    cols = [d.ppf(unit[:, i]) for i, (_, d) in enumerate(random)]
    cols += [d.ppf(np.zeros(spec.samples)) for _, d in fixed]
    draws = np.column_stack(cols) if cols else np.zeros((spec.samples, 0))
    axes = [np.asarray(a.values) for a in spec.grid]
    cells = (np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)
             if axes else np.zeros((1, 0)))
    names = tuple(n for n, _ in random + fixed) + tuple(a.name for a in spec.grid)
    rel = tuple(d.relative for _, d in random + fixed) + tuple(a.relative for a in spec.grid)
    plan = Plan(spec, spec.load_vehicle(), spec.load_conditions(), tuple(spec.load_scenarios()),
                tuple(spec.load_presets()), names, rel, np.ascontiguousarray(draws),
                np.ascontiguousarray(cells, dtype=np.float64), spec.digest())
    if check:
        _check_draws(plan, progress)
    return plan


def _check_draws(plan: Plan, progress: bool) -> None:
    """Every draw must be a valid vehicle and world that fits every run; a bar for a large plan."""
    n = plan.n_draws
    bar = ProgressBar(n, label=f"planning {plan.spec.name}", unit="draw",
                      enabled=progress and n >= PLAN_PROGRESS_DRAWS)
    step = max(1, n // 100)
    runs = {sc.name: (sc.duration, sc.T) for sc in plan.scenarios}
    try:
        for g in range(n):
            try:
                _, c = plan.world(g)
            except DrawError as exc:
                raise _draw_error(plan, g, exc) from None
            for name, (duration, T) in runs.items():  # that fits every run (check_run)
                try:
                    c.check_run(duration, T)
                except ConfigError as exc:
                    shown = ", ".join(f"{k} = {x:g}" for k, (x, _) in plan.values(g).items())
                    raise ConfigError(f"{exc} (scenario {name!r}"
                                      + (f", sample {shown})" if shown else ")")) from None
            if (g + 1) % step == 0:
                bar.advance(g + 1, "every draw's vehicle and conditions checked")
    finally:
        bar.close()


def _draw_error(plan: Plan, g: int, exc: DrawError) -> ConfigError:
    """The error of draw ``g`` in the user's words: file, ``[vary]`` or ``[grid]`` key, draw, runs.

    When the drawn value is refused as the quantity it sets (a negative
    ``vehicle.m``), only what is allowed is kept of the vehicle's message, not
    the vehicle file's key (``body.m``); when it makes another quantity
    invalid (a mass the motors cannot lift), that one is named as a result.
    When no value is refused alone, the values drawn together are named.
    """
    spec = plan.spec
    rpd = plan.runs_per_draw
    cell, j = divmod(g, spec.samples)
    runs = f"run {g * rpd}" if rpd == 1 else f"runs {g * rpd}..{(g + 1) * rpd - 1}"
    where = (f"grid cell {cell}, " if spec.grid else "") + f"draw {j}, {runs}"
    file = Path(spec.path).name if spec.path else spec.name
    grid = {a.name for a in spec.grid}

    def key(name: str) -> str:
        return ("grid." if name in grid else "vary.") + name

    if exc.parameter is None:       # only the combination of the values is refused
        shown = ", ".join(f"{key(n)} = {x:.6g}" for n, (x, _) in plan.values(g).items())
        return ConfigError(f"{file}: {shown} (together in {where}) are invalid: values "
                           f"that together make a valid vehicle and conditions (with them, "
                           f"{exc.reason})")
    relative = plan.relative[plan.names.index(exc.parameter)]
    m = _INVALID.fullmatch(exc.reason)
    if m is not None and _sets(exc.parameter, m["field"]):
        allowed = m["allowed"]          # the quantity itself: body.m is vehicle.m
        if relative:
            allowed = f"a factor of the nominal value that makes it {allowed}"
    else:
        allowed = (f"a {'factor' if relative else 'value'} that makes a valid vehicle and "
                   f"conditions (with it, {exc.reason})")
    return ConfigError(f"{file}: " + str(config_error(
        key(exc.parameter), exc.value, f"{allowed} (in {where})")))


def _sets(parameter: str, field: str) -> bool:
    """Whether the field of a vehicle's or conditions' message is the one ``parameter`` sets.

    ``vehicle.m`` sets ``body.m``, ``vehicle.tau`` ``motors.tau_up``,
    ``vehicle.c_lin`` ``drag.c_lin[0]``, ``vehicle.motor_noise_std``
    ``motor.noise_std``, ``sensors.delay`` itself.
    """
    leaf = parameter.split(".", 1)[1]            # noise_std.phi, gust.length, m
    name = field.split("[", 1)[0]                 # noise_std.phi, length, body.m
    last = name.rsplit(".", 1)[-1]
    if leaf == "tau":
        return last in ("tau_up", "tau_down")
    flat = name.replace(".", "_")
    return (last == parameter.rsplit(".", 1)[-1] or flat == leaf.replace(".", "_")
            or flat.endswith("_" + leaf.replace(".", "_")))


_INVALID = re.compile(r"(?P<field>[\w.\[\]]+) = (?P<value>.*?) is invalid: (?P<allowed>.*)",
                      re.DOTALL)


def metric_names(scenarios: tuple[Scenario, ...] | list[Scenario],
                 requirements: Sequence[str] = ()) -> list[str]:
    """The metric columns of a campaign's run table (see the module docstring).

    Parameters
    ----------
    scenarios : sequence of Scenario
    requirements : sequence of str
        The campaign's requirement names (:meth:`CampaignSpec.requirement_names`):
        one robustness column each (:func:`iadrc.requirements.requirement_column`).
    """
    chans: list[str] = []
    for sc in scenarios:
        chans += [c for c in sc.channels if c not in chans]
    names = [f"peak_error_{c}" for c in chans] + [f"itae_{c}" for c in chans]
    return names + ["max_tilt_deg", "saturated_share"] + [requirement_column(r)
                                                          for r in requirements]


def run_columns(names: Sequence[str], scenarios: Sequence[Scenario],
                requirements: Sequence[str] = ()) -> list[str]:
    """The columns of a campaign's run table, in order (:func:`run_chunk`'s).

    Parameters
    ----------
    names : sequence of str
        The varied parameters (:attr:`Plan.names`).
    scenarios : sequence of Scenario
    requirements : sequence of str
        The requirement names (:func:`metric_names`).
    """
    return [*ID_COLUMNS, *names, "status", "stop_time",
            *metric_names(list(scenarios), requirements)]


def _metrics(res: Any, sc: Scenario, rows: np.ndarray, cases: np.ndarray,
             out: dict[str, np.ndarray], reqs: Sequence[Requirement] = ()) -> None:
    """Fill the metric and robustness columns of the runs ``rows``.

    ``rows`` are one simulate batch of scenario ``sc``; ``reqs`` the requirements its
    runs are judged by.
    """
    t = res.t
    ok = res.status == 0
    first = np.array([(c.event_times() or [0.0])[0] for c in sc.cases])[cases]
    for ch in sc.channels:
        e = reference(res, ch) - output(res, ch)
        seen = np.where(np.isnan(e), 0.0, e)     # a stopped run: its peak until it stopped
        pk = np.empty(len(rows))
        for t0 in np.unique(first):
            m = first == t0
            pk[m] = np.asarray(peak_error_after(t, seen[m], float(t0)))
        out[f"peak_error_{ch}"][rows] = to_display(ch, pk)
        out[f"itae_{ch}"][rows] = np.where(ok, np.asarray(itae(t, np.where(ok[:, None], e, 0.0))),
                                           np.nan)
    phi = res.states[:, :, STATE_INDEX["phi"]]
    theta = res.states[:, :, STATE_INDEX["theta"]]
    tilt = np.degrees(np.arccos(np.clip(np.cos(phi) * np.cos(theta), -1.0, 1.0)))
    out["max_tilt_deg"][rows] = np.nanmax(np.where(np.isnan(tilt), -np.inf, tilt), axis=1)
    steps = np.maximum(np.round(res.stop_time / res.meta["T"]), 1.0)
    out["saturated_share"][rows] = res.n_saturated / steps
    for name, rho in evaluate(list(reqs), res).items():
        out[requirement_column(name)][rows] = rho


def run_chunk(plan: Plan, chunk: int) -> dict[str, np.ndarray]:
    """Fly one chunk: its runs in one batched simulation per scenario.

    Parameters
    ----------
    plan : Plan
    chunk : int
        ``0 .. plan.n_chunks - 1``.

    Returns
    -------
    dict of str to ndarray
        The chunk's rows of the run table: ``run``, ``cell``, ``draw``,
        ``scenario``, ``case``, ``preset``, ``controller``, ``run_id``, one
        column per varied parameter, ``status``, ``stop_time`` and the metric
        columns (:func:`metric_names`).
    """
    draws = plan.chunk_draws(chunk)
    worlds = [plan.world(g) for g in draws]
    jobs = list(plan.jobs())
    rpd = len(jobs)
    n = len(draws) * rpd
    out: dict[str, Any] = {
        "run": np.array([g * rpd + off for g in draws for off, *_ in jobs], dtype=np.int64),
        "cell": np.repeat([g // plan.spec.samples for g in draws], rpd).astype(np.int64),
        "draw": np.repeat([g % plan.spec.samples for g in draws], rpd).astype(np.int64),
        "scenario": np.array([sc.name for _ in draws for _, sc, *_ in jobs], dtype=object),
        "case": np.array([sc.cases[i].name for _ in draws for _, sc, _, _, i in jobs],
                         dtype=object),
        "preset": np.array([p.name for _ in draws for _, _, p, _, _ in jobs], dtype=object),
        "controller": np.array([k for _ in draws for _, _, _, k, _ in jobs], dtype=object),
        "run_id": np.zeros(n, dtype=np.int64),
    }
    for name in plan.names:
        out[name] = np.repeat([plan.values(g)[name][0] for g in draws], rpd)
    status = np.zeros(n, dtype=np.int64)
    stop = np.zeros(n)
    mets = {m: np.full(n, np.nan) for m in plan.metric_names}
    for sc in plan.scenarios:
        sel = [j for j, (_, s, *_) in enumerate(jobs) if s is sc]
        rows = np.array([d * rpd + j for d in range(len(draws)) for j in sel], dtype=np.int64)
        reqs = plan.spec.requirements_of(sc)
        res = _fly(plan, sc, [jobs[j] for j in sel], draws, worlds,
                   record=("states", "refs", *sorted(series_needed(reqs))))
        cases = np.array([jobs[j][4] for _ in draws for j in sel], dtype=np.int64)
        ids = [plan.run_id(g, sc.name, sc.cases[jobs[j][4]].name) for g in draws for j in sel]
        out["run_id"][rows] = ids
        status[rows] = res.status
        stop[rows] = res.stop_time
        _metrics(res, sc, rows, cases, mets, reqs)
    out["status"] = np.array([STATUS_NAMES[s] for s in status], dtype=object)
    out["stop_time"] = stop
    out.update(mets)
    return out


def _fly(plan: Plan, sc: Scenario, jobs: list, draws: range,
         worlds: list[tuple[Vehicle, Conditions]],
         record: tuple[str, ...] | bool = ("states", "refs")) -> Any:
    """One simulate call: every draw of the chunk x the scenario's (preset, kind, case) jobs.

    ``record``: the series kept (the metrics need the states and references; a
    replay keeps them all for its figure, which does not change the run).
    """
    T = sc.T
    rows = {(p.name, k): pack_params(k, p, T=T, position_loop=sc.position_loop,
                                     vehicle=plan.vehicle)
            for _, _, p, k, _ in jobs}
    params = np.array([rows[(p.name, k)] for _ in draws for _, _, p, k, _ in jobs])
    cases = [i for _ in draws for *_, i in jobs]
    x0 = sc.initial_states()[cases]
    refs = sc.references()[cases]
    scheds = sc.schedules()
    vehicles = [worlds[d][0] for d in range(len(draws)) for _ in jobs]
    conds = [worlds[d][1] for d in range(len(draws)) for _ in jobs]
    ids = np.array([plan.run_id(g, sc.name, sc.cases[i].name) for g in draws for *_, i in jobs],
                   dtype=np.int64)
    _, _, p0, k0, _ = jobs[0]
    ctrl = build_controller(k0, p0, T=T, position_loop=sc.position_loop, vehicle=plan.vehicle)
    return simulate(
        replace(ctrl, params=params), duration=sc.duration, T=T, h=sc.h, x0=x0,
        schedule=[scheds[i] for i in cases], references=refs, bounds=sc.bounds,
        record=record, vehicle=vehicles, conditions=conds, run_ids=ids,
        meta={"purpose": "campaign"},
    )
