"""``iadrc presets``: list the packaged controller presets, or validate and show one."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``presets`` sub-command."""
    p = sub.add_parser(
        "presets",
        help="list controller presets (or validate and print one)",
        description="Without an argument, list the packaged controller presets with a "
        "one-line description. With a preset name or a path to a .toml file, validate it "
        "and print it in the preset schema (exit 2 and the offending key if invalid). With "
        "--vehicle, also compare each IADRC unit's b0 with that vehicle's true input gain "
        "(docs/readings.md#control-signal-units): eq. (12) asks b0 within +-50 % of it.",
    )
    p.add_argument("preset", nargs="?", default=None, help="preset name or .toml path to show")
    p.add_argument("--vehicle", default=None, metavar="NAME",
                   help="vehicle name or .toml path to check the preset's b0 against")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """List presets, or print one; invalid presets raise ConfigError (exit 2 in the CLI)."""
    import tomli_w

    from ..presets import list_presets, load_preset

    if args.preset is None:
        items = list_presets()
        width = max((len(n) for n, _ in items), default=0)
        for name, desc in items:
            print(f"{name:<{width}}  {desc}")
        return 0
    pre = load_preset(args.preset)
    kinds = [k for k in ("iadrc", "lpid", "nlpid") if getattr(pre, k) is not None]
    print(f"# preset {pre.name} ({pre.source}); kinds: {', '.join(kinds)}; "
          f"position loop: {'yes' if pre.position is not None else 'no'}")
    print(tomli_w.dumps(pre.to_dict()), end="")
    if args.vehicle is not None:
        print(b0_report(pre, args.vehicle))
    return 0


#: The band eq. (12) asks of b0 / b (Han 2009: b0 within +-50 % of the true gain b).
B0_BAND = (0.5, 2.0)


def b0_report(preset, vehicle) -> str:
    """Comment lines comparing the preset's IADRC b0 with the vehicle's true input gains.

    Parameters
    ----------
    preset : Preset
    vehicle : str, Path or Vehicle
        The vehicle (name, file or object).

    Returns
    -------
    str
        TOML comment lines: per unit b0, the true gain b
        (:func:`iadrc.analysis.stability.plant_gain` of the vehicle's parameters),
        b0 / b and whether it is outside :data:`B0_BAND`.
    """
    from ..analysis.stability import plant_gain
    from ..conditions import load_vehicle
    from ..vocab import UNIT_CHANNELS

    v = load_vehicle(vehicle)
    lines = [f"# vehicle {v.name} (the preset's gains were made for {preset.vehicle})"]
    if preset.iadrc is None:
        return "\n".join(lines + ["# no [iadrc] section: no b0 to compare"])
    params = v.to_params()
    lines.append("# IADRC b0 against the vehicle's true input gain b (eq. 12 asks b0/b in "
                 f"{B0_BAND[0]:g}-{B0_BAND[1]:g})")
    lines.append(f"#   {'unit':<6} {'b0':>11} {'b':>11} {'b0/b':>8}")
    outside = 0
    for unit in UNIT_CHANNELS:
        b0 = preset.iadrc[unit].b0
        b = plant_gain(unit, params)
        ratio = b0 / b
        bad = not B0_BAND[0] <= ratio <= B0_BAND[1]
        outside += bad
        lines.append(f"#   {unit:<6} {b0:>11.4g} {b:>11.4g} {ratio:>8.4g}"
                     + ("  outside" if bad else ""))
    n = len(UNIT_CHANNELS)
    lines.append(f"# {outside} of {n} units outside the band" + (
        ": design or tune the preset for this vehicle (iadrc tune --vehicle ...)"
        if outside else ""))
    return "\n".join(lines)
