"""``iadrc simulate``: run one scenario with one controller (or a demo) and write its files.

``iadrc simulate SCENARIO --controller {iadrc,lpid,nlpid} [--preset P] [--out DIR] [--plot]``
runs every case of a scenario (a packaged name, see ``iadrc scenarios``, or a
.toml path) in one batch, prints the metric table and writes ``result.csv``
(``--format csv``, the default) or ``result.mat`` (``--format mat``: MATLAB,
one struct per run in the struct array ``runs``, see :mod:`iadrc.matfile`),
``result.npz`` (:class:`iadrc.sim.SimResult` files, run i = case i),
``metrics.json`` and, with ``--plot``, one figure per case (plus the observer
figure for the IADRC, and with the position loop ``<case>_path.png``: the 3-D
path, top view and position error).

The demos ``hover`` and ``open-loop`` need no controller preset and take
``--duration``, ``--T`` and ``--h``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import defaults
from ..errors import ConfigError, config_error
from ..kinds import kinds_for
from ..outdir import OutputFolder, safe_name
from ..vocab import RESULT_FORMATS

if TYPE_CHECKING:
    from ..conditions import Vehicle
from ._common import (
    add_budget_options,
    add_world_options,
    budget_limits,
    output_folder,
    provenance,
)

DEMOS = {
    "hover": "thrust feed-forward f_t = m g, no feedback: the vehicle stays put",
    "open-loop": "open-loop rotor speeds: hover, then at 1 s rotors 2, 4 sped up 1 % and 1, 3 "
    "slowed to keep the thrust (a pure yaw torque: the vehicle spins up in place)",
}

#: Columns of the printed metric table: (row key, header, format).
TABLE = (
    ("case", "case", "s"), ("channel", "ch", "s"), ("status", "status", "s"),
    ("itae", "ITAE", "g"), ("usqr", "USQR", "g"), ("uabs", "UABS", "g"),
    ("overshoot_pct", "OS %", "g"), ("settling_s", "ts2% s", "g"),
    ("peak_error", "peak", "g"), ("peak_error_pct", "peak %", "g"),
    ("max_coupling", "coupling", "g"),
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` sub-command."""
    p = sub.add_parser(
        "simulate",
        help="run a scenario with one controller (or a demo) and write its result files",
        description="Run every case of SCENARIO (a packaged scenario, see 'iadrc scenarios', "
        "or a .toml file) with one controller and preset, print the metrics and write "
        "result.csv (or result.mat with --format mat), result.npz, metrics.json (and case "
        "figures with --plot; with the position loop also the 3-D path) into --out. "
        "Exit 0 when every run ended ok, 1 when one stopped (tilt, bounds, non-finite), 2 for "
        "bad input. Demos (no preset): " + "; ".join(f"{k}: {v}" for k, v in DEMOS.items()),
    )
    p.add_argument("case", nargs="?", default="hover", metavar="SCENARIO",
                   help="scenario name or .toml path, or a demo: " + ", ".join(DEMOS)
                   + " (default hover)")
    p.add_argument("--controller", choices=kinds_for("simulate"), default="iadrc",
                   help="controller kind (default iadrc)")
    p.add_argument("--preset", default=None,
                   help="preset name or .toml path (default: the packaged preset made for the "
                   "vehicle and world flown: tuned in the ideal world, robust in a realistic "
                   "one, tuned-path or robust-path for the position loop; on another packaged "
                   "vehicle in a realistic world the IADRC of its robust-<vehicle> at its own "
                   "period, else designed-<vehicle>; paper: the paper's own gains)")
    p.add_argument("--plot", action="store_true",
                   help="also write one figure per case (and its 3-D path with the position loop)")
    p.add_argument("--format", choices=RESULT_FORMATS, default="csv",
                   help="format of the time series: csv (result.csv, the default) or mat "
                   "(result.mat for MATLAB: the struct array runs, one struct per run with "
                   "t, states, references, wrench, status and metrics, and a provenance struct)")
    p.add_argument("--duration", type=float, default=None, help="demos only: run length, s "
                   "(default 5)")
    p.add_argument("--T", type=float, default=None, help="demos only: control period, s "
                   "(default 0.01)")
    p.add_argument("--h", type=float, default=None, help="demos only: RK4 sub-step, s "
                   "(default 0.001)")
    p.add_argument("--out", default=None, help="output folder (default "
                   "results/simulate/<scenario>-<controller>-<preset>[-<vehicle>-<conditions>]:"
                   " one folder per run, so a second run never replaces the first)")
    p.add_argument("--record-every", type=int, default=1, metavar="N",
                   help="keep every N-th control sample in the result files (default 1: all); "
                   "for long runs, so the record fits in memory")
    add_world_options(p)
    add_budget_options(p)
    p.set_defaults(func=run)


def _world(args: argparse.Namespace) -> tuple[Any, Any]:
    """The vehicle and conditions of ``--vehicle`` / ``--conditions`` (validated)."""
    from ..conditions import load_conditions, load_vehicle

    return load_vehicle(args.vehicle), load_conditions(args.conditions)


# The simulator and report stacks (numba, scipy, matplotlib) are imported inside the
# functions that run, so ``iadrc --help`` and ``iadrc simulate --help`` answer at once.
def _demo(args: argparse.Namespace, folder: OutputFolder) -> int:
    import numpy as np

    from ..matfile import run_structs
    from ..params import QuadrotorParams
    from ..sim import hover_controller, open_loop_rotor_controller, simulate

    veh, cond = _world(args)
    plant = QuadrotorParams() if cond.is_ideal else veh.to_params()
    world: dict[str, Any] = {"params": plant} if cond.is_ideal else {
        "vehicle": veh, "conditions": cond}
    if args.case == "hover":
        ctrl = hover_controller(plant)
    else:
        w0 = np.full(4, plant.hover_rotor_speed)
        w1 = w0.copy()
        w1[[1, 3]] *= 1.01
        w1[[0, 2]] *= np.sqrt(2.0 - 1.01**2)
        ctrl = open_loop_rotor_controller(w0, w1, 1.0, plant)
    res = simulate(ctrl, duration=5.0 if args.duration is None else args.duration,
                   T=defaults.T if args.T is None else args.T,
                   h=defaults.H if args.h is None else args.h,
                   record_every=args.record_every, meta={"case": args.case}, **world)
    labels = {"scenario": args.case, "case": args.case, "controller": str(res.meta["controller"]),
              "preset": "", "conditions": cond.name,
              "vehicle": "scenario plant" if cond.is_ideal else veh.name}
    series_path = _series_file(args, folder, res, lambda: run_structs(res, [labels]),
                               {"scenario": args.case, "conditions": cond.name})
    npz_path = res.save_npz(folder.path("result.npz"))
    folder.commit({**provenance("simulate"), "run": args.run_label})
    x = res.final_state[0]
    print(f"case {args.case}: status {res.status_name(0)}")
    print(f"final position [m]: x={x[0]:.4f} y={x[1]:.4f} z={x[2]:.4f}; "
          f"attitude [deg]: phi={np.degrees(x[6]):.2f} theta={np.degrees(x[7]):.2f} "
          f"psi={np.degrees(x[8]):.2f}")
    print(f"wrote {series_path} and {npz_path}")
    return 0 if res.ok.all() else 1


def format_table(rows: list[dict[str, Any]]) -> str:
    """The metric rows as a fixed-width text table (see :data:`TABLE`)."""
    def cell(v: Any, fmt: str) -> str:
        if v is None:
            return "-"
        return f"{v:.4g}" if fmt == "g" else str(v)

    body = [[h for _, h, _ in TABLE]] + [[cell(r[k], f) for k, _, f in TABLE] for r in rows]
    widths = [max(len(line[i]) for line in body) for i in range(len(TABLE))]
    return "\n".join("  ".join(c.rjust(w) if TABLE[i][2] == "g" else c.ljust(w)
                               for i, (c, w) in enumerate(zip(line, widths, strict=True)))
                     for line in body)


def default_preset(kind: str, position_loop: bool, ideal: bool, veh: Vehicle,
                   T: float = defaults.T) -> str:
    """The packaged preset made for a vehicle and world (see ``--preset``'s help).

    A packaged vehicle's ``robust-<vehicle>`` for the IADRC in a realistic world
    when the scenario's period ``T`` (s) is the vehicle's own, the one it was
    tuned at; its other kinds, and other periods, fly ``designed-<vehicle>``.
    """
    from ..presets import as_preset, list_presets, shipped_preset

    names = {n for n, _ in list_presets()}
    vehicle = veh.name
    designed = f"designed-{vehicle}"
    shipped = (shipped_preset(veh) if not ideal and kind == "iadrc" and T == veh.period()
               else None)
    if vehicle == defaults.VEHICLE:
        name = ("tuned" if ideal else "robust") + ("-path" if position_loop else "")
    elif shipped is not None:
        name = shipped
    else:
        name = designed if designed in names else "robust"
    try:
        as_preset(name).require(kind)
    except ConfigError:
        name = designed if designed in names else "designed-paper"
    return name


def _choose(args: argparse.Namespace) -> None:
    """Fill in the default preset and output folder, naming the run."""
    from ..conditions import load_conditions, load_vehicle

    veh, cond = load_vehicle(args.vehicle), load_conditions(args.conditions)
    demo = args.case in DEMOS
    if args.preset is None:
        if demo:
            args.preset = "paper"            # a demo flies no preset
        else:
            from ..scenarios import load_scenario

            sc = load_scenario(args.case)
            args.preset = default_preset(args.controller, sc.position_loop, cond.is_ideal, veh,
                                         sc.T)
            args.preset_note = f" (the default for the {veh.name} vehicle, {cond.name} world)"
    stem, pstem = _name_of(args.case), _name_of(args.preset)
    args.run_label = " ".join([stem, args.controller, *([] if demo else [pstem]), veh.name,
                               cond.name])
    if args.out is None:
        world = "" if cond.is_ideal and veh.name == defaults.VEHICLE else \
            f"-{veh.name}-{cond.name}"
        parts = [stem] if demo else [stem, args.controller, pstem]
        args.out = str(Path("results/simulate") / safe_name("-".join(parts) + world))


def _name_of(ref: str) -> str:
    """A packaged name as it is; a file by its stem and a digest of its content."""
    if not ref.endswith(".toml"):
        return ref
    import hashlib

    try:
        digest = hashlib.sha256(Path(ref).read_bytes()).hexdigest()[:8]
    except OSError:
        return Path(ref).stem           # the loader names the problem
    return f"{Path(ref).stem}.{digest}"


def _warn_if_replacing(out: str, label: str) -> None:
    """One line when ``--out`` holds another run's results (they are replaced, not silently)."""
    import json
    import sys

    from ..outdir import MANIFEST

    try:
        before = json.loads((Path(out) / MANIFEST).read_text(encoding="utf-8")).get("run")
    except (OSError, ValueError, AttributeError):
        return
    if isinstance(before, str) and before != label:
        print(f"iadrc simulate: warning: {out} holds the results of another run ({before}); "
              f"they are replaced by this one's ({label})", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run a demo or a scenario; exit 0 when every run ended ``ok``, 1 otherwise."""
    with budget_limits(args):
        _choose(args)
    folder = output_folder(args.out, expect=(f"result.{args.format}", "result.npz",
                                             "metrics.json"))
    _warn_if_replacing(args.out, args.run_label)
    with budget_limits(args):
        if args.case in DEMOS:
            return _demo(args, folder)
        return _scenario(args, folder)


def _series_file(args: argparse.Namespace, folder: OutputFolder, res: Any,
                 runs: Callable[[], list[dict[str, Any]]], facts: dict[str, Any]) -> Path:
    """Write ``result.csv``, or ``result.mat`` (``runs``, ``provenance``) for ``--format mat``."""
    from ..matfile import mat_provenance, save_mat

    if args.format == "csv":
        return res.save_csv(folder.path("result.csv"))
    return save_mat(folder.path("result.mat"), {
        "runs": runs(),
        "provenance": mat_provenance("iadrc simulate", args, **facts)})


def _requirements(sc: Any, res: Any) -> list[dict[str, Any]]:
    """Each scenario requirement's robustness per case (its unit; None: a run that stopped)."""
    import math

    import numpy as np

    from ..requirements import evaluate, to_unit

    rho = evaluate(sc.requirements, res)
    out = []
    for r in sc.requirements:
        vals = np.asarray(to_unit(r, rho[r.name]), dtype=np.float64)
        out.append({"name": r.name, "formula": r.text, "unit": r.unit,
                    "robustness": {c.name: (("inf" if v > 0 else "-inf") if math.isinf(v)
                                            else float(v))
                                   for c, v in zip(sc.cases, vals, strict=True)}})
    return out


def _scenario(args: argparse.Namespace, folder: OutputFolder) -> int:
    for opt in ("duration", "T", "h"):
        if getattr(args, opt) is not None:
            raise config_error(f"--{opt}", getattr(args, opt),
                               "left out for a scenario (its file sets duration, T and h)")
    from ..matfile import study_runs
    from ..presets import as_preset
    from ..report.data import write_json
    from ..scenarios import load_scenario
    from ..study import metric_rows, run_study

    sc = load_scenario(args.case)
    pre = as_preset(args.preset)
    veh, cond = _world(args)
    study = run_study([sc], [pre], (args.controller,), conditions=[cond], vehicle=veh,
                      record_every=args.record_every)
    res = next(iter(study.results.values()))
    rows = metric_rows(study)
    facts = {"scenario": sc.name, "scenario_source": sc.source, "preset": pre.name,
             "preset_source": pre.source, "controller": args.controller,
             "conditions": cond.name, "vehicle": str(res.meta.get("vehicle", ""))}
    judged = _requirements(sc, res)
    written = [_series_file(args, folder, res, lambda: study_runs(study, rows), facts),
               res.save_npz(folder.path("result.npz")),
               write_json(folder.path("metrics.json"), {"meta": {k: v for k, v in res.meta.items()
                                                          if isinstance(v, str | int | float)},
                                                 "rows": rows, "requirements": judged})]
    if args.plot:
        from ..report.figures import (
            case_figure,
            figure_png,
            observer_figure,
            path_figure,
            save_png,
        )

        for i, c in enumerate(sc.cases):
            title = f"{args.controller} / preset {pre.name} — {sc.name} / {c.name}"
            written.append(save_png(figure_png(case_figure(sc, i, {args.controller: res},
                                                           title)),
                                    folder.path(f"{safe_name(c.name)}.png")))
            path = path_figure(sc, i, {args.controller: res}, title)
            if path is not None:
                written.append(save_png(figure_png(path),
                                        folder.path(f"{safe_name(c.name)}_path.png")))
            fig = observer_figure(sc, i, res, pre, title) if args.controller == "iadrc" else None
            if fig is not None:
                written.append(save_png(figure_png(fig),
                                        folder.path(f"{safe_name(c.name)}_observer.png")))
    folder.commit({**provenance("simulate"), "run": args.run_label})
    where = "" if cond.is_ideal else f", vehicle {veh.name} under {cond.name}"
    note = getattr(args, "preset_note", "")
    print(f"scenario {sc.name}, controller {args.controller}, preset {pre.name}{note}{where}: "
          + "; ".join(f"{c.name} {res.status_name(i)}" for i, c in enumerate(sc.cases)))
    print(format_table(rows))
    print("units: ITAE m s^2 / rad s^2; USQR, UABS of f_t - m g (N) and torques (N m); "
          "peak, coupling in m or deg")
    for r in judged:
        shown = ", ".join(f"{c} {v if isinstance(v, str) else f'{v:+.4g}'}"
                          for c, v in r["robustness"].items())
        met = sum(float(v) >= 0 for v in r["robustness"].values())
        unit = f" ({r['unit']})" if r["unit"] else ""
        print(f"requirement {r['name']} ({r['formula']}): met in {met} of "
              f"{len(r['robustness'])} cases; robustness{unit}: {shown}")
    print("wrote " + ", ".join(str(p) for p in written))
    return 0 if res.ok.all() else 1
