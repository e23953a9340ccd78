"""The 6-DoF quadrotor: rigid-body derivatives (eq. 2) and rotor mixing (eq. 1).

State layout (length 12), NED earth frame, Z-Y-X Euler angles::

    x = [x, y, z, u, v, w, phi, theta, psi, p, q, r]
         m  m  m  m/s m/s m/s rad rad rad rad/s rad/s rad/s

``(x, y, z)`` is the position in the earth frame (z down), ``(u, v, w)`` the
velocity in the body frame, ``(p, q, r)`` the body rates. The control wrench is
``[f_t, tau_x, tau_y, tau_z]`` (N, N m) and the wind disturbance
``[f_wx, f_wy, f_wz, tau_wx, tau_wy, tau_wz]`` (N, N m), both in the body frame.

The compiled kernels :func:`derivatives_kernel`, :func:`mix_kernel` and
:func:`unmix_kernel` are the only implementations of eqs. (1)-(2); the public
functions below and the simulator both call them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import (
    _jitcache,  # noqa: F401  (the package-wide cache stamp, before any @njit)
    validate,
)
from .params import N_PLANT, QuadrotorParams
from .vocab import DISTURBANCE_NAMES, STATE_NAMES, WRENCH_NAMES

__all__ = [
    "STATE_NAMES",
    "WRENCH_NAMES",
    "DISTURBANCE_NAMES",
    "derivatives",
    "thrust_ned",
    "rotor_speeds_to_wrench",
    "wrench_to_rotor_speeds",
    "derivatives_kernel",
    "mix_kernel",
    "mix_effective_kernel",
    "unmix_kernel",
    "derivatives_trig_kernel",
    "ned_velocity",
    "shifted_sincos",
]



@njit(cache=True, error_model="numpy")
def derivatives_kernel(x, wrench, p, dist, out):  # pragma: no cover - compiled
    """Eq. (2) with its two misprints corrected; writes dx/dt into ``out``.

    Corrections against the printed paper (both follow from the Z-Y-X rotation
    matrix and the Euler-rate relation of the standard Newton-Euler model):

    * (2.b): the v coefficient of y-dot is ``c(phi)c(psi) + s(phi)s(psi)s(theta)``
      (printed ``c(phi)s(psi) + ...``);
    * (2.f): psi-dot is ``s(phi)/c(theta) q + c(phi)/c(theta) r``
      (printed ``... + c(theta)/c(phi) r``).

    Parameters
    ----------
    x : float64[12]
        State, see the module docstring.
    wrench : float64[4]
        ``[f_t, tau_x, tau_y, tau_z]``, N and N m.
    p : float64[10]
        Plant vector laid out as :data:`iadrc.params.PARAM_INDEX`.
    dist : float64[6]
        Wind forces (N) and torques (N m) in the body frame.
    out : float64[12]
        Receives the state derivative.
    """
    derivatives_trig_kernel(
        x, math.sin(x[6]), math.cos(x[6]), math.sin(x[7]), math.cos(x[7]),
        math.sin(x[8]), math.cos(x[8]), wrench, p, dist, out,
    )


@njit(cache=True, error_model="numpy", inline="always")
def ned_velocity(u, v, w, sph, cph, sth, cth, sps, cps):  # pragma: no cover - compiled
    """Eq. (2.a)-(2.c): the NED velocity of the body-frame velocity (Z-Y-X rotation).

    Parameters
    ----------
    u, v, w : float
        Body-frame velocity, m/s.
    sph, cph, sth, cth, sps, cps : float
        sin/cos of phi, theta, psi.

    Returns
    -------
    (float, float, float)
        ``(x', y', z')``, NED, m/s.
    """
    return (cps * cth * u + (cps * sph * sth - cph * sps) * v + (sph * sps + cph * cps * sth) * w,
            cth * sps * u + (cph * cps + sph * sps * sth) * v + (cph * sps * sth - cps * sph) * w,
            -sth * u + cth * sph * v + cph * cth * w)


@njit(cache=True, error_model="numpy")
def derivatives_trig_kernel(x, sph, cph, sth, cth, sps, cps, wrench, p, dist, out):  # noqa: E501  # pragma: no cover
    """Eq. (2) given the sines and cosines of the Euler angles of ``x``.

    :func:`derivatives_kernel` calls it with libm's values; the RK4 loop
    (:func:`iadrc.sim.engine.rk4_hold`) passes values shifted by
    :func:`shifted_sincos` for its intermediate stages, which saves most of the
    trigonometric work. Arguments as :func:`derivatives_kernel`, plus
    ``sph, cph, sth, cth, sps, cps`` = sin/cos of phi, theta, psi.
    """
    m = p[0]
    g = p[1]
    ix = p[2]
    iy = p[3]
    iz = p[4]
    u = x[3]
    v = x[4]
    w = x[5]
    pr = x[9]
    q = x[10]
    r = x[11]
    inv_m = 1.0 / m
    inv_cth = 1.0 / cth
    # (2.a)-(2.c): earth-frame position rates and body-frame accelerations
    xd, yd, zd = ned_velocity(u, v, w, sph, cph, sth, cth, sps, cps)
    out[0] = xd
    out[1] = yd
    out[2] = zd
    out[3] = r * v - q * w - g * sth + dist[0] * inv_m
    out[4] = -r * u + pr * w + g * sph * cth + dist[1] * inv_m
    out[5] = q * u - pr * v + g * cth * cph + (dist[2] - wrench[0]) * inv_m
    # (2.d)-(2.f): Euler-angle rates and body-rate dynamics
    out[6] = pr + (sph * q + cph * r) * sth * inv_cth
    out[7] = cph * q - sph * r
    out[8] = (sph * q + cph * r) * inv_cth
    out[9] = (iy - iz) / ix * r * q + (wrench[1] + dist[3]) / ix
    out[10] = (iz - ix) / iy * pr * r + (wrench[2] + dist[4]) / iy
    out[11] = (ix - iy) / iz * pr * q + (wrench[3] + dist[5]) / iz


# |delta| up to which shifted_sincos uses its series (truncation below 1e-20)
_SHIFT_MAX = 0.01


@njit(cache=True, error_model="numpy", inline="always")
def shifted_sincos(s, c, a, delta):  # pragma: no cover - compiled
    """``(sin(a + delta), cos(a + delta))`` from ``s = sin a``, ``c = cos a``.

    For |delta| <= 0.01 rad (an RK4 stage moves an angle by far less) the
    angle-addition formulas with Taylor series of sin(delta) to delta^7 and
    cos(delta) to delta^6 are exact to rounding; larger shifts use libm.
    """
    if abs(delta) > _SHIFT_MAX:
        return math.sin(a + delta), math.cos(a + delta)
    d2 = delta * delta
    sd = delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)))
    cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0))
    return s * cd + c * sd, c * cd - s * sd


@njit(cache=True, inline="always")
def _mix_squares(s1, s2, s3, s4, p, out):  # pragma: no cover - compiled
    """Eq. (1) from the rotors' effective speeds squared ``s_i`` (rad^2/s^2) into ``out``."""
    b = p[5]
    d = p[6]
    bl = b * p[7]
    out[0] = b * (s1 + s2 + s3 + s4)
    out[1] = bl * (s3 - s1)
    out[2] = bl * (s4 - s2)
    out[3] = d * (s2 + s4 - s1 - s3)


@njit(cache=True)
def mix_kernel(omega, p, out):  # pragma: no cover - compiled
    """Eq. (1): rotor speeds (rad/s, float64[4]) to wrench ``out`` (float64[4])."""
    _mix_squares(omega[0] * omega[0], omega[1] * omega[1], omega[2] * omega[2],
                 omega[3] * omega[3], p, out)


@njit(cache=True)
def mix_effective_kernel(omega, eff, p, out):  # pragma: no cover - compiled
    """Eq. (1) with each rotor's thrust and drag torque scaled by its effectiveness.

    Parameters
    ----------
    omega : float64[4]
        Rotor speeds, rad/s.
    eff : float64[4]
        Effectiveness of each rotor in (0, 1]: the fraction of ``b`` and ``d``
        it still has (1 = healthy; a loss-of-effectiveness fault lowers it).
    p : float64[10]
        Plant vector (uses b, d, l).
    out : float64[4]
        Receives ``[f_t, tau_x, tau_y, tau_z]``, N and N m.
    """
    _mix_squares(eff[0] * (omega[0] * omega[0]), eff[1] * (omega[1] * omega[1]),
                 eff[2] * (omega[2] * omega[2]), eff[3] * (omega[3] * omega[3]), p, out)


@njit(cache=True)
def unmix_kernel(wrench, p, omega_out, saturated):  # pragma: no cover - compiled
    """Inverse of eq. (1) with clipping to the rotor-speed bounds.

    Solves eq. (1) for the speeds squared, clips each to
    ``[omega_min^2, omega_max^2]`` (at least 0), and returns the speeds.

    Parameters
    ----------
    wrench : float64[4]
        Requested ``[f_t, tau_x, tau_y, tau_z]``.
    p : float64[10]
        Plant vector (uses b, d, l, omega_min, omega_max).
    omega_out : float64[4]
        Receives the rotor speeds, rad/s.
    saturated : bool[4]
        Receives True for each rotor whose speed was clipped.

    Returns
    -------
    int
        Number of saturated rotors.
    """
    a = wrench[0] / p[5]
    xx = wrench[1] / (p[5] * p[7])
    yy = wrench[2] / (p[5] * p[7])
    zz = wrench[3] / p[6]
    lo = p[8] * p[8]
    hi = p[9] * p[9]
    s0 = 0.25 * (a - zz) - 0.5 * xx
    s2 = 0.25 * (a - zz) + 0.5 * xx
    s1 = 0.25 * (a + zz) - 0.5 * yy
    s3 = 0.25 * (a + zz) + 0.5 * yy
    n = 0
    for i, s in enumerate((s0, s1, s2, s3)):
        c = s
        if c < lo:
            c = lo
        if c > hi:
            c = hi
        saturated[i] = c != s
        if c != s:
            n += 1
        omega_out[i] = math.sqrt(c)
    return n


@njit(cache=True)
def _derivatives_batch(xs, ws, ps, ds, out):  # pragma: no cover - compiled
    for i in range(xs.shape[0]):
        derivatives_kernel(xs[i], ws[i], ps[i], ds[i], out[i])


@njit(cache=True, error_model="numpy")
def _thrust_ned(f, ang, out):  # pragma: no cover - compiled
    for i in range(f.shape[0]):
        a = ang[i]
        fx, fy, fz = ned_velocity(0.0, 0.0, -f[i], math.sin(a[0]), math.cos(a[0]),
                                  math.sin(a[1]), math.cos(a[1]), math.sin(a[2]),
                                  math.cos(a[2]))
        out[i, 0] = fx
        out[i, 1] = fy
        out[i, 2] = fz


def thrust_ned(f_t: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """The thrust force in the NED frame: R(phi, theta, psi) [0, 0, -f_t] (eq. 2).

    Parameters
    ----------
    f_t : array_like, shape (...)
        Total thrust, N (along -z of the body).
    angles : array_like, shape (..., 3)
        Euler angles ``[phi, theta, psi]``, rad.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        ``[F_x, F_y, F_z]`` in N, NED (the rotation of :func:`ned_velocity`).
    """
    f = validate.real_array("f_t", f_t)
    ang = validate.real_array("angles", angles)
    shape = np.broadcast_shapes(f.shape, ang.shape[:-1])
    ff = np.ascontiguousarray(np.broadcast_to(f, shape)).reshape(-1)
    aa = np.ascontiguousarray(np.broadcast_to(ang, (*shape, 3))).reshape(-1, 3)
    out = np.empty((ff.shape[0], 3))
    _thrust_ned(ff, aa, out)
    return out.reshape(*shape, 3)


def _plant_array(params: QuadrotorParams | np.ndarray) -> np.ndarray:
    if isinstance(params, QuadrotorParams):
        return params.to_array()
    arr = validate.real_array("params", params)
    if arr.shape[-1:] != (N_PLANT,):
        raise ValueError(
            f"params must be a QuadrotorParams or an array of shape (..., {N_PLANT}), "
            f"got shape {arr.shape}"
        )
    return arr


def _broadcast(*arrays_and_widths: tuple[np.ndarray, int]) -> tuple[tuple[int, ...], list]:
    lead = np.broadcast_shapes(*(a.shape[:-1] for a, _ in arrays_and_widths))
    out = []
    for a, width in arrays_and_widths:
        b = np.broadcast_to(a, lead + (width,)).reshape(-1, width)
        out.append(np.ascontiguousarray(b, dtype=np.float64))
    return lead, out


def _check_last(name: str, arr: np.ndarray, width: int) -> np.ndarray:
    arr = validate.real_array(name, arr)
    if arr.ndim == 0 or arr.shape[-1] != width:
        raise ValueError(f"{name} must have shape (..., {width}), got shape {arr.shape}")
    return arr


def derivatives(
    x: np.ndarray,
    wrench: np.ndarray,
    params: QuadrotorParams | np.ndarray,
    disturbance: np.ndarray | None = None,
) -> np.ndarray:
    """State derivative of the quadrotor, eq. (2) (misprints corrected).

    Parameters
    ----------
    x : array_like, shape (..., 12)
        State ``[x, y, z, u, v, w, phi, theta, psi, p, q, r]`` (m, m/s, rad, rad/s).
    wrench : array_like, shape (..., 4)
        ``[f_t, tau_x, tau_y, tau_z]`` in N and N m.
    params : QuadrotorParams or array_like, shape (..., 10)
        Plant parameters.
    disturbance : array_like, shape (..., 6), optional
        Wind ``[f_wx, f_wy, f_wz, tau_wx, tau_wy, tau_wz]`` in N and N m (body
        frame); zero when omitted.

    Returns
    -------
    numpy.ndarray, shape (broadcast leading shape, 12)
        ``dx/dt``. Leading batch shapes broadcast against each other.
    """
    x = _check_last("x", x, 12)
    wrench = _check_last("wrench", wrench, 4)
    p = _plant_array(params)
    d = np.zeros(6) if disturbance is None else _check_last("disturbance", disturbance, 6)
    lead, (xs, ws, ps, ds) = _broadcast((x, 12), (wrench, 4), (p, N_PLANT), (d, 6))
    out = np.empty_like(xs)
    _derivatives_batch(xs, ws, ps, ds, out)
    return out.reshape(lead + (12,))


@njit(cache=True)
def _mix_batch(om, ps, out):  # pragma: no cover - compiled
    for i in range(om.shape[0]):
        mix_kernel(om[i], ps[i], out[i])


@njit(cache=True)
def _unmix_batch(ws, ps, om, sat):  # pragma: no cover - compiled
    for i in range(ws.shape[0]):
        unmix_kernel(ws[i], ps[i], om[i], sat[i])


def rotor_speeds_to_wrench(
    omega: np.ndarray, params: QuadrotorParams | np.ndarray
) -> np.ndarray:
    """Eq. (1): rotor speeds to the control wrench.

    Parameters
    ----------
    omega : array_like, shape (..., 4)
        Rotor speeds ``[Omega_1, ..., Omega_4]`` in rad/s.
    params : QuadrotorParams or array_like, shape (..., 10)

    Returns
    -------
    numpy.ndarray, shape (..., 4)
        ``[f_t, tau_x, tau_y, tau_z]`` in N and N m.
    """
    omega = _check_last("omega", omega, 4)
    lead, (om, ps) = _broadcast((omega, 4), (_plant_array(params), N_PLANT))
    out = np.empty_like(om)
    _mix_batch(om, ps, out)
    return out.reshape(lead + (4,))


def wrench_to_rotor_speeds(
    wrench: np.ndarray, params: QuadrotorParams | np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of eq. (1), clipped to the rotor-speed bounds.

    Where the wrench needs a negative speed squared, or a speed outside
    ``[omega_min, omega_max]``, that rotor is clipped and reported.

    Parameters
    ----------
    wrench : array_like, shape (..., 4)
        ``[f_t, tau_x, tau_y, tau_z]`` in N and N m.
    params : QuadrotorParams or array_like, shape (..., 10)

    Returns
    -------
    omega : numpy.ndarray, shape (..., 4)
        Rotor speeds in rad/s (after clipping).
    saturated : numpy.ndarray of bool, shape (..., 4)
        True for each rotor that was clipped.
    """
    wrench = _check_last("wrench", wrench, 4)
    lead, (ws, ps) = _broadcast((wrench, 4), (_plant_array(params), N_PLANT))
    om = np.empty_like(ws)
    sat = np.zeros(ws.shape, dtype=np.bool_)
    _unmix_batch(ws, ps, om, sat)
    return om.reshape(lead + (4,)), sat.reshape(lead + (4,))
