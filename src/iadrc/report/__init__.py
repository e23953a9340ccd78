"""Figures, data files and the HTML report of the study cases.

* :mod:`~iadrc.report.figures` -- the paper-style figures (Figs. 4-12)
* :mod:`~iadrc.report.data` -- time-series and metric files
* :mod:`~iadrc.report.html` -- the self-contained HTML report
* :mod:`~iadrc.report.reproduce` -- :func:`reproduce`, the whole pipeline
"""

from __future__ import annotations

from .reproduce import DEFAULT_SCENARIOS, Reproduction, default_presets, provenance, reproduce

__all__ = ["DEFAULT_SCENARIOS", "Reproduction", "default_presets", "provenance", "reproduce"]
