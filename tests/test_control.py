"""The control socket over a real unix socket: JSON-RPC 2.0, errors, subscriptions, permissions, the
limits on what clients may cost, and the socket's path."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import resource
import socket
import stat
from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Any

import msgspec
import pytest

from glassbot.control import (
    INTERNAL_ERROR,
    INVALID_PARAMS,
    INVALID_REQUEST,
    METHOD_NOT_FOUND,
    PARSE_ERROR,
    REFUSED,
    ControlServer,
    Limits,
    RequestError,
    params_xy,
)
from glassbot.control_client import ControlClient, ControlError
from glassbot.control_socket import SocketInUse
from glassbot.errors import SetupError
from tests.fakes.poll import eventually

READ_S = 5.0  # a bound on each read, never a measured time


async def _status(params: dict[str, Any]) -> dict[str, Any]:
    return {"state": "idle"}


async def _goto(params: dict[str, Any]) -> dict[str, Any]:
    x, y = params_xy(params)
    return {"goal": [x, y]}


async def _abort(params: dict[str, Any]) -> None:
    raise RequestError(REFUSED, "no mission is running")


async def _boom(params: dict[str, Any]) -> None:
    raise RuntimeError("handler bug")


HANDLERS = {"status": _status, "mission.start": _goto, "mission.abort": _abort, "boom": _boom}


@contextlib.asynccontextmanager
async def serving(tmp_path: Path, limits: Limits | None = None) -> AsyncIterator[ControlServer]:
    server = ControlServer(tmp_path / "control.sock", HANDLERS, limits)
    await server.start()
    try:
        yield server
    finally:
        await server.close()


async def _open(path: Path) -> tuple[asyncio.StreamReader, asyncio.StreamWriter]:
    return await asyncio.open_unix_connection(str(path))


async def _send(writer: asyncio.StreamWriter, payload: bytes) -> None:
    writer.write(payload)
    await writer.drain()


async def _reply(reader: asyncio.StreamReader) -> dict[str, Any]:
    line = await asyncio.wait_for(reader.readline(), READ_S)
    assert line, "the server closed the connection without a reply"
    result: dict[str, Any] = msgspec.json.decode(line)
    return result


async def _exchange(path: Path, payload: bytes) -> dict[str, Any]:
    reader, writer = await _open(path)
    try:
        await _send(writer, payload)
        return await _reply(reader)
    finally:
        writer.close()


async def _closed(reader: asyncio.StreamReader) -> list[dict[str, Any]]:
    """What the server sent until it closed the connection (an EOF or a reset; bounded by READ_S)."""
    lines = []
    with contextlib.suppress(ConnectionResetError):
        while line := await asyncio.wait_for(reader.readline(), READ_S):
            lines.append(msgspec.json.decode(line))
    return lines


def _read_to_end(sock: socket.socket) -> bytes:
    data = b""
    with contextlib.suppress(ConnectionResetError):
        while chunk := sock.recv(65536):
            data += chunk
    return data


@contextlib.contextmanager
def _asyncio_errors() -> Iterator[list[str]]:
    """Error lines asyncio logs (an exception in a connection handler, an accept() failure)."""
    records: list[str] = []

    class Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            records.append(record.getMessage())

    handler = Collect(logging.ERROR)
    logger = logging.getLogger("asyncio")
    logger.addHandler(handler)
    try:
        yield records
    finally:
        logger.removeHandler(handler)


# ---- requests and replies --------------------------------------------------------------------------


async def test_requests_and_errors(tmp_path: Path) -> None:
    async with serving(tmp_path) as server:
        assert stat.S_IMODE((tmp_path / "control.sock").stat().st_mode) == 0o660
        async with ControlClient(server.path) as client:
            assert await client.call("status") == {"state": "idle"}
            assert await client.call("mission.start", x=1, y=2.5) == {"goal": [1.0, 2.5]}
            with pytest.raises(ControlError) as bad:
                await client.call("mission.start", x="a", y=2)
            assert bad.value.code == INVALID_PARAMS
            with pytest.raises(ControlError, match="status") as unknown:
                await client.call("fly")
            assert unknown.value.code == METHOD_NOT_FOUND
            with pytest.raises(ControlError, match="handler bug") as bug:
                await client.call("boom")
            assert bug.value.code == INTERNAL_ERROR
            # The connection still works after all of that, and the server takes new ones.
            assert await client.call("status") == {"state": "idle"}
        async with ControlClient(server.path) as client:
            assert await client.call("status") == {"state": "idle"}


async def test_malformed_lines_get_error_replies(tmp_path: Path) -> None:
    async with serving(tmp_path) as server:
        bad_json = await _exchange(server.path, b"{not json\n")
        assert bad_json["error"]["code"] == PARSE_ERROR
        no_method = await _exchange(server.path, b'{"jsonrpc": "2.0", "id": 3}\n')
        assert no_method["error"]["code"] == INVALID_REQUEST
        assert no_method["id"] == 3
        assert "method" in no_method["error"]["message"]
        not_utf8 = await _exchange(server.path, b'{"id": 4, "method": "\xff"}\n')
        assert not_utf8["error"]["code"] == PARSE_ERROR
        huge = await _exchange(server.path, b"x" * (70 * 1024) + b"\n")
        assert huge["error"]["code"] == INVALID_REQUEST
        assert "longer" in huge["error"]["message"]
        assert server.bad_requests == 4


async def test_deep_nesting_is_refused_without_parsing_and_the_connection_lives(tmp_path: Path) -> None:
    # ~1000 levels in a 2 KB line made the parser raise RecursionError: no reply, a dropped
    # connection, a traceback in the log.
    deep = b'{"id": 1, "method": "status", "params": {"a": ' + b"[" * 1000 + b"]" * 1000
    with _asyncio_errors() as errors:
        async with serving(tmp_path) as server:
            reader, writer = await _open(server.path)
            await _send(writer, deep + b"}}\n")
            reply = await _reply(reader)
            assert reply["error"]["code"] == PARSE_ERROR
            assert "nested" in reply["error"]["message"]
            # Brackets inside a string are text: a deep-looking string is an ordinary parameter.
            brackets = "[" * 1000
            await _send(writer, msgspec.json.encode({"id": 3, "method": "status", "params": {"s": brackets}}))
            await _send(writer, b"\n")
            assert await _reply(reader) == {"jsonrpc": "2.0", "id": 3, "result": {"state": "idle"}}
            writer.close()
    assert errors == []


# ---- JSON-RPC 2.0, as a generic client speaks it ---------------------------------------------------


async def test_json_rpc_2_0_replies_notifications_batches(tmp_path: Path) -> None:
    async with serving(tmp_path) as server:
        reader, writer = await _open(server.path)
        await _send(writer, b'{"jsonrpc": "2.0", "id": 7, "method": "status"}\n')
        assert await _reply(reader) == {"jsonrpc": "2.0", "id": 7, "result": {"state": "idle"}}
        # Notifications (no id) are carried out and never answered, not even an unknown method's.
        await _send(writer, b'{"jsonrpc": "2.0", "method": "status"}\n')
        await _send(writer, b'{"jsonrpc": "2.0", "method": "fly", "params": {}}\n')
        await _send(writer, b'{"jsonrpc": "2.0", "id": "b", "method": "status", "params": {}}\n')
        assert (await _reply(reader))["id"] == "b"
        # Requests of DESIGN.md's original contract, without "jsonrpc", are still served.
        await _send(writer, b'{"id": 8, "method": "status", "params": {}}\n')
        assert await _reply(reader) == {"jsonrpc": "2.0", "id": 8, "result": {"state": "idle"}}
        cases = [
            (b'[{"jsonrpc": "2.0", "id": 1, "method": "status"}]', INVALID_REQUEST, None),
            (b'{"jsonrpc": "1.0", "id": 9, "method": "status"}', INVALID_REQUEST, 9),
            (b'{"jsonrpc": "2.0", "id": 10, "method": "status", "params": 3}', INVALID_REQUEST, 10),
            (b'{"jsonrpc": "2.0", "id": [1], "method": "status"}', INVALID_REQUEST, None),
            (
                b'{"jsonrpc": "2.0", "id": 11, "method": "mission.start", "params": [1, 2]}',
                INVALID_PARAMS,
                11,
            ),
            (b'{"jsonrpc": "2.0", "id": 12, "method": "fly"}', METHOD_NOT_FOUND, 12),
            (b'{"jsonrpc": "2.0", "id": 13, "method": "mission.abort"}', REFUSED, 13),
            (b'{"jsonrpc": "2.0", "id": 14, "method": "boom"}', INTERNAL_ERROR, 14),
            (b'{"jsonrpc": "2.0", "id": 15, "method": 5}', INVALID_REQUEST, 15),
        ]
        for line, code, req_id in cases:
            await _send(writer, line + b"\n")
            reply = await _reply(reader)
            assert reply["jsonrpc"] == "2.0", line
            assert reply["id"] == req_id, line
            assert reply["error"]["code"] == code, line
            assert isinstance(reply["error"]["message"], str)
            assert set(reply) == {"jsonrpc", "id", "error"}
        assert -32099 <= REFUSED <= -32000  # the range for application errors
        writer.close()


async def test_subscribe_streams_notifications(tmp_path: Path) -> None:
    async with serving(tmp_path) as server, ControlClient(server.path) as client:
        events = client.events()
        first = asyncio.ensure_future(events.__anext__())
        await eventually(lambda: server.counters()["subscribers"] == 1, "subscribed", within=READ_S)
        server.publish("status", {"state": "driving"})
        event = await asyncio.wait_for(first, READ_S)
        assert event == {"jsonrpc": "2.0", "method": "status", "params": {"state": "driving"}}
        await events.aclose()


async def test_no_daemon_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ControlError, match="no glassbot daemon"):
        async with ControlClient(tmp_path / "absent.sock"):
            pass


# ---- what clients may cost -----------------------------------------------------------------------


async def test_at_the_cap_the_connection_idle_longest_makes_room(tmp_path: Path) -> None:
    async with serving(tmp_path, Limits(max_connections=4)) as server:
        idle = [await _open(server.path) for _ in range(4)]
        await eventually(lambda: server.counters()["connections"] == 4, "4 connections", within=READ_S)
        # A fifth (a `glassbot stop`) gets in, and is answered.
        with pytest.raises(ControlError, match="no mission is running") as refused:
            async with ControlClient(server.path) as client:
                await client.call("mission.abort")
        assert refused.value.code == REFUSED
        # The oldest was told why, and closed; the others still work.
        said = await _closed(idle[0][0])
        assert said[0]["error"]["message"].startswith("too many connections")
        reader, writer = idle[1]
        await _send(writer, b'{"id": 1, "method": "status"}\n')
        assert (await _reply(reader))["result"] == {"state": "idle"}
        assert server.counters()["evicted"] == 1
        for _, w in idle:
            w.close()


async def test_idle_connections_are_closed_subscribers_are_not(tmp_path: Path) -> None:
    async with serving(tmp_path, Limits(idle_timeout_s=0.2)) as server:
        silent = await _open(server.path)
        slow = await _open(server.path)
        await _send(slow[1], b'{"id": 1, "method": "sta')  # a request that never ends
        async with ControlClient(server.path) as client:
            events = client.events()
            first = asyncio.ensure_future(events.__anext__())
            for reader, _ in (silent, slow):
                said = await _closed(reader)
                assert said[0]["error"]["message"] == "no request for 0.2 s"
            assert server.counters()["idle_closed"] == 2
            # The subscriber was just as silent, and still gets its events.
            server.publish("status", {"state": "idle"})
            assert (await asyncio.wait_for(first, READ_S))["params"] == {"state": "idle"}
            await events.aclose()


async def test_a_subscriber_that_never_reads_is_dropped(tmp_path: Path) -> None:
    limit = 16 * 1024
    async with serving(tmp_path, Limits(send_buffer_bytes=limit)) as server:
        # A plain socket: an asyncio client would read ahead into its own buffer.
        stuck = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        stuck.settimeout(READ_S)
        await asyncio.to_thread(stuck.connect, str(server.path))
        stuck.sendall(b'{"id": 1, "method": "subscribe"}\n')
        assert b'"subscribed":true' in await asyncio.to_thread(stuck.recv, 4096)
        try:
            async with ControlClient(server.path) as client:
                events = client.events()
                got = asyncio.ensure_future(events.__anext__())
                await eventually(lambda: server.counters()["subscribers"] == 2, "subscribed", within=READ_S)
                # 4 MB of events: the stuck one's buffers fill up, the one that reads keeps up.
                for i in range(4000):
                    server.publish("status", {"blob": "x" * 1000, "n": i})
                    await asyncio.sleep(0)
                assert server.counters()["slow_dropped"] == 1
                assert server.counters()["subscribers"] == 1
                while (await asyncio.wait_for(got, READ_S))["params"]["n"] != 3999:
                    got = asyncio.ensure_future(events.__anext__())
                # What the stuck client finds once it reads: far less than was published, then the end.
                said = await asyncio.to_thread(_read_to_end, stuck)
                assert len(said) < 4 * limit
                await events.aclose()
        finally:
            stuck.close()


async def test_accept_errors_pause_and_are_logged_rarely(tmp_path: Path) -> None:
    """Out of file descriptors: the server neither spins on accept() nor floods the journal."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    async with serving(tmp_path, Limits(max_connections=1000)) as server:
        clients = [socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) for _ in range(100)]
        records: list[logging.LogRecord] = []

        class Collect(logging.Handler):
            def emit(self, record: logging.LogRecord) -> None:
                if "accept" in record.getMessage():
                    records.append(record)

        handler = Collect(logging.WARNING)
        logging.getLogger().addHandler(handler)
        logging.getLogger("asyncio").addHandler(handler)
        try:
            open_fds = len(os.listdir("/proc/self/fd"))
            resource.setrlimit(resource.RLIMIT_NOFILE, (open_fds + 10, hard))  # 10 more, then EMFILE
            for c in clients:
                c.setblocking(False)
                with contextlib.suppress(BlockingIOError):
                    c.connect(str(server.path))
            await eventually(lambda: server.accept_errors >= 20, "accept() keeps failing", within=30)
        finally:
            resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))
            logging.getLogger().removeHandler(handler)
            logging.getLogger("asyncio").removeHandler(handler)
        assert len(records) <= 2, [r.getMessage() for r in records]
        # With descriptors back, everyone is served.
        await eventually(lambda: server.counters()["connections"] >= 100, "all accepted", within=READ_S)
        async with ControlClient(server.path) as client:
            assert await client.call("status") == {"state": "idle"}
        for c in clients:
            c.close()


# ---- the socket's path -----------------------------------------------------------------------------


async def test_a_file_at_the_socket_path_is_left_alone(tmp_path: Path) -> None:
    precious = tmp_path / "control.sock"
    precious.write_text("the operator's notes\n")
    server = ControlServer(precious, HANDLERS)
    with pytest.raises(SocketInUse, match="not a socket"):
        await server.start()
    assert precious.read_text() == "the operator's notes\n"
    assert isinstance(SocketInUse("x"), SetupError)  # the CLI exits 2 on it


async def test_a_second_server_on_the_path_refuses_and_the_first_keeps_serving(tmp_path: Path) -> None:
    async with serving(tmp_path) as first:
        before = os.stat(first.path).st_ino
        with pytest.raises(SocketInUse, match="another glassbot daemon"):
            await ControlServer(first.path, HANDLERS).start()
        assert os.stat(first.path).st_ino == before
        async with ControlClient(first.path) as client:
            assert await client.call("status") == {"state": "idle"}


async def test_a_live_listener_without_the_lock_is_not_taken_over(tmp_path: Path) -> None:
    path = tmp_path / "control.sock"
    other = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)  # e.g. an older daemon
    other.bind(str(path))
    other.listen(1)
    try:
        with pytest.raises(SocketInUse, match="already listening"):
            await ControlServer(path, HANDLERS).start()
        assert stat.S_ISSOCK(os.lstat(path).st_mode)
    finally:
        other.close()


async def test_a_stale_socket_is_replaced(tmp_path: Path) -> None:
    path = tmp_path / "control.sock"
    crashed = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    crashed.bind(str(path))  # bound, then closed without unlinking: a daemon that crashed
    crashed.close()
    async with serving(tmp_path) as server, ControlClient(server.path) as client:
        assert await client.call("status") == {"state": "idle"}
    assert not path.exists()


async def test_stop_removes_only_the_socket_it_created(tmp_path: Path) -> None:
    server = ControlServer(tmp_path / "control.sock", HANDLERS)
    await server.start()
    os.rename(server.path, tmp_path / "moved.sock")
    newcomer = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    newcomer.bind(str(server.path))
    try:
        ino = os.stat(server.path).st_ino
        await server.close()
        assert os.stat(server.path).st_ino == ino  # the newcomer's socket is still there
    finally:
        newcomer.close()
