"""A vehicle under conditions, packed as the arrays the realistic compiled loop reads.

:func:`pack_world` turns (:class:`~iadrc.conditions.Vehicle`,
:class:`~iadrc.conditions.Conditions`) pairs, one per run (or fewer, used
cyclically), into a :class:`World`: the plant rows, a world row per run
(actuator model, motor constants, drag, ground, steady wind), the fault and
gust tables, the Dryden filters at the control period, the sensor rows and the
seeds. :func:`iadrc.sim.engine.run_batch_world` runs them.

World row (float64[:data:`N_WORLD`])::

    [0] actuator model: 0 ideal, 1 limited, 2 motor   [1] 1/tau_up (1/s)  [2] 1/tau_down (1/s)
    [3] motor noise std, rad/s per control period     [4] ground: 1.0 on, 0.0 off
    [5] largest touch-down speed, m/s                  [6:9] c_lin, N s/m (body x, y, z)
    [9:12] c_quad, N s^2/m^2                           [12:15] steady wind, NED m/s
    [15] 1.0 when Dryden turbulence is on (and acts: the vehicle has drag)
    [16] 1.0 when the vehicle has drag
    [17] the ground plane's z (NED, m: minus its altitude)

Dryden row (float64[:data:`N_DRYDEN`]): Ad (3, 2, 2), Bd (3, 2), Cd (3, 2), Dd (3),
the turbulence axes (3, 3) and S0 (3, 2, 2), flattened in that order
(:class:`iadrc.wind.DrydenFilters`).

World state per run (float64[:func:`world_state_size`], carried between windows)::

    [0:4] rotor speeds (rad/s)   [4:8] stuck speeds (NaN: free)   [8:14] Dryden filter state
    [14] started (0 until the first control step)                  [15:] sensor state
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

from ..conditions import Conditions, Vehicle
from ..conditions.schema import LossOfEffectiveness
from ..wind import Gust as WindGust
from ..wind import dryden_filters, gust_table, turbulence_axes
from .actuators import FAULT_LOE, FAULT_STUCK
from .rng import derive_seed
from .sensors import (
    N_SENSOR_PARAMS,
    max_delay,
    pack_sensor_params,
    sensor_state_size,
    walk_std_from_density,
)

__all__ = [
    "N_WORLD", "N_DRYDEN", "W_MODEL", "W_RATE_UP", "W_RATE_DOWN", "W_MOTOR_NOISE", "W_GROUND",
    "W_IMPACT", "W_CLIN", "W_CQUAD", "W_STEADY", "W_TURB", "W_DRAG", "W_GROUND_Z", "ACTUATOR_CODES",
    "WS_OMEGA", "WS_STUCK", "WS_DRYDEN", "WS_STARTED", "WS_SENSOR",
    "World", "pack_world", "world_state_size", "new_world_state",
]

W_MODEL: Final = 0
W_RATE_UP: Final = 1
W_RATE_DOWN: Final = 2
W_MOTOR_NOISE: Final = 3
W_GROUND: Final = 4
W_IMPACT: Final = 5
W_CLIN: Final = 6
W_CQUAD: Final = 9
W_STEADY: Final = 12
W_TURB: Final = 15
W_DRAG: Final = 16
W_GROUND_Z: Final = 17
N_WORLD: Final = 18

#: Actuator model codes of the world row (``conditions.actuators.model``).
ACTUATOR_CODES: Final = {"ideal": 0, "limited": 1, "motor": 2}

D_AD: Final = 0
D_BD: Final = 12
D_CD: Final = 18
D_DD: Final = 24
D_AXES: Final = 27
D_S0: Final = 36
N_DRYDEN: Final = 48

WS_OMEGA: Final = 0
WS_STUCK: Final = 4
WS_DRYDEN: Final = 8
WS_STARTED: Final = 14
WS_SENSOR: Final = 15

def world_state_size(d_max: int) -> int:
    """Length of a run's world state for sensor delays up to ``d_max`` periods."""
    return WS_SENSOR + sensor_state_size(d_max)

def new_world_state(n_runs: int, d_max: int) -> np.ndarray:
    """A fresh world state per run, float64[n_runs, world_state_size(d_max)]."""
    ws = np.zeros((n_runs, world_state_size(d_max)))
    ws[:, WS_STUCK:WS_STUCK + 4] = np.nan
    return ws

@dataclass(frozen=True)
class World:
    """The per-run arrays of the realistic loop (module docstring); m rows each, m | n_runs.

    Attributes
    ----------
    plants : list of QuadrotorParams-like float64[10] arrays
        Plant vectors (rotor bounds included outside the ideal actuator model).
    rows : numpy.ndarray
        World rows, float64[m, N_WORLD].
    faults : numpy.ndarray
        Fault tables, float64[m, n_faults (>= 1), 4].
    gusts : numpy.ndarray
        Gust tables (:func:`iadrc.wind.gust_table`), float64[m, n_gusts (>= 1), 6].
    dryden : numpy.ndarray
        Dryden rows, float64[m, N_DRYDEN].
    sensors : numpy.ndarray
        Sensor rows (:func:`iadrc.sim.sensors.pack_sensor_params`), float64[m, 52].
    seeds : numpy.ndarray
        Seed of every random stream, int64[m].
    d_max : int
        Largest sensor delay, control periods.
    labels : tuple of str
        ``vehicle/conditions`` per row, for the provenance.
    ideal : bool
        Every row's conditions are the paper's world (:attr:`Conditions.is_ideal`):
        the simulator then runs the paper's loop on ``plants`` alone.
    """

    plants: list[np.ndarray]
    rows: np.ndarray
    faults: np.ndarray
    gusts: np.ndarray
    dryden: np.ndarray
    sensors: np.ndarray
    seeds: np.ndarray
    d_max: int
    labels: tuple[str, ...]
    ideal: bool

def _fault_rows(cond: Conditions) -> np.ndarray:
    rows = []
    for f in cond.faults:
        if isinstance(f, LossOfEffectiveness):
            rows.append([f.time, f.rotor - 1, FAULT_LOE, f.remaining])
        else:
            speed = math.nan if f.speed == "current" else float(f.speed)
            rows.append([f.time, f.rotor - 1, FAULT_STUCK, speed])
    return np.array(rows, dtype=np.float64).reshape(-1, 4)

def _dryden_row(cond: Conditions, T: float) -> tuple[np.ndarray, bool]:
    dr = cond.wind.dryden
    if dr is None:
        return np.zeros(N_DRYDEN), False
    speed = float(cond.wind.turbulence_speed or 0.0)
    return _dryden_row_of(dr.w20, dr.altitude, speed, T, tuple(cond.wind.steady)).copy(), True


@functools.lru_cache(maxsize=256)
def _dryden_row_of(w20: float, altitude: float, speed: float, T: float,
                   steady: tuple[float, ...]) -> np.ndarray:
    """The Dryden row of these numbers (a pure function; cached: it costs a Lyapunov solve)."""
    row = np.zeros(N_DRYDEN)
    f = dryden_filters(w20, altitude, speed, T, where="wind.dryden")
    row[D_AD:D_BD] = f.Ad.ravel()
    row[D_BD:D_CD] = f.Bd.ravel()
    row[D_CD:D_DD] = f.Cd.ravel()
    row[D_DD:D_AXES] = f.Dd
    row[D_AXES:D_S0] = turbulence_axes(steady).ravel()
    row[D_S0:N_DRYDEN] = f.S0.ravel()
    row.setflags(write=False)
    return row

def _sensor_row(cond: Conditions, T: float) -> np.ndarray:
    """The sensor row at period ``T``.

    The file's walk intensities (unit/sqrt(s)) become the std of one period's
    increment, ``walk_std sqrt(T)`` (:func:`walk_std_from_density`).
    """
    a = cond.sensors.arrays()
    return pack_sensor_params(noise_std=a["noise_std"], bias=a["bias"],
                              walk_std=walk_std_from_density(a["walk_std"], T),
                              quant=a["quant"], delay=a["delay"])

def _world_row(vehicle: Vehicle, cond: Conditions, turbulent: bool) -> np.ndarray:
    row = np.zeros(N_WORLD)
    model = ACTUATOR_CODES[cond.actuators.model]
    tau_up = float(vehicle.tau_up)
    tau_down = float(vehicle.tau_down if vehicle.tau_down is not None else tau_up)
    if model == ACTUATOR_CODES["motor"] and tau_up == 0.0 and tau_down == 0.0:
        model = ACTUATOR_CODES["limited"]     # no lag: the rotor follows its command at once
    row[W_MODEL] = model
    # inverse constants (the RK4 multiplies); a zero constant in one direction only:
    # fast, not a division by zero (1 us << h)
    row[W_RATE_UP] = 1.0 / max(tau_up, 1e-6)
    row[W_RATE_DOWN] = 1.0 / max(tau_down, 1e-6)
    row[W_MOTOR_NOISE] = vehicle.motor_noise_std if model == ACTUATOR_CODES["motor"] else 0.0
    row[W_GROUND] = 1.0 if cond.ground.enabled else 0.0
    row[W_IMPACT] = cond.ground.max_impact_speed
    row[W_GROUND_Z] = -cond.ground.altitude + 0.0     # + 0.0: no -0.0
    row[W_CLIN:W_CLIN + 3] = vehicle.c_lin
    row[W_CQUAD:W_CQUAD + 3] = vehicle.c_quad
    row[W_STEADY:W_STEADY + 3] = cond.wind.steady
    # the wind acts through the drag only: without drag the turbulence would be computed for
    # nothing (its random stream is its own, so skipping it changes no other number)
    row[W_TURB] = 1.0 if turbulent and vehicle.has_drag else 0.0
    row[W_DRAG] = 1.0 if vehicle.has_drag else 0.0
    return row

def _pad(tables: list[np.ndarray], width: int, pad: list[float]) -> np.ndarray:
    n = max(1, max(t.shape[0] for t in tables))
    out = np.tile(np.array(pad, dtype=np.float64), (len(tables), n, 1))
    for i, t in enumerate(tables):
        out[i, :t.shape[0]] = t
    return out.reshape(len(tables), n, width)

def pack_world(vehicles: Vehicle | Sequence[Vehicle], conditions: Conditions | Sequence[Conditions],
               T: float) -> World:
    """Pack vehicles under conditions for the realistic loop.

    Parameters
    ----------
    vehicles : Vehicle or sequence of Vehicle
        One per row (a single one is shared).
    conditions : Conditions or sequence of Conditions
        One per row (a single one is shared); ``len`` of the two sequences must
        be equal, or one of them 1.
    T : float
        Control period, s (the Dryden filters are discretised at it).

    Returns
    -------
    World

    Raises
    ------
    ConfigError
        A fault that does not fit its vehicle, or invalid Dryden parameters.
    """
    vs = [vehicles] if isinstance(vehicles, Vehicle) else list(vehicles)
    cs = [conditions] if isinstance(conditions, Conditions) else list(conditions)
    m = max(len(vs), len(cs))
    vs = vs * m if len(vs) == 1 else vs
    cs = cs * m if len(cs) == 1 else cs
    if len(vs) != m or len(cs) != m:
        raise ValueError(f"vehicles ({len(vs)}) and conditions ({len(cs)}) must have the same "
                         "length, or one of them length 1")
    plants, rows, faults, gusts, dry, sens, seeds = [], [], [], [], [], [], []
    for v, c in zip(vs, cs, strict=True):
        plants.append(c.plant_for(v).to_array())
        drow, turbulent = _dryden_row(c, T)
        rows.append(_world_row(v, c, turbulent))
        faults.append(_fault_rows(c))
        gusts.append(gust_table([WindGust(g.start, g.length, g.amplitude) for g in c.wind.gusts]))
        dry.append(drow)
        sens.append(_sensor_row(c, T))
        seeds.append(derive_seed(c.seed))
    sensors = np.array(sens).reshape(m, N_SENSOR_PARAMS)
    return World(
        plants=plants,
        rows=np.array(rows),
        faults=_pad(faults, 4, [math.inf, 0.0, FAULT_LOE, 1.0]),
        gusts=_pad(gusts, 6, [math.inf, 1.0, 0.0, 0.0, 0.0, 0.0]),
        dryden=np.array(dry),
        sensors=np.ascontiguousarray(sensors),
        seeds=np.array(seeds, dtype=np.int64),
        d_max=max_delay(sensors),
        labels=tuple(f"{v.name}/{c.name}" for v, c in zip(vs, cs, strict=True)),
        ideal=all(c.is_ideal for c in cs),
    )
