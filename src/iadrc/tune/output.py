"""Files written by the tuner: the preset (with provenance), a JSON report, the Pareto front.

The preset file has exactly the schema of ``paper.toml`` (it loads with
:func:`iadrc.presets.load_preset` wherever a preset is accepted). The preset
schema has no table for provenance, so the provenance is stored as a TOML
document inside a comment block at the top of the file::

    # --- provenance (TOML) ---
    # [provenance.iadrc]
    # controller = "iadrc"
    # seed = 1
    # ...
    # --- end provenance ---

:func:`read_provenance` parses it back (one table per tuned controller kind:
tuning another kind starting from a tuned preset keeps the earlier tables).
"""

from __future__ import annotations

import csv
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import tomli_w

from ..io import atomic_path, atomic_write
from ..presets import Preset

__all__ = ["BEGIN", "END", "read_provenance", "write_preset", "write_report", "write_front"]

BEGIN = "# --- provenance (TOML) ---"
END = "# --- end provenance ---"


def _clean(v: Any) -> Any:
    """Drop None values (TOML has no null) recursively."""
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items() if x is not None}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v if x is not None]
    return v


def _key(k: str) -> str:
    bare = k.replace("_", "").replace("-", "").isalnum() and k.isascii()
    return k if bare else json.dumps(k)


def _inline(v: Any) -> str:
    """One TOML value on one line (inline tables and arrays)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(str(k))} = {_inline(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    return json.dumps(str(v))


def _depth(v: Any) -> int:
    return 1 + max((_depth(x) for x in v.values()), default=0) if isinstance(v, dict) else 0


def _table(path: str, table: dict[str, Any], lines: list[str]) -> None:
    """Append ``[path]`` with one line per key to ``lines``.

    Scalars, arrays and flat tables go inline; tables of tables become sub-tables.
    """
    lines.append(f"[{path}]")
    subs = []
    for k, v in table.items():
        if isinstance(v, dict) and _depth(v) >= 2:
            subs.append((k, v))
        else:
            lines.append(f"{_key(str(k))} = {_inline(v)}")
    for k, v in subs:
        _table(f"{path}.{_key(str(k))}", v, lines)


def _provenance_toml(prov: dict[str, dict[str, Any]]) -> list[str]:
    """``[provenance.<kind>]`` tables, one line per key (see :func:`_table`)."""
    lines: list[str] = []
    for kind, table in prov.items():
        _table(f"provenance.{_key(kind)}", table, lines)
    return lines


def read_provenance(path: str | Path) -> dict[str, dict[str, Any]]:
    """Provenance tables of a preset written by the tuner: ``{kind: {...}}``.

    Returns ``{}`` for a file without a provenance block (e.g. ``paper.toml``).
    """
    p = Path(path)
    if not p.is_file():
        return {}
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return {}
    try:
        i0 = lines.index(BEGIN)
        i1 = lines.index(END, i0)
    except ValueError:
        return {}
    body = "\n".join(line[2:] if line.startswith("# ") else line.lstrip("#")
                     for line in lines[i0 + 1:i1])
    try:
        return dict(tomllib.loads(body).get("provenance", {}))
    except tomllib.TOMLDecodeError:
        return {}


def write_preset(path: str | Path, preset: Preset, kind: str | None,
                 provenance: dict[str, Any] | None, start: Preset | None = None,
                 header: list[str] | None = None) -> Path:
    """Write a tuned preset with its provenance block, atomically.

    Parameters
    ----------
    path : str or Path
        Output ``.toml``.
    preset : Preset
        The tuned preset.
    kind : str or None
        Controller kind just tuned (its provenance table is replaced); None
        to only carry the tables of ``start`` over.
    provenance : dict or None
        That kind's provenance.
    start : Preset, optional
        The starting preset; provenance tables of other kinds in its file are kept.
    header : list of str, optional
        Comment lines (without ``#``) written first, instead of the default header.

    Returns
    -------
    Path
    """
    path = Path(path)
    prov: dict[str, Any] = {}
    if start is not None and start.source:
        prov.update(read_provenance(start.source))
    if kind is not None and provenance is not None:
        prov[kind] = _clean(provenance)
    block = _provenance_toml(prov)
    if header is None:
        version = (provenance or {}).get("iadrc_version", "")
        header = [
            f"Preset {preset.name!r} written by `iadrc tune` (iadrc {version}).",
            "Same schema as paper.toml; load it with iadrc.presets.load_preset(path).",
            preset.description,
        ]
    head = [
        *[("# " + line).rstrip() for line in header],
        "#",
        BEGIN,
        *["# " + line for line in block],
        END,
        "",
    ]
    text = "\n".join(head) + tomli_w.dumps(preset.to_dict())
    with atomic_write(path) as fh:
        fh.write(text)
    return path


def _json_safe(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_json_safe(x) for x in v]
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, Path):
        return str(v)
    return v


def write_report(path: str | Path, res: Any) -> Path:
    """JSON report of a run: provenance, per-generation history, penalised candidates."""
    path = Path(path)
    data = {
        "provenance": res.provenance,
        "values": res.values,
        "stability": res.stability,
        "history": res.history,
        "penalties": [{"generation": g, "index": i, "reason": r} for g, i, r in res.penalties],
        "front": res.front,
        "campaign": getattr(res, "campaign", None),
    }
    with atomic_write(path) as fh:
        json.dump(_json_safe(data), fh, indent=1)
        fh.write("\n")
    return path


def write_front(out: str | Path, res: Any, names: tuple[str, ...]) -> list[Path]:
    """Pareto front as ``<stem>.pareto.csv`` and a plot ``<stem>.pareto.png`` (matplotlib Agg).

    Parameters
    ----------
    out : str or Path
        The output preset path (the files go beside it).
    res : TuneResult
        A Pareto-mode result (``front``, ``start_point``, ``best_opi``).
    names : tuple of str
        Layout names of the tuned parameters (CSV columns).
    """
    out = Path(out)
    csv_path = out.with_name(out.stem + ".pareto.csv")
    png_path = out.with_name(out.stem + ".pareto.png")
    front = res.front or []
    with atomic_write(csv_path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["itae", "usqr", "opi", *names])
        for r in front:
            w.writerow([repr(r["itae"]), repr(r["usqr"]), repr(r["opi"]),
                        *(repr(r["values"][n]) for n in names)])

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    if front:
        ax.plot([r["itae"] for r in front], [r["usqr"] for r in front], "o-", ms=4,
                label="Pareto front (NSGA-II)")
        best = min(front, key=lambda r: r["opi"])
        ax.plot(best["itae"], best["usqr"], "*", ms=14, label=f"least OPI ({best['opi']:.3g})")
    if res.start_point is not None and all(math.isfinite(v) for v in res.start_point):
        ax.plot(*res.start_point, "s", ms=8, label="starting preset")
    ax.set_xlabel("ITAE (normalised, unit-weighted)")
    ax.set_ylabel("USQR (normalised, unit-weighted)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    ax.set_title(f"{res.config.controller}: ITAE vs USQR on {res.provenance.get('scenario', '')}")
    fig.tight_layout()
    with atomic_path(png_path) as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    return [csv_path, png_path]
