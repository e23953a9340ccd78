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

A scheduler address is checked before anything is sent (:func:`cluster`):
its form, then, within a stated time-out (:data:`CONNECT_TIMEOUT_S`), a TCP
connection and Dask's handshake, so a wrong address, a closed port or a peer
that is not a Dask scheduler is a :class:`~iadrc.errors.ConfigError` in
seconds, not a wait without end.

Ctrl-C: locally the running chunk is abandoned (its result is never handed
on); on a cluster the pending tasks are cancelled. Either way
:class:`KeyboardInterrupt` propagates after the chunks already done were handed on.
"""

from __future__ import annotations

import contextlib
import re
import socket
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from . import validate
from ._jitcache import code_stamp
from .defaults import CONNECT_TIMEOUT_S, MAX_CONNECT_TIMEOUT_S
from .errors import config_error

__all__ = ["CONNECT_TIMEOUT_S", "MAX_CONNECT_TIMEOUT_S", "cluster", "connect_timeout",
           "run_chunks", "scheduler_address"]


#: What a scheduler address may be: Dask's TCP transport, host and port.
ADDRESS_FORMS = ("tcp://HOST:PORT or HOST:PORT (a Dask scheduler's TCP address, e.g. "
                 "tcp://10.0.0.1:8786; for TLS or another transport, pass a "
                 "distributed.Client to run_campaign from Python)")

# a host name (RFC 1123 labels), an IPv4 address, or an IPv6 address in brackets
_ADDRESS = re.compile(r"(?:tcp://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]*"
                      r"[A-Za-z0-9])?):(?P<port>[0-9]{1,5})")


def scheduler_address(address: Any, field: str = "scheduler") -> str:
    """The scheduler address in Dask's form, ``tcp://HOST:PORT``; checked, not contacted.

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT`` or ``HOST:PORT`` (Dask's default transport);
        HOST a name, an IPv4 address or an IPv6 address in brackets, PORT 1 to 65535.
    field : str
        The option or key that gave it, for the message.

    Returns
    -------
    str

    Raises
    ------
    ConfigError
        Naming ``field``: anything else (no port, another scheme such as
        ``http://``, ``tls://``, ``inproc://`` or ``ucx://``, an empty string).
    """
    m = _ADDRESS.fullmatch(address) if isinstance(address, str) else None
    if m is None or not 1 <= int(m["port"]) <= 65535:
        raise config_error(field, address, ADDRESS_FORMS)
    return f"tcp://{m['host']}:{int(m['port'])}"


def connect_timeout(timeout: Any, field: str = "connect_timeout") -> float:
    """A connect time-out, checked: seconds in (0, :data:`MAX_CONNECT_TIMEOUT_S`].

    Parameters
    ----------
    timeout : float
        Seconds.
    field : str
        The option or parameter that gave it, for the message.

    Returns
    -------
    float

    Raises
    ------
    ConfigError
        Naming ``field``: not a number, not positive, not finite, above a day.
    """
    what = f"a positive number of seconds, at most {MAX_CONNECT_TIMEOUT_S:g}"
    t = validate.positive(field, timeout, what)
    if t > MAX_CONNECT_TIMEOUT_S:
        raise config_error(field, timeout, what)
    return t


def run_chunks(fn: Callable[[Any, int], Any], payload: Any, chunks: Sequence[int],
               on_done: Callable[[int, Any], None], scheduler: str | Any | None = None,
               connect_timeout: float = CONNECT_TIMEOUT_S) -> str:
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
        (:func:`scheduler_address`) to connect to. A client: use it.
    connect_timeout : float
        Seconds connecting to ``scheduler`` may take (:func:`cluster`).

    Returns
    -------
    str
        Where the chunks ran: ``"local"`` or the scheduler's address.

    Raises
    ------
    ConfigError
        As :func:`cluster`.
    """
    with cluster(scheduler, connect_timeout) as client:
        if client is None:
            for c in chunks:
                on_done(c, fn(payload, c))
            return "local"
        return _on_cluster(client, fn, payload, chunks, on_done)


@contextlib.contextmanager
def cluster(scheduler: str | Any | None, timeout: float = CONNECT_TIMEOUT_S,
            field: str = "scheduler") -> Iterator[Any]:
    """A checked Dask client for the ``with`` block (None for None: run here).

    A string is parsed (:func:`scheduler_address`), then contacted: a TCP
    connection within ``timeout`` seconds, then a Dask handshake and the
    scheduler's identity within what is left of them; the client made for it
    is closed at the end of the block. A client is used as it is. Either
    way every worker must run this iadrc's code (:func:`_check_workers`).

    Parameters
    ----------
    scheduler : str, distributed.Client or None
    timeout : float
        Seconds, in (0, :data:`MAX_CONNECT_TIMEOUT_S`] (:func:`connect_timeout`).
    field : str
        The option or key that gave the address, for the messages.

    Yields
    ------
    distributed.Client or None

    Raises
    ------
    ConfigError
        Naming ``field``: a malformed address, the ``distributed`` package
        missing, nothing answering at the address within ``timeout`` (refused,
        unreachable, unknown host), a peer that is not a Dask scheduler (an
        HTTP server, a listener that never answers, one that answers
        garbage, a Dask worker), or workers without this iadrc.
    """
    if scheduler is None:
        yield None
        return
    if not isinstance(scheduler, str):
        _check_workers(scheduler, field)
        yield scheduler
        return
    address = scheduler_address(scheduler, field)
    client = _connect(address, connect_timeout(timeout), field)
    try:
        _check_workers(client, field)
        yield client
    finally:
        client.close()


def _connect(address: str, timeout: float, field: str) -> Any:
    """A client of the Dask scheduler at ``address`` (checked), or a ConfigError.

    Three steps share the ``timeout``: a TCP connection and the first bytes
    the peer sends (:func:`_probe`), Dask's handshake and an ``identity``
    request (:func:`_identify`), then the client itself.
    """
    try:
        from distributed import Client
    except ImportError:
        raise config_error(field, address, "an address used with the 'dask' extra "
                           "installed (pip install 'iadrc[dask]')") from None
    deadline = time.monotonic() + timeout
    _probe(address, deadline, timeout, field)
    _identify(address, deadline, timeout, field)
    try:
        return Client(address, timeout=max(deadline - time.monotonic(), 0.5))
    except (OSError, TimeoutError) as exc:
        raise config_error(field, address, f"a Dask scheduler that answers within "
                           f"{timeout:g} s (see --connect-timeout; {_reason(exc)})") from None


def _reason(exc: BaseException) -> str:
    """The innermost cause of an exception, in a few words."""
    while exc.__cause__ is not None:
        exc = exc.__cause__
    text = str(exc).strip()
    return type(exc).__name__ + (f": {text}" if text else "")


#: Largest first message a Dask peer sends, bytes: its handshake is a few hundred.
_HANDSHAKE_MAX = 1 << 20
#: What is sent to a peer that sent nothing, to tell a web server (a dashboard) from a mute one.
_HTTP_PROBE = b"HEAD / HTTP/1.0\r\n\r\n"


def _not_dask(field: str, address: str, why: str) -> Exception:
    return config_error(field, address, f"the address of a Dask scheduler, but what listens "
                        f"there does not answer as one ({why})")


def _reach(address: str, deadline: float, timeout: float, field: str) -> socket.socket:
    """A TCP connection to ``address`` before ``deadline``, or a ConfigError.

    A refused connection is tried again until then: a scheduler being started
    is not listening yet.
    """
    host, _, port = address.removeprefix("tcp://").rpartition(":")
    host = host.strip("[]")
    while True:
        left = deadline - time.monotonic()
        try:
            return socket.create_connection((host, int(port)), timeout=max(left, 0.01))
        except socket.gaierror as exc:
            raise config_error(field, address, f"the address of a running Dask scheduler "
                               f"(the host {host!r} is unknown: {exc.strerror})") from None
        except OSError as exc:
            if deadline - time.monotonic() <= 0.1:
                raise config_error(field, address, f"the address of a running Dask scheduler "
                                   f"(no connection within {timeout:g} s: {_reason(exc)}; "
                                   "see --connect-timeout)") from None
            time.sleep(0.1)


def _receive(sock: socket.socket, n: int, until: float) -> tuple[bytes, bool]:
    """Up to ``n`` bytes from ``sock`` before ``until`` (monotonic s), and whether it closed."""
    got = b""
    while len(got) < n:
        left = until - time.monotonic()
        if left <= 0:
            return got, False
        sock.settimeout(left)
        try:
            part = sock.recv(n - len(got))
        except TimeoutError:
            return got, False
        except OSError:
            return got, True
        if not part:
            return got, True
        got += part
    return got, False


def _probe(address: str, deadline: float, timeout: float, field: str) -> None:
    """Connect, and refuse a peer whose first bytes are not the start of Dask's handshake.

    A Dask scheduler sends its handshake as soon as it accepts a connection:
    eight bytes of length (little-endian), then that many bytes of frames.
    Read here, without Dask, so that a peer sending garbage is never taken
    for a length to allocate (a reply read as a frame of 3 EiB). A peer that
    sends nothing within half the time left is asked for a web page: a web
    server (a Dask dashboard's port given for the scheduler's) is named as
    one, a peer that still says nothing is refused at ``deadline``.
    """
    sock = _reach(address, deadline, timeout, field)
    try:
        now = time.monotonic()
        first, closed = _receive(sock, 8, now + (deadline - now) / 2)
        if len(first) == 8:
            if first.startswith(b"HTTP/"):
                raise _not_dask(field, address, "it is a web server")
            if int.from_bytes(first, "little") > _HANDSHAKE_MAX:
                raise _not_dask(field, address, f"its reply is not Dask's protocol: it begins "
                                f"{first!r}")
            return
        if closed:
            raise _not_dask(field, address, "it closed the connection without a Dask answer"
                            + (f" after sending {first!r}" if first else ""))
        if first:
            raise _not_dask(field, address, f"its reply is not Dask's protocol: {first!r}, "
                            "then nothing")
        with contextlib.suppress(OSError):
            sock.sendall(_HTTP_PROBE)
        reply, _ = _receive(sock, 5, deadline)
        if reply == b"HTTP/":
            raise _not_dask(field, address, "it is a web server, perhaps a Dask dashboard; "
                            "the scheduler's own port is 8786 unless it was told otherwise")
        raise _not_dask(field, address, f"no Dask answer within {timeout:g} s; see "
                        "--connect-timeout")
    finally:
        sock.close()


async def _identity(address: str, timeout: float) -> Any:
    """The peer's answer to Dask's handshake and an ``identity`` request."""
    from distributed.comm import connect

    comm = await connect(address, timeout=timeout)
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def _identify(address: str, deadline: float, timeout: float, field: str) -> None:
    """Refuse a peer at ``address`` that does not answer as a Dask scheduler before ``deadline``.

    Runs in a thread of its own with its own event loop (the caller may be
    inside one, as in a notebook); a daemon thread, so one left waiting on a
    silent peer never delays the end of the process.
    """
    import asyncio  # here: a local campaign never needs it

    left = max(deadline - time.monotonic(), 0.05)
    out: dict[str, Any] = {}

    def ask() -> None:
        try:
            out["reply"] = asyncio.run(asyncio.wait_for(_identity(address, left), left))
        except BaseException as exc:    # MemoryError too: garbage read as a frame length
            out["error"] = exc

    worker = threading.Thread(target=ask, name="iadrc-scheduler-probe", daemon=True)
    worker.start()
    worker.join(left + 1.0)
    reply = out.get("reply")
    if isinstance(reply, dict) and reply.get("type") == "Scheduler":
        return
    exc = out.get("error")
    if exc is None and "reply" not in out or isinstance(exc, TimeoutError):
        why = f"no Dask answer within {timeout:g} s; see --connect-timeout"
    elif isinstance(exc, OSError):       # distributed's CommClosedError too
        why = f"it closed the connection without a Dask answer: {_reason(exc)}"
    elif exc is not None:                # MemoryError, ValueError, ...: not Dask's frames
        why = f"its reply does not decode as Dask's protocol: {_reason(exc)}"
    elif isinstance(reply, dict) and isinstance(reply.get("type"), str):
        why = f"it is a Dask {reply['type']}, not the scheduler"
    else:
        why = f"it answered {str(reply)[:60]!r}"
    raise _not_dask(field, address, why)


def _worker_version() -> str:
    """The iadrc code a Dask worker imports: :func:`iadrc._jitcache.code_stamp` (run there)."""
    from ._jitcache import code_stamp as stamp

    return stamp()


def _check_workers(client: Any, field: str = "scheduler") -> None:
    """Every worker of the cluster runs this iadrc's code: the chunks' rows depend on it."""
    address = str(client.scheduler.address)
    try:
        versions = client.run(_worker_version)
    except Exception as exc:
        raise config_error(field, address, "a cluster whose workers can import iadrc "
                           f"(pip install iadrc on them; {type(exc).__name__}: {exc})") from None
    bad = {w: v for w, v in versions.items() if v != code_stamp()}
    if bad:
        raise config_error(field, address, f"a cluster whose workers run this iadrc "
                           f"({code_stamp()}: version and source hash), as this process does "
                           f"(these do not: {bad})")


def _on_cluster(client: Any, fn: Callable[[Any, int], Any], payload: Any,
                chunks: Sequence[int], on_done: Callable[[int, Any], None]) -> str:
    from distributed import as_completed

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
