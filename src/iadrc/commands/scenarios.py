"""``iadrc scenarios``: list the packaged study scenarios, or validate and show one."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ._common import add_budget_options, budget_limits

if TYPE_CHECKING:  # the simulator stack is imported when the command runs, not for --help
    from ..scenarios import Scenario


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``scenarios`` sub-command."""
    p = sub.add_parser(
        "scenarios",
        help="list the study scenarios (or validate and show one)",
        description="Without an argument, list the packaged scenarios (the paper's study "
        "cases) with their cases and a one-line description. With a scenario name or a path "
        "to a .toml scenario file, validate it and show its settings, cases, references "
        "and events (exit 2 and the offending key path if the file is invalid).",
    )
    p.add_argument("scenario", nargs="?", default=None, help="scenario name or .toml path")
    add_budget_options(p)  # showing a scenario evaluates its references over the whole run
    p.set_defaults(func=run)


def _show(sc: Scenario) -> None:
    from ..sim import REF_NAMES

    print(f"scenario {sc.name} ({sc.source})")
    print(f"  {sc.description}")
    if sc.paper:
        print(f"  paper: {sc.paper}")
    print(f"  duration {sc.duration:g} s, T = {sc.T:g} s, h = {sc.h:g} s, position loop: "
          f"{'yes' if sc.position_loop else 'no'}; scored channels: {', '.join(sc.channels)}")
    t = sc.time_grid()
    for c in sc.cases:
        print(f"  case {c.name}: {c.description}")
        init = ", ".join(f"{k}={v:g}" for k, v in c.initial.items() if v)
        print(f"    initial (m, deg): {init or 'hover at rest at the origin'}")
        for ch in REF_NAMES:
            steps = c.steps(ch, t, si=False)
            sig = c.references[ch]
            r = c.reference(ch, t, si=False)
            r0, r1 = (float(v) if abs(v) > 1e-9 else 0.0 for v in (r[0], r[-1]))
            kind = getattr(sig, "label", type(sig).__name__.lower())
            text = f"{kind}, {r0:.4g} at 0 s -> {r1:.4g} at {t[-1]:g} s"
            if steps:
                text += "; steps at " + ", ".join(f"{s.time:g} s" for s in steps)
            print(f"    reference {ch}: {text}")
        for e in c.schedule.disturbances:
            end = "held" if e.end is None else f"until {e.end:g} s"
            print(f"    disturbance {e.channel} = {e.value:g} from {e.start:g} s, {end}")
        for pc in c.schedule.param_changes:
            print(f"    parameter {pc.param} {pc.mode} {pc.value:g} at {pc.time:g} s")


def run(args: argparse.Namespace) -> int:
    """List scenarios, or show one; an invalid file raises ConfigError (exit 2 in the CLI)."""
    from ..scenarios import list_scenarios, load_scenario

    if args.scenario is None:
        items = list_scenarios()
        width = max((len(s.name) for s in items), default=0)
        for s in items:
            cases = ", ".join(s.case_names)
            print(f"{s.name:<{width}}  {s.description} [cases: {cases}]")
        return 0
    with budget_limits(args):
        _show(load_scenario(args.scenario))
    return 0
