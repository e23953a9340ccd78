"""The tuning run: pymoo's GA (or NSGA-II) in ask-and-tell form, checkpointed.

Every generation the algorithm is asked for its candidates, the whole set is
scored by :class:`~iadrc.tune.objective.Objective` in ONE batched simulation
(population x cases), the scores are told back, and the algorithm is pickled
to the checkpoint (atomically). ``KeyboardInterrupt`` (Ctrl-C) leaves the last
complete generation on disk and returns a result marked ``interrupted``; a
run resumed from it gives exactly the result of an uninterrupted run with the
same settings, because the checkpoint holds the algorithm's random generator
and the evaluation is deterministic.

Algorithms (pymoo 0.6)
----------------------
* weighted sum (default): ``pymoo.algorithms.soo.nonconvex.ga.GA`` with its
  defaults (binary tournament, SBX crossover, polynomial mutation, elitist
  fitness survival, duplicate elimination), ``population`` candidates per
  generation, minimising the OPI (eq. 28, normalised);
* ``pareto=True``: ``pymoo.algorithms.moo.nsga2.NSGA2`` on (ITAE, USQR), each
  the normalised, unit-weighted sum of eq. (28)'s ITAE or USQR terms.

The initial population is a Latin hypercube over the boxes of the bounds file
plus ONE seed individual: the starting preset clipped into the boxes. With an
elitist GA the result is therefore never worse than that seed. On another
vehicle than the paper's, where the packaged boxes (made around the paper
vehicle's gains) are moved onto the vehicle flown, a box that does not hold the
start's value (a design for that airframe may lie outside) is widened to reach
it (:meth:`~iadrc.tune.space.SearchSpace.containing`): the seed is then the
start itself, and the result never worse than the start.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pymoo
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.soo.nonconvex.ga import GA
from pymoo.core.evaluator import Evaluator
from pymoo.core.problem import Problem
from pymoo.core.sampling import Sampling
from pymoo.core.termination import NoTermination
from pymoo.operators.sampling.lhs import LatinHypercubeSampling
from pymoo.problems.static import StaticProblem

from .. import __version__, budget, defaults, validate
from ..analysis import check_preset
from ..conditions import Conditions, Vehicle, load_conditions, load_vehicle
from ..control import preset_with
from ..control.builder import itd_work
from ..errors import config_error
from ..kinds import controller_kind
from ..metrics import OPIWeights
from ..presets import Preset, as_preset
from ..progress import ProgressBar
from ..scenarios import Scenario, load_scenario
from ..vocab import POSITION_CHANNELS, SCORED_CHANNELS, UNIT_CHANNELS
from .checkpoint import TUNING_ENTRIES, load_checkpoint, save_checkpoint
from .objective import FEASIBLE_CAP, Objective
from .risk import RiskMeasure
from .space import Bounds, SearchSpace, load_bounds

__all__ = [
    "TuneConfig",
    "TuneResult",
    "GenerationInfo",
    "prepare",
    "tune",
    "default_checkpoint",
]


@dataclass(frozen=True)
class TuneConfig:
    """Settings of one tuning run.

    Parameters
    ----------
    controller : str
        Controller kind to tune (:func:`iadrc.kinds.kinds_for` ``("tune")``: the
        paper's three and the baselines ``se3``, ``cascade``, whose per-axis gains
        are bounded as ``[se3.z] kp_pos`` in the bounds file).
    scenario : str, Path, Scenario, or a sequence of them
        Tuning scenario(s) (default the packaged ``tracking``: eq. 29 on each
        unit); a string may list several, comma-separated
        (``"tracking,disturbance"``): the OPI is then the mean of the
        per-scenario OPIs (see :mod:`iadrc.tune.objective`).
    units : tuple of str
        Units whose parameters are tuned and scored (subset of z, phi, theta,
        psi, and x, y: the position loop's axes, with the x-y controller of
        the starting preset, on scenarios that fly the position loop).
    population : int
        Candidates per generation (>= 4).
    generations : int
        Generations, the initial population included (>= 1); the budget is
        ``population * generations`` candidate evaluations.
    seed : int
        Seed of the algorithm's random generator (>= 0).
    weights : OPIWeights, str, Path or None
        Eq. (28) weights, or a TOML file of ``[opi.<unit>]`` tables
        (:meth:`iadrc.metrics.OPIWeights.from_toml`); None: the defaults of
        :class:`iadrc.metrics.OPIWeights` (units equal, ITAE 0.6, USQR 0.2, UABS 0.2).
    bounds : Bounds, str, Path or None
        Search boxes (:func:`iadrc.tune.space.load_bounds`); None: the packaged file.
    preset : Preset, str or Path
        Starting preset (default ``paper``): the seed individual, the values of
        every parameter not tuned, and the default OPI reference.
    normalise : tuple of (str, Preset | str | Path), optional
        ``(kind, preset)`` whose eq. (28) terms normalise the OPI (default
        ``(controller, preset)``). Give all kinds the same one to tune them
        with the same OPI.
    pareto : bool
        NSGA-II on (ITAE, USQR) instead of the GA on the OPI.
    name : str, optional
        Name of the output preset (default ``"tuned"``).
    conditions : str, Path or Conditions
        The world the candidates are flown in (default ``"ideal"``, the
        paper's); under any other conditions every candidate meets the same
        sensor noise, turbulence and motor noise on the same case (common
        random numbers, run ids from the case names), so the GA compares like
        with like, and sees the noise it will meet.
    vehicle : str, Path or Vehicle
        The vehicle outside the ideal world (default ``"paper"``); the
        controllers get its rotor limits (their mixer and observers use them).
    campaign : str or Path, optional
        Risk-aware tuning: a campaign file or packaged name
        (:func:`iadrc.campaign.load_campaign`). Every candidate flies every
        draw of the campaign (its grid cells x samples, its scenarios, its
        nominal vehicle and conditions, its seed: common random numbers), and
        the GA minimises ``risk`` of the per-draw OPIs
        (:mod:`iadrc.tune.risk`). ``scenario``, ``conditions`` and ``vehicle``
        are then the campaign's (leave them unset); its ``controllers`` and
        ``presets`` are not used, and a run fails exactly when the campaign
        would call it failed (the scenarios' limits; the bounds file's
        ``[limits]`` do not apply).
    risk : {"mean", "cvar", "worst"}
        The risk measure over the campaign's draws (default ``mean``).
    requirement : str, optional
        With ``campaign``: the name of one of its requirements (its own or its
        scenarios'); the GA then minimises ``risk`` of the per-draw
        ``-robustness`` of it instead of the OPI (``worst``: the robustness
        on the least favourable draw, maximised).
    alpha : float
        The CVaR level (default 0.9: the mean of the worst 10 % of draws).
    tasks : bool
        Score the candidates on the tasks of ``iadrc compare`` on ``vehicle``
        under ``conditions`` instead of the OPI (:mod:`iadrc.tune.tasks`: each
        task's figure over its target, the mean of those ratios floored at 1/2);
        ``scenario``, ``campaign``, ``weights``, ``normalise`` and ``pareto``
        stay unset. The units may include x and y (the tasks fly the position loop).
    T : float, optional
        With ``tasks``: the control period, s (default the vehicle's ``[control]
        period``, as ``iadrc compare``; 0.01 for a vehicle without one).
    """

    controller: str
    scenario: str | Path | Scenario | tuple[str | Path | Scenario, ...] | None = None
    units: tuple[str, ...] = UNIT_CHANNELS
    population: int = 50
    generations: int = 50
    seed: int = 1
    weights: OPIWeights | str | Path | None = None
    bounds: Bounds | str | Path | None = None
    preset: Preset | str | Path = "paper"
    normalise: tuple[str, Preset | str | Path] | None = None
    pareto: bool = False
    name: str | None = None
    conditions: str | Path | Conditions = "ideal"
    vehicle: str | Path | Vehicle = "paper"
    campaign: str | Path | None = None
    risk: str = "mean"
    alpha: float = 0.9
    requirement: str | None = None
    tasks: bool = False
    T: float | None = None


@dataclass(frozen=True)
class GenerationInfo:
    """What the ``on_generation`` callback receives after each saved generation.

    Attributes
    ----------
    generation : int
        Generations completed.
    total : int
        Generations of the run.
    best_F : float
        Best fitness so far (first objective in the Pareto mode).
    best_opi : float
        Best feasible OPI so far (``inf`` if none).
    n_eval : int
        Candidate evaluations so far.
    checkpoint : Path or None
        Where the state was saved.
    """

    generation: int
    total: int
    best_F: float
    best_opi: float
    n_eval: int
    checkpoint: Path | None


@dataclass
class TuneResult:
    """Outcome of :func:`tune`.

    Attributes
    ----------
    config : TuneConfig
    preset : Preset or None
        The tuned preset (the starting preset with the tuned kind's values
        replaced); None when interrupted or when no candidate was feasible.
    values : dict of str to float
        Tuned parameters by layout name (``"phi.k11"``).
    best_F, best_opi : float
        Fitness and normalised OPI of the result.
    start_opi : float
        OPI of the starting preset itself (1 when it is also the reference),
        simulated even if the stability check refuses it.
    start_verdict : str
        ``"ok"`` or why the GA would penalise the starting preset.
    start_terms, best_terms : dict
        Raw eq. (28) terms ``{scenario: {unit: {"uabs", "usqr", "itae"}}}``
        (each summed over the scenario's cases).
    normalisers : dict
        The reference controller's terms, same layout.
    history : list of dict
        One entry per generation: generation, n_eval, best_F, best_opi,
        n_unstable, n_diverged.
    penalties : list of tuple
        ``(generation, index, reason)`` of every penalised candidate.
    generation : int
        Generations completed.
    interrupted : bool
        The run stopped early (Ctrl-C); resume it from ``checkpoint``.
    feasible : bool
        The result is a feasible (stable, non-diverging) candidate.
    stability : list of dict or None
        :func:`iadrc.analysis.check_preset` of the result (IADRC), ``to_dict`` form.
    front : list of dict or None
        Pareto mode: the feasible non-dominated candidates (itae, usqr, opi, values).
    start_point : tuple of float or None
        Pareto mode: (ITAE, USQR) objectives of the starting preset.
    provenance : dict
        What is written into the output preset.
    checkpoint, out : Path or None
        Files written.
    files : list of Path
        Every output file written.
    campaign : dict or None
        Risk-aware tuning: the campaign, the measure, and the start's and the
        result's failure shares and per-draw OPIs (``inf`` for a failed draw).
    """

    config: TuneConfig
    preset: Preset | None
    values: dict[str, float]
    best_F: float
    best_opi: float
    start_opi: float
    start_verdict: str
    start_terms: dict[str, dict[str, dict[str, float]]]
    best_terms: dict[str, dict[str, dict[str, float]]]
    normalisers: dict[str, dict[str, dict[str, float]]]
    history: list[dict[str, Any]]
    penalties: list[tuple[int, int, str]]
    generation: int
    interrupted: bool
    feasible: bool
    stability: list[dict[str, Any]] | None = None
    front: list[dict[str, Any]] | None = None
    start_point: tuple[float, float] | None = None
    provenance: dict[str, Any] = field(default_factory=dict)
    checkpoint: Path | None = None
    out: Path | None = None
    files: list[Path] = field(default_factory=list)
    campaign: dict[str, Any] | None = None


# ---------------------------------------------------------------------------
# setup
# ---------------------------------------------------------------------------
@dataclass
class _Setup:
    config: TuneConfig
    scenarios: tuple[Scenario, ...]
    start: Preset
    weights: OPIWeights
    bounds: Bounds
    space: SearchSpace
    objective: Objective
    fingerprint: dict[str, Any]


def _units(units: Any) -> tuple[str, ...]:
    if isinstance(units, str):
        units = tuple(u.strip() for u in units.split(",") if u.strip())
    units = tuple(units)
    if not units:
        raise config_error("units", units, f"a non-empty subset of {list(SCORED_CHANNELS)}")
    for u in units:
        if u not in SCORED_CHANNELS:
            raise config_error("units", u, f"units among {list(SCORED_CHANNELS)}")
    if len(set(units)) != len(units):
        raise config_error("units", ",".join(units), "each unit at most once")
    return tuple(u for u in SCORED_CHANNELS if u in units)


def _weights(w: Any) -> OPIWeights:
    if w is None:
        return OPIWeights()
    if isinstance(w, OPIWeights):
        return w
    p = Path(w)
    if not p.is_file():
        raise config_error("weights", str(w), "an existing TOML file of [opi.<unit>] tables")
    import tomllib

    try:
        return OPIWeights.from_toml(p)
    except tomllib.TOMLDecodeError as exc:
        raise config_error("weights", str(w), f"a valid TOML file ({exc})") from None


def _digest(obj: Any) -> str:
    return hashlib.sha256(repr(obj).encode()).hexdigest()[:16]


def prepare(config: TuneConfig) -> _Setup:
    """Validate a configuration and build its objective (runs the reference controller once).

    Raises
    ------
    ConfigError
        For any invalid setting, naming it.
    """
    config = _validated(config)
    if config.tasks:
        return _prepare_tasks(config)
    spec = controller_kind(config.controller, "tune")
    units = config.units
    risk = RiskMeasure(config.risk, config.alpha)
    plan = _campaign_plan(config)
    scenarios = plan.scenarios if plan is not None else _scenarios(
        "tracking" if config.scenario is None else config.scenario)
    conditions = plan.conditions if plan is not None else load_conditions(config.conditions)
    vehicle = plan.vehicle if plan is not None else load_vehicle(config.vehicle)
    # the candidates are made for the vehicle they fly (the ideal world flies the
    # scenario's plant, Table A: the paper vehicle), and so is the tuned preset
    start = as_preset(config.preset)
    start = replace(start, vehicle=defaults.VEHICLE if conditions.is_ideal else vehicle.name)
    start.require(config.controller)
    xy = [u for u in units if u in POSITION_CHANNELS]
    if xy:
        if spec.per_channel:    # a whole-vehicle kind's x-y gains are in its own table
            start.require("position")
        flat = [sc for sc in scenarios if not sc.position_loop]
        if flat:
            raise config_error("units", ",".join(units),
                               f"units x, y only on scenarios that fly the position loop "
                               f"(position_loop = true, as trajectory); {flat[0].name!r} does not")
    pos_ctrl = start.position.controller if start.position is not None else "nlpid"
    weights = _weights(config.weights)
    bounds, space, moved = _search_space(config, units, pos_ctrl, conditions, vehicle)
    reference = None
    if config.normalise is not None:
        rk, rp = config.normalise
        controller_kind(rk, "tune", "normalise")
        reference = (rk, as_preset(rp))
        reference[1].require(rk)
    sim_bounds = _tightest([sc.bounds for sc in scenarios])
    if plan is None:
        # over a campaign a run fails exactly when the campaign calls it failed: the
        # scenario's limits, not the bounds file's tighter early-stopping ones
        sim_bounds = bounds.sim_bounds(sim_bounds)
    objective = Objective(
        config.controller, start, scenarios, space, weights, sim_bounds,
        reference=reference, pareto=config.pareto,
        conditions=conditions, vehicle=vehicle, campaign=plan, risk=risk,
        requirement=_requirement(config, plan))
    if moved:
        # boxes made around the paper vehicle's gains need not hold a design for another
        # airframe: widened where it lies outside, so the seed individual is the start itself
        space = objective.space = space.containing(objective.base_row[space.slots])
    ref_kind, ref_preset = objective.reference
    n_steps = round(objective.duration / objective.T)
    nsub = round(objective.T / objective.h)
    inner = float(np.max(itd_work(objective.base_row[None, :])))
    runs = config.population * objective.runs_per_candidate * config.generations
    draws = "" if plan is None else f" x {objective.n_draws} draws"
    budget.check(f"tuning ({config.generations} generations x {config.population} candidates x "
                 f"{len(objective.cases)} cases{draws})",
                 substeps=runs * n_steps * (nsub + inner))
    fingerprint = {
        "controller": config.controller,
        "scenario": [sc.name for sc in scenarios],
        "scenario_digest": [sc.digest() for sc in scenarios],
        "units": list(units),
        "population": config.population,
        "seed": config.seed,
        "weights": objective.weights.to_dict(),
        "bounds": {b.name: b.to_dict() for b in space.params},
        "limits": {k: getattr(sim_bounds, k) for k in
                   ("altitude_min", "altitude_max", "speed_max", "tilt_max_deg")},
        "start_digest": _digest(start.to_dict()),
        "normalise": f"{ref_kind}:{ref_preset.name}",
        "normalise_digest": _digest(ref_preset.to_dict()),
        "pareto": bool(config.pareto),
    }
    if not objective.conditions.is_ideal:   # fingerprints of ideal runs stay as they were
        fingerprint["conditions_digest"] = _digest(objective.conditions.to_dict())
        fingerprint["vehicle_digest"] = _digest(objective.vehicle.to_dict())
    if plan is not None:
        fingerprint["campaign_digest"] = plan.digest
        fingerprint["risk"] = risk.label
    if objective.requirement is not None:
        fingerprint["requirement"] = objective.requirement.text
    return _Setup(config, scenarios, start, weights, bounds, space, objective, fingerprint)


def _search_space(config: TuneConfig, units: tuple[str, ...], pos_ctrl: str,
                  conditions: Conditions, vehicle: Vehicle) -> tuple[Bounds, SearchSpace, bool]:
    """The boxes and the GA's variables; whether the packaged boxes were moved onto the vehicle.

    Also checks the GA's memory (pymoo's survival compares candidates pairwise: about
    a population^2 matrix of doubles).
    """
    bounds = config.bounds if isinstance(config.bounds, Bounds) else load_bounds(config.bounds)
    moved = config.bounds is None and not conditions.is_ideal and vehicle.name != defaults.VEHICLE
    if moved:
        # the packaged boxes are the paper vehicle's: moved onto the vehicle flown
        bounds = bounds.for_vehicle(vehicle)
    space = SearchSpace(config.controller, bounds.for_kind(config.controller, units, pos_ctrl),
                        pos_ctrl)
    budget.check(f"a GA with a population of {config.population}",
                 memory_bytes=16.0 * float(config.population) ** 2,
                 memory_hint="use a smaller --population")
    return bounds, space, moved


def _validated(config: TuneConfig) -> TuneConfig:
    """The settings every tuning run checks first; the units as a tuple."""
    controller_kind(config.controller, "tune")
    validate.integer("population", config.population, 4, 100_000)
    validate.integer("generations", config.generations, 1)
    validate.integer("seed", config.seed, 0, 2**32 - 1)
    RiskMeasure(config.risk, config.alpha)
    if config.T is not None and not config.tasks:
        raise config_error("T", config.T, "unset unless tasks (a scenario sets its own T)")
    return replace(config, units=_units(config.units))


def _prepare_tasks(config: TuneConfig) -> _Setup:
    """:func:`prepare` for ``tasks``: the objective of :mod:`iadrc.tune.tasks`."""
    from .tasks import TaskObjective

    for key, default in (("scenario", None), ("campaign", None), ("weights", None),
                         ("normalise", None), ("pareto", False), ("requirement", None),
                         ("risk", "mean"), ("alpha", 0.9)):
        value = getattr(config, key)
        if value != default:
            shown = value if isinstance(value, str | Path | bool) else type(value).__name__
            raise config_error(key, shown, "unset with tasks (the tasks set the scenarios, "
                               "the world's draws and the score)")
    conditions = load_conditions(config.conditions)
    vehicle = load_vehicle(config.vehicle)
    T = vehicle.period(None if config.T is None else validate.control_period("T", config.T))
    start = as_preset(config.preset)
    start = replace(start, vehicle=defaults.VEHICLE if conditions.is_ideal else vehicle.name)
    start.require(config.controller)
    if controller_kind(config.controller, "tune").per_channel:   # the tasks fly the x-y loop
        start.require("position")
    pos_ctrl = start.position.controller if start.position is not None else "nlpid"
    bounds, space, moved = _search_space(config, config.units, pos_ctrl, conditions, vehicle)
    objective = TaskObjective(config.controller, start, space, vehicle, conditions, T)
    if moved:
        space = objective.space = space.containing(objective.base_row[space.slots])
    substeps = sum(f.scenario.n_cases * round(f.scenario.duration / f.scenario.h)
                   for f in objective.flights)
    budget.check(f"tuning on the tasks ({config.generations} generations x "
                 f"{config.population} candidates x {len(objective.cases)} runs)",
                 substeps=config.population * config.generations * substeps)
    fingerprint = {
        "controller": config.controller,
        "tasks": [f.key for f in objective.flights],
        "scenario_digest": [f.scenario.digest() for f in objective.flights],
        "T": objective.T,
        "units": list(config.units),
        "population": config.population,
        "seed": config.seed,
        "bounds": {b.name: b.to_dict() for b in space.params},
        "start_digest": _digest(start.to_dict()),
        "scales": objective.normalisers,
        "conditions_digest": _digest(conditions.to_dict()),
        "vehicle_digest": _digest(vehicle.to_dict()),
    }
    scenarios = tuple(f.scenario for f in objective.flights)
    return _Setup(config, scenarios, start, OPIWeights(), bounds, space,
                  objective, fingerprint)  # type: ignore[arg-type]


def _requirement(config: TuneConfig, plan: Any) -> Any:
    """The requirement the GA scores (None: the OPI)."""
    if config.requirement is None:
        return None
    if plan is None:
        raise config_error("requirement", config.requirement, "unset without --campaign (a "
                           "requirement's robustness is scored over a campaign's draws)")
    reqs = {r.name: r for r in plan.requirements}
    if config.requirement not in reqs:
        raise config_error("requirement", config.requirement,
                           f"a requirement of the campaign, one of {list(reqs)}")
    return reqs[config.requirement]


def _campaign_plan(config: TuneConfig) -> Any:
    """The campaign's plan (all its draws), or None without ``campaign``."""
    if config.campaign is None:
        return None
    from ..campaign import load_campaign, make_plan

    for key, default in (("scenario", None), ("conditions", "ideal"), ("vehicle", "paper")):
        value = getattr(config, key)
        if value != default:
            shown = value if isinstance(value, str | Path) else type(value).__name__
            raise config_error(key, shown, f"unset with --campaign (the campaign names its {key})")
    return make_plan(load_campaign(config.campaign))


def _scenarios(spec: Any) -> tuple[Scenario, ...]:
    if isinstance(spec, str):
        spec = [s.strip() for s in spec.split(",") if s.strip()]
    elif isinstance(spec, Path | Scenario):
        spec = [spec]
    spec = list(spec)
    if not spec:
        raise config_error("scenario", "", "one or more scenario names or files")
    return tuple(load_scenario(s) for s in spec)


def _tightest(bounds: list) -> Any:
    from ..sim import SimBounds

    return SimBounds(
        altitude_min=max(b.altitude_min for b in bounds),
        altitude_max=min(b.altitude_max for b in bounds),
        speed_max=min(b.speed_max for b in bounds),
        tilt_max_deg=min(b.tilt_max_deg for b in bounds),
    )


class _SeededSampling(Sampling):
    """Latin hypercube of ``n - 1`` points plus the seed individual ``x_start``."""

    def __init__(self, x_start: np.ndarray) -> None:
        super().__init__()
        self.x_start = np.asarray(x_start, dtype=float)

    def _do(self, problem, n_samples, *args, random_state=None, **kwargs):
        lhs = LatinHypercubeSampling()._do(problem, n_samples - 1, random_state=random_state)
        return np.vstack([self.x_start[None, :], lhs])


def _algorithm(setup: _Setup):
    sp = setup.space
    x_start = sp.encode(setup.objective.base_row[sp.slots][None, :])[0]
    sampling = _SeededSampling(x_start)
    n = setup.config.population
    algo = NSGA2(pop_size=n, sampling=sampling) if setup.config.pareto else GA(
        pop_size=n, sampling=sampling, eliminate_duplicates=True)
    problem = Problem(n_var=sp.n_var, n_obj=2 if setup.config.pareto else 1, xl=sp.xl, xu=sp.xu)
    algo.setup(problem, termination=NoTermination(), seed=setup.config.seed, verbose=False)
    return algo


def default_checkpoint(out: str | Path) -> Path:
    """Checkpoint path of an output preset: ``<out>.ckpt`` beside it."""
    out = Path(out)
    return out.with_name(out.name + ".ckpt")


# ---------------------------------------------------------------------------
# the run
# ---------------------------------------------------------------------------
def _check_fingerprint(saved: dict[str, Any], now: dict[str, Any]) -> None:
    for key, v in now.items():
        if saved.get(key) != v:
            raise config_error(
                f"resume.{key}", v,
                f"the value the checkpoint was made with ({saved.get(key)!r}); "
                "resume with the same settings (only --generations may change)",
            )


def _best(algo, pareto: bool) -> Any:
    """The best individual of the algorithm (Pareto: the feasible front member of least OPI)."""
    opt = algo.opt
    if not pareto:
        return opt[0]
    ok = [ind for ind in opt if ind.get("reason") == "ok"]
    pool = ok or list(opt)
    return min(pool, key=lambda ind: (float(ind.get("opi")), float(ind.F[0])))


def tune(
    config: TuneConfig,
    out: str | Path | None = None,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    progress: bool | ProgressBar = True,
    on_generation: Callable[[GenerationInfo], None] | None = None,
) -> TuneResult:
    """Tune one controller kind with pymoo's GA (or NSGA-II) on the OPI of eq. (28).

    Parameters
    ----------
    config : TuneConfig
        The run's settings.
    out : str or Path, optional
        Output preset TOML (plus ``<stem>.json``: history and penalties; in
        the Pareto mode ``<stem>.pareto.csv`` and ``<stem>.pareto.png``).
        None: write nothing but the checkpoint.
    checkpoint : str or Path, optional
        Checkpoint file, saved after every generation (default
        ``<out>.ckpt``; none when both are None).
    resume : bool
        Continue from ``checkpoint`` (which must exist and match ``config``;
        ``generations`` may be larger than when it was written).
    progress : bool or ProgressBar
        Draw the progress bar on stderr (or use the one given).
    on_generation : callable, optional
        Called with a :class:`GenerationInfo` after each generation is saved;
        raising ``KeyboardInterrupt`` there stops the run like Ctrl-C.

    Returns
    -------
    TuneResult
        ``interrupted`` is True when the run was stopped early; its
        checkpoint then holds the last complete generation.

    Raises
    ------
    ConfigError
        Invalid settings, a reference controller that cannot normalise the
        OPI, a missing or mismatching checkpoint on resume.
    """
    setup = prepare(config)
    config = setup.config
    obj = setup.objective
    ckpt = Path(checkpoint) if checkpoint is not None else (
        default_checkpoint(out) if out is not None else None)
    if resume:
        if ckpt is None:
            raise config_error("resume", None, "a checkpoint path (give --out or --checkpoint)")
        state = load_checkpoint(ckpt, TUNING_ENTRIES)
        _check_fingerprint(state["fingerprint"], setup.fingerprint)
        algo = state["algorithm"]
        gen = int(state["generation"])
        history = list(state["history"])
        penalties = list(state["penalties"])
        n_eval = int(state["n_eval"])
        if config.generations < gen:
            raise config_error("generations", config.generations,
                               f"at least the {gen} generations the checkpoint already holds")
    else:
        algo = _algorithm(setup)
        gen, history, penalties, n_eval = 0, [], [], 0
    bar = progress if isinstance(progress, ProgressBar) else ProgressBar(
        config.generations, start=gen, label=f"tune {config.controller}", enabled=bool(progress))
    problem = algo.problem
    interrupted = False
    saved = gen
    try:
        while gen < config.generations:
            pop = algo.ask()
            ev = obj.evaluate(pop.get("X"))
            F = ev.F if config.pareto else ev.F[:, None]
            Evaluator().eval(StaticProblem(problem, F=F), pop)
            pop.set("opi", ev.opi)
            pop.set("terms", ev.terms)
            pop.set("reason", np.array(ev.reasons, dtype=object))
            pop.set("fail_share", ev.fail_share)
            pop.set("per_draw", ev.per_draw)
            algo.tell(infills=pop)
            gen += 1
            n_eval += len(pop)
            pen = ev.penalised
            penalties.extend((gen, int(i), ev.reasons[i]) for i in np.flatnonzero(pen))
            entry = _history_entry(gen, n_eval, _best(algo, config.pareto), ev,
                                   obj.campaign is not None)
            history.append(entry)
            if ckpt is not None:
                save_checkpoint(ckpt, {
                    "fingerprint": setup.fingerprint, "algorithm": algo, "generation": gen,
                    "history": history, "penalties": penalties, "n_eval": n_eval,
                })
            saved = gen
            bar.update(gen, entry["best_opi"], len(pop), obj.score_name)
            if on_generation is not None:
                on_generation(GenerationInfo(gen, config.generations, entry["best_F"],
                                             entry["best_opi"], n_eval, ckpt))
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()

    start_ev = obj.evaluate_rows(obj.base_row[None, :], check_stability=False)
    start_terms = obj.terms_dict(start_ev.terms[0])
    common: dict[str, Any] = dict(
        config=config, normalisers=obj.normalisers, history=history, penalties=penalties,
        start_opi=float(start_ev.opi[0]), start_verdict=start_ev.reasons[0],
        start_terms=start_terms, checkpoint=ckpt,
    )
    if interrupted:
        # report what the checkpoint holds: the generations completed AND saved
        common["history"] = history = history[:saved]
        common["penalties"] = [p for p in penalties if p[0] <= saved]
        last = history[-1] if history else {"best_F": math.inf, "best_opi": math.inf}
        return TuneResult(preset=None, values={}, best_F=last["best_F"],
                          best_opi=last["best_opi"], best_terms={}, generation=saved,
                          interrupted=True, feasible=False, **common)

    best = _best(algo, config.pareto)
    values = setup.space.values(best.X)
    feasible = best.get("reason") == "ok"
    best_terms = obj.terms_dict(np.asarray(best.get("terms")))
    front = _front(algo, setup) if config.pareto else None
    result = TuneResult(
        preset=None, values=values, best_F=float(best.F[0]), best_opi=float(best.get("opi")),
        best_terms=best_terms, generation=gen, interrupted=False, feasible=feasible,
        front=front, **common,
    )
    if config.pareto:
        result.start_point = obj.pareto_point(start_ev.terms[0])
    result.campaign = _campaign_record(obj, start_ev, best)
    if feasible:
        name = config.name or "tuned"
        tuned = preset_with(setup.start, config.controller, values, name=name)
        result.stability = _stability(tuned, setup) if config.controller == "iadrc" else None
        result.provenance = _provenance(setup, result, best.get("reason"))
        result.preset = replace(tuned, description=_description(setup, result))
        if out is not None:
            result.out = Path(out)
            result.files = _write_outputs(result, setup, Path(out))
    return result


def _history_entry(gen: int, n_eval: int, best: Any, ev: Any, campaign: bool) -> dict[str, Any]:
    """One generation's line of the history (with a campaign: the best's failure share)."""
    entry = {
        "generation": gen,
        "n_eval": n_eval,
        "best_F": float(best.F[0]),
        "best_opi": float(best.get("opi")),
        "n_unstable": int(sum(r.startswith("unstable") for r in ev.reasons)),
        "n_diverged": int(sum(r.startswith("diverged") for r in ev.reasons)),
    }
    if campaign:
        entry["best_fail_share"] = float(best.get("fail_share"))
    return entry


def _campaign_record(obj: Objective, start_ev: Any, best: Any) -> dict[str, Any] | None:
    """The campaign entry of a result (None without a campaign)."""
    plan = obj.campaign
    if plan is None:
        return None
    return {
        "name": plan.spec.name,
        "digest": plan.digest,
        "seed": plan.spec.seed,
        "draws": obj.n_draws,
        "risk": obj.risk.kind,
        "alpha": obj.risk.alpha if obj.risk.kind == "cvar" else None,
        "failed_draw_opi": f"{FEASIBLE_CAP:g} (2 - share of the draw flown)",
        "start_fail_share": float(start_ev.fail_share[0]),
        "final_fail_share": float(best.get("fail_share")),
        "start_per_draw": [float(v) for v in start_ev.per_draw[0]],
        "final_per_draw": [float(v) for v in best.get("per_draw")],
    }


def _front(algo, setup: _Setup) -> list[dict[str, Any]]:
    rows = []
    for ind in algo.opt:
        if ind.get("reason") != "ok":
            continue
        rows.append({"itae": float(ind.F[0]), "usqr": float(ind.F[1]),
                     "opi": float(ind.get("opi")), "values": setup.space.values(ind.X)})
    rows.sort(key=lambda r: (r["itae"], r["usqr"]))
    return rows


def _stability(preset: Preset, setup: _Setup) -> list[dict[str, Any]]:
    obj = setup.objective
    flown = obj.plant if obj.conditions.is_ideal else obj.vehicle.to_params()
    checks = check_preset(preset, T=obj.T, plant=flown, sector=True)
    keys = ("unit", "stable", "closed_loop_radius", "observer_radius", "wn", "zeta",
            "routh_hurwitz_ok", "controller_hurwitz_ok")
    return [{k: s.to_dict()[k] for k in keys} for s in checks]


def _description(setup: _Setup, res: TuneResult) -> str:
    c = setup.config
    mode = ("NSGA-II (ITAE, USQR), least-OPI front member" if c.pareto else
            "GA on the task score (iadrc.tune.tasks)" if c.tasks else "GA on the OPI")
    if res.campaign is not None:
        mode = (f"GA on the {setup.objective.risk.label} of the {setup.objective.score_name} "
                f"over the "
                f"{res.campaign['draws']} draws of campaign {res.campaign['name']!r}")
    return (f"{c.controller} gains tuned by iadrc tune ({mode}) on "
            f"{'+'.join(setup.objective.scenario_names)}: "
            f"{setup.objective.score_name} {res.best_opi:.4g} vs {res.start_opi:.4g} for the start "
            f"({setup.start.name}); other sections as in {setup.start.name}")


def _provenance(setup: _Setup, res: TuneResult, reason: str) -> dict[str, Any]:
    c = setup.config
    ref_kind, ref_preset = setup.objective.reference
    algo = ("pymoo NSGA2 on (ITAE, USQR)" if c.pareto else
            "pymoo GA on the task score" if c.tasks else "pymoo GA on the OPI")
    return {
        "tool": "iadrc tune",
        "iadrc_version": __version__,
        "pymoo_version": pymoo.__version__,
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "controller": c.controller,
        "algorithm": f"{algo} (SBX, polynomial mutation, tournament; defaults of pymoo)",
        "scenario": "+".join(setup.objective.scenario_names),
        "conditions": setup.objective.conditions.name,
        "vehicle": (setup.objective.vehicle.name if not setup.objective.conditions.is_ideal
                    else "scenario plant"),
        "cases": list(setup.objective.case_labels),
        "units": list(c.units),
        "seed": c.seed,
        "population": c.population,
        "generations": res.generation,
        "evaluations": res.history[-1]["n_eval"] if res.history else 0,
        "start_preset": setup.start.name,
        "normalised_by": f"{ref_kind}:{ref_preset.name}",
        "start_opi": res.start_opi,
        "start_verdict": res.start_verdict,
        "final_opi": res.best_opi,
        "bounds_file": setup.bounds.source,
        "bounds": {b.name: [float(b.lower), float(b.upper), b.scale]
                   for b in setup.space.params},
        "weights": (None if setup.objective.weights is None
                    else setup.objective.weights.to_dict()),
        **({"tasks": True, "T": setup.objective.T} if c.tasks else {}),
        "final_terms": res.best_terms,
        "start_terms": res.start_terms,
        "normalisers": res.normalisers,
        "stable": None if res.stability is None else all(s["stable"] for s in res.stability),
        "stability": None if res.stability is None else {
            s["unit"]: {"stable": bool(s["stable"]), "radius": s["closed_loop_radius"]}
            for s in res.stability},
        "verdict": reason,
        **({} if res.campaign is None else {"campaign": {
            k: v for k, v in res.campaign.items() if not k.endswith("per_draw")}}),
    }


# ---------------------------------------------------------------------------
# output files
# ---------------------------------------------------------------------------
def _write_outputs(res: TuneResult, setup: _Setup, out: Path) -> list[Path]:
    from . import output

    if res.preset is None:
        raise ValueError("no tuned preset to write (the run found no feasible candidate)")
    # the sidecar JSON and the front first, the preset last: an interruption can
    # leave a report without its preset, never a preset without its report
    files = [output.write_report(out.with_suffix(".json"), res)]
    if res.front is not None:
        files.extend(output.write_front(out, res, setup.space.names))
    files.insert(0, output.write_preset(out, res.preset, setup.config.controller,
                                        res.provenance, setup.start))
    return files
