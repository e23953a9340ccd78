"""The study: every scenario with every controller and preset, its metrics and the paper's claims.

Pipeline
--------
1. :func:`run_study` simulates every (preset, conditions, scenario, controller
   kind) job; a preset under a conditions file is a column (``tuned`` in the
   ideal world, ``tuned/realistic`` on the realistic vehicle).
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
"""

from __future__ import annotations

from ..defaults import SETTLING_BAND
from ..vocab import KINDS
from .claims import CLAIM_LIMITS, PAPER_SCENARIOS, Claim, evaluate_claims
from .rows import (
    EVENT_KEYS,
    ROW_KEYS,
    STEP_KEYS,
    case_rows,
    case_terms,
    metric_rows,
    opi_normalisers,
)
from .run import IDEAL, Study, column_label, run_study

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
    "column_label",
    "IDEAL",
    "metric_rows",
    "case_rows",
    "case_terms",
    "opi_normalisers",
    "evaluate_claims",
]
