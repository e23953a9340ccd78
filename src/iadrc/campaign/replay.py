"""Replay one run of a finished campaign, exactly, and check it against the run table.

The campaign's folder holds the campaign as run (``campaign.toml``) and the
run table; a run's number gives its draw, scenario, preset, controller and
case (:class:`iadrc.campaign.plan.Plan`), hence its vehicle, conditions and
random streams. Flown alone, it must give the very numbers of its row (the
compiled loop's runs do not depend on their batch), which
:func:`replay` checks column by column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from .._jitcache import code_stamp
from ..errors import ConfigError, config_error
from ..io import read_toml
from ..outdir import MANIFEST
from ..sim import SimResult
from ..vocab import STATUS_NAMES
from .plan import Plan, _fly, _metrics, make_plan, run_columns
from .run import SPEC_FILE, read_table, stored_provenance
from .spec import CampaignSpec

__all__ = ["Replay", "replay", "load_folder"]


@dataclass
class Replay:
    """A replayed run.

    Parameters
    ----------
    run : int
        Its number in the run table.
    result : SimResult
        The run, with its full time series.
    row : dict
        Its row of the run table, as stored.
    replayed : dict
        The same columns, recomputed now.
    mismatched : list of str
        Columns that differ (empty: bit-identical).
    scenario, case : str
        Where it flew.
    kind, preset : str
        Who flew it.
    """

    run: int
    result: SimResult
    row: dict[str, Any]
    replayed: dict[str, Any]
    mismatched: list[str]
    scenario: Any
    case_index: int
    kind: str
    preset: str


def load_folder(folder: str | Path) -> tuple[Plan, Any]:
    """The plan and the run table of a campaign's output folder.

    Raises
    ------
    ConfigError
        When the folder is not a finished campaign's, or its files changed
        since (the campaign's digest differs from the table's).
    """
    root = Path(folder)
    spec_path = root / SPEC_FILE
    tables = [root / "runs.parquet", root / "runs.csv"]
    table_path = next((p for p in tables if p.is_file()), None)
    if not spec_path.is_file() or table_path is None:
        raise config_error("DIR", str(root), f"the output folder of a finished campaign (with "
                           f"{SPEC_FILE} and runs.parquet or runs.csv)")
    spec = CampaignSpec.from_dict(read_toml(spec_path, "campaign"), path=str(spec_path))
    # its draws were checked when it ran (the digest below says it is that campaign); the
    # replayed run's own draw is built again when it flies
    plan = make_plan(spec, check=False)
    try:
        table = read_table(table_path)
        table.column_names      # noqa: B018 - a CSV's header is decoded here (UTF-8 or not)
    except (OSError, ValueError, pa.ArrowException) as exc:
        raise _bad_table(table_path, f"does not read as a {_FORMATS[table_path.suffix]} "
                         f"table ({type(exc).__name__}: {str(exc).strip()[:200]})") from None
    meta = stored_provenance(root, table)
    if not meta:
        raise config_error("DIR", str(root), "the output folder of a finished campaign whose "
                           f"run table's provenance is there (in runs.parquet; for runs.csv, "
                           f"in the folder's complete {MANIFEST})")
    if meta.get("iadrc_code") != code_stamp():
        raise config_error("DIR", str(root), f"a campaign run by this iadrc ({code_stamp()}: "
                           f"version and source hash); it was run by "
                           f"{meta.get('iadrc_code') or meta.get('iadrc_version')}, whose runs "
                           "may differ (run the campaign again, or replay with that code)")
    if meta.get("digest") != plan.digest:
        raise config_error("DIR", str(root), "a campaign whose files are unchanged since it ran "
                           "(its vehicle, conditions, scenarios or presets now differ, or the "
                           "order of its [vary] or [grid] entries)")
    _check_table(table_path, plan, table)
    return plan, table


_FORMATS = {".parquet": "Parquet", ".csv": "CSV"}


def _bad_table(path: Path, what: str) -> ConfigError:
    return config_error("DIR", str(path.parent), f"the output folder of a finished campaign, "
                        f"but its run table {str(path)!r} {what}")


def _check_table(path: Path, plan: Plan, table: Any) -> None:
    """The run table holds the campaign's runs, in order, with the columns it writes.

    Raises
    ------
    ConfigError
        Naming the file: a missing column, a number column of text (or with
        empty cells), a row dropped or added, runs out of order.
    """
    cols = run_columns(plan.names, plan.scenarios, plan.spec.requirement_names(plan.scenarios))
    missing = [c for c in cols if c not in table.column_names]
    if missing:
        raise _bad_table(path, f"has no column {', '.join(map(repr, missing))} (a campaign "
                         f"writes {', '.join(cols)})")
    for c in ("run", "cell", "draw", "run_id", *plan.names, "stop_time", *plan.metric_names):
        col = table.column(c)
        integer = c in ("run", "cell", "draw", "run_id")
        ok = pa.types.is_integer(col.type) or (not integer and pa.types.is_floating(col.type))
        if not ok or col.null_count:
            what = "empty cells" if ok else f"values of type {col.type}"
            raise _bad_table(path, f"has {what} in column {c!r} (a campaign writes "
                             f"{'integers' if integer else 'numbers'} there)")
    if not pa.types.is_string(table.column("status").type):
        raise _bad_table(path, "has a column 'status' that is not text")
    if table.num_rows != plan.n_runs:
        raise _bad_table(path, f"has {table.num_rows:,} rows, not the campaign's {plan.n_runs:,} "
                         "runs (a row was dropped or added since it ran)")
    runs = table.column("run").to_numpy()
    wrong = np.flatnonzero(runs != np.arange(plan.n_runs))
    if wrong.size:
        raise _bad_table(path, f"has runs out of order (row {int(wrong[0])} holds run "
                         f"{int(runs[wrong[0]])}; a campaign writes run r in row r)")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        fa, fb = float(a), float(b)
        return (math.isnan(fa) and math.isnan(fb)) or fa == fb
    return bool(a == b)


def replay(folder: str | Path, run: int) -> Replay:
    """Fly run ``run`` of the campaign in ``folder`` again, and compare it with its row.

    Parameters
    ----------
    folder : str or Path
        The campaign's output folder.
    run : int
        The run's number (column ``run`` of the table).

    Returns
    -------
    Replay

    Raises
    ------
    ConfigError
        For a folder that is not a finished campaign's, or a run number out of range.
    """
    plan, table = load_folder(folder)
    if not 0 <= run < plan.n_runs:
        raise config_error("RUN", run, f"a run number in 0..{plan.n_runs - 1}")
    g, off = divmod(run, plan.runs_per_draw)
    jobs = list(plan.jobs())
    job = jobs[off]
    _, sc, preset, kind, ci = job
    res = _fly(plan, sc, [job], range(g, g + 1), [plan.world(g)], record=True)
    stored = {c: table.column(c)[run].as_py() for c in table.column_names}   # row r is run r
    mets = {m: np.full(1, np.nan) for m in plan.metric_names}
    _metrics(res, sc, np.zeros(1, dtype=np.int64), np.array([ci]), mets,
             plan.spec.requirements_of(sc))
    now: dict[str, Any] = {"status": STATUS_NAMES[int(res.status[0])],
                           "stop_time": float(res.stop_time[0]),
                           "run_id": plan.run_id(g, sc.name, sc.cases[ci].name)}
    now.update({m: float(v[0]) for m, v in mets.items()})
    now.update({n: x for n, (x, _) in plan.values(g).items()})
    bad = [c for c, v in now.items() if c in stored and not _same(stored[c], v)]
    single = replace(sc, cases=(sc.cases[ci],))
    return Replay(run, res, stored, now, bad, single, ci, kind, preset.name)
