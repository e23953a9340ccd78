"""Loop transfer of a linearised IADRC unit at hover, its margins, and the equivalent PID.

The unit's controller linearised as in :mod:`iadrc.analysis.stability`
(:func:`~iadrc.analysis.stability.controller_maps`: the compiled LESO, eq. 4,
and control law, eq. 6, with the eq. (5) law at its small-signal gains
``kp = k11 + k12/2``, ``kd = k21 + k22/2``, docs/readings.md#paper-gains) is,
from the measured output y to the unit's output U, a discrete transfer
function; with the sign of negative feedback, ``U = -C_y(z) y`` (+ the
reference path). The plant of the unit at hover is the double integrator
``y'' = b U`` with the gain of :func:`~iadrc.analysis.stability.plant_gain`,
discretised with a zero-order hold at T
(:func:`~iadrc.analysis.stability.plant_zoh`), ``P(z)``. The loop transfer is
``L(z) = C_y(z) P(z)``; the closed loop of
:func:`~iadrc.analysis.stability.closed_loop_matrix` is ``1 + L = 0``.

Margins (:func:`stability_margins`) are computed here with numpy and scipy
only: the frequency response ``L(exp(j w T))`` on a dense logarithmic grid of
``w T`` in (0, pi), every sign change of ``Im L`` (a real-axis crossing; kept
where ``Re L < 0``, a phase crossover) and of ``log |L|`` (a gain crossover)
refined with Brent's method. As in python-control's ``stability_margins``
(which the tests compare with), the gain margin reported is the one of the
phase crossover nearest 0 dB (smallest ``|log GM|``) and the phase margin
the one of the gain crossover nearest 0 deg; no crossover gives ``inf``.
With the triple pole at z = 1 (two in the plant, the integral action of the
observer in the controller) the phase starts at -270 deg, so the loop is
conditionally stable: a low-frequency phase crossover with ``|L| > 1`` gives a
*negative* gain margin in dB (a gain reduction by that factor destabilises),
and the gain margin reported may be that one.

Polynomials are kept in ``w = z - 1`` (the delta form), where the poles at
z = 1 are roots at w = 0 and the response near w = 0 is evaluated without the
cancellation of ``polyval`` in z.

The equivalent PID (:func:`equivalent_pid`) is the closed form of ``C_y``
derived for the discrete observers the project runs
(docs/readings.md#observer-discretisation), see its Notes; its continuous
counterpart, for eq. (4) itself, is :func:`equivalent_pid_continuous`.
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from ..errors import config_error
from ..vocab import OPTION_CHOICES

__all__ = [
    "ContinuousPID",
    "EquivalentPID",
    "Margins",
    "equivalent_pid",
    "equivalent_pid_continuous",
    "feedback_transfer",
    "loop_response",
    "plant_transfer",
    "stability_margins",
    "w_to_z",
]

#: Grid of ``w T`` (rad) on which crossovers are searched: geometric from
#: :data:`THETA_MIN` to just below pi (the Nyquist frequency, where the ZOH plant
#: has its zero z = -1 and L = 0).
THETA_MIN = 1e-6
N_GRID = 4000


# ---------------------------------------------------------------------------
# transfer functions in w = z - 1
# ---------------------------------------------------------------------------
def feedback_transfer(
    az: NDArray, bz: NDArray, cu: NDArray, du: float
) -> tuple[NDArray, NDArray]:
    """``C_y`` of a linearised unit, in ``w = z - 1``: ``U = -C_y y``.

    Parameters
    ----------
    az, bz, cu, du
        The controller of :func:`~iadrc.analysis.stability.controller_maps`,
        shapes (3, 3), (3,), (3,) and scalar: ``zs(k+1) = Az zs + Bz y``,
        ``U = Cu . zs + Du y``.

    Returns
    -------
    num, den : ndarray, shape (4,)
        Coefficients in descending powers of w; ``C_y(z) = num(w) / den(w)``,
        ``den`` monic, in units of U per unit of y.
    """
    # In the coordinates [zs1, T zs2, T^2 zs3] (t = |Az[0, 1]|, of the order of T) the
    # entries are of order 1 even for a large w_o T; the transfer is the same.
    t = abs(float(np.asarray(az)[0, 1])) or 1.0
    sc = np.array([1.0, t, t * t])
    a = np.asarray(az, dtype=float) * sc[:, None] / sc[None, :]
    num, den = _ss_to_w(a, np.asarray(bz, dtype=float) * sc, np.asarray(cu, dtype=float) / sc,
                        float(du))
    return -num, den


def _ss_to_w(a: NDArray, b: NDArray, c: NDArray, d: float) -> tuple[NDArray, NDArray]:
    """``c (zI - a)^-1 b + d`` as ``num(w) / den(w)``, ``w = z - 1`` (Faddeev-LeVerrier).

    With ``A = a - I``, ``adj(wI - A) = sum_k M_k w^(n-k)``, ``M_1 = I``,
    ``M_k = A M_(k-1) + den_(k-1) I``, ``den_k = -tr(A M_k) / k``; the numerator
    coefficients ``c M_k b`` come without the cancellation of ``ss2tf``'s
    ``poly(A - b c) - poly(A)``. Descending powers, both of length n + 1.
    """
    n = a.shape[0]
    am = a - np.eye(n)
    den = np.empty(n + 1)
    num = np.empty(n + 1)
    den[0] = 1.0
    num[0] = 0.0
    m = np.eye(n)
    for k in range(1, n + 1):
        if k > 1:
            m = am @ m + den[k - 1] * np.eye(n)
        num[k] = float(c @ m @ b)
        den[k] = -float(np.trace(am @ m)) / k
    return num + d * den, den


def plant_transfer(phi: NDArray, gam: NDArray) -> tuple[NDArray, NDArray]:
    """ZOH plant ``P`` of :func:`~iadrc.analysis.stability.plant_zoh`, in ``w = z - 1``.

    Parameters
    ----------
    phi : ndarray, shape (2, 2)
    gam : ndarray, shape (2,)

    Returns
    -------
    num, den : ndarray, shape (3,)
        ``P(z) = num(w) / den(w) = b T^2 (w + 2) / (2 w^2)`` (y per unit of U).
    """
    return _ss_to_w(np.asarray(phi, dtype=float), np.asarray(gam, dtype=float),
                    np.array([1.0, 0.0]), 0.0)


def w_to_z(coeffs: ArrayLike) -> NDArray:
    """Polynomial in ``w = z - 1`` to the same polynomial in z (descending powers).

    Parameters
    ----------
    coeffs : array_like, shape (n,)
        Coefficients of ``p(w)``, highest power first.

    Returns
    -------
    ndarray, shape (n,)
        Coefficients of ``p(z - 1)`` in z, highest power first.
    """
    cw = np.asarray(coeffs, dtype=float)
    out = np.zeros(1)
    for c in cw:
        out = np.polyadd(np.polymul(out, [1.0, -1.0]), [c])
    return np.concatenate([np.zeros(cw.size - out.size), out])


def _w_of(theta: ArrayLike) -> NDArray[np.complex128]:
    """``exp(j theta) - 1`` without cancellation: ``2 j sin(theta/2) exp(j theta/2)``."""
    th = np.asarray(theta, dtype=float)
    return 2j * np.sin(0.5 * th) * np.exp(0.5j * th)


def loop_response(num: NDArray, den: NDArray, theta: ArrayLike) -> NDArray[np.complex128]:
    """``L(exp(j theta))`` of a transfer function given in ``w = z - 1``.

    Parameters
    ----------
    num, den : ndarray
        Coefficients in descending powers of w (:func:`loop_transfer`).
    theta : array_like
        ``w T``, rad (0 to pi).

    Returns
    -------
    ndarray of complex, the shape of ``theta``
    """
    w = _w_of(theta)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.polyval(num, w) / np.polyval(den, w)


# ---------------------------------------------------------------------------
# margins
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Margins:
    """Gain and phase margins of a discrete loop transfer.

    Attributes
    ----------
    gain_margin : float
        ``1/|L|`` at the phase crossover nearest 0 dB (``inf`` if there is
        none); below 1 at a crossover where ``|L| > 1``.
    gain_margin_db : float
        ``20 log10(gain_margin)``, dB.
    phase_margin_deg : float
        ``180 + arg L`` (in [-180, 180)) at the gain crossover nearest 0 deg,
        deg; ``inf`` if ``|L|`` never crosses 1.
    gain_margin_omega, phase_margin_omega : float
        The phase- and gain-crossover frequencies, rad/s (NaN if none).
    phase_crossovers, gain_crossovers : tuple of float
        Every phase crossover (``Re L < 0``) and gain crossover found, rad/s.
    """

    gain_margin: float
    gain_margin_db: float
    phase_margin_deg: float
    gain_margin_omega: float
    phase_margin_omega: float
    phase_crossovers: tuple[float, ...] = ()
    gain_crossovers: tuple[float, ...] = ()


def _crossings(f: Any, theta: NDArray, values: NDArray) -> list[float]:
    """Roots of ``f`` bracketed by sign changes of ``values = f(theta)`` (Brent)."""
    ok = np.isfinite(values)
    sgn = np.sign(values)
    idx = np.nonzero(ok[:-1] & ok[1:] & (sgn[:-1] * sgn[1:] <= 0) & (sgn[:-1] != 0))[0]
    roots = []
    for i in idx:
        a, b = float(theta[i]), float(theta[i + 1])
        roots.append(a if values[i] == 0 else b if values[i + 1] == 0 else
                     float(brentq(f, a, b, xtol=1e-15, rtol=4 * np.finfo(float).eps)))
    return roots


def stability_margins(num: NDArray, den: NDArray, T: float) -> Margins:
    """Gain and phase margins of ``L(z) = num(z - 1) / den(z - 1)`` at period T.

    Parameters
    ----------
    num, den : ndarray
        Loop transfer in ``w = z - 1`` (:func:`loop_transfer`), negative
        feedback convention (the closed loop is ``1 + L = 0``).
    T : float
        Sampling period, s.

    Returns
    -------
    Margins
        See the module docstring for the selection among several crossovers.
    """
    num = np.asarray(num, dtype=float)
    den = np.asarray(den, dtype=float)
    theta = np.geomspace(THETA_MIN, math.pi * (1.0 - 1e-7), N_GRID)
    resp = loop_response(num, den, theta)

    nl, dl = [float(c) for c in num], [float(c) for c in den]

    def at(t: float) -> complex:
        # scalar L(exp(j t)): Horner in plain complex arithmetic (the Brent iterations)
        w = 2j * math.sin(0.5 * t) * cmath.exp(0.5j * t)
        n = d = 0j
        for c in nl:
            n = n * w + c
        for c in dl:
            d = d * w + c
        return n / d

    def im(t: float) -> float:
        return at(t).imag

    def logmag(t: float) -> float:
        return math.log(abs(at(t)))

    with np.errstate(divide="ignore"):
        mags = np.log(np.abs(resp))
    gms: list[tuple[float, float]] = []
    for t in _crossings(im, theta, resp.imag):
        v = at(t)
        if v.real < 0.0 and abs(v.imag) <= 1e-6 * abs(v):
            gms.append((1.0 / abs(v), t / T))
    pms: list[tuple[float, float]] = []
    for t in _crossings(logmag, theta, mags):
        v = at(t)
        pms.append((math.degrees(cmath.phase(v)) % 360.0 - 180.0, t / T))

    finite = [g for g in gms if math.isfinite(g[0]) and g[0] > 0.0]
    if finite:
        gm, gm_w = min(finite, key=lambda g: abs(math.log(g[0])))
    else:
        gm, gm_w = math.inf, math.nan
    if pms:
        pm, pm_w = min(pms, key=lambda p: abs(p[0]))
    else:
        pm, pm_w = math.inf, math.nan
    return Margins(
        gain_margin=gm,
        gain_margin_db=20.0 * math.log10(gm) if math.isfinite(gm) else math.inf,
        phase_margin_deg=pm,
        gain_margin_omega=gm_w,
        phase_margin_omega=pm_w,
        phase_crossovers=tuple(w for _, w in gms),
        gain_crossovers=tuple(w for _, w in pms),
    )


# ---------------------------------------------------------------------------
# the equivalent PID
# ---------------------------------------------------------------------------
def _option(option: str, value: str | int) -> str:
    choices = OPTION_CHOICES[option]
    if isinstance(value, str) and value in choices:
        return value
    if not isinstance(value, bool) and isinstance(value, int) and value in range(len(choices)):
        return choices[value]
    raise config_error(f"options.{option}", value, f"one of {list(choices)}")


@dataclass(frozen=True)
class EquivalentPID:
    """The feedback part of a linear discrete ADRC unit as a filtered PID.

    ``C_y(z) = [p_gain + i_gain T/(z - 1) + d_gain (z - 1)/T] F(z)``, with
    ``F(z) = d0 z^lead / ((z - 1)^2 + d1 (z - 1) + d0)`` (unit DC gain) and
    ``U = C_r r - C_y y``: a PID with forward-difference integral and
    derivative, times a second-order low-pass.

    Attributes
    ----------
    p_gain, i_gain, d_gain : float
        Proportional (U per unit of y), integral (U per unit of y per s) and
        derivative (U s per unit of y) gains.
    d1, d0 : float
        Filter coefficients (dimensionless; ``d1 ~ (beta1 + kd) T`` and
        ``d0 ~ (beta2 + beta1 kd + kp) T^2`` for small ``w_o T``).
    lead : int
        1 for the current estimator (its estimate uses y(k): one more zero,
        direct feed-through), 0 for forward Euler.
    T : float
        Period, s.
    """

    p_gain: float
    i_gain: float
    d_gain: float
    d1: float
    d0: float
    lead: int
    T: float

    def response(self, z: ArrayLike) -> NDArray[np.complex128]:
        """``C_y(z)`` at complex points z (any shape), U per unit of y."""
        z = np.asarray(z, dtype=complex)
        w = z - 1.0
        pid = self.p_gain + self.i_gain * self.T / w + self.d_gain * w / self.T
        return pid * self.d0 * z**self.lead / (w * w + self.d1 * w + self.d0)

    def coefficients(self) -> tuple[NDArray, NDArray]:
        """``C_y`` as ``num(z) / den(z)``, descending powers of z (both length 4).

        Returns
        -------
        num, den : ndarray, shape (4,)
        """
        T = self.T
        pid_w = np.array([self.d_gain / T, self.p_gain, self.i_gain * T]) * self.d0
        num = w_to_z(pid_w)
        if self.lead:
            num = np.polymul(num, [1.0, 0.0])
        den = w_to_z(np.polymul([1.0, 0.0], [1.0, self.d1, self.d0]))
        num = np.concatenate([np.zeros(4 - len(num)), num])
        return num, den


def equivalent_pid(
    omega_o: float,
    b0: float,
    kp: float,
    kd: float,
    T: float,
    law: str | int = "standard",
    observer: str | int = "current",
) -> EquivalentPID:
    """Closed form of the linear ADRC unit as a filtered PID, for the discrete LESO run at T.

    Parameters
    ----------
    omega_o : float
        LESO bandwidth w_o (eq. 4, Table 1), rad/s.
    b0 : float
        LESO input gain (Table 1), nonzero.
    kp, kd : float
        Linear PD gains of eq. (5) (small signal: ``k11 + k12/2``, ``k21 + k22/2``;
        docs/readings.md#paper-gains), 1/s^2 and 1/s.
    T : float
        Period, s.
    law : {"standard", "literal"} or int
        Eq. (6) reading (docs/readings.md#control-law-eq-6); the literal
        ``U = u0 - z3/b0`` is the standard law with ``kp, kd`` scaled by b0.
    observer : {"current", "euler"} or int
        LESO discretisation (docs/readings.md#observer-discretisation).

    Returns
    -------
    EquivalentPID
        Its ``response(z)`` equals ``C_y`` of
        :func:`feedback_transfer` (the kernels read by
        :func:`~iadrc.analysis.stability.controller_maps`) to rounding.

    Notes
    -----
    With ``K = [kp, kd, 1]`` the law is ``U = (kp r1 + kd r2 - K zhat)/b0``.
    The observer is exact for its own model, so its estimate is
    ``zhat = G_y y + G_u U`` with ``G_u = (zI - Phi)^-1 Gamma - G_y H`` (H the
    model's U -> y transfer), and its innovation ``y - C zbar`` is
    ``det(zI - Phi) / det(zI - Phi + Phi L C) y = (z - 1)^3 / (z - c)^3 y``.
    Solving ``U = -C_y y`` gives, with ``w = z - 1``, ``kp' = kp T^2``,
    ``kd' = kd T``:

    *current estimator* (``c = exp(-w_o T)``, ``a = 1 - c``, gains of
    :func:`iadrc.control.leso.current_gains`)::

        C_y = z q(w) / (b0 T^2 w (w^2 + d1 w + d0))
        q2 = kp' a (3 - 3a + a^2) + 1.5 kd' a^2 (2 - a) + a^3
        q1 = kp' a^2 (3 - a) + kd' a^3,      q0 = kp' a^3
        d1 = (6a + 2kd' + kp' - q2) / 2
        d0 = (6a^2 + 3a (2kd' + kp') + 2kp' - q1 - 3 q2) / 2

    *forward Euler* (``e = w_o T``)::

        C_y = q(w) / (b0 T^2 w (w^2 + d1 w + d0))
        q2 = 3e kp' + 3e^2 kd' + e^3,  q1 = 3e^2 kp' + e^3 kd',  q0 = e^3 kp'
        d1 = 3e + kd',                 d0 = 3e^2 + 3e kd' + kp'

    i.e. exactly the continuous form of :func:`equivalent_pid_continuous`
    with ``s = (z - 1)/T``. In both, ``p_gain = q1/(b0 T^2 d0)``,
    ``i_gain = q0/(b0 T^3 d0)``, ``d_gain = q2/(b0 T d0)``; the current
    estimator tends to the continuous form as ``w_o T -> 0``. The factor z of
    the current estimator is its direct feed-through (``Du != 0``).
    """
    law = _option("law", law)
    observer = _option("observer", observer)
    wo, b0, T = float(omega_o), float(b0), float(T)
    if b0 == 0.0:
        raise config_error("b0", b0, "a nonzero input gain")
    if law == "literal":
        kp, kd = b0 * kp, b0 * kd
    kpt, kdt = float(kp) * T * T, float(kd) * T
    if observer == "current":
        a = -math.expm1(-wo * T)
        q2 = kpt * a * (3.0 - 3.0 * a + a * a) + 1.5 * kdt * a * a * (2.0 - a) + a**3
        q1 = kpt * a * a * (3.0 - a) + kdt * a**3
        q0 = kpt * a**3
        d1 = 0.5 * (6.0 * a + 2.0 * kdt + kpt - q2)
        d0 = 0.5 * (6.0 * a * a + 3.0 * a * (2.0 * kdt + kpt) + 2.0 * kpt - q1 - 3.0 * q2)
        lead = 1
    else:
        e = wo * T
        q2 = 3.0 * e * kpt + 3.0 * e * e * kdt + e**3
        q1 = 3.0 * e * e * kpt + e**3 * kdt
        q0 = e**3 * kpt
        d1 = 3.0 * e + kdt
        d0 = 3.0 * e * e + 3.0 * e * kdt + kpt
        lead = 0
    scale = b0 * T * T * d0
    return EquivalentPID(
        p_gain=q1 / scale,
        i_gain=q0 / (scale * T),
        d_gain=q2 * T / scale,
        d1=d1,
        d0=d0,
        lead=lead,
        T=T,
    )


@dataclass(frozen=True)
class ContinuousPID:
    """The continuous ADRC (eq. 4 and the linear law) as a filtered PID.

    ``C_y(s) = (d_gain s^2 + p_gain s + i_gain)/s * c0/(s^2 + c1 s + c0)``.

    Attributes
    ----------
    p_gain, i_gain, d_gain : float
        As :class:`EquivalentPID` (U per unit of y, per unit of y s, times s).
    c1, c0 : float
        Filter coefficients, 1/s and 1/s^2.
    """

    p_gain: float
    i_gain: float
    d_gain: float
    c1: float
    c0: float

    def response(self, s: ArrayLike) -> NDArray[np.complex128]:
        """``C_y(s)`` at complex points s, U per unit of y."""
        s = np.asarray(s, dtype=complex)
        return ((self.d_gain * s * s + self.p_gain * s + self.i_gain) / s
                * self.c0 / (s * s + self.c1 * s + self.c0))


def equivalent_pid_continuous(
    omega_o: float, b0: float, kp: float, kd: float, law: str | int = "standard"
) -> ContinuousPID:
    """Closed form of the continuous linear ADRC (eq. 4 + linear eq. 5 + eq. 6) as a PID.

    With ``beta = (3 w_o, 3 w_o^2, w_o^3)`` (:func:`~iadrc.analysis.stability.observer_betas`)::

        c1 = beta1 + kd,   c0 = beta2 + beta1 kd + kp
        p_gain = (kp beta2 + kd beta3) / (b0 c0)
        i_gain = kp beta3 / (b0 c0)
        d_gain = (kp beta1 + kd beta2 + beta3) / (b0 c0)

    Parameters
    ----------
    omega_o, b0, kp, kd, law
        As for :func:`equivalent_pid`.

    Returns
    -------
    ContinuousPID
    """
    from .stability import observer_betas

    law = _option("law", law)
    b0 = float(b0)
    if b0 == 0.0:
        raise config_error("b0", b0, "a nonzero input gain")
    if law == "literal":
        kp, kd = b0 * kp, b0 * kd
    b1, b2, b3 = observer_betas(omega_o)
    c1 = b1 + kd
    c0 = b2 + b1 * kd + kp
    return ContinuousPID(
        p_gain=(kp * b2 + kd * b3) / (b0 * c0),
        i_gain=kp * b3 / (b0 * c0),
        d_gain=(kp * b1 + kd * b2 + b3) / (b0 * c0),
        c1=c1,
        c0=c0,
    )
