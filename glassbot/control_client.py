"""A JSON-RPC 2.0 client for the control socket, used by the CLI (`glassbot goto/status/stop/map`)."""

from __future__ import annotations

import asyncio
import contextlib
import itertools
from collections.abc import AsyncIterator
from pathlib import Path
from types import TracebackType
from typing import Any

import msgspec

from glassbot import jsonrpc
from glassbot.errors import GlassbotError

# A reply may be long (map.get carries the whole map); the daemon's line limit is for requests.
MAX_REPLY = 512 * 1024 * 1024


class ControlError(GlassbotError):
    """The daemon answered with an error, or could not be reached."""

    def __init__(self, message: str, code: int | None = None) -> None:
        super().__init__(message)
        self.code = code


class ControlClient:
    def __init__(self, path: Path, timeout: float = 5.0) -> None:
        self.path = path
        self.timeout = timeout
        self._reader: asyncio.StreamReader | None = None
        self._writer: asyncio.StreamWriter | None = None
        self._ids = itertools.count(1)

    async def __aenter__(self) -> ControlClient:
        try:
            self._reader, self._writer = await asyncio.wait_for(
                asyncio.open_unix_connection(str(self.path), limit=MAX_REPLY), self.timeout
            )
        except (FileNotFoundError, ConnectionRefusedError):
            raise ControlError(
                f"no glassbot daemon at {self.path} (is it running? `systemctl status glassbot`, "
                "or give the socket with --socket)"
            ) from None
        except PermissionError:
            raise ControlError(f"permission denied on {self.path} (are you in the glassbot group?)") from None
        except TimeoutError:
            raise ControlError(f"the daemon at {self.path} did not answer within {self.timeout} s") from None
        return self

    async def __aexit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._writer is not None:
            self._writer.close()
            with contextlib.suppress(TimeoutError, OSError):
                await asyncio.wait_for(self._writer.wait_closed(), 1.0)

    async def _read(self, wait: float | None) -> dict[str, Any]:
        assert self._reader is not None
        try:
            line = await asyncio.wait_for(self._reader.readline(), wait)
        except TimeoutError:
            raise ControlError(f"the daemon did not answer within {wait} s") from None
        if not line:
            raise ControlError("the daemon closed the connection")
        try:
            obj = msgspec.json.decode(line)
        except msgspec.DecodeError as err:
            raise ControlError(f"the daemon sent a line that is not JSON: {err}") from None
        if not isinstance(obj, dict):
            raise ControlError(f"the daemon sent {type(obj).__name__}, not a JSON-RPC object")
        return obj

    async def call(self, method: str, **params: Any) -> Any:
        assert self._writer is not None
        req_id = next(self._ids)
        self._writer.write(jsonrpc.encode_line(jsonrpc.request(req_id, method, params)))
        await self._writer.drain()
        while True:
            reply = await self._read(self.timeout)
            if "error" in reply and reply.get("id") is None:  # the daemon closes this connection
                raise _error(reply)
            if reply.get("id") == req_id:
                break
            # A notification (an event of an earlier subscribe) that came first.
        if "error" in reply:
            raise _error(reply)
        return reply.get("result")

    async def events(self) -> AsyncIterator[dict[str, Any]]:
        """Subscribe, then yield each notification (``{"method": "status", "params": …}``) as it comes."""
        await self.call("subscribe")
        while True:
            msg = await self._read(None)
            if "method" in msg:
                yield msg
            elif "error" in msg:
                raise _error(msg)


def _error(reply: dict[str, Any]) -> ControlError:
    err = reply.get("error")
    if not isinstance(err, dict):
        return ControlError(f"malformed error reply: {reply!r}")
    code = err.get("code")
    return ControlError(str(err.get("message")), code if isinstance(code, int) else None)
