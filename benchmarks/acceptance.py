"""Acceptance figures of the realistic world: print them (the tests pin the headline ones).

For the ``robust`` preset on the paper's vehicle under the ``realistic``
conditions (onboard sensors with one period of delay, Dryden turbulence,
ground), sweep the motor time constant and the thrust-to-weight ratio and
report, per controller kind, how many study cases end ``ok`` and whether a
limit cycle is left (RMS of the roll and pitch error over the last 5 s of the
attitude cases above 1.5 degrees, five times the sensor noise). Also the 1 m
altitude step's overshoot. The last line is JSON. The definitions are
:mod:`iadrc.study.acceptance`'s; ``tests/integration/test_acceptance.py``
asserts the figures
docs/guide/presets-vehicles-conditions.md states.

Run: ``python benchmarks/acceptance.py [PRESET]`` (default ``robust``).
"""

from __future__ import annotations

import json
import sys

from iadrc.study.acceptance import (
    TAUS_MS,
    TWRS,
    acceptance_study,
    acceptance_vehicle,
    case_summary,
    step_overshoot_pct,
)

KINDS = ("iadrc", "lpid", "nlpid")


def _summary(study, label: str, kind: str) -> dict:
    s = case_summary(study, label, kind)
    return {**s, "late_rms_deg": round(s["late_rms_deg"], 3)}


def main() -> None:
    preset = sys.argv[1] if len(sys.argv) > 1 else "robust"
    out: dict = {"preset": preset, "conditions": "realistic", "nominal": {}, "tau_ms": {},
                 "thrust_to_weight": {}}
    st, label = acceptance_study(preset, KINDS, acceptance_vehicle())
    for k in KINDS:
        out["nominal"][k] = {**_summary(st, label, k), "z_step_overshoot_pct":
                             round(step_overshoot_pct(st, label, k), 2)}
    for tau in TAUS_MS:
        st, label = acceptance_study(preset, KINDS, acceptance_vehicle(tau_ms=tau))
        out["tau_ms"][tau] = {k: _summary(st, label, k) for k in KINDS}
    for r in TWRS:
        st, label = acceptance_study(preset, KINDS, acceptance_vehicle(thrust_to_weight=r))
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
