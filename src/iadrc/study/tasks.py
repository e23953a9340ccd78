"""The tasks a user flies to decide which controller their vehicle should fly.

One set of tasks (docs/design.md), each a short run in the project's simulator,
for any vehicle, preset and controller kinds:

* ``roll_step``: a 10 deg roll step at hover (8 s): overshoot, percent (target <= 10);
* ``altitude_step``: a 1 m altitude step (8 s): overshoot, percent (target <= 5);
* ``position_step``: 1 m north and 1 m up together with the position loop (8 s): the
  largest distance from the target from 3 s after the step, cm (target <= 5);
* ``hover``: hold 2 m in the conditions' Dryden turbulence (12 s): RMS position error
  after 4 s, cm (target: no larger than ``se3``'s);
* ``helix``: the packaged ``trajectory`` scenario (a climbing helix in steady wind,
  50 s): RMS position error after 10 s, cm (target <= 5);
* ``rotor_loss``: hover, rotor 1 losing 30 % of its thrust at 2 s (the conditions plus
  that fault): peak horizontal excursion, cm (target <= 1.5 times ``se3``'s);
* ``disturbance``: the study's ``disturbance-roll-pitch`` case, its roll and pitch
  torque steps scaled to the vehicle's roll authority at hover (0.5 N m on the paper
  vehicle, 48 % of its 1.04 N m; :func:`scaled_torques`): peak roll error, deg
  (target: the IADRC's below both PIDs'), from the first torque step on (10 s).

Every figure is "lower is better"; a run that stops has no figure, only its status,
and so has a step response that does not reach 90 % of its step within 3 s ("not
reached").
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..conditions import Conditions, Vehicle, load_conditions
from ..errors import config_error
from ..kinds import kinds_for
from ..presets import Preset
from ..scenarios import Scenario, load_scenario

__all__ = ["TASKS", "Task", "TaskResult", "Flight", "fly_tasks", "fly_rows", "task_figures",
           "task_flights", "targets_met", "scaled_torques", "torque_factor", "REACHED",
           "task_scenario", "retimed", "within", "REACH_WITHIN", "VehicleTasks",
           "vehicle_tasks", "check_tasks", "row_best", "verdict_lines"]


@dataclass(frozen=True)
class Task:
    """One task: its key, a label, the unit of its figure, its target (text).

    ``limit``: an absolute target's largest figure (None for a target relative to
    another kind's figure).
    """

    key: str
    label: str
    unit: str
    target: str
    limit: float | None = None


TASKS = (
    Task("roll_step", "10 deg roll step: overshoot", "%", "<= 10 %", 10.0),
    Task("altitude_step", "1 m altitude step: overshoot", "%", "<= 5 %", 5.0),
    Task("position_step", "1 m N + 1 m up: error from 3 s after", "cm", "<= 5 cm", 5.0),
    Task("hover", "hover in turbulence: RMS error", "cm", "<= se3's"),
    Task("helix", "helix in wind: RMS error", "cm", "<= 5 cm", 5.0),
    Task("rotor_loss", "rotor at 70 %: peak excursion", "cm", "<= 1.5 x se3's"),
    Task("disturbance", "torque steps, 48 % of authority: peak roll error", "deg",
         "< both PIDs'"),
)

_STEPS = """
name = "steps"
description = "10 deg roll step, 1 m altitude step"
duration = 8.0
T = 0.01
h = 0.001
position_loop = false
[initial]
z = 2.0
[reference]
z = 2.0
[[case]]
name = "roll"
reference = { phi = { type = "steps", initial = 0.0, steps = [[1.0, 10.0]] } }
[[case]]
name = "alt"
reference = { z = { type = "steps", initial = 2.0, steps = [[1.0, 1.0]] } }
"""
_PSTEP = """
name = "pstep"
description = "1 m north and 1 m up"
duration = 8.0
T = 0.01
h = 0.001
position_loop = true
[initial]
z = 2.0
[reference]
x = { type = "steps", initial = 0.0, steps = [[1.0, 1.0]] }
y = 0.0
z = { type = "steps", initial = 2.0, steps = [[1.0, 1.0]] }
psi = 0.0
[[case]]
name = "step"
"""
_HOVER = """
name = "hover"
description = "hold 2 m"
duration = 12.0
T = 0.01
h = 0.001
position_loop = true
[initial]
z = 2.0
[reference]
x = 0.0
y = 0.0
z = 2.0
psi = 0.0
[[case]]
name = "hold"
"""


_SCENARIOS = {"steps": _STEPS, "pstep": _PSTEP, "hover": _HOVER}


def task_scenario(name: str) -> Scenario:
    """One of the tasks' own scenarios, by name.

    ``"steps"``: 10° roll and 1 m altitude steps at 2 m; ``"pstep"``: 1 m north and
    1 m up, with the position loop; ``"hover"``: hold 2 m.
    """
    return Scenario.from_dict(tomllib.loads(_SCENARIOS[name]), name)


@dataclass(frozen=True)
class TaskResult:
    """One kind on one task: its figure (NaN when the run stopped) and the run's status.

    ``progress``: 1 when it has a figure; else how far it got, in [0, 1): the
    share of the run flown before it stopped, or of the step reached.
    """

    value: float
    status: str
    progress: float = 1.0

    @property
    def flew(self) -> bool:
        """True when the run ended ``ok``."""
        return self.status == "ok"


def _result(res: Any, i: int, value: float) -> TaskResult:
    if res.status[i] == 0:
        return TaskResult(float(value), res.status_name(i))
    share = float(res.stop_time[i]) / float(res.t[-1]) if res.t[-1] > 0 else 0.0
    return TaskResult(math.nan, res.status_name(i), min(max(share, 0.0), 1.0 - 1e-9))


#: The disturbance task's first torque step, s (``disturbance-roll-pitch``): its peak
#: roll error is read from here, after the attitude has settled on its 10 deg reference.
TORQUE_FROM = 10.0

#: A step response must get to :data:`REACHED` of its step within this, s.
REACH_WITHIN = 3.0

#: A step response that never gets this close to its target is "not reached" (no figure).
REACHED = 0.9


def _step(res: Any, i: int, t: np.ndarray, y: np.ndarray, target: float, size: float
          ) -> TaskResult:
    """A step's overshoot, percent of the step (``y`` from the step on, at times ``t``).

    "not reached" when the response does not get to :data:`REACHED` of the step
    within :data:`REACH_WITHIN` of it.
    """
    early = y[t <= t[0] + REACH_WITHIN]
    if res.status[i] == 0 and np.max(early) < target - (1.0 - REACHED) * size:
        reached = float(np.max(early) - target + size) / size
        return TaskResult(math.nan, f"not reached ({100 * reached:.0f} % of the step in "
                          f"{REACH_WITHIN:g} s)", min(max(reached, 0.0), REACHED))
    return _result(res, i, 100.0 * max(float(np.max(y)) - target, 0.0) / size)


def retimed(scenario: Scenario, T: float | None) -> Scenario:
    """``scenario`` flown at the control period ``T`` (s; None: as it is).

    The RK4 step becomes the largest that divides ``T`` and is at most the
    scenario's own; the duration must be a whole number of periods.
    """
    if T is None or T == scenario.T:
        return scenario
    n_periods = scenario.duration / T
    if abs(n_periods - round(n_periods)) > 1e-9 * n_periods:
        raise config_error("T", T, f"a control period that divides the {scenario.name!r} "
                           f"task's duration of {scenario.duration:g} s")
    h = T / math.ceil(T / scenario.h - 1e-9)
    return dataclasses.replace(scenario, T=T, h=h)


@dataclass(frozen=True)
class Flight:
    """One simulate call of the tasks: a scenario (all its cases) under some conditions."""

    key: str
    scenario: Scenario
    conditions: Conditions


def scaled_torques(scenario: Scenario, factor: float) -> Scenario:
    """``scenario`` with every torque disturbance (``tau_w*``) multiplied by ``factor``."""
    if factor == 1.0:
        return scenario

    def scaled(schedule: Any) -> Any:
        return dataclasses.replace(schedule, disturbances=tuple(
            dataclasses.replace(e, value=e.value * factor) if e.channel.startswith("tau_")
            else e for e in schedule.disturbances))

    return dataclasses.replace(scenario, cases=tuple(
        dataclasses.replace(c, schedule=scaled(c.schedule)) for c in scenario.cases))


def torque_factor(vehicle: Vehicle) -> float:
    """The disturbance task's torque on ``vehicle`` over the paper vehicle's 0.5 N m.

    The ratio of their largest roll torques at hover thrust
    (:attr:`iadrc.conditions.Vehicle.max_roll_torque_at_hover`): the same share
    of what the rotors can hold (1 on the paper vehicle).
    """
    from ..conditions import load_vehicle
    from ..defaults import VEHICLE

    paper = load_vehicle(VEHICLE).max_roll_torque_at_hover
    return 1.0 if vehicle.max_roll_torque_at_hover == paper else (
        vehicle.max_roll_torque_at_hover / paper)


def task_flights(vehicle: Vehicle, conditions: Conditions | str = "realistic",
                 T: float | None = None) -> tuple[Flight, ...]:
    """The flights that give every figure of :data:`TASKS` (see :func:`fly_tasks`).

    ``steps`` (roll and altitude steps), ``pstep``, ``hover``, ``helix`` (the packaged
    ``trajectory``) and ``disturbance`` (``disturbance-roll-pitch``, its torques
    scaled by :func:`torque_factor`) under the conditions, and ``rotor_loss``
    (``hover`` with rotor 1 at 70 % from 2 s added to them), each retimed to ``T``
    (:func:`retimed`).
    """
    from ..conditions.schema import LossOfEffectiveness

    cond = load_conditions(conditions)
    if not cond.actuators.uses_rotors:
        raise config_error("conditions", cond.name, "conditions that fly the vehicle's rotors "
                           "(actuators 'limited' or 'motor', as realistic): the tasks include "
                           "a rotor losing thrust, and the ideal world flies the paper's plant")
    faulty = dataclasses.replace(cond, name=f"{cond.name}+rotor-loss", faults=(
        *cond.faults, LossOfEffectiveness(rotor=1, time=2.0, remaining=0.7)))
    steps, pstep, hover, helix, torques = (
        retimed(sc, T) for sc in (*(task_scenario(n) for n in ("steps", "pstep", "hover")),
                                  load_scenario("trajectory"),
                                  load_scenario("disturbance-roll-pitch")))
    first = min(e.start for c in torques.cases for e in c.schedule.disturbances)
    if first != TORQUE_FROM:
        raise ValueError(f"disturbance-roll-pitch's first torque is at {first} s, "
                         f"not TORQUE_FROM = {TORQUE_FROM} s")
    return (Flight("steps", steps, cond), Flight("pstep", pstep, cond),
            Flight("hover", hover, cond), Flight("helix", helix, cond),
            Flight("disturbance", scaled_torques(torques, torque_factor(vehicle)), cond),
            Flight("rotor_loss", hover, faulty))


def fly_rows(flights: Sequence[Flight], vehicle: Vehicle, rows: np.ndarray,
             controller: Any) -> dict[str, Any]:
    """Fly parameter rows on every flight: ``{flight key: SimResult}``.

    Parameters
    ----------
    flights : sequence of Flight
        From :func:`task_flights`.
    vehicle : Vehicle
        The airframe flown.
    rows : numpy.ndarray, shape (n, N_PARAMS)
        The controller rows, packed for ``vehicle`` with the position loop on;
        each flight switches the loop off where its scenario does not fly it.
    controller : CompiledController
        The compiled step the rows run in (:func:`iadrc.control.build_controller`).

    Returns
    -------
    dict
        Run ``i * n_cases + c`` of each result is row ``i`` on case ``c``; every
        run of a case has the run id of the study's (``derive_seed(scenario,
        case)``): the same noise for every row, and for ``iadrc reproduce``.
    """
    from ..control.layout import H_POS, signal_names
    from ..sim import simulate
    from ..sim.rng import derive_seed

    out: dict[str, Any] = {}
    for f in flights:
        sc = f.scenario
        r = np.array(rows, dtype=np.float64)
        r[:, H_POS] = 1.0 if sc.position_loop else 0.0
        n, nc = r.shape[0], sc.n_cases
        ids = np.array([derive_seed(sc.name, c) for c in sc.case_names], dtype=np.int64)
        out[f.key] = simulate(
            dataclasses.replace(controller, params=np.repeat(r, nc, axis=0),
                                signal_names=signal_names(sc.position_loop)),
            duration=sc.duration, T=sc.T, h=sc.h,
            x0=np.tile(sc.initial_states(), (n, 1)),
            schedule=sc.schedules() * n,
            references=np.tile(sc.references(), (n, 1, 1)),
            bounds=sc.bounds, record=("states", "refs"),
            meta={"purpose": "tasks", "scenario": sc.name, "conditions": f.conditions.name},
            vehicle=vehicle, conditions=f.conditions, run_ids=np.tile(ids, n))
    return out


def task_figures(results: dict[str, Any], i: int) -> dict[str, TaskResult]:
    """Row ``i``'s figure on every task of :data:`TASKS`, from :func:`fly_rows`' results."""
    r, q, h, tr, f, dist = (results[k] for k in ("steps", "pstep", "hover", "helix",
                                                  "rotor_loss", "disturbance"))
    after = r.t >= 1.0
    roll = np.degrees(r.states[2 * i, :, 6])
    alt = -r.states[2 * i + 1, :, 2]
    late = q.t >= 4.0
    mh = h.t >= 4.0
    mt = tr.t >= 10.0
    mf = f.t >= 2.0
    md = dist.t >= TORQUE_FROM
    herr = np.sqrt(h.states[i, mh, 0] ** 2 + h.states[i, mh, 1] ** 2
                   + (-h.states[i, mh, 2] - 2.0) ** 2)
    terr = np.sqrt((tr.states[i, mt, 0] - tr.refs[i, mt, 0]) ** 2
                   + (tr.states[i, mt, 1] - tr.refs[i, mt, 1]) ** 2
                   + (-tr.states[i, mt, 2] - tr.refs[i, mt, 2]) ** 2)
    return {
        "roll_step": _step(r, 2 * i, r.t[after], roll[after], 10.0, 10.0),
        "altitude_step": _step(r, 2 * i + 1, r.t[after], alt[after], 3.0, 1.0),
        "position_step": _result(q, i, 100.0 * np.hypot(q.states[i, late, 0] - 1.0,
                                                        -q.states[i, late, 2] - 3.0).max()),
        "hover": _result(h, i, 100.0 * math.sqrt(float(np.mean(herr**2)))),
        "helix": _result(tr, i, 100.0 * math.sqrt(float(np.mean(terr**2)))),
        "rotor_loss": _result(f, i, 100.0 * float(np.max(np.hypot(f.states[i, mf, 0],
                                                                  f.states[i, mf, 1])))),
        "disturbance": _result(dist, i, float(np.degrees(np.max(np.abs(
            dist.states[i, md, 6] - dist.refs[i, md, 3]))))),
    }


def fly_tasks(vehicle: Vehicle, preset: Preset | Mapping[str, Preset], kinds: Sequence[str],
              conditions: Conditions | str = "realistic",
              T: float | None = None) -> dict[str, dict[str, TaskResult]]:
    """Every task of :data:`TASKS` for every kind: ``{kind: {task key: TaskResult}}``.

    Parameters
    ----------
    vehicle : Vehicle
        The airframe.
    preset : Preset or mapping
        Gains for every kind of ``kinds`` (e.g. ``iadrc design``'s), or ``{kind:
        preset}`` (each kind its own, with its own ``[position]``).
    kinds : sequence of str
        Controller kinds (:data:`iadrc.vocab.CONTROLLER_KINDS`).
    conditions : Conditions or str
        The world (default ``realistic``); the rotor-loss task adds its fault to it.
    T : float, optional
        The control period to fly every task at, s (default: each scenario's own,
        0.01); the RK4 step becomes the largest that divides it and is at most the
        scenario's. The conditions' sensor delay counts periods.
    """
    from ..control import build_controller, pack_params

    flights = task_flights(vehicle, conditions, T)
    period = flights[0].scenario.T
    kinds = tuple(kinds)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        of = preset if isinstance(preset, Mapping) else dict.fromkeys(kinds, preset)
        rows = np.stack([pack_params(k, of[k], T=period, position_loop=True, vehicle=vehicle)
                         for k in kinds])
        ctrl = build_controller(kinds[0], of[kinds[0]], T=period, position_loop=True,
                                vehicle=vehicle)
        res = fly_rows(flights, vehicle, rows, ctrl)
    return {k: task_figures(res, i) for i, k in enumerate(kinds)}


def row_best(row: dict[str, TaskResult], task: Task) -> float:
    """The row's best figure: the least that flew (and meets an absolute target).

    NaN when none does: a row no kind meets has no best.
    """
    vals = [r.value for r in row.values() if r.flew and math.isfinite(r.value)
            and (task.limit is None or r.value <= task.limit)]
    return min(vals, default=math.nan)


def verdict_lines(figures: dict[str, dict[str, TaskResult]], met: dict[str, bool | None],
                  vehicle: str, conditions: str) -> list[str]:
    """The verdict's sentences: the kind best on the most tasks, the IADRC's targets."""
    bests = {t.key: row_best({k: figures[k][t.key] for k in figures}, t) for t in TASKS}
    wins = {k: sum(1 for t in TASKS if figures[k][t.key].flew
                   and figures[k][t.key].value == bests[t.key]) for k in figures}
    order = sorted(wins, key=lambda k: -wins[k])
    open_rows = sum(1 for b in bests.values() if math.isnan(b))
    out = [f"{vehicle} under {conditions}: best on the most tasks: {order[0]} "
           f"({wins[order[0]]} of {len(TASKS)}); "
           + ", ".join(f"{k} {wins[k]}" for k in order[1:])
           + (f"; {open_rows} task(s) no kind meets" if open_rows else "")]
    if "iadrc" in figures:
        known = [v for v in met.values() if v is not None]
        out.append(f"IADRC targets met: {sum(known)} of {len(known)} "
                   f"({', '.join(t.key for t in TASKS if met.get(t.key) is False) or 'none'} "
                   "not met)")
        stopped = [t.key for t in TASKS if not figures["iadrc"][t.key].flew]
        if stopped:
            out.append("IADRC runs that stopped: " + ", ".join(
                f"{k} ({figures['iadrc'][k].status})" for k in stopped))
    return out


@dataclass(frozen=True)
class VehicleTasks:
    """One vehicle's tasks flown by every kind asked: what ``iadrc compare`` shows.

    Attributes
    ----------
    figures : dict
        ``{kind: {task key: TaskResult}}`` for every kind asked (status "no design"
        for a kind the rules could not design).
    met : dict
        The IADRC's targets (:func:`targets_met`; empty without the IADRC).
    verdict : list of str
        The verdict's sentences (:func:`verdict_lines`), then
        where the gains come from, then each kind left out and why.
    presets : dict
        ``{kind: preset name}`` of the kinds flown.
    T : float
        The control period flown, s.
    """

    figures: dict[str, dict[str, TaskResult]]
    met: dict[str, bool | None]
    verdict: list[str]
    presets: dict[str, str]
    T: float


def check_tasks(vehicle: Vehicle, conditions: Conditions | str = "realistic",
                kinds: Sequence[str] | None = None, T: float | None = None,
                preset: Preset | None = None) -> None:
    """What :func:`vehicle_tasks` refuses, checked before anything is flown or written.

    Raises
    ------
    ConfigError
        The ideal world (:func:`task_flights`), or a ``preset`` without a kind's section.
    """
    task_flights(vehicle, load_conditions(conditions), vehicle.period(T))
    if preset is not None:
        for k in kinds if kinds is not None else kinds_for("compare"):
            preset.require(k)


def vehicle_tasks(vehicle: Vehicle, conditions: Conditions | str = "realistic",
                  kinds: Sequence[str] | None = None, T: float | None = None,
                  preset: Preset | None = None) -> VehicleTasks:
    """Fly the tasks on ``vehicle`` with every kind, as ``iadrc compare`` does.

    Parameters
    ----------
    vehicle : Vehicle
    conditions : Conditions or str
        The world (not the ideal one: :func:`task_flights`).
    kinds : sequence of str, optional
        The kinds (default every kind ``compare`` flies).
    T : float, optional
        The control period, s (default the vehicle's, :meth:`Vehicle.period`).
    preset : Preset, optional
        Gains for every kind. Default: every kind designed now by
        :func:`iadrc.design.design_what_can_be` (a kind it cannot design is left
        out and named), and on a packaged vehicle at its own period the IADRC
        from its ``robust-<vehicle>`` (:func:`iadrc.presets.shipped_preset`).

    Returns
    -------
    VehicleTasks

    Raises
    ------
    ConfigError
        As :func:`check_tasks`.
    """
    from ..defaults import T as PAPER_T
    from ..presets import as_preset, shipped_preset

    cond = load_conditions(conditions)
    asked = tuple(kinds) if kinds is not None else kinds_for("compare")
    check_tasks(vehicle, cond, asked, T, preset)
    period = vehicle.period(T)
    undesigned: dict[str, str] = {}
    shipped = shipped_preset(vehicle) if preset is None and T is None else None
    if preset is None:
        from ..design import design_what_can_be

        made, undesigned = design_what_can_be(vehicle, cond, period, asked)
        presets = {k: made.preset for k in asked if k not in undesigned}
        if shipped is not None and "iadrc" in asked:
            presets["iadrc"] = as_preset(shipped)
            undesigned.pop("iadrc", None)
        source = (f"IADRC {shipped}, the others designed by the rules"
                  if shipped is not None and "iadrc" in presets else "designed by the rules")
    else:
        presets = dict.fromkeys(asked, preset)
        source = f"preset {preset.name}"
    flown_kinds = tuple(k for k in asked if k in presets)
    flown = fly_tasks(vehicle, presets, flown_kinds, cond, T=period)
    figures = {k: flown[k] if k in flown else {t.key: TaskResult(math.nan, "no design")
                                               for t in TASKS} for k in asked}
    # the kinds with no design are not flown: a target relative to them is not judged
    met = targets_met(flown) if "iadrc" in flown else {}
    verdict = verdict_lines(figures, met, vehicle.name, cond.name)
    verdict[0] += f" ({source}" + (f"; flown at T = {period * 1e3:g} ms)"
                                   if period != PAPER_T else ")")
    verdict += [f"{k}: no design by the rules ({why})" for k, why in undesigned.items()]
    return VehicleTasks(figures, met, verdict, {k: p.name for k, p in presets.items()}, period)


def within(r: TaskResult, task: Task) -> bool:
    """Whether a figure meets the task's absolute target (``task.limit`` must be set)."""
    assert task.limit is not None
    return bool(r.flew and r.value <= task.limit)


def targets_met(figures: dict[str, dict[str, TaskResult]], kind: str = "iadrc"
                ) -> dict[str, bool | None]:
    """Whether ``kind`` meets each task's target (None where the target needs a kind not flown).

    The relative targets compare with ``se3`` (hover, rotor loss) and both PIDs
    (disturbance); a stopped run meets nothing, and beats a kind whose run stopped.
    """
    me = figures[kind]

    def val(k: str, task: str) -> float:
        return figures[k][task].value if k in figures else math.nan

    def rel(task: str, other: str, factor: float) -> bool | None:
        if other not in figures:
            return None
        if not figures[other][task].flew:       # the IADRC flying beats a run that stopped
            return me[task].flew
        return bool(me[task].flew and me[task].value <= factor * val(other, task))

    pids = [p for p in ("lpid", "nlpid") if p in figures]
    out: dict[str, bool | None] = {
        "hover": rel("hover", "se3", 1.0),
        "rotor_loss": rel("rotor_loss", "se3", 1.5),
        "disturbance": (None if not pids else bool(me["disturbance"].flew and all(
            not figures[p]["disturbance"].flew or me["disturbance"].value
            < figures[p]["disturbance"].value for p in pids))),
    }
    return {t.key: within(me[t.key], t) if t.limit is not None else out[t.key] for t in TASKS}
