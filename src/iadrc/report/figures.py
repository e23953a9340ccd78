"""Figures in the layout of the paper's Figs. 4-12 (matplotlib, Agg backend).

Per study case: :func:`case_figure` draws, for each scored channel, the
reference and the three controllers' outputs (left) and their control effort
(right); :func:`observer_figure` draws the IADRC observers' estimate ``z3`` of
the total disturbance against the true one
(:func:`iadrc.sim.signals.total_disturbance`); for a scenario with the x-y
position loop, :func:`path_figure` draws the 3-D path, the top view and the
position error against time. Only the valid samples of a stopped
run are drawn (never NaN lines) and the stop is marked with a cross and a
note in the legend. Colours are fixed per controller (:data:`COLORS`).
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..io import atomic_write  # noqa: E402
from ..presets import Preset  # noqa: E402
from ..scenarios import Scenario  # noqa: E402
from ..sim import SimResult  # noqa: E402
from ..sim.signals import effort, output, reference, to_display, total_disturbance  # noqa: E402
from ..vocab import UNIT_CHANNELS  # noqa: E402

__all__ = ["COLORS", "STYLES", "LABELS", "case_figure", "observer_figure", "path_figure",
           "figure_png", "save_png"]

#: One colour per controller, the same in every figure.
COLORS: dict[str, str] = {"iadrc": "#1f77b4", "lpid": "#d62728", "nlpid": "#2ca02c",
                          "se3": "#9467bd", "cascade": "#ff7f0e"}
#: Line style per controller (the NLPID dashed: with gains close to the LPID's it may overlap).
STYLES: dict[str, str] = {"iadrc": "-", "lpid": "-", "nlpid": "--", "se3": "-", "cascade": "-."}
#: Legend labels.
LABELS: dict[str, str] = {"iadrc": "IADRC", "lpid": "LPID", "nlpid": "NLPID", "se3": "SE3",
                          "cascade": "PX4 cascade"}

_OUTPUT_LABEL = {
    "x": "x (m)", "y": "y (m)", "z": "altitude z (m)",
    "phi": "roll φ (deg)", "theta": "pitch θ (deg)", "psi": "yaw ψ (deg)",
}
_EFFORT_LABEL = {
    "z": "f_t − m g (N)", "phi": "τ_x (N·m)", "theta": "τ_y (N·m)", "psi": "τ_z (N·m)",
    "x": "a_x command (m/s²)", "y": "a_y command (m/s²)",
}
_Z3_LABEL = {"z": "m/s²", "phi": "rad/s²", "theta": "rad/s²", "psi": "rad/s²"}
_DPI = 80


def _label(kind: str, res: SimResult, run: int) -> str:
    lab = LABELS.get(kind, kind)
    return lab if res.status[run] == 0 else f"{lab} ({res.status_name(run)})"


def _mark_stop(ax, res: SimResult, run: int, t: np.ndarray, y: np.ndarray, color: str) -> None:
    if res.status[run] != 0 and y.size:
        ax.plot(t[-1], y[-1], marker="x", color=color, ms=9, mew=2)
        ax.axvline(t[-1], color=color, ls=":", lw=1)


def _finite(series: list[np.ndarray]) -> np.ndarray:
    parts = [np.asarray(s, dtype=float).ravel() for s in series]
    v = np.concatenate(parts) if parts else np.zeros(0)
    return v[np.isfinite(v)]


def _limits(ax, base: list[np.ndarray], extra: Sequence[np.ndarray] = ()) -> None:
    """Fit the y-axis to ``base`` (reference, finished runs) and to ``extra``.

    ``extra`` (the valid part of stopped runs) widens the axis by at most one
    more span of ``base`` either side.
    """
    b = _finite(base)
    e = _finite(list(extra))
    if b.size == 0:
        b, e = e, np.zeros(0)
    if b.size == 0:
        return
    lo, hi = float(b.min()), float(b.max())
    span = hi - lo if hi > lo else max(abs(hi) * 0.2, 1e-3)
    if e.size:
        lo = max(min(lo, float(e.min())), lo - span)
        hi = min(max(hi, float(e.max())), hi + span)
    pad = 0.08 * (hi - lo) if hi - lo > 1e-9 * max(abs(hi), 1.0) else max(abs(hi) * 0.1, 1e-3)
    ax.set_ylim(lo - pad, hi + pad)


def case_figure(
    scenario: Scenario,
    case_index: int,
    results: Mapping[str, SimResult],
    title: str = "",
    rotor_limits: tuple[float, float] | None = None,
) -> Figure:
    """Outputs and control effort of one study case, all controllers overlaid.

    Parameters
    ----------
    scenario : Scenario
    case_index : int
        Index of the case; it is the run index in every result.
    results : mapping of kind to SimResult
        One result per controller (runs = the scenario's cases).
    title : str
        Figure title (e.g. the preset and the paper's figure number).
    rotor_limits : tuple of float, optional
        ``(omega_min, omega_max)``, rad/s: with results that hold rotor
        speeds (a realistic world), a last row shows them against these limits
        and the commanded thrust against the applied one.

    Returns
    -------
    matplotlib.figure.Figure
        One row per scored channel: left the reference (black, dashed) and the
        outputs (m, deg), right the effort (N, N m; m/s^2 for the x-y loop's
        acceleration commands). The y-range of the outputs follows the
        reference and the runs that finished, so a diverging run may leave the
        axes (its stop is marked).
    """
    chans = scenario.channels
    rotors = rotor_limits is not None and any(r.rotor_speeds is not None
                                              for r in results.values())
    n_rows = len(chans) + (1 if rotors else 0)
    fig, axes = plt.subplots(n_rows, 2, figsize=(11.0, 1.9 * n_rows + 0.8),
                             sharex=True, squeeze=False)
    hover = scenario.plant.hover_thrust
    run = case_index
    case = scenario.cases[case_index]
    for row, ch in enumerate(chans):
        ax_y, ax_u = axes[row]
        fit_y: list[np.ndarray] = []
        fit_u: list[np.ndarray] = []
        stop_y: list[np.ndarray] = []
        stop_u: list[np.ndarray] = []
        derived = scenario.position_loop and ch in ("phi", "theta")
        if not derived:
            t_full = scenario.time_grid()
            full = np.asarray(to_display(ch, case.reference(ch, t_full)))
            ax_y.plot(t_full, full, color="k", ls="--", lw=1.0, label="reference")
            fit_y.append(full)
        for kind, res in results.items():
            sl = res.valid(run)
            t = res.t[sl]
            col = COLORS.get(kind, "k")
            y = to_display(ch, output(res, ch)[run, sl])
            if derived:  # each controller's position loop derives its own reference
                r = to_display(ch, reference(res, ch)[run, sl])
                ax_y.plot(t, r, color=col, ls="--", lw=0.8, alpha=0.7)
            ls = STYLES.get(kind, "-")
            ax_y.plot(t, y, color=col, lw=1.1, ls=ls, label=_label(kind, res, run))
            _mark_stop(ax_y, res, run, t, y, col)
            if ch in ("x", "y"):
                try:
                    u = res.signal("pos.ax" if ch == "x" else "pos.ay")[run, sl]
                except KeyError:
                    u = np.zeros(0)
            else:
                u = effort(res, ch, hover)[run, sl]
            if u.size:
                ax_u.plot(t, u, color=col, lw=0.9, ls=ls)
                _mark_stop(ax_u, res, run, t, u, col)
            ok = res.status[run] == 0
            (fit_y if ok else stop_y).append(np.asarray(y))
            if derived:
                (fit_y if ok else stop_y).append(np.asarray(r))
            (fit_u if ok else stop_u).append(np.asarray(u))
        _limits(ax_y, fit_y, stop_y)
        _limits(ax_u, fit_u, stop_u)
        ax_y.set_ylabel(_OUTPUT_LABEL[ch])
        ax_u.set_ylabel(_EFFORT_LABEL[ch])
        for ax in (ax_y, ax_u):
            ax.grid(True, alpha=0.3)
    if rotors and rotor_limits is not None:
        _rotor_row(axes[-1], results, run, rotor_limits)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
        ax.set_xlim(0.0, scenario.duration)
    axes[0, 0].set_title("output and reference", fontsize=9)
    axes[0, 1].set_title("control effort (applied wrench)", fontsize=9)
    height = fig.get_figheight()
    fig.suptitle(title or f"{scenario.name} / {scenario.cases[case_index].name}", fontsize=10,
                 y=1.0 - 0.08 / height, va="top")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.55 / height))
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=8,
               bbox_to_anchor=(0.5, 1.0 - 0.28 / height), frameon=False)
    return fig


def _rotor_row(axes: Any, results: Mapping[str, SimResult], run: int,
               limits: tuple[float, float]) -> None:
    """Rotor speeds (lowest and highest of the four) against the limits; thrust asked and got."""
    ax_w, ax_f = axes
    for kind, res in results.items():
        if res.rotor_speeds is None:
            continue
        sl = res.valid(run)
        t = res.t[sl]
        om = res.rotor_speeds[run, sl]
        col = COLORS.get(kind, "k")
        ax_w.plot(t, om.max(axis=1), color=col, lw=0.8)
        ax_w.plot(t, om.min(axis=1), color=col, lw=0.8, alpha=0.6)
        if res.commanded is not None:
            ax_f.plot(t, res.commanded[run, sl, 0], color=col, lw=0.7, ls=":")
        ax_f.plot(t, res.commands[run, sl, 0], color=col, lw=0.9)
    for v in limits:
        if math.isfinite(v):
            ax_w.axhline(v, color="k", ls="--", lw=0.8)
    ax_w.set_ylabel("rotor speed\n(rad/s)")
    ax_f.set_ylabel("thrust (N)")
    ax_f.set_title("thrust: dotted asked by the controller, solid applied", fontsize=8)
    ax_w.set_title("highest and lowest rotor speed; dashed: the limits", fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)


def observer_figure(
    scenario: Scenario, case_index: int, res: SimResult, preset: Preset, title: str = ""
) -> Figure | None:
    """The IADRC's total-disturbance estimate ``z3`` against the true total disturbance.

    Parameters
    ----------
    scenario : Scenario
    case_index : int
        Run index in ``res``.
    res : SimResult
        A result of the IADRC (signals ``"<unit>.z3"`` and ``"<unit>.U"``).
    preset : Preset
        The preset of the run (``b0`` per unit and the hover feed-forward option).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure or None
        One row per unit (z, phi, theta, psi); None when ``res`` has no
        observer signals or the preset no IADRC section.
    """
    if preset.iadrc is None or "z.z3" not in res.signal_names:
        return None
    units = UNIT_CHANNELS
    fig, axes = plt.subplots(len(units), 1, figsize=(11.0, 7.6), sharex=True)
    run = case_index
    sl = res.valid(run)
    t = res.t[sl]
    for ax, ch in zip(axes, units, strict=True):
        u_ff = scenario.plant.hover_thrust if (ch == "z" and preset.options.hover_feedforward) \
            else 0.0
        true = total_disturbance(res, run, ch, preset.iadrc[ch].b0, u_ff)[:-1]
        est = res.signal(f"{ch}.z3")[run, sl][:-1]  # the last period was not simulated
        tt = t[:-1]
        ax.plot(tt, true, color="k", lw=1.4, label="true f = y'' − b0 (U − U_ff)")
        ax.plot(tt, est, color=COLORS["iadrc"], lw=0.9, ls="--", label="LESO estimate z3")
        _mark_stop(ax, res, run, tt, est, COLORS["iadrc"])
        ax.set_ylabel(f"{ch} ({_Z3_LABEL[ch]})")
        ax.grid(True, alpha=0.3)
        _limits(ax, [true, est])
    axes[0].legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("time (s)")
    axes[-1].set_xlim(0.0, scenario.duration)
    note = "" if res.status[run] == 0 else f" — stopped: {res.status_name(run)}"
    fig.suptitle((title or f"{scenario.name} / {scenario.cases[case_index].name}")
                 + " — total disturbance: true vs observer" + note, fontsize=10)
    fig.tight_layout()
    return fig


def path_figure(
    scenario: Scenario,
    case_index: int,
    results: Mapping[str, SimResult],
    title: str = "",
) -> Figure | None:
    """The 3-D flight of a position-loop case: path, top view and position error.

    Parameters
    ----------
    scenario : Scenario
        A scenario with the x-y position loop (None is returned otherwise).
    case_index : int
        Index of the case; it is the run index in every result.
    results : mapping of kind to SimResult
        One result per controller (runs = the scenario's cases).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure or None
        Left: the 3-D path (east y, north x, altitude up, m: right-handed) of the reference
        (black, dashed) and of each controller; middle: the top view (east
        across, north up); right: the position error ``|p - p_ref|`` (m, the
        Euclidean norm over x, y and altitude) against time. A stopped run is
        drawn up to its stop, which is marked.
    """
    if not scenario.position_loop:
        return None
    run = case_index
    t_full = scenario.time_grid()
    case = scenario.cases[case_index]
    ref = {ch: np.asarray(case.reference(ch, t_full)) for ch in ("x", "y", "z")}
    fig = plt.figure(figsize=(14.0, 4.8))
    grid = fig.add_gridspec(1, 3, width_ratios=(1.35, 1.0, 1.0))
    ax3 = fig.add_subplot(grid[0], projection="3d")
    ax_top = fig.add_subplot(grid[1])
    ax_err = fig.add_subplot(grid[2])
    drawn = [ref]
    # east, north, up: a right-handed frame, so the 3-D view turns the way the top view does
    ax3.plot(ref["y"], ref["x"], ref["z"], color="k", ls="--", lw=1.0, label="reference")
    ax_top.plot(ref["y"], ref["x"], color="k", ls="--", lw=1.0)
    for kind, res in results.items():
        sl = res.valid(run)
        t = res.t[sl]
        col = COLORS.get(kind, "k")
        ls = STYLES.get(kind, "-")
        p = {ch: output(res, ch)[run, sl] for ch in ("x", "y", "z")}
        r = {ch: reference(res, ch)[run, sl] for ch in ("x", "y", "z")}
        err = np.sqrt(sum((p[ch] - r[ch]) ** 2 for ch in ("x", "y", "z")))
        if res.status[run] == 0:
            drawn.append(p)
        ax3.plot(p["y"], p["x"], p["z"], color=col, ls=ls, lw=1.1, label=_label(kind, res, run))
        ax_top.plot(p["y"], p["x"], color=col, ls=ls, lw=1.1)
        ax_err.plot(t, err, color=col, ls=ls, lw=1.1)
        if res.status[run] != 0 and t.size:
            ax_top.plot(p["y"][-1], p["x"][-1], marker="x", color=col, ms=9, mew=2)
        _mark_stop(ax_err, res, run, t, err, col)
    _equal_3d(ax3, drawn)
    ax3.set_xlabel("east y (m)")
    ax3.set_ylabel("north x (m)")
    ax3.set_zlabel("altitude (m)")
    ax_top.set_xlabel("east y (m)")
    ax_top.set_ylabel("north x (m)")
    ax_top.set_aspect("equal", adjustable="datalim")
    ax_top.set_title("top view", fontsize=9)
    ax_err.set_xlabel("time (s)")
    ax_err.set_ylabel("position error |p − p_ref| (m)")
    ax_err.set_xlim(0.0, scenario.duration)
    ax_err.set_title("position error", fontsize=9)
    for ax in (ax_top, ax_err):
        ax.grid(True, alpha=0.3)
    fig.suptitle(title or f"{scenario.name} / {case.name}", fontsize=10, y=0.99)
    handles, labels = ax3.get_legend_handles_labels()
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.92))
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=8,
               bbox_to_anchor=(0.5, 0.955), frameon=False)
    return fig


def _equal_3d(ax: Any, paths: Sequence[Mapping[str, np.ndarray]]) -> None:
    """One scale on the three axes (at least 1 m across), so a path keeps its shape."""
    lo, hi = [], []
    for ch in ("y", "x", "z"):      # the axes' order: east, north, up
        v = _finite([p[ch] for p in paths])
        lo.append(float(v.min()) if v.size else 0.0)
        hi.append(float(v.max()) if v.size else 0.0)
    half = max(max(h - lo_ for lo_, h in zip(lo, hi, strict=True)), 1.0) / 2 * 1.05
    for setter, lo_, h in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), lo, hi, strict=True):
        mid = (lo_ + h) / 2
        setter(mid - half, mid + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def figure_png(fig: Figure) -> bytes:
    """Render a figure to PNG bytes and close it."""
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=_DPI)
    finally:
        plt.close(fig)
    return buf.getvalue()


def save_png(png: bytes, path: str | Path) -> Path:
    """Write PNG bytes to ``path`` atomically."""
    path = Path(path)
    with atomic_write(path, "wb") as fh:
        fh.write(png)
    return path
