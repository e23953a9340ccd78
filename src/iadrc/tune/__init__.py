"""GA tuning of the controllers on the OPI of eq. (28) (issue 5).

The paper tunes its gains with a GA on the output performance index; this
package does the same with pymoo, for any of the three controller kinds:

* :mod:`~iadrc.tune.space` -- the search space: per-kind, per-unit parameter
  boxes from a TOML file (packaged default ``bounds.toml``), linear or
  log-scaled;
* :mod:`~iadrc.tune.objective` -- a whole population (x the scenario's
  cases) scored in ONE batched simulation; stability-check rejections and
  diverging runs get finite, ordered penalties with a recorded reason;
* :mod:`~iadrc.tune.runner` -- :func:`tune`: pymoo's GA (or NSGA-II for the
  ITAE/USQR Pareto front) in ask-and-tell form, a checkpoint every
  generation, exact resume, progress on stderr;
* :mod:`~iadrc.tune.output` -- the tuned preset (``paper.toml`` schema) with
  its provenance, a JSON report, the Pareto CSV and plot;
* :mod:`~iadrc.tune.bench` -- the tuning benchmark.

Example::

    from iadrc.tune import TuneConfig, tune
    res = tune(TuneConfig("iadrc", population=50, generations=50, seed=1),
               out="tuned-iadrc.toml")
    res.best_opi, res.start_opi
"""

from __future__ import annotations

from .objective import DIVERGED_BASE, FEASIBLE_CAP, UNSTABLE_BASE, Evaluation, Objective
from .output import read_provenance
from .runner import GenerationInfo, TuneConfig, TuneResult, default_checkpoint, prepare, tune
from .space import Bounds, ParamBound, SearchSpace, default_bounds, load_bounds

__all__ = [
    "DIVERGED_BASE",
    "FEASIBLE_CAP",
    "UNSTABLE_BASE",
    "Bounds",
    "Evaluation",
    "GenerationInfo",
    "Objective",
    "ParamBound",
    "SearchSpace",
    "TuneConfig",
    "TuneResult",
    "default_bounds",
    "default_checkpoint",
    "load_bounds",
    "prepare",
    "read_provenance",
    "tune",
]
