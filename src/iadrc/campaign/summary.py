"""What a campaign's run table says, per controller: success, quantiles, worst runs, maps.

* A run succeeds when its status is ``ok`` (it flew to the end inside the
  scenario's bounds and did not hit the ground).
* The success rate comes with its Wilson 95 % interval
  (:func:`iadrc.campaign.sampling.wilson_interval`).
* Metric quantiles (median, 90th and 99th percentile, numpy's linear
  interpolation) are taken over **all** runs of a controller whose scenario
  scores the metric (:func:`scored`; every run in a one-scenario campaign), a failed run
  counting as an infinite error: a quantile above the success rate is then
  infinite (reported as null, "failed" in the report), so a high percentile
  never looks better by leaving out the crashes. The same quantiles over the
  successful runs alone are given beside them (``quantiles_ok``): how well
  the controller flies when it does fly.
* The worst runs: failed runs first (earliest stop first), then the largest
  tilt; each with its run number and the command that replays it.
* The attitude in two figures, never one: ``peak_roll_pitch_error_deg`` (the
  larger peak error of roll and pitch, what keeps a vehicle in the air) and
  ``peak_heading_error_deg`` (the yaw's, which a heading step or a yaw torque
  can make hundreds of degrees without any danger to the flight).
* Requirements (:mod:`iadrc.requirements`): per controller and requirement,
  the runs judged by it (those of the scenarios it belongs to), the share
  that meet it (robustness >= 0) with its Wilson interval, the robustness
  quantiles (1st, 10th and 50th percentile, each a run's own value:
  ``inverted_cdf``; in the requirement's unit; a stopped run counts as ``-inf``)
  and the least robust runs, each with its replay command.
* A map (campaigns with a grid): per controller and cell, the success rate
  and the 90th percentiles of the roll/pitch and of the heading peak error,
  shaped as the grid.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pyarrow as pa

from ..requirements import requirement_column, to_unit
from .plan import Plan
from .sampling import wilson_interval

__all__ = ["ATTITUDE", "HEADING", "QUANTILES", "summarise", "controller_label", "map_arrays",
           "cell_means", "N_WORST", "attitude_peak", "column", "quantile_with_failures",
           "scored"]

#: Quantiles of every metric in the summary.
QUANTILES = (0.5, 0.9, 0.99)
#: Worst runs listed per controller.
N_WORST = 5
#: The channels of each attitude figure: roll and pitch together, the heading alone.
_TILT_ANGLES = ("phi", "theta")
_HEADING_ANGLES = ("psi",)
#: The summary's name of the larger peak error of roll and pitch (:func:`attitude_peak`).
ATTITUDE = "peak_roll_pitch_error_deg"
#: The summary's name of the peak heading (yaw) error (:func:`attitude_peak`).
HEADING = "peak_heading_error_deg"
_ANGLES = {ATTITUDE: _TILT_ANGLES, HEADING: _HEADING_ANGLES}


def controller_label(kind: str, preset: str) -> str:
    """``"iadrc:robust"``: a controller kind with its preset."""
    return f"{kind}:{preset}"


def column(table: pa.Table, name: str) -> np.ndarray:
    """A column of the run table as a numpy array (strings as objects), shape (n_runs,)."""
    return table.column(name).to_numpy(zero_copy_only=False)


def attitude_peak(table: pa.Table, which: str = ATTITUDE) -> np.ndarray:
    """Largest peak error of roll and pitch (or the heading's) of each run, deg, shape (n_runs,).

    Parameters
    ----------
    table : pyarrow.Table
        The run table.
    which : {ATTITUDE, HEADING}
        :data:`ATTITUDE`: the larger of the roll and pitch peak errors;
        :data:`HEADING`: the yaw's.

    Returns
    -------
    ndarray, shape (n_runs,)
        NaN for a run whose scenario scores none of those channels.
    """
    cols = [column(table, f"peak_error_{c}") for c in _ANGLES[which]
            if f"peak_error_{c}" in table.column_names]
    if not cols:
        return np.full(table.num_rows, np.nan)
    stacked = np.column_stack(cols)
    out = np.full(table.num_rows, np.nan)
    some = ~np.isnan(stacked).all(axis=1)
    out[some] = np.nanmax(stacked[some], axis=1)
    return out


def scored(plan: Plan, table: pa.Table) -> dict[str, np.ndarray]:
    """Which runs each metric column (and ``peak_attitude_error_deg``) is scored on.

    A campaign's scenarios may score different channels; a run counts in a
    metric's statistics only when its scenario scores that channel, whether
    it succeeded or failed (a failed run counts as an infinite error only
    where its scenario would have measured one).

    Returns
    -------
    dict of str to ndarray of bool, shape (n_runs,)
        Keyed by the metric columns of :func:`iadrc.campaign.plan.metric_names`
        and :data:`ATTITUDE` / :data:`HEADING` (runs whose scenario scores roll or
        pitch / the heading).
    """
    scen = column(table, "scenario")
    out: dict[str, np.ndarray] = {}
    for name in _metric_columns(table):
        ch = name.split("_")[-1] if name.startswith(("peak_error_", "itae_")) else None
        names = [sc.name for sc in plan.scenarios if ch is None or ch in sc.channels]
        out[name] = np.isin(scen, names)
    for which, angles in _ANGLES.items():
        att = [sc.name for sc in plan.scenarios if any(c in sc.channels for c in angles)]
        out[which] = np.isin(scen, att)
    return out


def _metric_columns(table: pa.Table) -> list[str]:
    return [c for c in table.column_names
            if c.startswith(("peak_error_", "itae_")) or c in ("max_tilt_deg", "saturated_share")]


#: Stand-in for a failed run's infinite error inside ``np.quantile`` (whose linear
#: interpolation gives NaN next to an infinity); results at or above _FAILED_AT are infinite.
_FAILED = 1e300
_FAILED_AT = 1e290


def quantile_with_failures(values: np.ndarray, ok: np.ndarray, q: float) -> float:
    """The ``q`` quantile (linear interpolation) of ``values``, a failed run counting as ``inf``.

    Parameters
    ----------
    values : ndarray, shape (n,)
        One metric per run (NaN for a successful run without that metric: left out).
    ok : ndarray of bool, shape (n,)
        Which runs succeeded.
    q : float
        In [0, 1].

    Returns
    -------
    float
        ``inf`` when the quantile reaches into the failed runs (with any weight),
        NaN when there is no run.
    """
    keep = ~ok | ~np.isnan(values)
    v = np.where(ok, values, _FAILED)[keep]
    if not v.size:
        return math.nan
    x = float(np.quantile(v, q, method="linear"))
    return math.inf if x >= _FAILED_AT else x


def _quantiles(values: np.ndarray, ok: np.ndarray, json_safe: bool) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for q in QUANTILES:
        x = quantile_with_failures(values, ok, q)
        out[f"p{round(q * 100)}"] = x if math.isfinite(x) or not json_safe else None
    return out


def summarise(plan: Plan, table: pa.Table, json_safe: bool = True) -> dict[str, Any]:
    """The campaign's summary (JSON-safe).

    Parameters
    ----------
    plan : Plan
    table : pyarrow.Table
        The run table (:func:`iadrc.campaign.run.run_campaign`).
    json_safe : bool
        True (default): a quantile that is infinite (it reaches into the
        failed runs) or NaN (no run) is ``None`` (JSON null); False: it is
        ``inf`` or ``nan`` (for a MATLAB file).

    Returns
    -------
    dict
        ``campaign``, ``runs``, ``parameters`` and ``controllers``: per
        controller label (:func:`controller_label`) ``runs``, ``ok``,
        ``success_rate``, ``wilson95`` ``[low, high]``, ``statuses`` (counts),
        ``quantiles`` (metric to ``{p50, p90, p99}`` over all runs, null =
        infinite), ``quantiles_ok`` (the same over the successful runs only), and
        ``worst`` (list of ``{run, run_id, status, stop_time, max_tilt_deg,
        parameters}``; ``iadrc campaign replay DIR RUN`` flies one again).
    """
    kinds = column(table, "controller")
    presets = column(table, "preset")
    status = column(table, "status")
    stop = column(table, "stop_time")
    tilt = column(table, "max_tilt_deg")
    runs = column(table, "run")
    ids = column(table, "run_id")
    metrics = _metric_columns(table)
    where = scored(plan, table)
    cols = {name: column(table, name) for name in metrics}
    for which in _ANGLES:
        if where[which].any():
            cols[which] = attitude_peak(table, which)
    out: dict[str, Any] = {"campaign": plan.spec.name, "runs": int(table.num_rows),
                           "parameters": list(plan.names), "controllers": {}}
    for pr in plan.presets:
        for k in plan.spec.controllers:
            m = (kinds == k) & (presets == pr.name)
            n = int(m.sum())
            ok = status[m] == "ok"
            lo, hi = wilson_interval(int(ok.sum()), n)
            names, counts = np.unique(status[m], return_counts=True)
            q = {}
            q_ok = {}
            for name, v in cols.items():
                mm = m & where[name]
                good = status[mm] == "ok"
                q[name] = _quantiles(v[mm], good, json_safe)
                q_ok[name] = _quantiles(v[mm][good], np.ones(int(good.sum()), dtype=bool),
                                        json_safe)
            order = np.lexsort((-np.nan_to_num(tilt[m], nan=np.inf), stop[m], ok))
            worst = []
            for i in order[:N_WORST]:
                r = np.flatnonzero(m)[i]
                worst.append({
                    "run": int(runs[r]), "run_id": int(ids[r]), "status": str(status[r]),
                    "stop_time": float(stop[r]), "max_tilt_deg": float(tilt[r]),
                    "parameters": {nm: float(column(table, nm)[r]) for nm in plan.names},
                })
            out["controllers"][controller_label(k, pr.name)] = {
                "runs": n, "ok": int(ok.sum()), "success_rate": float(ok.mean()) if n else None,
                "wilson95": [lo, hi],
                "statuses": {str(a): int(b) for a, b in zip(names, counts, strict=True)},
                "quantiles": q, "quantiles_ok": q_ok, "worst": worst,
                "requirements": _requirements(plan, table, m, json_safe),
            }
    return out


def _finite_or_none(x: float, json_safe: bool) -> float | str | None:
    """A robustness for the summary: JSON has no infinities, so "inf" / "-inf" (json_safe)."""
    if math.isnan(x):
        return None
    if math.isinf(x) and json_safe:
        return "inf" if x > 0 else "-inf"
    return x


def _requirements(plan: Plan, table: pa.Table, m: np.ndarray, json_safe: bool
                  ) -> dict[str, Any]:
    """Per requirement, over one controller's runs ``m`` judged by it (see the docstring)."""
    out: dict[str, Any] = {}
    runs, ids, status = column(table, "run"), column(table, "run_id"), column(table, "status")
    for req in plan.requirements:
        rho = np.asarray(to_unit(req, column(table, requirement_column(req.name))),
                         dtype=np.float64)
        judged = m & ~np.isnan(rho)
        n = int(judged.sum())
        met = rho[judged] >= 0
        lo, hi = wilson_interval(int(met.sum()), n)
        order = np.argsort(rho[judged], kind="stable")[:N_WORST]
        least = []
        for i in order:
            r = np.flatnonzero(judged)[i]
            least.append({"run": int(runs[r]), "run_id": int(ids[r]), "status": str(status[r]),
                          "robustness": _finite_or_none(float(rho[r]), json_safe),
                          "parameters": {nm: float(column(table, nm)[r]) for nm in plan.names}})
        q: dict[str, float | str | None] = {}
        for p in (0.01, 0.1, 0.5):
            v = float(np.quantile(rho[judged], p, method="inverted_cdf")) if n else math.nan
            q[f"p{round(p * 100)}"] = _finite_or_none(v, json_safe) if n else None
        out[req.name] = {"formula": req.text, "unit": req.unit, "runs": n,
                         "met": int(met.sum()), "share": float(met.mean()) if n else None,
                         "wilson95": [lo, hi], "quantiles": q, "least": least}
    return out


def cell_means(x: np.ndarray, mask: np.ndarray, cell: np.ndarray, n_cells: int) -> np.ndarray:
    """Per grid cell the mean of ``x`` over the runs of ``mask`` in it (NaN where none).

    ``x`` is per run (a bool array gives the share of runs), ``cell`` each run's
    cell index; the result has shape (n_cells,).
    """
    out = np.full(n_cells, np.nan)
    for c in range(n_cells):
        m = mask & (cell == c)
        if m.any():
            out[c] = x[m].mean()
    return out


def map_arrays(plan: Plan, table: pa.Table) -> dict[str, dict[str, np.ndarray]]:
    """Per controller label: ``success``, ``p90`` and ``p90_heading`` arrays shaped as the grid.

    ``p90`` is the 90th percentile of :data:`ATTITUDE` (roll and pitch) over
    the cell's runs, ``p90_heading`` that of :data:`HEADING`, failures counted
    as infinite (so ``inf`` where more than 10 % failed; NaN where the cell's
    scenarios score no such channel). Empty without a grid.
    """
    if not plan.spec.grid:
        return {}
    shape = tuple(len(a.values) for a in plan.spec.grid)
    kinds = column(table, "controller")
    presets = column(table, "preset")
    cell = column(table, "cell")
    ok = column(table, "status") == "ok"
    where = scored(plan, table)
    angles = {key: (attitude_peak(table, which), where[which])
              for key, which in (("p90", ATTITUDE), ("p90_heading", HEADING))}
    out = {}
    for pr in plan.presets:
        for k in plan.spec.controllers:
            m = (kinds == k) & (presets == pr.name)
            succ = cell_means(ok, m, cell, plan.cells.shape[0])
            p90 = {key: np.full(plan.cells.shape[0], np.nan) for key in angles}
            for c in range(plan.cells.shape[0]):
                mc = m & (cell == c)
                for key, (att, on) in angles.items():
                    mo = mc & on
                    if mo.any():
                        p90[key][c] = quantile_with_failures(att[mo], ok[mo], 0.9)
            out[controller_label(k, pr.name)] = {
                "success": succ.reshape(shape), **{key: v.reshape(shape) for key, v in p90.items()}}
    return out
