"""``iadrc conditions``: list the packaged conditions, or validate and show one."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ..vocab import STATE_NAMES

if TYPE_CHECKING:  # the simulator stack is imported when the command runs, not for --help
    from ..conditions import Conditions


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``conditions`` sub-command."""
    p = sub.add_parser(
        "conditions",
        help="list the conditions (or validate and show one)",
        description="Without an argument, list the packaged conditions (the worlds a vehicle "
        "flies in: ideal, the paper's; realistic) with a one-line description. With a name or "
        "a path to a .toml conditions file, validate it and show its actuator model, sensors "
        "per channel, wind, faults and ground (exit 2 and the offending key path if the file "
        "is invalid).",
    )
    p.add_argument("conditions", nargs="?", default=None, help="conditions name or .toml path")
    p.set_defaults(func=run)


def _show(c: Conditions) -> None:
    ideal = " -- the ideal world" if c.is_ideal else ""
    print(f"conditions {c.name} ({c.path or 'in memory'}){ideal}")
    print(f"  {c.description}")
    print(f"  seed {c.seed}; actuators: {c.actuators.model}")
    s = c.sensors
    print(f"  sensors: delay {s.delay} period(s); noise per sample, walk per sqrt(s), "
          "in the channel's unit (m, m/s, rad, rad/s)")
    for i, ch in enumerate(STATE_NAMES):
        vals = [s.noise_std[i], s.bias[i], s.walk_std[i], s.quant[i]]
        if any(vals):
            print(f"    {ch:>5}: noise {vals[0]:.3g}, bias {vals[1]:.3g}, walk {vals[2]:.3g}, "
                  f"quantum {vals[3]:.3g}")
    w = c.wind
    print(f"  wind: steady {list(w.steady)} m/s (NED), {len(w.gusts)} gust(s), "
          + ("no turbulence" if w.dryden is None else
             f"Dryden w20 = {w.dryden.w20:g} m/s at {w.dryden.altitude:g} m"))
    for i, f in enumerate(c.faults):
        print(f"  fault[{i}]: {f.to_dict()}")
    g = c.ground
    print("  ground: " + (f"at altitude {g.altitude:g} m, impact above {g.max_impact_speed:g} m/s"
                          if g.enabled else "none"))


def run(args: argparse.Namespace) -> int:
    """List the conditions, or show one; an invalid file raises ConfigError (exit 2)."""
    from ..conditions import list_conditions, load_conditions

    if args.conditions is None:
        items = list_conditions()
        width = max((len(c.name) for c in items), default=0)
        for c in items:
            print(f"{c.name:<{width}}  {c.description}")
        return 0
    _show(load_conditions(args.conditions))
    return 0
