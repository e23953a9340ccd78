"""``iadrc design``: a first preset for a vehicle from its model alone (no GA), in seconds.

Exit codes: 0 when the preset is written, 2 for bad input (an unknown vehicle,
conditions or kind, a period out of range, an output path that cannot be
written, or a vehicle no loop of the rules can fly).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import __version__
from ..errors import config_error
from ..kinds import kinds_for, parse_kinds
from ._common import positive_float

if TYPE_CHECKING:  # the analysis stack is imported when the command runs, not for --help
    from ..design import Design

__all__ = ["register", "run", "design_text", "report_lines"]

#: Kinds ``--controller`` takes (the design forms of :mod:`iadrc.design`).
_KINDS = kinds_for("design")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``design`` sub-command."""
    p = sub.add_parser(
        "design",
        help="design a preset for a vehicle from its model (bandwidth rules, no GA)",
        description="Design the IADRC, LPID and NLPID of every unit and the x-y loop for one "
        "vehicle under one set of conditions, from the vehicle's model alone: each unit's "
        "bandwidth is the largest whose loop with the motor lag, the sensor delay and the "
        "control period is stable with a phase margin of at least 30 deg and a gain margin "
        "of at least 6 dB, and turns the sensor noise into at most 10 %% of the rotors' "
        "headroom (docs/design.md). Prints each unit's bandwidths, margins and the rule that "
        "limits it, and writes the preset (absolute gains for that vehicle, [meta] vehicle "
        "set) to --out. 'iadrc tune --preset P.toml --vehicle V' refines it. Exit 0 when "
        "written, 2 on invalid input.",
    )
    p.add_argument("--vehicle", default="paper", metavar="NAME",
                   help="vehicle name or .toml path (default paper; packaged: crazyflie, "
                   "hummingbird, paper, x500)")
    p.add_argument("--conditions", default="realistic", metavar="NAME",
                   help="conditions name or .toml path: the motor lag ([actuators] model = "
                   "\"motor\"), the sensor delay and noise (default realistic)")
    p.add_argument("--controller", default=",".join(_KINDS), metavar="KINDS",
                   help=f"comma-separated kinds among {', '.join(_KINDS)} (default all)")
    p.add_argument("--T", type=positive_float, default=None,
                   help="control period, s (default: the vehicle's [control] period, the rate "
                   "its firmware runs its attitude control at, e.g. 0.002 for the crazyflie; "
                   "0.01 for a vehicle that declares none)")
    p.add_argument("--name", default=None, help="name of the preset (default designed-VEHICLE)")
    p.add_argument("--out", type=Path, default=None, metavar="P.toml",
                   help="the preset file to write (default results/design/designed-VEHICLE.toml)")
    p.add_argument("--json", action="store_true",
                   help="print the per-unit design as JSON instead of the table")
    p.set_defaults(func=run)


def _kinds(text: str) -> tuple[str, ...]:
    return parse_kinds(text, "design")


def _num(v: float, fmt: str = ".3g") -> str:
    return "inf" if math.isinf(v) else "nan" if math.isnan(v) else format(v, fmt)


def report_lines(d: Design) -> list[str]:
    """The per-unit table: bandwidths, the lagged loop's margins, noise, the limiting rule."""
    lines = [f"{'kind':<6} {'unit':<6} {'omega_c':>8} {'omega_o':>8} {'GM dB':>7} {'PM deg':>7} "
             f"{'crossover':>9} {'noise/headroom':>14}  limit"]
    for u in d.units:
        share = u.noise_rms / u.headroom if u.headroom > 0 else math.inf
        lines.append(f"{u.kind:<6} {u.unit:<6} {u.omega_c:>8.3g} {_num(u.omega_o):>8} "
                     f"{_num(u.check.gain_margin_db, '.1f'):>7} "
                     f"{_num(u.check.phase_margin_deg, '.1f'):>7} "
                     f"{_num(u.check.crossover):>9} {share:>14.2%}  {u.limit}")
    lines.append(f"x-y loop: adrc at omega_c = {d.position_omega_c:.3g} rad/s, tilt limit "
                 f"{d.tilt_max_deg:.3g} deg")
    return lines


def design_text(d: Design, vehicle: str, conditions: str) -> str:
    """The preset file: a comment header (how it was made, the rules, the table), then TOML.

    Names from the user's files enter the comments JSON-quoted on one line, so no
    newline or quote in them can end a comment; no path is recorded.
    """
    import tomli_w

    r = d.rules
    head = [
        "# DESIGNED BY `iadrc design` FROM THE VEHICLE'S MODEL ALONE (no GA; docs/design.md).",
        f"# iadrc {__version__}; vehicle {json.dumps(vehicle)}, conditions "
        f"{json.dumps(conditions)}, T = {d.T:g} s; motor lag {d.tau:g} s, delay {d.delay} "
        "period(s).",
        f"# Rules: largest bandwidth whose loop (lag, delay, period) is stable with phase margin "
        f">= {r.phase_margin_deg:g} deg,",
        f"# gain margin >= {r.gain_margin_db:g} dB, and sensor noise in the effort <= "
        f"{100 * r.noise_fraction:g} % of the rotors' headroom about hover.",
        "# Forms: IADRC omega_o = 4 omega_c, k11 = omega_c^2, k21 = 2 omega_c, b0 the true "
        "input gain;",
        "# PIDs: three poles at -omega_c. Refine with `iadrc tune --preset THIS --vehicle V`.",
        "#",
    ]
    head += ["# " + line for line in report_lines(d)]
    return "\n".join(head) + "\n\n" + tomli_w.dumps(d.preset.to_dict())


def _jsonable(d: Design) -> list[dict[str, Any]]:
    out = []
    for u in d.units:
        row = u.to_dict()
        out.append({k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                    for k, v in row.items() if k != "check"}
                   | {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                      for k, v in row["check"].items()})
    return out


def run(args: argparse.Namespace) -> int:
    """Design, print the table (or JSON) and write the preset; 0, or ConfigError (exit 2)."""
    from ..conditions import load_conditions, load_vehicle
    from ..design import design_what_can_be
    from ..io import atomic_write
    from ..outdir import hold_output_file, safe_name

    kinds = _kinds(args.controller)
    vehicle = load_vehicle(args.vehicle)
    conditions = load_conditions(args.conditions)
    out = (Path("results/design") / f"designed-{safe_name(vehicle.name)}.toml" if args.out is None
           else args.out)
    if out.suffix != ".toml":
        raise config_error("--out", str(out), "a preset file path ending in .toml")
    held = hold_output_file(out, "--out")
    d, undesigned = design_what_can_be(vehicle, conditions, vehicle.period(args.T),
                                       kinds, args.name)
    text = design_text(d, vehicle.name, conditions.name)
    with atomic_write(held.path) as fh:
        fh.write(text)
    if args.json:
        print(json.dumps(_jsonable(d), indent=1))
    else:
        print(f"designed {d.preset.name} for vehicle {vehicle.name} under {conditions.name} "
              f"(T = {d.T:g} s, motor lag {d.tau:g} s, delay {d.delay})")
        for line in report_lines(d):
            print("  " + line)
        for k, why in undesigned.items():
            print(f"{k}: no design by the rules, left out of the preset ({why})")
        print(f"wrote {held.path}")
    return 0
