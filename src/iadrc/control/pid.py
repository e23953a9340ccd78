"""Baseline controllers: linear PID (Table 4) and nonlinear PID (eq. 5 gain law).

Both act on one channel with error e = r - y (no tracking differentiator: r is
the raw reference) and output, for the quadrotor, the thrust in N (z) or the
torque in N m (phi, theta, psi); Table 4's gains only make sense in those units
(docs/readings.md#control-signal-units).

* Linear PID: u = k_P e + k_D e_d + k_I e_i.
* Nonlinear PID (docs/readings.md#baselines): u = g1(e) + g2(e_d) + g3(e_i), each g
  the eq. (5) law of :func:`iadrc.control.nlpd.nl_gain` (the one implementation).

Discretisation at the period T: the derivative is a backward difference, on the
measurement (e_d = -(y(k) - y(k-1))/T, no kick on reference steps; default) or
on the error (e_d = (e(k) - e(k-1))/T); the integral is a backward rectangle
e_i(k) = e_i(k-1) + T e(k), clamped to +-``int_limit``. Anti-windup by
conditional integration: when the output (plus any feed-forward) exceeds
``u_max`` with e > 0, or ``u_min`` with e < 0, the integral keeps its previous
value. The output is then clipped to [u_min, u_max].

With ``anti_windup = "clamp"`` (:func:`pid_step_aw`) the integral also keeps
its value while the output is saturated downstream in the direction of the
error: ``hold > 0`` (the mixer or the rotor clipping reduced this channel from
above at the last step) with e > 0, or ``hold < 0`` with e < 0 -- the
saturation flags of the previous period, as PX4's rate controller uses them.
"""

from __future__ import annotations

from numba import njit

from ..vocab import DERIV_ERROR, OPTION_CHOICES
from .layout import (
    KERNEL,
    N_A1,
    N_A2,
    N_A3,
    N_ILIM,
    N_K11,
    N_K12,
    N_K21,
    N_K22,
    N_K31,
    N_K32,
    N_MU1,
    N_MU2,
    N_MU3,
    N_UMAX,
    N_UMIN,
    P_ILIM,
    P_KD,
    P_KI,
    P_KP,
    P_UMAX,
    P_UMIN,
    S_EPREV,
    S_INT,
    S_YPREV,
)
from .nlpd import nl_gain

__all__ = ["pid_law", "pid_step", "pid_step_aw", "DERIV_GIVEN"]

#: ``dmode`` of :func:`pid_step_aw` with the error rate given by the caller (not
#: a preset choice: the position loop's feedforward uses it).
DERIV_GIVEN = len(OPTION_CHOICES["pid_derivative"])


@njit(**KERNEL, inline="always")
def pid_law(nonlinear, p, e, ed, ie):  # pragma: no cover - compiled
    """PID output before limits.

    Parameters
    ----------
    nonlinear : bool
        False: linear PID on an LPID block; True: NLPID on an NLPID block.
    p : float64[16]
        Parameter block (slots as :class:`iadrc.presets.LPIDUnit` or
        :class:`iadrc.presets.NLPIDUnit` fields).
    e, ed, ie : float
        Error, its rate and its integral.
    """
    if nonlinear:
        return (nl_gain(e, p[N_K11], p[N_K12], p[N_MU1], p[N_A1])
                + nl_gain(ed, p[N_K21], p[N_K22], p[N_MU2], p[N_A2])
                + nl_gain(ie, p[N_K31], p[N_K32], p[N_MU3], p[N_A3]))
    return p[P_KP] * e + p[P_KD] * ed + p[P_KI] * ie


@njit(**KERNEL, inline="always")
def pid_step(nonlinear, r, y, s, p, T, dmode, u_ff):  # pragma: no cover - compiled
    """One period of a PID/NLPID channel; updates its state ``s`` in place.

    Parameters
    ----------
    nonlinear : bool
        NLPID (True) or linear PID (False).
    r, y : float
        Reference and measurement (m or rad).
    s : float64[8]
        State block; uses ``s[5]`` (previous y), ``s[6]`` (integral of e, units
        of y times s) and ``s[7]`` (previous e).
    p : float64[16]
        Parameter block.
    T : float
        Period, s.
    dmode : int
        ``DERIV_MEASUREMENT`` (0) or ``DERIV_ERROR`` (1) (:func:`pid_step_aw`
        also takes :data:`DERIV_GIVEN`).
    u_ff : float
        Feed-forward added to the output before the limits (hover thrust).

    Returns
    -------
    (float, float)
        ``(u0, U)``: the PID output before feed-forward and limits, and the
        output after both.
    """
    return pid_step_aw(nonlinear, r, y, s, p, T, dmode, u_ff, 0.0, 0.0)


@njit(**KERNEL, inline="always")
def pid_step_aw(nonlinear, r, y, s, p, T, dmode, u_ff, hold, ed_given):  # pragma: no cover
    """:func:`pid_step` with a downstream saturation direction ``hold``.

    Parameters
    ----------
    nonlinear, r, y, s, p, T, dmode, u_ff
        As :func:`pid_step`.
    hold : float
        +1: the channel was reduced from above downstream (mixer, rotor
        clipping or the position loop's tilt limit) at the last step; -1:
        raised from below; 0: not saturated. The integral keeps its value
        when ``hold * e > 0``.
    ed_given : float
        The error rate e_d itself (units of y per s) when ``dmode`` is
        :data:`DERIV_GIVEN` (the position loop's feedforward: v_ref - v with
        the measured velocity); unused otherwise.

    Returns
    -------
    (float, float)
        ``(u0, U)`` as :func:`pid_step`.
    """
    if nonlinear:
        ilim = p[N_ILIM]
        lo = p[N_UMIN]
        hi = p[N_UMAX]
    else:
        ilim = p[P_ILIM]
        lo = p[P_UMIN]
        hi = p[P_UMAX]
    e = r - y
    if dmode == DERIV_ERROR:
        ed = (e - s[S_EPREV]) / T
    elif dmode == DERIV_GIVEN:
        ed = ed_given
    else:
        ed = -(y - s[S_YPREV]) / T
    ie = s[S_INT] + T * e
    if ie > ilim:
        ie = ilim
    elif ie < -ilim:
        ie = -ilim
    u0 = pid_law(nonlinear, p, e, ed, ie)
    u = u0 + u_ff
    if (u > hi and e > 0.0) or (u < lo and e < 0.0) or hold * e > 0.0:
        ie = s[S_INT]
        u0 = pid_law(nonlinear, p, e, ed, ie)
        u = u0 + u_ff
    s[S_INT] = ie
    s[S_YPREV] = y
    s[S_EPREV] = e
    if u > hi:
        u = hi
    elif u < lo:
        u = lo
    return u0, u
