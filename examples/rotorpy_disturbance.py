"""Fly the paper's disturbance case (section 6.2) in RotorPy with the project's IADRC.

By default the ``disturbance-roll-pitch`` scenario, the part of the paper's case the
rotors can hold: attitude held at 10 deg on roll, pitch and yaw at 1 m altitude,
0.5 N m torque steps on roll (10 s) and pitch (25 s). ``--scenario disturbance``
is the paper's whole case, with a third step on yaw (35 s).
RotorPy flies the paper's vehicle (``to_rotorpy_params("paper")``, rotor limits
included) with :class:`iadrc.interop.rotorpy.IADRCController` at T = 10 ms; the
torques enter as the wind of eq. (2) through
:class:`iadrc.interop.rotorpy.IadrcMultirotor`. The figure sets it against
:func:`iadrc.sim.simulate` in the project's ideal world (no rotor limits). The
two agree (to about 1e-10) until the yaw torque at 35 s: holding it at hover
thrust needs a negative rotor speed squared (docs/readings.md#realistic-world),
which the ideal world applies and RotorPy's rotors clip, so yaw is lost there
(the largest attitude error printed is then in the thousands of degrees: the
vehicle tumbles). ``--motors rotorpy`` uses RotorPy's own first-order motors
(the vehicle's 20 ms) instead of ideal ones.

Run::

    python examples/rotorpy_disturbance.py --out results/rotorpy     # about 15 s

Needs the ``rotorpy`` extra (``pip install 'iadrc[rotorpy]'``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from iadrc.conditions import load_vehicle  # noqa: E402
from iadrc.control import build_controller  # noqa: E402
from iadrc.events import Schedule  # noqa: E402
from iadrc.interop import rotorpy as ir  # noqa: E402
from iadrc.scenarios import load_scenario  # noqa: E402
from iadrc.sim import simulate  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    """Fly the case in RotorPy and in iadrc, write the figure; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/rotorpy"), help="output directory")
    ap.add_argument("--preset", default="tuned", help="controller preset (default tuned)")
    ap.add_argument("--scenario", default="disturbance-roll-pitch",
                    help="scenario (default disturbance-roll-pitch: the rotors hold it; "
                    "disturbance adds the yaw torque they cannot)")
    ap.add_argument("--duration", type=float, default=None, help="s (default the scenario's)")
    ap.add_argument("--motors", choices=("ideal", "rotorpy"), default="ideal",
                    help="ideal motors, or RotorPy's first-order motor lag")
    args = ap.parse_args(argv)

    sc = load_scenario(args.scenario)
    case = sc.cases[0]
    T, duration = sc.T, args.duration or sc.duration
    t = np.arange(round(duration / T) + 1) * T
    refs = case.references_array(t)
    sched = Schedule(tuple(e for e in case.schedule.disturbances if e.start <= duration),
                     tuple(c for c in case.schedule.param_changes if c.time <= duration))
    x0 = case.initial_state()
    vehicle = load_vehicle("paper")
    qp = ir.to_rotorpy_params(vehicle)

    # RotorPy: its vehicle and integrator, the project's controller, RotorPy's loop
    # without its 20 m/s stop (ir.fly: the 10 deg tilt held for 50 s without a
    # position loop drifts off at about g tan(10 deg) = 1.7 m/s^2, as in the paper)
    hover = np.full(4, vehicle.hover_rotor_speed)
    quad = ir.IadrcMultirotor(qp, disturbance=sched,
                              instant_motors=args.motors == "ideal",
                              initial_state=ir.state_to_rotorpy(x0, rotor_speeds=hover))
    ctl = ir.IADRCController(qp, preset=args.preset, T=T,
                             reference=lambda s: refs[min(round(s / T), len(t) - 1)])
    t0 = time.perf_counter()
    res = ir.fly(quad, ctl, duration)
    wall = time.perf_counter() - t0
    got = ir.state_from_rotorpy(res["state"], ir.frame_of(qp))[: len(t)]
    got[:, 8] = np.unwrap(got[:, 8])

    # the project's simulator, ideal world
    want = simulate(build_controller("iadrc", args.preset, T, vehicle=vehicle),
                    duration=duration, T=T, h=sc.h, x0=x0, schedule=sched,
                    references=refs, vehicle=vehicle, conditions="ideal").states[0]

    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for ax, (i, name) in zip(axes, ((6, "phi"), (7, "theta"), (8, "psi"), (2, "altitude")),
                             strict=True):
        sign, unit = ((-1.0, "m") if i == 2 else (180 / np.pi, "deg"))
        ax.plot(t, sign * want[:, i], label="iadrc.sim.simulate (ideal world)", lw=2.5, alpha=0.5)
        ax.plot(t, sign * got[:, i], "--", label=f"RotorPy ({args.motors} motors)", lw=1.2)
        ax.plot(t, (refs[:, 2] if i == 2 else np.degrees(refs[:, i - 3])), ":k", lw=0.8,
                label="reference")
        ax.set_ylabel(f"{name} ({unit})")
        ax.set_ylim((0.0, 2.0) if i == 2 else (-20.0, 40.0))   # a lost vehicle leaves the axes
        for e in sched.disturbances:
            ax.axvline(e.start, color="grey", lw=0.6)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{sc.name}: IADRC ({args.preset}) in RotorPy and in iadrc")
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    png = args.out / f"rotorpy_{sc.name}.png"
    fig.savefig(png, dpi=120)

    first = [e.start for e in sched.disturbances if e.channel == "tau_wz"]
    upto = t < (first[0] if first else np.inf)
    diff = np.abs(got[upto] - want[upto]).max()
    print(f"RotorPy: {duration:g} s in {wall:.1f} s wall, "
          f"{ctl.n_saturated} control steps with a rotor at its limit")
    print(f"max |RotorPy - iadrc| over the states before the yaw torque: {diff:.3g}")
    err = np.degrees(np.abs(got[:, 6:9] - refs[:, 3:6]).max(axis=1))
    print(f"RotorPy: largest attitude error {np.nanmax(err):.3g} deg, at the end {err[-1]:.3g} deg")
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
