"""Time-series and metric files of a study (Parquet or CSV, and JSON; written atomically)."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_path, atomic_write
from ..model import DISTURBANCE_NAMES, WRENCH_NAMES
from ..scenarios import Scenario, channel_unit
from ..sim import REF_NAMES, SimResult
from ..sim.signals import output, reference, to_display
from ..study import ROW_KEYS
from ..vocab import UNIT_CHANNELS

__all__ = ["SERIES_COLUMNS", "PARQUET_MANTISSA_BITS", "series_table", "write_series_csv",
           "write_study_parquet", "round_float32", "write_metrics_csv", "write_json"]

#: Columns of :func:`series_table` (angles in degrees, positions in m, z = altitude).
SERIES_COLUMNS: tuple[str, ...] = (
    ("case", "t")
    + tuple(REF_NAMES)
    + tuple(f"ref_{c}" for c in REF_NAMES)
    + tuple(WRENCH_NAMES)
    + tuple(DISTURBANCE_NAMES)
    + tuple(f"z3_{u}" for u in UNIT_CHANNELS)
)


def series_table(scenario: Scenario, res: SimResult) -> np.ndarray:
    """The rows of :data:`SERIES_COLUMNS`: every valid instant of every case of one result.

    Parameters
    ----------
    scenario : Scenario
        The scenario of the runs (run i is case i).
    res : SimResult

    Returns
    -------
    ndarray, shape (n_rows, len(SERIES_COLUMNS))
        ``case, t`` (s), the outputs ``x, y, z`` (m, z = altitude up) and
        ``phi, theta, psi`` (deg), the references ``ref_*`` the controller used
        (same units), the applied wrench ``f_t, tau_x, tau_y, tau_z`` (N, N m),
        the wind ``f_wx .. tau_wz`` (N, N m) and the observers' total-disturbance
        estimates ``z3_*`` (m/s^2, rad/s^2; 0 for the PIDs).
    """
    blocks = []
    have_z3 = "z.z3" in res.signal_names
    for i in range(res.n_runs):
        sl = res.valid(i)
        n = sl.stop
        cols = [np.full(n, i), res.t[sl]]
        cols += [to_display(c, output(res, c)[i, sl]) for c in REF_NAMES]
        cols += [to_display(c, reference(res, c)[i, sl]) for c in REF_NAMES]
        cols += [res.commands[i, sl, j] for j in range(4)]
        cols += [res.disturbances[i, sl, j] for j in range(6)]
        cols += [res.signal(f"{u}.z3")[i, sl] if have_z3 else np.zeros(n) for u in UNIT_CHANNELS]
        blocks.append(np.column_stack(cols))
    return np.concatenate(blocks) if blocks else np.zeros((0, len(SERIES_COLUMNS)))


def _case_status(scenario: Scenario, res: SimResult) -> dict[str, str]:
    """Each case's run status, by case name."""
    return {c.name: res.status_name(i) for i, c in enumerate(scenario.cases)}


#: The display unit of each output column (the files' ``columns_units``).
_COLUMN_UNITS = {c: channel_unit(c) for c in REF_NAMES}


def _series_head(scenario: Scenario, res: SimResult, provenance: dict[str, Any]
                 ) -> dict[str, Any]:
    return {**provenance, "status": _case_status(scenario, res), "columns_units": _COLUMN_UNITS}


def write_series_csv(
    path: str | Path, scenario: Scenario, res: SimResult, provenance: dict[str, Any]
) -> Path:
    """Write the time series of every case of one controller on one scenario as CSV.

    The columns of :func:`series_table` (``%.6g``), one row per valid
    instant of each case: a compact wide format, smaller than
    :meth:`iadrc.sim.SimResult.save_csv` (which keeps every internal signal).
    The first line is ``# `` followed by the provenance and each case's status
    as JSON.

    Parameters
    ----------
    path : str or Path
    scenario : Scenario
        The scenario of the runs (run i is case i).
    res : SimResult
    provenance : dict
        JSON-safe provenance copied into the header line.

    Returns
    -------
    Path
    """
    path = Path(path)
    data = series_table(scenario, res)
    with atomic_write(path, newline="") as fh:
        fh.write("# " + json.dumps(_series_head(scenario, res, provenance)) + "\n")
        fh.write(",".join(SERIES_COLUMNS) + "\n")
        np.savetxt(fh, data, fmt=["%d", "%.6g"] + ["%.6g"] * (data.shape[1] - 2), delimiter=",")
    return path


#: Mantissa bits a value of the Parquet series keeps (of float32's 23): a relative
#: rounding error of at most 2**-19 = 1.9e-6, within the CSV's six significant digits
#: (up to 5e-6), and a file about a fifth smaller than with all 23 (the low bits of
#: noisy signals do not compress).
PARQUET_MANTISSA_BITS = 18


def round_float32(values: np.ndarray, bits: int = PARQUET_MANTISSA_BITS) -> np.ndarray:
    """Values as float32 rounded to ``bits`` mantissa bits (to nearest; inf and NaN kept).

    Parameters
    ----------
    values : array_like
    bits : int
        Explicit mantissa bits kept, 1 to 23.

    Returns
    -------
    ndarray of float32
        Within a relative ``2**-(bits + 1)`` of the float32 value, which is
        within ``2**-24`` of ``values`` for normal float32 numbers; below
        float32's smallest normal (1.2e-38) the error is absolute (subnormals
        may round to 0), and beyond its largest (3.4e38) a value becomes inf.
    """
    with np.errstate(over="ignore"):      # beyond float32's range: inf, as documented
        x = np.asarray(values).astype(np.float32)
    drop = 23 - bits
    if drop <= 0:
        return x
    u = x.view(np.uint32)
    mask = np.uint32((0xFFFFFFFF << drop) & 0xFFFFFFFF)
    r = ((u + np.uint32(1 << (drop - 1))) & mask).view(np.float32)
    return np.where(np.isfinite(x), r, x)


#: The job columns that lead the Parquet table of :func:`write_study_parquet`.
_JOB_COLUMNS = ("preset", "conditions", "scenario", "controller")


def write_study_parquet(
    path: str | Path,
    jobs: Sequence[tuple[dict[str, str], Scenario, SimResult]],
    provenance: dict[str, Any],
) -> Path:
    """Write the time series of every job of a study as one Parquet table.

    Columns: ``preset``, ``conditions``, ``scenario``, ``controller``
    (strings, dictionary-encoded), ``case`` (the case's name), then the columns
    of :func:`series_table` after ``case``: ``t`` float64 and the others
    float32 rounded to :data:`PARQUET_MANTISSA_BITS` bits
    (:func:`round_float32`), zstd-compressed, byte-stream-split. The file's
    ``iadrc`` metadata (JSON) holds ``provenance``'s items, ``status``
    (``status[preset][conditions][scenario][controller][case]``: each run's
    status), ``scenarios`` (each one's ``T``, ``h`` and ``duration``, s) and
    ``columns_units``. Read it
    with ``pyarrow.parquet.read_table`` (or ``pandas.read_parquet``) and
    filter by the first columns.

    Parameters
    ----------
    path : str or Path
    jobs : sequence of (dict, Scenario, SimResult)
        Per job its labels (``preset``, ``conditions``, ``scenario``,
        ``controller``), its scenario and its result (run i is case i).
    provenance : dict
        JSON-safe provenance.

    Returns
    -------
    Path
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    labels: dict[str, list[np.ndarray]] = {k: [] for k in _JOB_COLUMNS}
    cases: list[np.ndarray] = []
    blocks: list[np.ndarray] = []
    status: dict[str, Any] = {}
    timing: dict[str, dict[str, float]] = {}
    for meta, sc, res in jobs:
        data = series_table(sc, res)
        for k in _JOB_COLUMNS:
            labels[k].append(np.full(data.shape[0], meta[k], dtype=object))
        names = np.array([c.name for c in sc.cases], dtype=object)
        cases.append(names[data[:, 0].astype(np.int64)])
        blocks.append(data)
        node = status
        for k in _JOB_COLUMNS[:-1]:
            node = node.setdefault(meta[k], {})
        node[meta["controller"]] = _case_status(sc, res)
        timing[sc.name] = {"T": sc.T, "h": sc.h, "duration": sc.duration}
    data = np.concatenate(blocks) if blocks else np.zeros((0, len(SERIES_COLUMNS)))

    def strings(parts: list[np.ndarray]) -> pa.Array:
        return pa.array(np.concatenate(parts) if parts else [], pa.string()).dictionary_encode()

    arrays = [strings(labels[k]) for k in _JOB_COLUMNS] + [strings(cases)]
    arrays.append(pa.array(data[:, 1]))
    arrays += [pa.array(round_float32(data[:, j])) for j in range(2, data.shape[1])]
    columns = [*_JOB_COLUMNS, *SERIES_COLUMNS]
    head = {**provenance, "status": status, "scenarios": timing, "columns_units": _COLUMN_UNITS}
    table = pa.Table.from_arrays(arrays, names=columns).replace_schema_metadata(
        {"iadrc": json.dumps(head)})
    floats = list(SERIES_COLUMNS[2:])
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd", compression_level=9,
                       use_dictionary=[*_JOB_COLUMNS, "case"], use_byte_stream_split=floats)
    return path


def write_metrics_csv(
    path: str | Path, rows: Sequence[dict[str, Any]], provenance: dict[str, Any]
) -> Path:
    """Write metric rows as CSV: one row per preset, scenario, case, controller, channel.

    Columns are :data:`iadrc.study.ROW_KEYS` without the nested ``steps`` and
    ``events`` (those are in ``metrics.json``); ``null`` values are empty cells.
    The first line is ``# `` and the provenance as JSON.
    """
    path = Path(path)
    keys = [k for k in ROW_KEYS if k not in ("steps", "events")]
    with atomic_write(path, newline="") as fh:
        fh.write("# " + json.dumps(provenance) + "\n")
        w = csv.writer(fh)
        w.writerow(keys)
        for r in rows:
            w.writerow(["" if r[k] is None else r[k] for k in keys])
    return path


def write_json(path: str | Path, obj: Any) -> Path:
    """Write a JSON document atomically (``allow_nan=False``: values must be JSON-safe)."""
    path = Path(path)
    with atomic_write(path) as fh:
        json.dump(obj, fh, indent=1, allow_nan=False)
        fh.write("\n")
    return path
