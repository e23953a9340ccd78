"""Per-step controller API: one call per control period, same compiled ``quad_step``.

Example::

    ctl = make_controller("iadrc", preset="tuned", T=0.01)
    ctl.reset(x0, ref0)
    wrench = ctl.step(measurement, reference)   # (12,), (6,) -> (4,) N, N m
    ctl.signals["phi.z3"]
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import defaults, validate
from ..errors import config_error
from ..params import QuadrotorParams
from ..presets import Preset
from ..vocab import KINDS, UNIT_CHANNELS
from . import layout as L
from .builder import build_controller
from .cascade import quad_step
from .itd import itd_substeps_float

if TYPE_CHECKING:
    from ..conditions import Vehicle

__all__ = ["StepController", "make_controller", "INPUT_BOUND"]

#: The largest magnitude of an entry of ``x0``, ``ref0``, a measurement or a
#: reference that the per-step API (and the C library of ``iadrc export c``, as
#: ``IADRC_INPUT_BOUND``) takes as input (m, m/s, rad, rad/s): far beyond any
#: flight (1000 km, 1000 km/s), and small enough that the controller's squares
#: and products of it stay finite in float as in double (1e12 against 3.4e38). A
#: larger entry is treated as a non-finite one: a reset refuses it, a step raises
#: or holds. Without this bound a finite 1e200 would be stepped into the state and
#: overflow every later step.
INPUT_BOUND = 1e6


class StepController:
    """A quadrotor controller stepped from Python, one control period per call.

    Runs :func:`iadrc.control.cascade.quad_step` (the function the batched
    simulator calls) on its own state, so the same inputs give the same
    commands as :func:`iadrc.sim.simulate`. Call :meth:`reset` first; a
    :meth:`step` without it resets from its own measurement and reference.

    Inputs are checked strictly: a measurement must have shape (12,) and a
    reference (6,) exactly (no reshaping of a (3, 4) array), of real numbers
    (complex values and strings are refused, :func:`iadrc.validate.real_array`).
    A NaN or infinite entry raises ``ValueError`` by default
    (``on_nonfinite="raise"``); with ``on_nonfinite="hold"`` the step instead
    returns the last good command and leaves the controller state untouched, so
    one bad sample cannot leave the observer NaN for ever (:attr:`n_held` counts
    such steps). Finite overflow is non-finite input too: an entry above
    :data:`INPUT_BOUND` in magnitude (a measurement of 1e308), and any step
    whose command, state or signals come out non-finite, raise or hold the same
    way, with the state, command and signals as before the step. The C library
    of ``iadrc export c`` applies the same rule.

    Attributes
    ----------
    T : float
        Control period, s.
    params : numpy.ndarray, shape (N_PARAMS,)
        The parameter row (may be edited between steps).
    state : numpy.ndarray, shape (N_STATE,)
        The controller state.
    signal_names : tuple of str
    last_reference : numpy.ndarray, shape (6,)
        The reference after the last step (with the position loop: phi_d,
        theta_d in entries 3, 4).
    k : int
        Number of steps since the reset (the time passed to the step is k T).
    n_held : int
        Steps since the reset that held the last command (``on_nonfinite="hold"``).
    """

    def __init__(self, kind: str, preset: Preset | str | Path = "paper", T: float = defaults.T,
                 plant: QuadrotorParams | None = None, position_loop: bool = False,
                 on_nonfinite: str = "raise", vehicle: Vehicle | str | Path | None = None
                 ) -> None:
        if on_nonfinite not in _ON_NONFINITE:
            raise config_error("on_nonfinite", on_nonfinite, f"one of {list(_ON_NONFINITE)}")
        self.on_nonfinite = on_nonfinite
        self.compiled = build_controller(kind, preset, T, plant, position_loop, vehicle)
        _check_step_work(self.compiled.params[0])
        self.T = float(T)
        self.params = self.compiled.params[0].copy()
        self.signal_names = self.compiled.signal_names
        self._sig = np.zeros(len(self.signal_names))
        self._cmd = np.zeros(4)
        self.state: np.ndarray | None = None
        self.last_reference = np.zeros(6)
        self.k = 0
        self.n_held = 0

    def reset(self, x0: np.ndarray | None = None, ref0: np.ndarray | None = None) -> None:
        """Initial state from the plant state ``x0`` (12,) and reference ``ref0`` (6,).

        Both default to zeros (hover at the origin, zero references).

        Raises
        ------
        ValueError
            For a wrong shape, an entry that is not a real number, is NaN,
            infinite or above :data:`INPUT_BOUND` in magnitude, or a reset state that is not
            finite; the controller is then left as it was (the C library's
            ``iadrc_reset`` returns ``IADRC_E_INPUT`` for the same inputs).
        """
        x0 = np.zeros(12) if x0 is None else _vec("x0", x0, 12)
        ref0 = np.zeros(6) if ref0 is None else _vec("ref0", ref0, 6)
        for name, v in (("x0", x0), ("ref0", ref0)):
            bad = np.flatnonzero(~np.isfinite(v))
            if bad.size:
                raise ValueError(f"{name} has non-finite entries at indices {bad.tolist()}")
            bad = np.flatnonzero(~(np.abs(v) <= INPUT_BOUND))
            if bad.size:
                raise ValueError(f"{name} has entries at indices {bad.tolist()} above "
                                 f"{INPUT_BOUND:g} in magnitude ({v[bad].tolist()}): not a "
                                 f"starting state (|entry| <= {INPUT_BOUND:g} allowed)")
        state = np.ascontiguousarray(self.compiled.init_state(x0[None], ref0[None])[0])
        if not np.all(np.isfinite(state)):
            raise ValueError("x0 and ref0 give a reset state that is not finite")
        self.state = state
        self._sig[:] = 0.0
        self._cmd[:] = 0.0
        self.k = 0
        self.n_held = 0

    def step(self, measurement: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """One control period.

        Parameters
        ----------
        measurement : array_like, shape (12,)
            Plant state ``[x, y, z, u, v, w, phi, theta, psi, p, q, r]`` (NED).
        reference : array_like, shape (6,)
            ``[x, y, altitude (up), phi, theta, psi]``, m and rad.

        Returns
        -------
        numpy.ndarray, shape (4,)
            ``[f_t, tau_x, tau_y, tau_z]`` in N and N m.

        Raises
        ------
        ValueError
            For a wrong shape, an entry that is not a real number (a
            :class:`~iadrc.errors.ConfigError`), or an entry that is NaN,
            infinite or above :data:`INPUT_BOUND` in magnitude, or a step that
            overflows, with ``on_nonfinite="raise"`` or before the first good
            step (there is no command to hold yet).
        """
        x = _vec("measurement", measurement, 12)
        ref = _vec("reference", reference, 6).copy()
        bad = []
        for name, v in (("measurement", x), ("reference", ref)):
            nonfinite = np.flatnonzero(~np.isfinite(v)).tolist()
            large = np.flatnonzero(np.isfinite(v) & (np.abs(v) > INPUT_BOUND)).tolist()
            if nonfinite:
                bad.append(f"{name} entries {nonfinite}")
            if large:
                bad.append(f"{name} entries {large} above {INPUT_BOUND:g} in magnitude")
        if bad:
            if self.on_nonfinite == "raise" or self.state is None:
                raise ValueError("non-finite input: " + "; ".join(bad)
                                 + ("" if self.state is not None else
                                    " (before the first good step)"))
            return self._hold()
        fresh = self.state is None
        if fresh:
            self.reset(x, ref)
        assert self.state is not None
        before = (self.state.copy(), self._cmd.copy(), self._sig.copy())
        quad_step(self.k * self.T, x, ref, self.state, self.params, self._cmd, self._sig)
        if not (np.all(np.isfinite(self._cmd)) and np.all(np.isfinite(self.state))
                and np.all(np.isfinite(self._sig))):
            # the arithmetic overflowed (a state driven far away, parameters edited out
            # of range): as if the input had been non-finite
            self.state[:], self._cmd[:], self._sig[:] = before
            if fresh:
                self.state = None
            if self.on_nonfinite == "raise" or fresh:
                raise ValueError("non-finite step: the command, state or signals came out "
                                 "NaN or infinite (the arithmetic overflowed, or params hold "
                                 "values out of range); the state is as before the step"
                                 + (" (before the first good step)" if fresh else ""))
            return self._hold()
        self.k += 1
        self.last_reference = ref
        return self._cmd.copy()

    def _hold(self) -> np.ndarray:
        """A held step: time passes, the command and the state stay."""
        self.k += 1
        self.n_held += 1
        return self._cmd.copy()

    @property
    def last_signals(self) -> np.ndarray:
        """Signals of the last step, shape (n_signals,), ordered as ``signal_names``."""
        return self._sig.copy()

    @property
    def signals(self) -> dict[str, float]:
        """Signals of the last step by name (e.g. ``"phi.z3"``)."""
        return {n: float(v) for n, v in zip(self.signal_names, self._sig, strict=True)}


_ON_NONFINITE = ("raise", "hold")


def _check_step_work(row: np.ndarray) -> None:
    """Refuse an ITD whose one control step needs more than MAX_STEP_SUBSTEPS sub-steps.

    One compiled call cannot be interrupted, so a step of unbounded work (an ITD R
    of 1e12 at T = 0.01 s: 1e10 RK4 sub-steps) is refused before the first step.
    """
    if int(row[L.H_KIND]) != KINDS.index("iadrc"):
        return
    T = float(row[L.H_T])
    for c, ch in enumerate(UNIT_CHANNELS):
        u = L.UNIT_OFF + c * L.UNIT_STRIDE
        R = float(row[u + L.I_R])
        n = itd_substeps_float(T, R, row[u + L.I_BETA], row[u + L.I_GAMMA])
        if not n <= defaults.MAX_STEP_SUBSTEPS:
            raise config_error(
                f"iadrc.{ch}.R", R, f"an ITD R whose control step needs at most "
                f"{defaults.MAX_STEP_SUBSTEPS:g} RK4 sub-steps (at T = {T:g} s this one needs "
                f"{n:.3g}): a smaller R or T")


def _vec(name: str, v: np.ndarray, n: int) -> np.ndarray:
    a = validate.real_array(name, v)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    return np.ascontiguousarray(a)


def make_controller(
    kind: str,
    preset: Preset | str | Path = "paper",
    T: float = defaults.T,
    plant: QuadrotorParams | None = None,
    position_loop: bool = False,
    on_nonfinite: str = "raise",
    vehicle: Vehicle | str | Path | None = None,
) -> StepController:
    """A :class:`StepController` (arguments as :func:`iadrc.control.build_controller`).

    ``on_nonfinite`` is ``"raise"`` (default) or ``"hold"``, see :class:`StepController`.
    ``vehicle`` (a :class:`iadrc.conditions.Vehicle`, a packaged name such as
    ``"paper"`` or a file) makes the vehicle's parameters with its rotor limits
    (``vehicle.to_params(rotor_limits=True)``) the controller's plant model, in
    place of ``plant``: the priority mixer, the applied observer input and the
    clamp anti-windup then use those limits.
    """
    return StepController(kind, preset, T, plant, position_loop, on_nonfinite, vehicle)
