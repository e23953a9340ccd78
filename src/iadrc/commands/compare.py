"""``iadrc compare``: will this fly MY vehicle, and which controller flies it best.

Designs every kind for the vehicle (``iadrc design``'s rules; on a packaged
vehicle at its own period the IADRC is its ``robust-<vehicle>``; or a given
preset), flies the tasks of :mod:`iadrc.study.tasks` with each, and answers
first: the verdict grid (rows the tasks, columns the kinds, each cell its key
figure, the best of each row marked), which IADRC targets hold, then
``verdict.html`` (the grid coloured against the best of each row) and
``verdict.json`` in ``--out``. Exit 0 when written, 2 on invalid input.
"""

from __future__ import annotations

import argparse
import html
import math
from pathlib import Path
from typing import TYPE_CHECKING

from .. import __version__, defaults
from ..kinds import kinds_for, parse_kinds
from ._common import output_folder, positive_float, provenance

if TYPE_CHECKING:  # the simulator stack is imported when the command runs, not for --help
    from ..study.tasks import Task, TaskResult

__all__ = ["register", "run", "grid_lines", "verdict_html"]

#: The kinds compared by default (every kind of :data:`iadrc.kinds.REGISTRY` compare flies).
_DEFAULT_KINDS = kinds_for("compare")
#: A cell within this factor of the row's best is "close"; beyond it "behind".
CLOSE = 1.5


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``compare`` sub-command."""
    p = sub.add_parser(
        "compare",
        help="fly every controller kind on your vehicle: the verdict grid first",
        description="Design every controller kind for a vehicle (the rules of iadrc design; "
        "on a packaged vehicle the IADRC is its robust-<vehicle>, tuned on these tasks; or "
        "--preset), fly the tasks of docs/design.md with each (roll, altitude and position "
        "steps, hover in turbulence, a helix in wind, a rotor losing 30 %%, the paper's torque "
        "steps) under the conditions, and print the verdict grid: rows the tasks, columns the "
        "kinds, each cell its key figure (lower is better; * the best of the row), and which "
        "of the IADRC's targets hold. Writes verdict.html (coloured against the best of each "
        "row) and verdict.json into --out. About a minute per vehicle. Exit 0 when written, "
        "2 on invalid input.",
    )
    p.add_argument("--vehicle", default="paper", metavar="NAME",
                   help="vehicle name or .toml path (default paper; packaged: crazyflie, "
                   "hummingbird, paper, x500)")
    p.add_argument("--conditions", default="realistic", metavar="NAME",
                   help="conditions name or .toml path (default realistic)")
    p.add_argument("--preset", default=None, metavar="NAME_OR_PATH",
                   help="preset with a section for every kind compared (default: every kind "
                   "designed now by iadrc design's rules, and on a packaged vehicle at its own "
                   "period the IADRC from its robust-<vehicle>, designed and tuned on these "
                   "tasks)")
    p.add_argument("--controller", default=",".join(_DEFAULT_KINDS), metavar="KINDS",
                   help=f"comma-separated kinds (default {','.join(_DEFAULT_KINDS)})")
    p.add_argument("--T", type=positive_float, default=None,
                   help="control period the kinds are designed for and the tasks flown at, s "
                   "(default: the vehicle's [control] period, its firmware's attitude rate, "
                   "e.g. 0.002 for the crazyflie; 0.01 for a vehicle that declares none)")
    p.add_argument("--out", type=Path, default=Path("results/compare"),
                   help="output folder (default results/compare)")
    p.set_defaults(func=run)


def _kinds(text: str) -> tuple[str, ...]:
    return parse_kinds(text, "compare")


def _best(row: dict[str, TaskResult], task: Task) -> float:
    """The row's best figure: the least that flew (and meets an absolute target).

    NaN when none does: a row no kind meets has no best.
    """
    vals = [r.value for r in row.values() if r.flew and math.isfinite(r.value)
            and (task.limit is None or r.value <= task.limit)]
    return min(vals, default=math.nan)


def _cell(r: TaskResult) -> str:
    return f"{r.value:.3g}" if r.flew else r.status.split(" at ")[0].split(" (")[0]


def grid_lines(figures: dict[str, dict[str, TaskResult]]) -> list[str]:
    """The verdict grid as text: one row per task, one column per kind (* the best)."""
    from ..study.tasks import TASKS

    kinds = list(figures)
    width = max(len(t.label) for t in TASKS) + 6
    head = f"{'task':<{width}}" + "".join(f"{k:>14}" for k in kinds)
    lines = [head]
    for t in TASKS:
        row = {k: figures[k][t.key] for k in kinds}
        best = _best(row, t)
        cells = "".join(f"{_cell(r) + ('*' if r.flew and r.value == best else ' '):>14}"
                        for r in row.values())
        lines.append(f"{t.label + ' (' + t.unit + ')':<{width}}{cells}")
    return lines


def _colour(r: TaskResult, best: float) -> str:
    if not r.flew:
        return "#f4b6b6"
    if r.value <= best or (best == 0 and r.value == 0):
        return "#9fdc9f"
    if best > 0 and r.value <= CLOSE * best:
        return "#dff2c4"
    return "#f7dc9c"


def verdict_html(figures: dict[str, dict[str, TaskResult]], title: str, verdict: list[str],
                 met: dict[str, bool | None]) -> str:
    """The report page: the verdict sentences, then the grid coloured against each row's best."""
    from ..study.tasks import REACH_WITHIN, TASKS

    esc = html.escape
    kinds = list(figures)
    rows = []
    for t in TASKS:
        row = {k: figures[k][t.key] for k in kinds}
        best = _best(row, t)
        tds = "".join(
            f'<td style="background:{_colour(r, best)}">{esc(_cell(r))}'
            f'{" ★" if r.flew and r.value == best else ""}</td>' for r in row.values())
        m = met.get(t.key)
        mark = "—" if m is None else ("met" if m else "not met")
        none = "" if math.isfinite(best) else " (no kind meets it)"
        rows.append(f"<tr><th>{esc(t.label)} ({esc(t.unit)})</th>{tds}"
                    f"<td>{esc(t.target)}{none}: <b>{mark}</b></td></tr>")
    ths = "".join(f"<th>{esc(k)}</th>" for k in kinds)
    items = "".join(f"<li>{esc(v)}</li>" for v in verdict)
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{esc(title)}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em; max-width: 72em; }}
table {{ border-collapse: collapse; margin-top: 1em; }}
th, td {{ border: 1px solid #bbb; padding: 0.35em 0.8em; text-align: right; }}
th:first-child, tr th {{ text-align: left; }}
.key span {{ padding: 0.1em 0.6em; margin-right: 0.8em; }}
</style></head><body>
<h1>{esc(title)}</h1>
<ul>{items}</ul>
<table><tr><th>task (lower is better)</th>{ths}<th>IADRC target</th></tr>
{''.join(rows)}</table>
<p class="key"><span style="background:#9fdc9f">best of the row ★</span>
<span style="background:#dff2c4">within {CLOSE:g}x the best</span>
<span style="background:#f7dc9c">further behind</span>
<span style="background:#f4b6b6">no figure: the run stopped, or the step was not
reached within {REACH_WITHIN:g} s (its status)</span></p>
<p>Made by iadrc {esc(__version__)} <code>iadrc compare</code>; tasks and rules:
docs/design.md.</p>
</body></html>
"""


def _verdict(figures: dict[str, dict[str, TaskResult]], met: dict[str, bool | None],
             vehicle: str, conditions: str) -> list[str]:
    from ..study.tasks import TASKS

    wins: dict[str, int] = {k: 0 for k in figures}
    for t in TASKS:
        best = _best({k: figures[k][t.key] for k in figures}, t)
        for k in figures:
            r = figures[k][t.key]
            if r.flew and r.value == best:
                wins[k] += 1
    order = sorted(wins, key=lambda k: -wins[k])
    open_rows = sum(1 for t in TASKS
                    if math.isnan(_best({k: figures[k][t.key] for k in figures}, t)))
    out = [f"{vehicle} under {conditions}: best on the most tasks: {order[0]} "
           f"({wins[order[0]]} of {len(TASKS)}); "
           + ", ".join(f"{k} {wins[k]}" for k in order[1:])
           + (f"; {open_rows} task(s) no kind meets" if open_rows else "")]
    if "iadrc" in figures:
        known = [v for v in met.values() if v is not None]
        out.append(f"IADRC targets met: {sum(known)} of {len(known)} "
                   f"({', '.join(t.key for t in TASKS if met.get(t.key) is False) or 'none'} "
                   "not met)")
        stopped = [t.key for t in TASKS if not figures["iadrc"][t.key].flew]
        if stopped:
            out.append("IADRC runs that stopped: " + ", ".join(
                f"{k} ({figures['iadrc'][k].status})" for k in stopped))
    return out


def run(args: argparse.Namespace) -> int:
    """Design or load, fly the tasks, print the verdict and the grid, write the report."""
    from ..conditions import load_conditions, load_vehicle
    from ..io import atomic_write
    from ..presets import Preset, as_preset, shipped_preset
    from ..report.data import write_json
    from ..study.tasks import TASKS, TaskResult, fly_tasks, targets_met, task_flights

    kinds = _kinds(args.controller)
    vehicle = load_vehicle(args.vehicle)
    conditions = load_conditions(args.conditions)
    T = vehicle.period(args.T)
    task_flights(vehicle, conditions, T)        # refuses a world the tasks cannot fly in
    undesigned: dict[str, str] = {}
    asked = kinds
    shipped = shipped_preset(vehicle) if args.preset is None and args.T is None else None
    presets: dict[str, Preset] = {}
    if args.preset is None:
        from ..design import design_what_can_be

        # every kind designed by the rules; the IADRC of a packaged vehicle from its
        # robust-<vehicle> (designed, then tuned on these tasks)
        made, undesigned = design_what_can_be(vehicle, conditions, T, kinds)
        kinds = tuple(k for k in kinds if k not in undesigned)
        presets = {k: made.preset for k in kinds}
        if shipped is not None and "iadrc" in asked:
            presets["iadrc"] = as_preset(shipped)
            undesigned.pop("iadrc", None)
            kinds = tuple(k for k in asked if k in presets)
    else:
        preset = as_preset(args.preset)
        for k in kinds:
            preset.require(k)
        presets = {k: preset for k in kinds}
    folder = output_folder(args.out, expect=("verdict.html", "verdict.json"))
    flown = fly_tasks(vehicle, presets, kinds, conditions, T=T)
    figures = {k: flown[k] if k in flown else {t.key: TaskResult(math.nan, "no design")
                                               for t in TASKS} for k in asked}
    # the kinds with no design are not flown: a target relative to them is not judged
    met = targets_met({k: v for k, v in figures.items() if k in flown}) if "iadrc" in flown else {}
    verdict = _verdict(figures, met, vehicle.name, conditions.name)
    if args.preset is not None:
        source = f"preset {preset.name}"
    else:
        source = ("IADRC " + presets["iadrc"].name + ", the others designed by the rules"
                  if shipped is not None and "iadrc" in presets else "designed by the rules")
    verdict[0] += f" ({source}" + (f"; flown at T = {T * 1e3:g} ms)" if T != defaults.T else ")")
    verdict += [f"{k}: no design by the rules ({why})" for k, why in undesigned.items()]
    for line in verdict:
        print(line)
    for line in grid_lines(figures):
        print("  " + line)
    title = f"Which controller flies {vehicle.name} under {conditions.name}"
    page, table = folder.path("verdict.html"), folder.path("verdict.json")
    with atomic_write(page) as fh:
        fh.write(verdict_html(figures, title, verdict, met))
    write_json(table, {
        "vehicle": vehicle.name, "conditions": conditions.name,
        "presets": {k: p.name for k, p in presets.items()},
        "T": T,
        "verdict": verdict, "targets_met": met,
        "tasks": {t.key: {"label": t.label, "unit": t.unit, "target": t.target} for t in TASKS},
        "figures": {k: {t: {"value": (r.value if math.isfinite(r.value) else None),
                            "status": r.status} for t, r in row.items()}
                    for k, row in figures.items()}})
    folder.commit(provenance("compare"))
    print(f"wrote {page}, {table}")
    return 0
