"""Acceptance figures of the realistic world: print them, assert nothing.

For the ``robust`` preset on the paper's vehicle under the ``realistic``
conditions (onboard sensors with one period of delay, Dryden turbulence,
ground), sweep the motor time constant and the thrust-to-weight ratio and
report, per controller kind, how many study cases end ``ok`` and whether a
limit cycle is left (RMS of the roll and pitch error over the last 5 s of the
attitude cases above 1.5 degrees, five times the sensor noise). Also the 1 m
altitude step's overshoot. The last line is JSON.

Run: ``python benchmarks/acceptance.py [PRESET]`` (default ``robust``).
"""

from __future__ import annotations

import json
import sys

import numpy as np

from iadrc.conditions import load_vehicle
from iadrc.study import run_study

SCENARIOS = ("tracking", "disturbance", "mass", "decoupling")
KINDS = ("iadrc", "lpid", "nlpid")
TAUS_MS = (5, 10, 20, 30, 40, 50, 60)
TWRS = (4.0, 3.0, 2.5, 2.2, 2.0, 1.8, 1.6)
LIMIT_CYCLE_DEG = 1.5


def _summary(study, label: str, kind: str) -> dict:
    ok, total, cycle = 0, 0, 0.0
    failed = []
    for sname in SCENARIOS:
        res = study.result(label, sname, kind)
        sc = study.scenarios[sname]
        for i, case in enumerate(sc.case_names):
            total += 1
            if res.status[i] == 0:
                ok += 1
            else:
                failed.append(f"{sname}/{case}: {res.status_name(i)}")
            if sname == "tracking" and case in ("phi", "theta") and res.status[i] == 0:
                t = res.t
                ch = 6 if case == "phi" else 7
                late = t >= t[-1] - 5.0
                e = res.refs[i, late, 3 if case == "phi" else 4] - res.states[i, late, ch]
                cycle = max(cycle, float(np.degrees(np.sqrt(np.mean(e**2)))))
    return {"ok": ok, "cases": total, "late_rms_deg": round(cycle, 3),
            "limit_cycle": cycle > LIMIT_CYCLE_DEG, "failed": failed}


def _step_overshoot(study, label: str, kind: str) -> float:
    res = study.result(label, "tracking", kind)
    t, alt = res.t, -res.states[0, :, 2]
    m = (t >= 1.0) & (t < 10.0)        # eq. (29)'s first step: 0 -> 1 m at t = 1 s
    return round(float(100.0 * (np.nanmax(alt[m]) - 1.0)), 2)


def main() -> None:
    preset = sys.argv[1] if len(sys.argv) > 1 else "robust"
    paper = load_vehicle("paper")
    out: dict = {"preset": preset, "conditions": "realistic", "nominal": {}, "tau_ms": {},
                 "thrust_to_weight": {}}
    st = run_study(SCENARIOS, [preset], KINDS, conditions=["realistic"], vehicle=paper)
    label = next(iter(st.presets))
    for k in KINDS:
        out["nominal"][k] = {**_summary(st, label, k), "z_step_overshoot_pct":
                             _step_overshoot(st, label, k)}
    for tau in TAUS_MS:
        veh = paper.with_changes(tau_up=tau / 1000.0, name=f"paper-tau{tau}")
        st = run_study(SCENARIOS, [preset], KINDS, conditions=["realistic"], vehicle=veh)
        out["tau_ms"][tau] = {k: _summary(st, label, k) for k in KINDS}
    for r in TWRS:
        veh = paper.with_thrust_to_weight(r)
        st = run_study(SCENARIOS, [preset], KINDS, conditions=["realistic"], vehicle=veh)
        out["thrust_to_weight"][r] = {k: _summary(st, label, k) for k in KINDS}
    for section in ("tau_ms", "thrust_to_weight"):
        print(f"{section:>18}: " + "  ".join(f"{k:>22}" for k in KINDS), file=sys.stderr)
        for v, per in out[section].items():
            cells = [f"{p['ok']:>2}/{p['cases']} rms {p['late_rms_deg']:5.2f}"
                     + (" LC" if p["limit_cycle"] else "   ") for p in per.values()]
            print(f"{v!s:>18}: " + "  ".join(f"{c:>22}" for c in cells), file=sys.stderr)
    for k, p in out["nominal"].items():
        print(f"nominal {k}: {p['ok']}/{p['cases']} ok, 1 m step overshoot "
              f"{p['z_step_overshoot_pct']} %, failed: {p['failed']}", file=sys.stderr)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
