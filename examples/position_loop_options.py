"""The x-y loop's options on the helix and the figure-eight.

Its figures are in docs/guide/scenarios.md, "Flying a path".

Runs the packaged ``trajectory`` (climbing helix in a steady wind) and
``figure-eight`` scenarios with IADRC, LPID and NLPID on a preset as shipped
and with the position loop's options switched on step by step (feedforward;
then tilt compensation and an x-y integral k31 = 0.5; then the IADRC ITDs'
reference-rate feedforward and the yaw error on the circle; then that
feedforward for the derived attitude references too; then the
differential-flatness feedforward; then the ADRC x-y in place of the NLPIDs,
without and with flatness), and prints each run's status, x-y RMS error and
LPID-normalised OPI. ``tuned`` with both of :data:`ADRC_STEPS` is the
``tuned-path`` preset; ``robust-path`` is ``robust`` with every step of
:data:`STEPS` and stiffer x-y gains (its header).

Run::

    python examples/position_loop_options.py                     # ideal world, tuned
    python examples/position_loop_options.py --preset robust --conditions realistic
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from iadrc.control import preset_with
from iadrc.presets import Preset, as_preset
from iadrc.study import metric_rows, run_study

STEPS: tuple[tuple[str, dict[str, object]], ...] = (
    ("feedforward", {"position.feedforward": True}),
    ("+ tilt comp. + integral", {"position.tilt_compensation": True,
                                 "x.k31": 0.5, "y.k31": 0.5}),
    ("+ ITD feedforward, yaw on the circle", {"options.itd_feedforward": "reference",
                                              "options.yaw_error": "shortest"}),
    ("+ ITD feedforward of phi_d, theta_d", {"options.itd_feedforward": "all"}),
    ("+ flatness", {"position.flatness": True}),
)
#: The ADRC x-y of the ``tuned-path`` and ``robust-path`` presets (closed loop
#: s^2 + 3 s + 2.25: a double pole at -1.5 rad/s; the ESO's three at -6 rad/s).
ADRC_AXIS = {"omega_o": 6.0, "b0": 1.0, "kp": 2.25, "kd": 3.0, "u_min": -3.0, "u_max": 3.0}
#: With the ADRC x-y instead of the NLPIDs (the options of the third step), then flatness.
ADRC_STEPS: tuple[tuple[str, dict[str, object]], ...] = (
    ("ADRC x-y, ITD feedforward", {"position.controller": "adrc",
                                   "position.x": dict(ADRC_AXIS),
                                   "position.y": dict(ADRC_AXIS),
                                   "options.itd_feedforward": "reference",
                                   "position.flatness": False}),
    ("ADRC x-y, ITD feedforward, flatness", {"position.flatness": True}),    # tuned-path
)


def variants(base: str) -> list[Preset]:
    """The preset as shipped and with the options of :data:`STEPS` added one by one.

    Then the ADRC x-y of :data:`ADRC_STEPS` (the same options, the integral left out).
    """
    out = [as_preset(base)]
    values: dict[str, object] = {}
    for label, more in STEPS:
        values.update(more)
        # the position keys and options do not depend on the kind the short names use
        out.append(preset_with(base, "lpid", values, name=f"{base} {label}"))
    values = {k: v for k, v in values.items() if not k.startswith(("x.", "y."))}
    for label, more in ADRC_STEPS:
        values.update(more)
        out.append(preset_with(base, "lpid", values, name=f"{base} {label}"))
    return out


def main() -> None:
    """Run the study and print one line per run."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="tuned")
    ap.add_argument("--conditions", default="ideal")
    args = ap.parse_args()
    st = run_study(["trajectory", "figure-eight"], variants(args.preset),
                   conditions=[args.conditions])
    opi = {(r["preset"], r["scenario"], r["controller"]): (r["opi"], r["status"])
           for r in metric_rows(st)}
    for (p, s, k), res in st.results.items():
        n = res.n_valid[0]
        e = res.refs[0, :n, :2] - res.states[0, :n, :2]
        o, status = opi[(p, s, k)]
        rms = math.sqrt(np.mean((e**2).sum(1)))
        print(f"{s:13s} {p:52s} {k:6s} {status:8s} rms_xy = {rms:.3f} m"
              f"  OPI = {'-' if o is None else f'{o:.3g}'}")


if __name__ == "__main__":
    main()
