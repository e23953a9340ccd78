"""``iadrc stability``: Theorems 1-2 and the discrete closed-loop check of a preset.

Exit codes: 0 when every unit is stable, 1 when some unit is not (the report
is still printed), 2 for an invalid preset, plant file or period (message on
stderr).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ConfigError, config_error

if TYPE_CHECKING:  # the analysis stack is imported when the command runs, not for --help
    from ..analysis.lagged import LoopCheck
    from ..analysis.stability import UnitStability

__all__ = ["register", "run", "format_report", "json_report"]

#: Keys every object of the ``--json`` output has (more may follow).
JSON_KEYS = (
    "unit",
    "routh_hurwitz_ok",
    "observer_radius",
    "closed_loop_radius",
    "zeta_min",
    "zeta_max",
    "wn_min",
    "wn_max",
    "stable",
    "gain_margin_db",
    "phase_margin_deg",
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``stability`` sub-command."""
    p = sub.add_parser(
        "stability",
        help="check the IADRC units of a preset: Theorems 1-2 and the discrete closed loop",
        description="For each IADRC unit (z, phi, theta, psi) of a preset: the LESO polynomial "
        "and its Routh-Hurwitz conditions (Theorem 1), the spectral radius of the discrete "
        "observer, the PD polynomial over the gain sector with its natural frequency and "
        "damping ranges (Theorem 2), the spectral radius of the linearised sampled-data "
        "closed loop with the true plant gain, and the gain and phase margins of its loop "
        "transfer at hover (information, not in the verdict). Exit 0 if every unit is stable, "
        "1 if some unit is not, 2 on invalid input.",
    )
    p.add_argument(
        "--preset",
        default="paper",
        metavar="NAME_OR_PATH",
        help="packaged preset name or preset .toml path (default: paper)",
    )
    p.add_argument("--T", type=float, default=0.01, help="control period, s (default 0.01)")
    p.add_argument(
        "--plant",
        type=Path,
        default=None,
        metavar="PATH",
        help="plant parameters TOML (a [plant] table); default Table A",
    )
    p.add_argument("--vehicle", default=None, metavar="NAME",
                   help="vehicle name or .toml path: its true plant gains (instead of --plant) "
                   "and, with --conditions, its motor lag")
    p.add_argument("--conditions", default=None, metavar="NAME",
                   help="conditions name or .toml path (needs --vehicle): also check each "
                   "unit's loop with the motor lag and the sensor delay (docs/design.md); "
                   "then that loop must be stable too")
    p.add_argument("--json", action="store_true", help="print a JSON list, one object per unit")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the report; 0 if all units are stable, 1 if not, 2 on invalid input.

    Parameters
    ----------
    args : argparse.Namespace
        ``preset`` (name or path), ``T`` (s), ``plant`` (path or None), ``json`` (bool).

    Returns
    -------
    int
        The exit code.
    """
    from ..analysis.stability import check_preset
    from ..params import QuadrotorParams

    lagged: list[LoopCheck] | None = None
    world = ""
    try:
        if not (math.isfinite(args.T) and args.T > 0):
            raise config_error("T", args.T, "a positive sampling period in s")
        vehicle_arg = getattr(args, "vehicle", None)
        conditions_arg = getattr(args, "conditions", None)
        if vehicle_arg is not None and args.plant is not None:
            raise config_error("--plant", str(args.plant), "unset with --vehicle (the vehicle "
                               "gives the plant)")
        if conditions_arg is not None and vehicle_arg is None:
            raise config_error("--conditions", conditions_arg, "given with --vehicle (the "
                               "motor lag is the vehicle's)")
        plant = QuadrotorParams.from_toml(args.plant) if args.plant is not None else None
        if vehicle_arg is not None:
            from ..conditions import load_conditions, load_vehicle

            vehicle = load_vehicle(vehicle_arg)
            plant = vehicle.to_params()
        results = check_preset(args.preset, T=args.T, plant=plant)
        if conditions_arg is not None:
            from ..analysis.lagged import check_preset_lagged, unit_world

            conditions = load_conditions(conditions_arg)
            lagged = check_preset_lagged(args.preset, vehicle, conditions, args.T)
            tau, delay = unit_world(vehicle, conditions)
            world = (f"vehicle {vehicle.name} under {conditions.name}: motor lag {tau:g} s, "
                     f"delay {delay} period(s)")
    except (ConfigError, FileNotFoundError, OSError) as exc:
        print(f"iadrc stability: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        rows = json_report(results)
        if lagged is not None:
            for row, chk in zip(rows, lagged, strict=True):
                row["lagged"] = _lagged_dict(chk)
                row["stable"] = bool(row["stable"] and chk.radius < 1.0)
        print(json.dumps(rows, indent=2, allow_nan=False))
    else:
        print(format_report(results, preset=str(args.preset), lagged=lagged, world=world))
    ok = all(r.stable for r in results)
    if lagged is not None:
        ok = ok and all(c.radius < 1.0 for c in lagged)
    return 0 if ok else 1


def _lagged_dict(chk: LoopCheck) -> dict:
    """JSON-safe numbers of a lagged loop check (infinite margins as None)."""
    return {k: (v if math.isfinite(v) else None) for k, v in
            (("closed_loop_radius", chk.radius), ("gain_margin_db", chk.gain_margin_db),
             ("phase_margin_deg", chk.phase_margin_deg), ("crossover", chk.crossover))}


def json_report(results: list[UnitStability]) -> list[dict]:
    """One JSON-safe object per unit (:meth:`UnitStability.to_dict`).

    Parameters
    ----------
    results : list of UnitStability
        As returned by :func:`~iadrc.analysis.stability.check_preset`.
    """
    return [r.to_dict() for r in results]


def _g(v: float, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.{digits}g}"


def _c(z: complex, digits: int = 5) -> str:
    re_, im = z.real, z.imag
    if abs(im) <= 1e-4 * max(abs(re_), 1e-300):
        return _g(re_, digits)
    return f"{_g(re_, digits)}{'+' if im >= 0 else '-'}{_g(abs(im), digits)}j"


def _margins(r: UnitStability) -> str:
    """``gain margin X dB at W rad/s, phase margin Y deg at W rad/s`` (inf: no crossover)."""
    def one(v: float, unit: str, w: float) -> str:
        if math.isinf(v):
            return "inf (no crossover)"
        if math.isnan(v):
            return "not computed"
        return f"{v:.3g} {unit} at {w:.4g} rad/s"

    return (f"gain margin {one(r.gain_margin_db, 'dB', r.gain_margin_omega)}, "
            f"phase margin {one(r.phase_margin_deg, 'deg', r.phase_margin_omega)}")


def _yes(ok: bool) -> str:
    return "yes" if ok else "NO"


def format_report(results: list[UnitStability], preset: str = "",
                  lagged: list[LoopCheck] | None = None, world: str = "") -> str:
    """Readable per-unit report of :func:`~iadrc.analysis.stability.check_preset`.

    Parameters
    ----------
    results : list of UnitStability
        One per unit.
    preset : str
        Preset name or path, for the heading.
    lagged : list of LoopCheck, optional
        Each unit's loop with the motor lag and the delay
        (:func:`iadrc.analysis.lagged.check_preset_lagged`); it must be stable too.
    world : str
        What ``lagged`` was computed for, for the heading.

    Returns
    -------
    str
        The report: polynomials, Routh-Hurwitz conditions, roots, radii,
        omega_n / zeta ranges, the loop margins at hover and the verdict per unit.
    """
    lines: list[str] = []
    if results:
        r0 = results[0]
        lines.append(
            f"IADRC stability of preset {preset!r} at T = {_g(r0.T)} s "
            f"(law {r0.law}, observer {r0.observer})" + (f"; {world}" if world else "")
        )
        lines.append("")
    for r in results:
        b1, b2, b3 = r.observer_beta
        lines.append(
            f"[{r.unit}]  omega_o = {_g(r.omega_o)} rad/s, b0 = {_g(r.b0)}, "
            f"true b = {_g(r.b)}, b/b0 = {_g(r.b / r.b0, 3)}"
        )
        lines.append(
            f"  Theorem 1  s^3 + {_g(b1)} s^2 + {_g(b2)} s + {_g(b3)}: "
            f"beta1, beta2, beta3 > 0: {_yes(b1 > 0 and b2 > 0 and b3 > 0)}; "
            f"beta1 beta2 = {_g(b1 * b2)} > beta3: {_yes(b1 * b2 > b3)}  "
            f"-> Routh-Hurwitz {'OK' if r.routh_hurwitz_ok else 'FAILS'}"
        )
        lines.append("             roots [rad/s]: " + ", ".join(_c(z) for z in r.observer_roots))
        if r.observer == "euler":
            expect = f"|1 - omega_o T| = {_g(abs(1.0 - r.omega_o * r.T))}"
        else:
            expect = f"exp(-omega_o T) = {_g(math.exp(-r.omega_o * r.T))}"
        lines.append(
            f"             discrete observer ({r.observer}) radius at T: "
            f"{_g(r.observer_radius)} ({expect})"
        )
        (g1a, g1b), (g2a, g2b) = r.g1_range, r.g2_range
        lines.append(
            f"  Theorem 2  s^2 + g2 s + g1, g1 in [{_g(g1a)}, {_g(g1b)}], "
            f"g2 in [{_g(g2a)}, {_g(g2b)}]: Hurwitz over the sector: "
            f"{_yes(r.controller_hurwitz_ok)}"
        )
        lines.append(
            f"             small signal s^2 + {_g(r.kd)} s + {_g(r.kp)}: omega_n = {_g(r.wn, 3)} "
            f"rad/s, zeta = {_g(r.zeta, 2)}; roots "
            + ", ".join(_c(z, 4) for z in r.controller_roots)
        )
        lines.append(
            f"             over the sector: omega_n in [{_g(r.wn_min, 3)}, {_g(r.wn_max, 3)}] "
            f"rad/s, zeta in [{_g(r.zeta_min, 2)}, {_g(r.zeta_max, 2)}]"
        )
        lines.append(
            f"  Closed loop (ZOH plant b, LESO b0, small-signal PD, r = 0): spectral radius "
            f"{r.closed_loop_radius:.6f}"
            + (
                f"  (frozen sector corners: max {r.closed_loop_radius_sector:.6f})"
                if math.isfinite(r.closed_loop_radius_sector)
                else ""
            )
        )
        lines.append(
            "             poles |z|: "
            + ", ".join(f"{abs(z):.6f}" for z in sorted(r.closed_loop_poles, key=abs, reverse=True))
        )
        lines.append("             loop at hover: " + _margins(r))
        stable = r.stable
        if lagged is not None:
            c = lagged[results.index(r)]
            lines.append(f"  With the motor lag and the delay: spectral radius {c.radius:.6f}, "
                         f"gain margin {_g(c.gain_margin_db, 3)} dB, phase margin "
                         f"{_g(c.phase_margin_deg, 3)} deg at {_g(c.crossover)} rad/s "
                         f"(design rule 30 deg / 6 dB: "
                         f"{'met' if c.meets(30.0, 6.0) else 'NOT met'})")
            stable = stable and c.radius < 1.0
        lines.append(f"  verdict: {'STABLE' if stable else 'NOT STABLE'}")
        lines.append("")
    if any(r.gain_margin_db < 0.0 for r in results):
        lines.append(
            "A negative gain margin: the phase crosses -180 deg where |L| > 1 (the loop is "
            "conditionally stable, its triple pole at z = 1 starts it at -270 deg); lowering "
            "the loop gain by that many dB destabilises it."
        )
        lines.append("")
    bad = [not r.stable for r in results]
    if lagged is not None:
        bad = [b or c.radius >= 1.0 for b, c in zip(bad, lagged, strict=True)]
    n_bad = sum(bad)
    lines.append(
        "all units stable" if n_bad == 0 else f"{n_bad} of {len(results)} units NOT stable"
    )
    return "\n".join(lines)
