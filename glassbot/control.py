"""The control socket: JSON-RPC 2.0, one request per line, over a unix socket (never pickle, never TCP).

The protocol is `glassbot.jsonrpc` (its docstring says which parts of 2.0 are supported); this module
is the asyncio server around it. ``subscribe`` adds a stream of ``{"jsonrpc": "2.0", "method":
"status", "params": {…}}`` notifications to the connection. A malformed request gets an error reply;
it never reaches, blocks or crashes the mission loop.

What a client (or a thousand) can cost the daemon is bounded (`Limits`, from the daemon section of
the config): a request line is at most `MAX_LINE` bytes and `jsonrpc.MAX_DEPTH` levels deep; a
connection that sends no request for `idle_timeout_s` is closed (subscribers are exempt); a
subscriber whose unsent events pass `send_buffer_bytes` is dropped. At `max_connections`, a new
connection closes the one idle longest (plain connections before subscribers) instead of being
refused: a `glassbot stop` always gets in, however many idle clients hold the socket. Only when every
connection is in the middle of a request is the new one turned away. Accept errors (out of file
descriptors) pause accepting briefly and are logged at most once per `LOG_INTERVAL_S`.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import math
import resource
import socket
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from glassbot import jsonrpc, log
from glassbot.config import DaemonConfig
from glassbot.control_socket import ClaimedSocket, claim, default_socket_path
from glassbot.jsonrpc import (
    INTERNAL_ERROR,
    INVALID_PARAMS,
    INVALID_REQUEST,
    METHOD_NOT_FOUND,
    PARSE_ERROR,
    REFUSED,
    RpcError,
    encode_line,
)

__all__ = [
    "INTERNAL_ERROR",
    "INVALID_PARAMS",
    "INVALID_REQUEST",
    "METHOD_NOT_FOUND",
    "PARSE_ERROR",
    "REFUSED",
    "ControlServer",
    "Limits",
    "RequestError",
    "default_socket_path",
    "params_path",
    "params_xy",
]

_log = log.get_logger(__name__)

MAX_LINE = 64 * 1024  # requests only: replies (a map) may be far longer
SOCKET_MODE = 0o660
LOG_INTERVAL_S = 10.0  # at most one line per kind of trouble in this time; the rest are counted
ACCEPT_PAUSE_S = 0.05  # out of descriptors: wait for some to close instead of spinning on accept()
FD_RESERVE = 64  # descriptors kept for the devices, the map files, numba's cache, logging

Handler = Callable[[dict[str, Any]], Awaitable[Any]]
# Raised by a handler to answer with an error (bad parameters, a refused mission…).
RequestError = RpcError


@dataclass(frozen=True, slots=True)
class Limits:
    max_connections: int = 64
    idle_timeout_s: float = 30.0
    send_buffer_bytes: int = 256 * 1024

    @classmethod
    def from_config(cls, dc: DaemonConfig) -> Limits:
        return cls(dc.control_max_connections, dc.control_idle_timeout_s, dc.control_send_buffer_bytes)


class Throttle:
    """Lets one log line through per `interval_s` and counts the ones it held back."""

    def __init__(self, interval_s: float = LOG_INTERVAL_S) -> None:
        self.interval_s = interval_s
        self._next = -math.inf
        self._held = 0

    def ready(self) -> int | None:
        """The number of lines held back since the last one, when a line may go out now; else None."""
        now = time.monotonic()
        if now < self._next:
            self._held += 1
            return None
        self._next = now + self.interval_s
        held, self._held = self._held, 0
        return held


class _Connection:
    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.writer: asyncio.StreamWriter | None = None  # None until the streams are set up
        self.last_active = time.monotonic()
        self.busy = True  # being set up, or in the middle of a request: never evicted
        self.subscriber = False
        self.closing = False

    def buffered(self) -> int:
        return 0 if self.writer is None else self.writer.transport.get_write_buffer_size()

    def close(self, reason: str | None = None, code: int = jsonrpc.CLOSING) -> None:
        """Close now; `reason` goes to the client first as an error with id null, if it fits at once."""
        if self.closing:
            return
        self.closing = True
        if self.writer is None:
            self.sock.close()
            return
        transport = self.writer.transport
        if reason is not None and not transport.is_closing() and self.buffered() == 0:
            transport.write(encode_line(jsonrpc.error(None, code, reason)))
        # A peer that does not read would keep a gracefully closing transport (and its fd) forever.
        if self.buffered() > 0:
            transport.abort()
        else:
            transport.close()


class ControlServer:
    def __init__(self, path: Path, handlers: dict[str, Handler], limits: Limits | None = None) -> None:
        self.path = path
        self.handlers = handlers
        self.limits = limits or Limits()
        self.max_connections = self.limits.max_connections
        self._claimed: ClaimedSocket | None = None
        self._acceptor: asyncio.Task[None] | None = None
        self._connections: dict[_Connection, asyncio.Task[None]] = {}
        self._subscribers: set[_Connection] = set()
        self._throttles = {kind: Throttle() for kind in ("accept", "bad", "evict", "idle", "slow")}
        # Counters (status, tests, the journal).
        self.requests = 0
        self.bad_requests = 0
        self.accept_errors = 0
        self.evicted = 0
        self.refused = 0
        self.idle_closed = 0
        self.slow_dropped = 0

    def counters(self) -> dict[str, int]:
        return {
            "connections": len(self._connections),
            "subscribers": len(self._subscribers),
            "max_connections": self.max_connections,
            "requests": self.requests,
            "bad_requests": self.bad_requests,
            "evicted": self.evicted,
            "refused": self.refused,
            "idle_closed": self.idle_closed,
            "slow_dropped": self.slow_dropped,
            "accept_errors": self.accept_errors,
        }

    async def start(self) -> None:
        """Listen; `control_socket.SocketInUse` if a daemon answers on the path, or it is no socket."""
        self._claimed = claim(self.path, SOCKET_MODE)
        self.max_connections = _fit_descriptors(self.limits.max_connections)
        self._acceptor = asyncio.create_task(self._accept_loop(self._claimed.sock))
        _log.info("control socket listening", path=str(self.path), max_connections=self.max_connections)

    async def close(self) -> None:
        if self._acceptor is not None:
            self._acceptor.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._acceptor
            self._acceptor = None
        tasks = list(self._connections.values())
        for conn in list(self._connections):
            conn.close()
        for task in tasks:
            task.cancel()
        if tasks:
            await asyncio.wait(tasks, timeout=1.0)
        if self._claimed is not None:
            self._claimed.release()  # unlinks the path only if it is still our socket
            self._claimed = None

    def publish(self, event: str, params: dict[str, Any]) -> None:
        """A notification to every subscriber, never waiting for one: a subscriber that lets
        `send_buffer_bytes` of them pile up unread is dropped."""
        if not self._subscribers:
            return
        line = encode_line(jsonrpc.notification(event, params))
        for conn in list(self._subscribers):
            if conn.closing or conn.writer is None:
                self._subscribers.discard(conn)
            elif conn.buffered() + len(line) > self.limits.send_buffer_bytes:
                self.slow_dropped += 1
                self._warn("slow", "dropping a control subscriber that does not read its events")
                self._subscribers.discard(conn)
                conn.close()
            else:
                conn.writer.write(line)

    # ---- connections --------------------------------------------------------------------------------

    async def _accept_loop(self, listener: socket.socket) -> None:
        loop = asyncio.get_running_loop()
        while True:
            try:
                sock, _ = await loop.sock_accept(listener)
            except OSError as err:
                if err.errno not in (errno.EMFILE, errno.ENFILE, errno.ENOBUFS, errno.ENOMEM):
                    raise
                self.accept_errors += 1
                self._warn("accept", "cannot accept a control connection", error=str(err))
                await asyncio.sleep(ACCEPT_PAUSE_S)
                continue
            if len(self._connections) >= self.max_connections and not self._make_room():
                self.refused += 1
                self._warn("evict", "control connection refused: every connection is busy")
                sock.close()
                continue
            conn = _Connection(sock)
            self._connections[conn] = asyncio.create_task(self._serve(conn))
            # Let the new connection read the request it may have sent already, before the next
            # accept could pick it for eviction.
            await asyncio.sleep(0)

    def _make_room(self) -> bool:
        """Close the connection idle longest (plain ones before subscribers); False if all are busy."""
        idle = [c for c in self._connections if not c.busy and not c.closing]
        if not idle:
            return False
        victim = min(idle, key=lambda c: (c.subscriber, c.last_active))
        self.evicted += 1
        self._warn("evict", "too many control connections: closing the one idle longest")
        self._forget(victim)
        victim.close("too many connections: this one was idle longest")
        return True

    def _forget(self, conn: _Connection) -> None:
        self._connections.pop(conn, None)
        self._subscribers.discard(conn)

    async def _serve(self, conn: _Connection) -> None:
        try:
            # The kernel's queue counts too: at its default (~200 KB) a subscriber that never reads
            # would park minutes of events there before our own buffer filled up.
            conn.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.limits.send_buffer_bytes)
            reader, conn.writer = await asyncio.open_unix_connection(sock=conn.sock, limit=MAX_LINE)
            await self._converse(conn, reader, conn.writer)
        except asyncio.CancelledError:
            # Shutdown cancels connection handlers; asyncio (3.11) logs a handler that ends cancelled
            # as an error, and nothing awaits this task, so it ends quietly instead.
            pass
        except (ConnectionError, OSError):
            pass
        finally:
            self._forget(conn)
            conn.close()

    async def _converse(
        self, conn: _Connection, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
    ) -> None:
        idle = self.limits.idle_timeout_s
        while not conn.closing:
            conn.busy = False
            conn.last_active = time.monotonic()
            try:
                # A subscriber may stay silent; anyone else sends a whole request within idle_timeout_s.
                async with asyncio.timeout(None if conn.subscriber else idle):
                    line = await reader.readuntil(b"\n")
            except TimeoutError:
                self.idle_closed += 1
                self._warn("idle", "closing an idle control connection", idle_s=idle)
                conn.close(f"no request for {idle:g} s")
                return
            except asyncio.IncompleteReadError:
                return  # the client closed
            except asyncio.LimitOverrunError:
                self._bad(f"request line longer than {MAX_LINE} bytes")
                conn.close(f"request line longer than {MAX_LINE} bytes", INVALID_REQUEST)
                return
            conn.busy = True
            if not line.strip():
                continue
            reply, subscribe = await self._handle(line)
            if reply is not None:
                writer.write(encode_line(reply))
            if subscribe:
                conn.subscriber = True
                self._subscribers.add(conn)
            try:
                async with asyncio.timeout(idle):
                    await writer.drain()  # a client that does not read its replies holds one of them
            except TimeoutError:
                self.idle_closed += 1
                self._warn("idle", "closing a control connection that does not read its replies")
                conn.close()
                return

    async def _handle(self, line: bytes) -> tuple[dict[str, Any] | None, bool]:
        """The reply (None for a notification) and whether the client subscribed."""
        self.requests += 1
        try:
            call = jsonrpc.parse(line)
        except RpcError as err:
            self._bad(err.message)
            return jsonrpc.error(err.req_id, err.code, err.message), False
        reply: dict[str, Any] | None
        subscribe = False
        if call.method == "subscribe":
            reply, subscribe = jsonrpc.result(call.id, {"subscribed": True}), True
        elif (handler := self.handlers.get(call.method)) is None:
            known = ", ".join(sorted([*self.handlers, "subscribe"]))
            message = f"unknown method {call.method!r}; known: {known}"
            self._bad(message)
            reply = jsonrpc.error(call.id, METHOD_NOT_FOUND, message)
        else:
            try:
                reply = jsonrpc.result(call.id, await handler(call.params))
            except RpcError as err:
                reply = jsonrpc.error(call.id, err.code, err.message)
            except Exception as err:  # a handler bug must not take the daemon down
                _log.exception("control handler failed", method=call.method)
                reply = jsonrpc.error(call.id, INTERNAL_ERROR, f"{type(err).__name__}: {err}")
        return (None if call.notification else reply), subscribe

    def _bad(self, message: str) -> None:
        self.bad_requests += 1
        self._warn("bad", "bad control request", error=message[:200])

    def _warn(self, kind: str, message: str, **fields: Any) -> None:
        held = self._throttles[kind].ready()
        if held is not None:
            _log.warning(message, **fields, **({"similar_lines_held_back": held} if held else {}))


def _fit_descriptors(wanted: int) -> int:
    """`wanted` connections, or fewer if RLIMIT_NOFILE would run out first (EMFILE breaks everything
    else too: the map cannot be saved, a device cannot reconnect)."""
    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY or wanted + FD_RESERVE <= soft:
        return wanted
    fitted = max(1, soft - FD_RESERVE)
    _log.warning(
        "daemon.control_max_connections does not fit RLIMIT_NOFILE (LimitNOFILE=)",
        wanted=wanted,
        limit=soft,
        using=fitted,
    )
    return fitted


def params_xy(params: dict[str, Any]) -> tuple[float, float]:
    """``{"x": …, "y": …}`` as floats, or an INVALID_PARAMS error that says what is wrong."""
    try:
        x, y = params["x"], params["y"]
    except KeyError as err:
        raise RequestError(
            INVALID_PARAMS, f"missing parameter {err.args[0]!r} (need x and y in metres)"
        ) from None
    if (
        isinstance(x, bool)
        or isinstance(y, bool)
        or not isinstance(x, int | float)
        or not isinstance(y, int | float)
    ):
        raise RequestError(INVALID_PARAMS, "x and y must be numbers (metres)")
    try:
        fx, fy = float(x), float(y)
    except OverflowError:  # an integer of hundreds of digits
        raise RequestError(INVALID_PARAMS, "x and y must be finite numbers of metres") from None
    if not (math.isfinite(fx) and math.isfinite(fy)):
        raise RequestError(INVALID_PARAMS, "x and y must be finite")
    return fx, fy


def params_path(params: dict[str, Any]) -> Path:
    """``{"path": …}`` as a Path, or an INVALID_PARAMS error (a NUL byte cannot be in a file name)."""
    path = params.get("path")
    if not isinstance(path, str) or not path or "\0" in path:
        raise RequestError(
            INVALID_PARAMS, "need {'path': 'file stem or .yaml'}, a non-empty path without NUL"
        )
    return Path(path)
