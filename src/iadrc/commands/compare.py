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

from .. import __version__
from ..kinds import kinds_for, parse_kinds
from ._common import output_folder, positive_float, provenance

if TYPE_CHECKING:  # the simulator stack is imported when the command runs, not for --help
    from ..study.tasks import TaskResult

__all__ = ["register", "run", "verdict_html"]

#: The kinds compared by default (every kind of :data:`iadrc.kinds.REGISTRY` compare flies).
_DEFAULT_KINDS = kinds_for("compare")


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


def verdict_html(figures: dict[str, dict[str, TaskResult]], title: str, verdict: list[str],
                 met: dict[str, bool | None]) -> str:
    """The report page: the verdict sentences, then the grid coloured against each row's best."""
    from ..report.tasks import TABLE_CSS, verdict_table

    esc = html.escape
    items = "".join(f"<li>{esc(v)}</li>" for v in verdict)
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{esc(title)}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em; max-width: 72em; }}
{TABLE_CSS}
</style></head><body>
<h1>{esc(title)}</h1>
<ul>{items}</ul>
{verdict_table(figures, met)}
<p>Made by iadrc {esc(__version__)} <code>iadrc compare</code>; tasks and rules:
docs/design.md.</p>
</body></html>
"""


def run(args: argparse.Namespace) -> int:
    """Design or load, fly the tasks, print the verdict and the grid, write the report."""
    from ..conditions import load_conditions, load_vehicle
    from ..io import atomic_write
    from ..presets import as_preset
    from ..report.data import write_json
    from ..report.tasks import grid_lines
    from ..study.tasks import TASKS, check_tasks, vehicle_tasks

    kinds = _kinds(args.controller)
    vehicle = load_vehicle(args.vehicle)
    conditions = load_conditions(args.conditions)
    preset = None if args.preset is None else as_preset(args.preset)
    check_tasks(vehicle, conditions, kinds, T=args.T, preset=preset)
    folder = output_folder(args.out, expect=("verdict.html", "verdict.json"))
    vt = vehicle_tasks(vehicle, conditions, kinds, T=args.T, preset=preset)
    figures, met, verdict, presets, T = vt.figures, vt.met, vt.verdict, vt.presets, vt.T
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
        "presets": dict(presets),
        "T": T,
        "verdict": verdict, "targets_met": met,
        "tasks": {t.key: {"label": t.label, "unit": t.unit, "target": t.target} for t in TASKS},
        "figures": {k: {t: {"value": (r.value if math.isfinite(r.value) else None),
                            "status": r.status} for t, r in row.items()}
                    for k, row in figures.items()}})
    folder.commit(provenance("compare"))
    print(f"wrote {page}, {table}")
    return 0
