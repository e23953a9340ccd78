"""Robustness campaigns: sampled vehicles and worlds, many runs, their statistics.

* :mod:`iadrc.campaign.spec`: the campaign file (:class:`CampaignSpec`) and its loader;
* :mod:`iadrc.campaign.params`: the parameters a campaign can vary and how a
  value changes a vehicle or conditions;
* :mod:`iadrc.campaign.sampling`: distributions, samplers, the Wilson interval;
* :mod:`iadrc.campaign.plan`: runs and chunks, and one chunk flown;
* :mod:`iadrc.campaign.run`: the whole campaign in chunks (local or Dask),
  its run table, resume and replay;
* :mod:`iadrc.campaign.summary`: success rates, quantiles, worst runs, maps;
* :mod:`iadrc.campaign.report`: figures and the HTML report.
"""

from __future__ import annotations

from .params import PARAMETERS, apply_values
from .plan import Plan, make_plan, metric_names, run_chunk
from .sampling import DISTRIBUTIONS, SAMPLERS, Distribution, draw_unit, wilson_interval
from .spec import CampaignSpec, GridAxis, campaign_names, load_campaign

__all__ = [
    "DISTRIBUTIONS",
    "PARAMETERS",
    "SAMPLERS",
    "CampaignSpec",
    "Distribution",
    "GridAxis",
    "Plan",
    "apply_values",
    "campaign_names",
    "draw_unit",
    "load_campaign",
    "make_plan",
    "metric_names",
    "run_chunk",
    "wilson_interval",
]
