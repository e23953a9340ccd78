"""Stability analysis of the IADRC units: Theorems 1-2, the discrete closed loop, its margins.

See :mod:`iadrc.analysis.stability` and :mod:`iadrc.analysis.loop` (loop
transfer at hover, gain and phase margins, the equivalent PID); their public
names are re-exported here.
"""

from __future__ import annotations

from . import loop, stability
from .loop import *  # noqa: F403
from .stability import *  # noqa: F403

__all__ = list(stability.__all__) + list(loop.__all__)
