"""Stability of the IADRC units: Theorems 1-2 and the sampled-data closed loop.

Three checks per unit (z, phi, theta, psi) of a preset, at the control period T:

1. **Theorem 1 (LESO, eq. 4).** The observer error polynomial
   ``s^3 + beta1 s^2 + beta2 s + beta3`` with ``beta = (3 w_o, 3 w_o^2, w_o^3)``
   is Hurwitz iff (Routh-Hurwitz) ``beta1, beta2, beta3 > 0`` and
   ``beta1 beta2 > beta3``; its roots are all at ``-w_o``. The *discrete*
   observer actually run at T is the one of :mod:`iadrc.control.leso` (the
   zero-order-hold current estimator, poles at ``exp(-w_o T)``, or forward
   Euler, poles at ``1 - w_o T``); its error matrix is obtained from those
   kernels (see *One implementation* below) and its spectral radius reported.
2. **Theorem 2 (closed loop with a perfect observer, eqs. 24-27).** Under A4
   (``alpha_i = 1``) the eq. (5) gains are sector bounded,
   ``g_i in [k_i1, k_i1 + k_i2/2]`` (``k_i1 + k_i2/2`` at small error, ``k_i1``
   at large error), and the error dynamics have the characteristic polynomial
   ``s^2 + g2 s + g1``. It is Hurwitz over the whole sector iff the smallest
   ``g1`` and ``g2`` are positive. Natural frequency ``sqrt(g1)`` and damping
   ``g2 / (2 sqrt(g1))`` are reported at the small-signal gains
   ``kp = k11 + k12/2``, ``kd = k21 + k22/2`` (docs/readings.md#paper-gains) and as
   ranges over the sector.
3. **Discrete linearised closed loop (beyond the paper).** The true plant of
   the unit, a double integrator ``y'' = b U`` with the gain ``b`` of
   :func:`plant_gain` (1/m for z; b l/Ix, b l/Iy, d/Iz for phi, theta, psi),
   discretised with a zero-order hold at T (``scipy.signal.cont2discrete``),
   in loop with the unit's discrete controller with LESO gain ``b0``, the
   small-signal PD law on ``(r1 - z1, r2 - z2)`` with ``r = 0`` and the control
   law ``U = (u0 - z3)/b0`` (or the printed eq. (6), if the preset says so).
   Closed-loop state ``[y, y', zs1, zs2, zs3]`` (plant, stored LESO state),
   5 x 5. A unit is reported **stable** only when this matrix's spectral
   radius is below 1 (and Theorems 1 and 2 hold and the discrete observer is
   stable). The radius at the four corners of the A4 sector (frozen gains) is
   reported too, for information: frozen-gain stability proves nothing for a
   time-varying gain, and with ``alpha_i != 1`` the law is not even sector
   bounded near 0.
4. **Loop margins at hover (information, not in the verdict).** The same
   controller and plant as a loop transfer ``L = C_y P`` (:func:`loop_transfer`)
   and its gain and phase margins (:func:`loop_margins`, computed with
   numpy/scipy in :mod:`iadrc.analysis.loop`).

One implementation
------------------
The discrete observer and controller matrices are not rewritten here: they are
read off the compiled kernels the simulator runs
(:func:`iadrc.control.leso.leso_estimate`, :func:`~iadrc.control.leso.leso_advance`
and :func:`iadrc.control.iadrc.iadrc_step`) by applying them to unit vectors.
With ``r = 0``, a zero ITD state, no output limits, no feed-forward and the
eq. (5) law made exactly linear (``k_i2 = 0``, ``mu_i = 0``, ``alpha_i = 1``,
so ``g_i(e) = k_i1 e``), one controller step is a linear map of the stored
observer state and the measurement, so these probes give it exactly (up to
rounding). Whatever discretisation or law option the kernels implement, this
analysis checks that.

Eigenvalues are computed in the scaled coordinates ``[y, T y', zs1, T zs2,
T^2 zs3]`` (a similarity transform; it leaves them unchanged) so that the
matrix entries are of order 1 even when ``w_o T`` is large.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.signal import cont2discrete

from .. import defaults, validate
from ..control.iadrc import iadrc_step
from ..control.itd import ITD_H_LAMBDA
from ..control.layout import (
    I_A1,
    I_A2,
    I_ALPHA,
    I_B0,
    I_BETA,
    I_GAMMA,
    I_K11,
    I_K21,
    I_R,
    I_UMAX,
    I_UMIN,
    I_WO,
    S_R1,
    S_Z,
    STATE_STRIDE,
    UNIT_STRIDE,
)
from ..control.leso import leso_advance, leso_estimate
from ..errors import config_error
from ..params import QuadrotorParams
from ..presets import Preset, as_preset
from ..vocab import OPTION_CHOICES, UNIT_CHANNELS
from .loop import Margins, feedback_transfer, plant_transfer, stability_margins

__all__ = [
    "LinearUnit",
    "UnitStability",
    "check_preset",
    "check_unit",
    "LINEARISE_PROBE",
    "closed_loop_matrix",
    "controller_maps",
    "controller_matrices",
    "loop_margins",
    "linear_unit",
    "loop_transfer",
    "observer_betas",
    "observer_matrix",
    "pd_ranges",
    "plant_gain",
    "plant_zoh",
    "routh_hurwitz_3",
    "sector_gains",
    "spectral_radius",
]



# ---------------------------------------------------------------------------
# Theorem 1: the continuous observer polynomial
# ---------------------------------------------------------------------------
def observer_betas(omega_o: float) -> tuple[float, float, float]:
    """LESO gains of eq. (4): ``(beta1, beta2, beta3) = (3 w_o, 3 w_o^2, w_o^3)``.

    Parameters
    ----------
    omega_o : float
        Observer bandwidth w_o, rad/s.

    Returns
    -------
    tuple of float
        ``beta1`` (1/s), ``beta2`` (1/s^2), ``beta3`` (1/s^3): the coefficients
        of ``s^3 + beta1 s^2 + beta2 s + beta3 = (s + w_o)^3``.
    """
    w = float(omega_o)
    return 3.0 * w, 3.0 * w * w, w * w * w


def routh_hurwitz_3(beta1: float, beta2: float, beta3: float) -> bool:
    """Routh-Hurwitz test of ``s^3 + beta1 s^2 + beta2 s + beta3`` (Theorem 1).

    Parameters
    ----------
    beta1, beta2, beta3 : float
        Polynomial coefficients (the LESO gains of eq. 4).

    Returns
    -------
    bool
        True iff ``beta1, beta2, beta3 > 0`` and ``beta1 beta2 > beta3``, i.e.
        iff every root has a negative real part.
    """
    return bool(beta1 > 0.0 and beta2 > 0.0 and beta3 > 0.0 and beta1 * beta2 > beta3)


# ---------------------------------------------------------------------------
# Theorem 2: the sector of the eq. (5) gains and the PD polynomial
# ---------------------------------------------------------------------------
def sector_gains(
    k11: float, k12: float, k21: float, k22: float
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Sector of the eq. (5) gains under A4: ``g_i in [k_i1, k_i1 + k_i2/2]``.

    Parameters
    ----------
    k11, k12, k21, k22 : float
        Table 3 gains of the unit (units of y'' per unit of e, resp. of e').

    Returns
    -------
    ((g1_lo, g1_hi), (g2_lo, g2_hi))
        Smallest and largest proportional gain ``g1`` (1/s^2) and derivative
        gain ``g2`` (1/s); the endpoints are sorted, so a negative ``k_i2``
        (outside the preset's rules, allowed here) still gives a valid interval.
    """
    a, b = float(k11), float(k11) + 0.5 * float(k12)
    c, d = float(k21), float(k21) + 0.5 * float(k22)
    return (min(a, b), max(a, b)), (min(c, d), max(c, d))


def _wn_zeta(g1: float, g2: float) -> tuple[float, float]:
    """Natural frequency and damping of ``s^2 + g2 s + g1``.

    ``g1 > 0``: ``(sqrt(g1), g2 / (2 sqrt(g1)))``; ``g1 = 0``: ``(0, inf)``
    (``(0, nan)`` if also ``g2 <= 0``); ``g1 < 0``: ``(nan, nan)``.
    """
    if g1 > 0.0:
        wn = math.sqrt(g1)
        return wn, g2 / (2.0 * wn)
    if g1 == 0.0:
        return 0.0, math.inf if g2 > 0.0 else math.nan
    return math.nan, math.nan


def pd_ranges(k11: float, k12: float, k21: float, k22: float) -> dict[str, float]:
    """Natural frequency and damping of ``s^2 + g2 s + g1`` (Theorem 2, eq. 26).

    Parameters
    ----------
    k11, k12, k21, k22 : float
        Table 3 gains of the unit.

    Returns
    -------
    dict
        ``kp``, ``kd``: small-signal gains ``k11 + k12/2`` (1/s^2), ``k21 + k22/2``
        (1/s); ``wn`` (rad/s), ``zeta``: at the small-signal gains;
        ``wn_min``, ``wn_max`` (rad/s): ``sqrt`` of the sector ends of ``g1``;
        ``zeta_min = g2_lo / (2 sqrt(g1_hi))``, ``zeta_max = g2_hi / (2 sqrt(g1_lo))``:
        the damping range over the sector box; ``hurwitz``: 1.0 if the
        polynomial is Hurwitz over the whole sector (``g1_lo > 0`` and
        ``g2_lo > 0``), else 0.0. Undefined values (``g1 <= 0``) follow
        ``_wn_zeta``: ``wn = 0, zeta = inf`` at ``g1 = 0``, NaN below.
    """
    (g1_lo, g1_hi), (g2_lo, g2_hi) = sector_gains(k11, k12, k21, k22)
    kp = float(k11) + 0.5 * float(k12)
    kd = float(k21) + 0.5 * float(k22)
    wn, zeta = _wn_zeta(kp, kd)
    wn_min, zeta_max = _wn_zeta(g1_lo, g2_hi)
    wn_max, zeta_min = _wn_zeta(g1_hi, g2_lo)
    return {
        "kp": kp,
        "kd": kd,
        "wn": wn,
        "zeta": zeta,
        "wn_min": wn_min,
        "wn_max": wn_max,
        "zeta_min": zeta_min,
        "zeta_max": zeta_max,
        "hurwitz": float(g1_lo > 0.0 and g2_lo > 0.0),
    }


# ---------------------------------------------------------------------------
# the plant of each unit, and its zero-order-hold discretisation
# ---------------------------------------------------------------------------
def plant_gain(unit: str, plant: QuadrotorParams | None = None) -> float:
    """True input gain ``b`` of the unit's double integrator ``y'' = b U`` near hover.

    Parameters
    ----------
    unit : {"z", "phi", "theta", "psi"}
        The unit; its U is as in :mod:`iadrc.control.iadrc` (docs/readings.md#control-signal-units).
    plant : QuadrotorParams, optional
        Plant parameters (default Table A).

    Returns
    -------
    float
        ``1/m`` (z: U = total thrust in N, y = altitude, m/s^2 per N);
        ``b l / Ix`` (phi), ``b l / Iy`` (theta) (U in rad^2/s^2 of rotor speed
        squared, rad/s^2 per rad^2/s^2); ``d / Iz`` (psi).
    """
    p = QuadrotorParams() if plant is None else plant
    gains = {
        "z": 1.0 / p.m,
        "phi": p.b * p.l / p.Ix,
        "theta": p.b * p.l / p.Iy,
        "psi": p.d / p.Iz,
    }
    if unit not in gains:
        raise config_error("unit", unit, f"one of {list(UNIT_CHANNELS)}")
    return gains[unit]


@lru_cache(maxsize=256)
def _plant_zoh_cached(b: float, T: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    a = np.array([[0.0, 1.0], [0.0, 0.0]])
    bb = np.array([[0.0], [b]])
    c = np.array([[1.0, 0.0]])
    d = np.zeros((1, 1))
    phi, gam, _, _, _ = cont2discrete((a, bb, c, d), T, method="zoh")
    phi = np.asarray(phi, dtype=float)
    gam = np.asarray(gam, dtype=float)[:, 0]
    phi.setflags(write=False)
    gam.setflags(write=False)
    return phi, gam


def plant_zoh(b: float, T: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Zero-order-hold discretisation of ``y'' = b U`` at period T.

    Parameters
    ----------
    b : float
        Input gain (see :func:`plant_gain`).
    T : float
        Sampling period, s.

    Returns
    -------
    Phi : ndarray, shape (2, 2)
        ``[[1, T], [0, 1]]`` for the state ``[y, y']``.
    Gamma : ndarray, shape (2,)
        ``b [T^2/2, T]``.
        Both read-only (cached per ``(b, T)``).
    """
    return _plant_zoh_cached(float(b), float(T))


# ---------------------------------------------------------------------------
# the discrete observer and controller, read off the compiled kernels
# ---------------------------------------------------------------------------
def _code(option: str, value: str | int) -> int:
    choices = OPTION_CHOICES[option]
    if isinstance(value, str):
        if value not in choices:
            raise config_error(f"options.{option}", value, f"one of {list(choices)}")
        return choices.index(value)
    if isinstance(value, bool) or value not in range(len(choices)):
        raise config_error(f"options.{option}", value, f"one of {list(choices)}")
    return int(value)


def observer_matrix(omega_o: float, T: float, observer: str | int = "current") -> NDArray:
    """Error matrix of the discrete LESO, from :mod:`iadrc.control.leso`.

    The homogeneous map (``y = 0``, ``U = 0``) of the stored observer state over
    one period, which is also the map of the estimation error.

    Parameters
    ----------
    omega_o : float
        Bandwidth w_o, rad/s.
    T : float
        Period, s.
    observer : {"current", "euler"} or int
        Discretisation (preset ``options.observer``).

    Returns
    -------
    ndarray, shape (3, 3)
        ``Phi (I - L C)`` for the current estimator (eigenvalues
        ``exp(-w_o T)``, triple), ``I + T (A - beta C)`` for forward Euler
        (``1 - w_o T``, triple); units of the stored state ``[y, y', f]``.
    """
    mode = _code("observer", observer)
    wo, T = float(omega_o), float(T)
    out = np.empty((3, 3))
    zs = np.empty(3)
    for j in range(3):
        zs[:] = 0.0
        zs[j] = 1.0
        z1, z2, z3 = leso_estimate(zs, 0.0, wo, T, mode)
        leso_advance(zs, z1, z2, z3, 0.0, 0.0, wo, T, 1.0, mode)
        out[:, j] = zs
    return out


def controller_maps(
    omega_o: float,
    b0: float,
    kp: float,
    kd: float,
    T: float,
    law: str | int = "standard",
    observer: str | int = "current",
) -> tuple[NDArray, NDArray, NDArray, float]:
    """One period of the linearised IADRC unit, read off :func:`iadrc_step`.

    With ``r = 0`` and the linear PD law ``u0 = kp (r1 - z1) + kd (r2 - z2)``::

        U(k)     = Cu . zs(k) + Du y(k)
        zs(k+1)  = Az zs(k) + Bz y(k)

    where ``zs`` is the stored LESO state (see :mod:`iadrc.control.leso`).

    Parameters
    ----------
    omega_o : float
        LESO bandwidth, rad/s.
    b0 : float
        LESO input gain (units of y'' per unit of U).
    kp, kd : float
        PD gains, 1/s^2 and 1/s (units of y'' per unit of e, e').
    T : float
        Period, s.
    law : {"standard", "literal"} or int
        Control law option (eq. 6).
    observer : {"current", "euler"} or int
        LESO discretisation option.

    Returns
    -------
    Az : ndarray, shape (3, 3)
    Bz : ndarray, shape (3,)
    Cu : ndarray, shape (3,)
    Du : float
    """
    law_c = _code("law", law)
    obs_c = _code("observer", observer)
    T = float(T)
    # The ITD is decoupled at r = 0 and a zero state; R = ITD_H_LAMBDA / T keeps it at one
    # sub-step per period whatever T (no work that grows with T).
    p = _linear_block(omega_o, b0, kp, kd, ITD_H_LAMBDA / T, 1.0, 1.0, 1.0)
    cols = np.empty((4, 4))
    s = np.zeros(STATE_STRIDE)
    for j in range(4):
        s[:] = 0.0
        y = 0.0
        if j < 3:
            s[S_Z + j] = 1.0
        else:
            y = 1.0
        out = iadrc_step(0.0, y, s, p, T, 0, law_c, obs_c, 0.0)
        cols[0, j] = out[6]
        cols[1:, j] = s[S_Z : S_Z + 3]
    return cols[1:, :3].copy(), cols[1:, 3].copy(), cols[0, :3].copy(), float(cols[0, 3])


def _linear_block(
    omega_o: float, b0: float, kp: float, kd: float, R: float, alpha: float, beta: float,
    gamma: float,
) -> NDArray:
    """IADRC parameter block with the eq. (5) law made linear: ``g1 = kp e``, ``g2 = kd e'``.

    ``k_i2 = 0``, ``mu_i = 0``, ``alpha_i = 1`` and no output limits; the ITD
    parameters (Table 2) as given.
    """
    p = np.zeros(UNIT_STRIDE)
    p[I_WO] = omega_o
    p[I_B0] = b0
    p[I_R] = R
    p[I_ALPHA] = alpha
    p[I_BETA] = beta
    p[I_GAMMA] = gamma
    p[I_K11] = kp
    p[I_K21] = kd
    p[I_A1] = 1.0
    p[I_A2] = 1.0
    p[I_UMIN] = -math.inf
    p[I_UMAX] = math.inf
    return p


#: Probe amplitude of :func:`controller_matrices` (a power of two: the columns that are
#: linear in the kernels are scaled exactly). Only the ITD's tanh (eq. 3) is not linear; it
#: is odd, so a probe of amplitude h gives its Jacobian with a relative error of order
#: ``(h beta / gamma)^2`` (below 1e-10 for Table 2).
LINEARISE_PROBE = 2.0**-13


def controller_matrices(
    omega_o: float,
    b0: float,
    kp: float,
    kd: float,
    itd: tuple[float, float, float, float],
    T: float,
    law: str | int = "standard",
    observer: str | int = "current",
    itd_form: str | int = "error",
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The whole linearised IADRC unit, reference and measurement in, U out.

    One period of :func:`iadrc_step` (ITD eq. 3, LESO eq. 4, the eq. (5) law at
    the linear gains ``kp``, ``kd`` and the eq. (6) control law), read off the
    kernel by probing it with unit vectors of amplitude :data:`LINEARISE_PROBE`::

        x(k+1) = A x(k) + B [r(k), y(k)]
        U(k)   = C x(k) + D [r(k), y(k)],     x = [r1, r2, zs1, zs2, zs3]

    ``r1, r2`` are the ITD state (docs/readings.md#itd-error-form), ``zs`` the
    stored LESO state (docs/readings.md#observer-discretisation). The ITD's
    ``tanh`` is linearised about zero tracking error (slope ``1/gamma``); every
    other part is exactly linear, and the measurement columns equal
    :func:`controller_maps` (``A[2:, 2:] = Az``, ``B[2:, 1] = Bz``,
    ``C[2:] = Cu``, ``D[1] = Du``). Hover feed-forward and output limits do
    not enter (deviations from hover, unsaturated).

    Parameters
    ----------
    omega_o, b0, kp, kd, T, law, observer
        As for :func:`controller_maps`.
    itd : tuple of float
        ``(R, alpha, beta, gamma)`` of the unit's ITD (Table 2; R in 1/s).
    itd_form : {"error", "literal"} or int
        Eq. (3) reading (preset ``options.itd_form``).

    Returns
    -------
    A : ndarray, shape (5, 5)
    B : ndarray, shape (5, 2)
        Columns: reference r (m or rad), measured output y (m or rad).
    C : ndarray, shape (5,)
    D : ndarray, shape (2,)
        ``D[0] = 0`` (the ITD output used at instant k is its state), ``D[1] = Du``.
    """
    law_c = _code("law", law)
    obs_c = _code("observer", observer)
    itd_c = _code("itd_form", itd_form)
    T = float(T)
    R, alpha, beta, gamma = (float(v) for v in itd)
    p = _linear_block(omega_o, b0, kp, kd, R, alpha, beta, gamma)
    h = LINEARISE_PROBE
    s = np.zeros(STATE_STRIDE)
    cols = np.empty((6, 7))
    for j in range(7):
        s[:] = 0.0
        r = y = 0.0
        if j < 5:
            s[S_R1 + j] = h
        elif j == 5:
            r = h
        else:
            y = h
        out = iadrc_step(r, y, s, p, T, itd_c, law_c, obs_c, 0.0)
        cols[0, j] = out[6] / h
        cols[1:, j] = s[S_R1 : S_Z + 3] / h
    return cols[1:, :5].copy(), cols[1:, 5:].copy(), cols[0, :5].copy(), cols[0, 5:].copy()


def closed_loop_matrix(
    omega_o: float,
    b0: float,
    kp: float,
    kd: float,
    b: float,
    T: float,
    law: str | int = "standard",
    observer: str | int = "current",
    scaled: bool = False,
) -> NDArray:
    """Discrete linearised closed loop of one unit and its plant.

    State ``X(k) = [y, y', zs1, zs2, zs3]`` at instant k, before the controller
    runs; plant ``x(k+1) = Phi x(k) + Gamma U(k)`` (:func:`plant_zoh`),
    controller as :func:`controller_maps`::

        X(k+1) = [[Phi + Gamma Du H,  Gamma Cu],
                  [Bz H,              Az      ]] X(k),   H = [1, 0]

    Parameters
    ----------
    omega_o, b0, kp, kd, T, law, observer
        As for :func:`controller_maps`.
    b : float
        True plant gain (:func:`plant_gain`).
    scaled : bool
        Return the matrix in the coordinates ``[y, T y', zs1, T zs2, T^2 zs3]``
        (same eigenvalues, entries of order 1).

    Returns
    -------
    ndarray, shape (5, 5)
    """
    az, bz, cu, du = controller_maps(omega_o, b0, kp, kd, T, law, observer)
    phi, gam = plant_zoh(b, T)
    a = np.empty((5, 5))
    a[:2, :2] = phi
    a[:2, 0] += gam * du
    a[:2, 2:] = np.outer(gam, cu)
    a[2:, :2] = 0.0
    a[2:, 0] = bz
    a[2:, 2:] = az
    if scaled:
        d = np.array([1.0, T, 1.0, T, T * T])
        a = a * d[:, None] / d[None, :]
    return a


def loop_transfer(
    omega_o: float,
    b0: float,
    kp: float,
    kd: float,
    b: float,
    T: float,
    law: str | int = "standard",
    observer: str | int = "current",
) -> tuple[NDArray, NDArray]:
    """Loop transfer ``L = C_y P`` of one unit at hover, in ``w = z - 1``.

    Parameters
    ----------
    omega_o, b0, kp, kd, b, T, law, observer
        As for :func:`closed_loop_matrix`.

    Returns
    -------
    num, den : ndarray
        Coefficients in descending powers of ``w = z - 1``, both of length 6
        (:mod:`iadrc.analysis.loop`); dimensionless. ``U = -C_y y`` is the
        controller's feedback path (:func:`controller_maps`), ``P`` the ZOH
        plant (:func:`plant_zoh`); ``1 + L = 0`` is the closed loop of
        :func:`closed_loop_matrix`.
    """
    nc, dc = feedback_transfer(*controller_maps(omega_o, b0, kp, kd, T, law, observer))
    phi, gam = plant_zoh(b, T)
    npl, dpl = plant_transfer(phi, gam)
    return np.polymul(nc, npl), np.polymul(dc, dpl)



def loop_margins(
    omega_o: float,
    b0: float,
    kp: float,
    kd: float,
    b: float,
    T: float,
    law: str | int = "standard",
    observer: str | int = "current",
) -> Margins:
    """Gain and phase margins of one unit's loop at hover (:func:`loop_transfer`).

    Parameters
    ----------
    omega_o, b0, kp, kd, b, T, law, observer
        As for :func:`closed_loop_matrix`.

    Returns
    -------
    Margins
        Computed with numpy/scipy by :func:`iadrc.analysis.loop.stability_margins`
        (dense grid and Brent refinement; python-control is not needed).
    """
    return stability_margins(*loop_transfer(omega_o, b0, kp, kd, b, T, law, observer), T)


def _eigvals(a: NDArray) -> NDArray[np.complex128]:
    """Eigenvalues of a stack of square matrices, shape (..., n, n) -> (..., n).

    A matrix with a non-finite entry gets NaN eigenvalues instead of an error.
    """
    ok = np.all(np.isfinite(a), axis=(-2, -1))
    out = np.full(a.shape[:-1], complex(math.nan, math.nan))
    if np.all(ok):
        return np.linalg.eigvals(a).astype(complex)
    if np.any(ok):
        out[ok] = np.linalg.eigvals(a[ok])
    return out


def spectral_radius(a: NDArray) -> float:
    """Largest eigenvalue modulus of a square matrix; ``inf`` if it has a non-finite entry.

    Parameters
    ----------
    a : ndarray, shape (n, n)

    Returns
    -------
    float
        ``max |lambda_i(a)|``; a discrete linear system is asymptotically
        stable iff it is below 1.
    """
    a = np.asarray(a, dtype=float)
    if not np.all(np.isfinite(a)):
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(a))))


# ---------------------------------------------------------------------------
# per-unit verdict
# ---------------------------------------------------------------------------
def _jsonable(v: Any) -> Any:
    """Floats with NaN/inf as None, complex as [re, im], arrays as lists."""
    if isinstance(v, np.ndarray):
        return [_jsonable(x) for x in v.tolist()]
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, complex | np.complexfloating):
        return [_jsonable(float(v.real)), _jsonable(float(v.imag))]
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, float | np.floating):
        f = float(v)
        return f if math.isfinite(f) else None
    return v


@dataclass(frozen=True)
class UnitStability:
    """Stability verdict of one IADRC unit at the period T.

    Attributes
    ----------
    unit : str
        ``z``, ``phi``, ``theta`` or ``psi`` (or a caller's label).
    T : float
        Sampling period, s.
    omega_o, b0, b : float
        LESO bandwidth (rad/s), LESO input gain, true plant gain (:func:`plant_gain`).
    law, observer : str
        Control-law and LESO-discretisation options used.
    observer_beta : tuple of float
        ``(beta1, beta2, beta3)`` of eq. (4).
    routh_hurwitz_ok : bool
        Theorem 1: ``beta1, beta2, beta3 > 0`` and ``beta1 beta2 > beta3``.
    observer_roots : ndarray of complex, shape (3,)
        Roots of ``s^3 + beta1 s^2 + beta2 s + beta3``, rad/s (all ``-w_o``;
        a triple root, so expect numerical splitting of ~1e-5 relative).
    observer_radius : float
        Spectral radius of the discrete LESO error matrix at T
        (:func:`observer_matrix`; ``exp(-w_o T)`` for the current estimator).
        The eigenvalue is triple, so it is computed to about 1e-5 absolute.
    kp, kd : float
        Small-signal gains ``k11 + k12/2`` (1/s^2) and ``k21 + k22/2`` (1/s).
    g1_range, g2_range : tuple of float
        The A4 sectors of ``g1`` and ``g2``.
    controller_hurwitz_ok : bool
        Theorem 2: ``s^2 + g2 s + g1`` Hurwitz over the whole sector.
    controller_roots : ndarray of complex, shape (2,)
        Roots of ``s^2 + kd s + kp``, rad/s.
    wn, zeta : float
        Natural frequency (rad/s) and damping at the small-signal gains.
    wn_min, wn_max, zeta_min, zeta_max : float
        Their ranges over the sector (see :func:`pd_ranges`).
    closed_loop_poles : ndarray of complex, shape (5,)
        Eigenvalues of :func:`closed_loop_matrix` (z-plane).
    closed_loop_radius : float
        Their largest modulus (``inf`` if the matrix is not finite).
    closed_loop_radius_sector : float
        Largest closed-loop radius over the four frozen-gain corners of the
        sector (NaN when not computed). Information only, not in the verdict.
    stable : bool
        ``routh_hurwitz_ok and controller_hurwitz_ok and observer_radius < 1
        and closed_loop_radius < 1``.
    gain_margin_db, phase_margin_deg : float
        Margins (dB, deg) of the loop transfer at hover at the small-signal
        gains (:func:`loop_margins`; the crossover nearest the limit, so the
        gain margin is negative when the phase crossover nearest 0 dB has
        ``|L| > 1``); ``inf`` when there is no crossover (``None`` in JSON),
        NaN when not computed. Information: not in the verdict (a margin is
        meaningful only for a stable loop).
    gain_margin_omega, phase_margin_omega : float
        Their crossover frequencies, rad/s (NaN if none or not computed).
    """

    unit: str
    T: float
    omega_o: float
    b0: float
    b: float
    law: str
    observer: str
    observer_beta: tuple[float, float, float]
    routh_hurwitz_ok: bool
    observer_roots: NDArray[np.complex128] = field(repr=False)
    observer_radius: float
    kp: float
    kd: float
    g1_range: tuple[float, float]
    g2_range: tuple[float, float]
    controller_hurwitz_ok: bool
    controller_roots: NDArray[np.complex128] = field(repr=False)
    wn: float
    zeta: float
    wn_min: float
    wn_max: float
    zeta_min: float
    zeta_max: float
    closed_loop_poles: NDArray[np.complex128] = field(repr=False)
    closed_loop_radius: float
    closed_loop_radius_sector: float
    stable: bool
    gain_margin_db: float = math.nan
    phase_margin_deg: float = math.nan
    gain_margin_omega: float = math.nan
    phase_margin_omega: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe mapping: NaN/inf as ``None``, complex numbers as ``[re, im]``.

        Keys: every attribute; the ones the ``stability --json`` command
        guarantees are ``unit, routh_hurwitz_ok, observer_radius,
        closed_loop_radius, zeta_min, zeta_max, wn_min, wn_max, stable,
        gain_margin_db, phase_margin_deg`` (an infinite margin, no crossover,
        is ``None``).
        """
        return {name: _jsonable(getattr(self, name)) for name in self.__dataclass_fields__}


#: Smallest decay per period, rate x T, at which a discrete verdict is meaningful: the
#: observer's triple pole at exp(-w_o T) is computed to about eps**(1/3) ~ 6e-6.
MIN_RATE_T = 1e-4


def _check_resolution(T: float, omega_o: float, ctrl_roots: np.ndarray) -> None:
    """Refuse a T so small that the spectral radii are within rounding of 1."""
    rates = [abs(omega_o)] + [-r.real for r in ctrl_roots if r.real < 0.0]
    slow = min(rates)
    if 0.0 < slow * T < MIN_RATE_T:
        raise config_error(
            "T", T, f"a control period with T times the slowest loop rate ({slow:.3g} 1/s) of at "
            f"least {MIN_RATE_T:g}, i.e. T >= {MIN_RATE_T / slow:.3g} s: below it the discrete "
            "spectral radii are within rounding of 1 and the verdict is not meaningful")


def check_unit(
    omega_o: float,
    b0: float,
    k11: float,
    k12: float,
    k21: float,
    k22: float,
    b: float,
    T: float = defaults.T,
    *,
    unit: str = "",
    law: str | int = "standard",
    observer: str | int = "current",
    sector: bool = True,
    margins: bool = False,
) -> UnitStability:
    """Theorems 1-2 and the discrete closed-loop check for one unit from raw numbers.

    Parameters
    ----------
    omega_o : float
        LESO bandwidth w_o, rad/s (Table 1).
    b0 : float
        LESO input gain (Table 1), nonzero.
    k11, k12, k21, k22 : float
        Eq. (5) gains (Table 3); negative values are analysed, not refused.
    b : float
        True plant gain of the unit (:func:`plant_gain`).
    T : float
        Control period, s (> 0).
    unit : str
        Label stored in the result.
    law : {"standard", "literal"} or int
        Eq. (6) reading (preset ``options.law``).
    observer : {"current", "euler"} or int
        LESO discretisation (preset ``options.observer``).
    sector : bool
        Also compute ``closed_loop_radius_sector`` (four more closed loops);
        a tuner that only needs the verdict can pass False (about 2x faster).
    margins : bool
        Also compute the gain and phase margins of the loop at hover
        (:func:`loop_margins`, 1 to 3 ms more); False (the default, the tuner's
        per-candidate call) leaves them NaN. :func:`check_preset` computes them.

    Returns
    -------
    UnitStability

    Raises
    ------
    ConfigError
        If a number is not finite, ``T <= 0`` or ``b0 == 0``, an option is
        unknown, or ``T`` is so small that the verdict would be lost in rounding
        (:data:`MIN_RATE_T`).

    Notes
    -----
    Cost: no loops over data; the compiled kernels are probed 7 times (4 more
    per sector corner) and three small eigenvalue problems solved (the
    observer cubic, the 3 x 3 observer matrix, the stacked 5 x 5 closed loops).
    Measured 0.2 ms per call with ``sector=False`` and 0.35 ms with it, on a
    2-core machine busy with other jobs; less on an idle one. ``margins=True``
    adds 1 to 3 ms (a 4000-point frequency grid and Brent refinements).
    """
    omega_o = validate.real("omega_o", omega_o, "a finite number")
    b0 = validate.real("b0", b0, "a finite number")
    if b0 == 0.0:
        raise config_error("b0", b0, "a nonzero input gain")
    k11, k12, k21, k22 = (validate.real(n, v, "a finite number") for n, v in
                          (("k11", k11), ("k12", k12), ("k21", k21), ("k22", k22)))
    b = validate.real("b", b, "a finite number")
    T = validate.positive("T", T)
    law_c = _code("law", law)
    obs_c = _code("observer", observer)

    beta = observer_betas(omega_o)
    rh_ok = routh_hurwitz_3(*beta)
    obs_roots = np.roots([1.0, *beta]).astype(complex)
    d3 = np.array([1.0, T, T * T])
    f_obs = observer_matrix(omega_o, T, obs_c) * d3[:, None] / d3[None, :]
    obs_radius = spectral_radius(f_obs)

    pd = pd_ranges(k11, k12, k21, k22)
    g1r, g2r = sector_gains(k11, k12, k21, k22)
    disc = cmath.sqrt(0.25 * pd["kd"] ** 2 - pd["kp"])
    ctrl_roots = np.array([-0.5 * pd["kd"] + disc, -0.5 * pd["kd"] - disc], dtype=complex)
    _check_resolution(T, omega_o, ctrl_roots)

    gains = [(pd["kp"], pd["kd"])]
    if sector:
        gains += [(g1, g2) for g1 in g1r for g2 in g2r]
    mats = np.stack(
        [closed_loop_matrix(omega_o, b0, g1, g2, b, T, law_c, obs_c, True) for g1, g2 in gains]
    )
    eig = _eigvals(mats)
    radii = np.max(np.abs(eig), axis=-1)
    radii = np.where(np.isfinite(radii), radii, math.inf)
    poles = eig[0]
    radius = float(radii[0])
    radius_sector = float(np.max(radii[1:])) if sector else math.nan

    stable = bool(rh_ok and pd["hurwitz"] == 1.0 and obs_radius < 1.0 and radius < 1.0)
    if margins:
        mg = loop_margins(omega_o, b0, pd["kp"], pd["kd"], b, T, law_c, obs_c)
        margin_values = (mg.gain_margin_db, mg.phase_margin_deg, mg.gain_margin_omega,
                         mg.phase_margin_omega)
    else:
        margin_values = (math.nan,) * 4
    return UnitStability(
        unit=unit,
        T=T,
        omega_o=omega_o,
        b0=b0,
        b=b,
        law=OPTION_CHOICES["law"][law_c],
        observer=OPTION_CHOICES["observer"][obs_c],
        observer_beta=beta,
        routh_hurwitz_ok=rh_ok,
        observer_roots=obs_roots,
        observer_radius=obs_radius,
        kp=pd["kp"],
        kd=pd["kd"],
        g1_range=g1r,
        g2_range=g2r,
        controller_hurwitz_ok=pd["hurwitz"] == 1.0,
        controller_roots=ctrl_roots,
        wn=pd["wn"],
        zeta=pd["zeta"],
        wn_min=pd["wn_min"],
        wn_max=pd["wn_max"],
        zeta_min=pd["zeta_min"],
        zeta_max=pd["zeta_max"],
        closed_loop_poles=poles,
        closed_loop_radius=radius,
        closed_loop_radius_sector=radius_sector,
        stable=stable,
        gain_margin_db=margin_values[0],
        phase_margin_deg=margin_values[1],
        gain_margin_omega=margin_values[2],
        phase_margin_omega=margin_values[3],
    )


@dataclass(frozen=True)
class LinearUnit:
    """The numbers of one IADRC unit of a preset that its linearisation uses.

    Attributes
    ----------
    unit : str
        ``z``, ``phi``, ``theta`` or ``psi``.
    omega_o, b0 : float
        LESO bandwidth (rad/s) and input gain (Table 1).
    kp, kd : float
        Small-signal eq. (5) gains ``k11 + k12/2`` (1/s^2), ``k21 + k22/2`` (1/s)
        (:func:`pd_ranges`; docs/readings.md#paper-gains).
    itd : tuple of float
        ``(R, alpha, beta, gamma)`` (Table 2).
    law, observer, itd_form : str
        The preset's ``[options]``.
    """

    unit: str
    omega_o: float
    b0: float
    kp: float
    kd: float
    itd: tuple[float, float, float, float]
    law: str
    observer: str
    itd_form: str


def linear_unit(preset: Preset | str | Path, unit: str) -> LinearUnit:
    """The linearisation numbers of one IADRC unit of a preset.

    Parameters
    ----------
    preset : Preset, or str or Path
        As for :func:`check_preset`.
    unit : {"z", "phi", "theta", "psi"}

    Returns
    -------
    LinearUnit

    Raises
    ------
    ConfigError
        If the preset cannot be loaded, has no ``[iadrc]`` section, or the unit is unknown.
    """
    pr = as_preset(preset)
    if unit not in UNIT_CHANNELS:
        raise config_error("unit", unit, f"one of {list(UNIT_CHANNELS)}")
    u = pr.require("iadrc")[unit]
    pd = pd_ranges(u.k11, u.k12, u.k21, u.k22)
    return LinearUnit(
        unit=unit,
        omega_o=float(u.omega_o),
        b0=float(u.b0),
        kp=pd["kp"],
        kd=pd["kd"],
        itd=(float(u.R), float(u.alpha), float(u.beta), float(u.gamma)),
        law=pr.options.law,
        observer=pr.options.observer,
        itd_form=pr.options.itd_form,
    )


def check_preset(
    preset: Preset | str | Path,
    T: float = defaults.T,
    plant: QuadrotorParams | None = None,
    sector: bool = True,
    margins: bool = True,
) -> list[UnitStability]:
    """:func:`check_unit` for every IADRC unit of a preset.

    Parameters
    ----------
    preset : Preset, or str or Path
        A preset, or a packaged name / file path for :func:`iadrc.presets.load_preset`.
        Its ``[iadrc]`` section gives omega_o, b0, k11..k22 per unit and its
        ``[options]`` the ``law`` and ``observer`` readings. ``mu_i``,
        ``alpha_i`` (A4 takes ``alpha_i = 1``), the ITD and output limits do not
        enter the linear analysis.
    T : float
        Control period, s.
    plant : QuadrotorParams, optional
        True plant for :func:`plant_gain` (default Table A).
    sector, margins : bool
        As for :func:`check_unit` (here both default to True).

    Returns
    -------
    list of UnitStability
        One per unit, in the order z, phi, theta, psi.

    Raises
    ------
    ConfigError
        If the preset cannot be loaded, has no ``[iadrc]`` section, or T is invalid.
    """
    pr = as_preset(preset)
    units = pr.require("iadrc")
    plant = QuadrotorParams() if plant is None else plant
    out = []
    for ch in UNIT_CHANNELS:
        u = units[ch]
        out.append(
            check_unit(
                u.omega_o,
                u.b0,
                u.k11,
                u.k12,
                u.k21,
                u.k22,
                plant_gain(ch, plant),
                T,
                unit=ch,
                law=pr.options.law,
                observer=pr.options.observer,
                sector=sector,
                margins=margins,
            )
        )
    return out
