"""Flat layouts of the controller's parameter, state and signal vectors.

One parameter row (``cparams``, float64[:data:`N_PARAMS`]) drives the single
compiled step :func:`iadrc.control.cascade.quad_step` for every controller
kind, so a tuner can write many candidate rows into one array::

    [0:8]     header: kind, T, position_loop, itd_form, law, observer,
              hover_feedforward, pid_derivative (codes: iadrc.vocab)
    [8:18]    the controller's plant model (nominal m, g, Ix, Iy, Iz, b, d, l,
              omega_min, omega_max: iadrc.params.PARAM_INDEX); the controller uses
              m, g (hover feed-forward) and b, l, d (U to torque, IADRC only)
    [18:82]   four unit blocks of 16, channels z, phi, theta, psi; the meaning of
              each slot depends on the kind and follows the field order of the
              preset dataclasses (IADRCUnit, LPIDUnit, NLPIDUnit)
    [82:98]   position x block: NLPIDUnit order, or PositionADRCAxis order with
              ``[position] controller = "adrc"`` (the code in [125])
    [98:114]  position y block
    [114]     tilt limit of the position loop, rad
    [115:121] actuator and sensor options (codes: iadrc.vocab; numbers in SI):
              mixer, observer_input, itd_start, anti_windup,
              measurement_lowpass (rad/s), observer_motor_tau (s)
    [121]     position.tilt_compensation (0/1): f_t / (cos phi cos theta), bounded
    [122]     position.feedforward (0/1): the reference's velocity and
              acceleration fed forward in the x-y loop
    [123]     options.yaw_error (code): the psi error on the line or the circle
    [124]     options.itd_feedforward (code): the IADRC ITDs' reference-rate feedforward
    [125]     position.controller (code, iadrc.vocab.POSITION_CONTROLLERS): the x-y
              controller, NLPID or ADRC
    [126]     position.flatness (0/1): the differential-flatness feedforward of
              attitude and thrust (iadrc.control.position.flat_attitude)

:func:`iadrc.control.param_layout` turns this into names such as
``"phi.k11"`` (unit gains), ``"x.k11"`` (position loop), ``"T"`` and
``"plant.m"``. Unused slots are 0.

Controller state (``cstate``, float64[:data:`N_STATE`]): six blocks of 8
(z, phi, theta, psi, x, y), each ``[r1, r2, zs1, zs2, zs3, y_prev, integral,
e_prev]``: ITD state, stored LESO state, previous measurement, integral of the
error and previous error (the PID/NLPID slots). The position blocks use the
last three (NLPID) or the observer slots (ADRC: the ESO of the axis). Then
one block of :data:`AUX_STRIDE` (at :data:`AUX_OFF` = 48) for the actuator
and sensor options, slots relative to it:

    [0]       started: 0 before the first step, 1 after (first-step handling:
              low-pass and ``itd_start = "output"`` initialisation)
    [1:5]     y_f: the output each unit saw at the last step (z, phi, theta,
              psi; the low-pass state when ``measurement_lowpass`` > 0)
    [5:9]     u_f: the motor-lag state of the U fed to each LESO (minus the
              hover feed-forward), ``observer_motor_tau`` > 0
    [9:13]    applied wrench of the last step ``[f_t, tau_x, tau_y, tau_z]``
              (after the priority mixer, or the per-rotor clipping of the
              controller's plant model); written when an option needs it
    [13:17]   saturation direction of each channel at the last step: +1 the
              wrench channel was reduced from above, -1 raised from below, 0 not
    [17]      mixer flags of the last step: 1 roll/pitch, 2 collective, 4 yaw
              reduced (bit sum; ``mixer = "priority"``)
    [18:20]   tilt saturation direction of the x and y loops at the last step
              (+1 the axis' acceleration was reduced from above by the tilt
              limit, -1 raised from below, 0 not): their integrators hold
    [20:24]   the x-y references of the two previous steps, x(k-1), x(k-2),
              y(k-1), y(k-2), m (``position.feedforward``)
    [24]      number of x-y reference samples seen, capped at 2
              (``position.feedforward``)
    [25:33]   the four units' references of the two previous steps, r(k-1),
              r(k-2) per unit z, phi, theta, psi (``itd_feedforward``)
    [33]      number of unit reference samples seen, capped at 2
              (``itd_feedforward``)
    [34:41]   ``position.flatness``: x(k-3), y(k-3), the altitude references
              z(k-1), z(k-2), samples seen (capped at 3), and the derived
              attitude references' rates phi_d', theta_d' (rad/s) fed to the
              IADRC attitude ITDs

The slot constants below are module-level integers that numba freezes into the
compiled kernels (the package's cache stamp, :mod:`iadrc._jitcache`, recompiles
every kernel after an edit here). :func:`_check_slots` ties them to the preset
dataclasses at import time.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from .. import _jitcache  # noqa: F401  (the package-wide cache stamp, before any @njit)
from ..params import N_PLANT
from ..presets import IADRCUnit, LPIDUnit, NLPIDUnit, PositionADRCAxis
from ..vocab import POSITION_CHANNELS, UNIT_CHANNELS

# The codes stored in the header (controller kind, structural options) are the
# indices of iadrc.vocab.KINDS and iadrc.vocab.OPTION_CHOICES.

#: numba options of every control kernel: cached; no ZeroDivisionError checks
#: (``error_model="numpy"``: x/0 gives inf or NaN, which the simulator reports);
#: strict IEEE arithmetic (no ``fastmath``): with contraction (FMA) allowed a
#: freshly compiled loop and the same loop loaded from the cache gave results
#: differing by 1e-13 to 1e-12 (and a machine without FMA would differ too), which
#: breaks bit-identical reproduction; the price is about 10 % of a run.
KERNEL: dict[str, Any] = {
    "cache": True,
    "error_model": "numpy",
    "fastmath": False,
}

# --- parameter row ----------------------------------------------------------
H_KIND = 0
H_T = 1
H_POS = 2
H_ITD = 3
H_LAW = 4
H_OBS = 5
H_HOVER = 6
H_DMODE = 7
N_HEADER = 8
PLANT_OFF = N_HEADER
UNIT_OFF = PLANT_OFF + N_PLANT
UNIT_STRIDE = 16
POS_OFF = UNIT_OFF + 4 * UNIT_STRIDE
POS_TILT = POS_OFF + 2 * UNIT_STRIDE
OPT_OFF = POS_TILT + 1
O_MIXER = OPT_OFF
O_OBSIN = OPT_OFF + 1
O_ITDSTART = OPT_OFF + 2
O_AW = OPT_OFF + 3
O_LPF = OPT_OFF + 4
O_MTAU = OPT_OFF + 5
POS_TILTCOMP = OPT_OFF + 6
POS_FF = OPT_OFF + 7
O_YAWERR = OPT_OFF + 8
O_ITDFF = OPT_OFF + 9
POS_CTRL = OPT_OFF + 10
POS_FLAT = OPT_OFF + 11
#: the vehicle's still-air drag per unit mass in x-y, linear (1/s) and quadratic (1/m),
#: which the x-y feedforward adds for the reference's velocity (iadrc.control.position)
POS_DRAGL = OPT_OFF + 12
POS_DRAGQ = OPT_OFF + 13
N_PARAMS = OPT_OFF + 14

#: Names of the option slots O_MIXER .. O_MTAU (param_layout: "options.<name>").
OPTION_SLOT_NAMES = ("options.mixer", "options.observer_input", "options.itd_start",
                     "options.anti_windup", "options.measurement_lowpass",
                     "options.observer_motor_tau")

HEADER_NAMES = ("kind", "T", "position_loop", "options.itd_form", "options.law",
                "options.observer", "options.hover_feedforward", "options.pid_derivative")

# slots inside an IADRC unit block (IADRCUnit field order)
I_WO, I_B0, I_R, I_ALPHA, I_BETA, I_GAMMA = 0, 1, 2, 3, 4, 5
I_K11, I_K12, I_K21, I_K22, I_MU1, I_MU2, I_A1, I_A2 = 6, 7, 8, 9, 10, 11, 12, 13
I_UMIN, I_UMAX = 14, 15
# slots inside an LPID block (LPIDUnit field order)
P_KP, P_KD, P_KI, P_ILIM, P_UMIN, P_UMAX = 0, 1, 2, 3, 4, 5
# slots inside an NLPID block (NLPIDUnit field order)
N_K11, N_K12, N_K21, N_K22, N_K31, N_K32 = 0, 1, 2, 3, 4, 5
N_MU1, N_MU2, N_MU3, N_A1, N_A2, N_A3 = 6, 7, 8, 9, 10, 11
N_ILIM, N_UMIN, N_UMAX = 12, 13, 14
# slots inside an ADRC x-y block (PositionADRCAxis field order)
X_WO, X_B0, X_KP, X_KD, X_UMIN, X_UMAX = 0, 1, 2, 3, 4, 5

UNIT_FIELDS = {
    "iadrc": tuple(f.name for f in fields(IADRCUnit)),
    "lpid": tuple(f.name for f in fields(LPIDUnit)),
    "nlpid": tuple(f.name for f in fields(NLPIDUnit)),
}
#: Fields of a position block per x-y controller (``[position] controller``).
POSITION_FIELDS = {"nlpid": tuple(f.name for f in fields(NLPIDUnit)),
                   "adrc": tuple(f.name for f in fields(PositionADRCAxis))}


def _check_slots() -> None:
    expect = {
        "iadrc": {"omega_o": I_WO, "b0": I_B0, "R": I_R, "alpha": I_ALPHA, "beta": I_BETA,
                  "gamma": I_GAMMA, "k11": I_K11, "k12": I_K12, "k21": I_K21, "k22": I_K22,
                  "mu1": I_MU1, "mu2": I_MU2, "alpha1": I_A1, "alpha2": I_A2,
                  "u_min": I_UMIN, "u_max": I_UMAX},
        "lpid": {"kp": P_KP, "kd": P_KD, "ki": P_KI, "int_limit": P_ILIM, "u_min": P_UMIN,
                 "u_max": P_UMAX},
        "nlpid": {"k11": N_K11, "k12": N_K12, "k21": N_K21, "k22": N_K22, "k31": N_K31,
                  "k32": N_K32, "mu1": N_MU1, "mu2": N_MU2, "mu3": N_MU3, "alpha1": N_A1,
                  "alpha2": N_A2, "alpha3": N_A3, "int_limit": N_ILIM, "u_min": N_UMIN,
                  "u_max": N_UMAX},
    }
    expect["adrc"] = {"omega_o": X_WO, "b0": X_B0, "kp": X_KP, "kd": X_KD, "u_min": X_UMIN,
                      "u_max": X_UMAX}
    for kind, names in (*UNIT_FIELDS.items(), ("adrc", POSITION_FIELDS["adrc"])):
        got = {n: i for i, n in enumerate(names)}
        if got != expect[kind] or len(names) > UNIT_STRIDE:
            raise RuntimeError(f"{kind} slot constants do not match the preset dataclass order")


_check_slots()

# --- whole-vehicle kinds' rows (iadrc.kinds, family "vehicle") -------------------
#: The axes of a whole-vehicle kind's three-element gains: position (north, east,
#: down) and attitude (roll, pitch, yaw), named by the channels they act on.
XYZ_AXES = ("x", "y", "z")
RPY_AXES = ("phi", "theta", "psi")


@dataclass(frozen=True)
class GainSlot:
    """One entry of a whole-vehicle kind's row table (its module's ``GAINS``).

    Parameters
    ----------
    field : str
        The field of the kind's preset table (e.g. ``"kp_pos"`` of ``[se3]``).
    slot : int
        Index of its first element in the parameter row.
    axes : tuple of str
        For a three-element gain, the channels of its elements (:data:`XYZ_AXES`
        or :data:`RPY_AXES`), named ``"<axis>.<field>"`` in the layout; empty for
        a scalar, named ``"<kind>.<field>"``.
    flag : bool
        A boolean field, stored as 0/1.
    """

    field: str
    slot: int
    axes: tuple[str, ...] = ()
    flag: bool = False

    def names(self, kind: str) -> tuple[tuple[str, int], ...]:
        """``((layout name, slot), ...)`` of its elements."""
        if self.axes:
            return tuple((f"{a}.{self.field}", self.slot + i) for i, a in enumerate(self.axes))
        return ((f"{kind}.{self.field}", self.slot),)


def check_gain_table(cls: type, gains: tuple[GainSlot, ...], extra: tuple[int, ...]) -> None:
    """A whole-vehicle kind's ``GAINS`` against its preset dataclass, at import time.

    Every field of ``cls`` has one entry; no two slots overlap; every slot
    (``extra``: the derived ones, such as the heading offset) lies in the unit
    region, clear of the x-y blocks' and the options' slots.
    """
    if sorted(g.field for g in gains) != sorted(f.name for f in fields(cls)):
        raise RuntimeError(f"the row table of {cls.__name__} does not list its fields")
    used = [g.slot + i for g in gains for i in range(max(1, len(g.axes)))] + list(extra)
    if len(set(used)) != len(used) or not all(UNIT_OFF <= i < POS_OFF for i in used):
        raise RuntimeError(f"the row table of {cls.__name__} overlaps or leaves the unit region")


# --- state -----------------------------------------------------------------
S_R1, S_R2, S_Z, S_YPREV, S_INT, S_EPREV = 0, 1, 2, 5, 6, 7
STATE_STRIDE = 8
N_BLOCKS = 6
AUX_OFF = N_BLOCKS * STATE_STRIDE
A_STARTED = AUX_OFF
A_YF = AUX_OFF + 1
A_UF = AUX_OFF + 5
A_WAPP = AUX_OFF + 9
A_SAT = AUX_OFF + 13
A_MIXFLAGS = AUX_OFF + 17
A_POSHOLD = AUX_OFF + 18
A_REFHIST = AUX_OFF + 20
A_NREF = AUX_OFF + 24
A_UREFHIST = AUX_OFF + 25
A_NUREF = AUX_OFF + 33
A_FLAT = AUX_OFF + 34
AUX_STRIDE = 41
N_STATE = AUX_OFF + AUX_STRIDE
#: Channels with a state block, in order (x, y: the position loop).
STATE_BLOCKS = UNIT_CHANNELS + POSITION_CHANNELS

# --- signals ---------------------------------------------------------------
UNIT_SIGNALS = ("r1", "r2", "z1", "z2", "z3", "u0", "U")
N_UNIT_SIG = len(UNIT_SIGNALS)
POSITION_SIGNALS = ("pos.ax", "pos.ay", "pos.phi_d", "pos.theta_d")
N_SIG_BASE = 4 * N_UNIT_SIG
N_SIG_POS = N_SIG_BASE + len(POSITION_SIGNALS)


def signal_names(position_loop: bool = False) -> tuple[str, ...]:
    """Names of the controller's signals, e.g. ``"phi.z3"``.

    Per channel (z, phi, theta, psi): ``r1``, ``r2`` (ITD output; for the PID
    kinds the raw reference and 0), ``z1``, ``z2``, ``z3`` (LESO estimate of y,
    y', total disturbance in y'' units; 0 for the PID kinds), ``u0``
    (u_NLPD, or the PID/NLPID output before limits) and ``U`` (the unit's output
    after limits, hover feed-forward included for z). With the position loop:
    ``pos.ax``, ``pos.ay`` (desired NED accelerations a_x, a_y after limits,
    m/s^2) and
    ``pos.phi_d``, ``pos.theta_d`` (derived attitude references, rad).
    """
    names = tuple(f"{ch}.{s}" for ch in UNIT_CHANNELS for s in UNIT_SIGNALS)
    return names + (POSITION_SIGNALS if position_loop else ())
