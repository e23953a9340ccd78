"""One IADRC unit: ITD (eq. 3) + LESO (eq. 4) + NLPD (eq. 5) + control law (eq. 6).

Per period T, for a unit with output y (m or rad) and reference r::

    (z1, z2, z3) = LESO estimate from y(k)                  eq. (4), leso.py
    u0 = g1(r1 - z1) + g2(r2 - z2)                          eq. (5), nlpd.py
    U_fb = (u0 - z3)/b0      (law "standard", default)       eq. (6) as the proof
         =  u0 - z3/b0       (law "literal", as printed)     eqs. (21)-(23) need
    U = clip(U_fb + U_ff, u_min, u_max)
    LESO advanced with U - U_ff; ITD advanced over T with r held   eq. (3), itd.py

The ITD output used at instant k is its state at kT (it then integrates over
[kT, (k+1)T) with r(k) held, like the plant with the held command).

Units of U and meaning of z3, per channel (docs/readings.md#control-signal-units). The LESO
model is y'' = f + b0 (U - U_ff); z3 estimates the total disturbance
f = y'' - b0 (U - U_ff) in units of y'' (m/s^2 or rad/s^2):

======  ===================  ============================  ===========================
unit    y                    U                             wrench
======  ===================  ============================  ===========================
z       altitude -z_NED, m   total thrust f_t, N           f_t = U (U_ff = m g if
                                                           hover_feedforward, else 0)
phi     phi, rad             Omega3^2 - Omega1^2           tau_x = b l U
theta   theta, rad           Omega4^2 - Omega2^2           tau_y = b l U
psi     psi, rad             Omega2^2+Omega4^2-Omega1^2    tau_z = d U
                             -Omega3^2 (rad^2/s^2)
======  ===================  ============================  ===========================

So for z with hover feed-forward, f = h'' - b0 (f_t - m g) (zero at hover:
the observer starts converged with z3 = 0); for phi, f = phi'' - b0 U, i.e.
(b l/Ix - b0) U plus the gyroscopic coupling and tau_wx/Ix. A report can
compare z3 with the true f computed from the simulated y'' and the recorded U.
"""

from __future__ import annotations

from numba import njit

from ..vocab import LAW_LITERAL
from .itd import itd_step
from .layout import (
    I_A1,
    I_A2,
    I_ALPHA,
    I_B0,
    I_BETA,
    I_GAMMA,
    I_K11,
    I_K12,
    I_K21,
    I_K22,
    I_MU1,
    I_MU2,
    I_R,
    I_UMAX,
    I_UMIN,
    I_WO,
    KERNEL,
    S_R1,
    S_R2,
    S_Z,
)
from .leso import leso_advance, leso_estimate
from .nlpd import nlpd

__all__ = ["iadrc_step", "iadrc_control", "iadrc_advance"]


@njit(**KERNEL, inline="always")
def iadrc_control(r, y, s, p, T, law, obs_mode, u_ff):  # pragma: no cover - compiled
    """First half of :func:`iadrc_step`: the estimate and the output U at instant k.

    Writes the estimate ``(z1, z2, z3)`` into the observer slots of ``s`` (to
    be advanced by :func:`iadrc_advance` once the applied input is known);
    the ITD state is only read. Arguments as :func:`iadrc_step`.

    Returns
    -------
    (float, float, float, float, float, float, float)
        ``(r1, r2, z1, z2, z3, u0, U)``.
    """
    wo = p[I_WO]
    b0 = p[I_B0]
    r1 = s[S_R1]
    r2 = s[S_R2]
    zs = s[S_Z:S_Z + 3]
    z1, z2, z3 = leso_estimate(zs, y, wo, T, obs_mode)
    u0 = nlpd(r1 - z1, r2 - z2, p[I_K11], p[I_K12], p[I_K21], p[I_K22],
              p[I_MU1], p[I_MU2], p[I_A1], p[I_A2])
    if law == LAW_LITERAL:
        ufb = u0 - z3 / b0
    else:
        ufb = (u0 - z3) / b0
    u = ufb + u_ff
    if u > p[I_UMAX]:
        u = p[I_UMAX]
    elif u < p[I_UMIN]:
        u = p[I_UMIN]
    zs[0] = z1
    zs[1] = z2
    zs[2] = z3
    return r1, r2, z1, z2, z3, u0, u


@njit(**KERNEL, inline="always")
def iadrc_advance(r, y, s, p, T, itd_form, obs_mode, u_obs, v):  # pragma: no cover - compiled
    """Second half of :func:`iadrc_step`: advance the LESO and the ITD to instant k + 1.

    Parameters
    ----------
    r, y : float
        Reference and measured output of instant k (m or rad).
    s : float64[8]
        State block holding the estimate of :func:`iadrc_control`; overwritten
        with the stored state for k + 1.
    p : float64[16]
        Parameter block.
    T : float
        Period, s.
    itd_form, obs_mode : int
        Option codes.
    u_obs : float
        The input the LESO models as b0 u over [kT, (k+1)T): U(k) - U_ff (or
        the applied and lagged input, :mod:`iadrc.control.cascade`).
    v : float
        The reference's rate for the ITD's feedforward (units of r per s,
        :func:`iadrc.control.itd.itd_step`); 0 for the plain eq. (3).
    """
    zs = s[S_Z:S_Z + 3]
    leso_advance(zs, zs[0], zs[1], zs[2], y, u_obs, p[I_WO], T, p[I_B0], obs_mode)
    itd_step(s[S_R1:S_R2 + 1], r, T, p[I_R], p[I_ALPHA], p[I_BETA], p[I_GAMMA], itd_form, v)


@njit(**KERNEL)
def iadrc_step(r, y, s, p, T, itd_form, law, obs_mode, u_ff):  # pragma: no cover - compiled
    """One period of an IADRC unit; updates its state ``s`` in place.

    Parameters
    ----------
    r : float
        Reference (m or rad), held over the period.
    y : float
        Measured output (m or rad).
    s : float64[8]
        State block ``[r1, r2, zs1, zs2, zs3, ...]`` (ITD, stored LESO state).
    p : float64[16]
        Parameter block in :class:`iadrc.presets.IADRCUnit` field order.
    T : float
        Period, s.
    itd_form, law, obs_mode : int
        Option codes (:mod:`iadrc.control.layout`).
    u_ff : float
        Feed-forward added to U (hover thrust m g for z, else 0); not modelled
        by the LESO.

    Returns
    -------
    (float, float, float, float, float, float, float)
        ``(r1, r2, z1, z2, z3, u0, U)``: ITD outputs, LESO estimates, u_NLPD and
        the unit's output U after limits.
    """
    r1, r2, z1, z2, z3, u0, u = iadrc_control(r, y, s, p, T, law, obs_mode, u_ff)
    iadrc_advance(r, y, s, p, T, itd_form, obs_mode, u - u_ff, 0.0)
    return r1, r2, z1, z2, z3, u0, u
