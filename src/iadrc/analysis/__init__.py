"""Stability analysis of the IADRC units: Theorems 1-2 and the discrete closed loop.

See :mod:`iadrc.analysis.stability`.
"""

from __future__ import annotations

from .stability import (
    UnitStability,
    check_preset,
    check_unit,
    closed_loop_matrix,
    controller_maps,
    observer_betas,
    observer_matrix,
    pd_ranges,
    plant_gain,
    plant_zoh,
    routh_hurwitz_3,
    sector_gains,
    spectral_radius,
)

__all__ = [
    "UnitStability",
    "check_preset",
    "check_unit",
    "closed_loop_matrix",
    "controller_maps",
    "observer_betas",
    "observer_matrix",
    "pd_ranges",
    "plant_gain",
    "plant_zoh",
    "routh_hurwitz_3",
    "sector_gains",
    "spectral_radius",
]
