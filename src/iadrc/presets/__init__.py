"""Controller presets: gains of the IADRC units and the baselines, as data files.

The packaged presets live next to this module (``paper.toml``: the paper's
Tables 1-4 verbatim; ``tuned.toml``: GA-tuned; ``tuned-provisional.toml``: the
hand-made start of that GA run). The schema, its validation and the loaders
are in :mod:`iadrc.presets.schema`.
"""

from __future__ import annotations

from .schema import (
    Channels,
    IADRCUnit,
    LPIDUnit,
    NLPIDUnit,
    Options,
    PositionADRCAxis,
    PositionLoop,
    Preset,
    as_preset,
    list_presets,
    load_preset,
    shipped_preset,
)

__all__ = [
    "Channels",
    "IADRCUnit",
    "LPIDUnit",
    "NLPIDUnit",
    "Options",
    "PositionADRCAxis",
    "PositionLoop",
    "Preset",
    "as_preset",
    "list_presets",
    "load_preset",
    "shipped_preset",
]
