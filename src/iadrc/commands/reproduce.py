"""``iadrc reproduce``: run every study case with IADRC, LPID and NLPID and write the report."""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from typing import TYPE_CHECKING

from ..kinds import kinds_for, parse_kinds
from ..vocab import CLAIMS_TABLE_END, CLAIMS_TABLE_START, DEFAULT_SCENARIOS, KINDS, STUDY_FORMATS
from ._common import add_budget_options, add_world_options, budget_limits, output_folder

if TYPE_CHECKING:
    from ..report.reproduce import Reproduction


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` sub-command."""
    p = sub.add_parser(
        "reproduce",
        help="run the paper's study cases with every controller and write the report",
        description="Run every study case (default: " + ", ".join(DEFAULT_SCENARIOS)
        + ") with the IADRC, LPID and NLPID for each preset (default: paper, tuned and robust "
        "when those presets exist) under each conditions (default: ideal, the paper's world, "
        "and realistic, the paper's vehicle with motors, sensors, wind and ground), and "
        "write DIR/report.html (self-contained, the verdict first, interactive figures), "
        "metrics.json, metrics.csv, figures/*.png and data/series.parquet (--format csv: "
        "data/*.csv; --format mat: study.mat for MATLAB). Every file is written to a temporary "
        "name and renamed. Exit 0 when everything ran, even if some of the paper's claims "
        "did not hold (the report says which); 2 for bad input.",
    )
    p.add_argument("--preset", action="extend", nargs="+", default=None, metavar="NAME",
                   help="preset names or .toml paths (repeatable)")
    p.add_argument("--scenario", action="extend", nargs="+", default=None, metavar="NAME",
                   help="scenario names or .toml paths (repeatable; default all study cases)")
    others = ", ".join(k for k in kinds_for("reproduce") if k not in KINDS)
    p.add_argument("--controller", default=",".join(KINDS), metavar="KINDS",
                   help=f"comma-separated controller kinds (default {','.join(KINDS)}, "
                   f"the paper's; also {others}: the presets need their tables, as the "
                   "designed-<vehicle> presets have)")
    p.add_argument("--out", default="results", help="output folder "
                   "(default results/)")
    p.add_argument("--no-data", action="store_true", help="skip the time series "
                   "(data/series.parquet, or the runs of study.mat)")
    p.add_argument("--format", choices=STUDY_FORMATS, default="parquet",
                   help="format of the time series: parquet (data/series.parquet, the default), "
                   "csv (data/*.csv) or mat (study.mat for MATLAB: every run as a struct, the "
                   "metrics and the claims)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--vehicles", default=None, metavar="NAMES",
                   help="comma-separated vehicles whose verdict grid (iadrc compare's tasks, "
                   "realistic, every kind) heads the report, or none (default: every packaged "
                   "vehicle for the default study, none with --scenario)")
    p.add_argument("--markdown", action="store_true",
                   help="also print the claims table in Markdown (one column per preset), "
                   "between the README's markers " + CLAIMS_TABLE_START + " and "
                   + CLAIMS_TABLE_END + ", to paste into the README")
    add_world_options(p, conditions="ideal realistic", many=True)
    add_budget_options(p)
    p.set_defaults(func=run)


def _progress(line: str) -> None:
    print(f"[reproduce] {line}", file=sys.stderr, flush=True)


def _command(args: argparse.Namespace) -> str:
    """The command line equivalent to ``args`` (for the provenance)."""
    parts = ["iadrc", "reproduce"]
    if args.preset:
        parts += ["--preset", *args.preset]
    if args.scenario:
        parts += ["--scenario", *args.scenario]
    if args.controller != ",".join(KINDS):
        parts += ["--controller", args.controller]
    if args.conditions:
        parts += ["--conditions", *args.conditions]
    if args.vehicle != "paper":
        parts += ["--vehicle", args.vehicle]
    parts += ["--out", str(args.out)]
    parts += ["--no-data"] if args.no_data else []
    parts += ["--format", args.format] if args.format != "parquet" else []
    parts += ["--no-figures"] if args.no_figures else []
    parts += ["--markdown"] if args.markdown else []
    return " ".join(parts)


def _vehicles(args: argparse.Namespace) -> tuple[str, ...]:
    """The vehicles whose verdict grid the report shows (``--vehicles``)."""
    from ..conditions import vehicle_names

    if args.vehicles is None:
        return tuple(vehicle_names()) if args.scenario is None else ()
    names = tuple(v.strip() for v in args.vehicles.split(",") if v.strip())
    return () if names == ("none",) else names


def run(args: argparse.Namespace) -> int:
    """Run the study and print the claims (and with ``--markdown`` their table); 0 when it ran."""
    # the report stack (numba, matplotlib) is imported here, not for --help
    from ..report import reproduce
    from ..report.markdown import claims_markdown

    kinds = parse_kinds(args.controller, "reproduce")     # bad input: nothing written
    folder = output_folder(args.out, expect=("report.html", "metrics.json", "metrics.csv")
                           + (("study.mat",) if args.format == "mat" else ()))
    with budget_limits(args):
        rep = reproduce(
            folder,
            presets=args.preset,
            scenarios=args.scenario,
            kinds=kinds,
            figures=not args.no_figures,
            data=not args.no_data,
            progress=_progress,
            command=_command(args),
            conditions=args.conditions,
            vehicle=args.vehicle,
            fmt=args.format,
            vehicles=_vehicles(args),
        )
    for line in summary_lines(rep):
        print(line)
    if args.markdown:
        per_preset: dict[str, list] = {}
        for c in rep.claims:
            per_preset.setdefault(c.preset, []).append(c)
        print()
        print(CLAIMS_TABLE_START)
        print(claims_markdown(per_preset), end="")
        print(CLAIMS_TABLE_END)
    return 0


#: Most lines the terminal summary prints (the report holds the rest).
SUMMARY_LINES = 15


def summary_lines(rep: Reproduction) -> list[str]:
    """The terminal summary of a reproduction: at most :data:`SUMMARY_LINES` lines.

    The winners per preset column (the report's verdict table, counted), the
    claims held per column, how many runs stopped, and the report's path.
    """
    from ..report.figures import LABELS
    from ..report.grid import claim_grid, count_line
    from ..report.verdict import verdict_rows, wins

    kinds = list(rep.study.kinds)
    verdicts = verdict_rows(rep.rows, kinds)
    cases = Counter(v.preset for v in verdicts)
    lines = ["cases won (least OPI among the runs that flew; the report's verdict table):"]
    cols = list(wins(verdicts, kinds).items())
    room = SUMMARY_LINES - 4
    for col, w in cols[:room]:
        lines.append(f"  {col}: " + ", ".join(f"{LABELS.get(k, k)} {w[k]}" for k in kinds)
                     + f" of {cases[col]}")
    if len(cols) > room:
        lines[-1] = f"  ... and {len(cols) - room + 1} more columns (see the report)"
    lines.append("claims: " + count_line(claim_grid(rep.claims)))
    n_runs = sum(r.n_runs for r in rep.study.results.values())
    n_stop = sum(int((~r.ok).sum()) for r in rep.study.results.values())
    lines.append(f"runs that stopped: {n_stop} of {n_runs} (each with its status in the report)")
    lines.append(f"report: {rep.report} ({rep.wall_s['total']:.1f} s)")
    return lines
