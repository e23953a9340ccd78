"""The result of a (batched) simulation, and its files."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_path, atomic_write
from ..model import DISTURBANCE_NAMES, STATE_NAMES, WRENCH_NAMES
from ..vocab import ROTOR_SPEED_NAMES
from .controller import REF_NAMES
from .engine import STATUS_NAMES

__all__ = ["SimResult", "ROTOR_SPEED_NAMES", "WORLD_SERIES"]

#: The optional series of a realistic run, as saved in ``.npz`` files.
WORLD_SERIES = ("commanded", "rotor_speeds", "measurements")


@dataclass
class SimResult:
    """Time series and status of ``n`` runs sampled at the control instants ``k T``.

    Attributes
    ----------
    t : numpy.ndarray, shape (K + 1,)
        Control instants, s.
    states : numpy.ndarray, shape (n, K + 1, 12)
        Plant state at each instant (before that step's command acts).
    refs : numpy.ndarray, shape (n, K + 1, 6)
        References ``[x, y, z (altitude), phi, theta, psi]`` as the controller
        used them (the position loop's attitude commands included).
    commands : numpy.ndarray, shape (n, K + 1, 4)
        Applied wrench ``[f_t, tau_x, tau_y, tau_z]`` (after rotor limits), N, N m.
    disturbances : numpy.ndarray, shape (n, K + 1, 6)
        Wind disturbance at each instant, N, N m.
    signals : numpy.ndarray, shape (n, K + 1, n_signals)
        The controller's internal signals, named by ``signal_names``.
    status : numpy.ndarray of int, shape (n,)
        Index into :data:`iadrc.sim.engine.STATUS_NAMES` (0 = ``ok``).
    n_valid : numpy.ndarray of int, shape (n,)
        Number of valid instants per run; rows from ``n_valid`` on are NaN.
    n_saturated : numpy.ndarray of int, shape (n,)
        Control steps in which at least one rotor hit its bound.
    final_state : numpy.ndarray, shape (n, 12)
        Last state reached (at the stop for a stopped run).
    stop_time : numpy.ndarray, shape (n,)
        Time (s) at which each run stopped: the instant of the first state that
        failed a check, or the end of the run for ``ok`` runs.
    meta : dict
        Provenance: version, controller, preset, scenario, seed, T, h, ...
    commanded : numpy.ndarray, shape (n, K + 1, 4), or None
        Under non-ideal conditions (:mod:`iadrc.sim.world`): the wrench the
        controller commanded, N, N m (``commands`` is then what the rotors applied).
    rotor_speeds : numpy.ndarray, shape (n, K + 1, 4), or None
        Under conditions whose actuators have rotors: the rotor speeds, rad/s.
    measurements : numpy.ndarray, shape (n, K + 1, 12), or None
        Under non-ideal conditions: the measured state the controller received.
    """

    t: np.ndarray
    states: np.ndarray
    refs: np.ndarray
    commands: np.ndarray
    disturbances: np.ndarray
    signals: np.ndarray
    signal_names: tuple[str, ...]
    status: np.ndarray
    n_valid: np.ndarray
    n_saturated: np.ndarray
    final_state: np.ndarray
    stop_time: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    commanded: np.ndarray | None = None
    rotor_speeds: np.ndarray | None = None
    measurements: np.ndarray | None = None

    @property
    def n_runs(self) -> int:
        """Number of runs."""
        return int(self.status.shape[0])

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask (n,) of the runs that finished with status ``ok``."""
        return self.status == 0

    def status_name(self, run: int = 0) -> str:
        """Status of one run as text, e.g. ``"tilt_limit at 3.42 s"`` or ``"ok"``."""
        code = int(self.status[run])
        if code == 0:
            return "ok"
        return f"{STATUS_NAMES[code]} at {self.stop_time[run]:.2f} s"

    def signal(self, name: str) -> np.ndarray:
        """One internal signal, shape (n, K + 1)."""
        try:
            return self.signals[:, :, self.signal_names.index(name)]
        except ValueError:
            raise KeyError(f"no signal {name!r}; available: {list(self.signal_names)}") from None

    def valid(self, run: int) -> slice:
        """Slice of the valid recorded instants of one run (use it before plotting)."""
        return slice(0, min(int(self.n_valid[run]), self.t.shape[0]))

    def take(self, runs: slice | np.ndarray | list[int], meta: dict[str, Any] | None = None
             ) -> SimResult:
        """The runs ``runs`` of a batched result (``t`` is shared), with ``meta`` merged in."""
        n = self.n_runs
        sliced = {
            f.name: getattr(self, f.name)[runs]
            for f in fields(self)
            if f.name != "t"
            and isinstance(getattr(self, f.name), np.ndarray)
            and getattr(self, f.name).shape[:1] == (n,)
        }
        return replace(self, **sliced, meta={**self.meta, **(meta or {})})

    def _series(self) -> list[tuple[list[str], np.ndarray]]:
        """(column names, array) of every recorded series (unrecorded ones are left out)."""
        all_series = [
            (list(STATE_NAMES), self.states),
            ([f"ref_{n}" for n in REF_NAMES], self.refs),
            (list(WRENCH_NAMES), self.commands),
            (list(DISTURBANCE_NAMES), self.disturbances),
            (list(self.signal_names), self.signals),
        ]
        for prefix, names, a in (("cmd_", WRENCH_NAMES, self.commanded),
                                 ("", ROTOR_SPEED_NAMES, self.rotor_speeds),
                                 ("meas_", STATE_NAMES, self.measurements)):
            if a is not None:
                all_series.append(([prefix + n for n in names], a))
        return [(names, a) for names, a in all_series if a.shape[1] == self.t.shape[0]]

    def columns(self) -> list[str]:
        """Column names of the CSV file."""
        return ["run", "t"] + [name for names, _ in self._series() for name in names]

    def save_csv(self, path: str | Path) -> Path:
        """Write every valid instant of every run as one CSV (long format, ``run`` column).

        A ``# `` header line records the provenance and each run's status.
        Written atomically (temporary name, then rename).
        """
        path = Path(path)
        series = self._series()
        with atomic_write(path, newline="") as fh:
            fh.write("# " + json.dumps(self._meta_json()) + "\n")
            w = csv.writer(fh)
            w.writerow(self.columns())
            for r in range(self.n_runs):
                n = self.valid(r).stop
                block = np.concatenate([self.t[:n, None]] + [a[r, :n] for _, a in series], axis=1)
                w.writerows([r, *row] for row in block.tolist())
        return path

    def _meta_json(self) -> dict[str, Any]:
        meta: dict[str, Any] = {
            k: v for k, v in self.meta.items() if isinstance(v, str | int | float | bool)
        }
        meta["status"] = [self.status_name(r) for r in range(self.n_runs)]
        return meta

    def save_npz(self, path: str | Path) -> Path:
        """Write all arrays and the provenance to a compressed ``.npz`` (atomically)."""
        path = Path(path)
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez_compressed(
                    fh,
                    t=self.t,
                    states=self.states,
                    refs=self.refs,
                    commands=self.commands,
                    disturbances=self.disturbances,
                    signals=self.signals,
                    signal_names=np.array(self.signal_names, dtype=str),
                    status=self.status,
                    n_valid=self.n_valid,
                    n_saturated=self.n_saturated,
                    final_state=self.final_state,
                    stop_time=self.stop_time,
                    meta=np.array(json.dumps(self._meta_json())),
                    **{k: getattr(self, k) for k in WORLD_SERIES if getattr(self, k) is not None},
                )
        return path

    @classmethod
    def load_npz(cls, path: str | Path) -> SimResult:
        """Read a result written by :meth:`save_npz`."""
        with np.load(path, allow_pickle=False) as z:
            return cls(
                t=z["t"],
                states=z["states"],
                refs=z["refs"],
                commands=z["commands"],
                disturbances=z["disturbances"],
                signals=z["signals"],
                signal_names=tuple(str(s) for s in z["signal_names"]),
                status=z["status"],
                n_valid=z["n_valid"],
                n_saturated=z["n_saturated"],
                final_state=z["final_state"],
                stop_time=z["stop_time"],
                meta=json.loads(str(z["meta"])),
                **{k: z[k] for k in WORLD_SERIES if k in z.files},
            )
