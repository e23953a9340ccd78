"""Improved tracking differentiator (ITD), eq. (3).

Continuous form (eq. 3), with a = R^2 and b = -R::

    r1' = r2
    r2' = -R^2 tanh(m / gamma) - R r2

The argument m has two readings (docs/readings.md#itd-error-form):

* ``ITD_ERROR`` (default): m = beta (r1 - r). r1 follows r; with Table 2
  (R = 26.5, beta = 2.793, gamma = 16.772) the small-signal loop is
  s^2 + R s + R^2 beta/gamma (omega_n = 10.8 rad/s, zeta = 1.22). On a ramp
  r = v t the steady state is r2 = v and r1 = r - (gamma/beta) atanh(v/R).
* ``ITD_LITERAL``: the printed m = beta r1 - (1 - alpha) r. At rest it settles
  at r1 = (1 - alpha)/beta r (0.0079 r with Table 2): it does not track.

Discretisation: the controller runs every T with the reference held (zero-order
hold) over the period, and the ITD ODE is integrated exactly over that period
up to RK4 accuracy with ``n`` equal sub-steps, where ``n`` is chosen from the
linearised eigenvalue bound |lambda| <= R max(1, sqrt(beta/gamma)) so that
h |lambda| <= :data:`ITD_H_LAMBDA` (0.5). RK4 is stable for h |lambda| < 2.78 on
the real axis and < 2.83 on the imaginary axis, so any R, beta, gamma a GA may
try stays stable, and with Table 2 at T = 0.01 s one sub-step suffices
(T |lambda| = 0.265). The sub-step count is computed in the kernel from the
parameters so a parameter row written directly by a tuner stays consistent.
The tanh slope is largest at m = 0, so the linear bound covers the nonlinear ODE.

Reference-rate feedforward (``itd_feedforward = "reference"``, issue 11 item
2): given the reference's rate v (held over the period, as r), the ITD
integrates::

    r1' = r2
    r2' = -R^2 tanh(m / gamma) - R (r2 - v),   m = beta (r1 - r(t)),
    r(t) = r(kT) + v (t - kT)

(the reference extrapolated over the period with its rate). A ramp r = v t is
then an exact solution, r1 = r, r2 = v: no lag (against
(gamma/beta) atanh(v/R) + about v T/2 without it). With v = 0 (a constant or
piecewise-constant reference, and the default) the arithmetic is the one
above, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..vocab import ITD_ERROR, ITD_LITERAL
from .layout import KERNEL

__all__ = ["ITD_H_LAMBDA", "ITD_MAX_SUBSTEPS", "itd_rhs", "itd_substeps", "itd_substeps_float",
           "itd_step",
           "run_itd"]

#: Largest h |lambda| of an ITD RK4 sub-step.
ITD_H_LAMBDA = 0.5
#: Most RK4 sub-steps one control period may take (far above anything a check accepts).
ITD_MAX_SUBSTEPS = 1e9


@njit(**KERNEL)
def itd_rhs(r1, r2, r, R, alpha, beta, gamma, form, v):  # pragma: no cover - compiled
    """Right-hand side of eq. (3) (with the reference-rate feedforward when v != 0).

    Parameters
    ----------
    r1, r2 : float
        ITD states (units of r, units of r per s).
    r : float
        Reference (m or rad).
    R, alpha, beta, gamma : float
        Table 2 parameters (R in 1/s).
    form : int
        :data:`ITD_ERROR` or :data:`ITD_LITERAL`.
    v : float
        Rate of the reference (units of r per s); 0 for the plain eq. (3).

    Returns
    -------
    (float, float)
        ``(r1', r2')``.
    """
    if form == ITD_LITERAL:
        m = beta * r1 - (1.0 - alpha) * r
    else:
        m = beta * (r1 - r)
    if v != 0.0:
        return r2, -R * R * math.tanh(m / gamma) - R * (r2 - v)
    return r2, -R * R * math.tanh(m / gamma) - R * r2


@njit(**KERNEL)
def itd_substeps_float(T, R, beta, gamma):  # pragma: no cover - compiled
    """RK4 sub-steps per control period T (s), as a float (at least 1; no integer overflow).

    The fastest rate of the linearised eq. (3) is ``lambda = R max(1, sqrt(beta/gamma))``
    (1/s); a sub-step keeps ``h lambda <= ITD_H_LAMBDA``. :mod:`iadrc.budget`
    estimates a run's work from it before any kernel runs.
    """
    lam = R * max(1.0, math.sqrt(beta / gamma))
    q = T * lam / ITD_H_LAMBDA
    if q < 1e18:
        return max(math.ceil(q), 1.0)
    # beyond int64 range (math.ceil returns an integer) or NaN: no conversion; NaN counts
    # as unbounded work, so every check refuses it
    return math.inf if q != q else q


@njit(**KERNEL)
def itd_substeps(T, R, beta, gamma):  # pragma: no cover - compiled
    """Number of RK4 sub-steps per control period T (s), at least 1, at most ITD_MAX_SUBSTEPS.

    The cap keeps one step's work bounded (and the integer conversion defined) for
    any row, even one written past every check (a retuned C library); rows that
    reach it are refused before a run (:data:`iadrc.defaults.MAX_STEP_SUBSTEPS`,
    :mod:`iadrc.budget`).
    """
    return int(min(itd_substeps_float(T, R, beta, gamma), ITD_MAX_SUBSTEPS))


@njit(**KERNEL, inline="always")
def itd_step(s, r, T, R, alpha, beta, gamma, form, v):  # pragma: no cover - compiled
    """Advance the ITD state ``s = [r1, r2]`` (float64[2], in place) by T s, r held.

    Parameters
    ----------
    s : float64[>=2]
        ``s[0] = r1``, ``s[1] = r2``; overwritten with their values at t + T.
    r : float
        Reference held over the period.
    T : float
        Control period, s.
    R, alpha, beta, gamma : float
        Table 2 parameters.
    form : int
        :data:`ITD_ERROR` or :data:`ITD_LITERAL`.
    v : float
        Rate of the reference over the period (units of r per s): with v != 0
        the reference is r + v (t - kT) within the period and the damping
        acts on r2 - v (module docstring); 0 holds r (plain eq. 3).
    """
    n = itd_substeps(T, R, beta, gamma)
    h = T / n
    r1 = s[0]
    r2 = s[1]
    ra = r
    rb = r
    rc = r
    for i in range(n):
        if v != 0.0:
            ra = r + v * (i * h)
            rb = r + v * ((i + 0.5) * h)
            rc = r + v * ((i + 1.0) * h)
        a1, b1 = itd_rhs(r1, r2, ra, R, alpha, beta, gamma, form, v)
        a2, b2 = itd_rhs(r1 + 0.5 * h * a1, r2 + 0.5 * h * b1, rb, R, alpha, beta, gamma, form, v)
        a3, b3 = itd_rhs(r1 + 0.5 * h * a2, r2 + 0.5 * h * b2, rb, R, alpha, beta, gamma, form, v)
        a4, b4 = itd_rhs(r1 + h * a3, r2 + h * b3, rc, R, alpha, beta, gamma, form, v)
        r1 += h / 6.0 * (a1 + 2.0 * (a2 + a3) + a4)
        r2 += h / 6.0 * (b1 + 2.0 * (b2 + b3) + b4)
    s[0] = r1
    s[1] = r2


@njit(**KERNEL)
def _run_itd(r, T, R, alpha, beta, gamma, form, r10, r20, v, out):  # pragma: no cover - compiled
    s = np.array([r10, r20])
    for k in range(r.shape[0]):
        out[k, 0] = s[0]
        out[k, 1] = s[1]
        itd_step(s, r[k], T, R, alpha, beta, gamma, form, v[k])


def run_itd(
    r: np.ndarray,
    T: float,
    R: float,
    alpha: float,
    beta: float,
    gamma: float,
    form: int = ITD_ERROR,
    r10: float = 0.0,
    r20: float = 0.0,
    v: np.ndarray | None = None,
) -> np.ndarray:
    """Run the discrete ITD over a sampled reference (a test and analysis helper).

    Parameters
    ----------
    r : array_like, shape (K,)
        Reference at the instants k T, held over each period.
    T : float
        Control period, s.
    R, alpha, beta, gamma : float
        Table 2 parameters.
    form : int
        :data:`ITD_ERROR` (default) or :data:`ITD_LITERAL`.
    r10, r20 : float
        Initial r1 and r2.
    v : array_like, shape (K,), optional
        The reference's rate at each instant (the feedforward of
        :func:`itd_step`); zero (plain eq. 3) by default.

    Returns
    -------
    numpy.ndarray, shape (K, 2)
        ``[r1, r2]`` at each instant k T (before the step of that period).
    """
    r = np.ascontiguousarray(r, dtype=np.float64)
    rates = np.zeros_like(r) if v is None else np.ascontiguousarray(v, dtype=np.float64)
    if rates.shape != r.shape:
        raise ValueError(f"v must have the shape of r, {r.shape}; got {rates.shape}")
    out = np.empty((r.shape[0], 2))
    _run_itd(r, float(T), float(R), float(alpha), float(beta), float(gamma), int(form),
             float(r10), float(r20), rates, out)
    return out
