"""``iadrc reproduce``: run every study case with IADRC, LPID and NLPID and write the report."""

from __future__ import annotations

import argparse
import sys

from ..vocab import CLAIMS_TABLE_END, CLAIMS_TABLE_START, DEFAULT_SCENARIOS, RESULT_FORMATS
from ._common import add_budget_options, add_world_options, budget_limits, output_folder


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` sub-command."""
    p = sub.add_parser(
        "reproduce",
        help="run the paper's study cases with every controller and write the report",
        description="Run every study case (default: " + ", ".join(DEFAULT_SCENARIOS)
        + ") with the IADRC, LPID and NLPID for each preset (default: paper, tuned and robust "
        "when those presets exist) under each conditions (default: ideal, the paper's world, "
        "and realistic, the paper's vehicle with motors, sensors, wind and ground), and "
        "write DIR/report.html (self-contained), metrics.json, "
        "metrics.csv, figures/*.png and data/*.csv (or, with --format mat, study.mat for "
        "MATLAB). Every file is written to a temporary "
        "name and renamed. Exit 0 when everything ran, even if some of the paper's claims "
        "did not hold (the report says which); 2 for bad input.",
    )
    p.add_argument("--preset", action="extend", nargs="+", default=None, metavar="NAME",
                   help="preset names or .toml paths (repeatable)")
    p.add_argument("--scenario", action="extend", nargs="+", default=None, metavar="NAME",
                   help="scenario names or .toml paths (repeatable; default all study cases)")
    p.add_argument("--out", default="results", help="output folder "
                   "(default results/)")
    p.add_argument("--no-data", action="store_true", help="skip the time series (data/*.csv, "
                   "or the runs of study.mat)")
    p.add_argument("--format", choices=RESULT_FORMATS, default="csv",
                   help="format of the time series: csv (data/*.csv, the default) or mat "
                   "(study.mat for MATLAB: every run as a struct, the metrics and the claims)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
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
    if args.conditions:
        parts += ["--conditions", *args.conditions]
    if args.vehicle != "paper":
        parts += ["--vehicle", args.vehicle]
    parts += ["--out", str(args.out)]
    parts += ["--no-data"] if args.no_data else []
    parts += ["--format", args.format] if args.format != "csv" else []
    parts += ["--no-figures"] if args.no_figures else []
    parts += ["--markdown"] if args.markdown else []
    return " ".join(parts)


def run(args: argparse.Namespace) -> int:
    """Run the study and print the claims (and with ``--markdown`` their table); 0 when it ran."""
    # the report stack (numba, matplotlib) is imported here, not for --help
    from ..report import reproduce
    from ..report.grid import claim_grid, count_line
    from ..report.markdown import claims_markdown

    folder = output_folder(args.out, expect=("report.html", "metrics.json", "metrics.csv")
                           + (("study.mat",) if args.format == "mat" else ()))
    with budget_limits(args):
        rep = reproduce(
            folder,
            presets=args.preset,
            scenarios=args.scenario,
            figures=not args.no_figures,
            data=not args.no_data,
            progress=_progress,
            command=_command(args),
            conditions=args.conditions,
            vehicle=args.vehicle,
            fmt=args.format,
        )
    verdict = {True: "held", False: "did NOT hold", None: "not checked"}
    for c in rep.claims:
        print(f"[{c.preset}] {verdict[c.held]}: {c.claim} ({c.key})")
        print(f"    measured: {c.measured}")
    print("claims: " + count_line(claim_grid(rep.claims)))
    bad = [f"{k[0]}/{k[1]}/{k[2]}: " + ", ".join(r.status_name(i) for i in range(r.n_runs))
           for k, r in rep.study.results.items() if not r.ok.all()]
    if bad:
        print("runs that stopped (explicit status, see the report): " + "; ".join(bad))
    print(f"report: {rep.report} ({rep.wall_s['total']:.1f} s)")
    if args.markdown:
        per_preset: dict[str, list] = {}
        for c in rep.claims:
            per_preset.setdefault(c.preset, []).append(c)
        print()
        print(CLAIMS_TABLE_START)
        print(claims_markdown(per_preset), end="")
        print(CLAIMS_TABLE_END)
    return 0
