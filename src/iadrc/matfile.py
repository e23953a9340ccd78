"""MATLAB files (``--format mat``): runs, tables and summaries, by :func:`scipy.io.savemat`.

One set of conventions for every ``.mat`` file the commands write (the
variables of each file are listed in docs/guide/export.md, section "MATLAB"):

* Every name that becomes a MATLAB variable or struct field goes through
  :func:`matlab_name` (letters, digits and ``_``, starting with a letter, at
  most 63 characters: ``"disturbance-roll-pitch"`` becomes
  ``disturbance_roll_pitch``, ``"vehicle.m"`` ``vehicle_m``), and the names of
  one struct are made unique by :func:`matlab_names` (``_2``, ``_3``, ...).
* A mapping becomes a struct; a list of mappings a struct array (n x 1, the
  union of their fields, ``[]`` where one has none); a list of text a cellstr
  (n x 1); numbers with ``None`` a double vector with ``NaN`` for ``None``;
  ``None`` alone ``NaN``; a 1-D array a column vector. A table (a run table,
  the metric rows, the claims) is a scalar struct of equal-length column
  vectors, so ``struct2table`` turns it into a MATLAB table.
* One run of a simulation is a struct (:func:`run_structs`): its valid
  instants only, in SI units, with the names and units of its series from
  :mod:`iadrc.vocab`.
* A file is written to a temporary name in its folder and renamed
  (:func:`save_mat`): an interrupted or failed write leaves no ``.mat``.
"""

from __future__ import annotations

import datetime as _dt
import platform
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy
from scipy.io import savemat

from . import __version__
from .errors import config_error
from .io import atomic_path
from .sim import SimResult
from .sim.signals import output, reference
from .vocab import (
    CHANNELS,
    DISTURBANCE_NAMES,
    DISTURBANCE_UNITS,
    ROTOR_SPEED_NAMES,
    ROTOR_SPEED_UNIT,
    STATE_INDEX,
    STATE_NAMES,
    STATE_UNITS,
    STATUS_NAMES,
    WRENCH_NAMES,
    WRENCH_UNITS,
)

if TYPE_CHECKING:
    from .study import Study

__all__ = ["MAX_NAME", "matlab_name", "matlab_names", "to_mat", "save_mat", "run_structs",
           "study_runs", "metrics_by_run", "rows_table", "mat_provenance", "CHANNEL_UNITS",
           "SERIES", "ROW_LABELS"]

#: Longest MATLAB identifier (``namelengthmax``).
MAX_NAME = 63
_INVALID = re.compile(r"[^A-Za-z0-9_]+")
_LETTERS = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz")
#: Keys of a metric row that say which run and channel it is about.
ROW_LABELS = ("preset", "scenario", "case", "controller", "channel")
#: An empty MATLAB double (``[]``): a series that was not recorded.
_EMPTY = np.zeros((0, 0))

#: SI unit of each channel of :data:`iadrc.vocab.CHANNELS` (the state it measures).
CHANNEL_UNITS: tuple[str, ...] = tuple(STATE_UNITS[STATE_INDEX[ch]] for ch in CHANNELS)

#: The matrix series of a run struct: (field, :class:`~iadrc.sim.SimResult` attribute,
#: prefix of its ``<prefix>_names`` / ``<prefix>_units`` fields, names, units).
SERIES: tuple[tuple[str, str, tuple[str, ...], tuple[str, ...]], ...] = (
    ("states", "state", STATE_NAMES, STATE_UNITS),
    ("measurements", "state", STATE_NAMES, STATE_UNITS),
    ("refs", "ref", CHANNELS, CHANNEL_UNITS),
    ("commands", "command", WRENCH_NAMES, WRENCH_UNITS),
    ("commanded", "command", WRENCH_NAMES, WRENCH_UNITS),
    ("disturbances", "disturbance", DISTURBANCE_NAMES, DISTURBANCE_UNITS),
    ("rotor_speeds", "rotor_speed", ROTOR_SPEED_NAMES,
     (ROTOR_SPEED_UNIT,) * len(ROTOR_SPEED_NAMES)),
)


def matlab_name(text: str) -> str:
    """A valid MATLAB identifier made from any text.

    Parameters
    ----------
    text : str
        A name from the project or from data (a case, column or preset name).

    Returns
    -------
    str
        Runs of characters other than ``[A-Za-z0-9_]`` replaced by ``_``,
        leading underscores dropped, ``x`` put in front when the rest does not
        start with a letter (``"1st"`` gives ``x1st``, ``""`` gives ``x``), cut
        to :data:`MAX_NAME` characters.
    """
    s = _INVALID.sub("_", str(text)).lstrip("_")
    if not s or s[0] not in _LETTERS:
        s = "x" + s
    return s[:MAX_NAME]


def matlab_names(texts: Iterable[str]) -> list[str]:
    """:func:`matlab_name` of each text, made unique in order (``a_b``, ``a_b_2``, ...).

    Parameters
    ----------
    texts : iterable of str
        The names of one struct's fields (or of one file's variables).

    Returns
    -------
    list of str
        Distinct valid MATLAB identifiers, one per text, each at most
        :data:`MAX_NAME` characters.
    """
    out: list[str] = []
    seen: set[str] = set()
    for text in texts:
        base = name = matlab_name(text)
        i = 2
        while name in seen:
            suffix = f"_{i}"
            name = base[: MAX_NAME - len(suffix)] + suffix
            i += 1
        seen.add(name)
        out.append(name)
    return out


def _struct(mapping: Mapping[Any, Any]) -> dict[str, Any]:
    keys = list(mapping)
    return {name: to_mat(mapping[k])
            for name, k in zip(matlab_names(str(k) for k in keys), keys, strict=True)}


def _struct_array(items: Sequence[Mapping[Any, Any]]) -> np.ndarray:
    keys = list(dict.fromkeys(str(k) for item in items for k in item))
    if not keys:      # mappings without fields: a cell of empty matrices (savemat refuses
        arr = np.empty(len(items), dtype=object)        # a struct dtype with no fields)
        arr[:] = [_EMPTY] * len(items)
        return arr
    names = matlab_names(keys)
    arr = np.empty(len(items), dtype=[(n, object) for n in names])
    for i, item in enumerate(items):
        given = {str(k): v for k, v in item.items()}
        for name, k in zip(names, keys, strict=True):
            arr[name][i] = to_mat(given[k]) if k in given else _EMPTY
    return arr


def _is_number(v: Any) -> bool:
    return isinstance(v, bool | int | float | np.bool_ | np.integer | np.floating)


def _sequence(values: Sequence[Any]) -> Any:
    if not values:
        return _EMPTY
    if all(isinstance(v, Mapping) for v in values):
        return _struct_array(values)
    if all(isinstance(v, str) or v is None for v in values) and any(
            isinstance(v, str) for v in values):
        out = np.empty(len(values), dtype=object)
        out[:] = ["" if v is None else v for v in values]
        return out
    if all(_is_number(v) or v is None for v in values):
        if any(v is None for v in values) or not all(
                isinstance(v, type(values[0])) for v in values):
            return np.array([np.nan if v is None else float(v) for v in values])
        return np.asarray(values)
    out = np.empty(len(values), dtype=object)
    out[:] = [to_mat(v) for v in values]
    return out


def to_mat(value: Any) -> Any:
    """A Python value as :func:`scipy.io.savemat` should write it (see the module docstring).

    Parameters
    ----------
    value : object
        ``None``, a number, a string, a path, a numpy array, a mapping, or a
        list or tuple of those.

    Returns
    -------
    object
        ``NaN`` for ``None``; a dict with MATLAB-valid keys for a mapping; a
        structured array (struct array) for a list of mappings; an object array
        (cellstr) for a list of text; a float array (``NaN`` for ``None``) for
        a list of numbers with ``None`` or of mixed types; ``[]`` for an empty
        list; a cell array of the converted items for any other list. Numbers,
        text and non-object arrays are returned as they are.

    Raises
    ------
    TypeError
        For a value of another type.
    """
    if value is None:
        return np.nan
    if isinstance(value, Mapping):
        return _struct(value)
    if isinstance(value, str | bool | int | float | np.generic):
        return value
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.ndarray):
        return _sequence(value.tolist()) if value.dtype == object else value
    if isinstance(value, list | tuple):
        return _sequence(value)
    raise TypeError(f"no MATLAB form for a {type(value).__name__}")


def save_mat(path: str | Path, variables: Mapping[str, Any]) -> Path:
    """Write variables to a compressed MATLAB (v5) file, atomically.

    Parameters
    ----------
    path : str or Path
        The ``.mat`` file; its folder is created if missing.
    variables : mapping of str to object
        The file's variables; names and values as :func:`to_mat` makes them.

    Returns
    -------
    Path
        ``path``, written whole (or, after any failure, not at all: the
        temporary file is removed and an earlier file is left as it was).

    Raises
    ------
    ConfigError
        When a variable is too large for the v5 format (2 GiB).
    """
    path = Path(path)
    mdict = _struct(variables)
    try:
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            savemat(fh, mdict, do_compression=True, long_field_names=True, oned_as="column")
    except ValueError as exc:
        if "too large" not in str(exc):
            raise
        raise config_error("--format", "mat", f"results that fit a MATLAB v5 file ({exc}); "
                           "use the default format") from None
    return path


def _recorded(res: SimResult, a: np.ndarray | None) -> bool:
    return a is not None and a.ndim == 3 and a.shape[1] == res.t.shape[0]


def run_structs(res: SimResult, labels: Sequence[Mapping[str, Any]],
                metrics: Sequence[Mapping[str, Any]] | None = None) -> list[dict[str, Any]]:
    """One MATLAB struct per run of a (batched) result: its valid instants, in SI units.

    Parameters
    ----------
    res : SimResult
        ``n`` runs.
    labels : sequence of mapping, length n
        Text fields first in each struct (``scenario``, ``case``,
        ``controller``, ``preset``, ``conditions``, ...).
    metrics : sequence of mapping, length n, optional
        Each run's ``metrics`` field (default: an empty struct).

    Returns
    -------
    list of dict
        For run ``i`` (``n_t`` its valid instants, :meth:`SimResult.valid`),
        after the labels:

        * ``t`` (n_t,): the control instants, s;
        * ``x``, ``y`` (m, NED), ``z`` (the altitude, m, positive up),
          ``phi``, ``theta``, ``psi`` (rad), each (n_t,): the outputs
          (:func:`iadrc.sim.signals.output`), and ``ref_x`` .. ``ref_psi``
          their references (:func:`iadrc.sim.signals.reference`);
        * the matrices of :data:`SERIES`, each (n_t, m) or ``[]`` when not
          recorded: ``states`` (12 states, z NED, down), ``measurements`` (what
          the controller measured), ``refs``, ``commands`` (the applied wrench),
          ``commanded`` (what the controller asked for), ``disturbances``
          (wind), ``rotor_speeds``, with their column names and units as
          cellstrs ``state_names``, ``state_units``, ``ref_names``,
          ``ref_units``, ``command_names``, ``command_units``,
          ``disturbance_names``, ``disturbance_units``, ``rotor_speed_names``,
          ``rotor_speed_units``;
        * ``signals`` (n_t, n_signals) and ``signal_names``: the controller's
          internal signals (``"phi.z3"``: the roll observer's disturbance
          estimate, rad/s^2);
        * ``status`` (``"ok"``, ``"tilt_limit"``, ...), ``status_code``
          (:class:`iadrc.vocab.Status`), ``status_text`` (``"tilt_limit at
          3.42 s"``), ``stop_time`` (s), ``n_saturated`` (control steps with a
          rotor at its bound), ``final_state`` (12,);
        * ``metrics``.
    """
    outs = {ch: output(res, ch) for ch in CHANNELS}
    refs = {ch: reference(res, ch) for ch in CHANNELS}
    runs = []
    for i, lab in enumerate(labels):
        sl = res.valid(i)
        d: dict[str, Any] = dict(lab)
        d["t"] = res.t[sl]
        d.update({ch: outs[ch][i, sl] for ch in CHANNELS})
        d.update({f"ref_{ch}": refs[ch][i, sl] for ch in CHANNELS})
        for name, prefix, names, units in SERIES:
            a = getattr(res, name)
            d[name] = a[i, sl] if _recorded(res, a) else _EMPTY
            d[f"{prefix}_names"] = list(names)
            d[f"{prefix}_units"] = list(units)
        d["signals"] = res.signals[i, sl] if _recorded(res, res.signals) else _EMPTY
        d["signal_names"] = list(res.signal_names)
        code = int(res.status[i])
        d.update(status=STATUS_NAMES[code], status_code=code, status_text=res.status_name(i),
                 stop_time=float(res.stop_time[i]), n_saturated=int(res.n_saturated[i]),
                 final_state=res.final_state[i])
        d["metrics"] = dict(metrics[i]) if metrics is not None else {}
        runs.append(d)
    return runs


def rows_table(rows: Sequence[Mapping[str, Any]], keys: Sequence[str]) -> dict[str, list[Any]]:
    """Rows (mappings) as a table: one list of values per key, for a struct of columns.

    Parameters
    ----------
    rows : sequence of mapping
        Each with every key of ``keys``.
    keys : sequence of str
        The columns, in order.

    Returns
    -------
    dict of str to list
        Written by :func:`save_mat` as a scalar struct of n x 1 columns (text:
        cellstr; numbers: double, ``NaN`` for ``None``; ``struct2table`` makes it a table).
    """
    return {k: [r[k] for r in rows] for k in keys}


def metrics_by_run(rows: Iterable[Mapping[str, Any]]
                   ) -> dict[tuple[str, str, str, str], dict[str, dict[str, Any]]]:
    """Metric rows grouped into each run's ``metrics`` struct.

    Parameters
    ----------
    rows : iterable of mapping
        Rows of :func:`iadrc.study.metric_rows` (keys :data:`iadrc.study.ROW_KEYS`).

    Returns
    -------
    dict
        ``(preset column label, scenario, case, controller)`` to ``{channel:
        {key: value}}``: each channel's row without :data:`ROW_LABELS` (values
        in the row's display units, ``unit``: m or deg; ``steps`` and
        ``events`` become struct arrays).
    """
    out: dict[tuple[str, str, str, str], dict[str, dict[str, Any]]] = {}
    for r in rows:
        key = (r["preset"], r["scenario"], r["case"], r["controller"])
        out.setdefault(key, {})[r["channel"]] = {k: v for k, v in r.items()
                                                 if k not in ROW_LABELS}
    return out


def study_runs(study: Study, rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Every run of a study as a struct (:func:`run_structs`), in the study's order.

    Parameters
    ----------
    study : Study
        Results by (preset column label, scenario, controller kind), one run per case.
    rows : sequence of mapping
        Its metric rows (:func:`iadrc.study.metric_rows`).

    Returns
    -------
    list of dict
        Per column label, scenario, controller and case, labelled ``label``
        (the column: ``"tuned"`` or ``"tuned/realistic"``), ``preset``,
        ``conditions``, ``vehicle``, ``scenario``, ``case``, ``controller``
        (the kind), with ``metrics`` from ``rows``.
    """
    by_run = metrics_by_run(rows)
    runs: list[dict[str, Any]] = []
    for (label, scenario, kind), res in study.results.items():
        cond = study.conditions.get(label)
        cases = study.scenarios[scenario].case_names
        labels = [{"label": label, "preset": study.presets[label].name,
                   "conditions": cond.name if cond is not None else "ideal",
                   "vehicle": str(res.meta.get("vehicle", "")), "scenario": scenario,
                   "case": case, "controller": kind} for case in cases]
        runs += run_structs(res, labels, [by_run.get((label, scenario, case, kind), {})
                                          for case in cases])
    return runs


def mat_provenance(command: str, args: Any = None, **facts: Any) -> dict[str, Any]:
    """The ``provenance`` struct of a ``.mat`` file.

    Parameters
    ----------
    command : str
        The command line (or the command's name).
    args : argparse.Namespace, optional
        The parsed options, recorded as the struct ``args`` (text, numbers and
        lists of them; the option names as MATLAB names).
    **facts
        Anything else to record (``scenario``, ``preset``, ``conditions``, ...).

    Returns
    -------
    dict
        ``tool`` (``"iadrc"``), ``iadrc_version``, ``date_utc`` (ISO 8601),
        ``command``, ``args``, the facts, and the ``python``, ``numpy`` and
        ``scipy`` versions.
    """
    opts = {} if args is None else {
        k: v for k, v in vars(args).items()
        if v is None or isinstance(v, str | int | float | bool)
        or (isinstance(v, list) and all(isinstance(x, str | int | float) for x in v))}
    return {"tool": "iadrc", "iadrc_version": __version__,
            "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "command": command, "args": opts, **facts,
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__}
