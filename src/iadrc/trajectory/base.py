"""The common interface of every trajectory: positions and their time derivatives.

A trajectory is a function of time ``t`` (s) to the four channels of
:data:`iadrc.vocab.TRAJECTORY_CHANNELS`: the position ``x, y`` (m, the
simulator's x-y axes), the altitude ``z`` (m, positive up) and the heading
``psi`` (rad). :meth:`Trajectory.evaluate` gives one derivative order,
:meth:`Trajectory.derivatives` all of them up to the snap, in SI units
(m, m/s, m/s^2, m/s^3, m/s^4; rad, rad/s, ...).
"""

from __future__ import annotations

import numpy as np

from ..vocab import TRAJECTORY_CHANNELS

__all__ = ["Trajectory", "MAX_ORDER", "ORDER_NAMES", "as_times", "check_order"]

#: Highest derivative order a trajectory gives (the snap).
MAX_ORDER = 4
#: Name of each derivative order, 0 to :data:`MAX_ORDER`.
ORDER_NAMES = ("position", "velocity", "acceleration", "jerk", "snap")


def as_times(t: np.ndarray | float) -> np.ndarray:
    """``t`` as a 1-D float array of instants (s); a scalar becomes shape (1,)."""
    return np.atleast_1d(np.asarray(t, dtype=float)).ravel()


def check_order(order: int) -> int:
    """``order`` checked to be an integer in ``[0, MAX_ORDER]``."""
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or not (
            0 <= order <= MAX_ORDER):
        raise ValueError(f"order = {order!r}: an integer in [0, {MAX_ORDER}]")
    return int(order)


class Trajectory:
    """A reference trajectory of the position and heading (base class).

    Subclasses implement :meth:`evaluate`. Every trajectory defines the
    columns ``x, y, z, psi`` of its arrays; :attr:`channels` says which of them
    it *owns* (a trajectory without a heading leaves ``psi`` to the scenario's
    ``[reference]``; its ``psi`` column is then 0).

    Attributes
    ----------
    channels : tuple of str
        The channels the trajectory defines, among :data:`TRAJECTORY_CHANNELS`.
    """

    channels: tuple[str, ...] = TRAJECTORY_CHANNELS[:3]

    def evaluate(self, t: np.ndarray | float, order: int = 0) -> np.ndarray:
        """The ``order``-th time derivative at the instants ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Instants, s (a scalar counts as one instant).
        order : int
            0 position (m, rad), 1 velocity (m/s, rad/s), 2 acceleration,
            3 jerk, 4 snap (m/s^4, rad/s^4).

        Returns
        -------
        numpy.ndarray, shape (n, 4)
            Columns ``x, y, z, psi`` (:data:`iadrc.vocab.TRAJECTORY_CHANNELS`).
        """
        raise NotImplementedError

    def derivatives(self, t: np.ndarray | float, max_order: int = MAX_ORDER) -> np.ndarray:
        """The position and its derivatives up to ``max_order`` at the instants ``t``.

        Parameters
        ----------
        t : array_like, shape (n,)
            Instants, s.
        max_order : int
            Highest order, at most :data:`MAX_ORDER` (4, the snap).

        Returns
        -------
        numpy.ndarray, shape (n, max_order + 1, 4)
            ``out[:, k]`` is :meth:`evaluate` ``(t, k)``, SI units.
        """
        check_order(max_order)
        return np.stack([self.evaluate(t, k) for k in range(max_order + 1)], axis=1)

    def position(self, t: np.ndarray | float) -> np.ndarray:
        """The position ``x, y, z`` (m) and heading ``psi`` (rad), shape (n, 4)."""
        return self.evaluate(t, 0)
