"""``iadrc falsify``: search a campaign's conditions for the ones that break a requirement.

``iadrc falsify SPEC [--requirement NAME] [--controller K[,K...]] [--budget RUNS]
[--method cmaes|random|both] [--population N] [--worst] [--seed S] [--out DIR]``
searches the box of the campaign SPEC (its ``[vary]`` distributions' supports
and its grid) for the conditions that minimise the requirement's robustness
(:mod:`iadrc.falsify`), for each controller kind and preset of the campaign
(or those named), one generation a batch of runs. It writes into ``--out``:

``falsify.json``
    per search: whether and after how many runs the requirement was first
    missed, the least robustness found and its conditions, the replay command;
``falsified-<kind>-<preset>-<method>.toml``
    the one-draw campaign of the least robust conditions: ``iadrc campaign``
    on it flies that run again, bit for bit;
``history/<kind>-<preset>-<method>.json``
    every generation's candidates and robustness (the same command resumes
    an interrupted search from it);
``falsified-<kind>-<preset>-<method>.png``
    that run's figure (its least robust scenario case);
``search.png``
    the least robustness found against the runs flown, per search;
``report.html``
    the verdict of every search first, then these figures.

Exit 0 when no search found a violation, 1 when one did, 2 for bad input,
130 interrupted (the generations flown are kept: the same command continues).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

from ..errors import config_error
from ._common import add_budget_options, budget_limits, output_folder, provenance

__all__ = ["register", "run"]

_METHOD_CHOICES = ("cmaes", "random", "both")


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a whole number >= 1")
    return v


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``falsify`` sub-command."""
    p = sub.add_parser(
        "falsify",
        help="search a campaign's conditions for those that break a requirement",
        description="Search the box of the campaign SPEC (its [vary] distributions' supports "
        "and its grid) for the conditions that minimise a requirement's robustness, per "
        "controller and preset, with CMA-ES or plain Monte Carlo, one generation a batch of "
        "runs. Writes report.html (the verdict of every search first), falsify.json, the "
        "falsifying conditions as a one-draw campaign file (iadrc campaign flies it again) "
        "with its figure, the search's history and search.png into --out. "
        "Exit 0 when no violation was found, 1 when one was, 2 for bad input, 130 "
        "interrupted (the same command continues).",
    )
    p.add_argument("spec", metavar="SPEC", help="a campaign name or .toml file with requirements")
    p.add_argument("--requirement", default=None, metavar="NAME",
                   help="the requirement to falsify (default: the campaign's first)")
    p.add_argument("--presets", default=None, metavar="P[,P...]",
                   help="replace the campaign's presets (names or .toml paths, comma-separated): "
                   "e.g. a held-out check of a preset tuned on the campaign")
    p.add_argument("--controller", default=None, metavar="K[,K...]",
                   help="controller kinds to search (default: the campaign's)")
    p.add_argument("--budget", type=_positive_int, default=400, metavar="RUNS",
                   help="most runs per search (default 400)")
    p.add_argument("--method", choices=_METHOD_CHOICES, default="cmaes",
                   help="cmaes (default), random (plain Monte Carlo) or both (the comparison)")
    p.add_argument("--population", type=_positive_int, default=None, metavar="N",
                   help="candidates per generation (default CMA-ES's for the dimension, "
                   "at least 8)")
    p.add_argument("--worst", action="store_true",
                   help="search the whole budget for the least robust conditions (default: "
                   "stop after the generation holding the first violation)")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the search (default the campaign's)")
    p.add_argument("--out", default=None, help="output folder (default results/falsify/<name>)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    add_budget_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the searches; see the module docstring for the files and exit codes."""
    from ..campaign import load_campaign
    from ..outdir import safe_name

    with budget_limits(args):
        spec = load_campaign(args.spec)
        if args.presets is not None:
            from ..campaign import CampaignSpec

            d = spec.to_dict()
            # paths on the command line are relative to the working folder, not to the file
            d["presets"] = [str(Path(p).resolve()) if p.endswith(".toml") else p
                            for p in (x.strip() for x in args.presets.split(",")) if p]
            spec = CampaignSpec.from_dict(d, spec.name, path=spec.path)
    scenarios = spec.load_scenarios()
    reqs = {r.name: r for r in spec.all_requirements(scenarios)}
    if not reqs:
        raise config_error("SPEC", args.spec, "a campaign with requirements (a requirements "
                           "entry in the campaign or one of its scenarios)")
    name = args.requirement if args.requirement is not None else next(iter(reqs))
    if name not in reqs:
        raise config_error("--requirement", name, f"one of {list(reqs)}")
    kinds = spec.controllers
    if args.controller is not None:
        kinds = tuple(k.strip() for k in args.controller.split(",") if k.strip())
        for k in kinds:
            if k not in spec.controllers:
                raise config_error("--controller", k, f"a controller of the campaign, among "
                                   f"{list(spec.controllers)}")
    if args.seed is not None and args.seed < 0:
        raise config_error("--seed", args.seed, "a whole number >= 0")
    seed = spec.seed if args.seed is None else args.seed
    methods = ("cmaes", "random") if args.method == "both" else (args.method,)
    out = args.out if args.out is not None else str(Path("results/falsify") / safe_name(spec.name))
    with budget_limits(args):
        from ..campaign.run import check_budget
        from ..falsify import prepare

        check_budget(spec)
        for p in spec.presets:               # every search is checked before --out is touched
            for k in kinds:
                prepare(spec, reqs[name], k, p, args.budget, args.population)
        from .. import budget

        sc = scenarios[0]
        n_searches = len(spec.presets) * len(kinds) * len(methods)
        budget.check(f"{n_searches} searches of {args.budget} runs of {sc.duration:g} s",
                     substeps=n_searches * args.budget * round(sc.duration / sc.h),
                     memory_hint="a smaller --budget")
        folder = output_folder(out, expect=("falsify.json", "search.png", "report.html"))
        return _searches(args, spec, reqs[name], kinds, methods, seed, folder, out)


def _searches(args, spec, req, kinds, methods, seed, folder, out: str) -> int:
    import numpy as np
    import tomli_w

    from ..falsify import Generation, falsified_campaign, falsify, population_size, search_axes
    from ..falsify import search_key as key_of
    from ..io import atomic_write
    from ..progress import ProgressBar
    from ..report.data import write_json
    from ..requirements import to_unit

    d = len(search_axes(spec)[0])
    pop = population_size(d, args.population)
    jobs = [(k, p, m) for p in spec.presets for k in kinds for m in methods]
    bar = ProgressBar(len(jobs) * args.budget, label=f"falsify {req.name}", unit="run",
                      enabled=not args.quiet)
    results: dict[str, Any] = {}
    searches = []
    done_before = 0
    interrupted = False
    try:
        for kind, preset, method in jobs:
            stem = _stem(kind, preset, method)
            hist_path = folder.path("history", f"{stem}.json")
            key = key_of(spec, req, kind, preset, method, pop, seed)
            recorded = _read_history(hist_path, key)

            def save(s, hist_path=hist_path, key=key, base=done_before,
                     method=method) -> None:
                doc = {"key": key, "generations": [
                    {"u": g.u.tolist(), "robustness": [_json_num(x) for x in g.robustness],
                     "runs": g.runs} for g in s.generations]}
                with atomic_write(hist_path, encoding="utf-8") as fh:
                    json.dump(doc, fh)
                least = min(s.history(), default=math.inf)
                bar.advance(base + s.runs, f"{s.label} {method}: least robustness "
                            f"{_shown(float(to_unit(req, least)), req.unit)}")

            s = falsify(spec, req, kind, preset, budget=args.budget, method=method,
                        population=args.population, seed=seed, worst=args.worst,
                        recorded=[Generation(np.array(g["u"], dtype=np.float64),
                                             np.array([_num(x) for x in g["robustness"]]),
                                             int(g["runs"])) for g in recorded],
                        on_generation=save)
            if recorded and s.generations:
                save(s)
            searches.append(s)
            done_before += args.budget
            if s.interrupted:
                interrupted = True
                break
            results[f"{s.label} {method}"] = _write_search(spec, req, s, folder, out,
                                                           falsified_campaign, tomli_w)
    finally:
        bar.close()
    if interrupted:
        print(f"iadrc falsify: interrupted; the generations flown are kept in {out}; run the "
              "same command again to continue", file=sys.stderr)
        return 130
    doc = {"campaign": spec.name, "requirement": {"name": req.name, "formula": req.text,
                                                  "unit": req.unit},
           "budget_runs": args.budget, "population": pop, "seed": seed, "worst": args.worst,
           "searches": results, "provenance": provenance("falsify")}
    write_json(folder.path("falsify.json"), doc)
    search_png = _plot(searches, req, folder)
    _report(doc, req, search_png, folder)
    folder.commit(provenance("falsify"))
    _print(req, results, out)
    return 1 if any(r["violated"] for r in results.values()) else 0


def _stem(kind: str, preset: str, method: str) -> str:
    from ..outdir import safe_name

    return safe_name(f"{kind}-{Path(preset).stem}-{method}")


def _num(x: Any) -> float:
    """A robustness as stored: a number, or the strings "inf" / "-inf"."""
    return float(x)


def _json_num(x: float) -> float | str:
    """A robustness for JSON: a number, or "inf" / "-inf" (JSON has no infinities)."""
    return ("inf" if x > 0 else "-inf") if math.isinf(x) else float(x)


def _read_history(path: Path, key: str) -> list[dict[str, Any]]:
    """The recorded generations of the same search (none: a new search or other settings)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    if not isinstance(doc, dict) or doc.get("key") != key:
        return []
    gens = doc.get("generations")
    return gens if isinstance(gens, list) else []


def _shown(v: float, unit: str) -> str:
    if math.isinf(v):
        return "-inf (a run stopped, or an empty window)" if v < 0 else "+inf (vacuously met)"
    return f"{v:+.4g}" + (f" {unit}" if unit else "")


def _write_search(spec, req, s, folder, out: str, falsified_campaign, tomli_w) -> dict[str, Any]:
    """The falsified campaign file of a search, and its entry of falsify.json."""
    from ..campaign.spec import _resolve
    from ..requirements import to_unit

    u, rho = s.best()
    file = folder.path(f"falsified-{_stem(s.kind, s.preset, s.method)}.toml")
    base = Path(out).resolve()

    def refs(r: str) -> str:
        if not r.endswith(".toml"):
            return r                              # a packaged name
        return os.path.relpath(Path(_resolve(r, spec.path)).resolve(), base)

    doc = falsified_campaign(spec, s, u, refs)
    from ..io import atomic_write

    with atomic_write(file, "wb") as fh:
        fh.write(tomli_w.dumps(doc).encode())
    figure = _run_figure(doc, file, req, s, folder)
    first = s.runs_to_first_violation
    return {
        "controller": s.kind, "preset": s.preset_name, "method": s.method,
        "violated": first is not None, "runs_to_first_violation": first, "runs": s.runs,
        "generations": len(s.generations),
        "least_robustness": _json_num(float(to_unit(req, rho))),
        "conditions": s.values(u), "file": file.name, "figure": figure,
        # run in the folder of falsify.json (no machine's path in a file)
        "replay": f"iadrc campaign {file.name} --out replay-{_stem(s.kind, s.preset, s.method)}",
        "history": [_json_num(float(to_unit(req, x))) for x in s.history()],
    }


def _run_figure(doc: dict[str, Any], file: Path, req, s, folder) -> str:
    """The least robust run of the falsified campaign, flown again with every series."""
    from dataclasses import replace

    import numpy as np

    from ..campaign import CampaignSpec, make_plan
    from ..campaign.plan import _fly
    from ..report.figures import case_figure, figure_png, save_png
    from ..requirements import evaluate, to_unit

    spec = CampaignSpec.from_dict(doc, doc["name"], path=str(file))
    plan = make_plan(spec, check=False)
    best: tuple[float, Any, Any, int] | None = None
    for job in plan.jobs():
        _, sc, _, _, ci = job
        if req.name not in {r.name for r in spec.requirements_of(sc)}:
            continue
        res = _fly(plan, sc, [job], range(0, 1), [plan.world(0)], record=True)
        rho = float(evaluate([req], res)[req.name][0])
        if best is None or rho < best[0]:
            best = (rho, res, sc, ci)
    assert best is not None        # the search flew some run the requirement judges
    rho, res, sc, ci = best
    shown = _shown(float(np.asarray(to_unit(req, rho))), req.unit)
    title = (f"{s.label} — {sc.name}/{sc.cases[ci].name}: {req.name} robustness {shown}, "
             f"status {res.status_name(0)}")
    name = f"falsified-{_stem(s.kind, s.preset, s.method)}.png"
    single = replace(sc, cases=(sc.cases[ci],))
    save_png(figure_png(case_figure(single, 0, {s.kind: res}, title)), folder.path(name))
    return name


def _plot(searches, req, folder) -> bytes:
    import numpy as np
    from matplotlib.figure import Figure

    from ..report.figures import figure_png, save_png
    from ..requirements import to_unit

    fig = Figure(figsize=(7.0, 3.6), layout="constrained")
    ax = fig.add_subplot()
    for s in searches:
        h = np.asarray(to_unit(req, np.array(s.history())), dtype=np.float64)
        if not h.size:
            continue
        runs = np.arange(1, h.size + 1) * s.runs_per_candidate
        ax.step(runs, np.where(np.isfinite(h), h, np.nan), where="post",
                label=f"{s.label} {s.method}")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("runs flown")
    ax.set_ylabel(f"least robustness ({req.unit or 'SI'})")
    ax.set_title(f"{req.name}: {req.text}", fontsize=9)
    ax.legend(fontsize=8)
    png = figure_png(fig)
    save_png(png, folder.path("search.png"))
    return png


def _report(doc: dict[str, Any], req, search_png: bytes, folder) -> None:
    """``report.html``: the verdict per search first, then the search figure and each run's."""
    from ..report.html import _CSS, _e, _img, _table
    from ..report.html import write_report as write_html

    rows = []
    for label, r in doc["searches"].items():
        least = _shown(_num(r["least_robustness"]), req.unit)
        verdict = (f"<td class='bad'>violated after {r['runs_to_first_violation']} runs</td>"
                   if r["violated"] else f"<td>held in {r['runs']} runs</td>")
        conds = ", ".join(f"{k} = {v:.4g}" for k, v in r["conditions"].items())
        rows.append([f"<td>{_e(label)}</td>", verdict, f"<td class='num'>{_e(least)}</td>",
                     f"<td>{_e(conds)}</td>", f"<td><code>{_e(r['replay'])}</code></td>"])
    figs = []
    for label, r in doc["searches"].items():
        png = folder.path(r["figure"]).read_bytes()
        figs.append(f"<h3>{_e(label)}: its least robust run</h3>" + _img(png, label))
    title = f"Falsification of {req.name} on campaign {doc['campaign']}"
    page = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{_e(title)}"
            f"</title><style>{_CSS}</style></head><body><h1>{_e(title)}</h1>"
            f"<p>Requirement <code>{_e(req.name)}</code>: <code>{_e(req.text)}</code>. "
            f"Budget {doc['budget_runs']} runs per search, {doc['population']} candidates a "
            f"generation, seed {doc['seed']}. A robustness below zero breaks the requirement "
            "(by that much); the replay command, run in this folder, flies the least robust "
            "conditions again.</p>"
            + _table(["controller and method", "verdict", "least robustness", "conditions",
                      "replay"], rows)
            + "<h2>The search</h2>" + _img(search_png, "least robustness against runs flown")
            + "<h2>The runs</h2>" + "".join(figs) + "</body></html>")
    write_html(folder.path("report.html"), page)


def _print(req, results: dict[str, Any], out: str) -> None:
    print(f"falsify {req.name}: {req.text}")
    for label, r in results.items():
        conds = ", ".join(f"{k} = {v:.4g}" for k, v in r["conditions"].items())
        least = _shown(_num(r["least_robustness"]), req.unit)
        if r["violated"]:
            print(f"  {label}: violated after {r['runs_to_first_violation']} runs; least "
                  f"robustness {least} at {conds}")
        else:
            print(f"  {label}: held in {r['runs']} runs; least robustness {least} at {conds}")
    print(f"wrote {out}/report.html, falsify.json, search.png and the falsified campaigns; in "
          f"{out}, the 'replay' command of falsify.json flies one again")
