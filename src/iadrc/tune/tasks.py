"""The tuner's objective over ``iadrc compare``'s tasks (``iadrc tune --tasks``).

The study's OPI (eq. 28) scores small commands in the paper's cases; a vehicle's
user asks about the tasks of :mod:`iadrc.study.tasks` (steps, hover in
turbulence, the helix in wind, a rotor loss, the torque steps), each with its
target. :class:`TaskObjective` flies every candidate on every one of those
tasks, exactly as ``iadrc compare`` flies them (:func:`iadrc.study.tasks.fly_rows`:
the same scenarios, conditions, run ids and so the same noise), so the figure
the GA sees for a candidate is the figure ``compare`` shows for it.

The score
---------
Each task's figure is divided by its target's scale: 10 % (roll step), 5 %
(altitude step), 5 cm (position step, helix), the hover RMS of ``se3`` and 1.5
times its rotor-loss excursion, and the smaller of the two PIDs' peak roll
errors on the torque steps. ``se3`` and the PIDs fly the starting preset's own
sections (measured once); where the start has no such section, that task's scale
is the start's own figure (where that does not fly either, a stated figure:
5 cm, 50 cm, 20 deg). The score is the mean over the tasks of
``max(ratio, 1/2)``, at most :data:`~iadrc.tune.objective.FEASIBLE_CAP`: a task
at half its target or better gains nothing more, so the search spends itself on
the tasks still short of theirs, and 1/2 is the best score there is.

A task without a figure (its run stopped, or its step was never reached) counts
:data:`STOPPED_RATIO` ``(2 - progress)``, from 10 to 20 by how far it got
(:attr:`iadrc.study.tasks.TaskResult.progress`): the search is led towards
flying it. A candidate must fly every task the starting preset flies: one that
loses such a task is penalised as diverged, ``F = 1e6 (2 - share of those tasks
flown)``, so a tuned preset never flies fewer tasks than its start. An IADRC
candidate the discrete stability check refuses scores as in
:class:`~iadrc.tune.objective.Objective`.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..analysis import plant_gain
from ..conditions import Conditions, Vehicle
from ..control import build_controller, pack_params
from ..errors import config_error
from ..presets import Preset
from ..study.tasks import TASKS, TaskResult, fly_rows, task_figures, task_flights
from .objective import (
    DIVERGED_BASE,
    FEASIBLE_CAP,
    Evaluation,
    stability_slots,
    unit_stability,
    unstable_fitness,
)
from .space import SearchSpace

__all__ = ["TaskObjective", "TASK_FLOOR", "STOPPED_RATIO", "task_scales", "task_score"]

#: A task's ratio to its target counts at least this much in the score.
TASK_FLOOR = 0.5
#: A task without a figure counts this times (2 - its progress) in the score.
STOPPED_RATIO = 10.0

#: The absolute targets' scales: their limits (in the unit of each task's figure).
_FIXED = {t.key: t.limit for t in TASKS if t.limit is not None}
#: A relative target's scale when neither its reference kind nor the start flies the task
#: (cm, cm, deg): the helix's 5 cm, and about what se3 and the PIDs reach elsewhere.
_UNFLOWN = {"hover": 5.0, "rotor_loss": 50.0, "disturbance": 20.0}


def task_scales(own: dict[str, TaskResult], others: dict[str, dict[str, TaskResult]]
                ) -> dict[str, float]:
    """Each task's scale: its target, in the unit of its figure.

    Parameters
    ----------
    own : dict
        The starting preset's figures for the tuned kind (the scale of a relative
        target whose other kind was not flown, or gave no figure).
    others : dict
        ``{kind: figures}`` of the starting preset's ``se3``, ``lpid``, ``nlpid``
        where it has them.

    A relative target neither its reference kind nor the start flies is scaled
    by :data:`_UNFLOWN` (5 cm hover, 50 cm rotor loss, 20 deg torque steps).
    """
    def fig(kind: str, task: str) -> float:
        r = others.get(kind, {}).get(task)
        return r.value if r is not None and r.flew and r.value > 0.0 else math.nan

    out = dict(_FIXED)
    rel = {"hover": fig("se3", "hover"), "rotor_loss": 1.5 * fig("se3", "rotor_loss"),
           "disturbance": min((fig(p, "disturbance") for p in ("lpid", "nlpid")
                               if math.isfinite(fig(p, "disturbance"))), default=math.nan)}
    for task, v in rel.items():
        if not math.isfinite(v):
            v = own[task].value if own[task].flew and own[task].value > 0.0 else math.nan
        out[task] = v if math.isfinite(v) else _UNFLOWN[task]
    return out


def task_score(figures: dict[str, TaskResult], scales: dict[str, float]) -> float:
    """The score of one candidate's figures (see the module docstring); 1/2 at best."""
    ratios = [figures[t.key].value / scales[t.key] if figures[t.key].flew
              else STOPPED_RATIO * (2.0 - figures[t.key].progress) for t in TASKS]
    return min(float(np.mean(np.maximum(ratios, TASK_FLOOR))), FEASIBLE_CAP)


class TaskObjective:
    """Candidates scored on the tasks of ``iadrc compare`` (see the module docstring).

    Parameters
    ----------
    kind : str
        Controller kind tuned.
    start : Preset
        Starting preset: the seed, every value not tuned, and the se3 and PID
        sections that scale the relative targets.
    space : SearchSpace
        The tuned parameters.
    vehicle : Vehicle
        The airframe flown (the controllers' model too).
    conditions : Conditions
        The world of the tasks (the rotor-loss task adds its fault).
    T : float
        The control period the tasks are flown at, s (the vehicle's, as ``compare``).

    Attributes
    ----------
    normalisers : dict
        ``{task: scale}`` (:func:`task_scales`).
    start_figures : dict
        The start's ``{kind: {task: TaskResult}}``.
    """

    campaign = None
    requirement = None
    n_draws = 1
    pareto = False
    risk = None
    score_name = "task score"

    def __init__(self, kind: str, start: Preset, space: SearchSpace, vehicle: Vehicle,
                 conditions: Conditions, T: float) -> None:
        self.kind, self.start, self.space = kind, start, space
        self.vehicle, self.conditions = vehicle, conditions
        self.flights = task_flights(vehicle, conditions, T)
        first = self.flights[0].scenario
        self.T, self.h, self.plant = first.T, first.h, first.plant
        self.duration = max(f.scenario.duration for f in self.flights)
        self.units = space.units
        self.weights = None
        self.reference = (kind, start)
        self.cases = tuple((i, c) for i, f in enumerate(self.flights)
                           for c in range(f.scenario.n_cases))
        self.case_labels = tuple(f"{self.flights[i].key}/{self.flights[i].scenario.case_names[c]}"
                                 for i, c in self.cases)
        self.scenario_names = tuple(t.key for t in TASKS)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.base_row = pack_params(kind, start, T=self.T, position_loop=True,
                                        vehicle=vehicle)
            self.controller = build_controller(kind, start, T=self.T, position_loop=True,
                                               vehicle=vehicle)
        self._slots = stability_slots(kind, self.units, space.position)
        self._gain = {u: plant_gain(u, vehicle.to_params()) for u in self._slots}
        others = tuple(k for k in ("se3", "lpid", "nlpid")
                       if k != kind and getattr(start, k) is not None)
        self.start_figures = self._fly_preset((kind, *others))
        self.normalisers = task_scales(self.start_figures[kind],
                                       {k: self.start_figures[k] for k in others})
        #: the tasks the start flies: every candidate must fly them too
        self.required = tuple(t.key for t in TASKS if self.start_figures[kind][t.key].flew)

    @property
    def runs_per_candidate(self) -> int:
        """Runs of one candidate: every case of every flight."""
        return len(self.cases)

    def _fly_preset(self, kinds: tuple[str, ...]) -> dict[str, dict[str, TaskResult]]:
        from ..study.tasks import fly_tasks

        return fly_tasks(self.vehicle, self.start, kinds, self.conditions, T=self.T)

    def figures(self, rows: np.ndarray) -> list[dict[str, TaskResult]]:
        """Every task's figures of each row (n, N_PARAMS), packed for the vehicle."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = fly_rows(self.flights, self.vehicle, rows, self.controller)
        return [task_figures(res, i) for i in range(rows.shape[0])]

    def evaluate(self, X: np.ndarray) -> Evaluation:
        """Score GA variables (n, n_var) (see the module docstring)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return self.evaluate_rows(self.space.rows(self.base_row, X))

    def evaluate_rows(self, rows: np.ndarray, check_stability: bool = True) -> Evaluation:
        """Score complete rows (n, N_PARAMS) packed for the vehicle (e.g. the start's).

        With ``check_stability=False`` every row is flown and scored, its reason
        still carrying the check's verdict.
        """
        rows = np.ascontiguousarray(np.atleast_2d(np.asarray(rows, dtype=float)))
        n = rows.shape[0]
        ok, reasons, worst = unit_stability(rows, self._slots, self._gain, self.T,
                                            self.start.options)
        if not check_stability:
            ok[:] = True
        F = np.where(ok, math.nan, unstable_fitness(worst))
        score = np.full(n, math.inf)
        terms = np.full((n, len(TASKS)), math.nan)
        idx = np.flatnonzero(ok)
        if idx.size:
            figs = self.figures(rows[idx])
            for a, i in enumerate(idx):
                fig = figs[a]
                terms[i] = [fig[t.key].value for t in TASKS]
                lost = [k for k in self.required if not fig[k].flew]
                if lost:
                    F[i] = DIVERGED_BASE * (1.0 + len(lost) / len(self.required))
                    reasons[i] = f"diverged: task {lost[0]} {fig[lost[0]].status}"
                    continue
                score[i] = F[i] = task_score(fig, self.normalisers)
        return Evaluation(F=F, opi=score, terms=terms, reasons=reasons,
                          n_runs=idx.size * self.runs_per_candidate,
                          per_draw=score[:, None].copy(), fail_share=np.full(n, math.nan))

    def terms_dict(self, terms: np.ndarray) -> dict[str, float | None]:
        """One candidate's figures (n_tasks,) as ``{task: figure}`` (None: no figure)."""
        return {t.key: (float(v) if math.isfinite(v) else None)
                for t, v in zip(TASKS, np.asarray(terms, dtype=float), strict=True)}

    def pareto_point(self, terms: np.ndarray) -> tuple[float, float]:
        """Not defined: the Pareto mode scores the OPI's ITAE and USQR."""
        raise config_error("pareto", True, "unset with --tasks")
