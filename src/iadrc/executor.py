"""Run independent chunks of work: here, on all cores, or as tasks on a Dask cluster.

The executor knows nothing of what a chunk computes: it calls
``fn(payload, chunk)`` for each chunk number and hands each result to
``on_done(chunk, result)`` in the calling process (which alone writes
files). Locally the chunks run one after the other, each using every core
through the compiled loop's threads. With a scheduler address, or a
:class:`distributed.Client`, each chunk is one task on the cluster; the
payload is sent to the workers once. ``fn`` must be a pure function of its
arguments for the two to agree, which is what makes a chunk the same on a
worker as here.

Ctrl-C: locally the running chunk is abandoned (its result is never handed
on); on a cluster the pending tasks are cancelled. Either way
:class:`KeyboardInterrupt` propagates after the chunks already done were handed on.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Sequence
from typing import Any

from ._jitcache import code_stamp
from .errors import config_error

__all__ = ["run_chunks"]


def run_chunks(fn: Callable[[Any, int], Any], payload: Any, chunks: Sequence[int],
               on_done: Callable[[int, Any], None], scheduler: str | Any | None = None) -> str:
    """Run ``fn(payload, c)`` for every chunk ``c``; ``on_done(c, result)`` as each finishes.

    Parameters
    ----------
    fn : callable
        ``fn(payload, chunk) -> result``: importable by name on the workers
        (a module-level function), deterministic.
    payload : object
        Picklable; shared by every chunk.
    chunks : sequence of int
        The chunk numbers to run.
    on_done : callable
        Called in this process, once per chunk, in the order they finish
        (locally: in the order given).
    scheduler : str, distributed.Client or None
        None: run here. A string: the address of a Dask scheduler
        (``tcp://host:8786``) to connect to. A client: use it.

    Returns
    -------
    str
        Where the chunks ran: ``"local"`` or the scheduler's address.

    Raises
    ------
    ConfigError
        When the ``distributed`` package is missing, the scheduler cannot be
        reached, or a worker cannot import iadrc or runs other code of it
        (checked when the chunks are sent; a worker that joins later is not).
    """
    if scheduler is None:
        for c in chunks:
            on_done(c, fn(payload, c))
        return "local"
    client, own = _client(scheduler)
    try:
        return _on_cluster(client, fn, payload, chunks, on_done)
    finally:
        if own:
            client.close()


def _client(scheduler: str | Any) -> tuple[Any, bool]:
    if not isinstance(scheduler, str):
        return scheduler, False
    try:
        from distributed import Client
    except ImportError:
        raise config_error("scheduler", scheduler, "an address used with the 'dask' extra "
                           "installed (pip install 'iadrc[dask]')") from None
    try:
        return Client(scheduler, timeout="10s"), True
    except (OSError, TimeoutError) as exc:
        raise config_error("scheduler", scheduler,
                           f"the address of a running Dask scheduler ({exc})") from None


def _worker_version() -> str:
    """The iadrc code a Dask worker imports: :func:`iadrc._jitcache.code_stamp` (run there)."""
    from ._jitcache import code_stamp as stamp

    return stamp()


def _check_workers(client: Any) -> None:
    """Every worker of the cluster runs this iadrc's code: the chunks' rows depend on it."""
    address = str(client.scheduler.address)
    try:
        versions = client.run(_worker_version)
    except Exception as exc:
        raise config_error("scheduler", address, "a cluster whose workers can import iadrc "
                           f"(pip install iadrc on them; {type(exc).__name__}: {exc})") from None
    bad = {w: v for w, v in versions.items() if v != code_stamp()}
    if bad:
        raise config_error("scheduler", address, f"a cluster whose workers run this iadrc "
                           f"({code_stamp()}: version and source hash), as this process does "
                           f"(these do not: {bad})")


def _on_cluster(client: Any, fn: Callable[[Any, int], Any], payload: Any,
                chunks: Sequence[int], on_done: Callable[[int, Any], None]) -> str:
    from distributed import as_completed

    _check_workers(client)
    shared = client.scatter(payload, broadcast=True)
    # keys unique to this call: on a shared scheduler another client's (or a later call's)
    # task must never be taken for one of these
    token = uuid.uuid4().hex
    futures = {client.submit(fn, shared, c, pure=False, key=f"iadrc-chunk-{c}-{token}"): c
               for c in chunks}
    try:
        for fut, result in as_completed(list(futures), with_results=True):
            on_done(futures[fut], result)
    except BaseException:
        client.cancel(list(futures))
        raise
    return str(client.scheduler.address)
