"""``iadrc campaign``: run a robustness campaign, or replay one of its runs.

``iadrc campaign SPEC [--out DIR] [--format parquet|csv|mat] [--scheduler ADDRESS]
[--connect-timeout S]``
runs the campaign file SPEC (a packaged name or a .toml path) in chunks,
keeping each chunk as it finishes, so the same command after Ctrl-C or a kill
continues where it stopped. ``iadrc campaign replay DIR RUN [--out OUT]``
flies run RUN of the campaign in DIR again, checks it is bit-identical to
its row, and writes its time series and figure. ``iadrc campaign`` alone
lists the packaged campaigns.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..defaults import CONNECT_TIMEOUT_S, MAX_CONNECT_TIMEOUT_S
from ..errors import config_error
from ..vocab import CAMPAIGN_FORMATS
from ._common import add_budget_options, budget_limits, output_folder, positive_float

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``campaign`` sub-command."""
    p = sub.add_parser(
        "campaign",
        help="run a robustness campaign (Monte Carlo, maps) or replay one of its runs",
        description="Run the campaign file SPEC (packaged name or .toml path; 'iadrc campaign' "
        "lists the packaged ones) into --out: campaign.toml, chunks/*.parquet, runs.parquet "
        "(or .csv; with --format mat also runs.mat), summary.json, report.html and figures/. "
        "Chunks already in --out from the "
        "same campaign are reused, so re-running after an interruption continues. With "
        "--scheduler (or a [cluster] table in the file) the chunks run on a Dask cluster. "
        "'iadrc campaign replay DIR RUN' re-runs one run exactly and plots it. Exit 0 when it "
        "ran (whatever the success rates), 1 when a replay differs from its row, 2 for bad "
        "input, 130 interrupted.",
    )
    p.add_argument("target", nargs="*", metavar="SPEC | replay DIR RUN",
                   help="a campaign name or .toml file; or: replay DIR RUN")
    p.add_argument("--out", default=None, help="output folder (default results/campaign/<name>; "
                   "for replay: DIR/replay-<RUN>)")
    p.add_argument("--format", choices=CAMPAIGN_FORMATS, default="parquet",
                   help="format of the run table: parquet (default), csv (runs.csv), or mat "
                   "(runs.mat for MATLAB, the table as a struct of columns and the summary, "
                   "beside runs.parquet)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address, tcp://HOST:PORT or HOST:PORT, e.g. "
                   "tcp://10.0.0.1:8786 (default: the file's [cluster] table, else this "
                   "machine); checked before anything is written: an address nothing "
                   "answers at, or not a Dask scheduler's, is refused (exit 2)")
    p.add_argument("--connect-timeout", type=positive_float, default=CONNECT_TIMEOUT_S,
                   metavar="S", help="seconds connecting to the scheduler and its answer may "
                   f"take before it is refused (default {CONNECT_TIMEOUT_S:g}, at most "
                   f"{MAX_CONNECT_TIMEOUT_S:g})")
    p.add_argument("--seed", type=int, default=None,
                   help="replace the file's seed (new draws and new noise: a held-out campaign)")
    p.add_argument("--presets", default=None, metavar="P[,P...]",
                   help="replace the file's presets (names or .toml paths, comma-separated), "
                   "e.g. to compare a freshly tuned preset with robust")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_budget_options(p)
    p.set_defaults(func=run)


def _list() -> int:
    from ..campaign import campaign_names, load_campaign

    for name in campaign_names():
        spec = load_campaign(name)
        print(f"{name}: {spec.description} ({spec.n_draws} draws x "
              f"{spec.runs_per_draw()} runs)")
    return 0


def run(args: argparse.Namespace) -> int:
    """Run the campaign or the replay; see the module docstring for the exit codes."""
    if not args.target:
        return _list()
    if args.target[0] == "replay":
        return _replay(args)
    if len(args.target) != 1:
        raise config_error("SPEC", " ".join(args.target), "one campaign name or .toml file (or "
                           "'replay DIR RUN')")
    return _campaign(args)


def _campaign(args: argparse.Namespace) -> int:
    from ..campaign import load_campaign
    from ..campaign.report import write_report
    from ..campaign.run import campaign_cluster, check_budget, run_campaign
    from ..executor import connect_timeout, scheduler_address
    from ..outdir import safe_name

    # the options' form first: refused before the campaign is even read
    if args.scheduler is not None:
        scheduler_address(args.scheduler, "--scheduler")
    timeout = connect_timeout(args.connect_timeout, "--connect-timeout")
    with budget_limits(args):  # loading reads the scenarios' trajectory files
        spec = _with_overrides(load_campaign(args.target[0]), args)
    # a held-out or comparison campaign gets its own default folder: it never replaces the
    # plain campaign's results
    stem = (spec.name + ("" if args.seed is None else f"-seed{args.seed}")
            + ("" if args.presets is None else "-" + "+".join(Path(p).stem for p in spec.presets)))
    out = args.out if args.out is not None else str(Path("results/campaign") / safe_name(stem))
    command = " ".join(["iadrc", "campaign", args.target[0], "--out", out]
                       + (["--format", args.format] if args.format != "parquet" else [])
                       + ([] if args.seed is None else ["--seed", str(args.seed)])
                       + ([] if args.presets is None else ["--presets", args.presets]))
    table = "runs.csv" if args.format == "csv" else "runs.parquet"
    with budget_limits(args):
        check_budget(spec)
        # the scheduler answers (or is refused) before --out is touched: a refusal writes nothing
        with campaign_cluster(spec, args.scheduler, timeout, "--scheduler") as client:
            folder = output_folder(out, expect=(table, "summary.json", "report.html",
                                                *(["runs.mat"] if args.format == "mat" else [])))
            res = run_campaign(spec, folder, scheduler=client, fmt=args.format,
                               progress=not args.quiet, report=write_report, command=command)
    done = res.chunks_run + res.chunks_reused
    if res.interrupted:
        print(f"iadrc campaign: interrupted; {done} of {res.plan.n_chunks} chunks kept in {out}; "
              "run the same command again to continue", file=sys.stderr)
        return 130
    _print_summary(res, out)
    return 0


def _with_overrides(spec, args: argparse.Namespace):
    """The campaign with ``--seed`` / ``--presets`` in place of the file's, validated again."""
    if args.seed is None and args.presets is None:
        return spec
    from ..campaign import CampaignSpec

    d = spec.to_dict()
    if args.seed is not None:
        d["seed"] = args.seed
    if args.presets is not None:
        # paths on the command line are relative to the working folder, not to the file
        d["presets"] = [str(Path(p).resolve()) if p.endswith(".toml") else p
                        for p in (x.strip() for x in args.presets.split(",")) if p]
    return CampaignSpec.from_dict(d, spec.name, path=spec.path)


def _print_summary(res, out: str) -> None:
    from ..campaign.summary import ATTITUDE, HEADING, summarise

    s = summarise(res.plan, res.table)
    print(f"campaign {res.plan.spec.name}: {res.plan.n_runs} runs in {res.plan.n_chunks} chunks "
          f"({res.chunks_reused} reused) on {res.where}, {res.wall_s:.1f} s")
    for label, c in s["controllers"].items():
        lo, hi = c["wilson95"]
        line = (f"  {label}: ok {c['ok']}/{c['runs']} = {100 * c['success_rate']:.1f} % "
                f"(95 % {100 * lo:.1f}-{100 * hi:.1f} %)")
        # roll/pitch and the heading apart: a heading far off says nothing of staying up
        for key, what in ((ATTITUDE, "roll/pitch"), (HEADING, "heading")):
            if key in c["quantiles"]:      # the scenarios score such an angle
                p90 = c["quantiles"][key]["p90"]
                p90s = "failed" if p90 is None else f"{p90:.3g} deg"
                p90ok = c["quantiles_ok"][key]["p90"]
                p90oks = "-" if p90ok is None else f"{p90ok:.3g}"
                line += f"; p90 peak {what} error {p90s} (flown runs: {p90oks})"
        reqs = c.get("requirements", {})
        if reqs:
            line += "; requirements met: " + ", ".join(
                f"{name} {r['met']}/{r['runs']}" for name, r in reqs.items())
        print(line)
    tables = [f.name for f in res.files if f.stem == "runs"]
    print("wrote " + ", ".join(f"{out}/{n}" for n in [*tables, "summary.json", "report.html"]))


def _replay(args: argparse.Namespace) -> int:
    from ..campaign.replay import replay
    from ..report.figures import case_figure, figure_png, save_png

    if len(args.target) != 3:
        raise config_error("replay", " ".join(args.target[1:]), "DIR RUN: the campaign's "
                           "output folder and a run number")
    folder_in, run_s = args.target[1], args.target[2]
    try:
        run_no = int(run_s)
    except ValueError:
        raise config_error("RUN", run_s, "a run number (an integer)") from None
    out = args.out if args.out is not None else str(Path(folder_in) / f"replay-{run_no}")
    folder = output_folder(out, expect=("result.csv", "result.npz", "run.png"))
    with budget_limits(args):
        rep = replay(folder_in, run_no)
    res = rep.result
    written = [res.save_csv(folder.path("result.csv")), res.save_npz(folder.path("result.npz"))]
    title = (f"run {run_no}: {rep.kind} / preset {rep.preset} — {rep.scenario.name} / "
             f"{rep.scenario.cases[0].name}")
    written.append(save_png(figure_png(case_figure(rep.scenario, 0, {rep.kind: res}, title)),
                            folder.path("run.png")))
    folder.commit({"command": f"iadrc campaign replay {folder_in} {run_no}", "run": run_no})
    print(f"run {run_no}: {rep.kind}:{rep.preset} on {rep.scenario.name}/"
          f"{rep.scenario.cases[0].name}, status {rep.replayed['status']}, stop "
          f"{rep.replayed['stop_time']:g} s")
    print("parameters: " + ", ".join(f"{k} = {v:g}" for k, v in rep.replayed.items()
                                     if k in rep.row and "." in k))
    if rep.mismatched:
        print("replay DIFFERS from the run table in: " + ", ".join(
            f"{c} (table {rep.row[c]!r}, now {rep.replayed[c]!r})" for c in rep.mismatched),
            file=sys.stderr)
        return 1
    n = sum(1 for c in rep.replayed if c in rep.row)
    print(f"bit-identical to its row of the run table ({n} columns)")
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
