"""Wrench desaturation against the rotor limits: the controller's "priority" mixer.

The plant's mixer, eq. (1) (:func:`iadrc.model.mix_kernel`), maps the rotor
speeds squared s_i = Omega_i^2 to the wrench::

    f_t = b (s1 + s2 + s3 + s4),  tau_x = b l (s3 - s1),  tau_y = b l (s4 - s2),
    tau_z = d (s2 + s4 - s1 - s3)

With a = f_t/b, X = tau_x/(b l), Y = tau_y/(b l), Z = tau_z/d (all in
rad^2/s^2) its inverse splits into the pairs (1, 3) and (2, 4)::

    s1 = (a - Z)/4 - X/2,  s3 = (a - Z)/4 + X/2,
    s2 = (a + Z)/4 - Y/2,  s4 = (a + Z)/4 + Y/2

and a wrench is achievable when every s_i lies in [lo, hi] = [omega_min^2,
omega_max^2] (omega_max may be inf; lo >= 0 always: a rotor cannot push a
negative speed squared). A plant that clips each rotor on its own turns an
infeasible wrench into one with the wrong torque direction. :func:`desaturate`
(kernel :func:`desaturate_kernel`) instead reduces the wrench in priority
order, as PX4's sequential desaturation does:

1. roll/pitch: if max(|X|, |Y|) > hi - lo (no collective can hold that
   difference), X and Y are scaled by one common factor so that
   max(|X|, |Y|) = hi - lo: the torque direction is kept;
2. collective: pair (1, 3) is feasible for (a - Z)/4 in [lo + |X|/2,
   hi - |X|/2] and pair (2, 4) for (a + Z)/4 in [lo + |Y|/2, hi - |Y|/2].
   With Z = 0 (no yaw requested) a/4 is clipped into the intersection
   [lo + M/2, hi - M/2], M = max(|X|, |Y|). With a yaw request Z_r the yaw
   may be anything between 0 and Z_r, and a is clipped into the range that
   some such Z makes feasible: ``a <= max over Z of min(4 hi - 2|X| + Z,
   4 hi - 2|Y| - Z)``, reached at Z = clip(|X| - |Y|, [0, Z_r]), and ``a >=
   min over Z of max(4 lo + 2|X| + Z, 4 lo + 2|Y| - Z)``, reached at
   Z = clip(|Y| - |X|, [0, Z_r]) (for Z_r = 0 this is the interval above).
   So a wrench that is feasible only thanks to its yaw keeps its thrust
   (taking Z = 0 here, as a literal PX4 reading would, cut the thrust of such
   an achievable wrench);
3. yaw: with that a, Z is clipped into the interval where both pairs stay
   feasible, ``[max(a - 4 hi + 2|X|, 4 lo + 2|Y| - a), min(a - 4 lo - 2|X|,
   4 hi - 2|Y| - a)]``; after step 2 it meets [0, Z_r] (contains 0 when
   Z_r = 0), so the yaw returned lies between 0 and the one requested.

A channel that no step changes is returned bit for bit (an achievable wrench
passes unchanged). NaN entries pass through (the simulator reports them).

:func:`clip_rotors_kernel` is the plant's own per-rotor clipping
(:func:`iadrc.model.unmix_kernel` then :func:`~iadrc.model.mix_kernel`), which
the controller uses as its model of the applied wrench when it does not
desaturate (``mixer = "none"``, ``observer_input = "applied"`` or
``anti_windup = "clamp"``); like the simulator it clips only when a bound is
active (omega_min > 0 or a finite omega_max).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import validate
from ..params import N_PLANT, QuadrotorParams
from .layout import KERNEL

__all__ = ["MIXER_FLAGS", "FLAG_ROLL_PITCH", "FLAG_COLLECTIVE", "FLAG_YAW",
           "desaturate_kernel", "clip_rotors_kernel", "desaturate", "clip_rotors"]

#: Names of the flags :func:`desaturate` returns, in order.
MIXER_FLAGS = ("roll_pitch", "collective", "yaw")
#: Bits of the integer flags of :func:`desaturate_kernel`.
FLAG_ROLL_PITCH = 1
FLAG_COLLECTIVE = 2
FLAG_YAW = 4


@njit(**KERNEL, inline="always")
def desaturate_kernel(w, p, o):  # pragma: no cover - compiled
    """Desaturate the wrench ``w[0:4]`` in place (module docstring, steps 1-3).

    Parameters
    ----------
    w : float64[>=4]
        ``[f_t, tau_x, tau_y, tau_z]`` in N and N m; overwritten with the
        achievable wrench.
    p : float64[:]
        Holds the plant vector ``[m, g, Ix, Iy, Iz, b, d, l, omega_min,
        omega_max]`` at ``p[o:o + 10]`` (a parameter row with o = PLANT_OFF, or a
        plant vector with o = 0).
    o : int
        Offset of the plant vector in ``p``.

    Returns
    -------
    int
        Sum of :data:`FLAG_ROLL_PITCH`, :data:`FLAG_COLLECTIVE`, :data:`FLAG_YAW`
        for the steps that changed the wrench.
    """
    b = p[o + 5]
    bl = b * p[o + 7]
    d = p[o + 6]
    lo = p[o + 8] * p[o + 8]
    hi = p[o + 9] * p[o + 9]
    a = w[0] / b
    xx = w[1] / bl
    yy = w[2] / bl
    zz = w[3] / d
    ax = abs(xx)
    ay = abs(yy)
    span = hi - lo
    flags = 0
    big = max(ax, ay)
    if big > span:
        k = span / big
        if ax >= ay:
            xx = math.copysign(span, xx)
            yy = yy * k
        else:
            yy = math.copysign(span, yy)
            xx = xx * k
        ax = abs(xx)
        ay = abs(yy)
        w[1] = bl * xx
        w[2] = bl * yy
        flags += 1
    z0 = min(zz, 0.0)
    z1 = max(zz, 0.0)
    zc = min(max(ax - ay, z0), z1)
    ahi = min(4.0 * hi - 2.0 * ax + zc, 4.0 * hi - 2.0 * ay - zc)
    zc = min(max(ay - ax, z0), z1)
    alo = max(4.0 * lo + 2.0 * ax + zc, 4.0 * lo + 2.0 * ay - zc)
    if a < alo:
        a = alo
        w[0] = b * a
        flags += 2
    elif a > ahi:
        a = ahi
        w[0] = b * a
        flags += 2
    zlo = max(a - 4.0 * hi + 2.0 * ax, 4.0 * lo + 2.0 * ay - a)
    zhi = min(a - 4.0 * lo - 2.0 * ax, 4.0 * hi - 2.0 * ay - a)
    if zz > zhi:
        w[3] = d * zhi
        flags += 4
    elif zz < zlo:
        w[3] = d * zlo
        flags += 4
    return flags


@njit(**KERNEL, inline="always")
def clip_rotors_kernel(w, p, o):  # pragma: no cover - compiled
    """The plant's per-rotor clipping of the wrench ``w[0:4]``, in place.

    Each s_i of the inverse of eq. (1) is clipped to [omega_min^2,
    omega_max^2] and the wrench recomputed by eq. (1), only when a bound is
    active (omega_min > 0 or omega_max finite) and a rotor is out of bounds;
    otherwise ``w`` is left as it is.

    Parameters
    ----------
    w : float64[>=4]
        Wrench, N and N m, overwritten.
    p : float64[:]
        Holds the plant vector at ``p[o:o + 10]``.
    o : int
        Offset of the plant vector.

    Returns
    -------
    int
        Number of clipped rotors.
    """
    if not (p[o + 8] > 0.0 or p[o + 9] < math.inf):
        return 0
    b = p[o + 5]
    bl = b * p[o + 7]
    d = p[o + 6]
    lo = p[o + 8] * p[o + 8]
    hi = p[o + 9] * p[o + 9]
    a = w[0] / b
    xx = w[1] / bl
    yy = w[2] / bl
    zz = w[3] / d
    s1 = 0.25 * (a - zz) - 0.5 * xx
    s3 = 0.25 * (a - zz) + 0.5 * xx
    s2 = 0.25 * (a + zz) - 0.5 * yy
    s4 = 0.25 * (a + zz) + 0.5 * yy
    c1 = min(max(s1, lo), hi)
    c2 = min(max(s2, lo), hi)
    c3 = min(max(s3, lo), hi)
    c4 = min(max(s4, lo), hi)
    n = int(c1 != s1) + int(c2 != s2) + int(c3 != s3) + int(c4 != s4)
    if n > 0:
        w[0] = b * (c1 + c2 + c3 + c4)
        w[1] = bl * (c3 - c1)
        w[2] = bl * (c4 - c2)
        w[3] = d * (c2 + c4 - c1 - c3)
    return n


@njit(**KERNEL)
def _desaturate_batch(ws, ps, flags):  # pragma: no cover - compiled
    for i in range(ws.shape[0]):
        f = desaturate_kernel(ws[i], ps[i], 0)
        flags[i, 0] = (f & FLAG_ROLL_PITCH) != 0
        flags[i, 1] = (f & FLAG_COLLECTIVE) != 0
        flags[i, 2] = (f & FLAG_YAW) != 0


@njit(**KERNEL)
def _clip_batch(ws, ps, n):  # pragma: no cover - compiled
    for i in range(ws.shape[0]):
        n[i] = clip_rotors_kernel(ws[i], ps[i], 0)


def _inputs(wrench: np.ndarray, params: QuadrotorParams | np.ndarray
            ) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
    w = validate.real_array("wrench", wrench)
    if w.ndim == 0 or w.shape[-1] != 4:
        raise ValueError(f"wrench must have shape (..., 4), got shape {w.shape}")
    p = params.to_array() if isinstance(params, QuadrotorParams) else validate.real_array(
        "params", params)
    if p.ndim == 0 or p.shape[-1] != N_PLANT:
        raise ValueError(f"params must be a QuadrotorParams or an array of shape "
                         f"(..., {N_PLANT}), got shape {p.shape}")
    lead = np.broadcast_shapes(w.shape[:-1], p.shape[:-1])
    ws = np.ascontiguousarray(np.broadcast_to(w, lead + (4,)).reshape(-1, 4)).copy()
    ps = np.ascontiguousarray(np.broadcast_to(p, lead + (N_PLANT,)).reshape(-1, N_PLANT))
    return lead, ws, ps


def desaturate(wrench: np.ndarray, params: QuadrotorParams | np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """Desaturate wrenches against the rotor limits (roll/pitch, collective, yaw).

    Parameters
    ----------
    wrench : array_like, shape (..., 4)
        Requested ``[f_t, tau_x, tau_y, tau_z]`` in N and N m.
    params : QuadrotorParams or array_like, shape (..., 10)
        Plant model: b (N s^2), d (N m s^2), l (m), omega_min, omega_max (rad/s;
        ``inf`` or ``None`` for no ceiling). Leading shapes broadcast.

    Returns
    -------
    wrench_out : numpy.ndarray, shape (broadcast leading shape, 4)
        The achievable wrench: every rotor speed squared of the inverse of
        eq. (1) lies in [omega_min^2, omega_max^2] (up to rounding). Channels
        no step changed are the input values bit for bit.
    flags : numpy.ndarray of bool, shape (broadcast leading shape, 3)
        Which steps reduced the wrench, in the order of :data:`MIXER_FLAGS`:
        roll/pitch scaled, collective clipped, yaw clipped.

    Notes
    -----
    The algorithm and its equations are in :mod:`iadrc.control.mixer`.
    """
    lead, ws, ps = _inputs(wrench, params)
    flags = np.zeros((ws.shape[0], 3), dtype=np.bool_)
    _desaturate_batch(ws, ps, flags)
    return ws.reshape(lead + (4,)), flags.reshape(lead + (3,))


def clip_rotors(wrench: np.ndarray, params: QuadrotorParams | np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """The wrench after independent per-rotor clipping (the plant without desaturation).

    Parameters
    ----------
    wrench : array_like, shape (..., 4)
        ``[f_t, tau_x, tau_y, tau_z]``, N and N m.
    params : QuadrotorParams or array_like, shape (..., 10)
        Plant model; with omega_min = 0 and omega_max = inf nothing is clipped
        (the ideal actuators of the paper, as in the simulator).

    Returns
    -------
    wrench_out : numpy.ndarray, shape (broadcast leading shape, 4)
        Eq. (1) of the clipped rotor speeds squared (the input where none clipped).
    n_clipped : numpy.ndarray of int, shape (broadcast leading shape,)
        Number of clipped rotors.
    """
    lead, ws, ps = _inputs(wrench, params)
    n = np.zeros(ws.shape[0], dtype=np.int64)
    _clip_batch(ws, ps, n)
    return ws.reshape(lead + (4,)), n.reshape(lead)
