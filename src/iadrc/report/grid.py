"""The verdict grid of the paper's claims: one row per claim, one column per column label.

A column label is a Claim's ``preset`` field: a preset name (the ideal world,
the paper's) or ``"preset/conditions"``. Columns come in the order their
labels first appear in the claims; rows in the order the claim ids first
appear. Each cell is the verdict (held, did not hold, not checked) as a mark
that reads without colour (check, cross, dash) and as a colour (blue, orange,
grey: told apart by colour-blind readers too), and the claim's key figure
(:attr:`iadrc.study.Claim.key`).

The grid is plain data (:func:`claim_grid`, testable without simulations) and
three renderings of it: :func:`grid_html` (the report's verdict grid, legend
and count line), :func:`details_html` (the measured text per claim and
column) and :func:`grid_markdown` (the README's GitHub table).
"""

from __future__ import annotations

import html
from collections.abc import Iterable
from dataclasses import dataclass

from ..study import Claim

__all__ = [
    "GRID_CSS",
    "ClaimGrid",
    "GridCell",
    "GridColumn",
    "GridRow",
    "claim_grid",
    "count_line",
    "details_html",
    "grid_html",
    "grid_markdown",
    "split_label",
]

#: Conditions shown under a bare preset name when other columns name theirs.
IDEAL = "ideal"

#: Verdict to (mark, CSS class, word).
_VERDICT: dict[bool | None, tuple[str, str, str]] = {
    True: ("✓", "g-held", "held"),
    False: ("✗", "g-failed", "did not hold"),
    None: ("–", "g-na", "not checked"),
}
#: The marks of the Markdown table (GitHub shows them in colour, each a distinct shape).
_MD_MARK: dict[bool | None, str] = {True: "✅", False: "❌", None: "➖"}

#: The legend line above the grid (HTML: marks in their cell colours).
LEGEND = ("held", "did not hold", "not checked (its scenario or controllers were not run)")

#: Inline CSS of the grid and the details table (the report is self-contained).
GRID_CSS = """
table.grid{font-size:0.95em;margin:0.4em 0 0.3em}
table.grid th,table.grid td{padding:0.35em 0.6em;vertical-align:middle}
div.g-wrap{overflow-x:auto}
table.grid thead th{text-align:center;background:#f3f3f3;min-width:9em}
table.grid thead th.g-claim{text-align:left;min-width:0}
table.grid .g-preset{display:block;font-weight:bold}
table.grid .g-cond{display:block;font-weight:normal;font-size:0.85em;color:#555}
table.grid tbody th{background:#fafafa;font-weight:normal;text-align:left;min-width:14em;
max-width:28em}
table.grid .g-name{display:block;font-weight:600}
table.grid .g-src{display:block;font-size:0.8em;color:#666}
table.grid td.g-cell{border:2px solid #fff;min-width:9em;max-width:22em}
.g-in{display:flex;gap:0.4em;align-items:baseline}
td.g-missing{font-style:italic;font-size:0.85em}
.g-mark{display:inline-block;min-width:0.8em;font-weight:bold;font-size:1.1em}
.g-held{background:#d6e6f7;color:#0b3d6e}.g-held .g-mark{color:#0b57a4}
.g-failed{background:#fbdcbc;color:#6b2f00}.g-failed .g-mark{color:#b34700}
.g-na,.g-missing{background:#ececec;color:#555}
.g-legend span.g-chip{padding:0.05em 0.5em;margin-right:0.3em;border-radius:3px}
.g-chip .g-mark{margin-right:0.25em}
.g-legend,.g-count{margin:0.3em 0;font-size:0.9em}.g-count{font-weight:600}
table.details{font-size:0.85em;width:100%}
table.details td,table.details th{vertical-align:top}
table.details ul{margin:0.2em 0 0;padding-left:1.1em}table.details li{margin:0}
.d-verdict{font-weight:bold;padding:0 0.3em;border-radius:3px;display:inline-block}
.d-what{color:#555;font-style:italic}.d-stop{color:#8a2b00}.d-note{color:#666}
"""


def split_label(label: str) -> tuple[str, str | None]:
    """A column label as (preset, conditions).

    Parameters
    ----------
    label : str
        ``"preset"`` (the ideal world) or ``"preset/conditions"``.

    Returns
    -------
    tuple of (str, str or None)
        The preset name and the conditions name (None for a bare preset);
        the conditions are what follows the last slash.

    Examples
    --------
    >>> split_label("tuned/realistic")
    ('tuned', 'realistic')
    >>> split_label("paper")
    ('paper', None)
    """
    preset, slash, conditions = label.rpartition("/")
    if not slash or not preset:
        return label, None
    return preset, conditions


@dataclass(frozen=True)
class GridColumn:
    """One column of the grid.

    Attributes
    ----------
    label : str
        The Claims' ``preset`` field.
    preset : str
    conditions : str or None
        None for a bare preset name (the ideal world).
    """

    label: str
    preset: str
    conditions: str | None


@dataclass(frozen=True)
class GridCell:
    """The verdict of one claim in one column.

    Attributes
    ----------
    held : bool or None
    mark : str
        ``"✓"``, ``"✗"`` or ``"–"``.
    css : str
        ``"g-held"``, ``"g-failed"`` or ``"g-na"``.
    verdict : str
        ``"held"``, ``"did not hold"`` or ``"not checked"``.
    key : str
        The key figure (:attr:`iadrc.study.Claim.key`).
    measured : str
        The long text (:attr:`iadrc.study.Claim.measured`).
    """

    held: bool | None
    mark: str
    css: str
    verdict: str
    key: str
    measured: str


@dataclass(frozen=True)
class GridRow:
    """One claim across the columns.

    Attributes
    ----------
    id : str
    name : str
        Short name (the Claim's ``name``, its ``claim`` text when that is empty).
    claim : str
        The claim as checked.
    source : str
        Where the paper makes it.
    cells : tuple of GridCell or None
        One per column; None where that column has no such claim.
    """

    id: str
    name: str
    claim: str
    source: str
    cells: tuple[GridCell | None, ...]


@dataclass(frozen=True)
class ClaimGrid:
    """Claims by row (claim) and column (column label).

    Attributes
    ----------
    columns : tuple of GridColumn
    rows : tuple of GridRow
    """

    columns: tuple[GridColumn, ...]
    rows: tuple[GridRow, ...]

    def counts(self, column: int) -> tuple[int, int, int]:
        """(held, did not hold, not checked) in one column (index into :attr:`columns`)."""
        got = [c.held for r in self.rows if (c := r.cells[column]) is not None]
        return got.count(True), got.count(False), got.count(None)

    @property
    def has_conditions(self) -> bool:
        """Whether some column names its conditions (``"preset/conditions"``)."""
        return any(c.conditions is not None for c in self.columns)


def _cell(c: Claim) -> GridCell:
    mark, css, verdict = _VERDICT[c.held]
    return GridCell(c.held, mark, css, verdict, c.key or ("not run" if c.held is None else ""),
                    c.measured)


def claim_grid(claims: Iterable[Claim]) -> ClaimGrid:
    """Arrange claims as a grid: one row per claim id, one column per column label.

    Parameters
    ----------
    claims : iterable of Claim
        Claims of one or several column labels (their ``preset`` field), e.g.
        the concatenated :func:`iadrc.study.evaluate_claims` of each preset.

    Returns
    -------
    ClaimGrid
        Columns in the order their labels first appear, rows in the order the
        claim ids first appear; a row's name, claim text and source are those
        of its first claim; a label without some claim has None in that row.
        A second claim of the same id and label replaces the first.
    """
    labels: list[str] = []
    order: list[str] = []
    first: dict[str, Claim] = {}
    by: dict[tuple[str, str], Claim] = {}
    for c in claims:
        if c.preset not in labels:
            labels.append(c.preset)
        if c.id not in first:
            order.append(c.id)
            first[c.id] = c
        by[(c.id, c.preset)] = c
    columns = tuple(GridColumn(lb, *split_label(lb)) for lb in labels)
    rows = []
    for cid in order:
        f = first[cid]
        cells = tuple(_cell(by[(cid, lb)]) if (cid, lb) in by else None for lb in labels)
        rows.append(GridRow(cid, f.name or f.claim, f.claim, f.source, cells))
    return ClaimGrid(columns, tuple(rows))


def count_line(grid: ClaimGrid) -> str:
    """``"2 of 8 held under paper, 7 of 8 under tuned."`` (plain text).

    Parameters
    ----------
    grid : ClaimGrid

    Returns
    -------
    str
        Per column: claims held of the claims it has, and how many were not
        checked when some were not; "" for a grid without columns.
    """
    parts: list[str] = []
    for i, col in enumerate(grid.columns):
        held, failed, na = grid.counts(i)
        text = f"{held} of {held + failed + na}{' held' if not parts else ''} under {col.label}"
        if na:
            text += f" ({na} not checked)"
        parts.append(text)
    return ", ".join(parts) + "." if parts else ""


def _e(s: object) -> str:
    return html.escape(str(s))


def _header_html(col: GridColumn, ideal: bool) -> str:
    cond = col.conditions if col.conditions is not None else (IDEAL if ideal else None)
    sub = f'<span class="g-cond">{_e(cond)}</span>' if cond is not None else ""
    return f'<th scope="col" title="{_e(col.label)}"><span class="g-preset">{_e(col.preset)}' \
           f"</span>{sub}</th>"


def _cell_html(cell: GridCell | None) -> str:
    if cell is None:
        return '<td class="g-cell g-missing">no such claim</td>'
    return (f'<td class="g-cell {cell.css}" title="{_e(cell.verdict)}"><div class="g-in">'
            f'<span class="g-mark" role="img" aria-label="{_e(cell.verdict)}">{cell.mark}</span>'
            f' <span class="g-key">{_e(cell.key)}</span></div></td>')


def _legend_html() -> str:
    chips = " ".join(f'<span class="g-chip {css}"><span class="g-mark">{mark}</span>{_e(word)}'
                     "</span>"
                     for (mark, css, _), word in zip(_VERDICT.values(), LEGEND, strict=True))
    return (f'<p class="g-legend">{chips} — each cell: the figure that decided the claim '
            "(for one that held, its closest call); the measurements follow below.</p>")


def grid_html(grid: ClaimGrid) -> str:
    """The verdict grid as an HTML fragment: legend, table and count line.

    Parameters
    ----------
    grid : ClaimGrid

    Returns
    -------
    str
        A ``<p class="g-legend">``, a ``<table class="grid">`` (row headers:
        the claim's short name and the paper's source, the claim as checked
        in their ``title``; column headers: the preset, and under it the
        conditions; a bare preset shows ``ideal`` there when some other column
        names its conditions) and a ``<p class="g-count">``. Every text is
        HTML-escaped; the styles are :data:`GRID_CSS`.
    """
    ideal = grid.has_conditions
    head = '<th scope="col" class="g-claim">claim of the paper</th>' + "".join(
        _header_html(c, ideal) for c in grid.columns)
    body = "".join(
        f'<tr><th scope="row" title="{_e(r.claim)}"><span class="g-name">{_e(r.name)}</span>'
        f'<span class="g-src">{_e(r.source)}</span></th>'
        + "".join(_cell_html(c) for c in r.cells) + "</tr>"
        for r in grid.rows)
    return (_legend_html()
            + f'<div class="g-wrap"><table class="grid"><thead><tr>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table></div>"
            + f'<p class="g-count">{_e(count_line(grid))}</p>')


def _top_level_split(text: str, sep: str = "; ") -> list[str]:
    """``text`` split at ``sep`` outside parentheses."""
    parts: list[str] = []
    depth, start, i = 0, 0, 0
    while i < len(text):
        ch = text[i]
        depth += (ch == "(") - (ch == ")")
        if depth == 0 and text.startswith(sep, i):
            parts.append(text[start:i])
            i += len(sep)
            start = i
            continue
        i += 1
    parts.append(text[start:])
    return parts


def _measured_lines(measured: str) -> tuple[str, list[tuple[str, str]]]:
    """(what was measured, [(css class, line), ...]) of a ``measured`` text."""
    note = ""
    at = measured.rfind(" (not one of")
    if at > 0 and measured.endswith(")"):
        measured, note = measured[:at], measured[at + 2:-1]
    what, sep, body = measured.partition(": ")
    if not sep or body.startswith("stopped: "):
        what, body = "", measured
    lines = [("d-stop" if p.startswith("stopped: ") else "", p)
             for p in _top_level_split(body)]
    if note:
        lines.append(("d-note", note))
    return what, lines


def _detail_cell(cell: GridCell | None) -> str:
    if cell is None:
        return '<td class="g-missing">no such claim</td>'
    what, lines = _measured_lines(cell.measured)
    items = "".join(f'<li class="{css}">{_e(t)}</li>' if css else f"<li>{_e(t)}</li>"
                    for css, t in lines)
    what_html = f'<div class="d-what">{_e(what)}:</div>' if what else ""
    return (f'<td><span class="d-verdict {cell.css}">{cell.mark} {_e(cell.verdict)}</span>'
            f"{what_html}<ul>{items}</ul></td>")


def details_html(grid: ClaimGrid) -> str:
    """The measurements behind the grid: per claim, the measured text of each column.

    Parameters
    ----------
    grid : ClaimGrid

    Returns
    -------
    str
        A ``<table class="details">``: one row per claim (the claim as
        checked and its source), one column per column label; each cell is
        the verdict and the ``measured`` text, one item per channel or case
        (the stopped runs and the cases not checked on lines of their own).
        Every text is HTML-escaped.
    """
    head = "<th>claim (as checked)</th>" + "".join(
        f"<th>{_e(c.label)}</th>" for c in grid.columns)
    body = "".join(
        f"<tr><td><b>{_e(r.claim)}</b><div class='g-src'>{_e(r.source)}</div></td>"
        + "".join(_detail_cell(c) for c in r.cells) + "</tr>"
        for r in grid.rows)
    return (f'<div class="g-wrap"><table class="details"><thead><tr>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table></div>")


def _md(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _header_md(col: GridColumn, ideal: bool) -> str:
    cond = col.conditions if col.conditions is not None else (IDEAL if ideal else None)
    return f"`{col.preset}`" + (f"<br>{_md(cond)}" if cond is not None else "")


def _cell_md(cell: GridCell | None) -> str:
    if cell is None:
        return "–"
    return f"{_MD_MARK[cell.held]} {_md(cell.key)}".rstrip()


def grid_markdown(grid: ClaimGrid) -> str:
    """The verdict grid as a GitHub-flavoured Markdown table.

    Parameters
    ----------
    grid : ClaimGrid

    Returns
    -------
    str
        A header line (``| claim of the paper | `preset` | ...``, the
        conditions under the preset after ``<br>``), the separator and one
        line per claim (its short name and, in italics, the paper's source;
        then per column ✅ held, ❌ did not hold or ➖ not checked and the key
        figure, ``–`` where a column has no such claim), ending with a
        newline. Pipes in texts are escaped.
    """
    ideal = grid.has_conditions
    lines = ["| claim of the paper | " + " | ".join(_header_md(c, ideal) for c in grid.columns)
             + " |", "|---|" + "---|" * len(grid.columns)]
    for r in grid.rows:
        head = f"{_md(r.name)} · *{_md(r.source)}*"
        lines.append("| " + " | ".join([head, *(_cell_md(c) for c in r.cells)]) + " |")
    return "\n".join(lines) + "\n"

