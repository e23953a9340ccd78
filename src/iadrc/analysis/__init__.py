"""Stability analysis of the IADRC units: Theorems 1-2 and the discrete closed loop.

See :mod:`iadrc.analysis.stability`; its public names are re-exported here.
"""

from __future__ import annotations

from . import stability
from .stability import *  # noqa: F403

__all__ = list(stability.__all__)
