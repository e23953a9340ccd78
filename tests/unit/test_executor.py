"""The scheduler address of a campaign: its form, its time-out, and what answers there.

Peers that are not a Dask scheduler are local sockets in threads of this
process: one that never answers, one that answers garbage, one that closes
at once, an HTTP server. Every refusal is a ConfigError naming the option;
no test measures time (the time-outs are short so that the silent peers end
the tests quickly, and the messages say which limit was met).
"""

from __future__ import annotations

import contextlib
import http.server
import socket
import threading
from collections.abc import Iterator

import pytest

from iadrc import executor
from iadrc.errors import ConfigError
from iadrc.executor import (
    CONNECT_TIMEOUT_S,
    MAX_CONNECT_TIMEOUT_S,
    cluster,
    connect_timeout,
    scheduler_address,
)


@pytest.mark.parametrize(("given", "normal"), [
    ("tcp://10.0.0.1:8786", "tcp://10.0.0.1:8786"),
    ("10.0.0.1:8786", "tcp://10.0.0.1:8786"),
    ("tcp://node-7.cluster.example:1", "tcp://node-7.cluster.example:1"),
    ("localhost:08786", "tcp://localhost:8786"),
    ("tcp://[::1]:8786", "tcp://[::1]:8786"),
    ("[fe80::1]:65535", "tcp://[fe80::1]:65535"),
])
def test_a_tcp_address_is_accepted_in_dask_form(given, normal):
    assert scheduler_address(given) == normal


@pytest.mark.parametrize("bad", [
    "garbage", "tcp://", "tcp://127.0.0.1", "tcp://127.0.0.1:", "", " ", "http://10.0.0.1:80",
    "https://h:443", "inproc://x", "ucx://10.0.0.1:8786", "tls://10.0.0.1:8786",
    "tcp://10.0.0.1:0", "tcp://10.0.0.1:65536", "tcp://10.0.0.1:99999999", "::1:8786",
    "tcp://-host:1", "tcp://host:1/path", "tcp://user@host:1", "tcp://h:1 ", "tcp://h:-1",
    "tcp://h:1\n", 8786, None, ["tcp://h:1"],
])
def test_any_other_address_is_refused_naming_the_field(bad):
    with pytest.raises(ConfigError, match=r"^--scheduler = .* is invalid: tcp://HOST:PORT or "
                                          r"HOST:PORT"):
        scheduler_address(bad, "--scheduler")


def test_a_malformed_address_is_refused_before_any_connection(monkeypatch):
    def connect(*a, **kw):
        raise AssertionError("contacted")

    monkeypatch.setattr(executor.socket, "create_connection", connect)
    with pytest.raises(ConfigError, match=r"^scheduler = 'tcp://127\.0\.0\.1' is invalid"), \
            cluster("tcp://127.0.0.1"):
        pass


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), MAX_CONNECT_TIMEOUT_S * 2,
                                 "5", True, None])
def test_the_connect_timeout_is_a_positive_number_of_seconds_at_most_a_day(bad):
    with pytest.raises(ConfigError, match=r"^--connect-timeout = .* is invalid: a positive "
                                          r"number of seconds, at most 86400"):
        connect_timeout(bad, "--connect-timeout")
    assert connect_timeout(0.25) == 0.25
    assert connect_timeout(MAX_CONNECT_TIMEOUT_S) == MAX_CONNECT_TIMEOUT_S
    assert 1.0 <= CONNECT_TIMEOUT_S <= 10.0      # "a few seconds"


def test_no_scheduler_runs_here_and_a_client_is_used_as_it_is(monkeypatch):
    with cluster(None) as client:
        assert client is None
    seen = []
    monkeypatch.setattr(executor, "_check_workers", lambda c, field: seen.append(c))
    given = object()
    with cluster(given) as client:
        assert client is given
    assert seen == [given]          # its workers are checked all the same


# ---------------------------------------------------------------------------
# peers that are not a Dask scheduler
# ---------------------------------------------------------------------------
@contextlib.contextmanager
def _listener(serve) -> Iterator[str]:
    """A TCP listener on a free local port; ``serve(conn)`` for each connection, in a thread."""
    srv = socket.create_server(("127.0.0.1", 0))
    held: list[socket.socket] = []
    stop = threading.Event()

    def loop() -> None:
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            held.append(conn)
            serve(conn)

    t = threading.Thread(target=loop, daemon=True)
    t.start()
    try:
        yield f"127.0.0.1:{srv.getsockname()[1]}"
    finally:
        stop.set()
        srv.close()
        for c in held:
            with contextlib.suppress(OSError):
                c.close()


def _silent(conn: socket.socket) -> None:
    """Accept, read nothing, answer nothing: the connection stays open."""


def _garbage(conn: socket.socket) -> None:
    conn.sendall(b"\xff" * 64 + b"not dask\n" * 8)


def _closes(conn: socket.socket) -> None:
    conn.close()


@contextlib.contextmanager
def _http() -> Iterator[str]:
    class Quiet(http.server.BaseHTTPRequestHandler):
        def log_message(self, *a) -> None:
            pass

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    try:
        yield f"127.0.0.1:{srv.server_address[1]}"
    finally:
        srv.shutdown()
        srv.server_close()


def _refuse(address: str, timeout: float = 0.5) -> str:
    pytest.importorskip("distributed", reason="the dask extra is not installed")
    with pytest.raises(ConfigError) as info, cluster(address, timeout, "--scheduler"):
        pass
    msg = str(info.value)
    assert msg.startswith(f"--scheduler = 'tcp://{address}' is invalid: ")
    assert "\n" not in msg
    return msg


def test_a_listener_that_never_answers_is_refused_at_the_timeout():
    with _listener(_silent) as address:
        msg = _refuse(address)
    assert msg.endswith("does not answer as one (no Dask answer within 0.5 s; see "
                        "--connect-timeout)")


def _no_dask(monkeypatch) -> None:
    """Dask's own connection must not be tried (its reader would take garbage for a length)."""
    def identify(*a, **kw):
        raise AssertionError("handed to Dask")

    monkeypatch.setattr(executor, "_identify", identify)


def test_a_listener_that_answers_garbage_is_refused_showing_it_not_out_of_memory(monkeypatch):
    _no_dask(monkeypatch)
    with _listener(_garbage) as address:
        msg = _refuse(address, 5.0)
    assert msg.endswith("(its reply is not Dask's protocol: it begins "
                        "b'\\xff\\xff\\xff\\xff\\xff\\xff\\xff\\xff')")
    assert "memory" not in msg


def test_a_few_bytes_then_silence_are_not_dask(monkeypatch):
    _no_dask(monkeypatch)
    with _listener(lambda c: c.sendall(b"abc")) as address:
        msg = _refuse(address)
    assert msg.endswith("(its reply is not Dask's protocol: b'abc', then nothing)")


@pytest.mark.parametrize(("serve", "end"), [
    (_closes, "(it closed the connection without a Dask answer)"),
    (lambda c: (c.sendall(b"abc"), c.close()),
     "(it closed the connection without a Dask answer after sending b'abc')"),
])
def test_a_listener_that_closes_is_refused(serve, end, monkeypatch):
    _no_dask(monkeypatch)
    with _listener(serve) as address:
        msg = _refuse(address)
    assert msg.endswith(end)


def test_a_web_server_is_named_as_one(monkeypatch):
    """The usual mistake: the dashboard's port (8787) for the scheduler's (8786)."""
    _no_dask(monkeypatch)
    with _http() as address:
        msg = _refuse(address, 2.0)
    assert "does not answer as one (it is a web server, perhaps a Dask dashboard; the " \
           "scheduler's own port is 8786" in msg


def test_a_peer_that_speaks_first_in_http_is_a_web_server(monkeypatch):
    _no_dask(monkeypatch)
    with _listener(lambda c: c.sendall(b"HTTP/1.1 200 OK\r\n\r\n")) as address:
        msg = _refuse(address)
    assert msg.endswith("(it is a web server)")


def test_a_port_nothing_listens_on_is_refused_naming_the_timeout():
    s = socket.create_server(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    msg = _refuse(f"127.0.0.1:{port}", 0.3)
    assert "no connection within 0.3 s" in msg
    assert "ConnectionRefusedError" in msg
    assert "see --connect-timeout" in msg


def test_an_unknown_host_is_refused_at_once():
    msg = _refuse("no-such-host.invalid:8786")
    assert "the host 'no-such-host.invalid' is unknown" in msg


def _handshake(conn: socket.socket) -> None:
    """The first eight bytes of a Dask peer: a plausible length (the rest is Dask's to read)."""
    conn.sendall((200).to_bytes(8, "little"))


def test_a_dask_worker_is_named_as_not_the_scheduler(monkeypatch):
    async def identity(address, timeout):
        return {"type": "Worker", "id": "w1"}

    monkeypatch.setattr(executor, "_identity", identity)
    with _listener(_handshake) as address:
        msg = _refuse(address)
    assert "it is a Dask Worker, not the scheduler" in msg


def test_an_odd_reply_is_shown(monkeypatch):
    async def identity(address, timeout):
        return [1, 2, 3]

    monkeypatch.setattr(executor, "_identity", identity)
    with _listener(_handshake) as address:
        msg = _refuse(address)
    assert "it answered '[1, 2, 3]'" in msg


def test_a_handshake_that_never_ends_is_refused_at_the_timeout():
    """A plausible length, then nothing: Dask's reader waits, the time-out ends it."""
    with _listener(_handshake) as address:
        msg = _refuse(address)
    assert msg.endswith("(no Dask answer within 0.5 s; see --connect-timeout)")


def test_a_dask_scheduler_is_accepted_and_its_client_closed_after_the_block():
    distributed = pytest.importorskip("distributed", reason="the dask extra is not installed")
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=":0") as lc:
        with cluster(lc.scheduler_address, 10.0) as client:
            assert client.status == "running"
            assert str(client.scheduler.address) == lc.scheduler_address
        assert client.status == "closed"
