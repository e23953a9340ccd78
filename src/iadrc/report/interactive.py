"""Interactive figures of the HTML report: dygraphs charts from binned, quantised series.

A chart is one panel of :func:`iadrc.report.figures.case_figure` (a channel's
outputs or its effort, a rotor row, an observer unit) as data for dygraphs
(https://dygraphs.com/, MIT; the library is inlined from
``iadrc/report/assets``): hover a chart to read every line's value at that
instant, drag to zoom (double-click resets), and tick a controller at the top
of the page to show or hide its lines in every chart. The PNG figures stay
the static fallback (shown when the browser runs no JavaScript).

Every series is binned over the run (:func:`iadrc.report.figures.envelope`:
per bin the smallest value, the mean - for an effort a moving average - and
the largest, drawn as a line with its band), each of the three quantised to
16 bits against the series' own range, delta-coded and deflated (the browser
inflates it with its ``DecompressionStream``), so the page's size is bounded:
:func:`chart_bins` picks the bins per series from the page's budget
(:data:`PAGE_BUDGET`).
"""

from __future__ import annotations

import base64
import html
import json
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from typing import Any

import numpy as np

from ..presets import Preset
from ..scenarios import Scenario
from ..sim import SimResult
from .figures import (
    COLORS,
    EFFORT_LABEL,
    EFFORT_SMOOTH_S,
    LABELS,
    OUTPUT_LABEL,
    STYLES,
    Z3_LABEL,
    Trace,
    case_panels,
    envelope,
    observer_traces,
    run_trace,
)

__all__ = ["PAGE_BUDGET", "MIN_BINS", "MAX_BINS", "OBSERVER_ZERO", "Chart", "case_charts",
           "observer_charts",
           "chart_bins", "encode_charts", "encode_page", "charts_script", "dygraphs_assets"]

#: Bytes of chart data a page may hold (its figures' share of the 5 MB page).
PAGE_BUDGET = 2_500_000
#: Fewest and most bins per series (a run of 50 s at 400 bins: 0.125 s a bin).
MIN_BINS, MAX_BINS = 100, 1000
#: Page bytes per bin of a series, as first planned: 3 values x 2 bytes, base64 (x 4/3),
#: deflated (the default study measured 2.7: delta-coded smooth curves shrink several-fold;
#: under sensor noise alone 6.6). :func:`encode_page` measures and re-bins when over.
_BYTES_PER_BIN = 3
_LEVELS = 0x10000
_HALF = 0x8000


@dataclass(frozen=True)
class Chart:
    """One interactive panel before encoding.

    Attributes
    ----------
    title : str
        Shown above the chart.
    ylabel : str
        The y-axis label with its unit.
    traces : sequence of Trace
        The lines; ``kind`` selects the colour and the page's controller
        toggles (``"reference"``, ``"true"`` and ``"limit"`` are always shown).
    t_end : float
        The run's duration (end of the last bin), s.
    smooth_s : float
        The filtered line's moving average (:func:`iadrc.report.figures.envelope`), s:
        :data:`iadrc.report.figures.EFFORT_SMOOTH_S` for an effort and the rotor
        speeds, 0 (the bin mean) otherwise.
    """

    title: str
    ylabel: str
    traces: tuple[Trace, ...]
    t_end: float
    smooth_s: float = 0.0


def case_charts(scenario: Scenario, case_index: int, results: Mapping[str, SimResult],
                rotor_limits: tuple[float, float] | None = None,
                panels: tuple[dict[str, tuple[list[Trace], list[Trace]]], list[str]] | None = None,
                ) -> tuple[list[Chart], list[str]]:
    """The charts of one case: per excited channel its outputs and its effort, then rotors.

    Parameters
    ----------
    scenario : Scenario
    case_index : int
        The case; it is the run index in every result.
    results : mapping of kind to SimResult
    rotor_limits : tuple of float, optional
        ``(omega_min, omega_max)``, rad/s: with rotor speeds in the results, a
        chart of each controller's highest rotor speed against the limit.
    panels : tuple, optional
        :func:`iadrc.report.figures.case_panels` of the case, when the caller
        has them already.

    Returns
    -------
    charts : list of Chart
    left_out : list of str
        The scored channels the case does not excite
        (:func:`iadrc.report.figures.excited`), named under the charts.
    """
    traces, left_out = panels if panels is not None else case_panels(scenario, case_index,
                                                                      results)
    charts: list[Chart] = []
    t_end = scenario.duration
    for ch, (outs, efforts) in traces.items():
        charts.append(Chart(f"{ch}: output and reference", OUTPUT_LABEL[ch], tuple(outs), t_end))
        if any(tr.t.size for tr in efforts):       # none without the loop's signals
            charts.append(Chart(f"{ch}: control effort", EFFORT_LABEL[ch], tuple(efforts),
                                t_end, EFFORT_SMOOTH_S))
    if rotor_limits is not None:
        rot = [run_trace(k, r, case_index, r.t[r.valid(case_index)],
                         r.rotor_speeds[case_index, r.valid(case_index)].max(axis=1))
               for k, r in results.items() if r.rotor_speeds is not None]
        if rot:
            lim = Trace("limit", "ω max", np.array([0.0, t_end]),
                        np.full(2, float(rotor_limits[1])))
            charts.append(Chart("highest of the four rotor speeds", "rotor speed (rad/s)",
                                (*rot, lim) if np.isfinite(rotor_limits[1]) else tuple(rot),
                                t_end, EFFORT_SMOOTH_S))
    return charts, list(left_out)


#: An observer unit whose true total disturbance and estimate both stay within this of
#: zero throughout (m/s^2, rad/s^2) is left out of the page: the case does not excite it.
OBSERVER_ZERO = 1e-9


def observer_charts(scenario: Scenario, case_index: int, res: SimResult, preset: Preset,
                    traces: dict[str, tuple[Trace, Trace]] | None = None
                    ) -> tuple[list[Chart], list[str]]:
    """One chart per IADRC unit: the true total disturbance and the observer's ``z3``.

    The series of :func:`iadrc.report.figures.observer_traces` (``traces``,
    when the caller has them already).

    Returns
    -------
    charts : list of Chart
        Empty without observer signals or an IADRC section in the preset.
    left_out : list of str
        The units whose true disturbance and estimate both stay within
        :data:`OBSERVER_ZERO` of zero throughout (not charted).
    """
    if traces is None:
        traces = observer_traces(scenario, case_index, res, preset)
    out: list[Chart] = []
    left_out: list[str] = []
    for ch, (true, est) in (traces or {}).items():
        if est.stopped is None and not (np.abs(true.y) > OBSERVER_ZERO).any() \
                and not (np.abs(est.y) > OBSERVER_ZERO).any():
            left_out.append(ch)
            continue
        out.append(Chart(f"{ch}: total disturbance, true and LESO estimate z3",
                         f"{ch} ({Z3_LABEL[ch]})", (true, est), scenario.duration))
    return out, left_out


def chart_bins(n_series: int, budget: int = PAGE_BUDGET) -> int:
    """Bins per series so that ``n_series`` series fit ``budget`` bytes.

    Between :data:`MIN_BINS` and :data:`MAX_BINS`; a page with very many
    series can exceed the budget at :data:`MIN_BINS` (a test bounds the
    default report's page).
    """
    if n_series <= 0:
        return MAX_BINS
    return int(min(MAX_BINS, max(MIN_BINS, budget // (n_series * _BYTES_PER_BIN))))


def _quantise(lo: np.ndarray, mid: np.ndarray, hi: np.ndarray, bins: np.ndarray
              ) -> tuple[float, float, int, np.ndarray]:
    """A series' bins as uint16 about the centre of its range: ``(centre, step, m, q)``.

    ``q`` has shape (3, m): the lo, mid and hi rows over the bins ``0 .. m-1``
    (``m`` is one past the last bin with a sample: a stopped run ends there);
    a bin without a sample before it repeats the previous bin (the first one
    with a sample for those before it). A value is ``centre + step * (q -
    32768)``, within ``step / 2`` of the true one; centred, neither the
    encoding nor the decoding overflows for values up to the float maximum.
    """
    if bins.size == 0:
        return 0.0, 1.0, 0, np.zeros((3, 0), dtype="<u2")
    bottom = float(lo.min())
    top = float(hi.max())
    centre = bottom / 2 + top / 2
    # each end divided first: top - bottom may overflow near the float maximum
    step = top / (_LEVELS - 2) - bottom / (_LEVELS - 2)
    if not (math.isfinite(step) and step > 0.0):
        step = 1.0
    m = int(bins[-1]) + 1
    # every bin 0..m-1 takes the values of the latest bin with a sample at or before it
    idx = np.maximum(np.searchsorted(bins, np.arange(m), side="right") - 1, 0)
    q = np.empty((3, m), dtype="<u2")
    for j, v in enumerate((lo, mid, hi)):
        k = np.rint(v[idx] / step - centre / step) + _HALF
        q[j] = np.clip(k, 0, _LEVELS - 1).astype("<u2")
    return centre, step, m, q


def _pack(rows: Sequence[np.ndarray]) -> str:
    """uint16 rows, each delta-coded (mod 2^16), concatenated, deflated, base64."""
    parts = [np.diff(r.astype(np.int64), prepend=0).astype(np.uint16).astype("<u2")
             for r in rows]
    raw = np.concatenate(parts).tobytes() if parts else b""
    return base64.b64encode(zlib.compress(raw, 9)).decode("ascii")


def encode_charts(charts: Sequence[Chart], n_bins: int) -> list[dict[str, Any]]:
    """JSON-ready chart specifications (:func:`charts_script` draws them).

    Each is ``{"title", "y", "n", "dx", "v", "s": [series]}``: ``n`` bins of
    ``dx`` s (``n_bins``, or fewer when the chart's longest series has fewer
    samples); ``v`` every series' lo, mid and hi rows (:func:`_quantise`),
    delta-coded uint16, deflated (zlib) and base64-encoded; a series is
    ``{"l": label, "k": kind, "c": colour, "d": dashed, "o": centre,
    "q": step, "m": bins held, "stop": status text or null}`` and its value
    in a bin ``o + q * (v - 32768)``.
    """
    specs = []
    for ch in charts:
        # no finer than the samples: a bin holds at least one sample of the longest series
        n = max(1, min(n_bins, max((tr.t.size for tr in ch.traces), default=1)))
        dx = ch.t_end / n if ch.t_end > 0 else 1.0
        series = []
        rows: list[np.ndarray] = []
        for tr in ch.traces:
            bins, lo, mid, hi = envelope(tr.t, tr.y, ch.t_end, n, ch.smooth_s)
            centre, step, m, q = _quantise(lo, mid, hi, bins)
            rows += list(q)
            color = {"reference": "#000000", "true": "#000000", "limit": "#555555"}.get(
                tr.kind, COLORS.get(tr.kind, "#000000"))
            dashed = tr.kind in ("reference", "limit") or tr.reference \
                or STYLES.get(tr.kind, "-") != "-"
            label = tr.label if not tr.reference else f"{LABELS.get(tr.kind, tr.kind)} reference"
            series.append({"l": label, "k": tr.kind, "c": color, "d": dashed, "o": centre,
                           "q": step, "m": m, "stop": tr.stopped})
        # dygraphs sets the title and the axis label as HTML: escaped here
        specs.append({"title": html.escape(ch.title), "y": html.escape(ch.ylabel), "n": n,
                      "dx": dx,
                      "v": _pack(rows), "s": series})
    return specs


def encode_page(charts: Mapping[Any, tuple[Sequence[Chart], Sequence[str]]],
                budget: int = PAGE_BUDGET) -> tuple[dict[Any, list[dict[str, Any]]], int]:
    """Every chart of a page encoded (:func:`encode_charts`) within ``budget`` bytes of data.

    The bins per series start at :func:`chart_bins`; when the encoded data
    come out larger than ``budget`` they are cut in proportion and encoded
    again (not below :data:`MIN_BINS`).

    Returns
    -------
    specs : dict
        Per key of ``charts`` its encoded charts.
    n_bins : int
        The bins per series used.
    """
    n_series = sum(len(c.traces) for cs, _ in charts.values() for c in cs)
    n_bins = chart_bins(n_series, budget)
    while True:
        specs = {k: encode_charts(cs, n_bins) for k, (cs, _) in charts.items()}
        size = sum(len(json.dumps(sp, separators=(",", ":"))) for v in specs.values() for sp in v)
        if size <= budget or n_bins == MIN_BINS:
            return specs, n_bins
        n_bins = max(MIN_BINS, int(n_bins * budget / size * 0.95))


def dygraphs_assets() -> tuple[str, str]:
    """The inlined library: ``(javascript, css)`` (the source-map comment left out)."""
    base = resources.files("iadrc.report") / "assets"
    js = (base / "dygraph.min.js").read_text(encoding="utf-8")
    css = (base / "dygraph.min.css").read_text(encoding="utf-8")
    strip = [ln for ln in js.splitlines() if not ln.startswith("//# sourceMappingURL")]
    return "\n".join(strip), css.split("/*# sourceMappingURL")[0]


_SCRIPT = r"""
(function(){
if (typeof DecompressionStream !== 'function' || typeof Dygraph !== 'function') return;
document.documentElement.classList.add('js');
var specs = JSON.parse(document.getElementById('iadrc-charts').textContent);
var shown = {}, graphs = [];
function inflate(b64){
  var bin = atob(b64), bytes = new Uint8Array(bin.length);
  for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  var stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('deflate'));
  return new Response(stream).arrayBuffer().then(function(buf){
    var dv = new DataView(buf), n = buf.byteLength / 2, u = new Uint16Array(n);
    for (var i = 0; i < n; i++) u[i] = dv.getUint16(2 * i, true);
    return u;
  });
}
function columns(spec, u){
  var pos = 0, n = spec.n;
  return spec.s.map(function(s){
    var rows = [];
    for (var j = 0; j < 3; j++){
      var acc = 0, r = new Array(s.m);
      for (var i = 0; i < s.m; i++){
        acc = (acc + u[pos + i]) & 65535; r[i] = s.o + s.q * (acc - 32768);
      }
      pos += s.m; rows.push(r);
    }
    var col = new Array(n);
    for (var i = 0; i < n; i++) col[i] = i < s.m ? [rows[0][i], rows[1][i], rows[2][i]] : null;
    return col;
  });
}
function applyVisibility(g){
  g.iadrcKinds.forEach(function(k, j){
    var on = !(k in shown) || shown[k];
    if (g.visibility()[j] !== on) g.setVisibility(j, on);
  });
}
function draw(el, spec, cols){
  var n = spec.n, rows = [];
  for (var i = 0; i < n; i++){
    var row = [(i + 0.5) * spec.dx], any = false;
    cols.forEach(function(c){ row.push(c[i]); any = any || c[i] !== null; });
    if (any) rows.push(row);
  }
  var opts = {labels: ['t'].concat(spec.s.map(function(s){ return s.l; })),
    customBars: true, colors: spec.s.map(function(s){ return s.c; }), title: spec.title,
    ylabel: spec.y, xlabel: 'time (s)', legend: 'always', labelsSeparateLines: false,
    labelsDiv: el.nextElementSibling, digitsAfterDecimal: 3,
    strokeWidth: 1.3, fillAlpha: 0.25, titleHeight: 22, xLabelHeight: 16, yLabelWidth: 16,
    connectSeparatedPoints: false, series: {}, dateWindow: [0, n * spec.dx],
    underlayCallback: function(ctx, area, g){
      spec.s.forEach(function(s, j){
        if (!s.stop || !s.m || !g.visibility()[j]) return;
        var x = g.toDomXCoord(s.m * spec.dx);
        ctx.save(); ctx.strokeStyle = s.c; ctx.setLineDash([3, 3]);
        ctx.beginPath(); ctx.moveTo(x, area.y); ctx.lineTo(x, area.y + area.h); ctx.stroke();
        ctx.restore();
      });
    }};
  spec.s.forEach(function(s){ if (s.d) opts.series[s.l] = {strokePattern: [6, 3]}; });
  var g = new Dygraph(el, rows, opts);
  g.iadrcKinds = spec.s.map(function(s){ return s.k; });
  var notes = [];
  spec.s.forEach(function(s){
    if (s.stop && s.m) notes.push({series: s.l, x: (s.m - 0.5) * spec.dx, shortText: 'X',
                                   text: 'stopped: ' + s.stop, cssClass: 'iadrc-stop'});
  });
  g.ready(function(){ g.setAnnotations(notes); applyVisibility(g); });
  graphs.push(g);
  el.dataset.drawn = '1';
}
function fallback(){ document.documentElement.classList.remove('js'); }
function build(el){
  if (el.dataset.built) return;
  el.dataset.built = '1';
  var spec = specs[+el.dataset.chart];
  inflate(spec.v).then(function(u){ draw(el, spec, columns(spec, u)); }).catch(fallback);
}
function buildIn(root){
  root.querySelectorAll('.dg').forEach(function(el){ build(el); });
}
document.querySelectorAll('details.charts').forEach(function(d){
  d.addEventListener('toggle', function(){ if (d.open) buildIn(d); });
  if (d.open) buildIn(d);
});
document.querySelectorAll('input.kind').forEach(function(box){
  shown[box.dataset.kind] = box.checked;
  box.addEventListener('change', function(){
    shown[box.dataset.kind] = box.checked;
    graphs.forEach(applyVisibility);
  });
});
})();
"""


def charts_script(specs: Sequence[dict[str, Any]]) -> str:
    """The page's script block: the chart data as JSON, the library and the drawing code."""
    js, _ = dygraphs_assets()
    data = json.dumps(list(specs), separators=(",", ":"), allow_nan=False)
    # the data sit in a script element: every '<' escaped (JSON's \u003c), so nothing in
    # them can close the element or open a comment
    data = data.replace("<", "\\u003c")
    return (f"<script type='application/json' id='iadrc-charts'>{data}</script>"
            f"<script>{js}</script><script>{_SCRIPT}</script>")
