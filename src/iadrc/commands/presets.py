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
        "and print it in the preset schema (exit 2 and the offending key if invalid).",
    )
    p.add_argument("preset", nargs="?", default=None, help="preset name or .toml path to show")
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
    return 0
