"""Risk measures of a candidate's OPI over a campaign's sampled conditions.

Risk-aware tuning (``iadrc tune --campaign SPEC``) scores a candidate on every
draw of a campaign (:mod:`iadrc.campaign`): one OPI of eq. (28) per draw, and
the GA minimises ONE number made of them, the risk measure:

* ``mean``: the average OPI over the draws;
* ``cvar``: the conditional value at risk at level ``alpha``, the average of
  the worst ``1 - alpha`` share of the draws (Rockafellar and Uryasev 2000,
  "Optimization of conditional value-at-risk", J. Risk 2(3)):
  ``CVaR_a(X) = min_c { c + E[(X - c)+] / (1 - a) }``, whose minimiser ``c``
  is the ``a``-quantile (the value at risk). On ``D`` equally likely draws it
  is computed exactly with ``c`` the ``ceil(a D)``-th smallest value; when
  ``(1 - a) D`` is a whole number ``k`` this is the mean of the ``k`` largest;
* ``worst``: the largest OPI over the draws.

A draw on which a run of the candidate failed (any status but ``ok``) enters
with at least 1e5 (:func:`iadrc.tune.objective.failed_draw_score`: a draw lost
is worth 1e5 to 2e5 times the reference's OPI, less the longer it flew), so
the mean is penalised by the share of failed draws, CVaR as soon as failures
reach its tail, and the worst case by any failure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import config_error

__all__ = ["RISK_KINDS", "RiskMeasure", "risk_of"]

#: The risk measures (see the module docstring).
RISK_KINDS = ("mean", "cvar", "worst")


@dataclass(frozen=True)
class RiskMeasure:
    """A risk measure of the per-draw OPIs.

    Parameters
    ----------
    kind : {"mean", "cvar", "worst"}
    alpha : float
        CVaR level in (0, 1): the worst ``1 - alpha`` share is averaged
        (ignored by ``mean`` and ``worst``; default 0.9).

    Raises
    ------
    ConfigError
        An unknown kind or an ``alpha`` outside (0, 1), naming ``risk`` or
        ``alpha``.
    """

    kind: str = "mean"
    alpha: float = 0.9

    def __post_init__(self) -> None:
        if self.kind not in RISK_KINDS:
            raise config_error("risk", self.kind, f"one of {list(RISK_KINDS)}")
        a = self.alpha
        if isinstance(a, bool) or not isinstance(a, int | float) or not (0.0 < a < 1.0):
            raise config_error("alpha", a, "a number strictly between 0 and 1 (the CVaR level)")

    @property
    def label(self) -> str:
        """``"mean"``, ``"cvar0.9"`` or ``"worst"``: the measure as written in provenance."""
        return f"cvar{self.alpha:g}" if self.kind == "cvar" else self.kind


def risk_of(values: np.ndarray, measure: RiskMeasure) -> np.ndarray:
    """The risk measure of each row of per-draw values.

    Parameters
    ----------
    values : numpy.ndarray, shape (n, D)
        Per-draw OPIs of ``n`` candidates on ``D`` draws (failed draws
        already replaced by the tuner's failure value); finite.
    measure : RiskMeasure

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    v = np.atleast_2d(np.asarray(values, dtype=float))
    if measure.kind == "mean":
        return v.mean(axis=1)
    if measure.kind == "worst":
        return v.max(axis=1)
    d = v.shape[1]
    s = np.sort(v, axis=1)
    var = s[:, max(math.ceil(measure.alpha * d - 1e-12), 1) - 1]   # the alpha-quantile
    tail = np.maximum(v - var[:, None], 0.0).sum(axis=1)
    return var + tail / ((1.0 - measure.alpha) * d)
