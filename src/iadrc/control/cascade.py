"""The quadrotor controller: the ONE compiled step for every controller kind.

:func:`quad_step` follows the controller contract of
:mod:`iadrc.sim.controller` (``step(t, x, ref, cstate, cparams, cmd, sig)``)
and dispatches on the kind code in ``cparams[0]`` (0 IADRC, 1 LPID, 2 NLPID;
:mod:`iadrc.control.layout`; 3 ``se3``, the geometric controller of
:mod:`iadrc.control.se3`, and 4 ``cascade``, the PX4-style cascade of
:mod:`iadrc.control.px4`, whose wrenches go straight to step 4's mixer). Per period:

1. if ``cparams[2]`` (position loop) is set, the x-y NLPIDs (or, with
   ``[position] controller = "adrc"``, an ADRC per axis) turn the position
   error into phi_d, theta_d and overwrite ref[3], ref[4]
   (:mod:`iadrc.control.position`; with ``[position] feedforward`` the
   reference's velocity and acceleration are fed forward);
2. four units on the outputs y = (-x[2], phi, theta, psi) with references
   (ref[2] altitude, ref[3], ref[4], ref[5]); with ``yaw_error = "shortest"``
   the measured psi is first unwrapped against the last step's
   (y = y_f + wrap(psi - y_f), wrap to (-pi, pi], :func:`iadrc.control.angle.
   wrap_pi`) and the psi reference is replaced by its equivalent nearest to
   it, ref[5] = y + wrap(ref[5] - y) (so recorded), which makes the psi error
   the shortest angle; the ITD's r1 (IADRC) or the previous error (PIDs) is
   kept on the same turn (:func:`_yaw_on_circle`);
3. the wrench: f_t = U_z, times the bounded 1/(cos phi cos theta) of the
   measured angles with ``[position] tilt_compensation`` (position loop on;
   :func:`iadrc.control.position.tilt_compensation`); for IADRC
   tau_x = b l U_phi, tau_y = b l U_theta,
   tau_z = d U_psi (U in rotor speeds squared, docs/readings.md#control-signal-units); for
   LPID/NLPID the unit outputs already are the torques in N m.

With the actuator and sensor options of the preset (``[options]``,
:mod:`iadrc.presets.schema`; codes in the tail of the row,
:mod:`iadrc.control.layout`) the step becomes:

2'. each measured output first passes the low-pass ``measurement_lowpass``
    (state y_f in cstate; y_f = y at the first step); with ``itd_start =
    "output"`` each IADRC unit's ITD starts at that first output (r1 = y,
    r2 = 0); the PID/NLPID integrators with ``anti_windup = "clamp"`` hold
    while the last step saturated their channel in the error's direction;
4.  the wrench is desaturated (``mixer = "priority"``,
    :func:`iadrc.control.mixer.desaturate_kernel`) or, to model what the
    plant will apply, clipped per rotor (:func:`~iadrc.control.mixer.
    clip_rotors_kernel`); the saturation direction of each channel is kept;
5.  only then the IADRC observers and ITDs advance (:func:`iadrc.control.
    iadrc.iadrc_advance`), each LESO with the unit's U (``observer_input =
    "commanded"``) or the applied wrench mapped back to U (``"applied"``:
    U_z = f_t (divided by the tilt-compensation factor when it is on),
    U_phi = tau_x/(b l), U_theta = tau_y/(b l), U_psi = tau_z/d,
    clipped to the unit's u_min/u_max), then through the motor lag
    ``observer_motor_tau`` (u_f += (1 - exp(-T/tau)) (u - u_f)). So the
    prediction for instant k + 1 uses the input the plant received over
    [kT, (k+1)T). With ``itd_feedforward = "reference"`` each ITD whose
    reference is the scenario's (z and psi; phi and theta too without the
    position loop, whose derived attitude references are not differenced)
    advances with the reference's rate from
    :func:`iadrc.control.position.reference_rates` (:mod:`iadrc.control.itd`);
    with ``"all"`` every ITD does, the derived phi_d, theta_d included.

With every option at its default this is exactly the arithmetic of
:func:`iadrc.control.iadrc.iadrc_step` and :func:`iadrc.control.pid.pid_step`
(bit-identical commands).

Parameter rows that cannot run (an unknown kind code, or a forward-Euler
observer with w_o T >= 2 written directly into a row) yield NaN commands, which
the simulator reports as ``nonfinite_command``; :func:`iadrc.control.pack_params`
refuses them up front.
"""

from __future__ import annotations

import math

from numba import njit

from ..vocab import (
    AW_CLAMP,
    ITD_START_OUTPUT,
    ITDFF_ALL,
    ITDFF_NONE,
    ITDFF_REFERENCE,
    KIND_CASCADE,
    KIND_IADRC,
    KIND_LPID,
    KIND_NLPID,
    KIND_SE3,
    MIXER_PRIORITY,
    OBSERVER_EULER,
    OBSIN_APPLIED,
    POSCTRL_ADRC,
    POSCTRL_NLPID,
    YAW_SHORTEST,
)
from .angle import wrap_pi
from .iadrc import iadrc_advance, iadrc_control
from .layout import (
    A_FLAT,
    A_MIXFLAGS,
    A_NUREF,
    A_POSHOLD,
    A_SAT,
    A_STARTED,
    A_UF,
    A_UREFHIST,
    A_WAPP,
    A_YF,
    H_DMODE,
    H_HOVER,
    H_ITD,
    H_KIND,
    H_LAW,
    H_OBS,
    H_POS,
    H_T,
    I_UMAX,
    I_UMIN,
    I_WO,
    KERNEL,
    N_BLOCKS,
    N_SIG_BASE,
    N_SIG_POS,
    N_STATE,
    N_UNIT_SIG,
    O_AW,
    O_ITDFF,
    O_ITDSTART,
    O_LPF,
    O_MIXER,
    O_MTAU,
    O_OBSIN,
    O_YAWERR,
    PLANT_OFF,
    POS_CTRL,
    POS_DRAGL,
    POS_DRAGQ,
    POS_FF,
    POS_FLAT,
    POS_OFF,
    POS_TILT,
    POS_TILTCOMP,
    S_EPREV,
    S_R1,
    S_YPREV,
    S_Z,
    STATE_STRIDE,
    UNIT_OFF,
    UNIT_STRIDE,
    X_WO,
)
from .leso import EULER_LIMIT
from .mixer import clip_rotors_kernel, desaturate_kernel
from .pid import pid_step_aw
from .position import (
    FLAT_RATES,
    FLAT_STRIDE,
    POS_AUX_STRIDE,
    position_step,
    reference_rates,
    tilt_compensation,
)
from .px4 import cascade_step
from .se3 import se3_step

__all__ = ["quad_step", "quad_reset"]


@njit(**KERNEL)
def _fail(cmd, sig):  # pragma: no cover - compiled
    for i in range(4):
        cmd[i] = math.nan
    for i in range(sig.shape[0]):
        sig[i] = math.nan


@njit(**KERNEL, inline="always")
def _row_ok(kind, obs, T, cparams):  # pragma: no cover - compiled
    """False for a row that cannot run.

    An unknown kind or x-y controller code, or a forward-Euler LESO (a unit's
    or the ADRC x-y's) with w_o T >= 2.
    """
    if kind == KIND_SE3 or kind == KIND_CASCADE:
        return True
    if kind != KIND_IADRC and kind != KIND_LPID and kind != KIND_NLPID:
        return False
    if kind == KIND_IADRC and obs == OBSERVER_EULER:
        for c in range(4):
            if not cparams[UNIT_OFF + c * UNIT_STRIDE + I_WO] * T < EULER_LIMIT:
                return False
    if cparams[H_POS] != 0.0:
        pc = cparams[POS_CTRL]
        if pc != POSCTRL_NLPID and pc != POSCTRL_ADRC:
            return False
        if pc == POSCTRL_ADRC and obs == OBSERVER_EULER:
            for a in range(2):
                if not cparams[POS_OFF + a * UNIT_STRIDE + X_WO] * T < EULER_LIMIT:
                    return False
    return True


@njit(**KERNEL, inline="always")
def _measure(c, x, cstate, T, w, started, unwrap):  # pragma: no cover - compiled
    """Output y of unit c (altitude -x[2], phi, theta, psi), low-passed when w > 0.

    With ``unwrap`` (after the first step) y is first moved by a multiple of
    2 pi to within pi of the last step's output, y = y_f + wrap(y - y_f), so a
    measured angle that wraps at +-180 degrees stays continuous. Then
    y_f(k) = y_f(k-1) + (1 - exp(-w T)) (y(k) - y_f(k-1)) (the exact ZOH pole
    exp(-w T)), y_f = y at the first step; stored in cstate[A_YF + c].
    """
    y = -x[2] if c == 0 else x[5 + c]
    if unwrap and started:
        y = cstate[A_YF + c] + wrap_pi(y - cstate[A_YF + c])
    if w > 0.0 and started:
        yf = cstate[A_YF + c]
        y = yf + (1.0 - math.exp(-w * T)) * (y - yf)
    cstate[A_YF + c] = y
    return y


@njit(**KERNEL, inline="always")
def _yaw_on_circle(kind, y, ref, s):  # pragma: no cover - compiled
    """``yaw_error = "shortest"``: ref[5] and the psi unit's state on the circle.

    ref[5] becomes y + wrap(ref[5] - y), the equivalent reference nearest to
    the (unwrapped) measured psi. The state that remembers a reference --
    the ITD's r1 (IADRC) or the previous error (PID/NLPID), both set from the
    raw reference at t = 0 -- is moved by a multiple of 2 pi to within pi of
    its current counterpart when it is further (only then, so a state already
    on the right turn keeps its bits).
    """
    ref[5] = y + wrap_pi(ref[5] - y)
    j = S_R1 if kind == KIND_IADRC else S_EPREV
    target = ref[5] if kind == KIND_IADRC else ref[5] - y
    if abs(s[j] - target) > math.pi:
        s[j] = target + wrap_pi(s[j] - target)


@njit(**KERNEL, inline="always")
def _unit(c, kind, r, y, uff, s, p, T, law, obs, dmode, hold, itd_init, sig):  # noqa: E501  # pragma: no cover
    """Unit c's output U at instant k (IADRC: observer and ITD not yet advanced)."""
    o = c * N_UNIT_SIG
    if kind == KIND_IADRC:
        if itd_init:
            s[0] = y
            s[1] = 0.0
        r1, r2, z1, z2, z3, u0, u = iadrc_control(r, y, s, p, T, law, obs, uff)
        sig[o] = r1
        sig[o + 1] = r2
        sig[o + 2] = z1
        sig[o + 3] = z2
        sig[o + 4] = z3
    else:
        u0, u = pid_step_aw(kind == KIND_NLPID, r, y, s, p, T, dmode, uff, hold, 0.0)
        sig[o] = r
        sig[o + 1] = 0.0
        sig[o + 2] = 0.0
        sig[o + 3] = 0.0
        sig[o + 4] = 0.0
    sig[o + 5] = u0
    sig[o + 6] = u
    return u


@njit(**KERNEL, inline="always")
def _actuate(cmd, cstate, cparams, mixer):  # pragma: no cover - compiled
    """The applied wrench (priority mixer or per-rotor clipping) and saturation directions."""
    wa = cstate[A_WAPP:A_WAPP + 4]
    for i in range(4):
        wa[i] = cmd[i]
    if mixer == MIXER_PRIORITY:
        cstate[A_MIXFLAGS] = desaturate_kernel(wa, cparams, PLANT_OFF)
    else:
        clip_rotors_kernel(wa, cparams, PLANT_OFF)
    for i in range(4):
        dlt = cmd[i] - wa[i]
        cstate[A_SAT + i] = 1.0 if dlt > 0.0 else (-1.0 if dlt < 0.0 else 0.0)
        if mixer == MIXER_PRIORITY:
            cmd[i] = wa[i]


@njit(**KERNEL, inline="always")
def _observer_input(c, u, uff, p, cstate, applied, scale, T, tau):  # pragma: no cover
    """The input the LESO of unit c models over the period (module docstring, step 5)."""
    if applied and cstate[A_SAT + c] != 0.0:
        u = cstate[A_WAPP + c] / scale
        if u > p[I_UMAX]:
            u = p[I_UMAX]
        elif u < p[I_UMIN]:
            u = p[I_UMIN]
    uo = u - uff
    if tau > 0.0:
        uf = cstate[A_UF + c]
        uo = uf + (1.0 - math.exp(-T / tau)) * (uo - uf)
        cstate[A_UF + c] = uo
    return uo


@njit(**KERNEL, inline="always")
def _advance_iadrc(ref, cstate, cparams, sig, T, obs, pos, applied, uff_z, kt, bl, dd):  # noqa: E501  # pragma: no cover
    """Step 5 of the module docstring: every IADRC unit's LESO and ITD to instant k + 1."""
    itdff = int(cparams[O_ITDFF])
    nu = int(cstate[A_NUREF])
    flat = pos and cparams[POS_FLAT] != 0.0 and cparams[POS_FF] != 0.0
    for c in range(4):
        v = 0.0
        if flat and (c == 1 or c == 2):
            # flatness: the derived attitude references' rates from the reference's jerk
            v = cstate[A_FLAT + FLAT_RATES + c - 1]
        elif itdff == ITDFF_ALL or (itdff == ITDFF_REFERENCE and not (pos and (c == 1 or c == 2))):
            hb = A_UREFHIST + 2 * c
            v, _ = reference_rates(ref[2 + c], cstate[hb], cstate[hb + 1], nu, T)
            cstate[hb + 1] = cstate[hb]
            cstate[hb] = ref[2 + c]
        up = cparams[UNIT_OFF + c * UNIT_STRIDE:UNIT_OFF + (c + 1) * UNIT_STRIDE]
        uo = _observer_input(c, sig[c * N_UNIT_SIG + 6], uff_z if c == 0 else 0.0, up,
                             cstate, applied, kt if c == 0 else (dd if c == 3 else bl),
                             T, cparams[O_MTAU])
        iadrc_advance(ref[2 + c], cstate[A_YF + c],
                      cstate[c * STATE_STRIDE:(c + 1) * STATE_STRIDE],
                      up, T, int(cparams[H_ITD]), obs, uo, v)
    if itdff != ITDFF_NONE:
        cstate[A_NUREF] = float(min(nu + 1, 2))


@njit(**KERNEL, inline="always")
def _whole_vehicle(kind, x, ref, cstate, cparams, cmd, T, pos, mixer):  # noqa: E501  # pragma: no cover
    """A whole-vehicle kind's period (se3, cascade): its wrench, then the mixer.

    The mixer's saturation directions are kept for the cascade's anti-windup
    (the wrench itself changes only with the priority mixer).
    """
    if kind == KIND_SE3:
        se3_step(x, ref, cstate, cparams, cmd, T, pos)
    else:
        cascade_step(x, ref, cstate, cparams, cmd, T, pos)
    _actuate(cmd, cstate, cparams, mixer)
    cstate[A_STARTED] = 1.0


@njit(**KERNEL)
def quad_step(t, x, ref, cstate, cparams, cmd, sig):  # pragma: no cover - compiled
    """Quadrotor controller step (controller contract of :mod:`iadrc.sim.controller`).

    Parameters
    ----------
    t : float
        Time, s (unused: the controller is time-invariant).
    x : float64[12]
        Measured state ``[x, y, z, u, v, w, phi, theta, psi, p, q, r]`` (NED).
    ref : float64[6]
        ``[x, y, altitude (up), phi, theta, psi]`` in m and rad; ref[3], ref[4]
        overwritten when the position loop runs.
    cstate : float64[N_STATE]
        Controller state (:mod:`iadrc.control.layout`), updated in place.
    cparams : float64[N_PARAMS]
        Parameter row (:mod:`iadrc.control.layout`).
    cmd : float64[4]
        Receives ``[f_t, tau_x, tau_y, tau_z]``, N and N m.
    sig : float64[28] or float64[32]
        Receives the signals of :func:`iadrc.control.layout.signal_names`.
    """
    kind = int(cparams[H_KIND])
    T = cparams[H_T]
    obs = int(cparams[H_OBS])
    if not _row_ok(kind, obs, T, cparams):
        _fail(cmd, sig)
        return
    mixer = int(cparams[O_MIXER])
    pos = cparams[H_POS] != 0.0
    if kind == KIND_SE3 or kind == KIND_CASCADE:
        _whole_vehicle(kind, x, ref, cstate, cparams, cmd, T, pos, mixer)
        return
    m = cparams[PLANT_OFF + 0]
    g = cparams[PLANT_OFF + 1]
    bl = cparams[PLANT_OFF + 5] * cparams[PLANT_OFF + 7]
    dd = cparams[PLANT_OFF + 6]
    applied = int(cparams[O_OBSIN]) == OBSIN_APPLIED
    aw = int(cparams[O_AW]) == AW_CLAMP
    started = cstate[A_STARTED] != 0.0
    itd_init = int(cparams[O_ITDSTART]) == ITD_START_OUTPUT and not started
    yaw_sh = int(cparams[O_YAWERR]) == YAW_SHORTEST
    flat = pos and cparams[POS_FLAT] != 0.0 and cparams[POS_FF] != 0.0
    tcomp = pos and cparams[POS_TILTCOMP] != 0.0 and not flat
    kt = tilt_compensation(x[6], x[7], cparams[POS_TILT]) if tcomp else 1.0

    if pos:
        s4 = 4 * STATE_STRIDE
        ax, ay, phd, thd = position_step(
            x, ref,
            cstate[s4:s4 + STATE_STRIDE], cstate[s4 + STATE_STRIDE:s4 + 2 * STATE_STRIDE],
            cparams[POS_OFF:POS_OFF + UNIT_STRIDE],
            cparams[POS_OFF + UNIT_STRIDE:POS_OFF + 2 * UNIT_STRIDE],
            T, g, cparams[POS_TILT], cparams[POS_FF] != 0.0,
            cstate[A_POSHOLD:A_POSHOLD + POS_AUX_STRIDE], int(cparams[POS_CTRL]), obs,
            flat, cstate[A_FLAT:A_FLAT + FLAT_STRIDE], cparams[POS_DRAGL:POS_DRAGQ + 1],
        )
        if flat:
            # the thrust for the desired (not the measured) attitude
            kt = tilt_compensation(phd, thd, cparams[POS_TILT])
            tcomp = True
        if sig.shape[0] >= N_SIG_POS:
            sig[N_SIG_BASE] = ax
            sig[N_SIG_BASE + 1] = ay
            sig[N_SIG_BASE + 2] = phd
            sig[N_SIG_BASE + 3] = thd

    uff_z = m * g if cparams[H_HOVER] != 0.0 else 0.0
    for c in range(4):
        y = _measure(c, x, cstate, T, cparams[O_LPF], started, yaw_sh and c == 3)
        if yaw_sh and c == 3:
            _yaw_on_circle(kind, y, ref, cstate[3 * STATE_STRIDE:4 * STATE_STRIDE])
        u = _unit(c, kind, ref[2 + c], y, uff_z if c == 0 else 0.0,
                  cstate[c * STATE_STRIDE:(c + 1) * STATE_STRIDE],
                  cparams[UNIT_OFF + c * UNIT_STRIDE:UNIT_OFF + (c + 1) * UNIT_STRIDE],
                  T, int(cparams[H_LAW]), obs, int(cparams[H_DMODE]),
                  cstate[A_SAT + c] if aw else 0.0, itd_init, sig)
        if c == 0:
            cmd[c] = kt * u if tcomp else u
        elif kind != KIND_IADRC:
            cmd[c] = u
        else:
            cmd[c] = (dd if c == 3 else bl) * u

    if mixer == MIXER_PRIORITY or applied or aw:
        _actuate(cmd, cstate, cparams, mixer)

    if kind == KIND_IADRC:
        _advance_iadrc(ref, cstate, cparams, sig, T, obs, pos, applied, uff_z, kt, bl, dd)
    cstate[A_STARTED] = 1.0


@njit(**KERNEL)
def quad_reset(x0, ref0, cstate):  # pragma: no cover - compiled
    """The controller state at t = 0 (:func:`iadrc.control.init_state` for one run).

    Parameters
    ----------
    x0 : float64[12]
        Initial plant state (NED, as :func:`quad_step`'s ``x``).
    ref0 : float64[6]
        Initial references ``[x, y, altitude, phi, theta, psi]``, m and rad.
    cstate : float64[N_STATE]
        Overwritten: per block (z, phi, theta, psi, x, y) r1 = r(0), r2 = 0,
        observer state [y(0), 0, 0], previous y = y(0), integral 0, previous
        error = r(0) - y(0); the option block zero (``started`` = 0).
    """
    for i in range(N_STATE):
        cstate[i] = 0.0
    for blk in range(N_BLOCKS):
        if blk == 0:
            y = -x0[2]
        elif blk < 4:
            y = x0[5 + blk]
        else:
            y = x0[blk - 4]
        r = ref0[2 + blk] if blk < 4 else ref0[blk - 4]
        o = blk * STATE_STRIDE
        cstate[o + S_R1] = r
        cstate[o + S_Z] = y
        cstate[o + S_YPREV] = y
        cstate[o + S_EPREV] = r - y
