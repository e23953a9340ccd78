"""The acceptance figures of the realistic world: motor lag and thrust-to-weight sweeps.

For a preset (the ``robust`` one by default) on the paper's vehicle under the
``realistic`` conditions (onboard sensors with one period of delay, Dryden
turbulence, ground), each point of a sweep flies the paper's four study cases
(:data:`~iadrc.study.claims.PAPER_SCENARIOS`, 9 runs per controller kind) and
reads, per kind:

* how many runs end ``ok`` (and which fail, with their status);
* whether a limit cycle is left: the RMS of the roll (pitch) error over the
  last 5 s of the tracking case's roll (pitch) step, the larger of the two,
  above :data:`LIMIT_CYCLE_DEG` (five times the attitude sensor noise);
* the 1 m altitude step's overshoot (the tracking case's first step,
  eq. (29): 0 to 1 m at t = 1 s).

``benchmarks/acceptance.py`` prints the sweeps of :data:`TAUS_MS` and
:data:`TWRS`; the tests pin the headline figures.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..conditions import Vehicle, load_vehicle
from ..errors import VehicleMismatchWarning
from .claims import PAPER_SCENARIOS
from .run import Study, run_study

__all__ = ["LIMIT_CYCLE_DEG", "LATE_S", "TAUS_MS", "TWRS", "acceptance_vehicle",
           "acceptance_study", "case_summary", "step_overshoot_pct"]

#: Motor time constants of the lag sweep, ms.
TAUS_MS = (5, 10, 20, 30, 40, 50, 60)
#: Thrust-to-weight ratios of the second sweep (the vehicle's 20 ms motors).
TWRS = (4.0, 3.0, 2.5, 2.2, 2.0, 1.8, 1.6)
#: A late roll/pitch RMS error above this is a limit cycle, degrees (5 x the sensor noise).
LIMIT_CYCLE_DEG = 1.5
#: The late window of the limit-cycle RMS: the last LATE_S seconds of a run, s.
LATE_S = 5.0


def acceptance_vehicle(tau_ms: float | None = None,
                       thrust_to_weight: float | None = None) -> Vehicle:
    """The paper's vehicle, with another motor time constant or thrust-to-weight ratio.

    Parameters
    ----------
    tau_ms : float, optional
        Motor time constant (both directions), ms.
    thrust_to_weight : float, optional
        Through ``omega_max`` (:meth:`~iadrc.conditions.Vehicle.with_thrust_to_weight`).

    Returns
    -------
    Vehicle
    """
    veh = load_vehicle("paper")
    if tau_ms is not None:
        veh = veh.with_changes(tau_up=tau_ms / 1000.0, name=f"paper-tau{tau_ms:g}")
    if thrust_to_weight is not None:
        veh = veh.with_thrust_to_weight(thrust_to_weight)
    return veh


def acceptance_study(preset: str, kinds: Sequence[str], vehicle: Vehicle) -> tuple[Study, str]:
    """The paper's four study cases of ``preset`` on ``vehicle`` under ``realistic``.

    Parameters
    ----------
    preset : str
        Preset name or path.
    kinds : sequence of str
        Controller kinds.
    vehicle : Vehicle
        :func:`acceptance_vehicle`.

    Returns
    -------
    (Study, str)
        The study and its column label.
    """
    with warnings.catch_warnings():
        # The variants are the paper airframe with one parameter moved, so the
        # preset's vehicle record ("paper") is the right one for them.
        warnings.simplefilter("ignore", VehicleMismatchWarning)
        st = run_study(PAPER_SCENARIOS, [preset], kinds, conditions=["realistic"], vehicle=vehicle)
    return st, next(iter(st.presets))


def case_summary(study: Study, label: str, kind: str) -> dict[str, Any]:
    """How the runs of one kind ended, and the late roll/pitch RMS error of the tracking case.

    Returns
    -------
    dict
        ``ok`` and ``cases`` (counts), ``failed`` (``"scenario/case: status"``
        per failed run), ``late_rms_deg`` (the larger late RMS of the roll and
        pitch steps of ``tracking``, degrees; 0 when neither flew to the end:
        see ``failed``) and ``limit_cycle`` (``late_rms_deg`` above
        :data:`LIMIT_CYCLE_DEG`).
    """
    ok, total, cycle = 0, 0, []
    failed = []
    for sname in PAPER_SCENARIOS:
        res = study.result(label, sname, kind)
        for i, case in enumerate(study.scenarios[sname].case_names):
            total += 1
            if res.status[i] == 0:
                ok += 1
            else:
                failed.append(f"{sname}/{case}: {res.status_name(i)}")
            if sname == "tracking" and case in ("phi", "theta") and res.status[i] == 0:
                late = res.t >= res.t[-1] - LATE_S
                ref, ch = (3, 6) if case == "phi" else (4, 7)
                e = res.refs[i, late, ref] - res.states[i, late, ch]
                cycle.append(float(np.degrees(np.sqrt(np.mean(e**2)))))
    rms = max(cycle, default=0.0)
    return {"ok": ok, "cases": total, "late_rms_deg": rms, "limit_cycle": rms > LIMIT_CYCLE_DEG,
            "failed": failed}


def step_overshoot_pct(study: Study, label: str, kind: str) -> float:
    """Overshoot of the tracking case's 1 m altitude step (0 to 1 m at t = 1 s), percent."""
    res = study.result(label, "tracking", kind)
    t, alt = res.t, -res.states[0, :, 2]
    m = (t >= 1.0) & (t < 10.0)
    return float(100.0 * (np.nanmax(alt[m]) - 1.0))
