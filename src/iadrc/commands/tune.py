"""``iadrc tune``: GA tuning of a controller on the OPI of eq. (28)."""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

from ..errors import config_error, missing_extra
from ..kinds import kinds_for
from ..outdir import check_output_file, hold_output_file
from ._common import add_budget_options, add_world_options, budget_limits, positive_float

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``tune`` sub-command."""
    p = sub.add_parser(
        "tune",
        help="tune a controller's gains with pymoo's GA on the OPI (eq. 28)",
        description=(
            "Tune one controller kind with pymoo's GA on the output performance index of "
            "eq. (28), each term normalised by its value for the starting preset (or --normalise), "
            "default weights: units equal, ITAE 0.6, USQR 0.2, UABS 0.2 (effort = applied "
            "thrust deviation / torques). Each generation is one batched simulation of "
            "population x cases. A checkpoint is saved every generation (OUT.ckpt); Ctrl-C "
            "stops cleanly (exit 130) and --resume continues exactly. Writes OUT (a preset "
            "in the paper.toml schema with provenance) and OUT's .json report; --pareto runs "
            "NSGA-II on (ITAE, USQR) and also writes .pareto.csv/.pareto.png."
        ),
    )
    p.add_argument("--controller", required=True, choices=kinds_for("tune"),
                   help="controller kind to tune")
    p.add_argument("--scenario", default=None,
                   help="scenario name(s) or TOML file(s), comma-separated (default tracking, "
                   "eq. 29); several: the OPI is the mean of the per-scenario OPIs")
    p.add_argument("--tasks", action="store_true",
                   help="score every candidate on the tasks of iadrc compare on --vehicle under "
                   "--conditions (steps, hover, helix, rotor loss, torque steps; each figure "
                   "over its target, the mean of the ratios floored at 1/2) instead of the OPI")
    p.add_argument("--T", type=positive_float, default=None,
                   help="with --tasks: the control period, s (default the vehicle's, as "
                   "iadrc compare)")
    p.add_argument("--campaign", default=None, metavar="SPEC",
                   help="risk-aware tuning: fly every candidate on every draw of this campaign "
                   "(name or .toml; its scenarios, vehicle, conditions and seed) and minimise "
                   "--risk of the per-draw OPIs; a failed draw scores 1e5 to 2e5")
    p.add_argument("--risk", choices=("mean", "cvar", "worst"), default="mean",
                   help="risk measure over the campaign's draws (default mean)")
    p.add_argument("--requirement", default=None, metavar="NAME",
                   help="with --campaign: minimise --risk of minus this requirement's "
                   "robustness over the draws instead of the OPI (--risk worst: make it hold "
                   "with the largest margin on the least favourable draw)")
    p.add_argument("--alpha", type=float, default=0.9,
                   help="CVaR level: the mean of the worst 1 - alpha of the draws (default 0.9)")
    p.add_argument("--units", default="z,phi,theta,psi",
                   help="comma-separated units to tune and score, among z, phi, theta, psi and "
                   "x, y (the position loop's axes, on scenarios that fly it; the x-y gains of "
                   "the preset's x-y controller) (default z,phi,theta,psi)")
    p.add_argument("--population", type=int, default=50, help="candidates per generation (50)")
    p.add_argument("--generations", type=int, default=50,
                   help="generations including the initial one (50)")
    p.add_argument("--seed", type=int, default=1, help="random seed (1)")
    p.add_argument("--weights", type=Path, default=None,
                   help="TOML file of [opi.<unit>] weight tables (default: OPIWeights defaults)")
    p.add_argument("--bounds", type=Path, default=None,
                   help="TOML bounds file (default: the packaged iadrc/tune/bounds.toml)")
    p.add_argument("--preset", default="paper",
                   help="starting preset: name or TOML file (default paper)")
    p.add_argument("--normalise", default=None, metavar="KIND[:PRESET]",
                   help="controller whose terms normalise the OPI (default: the tuned kind "
                   "with the starting preset), e.g. iadrc:paper")
    p.add_argument("--out", default=None,
                   help="output preset (default results/tune/<controller>-<scenario>.toml)")
    p.add_argument("--checkpoint", default=None,
                   help="checkpoint file (default OUT.ckpt)")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint")
    p.add_argument("--pareto", action="store_true",
                   help="NSGA-II on (ITAE, USQR); writes the front as CSV and PNG")
    p.add_argument("--name", default=None, help="name of the output preset (default tuned)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_world_options(p)
    add_budget_options(p)
    p.set_defaults(func=run)


def _normalise(text: str | None, preset: str) -> tuple[str, str] | None:
    if text is None:
        return None
    kind, _, name = text.partition(":")
    if kind not in kinds_for("tune"):
        raise config_error("normalise", text,
                           f"KIND[:PRESET] with KIND among {list(kinds_for('tune'))}")
    return kind, name or preset


def _num(v: float | None) -> str:
    return "inf" if v is None else f"{v:.6g}"


def _check_campaign_options(args: argparse.Namespace) -> None:
    """The options that only go with --campaign, and those that may not."""
    if args.campaign is None and (args.risk != "mean" or args.alpha != 0.9):
        raise config_error("--risk" if args.risk != "mean" else "--alpha",
                           args.risk if args.risk != "mean" else args.alpha,
                           "the default unless --campaign is given (a risk measure is over "
                           "a campaign's draws)")
    if args.requirement is not None and args.campaign is None:
        raise config_error("--requirement", args.requirement, "unset unless --campaign is given "
                           "(a requirement's robustness is scored over a campaign's draws)")
    if args.risk != "cvar" and args.alpha != 0.9:
        raise config_error("--alpha", args.alpha, "only with --risk cvar (the CVaR level)")
    if args.campaign is not None:
        for opt, given, default in (("--scenario", args.scenario, None),
                                    ("--conditions", args.conditions, "ideal"),
                                    ("--vehicle", args.vehicle, "paper")):
            if given != default:
                raise config_error(opt, given, f"unset with --campaign (the campaign names its "
                                   f"{opt[2:]})")


def run(args: argparse.Namespace) -> int:
    """Run the tuner; 0 on success, 1 if no feasible candidate was found, 130 if interrupted."""
    try:
        import pymoo  # noqa: F401  (the 'tune' extra)
    except ImportError:
        raise missing_extra("iadrc tune", "pymoo", "tune") from None
    from ..tune import TuneConfig, default_checkpoint, tune

    _check_campaign_options(args)
    if args.tasks:
        scen = f"tasks-{Path(args.vehicle).stem}"
    elif args.campaign is not None:
        scen = Path(args.campaign).stem if args.campaign.endswith(".toml") else args.campaign
    else:
        scen = "+".join(Path(s).stem if s.endswith(".toml") else s
                        for s in (args.scenario or "tracking").split(",") if s.strip())
    # held while the tuner runs: a second tune writing the same preset or checkpoint is refused
    held = [hold_output_file(Path("results/tune") / f"{args.controller}-{scen}.toml"
                             if args.out is None else args.out, "--out")]
    out = held[0].path
    check_output_file(out.with_suffix(".json"), "--out")
    ckpt = default_checkpoint(out) if args.checkpoint is None else args.checkpoint
    held.append(hold_output_file(ckpt, "--checkpoint"))
    config = TuneConfig(
        controller=args.controller,
        scenario=args.scenario,
        units=args.units,
        population=args.population,
        generations=args.generations,
        seed=args.seed,
        weights=args.weights,
        bounds=args.bounds,
        preset=args.preset,
        normalise=_normalise(args.normalise, args.preset),
        pareto=args.pareto,
        name=args.name,
        conditions=args.conditions,
        vehicle=args.vehicle,
        campaign=args.campaign,
        risk=args.risk,
        alpha=args.alpha,
        requirement=args.requirement,
        tasks=args.tasks,
        T=args.T,
    )
    with budget_limits(args):
        res = tune(config, out=out, checkpoint=ckpt, resume=args.resume,
                   progress=not args.quiet)
    if res.interrupted:
        print(f"iadrc tune: interrupted after generation {res.generation}; checkpoint "
              f"{res.checkpoint}; continue with the same options and --resume", file=sys.stderr)
        return 130
    kinds = Counter(r.split(":", 1)[0] for _, _, r in res.penalties)
    print(f"controller {args.controller}, scenario {scen}, units {','.join(res.config.units)}: "
          f"{res.generation} generations x {args.population} (seed {args.seed})")
    measure = "" if res.campaign is None else (
        f" ({res.config.risk}{'' if res.config.risk != 'cvar' else f' {res.config.alpha:g}'} "
        f"over {res.campaign['draws']} draws of {res.campaign['name']})")
    score = ("task score (mean figure/target, floored at 1/2)" if args.tasks else "OPI"
             if args.requirement is None else f"-robustness of requirement {args.requirement}")
    print(f"{score}{measure}: start {res.start_opi:.6g} -> tuned {res.best_opi:.6g}"
          + ("" if not res.front else f"; Pareto front of {len(res.front)} points"))
    if res.campaign is not None:
        print(f"failed draws: start {res.campaign['start_fail_share']:.1%} -> tuned "
              f"{res.campaign['final_fail_share']:.1%}")
    if kinds:
        print("penalised candidates: " + ", ".join(f"{k} {n}" for k, n in sorted(kinds.items())))
    if res.stability is not None:
        print("stability check: " + ", ".join(
            f"{s['unit']} {'stable' if s['stable'] else 'UNSTABLE'} "
            f"(radius {_num(s['closed_loop_radius'])})" for s in res.stability))
    if not res.feasible:
        print("iadrc tune: no feasible (stable, non-diverging) candidate found; nothing written",
              file=sys.stderr)
        return 1
    for f in res.files:
        print(f"wrote {f}")
    return 0
