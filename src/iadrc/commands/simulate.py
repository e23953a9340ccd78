"""``iadrc simulate``: run one case and write its result files."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..params import QuadrotorParams
from ..sim import hover_controller, open_loop_rotor_controller, simulate

DEMOS = {
    "hover": "thrust feed-forward f_t = m g, no feedback: the vehicle stays put",
    "open-loop": "open-loop rotor speeds: hover, then at 1 s rotors 2, 4 sped up 1 % and 1, 3 "
    "slowed to keep the thrust (a pure yaw torque: the vehicle spins up in place)",
}


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` sub-command."""
    p = sub.add_parser(
        "simulate",
        help="run one simulation and write its result files",
        description="Run one case and write result.csv and result.npz. Cases: "
        + "; ".join(f"{k}: {v}" for k, v in DEMOS.items()),
    )
    p.add_argument("case", nargs="?", default="hover", choices=sorted(DEMOS))
    p.add_argument("--duration", type=float, default=5.0, help="run length, s (default 5)")
    p.add_argument("--T", type=float, default=0.01, help="control period, s (default 0.01)")
    p.add_argument("--h", type=float, default=0.001, help="RK4 sub-step, s (default 0.001)")
    p.add_argument("--out", type=Path, default=Path("results/simulate"), help="output folder")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run a demonstration case; exit 0 when the run ended ``ok``, 1 otherwise."""
    plant = QuadrotorParams()
    if args.case == "hover":
        ctrl = hover_controller(plant)
    else:
        w0 = np.full(4, plant.hover_rotor_speed)
        w1 = w0.copy()
        w1[[1, 3]] *= 1.01
        w1[[0, 2]] *= np.sqrt(2.0 - 1.01**2)
        ctrl = open_loop_rotor_controller(w0, w1, 1.0, plant)
    res = simulate(ctrl, duration=args.duration, T=args.T, h=args.h, params=plant,
                   meta={"case": args.case})
    args.out.mkdir(parents=True, exist_ok=True)
    csv_path = res.save_csv(args.out / "result.csv")
    npz_path = res.save_npz(args.out / "result.npz")
    x = res.final_state[0]
    print(f"case {args.case}: status {res.status_name(0)}")
    print(f"final position [m]: x={x[0]:.4f} y={x[1]:.4f} z={x[2]:.4f}; "
          f"attitude [deg]: phi={np.degrees(x[6]):.2f} theta={np.degrees(x[7]):.2f} "
          f"psi={np.degrees(x[8]):.2f}")
    print(f"wrote {csv_path} and {npz_path}")
    return 0 if res.ok.all() else 1
