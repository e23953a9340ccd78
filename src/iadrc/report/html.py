"""The HTML report: the verdict, claims, readings, figures and metric tables.

The page is self-contained: the figures are interactive
(:mod:`iadrc.report.interactive`: dygraphs charts whose data sit in the page),
the comparison and 3-D path figures embedded PNGs. Only the charts' static
fallback, the PNG files in ``figures/`` beside it, is outside: a browser that
cannot draw the charts (no JavaScript, or no ``DecompressionStream``) shows
those instead.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..io import atomic_write
from ..scenarios import Scenario
from ..study import Claim
from ..study.rows import opi_reference
from .figures import EFFORT_SMOOTH_S, LABELS, left_out_note
from .grid import GRID_CSS, claim_grid, details_html, grid_html
from .interactive import Chart, charts_script, dygraphs_assets, encode_page
from .tasks import TABLE_CSS, verdict_table
from .verdict import verdict_html, verdict_rows

__all__ = ["render_report", "write_report", "scenario_readings"]

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:2em auto;
max-width:1200px;color:#222;line-height:1.4}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.85em}
th,td{border:1px solid #ccc;padding:0.25em 0.5em;text-align:left;vertical-align:top}
th{background:#f3f3f3} td.num{text-align:right;font-variant-numeric:tabular-nums}
.na{color:#777}.bad{color:#b00020} img{max-width:100%} pre{background:#f7f7f7;
padding:0.6em;font-size:0.8em;white-space:pre-wrap} h2{border-bottom:2px solid #ddd}
nav a{margin-right:1em}
.kinds{position:sticky;top:0;background:#fff;padding:0.3em 0;border-bottom:1px solid #ddd;
z-index:5;font-size:0.9em} .kinds label{margin-right:1em}
details{margin:0.4em 0} summary{cursor:pointer;font-weight:600}
.cg{display:grid;grid-template-columns:1fr 1fr;gap:4px 20px;margin:0.3em 0}
.dg{height:190px} .lg{font-size:0.75em;min-height:1.2em;color:#333}
.iadrc-stop{background:#fff !important;color:#b00020 !important;font-weight:bold}
html.js .fb{display:none} html:not(.js) .cg{display:none}
.note{font-size:0.8em;color:#555}
"""

_METRIC_COLS = (
    ("controller", "controller", None), ("channel", "channel", None), ("status", "status", None),
    ("itae", "ITAE (SI)", 4), ("usqr", "USQR", 4), ("uabs", "UABS", 4), ("opi", "OPI", 3),
    ("overshoot_pct", "overshoot %", 3), ("settling_s", "settling 2 % (s)", 3),
    ("peak_error", "peak error after events", 3), ("peak_error_pct", "peak error %", 3),
    ("max_coupling", "max coupling", 3),
)


def _e(s: Any) -> str:
    return html.escape(str(s))


def _num(v: Any, digits: int | None) -> str:
    if v is None:
        return '<span class="na">–</span>'
    if digits is None or isinstance(v, str):
        return _e(v)
    return f"{v:.{digits}g}"


def _img(png: bytes, alt: str) -> str:
    b64 = base64.b64encode(png).decode("ascii")
    return f'<p><img alt="{_e(alt)}" src="data:image/png;base64,{b64}"></p>'


def _table(head: Sequence[str], body: Sequence[Sequence[str]]) -> str:
    h = "".join(f"<th>{x}</th>" for x in head)
    rows = "".join("<tr>" + "".join(cells) + "</tr>" for cells in body)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{rows}</tbody></table>"


def scenario_readings(scenario: Scenario) -> str:
    """The leading comment block of a scenario file (its documented readings), or ""."""
    try:
        lines = Path(scenario.source).read_text().splitlines()
    except OSError:
        return ""
    out = []
    for ln in lines:
        if not ln.startswith("#"):
            break
        out.append(ln[1:].removeprefix(" "))
    return "\n".join(out).strip()


def _anchor(*parts: str) -> str:
    return "-".join(p.replace(" ", "_") for p in parts)


def render_report(
    *,
    title: str,
    provenance: Mapping[str, Any],
    scenarios: Mapping[str, Scenario],
    presets: Sequence[str],
    kinds: Sequence[str],
    rows: Sequence[Mapping[str, Any]],
    claims: Sequence[Claim],
    figures: Mapping[tuple[str, str, str, str], str] | None = None,
    embedded: Mapping[tuple[str, str, str, str], bytes] | None = None,
    charts: Mapping[tuple[str, str, str, str], tuple[Sequence[Chart], Sequence[str]]]
    | None = None,
    verdict_png: bytes | None = None,
    notes: Sequence[str] = (),
    vehicles: Sequence[tuple[str, Sequence[str], Any, Any]] = (),
) -> str:
    """The report as one self-contained HTML document.

    Parameters
    ----------
    title : str
    provenance : mapping
        Shown as a table (version, date, command, presets, ...).
    scenarios : mapping of name to Scenario
    presets, kinds : sequence of str
    rows : sequence of dict
        Metric rows (:func:`iadrc.study.metric_rows`).
    claims : sequence of Claim
        Shown as the verdict grid (:func:`iadrc.report.grid.grid_html`: one
        column per ``preset`` label, in order), then the notes, then what was
        measured (:func:`iadrc.report.grid.details_html`).
    figures : mapping, optional
        ``(preset, scenario, case, "case" | "observer")`` to the PNG file's
        path relative to the page: the static fallback of the charts (shown
        without JavaScript, and linked).
    embedded : mapping, optional
        ``(preset, scenario, case, "path")`` to PNG bytes embedded in the page.
    charts : mapping, optional
        ``(preset, scenario, case, "case" | "observer")`` to the charts of
        :func:`iadrc.report.interactive.case_charts` or ``observer_charts``
        (charts, the channels or units left out). Every series is binned
        to :func:`iadrc.report.interactive.chart_bins` bins for the page's budget.
    verdict_png : bytes, optional
        :func:`iadrc.report.figures.verdict_figure` as PNG, shown after the
        verdict's summary lines, before its table.
    notes : sequence of str
        Extra paragraphs (plain text) after the claims.
    vehicles : sequence, optional
        ``(vehicle, verdict lines, figures, targets met)`` per vehicle
        (:class:`iadrc.study.tasks.VehicleTasks`): a verdict grid over ``iadrc
        compare``'s tasks each (:func:`iadrc.report.tasks.verdict_table`), right
        after the study's verdict.

    Returns
    -------
    str
    """
    figures = figures or {}
    embedded = embedded or {}
    charts = charts or {}
    _, dg_css = dygraphs_assets() if charts else ("", "")
    out = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{_e(title)}"
           f"</title><style>{_CSS}{GRID_CSS}{TABLE_CSS if vehicles else ''}{dg_css}</style>"
           f"</head><body><h1>{_e(title)}</h1>"]
    nav = " ".join(f'<a href="#{_anchor(p)}">preset {_e(p)}</a>' for p in presets)
    vnav = "<a href='#vehicles'>vehicles</a> " if vehicles else ""
    out.append(f"<nav><a href='#verdict'>verdict</a> {vnav}<a href='#claims'>claims</a> "
               f"<a href='#provenance'>provenance</a> <a href='#readings'>readings</a> "
               f"{nav}</nav>")
    out.append("<h2 id='verdict'>Which controller flies each case best</h2>"
               + verdict_html(verdict_rows(rows, kinds), kinds, LABELS,
                              figure=_img(verdict_png, "the OPI of every case per controller")
                              if verdict_png else ""))
    if vehicles:
        out.append("<h2 id='vehicles'>Which controller flies each vehicle</h2><p>The tasks "
                   "of <code>iadrc compare</code> (docs/design.md) under the realistic "
                   "conditions at each vehicle's own control period: the IADRC of its "
                   "<code>robust-&lt;vehicle&gt;</code> preset where one is packaged, the "
                   "other kinds designed by the rules.</p>")
        for name, lines, figs, met in vehicles:
            items = "".join(f"<li>{_e(v)}</li>" for v in lines)
            out.append(f"<h3 id='{_e(_anchor('vehicle', name))}'>{_e(name)}</h3><ul>{items}</ul>"
                       + verdict_table(figs, met))
    out.append("<h2 id='claims'>Claims of the paper against the measurements</h2>")
    grid = claim_grid(claims)
    out.append(grid_html(grid))
    for n in notes:
        out.append(f"<p>{_e(n)}</p>")
    out.append("<h3 id='claims-details'>What was measured</h3>" + details_html(grid))

    prov_rows = [[f"<th>{_e(k)}</th>", f"<td>{_e(v)}</td>"] for k, v in provenance.items()
                 if not isinstance(v, dict | list)]
    out.append("<h2 id='provenance'>Provenance</h2>" + _table(["item", "value"], prov_rows))
    out.append(
        "<p>Controllers: " + ", ".join(_e(LABELS.get(k, k)) + f" (<code>{_e(k)}</code>)"
                                       for k in kinds)
        + ". Scenarios: " + ", ".join(f"<code>{_e(s)}</code>" for s in scenarios) + ".</p>")

    out.append("<h2 id='readings'>Scenarios and the readings adopted</h2>")
    for name, sc in scenarios.items():
        out.append(f"<details><summary>{_e(name)}: {_e(sc.description)}</summary>"
                   f"<p>Paper: {_e(sc.paper)}; "
                   f"{sc.duration:g} s, T = {sc.T:g} s, h = {sc.h:g} s; cases: "
                   + ", ".join(f"<code>{_e(c.name)}</code>" for c in sc.cases) + ".</p>")
        text = scenario_readings(sc)
        if text:
            out.append(f"<pre>{_e(text)}</pre>")
        out.append("</details>")

    encoded, n_bins = encode_page(charts)
    specs: list[dict[str, Any]] = []
    if charts:
        boxes = " ".join(f"<label><input type='checkbox' class='kind' data-kind='{_e(k)}' "
                         f"checked> {_e(LABELS.get(k, k))}</label>" for k in kinds)
        out.append("<h2 id='figures'>Figures and tables per preset</h2>"
                   "<p class='note'>Open a scenario to draw its figures. Hover a chart to read "
                   "every line at that instant; drag across it to zoom, double-click to zoom "
                   "out. Each line is the mean over bins (for the effort and the rotor speeds "
                   f"a {EFFORT_SMOOTH_S:g} s moving average) of "
                   f"at most {max(sc.duration for sc in scenarios.values()) / n_bins:.3g} s (or "
                   "of one control period, when that is longer) with the band of the raw "
                   "values in the bin (the effort under sensor noise "
                   "reads as its band); a stopped run ends at a dashed line and an X "
                   "(hover it for the status). The full time series are in data/ (unless "
                   "the run was asked for none).</p>"
                   f"<div class='kinds'>Show: {boxes}</div>")
    for p in presets:
        out.append(_preset_html(p, scenarios, kinds, rows, figures, embedded, charts, encoded,
                                specs))
    ref = _e(LABELS.get(r, r)) if (r := opi_reference(kinds)) is not None else "reference"
    out.append(
        "<h2>Definitions</h2><p>ITAE = ∫ t |r − y| dt in m s² or rad s²; USQR = ∫ u² dt, "
        "UABS = ∫ |u| dt with u the applied wrench channel (thrust deviation f_t − m g in N for "
        "z, torques in N·m); OPI per eq. (28) with the default weights, each term divided by the "
        f"{ref}'s on the same case ({ref} = 1 when every unit is excited; lower is better). "
        "Overshoot and 2 % settling per reference step (worst step shown); peak error (m or "
        "deg) from the first disturbance or parameter change on, in % of the setpoint at the "
        "event; max coupling (m or deg): largest deviation of a channel not stepped after "
        "another channel's step. '–' means not applicable, never settled, or the run stopped "
        "(its status says when and why).</p>")
    if specs:
        out.append(charts_script(specs))
    out.append("</body></html>")
    return "\n".join(out)


def _preset_html(
    p: str, scenarios: Mapping[str, Scenario], kinds: Sequence[str],
    rows: Sequence[Mapping[str, Any]], figures: Mapping[tuple[str, str, str, str], str],
    embedded: Mapping[tuple[str, str, str, str], bytes],
    charts: Mapping[tuple[str, str, str, str], tuple[Sequence[Chart], Sequence[str]]],
    encoded: Mapping[tuple[str, str, str, str], list[dict[str, Any]]],
    specs: list[dict[str, Any]],
) -> str:
    """One preset's section: per scenario its status table, then (collapsed) its cases."""
    out: list[str] = []
    out.append(f"<h2 id='{_anchor(p)}'>Preset {_e(p)}</h2>")
    for sname, sc in scenarios.items():
        out.append(f"<h3 id='{_anchor(p, sname)}'>{_e(sname)} — {_e(sc.paper)}</h3>")
        out.append(_status_table(p, sname, sc, kinds, rows))
        out.append(f"<details class='charts'><summary>{_e(sname)}: figures and metrics "
                   f"of {sc.n_cases} case{'s' if sc.n_cases != 1 else ''}</summary>")
        for c in sc.cases:
            out.append(f"<h4>{_e(sname)} / {_e(c.name)}: {_e(c.description)}</h4>")
            for kind in ("case", "path", "observer"):
                key = (p, sname, c.name, kind)
                if key in charts:
                    out.append(_charts_html(encoded[key], charts[key][1], specs,
                                            figures.get(key), observer=kind == "observer"))
                elif key in figures:
                    out.append(f"<p><img alt='{_e(' '.join(key))}' "
                               f"src='{_e(figures[key])}'></p>")
                png = embedded.get(key)
                if png:
                    out.append(_img(png, f"{p} {sname} {c.name} {kind}"))
            mine = [r for r in rows
                    if r["preset"] == p and r["scenario"] == sname and r["case"] == c.name]
            out.append(_metric_table(mine))
        out.append("</details>")
    return "\n".join(out)


def _charts_html(encoded: Sequence[dict[str, Any]], left_out: Sequence[str],
                 specs: list[dict[str, Any]], fallback: str | None, observer: bool = False
                 ) -> str:
    """A grid of chart placeholders (their specs appended to ``specs``) and the PNG fallback."""
    cells = []
    for spec in encoded:
        cells.append(f"<div><div class='dg' data-chart='{len(specs)}'></div>"
                     "<div class='lg'></div></div>")
        specs.append(spec)
    html_ = f"<div class='cg'>{''.join(cells)}</div>"
    if left_out and observer:
        html_ += ("<p class='note'>Not shown (the true total disturbance and the estimate "
                  "are zero throughout: the case does not excite them): "
                  + ", ".join(f"<code>{_e(c)}</code>" for c in left_out) + ".</p>")
    elif left_out:
        html_ += (f"<p class='note'>Not shown ({_e(left_out_note(left_out))}): "
                  + ", ".join(f"<code>{_e(c)}</code>" for c in left_out) + ".</p>")
    if fallback:   # shown where the charts cannot be drawn (no script, or no inflating)
        html_ += (f"<p class='fb'><img alt='static figure' loading='lazy' "
                  f"src='{_e(fallback)}'></p>"
                  f"<p class='note'>Static figure: <a href='{_e(fallback)}'>{_e(fallback)}</a></p>")
    return html_


def _status_table(
    preset: str, sname: str, sc: Scenario, kinds: Sequence[str],
    rows: Sequence[Mapping[str, Any]],
) -> str:
    """Run status of every case (rows) and controller (columns) of one scenario."""
    st_rows = []
    for c in sc.cases:
        cells = [f"<td>{_e(c.name)}</td>"]
        for k in kinds:
            r = next((r for r in rows if r["preset"] == preset and r["scenario"] == sname
                      and r["case"] == c.name and r["controller"] == k), None)
            s = "not run" if r is None else r["status"]
            cls = "" if s == "ok" else " class='bad'"
            cells.append(f"<td{cls}>{_e(s)}</td>")
        st_rows.append(cells)
    return _table(["case"] + [_e(LABELS.get(k, k)) for k in kinds], st_rows)


def _metric_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The metric rows of one case, columns :data:`_METRIC_COLS`."""
    body = []
    for r in rows:
        cells = []
        for key, _, digits in _METRIC_COLS:
            v = r[key]
            if key == "channel":
                v = f"{v} ({r['unit']})"
            klass = " class='num'" if digits is not None else ""
            if key == "status" and v != "ok":
                klass = " class='bad'"
            cells.append(f"<td{klass}>{_num(v, digits)}</td>")
        body.append(cells)
    return _table([h for _, h, _ in _METRIC_COLS], body)


def write_report(path: str | Path, document: str) -> Path:
    """Write the HTML document atomically (temporary name, then rename)."""
    path = Path(path)
    with atomic_write(path, encoding="utf-8") as fh:
        fh.write(document)
    return path
