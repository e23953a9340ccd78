"""Shared fixtures: the whole study on the shipped presets, run once per test session."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import pytest

from iadrc.report.reproduce import DEFAULT_CONDITIONS, DEFAULT_SCENARIOS, default_presets
from iadrc.study import Claim, Study, evaluate_claims, metric_rows, run_study

#: The presets the package ships and ``iadrc reproduce`` runs by default.
SHIPPED_PRESETS = ("paper", "tuned", "robust")


@dataclass
class Shipped:
    """``iadrc reproduce``'s study: every default scenario x kind x shipped preset x conditions.

    ``claims`` is keyed by column label: ``"tuned"`` (ideal), ``"tuned/realistic"``.
    """

    study: Study
    rows: list[dict[str, Any]]
    claims: dict[str, list[Claim]]


@pytest.fixture(scope="session")
def shipped() -> Shipped:
    """The study ``iadrc reproduce`` runs by default (about 1-20 s), its rows and claims."""
    assert tuple(default_presets()) == SHIPPED_PRESETS
    study = run_study(DEFAULT_SCENARIOS, SHIPPED_PRESETS, conditions=DEFAULT_CONDITIONS)
    rows = metric_rows(study)
    return Shipped(study, rows, {label: evaluate_claims(rows, label) for label in study.presets})
