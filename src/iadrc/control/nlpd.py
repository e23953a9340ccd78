"""The eq. (5) gain law: the nonlinear PD (NLPD) of the IADRC and the NLPID terms.

Eq. (5) with p(e) = 1/(1 + exp(mu e^2)) simplifies to::

    g(e) = [k1 + k2 / (1 + exp(mu e^2))] |e|^alpha sign(e)

a fal-like power law whose gain slides from k1 + k2/2 at small error to k1 at
large error. :func:`nl_gain` is the only implementation of this law; the NLPD
(:func:`nlpd`), the NLPID (:mod:`iadrc.control.pid`) and the x-y position
loop (:mod:`iadrc.control.position`) all call it.

Numerics: g(0) = 0 exactly for any alpha > 0 (|e|^alpha sign(e) with sign(0) =
0, no 0^(alpha-1) singularity); exp(mu e^2) is not evaluated above an argument
of 700 (the k2 term is then below 1e-304 k2 and is taken as 0).
"""

from __future__ import annotations

import math

from numba import njit

from .layout import KERNEL

__all__ = ["nl_gain", "nlpd"]

_EXP_MAX = 700.0


@njit(**KERNEL)
def nl_gain(e, k1, k2, mu, alpha):  # pragma: no cover - compiled
    """g(e) = [k1 + k2/(1 + exp(mu e^2))] |e|^alpha sign(e), eq. (5).

    Parameters
    ----------
    e : float
        Error (or error rate, or integral of error).
    k1, k2 : float
        Gains, >= 0.
    mu : float
        Sector-switch rate, >= 0, in 1/(units of e)^2.
    alpha : float
        Power, > 0.

    Returns
    -------
    float
        g(e), in the units of the unit's output.
    """
    if e == 0.0:
        return 0.0
    a = abs(e)
    x = mu * e * e
    gain = k1
    if x < _EXP_MAX:
        gain += k2 / (1.0 + math.exp(x))
    v = gain * a**alpha
    return v if e > 0.0 else -v


@njit(**KERNEL)
def nlpd(e, ed, k11, k12, k21, k22, mu1, mu2, alpha1, alpha2):  # pragma: no cover - compiled
    """u_NLPD = g1(e) + g2(de/dt), eq. (5).

    Parameters
    ----------
    e, ed : float
        Tracking error r1 - z1 and its rate r2 - z2.
    k11, k12, k21, k22, mu1, mu2, alpha1, alpha2 : float
        Table 3 parameters.

    Returns
    -------
    float
        u_NLPD, in units of y'' (the standard law divides by b0 afterwards).
    """
    return nl_gain(e, k11, k12, mu1, alpha1) + nl_gain(ed, k21, k22, mu2, alpha2)
