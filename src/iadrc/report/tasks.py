"""The tasks' verdict for one vehicle: the grid as text and as HTML, and its sentences.

One rendering of :mod:`iadrc.study.tasks`' figures, read by ``iadrc compare``
(its printout and ``verdict.html``) and by ``iadrc reproduce``'s report (one grid
per packaged vehicle). Rows are the tasks, columns the kinds, each cell its key
figure (lower is better); a row's best is the least figure that flew and, for
an absolute target, meets it (a row no kind meets has none).
"""

from __future__ import annotations

import html
import math

from ..study.tasks import REACH_WITHIN, TASKS, TaskResult, row_best, verdict_lines

__all__ = ["CLOSE", "grid_lines", "verdict_table", "verdict_lines", "TABLE_CSS"]
# (verdict_lines, the sentences, is iadrc.study.tasks', re-exported beside the grids)

#: A cell within this factor of the row's best is "close"; beyond it "behind".
CLOSE = 1.5

#: The styles of :func:`verdict_table`.
TABLE_CSS = """
table.tasks { border-collapse: collapse; margin-top: 1em; }
table.tasks th, table.tasks td { border: 1px solid #bbb; padding: 0.35em 0.8em;
  text-align: right; }
table.tasks th:first-child, table.tasks tr th { text-align: left; }
.key span { padding: 0.1em 0.6em; margin-right: 0.8em; }
"""


def _cell(r: TaskResult) -> str:
    """A cell's text: the figure, or the first words of the status."""
    return f"{r.value:.3g}" if r.flew else r.status.split(" at ")[0].split(" (")[0]


def grid_lines(figures: dict[str, dict[str, TaskResult]]) -> list[str]:
    """The verdict grid as text: one row per task, one column per kind (* the best)."""
    kinds = list(figures)
    width = max(len(t.label) for t in TASKS) + 6
    head = f"{'task':<{width}}" + "".join(f"{k:>14}" for k in kinds)
    lines = [head]
    for t in TASKS:
        row = {k: figures[k][t.key] for k in kinds}
        best = row_best(row, t)
        cells = "".join(f"{_cell(r) + ('*' if r.flew and r.value == best else ' '):>14}"
                        for r in row.values())
        lines.append(f"{t.label + ' (' + t.unit + ')':<{width}}{cells}")
    return lines


def _colour(r: TaskResult, best: float) -> str:
    """The cell's background against the row's best."""
    if not r.flew:
        return "#f4b6b6"
    if r.value <= best or (best == 0 and r.value == 0):
        return "#9fdc9f"
    if best > 0 and r.value <= CLOSE * best:
        return "#dff2c4"
    return "#f7dc9c"


def verdict_table(figures: dict[str, dict[str, TaskResult]],
                  met: dict[str, bool | None]) -> str:
    """The grid as an HTML table (class ``tasks``) coloured against each row's best, and its key.

    Parameters
    ----------
    figures : dict
        ``{kind: {task key: TaskResult}}`` (:func:`iadrc.study.tasks.fly_tasks`).
    met : dict
        The IADRC's targets (:func:`iadrc.study.tasks.targets_met`; empty: not judged).
    """
    esc = html.escape
    kinds = list(figures)
    rows = []
    for t in TASKS:
        row = {k: figures[k][t.key] for k in kinds}
        best = row_best(row, t)
        tds = "".join(
            f'<td style="background:{_colour(r, best)}">{esc(_cell(r))}'
            f'{" ★" if r.flew and r.value == best else ""}</td>' for r in row.values())
        m = met.get(t.key)
        mark = "—" if m is None else ("met" if m else "not met")
        none = ("" if math.isfinite(best) else " (no kind meets it)"
                if any(r.flew for r in row.values()) else " (no kind flies it)")
        rows.append(f"<tr><th>{esc(t.label)} ({esc(t.unit)})</th>{tds}"
                    f"<td>{esc(t.target)}{none}: <b>{mark}</b></td></tr>")
    ths = "".join(f"<th>{esc(k)}</th>" for k in kinds)
    head = f"<tr><th>task (lower is better)</th>{ths}<th>IADRC target</th></tr>"
    return f"""<table class="tasks">{head}
{''.join(rows)}</table>
<p class="key"><span style="background:#9fdc9f">best of the row ★</span>
<span style="background:#dff2c4">within {CLOSE:g}x the best</span>
<span style="background:#f7dc9c">further behind</span>
<span style="background:#f4b6b6">no figure: the run stopped, or the step was not
reached within {REACH_WITHIN:g} s (its status)</span></p>"""
