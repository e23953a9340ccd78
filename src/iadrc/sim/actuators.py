"""Compiled stages around the rigid body: rotors, motors, faults and the ground.

These kernels are the realistic plant's pipeline (:func:`iadrc.sim.engine.run_batch_world`);
the paper's ideal world uses none of them.

Rotors and motors
-----------------
The controller's wrench is solved for the rotor speeds squared by the inverse
of eq. (1) (:func:`iadrc.model.unmix_kernel`), clipped to
``[omega_min^2, omega_max^2]`` (never below 0): the commanded rotor speeds
``omega_c``. With the ``motor`` actuator model each rotor speed is a plant
state following the first-order lag

    d omega / dt = (omega_c - omega) / tau    (tau_up speeding up, tau_down slowing down)

advanced with eq. (2)'s RK4 sub-steps. The command is held over the control
period, so the lag is solved in closed form over each sub-step
(:func:`motor_lagged`), and each RK4 stage gets eq. (1) of the rotor speeds
at the stage's own time (:func:`iadrc.model.mix_effective_kernel`'s
arithmetic): exact for the motors, whatever ``h / tau``.

Faults
------
A fault table row is ``[time (s), rotor index 0..3, kind, value]``: kind
:data:`FAULT_LOE` scales that rotor's b and d by ``value`` (its effectiveness)
from ``time`` on; kind :data:`FAULT_STUCK` holds its speed at ``value`` rad/s,
or at its speed when the fault occurs if ``value`` is NaN. Faults act from the
first control instant at or after their time. Padding rows have time = inf.

Ground
------
A plane at z = z_ground (NED; the conditions give its altitude). After every
RK4 sub-step below it (z > z_ground): with a downward speed above the impact limit the run ends with
``ground_impact`` (the state is put back on the plane, so no trajectory is
recorded underground); slower, the vehicle rests: z = 0 and the body
velocities and rates are zeroed (no bounce, no sliding).
"""

from __future__ import annotations

import math
from typing import Final

from numba import njit

from .. import _jitcache  # noqa: F401  (the package-wide cache stamp, before any @njit)
from ..defaults import TIME_TOL
from ..vocab import Status

__all__ = [
    "FAULT_LOE",
    "FAULT_STUCK",
    "motor_lagged",
    "apply_faults",
    "ground_contact",
]

#: Fault kind codes of a fault-table row (column 2).
FAULT_LOE: Final = 0
FAULT_STUCK: Final = 1

_OK = int(Status.OK)
_GROUND_IMPACT = int(Status.GROUND_IMPACT)


@njit(cache=True, inline="always")
def motor_lagged(omega, omega_cmd, decay_up, decay_down):  # pragma: no cover - compiled
    """First-order motor lag in closed form: one rotor's speed a time ``s`` later, rad/s.

    The solution of ``d omega / dt = (omega_cmd - omega) / tau`` with the
    command held: ``omega_cmd + (omega - omega_cmd) exp(-s / tau)``. The speed
    approaches the command without crossing it, so the direction (and with it
    ``tau``: ``tau_up`` when speeding up, ``tau_down`` when slowing down) is
    the same over the whole interval, and the closed form is exact.

    Parameters
    ----------
    omega, omega_cmd : float
        Rotor speed now and its held command, rad/s.
    decay_up, decay_down : float
        ``exp(-s / tau_up)`` and ``exp(-s / tau_down)``, in (0, 1].

    Returns
    -------
    float
        The rotor speed at ``s``, rad/s.
    """
    decay = decay_up if omega_cmd > omega else decay_down
    return omega_cmd + (omega - omega_cmd) * decay


@njit(cache=True, inline="always")
def apply_faults(ftab, t, omega, omega_cmd, eff, stuck):  # pragma: no cover - compiled
    """Apply the faults in force at time ``t`` to the rotors.

    Parameters
    ----------
    ftab : float64[n, 4]
        Fault table (module docstring).
    t : float
        Time of the control instant, s.
    omega : float64[4]
        Rotor speeds, rad/s (a stuck rotor's is overwritten with its stuck speed).
    omega_cmd : float64[4]
        Commanded rotor speeds, rad/s (a stuck rotor's is overwritten).
    eff : float64[4]
        Effectiveness of each rotor; overwritten (1 unless a loss of effectiveness acts).
    stuck : float64[4]
        Stuck speed of each rotor, rad/s, NaN while it is free; set when a
        stuck-rotor fault begins, kept between calls.
    """
    for i in range(4):
        eff[i] = 1.0
    for j in range(ftab.shape[0]):
        if ftab[j, 0] > t + TIME_TOL:
            continue
        i = int(ftab[j, 1])
        if ftab[j, 2] == FAULT_LOE:
            eff[i] = eff[i] * ftab[j, 3]
        else:
            if math.isnan(stuck[i]):
                v = ftab[j, 3]
                stuck[i] = omega[i] if math.isnan(v) else v
            omega_cmd[i] = stuck[i]
            omega[i] = stuck[i]


@njit(cache=True)
def ground_contact(x, max_impact_speed, z_ground):  # pragma: no cover - compiled
    """Keep the state on or above the ground plane ``z = z_ground`` (NED); the contact's status.

    Parameters
    ----------
    x : float64[12]
        State after a sub-step; put back on the plane (and at rest) when below it.
    max_impact_speed : float
        Largest downward speed at touch-down that is not a crash, m/s.
    z_ground : float
        The plane's z, m (NED, down positive: minus its altitude).

    Returns
    -------
    int
        0 (ok: above the plane, or resting on it) or ``Status.GROUND_IMPACT``.
    """
    if not x[2] > z_ground:
        return _OK
    sph, cph = math.sin(x[6]), math.cos(x[6])
    sth, cth = math.sin(x[7]), math.cos(x[7])
    z_rate = -sth * x[3] + cth * sph * x[4] + cph * cth * x[5]   # eq. (2.c), down positive
    x[2] = z_ground
    if z_rate > max_impact_speed:
        return _GROUND_IMPACT
    for c in range(3, 6):
        x[c] = 0.0
    for c in range(9, 12):
        x[c] = 0.0
    return _OK
