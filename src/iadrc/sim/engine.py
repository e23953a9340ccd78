"""The compiled sampled-data loop.

Every control period T the controller's compiled ``step`` runs on the current
state and its output wrench is held while the plant is integrated with
fixed-step RK4 over ``nsub = T / h`` sub-steps. Runs are independent and are
spread over the cores with ``numba.prange``.

Time is kept as an integer count of sub-steps (``t = i h``), so event times and
the control grid never drift.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit, prange, types
from numba.core.errors import NumbaExperimentalFeatureWarning

from ..defaults import TIME_TOL
from ..events import disturbance_at_kernel, params_at_kernel
from ..model import (
    _mix_squares,
    derivatives_trig_kernel,
    mix_effective_kernel,
    mix_kernel,
    shifted_sincos,
    unmix_kernel,
)
from ..vocab import STATUS_NAMES, Status
from ..wind import drag_force_body, dryden_stationary_state, dryden_step, wind_ned
from .actuators import apply_faults, ground_contact, motor_lagged
from .rng import STREAM_MOTOR_NOISE, STREAM_TURBULENCE, normal4
from .sensors import sensor_active, sensor_measure
from .world import (
    D_AD,
    D_AXES,
    D_BD,
    D_CD,
    D_DD,
    D_S0,
    W_CLIN,
    W_CQUAD,
    W_DRAG,
    W_GROUND,
    W_GROUND_Z,
    W_IMPACT,
    W_MODEL,
    W_MOTOR_NOISE,
    W_RATE_DOWN,
    W_RATE_UP,
    W_STEADY,
    W_TURB,
    WS_DRYDEN,
    WS_OMEGA,
    WS_SENSOR,
    WS_STARTED,
    WS_STUCK,
)

__all__ = [
    "STATUS_NAMES", "STEP_SIGNATURE", "RECORD_SERIES", "RECORD_SERIES_WORLD", "rk4_hold",
    "rk4_world", "check_state", "run_batch", "run_batch_world",
]



# The loops take the controller step as a first-class function (one cached compilation
# serves every controller); numba warns that the feature is experimental whenever it
# compiles them. It is what the project relies on, tested: not news to a user. (numba may
# wrap the message in terminal colour codes, hence the leading ".*".)
warnings.filterwarnings("ignore", message=".*First-class function type feature is experimental",
                        category=NumbaExperimentalFeatureWarning)

_V = types.float64[::1]
_M = types.float64[:, ::1]
_C = types.float64[:, :, ::1]
_I = types.int64[::1]

#: Signature every compiled controller step is compiled to:
#: ``step(t, x, ref, cstate, cparams, cmd, sig) -> None`` with C-contiguous
#: float64 vectors. The batched loop takes the step as a first-class function of
#: this type, so one cached compilation of the loop serves every controller.
STEP_SIGNATURE = types.void(types.float64, _V, _V, _V, _V, _V, _V)

_B = types.boolean[::1]
_RUN_BATCH_SIGNATURE = types.void(
    types.FunctionType(STEP_SIGNATURE), types.int64, types.int64, types.int64,
    _M, _C, _C, _C, _M, types.int64, types.float64, types.int64, _V, _B,
    _C, _C, _C, _C, _C, _M, _M, _M, _M, _M, _I, _I, _I, _B,
)

#: Order of the flags of ``record`` in :func:`run_batch`.
RECORD_SERIES = ("states", "refs", "commands", "disturbances", "signals")


@njit(cache=True)
def next_event_time(ptab, dtab, t):  # pragma: no cover - compiled
    """The first parameter-change or disturbance start/end time after ``t`` (s), or inf."""
    tn = np.inf
    for k in range(ptab.shape[0]):
        if t + TIME_TOL < ptab[k, 0] < tn:
            tn = ptab[k, 0]
    for k in range(dtab.shape[0]):
        for c in (1, 2):
            if t + TIME_TOL < dtab[k, c] < tn:
                tn = dtab[k, c]
    return tn


@njit(cache=True, error_model="numpy", inline="always")
def _stage(x, xt, s0, c0, s1, c1, s2, c2, dt, kprev, wrench, p, d, out):  # pragma: no cover
    # eq. (2) at xt = x + dt kprev, with the Euler-angle trigonometry shifted from x's
    a0, b0 = shifted_sincos(s0, c0, x[6], dt * kprev[6])
    a1, b1 = shifted_sincos(s1, c1, x[7], dt * kprev[7])
    a2, b2 = shifted_sincos(s2, c2, x[8], dt * kprev[8])
    derivatives_trig_kernel(xt, a0, b0, a1, b1, a2, b2, wrench, p, d, out)


@njit(cache=True, error_model="numpy")
def rk4_hold(x, wrench, base_p, ptab, dtab, i0, nsub, h, p, d, k1, k2, k3, k4, xt, tn):  # noqa: E501
    """Advance ``x`` in place by ``nsub`` RK4 steps of ``h`` s with ``wrench`` held.

    Parameters
    ----------
    x : float64[12]
        State at sub-step index ``i0`` (time ``i0 * h``); overwritten.
    wrench : float64[4]
        Held control wrench, N and N m.
    base_p : float64[10]
        Plant vector before any scheduled change.
    ptab, dtab : float64[:, 4]
        Parameter-change and disturbance tables (see :mod:`iadrc.events`),
        evaluated at the start of a sub-step when an event time has been
        reached (both are piecewise constant in time).
    p, d : float64[10], float64[6]
        The plant vector and disturbance in force; kept between calls.
    k1, k2, k3, k4, xt : float64[12] work arrays.
    tn : float64[1]
        Time (s) from which ``p`` and ``d`` must be evaluated again; start a
        run with ``-inf``. Kept between calls.
    """
    hh = 0.5 * h
    h6 = h / 6.0
    for j in range(nsub):
        t = (i0 + j) * h
        if t + TIME_TOL >= tn[0]:
            params_at_kernel(base_p, ptab, t, p)
            disturbance_at_kernel(dtab, t, d)
            tn[0] = next_event_time(ptab, dtab, t)
        # libm trigonometry once per sub-step; the stages shift it (exactly)
        s0, c0 = math.sin(x[6]), math.cos(x[6])
        s1, c1 = math.sin(x[7]), math.cos(x[7])
        s2, c2 = math.sin(x[8]), math.cos(x[8])
        derivatives_trig_kernel(x, s0, c0, s1, c1, s2, c2, wrench, p, d, k1)
        for k in range(12):
            xt[k] = x[k] + hh * k1[k]
        _stage(x, xt, s0, c0, s1, c1, s2, c2, hh, k1, wrench, p, d, k2)
        for k in range(12):
            xt[k] = x[k] + hh * k2[k]
        _stage(x, xt, s0, c0, s1, c1, s2, c2, hh, k2, wrench, p, d, k3)
        for k in range(12):
            xt[k] = x[k] + h * k3[k]
        _stage(x, xt, s0, c0, s1, c1, s2, c2, h, k3, wrench, p, d, k4)
        for k in range(12):
            x[k] += h6 * (k1[k] + 2.0 * (k2[k] + k3[k]) + k4[k])


# Status codes written by the loop (iadrc.vocab.Status), as integers numba freezes in.
_OK = int(Status.OK)
_NONFINITE_STATE = int(Status.NONFINITE_STATE)
_TILT_LIMIT = int(Status.TILT_LIMIT)
_ALTITUDE_BOUND = int(Status.ALTITUDE_BOUND)
_SPEED_BOUND = int(Status.SPEED_BOUND)
_NONFINITE_COMMAND = int(Status.NONFINITE_COMMAND)


@njit(cache=True, inline="always")
def _all_finite(v):  # pragma: no cover - compiled
    """Whether every entry of a vector is finite.

    Parameters
    ----------
    v : float64[n]
        Any vector (a state, a wrench).

    Returns
    -------
    bool
        False if some entry is NaN or +-inf.
    """
    for c in range(v.shape[0]):
        if not math.isfinite(v[c]):
            return False
    return True


@njit(cache=True)
def check_state(x, bounds):  # pragma: no cover - compiled
    """Status code of a state against the run's bounds.

    Parameters
    ----------
    x : float64[12]
        State ``[x, y, z, u, v, w, phi, theta, psi, p, q, r]`` (m, m/s, rad, rad/s; NED).
    bounds : float64[4]
        ``[alt_min, alt_max, speed_max, tilt_max]``: altitude ``-z`` range (m),
        largest body-frame speed (m/s), largest |phi| and |theta| (rad).

    Returns
    -------
    int
        Index into :data:`STATUS_NAMES`: 0 ok, 1 a non-finite entry, 2 the tilt
        limit reached, 3 the altitude out of range, 4 the speed above its bound.
    """
    if not _all_finite(x):
        return _NONFINITE_STATE
    if abs(x[6]) >= bounds[3] or abs(x[7]) >= bounds[3]:
        return _TILT_LIMIT
    alt = -x[2]
    if alt < bounds[0] or alt > bounds[1]:
        return _ALTITUDE_BOUND
    if math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5]) > bounds[2]:
        return _SPEED_BOUND
    return _OK


@njit(cache=True)
def apply_rotor_limits(wrench, p, omega, sat, out):  # pragma: no cover - compiled
    """Clip a wrench through the inverse mixer and back (eq. 1).

    Parameters
    ----------
    wrench : float64[4]
        Commanded ``[f_t, tau_x, tau_y, tau_z]``, N and N m.
    p : float64[10]
        Plant vector in force (its rotor-speed bounds ``omega_min``, ``omega_max``, rad/s).
    omega : float64[4]
        Work array: the clipped rotor speeds, rad/s.
    sat : bool[4]
        Work array: which rotors hit a bound.
    out : float64[4]
        The wrench the clipped rotor speeds produce, N and N m; overwritten.

    Returns
    -------
    int
        Number of saturated rotors.
    """
    n = unmix_kernel(wrench, p, omega, sat)
    mix_kernel(omega, p, out)
    return n


# The per-step helpers below are inlined into the loop (inline="always") and
# kept flat: no calls and no nested helpers that take arrays. Then numba's
# reference-count pruning removes the increfs/decrefs of their array arguments;
# a helper that calls another function (or nests one) keeps them, at about
# 0.1 us per control step (measured: +5 to 9 % on a 50 s run).


@njit(cache=True, inline="always")
def _copy(dst, src):  # pragma: no cover - compiled
    """Copy a vector: ``dst[:] = src``.

    Parameters
    ----------
    dst : float64[m]
        Overwritten.
    src : float64[m]
        Values (any units).
    """
    for c in range(src.shape[0]):
        dst[c] = src[c]


@njit(cache=True, inline="always")
def _copy_row(dst, tab, k):  # pragma: no cover - compiled
    """Copy row ``k`` of a table: ``dst[:] = tab[k, :len(dst)]``, without making a view.

    Parameters
    ----------
    dst : float64[m]
        Overwritten.
    tab : float64[n, >= m]
        Table, e.g. the references at the control instants (m, rad).
    k : int
        Row.
    """
    for c in range(dst.shape[0]):
        dst[c] = tab[k, c]


@njit(cache=True, inline="always")
def _has_rotor_limits(p):  # pragma: no cover - compiled
    """Whether a plant vector bounds the rotor speeds.

    Parameters
    ----------
    p : float64[10]
        Plant vector; ``p[8]`` is ``omega_min``, ``p[9]`` ``omega_max`` (rad/s).

    Returns
    -------
    bool
        ``omega_min > 0`` or ``omega_max`` finite; False: ideal actuators.
    """
    return p[8] > 0.0 or p[9] < np.inf


@njit(cache=True, inline="always")
def _record_plant(record, r, k, x, applied, d, states, cmds, dists):  # pragma: no cover
    """Store the plant side of control step ``k`` of run ``r`` in the series that are recorded.

    Parameters
    ----------
    record : bool[5]
        One flag per series of :data:`RECORD_SERIES` (states, commands and
        disturbances are read here).
    r, k : int
        Run and control step.
    x : float64[12]
        State (m, m/s, rad, rad/s).
    applied : float64[4]
        Applied wrench ``[f_t, tau_x, tau_y, tau_z]``, N and N m.
    d : float64[6]
        Disturbance at the step, N and N m (read only when it is recorded).
    states, cmds, dists : float64[n_runs, n_steps + 1, 12 | 4 | 6]
        The series; one that is not recorded is not touched.
    """
    if record[0]:
        for c in range(12):
            states[r, k, c] = x[c]
    if record[2]:
        for c in range(4):
            cmds[r, k, c] = applied[c]
    if record[3]:
        for c in range(6):
            dists[r, k, c] = d[c]


@njit(cache=True, inline="always")
def _record_controller(record, r, k, ref, sig, refs_out, sigs):  # pragma: no cover - compiled
    """Store the controller side of control step ``k`` of run ``r`` in the series that are recorded.

    Parameters
    ----------
    record : bool[5]
        One flag per series of :data:`RECORD_SERIES` (references and signals
        are read here).
    r, k : int
        Run and control step.
    ref : float64[6]
        References as the controller left them (m, rad).
    sig : float64[n_sig]
        Controller signals.
    refs_out, sigs : float64[n_runs, n_steps + 1, 6 | n_sig]
        The series; one that is not recorded is not touched.
    """
    if record[1]:
        for c in range(6):
            refs_out[r, k, c] = ref[c]
    if record[4]:
        for c in range(sig.shape[0]):
            sigs[r, k, c] = sig[c]


@njit(cache=True, inline="always")
def _row(a, r):  # pragma: no cover - compiled
    """Row ``r mod len(a)`` of a batched input: inputs with fewer rows are used cyclically.

    Parameters
    ----------
    a : float64[m, ...]
        Batched input (m = 1: shared by every run).
    r : int
        Run index.

    Returns
    -------
    float64[...]
        A view of the row.
    """
    return a[r % a.shape[0]]


@njit(cache=True)
def _run_one(step, r, k_end, every, plant, refs, dtabs, ptabs, cparams, nsub, h, n_steps,
             bounds, record, states, refs_out, cmds, dists, sigs,
             xs, cstates, pv, dv, tnv, status, k_next, n_sat, active):  # pragma: no cover
    """Advance run ``r`` of :func:`run_batch` (arguments as there) up to control step ``k_end``.

    Every control step ``k`` (time ``k T``, ``T = nsub h`` s): check the state
    (a bound reached stops the run before the step), run the controller, stop
    on a non-finite wrench, clip it through the rotor limits if the plant has any, record the
    step (when ``k`` is a multiple of ``every``, as sample ``k // every``),
    then hold the wrench over ``nsub`` RK4 sub-steps. The run's state between
    calls lives in ``xs[r]`` (plant state), ``cstates[r]`` (controller state),
    ``pv[r]``, ``dv[r]``, ``tnv[r]`` (plant vector and disturbance in force,
    next event time), ``k_next[r]`` (next control step), ``n_sat[r]`` (steps
    with a saturated rotor) and ``active[r]`` (False once it ended:
    ``status[r]`` then says why, an index into :data:`STATUS_NAMES`).
    """
    if not active[r]:
        return
    # fresh local copies of the carried state (written back at the end): views into
    # the batch arrays made the loop about twice as slow (measured; possible aliasing)
    x = xs[r].copy()
    cs = cstates[r].copy()
    p = pv[r].copy()
    d = dv[r].copy()
    tn = tnv[r].copy()
    base_p = _row(plant, r)
    limit_rotors = _has_rotor_limits(base_p)
    dtab = _row(dtabs, r)
    ptab = _row(ptabs, r)
    cp = _row(cparams, r)
    rtab = _row(refs, r)
    # work arrays
    prec = np.empty(base_p.shape[0])
    drec = np.zeros(6)
    k1 = np.empty(12)
    k2 = np.empty(12)
    k3 = np.empty(12)
    k4 = np.empty(12)
    xt = np.empty(12)
    ref = np.empty(6)
    cmd = np.zeros(4)
    applied = np.zeros(4)
    omega = np.zeros(4)
    sat = np.zeros(4, dtype=np.bool_)
    sig = np.zeros(sigs.shape[2])
    T = nsub * h
    k = k_next[r]
    nsat = n_sat[r]
    while k < k_end:
        code = check_state(x, bounds)
        if code != _OK:
            status[r] = code
            active[r] = False
            break
        _copy_row(ref, rtab, k)
        step(k * T, x, ref, cs, cp, cmd, sig)
        if not _all_finite(cmd):
            status[r] = _NONFINITE_COMMAND
            active[r] = False
            break
        t_sub = k * nsub * h  # the same instant, exactly on the sub-step grid
        if limit_rotors:
            params_at_kernel(base_p, ptab, t_sub, prec)  # the bounds in force at t_sub
            if apply_rotor_limits(cmd, prec, omega, sat, applied) > 0:
                nsat += 1
        else:
            _copy(applied, cmd)
        if k % every == 0:
            if record[3]:
                disturbance_at_kernel(dtab, t_sub, drec)
            _record_plant(record, r, k // every, x, applied, drec, states, cmds, dists)
            _record_controller(record, r, k // every, ref, sig, refs_out, sigs)
        if k == n_steps:
            k += 1
            active[r] = False
            break
        rk4_hold(x, applied, base_p, ptab, dtab, k * nsub, nsub, h, p, d, k1, k2, k3, k4, xt, tn)
        k += 1
    _copy(xs[r], x)
    _copy(cstates[r], cs)
    _copy(pv[r], p)
    _copy(dv[r], d)
    _copy(tnv[r], tn)
    k_next[r] = k
    n_sat[r] = nsat


@njit(_RUN_BATCH_SIGNATURE, cache=True, parallel=True)
def run_batch(step, n_runs, k_end, every, plant, refs, dtabs, ptabs, cparams, nsub, h,
              n_steps, bounds, record, states, refs_out, cmds, dists, sigs,
              xs, cstates, pv, dv, tnv, status, k_next, n_sat, active):  # pragma: no cover
    """Advance ``n_runs`` closed loops in parallel up to control step ``k_end``.

    Called repeatedly with a growing ``k_end`` (:func:`iadrc.sim.simulate`
    runs a long batch in windows, so that Ctrl-C is seen between them); the
    state of every run is carried in ``xs``, ``cstates``, ``pv``, ``dv``,
    ``tnv``, ``k_next``, ``n_sat`` and ``active`` (see :func:`_run_one`), so
    the windows give exactly the results of one call.

    Inputs with a leading axis of 1 are shared by every run; otherwise run
    ``r`` uses row ``r mod m``. The controller contract is
    ``step(t, x, ref, cstate, cparams, cmd, sig)``: it reads the time (s), the
    measured state (12,) and the references (6,) (it may overwrite the
    references it derives, e.g. the position loop's attitude commands), updates
    its own state ``cstate`` in place, and writes the wrench (4,) and its
    internal signals ``sig``.

    A run whose plant has rotor-speed bounds (``omega_min > 0`` or a finite
    ``omega_max``) has its wrench clipped through the inverse mixer; otherwise
    actuators are ideal, as in the paper.

    ``record`` holds one flag per series of :data:`RECORD_SERIES`. Recorded
    arrays have shape ``(n_runs, n_steps // every + 1, ...)``: control step
    ``k`` is sample ``k // every`` when ``k`` is a multiple of ``every``;
    samples after a run ended are left untouched (the caller fills them with
    NaN). Call it with ``numba.set_parallel_chunksize(1)`` so that runs are
    handed to the threads one at a time and runs that stop early leave no core
    idle (:func:`iadrc.sim.simulate` does).
    """
    for r in prange(n_runs):
        _run_one(step, r, k_end, every, plant, refs, dtabs, ptabs, cparams, nsub, h, n_steps,
                 bounds, record, states, refs_out, cmds, dists, sigs,
                 xs, cstates, pv, dv, tnv, status, k_next, n_sat, active)


# ---------------------------------------------------------------------------
# The realistic world: actuators -> rigid body (eq. 1-2) -> ground, sensors -> controller
# ---------------------------------------------------------------------------

#: Series of :func:`run_batch_world`: those of :data:`RECORD_SERIES`, then the
#: controller's own (commanded) wrench, the rotor speeds and the measurements.
RECORD_SERIES_WORLD = RECORD_SERIES + ("commanded", "rotor_speeds", "measurements")

_RUN_BATCH_WORLD_SIGNATURE = types.void(
    types.FunctionType(STEP_SIGNATURE), types.int64, types.int64, types.int64,
    _M, _C, _C, _C, _M, types.int64, types.float64, types.int64, _V, _B,
    _C, _C, _C, _C, _C, _C, _C, _C,
    _M, _M, _M, _M, _M, _I, _I, _I, _B,
    _M, _C, _C, _M, _M, _I, _I, _M,
)

_MOTOR = 2
_LIMITED = 1

# The schedule look-ups and the ground contact (the same functions as iadrc.events' and
# iadrc.sim.actuators'), compiled to be inlined: a call left inside a function that takes
# arrays keeps numba's reference counting of all of them (two atomic operations per array
# and call). Called, they cost the realistic RK4 19 array arguments' increfs and decrefs per
# control period; inlined, the pruning removes them (measured: 38 atomic operations less per
# control step, gdb count; about 0.1 us per step)
_params_at_inline = njit(cache=True, inline="always")(params_at_kernel.py_func)
_disturbance_at_inline = njit(cache=True, inline="always")(disturbance_at_kernel.py_func)
_next_event_inline = njit(cache=True, inline="always")(next_event_time.py_func)
_ground_inline = njit(cache=True, inline="always")(ground_contact.py_func)


def _make_world_derivatives(drag: bool):
    """d/dt of the rigid body (eq. 2) at one RK4 stage, with or without drag (frozen).

    The wrench is the stage's own (the held one, or eq. (1) of the rotor
    speeds at the stage's time); the disturbance is the scheduled one plus,
    with ``drag``, the drag in the air-relative velocity.
    """

    @njit(cache=True, error_model="numpy", inline="always")
    def derivatives(xt, sph, cph, sth, cth, sps, cps, wrench, wrow, wned, p, d, dd,
                    out):  # pragma: no cover - compiled
        # the disturbance: the scheduled one, plus the drag (in dd) with drag; without, d itself
        dist = d
        if drag:
            for c in range(6):
                dd[c] = d[c]
            # drag in the air-relative velocity, body axes: the wind rotated by R^T (eq. 2.a)
            wn = wned[0]
            we = wned[1]
            wd = wned[2]
            ua = xt[3] - (cps * cth * wn + cth * sps * we - sth * wd)
            va = xt[4] - ((cps * sph * sth - cph * sps) * wn
                          + (cph * cps + sph * sps * sth) * we + cth * sph * wd)
            wa = xt[5] - ((sph * sps + cph * cps * sth) * wn
                          + (cph * sps * sth - cps * sph) * we + cph * cth * wd)
            speed = math.sqrt(ua * ua + va * va + wa * wa)
            dd[0] -= (wrow[W_CLIN] + wrow[W_CQUAD] * speed) * ua
            dd[1] -= (wrow[W_CLIN + 1] + wrow[W_CQUAD + 1] * speed) * va
            dd[2] -= (wrow[W_CLIN + 2] + wrow[W_CQUAD + 2] * speed) * wa
            dist = dd
        derivatives_trig_kernel(xt, sph, cph, sth, cth, sps, cps, wrench, p, dist, out)

    return derivatives


@njit(cache=True, error_model="numpy", inline="always")
def _lagged_wrench(x, omc, eff, decay_up, decay_down, p, commit, wr):  # pragma: no cover
    """Eq. (1) into ``wr`` of the rotor speeds ``x[12:16]`` after a lag of the given decays.

    ``commit``: the lagged speeds are also written to ``x[12:16]`` (the end of a
    sub-step); else they are only mixed (a stage inside it).
    """
    o0 = motor_lagged(x[12], omc[0], decay_up, decay_down)
    o1 = motor_lagged(x[13], omc[1], decay_up, decay_down)
    o2 = motor_lagged(x[14], omc[2], decay_up, decay_down)
    o3 = motor_lagged(x[15], omc[3], decay_up, decay_down)
    if commit:
        x[12] = o0
        x[13] = o1
        x[14] = o2
        x[15] = o3
    _mix_squares(eff[0] * (o0 * o0), eff[1] * (o1 * o1), eff[2] * (o2 * o2),
                 eff[3] * (o3 * o3), p, wr)


def _make_rk4_world(motor: bool, drag: bool):
    """The realistic RK4 specialised for a motor model and drag (frozen, so dead code is gone).

    Branching on them at run time inside the RK4 stages made the loop about 3x
    slower than the paper's, even where the branch was never taken (measured);
    specialised, the realistic loop costs 1.2-1.4x the paper's.

    With ``motor`` the rotor speeds follow their first-order lag in closed form
    (:func:`iadrc.sim.actuators.motor_lagged`: the command is held over the
    period): each stage's wrench is eq. (1) of the speeds at the stage's time,
    t (the previous sub-step's end), t + h/2 (stages 2 and 3) and t + h.
    """
    derivatives = _make_world_derivatives(drag)

    @njit(cache=True, error_model="numpy", inline="always")
    def stage(x, s0, c0, s1, c1, s2, c2, dt, kprev, xt, wrench, wrow, wned, p, d, dd,
              out):  # pragma: no cover - compiled
        for c in range(12):
            xt[c] = x[c] + dt * kprev[c]
        a0, b0 = shifted_sincos(s0, c0, x[6], dt * kprev[6])
        a1, b1 = shifted_sincos(s1, c1, x[7], dt * kprev[7])
        a2, b2 = shifted_sincos(s2, c2, x[8], dt * kprev[8])
        derivatives(xt, a0, b0, a1, b1, a2, b2, wrench, wrow, wned, p, d, dd, out)

    @njit(cache=True, error_model="numpy")
    def rk4(x, omc, eff, held, wrow, wned, base_p, ptab, dtab, i0, nsub, h, p, d, tn,
            k1, k2, k3, k4, xt, dd, wr):  # pragma: no cover - compiled
        ground = wrow[W_GROUND] != 0.0
        impact = wrow[W_IMPACT]
        z_ground = wrow[W_GROUND_Z]
        hh = 0.5 * h
        h6 = h / 6.0
        # the motors' decays over half a sub-step, and over a whole one (their squares)
        up_half = math.exp(-hh * wrow[W_RATE_UP]) if motor else 1.0
        down_half = math.exp(-hh * wrow[W_RATE_DOWN]) if motor else 1.0
        up_full = up_half * up_half
        down_full = down_half * down_half
        # wr holds eq. (1) of the rotor speeds at the sub-step's start (the previous
        # sub-step's end) unless it is fresh: the period's first, or the plant changed
        fresh = True
        wrench = wr if motor else held
        for j in range(nsub):
            t = (i0 + j) * h
            if t + TIME_TOL >= tn[0]:
                _params_at_inline(base_p, ptab, t, p)
                _disturbance_at_inline(dtab, t, d)
                tn[0] = _next_event_inline(ptab, dtab, t)
                fresh = True
            if motor and fresh:
                _mix_squares(eff[0] * (x[12] * x[12]), eff[1] * (x[13] * x[13]),
                             eff[2] * (x[14] * x[14]), eff[3] * (x[15] * x[15]), p, wr)
                fresh = False
            s0, c0 = math.sin(x[6]), math.cos(x[6])
            s1, c1 = math.sin(x[7]), math.cos(x[7])
            s2, c2 = math.sin(x[8]), math.cos(x[8])
            derivatives(x, s0, c0, s1, c1, s2, c2, wrench, wrow, wned, p, d, dd, k1)
            if motor:
                _lagged_wrench(x, omc, eff, up_half, down_half, p, False, wr)
            stage(x, s0, c0, s1, c1, s2, c2, hh, k1, xt, wrench, wrow, wned, p, d, dd, k2)
            stage(x, s0, c0, s1, c1, s2, c2, hh, k2, xt, wrench, wrow, wned, p, d, dd, k3)
            if motor:
                _lagged_wrench(x, omc, eff, up_full, down_full, p, True, wr)
            stage(x, s0, c0, s1, c1, s2, c2, h, k3, xt, wrench, wrow, wned, p, d, dd, k4)
            for c in range(12):
                x[c] += h6 * (k1[c] + 2.0 * (k2[c] + k3[c]) + k4[c])
            if ground and x[2] > z_ground:
                code = _ground_inline(x, impact, z_ground)
                if code != _OK:
                    return code
        return _OK

    return rk4


_rk4_held = _make_rk4_world(False, False)
_rk4_motor = _make_rk4_world(True, False)
_rk4_held_drag = _make_rk4_world(False, True)
_rk4_motor_drag = _make_rk4_world(True, True)


@njit(cache=True, inline="always")
def rk4_world(x, omc, eff, held, wrow, wned, base_p, ptab, dtab, i0, nsub, h, p, d, tn,
              k1, k2, k3, k4, xt, dd, wr):  # pragma: no cover - compiled
    """Advance the realistic plant by ``nsub`` RK4 steps of ``h`` s; the status of the ground.

    Parameters
    ----------
    x : float64[16]
        Rigid-body state (12, as eq. 2) and the four rotor speeds (rad/s) at
        sub-step ``i0``; overwritten. With the ``motor`` model the rotor speeds
        follow the first-order lag in closed form over each sub-step
        (:func:`iadrc.sim.actuators.motor_lagged`) and the wrench at each RK4
        stage is eq. (1) of the speeds at the stage's time; else the wrench
        ``held`` acts.
    omc, eff : float64[4]
        Commanded rotor speeds (rad/s) and rotor effectiveness, held.
    held : float64[4]
        Wrench held over the period when the rotor speeds are not states, N, N m.
    wrow : float64[N_WORLD]
        The run's world row (:mod:`iadrc.sim.world`): the actuator model, the
        motor constants, the drag coefficients (applied in the wind ``wned``
        when the vehicle has drag) and the ground.
    wned : float64[3]
        Wind velocity (N, E, D) held over the period, m/s.
    base_p, ptab, dtab, i0, nsub, h, p, d, tn
        As :func:`rk4_hold`.
    k1, k2, k3, k4, xt : float64[16]
        Work arrays (the RK4 stages use the first 12).
    dd : float64[6]
        Work array (disturbance plus drag).
    wr : float64[4]
        Work array (stage wrench).

    Returns
    -------
    int
        0, or ``Status.GROUND_IMPACT`` (the run ends at that sub-step).
    """
    motor = wrow[W_MODEL] == _MOTOR
    if wrow[W_DRAG] != 0.0:
        if motor:
            return _rk4_motor_drag(x, omc, eff, held, wrow, wned, base_p, ptab, dtab, i0, nsub,
                                   h, p, d, tn, k1, k2, k3, k4, xt, dd, wr)
        return _rk4_held_drag(x, omc, eff, held, wrow, wned, base_p, ptab, dtab, i0, nsub, h,
                              p, d, tn, k1, k2, k3, k4, xt, dd, wr)
    if motor:
        return _rk4_motor(x, omc, eff, held, wrow, wned, base_p, ptab, dtab, i0, nsub, h, p, d,
                          tn, k1, k2, k3, k4, xt, dd, wr)
    return _rk4_held(x, omc, eff, held, wrow, wned, base_p, ptab, dtab, i0, nsub, h, p, d, tn,
                     k1, k2, k3, k4, xt, dd, wr)


@njit(cache=True, inline="always")
def _dryden_unpack(drow, Ad, Bd, Cd, Dd, axes, S0):  # pragma: no cover - compiled
    """Copy a flat Dryden row (:mod:`iadrc.sim.world`) into its matrices."""
    for i in range(3):
        for a in range(2):
            Bd[i, a] = drow[D_BD + 2 * i + a]
            Cd[i, a] = drow[D_CD + 2 * i + a]
            for b in range(2):
                Ad[i, a, b] = drow[D_AD + 4 * i + 2 * a + b]
                S0[i, a, b] = drow[D_S0 + 4 * i + 2 * a + b]
        Dd[i] = drow[D_DD + i]
        for c in range(3):
            axes[i, c] = drow[D_AXES + 3 * i + c]


# eq. (1) and its clipped inverse (the same functions as iadrc.model's) and the sensor
# model (iadrc.sim.sensors'), compiled to be inlined into the once-per-period stages: a
# call costs numba's reference counting of the array arguments (the sensors inlined:
# about 0.4 ms less per realistic 50 s run, measured)
_unmix_inline = njit(cache=True, inline="always")(unmix_kernel.py_func)
_sensor_measure_inline = njit(cache=True, inline="always")(sensor_measure.py_func)
_mix_effective_inline = njit(cache=True, inline="always")(mix_effective_kernel.py_func)
_mix_inline = njit(cache=True, inline="always")(mix_kernel.py_func)


@njit(cache=True, inline="always")
def _actuate(cmd, prec, wrow, k, seed, run, ftab, t_sub, om, omc, eff, stuck, started, sat,
             applied):  # pragma: no cover - compiled
    """Commanded wrench -> rotor commands (clipped, noisy, faulted) -> applied wrench.

    Returns
    -------
    int
        Number of rotors the inverse mixer clipped (before noise and faults).
    """
    n = _unmix_inline(cmd, prec, omc, sat)
    std = wrow[W_MOTOR_NOISE]
    if std > 0.0:
        lo = prec[8]
        hi = prec[9]
        e0, e1, e2, e3 = normal4(seed, run, STREAM_MOTOR_NOISE, k, 0)
        omc[0] = min(max(omc[0] + std * e0, lo), hi)
        omc[1] = min(max(omc[1] + std * e1, lo), hi)
        omc[2] = min(max(omc[2] + std * e2, lo), hi)
        omc[3] = min(max(omc[3] + std * e3, lo), hi)
    if not started or wrow[W_MODEL] != _MOTOR:
        for i in range(4):
            om[i] = omc[i]        # limited: at once; motor: in steady state at the start
    apply_faults(ftab, t_sub, om, omc, eff, stuck)
    _mix_effective_inline(om, eff, prec, applied)
    return n


@njit(cache=True, inline="always")
def _turbulence(started, k, seed, run, Ad, Bd, Cd, Dd, S0, dstate, white, white6,
                turb):  # pragma: no cover - compiled
    """Advance the Dryden filters one control period (a stationary start at the first one)."""
    if not started:
        a, b, c, e = normal4(seed, run, STREAM_TURBULENCE, 0, 1)
        f, g, _, _ = normal4(seed, run, STREAM_TURBULENCE, 0, 2)
        white6[0, 0] = a
        white6[0, 1] = b
        white6[1, 0] = c
        white6[1, 1] = e
        white6[2, 0] = f
        white6[2, 1] = g
        dryden_stationary_state(S0, white6, dstate)
    a, b, c, _ = normal4(seed, run, STREAM_TURBULENCE, k, 0)
    white[0] = a
    white[1] = b
    white[2] = c
    dryden_step(dstate, Ad, Bd, Cd, Dd, white, turb)


@njit(cache=True, inline="always")
def _apply_world(uses_rotors, limit_rotors, cmd, prec, wrow, k, seed, run, ftab, t_sub, om, omc,
                 eff, stuck, started, sat, applied):  # pragma: no cover - compiled
    """The wrench the vehicle receives for command ``cmd``; 1 when a rotor was clipped, else 0."""
    if uses_rotors:
        n = _actuate(cmd, prec, wrow, k, seed, run, ftab, t_sub, om, omc, eff, stuck, started,
                     sat, applied)
    elif limit_rotors:
        n = _unmix_inline(cmd, prec, omc, sat)
        _mix_inline(omc, prec, applied)
    else:
        _copy(applied, cmd)
        n = 0
    return 1 if n > 0 else 0


@njit(cache=True, inline="always")
def _record_world(record, r, kr, x, dtab, t_sub, drag, wned, wrow, cmd, om, y, drec, vb, fd,
                  commanded, omegas, meas):  # pragma: no cover - compiled
    """Disturbance (scheduled + drag) into ``drec``; the world's own series of step ``kr``."""
    if record[3]:
        disturbance_at_kernel(dtab, t_sub, drec)
        if drag:
            _body_air_velocity(x, wned, vb)
            drag_force_body(vb, wrow[W_CLIN:W_CLIN + 3], wrow[W_CQUAD:W_CQUAD + 3], fd)
            for i in range(3):
                drec[i] += fd[i]
    if record[5]:
        for c in range(4):
            commanded[r, kr, c] = cmd[c]
    if record[6]:
        for c in range(4):
            omegas[r, kr, c] = om[c]
    if record[7]:
        for c in range(12):
            meas[r, kr, c] = y[c]


@njit(cache=True, inline="always")
def _load_rigid_body(xs, r, x, om):  # pragma: no cover - compiled
    """The realistic state ``x`` (16,) from run ``r``'s rigid body and the rotor speeds ``om``."""
    for c in range(12):
        x[c] = xs[r, c]
    for i in range(4):
        x[12 + i] = om[i]


@njit(cache=True, inline="always")
def _store_rigid_body(xs, r, x, om):  # pragma: no cover - compiled
    """Write ``x``'s rigid body back into run ``r``'s row and its rotor speeds into ``om``."""
    for c in range(12):
        xs[r, c] = x[c]
    for i in range(4):
        om[i] = x[12 + i]


@njit(cache=True, inline="always")
def _unpack_world_state(ws, om, stuck, dstate, sstate):  # pragma: no cover - compiled
    """Copy a run's carried world state (:mod:`iadrc.sim.world`) into its working arrays."""
    for i in range(4):
        om[i] = ws[WS_OMEGA + i]
        stuck[i] = ws[WS_STUCK + i]
    for i in range(3):
        dstate[i, 0] = ws[WS_DRYDEN + 2 * i]
        dstate[i, 1] = ws[WS_DRYDEN + 2 * i + 1]
    for c in range(sstate.shape[0]):
        sstate[c] = ws[WS_SENSOR + c]


@njit(cache=True, inline="always")
def _pack_world_state(ws, om, stuck, dstate, sstate, started):  # pragma: no cover - compiled
    """Write the working arrays back into a run's carried world state."""
    for i in range(4):
        ws[WS_OMEGA + i] = om[i]
        ws[WS_STUCK + i] = stuck[i]
    for i in range(3):
        ws[WS_DRYDEN + 2 * i] = dstate[i, 0]
        ws[WS_DRYDEN + 2 * i + 1] = dstate[i, 1]
    ws[WS_STARTED] = 1.0 if started else 0.0
    for c in range(sstate.shape[0]):
        ws[WS_SENSOR + c] = sstate[c]


# (at most 30 arguments: CPython 3.11 passes more as *args, which numba cannot inline)
@njit(cache=True, inline="always")
def _world_inputs(uses_rotors, limit_rotors, cmd, base_p, ptab, prec, wrow, k, seed, run, ftab,
                  t_sub, x, om, omc, eff, stuck, started, sat, applied):  # pragma: no cover
    """The applied wrench and rotor speeds (``x[12:16]``) of the next period; 1: a rotor clipped."""
    if uses_rotors or limit_rotors:
        _params_at_inline(base_p, ptab, t_sub, prec)   # the rotor constants in force
    for i in range(4):
        om[i] = x[12 + i]
    n = _apply_world(uses_rotors, limit_rotors, cmd, prec, wrow, k, seed, run, ftab, t_sub,
                     om, omc, eff, stuck, started, sat, applied)
    for i in range(4):
        x[12 + i] = om[i]
    return n


# _wind and _record_world are inlined and called only when they have work. Called instead
# (as before), their 20 and 18 array arguments cost an atomic incref and decref each per
# control period: inlined, a realistic run with drag is about 8 % faster and one with its
# series recorded about 3 % (single-threaded CPU time, alternating with the called version);
# an earlier measurement, before the loop's reference counting was reduced, had found
# inlining them 0.4 us per step slower
@njit(cache=True, inline="always")
def _wind(turbulent, drag, started, k, t_sub, seed, run, wrow, Ad, Bd, Cd, Dd, S0, axes, gtab,
          dstate, white, white6, turb, wned):  # pragma: no cover - compiled
    """The wind ``wned`` (NED, m/s) over the next period: steady, gusts, Dryden turbulence."""
    if turbulent:
        _turbulence(started, k, seed, run, Ad, Bd, Cd, Dd, S0, dstate, white, white6, turb)
    if drag:
        wind_ned(t_sub, wrow[W_STEADY:W_STEADY + 3], gtab, axes, turb, wned)


@njit(cache=True, inline="always")
def _measure(sensing, x, k, seed, run, sp, sstate, y, ref, rtab):  # pragma: no cover - compiled
    """The measurement ``y`` of the true state ``x`` and the references of step ``k``."""
    if sensing:
        _sensor_measure_inline(x, k, seed, run, sp, sstate, y)
    else:
        _copy(y, x)
    _copy_row(ref, rtab, k)


@njit(cache=True, inline="always")
def _records_world(record):  # pragma: no cover - compiled
    """Whether a series :func:`_record_world` writes is recorded (``record`` flags 3, 5-7)."""
    return record[3] or record[5] or record[6] or record[7]


@njit(cache=True, inline="always")
def _rk4_kind(wrow):  # pragma: no cover - compiled
    """The specialised RK4 of a world row: 3 motor and drag, 2 motor, 1 drag, 0 neither.

    Parameters
    ----------
    wrow : float64[N_WORLD]
        The run's world row (:mod:`iadrc.sim.world`).

    Returns
    -------
    int
        ``2 * motor + drag``, the choice :func:`rk4_world` makes.
    """
    return (2 if wrow[W_MODEL] == _MOTOR else 0) + (1 if wrow[W_DRAG] != 0.0 else 0)


@njit(cache=True)
def _run_one_world(step, r, k_end, every, plant, refs, dtabs, ptabs, cparams, nsub, h, n_steps,
                   bounds, record, states, refs_out, cmds, dists, sigs, commanded, omegas, meas,
                   xs, cstates, pv, dv, tnv, status, k_next, n_sat, active,
                   wrows, ftabs, gtabs, drows, sps, seeds, run_ids, wss):  # pragma: no cover
    """Advance run ``r`` of :func:`run_batch_world` up to control step ``k_end``.

    As :func:`_run_one`, with the pipeline of :mod:`iadrc.sim.world` around
    the rigid body: sensors between the plant and the controller, actuators
    (rotor limits, motor lag and noise, faults) and drag in wind before it, the
    ground after it. The world state (rotor speeds, stuck speeds, Dryden and
    sensor states) is carried in ``wss[r]``. Called for active runs only.
    """
    x = np.empty(16)           # the rigid body (12, RK4) and the rotor speeds (4, closed form)
    cs = cstates[r].copy()
    p = pv[r].copy()
    d = dv[r].copy()
    tn = tnv[r].copy()
    ws = wss[r]
    base_p = _row(plant, r)
    dtab = _row(dtabs, r)
    ptab = _row(ptabs, r)
    cp = _row(cparams, r)
    rtab = _row(refs, r)
    wrow = _row(wrows, r)
    ftab = _row(ftabs, r)
    gtab = _row(gtabs, r)
    sp = _row(sps, r)
    seed = seeds[r % seeds.shape[0]]
    run = run_ids[r]
    sensing = sensor_active(sp)
    uses_rotors = wrow[W_MODEL] != 0.0
    limit_rotors = _has_rotor_limits(base_p)
    turbulent = wrow[W_TURB] != 0.0
    drag = wrow[W_DRAG] != 0.0
    record_world = _records_world(record)
    rk4_kind = _rk4_kind(wrow)
    Ad = np.empty((3, 2, 2))
    Bd = np.empty((3, 2))
    Cd = np.empty((3, 2))
    Dd = np.empty(3)
    axes = np.empty((3, 3))
    S0 = np.empty((3, 2, 2))
    _dryden_unpack(_row(drows, r), Ad, Bd, Cd, Dd, axes, S0)
    dstate = np.empty((3, 2))
    sstate = np.empty(ws.shape[0] - WS_SENSOR)
    om = np.empty(4)
    stuck = np.empty(4)
    _unpack_world_state(ws, om, stuck, dstate, sstate)
    _load_rigid_body(xs, r, x, om)
    started = ws[WS_STARTED] != 0.0
    # work arrays
    prec = np.empty(base_p.shape[0])
    drec = np.zeros(6)
    k1 = np.empty(16)
    k2 = np.empty(16)
    k3 = np.empty(16)
    k4 = np.empty(16)
    xt = np.empty(16)
    dd = np.empty(6)
    wr = np.empty(4)
    ref = np.empty(6)
    cmd = np.zeros(4)
    applied = np.zeros(4)
    omc = np.zeros(4)
    eff = np.ones(4)
    sat = np.zeros(4, dtype=np.bool_)
    y = np.empty(12)
    white = np.empty(3)
    white6 = np.empty((3, 2))
    turb = np.zeros(3)
    wned = np.zeros(3)
    vb = np.zeros(3)
    fd = np.zeros(3)
    sig = np.zeros(sigs.shape[2])
    T = nsub * h
    k = k_next[r]
    nsat = n_sat[r]
    while k < k_end:
        code = check_state(x, bounds)
        if code != _OK:
            status[r] = code
            active[r] = False
            break
        _measure(sensing, x, k, seed, run, sp, sstate, y, ref, rtab)
        step(k * T, y, ref, cs, cp, cmd, sig)
        if not _all_finite(cmd):
            status[r] = _NONFINITE_COMMAND
            active[r] = False
            break
        t_sub = k * nsub * h
        nsat += _world_inputs(uses_rotors, limit_rotors, cmd, base_p, ptab, prec, wrow, k, seed,
                              run, ftab, t_sub, x, om, omc, eff, stuck, started, sat, applied)
        if turbulent or drag:
            _wind(turbulent, drag, started, k, t_sub, seed, run, wrow, Ad, Bd, Cd, Dd, S0, axes,
                  gtab, dstate, white, white6, turb, wned)
        started = True
        if k % every == 0:
            kr = k // every
            if record_world:
                _record_world(record, r, kr, x, dtab, t_sub, drag, wned, wrow, cmd, om, y, drec,
                              vb, fd, commanded, omegas, meas)
            _record_plant(record, r, kr, x, applied, drec, states, cmds, dists)
            _record_controller(record, r, kr, ref, sig, refs_out, sigs)
        if k == n_steps:
            k += 1
            active[r] = False
            break
        # the specialised RK4 (rk4_world's choice) called from here: through the inlined
        # rk4_world, or any function between, its 19 array arguments were bound anew every
        # period, each with an incref and a decref that numba's pruning cannot remove
        # around a call (atomic operations; 38 per control step, gdb count)
        if rk4_kind == 3:
            code = _rk4_motor_drag(x, omc, eff, applied, wrow, wned, base_p, ptab, dtab, k * nsub,
                                   nsub, h, p, d, tn, k1, k2, k3, k4, xt, dd, wr)
        elif rk4_kind == 2:
            code = _rk4_motor(x, omc, eff, applied, wrow, wned, base_p, ptab, dtab, k * nsub,
                              nsub, h, p, d, tn, k1, k2, k3, k4, xt, dd, wr)
        elif rk4_kind == 1:
            code = _rk4_held_drag(x, omc, eff, applied, wrow, wned, base_p, ptab, dtab, k * nsub,
                                  nsub, h, p, d, tn, k1, k2, k3, k4, xt, dd, wr)
        else:
            code = _rk4_held(x, omc, eff, applied, wrow, wned, base_p, ptab, dtab, k * nsub,
                             nsub, h, p, d, tn, k1, k2, k3, k4, xt, dd, wr)
        k += 1
        if code != _OK:
            status[r] = code
            active[r] = False
            break
    _store_rigid_body(xs, r, x, om)
    _copy(cstates[r], cs)
    _copy(pv[r], p)
    _copy(dv[r], d)
    _copy(tnv[r], tn)
    _pack_world_state(ws, om, stuck, dstate, sstate, started)
    k_next[r] = k
    n_sat[r] = nsat


@njit(cache=True, inline="always")
def _body_air_velocity(x, wned, out):  # pragma: no cover - compiled
    """Velocity relative to the air in body axes: ``(u, v, w) - R^T wned`` (eq. 2.a's R), m/s."""
    sph, cph = math.sin(x[6]), math.cos(x[6])
    sth, cth = math.sin(x[7]), math.cos(x[7])
    sps, cps = math.sin(x[8]), math.cos(x[8])
    wn = wned[0]
    we = wned[1]
    wd = wned[2]
    out[0] = x[3] - (cps * cth * wn + cth * sps * we - sth * wd)
    out[1] = x[4] - ((cps * sph * sth - cph * sps) * wn + (cph * cps + sph * sps * sth) * we
                     + cth * sph * wd)
    out[2] = x[5] - ((sph * sps + cph * cps * sth) * wn + (cph * sps * sth - cps * sph) * we
                     + cph * cth * wd)


@njit(_RUN_BATCH_WORLD_SIGNATURE, cache=True, parallel=True)
def run_batch_world(step, n_runs, k_end, every, plant, refs, dtabs, ptabs, cparams, nsub, h,
                    n_steps, bounds, record, states, refs_out, cmds, dists, sigs, commanded,
                    omegas, meas, xs, cstates, pv, dv, tnv, status, k_next, n_sat, active,
                    wrows, ftabs, gtabs, drows, sps, seeds, run_ids, wss):  # pragma: no cover
    """:func:`run_batch` in the realistic world of :mod:`iadrc.sim.world`.

    Arguments as :func:`run_batch`, plus: ``commanded``, ``omegas``, ``meas``
    (the series ``commanded``, ``rotor_speeds``, ``measurements`` of
    :data:`RECORD_SERIES_WORLD`, flags 5-7 of ``record``); ``wrows``,
    ``ftabs``, ``gtabs``, ``drows``, ``sps``, ``seeds`` (world rows, fault
    tables, gust tables, Dryden rows, sensor rows, seeds; run ``r`` uses row
    ``r mod m``); ``run_ids`` (int64[n_runs], the identity of each run in the
    random streams, so a run's noise does not depend on its place in the
    batch); ``wss`` (world states, carried). ``cmds`` records the wrench the
    rotors apply at each control instant, ``commanded`` the controller's.
    """
    for r in prange(n_runs):
        if active[r]:
            _run_one_world(step, r, k_end, every, plant, refs, dtabs, ptabs, cparams, nsub, h,
                           n_steps, bounds, record, states, refs_out, cmds, dists, sigs,
                           commanded, omegas, meas, xs, cstates, pv, dv, tnv, status, k_next,
                           n_sat, active, wrows, ftabs, gtabs, drows, sps, seeds, run_ids, wss)
