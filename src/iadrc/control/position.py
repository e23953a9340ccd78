"""The x-y outer loop: NLPIDs without observer or an ADRC per axis, and the tilt inversion.

Each axis is an NLPID (:func:`iadrc.control.pid.pid_step`, eq. (5) gain law)
on the NED position error, e.g. e_x = x_ref - x, or (``[position] controller
= "adrc"``) an ADRC (:func:`adrc_axis`, below); either outputs a desired NED
acceleration a_x (m/s^2). Near hover with thrust f_t ~ m g along -z_body, the
Z-Y-X rotation of eq. (2) gives the earth-frame accelerations
(R third column times -f_t/m)::

    x'' = -(f_t/m) (s(phi) s(psi) + c(phi) c(psi) s(theta)) ~ -g (theta c(psi) + phi s(psi))
    y'' = -(f_t/m) (c(phi) s(psi) s(theta) - c(psi) s(phi)) ~  g (phi c(psi) - theta s(psi))

Inverting the small-angle form (rotate by psi)::

    theta_d = -(a_x cos psi + a_y sin psi) / g
    phi_d   =  (a_y cos psi - a_x sin psi) / g

(at psi = 0: pitch nose-down, theta < 0, accelerates towards +x; roll right,
phi > 0, towards +y). Both are clipped to +-tilt_max. The measured yaw x[8] is
used. The derived references overwrite ref[3] (phi) and ref[4] (theta).

Anti-windup at the tilt limit: the tilt the clipping removed, mapped back
through the small-angle model (:func:`tilt_saturation`; with ``flatness``
through the exact one, :func:`flat_tilt`), gives each axis a
saturation direction (+1 its acceleration was reduced from above, -1 raised
from below, 0 not clipped); at the next period the axis' integrator holds
while that direction and its error have the same sign (the ``hold`` of
:func:`iadrc.control.pid.pid_step_aw`), on top of the conditional
integration on its own u_min/u_max. It is always on: it only changes the
integral, so a loop whose integral gains are 0 (every shipped preset but
``robust-path``) gives the same commands.

Feedforward (``[position] feedforward = true``)::

    a_x = g1(e_x) + g2(v_ref,x - v_x) + g3(int e_x) + a_ref,x

limited to [u_min, u_max], the same for y; v_x, v_y are the measured NED
velocity (the measured body velocity x[3:6] rotated by the measured Euler
angles, eq. (2.a)-(2.b), :func:`iadrc.model.ned_velocity`), not a difference
of the measured position, and v_ref, a_ref come from
:func:`reference_rates`. When the controller is built for a vehicle with
parasitic drag, a_ref also carries the acceleration that drag takes off a body
moving at v_ref through still air, (c_lin + c_quad |v_ref|) v_ref / m
(:func:`iadrc.control.builder.xy_drag`; up to :data:`DRAG_SPEED_MAX`), so a
path's steady speed is not left to the integral or the observer to find; the
wind's share stays theirs. Without it the derivative acts on the error,
e_d = (e(k) - e(k-1))/T (which carries the reference's velocity, differenced
at first order, but no acceleration).

ADRC x-y (``controller = "adrc"``, :class:`iadrc.presets.PositionADRCAxis`):
each axis is modelled as x'' = f + b0 a, the desired acceleration a being the
virtual input and f the total disturbance (wind, the attitude loop's lag, the
small-angle model's error). The units' linear ESO (eq. 4, all poles at
-omega_o; :mod:`iadrc.control.leso`, the discretisation of ``[options]
observer``) on the measured position x[0] (x[1]) estimates (z1, z2, z3) of
(x, x', f), and::

    a = (kp (x_ref - z1) + kd (v_ref - z2) + a_ref - z3) / b0,  limited to [u_min, u_max]

with v_ref, a_ref from :func:`reference_rates` under ``feedforward`` and 0
without (the derivative then acts on the estimated velocity alone). With an
exact model (f constant, the attitude loop instantaneous) the closed loop is
e'' + kd e' + kp e = 0 and a steady force is rejected without an integrator.
The ESO then advances with the acceleration the tilt limit let through:
a - (the acceleration the limit removed, :func:`tilt_saturation`'s da), so a
clipped axis does not wind the estimate up (the ADRC's anti-windup), less the
still-air drag the feedforward answers over b0 (below): that part of f is known,
so z3 estimates the rest (the wind's share) and the drag is not answered twice.

Differential flatness (``[position] flatness = true``, with ``feedforward``):
the attitude and the thrust follow from the flat outputs' acceleration and
jerk instead of the small-angle model. The thrust must supply
m (a - g e_z) (NED, a the total desired acceleration: the x-y loop's a_x,
a_y, feedforward included, and the altitude reference's acceleration), so
the body's z axis points along b = g e_z - a, and with b rotated by -psi,
(b1, b2, b3)::

    phi_d = asin(-b2 / |b|),   theta_d = atan2(b1, b3)

(:func:`flat_attitude`; exact, reducing to the small-angle inversion for small
a; the altitude reference's acceleration is taken as 0 beyond
+-:data:`FLAT_AZ_MAX` g, where it is a reference step's difference, not a
path, and so the thrust keeps pointing up), each then limited to +-tilt_max
(:func:`flat_tilt`, which also gives the acceleration the limit removed, for
the ADRC observer and the integrators' hold); the thrust is the altitude unit's
U_z / (cos phi_d cos theta_d) of these desired angles (bounded as
:func:`tilt_compensation`; it replaces the measured-angle compensation), so
its vertical component stays U_z with no sensor noise in the factor. From the
jerk j (third backward differences of the reference samples,
:func:`reference_jerk`) the small-angle derivative of the inversion gives the
derived references' rates, phi_d' = (j_y cos psi - j_x sin psi) / g and
theta_d' = -(j_x cos psi + j_y sin psi) / g, each taken as 0 beyond
+-:data:`FLAT_RATE_MAX` (a reference step's jerk, ~1/T^3, is not a path) and
while its angle is at the tilt limit, which the IADRC's attitude ITDs
get as their reference rate (:mod:`iadrc.control.itd`) in place of
differencing phi_d, theta_d (the PIDs act on the measurement and do not use
them).

Why the reference's derivatives are differenced from its samples inside the
controller, rather than handed in by the simulator beside ``ref``: the
controller contract ``step(t, x, ref, cstate, cparams, cmd, sig)`` with
``ref`` float64[6] is shared by the compiled loop, the realistic-world loop,
the step-by-step API, the C translation and every caller that builds
references (study, campaign, tuner), and the reference array is all they
pass. The reference samples are exact (what the scenario evaluates from the
trajectory, no sensor noise), so second-order backward differences of them
give the trajectory's velocity at O(T^2) and its acceleration at O(T) --
exactly for a ramp and for a parabola's velocity and acceleration -- and no
noisy error is differenced. What they cannot do is anticipate a step: a
reference step gives a one- or two-period spike (bounded by u_min/u_max and
the tilt limit), so the option is meant for smooth references
(``[trajectory]``, ramps, sines).
"""

from __future__ import annotations

import math

from numba import njit

from ..model import ned_velocity
from ..vocab import DERIV_ERROR, POSCTRL_ADRC
from . import layout as _L
from .layout import KERNEL, S_Z, X_B0, X_KD, X_KP, X_UMAX, X_UMIN, X_WO
from .leso import leso_advance, leso_estimate
from .pid import DERIV_GIVEN, pid_step_aw

__all__ = ["tilt_from_acceleration", "tilt_saturation", "tilt_removed", "tilt_compensation",
           "reference_rates", "reference_jerk", "flat_attitude", "flat_tilt", "adrc_axis",
           "position_step", "POS_AUX_STRIDE", "FLAT_STRIDE", "FLAT_RATES", "FLAT_RATE_MAX",
           "FLAT_AZ_MAX", "DRAG_SPEED_MAX"]

#: Slots of the position loop's block of the controller state (the ``aux``
#: argument of :func:`position_step`; ``A_POSHOLD`` .. ``A_NREF`` of
#: :mod:`iadrc.control.layout`): tilt saturation directions of x and y, the
#: x references at k-1, k-2, the y references at k-1, k-2, samples seen.
_HX, _HY, _X1, _X2, _Y1, _Y2, _NREF = 0, 1, 2, 3, 4, 5, 6
POS_AUX_STRIDE = 7
#: Slots of the flatness block (``A_FLAT`` of :mod:`iadrc.control.layout`): x(k-3),
#: y(k-3), altitude references z(k-1), z(k-2), samples seen, phi_d', theta_d'.
_FX3, _FY3, _FZ1, _FZ2, _FN, _FDPHI, _FDTH = 0, 1, 2, 3, 4, 5, 6
FLAT_STRIDE = 7
#: The x-y feedforward adds the still-air drag of reference velocities up to this, m/s;
#: a faster one is a reference step's difference (~1/T), not a path.
DRAG_SPEED_MAX = 20.0
#: Flatness: derived attitude references' rates above this (rad/s) are taken for a
#: reference step's jerk (~1/T^3), not a path's (a fraction of it), and not fed.
FLAT_RATE_MAX = 2.0
#: Flatness: the altitude reference's acceleration beyond this (in g) is taken for a
#: step's difference and left out of the inversion (g - a_z stays in [0.5 g, 1.5 g]).
FLAT_AZ_MAX = 0.5
#: Slot of phi_d' in the flatness block (theta_d' follows it).
FLAT_RATES = _FDPHI
#: Share of the removed acceleration below which an axis counts as not clipped.
_SAT_TOL = 1e-9
if (_L.A_REFHIST - _L.A_POSHOLD != _X1 or _L.A_NREF - _L.A_POSHOLD != _NREF
        or _L.AUX_OFF + _L.AUX_STRIDE < _L.A_POSHOLD + POS_AUX_STRIDE
        or _L.AUX_OFF + _L.AUX_STRIDE < _L.A_FLAT + FLAT_STRIDE):
    raise RuntimeError("position-loop state slots do not match iadrc.control.layout")


@njit(**KERNEL, inline="always")
def _tilt_raw(ax, ay, psi, g):  # pragma: no cover - compiled
    """(phi_d, theta_d) of the small-angle inversion, before the tilt limit."""
    c = math.cos(psi)
    s = math.sin(psi)
    return (ay * c - ax * s) / g, -(ax * c + ay * s) / g


@njit(**KERNEL, inline="always")
def _clip(v, lim):  # pragma: no cover - compiled
    return min(max(v, -lim), lim)


@njit(**KERNEL)
def tilt_from_acceleration(ax, ay, psi, g, tilt_max):  # pragma: no cover - compiled
    """Attitude references from desired NED accelerations (small-angle inversion).

    Parameters
    ----------
    ax, ay : float
        Desired accelerations along NED x and y, m/s^2.
    psi : float
        Yaw, rad.
    g : float
        Gravity, m/s^2.
    tilt_max : float
        Limit on |phi_d| and |theta_d|, rad.

    Returns
    -------
    (float, float)
        ``(phi_d, theta_d)`` in rad.
    """
    phi_d, theta_d = _tilt_raw(ax, ay, psi, g)
    return _clip(phi_d, tilt_max), _clip(theta_d, tilt_max)


@njit(**KERNEL)
def tilt_removed(ax, ay, psi, g, tilt_max):  # pragma: no cover - compiled
    """The accelerations the tilt limit removed from (a_x, a_y).

    The tilt the limit removed, (dphi, dtheta) = raw - clipped, mapped back
    through the small-angle model (module docstring):
    da_x = -g (dtheta cos psi + dphi sin psi), da_y = g (dphi cos psi - dtheta sin psi).

    Parameters
    ----------
    ax, ay, psi, g, tilt_max : float
        As :func:`tilt_from_acceleration` (m/s^2, m/s^2, rad, m/s^2, rad).

    Returns
    -------
    (float, float)
        ``(da_x, da_y)`` in m/s^2; exactly (0, 0) when nothing was clipped.
    """
    phr, thr = _tilt_raw(ax, ay, psi, g)
    dphi = phr - _clip(phr, tilt_max)
    dth = thr - _clip(thr, tilt_max)
    c = math.cos(psi)
    s = math.sin(psi)
    return -g * (dth * c + dphi * s), g * (dphi * c - dth * s)


@njit(**KERNEL)
def tilt_saturation(ax, ay, psi, g, tilt_max):  # pragma: no cover - compiled
    """Direction in which the tilt limit clipped each axis' acceleration.

    From the accelerations the limit removed (:func:`tilt_removed`).

    Parameters
    ----------
    ax, ay, psi, g, tilt_max : float
        As :func:`tilt_from_acceleration` (m/s^2, m/s^2, rad, m/s^2, rad).

    Returns
    -------
    (float, float)
        ``(s_x, s_y)``, each +1.0 (the axis' acceleration was reduced from
        above), -1.0 (raised from below) or 0.0 (not clipped: the removed
        tilt is then exactly 0; or an axis' share below ``_SAT_TOL`` = 1e-9
        of the removed acceleration, the rounding of cos(pi/2) != 0).
    """
    dax, day = tilt_removed(ax, ay, psi, g, tilt_max)
    return _directions(dax, day)


@njit(**KERNEL, inline="always")
def _directions(dax, day):  # pragma: no cover - compiled
    """Saturation directions (+1, -1, 0) of the removed accelerations (:func:`tilt_saturation`)."""
    tol = _SAT_TOL * (abs(dax) + abs(day))
    sx = 1.0 if dax > tol else (-1.0 if dax < -tol else 0.0)
    sy = 1.0 if day > tol else (-1.0 if day < -tol else 0.0)
    return sx, sy


@njit(**KERNEL)
def tilt_compensation(phi, theta, tilt_max):  # pragma: no cover - compiled
    """Thrust tilt-compensation factor 1/(cos phi cos theta), bounded.

    Parameters
    ----------
    phi, theta : float
        Measured roll and pitch, rad.
    tilt_max : float
        The position loop's tilt limit, rad, in (0, pi/2).

    Returns
    -------
    float
        ``min(1/(cos phi cos theta), 1/cos(tilt_max)^2)``, >= 1. The bound is
        the factor with both angles at the tilt limit, the steepest attitude
        the position loop commands: a transient beyond it (towards 90
        degrees, where the factor diverges) asks for no more thrust, and
        cos phi cos theta <= 0 (upside down) gives the bound.
    """
    cmax = math.cos(tilt_max)
    kmax = 1.0 / (cmax * cmax)
    cc = math.cos(phi) * math.cos(theta)
    if cc * kmax <= 1.0:
        return kmax
    return 1.0 / cc


@njit(**KERNEL)
def reference_rates(r, r1, r2, n, T):  # pragma: no cover - compiled
    """Velocity and acceleration of a reference from its last three samples.

    Second-order backward differences: the velocity is exact at kT for a
    polynomial of degree 2, the acceleration is a(kT - T) (exact for degree 2)::

        v = (3 r - 4 r1 + r2) / (2 T),   a = (r - 2 r1 + r2) / T^2

    With fewer samples (the first periods of a run): n = 0 gives (0, 0) and
    n = 1 gives ((r - r1)/T, 0).

    Parameters
    ----------
    r, r1, r2 : float
        The reference at the instants kT, (k-1)T, (k-2)T, m.
    n : int
        Number of earlier samples available (0, 1 or 2; more counts as 2).
    T : float
        Period, s.

    Returns
    -------
    (float, float)
        ``(v_ref, a_ref)`` in m/s and m/s^2.
    """
    if n <= 0:
        return 0.0, 0.0
    if n == 1:
        return (r - r1) / T, 0.0
    return (3.0 * r - 4.0 * r1 + r2) / (2.0 * T), (r - 2.0 * r1 + r2) / (T * T)


@njit(**KERNEL)
def reference_jerk(r, r1, r2, r3, n, T):  # pragma: no cover - compiled
    """The third derivative of a reference from its last four samples.

    ``(r - 3 r1 + 3 r2 - r3) / T^3``, exact for a polynomial of degree 3
    (its jerk at (k - 3/2) T); 0 with fewer than three earlier samples.

    Parameters
    ----------
    r, r1, r2, r3 : float
        The reference at kT, (k-1)T, (k-2)T, (k-3)T, m.
    n : int
        Number of earlier samples available (3 or more counts as 3).
    T : float
        Period, s.

    Returns
    -------
    float
        m/s^3.
    """
    if n < 3:
        return 0.0
    return (r - 3.0 * r1 + 3.0 * r2 - r3) / (T * T * T)


@njit(**KERNEL)
def flat_attitude(ax, ay, az, psi, g):  # pragma: no cover - compiled
    """Roll and pitch that point the thrust along m (a - g e_z) (differential flatness).

    Parameters
    ----------
    ax, ay, az : float
        Desired NED acceleration, m/s^2 (az positive down).
    psi : float
        Yaw, rad.
    g : float
        Gravity, m/s^2.

    Returns
    -------
    (float, float)
        ``(phi_d, theta_d)`` in rad, not limited: with b = g e_z - a rotated
        by -psi, phi_d = asin(-b2/|b|), theta_d = atan2(b1, b3) (the third
        column of the Z-Y-X rotation of eq. 2 equal to b/|b|). For a free
        fall (|b| = 0) both are 0.
    """
    c = math.cos(psi)
    s = math.sin(psi)
    bx = -ax
    by = -ay
    bz = g - az
    b1 = c * bx + s * by
    b2 = -s * bx + c * by
    nb = math.sqrt(b1 * b1 + b2 * b2 + bz * bz)
    if not nb > 0.0:
        return 0.0, 0.0
    return math.asin(min(max(-b2 / nb, -1.0), 1.0)), math.atan2(b1, bz)


@njit(**KERNEL)
def flat_tilt(ax, ay, az, psi, g, tilt_max):  # pragma: no cover - compiled
    """:func:`flat_attitude` limited to +-tilt_max, and the accelerations the limit removed.

    Parameters
    ----------
    ax, ay, az : float
        Desired NED acceleration, m/s^2 (az positive down, below g).
    psi, g, tilt_max : float
        Yaw (rad), gravity (m/s^2), tilt limit (rad).

    Returns
    -------
    (float, float, float, float)
        ``(phi_d, theta_d, da_x, da_y)``: the limited angles (rad) and
        a - a_through (m/s^2), a_through the horizontal acceleration the
        limited attitude gives with the vertical balance kept (thrust
        (g - a_z) / (cos phi cos theta) per unit mass): in the yaw frame
        a1 = -(g - a_z) tan theta, a2 = (g - a_z) tan phi / cos theta, rotated
        back by psi. Exactly (0, 0) when nothing was clipped.
    """
    phr, thr = flat_attitude(ax, ay, az, psi, g)
    phc = _clip(phr, tilt_max)
    thc = _clip(thr, tilt_max)
    if phc == phr and thc == thr:
        return phc, thc, 0.0, 0.0
    b3 = g - az
    a1 = -b3 * math.tan(thc)
    a2 = b3 * math.tan(phc) / math.cos(thc)
    c = math.cos(psi)
    s = math.sin(psi)
    return phc, thc, ax - (c * a1 - s * a2), ay - (s * a1 + c * a2)


@njit(**KERNEL)
def adrc_axis(r, y, v_ref, a_ref, zs, p, T, mode):  # pragma: no cover - compiled
    """The ADRC law of one horizontal axis at instant k (module docstring).

    Parameters
    ----------
    r : float
        Position reference, m.
    y : float
        Measured position, m.
    v_ref, a_ref : float
        The reference's velocity (m/s) and acceleration (m/s^2) fed forward
        (0 without ``feedforward``).
    zs : float64[3]
        The axis' stored ESO state (:func:`iadrc.control.leso.leso_estimate`).
    p : float64[16]
        The axis' parameter block (:class:`iadrc.presets.PositionADRCAxis` order).
    T : float
        Period, s.
    mode : int
        Observer discretisation (``[options] observer``).

    Returns
    -------
    (float, float, float, float)
        ``(a, z1, z2, z3)``: the desired acceleration after its limits
        (m/s^2) and the estimate of x (m), x' (m/s) and f (m/s^2).
    """
    z1, z2, z3 = leso_estimate(zs, y, p[X_WO], T, mode)
    u0 = p[X_KP] * (r - z1) + p[X_KD] * (v_ref - z2) + a_ref
    a = (u0 - z3) / p[X_B0]
    return min(max(a, p[X_UMIN]), p[X_UMAX]), z1, z2, z3


@njit(**KERNEL, inline="always")
def _xy_reference_rates(ref, aux, T):  # pragma: no cover - compiled
    """The x-y references' velocity and acceleration (:func:`reference_rates`); history shifted.

    Returns ``(v_x, a_x, v_y, a_y)`` (m/s, m/s^2) and moves ref[0], ref[1] into
    the k-1 slots of ``aux`` (the k-1 samples into the k-2 slots).
    """
    n = int(aux[_NREF])
    vx, axf = reference_rates(ref[0], aux[_X1], aux[_X2], n, T)
    vy, ayf = reference_rates(ref[1], aux[_Y1], aux[_Y2], n, T)
    aux[_X2] = aux[_X1]
    aux[_X1] = ref[0]
    aux[_Y2] = aux[_Y1]
    aux[_Y1] = ref[1]
    aux[_NREF] = float(min(n + 1, 2))
    return vx, axf, vy, ayf


@njit(**KERNEL, inline="always")
def _drag_of(vx, vy, drag):  # pragma: no cover - compiled
    """The acceleration still air's drag takes off a body moving at (vx, vy), m/s^2.

    ``(drag[0] + drag[1] |v|) v`` per axis, |v| the horizontal speed; zero beyond
    :data:`DRAG_SPEED_MAX` (a reference step's difference, ~1/T, not a path's velocity).
    """
    speed = math.sqrt(vx * vx + vy * vy)
    if speed > DRAG_SPEED_MAX:
        return 0.0, 0.0
    k = drag[0] + drag[1] * speed
    return k * vx, k * vy


@njit(**KERNEL, inline="always")
def _path_only(v, lim):  # pragma: no cover - compiled
    """``v`` if ``|v| <= lim``, else 0: a larger value is a reference step's difference."""
    return v if abs(v) <= lim else 0.0


@njit(**KERNEL, inline="always")
def _flat_history(ref, aux, faux, T, g, psi):  # pragma: no cover - compiled
    """Flatness: the derived references' rates from the x-y jerk; x(k-3), y(k-3) kept.

    Runs before the x-y histories of ``aux`` are shifted (their k-1, k-2 are
    this step's r1, r2). The rates are the small-angle derivative of the
    inversion with the yaw held (module docstring), 0 beyond
    +-:data:`FLAT_RATE_MAX`.
    """
    n = int(faux[_FN])
    jx = reference_jerk(ref[0], aux[_X1], aux[_X2], faux[_FX3], n, T)
    jy = reference_jerk(ref[1], aux[_Y1], aux[_Y2], faux[_FY3], n, T)
    faux[_FX3] = aux[_X2]
    faux[_FY3] = aux[_Y2]
    c = math.cos(psi)
    s = math.sin(psi)
    faux[_FDPHI] = _path_only((jy * c - jx * s) / g, FLAT_RATE_MAX)
    faux[_FDTH] = _path_only(-(jx * c + jy * s) / g, FLAT_RATE_MAX)


@njit(**KERNEL)
def position_step(x, ref, sx, sy, px, py, T, g, tilt_max, ff, aux, ctrl, mode, flat, faux, drag):  # noqa: E501  # pragma: no cover - compiled
    """One period of the position loop; writes phi_d, theta_d into ref[3], ref[4].

    Parameters
    ----------
    x : float64[12]
        Measured state (NED position x[0], x[1]; yaw x[8]).
    ref : float64[6]
        References; ref[0], ref[1] are the NED x, y setpoints (m).
    sx, sy : float64[8]
        State blocks of the two axes (NLPID slots, or the ESO in the observer
        slots).
    px, py : float64[16]
        Parameter blocks of the two axes (outputs in m/s^2): NLPIDUnit or
        PositionADRCAxis order, as ``ctrl``.
    T : float
        Period, s.
    g : float
        Gravity, m/s^2.
    tilt_max : float
        Tilt limit, rad.
    ff : bool
        Feed the reference's velocity and acceleration forward (module
        docstring).
    aux : float64[7]
        The loop's block of the controller state (:data:`POS_AUX_STRIDE`
        slots: tilt saturation directions of x and y at the last period; x
        references at k-1, k-2; y references at k-1, k-2; samples seen),
        updated in place.
    ctrl : int
        The x-y controller (:data:`iadrc.vocab.POSITION_CONTROLLERS` code).
    mode : int
        The ESO discretisation of the ADRC x-y (``[options] observer``).
    flat : bool
        The differential-flatness feedforward (module docstring; needs ``ff``).
    faux : float64[8]
        The flatness block of the controller state (:data:`FLAT_STRIDE` slots),
        updated in place; its last two slots receive phi_d', theta_d' (rad/s).
    drag : float64[2]
        The vehicle's x-y drag per unit mass, linear (1/s) and quadratic (1/m)
        (:func:`iadrc.control.builder.xy_drag`; zeros: none), added with ``ff``.

    Returns
    -------
    (float, float, float, float)
        ``(a_x, a_y, phi_d, theta_d)``.
    """
    if flat:
        _flat_history(ref, aux, faux, T, g, x[8])
    x1, x2, x3, y1, y2, y3 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dfx, dfy = 0.0, 0.0
    if ctrl == POSCTRL_ADRC:
        vx, axf, vy, ayf = 0.0, 0.0, 0.0, 0.0
        if ff:
            vx, axf, vy, ayf = _xy_reference_rates(ref, aux, T)
            dfx, dfy = _drag_of(vx, vy, drag)
        ax, x1, x2, x3 = adrc_axis(ref[0], x[0], vx, axf + dfx, sx[S_Z:S_Z + 3], px, T, mode)
        ay, y1, y2, y3 = adrc_axis(ref[1], x[1], vy, ayf + dfy, sy[S_Z:S_Z + 3], py, T, mode)
    elif ff:
        vx, axf, vy, ayf = _xy_reference_rates(ref, aux, T)
        dfx, dfy = _drag_of(vx, vy, drag)
        axf, ayf = axf + dfx, ayf + dfy
        ux, uy, _ = ned_velocity(x[3], x[4], x[5], math.sin(x[6]), math.cos(x[6]),
                                 math.sin(x[7]), math.cos(x[7]), math.sin(x[8]),
                                 math.cos(x[8]))
        _, ax = pid_step_aw(True, ref[0], x[0], sx, px, T, DERIV_GIVEN, axf,
                            aux[_HX], vx - ux)
        _, ay = pid_step_aw(True, ref[1], x[1], sy, py, T, DERIV_GIVEN, ayf,
                            aux[_HY], vy - uy)
    else:
        # the derivative acts on the error (not the measurement, whatever the
        # attitude PIDs' ``pid_derivative``), so that a moving position
        # reference feeds its velocity forward
        _, ax = pid_step_aw(True, ref[0], x[0], sx, px, T, DERIV_ERROR, 0.0, aux[_HX], 0.0)
        _, ay = pid_step_aw(True, ref[1], x[1], sy, py, T, DERIV_ERROR, 0.0, aux[_HY], 0.0)
    if flat:
        _, azf = reference_rates(ref[2], faux[_FZ1], faux[_FZ2], int(faux[_FN]), T)
        az = _path_only(-azf, FLAT_AZ_MAX * g)
        phi_d, theta_d, dax, day = flat_tilt(ax, ay, az, x[8], g, tilt_max)
        if abs(phi_d) >= tilt_max:
            faux[_FDPHI] = 0.0          # held at the limit: no rate to follow
        if abs(theta_d) >= tilt_max:
            faux[_FDTH] = 0.0
        faux[_FZ2] = faux[_FZ1]
        faux[_FZ1] = ref[2]
        faux[_FN] = float(min(int(faux[_FN]) + 1, 3))
    else:
        phi_d, theta_d = tilt_from_acceleration(ax, ay, x[8], g, tilt_max)
        dax, day = tilt_removed(ax, ay, x[8], g, tilt_max)
    if ctrl == POSCTRL_ADRC:
        # the observer is told the drag the feedforward answers (the known part of the
        # disturbance): it estimates the rest, so the drag is not answered twice
        leso_advance(sx[S_Z:S_Z + 3], x1, x2, x3, x[0], ax - dax - dfx / px[X_B0], px[X_WO], T,
                     px[X_B0], mode)
        leso_advance(sy[S_Z:S_Z + 3], y1, y2, y3, x[1], ay - day - dfy / py[X_B0], py[X_WO], T,
                     py[X_B0], mode)
    hx, hy = _directions(dax, day)
    aux[_HX] = hx
    aux[_HY] = hy
    ref[3] = phi_d
    ref[4] = theta_d
    return ax, ay, phi_d, theta_d
