"""A whole campaign: chunks run (here or on Dask), kept on disk, resumed, assembled.

Output folder (``--out``)::

    campaign.toml        the campaign as run (references resolved), for replay
    chunks/chunk-NNNNN.parquet   one per chunk, written as it finishes
    runs.parquet         the run table (or runs.csv with --format csv)
    runs.mat             with --format mat, beside runs.parquet: the run table as a
                         struct of columns and the summary, for MATLAB (write_mat)
    summary.json         per controller: success rate and Wilson interval,
                         metric quantiles, the worst runs (iadrc.campaign.summary)
    report.html, figures/*.png   the report (iadrc.campaign.report)

Every file is written atomically, and each Parquet file's schema metadata
holds the provenance (campaign digest, seed, iadrc version, chunk). A chunk
file whose digest, draws and iadrc code (version and source hash,
:func:`iadrc._jitcache.code_stamp`) match the campaign is reused (other code's is flown
again: a fix may change its rows), so the same
command after a kill continues where it stopped and gives the same table as
an uninterrupted run (the rows of a chunk do not depend on where or when it
ran, see :func:`iadrc.campaign.plan.run_chunk`).
"""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import tomli_w

from .. import __version__, budget
from .._jitcache import code_stamp
from ..errors import config_error, in_file
from ..executor import CONNECT_TIMEOUT_S, cluster, run_chunks
from ..io import atomic_path, atomic_write
from ..outdir import MANIFEST, OutputFolder
from ..progress import ProgressBar
from ..vocab import CAMPAIGN_FORMATS
from .plan import Plan, make_plan, run_chunk, run_columns
from .spec import CampaignSpec, _resolve, load_campaign

__all__ = ["CampaignResult", "run_campaign", "campaign_cluster", "check_budget", "read_table",
           "stored_provenance", "write_mat", "SPEC_FILE"]

#: The campaign as run, in the output folder.
SPEC_FILE = "campaign.toml"
_META_KEY = b"iadrc"


@dataclass
class CampaignResult:
    """What :func:`run_campaign` did.

    Parameters
    ----------
    plan : Plan
    table : pyarrow.Table
        The run table (empty of rows when interrupted before any chunk).
    files : list of Path
        Files written.
    chunks_run, chunks_reused : int
        Chunks flown in this call, and kept from an earlier one.
    interrupted : bool
        Ctrl-C stopped it; the chunks done are kept, the table is not written.
    where : str
        ``"local"`` or the scheduler's address.
    wall_s : float
        Wall time, s.
    """

    plan: Plan
    table: pa.Table
    files: list[Path] = field(default_factory=list)
    chunks_run: int = 0
    chunks_reused: int = 0
    interrupted: bool = False
    where: str = "local"
    wall_s: float = 0.0


def campaign_provenance(plan: Plan, **extra: Any) -> dict[str, Any]:
    """What produced a campaign file: the campaign's name, digest and seed, iadrc's version.

    ``iadrc_code`` is :func:`iadrc._jitcache.code_stamp`.
    """
    return {"campaign": plan.spec.name, "digest": plan.digest, "seed": plan.spec.seed,
            "iadrc_version": __version__, "iadrc_code": code_stamp(), "runs": plan.n_runs,
            **extra}


def to_table(cols: dict[str, np.ndarray], meta: dict[str, Any]) -> pa.Table:
    """The columns as an Arrow table with ``meta`` (JSON) in its schema metadata."""
    arrays = {k: pa.array(list(v) if v.dtype == object else v) for k, v in cols.items()}
    table = pa.table(arrays)
    return table.replace_schema_metadata({_META_KEY: json.dumps(meta).encode()})


def table_meta(table: pa.Table) -> dict[str, Any]:
    """The provenance stored by :func:`to_table` (empty when there is none)."""
    md = table.schema.metadata or {}
    return _meta_dict(md.get(_META_KEY))


def _meta_dict(raw: Any) -> dict[str, Any]:
    """A provenance document as stored, or an empty dict when it is missing or malformed."""
    if raw is None:
        return {}
    try:
        doc = json.loads(raw)
    except ValueError:
        return {}
    return doc if isinstance(doc, dict) else {}


def _write_parquet(path: Path, table: pa.Table) -> None:
    with atomic_path(path) as tmp:
        pq.write_table(table, str(tmp))


def _write_csv(path: Path, table: pa.Table) -> None:
    with atomic_path(path) as tmp:
        pacsv.write_csv(table, str(tmp))


def write_mat(path: Path, plan: Plan, table: pa.Table, prov: dict[str, Any]) -> Path:
    """Write ``runs.mat``: the run table, its column names, the summary and the provenance.

    Parameters
    ----------
    path : Path
        The file (written atomically, :func:`iadrc.matfile.save_mat`).
    plan : Plan
    table : pyarrow.Table
        The run table.
    prov : dict
        The provenance (:func:`campaign_provenance`).

    Returns
    -------
    Path

    Notes
    -----
    Variables: ``runs``, a struct of n_runs x 1 columns, one per column of
    the table in its order (names made MATLAB-valid: ``vehicle.m`` is
    ``vehicle_m``; text columns are cellstrs; ``struct2table(S.runs)`` is the
    table); ``columns``, the table's own column names in the same order;
    ``summary`` (:func:`iadrc.campaign.summary.summarise` with
    ``json_safe=False``: ``controllers`` is a struct array, one per
    controller, with ``label``, ``runs``, ``ok``, ``success_rate``,
    ``wilson95`` ``[low; high]``, ``statuses``, ``quantiles`` and
    ``quantiles_ok`` (metric to ``p50``, ``p90``, ``p99``, ``Inf`` where the
    quantile reaches into the failed runs) and ``worst``); ``provenance``.
    """
    from ..matfile import mat_provenance, save_mat
    from .summary import summarise

    summary = summarise(plan, table, json_safe=False)
    summary["controllers"] = [{"label": k, **v} for k, v in summary["controllers"].items()]
    return save_mat(path, {
        "runs": {c: table.column(c).to_numpy(zero_copy_only=False) for c in table.column_names},
        "columns": list(table.column_names),
        "summary": summary,
        "provenance": {**mat_provenance(str(prov.get("command", ""))), **prov},
    })


def read_table(path: str | Path) -> pa.Table:
    """Read a run table (``.parquet`` or ``.csv``) written by a campaign.

    In a CSV, ``nan`` is the metric of a run that did not fly to the end (a
    number, as in the Parquet table), not a missing value.
    """
    p = Path(path)
    if p.suffix == ".csv":
        return pacsv.read_csv(str(p), convert_options=pacsv.ConvertOptions(null_values=[""]))
    return pq.read_table(str(p))


def stored_provenance(folder: str | Path, table: pa.Table) -> dict[str, Any]:
    """The provenance (:func:`campaign_provenance`) of a folder's run table, or an empty dict.

    A Parquet table carries it in its metadata. A CSV cannot: it is the
    folder's manifest's, written after the table by the same finished run
    (:meth:`iadrc.outdir.OutputFolder.commit`; an interrupted run removes the
    table and records ``complete = false``), and only a complete one counts.
    """
    meta = table_meta(table)
    if meta:
        return meta
    try:
        doc = _meta_dict((Path(folder) / MANIFEST).read_bytes())
    except OSError:
        return {}
    return doc if doc.get("complete") is True else {}


def _chunk_name(c: int) -> str:
    return f"chunk-{c:05d}.parquet"


def _reusable(path: Path, plan: Plan, c: int) -> pa.Table | None:
    """The chunk's table if a file from this very campaign and layout is there."""
    if not path.is_file():
        return None
    try:
        table = pq.read_table(str(path))
    except (OSError, pa.ArrowException):
        return None
    meta = table_meta(table)
    draws = plan.chunk_draws(c)
    if (meta.get("digest") != plan.digest or meta.get("iadrc_code") != code_stamp()
            or meta.get("draws") != [draws.start, draws.stop]
            or table.num_rows != len(draws) * plan.runs_per_draw):
        return None
    return table


def spec_document(spec: CampaignSpec) -> dict[str, Any]:
    """The campaign's document with file references made absolute (valid from any folder)."""
    d = spec.to_dict()
    d["vehicle"] = _absolute(spec.vehicle, spec.path)
    d["conditions"] = _absolute(spec.conditions, spec.path)
    d["scenarios"] = [_absolute(s, spec.path) for s in spec.scenarios]
    d["presets"] = [_absolute(p, spec.path) for p in spec.presets]
    return d


def _absolute(ref: str, base: str) -> str:
    r = _resolve(ref, base)
    return str(Path(r).resolve()) if r.endswith(".toml") else r


def run_campaign(
    spec: str | Path | CampaignSpec,
    out: OutputFolder,
    *,
    scheduler: str | Any | None = None,
    fmt: str = "parquet",
    progress: bool = True,
    report: Callable[[Plan, pa.Table, OutputFolder], list[Path]] | None = None,
    command: str = "",
    connect_timeout: float = CONNECT_TIMEOUT_S,
) -> CampaignResult:
    """Run a campaign into a checked output folder, reusing the chunks already there.

    Before anything is written to ``out``: the campaign's work is checked
    against the budget from the file alone (:func:`check_budget`), the
    scheduler is contacted (:func:`iadrc.executor.cluster`), the campaign is
    planned, and every file it will write is checked not to be a folder.

    Parameters
    ----------
    spec : str, Path or CampaignSpec
        The campaign (:func:`iadrc.campaign.load_campaign`).
    out : OutputFolder
        Checked (:meth:`iadrc.outdir.OutputFolder.check`).
    scheduler : str, distributed.Client or None
        Dask scheduler (default: the file's ``[cluster]``; None there too: here).
    fmt : {"parquet", "csv", "mat"}
        Format of the run table (chunks are always Parquet); ``"mat"`` writes
        ``runs.mat`` (:func:`write_mat`) beside ``runs.parquet``.
    progress : bool
        A progress bar on stderr, one step per chunk (and one per draw while
        a large campaign is planned, :func:`iadrc.campaign.plan.make_plan`).
    report : callable, optional
        ``report(plan, table, out) -> files``: the summary and report writer,
        called when every chunk is done.
    command : str
        The command line, for the provenance.
    connect_timeout : float
        Seconds connecting to a scheduler address may take.

    Returns
    -------
    CampaignResult

    Raises
    ------
    ConfigError
        For an invalid campaign, format, or scheduler, a campaign above the
        budget, or a folder where one of its files goes.
    """
    t0 = time.perf_counter()
    spec = load_campaign(spec)
    if fmt not in CAMPAIGN_FORMATS:
        raise config_error("format", fmt, f"one of {list(CAMPAIGN_FORMATS)}")
    check_budget(spec)
    with campaign_cluster(spec, scheduler, connect_timeout) as client:
        plan = make_plan(spec, progress=progress)
        return _fly_campaign(spec, plan, out, client, fmt, progress, report, command, t0)


@contextlib.contextmanager
def campaign_cluster(spec: CampaignSpec, scheduler: str | Any | None = None,
                     timeout: float = CONNECT_TIMEOUT_S, field: str = "scheduler"
                     ) -> Iterator[Any]:
    """The checked Dask client of a campaign for a ``with`` block (None: run here).

    Parameters
    ----------
    spec : CampaignSpec
    scheduler : str, distributed.Client or None
        Given (an option, a parameter), else the file's ``[cluster]``.
    timeout : float
        Seconds connecting may take.
    field : str
        What gave ``scheduler``, for the messages (the file's key names itself,
        with the file).

    Yields
    ------
    distributed.Client or None

    Raises
    ------
    ConfigError
        As :func:`iadrc.executor.cluster`.
    """
    if scheduler is not None:
        with cluster(scheduler, timeout, field) as client:
            yield client
        return
    with contextlib.ExitStack() as stack:
        with in_file(spec.path, spec.name):     # only the connecting: errors name the file
            client = stack.enter_context(cluster(spec.scheduler, timeout, "cluster.scheduler"))
        yield client


#: Text columns of the run table (the others hold one 8-byte number a run).
_TEXT_COLUMNS = ("scenario", "case", "preset", "controller", "status")
#: Bytes a text cell takes in an Arrow table: a 4-byte offset and a short name.
_TEXT_CELL_BYTES = 32


def check_budget(spec: CampaignSpec) -> None:
    """Refuse a campaign whose work or run table is above the budget, from its file alone.

    Counted before it is planned (drawing and checking every draw of a huge
    campaign takes minutes by itself): its runs, ``n_cells x samples x
    runs_per_draw``, each ``duration / h`` plant sub-steps; and its run
    table held twice (the chunks, then the whole table), 8 bytes a number
    and :data:`_TEXT_CELL_BYTES` a text cell, with the plan's draws.

    Parameters
    ----------
    spec : CampaignSpec

    Raises
    ------
    ConfigError
        As :func:`iadrc.budget.check`.
    """
    scs = spec.load_scenarios()
    n = spec.n_draws * spec.runs_per_draw(scs)
    sc0 = scs[0]
    names = [*spec.vary, *(a.name for a in spec.grid)]
    columns = run_columns(names, scs, spec.requirement_names(scs))
    row = sum(_TEXT_CELL_BYTES if c in _TEXT_COLUMNS else 8 for c in columns)
    memory = 2.0 * n * row + 16.0 * spec.n_draws * max(len(names), 1)
    budget.check(f"the campaign {spec.name!r} ({n:,} runs of {sc0.duration:g} s)",
                 substeps=n * round(sc0.duration / sc0.h), memory_bytes=memory,
                 memory_hint="fewer samples, grid values, cases, controllers or presets (or "
                 "split it into campaigns of other seeds)")


def _refuse_folders(out: OutputFolder, rels: list[str]) -> None:
    """Refuse, before any chunk is flown, an output file of the campaign that is a folder."""
    for rel in rels:
        p = out.root / rel
        if p.is_dir() or (p.parent != out.root and p.parent.exists() and not p.parent.is_dir()):
            blocker = p if p.is_dir() else p.parent
            kind = "folder" if p.is_dir() else "file"
            raise config_error(out.option, str(out.root), f"a folder where {rel} can be "
                               f"written, but {str(blocker)!r} is a {kind}")


def _fly_campaign(spec: CampaignSpec, plan: Plan, out: OutputFolder, client: Any, fmt: str,
                  progress: bool, report: Callable[[Plan, pa.Table, OutputFolder], list[Path]]
                  | None, command: str, t0: float) -> CampaignResult:
    """:func:`run_campaign` once the campaign is planned and its cluster (or None) reached."""
    files: list[Path] = []
    tables: dict[int, pa.Table] = {}
    todo = []
    for c in range(plan.n_chunks):
        kept = _reusable(out.root / "chunks" / _chunk_name(c), plan, c)
        if kept is not None:
            tables[c] = kept
        else:
            todo.append(c)
    reused = len(tables)
    table_name = "runs.csv" if fmt == "csv" else "runs.parquet"
    _refuse_folders(out, [SPEC_FILE, table_name, *(["runs.mat"] if fmt == "mat" else []),
                          *(f"chunks/{_chunk_name(c)}" for c in todo)])
    for c in tables:
        out.path("chunks", _chunk_name(c))     # kept: listed in the manifest again
    spec_path = out.path(SPEC_FILE)
    doc = spec_document(spec)
    with atomic_write(spec_path, "wb") as fh:
        fh.write((f"# The campaign {spec.name!r} as run by iadrc {__version__}"
                  f"{' (' + command + ')' if command else ''}; digest {plan.digest}\n").encode())
        tomli_w.dump(doc, fh)
    files.append(spec_path)

    bar = ProgressBar(plan.n_chunks, start=reused, label=f"campaign {spec.name}",
                      enabled=progress, unit="chunk")
    runs_done = [0]

    def done(c: int, cols: dict[str, np.ndarray]) -> None:
        draws = plan.chunk_draws(c)
        table = to_table(cols, campaign_provenance(plan, chunk=c, draws=[draws.start, draws.stop]))
        path = out.path("chunks", _chunk_name(c))
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_parquet(path, table)
        tables[c] = table
        runs_done[0] += table.num_rows
        ok = sum(1 for s in cols["status"] if s == "ok")
        bar.advance(len(tables), f"{runs_done[0]} runs, {ok}/{table.num_rows} ok in the last")

    where = "local" if client is None else str(client.scheduler.address)
    try:
        if todo:
            where = run_chunks(run_chunk, plan, todo, done, scheduler=client)
    except KeyboardInterrupt:
        bar.close()
        out.commit(campaign_provenance(plan, command=command, complete=False))
        empty = to_table({}, {}) if not tables else pa.concat_tables(
            [tables[c] for c in sorted(tables)])
        return CampaignResult(plan, empty, files, len(tables) - reused, reused, True, where,
                              time.perf_counter() - t0)
    bar.close()
    files += [out.root / "chunks" / _chunk_name(c) for c in range(plan.n_chunks)]
    table = pa.concat_tables([tables[c] for c in range(plan.n_chunks)])
    table = table.replace_schema_metadata({_META_KEY: json.dumps(campaign_provenance(
        plan, command=command, where=where)).encode()})
    tpath = out.path(table_name)
    (_write_csv if fmt == "csv" else _write_parquet)(tpath, table)
    files.append(tpath)
    if fmt == "mat":
        files.append(write_mat(out.path("runs.mat"), plan, table,
                               campaign_provenance(plan, command=command, where=where)))
    if report is not None:
        files += report(plan, table, out)
    out.commit(campaign_provenance(plan, command=command, complete=True, where=where))
    return CampaignResult(plan, table, files, plan.n_chunks - reused, reused, False, where,
                          time.perf_counter() - t0)
