"""``iadrc vehicles``: list the packaged vehicles, or validate and show one and what follows."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the simulator stack is imported when the command runs, not for --help
    from ..conditions import Vehicle


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``vehicles`` sub-command."""
    p = sub.add_parser(
        "vehicles",
        help="list the vehicles (or validate and show one)",
        description="Without an argument, list the packaged vehicles (airframes) with a "
        "one-line description. With a name or a path to a .toml vehicle file, validate it and "
        "show its parameters and what follows from them: hover thrust and rotor speed, "
        "thrust-to-weight, the largest torques and angular accelerations (exit 2 and the "
        "offending key path if the file is invalid).",
    )
    p.add_argument("vehicle", nargs="?", default=None, help="vehicle name or .toml path")
    p.set_defaults(func=run)


def _show(v: Vehicle) -> None:
    print(f"vehicle {v.name} ({v.path or 'in memory'})")
    print(f"  {v.description}")
    if v.source:
        print(f"  source: {v.source}")
    print(f"  frame {v.frame}; m = {v.m:g} kg, Ix = {v.Ix:g}, Iy = {v.Iy:g}, Iz = {v.Iz:g} kg m^2, "
          f"g = {v.g:g} m/s^2")
    print(f"  rotors: b = {v.b:g} N s^2, d = {v.d:g} N m s^2, l = {v.l:g} m, "
          f"omega in [{v.omega_min:g}, {v.omega_max:g}] rad/s")
    print(f"  motors: tau_up = {v.tau_up:g} s, tau_down = {v.tau_down:g} s, "
          f"noise {v.motor_noise_std:g} rad/s")
    print(f"  drag: c_lin = {list(v.c_lin)} N s/m, c_quad = {list(v.c_quad)} N s^2/m^2")
    for name, (value, unit) in v.derived().items():
        print(f"  {name}: {value:.4g}{' ' + unit if unit else ''}")


def run(args: argparse.Namespace) -> int:
    """List the vehicles, or show one; an invalid file raises ConfigError (exit 2 in the CLI)."""
    from ..conditions import list_vehicles, load_vehicle

    if args.vehicle is None:
        items = list_vehicles()
        width = max((len(v.name) for v in items), default=0)
        for v in items:
            print(f"{v.name:<{width}}  {v.description} "
                  f"[thrust-to-weight {v.thrust_to_weight:.2f}, tau {v.tau_up * 1e3:g} ms]")
        return 0
    _show(load_vehicle(args.vehicle))
    return 0
