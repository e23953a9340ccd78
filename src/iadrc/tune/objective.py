"""The tuner's objective: a whole population scored in ONE batched simulation.

:class:`Objective` turns a matrix of GA variables (one row per candidate)
into controller parameter rows, rejects candidates whose discrete closed loop
the stability check refuses (IADRC only), simulates every remaining candidate
on every selected case of the tuning scenario(s) in one
:func:`iadrc.sim.simulate` call (run ``i * n_cases + c`` is candidate ``i``
on case ``c``), and scores each with the OPI of eq. (28).

The OPI (eq. 28) of a candidate
-------------------------------
For each scenario s and tuned unit j (z, phi, theta, psi), each term is summed
over the selected cases of s, i.e. over the candidate's runs of that
scenario, so a unit is scored both when its own reference moves and when it
must hold while another one moves (coupling):

* ``ITAE_sj = sum_cases int t |r_j - y_j| dt`` (m s^2 or rad s^2);
* ``USQR_sj``, ``UABS_sj``: the same sums of ``int u_j^2 dt``, ``int |u_j| dt``
  with ``u_j`` the APPLIED WRENCH channel of the unit (thrust deviation
  ``f_t - m g`` in N for z, torques in N m for the angles), as in
  :mod:`iadrc.sim.signals` (:func:`iadrc.sim.signals.effort`), so that the three
  controller kinds are scored in the same physical units.

Each term is divided by the same term of a reference controller on the same
scenario (by default the starting preset), the weighted sum uses
:class:`iadrc.metrics.OPIWeights` restricted to the tuned units (their unit
weights rescaled to sum to 1), and the OPI is the MEAN over the scenarios of
these per-scenario OPIs (every scenario equally important, whatever the size
of its signals). The reference therefore scores exactly 1, and a candidate's
OPI is "how much better than the reference", weighted by relative importance.
The integrals are :func:`iadrc.metrics.opi_terms` and each per-scenario sum is
:func:`iadrc.metrics.opi`: nothing is re-implemented here.

Several scenarios are batched into the same call, so they must share the
duration, T, h, the position loop and the nominal plant (the controllers'
model). Every controller here (candidates and the reference) runs the x-y
position loop exactly when the scenarios do (``position_loop = true``, as in
``trajectory``): it derives the phi and theta references, as in the study.

Penalties (finite, never NaN)
-----------------------------
The GA minimises a fitness ``F``: the OPI for a feasible candidate (capped at
:data:`FEASIBLE_CAP`), otherwise a penalty above every feasible value, ordered
so that "less bad" is better:

* **diverged** (some case stopped with a status other than ``ok``, or a term
  is not finite): ``F = DIVERGED_BASE (2 - s)`` with ``s`` in [0, 1] the mean
  fraction of the run its cases survived, so ``F`` is in ``[1e6, 2e6]``;
* **unstable** (IADRC: :func:`iadrc.analysis.check_unit` refuses a tuned unit;
  the candidate is not simulated): ``F = UNSTABLE_BASE + 1e6 (1 - 1/rho)``
  with ``rho >= 1`` the largest closed-loop spectral radius over its units, so
  ``F`` is in ``[2e6, 3e6]`` (3e6 for an infinite or undefined radius).

Every penalised candidate gets a reason (``"unstable: theta closed-loop
radius 1.0002"``, ``"diverged: case tracking/phi tilt_limit at 3.42 s"``).

Over a campaign (risk-aware tuning)
-----------------------------------
With ``campaign`` (a :class:`iadrc.campaign.plan.Plan`), every candidate flies
every draw of the campaign: run ``(i * D + d) * n_cases + c`` is candidate
``i`` on draw ``d`` (the draw's vehicle and conditions, as
:meth:`~iadrc.campaign.plan.Plan.world` makes them) and case ``c``, with the
campaign's own run id (:meth:`~iadrc.campaign.plan.Plan.run_id`): the same
noise for every candidate of every generation (common random numbers), and
exactly the runs ``iadrc campaign`` flies for that draw. The OPI of each draw
is the one above (the same fixed ideal-world normalisers, capped at
:data:`FEASIBLE_CAP`); a draw on which any case stopped scores
:func:`failed_draw_score` (1e5 to 2e5, less the longer it flew), and the
candidate's OPI and fitness are the risk measure (:mod:`iadrc.tune.risk`) of
its per-draw OPIs, so failed draws are penalised by their share. A candidate
that fails EVERY draw is diverged (``F`` in ``[1e6, 2e6]`` as above); the
controllers are built for the campaign's nominal vehicle and are not told the
drawn one.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..analysis import check_unit, plant_gain
from ..conditions import Conditions, Vehicle, load_conditions, load_vehicle
from ..control import build_controller, pack_params, param_layout
from ..defaults import OPI_TERM_WEIGHTS, OPI_UNIT_WEIGHT
from ..defaults import VEHICLE as PAPER_VEHICLE
from ..errors import config_error
from ..metrics import OPI_TERMS, OPIWeights, opi, opi_terms
from ..presets import Preset
from ..requirements import Requirement, evaluate, series_needed, to_unit
from ..scenarios import Scenario
from ..sim import STATUS_NAMES, SimBounds, simulate
from ..sim.rng import derive_seed
from ..sim.signals import effort, output, reference
from ..vocab import POSITION_CHANNELS, UNIT_CHANNELS
from .risk import RiskMeasure, risk_of
from .space import SearchSpace

__all__ = [
    "FEASIBLE_CAP",
    "DIVERGED_BASE",
    "UNSTABLE_BASE",
    "MAX_BATCH_RUNS",
    "Evaluation",
    "failed_draw_score",
    "Objective",
    "restrict_weights",
    "select_cases",
    "stability_slots",
    "unit_stability",
    "unstable_fitness",
]

#: Feasible OPIs are capped here (a candidate 1e5 times worse than the reference).
FEASIBLE_CAP = 1.0e5
#: Diverged candidates score in ``[DIVERGED_BASE, 2 DIVERGED_BASE]``.
DIVERGED_BASE = 1.0e6
#: Candidates refused by the stability check score in ``[UNSTABLE_BASE, UNSTABLE_BASE + 1e6]``.
UNSTABLE_BASE = 2.0e6
#: Largest number of runs simulated in one call (a campaign's candidates are split to fit).
MAX_BATCH_RUNS = 1024


def failed_draw_score(survived: np.ndarray) -> np.ndarray:
    """The OPI a failed draw enters the risk measure with: ``FEASIBLE_CAP (2 - s)``.

    ``survived`` (any shape) is the mean over the draw's cases of the share of
    the run flown before it stopped (1 for a case that flew to the end), so a
    failed draw scores between 1e5 (it nearly made it) and 2e5 (every case
    stopped at once): above any flown draw (whose OPI is capped at
    :data:`FEASIBLE_CAP`), and less bad the longer it flew, so that two
    candidates whose risk measure is all failed draws still differ.
    """
    return FEASIBLE_CAP * (2.0 - np.clip(np.asarray(survived, dtype=float), 0.0, 1.0))


def restrict_weights(weights: OPIWeights, units: tuple[str, ...]) -> OPIWeights:
    """The OPI weights of ``units`` only, unit weights rescaled to sum to 1.

    A position axis (x, y) that ``weights`` does not name gets the default
    weights of a unit (:data:`iadrc.defaults.OPI_UNIT_WEIGHT` of z, 0.25, and
    :data:`iadrc.defaults.OPI_TERM_WEIGHTS`) before the rescaling, so that
    ``--units x,y`` needs no weights file.

    Raises
    ------
    ConfigError
        If ``weights`` misses one of the four units of ``units``, or gives no
        unit of ``units`` a positive weight.
    """
    missing = [u for u in units if u not in weights.unit and u not in POSITION_CHANNELS]
    if missing:
        raise config_error(f"opi.{missing[0]}", "<missing>", "a weight for every tuned unit")
    unit = {u: weights.unit.get(u, OPI_UNIT_WEIGHT["z"]) for u in units}
    terms = {u: dict(weights.terms.get(u, OPI_TERM_WEIGHTS)) for u in units}
    total = sum(unit.values())
    if not total > 0:
        raise config_error("opi.weight", unit, "a positive weight for at least one tuned unit")
    return OPIWeights(unit={u: w / total for u, w in unit.items()}, terms=terms)


def select_cases(scenario: Scenario, units: tuple[str, ...]) -> tuple[int, ...]:
    """Indices of the cases to run when tuning ``units``.

    When every tuned unit names a case of the scenario (as in ``tracking``,
    whose cases are ``z, phi, theta, psi``) and not all units are tuned, only
    those cases are run; otherwise all cases.
    """
    names = scenario.case_names
    if set(units) != set(UNIT_CHANNELS) and all(u in names for u in units):
        return tuple(names.index(u) for u in units)
    return tuple(range(len(names)))


@dataclass
class Evaluation:
    """Scores of a batch of candidates.

    Attributes
    ----------
    F : numpy.ndarray, shape (n,) or (n, 2)
        Fitness to minimise: OPI (or, for the Pareto mode, the normalised
        weighted ITAE and USQR) or a penalty; always finite.
    opi : numpy.ndarray, shape (n,)
        OPI of eq. (28), normalised; ``inf`` when penalised.
    terms : numpy.ndarray, shape (n, n_scenarios, n_units, 3)
        Raw eq. (28) terms per scenario and tuned unit, in the order of
        :data:`iadrc.metrics.OPI_TERMS` (uabs, usqr, itae), summed over the
        scenario's cases; NaN when not simulated.
    reasons : list of str
        ``"ok"`` or why the candidate was penalised.
    n_runs : int
        Simulated runs (candidates that passed the stability check x cases
        x draws).
    per_draw : numpy.ndarray, shape (n, D)
        The OPI of each draw (``inf`` where a case of the draw stopped, NaN
        when not simulated); ``D = 1`` without a campaign.
    fail_share : numpy.ndarray, shape (n,)
        Share of the draws on which a case stopped (NaN when not simulated).

    With a campaign, ``opi`` is the risk measure of the per-draw OPIs and
    ``terms`` the mean over the draws that flew to the end.
    """

    F: np.ndarray
    opi: np.ndarray
    terms: np.ndarray
    reasons: list[str]
    n_runs: int
    per_draw: np.ndarray
    fail_share: np.ndarray

    @property
    def penalised(self) -> np.ndarray:
        """Boolean mask (n,) of penalised candidates."""
        return np.array([r != "ok" for r in self.reasons], dtype=bool)


class Objective:
    """Batched evaluation of candidate gains on one or more scenarios.

    Parameters
    ----------
    kind : {"iadrc", "lpid", "nlpid"}
        Controller kind.
    start : Preset
        Starting preset: every parameter not in ``space`` keeps its value.
    scenarios : Scenario or sequence of Scenario
        The tuning scenario(s); several must share duration, T, h, the
        position loop and the nominal plant (the controllers' model), and
        have distinct names. With the position loop, ``start`` (and the
        reference preset) need a ``[position]`` section.
    space : SearchSpace
        The tuned parameters.
    weights : OPIWeights
        Eq. (28) weights (restricted to the tuned units internally).
    sim_bounds : SimBounds
        Limits that stop a diverging run early.
    reference : tuple of (str, Preset), optional
        Controller kind and preset whose terms normalise the OPI (default
        ``(kind, start)``), always measured in the paper's ideal world (a
        fixed scale, which exists even when no controller survives
        ``conditions``). This differs from the study's normalisation
        (:func:`iadrc.study.opi_normalisers`: the LPID of the same preset per
        case, with a fallback for zero terms) on purpose: a tuner's normaliser
        must not depend on the candidates, so it is one fixed reference run and
        a zero term with a positive weight is refused.
    pareto : bool
        Fitness is ``(ITAE, USQR)`` (each the normalised, unit-weighted sum
        of eq. 28's ITAE or USQR terms, averaged over the scenarios) instead
        of the OPI.
    conditions : Conditions, optional
        The world of every run (default the ideal one). Outside it the
        candidates fly ``vehicle`` and case ``j`` of every candidate has the
        run id ``derive_seed(case label)``: the same noise for all of them.
    vehicle : Vehicle, optional
        The vehicle outside the ideal world (default ``"paper"``), also the
        controllers' plant model there.
    campaign : iadrc.campaign.plan.Plan, optional
        Fly every candidate on every draw of this campaign (risk-aware
        tuning, see the module docstring); ``scenarios``, ``conditions`` and
        ``vehicle`` must then be the campaign's.
    risk : RiskMeasure, optional
        The measure of the per-draw OPIs (default the mean); campaign only.
    requirement : iadrc.requirements.Requirement, optional
        Campaign only: instead of the OPI, the GA minimises ``risk`` of the
        per-draw loss ``-robustness`` of this requirement (the least over the
        draw's cases it judges, in its unit): ``worst`` maximises the
        robustness on the least favourable draw, ``cvar`` the mean of the
        worst ``1 - alpha`` share. A draw on which a run stopped scores like
        a failed draw of the OPI (:func:`failed_draw_score`).

    Attributes
    ----------
    cases : tuple of (int, int)
        ``(scenario index, case index)`` of every simulated case, in run order.
    normalisers : dict
        ``{scenario: {unit: {term: value}}}``, the reference's terms.

    Raises
    ------
    ConfigError
        If the scenarios cannot share one batch, if the reference controller
        does not run every case to the end (its terms cannot normalise the
        OPI), or if a term it leaves at zero has a positive weight.
    """

    def __init__(
        self,
        kind: str,
        start: Preset,
        scenarios: Scenario | tuple[Scenario, ...] | list[Scenario],
        space: SearchSpace,
        weights: OPIWeights,
        sim_bounds: SimBounds,
        reference: tuple[str, Preset] | None = None,
        pareto: bool = False,
        conditions: Conditions | None = None,
        vehicle: Vehicle | None = None,
        campaign: Any = None,
        risk: RiskMeasure | None = None,
        requirement: Requirement | None = None,
    ) -> None:
        scs = (scenarios,) if isinstance(scenarios, Scenario) else tuple(scenarios)
        _check_batchable(scs)
        if requirement is not None and campaign is None:
            raise config_error("requirement", requirement.name, "a requirement of a campaign "
                               "(--campaign): its robustness is scored over the draws")
        self.requirement = requirement
        if campaign is not None and pareto:
            raise config_error("pareto", True, "the weighted-sum GA when tuning over a campaign "
                               "(the Pareto mode scores one world)")
        self.campaign = campaign
        self.risk = risk if risk is not None else RiskMeasure()
        self.conditions = conditions if conditions is not None else load_conditions("ideal")
        self.vehicle = vehicle if vehicle is not None else load_vehicle("paper")
        self.kind = kind
        self.start = start
        self.scenarios = scs
        self.space = space
        self.units = space.units
        self.weights = restrict_weights(weights, self.units)
        self.sim_bounds = sim_bounds
        self.pareto = pareto
        first = scs[0]
        self.T, self.h, self.duration, self.plant = first.T, first.h, first.duration, first.plant
        # the x-y loop derives the phi, theta references exactly when the scenarios use it
        self.position_loop = first.position_loop
        self.cases = tuple((i, c) for i, sc in enumerate(scs) for c in select_cases(sc, self.units))
        self.case_labels = tuple(f"{scs[i].name}/{scs[i].case_names[c]}" for i, c in self.cases)
        self._case_ids = np.array([derive_seed(scs[i].name, scs[i].case_names[c])
                                   for i, c in self.cases], dtype=np.int64)
        self._scen_of_case = np.array([i for i, _ in self.cases])
        self.n_draws = 1 if campaign is None else int(campaign.n_draws)
        if campaign is not None:
            worlds = [campaign.world(g) for g in range(self.n_draws)]
            self._draw_vehicles = [w[0] for w in worlds for _ in self.cases]
            self._draw_conditions = [w[1] for w in worlds for _ in self.cases]
            self._draw_ids = np.array([campaign.run_id(g, scs[i].name, scs[i].case_names[c])
                                       for g in range(self.n_draws) for i, c in self.cases],
                                      dtype=np.int64)
        self.controller = build_controller(kind, start, **self._build_args)
        self.base_row = pack_params(kind, start, **self._build_args)
        refs = [scs[i].references()[c] for i, c in self.cases]
        self._refs = np.ascontiguousarray(np.stack(refs))
        self._x0 = np.ascontiguousarray(np.stack([scs[i].initial_states()[c]
                                                  for i, c in self.cases]))
        self._scheds = [scs[i].schedules()[c] for i, c in self.cases]
        #: per simulated case: whether the requirement judges it
        self._judged = np.array([requirement is not None and requirement.name in
                                 {r.name for r in campaign.spec.requirements_of(scs[i])}
                                 for i, _ in self.cases], dtype=bool)
        if requirement is not None and not self._judged.any():
            raise config_error("requirement", requirement.name, "a requirement that judges "
                               "a tuned case (of the campaign or of its scenarios)")
        # the nominal airframe flown: the normalisers' ideal runs and the hover thrust the
        # altitude effort is measured from (Table A's for the paper vehicle, as the scenario's
        # plant; another vehicle's own: its gains would not fly the paper's airframe)
        self._nominal = (self.plant if self.vehicle.name == PAPER_VEHICLE
                         or (self.conditions.is_ideal and self.campaign is None)
                         else self.vehicle.to_params())
        self._hover = self._nominal.hover_thrust
        inner = [u for u in self.units if u in UNIT_CHANNELS]
        # the stability check's true gains: the plant flown (the vehicle's outside the ideal
        # world, where the scenario's own plant flies)
        flown = self.plant if self.conditions.is_ideal else self.vehicle.to_params()
        self._gain = {u: plant_gain(u, flown) for u in inner}
        self._stab_slots = stability_slots(kind, self.units, space.position)
        ref_kind, ref_preset = reference if reference is not None else (kind, start)
        self.reference = (ref_kind, ref_preset)
        self._w_opi = self.weights
        self._w_itae = self._single_term("itae")
        self._w_usqr = self._single_term("usqr")
        self.normalisers = self._normalisers(ref_kind, ref_preset)

    @property
    def scenario_names(self) -> tuple[str, ...]:
        """Names of the tuning scenarios."""
        return tuple(sc.name for sc in self.scenarios)

    # -- construction helpers -------------------------------------------------
    @property
    def runs_per_candidate(self) -> int:
        """Runs of one candidate: cases x draws."""
        return len(self.cases) * self.n_draws

    @property
    def _build_args(self) -> dict:
        """Arguments of ``pack_params``/``build_controller`` shared by every controller here."""
        if self.conditions.is_ideal and self.campaign is None:
            return {"T": self.T, "plant": self.plant, "position_loop": self.position_loop}
        return {"T": self.T, "vehicle": self.vehicle, "position_loop": self.position_loop}

    def _single_term(self, term: str) -> OPIWeights:
        one = {k: (1.0 if k == term else 0.0) for k in OPI_TERMS}
        return OPIWeights(unit=dict(self.weights.unit), terms={u: dict(one) for u in self.units})

    def _normalisers(self, kind: str, preset: Preset) -> dict[str, dict[str, dict[str, float]]]:
        # in the ideal world on the nominal airframe flown, whatever the candidates fly in: a
        # fixed scale that exists even when no reference survives the realistic world
        args: dict[str, Any] = {"T": self.T, "plant": self._nominal,
                                "position_loop": self.position_loop}
        row = pack_params(kind, preset, **args)
        ctrl = build_controller(kind, preset, **args)
        terms, status, stop, _ = self._simulate(ctrl, row[None, :], ideal=True)
        terms, status, stop = terms[:, 0], status[:, 0], stop[:, 0]
        label = f"{kind}:{preset.name}"
        bad = np.flatnonzero(status[0] != 0)
        if bad.size:
            c = bad[0]
            raise config_error(
                "normalise", label,
                f"a reference controller that runs every tuning case to the end (case "
                f"{self.case_labels[c]!r} stopped: {STATUS_NAMES[status[0, c]]} at "
                f"{stop[0, c]:.2f} s); choose another --preset or --normalise",
            )
        out: dict[str, dict[str, dict[str, float]]] = {}
        for si, sname in enumerate(self.scenario_names):
            out[sname] = {}
            for j, u in enumerate(self.units):
                out[sname][u] = {}
                for k, term in enumerate(OPI_TERMS):
                    v = float(terms[0, si, j, k])
                    w = self.weights.unit[u] * self.weights.terms[u][term]
                    if not (math.isfinite(v) and v > 0.0):
                        if w > 0.0:
                            raise config_error(
                                f"normalise.{sname}.{u}.{term}", v,
                                f"a positive finite {term} of the reference controller {label} "
                                f"(weighted {w:g}); give the term zero weight or another "
                                "reference",
                            )
                        v = 1.0
                    out[sname][u][term] = v
        return out

    # -- evaluation -------------------------------------------------------------
    def _simulate(self, ctrl, rows: np.ndarray, ideal: bool = False
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Run ``rows`` (n, N_PARAMS) on every selected case (and draw), batched.

        ``ideal``: in the ideal world on the nominal airframe flown (the
        scenario's plant for the paper vehicle, another vehicle's own), whatever
        :attr:`conditions` are (the normalisers; one draw).

        Returns terms (n, D, n_scenarios, n_units, 3), each summed over the
        scenario's cases, status (n, D, n_cases), stop times (n, D,
        n_cases), s, and the requirement's robustness (n, D, n_cases; SI, zeros
        without one); ``D`` is 1 when ``ideal`` or without a campaign.
        """
        n = rows.shape[0]
        per = len(self.cases) * (1 if ideal else self.n_draws)
        group = max(1, MAX_BATCH_RUNS // per) if self.campaign is not None else max(n, 1)
        parts = [self._simulate_batch(ctrl, rows[a:a + group], ideal)
                 for a in range(0, n, group)]
        return tuple(np.concatenate([p[k] for p in parts]) for k in range(4))  # type: ignore

    def _simulate_batch(self, ctrl, rows: np.ndarray, ideal: bool
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One simulate call of :meth:`_simulate` (see there)."""
        n, nc = rows.shape[0], len(self.cases)
        nd = 1 if ideal else self.n_draws
        world: dict[str, Any] = {"params": self._nominal}
        x0, refs, scheds = self._x0, self._refs, self._scheds
        if not ideal and self.campaign is not None:
            # cyclic over the candidates: run (i, d, c) = (i * D + d) * nc + c
            world = {"vehicle": self._draw_vehicles, "conditions": self._draw_conditions,
                     "run_ids": np.tile(self._draw_ids, n)}
            x0, refs, scheds = np.tile(x0, (nd, 1)), np.tile(refs, (nd, 1, 1)), scheds * nd
        elif not (ideal or self.conditions.is_ideal):
            world = {"vehicle": self.vehicle, "conditions": self.conditions,
                     "run_ids": np.tile(self._case_ids, n)}
        res = simulate(
            replace(ctrl, params=np.repeat(rows, nd * nc, axis=0)),
            duration=self.duration, T=self.T, h=self.h,
            x0=x0,  # cyclic: run (candidate i, case j) = row i * nc + j
            schedule=scheds,
            references=refs,
            bounds=self.sim_bounds,
            # all the OPI reads, and what the requirement reads
            record=("states", "refs", "commands",
                    *sorted(series_needed([self.requirement] if self.requirement else []))),
            meta={"scenario": ",".join(self.scenario_names), "purpose": "tune"},
            **world,
        )
        terms = np.zeros((n, nd, len(self.scenarios), len(self.units), len(OPI_TERMS)))
        for j, u in enumerate(self.units):
            e = reference(res, u) - output(res, u)
            tj = opi_terms(res.t, e, effort(res, u, self._hover))
            for k, term in enumerate(OPI_TERMS):
                per_case = np.asarray(tj[term]).reshape(n, nd, nc)
                for si in range(len(self.scenarios)):
                    terms[:, :, si, j, k] = per_case[:, :, self._scen_of_case == si].sum(axis=2)
        rho = (evaluate([self.requirement], res)[self.requirement.name].reshape(n, nd, nc)
               if self.requirement is not None and not ideal else np.zeros((n, nd, nc)))
        return (terms, res.status.reshape(n, nd, nc), res.stop_time.reshape(n, nd, nc), rho)

    def _stability(self, rows: np.ndarray) -> tuple[np.ndarray, list[str], np.ndarray]:
        """Stability verdicts of the tuned IADRC units of each row (:func:`unit_stability`)."""
        return unit_stability(rows, self._stab_slots, self._gain, self.T, self.start.options)

    def _scores(self, terms: np.ndarray, weights: OPIWeights) -> np.ndarray:
        """Mean over scenarios of the normalised eq. (28) sums; terms (n, S, U, 3) -> (n,)."""
        total = np.zeros(terms.shape[0])
        for si, sname in enumerate(self.scenario_names):
            tdict = {u: {term: terms[:, si, j, k] for k, term in enumerate(OPI_TERMS)}
                     for j, u in enumerate(self.units)}
            total = total + np.asarray(opi(tdict, weights, self.normalisers[sname]),
                                       dtype=float).reshape(-1)
        return total / len(self.scenarios)

    def evaluate(self, X: np.ndarray) -> Evaluation:
        """Score candidates.

        Parameters
        ----------
        X : numpy.ndarray, shape (n, n_var)
            GA variables (see :class:`~iadrc.tune.space.SearchSpace`).

        Returns
        -------
        Evaluation
            Fitness, OPI, raw terms and reasons per candidate.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return self.evaluate_rows(self.space.rows(self.base_row, X))

    def evaluate_rows(self, rows: np.ndarray, check_stability: bool = True) -> Evaluation:
        """Score complete controller parameter rows (n, N_PARAMS), e.g. the starting preset's.

        With ``check_stability=False`` every row is simulated and scored (the
        OPI of a preset the check refuses, for the record): its reason still
        carries the check's verdict, but its fitness is not penalised for it.
        """
        rows = np.ascontiguousarray(np.atleast_2d(np.asarray(rows, dtype=float)))
        n = rows.shape[0]
        ok, reasons, worst = self._stability(rows)
        if not check_stability:
            ok[:] = True
        n_obj = 2 if self.pareto else 1
        F = np.empty((n, n_obj))
        opi_v = np.full(n, math.inf)
        terms = np.full((n, len(self.scenarios), len(self.units), len(OPI_TERMS)), np.nan)
        F[~ok] = unstable_fitness(worst)[~ok, None]
        idx = np.flatnonzero(ok)
        n_runs = idx.size * self.runs_per_candidate
        per_draw = np.full((n, self.n_draws), np.nan)
        fail_share = np.full(n, np.nan)
        if idx.size:
            t_sim, status, stop, rho = self._simulate(self.controller, rows[idx])
            m, nd = t_sim.shape[:2]
            flat = t_sim.reshape((m * nd,) + t_sim.shape[2:])
            o = self._scores(flat, self._w_opi).reshape(m, nd)
            failed = (status != 0).any(axis=2) | ~np.isfinite(o)           # (m, D)
            per_draw[idx] = np.where(failed, math.inf, o)
            fail_share[idx] = failed.mean(axis=1)
            with np.errstate(invalid="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)     # a draw-less mean is NaN
                terms[idx] = np.nanmean(np.where(failed[:, :, None, None, None], np.nan, t_sim),
                                        axis=1)
            if self.campaign is not None:
                lived = np.mean(np.clip(stop / self.duration, 0.0, 1.0), axis=2)   # (m, D)
                score = o if self.requirement is None else self._loss(rho)
                if self.requirement is not None:
                    # a loss of +inf: a run stopped (or an empty eventually); -inf: met on an
                    # empty window, the best there is (held at -FEASIBLE_CAP)
                    failed = (status != 0).any(axis=2) | (score == math.inf)
                    score = np.maximum(score, -FEASIBLE_CAP)
                risk = risk_of(np.where(failed, failed_draw_score(lived),
                                        np.minimum(score, FEASIBLE_CAP)), self.risk)
            if self.pareto:
                fo = np.column_stack([self._scores(flat, self._w_itae),
                                      self._scores(flat, self._w_usqr)])
            else:
                fo = (risk if self.campaign is not None else o[:, 0])[:, None]
            survived = np.mean(np.clip(stop / self.duration, 0.0, 1.0), axis=(1, 2))
            for a, i in enumerate(idx):
                lost = failed[a].all() if self.campaign is not None else failed[a, 0]
                if lost or not np.all(np.isfinite(fo[a])):
                    stopped = np.argwhere(status[a] != 0)
                    F[i] = DIVERGED_BASE * (2.0 - (float(survived[a]) if stopped.size else 1.0))
                    if stopped.size:
                        d, c = stopped[0]
                        first = (f"case {self.case_labels[c]} {STATUS_NAMES[status[a, d, c]]} "
                                 f"at {stop[a, d, c]:.2f} s")
                        reasons[i] = (f"diverged: {first}" if self.campaign is None else
                                      f"diverged: on every draw (draw {d}: {first})")
                    else:
                        reasons[i] = "diverged: non-finite OPI term"
                elif self.campaign is not None:   # in [0, 2 FEASIBLE_CAP]: below diverged
                    F[i] = fo[a]
                    opi_v[i] = float(fo[a, 0])
                else:
                    F[i] = np.minimum(fo[a], FEASIBLE_CAP)
                    opi_v[i] = o[a, 0]
        F = F[:, 0] if n_obj == 1 else F
        return Evaluation(F=F, opi=opi_v, terms=terms, reasons=reasons, n_runs=n_runs,
                          per_draw=per_draw, fail_share=fail_share)

    def _loss(self, rho: np.ndarray) -> np.ndarray:
        """Per draw: minus the least robustness over the judged cases, in the requirement's unit."""
        assert self.requirement is not None
        least = np.min(np.where(self._judged, rho, np.inf), axis=2)
        return -np.asarray(to_unit(self.requirement, least), dtype=np.float64)

    @property
    def score_name(self) -> str:
        """What the GA minimises: ``"OPI"``, or the requirement's loss."""
        if self.requirement is None:
            return "OPI"
        unit = f" {self.requirement.unit}" if self.requirement.unit else ""
        return f"-robustness of {self.requirement.name}{unit}"

    def terms_dict(self, terms: np.ndarray) -> dict[str, dict[str, dict[str, float]]]:
        """One candidate's terms (n_scenarios, n_units, 3) as ``{scenario: {unit: {term: v}}}``."""
        return {sname: {u: {term: float(terms[si, j, k]) for k, term in enumerate(OPI_TERMS)}
                        for j, u in enumerate(self.units)}
                for si, sname in enumerate(self.scenario_names)}

    def opi_of_terms(self, terms: np.ndarray) -> float:
        """Normalised OPI of one candidate's terms (n_scenarios, n_units, 3)."""
        return float(self._scores(np.asarray(terms)[None], self._w_opi)[0])

    def pareto_point(self, terms: np.ndarray) -> tuple[float, float]:
        """The Pareto objectives (normalised weighted ITAE, USQR) of one candidate's terms."""
        t = np.asarray(terms)[None]
        return (float(self._scores(t, self._w_itae)[0]), float(self._scores(t, self._w_usqr)[0]))


def stability_slots(kind: str, units: tuple[str, ...], position: str
                    ) -> dict[str, list[int]]:
    """The row slots of each tuned IADRC unit's check (none for the other kinds)."""
    if kind != "iadrc":
        return {}
    lay = param_layout(kind, position)
    return {u: [lay[f"{u}.{f}"] for f in ("omega_o", "b0", "k11", "k12", "k21", "k22")]
            for u in units if u in UNIT_CHANNELS}


def unit_stability(rows: np.ndarray, slots: dict[str, list[int]], gain: dict[str, float],
                   T: float, options: Any) -> tuple[np.ndarray, list[str], np.ndarray]:
    """The discrete closed-loop check of each row's IADRC units.

    Parameters
    ----------
    rows : numpy.ndarray, shape (n, N_PARAMS)
        Controller rows.
    slots : dict
        Per unit, the row slots of omega_o, b0, k11, k12, k21, k22
        (:func:`stability_slots`; empty: every row passes).
    gain : dict
        Per unit, the true plant gain (:func:`iadrc.analysis.plant_gain`).
    T : float
        Control period, s.
    options : Options
        The preset's options (law, observer).

    Returns
    -------
    ok : numpy.ndarray, shape (n,)
    reasons : list of str
        ``"ok"`` or ``"unstable: ..."`` naming each refused unit.
    worst : numpy.ndarray, shape (n,)
        The largest closed-loop radius of a refused unit (1 where none).
    """
    n = rows.shape[0]
    ok = np.ones(n, dtype=bool)
    reasons = ["ok"] * n
    worst = np.ones(n)
    for i in range(n if slots else 0):
        bad = []
        for u, sl in slots.items():
            wo, b0, k11, k12, k21, k22 = (float(v) for v in rows[i, sl])
            try:
                s = check_unit(wo, b0, k11, k12, k21, k22, gain[u], T,
                               unit=u, law=options.law, observer=options.observer, sector=False)
            except ValueError as exc:  # ConfigError: e.g. a non-finite value
                bad.append((u, math.inf, str(exc)))
                continue
            if not s.stable:
                rho = s.closed_loop_radius if math.isfinite(s.closed_loop_radius) else math.inf
                why = (f"closed-loop radius {rho:.6g}" if rho >= 1.0 else
                       "observer or Theorem 1-2 condition fails")
                bad.append((u, max(rho, 1.0), why))
        if bad:
            ok[i] = False
            worst[i] = max(b[1] for b in bad)
            reasons[i] = "unstable: " + "; ".join(f"{u} {why}" for u, _, why in bad)
    return ok, reasons, worst


def unstable_fitness(worst: np.ndarray) -> np.ndarray:
    """The fitness of a candidate the check refuses, from its largest radius (>= 1)."""
    with np.errstate(divide="ignore"):
        return UNSTABLE_BASE + 1.0e6 * np.where(np.isfinite(worst), 1.0 - 1.0 / worst, 1.0)


def _check_batchable(scs: tuple[Scenario, ...]) -> None:
    """Scenarios tuned together must fit one batched simulate call."""
    if not scs:
        raise config_error("scenario", "", "at least one scenario")
    first = scs[0]
    names = [sc.name for sc in scs]
    for sc in scs[1:]:
        if names.count(sc.name) > 1:
            raise config_error("scenario", sc.name, "each scenario at most once")
        for attr in ("duration", "T", "h", "position_loop", "plant"):
            if getattr(sc, attr) != getattr(first, attr):
                raise config_error(
                    f"scenario.{sc.name}.{attr}", getattr(sc, attr),
                    f"the same {attr} as {first.name!r} ({getattr(first, attr)!r}): scenarios "
                    "tuned together run in one batch",
                )
