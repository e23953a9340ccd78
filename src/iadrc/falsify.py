"""Falsification: search a campaign's conditions for the ones that break a requirement.

A campaign samples its conditions and reports how often a requirement holds;
a falsification search optimises over them instead, for the conditions that
minimise the requirement's robustness (:mod:`iadrc.requirements`), and so
finds a violation with far fewer runs when violations are rare.

The box searched is the campaign's own: each random ``[vary]`` parameter on
its distribution's support (through its inverse CDF, so a ``choice`` is its
values and a ``uniform`` its interval; an unbounded one, ``normal`` or
``lognormal``, on its central 99.8 %), each ``[grid]`` parameter on its
values; the fixed entries stay fixed. A candidate is one point of the box:
it flies every scenario case of the campaign (with the controller and preset
searched) that the requirement judges, and its robustness is the least of
theirs. Every candidate meets the same noise, the campaign's first draw's
(common random numbers: the search compares conditions, not noise
realisations), so a candidate is exactly the one-draw campaign that
:func:`falsified_campaign` writes, and ``iadrc campaign`` on that file flies
it again bit for bit. The share of the box that violates a requirement
depends on that realisation (docs/guide/requirements.md measures it).

Methods, one generation a batch of runs:

* ``cmaes``: CMA-ES (``cma``, Hansen's implementation) in the unit cube,
  started at its centre with step 0.3, bounds handled by ``cma``'s
  transformation; its normal draws come from a generator seeded from the
  search's seed (not numpy's global one);
* ``random``: plain Monte Carlo, uniform in the unit cube (the campaign's own
  sampling), the baseline a search must beat.

The search stops after the generation in which the first violation
(robustness < 0) was flown, or with ``worst=True`` at the budget, searching
for the least robust conditions. Each generation is recorded (its points and
robustness); a search re-run with the same settings replays the recorded
generations through the optimiser (no flying) and goes on from there, so an
interrupted search resumes to the result an uninterrupted one gives.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .campaign.plan import Plan, _check_draws, make_plan, run_chunk
from .campaign.sampling import Distribution
from .campaign.spec import CampaignSpec
from .errors import ConfigError, config_error
from .requirements import Requirement, requirement_column
from .sim.rng import derive_seed

__all__ = ["METHODS", "Axis", "Generation", "Search", "search_axes", "falsify", "prepare",
           "falsified_campaign", "U_EDGE", "DEFAULT_POPULATION"]

#: The search methods.
METHODS = ("cmaes", "random")
#: An unbounded distribution is searched on [U_EDGE, 1 - U_EDGE] of its CDF.
U_EDGE = 1e-3
#: Candidates per generation, when not given: CMA-ES's default for the dimension, at
#: least this.
DEFAULT_POPULATION = 8
#: Robustness given to the optimiser for a run that stopped (-inf), which it cannot rank.
_STOPPED = -1e9


@dataclass(frozen=True)
class Axis:
    """One searched parameter.

    Attributes
    ----------
    name : str
        The campaign parameter (``vehicle.m``).
    relative : bool
        The value multiplies the nominal one.
    dist : Distribution or None
        For a ``[vary]`` entry: values are ``dist.ppf(u)``.
    values : tuple of float
        For a ``[grid]`` axis: the values, chosen by ``u``.
    """

    name: str
    relative: bool
    dist: Distribution | None = None
    values: tuple[float, ...] = ()

    @property
    def unit_range(self) -> tuple[float, float]:
        """The searched interval of the unit coordinate."""
        if self.dist is not None and math.isinf(self.dist.support()[0] - self.dist.support()[1]):
            return U_EDGE, 1.0 - U_EDGE
        return 0.0, 1.0

    def value(self, u: np.ndarray) -> np.ndarray:
        """Parameter values of unit coordinates ``u``, shape (n,)."""
        lo, hi = self.unit_range
        u = np.clip(np.asarray(u, dtype=np.float64), lo, hi)
        if self.dist is not None:
            return self.dist.ppf(u)
        vals = np.asarray(self.values, dtype=np.float64)
        return vals[np.minimum((u * len(vals)).astype(np.int64), len(vals) - 1)]


def search_axes(spec: CampaignSpec) -> tuple[list[Axis], dict[str, tuple[float, bool]]]:
    """The searched axes of a campaign, and its fixed entries (name -> (value, relative)).

    Raises
    ------
    ConfigError
        When nothing varies (no random ``[vary]`` entry and no grid).
    """
    axes = [Axis(n, d.relative, dist=d) for n, d in spec.vary.items() if d.random]
    axes += [Axis(a.name, a.relative, values=tuple(a.values)) for a in spec.grid]
    fixed = {n: (float(d.kw["value"]), d.relative) for n, d in spec.vary.items() if not d.random}
    if not axes:
        raise config_error("vary", {}, "at least one parameter that varies (a distribution in "
                           "[vary] or a [grid] axis): the search's box")
    return axes, fixed


@dataclass
class Generation:
    """One generation of a search.

    Attributes
    ----------
    u : ndarray, shape (n, d)
        The candidates' unit coordinates.
    robustness : ndarray, shape (n,)
        Each candidate's robustness (SI; ``-inf``: a run stopped).
    runs : int
        Runs flown in it.
    """

    u: np.ndarray
    robustness: np.ndarray
    runs: int


@dataclass
class Search:
    """A search for one controller and preset.

    Attributes
    ----------
    kind, preset : str
        The controller kind and the preset's reference (a name or a path).
    method : str
    axes : list of Axis
    generations : list of Generation
    first_violation : tuple of (int, int) or None
        ``(generation, candidate)`` of the first candidate with robustness < 0.
    interrupted : bool
        Ctrl-C stopped it (the generations done are kept).
    """

    kind: str
    preset: str
    method: str
    axes: list[Axis]
    fixed: dict[str, tuple[float, bool]]
    runs_per_candidate: int
    generations: list[Generation] = field(default_factory=list)
    first_violation: tuple[int, int] | None = None
    interrupted: bool = False
    preset_name: str = ""
    scenarios: tuple[str, ...] = ()

    @property
    def label(self) -> str:
        """``kind:preset name`` (the preset's own name, never its path)."""
        return f"{self.kind}:{self.preset_name or self.preset}"

    @property
    def runs(self) -> int:
        """Runs flown in all."""
        return sum(g.runs for g in self.generations)

    @property
    def runs_to_first_violation(self) -> int | None:
        """Runs flown up to and including the first violating candidate's (None: none)."""
        if self.first_violation is None:
            return None
        g, c = self.first_violation
        return sum(x.runs for x in self.generations[:g]) + (c + 1) * self.runs_per_candidate

    def best(self) -> tuple[np.ndarray, float]:
        """Unit coordinates and robustness of the least robust candidate so far."""
        u = np.concatenate([g.u for g in self.generations])
        rho = np.concatenate([g.robustness for g in self.generations])
        i = int(np.argmin(rho))
        return u[i], float(rho[i])

    def values(self, u: np.ndarray) -> dict[str, float]:
        """The parameter values of one candidate (searched axes, then the fixed ones)."""
        out = {a.name: float(a.value(np.array([u[j]]))[0]) for j, a in enumerate(self.axes)}
        out.update({n: v for n, (v, _) in self.fixed.items()})
        return out

    def history(self) -> list[float]:
        """Least robustness so far after each candidate (SI), in flight order."""
        rho = np.concatenate([g.robustness for g in self.generations]) if self.generations \
            else np.zeros(0)
        return np.minimum.accumulate(rho).tolist() if rho.size else []


class _Flyer:
    """Flies candidates of one (controller, preset): one campaign plan per generation."""

    def __init__(self, spec: CampaignSpec, req: Requirement, kind: str, preset: str,
                 axes: list[Axis], fixed: dict[str, tuple[float, bool]]) -> None:
        self.req, self.axes, self.fixed = req, axes, fixed
        base = replace(spec, controllers=(kind,), presets=(preset,), samples=1, grid=(),
                       vary={n: d for n, d in spec.vary.items() if not d.random})
        self.plan0 = make_plan(base, check=False)
        judged = [sc for sc in self.plan0.scenarios
                  if req.name in {r.name for r in spec.requirements_of(sc)}]
        if not judged:
            raise config_error("--requirement", req.name, "a requirement of the campaign or of "
                               "one of its scenarios")
        if len(judged) < len(self.plan0.scenarios):   # fly only what the requirement judges
            keep = [r for r, sc in zip(base.scenarios, self.plan0.scenarios, strict=True)
                    if sc in judged]
            self.plan0 = make_plan(replace(base, scenarios=tuple(keep)), check=False)
        self.scenario_refs = self.plan0.spec.scenarios
        self.names = tuple(a.name for a in axes) + tuple(fixed)
        self.relative = tuple(a.relative for a in axes) + tuple(r for _, r in fixed.values())

    @property
    def runs_per_candidate(self) -> int:
        return self.plan0.runs_per_draw

    def fly(self, u: np.ndarray) -> tuple[np.ndarray, int]:
        """Robustness of each candidate (the least over its judged runs), and the runs flown."""
        cols = [a.value(u[:, j]) for j, a in enumerate(self.axes)]
        cols += [np.full(u.shape[0], v) for v, _ in self.fixed.values()]
        draws = np.ascontiguousarray(np.column_stack(cols))
        spec = replace(self.plan0.spec, samples=u.shape[0])
        plan = _CommonNoisePlan(spec, self.plan0.vehicle, self.plan0.conditions,
                                self.plan0.scenarios, self.plan0.presets, self.names,
                                self.relative, draws, np.zeros((1, 0)), self.plan0.digest)
        _check_draws(plan, progress=False)
        rho = np.full(plan.n_runs, np.nan)
        for c in range(plan.n_chunks):
            out = run_chunk(plan, c)
            rho[out["run"]] = out[requirement_column(self.req.name)]
        per = rho.reshape(u.shape[0], plan.runs_per_draw)
        return np.nanmin(per, axis=1), plan.n_runs


@dataclass(frozen=True)
class _CommonNoisePlan(Plan):
    """A plan whose every draw meets the noise of the campaign's first draw."""

    def run_id(self, g: int, scenario: str, case: str) -> int:
        return Plan.run_id(self, 0, scenario, case)


class _Asker:
    """The method's candidates, generation after generation (replayable from a history)."""

    def __init__(self, method: str, d: int, population: int, seed: int,
                 lo: np.ndarray, hi: np.ndarray) -> None:
        self.method, self.d, self.population = method, d, population
        self.rng = np.random.default_rng(seed)
        self.lo, self.hi = lo, hi
        self.es: Any = None
        if method == "cmaes":
            import cma

            # CMA-ES needs two dimensions: a one-parameter box gets an idle second one
            dim = max(d, 2)
            rng = self.rng
            lo2 = np.r_[lo, np.zeros(dim - d)]
            hi2 = np.r_[hi, np.ones(dim - d)]
            opts = {"bounds": [lo2.tolist(), hi2.tolist()], "popsize": population,
                    "verbose": -9, "seed": int(seed % (2**31 - 2)) + 1,
                    "randn": lambda *shape: rng.standard_normal(shape),
                    "tolfun": 0.0, "tolx": 0.0, "tolfunhist": 0.0, "tolstagnation": 10**9,
                    "tolflatfitness": 10**9}
            self.es = cma.CMAEvolutionStrategy(((lo2 + hi2) / 2).tolist(), 0.3, opts)

    def ask(self) -> np.ndarray:
        if self.es is None:
            return self.lo + (self.hi - self.lo) * self.rng.random((self.population, self.d))
        self._x = self.es.ask()
        return np.array(self._x)[:, :self.d]

    def tell(self, rho: np.ndarray) -> None:
        if self.es is not None:
            # -inf (a run stopped) is the worst, +inf (met on an empty window) the best
            f = np.clip(np.nan_to_num(rho, nan=_STOPPED), _STOPPED, -_STOPPED)
            self.es.tell(self._x, f.tolist())


def population_size(d: int, population: int | None) -> int:
    """Candidates per generation: given, or CMA-ES's ``4 + 3 ln d`` (at least 8)."""
    if population is not None:
        return population
    return max(DEFAULT_POPULATION, 4 + int(3 * math.log(max(d, 2))))


def prepare(spec: CampaignSpec, req: Requirement, kind: str, preset: str, budget: int,
            population: int | None = None) -> tuple[_Flyer, int]:
    """Check a search before it starts; its flyer and the candidates per generation.

    Raises
    ------
    ConfigError
        Nothing varies, no scenario is judged by the requirement, or the
        budget is smaller than one generation.
    """
    axes, fixed = search_axes(spec)
    flyer = _Flyer(spec, req, kind, preset, axes, fixed)
    pop = population_size(len(axes), population)
    if pop < 2:
        raise config_error("--population", pop, "at least 2 candidates a generation (CMA-ES "
                           "ranks them)")
    per_gen = pop * flyer.runs_per_candidate
    if budget < per_gen:
        raise config_error("--budget", budget, f"at least one generation: {pop} candidates x "
                           f"{flyer.runs_per_candidate} runs = {per_gen} runs")
    return flyer, pop


def _preset_id(flyer: _Flyer) -> str:
    """A preset by its name and content, never its path (the same search anywhere)."""
    p = flyer.plan0.presets[0]
    blob = json.dumps(p.to_dict(), sort_keys=True, default=str).encode()
    return f"{p.name}:{hashlib.sha256(blob).hexdigest()[:16]}"


def search_key(spec: CampaignSpec, req: Requirement, kind: str, preset: str, method: str,
               population: int, seed: int) -> str:
    """What decides a search's generations: a recorded history is replayed only under it.

    The campaign (by content), the requirement, the controller and preset (by name and
    content), the method and its settings, and the iadrc code (version and source hash).
    """
    from ._jitcache import code_stamp
    from .campaign.spec import _resolve
    from .presets import as_preset

    p = as_preset(_resolve(preset, spec.path))      # as the campaign resolves it
    doc = {"campaign": spec.digest(), "requirement": req.text, "kind": kind,
           "preset": [p.name, p.to_dict()], "method": method, "population": population,
           "seed": seed, "iadrc_code": code_stamp()}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def falsify(spec: CampaignSpec, req: Requirement, kind: str, preset: str, *,
            budget: int, method: str = "cmaes", population: int | None = None,
            seed: int = 0, worst: bool = False, recorded: Sequence[Generation] = (),
            on_generation: Callable[[Search], None] | None = None) -> Search:
    """Search the campaign's box for the conditions that minimise a requirement's robustness.

    Parameters
    ----------
    spec : CampaignSpec
    req : Requirement
        One of the campaign's (or its scenarios') requirements.
    kind, preset : str
        The controller kind and the preset reference (as in the campaign file).
    budget : int
        Most runs to fly (a generation that would pass it is not flown).
    method : {"cmaes", "random"}
    population : int, optional
        Candidates per generation (:func:`population_size`).
    seed : int
        Seed of the method's draws.
    worst : bool
        False: stop after the generation holding the first violation; True:
        search to the budget for the least robust conditions.
    recorded : sequence of Generation
        Generations of an earlier, interrupted call with the same settings
        (:func:`search_key`): replayed through the method, not flown.
    on_generation : callable, optional
        Called with the search after each generation (to save it, to report progress).

    Returns
    -------
    Search
        ``interrupted`` when Ctrl-C stopped it (its generations are complete).

    Raises
    ------
    ConfigError
        A method not among :data:`METHODS`, a budget smaller than one
        generation, a requirement no scenario is judged by, a candidate whose
        values are not allowed (naming the parameter), or recorded
        generations that the method does not give again.
    """
    if method not in METHODS:
        raise config_error("--method", method, f"one of {list(METHODS)}")
    flyer, pop = prepare(spec, req, kind, preset, budget, population)
    axes, fixed = flyer.axes, flyer.fixed
    per_gen = pop * flyer.runs_per_candidate
    lo = np.array([a.unit_range[0] for a in axes])
    hi = np.array([a.unit_range[1] for a in axes])
    asker = _Asker(method, len(axes), pop,
                   derive_seed(seed, "falsify", method, kind, _preset_id(flyer)), lo, hi)
    s = Search(kind, preset, method, axes, fixed, flyer.runs_per_candidate,
               preset_name=flyer.plan0.presets[0].name, scenarios=flyer.scenario_refs)
    for g in recorded:
        if s.runs + per_gen > budget or not (worst or s.first_violation is None):
            break                   # a shorter budget, or no --worst: as a fresh search stops
        u = asker.ask()
        if u.shape != g.u.shape or not np.array_equal(u, g.u):
            raise ConfigError("the recorded search does not replay (other iadrc code or "
                              "settings): start it in another --out, or remove its history")
        asker.tell(g.robustness)
        _record(s, Generation(g.u, g.robustness, g.runs))
    while s.runs + per_gen <= budget and (worst or s.first_violation is None):
        u = asker.ask()
        try:
            rho, runs = flyer.fly(u)
        except KeyboardInterrupt:
            s.interrupted = True
            break
        asker.tell(rho)
        _record(s, Generation(u, rho, runs))
        if on_generation is not None:
            on_generation(s)
    return s


def _record(s: Search, g: Generation) -> None:
    s.generations.append(g)
    if s.first_violation is None:
        bad = np.flatnonzero(g.robustness < 0)
        if bad.size:
            s.first_violation = (len(s.generations) - 1, int(bad[0]))


def falsified_campaign(spec: CampaignSpec, s: Search, u: np.ndarray,
                       refs: Callable[[str], str] = lambda r: r) -> dict[str, Any]:
    """The one-draw campaign that flies a candidate again (its document, for a TOML file).

    Parameters
    ----------
    spec : CampaignSpec
    s : Search
    u : ndarray, shape (d,)
        The candidate's unit coordinates.
    refs : callable
        Rewrites a scenario, preset, vehicle or conditions reference (e.g. a
        path relative to the file's folder).

    Returns
    -------
    dict
        The campaign file: the search's controller and preset, every varied
        parameter fixed at the candidate's value, one sample.
    """
    d = spec.to_dict()
    d.pop("grid", None)
    d.pop("cluster", None)
    d["name"] = f"{spec.name}-falsified-{s.kind}"
    d["description"] = f"the conditions a {s.method} search found for {s.label}"
    d["samples"] = 1
    d["controllers"] = [s.kind]
    d["presets"] = [refs(s.preset)]
    d["scenarios"] = [refs(x) for x in (s.scenarios or spec.scenarios)]
    d["vehicle"], d["conditions"] = refs(spec.vehicle), refs(spec.conditions)
    rel = {a.name: a.relative for a in s.axes} | {n: r for n, (_, r) in s.fixed.items()}
    # every entry a table, so a TOML writer keeps their order (it decides how the values
    # are applied, as in the search)
    d["vary"] = {n: {"dist": "fixed", "value": v, "relative": rel[n]}
                 for n, v in s.values(u).items()}
    return d
