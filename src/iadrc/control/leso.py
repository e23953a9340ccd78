"""Linear extended state observer (LESO), eq. (4), discretised for the period T.

Continuous eq. (4), for the unit model y'' = f + b0 U with the total
disturbance f as the extended state::

    z1' = z2 + beta1 e,   z2' = z3 + beta2 e + b0 U,   z3' = beta3 e,
    e = y - z1,  (beta1, beta2, beta3) = (3 w_o, 3 w_o^2, w_o^3)

so all three observer poles sit at s = -w_o. z1, z2 and z3 estimate y, y' and
f = y'' - b0 U (units of y, y/s and y/s^2).

Two discretisations (docs/readings.md#observer-discretisation):

``OBSERVER_CURRENT`` (default) -- the zero-order-hold "current estimator" ESO of
Miklosovic, Radke and Gao (2006). With the ZOH model of the chain of
integrators, Phi = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]] and
Gamma = b0 [T^2/2, T, 0]::

    predict   zbar(k) = Phi zhat(k-1) + Gamma U(k-1)
    correct   zhat(k) = zbar(k) + L (y(k) - zbar1(k))
    L = [1 - c^3,  3 (1 - c)^2 (1 + c) / (2 T),  (1 - c)^3 / T^2],  c = exp(-w_o T)

The estimation error obeys e(k) = (I - L C) Phi e(k-1), whose characteristic
polynomial is (z - c)^3: all three poles at exp(-w_o T), the exact image of
s = -w_o, stable for every w_o T > 0 (for Table 1 at T = 0.01 s, w_o T is 3 to
8.6 and forward Euler diverges). For small w_o T the gains tend to T beta_i and
the estimator to eq. (4). zhat(k) uses the measurement y(k) of the same instant.

``OBSERVER_EULER`` -- forward Euler of eq. (4): z(k+1) = z(k) + T (A z(k) + B U(k)
+ beta (y(k) - z1(k))). Its error matrix I + T (A - beta C) has the triple
eigenvalue 1 - w_o T, so it is stable only for 0 < w_o T < 2;
:func:`check_observer` refuses the rest. That is the observer's own limit: in
closed loop its estimate is one period old (z(k) uses y(k-1)), and with the
control law of eq. (6) on a double integrator the loop already diverges near
w_o T = 1 (it worked at w_o T = 0.5 in the tests). The current estimator has
neither problem, which is why it is the default.

The stored observer state (three numbers) is ``zbar(k)`` for the current
estimator and ``z(k)`` for forward Euler: in both cases :func:`leso_estimate`
turns it and y(k) into the estimate used at instant k, and :func:`leso_advance`
then uses U(k) to prepare the state for instant k + 1.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import ConfigError, config_error
from ..vocab import OBSERVER_CURRENT, OBSERVER_EULER
from .layout import KERNEL

__all__ = [
    "EULER_LIMIT",
    "current_gains",
    "leso_estimate",
    "leso_advance",
    "check_observer",
    "run_leso",
]

#: Forward Euler is stable for w_o T strictly below this.
EULER_LIMIT = 2.0


@njit(**KERNEL)
def current_gains(wo, T):  # pragma: no cover - compiled
    """Current-estimator gains ``(L1, L2, L3)`` placing the poles at exp(-w_o T).

    Parameters
    ----------
    wo : float
        Observer bandwidth, rad/s.
    T : float
        Sampling period, s.
    """
    c = math.exp(-wo * T)
    oc = 1.0 - c
    return 1.0 - c * c * c, 1.5 * oc * oc * (1.0 + c) / T, oc * oc * oc / (T * T)


@njit(**KERNEL, inline="always")
def leso_estimate(zs, y, wo, T, mode):  # pragma: no cover - compiled
    """The estimate ``(z1, z2, z3)`` at instant k from the stored state and y(k).

    Parameters
    ----------
    zs : float64[3]
        Stored observer state (see the module docstring).
    y : float
        Measured output y(k) (m or rad).
    wo, T : float
        Bandwidth (rad/s) and period (s).
    mode : int
        :data:`OBSERVER_CURRENT` or :data:`OBSERVER_EULER`.

    Returns
    -------
    (float, float, float)
        Estimates of y, y' and the total disturbance f = y'' - b0 U.
    """
    if mode == OBSERVER_EULER:
        return zs[0], zs[1], zs[2]
    l1, l2, l3 = current_gains(wo, T)
    innov = y - zs[0]
    return zs[0] + l1 * innov, zs[1] + l2 * innov, zs[2] + l3 * innov


@njit(**KERNEL, inline="always")
def leso_advance(zs, z1, z2, z3, y, u, wo, T, b0, mode):  # pragma: no cover - compiled
    """Prepare the stored state for instant k + 1 from the estimate, y(k) and U(k).

    Parameters
    ----------
    zs : float64[3]
        Stored observer state, overwritten.
    z1, z2, z3 : float
        Estimate at instant k from :func:`leso_estimate`.
    y : float
        Measured output y(k).
    u : float
        Control U(k) applied over [kT, (k+1)T) (the part the observer models as
        b0 U; see :mod:`iadrc.control.iadrc` for the hover feed-forward).
    wo, T, b0 : float
        Bandwidth (rad/s), period (s), input gain.
    mode : int
        :data:`OBSERVER_CURRENT` or :data:`OBSERVER_EULER`.
    """
    if mode == OBSERVER_EULER:
        e = y - z1
        zs[0] = z1 + T * (z2 + 3.0 * wo * e)
        zs[1] = z2 + T * (z3 + 3.0 * wo * wo * e + b0 * u)
        zs[2] = z3 + T * (wo * wo * wo * e)
        return
    a = z3 + b0 * u
    zs[0] = z1 + T * z2 + 0.5 * T * T * a
    zs[1] = z2 + T * a
    zs[2] = z3


def check_observer(mode: int, wo: float, T: float, where: str = "omega_o") -> None:
    """Refuse a forward-Euler observer outside its stability region.

    Parameters
    ----------
    mode : int
        :data:`OBSERVER_CURRENT` (always accepted) or :data:`OBSERVER_EULER`.
    wo : float
        Observer bandwidth, rad/s.
    T : float
        Period, s.
    where : str
        Key path named in the error.

    Raises
    ------
    ConfigError
        If ``mode`` is forward Euler and ``wo T >= 2``: the error matrix of
        forward Euler has the triple eigenvalue 1 - w_o T, so its spectral
        radius |1 - w_o T| is >= 1 and the estimate diverges.
    """
    if mode not in (OBSERVER_CURRENT, OBSERVER_EULER):
        raise ConfigError(f"observer mode = {mode!r} is invalid: 0 (current) or 1 (euler)")
    if mode == OBSERVER_EULER and not wo * T < EULER_LIMIT:
        raise config_error(
            where,
            wo,
            f"below {EULER_LIMIT / T:g} rad/s for the forward-Euler observer at T = {T:g} s: "
            f"its error matrix has the triple eigenvalue 1 - w_o T = {1 - wo * T:g}, spectral "
            f"radius {abs(1 - wo * T):g} >= 1, so it diverges; use observer = \"current\" "
            "(stable for any w_o T) or a smaller omega_o or T",
        )


@njit(**KERNEL)
def _run_leso(y, u, wo, T, b0, mode, z0, out):  # pragma: no cover - compiled
    zs = z0.copy()
    for k in range(y.shape[0]):
        z1, z2, z3 = leso_estimate(zs, y[k], wo, T, mode)
        out[k, 0] = z1
        out[k, 1] = z2
        out[k, 2] = z3
        leso_advance(zs, z1, z2, z3, y[k], u[k], wo, T, b0, mode)


def run_leso(
    y: np.ndarray,
    u: np.ndarray,
    wo: float,
    T: float,
    b0: float,
    mode: int = OBSERVER_CURRENT,
    z0: np.ndarray | None = None,
) -> np.ndarray:
    """Run the discrete LESO over sampled data (a test and analysis helper).

    Parameters
    ----------
    y : array_like, shape (K,)
        Measurements y(k T).
    u : array_like, shape (K,)
        Controls U(k T), each held over its period.
    wo, T, b0 : float
        Bandwidth (rad/s), period (s), input gain.
    mode : int
        :data:`OBSERVER_CURRENT` (default) or :data:`OBSERVER_EULER` (checked by
        :func:`check_observer`).
    z0 : array_like, shape (3,), optional
        Initial stored state (default ``[y[0], 0, 0]``).

    Returns
    -------
    numpy.ndarray, shape (K, 3)
        Estimates ``[z1, z2, z3]`` at each instant.
    """
    check_observer(mode, wo, T)
    y = np.ascontiguousarray(y, dtype=np.float64)
    u = np.ascontiguousarray(np.broadcast_to(np.asarray(u, dtype=np.float64), y.shape))
    zs = np.array([y[0], 0.0, 0.0]) if z0 is None else np.asarray(z0, dtype=np.float64).copy()
    out = np.empty((y.shape[0], 3))
    _run_leso(y, u, float(wo), float(T), float(b0), int(mode), zs, out)
    return out
