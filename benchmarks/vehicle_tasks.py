"""The tasks of docs/design.md on every shipped vehicle: figures, not a test.

For each vehicle its packaged ``designed-VEHICLE`` preset (``iadrc design``) flies,
under the ``realistic`` conditions at T = 10 ms, with the IADRC, ``se3`` and the
LPID:

* a 10 deg roll step and a 1 m altitude step (8 s, the step at 1 s): overshoot, time to 90 %;
* a 1 m north + 1 m up position step: the largest distance from the target from 3 s after;
* hover at 2 m in the conditions' Dryden turbulence (12 s): RMS position error after 4 s;
* the packaged ``trajectory`` helix in steady wind: RMS position error after 10 s;
* rotor 1 losing 30 % of its thrust at 2 s, at hover: the peak horizontal excursion;
* the study's ``disturbance-roll-pitch`` case (the paper's 0.5 N m torque steps, absolute:
  beyond the small vehicles' authority): the peak roll error.

Run ``python benchmarks/vehicle_tasks.py [VEHICLE ...]``; prints a table, and a JSON
object as the last line (NaN where a run stopped; its status is in the table).
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

from iadrc.conditions import load_vehicle
from iadrc.study.run import run_study

KINDS = ["iadrc", "se3", "cascade", "lpid"]
VEHICLES = ["paper", "hummingbird", "crazyflie", "x500"]

STEPS = """
name = "steps"
description = "10 deg roll step, 1 m altitude step"
duration = 8.0
T = 0.01
h = 0.001
position_loop = false
[initial]
z = 2.0
[reference]
z = 2.0
[[case]]
name = "roll"
reference = { phi = { type = "steps", initial = 0.0, steps = [[1.0, 10.0]] } }
[[case]]
name = "alt"
reference = { z = { type = "steps", initial = 2.0, steps = [[1.0, 1.0]] } }
"""
PSTEP = """
name = "pstep"
description = "1 m north and 1 m up"
duration = 8.0
T = 0.01
h = 0.001
position_loop = true
[initial]
z = 2.0
[reference]
x = { type = "steps", initial = 0.0, steps = [[1.0, 1.0]] }
y = 0.0
z = { type = "steps", initial = 2.0, steps = [[1.0, 1.0]] }
psi = 0.0
[[case]]
name = "step"
"""
HOVER = """
name = "hover"
description = "hold 2 m"
duration = 12.0
T = 0.01
h = 0.001
position_loop = true
[initial]
z = 2.0
[reference]
x = 0.0
y = 0.0
z = 2.0
psi = 0.0
[[case]]
name = "hold"
"""
ROTOR_LOSS = """
[[fault]]
kind = "loss_of_effectiveness"
rotor = 1
time = 2.0
remaining = 0.7
"""


def _nan_if_stopped(res, i: int, v: float) -> float:
    return v if res.status[i] == 0 else math.nan


def measure(vehicle: str, tmp: Path) -> dict[str, dict[str, float]]:
    """The task figures of one vehicle, by kind."""
    from iadrc.io import packaged_files

    v = load_vehicle(vehicle)
    real = Path(packaged_files("iadrc.conditions")["realistic"]).read_text()
    (tmp / "rotorloss.toml").write_text(real.replace('name = "realistic"',
                                                     'name = "rotorloss"') + ROTOR_LOSS)
    for name, text in (("steps", STEPS), ("pstep", PSTEP), ("hover", HOVER)):
        (tmp / f"{name}.toml").write_text(text)
    pre = f"designed-{vehicle}"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        st = run_study([tmp / "steps.toml", tmp / "pstep.toml", tmp / "hover.toml", "trajectory",
                        "disturbance-roll-pitch"], [pre], KINDS, conditions=["realistic"],
                       vehicle=v)
        sf = run_study([tmp / "hover.toml"], [pre], KINDS, conditions=[tmp / "rotorloss.toml"],
                       vehicle=v)
    lab, labf = next(iter(st.presets)), next(iter(sf.presets))
    out: dict[str, dict[str, float]] = {}
    for k in KINDS:
        r = st.result(lab, "steps", k)
        after = r.t >= 1.0
        roll = np.degrees(r.states[0, :, 6])
        alt = -r.states[1, :, 2]
        q = st.result(lab, "pstep", k)
        late = q.t >= 4.0
        perr = np.hypot(q.states[0, late, 0] - 1.0, -q.states[0, late, 2] - 3.0)
        h = st.result(lab, "hover", k)
        m = h.t >= 4.0
        herr = np.sqrt(h.states[0, m, 0] ** 2 + h.states[0, m, 1] ** 2
                       + (-h.states[0, m, 2] - 2.0) ** 2)
        tr = st.result(lab, "trajectory", k)
        mm = tr.t >= 10.0
        terr = np.sqrt((tr.states[0, mm, 0] - tr.refs[0, mm, 0]) ** 2
                       + (tr.states[0, mm, 1] - tr.refs[0, mm, 1]) ** 2
                       + (-tr.states[0, mm, 2] - tr.refs[0, mm, 2]) ** 2)
        f = sf.result(labf, "hover", k)
        mf = f.t >= 2.0
        d = st.result(lab, "disturbance-roll-pitch", k)
        out[k] = {
            "roll_overshoot_pct": _nan_if_stopped(r, 0, 100 * (roll[after].max() - 10) / 10),
            "roll_t90_s": _nan_if_stopped(r, 0, float(r.t[after][np.argmax(roll[after] > 9)]
                                                      - 1)),
            "alt_overshoot_pct": _nan_if_stopped(r, 1, 100 * (alt[after].max() - 3)),
            "alt_t90_s": _nan_if_stopped(r, 1, float(r.t[after][np.argmax(alt[after] > 2.9)]
                                                     - 1)),
            "pstep_err_after_3s_cm": _nan_if_stopped(q, 0, 100 * float(perr.max())),
            "hover_rms_cm": _nan_if_stopped(h, 0, 100 * math.sqrt(float(np.mean(herr**2)))),
            "helix_rms_cm": _nan_if_stopped(tr, 0, 100 * math.sqrt(float(np.mean(terr**2)))),
            "rotor_loss_peak_cm": _nan_if_stopped(f, 0, 100 * float(np.max(np.hypot(
                f.states[0, mf, 0], f.states[0, mf, 1])))),
            "disturbance_peak_roll_deg": _nan_if_stopped(d, 0, float(np.degrees(np.max(np.abs(
                d.states[0, :, 6] - d.refs[0, :, 3]))))),
        }
        out[k]["statuses"] = ", ".join(  # type: ignore[assignment]
            f"{n}: {x.status_name(0)}" for n, x in (("pstep", q), ("hover", h), ("helix", tr),
                                                   ("rotor loss", f), ("disturbance", d))
            if x.status[0] != 0)
    return out


def main(argv: list[str]) -> None:
    vehicles = argv or VEHICLES
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in vehicles:
            figures[name] = measure(name, Path(tmp))
            for k, row in figures[name].items():
                cells = " ".join(f"{key}={val:.3g}" if isinstance(val, float) else ""
                                 for key, val in row.items())
                stops = row["statuses"]
                print(f"{name:12s} {k:6s} {cells}" + (f"  [stopped: {stops}]" if stops else ""))
    print(json.dumps(figures, allow_nan=True))


if __name__ == "__main__":
    main(sys.argv[1:])
