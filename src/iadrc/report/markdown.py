"""Markdown renderings of the study's results: the claims table of the README.

The table is generated, never written by hand: ``iadrc reproduce --markdown``
prints it between the README's markers ``<!-- claims-table:start -->`` and
``<!-- claims-table:end -->``, and a test fails when the README's copy differs
from what the shipped presets measure.

It is the verdict grid of :mod:`iadrc.report.grid`: one row per claim (its
short name and the paper's source), one column per column label (preset, or
preset and conditions), each cell a mark (✅ held, ❌ did not hold, ➖ not
checked) and the claim's key figure (:attr:`iadrc.study.Claim.key`). The
measured details are in the HTML report and ``metrics.json``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..study import Claim
from ..vocab import CLAIMS_TABLE_END, CLAIMS_TABLE_START
from .grid import claim_grid, grid_markdown

__all__ = ["claims_markdown", "CLAIMS_TABLE_START", "CLAIMS_TABLE_END"]



def claims_markdown(claims: Mapping[str, Sequence[Claim]] | Sequence[Claim]) -> str:
    """The claims of the paper as a Markdown verdict grid: one row per claim, one column per label.

    Parameters
    ----------
    claims : mapping of str to sequence of Claim, or sequence of Claim
        The claims (:func:`iadrc.study.evaluate_claims`), flat or grouped (a
        mapping's values are concatenated in its order, its keys are not
        read). The columns are the claims' ``preset`` labels in the order
        they first appear (``"tuned/realistic"`` shows ``realistic`` under
        ``tuned``); rows follow the order in which the claim ids first
        appear.

    Returns
    -------
    str
        The table (GitHub-flavoured Markdown, :func:`iadrc.report.grid.grid_markdown`):
        a header line, the separator and one line per claim, ending with a
        newline.

    Examples
    --------
    >>> from iadrc.study import run_study, metric_rows, evaluate_claims
    >>> rows = metric_rows(run_study(["mass"], ["paper"]))   # doctest: +SKIP
    >>> print(claims_markdown(evaluate_claims(rows, "paper")))  # doctest: +SKIP
    """
    flat = [c for group in claims.values() for c in group] if isinstance(claims, Mapping) \
        else list(claims)
    return grid_markdown(claim_grid(flat))
