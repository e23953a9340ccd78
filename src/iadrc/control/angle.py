"""Angles on the circle: the wrap to (-pi, pi] the yaw unit's shortest error uses."""

from __future__ import annotations

import math

from numba import njit

from .layout import KERNEL

__all__ = ["wrap_pi"]

_TWO_PI = 2.0 * math.pi


@njit(**KERNEL)
def wrap_pi(a):  # pragma: no cover - compiled
    """The angle ``a`` moved by a multiple of 2 pi into (-pi, pi].

    ``a - 2 pi ceil((a - pi) / (2 pi))`` (no ``%``, so that the C translation
    of the kernels needs no fmod convention).

    Parameters
    ----------
    a : float
        Angle, rad.

    Returns
    -------
    float
        The equivalent angle in (-pi, pi], rad (pi stays pi, -pi becomes pi).
    """
    return a - _TWO_PI * math.ceil((a - math.pi) / _TWO_PI)
