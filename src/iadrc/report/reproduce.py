"""``reproduce``: run every study case with every controller and write the report.

Outputs in ``out`` (each written to a temporary name and renamed, so an
interrupted run never leaves a half-written file; ``report.html`` is written
last)::

    report.html       one self-contained file (but for the charts' static
                      fallback, figures/*.png): the verdict, claims, readings,
                      interactive figures, tables (at most about 5 MB)
    metrics.json      provenance, metric rows (with per-step/per-event details), claims
    metrics.csv       one row per preset, scenario, case, controller, channel
    figures/*.png     verdict.png (every case's OPI per controller, the report's
                      comparison figure); <preset>__<scenario>__<case>.png and
                      ..._observer.png (the report's static fallback), ..._path.png
    data/series.parquet  every run's time series in one table (``fmt="csv"``:
                      data/<preset>__<scenario>__<controller>.csv each)
    study.mat         instead of data/* with ``fmt="mat"``: every run as a struct
                      (the struct array ``runs``), the metric rows and the claims as
                      tables, and the provenance (iadrc.matfile; MATLAB, see docs/guide/export.md)
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import math
import platform
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import numba
import numpy as np

from .. import __version__
from ..conditions import Conditions, Vehicle, load_conditions, load_vehicle
from ..errors import config_error
from ..matfile import mat_provenance, rows_table, save_mat, study_runs
from ..metrics import OPIWeights
from ..outdir import OutputFolder, safe_name
from ..presets import Preset, as_preset, list_presets
from ..scenarios import Scenario, load_scenario
from ..sim import SimResult
from ..study import (
    CLAIM_LIMITS,
    KINDS,
    ROW_KEYS,
    Claim,
    Study,
    evaluate_claims,
    metric_rows,
    run_study,
)
from ..study.tasks import check_tasks
from ..vocab import DEFAULT_SCENARIOS, STUDY_FORMATS
from .data import write_json, write_metrics_csv, write_series_csv, write_study_parquet
from .figures import (
    case_figure,
    case_panels,
    figure_png,
    observer_figure,
    observer_traces,
    path_figure,
    save_png,
    verdict_figure,
)
from .html import render_report, write_report
from .interactive import Chart, case_charts, observer_charts
from .verdict import verdict_rows

__all__ = ["DEFAULT_SCENARIOS", "DEFAULT_CONDITIONS", "FORMATS", "Reproduction",
           "default_presets", "reproduce", "provenance"]

#: Formats of the time series: ``data/series.parquet``, ``data/*.csv``, or one ``study.mat``.
FORMATS: tuple[str, ...] = STUDY_FORMATS

#: The worlds every preset is flown in: the paper's, and the realistic vehicle's.
DEFAULT_CONDITIONS: tuple[str, ...] = ("ideal", "realistic")


_PAPER_FIG = {"tracking": {"z": "Fig. 4", "phi": "Fig. 5", "theta": "Fig. 6", "psi": "Fig. 7"},
              "disturbance": "Figs. 8-10", "mass": "Fig. 11", "decoupling": "Fig. 12"}


def default_presets() -> list[str]:
    """``["paper"]``, plus ``"tuned"`` and ``"robust"`` when packaged presets so named exist."""
    names = [n for n, _ in list_presets()]
    return ["paper"] + [n for n in ("tuned", "robust") if n in names]


def _sha256(path: str) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def provenance(
    presets: Sequence[Preset], scenarios: Sequence[Scenario], command: str | None = None
) -> dict[str, Any]:
    """JSON-safe provenance: version, date, command, presets and scenarios (with file hashes).

    Parameters
    ----------
    presets : sequence of Preset
    scenarios : sequence of Scenario
    command : str, optional
        The command line; default ``sys.argv`` joined.
    """
    return {
        "iadrc_version": __version__,
        "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "command": command if command is not None else " ".join(sys.argv),
        "presets_run": ", ".join(p.name for p in presets),
        "scenarios_run": ", ".join(s.name for s in scenarios),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "matplotlib": matplotlib.__version__,
        "platform": platform.platform(),
        "presets": {p.name: {"description": p.description, "source": p.source,
                             "sha256": _sha256(p.source)} for p in presets},
        "scenarios": {s.name: {"description": s.description, "paper": s.paper,
                               "source": s.source, "sha256": _sha256(s.source)}
                      for s in scenarios},
        "opi_weights": OPIWeights().to_dict(),
        "claim_limits": dict(CLAIM_LIMITS),
    }


@dataclass
class Reproduction:
    """What :func:`reproduce` wrote and measured.

    Attributes
    ----------
    out : Path
        Output folder.
    study : Study
    rows : list of dict
        Metric rows.
    claims : list of Claim
    files : list of Path
        Every file written.
    wall_s : dict of str to float
        Wall time per phase (simulate, metrics, figures, data, report), s.
    """

    out: Path
    study: Study
    rows: list[dict[str, Any]]
    claims: list[Claim]
    files: list[Path] = field(default_factory=list)
    wall_s: dict[str, float] = field(default_factory=dict)

    @property
    def report(self) -> Path:
        """Path of ``report.html``."""
        return self.out / "report.html"


def _rotor_limits(study: Study, label: str) -> tuple[float, float] | None:
    """The vehicle's rotor-speed range (rad/s) when the column's actuators have rotors."""
    cond = study.conditions.get(label)
    if study.vehicle is None or cond is None or not cond.actuators.uses_rotors:
        return None
    return (study.vehicle.omega_min, study.vehicle.omega_max)


def _title(sc: Scenario, case: str, preset: str) -> str:
    fig = _PAPER_FIG.get(sc.name)
    if isinstance(fig, dict):
        fig = fig.get(case)
    ref = f" (cf. paper {fig})" if fig else ""
    return f"preset {preset} — {sc.name} / {case}{ref}"


def _series_files(folder: OutputFolder, study: Study, scs: Sequence[Scenario],
                  kinds: Sequence[str], prov: dict[str, Any], fmt: str) -> list[Path]:
    """The time series of every job: ``data/series.parquet``, or CSV files.

    With ``fmt="csv"``, ``data/<label>__<scenario>__<controller>.csv`` each
    (:func:`write_series_csv`).
    """
    jobs = []
    for label in study.presets:
        for sc in scs:
            for k in kinds:
                meta = {"preset": study.presets[label].name,
                        "conditions": study.conditions[label].name,
                        "scenario": sc.name, "controller": k}
                jobs.append((label, meta, sc, study.result(label, sc.name, k)))
    common = {"iadrc_version": __version__, "date_utc": prov["date_utc"]}
    if fmt == "parquet":
        return [write_study_parquet(folder.path("data", "series.parquet"),
                                    [(m, sc, r) for _, m, sc, r in jobs], common)]
    files = []
    for label, meta, sc, res in jobs:
        name = f"{safe_name(label)}__{safe_name(sc.name)}__{safe_name(meta['controller'])}.csv"
        files.append(write_series_csv(folder.path("data", name), sc, res, {
            **meta, **common, "T": sc.T, "h": sc.h, "duration": sc.duration}))
    return files


def _study_mat(path: Path, study: Study, rows: list[dict[str, Any]], claims: list[Claim],
               prov: dict[str, Any], runs: bool) -> Path:
    """``study.mat``: ``runs`` (if ``runs``), ``metrics``, ``claims``, ``provenance``."""
    claim_dicts = [c.to_dict() for c in claims]
    return save_mat(path, {
        **({"runs": study_runs(study, rows)} if runs else {}),
        "metrics": rows_table(rows, [k for k in ROW_KEYS if k not in ("steps", "events")]),
        "claims": rows_table(claim_dicts, list(claim_dicts[0]) if claim_dicts else []),
        "provenance": {**mat_provenance(prov["command"]), **prov},
    })


def _observer(folder: OutputFolder, sc: Scenario, i: int, res: SimResult, preset: Preset,
              title: str, key: tuple[str, str, str], figs: dict[tuple[str, str, str, str], str],
              charts: dict[tuple[str, str, str, str], tuple[list[Chart], list[str]]]
              ) -> list[Path]:
    """Case ``i``'s observer figure (written) and charts, from one set of traces."""
    obs = observer_traces(sc, i, res, preset)
    fig = observer_figure(sc, i, res, preset, title, traces=obs)
    if obs is None or fig is None:
        return []
    stem = "__".join(safe_name(k) for k in key)
    charts[(*key, "observer")] = observer_charts(sc, i, res, preset, traces=obs)
    figs[(*key, "observer")] = f"figures/{stem}_observer.png"
    return [save_png(figure_png(fig), folder.path("figures", f"{stem}_observer.png"))]


def _draw(folder: OutputFolder, study: Study, scs: Sequence[Scenario], kinds: Sequence[str],
          say: Callable[[str], None], figs: dict[tuple[str, str, str, str], str],
          embedded: dict[tuple[str, str, str, str], bytes],
          charts: dict[tuple[str, str, str, str], tuple[list[Chart], list[str]]]) -> list[Path]:
    """Every case's PNG figures (written) and charts; fills ``figs``, ``embedded``, ``charts``."""
    files: list[Path] = []
    for label, p in study.presets.items():
        for sc in scs:
            t_s = time.perf_counter()
            results = {k: study.result(label, sc.name, k) for k in kinds}
            limits = _rotor_limits(study, label)
            for i, c in enumerate(sc.cases):
                title = _title(sc, c.name, label)
                key = (label, sc.name, c.name)
                stem = "__".join(safe_name(k) for k in key)
                panels = case_panels(sc, i, results)       # one set of traces for both
                charts[(*key, "case")] = case_charts(sc, i, results, limits, panels)
                png = figure_png(case_figure(sc, i, results, title, rotor_limits=limits,
                                             panels=panels))
                files.append(save_png(png, folder.path("figures", f"{stem}.png")))
                figs[(*key, "case")] = f"figures/{stem}.png"
                path = path_figure(sc, i, results, title)
                if path is not None:
                    png = figure_png(path)
                    embedded[(*key, "path")] = png
                    files.append(save_png(png, folder.path("figures", f"{stem}_path.png")))
                if "iadrc" in results:
                    files += _observer(folder, sc, i, results["iadrc"], p, title, key, figs,
                                       charts)
            say(f"figures: {label}, {sc.name} ({sc.n_cases} cases) in "
                f"{time.perf_counter() - t_s:.1f} s")
    return files


def _vehicle_grids(vehicles: Sequence[Vehicle], say: Callable[[str], None]
                   ) -> list[tuple[str, Any]]:
    """Each vehicle's :func:`iadrc.study.tasks.vehicle_tasks` under ``realistic``."""
    from ..study.tasks import vehicle_tasks

    out = []
    for v in vehicles:
        t0 = time.perf_counter()
        out.append((v.name, vehicle_tasks(v, "realistic")))
        say(f"vehicle {v.name}: the tasks of iadrc compare in {time.perf_counter() - t0:.1f} s")
    return out


def _vehicle_record(vt: Any) -> dict[str, Any]:
    """One vehicle's verdict as JSON (figures None where a run gave none)."""
    return {"T": vt.T, "presets": vt.presets, "verdict": vt.verdict, "targets_met": vt.met,
            "figures": {k: {t: {"value": r.value if math.isfinite(r.value) else None,
                                "status": r.status} for t, r in row.items()}
                        for k, row in vt.figures.items()}}


def reproduce(
    out: str | Path | OutputFolder = "results",
    presets: Sequence[str | Preset] | None = None,
    scenarios: Sequence[str | Scenario] | None = None,
    kinds: Sequence[str] = KINDS,
    *,
    figures: bool = True,
    data: bool = True,
    progress: Callable[[str], None] | None = None,
    command: str | None = None,
    conditions: Sequence[str | Path | Conditions] | None = None,
    vehicle: str | Path | Vehicle = "paper",
    fmt: str = "parquet",
    vehicles: Sequence[str | Path | Vehicle] = (),
) -> Reproduction:
    """Run the study cases with every controller and preset, and write the report.

    Parameters
    ----------
    out : str, Path or OutputFolder
        Output folder (created; checked by :meth:`iadrc.outdir.OutputFolder.check`
        before any computing unless an already checked folder is given). Its
        manifest lists the files written; files of an earlier run that this one
        did not write are removed.
    presets : sequence, optional
        Preset names, paths or objects; default :func:`default_presets`.
    scenarios : sequence, optional
        Scenario names, paths or objects; default :data:`DEFAULT_SCENARIOS`.
    kinds : sequence of str
        Controller kinds (default IADRC, LPID, NLPID).
    figures : bool
        Draw the figures (default True).
    data : bool
        Write the time series (``data/series.parquet``; default True).
    progress : callable, optional
        Receives one line of text per phase and scenario.
    command : str, optional
        Command line recorded in the provenance.
    conditions : sequence, optional
        The worlds each preset flies in, one column each (default
        :data:`DEFAULT_CONDITIONS`: the paper's ideal world and ``realistic``).
    vehicle : str, Path or Vehicle
        The vehicle outside the ideal world (default ``"paper"``).
    vehicles : sequence, optional
        Vehicles whose verdict over ``iadrc compare``'s tasks heads the report
        (realistic, every kind compare flies, as compare chooses their gains:
        :func:`iadrc.study.tasks.vehicle_tasks`; default none), also written to
        ``metrics.json`` under ``"vehicles"``.
    fmt : {"parquet", "csv", "mat"}
        ``"parquet"`` (default): the time series as one table
        ``data/series.parquet`` (:func:`iadrc.report.data.write_study_parquet`);
        ``"csv"``: ``data/*.csv``; ``"mat"``: ``study.mat``
        instead, with the variables ``runs`` (struct array, one struct per
        column, scenario, controller and case, :func:`iadrc.matfile.study_runs`;
        left out when ``data`` is False), ``metrics`` (the rows of
        ``metrics.csv`` as a struct of columns), ``claims`` (a struct of
        columns: ``id``, ``claim``, ``source``, ``preset``, ``measured``,
        ``held`` 1/0/NaN for not checked, ``key``, ``name``) and ``provenance``.

    Returns
    -------
    Reproduction

    Raises
    ------
    ConfigError
        For an unknown or invalid preset or scenario (nothing is written).
    """
    say = progress or (lambda s: None)
    if fmt not in FORMATS:
        raise config_error("format", fmt, f"one of {list(FORMATS)}")
    owned = not isinstance(out, OutputFolder)     # held here, so let go on return
    folder = out if isinstance(out, OutputFolder) else OutputFolder(out).check()
    out = folder.root
    pres = [as_preset(p) for p in (presets or default_presets())]
    scs = [load_scenario(s) for s in (scenarios or DEFAULT_SCENARIOS)]
    conds = [load_conditions(c) for c in (conditions or DEFAULT_CONDITIONS)]
    veh = load_vehicle(vehicle)
    flying = [load_vehicle(v) for v in vehicles]
    for v in flying:        # refused before the study runs, not after
        check_tasks(v, "realistic")
    if len({p.name for p in pres}) != len(pres):
        raise config_error("preset", [p.name for p in pres], "presets with distinct names")
    wall: dict[str, float] = {}
    t0 = time.perf_counter()
    say(f"running {len(scs)} scenarios ({sum(s.n_cases for s in scs)} cases) x "
        f"{len(kinds)} controllers x {len(pres)} presets ({', '.join(p.name for p in pres)}) "
        f"x {len(conds)} conditions ({', '.join(c.name for c in conds)})")
    study = run_study(scs, pres, kinds, progress=say, conditions=conds, vehicle=veh)
    wall["simulate"] = time.perf_counter() - t0

    t5 = time.perf_counter()
    grids = _vehicle_grids(flying, say)
    if flying:
        wall["vehicles"] = time.perf_counter() - t5

    t1 = time.perf_counter()
    rows = metric_rows(study)
    labels = list(study.presets)
    claims = [c for label in labels for c in evaluate_claims(rows, label)]
    wall["metrics"] = time.perf_counter() - t1
    prov = provenance(pres, scs, command)
    prov["conditions_run"] = ", ".join(c.name for c in conds)
    prov["vehicle"] = veh.name
    files: list[Path] = []

    figs: dict[tuple[str, str, str, str], str] = {}
    embedded: dict[tuple[str, str, str, str], bytes] = {}
    charts: dict[tuple[str, str, str, str], tuple[list[Chart], list[str]]] = {}
    verdict_png = None
    if figures:
        t2 = time.perf_counter()
        files += _draw(folder, study, scs, kinds, say, figs, embedded, charts)
        fig = verdict_figure(verdict_rows(rows, list(kinds)), list(kinds))
        if fig is not None:
            verdict_png = figure_png(fig)
            files.append(save_png(verdict_png, folder.path("figures", "verdict.png")))
        wall["figures"] = time.perf_counter() - t2

    if fmt == "mat" or data:
        t3 = time.perf_counter()
        if fmt == "mat":
            files.append(_study_mat(folder.path("study.mat"), study, rows, claims, prov, data))
            say(f"data: study.mat in {time.perf_counter() - t3:.1f} s")
        else:
            written = _series_files(folder, study, scs, kinds, prov, fmt)
            files += written
            say(f"data: {len(labels) * len(scs) * len(kinds)} jobs' time series in "
                f"{len(written)} file{'s' if len(written) != 1 else ''} in "
                f"{time.perf_counter() - t3:.1f} s")
        wall["data"] = time.perf_counter() - t3

    t4 = time.perf_counter()
    wall["total_before_report"] = time.perf_counter() - t0
    prov_out = {**prov, "wall_s": {k: round(v, 3) for k, v in wall.items()}}
    files.append(write_json(folder.path("metrics.json"), {
        "provenance": prov_out,
        "rows": rows,
        "claims": [c.to_dict() for c in claims],
        **({"vehicles": {name: _vehicle_record(vt) for name, vt in grids}} if grids else {}),
    }))
    files.append(write_metrics_csv(folder.path("metrics.csv"), rows, {
        k: v for k, v in prov_out.items() if not isinstance(v, dict)}))
    doc = render_report(
        title="IADRC for a 6-DoF quadrotor — reproduction of Ibraheem's study cases",
        provenance={k: v for k, v in prov_out.items() if not isinstance(v, dict)},
        scenarios={s.name: s for s in scs},
        presets=labels,
        kinds=list(kinds),
        rows=rows,
        claims=claims,
        figures=figs,
        embedded=embedded,
        charts=charts,
        verdict_png=verdict_png,
        vehicles=[(name, vt.verdict, vt.figures, vt.met) for name, vt in grids],
        notes=[
            "Each claim is turned into a check with a threshold chosen by the project "
            f"(iadrc.study.CLAIM_LIMITS = {dict(CLAIM_LIMITS)}). A stopped run fails the "
            "claims it enters. The 'paper' preset holds Tables 1-4 verbatim; its attitude "
            "gains are badly under-damped (docs/readings.md#paper-gains), so its IADRC is expected "
            "to fail several claims: that is a finding, not a crash.",
            "A column named preset/conditions flies the vehicle "
            f"'{veh.name}' under those conditions (rotor limits, motor lag, sensors, wind, "
            "ground; iadrc conditions NAME shows them); the others are the paper's ideal world. "
            "On the paper's vehicle the disturbance case's yaw torque is beyond the rotors, so "
            "no controller can hold psi there (docs/readings.md#realistic-world); "
            "disturbance-roll-pitch is the part the rotors can hold.",
        ],
    )
    files.append(write_report(folder.path("report.html"), doc))
    folder.commit({"command": command or "reproduce", "iadrc_version": __version__})
    wall["report"] = time.perf_counter() - t4
    wall["total"] = time.perf_counter() - t0
    say(f"wrote {out / 'report.html'} ({len(files)} files) in {wall['total']:.1f} s")
    if owned:
        folder.release()
    return Reproduction(out, study, rows, claims, files, wall)
